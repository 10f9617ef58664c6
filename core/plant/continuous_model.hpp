#pragma once
// A plant as an ODE  dx/dt = f(t, x, u)  with the input u held constant between samples, plus
// optional root functions g(t, x) whose sign changes mark discontinuities (a contact opening or
// closing) where the integrator must stop and reinitialise.
//
// A ContinuousModel is const and holds no changing data (Drake's model/state split): the state lives in
// whoever integrates it (core/backend/cvode_integrator.hpp), so the same object can be integrated by several
// integrators at once, and linearised for design meanwhile.
#include <Eigen/Dense>
#include <vector>

namespace amb::plant {

/// Why derivatives() refused a state, for an error message: which of the model's channels left the
/// model's domain, the value it reached and the bound it crossed. channel = -1: no refusal recorded.
struct DomainViolation {
  int channel = -1;
  double value = 0.0;
  double bound = 0.0;
};

class ContinuousModel {
 public:
  virtual ~ContinuousModel() = default;

  virtual int state_size() const = 0;
  virtual int input_size() const = 0;

  /// Initial state at t = 0.
  virtual void initial_state(Eigen::Ref<Eigen::VectorXd> x0) const = 0;

  /// dx/dt = f(t, x, u). Real-time safe: must not allocate or throw. Returns false if the state is
  /// outside the model's domain (the integrator then reports a recoverable failure to CVODE).
  virtual bool derivatives(double t, const double* x, const double* u, double* xdot) const noexcept = 0;

  /// derivatives(), and when it refuses the state, the reason in `why` (left as it was if the model
  /// names none; this default names none). The integrator keeps `why`, so the model stays const.
  /// Real-time safe.
  virtual bool derivatives_or_violation(double t, const double* x, const double* u, double* xdot,
                                        DomainViolation& /*why*/) const noexcept {
    return derivatives(t, x, u, xdot);
  }

  /// Number of root functions (0: none).
  virtual int root_count() const { return 0; }
  /// g_i(t, x); the integrator stops where one changes sign and reinitialises there. Real-time safe.
  virtual void roots(double /*t*/, const double* /*x*/, double* /*g*/) const noexcept {}

  /// Optional analytic Jacobian df/dx at (t, x, u), written column-major into J (n x n). Returns false
  /// if the model has none (CVODE then uses difference quotients). Real-time safe.
  virtual bool jacobian(double /*t*/, const double* /*x*/, const double* /*u*/,
                        double* /*J*/) const noexcept {
    return false;
  }
  virtual bool has_jacobian() const { return false; }

  /// The structure of df/dx in compressed-sparse-column form, for a sparse linear solver (KLU): column j's
  /// entries are row_index[col_ptr[j] .. col_ptr[j + 1]), rows ascending, with every diagonal entry
  /// present (CVODE adds the identity in place). The pattern holds every entry jacobian_sparse() may
  /// write, at any state; it never changes. Returns false if the model has no sparse Jacobian.
  /// Not real-time safe (allocates): called once, when an integrator is built.
  virtual bool jacobian_pattern(std::vector<int>& /*col_ptr*/, std::vector<int>& /*row_index*/) const {
    return false;
  }
  /// df/dx at (t, x, u) in the order of jacobian_pattern(): `values` has row_index.size() entries, and
  /// every one is written. Returns false on failure or if the model has none. Real-time safe.
  virtual bool jacobian_sparse(double /*t*/, const double* /*x*/, const double* /*u*/,
                               double* /*values*/) const noexcept {
    return false;
  }

  /// True if the model is linear time-invariant in (x, u) (then exact discretisation is possible).
  virtual bool is_linear() const { return false; }
};

}  // namespace amb::plant
