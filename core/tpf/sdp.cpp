#include "core/tpf/sdp.hpp"

#include <sdpa_call.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace amb::tpf {
namespace {

std::string shape(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
}

void check_finite(const Eigen::Ref<const Eigen::MatrixXd>& M, const std::string& where) {
  if (!M.allFinite()) throw std::invalid_argument(where + ": matrix has non-finite entries");
}

void check_symmetric(const Eigen::Ref<const Eigen::MatrixXd>& M, int size, const std::string& where) {
  if (M.rows() != size || M.cols() != size) {
    throw std::invalid_argument(where + ": matrix is " + shape(M) + ", expected " + std::to_string(size) +
                                "x" + std::to_string(size));
  }
  check_finite(M, where);
  const double scale = std::max(1.0, M.cwiseAbs().maxCoeff());
  if ((M - M.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) {
    throw std::invalid_argument(where + ": matrix is not symmetric");
  }
}

// Index of the upper-triangle coordinate (i, j), i <= j, of an n x n symmetric matrix, row by row.
int upper_index(int n, int i, int j) { return i * n - i * (i - 1) / 2 + (j - i); }

SdpStatus status_from_phase(SDPA::PhaseType phase) {
  // SDPA 7 names "primal" the problem in the matrix Y and "dual" the one in the free variables x, which
  // is ours: pUNBD (the Y problem unbounded) means our LMIs are infeasible, dUNBD our objective unbounded.
  // (Checked by tests/tpf/sdp_test.cpp.)
  switch (phase) {
    case SDPA::pdOPT:
      return SdpStatus::kOptimal;
    case SDPA::dFEAS:
    case SDPA::pdFEAS:
      return SdpStatus::kFeasible;
    case SDPA::pUNBD:
    case SDPA::pFEAS_dINF:
    case SDPA::pdINF:
      return SdpStatus::kInfeasible;
    case SDPA::dUNBD:
    case SDPA::pINF_dFEAS:
      return SdpStatus::kUnbounded;
    default:
      return SdpStatus::kSolverFailed;
  }
}

// SDPA reports some conditions by writing to std::cout; keep them for SdpResult::messages instead.
class CoutCapture {
 public:
  CoutCapture() : old_(std::cout.rdbuf(buffer_.rdbuf())) {}
  ~CoutCapture() { std::cout.rdbuf(old_); }
  CoutCapture(const CoutCapture&) = delete;
  CoutCapture& operator=(const CoutCapture&) = delete;
  CoutCapture(CoutCapture&&) = delete;
  CoutCapture& operator=(CoutCapture&&) = delete;
  std::string text() const { return buffer_.str(); }

 private:
  std::ostringstream buffer_;
  std::streambuf* old_;
};

// Releases SDPA's internal storage even when an exception leaves solve() early.
struct SdpaDeleter {
  void operator()(SDPA* p) const {
    p->terminate();
    delete p;
  }
};

}  // namespace

const char* to_string(SdpStatus status) {
  switch (status) {
    case SdpStatus::kOptimal:
      return "optimal";
    case SdpStatus::kFeasible:
      return "feasible (not optimal)";
    case SdpStatus::kInfeasible:
      return "infeasible";
    case SdpStatus::kUnbounded:
      return "unbounded";
    case SdpStatus::kSolverFailed:
      return "solver failed";
  }
  return "unknown";
}

SymmetricAffine::SymmetricAffine(int size, std::string name)
    : size_(size), name_(std::move(name)), constant_(Eigen::MatrixXd::Zero(size, size)) {
  if (size < 1)
    throw std::invalid_argument("LMI " + name_ + ": size " + std::to_string(size) + " must be >= 1");
}

SymmetricAffine& SymmetricAffine::add_constant(const Eigen::Ref<const Eigen::MatrixXd>& F0) {
  check_symmetric(F0, size_, "LMI " + name_ + ", constant term");
  constant_ += 0.5 * (F0 + F0.transpose());
  return *this;
}

SymmetricAffine& SymmetricAffine::add_scalar(ScalarVar x, const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const std::string where = "LMI " + name_ + ", scalar term " + std::to_string(x.index);
  if (x.index < 0) throw std::invalid_argument(where + ": invalid variable handle");
  check_symmetric(M, size_, where);
  scalar_terms_.push_back({x.index, 0.5 * (M + M.transpose())});
  return *this;
}

SymmetricAffine& SymmetricAffine::add_congruence(SymmetricVar X, const Eigen::Ref<const Eigen::MatrixXd>& L,
                                                 const Eigen::Ref<const Eigen::MatrixXd>& R) {
  const std::string where = "LMI " + name_ + ", matrix term " + std::to_string(X.index);
  if (X.index < 0 || X.size < 1) throw std::invalid_argument(where + ": invalid variable handle");
  for (const auto* M : {&L, &R}) {
    if (M->rows() != size_ || M->cols() != X.size) {
      throw std::invalid_argument(where + ": factor is " + shape(*M) + ", expected " + std::to_string(size_) +
                                  "x" + std::to_string(X.size));
    }
    check_finite(*M, where);
  }
  congruence_terms_.push_back({X.index, L, R});
  return *this;
}

SymmetricAffine& SymmetricAffine::add_matrix(SymmetricVar X, double c) {
  if (X.size != size_) {
    throw std::invalid_argument("LMI " + name_ + ": add_matrix needs a " + std::to_string(size_) + "x" +
                                std::to_string(size_) + " variable, got size " + std::to_string(X.size));
  }
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(size_, size_);
  return add_congruence(X, 0.5 * c * I, I);
}

Eigen::MatrixXd SymmetricAffine::evaluate(const std::vector<double>& scalars,
                                          const std::vector<Eigen::MatrixXd>& matrices) const {
  Eigen::MatrixXd F = constant_;
  for (const auto& t : scalar_terms_) F += scalars.at(static_cast<std::size_t>(t.var)) * t.M;
  for (const auto& t : congruence_terms_) {
    const Eigen::MatrixXd LXR = t.L * matrices.at(static_cast<std::size_t>(t.var)) * t.R.transpose();
    F += LXR + LXR.transpose();
  }
  return F;
}

ScalarVar LmiProblem::add_scalar() {
  objective_.push_back(0.0);
  return ScalarVar{static_cast<int>(objective_.size()) - 1};
}

SymmetricVar LmiProblem::add_symmetric(int n) {
  if (n < 1)
    throw std::invalid_argument("LmiProblem::add_symmetric: size " + std::to_string(n) + " must be >= 1");
  matrix_sizes_.push_back(n);
  return SymmetricVar{static_cast<int>(matrix_sizes_.size()) - 1, n};
}

void LmiProblem::add_lmi(const SymmetricAffine& F, double margin) {
  if (!std::isfinite(margin)) throw std::invalid_argument("LMI " + F.name() + ": margin is not finite");
  for (const auto& t : F.scalar_terms_) {
    if (t.var >= scalar_count()) {
      throw std::invalid_argument("LMI " + F.name() + ": scalar variable " + std::to_string(t.var) +
                                  " does not belong to this problem");
    }
  }
  for (const auto& t : F.congruence_terms_) {
    if (t.var >= matrix_count() || matrix_sizes_[static_cast<std::size_t>(t.var)] != t.L.cols()) {
      throw std::invalid_argument("LMI " + F.name() + ": matrix variable " + std::to_string(t.var) +
                                  " does not belong to this problem");
    }
  }
  lmis_.push_back(F);
  margins_.push_back(margin);
}

void LmiProblem::set_objective(ScalarVar x, double coefficient) {
  if (x.index < 0 || x.index >= scalar_count() || !std::isfinite(coefficient)) {
    throw std::invalid_argument("LmiProblem::set_objective: bad variable " + std::to_string(x.index) +
                                " or coefficient " + std::to_string(coefficient));
  }
  objective_[static_cast<std::size_t>(x.index)] = coefficient;
}

void LmiProblem::clear_objective() { std::fill(objective_.begin(), objective_.end(), 0.0); }

int LmiProblem::sdpa_variable_count() const {
  int count = scalar_count();
  for (int n : matrix_sizes_) count += n * (n + 1) / 2;
  return count;
}

SdpResult LmiProblem::solve(const SdpOptions& options) const {
  if (lmis_.empty()) throw std::invalid_argument("LmiProblem::solve: no LMI was added");
  const int m = sdpa_variable_count();
  std::vector<int> matrix_offset(matrix_sizes_.size());
  {
    int offset = scalar_count();
    for (std::size_t k = 0; k < matrix_sizes_.size(); ++k) {
      matrix_offset[k] = offset;
      offset += matrix_sizes_[k] * (matrix_sizes_[k] + 1) / 2;
    }
  }

  // Coefficient matrices of every block, keyed by SDPA variable number (1-based; 0 is -F_0).
  std::vector<std::map<int, Eigen::MatrixXd>> blocks(lmis_.size());
  std::vector<bool> used(static_cast<std::size_t>(m) + 1, false);
  for (std::size_t b = 0; b < lmis_.size(); ++b) {
    const SymmetricAffine& F = lmis_[b];
    const int N = F.size();
    auto& coef = blocks[b];
    auto add = [&](int k, const Eigen::MatrixXd& M) {
      auto it = coef.find(k);
      if (it == coef.end()) {
        coef.emplace(k, M);
      } else {
        it->second += M;
      }
    };
    add(0, -(F.constant_ - margins_[b] * Eigen::MatrixXd::Identity(N, N)));
    for (const auto& t : F.scalar_terms_) add(1 + t.var, t.M);
    for (const auto& t : F.congruence_terms_) {
      const int n = static_cast<int>(t.L.cols());
      for (int i = 0; i < n; ++i) {
        for (int j = i; j < n; ++j) {
          // L E_ij R' + R E_ij L' for the basis element E_ij of the symmetric matrices.
          Eigen::MatrixXd M = t.L.col(i) * t.R.col(j).transpose();
          if (i != j) M += t.L.col(j) * t.R.col(i).transpose();
          add(1 + matrix_offset[static_cast<std::size_t>(t.var)] + upper_index(n, i, j), M + M.transpose());
        }
      }
    }
    if (options.normalise_blocks) {
      double scale = 0.0;
      for (const auto& [k, M] : coef) {
        if (k > 0) scale = std::max(scale, M.cwiseAbs().maxCoeff());
      }
      if (scale > 0.0) {
        for (auto& [k, M] : coef) M /= scale;
      }
    }
    for (const auto& [k, M] : coef) {
      if (k > 0 && M.cwiseAbs().maxCoeff() > 0.0) used[static_cast<std::size_t>(k)] = true;
    }
  }
  for (int k = 1; k <= m; ++k) {
    const bool in_objective = k <= scalar_count() && objective_[static_cast<std::size_t>(k - 1)] != 0.0;
    if (!used[static_cast<std::size_t>(k)] && !in_objective) {
      throw std::invalid_argument("LmiProblem::solve: decision variable " + std::to_string(k) +
                                  " appears in no LMI and not in the objective");
    }
  }

  CoutCapture capture;
  std::unique_ptr<SDPA, SdpaDeleter> sdpa(new SDPA());
  sdpa->setDisplay(options.display);
  sdpa->setResultFile(nullptr);
  sdpa->setParameterType(options.stable_parameters ? SDPA::PARAMETER_STABLE_BUT_SLOW
                                                   : SDPA::PARAMETER_DEFAULT);
  sdpa->setParameterMaxIteration(options.max_iterations);
  sdpa->setParameterEpsilonStar(options.epsilon);
  sdpa->setParameterEpsilonDash(options.epsilon);
  sdpa->setParameterLambdaStar(options.lambda_star);
  sdpa->setNumThreads(1);
  sdpa->inputConstraintNumber(m);
  sdpa->inputBlockNumber(static_cast<int>(lmis_.size()));
  for (std::size_t b = 0; b < lmis_.size(); ++b) {
    sdpa->inputBlockSize(static_cast<int>(b) + 1, lmis_[b].size());
    sdpa->inputBlockType(static_cast<int>(b) + 1, SDPA::SDP);
  }
  sdpa->initializeUpperTriangleSpace();
  for (int k = 1; k <= scalar_count(); ++k) sdpa->inputCVec(k, objective_[static_cast<std::size_t>(k - 1)]);
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    for (const auto& [k, M] : blocks[b]) {
      for (int j = 0; j < M.cols(); ++j) {
        for (int i = 0; i <= j; ++i) {
          if (M(i, j) != 0.0) sdpa->inputElement(k, static_cast<int>(b) + 1, i + 1, j + 1, M(i, j));
        }
      }
    }
  }
  sdpa->initializeUpperTriangle();
  sdpa->initializeSolve();
  sdpa->solve();

  SdpResult result;
  result.status = status_from_phase(sdpa->getPhaseValue());
  char phase[64] = {};
  sdpa->getPhaseString(phase);
  result.phase = phase;
  result.phase.erase(result.phase.find_last_not_of(' ') + 1);
  result.primal_objective = sdpa->getPrimalObj();
  result.dual_objective = sdpa->getDualObj();
  result.iterations = sdpa->getIteration();
  result.relative_gap =
      std::abs(result.primal_objective - result.dual_objective) /
      std::max(1.0, 0.5 * (std::abs(result.primal_objective) + std::abs(result.dual_objective)));
  // SDPA stops with pdFEAS when its step length collapses just short of epsilonStar; a gap that small is
  // an optimum for every use here.
  if (result.status == SdpStatus::kFeasible && result.relative_gap < 100.0 * options.epsilon) {
    result.status = SdpStatus::kOptimal;
  }
  result.messages = capture.text();

  const double* y = sdpa->getResultXVec();
  result.scalars.assign(y, y + scalar_count());
  for (std::size_t k = 0; k < matrix_sizes_.size(); ++k) {
    const int n = matrix_sizes_[k];
    Eigen::MatrixXd X(n, n);
    for (int i = 0; i < n; ++i) {
      for (int j = i; j < n; ++j) X(i, j) = X(j, i) = y[matrix_offset[k] + upper_index(n, i, j)];
    }
    result.matrices.push_back(std::move(X));
  }
  for (std::size_t b = 0; b < lmis_.size(); ++b) {
    const Eigen::MatrixXd F = lmis_[b].evaluate(result.scalars, result.matrices) -
                              margins_[b] * Eigen::MatrixXd::Identity(lmis_[b].size(), lmis_[b].size());
    result.lmi_min_eigenvalues.push_back(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(F).eigenvalues()(0));
  }
  return result;
}

}  // namespace amb::tpf
