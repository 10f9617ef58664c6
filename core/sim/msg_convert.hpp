#pragma once
// DDS messages <-> the plant/controller structs and the monitor's records. Real-time safe (the DDS
// types used on the control path hold only fixed-size arrays).
#include "amb/idl/amb_types.h"
#include "core/monitor/records.hpp"
#include "core/plant/plant.hpp"
#include "core/sim/lockstep_link.hpp"

namespace amb::sim {

void to_msg(const monitor::SensorRecord& r, amb::msg::SensorSample& m) noexcept;
void to_record(const amb::msg::SensorSample& m, monitor::SensorRecord& r) noexcept;
void to_msg(const monitor::CommandRecord& r, amb::msg::ActuatorCommand& m) noexcept;
void to_record(const amb::msg::ActuatorCommand& m, monitor::CommandRecord& r) noexcept;
void to_msg(const monitor::TruthRecord& r, amb::msg::RigTruth& m) noexcept;
void to_record(const amb::msg::RigTruth& m, monitor::TruthRecord& r) noexcept;
void to_record(const amb::msg::RigStatus& m, monitor::RigStatusRecord& r) noexcept;
void to_record(const amb::msg::ControllerStatus& m, monitor::ControllerStatusRecord& r) noexcept;
void to_record(const amb::msg::LinkStats& m, monitor::LinkStatsRecord& r) noexcept;
void to_record(const amb::msg::LinkSampleEvent& m, monitor::LinkSampleRecord& r) noexcept;

/// The command a lockstep rig applies, from the link's message (from_step UINT64_MAX: none yet).
void to_rig_command(const amb::msg::ActuatorCommand& m, RigCommand& rc) noexcept;
void to_msg(const RigCommand& rc, std::uint32_t rig_id, std::int64_t stamp_ns,
            amb::msg::ActuatorCommand& m) noexcept;

}  // namespace amb::sim
