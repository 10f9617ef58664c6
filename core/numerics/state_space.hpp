#pragma once
// Linear time-invariant state-space model and stability predicates.
//
//   continuous (Ts == 0):  dx/dt = A x + B u,     y = C x + D u
//   discrete   (Ts >  0):  x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]
//
//   | matrix | rows      | cols      |
//   |--------|-----------|-----------|
//   | A      | states()  | states()  |
//   | B      | states()  | inputs()  |
//   | C      | outputs() | states()  |
//   | D      | outputs() | inputs()  |
//
// Names are optional: each name vector is either empty or has exactly the matching dimension.
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace amb::numerics {

struct StateSpace {
  Eigen::MatrixXd A, B, C, D;
  double Ts = 0.0;  ///< Sample time [s]; 0 means continuous time.
  std::vector<std::string> input_names, output_names, state_names;

  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  int outputs() const { return static_cast<int>(C.rows()); }
  bool is_discrete() const { return Ts > 0.0; }

  /// Checks dimensions, finiteness, Ts >= 0 and name counts.
  /// Throws std::invalid_argument with a message naming the matrix and its shape,
  /// e.g. "StateSpace: B is 3x2, expected 4 rows to match A (4x4)".
  void validate() const;
};

/// Series connection: u -> first -> second -> y  (second.inputs() == first.outputs(), same Ts).
/// Throws std::invalid_argument on mismatch.
StateSpace series(const StateSpace& first, const StateSpace& second);

/// Negative feedback: u = r - K y around plant (D must be zero for a simple closed form; else throws
/// std::invalid_argument). Result: A - B K C, B, C, 0 with the same Ts and names.
StateSpace feedback_static(const StateSpace& plant, const Eigen::Ref<const Eigen::MatrixXd>& K);

/// Steady-state (DC) gain: -C A^-1 B + D (continuous), C (I - A)^-1 B + D (discrete).
/// Throws std::runtime_error if A (or I - A) is singular.
Eigen::MatrixXd dc_gain(const StateSpace& sys);

/// max Re(lambda_i(A)); A square (else std::invalid_argument). Eigenvalues by Eigen::EigenSolver.
double spectral_abscissa(const Eigen::Ref<const Eigen::MatrixXd>& A);
/// max |lambda_i(A)|; A square (else std::invalid_argument).
double spectral_radius(const Eigen::Ref<const Eigen::MatrixXd>& A);
/// All eigenvalues strictly in the open left half plane (spectral_abscissa(A) < 0).
bool is_hurwitz(const Eigen::Ref<const Eigen::MatrixXd>& A);
/// All eigenvalues strictly inside the unit circle (spectral_radius(A) < 1).
bool is_schur(const Eigen::Ref<const Eigen::MatrixXd>& A);
/// is_hurwitz(A) for continuous systems, is_schur(A) for discrete ones.
bool is_stable(const StateSpace& sys);

}  // namespace amb::numerics
