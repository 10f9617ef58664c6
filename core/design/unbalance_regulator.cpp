#include "core/design/unbalance_regulator.hpp"

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/config/toml_reader.hpp"
#include "core/design/beam_design.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/regulator_equations.hpp"
#include "core/numerics/riccati.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/util/error.hpp"

namespace amb::control {
namespace {

using Eigen::MatrixXd;

[[noreturn]] void bad_option(const std::string& key, double value, const std::string& why) {
  throw ConfigError("controller.regulator." + key + " = " + config::format_number(value) + ": " + why);
}

/// The design_model state indices of one axis, in axis_design_model's order: [eta (m), eta' (m), delay of
/// the axis's NDE channel (g), delay of its DE channel (g)].
std::vector<int> axis_states(const rotor::RotorModels& models, int axis) {
  const int m = models.modes_kept, g = models.gain_delay_channel.states();
  std::vector<int> idx;
  for (int i = 0; i < 2 * m; ++i) idx.push_back(2 * m * axis + i);
  for (int c : rotor::kAxisChannels[static_cast<std::size_t>(axis)]) {
    for (int i = 0; i < g; ++i) idx.push_back(4 * m + g * c + i);
  }
  return idx;
}

}  // namespace

MatrixXd two_axis_gain(const rotor::RotorModels& models, const MatrixXd& K_axis) {
  const int n2 = models.modal_states() + 4 * models.gain_delay_channel.states();
  const auto x_states = axis_states(models, 0);
  if (K_axis.rows() != 2 || K_axis.cols() != static_cast<long>(x_states.size())) {
    throw ConfigError("TPF gain K is " + std::to_string(K_axis.rows()) + "x" + std::to_string(K_axis.cols()) +
                      ", the axis design model needs 2x" + std::to_string(x_states.size()));
  }
  MatrixXd K = MatrixXd::Zero(4, n2);
  for (int a = 0; a < 2; ++a) {
    const auto idx = axis_states(models, a);
    const auto& ch = rotor::kAxisChannels[static_cast<std::size_t>(a)];
    for (int r = 0; r < 2; ++r) {
      for (std::size_t j = 0; j < idx.size(); ++j) K(ch[static_cast<std::size_t>(r)], idx[j]) = K_axis(r, j);
    }
  }
  return K;
}

UnbalanceRegulatorResult design_output_regulator(const OutputRegulatorProblem& problem,
                                                 const UnbalanceRegulatorOptions& o) {
  problem.plant.validate();
  const long n0 = problem.plant.states(), m0 = problem.plant.inputs();
  if (problem.P.rows() != n0 || problem.S.rows() != problem.P.cols() ||
      problem.S.cols() != problem.S.rows() || problem.Ce.cols() != n0 || problem.De.cols() != m0 ||
      problem.K.rows() != m0 || problem.K.cols() != n0 || problem.plant.outputs() != m0) {
    throw std::invalid_argument("design_output_regulator: the problem's matrices do not agree in size");
  }
  if (o.loop_delay_steps < 1 || o.loop_delay_steps > 1000)
    bad_option("design_loop_delay_steps", o.loop_delay_steps, "must be in [1, 1000]");
  if (!(o.sample_time_s > 0.0)) bad_option("sample_time_s", o.sample_time_s, "must be > 0");
  if (!(o.process_noise > 0.0)) bad_option("process_noise", o.process_noise, "must be > 0");
  if (!(o.sensor_noise > 0.0)) bad_option("sensor_noise", o.sensor_noise, "must be > 0");
  if (!(o.exosystem_noise > 0.0)) bad_option("exosystem_noise", o.exosystem_noise, "must be > 0");
  if (!(o.integral_gain >= 0.0)) bad_option("integral_gain", o.integral_gain, "must be >= 0");
  if (!(o.disturbance_noise >= 0.0)) bad_option("disturbance_noise", o.disturbance_noise, "must be >= 0");
  if (!(o.on_at_s >= 0.0)) bad_option("on_at_s", o.on_at_s, "must be >= 0");
  if (!(o.ramp_s >= 0.0)) bad_option("ramp_s", o.ramp_s, "must be >= 0");

  UnbalanceRegulatorResult r;
  r.plant = problem.plant;
  r.P = problem.P;
  r.S = problem.S;
  r.Ce = problem.Ce;
  r.De = problem.De;
  const double W = o.design_speed_rad_s, Ts = o.sample_time_s;
  const int L = o.loop_delay_steps;
  const int n = r.plant.states(), m = r.plant.inputs(), p = r.plant.outputs(),
            s = static_cast<int>(r.S.rows());
  // With disturbance_noise > 0 the observer also carries a constant input disturbance d (gravity, m states)
  // as the TPF does: the observer's exosystem is then [w (4); d (m)], d' = 0, entering as B d.
  const int sd = o.disturbance_noise > 0.0 ? m : 0, sa = s + sd;
  // The augmented model [x; w; d] sampled with the zero-order hold.
  MatrixXd Aa = MatrixXd::Zero(n + sa, n + sa), Ba = MatrixXd::Zero(n + sa, m);
  Aa.topLeftCorner(n, n) = r.plant.A;
  Aa.block(0, n, n, s) = r.P;
  Aa.block(n, n, s, s) = r.S;
  if (sd > 0) Aa.block(0, n + s, n, sd) = r.plant.B;
  Ba.topRows(n) = r.plant.B;
  const auto dz = numerics::c2d_zoh(Aa, Ba, Ts);
  RegulatorDesign& d = r.design;
  d.Phi = dz.Ad.topLeftCorner(n, n);
  d.Pd = dz.Ad.topRightCorner(n, sa);
  d.Sd = dz.Ad.bottomRightCorner(sa, sa);
  d.Gamma = dz.Bd.topRows(n);
  d.C = r.plant.C;
  const MatrixXd Pd_w = d.Pd.leftCols(s), Sd_w = d.Sd.topLeftCorner(s, s);
  const auto sol =
      numerics::solve_regulator_equations(d.Phi, d.Gamma, Pd_w, Sd_w, r.Ce, r.De, MatrixXd::Zero(m, s));
  d.Pi = sol.Pi;
  d.Gam = sol.Gam;
  r.residual = sol.residual;
  r.conditioning = sol.conditioning;
  d.CPi = MatrixXd::Zero(p, sa);
  d.CPi.leftCols(s) = d.C * d.Pi;

  // The stabilizing part and the regulator's term, (4.17b).
  const MatrixXd& K = problem.K;
  MatrixXd SdL = MatrixXd::Identity(s, s), PhiaL = MatrixXd::Identity(n + sa, n + sa);
  for (int i = 0; i < L; ++i) {
    SdL = Sd_w * SdL;
    PhiaL = dz.Ad * PhiaL;
  }
  const MatrixXd PhiL = PhiaL.topLeftCorner(n, n);  // = e^{A L Ts}
  d.Kx = K * PhiL;
  d.Kw0 = MatrixXd::Zero(m, sa);
  d.Kw = MatrixXd::Zero(m, sa);
  if (o.predictor == TpfOptions::Predictor::kFull) {
    // The state predicted over the loop delay, the exosystem's push over it included.
    d.Kw0 = K * PhiaL.topRightCorner(n, sa);
    d.Kw.leftCols(s) = (d.Gam - K * d.Pi) * SdL;
    d.Kb = MatrixXd::Zero(m, L * m);
    MatrixXd PhiPowGamma = d.Gamma;
    for (int j = L - 1; j >= 0; --j) {
      d.Kb.middleCols(j * m, m) = K * PhiPowGamma;
      PhiPowGamma = d.Phi * PhiPowGamma;
    }
  } else {
    d.Kw.leftCols(s) = d.Gam * SdL - d.Kx * d.Pi;
  }
  // The command cancels the input disturbance where it acts.
  if (sd > 0) d.Kw0.rightCols(sd) -= MatrixXd::Identity(m, sd);

  // The augmented observer: Kalman filter of [x; w; d] with noise entering with the inputs and random walks
  // on the exosystem.
  MatrixXd G = MatrixXd::Zero(n + sa, m + sa), Ca = MatrixXd::Zero(p, n + sa);
  G.topLeftCorner(n, m) = d.Gamma;
  G.bottomRightCorner(sa, sa).setIdentity();
  Ca.leftCols(n) = d.C;
  MatrixXd Qn = MatrixXd::Zero(m + sa, m + sa);
  Qn.diagonal().head(m).setConstant(o.process_noise);
  Qn.diagonal().segment(m, s).setConstant(o.exosystem_noise);
  if (sd > 0) Qn.diagonal().tail(sd).setConstant(o.disturbance_noise);
  const MatrixXd Rn = MatrixXd::Identity(p, p) * o.sensor_noise;
  d.M = numerics::dkalman(dz.Ad, G, Ca, Qn, Rn).M;
  const MatrixXd err = dz.Ad * (MatrixXd::Identity(n + sa, n + sa) - d.M * Ca);
  r.observer_spectral_radius = err.eigenvalues().cwiseAbs().maxCoeff();

  d.ki = o.integral_gain;
  d.Ts = Ts;
  d.L = L;
  if (o.notch_hz > 0.0) d.notch = notch_biquad(o.notch_hz, o.notch_quality, Ts);
  d.on_step = std::llround(o.on_at_s / Ts);
  d.ramp_steps = std::llround(o.ramp_s / Ts);
  d.target = o.target;
  d.design_speed_rad_s = W;
  return r;
}

OutputRegulatorProblem unbalance_regulator_problem(const rotor::RotorModels& models, const MatrixXd& K_axis,
                                                   const UnbalanceRegulatorOptions& o) {
  const double max_speed = models.rig.max_speed_rpm * 2.0 * std::numbers::pi / 60.0;
  if (!(o.design_speed_rad_s > 0.0 && o.design_speed_rad_s <= max_speed)) {
    bad_option("design_speed_rpm", o.design_speed_rad_s * 60.0 / (2.0 * std::numbers::pi),
               "must be in (0, the rig file's max_speed_rpm = " +
                   config::format_number(models.rig.max_speed_rpm) + "]");
  }
  const double W = o.design_speed_rad_s;
  OutputRegulatorProblem q;
  q.plant = rotor::design_model(models, W);
  const int n = q.plant.states(), m = q.plant.inputs(), p = q.plant.outputs(), s = 4;
  // (5.9), two planes: [w_x1, w_y1, w_x2, w_y2].
  q.S = MatrixXd::Zero(s, s);
  for (int j = 0; j < 2; ++j) {
    q.S(2 * j, 2 * j + 1) = -W;
    q.S(2 * j + 1, 2 * j) = W;
  }
  q.P = MatrixXd::Zero(n, s);
  q.P.topRows(models.modal_states()) = models.B_bearing;  // forces at NDEX, NDEY, DEX, DEY
  // The regulated output.
  if (o.target == RegulatorTarget::kDisplacement) {
    q.Ce = q.plant.C;
    q.De = MatrixXd::Zero(p, m);
  } else if (o.target == RegulatorTarget::kForce) {
    q.Ce = MatrixXd::Zero(m, n);
    q.Ce.leftCols(models.modal_states()) = models.k_x.asDiagonal() * models.C_bearing;
    q.De = (models.k_i * models.rig.amplifier.dc_gain_A_V).asDiagonal();
  } else {
    // The control voltage itself (autobalancing as section 6.1 regulates it): e = u(t - tau).
    q.Ce = MatrixXd::Zero(m, n);
    q.De = MatrixXd::Identity(m, m);
  }
  q.K = two_axis_gain(models, K_axis);
  return q;
}

UnbalanceRegulatorResult design_unbalance_regulator(const rotor::RotorModels& models, const MatrixXd& K_axis,
                                                    const UnbalanceRegulatorOptions& o) {
  return design_output_regulator(unbalance_regulator_problem(models, K_axis, o), o);
}

OutputRegulatorProblem beam_regulator_problem(const plant::BeamParameters& beam,
                                              const UnbalanceRegulatorOptions& o) {
  const double max_speed = beam.motor_max_speed_rpm * 2.0 * std::numbers::pi / 60.0;
  if (!(o.design_speed_rad_s > 0.0 && o.design_speed_rad_s <= max_speed)) {
    bad_option("design_speed_rpm", o.design_speed_rad_s * 60.0 / (2.0 * std::numbers::pi),
               "must be in (0, the rig file's motor.max_speed_rpm = " +
                   config::format_number(beam.motor_max_speed_rpm) + "]");
  }
  if (o.target != RegulatorTarget::kDisplacement) {
    throw ConfigError(std::string("controller.regulator.target = \"") + to_string(o.target) +
                      "\": the beam regulates its tilt angle");
  }
  const double W = o.design_speed_rad_s;
  OutputRegulatorProblem q;
  q.plant = beam_design_plant(beam);
  const plant::BeamLinearModel lin = plant::BeamModel(beam, plant::SpeedProfile()).linearized();
  q.S = MatrixXd::Zero(2, 2);
  q.S(0, 1) = -W;
  q.S(1, 0) = W;
  q.P = lin.P;  // the unbalance torque (N m) as w_1
  q.Ce = q.plant.C;
  q.De = MatrixXd::Zero(1, 1);
  const auto dz = numerics::c2d_zoh(q.plant.A, q.plant.B, o.sample_time_s);
  const Eigen::Vector2d state_weight(1.0 / (1e-3 * 1e-3), 1.0 / (0.1 * 0.1));
  q.K = -numerics::dlqr(dz.Ad, dz.Bd, state_weight.asDiagonal().toDenseMatrix(),
                        MatrixXd::Constant(1, 1, 1.0 / (0.3 * 0.3)))
             .K;
  return q;
}

UnbalanceRegulatorResult design_beam_regulator(const plant::BeamParameters& beam,
                                               const UnbalanceRegulatorOptions& o) {
  return design_output_regulator(beam_regulator_problem(beam, o), o);
}

void write_regulator_design(const std::string& path, const UnbalanceRegulatorResult& r) {
  const RegulatorDesign& d = r.design;
  numerics::MatWriter w(path);
  w.put("Phi", d.Phi);
  w.put("Gamma", d.Gamma);
  w.put("Pd", d.Pd);
  w.put("Sd", d.Sd);
  w.put("C", d.C);
  w.put("M", d.M);
  w.put("Kx", d.Kx);
  w.put("Kw0", d.Kw0);
  w.put("Kw", d.Kw);
  w.put("Kb", d.Kb.size() > 0 ? d.Kb : MatrixXd::Zero(0, 0));
  w.put("Pi", d.Pi);
  w.put("Gam", d.Gam);
  w.put("Ce", r.Ce);
  w.put("De", r.De);
  w.put("A", r.plant.A);
  w.put("B", r.plant.B);
  w.put("P", r.P);
  w.put("S", r.S);
  w.put("Ts", d.Ts);
  w.put("L", static_cast<double>(d.L));
  w.put("ki", d.ki);
  w.put("design_speed_rad_s", d.design_speed_rad_s);
  w.put("residual", r.residual);
  w.put("conditioning", r.conditioning);
  w.put("observer_spectral_radius", r.observer_spectral_radius);
  w.put_string("target", to_string(d.target));
  w.close();
}

}  // namespace amb::control
