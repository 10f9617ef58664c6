#pragma once
// The timing truth of a realtime run: summary.json's `realtime` section (its keys in run_folder.hpp),
// from the rig's truth stream and the last status record of each process. Part of summarize_run; the
// report (run_report.cpp) and the plots (run_plots.cpp) take what this computes.
//
// Definitions, with k the step of a truth record and L the design loop delay (meta.loop_steps):
//   applied age  = k - applied_from_step: the age in samples of the command the rig held over step k
//                  (steps with no command yet left out). With the playout buffer it is L at every step
//                  whose command was on time.
//   arrival age  = k - newest_from_step: the age of the newest command received, what taking commands as
//                  they come would give (the cable plus the transport's jitter).
//   on time      = applied_apply_step == k, counted over the steps k >= L (before L no command can be
//                  due); missing steps = the counted steps not on time (the rig held an older command).
//   needed jitter budget = max(0, p99.9 arrival age - cable-only loop + 1), in samples.
//   sustained    = the rig's steps behind schedule at most kMaxBehindScheduleFraction of its iterations,
//                  at least kMinOnTimeFraction of the counted steps on time, and no log batch lost.
// Percentiles are nearest-rank over whole samples.
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/monitor/records.hpp"
#include "core/monitor/sample_log.hpp"

namespace amb::monitor {

inline constexpr double kMaxBehindScheduleFraction = 0.001;
inline constexpr double kMinOnTimeFraction = 0.99;

/// Integer values and their counts: exact nearest-rank percentiles, memory by distinct values. Holds the
/// ages in samples here and DelayDistribution's delays (run_summary.hpp).
class IntegerHistogram {
 public:
  void add(std::int64_t v) {
    ++counts_[v];
    ++n_;
  }
  std::uint64_t count() const { return n_; }
  /// Nearest-rank percentile (p in (0, 1]); 0 if empty.
  std::int64_t percentile(double p) const;
  std::int64_t max() const { return n_ ? counts_.rbegin()->first : 0; }
  std::int64_t min() const { return n_ ? counts_.begin()->first : 0; }
  const std::map<std::int64_t, std::uint64_t>& counts() const { return counts_; }

 private:
  std::map<std::int64_t, std::uint64_t> counts_;
  std::uint64_t n_ = 0;
};

/// The rig's wake lateness over time, as the mean and the maximum per bucket of steps.
struct WakeBucket {
  double t_s = 0.0;  // time of the bucket's first step
  double mean_s = 0.0;
  double max_s = 0.0;
};

/// What the log says about the run besides itself, for the verdict.
struct RealtimeInputs {
  std::size_t read_block_records = 65536;
  std::size_t max_wake_buckets = 2000;
  /// Log batches the monitor counted as lost (all producers); absent: not known (a replay), then only
  /// the truth stream's gaps tell.
  std::optional<std::uint64_t> lost_log_batches;
  /// Completeness of the truth stream (summarize_run has it already).
  Completeness truth;
};

struct RealtimeSummary {
  nlohmann::json section;  // summary.json's `realtime`
  IntegerHistogram applied_age;
  IntegerHistogram arrival_age;
  std::vector<WakeBucket> wake;
  /// Did the host sustain the sample rate? Empty when the log holds no timing data (a log written
  /// before timing truth): then nothing is claimed either way.
  std::optional<bool> sustained;
  std::vector<std::string> reasons;  // why not sustained (or why unknown)
  std::optional<std::int64_t> needed_jitter_budget_steps;
};

/// Reads the truth stream once more and the status streams' last records. Call for realtime logs only.
RealtimeSummary summarize_realtime(const SampleLogReader& reader, const LogMetadata& meta,
                                   const RealtimeInputs& in);

/// The JSON of one process's loop timing (iterations, behind_schedule, behind_schedule_fraction, wake_*
/// and cost_* quantiles in s); null when the process reported no iteration.
nlohmann::json loop_timing_json(const LoopTimingRecord& t);

}  // namespace amb::monitor
