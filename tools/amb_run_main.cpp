// amb-run: starts the four processes of one experiment as separate OS processes, waits for discovery,
// starts the experiment, supervises, stops everything cleanly and collects the run folder.
//
//   amb-run EXPERIMENT.toml [--out DIR] [--only rig,link,shore,monitor]
//
// Exit status: 0 when the run completed and summary.json says ok; 3 when a realtime run completed but the
// host did not sustain its rate (summary.json's realtime section); 1 when a process failed or the
// outcome cannot be determined (the message names the process); 2 for bad input.
#include <signal.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "core/dds/app.hpp"
#include "core/experiment/experiment.hpp"
#include "core/util/error.hpp"
#include "core/util/subprocess.hpp"
#include "tools/host_check.hpp"
#include "tools/run_table.hpp"

namespace {

// Between the start of two processes of a secured run (see the spawn loop).
constexpr auto kSecuredStartGap = std::chrono::milliseconds(300);

namespace fs = std::filesystem;
constexpr int kMaxRestarts = 3;  // per process and run ([run] restart)

struct Child {
  std::string name;     // "rig", "link", "shore", "monitor"
  std::string binary;   // "amb-rig", ...
  amb::Subprocess process;
  std::uint32_t state = amb::msg::kStateStarting;
  std::string message;
  std::vector<std::string> args;
  int restarts = 0;
  bool exited() const { return process.status().has_value(); }
  int status() const { return process.status().value_or(0); }
};

bool exited_ok(const Child& c) { return c.exited() && WIFEXITED(c.status()) && WEXITSTATUS(c.status()) == 0; }

amb::Subprocess spawn(const fs::path& binary, const std::vector<std::string>& args,
                      const fs::path& log_file) {
  std::vector<std::string> all{binary.string()};
  all.insert(all.end(), args.begin(), args.end());
  amb::SpawnOptions o;
  o.output_file = log_file.string();
  return amb::Subprocess::spawn(all, o);
}

/// [hardware]: the rig's counts of its sensor frames (the last "hardware health {...}" line of amb-rig.log)
/// and amb-io-sim's (io_sim.json), when this host has them, into summary.json as `hardware_counts`.
void merge_hardware_counts(const fs::path& out, nlohmann::json& summary) {
  nlohmann::json counts = nlohmann::json::object();
  std::ifstream rig_log(out / "amb-rig.log");
  const std::string tag = "amb-rig: hardware health ";
  for (std::string line; std::getline(rig_log, line);) {
    const auto at = line.find(tag);
    if (at != std::string::npos) counts["rig"] = nlohmann::json::parse(line.substr(at + tag.size()), nullptr, false);
  }
  if (std::ifstream board(out / "io_sim.json"); board) counts["board"] = nlohmann::json::parse(board, nullptr, false);
  if (counts.empty()) return;
  summary["hardware_counts"] = counts;
  std::ofstream(out / "summary.json") << summary.dump(2) << "\n";
}

/// `[run] host_check_s`: what this host gives a bare real-time loop at the rig's rate, probed before any of
/// the processes starts (host_check.json); merged after the run into summary.json as `host_check` and into
/// report.md, beside the run's own timing.
nlohmann::json check_host(const amb::experiment::Experiment& exp, const fs::path& out) {
  amb::HostProbeOptions o;
  o.seconds = exp.run.host_check_s;
  o.rate_hz = 1.0 / exp.sample_time_s;
  if (const auto it = exp.run.placement.find("rig"); it != exp.run.placement.end() && it->second.priority > 0)
    o.priority = it->second.priority;
  if (const auto it = exp.run.placement.find("rig"); it != exp.run.placement.end())
    o.idle_latency_us = it->second.idle_latency_us;  // the probe sees the host as the rig will
  spdlog::info("host check: probing this host for {:.1f} s at {:.0f} Hz before the run", o.seconds, o.rate_hz);
  const amb::HostProbe p = amb::probe_host(o);
  // A kernel memory monitor that is on is a cause the user can remove: said as a warning.
  for (const bool warn : {false, true}) {
    const std::string text = warn ? amb::tools::describe_damon(p) : amb::tools::describe_host_probe(p, false);
    for (std::istringstream lines(text); !lines.eof();) {
      std::string line;
      std::getline(lines, line);
      if (line.empty()) continue;
      if (warn)
        spdlog::warn("{}", line);
      else
        spdlog::info("{}", line);
    }
  }
  nlohmann::json j = amb::tools::host_probe_json(p);
  std::ofstream(out / "host_check.json") << j.dump(2) << "\n";
  j["text"] = amb::tools::describe_host_probe(p);
  return j;
}

void merge_host_check(const amb::experiment::Experiment& exp, const fs::path& out, nlohmann::json& summary,
                      nlohmann::json host) {
  std::string text = host.value("text", "");
  host.erase("text");
  // The empty loop's misses on the rig's CPUs (its placement, or every CPU) beside the rig loop's own.
  std::vector<int> rig_cpus;
  if (const auto it = exp.run.placement.find("rig"); it != exp.run.placement.end()) rig_cpus = it->second.cpus;
  double floor = 0.0;
  for (const auto& c : host["cpus"])
    if (rig_cpus.empty() || std::find(rig_cpus.begin(), rig_cpus.end(), c["cpu"].get<int>()) != rig_cpus.end())
      floor = std::max(floor, c["behind_schedule_fraction"].get<double>());
  host["rig_cpus_behind_schedule_fraction"] = floor;
  if (summary.contains("realtime") && summary["realtime"].contains("processes")) {
    const auto& rig = summary["realtime"]["processes"]["rig"];
    if (rig.is_object() && rig.contains("behind_schedule_fraction")) {
      const double behind = rig["behind_schedule_fraction"].get<double>();
      char line[256];
      std::snprintf(line, sizeof line,
                    "  the rig loop: %.3f %% of its steps behind schedule, the empty loop on its CPUs %.3f %%\n",
                    100.0 * behind, 100.0 * floor);
      text += line;
      spdlog::info("host check: the rig loop {:.3f} % of its steps behind schedule, an empty loop on its CPUs {:.3f} %",
                   100.0 * behind, 100.0 * floor);
    }
  }
  summary["host_check"] = host;
  std::ofstream(out / "summary.json") << summary.dump(2) << "\n";
  std::ofstream report(out / "report.md", std::ios::app);
  report << "\n## Host check (before the run)\n\n```\n" << text << "```\n";
}

void reap(std::vector<Child>& children) {
  for (auto& c : children) c.process.poll();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"amb-run: run one experiment as four processes over Fast DDS"};
  std::string experiment_file, out_dir, only = "rig,link,shore,monitor";
  double timeout_s = 0.0;
  app.add_option("experiment", experiment_file, "experiment TOML file")->required();
  app.add_option("--out", out_dir, "run folder (default runs/<experiment name>)");
  app.add_option("--only", only, "the processes to start here (multi-host: each host starts its share)");
  app.add_option("--timeout-s", timeout_s, "give up after this many wall seconds (default: from the duration)");
  std::vector<std::string> overlays;
  app.add_option("--overlay", overlays,
                 "partial experiment file merged onto the experiment (a fault of configs/faults/); repeatable");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : amb::kExitBadInput;
  }
  spdlog::set_pattern("[%H:%M:%S.%e] [amb-run] [%l] %v");
  amb::experiment::Experiment exp;
  try {
    exp = amb::experiment::load_experiment(experiment_file,
                                           std::vector<std::filesystem::path>(overlays.begin(), overlays.end()));
    amb::experiment::refuse_state_feedback(exp, "amb-run");
  } catch (const amb::ConfigError& e) {
    spdlog::error("{}", e.what());
    return amb::kExitBadInput;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return amb::kExitBadInput;
  }
  std::vector<Child> children;
  {
    const std::map<std::string, std::string> binaries{
        {"rig", "amb-rig"}, {"link", "amb-link"}, {"shore", "amb-shore"}, {"monitor", "amb-monitor"}};
    std::stringstream ss(only);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (!binaries.count(item)) {
        spdlog::error("--only: \"{}\" is not one of rig, link, shore, monitor", item);
        return amb::kExitBadInput;
      }
      Child c;
      c.name = item;
      c.binary = binaries.at(item);
      children.push_back(std::move(c));
    }
  }
  // DDS Security: the identity of every process started here and amb-run's own, checked before any process
  // starts (nothing half-secured; on several hosts each holds only the identities it starts).
  amb::dds::SecurityFiles run_identity;
  if (!exp.dds.security_dir.empty()) {
    try {
      // The domains each joins: rig subsea, shore shore, link, monitor and amb-run both.
      auto check = [&](const std::string& id) {
        amb::dds::SecurityFiles f = amb::dds::load_security_files(exp.dds.security_dir, id);
        if (id != "shore") amb::dds::check_domain_granted(f, exp.dds.subsea_domain, "dds.subsea_domain");
        if (id != "rig") amb::dds::check_domain_granted(f, exp.dds.shore_domain, "dds.shore_domain");
        return f;
      };
      for (const Child& c : children) check(c.name);
      run_identity = check("run");
    } catch (const amb::ConfigError& e) {
      spdlog::error("{}", e.what());
      return amb::kExitBadInput;
    }
    spdlog::info("DDS Security on: identities and permissions from {}", exp.dds.security_dir);
  }
  // The placement of the processes started here: CPUs this host has (each process applies its own entry).
  {
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    sched_getaffinity(0, sizeof(allowed), &allowed);
    for (const Child& c : children) {
      const auto it = exp.run.placement.find(c.name);
      if (it == exp.run.placement.end()) continue;
      for (int cpu : it->second.cpus) {
        if (!CPU_ISSET(cpu, &allowed)) {
          spdlog::error("run.placement.{}.cpus = {}: CPU {} is not available on this host (it has {})", c.name,
                        cpu, cpu, CPU_COUNT(&allowed));
          return amb::kExitBadInput;
        }
      }
      const amb::experiment::Placement& p = it->second;
      std::string cpus;
      for (int cpu : p.cpus) cpus += (cpus.empty() ? "" : ",") + std::to_string(cpu);
      spdlog::info("placement of {}: CPUs {}, {}{}", c.binary, cpus.empty() ? "all" : cpus, p.policy,
                   p.policy == "other" ? ""
                                       : " loop " + std::to_string(p.priority) + ", Fast DDS threads " +
                                             std::to_string(p.dds_priority));
    }
  }
  amb::dds::install_stop_signals();
  const fs::path out = out_dir.empty() ? fs::path("runs") / exp.name : fs::path(out_dir);
  fs::create_directories(out);
  const fs::path resolved = fs::absolute(out / "config.resolved.toml");
  std::ofstream(resolved) << amb::experiment::resolved_toml(exp);
  std::remove((out / "summary.json").c_str());
  nlohmann::json host_check;
  if (exp.run.host_check_s > 0.0) host_check = check_host(exp, out);
  const std::string partition =
      exp.dds.partition.empty() ? "amb-" + std::to_string(getpid()) + "-" + std::to_string(amb::dds::monotonic_ns() % 1000000007)
                                : exp.dds.partition;
  const fs::path bin_dir = fs::canonical("/proc/self/exe").parent_path();

  int result = 0;
  std::string failure;
  amb::Subprocess io_sim;  // amb-io-sim, for [hardware] kind = "udp_io"
  try {
    amb::dds::ParticipantOptions o;
    o.qos_file = exp.dds.qos_file;
    o.partition = partition;
    o.initial_peers = exp.dds.initial_peers;
    o.discovery_server = exp.dds.discovery_server;
    o.security = run_identity;
    o.domain = exp.dds.subsea_domain;
    o.name = "amb-run-subsea";
    amb::dds::Participant subsea(o);
    o.domain = exp.dds.shore_domain;
    o.name = "amb-run-shore";
    amb::dds::Participant shore(o);
    amb::dds::Reader<amb::msg::ProcessStatePubSubType> state_subsea(subsea, amb::dds::kProcessStateTopic, "state");
    amb::dds::Reader<amb::msg::ProcessStatePubSubType> state_shore(shore, amb::dds::kProcessStateTopic, "state");
    amb::dds::Writer<amb::msg::ExperimentControlPubSubType> control_subsea(subsea, amb::dds::kExperimentControlTopic, "state");
    amb::dds::Writer<amb::msg::ExperimentControlPubSubType> control_shore(shore, amb::dds::kExperimentControlTopic, "state");

    // [hardware] kind = "udp_io" with io_sim.start: the board emulator first, beside the rig (it is no DDS
    // process: it serves until the end of the run, then writes io_sim.json into the run folder).
    const bool rig_here = std::any_of(children.begin(), children.end(), [](const Child& c) { return c.name == "rig"; });
    if (exp.hardware.kind == "udp_io" && exp.hardware.io_sim.start && rig_here) {
      io_sim = spawn(bin_dir / "amb-io-sim", {"--config", resolved.string(), "--out", fs::absolute(out).string()},
                     out / "amb-io-sim.log");
      spdlog::info("started amb-io-sim (pid {}), log {}", io_sim.pid(), (out / "amb-io-sim.log").string());
    }
    for (auto& c : children) {
      std::vector<std::string> args{"--config", resolved.string(), "--partition", partition};
      if (c.name == "monitor") args.insert(args.end(), {"--out", fs::absolute(out).string()});
      c.args = args;
      c.process = spawn(bin_dir / c.binary, args, out / (c.binary + ".log"));
      spdlog::info("started {} (pid {}), log {}", c.binary, c.process.pid(),
                   (out / (c.binary + ".log")).string());
      // Secured, one process at a time: with four started together, Fast DDS 2.9 left the monitor's log
      // readers unmatched in 1 run of 8; 300 ms apart, in 0 of 10 lockstep and 1 of 4 realtime runs (README,
      // "DDS Security", known problem).
      if (run_identity.enabled() && &c != &children.back()) std::this_thread::sleep_for(kSecuredStartGap);
    }
    auto read_states = [&] {
      amb::msg::ProcessState s;
      for (auto* r : {&state_subsea, &state_shore}) {
        while (r->take(s)) {
          for (auto& c : children) {
            if (c.name == s.process() && s.rig_id() == exp.rig_id) {
              c.state = s.state();
              c.message = s.message();
            }
          }
        }
      }
    };
    auto send = [&](std::uint32_t command) {
      static std::uint64_t seq = 0;
      amb::msg::ExperimentControl m;
      m.rig_id(exp.rig_id);
      m.command(command);
      m.seq(++seq);
      control_subsea.write(m);
      control_shore.write(m);
    };
    auto first_failure = [&]() -> std::string {
      for (auto& c : children) {
        if (c.exited() && !exited_ok(c))
          return c.binary + " failed (" + amb::describe_wait_status(c.status()) + "); see " +
                 (out / (c.binary + ".log")).string();
        if (c.state == amb::msg::kStateFailed) return c.binary + " reported failure: " + c.message;
        if (c.exited() && c.state != amb::msg::kStateDone)
          return c.binary + " exited before finishing (" + amb::describe_wait_status(c.status()) + ")";
      }
      return "";
    };

    // 1. Discovery: every local process ready.
    const auto t_start = std::chrono::steady_clock::now();
    bool all_ready = false;
    while (!all_ready && failure.empty()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      reap(children);
      read_states();
      failure = first_failure();
      all_ready = std::all_of(children.begin(), children.end(), [](const Child& c) { return c.state >= amb::msg::kStateReady; });
      if (std::chrono::steady_clock::now() - t_start > std::chrono::seconds(60)) {
        std::string waiting;
        for (auto& c : children) {
          if (c.state < amb::msg::kStateReady) waiting += " " + c.binary;
        }
        failure = "discovery did not complete within 60 s; not ready:" + waiting;
      }
      if (amb::dds::stop_requested().load()) failure = "interrupted";
    }
    // 2. Run.
    if (failure.empty()) {
      spdlog::info("all processes ready after {:.2f} s; starting {} ({} mode, {} s, loop delay {} samples)",
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count(), exp.name, exp.mode,
                   exp.duration_s, exp.loop_steps);
      send(amb::msg::kControlStart);
      const double limit_s = timeout_s > 0 ? timeout_s : (exp.mode == "lockstep" ? 120.0 + 60.0 * exp.duration_s : 60.0 + 2.0 * exp.duration_s);
      const auto t_run = std::chrono::steady_clock::now();
      const bool have_monitor = std::any_of(children.begin(), children.end(), [](const Child& c) { return c.name == "monitor"; });
      while (failure.empty()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        reap(children);
        read_states();
        // [run] restart: a process that died mid-run starts again; it joins the running experiment (the
        // START is transient-local) while the rig holds on its fallback.
        for (auto& c : children) {
          if (!c.exited() || c.state == amb::msg::kStateDone || c.restarts >= kMaxRestarts ||
              std::find(exp.run.restart.begin(), exp.run.restart.end(), c.name) == exp.run.restart.end())
            continue;
          ++c.restarts;
          const fs::path log = out / (c.binary + ".restart" + std::to_string(c.restarts) + ".log");
          spdlog::warn("{} died mid-run ({}); starting it again (restart {} of at most {}), log {}", c.binary,
                       amb::describe_wait_status(c.status()), c.restarts, kMaxRestarts, log.string());
          std::vector<std::string> args = c.args;
          // A new monitor keeps its predecessor's log and logs on (monitor/monitor_app.hpp).
          if (c.name == "monitor") args.insert(args.end(), {"--resumed", std::to_string(c.restarts)});
          c.process = spawn(bin_dir / c.binary, args, log);
          c.state = amb::msg::kStateStarting;
        }
        failure = first_failure();
        const bool done = have_monitor ? std::any_of(children.begin(), children.end(), [](const Child& c) {
          return c.name == "monitor" && c.state == amb::msg::kStateDone;
        })
                                       : std::all_of(children.begin(), children.end(), [](const Child& c) {
                                           return c.state == amb::msg::kStateDone;
                                         });
        if (done) break;
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t_run).count() > limit_s) {
          failure = "the run did not finish within " + std::to_string(static_cast<int>(limit_s)) + " s";
        }
        if (amb::dds::stop_requested().load()) failure = "interrupted";
      }
    }
    // 3. Stop: STOP to everybody (the monitor then flushes its log and writes what it has). A host without
    // the monitor (multi-host, --only) leaves that to the monitor's host unless something failed here: its
    // processes keep serving until the monitor has every sample, and they exit on that host's STOP.
    const bool monitor_here = std::any_of(children.begin(), children.end(), [](const Child& c) { return c.name == "monitor"; });
    const bool stop_here = monitor_here || !failure.empty();
    if (stop_here) send(amb::msg::kControlStop);
    const auto t_stop = std::chrono::steady_clock::now();
    const auto stop_wait = std::chrono::seconds(stop_here ? 20 : 120);
    while (std::chrono::steady_clock::now() - t_stop < stop_wait) {
      if (!stop_here && amb::dds::stop_requested().load()) break;
      read_states();  // a process that reports done just before it stops has finished
      reap(children);
      if (std::all_of(children.begin(), children.end(), [](const Child& c) { return c.exited(); })) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    for (auto& c : children) {
      if (!c.exited()) {
        spdlog::warn("{} did not stop; sending SIGTERM", c.binary);
        c.process.kill(SIGTERM);
      }
    }
    const auto t_term = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t_term < std::chrono::seconds(10)) {
      reap(children);
      if (std::all_of(children.begin(), children.end(), [](const Child& c) { return c.exited(); })) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    for (auto& c : children) {
      if (!c.exited()) {
        c.process.kill(SIGKILL);
        c.process.wait();
        if (failure.empty()) failure = c.binary + " had to be killed";
      }
    }
    if (failure.empty()) failure = first_failure();
  } catch (const std::exception& e) {
    failure = std::string("amb-run: ") + e.what();
    for (auto& c : children) {
      c.process.kill(SIGTERM);
    }
    for (auto& c : children) {
      c.process.wait();
    }
  }
  if (io_sim.pid() > 0) {  // the board emulator outlives the rig (the rig's last frame zeroes its outputs)
    io_sim.kill(SIGTERM);
    io_sim.wait();
    spdlog::info("amb-io-sim: {}", io_sim.status() ? amb::describe_wait_status(*io_sim.status()) : "?");
  }
  for (auto& c : children)
    spdlog::info("{}: {}", c.binary, c.exited() ? amb::describe_wait_status(c.status()) : "not started");

  const fs::path summary_file = out / "summary.json";
  if (!fs::exists(summary_file)) {
    if (std::any_of(children.begin(), children.end(), [](const Child& c) { return c.name == "monitor"; })) {
      spdlog::error("{}", failure.empty() ? "no summary.json was written: the outcome cannot be determined" : failure);
      return amb::kExitRunFailed;
    }
  } else {
    std::ifstream in(summary_file);
    nlohmann::json summary;
    try {
      in >> summary;
      if (!exp.hardware.simulated()) merge_hardware_counts(out, summary);
      if (!host_check.is_null()) merge_host_check(exp, out, summary, host_check);
      amb::tools::print_result_table(summary);
      if (!summary.value("ok", false)) {
        // Only the realtime verdict failed: say so apart from a failed run.
        const auto reasons = summary.value("not_ok_reasons", nlohmann::json::array());
        const bool only_realtime =
            reasons.size() == 1 && reasons[0].get<std::string>().rfind("realtime not sustained", 0) == 0;
        result = only_realtime ? amb::kExitRealtimeNotSustained : amb::kExitRunFailed;
        for (const auto& r : reasons) spdlog::warn("not ok: {}", r.get<std::string>());
      }
    } catch (const std::exception& e) {
      spdlog::error("cannot read {}: {}", summary_file.string(), e.what());
      result = amb::kExitRunFailed;
    }
  }
  if (!failure.empty()) {
    spdlog::error("{}", failure);
    return amb::kExitRunFailed;
  }
  spdlog::info("run folder: {}", out.string());
  return result;
}
