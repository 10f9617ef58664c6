#pragma once
// Linear matrix inequalities solved as a semidefinite program by SDPA 7.3 (its C++ library API).
//
// Decision variables are real scalars x_s and real symmetric matrices X_k (n_k x n_k). An LMI is a
// symmetric matrix-valued affine function of them that must be positive semidefinite, optionally with a
// margin:
//
//   F(x, X) = F0 + sum_s x_s M_s + sum_t (L_t X_k(t) R_t' + R_t X_k(t) L_t')  >=  margin * I
//
//   | matrix | rows | cols   |
//   |--------|------|--------|
//   | F0     | N    | N      |   symmetric (checked)
//   | M_s    | N    | N      |   symmetric (checked)
//   | L_t    | N    | n_k    |
//   | R_t    | N    | n_k    |
//
// The objective, minimised, is linear in the scalars: sum_s c_s x_s.
//
// Mapping to SDPA's standard form (minimise c'y subject to sum_k F_k y_k - F_0 >= 0): y holds the scalars
// followed by the upper-triangle coordinates of every matrix variable in the basis E_ii = e_i e_i',
// E_ij = e_i e_j' + e_j e_i' (i < j); each LMI is one SDPA block. Reference: K. Fujisawa, M. Fukuda,
// K. Kobayashi, M. Kojima, K. Nakata, M. Nakata, M. Yamashita, "SDPA (SemiDefinite Programming
// Algorithm) User's Manual - Version 7", Research Report B-448, Tokyo Institute of Technology.
//
// Errors: a malformed term (wrong shape, non-finite or non-symmetric matrix, unknown variable) throws
// std::invalid_argument naming the LMI and the term. solve() never throws for an infeasible or
// unbounded problem: it reports it in SdpResult::status.
//
// SDPA writes some warnings to std::cout; solve() redirects std::cout into SdpResult::messages while it
// runs, so do not call it while another thread writes to std::cout (spdlog does not use std::cout).
#include <Eigen/Dense>
#include <cstdio>
#include <string>
#include <vector>

namespace amb::tpf {

/// Handle of a scalar decision variable (index into the problem's scalars).
struct ScalarVar {
  int index = -1;
};

/// Handle of a symmetric matrix decision variable.
struct SymmetricVar {
  int index = -1;
  int size = 0;
};

/// A symmetric matrix-valued affine function of the decision variables, built term by term.
class SymmetricAffine {
 public:
  /// The zero function of size x size; `name` is used in error messages.
  SymmetricAffine(int size, std::string name);

  /// Adds the constant F0 (symmetric, size x size).
  SymmetricAffine& add_constant(const Eigen::Ref<const Eigen::MatrixXd>& F0);
  /// Adds x * M (M symmetric, size x size).
  SymmetricAffine& add_scalar(ScalarVar x, const Eigen::Ref<const Eigen::MatrixXd>& M);
  /// Adds L X R' + R X L' (L, R: size x X.size). For example L = A, R = I gives A X + X A';
  /// L = [I; 0], R = [0; I] places X in both off-diagonal blocks of a 2 x 2 block matrix.
  SymmetricAffine& add_congruence(SymmetricVar X, const Eigen::Ref<const Eigen::MatrixXd>& L,
                                  const Eigen::Ref<const Eigen::MatrixXd>& R);
  /// Adds c X (size == X.size); shorthand for add_congruence(X, c I / 2, I).
  SymmetricAffine& add_matrix(SymmetricVar X, double c = 1.0);

  int size() const { return size_; }
  const std::string& name() const { return name_; }

  /// The value of the function at the given scalars and matrices (indexed like the problem's variables).
  Eigen::MatrixXd evaluate(const std::vector<double>& scalars,
                           const std::vector<Eigen::MatrixXd>& matrices) const;

 private:
  friend class LmiProblem;
  struct ScalarTerm {
    int var;
    Eigen::MatrixXd M;
  };
  struct CongruenceTerm {
    int var;
    Eigen::MatrixXd L, R;
  };
  int size_;
  std::string name_;
  Eigen::MatrixXd constant_;
  std::vector<ScalarTerm> scalar_terms_;
  std::vector<CongruenceTerm> congruence_terms_;
};

enum class SdpStatus {
  kOptimal,      ///< SDPA phase pdOPT (or pdFEAS with a tiny gap, see SdpResult::relative_gap).
  kFeasible,     ///< The LMIs are met but optimality was not reached (dFEAS, pdFEAS).
  kInfeasible,   ///< The LMIs have no solution (pUNBD, pFEAS_dINF, pdINF).
  kUnbounded,    ///< The objective is unbounded below (dUNBD, pINF_dFEAS).
  kSolverFailed  ///< Anything else (noINFO, pFEAS: the LMIs were not met).
};

const char* to_string(SdpStatus status);

struct SdpOptions {
  int max_iterations = 100;        ///< SDPA maxIteration.
  double epsilon = 1.0e-7;         ///< SDPA epsilonStar (relative duality gap) and epsilonDash (feasibility).
  double lambda_star = 100.0;      ///< SDPA lambdaStar: scale of the initial interior point.
  bool stable_parameters = false;  ///< Use SDPA's PARAMETER_STABLE_BUT_SLOW set.
  /// Divide each LMI (and its margin) by its largest variable coefficient before solving: the solution
  /// set is unchanged, only SDPA's view of the block's scale is.
  bool normalise_blocks = true;
  /// SDPA's iteration log goes here when set (debugging only; library code stays silent otherwise).
  std::FILE* display = nullptr;
};

struct SdpResult {
  SdpStatus status = SdpStatus::kSolverFailed;
  std::string phase;              ///< SDPA's phase string, e.g. "pdOPT".
  std::string messages;           ///< What SDPA wrote to std::cout during the solve (captured, not shown).
  double primal_objective = 0.0;  ///< c'x at the solution.
  double dual_objective = 0.0;
  /// |primal - dual| / max(1, mean of their magnitudes). A pdFEAS stop with relative_gap below
  /// 100 * SdpOptions::epsilon is reported as kOptimal.
  double relative_gap = 0.0;
  int iterations = 0;
  std::vector<double> scalars;            ///< Values of the scalar variables, by ScalarVar::index.
  std::vector<Eigen::MatrixXd> matrices;  ///< Values of the matrix variables, by SymmetricVar::index.
  /// Smallest eigenvalue of (F(x, X) - margin I) for every LMI at the returned point (>= 0 up to the
  /// solver's tolerance when the LMIs are met).
  std::vector<double> lmi_min_eigenvalues;

  bool ok() const { return status == SdpStatus::kOptimal; }
  double value(ScalarVar x) const { return scalars.at(static_cast<std::size_t>(x.index)); }
  const Eigen::MatrixXd& value(SymmetricVar X) const {
    return matrices.at(static_cast<std::size_t>(X.index));
  }
};

/// A set of decision variables, LMIs over them and a linear objective.
class LmiProblem {
 public:
  ScalarVar add_scalar();
  SymmetricVar add_symmetric(int n);

  /// Requires F >= margin * I. The function must use only variables of this problem.
  void add_lmi(const SymmetricAffine& F, double margin = 0.0);

  /// Sets the objective coefficient of x (minimised; default 0 for every scalar).
  void set_objective(ScalarVar x, double coefficient);
  /// Sets every objective coefficient back to zero (a feasibility problem).
  void clear_objective();

  int scalar_count() const { return static_cast<int>(objective_.size()); }
  int matrix_count() const { return static_cast<int>(matrix_sizes_.size()); }
  /// Number of SDPA decision variables (scalars plus n(n+1)/2 per matrix variable).
  int sdpa_variable_count() const;

  /// Builds the SDPA problem, solves it and returns the status and the solution. Each call creates and
  /// destroys its own SDPA object (single-threaded). Throws std::invalid_argument if a decision variable
  /// appears in no LMI and not in the objective (SDPA's Schur complement would be singular).
  SdpResult solve(const SdpOptions& options = {}) const;

 private:
  std::vector<int> matrix_sizes_;
  std::vector<double> objective_;
  std::vector<SymmetricAffine> lmis_;
  std::vector<double> margins_;
};

}  // namespace amb::tpf
