#pragma once
// H-infinity (sub)optimal output-feedback synthesis via SLICOT SB10FD (continuous) and SB10DD (discrete).
//
// Plant P partitioned as
//   dx = A x + B1 w + B2 u
//   z  = C1 x + D11 w + D12 u
//   y  = C2 x + D21 w + D22 u
//
//   | block | rows         | cols        |
//   |-------|--------------|-------------|
//   | A     | n            | n           |
//   | B1,B2 | n            | m-ncon,ncon |
//   | C1,C2 | p-nmeas,nmeas| n           |
//   | D     | p            | m           |
//
// with m = P.inputs(), p = P.outputs(); the last ncon inputs are controls u, the last nmeas outputs are
// measurements y. The controller K (u = K y, positive feedback as in SLICOT; the closed loop from w to z
// is lft_lower(P, K, ncon, nmeas)) has Ak (n x n), Bk (n x nmeas), Ck (ncon x n),
// Dk (ncon x nmeas), the same Ts as P, and achieves ||Tzw||_inf < gamma.
//
// Preconditions (SLICOT): (A,B2) stabilizable, (C2,A) detectable, D12 full column rank,
// D21 full row rank (so m - ncon >= nmeas, p - nmeas >= ncon), and [A - jwI, B2; C1, D12] full column rank,
// [A - jwI, B1; C2, D21] full row rank for all w (on the unit circle for the discrete case). D11 and D22 may
// be nonzero. The controller has the plant's order n.
// HinfResult::gamma is the requested gamma (SLICOT solves for a given gamma, no gamma iteration);
// HinfResult::achieved_gamma is the closed-loop ||Fl(P, K)||_inf computed afterwards by AB13DD.
// The wrapper checks the result: the closed loop must be stable and achieved_gamma < gamma, because
// SB10FD of the installed SLICOT 5.0 can return INFO = 0 for a gamma below the optimum.
// Throws std::invalid_argument on bad sizes, gamma <= 0 or the wrong time domain (continuous plant to
// hinf_discrete or vice versa); std::runtime_error naming SB10FD / SB10DD and INFO when gamma is too
// small or a rank condition fails (also when the check above fails).
#include "core/numerics/state_space.hpp"

namespace amb::numerics {

struct HinfResult {
  StateSpace controller;
  double gamma = 0.0;           ///< Requested gamma.
  double achieved_gamma = 0.0;  ///< ||Tzw||_inf of the closed loop (AB13DD).
};

HinfResult hinf_continuous(const StateSpace& P, int ncon, int nmeas, double gamma);
HinfResult hinf_discrete(const StateSpace& P, int ncon, int nmeas, double gamma);

/// Lower linear fractional transformation Fl(P, K) (closed loop from w to z), same Ts.
/// Throws std::invalid_argument on sizes or if I - D22 Dk is singular.
StateSpace lft_lower(const StateSpace& P, const StateSpace& K, int ncon, int nmeas);

/// H-infinity norm of a stable system by SLICOT AB13DD. Throws std::runtime_error naming AB13DD and INFO.
double hinf_norm(const StateSpace& sys);

}  // namespace amb::numerics
