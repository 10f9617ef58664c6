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
};

}  // namespace amb::plant
