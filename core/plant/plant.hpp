#pragma once
// The meeting point of the rig and whatever sits behind it: a simulated plant integrated by CVODE, or
// hardware I/O. amb-rig, amb-sim and the tests all drive a PlantBackend the same way:
//
//   backend.configure();           // allocate, validate (may throw ConfigError)
//   backend.reset();               // initial state at t = 0
//   loop: backend.measure(m);      // sample k at t_k                       (real-time safe)
//         backend.step(command);   // advance t_k -> t_k+1, command held    (real-time safe)
//         backend.truth(t);        // ground truth at t_k+1, for the monitor  (real-time safe)
//
// Real-time safe methods do not allocate, block or throw; a failure is reported in the return value.
// A simulated backend is one const plant model, which others may share, and one state of it
// (core/backend/simulated_backend.hpp).
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/rig/rig_description.hpp"
#include "core/util/latency_histogram.hpp"
#include "core/util/channels.hpp"

namespace amb::plant {

/// What the rig publishes at a sampling instant.
struct Measurement {
  std::int64_t step = 0;
  double time_s = 0.0;
  ChannelVector sensor_V;
  double speed_rad_s = 0.0;
  double rotor_angle_rad = 0.0;
  bool saturated = false;
  bool contact = false;
};

/// Ground truth of a simulated plant (the monitor's view; never given to the controller).
struct Truth {
  double time_s = 0.0;
  ChannelVector displacement_sensor_m;   // at the sensor planes (beam: rad)
  ChannelVector displacement_bearing_m;  // at the bearing planes (beam: rad)
  ChannelVector current_A;
  ChannelVector force_N;  // beam: torque in N m
  double speed_rad_s = 0.0;
  double rotor_angle_rad = 0.0;
  bool contact = false;
  std::uint32_t touchdown_events = 0;
  double contact_force_N = 0.0;  // the largest normal contact force on a touchdown bearing (beam: rail, N m)
};

/// What the rig has asked of the drive and the amplifiers (its landing, core/safety/landing.hpp). A
/// simulated plant follows it in its model; hardware brakes its motor and drops the amplifier enable.
struct DriveState {
  double spin_down_t0_s = std::numeric_limits<double>::infinity();  // the drive brakes from here on
  double spin_down_rate_rad_s2 = 0.0;
  double amplifiers_off_t0_s = std::numeric_limits<double>::infinity();  // the amplifiers switch off here
  double amplifiers_off_ramp_s = 0.0;  // over which their currents fall to zero
};

enum class StepStatus { kOk, kSolverFailure };

/// A hardware backend's account of its link to the hardware (core/hardware/), read by the rig loop each
/// step; a simulated backend's stays all zero. A sensor frame is bad when it is missing at its sample, late
/// (it came after its sample had passed), out of sequence, duplicated, or fails its CRC or layout check.
struct BackendHealth {
  std::uint64_t frames_ok = 0;         // sensor frames received in time and in sequence
  std::uint64_t missing = 0;           // samples whose sensor frame was not there (the last one is held)
  std::uint64_t late = 0;              // sensor frames that arrived after their sample
  std::uint64_t out_of_sequence = 0;   // sensor frames ahead of the sequence (a board that skipped)
  std::uint64_t duplicated = 0;        // a sensor frame received again
  std::uint64_t crc_failed = 0;        // sensor frames that failed their CRC
  std::uint64_t malformed = 0;         // wrong length, magic, type or channel count
  std::uint64_t board_bad_frames = 0;  // command frames the board refused (its own count)
  std::uint32_t consecutive_bad = 0;   // samples in a row without a good sensor frame
  bool board_watchdog = false;         // the board's watchdog has zeroed its outputs
  /// The rig must go to its safe state: consecutive_bad reached the threshold, or the board's watchdog
  /// tripped, or the device failed. Latched.
  bool fault = false;
  const char* fault_reason = "";  // a static string
  /// The link still answers but loses too many frames (udp_io: hardware.land_after_bad_fraction of the
  /// last land_window_s): the rig lands on its fallback, on the frames that still come. Latched.
  bool degraded = false;
  std::uint32_t bad_in_window = 0;  // samples without a good frame among the last land_window_s
};

/// The health of a backend that has none to report (simulated plants).
inline const BackendHealth kHealthy{};

class PlantBackend {
 public:
  virtual ~PlantBackend() = default;
  PlantBackend() = default;
  PlantBackend(const PlantBackend&) = delete;
  PlantBackend& operator=(const PlantBackend&) = delete;
  PlantBackend(PlantBackend&&) = delete;
  PlantBackend& operator=(PlantBackend&&) = delete;

  /// Allocates and validates. May throw ConfigError. Not real-time safe.
  virtual void configure() = 0;
  virtual const PlantInfo& info() const = 0;
  /// Puts the plant in its initial state at t = 0, step 0. Not real-time safe (may reinitialise solvers).
  virtual void reset() = 0;
  /// The sample at the current step. Real-time safe.
  virtual void measure(Measurement& out) noexcept = 0;
  /// Advances one sample with `command_V` held (zero-order hold); the backend clips to the amplifier
  /// range and replaces non-finite entries by 0 before anything reaches an actuator. Real-time safe.
  virtual StepStatus step(const ChannelVector& command_V) noexcept = 0;
  /// Ground truth at the current step. Real-time safe.
  virtual void truth(Truth& out) const noexcept = 0;
  /// What went wrong in the last failed step ("" if nothing). Real-time safe.
  virtual const char* last_error() const noexcept { return ""; }
  /// Current step index k (t = k * Ts).
  virtual std::int64_t current_step() const noexcept = 0;
  /// From the current step on, the drive brakes at `rate_rad_s2` down to standstill (where the rig drives
  /// the speed). Real-time safe.
  virtual void spin_down(double rate_rad_s2) noexcept = 0;
  /// From the current step on, the amplifiers are off: their currents fall to zero over `ramp_s`, and
  /// nothing the rig commands reaches the coils any more. Real-time safe.
  virtual void amplifiers_off(double ramp_s) noexcept = 0;
  /// The link to the hardware (simulated: always healthy). Real-time safe.
  virtual const BackendHealth& health() const noexcept { return kHealthy; }
  /// Outputs to zero and the amplifier disabled, at once (the rig's safe state at a fault and at exit; a
  /// hardware backend's destructor does it too). Real-time safe. Simulated: nothing to do.
  virtual void zero_outputs() noexcept {}
  /// False on hardware: truth() then reports the sensors' view (displacement = sensor_V / sensor gain, no
  /// force or current), and the monitor judges from the sensors.
  virtual bool has_plant_truth() const noexcept { return true; }
  /// The time each sample's exchange with the hardware took (send to answer), or null (no exchange).
  virtual const LatencyHistogram* exchange_times() const noexcept { return nullptr; }
};

}  // namespace amb::plant
