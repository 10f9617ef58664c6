// Vibration metrics (definitions in metrics.hpp).
#include "core/monitor/metrics.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace amb::monitor {

// ---- SyncSums -----------------------------------------------------------------------------------------

void SyncSums::add(double x, double c, double s) noexcept {
  if (n_ == 0) shift_ = x;
  const double d = x - shift_;
  ++n_;
  s1_ += 1.0;
  sc_ += c;
  ss_ += s;
  scc_ += c * c;
  scs_ += c * s;
  sss_ += s * s;
  sx_ += d;
  sxc_ += d * c;
  sxs_ += d * s;
}

void SyncSums::merge(const SyncSums& o) noexcept {
  if (o.n_ == 0) return;
  if (n_ == 0) {
    *this = o;
    return;
  }
  // Re-express o's x sums with this shift: d' = d_o + (o.shift - shift).
  const double delta = o.shift_ - shift_;
  n_ += o.n_;
  s1_ += o.s1_;
  sc_ += o.sc_;
  ss_ += o.ss_;
  scc_ += o.scc_;
  scs_ += o.scs_;
  sss_ += o.sss_;
  sx_ += o.sx_ + delta * o.s1_;
  sxc_ += o.sxc_ + delta * o.sc_;
  sxs_ += o.sxs_ + delta * o.ss_;
}

SyncComponent SyncSums::solve() const noexcept {
  SyncComponent r;
  r.samples = n_;
  if (n_ < 3) return r;
  Eigen::Matrix3d a;
  a << s1_, sc_, ss_, sc_, scc_, scs_, ss_, scs_, sss_;
  const Eigen::Vector3d b(sx_, sxc_, sxs_);
  // The normal matrix is singular when every sample has the same angle (rotor at rest): check its
  // conditioning relative to the number of samples before trusting the fit.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a, Eigen::EigenvaluesOnly);
  const double lmin = eig.eigenvalues()(0);
  const double lmax = eig.eigenvalues()(2);
  if (!(lmin > 1e-8 * lmax)) return r;
  const Eigen::Vector3d p = a.ldlt().solve(b);
  r.valid = std::isfinite(p(0)) && std::isfinite(p(1)) && std::isfinite(p(2));
  r.offset = p(0) + shift_;
  r.cos_coef = p(1);
  r.sin_coef = p(2);
  r.amplitude = std::hypot(p(1), p(2));
  r.phase_rad = std::atan2(p(2), p(1));
  return r;
}

// ---- RevolutionCounter ------------------------------------------------------------------------------------

bool RevolutionCounter::update(double angle_rad) noexcept {
  if (!started_) {
    started_ = true;
    last_ = angle_rad;
    unwrapped_ = angle_rad;
    start_ = angle_rad;
    return false;
  }
  double d = angle_rad - last_;
  // Unwrap: the keyphasor turns less than half a revolution per sample.
  d -= kTwoPi * std::round(d / kTwoPi);
  last_ = angle_rad;
  unwrapped_ += d;
  // Small tolerance so that a sample landing on the boundary up to rounding counts as the new revolution.
  const double turned = (unwrapped_ - start_) / kTwoPi + 1e-9;
  if (turned >= static_cast<double>(whole_ + 1)) {
    whole_ = static_cast<std::int64_t>(std::floor(turned));
    return true;
  }
  return false;
}

// ---- ChannelAccumulator
// -------------------------------------------------------------------------------------

void ChannelAccumulator::add(double x) noexcept {
  if (!std::isfinite(x)) {
    nan_ = true;
    return;
  }
  if (n_ == 0) shift_ = x;
  ++n_;
  min_ = std::min(min_, x);
  max_ = std::max(max_, x);
  max_abs_ = std::max(max_abs_, std::abs(x));
  sum_ += x - shift_;
}

void ChannelAccumulator::add(double x, double cos_theta, double sin_theta) noexcept {
  add(x);
  if (std::isfinite(x)) pending_.add(x, cos_theta, sin_theta);
}

void ChannelAccumulator::commit_revolution() noexcept {
  committed_.merge(pending_);
  pending_.reset();
}

SyncComponent ChannelAccumulator::sync_all_samples() const noexcept {
  SyncSums all = committed_;
  all.merge(pending_);
  return all.solve();
}

// ---- orbits
// -------------------------------------------------------------------------------------------------

void PlaneAccumulator::add(double x, double y) noexcept {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  if (n_ == 0) {
    x0_ = x;
    y0_ = y;
  }
  ++n_;
  const double dx = x - x0_;
  const double dy = y - y0_;
  sx_ += dx;
  sy_ += dy;
  sxx_ += dx * dx;
  sxy_ += dx * dy;
  syy_ += dy * dy;
  max_r_ = std::max(max_r_, std::hypot(x, y));
}

namespace {
/// Semi-axes and direction of the major axis from a symmetric 2 x 2 matrix [p q; q r], scaled so that
/// the axes are sqrt(scale * eigenvalue).
void ellipse_axes(double p, double q, double r, double scale, OrbitMetrics& out) {
  const double mean = 0.5 * (p + r);
  const double diff = 0.5 * (p - r);
  const double rad = std::hypot(diff, q);
  const double l1 = std::max(mean + rad, 0.0);
  const double l2 = std::max(mean - rad, 0.0);
  out.major_m = std::sqrt(scale * l1);
  out.minor_m = std::sqrt(scale * l2);
  out.major_angle_rad = (rad > 0.0) ? 0.5 * std::atan2(2.0 * q, p - r) : 0.0;
}
}  // namespace

OrbitMetrics PlaneAccumulator::result() const noexcept {
  OrbitMetrics o;
  o.samples = n_;
  if (n_ == 0) return o;
  const double n = static_cast<double>(n_);
  const double mx = sx_ / n;
  const double my = sy_ / n;
  o.centre_x_m = x0_ + mx;
  o.centre_y_m = y0_ + my;
  const double cxx = sxx_ / n - mx * mx;
  const double cxy = sxy_ / n - mx * my;
  const double cyy = syy_ / n - my * my;
  // For x = a cos(t), y = b sin(t) traced uniformly the covariance is diag(a^2, b^2) / 2.
  ellipse_axes(cxx, cxy, cyy, 2.0, o);
  o.max_radius_m = max_r_;
  return o;
}

OrbitMetrics sync_orbit(const SyncComponent& x, const SyncComponent& y) {
  OrbitMetrics o;
  if (!x.valid || !y.valid) return o;
  // M = [ax bx; ay by]; the ellipse's semi-axes are the singular values of M, i.e. sqrt of the
  // eigenvalues of M M^T.
  const double p = x.cos_coef * x.cos_coef + x.sin_coef * x.sin_coef;
  const double q = x.cos_coef * y.cos_coef + x.sin_coef * y.sin_coef;
  const double r = y.cos_coef * y.cos_coef + y.sin_coef * y.sin_coef;
  ellipse_axes(p, q, r, 1.0, o);
  o.centre_x_m = x.offset;
  o.centre_y_m = y.offset;
  o.max_radius_m = o.major_m;
  o.samples = std::min(x.samples, y.samples);
  return o;
}

std::vector<BearingPlane> bearing_planes(const std::vector<std::string>& names) {
  std::vector<BearingPlane> planes;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& a = names[i];
    if (i + 1 < names.size() && a.size() >= 2 && a.back() == 'X') {
      const std::string& b = names[i + 1];
      if (b.size() == a.size() && b.back() == 'Y' && a.compare(0, a.size() - 1, b, 0, b.size() - 1) == 0) {
        planes.push_back({a.substr(0, a.size() - 1), static_cast<int>(i), static_cast<int>(i + 1)});
        ++i;
        continue;
      }
    }
    planes.push_back({a, static_cast<int>(i), -1});
  }
  return planes;
}

// ---- batch functions
// ---------------------------------------------------------------------------------------

double zero_to_peak(const Eigen::Ref<const Eigen::VectorXd>& x) {
  return x.size() ? x.cwiseAbs().maxCoeff() : 0.0;
}

double peak_to_peak(const Eigen::Ref<const Eigen::VectorXd>& x) {
  return x.size() ? x.maxCoeff() - x.minCoeff() : 0.0;
}

SyncComponent synchronous_component(const Eigen::Ref<const Eigen::VectorXd>& x,
                                    const Eigen::Ref<const Eigen::VectorXd>& angle_rad) {
  if (x.size() != angle_rad.size()) {
    throw std::invalid_argument("synchronous_component: x has " + std::to_string(x.size()) +
                                " samples but angle_rad has " + std::to_string(angle_rad.size()));
  }
  ChannelAccumulator acc;
  RevolutionCounter rev;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (rev.update(angle_rad(i))) acc.commit_revolution();
    acc.add(x(i), std::cos(angle_rad(i)), std::sin(angle_rad(i)));
  }
  return acc.sync();
}

OrbitMetrics orbit(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& y) {
  if (x.size() != y.size()) {
    throw std::invalid_argument("orbit: x has " + std::to_string(x.size()) + " samples but y has " +
                                std::to_string(y.size()));
  }
  PlaneAccumulator acc;
  for (Eigen::Index i = 0; i < x.size(); ++i) acc.add(x(i), y(i));
  return acc.result();
}

// ---- order tracking
// ------------------------------------------------------------------------------------------

namespace {
// A segment closes after this many samples even if it has not turned its share of a revolution.
constexpr std::size_t kMaxSegmentSamples = 4096;
// compact() runs when the list reaches this size at the least.
constexpr std::size_t kMinCompactSize = 256;
// The newest segments kept by compact() (min_revolutions of them) are at most this many.
constexpr std::size_t kMaxTailSegments = 4096;
}  // namespace

void OrderTracker::Segment::merge(const Segment& o) noexcept {
  revolutions += o.revolutions;
  speed_sum_rpm += o.speed_sum_rpm;
  speed_min_rpm = std::min(speed_min_rpm, o.speed_min_rpm);
  speed_max_rpm = std::max(speed_max_rpm, o.speed_max_rpm);
  samples += o.samples;
}

OrderTracker::OrderTracker(std::size_t channels, double bin_rpm, double min_revolutions)
    : channels_(channels),
      bin_rpm_(bin_rpm),
      min_revolutions_(min_revolutions),
      segment_revolutions_(0.25),
      open_sums_(channels),
      compact_at_(kMinCompactSize) {
  if (!(bin_rpm > 0.0)) throw std::invalid_argument("OrderTracker: bin_rpm must be > 0");
  if (!(min_revolutions >= 0.0)) throw std::invalid_argument("OrderTracker: min_revolutions must be >= 0");
}

void OrderTracker::add(const double* values, double angle_rad, double speed_rad_s) {
  double turned = 0.0;
  if (started_) {
    turned = angle_rad - last_angle_;
    turned -= kTwoPi * std::round(turned / kTwoPi);
  }
  started_ = true;
  last_angle_ = angle_rad;
  if (!std::isfinite(speed_rad_s)) return;
  const double rpm = std::abs(speed_rad_s) * kRadPerSecondToRpm;
  const auto index = static_cast<std::int64_t>(std::floor(rpm / bin_rpm_));
  if (open_.samples > 0 && open_.bin != index) close_segment();
  open_.bin = index;
  open_.revolutions += std::abs(turned) / kTwoPi;
  open_.speed_sum_rpm += rpm;
  open_.speed_min_rpm = std::min(open_.speed_min_rpm, rpm);
  open_.speed_max_rpm = std::max(open_.speed_max_rpm, rpm);
  ++open_.samples;
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  for (std::size_t k = 0; k < channels_; ++k) {
    if (std::isfinite(values[k])) open_sums_[k].add(values[k], c, s);
  }
  if (open_.revolutions >= segment_revolutions_ || open_.samples >= kMaxSegmentSamples) close_segment();
}

void OrderTracker::close_segment() {
  if (open_.samples == 0) return;
  open_.seq = next_seq_++;
  segs_.push_back(open_);
  sums_.insert(sums_.end(), open_sums_.begin(), open_sums_.end());
  open_ = Segment{};
  for (auto& x : open_sums_) x.reset();
  if (segs_.size() >= compact_at_) {
    compact();
    compact_at_ = std::max(kMinCompactSize, 2 * segs_.size());
  }
}

void OrderTracker::compact() {
  const std::size_t n = segs_.size();
  // Revolutions per bin so far (held and folded): a bin below min_revolutions is "short" and may widen.
  std::vector<std::pair<std::int64_t, double>> totals;
  auto add_total = [&](std::int64_t bin, double revolutions) {
    auto it = std::lower_bound(totals.begin(), totals.end(), bin,
                               [](const auto& t, std::int64_t k) { return t.first < k; });
    if (it == totals.end() || it->first != bin) it = totals.insert(it, {bin, 0.0});
    it->second += revolutions;
  };
  for (const Segment& s : segs_) add_total(s.bin, s.revolutions);
  for (const Segment& s : folded_) add_total(s.bin, s.revolutions);
  auto is_short = [&](std::int64_t bin) {
    auto it = std::lower_bound(totals.begin(), totals.end(), bin,
                               [](const auto& t, std::int64_t k) { return t.first < k; });
    return it->second < min_revolutions_;
  };
  std::vector<bool> keep(n, false);
  // The newest min_revolutions: a bin that opens later may widen into them.
  double newest = 0.0;
  for (std::size_t i = n; i-- > 0;) {
    keep[i] = true;
    newest += segs_[i].revolutions;
    if (newest >= min_revolutions_ || n - i >= kMaxTailSegments) break;
  }
  // Within min_revolutions of a short bin's segment, on either side, without crossing a gap left by an
  // earlier fold (a window cannot widen across one).
  auto sweep = [&](std::size_t i, std::size_t prev, double& since) {
    const bool gap =
        prev >= n || (i > prev ? segs_[i].seq != segs_[prev].seq + 1 : segs_[prev].seq != segs_[i].seq + 1);
    if (gap) since = std::numeric_limits<double>::infinity();
    if (is_short(segs_[i].bin)) {
      keep[i] = true;
      since = 0.0;
      return;
    }
    if (since < min_revolutions_) keep[i] = true;
    since += segs_[i].revolutions;
  };
  double since = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) sweep(i, i == 0 ? n : i - 1, since);
  since = std::numeric_limits<double>::infinity();
  for (std::size_t i = n; i-- > 0;) sweep(i, i + 1 == n ? n : i + 1, since);
  // Fold the others into their bin's total; keep the rest in order.
  std::size_t w = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!keep[i]) {
      auto it = std::lower_bound(folded_.begin(), folded_.end(), segs_[i].bin,
                                 [](const Segment& f, std::int64_t k) { return f.bin < k; });
      const auto at = static_cast<std::size_t>(it - folded_.begin());
      if (it == folded_.end() || it->bin != segs_[i].bin) {
        Segment f;
        f.bin = segs_[i].bin;
        folded_.insert(it, f);
        folded_sums_.insert(folded_sums_.begin() + static_cast<std::ptrdiff_t>(at * channels_), channels_,
                            SyncSums{});
      }
      folded_[at].merge(segs_[i]);
      for (std::size_t k = 0; k < channels_; ++k)
        folded_sums_[at * channels_ + k].merge(sums_[i * channels_ + k]);
      continue;
    }
    if (w != i) {
      segs_[w] = segs_[i];
      for (std::size_t k = 0; k < channels_; ++k) sums_[w * channels_ + k] = sums_[i * channels_ + k];
    }
    ++w;
  }
  segs_.resize(w);
  sums_.resize(w * channels_);
}

std::vector<OrderBin> OrderTracker::result() const {
  // Every segment, the open one last.
  std::vector<Segment> segs = segs_;
  std::vector<SyncSums> sums = sums_;
  if (open_.samples > 0) {
    segs.push_back(open_);
    segs.back().seq = next_seq_;
    sums.insert(sums.end(), open_sums_.begin(), open_sums_.end());
  }
  std::vector<std::pair<std::int64_t, std::vector<std::size_t>>> bins;  // bin -> its segments, in time order
  auto bin_of = [&](std::int64_t bin) {
    auto it = std::lower_bound(bins.begin(), bins.end(), bin,
                               [](const auto& b, std::int64_t k) { return b.first < k; });
    if (it == bins.end() || it->first != bin) it = bins.insert(it, {bin, {}});
    return it;
  };
  for (std::size_t i = 0; i < segs.size(); ++i) bin_of(segs[i].bin)->second.push_back(i);
  for (const Segment& f : folded_) bin_of(f.bin);
  auto mean_rpm = [&](std::size_t i) { return segs[i].speed_sum_rpm / static_cast<double>(segs[i].samples); };
  // Segments i and i + 1 are adjacent in time unless compact() folded what lay between them.
  auto adjacent = [&](std::size_t i) { return i + 1 < segs.size() && segs[i + 1].seq == segs[i].seq + 1; };

  std::vector<OrderBin> out;
  for (const auto& [index, own] : bins) {
    Segment bin;  // the bin's own samples
    std::vector<SyncSums> fit(channels_);
    auto f = std::lower_bound(folded_.begin(), folded_.end(), index,
                              [](const Segment& s, std::int64_t k) { return s.bin < k; });
    if (f != folded_.end() && f->bin == index) {
      bin.merge(*f);
      const auto at = static_cast<std::size_t>(f - folded_.begin());
      for (std::size_t k = 0; k < channels_; ++k) fit[k].merge(folded_sums_[at * channels_ + k]);
    }
    for (std::size_t i : own) bin.merge(segs[i]);
    if (bin.samples == 0) continue;
    const double centre_rpm = bin.speed_sum_rpm / static_cast<double>(bin.samples);
    Segment window = bin;
    auto take = [&](std::size_t i) {
      for (std::size_t k = 0; k < channels_; ++k) fit[k].merge(sums[i * channels_ + k]);
    };
    // Runs of consecutive segments in the window, [first, last], sorted and never adjacent.
    std::vector<std::pair<std::size_t, std::size_t>> runs;
    for (std::size_t i : own) {
      take(i);
      if (!runs.empty() && runs.back().second + 1 == i && adjacent(runs.back().second)) {
        runs.back().second = i;
      } else {
        runs.push_back({i, i});
      }
    }
    // Widen: the segment next to the window nearest the bin's mean speed, until min_revolutions.
    while (window.revolutions < min_revolutions_) {
      std::size_t best = segs.size();
      std::size_t best_run = 0;
      double best_distance = std::numeric_limits<double>::infinity();
      for (std::size_t r = 0; r < runs.size(); ++r) {
        const std::size_t before = runs[r].first;
        const std::size_t last = runs[r].second;
        if (before > 0 && adjacent(before - 1) &&
            std::abs(mean_rpm(before - 1) - centre_rpm) < best_distance) {
          best = before - 1;
          best_run = r;
          best_distance = std::abs(mean_rpm(before - 1) - centre_rpm);
        }
        if (adjacent(last) && std::abs(mean_rpm(last + 1) - centre_rpm) < best_distance) {
          best = last + 1;
          best_run = r;
          best_distance = std::abs(mean_rpm(last + 1) - centre_rpm);
        }
      }
      if (best == segs.size()) break;  // the whole record
      window.merge(segs[best]);
      take(best);
      auto& run = runs[best_run];
      if (best < run.first) {
        run.first = best;
        if (best_run > 0 && runs[best_run - 1].second + 1 == best && adjacent(best - 1)) {
          runs[best_run - 1].second = run.second;
          runs.erase(runs.begin() + static_cast<std::ptrdiff_t>(best_run));
        }
      } else {
        run.second = best;
        if (best_run + 1 < runs.size() && runs[best_run + 1].first == best + 1 && adjacent(best)) {
          run.second = runs[best_run + 1].second;
          runs.erase(runs.begin() + static_cast<std::ptrdiff_t>(best_run + 1));
        }
      }
    }
    if (window.revolutions < min_revolutions_) continue;
    OrderBin ob;
    ob.speed_lo_rpm = static_cast<double>(index) * bin_rpm_;
    ob.speed_hi_rpm = ob.speed_lo_rpm + bin_rpm_;
    ob.mean_speed_rpm = centre_rpm;
    ob.revolutions = window.revolutions;
    ob.bin_revolutions = bin.revolutions;
    ob.window_speed_lo_rpm = window.speed_min_rpm;
    ob.window_speed_hi_rpm = window.speed_max_rpm;
    ob.window_mean_speed_rpm = window.speed_sum_rpm / static_cast<double>(window.samples);
    for (const auto& f : fit) ob.channels.push_back(f.solve());
    out.push_back(std::move(ob));
  }
  return out;
}

std::vector<OrderBin> order_track(const Eigen::Ref<const Eigen::MatrixXd>& values,
                                  const Eigen::Ref<const Eigen::VectorXd>& angle_rad,
                                  const Eigen::Ref<const Eigen::VectorXd>& speed_rad_s, double bin_rpm,
                                  double min_revolutions) {
  if (values.rows() != angle_rad.size() || values.rows() != speed_rad_s.size()) {
    throw std::invalid_argument("order_track: values has " + std::to_string(values.rows()) +
                                " rows, angle_rad " + std::to_string(angle_rad.size()) + ", speed_rad_s " +
                                std::to_string(speed_rad_s.size()));
  }
  OrderTracker t(static_cast<std::size_t>(values.cols()), bin_rpm, min_revolutions);
  std::vector<double> row(static_cast<std::size_t>(values.cols()));
  for (Eigen::Index i = 0; i < values.rows(); ++i) {
    for (Eigen::Index k = 0; k < values.cols(); ++k) row[static_cast<std::size_t>(k)] = values(i, k);
    t.add(row.data(), angle_rad(i), speed_rad_s(i));
  }
  return t.result();
}

}  // namespace amb::monitor
