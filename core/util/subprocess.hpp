#pragma once
// Child processes: start one (a program with its argv, or a function in a forked copy of this process),
// poll it, wait for it with a timeout, signal it. The one helper behind amb-run's four processes, the run
// folder's gnuplot, the benchmarks' second processes and the tests that need one.
//
// Wait statuses are those of waitpid(2): read them with WIFEXITED / WEXITSTATUS / WIFSIGNALED, or
// describe_wait_status().
#include <sys/types.h>

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace amb {

struct SpawnOptions {
  /// stdout and stderr both go to this file (created or truncated, opened before the child changes its
  /// working directory); empty: inherited.
  std::string output_file;
  /// stdin reads /dev/null; false: inherited.
  bool null_stdin = true;
  /// The child's working directory; empty: this process's.
  std::string working_directory;
  /// argv[0] is looked up on PATH when it holds no '/' (as a shell would).
  bool search_path = false;
  /// "NAME=value" entries set in the child's environment on top of (or replacing) this process's.
  std::vector<std::string> environment;
  /// The child gets SIGTERM when this process dies (Linux PR_SET_PDEATHSIG), so it never outlives it.
  bool terminate_with_parent = false;
};

/// One child process, move-only. A child still running when its Subprocess is destroyed is killed
/// (SIGKILL) and reaped, so none outlives its owner by accident and none stays a zombie.
class Subprocess {
 public:
  /// Starts argv[0] with the arguments argv. Throws std::runtime_error "cannot start PROGRAM: REASON" when
  /// it cannot be started (not found, not executable, output file not writable, bad working directory).
  static Subprocess spawn(const std::vector<std::string>& argv, const SpawnOptions& options = {});
  /// Runs `body` in a forked copy of this process, which then exits with body's return value (127 when
  /// it throws) without running this process's exit handlers. Only the calling thread is copied: call it
  /// before this process starts threads of its own (DDS participants). Throws std::runtime_error if fork
  /// fails.
  static Subprocess fork_function(const std::function<int()>& body);

  Subprocess() = default;  // no process
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;
  Subprocess(Subprocess&& other) noexcept;
  Subprocess& operator=(Subprocess&& other) noexcept;
  ~Subprocess();

  /// The process id; -1 when none was started.
  pid_t pid() const { return pid_; }
  /// Started and not yet reaped.
  bool running() const { return pid_ > 0 && !status_.has_value(); }
  /// The wait status once the child has been reaped.
  std::optional<int> status() const { return status_; }

  /// Does not block: the wait status if the child has exited (it is reaped then), else nullopt.
  std::optional<int> poll();
  /// Waits up to `timeout` for the child to exit: its wait status, or nullopt when it still runs (at once
  /// when no process was started).
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  /// Waits until the child exits: its wait status (-1 when no process was started).
  int wait();
  /// Sends `signal` to the child; nothing once it has been reaped.
  void kill(int signal);
  /// Waits up to `grace` for the child to exit, then sends SIGTERM and waits up to `term_grace`, then
  /// sends SIGKILL. Returns the wait status (-1 when no process was started).
  int stop(std::chrono::milliseconds grace, std::chrono::milliseconds term_grace);

 private:
  explicit Subprocess(pid_t pid) : pid_(pid) {}
  pid_t pid_ = -1;
  std::optional<int> status_;
};

/// "exit status N", "killed by signal NAME" or "unknown status" for a wait status.
std::string describe_wait_status(int status);
/// The exit code of a child that exited normally, -1 otherwise (killed by a signal).
int exit_code(int status);

}  // namespace amb
