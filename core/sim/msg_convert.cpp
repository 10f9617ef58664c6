#include "core/sim/msg_convert.hpp"

#include <algorithm>

#include "core/sim/records.hpp"

namespace amb::sim {

void to_msg(const monitor::SensorRecord& r, amb::msg::SensorSample& m) noexcept {
  m.rig_id(r.rig_id);
  m.step(r.step);
  m.stamp_ns(r.stamp_ns);
  m.channel_count(r.channel_count);
  std::copy(r.sensor_V.begin(), r.sensor_V.end(), m.sensor_V().begin());
  m.speed_rad_s(r.speed_rad_s);
  m.rotor_angle_rad(r.rotor_angle_rad);
  m.status_flags(r.status_flags);
  m.link_delay_ns(r.link_delay_ns);
  m.link_release_ns(r.link_release_ns);
}

void to_record(const amb::msg::SensorSample& m, monitor::SensorRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.step = m.step();
  r.stamp_ns = m.stamp_ns();
  r.channel_count = m.channel_count();
  std::copy(m.sensor_V().begin(), m.sensor_V().end(), r.sensor_V.begin());
  r.speed_rad_s = m.speed_rad_s();
  r.rotor_angle_rad = m.rotor_angle_rad();
  r.status_flags = m.status_flags();
  r.link_delay_ns = m.link_delay_ns();
  r.link_release_ns = m.link_release_ns();
}

void to_msg(const monitor::CommandRecord& r, amb::msg::ActuatorCommand& m) noexcept {
  m.rig_id(r.rig_id);
  m.from_step(r.from_step);
  m.apply_step(r.apply_step);
  m.stamp_ns(r.stamp_ns);
  m.channel_count(r.channel_count);
  std::copy(r.command_V.begin(), r.command_V.end(), m.command_V().begin());
  m.controller_mode(r.controller_mode);
  m.status_flags(r.status_flags);
  m.link_delay_ns(r.link_delay_ns);
  m.link_release_ns(r.link_release_ns);
}

void to_record(const amb::msg::ActuatorCommand& m, monitor::CommandRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.from_step = m.from_step();
  r.apply_step = m.apply_step();
  r.stamp_ns = m.stamp_ns();
  r.channel_count = m.channel_count();
  std::copy(m.command_V().begin(), m.command_V().end(), r.command_V.begin());
  r.controller_mode = m.controller_mode();
  r.status_flags = m.status_flags();
  r.link_delay_ns = m.link_delay_ns();
  r.link_release_ns = m.link_release_ns();
}

void to_msg(const monitor::TruthRecord& r, amb::msg::RigTruth& m) noexcept {
  m.rig_id(r.rig_id);
  m.step(r.step);
  m.time_s(r.time_s);
  m.channel_count(r.channel_count);
  std::copy(r.sensor_V.begin(), r.sensor_V.end(), m.sensor_V().begin());
  std::copy(r.displacement_sensor_m.begin(), r.displacement_sensor_m.end(),
            m.displacement_sensor_m().begin());
  std::copy(r.displacement_bearing_m.begin(), r.displacement_bearing_m.end(),
            m.displacement_bearing_m().begin());
  m.coil_count(r.coil_count);
  std::copy(r.current_A.begin(), r.current_A.end(), m.current_A().begin());
  m.force_count(r.force_count);
  std::copy(r.force_N.begin(), r.force_N.end(), m.force_N().begin());
  std::copy(r.applied_command_V.begin(), r.applied_command_V.end(), m.applied_command_V().begin());
  m.applied_from_step(r.applied_from_step);
  m.speed_rad_s(r.speed_rad_s);
  m.rotor_angle_rad(r.rotor_angle_rad);
  m.contact(r.contact != 0);
  m.touchdown_events(r.touchdown_events);
}

void to_record(const amb::msg::RigTruth& m, monitor::TruthRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.step = m.step();
  r.time_s = m.time_s();
  r.channel_count = m.channel_count();
  std::copy(m.sensor_V().begin(), m.sensor_V().end(), r.sensor_V.begin());
  std::copy(m.displacement_sensor_m().begin(), m.displacement_sensor_m().end(),
            r.displacement_sensor_m.begin());
  std::copy(m.displacement_bearing_m().begin(), m.displacement_bearing_m().end(),
            r.displacement_bearing_m.begin());
  r.coil_count = m.coil_count();
  std::copy(m.current_A().begin(), m.current_A().end(), r.current_A.begin());
  r.force_count = m.force_count();
  std::copy(m.force_N().begin(), m.force_N().end(), r.force_N.begin());
  std::copy(m.applied_command_V().begin(), m.applied_command_V().end(), r.applied_command_V.begin());
  r.applied_from_step = m.applied_from_step();
  r.speed_rad_s = m.speed_rad_s();
  r.rotor_angle_rad = m.rotor_angle_rad();
  r.contact = m.contact() ? 1 : 0;
  r.touchdown_events = m.touchdown_events();
}

void to_record(const amb::msg::RigStatus& m, monitor::RigStatusRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.step = m.step();
  r.state = m.state();
  r.late_commands = m.late_commands();
  r.missing_commands = m.missing_commands();
  r.held_commands = m.held_commands();
  r.touchdown_events = m.touchdown_events();
  r.max_step_compute_s = m.max_step_compute_s();
}

void to_record(const amb::msg::ControllerStatus& m, monitor::ControllerStatusRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.step = m.step();
  r.mode = m.mode();
  r.loop_delay_steps = m.loop_delay_steps();
  r.updates = m.updates();
  r.rejected_samples = m.rejected_samples();
  r.saturated_updates = m.saturated_updates();
  r.max_update_s = m.max_update_s();
  r.median_update_s = m.median_update_s();
}

void to_record(const amb::msg::LinkStats& m, monitor::LinkStatsRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.direction = m.direction();
  r.received = m.received();
  r.forwarded = m.forwarded();
  r.dropped = m.dropped();
  r.duplicated = m.duplicated();
  r.delay_p50_s = m.delay_p50_s();
  r.delay_p99_s = m.delay_p99_s();
  r.delay_max_s = m.delay_max_s();
  r.configured_delay_s = m.configured_delay_s();
}

void to_record(const amb::msg::LinkSampleEvent& m, monitor::LinkSampleRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.direction = m.direction();
  r.step = m.step();
  r.delay_ns = m.delay_ns();
  r.dropped = m.dropped() ? 1 : 0;
  r.duplicated = m.duplicated() ? 1 : 0;
}

void to_rig_command(const amb::msg::ActuatorCommand& m, RigCommand& rc) noexcept {
  rc.apply_step = static_cast<std::int64_t>(m.apply_step());
  rc.from_step = m.from_step() == kNoCommand ? -1 : static_cast<std::int64_t>(m.from_step());
  rc.command_V.size = std::min<std::size_t>(m.channel_count(), kMaxChannels);
  for (std::size_t i = 0; i < kMaxChannels; ++i) rc.command_V[i] = m.command_V()[i];
  rc.flags = m.status_flags();
  rc.held = false;
  rc.link_delay_ns = m.link_delay_ns();
}

void to_msg(const RigCommand& rc, std::uint32_t rig_id, std::int64_t stamp_ns,
            amb::msg::ActuatorCommand& m) noexcept {
  m.rig_id(rig_id);
  m.from_step(rc.from_step < 0 ? kNoCommand : static_cast<std::uint64_t>(rc.from_step));
  m.apply_step(static_cast<std::uint64_t>(rc.apply_step));
  m.stamp_ns(stamp_ns);
  m.channel_count(static_cast<std::uint32_t>(rc.command_V.size));
  for (std::size_t i = 0; i < kMaxChannels; ++i)
    m.command_V()[i] = i < rc.command_V.size ? rc.command_V[i] : 0.0;
  m.status_flags(rc.flags);
  m.link_delay_ns(rc.link_delay_ns);
}

}  // namespace amb::sim
