#include "core/numerics/mat_file.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "core/util/error.hpp"
#include "tests/numerics/numerics_test_util.hpp"

namespace amb::numerics {
namespace {

namespace fs = std::filesystem;
using Eigen::MatrixXd;
using testing::expect_throw_with;

constexpr const char* kPython = "/usr/bin/python3";

class MatFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("amb_mat_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }

  static bool scipy_available() {
    return fs::exists(kPython) &&
           std::system((std::string(kPython) + " -c 'import scipy.io' > /dev/null 2>&1").c_str()) == 0;
  }
  /// Runs a Python snippet; returns its exit status.
  static int python(const std::string& code) {
    const std::string cmd = std::string(kPython) + " -c \"" + code + "\"";
    return WEXITSTATUS(std::system(cmd.c_str()));
  }

  fs::path dir_;
};

StateSpace sample_model() {
  StateSpace s;
  s.A.resize(2, 2);
  s.A << 0, 1, -4, -0.4;
  s.B.resize(2, 1);
  s.B << 0, 1;
  s.C.resize(2, 2);
  s.C << 1, 0, 0, 2.5;
  s.D = MatrixXd::Zero(2, 1);
  s.Ts = 0.0;
  s.input_names = {"i_x"};
  s.output_names = {"x_m", "v_m_s"};
  s.state_names = {"x", "v"};
  return s;
}

TEST_F(MatFileTest, StateSpaceRoundTrip) {
  StateSpace s = sample_model();
  s.Ts = 1e-4;
  save_state_space(file("ss.mat"), s);
  const StateSpace r = load_state_space(file("ss.mat"));
  EXPECT_EQ(r.A, s.A);
  EXPECT_EQ(r.B, s.B);
  EXPECT_EQ(r.C, s.C);
  EXPECT_EQ(r.D, s.D);
  EXPECT_EQ(r.Ts, s.Ts);
  EXPECT_EQ(r.input_names, s.input_names);
  EXPECT_EQ(r.output_names, s.output_names);
  EXPECT_EQ(r.state_names, s.state_names);
}

TEST_F(MatFileTest, WriterReaderValues) {
  {
    MatWriter w(file("v.mat"));
    MatrixXd M(2, 3);
    M << 1, 2, 3, 4, 5, 6;
    w.put("M", M);
    w.put("g", 9.81);
    w.put_string("title", "rig 1");
    w.put_strings("empty_names", {});
    w.put_strings("names", {"a", "", "ccc"});
    expect_throw_with<std::invalid_argument>([&] { w.put("M", 1.0); }, "written twice");
    expect_throw_with<std::invalid_argument>([&] { w.put("1bad", 1.0); }, "not a valid MATLAB name");
  }  // destructor closes
  const MatReader r(file("v.mat"));
  EXPECT_TRUE(r.has("M"));
  EXPECT_FALSE(r.has("nothing"));
  EXPECT_EQ(r.matrix("M")(1, 2), 6.0);
  EXPECT_EQ(r.matrix("M")(0, 1), 2.0);
  EXPECT_EQ(r.scalar("g"), 9.81);
  EXPECT_EQ(r.string("title"), "rig 1");
  EXPECT_EQ(r.strings("names"), (std::vector<std::string>{"a", "", "ccc"}));
  EXPECT_TRUE(r.strings("empty_names").empty());
  EXPECT_EQ(r.names(), (std::vector<std::string>{"M", "g", "title", "empty_names", "names"}));
  expect_throw_with<ConfigError>([&] { r.scalar("M"); }, "variable M has 2x3, expected 1x1");
  expect_throw_with<ConfigError>([&] { r.matrix("names"); }, "variable names has class cell");
}

TEST_F(MatFileTest, ScipyReadsWhatWeWrite) {
  if (!scipy_available()) GTEST_SKIP() << kPython << " has no scipy; cannot cross-check the MAT 5 output";
  StateSpace s = sample_model();
  s.Ts = 0.5;
  save_state_space(file("ctrl.mat"), s);
  const std::string code =
      "import scipy.io, numpy as np\n"
      "m = scipy.io.loadmat('" +
      file("ctrl.mat") +
      "')\n"
      "assert np.array_equal(m['A'], np.array([[0, 1], [-4, -0.4]])), m['A']\n"
      "assert m['B'].shape == (2, 1) and m['C'][1, 1] == 2.5 and m['D'].shape == (2, 1)\n"
      "assert m['Ts'].shape == (1, 1) and m['Ts'][0, 0] == 0.5\n"
      "names = lambda v: [str(c[0]) if c.size else '' for c in m[v].ravel()]\n"
      "assert names('output_names') == ['x_m', 'v_m_s'], names('output_names')\n"
      "assert names('state_names') == ['x', 'v'] and names('input_names') == ['i_x']\n";
  EXPECT_EQ(python(code), 0);
}

// The reference file is committed (tests/numerics/golden/scipy_written.mat, written by the script beside it),
// so the check runs without SciPy; with SciPy the script writes a fresh copy, which must read the same.
TEST_F(MatFileTest, WeReadWhatScipyWrites) {
  std::vector<std::string> files = {"tests/numerics/golden/scipy_written.mat"};
  if (scipy_available()) {
    ASSERT_EQ(
        WEXITSTATUS(std::system(
            (std::string(kPython) + " tests/numerics/golden/scipy_written.py " + file("py.mat")).c_str())),
        0);
    files.push_back(file("py.mat"));
  } else {
    std::printf("[ golden ] %s has no scipy: the committed scipy_written.mat only\n", kPython);
  }
  for (const std::string& f : files) {
    SCOPED_TRACE(f);
    const StateSpace s = load_state_space(f);
    EXPECT_EQ(s.A(0, 1), 0.5);
    EXPECT_EQ(s.A(1, 1), -2.0);
    EXPECT_EQ(s.B(0, 0), 1.0);  // int32 converted
    EXPECT_EQ(s.C(0, 1), 1.0);
    EXPECT_EQ(s.D(0, 0), 0.25);
    EXPECT_EQ(s.Ts, 0.001);
    EXPECT_EQ(s.input_names, std::vector<std::string>{"u"});
    EXPECT_EQ(s.output_names, std::vector<std::string>{"y"});
    EXPECT_EQ(s.state_names, (std::vector<std::string>{"x1", "x2"}));  // char matrix, one row per name
  }
}

TEST_F(MatFileTest, BadFilesNameFileAndVariable) {
  expect_throw_with<ConfigError>([&] { load_state_space(file("missing.mat")); }, "missing.mat: cannot open");
  std::ofstream(file("garbage.mat"))
      << "this is not a MAT file at all, just some text that is long enough "
         "to pass a header check of one hundred and twenty-eight bytes........";
  expect_throw_with<ConfigError>([&] { load_state_space(file("garbage.mat")); }, "garbage.mat");

  const std::string ctrl = file("ctrl.mat");
  {
    MatWriter w(ctrl);
    w.put("A", MatrixXd::Identity(4, 4));
    w.put("B", MatrixXd::Zero(3, 2));
    w.put("C", MatrixXd::Zero(1, 4));
  }
  expect_throw_with<ConfigError>([&] { load_state_space(ctrl); },
                                 "ctrl.mat: variable B has 3x2, expected 4 rows to match A");
  {
    MatWriter w(ctrl);
    w.put("A", MatrixXd::Identity(2, 2));
    w.put("C", MatrixXd::Zero(1, 2));
  }
  expect_throw_with<ConfigError>([&] { load_state_space(ctrl); }, "ctrl.mat: variable B is missing");
  {
    MatWriter w(ctrl);
    MatrixXd C = MatrixXd::Zero(1, 2);
    C(0, 1) = std::numeric_limits<double>::quiet_NaN();
    w.put("A", MatrixXd::Identity(2, 2));
    w.put("B", MatrixXd::Zero(2, 1));
    w.put("C", C);
  }
  expect_throw_with<ConfigError>([&] { load_state_space(ctrl); },
                                 "ctrl.mat: variable C has a non-finite entry at (1,2)");
  {
    MatWriter w(ctrl);
    w.put_string("A", "not a matrix");
  }
  expect_throw_with<ConfigError>([&] { load_state_space(ctrl); }, "ctrl.mat: variable A has class char");
  {
    MatWriter w(ctrl);
    w.put("A", MatrixXd::Identity(2, 2));
    w.put("B", MatrixXd::Zero(2, 1));
    w.put("C", MatrixXd::Zero(1, 2));
    w.put("D", MatrixXd::Zero(2, 2));
    w.put("Ts", -1.0);
  }
  expect_throw_with<ConfigError>([&] { load_state_space(ctrl); },
                                 "ctrl.mat: variable D has 2x2, expected 1x1");
  {
    MatWriter w(ctrl);
    w.put("A", MatrixXd::Identity(2, 2));
    w.put("B", MatrixXd::Zero(2, 1));
    w.put("C", MatrixXd::Zero(1, 2));
    w.put("Ts", -1.0);
  }
  expect_throw_with<ConfigError>([&] { load_state_space(ctrl); }, "ctrl.mat: variable Ts = -1");
  {
    MatWriter w(ctrl);
    w.put("A", MatrixXd::Identity(2, 2));
    w.put("B", MatrixXd::Zero(2, 1));
    w.put("C", MatrixXd::Zero(1, 2));
    w.put_strings("state_names", {"only_one"});
  }
  expect_throw_with<ConfigError>([&] { load_state_space(ctrl); },
                                 "ctrl.mat: variable state_names has 1 entries, expected 2");
}

TEST_F(MatFileTest, UnwritablePathThrowsConfigError) {
  expect_throw_with<ConfigError>([&] { MatWriter w(file("no_such_dir/x.mat")); }, "x.mat: cannot create");
}

}  // namespace
}  // namespace amb::numerics
