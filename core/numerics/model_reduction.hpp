#pragma once
// Hankel singular values and balanced truncation.
//
// Hankel singular values sigma_i = sqrt(lambda_i(P Q)), with the controllability and observability
// gramians
//   continuous:  A P + P A' + B B' = 0,     A' Q + Q A + C' C = 0
//   discrete:    A P A' - P + B B' = 0,     A' Q A - Q + C' C = 0
// computed by SLICOT AB13AD (EQUIL='N'; stable/unstable separation by TB01KD, then the square-root method
// of Tombs & Postlethwaite on the Cholesky factors of the gramians, AB13AX). Returned in descending order,
// length states(). This is the same quantity as the two-Lyapunov-gramian formula (the tests check that),
// computed more accurately for small sigma_i.
//
// Balanced truncation by SLICOT AB09AD (square-root Balance & Truncate, JOB='B', EQUIL='N', ORDSEL='F'):
// keeps the `order` largest Hankel singular values; for continuous systems the result is balanced. The
// reduced model satisfies
//   sigma_{order} <= ||G - Gr||_inf <= 2 * sum_{i > order} sigma_i,
// so the DC gain is kept up to that bound (not exactly, unlike singular-perturbation reduction). D is kept
// unchanged, input/output names and Ts are kept, state names are dropped (balanced states mix the originals).
//
//   | matrix | original | reduced          |
//   |--------|----------|------------------|
//   | A      | n x n    | nr x nr          |
//   | B      | n x m    | nr x m           |
//   | C      | p x n    | p x nr           |
//   | D      | p x m    | p x m            |
//
// Supported: stable systems only (continuous Hurwitz or discrete Schur). Systems with unstable poles throw
// std::invalid_argument (split them into stable and unstable parts first; AB09ND is not wrapped).
// Throws std::invalid_argument for invalid models (StateSpace::validate) or order outside [0, states()];
// std::runtime_error naming AB13AD / AB09AD and INFO on solver failure. If the model has fewer than
// `order` minimal states, AB09AD returns the minimal order nr < order; the result's states() tells.
#include <Eigen/Dense>

#include "core/numerics/state_space.hpp"

namespace amb::numerics {

Eigen::VectorXd hankel_singular_values(const StateSpace& sys);

StateSpace balanced_truncation(const StateSpace& sys, int order);

/// Singular-perturbation balanced reduction of a system that may be unstable, by SLICOT AB09ND (JOB='B', square-root SPA,
/// EQUIL='N', ORDSEL='F'): the modes on or outside the stability boundary (Re >= -stability_margin for
/// continuous systems, |z| >= 1 - stability_margin for discrete ones; integrators included) are kept
/// exactly, and the stable part is reduced so that the result has `order` states in all. The singular
/// perturbation keeps the DC gain of the stable part. Throws std::invalid_argument if `order` is smaller
/// than the number of unstable modes or outside [0, states()], std::runtime_error naming AB09ND and INFO.
StateSpace balanced_reduction_unstable(const StateSpace& sys, int order, double stability_margin = 1e-9);

}  // namespace amb::numerics
