#include "core/backend/rotor_backend.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/backend/cvode_integrator.hpp"
#include "core/rotor/rotor_model.hpp"
#include "core/numerics/discretize.hpp"
#include "core/util/error.hpp"

namespace amb::rotor {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

class RotorBackend final : public plant::PlantBackend {
 public:
  RotorBackend(RotorRigConfig rig, RotorScenario scenario)
      : rig_(std::move(rig)), scenario_(std::move(scenario)) {}

  void configure() override {
    if (scenario_.integrator == IntegratorKind::kExact) {
      const bool constant_speed = scenario_.speed.max_speed_rad_s() == scenario_.speed.speed_rad_s(0.0);
      if (scenario_.force_law != ForceLaw::kLinear || scenario_.touchdown || !constant_speed ||
          !scenario_.unbalance.empty() || !scenario_.exciter_forces.empty()) {
        throw ConfigError(
            "plant.integrator = \"exact\": needs a linear configuration (force_law = \"linear\", touchdown = "
            "false, "
            "a constant speed, no unbalance and no exciter forces)");
      }
    }
    models_ = std::make_unique<RotorModels>(build_rotor_models(rig_));
    model_ = std::make_unique<RotorContinuousModel>(*models_, scenario_);
    Ts_ = 1.0 / rig_.sample_rate_hz;
    const int n = model_->state_size();
    x_ = VectorXd::Zero(n);
    n_full_ = n + 16;
    x_full_ = VectorXd::Zero(n_full_);
    x_next_ = VectorXd::Zero(n_full_);
    cvode_.reset();
    if (scenario_.integrator == IntegratorKind::kExact) {
      const numerics::StateSpace lin = model_->linear_model_with_gravity(scenario_.speed.speed_rad_s(0.0));
      const numerics::Discretized d = numerics::c2d_zoh(lin.A, lin.B, Ts_);
      Ad_ = d.Ad;
      Bd_ = d.Bd;
    } else {
      plant::CvodeOptions o;
      o.rel_tol = scenario_.rel_tol;
      o.abs_tol_vector = model_->absolute_tolerances(scenario_.abs_tol_displacement_m);
      o.max_step_s = Ts_;
      // The model is linear but for the AMB force law and contact: refactor the Newton matrix only when
      // the step size doubles or halves (or on convergence trouble), not every 20 steps. Measured with
      // bench/rotor_bench.cpp: median 195 us -> 17 us per sample.
      o.delta_gamma_max_lsetup = 1.0;
      o.lsetup_frequency = 100000;
      o.jac_eval_frequency = 100000;
      cvode_ = std::make_unique<plant::CvodeIntegrator>(*model_, o);
    }
    info_ = plant::describe_rotor(rig_);
    reset();
  }

  const plant::PlantInfo& info() const override { return info_; }

  /// REAL-TIME SAFE (formats into a member buffer).
  const char* last_error() const noexcept override {
    const auto g = model_->last_gap_violation();
    const char* solver = cvode_ ? cvode_->last_error() : "";
    if (g.channel >= 0) {
      std::snprintf(
          error_, sizeof(error_),
          "%s%sthe %s bearing displacement reached %.3f mm, the air gap is %.3f mm (the rotor hit the "
          "stator: the touchdown bearings did not hold it; the controller lost it)",
          solver, *solver ? "; " : "", kRotorChannels[static_cast<std::size_t>(g.channel)].c_str(),
          1e3 * g.displacement_m, 1e3 * g.gap_m);
      return error_;
    }
    return solver;
  }

  void reset() override {
    model_->initial_state(x_);
    xa_.setZero();
    hold_.setZero();
    model_->full_state(x_.data(), xa_.data(), x_full_.data());
    if (cvode_) cvode_->reset(0.0, x_);
    k_ = 0;
    touchdowns_ = 0;
    saturated_ = false;
    root_events_seen_ = cvode_ ? cvode_->root_events() : 0;
  }

  void measure(plant::Measurement& out) noexcept override {
    out.step = k_;
    out.time_s = static_cast<double>(k_) * Ts_;
    out.sensor_V.size = 4;
    model_->sensor_output(state(), out.sensor_V.data());
    out.speed_rad_s = scenario_.speed.speed_rad_s(out.time_s);
    out.rotor_angle_rad = std::fmod(scenario_.speed.angle_rad(out.time_s), 2 * std::numbers::pi);
    out.saturated = saturated_;
    RotorForces f;
    current_forces(f);
    out.contact = f.contact[0] || f.contact[1];
  }

  plant::StepStatus step(const ChannelVector& command_V) noexcept override {
    // Non-finite -> 0, then clip to the amplifier range, before anything reaches an actuator.
    const double lim = rig_.amplifier.command_limit_V;
    saturated_ = false;
    double u[4];
    for (int c = 0; c < 4; ++c) {
      double v = static_cast<std::size_t>(c) < command_V.size ? command_V[c] : 0.0;
      if (!std::isfinite(v)) v = 0.0;
      if (std::abs(v) > lim) {
        v = std::copysign(lim, v);
        saturated_ = true;
      }
      u[c] = v;
    }
    const double t_k = static_cast<double>(k_) * Ts_, t_next = static_cast<double>(k_ + 1) * Ts_;
    if (cvode_) {
      // Held input: command, amplifier state at t_k and t_k (the amplifiers are advanced exactly).
      model_->make_held_input(u, xa_.data(), t_k, hold_.data());
      RotorForces f;
      model_->forces(t_k, cvode_->state(), hold_.data(), f);
      const int before = static_cast<int>(f.contact[0]) + static_cast<int>(f.contact[1]);
      if (!cvode_->advance(t_next, hold_.data())) return plant::StepStatus::kSolverFailure;
      for (int c = 0; c < 4; ++c) {
        xa_.segment<4>(4 * c) =
            model_->amplifier_phi() * xa_.segment<4>(4 * c) + model_->amplifier_gamma() * u[c];
      }
      model_->forces(t_next, cvode_->state(), hold_.data(), f);
      const int after = static_cast<int>(f.contact[0]) + static_cast<int>(f.contact[1]);
      const long crossings = cvode_->root_events() - root_events_seen_;
      root_events_seen_ = cvode_->root_events();
      // Each bearing alternates closing and opening, so the closings among `crossings` are:
      if (crossings > 0)
        touchdowns_ += static_cast<std::uint32_t>(std::max(0L, (crossings + after - before) / 2));
    } else {
      Eigen::Matrix<double, 5, 1> ue;
      ue << u[0], u[1], u[2], u[3], 1.0;  // the last input carries gravity
      x_next_.noalias() = Ad_ * x_full_;
      x_next_.noalias() += Bd_ * ue;
      x_full_.swap(x_next_);
      split_full_state();
    }
    for (int c = 0; c < 4; ++c) hold_[c] = u[c];
    ++k_;
    return plant::StepStatus::kOk;
  }

  void truth(plant::Truth& out) const noexcept override {
    const double t = static_cast<double>(k_) * Ts_;
    out.time_s = t;
    RotorForces f;
    current_forces(f);
    out.displacement_sensor_m.size = 4;
    model_->sensor_displacement(state(), out.displacement_sensor_m.data());
    out.displacement_bearing_m.size = out.current_A.size = out.force_N.size = 4;
    for (int c = 0; c < 4; ++c) {
      out.displacement_bearing_m[c] = f.bearing_displacement_m[c];
      out.current_A[c] = f.current_A[c];
      out.force_N[c] = f.amb_force_N[c];
    }
    out.speed_rad_s = scenario_.speed.speed_rad_s(t);
    out.rotor_angle_rad = std::fmod(scenario_.speed.angle_rad(t), 2 * std::numbers::pi);
    out.contact = f.contact[0] || f.contact[1];
    out.touchdown_events = touchdowns_;
  }

  std::int64_t current_step() const noexcept override { return k_; }

 private:
  mutable char error_[320] = {0};
  const double* state() const noexcept { return cvode_ ? cvode_->state() : x_.data(); }

  /// Forces at the current sampling instant (the currents there are C_a x_a, whatever the command).
  void current_forces(RotorForces& f) const noexcept {
    Eigen::Matrix<double, RotorContinuousModel::kInputSize, 1> h;
    const double t = static_cast<double>(k_) * Ts_;
    model_->make_held_input(hold_.data(), xa_.data(), t, h.data());
    model_->forces(t, state(), h.data(), f);
  }

  /// Exact path: the 76 integrated states and the amplifier states from the 92-state vector.
  void split_full_state() noexcept {
    const int xa0 = models_->modal_states() + 4 * models_->sensor.states();
    const int n = model_->state_size();
    for (int i = 0; i < xa0; ++i) x_[i] = x_full_[i];
    for (int i = 0; i < 16; ++i) xa_[i] = x_full_[xa0 + i];
    for (int i = xa0; i < n; ++i) x_[i] = x_full_[i + 16];
  }

  RotorRigConfig rig_;
  RotorScenario scenario_;
  std::unique_ptr<RotorModels> models_;
  std::unique_ptr<RotorContinuousModel> model_;
  std::unique_ptr<plant::CvodeIntegrator> cvode_;
  MatrixXd Ad_, Bd_;
  VectorXd x_, x_full_, x_next_;
  int n_full_ = 0;
  Eigen::Matrix<double, 16, 1> xa_ = Eigen::Matrix<double, 16, 1>::Zero();
  Eigen::Matrix<double, RotorContinuousModel::kInputSize, 1> hold_ =
      Eigen::Matrix<double, RotorContinuousModel::kInputSize, 1>::Zero();
  plant::PlantInfo info_;
  double Ts_ = 1.0 / 12000.0;
  std::int64_t k_ = 0;
  std::uint32_t touchdowns_ = 0;
  long root_events_seen_ = 0;
  bool saturated_ = false;
};

}  // namespace

std::unique_ptr<plant::PlantBackend> make_rotor_backend(const RotorRigConfig& rig,
                                                        const RotorScenario& scenario) {
  return std::make_unique<RotorBackend>(rig, scenario);
}

}  // namespace amb::rotor
