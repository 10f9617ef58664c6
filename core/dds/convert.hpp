#pragma once
// The one conversion layer between the DDS messages (idl/amb_types.idl) and what the plant, the controller,
// the lockstep link and the log take. amb-rig, amb-shore, amb-link and amb-sim all convert through these
// functions, so a distributed run and a one-process run carry exactly the same numbers. Every function is
// REAL-TIME SAFE: the message types on these paths hold only fixed-size arrays.
//
//   rig:     plant::Measurement        -> SensorSample            (published each step)
//            plant::Truth + command    -> RigTruth                (logged each step)
//   shore:   SensorSample              -> control::ControllerInput (reference subtracted)
//            control::ControllerOutput -> ActuatorCommand
//   link:    ActuatorCommand          <-> link::RigCommand         (lockstep resolution)
//            link::HopFate             -> LinkSampleEvent          (logged per hop)
//   monitor: every message             -> its monitor::*Record     (the log only)
#include <cstdint>

#include "amb/idl/amb_types.h"
#include "core/control/controller.hpp"
#include "core/link/lockstep_link.hpp"
#include "core/monitor/records.hpp"
#include "core/plant/plant.hpp"
#include "core/util/latency_histogram.hpp"

namespace amb::dds {

/// from_step on the wire for "no command yet" (link::RigCommand::from_step = -1).
inline constexpr std::uint64_t kNoCommand = UINT64_MAX;

// The rig.
/// What the rig held over the interval before a measurement: the from_step of the shore's command (-1:
/// none yet), the voltages the coils got (the shore's, the fallback's or a blend) and who computed them.
struct RigHeld {
  std::int64_t from_step = -1;
  ChannelVector command_V;
  std::uint32_t rig_mode = 0;  // amb::msg::kRigMode*
};
void to_msg(const plant::Measurement& m, std::uint32_t rig_id, std::int64_t stamp_ns, bool final_sample,
            const RigHeld& held, amb::msg::SensorSample& out) noexcept;
/// `applied`: the shore's command of this step (its from_step and apply_step); `applied_V` and `rig_mode`:
/// what the coils get over [t_k, t_k+1) and who computed it.
void to_msg(const plant::Truth& t, const plant::Measurement& m, const link::RigCommand& applied,
            const ChannelVector& applied_V, std::uint32_t rig_mode, std::uint32_t rig_id, std::int64_t step,
            amb::msg::RigTruth& out) noexcept;

// The shore. `inputs` is the controller's input count; channels the sample lacks are NaN ("no value").
void to_controller_input(const amb::msg::SensorSample& m, std::size_t inputs, double reference_V,
                         control::ControllerInput& in) noexcept;
/// A loop's timing quantiles into the LoopTiming its status carries.
void to_msg(const LoopTimingSummary& s, amb::msg::LoopTiming& out) noexcept;

/// `apply_step`: the step the command is designed for (from_step plus the design loop delay).
void to_msg(const control::ControllerOutput& out, std::uint32_t rig_id, std::uint64_t from_step,
            std::uint64_t apply_step, std::int64_t stamp_ns, amb::msg::ActuatorCommand& m) noexcept;

// The link.
void to_rig_command(const amb::msg::ActuatorCommand& m, link::RigCommand& rc) noexcept;
void to_msg(const link::RigCommand& rc, std::uint32_t rig_id, std::int64_t stamp_ns,
            amb::msg::ActuatorCommand& m) noexcept;
void to_msg(std::uint32_t rig_id, std::uint32_t direction, std::uint64_t step, const link::HopFate& fate,
            amb::msg::LinkSampleEvent& m) noexcept;

// The monitor's log.
void to_record(const amb::msg::SensorSample& m, monitor::SensorRecord& r) noexcept;
void to_record(const amb::msg::LoggedCommand& m, monitor::CommandRecord& r) noexcept;
void to_record(const amb::msg::RigTruth& m, monitor::TruthRecord& r) noexcept;
void to_record(const amb::msg::LoopTiming& m, monitor::LoopTimingRecord& r) noexcept;
void to_record(const amb::msg::RigStatus& m, monitor::RigStatusRecord& r) noexcept;
void to_record(const amb::msg::ControllerStatus& m, monitor::ControllerStatusRecord& r) noexcept;
void to_record(const amb::msg::LinkStats& m, monitor::LinkStatsRecord& r) noexcept;
void to_record(const amb::msg::LinkSampleEvent& m, monitor::LinkSampleRecord& r) noexcept;

}  // namespace amb::dds
