#pragma once
// The rig's local fallback controller, as its rig file states it ([fallback]): a decentralized PID per
// channel (core/control/pid_controller.hpp), designed for the computation sample alone (its command,
// computed from the sample at t_k, acts over [t_k+1, t_k+2)), because it runs inside amb-rig and needs no
// cable. The gains belong to the rig (its plant and its sample rate), which is why they live in its file;
// tests/safety/fallback_design_test.cpp closes each shipped rig's linear plant with them and holds the
// loop stable at one sample of delay.
//
//   [fallback]
//   polarity = 1.0                # +1: a positive command moves the reading down (u = -PID(y));
//                                 # -1: the command acts the other way (u = +PID(y))
//   kp = 0.7                      # V/V
//   ki = 15.0                     # 1/s
//   kd = 1.9e-3                   # s
//   derivative_filter_s = 16e-6   # tau_d of the derivative's filter
//   lowpass_hz = 1200.0           # 0: none
//   notch_hz = 546.0              # 0: none
//   notch_quality = 3.0
#include <toml++/toml.h>

#include <string>

namespace amb::rig {

struct FallbackGains {
  bool present = false;  // the rig file has a [fallback] table
  double polarity = 1.0;
  double kp = 0.0;
  double ki = 0.0;
  double kd = 0.0;
  double derivative_filter_s = 0.0;
  double lowpass_hz = 0.0;
  double notch_hz = 0.0;
  double notch_quality = 1.0;
};

/// [fallback] of a parsed rig file (present = false when absent). `sample_time_s` bounds the filter
/// frequencies below Nyquist. Throws ConfigError naming `label`.fallback.KEY and the value.
FallbackGains parse_fallback_gains(const toml::table& rig_root, const std::string& label, double sample_time_s);

/// The resolved table, for config.resolved.toml.
toml::table fallback_gains_to_toml(const FallbackGains& g);

}  // namespace amb::rig
