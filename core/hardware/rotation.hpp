#pragma once
// Speed and keyphasor angle from what a DAQ card reads each sample (the regulators need both):
//
//   EncoderRotation:   a counter of encoder counts, counts_per_rev a revolution. angle = 2 pi (n mod N) / N,
//                      speed = 2 pi (n_k - n_k-1) / (N Ts), the difference taken modulo 2^32 (the counter
//                      wraps). The key mark is count 0.
//   PulseRotation:     a once-per-revolution pulse on a digital input. At a rising edge the revolution that
//                      ended took P samples: speed = 2 pi / (P Ts); between edges angle = 2 pi (k - k_edge) /
//                      P (below 2 pi), and when no edge comes for longer than P the speed falls as 2 pi / ((k
//                      - k_edge) Ts), an upper bound of a slowing rotor. 0 before two edges.
//
// Both REAL-TIME SAFE (arithmetic on a few members).
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace amb::hardware {

inline constexpr double kTwoPi = 6.283185307179586476925;

class EncoderRotation {
 public:
  EncoderRotation(std::int64_t counts_per_rev, double sample_time_s)
      : n_(counts_per_rev), ts_(sample_time_s) {}
  void update(std::uint32_t count) noexcept {
    const auto delta = static_cast<std::int32_t>(count - last_);  // modulo 2^32
    speed_ = started_ ? kTwoPi * static_cast<double>(delta) / (static_cast<double>(n_) * ts_) : 0.0;
    started_ = true;
    last_ = count;
    angle_ = kTwoPi * static_cast<double>(count % static_cast<std::uint64_t>(n_)) / static_cast<double>(n_);
  }
  double speed_rad_s() const noexcept { return speed_; }
  double angle_rad() const noexcept { return angle_; }

 private:
  std::int64_t n_;
  double ts_;
  std::uint32_t last_ = 0;
  bool started_ = false;
  double speed_ = 0.0, angle_ = 0.0;
};

class PulseRotation {
 public:
  explicit PulseRotation(double sample_time_s) : ts_(sample_time_s) {}
  /// The pulse input's level at sample k (k increasing by one each call).
  void update(std::int64_t k, bool level) noexcept {
    if (level && !level_) {  // rising edge: a revolution ends
      if (edges_ > 0) period_ = k - edge_;
      edge_ = k;
      ++edges_;
    }
    level_ = level;
    if (edges_ < 2 || period_ <= 0) {
      speed_ = angle_ = 0.0;
      return;
    }
    const auto since = static_cast<double>(k - edge_);
    const double p = std::max(static_cast<double>(period_), since);
    speed_ = kTwoPi / (p * ts_);
    angle_ = std::min(kTwoPi * since / static_cast<double>(period_), std::nextafter(kTwoPi, 0.0));
  }
  double speed_rad_s() const noexcept { return speed_; }
  double angle_rad() const noexcept { return angle_; }

 private:
  double ts_;
  bool level_ = false;
  std::int64_t edge_ = 0, period_ = 0, edges_ = 0;
  double speed_ = 0.0, angle_ = 0.0;
};

}  // namespace amb::hardware
