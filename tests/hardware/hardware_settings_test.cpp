// [hardware] as the experiment loader reads it: the exchange counted in the loop delay, the udp_io keys
// checked with the key and the value named, and the one-table switch from simulation to hardware.
#include "core/experiment/hardware_settings.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/experiment/experiment.hpp"
#include "core/util/error.hpp"

namespace amb::experiment {
namespace {

std::string read(const std::string& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// beam_hil.toml with `from` replaced by `to`, loaded; the error text, or "" when it loads.
std::string edited(const std::string& from, const std::string& to, Experiment* out = nullptr) {
  std::string text = read("configs/experiments/beam_hil.toml");
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  const std::string rig = "rig_file = \"../rigs/beam.toml\"";
  text.replace(
      text.find(rig), rig.size(),
      "rig_file = \"" + (std::filesystem::current_path() / "configs/rigs/beam.toml").string() + "\"");
  const auto file =
      std::filesystem::temp_directory_path() / ("beam_hil_test_" + std::to_string(::getpid()) + ".toml");
  std::ofstream(file) << text;
  std::string err;
  try {
    Experiment e = load_experiment(file);
    if (out != nullptr) *out = e;
  } catch (const ConfigError& e) {
    err = e.what();
  }
  std::filesystem::remove(file);
  return err;
}

TEST(HardwareSettings, TheExchangeCountsInTheLoopDelay) {
  const Experiment e = load_experiment("configs/experiments/beam_hil.toml");
  EXPECT_EQ(e.hardware.kind, "udp_io");
  EXPECT_DOUBLE_EQ(e.hardware.udp.receive_timeout_s, 0.5 * e.sample_time_s);
  EXPECT_EQ(e.hardware.exchange_steps, 1);
  EXPECT_EQ(e.cable_loop_steps, 3);  // 100 km each way at 2 kHz: 1 + 1 + 1
  EXPECT_EQ(e.loop_steps, e.cable_loop_steps + e.jitter_budget_steps + 1);
  // The same experiment simulated (the [hardware] table and its io_sim sub-table gone): one sample less.
  const std::string text = read("configs/experiments/beam_hil.toml");
  const auto from = text.find("\n[hardware]\n") + 1, to = text.find("# One host");
  Experiment sim;
  EXPECT_EQ(edited(text.substr(from, to - from), "", &sim), "");
  EXPECT_EQ(sim.hardware.kind, "simulated");
  EXPECT_EQ(sim.hardware.exchange_steps, 0);
  EXPECT_EQ(sim.loop_steps, e.loop_steps - 1);
  // A whole sample of wait: still one; lockstep: none (the exchange ends before the step).
  Experiment full;
  EXPECT_EQ(
      edited("fault_after_bad_frames = 100", "fault_after_bad_frames = 100\nreceive_timeout_s = 5e-4", &full),
      "");
  EXPECT_EQ(full.hardware.exchange_steps, 1);
  Experiment lockstep;
  EXPECT_EQ(edited("mode = \"realtime\"", "mode = \"lockstep\"", &lockstep), "");
  EXPECT_EQ(lockstep.hardware.exchange_steps, 0);
  EXPECT_EQ(lockstep.loop_steps, 3);
}

TEST(HardwareSettings, BadUdpKeysNameTheKeyAndTheValue) {
  EXPECT_NE(edited("board = \"127.0.0.1:47100\"", "board = \"rigboard:47100\"")
                .find("hardware.board = \"rigboard:47100\": must be \"IPv4:port\""),
            std::string::npos);
  EXPECT_NE(edited("board = \"127.0.0.1:47100\"", "board = \"127.0.0.1:70000\"").find("hardware.board"),
            std::string::npos);
  EXPECT_NE(edited("fault_after_bad_frames = 100", "fault_after_bad_frames = 0")
                .find("hardware.fault_after_bad_frames = 0"),
            std::string::npos);
  EXPECT_NE(edited("fault_after_bad_frames = 100", "fault_after_bad_frames = 100\nland_after_bad_fraction = 0")
                .find("hardware.land_after_bad_fraction = 0: must be in (0, 1]"),
            std::string::npos);
  EXPECT_NE(edited("fault_after_bad_frames = 100", "fault_after_bad_frames = 100\nland_window_s = 1e-5")
                .find("hardware.land_window_s = 1e-05"),
            std::string::npos);
  EXPECT_NE(edited("watchdog_s = 0.05", "watchdog_s = 0.05\nfaults_from_s = -1").find("hardware.io_sim.faults_from_s = -1"),
            std::string::npos);
  const std::string timeout = edited("fault_after_bad_frames = 100", "receive_timeout_s = 0.001");
  EXPECT_NE(timeout.find("hardware.receive_timeout_s = 0.001: must be in (0, 5e-04] (one sample of the rig)"),
            std::string::npos)
      << timeout;
  EXPECT_NE(edited("watchdog_s = 0.05", "watchdog_s = 0.05\nlost_fraction = 0.7\nlate_fraction = 0.7")
                .find("must add up to at most 1"),
            std::string::npos);
  EXPECT_NE(edited("watchdog_s = 0.05", "watchdog_s = 0.05\nbogus = 1").find("hardware.io_sim.bogus"),
            std::string::npos);
  // The keys of one kind are no keys of another.
  EXPECT_NE(edited("\nkind = \"udp_io\"", "\nkind = \"simulated\"").find("hardware.board: unknown key"),
            std::string::npos);
  EXPECT_NE(edited("priority = 52", "priority = 99").find("hardware.io_sim.priority = 99"),
            std::string::npos);
}

}  // namespace
}  // namespace amb::experiment
