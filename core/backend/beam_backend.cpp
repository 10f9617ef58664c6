#include "core/backend/beam_backend.hpp"

#include <algorithm>
#include <cmath>

namespace amb::plant {
namespace {

/// The rig's CVODE options: per-state absolute tolerances unless given, at most one step per sample.
CvodeOptions beam_options(CvodeOptions o, double ts) {
  if (o.abs_tol_vector.size() == 0) {
    o.abs_tol_vector = (Eigen::VectorXd(4) << 1e-10, 1e-8, 1e-8, 1e-8).finished();
  }
  o.max_step_s = ts;
  return o;
}

}  // namespace

BeamPlantModel::BeamPlantModel(BeamParameters params, BeamScenario scenario, CvodeOptions options)
    : ode_(params, scenario.speed, scenario.initial_angle_rad),
      scenario_(std::move(scenario)),
      options_(beam_options(std::move(options), 1.0 / params.sample_rate_hz)),
      info_(describe_beam(params)),
      noise_std_V_(scenario_.sensor_noise_std_V >= 0.0 ? scenario_.sensor_noise_std_V
                                                       : params.sensor_noise_std_V),
      ts_(1.0 / params.sample_rate_hz) {
  if (std::abs(scenario_.initial_angle_rad) > params.rail_angle_rad) {
    throw ConfigError(
        "plant.initial_angle_rad = " + config::format_number(scenario_.initial_angle_rad) +
        ": must be within the rails, |theta| <= " + config::format_number(params.rail_angle_rad));
  }
}

BeamPlantState BeamPlantModel::make_state() const {
  return BeamPlantState(std::make_unique<CvodeIntegrator>(ode_, options_));
}

void BeamPlantModel::reset(BeamPlantState& s) const {
  Eigen::VectorXd x0(4);
  ode_.initial_state(x0);
  s.integrator_->reset(0.0, x0);
  s.rng_.seed(scenario_.noise_seed);
  s.noise_.reset();  // a normal distribution caches its second draw: reset() restarts the sequence too
  s.step_ = 0;
  s.touchdowns_ = 0;
  s.drive_ = DriveState{};
  s.in_contact_ = std::abs(x0[0]) >= ode_.parameters().rail_angle_rad;
  sample_sensor(s);
}

void BeamPlantModel::sample_sensor(BeamPlantState& s) const noexcept {
  const double theta = s.integrator_->state()[0];
  double v = ode_.parameters().sensor_gain_V_per_rad * theta;
  if (noise_std_V_ > 0.0) v += noise_std_V_ * s.noise_(s.rng_);
  // The rig's ADC range: sensor voltages beyond it clip and are flagged.
  const double range = ode_.parameters().sensor_range_V;
  s.saturated_ = std::abs(v) > range;
  s.sensor_V_ = std::clamp(v, -range, range);
}

void BeamPlantModel::measure(const BeamPlantState& s, Measurement& out) const noexcept {
  const double t = s.integrator_->time();
  out.step = s.step_;
  out.time_s = t;
  out.sensor_V.size = 1;
  out.sensor_V[0] = s.sensor_V_;
  const DriveState& d = s.drive_;
  out.speed_rad_s = ode_.speed().speed_rad_s(t, d.spin_down_t0_s, d.spin_down_rate_rad_s2);
  out.rotor_angle_rad = std::fmod(ode_.speed().angle_rad(t, d.spin_down_t0_s, d.spin_down_rate_rad_s2),
                                  2.0 * 3.14159265358979323846);
  out.saturated = s.saturated_;
  out.contact = s.in_contact_;
}

StepStatus BeamPlantModel::step(BeamPlantState& s, const ChannelVector& command_V) const noexcept {
  // Untrusted numbers never reach the amplifier: NaN/Inf become 0, the rest is clipped to the range.
  double u = command_V.size > 0 ? command_V[0] : 0.0;
  if (!std::isfinite(u)) u = 0.0;
  const double lim = ode_.parameters().command_limit_V;
  u = std::clamp(u, -lim, lim);
  CvodeIntegrator& integrator = *s.integrator_;
  const long roots_before = integrator.root_events();
  const DriveState& d = s.drive_;
  const double held[BeamModel::kInputSize] = {u, d.spin_down_t0_s, d.spin_down_rate_rad_s2,
                                              d.amplifiers_off_t0_s};
  const bool ok = integrator.advance(static_cast<double>(s.step_ + 1) * ts_, held);
  ++s.step_;
  const bool contact_now = std::abs(integrator.state()[0]) >= ode_.parameters().rail_angle_rad;
  // A touchdown is the start of a contact: seen at a sample, or a bounce that began and ended inside one.
  if ((contact_now && !s.in_contact_) ||
      (!contact_now && !s.in_contact_ && integrator.root_events() > roots_before + 1)) {
    ++s.touchdowns_;
  }
  s.in_contact_ = contact_now;
  sample_sensor(s);
  return ok ? StepStatus::kOk : StepStatus::kSolverFailure;
}

void BeamPlantModel::truth(const BeamPlantState& s, Truth& out) const noexcept {
  const double* x = s.integrator_->state();
  const double t = s.integrator_->time();
  out.time_s = t;
  out.displacement_sensor_m.size = 1;
  out.displacement_sensor_m[0] = x[0];
  out.displacement_bearing_m.size = 1;
  out.displacement_bearing_m[0] = x[0];
  out.current_A.size = 2;
  out.current_A[0] = x[2];
  out.current_A[1] = x[3];
  out.force_N.size = 1;
  out.force_N[0] = ode_.magnetic_torque(x[0], x[2], x[3]);
  const DriveState& d = s.drive_;
  out.speed_rad_s = ode_.speed().speed_rad_s(t, d.spin_down_t0_s, d.spin_down_rate_rad_s2);
  out.rotor_angle_rad = std::fmod(ode_.speed().angle_rad(t, d.spin_down_t0_s, d.spin_down_rate_rad_s2),
                                  2.0 * 3.14159265358979323846);
  out.contact = s.in_contact_;
  out.touchdown_events = s.touchdowns_;
  out.contact_force_N = std::abs(ode_.contact_torque(x[0], x[1]));
}

void BeamPlantModel::spin_down(BeamPlantState& s, double rate_rad_s2) const noexcept {
  if (std::isfinite(s.drive_.spin_down_t0_s)) return;  // braking already
  s.drive_.spin_down_t0_s = s.integrator_->time();
  s.drive_.spin_down_rate_rad_s2 = rate_rad_s2;
}

void BeamPlantModel::amplifiers_off(BeamPlantState& s, double ramp_s) const noexcept {
  if (std::isfinite(s.drive_.amplifiers_off_t0_s)) return;
  s.drive_.amplifiers_off_t0_s = s.integrator_->time();
  s.drive_.amplifiers_off_ramp_s = ramp_s;
}

BeamBackend::BeamBackend(BeamParameters params, BeamScenario scenario, CvodeOptions options)
    : SimulatedBackend([params, scenario = std::move(scenario), options = std::move(options)] {
        return std::make_shared<const BeamPlantModel>(params, scenario, options);
      }) {}

BeamBackend::BeamBackend(std::shared_ptr<const BeamPlantModel> model) : SimulatedBackend(std::move(model)) {}

}  // namespace amb::plant
