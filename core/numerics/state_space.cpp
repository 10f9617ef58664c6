#include "core/numerics/state_space.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/numerics/slicot_detail.hpp"

namespace amb::numerics {
namespace {

using detail::shape;

void require_rows(const char* name, const Eigen::MatrixXd& M, long rows, const char* ref_name,
                  const Eigen::MatrixXd& ref) {
  if (M.rows() != rows) {
    throw std::invalid_argument("StateSpace: " + std::string(name) + " is " + shape(M) + ", expected " +
                                std::to_string(rows) + " rows to match " + ref_name + " (" + shape(ref) +
                                ")");
  }
}

void require_cols(const char* name, const Eigen::MatrixXd& M, long cols, const char* ref_name,
                  const Eigen::MatrixXd& ref) {
  if (M.cols() != cols) {
    throw std::invalid_argument("StateSpace: " + std::string(name) + " is " + shape(M) + ", expected " +
                                std::to_string(cols) + " columns to match " + ref_name + " (" + shape(ref) +
                                ")");
  }
}

void require_names(const char* name, const std::vector<std::string>& names, int expected) {
  if (!names.empty() && static_cast<int>(names.size()) != expected) {
    throw std::invalid_argument("StateSpace: " + std::string(name) + " has " + std::to_string(names.size()) +
                                " entries, expected " + std::to_string(expected) + " (or none)");
  }
}

Eigen::VectorXcd eigenvalues(const char* fn, const Eigen::Ref<const Eigen::MatrixXd>& A) {
  detail::require_square(fn, "A", A);
  detail::require_finite(fn, "A", A);
  Eigen::EigenSolver<Eigen::MatrixXd> solver(A, /*computeEigenvectors=*/false);
  if (solver.info() != Eigen::Success) {
    throw std::runtime_error(std::string(fn) + ": eigenvalue computation did not converge");
  }
  return solver.eigenvalues();
}

}  // namespace

void StateSpace::validate() const {
  if (A.rows() != A.cols()) {
    throw std::invalid_argument("StateSpace: A is " + shape(A) + ", expected square");
  }
  require_rows("B", B, A.rows(), "A", A);
  require_cols("C", C, A.cols(), "A", A);
  require_rows("D", D, C.rows(), "C", C);
  require_cols("D", D, B.cols(), "B", B);
  const char* names[] = {"A", "B", "C", "D"};
  const Eigen::MatrixXd* mats[] = {&A, &B, &C, &D};
  for (int i = 0; i < 4; ++i) {
    if (!mats[i]->allFinite()) {
      throw std::invalid_argument("StateSpace: " + std::string(names[i]) + " has non-finite entries");
    }
  }
  if (!std::isfinite(Ts) || Ts < 0.0) {
    throw std::invalid_argument("StateSpace: Ts = " + std::to_string(Ts) + ": must be >= 0 (0 = continuous)");
  }
  require_names("input_names", input_names, inputs());
  require_names("output_names", output_names, outputs());
  require_names("state_names", state_names, states());
}

StateSpace series(const StateSpace& first, const StateSpace& second) {
  first.validate();
  second.validate();
  if (second.inputs() != first.outputs()) {
    throw std::invalid_argument("series: second has " + std::to_string(second.inputs()) +
                                " inputs, expected " + std::to_string(first.outputs()) +
                                " to match the outputs of first");
  }
  if (first.Ts != second.Ts) {
    throw std::invalid_argument("series: sample times differ (" + std::to_string(first.Ts) + " vs " +
                                std::to_string(second.Ts) + ")");
  }
  const int n1 = first.states(), n2 = second.states();
  StateSpace out;
  out.A = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2);
  out.A.topLeftCorner(n1, n1) = first.A;
  out.A.bottomLeftCorner(n2, n1) = second.B * first.C;
  out.A.bottomRightCorner(n2, n2) = second.A;
  out.B.resize(n1 + n2, first.inputs());
  out.B << first.B, second.B * first.D;
  out.C.resize(second.outputs(), n1 + n2);
  out.C << second.D * first.C, second.C;
  out.D = second.D * first.D;
  out.Ts = first.Ts;
  out.input_names = first.input_names;
  out.output_names = second.output_names;
  if (!first.state_names.empty() && !second.state_names.empty()) {
    out.state_names = first.state_names;
    out.state_names.insert(out.state_names.end(), second.state_names.begin(), second.state_names.end());
  }
  return out;
}

StateSpace feedback_static(const StateSpace& plant, const Eigen::Ref<const Eigen::MatrixXd>& K) {
  plant.validate();
  detail::require_shape("feedback_static", "K", K, plant.inputs(), plant.outputs(),
                        "(inputs x outputs of the plant)");
  if (plant.D.size() > 0 && plant.D.cwiseAbs().maxCoeff() != 0.0) {
    throw std::invalid_argument("feedback_static: plant D must be zero");
  }
  StateSpace out = plant;
  out.A = plant.A - plant.B * K * plant.C;
  return out;
}

Eigen::MatrixXd dc_gain(const StateSpace& sys) {
  sys.validate();
  const int n = sys.states();
  const Eigen::MatrixXd M =
      sys.is_discrete() ? Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n) - sys.A) : Eigen::MatrixXd(-sys.A);
  if (n == 0) return sys.D;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(M);
  if (!lu.isInvertible()) {
    throw std::runtime_error("dc_gain: the system has a pole at s = 0 (z = 1); DC gain is infinite");
  }
  return sys.C * lu.solve(sys.B) + sys.D;
}

double spectral_abscissa(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const Eigen::VectorXcd ev = eigenvalues("spectral_abscissa", A);
  if (ev.size() == 0) return -std::numeric_limits<double>::infinity();
  return ev.real().maxCoeff();
}

double spectral_radius(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const Eigen::VectorXcd ev = eigenvalues("spectral_radius", A);
  if (ev.size() == 0) return 0.0;
  return ev.cwiseAbs().maxCoeff();
}

bool is_hurwitz(const Eigen::Ref<const Eigen::MatrixXd>& A) { return spectral_abscissa(A) < 0.0; }

bool is_schur(const Eigen::Ref<const Eigen::MatrixXd>& A) { return spectral_radius(A) < 1.0; }

bool is_stable(const StateSpace& sys) { return sys.is_discrete() ? is_schur(sys.A) : is_hurwitz(sys.A); }

}  // namespace amb::numerics
