// The run folder's numbers (definitions of every key in run_folder.hpp).
#include "core/monitor/run_summary.hpp"
#include "core/monitor/regulation_table.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <unordered_map>

#include "core/util/error.hpp"

namespace amb::monitor {
namespace {

using nlohmann::json;

// ---- reading the log in blocks ---------------------------------------------------------------------------

template <typename R>
class Cursor {
 public:
  using ReadFn = std::function<void(std::uint64_t, std::span<R>)>;
  Cursor(ReadFn read, std::uint64_t count, std::size_t block)
      : read_(std::move(read)), count_(count), buffer_(std::min<std::uint64_t>(count, block)) {}

  /// The next record, or nullptr at the end.
  const R* peek() {
    if (pos_ == count_) return nullptr;
    if (i_ == filled_) refill();
    return &buffer_[i_];
  }
  const R* next() {
    const R* r = peek();
    if (r != nullptr) {
      ++i_;
      ++pos_;
    }
    return r;
  }

 private:
  void refill() {
    filled_ = static_cast<std::size_t>(std::min<std::uint64_t>(buffer_.size(), count_ - pos_));
    read_(pos_, std::span<R>(buffer_.data(), filled_));
    i_ = 0;
  }
  ReadFn read_;
  std::uint64_t count_;
  std::uint64_t pos_ = 0;
  std::vector<R> buffer_;
  std::size_t i_ = 0;
  std::size_t filled_ = 0;
};

/// Frames from the truth stream, or from sensor + command streams (see run_folder.hpp).
class FrameSource {
 public:
  FrameSource(const SampleLogReader& r, const LogMetadata& m, std::size_t block) : meta_(m) {
    if (r.count(Stream::kTruth) > 0) {
      source_ = "truth";
      total_ = r.count(Stream::kTruth);
      truth_.emplace([&r](std::uint64_t f, std::span<TruthRecord> o) { r.read(f, o); }, total_, block);
    } else {
      const Stream s = r.count(Stream::kSensorSubsea) > 0 ? Stream::kSensorSubsea : Stream::kSensorShore;
      source_ = stream_name(s);
      total_ = r.count(s);
      sensor_.emplace([&r, s](std::uint64_t f, std::span<SensorRecord> o) { r.read(s, f, o); }, total_,
                      block);
      command_.emplace(
          [&r](std::uint64_t f, std::span<CommandRecord> o) { r.read(Stream::kCommandShore, f, o); },
          r.count(Stream::kCommandShore), block);
      gain_ = m.sensor_gain_V_per_unit > 0.0 ? m.sensor_gain_V_per_unit : 1.0;
    }
  }

  bool has_force() const { return truth_.has_value(); }
  std::uint64_t total() const { return total_; }
  const std::string& source() const { return source_; }

  bool next(Frame& f) {
    if (truth_) {
      const TruthRecord* t = truth_->next();
      if (t == nullptr) return false;
      f.t = t->time_s;
      f.step = t->step;
      f.angle = t->rotor_angle_rad;
      f.speed = t->speed_rad_s;
      f.disp = t->displacement_sensor_m;
      f.ctl = t->applied_command_V;
      f.force = t->force_N;
      f.current = t->current_A;
      f.coils = t->coil_count;
      return true;
    }
    const SensorRecord* s = sensor_->next();
    if (s == nullptr) return false;
    f.step = s->step;
    f.t = static_cast<double>(s->step) / meta_.sample_rate_hz;
    f.angle = s->rotor_angle_rad;
    f.speed = s->speed_rad_s;
    for (std::size_t k = 0; k < f.disp.size(); ++k) f.disp[k] = s->sensor_V[k] / gain_;
    // Zero-order hold of the newest command computed from a step <= this one.
    while (const CommandRecord* c = command_->peek()) {
      if (c->from_step > s->step) break;
      held_ = c->command_V;
      command_->next();
    }
    f.ctl = held_;
    f.force = {};
    f.current = {};
    f.coils = 0;
    return true;
  }

 private:
  const LogMetadata& meta_;
  std::string source_;
  std::uint64_t total_ = 0;
  double gain_ = 1.0;
  std::optional<Cursor<TruthRecord>> truth_;
  std::optional<Cursor<SensorRecord>> sensor_;
  std::optional<Cursor<CommandRecord>> command_;
  ChannelArray held_{};
};

// ---- per-window metrics ----------------------------------------------------------------------------

struct WindowState {
  PhaseWindow window;
  std::vector<ChannelAccumulator> disp, ctl, force;
  std::vector<PlaneAccumulator> planes;
  RevolutionCounter rev;
  double speed_max_rpm = 0.0;
  double speed_sum_rpm = 0.0;
  std::size_t samples = 0;
  bool nan = false;

  void add(const Frame& f, std::size_t n, const std::vector<BearingPlane>& plane_defs, bool with_force) {
    if (f.t < window.t0_s || f.t >= window.t1_s) return;
    if (rev.update(f.angle)) {
      for (auto& a : disp) a.commit_revolution();
      for (auto& a : ctl) a.commit_revolution();
      for (auto& a : force) a.commit_revolution();
    }
    const double c = std::cos(f.angle);
    const double s = std::sin(f.angle);
    for (std::size_t k = 0; k < n; ++k) {
      disp[k].add(f.disp[k], c, s);
      ctl[k].add(f.ctl[k], c, s);
      if (with_force) force[k].add(f.force[k], c, s);
      if (!std::isfinite(f.disp[k]) || !std::isfinite(f.ctl[k])) nan = true;
    }
    for (std::size_t p = 0; p < plane_defs.size(); ++p) {
      const BearingPlane& d = plane_defs[p];
      planes[p].add(f.disp[static_cast<std::size_t>(d.x)],
                    d.y >= 0 ? f.disp[static_cast<std::size_t>(d.y)] : 0.0);
    }
    const double rpm = std::abs(f.speed) * kRadPerSecondToRpm;
    if (std::isfinite(rpm)) {
      speed_max_rpm = std::max(speed_max_rpm, rpm);
      speed_sum_rpm += rpm;
    }
    ++samples;
  }
};

// ---- delays ------------------------------------------------------------------------------------------

struct DelayResult {
  DelayDistribution loop, up, down;  // loop excludes the computation sample (added when reported)
  std::uint64_t uplink_dropped = 0;  // sensor samples the link lost (its events say so)
};

DelayResult measure_delays(const SampleLogReader& r, std::size_t block) {
  DelayResult d;
  Cursor<LinkSampleRecord> cur([&r](std::uint64_t f, std::span<LinkSampleRecord> o) { r.read(f, o); },
                               r.count(Stream::kLinkSample), block);
  std::unordered_map<std::uint64_t, std::int64_t> pending[2];
  constexpr std::size_t kMaxPending = 200000;
  while (const LinkSampleRecord* s = cur.next()) {
    if (s->dropped && s->direction == 0) ++d.uplink_dropped;
    if (s->dropped || s->duplicated || s->direction > 1) continue;
    const std::size_t dir = s->direction;
    (dir == 0 ? d.up : d.down).add(s->delay_ns);
    auto& other = pending[1 - dir];
    auto it = other.find(s->step);
    if (it != other.end()) {
      d.loop.add(s->delay_ns + it->second);
      other.erase(it);
    } else {
      pending[dir][s->step] = s->delay_ns;
      // A direction whose partner never comes (its sample was lost) must not grow without bound.
      if (pending[dir].size() > kMaxPending) {
        const std::uint64_t keep_from = s->step > kMaxPending / 2 ? s->step - kMaxPending / 2 : 0;
        std::erase_if(pending[dir], [keep_from](const auto& kv) { return kv.first < keep_from; });
      }
    }
  }
  return d;
}

// ---- completeness -------------------------------------------------------------------------------------

Completeness stream_completeness(const SampleLogReader& r, Stream s, std::uint64_t expected,
                                 std::size_t block, bool by_apply_step = false) {
  SequenceTracker t(0, expected);
  std::vector<std::uint64_t> seq(block);
  const std::uint64_t n = r.count(s);
  for (std::uint64_t first = 0; first < n; first += block) {
    const auto m = static_cast<std::size_t>(std::min<std::uint64_t>(block, n - first));
    r.read_sequence(s, first, std::span<std::uint64_t>(seq.data(), m), by_apply_step);
    for (std::size_t i = 0; i < m; ++i) t.add(seq[i]);
  }
  return t.result();
}

json completeness_json(const Completeness& c) {
  return {{"expected", c.expected},
          {"logged", c.logged},
          {"gaps", c.gaps},
          {"missing", c.missing},
          {"duplicates", c.duplicates}};
}

}  // namespace

void DelayDistribution::add(std::int64_t ns) {
  tens_of_ns_.add(static_cast<std::int64_t>(std::llround(static_cast<double>(ns) / 10.0)));
}

double RunSummary::loop_delay_s(double p) const {
  return loop_delay.count() ? loop_delay.percentile_ns(p) * 1e-9 + sample_period_s : 0.0;
}

double RunSummary::loop_delay_max_s() const {
  return loop_delay.count() ? loop_delay.max_ns() * 1e-9 + sample_period_s : 0.0;
}

std::string format_g(double v, int precision) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

RunDescription describe_run(const SampleLogReader& reader, const std::string& log_h5) {
  RunDescription run;
  LogMetadata& meta = run.meta;
  meta = reader.metadata();
  if (!(meta.sample_rate_hz > 0.0)) {
    throw ConfigError("sample log " + log_h5 + ": sample_rate_hz = " + format_g(meta.sample_rate_hz) +
                      ": must be > 0");
  }
  const bool truth = reader.count(Stream::kTruth) > 0;
  if (truth) {
    run.frames = reader.count(Stream::kTruth);
  } else {
    const Stream s = reader.count(Stream::kSensorSubsea) > 0 ? Stream::kSensorSubsea : Stream::kSensorShore;
    run.frames = reader.count(s);
  }
  // Channel names: from the metadata, else CH0.. from the first record's channel count.
  std::size_t n = meta.channel_names.size();
  if (n == 0) {
    std::uint32_t cc = 0;
    if (truth) {
      TruthRecord t;
      reader.read(0, std::span<TruthRecord>(&t, 1));
      cc = t.channel_count;
    } else if (reader.count(Stream::kSensorSubsea) > 0) {
      SensorRecord s;
      reader.read(Stream::kSensorSubsea, 0, std::span<SensorRecord>(&s, 1));
      cc = s.channel_count;
    }
    for (std::uint32_t k = 0; k < cc; ++k) meta.channel_names.push_back("CH" + std::to_string(k));
    n = meta.channel_names.size();
  }
  n = std::min(n, amb::kMaxChannels);
  meta.channel_names.resize(n);
  run.channels = n;
  run.metres = meta.displacement_unit != "rad";
  run.is_rotor = meta.rig != "beam";
  run.planes = bearing_planes(meta.channel_names);
  run.sample_period_s = 1.0 / meta.sample_rate_hz;

  // End of the run, for the default window.
  run.t_end_s = meta.duration_s;
  if (run.frames > 0) {
    if (truth) {
      TruthRecord t;
      reader.read(reader.count(Stream::kTruth) - 1, std::span<TruthRecord>(&t, 1));
      run.t_end_s = std::max(run.t_end_s, t.time_s + run.sample_period_s);
    } else {
      run.t_end_s = std::max(run.t_end_s, static_cast<double>(run.frames) * run.sample_period_s);
    }
  }
  run.windows = meta.windows;
  if (run.windows.empty()) run.windows.push_back({"all", 0.0, run.t_end_s});
  return run;
}

RunSummary summarize_run(const SampleLogReader& reader, const RunDescription& run, const RunExtras& extras,
                         const FrameObserver& on_frame) {
  const LogMetadata& meta = run.meta;
  const std::size_t n = run.channels;
  const std::vector<BearingPlane>& planes = run.planes;
  const std::size_t block = std::max<std::size_t>(extras.read_block_records, 1);
  RunSummary out;
  out.sample_period_s = run.sample_period_s;

  std::vector<WindowState> ws(run.windows.size());
  for (std::size_t i = 0; i < run.windows.size(); ++i) {
    WindowState& w = ws[i];
    w.window = run.windows[i];
    w.disp.resize(n);
    w.ctl.resize(n);
    w.force.resize(n);
    w.planes.resize(planes.size());
  }

  // ---- the pass over the samples ----
  FrameSource frames(reader, meta, block);
  StandardsMonitor standards(meta.channel_names, meta.clearance_m, meta.displacement_unit,
                             meta.sample_rate_hz, extras.standards_block_s);
  OrderTracker order(n, extras.order_bin_rpm, extras.order_min_revolutions);
  // The log's events, except standards crossings a live monitor may have logged: they are found again
  // below, from the same samples.
  std::vector<EventRecord>& events = out.events;
  for (const EventRecord& e : reader.events()) {
    const std::string_view k = e.kind_view();
    if (k == "iso14839_2_zone" || k.starts_with("api617_") || k.starts_with("vib_0pk_")) continue;
    events.push_back(e);
  }
  bool any_nan = false;
  Frame f;
  double speed_min_rpm = std::numeric_limits<double>::infinity();
  double speed_max_rpm = 0.0;
  while (frames.next(f)) {
    for (std::size_t k = 0; k < n; ++k) {
      if (!std::isfinite(f.disp[k]) || !std::isfinite(f.ctl[k])) any_nan = true;
    }
    for (auto& w : ws) w.add(f, n, planes, frames.has_force());
    for (const EventRecord& e : standards.update(f.t, f.step, f.disp.data(), f.speed)) events.push_back(e);
    order.add(f.disp.data(), f.angle, f.speed);
    const double rpm = std::abs(f.speed) * kRadPerSecondToRpm;
    if (std::isfinite(rpm)) {
      speed_min_rpm = std::min(speed_min_rpm, rpm);
      speed_max_rpm = std::max(speed_max_rpm, rpm);
    }
    if (on_frame) on_frame(f);
  }
  if (!std::isfinite(speed_min_rpm)) speed_min_rpm = 0.0;
  out.speed_min_rpm = speed_min_rpm;
  out.speed_max_rpm = speed_max_rpm;
  out.sample_source = frames.source();
  events.insert(events.end(), extras.events.begin(), extras.events.end());
  std::stable_sort(events.begin(), events.end(),
                   [](const EventRecord& a, const EventRecord& b) { return a.time_s < b.time_s; });

  // ---- completeness ----
  json& streams = out.streams;
  streams = json::object();
  Completeness& total = out.total;
  bool complete = true;
  const DelayResult delays = measure_delays(reader, block);
  out.landing = summarize_landing(reader, meta);
  const std::array<std::pair<Stream, bool>, 5> sequenced = {
      std::pair{Stream::kSensorSubsea, true}, std::pair{Stream::kSensorShore, true},
      std::pair{Stream::kCommandShore, false}, std::pair{Stream::kCommandSubsea, false},
      std::pair{Stream::kTruth, true}};
  for (const auto& [s, by_expected] : sequenced) {
    if (reader.count(s) == 0) continue;
    // In lockstep the rig receives exactly one command per step, numbered by apply_step.
    const bool per_step = s == Stream::kCommandSubsea && meta.mode == "lockstep";
    const Completeness c =
        stream_completeness(reader, s, (by_expected || per_step) ? meta.expected_steps : 0, block, per_step);
    json j = completeness_json(c);
    j["present"] = true;
    // The shore's streams miss exactly the samples the link lost on the uplink, each an event in the log:
    // explained, not held against the log.
    const bool shore_side = s == Stream::kSensorShore || s == Stream::kCommandShore;
    // The truth stream ends where an early landing began: those steps are in the landing's own rows.
    const std::uint64_t landing_rows = out.landing ? out.landing->rows_within_run : 0;
    // A monitor restarted mid-run logged from its first step on: the steps before it are in the log its
    // predecessor left (log.partN.h5), and the gap is an event.
    std::uint64_t before_restart = 0;
    if (const json& r = extras.summary_extra.contains("monitor_restart") ? extras.summary_extra["monitor_restart"]
                                                                          : json();
        r.is_object() && r["resumed_at_step"].is_number_unsigned())
      before_restart = r["resumed_at_step"].get<std::uint64_t>();
    const std::uint64_t explained = shore_side        ? std::min<std::uint64_t>(c.missing, delays.uplink_dropped)
                                    : s == Stream::kTruth ? std::min<std::uint64_t>(c.missing, landing_rows + before_restart)
                                                          : std::min<std::uint64_t>(c.missing, before_restart);
    j["explained"] = explained;
    streams[stream_name(s)] = j;
    // In realtime the control path is best effort by design (a late sample is worth less than the next):
    // its losses are the link's and the transport's, reported but not held against the log. The log's
    // own completeness is judged on the reliable truth stream. In lockstep every stream must be whole.
    const bool judged = meta.mode == "lockstep" || s == Stream::kTruth;
    streams[stream_name(s)]["judged"] = judged;
    if (!judged) continue;
    total.expected += c.expected;
    total.logged += c.logged;
    total.gaps += c.gaps;
    total.missing += c.missing - explained;
    total.duplicates += c.duplicates;
    complete = complete && c.duplicates == 0 &&
               (explained == c.missing ? c.logged + explained == c.expected : c.gaps == 0 && c.logged == c.expected);
  }
  for (Stream s : {Stream::kRigStatus, Stream::kControllerStatus, Stream::kLinkStats, Stream::kLinkSample,
                   Stream::kEvents, Stream::kLanding}) {
    streams[stream_name(s)] = {{"logged", reader.count(s)}};
  }
  if (total.expected == 0) complete = false;  // nothing logged at all
  out.complete = complete;

  // ---- delays ----
  out.loop_delay = delays.loop;

  // ---- touchdowns ----
  std::uint64_t touchdowns = 0;
  if (reader.count(Stream::kTruth) > 0) {
    TruthRecord t;
    reader.read(reader.count(Stream::kTruth) - 1, std::span<TruthRecord>(&t, 1));
    touchdowns = t.touchdown_events;
  } else if (reader.count(Stream::kRigStatus) > 0) {
    touchdowns = reader.rig_status().back().touchdown_events;
  }
  out.touchdowns = touchdowns;

  // ---- windows ----
  json& jwindows = out.windows;
  jwindows = json::array();
  Zone worst = Zone::kA;
  bool api_ok = true;
  int empty_judged_windows = 0;  // judged windows the run never reached
  bool vib_ok = true;
  double last_window_radius = 0.0;
  bool last_window_empty = false;  // a run that ended early (the plant failed) has not shown stability
  for (std::size_t i = 0; i < ws.size(); ++i) {
    WindowState& w = ws[i];
    json jw;
    jw["label"] = w.window.label;
    jw["t0_s"] = w.window.t0_s;
    jw["t1_s"] = w.window.t1_s;
    jw["samples"] = w.samples;
    jw["revolutions"] = static_cast<double>(w.rev.whole_revolutions());
    jw["speed_mean_rpm"] = w.samples ? w.speed_sum_rpm / static_cast<double>(w.samples) : 0.0;
    jw["speed_max_rpm"] = w.speed_max_rpm;
    json ch = json::object();
    const double limit = api617_limit_m(w.speed_max_rpm);
    bool w_api_ok = true;
    bool w_vib_ok = true;
    for (std::size_t k = 0; k < n; ++k) {
      const SyncComponent v1 = w.disp[k].sync();
      const SyncComponent c1 = w.ctl[k].sync();
      const SyncComponent f1 = w.force[k].sync();
      json c;
      c["vib_0pk_m"] = w.disp[k].zero_to_peak();
      c["vib_pkpk_m"] = w.disp[k].peak_to_peak();
      c["vib_1x_m"] = v1.valid ? v1.amplitude : 0.0;
      c["vib_1x_phase_rad"] = v1.valid ? v1.phase_rad : 0.0;
      c["vib_mean_m"] = w.disp[k].mean();
      c["ctl_pkpk_V"] = w.ctl[k].peak_to_peak();
      c["ctl_1x_V"] = c1.valid ? c1.amplitude : 0.0;
      c["ctl_1x_phase_rad"] = c1.valid ? c1.phase_rad : 0.0;
      c["force_1x_N"] = f1.valid ? f1.amplitude : 0.0;
      c["force_1x_phase_rad"] = f1.valid ? f1.phase_rad : 0.0;
      ch[meta.channel_names[k]] = c;
      if (run.metres && run.is_rotor && w.samples > 0) {
        w_api_ok = w_api_ok && w.disp[k].peak_to_peak() <= limit;
        w_vib_ok = w_vib_ok && w.disp[k].zero_to_peak() <= kVibrationLimit0pk_m;
      }
    }
    jw["channels"] = ch;
    json orbits = json::object();
    double max_radius = 0.0;
    for (std::size_t p = 0; p < planes.size(); ++p) {
      const OrbitMetrics o = w.planes[p].result();
      max_radius = std::max(max_radius, o.max_radius_m);
      if (planes[p].y < 0) continue;
      const OrbitMetrics s = sync_orbit(w.disp[static_cast<std::size_t>(planes[p].x)].sync(),
                                        w.disp[static_cast<std::size_t>(planes[p].y)].sync());
      orbits[planes[p].name] = {{"major_m", o.major_m},
                                {"minor_m", o.minor_m},
                                {"major_angle_rad", o.major_angle_rad},
                                {"max_radius_m", o.max_radius_m},
                                {"centre_x_m", o.centre_x_m},
                                {"centre_y_m", o.centre_y_m},
                                {"sync_major_m", s.major_m},
                                {"sync_minor_m", s.minor_m}};
    }
    jw["orbits"] = orbits;
    jw["max_radius_m"] = max_radius;
    const Zone z =
        meta.clearance_m > 0.0 && w.samples > 0 ? iso14839_2_zone(max_radius, meta.clearance_m) : Zone::kA;
    jw["iso14839_2_zone"] = zone_name(z);
    jw["radius_over_cmin"] = meta.clearance_m > 0.0 ? max_radius / meta.clearance_m : 0.0;
    jw["api617_limit_m"] = limit;
    jw["api617_ok"] = w_api_ok;
    jw["vib_0pk_limit_ok"] = w_vib_ok;
    jw["nan"] = w.nan;
    jw["judged"] = w.window.judged;
    if (w.window.judged && w.samples == 0) {
      // The run ended (the rotor was lost, or the log stopped) before this window: nothing in it can be
      // claimed, so it counts against the verdicts rather than as a clean zone A.
      ++empty_judged_windows;
      worst = Zone::kD;
      api_ok = false;
      vib_ok = false;
    } else if (w.window.judged) {
      worst = std::max(worst, z);
      api_ok = api_ok && w_api_ok;
      vib_ok = vib_ok && w_vib_ok;
    }
    if (i + 1 == ws.size()) {
      last_window_radius = max_radius;
      last_window_empty = w.samples == 0;
    }
    jwindows.push_back(jw);
  }
  const bool stable = frames.total() > 0 && !any_nan && !last_window_empty &&
                      (meta.clearance_m <= 0.0 || last_window_radius < meta.clearance_m);
  out.stable = stable;
  out.worst_zone = worst;
  out.api617_ok = api_ok;
  out.vib_0pk_ok = vib_ok;

  // ---- order tracking ----
  out.order_bins = order.result();
  json jorder = json::array();
  for (const OrderBin& b : out.order_bins) {
    json c = json::object();
    for (std::size_t k = 0; k < n; ++k) {
      const SyncComponent& s = b.channels[k];
      c[meta.channel_names[k]] = {{"vib_1x_m", s.valid ? s.amplitude : 0.0},
                                  {"vib_1x_phase_rad", s.valid ? s.phase_rad : 0.0}};
    }
    jorder.push_back({{"speed_lo_rpm", b.speed_lo_rpm},
                      {"speed_hi_rpm", b.speed_hi_rpm},
                      {"speed_mean_rpm", b.mean_speed_rpm},
                      {"revolutions", b.revolutions},
                      {"bin_revolutions", b.bin_revolutions},
                      {"window_speed_lo_rpm", b.window_speed_lo_rpm},
                      {"window_speed_hi_rpm", b.window_speed_hi_rpm},
                      {"window_speed_mean_rpm", b.window_mean_speed_rpm},
                      {"channels", c}});
  }

  // ---- events ----
  json jevents = json::array();
  for (const EventRecord& e : events) {
    jevents.push_back({{"time_s", e.time_s},
                       {"step", e.step},
                       {"kind", std::string(e.kind_view())},
                       {"value", e.value},
                       {"text", std::string(e.text_view())}});
  }

  // ---- real time ----
  if (meta.mode == "realtime") {
    RealtimeInputs in;
    in.read_block_records = block;
    in.max_wake_buckets = std::max<std::size_t>(extras.max_trace_points / 2, 1);
    if (streams.contains("truth")) {
      in.truth.gaps = streams["truth"]["gaps"].get<std::uint64_t>();
      in.truth.missing = streams["truth"]["missing"].get<std::uint64_t>();
    }
    // amb-monitor counts the batches it missed (RunExtras::summary_extra["log_batches"]); a replay
    // does not know them and the truth stream's gaps stand in.
    const json& batches =
        extras.summary_extra.contains("log_batches") ? extras.summary_extra["log_batches"] : json();
    if (batches.is_object()) {
      std::uint64_t lost = 0;
      for (const auto& [producer, b] : batches.items()) lost += b.value("lost", std::uint64_t{0});
      in.lost_log_batches = lost;
    }
    out.realtime = summarize_realtime(reader, meta, in);
  }
  out.safety = summarize_safety(reader, meta, block);
  out.ok = complete;
  if (!complete) out.not_ok_reasons.push_back("streams incomplete (see streams)");
  if (out.realtime && out.realtime->sustained.has_value() && !*out.realtime->sustained) {
    out.ok = false;
    std::string why = "realtime not sustained:";
    for (const std::string& r : out.realtime->reasons) why += (why.back() == ':' ? " " : "; ") + r;
    out.not_ok_reasons.push_back(why);
  }
  if (out.landing) {
    const LandingSummary& l = *out.landing;
    if (!l.landed) {
      out.ok = false;
      out.not_ok_reasons.push_back("the landing that began at " + format_g(l.start_s, 6) + " s did not finish");
    }
    if (l.early && (l.reason == "cannot_hold" || l.reason == "signal" || l.reason == "hardware")) {
      out.ok = false;
      out.not_ok_reasons.push_back("the rig landed early, at " + format_g(l.start_s, 6) + " s (" + l.reason + ")");
    }
  }

  // ---- summary ----
  json& summary = out.summary;
  summary["name"] = meta.name;
  summary["rig"] = meta.rig;
  summary["mode"] = meta.mode;
  summary["ok"] = out.ok;
  summary["not_ok_reasons"] = out.not_ok_reasons;
  summary["sample_rate_hz"] = meta.sample_rate_hz;
  summary["duration_s"] = meta.duration_s > 0.0 ? meta.duration_s : run.t_end_s;
  summary["samples"] = completeness_json(total);
  summary["streams"] = streams;
  summary["delay"] = {{"configured_s", meta.configured_delay_s},
                      {"loop_steps", meta.loop_steps},
                      {"measured_p50_s", out.loop_delay_s(0.5)},
                      {"measured_p99_s", out.loop_delay_s(0.99)},
                      {"measured_max_s", out.loop_delay_max_s()},
                      {"measured_steps", delays.loop.count()},
                      {"uplink_p50_s", delays.up.percentile_ns(0.5) * 1e-9},
                      {"downlink_p50_s", delays.down.percentile_ns(0.5) * 1e-9},
                      {"definition", "uplink(step k) + downlink(command from step k) + 1 sample"}};
  summary["stable"] = stable;
  summary["touchdown_events"] = touchdowns;
  summary["windows"] = jwindows;
  summary["regulation"] = regulation_comparison(jwindows);
  summary["iso14839_2_zone"] = zone_name(worst);
  summary["judged_windows_without_samples"] = empty_judged_windows;
  summary["api617_ok"] = api_ok;
  summary["api617_applicable"] = run.metres && run.is_rotor;
  summary["vib_0pk_limit_m"] = kVibrationLimit0pk_m;
  summary["vib_0pk_limit_ok"] = vib_ok;
  summary["clearance_m"] = meta.clearance_m;
  summary["displacement_unit"] = meta.displacement_unit;
  summary["channels"] = meta.channel_names;
  summary["sample_source"] = frames.source();
  summary["speed_min_rpm"] = speed_min_rpm;
  summary["speed_max_rpm"] = speed_max_rpm;
  summary["order_tracking"] = jorder;
  summary["events"] = jevents;
  summary["standards_events"] = {{"worst_zone_seen", zone_name(standards.worst_zone())},
                                 {"api617_ever_exceeded", standards.api617_ever_exceeded()},
                                 {"vib_0pk_ever_exceeded", standards.vib_0pk_ever_exceeded()}};
  summary["realtime"] = out.realtime ? out.realtime->section : json(nullptr);
  summary["safety"] = out.safety ? out.safety->section : json(nullptr);
  summary["landing"] = out.landing ? out.landing->section : json(nullptr);
  return out;
}

}  // namespace amb::monitor
