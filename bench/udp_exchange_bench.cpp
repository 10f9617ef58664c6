// The UDP hardware backend's exchange per sample against a raw UDP round trip, measured in the same run.
//
// Two OS processes on one host each time, interleaved in blocks so that the load of a shared machine falls
// on both alike:
//
//   udp_io_exchange   UdpBackend::step() + measure() against amb-io-sim (the real board emulator, its own
//                     process, the beam's simulated plant behind it: one CVODE step per exchange): what a
//                     sample of amb-rig costs with [hardware] kind = "udp_io"
//   raw_udp_rtt       a 92-byte datagram out, a 124-byte one back (the frames' sizes) over a connected
//                     socket on 127.0.0.1 against a forked echo process that does nothing else
//
// Printed: p50, p99 and max of each in microseconds, and the ratio of the medians; --json FILE for
// bench/run_benchmarks.sh.
//
//   udp_exchange_bench [--samples 20000] [--block 1000] [--json FILE]   (run from the repository top:
//                                                                       reads
//                                                                       configs/experiments/beam_hil.toml)
#include <arpa/inet.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <vector>

#include "core/experiment/experiment.hpp"
#include "core/hardware/udp_backend.hpp"
#include "core/hardware/udp_frame.hpp"
#include "core/hardware/udp_socket.hpp"
#include "core/util/subprocess.hpp"

namespace hw = amb::hardware;

namespace {

double quantile_us(std::vector<std::int64_t> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(v.size()) - 1, std::ceil(q * static_cast<double>(v.size())) - 1));
  return 1e-3 * static_cast<double>(v[i]);
}

/// The echo: answers every datagram with a sensor-frame-sized one until a 1-byte datagram comes.
[[noreturn]] void echo(hw::UdpSocket& s) {
  std::array<std::uint8_t, 256> rx{};
  hw::SensorBytes reply{};
  for (;;) {
    sockaddr_in from{};
    const long n = s.receive(rx.data(), rx.size(), hw::now_ns() + 10'000'000'000LL, &from);
    if (n == 1) _exit(0);
    if (n > 0) s.send_to(reply.data(), reply.size(), from);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"UDP hardware exchange per sample against a raw UDP round trip"};
  int samples = 20000, block = 1000;
  std::string json_file;
  app.add_option("--samples", samples, "exchanges of each kind");
  app.add_option("--block", block, "exchanges per block (the kinds alternate by block)");
  app.add_option("--json", json_file, "write the figures to this file");
  CLI11_PARSE(app, argc, argv);

  amb::experiment::Experiment e = amb::experiment::load_experiment("configs/experiments/beam_hil.toml");
  const int port = 40000 + getpid() % 20000;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("amb_udp_bench_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  {
    // The board's experiment: beam_hil with this run's port.
    std::ifstream in("configs/experiments/beam_hil.toml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string from = "board = \"127.0.0.1:47100\"";
    text.replace(text.find(from), from.size(), "board = \"127.0.0.1:" + std::to_string(port) + "\"");
    text.replace(text.find("rig_file = \"../rigs/beam.toml\""), 30,
                 "rig_file = \"" + std::filesystem::absolute("configs/rigs/beam.toml").string() + "\"");
    std::ofstream(dir / "bench.toml") << text;
  }
  const std::filesystem::path bin = std::filesystem::canonical("/proc/self/exe").parent_path();
  amb::SpawnOptions o;
  o.output_file = (dir / "amb-io-sim.log").string();
  amb::Subprocess board =
      amb::Subprocess::spawn({(bin / "amb-io-sim").string(), "--config", (dir / "bench.toml").string()}, o);

  hw::UdpSocket echo_socket("echo", hw::ipv4_address("echo", "127.0.0.1", 0));
  const sockaddr_in echo_at = echo_socket.local_address();
  const pid_t echo_pid = fork();
  if (echo_pid == 0) echo(echo_socket);

  e.hardware.udp.board_port = port;
  e.hardware.udp.receive_timeout_s = 0.01;  // the figure is the exchange itself, not the rig's deadline
  hw::UdpBackend backend(e.rig_info, e.hardware.udp);
  backend.configure();
  hw::UdpSocket raw("raw", hw::ipv4_address("raw", "127.0.0.1", 0));
  raw.connect("raw", echo_at);

  std::vector<std::int64_t> exchange, rtt;
  exchange.reserve(static_cast<std::size_t>(samples));
  rtt.reserve(static_cast<std::size_t>(samples));
  amb::plant::Measurement m;
  amb::ChannelVector u;
  u.size = 1;
  hw::CommandBytes out{};
  std::array<std::uint8_t, 256> rx{};
  std::uint64_t raw_lost = 0;
  backend.measure(m);
  for (int done = 0; done < samples; done += block) {
    for (int i = 0; i < block; ++i) {
      u[0] = 0.0;
      const std::int64_t t0 = hw::now_ns();
      backend.step(u);
      backend.measure(m);
      exchange.push_back(hw::now_ns() - t0);
    }
    for (int i = 0; i < block; ++i) {
      const std::int64_t t0 = hw::now_ns();
      raw.send(out.data(), out.size());
      if (raw.receive(rx.data(), rx.size(), t0 + 10'000'000LL) < 0) {
        ++raw_lost;
        continue;
      }
      rtt.push_back(hw::now_ns() - t0);
    }
  }
  const amb::plant::BackendHealth h = backend.health();
  backend.zero_outputs();
  const std::uint8_t quit = 0;
  raw.send(&quit, 1);
  waitpid(echo_pid, nullptr, 0);
  board.kill(SIGTERM);
  board.wait();
  std::filesystem::remove_all(dir);

  const double ex50 = quantile_us(exchange, 0.5), ex99 = quantile_us(exchange, 0.99),
               exmax = quantile_us(exchange, 1.0);
  const double rt50 = quantile_us(rtt, 0.5), rt99 = quantile_us(rtt, 0.99), rtmax = quantile_us(rtt, 1.0);
  std::printf(
      "udp_io_exchange (step + measure against amb-io-sim, beam): p50 %.1f us  p99 %.1f us  max %.1f us  "
      "(%lu frames ok, %lu missing)\n",
      ex50, ex99, exmax, h.frames_ok, h.missing);
  std::printf(
      "raw_udp_rtt     (92 B out, 124 B back, echo process):      p50 %.1f us  p99 %.1f us  max %.1f us  "
      "(%lu lost)\n",
      rt50, rt99, rtmax, raw_lost);
  std::printf("ratio of the medians: %.2f (the exchange's extra over a bare round trip: %.1f us at p50)\n",
              rt50 > 0 ? ex50 / rt50 : 0.0, ex50 - rt50);
  if (!json_file.empty()) {
    nlohmann::json j = {
        {"udp_io_exchange",
         {{"p50_us", ex50},
          {"p99_us", ex99},
          {"max_us", exmax},
          {"frames_ok", h.frames_ok},
          {"missing", h.missing}}},
        {"raw_udp_rtt", {{"p50_us", rt50}, {"p99_us", rt99}, {"max_us", rtmax}, {"lost", raw_lost}}},
        {"samples", samples}};
    std::ofstream(json_file) << j.dump(2) << "\n";
  }
  return h.missing * 100 > static_cast<std::uint64_t>(samples) ? 1
                                                               : 0;  // more than 1 % missing: not a figure
}
