#pragma once
// One experiment file (configs/experiments/*.toml), read strictly and resolved: every default filled in,
// every sub-table checked by the component that owns it, so that a bad value fails before any process
// starts. Every process of a distributed run reads the same resolved file.
//
//   name = "demo"                      # run folder runs/<name> by default
//   rig = "beam"                       # "beam" | "rotor"
//   rig_file = "../rigs/beam.toml"     # relative to this file
//   mode = "lockstep"                  # "lockstep" | "realtime"
//   duration_s = 4.0
//   rig_id = 1
//   [plant]       backend scenario: initial state, speed profile ([plant.speed]), noise
//   [controller]  kind = "lqg" | "statespace" | "pid" | "tpf" | "hinf"; design_loop_delay_steps; file
//   (statespace);
//                 kp, ki, kd, derivative_filter_s, lowpass_hz, notch_hz, notch_quality (pid);
//                 tpf_file, process_noise, sensor_noise, integral_gain, notch_hz, notch_quality,
//                 reduced_order_per_axis, predictor = "truncated" | "full", disturbance_noise (tpf);
//                 [controller.regulator] target = "displacement" | "force" | "voltage", design_speed_rpm,
//                 on_at_s, ramp_s, exosystem_noise, method = "constant" | "dre" | "frozen" | "table",
//                 min_speed_rpm, max_speed_rpm, table_step_rpm, min_decay_rad_s, anti_stable, feedback =
//                 "output" | "state" (the unbalance regulator: tpf on the rotor, lqg on the beam; "state":
//                 the rotor's truth instead of the observer's estimate, amb-sim only); output_weight,
//                 input_weight, integral_weight, process_noise, sensor_noise (rotor lqg)
//   [link]        the cable (core/link/link_config.hpp)
//   [dds]         shore_domain, subsea_domain, qos_file, partition, discovery (multi-host),
//                 security_dir (DDS Security)
//   [[windows]]   label, t0_s, t1_s: phases reported separately in summary.json
//   [monitor]     status_period_s
//   [realtime]    jitter_budget_steps (realtime only; default 2 ms of samples): the rig's playout buffer
//                 beyond the cable; forecast_steps (default 0): the forecast each command carries, which
//                 the rig plays when the commands after it do not come; forecast = "model" (the
//                 controller's own, tpf only) | "periodic" (the revolution before, rotor)
//   [safety]      fallback, watchdog_steps, takeover_s, handover_s, sync_s: the rig's watchdog, its local
//                 fallback controller (gains in the rig file's [fallback]) and the handover back to shore
//   [fault.command] kind = "nan" | "inf" | "out_of_range", start_s, end_s: a broken shore controller
//   [run] restart = ["shore", "link"]: realtime only, amb-run starts these again when they die mid-run
//   [run] host_check_s = 5: realtime only, amb-run probes the host at the rig's rate first (host_check.json)
//   [hardware]    kind = "simulated" | "udp_io" | "comedi": what amb-rig drives (hardware_settings.hpp)
//   [run.placement.<rig|shore|link|monitor>]  cpus = [1], policy = "other" | "fifo" | "rr", priority,
//                 dds_priority, idle_latency_us: where amb-run's processes run and at which scheduling
#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "core/experiment/hardware_settings.hpp"
#include "core/experiment/phase_window.hpp"
#include "core/link/link_config.hpp"
#include "core/rig/fallback_gains.hpp"
#include "core/rig/rig_description.hpp"
#include "core/util/channels.hpp"

namespace amb::experiment {

struct DdsSettings {
  int shore_domain = 10;
  int subsea_domain = 11;
  std::string qos_file;                    // resolved absolute path ("" = built-in defaults)
  std::string partition;                   // isolates concurrent runs; amb-run sets a unique one
  std::vector<std::string> initial_peers;  // multi-host: unicast locators "IP" or "IP:port"
  std::string discovery_server;            // multi-host option: "IP:port" of a Fast DDS discovery server
  std::string security_dir;                // DDS Security: resolved absolute folder of `./amb pki` ("" = off)
};

struct ControllerSettings {
  std::string kind = "lqg";         // "lqg" | "statespace" | "pid" | "tpf" | "hinf"
  int design_loop_delay_steps = 0;  // 0: the experiment's loop delay
  std::string file;                 // statespace: .mat with A, B, C, D, Ts
  // pid: decentralized PID on every sensor voltage (core/control/pid_controller.hpp); defaults are the
  // rotor's tuned gains.
  double kp = 0.0;                   // V/V
  double ki = 0.0;                   // 1/s
  double kd = 0.0;                   // s
  double derivative_filter_s = 0.0;  // tau_d of the derivative filter
  double lowpass_hz = 0.0;           // 0: no output low-pass
  double notch_hz = 0.0;             // 0: no notch
  double notch_quality = 0.0;
  // tpf: output-feedback truncated predictor feedback (core/control/tpf_controller.hpp), rotor only.
  std::string tpf_file;         // TPF design .mat from `amb-design tpf` on axis_design.mat
  double process_noise = 5e-2;  // Kalman input noise covariance (V^2)
  double sensor_noise = 1e-5;   // Kalman output noise covariance (V^2)
  double integral_gain = 50.0;  // V per V s
  int reduced_order_per_axis =
      0;  // tpf: > 0 runs a Hankel-reduced (AB09ND) controller of this order per axis
  // lqg (rotor): the weights of core/design/rotor_design.hpp (process_noise, sensor_noise shared with
  // tpf, with the LQG's defaults 3.0 and 1e-5 there).
  double lqg_output_weight = 9.8;       // 1/V^2 on C'C
  double lqg_input_weight = 1.0;        // 1/V^2
  double lqg_integral_weight = 0.0;     // 1/(V s)^2; 0: no integrators
  std::string predictor = "truncated";  // tpf: "truncated" (5.5b) or "full" (with the commands in flight)
  double disturbance_noise = 0.0;       // tpf: > 0 estimates an input disturbance (V^2 per sample)
  // Every controller: a step of the position reference on every channel (the controller regulates
  // y - r), in the rig's displacement unit (m or rad), at reference_step_time_s. 0: regulate to centre.
  double reference_step = 0.0;
  double reference_step_time_s = 0.0;
  // [controller.regulator], the unbalance regulator of sections 4.2 and 5.2
  // (core/control/regulator_controller.hpp): on the rotor (kind = "tpf") with this TPF as its stabilizing
  // part, on the beam (kind = "lqg") with a full-predictor LQR in place of the LQG.
  struct Regulator {
    bool enabled = false;           // the table is present
    std::string target;             // "displacement" (5.11) | "force" (5.12)
    double design_speed_rpm = 0.0;  // the exosystem's (and the gyroscopic term's) speed
    double on_at_s = 1.0;           // the regulator term is switched on here ...
    double ramp_s = 0.1;            // ... and reaches full strength this much later
    double exosystem_noise = 1e-2;  // N^2 per sample: the observer's random walk on the unbalance forces
    // At time-varying speed (section 4.3, core/control/dre_controller.hpp): "constant" (the regulator of
    // 4.2 at design_speed_rpm), "dre", "frozen" (Pi(omega) without the DRE's dynamics) or "table"
    // (constant-speed regulators every table_step_rpm, switched by speed).
    std::string method = "constant";
    double min_speed_rpm = 0.0;     // the observer's schedule (0: design_speed_rpm / 4)
    double max_speed_rpm = 0.0;     // (0: the rig's max_speed_rpm)
    double table_step_rpm = 250.0;  // method = "table"
    double min_decay_rad_s = 20.0;  // the mirrored zero-dynamics poles' least decay
    // The anti-stable zero dynamics: "stabilized" (K_r of (4.34): e = K_r beta, what the dissertation
    // builds) or "bounded" (no K_r: their bounded solution at the measured speed, e = 0 at constant speed).
    std::string anti_stable = "stabilized";
    // "output": the observer's estimate of [x; w; d] (what amb-shore runs); "state": the rotor plant's truth
    // mapped to the design model's state (core/backend/rotor_design_truth.hpp), which only amb-sim has (dre,
    // frozen and table on the rotor; the comparison of the dissertation's figures 6.3-6.4).
    std::string feedback = "output";
  } regulator;
};

/// Where amb-run's processes run and at which scheduling (`[run.placement.<process>]`, process one of rig,
/// shore, link, monitor). Each process applies its own entry at start (dds::apply_placement): the CPU list
/// for the whole process, Fast DDS's threads and the log publisher at `dds_priority`, the loop thread at
/// `priority` (SCHED_FIFO / SCHED_RR only; `policy = "other"` leaves both at the default time sharing).
struct Placement {
  std::vector<int> cpus;         // empty: every CPU
  std::string policy = "other";  // "other" | "fifo" | "rr"
  int priority = 0;              // the loop thread, 1..98 for fifo / rr
  int dds_priority = 0;          // Fast DDS's threads, the log publisher and housekeeping; below priority
  // The longest wake-up from a CPU idle state the process accepts while it runs, in us (PM QoS,
  // core/util/cpu_idle_latency.hpp); 0: idle CPUs poll. -1 (absent): no request.
  int idle_latency_us = -1;
};

/// [safety]: what the rig does when the shore's commands stop being valid (core/safety/rig_supervisor.hpp).
struct SafetySettings {
  bool fallback = true;       // the rig's local controller takes over when the watchdog trips
  int watchdog_steps = 0;     // trip when the newest valid command is older than this; 0: loop_steps + 3
  double takeover_s = 10e-3;  // ramp from the held command to the fallback's, after a trip
  double handover_s = 20e-3;  // blend from the fallback's command to the shore's, on the way back
  double sync_s = 50e-3;      // the shore says it is synchronized after answering fresh samples this long
};

/// [landing]: how amb-rig puts the rotor (or the beam) down (core/safety/rig_supervisor.hpp): after the
/// experiment's last step, on SIGTERM/SIGINT, when the fallback cannot hold it, or at `at_s` (on command):
/// the drive brakes, the reference descends to the rig file's rest position, the amplifiers switch off.
struct LandingSettings {
  bool enabled = true;
  double spin_down_rpm_per_s = 20000.0;  // the drive's braking rate (where the rig drives the speed)
  double descent_s = 0.2;                // the reference ramps from the centre to the rest position
  double settle_s = 0.05;                // held at the rest position before the amplifiers switch off
  double amplifiers_off_s = 0.02;        // over which the amplifiers' forces fall to zero
  double rest_s = 0.05;                  // at rest: no sensor moved by 1 % of the clearance over this long
  double hold_fraction = 0.5;  // on the fallback, a displacement beyond this fraction of the clearance lands
  double at_s = -1.0;          // land at this time (on command); < 0: at the end of the experiment
  std::vector<double> rest_V;  // the rig file's [landing] rest_V: the sensors with the rotor at rest
};

/// [fault.command]: a broken shore controller, for the fault suite. Over [start_s, end_s) every command the
/// shore sends carries NaN, +Inf or 100 times the amplifier range on every channel (after the controller).
struct CommandFault {
  std::string kind;      // "" (none) | "nan" | "inf" | "out_of_range", as written
  double value_V = 0.0;  // what every channel carries while it lasts (NaN, +Inf, 100 x the range)
  std::int64_t start_step = 0, end_step = 0;  // end_step <= start_step: no fault
};

struct RunSettings {
  std::map<std::string, Placement> placement;  // by process name; absent: default scheduling, every CPU
  std::vector<std::string>
      restart;  // realtime: processes amb-run starts again when they die ("shore", "link")
  // realtime: amb-run first probes the host this long at the rig's rate (core/util/host_probe.hpp), 0: not.
  double host_check_s = 0.0;
};

struct Experiment {
  std::filesystem::path file;  // the experiment file as given
  std::filesystem::path base_dir;
  std::string name;
  std::string rig;  // "beam" | "rotor"
  std::filesystem::path rig_file;
  std::string mode;  // "lockstep" | "realtime"
  double duration_s = 0.0;
  std::uint32_t rig_id = 1;
  double sample_time_s = 0.0;  // from the rig file
  std::int64_t steps = 0;      // round(duration / Ts)
  toml::table rig_table;       // the parsed rig file
  plant::PlantInfo rig_info;   // the rig described from its file: channels, limits, clearance
  toml::table plant_table;     // [plant] as given
  ControllerSettings controller;
  link::LinkConfig link;
  DdsSettings dds;
  std::vector<PhaseWindow> windows;
  double status_period_s = 1.0;
  RunSettings run;
  SafetySettings safety;
  LandingSettings landing;
  CommandFault command_fault;
  rig::FallbackGains fallback_gains;  // the rig file's [fallback]
  HardwareSettings hardware;          // [hardware]: the simulated plant, or a board / card behind amb-rig

  int uplink_steps = 0;  // nominal whole-sample delays
  int downlink_steps = 0;
  int cable_loop_steps = 0;     // uplink + downlink + 1 computation sample: the loop the cable alone makes
  int loop_steps = 0;           // cable_loop_steps (+ jitter_budget_steps + hardware.exchange_steps in
                                // realtime): the design loop delay
  int jitter_budget_steps = 0;  // realtime ([realtime] jitter_budget_steps): samples of the rig's playout
                                // buffer beyond the cable, so that host jitter below it becomes a constant
                                // loop delay the controller is designed for
  int min_loop_steps = 1;       // the smallest loop delay any command can see (lockstep pipelining)
  int forecast_steps = 0;       // realtime ([realtime] forecast_steps): the commands after each one that
                                // the shore forecasts and sends with it, for the rig to play when they
                                // do not come (0: none, the rig holds the last command)
  std::string forecast = "model";  // [realtime] forecast: "model" (the controller's, Controller::forecast)
                                   // or "periodic" (the revolution before, at speed; core/control/
                                   // periodic_forecast.hpp; the controller's own below that speed)

  toml::table resolved;  // every default filled in (written as config.resolved.toml)
};

/// The rig's playout buffer holds commands up to this many samples ahead of their step (the loop delay's
/// upper bound in realtime).
inline constexpr int kMaxPlayoutSteps = 256;
/// The longest loop delay (and controller.design_loop_delay_steps) in samples: the delay-aware designs grow
/// with the loop delay (the delay-aware LQG's state holds every command in flight). A thousand samples is 0.5
/// s on the beam at 2 kHz and 83 ms on the rotor at 12 kHz.
inline constexpr int kMaxLoopSteps = 1000;
/// The jitter budget of a realtime run that does not set [realtime] jitter_budget_steps, in seconds.
inline constexpr double kDefaultJitterBudget_s = 2e-3;

/// Loads and validates. Throws ConfigError naming the key and the value. Each overlay (a partial
/// experiment file: the fault suite's faults, configs/faults/) is merged onto the experiment in order
/// before anything is read: its tables merge key by key, every other value (arrays included) replaces
/// the experiment's. Relative paths resolve from the experiment file's folder.
Experiment load_experiment(const std::filesystem::path& file,
                           const std::vector<std::filesystem::path>& overlays = {});

/// The resolved experiment as TOML text.
std::string resolved_toml(const Experiment& e);

/// Throws ConfigError naming controller.regulator.feedback when the experiment asks for state feedback,
/// which needs the plant's truth: `process` (amb-run, amb-shore) has none; only amb-sim has.
void refuse_state_feedback(const Experiment& e, const std::string& process);

/// The experiment with its cable replaced by fixed delays that make a loop delay of `loop_steps` samples
/// (uplink ceil((loop_steps - 1) / 2) samples, downlink the rest; no impairments), for delay sweeps. The
/// controller settings are kept: a controller designed for "the experiment's loop delay" follows it,
/// one with design_loop_delay_steps set does not. Throws ConfigError for loop_steps < 1.
Experiment with_loop_delay(const Experiment& e, int loop_steps);

/// The age of the newest valid command beyond which the rig's watchdog trips ([safety] watchdog_steps,
/// by default the design loop delay plus 3 samples: the jitter budget is part of loop_steps in realtime),
/// counted from the end of the forecast that command carries (RigSupervisor::step's forecast_steps).
inline int watchdog_threshold_steps(const Experiment& e) noexcept {
  return e.safety.watchdog_steps > 0 ? e.safety.watchdog_steps : e.loop_steps + 3;
}

/// The steps a forecast defers the watchdog by: the newest command's `forecast_steps`, while the rig has
/// gone at most that many plus the threshold's margin (threshold - loop delay) steps in a row without the
/// command designed for them; none after that, since forecasts refreshed by commands that keep coming late
/// would close a loop slower than the one designed. The rig's supervisor and the run summary both use it.
inline std::int64_t watchdog_cover_steps(std::int64_t forecast_steps, std::int64_t off_design_steps,
                                         std::int64_t threshold_steps, std::int64_t loop_steps) noexcept {
  const std::int64_t grace = threshold_steps > loop_steps ? threshold_steps - loop_steps : 0;
  return forecast_steps > 0 && off_design_steps <= forecast_steps + grace ? forecast_steps : 0;
}

/// [fault.command] on the shore's command of sample `step` (its voltages replaced while the fault lasts).
/// REAL-TIME SAFE.
inline void apply_command_fault(const Experiment& e, std::int64_t step, ChannelVector& command_V) noexcept {
  const CommandFault& f = e.command_fault;
  if (step < f.start_step || step >= f.end_step) return;
  for (std::size_t i = 0; i < command_V.size; ++i) command_V[i] = f.value_V;
}

/// The position reference in sensor volts at `step` (the same on every channel). REAL-TIME SAFE.
inline double reference_V(const Experiment& e, std::int64_t step) noexcept {
  // The first sample at or after the step time, counted in whole samples (step * Ts may round below it).
  return step >= std::llround(e.controller.reference_step_time_s / e.sample_time_s)
             ? e.controller.reference_step * e.rig_info.sensor_gain_V_per_unit
             : 0.0;
}

/// The repository's top folder (found from the executable's location or the working directory), for
/// default file locations such as configs/dds/qos.xml.
std::filesystem::path repo_root();

}  // namespace amb::experiment
