#pragma once
// The skeleton every process of a distributed run shares (amb-rig, amb-shore, amb-link, amb-monitor):
//
//   dds::ProcessLifecycle life("rig", e.rig_id, dp);   // announces STARTING
//   if (!life.discover(matched, describe)) return 1;    // every endpoint matched, or FAILED after 30 s
//   life.ready();                                       // READY: amb-run may start
//   if (!life.wait_start()) return 1;                   // RUNNING on START, FAILED without one
//   ... the experiment ...
//   life.done(rc, step);  life.linger();                // DONE / FAILED, then stay until amb-run says stop
//
// and the participant options a process derives from the experiment's [dds] table.
#include <spdlog/spdlog.h>

#include <chrono>
#include <functional>
#include <string>
#include <thread>

#include "core/dds/app.hpp"
#include "core/experiment/experiment.hpp"

namespace amb::dds {

/// The participant of `name` in `domain`, as the experiment's [dds] table says (a non-empty `partition`
/// overrides dds.partition: amb-run gives each run its own). Throws ConfigError for a bad security file.
inline ParticipantOptions participant_options(const experiment::Experiment& e, int domain,
                                              const std::string& name, const std::string& partition) {
  ParticipantOptions o;
  o.domain = domain;
  o.qos_file = e.dds.qos_file;
  o.name = name;
  o.partition = partition.empty() ? e.dds.partition : partition;
  o.initial_peers = e.dds.initial_peers;
  o.discovery_server = e.dds.discovery_server;
  // dds.security_dir: the process's own identity, the word after "amb-" of its name (checked here, so a
  // bad file stops the process before it joins a domain).
  if (!e.dds.security_dir.empty()) {
    o.security = load_security_files(e.dds.security_dir, identity_of_participant(name));
    check_domain_granted(o.security, domain,
                         domain == e.dds.subsea_domain ? "dds.subsea_domain" : "dds.shore_domain");
  }
  return o;
}

class ProcessLifecycle {
 public:
  /// Announces on `control_domain` (where amb-run's experiment control is read) and on `other` too if given.
  ProcessLifecycle(std::string process, std::uint32_t rig_id, Participant& control_domain,
                   Participant* other = nullptr)
      : process_(std::move(process)),
        announcer_(process_, rig_id, control_domain, other),
        control_(control_domain, rig_id) {
    announcer_.announce(amb::msg::kStateStarting);
  }

  /// Waits until `matched()` (the process's endpoints found their peers). On a timeout logs `describe()`
  /// and announces FAILED. Not real-time safe.
  bool discover(const std::function<bool()>& matched, const std::function<std::string()>& describe,
                std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
    if (wait_until(matched, timeout)) return true;
    spdlog::error("amb-{}: discovery timed out ({})", process_, describe());
    announcer_.announce(amb::msg::kStateFailed, 0, "discovery timed out");
    return false;
  }

  void ready() { announcer_.announce(amb::msg::kStateReady); }

  /// Blocks until amb-run's START (announces RUNNING) or a stop or the timeout (announces FAILED).
  bool wait_start(std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    if (!control_.wait_start(timeout)) {
      spdlog::error("amb-{}: no START from amb-run", process_);
      announcer_.announce(amb::msg::kStateFailed, 0, "no start");
      return false;
    }
    announcer_.announce(amb::msg::kStateRunning);
    return true;
  }

  /// DONE for exit status 0, FAILED otherwise.
  void done(int rc, std::uint64_t step = 0, const std::string& message = "") {
    announcer_.announce(rc == 0 ? amb::msg::kStateDone : amb::msg::kStateFailed, step, message);
  }

  /// Stays until amb-run says stop (or a signal), so that late readers still see the final state.
  void linger() {
    while (!stop_requested().load()) {
      control_.poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  /// Takes pending experiment control (a STOP sets stop_requested()). Not real-time safe: call it from
  /// housekeeping, not from a loop.
  void poll_control() { control_.poll(); }

  ProcessAnnouncer& announcer() { return announcer_; }

 private:
  std::string process_;
  ProcessAnnouncer announcer_;
  ControlListener control_;
};

}  // namespace amb::dds
