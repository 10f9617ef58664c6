#pragma once
// The run folder: summary.json, report.md and plots/ computed from a sample log.
//
// The same function serves the live monitor at the end of a run and `amb-monitor --replay LOG.h5`. It
// streams through the log in blocks, so memory does not grow with the run's length (except one bit per
// step for completeness and the distinct loop-delay values).
//
// Where the numbers come from:
//   - Samples (displacement, control voltage, force, keyphasor, speed): the truth stream when the log has
//     one (simulated rigs): displacement_sensor_m, applied_command_V (the voltage the rig held over the
//     step), force_N, current_A, time_s. Without truth (hardware): sensor_subsea (else sensor_shore) with
//     displacement = sensor_V / sensor_gain_V_per_unit, time = step / sample_rate_hz, the control voltage
//     of command_shore held from its from_step on, and no force (force_1x_N = 0).
//   - Windows: the log's phase windows; none -> one window "all" over the whole run. A sample at time t
//     belongs to a window when t0_s <= t < t1_s.
//   - 1X values are 0 when the window holds no whole revolution ("revolutions" tells).
//   - samples: sums over the sequenced streams that hold data (sensor_subsea, sensor_shore, command_shore,
//     command_subsea, truth); an empty stream was not produced by this run (amb-sim has no link) and is
//     left out. Sensor and truth streams are expected to hold steps 0 .. expected_steps - 1 (metadata;
//     0: up to the highest step seen); command streams from_step 0 .. the highest seen.
//   - ok = every such stream complete: gaps == 0, logged == expected, no duplicates; and in realtime
//     realtime.sustained not false. not_ok_reasons lists why not (empty when ok).
//   - realtime: null in lockstep; in realtime the section of realtime_summary.hpp (definitions there):
//     processes{rig, shore, link: {iterations, behind_schedule, behind_schedule_fraction, wake_p50_s,
//     wake_p99_s, wake_p999_s, wake_max_s, cost_p50_s, cost_p99_s, cost_p999_s, cost_max_s} or null},
//     steps, applied_age_steps and arrival_age_steps {steps, p50, p99, p999, max, histogram{age: steps}}
//     or null, on_time{counted_from_step, steps, on_time_steps, missing_steps, fraction},
//     rig{late_commands, missing_commands, forecast_steps, rejected_commands, on_time_steps} or null,
//     shore{measured_loop_delay_steps, delay_departures} or null, loop_steps, cable_loop_steps,
//     jitter_budget_steps, needed_jitter_budget_steps (null without arrival ages), lost_log_batches (null
//     when RunExtras::summary_extra has no log_batches, as in a replay), sustained (null: the log holds no
//     timing data), reasons[], criteria{max_behind_schedule_fraction, min_on_time_fraction,
//     log_batches_lost}.
//   - stable = samples were logged, no NaN / Inf in displacement or control voltage, and in the last
//     window every plane's max radius (single channel: |x|) below the clearance Cmin (when Cmin is known).
//   - delay.measured_*: the loop delay per step = uplink delay of sensor step k + downlink delay of the
//     command computed from step k + one sample period (the computation sample),
//     from the link_sample stream (dropped and duplicated entries left out); p50 / p99 are nearest-rank
//     percentiles; all 0 when no step has both directions (delay.measured_steps = 0).
//   - touchdown_events: from the last truth record, else the last rig_status record, else 0.
//   - iso14839_2_zone: the worst window zone (max orbit radius vs Cmin); "A" when Cmin is unknown.
//     api617_ok: every window's pk-pk within the limit at the window's highest speed (rotor only: true
//     for the beam, with api617_applicable = false).
//   - events: the log's events, the standards crossings found while reading (StandardsMonitor), and
//     RunExtras::events, by time. Standards crossings already in the log (a live monitor may log them)
//     are dropped and found again, so they are not reported twice.
//   - plots_ok: false when gnuplot is missing or failed; the .gp and .dat files are written anyway.
//
// Keys besides those above: streams{<stream>: {expected, logged, gaps, missing, duplicates}},
// samples.{missing, duplicates}, delay.{measured_steps, uplink_p50_s, downlink_p50_s, definition},
// api617_applicable, vib_0pk_limit_m, vib_0pk_limit_ok, clearance_m, displacement_unit, channels,
// sample_source, speed_min_rpm, speed_max_rpm, order_tracking[{speed_lo_rpm, speed_hi_rpm,
// speed_mean_rpm, revolutions, channels{<ch>: {vib_1x_m, vib_1x_phase_rad}}}], events[{time_s, step, kind,
// value, text}], standards_events, plots_ok, plots_terminal, plots[], plots_note (on failure); per window
// samples, revolutions, speed_mean_rpm, speed_max_rpm, max_radius_m, radius_over_cmin, iso14839_2_zone,
// api617_limit_m, api617_ok, vib_0pk_limit_ok, nan, orbits{<plane>: {major_m, minor_m, major_angle_rad,
// max_radius_m, centre_x_m, centre_y_m, sync_major_m, sync_minor_m}}; per channel vib_mean_m and the
// phases vib_1x_phase_rad, ctl_1x_phase_rad, force_1x_phase_rad (x_1X = amplitude cos(theta - phase)).
// For the beam the *_m displacement values are in rad (displacement_unit) and force_1x_N is a torque.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/monitor/records.hpp"

namespace amb::monitor {

struct RunExtras {
  /// Merged into summary.json at the top level (for example the processes' exit statuses).
  nlohmann::json summary_extra = nlohmann::json::object();
  /// More events to report (for example from amb-run's supervision).
  std::vector<EventRecord> events;
  bool make_plots = true;
  std::string gnuplot = "gnuplot";  // program run for the plots (found on PATH)
  /// Time traces longer than this are cut into buckets written as a min row and a max row each (the
  /// envelope survives), at most this many rows in all (pngcairo gets slow with dense traces).
  std::size_t max_trace_points = 4000;
  double orbit_span_s = 0.2;               // orbit plots show the last orbit_span_s of each window
  double order_bin_rpm = 100.0;            // order tracking bin width
  double order_min_revolutions = 4.0;      // bins with fewer revolutions are dropped
  double standards_block_s = 0.1;          // StandardsMonitor block length
  std::size_t read_block_records = 65536;  // records read per HDF5 read
};

/// Reads `log_h5`, computes every metric and writes out_dir/summary.json, out_dir/report.md,
/// out_dir/plots/*, and out_dir/config.resolved.toml (from the log's config, if the file is not there
/// yet). Creates out_dir. Returns the summary written. Throws amb::ConfigError if the log cannot be read
/// or out_dir cannot be written (message names the path).
nlohmann::json write_run_folder(const std::string& log_h5, const std::string& out_dir,
                                const RunExtras& extras = {});

}  // namespace amb::monitor
