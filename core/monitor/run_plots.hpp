#pragma once
// The run folder's plots: the data files written during the pass over the samples (trace.dat, the
// orbits), then order_1x.dat, delay_hist.dat, in realtime command_age.dat and wake_late.dat, and one
// gnuplot script per plot, rendered when gnuplot is
// found (run_folder.hpp: plots_ok, plots_terminal, plots, plots_note). Part of write_run_folder.
#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "core/monitor/run_summary.hpp"

namespace amb::monitor {

/// Writes plots/trace.dat and plots/orbit_<i>_<window>.dat from the frames of the pass, in order.
/// Time traces longer than RunExtras::max_trace_points are cut into buckets written as a min row and a
/// max row each; an orbit file holds each window's last RunExtras::orbit_span_s, one per window when the
/// rig has a plane with both axes.
class PlotData {
 public:
  PlotData(const std::string& plots_dir, const RunDescription& run, const RunExtras& extras);
  PlotData(const PlotData&) = delete;
  PlotData& operator=(const PlotData&) = delete;
  ~PlotData();

  void add(const Frame& f);
  /// Writes the last bucket and closes the files.
  void close();
  /// Coil currents in trace.dat (from the first frame).
  std::size_t coils() const;

 private:
  class TraceWriter;
  struct Orbit {
    std::ofstream out;
    double t0_s, t1_s, from_s;
  };
  const RunDescription& run_;
  std::unique_ptr<TraceWriter> trace_;
  std::vector<Orbit> orbits_;
};

/// One plot: the script text is written to plots/<stem>.gp (output set to <stem><ext>).
struct PlotScript {
  std::string stem;
  std::string title;
  std::string body;  // gnuplot commands after `set terminal` / `set output`
};

struct Plots {
  std::vector<PlotScript> scripts;
  bool ok = false;                 // every plot rendered
  std::string note;                // why not, when !ok and plots were asked for
  std::string terminal;            // gnuplot terminal used; empty: none found
  std::vector<std::string> files;  // "plots/<stem><ext>", one per script
};

/// Writes the remaining data files and the scripts to `plots_dir` and runs extras.gnuplot on each.
/// `coils`: PlotData::coils().
Plots make_plots(const std::string& plots_dir, const RunDescription& run, const RunSummary& summary,
                 std::size_t coils, const RunExtras& extras);

/// The file name part of a window label: letters, digits, '_' and '-' kept, everything else '_'.
std::string sanitize_label(const std::string& label);

}  // namespace amb::monitor
