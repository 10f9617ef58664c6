#pragma once
// Scratch folders and the /usr/bin/python3 checks shared by the monitor's tests.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace amb::monitor::test {

/// A fresh, empty folder under the temp directory, unique to this process.
inline std::filesystem::path temp_dir(const std::string& name) {
  const auto d =
      std::filesystem::temp_directory_path() / ("amb_monitor_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// Runs `script` with /usr/bin/python3 (argv[1] = `arg`), its output into *out. Returns the exit
/// status, or -1 if /usr/bin/python3 with h5py and numpy is not available.
inline int run_python(const std::filesystem::path& dir, const std::string& script, const std::string& arg,
                      std::string* out) {
  if (std::system("/usr/bin/python3 -c 'import h5py, numpy' > /dev/null 2>&1") != 0) return -1;
  const auto py = dir / "check.py";
  const auto log = dir / "check.out";
  std::ofstream(py) << script;
  const int rc =
      std::system(("/usr/bin/python3 " + py.string() + " '" + arg + "' > " + log.string() + " 2>&1").c_str());
  std::ifstream in(log);
  out->assign(std::istreambuf_iterator<char>(in), {});
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -2;
}

}  // namespace amb::monitor::test
