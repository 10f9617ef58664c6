#pragma once
// Golden numbers from an independent Python (NumPy/SciPy) computation, committed so that the comparison
// never depends on SciPy being installed.
//
// Each golden is a pair under tests/<area>/golden/: NAME.py prints whitespace-separated numbers (and exits
// with status 77 when numpy or scipy cannot be imported); NAME.txt is its output, committed. A test reads
// NAME.txt with committed_golden(). When /usr/bin/python3 can run NAME.py, the same call also reruns it and
// expects the fresh numbers to match the committed ones, so a stale file shows as a failure.
//
// The committed files are written by the scripts, never by hand: with AMB_GOLDEN_UPDATE=1 in the
// environment, committed_golden() writes the fresh output over NAME.txt (and fails if it cannot run the
// script), e.g.
//   AMB_GOLDEN_UPDATE=1 ctest --test-dir build -R 'DdeRoots|LoopDelayMargin' --output-on-failure
// A script that takes no arguments can also be run directly from the repository's top folder:
//   /usr/bin/python3 tests/control/golden/NAME.py > tests/control/golden/NAME.txt
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace amb::test {

/// The numbers in `text`, in order; stops at the first word that is not a number.
inline std::vector<double> parse_numbers(const std::string& text) {
  std::istringstream in(text);
  std::vector<double> v;
  double x = 0.0;
  while (in >> x) v.push_back(x);
  return v;
}

/// Reads the committed golden `stem`.txt (stem: a path from the repository's top folder without extension,
/// e.g. "tests/control/golden/sensitivity_peak"). If /usr/bin/python3 runs `stem`.py `args` (exit 0), also
/// expects each fresh number f to match the committed c within |f - c| <= abs_tol + rel_tol |c|; exit 77
/// (numpy or scipy missing) or no python3 leaves the committed numbers alone. Returns the committed numbers
/// (empty, with a test failure, if the file is missing). See the top of this file for AMB_GOLDEN_UPDATE.
inline std::vector<double> committed_golden(const std::string& stem, double rel_tol, double abs_tol = 0.0,
                                            const std::string& args = "") {
  const std::string txt = stem + ".txt", py = stem + ".py";
  const bool update = std::getenv("AMB_GOLDEN_UPDATE") != nullptr;
  std::string fresh;
  int exit_code = -1;
  if (!std::filesystem::exists(py)) {
    ADD_FAILURE() << py << " not found (the tests run from the repository's top folder)";
  } else if (std::filesystem::exists("/usr/bin/python3")) {
    const std::string cmd = "/usr/bin/python3 " + py + (args.empty() ? "" : " " + args) + " 2>/dev/null";
    if (FILE* p = popen(cmd.c_str(), "r")) {
      char buf[4096];
      while (std::fgets(buf, sizeof(buf), p) != nullptr) fresh += buf;
      const int status = pclose(p);
      exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
  }
  if (exit_code != 0 && exit_code != 77 && exit_code != -1) {
    ADD_FAILURE() << py << " " << args << " failed with exit status " << exit_code << "; output: " << fresh;
  }
  if (update) {
    if (exit_code != 0) {
      ADD_FAILURE() << "AMB_GOLDEN_UPDATE: cannot run " << py << " (exit " << exit_code << "), " << txt
                    << " left as it is";
    } else {
      std::ofstream(txt) << fresh;
    }
  }
  std::ifstream in(txt);
  if (!in) {
    ADD_FAILURE() << txt
                  << " is missing: generate it with AMB_GOLDEN_UPDATE=1 (see tests/support/golden.hpp)";
    return {};
  }
  const std::vector<double> committed =
      parse_numbers(std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()));
  if (exit_code == 0) {
    const std::vector<double> now = parse_numbers(fresh);
    EXPECT_EQ(now.size(), committed.size())
        << py << " prints " << now.size() << " numbers, " << txt << " holds " << committed.size()
        << ": regenerate it (AMB_GOLDEN_UPDATE=1)";
    for (std::size_t i = 0; i < std::min(now.size(), committed.size()); ++i) {
      EXPECT_LE(std::abs(now[i] - committed[i]), abs_tol + rel_tol * std::abs(committed[i]))
          << txt << " number " << i << ": committed " << committed[i] << ", " << py << " now " << now[i];
    }
  } else {
    std::printf("[ golden ] %s: /usr/bin/python3 with numpy/scipy not available, committed numbers only\n",
                txt.c_str());
  }
  return committed;
}

}  // namespace amb::test
