#include "core/backend/beam_backend.hpp"

#include <algorithm>
#include <cmath>

namespace amb::plant {

BeamBackend::BeamBackend(BeamParameters params, BeamScenario scenario, CvodeOptions options)
    : model_(params, scenario.speed), scenario_(std::move(scenario)), options_(std::move(options)) {}

void BeamBackend::configure() {
  const BeamParameters& p = model_.parameters();
  if (std::abs(scenario_.initial_angle_rad) > p.rail_angle_rad) {
    throw ConfigError("plant.initial_angle_rad = " + config::format_number(scenario_.initial_angle_rad) +
                      ": must be within the rails, |theta| <= " + config::format_number(p.rail_angle_rad));
  }
  model_.set_initial_angle(scenario_.initial_angle_rad);
  ts_ = 1.0 / p.sample_rate_hz;
  noise_std_V_ = scenario_.sensor_noise_std_V >= 0.0 ? scenario_.sensor_noise_std_V : p.sensor_noise_std_V;
  info_ = describe_beam(p);
  if (options_.abs_tol_vector.size() == 0) {
    options_.abs_tol_vector.resize(4);
    options_.abs_tol_vector << 1e-10, 1e-8, 1e-8, 1e-8;
  }
  options_.max_step_s = ts_;
  integrator_ = std::make_unique<CvodeIntegrator>(model_, options_);
  reset();
}

void BeamBackend::reset() {
  Eigen::VectorXd x0(4);
  model_.initial_state(x0);
  integrator_->reset(0.0, x0);
  rng_.seed(scenario_.noise_seed);
  step_ = 0;
  touchdowns_ = 0;
  in_contact_ = std::abs(x0[0]) >= model_.parameters().rail_angle_rad;
  sample_sensor();
}

void BeamBackend::sample_sensor() noexcept {
  const double theta = integrator_->state()[0];
  double v = model_.parameters().sensor_gain_V_per_rad * theta;
  if (noise_std_V_ > 0.0) v += noise_std_V_ * noise_(rng_);
  // The rig's ADC range: sensor voltages beyond it clip and are flagged.
  const double range = model_.parameters().sensor_range_V;
  saturated_ = std::abs(v) > range;
  sensor_V_ = std::clamp(v, -range, range);
}

void BeamBackend::measure(Measurement& out) noexcept {
  const double t = integrator_->time();
  out.step = step_;
  out.time_s = t;
  out.sensor_V.size = 1;
  out.sensor_V[0] = sensor_V_;
  out.speed_rad_s = model_.speed().speed_rad_s(t);
  out.rotor_angle_rad = std::fmod(model_.speed().angle_rad(t), 2.0 * 3.14159265358979323846);
  out.saturated = saturated_;
  out.contact = in_contact_;
}

StepStatus BeamBackend::step(const ChannelVector& command_V) noexcept {
  // Untrusted numbers never reach the amplifier: NaN/Inf become 0, the rest is clipped to the range.
  double u = command_V.size > 0 ? command_V[0] : 0.0;
  if (!std::isfinite(u)) u = 0.0;
  const double lim = model_.parameters().command_limit_V;
  u = std::clamp(u, -lim, lim);
  const long roots_before = integrator_->root_events();
  const bool ok = integrator_->advance(static_cast<double>(step_ + 1) * ts_, &u);
  ++step_;
  const bool contact_now = std::abs(integrator_->state()[0]) >= model_.parameters().rail_angle_rad;
  // A touchdown is the start of a contact: seen at a sample, or a bounce that began and ended inside one.
  if ((contact_now && !in_contact_) || (!contact_now && !in_contact_ && integrator_->root_events() > roots_before + 1)) {
    ++touchdowns_;
  }
  in_contact_ = contact_now;
  sample_sensor();
  return ok ? StepStatus::kOk : StepStatus::kSolverFailure;
}

void BeamBackend::truth(Truth& out) const noexcept {
  const double* x = integrator_->state();
  const double t = integrator_->time();
  out.time_s = t;
  out.displacement_sensor_m.size = 1;
  out.displacement_sensor_m[0] = x[0];
  out.displacement_bearing_m.size = 1;
  out.displacement_bearing_m[0] = x[0];
  out.current_A.size = 2;
  out.current_A[0] = x[2];
  out.current_A[1] = x[3];
  out.force_N.size = 1;
  out.force_N[0] = model_.magnetic_torque(x[0], x[2], x[3]);
  out.speed_rad_s = model_.speed().speed_rad_s(t);
  out.rotor_angle_rad = std::fmod(model_.speed().angle_rad(t), 2.0 * 3.14159265358979323846);
  out.contact = in_contact_;
  out.touchdown_events = touchdowns_;
}

}  // namespace amb::plant
