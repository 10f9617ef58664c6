#pragma once
// Plain records of the monitor's sample log, one per logged stream.
//
// Each record mirrors one DDS type of idl/amb_types.idl field for field (same names, same units), but has
// no DDS dependency: the monitor process copies a taken sample into a record and appends it to the
// SampleLogWriter (core/monitor/sample_log.hpp), and amb-sim fills the same records directly. The records
// are trivially copyable and standard-layout, so the HDF5 compound types can be built with offsetof and a
// buffer of records is written in one H5Dwrite.
//
// Conventions:
//   - Channel arrays are std::array<double, 8> (the IDL's kMaxChannels); `channel_count` (or coil_count,
//     force_count) says how many entries are in use; the rest are zero.
//   - IDL `boolean` becomes std::uint8_t (0 / 1), stored as an unsigned 8-bit integer in HDF5.
//   - IDL `unsigned long` becomes std::uint32_t, `unsigned long long` std::uint64_t, `long long`
//     std::int64_t.
//   - EventRecord (no IDL type: the monitor's own events and experiment events) holds fixed char arrays,
//     NUL-terminated, so it stays trivially copyable; use set_event_text() to fill them.
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <type_traits>

#include "core/util/channels.hpp"

namespace amb::monitor {

using ChannelArray = std::array<double, amb::kMaxChannels>;

/// amb::msg::SensorSample: one sampling instant at the rig. Logged twice: as published by the rig
/// (Stream::kSensorSubsea, link_delay_ns = 0) and as received by the shore after the link
/// (Stream::kSensorShore).
struct SensorRecord {
  std::uint32_t rig_id = 0;
  std::uint64_t step = 0;     // sampling index k
  std::int64_t stamp_ns = 0;  // rig clock
  std::uint32_t channel_count = 0;
  ChannelArray sensor_V{};  // sensor output voltages
  double speed_rad_s = 0.0;
  double rotor_angle_rad = 0.0;    // keyphasor angle in [0, 2 pi)
  std::uint32_t status_flags = 0;  // amb::msg::kSensor* bits
  std::int64_t link_delay_ns = 0;  // uplink delay experienced (0 before the link)
  std::int64_t link_release_ns = 0;
  // from_step of the command held over [t_k-1, t_k) (UINT64_MAX: none yet, or a log without the field).
  std::uint64_t last_applied_from_step = UINT64_MAX;
  std::uint32_t rig_mode = 0;  // amb::msg::kRigMode* over [t_k-1, t_k)
};

/// amb::msg::ActuatorCommand: control voltages computed from sensor sample `from_step`. Logged as
/// published by the shore (Stream::kCommandShore) and as delivered to the rig (Stream::kCommandSubsea).
struct CommandRecord {
  std::uint32_t rig_id = 0;
  std::uint64_t from_step = 0;
  std::uint64_t apply_step = 0;  // lockstep: the step at which the rig applies it
  std::int64_t stamp_ns = 0;     // shore clock when computed
  std::uint32_t channel_count = 0;
  ChannelArray command_V{};
  std::uint32_t controller_mode = 0;
  std::uint32_t status_flags = 0;  // amb::msg::kCommand* bits
  std::int64_t link_delay_ns = 0;  // downlink delay experienced (0 before the link)
  std::int64_t link_release_ns = 0;
  std::uint32_t forecast_steps = 0;  // realtime: forecast commands it carried (amb::msg::ActuatorCommand)
};

/// amb::msg::RigTruth: ground truth of the simulated plant at step `step` (Stream::kTruth).
struct TruthRecord {
  std::uint32_t rig_id = 0;
  std::uint64_t step = 0;
  double time_s = 0.0;
  std::uint32_t channel_count = 0;
  ChannelArray sensor_V{};                // exactly what was published in SensorSample
  ChannelArray displacement_sensor_m{};   // true displacement at the sensor planes (beam: rad)
  ChannelArray displacement_bearing_m{};  // true displacement at the bearing planes (beam: rad)
  std::uint32_t coil_count = 0;
  ChannelArray current_A{};  // coil currents
  std::uint32_t force_count = 0;
  ChannelArray force_N{};               // net AMB force per axis (beam: torque in N m)
  ChannelArray applied_command_V{};     // the command held over [t_k, t_k+1)
  std::uint64_t applied_from_step = 0;  // from_step of that command (UINT64_MAX: none yet)
  // The step that command was designed for (== step: on time). UINT64_MAX: none yet, and what a log
  // written before the field existed reads as, so that such a log claims no step on time.
  std::uint64_t applied_apply_step = UINT64_MAX;
  // realtime: 0, that command itself; i > 0: the i-th entry of its forecast (the command of this step was
  // not there).
  std::uint32_t applied_forecast_index = 0;
  std::uint64_t newest_from_step = UINT64_MAX;  // realtime: newest from_step received (UINT64_MAX: none)
  std::int64_t wake_late_ns = 0;                // realtime: how late step k began against its deadline
  std::uint32_t rig_mode = 0;  // amb::msg::kRigMode* over [t_k, t_k+1): who computed applied_command_V
  double speed_rad_s = 0.0;
  double rotor_angle_rad = 0.0;
  std::uint8_t contact = 0;            // boolean
  std::uint32_t touchdown_events = 0;  // count since start
  std::uint32_t landing_phase = 0;     // amb::msg::kLandingPhase* (0: not landing)
  std::uint32_t landing_reason = 0;    // amb::msg::kLandingReason*
  double contact_force_N = 0.0;        // largest normal contact force on a touchdown bearing (beam: N m)
};

/// amb::msg::LoopTiming: how a real-time loop kept its schedule, cumulative since its start. Stored
/// flattened in the status datasets, as timing_iterations, timing_wake_p99_s, ... (h5_types.cpp).
struct LoopTimingRecord {
  std::uint64_t iterations = 0;
  std::uint64_t behind_schedule = 0;  // iterations that began more than one period after their deadline
  double wake_p50_s = 0.0;
  double wake_p99_s = 0.0;
  double wake_p999_s = 0.0;
  double wake_max_s = 0.0;
  double cost_p50_s = 0.0;
  double cost_p99_s = 0.0;
  double cost_p999_s = 0.0;
  double cost_max_s = 0.0;
};

/// amb::msg::RigStatus (Stream::kRigStatus).
struct RigStatusRecord {
  std::uint32_t rig_id = 0;
  std::uint64_t step = 0;
  std::uint32_t state = 0;  // amb::msg::kState* values
  std::uint64_t late_commands = 0;
  std::uint64_t missing_commands = 0;
  std::uint64_t held_commands = 0;
  std::uint32_t touchdown_events = 0;
  double max_step_compute_s = 0.0;
  std::uint64_t on_time_steps = 0;      // realtime: steps that applied the command designed for them
  std::uint64_t rejected_commands = 0;  // apply_step not after from_step, or beyond the playout buffer
  LoopTimingRecord timing{};            // realtime: the rig loop
  std::uint32_t rig_mode = 0;           // amb::msg::kRigMode* now
  std::uint64_t watchdog_trips = 0;     // the age of the newest valid command passed the threshold
  std::uint64_t fallback_steps = 0;     // steps on the fallback or in a handover blend
  std::uint64_t handovers = 0;          // blends back to the shore completed
  std::uint64_t invalid_commands = 0;   // NaN, Inf or out-of-range voltages: never applied
  std::uint64_t forecast_steps = 0;     // realtime: steps played from the newest command's forecast
  std::uint32_t landing_phase = 0;      // amb::msg::kLandingPhase* now
  std::uint32_t landing_reason = 0;
  std::uint64_t landing_steps = 0;
  double landing_peak_contact_force_N = 0.0;
  std::uint32_t landing_contacts = 0;
  std::uint64_t command_liveliness_lost = 0;  // DDS Liveliness: a matched command writer declared not alive
  std::uint32_t command_writers_alive = 0;
};

/// amb::msg::ControllerStatus (Stream::kControllerStatus).
struct ControllerStatusRecord {
  std::uint32_t rig_id = 0;
  std::uint64_t step = 0;
  std::uint32_t mode = 0;
  std::uint32_t loop_delay_steps = 0;
  std::uint64_t updates = 0;
  std::uint64_t rejected_samples = 0;
  std::uint64_t saturated_updates = 0;
  double max_update_s = 0.0;
  double median_update_s = 0.0;
  std::int64_t measured_loop_delay_steps =
      -1;                              // newest sample's step - from_step applied at it (-1: unknown)
  std::uint64_t delay_departures = 0;  // samples whose measured loop delay was not the design's
  LoopTimingRecord timing{};           // realtime: wake = take - reception, cost = update
};

/// amb::msg::LinkStats (Stream::kLinkStats).
struct LinkStatsRecord {
  std::uint32_t rig_id = 0;
  std::uint32_t direction = 0;  // 0 uplink (rig -> shore), 1 downlink (shore -> rig)
  std::uint64_t received = 0;
  std::uint64_t forwarded = 0;
  std::uint64_t dropped = 0;
  std::uint64_t duplicated = 0;
  double delay_p50_s = 0.0;
  double delay_p99_s = 0.0;
  double delay_max_s = 0.0;
  double configured_delay_s = 0.0;
  LoopTimingRecord timing{};  // realtime: the link's release path, the same in both directions' records
};

/// amb::msg::LinkSampleEvent: what one sample experienced on the cable (Stream::kLinkSample).
struct LinkSampleRecord {
  std::uint32_t rig_id = 0;
  std::uint32_t direction = 0;  // 0 uplink, 1 downlink
  std::uint64_t step = 0;       // sensor step, or command from_step
  std::int64_t delay_ns = 0;
  std::uint8_t dropped = 0;     // boolean
  std::uint8_t duplicated = 0;  // boolean
};

inline constexpr std::size_t kEventKindSize = 64;   // 63 characters + NUL
inline constexpr std::size_t kEventTextSize = 128;  // 127 characters + NUL

/// An event of the run (Stream::kEvents): experiment events ("regulator_on"), standards crossings
/// ("iso14839_2_zone", "api617_exceeded", ...) and faults. `value` is kind-specific (the event's value,
/// or the measured quantity that crossed a limit, in SI units).
struct EventRecord {
  double time_s = 0.0;
  std::uint64_t step = 0;
  std::array<char, kEventKindSize> kind{};  // NUL-terminated
  double value = 0.0;
  std::array<char, kEventTextSize> text{};  // NUL-terminated

  std::string_view kind_view() const { return {kind.data(), ::strnlen(kind.data(), kind.size())}; }
  std::string_view text_view() const { return {text.data(), ::strnlen(text.data(), text.size())}; }
};

/// Copies `s` into a fixed char array, truncating to N - 1 characters and NUL-terminating.
/// REAL-TIME SAFE (no allocation).
template <std::size_t N>
void set_event_text(std::array<char, N>& dst, std::string_view s) noexcept {
  const std::size_t n = s.size() < N - 1 ? s.size() : N - 1;
  std::memcpy(dst.data(), s.data(), n);
  std::memset(dst.data() + n, 0, N - n);
}

/// Builds an EventRecord. REAL-TIME SAFE (no allocation).
inline EventRecord make_event(double time_s, std::uint64_t step, std::string_view kind, double value,
                              std::string_view text = {}) noexcept {
  EventRecord e;
  e.time_s = time_s;
  e.step = step;
  set_event_text(e.kind, kind);
  e.value = value;
  set_event_text(e.text, text);
  return e;
}

static_assert(std::is_trivially_copyable_v<SensorRecord> && std::is_standard_layout_v<SensorRecord>);
static_assert(std::is_trivially_copyable_v<CommandRecord> && std::is_standard_layout_v<CommandRecord>);
static_assert(std::is_trivially_copyable_v<TruthRecord> && std::is_standard_layout_v<TruthRecord>);
static_assert(std::is_trivially_copyable_v<LoopTimingRecord> && std::is_standard_layout_v<LoopTimingRecord>);
static_assert(std::is_trivially_copyable_v<RigStatusRecord> && std::is_standard_layout_v<RigStatusRecord>);
static_assert(std::is_trivially_copyable_v<ControllerStatusRecord> &&
              std::is_standard_layout_v<ControllerStatusRecord>);
static_assert(std::is_trivially_copyable_v<LinkStatsRecord> && std::is_standard_layout_v<LinkStatsRecord>);
static_assert(std::is_trivially_copyable_v<LinkSampleRecord> && std::is_standard_layout_v<LinkSampleRecord>);
static_assert(std::is_trivially_copyable_v<EventRecord> && std::is_standard_layout_v<EventRecord>);

}  // namespace amb::monitor
