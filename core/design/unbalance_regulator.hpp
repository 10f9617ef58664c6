#pragma once
// The design of the unbalance regulator (dissertation sections 4.2 and 5.2) for the flexible rotor (steps
// 4-7 serve the beam's too, design_beam_regulator below):
//
//  1. The plant: the two-axis design model (3.12) with gyroscopics at the design speed W
//     (rotor::design_model(models, W): 36 states, control V in, sensor V out, channels NDEX NDEY DEX DEY).
//     At 6000 rpm the gyroscopic term couples x and y, so the regulator is designed on both axes together
//     even though the stabilizing TPF gain K is the single-axis design at standstill (5.1.2).
//  2. The exosystem (5.9): two unbalance planes at the bearings (5.2.1: the planes where the rigid-body
//     modes are seen), each a forward whirl w = [w_x; w_y], w' = [0 -W; W 0] w, entering as forces (N) at
//     the NDE and DE bearing stations: P = [B_f(NDE) B_f(DE)]. The regulator knows only W and the model.
//  3. The regulated output, per experiment:
//       displacement (5.11)  e_d = C x           the sensors' reading of the rotor at the sensor planes (V)
//       force (5.12)         e_f = K_x C_amb x_m + K_i g_a u(t - tau)   the AMB forces at the bearings (N)
//  4. The augmented model [x; w] sampled with the zero-order hold at Ts (the exosystem block of e^{A_a Ts}
//     is Sd = e^{S Ts}; Pd is exact for the sinusoid), and the regulator equations (4.13) in their sampled
//     form Pi Sd = Phi Pi + Gamma Gam + Pd, 0 = Ce Pi + De Gam, solved by numerics::solve_regulator_equations
//     (SLICOT SB04MD); no solution (an exosystem frequency at a transmission zero) is a ConfigError.
//  5. The delay term Gam e^{tau S} with tau = L Ts: Gam Sd^L.
//  6. The augmented observer (4.16)-(4.17a): a steady-state Kalman filter of [x; w] with the TPF's input and
//     sensor noise covariances and a random walk of exosystem_noise (N^2 per sample) on w.
//     With disturbance_noise > 0 the observer's exosystem also holds a constant input disturbance d (m
//     states, d' = 0, entering as B d), which the command cancels (u -= d, as the TPF's option does).
//  7. The stabilizing part kappa: the TPF gain K on both axes (block-diagonal, in the two-axis state order),
//     with the predictor e^{A L Ts} = Phi^L of the model at the design speed (truncated) or the full
//     predictor with the commands in flight.
#include <Eigen/Dense>
#include <string>

#include "core/control/regulator_controller.hpp"
#include "core/control/tpf_controller.hpp"
#include "core/plant/beam_model.hpp"
#include "core/rotor/rotor_models.hpp"

namespace amb::control {

struct UnbalanceRegulatorOptions {
  RegulatorTarget target = RegulatorTarget::kDisplacement;
  double design_speed_rad_s = 0.0;  ///< W of the exosystem and of the gyroscopic term, > 0
  int loop_delay_steps = 1;
  double sample_time_s = 1.0 / 12000.0;
  double process_noise = 5e-2;    ///< V^2, as TpfOptions
  double sensor_noise = 1e-5;     ///< V^2
  double exosystem_noise = 1e-2;  ///< N^2 per sample: how fast the observer follows the unbalance forces
  double integral_gain = 50.0;    ///< ki of the TPF's integrator
  /// > 0: the observer also estimates a constant disturbance at each input (gravity), a random walk of this
  /// covariance per sample (V^2), and the command cancels it (as TpfOptions::disturbance_noise).
  double disturbance_noise = 0.0;
  double notch_hz = 1005.0;
  double notch_quality = 3.0;
  TpfOptions::Predictor predictor = TpfOptions::Predictor::kTruncated;
  double on_at_s = 1.0;  ///< the regulator term is switched on here (4.17b with sigma = 1 after ramp_s)
  double ramp_s = 0.1;
};

/// The design plus what `amb-design regulator` writes for the record.
struct UnbalanceRegulatorResult {
  RegulatorDesign design;
  numerics::StateSpace plant;  ///< the continuous plant (the rotor's two-axis model at the design speed)
  Eigen::MatrixXd P, S;        ///< continuous exosystem input (n x s) and exosystem (s x s), unbalance only
  Eigen::MatrixXd Ce, De;      ///< the regulated output of the target
  double residual = 0.0;       ///< of (4.13), numerics::solve_regulator_equations
  double conditioning = 0.0;   ///< of (4.13)'s linear system, numerics::solve_regulator_equations
  /// Spectral radius of the observer's error dynamics Phi_a (I - M C_a) (Phi_a, C_a of [x; w; d]), < 1.
  double observer_spectral_radius = 0.0;
};

/// A regulator problem in continuous time: the plant (A, B, C: m inputs, m outputs), the exosystem w' = S w
/// entering as P w, the regulated output e = Ce x + De u(t - tau), and the stabilizing state feedback K of
/// the undelayed plant (u = K x; the predictor over the loop delay is added by the design).
struct OutputRegulatorProblem {
  numerics::StateSpace plant;
  Eigen::MatrixXd P, S, Ce, De, K;
};

/// Steps 4-7 above for any such problem (design_unbalance_regulator and design_beam_regulator set it up).
/// Throws as design_unbalance_regulator, and std::invalid_argument when the matrices do not agree.
UnbalanceRegulatorResult design_output_regulator(const OutputRegulatorProblem& problem,
                                                 const UnbalanceRegulatorOptions& options);

/// The two-axis TPF gain: K (2 x 18, the axis design model's states and inputs NDE, DE) placed on the x and y
/// axes of design_model's 36 states. Throws amb::ConfigError when K does not fit the axis model.
Eigen::MatrixXd two_axis_gain(const rotor::RotorModels& models, const Eigen::MatrixXd& K_axis);

/// Designs the regulator. Throws amb::ConfigError for a bad option (naming controller.regulator.<key> and the
/// value) or no solution of (4.13); std::runtime_error when a Riccati equation fails.
UnbalanceRegulatorResult design_unbalance_regulator(const rotor::RotorModels& models,
                                                    const Eigen::MatrixXd& K_axis,
                                                    const UnbalanceRegulatorOptions& options);

/// The balancing beam of chapter 6 at a constant motor speed: the plant (6.8) in volts
/// (beam_design_plant), the unbalance torque m_d r_d w^2 l_d sin(phi) as the exosystem w' = [0 -W; W 0] w
/// entering as P of (6.8), the tilt angle (the sensor's reading) regulated. The stabilizing part is an LQR on
/// the sampled plant with Bryson's weights of default_beam_weights (1 mrad, 0.1 rad/s, 0.3 V) and the full
/// predictor over the loop delay; the observer estimates the motor's weight torque as an input disturbance.
/// options.target must be kDisplacement; options.predictor, integral_gain, disturbance_noise and the noise
/// covariances are the caller's (the factory sets the beam's). Throws as design_unbalance_regulator.
UnbalanceRegulatorResult design_beam_regulator(const plant::BeamParameters& beam,
                                               const UnbalanceRegulatorOptions& options);

/// The problems design_unbalance_regulator and design_beam_regulator solve (their checks of the options
/// included), for the DRE regulator's design (core/design/dre_regulator.hpp) too.
OutputRegulatorProblem unbalance_regulator_problem(const rotor::RotorModels& models,
                                                   const Eigen::MatrixXd& K_axis,
                                                   const UnbalanceRegulatorOptions& options);
OutputRegulatorProblem beam_regulator_problem(const plant::BeamParameters& beam,
                                              const UnbalanceRegulatorOptions& options);

/// Writes the design as a .mat: Phi, Gamma, Pd, Sd, C, M, Kx, Kw0, Kw, Kb, Pi, Gam, Ce, De, A, B, P, S, Ts,
/// L, design_speed_rad_s, residual, target.
void write_regulator_design(const std::string& path, const UnbalanceRegulatorResult& r);

}  // namespace amb::control
