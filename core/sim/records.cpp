#include "core/sim/records.hpp"

namespace amb::sim {

namespace {
template <typename Dst>
void copy_channels(Dst& dst, const ChannelVector& src) noexcept {
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i] = i < src.size ? src[i] : 0.0;
}
constexpr std::uint32_t kSensorSaturated = 1, kSensorTouchdown = 2;
}  // namespace

monitor::SensorRecord to_sensor_record(const plant::Measurement& m, std::uint32_t rig_id,
                                       std::int64_t stamp_ns) noexcept {
  monitor::SensorRecord r;
  r.rig_id = rig_id;
  r.step = static_cast<std::uint64_t>(m.step);
  r.stamp_ns = stamp_ns;
  r.channel_count = static_cast<std::uint32_t>(m.sensor_V.size);
  copy_channels(r.sensor_V, m.sensor_V);
  r.speed_rad_s = m.speed_rad_s;
  r.rotor_angle_rad = m.rotor_angle_rad;
  r.status_flags = (m.saturated ? kSensorSaturated : 0u) | (m.contact ? kSensorTouchdown : 0u);
  return r;
}

monitor::TruthRecord to_truth_record(const plant::Truth& t, const plant::Measurement& m,
                                     const RigCommand& applied, std::uint32_t rig_id,
                                     std::int64_t step) noexcept {
  monitor::TruthRecord r;
  r.rig_id = rig_id;
  r.step = static_cast<std::uint64_t>(step);
  r.time_s = t.time_s;
  r.channel_count = static_cast<std::uint32_t>(m.sensor_V.size);
  copy_channels(r.sensor_V, m.sensor_V);
  copy_channels(r.displacement_sensor_m, t.displacement_sensor_m);
  copy_channels(r.displacement_bearing_m, t.displacement_bearing_m);
  r.coil_count = static_cast<std::uint32_t>(t.current_A.size);
  copy_channels(r.current_A, t.current_A);
  r.force_count = static_cast<std::uint32_t>(t.force_N.size);
  copy_channels(r.force_N, t.force_N);
  copy_channels(r.applied_command_V, applied.command_V);
  r.applied_from_step = applied.from_step < 0 ? kNoCommand : static_cast<std::uint64_t>(applied.from_step);
  r.speed_rad_s = t.speed_rad_s;
  r.rotor_angle_rad = t.rotor_angle_rad;
  r.contact = t.contact ? 1 : 0;
  r.touchdown_events = t.touchdown_events;
  return r;
}

monitor::CommandRecord to_command_record(std::uint32_t rig_id, std::int64_t from_step,
                                         std::int64_t apply_step, std::int64_t stamp_ns,
                                         const ChannelVector& u, std::uint32_t flags,
                                         std::int64_t link_delay_ns) noexcept {
  monitor::CommandRecord r;
  r.rig_id = rig_id;
  r.from_step = from_step < 0 ? kNoCommand : static_cast<std::uint64_t>(from_step);
  r.apply_step = static_cast<std::uint64_t>(apply_step);
  r.stamp_ns = stamp_ns;
  r.channel_count = static_cast<std::uint32_t>(u.size);
  copy_channels(r.command_V, u);
  r.status_flags = flags;
  r.link_delay_ns = link_delay_ns;
  return r;
}

}  // namespace amb::sim
