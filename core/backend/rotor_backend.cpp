#include "core/backend/rotor_backend.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/numerics/discretize.hpp"
#include "core/util/error.hpp"

namespace amb::rotor {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

/// `scenario`, if the integrator it asks for can step it.
RotorScenario checked_scenario(RotorScenario scenario) {
  if (scenario.integrator == IntegratorKind::kExact) {
    const bool constant_speed = scenario.speed.max_speed_rad_s() == scenario.speed.speed_rad_s(0.0);
    if (scenario.force_law != ForceLaw::kLinear || scenario.touchdown || !constant_speed ||
        !scenario.unbalance.empty() || !scenario.exciter_forces.empty()) {
      throw ConfigError(
          "plant.integrator = \"exact\": needs a linear configuration (force_law = \"linear\", touchdown = "
          "false, "
          "a constant speed, no unbalance and no exciter forces)");
    }
  }
  return scenario;
}

}  // namespace

RotorPlantModel::RotorPlantModel(RotorRigConfig rig, RotorScenario scenario)
    : rig_(std::move(rig)),
      models_(std::make_shared<const RotorModels>(build_rotor_models(rig_))),
      ode_(*models_, checked_scenario(std::move(scenario))),
      exact_(ode_.scenario().integrator == IntegratorKind::kExact),
      info_(plant::describe_rotor(rig_)),
      Ts_(1.0 / rig_.sample_rate_hz) {
  const RotorScenario& sc = ode_.scenario();
  if (exact_) {
    const numerics::StateSpace lin = ode_.linear_model_with_gravity(sc.speed.speed_rad_s(0.0));
    const numerics::Discretized d = numerics::c2d_zoh(lin.A, lin.B, Ts_);
    Ad_ = d.Ad;
    Bd_ = d.Bd;
  } else {
    options_.linear_solver =
        sc.linear_solver == LinearSolverKind::kKlu ? plant::LinearSolver::kKlu : plant::LinearSolver::kDense;
    options_.rel_tol = sc.rel_tol;
    options_.abs_tol_vector = ode_.absolute_tolerances(sc.abs_tol_displacement_m);
    options_.max_step_s = Ts_;
    // The model is linear but for the AMB force law and contact: refactor the Newton matrix only when
    // the step size doubles or halves (or on convergence trouble), not every 20 steps. Measured with
    // bench/rotor_bench.cpp: median 195 us -> 17 us per sample.
    options_.delta_gamma_max_lsetup = 1.0;
    options_.lsetup_frequency = 100000;
    options_.jac_eval_frequency = 100000;
  }
}

RotorPlantState RotorPlantModel::make_state() const {
  RotorPlantState s;
  const int n = ode_.state_size();
  s.x_ = VectorXd::Zero(n);
  s.x_full_ = VectorXd::Zero(n + 16);
  s.x_next_ = VectorXd::Zero(n + 16);
  if (!exact_) s.cvode_ = std::make_unique<plant::CvodeIntegrator>(ode_, options_);
  return s;
}

void RotorPlantModel::reset(RotorPlantState& s) const {
  ode_.initial_state(s.x_);
  s.xa_.setZero();
  s.hold_.setZero();
  s.drive_ = plant::DriveState{};
  RotorContinuousModel::hold_drive(s.drive_, s.hold_.data());
  ode_.full_state(s.x_.data(), s.xa_.data(), s.x_full_.data());
  if (s.cvode_) s.cvode_->reset(0.0, s.x_);
  s.k_ = 0;
  s.touchdowns_ = 0;
  s.saturated_ = false;
  s.root_events_seen_ = s.cvode_ ? s.cvode_->root_events() : 0;
}

const char* RotorPlantModel::last_error(const RotorPlantState& s) const noexcept {
  const char* solver = s.cvode_ ? s.cvode_->last_error() : "";
  if (s.cvode_ && s.cvode_->domain_violation().channel >= 0) {
    const plant::DomainViolation& g = s.cvode_->domain_violation();
    std::snprintf(
        s.error_, sizeof(s.error_),
        "%s%sthe %s bearing displacement reached %.3f mm, the air gap is %.3f mm (the rotor hit the "
        "stator: the touchdown bearings did not hold it; the controller lost it)",
        solver, *solver ? "; " : "", kRotorChannels[static_cast<std::size_t>(g.channel)].c_str(),
        1e3 * g.value, 1e3 * g.bound);
    return s.error_;
  }
  return solver;
}

void RotorPlantModel::measure(const RotorPlantState& s, plant::Measurement& out) const noexcept {
  out.step = s.k_;
  out.time_s = static_cast<double>(s.k_) * Ts_;
  out.sensor_V.size = 4;
  ode_.sensor_output(state_vector(s), out.sensor_V.data());
  out.speed_rad_s = ode_.speed_rad_s(out.time_s, s.hold_.data());
  out.rotor_angle_rad = std::fmod(ode_.angle_rad(out.time_s, s.hold_.data()), 2 * std::numbers::pi);
  out.saturated = s.saturated_;
  RotorForces f;
  current_forces(s, f);
  out.contact = f.contact[0] || f.contact[1];
}

plant::StepStatus RotorPlantModel::step(RotorPlantState& s, const ChannelVector& command_V) const noexcept {
  // Non-finite -> 0, then clip to the amplifier range, before anything reaches an actuator.
  const double lim = rig_.amplifier.command_limit_V;
  s.saturated_ = false;
  double u[4];
  for (int c = 0; c < 4; ++c) {
    double v = static_cast<std::size_t>(c) < command_V.size ? command_V[c] : 0.0;
    if (!std::isfinite(v)) v = 0.0;
    if (std::abs(v) > lim) {
      v = std::copysign(lim, v);
      s.saturated_ = true;
    }
    u[c] = v;
  }
  const double t_k = static_cast<double>(s.k_) * Ts_, t_next = static_cast<double>(s.k_ + 1) * Ts_;
  if (s.cvode_) {
    plant::CvodeIntegrator& cvode = *s.cvode_;
    // Held input: command, amplifier state at t_k and t_k (the amplifiers are advanced exactly).
    ode_.make_held_input(u, s.xa_.data(), t_k, s.drive_, s.hold_.data());
    RotorForces f;
    ode_.forces(t_k, cvode.state(), s.hold_.data(), f);
    const int before = static_cast<int>(f.contact[0]) + static_cast<int>(f.contact[1]);
    if (!cvode.advance(t_next, s.hold_.data())) return plant::StepStatus::kSolverFailure;
    for (int c = 0; c < 4; ++c) {
      s.xa_.segment<4>(4 * c) =
          ode_.amplifier_phi() * s.xa_.segment<4>(4 * c) + ode_.amplifier_gamma() * u[c];
    }
    ode_.forces(t_next, cvode.state(), s.hold_.data(), f);
    const int after = static_cast<int>(f.contact[0]) + static_cast<int>(f.contact[1]);
    const long crossings = cvode.root_events() - s.root_events_seen_;
    s.root_events_seen_ = cvode.root_events();
    // Each bearing alternates closing and opening, so the closings among `crossings` are:
    if (crossings > 0)
      s.touchdowns_ += static_cast<std::uint32_t>(std::max(0L, (crossings + after - before) / 2));
  } else {
    Eigen::Matrix<double, 5, 1> ue;
    ue << u[0], u[1], u[2], u[3], 1.0;  // the last input carries gravity
    s.x_next_.noalias() = Ad_ * s.x_full_;
    s.x_next_.noalias() += Bd_ * ue;
    s.x_full_.swap(s.x_next_);
    split_full_state(s);
  }
  for (int c = 0; c < 4; ++c) s.hold_[c] = u[c];
  ++s.k_;
  return plant::StepStatus::kOk;
}

void RotorPlantModel::truth(const RotorPlantState& s, plant::Truth& out) const noexcept {
  const double t = static_cast<double>(s.k_) * Ts_;
  out.time_s = t;
  RotorForces f;
  current_forces(s, f);
  out.displacement_sensor_m.size = 4;
  ode_.sensor_displacement(state_vector(s), out.displacement_sensor_m.data());
  out.displacement_bearing_m.size = out.current_A.size = out.force_N.size = 4;
  for (int c = 0; c < 4; ++c) {
    out.displacement_bearing_m[c] = f.bearing_displacement_m[c];
    out.current_A[c] = f.current_A[c];
    out.force_N[c] = f.amb_force_N[c];
  }
  out.speed_rad_s = ode_.speed_rad_s(t, s.hold_.data());
  out.rotor_angle_rad = std::fmod(ode_.angle_rad(t, s.hold_.data()), 2 * std::numbers::pi);
  out.contact = f.contact[0] || f.contact[1];
  out.touchdown_events = s.touchdowns_;
  out.contact_force_N = std::max(std::hypot(f.contact_force_N[0], f.contact_force_N[1]),
                                 std::hypot(f.contact_force_N[2], f.contact_force_N[3]));
}

std::span<const double> RotorPlantModel::modal_state(const RotorPlantState& s) const noexcept {
  return {state_vector(s), static_cast<std::size_t>(models_->modal_states())};
}

void RotorPlantModel::unbalance_forces(const RotorPlantState& s, std::span<double> f_N) const noexcept {
  const double t = static_cast<double>(s.k_) * Ts_;
  const std::size_t planes = std::min(ode_.scenario().unbalance.size(), f_N.size() / 2);
  for (std::size_t j = 0; j < planes; ++j) ode_.unbalance_force(j, t, s.hold_.data(), &f_N[2 * j]);
}

void RotorPlantModel::spin_down(RotorPlantState& s, double rate_rad_s2) const noexcept {
  if (!s.cvode_ || std::isfinite(s.drive_.spin_down_t0_s)) return;  // exact path, or braking already
  s.drive_.spin_down_t0_s = static_cast<double>(s.k_) * Ts_;
  s.drive_.spin_down_rate_rad_s2 = rate_rad_s2;
  RotorContinuousModel::hold_drive(s.drive_, s.hold_.data());
}

void RotorPlantModel::amplifiers_off(RotorPlantState& s, double ramp_s) const noexcept {
  if (!s.cvode_ || std::isfinite(s.drive_.amplifiers_off_t0_s)) return;
  s.drive_.amplifiers_off_t0_s = static_cast<double>(s.k_) * Ts_;
  s.drive_.amplifiers_off_ramp_s = ramp_s;
  RotorContinuousModel::hold_drive(s.drive_, s.hold_.data());
}

const double* RotorPlantModel::state_vector(const RotorPlantState& s) const noexcept {
  return s.cvode_ ? s.cvode_->state() : s.x_.data();
}

/// Forces at the current sampling instant (the currents there are C_a x_a, whatever the command).
void RotorPlantModel::current_forces(const RotorPlantState& s, RotorForces& f) const noexcept {
  Eigen::Matrix<double, RotorContinuousModel::kInputSize, 1> h;
  const double t = static_cast<double>(s.k_) * Ts_;
  ode_.make_held_input(s.hold_.data(), s.xa_.data(), t, s.drive_, h.data());
  ode_.forces(t, state_vector(s), h.data(), f);
}

/// Exact path: the 76 integrated states and the amplifier states from the 92-state vector.
void RotorPlantModel::split_full_state(RotorPlantState& s) const noexcept {
  const int xa0 = models_->modal_states() + 4 * models_->sensor.states();
  const int n = ode_.state_size();
  for (int i = 0; i < xa0; ++i) s.x_[i] = s.x_full_[i];
  for (int i = 0; i < 16; ++i) s.xa_[i] = s.x_full_[xa0 + i];
  for (int i = xa0; i < n; ++i) s.x_[i] = s.x_full_[i + 16];
}

std::unique_ptr<plant::PlantBackend> make_rotor_backend(const RotorRigConfig& rig,
                                                        const RotorScenario& scenario) {
  return std::make_unique<plant::SimulatedBackend<RotorPlantModel>>(
      std::function<std::shared_ptr<const RotorPlantModel>()>(
          [rig, scenario] { return std::make_shared<const RotorPlantModel>(rig, scenario); }));
}

std::unique_ptr<plant::PlantBackend> make_rotor_backend(std::shared_ptr<const RotorPlantModel> model) {
  return std::make_unique<plant::SimulatedBackend<RotorPlantModel>>(std::move(model));
}

}  // namespace amb::rotor
