#pragma once
// The design of the DRE regulator (dissertation section 4.3 with 6.1-6.2): output regulation at
// time-varying speed for the rotor and the beam, the run-time law in core/control/dre_controller.hpp.
//
//  1. The problem of the constant-speed design (unbalance_regulator.hpp: the plant at the design speed, the
//     exosystem of `planes` unbalance planes, w' = omega(t) S1 w with S1 = diag([0 -1; 1 0], ...), the
//     regulated output e = Ce x + De u(t - tau), the stabilizing gain K).
//  2. The normal form under Assumptions 5-6 (dre_normal_form below): the vector relative degree r_i, the
//     transformations T^x and T^w, the zero dynamics beta' = Gamma beta + Lambda zeta + Theta w split into
//     anti-stable (k) and stable parts by SLICOT TB01KD (numerics::split_spectrum).
//  3. K_r = [K_a 0] on the anti-stable part by the unified gradient method under the pole-assignment
//     constraint (4.36)-(4.42) (numerics::minimize_h2_pole_assignment), the desired poles the anti-stable
//     eigenvalues mirrored (numerics::mirrored_poles): F = Gamma + Lambda K_r keeps the stable eigenvalues.
//     K_r acting on beta^a alone makes F block triangular, so the stable eigenvalues stay put and the
//     constraint's Sylvester equation (Gamma^a V - V Lambda_r = -Lambda^a U) is regular; e = K_r beta (4.35b)
//     depends on beta^a alone, so J1 is that of the k-dimensional part.
//  4. F in its eigenvectors (the run-time DRE, dre_controller.hpp), Pi = W q and R = H_R q + R0 from (4.32)
//     with K_r: relative degree 0 (De invertible: the voltage and force targets) R = De^{-1}(K_r Pi_beta -
//     Ce Pi); relative degree >= 1 with zeta = K_r beta (all r_i = 1) or zeta = 0,
//     R = Psi^{-1}((K_r F - E - M K_r) Pi_beta + K_r Theta - N).
//  5. The observer of [x; w; d] sampled at each speed of a grid over [min_speed, max_speed] (steady-state
//     Kalman gains, scheduled linearly), the exosystem's input over a sample as a series in omega
//     (Pd0, Pd1, Pd2, Van Loan's exponential), the TPF's (or the beam's LQR) predictor as the
//     constant-speed design's.
//
// Errors (amb::ConfigError, each naming the assumption and the figures): De neither invertible nor zero;
// no relative degree (an output whose C_i A^j B = 0 for all j < n); Psi rank-deficient; the exosystem
// entering within the relative degree (T^w != 0); anti-stable zero dynamics with a relative degree above 1;
// no stabilizing K_r (the anti-stable part not controllable through Lambda); an observer that is not stable
// at a grid speed; a bad option (naming controller.regulator.<key> and the value).
#include <Eigen/Dense>
#include <vector>

#include "core/control/dre_controller.hpp"
#include "core/design/unbalance_regulator.hpp"
#include "core/numerics/h2_pole_assignment.hpp"

namespace amb::control {

struct DreRegulatorOptions {
  UnbalanceRegulatorOptions base;  ///< design speed (the plant's gyroscopic term), delay, noises, switch
  DreMethod method = DreMethod::kDre;
  double min_speed_rad_s = 0.0;  ///< the observer's schedule, > 0
  double max_speed_rad_s = 0.0;  ///< >= min_speed_rad_s
  int schedule_points = 12;
  double table_step_rad_s = 0.0;  ///< method = table: the spacing of the constant-speed regulators
  double min_decay_rad_s = 20.0;  ///< a mirrored pole's real part is at most -min_decay
  /// false: K_r stabilizes the anti-stable zero dynamics (step 3), e = K_r beta is what is left of the
  /// regulation. true: no K_r (F = Gamma); the run-time law gives each anti-stable mode its bounded solution
  /// at the measured speed (step 4b), so e = 0 at constant speed.
  bool bounded_anti_stable = false;
  numerics::H2PoleAssignmentOptions h2;
};

/// The normal form (4.28)-(4.30). r = sum r_i; nz = n - r (n when r = 0).
///
///   | matrix | rows    | cols |
///   |--------|---------|------|
///   | Tx     | n       | n    |   [beta; zeta] = Tx x + Tw w
///   | Tw     | n       | s    |
///   | Gamma  | nz      | nz   |   diag(Gamma^a (k), Gamma^s)
///   | Lambda | nz      | p    |   zeta (r_i = 1) or e itself (r = 0) into the zero dynamics
///   | Theta  | nz      | s    |
///   | E      | p       | nz   |   (4.30c) (r >= 1); r = 0: e = E beta + Psi u + N w with E = Ce Tx^{-1}
///   | Mz     | p       | r    |
///   | N      | p       | s    |
///   | Psi    | p       | m    |
struct DreNormalForm {
  std::vector<int> relative_degree;
  Eigen::MatrixXd Tx, Tw, Gamma, Lambda, Theta, E, Mz, N, Psi;
  int anti_stable = 0;  ///< k
  int zero_dynamics() const { return static_cast<int>(Gamma.rows()); }
};

/// Steps 2 above for x' = A x + B u + P w, e = Ce x + De u. Throws amb::ConfigError as listed above.
DreNormalForm dre_normal_form(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Ce,
                              const Eigen::MatrixXd& De, const Eigen::MatrixXd& P);

struct DreRegulatorResult {
  DreDesign design;
  DreNormalForm normal_form;
  numerics::H2PoleAssignmentResult kr;  ///< K_a, J1, iterations (empty when k = 0)
  Eigen::MatrixXd K_r;                  ///< p x nz: [K_a 0]
  Eigen::MatrixXd F;                    ///< nz x nz: Gamma + Lambda K_r
  Eigen::MatrixXd desired_poles;        ///< k x k: Lambda_r
  OutputRegulatorProblem problem;       ///< the continuous problem (S at the design speed)
  double worst_observer_radius = 0.0;   ///< over the grid and its midpoints
  double mode_conditioning = 0.0;       ///< of F's eigenvectors
};

/// Steps 2-5 for any problem whose exosystem is `planes` rotating pairs (S = W S1). Throws as above.
DreRegulatorResult design_dre_regulator(const OutputRegulatorProblem& problem, const DreRegulatorOptions& o);

/// The rotor (unbalance_regulator_problem) and the beam (beam_regulator_problem).
DreRegulatorResult design_dre_unbalance_regulator(const rotor::RotorModels& models,
                                                  const Eigen::MatrixXd& K_axis,
                                                  const DreRegulatorOptions& o);
DreRegulatorResult design_dre_beam_regulator(const plant::BeamParameters& beam, const DreRegulatorOptions& o);

/// The design as a .mat: Tx, Gamma, Lambda, Theta, K_r, F, desired_poles, J1, J1_start, iterations,
/// relative_degree, anti_stable, the observer's grid and gains, Phi, Gamma_u, C, Kx, Ts, L.
void write_dre_design(const std::string& path, const DreRegulatorResult& r);

}  // namespace amb::control
