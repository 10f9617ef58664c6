#pragma once
// [safety] of an experiment file (experiment.hpp's SafetySettings), read strictly. Internal to
// load_experiment.
#include <toml++/toml.h>

#include "core/experiment/experiment.hpp"

namespace amb::experiment {

/// Reads [safety] (null: all defaults) into e.safety, after e.loop_steps is known, and the rig file's
/// [fallback] into e.fallback_gains. Throws ConfigError naming the key and the value, and when the
/// fallback is on but the rig file has no [fallback] gains.
void read_safety(const toml::table* safety, Experiment& e);

toml::table safety_to_toml(const SafetySettings& s);

/// Reads [landing] (null: all defaults) into e.landing, after e.duration_s and e.rig_info are known, and
/// the rig file's [landing] rest_V (one entry per sensor channel). Throws ConfigError naming the key and
/// the value, and when the landing is on but the rig file has no rest_V.
void read_landing(const toml::table* landing, Experiment& e);

toml::table landing_to_toml(const LandingSettings& l);

/// Reads [fault] (null: no fault) into e.command_fault; returns the resolved table (empty: none).
toml::table read_fault(const toml::table* fault, Experiment& e);

}  // namespace amb::experiment
