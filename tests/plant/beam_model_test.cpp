// The balancing beam of dissertation section 6.2: the linearisation (6.8) against finite differences of
// the nonlinear model (6.4)-(6.7), the open-loop pole, the torque and inductance laws at hand-computed
// points, the one-sided rail contact (touchdown, rest on the rail, bounce), and strict parsing of the rig
// file configs/rigs/beam.toml.
#include "core/plant/beam_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "core/backend/beam_backend.hpp"
#include "core/backend/cvode_integrator.hpp"

namespace amb::plant {
namespace {

using ::testing::HasSubstr;

toml::table beam_rig_table() { return config::parse_file("configs/rigs/beam.toml"); }

BeamParameters beam_params() { return parse_beam_parameters(beam_rig_table(), "beam.toml"); }

// The message of the ConfigError thrown by parsing `rig`, or "" if it parses.
std::string parse_error(const toml::table& rig) {
  try {
    (void)parse_beam_parameters(rig, "beam.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

toml::table& sub(toml::table& t, const char* key) { return *t[key].as_table(); }

TEST(BeamParameters, RigFileReadsTheDocumentedValues) {
  const BeamParameters p = beam_params();
  EXPECT_DOUBLE_EQ(p.beam_inertia_kg_m2, 0.049375);
  EXPECT_DOUBLE_EQ(p.rail_angle_rad, 0.013);
  EXPECT_DOUBLE_EQ(p.gap_angle_rad, 0.016);
  EXPECT_DOUBLE_EQ(p.torque_constant, 0.18);
  EXPECT_DOUBLE_EQ(p.sample_rate_hz, 2000.0);
  // J_b = J_beam + m_m l_m^2 = 0.049375 + 0.25 * 0.05^2 = 0.05 (6.7); T_m = m_m g l_m.
  EXPECT_NEAR(p.total_inertia(), 0.05, 1e-15);
  EXPECT_NEAR(p.motor_mass_torque_N_m(), 0.25 * 9.80665 * 0.05, 1e-15);
}

TEST(BeamParameters, NegativeInertiaIsRejectedNamingKeyAndValue) {
  toml::table t = beam_rig_table();
  sub(t, "beam").insert_or_assign("inertia_kg_m2", -0.05);
  const std::string msg = parse_error(t);
  EXPECT_THAT(msg, HasSubstr("beam.inertia_kg_m2 = -0.05"));
  EXPECT_THAT(msg, HasSubstr("must be > 0"));
}

TEST(BeamParameters, GapNotBeyondTheRailIsRejected) {
  toml::table t = beam_rig_table();
  sub(t, "magnets").insert_or_assign("gap_angle_rad", 0.013);  // equal to the rail angle
  std::string msg = parse_error(t);
  EXPECT_THAT(msg, HasSubstr("magnets.gap_angle_rad = 0.013"));
  EXPECT_THAT(msg, HasSubstr("must exceed beam.rail_angle_rad = 0.013"));
  sub(t, "magnets").insert_or_assign("gap_angle_rad", 0.01);
  msg = parse_error(t);
  EXPECT_THAT(msg, HasSubstr("magnets.gap_angle_rad = 0.01"));
}

TEST(BeamParameters, UnknownKeyIsRejectedWithItsPath) {
  toml::table t = beam_rig_table();
  sub(t, "contact").insert_or_assign("stifness_N_m_per_rad", 1.0);  // misspelt
  EXPECT_THAT(parse_error(t), HasSubstr("contact.stifness_N_m_per_rad: unknown key"));
  toml::table t2 = beam_rig_table();
  t2.insert_or_assign("magnet", toml::table{});  // unknown table at the root
  EXPECT_THAT(parse_error(t2), HasSubstr("magnet: unknown key"));
}

TEST(BeamParameters, MissingRequiredKeyIsRejected) {
  toml::table t = beam_rig_table();
  sub(t, "magnets").erase("bias_current_A");
  EXPECT_THAT(parse_error(t), HasSubstr("magnets.bias_current_A: required key is missing"));
  toml::table t2 = beam_rig_table();
  t2.erase("sampling");
  EXPECT_THAT(parse_error(t2), HasSubstr("sampling.sample_rate_hz: required key is missing"));
}

TEST(BeamParameters, WrongTypeIsRejected) {
  toml::table t = beam_rig_table();
  sub(t, "amplifier").insert_or_assign("supply_V", "48");
  const std::string msg = parse_error(t);
  EXPECT_THAT(msg, HasSubstr("amplifier.supply_V = \"48\""));
  EXPECT_THAT(msg, HasSubstr("must be a number"));
}

class BeamModelTest : public ::testing::Test {
 protected:
  BeamModelTest() : p_(beam_params()), model_(p_, SpeedProfile()) {}

  // Angular acceleration with I1 = Ib + I, I2 = Ib - I at rest (theta_dot = 0), no motor speed.
  double accel(double theta, double i) const {
    return model_.acceleration(0.0, theta, 0.0, p_.bias_current_A + i, p_.bias_current_A - i);
  }

  BeamParameters p_;
  BeamModel model_;
};

TEST_F(BeamModelTest, LinearisationMatchesFiniteDifferencesOfTheNonlinearModel) {
  const BeamLinearModel lin = model_.linearized();
  // Central differences: the constant motor-weight torque T_m cancels.
  const double h_theta = 1e-7, h_i = 1e-6, h_rate = 1e-4;
  const double da_dtheta = (accel(h_theta, 0.0) - accel(-h_theta, 0.0)) / (2 * h_theta);
  const double da_di = (accel(0.0, h_i) - accel(0.0, -h_i)) / (2 * h_i);
  const double ib = p_.bias_current_A;
  const double da_drate =
      (model_.acceleration(0.0, 0.0, h_rate, ib, ib) - model_.acceleration(0.0, 0.0, -h_rate, ib, ib)) /
      (2 * h_rate);
  EXPECT_NEAR(lin.A(1, 0), da_dtheta, 1e-6 * std::abs(da_dtheta));
  EXPECT_NEAR(lin.B(1), da_di, 1e-6 * std::abs(da_di));
  EXPECT_NEAR(lin.A(1, 1), da_drate, 1e-9);
  EXPECT_EQ(lin.A(0, 0), 0.0);
  EXPECT_EQ(lin.A(0, 1), 1.0);
  EXPECT_EQ(lin.B(0), 0.0);
  // (6.8) in closed form, with J_b the total inertia (beam + motor).
  const double J = p_.total_inertia();
  EXPECT_NEAR(lin.A(1, 0), 4 * p_.torque_constant * ib * ib / (J * p_.gap_angle_rad), 1e-9);
  EXPECT_NEAR(lin.B(1), -4 * p_.torque_constant * ib / J, 1e-12);
  EXPECT_NEAR(lin.A(1, 0), 900.0, 1e-9);  // the rig file's comment: pole pair +-30 rad/s
  EXPECT_NEAR(lin.B(1), -14.4, 1e-12);
  // P: a disturbance torque enters as T_d / J_b.
  const double dT = 1e-3;
  const double a0 = model_.acceleration(0.0, 0.0, 0.0, ib, ib);
  EXPECT_NEAR(lin.P(1, 0), 1.0 / J, 1e-12);
  EXPECT_NEAR(lin.P(1, 0) * dT, dT / J, 1e-15);
  EXPECT_NEAR(a0, p_.motor_mass_torque_N_m() / J, 1e-12);  // the only torque at the origin
  EXPECT_EQ(lin.P(0, 0), 0.0);
  EXPECT_EQ(lin.P(1, 1), 0.0);
  EXPECT_EQ(lin.C(0), 1.0);
  EXPECT_EQ(lin.C(1), 0.0);
}

TEST_F(BeamModelTest, OpenLoopHasOneUnstableRealPole) {
  const BeamLinearModel lin = model_.linearized();
  const Eigen::Vector2cd ev = Eigen::EigenSolver<Eigen::Matrix2d>(lin.A).eigenvalues();
  int unstable = 0;
  double lambda = 0.0;
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(ev[i].imag(), 0.0);
    if (ev[i].real() > 0) {
      ++unstable;
      lambda = ev[i].real();
    }
  }
  ASSERT_EQ(unstable, 1);
  // sqrt(4 c_t Ib^2 / (J g0)) = 30 rad/s for small damping; exactly (-d + sqrt(d^2 + 4 a)) / 2.
  const double a = lin.A(1, 0), d = p_.damping_N_m_s / p_.total_inertia();
  EXPECT_NEAR(lambda, std::sqrt(a), 0.01 * std::sqrt(a));
  EXPECT_NEAR(lambda, 0.5 * (-d + std::sqrt(d * d + 4 * a)), 1e-9);
}

TEST_F(BeamModelTest, TorqueLawAtHandComputedPoints) {
  // T2 - T1 = c_t [(g0 I2 / (g0 - theta))^2 - (g0 I1 / (g0 + theta))^2]     (6.6), c_t = 0.18, g0 = 0.016
  // theta = 0.004, I1 = 1.2, I2 = 0.8:  a = 0.0192 / 0.02 = 0.96, b = 0.0128 / 0.012 = 1.0667
  //   T = 0.18 (1.137778 - 0.9216) = 0.038912 N m
  EXPECT_NEAR(model_.magnetic_torque(0.004, 1.2, 0.8), 0.038912, 1e-12);
  // theta = -0.01, I1 = 1.5, I2 = 0.5: a = 0.024 / 0.006 = 4, b = 0.008 / 0.026
  //   T = 0.18 (0.0946746 - 16) = -2.86295858 N m
  EXPECT_NEAR(model_.magnetic_torque(-0.01, 1.5, 0.5), -2.862958579881657, 1e-12);
  // Balanced at the centre with equal currents; antisymmetric in theta when the currents swap.
  EXPECT_EQ(model_.magnetic_torque(0.0, 1.0, 1.0), 0.0);
  EXPECT_NEAR(model_.magnetic_torque(0.004, 1.2, 0.8), -model_.magnetic_torque(-0.004, 0.8, 1.2), 1e-15);
}

TEST_F(BeamModelTest, CoilEquationsAtHandComputedPoints) {
  // (6.5) with L1 = L0 g0 / (g0 + theta), L2 = L0 g0 / (g0 - theta), L0 = 0.1 H, R = 4 ohm, and the
  // amplifier v = K (I* - I), K = 200 V/A, |v| <= 48 V, I* = Ib +- k_a u, k_a = 0.5 A/V.
  // theta = 0.004, rate 0.1: L1 = 0.08 H, L2 = 0.13333 H, dL1/dt = -0.4 H/s, dL2/dt = 1.1111 H/s.
  const double x[4] = {0.004, 0.1, 1.2, 0.8};
  double xdot[4];
  // u = 0.4 V: references equal the currents, v = 0.
  //   dI1/dt = (0 + 1.2 * 0.4 - 4.8) / 0.08 = -54;  dI2/dt = (0 - 0.8 * 1.1111 - 3.2) / 0.13333 = -30.6667
  auto u = BeamModel::held_input(0.4);
  ASSERT_TRUE(model_.derivatives(0.0, x, u.data(), xdot));
  EXPECT_DOUBLE_EQ(xdot[0], 0.1);
  EXPECT_NEAR(xdot[2], -54.0, 1e-9);
  EXPECT_NEAR(xdot[3], -30.666666666666667, 1e-9);
  EXPECT_NEAR(xdot[1], model_.acceleration(0.0, 0.004, 0.1, 1.2, 0.8), 1e-15);
  // u = 1 V: K (I* - I) = +-60 V, clipped to the 48 V supply.
  //   dI1/dt = (48 + 0.48 - 4.8) / 0.08 = 546;  dI2/dt = (-48 - 0.8889 - 3.2) / 0.13333 = -390.6667
  u[0] = 1.0;
  ASSERT_TRUE(model_.derivatives(0.0, x, u.data(), xdot));
  EXPECT_NEAR(xdot[2], 546.0, 1e-9);
  EXPECT_NEAR(xdot[3], -390.66666666666667, 1e-9);
  // A command beyond the amplifier range is clipped to +-2 V before it sets the references.
  const auto u_big = BeamModel::held_input(50.0), u_lim = BeamModel::held_input(2.0);
  double xd_big[4], xd_lim[4];
  ASSERT_TRUE(model_.derivatives(0.0, x, u_big.data(), xd_big));
  ASSERT_TRUE(model_.derivatives(0.0, x, u_lim.data(), xd_lim));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(xd_big[i], xd_lim[i]);
  // Outside the gap the model refuses the state (CVODE then retries).
  const double closed[4] = {0.016, 0.0, 1.0, 1.0};
  EXPECT_FALSE(model_.derivatives(0.0, closed, u.data(), xdot));
}

TEST_F(BeamModelTest, AnalyticJacobianMatchesFiniteDifferences) {
  ASSERT_TRUE(model_.has_jacobian());
  const double r = p_.rail_angle_rad;
  // Free flight, clipped amplifier voltages, pressing on either rail, and leaving a rail.
  const double states[][5] = {{0.001, 0.05, 1.1, 0.9, 0.3},    {-0.004, -0.2, 0.4, 1.7, 1.9},
                              {0.008, 0.3, 1.0, 1.0, -2.0},    {r + 2e-5, 0.01, 0.98, 0.98, 0.0},
                              {-r - 3e-5, 0.2, 1.5, 0.2, 1.0}, {r + 1e-5, -0.5, 1.0, 1.0, 0.0}};
  for (const auto& s : states) {
    const auto u = BeamModel::held_input(s[4]);
    double J[16];
    ASSERT_TRUE(model_.jacobian(0.01, s, u.data(), J));
    const double h[4] = {1e-9, 1e-7, 1e-7, 1e-7};
    for (int col = 0; col < 4; ++col) {
      double xp[4] = {s[0], s[1], s[2], s[3]}, xm[4] = {s[0], s[1], s[2], s[3]}, fp[4], fm[4];
      xp[col] += h[col];
      xm[col] -= h[col];
      ASSERT_TRUE(model_.derivatives(0.01, xp, u.data(), fp));
      ASSERT_TRUE(model_.derivatives(0.01, xm, u.data(), fm));
      for (int row = 0; row < 4; ++row) {
        const double fd = (fp[row] - fm[row]) / (2 * h[col]);
        EXPECT_NEAR(J[col * 4 + row], fd, 1e-5 * std::max(1.0, std::abs(fd)))
            << "d f" << row << " / d x" << col << " at theta = " << s[0] << ", u = " << u[0];
      }
    }
  }
}

TEST_F(BeamModelTest, RailsPushButNeverPull) {
  const double r = p_.rail_angle_rad, pen = 1e-4;
  EXPECT_EQ(model_.contact_torque(0.0, 0.0), 0.0);
  EXPECT_EQ(model_.contact_torque(0.9 * r, 5.0), 0.0);
  EXPECT_EQ(model_.contact_torque(-0.9 * r, -5.0), 0.0);
  // Pressing on the upper rail: the torque points back (negative), spring plus damper.
  EXPECT_NEAR(model_.contact_torque(r + pen, 0.0), -p_.contact_stiffness * pen, 1e-12);
  EXPECT_LT(model_.contact_torque(r + pen, 0.5), model_.contact_torque(r + pen, 0.0));
  // Leaving fast: the damper alone would pull the beam onto the rail; the rail does not pull.
  EXPECT_EQ(model_.contact_torque(r + pen, -10.0), 0.0);
  EXPECT_LE(model_.contact_torque(r + pen, -0.3), 0.0);
  // The lower rail, mirrored.
  EXPECT_NEAR(model_.contact_torque(-r - pen, 0.0), p_.contact_stiffness * pen, 1e-12);
  EXPECT_GT(model_.contact_torque(-r - pen, -0.5), model_.contact_torque(-r - pen, 0.0));
  EXPECT_EQ(model_.contact_torque(-r - pen, 10.0), 0.0);
  EXPECT_GE(model_.contact_torque(-r - pen, 0.3), 0.0);
  for (double rate = -20.0; rate <= 20.0; rate += 0.5) {
    EXPECT_LE(model_.contact_torque(r + 2 * pen, rate), 0.0) << rate;
    EXPECT_GE(model_.contact_torque(-r - 2 * pen, rate), 0.0) << rate;
  }
}

TEST_F(BeamModelTest, UnbalanceTorqueFollowsTheSpeedProfile) {
  const double w = 980 * kRpmToRadS;
  const BeamModel spinning(p_, SpeedProfile::constant(w));
  const double t = 0.0123;
  // T_d = m_d w^2 r_d l_d sin(w t)  (6.7)
  EXPECT_NEAR(spinning.unbalance_torque(t), 0.01 * w * w * 0.03 * 0.05 * std::sin(w * t), 1e-12);
  EXPECT_EQ(model_.unbalance_torque(t), 0.0);
}

// The static rest angle on the upper rail: contact + magnetic (currents at their steady state
// I = K Ib / (K + R) under zero command) + motor weight = 0, found by bisection.
double rest_angle_on_upper_rail(const BeamModel& m) {
  const BeamParameters& p = m.parameters();
  const double i =
      p.current_loop_gain_V_per_A * p.bias_current_A / (p.current_loop_gain_V_per_A + p.resistance_ohm);
  auto net = [&](double th) {
    return m.contact_torque(th, 0.0) + m.magnetic_torque(th, i, i) + p.motor_mass_torque_N_m();
  };
  double lo = p.rail_angle_rad, hi = p.gap_angle_rad - 1e-6;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (net(mid) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST_F(BeamModelTest, WithZeroCommandTheBeamFallsOntoTheRailAndRestsThere) {
  BeamScenario sc;  // zero speed, theta0 = 0, rig noise (0)
  BeamBackend backend(p_, sc);
  backend.configure();
  ChannelVector zero;
  zero.size = 1;
  Measurement m;
  Truth tr;
  double max_theta = 0.0;
  for (int k = 0; k < 2000; ++k) {  // 1 s
    ASSERT_EQ(backend.step(zero), StepStatus::kOk) << backend.last_error();
    backend.truth(tr);
    max_theta = std::max(max_theta, tr.displacement_sensor_m[0]);
  }
  backend.measure(m);
  backend.truth(tr);
  const double r = p_.rail_angle_rad;
  const double rest = rest_angle_on_upper_rail(backend.model().ode());
  // The motor weight T_m > 0 tips the beam to the upper rail; it stays within rail + a penetration set by
  // the contact stiffness, about (T_magnetic(rail) + T_m) / k = 5 urad here, far from closing the gap.
  const double i_ss = backend.integrator().state()[2];
  const double pen_estimate =
      (backend.model().ode().magnetic_torque(r, i_ss, i_ss) + p_.motor_mass_torque_N_m()) /
      p_.contact_stiffness;
  EXPECT_NEAR(rest - r, pen_estimate, 0.1 * pen_estimate);
  EXPECT_GT(tr.displacement_sensor_m[0], r);
  EXPECT_NEAR(tr.displacement_sensor_m[0], rest, 1e-8);
  // The impact overshoots the static penetration (about v / sqrt(k / J_b)), but stays within 10 % of the
  // residual magnetic gap behind the rail.
  EXPECT_LT(max_theta, r + 0.1 * (p_.gap_angle_rad - r)) << "max penetration " << max_theta - r;
  EXPECT_TRUE(tr.contact);
  EXPECT_TRUE(m.contact);
  EXPECT_GE(tr.touchdown_events, 1u);
  EXPECT_GE(backend.integrator().root_events(), 1);
  EXPECT_NEAR(m.sensor_V[0], p_.sensor_gain_V_per_rad * tr.displacement_sensor_m[0], 1e-12);
  std::printf(
      "rest on the rail: theta - rail = %.4g rad (static %.4g), max penetration %.4g rad, touchdowns %u\n",
      tr.displacement_sensor_m[0] - r, rest - r, max_theta - r, tr.touchdown_events);
}

TEST_F(BeamModelTest, APushedBeamBouncesOffTheRailWithRestitutionBelowOne) {
  CvodeOptions opt;
  opt.abs_tol_vector.resize(4);
  opt.abs_tol_vector << 1e-10, 1e-8, 1e-8, 1e-8;
  CvodeIntegrator integ(model_, opt);
  Eigen::VectorXd x0(4);
  x0 << 0.0, 0.3, p_.bias_current_A, p_.bias_current_A;  // from the centre, pushed towards the upper rail
  integ.reset(0.0, x0);
  const double r = p_.rail_angle_rad, h = 1e-5;
  const auto u = BeamModel::held_input(0.0);
  bool in_contact = false;
  double prev_rate = x0[1];
  std::vector<double> v_in, v_out;  // normal velocities: into the rail > 0, away from it < 0
  for (int k = 1; k <= 20000 && v_out.size() < 2; ++k) {  // up to 0.2 s
    ASSERT_TRUE(integ.advance(k * h, u.data())) << integ.last_error();
    const double th = integ.state()[0], rate = integ.state()[1];
    const double side = th > 0 ? 1.0 : -1.0;
    if (!in_contact && std::abs(th) > r) {
      in_contact = true;
      v_in.push_back(side * prev_rate);  // the last sample before the touchdown
    } else if (in_contact && std::abs(th) < r) {
      in_contact = false;
      v_out.push_back(side * rate);  // the first sample after the lift-off
    }
    prev_rate = rate;
  }
  ASSERT_EQ(v_out.size(), 2u) << "the beam did not bounce twice";
  for (std::size_t i = 0; i < v_out.size(); ++i) {
    EXPECT_GT(v_in[i], 0.0);
    EXPECT_LT(v_out[i], 0.0);  // it came back
    const double e = -v_out[i] / v_in[i];
    EXPECT_LT(e, 1.0);  // the contact damper takes energy
    EXPECT_GT(e, 0.3);  // a bounce, not a stick
    std::printf("bounce %zu: in %.4f rad/s, out %.4f rad/s, restitution %.3f\n", i, v_in[i], v_out[i], e);
  }
  EXPECT_GE(integ.root_events(), 3);
}

}  // namespace
}  // namespace amb::plant
