#pragma once
// Zero-order-hold discretization and the matrix exponential (Eigen unsupported MatrixFunctions:
// scaling and squaring with Pade approximants, Higham 2005).
//
//   expm(M * Ts) with M = [[A, B], [0, 0]]  ->  [[Ad, Bd], [0, I]],
//   Ad = e^(A Ts),  Bd = int_0^Ts e^(A s) ds B.
//
//   | matrix | rows | cols |
//   |--------|------|------|
//   | A, Ad  | n    | n    |
//   | B, Bd  | n    | m    |
//
// Throws std::invalid_argument on dimension mismatch, non-finite entries, or Ts <= 0 / non-finite.
#include <Eigen/Dense>

#include "core/numerics/state_space.hpp"

namespace amb::numerics {

struct Discretized {
  Eigen::MatrixXd Ad, Bd;
};

Discretized c2d_zoh(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    double Ts);

/// ZOH for a whole continuous model (C, D and names kept, Ts set). Throws std::invalid_argument if
/// sys is already discrete or invalid.
StateSpace c2d_zoh(const StateSpace& sys, double Ts);

/// Matrix exponential e^A, A square (else std::invalid_argument).
Eigen::MatrixXd expm(const Eigen::Ref<const Eigen::MatrixXd>& A);

}  // namespace amb::numerics
