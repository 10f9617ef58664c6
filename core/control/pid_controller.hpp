#pragma once
// Decentralized PID: one independent loop per sensor/command channel pair, the industrial baseline of
// dissertation sec. 5.1.4. Each channel regulates its sensor voltage y to zero:
//
//   u = -( kp y + ki \int y dt + kd s/(tau_d s + 1) y ),   optionally followed by a 2nd-order low-pass,
//
// discretised per sample Ts with backward Euler (integral and derivative filter):
//
//   I[k] = I[k-1] + ki Ts y[k]                           (skipped while saturated in the same direction)
//   D[k] = tau_d/(tau_d+Ts) D[k-1] + (y[k]-y[k-1])/(tau_d+Ts)
//   v[k] = -( kp y[k] + I[k] + kd D[k] )
//
// Two optional biquads (biquad.hpp) follow on the output, both by the bilinear transform prewarped to
// their centre:
// a notch (notch_hz > 0, quality notch_quality) and a Butterworth low-pass (lowpass_hz > 0). The notch is
// what lets a decentralized PID levitate the flexible rotor: its sensors sit outboard of the AMBs, and the
// second bending mode (about 550 Hz) has its node between sensor and actuator, so that any phase-lead
// controller feeds it energy; the notch removes the loop gain there (gain stabilisation).
// The output is clipped to +-command_limit_V. Anti-windup is conditional integration: when the clipped
// output is at a limit and this sample's integral increment would push further into it, the integral
// keeps its previous value.
//
// Untrusted input: a non-finite sample, or one beyond +-sensor_limit_V, is rejected (the last good value
// of that channel is held) and flagged as input_rejected.
//
// update() is real-time safe: all state lives in fixed-size arrays (kMaxChannels); nothing allocates.
#include <array>
#include <string>

#include "core/control/biquad.hpp"
#include "core/control/controller.hpp"
#include "core/numerics/state_space.hpp"

namespace amb::control {

struct PidGains {
  double kp = 0.8;                     // V/V
  double ki = 20.0;                    // 1/s (V per V s)
  double kd = 0.6e-3;                  // s   (V per V/s)
  double derivative_filter_s = 50e-6;  // tau_d of the derivative's first-order filter
  double lowpass_hz = 0.0;             // 0: no output low-pass
  double notch_hz = 0.0;               // 0: no notch; else the centre of a notch on the output
  double notch_quality = 2.0;          // Q = centre / -3 dB bandwidth
};

/// Gains tuned for the flexible rotor rig (configs/rigs/rotor.toml) at 12 kHz.
inline PidGains default_rotor_pid_gains() {
  // Tuned on the 92-state linear model of the rotor loop (amb-design full.mat: FE rotor, AMBs, Copley
  // amplifiers, Kaman probes with their anti-aliasing filter) closed through one sample of loop delay:
  // kd, tau_d and the low-pass minimise the spectral radius of the discrete closed loop (ki fixed at
  // 15 1/s); kp was then raised from 0.49 to 0.7 for a stiffer pull-in on the nonlinear plant. Spectral
  // radius 0.99928 at L = 1 (slowest mode 252 Hz), unstable (1.0009) at L = 2: these gains hold one
  // sample of delay only. The notch at the second bending mode is essential (without it no PID gains
  // stabilise the loop: that mode's node lies between the outboard sensors and the AMBs).
  PidGains g;
  g.kp = 0.7;
  g.ki = 15.0;
  g.kd = 1.9e-3;
  g.derivative_filter_s = 16e-6;
  g.lowpass_hz = 1200.0;
  g.notch_hz = 546.0;
  g.notch_quality = 3.0;
  return g;
}

struct PidControllerOptions {
  std::string name = "pid";
  int channels = 4;
  double sample_time_s = 1.0 / 12000.0;
  int loop_delay_steps = 1;
  double command_limit_V = 10.0;
  double sensor_limit_V = 10.0;
};

class PidController final : public Controller {
 public:
  PidController(PidGains gains, PidControllerOptions options);

  std::string name() const override { return options_.name; }
  /// Validates the gains (ConfigError naming the field and value). Not real-time.
  void configure() override;
  /// Clears integrators, filters and the held inputs. Bounded, no allocation.
  void activate() override;
  /// REAL-TIME SAFE.
  void update(const ControllerInput& in, ControllerOutput& out) noexcept override;
  /// REAL-TIME SAFE. Follows the sensors while another controller acts: the derivative filter and the held
  /// inputs advance with `in` as update() would advance them; the integral and the output filters stay
  /// as they are and nothing is output. Keeps a standby controller warm for start_from().
  void track(const ControllerInput& in) noexcept;
  /// REAL-TIME SAFE. Bumpless start after track(): per channel the integral is set so that the
  /// unfiltered output at the current input is `start_V`, and the output filters to their steady state
  /// at that value (both have unit gain at DC), so the output continues from `start_V` without a step.
  void start_from(const ChannelVector& start_V) noexcept;
  /// REAL-TIME SAFE. Zero command, state cleared.
  void deactivate() noexcept override;
  int loop_delay_steps() const override { return options_.loop_delay_steps; }
  int input_size() const override { return options_.channels; }
  int output_size() const override { return options_.channels; }

  const PidGains& gains() const { return gains_; }

  /// The unclipped controller as a discrete state-space model (block diagonal over the channels; per
  /// channel the states are I, D, y[k-1] and, with a low-pass, its two states). Not real-time.
  numerics::StateSpace to_state_space() const;
  /// to_state_space(); after configure() (the filter coefficients are computed there), else
  /// std::logic_error. Not real-time.
  std::optional<numerics::StateSpace> linear_model() const override;

 private:
  struct Channel {
    double integral = 0.0;
    double derivative = 0.0;
    double previous_y = 0.0;
    double last_good_y = 0.0;
    BiquadState notch, lowpass;
  };
  PidGains gains_;
  PidControllerOptions options_;
  std::array<Channel, kMaxChannels> ch_{};
  Biquad notch_, lowpass_;  // identity when off
  bool active_ = false;
  bool configured_ = false;
};

}  // namespace amb::control
