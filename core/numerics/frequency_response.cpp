#include "core/numerics/frequency_response.hpp"

#include <algorithm>
#include <complex>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/numerics/balancing.hpp"
#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {

using cd = std::complex<double>;

DiscreteFrequencyResponse::DiscreteFrequencyResponse(const StateSpace& s)
    : d_(s.D.size() == 0 ? Eigen::MatrixXd::Zero(s.outputs(), s.inputs()) : s.D), ts_(s.Ts) {
  if (s.states() == 0) return;
  const int n = s.states();
  // Scale first: the controllers here mix metres, volts and large gains, and an unscaled Schur form of
  // such a far-from-normal matrix loses the resolvent (the full-predictor TPF at L = 17 by a factor 4).
  const BalancedMatrix balanced = balance_matrix(s.A);
  const Eigen::VectorXd& scale = balanced.scale;
  t_ = balanced.A.cast<cd>();
  Eigen::MatrixXcd q(n, n);
  Eigen::VectorXcd w(n);
  std::vector<double> rwork(static_cast<std::size_t>(n));
  int sdim = 0, lwork = -1, info = 0;
  cd query;
  zgees_("V", "N", nullptr, &n, t_.data(), &n, &sdim, w.data(), q.data(), &n, &query, &lwork, rwork.data(),
         nullptr, &info, 1, 1);
  lwork = std::max(1, static_cast<int>(query.real()));
  std::vector<cd> work(static_cast<std::size_t>(lwork));
  zgees_("V", "N", nullptr, &n, t_.data(), &n, &sdim, w.data(), q.data(), &n, work.data(), &lwork,
         rwork.data(), nullptr, &info, 1, 1);
  if (info != 0) throw std::runtime_error("frequency response: ZGEES failed, INFO = " + std::to_string(info));
  qhb_ = q.adjoint() * (scale.cwiseInverse().asDiagonal() * s.B).cast<cd>();
  cq_ = (s.C * scale.asDiagonal()).cast<cd>() * q;
  work_.resize(qhb_.rows(), qhb_.cols());
  shifted_.resize(t_.rows(), t_.cols());
}

bool DiscreteFrequencyResponse::evaluate(double frequency_hz, Eigen::MatrixXcd& out) {
  const cd z = std::polar(1.0, 2.0 * std::numbers::pi * frequency_hz * ts_);
  out = d_.cast<cd>();
  if (t_.size() == 0) return true;
  shifted_ = -t_;
  shifted_.diagonal().array() += z;
  const double scale = std::max(1.0, shifted_.cwiseAbs().maxCoeff());
  if (shifted_.diagonal().cwiseAbs().minCoeff() <= 1e-13 * scale) return false;
  work_ = shifted_.triangularView<Eigen::Upper>().solve(qhb_);
  out.noalias() += cq_ * work_;
  return true;
}

}  // namespace amb::numerics
