#pragma once
// Unbalance compensation at constant speed: the output regulator of Lemma 4.2.2 with the TPF as its
// stabilizing part (dissertation sections 4.2 and 5.2, figure 5.12), sampled for the shore computer. The
// same run-time law serves the beam (chapter 6), with its full-predictor LQR as the stabilizing part.
//
// The design (core/design/unbalance_regulator.hpp, `amb-design regulator`) works on the two-axis design
// model with gyroscopics at the design speed, sampled with the zero-order hold together with the
// forward-whirl exosystem (5.9) of two unbalance planes, x[k+1] = Phi x + Gamma u[k-L] + Pd w, w[k+1] = Sd w.
// Per sample k, with L the loop delay in samples and sigma the switch of the regulator term (0 before
// on_step, a linear ramp to 1 over ramp_steps):
//
//   y_n   = notch(y[k])                                the TPF's sensor notch (5.1.2)
//   e     = y_n - C xp                                 innovation (0 on a channel without a value)
//   xf    = xp + Mx e,   wf = wp + Mw e                the augmented observer (4.16)-(4.17a), Kalman gain M
//   u[k]  = Kx xf + Kw0 wf + sigma Kw wf               (4.17b): Kx = K e^{A L Ts} (TPF, truncated) and
//           + Kb u_in_flight - ki q                    Kw = Gam Sd^L - Kx Pi (Gam e^{tau S} - kappa Pi);
//                                                      full predictor: Kx = K Phi^L, Kw0 = K [Phi_a^L]_xw,
//                                                      Kw = (Gam - K Pi) Sd^L, Kb the commands in flight;
//                                                      Kw0 holds -I on an input disturbance d (gravity)
//                                                      when the observer carries one
//   q    += Ts (y_n - sigma C Pi wf)                   the TPF's integrator against gravity, fed with the
//                                                      output less the exosystem's steady part C Pi w, so
//                                                      that it does not fight the regulator at 1X
//   xp    = Phi xf + Pd wf + Gamma u[k-L],  wp = Sd wf prediction with the command the plant gets now
//   xp   += Gamma (u_applied - u_assumed)              when the rig reports that the coils held another
//                                                      command (as the TPF, tpf_controller.hpp)
//
// Steady state, with the observer converged: x = Pi w + z, z -> 0, so the regulated output
// e = Ce x + De u[k-L] = (Ce Pi + De Gam) w = 0 by (4.13b). For the displacement target Ce is the measured
// output itself (C), so y_1X -> 0 whatever the model's error at 1X (the observer's exosystem is an
// internal model driven by the innovation); the force target relies on the model's force at 1X.
//
// update() allocates nothing: every vector is sized in configure()
// (tests/control/regulator_controller_test.cpp counts the allocations).
#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

#include "core/control/biquad.hpp"
#include "core/control/controller.hpp"
#include "core/control/regulator_io.hpp"

namespace amb::control {

enum class RegulatorTarget { kDisplacement, kForce, kVoltage };
/// "displacement", "force" or "voltage"; throws amb::ConfigError naming controller.regulator.target
/// otherwise.
RegulatorTarget parse_regulator_target(const std::string& name);
const char* to_string(RegulatorTarget t);

/// The sampled regulator, ready to run. n plant states, s exosystem states (the unbalance's 4 and, when the
/// observer estimates an input disturbance, its m), m inputs, p = m outputs. Pi and Gam solve (4.13) for the
/// unbalance's 4 columns.
struct RegulatorDesign {
  Eigen::MatrixXd Phi, Gamma, Pd, Sd, C;  ///< n x n, n x m, n x s, s x s, p x n
  Eigen::MatrixXd M;                      ///< (n + s) x p, Kalman filter gain of the augmented model
  Eigen::MatrixXd Kx, Kw0, Kw;            ///< m x n, m x s, m x s
  Eigen::MatrixXd Kb;                     ///< m x (L m), full predictor only (else empty)
  Eigen::MatrixXd CPi;                    ///< p x s: C Pi
  Eigen::MatrixXd Pi, Gam;                ///< the solution of (4.13), n x 4 and m x 4 (for the record)
  double ki = 0.0;
  double Ts = 0.0;
  int L = 1;
  Biquad notch;
  std::int64_t on_step = 0;     ///< first sample with sigma > 0
  std::int64_t ramp_steps = 0;  ///< sigma reaches 1 after this many samples (0: a step)
  RegulatorTarget target = RegulatorTarget::kDisplacement;
  double design_speed_rad_s = 0.0;
};

/// A regulator's switch sigma at sample `step`: 0 before on_step, a linear ramp to 1 over ramp_steps (0: a
/// step). REAL-TIME SAFE.
inline double regulator_switch(std::int64_t on_step, std::int64_t ramp_steps, std::int64_t step) noexcept {
  if (step < on_step) return 0.0;
  if (ramp_steps <= 0) return 1.0;
  const double r = static_cast<double>(step - on_step + 1) / static_cast<double>(ramp_steps);
  return r < 1.0 ? r : 1.0;
}
inline double regulator_switch(const RegulatorDesign& d, std::int64_t step) noexcept {
  return regulator_switch(d.on_step, d.ramp_steps, step);
}

class RegulatorController final : public Controller {
 public:
  /// channels: sensor index = command index = the design model's input and output index.
  RegulatorController(RegulatorDesign design, int channels, double command_limit_V, double sensor_limit_V);

  std::string name() const override { return "tpf_regulator"; }
  /// Validates the shapes (std::invalid_argument) and sizes every buffer.
  void configure() override;
  void activate() override;
  void update(const ControllerInput& in, ControllerOutput& out) noexcept override;
  void deactivate() noexcept override;
  int loop_delay_steps() const override { return d_.L; }
  int input_size() const override { return channels_; }
  int output_size() const override { return channels_; }
  const RegulatorDesign& design() const { return d_; }
  /// The exosystem estimate wf of the last update (the rotor: N per plane and axis, NDE x, NDE y, DE x, DE y,
  /// then the input disturbance in V when the observer carries it).
  const Eigen::VectorXd& exosystem_estimate() const { return wf_; }

 private:
  RegulatorDesign d_;
  int channels_;
  double command_limit_V_, sensor_limit_V_;
  Eigen::VectorXd xp_, xf_, wp_, wf_, e_, u_, q_, y_, scratch_;
  RegulatorIo io_;
  bool active_ = false;
};

}  // namespace amb::control
