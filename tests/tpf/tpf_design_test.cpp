// The path-following TPF design (dissertation 5.1.1) on the balancing beam (6.8) of configs/rigs/beam.toml.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/config/toml_reader.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/state_space.hpp"
#include "core/tpf/path_following.hpp"
#include "core/tpf/tpf_conditions.hpp"
#include "core/util/error.hpp"
#include "tests/support/golden.hpp"

namespace amb::tpf {
namespace {

using Eigen::MatrixXd;

struct Model {
  MatrixXd A, B;
};

double get(const toml::table& t, const char* table, const char* key) {
  const auto v = t[table][key].value<double>();
  if (!v) throw std::runtime_error(std::string("beam.toml: missing ") + table + "." + key);
  return *v;
}

// The linearised beam (6.8): x = (theta, dtheta/dt), input the perturbation current I [A];
// J_b includes the motor, m_m l_m^2.
Model beam_model() {
  const toml::table t = config::parse_file("configs/rigs/beam.toml");
  const double J =
      get(t, "beam", "inertia_kg_m2") + get(t, "motor", "mass_kg") * std::pow(get(t, "motor", "arm_m"), 2);
  const double Db = get(t, "beam", "damping_N_m_s_per_rad");
  const double g0 = get(t, "magnets", "gap_angle_rad");
  const double ct = get(t, "magnets", "torque_constant_N_m_per_A2");
  const double Ib = get(t, "magnets", "bias_current_A");
  Model m;
  m.A.resize(2, 2);
  m.A << 0.0, 1.0, 4.0 * ct * Ib * Ib / (J * g0), -Db / J;
  m.B.resize(2, 1);
  m.B << 0.0, -4.0 * ct * Ib / J;
  return m;
}

// One full design shared by the tests below (about 2 s).
const TpfDesign& beam_design() {
  static const TpfDesign design = [] {
    const Model m = beam_model();
    return design_tpf_path_following(m.A, m.B, TpfOptions{});
  }();
  return design;
}

// Largest eigenvalue of a symmetric matrix by Eigen's general (non-symmetric) solver, so that the check
// does not share code with verify_tpf_conditions.
double max_real_eigenvalue(const MatrixXd& S) {
  return Eigen::EigenSolver<MatrixXd>(S).eigenvalues().real().maxCoeff();
}

TEST(TpfDesignBeam, MeetsTheConditionsOfTheorem411) {
  const TpfDesign& d = beam_design();
  double margin = 0.0;
  EXPECT_TRUE(verify_tpf_conditions(d.A, d.B, d.W, d.alpha, d.omega, d.delay_s, &margin));
  EXPECT_GT(margin, 0.0);
  EXPECT_DOUBLE_EQ(margin, d.margin);

  // Independently, (4.9) written out again.
  const MatrixXd& A = d.A;
  const MatrixXd& W = d.W;
  const MatrixXd BBt = d.B * d.B.transpose();
  const MatrixXd I = MatrixXd::Identity(2, 2);
  const double wD = d.omega * d.delay_s;
  const double c = std::pow(d.alpha, 3) * d.delay_s / (2.0 * d.omega) * std::exp(wD) * (std::exp(wD) - 1.0);
  EXPECT_LT((W - W.transpose()).norm(), 1e-12 * W.norm());
  EXPECT_LT(max_real_eigenvalue(-W), 0.0);
  EXPECT_LT(max_real_eigenvalue(BBt - d.alpha * W), 1e-9 * BBt.norm());  // (4.9a)
  const MatrixXd Aw = A - 0.5 * d.omega * I;
  EXPECT_LT(max_real_eigenvalue(Aw * W + W * Aw.transpose()), 0.0);  // (4.9b)
  const MatrixXd Ac = A + c * I;
  EXPECT_LT(max_real_eigenvalue(W * Ac.transpose() + Ac * W - BBt), 0.0);  // (4.9c)
  // K = -B' W^-1 (4.8).
  EXPECT_LT((d.K * W + d.B.transpose()).norm(), 1e-9 * d.B.norm());
}

// The theorem's conditions are sufficient; the delayed loop itself must then be stable for every constant
// delay D <= Dbar with the law u = K e^{A D} x (4.5). Sampled with dt = D / N and the input held over each
// step, x[k+1] = Ad x[k] + Bd K e^{A D} x[k - N] is a linear recursion whose companion matrix must be Schur.
TEST(TpfDesignBeam, DelayedClosedLoopIsStableUpToTheDesignDelay) {
  const TpfDesign& d = beam_design();
  constexpr int N = 40;
  const int n = 2;
  for (const double D : {d.delay_s, 0.5 * d.delay_s, 0.1 * d.delay_s}) {
    const numerics::Discretized zoh = numerics::c2d_zoh(d.A, d.B, D / N);
    MatrixXd M = MatrixXd::Zero(n * (N + 1), n * (N + 1));
    M.topLeftCorner(n, n) = zoh.Ad;
    M.topRightCorner(n, n) = zoh.Bd * d.K * numerics::expm(d.A * D);
    M.bottomLeftCorner(n * N, n * N) = MatrixXd::Identity(n * N, n * N);
    EXPECT_LT(numerics::spectral_radius(M), 1.0) << "D = " << D;
  }
}

TEST(TpfDesignBeam, PathIsMonotoneInTheDelayBound) {
  const TpfDesign& d = beam_design();
  ASSERT_EQ(d.path.rows(), d.accepted);
  ASSERT_EQ(d.path.cols(), 3);
  ASSERT_GT(d.accepted, 10);
  EXPECT_GE(d.path(0, 0), d.delay0_s);
  for (Eigen::Index i = 1; i < d.path.rows(); ++i) EXPECT_GE(d.path(i, 0), d.path(i - 1, 0)) << "row " << i;
  const Eigen::Index last = d.path.rows() - 1;
  EXPECT_DOUBLE_EQ(d.path(last, 0), d.delay_s);
  EXPECT_DOUBLE_EQ(d.path(last, 1), d.alpha);
  EXPECT_DOUBLE_EQ(d.path(last, 2), d.omega);
  // The start D0 = 6 us is far from the optimum: the bound grows by orders of magnitude (to about 5 ms
  // with beam.toml; the dissertation's own beam reached 1.54 ms).
  EXPECT_GT(d.delay_s, 1e-3);
  EXPECT_LE(d.iterations, TpfOptions{}.max_iterations);
  EXPECT_FALSE(d.stop_reason.empty());
}

TEST(TpfDesign, ReportsProgressAndHonoursTheIterationLimit) {
  const Model m = beam_model();
  TpfOptions o;
  o.max_iterations = 6;
  o.try_both_starts = false;
  std::vector<TpfProgress> reports;
  const TpfDesign d =
      design_tpf_path_following(m.A, m.B, o, [&](const TpfProgress& p) { reports.push_back(p); });
  EXPECT_EQ(d.iterations, 6);
  ASSERT_EQ(reports.size(), 6u);
  EXPECT_NE(d.stop_reason.find("iteration limit"), std::string::npos) << d.stop_reason;
  for (std::size_t i = 0; i < reports.size(); ++i) {
    EXPECT_EQ(reports[i].iteration, static_cast<int>(i) + 1);
    EXPECT_GE(reports[i].fraction, 0.0);
    EXPECT_LE(reports[i].fraction, 1.0);
    EXPECT_GE(reports[i].eta_s, 0.0);
  }
  EXPECT_EQ(reports[0].objective, "delay");
  EXPECT_EQ(reports[0].start, "shift");
  EXPECT_EQ(d.total_iterations, 6);
  EXPECT_DOUBLE_EQ(reports.back().fraction, 1.0);
  EXPECT_DOUBLE_EQ(reports.back().delay_s, d.delay_s);
}

void expect_config_error(const MatrixXd& A, const MatrixXd& B, const std::string& fragment,
                         const TpfOptions& o = TpfOptions{}) {
  try {
    design_tpf_path_following(A, B, o);
    ADD_FAILURE() << "expected amb::ConfigError containing \"" << fragment << "\"";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(TpfDesign, RejectsBadModelsAndOptions) {
  const Model m = beam_model();
  expect_config_error(m.A, MatrixXd::Ones(3, 1), "B is 3x1, expected 2 rows");
  expect_config_error(MatrixXd::Ones(2, 3), m.B, "A is 2x3, must be square");
  MatrixXd nan = m.A;
  nan(1, 0) = std::nan("");
  expect_config_error(nan, m.B, "A(1, 0) = nan: must be finite");
  expect_config_error(m.A, MatrixXd::Zero(2, 1), "B is zero");
  // An unstable mode that the input cannot reach: no W satisfies (4.9c).
  MatrixXd A(2, 2), B(2, 1);
  A << -1.0, 0.0, 0.0, 2.0;
  B << 1.0, 0.0;
  expect_config_error(A, B, "no W satisfies (4.9)");
  // A pole faster than omega0 / 2 = 500 rad/s violates (4.9b) for every W.
  A << 0.0, 1.0, 800.0 * 800.0, 0.0;
  B << 0.0, 1.0;
  expect_config_error(A, B, "no W satisfies (4.9)");
  TpfOptions o;
  o.h_step0 = 1.5;
  expect_config_error(m.A, m.B, "tpf.h_step0 = 1.5: must be in (0, 1)", o);
  o = TpfOptions{};
  o.delay0_s = -1.0;
  expect_config_error(m.A, m.B, "tpf.delay0_s = -1: must be > 0", o);
}

TEST(TpfDesignBeam, WritesEveryVariableWithItsShape) {
  const TpfDesign& d = beam_design();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "amb_tpf_design_test";
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "tpf.mat").string();
  write_tpf_design(file, d);

  const numerics::MatReader in(file);
  const auto shape_is = [&](const char* name, Eigen::Index rows, Eigen::Index cols) {
    const MatrixXd v = in.matrix(name);
    EXPECT_EQ(v.rows(), rows) << name;
    EXPECT_EQ(v.cols(), cols) << name;
  };
  shape_is("W", 2, 2);
  shape_is("K", 1, 2);
  shape_is("A", 2, 2);
  shape_is("B", 2, 1);
  shape_is("path", d.accepted, 3);
  EXPECT_DOUBLE_EQ(in.scalar("alpha"), d.alpha);
  EXPECT_DOUBLE_EQ(in.scalar("omega"), d.omega);
  EXPECT_DOUBLE_EQ(in.scalar("Dbar"), d.delay_s);
  EXPECT_EQ(in.matrix("W"), d.W);
  EXPECT_TRUE(verify_tpf_conditions(in.matrix("A"), in.matrix("B"), in.matrix("W"), in.scalar("alpha"),
                                    in.scalar("omega"), in.scalar("Dbar")));

  // SciPy reads the same file and, with numpy's own eigenvalues, finds (4.9) met
  // (tests/tpf/golden/tpf_conditions_check.py). Its margins are committed, so that without SciPy they are
  // still compared with the same margins computed here from what our reader gives back. The design is
  // solved here, by iterations whose last digits follow the CPU's BLAS kernels: on an AMD EPYC host its
  // third margin came out 2.6e-9 (relative) from the committed one, hence 1e-7, as for ours below.
  const std::vector<double> q = test::committed_golden("tests/tpf/golden/tpf_conditions_check", 1e-7, 1e-12,
                                                       file + " " + std::to_string(d.accepted));
  ASSERT_EQ(q.size(), 5u);
  const MatrixXd A = in.matrix("A"), B = in.matrix("B"), W = in.matrix("W"), K = in.matrix("K");
  const double a = in.scalar("alpha"), w = in.scalar("omega"), D = in.scalar("Dbar");
  const double c = a * a * a * D / (2 * w) * std::exp(w * D) * (std::exp(w * D) - 1);
  const MatrixXd I = MatrixXd::Identity(2, 2), BB = B * B.transpose();
  const auto eig = [](const MatrixXd& M) { return Eigen::SelfAdjointEigenSolver<MatrixXd>(M).eigenvalues(); };
  const double ours[5] = {eig(W).minCoeff(), eig(a * W - BB).minCoeff() / BB.cwiseAbs().maxCoeff(),
                          eig((A - w / 2 * I) * W + W * (A - w / 2 * I).transpose()).maxCoeff(),
                          eig(W * (A + c * I).transpose() + (A + c * I) * W - BB).maxCoeff(),
                          (K + B.transpose() * W.inverse()).cwiseAbs().maxCoeff() / K.cwiseAbs().maxCoeff()};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(ours[i], q[i], 1e-7 * std::abs(q[i]) + 1e-12 * W.norm() * (1.0 + A.norm())) << "margin " << i;
  }
  EXPECT_LT(ours[4], 1e-9);
  EXPECT_GT(q[0], 0.0);
  EXPECT_GT(q[1], -1e-9);
  EXPECT_LT(q[2], 0.0);
  EXPECT_LT(q[3], 0.0);
  EXPECT_LT(q[4], 1e-9);
}

}  // namespace
}  // namespace amb::tpf
