#pragma once
// What a hardware backend reports as plant::Truth: there is no ground truth on hardware, only the sensors
// (displacement = sensor_V / the rig's sensor gain, no current or force, no touchdown count). The rig's
// truth stream then carries the sensors' view and its own timing, and the monitor says so.
#include "core/plant/plant.hpp"

namespace amb::hardware {

/// REAL-TIME SAFE.
inline void sensor_truth(const plant::PlantInfo& info, std::int64_t step, const ChannelVector& sensor_V,
                         double speed_rad_s, double angle_rad, bool contact, plant::Truth& out) noexcept {
  out.time_s = static_cast<double>(step) * info.sample_time_s;
  const double gain = info.sensor_gain_V_per_unit > 0.0 ? info.sensor_gain_V_per_unit : 1.0;
  out.displacement_sensor_m.size = sensor_V.size;
  for (std::size_t i = 0; i < sensor_V.size; ++i) out.displacement_sensor_m[i] = sensor_V[i] / gain;
  out.displacement_bearing_m.size = 0;
  out.current_A.size = 0;
  out.force_N.size = 0;
  out.speed_rad_s = speed_rad_s;
  out.rotor_angle_rad = angle_rad;
  out.contact = contact;
  out.touchdown_events = 0;
}

}  // namespace amb::hardware
