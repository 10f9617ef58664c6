#include "core/numerics/regulator_equations.hpp"

#include <algorithm>
#include <complex>
#include <sstream>
#include <stdexcept>
#include <string>

#include "core/numerics/slicot_detail.hpp"
#include "core/numerics/sylvester.hpp"
#include "core/util/error.hpp"

namespace amb::numerics {
namespace {

using Eigen::MatrixXd;

std::string exosystem_eigenvalues(const Eigen::Ref<const MatrixXd>& S) {
  const Eigen::VectorXcd ev = S.eigenvalues();
  std::ostringstream os;
  os.precision(6);
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    if (i > 0) os << ", ";
    os << ev[i].real() << (ev[i].imag() < 0 ? " - " : " + ") << std::abs(ev[i].imag()) << "i";
  }
  return os.str();
}

}  // namespace

RegulatorEquationsSolution solve_regulator_equations(
    const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
    const Eigen::Ref<const MatrixXd>& P, const Eigen::Ref<const MatrixXd>& S,
    const Eigen::Ref<const MatrixXd>& C, const Eigen::Ref<const MatrixXd>& D,
    const Eigen::Ref<const MatrixXd>& Q, double rank_tolerance) {
  const char* fn = "solve_regulator_equations";
  detail::require_square(fn, "A", A);
  detail::require_square(fn, "S", S);
  const long n = A.rows(), m = B.cols(), s = S.rows();
  detail::require_shape(fn, "B", B, n, -1, "(n x m)");
  detail::require_shape(fn, "P", P, n, s, "(n x s: rows of A, columns of S)");
  detail::require_shape(fn, "C", C, m, n, "(m x n: as many regulated outputs as inputs)");
  detail::require_shape(fn, "D", D, m, m, "(m x m)");
  detail::require_shape(fn, "Q", Q, m, s, "(m x s)");
  for (const auto& [name, M] : {std::pair<const char*, const Eigen::Ref<const MatrixXd>*>{"A", &A},
                                {"B", &B},
                                {"P", &P},
                                {"S", &S},
                                {"C", &C},
                                {"D", &D},
                                {"Q", &Q}}) {
    detail::require_finite(fn, name, *M);
  }
  if (!(rank_tolerance > 0.0 && rank_tolerance < 1.0)) {
    throw std::invalid_argument(std::string(fn) + ": rank_tolerance = " + std::to_string(rank_tolerance) +
                                ": must be in (0, 1)");
  }
  const MatrixXd minus_A = -A;
  // (4.13a) as a Sylvester equation per right-hand side: Pi_0 for P, Pi_ij for B E_ij.
  auto sylvester = [&](const MatrixXd& rhs) {
    try {
      return solve_sylvester(minus_A, S, rhs);
    } catch (const std::runtime_error& e) {
      throw ConfigError(
          std::string("the regulator equations (4.13) have no solution: an exosystem eigenvalue (") +
          exosystem_eigenvalues(S) + ") is a pole of the plant (" + e.what() + ")");
    }
  };
  const MatrixXd Pi0 = sylvester(P);
  const long N = m * s;
  std::vector<MatrixXd> Pi_ij(static_cast<std::size_t>(N));
  MatrixXd M(N, N);  // column (i + j m) = vec(C Pi_ij + D E_ij)
  for (long j = 0; j < s; ++j) {
    for (long i = 0; i < m; ++i) {
      const long k = i + j * m;
      MatrixXd E = MatrixXd::Zero(m, s);
      E(i, j) = 1.0;
      Pi_ij[static_cast<std::size_t>(k)] = sylvester(B * E);
      const MatrixXd r = C * Pi_ij[static_cast<std::size_t>(k)] + D * E;
      M.col(k) = Eigen::Map<const Eigen::VectorXd>(r.data(), N);
    }
  }
  const MatrixXd r0 = -(C * Pi0 + Q);
  const Eigen::VectorXd rhs = Eigen::Map<const Eigen::VectorXd>(r0.data(), N);
  // Solvability: the map Gam -> C Pi(Gam) + D Gam must be invertible. Its smallest singular value is
  // measured against the size of the terms it is made of (||C|| max ||Pi_ij|| + ||D||): at a transmission
  // zero the terms cancel to rounding, elsewhere they do not.
  double term_scale = D.norm();
  double pi_max = 0.0;
  for (const MatrixXd& X : Pi_ij) pi_max = std::max(pi_max, X.norm());
  term_scale += C.norm() * pi_max;
  const Eigen::JacobiSVD<MatrixXd> svd(M);
  const Eigen::VectorXd sv = svd.singularValues();
  const double sigma_min = sv.size() > 0 ? sv[sv.size() - 1] : 0.0;
  const double cond = term_scale > 0.0 ? sigma_min / term_scale : 0.0;
  if (!(cond > rank_tolerance)) {
    std::ostringstream os;
    os.precision(4);
    os << "the regulator equations (4.13) have no solution: an exosystem eigenvalue ("
       << exosystem_eigenvalues(S)
       << ") is a transmission zero of the plant from the inputs to the regulated outputs (smallest singular "
          "value "
       << sigma_min << " against terms of size " << term_scale << ", ratio " << cond << " below "
       << rank_tolerance << ")";
    throw ConfigError(os.str());
  }
  const Eigen::VectorXd g = M.colPivHouseholderQr().solve(rhs);
  RegulatorEquationsSolution sol;
  sol.conditioning = cond;
  sol.Gam = Eigen::Map<const MatrixXd>(g.data(), m, s);
  sol.Pi = Pi0;
  for (long k = 0; k < N; ++k) sol.Pi += g[k] * Pi_ij[static_cast<std::size_t>(k)];
  // Relative to the size of the terms of each equation.
  const double pi = sol.Pi.norm(), gam = sol.Gam.norm();
  const double scale_a = std::max(pi * S.norm() + A.norm() * pi + B.norm() * gam + P.norm(), 1e-300);
  const double scale_b = std::max(C.norm() * pi + D.norm() * gam + Q.norm(), 1e-300);
  sol.residual = std::max((sol.Pi * S - A * sol.Pi - B * sol.Gam - P).norm() / scale_a,
                          (C * sol.Pi + D * sol.Gam + Q).norm() / scale_b);
  return sol;
}

}  // namespace amb::numerics
