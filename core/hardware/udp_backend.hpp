#pragma once
// `[hardware] kind = "udp_io"`: the rig's plant is a board (an FPGA or DSP target beside the rig, or
// amb-io-sim) that answers command frames with sensor frames over UDP (core/hardware/udp_frame.hpp,
// docs/hardware.md). The frames carry no authentication: the link must be a dedicated point-to-point cable.
//
//   configure(): opens and connects the socket, sends kReset until the board answers with sensor frame 0
//                (ConfigError naming hardware.board after connect_timeout_s).
//   measure(k):  the sensor frame of sample k, received during step k-1's wait or drained now without
//                waiting; none there: counted missing, the last values held.
//   step(u):     u clipped to the amplifier range (NaN/Inf -> 0) goes out as command frame k; then waits at
//                most receive_timeout_s for sensor frame k+1 (the exchange time, send to receipt, is
//                recorded). A frame that comes after its sample is late; one ahead of the sequence, out of
//                sequence; one seen twice, duplicated; one failing its CRC or layout, refused. Each counts,
//                and fault_after_bad_frames samples in a row without a good frame (or the board's watchdog
//                flag) set health().fault: the board is gone, the outputs go to zero. A link that still
//                answers but leaves land_after_bad_fraction of the last land_window_s without a good frame
//                sets health().degraded: the rig lands on its fallback with the frames that still come.
//   zero_outputs() and the destructor: a kFinal frame (zero volts, amplifier disabled).
// Everything but configure(), reset() and the destructor is REAL-TIME SAFE
// (tests/hardware/udp_backend_test.cpp counts allocations).
#include "core/experiment/hardware_settings.hpp"
#include "core/hardware/udp_frame.hpp"
#include "core/hardware/udp_socket.hpp"
#include "core/plant/plant.hpp"
#include "core/util/latency_histogram.hpp"

#include <cstdint>
#include <vector>

namespace amb::hardware {

class UdpBackend : public plant::PlantBackend {
 public:
  UdpBackend(plant::PlantInfo info, experiment::UdpIoSettings settings);
  ~UdpBackend() override;

  void configure() override;
  const plant::PlantInfo& info() const override { return info_; }
  /// The reset handshake again. Not real-time safe (waits for the board).
  void reset() override;
  void measure(plant::Measurement& out) noexcept override;
  plant::StepStatus step(const ChannelVector& command_V) noexcept override;
  /// The sensors' view: displacement = sensor_V / sensor gain; no current or force.
  void truth(plant::Truth& out) const noexcept override;
  std::int64_t current_step() const noexcept override { return k_; }
  const plant::BackendHealth& health() const noexcept override { return health_; }
  void zero_outputs() noexcept override;
  /// The board drives no motor: the speed is not the rig's to bring down. Real-time safe.
  void spin_down(double /*rate_rad_s2*/) noexcept override {}
  /// From now on every command frame carries zero volts and the amplifier disabled (the landing's last
  /// phase; the board still answers, so the rig watches the rotor settle). Real-time safe.
  void amplifiers_off(double /*ramp_s*/) noexcept override { amplifiers_off_ = true; }
  bool has_plant_truth() const noexcept override { return false; }

  /// Send to receipt of the answering sensor frame, for the exchanges that completed within the wait.
  const LatencyHistogram* exchange_times() const noexcept override { return &exchange_; }
  /// The local address (its port, when hardware.local asked for port 0).
  sockaddr_in local_address() const { return socket_.local_address(); }

 private:
  /// Receives until sensor frame `want` or the deadline; every other frame is counted. True: got it.
  bool receive_until(std::uint64_t want, std::int64_t deadline_ns) noexcept;
  void count_bad_sample() noexcept;
  /// The sample's verdict into the window of the last land_window_s (health_.degraded past the fraction).
  void record_window(bool bad) noexcept;
  void handshake();

  plant::PlantInfo info_;
  experiment::UdpIoSettings s_;
  UdpSocket socket_;
  CommandFrame cmd_;
  CommandBytes cmd_bytes_{};
  SensorFrame in_;
  SensorFrame last_;  // the newest good sensor frame (its values are held when one is missing)
  std::array<std::uint8_t, 256> rx_{};
  std::int64_t k_ = 0;
  bool have_ = false;                           // sensor frame k_ is in last_
  bool amplifiers_off_ = false;                 // the landing switched the amplifier off
  std::int64_t measured_ = -1;                  // the step measure() last counted
  std::uint64_t last_seq_ = ~std::uint64_t{0};  // the newest good sequence number received
  plant::BackendHealth health_;
  std::vector<std::uint8_t> window_;  // 1: that sample had no good frame; a ring sized in configure()
  std::size_t window_at_ = 0;
  std::uint32_t degraded_after_ = 0;  // bad samples in a full window that make the link degraded
  LatencyHistogram exchange_;
  bool final_sent_ = false;
};

}  // namespace amb::hardware
