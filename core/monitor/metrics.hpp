#pragma once
// Vibration metrics of a run: levels, synchronous (1X) components, orbits, order tracking.
//
// Definitions (the same in summary.json, report.md, the live status line and the tests):
//   - Displacement is measured about the bearing centre (the origin of the sensor coordinate, where the
//     touchdown clearance Cmin is measured), in m (beam: rad).
//   - vib_0pk   = max |x| over the window: zero-to-peak about the bearing centre, the quantity the
//                 0.075 mm limit of ch. 5.1.4 bounds (a static offset counts, as it uses up clearance).
//   - vib_pkpk  = max x - min x over the window (table 5.1).
//   - 1X        = least-squares fit  x(t) ~ c + a cos(theta(t)) + b sin(theta(t))  with theta the
//                 keyphasor angle of each sample, over the whole revolutions of the window (samples after
//                 the last completed revolution are left out, so harmonics do not leak into the fit).
//                 Amplitude = sqrt(a^2 + b^2) (zero-to-peak of the 1X component); phase = atan2(b, a), so
//                 that x_1X = amplitude * cos(theta - phase). Because each sample carries its own angle,
//                 this holds at varying speed too (the unbalance response is locked to the rotor angle,
//                 dissertation (5.8)).
//   - Orbit of a bearing plane (x, y): from the covariance of (x, y) over the window, semi-axes
//                 sqrt(2 lambda_i) (exact for an ellipse traced at uniform angle: a circle of radius r gives
//                 r, r; a line of half-length a gives a, 0), and the maximum radius sqrt(x^2 + y^2) about
//                 the bearing centre. The 1X orbit ellipse (from the 1X fits of x and y) is given as well.
//   - Order tracking (run-ups): 1X per speed bin of constant width (bin_rpm), fitted over a window of at
//                 least min_revolutions revolutions centred on the bin: the samples whose speed lies in the
//                 bin, and, when they turn fewer than min_revolutions revolutions (a fast run-up: a 100 rpm
//                 bin of a 1500 rpm/s run-up lasts 1/15 s, under 4 revolutions below 3600 rpm), the adjacent
//                 samples in time, taken from whichever side is nearer the bin's mean speed, in steps of a
//                 quarter revolution at most, until the window holds min_revolutions. A bin is dropped only
//                 when the whole record cannot give it min_revolutions (the rotor never turned that much).
//                 Each bin reports how far its window reaches (window_speed_lo/hi_rpm) and its samples'
//                 mean speed (window_mean_speed_rpm): in the lowest bins of a run-up from standstill the
//                 window is one-sided (nothing turns before the start).
//
// Accumulators (ChannelAccumulator, PlaneAccumulator, RevolutionCounter) update per sample without
// allocation: add() is REAL-TIME SAFE; the batch functions below are built on them.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace amb::monitor {

inline constexpr double kTwoPi = 6.283185307179586476925286766559;
inline constexpr double kRadPerSecondToRpm = 60.0 / kTwoPi;

/// A fitted synchronous component: x_1X(t) = amplitude * cos(theta(t) - phase_rad).
struct SyncComponent {
  bool valid = false;       // false: no whole revolution, or a singular fit
  double amplitude = 0.0;   // zero-to-peak
  double phase_rad = 0.0;   // in (-pi, pi]
  double cos_coef = 0.0;    // a
  double sin_coef = 0.0;    // b
  double offset = 0.0;      // c
  std::size_t samples = 0;  // samples in the fit
};

/// Least-squares sums of the 1X fit (basis 1, cos theta, sin theta). REAL-TIME SAFE (no allocation).
class SyncSums {
 public:
  void add(double x, double c, double s) noexcept;
  void merge(const SyncSums& o) noexcept;
  void reset() noexcept { *this = SyncSums{}; }
  std::size_t count() const noexcept { return n_; }
  /// Solves the 3 x 3 normal equations; invalid if singular (all samples at one angle).
  SyncComponent solve() const noexcept;

 private:
  std::size_t n_ = 0;
  double shift_ = 0.0;  // first sample, subtracted for conditioning
  double s1_ = 0, sc_ = 0, ss_ = 0, scc_ = 0, scs_ = 0, sss_ = 0, sx_ = 0, sxc_ = 0, sxs_ = 0;
  friend class ChannelAccumulator;
};

/// Counts whole revolutions of the keyphasor angle since the first sample. REAL-TIME SAFE.
class RevolutionCounter {
 public:
  /// Feeds the next keyphasor angle (any range; wraps are unwrapped assuming < half a revolution per
  /// sample). Returns true when this sample starts a new whole revolution (the previous samples since the
  /// last boundary complete one).
  bool update(double angle_rad) noexcept;
  void reset() noexcept { *this = RevolutionCounter{}; }
  /// Revolutions turned since the first sample (fractional).
  double revolutions() const noexcept { return started_ ? (unwrapped_ - start_) / kTwoPi : 0.0; }
  std::int64_t whole_revolutions() const noexcept { return whole_; }

 private:
  bool started_ = false;
  double last_ = 0.0;
  double unwrapped_ = 0.0;
  double start_ = 0.0;
  std::int64_t whole_ = 0;
};

/// Per-channel statistics of a window: extremes, mean and the 1X fit over whole revolutions.
/// REAL-TIME SAFE (add, commit_revolution).
class ChannelAccumulator {
 public:
  /// A sample with its keyphasor angle (pass cos and sin of it).
  void add(double x, double cos_theta, double sin_theta) noexcept;
  /// A sample without keyphasor (levels only).
  void add(double x) noexcept;
  /// The samples added since the last call complete a whole revolution: they join the 1X fit.
  void commit_revolution() noexcept;
  void reset() noexcept { *this = ChannelAccumulator{}; }

  std::size_t count() const noexcept { return n_; }
  bool has_nan() const noexcept { return nan_; }
  double min() const noexcept { return n_ ? min_ : 0.0; }
  double max() const noexcept { return n_ ? max_ : 0.0; }
  double peak_to_peak() const noexcept { return n_ ? max_ - min_ : 0.0; }
  /// max |x| (about the origin, i.e. the bearing centre).
  double zero_to_peak() const noexcept { return n_ ? max_abs_ : 0.0; }
  double mean() const noexcept { return n_ ? shift_ + sum_ / static_cast<double>(n_) : 0.0; }
  /// The 1X fit over the committed whole revolutions.
  SyncComponent sync() const noexcept { return committed_.solve(); }
  /// The 1X fit over every sample with an angle, whole revolutions or not.
  SyncComponent sync_all_samples() const noexcept;

 private:
  std::size_t n_ = 0;
  bool nan_ = false;
  double min_ = std::numeric_limits<double>::infinity();
  double max_ = -std::numeric_limits<double>::infinity();
  double max_abs_ = 0.0;
  double shift_ = 0.0;
  double sum_ = 0.0;
  SyncSums committed_;
  SyncSums pending_;
};

/// Orbit geometry of one bearing plane.
struct OrbitMetrics {
  double major_m = 0.0;          // semi-major axis (from the covariance, see above)
  double minor_m = 0.0;          // semi-minor axis
  double major_angle_rad = 0.0;  // direction of the major axis from x, in (-pi/2, pi/2]
  double centre_x_m = 0.0;       // mean position
  double centre_y_m = 0.0;
  double max_radius_m = 0.0;  // max sqrt(x^2 + y^2) about the bearing centre
  std::size_t samples = 0;
};

/// Streaming orbit of a bearing plane. REAL-TIME SAFE (add).
class PlaneAccumulator {
 public:
  void add(double x, double y) noexcept;
  void reset() noexcept { *this = PlaneAccumulator{}; }
  OrbitMetrics result() const noexcept;
  double max_radius() const noexcept { return max_r_; }

 private:
  std::size_t n_ = 0;
  double x0_ = 0, y0_ = 0;  // shift
  double sx_ = 0, sy_ = 0, sxx_ = 0, sxy_ = 0, syy_ = 0;
  double max_r_ = 0.0;
};

/// The 1X orbit ellipse x = a_x cos + b_x sin, y = a_y cos + b_y sin: semi-axes are the singular
/// values of [a_x b_x; a_y b_y]; max_radius_m = semi-major.
OrbitMetrics sync_orbit(const SyncComponent& x, const SyncComponent& y);

/// A bearing plane: channel indices of its x and y sensors (y = -1: a single channel, e.g. THETA).
struct BearingPlane {
  std::string name;  // "NDE", "DE", or the channel name for a single channel
  int x = 0;
  int y = -1;
};

/// Pairs channels named <P>X, <P>Y (adjacent, same prefix) into plane <P>; other channels stand alone.
std::vector<BearingPlane> bearing_planes(const std::vector<std::string>& channel_names);

// ---- batch functions on sample vectors ----------------------------------------------------------------

/// max |x| (zero-to-peak about the bearing centre).
double zero_to_peak(const Eigen::Ref<const Eigen::VectorXd>& x);
/// max x - min x.
double peak_to_peak(const Eigen::Ref<const Eigen::VectorXd>& x);
/// The 1X component of x at keyphasor angles `angle_rad` (same length), over whole revolutions.
/// Throws std::invalid_argument if the lengths differ.
SyncComponent synchronous_component(const Eigen::Ref<const Eigen::VectorXd>& x,
                                    const Eigen::Ref<const Eigen::VectorXd>& angle_rad);
/// Orbit of (x, y) (same length; throws std::invalid_argument otherwise).
OrbitMetrics orbit(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& y);

/// One speed bin of order tracking.
struct OrderBin {
  double speed_lo_rpm = 0.0;  // the bin: [speed_lo_rpm, speed_hi_rpm)
  double speed_hi_rpm = 0.0;
  double mean_speed_rpm = 0.0;       // mean speed of the bin's own samples
  double revolutions = 0.0;          // revolutions of the fit window (>= min_revolutions)
  double bin_revolutions = 0.0;      // revolutions of the bin's own samples
  double window_speed_lo_rpm = 0.0;  // speed range of the fit window's samples
  double window_speed_hi_rpm = 0.0;
  double window_mean_speed_rpm = 0.0;  // mean speed of the fit window's samples
  std::vector<SyncComponent> channels;
};

/// Streaming order tracking: 1X per speed bin (definition above).
///
/// The samples are kept as a time-ordered list of segments (1X sums, revolutions, speed range), each in
/// one bin and at most a quarter revolution long (or 4096 samples with the rotor at rest); result()
/// assembles the windows from them. To bound memory, whenever the list has doubled, the segments no window
/// can need individually are folded into a per-bin total: those of bins that already turned
/// min_revolutions, unless they lie within min_revolutions of a bin that has not (its window may reach
/// them) or of the newest sample (a bin still to come may). A long run at one speed thus holds a few
/// hundred segments at most. add() allocates only when a segment closes (amortized).
class OrderTracker {
 public:
  OrderTracker(std::size_t channels, double bin_rpm = 100.0, double min_revolutions = 4.0);
  /// One sample: values of every channel (`channels` of them), keyphasor angle, speed.
  void add(const double* values, double angle_rad, double speed_rad_s);
  /// Bins whose window reaches min_revolutions, by increasing speed.
  std::vector<OrderBin> result() const;
  /// Segments held (closed, open and per-bin totals).
  std::size_t segments() const noexcept {
    return segs_.size() + folded_.size() + (open_.samples > 0 ? 1 : 0);
  }

 private:
  struct Segment {
    std::int64_t bin = 0;
    std::uint64_t seq = 0;  // position in time (consecutive segments have consecutive seq)
    double revolutions = 0.0;
    double speed_sum_rpm = 0.0;
    double speed_min_rpm = std::numeric_limits<double>::infinity();
    double speed_max_rpm = -std::numeric_limits<double>::infinity();
    std::size_t samples = 0;
    void merge(const Segment& o) noexcept;
  };
  void close_segment();
  void compact();

  std::size_t channels_;
  double bin_rpm_;
  double min_revolutions_;
  double segment_revolutions_;
  std::vector<Segment> segs_;    // closed segments, in time order
  std::vector<SyncSums> sums_;   // channels_ per closed segment, same order
  std::vector<Segment> folded_;  // per-bin totals of folded segments, sorted by bin
  std::vector<SyncSums> folded_sums_;
  Segment open_;
  std::vector<SyncSums> open_sums_;
  std::uint64_t next_seq_ = 0;
  std::size_t compact_at_ = 0;
  bool started_ = false;
  double last_angle_ = 0.0;
};

/// Batch order tracking: `values` is samples x channels.
std::vector<OrderBin> order_track(const Eigen::Ref<const Eigen::MatrixXd>& values,
                                  const Eigen::Ref<const Eigen::VectorXd>& angle_rad,
                                  const Eigen::Ref<const Eigen::VectorXd>& speed_rad_s,
                                  double bin_rpm = 100.0, double min_revolutions = 4.0);

}  // namespace amb::monitor
