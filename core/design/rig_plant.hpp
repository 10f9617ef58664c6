#pragma once
// The rig's linear plant as the loop analyses see it, sampled at the rig's rate with the zero-order hold:
// the rotor's full model (3.10) at a speed, the beam's design model (6.8). Used by `amb-design margin` and
// by the tests that hold a controller's loop stable (the rig's fallback among them).
#include <string>

#include "core/experiment/experiment.hpp"
#include "core/numerics/state_space.hpp"

namespace amb::control {

/// `description` gets a one-line name of the model ("rotor full model (3.10), 92 states at 0 rpm").
numerics::StateSpace rig_linear_plant(const experiment::Experiment& e, double speed_rad_s, std::string& description);

}  // namespace amb::control
