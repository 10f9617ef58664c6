#pragma once
// The rotor rig as amb-rig's simulated plant: the RotorContinuousModel (core/rotor/rotor_model.hpp) stepped
// under zero-order hold at the rig's sample rate, by CVODE, or (linear configuration only) by the exact ZOH
// discretisation of the 92-state model.
#include <memory>

#include "core/plant/plant.hpp"
#include "core/rig/rotor_config.hpp"

namespace amb::rotor {

/// A PlantBackend for the rotor rig. configure() builds the models (may throw amb::ConfigError: for
/// the exact integrator the scenario must be linear: force_law = "linear", touchdown = false, a
/// constant speed, no unbalance and no exciter forces).
std::unique_ptr<plant::PlantBackend> make_rotor_backend(const RotorRigConfig& rig,
                                                        const RotorScenario& scenario);

}  // namespace amb::rotor
