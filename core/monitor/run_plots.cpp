// The run folder's plots (see run_plots.hpp).
#include "core/monitor/run_plots.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "core/util/subprocess.hpp"

namespace amb::monitor {
namespace {

namespace fs = std::filesystem;

/// Runs argv[0] (searched on PATH) in `cwd` with stdout and stderr to `log_path`; returns its exit status,
/// or -1 if it could not be started or did not exit normally.
int run_program(const std::vector<std::string>& argv, const std::string& cwd, const std::string& log_path) {
  SpawnOptions o;
  o.output_file = log_path;
  o.working_directory = cwd;
  o.search_path = true;
  try {
    return exit_code(Subprocess::spawn(argv, o).wait());
  } catch (const std::runtime_error&) {
    return -1;
  }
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

std::string orbit_stem(std::size_t i, const PhaseWindow& w) {
  return "orbit_" + std::to_string(i) + "_" + sanitize_label(w.label);
}

}  // namespace

// ---- decimated time traces -------------------------------------------------------------------------------

/// Writes plots/trace.dat: every sample when the run is short, else per bucket of `bucket` samples two
/// rows, the minimum and the maximum of each column, so that the envelope of a dense signal survives.
/// Columns: t, displacement per channel, control voltage per channel, speed (rpm), coil currents.
class PlotData::TraceWriter {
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

std::string sanitize_label(const std::string& label) {
  std::string out;
  for (char c : label) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return out.empty() ? "window" : out;
}

// ---- the data files of the pass
// ----------------------------------------------------------------------------

PlotData::PlotData(const std::string& plots_dir, const RunDescription& run, const RunExtras& extras)
    : run_(run) {
  // Two rows per bucket (min, max), at most max_trace_points rows in all.
  const std::uint64_t half_points = std::max<std::size_t>(extras.max_trace_points / 2, 1);
  const std::uint64_t bucket =
      run.frames <= extras.max_trace_points ? 1 : (run.frames + half_points - 1) / half_points;
  trace_ = std::make_unique<TraceWriter>(plots_dir + "/trace.dat", run.meta.channel_names, bucket);
  const bool any_pair =
      std::any_of(run.planes.begin(), run.planes.end(), [](const auto& p) { return p.y >= 0; });
  if (!any_pair) return;
  orbits_.resize(run.windows.size());
  for (std::size_t i = 0; i < run.windows.size(); ++i) {
    const PhaseWindow& w = run.windows[i];
    Orbit& o = orbits_[i];
    o.t0_s = w.t0_s;
    o.t1_s = w.t1_s;
    o.from_s = std::max(w.t0_s, std::min(w.t1_s, run.t_end_s) - extras.orbit_span_s);
    o.out.open(plots_dir + "/" + orbit_stem(i, w) + ".dat");
    o.out << "# t_s";
    for (const auto& p : run.planes) {
      if (p.y >= 0) o.out << ' ' << p.name << "_x " << p.name << "_y";
    }
    o.out << "  (" << run.meta.displacement_unit << ")\n";
    o.out.precision(9);
  }
}

PlotData::~PlotData() = default;

void PlotData::add(const Frame& f) {
  for (Orbit& o : orbits_) {
    if (f.t < o.t0_s || f.t >= o.t1_s || f.t < o.from_s) continue;
    o.out << f.t;
    for (const BearingPlane& d : run_.planes) {
      if (d.y >= 0)
        o.out << ' ' << f.disp[static_cast<std::size_t>(d.x)] << ' ' << f.disp[static_cast<std::size_t>(d.y)];
    }
    o.out << '\n';
  }
  trace_->add(f, std::abs(f.speed) * kRadPerSecondToRpm);
}

void PlotData::close() {
  trace_->close();
  for (Orbit& o : orbits_) o.out.close();
}

std::size_t PlotData::coils() const { return static_cast<std::size_t>(trace_->coils()); }

// ---- the scripts
// -------------------------------------------------------------------------------------------

Plots make_plots(const std::string& plots_dir, const RunDescription& run, const RunSummary& rs,
                 std::size_t coils, const RunExtras& extras) {
  const LogMetadata& meta = run.meta;
  const std::size_t n = run.channels;
  const bool metres = run.metres;
  const bool is_rotor = run.is_rotor;
  const double ts = run.sample_period_s;
  std::vector<PlotScript> scripts;
  const Terminal term = detect_terminal(extras.gnuplot, plots_dir);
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
  for (std::size_t i = 0; i < run.windows.size(); ++i) {
    const std::string dat = orbit_stem(i, run.windows[i]) + ".dat";
    if (!fs::exists(fs::path(plots_dir) / dat)) continue;
    std::ostringstream b;
    std::size_t pairs = 0;
    for (const auto& p : run.planes) pairs += p.y >= 0 ? 1 : 0;
    b << "set multiplot layout 1," << pairs << " title 'orbits, window " << run.windows[i].label << "'\n";
    b << "set size ratio -1\nunset key\n";
    std::size_t col = 2;
    for (const auto& p : run.planes) {
      if (p.y < 0) continue;
      b << "set title '" << p.name << "'\nset xlabel 'x (" << unit_label << ")'\nset ylabel 'y ("
        << unit_label << ")'\n";
      b << "plot '" << dat << "' using ($" << col << "*" << scale << "):($" << col + 1 << "*" << scale
        << ") with lines\n";
      col += 2;
    }
    b << "unset multiplot\n";
    scripts.push_back({orbit_stem(i, run.windows[i]), "Orbits, window " + run.windows[i].label, b.str()});
  }
  if (rs.order_bins.size() >= 2) {
    std::ofstream o(plots_dir + "/order_1x.dat");
    o.precision(9);
    o << "# speed_rpm";
    for (const auto& c : meta.channel_names) o << ' ' << c << "_1x";
    o << "\n";
    for (const OrderBin& b : rs.order_bins) {
      o << b.mean_speed_rpm;
      for (std::size_t k = 0; k < n; ++k) o << ' ' << (b.channels[k].valid ? b.channels[k].amplitude : 0.0);
      o << '\n';
    }
    std::ostringstream b;
    b << "set title '1X (0-pk) against speed'\nset xlabel 'speed (rpm)'\nset ylabel '1X 0-pk (" << unit_label
      << ")'\n";
    if (metres && is_rotor) b << "set arrow from graph 0, first 75 to graph 1, first 75 nohead dt 2\n";
    b << "plot ";
    for (std::size_t k = 0; k < n; ++k) {
      b << (k ? ", " : "") << "'order_1x.dat' using 1:($" << (2 + k) << "*" << scale
        << ") with linespoints title '" << meta.channel_names[k] << "'";
    }
    b << "\n";
    scripts.push_back({"order_1x", "1X against speed", b.str()});
  }
  if (rs.loop_delay.count() > 0) {
    std::ofstream o(plots_dir + "/delay_hist.dat");
    o.precision(9);
    o << "# loop_delay_us count\n";
    const double lo = rs.loop_delay.min_ns() * 1e-3 + ts * 1e6;
    const double hi = rs.loop_delay.max_ns() * 1e-3 + ts * 1e6;
    const int nb = hi > lo ? 60 : 1;
    const double width = hi > lo ? (hi - lo) / nb : 1.0;
    std::vector<std::uint64_t> counts(static_cast<std::size_t>(nb), 0);
    for (const auto& [q, c] : rs.loop_delay.counts()) {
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
  if (rs.realtime && (rs.realtime->applied_age.count() > 0 || rs.realtime->arrival_age.count() > 0)) {
    // Both histograms over one axis of ages: what the rig applied against what arrived newest.
    const RealtimeSummary& rt = *rs.realtime;
    std::map<std::int64_t, std::pair<std::uint64_t, std::uint64_t>> rows;
    for (const auto& [age, c] : rt.applied_age.counts()) rows[age].first = c;
    for (const auto& [age, c] : rt.arrival_age.counts()) rows[age].second = c;
    std::ofstream o(plots_dir + "/command_age.dat");
    o << "# age_samples applied_steps arrival_steps\n";
    for (const auto& [age, c] : rows) o << age << ' ' << c.first << ' ' << c.second << '\n';
    std::ostringstream b;
    b << "set title 'age of the command at the rig (design loop delay " << meta.loop_steps << ")'\n";
    b << "set xlabel 'age (samples)'\nset ylabel 'steps'\nset logscale y\nset yrange [0.5:*]\n";
    b << "set style fill solid 0.5\nset boxwidth 0.4\n";
    b << "plot 'command_age.dat' using ($1-0.2):($2>0?$2:1/0) with boxes title 'applied', "
         "'command_age.dat' using ($1+0.2):($3>0?$3:1/0) with boxes title 'newest arrived'\n";
    scripts.push_back({"command_age", "Command age at the rig", b.str()});
  }
  if (rs.realtime && !rs.realtime->wake.empty()) {
    std::ofstream o(plots_dir + "/wake_late.dat");
    o.precision(9);
    o << "# t_s mean_us max_us  (per bucket of steps)\n";
    for (const WakeBucket& w : rs.realtime->wake)
      o << w.t_s << ' ' << w.mean_s * 1e6 << ' ' << w.max_s * 1e6 << '\n';
    std::ostringstream b;
    b << "set title 'rig: how late each step began against its deadline'\n";
    b << "set xlabel 't (s)'\nset ylabel 'wake lateness (us)'\nset yrange [0:*]\n";
    b << "set arrow from graph 0, first " << ts * 1e6 << " to graph 1, first " << ts * 1e6
      << " nohead dt 2\n";  // one period: beyond it a step is behind schedule
    b << "plot 'wake_late.dat' using 1:3 with lines title 'max', 'wake_late.dat' using 1:2 with lines title "
         "'mean'\n";
    scripts.push_back({"wake_late", "Rig wake lateness", b.str()});
  }
  Plots out;
  out.terminal = term.name;
  out.ok = !term.name.empty();
  if (term.name.empty()) out.note = "gnuplot (" + extras.gnuplot + ") not found or without png/svg terminal";
  for (const PlotScript& s : scripts) {
    std::ofstream o(plots_dir + "/" + s.stem + ".gp");
    const bool orbit_plot = s.stem.rfind("orbit", 0) == 0;  // a row of square plots
    o << header(term, s.stem, 1200, orbit_plot ? 600 : 800) << s.body;
    o.close();
    if (term.name.empty()) continue;
    const int rc =
        run_program({extras.gnuplot, s.stem + ".gp"}, plots_dir, plots_dir + "/" + s.stem + ".log");
    if (rc != 0) {
      out.ok = false;
      out.note = "gnuplot failed on " + s.stem + ".gp (see plots/" + s.stem + ".log)";
    } else {
      std::error_code ec;
      fs::remove(fs::path(plots_dir) / (s.stem + ".log"), ec);
    }
  }
  for (const PlotScript& s : scripts)
    out.files.push_back("plots/" + s.stem + (term.extension.empty() ? ".png" : term.extension));
  out.scripts = std::move(scripts);
  return out;
}

}  // namespace amb::monitor
