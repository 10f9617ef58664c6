#include "core/numerics/hinf.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;

struct Partition {
  int n, m, np, m1, m2, np1, np2;
};

Partition check_plant(const char* fn, const StateSpace& P, int ncon, int nmeas, double gamma, bool discrete) {
  P.validate();
  if (P.is_discrete() != discrete) {
    throw std::invalid_argument(std::string(fn) + ": plant must be " +
                                (discrete ? "discrete (Ts > 0)" : "continuous (Ts = 0)") +
                                ", got Ts = " + std::to_string(P.Ts));
  }
  Partition s{P.states(), P.inputs(), P.outputs(), P.inputs() - ncon, ncon, P.outputs() - nmeas, nmeas};
  if (ncon <= 0 || s.m1 < 0) {
    throw std::invalid_argument(std::string(fn) + ": ncon = " + std::to_string(ncon) + ": must be in [1, " +
                                std::to_string(s.m) + "] (plant inputs)");
  }
  if (nmeas <= 0 || s.np1 < 0) {
    throw std::invalid_argument(std::string(fn) + ": nmeas = " + std::to_string(nmeas) + ": must be in [1, " +
                                std::to_string(s.np) + "] (plant outputs)");
  }
  if (s.m2 > s.np1) {
    throw std::invalid_argument(std::string(fn) + ": ncon = " + std::to_string(ncon) +
                                " exceeds the number of performance outputs " + std::to_string(s.np1) +
                                " (D12 cannot have full column rank)");
  }
  if (s.np2 > s.m1) {
    throw std::invalid_argument(std::string(fn) + ": nmeas = " + std::to_string(nmeas) +
                                " exceeds the number of disturbance inputs " + std::to_string(s.m1) +
                                " (D21 cannot have full row rank)");
  }
  if (!(gamma > 0.0) || !std::isfinite(gamma)) {
    throw std::invalid_argument(std::string(fn) + ": gamma = " + std::to_string(gamma) + ": must be > 0");
  }
  if (s.n == 0) {
    throw std::invalid_argument(std::string(fn) + ": plant has no states");
  }
  return s;
}

StateSpace make_controller(const StateSpace& P, const Partition& s, MatrixXd ak, MatrixXd bk, MatrixXd ck,
                           MatrixXd dk) {
  StateSpace K;
  K.A = std::move(ak);
  K.B = std::move(bk);
  K.C = std::move(ck);
  K.D = std::move(dk);
  K.Ts = P.Ts;
  if (!P.output_names.empty()) {
    K.input_names.assign(P.output_names.end() - s.np2, P.output_names.end());
  }
  if (!P.input_names.empty()) {
    K.output_names.assign(P.input_names.end() - s.m2, P.input_names.end());
  }
  return K;
}

const char* sb10fd_meaning(int info) {
  switch (info) {
    case 1:
      return "[A-jwI B2; C1 D12] lacks full column rank";
    case 2:
      return "[A-jwI B1; C2 D21] lacks full row rank";
    case 3:
      return "D12 lacks full column rank";
    case 4:
      return "D21 lacks full row rank";
    case 5:
      return "SVD did not converge";
    case 6:
      return "controller not admissible: gamma too small";
    case 7:
      return "X-Riccati equation not solved: gamma too small or numerical difficulties";
    case 8:
      return "Y-Riccati equation not solved: gamma too small or numerical difficulties";
    case 9:
      return "Im2 + Tu*D11HAT*Ty*D22 is singular";
    default:
      return "illegal argument";
  }
}

const char* sb10dd_meaning(int info) {
  switch (info) {
    case 1:
      return "[A-e^jt I B2; C1 D12] lacks full column rank";
    case 2:
      return "[A-e^jt I B1; C2 D21] lacks full row rank";
    case 3:
      return "D12 lacks full column rank";
    case 4:
      return "D21 lacks full row rank";
    case 5:
      return "controller not admissible: gamma too small";
    case 6:
      return "X-Riccati equation not solved: gamma too small or numerical difficulties";
    case 7:
      return "Z-Riccati equation not solved: gamma too small or numerical difficulties";
    case 8:
      return "Im2 + DKHAT*D22 is singular";
    case 9:
      return "SVD did not converge";
    default:
      return "illegal argument";
  }
}

/// SLICOT can return INFO = 0 for a gamma below the optimum with a controller that does not meet the
/// bound (seen with SB10FD of SLICOT 5.0): check closed-loop stability and the achieved norm, and treat a
/// violation as the solver failure it is.
void fill_achieved(const char* fn, const char* routine, HinfResult& r, const StateSpace& P, int ncon,
                   int nmeas) {
  const StateSpace cl = lft_lower(P, r.controller, ncon, nmeas);
  if (!is_stable(cl)) {
    throw std::runtime_error(std::string(fn) + ": SLICOT " + routine +
                             " returned INFO = 0 but the controller " +
                             "does not stabilize the plant (gamma = " + std::to_string(r.gamma) +
                             " is probably below the optimum)");
  }
  r.achieved_gamma = hinf_norm(cl);
  if (!(r.achieved_gamma < r.gamma * (1.0 + 1e-6))) {
    throw std::runtime_error(std::string(fn) + ": SLICOT " + routine + " returned INFO = 0 but the closed " +
                             "loop has ||Tzw||_inf = " + std::to_string(r.achieved_gamma) + " >= gamma = " +
                             std::to_string(r.gamma) + " (gamma is probably below the optimum)");
  }
}

}  // namespace

HinfResult hinf_continuous(const StateSpace& P, int ncon, int nmeas, double gamma) {
  constexpr const char* fn = "hinf_continuous";
  const Partition s = check_plant(fn, P, ncon, nmeas, gamma, false);
  const int n = s.n, m = s.m, np = s.np, m1 = s.m1, m2 = s.m2, np1 = s.np1, np2 = s.np2;
  // Minimum workspace per the SB10FD documentation.
  const int nd1 = np1 - m2, nd2 = m1 - np2;
  const int lw1 = (n + np1 + 1) * (n + m2) + std::max(3 * (n + m2) + n + np1, 5 * (n + m2));
  const int lw2 = (n + np2) * (n + m1 + 1) + std::max(3 * (n + np2) + n + m1, 5 * (n + np2));
  const int lw3 = m2 + np1 * np1 + std::max({np1 * std::max(n, m1), 3 * m2 + np1, 5 * m2});
  const int lw4 = np2 + m1 * m1 + std::max({std::max(n, np1) * m1, 3 * np2 + m1, 5 * np2});
  const int lw5 =
      2 * n * n + n * (m + np) +
      std::max({1, m * m + std::max(2 * m1, 3 * n * n + std::max(n * m, 10 * n * n + 12 * n + 5)),
                np * np + std::max(2 * np1, 3 * n * n + std::max(n * np, 10 * n * n + 12 * n + 5))});
  const int lw6 =
      2 * n * n + n * (m + np) +
      std::max(1, m2 * np2 + np2 * np2 + m2 * m2 +
                      std::max({nd1 * nd1 + std::max(2 * nd1, (nd1 + nd2) * np2),
                                nd2 * nd2 + std::max(2 * nd2, nd2 * m2), 3 * n,
                                n * (2 * np2 + m2) +
                                    std::max(2 * n * m2,
                                             m2 * np2 + std::max(m2 * m2 + 3 * m2,
                                                                 np2 * (2 * np2 + m2 + std::max(np2, n))))}));
  const int minwrk = n * m + np * (n + m) + m2 * m2 + np2 * np2 + std::max({1, lw1, lw2, lw3, lw4, lw5, lw6});
  const int ldwork = 2 * minwrk + 64 * (n + m + np);
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(std::max({2 * std::max({n, m1, np1, m2}), n * n, 1}) + 16);
  std::vector<int> bwork(2 * static_cast<std::size_t>(n));
  MatrixXd a = P.A, b = P.B, c = P.C, d = P.D;
  MatrixXd ak(n, n), bk(n, np2), ck(m2, n), dk(m2, np2);
  double rcond[4] = {0, 0, 0, 0};
  const double tol = 0.0;
  const int lda = detail::ld(n), ldc = detail::ld(np), ldck = detail::ld(m2);
  int info = 0;
  sb10fd_(&n, &m, &np, &ncon, &nmeas, &gamma, a.data(), &lda, b.data(), &lda, c.data(), &ldc, d.data(), &ldc,
          ak.data(), &lda, bk.data(), &lda, ck.data(), &ldck, dk.data(), &ldck, rcond, &tol, iwork.data(),
          dwork.data(), &ldwork, bwork.data(), &info);
  if (info != 0) detail::throw_slicot(fn, "SB10FD", info, sb10fd_meaning(info));
  HinfResult r;
  r.controller = make_controller(P, s, std::move(ak), std::move(bk), std::move(ck), std::move(dk));
  r.gamma = gamma;
  fill_achieved(fn, "SB10FD", r, P, ncon, nmeas);
  return r;
}

HinfResult hinf_discrete(const StateSpace& P, int ncon, int nmeas, double gamma) {
  constexpr const char* fn = "hinf_discrete";
  const Partition s = check_plant(fn, P, ncon, nmeas, gamma, true);
  const int n = s.n, m = s.m, np = s.np, m1 = s.m1, m2 = s.m2, np1 = s.np1, np2 = s.np2;
  // Minimum workspace per the SB10DD documentation.
  const int iwb = (n + np1 + 1) * (n + m2) + std::max(3 * (n + m2) + n + np1, 5 * (n + m2));
  const int iwc = (n + np2) * (n + m1 + 1) + std::max(3 * (n + np2) + n + m1, 5 * (n + np2));
  const int iwd = 13 * n * n + 2 * m * m + n * (8 * m + np2) + m1 * (m2 + np2) + 6 * n +
                  std::max({14 * n + 23, 16 * n, 2 * n + m, 3 * m});
  const int iwg = 13 * n * n + m * m + (8 * n + m + m2 + 2 * np2) * (m2 + np2) + 6 * n + n * (m + np2) +
                  std::max({14 * n + 23, 16 * n, 2 * n + m2 + np2, 3 * (m2 + np2)});
  const int minwrk = std::max({iwb, iwc, iwd, iwg});
  const int ldwork = 2 * minwrk + 64 * (n + m + np);
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(std::max({2 * std::max(m2, n), m, m2 + np2, n * n, 1}) + 16);
  std::vector<int> bwork(2 * static_cast<std::size_t>(n));
  MatrixXd a = P.A, b = P.B, c = P.C, d = P.D;
  MatrixXd ak(n, n), bk(n, np2), ck(m2, n), dk(m2, np2), x(n, n), z(n, n);
  double rcond[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  const double tol = 0.0;
  const int lda = detail::ld(n), ldc = detail::ld(np), ldck = detail::ld(m2);
  int info = 0;
  sb10dd_(&n, &m, &np, &ncon, &nmeas, &gamma, a.data(), &lda, b.data(), &lda, c.data(), &ldc, d.data(), &ldc,
          ak.data(), &lda, bk.data(), &lda, ck.data(), &ldck, dk.data(), &ldck, x.data(), &lda, z.data(),
          &lda, rcond, &tol, iwork.data(), dwork.data(), &ldwork, bwork.data(), &info);
  if (info != 0) detail::throw_slicot(fn, "SB10DD", info, sb10dd_meaning(info));
  HinfResult r;
  r.controller = make_controller(P, s, std::move(ak), std::move(bk), std::move(ck), std::move(dk));
  r.gamma = gamma;
  fill_achieved(fn, "SB10DD", r, P, ncon, nmeas);
  return r;
}

StateSpace lft_lower(const StateSpace& P, const StateSpace& K, int ncon, int nmeas) {
  constexpr const char* fn = "lft_lower";
  P.validate();
  K.validate();
  const int n = P.states(), nk = K.states();
  const int m1 = P.inputs() - ncon, np1 = P.outputs() - nmeas;
  if (ncon < 0 || m1 < 0 || nmeas < 0 || np1 < 0) {
    throw std::invalid_argument(std::string(fn) + ": ncon = " + std::to_string(ncon) +
                                ", nmeas = " + std::to_string(nmeas) + " do not fit the plant (" +
                                std::to_string(P.inputs()) + " inputs, " + std::to_string(P.outputs()) +
                                " outputs)");
  }
  if (K.inputs() != nmeas || K.outputs() != ncon) {
    throw std::invalid_argument(std::string(fn) + ": controller has " + std::to_string(K.inputs()) +
                                " inputs and " + std::to_string(K.outputs()) + " outputs, expected " +
                                std::to_string(nmeas) + " and " + std::to_string(ncon));
  }
  if (P.Ts != K.Ts) {
    throw std::invalid_argument(std::string(fn) + ": sample times differ (plant " + std::to_string(P.Ts) +
                                ", controller " + std::to_string(K.Ts) + ")");
  }
  const auto B1 = P.B.leftCols(m1), B2 = P.B.rightCols(ncon);
  const auto C1 = P.C.topRows(np1), C2 = P.C.bottomRows(nmeas);
  const auto D11 = P.D.topLeftCorner(np1, m1), D12 = P.D.topRightCorner(np1, ncon);
  const auto D21 = P.D.bottomLeftCorner(nmeas, m1), D22 = P.D.bottomRightCorner(nmeas, ncon);
  // u = Ck xk + Dk y,  y = C2 x + D21 w + D22 u  =>  (I - Dk D22) u = Dk C2 x + Ck xk + Dk D21 w.
  const MatrixXd Mu = MatrixXd::Identity(ncon, ncon) - K.D * D22;
  Eigen::FullPivLU<MatrixXd> lu(Mu);
  if (!lu.isInvertible()) {
    throw std::invalid_argument(std::string(fn) + ": I - Dk*D22 is singular (ill-posed loop)");
  }
  const MatrixXd Fx = lu.solve(K.D * C2), Fk = lu.solve(K.C), Fw = lu.solve(K.D * D21);
  const MatrixXd Gx = C2 + D22 * Fx, Gk = D22 * Fk, Gw = D21 + D22 * Fw;  // y in terms of x, xk, w
  StateSpace cl;
  cl.A.resize(n + nk, n + nk);
  cl.A << P.A + B2 * Fx, B2 * Fk, K.B * Gx, K.A + K.B * Gk;
  cl.B.resize(n + nk, m1);
  cl.B << B1 + B2 * Fw, K.B * Gw;
  cl.C.resize(np1, n + nk);
  cl.C << C1 + D12 * Fx, D12 * Fk;
  cl.D = D11 + D12 * Fw;
  cl.Ts = P.Ts;
  if (!P.input_names.empty()) cl.input_names.assign(P.input_names.begin(), P.input_names.begin() + m1);
  if (!P.output_names.empty()) cl.output_names.assign(P.output_names.begin(), P.output_names.begin() + np1);
  return cl;
}

double hinf_norm(const StateSpace& sys) {
  constexpr const char* fn = "hinf_norm";
  sys.validate();
  if (!is_stable(sys)) {
    throw std::invalid_argument(std::string(fn) +
                                ": the system is not stable; its H-infinity norm is infinite");
  }
  const int n = sys.states(), m = sys.inputs(), p = sys.outputs();
  if (m == 0 || p == 0) return 0.0;
  const char dico = sys.is_discrete() ? 'D' : 'C';
  const char jobe = 'I', equil = 'N', jobd = 'D';
  MatrixXd a = sys.A, b = sys.B, c = sys.C, d = sys.D;
  double e_dummy = 0.0;
  double fpeak[2] = {0.0, 1.0};
  double gpeak[2] = {0.0, 0.0};
  const double tol = 1e-10;
  const int minpm = std::min(p, m);
  // "Easily computable upper bound" from the AB13DD documentation, doubled.
  const int ldwork = 2 * std::max(1, 15 * n * n + p * p + m * m + (6 * n + 3) * (p + m) + 4 * p * m + n * m +
                                         22 * n + 7 * minpm) +
                     64;
  const int lcwork = 2 * std::max(1, (n + m) * (n + p) + 2 * minpm + std::max(p, m)) + 64;
  std::vector<double> dwork(ldwork);
  std::vector<std::complex<double>> cwork(lcwork);
  std::vector<int> iwork(std::max(1, n));
  const int lda = detail::ld(n), lde = 1, ldc = detail::ld(p);
  int info = 0;
  ab13dd_(&dico, &jobe, &equil, &jobd, &n, &m, &p, fpeak, a.data(), &lda, &e_dummy, &lde, b.data(), &lda,
          c.data(), &ldc, d.data(), &ldc, gpeak, &tol, iwork.data(), dwork.data(), &ldwork, cwork.data(),
          &lcwork, &info, 1, 1, 1, 1);
  if (info != 0) {
    const char* meaning = info == 1   ? "E is singular"
                          : info == 2 ? "QR/QZ algorithm did not converge"
                          : info == 3 ? "SVD did not converge"
                          : info == 4 ? "tolerance too small, no convergence"
                                      : "illegal argument";
    detail::throw_slicot(fn, "AB13DD", info, meaning);
  }
  // GPEAK is coded like FPEAK: GPEAK(2) = 0 means an infinite norm, otherwise the norm is GPEAK(1).
  if (gpeak[1] == 0.0) return std::numeric_limits<double>::infinity();
  return gpeak[0];
}

}  // namespace amb::numerics
