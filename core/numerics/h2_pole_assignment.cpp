#include "core/numerics/h2_pole_assignment.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/numerics/lyapunov.hpp"
#include "core/numerics/sylvester.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;

void check_sizes(const Eigen::Ref<const MatrixXd>& Gamma, const Eigen::Ref<const MatrixXd>& Lambda,
                 const Eigen::Ref<const MatrixXd>& Theta, const Eigen::Ref<const MatrixXd>& Lambda_r,
                 const Eigen::Ref<const MatrixXd>& U) {
  const long k = Gamma.rows();
  if (Gamma.cols() != k || Lambda.rows() != k || Theta.rows() != k || Lambda_r.rows() != k ||
      Lambda_r.cols() != k || U.rows() != Lambda.cols() || U.cols() != k) {
    throw std::invalid_argument(
        "h2_pole_assignment: Gamma, Lambda, Theta, Lambda_r and U do not agree in size");
  }
}

}  // namespace

H2PoleAssignmentPoint evaluate_h2_pole_assignment(const Eigen::Ref<const MatrixXd>& Gamma,
                                                  const Eigen::Ref<const MatrixXd>& Lambda,
                                                  const Eigen::Ref<const MatrixXd>& Theta,
                                                  const Eigen::Ref<const MatrixXd>& Lambda_r,
                                                  const Eigen::Ref<const MatrixXd>& U) {
  check_sizes(Gamma, Lambda, Theta, Lambda_r, U);
  H2PoleAssignmentPoint r;
  // Gamma V + V (-Lambda_r) = -Lambda U.
  r.V = solve_sylvester(Gamma, -Lambda_r, -Lambda * U);
  const Eigen::FullPivLU<MatrixXd> lu(r.V);
  const Eigen::JacobiSVD<MatrixXd> svd(r.V);
  const double smax = svd.singularValues()(0), smin = svd.singularValues().tail(1)(0);
  if (!(smin > 1e-12 * smax)) {
    throw std::runtime_error(
        "h2_pole_assignment: V of Gamma V - V Lambda_r = -Lambda U is singular (condition " +
        std::to_string(smax / std::max(smin, 1e-300)) +
        "): (Gamma, Lambda) is not controllable or U is a bad start");
  }
  const MatrixXd V_inv = lu.inverse();
  r.K = U * V_inv;
  const MatrixXd Acl = Gamma + Lambda * r.K;
  const MatrixXd P = solve_continuous_lyapunov(Acl.transpose(), r.K.transpose() * r.K);
  const MatrixXd X = solve_continuous_lyapunov(Acl, Theta * Theta.transpose());
  r.J1 = (Theta.transpose() * P * Theta).trace();
  r.gradient_K = 2.0 * (r.K + Lambda.transpose() * P) * X;
  // (-Lambda_r) Y + Y Gamma = V^{-1} G' K.
  const MatrixXd Y = solve_sylvester(-Lambda_r, Gamma, V_inv * r.gradient_K.transpose() * r.K);
  r.gradient_U = r.gradient_K * V_inv.transpose() + Lambda.transpose() * Y.transpose();
  return r;
}

H2PoleAssignmentResult minimize_h2_pole_assignment(const Eigen::Ref<const MatrixXd>& Gamma,
                                                   const Eigen::Ref<const MatrixXd>& Lambda,
                                                   const Eigen::Ref<const MatrixXd>& Theta,
                                                   const Eigen::Ref<const MatrixXd>& Lambda_r,
                                                   const Eigen::Ref<const MatrixXd>& U0,
                                                   const H2PoleAssignmentOptions& o) {
  check_sizes(Gamma, Lambda, Theta, Lambda_r, U0);
  if (Lambda_r.size() > 0 && !(Lambda_r.eigenvalues().real().maxCoeff() < 0.0)) {
    throw std::invalid_argument("h2_pole_assignment: Lambda_r is not Hurwitz");
  }
  H2PoleAssignmentResult r;
  MatrixXd U = U0 / U0.norm();
  H2PoleAssignmentPoint at = evaluate_h2_pole_assignment(Gamma, Lambda, Theta, Lambda_r, U);
  r.J1_start = at.J1;
  double step = 0.1;
  auto scale_free = [&](const H2PoleAssignmentPoint& p) {
    return p.J1 > 0.0 ? p.gradient_U.norm() * U.norm() / p.J1 : 0.0;
  };
  int it = 0, stalled = 0;
  std::vector<double> history;  // J1 after each iteration
  for (; it < o.max_iterations; ++it) {
    // Converged: the scale-free gradient is small, or J1 fell by less than o.stall of itself over the last
    // o.stall_window iterations (steepest descent creeps along a flat valley long after J1 has settled).
    const bool settled =
        static_cast<int>(history.size()) > o.stall_window &&
        history[history.size() - 1 - static_cast<std::size_t>(o.stall_window)] - at.J1 < o.stall * at.J1;
    if (scale_free(at) < o.tolerance || stalled >= 5 || settled) {
      r.converged = true;
      break;
    }
    // Backtracking along the steepest descent direction, in units of the scale-free gradient.
    const MatrixXd g = at.gradient_U;
    const double g2 = g.squaredNorm();
    bool improved = false;
    for (int tries = 0; tries < 40; ++tries) {
      const double t = step * at.J1 / g2;  // a relative step: J1 falls by about step * J1 if linear
      MatrixXd Un = U - t * g;
      Un /= Un.norm();
      try {
        H2PoleAssignmentPoint next = evaluate_h2_pole_assignment(Gamma, Lambda, Theta, Lambda_r, Un);
        if (next.J1 <= at.J1 - 1e-4 * t * g2) {
          // Five steps in a row that lower J1 by less than o.stall of itself: a minimum to rounding.
          stalled = at.J1 - next.J1 < 1e-12 * at.J1 ? stalled + 1 : 0;
          U = Un;
          at = std::move(next);
          improved = true;
          step = std::min(step * 2.0, 1.0);
          break;
        }
      } catch (const std::runtime_error&) {
        // a singular V on the way: a shorter step
      }
      step *= 0.5;
    }
    history.push_back(at.J1);
    if (!improved) {
      r.converged = true;  // no descent left at rounding
      break;
    }
  }
  r.iterations = it;
  r.U = U;
  r.K = at.K;
  r.J1 = at.J1;
  r.gradient = scale_free(at);
  return r;
}

MatrixXd mirrored_poles(const Eigen::Ref<const MatrixXd>& Gamma, double min_decay) {
  const long k = Gamma.rows();
  MatrixXd L = MatrixXd::Zero(k, k);
  if (k == 0) return L;
  const Eigen::VectorXcd ev = Gamma.eigenvalues();
  std::vector<bool> used(static_cast<std::size_t>(k), false);
  long at = 0;
  int floored = 0;
  for (long i = 0; i < k; ++i) {
    if (used[static_cast<std::size_t>(i)]) continue;
    used[static_cast<std::size_t>(i)] = true;
    // A floored real part is spread (-min_decay, -1.1 min_decay, ...) so that repeated eigenvalues (a
    // rigid body's double zero) give distinct poles, which a diagonalizable closed loop needs.
    double re = -std::abs(ev[i].real());
    if (re > -min_decay) re = -min_decay * (1.0 + 0.1 * floored++);
    const double im = std::abs(ev[i].imag());
    if (im <= 1e-9 * std::max(1.0, std::abs(ev[i]))) {
      L(at, at) = re;
      ++at;
      continue;
    }
    // Its conjugate: the nearest unused eigenvalue to conj(ev[i]).
    long best = -1;
    for (long j = 0; j < k; ++j) {
      if (used[static_cast<std::size_t>(j)]) continue;
      if (best < 0 || std::abs(ev[j] - std::conj(ev[i])) < std::abs(ev[best] - std::conj(ev[i]))) best = j;
    }
    if (best < 0 || at + 1 >= k)
      throw std::invalid_argument("mirrored_poles: an unpaired complex eigenvalue");
    used[static_cast<std::size_t>(best)] = true;
    L(at, at) = re;
    L(at, at + 1) = im;
    L(at + 1, at) = -im;
    L(at + 1, at + 1) = re;
    at += 2;
  }
  return L;
}

}  // namespace amb::numerics
