#pragma once
// The monitor's 1 Hz status line: a streaming accumulator fed per sample, and a pure formatter.
//
//   amb::monitor::LiveMetrics live(meta.channel_names, meta.clearance_m);   // configure (allocates)
//   live.add(time_s, displacement, speed_rad_s, link_delay_s);             // per sample, no allocation
//   if (time to print) spdlog::info("{}", format_status_line(live.snapshot(now_s), names)),
//   live.reset_interval();
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "core/monitor/metrics.hpp"
#include "core/monitor/standards.hpp"
#include "core/util/channels.hpp"

namespace amb::monitor {

/// What the status line shows, over the interval since the last reset_interval().
struct StatusSnapshot {
  double time_s = 0.0;     // simulated time of the last sample
  double speed_rpm = 0.0;  // of the last sample
  std::size_t channel_count = 0;
  std::array<double, amb::kMaxChannels> vib_0pk{};   // max |x| per channel over the interval
  std::array<double, amb::kMaxChannels> vib_pkpk{};  // pk-pk per channel over the interval
  bool has_zone = false;                             // false when Cmin is unknown
  Zone zone = Zone::kA;                              // ISO 14839-2 zone of the interval's max radius
  double link_delay_last_s = 0.0;
  double link_delay_max_s = 0.0;
  double samples_per_s = 0.0;  // samples in the interval / wall (or simulated) seconds elapsed
  std::size_t samples = 0;
  bool nan_seen = false;
};

/// Per-sample accumulator of the status line. add() is REAL-TIME SAFE (no allocation, no throw).
class LiveMetrics {
 public:
  LiveMetrics(std::vector<std::string> channel_names, double clearance_m);

  /// One sample: displacement of every channel (channel_names.size() values, m or rad), speed, and the
  /// link delay this sample experienced (NaN if unknown).
  void add(double time_s, const double* displacement, double speed_rad_s, double link_delay_s) noexcept;
  /// The interval so far; `elapsed_s` is the interval's length in the clock that paces the line
  /// (samples_per_s = samples / elapsed_s).
  StatusSnapshot snapshot(double elapsed_s) const noexcept;
  /// Starts a new interval. REAL-TIME SAFE.
  void reset_interval() noexcept;

 private:
  std::vector<std::string> names_;
  std::vector<BearingPlane> planes_;
  double cmin_;
  std::array<ChannelAccumulator, amb::kMaxChannels> channels_{};
  double max_radius_ = 0.0;  // max radius over the interval
  double time_s_ = 0.0;
  double speed_rad_s_ = 0.0;
  double delay_last_s_ = 0.0;
  double delay_max_s_ = 0.0;
  std::size_t samples_ = 0;
  bool nan_ = false;
};

/// "t 12.0 s | 6000 rpm | 0-pk um NDEX 12.3 NDEY 11.9 DEX 8.1 DEY 7.7 | ISO B | link 0.667 ms (max 0.700)
/// | 12000 samples/s". Vibration in um when `displacement_unit` is "m", in mrad when "rad".
std::string format_status_line(const StatusSnapshot& s, const std::vector<std::string>& channel_names,
                               const std::string& displacement_unit = "m");

}  // namespace amb::monitor
