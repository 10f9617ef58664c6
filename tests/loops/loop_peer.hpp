#pragma once
// What the loop tests share: a peer process forked before the test process creates any DDS participant
// (Fast DDS does not survive a fork), that plays the loop's neighbours over real DDS until it is killed;
// and the experiment moved to the test's own domains (participants come from dds::participant_options).
#include <unistd.h>

#include <functional>
#include <string>

#include "core/dds/participant.hpp"
#include "core/dds/process_lifecycle.hpp"
#include "core/experiment/experiment.hpp"
#include "core/util/subprocess.hpp"

namespace amb::test {

/// True the first time it is called in this process. A test that forks a peer must be the first to do so in
/// its process (Fast DDS threads do not survive a fork): ctest runs each test in its own process, a direct
/// run of the binary skips all but the first.
inline bool first_peer_in_process() {
  static bool first = true;
  const bool was = first;
  first = false;
  return was;
}

/// Forks the peer before the test process creates any participant; the peer runs `body` (a loop) until
/// the returned Subprocess is destroyed, which kills and reaps it.
inline Subprocess start_peer(const std::function<void()>& body) {
  return Subprocess::fork_function([body] {
    body();
    return 0;
  });
}

/// The experiment with its DDS domains and partition moved to the test's own (so that concurrent tests
/// and runs never meet), in `mode`.
inline experiment::Experiment loop_test_experiment(const std::string& file, const std::string& mode,
                                                   int base_domain) {
  experiment::Experiment e = experiment::load_experiment(file);
  e.mode = mode;
  e.dds.shore_domain = base_domain;
  e.dds.subsea_domain = base_domain + 1;
  e.dds.partition = "loop-test-" + std::to_string(getpid());
  return e;
}

}  // namespace amb::test
