// CVODE with SuiteSparse's KLU on the sparse Jacobian against the dense LU: the rotor's sparse Jacobian is
// the dense one entry for entry, the two solvers give the same trajectory within the integrator's
// tolerances (levitated, and an uncontrolled drop onto the touchdown bearings with its contact events),
// a model without a sparse Jacobian or with a bad pattern is refused, and KLU's step does not allocate,
// not even across the CVodeReInit of a contact event (the counter wraps malloc, which KLU uses).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "core/backend/cvode_integrator.hpp"
#include "core/backend/rotor_backend.hpp"
#include "tests/backend/rotor_pd_loop.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::rotor {
namespace {

using ::testing::HasSubstr;

const RotorRigConfig& rig() {
  static const RotorRigConfig r = load_rotor_rig("configs/rigs/rotor.toml");
  return r;
}

// x'' = -w^2 x + u, with a root at x = 0; `pattern` says which sparse Jacobian it offers.
class SparseOscillator final : public plant::ContinuousModel {
 public:
  enum class Pattern { kNone, kFull, kNoDiagonal };
  explicit SparseOscillator(Pattern p) : pattern_(p) {}
  int state_size() const override { return 2; }
  int input_size() const override { return 1; }
  void initial_state(Eigen::Ref<Eigen::VectorXd> x0) const override { x0 << 1.0, 0.0; }
  bool derivatives(double, const double* x, const double* u, double* xdot) const noexcept override {
    xdot[0] = x[1];
    xdot[1] = -kW2 * x[0] + u[0];
    return true;
  }
  int root_count() const override { return 1; }
  void roots(double, const double* x, double* g) const noexcept override { g[0] = x[0]; }
  bool has_jacobian() const override { return true; }
  bool jacobian(double, const double*, const double*, double* J) const noexcept override {
    J[0] = 0.0, J[1] = -kW2, J[2] = 1.0, J[3] = 0.0;
    return true;
  }
  bool jacobian_pattern(std::vector<int>& col_ptr, std::vector<int>& row_index) const override {
    if (pattern_ == Pattern::kNone) return false;
    if (pattern_ == Pattern::kNoDiagonal) {
      col_ptr = {0, 1, 2};
      row_index = {1, 0};
    } else {
      col_ptr = {0, 2, 4};
      row_index = {0, 1, 0, 1};
    }
    return true;
  }
  bool jacobian_sparse(double t, const double* x, const double* u, double* v) const noexcept override {
    return jacobian(t, x, u, v);  // column-major 2 x 2 is the full pattern's order
  }

 private:
  static constexpr double kW2 = 4.0 * std::numbers::pi * std::numbers::pi * 25.0;  // 5 Hz
  Pattern pattern_;
};

plant::CvodeOptions klu_options() {
  plant::CvodeOptions o;
  o.linear_solver = plant::LinearSolver::kKlu;
  o.rel_tol = 1e-10;
  o.abs_tol = 1e-12;
  return o;
}

TEST(KluSolver, ModelWithoutSparseJacobianOrWithABadPatternIsRefused) {
  const SparseOscillator none(SparseOscillator::Pattern::kNone);
  try {
    plant::CvodeIntegrator integ(none, klu_options());
    FAIL() << "KLU accepted a model without jacobian_pattern";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("klu"));
  }
  const SparseOscillator no_diagonal(SparseOscillator::Pattern::kNoDiagonal);
  try {
    plant::CvodeIntegrator integ(no_diagonal, klu_options());
    FAIL() << "KLU accepted a pattern without its diagonal";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("column 0 has no diagonal entry"));
  }
}

TEST(KluSolver, OscillatorWithRootsMatchesDense) {
  const SparseOscillator model(SparseOscillator::Pattern::kFull);
  plant::CvodeOptions dense_options = klu_options();
  dense_options.linear_solver = plant::LinearSolver::kDense;
  plant::CvodeIntegrator klu(model, klu_options()), dense(model, dense_options);
  EXPECT_EQ(klu.linear_solver(), plant::LinearSolver::kKlu);
  EXPECT_EQ(klu.jacobian_nonzeros(), 4);
  Eigen::VectorXd x0(2);
  model.initial_state(x0);
  klu.reset(0.0, x0);
  dense.reset(0.0, x0);
  for (int k = 1; k <= 1000; ++k) {  // 1 s: ten zero crossings, each a reinitialisation
    const double u = std::sin(0.01 * k);
    ASSERT_TRUE(klu.advance(1e-3 * k, &u)) << klu.last_error();
    ASSERT_TRUE(dense.advance(1e-3 * k, &u)) << dense.last_error();
    ASSERT_NEAR(klu.state()[0], dense.state()[0], 1e-8) << "sample " << k;
  }
  EXPECT_EQ(klu.root_events(), dense.root_events());
  EXPECT_GE(klu.root_events(), 9);
  const plant::CvodeStats s = klu.stats();
  EXPECT_GT(s.steps, 1000);
  EXPECT_GE(s.lin_setups, 1);
  EXPECT_GE(s.newton_iters, s.steps);
  EXPECT_GE(s.jac_evals, klu.root_events());  // a fresh Jacobian after every restart
}

// At a state in contact with both touchdown bearings, with the nonlinear force law, gyroscopics and the
// amplifiers driven: the sparse fill scattered into a dense matrix is the dense Jacobian exactly, and no
// entry of the dense one is outside the pattern.
TEST(KluSolver, RotorSparseJacobianIsTheDenseOne) {
  RotorScenario sc;
  sc.speed = plant::SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
  const RotorPlantModel plant(rig(), sc);
  const RotorContinuousModel& ode = plant.ode();
  const int n = ode.state_size();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  RotorScenario off = sc;
  off.initial_nde_x_m = 0.2e-3;
  off.initial_nde_y_m = 0.15e-3;  // radius 0.25 mm: at the clearance
  off.initial_de_x_m = -0.2e-3;
  off.initial_de_y_m = 0.15e-3;
  const RotorContinuousModel ode_off(plant.models(), off);
  ode_off.initial_state(x);
  x *= 1.05;  // beyond the clearance at both bearings
  for (int i = 20; i < n; ++i) x[i] = 1e-3 * std::sin(1.0 + i);
  Eigen::Matrix<double, RotorContinuousModel::kInputSize, 1> hold;
  const double u[4] = {0.5, -0.3, 0.2, 0.1};
  Eigen::Matrix<double, 16, 1> xa;
  for (int i = 0; i < 16; ++i) xa[i] = 0.01 * (i + 1);
  ode.make_held_input(u, xa.data(), 0.0, plant::DriveState{}, hold.data());
  RotorForces f;
  ode.forces(2e-5, x.data(), hold.data(), f);
  ASSERT_TRUE(f.contact[0] && f.contact[1]) << f.bearing_displacement_m.transpose();

  Eigen::MatrixXd dense(n, n);
  ASSERT_TRUE(ode.jacobian(2e-5, x.data(), hold.data(), dense.data()));
  std::vector<int> col_ptr, row_index;
  ASSERT_TRUE(ode.jacobian_pattern(col_ptr, row_index));
  ASSERT_EQ(static_cast<int>(col_ptr.size()), n + 1);
  std::vector<double> values(row_index.size(), std::nan(""));
  ASSERT_TRUE(ode.jacobian_sparse(2e-5, x.data(), hold.data(), values.data()));
  Eigen::MatrixXd scattered = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < n; ++j) {
    for (int p = col_ptr[j]; p < col_ptr[j + 1]; ++p) scattered(row_index[p], j) = values[p];
  }
  int dense_nonzeros = 0;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(scattered(i, j), dense(i, j)) << "entry (" << i << ", " << j << ")";
      dense_nonzeros += dense(i, j) != 0.0 ? 1 : 0;
    }
  }
  std::printf("rotor Jacobian: %d states, %zu stored entries, %d nonzero now, %d dense\n", n,
              row_index.size(), dense_nonzeros, n * n);
  EXPECT_LT(row_index.size(), static_cast<std::size_t>(n * n / 3));  // sparse enough to be worth it
}

struct Trajectory {
  std::vector<double> sensor_V;             // 4 per sample
  std::vector<std::uint32_t> touchdowns_at;  // touchdown events so far, per sample
  std::uint32_t touchdowns = 0;
  plant::CvodeStats stats;
  long reinits = 0;
};

// `samples` samples of the full nonlinear rotor with `solver`; the PD loop closed when `levitated`, else
// no command (the rotor falls onto the touchdown bearings).
Trajectory simulate(RotorScenario sc, LinearSolverKind solver, bool levitated, int samples) {
  sc.linear_solver = solver;
  const RotorPlantModel model(rig(), sc);
  RotorPlantState s = model.make_state();
  model.reset(s);
  test::PdLoop pd;
  plant::Measurement m;
  plant::Truth t;
  ChannelVector zero;
  zero.size = 4;
  Trajectory r;
  for (int k = 0; k < samples; ++k) {
    model.measure(s, m);
    const ChannelVector u = levitated ? pd.update(m, 0.1 * std::sin(2 * std::numbers::pi * 17.0 * k / 12000.0))
                                      : zero;
    EXPECT_EQ(model.step(s, u), plant::StepStatus::kOk) << model.last_error(s);
    for (int c = 0; c < 4; ++c) r.sensor_V.push_back(m.sensor_V[c]);
    model.truth(s, t);
    r.touchdowns_at.push_back(t.touchdown_events);
  }
  model.truth(s, t);
  r.touchdowns = t.touchdown_events;
  r.stats = s.integrator()->stats();
  r.reinits = s.integrator()->reinit_count();
  return r;
}

// The largest difference of the sensor signals over the first `samples` samples, against what the
// tolerances allow: CVODE keeps each step's local error within rel_tol |x| + abs_tol; over a run the
// global error may reach a few hundred times that. The sensor states' absolute tolerance is 8000 V per m
// of displacement (RotorContinuousModel::absolute_tolerances).
void expect_same_trajectory(const Trajectory& a, const Trajectory& b, const RotorScenario& sc, std::size_t samples,
                            const char* what) {
  ASSERT_EQ(a.sensor_V.size(), b.sensor_V.size());
  ASSERT_LE(4 * samples, a.sensor_V.size());
  double peak = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < 4 * samples; ++i) {
    peak = std::max(peak, std::abs(a.sensor_V[i]));
    worst = std::max(worst, std::abs(a.sensor_V[i] - b.sensor_V[i]));
  }
  const double abs_tol_V = 8000.0 * sc.abs_tol_displacement_m;
  const double allowed = 300.0 * (sc.rel_tol * peak + abs_tol_V);
  std::printf("%s, %zu samples: peak %.4g V, largest dense - klu difference %.3g V (%.2g of the peak; allowed %.3g V)\n",
              what, samples, peak, worst, worst / peak, allowed);
  EXPECT_LE(worst, allowed) << what;
  EXPECT_GT(peak, 100.0 * allowed) << what << ": the run must move for the comparison to mean anything";
}

// Tolerances tight enough that the comparison sees the linear solver rather than the error control.
RotorScenario tight(RotorScenario sc) {
  sc.rel_tol = 1e-10;
  sc.abs_tol_displacement_m = 1e-13;
  return sc;
}

void print_stats(const char* what, const Trajectory& r, int samples) {
  std::printf(
      "%s per sample: %.2f steps, %.2f Newton iterations, %.3f linear setups, %.4f Jacobians, %.2f rhs; "
      "%ld reinitialisations\n",
      what, double(r.stats.steps) / samples, double(r.stats.newton_iters) / samples,
      double(r.stats.lin_setups) / samples, double(r.stats.jac_evals) / samples,
      double(r.stats.rhs_evals) / samples, r.reinits);
}

double largest_difference(const Trajectory& a, const Trajectory& b) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.sensor_V.size(); ++i) d = std::max(d, std::abs(a.sensor_V[i] - b.sensor_V[i]));
  return d;
}

// At the rig's own tolerances (rel_tol 1e-5, 10 nm), against a reference at tight ones: KLU's global error
// is no larger than the dense solver's, and the two differ by no more than twice that error. (Measured:
// dense 0.111 V, KLU 0.045 V off the reference over these 600 samples, whose sensor signals peak near
// 0.46 V: the default tolerances' global error, whichever solver.)
TEST(KluSolver, LevitatedRotorTrajectoryMatchesDense) {
  RotorScenario sc;  // nonlinear force law, touchdown bearings armed
  sc.speed = plant::SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
  sc.unbalance.push_back({0.4, 2e-5, 0.0});
  sc.initial_nde_x_m = 50e-6;
  sc.gravity_m_s2 = 0.0;  // the soft PD loop would sag onto the touchdown bearings
  const int samples = 600;
  RotorScenario reference_sc = sc;
  reference_sc.rel_tol = 1e-11;
  reference_sc.abs_tol_displacement_m = 1e-14;
  const Trajectory reference = simulate(reference_sc, LinearSolverKind::kDense, true, samples);
  const Trajectory dense = simulate(sc, LinearSolverKind::kDense, true, samples);
  const Trajectory klu = simulate(sc, LinearSolverKind::kKlu, true, samples);
  print_stats("levitated, dense", dense, samples);
  print_stats("levitated, klu", klu, samples);
  const double e_dense = largest_difference(dense, reference), e_klu = largest_difference(klu, reference);
  const double apart = largest_difference(dense, klu);
  std::printf("levitated at rel_tol %.0e: error against the reference: dense %.3g V, klu %.3g V; dense - klu %.3g V\n",
              sc.rel_tol, e_dense, e_klu, apart);
  EXPECT_LE(e_klu, 1.5 * e_dense);
  EXPECT_LE(apart, 2.0 * e_dense);
  EXPECT_GT(e_dense, 0.0);
  EXPECT_EQ(dense.touchdowns, 0u);
  EXPECT_EQ(klu.touchdowns, 0u);
}

// The bounces on the touchdown bearings (contact stiffness, Coulomb friction) amplify any difference, as
// they would between two runs of one solver at slightly different tolerances: the trajectories are
// compared through the fall and the first touchdowns, and the touchdown counts over the whole drop.
TEST(KluSolver, RotorDropOntoTouchdownBearingsMatchesDense) {
  RotorScenario sc;  // uncontrolled: falls under gravity and lands (several contact events)
  sc.speed = plant::SpeedProfile::constant(1000.0 * std::numbers::pi / 30.0);
  sc = tight(sc);
  const int samples = 1200;  // 0.1 s
  const Trajectory dense = simulate(sc, LinearSolverKind::kDense, false, samples);
  const Trajectory klu = simulate(sc, LinearSolverKind::kKlu, false, samples);
  print_stats("drop, dense", dense, samples);
  print_stats("drop, klu", klu, samples);
  std::size_t window = 0;  // up to the dense run's second touchdown
  while (window < dense.touchdowns_at.size() && dense.touchdowns_at[window] < 2) ++window;
  for (std::size_t k = 0; k < window; ++k) ASSERT_EQ(klu.touchdowns_at[k], dense.touchdowns_at[k]) << "sample " << k;
  for (std::size_t k = 100; k <= 1200; k += 100) {
    double d = 0.0;
    for (std::size_t i = 4 * (k - 100); i < 4 * k; ++i) d = std::max(d, std::abs(dense.sensor_V[i] - klu.sensor_V[i]));
    std::printf("  samples %4zu-%4zu: touchdowns dense %u klu %u, largest difference %.3g V\n", k - 100, k,
                dense.touchdowns_at[k - 1], klu.touchdowns_at[k - 1], d);
  }
  ASSERT_GT(window, 0u);
  ASSERT_LT(window, dense.touchdowns_at.size()) << "the drop must touch down twice";
  expect_same_trajectory(dense, klu, sc, window, "drop to the second touchdown");
  EXPECT_GE(klu.reinits, 3);  // reset and contact events
  EXPECT_NEAR(double(klu.touchdowns), double(dense.touchdowns), 0.2 * dense.touchdowns + 2.0);
}

// The rig's step with KLU once warmed up (the first factorisation, with KLU's symbolic analysis, is in
// the first step): no allocation with the PD loop closed (under gravity this soft loop touches down too)
// nor across the uncontrolled drop's contact events, whose CVodeReInit would otherwise make KLU analyse and
// factor anew (without the integrator's initialize override: 2720 and 2890 allocations here).
TEST(KluSolver, StepDoesNotAllocateAcrossContactEvents) {
  for (const bool levitated : {true, false}) {
    RotorScenario sc;
    sc.linear_solver = LinearSolverKind::kKlu;
    sc.speed = plant::SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
    sc.unbalance.push_back({0.4, 1e-4, 0.0});
    const RotorPlantModel model(rig(), sc);
    RotorPlantState s = model.make_state();
    model.reset(s);
    test::PdLoop pd;
    plant::Measurement m;
    plant::Truth t;
    ChannelVector zero;
    zero.size = 4;
    for (int k = 0; k < 5; ++k) {
      model.measure(s, m);
      model.step(s, levitated ? pd.update(m, 0.0) : zero);
    }
    const long reinits_before = s.integrator()->reinit_count();
    test::AllocationCounter counter;
    for (int k = 0; k < 1200; ++k) {
      model.measure(s, m);
      const ChannelVector u = levitated ? pd.update(m, 0.0) : zero;
      ASSERT_EQ(model.step(s, u), plant::StepStatus::kOk) << model.last_error(s);
      model.truth(s, t);
    }
    EXPECT_EQ(counter.count(), 0u) << (levitated ? "levitated" : "drop");
    if (!levitated) {
      EXPECT_GE(t.touchdown_events, 1u);
      EXPECT_GT(s.integrator()->reinit_count(), reinits_before) << "the drop must cross a contact event";
    }
  }
}

}  // namespace
}  // namespace amb::rotor
