#pragma once
// The discrete closed loop of a sampled plant and a discrete controller with a loop delay of L samples
// (the command computed from sample k is held over [t_{k+L}, t_{k+L+1})).
//
// State [x; xi; b], with b = [u[k-L], ..., u[k-1]] the commands in flight:
//   x'  = Phi x + Gamma b_0                  (L >= 1)   or  Phi x + Gamma (Cc xi + Dc C x)   (L = 0)
//   xi' = Ac xi + Bc C x
//   b'  = [b_1 .. b_{L-1}, Cc xi + Dc C x]
// The loop is stable for that delay iff this matrix is Schur. Plant D must be zero (strictly proper).
#include <Eigen/Dense>

#include "core/numerics/state_space.hpp"

namespace amb::control {

/// plant: discrete (Ts > 0), controller: discrete with the same Ts (checked). Throws std::invalid_argument.
Eigen::MatrixXd discrete_closed_loop(const numerics::StateSpace& plant,
                                     const numerics::StateSpace& controller, int loop_delay_steps);

/// Spectral radius of discrete_closed_loop().
double closed_loop_spectral_radius(const numerics::StateSpace& plant, const numerics::StateSpace& controller,
                                   int loop_delay_steps);

}  // namespace amb::control
