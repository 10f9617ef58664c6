#pragma once
// Vibration standards the monitor applies (dissertation ch. 5.1.4).
//
//   ISO 14839-2 (AMB rotor vibration): zones of the displacement relative to the minimum touchdown
//     clearance Cmin: A below 0.3 Cmin, B in [0.3, 0.4) Cmin, C in [0.4, 0.5) Cmin, D from 0.5 Cmin. The
//     displacement compared is the orbit's maximum radius sqrt(x^2 + y^2) about the bearing centre (for a
//     channel without partner, e.g. the beam's THETA, |x|): the measure that uses up the clearance.
//   ISO 14839-3 (stability margin): zones of the peak sensitivity |S|max: A below 9.5 dB (3), B in
//     [9.5, 12) dB (4), C in [12, 14) dB (5), D from 14 dB.
//   API 617: peak-to-peak limit A = min(25.4, 25.4 sqrt(12000 / N_rpm)) um (N_rpm <= 1: 25.4 um),
//     compared with each channel's pk-pk at the highest speed seen over the interval (strictest limit).
//   The 0.075 mm zero-to-peak limit (API / ISO for similar turbomachinery, ch. 5.1.4), compared with each
//     channel's max |x| about the bearing centre.
// A value exactly on a boundary belongs to the worse side.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/monitor/metrics.hpp"
#include "core/monitor/records.hpp"

namespace amb::monitor {

enum class Zone { kA = 0, kB = 1, kC = 2, kD = 3 };

/// "A" .. "D".
const char* zone_name(Zone z);

/// ISO 14839-2 zone of `displacement` (same unit as cmin; cmin > 0, else throws std::invalid_argument).
Zone iso14839_2_zone(double displacement, double cmin);
/// ISO 14839-3 zone of the peak sensitivity in dB.
Zone iso14839_3_zone(double sensitivity_peak_db);

/// API 617 pk-pk vibration limit in metres at speed `speed_rpm`.
double api617_limit_m(double speed_rpm);
/// The 0.075 mm zero-to-peak limit of ch. 5.1.4.
inline constexpr double kVibrationLimit0pk_m = 75e-6;

/// Watches the displacement sample by sample and reports each crossing as an EventRecord:
///   "iso14839_2_zone"   entering a worse zone at once, a better one at the end of a block whose worst is
///                       better; value = the radius (m), text names the plane and the zone;
///   "api617_exceeded" / "api617_ok"   a channel's pk-pk within the current block (block_s long) exceeds
///                       the limit / a whole block stays within it again; value = pk-pk (m);
///   "vib_0pk_exceeded" / "vib_0pk_ok" the same for max |x| against 0.075 mm; value = |x| (m).
/// API 617 and the 0-pk limit apply to displacements in metres only (displacement_unit "m").
class StandardsMonitor {
 public:
  static constexpr std::size_t kMaxEventsPerSample = 8;

  /// Allocates; throws std::invalid_argument for sample_rate_hz <= 0 or block_s <= 0.
  StandardsMonitor(std::vector<std::string> channel_names, double clearance_m,
                   const std::string& displacement_unit, double sample_rate_hz, double block_s = 0.1);

  /// Feeds one sample of every channel (channel_names.size() values). Returns the events it caused
  /// (a view into the monitor's own buffer, valid until the next call). REAL-TIME SAFE.
  std::span<const EventRecord> update(double time_s, std::uint64_t step, const double* displacement,
                                      double speed_rad_s) noexcept;

  Zone worst_zone() const { return worst_zone_; }
  Zone zone() const { return zone_; }
  bool api617_ever_exceeded() const { return api_ever_; }
  bool vib_0pk_ever_exceeded() const { return vib_ever_; }

 private:
  void push(const EventRecord& e) noexcept;
  void end_block(double time_s, std::uint64_t step) noexcept;

  std::vector<std::string> names_;
  std::vector<BearingPlane> planes_;
  double cmin_;
  bool metres_;
  std::size_t block_samples_;

  std::size_t in_block_ = 0;
  std::vector<double> block_min_, block_max_;
  double block_speed_max_rpm_ = 0.0;
  Zone block_zone_ = Zone::kA;
  bool block_api_bad_ = false;
  bool block_vib_bad_ = false;

  Zone zone_ = Zone::kA;
  Zone worst_zone_ = Zone::kA;
  bool api_bad_ = false;
  bool vib_bad_ = false;
  bool api_ever_ = false;
  bool vib_ever_ = false;

  std::array<EventRecord, kMaxEventsPerSample> events_{};
  std::size_t event_count_ = 0;
};

}  // namespace amb::monitor
