#pragma once
// SUNDIALS CVODE (BDF, Newton with a direct linear solver) integrating a ContinuousModel across
// samples under zero-order hold of the input.
//
// The Newton matrix I - gamma J is factored either dense (SUNLinSol_Dense, LAPACK-free SUNDIALS LU) or
// sparse (SUNLinSol_KLU on a SUNSparseMatrix in CSC form, SuiteSparse's KLU), chosen by
// CvodeOptions::linear_solver. KLU needs the model's Jacobian in sparse form (jacobian_pattern() and
// jacobian_sparse()); its symbolic analysis runs once, at the first factorisation, and every later setup
// is a numeric refactorisation in the memory of the first (klu_refactor: no allocation). CVODE asks the
// linear solver to initialise again after every CVodeReInit (a contact event); for KLU that would redo
// the symbolic analysis and allocate a new numeric factorisation on the rig's step, so the integrator's
// KLU keeps both across a reinitialisation (the sparsity pattern never changes). One case still allocates:
// when KLU's cheap condition estimate of a refactorisation falls below u^(2/3), SUNDIALS factors anew with
// fresh pivots (not seen in tests/backend/klu_solver_test.cpp, whose counter watches malloc).
//
// The integrator keeps its history across samples: advance() calls CVode in CV_NORMAL mode with a
// stop time at the next sample, so the step size and order carry over; it reinitialises (CVodeReInit)
// only at real discontinuities flagged by the model's root functions (contact) or when the caller
// asks for it. A change of the held input is not treated as a discontinuity by default (the BDF error
// control copes with the kink); set `reinit_on_input_change` to restart at every new command instead.
//
// All SUNDIALS handles are owned here (RAII); special members are deleted.
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nvector.h>

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "core/plant/continuous_model.hpp"

namespace amb::plant {

enum class LinearSolver {
  kDense,  ///< SUNLinSol_Dense on a SUNDenseMatrix (any model)
  kKlu,    ///< SUNLinSol_KLU on a SUNSparseMatrix (CSC): needs the model's jacobian_pattern()
};

/// CVODE's own counters since construction (CVodeGetNum*): what one sample costs in solver work.
struct CvodeStats {
  long steps = 0;             ///< CVodeGetNumSteps (since the last reinit: CVODE restarts it there)
  long rhs_evals = 0;         ///< CVodeGetNumRhsEvals (idem)
  long lin_setups = 0;        ///< CVodeGetNumLinSolvSetups: factorisations of I - gamma J
  long newton_iters = 0;      ///< CVodeGetNumNonlinSolvIters: linear solves
  long jac_evals = 0;         ///< CVodeGetNumJacEvals
  long error_test_fails = 0;  ///< CVodeGetNumErrTestFails
};

struct CvodeOptions {
  LinearSolver linear_solver = LinearSolver::kDense;
  double rel_tol = 1e-8;
  double abs_tol = 1e-10;          // scalar absolute tolerance, or see abs_tol_vector
  Eigen::VectorXd abs_tol_vector;  // per-state absolute tolerances (empty: use abs_tol)
  double max_step_s = 0.0;         // 0: no limit
  long max_steps_per_sample = 50000;
  bool reinit_on_input_change = false;
  int max_error_test_failures = 30;  // CVODE's default of 7 is too few across a large change of input
  // Linear-solver setup policy; 0 keeps CVODE's default. A model that is nearly linear (its Jacobian
  // hardly changes) runs several times faster when the Newton matrix I - gamma J is refactored rarely:
  // CVodeSetDeltaGammaMaxLSetup (default 0.3), CVodeSetLSetupFrequency (default every 20 steps),
  // CVodeSetJacEvalFrequency (default every 51 steps). CVODE still refactors on convergence trouble.
  double delta_gamma_max_lsetup = 0.0;
  long lsetup_frequency = 0;
  long jac_eval_frequency = 0;
};

class CvodeIntegrator {
 public:
  /// Allocates CVODE memory for `model`, which must outlive the integrator. Several integrators may
  /// integrate one model at the same time: the model is const, the state is here. Throws std::runtime_error
  /// naming the failed SUNDIALS call.
  CvodeIntegrator(const ContinuousModel& model, const CvodeOptions& options);
  ~CvodeIntegrator();
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;
  CvodeIntegrator(CvodeIntegrator&&) = delete;
  CvodeIntegrator& operator=(CvodeIntegrator&&) = delete;

  /// Restarts at (t0, x0) and forgets the recorded domain violation. Not real-time safe only in the sense
  /// that it touches all solver memory; it does not allocate.
  void reset(double t0, const Eigen::Ref<const Eigen::VectorXd>& x0);

  /// Integrates from the current time to `t_next` with input `u` held. Real-time safe: no allocation,
  /// no throw. Returns false on a solver failure (last_error() says which call and flag).
  bool advance(double t_next, const double* u) noexcept;

  double time() const noexcept { return t_; }
  const double* state() const noexcept;
  /// The state as an Eigen map (no copy).
  Eigen::Map<const Eigen::VectorXd> state_vector() const noexcept;
  /// Overwrite the state at the current time (for example after an impact law) and reinitialise.
  void set_state(const Eigen::Ref<const Eigen::VectorXd>& x) noexcept;

  long reinit_count() const noexcept { return reinit_count_; }
  long root_events() const noexcept { return root_events_; }
  long total_steps() const noexcept;
  /// CVODE's counters summed over every reinitialisation since construction. Real-time safe.
  CvodeStats stats() const noexcept;
  LinearSolver linear_solver() const noexcept { return options_.linear_solver; }
  /// Number of stored entries of the sparse Jacobian (KLU), or n * n (dense).
  long jacobian_nonzeros() const noexcept { return jac_nnz_; }
  const char* last_error() const noexcept { return last_error_; }
  /// The last state the model refused since reset(), with its reason (channel -1: none, or the model
  /// names no reason). CVODE may have recovered from it with a smaller step.
  const DomainViolation& domain_violation() const noexcept { return violation_; }
  /// The sparse Jacobian's pattern (KLU), empty for dense. Used by the trampoline.
  const sunindextype* sparse_col_ptr() const noexcept { return col_ptr_.data(); }
  const sunindextype* sparse_row_index() const noexcept { return row_index_.data(); }

  // Used by the extern "C" trampolines.
  const ContinuousModel& model() const noexcept { return model_; }
  const double* held_input() const noexcept { return u_.data(); }
  DomainViolation& violation_record() noexcept { return violation_; }

 private:
  const ContinuousModel& model_;
  CvodeOptions options_;
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  N_Vector abstol_ = nullptr;
  SUNMatrix jac_ = nullptr;
  SUNLinearSolver solver_ = nullptr;
  void* mem_ = nullptr;
  std::vector<sunindextype> col_ptr_, row_index_;  ///< KLU: the model's pattern in CSC form
  long jac_nnz_ = 0;
  CvodeStats before_reinit_;  ///< counters of the runs before the last reinit (CVODE zeroes its own)
  Eigen::VectorXd u_;
  Eigen::VectorXi root_info_;
  double t_ = 0.0;
  void reinit() noexcept;  ///< CVodeReInit at (t_, y_), keeping the counters
  long reinit_count_ = 0;
  long root_events_ = 0;
  DomainViolation violation_;
  char last_error_[160] = {0};
};

}  // namespace amb::plant
