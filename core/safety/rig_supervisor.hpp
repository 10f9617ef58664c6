#pragma once
// What stands between the cable and the coils in amb-rig (and in amb-sim, which runs the same object so
// that a lockstep run with faults stays bit-identical to it): a watchdog on the age of the shore's
// commands, the rig's local fallback controller, and the handover back to the shore.
//
//   age(k)   = k - the newest from_step of a valid command received by step k (k + 1 before any)
//   trip     : age(k) > watchdog_threshold_steps(e) + F   (default: the design loop delay + 3 samples;
//              F the forecast steps that newest command carries, [realtime] forecast_steps: the rig
//              plays the shore's forecast before it holds a command; F = 0 once the rig has gone
//              without its designed commands for more than F + threshold - L steps in a row, so that
//              late commands' forecasts never stand in for the designed loop for long)
//
//   shore ──trip──> fallback ──fresh and synchronized──> handover ──blend done──> shore
//                      ^                                    |
//                      +────────────────trip────────────────+
//
// - shore: the shore's command due at step k (the playout buffer's, or the one held) goes to the coils;
//   the fallback PID tracks the sensors (core/control/pid_controller.hpp track()), and a slow average of
//   the applied command (two 50 ms lags) follows the bias it would need (gravity).
// - fallback: the watchdog tripped at step k. The held command still acts over [t_k, t_k+1) (the
//   fallback's first command is computed from sample k and acts from k+1: designed for the computation
//   sample alone); the PID starts bumplessly from the average applied command (start_from()), and the
//   coils get a ramp over [safety] takeover_s from the last applied command to the fallback's, so that
//   neither the held command's 1X content nor its bias reaches them as a step.
// - handover: commands are fresh again (age <= loop delay) and the shore says its controller is
//   synchronized (kCommandSynchronized, after [safety] sync_s of fresh samples); the coils get
//   (1 - b) fallback + b shore, b rising linearly to 1 over [safety] handover_s. A trip in between goes
//   back to the fallback, ramped from the blend.
//
// With [safety] fallback = false the watchdog still counts its trips but the shore's (held) command
// goes on acting: the bare loop, for study.
//
// landing ([landing], on by default): the rig puts the rotor down itself, whoever was in control:
//
//   any mode ──request_landing() / fallback cannot hold──> spin-down ──> descent ──> settle ──>
//              amplifiers off ──> landed
//
// - requested after the experiment's last step, on SIGTERM/SIGINT, at [landing] at_s (on command), or by
//   the supervisor itself when on the fallback for [landing] hold_grace_s a displacement passes
//   hold_fraction of the clearance (the fallback cannot hold);
// - the fallback PID takes over as after a trip (bumpless, the takeover ramp) and the shore's commands no
//   longer count;
// - spin-down: the drive brakes at spin_down_rpm_per_s (act_on() tells the plant once) until the speed
//   is below 1 rad/s; descent: the PID's reference ramps over descent_s from the centre to 90 % of the way
//   to the rig file's rest_V (just above the touchdown bearings); settle: held there for settle_s;
//   amplifiers off: the command ramps to zero and the plant's amplifiers switch off over amplifiers_off_s,
//   then it settles onto the bearings: landed once no sensor moved by 1 % of the clearance over rest_s
//   (2 s at most); landed: 0 V.
//
// step() is REAL-TIME SAFE: fixed-size state, no allocation, no exception, no log line.
#include <cstdint>

#include "core/control/pid_controller.hpp"
#include "core/experiment/experiment.hpp"
#include "core/link/lockstep_link.hpp"
#include "core/plant/plant.hpp"
#include "core/util/channels.hpp"

namespace amb::safety {

/// Who commands the coils: the values of amb::msg::kRigMode*.
enum class RigMode : std::uint32_t { kShore = 0, kFallback = 1, kHandover = 2, kLanding = 3 };
/// The values of amb::msg::kLandingPhase*.
enum class LandingPhase : std::uint32_t {
  kNone = 0, kSpinDown = 1, kDescent = 2, kSettle = 3, kAmplifiersOff = 4, kLanded = 5
};
/// Why the rig lands: the values of amb::msg::kLandingReason*.
enum class LandingReason : std::uint32_t {
  kNone = 0,
  kEndOfRun = 1,
  kSignal = 2,
  kCannotHold = 3,
  kCommand = 4,
  kHardware = 5,  // the hardware link is degraded (plant::BackendHealth::degraded)
};

const char* to_string(RigMode m) noexcept;
const char* to_string(LandingPhase p) noexcept;
const char* to_string(LandingReason r) noexcept;

/// The most steps a landing of experiment `e` takes from the rig's top speed (a bound for the loops).
std::int64_t max_landing_steps(const experiment::Experiment& e) noexcept;

struct SupervisorCounters {
  std::uint64_t watchdog_trips = 0;  // steps at which the age passed the threshold (each entry, not each step)
  std::uint64_t handovers = 0;       // blends back to the shore completed
  std::uint64_t fallback_steps = 0;  // steps on the fallback or in a blend
  std::uint64_t landing_steps = 0;   // steps of the landing
};

/// True when every voltage of `v` is finite and within +-limit_V: the only commands the rig applies.
bool command_is_valid(const ChannelVector& v, double limit_V) noexcept;

/// The fallback controller of experiment `e` as a discrete LTI system sensor volts -> command volts (its
/// polarity included), for the loop analyses: designed for one sample of loop delay. Not real-time;
/// throws ConfigError for bad gains.
numerics::StateSpace fallback_model(const experiment::Experiment& e);

class RigSupervisor {
 public:
  /// Not real-time: builds and configures the fallback PID from e.fallback_gains. Throws ConfigError
  /// for bad gains (naming the rig file's key) when the fallback or the landing is on.
  explicit RigSupervisor(const experiment::Experiment& e);

  /// REAL-TIME SAFE. Step k: `m` is the measurement at t_k, `shore` the shore's command for step k (the
  /// one due, or the last one held), `newest_from` the newest from_step of a valid command received by
  /// now (-1: none), `newest_forecast_steps` the forecast that command carries (realtime; 0: none): the
  /// watchdog counts its threshold from the end of it, while `shore` has not been off its design (not
  /// applied at its apply_step) for longer (experiment::watchdog_cover_steps). Returns the voltages to
  /// hold over [t_k, t_k+1); mode() says who computed them.
  const ChannelVector& step(std::int64_t k, const plant::Measurement& m, const link::RigCommand& shore,
                            std::int64_t newest_from, int newest_forecast_steps = 0) noexcept;

  RigMode mode() const noexcept { return mode_; }

  /// Asks for a landing from the next step() on (ignored when [landing] enabled = false or landing
  /// already). REAL-TIME SAFE.
  void request_landing(LandingReason why) noexcept;
  /// Tells the plant what the landing's phase asks of the drive and the amplifiers, once per phase:
  /// call after each step(). REAL-TIME SAFE.
  void act_on(plant::PlantBackend& plant) noexcept;
  bool landing() const noexcept { return mode_ == RigMode::kLanding; }
  bool landed() const noexcept { return phase_ == LandingPhase::kLanded; }
  LandingPhase landing_phase() const noexcept { return phase_; }
  LandingReason landing_reason() const noexcept { return reason_; }
  /// The first step of the landing (-1: none).
  std::int64_t landing_start_step() const noexcept { return landing_start_; }
  /// The age of the newest valid command at the last step.
  std::int64_t age_steps() const noexcept { return age_; }
  int threshold_steps() const noexcept { return threshold_; }
  const SupervisorCounters& counters() const noexcept { return counters_; }

 private:
  void enter_fallback(bool start_pid) noexcept;
  void enter_landing(std::int64_t k) noexcept;
  /// One step of the PID in control, ramped from from_V_ over the takeover (the fallback and the landing).
  void fallback_step() noexcept;
  void step_modes(bool over, bool fresh, bool synchronized, const link::RigCommand& shore) noexcept;
  void landing_step(std::int64_t k, const plant::Measurement& m, double ref) noexcept;
  void next_phase(LandingPhase p, std::int64_t k) noexcept;

  const experiment::Experiment& e_;
  control::PidController pid_;
  bool enabled_;
  int threshold_, fresh_steps_, takeover_steps_, handover_steps_;
  double polarity_, bias_alpha_;
  RigMode mode_ = RigMode::kShore;
  bool tripped_ = false;
  std::int64_t age_ = 0;
  std::int64_t off_design_ = 0;  // steps in a row whose shore command was not the one designed for them
  int ramp_ = 0;                 // samples into the takeover ramp or the handover blend
  ChannelVector out_;            // the command of this step
  ChannelVector from_V_;         // the takeover ramp starts here (the last command applied)
  ChannelVector bias_lag_V_;     // the first of the two lags of the average below
  ChannelVector bias_V_;         // slow average of the applied command: the fallback's starting bias
  ChannelVector fallback_next_;  // the fallback's command for the next step
  control::ControllerInput in_;
  control::ControllerOutput pid_out_;
  SupervisorCounters counters_;
  // landing
  bool landing_enabled_;
  LandingReason requested_ = LandingReason::kNone, reason_ = LandingReason::kNone;
  LandingPhase phase_ = LandingPhase::kNone;
  bool act_pending_ = false;  // the phase just changed: act_on() has something to tell the plant
  std::int64_t landing_at_step_;  // [landing] at_s as a step (-1: none)
  std::int64_t landing_start_ = -1, phase_start_ = 0, fallback_since_ = 0;
  int descent_steps_, settle_steps_, off_steps_, rest_steps_, spin_down_limit_steps_, hold_grace_steps_;
  double spin_down_rate_rad_s2_, off_ramp_s_, hold_limit_V_, clearance_V_;
  int rest_limit_steps_;
  ChannelVector rest_V_;      // the rig file's rest position, per sensor channel
  ChannelVector rest_from_V_; // the sensors at the start of the current rest_s block
  ChannelVector off_from_V_;  // the command when the amplifiers began to switch off
};

}  // namespace amb::safety
