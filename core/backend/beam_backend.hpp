#pragma once
// amb-rig's `beam` backend: the BeamModel integrated by CVODE under zero-order hold, as a const model
// (BeamPlantModel) and the state one run of it changes (BeamPlantState); see simulated_backend.hpp.
#include <cstdint>
#include <memory>
#include <random>

#include "core/backend/cvode_integrator.hpp"
#include "core/backend/simulated_backend.hpp"
#include "core/plant/beam_model.hpp"
#include "core/plant/plant.hpp"

namespace amb::plant {

class BeamPlantModel;

/// What stepping the beam changes: the integrator (time and x = [theta, theta_dot, I1, I2]), the step
/// counter, the sensor noise generator, the sampled sensor voltage and the contact counters. Refers to
/// the BeamPlantModel that made it, which must outlive it.
class BeamPlantState {
 public:
  std::int64_t current_step() const noexcept { return step_; }
  const CvodeIntegrator& integrator() const { return *integrator_; }

 private:
  friend class BeamPlantModel;
  explicit BeamPlantState(std::unique_ptr<CvodeIntegrator> integrator) : integrator_(std::move(integrator)) {}

  std::unique_ptr<CvodeIntegrator> integrator_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  std::int64_t step_ = 0;
  double sensor_V_ = 0.0;
  bool in_contact_ = false;
  std::uint32_t touchdowns_ = 0;
  bool saturated_ = false;
  DriveState drive_;
};

/// The beam rig's simulated plant, const: parameters, scenario, the ODE and the CVODE options.
class BeamPlantModel {
 public:
  using State = BeamPlantState;

  /// Throws ConfigError naming plant.initial_angle_rad if the beam would start behind a rail.
  BeamPlantModel(BeamParameters params, BeamScenario scenario, CvodeOptions options = {});

  /// A new state (allocates the integrator); reset() it before stepping. Not real-time safe.
  BeamPlantState make_state() const;
  const PlantInfo& info() const { return info_; }
  /// The initial state at t = 0, step 0, with the noise generator reseeded. Not real-time safe.
  void reset(BeamPlantState& s) const;
  /// The sample at the state's current step. Real-time safe.
  void measure(const BeamPlantState& s, Measurement& out) const noexcept;
  /// One sample with the command held (NaN/Inf -> 0, clipped to the amplifier range). Real-time safe.
  StepStatus step(BeamPlantState& s, const ChannelVector& command_V) const noexcept;
  /// Ground truth at the state's current step. Real-time safe.
  void truth(const BeamPlantState& s, Truth& out) const noexcept;
  /// The integrator's message for the last failed step ("" if none). Real-time safe.
  const char* last_error(const BeamPlantState& s) const noexcept { return s.integrator().last_error(); }
  /// The motor brakes from the current step on. Real-time safe.
  void spin_down(BeamPlantState& s, double rate_rad_s2) const noexcept;
  /// The coil amplifiers switch off at the current step (the coil currents decay). Real-time safe.
  void amplifiers_off(BeamPlantState& s, double ramp_s) const noexcept;

  const BeamModel& ode() const { return ode_; }
  const BeamScenario& scenario() const { return scenario_; }
  const CvodeOptions& options() const { return options_; }

 private:
  void sample_sensor(BeamPlantState& s) const noexcept;

  BeamModel ode_;
  BeamScenario scenario_;
  CvodeOptions options_;
  PlantInfo info_;
  double noise_std_V_ = 0.0;
  double ts_ = 0.0;
};

/// The beam as a PlantBackend: one shared BeamPlantModel and one state.
class BeamBackend final : public SimulatedBackend<BeamPlantModel> {
 public:
  /// Builds its model in configure() (which then throws the model's ConfigError).
  BeamBackend(BeamParameters params, BeamScenario scenario, CvodeOptions options = {});
  /// Steps a model that others may share.
  explicit BeamBackend(std::shared_ptr<const BeamPlantModel> model);

  const CvodeIntegrator& integrator() const { return state().integrator(); }
};

}  // namespace amb::plant
