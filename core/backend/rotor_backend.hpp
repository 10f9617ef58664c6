#pragma once
// The rotor rig as amb-rig's simulated plant: the RotorContinuousModel (core/rotor/rotor_model.hpp) stepped
// under zero-order hold at the rig's sample rate, by CVODE, or (linear configuration only) by the exact ZOH
// discretisation of the 92-state model. A const model (RotorPlantModel) and the state one run of it
// changes (RotorPlantState); see simulated_backend.hpp.
#include <cstdint>
#include <memory>
#include <span>

#include "core/backend/cvode_integrator.hpp"
#include "core/backend/simulated_backend.hpp"
#include "core/plant/plant.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_model.hpp"
#include "core/rotor/rotor_models.hpp"

namespace amb::rotor {

class RotorPlantModel;

/// What stepping the rotor changes: the integrated state (in CVODE, or x and the 92-state vector on the
/// exact path), the amplifier states, the held input, the step counter, the touchdown counters, the
/// saturation flag and the text of last_error(). Refers to the RotorPlantModel that made it, which must
/// outlive it.
class RotorPlantState {
 public:
  std::int64_t current_step() const noexcept { return k_; }
  /// The CVODE integrator (nullptr on the exact path).
  const plant::CvodeIntegrator* integrator() const { return cvode_.get(); }

 private:
  friend class RotorPlantModel;
  RotorPlantState() = default;

  std::unique_ptr<plant::CvodeIntegrator> cvode_;
  Eigen::VectorXd x_, x_full_, x_next_;
  Eigen::Matrix<double, 16, 1> xa_ = Eigen::Matrix<double, 16, 1>::Zero();
  Eigen::Matrix<double, RotorContinuousModel::kInputSize, 1> hold_ =
      Eigen::Matrix<double, RotorContinuousModel::kInputSize, 1>::Zero();
  std::int64_t k_ = 0;
  std::uint32_t touchdowns_ = 0;
  long root_events_seen_ = 0;
  bool saturated_ = false;
  mutable char error_[320] = {0};  // formatted by the const last_error()
  plant::DriveState drive_;
};

/// The rotor rig's simulated plant, const: rig, scenario, the finite-element and modal models, the
/// continuous model and, for the exact path, its ZOH discretisation. Copies share the (const) models.
class RotorPlantModel {
 public:
  using State = RotorPlantState;

  /// Builds the models. Throws amb::ConfigError: for the exact integrator the scenario must be linear
  /// (force_law = "linear", touchdown = false, a constant speed, no unbalance and no exciter forces);
  /// the scenario's planes and exciters must exist on the rig.
  RotorPlantModel(RotorRigConfig rig, RotorScenario scenario);

  /// A new state (allocates the integrator); reset() it before stepping. Not real-time safe.
  RotorPlantState make_state() const;
  const plant::PlantInfo& info() const { return info_; }
  /// The initial state at t = 0, step 0. Not real-time safe.
  void reset(RotorPlantState& s) const;
  /// The sample at the state's current step. Real-time safe.
  void measure(const RotorPlantState& s, plant::Measurement& out) const noexcept;
  /// One sample with the command held (NaN/Inf -> 0, clipped to the amplifier range). Real-time safe.
  plant::StepStatus step(RotorPlantState& s, const ChannelVector& command_V) const noexcept;
  /// Ground truth at the state's current step. Real-time safe.
  void truth(const RotorPlantState& s, plant::Truth& out) const noexcept;
  /// The modal rotor state x_m (RotorModels::modal_states() values: the first states of (3.10)) at the
  /// state's current step, for the truth of state feedback (amb-sim). Real-time safe.
  std::span<const double> modal_state(const RotorPlantState& s) const noexcept;
  /// The unbalance forces at the state's current step: (x, y) per scenario().unbalance plane, N, into
  /// f_N (2 per plane). Real-time safe.
  void unbalance_forces(const RotorPlantState& s, std::span<double> f_N) const noexcept;
  /// The solver's message and, if a bearing reached the air gap, which one (formatted into the state's
  /// buffer; "" if nothing went wrong). Real-time safe.
  const char* last_error(const RotorPlantState& s) const noexcept;
  /// The drive brakes from the current step on (CVODE path; the exact path has a constant speed and
  /// ignores it). Real-time safe.
  void spin_down(RotorPlantState& s, double rate_rad_s2) const noexcept;
  /// The amplifiers switch off at the current step, their forces falling to zero over `ramp_s` (CVODE
  /// path; the exact path has no touchdown bearings to land on and ignores it). Real-time safe.
  void amplifiers_off(RotorPlantState& s, double ramp_s) const noexcept;

  const RotorRigConfig& rig() const { return rig_; }
  const RotorScenario& scenario() const { return ode_.scenario(); }
  const RotorModels& models() const { return *models_; }
  const RotorContinuousModel& ode() const { return ode_; }

 private:
  const double* state_vector(const RotorPlantState& s) const noexcept;
  void current_forces(const RotorPlantState& s, RotorForces& f) const noexcept;
  void split_full_state(RotorPlantState& s) const noexcept;

  RotorRigConfig rig_;
  std::shared_ptr<const RotorModels> models_;  // shared by copies: ode_ refers to it
  RotorContinuousModel ode_;
  bool exact_ = false;
  plant::CvodeOptions options_;
  Eigen::MatrixXd Ad_, Bd_;  // exact path: x_92[k+1] = Ad x_92[k] + Bd [u; 1]
  plant::PlantInfo info_;
  double Ts_ = 1.0 / 12000.0;
};

/// A PlantBackend for the rotor rig that builds its model in configure() (which then throws the model's
/// amb::ConfigError, see RotorPlantModel).
std::unique_ptr<plant::PlantBackend> make_rotor_backend(const RotorRigConfig& rig,
                                                        const RotorScenario& scenario);
/// A PlantBackend stepping a model that others may share.
std::unique_ptr<plant::PlantBackend> make_rotor_backend(std::shared_ptr<const RotorPlantModel> model);

}  // namespace amb::rotor
