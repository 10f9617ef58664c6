#include "core/link/link_config.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <stdexcept>
#include <string_view>

#include "core/config/limits.hpp"
#include "core/config/toml_reader.hpp"
#include "core/link/link_direction.hpp"
#include "core/util/error.hpp"

namespace amb::link {

using config::format_number;
using config::TableReader;

const char* direction_name(Direction d) { return d == Direction::kUplink ? "uplink" : "downlink"; }

// ---------------------------------------------------------------------------------------------------------
// Validation: the one place where ranges and combinations are checked, for parsed and hand-built configs.
// Every number is checked by config::check_number (finite, then its range), as TableReader checks a key.

namespace {

using config::in_range;
using config::kMaxOneWayDelay_s;
using config::kMaxRunDuration_s;

class Checker {
 public:
  explicit Checker(std::string path) : path_(std::move(path)) {}

  void require(bool ok, const std::string& key, double value, const std::string& reason) const {
    if (!ok) throw ConfigError(path_ + "." + key + " = " + format_number(value) + ": " + reason);
  }
  /// Finite and within `check`.
  void number(const std::string& key, double value, const config::NumberCheck& check = {}) const {
    config::check_number(path_ + "." + key, value, check);
  }
  /// A delay term: in [0, kMaxOneWayDelay_s].
  void delay(const std::string& key, double value) const {
    number(key, value, in_range(0.0, kMaxOneWayDelay_s));
  }
  /// A signed change of delay: within +-kMaxOneWayDelay_s.
  void delay_change(const std::string& key, double value) const {
    number(key, value, in_range(-kMaxOneWayDelay_s, kMaxOneWayDelay_s));
  }
  /// A time of the run: in [0, kMaxRunDuration_s].
  void time(const std::string& key, double value) const {
    number(key, value, in_range(0.0, kMaxRunDuration_s));
  }
  void probability(const std::string& key, double value) const { number(key, value, in_range(0.0, 1.0)); }

 private:
  std::string path_;
};

}  // namespace

void validate_direction_config(const DirectionConfig& c, const std::string& path) {
  const Checker check(path);
  switch (c.propagation) {
    case PropagationForm::kCable:
      check.number("cable_length_km", c.cable_length_km,
                   in_range(0.0, config::kMaxCableLength_km, false, false, "once around the Earth"));
      check.number("velocity_factor", c.velocity_factor, in_range(0.0, 1.0, true, false));
      break;
    case PropagationForm::kDelay:
      check.delay("delay_s", c.delay_s);
      break;
    case PropagationForm::kNone:
      break;
  }
  check.delay("equipment_latency_s", c.equipment_latency_s);
  // Up to 1 Tbit/s (beyond one fibre channel); a frame up to 64 KiB (an IP datagram).
  check.number("bit_rate_bps", c.bit_rate_bps, in_range(0.0, 1e12));
  check.number("frame_bytes", static_cast<double>(c.frame_bytes), in_range(0.0, 65536.0));
  check.require(!(c.frame_bytes > 0 && c.bit_rate_bps == 0.0), "bit_rate_bps", c.bit_rate_bps,
                "must be > 0 when frame_bytes = " + std::to_string(c.frame_bytes) +
                    " (both 0 = no serialization delay)");
  check.require(!(c.frame_bytes == 0 && c.bit_rate_bps > 0.0), "frame_bytes", 0.0,
                "must be > 0 when bit_rate_bps = " + format_number(c.bit_rate_bps) +
                    " (both 0 = no serialization delay)");
  if (c.frame_bytes > 0) {
    const double serialization_s = static_cast<double>(c.frame_bytes) * 8.0 / c.bit_rate_bps;
    check.require(serialization_s <= kMaxOneWayDelay_s, "bit_rate_bps", c.bit_rate_bps,
                  "serializes frame_bytes = " + std::to_string(c.frame_bytes) + " in " +
                      format_number(serialization_s) + " s, more than " + format_number(kMaxOneWayDelay_s) +
                      " s");
  }

  const ProfileConfig& p = c.profile;
  switch (p.kind) {
    case ProfileKind::kConstant:
      break;
    case ProfileKind::kStep:
      check.time("profile.time_s", p.time_s);
      check.delay_change("profile.size_s", p.size_s);
      check.time("profile.transition_s", p.transition_s);
      break;
    case ProfileKind::kRamp:
      check.time("profile.start_s", p.start_s);
      check.time("profile.end_s", p.end_s);
      check.delay_change("profile.size_s", p.size_s);
      check.require(p.end_s > p.start_s, "profile.end_s", p.end_s,
                    "must be > start_s = " + format_number(p.start_s));
      break;
    case ProfileKind::kSine:
      check.delay("profile.amplitude_s", p.amplitude_s);
      // Up to 1 MHz; dD/dt < 1 (checked by DelayProfile) bounds amplitude_s * 2 pi frequency_hz anyway.
      check.number("profile.frequency_hz", p.frequency_hz, in_range(0.0, 1e6));
      check.number("profile.phase_rad", p.phase_rad,
                   in_range(-2.0 * std::numbers::pi, 2.0 * std::numbers::pi));
      check.delay_change("profile.offset_s", p.offset_s);
      break;
    case ProfileKind::kCsv:
      for (const ProfilePoint& q : p.points) {
        const bool in_range = std::isfinite(q.time_s) && std::isfinite(q.delay_s) && q.time_s >= 0.0 &&
                              q.time_s <= kMaxRunDuration_s && std::abs(q.delay_s) <= kMaxOneWayDelay_s;
        if (!in_range) {
          throw ConfigError(path + ".profile.file = \"" + p.file + "\": line " + std::to_string(q.line) +
                            ": time_s = " + format_number(q.time_s) +
                            ", delay_s = " + format_number(q.delay_s) + ": time_s must be in [0, " +
                            format_number(kMaxRunDuration_s) + "] and delay_s in [-" +
                            format_number(kMaxOneWayDelay_s) + ", " + format_number(kMaxOneWayDelay_s) + "]");
        }
      }
      break;
  }

  const JitterConfig& j = c.jitter;
  switch (j.distribution) {
    case JitterDistribution::kNone:
      break;
    case JitterDistribution::kUniform:
      check.delay_change("jitter.mean_s", j.mean_s);
      check.delay("jitter.width_s", j.width_s);
      break;
    case JitterDistribution::kNormal:
      check.delay_change("jitter.mean_s", j.mean_s);
      check.delay("jitter.std_s", j.std_s);
      break;
    case JitterDistribution::kPareto:
      check.number("jitter.scale_s", j.scale_s, in_range(0.0, kMaxOneWayDelay_s, true));
      // alpha: the tail index; beyond 100 the distribution is a constant scale_s to within 1 %.
      check.number("jitter.shape", j.shape, in_range(0.0, 100.0, true));
      break;
  }
  check.number("jitter.correlation", j.correlation, in_range(0.0, 1.0, false, true));

  const LossConfig& l = c.loss;
  switch (l.model) {
    case LossModel::kNone:
      break;
    case LossModel::kBernoulli:
      check.probability("loss.probability", l.probability);
      break;
    case LossModel::kGilbertElliott:
      check.probability("loss.p_good_to_bad", l.p_good_to_bad);
      check.probability("loss.p_bad_to_good", l.p_bad_to_good);
      check.require(l.p_bad_to_good > 0.0, "loss.p_bad_to_good", l.p_bad_to_good,
                    "must be > 0 (else the first burst never ends)");
      check.probability("loss.loss_in_good", l.loss_in_good);
      check.probability("loss.loss_in_bad", l.loss_in_bad);
      break;
  }

  check.probability("duplicate.probability", c.duplicate.probability);
  check.delay("duplicate.delay_s", c.duplicate.delay_s);

  for (std::size_t i = 0; i < c.outages.size(); ++i) {
    const std::string key = "outages[" + std::to_string(i) + "]";
    const OutageWindow& w = c.outages[i];
    check.time(key + ".start_s", w.start_s);
    check.time(key + ".end_s", w.end_s);
    check.require(w.end_s >= w.start_s, key + ".end_s", w.end_s,
                  "must be >= start_s = " + format_number(w.start_s));
  }
}

// ---------------------------------------------------------------------------------------------------------
// CSV profiles.

namespace {

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

bool parse_double(std::string_view s, double& out) {
  const char* end = s.data() + s.size();
  const auto res = std::from_chars(s.data(), end, out);
  return res.ec == std::errc() && res.ptr == end;
}

}  // namespace

std::vector<ProfilePoint> read_delay_csv(const std::filesystem::path& file, const std::string& key) {
  const std::string what = key + " = \"" + file.string() + "\": ";
  std::ifstream in(file);
  if (!in) throw ConfigError(what + "cannot open the file");
  std::vector<ProfilePoint> points;
  std::string line;
  int number = 0;
  bool first_row = true;
  while (std::getline(in, line)) {
    ++number;
    std::string_view row(line);
    row = trim(row.substr(0, row.find('#')));
    if (row.empty()) continue;
    const auto comma = row.find(',');
    const std::string_view a = trim(row.substr(0, comma));
    const std::string_view b =
        comma == std::string_view::npos ? std::string_view() : trim(row.substr(comma + 1));
    const bool two_fields = comma != std::string_view::npos && b.find(',') == std::string_view::npos;
    ProfilePoint q;
    q.line = number;
    if (two_fields && parse_double(a, q.time_s) && parse_double(b, q.delay_s)) {
      if (!std::isfinite(q.time_s) || !std::isfinite(q.delay_s)) {
        throw ConfigError(what + "line " + std::to_string(number) + ": values must be finite, got \"" +
                          std::string(row) + "\"");
      }
      points.push_back(q);
    } else if (first_row && two_fields && a == "time_s" && b == "delay_s") {
      // the header
    } else {
      throw ConfigError(what + "line " + std::to_string(number) + ": expected " +
                        (first_row ? "the header time_s,delay_s or " : "") +
                        "two numbers time_s,delay_s, got \"" + std::string(row) + "\"");
    }
    first_row = false;
  }
  if (points.empty()) throw ConfigError(what + "no data rows (expected lines time_s,delay_s)");
  return points;
}

// ---------------------------------------------------------------------------------------------------------
// Parsing.

namespace {

ProfileConfig parse_profile(const toml::table* table, const std::string& path,
                            const std::filesystem::path& base_dir) {
  TableReader r(table, path);
  ProfileConfig p;
  const std::string kind = r.string("kind", "constant", {"constant", "step", "ramp", "sine", "csv"});
  if (kind == "step") {
    p.kind = ProfileKind::kStep;
    p.time_s = r.number("time_s", std::nullopt);
    p.size_s = r.number("size_s", std::nullopt);
    p.transition_s = r.number("transition_s", 0.0);
  } else if (kind == "ramp") {
    p.kind = ProfileKind::kRamp;
    p.start_s = r.number("start_s", std::nullopt);
    p.end_s = r.number("end_s", std::nullopt);
    p.size_s = r.number("size_s", std::nullopt);
  } else if (kind == "sine") {
    p.kind = ProfileKind::kSine;
    p.amplitude_s = r.number("amplitude_s", std::nullopt);
    p.frequency_hz = r.number("frequency_hz", std::nullopt);
    p.phase_rad = r.number("phase_rad", 0.0);
    p.offset_s = r.number("offset_s", 0.0);
  } else if (kind == "csv") {
    p.kind = ProfileKind::kCsv;
    std::filesystem::path file(r.string("file", std::nullopt));
    if (file.is_relative() && !base_dir.empty()) file = base_dir / file;
    p.file = file.lexically_normal().string();
    p.points = read_delay_csv(p.file, r.key_path("file"));
  }
  r.finish();
  return p;
}

JitterConfig parse_jitter(const toml::table* table, const std::string& path) {
  TableReader r(table, path);
  JitterConfig j;
  const std::string d = r.string("distribution", "none", {"none", "uniform", "normal", "pareto"});
  if (d == "uniform") {
    j.distribution = JitterDistribution::kUniform;
    j.mean_s = r.number("mean_s", 0.0);
    j.width_s = r.number("width_s", std::nullopt);
  } else if (d == "normal") {
    j.distribution = JitterDistribution::kNormal;
    j.mean_s = r.number("mean_s", 0.0);
    j.std_s = r.number("std_s", std::nullopt);
  } else if (d == "pareto") {
    j.distribution = JitterDistribution::kPareto;
    j.scale_s = r.number("scale_s", std::nullopt);
    j.shape = r.number("shape", std::nullopt);
  }
  j.correlation = r.number("correlation", 0.0);
  j.order =
      r.string("order", "keep", {"keep", "reorder"}) == "keep" ? OrderPolicy::kKeep : OrderPolicy::kReorder;
  r.finish();
  return j;
}

LossConfig parse_loss(const toml::table* table, const std::string& path) {
  TableReader r(table, path);
  LossConfig l;
  const std::string m = r.string("model", "none", {"none", "bernoulli", "gilbert_elliott"});
  if (m == "bernoulli") {
    l.model = LossModel::kBernoulli;
    l.probability = r.number("probability", std::nullopt);
  } else if (m == "gilbert_elliott") {
    l.model = LossModel::kGilbertElliott;
    l.p_good_to_bad = r.number("p_good_to_bad", std::nullopt);
    l.p_bad_to_good = r.number("p_bad_to_good", std::nullopt);
    l.loss_in_good = r.number("loss_in_good", 0.0);
    l.loss_in_bad = r.number("loss_in_bad", 1.0);
  }
  r.finish();
  return l;
}

DuplicateConfig parse_duplicate(const toml::table* table, const std::string& path) {
  TableReader r(table, path);
  DuplicateConfig d;
  d.probability = r.number("probability", 0.0);
  d.delay_s = r.number("delay_s", 0.0);
  r.finish();
  return d;
}

DirectionConfig parse_direction(const toml::table* table, const std::string& path,
                                const std::filesystem::path& base_dir) {
  TableReader r(table, path);
  DirectionConfig c;
  const bool has_length = r.has("cable_length_km");
  const bool has_delay = r.has("delay_s");
  if (has_length && has_delay) {
    const double d = r.number("delay_s", std::nullopt);
    r.fail("delay_s", format_number(d),
           "give either cable_length_km (with velocity_factor) or delay_s, not both");
  }
  if (has_length) {
    c.propagation = PropagationForm::kCable;
    c.cable_length_km = r.number("cable_length_km", std::nullopt);
    c.velocity_factor = r.number("velocity_factor", 0.66);
  } else if (has_delay) {
    c.propagation = PropagationForm::kDelay;
    c.delay_s = r.number("delay_s", std::nullopt);
  }
  if (!has_length && r.has("velocity_factor")) {
    const double vf = r.number("velocity_factor", std::nullopt);
    r.fail("velocity_factor", format_number(vf), "is only used with cable_length_km");
  }
  c.equipment_latency_s = r.number("equipment_latency_s", 0.0);
  c.bit_rate_bps = r.number("bit_rate_bps", 0.0);
  c.frame_bytes = r.integer("frame_bytes", 0, config::in_range(0.0, 65536.0));  // (validate checks it again)
  const std::vector<const toml::table*> outages = r.table_array("outages");
  for (std::size_t i = 0; i < outages.size(); ++i) {
    TableReader w(outages[i], r.key_path("outages[" + std::to_string(i) + "]"));
    OutageWindow o;
    o.start_s = w.number("start_s", std::nullopt);
    o.end_s = w.number("end_s", std::nullopt);
    w.finish();
    c.outages.push_back(o);
  }
  c.profile = parse_profile(r.table("profile"), r.key_path("profile"), base_dir);
  c.jitter = parse_jitter(r.table("jitter"), r.key_path("jitter"));
  c.loss = parse_loss(r.table("loss"), r.key_path("loss"));
  c.duplicate = parse_duplicate(r.table("duplicate"), r.key_path("duplicate"));
  r.finish();
  validate_direction_config(c, path);
  return c;
}

RealtimeConfig parse_realtime(const toml::table* table, const std::string& path) {
  TableReader r(table, path);
  RealtimeConfig c;
  c.time_base = r.string("time_base", "arrival", {"arrival", "source_stamp"}) == "arrival"
                    ? TimeBase::kArrival
                    : TimeBase::kSourceStamp;
  c.transport_estimate_s = r.number("transport_estimate_s", 0.0, config::in_range(0.0, kMaxOneWayDelay_s));
  c.max_source_age_s = r.number("max_source_age_s", 1.0, config::in_range(0.0, kMaxRunDuration_s, true));
  c.capacity = r.integer("capacity", 0, config::in_range(0.0, 4294967295.0));
  c.carry_max_interval_s = r.number("carry_max_interval_s", 1.25e-4, config::in_range(0.0, 0.01));
  r.finish();
  return c;
}

}  // namespace

LinkConfig parse_link_config(const toml::table* link_table, double sample_time_s,
                             const std::filesystem::path& base_dir) {
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) {
    throw std::invalid_argument("parse_link_config: sample_time_s must be > 0");
  }
  TableReader r(link_table, "link");
  LinkConfig c;
  c.sample_time_s = sample_time_s;
  c.seed = static_cast<std::uint64_t>(r.integer("seed", 1, config::non_negative()));
  c.realtime = parse_realtime(r.table("realtime"), "link.realtime");
  c.uplink = parse_direction(r.table("uplink"), "link.uplink", base_dir);
  c.downlink = parse_direction(r.table("downlink"), "link.downlink", base_dir);
  r.finish();
  // Build each profile once so that a profile breaking dD/dt < 1 or D >= 0 fails at parse time.
  [[maybe_unused]] const LinkDirection uplink(c.uplink, "link.uplink");
  [[maybe_unused]] const LinkDirection downlink(c.downlink, "link.downlink");
  return c;
}

// ---------------------------------------------------------------------------------------------------------
// Writing back.

namespace {

toml::table profile_to_toml(const ProfileConfig& p) {
  toml::table t;
  switch (p.kind) {
    case ProfileKind::kConstant:
      t.insert_or_assign("kind", "constant");
      break;
    case ProfileKind::kStep:
      t.insert_or_assign("kind", "step");
      t.insert_or_assign("time_s", p.time_s);
      t.insert_or_assign("size_s", p.size_s);
      t.insert_or_assign("transition_s", p.transition_s);
      break;
    case ProfileKind::kRamp:
      t.insert_or_assign("kind", "ramp");
      t.insert_or_assign("start_s", p.start_s);
      t.insert_or_assign("end_s", p.end_s);
      t.insert_or_assign("size_s", p.size_s);
      break;
    case ProfileKind::kSine:
      t.insert_or_assign("kind", "sine");
      t.insert_or_assign("amplitude_s", p.amplitude_s);
      t.insert_or_assign("frequency_hz", p.frequency_hz);
      t.insert_or_assign("phase_rad", p.phase_rad);
      t.insert_or_assign("offset_s", p.offset_s);
      break;
    case ProfileKind::kCsv:
      t.insert_or_assign("kind", "csv");
      t.insert_or_assign("file", p.file);
      break;
  }
  return t;
}

toml::table jitter_to_toml(const JitterConfig& j) {
  toml::table t;
  switch (j.distribution) {
    case JitterDistribution::kNone:
      t.insert_or_assign("distribution", "none");
      break;
    case JitterDistribution::kUniform:
      t.insert_or_assign("distribution", "uniform");
      t.insert_or_assign("mean_s", j.mean_s);
      t.insert_or_assign("width_s", j.width_s);
      break;
    case JitterDistribution::kNormal:
      t.insert_or_assign("distribution", "normal");
      t.insert_or_assign("mean_s", j.mean_s);
      t.insert_or_assign("std_s", j.std_s);
      break;
    case JitterDistribution::kPareto:
      t.insert_or_assign("distribution", "pareto");
      t.insert_or_assign("scale_s", j.scale_s);
      t.insert_or_assign("shape", j.shape);
      break;
  }
  t.insert_or_assign("correlation", j.correlation);
  t.insert_or_assign("order", j.order == OrderPolicy::kKeep ? "keep" : "reorder");
  return t;
}

toml::table loss_to_toml(const LossConfig& l) {
  toml::table t;
  switch (l.model) {
    case LossModel::kNone:
      t.insert_or_assign("model", "none");
      break;
    case LossModel::kBernoulli:
      t.insert_or_assign("model", "bernoulli");
      t.insert_or_assign("probability", l.probability);
      break;
    case LossModel::kGilbertElliott:
      t.insert_or_assign("model", "gilbert_elliott");
      t.insert_or_assign("p_good_to_bad", l.p_good_to_bad);
      t.insert_or_assign("p_bad_to_good", l.p_bad_to_good);
      t.insert_or_assign("loss_in_good", l.loss_in_good);
      t.insert_or_assign("loss_in_bad", l.loss_in_bad);
      break;
  }
  return t;
}

toml::table direction_to_toml(const DirectionConfig& c) {
  toml::table t;
  switch (c.propagation) {
    case PropagationForm::kCable:
      t.insert_or_assign("cable_length_km", c.cable_length_km);
      t.insert_or_assign("velocity_factor", c.velocity_factor);
      break;
    case PropagationForm::kDelay:
      t.insert_or_assign("delay_s", c.delay_s);
      break;
    case PropagationForm::kNone:
      t.insert_or_assign("delay_s", 0.0);
      break;
  }
  t.insert_or_assign("equipment_latency_s", c.equipment_latency_s);
  t.insert_or_assign("bit_rate_bps", c.bit_rate_bps);
  t.insert_or_assign("frame_bytes", c.frame_bytes);
  toml::array outages;
  for (const OutageWindow& w : c.outages)
    outages.push_back(toml::table{{"start_s", w.start_s}, {"end_s", w.end_s}});
  t.insert_or_assign("outages", std::move(outages));
  t.insert_or_assign("profile", profile_to_toml(c.profile));
  t.insert_or_assign("jitter", jitter_to_toml(c.jitter));
  t.insert_or_assign("loss", loss_to_toml(c.loss));
  t.insert_or_assign("duplicate",
                     toml::table{{"probability", c.duplicate.probability}, {"delay_s", c.duplicate.delay_s}});
  return t;
}

}  // namespace

toml::table link_config_to_toml(const LinkConfig& config) {
  toml::table t;
  t.insert_or_assign("seed", static_cast<std::int64_t>(config.seed));
  const RealtimeConfig& rt = config.realtime;
  t.insert_or_assign(
      "realtime", toml::table{{"time_base", rt.time_base == TimeBase::kArrival ? "arrival" : "source_stamp"},
                              {"transport_estimate_s", rt.transport_estimate_s},
                              {"max_source_age_s", rt.max_source_age_s},
                              {"capacity", rt.capacity},
                              {"carry_max_interval_s", rt.carry_max_interval_s}});
  t.insert_or_assign("uplink", direction_to_toml(config.uplink));
  t.insert_or_assign("downlink", direction_to_toml(config.downlink));
  return t;
}

}  // namespace amb::link
