// Child processes (see subprocess.hpp). fork + execve rather than posix_spawn: the child may need
// PR_SET_PDEATHSIG, which posix_spawn cannot set. Everything the child uses (argv, envp, file
// descriptors) is prepared before the fork, so that the child calls only async-signal-safe functions
// and is safe in a multithreaded parent. A close-on-exec pipe carries errno back when execve fails, so a
// program that cannot be started is an exception in the parent, as with posix_spawn.
#include "core/util/subprocess.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <utility>

extern char** environ;

namespace amb {
namespace {

std::runtime_error start_error(const std::string& program, const std::string& reason) {
  return std::runtime_error("cannot start " + program + ": " + reason);
}

/// argv[0] as execve needs it: a path. Throws when it is not found on PATH.
std::string resolve_program(const std::string& program, bool search_path) {
  if (!search_path || program.find('/') != std::string::npos) return program;
  const char* env_path = std::getenv("PATH");
  const std::string path =
      env_path != nullptr && *env_path != '\0' ? env_path : "/usr/local/bin:/usr/bin:/bin";
  std::size_t from = 0;
  while (from <= path.size()) {
    const std::size_t to = std::min(path.find(':', from), path.size());
    const std::string dir = to > from ? path.substr(from, to - from) : ".";
    const std::string candidate = dir + "/" + program;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
    from = to + 1;
  }
  throw start_error(program, "not found on PATH");
}

/// This process's environment with `overrides` ("NAME=value") set on top.
std::vector<std::string> child_environment(const std::vector<std::string>& overrides) {
  std::vector<std::string> env;
  auto name_of = [](const std::string& entry) { return entry.substr(0, entry.find('=')); };
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string entry(*e);
    bool replaced = false;
    for (const std::string& o : overrides) replaced = replaced || name_of(o) == name_of(entry);
    if (!replaced) env.push_back(entry);
  }
  env.insert(env.end(), overrides.begin(), overrides.end());
  return env;
}

std::vector<char*> pointers(std::vector<std::string>& strings) {
  std::vector<char*> p;
  p.reserve(strings.size() + 1);
  for (std::string& s : strings) p.push_back(s.data());
  p.push_back(nullptr);
  return p;
}

/// Reports errno to the parent through `fd` and exits; async-signal-safe.
[[noreturn]] void child_fail(int fd) {
  const int err = errno;
  [[maybe_unused]] const ssize_t w = ::write(fd, &err, sizeof err);
  ::_exit(127);
}

void close_if_open(int fd) {
  if (fd >= 0) ::close(fd);
}

}  // namespace

Subprocess Subprocess::spawn(const std::vector<std::string>& argv, const SpawnOptions& options) {
  if (argv.empty()) throw std::invalid_argument("Subprocess::spawn: argv is empty");
  const std::string program = resolve_program(argv[0], options.search_path);
  std::vector<std::string> args = argv;
  std::vector<std::string> env = child_environment(options.environment);
  std::vector<char*> arg_ptrs = pointers(args);
  std::vector<char*> env_ptrs = pointers(env);

  int out_fd = -1;
  if (!options.output_file.empty()) {
    out_fd = ::open(options.output_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (out_fd < 0) throw start_error(argv[0], options.output_file + ": " + std::strerror(errno));
  }
  int in_fd = -1;
  if (options.null_stdin) {
    in_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (in_fd < 0) {
      const int err = errno;
      close_if_open(out_fd);
      throw start_error(argv[0], std::string("/dev/null: ") + std::strerror(err));
    }
  }
  int report[2];
  if (::pipe2(report, O_CLOEXEC) != 0) {
    const int err = errno;
    close_if_open(out_fd);
    close_if_open(in_fd);
    throw start_error(argv[0], std::string("pipe: ") + std::strerror(err));
  }
  const pid_t parent = ::getpid();
  const char* cwd = options.working_directory.empty() ? nullptr : options.working_directory.c_str();
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (options.terminate_with_parent) {
      if (::prctl(PR_SET_PDEATHSIG, SIGTERM) != 0) child_fail(report[1]);
      if (::getppid() != parent) ::_exit(1);  // the parent died before prctl
    }
    // dup2 leaves the new descriptor open across execve (no close-on-exec flag).
    if (in_fd >= 0 && ::dup2(in_fd, STDIN_FILENO) < 0) child_fail(report[1]);
    if (out_fd >= 0 && (::dup2(out_fd, STDOUT_FILENO) < 0 || ::dup2(out_fd, STDERR_FILENO) < 0))
      child_fail(report[1]);
    if (cwd != nullptr && ::chdir(cwd) != 0) child_fail(report[1]);
    ::execve(program.c_str(), arg_ptrs.data(), env_ptrs.data());
    child_fail(report[1]);
  }
  const int fork_errno = errno;
  ::close(report[1]);
  close_if_open(out_fd);
  close_if_open(in_fd);
  if (pid < 0) {
    ::close(report[0]);
    throw start_error(argv[0], std::string("fork: ") + std::strerror(fork_errno));
  }
  int child_errno = 0;
  ssize_t got = 0;
  do {
    got = ::read(report[0], &child_errno, sizeof child_errno);
  } while (got < 0 && errno == EINTR);
  ::close(report[0]);
  Subprocess child(pid);
  if (got == static_cast<ssize_t>(sizeof child_errno)) {
    child.wait();
    throw start_error(argv[0], std::strerror(child_errno));
  }
  return child;
}

Subprocess Subprocess::fork_function(const std::function<int()>& body) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    int rc = 127;
    try {
      rc = body();
    } catch (...) {
    }
    ::_exit(rc);
  }
  return Subprocess(pid);
}

Subprocess::Subprocess(Subprocess&& other) noexcept
    : pid_(std::exchange(other.pid_, -1)), status_(std::exchange(other.status_, std::nullopt)) {}

Subprocess& Subprocess::operator=(Subprocess&& other) noexcept {
  if (this != &other) {
    if (running()) {
      kill(SIGKILL);
      wait();
    }
    pid_ = std::exchange(other.pid_, -1);
    status_ = std::exchange(other.status_, std::nullopt);
  }
  return *this;
}

Subprocess::~Subprocess() {
  if (running()) {
    kill(SIGKILL);
    wait();
  }
}

std::optional<int> Subprocess::poll() {
  if (!running()) return status_;
  int st = 0;
  pid_t r = 0;
  do {
    r = ::waitpid(pid_, &st, WNOHANG);
  } while (r < 0 && errno == EINTR);
  if (r == pid_) status_ = st;
  if (r < 0) status_ = -1;  // not our child any more (reaped elsewhere): nothing left to wait for
  return status_;
}

std::optional<int> Subprocess::wait_for(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return std::nullopt;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!poll().has_value()) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return std::nullopt;
    std::this_thread::sleep_for(
        std::min<std::chrono::steady_clock::duration>(deadline - now, std::chrono::milliseconds(10)));
  }
  return status_;
}

int Subprocess::wait() {
  if (!running()) return status_.value_or(-1);
  int st = 0;
  pid_t r = 0;
  do {
    r = ::waitpid(pid_, &st, 0);
  } while (r < 0 && errno == EINTR);
  status_ = r == pid_ ? st : -1;
  return *status_;
}

void Subprocess::kill(int signal) {
  if (running()) ::kill(pid_, signal);
}

int Subprocess::stop(std::chrono::milliseconds grace, std::chrono::milliseconds term_grace) {
  if (pid_ <= 0) return -1;
  if (const auto st = wait_for(grace)) return *st;
  kill(SIGTERM);
  if (const auto st = wait_for(term_grace)) return *st;
  kill(SIGKILL);
  return wait();
}

std::string describe_wait_status(int status) {
  if (WIFEXITED(status)) return "exit status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
  return "unknown status";
}

int exit_code(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }

}  // namespace amb
