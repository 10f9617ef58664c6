// amb-io-sim: a board emulator for `[hardware] kind = "udp_io"` (core/hardware/io_board.hpp). It answers
// amb-rig's command frames with sensor frames of the experiment's simulated plant (beam or rotor), with its
// own watchdog and the fault injection of [hardware.io_sim], so that the whole distributed system runs
// against "hardware" on any machine, or across hosts (--listen on the board host's address).
//
//   amb-io-sim --config EXPERIMENT.toml [--listen IPv4:PORT] [--out DIR]
//
// Serves until SIGINT / SIGTERM; then prints its counters and writes them to DIR/io_sim.json (with --out).
// Exit 0, or 2 for bad input (the experiment is not udp_io, the address cannot be bound).
#include <sched.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/backend/plant_factory.hpp"
#include "core/experiment/experiment.hpp"
#include "core/hardware/io_board.hpp"
#include "core/util/error.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"amb-io-sim: a UDP I/O board with the simulated plant behind it"};
  std::string config, listen, out;
  app.add_option("--config", config, "experiment TOML file ([hardware] kind = \"udp_io\")")->required();
  app.add_option("--listen", listen, "IPv4:PORT to listen on (default hardware.io_sim.listen)");
  app.add_option("--out", out, "folder for io_sim.json (the counters at exit)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : amb::kExitBadInput;
  }
  spdlog::set_pattern("[%H:%M:%S.%e] [amb-io-sim] [%l] %v");
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    amb::experiment::Experiment e = amb::experiment::load_experiment(config);
    if (!listen.empty())
      amb::experiment::parse_host_port("--listen", listen, e.hardware.io_sim.listen_host,
                                       e.hardware.io_sim.listen_port);
    amb::hardware::IoBoard board(e, amb::plant::make_plant(e));
    const amb::experiment::IoSimSettings& s = e.hardware.io_sim;
    // Where it runs: a board answers at once, so on a loaded host the emulator may need a CPU and SCHED_FIFO.
    if (!s.cpus.empty()) {
      cpu_set_t set;
      CPU_ZERO(&set);
      for (int c : s.cpus) CPU_SET(c, &set);
      if (sched_setaffinity(0, sizeof(set), &set) != 0)
        spdlog::warn("hardware.io_sim.cpus: cannot pin amb-io-sim: {}", std::strerror(errno));
    }
    if (s.priority > 0) {
      sched_param p{};
      p.sched_priority = s.priority;
      if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
        spdlog::warn("hardware.io_sim.priority = {}: cannot run at SCHED_FIFO ({}); time-shared", s.priority,
                     std::strerror(errno));
    }
    spdlog::info(
        "listening on {} for the {} of {}: watchdog {} s; injecting lost {}, late {} (by {} s), duplicated "
        "{}, "
        "corrupted {}{}",
        amb::hardware::to_string(board.local_address()), e.rig, e.name, s.watchdog_s, s.lost_fraction,
        s.late_fraction, s.late_s, s.duplicated_fraction, s.corrupted_fraction,
        s.silent_after_s > 0 ? "; silent after " + std::to_string(s.silent_after_s) + " s" : "");
    board.serve(g_stop);
    const amb::hardware::IoBoardCounters& c = board.counters();
    const nlohmann::json j = {{"command_frames", c.command_frames},
                              {"bad_frames", c.bad_frames},
                              {"stale_frames", c.stale_frames},
                              {"resets", c.resets},
                              {"finals", c.finals},
                              {"steps", c.steps},
                              {"gap_steps", c.gap_steps},
                              {"answered", c.answered},
                              {"lost", c.lost},
                              {"late", c.late},
                              {"duplicated", c.duplicated},
                              {"corrupted", c.corrupted},
                              {"silent", c.silent},
                              {"watchdog_trips", c.watchdog_trips},
                              {"zero_output_steps", c.zero_output_steps},
                              {"max_command_gap_s", 1e-9 * static_cast<double>(c.max_command_gap_ns)}};
    spdlog::info("counters {}", j.dump());
    if (!out.empty()) {
      std::filesystem::create_directories(out);
      std::ofstream(std::filesystem::path(out) / "io_sim.json") << j.dump(2) << "\n";
    }
    return 0;
  } catch (const amb::ConfigError& err) {
    spdlog::error("{}", err.what());
    return amb::kExitBadInput;
  } catch (const std::exception& err) {
    spdlog::error("{}", err.what());
    return amb::kExitRunFailed;
  }
}
