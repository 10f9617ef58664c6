// Cost and memory of the monitor's sample log at the rotor rig's 12 kHz.
//
// Appends, per sampling step, one record of every 12 kHz stream (sensor_subsea, sensor_shore,
// command_shore, command_subsea, truth, two link_sample) and, at 10 Hz, rig_status, controller_status
// and two link_stats; flushes once per simulated second, as amb-monitor does. Prints
//   - the CPU time per step and the fraction of one core this takes at 12 kHz,
//   - against a baseline measured in the same run: copying the same records into a ring buffer,
//   - VmRSS (from /proc/self/status) at the start, the middle and the end of the run: the writer's memory
//     must stay flat however long the run.
//
//   monitor_bench                       # 10 minutes of samples (7.2M records per stream, ~8 GB on disk)
//   monitor_bench --minutes 1 --dir /tmp --keep --run-folder
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/monitor/run_folder.hpp"
#include "core/monitor/sample_log.hpp"

namespace {

using namespace amb::monitor;

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// VmRSS in MiB.
double rss_mib() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      double kb = 0.0;
      in >> kb;
      return kb / 1024.0;
    }
    in.ignore(4096, '\n');
  }
  return -1.0;
}

/// The records of one step, filled the way the monitor would (values change every step).
struct StepRecords {
  SensorRecord sensor;
  CommandRecord command;
  TruthRecord truth;
  LinkSampleRecord up, down;
  void fill(std::uint64_t k) {
    const double t = static_cast<double>(k) / 12000.0;
    const double th = std::fmod(628.3 * t, 6.283185307179586);
    sensor.step = k;
    sensor.stamp_ns = static_cast<std::int64_t>(k) * 83333;
    sensor.channel_count = 4;
    for (int c = 0; c < 4; ++c) sensor.sensor_V[c] = 0.16 * std::cos(th + c);
    sensor.speed_rad_s = 628.3;
    sensor.rotor_angle_rad = th;
    command.from_step = k;
    command.apply_step = k + 8;
    command.channel_count = 4;
    command.command_V = sensor.sensor_V;
    truth.step = k;
    truth.time_s = t;
    truth.channel_count = truth.coil_count = truth.force_count = 4;
    truth.sensor_V = sensor.sensor_V;
    truth.displacement_sensor_m = sensor.sensor_V;
    truth.displacement_bearing_m = sensor.sensor_V;
    truth.current_A = sensor.sensor_V;
    truth.force_N = sensor.sensor_V;
    truth.applied_command_V = sensor.sensor_V;
    truth.speed_rad_s = 628.3;
    truth.rotor_angle_rad = th;
    up = {0, 0, k, 4 * 83333, 0, 0};
    down = {0, 1, k, 3 * 83333, 0, 0};
  }
};

constexpr std::size_t kRecordBytesPerStep =
    2 * sizeof(SensorRecord) + 2 * sizeof(CommandRecord) + sizeof(TruthRecord) + 2 * sizeof(LinkSampleRecord);

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Cost and memory flatness of the monitor's HDF5 sample log at 12 kHz"};
  double minutes = 10.0;
  std::string dir = std::filesystem::temp_directory_path().string();
  bool keep = false;
  bool run_folder = false;
  int deflate = 0;
  std::size_t chunk = 4096;
  app.add_option("--minutes", minutes, "simulated minutes of 12 kHz samples to log")
      ->check(CLI::PositiveNumber);
  app.add_option("--dir", dir, "directory for the log file");
  app.add_option("--deflate", deflate, "HDF5 deflate level (0 = none)")->check(CLI::Range(0, 9));
  app.add_option("--chunk", chunk, "records per HDF5 chunk (and buffer)")->check(CLI::PositiveNumber);
  app.add_flag("--keep", keep, "keep the log file");
  app.add_flag("--run-folder", run_folder, "also time write_run_folder on the log");
  CLI11_PARSE(app, argc, argv);

  const double fs = 12000.0;
  const auto steps = static_cast<std::uint64_t>(std::llround(minutes * 60.0 * fs));
  const std::string path = (std::filesystem::path(dir) / "monitor_bench_log.h5").string();

  // Baseline: the same records copied into a ring buffer of one chunk per stream (what any logger must
  // at least do), over 1 s of samples repeated.
  StepRecords rec;
  double baseline_s_per_step = 0.0;
  {
    std::vector<unsigned char> ring(4096 * kRecordBytesPerStep);
    const std::uint64_t n = 600000;
    const double c0 = cpu_seconds();
    std::size_t pos = 0;
    for (std::uint64_t k = 0; k < n; ++k) {
      rec.fill(k);
      auto put = [&](const void* p, std::size_t b) {
        if (pos + b > ring.size()) pos = 0;
        std::memcpy(ring.data() + pos, p, b);
        pos += b;
      };
      put(&rec.sensor, sizeof rec.sensor);
      put(&rec.sensor, sizeof rec.sensor);
      put(&rec.command, sizeof rec.command);
      put(&rec.command, sizeof rec.command);
      put(&rec.truth, sizeof rec.truth);
      put(&rec.up, sizeof rec.up);
      put(&rec.down, sizeof rec.down);
    }
    baseline_s_per_step = (cpu_seconds() - c0) / static_cast<double>(n);
    std::printf("checksum %u\n", static_cast<unsigned>(ring[pos % ring.size()]));
  }

  LogMetadata meta;
  meta.name = "monitor_bench";
  meta.sample_rate_hz = fs;
  meta.duration_s = static_cast<double>(steps) / fs;
  meta.expected_steps = steps;
  meta.channel_names = {"NDEX", "NDEY", "DEX", "DEY"};
  meta.clearance_m = 250e-6;
  meta.loop_steps = 8;
  meta.configured_delay_s = 8.0 / fs;
  meta.windows = {{"all", 0.0, meta.duration_s}};

  const double rss_before = rss_mib();
  double rss_start = 0.0, rss_10 = 0.0, rss_25 = 0.0, rss_mid = 0.0, rss_75 = 0.0, rss_end = 0.0;
  const double c0 = cpu_seconds();
  const double w0 = wall_seconds();
  {
    SampleLogWriter w(path, meta, {.chunk_records = chunk, .deflate_level = deflate});
    rss_start = rss_mib();
    for (std::uint64_t k = 0; k < steps; ++k) {
      rec.fill(k);
      w.append(Stream::kSensorSubsea, rec.sensor);
      w.append(Stream::kSensorShore, rec.sensor);
      w.append(Stream::kCommandShore, rec.command);
      w.append(Stream::kCommandSubsea, rec.command);
      w.append(rec.truth);
      w.append(rec.up);
      w.append(rec.down);
      if (k % 1200 == 0) {
        w.append(RigStatusRecord{0, k, 2, 0, 0, 0, 0, 1e-5});
        w.append(ControllerStatusRecord{0, k, 1, 8, k, 0, 0, 2e-5, 1e-5});
        w.append(LinkStatsRecord{0, 0, k, k, 0, 0, 3e-4, 3e-4, 3e-4, 3e-4});
        w.append(LinkStatsRecord{0, 1, k, k, 0, 0, 2.5e-4, 2.5e-4, 2.5e-4, 2.5e-4});
      }
      if (k % 12000 == 11999) w.flush();
      if (k == steps / 10) rss_10 = rss_mib();
      if (k == steps / 4) rss_25 = rss_mib();
      if (k == steps / 2) rss_mid = rss_mib();
      if (k == 3 * steps / 4) rss_75 = rss_mib();
    }
    w.flush();
    rss_end = rss_mib();
  }
  const double cpu = cpu_seconds() - c0;
  const double wall = wall_seconds() - w0;
  const double per_step = cpu / static_cast<double>(steps);
  const double file_mib = static_cast<double>(std::filesystem::file_size(path)) / (1024.0 * 1024.0);

  std::printf(
      "steps logged:               %llu (%.1f simulated s at 12 kHz), 7 records per step + 10 Hz status\n",
      static_cast<unsigned long long>(steps), static_cast<double>(steps) / fs);
  std::printf("record bytes per step:      %zu\n", kRecordBytesPerStep);
  std::printf("CPU per step (all streams): %.3f us   -> %.1f %% of one core at 12 kHz\n", per_step * 1e6,
              100.0 * per_step * fs);
  std::printf("baseline (memcpy to ring):  %.3f us   -> ratio writer / baseline = %.1f\n",
              baseline_s_per_step * 1e6, per_step / baseline_s_per_step);
  std::printf("wall time:                  %.1f s (%.2f x real time), file %.0f MiB (%.1f MiB/s)\n", wall,
              static_cast<double>(steps) / fs / wall, file_mib, file_mib / wall);
  std::printf(
      "VmRSS MiB: before %.1f, writer open %.1f, 10 %% %.1f, 25 %% %.1f, 50 %% %.1f, 75 %% %.1f, end %.1f "
      "(growth 50%%->end %.2f)\n",
      rss_before, rss_start, rss_10, rss_25, rss_mid, rss_75, rss_end, rss_end - rss_mid);

  if (run_folder) {
    const double r0 = wall_seconds();
    const double rc0 = cpu_seconds();
    const std::string out = (std::filesystem::path(dir) / "monitor_bench_run").string();
    RunExtras extras;
    extras.make_plots = true;
    const auto summary = write_run_folder(path, out, extras);
    std::printf(
        "write_run_folder:           %.1f s wall, %.1f s CPU (%.2f us per step), ok=%s, VmRSS %.1f MiB\n",
        wall_seconds() - r0, cpu_seconds() - rc0, (cpu_seconds() - rc0) / static_cast<double>(steps) * 1e6,
        summary["ok"].get<bool>() ? "true" : "false", rss_mib());
    if (!keep) std::filesystem::remove_all(out);
  }
  if (!keep) std::filesystem::remove(path);
  return 0;
}
