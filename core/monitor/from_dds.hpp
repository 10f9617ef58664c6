#pragma once
// Records from DDS samples, without a DDS dependency: templates over any type with the accessors that
// fastddsgen generates from idl/amb_types.idl (`s.step()`, `s.sensor_V()`, ...), so the monitor process
// writes  log.append(Stream::kSensorShore, to_sensor_record(sample));  for amb::msg::SensorSample.
// Every function is REAL-TIME SAFE (copies only).
#include "core/monitor/records.hpp"

namespace amb::monitor {

template <typename SensorSample>
SensorRecord to_sensor_record(const SensorSample& s) noexcept {
  SensorRecord r;
  r.rig_id = s.rig_id();
  r.step = s.step();
  r.stamp_ns = s.stamp_ns();
  r.channel_count = s.channel_count();
  r.sensor_V = s.sensor_V();
  r.speed_rad_s = s.speed_rad_s();
  r.rotor_angle_rad = s.rotor_angle_rad();
  r.status_flags = s.status_flags();
  r.link_delay_ns = s.link_delay_ns();
  r.link_release_ns = s.link_release_ns();
  return r;
}

template <typename ActuatorCommand>
CommandRecord to_command_record(const ActuatorCommand& c) noexcept {
  CommandRecord r;
  r.rig_id = c.rig_id();
  r.from_step = c.from_step();
  r.apply_step = c.apply_step();
  r.stamp_ns = c.stamp_ns();
  r.channel_count = c.channel_count();
  r.command_V = c.command_V();
  r.controller_mode = c.controller_mode();
  r.status_flags = c.status_flags();
  r.link_delay_ns = c.link_delay_ns();
  r.link_release_ns = c.link_release_ns();
  return r;
}

template <typename RigTruth>
TruthRecord to_truth_record(const RigTruth& t) noexcept {
  TruthRecord r;
  r.rig_id = t.rig_id();
  r.step = t.step();
  r.time_s = t.time_s();
  r.channel_count = t.channel_count();
  r.sensor_V = t.sensor_V();
  r.displacement_sensor_m = t.displacement_sensor_m();
  r.displacement_bearing_m = t.displacement_bearing_m();
  r.coil_count = t.coil_count();
  r.current_A = t.current_A();
  r.force_count = t.force_count();
  r.force_N = t.force_N();
  r.applied_command_V = t.applied_command_V();
  r.applied_from_step = t.applied_from_step();
  r.speed_rad_s = t.speed_rad_s();
  r.rotor_angle_rad = t.rotor_angle_rad();
  r.contact = t.contact() ? 1 : 0;
  r.touchdown_events = t.touchdown_events();
  return r;
}

template <typename RigStatus>
RigStatusRecord to_rig_status_record(const RigStatus& s) noexcept {
  RigStatusRecord r;
  r.rig_id = s.rig_id();
  r.step = s.step();
  r.state = s.state();
  r.late_commands = s.late_commands();
  r.missing_commands = s.missing_commands();
  r.held_commands = s.held_commands();
  r.touchdown_events = s.touchdown_events();
  r.max_step_compute_s = s.max_step_compute_s();
  return r;
}

template <typename ControllerStatus>
ControllerStatusRecord to_controller_status_record(const ControllerStatus& s) noexcept {
  ControllerStatusRecord r;
  r.rig_id = s.rig_id();
  r.step = s.step();
  r.mode = s.mode();
  r.loop_delay_steps = s.loop_delay_steps();
  r.updates = s.updates();
  r.rejected_samples = s.rejected_samples();
  r.saturated_updates = s.saturated_updates();
  r.max_update_s = s.max_update_s();
  r.median_update_s = s.median_update_s();
  return r;
}

template <typename LinkStats>
LinkStatsRecord to_link_stats_record(const LinkStats& s) noexcept {
  LinkStatsRecord r;
  r.rig_id = s.rig_id();
  r.direction = s.direction();
  r.received = s.received();
  r.forwarded = s.forwarded();
  r.dropped = s.dropped();
  r.duplicated = s.duplicated();
  r.delay_p50_s = s.delay_p50_s();
  r.delay_p99_s = s.delay_p99_s();
  r.delay_max_s = s.delay_max_s();
  r.configured_delay_s = s.configured_delay_s();
  return r;
}

template <typename LinkSampleEvent>
LinkSampleRecord to_link_sample_record(const LinkSampleEvent& e) noexcept {
  LinkSampleRecord r;
  r.rig_id = e.rig_id();
  r.direction = e.direction();
  r.step = e.step();
  r.delay_ns = e.delay_ns();
  r.dropped = e.dropped() ? 1 : 0;
  r.duplicated = e.duplicated() ? 1 : 0;
  return r;
}

}  // namespace amb::monitor
