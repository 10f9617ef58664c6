// Motor speed profiles: constant, ramp, piecewise and CSV file; the rotation angle is the exact integral
// of the piecewise-linear speed; bad profiles are refused with a ConfigError naming the key and value.
#include "core/rig/speed_profile.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

namespace amb::plant {
namespace {

using ::testing::HasSubstr;

// The rotor rig's max_speed_rpm (configs/rigs/rotor.toml).
constexpr double kMaxSpeed_rpm = 18000.0;

SpeedProfile from_toml(const std::string& text, const std::string& base_dir = ".") {
  const toml::table t = toml::parse(text);
  config::TableReader r(&t, "speed");
  SpeedProfile p = SpeedProfile::from_config(r, base_dir, kMaxSpeed_rpm);
  r.finish();
  return p;
}

std::string error_of(const std::string& text, const std::string& base_dir = ".") {
  try {
    (void)from_toml(text, base_dir);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// d(angle)/dt = speed, by central differences, at many points (including the knots).
void expect_angle_is_integral_of_speed(const SpeedProfile& p, double t_end) {
  const double h = 1e-6;
  for (double t = h; t < t_end; t += 0.01) {
    const double d = (p.angle_rad(t + h) - p.angle_rad(t - h)) / (2 * h);
    ASSERT_NEAR(d, p.speed_rad_s(t), 1e-6 * std::max(1.0, p.max_speed_rad_s())) << "t = " << t;
  }
}

TEST(SpeedProfile, DefaultIsStandingStill) {
  const SpeedProfile p;
  EXPECT_EQ(p.speed_rad_s(3.0), 0.0);
  EXPECT_EQ(p.angle_rad(3.0), 0.0);
  EXPECT_EQ(p.max_speed_rad_s(), 0.0);
}

TEST(SpeedProfile, ConstantSpeedAndAngle) {
  const SpeedProfile p = from_toml("kind = 'constant'\nspeed_rpm = 600");
  const double w = 600 * 2 * std::numbers::pi / 60;  // 62.83 rad/s
  for (double t : {0.0, 0.25, 1.0, 7.5}) {
    EXPECT_NEAR(p.speed_rad_s(t), w, 1e-12);
    EXPECT_NEAR(p.angle_rad(t), w * t, 1e-12 * std::max(1.0, w * t));
  }
  EXPECT_NEAR(p.max_speed_rad_s(), w, 1e-12);
  // The default kind is constant.
  EXPECT_NEAR(from_toml("speed_rpm = 60").speed_rad_s(2.0), 2 * std::numbers::pi, 1e-12);
}

TEST(SpeedProfile, RampAndItsExactAngle) {
  // 0 -> 1200 rpm between t0 = 1 s and t1 = 3 s, constant outside.
  const SpeedProfile p = from_toml("kind = 'ramp'\nfrom_rpm = 0\nto_rpm = 1200\nt0_s = 1.0\nt1_s = 3.0");
  const double w1 = 1200 * kRpmToRadS;
  EXPECT_EQ(p.speed_rad_s(0.5), 0.0);
  EXPECT_NEAR(p.speed_rad_s(2.0), 0.5 * w1, 1e-12);
  EXPECT_NEAR(p.speed_rad_s(5.0), w1, 1e-12);
  // angle = w1 (t - 1)^2 / 4 on the ramp (slope w1 / 2), then w1 + w1 (t - 3).
  EXPECT_EQ(p.angle_rad(0.9), 0.0);
  EXPECT_NEAR(p.angle_rad(2.0), w1 * 0.25, 1e-12);
  EXPECT_NEAR(p.angle_rad(2.5), w1 * 2.25 / 4, 1e-12);
  EXPECT_NEAR(p.angle_rad(3.0), w1, 1e-12);
  EXPECT_NEAR(p.angle_rad(4.5), w1 * 2.5, 1e-11);
  expect_angle_is_integral_of_speed(p, 4.0);
  // A ramp that starts at t = 0 with a non-zero speed.
  const SpeedProfile q = from_toml("kind = 'ramp'\nfrom_rpm = 600\nto_rpm = 1200\nt1_s = 2.0");
  const double w0 = 600 * kRpmToRadS;
  EXPECT_NEAR(q.speed_rad_s(1.0), 1.5 * w0, 1e-12);
  EXPECT_NEAR(q.angle_rad(2.0), 0.5 * (w0 + 2 * w0) * 2.0, 1e-12);
}

TEST(SpeedProfile, PiecewiseLinearWithHoldBeforeAndAfter) {
  // Starts at t = 0.5: before the first knot the speed is held at its first value.
  const SpeedProfile p =
      from_toml("kind = 'piecewise'\ntime_s = [0.5, 1.0, 3.0]\nspeed_rpm = [60, 600, 300]");
  const double a = 60 * kRpmToRadS, b = 600 * kRpmToRadS, c = 300 * kRpmToRadS;
  EXPECT_NEAR(p.speed_rad_s(0.2), a, 1e-12);
  EXPECT_NEAR(p.speed_rad_s(0.75), 0.5 * (a + b), 1e-12);
  EXPECT_NEAR(p.speed_rad_s(2.0), 0.5 * (b + c), 1e-12);
  EXPECT_NEAR(p.speed_rad_s(9.0), c, 1e-12);
  EXPECT_NEAR(p.max_speed_rad_s(), b, 1e-12);
  // Trapezoids: angle(0.5) = 0.5 a; angle(1) += 0.25 (a + b); angle(3) += (b + c); then c (t - 3).
  const double at1 = 0.5 * a + 0.25 * (a + b);
  const double at3 = at1 + (b + c);
  EXPECT_NEAR(p.angle_rad(0.5), 0.5 * a, 1e-12);
  EXPECT_NEAR(p.angle_rad(1.0), at1, 1e-12);
  EXPECT_NEAR(p.angle_rad(2.0), at1 + 0.5 * (b + 0.5 * (b + c)), 1e-12);
  EXPECT_NEAR(p.angle_rad(3.0), at3, 1e-12);
  EXPECT_NEAR(p.angle_rad(4.0), at3 + c, 1e-11);
  expect_angle_is_integral_of_speed(p, 4.0);
}

TEST(SpeedProfile, NonIncreasingTimesAreRejected) {
  EXPECT_THAT(error_of("kind = 'piecewise'\ntime_s = [0, 1, 1]\nspeed_rpm = [0, 60, 60]"),
              HasSubstr("speed.time_s[2] = 1: times must be strictly increasing"));
  EXPECT_THAT(error_of("kind = 'piecewise'\ntime_s = [0, 2, 1]\nspeed_rpm = [0, 60, 60]"),
              HasSubstr("speed.time_s[2] = 1: times must be strictly increasing"));
  EXPECT_THAT(error_of("kind = 'piecewise'\ntime_s = [-1, 2]\nspeed_rpm = [0, 60]"),
              HasSubstr("speed.time_s[0] = -1: must be in [0, 3600]"));
}

TEST(SpeedProfile, NegativeSpeedIsRejected) {
  EXPECT_THAT(error_of("kind = 'piecewise'\ntime_s = [0, 1]\nspeed_rpm = [0, -5]"),
              HasSubstr("speed.speed_rpm[1] = -5: must be in [0, 18000] (the rig file's max_speed_rpm)"));
  EXPECT_THAT(error_of("kind = 'constant'\nspeed_rpm = -100"),
              HasSubstr("speed.speed_rpm = -100: must be in [0, 18000]"));
  EXPECT_THAT(error_of("kind = 'ramp'\nto_rpm = -1\nt1_s = 1"),
              HasSubstr("speed.to_rpm = -1: must be in [0, 18000]"));
  EXPECT_THROW(SpeedProfile::piecewise({0.0}, {-1.0}, "x"), ConfigError);
}

TEST(SpeedProfile, SpeedsBeyondTheRigsMaximumAndTimesBeyondAnHourAreRejected) {
  // The rig's maximum itself is allowed, in every form.
  EXPECT_EQ(error_of("kind = 'constant'\nspeed_rpm = 18000"), "");
  EXPECT_EQ(error_of("kind = 'piecewise'\ntime_s = [0, 1]\nspeed_rpm = [0, 18000]"), "");
  EXPECT_THAT(error_of("kind = 'ramp'\nfrom_rpm = 1e308\nto_rpm = 0\nt1_s = 1"),
              HasSubstr("speed.from_rpm = 1e+308: must be in [0, 18000] (the rig file's max_speed_rpm)"));
  EXPECT_THAT(error_of("kind = 'constant'\nspeed_rpm = 18000.5"), HasSubstr("speed.speed_rpm = 18000.5"));
  EXPECT_THAT(error_of("kind = 'piecewise'\ntime_s = [0, 1]\nspeed_rpm = [0, 2e4]"),
              HasSubstr("speed.speed_rpm[1] = 20000: must be in [0, 18000]"));
  EXPECT_THAT(error_of("kind = 'ramp'\nto_rpm = 600\nt1_s = 1e9"),
              HasSubstr("speed.t1_s = 1e+09: must be in (0, 3600]"));
  EXPECT_THAT(error_of("kind = 'ramp'\nto_rpm = 600\nt1_s = nan"),
              HasSubstr("speed.t1_s = nan: must be finite"));
  EXPECT_THROW(SpeedProfile::piecewise({0.0}, {100.0}, "x", 99.0), ConfigError);
}

TEST(SpeedProfile, OtherBadProfilesAreRejected) {
  EXPECT_THAT(error_of("kind = 'piecewise'\ntime_s = [0, 1]\nspeed_rpm = [0]"),
              HasSubstr("equal length (got 2 and 1)"));
  EXPECT_THAT(error_of("kind = 'ramp'\nto_rpm = 600\nt0_s = 2\nt1_s = 1"),
              HasSubstr("speed.t1_s = 1: must be > t0_s = 2"));
  EXPECT_THAT(error_of("kind = 'ramp'\nto_rpm = 600"), HasSubstr("speed.t1_s: required key is missing"));
  EXPECT_THAT(error_of("kind = 'sine'"),
              HasSubstr("speed.kind = \"sine\": must be one of constant, ramp, piecewise, file"));
  EXPECT_THAT(error_of("kind = 'constant'\nspeed_rmp = 600"), HasSubstr("speed.speed_rmp: unknown key"));
}

class SpeedProfileFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("amb_speed_profile_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void write(const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; }

  std::filesystem::path dir_;
};

TEST_F(SpeedProfileFile, ReadsCsvWithHeaderAndCommentsRelativeToBaseDir) {
  write("updown.csv",
        "time_s,speed_rpm\n# up to 685 rpm and back (figure 6.15)\n0,0\n15, 685\n\n30,0  # end\n");
  const SpeedProfile p = from_toml("kind = 'file'\npath = 'updown.csv'", dir_.string());
  const double top = 685 * kRpmToRadS;
  EXPECT_NEAR(p.speed_rad_s(7.5), 0.5 * top, 1e-12);
  EXPECT_NEAR(p.speed_rad_s(15.0), top, 1e-12);
  EXPECT_NEAR(p.speed_rad_s(40.0), 0.0, 1e-12);
  EXPECT_NEAR(p.angle_rad(30.0), 0.5 * top * 30.0, 1e-9);  // the triangle's area
  expect_angle_is_integral_of_speed(p, 30.0);
  // An absolute path ignores base_dir.
  const SpeedProfile q =
      from_toml("kind = 'file'\npath = '" + (dir_ / "updown.csv").string() + "'", "/nonexistent");
  EXPECT_EQ(q.speed_rad_s(7.5), p.speed_rad_s(7.5));
}

TEST_F(SpeedProfileFile, BadFilesAreRejectedWithFileAndLine) {
  EXPECT_THAT(error_of("kind = 'file'\npath = 'missing.csv'", dir_.string()),
              HasSubstr("speed.path = \"missing.csv\": cannot open file"));
  write("bad.csv", "time_s,speed_rpm\n0,0\n1,abc\n");
  const std::string msg = error_of("kind = 'file'\npath = 'bad.csv'", dir_.string());
  EXPECT_THAT(msg, HasSubstr("bad.csv:3: expected two numbers"));
  write("backwards.csv", "0,0\n2,100\n1,100\n");
  EXPECT_THAT(error_of("kind = 'file'\npath = 'backwards.csv'", dir_.string()),
              HasSubstr("time_s[2] = 1: times must be strictly increasing"));
  write("negative.csv", "0,0\n1,-100\n");
  EXPECT_THAT(error_of("kind = 'file'\npath = 'negative.csv'", dir_.string()),
              HasSubstr("speed_rpm[1] = -100: must be in [0, 18000] (the rig file's max_speed_rpm)"));
  write("empty.csv", "time_s,speed_rpm\n");
  EXPECT_THAT(error_of("kind = 'file'\npath = 'empty.csv'", dir_.string()), HasSubstr("must be non-empty"));
}

}  // namespace
}  // namespace amb::plant
