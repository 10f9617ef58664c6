#include "core/dds/convert.hpp"

#include <algorithm>

namespace amb::dds {

namespace {

template <typename Dst>
void copy_channels(Dst& dst, const ChannelVector& src) noexcept {
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i] = i < src.size ? src[i] : 0.0;
}

std::uint64_t wire_step(std::int64_t step) noexcept {
  return step < 0 ? kNoCommand : static_cast<std::uint64_t>(step);
}

}  // namespace

// --- the rig ------------------------------------------------------------------------------------------

void to_msg(const plant::Measurement& m, std::uint32_t rig_id, std::int64_t stamp_ns, bool final_sample,
            const RigHeld& held, amb::msg::SensorSample& out) noexcept {
  out.rig_id(rig_id);
  out.step(static_cast<std::uint64_t>(m.step));
  out.stamp_ns(stamp_ns);
  out.channel_count(static_cast<std::uint32_t>(m.sensor_V.size));
  copy_channels(out.sensor_V(), m.sensor_V);
  out.speed_rad_s(m.speed_rad_s);
  out.rotor_angle_rad(m.rotor_angle_rad);
  out.status_flags((m.saturated ? amb::msg::kSensorSaturated : 0u) |
                   (m.contact ? amb::msg::kSensorTouchdown : 0u) |
                   (final_sample ? amb::msg::kSensorFinal : 0u));
  out.link_delay_ns(0);
  out.link_release_ns(0);
  out.last_applied_from_step(wire_step(held.from_step));
  copy_channels(out.applied_command_V(), held.command_V);
  out.rig_mode(held.rig_mode);
}

void to_msg(const plant::Truth& t, const plant::Measurement& m, const link::RigCommand& applied,
            const ChannelVector& applied_V, std::uint32_t rig_mode, std::uint32_t rig_id, std::int64_t step,
            amb::msg::RigTruth& out) noexcept {
  out.rig_id(rig_id);
  out.step(static_cast<std::uint64_t>(step));
  out.time_s(t.time_s);
  out.channel_count(static_cast<std::uint32_t>(m.sensor_V.size));
  copy_channels(out.sensor_V(), m.sensor_V);
  copy_channels(out.displacement_sensor_m(), t.displacement_sensor_m);
  copy_channels(out.displacement_bearing_m(), t.displacement_bearing_m);
  out.coil_count(static_cast<std::uint32_t>(t.current_A.size));
  copy_channels(out.current_A(), t.current_A);
  out.force_count(static_cast<std::uint32_t>(t.force_N.size));
  copy_channels(out.force_N(), t.force_N);
  copy_channels(out.applied_command_V(), applied_V);
  out.applied_from_step(wire_step(applied.from_step));
  out.applied_apply_step(wire_step(applied.apply_step));
  out.applied_forecast_index(applied.forecast_index);
  out.newest_from_step(kNoCommand);  // the rig fills these two
  out.wake_late_ns(0);
  out.rig_mode(rig_mode);
  out.speed_rad_s(t.speed_rad_s);
  out.rotor_angle_rad(t.rotor_angle_rad);
  out.contact(t.contact);
  out.touchdown_events(t.touchdown_events);
  out.contact_force_N(t.contact_force_N);
  out.landing_phase(amb::msg::kLandingPhaseNone);  // the rig fills these two in a landing
  out.landing_reason(amb::msg::kLandingReasonNone);
}

void to_msg(const LoopTimingSummary& s, amb::msg::LoopTiming& out) noexcept {
  out.iterations(s.iterations);
  out.behind_schedule(s.behind_schedule);
  out.wake_p50_s(s.wake_p50_s);
  out.wake_p99_s(s.wake_p99_s);
  out.wake_p999_s(s.wake_p999_s);
  out.wake_max_s(s.wake_max_s);
  out.cost_p50_s(s.cost_p50_s);
  out.cost_p99_s(s.cost_p99_s);
  out.cost_p999_s(s.cost_p999_s);
  out.cost_max_s(s.cost_max_s);
}

// --- the shore ----------------------------------------------------------------------------------------

void to_controller_input(const amb::msg::SensorSample& m, std::size_t inputs, double reference_V,
                         control::ControllerInput& in) noexcept {
  in.step = static_cast<std::int64_t>(m.step());
  const std::size_t n = std::min<std::size_t>(m.channel_count(), kMaxChannels);
  in.sensor_V.size = std::min(inputs, kMaxChannels);
  for (std::size_t i = 0; i < in.sensor_V.size; ++i)
    in.sensor_V[i] = i < n ? m.sensor_V()[i] - reference_V : kNoValue;
  in.speed_rad_s = m.speed_rad_s();
  in.rotor_angle_rad = m.rotor_angle_rad();
  in.last_applied_from_step =
      m.last_applied_from_step() == kNoCommand ? -1 : static_cast<std::int64_t>(m.last_applied_from_step());
  // What the coils held over the last interval, when the rig says (an older rig sends zeros and no
  // command: then the controller knows only the from_step).
  in.applied_command_V.size = in.last_applied_from_step >= 0 || m.rig_mode() != amb::msg::kRigModeShore
                                  ? std::min(inputs, kMaxChannels)
                                  : 0;
  for (std::size_t i = 0; i < in.applied_command_V.size; ++i) in.applied_command_V[i] = m.applied_command_V()[i];
  in.rig_mode = m.rig_mode();
}

void to_msg(const control::ControllerOutput& out, std::uint32_t rig_id, std::uint64_t from_step,
            std::uint64_t apply_step, std::int64_t stamp_ns, amb::msg::ActuatorCommand& m) noexcept {
  m.rig_id(rig_id);
  m.from_step(from_step);
  m.apply_step(apply_step);
  m.stamp_ns(stamp_ns);
  m.channel_count(static_cast<std::uint32_t>(out.command_V.size));
  copy_channels(m.command_V(), out.command_V);
  m.controller_mode(0);
  m.status_flags(out.saturated ? amb::msg::kCommandSaturated : 0u);
  m.link_delay_ns(0);
  m.link_release_ns(0);
  m.forecast_steps(0);  // the shore loop adds the controller's forecast (realtime)
}

// --- the link (lockstep) ------------------------------------------------------------------------------

void to_rig_command(const amb::msg::ActuatorCommand& m, link::RigCommand& rc) noexcept {
  rc.apply_step = static_cast<std::int64_t>(m.apply_step());
  rc.from_step = m.from_step() == kNoCommand ? -1 : static_cast<std::int64_t>(m.from_step());
  rc.command_V.size = std::min<std::size_t>(m.channel_count(), kMaxChannels);
  for (std::size_t i = 0; i < kMaxChannels; ++i) rc.command_V[i] = m.command_V()[i];
  rc.flags = m.status_flags();
  rc.held = false;
  rc.link_delay_ns = m.link_delay_ns();
  rc.forecast_index = 0;
}

void to_msg(const link::RigCommand& rc, std::uint32_t rig_id, std::int64_t stamp_ns,
            amb::msg::ActuatorCommand& m) noexcept {
  m.rig_id(rig_id);
  m.from_step(wire_step(rc.from_step));
  m.apply_step(static_cast<std::uint64_t>(rc.apply_step));
  m.stamp_ns(stamp_ns);
  m.channel_count(static_cast<std::uint32_t>(rc.command_V.size));
  copy_channels(m.command_V(), rc.command_V);
  m.controller_mode(0);
  m.status_flags(rc.flags);
  m.link_delay_ns(rc.link_delay_ns);
  m.link_release_ns(0);
  m.forecast_steps(0);  // lockstep resolves one command per step: no forecast
}

void to_msg(std::uint32_t rig_id, std::uint32_t direction, std::uint64_t step, const link::HopFate& fate,
            amb::msg::LinkSampleEvent& m) noexcept {
  m.rig_id(rig_id);
  m.direction(direction);
  m.step(step);
  m.delay_ns(fate.delay_ns);
  m.dropped(!fate.delivered);
  m.duplicated(fate.duplicated);
}

// --- the monitor's log --------------------------------------------------------------------------------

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
  r.last_applied_from_step = m.last_applied_from_step();
  r.rig_mode = m.rig_mode();
}

void to_record(const amb::msg::LoggedCommand& m, monitor::CommandRecord& r) noexcept {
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
  r.forecast_steps = m.forecast_steps();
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
  r.applied_apply_step = m.applied_apply_step();
  r.applied_forecast_index = m.applied_forecast_index();
  r.newest_from_step = m.newest_from_step();
  r.wake_late_ns = m.wake_late_ns();
  r.rig_mode = m.rig_mode();
  r.speed_rad_s = m.speed_rad_s();
  r.rotor_angle_rad = m.rotor_angle_rad();
  r.contact = m.contact() ? 1 : 0;
  r.touchdown_events = m.touchdown_events();
  r.landing_phase = m.landing_phase();
  r.landing_reason = m.landing_reason();
  r.contact_force_N = m.contact_force_N();
}

void to_record(const amb::msg::LoopTiming& m, monitor::LoopTimingRecord& r) noexcept {
  r.iterations = m.iterations();
  r.behind_schedule = m.behind_schedule();
  r.wake_p50_s = m.wake_p50_s();
  r.wake_p99_s = m.wake_p99_s();
  r.wake_p999_s = m.wake_p999_s();
  r.wake_max_s = m.wake_max_s();
  r.cost_p50_s = m.cost_p50_s();
  r.cost_p99_s = m.cost_p99_s();
  r.cost_p999_s = m.cost_p999_s();
  r.cost_max_s = m.cost_max_s();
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
  r.on_time_steps = m.on_time_steps();
  r.rejected_commands = m.rejected_commands();
  to_record(m.timing(), r.timing);
  r.rig_mode = m.rig_mode();
  r.watchdog_trips = m.watchdog_trips();
  r.fallback_steps = m.fallback_steps();
  r.handovers = m.handovers();
  r.invalid_commands = m.invalid_commands();
  r.forecast_steps = m.forecast_steps();
  r.landing_phase = m.landing_phase();
  r.landing_reason = m.landing_reason();
  r.landing_steps = m.landing_steps();
  r.landing_peak_contact_force_N = m.landing_peak_contact_force_N();
  r.landing_contacts = m.landing_contacts();
  r.command_liveliness_lost = m.command_liveliness_lost();
  r.command_writers_alive = m.command_writers_alive();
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
  r.measured_loop_delay_steps = m.measured_loop_delay_steps();
  r.delay_departures = m.delay_departures();
  to_record(m.timing(), r.timing);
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
  to_record(m.timing(), r.timing);
}

void to_record(const amb::msg::LinkSampleEvent& m, monitor::LinkSampleRecord& r) noexcept {
  r.rig_id = m.rig_id();
  r.direction = m.direction();
  r.step = m.step();
  r.delay_ns = m.delay_ns();
  r.dropped = m.dropped() ? 1 : 0;
  r.duplicated = m.duplicated() ? 1 : 0;
}

}  // namespace amb::dds
