// The subprocess helper: exit statuses, output redirection, working directory, environment, timeouts,
// signals, a forked function, and the error for a program that cannot be started.
#include "core/util/subprocess.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("amb_subprocess_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Subprocess, ReportsTheExitCode) {
  amb::Subprocess p = amb::Subprocess::spawn({"/bin/sh", "-c", "exit 7"});
  const int st = p.wait();
  EXPECT_EQ(amb::exit_code(st), 7);
  EXPECT_EQ(amb::describe_wait_status(st), "exit status 7");
  EXPECT_FALSE(p.running());
  EXPECT_EQ(p.status(), st);
}

TEST(Subprocess, SendsStdoutAndStderrToTheFileInTheWorkingDirectoryWithTheEnvironment) {
  const fs::path dir = temp_dir("out");
  fs::create_directories(dir / "sub");
  amb::SpawnOptions o;
  o.output_file = (dir / "out.log").string();
  o.working_directory = (dir / "sub").string();
  o.search_path = true;
  o.environment = {"AMB_SUBPROCESS_TEST=hello"};
  // stdin is /dev/null: `cat` ends at once.
  amb::Subprocess p =
      amb::Subprocess::spawn({"sh", "-c", "echo out $AMB_SUBPROCESS_TEST; pwd; echo err >&2; cat"}, o);
  EXPECT_EQ(amb::exit_code(p.wait()), 0);
  EXPECT_EQ(read_file(dir / "out.log"), "out hello\n" + fs::canonical(dir / "sub").string() + "\nerr\n");
  fs::remove_all(dir);
}

TEST(Subprocess, AProgramThatCannotStartThrowsNamingIt) {
  try {
    amb::Subprocess::spawn({"/nonexistent/amb-no-such-program"});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot start /nonexistent/amb-no-such-program"), std::string::npos)
        << e.what();
  }
  amb::SpawnOptions o;
  o.search_path = true;
  EXPECT_THROW(amb::Subprocess::spawn({"amb-no-such-program-on-path"}, o), std::runtime_error);
  o.search_path = false;
  o.working_directory = "/nonexistent/dir";
  EXPECT_THROW(amb::Subprocess::spawn({"/bin/true"}, o), std::runtime_error);
}

TEST(Subprocess, WaitForTimesOutThenKillEndsTheChild) {
  amb::Subprocess p = amb::Subprocess::spawn({"/bin/sleep", "30"});
  EXPECT_TRUE(p.running());
  EXPECT_FALSE(p.poll().has_value());
  EXPECT_FALSE(p.wait_for(50ms).has_value());
  p.kill(SIGTERM);
  const auto st = p.wait_for(10s);
  ASSERT_TRUE(st.has_value());
  EXPECT_TRUE(WIFSIGNALED(*st));
  EXPECT_EQ(WTERMSIG(*st), SIGTERM);
  EXPECT_EQ(amb::exit_code(*st), -1);
}

TEST(Subprocess, StopEscalatesToSigkillForAChildThatIgnoresSigterm) {
  amb::Subprocess p = amb::Subprocess::spawn({"/bin/sh", "-c", "trap '' TERM; exec sleep 30"});
  std::this_thread::sleep_for(
      100ms);  // the trap is set (and kept by the exec'd sleep: ignored stays ignored)
  const int st = p.stop(10ms, 100ms);
  EXPECT_TRUE(WIFSIGNALED(st));
  EXPECT_EQ(WTERMSIG(st), SIGKILL);
}

TEST(Subprocess, ForkFunctionExitsWithTheFunctionsValue) {
  amb::Subprocess p = amb::Subprocess::fork_function([] { return 5; });
  EXPECT_EQ(amb::exit_code(p.wait()), 5);
  amb::Subprocess t = amb::Subprocess::fork_function([]() -> int { throw std::runtime_error("x"); });
  EXPECT_EQ(amb::exit_code(t.wait()), 127);
}

TEST(Subprocess, DestroyingARunningChildKillsAndReapsIt) {
  pid_t pid = -1;
  {
    amb::Subprocess p = amb::Subprocess::spawn({"/bin/sleep", "30"});
    pid = p.pid();
    amb::Subprocess moved = std::move(p);
    EXPECT_FALSE(p.running());
    EXPECT_TRUE(moved.running());
  }
  // Reaped: no such child any more.
  EXPECT_EQ(::waitpid(pid, nullptr, WNOHANG), -1);
  EXPECT_EQ(errno, ECHILD);
}

}  // namespace
