// The run folder writer (definitions of every number in run_folder.hpp).
#include "core/monitor/run_folder.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include "core/monitor/metrics.hpp"
#include "core/monitor/sample_log.hpp"
#include "core/monitor/standards.hpp"
#include "core/util/error.hpp"

extern char** environ;

namespace amb::monitor {
namespace {

namespace fs = std::filesystem;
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

/// One step of the run as the metrics see it.
struct Frame {
  double t = 0.0;
  std::uint64_t step = 0;
  double angle = 0.0;
  double speed = 0.0;
  ChannelArray disp{};
  ChannelArray ctl{};
  ChannelArray force{};
  ChannelArray current{};
  std::size_t coils = 0;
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

// ---- per-window metrics
// ------------------------------------------------------------------------------------

struct WindowState {
  PhaseWindow window;
  std::vector<ChannelAccumulator> disp, ctl, force;
  std::vector<PlaneAccumulator> planes;
  RevolutionCounter rev;
  double speed_max_rpm = 0.0;
  double speed_sum_rpm = 0.0;
  std::size_t samples = 0;
  bool nan = false;
  std::ofstream orbit_out;
  double orbit_from_s = 0.0;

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
    if (orbit_out.is_open() && f.t >= orbit_from_s) {
      orbit_out << f.t;
      for (const BearingPlane& d : plane_defs) {
        if (d.y >= 0)
          orbit_out << ' ' << f.disp[static_cast<std::size_t>(d.x)] << ' '
                    << f.disp[static_cast<std::size_t>(d.y)];
      }
      orbit_out << '\n';
    }
  }
};

// ---- decimated time traces
// ---------------------------------------------------------------------------------

/// Writes plots/trace.dat: every sample when the run is short, else per bucket of `bucket` samples two
/// rows, the minimum and the maximum of each column, so that the envelope of a dense signal survives.
/// Columns: t, displacement per channel, control voltage per channel, speed (rpm), coil currents.
class TraceWriter {
 public:
  TraceWriter(const std::string& path, const std::vector<std::string>& names, std::uint64_t bucket)
      : out_(path), n_(names.size()), bucket_(bucket) {
    out_.precision(9);
    out_ << "# t_s";
    for (const auto& c : names) out_ << ' ' << c << "_disp";
    for (const auto& c : names) out_ << ' ' << c << "_ctl_V";
    out_ << " speed_rpm coil_current_A...";
    if (bucket_ > 1) out_ << "  (min and max rows per " << bucket_ << " samples)";
    out_ << "\n";
  }

  void add(const Frame& f, double rpm) {
    if (coils_ < 0) coils_ = static_cast<int>(std::min<std::size_t>(f.coils, amb::kMaxChannels));
    const std::size_t cols = 2 * n_ + 1 + static_cast<std::size_t>(coils_);
    std::array<double, 3 * amb::kMaxChannels + 1> v{};
    std::size_t j = 0;
    for (std::size_t k = 0; k < n_; ++k) v[j++] = f.disp[k];
    for (std::size_t k = 0; k < n_; ++k) v[j++] = f.ctl[k];
    v[j++] = rpm;
    for (int k = 0; k < coils_; ++k) v[j++] = f.current[static_cast<std::size_t>(k)];
    if (bucket_ <= 1) {
      write_row(f.t, v.data(), cols);
      return;
    }
    if (in_bucket_ == 0) {
      t0_ = f.t;
      lo_ = v;
      hi_ = v;
    }
    for (std::size_t i = 0; i < cols; ++i) {
      lo_[i] = std::min(lo_[i], v[i]);
      hi_[i] = std::max(hi_[i], v[i]);
    }
    t1_ = f.t;
    if (++in_bucket_ == bucket_) finish_bucket(cols);
  }

  void close() {
    if (in_bucket_ > 0) finish_bucket(2 * n_ + 1 + static_cast<std::size_t>(std::max(coils_, 0)));
    out_.close();
  }
  int coils() const { return std::max(coils_, 0); }

 private:
  void write_row(double t, const double* v, std::size_t cols) {
    out_ << t;
    for (std::size_t i = 0; i < cols; ++i) out_ << ' ' << v[i];
    out_ << '\n';
  }
  void finish_bucket(std::size_t cols) {
    write_row(t0_, lo_.data(), cols);
    write_row(0.5 * (t0_ + t1_), hi_.data(), cols);
    in_bucket_ = 0;
  }

  std::ofstream out_;
  std::size_t n_;
  std::uint64_t bucket_;
  int coils_ = -1;
  std::uint64_t in_bucket_ = 0;
  double t0_ = 0.0, t1_ = 0.0;
  std::array<double, 3 * amb::kMaxChannels + 1> lo_{}, hi_{};
};

// ---- delay distribution
// -------------------------------------------------------------------------------------

/// Distinct values (quantized to 10 ns) and their counts: exact percentiles with bounded memory.
class DelayDistribution {
 public:
  void add(std::int64_t ns) {
    ++counts_[static_cast<std::int64_t>(std::llround(static_cast<double>(ns) / 10.0))];
    ++n_;
  }
  std::uint64_t count() const { return n_; }
  /// Nearest-rank percentile in ns (p in (0, 1]); 0 if empty.
  double percentile_ns(double p) const {
    if (n_ == 0) return 0.0;
    const auto rank = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(n_)));
    std::uint64_t cum = 0;
    for (const auto& [q, c] : counts_) {
      cum += c;
      if (cum >= std::max<std::uint64_t>(rank, 1)) return static_cast<double>(q) * 10.0;
    }
    return static_cast<double>(counts_.rbegin()->first) * 10.0;
  }
  double max_ns() const { return n_ ? static_cast<double>(counts_.rbegin()->first) * 10.0 : 0.0; }
  double min_ns() const { return n_ ? static_cast<double>(counts_.begin()->first) * 10.0 : 0.0; }
  const std::map<std::int64_t, std::uint64_t>& counts() const { return counts_; }

 private:
  std::map<std::int64_t, std::uint64_t> counts_;
  std::uint64_t n_ = 0;
};

struct DelayResult {
  DelayDistribution loop, up, down;  // loop excludes the computation sample (added when reported)
};

DelayResult measure_delays(const SampleLogReader& r, std::size_t block) {
  DelayResult d;
  Cursor<LinkSampleRecord> cur([&r](std::uint64_t f, std::span<LinkSampleRecord> o) { r.read(f, o); },
                               r.count(Stream::kLinkSample), block);
  std::unordered_map<std::uint64_t, std::int64_t> pending[2];
  constexpr std::size_t kMaxPending = 200000;
  while (const LinkSampleRecord* s = cur.next()) {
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

// ---- completeness
// -------------------------------------------------------------------------------------------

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

// ---- plots ------------------------------------------------------------------------------------------------

/// Runs argv[0] (searched on PATH) in `cwd` with stdout and stderr to `log_path`; returns its exit status,
/// or -1 if it could not be started.
int run_program(const std::vector<std::string>& argv, const std::string& cwd, const std::string& log_path) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Terminal {
  std::string name;       // "pngcairo", "png", "svg"; empty: no gnuplot
  std::string extension;  // ".png" / ".svg"
};

Terminal detect_terminal(const std::string& gnuplot, const std::string& plots_dir) {
  const std::string log = plots_dir + "/gnuplot_terminal.log";
  for (const auto& [name, ext] :
       {std::pair{"pngcairo", ".png"}, std::pair{"png", ".png"}, std::pair{"svg", ".svg"}}) {
    const int rc = run_program({gnuplot, "-e", std::string("set terminal ") + name}, plots_dir, log);
    if (rc == 0) {
      std::error_code ec;
      fs::remove(log, ec);
      return {name, ext};
    }
    if (rc == -1 || rc == 127) break;  // gnuplot missing
  }
  return {};
}

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return out.empty() ? "window" : out;
}

std::string fmt(double v, int precision = 4) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

/// One plot: the script text is written to plots/<stem>.gp (output set to <stem><ext>).
struct PlotScript {
  std::string stem;
  std::string title;
  std::string body;  // gnuplot commands after `set terminal` / `set output`
};

std::string header(const Terminal& t, const std::string& stem, int w, int h) {
  std::ostringstream o;
  const std::string term = t.name.empty() ? "pngcairo" : t.name;
  const std::string ext = t.extension.empty() ? ".png" : t.extension;
  o << "# Made by amb::monitor::write_run_folder; run with: cd plots && gnuplot " << stem << ".gp\n";
  o << "set terminal " << term << " size " << w << "," << h << (term == "svg" ? "" : " noenhanced") << "\n";
  o << "set output '" << stem << ext << "'\n";
  o << "set grid\nset key outside right top\n";
  return o.str();
}

}  // namespace

json write_run_folder(const std::string& log_h5, const std::string& out_dir, const RunExtras& extras) {
  SampleLogReader reader(log_h5);
  LogMetadata meta = reader.metadata();
  if (!(meta.sample_rate_hz > 0.0)) {
    throw ConfigError("sample log " + log_h5 + ": sample_rate_hz = " + fmt(meta.sample_rate_hz) +
                      ": must be > 0");
  }
  const std::size_t block = std::max<std::size_t>(extras.read_block_records, 1);

  std::error_code ec;
  fs::create_directories(fs::path(out_dir) / "plots", ec);
  if (ec) throw ConfigError("run folder " + out_dir + ": cannot create it: " + ec.message());
  const std::string plots_dir = (fs::path(out_dir) / "plots").string();

  FrameSource frames(reader, meta, block);
  // Channel names: from the metadata, else CH0.. from the first record's channel count.
  std::size_t n = meta.channel_names.size();
  if (n == 0) {
    std::uint32_t cc = 0;
    if (reader.count(Stream::kTruth) > 0) {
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
  const bool metres = meta.displacement_unit != "rad";
  const bool is_rotor = meta.rig != "beam";
  const std::vector<BearingPlane> planes = bearing_planes(meta.channel_names);
  const double ts = 1.0 / meta.sample_rate_hz;

  // End of the run, for the default window.
  double t_end = meta.duration_s;
  if (frames.total() > 0) {
    if (reader.count(Stream::kTruth) > 0) {
      TruthRecord t;
      reader.read(reader.count(Stream::kTruth) - 1, std::span<TruthRecord>(&t, 1));
      t_end = std::max(t_end, t.time_s + ts);
    } else {
      t_end = std::max(t_end, static_cast<double>(frames.total()) * ts);
    }
  }
  std::vector<PhaseWindow> windows = meta.windows;
  if (windows.empty()) windows.push_back({"all", 0.0, t_end});

  std::vector<WindowState> ws(windows.size());
  for (std::size_t i = 0; i < windows.size(); ++i) {
    WindowState& w = ws[i];
    w.window = windows[i];
    w.disp.resize(n);
    w.ctl.resize(n);
    w.force.resize(n);
    w.planes.resize(planes.size());
    const double t1 = std::min(w.window.t1_s, t_end);
    w.orbit_from_s = std::max(w.window.t0_s, t1 - extras.orbit_span_s);
    const bool any_pair = std::any_of(planes.begin(), planes.end(), [](const auto& p) { return p.y >= 0; });
    if (extras.make_plots && any_pair) {
      w.orbit_out.open(plots_dir + "/orbit_" + std::to_string(i) + "_" + sanitize(w.window.label) + ".dat");
      w.orbit_out << "# t_s";
      for (const auto& p : planes) {
        if (p.y >= 0) w.orbit_out << ' ' << p.name << "_x " << p.name << "_y";
      }
      w.orbit_out << "  (" << meta.displacement_unit << ")\n";
      w.orbit_out.precision(9);
    }
  }

  // ---- the pass over the samples ----
  StandardsMonitor standards(meta.channel_names, meta.clearance_m, meta.displacement_unit,
                             meta.sample_rate_hz, extras.standards_block_s);
  OrderTracker order(n, extras.order_bin_rpm, extras.order_min_revolutions);
  // The log's events, except standards crossings a live monitor may have logged: they are found again
  // below, from the same samples.
  std::vector<EventRecord> events;
  for (const EventRecord& e : reader.events()) {
    const std::string_view k = e.kind_view();
    if (k == "iso14839_2_zone" || k.starts_with("api617_") || k.starts_with("vib_0pk_")) continue;
    events.push_back(e);
  }
  bool any_nan = false;
  // Two rows per bucket (min, max), at most max_trace_points rows in all.
  const std::uint64_t half_points = std::max<std::size_t>(extras.max_trace_points / 2, 1);
  const std::uint64_t bucket =
      frames.total() <= extras.max_trace_points ? 1 : (frames.total() + half_points - 1) / half_points;
  std::optional<TraceWriter> trace;
  if (extras.make_plots) trace.emplace(plots_dir + "/trace.dat", meta.channel_names, bucket);
  std::size_t coils = 0;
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
    if (trace) trace->add(f, rpm);
  }
  if (trace) {
    trace->close();
    coils = static_cast<std::size_t>(trace->coils());
  }
  for (auto& w : ws) {
    if (w.orbit_out.is_open()) w.orbit_out.close();
  }
  if (!std::isfinite(speed_min_rpm)) speed_min_rpm = 0.0;
  events.insert(events.end(), extras.events.begin(), extras.events.end());
  std::stable_sort(events.begin(), events.end(),
                   [](const EventRecord& a, const EventRecord& b) { return a.time_s < b.time_s; });

  // ---- completeness ----
  json streams = json::object();
  Completeness total;
  bool complete = true;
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
    total.missing += c.missing;
    total.duplicates += c.duplicates;
    complete = complete && c.gaps == 0 && c.logged == c.expected && c.duplicates == 0;
  }
  for (Stream s : {Stream::kRigStatus, Stream::kControllerStatus, Stream::kLinkStats, Stream::kLinkSample,
                   Stream::kEvents}) {
    streams[stream_name(s)] = {{"logged", reader.count(s)}};
  }
  if (total.expected == 0) complete = false;  // nothing logged at all

  // ---- delays ----
  const DelayResult delays = measure_delays(reader, block);
  auto loop_s = [&](double p) {
    return delays.loop.count() ? delays.loop.percentile_ns(p) * 1e-9 + ts : 0.0;
  };

  // ---- touchdowns ----
  std::uint64_t touchdowns = 0;
  if (reader.count(Stream::kTruth) > 0) {
    TruthRecord t;
    reader.read(reader.count(Stream::kTruth) - 1, std::span<TruthRecord>(&t, 1));
    touchdowns = t.touchdown_events;
  } else if (reader.count(Stream::kRigStatus) > 0) {
    touchdowns = reader.rig_status().back().touchdown_events;
  }

  // ---- windows ----
  json jwindows = json::array();
  Zone worst = Zone::kA;
  bool api_ok = true;
  int empty_judged_windows = 0;  // judged windows the run never reached
  bool vib_ok = true;
  double last_window_radius = 0.0;
  bool last_window_empty = false;  // a run that ended early (the plant failed) has not shown stability
  std::vector<json> per_window;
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
      if (metres && is_rotor && w.samples > 0) {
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

  // ---- order tracking ----
  const std::vector<OrderBin> bins = order.result();
  json jorder = json::array();
  for (const OrderBin& b : bins) {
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

  // ---- summary ----
  json summary;
  summary["name"] = meta.name;
  summary["rig"] = meta.rig;
  summary["mode"] = meta.mode;
  summary["ok"] = complete;
  summary["sample_rate_hz"] = meta.sample_rate_hz;
  summary["duration_s"] = meta.duration_s > 0.0 ? meta.duration_s : t_end;
  summary["samples"] = {{"expected", total.expected},
                        {"logged", total.logged},
                        {"gaps", total.gaps},
                        {"missing", total.missing},
                        {"duplicates", total.duplicates}};
  summary["streams"] = streams;
  summary["delay"] = {{"configured_s", meta.configured_delay_s},
                      {"loop_steps", meta.loop_steps},
                      {"measured_p50_s", loop_s(0.5)},
                      {"measured_p99_s", loop_s(0.99)},
                      {"measured_max_s", delays.loop.count() ? delays.loop.max_ns() * 1e-9 + ts : 0.0},
                      {"measured_steps", delays.loop.count()},
                      {"uplink_p50_s", delays.up.percentile_ns(0.5) * 1e-9},
                      {"downlink_p50_s", delays.down.percentile_ns(0.5) * 1e-9},
                      {"definition", "uplink(step k) + downlink(command from step k) + 1 sample"}};
  summary["stable"] = stable;
  summary["touchdown_events"] = touchdowns;
  summary["windows"] = jwindows;
  summary["iso14839_2_zone"] = zone_name(worst);
  summary["judged_windows_without_samples"] = empty_judged_windows;
  summary["api617_ok"] = api_ok;
  summary["api617_applicable"] = metres && is_rotor;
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

  // ---- plots ----
  std::vector<PlotScript> scripts;
  bool plots_ok = false;
  std::string plots_note;
  Terminal term;
  if (extras.make_plots) {
    term = detect_terminal(extras.gnuplot, plots_dir);
    const std::string unit_label = metres ? "um" : "rad";
    const std::string scale = metres ? "1e6" : "1";
    {
      std::ostringstream b;
      b << "set multiplot layout 2,1 title '" << meta.name << "'\n";
      b << "set xlabel 't (s)'\nset ylabel '" << (is_rotor ? "displacement" : "THETA") << " (" << unit_label
        << ")'\n";
      b << "plot ";
      for (std::size_t k = 0; k < n; ++k) {
        b << (k ? ", " : "") << "'trace.dat' using 1:($" << (2 + k) << "*" << scale << ") with lines title '"
          << meta.channel_names[k] << "'";
      }
      b << "\n";
      if (is_rotor || coils == 0) {
        b << "set ylabel 'control voltage (V)'\nplot ";
        for (std::size_t k = 0; k < n; ++k) {
          b << (k ? ", " : "") << "'trace.dat' using 1:" << (2 + n + k) << " with lines title '"
            << meta.channel_names[k] << "'";
        }
      } else {
        b << "set ylabel 'coil current (A)'\nplot ";
        for (std::size_t k = 0; k < coils; ++k) {
          b << (k ? ", " : "") << "'trace.dat' using 1:" << (3 + 2 * n + k) << " with lines title 'coil " << k
            << "'";
        }
      }
      b << "\nunset multiplot\n";
      scripts.push_back({"traces", "Time traces", b.str()});
    }
    for (std::size_t i = 0; i < ws.size(); ++i) {
      const std::string dat = "orbit_" + std::to_string(i) + "_" + sanitize(ws[i].window.label) + ".dat";
      if (!fs::exists(fs::path(plots_dir) / dat)) continue;
      std::ostringstream b;
      std::size_t pairs = 0;
      for (const auto& p : planes) pairs += p.y >= 0 ? 1 : 0;
      b << "set multiplot layout 1," << pairs << " title 'orbits, window " << ws[i].window.label << "'\n";
      b << "set size ratio -1\nunset key\n";
      std::size_t col = 2;
      for (const auto& p : planes) {
        if (p.y < 0) continue;
        b << "set title '" << p.name << "'\nset xlabel 'x (" << unit_label << ")'\nset ylabel 'y ("
          << unit_label << ")'\n";
        b << "plot '" << dat << "' using ($" << col << "*" << scale << "):($" << col + 1 << "*" << scale
          << ") with lines\n";
        col += 2;
      }
      b << "unset multiplot\n";
      scripts.push_back({"orbit_" + std::to_string(i) + "_" + sanitize(ws[i].window.label),
                         "Orbits, window " + ws[i].window.label, b.str()});
    }
    if (bins.size() >= 2) {
      std::ofstream o(plots_dir + "/order_1x.dat");
      o.precision(9);
      o << "# speed_rpm";
      for (const auto& c : meta.channel_names) o << ' ' << c << "_1x";
      o << "\n";
      for (const OrderBin& b : bins) {
        o << b.mean_speed_rpm;
        for (std::size_t k = 0; k < n; ++k) o << ' ' << (b.channels[k].valid ? b.channels[k].amplitude : 0.0);
        o << '\n';
      }
      std::ostringstream b;
      b << "set title '1X (0-pk) against speed'\nset xlabel 'speed (rpm)'\nset ylabel '1X 0-pk ("
        << unit_label << ")'\n";
      if (metres && is_rotor) b << "set arrow from graph 0, first 75 to graph 1, first 75 nohead dt 2\n";
      b << "plot ";
      for (std::size_t k = 0; k < n; ++k) {
        b << (k ? ", " : "") << "'order_1x.dat' using 1:($" << (2 + k) << "*" << scale
          << ") with linespoints title '" << meta.channel_names[k] << "'";
      }
      b << "\n";
      scripts.push_back({"order_1x", "1X against speed", b.str()});
    }
    if (delays.loop.count() > 0) {
      std::ofstream o(plots_dir + "/delay_hist.dat");
      o.precision(9);
      o << "# loop_delay_us count\n";
      const double lo = delays.loop.min_ns() * 1e-3 + ts * 1e6;
      const double hi = delays.loop.max_ns() * 1e-3 + ts * 1e6;
      const int nb = hi > lo ? 60 : 1;
      const double width = hi > lo ? (hi - lo) / nb : 1.0;
      std::vector<std::uint64_t> counts(static_cast<std::size_t>(nb), 0);
      for (const auto& [q, c] : delays.loop.counts()) {
        const double us = static_cast<double>(q) * 1e-2 + ts * 1e6;
        auto bi = static_cast<std::size_t>(std::clamp((us - lo) / width, 0.0, static_cast<double>(nb - 1)));
        counts[bi] += c;
      }
      for (int i = 0; i < nb; ++i)
        o << lo + (i + 0.5) * width << ' ' << counts[static_cast<std::size_t>(i)] << '\n';
      std::ostringstream b;
      b << "set title 'loop delay (uplink + downlink + 1 sample)'\nset xlabel 'delay (us)'\nset ylabel "
           "'steps'\n";
      b << "set style fill solid 0.6\nset boxwidth " << width * 0.9 << "\nunset key\n";
      b << "plot 'delay_hist.dat' using 1:2 with boxes\n";
      scripts.push_back({"delay_hist", "Loop delay histogram", b.str()});
    }
    plots_ok = !term.name.empty();
    if (term.name.empty())
      plots_note = "gnuplot (" + extras.gnuplot + ") not found or without png/svg terminal";
    for (const PlotScript& s : scripts) {
      std::ofstream o(plots_dir + "/" + s.stem + ".gp");
      const bool orbit_plot = s.stem.rfind("orbit", 0) == 0;  // a row of square plots
      o << header(term, s.stem, 1200, orbit_plot ? 600 : 800) << s.body;
      o.close();
      if (term.name.empty()) continue;
      const int rc =
          run_program({extras.gnuplot, s.stem + ".gp"}, plots_dir, plots_dir + "/" + s.stem + ".log");
      if (rc != 0) {
        plots_ok = false;
        plots_note = "gnuplot failed on " + s.stem + ".gp (see plots/" + s.stem + ".log)";
      } else {
        fs::remove(fs::path(plots_dir) / (s.stem + ".log"), ec);
      }
    }
  }
  summary["plots_ok"] = plots_ok;
  summary["plots_terminal"] = term.name;
  if (!plots_note.empty()) summary["plots_note"] = plots_note;
  json jplots = json::array();
  for (const PlotScript& s : scripts)
    jplots.push_back("plots/" + s.stem + (term.extension.empty() ? ".png" : term.extension));
  summary["plots"] = jplots;
  for (const auto& [k, v] : extras.summary_extra.items()) summary[k] = v;

  // ---- files ----
  {
    std::ofstream o(fs::path(out_dir) / "summary.json");
    if (!o) throw ConfigError("run folder " + out_dir + ": cannot write summary.json");
    o << summary.dump(2) << "\n";
  }
  const fs::path resolved = fs::path(out_dir) / "config.resolved.toml";
  if (!meta.config_toml.empty() && !fs::exists(resolved)) {
    std::ofstream o(resolved);
    o << meta.config_toml;
  }

  // ---- report.md ----
  std::ostringstream r;
  const double vs = metres ? 1e6 : 1.0;
  const std::string vu = metres ? "um" : "rad";
  r << "# Run `" << meta.name << "`\n\n";
  r << "| | |\n|---|---|\n";
  r << "| rig / mode | " << meta.rig << " / " << meta.mode << " |\n";
  r << "| duration | " << fmt(summary["duration_s"].get<double>()) << " s at " << fmt(meta.sample_rate_hz)
    << " Hz |\n";
  r << "| ok (all streams complete) | " << (complete ? "yes" : "**no**") << " |\n";
  r << "| stable | " << (stable ? "yes" : "**no**") << " |\n";
  r << "| samples expected / logged / gaps | " << total.expected << " / " << total.logged << " / "
    << total.gaps << " |\n";
  r << "| loop delay configured | " << fmt(meta.configured_delay_s * 1e3) << " ms (" << meta.loop_steps
    << " steps) |\n";
  r << "| loop delay measured p50 / p99 / max | " << fmt(loop_s(0.5) * 1e3) << " / "
    << fmt(loop_s(0.99) * 1e3) << " / " << fmt(summary["delay"]["measured_max_s"].get<double>() * 1e3)
    << " ms (" << delays.loop.count() << " steps) |\n";
  r << "| touchdown events | " << touchdowns << " |\n";
  r << "| speed | " << fmt(speed_min_rpm) << " .. " << fmt(speed_max_rpm) << " rpm |\n";
  r << "| samples from | " << frames.source() << " |\n\n";

  r << "## Standards\n\n";
  r << "- ISO 14839-2 zone (max orbit radius against Cmin = " << fmt(meta.clearance_m * vs) << " " << vu
    << "; A/B 0.3, B/C 0.4, C/D 0.5 Cmin): **" << zone_name(worst) << "**\n";
  if (metres && is_rotor) {
    r << "- API 617 pk-pk limit min(25.4, 25.4 sqrt(12000/N)) um: **" << (api_ok ? "met" : "exceeded")
      << "**\n";
    r << "- 0.075 mm zero-to-peak (ch. 5.1.4): **" << (vib_ok ? "met" : "exceeded") << "**\n";
  } else {
    r << "- API 617 and the 0.075 mm limit apply to rotor displacements only.\n";
  }
  r << "\n## Windows\n\nVibration in " << vu << " (0-pk = max |x| about the bearing centre; 1X = 0-pk of the "
    << "synchronous component, keyphasor-referenced least squares over whole revolutions).\n\n";
  auto table = [&](const std::string& title, const std::vector<std::pair<std::string, std::string>>& cols,
                   double scale_factor) {
    r << "### " << title << "\n\n| window | t (s) |";
    for (std::size_t k = 0; k < n; ++k) {
      for (const auto& c : cols) r << ' ' << meta.channel_names[k] << ' ' << c.second << " |";
    }
    r << "\n|---|---|";
    for (std::size_t k = 0; k < n * cols.size(); ++k) r << "---|";
    r << "\n";
    for (const json& jw : jwindows) {
      r << "| " << jw["label"].get<std::string>() << " | " << fmt(jw["t0_s"].get<double>()) << " - "
        << fmt(jw["t1_s"].get<double>()) << " |";
      for (std::size_t k = 0; k < n; ++k) {
        for (const auto& c : cols) {
          r << ' ' << fmt(jw["channels"][meta.channel_names[k]][c.first].get<double>() * scale_factor)
            << " |";
        }
      }
      r << "\n";
    }
    r << "\n";
  };
  table("Vibration (" + vu + ")", {{"vib_0pk_m", "0-pk"}, {"vib_pkpk_m", "pk-pk"}, {"vib_1x_m", "1X"}}, vs);
  table("Control voltage (V)", {{"ctl_pkpk_V", "pk-pk"}, {"ctl_1x_V", "1X"}}, 1.0);
  table(std::string("AMB force 1X (") + (is_rotor ? "N" : "N m") + ")", {{"force_1x_N", "1X"}}, 1.0);
  r << "### Orbits and verdicts per window\n\n| window | speed (rpm) | revolutions | max radius (" << vu
    << ") | radius / Cmin | ISO 14839-2 | API 617 |";
  for (const auto& p : planes) {
    if (p.y >= 0) r << ' ' << p.name << " major / minor (" << vu << ") |";
  }
  r << "\n|---|---|---|---|---|---|---|";
  for (const auto& p : planes) {
    if (p.y >= 0) r << "---|";
  }
  r << "\n";
  for (const json& jw : jwindows) {
    r << "| " << jw["label"].get<std::string>() << " | " << fmt(jw["speed_mean_rpm"].get<double>()) << " | "
      << fmt(jw["revolutions"].get<double>()) << " | " << fmt(jw["max_radius_m"].get<double>() * vs) << " | "
      << fmt(jw["radius_over_cmin"].get<double>(), 3) << " | " << jw["iso14839_2_zone"].get<std::string>()
      << " | " << (metres && is_rotor ? (jw["api617_ok"].get<bool>() ? "ok" : "exceeded") : "n/a") << " |";
    for (const auto& p : planes) {
      if (p.y < 0) continue;
      const json& o = jw["orbits"][p.name];
      r << ' ' << fmt(o["major_m"].get<double>() * vs) << " / " << fmt(o["minor_m"].get<double>() * vs)
        << " |";
    }
    r << "\n";
  }
  r << "\n## Streams\n\n| stream | expected | logged | gaps | duplicates |\n|---|---|---|---|---|\n";
  for (const auto& [name, j] : streams.items()) {
    if (!j.contains("expected")) {
      r << "| " << name << " | | " << j["logged"] << " | | |\n";
    } else {
      r << "| " << name << " | " << j["expected"] << " | " << j["logged"] << " | " << j["gaps"] << " | "
        << j["duplicates"] << " |\n";
    }
  }
  r << "\n## Events\n\n";
  if (events.empty()) {
    r << "None.\n";
  } else {
    r << "| t (s) | kind | value | text |\n|---|---|---|---|\n";
    constexpr std::size_t kMaxEventsInReport = 100;
    for (std::size_t i = 0; i < events.size() && i < kMaxEventsInReport; ++i) {
      const EventRecord& e = events[i];
      r << "| " << fmt(e.time_s, 6) << " | " << e.kind_view() << " | " << fmt(e.value) << " | "
        << e.text_view() << " |\n";
    }
    if (events.size() > kMaxEventsInReport)
      r << "\n(" << events.size() - kMaxEventsInReport << " more in summary.json)\n";
  }
  r << "\n## Plots\n\n";
  if (!plots_ok)
    r << "Plots were not rendered: " << (plots_note.empty() ? "disabled" : plots_note)
      << ". The gnuplot scripts and data are in plots/.\n\n";
  for (std::size_t i = 0; i < scripts.size(); ++i) {
    r << "![" << scripts[i].title << "](" << jplots[i].get<std::string>() << ")\n\n";
  }
  {
    std::ofstream o(fs::path(out_dir) / "report.md");
    if (!o) throw ConfigError("run folder " + out_dir + ": cannot write report.md");
    o << r.str();
  }
  return summary;
}

}  // namespace amb::monitor
