// Compound HDF5 types of the sample log's records, built member by member with offsetof so that a
// buffer of records is written and read without conversion.
#include "core/monitor/h5_types.hpp"

#include <array>
#include <cstddef>

#include "core/monitor/records.hpp"

namespace amb::monitor::detail {

void silence_hdf5_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

namespace {
/// Keeps the description of the innermost (first) entry of the error stack.
herr_t innermost_error(unsigned n, const H5E_error2_t* e, void* data) {
  if (n == 0 && e != nullptr && e->desc != nullptr) {
    *static_cast<std::string*>(data) = std::string(e->func_name ? e->func_name : "?") + ": " + e->desc;
  }
  return 0;
}
}  // namespace

void h5_fail(const char* call) {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, innermost_error, &detail);
  H5Eclear2(H5E_DEFAULT);
  throw std::runtime_error(std::string("HDF5 call failed: ") + call +
                           (detail.empty() ? "" : " (" + detail + ")"));
}

namespace {

template <typename M>
struct MemberType {
  static H5Handle make() { return H5Handle(H5Tcopy(native_type<M>()), H5Tclose, "H5Tcopy"); }
};

// Channel arrays become H5T_ARRAY members (h5py: a (N, 8) column; MATLAB: an 8 x N field).
template <std::size_t N>
struct MemberType<std::array<double, N>> {
  static H5Handle make() {
    const hsize_t dims[1] = {N};
    return H5Handle(H5Tarray_create2(H5T_NATIVE_DOUBLE, 1, dims), H5Tclose, "H5Tarray_create2");
  }
};

// Fixed char arrays become NUL-terminated fixed-length strings.
template <std::size_t N>
struct MemberType<std::array<char, N>> {
  static H5Handle make() {
    H5Handle t(H5Tcopy(H5T_C_S1), H5Tclose, "H5Tcopy");
    h5_check(H5Tset_size(t.get(), N), "H5Tset_size");
    h5_check(H5Tset_strpad(t.get(), H5T_STR_NULLTERM), "H5Tset_strpad");
    return t;
  }
};

template <typename M>
void insert_member(hid_t compound, const char* name, std::size_t offset) {
  H5Handle t = MemberType<M>::make();
  h5_check(H5Tinsert(compound, name, offset, t.get()), "H5Tinsert");
}

template <typename R>
H5Handle new_compound() {
  return H5Handle(H5Tcreate(H5T_COMPOUND, sizeof(R)), H5Tclose, "H5Tcreate");
}

}  // namespace

// One member per field; the macro only spares writing each field's name three times.
// NOLINTNEXTLINE(bugprone-macro-parentheses): Record is a type name in decltype and offsetof.
#define AMB_H5_MEMBER(type, Record, field) \
  insert_member<decltype(Record::field)>(type.get(), #field, offsetof(Record, field))

namespace {
// A status record's LoopTimingRecord, flattened into members named timing_<field> (timing_wake_p99_s):
// a column each in h5py and MATLAB, where a nested compound would be a struct inside a struct.
void insert_loop_timing(hid_t compound, std::size_t offset) {
  const auto member = [&](const char* name, std::size_t field_offset, hid_t type) {
    h5_check(H5Tinsert(compound, (std::string("timing_") + name).c_str(), offset + field_offset, type),
             "H5Tinsert");
  };
  using T = LoopTimingRecord;
  member("iterations", offsetof(T, iterations), H5T_NATIVE_UINT64);
  member("behind_schedule", offsetof(T, behind_schedule), H5T_NATIVE_UINT64);
  member("wake_p50_s", offsetof(T, wake_p50_s), H5T_NATIVE_DOUBLE);
  member("wake_p99_s", offsetof(T, wake_p99_s), H5T_NATIVE_DOUBLE);
  member("wake_p999_s", offsetof(T, wake_p999_s), H5T_NATIVE_DOUBLE);
  member("wake_max_s", offsetof(T, wake_max_s), H5T_NATIVE_DOUBLE);
  member("cost_p50_s", offsetof(T, cost_p50_s), H5T_NATIVE_DOUBLE);
  member("cost_p99_s", offsetof(T, cost_p99_s), H5T_NATIVE_DOUBLE);
  member("cost_p999_s", offsetof(T, cost_p999_s), H5T_NATIVE_DOUBLE);
  member("cost_max_s", offsetof(T, cost_max_s), H5T_NATIVE_DOUBLE);
}
}  // namespace

H5Handle sensor_type() {
  auto t = new_compound<SensorRecord>();
  AMB_H5_MEMBER(t, SensorRecord, rig_id);
  AMB_H5_MEMBER(t, SensorRecord, step);
  AMB_H5_MEMBER(t, SensorRecord, stamp_ns);
  AMB_H5_MEMBER(t, SensorRecord, channel_count);
  AMB_H5_MEMBER(t, SensorRecord, sensor_V);
  AMB_H5_MEMBER(t, SensorRecord, speed_rad_s);
  AMB_H5_MEMBER(t, SensorRecord, rotor_angle_rad);
  AMB_H5_MEMBER(t, SensorRecord, status_flags);
  AMB_H5_MEMBER(t, SensorRecord, link_delay_ns);
  AMB_H5_MEMBER(t, SensorRecord, link_release_ns);
  AMB_H5_MEMBER(t, SensorRecord, last_applied_from_step);
  AMB_H5_MEMBER(t, SensorRecord, rig_mode);
  return t;
}

H5Handle command_type() {
  auto t = new_compound<CommandRecord>();
  AMB_H5_MEMBER(t, CommandRecord, rig_id);
  AMB_H5_MEMBER(t, CommandRecord, from_step);
  AMB_H5_MEMBER(t, CommandRecord, apply_step);
  AMB_H5_MEMBER(t, CommandRecord, stamp_ns);
  AMB_H5_MEMBER(t, CommandRecord, channel_count);
  AMB_H5_MEMBER(t, CommandRecord, command_V);
  AMB_H5_MEMBER(t, CommandRecord, controller_mode);
  AMB_H5_MEMBER(t, CommandRecord, status_flags);
  AMB_H5_MEMBER(t, CommandRecord, link_delay_ns);
  AMB_H5_MEMBER(t, CommandRecord, link_release_ns);
  AMB_H5_MEMBER(t, CommandRecord, forecast_steps);
  return t;
}

H5Handle truth_type() {
  auto t = new_compound<TruthRecord>();
  AMB_H5_MEMBER(t, TruthRecord, rig_id);
  AMB_H5_MEMBER(t, TruthRecord, step);
  AMB_H5_MEMBER(t, TruthRecord, time_s);
  AMB_H5_MEMBER(t, TruthRecord, channel_count);
  AMB_H5_MEMBER(t, TruthRecord, sensor_V);
  AMB_H5_MEMBER(t, TruthRecord, displacement_sensor_m);
  AMB_H5_MEMBER(t, TruthRecord, displacement_bearing_m);
  AMB_H5_MEMBER(t, TruthRecord, coil_count);
  AMB_H5_MEMBER(t, TruthRecord, current_A);
  AMB_H5_MEMBER(t, TruthRecord, force_count);
  AMB_H5_MEMBER(t, TruthRecord, force_N);
  AMB_H5_MEMBER(t, TruthRecord, applied_command_V);
  AMB_H5_MEMBER(t, TruthRecord, applied_from_step);
  AMB_H5_MEMBER(t, TruthRecord, applied_apply_step);
  AMB_H5_MEMBER(t, TruthRecord, applied_forecast_index);
  AMB_H5_MEMBER(t, TruthRecord, newest_from_step);
  AMB_H5_MEMBER(t, TruthRecord, wake_late_ns);
  AMB_H5_MEMBER(t, TruthRecord, rig_mode);
  AMB_H5_MEMBER(t, TruthRecord, speed_rad_s);
  AMB_H5_MEMBER(t, TruthRecord, rotor_angle_rad);
  AMB_H5_MEMBER(t, TruthRecord, contact);
  AMB_H5_MEMBER(t, TruthRecord, touchdown_events);
  AMB_H5_MEMBER(t, TruthRecord, landing_phase);
  AMB_H5_MEMBER(t, TruthRecord, landing_reason);
  AMB_H5_MEMBER(t, TruthRecord, contact_force_N);
  return t;
}

H5Handle rig_status_type() {
  auto t = new_compound<RigStatusRecord>();
  AMB_H5_MEMBER(t, RigStatusRecord, rig_id);
  AMB_H5_MEMBER(t, RigStatusRecord, step);
  AMB_H5_MEMBER(t, RigStatusRecord, state);
  AMB_H5_MEMBER(t, RigStatusRecord, late_commands);
  AMB_H5_MEMBER(t, RigStatusRecord, missing_commands);
  AMB_H5_MEMBER(t, RigStatusRecord, held_commands);
  AMB_H5_MEMBER(t, RigStatusRecord, touchdown_events);
  AMB_H5_MEMBER(t, RigStatusRecord, max_step_compute_s);
  AMB_H5_MEMBER(t, RigStatusRecord, on_time_steps);
  AMB_H5_MEMBER(t, RigStatusRecord, rejected_commands);
  insert_loop_timing(t.get(), offsetof(RigStatusRecord, timing));
  AMB_H5_MEMBER(t, RigStatusRecord, rig_mode);
  AMB_H5_MEMBER(t, RigStatusRecord, watchdog_trips);
  AMB_H5_MEMBER(t, RigStatusRecord, fallback_steps);
  AMB_H5_MEMBER(t, RigStatusRecord, handovers);
  AMB_H5_MEMBER(t, RigStatusRecord, invalid_commands);
  AMB_H5_MEMBER(t, RigStatusRecord, forecast_steps);
  AMB_H5_MEMBER(t, RigStatusRecord, landing_phase);
  AMB_H5_MEMBER(t, RigStatusRecord, landing_reason);
  AMB_H5_MEMBER(t, RigStatusRecord, landing_steps);
  AMB_H5_MEMBER(t, RigStatusRecord, landing_peak_contact_force_N);
  AMB_H5_MEMBER(t, RigStatusRecord, landing_contacts);
  AMB_H5_MEMBER(t, RigStatusRecord, command_liveliness_lost);
  AMB_H5_MEMBER(t, RigStatusRecord, command_writers_alive);
  return t;
}

H5Handle controller_status_type() {
  auto t = new_compound<ControllerStatusRecord>();
  AMB_H5_MEMBER(t, ControllerStatusRecord, rig_id);
  AMB_H5_MEMBER(t, ControllerStatusRecord, step);
  AMB_H5_MEMBER(t, ControllerStatusRecord, mode);
  AMB_H5_MEMBER(t, ControllerStatusRecord, loop_delay_steps);
  AMB_H5_MEMBER(t, ControllerStatusRecord, updates);
  AMB_H5_MEMBER(t, ControllerStatusRecord, rejected_samples);
  AMB_H5_MEMBER(t, ControllerStatusRecord, saturated_updates);
  AMB_H5_MEMBER(t, ControllerStatusRecord, max_update_s);
  AMB_H5_MEMBER(t, ControllerStatusRecord, median_update_s);
  AMB_H5_MEMBER(t, ControllerStatusRecord, measured_loop_delay_steps);
  AMB_H5_MEMBER(t, ControllerStatusRecord, delay_departures);
  insert_loop_timing(t.get(), offsetof(ControllerStatusRecord, timing));
  return t;
}

H5Handle link_stats_type() {
  auto t = new_compound<LinkStatsRecord>();
  AMB_H5_MEMBER(t, LinkStatsRecord, rig_id);
  AMB_H5_MEMBER(t, LinkStatsRecord, direction);
  AMB_H5_MEMBER(t, LinkStatsRecord, received);
  AMB_H5_MEMBER(t, LinkStatsRecord, forwarded);
  AMB_H5_MEMBER(t, LinkStatsRecord, dropped);
  AMB_H5_MEMBER(t, LinkStatsRecord, duplicated);
  AMB_H5_MEMBER(t, LinkStatsRecord, delay_p50_s);
  AMB_H5_MEMBER(t, LinkStatsRecord, delay_p99_s);
  AMB_H5_MEMBER(t, LinkStatsRecord, delay_max_s);
  AMB_H5_MEMBER(t, LinkStatsRecord, configured_delay_s);
  insert_loop_timing(t.get(), offsetof(LinkStatsRecord, timing));
  return t;
}

H5Handle link_sample_type() {
  auto t = new_compound<LinkSampleRecord>();
  AMB_H5_MEMBER(t, LinkSampleRecord, rig_id);
  AMB_H5_MEMBER(t, LinkSampleRecord, direction);
  AMB_H5_MEMBER(t, LinkSampleRecord, step);
  AMB_H5_MEMBER(t, LinkSampleRecord, delay_ns);
  AMB_H5_MEMBER(t, LinkSampleRecord, dropped);
  AMB_H5_MEMBER(t, LinkSampleRecord, duplicated);
  return t;
}

H5Handle event_type() {
  auto t = new_compound<EventRecord>();
  AMB_H5_MEMBER(t, EventRecord, time_s);
  AMB_H5_MEMBER(t, EventRecord, step);
  AMB_H5_MEMBER(t, EventRecord, kind);
  AMB_H5_MEMBER(t, EventRecord, value);
  AMB_H5_MEMBER(t, EventRecord, text);
  return t;
}

#undef AMB_H5_MEMBER

}  // namespace amb::monitor::detail
