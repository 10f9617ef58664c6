#pragma once
// Bounds that follow from physics (or from what this system can run), for the keys whose range does not
// follow from the rig file. The rig's own bounds (max_speed_rpm, clearance, command range, AMB load
// capacity) are read from the rig file (core/rig/rig_description.hpp); these are for everything else, so
// that every number of an experiment file has a finite range (README: "Ranges of the experiment keys").

namespace amb::config {

/// The longest run, and the bound on every time of an experiment file (profile times, outages, windows).
/// A run logs every sample to log.h5 and its report reads whole streams back: the demo's log is 40 MB for
/// 3 s at 12 kHz (`amb-sim configs/experiments/demo.toml --no-plots`), so an hour is about 48 GB, as much as
/// a run folder is made for.
inline constexpr double kMaxRunDuration_s = 3600.0;

/// The bound on every one-way delay term of the cable (propagation, equipment, jitter, a profile's size).
/// Light in fibre (velocity factor 0.67) needs 0.2 s around the Earth's circumference and a geostationary
/// satellite hop is about 0.25 s: one second is beyond any cable between two points of the Earth.
inline constexpr double kMaxOneWayDelay_s = 1.0;

/// The longest cable: once around the Earth's equator (40 075 km).
inline constexpr double kMaxCableLength_km = 40075.0;

/// Phases (unbalance, exciter force, delay-profile sine), in degrees: one turn either way.
inline constexpr double kMaxPhase_deg = 360.0;

/// Tuning weights and noise covariances of the controller designs are positive and within this factor
/// either way of 1 (in their units): two such numbers further apart than 1e16 differ by less than the
/// precision of a double, and the design's Riccati equation cannot tell them apart.
inline constexpr double kMaxWeightRatio = 1e8;

}  // namespace amb::config
