// CvodeIntegrator: linear ODEs under zero-order hold against their closed-form sample-to-sample solution,
// root functions that stop and reinitialise the solver, solver failures reported without throwing, and no
// heap allocation on the real-time path of the beam backend (CVODE included) once warmed up.
#include "core/backend/cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>

#include "core/backend/beam_backend.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::plant {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// x'' = -w^2 x + u.
class Oscillator final : public ContinuousModel {
 public:
  explicit Oscillator(double w, bool root_at_zero = false) : w_(w), root_(root_at_zero) {}
  int state_size() const override { return 2; }
  int input_size() const override { return 1; }
  void initial_state(Eigen::Ref<Eigen::VectorXd> x0) const override { x0 << 1.0, 0.0; }
  bool derivatives(double, const double* x, const double* u, double* xdot) const noexcept override {
    xdot[0] = x[1];
    xdot[1] = -w_ * w_ * x[0] + u[0];
    return true;
  }
  int root_count() const override { return root_ ? 1 : 0; }
  void roots(double, const double* x, double* g) const noexcept override { g[0] = x[0]; }
  bool is_linear() const override { return true; }

 private:
  double w_;
  bool root_;
};

// x' = a x + b u.
class Exponential final : public ContinuousModel {
 public:
  Exponential(double a, double b) : a_(a), b_(b) {}
  int state_size() const override { return 1; }
  int input_size() const override { return 1; }
  void initial_state(Eigen::Ref<Eigen::VectorXd> x0) const override { x0 << 1.0; }
  bool derivatives(double, const double* x, const double* u, double* xdot) const noexcept override {
    xdot[0] = a_ * x[0] + b_ * u[0];
    return true;
  }
  bool has_jacobian() const override { return true; }
  bool jacobian(double, const double*, const double*, double* J) const noexcept override {
    J[0] = a_;
    return true;
  }

 private:
  double a_, b_;
};

// A model that is outside its domain from time t_fail on.
class Failing final : public ContinuousModel {
 public:
  explicit Failing(double t_fail) : t_fail_(t_fail) {}
  int state_size() const override { return 1; }
  int input_size() const override { return 1; }
  void initial_state(Eigen::Ref<Eigen::VectorXd> x0) const override { x0 << 1.0; }
  bool derivatives(double t, const double* x, const double*, double* xdot) const noexcept override {
    xdot[0] = -x[0];
    return t < t_fail_;
  }

 private:
  double t_fail_;
};

CvodeOptions tight() {
  CvodeOptions o;
  o.rel_tol = 1e-12;
  o.abs_tol = 1e-14;
  return o;
}

// A held input that changes every sample (a realistic command: a sine plus a square wave).
double input_at(int k) { return 20.0 * std::sin(0.013 * k) + ((k / 150) % 2 == 0 ? 5.0 : -5.0); }

TEST(CvodeIntegrator, HarmonicOscillatorUnderZeroOrderHoldMatchesClosedForm) {
  const double w = 2 * 3.14159265358979 * 5.0, h = 1e-3;
  const Oscillator model(w);
  for (bool reinit : {false, true}) {
    CvodeOptions o = tight();
    o.reinit_on_input_change = reinit;
    CvodeIntegrator integ(model, o);
    Eigen::VectorXd x0(2);
    model.initial_state(x0);
    integ.reset(0.0, x0);
    double x = x0[0], v = x0[1], max_err = 0.0;
    const double c = std::cos(w * h), s = std::sin(w * h);
    for (int k = 0; k < 2000; ++k) {
      const double u = input_at(k);
      // Exact solution over one sample with u held: oscillation about the static deflection u / w^2.
      const double xs = u / (w * w), dx = x - xs;
      const double x1 = xs + dx * c + v / w * s;
      v = -dx * w * s + v * c;
      x = x1;
      ASSERT_TRUE(integ.advance((k + 1) * h, &u)) << integ.last_error();
      ASSERT_DOUBLE_EQ(integ.time(), (k + 1) * h);
      max_err = std::max({max_err, std::abs(integ.state()[0] - x), std::abs(integ.state()[1] - v) / w});
    }
    EXPECT_LT(max_err, 1e-7) << "reinit_on_input_change = " << reinit;
    // Without reinit_on_input_change the history carries over the samples: only the reset reinitialised.
    EXPECT_EQ(integ.reinit_count(), reinit ? 1 + 2000 : 1);
    EXPECT_EQ(integ.root_events(), 0);
    if (!reinit) {
      EXPECT_GT(integ.total_steps(), 2000);  // (CVodeReInit restarts the step counter)
    }
    std::printf("oscillator (reinit on input change: %d): max error %.3g over 2000 samples\n", reinit,
                max_err);
  }
}

TEST(CvodeIntegrator, ExponentialsUnderZeroOrderHoldMatchClosedForm) {
  for (double a : {-30.0, 4.0}) {
    const double b = 2.0, h = 5e-4;
    const Exponential model(a, b);
    CvodeIntegrator integ(model, tight());
    Eigen::VectorXd x0(1);
    model.initial_state(x0);
    integ.reset(0.0, x0);
    double x = 1.0, max_rel = 0.0;
    const double e = std::exp(a * h);
    for (int k = 0; k < 2000; ++k) {  // 1 s: the growing one reaches e^4
      const double u = input_at(k);
      x = e * x + (e - 1.0) / a * b * u;
      ASSERT_TRUE(integ.advance((k + 1) * h, &u)) << integ.last_error();
      max_rel = std::max(max_rel, std::abs(integ.state()[0] - x) / std::max(1.0, std::abs(x)));
    }
    EXPECT_LT(max_rel, 1e-7) << "a = " << a;
    EXPECT_EQ(integ.state_vector().size(), 1);
    EXPECT_EQ(integ.state_vector()[0], integ.state()[0]);
  }
}

TEST(CvodeIntegrator, ReinitOnInputChangeRestartsAtEveryNewCommandAndStaysAccurate) {
  const Exponential model(-30.0, 2.0);
  CvodeOptions o = tight();
  o.reinit_on_input_change = true;
  CvodeIntegrator integ(model, o);
  Eigen::VectorXd x0(1);
  model.initial_state(x0);
  integ.reset(0.0, x0);
  const double h = 1e-3, e = std::exp(-30.0 * h);
  double x = 1.0;
  for (int k = 0; k < 100; ++k) {
    const double u = k < 50 ? 1.0 : static_cast<double>(k);  // constant, then changing every sample
    x = e * x + (e - 1.0) / -30.0 * 2.0 * u;
    ASSERT_TRUE(integ.advance((k + 1) * h, &u));
  }
  EXPECT_NEAR(integ.state()[0], x, 1e-7 * std::abs(x));
  // reset + first command (1.0 differs from the initial 0) + the 50 changes from k = 50 on.
  EXPECT_EQ(integ.reinit_count(), 1 + 1 + 50);
}

TEST(CvodeIntegrator, RootFunctionsStopAndReinitialiseAtEveryCrossing) {
  // x = cos(w t) crosses zero at t = (n + 1/2) pi / w.
  const double w = 2 * 3.14159265358979 * 7.0, h = 1e-3, t_end = 1.0;
  const Oscillator model(w, /*root_at_zero=*/true);
  CvodeIntegrator integ(model, tight());
  Eigen::VectorXd x0(2);
  model.initial_state(x0);
  integ.reset(0.0, x0);
  const double u = 0.0;
  for (int k = 0; k < 1000; ++k) ASSERT_TRUE(integ.advance((k + 1) * h, &u)) << integ.last_error();
  const long crossings = static_cast<long>(std::floor(w * t_end / 3.14159265358979 + 0.5));  // 14
  EXPECT_EQ(integ.root_events(), crossings);
  EXPECT_EQ(integ.reinit_count(), 1 + crossings);
  // The restarts do not cost accuracy.
  EXPECT_NEAR(integ.state()[0], std::cos(w * t_end), 1e-7);
  EXPECT_NEAR(integ.state()[1], -w * std::sin(w * t_end), 1e-7 * w);
  EXPECT_DOUBLE_EQ(integ.time(), t_end);
}

TEST(CvodeIntegrator, SetStateRestartsFromTheGivenState) {
  const Exponential model(-1.0, 0.0);
  CvodeIntegrator integ(model, tight());
  Eigen::VectorXd x(1);
  x << 1.0;
  integ.reset(0.0, x);
  const double u = 0.0;
  ASSERT_TRUE(integ.advance(0.5, &u));
  x << 2.0;
  integ.set_state(x);
  ASSERT_TRUE(integ.advance(1.0, &u));
  EXPECT_NEAR(integ.state()[0], 2.0 * std::exp(-0.5), 1e-9);
  EXPECT_EQ(integ.reinit_count(), 2);
}

TEST(CvodeIntegrator, FailureIsReportedThroughLastErrorWithoutThrowing) {
  {
    const Failing model(-1.0);  // the derivatives fail from the first call on
    CvodeIntegrator integ(model, {});
    Eigen::VectorXd x0(1);
    x0 << 1.0;
    integ.reset(0.0, x0);
    EXPECT_STREQ(integ.last_error(), "");
    const double u = 0.0;
    bool ok = true;
    EXPECT_NO_THROW(ok = integ.advance(1e-3, &u));
    EXPECT_FALSE(ok);
    EXPECT_THAT(integ.last_error(), StartsWith("CVode at t = 0 s: "));
    EXPECT_THAT(integ.last_error(), HasSubstr("CV_FIRST_RHSFUNC_ERR"));
  }
  {
    const Failing model(0.0105);  // fails later: CVODE retries smaller steps, then gives up
    CvodeIntegrator integ(model, {});
    Eigen::VectorXd x0(1);
    x0 << 1.0;
    integ.reset(0.0, x0);
    const double u = 0.0;
    int k = 0;
    bool ok = true;
    for (; k < 100 && ok; ++k) ok = integ.advance((k + 1) * 1e-3, &u);
    EXPECT_FALSE(ok);
    EXPECT_EQ(k, 11);  // the sample that contains t = 0.0105
    // CVODE shrinks the step towards t_fail until it runs out of steps (CV_TOO_MUCH_WORK) or of retries.
    EXPECT_THAT(integ.last_error(), StartsWith("CVode at t = 0.0105"));
    std::printf("late failure: %s\n", integ.last_error());
  }
}

// SUNDIALS 6 returns a malloc'ed string from CVodeGetReturnFlagName (the caller frees it); this documents
// that the integrator's failure path, which formats that name, is the one place that allocates.
TEST(CvodeIntegrator, CvodeGetReturnFlagNameAllocates) {
  amb::test::AllocationCounter counter;
  char* name = CVodeGetReturnFlagName(CV_TOO_MUCH_WORK);
  const std::size_t n = counter.count();
  EXPECT_STREQ(name, "CV_TOO_MUCH_WORK");
  std::free(name);
  EXPECT_EQ(n, 1u);
}

BeamParameters beam_params() {
  return parse_beam_parameters(config::parse_file("configs/rigs/beam.toml"), "beam.toml");
}

TEST(CvodeIntegrator, BeamBackendRealTimePathDoesNotAllocate) {
  BeamScenario sc;
  sc.speed = SpeedProfile::constant(980 * kRpmToRadS);  // the unbalance torque acts as well
  sc.sensor_noise_std_V = 0.01;
  BeamBackend backend(beam_params(), sc);
  backend.configure();
  ChannelVector u;
  u.size = 1;
  Measurement m;
  Truth tr;
  // Bang the beam from rail to rail: +2 V pulls it to the lower rail, -2 V to the upper one, 0 lets the
  // motor weight tip it, and a NaN is replaced by 0 inside step().
  auto command = [](int k) {
    const int phase = (k / 120) % 4;
    if (k % 997 == 0) return std::numeric_limits<double>::quiet_NaN();
    return phase == 0 ? 2.0 : phase == 1 ? 0.0 : phase == 2 ? -2.0 : 0.5;
  };
  int k = 0;
  for (; k < 500; ++k) {  // warm-up, with contacts
    u[0] = command(k);
    ASSERT_EQ(backend.step(u), StepStatus::kOk) << backend.last_error();
  }
  const long roots_before = backend.integrator().root_events();
  std::uint32_t touchdowns_before = 0;
  backend.truth(tr);
  touchdowns_before = tr.touchdown_events;
  int steps_in_contact = 0;
  bool all_ok = true;
  amb::test::AllocationCounter counter;
  for (int i = 0; i < 2000; ++i, ++k) {
    backend.measure(m);
    u[0] = command(k);
    all_ok = all_ok && backend.step(u) == StepStatus::kOk;
    backend.truth(tr);
    steps_in_contact += tr.contact ? 1 : 0;
  }
  const std::size_t allocations = counter.count();
  EXPECT_TRUE(all_ok) << backend.last_error();
  EXPECT_EQ(allocations, 0u);
  // The 2000 steps really did hit the rails.
  EXPECT_GT(backend.integrator().root_events() - roots_before, 10);
  EXPECT_GT(tr.touchdown_events, touchdowns_before + 5);
  EXPECT_GT(steps_in_contact, 200);
  std::printf("2000 steps: %zu allocations, %ld root events, %u touchdowns, %d steps in contact\n",
              allocations, backend.integrator().root_events() - roots_before,
              tr.touchdown_events - touchdowns_before, steps_in_contact);
}

}  // namespace
}  // namespace amb::plant
