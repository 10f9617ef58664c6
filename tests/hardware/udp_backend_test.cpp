// The UDP backend against the board emulator (amb-io-sim's IoBoard on a thread of this process) and against
// a bare socket standing in for a board: the same plant as the simulation, sample for sample; every injected
// fault counted as what it is; the board's watchdog; a silent board is a fault; no allocation per sample.
#include "core/hardware/udp_backend.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <thread>

#include "core/backend/plant_factory.hpp"
#include "core/hardware/io_board.hpp"
#include "core/util/error.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::hardware {
namespace {

/// The beam_hil experiment with an emulated board on a free loopback port, served by a thread.
struct Board {
  explicit Board(const std::function<void(experiment::Experiment&)>& edit = {}) {
    e = experiment::load_experiment("configs/experiments/beam_hil.toml");
    e.hardware.io_sim.listen_host = "127.0.0.1";
    e.hardware.io_sim.listen_port = 0;
    e.hardware.udp.receive_timeout_s = 0.5;  // functional tests: a loaded host must not lose answers
    e.hardware.udp.connect_timeout_s = 2.0;
    if (edit) edit(e);
    board = std::make_unique<IoBoard>(e, plant::make_plant(e));
    e.hardware.udp.board_host = "127.0.0.1";
    e.hardware.udp.board_port = ntohs(board->local_address().sin_port);
    thread = std::thread([this] { board->serve(stop); });
  }
  ~Board() { halt(); }
  /// Stops the board's thread (its counters are then safe to read).
  const IoBoardCounters& halt() {
    if (thread.joinable()) {
      stop.store(true);
      thread.join();
    }
    return board->counters();
  }
  std::unique_ptr<UdpBackend> backend() {
    auto b = std::make_unique<UdpBackend>(e.rig_info, e.hardware.udp);
    b->configure();
    return b;
  }
  experiment::Experiment e;
  std::unique_ptr<IoBoard> board;
  std::atomic<bool> stop{false};
  std::thread thread;
};

ChannelVector one(double v) {
  ChannelVector u;
  u.size = 1;
  u[0] = v;
  return u;
}

TEST(UdpBackend, AnswersSampleForSampleAsTheSimulatedPlant) {
  Board b;
  auto hw = b.backend();
  auto ref = plant::make_plant(b.e);  // the same beam, same seed, stepped here
  EXPECT_FALSE(hw->has_plant_truth());
  plant::Measurement m, mr;
  plant::Truth t;
  for (int k = 0; k < 400; ++k) {
    hw->measure(m);
    ref->measure(mr);
    ASSERT_EQ(m.step, k);
    ASSERT_EQ(m.sensor_V.size, 1u);
    ASSERT_EQ(m.sensor_V[0], mr.sensor_V[0]) << "step " << k;
    ASSERT_EQ(m.saturated, mr.saturated) << "step " << k;
    hw->truth(t);
    EXPECT_DOUBLE_EQ(t.displacement_sensor_m[0], m.sensor_V[0] / b.e.rig_info.sensor_gain_V_per_unit);
    const ChannelVector u = one(0.8 * std::sin(0.02 * k));
    hw->step(u);
    ref->step(u);
  }
  EXPECT_EQ(hw->health().frames_ok, 400u);
  EXPECT_EQ(hw->health().missing, 0u);
  EXPECT_FALSE(hw->health().fault);
  ASSERT_NE(hw->exchange_times(), nullptr);
  EXPECT_EQ(hw->exchange_times()->count(), 400u);
  hw.reset();  // the destructor's final frame
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const IoBoardCounters& c = b.halt();
  EXPECT_EQ(c.finals, 1u);
  EXPECT_EQ(c.steps, 400u);
  EXPECT_EQ(c.gap_steps, 0u);
  EXPECT_GT(c.max_command_gap_ns, 0);  // measured between the frames of the exchange
}

TEST(UdpBackend, NoAllocationPerSample) {
  Board b;
  auto hw = b.backend();
  plant::Measurement m;
  plant::Truth t;
  for (int k = 0; k < 50; ++k) {
    hw->measure(m);
    hw->step(one(0.1));
  }
  test::AllocationCounter counter;
  for (int k = 0; k < 2000; ++k) {
    hw->measure(m);
    hw->truth(t);
    (void)hw->health();
    hw->step(one(0.1));
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(hw->health().frames_ok, 2050u);
}

TEST(UdpBackend, InjectedFaultsAreEachCountedAsWhatTheyAre) {
  Board b([](experiment::Experiment& e) {
    e.hardware.io_sim.lost_fraction = 0.04;
    e.hardware.io_sim.late_fraction = 0.04;
    e.hardware.io_sim.late_s = 0.005;
    e.hardware.io_sim.duplicated_fraction = 0.04;
    e.hardware.io_sim.corrupted_fraction = 0.04;
    e.hardware.io_sim.seed = 11;
  });
  b.e.hardware.udp.receive_timeout_s = 0.002;  // below late_s: a late answer is not waited for
  b.e.hardware.udp.fault_after_bad_frames = 1000000;
  auto hw = b.backend();
  plant::Measurement m;
  constexpr int kSteps = 3000;
  for (int k = 0; k < kSteps; ++k) {
    hw->measure(m);
    hw->step(one(0.0));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the last late answers arrive
  hw->measure(m);
  hw->step(one(0.0));  // drains them, counted late
  const plant::BackendHealth h = hw->health();
  const IoBoardCounters c = b.halt();
  std::printf(
      "board: lost %lu late %lu duplicated %lu corrupted %lu; rig: missing %lu late %lu duplicated %lu "
      "crc %lu ok %lu\n",
      c.lost, c.late, c.duplicated, c.corrupted, h.missing, h.late, h.duplicated, h.crc_failed, h.frames_ok);
  EXPECT_GT(c.lost, 50u);
  EXPECT_GT(c.late, 50u);
  EXPECT_GT(c.duplicated, 50u);
  EXPECT_GT(c.corrupted, 50u);
  EXPECT_EQ(h.crc_failed, c.corrupted);  // a corrupted frame fails its CRC whenever it comes
  EXPECT_EQ(h.out_of_sequence, 0u);
  // A late answer is missing at its sample and counted late when it arrives; one that is already there when
  // the rig looks (the rig's thread was descheduled past late_s: a loaded host) is simply on time; a
  // duplicate that comes after the next good frame counts late and is no missing sample. So every sample
  // without its frame is a lost or corrupted answer, or one counted late (the host's own late answers
  // included), but for the last one, which may still be on its way.
  ASSERT_LE(h.duplicated, c.duplicated);
  const std::uint64_t dups_late = c.duplicated - h.duplicated;
  EXPECT_GE(h.duplicated, c.duplicated / 2);
  EXPECT_GE(h.missing + dups_late, c.lost + c.corrupted + h.late);
  EXPECT_LE(h.missing + dups_late, c.lost + c.corrupted + h.late + 1);
  EXPECT_GE(h.late, c.late / 4);
  EXPECT_EQ(h.frames_ok + h.missing, static_cast<std::uint64_t>(kSteps + 1));
  EXPECT_FALSE(h.fault);
}

TEST(UdpBackend, ASilentBoardIsAFaultPastTheThreshold) {
  Board b([](experiment::Experiment& e) { e.hardware.io_sim.silent_after_s = 0.01; });  // 20 samples
  b.e.hardware.udp.receive_timeout_s = 0.05;  // long enough that only the silence makes a frame missing
  b.e.hardware.udp.fault_after_bad_frames = 5;
  auto hw = b.backend();
  plant::Measurement m;
  int k = 0;
  for (; k < 100 && !hw->health().fault; ++k) {
    hw->measure(m);
    hw->step(one(0.0));
  }
  EXPECT_TRUE(hw->health().fault);
  EXPECT_EQ(hw->health().consecutive_bad, 5u);
  EXPECT_EQ(hw->health().missing, 5u);
  EXPECT_EQ(k, 20 + 5);  // 20 answered samples (0..19 measured), then 5 missing
  EXPECT_NE(std::string(hw->health().fault_reason).find("fault_after_bad_frames"), std::string::npos);
}

/// A board that loses `lost` of its answers from `from_s` on, and a backend that calls the link degraded at
/// 0.2 of the last 0.05 s (100 samples) without a good frame.
struct LossyBoard : Board {
  LossyBoard(double lost, double from_s)
      : Board([=](experiment::Experiment& e) {
          e.hardware.io_sim.lost_fraction = lost;
          e.hardware.io_sim.faults_from_s = from_s;
          e.hardware.io_sim.seed = 3;
        }) {
    e.hardware.udp.receive_timeout_s = 0.01;  // a lost answer is waited for this long: below the board's
                                              // watchdog, above a loaded host's delays
    e.hardware.udp.land_after_bad_fraction = 0.2;
    e.hardware.udp.land_window_s = 0.05;
  }
  /// Steps until health() is degraded or at fault, or `steps` pass; returns the steps taken.
  int run_until_unhealthy(UdpBackend& hw, int steps) {
    plant::Measurement m;
    int k = 0;
    for (; k < steps && !hw.health().degraded && !hw.health().fault; ++k) {
      hw.measure(m);
      hw.step(one(0.0));
    }
    return k;
  }
};

TEST(UdpBackend, ALinkThatLosesTooManyFramesIsDegradedNotAFault) {
  // 30 % of the answers lost from 0.1 s on (sample 200): never 20 in a row, but 20 of the last 100 samples
  // well within the next 100 samples.
  LossyBoard b(0.3, 0.1);
  auto hw = b.backend();
  const int k = b.run_until_unhealthy(*hw, 2000);
  EXPECT_TRUE(hw->health().degraded);
  EXPECT_FALSE(hw->health().fault);
  EXPECT_EQ(hw->health().bad_in_window, 20u);  // the sample that crossed the line
  EXPECT_GT(k, 200);                           // not before the faults began
  EXPECT_LT(k, 200 + 150);
}

TEST(UdpBackend, ALinkThatLosesAFewFramesStaysHealthy) {
  LossyBoard b(0.02, 0.0);
  auto hw = b.backend();
  EXPECT_EQ(b.run_until_unhealthy(*hw, 3000), 3000);
  EXPECT_FALSE(hw->health().degraded);
  EXPECT_GT(hw->health().missing, 20u);  // the losses were there, just not dense enough
}

TEST(UdpBackend, TheBoardsWatchdogZeroesItsOutputsAndTheRigSeesIt) {
  Board b([](experiment::Experiment& e) { e.hardware.io_sim.watchdog_s = 0.2; });
  auto hw = b.backend();
  plant::Measurement m;
  for (int k = 0; k < 10; ++k) {
    hw->measure(m);
    hw->step(one(0.5));
  }
  EXPECT_FALSE(hw->health().fault);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // the frames stop for 3 watchdog periods
  hw->measure(m);
  hw->step(one(0.5));
  EXPECT_TRUE(hw->health().board_watchdog);
  EXPECT_TRUE(hw->health().fault);
  EXPECT_NE(std::string(hw->health().fault_reason).find("watchdog"), std::string::npos);
  const IoBoardCounters& c = b.halt();
  EXPECT_EQ(c.watchdog_trips, 1u);
  EXPECT_EQ(c.zero_output_steps, 1u);  // the step after the trip drove zero volts, not 0.5 V
  // The pause is the longest gap between two command frames the board saw.
  EXPECT_GE(c.max_command_gap_ns, 600'000'000);
  EXPECT_LT(c.max_command_gap_ns, 10'000'000'000);
}

/// A bare socket as the board: what goes on the wire.
struct WireBoard {
  WireBoard() : socket("test", ipv4_address("test", "127.0.0.1", 0)) {}
  CommandFrame next(std::int64_t wait_ns = 2'000'000'000) {
    std::array<std::uint8_t, 256> rx{};
    const long n = socket.receive(rx.data(), rx.size(), now_ns() + wait_ns, &from);
    CommandFrame f;
    f.seq = ~0ull;
    if (n > 0) {
      EXPECT_EQ(decode(rx.data(), static_cast<std::size_t>(n), 1, f), Decode::kOk);
    }
    return f;
  }
  void answer(std::uint64_t seq, double v) {
    SensorFrame s;
    s.seq = seq;
    s.sensor_V = one(v);
    SensorBytes bytes{};
    encode(s, bytes);
    socket.send_to(bytes.data(), bytes.size(), from);
  }
  UdpSocket socket;
  sockaddr_in from{};
};

TEST(UdpBackend, CommandsAreClippedAndZeroedOnTheWire) {
  experiment::Experiment e = experiment::load_experiment("configs/experiments/beam_hil.toml");
  WireBoard wire;
  e.hardware.udp.board_port = ntohs(wire.socket.local_address().sin_port);
  e.hardware.udp.receive_timeout_s = 0.2;
  auto hw = std::make_unique<UdpBackend>(e.rig_info, e.hardware.udp);
  std::thread board([&] {
    const CommandFrame reset = wire.next();
    EXPECT_EQ(reset.flags, kReset);
    wire.answer(0, 0.25);
    for (double expect : {2.0, -2.0, 0.0, 0.0, 1.5}) {  // the beam's amplifier range is +-2 V
      const CommandFrame f = wire.next();
      EXPECT_EQ(f.flags, kEnable);
      EXPECT_EQ(f.command_V[0], expect) << "seq " << f.seq;
      wire.answer(f.seq + 1, 12.0);  // beyond the beam's +-10 V sensor range
    }
    const CommandFrame last = wire.next();
    EXPECT_EQ(last.flags, kFinal);
    EXPECT_EQ(last.command_V[0], 0.0);
  });
  hw->configure();
  plant::Measurement m;
  hw->measure(m);
  EXPECT_EQ(m.sensor_V[0], 0.25);
  EXPECT_FALSE(m.saturated);
  for (double u : {1e6, -1e6, std::nan(""), static_cast<double>(INFINITY), 1.5}) {
    hw->step(one(u));
    hw->measure(m);
    EXPECT_TRUE(m.saturated);
    EXPECT_EQ(m.sensor_V[0], e.rig_info.sensor_limit_V);
  }
  hw->zero_outputs();
  board.join();
}

TEST(UdpBackend, NoBoardIsAConfigErrorNamingTheKey) {
  experiment::Experiment e = experiment::load_experiment("configs/experiments/beam_hil.toml");
  WireBoard silent;  // bound, never answers
  e.hardware.udp.board_port = ntohs(silent.socket.local_address().sin_port);
  e.hardware.udp.connect_timeout_s = 0.3;
  UdpBackend hw(e.rig_info, e.hardware.udp);
  try {
    hw.configure();
    FAIL() << "no error";
  } catch (const ConfigError& err) {
    const std::string what = err.what();
    EXPECT_NE(what.find("hardware.board = \"127.0.0.1:"), std::string::npos) << what;
    EXPECT_NE(what.find("no answer"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace amb::hardware
