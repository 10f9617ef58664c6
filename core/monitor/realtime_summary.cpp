// The timing truth of a realtime run (definitions in realtime_summary.hpp).
#include "core/monitor/realtime_summary.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <span>

namespace amb::monitor {
namespace {

using nlohmann::json;

constexpr std::uint64_t kNone = UINT64_MAX;  // amb::dds::kNoCommand, without the DDS dependency

json age_json(const IntegerHistogram& h) {
  if (h.count() == 0) return nullptr;
  json j = {{"steps", h.count()},
            {"p50", h.percentile(0.5)},
            {"p99", h.percentile(0.99)},
            {"p999", h.percentile(0.999)},
            {"max", h.max()}};
  json hist = json::object();
  for (const auto& [age, n] : h.counts()) hist[std::to_string(age)] = n;
  j["histogram"] = hist;
  return j;
}

/// The wake lateness of the rig's steps, in at most `max_buckets` buckets of whole steps.
class WakeTrace {
 public:
  WakeTrace(std::uint64_t steps, std::size_t max_buckets) {
    const std::uint64_t buckets = std::max<std::size_t>(max_buckets, 1);
    per_bucket_ = std::max<std::uint64_t>(1, (steps + buckets - 1) / buckets);
  }
  void add(double t_s, std::int64_t late_ns) {
    if (n_ == 0) cur_ = {t_s, 0.0, 0.0};
    const double s = static_cast<double>(late_ns) * 1e-9;
    sum_ += s;
    cur_.max_s = n_ == 0 ? s : std::max(cur_.max_s, s);
    if (++n_ == per_bucket_) finish();
  }
  std::vector<WakeBucket> result() {
    if (n_ > 0) finish();
    return std::move(out_);
  }

 private:
  void finish() {
    cur_.mean_s = sum_ / static_cast<double>(n_);
    out_.push_back(cur_);
    n_ = 0;
    sum_ = 0.0;
  }
  std::uint64_t per_bucket_ = 1;
  std::uint64_t n_ = 0;
  double sum_ = 0.0;
  WakeBucket cur_;
  std::vector<WakeBucket> out_;
};

std::string percent(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g %%", fraction * 100.0);
  return buf;
}

}  // namespace

std::int64_t IntegerHistogram::percentile(double p) const {
  if (n_ == 0) return 0;
  const auto rank =
      std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(n_))));
  std::uint64_t cum = 0;
  for (const auto& [v, c] : counts_) {
    cum += c;
    if (cum >= rank) return v;
  }
  return counts_.rbegin()->first;
}

json loop_timing_json(const LoopTimingRecord& t) {
  if (t.iterations == 0) return nullptr;
  return {{"iterations", t.iterations},
          {"behind_schedule", t.behind_schedule},
          {"behind_schedule_fraction",
           static_cast<double>(t.behind_schedule) / static_cast<double>(t.iterations)},
          {"wake_p50_s", t.wake_p50_s},
          {"wake_p99_s", t.wake_p99_s},
          {"wake_p999_s", t.wake_p999_s},
          {"wake_max_s", t.wake_max_s},
          {"cost_p50_s", t.cost_p50_s},
          {"cost_p99_s", t.cost_p99_s},
          {"cost_p999_s", t.cost_p999_s},
          {"cost_max_s", t.cost_max_s}};
}

RealtimeSummary summarize_realtime(const SampleLogReader& reader, const LogMetadata& meta,
                                   const RealtimeInputs& in) {
  RealtimeSummary out;
  const std::int64_t loop = meta.loop_steps;
  const std::int64_t cable = meta.cable_loop_steps >= 0 ? meta.cable_loop_steps : meta.loop_steps;

  // ---- the rig's truth, step by step ----
  const std::uint64_t n = reader.count(Stream::kTruth);
  const bool has_timing = reader.has_member(Stream::kTruth, "applied_apply_step");
  std::uint64_t counted = 0, on_time = 0;
  WakeTrace wake(n, in.max_wake_buckets);
  if (has_timing) {
    reader.for_each_truth_timing(in.read_block_records, [&](const TruthTiming& r) {
      const auto k = static_cast<std::int64_t>(r.step);
      if (r.applied_from_step != kNone) out.applied_age.add(k - static_cast<std::int64_t>(r.applied_from_step));
      if (r.newest_from_step != kNone) out.arrival_age.add(k - static_cast<std::int64_t>(r.newest_from_step));
      if (k >= loop) {
        ++counted;
        if (r.applied_apply_step == r.step) ++on_time;
      }
      wake.add(r.time_s, r.wake_late_ns);
    });
    out.wake = wake.result();
  }

  // ---- the last status of each process: the whole run's figures ----
  RigStatusRecord rig;
  ControllerStatusRecord shore;
  LinkStatsRecord link;
  const bool has_rig = reader.count(Stream::kRigStatus) > 0;
  if (has_rig) rig = reader.rig_status().back();
  if (reader.count(Stream::kControllerStatus) > 0) shore = reader.controller_status().back();
  if (reader.count(Stream::kLinkStats) > 0) link = reader.link_stats().back();

  json& j = out.section;
  j["processes"] = {{"rig", loop_timing_json(rig.timing)},
                    {"shore", loop_timing_json(shore.timing)},
                    {"link", loop_timing_json(link.timing)}};
  j["steps"] = n;
  j["applied_age_steps"] = age_json(out.applied_age);
  j["arrival_age_steps"] = age_json(out.arrival_age);
  const double on_time_fraction = counted ? static_cast<double>(on_time) / static_cast<double>(counted) : 0.0;
  j["on_time"] = {{"counted_from_step", loop},
                  {"steps", counted},
                  {"on_time_steps", on_time},
                  {"missing_steps", counted - on_time},
                  {"fraction", on_time_fraction}};
  j["rig"] = has_rig ? json{{"late_commands", rig.late_commands},
                            {"missing_commands", rig.missing_commands},
                            {"forecast_steps", rig.forecast_steps},
                            {"rejected_commands", rig.rejected_commands},
                            {"on_time_steps", rig.on_time_steps}}
                     : json(nullptr);
  j["shore"] = reader.count(Stream::kControllerStatus) > 0
                   ? json{{"measured_loop_delay_steps", shore.measured_loop_delay_steps},
                          {"delay_departures", shore.delay_departures}}
                   : json(nullptr);
  j["loop_steps"] = loop;
  j["cable_loop_steps"] = cable;
  j["jitter_budget_steps"] = meta.jitter_budget_steps;
  if (out.arrival_age.count() > 0)
    out.needed_jitter_budget_steps = std::max<std::int64_t>(0, out.arrival_age.percentile(0.999) - cable + 1);
  j["needed_jitter_budget_steps"] =
      out.needed_jitter_budget_steps ? json(*out.needed_jitter_budget_steps) : json(nullptr);
  j["lost_log_batches"] = in.lost_log_batches ? json(*in.lost_log_batches) : json(nullptr);

  // ---- the verdict ----
  std::vector<std::string>& why = out.reasons;
  if (!has_timing && rig.timing.iterations == 0) {
    why.push_back("the log holds no timing data (written before timing truth)");
  } else {
    if (rig.timing.iterations == 0) {
      why.push_back("the rig reported no loop timing: steps behind schedule unknown");
    } else {
      const double behind =
          static_cast<double>(rig.timing.behind_schedule) / static_cast<double>(rig.timing.iterations);
      if (behind > kMaxBehindScheduleFraction)
        why.push_back("rig steps behind schedule " + percent(behind) + " > " +
                      percent(kMaxBehindScheduleFraction) + " (" +
                      std::to_string(rig.timing.behind_schedule) + " of " +
                      std::to_string(rig.timing.iterations) + ")");
    }
    if (on_time_fraction < kMinOnTimeFraction)
      why.push_back("steps on time " + percent(on_time_fraction) + " < " + percent(kMinOnTimeFraction) +
                    " (" + std::to_string(on_time) + " of " + std::to_string(counted) + ")");
    if (in.lost_log_batches && *in.lost_log_batches > 0)
      why.push_back(std::to_string(*in.lost_log_batches) + " log batches lost");
    else if (in.truth.gaps > 0 || in.truth.missing > 0)
      why.push_back("the truth stream has " + std::to_string(in.truth.missing) + " missing steps in " +
                    std::to_string(in.truth.gaps) + " gaps (log batches lost)");
    out.sustained = why.empty();
  }
  j["sustained"] = out.sustained ? json(*out.sustained) : json(nullptr);
  j["reasons"] = why;
  j["criteria"] = {{"max_behind_schedule_fraction", kMaxBehindScheduleFraction},
                   {"min_on_time_fraction", kMinOnTimeFraction},
                   {"log_batches_lost", 0}};
  return out;
}

}  // namespace amb::monitor
