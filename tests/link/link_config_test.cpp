// Strict reading of the [link] table: defaults, every bad-input error names the key and the value, the
// CSV profile parser reports line numbers, and the resolved table reads back to the same config.
#include "core/link/link_config.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/link/delay_profile.hpp"
#include "core/util/error.hpp"

namespace amb::link {
namespace {

constexpr double kTs = 1.0 / 12000.0;

toml::table parse_toml(const std::string& text) { return toml::parse(text); }

LinkConfig parse(const std::string& text, const std::filesystem::path& base = {}) {
  const toml::table root = parse_toml(text);
  return parse_link_config(root["link"].as_table(), kTs, base);
}

std::string error_of(const std::string& text, const std::filesystem::path& base = {}) {
  try {
    parse(text, base);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "message: " << (haystack)

class TempDir {
 public:
  TempDir()
      : path_(std::filesystem::temp_directory_path() / ("amb_link_test_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return path_ / name;
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

TEST(LinkConfig, NullTableGivesAnIdealLink) {
  const LinkConfig c = parse_link_config(nullptr, kTs);
  EXPECT_EQ(c.seed, 1u);
  EXPECT_EQ(nominal_delay_s(c.uplink), 0.0);
  EXPECT_EQ(c.uplink.jitter.distribution, JitterDistribution::kNone);
  EXPECT_EQ(c.downlink.loss.model, LossModel::kNone);
  EXPECT_EQ(c.realtime.time_base, TimeBase::kArrival);
}

TEST(LinkConfig, ReadsEveryDirectionOnItsOwn) {
  const LinkConfig c = parse(R"(
[link]
seed = 42
[link.uplink]
cable_length_km = 66
velocity_factor = 0.66
equipment_latency_s = 1e-5
outages = [{start_s = 1.0, end_s = 1.2}]
[link.uplink.jitter]
distribution = "normal"
std_s = 2e-6
correlation = 0.5
order = "reorder"
[link.uplink.loss]
model = "gilbert_elliott"
p_good_to_bad = 0.01
p_bad_to_good = 0.3
[link.downlink]
delay_s = 2e-4
[link.downlink.duplicate]
probability = 0.1
delay_s = 1e-4
[link.downlink.profile]
kind = "sine"
amplitude_s = 1e-4
frequency_hz = 10
)");
  EXPECT_EQ(c.seed, 42u);
  EXPECT_EQ(c.uplink.propagation, PropagationForm::kCable);
  EXPECT_NEAR(nominal_delay_s(c.uplink), 66e3 / (0.66 * kSpeedOfLight_m_s) + 1e-5, 1e-18);
  EXPECT_EQ(c.uplink.jitter.distribution, JitterDistribution::kNormal);
  EXPECT_EQ(c.uplink.jitter.order, OrderPolicy::kReorder);
  EXPECT_DOUBLE_EQ(c.uplink.jitter.correlation, 0.5);
  EXPECT_EQ(c.uplink.loss.model, LossModel::kGilbertElliott);
  EXPECT_DOUBLE_EQ(c.uplink.loss.loss_in_bad, 1.0);  // default
  ASSERT_EQ(c.uplink.outages.size(), 1u);
  EXPECT_DOUBLE_EQ(c.uplink.outages[0].end_s, 1.2);
  EXPECT_DOUBLE_EQ(nominal_delay_s(c.downlink), 2e-4);
  EXPECT_DOUBLE_EQ(c.downlink.duplicate.probability, 0.1);
  EXPECT_EQ(c.downlink.profile.kind, ProfileKind::kSine);
  EXPECT_EQ(c.downlink.jitter.distribution, JitterDistribution::kNone);
}

TEST(LinkConfig, BadInputNamesKeyAndValue) {
  EXPECT_CONTAINS(error_of("[link.uplink]\ncable_length_km = 20\nvelocity_factor = 1.4"),
                  "link.uplink.velocity_factor = 1.4: must be in (0, 1]");
  EXPECT_CONTAINS(error_of("[link.uplink]\ncable_length_km = -3"),
                  "link.uplink.cable_length_km = -3: must be in [0, 40075] (once around the Earth)");
  EXPECT_CONTAINS(error_of("[link.downlink]\ndelay_s = -1e-3"),
                  "link.downlink.delay_s = -0.001: must be in [0, 1]");
  EXPECT_CONTAINS(error_of("[link.downlink]\ndelay_s = nan"), "link.downlink.delay_s = nan: must be finite");
  EXPECT_CONTAINS(error_of("[link.realtime]\ncarry_max_interval_s = 0.5"),
                  "link.realtime.carry_max_interval_s = 0.5: must be in [0, 0.01]");
  EXPECT_CONTAINS(error_of("[link.uplink]\ncable_length_km = 20\ndelay_s = 1e-4"), "not both");
  EXPECT_CONTAINS(error_of("[link.uplink]\nvelocity_factor = 0.6"), "link.uplink.velocity_factor = 0.6");
  EXPECT_CONTAINS(error_of("[link.uplink]\nframe_bytes = 150"), "link.uplink.bit_rate_bps = 0: must be > 0");
  EXPECT_CONTAINS(error_of("[link.uplink.loss]\nmodel = \"bernoulli\"\nprobability = 1.5"),
                  "link.uplink.loss.probability = 1.5: must be in [0, 1]");
  EXPECT_CONTAINS(error_of("[link.uplink.loss]\nmodel = \"bernoulli\"\nprobability = -0.1"),
                  "link.uplink.loss.probability = -0.1: must be in [0, 1]");
  EXPECT_CONTAINS(
      error_of("[link.uplink.loss]\nmodel = \"gilbert_elliott\"\np_good_to_bad = 0.1\np_bad_to_good = 0"),
      "link.uplink.loss.p_bad_to_good = 0: must be > 0");
  EXPECT_CONTAINS(error_of("[link.uplink.loss]\nmodel = \"burst\""), "link.uplink.loss.model = \"burst\"");
  EXPECT_CONTAINS(
      error_of("[link.uplink.jitter]\ndistribution = \"cauchy\""),
      "link.uplink.jitter.distribution = \"cauchy\": must be one of none, uniform, normal, pareto");
  EXPECT_CONTAINS(
      error_of("[link.uplink.jitter]\ndistribution = \"normal\"\nstd_s = 1e-6\ncorrelation = 1.0"),
      "link.uplink.jitter.correlation = 1: must be in [0, 1)");
  EXPECT_CONTAINS(error_of("[link.uplink.jitter]\ndistribution = \"pareto\"\nscale_s = 0\nshape = 3"),
                  "link.uplink.jitter.scale_s = 0: must be in (0, 1]");
  EXPECT_CONTAINS(error_of("[link.uplink.jitter]\ndistribution = \"normal\"\nstd_s = 1e-6\norder = \"fifo\""),
                  "link.uplink.jitter.order = \"fifo\"");
  EXPECT_CONTAINS(error_of("[link.uplink]\noutages = [{start_s = 2.0, end_s = 1.0}]"),
                  "link.uplink.outages[0].end_s = 1: must be >= start_s = 2");
  EXPECT_CONTAINS(error_of("[link.uplink.duplicate]\nprobability = 2"),
                  "link.uplink.duplicate.probability = 2: must be in [0, 1]");
  EXPECT_CONTAINS(error_of("[link.uplink.profile]\nkind = \"sine\"\namplitude_s = 1e-3\nfrequency_hz = 1000"),
                  "link.uplink.profile.amplitude_s = 0.001");
  EXPECT_CONTAINS(error_of("[link.uplink.profile]\nkind = \"ramp\"\nstart_s = 2\nend_s = 1\nsize_s = 0.1"),
                  "link.uplink.profile.end_s = 1: must be > start_s = 2");
  EXPECT_CONTAINS(error_of("[link]\nseed = -4"), "link.seed = -4: must be >= 0");
}

TEST(LinkConfig, EveryNumberIsBounded) {
  // Delay terms within 1 s, times of the run within an hour, lengths within once around the Earth.
  EXPECT_CONTAINS(error_of("[link.uplink]\ncable_length_km = 1e308"),
                  "link.uplink.cable_length_km = 1e+308: must be in [0, 40075]");
  EXPECT_CONTAINS(error_of("[link.uplink]\nequipment_latency_s = 2"),
                  "link.uplink.equipment_latency_s = 2: must be in [0, 1]");
  EXPECT_CONTAINS(error_of("[link.uplink]\nbit_rate_bps = 1e308\nframe_bytes = 100"),
                  "link.uplink.bit_rate_bps = 1e+308: must be in [0, 1e+12]");
  EXPECT_CONTAINS(error_of("[link.uplink]\nbit_rate_bps = 100\nframe_bytes = 100"),
                  "link.uplink.bit_rate_bps = 100: serializes frame_bytes = 100 in 8 s");
  EXPECT_CONTAINS(error_of("[link.uplink]\nbit_rate_bps = 1e6\nframe_bytes = 100000"),
                  "link.uplink.frame_bytes = 100000: must be in [0, 65536]");
  EXPECT_CONTAINS(error_of("[link.downlink.jitter]\ndistribution = \"uniform\"\nwidth_s = 1e308"),
                  "link.downlink.jitter.width_s = 1e+308: must be in [0, 1]");
  EXPECT_CONTAINS(
      error_of("[link.downlink.jitter]\ndistribution = \"pareto\"\nscale_s = 1e-4\nshape = 1e308"),
      "link.downlink.jitter.shape = 1e+308: must be in (0, 100]");
  EXPECT_CONTAINS(error_of("[link.uplink]\noutages = [{start_s = -1e308, end_s = 1.0}]"),
                  "link.uplink.outages[0].start_s = -1e+308: must be in [0, 3600]");
  EXPECT_CONTAINS(error_of("[link.uplink.profile]\nkind = \"step\"\ntime_s = 1e308\nsize_s = 1e-4"),
                  "link.uplink.profile.time_s = 1e+308: must be in [0, 3600]");
  EXPECT_CONTAINS(
      error_of(
          "[link.uplink.profile]\nkind = \"sine\"\namplitude_s = 0\nfrequency_hz = 1\nphase_rad = 1e308"),
      "link.uplink.profile.phase_rad = 1e+308: must be in [-6.28");
  EXPECT_CONTAINS(error_of("[link.downlink.duplicate]\nprobability = 0.1\ndelay_s = 1e308"),
                  "link.downlink.duplicate.delay_s = 1e+308: must be in [0, 1]");
  EXPECT_CONTAINS(error_of("[link.realtime]\ntransport_estimate_s = 1e308"),
                  "link.realtime.transport_estimate_s = 1e+308: must be in [0, 1]");
  // The bounds themselves are accepted.
  EXPECT_EQ(error_of("[link.uplink]\ncable_length_km = 40075\n[link.downlink]\ndelay_s = 1.0"), "(no error)");
}

TEST(LinkConfig, UnknownAndMisplacedKeysAreErrors) {
  EXPECT_CONTAINS(error_of("[link.uplink]\ncable_lenght_km = 20"),
                  "link.uplink.cable_lenght_km: unknown key");
  EXPECT_CONTAINS(error_of("[link]\nsed = 1"), "link.sed: unknown key");
  // A key of another distribution is unknown for this one.
  EXPECT_CONTAINS(error_of("[link.uplink.jitter]\ndistribution = \"uniform\"\nwidth_s = 1e-6\nstd_s = 1e-6"),
                  "link.uplink.jitter.std_s: unknown key");
  EXPECT_CONTAINS(error_of("[link.uplink]\noutages = [{start_s = 1.0, stop_s = 1.5}]"),
                  "link.uplink.outages[0].end_s: required key is missing");
}

TEST(LinkConfig, ResolvedTableReadsBackToTheSameConfig) {
  TempDir dir;
  dir.write("p.csv", "time_s,delay_s\n0,0\n1,1e-4\n");
  const LinkConfig c = parse(R"(
[link]
seed = 7
[link.realtime]
time_base = "source_stamp"
[link.uplink]
cable_length_km = 20
velocity_factor = 0.59
outages = [{start_s = 1.0, end_s = 1.5}, {start_s = 3.0, end_s = 3.0}]
[link.uplink.jitter]
distribution = "pareto"
scale_s = 1e-6
shape = 3
[link.uplink.profile]
kind = "csv"
file = "p.csv"
[link.downlink]
delay_s = 1e-4
[link.downlink.loss]
model = "bernoulli"
probability = 0.01
[link.downlink.profile]
kind = "step"
time_s = 1.0
size_s = -1e-5
)",
                             dir.path());
  const toml::table resolved = link_config_to_toml(c);
  // Every default is there.
  EXPECT_TRUE(resolved["uplink"]["jitter"]["correlation"].is_floating_point());
  EXPECT_EQ(resolved["uplink"]["jitter"]["order"].value_or(std::string()), "keep");
  EXPECT_EQ(resolved["downlink"]["equipment_latency_s"].value_or(-1.0), 0.0);
  // Neither cable nor delay_s: written as delay_s = 0.
  EXPECT_EQ(link_config_to_toml(parse_link_config(nullptr, kTs))["uplink"]["delay_s"].value_or(-1.0), 0.0);
  EXPECT_EQ(resolved["realtime"]["max_source_age_s"].value_or(0.0), 1.0);
  EXPECT_EQ(resolved["realtime"]["carry_max_interval_s"].value_or(0.0), 1.25e-4);
  EXPECT_EQ(resolved["uplink"]["profile"]["file"].value_or(std::string()), (dir.path() / "p.csv").string());
  // Read back (from its text, as config.resolved.toml is) and written again: a fixed point.
  std::ostringstream text;
  text << toml::table{{"link", resolved}};
  const LinkConfig again = parse(text.str());
  EXPECT_EQ(link_config_to_toml(again), resolved) << text.str();
  EXPECT_EQ(again.uplink.profile.points.size(), 2u);
  EXPECT_DOUBLE_EQ(nominal_delay_s(again.uplink), nominal_delay_s(c.uplink));
}

TEST(DelayCsv, ParsesHeaderCommentsAndBlankLines) {
  TempDir dir;
  const auto file = dir.write("ok.csv",
                              "# delay profile for a test\n"
                              "time_s, delay_s\n"
                              "\n"
                              "0.0, 1e-4   # start\n"
                              "  1.0,2e-4\n"
                              "2.0,1.5e-4\r\n");
  const auto points = read_delay_csv(file, "k");
  ASSERT_EQ(points.size(), 3u);
  EXPECT_DOUBLE_EQ(points[1].time_s, 1.0);
  EXPECT_DOUBLE_EQ(points[1].delay_s, 2e-4);
  EXPECT_EQ(points[1].line, 5);
  EXPECT_DOUBLE_EQ(points[2].delay_s, 1.5e-4);
}

TEST(DelayCsv, MalformedFilesReportTheLine) {
  TempDir dir;
  const auto err = [&](const std::string& text) {
    const auto file = dir.write("bad.csv", text);
    try {
      read_delay_csv(file, "link.uplink.profile.file");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_CONTAINS(err("time_s,delay_s\n0,1e-4\n1;2e-4\n"),
                  "line 3: expected two numbers time_s,delay_s, got \"1;2e-4\"");
  EXPECT_CONTAINS(err("0,1e-4\n1,2e-4,3\n"), "line 2:");
  EXPECT_CONTAINS(err("0,1e-4\n1,abc\n"), "line 2:");
  EXPECT_CONTAINS(err("delay_s,time_s\n0,1\n"), "line 1: expected the header time_s,delay_s or two numbers");
  EXPECT_CONTAINS(err("0,1e-4\ntime_s,delay_s\n"), "line 2:");  // a header only on the first row
  EXPECT_CONTAINS(err("0,1e-4\n1,nan\n"), "line 2: values must be finite");
  EXPECT_CONTAINS(err("# only a comment\n\n"), "no data rows");
  EXPECT_CONTAINS(err("0,1e-4\n1,\n"), "line 2:");
  EXPECT_CONTAINS(err("0,1e-4\n"), "(no error)");
  try {
    read_delay_csv(dir.path() / "missing.csv", "link.uplink.profile.file");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_CONTAINS(e.what(), "missing.csv\": cannot open");
  }
}

TEST(DelayCsv, ShapeErrorsThroughTheConfigCarryTheLine) {
  TempDir dir;
  dir.write("back.csv", "time_s,delay_s\n0,1e-4\n2,1e-4\n1,1e-4\n");
  EXPECT_CONTAINS(error_of("[link.uplink.profile]\nkind = \"csv\"\nfile = \"back.csv\"", dir.path()),
                  "line 4: time_s = 1 is before the previous row's 2");
  dir.write("steep.csv", "0,0\n1,0\n1.001,0.01\n");
  EXPECT_CONTAINS(error_of("[link.uplink.profile]\nkind = \"csv\"\nfile = \"steep.csv\"", dir.path()),
                  "line 3: dD/dt = 10 between t = 1 s and t = 1.001 s must be < 1");
  dir.write("neg.csv", "0,0\n1,-1e-3\n");
  EXPECT_CONTAINS(
      error_of("[link.uplink]\ndelay_s = 5e-4\n[link.uplink.profile]\nkind = \"csv\"\nfile = \"neg.csv\"",
               dir.path()),
      "line 2: delay_s = -0.001 gives D = nominal 5e-04 s + delay_s = -5e-04 s, must be >= 0");
  EXPECT_CONTAINS(error_of("[link.uplink.profile]\nkind = \"csv\"\nfile = \"nothere.csv\"", dir.path()),
                  "link.uplink.profile.file = \"");
}

}  // namespace
}  // namespace amb::link
