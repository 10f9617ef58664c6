// The Comedi backend through a fake card behind the ComediDevice seam (there is no card here): the channel
// map, comedilib's calibration polynomials and linear range conversion both ways against hand-computed
// values, range and saturation, the amplifier enable, outputs zeroed at stop, at exit and on error, the
// speed and keyphasor, the configuration errors; and comedilib's own device failing to open a missing card.
#include "core/hardware/comedi_backend.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/experiment/experiment.hpp"
#include "core/util/error.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::hardware {
namespace {

constexpr lsampl_t kMax = 65535;
constexpr double kTs = 1.0 / 12000.0;

/// What the fake card saw and holds; outlives the backend (which owns the card).
struct CardState {
  std::map<unsigned, lsampl_t> ai;       // raw value per AI channel
  std::map<unsigned, lsampl_t> ao;       // last raw value written per AO channel
  std::map<unsigned, unsigned> dio;      // digital levels
  std::map<unsigned, unsigned> dio_dir;  // configured directions
  std::vector<std::string> events;       // "ao 1 = 32768", "dio 0 = 1", in order
  lsampl_t counter = 0;
  bool opens = true, soft_calibrated = false, has_calibration = false, fail_reads = false;
  comedi_polynomial_t to_poly{}, from_poly{};
  std::string opened;
};

class FakeCard final : public ComediDevice {
 public:
  explicit FakeCard(CardState& s) : s_(s) {}
  bool open(const std::string& path) override {
    s_.opened = path;
    return s_.opens;
  }
  std::string error() const override { return "No such file or directory"; }
  int n_subdevices() override { return 4; }
  // 0: AI (16 ch), 1: AO (4 ch), 2: DIO (8 ch), 3: counter (2 ch)
  int subdevice_type(unsigned s) override {
    constexpr int t[] = {COMEDI_SUBD_AI, COMEDI_SUBD_AO, COMEDI_SUBD_DIO, COMEDI_SUBD_COUNTER};
    return s < 4 ? t[s] : -1;
  }
  int subdevice_flags(unsigned s) override { return s <= 1 && s_.soft_calibrated ? SDF_SOFT_CALIBRATED : 0; }
  int n_channels(unsigned s) override {
    constexpr int n[] = {16, 4, 8, 2};
    return s < 4 ? n[s] : 0;
  }
  int find_range(unsigned s, unsigned, double lo, double hi) override {
    if (s > 1) return -1;
    // Ranges 0: +-10 V, 1: +-5 V; the smallest that holds [lo, hi].
    if (lo >= -5.0 && hi <= 5.0) return 1;
    if (lo >= -10.0 && hi <= 10.0) return 0;
    return -1;
  }
  bool range(unsigned, unsigned, unsigned r, comedi_range& out) override {
    out.min = r == 0 ? -10.0 : -5.0;
    out.max = -out.min;
    out.unit = UNIT_volt;
    return r <= 1;
  }
  lsampl_t maxdata(unsigned s, unsigned) override { return s == 3 ? 0xffffffffu : kMax; }
  bool softcal(unsigned, unsigned, unsigned, comedi_conversion_direction d,
               comedi_polynomial_t& out) override {
    if (!s_.has_calibration) return false;
    out = d == COMEDI_TO_PHYSICAL ? s_.to_poly : s_.from_poly;
    return true;
  }
  int dio_config(unsigned, unsigned c, unsigned d) override {
    s_.dio_dir[c] = d;
    return 0;
  }
  int data_read(unsigned s, unsigned c, unsigned, unsigned, lsampl_t* data) noexcept override {
    if (s_.fail_reads) return -1;
    *data = s == 3 ? s_.counter : s_.ai[c];
    return 1;
  }
  int data_write(unsigned, unsigned c, unsigned, unsigned, lsampl_t data) noexcept override {
    s_.ao[c] = data;
    return 1;
  }
  int dio_read(unsigned, unsigned c, unsigned* bit) noexcept override {
    *bit = s_.dio[c];
    return 1;
  }
  int dio_write(unsigned, unsigned c, unsigned bit) noexcept override {
    s_.dio[c] = bit;
    s_.events.push_back("dio " + std::to_string(c) + " = " + std::to_string(bit));
    return 1;
  }

 private:
  CardState& s_;
};

plant::PlantInfo rotor_info() {
  plant::PlantInfo i;
  i.rig = "rotor";
  i.sample_time_s = kTs;
  i.sensor_channels = {"NDEX", "NDEY", "DEX", "DEY"};
  i.command_channels = i.sensor_channels;
  i.command_limit_V = 10.0;
  i.sensor_limit_V = 8.0;  // the probes' range, inside the card's +-10 V
  i.sensor_gain_V_per_unit = 8000.0;
  return i;
}

experiment::ComediSettings settings() {
  experiment::ComediSettings s;
  s.device = "/dev/comedi0";
  s.ai_subdevice = 0;
  s.ao_subdevice = 1;
  s.digital_subdevice = 2;
  s.enable_channel = 6;
  s.sensor_channels = {3, 0, 7, 5};
  s.command_channels = {1, 0, 3, 2};
  s.rotation = "encoder";
  s.counter_subdevice = 3;
  s.counts_per_rev = 1000;
  return s;
}

std::unique_ptr<ComediBackend> configured(CardState& card, experiment::ComediSettings s = settings()) {
  auto b = std::make_unique<ComediBackend>(rotor_info(), s, std::make_unique<FakeCard>(card));
  b->configure();
  return b;
}

// comedi_to_phys / comedi_from_phys on a +-10 V, 16-bit range, computed by hand.
double linear_volts(lsampl_t raw) { return -10.0 + 20.0 * static_cast<double>(raw) / kMax; }
double linear_raw(double v) { return (v + 10.0) / 20.0 * kMax; }

ChannelVector four(double a, double b, double c, double d) {
  ChannelVector u;
  u.size = 4;
  u[0] = a;
  u[1] = b;
  u[2] = c;
  u[3] = d;
  return u;
}

TEST(ComediBackend, MapsEveryRigChannelToItsDaqChannel) {
  CardState card;
  auto b = configured(card);
  card.ai = {{3, 30000}, {0, 31000}, {7, 34000}, {5, 35000}};
  plant::Measurement m;
  b->measure(m);
  ASSERT_EQ(m.sensor_V.size, 4u);
  EXPECT_NEAR(m.sensor_V[0], linear_volts(30000), 1e-12);  // NDEX on AI 3
  EXPECT_NEAR(m.sensor_V[1], linear_volts(31000), 1e-12);  // NDEY on AI 0
  EXPECT_NEAR(m.sensor_V[2], linear_volts(34000), 1e-12);  // DEX on AI 7
  EXPECT_NEAR(m.sensor_V[3], linear_volts(35000), 1e-12);  // DEY on AI 5
  EXPECT_FALSE(m.saturated);
  b->step(four(1.0, -2.0, 3.0, -4.0));
  EXPECT_NEAR(card.ao[1], linear_raw(1.0), 1.0);  // NDEX on AO 1
  EXPECT_NEAR(card.ao[0], linear_raw(-2.0), 1.0);
  EXPECT_NEAR(card.ao[3], linear_raw(3.0), 1.0);
  EXPECT_NEAR(card.ao[2], linear_raw(-4.0), 1.0);
  EXPECT_FALSE(b->input_conversion(0).polynomial);
  EXPECT_EQ(b->input_conversion(0).range_index, 0u);  // +-10 V
}

TEST(ComediBackend, TheCardsCalibrationPolynomialBothWays) {
  CardState card;
  card.soft_calibrated = card.has_calibration = true;
  // to volts: v = 0.01 + 3.06e-4 (raw - 32767.5); from volts: raw = 32767.5 + (v - 0.01) / 3.06e-4 + 2e-3 (v
  // - 0.01)^2
  card.to_poly.order = 1;
  card.to_poly.expansion_origin = 32767.5;
  card.to_poly.coefficients[0] = 0.01;
  card.to_poly.coefficients[1] = 3.06e-4;
  card.from_poly.order = 2;
  card.from_poly.expansion_origin = 0.01;
  card.from_poly.coefficients[0] = 32767.5;
  card.from_poly.coefficients[1] = 1.0 / 3.06e-4;
  card.from_poly.coefficients[2] = 2e-3;
  auto b = configured(card);
  EXPECT_TRUE(b->input_conversion(0).polynomial);
  EXPECT_TRUE(b->output_conversion(0).polynomial);
  card.ai = {{3, 40000}, {0, 32768}, {7, 20000}, {5, 32767}};
  plant::Measurement m;
  b->measure(m);
  EXPECT_NEAR(m.sensor_V[0], 0.01 + 3.06e-4 * (40000 - 32767.5), 1e-12);
  EXPECT_NEAR(m.sensor_V[2], 0.01 + 3.06e-4 * (20000 - 32767.5), 1e-12);
  b->step(four(1.0, 0.0, -3.0, 0.0));
  const auto from = [](double v) { return 32767.5 + (v - 0.01) / 3.06e-4 + 2e-3 * (v - 0.01) * (v - 0.01); };
  EXPECT_NEAR(card.ao[1], from(1.0), 1.0);
  EXPECT_NEAR(card.ao[3], from(-3.0), 1.0);
  EXPECT_NE(card.ao[1], static_cast<lsampl_t>(std::lround(linear_raw(1.0))));  // not the linear conversion
  // calibration = "none": the range's linear conversion even where the card has a calibration.
  CardState plain = card;
  experiment::ComediSettings s = settings();
  s.calibration = "none";
  auto c = configured(plain, s);
  EXPECT_FALSE(c->input_conversion(0).polynomial);
  // A card without SDF_SOFT_CALIBRATED (hardware-calibrated) converts linearly too.
  CardState hard = card;
  hard.soft_calibrated = false;
  EXPECT_FALSE(configured(hard)->input_conversion(0).polynomial);
}

TEST(ComediBackend, SaturationIsFlaggedAndCommandsClippedToTheAmplifierRange) {
  CardState card;
  auto b = configured(card);
  plant::Measurement m;
  card.ai = {{3, kMax}, {0, 32768}, {7, 32768}, {5, 32768}};  // +10 V: the card's end of range
  b->measure(m);
  EXPECT_TRUE(m.saturated);
  EXPECT_EQ(m.sensor_V[0], 8.0);                         // clipped to the rig's sensor range
  card.ai[3] = static_cast<lsampl_t>(linear_raw(-9.0));  // inside the card's range, beyond the probes'
  b->measure(m);
  EXPECT_TRUE(m.saturated);
  EXPECT_EQ(m.sensor_V[0], -8.0);
  card.ai[3] = 0;
  b->measure(m);
  EXPECT_TRUE(m.saturated);
  card.ai[3] = 33000;
  b->measure(m);
  EXPECT_FALSE(m.saturated);
  b->step(four(100.0, -100.0, std::nan(""), INFINITY));
  EXPECT_EQ(card.ao[1], kMax);                    // +10 V, the amplifier's limit
  EXPECT_EQ(card.ao[0], 0u);                      // -10 V
  EXPECT_NEAR(card.ao[3], linear_raw(0.0), 1.0);  // NaN -> 0 V
  EXPECT_NEAR(card.ao[2], linear_raw(0.0), 1.0);  // Inf -> 0 V
  // A narrower amplifier range on the card: +-5 V found.
  CardState narrow;
  experiment::ComediSettings s = settings();
  s.output_range_V = 5.0;
  EXPECT_EQ(configured(narrow, s)->output_conversion(0).range_index, 1u);
}

TEST(ComediBackend, AmplifierEnabledOnlyWhileInControlAndOutputsZeroAtStopAndExit) {
  CardState card;
  {
    auto b = configured(card);
    EXPECT_EQ(card.dio_dir[6], static_cast<unsigned>(COMEDI_OUTPUT));
    EXPECT_EQ(card.dio[6], 0u);  // configure: amplifier off
    for (unsigned c = 0; c < 4; ++c) EXPECT_NEAR(card.ao[c], linear_raw(0.0), 1.0) << "AO " << c;
    EXPECT_FALSE(b->amplifier_enabled());
    b->step(four(2.0, 2.0, 2.0, 2.0));
    EXPECT_EQ(card.dio[6], 1u);  // in control
    EXPECT_TRUE(b->amplifier_enabled());
    b->zero_outputs();
    EXPECT_EQ(card.dio[6], 0u);
    for (unsigned c = 0; c < 4; ++c) EXPECT_NEAR(card.ao[c], linear_raw(0.0), 1.0) << "AO " << c;
    b->step(four(3.0, 3.0, 3.0, 3.0));  // a new step takes control again
    EXPECT_EQ(card.dio[6], 1u);
    card.events.clear();
  }
  // The destructor: the enable line first, then 0 V.
  ASSERT_FALSE(card.events.empty());
  EXPECT_EQ(card.events.front(), "dio 6 = 0");
  EXPECT_EQ(card.dio[6], 0u);
  for (unsigned c = 0; c < 4; ++c) EXPECT_NEAR(card.ao[c], linear_raw(0.0), 1.0) << "AO " << c;
}

TEST(ComediBackend, AFailedReadIsAFaultAndZeroesTheOutputs) {
  CardState card;
  auto b = configured(card);
  plant::Measurement m;
  b->measure(m);
  b->step(four(2.0, 2.0, 2.0, 2.0));
  EXPECT_EQ(card.dio[6], 1u);
  card.fail_reads = true;
  b->measure(m);
  EXPECT_TRUE(b->health().fault);
  EXPECT_NE(std::string(b->last_error()).find("comedi_data_read"), std::string::npos);
  b->step(four(2.0, 2.0, 2.0, 2.0));
  EXPECT_EQ(card.dio[6], 0u);
  for (unsigned c = 0; c < 4; ++c) EXPECT_NEAR(card.ao[c], linear_raw(0.0), 1.0) << "AO " << c;
}

TEST(ComediBackend, SpeedAndKeyphasorFromTheEncoderCounter) {
  CardState card;
  auto b = configured(card);
  plant::Measurement m;
  card.counter = 0xFFFFFF00u;  // about to wrap
  b->measure(m);
  b->step(four(0, 0, 0, 0));
  card.counter += 500;  // wraps: 500 counts in one sample
  b->measure(m);
  EXPECT_NEAR(m.speed_rad_s, kTwoPi * 500.0 / (1000.0 * kTs), 1e-6);
  EXPECT_NEAR(m.rotor_angle_rad, kTwoPi * static_cast<double>(card.counter % 1000u) / 1000.0, 1e-12);
}

TEST(Rotation, OncePerRevolutionPulse) {
  PulseRotation p(kTs);
  const int period = 120;  // 100 Hz at 12 kHz
  for (int k = 0; k < 3 * period + 60; ++k) p.update(k, k % period == 0);
  EXPECT_NEAR(p.speed_rad_s(), kTwoPi / (period * kTs), 1e-9);
  EXPECT_NEAR(p.angle_rad(), kTwoPi * 59.0 / period, 1e-12);  // 59 samples after the edge at 360
  // No more pulses: the speed estimate falls as the rotor would have to be slower.
  for (int k = 3 * period + 60; k < 3 * period + 240; ++k) p.update(k, false);
  EXPECT_NEAR(p.speed_rad_s(), kTwoPi / (239 * kTs), 1e-9);
  EXPECT_LT(p.angle_rad(), kTwoPi);
  PulseRotation q(kTs);
  q.update(0, true);
  EXPECT_EQ(q.speed_rad_s(), 0.0);  // one edge: no revolution measured yet
}

TEST(ComediBackend, NoAllocationPerSample) {
  CardState card;
  auto b = configured(card);
  card.ai = {{3, 30000}, {0, 31000}, {7, 34000}, {5, 35000}};
  plant::Measurement m;
  plant::Truth t;
  b->measure(m);
  b->step(four(1, 1, 1, 1));
  card.events.reserve(64);
  test::AllocationCounter counter;
  for (int k = 0; k < 1000; ++k) {
    b->measure(m);
    b->truth(t);
    b->step(four(1, -1, 0.5, -0.5));
  }
  EXPECT_EQ(counter.count(), 0u);
}

std::string config_error(CardState& card, const experiment::ComediSettings& s) {
  try {
    configured(card, s);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ComediBackend, ConfigurationErrorsNameTheKeyAndTheValue) {
  CardState card;
  card.opens = false;
  experiment::ComediSettings s = settings();
  s.device = "/dev/comedi9";
  EXPECT_NE(config_error(card, s).find("hardware.device = \"/dev/comedi9\": cannot open: No such file"),
            std::string::npos)
      << config_error(card, s);
  CardState ok;
  s = settings();
  s.ai_subdevice = 9;
  EXPECT_NE(config_error(ok, s).find("hardware.analog_input_subdevice = 9: /dev/comedi0 has 4 subdevices"),
            std::string::npos);
  s = settings();
  s.ai_subdevice = 1;
  EXPECT_NE(config_error(ok, s).find("hardware.analog_input_subdevice = 1: not an analog input subdevice"),
            std::string::npos);
  s = settings();
  s.sensor_channels[2] = 20;
  EXPECT_NE(
      config_error(ok, s).find("hardware.sensors.DEX = 20: subdevice 0 of /dev/comedi0 has 16 channels"),
      std::string::npos)
      << config_error(ok, s);
  s = settings();
  s.input_range_V = 50.0;
  EXPECT_NE(config_error(ok, s).find("no range covering"), std::string::npos);
  s = settings();
  s.enable_channel = 8;
  EXPECT_NE(config_error(ok, s).find("hardware.amplifier_enable_channel = 8"), std::string::npos);
}

TEST(ComediBackend, ComedilibItselfReportsAMissingCard) {
  experiment::ComediSettings s = settings();
  s.device = "/dev/comedi_amb_test_absent";
  ComediBackend b(rotor_info(), s, make_comedilib_device());
  try {
    b.configure();
    FAIL() << "opened a card that does not exist";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("hardware.device = \"/dev/comedi_amb_test_absent\": cannot open"),
              std::string::npos)
        << e.what();
  }
}

// The [hardware] table as an experiment file gives it.
std::string load_error(const std::string& hardware_table) {
  const auto dir = std::filesystem::temp_directory_path() / ("amb_hw_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "rotor_comedi.toml";
  std::ofstream(file) << "name = \"c\"\nrig = \"rotor\"\nrig_file = \"" +
                             (std::filesystem::current_path() / "configs/rigs/rotor.toml").string() +
                             "\"\nduration_s = 0.1\n[controller]\nkind = \"pid\"\n" + hardware_table;
  try {
    experiment::load_experiment(file);
  } catch (const ConfigError& e) {
    std::filesystem::remove_all(dir);
    return e.what();
  }
  std::filesystem::remove_all(dir);
  return "(no error)";
}

TEST(ComediSettings, TheChannelMapMustCoverEveryChannel) {
  const std::string base =
      "[hardware]\nkind = \"comedi\"\nanalog_input_subdevice = 0\nanalog_output_subdevice = 1\n"
      "digital_subdevice = 2\namplifier_enable_channel = 0\nrotation = \"once_per_rev\"\npulse_channel = 1\n";
  const std::string commands = "[hardware.commands]\nNDEX = 0\nNDEY = 1\nDEX = 2\nDEY = 3\n";
  EXPECT_EQ(load_error(base + "[hardware.sensors]\nNDEX = 0\nNDEY = 1\nDEX = 2\nDEY = 3\n" + commands),
            "(no error)");
  const std::string missing =
      load_error(base + "[hardware.sensors]\nNDEX = 0\nNDEY = 1\nDEX = 2\n" + commands);
  EXPECT_NE(missing.find("hardware.sensors.DEY"), std::string::npos) << missing;
  EXPECT_NE(missing.find("every sensor channel"), std::string::npos) << missing;
  const std::string twice =
      load_error(base + "[hardware.sensors]\nNDEX = 0\nNDEY = 0\nDEX = 2\nDEY = 3\n" + commands);
  EXPECT_NE(twice.find("hardware.sensors.NDEY = 0: DAQ channel already mapped to NDEX"), std::string::npos)
      << twice;
  const std::string extra =
      load_error(base + "[hardware.sensors]\nNDEX = 0\nNDEY = 1\nDEX = 2\nDEY = 3\nFOO = 4\n" + commands);
  EXPECT_NE(extra.find("FOO"), std::string::npos) << extra;
  const std::string no_rotation = load_error(
      "[hardware]\nkind = \"comedi\"\nanalog_input_subdevice = 0\nanalog_output_subdevice = 1\n"
      "digital_subdevice = 2\namplifier_enable_channel = 0\n[hardware.sensors]\nNDEX = 0\nNDEY = 1\nDEX = 2\n"
      "DEY = 3\n" +
      commands);
  EXPECT_NE(no_rotation.find("hardware.rotation = \"none\""), std::string::npos) << no_rotation;
  const std::string kind = load_error("[hardware]\nkind = \"daq\"\n");
  EXPECT_NE(kind.find("hardware.kind"), std::string::npos) << kind;
}

}  // namespace
}  // namespace amb::hardware
