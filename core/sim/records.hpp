#pragma once
// Conversions from the plant and controller structs to the monitor's log records. Used by amb-sim
// and by amb-rig (which also publishes them), so that a distributed run and a one-process run log
// exactly the same numbers.
#include <cstdint>

#include "core/monitor/records.hpp"
#include "core/plant/plant.hpp"
#include "core/sim/lockstep_link.hpp"

namespace amb::sim {

inline constexpr std::uint64_t kNoCommand = UINT64_MAX;

monitor::SensorRecord to_sensor_record(const plant::Measurement& m, std::uint32_t rig_id,
                                       std::int64_t stamp_ns) noexcept;
monitor::TruthRecord to_truth_record(const plant::Truth& t, const plant::Measurement& m,
                                     const RigCommand& applied, std::uint32_t rig_id,
                                     std::int64_t step) noexcept;
monitor::CommandRecord to_command_record(std::uint32_t rig_id, std::int64_t from_step,
                                         std::int64_t apply_step, std::int64_t stamp_ns,
                                         const ChannelVector& u, std::uint32_t flags,
                                         std::int64_t link_delay_ns) noexcept;

}  // namespace amb::sim
