#include "core/rotor/rotor_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>

#include "core/config/toml_reader.hpp"
#include "core/numerics/discretize.hpp"
#include "core/util/error.hpp"

namespace amb::rotor {
namespace {

using Eigen::Map;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using MaxVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4 * 20, 1>;  // modal scratch on the stack

constexpr double kFrictionRegularisation_m_s = 1e-3;  // tanh width of the Coulomb friction law

}  // namespace

RotorContinuousModel::RotorContinuousModel(const RotorModels& m, const RotorScenario& s)
    : models_(m), scenario_(s), touchdown_(s.touchdown) {
  const numerics::StateSpace full = full_model(m, 0.0);
  nm_ = m.modal_states();
  if (nm_ > MaxVec::MaxRowsAtCompileTime) {
    throw ConfigError("rotor.calibration.modes_kept = " + std::to_string(m.modes_kept) +
                      ": at most 20 supported");
  }
  na_ = m.amplifier.states();
  if (na_ != 4) throw std::invalid_argument("RotorContinuousModel: the amplifier model must have 4 states");
  xa0_ = nm_ + 4 * m.sensor.states();
  n_ = full.states() - 4 * na_;
  // Keep every state but the amplifiers'; the AMB coupling is added back by the force law.
  std::vector<int> keep;
  for (int i = 0; i < full.states(); ++i) {
    if (i < xa0_ || i >= xa0_ + 4 * na_) keep.push_back(i);
  }
  A_base_ = MatrixXd::Zero(n_, n_);
  C_y_ = MatrixXd::Zero(4, n_);
  for (int r = 0; r < n_; ++r) {
    for (int c = 0; c < n_; ++c) A_base_(r, c) = full.A(keep[r], keep[c]);
  }
  for (int c = 0; c < n_; ++c) C_y_.col(c) = full.C.col(keep[c]);
  A_base_.topLeftCorner(nm_, nm_) = m.A_m0;
  // One amplifier in modal form (its poles are distinct) and its exact ZOH step.
  const Eigen::Matrix4d Aa = m.amplifier.A;
  const Eigen::Vector4d Ba = m.amplifier.B;
  Eigen::EigenSolver<Eigen::Matrix4d> es(Aa);
  amp_V_ = es.eigenvectors();
  amp_Vinv_ = amp_V_.inverse();
  amp_lambda_ = es.eigenvalues();
  amp_CV_ = (m.amplifier.C.cast<std::complex<double>>() * amp_V_).transpose();
  amp_xss_ = -Aa.partialPivLu().solve(Ba);
  const numerics::Discretized d = numerics::c2d_zoh(m.amplifier.A, m.amplifier.B, 1.0 / m.rig.sample_rate_hz);
  amp_phi_ = d.Ad;
  amp_gamma_ = d.Bd;
  C_b_ = m.C_bearing;
  C_s_ = m.C_sensor;
  B_b_ = m.B_bearing;
  g_modal_ = m.gravity_modal * s.gravity_m_s2;

  B_unb_ = MatrixXd::Zero(nm_, 2 * static_cast<int>(s.unbalance.size()));
  for (std::size_t j = 0; j < s.unbalance.size(); ++j) {
    int node = -1;
    for (int k = 0; k < m.fe.nodes(); ++k) {
      if (std::abs(m.fe.node_z_m[k] - s.unbalance[j].z_m) <= 1e-6) node = k;
    }
    if (node < 0) {
      throw ConfigError("plant.unbalance[" + std::to_string(j) +
                        "].z_m = " + config::format_number(s.unbalance[j].z_m) +
                        ": must coincide with one of rotor.stations_z_m");
    }
    B_unb_.middleCols(2 * j, 2) = m.force_input_at(node);
  }
  B_exc_ = MatrixXd::Zero(nm_, static_cast<int>(s.exciter_forces.size()));
  for (std::size_t j = 0; j < s.exciter_forces.size(); ++j) {
    const auto& f = s.exciter_forces[j];
    int e = -1;
    for (std::size_t k = 0; k < m.rig.exciters.size(); ++k) {
      if (m.rig.exciters[k].name == f.exciter) e = static_cast<int>(k);
    }
    if (e < 0) {
      throw ConfigError("plant.exciter_force[" + std::to_string(j) + "].exciter = \"" + f.exciter +
                        "\": the rig has no exciter of that name");
    }
    B_exc_.col(j) = m.B_exciter.col(2 * e + (f.axis == "y" ? 1 : 0));
  }
  for (int c = 0; c < 4; ++c) {
    const AmbParams& b = m.rig.bearings[c / 2];
    gap_[c] = b.effective_gap_m();
    bias_[c] = b.bias_current_A;
    // (3.3) with f = kappa [(Ib + i)^2 / (g - x)^2 - (Ib - i)^2 / (g + x)^2]: df/di = 4 kappa Ib / g^2 = k_i.
    kappa_[c] = b.current_gain_N_A * gap_[c] * gap_[c] / (4.0 * b.bias_current_A);
  }
  current_limit_A_ = m.rig.amplifier.coil_current_limit_A;
  build_sparse_pattern();
}

bool RotorContinuousModel::is_linear() const {
  return scenario_.force_law == ForceLaw::kLinear && !touchdown_;
}

void RotorContinuousModel::initial_state(Eigen::Ref<VectorXd> x0) const {
  x0.setZero();
  // Minimum-norm modal displacement that puts the bearing planes at the requested positions.
  const int m = models_.modes_kept;
  for (int p = 0; p < 2; ++p) {
    Eigen::Matrix<double, 2, Eigen::Dynamic> C(2, m);
    C.row(0) = C_b_.row(p).segment(2 * m * p, m);
    C.row(1) = C_b_.row(2 + p).segment(2 * m * p, m);
    const Eigen::Vector2d target = p == 0
                                       ? Eigen::Vector2d(scenario_.initial_nde_x_m, scenario_.initial_de_x_m)
                                       : Eigen::Vector2d(scenario_.initial_nde_y_m, scenario_.initial_de_y_m);
    x0.segment(2 * m * p, m) = C.transpose() * (C * C.transpose()).ldlt().solve(target);
  }
}

double RotorContinuousModel::amb_force(int c, double x, double i, double* dfdx, double* dfdi) const noexcept {
  if (scenario_.force_law == ForceLaw::kLinear) {
    *dfdx = models_.k_x[c];
    *dfdi = models_.k_i[c];
    return models_.k_x[c] * x + models_.k_i[c] * i;
  }
  // Nonlinear law (3.3): each coil carries Ib +- i, clamped to [0, limit] (amplifiers cannot reverse).
  const double g = gap_[c], k = kappa_[c];
  const double I1u = bias_[c] + i, I2u = bias_[c] - i;
  const double I1 = std::clamp(I1u, 0.0, current_limit_A_), I2 = std::clamp(I2u, 0.0, current_limit_A_);
  const double d1 = I1 == I1u ? 1.0 : 0.0, d2 = I2 == I2u ? 1.0 : 0.0;
  const double a = g - x, b = g + x;
  *dfdx = 2.0 * k * (I1 * I1 / (a * a * a) + I2 * I2 / (b * b * b));
  *dfdi = 2.0 * k * (d1 * I1 / (a * a) + d2 * I2 / (b * b));
  return k * (I1 * I1 / (a * a) - I2 * I2 / (b * b));
}

void RotorContinuousModel::make_held_input(const double* u, const double* x_a, double t_k,
                                           const plant::DriveState& drive, double* hold) const noexcept {
  for (int c = 0; c < 4; ++c) {
    hold[c] = u[c];
    const Eigen::Vector4d d = Map<const Eigen::Vector4d>(x_a + 4 * c) - amp_xss_ * u[c];
    const Eigen::Vector4cd q = amp_Vinv_ * d.cast<std::complex<double>>();
    for (int k = 0; k < 4; ++k) {
      const std::complex<double> a = amp_CV_[k] * q[k];
      hold[4 + 8 * c + 2 * k] = a.real();
      hold[4 + 8 * c + 2 * k + 1] = a.imag();
    }
  }
  hold[kTk] = t_k;
  hold_drive(drive, hold);
}

void RotorContinuousModel::hold_drive(const plant::DriveState& d, double* hold) noexcept {
  hold[kSpinDownT0] = d.spin_down_t0_s;
  hold[kSpinDownRate] = d.spin_down_rate_rad_s2;
  hold[kAmpsOffT0] = d.amplifiers_off_t0_s;
  hold[kAmpsOffRamp] = d.amplifiers_off_ramp_s;
}

double RotorContinuousModel::speed_rad_s(double t, const double* u) const noexcept {
  return scenario_.speed.speed_rad_s(t, u[kSpinDownT0], u[kSpinDownRate]);
}

double RotorContinuousModel::angle_rad(double t, const double* u) const noexcept {
  return scenario_.speed.angle_rad(t, u[kSpinDownT0], u[kSpinDownRate]);
}

double RotorContinuousModel::amplifier_gain(double t, const double* u) noexcept {
  if (!(t > u[kAmpsOffT0])) return 1.0;
  const double ramp = u[kAmpsOffRamp];
  return ramp > 0.0 ? std::max(0.0, 1.0 - (t - u[kAmpsOffT0]) / ramp) : 0.0;
}

void RotorContinuousModel::currents(double t, const double* u, double* i_A) const noexcept {
  const double tau = std::max(0.0, t - u[kTk]);
  std::complex<double> e[4];
  for (int k = 0; k < 4; ++k) e[k] = std::exp(amp_lambda_[k] * tau);
  const double dc = models_.amplifier.C.row(0).dot(amp_xss_);
  for (int c = 0; c < 4; ++c) {
    double transient = 0.0;
    for (int k = 0; k < 4; ++k) {
      const std::complex<double> a(u[4 + 8 * c + 2 * k], u[4 + 8 * c + 2 * k + 1]);
      transient += (a * e[k]).real();
    }
    i_A[c] = dc * u[c] + transient;
  }
}

void RotorContinuousModel::forces(double t, const double* x, const double* u,
                                  RotorForces& out) const noexcept {
  const Map<const VectorXd> xm(x, nm_);
  out.bearing_displacement_m.noalias() = C_b_ * xm;
  currents(t, u, out.current_A.data());
  const int m = models_.modes_kept;
  // Amplifiers switched off: the bearing forces (bias included) fall to zero over the off ramp.
  const double gain = amplifier_gain(t, u);
  for (int c = 0; c < 4; ++c) {
    double dx = 0.0, di = 0.0;
    out.amb_force_N[c] = gain * amb_force(c, out.bearing_displacement_m[c], out.current_A[c], &dx, &di);
    out.current_A[c] *= gain;
  }
  out.contact_force_N.setZero();
  out.contact[0] = out.contact[1] = false;
  if (!touchdown_) return;
  const TouchdownParams& td = models_.rig.touchdown;
  const double speed = speed_rad_s(t, u);
  for (int b = 0; b < 2; ++b) {
    const double px = out.bearing_displacement_m[2 * b], py = out.bearing_displacement_m[2 * b + 1];
    const double r = std::hypot(px, py);
    const double pen = r - td.clearance_m;
    if (pen <= 0.0) continue;
    out.contact[b] = true;
    // Velocities at the bearing plane: the same mode-shape rows applied to the modal velocities.
    const double vx = C_b_.row(2 * b).segment(0, m).dot(xm.segment(m, m));
    const double vy = C_b_.row(2 * b + 1).segment(2 * m, m).dot(xm.segment(3 * m, m));
    const double er_x = px / r, er_y = py / r;
    const double rdot = vx * er_x + vy * er_y;
    const double fn = std::max(0.0, td.stiffness_N_m * pen + td.damping_N_s_m * rdot);
    // Sliding velocity of the rotor surface over the race along e_t = (-y, x) / r: spin plus whirl.
    const double vt = speed * td.sleeve_radius_m + (px * vy - py * vx) / r;
    const double ft = td.friction_coefficient * fn * std::tanh(vt / kFrictionRegularisation_m_s);
    out.contact_force_N[2 * b] = -fn * er_x + ft * er_y;
    out.contact_force_N[2 * b + 1] = -fn * er_y - ft * er_x;
  }
}

bool RotorContinuousModel::derivatives(double t, const double* x, const double* u,
                                       double* xdot) const noexcept {
  plant::DomainViolation ignored;
  return derivatives_or_violation(t, x, u, xdot, ignored);
}

bool RotorContinuousModel::derivatives_or_violation(double t, const double* x, const double* u, double* xdot,
                                                    plant::DomainViolation& why) const noexcept {
  const Map<const VectorXd> xv(x, n_);
  Map<VectorXd> xd(xdot, n_);
  xd.noalias() = A_base_ * xv;
  RotorForces f;
  forces(t, x, u, f);
  if (scenario_.force_law == ForceLaw::kNonlinear) {
    for (int c = 0; c < 4; ++c) {
      if (!(std::abs(f.bearing_displacement_m[c]) < 0.98 * gap_[c])) {  // outside the air gap
        why = {c, f.bearing_displacement_m[c], gap_[c]};
        return false;
      }
    }
  }
  const Eigen::Vector4d F = f.amb_force_N + f.contact_force_N;
  auto xdm = xd.head(nm_);
  xdm.noalias() += B_b_ * F;
  xdm += g_modal_;
  const double W = speed_rad_s(t, u);
  if (scenario_.gyroscopics && W != 0.0) xdm.noalias() += W * (models_.G_m * xv.head(nm_));
  for (std::size_t j = 0; j < scenario_.unbalance.size(); ++j) {
    double f[2];
    unbalance_force(j, t, u, f);
    xdm += f[0] * B_unb_.col(2 * static_cast<long>(j)) + f[1] * B_unb_.col(2 * static_cast<long>(j) + 1);
  }
  for (std::size_t j = 0; j < scenario_.exciter_forces.size(); ++j) {
    const auto& e = scenario_.exciter_forces[j];
    const double fe =
        e.offset_N + e.amplitude_N * std::sin(2 * std::numbers::pi * e.frequency_hz * t + e.phase_rad);
    xdm += fe * B_exc_.col(j);
  }
  return xd.allFinite();
}

void RotorContinuousModel::unbalance_force(std::size_t plane, double t, const double* u,
                                           double* f_N) const noexcept {
  // (5.8) generalised to a varying speed: F = U (W^2 [cos; sin] + W' [sin; -cos]) of the rotor angle.
  const double h = 1e-4;
  const double W = speed_rad_s(t, u);
  const double Wdot =
      (speed_rad_s(t + h, u) - speed_rad_s(std::max(0.0, t - h), u)) / (t + h - std::max(0.0, t - h));
  const auto& ub = scenario_.unbalance[plane];
  const double ph = angle_rad(t, u) + ub.phase_rad, c = std::cos(ph), s = std::sin(ph);
  f_N[0] = ub.unbalance_kg_m * (W * W * c + Wdot * s);
  f_N[1] = ub.unbalance_kg_m * (W * W * s - Wdot * c);
}

void RotorContinuousModel::roots(double /*t*/, const double* x, double* g) const noexcept {
  const Map<const VectorXd> xm(x, nm_);
  const double c2 = models_.rig.touchdown.clearance_m * models_.rig.touchdown.clearance_m;
  for (int b = 0; b < 2; ++b) {
    const double px = C_b_.row(2 * b).dot(xm), py = C_b_.row(2 * b + 1).dot(xm);
    g[b] = px * px + py * py - c2;
  }
}

void RotorContinuousModel::modal_jacobian(double t, const double* x, const double* u,
                                          ModalBlock& Jm) const noexcept {
  // The modal rows and columns are the only part of df/dx that depends on (t, x, u): the gyroscopic
  // matrix at the speed, the AMB negative stiffness of the force law at the bearing displacement and the
  // contact stiffness. The electronics (sensor and filter chains) are linear, in A_base_.
  Jm = A_base_.topLeftCorner(nm_, nm_);
  const Map<const VectorXd> xm(x, nm_);
  const double W = speed_rad_s(t, u);
  if (scenario_.gyroscopics && W != 0.0) Jm += W * models_.G_m;
  double i_A[4];
  currents(t, u, i_A);  // the currents do not depend on the integrated states
  const double gain = amplifier_gain(t, u);
  for (int c = 0; c < 4; ++c) {
    const double xb = C_b_.row(c).dot(xm);
    double dfdx = 0.0, dfdi = 0.0;
    amb_force(c, xb, i_A[c], &dfdx, &dfdi);
    dfdx *= gain;
    for (int i = 0; i < nm_; ++i) {
      const double bi = B_b_(i, c);
      if (bi == 0.0) continue;
      for (int j = 0; j < nm_; ++j) Jm(i, j) += bi * dfdx * C_b_(c, j);
    }
  }
  if (touchdown_) {
    const double k = models_.rig.touchdown.stiffness_N_m, cl = models_.rig.touchdown.clearance_m;
    for (int b = 0; b < 2; ++b) {
      const double px = C_b_.row(2 * b).dot(xm), py = C_b_.row(2 * b + 1).dot(xm);
      const double r = std::hypot(px, py);
      if (r <= cl) continue;
      const double e[2] = {px / r, py / r};
      for (int p = 0; p < 2; ++p) {
        for (int q = 0; q < 2; ++q) {
          const double kpq = -k * e[p] * e[q];
          for (int i = 0; i < nm_; ++i) {
            const double bi = B_b_(i, 2 * b + p) * kpq;
            if (bi == 0.0) continue;
            for (int j = 0; j < nm_; ++j) Jm(i, j) += bi * C_b_(2 * b + q, j);
          }
        }
      }
    }
  }
}

bool RotorContinuousModel::jacobian(double t, const double* x, const double* u, double* J) const noexcept {
  Map<MatrixXd> Jm(J, n_, n_);
  Jm = A_base_;
  ModalBlock block(nm_, nm_);
  modal_jacobian(t, x, u, block);
  Jm.topLeftCorner(nm_, nm_) = block;
  return true;
}

bool RotorContinuousModel::jacobian_pattern(std::vector<int>& col_ptr, std::vector<int>& row_index) const {
  col_ptr = col_ptr_;
  row_index = row_index_;
  return true;
}

bool RotorContinuousModel::jacobian_sparse(double t, const double* x, const double* u,
                                           double* values) const noexcept {
  std::memcpy(values, base_values_.data(), sizeof(double) * base_values_.size());
  ModalBlock block(nm_, nm_);
  modal_jacobian(t, x, u, block);
  for (int j = 0; j < nm_; ++j) {
    for (int i = 0; i < nm_; ++i) values[modal_index_[static_cast<std::size_t>(i + nm_ * j)]] = block(i, j);
  }
  return true;
}

void RotorContinuousModel::build_sparse_pattern() {
  // The entries that can be nonzero: A_base_'s, the whole modal block (gyroscopics, AMB and contact
  // stiffness fill it at some state) and the diagonal (CVODE adds the identity in place).
  col_ptr_.assign(static_cast<std::size_t>(n_) + 1, 0);
  row_index_.clear();
  base_values_.clear();
  modal_index_.assign(static_cast<std::size_t>(nm_) * nm_, 0);
  for (int j = 0; j < n_; ++j) {
    for (int i = 0; i < n_; ++i) {
      const bool modal = i < nm_ && j < nm_;
      if (!(modal || i == j || A_base_(i, j) != 0.0)) continue;
      if (modal) modal_index_[static_cast<std::size_t>(i + nm_ * j)] = static_cast<int>(row_index_.size());
      row_index_.push_back(i);
      base_values_.push_back(A_base_(i, j));
    }
    col_ptr_[static_cast<std::size_t>(j) + 1] = static_cast<int>(row_index_.size());
  }
}

void RotorContinuousModel::sensor_output(const double* x, double* y) const noexcept {
  Map<Eigen::Vector4d>(y).noalias() = C_y_ * Map<const VectorXd>(x, n_);
}

void RotorContinuousModel::sensor_displacement(const double* x, double* d) const noexcept {
  Map<Eigen::Vector4d>(d).noalias() = C_s_ * Map<const VectorXd>(x, nm_);
}

void RotorContinuousModel::full_state(const double* x, const double* x_a, double* x92) const noexcept {
  std::memcpy(x92, x, sizeof(double) * xa0_);
  std::memcpy(x92 + xa0_, x_a, sizeof(double) * 4 * na_);
  std::memcpy(x92 + xa0_ + 4 * na_, x + xa0_, sizeof(double) * (n_ - xa0_));
}

VectorXd RotorContinuousModel::absolute_tolerances(double d) const {
  // Modal coordinates are mass-normalised (displacement ~ eta / sqrt(mass)); velocities reach ~1e4 x
  // the displacement at the bending modes; the electronics carry volts (8000 V per m of displacement).
  VectorXd a = VectorXd::Constant(n_, d * 8000.0);
  const int m = models_.modes_kept;
  for (int p = 0; p < 2; ++p) {
    a.segment(2 * m * p, m).setConstant(d * 10.0);
    a.segment(2 * m * p + m, m).setConstant(d * 1e4);
  }
  return a;
}

numerics::StateSpace RotorContinuousModel::linear_model_with_gravity(double W) const {
  numerics::StateSpace s = full_model(models_, scenario_.gyroscopics ? W : 0.0);
  MatrixXd B(s.states(), 5);
  B.leftCols(4) = s.B;
  B.col(4).setZero();
  B.col(4).head(nm_) = g_modal_;
  s.B = B;
  s.D = MatrixXd::Zero(4, 5);
  s.input_names.push_back("gravity");
  return s;
}

}  // namespace amb::rotor
