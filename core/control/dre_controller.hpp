#pragma once
// Unbalance compensation at time-varying speed: the output regulator of Lemma 4.3.2 built on the
// differential regulator equation (DRE) of section 4.3, with the zero dynamics stabilized by K_r (4.34)
// (dissertation sections 4.3 and 6.1; the design is core/design/dre_regulator.hpp). The exosystem of each
// unbalance plane is w' = omega(t) [0 -1; 1 0] w with omega the measured speed.
//
// The DRE of the stabilized zero dynamics, with F = Gamma + Lambda K_r Hurwitz,
//
//   dPi_beta/dt = F Pi_beta - Pi_beta S(t) + Theta                                     (4.34a's DRE)
//
// is, per plane (the columns c1, c2 of Pi_beta as z = c1 + i c2) and in the eigenvectors of F
// (F = V diag(d) V^{-1}, q = V^{-1} z), a set of scalar equations  q_j' = (d_j + i omega(t)) q_j + th_j
// (th = V^{-1} (Theta_1 + i Theta_2)). Per sample of length h they are integrated with omega held over the
// step, exactly for a constant speed (an exponential integrator, fixed step, unconditionally stable: the
// zero dynamics hold the anti-aliasing filter's and the delay model's fast poles, which RK4 at h = 83 us
// cannot take):
//
//   q_j <- a_j q_j + (a_j - 1) / (d_j + i omega) th_j,   a_j = e^{d_j h} e^{i omega h}
//
// Pi(t) = Re/Im of W q (W = (T^x)^{-1} [I; K_r] V, (4.32a)) and R(t) = Re/Im of H_R q + R0 ((4.32b) with the
// K_r of (4.34)). The methods share everything but q:
//   dre     q integrated as above (the DRE's dynamics)
//   frozen  q_j = -th_j / (d_j + i omega): the constant-speed solution at the measured speed, recomputed
//           every sample without the DRE's dynamics
//   table   q_j = -th_j / (d_j + i omega_n), omega_n the measured speed rounded to the table's step, and the
//           observer's exosystem at omega_n too: a table of constant-speed regulators switched by speed
//
// anti_stable = "bounded" (DreDesign::bounded) leaves K_r out (F = Gamma, its anti-stable modes kept):
// integrated forward, those modes would grow from any error, and stabilized by K_r they leave e = K_r beta
// (on the rotor with the voltage as the regulated output, 60-75 % of the unregulated 1X). Each anti-stable
// mode takes instead the bounded solution of its equation at the sample's speed, q_j = -th_j / (d_j + i
// omega), exact at constant speed and within omega' / |d_j + i omega|^2 of it while the speed changes; the
// stable modes keep the DRE's dynamics above.
//
// Per sample k (as RegulatorController, regulator_controller.hpp, with the speed-dependent parts):
//
//   y_n   = notch(y[k]);  e = y_n - C xp
//   xf    = xp + Mx(omega) e,  wf = wp + Mw(omega) e      the observer (4.26a), its Kalman gain scheduled
//                                                          linearly in the speed between grid points
//   u[k]  = Kx xf + Kw0(omega) wf + Kb u_in_flight - ki q_int
//           + sigma [R(t) Rot(omega (L + 1/2) Ts) - Kx Pi(t) Rot_f] w_f          (4.26b): K_d over the loop
//                                                          delay and half the hold; Rot_f = Rot(omega L Ts)
//                                                          with the full predictor, I with the truncated
//   q_int += Ts (y_n - sigma C Pi(t) wf)
//   xp    = Phi xf + Pd(omega) wf + Gamma u[k-L],  wp = Sd(omega) wf
//           Pd(omega) = Pd0 + omega Pd1 + omega^2 Pd2 (the series of int e^{A(Ts-s)} P e^{S s} ds in S,
//           third-order error (omega Ts)^3 / 6 < 5e-5 at 7500 rpm and 12 kHz), Sd(omega) = Rot(omega Ts)
//
// With state_feedback (amb-sim's [controller.regulator] feedback = "state", the figures 6.3-6.4), xf and wf
// are the plant's truth of ControllerInput::design_truth instead of the observer's (the rest unchanged).
//
// update() allocates nothing (tests/control/dre_controller_test.cpp counts).
#include <Eigen/Dense>
#include <complex>
#include <cstdint>
#include <string>
#include <vector>

#include "core/control/biquad.hpp"
#include "core/control/controller.hpp"
#include "core/control/regulator_controller.hpp"
#include "core/control/regulator_io.hpp"

namespace amb::control {

enum class DreMethod { kDre, kFrozen, kTable };
/// "dre", "frozen" or "table"; throws amb::ConfigError naming controller.regulator.method otherwise.
DreMethod parse_dre_method(const std::string& name);
const char* to_string(DreMethod m);

/// The sampled DRE regulator, ready to run: n plant states, `planes` unbalance planes (s_w = 2 planes
/// exosystem states), s_d input-disturbance states (0 or m), nz = dim of the zero dynamics, m = p channels.
struct DreDesign {
  Eigen::MatrixXd Phi, Gamma, C;  ///< n x n, n x m, p x n (plant at the design speed)
  Eigen::MatrixXd Pd0, Pd1, Pd2;  ///< n x s_w
  Eigen::MatrixXd Pd_d;           ///< n x s_d
  int planes = 2;
  std::vector<double> grid_speed_rad_s;   ///< ascending, the observer's schedule
  std::vector<Eigen::MatrixXd> M_grid;    ///< (n + s_w + s_d) x p per grid speed
  std::vector<Eigen::MatrixXd> Kw0_grid;  ///< m x (s_w + s_d) per grid speed
  Eigen::MatrixXd Kx, Kb;                 ///< m x n, m x (L m) (full predictor only, else empty)
  bool full_predictor = false;
  // The DRE in the eigenvectors of F.
  Eigen::VectorXcd mode;  ///< nz: d_j
  /// nz, or empty: 1 marks an anti-stable mode of Gamma (anti_stable = "bounded", no K_r) that takes its
  /// bounded solution at the measured speed instead of being integrated; every other mode is Hurwitz.
  std::vector<std::uint8_t> bounded;
  Eigen::MatrixXcd theta;  ///< nz x planes: th per plane
  Eigen::MatrixXcd W;      ///< n x nz: Pi columns of plane j = Re, Im of W q_j
  Eigen::MatrixXcd H_R;    ///< m x nz
  Eigen::MatrixXcd H_K;    ///< m x nz: Kx W
  Eigen::MatrixXcd H_C;    ///< p x nz: C W
  Eigen::MatrixXcd H_e;    ///< p x nz: the residual of (4.23b), e = Re/Im of H_e q (K_r Pi_beta)
  Eigen::MatrixXd R0;      ///< m x s_w
  DreMethod method = DreMethod::kDre;
  double table_step_rad_s = 0.0;
  double ki = 0.0;
  double Ts = 0.0;
  int L = 1;
  Biquad notch;
  std::int64_t on_step = 0, ramp_steps = 0;
  RegulatorTarget target = RegulatorTarget::kVoltage;
  /// xf, wf from ControllerInput::design_truth (n + s values) where it is given, else the observer's.
  bool state_feedback = false;
};

class DreRegulatorController final : public Controller {
 public:
  DreRegulatorController(DreDesign design, int channels, double command_limit_V, double sensor_limit_V);

  std::string name() const override { return std::string("tpf_") + to_string(d_.method); }
  /// Validates the shapes (std::invalid_argument) and sizes every buffer.
  void configure() override;
  void activate() override;
  /// REAL-TIME SAFE: no allocation (the DRE step, the observer and the law on preallocated buffers).
  void update(const ControllerInput& in, ControllerOutput& out) noexcept override;
  void deactivate() noexcept override;
  int loop_delay_steps() const override { return d_.L; }
  int input_size() const override { return channels_; }
  int output_size() const override { return channels_; }
  const DreDesign& design() const { return d_; }

  // For tests and the record (not real-time: they allocate).
  /// Pi(t) (n x s_w) and R(t) (m x s_w) of the last update.
  Eigen::MatrixXd Pi() const;
  Eigen::MatrixXd R() const;
  /// The residual of (4.23b), C_e Pi + D_e R (p x s_w): K_r Pi_beta, what K_r leaves of the regulation.
  Eigen::MatrixXd residual() const;
  /// The speed the last update used (the table's node speed with method = "table").
  double speed_used_rad_s() const { return omega_; }
  const Eigen::VectorXd& exosystem_estimate() const { return wf_; }

 private:
  void schedule(double omega) noexcept;  // M_, Kw0_ at omega
  bool is_bounded(long mode) const noexcept {
    return !d_.bounded.empty() && d_.bounded[static_cast<std::size_t>(mode)] != 0;
  }
  DreDesign d_;
  int channels_;
  double command_limit_V_, sensor_limit_V_;
  Eigen::VectorXd xp_, xf_, wp_, wf_, e_, u_, qi_, y_, scratch_;
  Eigen::MatrixXd M_, Kw0_;
  Eigen::MatrixXcd q_;      ///< nz x planes
  Eigen::VectorXcd decay_;  ///< e^{d_j Ts}
  Eigen::VectorXcd hR_, hK_, hC_;
  RegulatorIo io_;
  double omega_ = 0.0;
  bool started_ = false;
  bool active_ = false;
};

}  // namespace amb::control
