// Exact delay margins (core/design/delay_margin.hpp) and Controller::linear_model().
//
// Checks, each against an independent computation (the NumPy/SciPy numbers are committed under
// tests/control/golden/, each file written by the script beside it; tests/support/golden.hpp reruns the
// script when SciPy is there and checks the committed numbers still match):
//   - a scalar sampled loop x[k+1] = a x[k] + b u[k-d], u = -k x: spectral radius per d, the margin and the
//     first unstable delay match the roots of z^{d+1} - a z^d + b k (numpy.roots by /usr/bin/python3), for
//     a fixed gain and for a gain that depends on d (the "matched" path);
//   - |S|max of a known loop against a dense SciPy evaluation of S(z) = z (z - a) / (z^2 - a z + k b), and
//     output_sensitivity_matrix() against the closed loop's own state-space model with an output disturbance;
//   - the ISO 14839-3 zone boundaries on 20 log10 |S|max (9.5, 12, 14 dB);
//   - the rightmost roots of x' = a x + b x(t - tau) against the Lambert-W formula
//     s = a + W_0(b tau e^{-a tau}) / tau (scipy.special.lambertw); the crossing of x' = -x(t - tau) at
//     tau = pi / 2 (closed form); the TPF scan x' = a x + b k e^{aD} x(t - D) against a SciPy brentq solution
//     of the crossing conditions;
//   - loop delay <-> cable length against link::propagation_delay_s and the lockstep rounding;
//   - the decentralized PID of configs/experiments/rotor_levitation_pid_1ts.toml on the 92-state full model
//     is stable at a loop delay of 1 sample (its margin) and not at 2;
//   - linear_model() of the PID, state-space and observer-feedback controllers.
#include "core/design/delay_margin.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include "core/control/observer_feedback.hpp"
#include "core/control/pid_controller.hpp"
#include "core/control/state_space_controller.hpp"
#include "core/design/closed_loop.hpp"
#include "core/link/delay_profile.hpp"
#include "core/monitor/standards.hpp"
#include "core/numerics/discretize.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/experiment/experiment.hpp"
#include "core/design/controller_factory.hpp"
#include "tests/support/golden.hpp"

namespace amb::control {
namespace {

using cd = std::complex<double>;
using numerics::DdeDelayScan;
using numerics::DdeOptions;
using numerics::DdeRoot;
using numerics::DdeSpectrum;
using numerics::rightmost_dde_roots;
using numerics::scan_dde_delays;

using test::committed_golden;

numerics::StateSpace scalar(double a, double b, double c, double d, double ts) {
  numerics::StateSpace s;
  s.A = Eigen::MatrixXd::Constant(1, 1, a);
  s.B = Eigen::MatrixXd::Constant(1, 1, b);
  s.C = Eigen::MatrixXd::Constant(1, 1, c);
  s.D = Eigen::MatrixXd::Constant(1, 1, d);
  s.Ts = ts;
  return s;
}

numerics::StateSpace static_gain(double k, double ts) {
  numerics::StateSpace s;
  s.A = Eigen::MatrixXd::Zero(0, 0);
  s.B = Eigen::MatrixXd::Zero(0, 1);
  s.C = Eigen::MatrixXd::Zero(1, 0);
  s.D = Eigen::MatrixXd::Constant(1, 1, k);
  s.Ts = ts;
  return s;
}

constexpr double kTs = 1e-3;

// ---------------------------------------------------------------------------------------------------
// Sampled loop

TEST(LoopDelayMargin, ScalarLoopMatchesTheRootsOfItsCharacteristicPolynomial) {
  // x[k+1] = 1.03 x + u[k-d], u = -0.2 x:  z^{d+1} - 1.03 z^d + 0.2 = 0.
  const double a = 1.03, b = 1.0, k = 0.2;
  const auto rho_np = committed_golden("tests/control/golden/scalar_loop_rho", 1e-12);
  ASSERT_EQ(rho_np.size(), 40u);
  LoopDelayOptions o;
  o.max_delay_steps = 40;
  o.compute_sensitivity = false;
  const numerics::StateSpace P = scalar(a, b, 1.0, 0.0, kTs), K = static_gain(-k, kTs);
  const LoopDelayMargin m = loop_delay_margin(
      P, [&](int) { return K; }, o);
  ASSERT_EQ(m.points.size(), 40u);
  int first_unstable_np = 0;
  for (int d = 1; d <= 40; ++d) {
    EXPECT_EQ(m.points[d - 1].delay_steps, d);
    EXPECT_NEAR(m.points[d - 1].spectral_radius, rho_np[d - 1], 1e-9) << "d = " << d;
    EXPECT_EQ(m.points[d - 1].stable, rho_np[d - 1] < 1.0) << "d = " << d;
    if (first_unstable_np == 0 && rho_np[d - 1] >= 1.0) first_unstable_np = d;
  }
  EXPECT_EQ(first_unstable_np, 7);  // (recorded from the numpy output: rho(6) = 0.98679, rho(7) = 1.00303)
  EXPECT_EQ(m.first_unstable_steps, first_unstable_np);
  EXPECT_EQ(m.margin_steps, first_unstable_np - 1);
}

TEST(LoopDelayMargin, MatchedControllerIsRebuiltForEveryDelay) {
  // The gain shrinks with the delay, k(d) = 0.6 / (d + 1): stable at every delay up to 40.
  const auto rho_np = committed_golden("tests/control/golden/matched_loop_rho", 1e-12);
  ASSERT_EQ(rho_np.size(), 40u);
  const numerics::StateSpace P = scalar(1.01, 1.0, 1.0, 0.0, kTs);
  std::vector<int> asked;
  LoopDelayOptions o;
  o.max_delay_steps = 40;
  o.compute_sensitivity = false;
  const LoopDelayMargin m = loop_delay_margin(
      P,
      [&](int d) {
        asked.push_back(d);
        return static_gain(-0.6 / (d + 1), kTs);
      },
      o);
  ASSERT_EQ(asked.size(), 40u);
  for (int d = 1; d <= 40; ++d) {
    EXPECT_EQ(asked[d - 1], d);
    EXPECT_NEAR(m.points[d - 1].spectral_radius, rho_np[d - 1], 1e-9) << "d = " << d;
  }
  EXPECT_EQ(m.first_unstable_steps, 0);
  EXPECT_EQ(m.margin_steps, 40);
}

TEST(LoopDelayMargin, RejectsBadArguments) {
  const numerics::StateSpace P = scalar(1.01, 1.0, 1.0, 0.0, kTs);
  LoopDelayOptions o;
  o.max_delay_steps = 0;
  EXPECT_THROW(loop_delay_margin(
                   P, [&](int) { return static_gain(-0.2, kTs); }, o),
               std::invalid_argument);
  o.max_delay_steps = 2;
  EXPECT_THROW(loop_delay_margin(
                   P, [&](int) { return static_gain(-0.2, 2 * kTs); }, o),
               std::invalid_argument);
  EXPECT_THROW(loop_delay_margin(
                   scalar(1.01, 1.0, 1.0, 0.5, kTs), [&](int) { return static_gain(-0.2, kTs); }, o),
               std::invalid_argument);
}

TEST(Sensitivity, PeakOfAKnownLoopMatchesADenseSciPyEvaluation) {
  // P = b / (z - a), K = -k, one sample of delay: S(z) = z (z - a) / (z^2 - a z + k b).
  const double a = 0.95, b = 0.5, k = 0.9;
  const auto ref = committed_golden("tests/control/golden/sensitivity_peak", 1e-10);
  ASSERT_EQ(ref.size(), 2u);
  const SensitivityPeak s = output_sensitivity_peak(scalar(a, b, 1.0, 0.0, kTs), static_gain(-k, kTs), 1);
  EXPECT_NEAR(s.peak, ref[0], 1e-9 * ref[0]);
  EXPECT_NEAR(s.frequency_hz, ref[1], 1e-4);
  EXPECT_NEAR(s.peak_db(), 20.0 * std::log10(ref[0]), 1e-8);
  // The loop is stable (z^2 - 0.95 z + 0.45) and its peak is well above 1 (a poor margin).
  EXPECT_GT(s.peak, 1.5);
}

TEST(Sensitivity, EqualsTheClosedLoopTransferFromAnOutputDisturbance) {
  // A 2x2 plant with a dynamic controller, L = 2. Closed loop with an output disturbance w:
  //   y = C x + w is what the controller sees and what is measured, so S = I + Ccl (zI - Acl)^-1 Bw.
  numerics::StateSpace P;
  P.A = Eigen::MatrixXd{{1.01, 0.1, 0.0}, {0.0, 0.9, 0.05}, {0.02, 0.0, 0.8}};
  P.B = Eigen::MatrixXd{{1.0, 0.0}, {0.2, 0.5}, {0.0, 1.0}};
  P.C = Eigen::MatrixXd{{1.0, 0.0, 0.3}, {0.0, 1.0, 0.0}};
  P.D = Eigen::MatrixXd::Zero(2, 2);
  P.Ts = kTs;
  numerics::StateSpace K;
  K.A = Eigen::MatrixXd{{0.5, 0.1}, {0.0, 0.3}};
  K.B = Eigen::MatrixXd{{0.1, 0.0}, {0.0, 0.2}};
  K.C = Eigen::MatrixXd{{-0.3, 0.0}, {0.1, -0.2}};
  K.D = Eigen::MatrixXd{{-0.4, 0.05}, {0.0, -0.3}};
  K.Ts = kTs;
  const int L = 2, n = 3, nc = 2, m = 2;
  const Eigen::MatrixXd Acl = discrete_closed_loop(P, K, L);
  ASSERT_LT(numerics::spectral_radius(Acl), 1.0);
  Eigen::MatrixXd Bw = Eigen::MatrixXd::Zero(Acl.rows(), 2), Ccl = Eigen::MatrixXd::Zero(2, Acl.rows());
  Bw.block(n, 0, nc, 2) = K.B;                    // xi' = Ac xi + Bc (C x + w)
  Bw.block(n + nc + (L - 1) * m, 0, m, 2) = K.D;  // newest command = Cc xi + Dc (C x + w)
  Ccl.leftCols(n) = P.C;
  for (const double f : {0.0, 3.0, 47.0, 160.0, 499.0}) {
    const cd z = std::polar(1.0, 2.0 * std::numbers::pi * f * kTs);
    const Eigen::MatrixXcd Sref =
        Eigen::MatrixXcd::Identity(2, 2) +
        Ccl.cast<cd>() * (z * Eigen::MatrixXcd::Identity(Acl.rows(), Acl.rows()) - Acl.cast<cd>())
                             .partialPivLu()
                             .solve(Bw.cast<cd>());
    const Eigen::MatrixXcd S = output_sensitivity_matrix(P, K, L, f);
    EXPECT_LT((S - Sref).norm(), 1e-10 * Sref.norm()) << "f = " << f;
  }
  // The peak is at least the largest singular value seen at those frequencies.
  const SensitivityPeak pk = output_sensitivity_peak(P, K, L);
  for (const double f : {3.0, 47.0, 160.0}) {
    EXPECT_GE(pk.peak,
              Eigen::JacobiSVD<Eigen::MatrixXcd>(output_sensitivity_matrix(P, K, L, f)).singularValues()(0));
  }
}

TEST(Sensitivity, Iso14839_3ZoneBoundariesOnThePeakInDecibels) {
  // The project's ISO 14839-3 zones (core/monitor/standards.hpp): A < 9.5 dB <= B < 12 dB <= C < 14 dB <= D,
  // i.e. |S|max < 2.985, < 3.981, < 5.012.
  auto zone = [](double peak) {
    SensitivityPeak s;
    s.peak = peak;
    return monitor::iso14839_3_zone(s.peak_db());
  };
  EXPECT_EQ(zone(1.5), monitor::Zone::kA);
  EXPECT_EQ(zone(2.98), monitor::Zone::kA);
  EXPECT_EQ(zone(2.99), monitor::Zone::kB);  // 9.513 dB: above 9.5 dB although below 3
  EXPECT_EQ(zone(3.0), monitor::Zone::kB);
  EXPECT_EQ(zone(3.98), monitor::Zone::kB);
  EXPECT_EQ(zone(3.99), monitor::Zone::kC);
  EXPECT_EQ(zone(5.01), monitor::Zone::kC);
  EXPECT_EQ(zone(5.02), monitor::Zone::kD);
  SensitivityPeak s;
  s.peak = std::pow(10.0, 9.5 / 20.0);
  EXPECT_NEAR(s.peak_db(), 9.5, 1e-12);
}

TEST(CableLength, InvertsThePropagationDelayOfTheLinkAndItsLockstepRounding) {
  const double ts = 1.0 / 12000.0, vf = 0.67;
  EXPECT_EQ(cable_delay_s_for_loop_delay(1, ts), 0.0);
  EXPECT_EQ(cable_length_km_for_loop_delay(1, ts, vf), 0.0);
  for (int d : {3, 9, 41}) {
    link::DirectionConfig c;
    c.propagation = link::PropagationForm::kCable;
    c.velocity_factor = vf;
    c.cable_length_km = cable_length_km_for_loop_delay(d, ts, vf);
    EXPECT_NEAR(link::propagation_delay_s(c), (d - 1) * ts / 2.0, 1e-15);
    // Both directions at that length: uplink + downlink + 1 computation sample = d.
    EXPECT_EQ(2 * link::lockstep_delay(link::propagation_delay_s(c), ts).steps + 1, d);
  }
  // 9 samples at 12 kHz: 4 / 12000 s each way, 66.95 km of fibre.
  EXPECT_NEAR(cable_length_km_for_loop_delay(9, ts, vf), 4.0 / 12000.0 * 0.67 * 299792.458, 1e-9);
  EXPECT_THROW(cable_length_km_for_loop_delay(0, ts, vf), std::invalid_argument);
  EXPECT_THROW(cable_length_km_for_loop_delay(3, ts, 1.4), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------------
// Delay differential equations

TEST(DdeRoots, ScalarRightmostRootMatchesLambertW) {
  // x' = a x + b x(t - tau): s = a + W_0(b tau e^{-a tau}) / tau is the rightmost root.
  const auto ref = committed_golden("tests/control/golden/dde_lambertw_roots", 1e-12, 1e-12);
  ASSERT_EQ(ref.size(), 6u);
  const double cases[3][3] = {{-1.0, -2.0, 1.0}, {0.5, -0.2, 0.5}, {200.0, -900.0, 2e-3}};
  for (int i = 0; i < 3; ++i) {
    const Eigen::MatrixXd A0 = Eigen::MatrixXd::Constant(1, 1, cases[i][0]);
    const Eigen::MatrixXd A1 = Eigen::MatrixXd::Constant(1, 1, cases[i][1]);
    const DdeSpectrum s = rightmost_dde_roots(A0, A1, cases[i][2]);
    ASSERT_FALSE(s.roots.empty());
    const DdeRoot& r = s.roots.front();
    EXPECT_TRUE(r.converged);
    EXPECT_LT(r.residual, 1e-12);
    const double scale = 1.0 + std::abs(cd(ref[2 * i], ref[2 * i + 1]));
    EXPECT_NEAR(r.s.real(), ref[2 * i], 1e-10 * scale) << "case " << i;
    EXPECT_NEAR(r.s.imag(), ref[2 * i + 1], 1e-10 * scale) << "case " << i;
    // The collocation alone is already close (spectral accuracy), Newton makes it exact.
    EXPECT_LT(std::abs(r.collocation - r.s), 1e-3 * scale) << "case " << i;
  }
}

TEST(DdeRoots, ZeroDelayIsTheOrdinaryDifferentialEquation) {
  const Eigen::MatrixXd A0{{0.0, 1.0}, {-4.0, -0.1}}, A1{{0.0, 0.0}, {-1.0, -0.3}};
  const DdeSpectrum s = rightmost_dde_roots(A0, A1, 0.0);
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(A0 + A1).eigenvalues();
  ASSERT_EQ(s.roots.size(), 1u);  // one conjugate pair
  EXPECT_NEAR(s.roots[0].s.real(), ev(0).real(), 1e-12);
  EXPECT_NEAR(s.roots[0].s.imag(), std::abs(ev(0).imag()), 1e-12);
}

TEST(DdeScan, CrossingOfTheDelayedNegativeFeedbackIsHalfPi) {
  // x' = -x(t - tau): stable for tau < pi / 2, where s = +-j crosses.
  const Eigen::MatrixXd A0 = Eigen::MatrixXd::Zero(1, 1), A1 = Eigen::MatrixXd::Constant(1, 1, -1.0);
  std::vector<double> delays;
  for (int i = 0; i <= 20; ++i) delays.push_back(0.1 * i);
  const DdeDelayScan scan = scan_dde_delays(
      A0, [&](double) { return A1; }, delays);
  ASSERT_EQ(scan.points.size(), delays.size());
  ASSERT_TRUE(scan.first_unstable_grid_delay_s.has_value());
  EXPECT_NEAR(*scan.first_unstable_grid_delay_s, 1.6, 1e-12);
  ASSERT_TRUE(scan.crossing.has_value());
  EXPECT_NEAR(scan.crossing->delay_s, std::numbers::pi / 2.0, 1e-11);
  EXPECT_NEAR(scan.crossing->root.real(), 0.0, 1e-10);
  EXPECT_NEAR(scan.crossing->root.imag(), 1.0, 1e-10);
  EXPECT_NEAR(scan.crossing->check_rightmost_real, 0.0, 1e-9);
  EXPECT_NEAR(scan.crossing->bracket_low_s, 1.5, 1e-12);
  for (const auto& p : scan.points) EXPECT_EQ(p.rightmost_real() < 0.0, p.delay_s < std::numbers::pi / 2.0);
}

TEST(DdeScan, TpfScalarCrossingMatchesSciPy) {
  // x' = a x + b k e^{aD} x(t - D) with a = 50, b = 1, k = -120: s = j w solves
  //   w^2 + a^2 = (b k)^2 e^{2aD}   and   w D = atan2(w, -a) ... from j w - a = b k e^{aD} e^{-j w D}.
  // SciPy: eliminate w with the modulus condition and solve the phase condition for D by brentq.
  const auto ref = committed_golden("tests/control/golden/tpf_scalar_crossing", 1e-12);
  ASSERT_EQ(ref.size(), 2u);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Constant(1, 1, 50.0), B = Eigen::MatrixXd::Constant(1, 1, 1.0),
                        K = Eigen::MatrixXd::Constant(1, 1, -120.0);
  std::vector<double> delays;
  for (int i = 0; i <= 40; ++i) delays.push_back(5e-4 * i);
  const DdeDelayScan scan = scan_tpf_delays(A, B, K, delays);
  ASSERT_TRUE(scan.crossing.has_value());
  EXPECT_NEAR(scan.crossing->delay_s, ref[0], 1e-12 + 1e-9 * ref[0]);
  EXPECT_NEAR(scan.crossing->root.imag(), ref[1], 1e-7 * ref[1]);
  EXPECT_NEAR(scan.crossing->check_rightmost_real, 0.0, 1e-7);
  EXPECT_LT(scan.points.front().rightmost_real(), 0.0);  // D = 0: s = a + b k = -70
  EXPECT_NEAR(scan.points.front().rightmost_real(), -70.0, 1e-12);
}

TEST(DdeRoots, RejectsBadArguments) {
  const Eigen::MatrixXd A0 = Eigen::MatrixXd::Zero(2, 2), A1 = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_THROW(rightmost_dde_roots(A0, A1, 1.0), std::invalid_argument);
  EXPECT_THROW(rightmost_dde_roots(A0, A0, -1.0), std::invalid_argument);
  DdeOptions o;
  o.nodes = 1;
  EXPECT_THROW(rightmost_dde_roots(A0, A0, 1.0, o), std::invalid_argument);
  EXPECT_THROW(scan_dde_delays(A0, [&](double) { return A0; }, {0.2, 0.1}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------------
// The rotor PID and linear_model()

TEST(RotorPid, StableAtOneSampleOnTheFullModelAndNotAtTwo) {
  const experiment::Experiment e = experiment::load_experiment("configs/experiments/rotor_levitation_pid_1ts.toml");
  ASSERT_EQ(e.loop_steps, 1);
  const rotor::RotorModels models = rotor::build_rotor_models(rotor::parse_rotor_rig(e.rig_table));
  const numerics::StateSpace P = numerics::c2d_zoh(rotor::full_model(models, 0.0), e.sample_time_s);
  ASSERT_EQ(P.states(), 92);
  const auto controller = control::make_controller(e);
  const auto K = controller->linear_model();
  ASSERT_TRUE(K.has_value());
  LoopDelayOptions o;
  o.max_delay_steps = 3;
  const LoopDelayMargin m = loop_delay_margin(
      P, [&](int) { return *K; }, o);
  EXPECT_EQ(m.margin_steps, 1);
  EXPECT_EQ(m.first_unstable_steps, 2);
  EXPECT_TRUE(m.points[0].stable);
  EXPECT_NEAR(m.points[0].spectral_radius, closed_loop_spectral_radius(P, *K, 1), 1e-12);
  // The value recorded when the gains were tuned (default_rotor_pid_gains(): 0.99928 at L = 1).
  EXPECT_NEAR(m.points[0].spectral_radius, 0.99928, 5e-5);
  // A stable loop has a finite sensitivity peak above 1 (S -> 0 at DC through the integrator).
  EXPECT_TRUE(std::isfinite(m.points[0].sensitivity.peak));
  EXPECT_GT(m.points[0].sensitivity.peak, 1.0);
  EXPECT_GT(m.points[0].sensitivity.frequency_hz, 0.0);
  EXPECT_FALSE(std::isfinite(m.points[1].sensitivity.peak));  // not computed for an unstable loop
}

TEST(LinearModel, PidStateSpaceAndObserverControllersExportTheirModels) {
  PidControllerOptions po;
  po.channels = 2;
  PidController pid(default_rotor_pid_gains(), po);
  EXPECT_THROW((void)pid.linear_model(), std::logic_error);  // before configure(): no filter coefficients
  pid.configure();
  const auto pm = pid.linear_model();
  ASSERT_TRUE(pm.has_value());
  EXPECT_EQ(pm->A, pid.to_state_space().A);
  EXPECT_EQ(pm->D, pid.to_state_space().D);
  EXPECT_EQ(pm->inputs(), 2);

  const numerics::StateSpace ss = scalar(0.5, 1.0, -0.2, -0.1, kTs);
  StateSpaceController sc(ss, {});
  EXPECT_EQ(sc.linear_model()->A, ss.A);
  EXPECT_EQ(sc.linear_model()->D, ss.D);

  // A double integrator with a delay-aware LQG for L = 2.
  numerics::StateSpace plant;
  plant.A = Eigen::MatrixXd{{0.0, 1.0}, {0.0, 0.0}};
  plant.B = Eigen::MatrixXd{{0.0}, {1.0}};
  plant.C = Eigen::MatrixXd{{1.0, 0.0}};
  plant.D = Eigen::MatrixXd::Zero(1, 1);
  LqgWeights w;
  w.state = Eigen::Vector2d(1.0, 0.1);
  w.input = Eigen::VectorXd::Constant(1, 0.01);
  w.process_noise = Eigen::MatrixXd::Constant(1, 1, 1.0);
  w.sensor_noise = Eigen::MatrixXd::Constant(1, 1, 1e-3);
  ObserverFeedbackController ofc(design_delay_lqg(plant, 0.01, 2, w), "lqg", 10.0, 10.0);
  const auto om = ofc.linear_model();
  ASSERT_TRUE(om.has_value());
  EXPECT_EQ(om->A, to_state_space(ofc.design()).A);
  // And it holds the delay it was designed for on the discretised plant.
  LoopDelayOptions o;
  o.max_delay_steps = 2;
  o.compute_sensitivity = false;
  const LoopDelayMargin m = loop_delay_margin(
      numerics::c2d_zoh(plant, 0.01), [&](int) { return *om; }, o);
  EXPECT_TRUE(m.points[1].stable);
}

}  // namespace
}  // namespace amb::control
