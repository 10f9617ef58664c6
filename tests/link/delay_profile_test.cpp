// Delay arithmetic (cable, equipment, serialization), lockstep rounding, time-varying profiles and the
// phi(t) = t - D(t) monotonicity rule of eq. (4.2).
#include "core/link/delay_profile.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/util/error.hpp"
#include "tests/link/link_test_configs.hpp"

namespace amb::link {
namespace {

using test_configs::cable;
using test_configs::fixed;

constexpr double kTs = 1.0 / 12000.0;

// Expects a ConfigError whose message contains every one of `parts`.
template <typename F>
void expect_config_error(F&& f, std::initializer_list<const char*> parts) {
  try {
    f();
    FAIL() << "no ConfigError thrown";
  } catch (const ConfigError& e) {
    for (const char* p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(NominalDelay, CableLengthAndVelocityFactor) {
  // Golden: /usr/bin/python3 -c "print(repr(20e3/(0.59*299792458.0)))" -> 0.00011307257464344137
  EXPECT_NEAR(nominal_delay_s(cable(20.0, 0.59)), 0.00011307257464344137, 1e-18);
  // 20 km at 0.59c is 0.113 ms (docs/architecture.md section 8).
  EXPECT_NEAR(nominal_delay_s(cable(20.0, 0.59)) * 1e3, 0.11307, 5e-6);
  // Fibre at 0.67c: about 4.98 us per km.
  EXPECT_NEAR(nominal_delay_s(cable(1.0, 0.67)), 4.978e-6, 1e-9);
  EXPECT_EQ(nominal_delay_s(cable(0.0, 0.66)), 0.0);
}

TEST(NominalDelay, EquipmentAndSerializationAdd) {
  DirectionConfig c = fixed(1e-4);
  c.equipment_latency_s = 2e-5;
  c.bit_rate_bps = 1e8;
  c.frame_bytes = 150;
  EXPECT_DOUBLE_EQ(serialization_delay_s(c), 150 * 8 / 1e8);
  EXPECT_DOUBLE_EQ(nominal_delay_s(c), 1e-4 + 2e-5 + 1.2e-5);
  c.frame_bytes = 0;
  c.bit_rate_bps = 0;
  EXPECT_EQ(serialization_delay_s(c), 0.0);
}

TEST(LockstepDelay, SixtySixKilometresBothWaysIsEightSamples) {
  // docs/architecture.md section 8: 66 km at 0.66c through both directions is a loop delay of about 8 samples.
  const double one_way = nominal_delay_s(cable(66.0, 0.66));
  const LockstepDelay d = lockstep_delay(one_way, kTs);
  EXPECT_EQ(d.steps, 4);
  EXPECT_NEAR(d.remainder_s, one_way - 4 * kTs, 1e-18);
  EXPECT_NEAR(d.remainder_s, 0.002769142377825 * kTs, 1e-12);  // 4.002769 samples (python3, as above)
  EXPECT_EQ(2 * d.steps, 8);
}

TEST(LockstepDelay, RoundsToNearestSample) {
  EXPECT_EQ(lockstep_delay(0.0, kTs).steps, 0);
  EXPECT_EQ(lockstep_delay(0.49 * kTs, kTs).steps, 0);
  EXPECT_EQ(lockstep_delay(0.51 * kTs, kTs).steps, 1);
  EXPECT_EQ(lockstep_delay(2.6 * kTs, kTs).steps, 3);
  EXPECT_NEAR(lockstep_delay(2.6 * kTs, kTs).remainder_s, -0.4 * kTs, 1e-15);
}

TEST(DelayProfile, ConstantEqualsNominal) {
  const DelayProfile p(cable(33.0, 0.66), "link.uplink");
  EXPECT_TRUE(p.is_constant());
  EXPECT_DOUBLE_EQ(p.delay_at(123.0), nominal_delay_s(cable(33.0, 0.66)));
  EXPECT_DOUBLE_EQ(p.delay_for_send_time(5.0), p.nominal_delay_s());
}

// Property of every profile: the message sent at s is received at r = s + delay with phi(r) = s.
void expect_inverse(const DelayProfile& p, double t0, double t1, double tol) {
  for (int i = 0; i <= 2000; ++i) {
    const double s = t0 + (t1 - t0) * i / 2000.0;
    const double d = p.delay_for_send_time(s);
    ASSERT_GE(d, p.min_delay_s() - 1e-15);
    ASSERT_LE(d, p.max_delay_s() + 1e-15);
    const double r = s + d;
    ASSERT_NEAR(p.phi(r), s, tol) << "s = " << s;
  }
}

// Property of every profile: release times r(s) = s + delay(s) never decrease (no reordering).
void expect_release_monotone(const DelayProfile& p, double t0, double t1) {
  double prev = -1e300;
  for (int i = 0; i <= 5000; ++i) {
    const double s = t0 + (t1 - t0) * i / 5000.0;
    const double r = s + p.delay_for_send_time(s);
    ASSERT_GE(r, prev - 1e-15) << "s = " << s;
    prev = r;
  }
}

TEST(DelayProfile, StepUpWithTransition) {
  DirectionConfig c = fixed(1e-3);
  c.profile.kind = ProfileKind::kStep;
  c.profile.time_s = 1.0;
  c.profile.size_s = 2e-3;
  c.profile.transition_s = 4e-3;  // slope 0.5
  const DelayProfile p(c, "link.uplink");
  EXPECT_DOUBLE_EQ(p.delay_at(0.5), 1e-3);
  EXPECT_DOUBLE_EQ(p.delay_at(1.002), 2e-3);
  EXPECT_DOUBLE_EQ(p.delay_at(2.0), 3e-3);
  EXPECT_DOUBLE_EQ(p.max_delay_s(), 3e-3);
  expect_inverse(p, 0.99, 1.01, 1e-14);
  expect_release_monotone(p, 0.99, 1.01);
}

TEST(DelayProfile, StepDownReleasesTheGapAtTheStep) {
  DirectionConfig c = fixed(3e-3);
  c.profile.kind = ProfileKind::kStep;
  c.profile.time_s = 1.0;
  c.profile.size_s = -2e-3;  // D drops from 3 ms to 1 ms at t = 1 s: phi jumps from 0.997 to 0.999
  const DelayProfile p(c, "link.uplink");
  EXPECT_DOUBLE_EQ(p.delay_at(0.9999), 3e-3);
  EXPECT_DOUBLE_EQ(p.delay_at(1.0), 1e-3);  // right-continuous
  EXPECT_NEAR(p.delay_for_send_time(0.996), 3e-3, 1e-15);
  EXPECT_NEAR(p.delay_for_send_time(0.998), 2e-3, 1e-15);  // sent in the gap: released at t = 1
  EXPECT_NEAR(p.delay_for_send_time(1.0), 1e-3, 1e-15);
  expect_release_monotone(p, 0.99, 1.01);
}

TEST(DelayProfile, RampAndSineInverse) {
  DirectionConfig c = fixed(5e-4);
  c.profile.kind = ProfileKind::kRamp;
  c.profile.start_s = 1.0;
  c.profile.end_s = 2.0;
  c.profile.size_s = 0.5;  // slope 0.5
  const DelayProfile ramp(c, "link.uplink");
  EXPECT_DOUBLE_EQ(ramp.delay_at(1.5), 5e-4 + 0.25);
  expect_inverse(ramp, 0.0, 3.0, 1e-12);
  expect_release_monotone(ramp, 0.0, 3.0);

  c.profile = {};
  c.profile.kind = ProfileKind::kSine;
  c.profile.amplitude_s = 4e-4;
  c.profile.offset_s = 1e-4;
  c.profile.frequency_hz = 300.0;  // max slope 4e-4 * 2 pi * 300 = 0.754
  const DelayProfile sine(c, "link.uplink");
  EXPECT_NEAR(sine.delay_at(0.25 / 300.0), 5e-4 + 1e-4 + 4e-4, 1e-15);
  EXPECT_DOUBLE_EQ(sine.min_delay_s(), 2e-4);
  expect_inverse(sine, 0.0, 0.02, 1e-14);
  expect_release_monotone(sine, 0.0, 0.02);
}

TEST(DelayProfile, RejectsProfilesThatBreakPhiMonotonicity) {
  DirectionConfig c = fixed(1e-3);
  c.profile.kind = ProfileKind::kSine;
  c.profile.amplitude_s = 1e-3;
  c.profile.frequency_hz = 200.0;  // 1e-3 * 2 pi * 200 = 1.257 >= 1
  expect_config_error([&] { DelayProfile(c, "link.downlink"); },
                      {"link.downlink.profile.amplitude_s = 0.001", "1.2566", "must be < 1", "phi(t)"});
  c.profile.frequency_hz = 160.0;  // 1.0053: just above 1
  EXPECT_THROW(DelayProfile(c, "link.downlink"), ConfigError);
  c.profile.frequency_hz = 159.0;  // 0.99903: accepted
  EXPECT_NO_THROW(DelayProfile(c, "link.downlink"));

  c.profile = {};
  c.profile.kind = ProfileKind::kStep;
  c.profile.time_s = 1.0;
  c.profile.size_s = 1e-3;  // a step up without transition
  expect_config_error([&] { DelayProfile(c, "link.uplink"); },
                      {"link.uplink.profile.transition_s = 0", "size_s = 0.001"});

  c.profile = {};
  c.profile.kind = ProfileKind::kRamp;
  c.profile.start_s = 0.0;
  c.profile.end_s = 1.0;
  c.profile.size_s = 1.5;
  expect_config_error([&] { DelayProfile(c, "link.uplink"); }, {"link.uplink.profile.size_s = 1.5", "dD/dt"});

  c.profile = {};
  c.profile.kind = ProfileKind::kCsv;
  c.profile.file = "p.csv";
  c.profile.points = {{0.0, 0.0, 2}, {1.0, 0.5, 3}, {1.1, 0.7, 4}};  // slope 2 on the second segment
  expect_config_error([&] { DelayProfile(c, "link.uplink"); },
                      {"link.uplink.profile.file = \"p.csv\"", "line 4", "dD/dt = 2", "must be < 1"});
}

TEST(DelayProfile, RejectsNegativeTotalDelay) {
  DirectionConfig c = fixed(1e-3);
  c.profile.kind = ProfileKind::kSine;
  c.profile.amplitude_s = 2e-3;
  c.profile.frequency_hz = 1.0;
  expect_config_error([&] { DelayProfile(c, "link.uplink"); }, {"link.uplink.profile.offset_s = 0", ">= 0"});
  c.profile = {};
  c.profile.kind = ProfileKind::kStep;
  c.profile.size_s = -2e-3;
  expect_config_error([&] { DelayProfile(c, "link.uplink"); }, {"link.uplink.profile.size_s = -0.002"});
}

TEST(DelayProfile, CsvPiecewiseLinearHeldAtTheEnds) {
  DirectionConfig c;  // no cable: the CSV is the whole delay
  c.profile.kind = ProfileKind::kCsv;
  c.profile.points = {{1.0, 1e-3, 1}, {2.0, 2e-3, 2}, {3.0, 2e-3, 3}, {3.0, 5e-4, 4}, {4.0, 1e-3, 5}};
  const DelayProfile p(c, "link.uplink");
  EXPECT_DOUBLE_EQ(p.delay_at(0.0), 1e-3);
  EXPECT_DOUBLE_EQ(p.delay_at(1.5), 1.5e-3);
  EXPECT_DOUBLE_EQ(p.delay_at(3.0), 5e-4);  // downward jump, right-continuous
  EXPECT_DOUBLE_EQ(p.delay_at(10.0), 1e-3);
  EXPECT_DOUBLE_EQ(p.max_delay_s(), 2e-3);
  EXPECT_DOUBLE_EQ(p.min_delay_s(), 5e-4);
  expect_release_monotone(p, 0.0, 5.0);
}

}  // namespace
}  // namespace amb::link
