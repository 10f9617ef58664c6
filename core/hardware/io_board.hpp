#pragma once
// amb-io-sim's board: the simulated plant (beam or rotor, core/backend/) behind the frames of
// core/hardware/udp_frame.hpp, answering amb-rig's `udp_io` backend as an FPGA or DSP board beside a real
// rig would. Each command frame k steps the plant over [t_k, t_k+1) (a gap in the sequence: the missed
// samples are stepped with the command held) and is answered with sensor frame k + 1.
//
// Its own watchdog, like a real board's: once armed (the first kEnable frame), no command frame for
// [hardware.io_sim] watchdog_s sets its outputs to zero, latched until the next kReset, and every answer
// then carries kWatchdogTripped. kFinal zeroes the outputs and disarms it.
//
// Fault injection ([hardware.io_sim]): each answer is, with the configured probabilities, lost (not sent),
// late (sent late_s later), duplicated (sent twice) or corrupted (one byte flipped after the CRC was
// computed); from silent_after_s of run time on it answers nothing. Each is counted (IoBoardCounters), so
// that the rig's counts can be checked against what was done.
#include <atomic>
#include <memory>
#include <random>

#include "core/experiment/experiment.hpp"
#include "core/hardware/udp_frame.hpp"
#include "core/hardware/udp_socket.hpp"
#include "core/plant/plant.hpp"

namespace amb::hardware {

struct IoBoardCounters {
  std::uint64_t command_frames = 0;  // good command frames received
  std::uint64_t bad_frames = 0;      // refused: CRC, layout, channel count
  std::uint64_t stale_frames = 0;    // a command older than the board's step (late or duplicated on the way)
  std::uint64_t resets = 0;
  std::uint64_t finals = 0;
  std::uint64_t steps = 0;      // plant steps
  std::uint64_t gap_steps = 0;  // of them, stepped with the command held (a command frame missing)
  std::uint64_t answered = 0;   // sensor frames sent (duplicates once)
  std::uint64_t lost = 0;       // injected
  std::uint64_t late = 0;
  std::uint64_t duplicated = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t silent = 0;  // not answered: silent_after_s had passed
  std::uint64_t watchdog_trips = 0;
  std::uint64_t zero_output_steps = 0;  // plant steps with the outputs zeroed (watchdog, disabled amplifier)
  // The longest time between two command frames once armed: a rig that stopped sending, or this emulator
  // left without the CPU while the frames waited (the host's stall either way; a board does not stall).
  std::int64_t max_command_gap_ns = 0;
};

class IoBoard {
 public:
  /// The board of experiment `e` ([hardware] kind = "udp_io"), listening on hardware.io_sim.listen. Throws
  /// ConfigError when the experiment is not udp_io or the address cannot be bound.
  IoBoard(const experiment::Experiment& e, std::unique_ptr<plant::PlantBackend> plant);

  /// Serves until `stop` is set (checked at least every 50 ms).
  void serve(const std::atomic<bool>& stop);
  /// One pass: waits until `deadline_ns` at most for a frame, handles it, sends what is due, checks the
  /// watchdog. For tests and serve().
  void poll_once(std::int64_t deadline_ns);

  const IoBoardCounters& counters() const noexcept { return c_; }
  sockaddr_in local_address() const { return socket_.local_address(); }
  bool watchdog_tripped() const noexcept { return tripped_; }

 private:
  void handle(const CommandFrame& f, const sockaddr_in& from, std::int64_t now);
  void answer(std::uint64_t echo_ts, const sockaddr_in& to, std::int64_t now, bool inject);
  void send_due(std::int64_t now);
  void step_plant(const ChannelVector& u);

  const experiment::Experiment& e_;
  experiment::IoSimSettings s_;
  std::unique_ptr<plant::PlantBackend> plant_;
  UdpSocket socket_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  IoBoardCounters c_;
  plant::Measurement m_;
  SensorFrame out_;
  SensorBytes out_bytes_{};
  CommandFrame in_;
  std::array<std::uint8_t, 256> rx_{};
  ChannelVector held_;  // what the outputs drive
  ChannelVector zero_;
  std::uint64_t board_step_ = 0;
  bool armed_ = false, tripped_ = false, enabled_ = false;
  std::int64_t last_frame_ns_ = 0;
  // Late answers waiting to be sent, in order (late_s is one value, so they leave in order).
  struct Delayed {
    std::int64_t due_ns;
    SensorBytes bytes;
    sockaddr_in to;
  };
  std::array<Delayed, 1024> delayed_{};
  std::size_t delayed_head_ = 0, delayed_count_ = 0;
};

}  // namespace amb::hardware
