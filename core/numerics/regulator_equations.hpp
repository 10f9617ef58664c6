#pragma once
// The regulator equations of output regulation (dissertation (4.13), Lemma 4.2.1; Francis 1977):
//
//   Pi S = A Pi + B Gam + P        (4.13a)
//   0    = C Pi + D Gam + Q        (4.13b)
//
// for a plant x' = A x + B u + P w, e = C x + D u + Q w driven by the exosystem w' = S w. The same algebra
// holds for a sampled plant x[k+1] = Phi x[k] + Gamma u[k] + Pd w[k], w[k+1] = Sd w[k] (pass Phi, Gamma, Pd,
// Sd): the equations do not care whether S is a derivative or a shift.
//
//   | matrix | rows | cols |
//   |--------|------|------|
//   | A      | n    | n    |
//   | B      | n    | m    |
//   | P      | n    | s    |
//   | S      | s    | s    |
//   | C      | m    | n    |   as many regulated outputs as inputs
//   | D      | m    | m    |
//   | Q      | m    | s    |
//   | Pi     | n    | s    |
//   | Gam    | m    | s    |
//
// Method: (4.13a) is the Sylvester equation (-A) Pi + Pi S = B Gam + P, linear in Gam. With SLICOT SB04MD
// (numerics::solve_sylvester) Pi = Pi_0 + sum_ij Gam_ij Pi_ij, where (-A) Pi_0 + Pi_0 S = P and
// (-A) Pi_ij + Pi_ij S = B E_ij (E_ij the unit m x s matrix); (4.13b) then is an (m s) x (m s) linear system
// for vec(Gam), solved by LAPACK through Eigen's column-pivoting QR after an SVD check of its conditioning.
//
// Solvability (Hautus): for every eigenvalue lambda of S, [A - lambda I, B; C, D] must be nonsingular, i.e.
// lambda is no transmission zero of (A, B, C, D). Then the m s system is nonsingular; it is singular exactly
// when some lambda is a transmission zero (or an uncontrollable / unobservable mode meets lambda). Its
// smallest singular value is measured against the size of the terms that make it, ||C|| max ||Pi_ij|| +
// ||D||: at a transmission zero they cancel to rounding.
//
// Throws std::invalid_argument for dimension mismatches or non-finite entries; amb::ConfigError "the
// regulator equations (4.13) have no solution: ..." when an eigenvalue of S is an eigenvalue of A (SB04MD
// finds the Sylvester equation singular) or a transmission zero (the linear system's smallest singular
// value below rank_tolerance times the size of its terms), naming the eigenvalues and the figures.
#include <Eigen/Dense>

namespace amb::numerics {

struct RegulatorEquationsSolution {
  Eigen::MatrixXd Pi;   ///< n x s
  Eigen::MatrixXd Gam;  ///< m x s
  /// max over (4.13a) and (4.13b) of the residual's norm over the sum of its terms' norms
  /// (||Pi|| ||S|| + ||A|| ||Pi|| + ||B|| ||Gam|| + ||P||, and ||C|| ||Pi|| + ||D|| ||Gam|| + ||Q||).
  double residual = 0.0;
  /// Smallest singular value of the m s system over the size of its terms (0: no solution).
  double conditioning = 0.0;
};

RegulatorEquationsSolution solve_regulator_equations(
    const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
    const Eigen::Ref<const Eigen::MatrixXd>& P, const Eigen::Ref<const Eigen::MatrixXd>& S,
    const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::MatrixXd>& D,
    const Eigen::Ref<const Eigen::MatrixXd>& Q, double rank_tolerance = 1e-10);

}  // namespace amb::numerics
