// The first beam controller: delay-aware LQG (observer_feedback.hpp) on the linearised beam (6.8).
//
// Checks: the discrete closed loop is Schur for the delay each design assumed (L = 1, 2, 3, 5) and its
// spectrum is the union of the LQR and estimator spectra (separation); the delay-unaware design loses
// stability at a large loop delay; the controller object and its exported StateSpace give the same
// commands; update() does not allocate; untrusted inputs are rejected and the output is clipped; and on the
// nonlinear CVODE plant the controller lifts the beam off the rail and holds it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/control/observer_feedback.hpp"
#include "core/control/state_space_controller.hpp"
#include "core/design/beam_design.hpp"
#include "core/design/closed_loop.hpp"
#include "core/design/delay_margin.hpp"
#include "core/numerics/discretize.hpp"
#include "core/backend/beam_backend.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::control {
namespace {

const plant::BeamParameters& beam_params() {
  static const plant::BeamParameters p =
      plant::parse_beam_parameters(config::parse_file("configs/rigs/beam.toml"), "beam.toml");
  return p;
}

double sample_time() { return 1.0 / beam_params().sample_rate_hz; }

numerics::StateSpace discrete_beam() {
  return numerics::c2d_zoh(beam_design_plant(beam_params()), sample_time());
}

ObserverFeedbackDesign design(int L) { return design_beam_lqg(beam_params(), L, default_beam_weights()); }

TEST(BeamDesignPlant, IsTheLinearisationInRigUnits) {
  const auto s = beam_design_plant(beam_params());
  EXPECT_NEAR(s.A(1, 0), 900.0, 1e-9);
  EXPECT_NEAR(s.B(1, 0), -14.4 * 0.5, 1e-12);  // rad/s^2 per A times A per V
  EXPECT_NEAR(s.C(0, 0), 500.0, 1e-12);        // V per rad
  EXPECT_EQ(s.Ts, 0.0);
  EXPECT_EQ(sample_time(), 5e-4);
}

TEST(BeamLqg, ClosedLoopIsSchurForTheDelayItWasDesignedFor) {
  const numerics::StateSpace P = discrete_beam();
  for (int L : {1, 2, 3, 5}) {
    const ObserverFeedbackDesign d = design(L);
    const numerics::StateSpace K = to_state_space(d);
    ASSERT_NO_THROW(K.validate());
    EXPECT_EQ(K.states(), 2 + L + 1);
    const double rho = closed_loop_spectral_radius(P, K, L);
    EXPECT_LT(rho, 1.0) << "L = " << L;
    // Separation: the loop's spectrum is that of the LQR on z = [x; b; q], of the estimator Phi (I - M C),
    // and L zeros (the controller's copy of the commands in flight). Rebuild the augmented system here.
    const int n = 2, nz = n + L + 1;
    Eigen::MatrixXd Az = Eigen::MatrixXd::Zero(nz, nz), Bz = Eigen::MatrixXd::Zero(nz, 1);
    Az.topLeftCorner(n, n) = d.Phi;
    Az.block(0, n, n, 1) = d.Gamma;
    for (int i = 0; i + 1 < L; ++i) Az(n + i, n + i + 1) = 1.0;
    Bz(n + L - 1, 0) = 1.0;
    Az.block(n + L, 0, 1, n) = d.Ts * d.C;
    Az(n + L, n + L) = 1.0;
    Eigen::MatrixXd Kz(1, nz);
    Kz << d.Kx, d.Kb, d.Kq;
    const double rho_lqr = numerics::spectral_radius(Az - Bz * Kz);
    const double rho_est = numerics::spectral_radius(d.Phi * (Eigen::Matrix2d::Identity() - d.M * d.C));
    EXPECT_NEAR(rho, std::max(rho_lqr, rho_est), 1e-6) << "L = " << L;
    std::printf("L = %d: closed-loop spectral radius %.6f (LQR %.6f, estimator %.6f)\n", L, rho, rho_lqr,
                rho_est);
  }
}

// Golden values from an independent implementation (SciPy expm + solve_discrete_are):
//   /usr/bin/python3 tests/control/golden/beam_lqg.py
TEST(BeamLqg, GainsMatchAnIndependentSciPyDesign) {
  const ObserverFeedbackDesign d = design(3);
  const double K_scipy[6] = {-2148.648709751092,  -26.59968756865894,  0.09386569249806599,
                             0.09012533585281224, 0.08646953088491173, -143.64820595003326};
  Eigen::RowVectorXd K(6);
  K << d.Kx, d.Kb, d.Kq;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(K[i], K_scipy[i], 1e-6 * std::abs(K_scipy[i])) << i;
  EXPECT_NEAR(d.M(0, 0), 0.00025383754696025267, 1e-6 * 0.00025383754696025267);
  EXPECT_NEAR(d.M(1, 0), 0.03443995714516391, 1e-6 * 0.03443995714516391);
  // Spectral radii: LQR part 0.9780973347570730, estimator 0.9343414379992372.
  EXPECT_NEAR(closed_loop_spectral_radius(discrete_beam(), to_state_space(d), 3), 0.978097334757073, 1e-9);
  EXPECT_NEAR(numerics::spectral_radius(d.Phi * (Eigen::Matrix2d::Identity() - d.M * d.C)),
              0.9343414379992372, 1e-9);
}

TEST(BeamLqg, TheDelayUnawareDesignLosesStabilityAtALargeDelay) {
  const numerics::StateSpace P = discrete_beam();
  const numerics::StateSpace K1 = to_state_space(design(1));
  LoopDelayOptions o;
  o.max_delay_steps = 20;
  o.compute_sensitivity = false;
  o.stop_at_first_unstable = true;
  const LoopDelayMargin m = loop_delay_margin(
      P, [&K1](int) { return K1; }, o);
  for (const LoopDelayPoint& p : m.points) {
    std::printf("design L = 1 run at L = %2d: spectral radius %.6f\n", p.delay_steps, p.spectral_radius);
  }
  const int first_unstable = m.first_unstable_steps;
  ASSERT_GT(first_unstable, 1) << "the delay-unaware design is not stable even for its own delay";
  ASSERT_LE(first_unstable, 12) << "no loss of stability up to 12 samples: the delay would not matter";
  // The design that knows the delay is stable there.
  EXPECT_LT(closed_loop_spectral_radius(P, to_state_space(design(first_unstable)), first_unstable), 1.0);
  // And stays unstable a little beyond it.
  EXPECT_GE(closed_loop_spectral_radius(P, K1, first_unstable + 2), 1.0);
}

// Linear discrete plant with the controller in the loop (commands in flight for L samples) and seeded
// sensor noise; returns the sensor samples the controller saw and the commands it gave.
struct Trace {
  std::vector<double> y, u;
  bool saturated = false;
};

Trace run_linear_loop(ObserverFeedbackController& c, const ObserverFeedbackDesign& d, int steps) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 2e-3);
  Eigen::Vector2d x(2e-4, 0.0);  // 0.1 V off centre
  std::vector<double> in_flight(static_cast<std::size_t>(d.loop_delay_steps), 0.0);
  Trace t;
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 1;
  for (int k = 0; k < steps; ++k) {
    const double y = (d.C * x)(0) + noise(rng);
    in.step = k;
    in.sensor_V[0] = y;
    c.update(in, out);
    t.saturated = t.saturated || out.saturated;
    t.y.push_back(y);
    t.u.push_back(out.command_V[0]);
    const std::size_t slot = static_cast<std::size_t>(k % d.loop_delay_steps);
    const double applied = in_flight[slot];  // computed L samples ago
    in_flight[slot] = out.command_V[0];
    x = d.Phi * x + d.Gamma * applied;
  }
  return t;
}

TEST(BeamLqg, ControllerAndExportedStateSpaceGiveTheSameCommands) {
  for (int L : {1, 3}) {
    const ObserverFeedbackDesign d = design(L);
    ObserverFeedbackController c(d, "beam_lqg", beam_params().command_limit_V, 10.0);
    c.configure();
    c.activate();
    const Trace t = run_linear_loop(c, d, 2000);
    ASSERT_FALSE(t.saturated) << "the comparison holds only while unsaturated";
    // The exported form, simulated by hand from zero state on the same inputs.
    const numerics::StateSpace K = to_state_space(d);
    Eigen::VectorXd xi = Eigen::VectorXd::Zero(K.states());
    double max_diff = 0.0, max_u = 0.0;
    for (std::size_t k = 0; k < t.y.size(); ++k) {
      const Eigen::VectorXd y = Eigen::VectorXd::Constant(1, t.y[k]);
      const double u = (K.C * xi + K.D * y)(0);
      xi = K.A * xi + K.B * y;
      max_diff = std::max(max_diff, std::abs(u - t.u[k]));
      max_u = std::max(max_u, std::abs(u));
    }
    EXPECT_LT(max_diff, 1e-9) << "L = " << L;
    EXPECT_GT(max_u, 1e-2);  // the commands were not trivially zero
    // And hosted in a StateSpaceController.
    StateSpaceControllerOptions o;
    o.loop_delay_steps = L;
    o.command_limit_V = beam_params().command_limit_V;
    StateSpaceController ss(K, o);
    ss.configure();
    ss.activate();
    ControllerInput in;
    ControllerOutput out;
    in.sensor_V.size = 1;
    double max_diff_ss = 0.0;
    for (std::size_t k = 0; k < t.y.size(); ++k) {
      in.sensor_V[0] = t.y[k];
      ss.update(in, out);
      max_diff_ss = std::max(max_diff_ss, std::abs(out.command_V[0] - t.u[k]));
    }
    EXPECT_LT(max_diff_ss, 1e-9) << "L = " << L;
    std::printf(
        "L = %d: max |u_controller - u_statespace| = %.3g (hand), %.3g (StateSpaceController), max |u| %.3g "
        "V\n",
        L, max_diff, max_diff_ss, max_u);
  }
}

// The linear loop again, noise-free, with an episode where the plant holds `other_V` in place of the
// controller's commands (the rig's fallback after commands were lost), and the rig's report of what the plant
// held over the interval before each sample (ControllerInput::applied_command_V) given or not.
struct EpisodeTrace {
  std::vector<double> u;
  double peak_after_rad = 0.0;  // largest |theta| from the episode's end on
};

EpisodeTrace run_episode(const ObserverFeedbackDesign& d, bool report, int from, int to, double other_V) {
  ObserverFeedbackController c(d, "beam_lqg", 1e9, 1e9);  // no clipping: the linear loop
  c.configure();
  c.activate();
  Eigen::Vector2d x(2e-4, 0.0);
  std::vector<double> in_flight(static_cast<std::size_t>(d.loop_delay_steps), 0.0);
  double held = 0.0;  // over the interval before this sample
  EpisodeTrace t;
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 1;
  in.applied_command_V.size = report ? 1 : 0;
  for (int k = 0; k < 4000; ++k) {
    in.step = k;
    in.sensor_V[0] = (d.C * x)(0);
    in.applied_command_V[0] = held;
    c.update(in, out);
    t.u.push_back(out.command_V[0]);
    const std::size_t slot = static_cast<std::size_t>(k % d.loop_delay_steps);
    held = k >= from && k < to ? other_V : in_flight[slot];
    in_flight[slot] = out.command_V[0];
    x = d.Phi * x + d.Gamma * held;
    if (k >= to) t.peak_after_rad = std::max(t.peak_after_rad, std::abs(x(0)));
  }
  return t;
}

TEST(BeamLqg, TheRigsReportOfTheHeldCommandCorrectsThePrediction) {
  // The slow observer of the differential regulator's unregulated baseline (process_noise 1e-6), where an
  // uncorrected prediction hurts most, and the default one.
  BeamLqgTuning soft;
  soft.integral_weight = 2500.0;
  soft.process_noise = 1e-6;
  for (const BeamLqgTuning& t : {BeamLqgTuning{}, soft}) {
    const ObserverFeedbackDesign d = design_beam_lqg(beam_params(), 3, beam_lqg_weights(t));
    // The report of the controller's own commands changes nothing, to the last bit.
    const EpisodeTrace a = run_episode(d, false, 0, 0, 0.0), b = run_episode(d, true, 0, 0, 0.0);
    EXPECT_EQ(a.u, b.u);
    // 10 ms of the plant holding 0.5 V instead (20 samples at 2 kHz): with the report the controller knows
    // what the plant got and the beam swings less afterwards.
    const EpisodeTrace blind = run_episode(d, false, 400, 420, 0.5);
    const EpisodeTrace told = run_episode(d, true, 400, 420, 0.5);
    std::printf("process_noise %.0e: largest tilt after the episode %.3g mrad told, %.3g mrad not told\n",
                t.process_noise, 1e3 * told.peak_after_rad, 1e3 * blind.peak_after_rad);
    EXPECT_LT(told.peak_after_rad, 0.8 * blind.peak_after_rad) << "process_noise " << t.process_noise;
  }
}

template <typename C>
std::size_t allocations_in_updates(C& c) {
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 1;
  amb::test::AllocationCounter counter;
  for (int k = 0; k < 1000; ++k) {
    in.step = k;
    in.sensor_V[0] = k % 50 == 0 ? kNoValue : (k % 77 == 0 ? 50.0 : 0.5 * std::sin(0.01 * k));
    c.update(in, out);
  }
  return counter.count();
}

TEST(BeamLqg, UpdateDoesNotAllocate) {
  const ObserverFeedbackDesign d = design(3);
  ObserverFeedbackController c(d, "beam_lqg", 2.0, 10.0);
  c.configure();
  c.activate();
  EXPECT_EQ(allocations_in_updates(c), 0u);
  StateSpaceControllerOptions o;
  o.loop_delay_steps = 3;
  o.command_limit_V = 2.0;
  StateSpaceController ss(to_state_space(d), o);
  ss.configure();
  ss.activate();
  EXPECT_EQ(allocations_in_updates(ss), 0u);
}

template <typename C>
void expect_untrusted_inputs_rejected(C& c, double limit) {
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 1;
  for (int k = 0; k < 20; ++k) {  // a normal history first
    in.sensor_V[0] = 0.05;
    c.update(in, out);
    ASSERT_FALSE(out.input_rejected);
  }
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {kNoValue, inf, -inf, 10.5, -1e300}) {
    in.sensor_V[0] = bad;
    c.update(in, out);
    EXPECT_TRUE(out.input_rejected) << bad;
    ASSERT_EQ(out.command_V.size, 1u);
    EXPECT_TRUE(std::isfinite(out.command_V[0])) << bad;
    EXPECT_LE(std::abs(out.command_V[0]), limit) << bad;
  }
  // A missing channel is a missing value.
  in.sensor_V.size = 0;
  c.update(in, out);
  EXPECT_TRUE(out.input_rejected);
  EXPECT_TRUE(std::isfinite(out.command_V[0]));
  // Good data again: accepted.
  in.sensor_V.size = 1;
  in.sensor_V[0] = 0.05;
  c.update(in, out);
  EXPECT_FALSE(out.input_rejected);
}

TEST(BeamLqg, UntrustedInputsAreRejectedAndTheCommandStaysFiniteAndInRange) {
  const ObserverFeedbackDesign d = design(2);
  ObserverFeedbackController c(d, "beam_lqg", 2.0, 10.0);
  c.configure();
  c.activate();
  expect_untrusted_inputs_rejected(c, 2.0);
  StateSpaceControllerOptions o;
  o.loop_delay_steps = 2;
  o.command_limit_V = 2.0;
  o.sensor_limit_V = 10.0;
  StateSpaceController ss(to_state_space(d), o);
  ss.configure();
  ss.activate();
  expect_untrusted_inputs_rejected(ss, 2.0);
}

template <typename C>
void expect_clipping_sets_saturated(C& c, double limit) {
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 1;
  in.sensor_V[0] = 9.0;  // 18 mrad: a valid reading far beyond the linear range
  c.update(in, out);
  EXPECT_TRUE(out.saturated);
  EXPECT_FALSE(out.input_rejected);
  EXPECT_EQ(std::abs(out.command_V[0]), limit);
  in.sensor_V[0] = -9.0;
  for (int k = 0; k < 5; ++k) c.update(in, out);
  EXPECT_TRUE(out.saturated);
  EXPECT_EQ(std::abs(out.command_V[0]), limit);
}

TEST(BeamLqg, OutputClippingSetsSaturated) {
  const ObserverFeedbackDesign d = design(1);
  ObserverFeedbackController c(d, "beam_lqg", 2.0, 10.0);
  c.configure();
  c.activate();
  expect_clipping_sets_saturated(c, 2.0);
  StateSpaceControllerOptions o;
  o.command_limit_V = 2.0;
  StateSpaceController ss(to_state_space(d), o);
  ss.configure();
  ss.activate();
  expect_clipping_sets_saturated(ss, 2.0);
  // Inactive: zero command, nothing flagged.
  c.deactivate();
  ControllerInput in;
  ControllerOutput out;
  in.sensor_V.size = 1;
  in.sensor_V[0] = 9.0;
  c.update(in, out);
  EXPECT_EQ(out.command_V[0], 0.0);
  EXPECT_FALSE(out.saturated);
}

// The nonlinear plant (6.4)-(6.7) integrated by CVODE, the controller in the loop with a FIFO of L commands
// in flight: the command computed from sample k is held over [t_{k+L}, t_{k+L+1}).
struct LiftOff {
  double final_theta = 0.0, max_abs_theta_last_half_s = 0.0;
  bool lifted = false;
  std::uint32_t touchdowns_at_lift_off = 0, touchdowns_final = 0;
  bool contact_final = true, solver_ok = true, contact_after_lift_off = false;
  int lift_off_step = -1;
};

LiftOff run_lift_off(int L, int steps) {
  plant::BeamScenario sc;
  sc.initial_angle_rad = -beam_params().rail_angle_rad;  // resting on the lower rail
  plant::BeamBackend rig(beam_params(), sc);
  rig.configure();
  const ObserverFeedbackDesign d = design(L);
  ObserverFeedbackController c(d, "beam_lqg", beam_params().command_limit_V, 10.0);
  c.configure();
  c.activate();
  std::vector<ChannelVector> fifo(static_cast<std::size_t>(L));
  for (auto& v : fifo) v.size = 1;
  plant::Measurement m;
  plant::Truth tr;
  ControllerInput in;
  ControllerOutput out;
  LiftOff r;
  for (int k = 0; k < steps; ++k) {
    rig.measure(m);
    in.step = k;
    in.sensor_V = m.sensor_V;
    c.update(in, out);
    const std::size_t slot = static_cast<std::size_t>(k % L);
    const ChannelVector applied = fifo[slot];
    fifo[slot] = out.command_V;
    if (rig.step(applied) != plant::StepStatus::kOk) {
      r.solver_ok = false;
      break;
    }
    rig.truth(tr);
    // Lift-off: 0.1 mrad clear of the rail (while it creeps off, the contact may open and close a few
    // times with the beam still touching the rail to within a micro-radian).
    if (!r.lifted && std::abs(tr.displacement_sensor_m[0]) < beam_params().rail_angle_rad - 1e-4) {
      r.lifted = true;
      r.lift_off_step = k;
      r.touchdowns_at_lift_off = tr.touchdown_events;
    }
    if (r.lifted && tr.contact) r.contact_after_lift_off = true;
    if (k >= steps - 1000)
      r.max_abs_theta_last_half_s =
          std::max(r.max_abs_theta_last_half_s, std::abs(tr.displacement_sensor_m[0]));
  }
  r.final_theta = tr.displacement_sensor_m[0];
  r.touchdowns_final = tr.touchdown_events;
  r.contact_final = tr.contact;
  return r;
}

TEST(BeamLqg, LiftsTheBeamOffTheRailAndHoldsItOnTheNonlinearPlant) {
  for (int L : {1, 3}) {
    const LiftOff r = run_lift_off(L, 4000);  // 2 s
    ASSERT_TRUE(r.solver_ok) << "L = " << L;
    ASSERT_TRUE(r.lifted) << "L = " << L;
    EXPECT_LT(std::abs(r.final_theta), 5e-4) << "L = " << L;
    EXPECT_EQ(r.touchdowns_final, r.touchdowns_at_lift_off)
        << "L = " << L << ": touched a rail after lift-off";
    EXPECT_FALSE(r.contact_final);
    EXPECT_FALSE(r.contact_after_lift_off);
    std::printf(
        "L = %d: lift-off at step %d, final theta %.3g rad, max |theta| over the last 0.5 s %.3g rad\n", L,
        r.lift_off_step, r.final_theta, r.max_abs_theta_last_half_s);
  }
}

}  // namespace
}  // namespace amb::control
