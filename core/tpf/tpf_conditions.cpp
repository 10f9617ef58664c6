#include "core/tpf/tpf_conditions.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace amb::tpf {
namespace {

void check_shapes(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                  const Eigen::Ref<const Eigen::MatrixXd>& W) {
  const auto dims = [](const Eigen::Ref<const Eigen::MatrixXd>& M) {
    return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
  };
  if (A.rows() != A.cols() || A.rows() == 0) {
    throw std::invalid_argument("tpf conditions: A is " + dims(A) + ", must be square and non-empty");
  }
  if (B.rows() != A.rows() || B.cols() == 0) {
    throw std::invalid_argument("tpf conditions: B is " + dims(B) + ", expected " + std::to_string(A.rows()) +
                                " rows to match A (" + dims(A) + ")");
  }
  if (W.rows() != A.rows() || W.cols() != A.cols()) {
    throw std::invalid_argument("tpf conditions: W is " + dims(W) + ", expected " + dims(A) + " like A");
  }
  if (!A.allFinite() || !B.allFinite() || !W.allFinite()) {
    throw std::invalid_argument("tpf conditions: A, B or W has non-finite entries");
  }
}

double min_eigenvalue(const Eigen::MatrixXd& S) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (S + S.transpose()), Eigen::EigenvaluesOnly)
      .eigenvalues()(0);
}

double relative(double value, double scale) { return scale > 0.0 ? value / scale : value; }

}  // namespace

double tpf_delay_term(double alpha, double omega, double delay_s) {
  return linearise_tpf_delay_term(alpha, omega, delay_s).f;
}

DelayTermLinearisation linearise_tpf_delay_term(double alpha, double omega, double delay_s) {
  const double e1 = std::exp(omega * delay_s);
  const double h1 = e1 * e1 - e1;
  const double h2 = 2.0 * e1 * e1 - e1;
  const double a3 = alpha * alpha * alpha;
  DelayTermLinearisation t;
  t.f = a3 * delay_s * h1 / omega;
  t.df_dalpha = 3.0 * alpha * alpha * delay_s * h1 / omega;
  t.df_ddelay = a3 * h1 / omega + a3 * delay_s * h2;
  t.df_domega = a3 * delay_s / omega * (delay_s * h2 - h1 / omega);
  return t;
}

double TpfConditionMargins::min() const { return std::min({a, b, c}); }

bool TpfConditionMargins::satisfied() const { return w > 0.0 && a >= -kTolerance && b > 0.0 && c > 0.0; }

TpfConditionMargins tpf_condition_margins(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                          const Eigen::Ref<const Eigen::MatrixXd>& B,
                                          const Eigen::Ref<const Eigen::MatrixXd>& W, double alpha,
                                          double omega, double delay_s) {
  check_shapes(A, B, W);
  const Eigen::MatrixXd Ws = 0.5 * (W + W.transpose());
  const Eigen::VectorXd w_eig =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Ws, Eigen::EigenvaluesOnly).eigenvalues();
  TpfConditionMargins m;
  m.w = w_eig(w_eig.size() - 1) > 0.0 ? w_eig(0) / w_eig(w_eig.size() - 1) : -1.0;
  const Eigen::LLT<Eigen::MatrixXd> llt(Ws);
  if (m.w <= 0.0 || llt.info() != Eigen::Success) {
    m.w = std::min(m.w, 0.0);
    m.a = m.b = m.c = -1.0;
    return m;
  }
  // In the coordinates x = L z with W = L L' (Cholesky), W becomes I and each condition becomes an
  // eigenvalue bound on A_z = L^-1 A L and B_z = L^-1 B (congruence keeps the signs of the eigenvalues).
  const Eigen::MatrixXd L = llt.matrixL();
  const Eigen::MatrixXd Az = llt.matrixL().solve(A * L);
  const Eigen::MatrixXd Bz = llt.matrixL().solve(B);
  const Eigen::MatrixXd BBt = Bz * Bz.transpose();
  const Eigen::MatrixXd AW = Az + Az.transpose();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(A.rows(), A.rows());
  const double f = tpf_delay_term(alpha, omega, delay_s);
  const auto norm2 = [](const Eigen::MatrixXd& S) {
    return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S, Eigen::EigenvaluesOnly)
        .eigenvalues()
        .cwiseAbs()
        .maxCoeff();
  };
  m.a = relative(min_eigenvalue(alpha * I - BBt), alpha + norm2(BBt));           // (4.9a)
  m.b = relative(min_eigenvalue(omega * I - AW), omega + norm2(AW));             // (4.9b)
  m.c = relative(min_eigenvalue(BBt - AW - f * I), norm2(BBt) + norm2(AW) + f);  // (4.9c)
  return m;
}

bool verify_tpf_conditions(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B,
                           const Eigen::Ref<const Eigen::MatrixXd>& W, double alpha, double omega,
                           double delay_s, double* margin) {
  if (!(alpha > 0.0) || !(omega > 0.0) || !(delay_s >= 0.0) || !std::isfinite(alpha) ||
      !std::isfinite(omega) || !std::isfinite(delay_s)) {
    check_shapes(A, B, W);
    if (margin != nullptr) *margin = -1.0;
    return false;
  }
  const TpfConditionMargins m = tpf_condition_margins(A, B, W, alpha, omega, delay_s);
  if (margin != nullptr) *margin = m.min();
  return m.satisfied();
}

Eigen::MatrixXd tpf_gain(const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const Eigen::Ref<const Eigen::MatrixXd>& W) {
  if (W.rows() != W.cols() || B.rows() != W.rows()) {
    throw std::invalid_argument("tpf_gain: B has " + std::to_string(B.rows()) + " rows, W is " +
                                std::to_string(W.rows()) + "x" + std::to_string(W.cols()));
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (W + W.transpose()));
  if (llt.info() != Eigen::Success) throw std::invalid_argument("tpf_gain: W is not positive definite");
  return -llt.solve(B).transpose();  // W symmetric: (W^-1 B)' = B' W^-1
}

}  // namespace amb::tpf
