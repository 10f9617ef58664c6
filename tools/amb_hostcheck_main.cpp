// amb-hostcheck: what this host gives a real-time loop (core/util/host_probe.hpp), before a realtime run.
//
//   amb-hostcheck [--seconds 10] [--rate-hz 6000 | --rig-file configs/rigs/rotor_6khz.toml] [--priority 60]
//                 [--cpus 0,1] [--idle-latency-us 0] [--interruptions-s 2] [--json FILE]
//
// After the periodic probe, a busy thread per CPU for --interruptions-s shows what takes the CPU from a
// running loop (how often, how long, how regularly): on a VM, the hypervisor's own schedule.
//
// Exit status: 0 when every CPU kept at least 99.9 % of the wake-ups on schedule, 3 when not, 2 for bad
// options.
#include <spdlog/spdlog.h>
#include <toml++/toml.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <fstream>
#include <iostream>

#include "core/util/cpu_idle_latency.hpp"
#include "tools/host_check.hpp"

int main(int argc, char** argv) {
  CLI::App app{"amb-hostcheck: how late this host wakes a bare real-time loop, per CPU"};
  amb::HostProbeOptions o;
  std::string rig_file, json_file;
  app.add_option("--seconds", o.seconds, "how long to probe")->check(CLI::Range(0.1, 3600.0));
  app.add_option("--rate-hz", o.rate_hz, "the loop's rate")->check(CLI::Range(1.0, 100000.0));
  app.add_option("--rig-file", rig_file, "take the rate from this rig file's sample_rate_hz");
  app.add_option("--priority", o.priority, "SCHED_FIFO priority of the probe threads")->check(CLI::Range(1, 98));
  app.add_option("--idle-latency-us", o.idle_latency_us,
                 "hold this PM QoS CPU latency request while probing (0: idle CPUs poll), as a placement's "
                 "idle_latency_us does during a run")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--cpus", o.cpus, "the CPUs to probe (default: every CPU)")->delimiter(',');
  double interruptions_s = 2.0;
  app.add_option("--interruptions-s", interruptions_s,
                 "then a busy thread per CPU this long: what takes the CPU from a running loop (0: skip)")
      ->check(CLI::Range(0.0, 60.0));
  app.add_option("--json", json_file, "also write the figures to this JSON file");
  CLI11_PARSE(app, argc, argv);
  try {
    if (!rig_file.empty()) {
      const toml::table rig = toml::parse_file(rig_file);
      const auto rate = rig["sample_rate_hz"].value<double>();
      if (!rate || !(*rate >= 1.0 && *rate <= 100000.0)) {
        std::cerr << "amb-hostcheck: " << rig_file << ": sample_rate_hz = "
                  << (rate ? std::to_string(*rate) : std::string("(missing)")) << ": must be in [1, 100000]\n";
        return 2;
      }
      o.rate_hz = *rate;
    }
    const amb::HostProbe p = amb::probe_host(o);
    std::cout << amb::tools::describe_host_probe(p);
    nlohmann::json j = amb::tools::host_probe_json(p);
    if (interruptions_s > 0.0) {
      const amb::CpuIdleLatencyRequest idle(o.idle_latency_us);  // as during the wake-up probe
      const amb::InterruptionProbe q = amb::probe_interruptions(std::max(interruptions_s, 0.05), o.cpus);
      std::cout << amb::tools::describe_interruption_probe(q);
      j["interruptions"] = amb::tools::interruption_probe_json(q);
    }
    if (!json_file.empty()) std::ofstream(json_file) << j.dump(2) << "\n";
    return j["sustains_999"].get<bool>() ? 0 : 3;
  } catch (const std::exception& e) {
    std::cerr << "amb-hostcheck: " << e.what() << "\n";
    return 2;
  }
}
