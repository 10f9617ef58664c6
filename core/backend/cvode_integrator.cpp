#include "core/backend/cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

namespace amb::plant {
namespace {

// CVodeGetReturnFlagName returns a malloc'ed string that the caller must free (SUNDIALS 6): copy and free it.
void copy_flag_name(int flag, char* out, std::size_t size) noexcept {
  char* name = CVodeGetReturnFlagName(flag);
  std::snprintf(out, size, "%s", name != nullptr ? name : "?");
  std::free(name);
}

void check_flag(int flag, const char* call) {
  if (flag < 0) {
    char name[64];
    copy_flag_name(flag, name, sizeof(name));
    throw std::runtime_error(std::string("CvodeIntegrator: ") + call + " failed: " + name);
  }
}

template <typename T>
T* check_ptr(T* p, const char* call) {
  if (p == nullptr) throw std::runtime_error(std::string("CvodeIntegrator: ") + call + " returned null");
  return p;
}

// The trampolines never let an exception cross into C: the model's callbacks are noexcept, and a state
// outside the model's domain is a recoverable failure (CVODE retries with a smaller step); its reason is
// kept in this integrator's violation record.
extern "C" int rhs_trampoline(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  auto* self = static_cast<CvodeIntegrator*>(user);
  const bool ok = self->model().derivatives_or_violation(t, N_VGetArrayPointer(y), self->held_input(),
                                                         N_VGetArrayPointer(ydot), self->violation_record());
  return ok ? 0 : 1;
}

extern "C" int root_trampoline(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
  auto* self = static_cast<CvodeIntegrator*>(user);
  self->model().roots(t, N_VGetArrayPointer(y), g);
  return 0;
}

extern "C" int jac_trampoline(sunrealtype t, N_Vector y, N_Vector /*fy*/, SUNMatrix J, void* user,
                              N_Vector /*t1*/, N_Vector /*t2*/, N_Vector /*t3*/) {
  auto* self = static_cast<CvodeIntegrator*>(user);
  // SUNDenseMatrix stores columns contiguously (column-major), as the model's jacobian() expects.
  const bool ok =
      self->model().jacobian(t, N_VGetArrayPointer(y), self->held_input(), SUNDenseMatrix_Data(J));
  return ok ? 0 : 1;
}

// The sparse Jacobian: CVODE zeroes the whole matrix (pattern included: SUNMatZero_Sparse) before it
// asks for J, so the pattern is written back each time, then the model fills the values in its order.
extern "C" int sparse_jac_trampoline(sunrealtype t, N_Vector y, N_Vector /*fy*/, SUNMatrix J, void* user,
                                     N_Vector /*t1*/, N_Vector /*t2*/, N_Vector /*t3*/) {
  auto* self = static_cast<CvodeIntegrator*>(user);
  const sunindextype n = SUNSparseMatrix_NP(J);
  const long nnz = self->jacobian_nonzeros();
  std::memcpy(SUNSparseMatrix_IndexPointers(J), self->sparse_col_ptr(), sizeof(sunindextype) * (n + 1));
  std::memcpy(SUNSparseMatrix_IndexValues(J), self->sparse_row_index(), sizeof(sunindextype) * nnz);
  const bool ok = self->model().jacobian_sparse(t, N_VGetArrayPointer(y), self->held_input(),
                                                SUNSparseMatrix_Data(J));
  return ok ? 0 : 1;
}

// SUNLinSolInitialize_KLU, which CVODE calls at the first step after every CVodeReInit, throws away the
// symbolic analysis and makes the next setup factor from scratch (klu_analyze and klu_factor allocate).
// The pattern is fixed here, so after the first factorisation the solver only refactors: this replaces
// the solver's initialize operation (SUNDIALS' ops table is public for exactly this kind of override).
extern "C" int klu_keep_factorization_initialize(SUNLinearSolver S) {
  auto* content = static_cast<SUNLinearSolverContent_KLU>(S->content);
  content->first_factorize = (content->symbolic == nullptr || content->numeric == nullptr) ? 1 : 0;
  content->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

}  // namespace

CvodeIntegrator::CvodeIntegrator(const ContinuousModel& model, const CvodeOptions& options)
    : model_(model), options_(options) {
  const int n = model_.state_size();
  if (n <= 0) throw std::invalid_argument("CvodeIntegrator: model has no states");
  u_ = Eigen::VectorXd::Zero(std::max(1, model_.input_size()));
  check_flag(SUNContext_Create(nullptr, &ctx_), "SUNContext_Create");
  y_ = check_ptr(N_VNew_Serial(n, ctx_), "N_VNew_Serial");
  N_VConst(0.0, y_);
  mem_ = check_ptr(CVodeCreate(CV_BDF, ctx_), "CVodeCreate");
  check_flag(CVodeInit(mem_, rhs_trampoline, 0.0, y_), "CVodeInit");
  check_flag(CVodeSetUserData(mem_, this), "CVodeSetUserData");
  if (options_.abs_tol_vector.size() == n) {
    abstol_ = check_ptr(N_VNew_Serial(n, ctx_), "N_VNew_Serial");
    std::memcpy(N_VGetArrayPointer(abstol_), options_.abs_tol_vector.data(), sizeof(double) * n);
    check_flag(CVodeSVtolerances(mem_, options_.rel_tol, abstol_), "CVodeSVtolerances");
  } else {
    check_flag(CVodeSStolerances(mem_, options_.rel_tol, options_.abs_tol), "CVodeSStolerances");
  }
  if (options_.linear_solver == LinearSolver::kKlu) {
    std::vector<int> col_ptr, row_index;
    if (!model_.jacobian_pattern(col_ptr, row_index)) {
      throw std::invalid_argument(
          "CvodeIntegrator: linear solver \"klu\" needs the model's sparse Jacobian (jacobian_pattern), "
          "and this model has none: use \"dense\"");
    }
    if (static_cast<int>(col_ptr.size()) != n + 1 || col_ptr.front() != 0 ||
        col_ptr.back() != static_cast<int>(row_index.size())) {
      throw std::invalid_argument("CvodeIntegrator: the model's jacobian_pattern is not a CSC pattern of " +
                                  std::to_string(n) + " columns");
    }
    for (int j = 0; j < n; ++j) {
      bool diagonal = false;
      for (int p = col_ptr[j]; p < col_ptr[j + 1]; ++p) {
        if (row_index[p] < 0 || row_index[p] >= n || (p > col_ptr[j] && row_index[p] <= row_index[p - 1]))
          throw std::invalid_argument("CvodeIntegrator: jacobian_pattern column " + std::to_string(j) +
                                      ": rows must ascend within [0, " + std::to_string(n) + ")");
        diagonal = diagonal || row_index[p] == j;
      }
      if (!diagonal) {
        throw std::invalid_argument("CvodeIntegrator: jacobian_pattern column " + std::to_string(j) +
                                    " has no diagonal entry (CVODE would reallocate the matrix to add it)");
      }
    }
    col_ptr_.assign(col_ptr.begin(), col_ptr.end());
    row_index_.assign(row_index.begin(), row_index.end());
    jac_nnz_ = static_cast<long>(row_index_.size());
    jac_ = check_ptr(SUNSparseMatrix(n, n, jac_nnz_, CSC_MAT, ctx_), "SUNSparseMatrix");
    solver_ = check_ptr(SUNLinSol_KLU(y_, jac_, ctx_), "SUNLinSol_KLU");
    solver_->ops->initialize = klu_keep_factorization_initialize;
    check_flag(CVodeSetLinearSolver(mem_, solver_, jac_), "CVodeSetLinearSolver");
    check_flag(CVodeSetJacFn(mem_, sparse_jac_trampoline), "CVodeSetJacFn");
  } else {
    jac_nnz_ = static_cast<long>(n) * n;
    jac_ = check_ptr(SUNDenseMatrix(n, n, ctx_), "SUNDenseMatrix");
    solver_ = check_ptr(SUNLinSol_Dense(y_, jac_, ctx_), "SUNLinSol_Dense");
    check_flag(CVodeSetLinearSolver(mem_, solver_, jac_), "CVodeSetLinearSolver");
    if (model_.has_jacobian()) check_flag(CVodeSetJacFn(mem_, jac_trampoline), "CVodeSetJacFn");
  }
  check_flag(CVodeSetMaxNumSteps(mem_, options_.max_steps_per_sample), "CVodeSetMaxNumSteps");
  if (options_.delta_gamma_max_lsetup > 0) {
    check_flag(CVodeSetDeltaGammaMaxLSetup(mem_, options_.delta_gamma_max_lsetup),
               "CVodeSetDeltaGammaMaxLSetup");
  }
  if (options_.lsetup_frequency > 0) {
    check_flag(CVodeSetLSetupFrequency(mem_, options_.lsetup_frequency), "CVodeSetLSetupFrequency");
  }
  if (options_.jac_eval_frequency > 0) {
    check_flag(CVodeSetJacEvalFrequency(mem_, options_.jac_eval_frequency), "CVodeSetJacEvalFrequency");
  }
  // A new held input is a kink in f; the step that crosses it may need many halvings of h.
  check_flag(CVodeSetMaxErrTestFails(mem_, options_.max_error_test_failures), "CVodeSetMaxErrTestFails");
  if (options_.max_step_s > 0) check_flag(CVodeSetMaxStep(mem_, options_.max_step_s), "CVodeSetMaxStep");
  if (model_.root_count() > 0) {
    check_flag(CVodeRootInit(mem_, model_.root_count(), root_trampoline), "CVodeRootInit");
    root_info_ = Eigen::VectorXi::Zero(model_.root_count());
  }
  // Silence CVODE's own error printing to stderr: failures are reported through last_error().
  check_flag(CVodeSetErrFile(mem_, nullptr), "CVodeSetErrFile");
}

CvodeIntegrator::~CvodeIntegrator() {
  if (mem_ != nullptr) CVodeFree(&mem_);
  if (solver_ != nullptr) SUNLinSolFree(solver_);
  if (jac_ != nullptr) SUNMatDestroy(jac_);
  if (abstol_ != nullptr) N_VDestroy(abstol_);
  if (y_ != nullptr) N_VDestroy(y_);
  if (ctx_ != nullptr) SUNContext_Free(&ctx_);
}

void CvodeIntegrator::reset(double t0, const Eigen::Ref<const Eigen::VectorXd>& x0) {
  if (x0.size() != model_.state_size())
    throw std::invalid_argument("CvodeIntegrator::reset: wrong state size");
  std::memcpy(N_VGetArrayPointer(y_), x0.data(), sizeof(double) * x0.size());
  t_ = t0;
  violation_ = DomainViolation{};
  before_reinit_ = stats();
  check_flag(CVodeReInit(mem_, t0, y_), "CVodeReInit");
  ++reinit_count_;
}

void CvodeIntegrator::reinit() noexcept {
  before_reinit_ = stats();
  CVodeReInit(mem_, t_, y_);
  ++reinit_count_;
}

void CvodeIntegrator::set_state(const Eigen::Ref<const Eigen::VectorXd>& x) noexcept {
  std::memcpy(N_VGetArrayPointer(y_), x.data(), sizeof(double) * x.size());
  reinit();
}

CvodeStats CvodeIntegrator::stats() const noexcept {
  CvodeStats s = before_reinit_;
  long steps = 0;
  CVodeGetNumSteps(mem_, &steps);
  // CVodeReInit zeroes the integrator's counters at once, the linear solver's only at the next step:
  // before that step the latter still hold the counts already added up.
  if (steps == 0) return s;
  long rhs = 0, setups = 0, iters = 0, jacs = 0, fails = 0;
  CVodeGetNumRhsEvals(mem_, &rhs);
  CVodeGetNumLinSolvSetups(mem_, &setups);
  CVodeGetNumNonlinSolvIters(mem_, &iters);
  CVodeGetNumJacEvals(mem_, &jacs);
  CVodeGetNumErrTestFails(mem_, &fails);
  s.steps += steps;
  s.rhs_evals += rhs;
  s.lin_setups += setups;
  s.newton_iters += iters;
  s.jac_evals += jacs;
  s.error_test_fails += fails;
  return s;
}

const double* CvodeIntegrator::state() const noexcept { return N_VGetArrayPointer(y_); }

Eigen::Map<const Eigen::VectorXd> CvodeIntegrator::state_vector() const noexcept {
  return Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y_), model_.state_size());
}

long CvodeIntegrator::total_steps() const noexcept {
  long n = 0;
  CVodeGetNumSteps(mem_, &n);
  return n;
}

bool CvodeIntegrator::advance(double t_next, const double* u) noexcept {
  const int m = model_.input_size();
  bool changed = false;
  for (int i = 0; i < m; ++i) {
    changed = changed || u_[i] != u[i];
    u_[i] = u[i];
  }
  if (changed && options_.reinit_on_input_change) reinit();
  // The stop time keeps CVODE from stepping past the sample (where the held input changes).
  int flag = CVodeSetStopTime(mem_, t_next);
  if (flag < 0) {
    char name[64];
    copy_flag_name(flag, name, sizeof(name));
    std::snprintf(last_error_, sizeof(last_error_), "CVodeSetStopTime: %s", name);
    return false;
  }
  while (true) {
    double t_reached = t_;
    flag = CVode(mem_, t_next, y_, &t_reached, CV_NORMAL);
    t_ = t_reached;
    if (flag == CV_ROOT_RETURN) {
      // A contact opened or closed: restart the multistep history at the discontinuity.
      ++root_events_;
      reinit();
      if (t_next - t_ <= 1e-15 * std::max(1.0, std::abs(t_next))) {
        t_ = t_next;
        return true;
      }
      CVodeSetStopTime(mem_, t_next);
      continue;
    }
    if (flag < 0) {
      char name[64];
      copy_flag_name(flag, name, sizeof(name));
      std::snprintf(last_error_, sizeof(last_error_), "CVode at t = %.9g s: %s", t_, name);
      return false;
    }
    t_ = t_next;
    return true;
  }
}

}  // namespace amb::plant
