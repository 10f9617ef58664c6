#pragma once
// What the loop tests share: a peer process forked before the test process creates any DDS participant
// (Fast DDS does not survive a fork), that plays the loop's neighbours over real DDS until it is killed;
// and the participant options of the test domain.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <functional>
#include <stdexcept>
#include <string>

#include "core/dds/participant.hpp"
#include "core/experiment/experiment.hpp"

namespace amb::test {

class PeerProcess {
 public:
  /// Forks; the child runs `body` (which should loop until killed) and exits.
  explicit PeerProcess(const std::function<void()>& body) {
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      body();
      _exit(0);
    }
  }
  ~PeerProcess() {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  PeerProcess(const PeerProcess&) = delete;
  PeerProcess& operator=(const PeerProcess&) = delete;

 private:
  pid_t pid_ = -1;
};

/// The experiment with its DDS domains and partition moved to the test's own (so that concurrent tests
/// and runs never meet), in `mode`.
inline experiment::Experiment loop_test_experiment(const std::string& file, const std::string& mode, int base_domain) {
  experiment::Experiment e = experiment::load_experiment(file);
  e.mode = mode;
  e.dds.shore_domain = base_domain;
  e.dds.subsea_domain = base_domain + 1;
  e.dds.partition = "loop-test-" + std::to_string(getpid());
  return e;
}

inline dds::ParticipantOptions peer_options(const experiment::Experiment& e, int domain, const std::string& name) {
  dds::ParticipantOptions o;
  o.domain = domain;
  o.qos_file = e.dds.qos_file;
  o.name = name;
  o.partition = e.dds.partition;
  return o;
}

}  // namespace amb::test
