// Vibration metrics on synthetic signals of known 1X amplitude and phase.
#include "core/monitor/metrics.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "tests/monitor/synthetic.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::monitor {
namespace {

using test::kPi;
constexpr double kFs = 12000.0;

double phase_error(double a, double b) { return std::abs(std::remainder(a - b, 2.0 * kPi)); }

TEST(SynchronousComponent, ConstantSpeedWithNoiseAndHarmonics) {
  // 6000 rpm for 1 s (100 revolutions plus a fraction), 1X = 20 um at 0.7 rad, 2X and 3X, 2 um noise.
  const Eigen::Index n = 12345;
  const Eigen::VectorXd theta = test::keyphasor_angles(n, kFs, 6000.0, 6000.0);
  const Eigen::VectorXd x = test::synchronous_signal(theta, 20e-6, 0.7, 3e-6, 2e-6, true, 1);
  const SyncComponent s = synchronous_component(x, theta);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR(s.amplitude, 20e-6, 0.005 * 20e-6);
  EXPECT_LT(phase_error(s.phase_rad, 0.7), 0.005);
  EXPECT_NEAR(s.offset, 3e-6, 0.2e-6);
  // Whole revolutions only: 12345 samples at 120 per revolution -> 102 revolutions = 12240 samples.
  EXPECT_NEAR(static_cast<double>(s.samples), 12240.0, 2.0);
}

TEST(SynchronousComponent, HarmonicsWithoutNoiseAreRejectedExactly) {
  const Eigen::Index n = 5000;
  const Eigen::VectorXd theta = test::keyphasor_angles(n, kFs, 3000.0, 3000.0);
  const Eigen::VectorXd x = test::synchronous_signal(theta, 1.0, -2.0, 0.0, 0.0, true, 1);
  const SyncComponent s = synchronous_component(x, theta);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR(s.amplitude, 1.0, 1e-3);
  EXPECT_LT(phase_error(s.phase_rad, -2.0), 1e-3);
}

TEST(SynchronousComponent, VaryingSpeedRunUp) {
  // 1000 -> 7000 rpm in 2 s: the keyphasor angle of every sample keeps the fit exact.
  const Eigen::Index n = 24000;
  const Eigen::VectorXd theta = test::keyphasor_angles(n, kFs, 1000.0, 7000.0);
  const Eigen::VectorXd x = test::synchronous_signal(theta, 10e-6, 2.5, 0.0, 1e-6, true, 2);
  const SyncComponent s = synchronous_component(x, theta);
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR(s.amplitude, 10e-6, 0.005 * 10e-6);
  EXPECT_LT(phase_error(s.phase_rad, 2.5), 0.005);
}

TEST(SynchronousComponent, RotorAtRestHasNoSynchronousComponent) {
  const Eigen::VectorXd theta = Eigen::VectorXd::Constant(1000, 1.0);
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(1000, 0.0, 1.0);
  EXPECT_FALSE(synchronous_component(x, theta).valid);
  EXPECT_THROW(synchronous_component(x, theta.head(10)), std::invalid_argument);
}

TEST(Levels, ZeroToPeakIsAboutTheBearingCentrePeakToPeakIsTheSpan) {
  Eigen::VectorXd x(4);
  x << 1.0, -3.0, 2.0, 0.5;
  EXPECT_DOUBLE_EQ(zero_to_peak(x), 3.0);
  EXPECT_DOUBLE_EQ(peak_to_peak(x), 5.0);
  ChannelAccumulator a;
  for (Eigen::Index i = 0; i < x.size(); ++i) a.add(x(i));
  EXPECT_DOUBLE_EQ(a.zero_to_peak(), 3.0);
  EXPECT_DOUBLE_EQ(a.peak_to_peak(), 5.0);
  EXPECT_DOUBLE_EQ(a.mean(), 0.125);
  a.add(std::nan(""));
  EXPECT_TRUE(a.has_nan());
  EXPECT_EQ(a.count(), 4u);
}

TEST(Orbit, CircleEllipseLine) {
  const Eigen::Index n = 1200;  // 10 revolutions at 120 samples each
  Eigen::VectorXd c(n), s(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    c(i) = std::cos(2.0 * kPi * static_cast<double>(i) / 120.0);
    s(i) = std::sin(2.0 * kPi * static_cast<double>(i) / 120.0);
  }
  const OrbitMetrics circle = orbit(5.0 * c, 5.0 * s);
  EXPECT_NEAR(circle.major_m, 5.0, 1e-9);
  EXPECT_NEAR(circle.minor_m, 5.0, 1e-9);
  EXPECT_NEAR(circle.max_radius_m, 5.0, 1e-9);

  // Ellipse, semi-axes 2 and 1, major axis at 30 deg, centred at (0.5, -0.25).
  const double q = kPi / 6.0;
  const Eigen::VectorXd ex = 0.5 + (2.0 * std::cos(q) * c - 1.0 * std::sin(q) * s).array();
  const Eigen::VectorXd ey = -0.25 + (2.0 * std::sin(q) * c + 1.0 * std::cos(q) * s).array();
  const OrbitMetrics e = orbit(ex, ey);
  EXPECT_NEAR(e.major_m, 2.0, 1e-9);
  EXPECT_NEAR(e.minor_m, 1.0, 1e-9);
  EXPECT_NEAR(e.major_angle_rad, q, 1e-9);
  EXPECT_NEAR(e.centre_x_m, 0.5, 1e-12);
  EXPECT_NEAR(e.centre_y_m, -0.25, 1e-12);
  EXPECT_GT(e.max_radius_m, 2.0);

  const OrbitMetrics line = orbit(3.0 * c, Eigen::VectorXd::Zero(n));
  EXPECT_NEAR(line.major_m, 3.0, 1e-9);
  EXPECT_NEAR(line.minor_m, 0.0, 1e-6);
  EXPECT_NEAR(line.max_radius_m, 3.0, 1e-12);
}

TEST(Orbit, SynchronousOrbitFromTheOneXFits) {
  const Eigen::Index n = 6000;
  const Eigen::VectorXd theta = test::keyphasor_angles(n, kFs, 6000.0, 6000.0);
  // Forward circular whirl of radius 10 um with a 2X that the 1X orbit must ignore.
  const Eigen::VectorXd x = test::synchronous_signal(theta, 10e-6, 0.0, 0.0, 0.0, true, 1);
  const Eigen::VectorXd y = test::synchronous_signal(theta, 10e-6, kPi / 2.0, 0.0, 0.0, true, 2);
  const OrbitMetrics o = sync_orbit(synchronous_component(x, theta), synchronous_component(y, theta));
  EXPECT_NEAR(o.major_m, 10e-6, 1e-9);
  EXPECT_NEAR(o.minor_m, 10e-6, 1e-9);
}

TEST(BearingPlanes, PairsXAndYOfTheSamePrefix) {
  const auto p = bearing_planes({"NDEX", "NDEY", "DEX", "DEY"});
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].name, "NDE");
  EXPECT_EQ(p[0].x, 0);
  EXPECT_EQ(p[0].y, 1);
  EXPECT_EQ(p[1].name, "DE");
  EXPECT_EQ(p[1].x, 2);
  EXPECT_EQ(p[1].y, 3);
  const auto b = bearing_planes({"THETA"});
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].y, -1);
}

TEST(OrderTracking, OneXAgainstSpeedFollowsASpeedDependentAmplitude) {
  // Run-up 1000 -> 7000 rpm in 10 s; the 1X amplitude grows with speed: A = 10 um * rpm / 7000.
  const Eigen::Index n = 120000;
  const Eigen::VectorXd theta = test::keyphasor_angles(n, kFs, 1000.0, 7000.0);
  const Eigen::VectorXd w = test::speeds(n, kFs, 1000.0, 7000.0);
  Eigen::MatrixXd x(n, 1);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double rpm = w(i) * 60.0 / (2.0 * kPi);
    x(i, 0) = 10e-6 * rpm / 7000.0 * std::cos(theta(i) - 1.0);
  }
  const auto bins = order_track(x, theta, w, 100.0, 4.0);
  ASSERT_GE(bins.size(), 50u);
  for (const auto& b : bins) {
    ASSERT_TRUE(b.channels[0].valid);
    EXPECT_GE(b.revolutions, 4.0);
    // The fit's samples have mean speed window_mean_speed_rpm (= the bin's mean when the bin turned 4
    // revolutions by itself; the first bin's window can only reach up, into faster bins).
    EXPECT_NEAR(b.channels[0].amplitude, 10e-6 * b.window_mean_speed_rpm / 7000.0,
                0.01 * 10e-6 * b.window_mean_speed_rpm / 7000.0)
        << "bin " << b.speed_lo_rpm;
    EXPECT_LT(phase_error(b.channels[0].phase_rad, 1.0), 0.02);
  }
  // 100 rpm takes 1/6 s: below 1440 rpm that is fewer than 4 revolutions, so those bins fit over a window
  // that reaches into the neighbouring bins; every bin of the run-up is reported.
  EXPECT_EQ(bins.size(), 60u);
  EXPECT_DOUBLE_EQ(bins.front().speed_lo_rpm, 1000.0);
}

// A fast run-up from standstill (0 -> 6000 rpm in 4 s, as configs/experiments/rotor_runup_pid.toml): a
// 100 rpm bin lasts 1/15 s, fewer than 4 revolutions below 3600 rpm. Every bin from 100 rpm up must still
// be reported, evenly spaced, each fitted over at least 4 revolutions centred on the bin.
TEST(OrderTracking, LowSpeedBinsOfAFastRunUpAreNotEmpty) {
  const Eigen::Index n = 48000;
  const Eigen::VectorXd theta = test::keyphasor_angles(n, kFs, 0.0, 6000.0);
  const Eigen::VectorXd w = test::speeds(n, kFs, 0.0, 6000.0);
  // Two channels: a constant 1X, and one that grows linearly with speed (the window is centred on the bin,
  // so a linear trend still gives the value at the bin's mean speed).
  Eigen::MatrixXd x(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double rpm = w(i) * 60.0 / (2.0 * kPi);
    x(i, 0) = 5e-6 + 20e-6 * std::cos(theta(i) - 0.4);
    x(i, 1) = 10e-6 * rpm / 6000.0 * std::cos(theta(i) + 2.0);
  }
  const auto bins = order_track(x, theta, w, 100.0, 4.0);
  // 0-100 rpm reaches 4 revolutions only by taking in samples up to ~850 rpm: 1X is still defined there,
  // so the bin is reported (its window says how far it reaches).
  ASSERT_EQ(bins.size(), 60u);
  for (std::size_t i = 0; i < bins.size(); ++i) {
    const OrderBin& b = bins[i];
    EXPECT_DOUBLE_EQ(b.speed_lo_rpm, 100.0 * static_cast<double>(i));
    EXPECT_GE(b.mean_speed_rpm, b.speed_lo_rpm);
    EXPECT_LE(b.mean_speed_rpm, b.speed_hi_rpm);
    EXPECT_GE(b.revolutions, 4.0) << "bin " << b.speed_lo_rpm;
    EXPECT_LE(b.window_speed_lo_rpm, b.speed_lo_rpm + 1.0);
    EXPECT_GE(b.window_speed_hi_rpm, b.speed_hi_rpm - 1.0);
    // Only as far as needed: a bin with 4 revolutions of its own is not widened (10 % slack for the
    // granularity of the window: quarter revolutions).
    if (b.bin_revolutions >= 4.0) {
      EXPECT_DOUBLE_EQ(b.revolutions, b.bin_revolutions);
    } else {
      EXPECT_LE(b.revolutions, 4.4) << "bin " << b.speed_lo_rpm;
    }
    ASSERT_TRUE(b.channels[0].valid);
    ASSERT_TRUE(b.channels[1].valid);
    EXPECT_NEAR(b.channels[0].amplitude, 20e-6, 0.002 * 20e-6) << "bin " << b.speed_lo_rpm;
    EXPECT_LT(phase_error(b.channels[0].phase_rad, 0.4), 0.002);
    EXPECT_NEAR(b.channels[0].offset, 5e-6, 0.01e-6);
    // A linear trend in speed gives the 1X at the mean speed of the fit's samples, and the window is
    // centred on the bin. Below 600 rpm the 4 revolutions span 600-850 rpm, from standstill: there the
    // trend is only roughly linear within the window (checked loosely).
    const double expected = 10e-6 * b.window_mean_speed_rpm / 6000.0;
    const bool wide = b.speed_lo_rpm < 600.0;
    EXPECT_NEAR(b.channels[1].amplitude, expected, (wide ? 0.15 : 0.03) * expected)
        << "bin " << b.speed_lo_rpm;
    EXPECT_LT(phase_error(b.channels[1].phase_rad, -2.0), wide ? 0.2 : 0.02) << "bin " << b.speed_lo_rpm;
    if (!wide) {
      EXPECT_NEAR(b.window_mean_speed_rpm, b.mean_speed_rpm, 15.0) << "bin " << b.speed_lo_rpm;
    }
  }
  // The 1000-1100 rpm bin turns 1.17 revolutions by itself (mean speed 1050 rpm over 1/15 s): its window
  // spans about 4 / 1.17 bins, centred on it.
  const OrderBin& b10 = bins[10];
  EXPECT_NEAR(b10.bin_revolutions, 1050.0 / 60.0 / 15.0, 0.02);
  EXPECT_NEAR(0.5 * (b10.window_speed_lo_rpm + b10.window_speed_hi_rpm), 1050.0, 20.0);
  EXPECT_NEAR(b10.window_speed_hi_rpm - b10.window_speed_lo_rpm, 100.0 * 4.0 / b10.bin_revolutions, 40.0);
}

// A long run at one speed keeps the tracker's memory bounded: segments of a bin that turned enough are
// folded into its total, far from any bin that may still need them.
TEST(OrderTracking, MemoryStaysBoundedAtConstantSpeed) {
  OrderTracker t(4, 100.0, 4.0);
  std::array<double, 4> v{};
  const double w = 6050.0 * 2.0 * kPi / 60.0;
  std::size_t most = 0;
  for (int i = 0; i < 60 * 12000; ++i) {
    const double th = std::fmod(w * i / kFs, 2.0 * kPi);
    for (std::size_t k = 0; k < 4; ++k) v[k] = 1e-5 * std::cos(th - 0.3 * static_cast<double>(k));
    t.add(v.data(), th, w);
    most = std::max(most, t.segments());
  }
  // 6050 revolutions in quarter-revolution segments would be 24200.
  EXPECT_LE(most, 300u);
  const auto bins = t.result();
  ASSERT_EQ(bins.size(), 1u);
  EXPECT_NEAR(bins[0].revolutions, 6050.0, 1.0);
  EXPECT_DOUBLE_EQ(bins[0].revolutions, bins[0].bin_revolutions);
  EXPECT_NEAR(bins[0].channels[3].amplitude, 1e-5, 1e-9);
  EXPECT_LT(phase_error(bins[0].channels[3].phase_rad, 0.9), 1e-6);
}

// Folding keeps what a later short bin needs: a long stay at 3050 rpm, a quick pass through 3100-3200
// rpm (fewer than 4 revolutions), and a long stay at 3250 rpm. The short bin still widens into its
// neighbours and gets the 1X that both sides share.
TEST(OrderTracking, ShortBinBetweenLongStaysStillWidens) {
  OrderTracker t(1, 100.0, 4.0);
  double theta = 0.0;
  auto run = [&](double rpm0, double rpm1, int samples) {
    for (int i = 0; i < samples; ++i) {
      const double rpm = rpm0 + (rpm1 - rpm0) * i / samples;
      const double w = rpm * 2.0 * kPi / 60.0;
      theta = std::fmod(theta + w / kFs, 2.0 * kPi);
      const double x = 7e-6 * std::cos(theta - 1.2);
      t.add(&x, theta, w);
    }
  };
  run(3050.0, 3050.0, 20 * 12000);
  run(3050.0, 3250.0, 960);  // 80 ms: about 1.5 revolutions in 3100-3200 rpm
  run(3250.0, 3250.0, 20 * 12000);
  EXPECT_LE(t.segments(), 600u);
  const auto bins = t.result();
  ASSERT_EQ(bins.size(), 3u);
  EXPECT_LT(bins[1].bin_revolutions, 4.0);
  EXPECT_GE(bins[1].revolutions, 4.0);
  EXPECT_NEAR(bins[1].channels[0].amplitude, 7e-6, 1e-10);
  EXPECT_LT(phase_error(bins[1].channels[0].phase_rad, 1.2), 1e-5);
}

TEST(Accumulators, AddDoesNotAllocate) {
  ChannelAccumulator c;
  PlaneAccumulator p;
  RevolutionCounter r;
  amb::test::AllocationCounter counter;
  for (int i = 0; i < 10000; ++i) {
    const double th = std::fmod(0.05 * i, 2.0 * kPi);
    if (r.update(th)) c.commit_revolution();
    c.add(std::cos(th), std::cos(th), std::sin(th));
    p.add(std::cos(th), std::sin(th));
  }
  const SyncComponent s = c.sync();
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_NEAR(s.amplitude, 1.0, 1e-9);
  EXPECT_NEAR(p.result().major_m, 1.0, 1e-3);
}

}  // namespace
}  // namespace amb::monitor
