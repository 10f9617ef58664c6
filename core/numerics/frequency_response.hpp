#pragma once
// Frequency response of a discrete system at z = e^{j 2 pi f Ts},
//
//   G(z) = C (z I - A)^-1 B + D = (C T Q) (z I - R)^-1 (Q^H T^-1 B) + D,
//
// with T the diagonal balancing of A (LAPACK DGEBAL, balancing.hpp) and R = Q^H (T^-1 A T) Q its complex
// Schur form (LAPACK ZGEES), both computed once in the constructor; every evaluation is then one triangular
// solve, O(n^2 m).
//
// SLICOT TB05AD (Hessenberg form) was used first and was wrong by up to a factor of 40 on the AMB loops:
// unbalanced on the full-predictor TPF (a delay line with large gains on it), balanced on the PID (four
// identical channels); an unscaled Schur form failed on the TPF too. tests/control/tpf_controller_test.cpp
// and tests/control/rotor_baselines_test.cpp check this one against a dense LU at every frequency they use.
#include <Eigen/Dense>

#include "core/numerics/state_space.hpp"

namespace amb::numerics {

class DiscreteFrequencyResponse {
 public:
  /// s discrete (Ts > 0; not checked here). Throws std::runtime_error naming DGEBAL or ZGEES on failure.
  explicit DiscreteFrequencyResponse(const StateSpace& s);

  /// G(e^{j 2 pi f Ts}) into `out` (p x m). False where e^{j 2 pi f Ts} is numerically a pole. Allocates
  /// only when `out` or the workspace change size.
  bool evaluate(double frequency_hz, Eigen::MatrixXcd& out);

 private:
  Eigen::MatrixXd d_;
  double ts_;
  Eigen::MatrixXcd t_, qhb_, cq_, work_, shifted_;
};

}  // namespace amb::numerics
