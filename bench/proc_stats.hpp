#pragma once
// What the benchmarks read from /proc about another process (Linux only).
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

namespace amb::bench {

/// utime + stime in seconds from a /proc stat file (fields 14 and 15); NAN if it cannot be read.
inline double stat_file_cpu_s(const std::string& path) {
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');  // the command name may contain spaces and parentheses
  if (close == std::string::npos) return NAN;
  std::istringstream fields(text.substr(close + 2));
  std::string f;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && fields >> f; ++i) {
    if (i == 14) utime = std::stod(f);
    if (i == 15) stime = std::stod(f);
  }
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// utime + stime of a process in seconds (/proc/PID/stat); NAN if it is gone.
inline double process_cpu_s(pid_t pid) { return stat_file_cpu_s("/proc/" + std::to_string(pid) + "/stat"); }

/// utime + stime of one thread of a process in seconds (/proc/PID/task/TID/stat); NAN if it is gone.
inline double thread_cpu_s(pid_t pid, pid_t tid) {
  return stat_file_cpu_s("/proc/" + std::to_string(pid) + "/task/" + std::to_string(tid) + "/stat");
}

}  // namespace amb::bench
