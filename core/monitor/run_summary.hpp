#pragma once
// The run folder's numbers: one pass over a sample log gives every key of summary.json but the plots'
// (the definitions are in run_folder.hpp). Part of write_run_folder; run_plots.hpp and run_report.hpp
// take what this computes.
#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/monitor/landing_summary.hpp"
#include "core/monitor/metrics.hpp"
#include "core/monitor/realtime_summary.hpp"
#include "core/monitor/safety_summary.hpp"
#include "core/monitor/records.hpp"
#include "core/monitor/run_folder.hpp"
#include "core/monitor/sample_log.hpp"
#include "core/monitor/standards.hpp"

namespace amb::monitor {

/// One step of the run as the metrics see it (from the truth stream, or from sensor + command streams).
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

/// The run as its log describes it, completed where the log is silent.
struct RunDescription {
  LogMetadata meta;          // channel_names: from the metadata, else CH0.. from the first record; at
                             // most kMaxChannels
  std::size_t channels = 0;  // = meta.channel_names.size()
  bool metres = true;        // displacements in m (false: rad, the beam)
  bool is_rotor = true;
  std::vector<BearingPlane> planes;
  double sample_period_s = 0.0;
  double t_end_s = 0.0;              // end of the run (the default window's end)
  std::vector<PhaseWindow> windows;  // the log's, else one window "all" over the whole run
  std::uint64_t frames = 0;          // samples in the stream the frames come from
};

/// Reads what describes the run from `reader` (opened on `log_h5`). Throws amb::ConfigError naming the
/// log when its sample rate is not > 0.
RunDescription describe_run(const SampleLogReader& reader, const std::string& log_h5);

/// Distinct values (quantized to 10 ns) and their counts: exact percentiles with bounded memory.
class DelayDistribution {
 public:
  void add(std::int64_t ns);
  std::uint64_t count() const { return tens_of_ns_.count(); }
  /// Nearest-rank percentile in ns (p in (0, 1]); 0 if empty.
  double percentile_ns(double p) const { return static_cast<double>(tens_of_ns_.percentile(p)) * 10.0; }
  double max_ns() const { return static_cast<double>(tens_of_ns_.max()) * 10.0; }
  double min_ns() const { return static_cast<double>(tens_of_ns_.min()) * 10.0; }
  /// Value in units of 10 ns -> count.
  const std::map<std::int64_t, std::uint64_t>& counts() const { return tens_of_ns_.counts(); }

 private:
  IntegerHistogram tens_of_ns_;
};

/// What the pass over the log found: summary.json without the plots' keys and RunExtras::summary_extra,
/// and the values the plots and the report take from it.
struct RunSummary {
  nlohmann::json summary;
  nlohmann::json windows;  // = summary["windows"]
  nlohmann::json streams;  // = summary["streams"]
  std::vector<EventRecord> events;
  std::vector<OrderBin> order_bins;
  DelayDistribution loop_delay;  // uplink + downlink per step, without the computation sample
  double sample_period_s = 0.0;
  Completeness total;  // over the judged streams
  bool complete = false;
  bool stable = false;
  std::uint64_t touchdowns = 0;
  Zone worst_zone = Zone::kA;
  bool api617_ok = true;
  bool vib_0pk_ok = true;
  double speed_min_rpm = 0.0;
  double speed_max_rpm = 0.0;
  std::string sample_source;
  std::optional<RealtimeSummary> realtime;  // realtime runs only
  std::optional<SafetySummary> safety;      // logs with the rig's modes (safety_summary.hpp)
  std::optional<LandingSummary> landing;    // logs with a landing (landing_summary.hpp)
  bool ok = false;                          // complete, and in realtime the rate sustained (when known)
  std::vector<std::string> not_ok_reasons;

  /// Loop delay percentile in s with the computation sample; 0 when no step has both directions.
  double loop_delay_s(double p) const;
  /// Largest loop delay in s with the computation sample; 0 when no step has both directions.
  double loop_delay_max_s() const;
};

/// Sees each frame of the pass, in order (the plots' data files are written so).
using FrameObserver = std::function<void(const Frame&)>;

/// Reads the whole log once, in blocks of extras.read_block_records, and computes the summary.
RunSummary summarize_run(const SampleLogReader& reader, const RunDescription& run, const RunExtras& extras,
                         const FrameObserver& on_frame = {});

/// `v` with printf's %.*g (the report's number format).
std::string format_g(double v, int precision = 4);

}  // namespace amb::monitor
