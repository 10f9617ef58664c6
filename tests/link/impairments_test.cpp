// Statistics of each seeded impairment against its configured distribution, and replay by seed.
//
// Tolerances: a sample mean is allowed 5 standard errors, sigma / sqrt(n), times sqrt((1 + r) / (1 - r))
// for a process with lag-1 correlation r (AR(1) variance inflation); a sample variance of a distribution
// with light tails 5 * sqrt(2 / n) relative (about 1.6 % for n = 200k).
#include "core/link/impairments.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace amb::link {
namespace {

constexpr int kN = 200000;

struct Moments {
  double mean = 0, var = 0, lag1 = 0, min = 1e300, max = -1e300;
};

Moments moments(const std::vector<double>& x) {
  Moments m;
  for (double v : x) {
    m.mean += v;
    m.min = std::min(m.min, v);
    m.max = std::max(m.max, v);
  }
  m.mean /= static_cast<double>(x.size());
  double c1 = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    m.var += (x[i] - m.mean) * (x[i] - m.mean);
    if (i > 0) c1 += (x[i] - m.mean) * (x[i - 1] - m.mean);
  }
  m.lag1 = c1 / m.var;
  m.var /= static_cast<double>(x.size() - 1);
  return m;
}

std::vector<double> draw_jitter(const JitterConfig& c, std::uint64_t seed, int n = kN) {
  JitterProcess p(c, seed);
  std::vector<double> x(static_cast<std::size_t>(n));
  for (double& v : x) v = p.next();
  return x;
}

double mean_tolerance(double sigma, double r, int n = kN) {
  return 5.0 * sigma / std::sqrt(n) * std::sqrt((1.0 + r) / (1.0 - r));
}

TEST(Jitter, NoneIsZero) {
  JitterProcess p(JitterConfig{}, 1);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(p.next(), 0.0);
}

TEST(Jitter, NormalMeanVarianceAndCorrelation) {
  JitterConfig c;
  c.distribution = JitterDistribution::kNormal;
  c.mean_s = 1e-5;
  c.std_s = 2e-6;
  for (double rho : {0.0, 0.8}) {
    c.correlation = rho;
    const Moments m = moments(draw_jitter(c, 11));
    const double var_tol = 5.0 * std::sqrt(2.0 / kN) * std::sqrt((1 + rho * rho) / (1 - rho * rho));
    EXPECT_NEAR(m.mean, c.mean_s, mean_tolerance(c.std_s, rho)) << "rho " << rho;
    EXPECT_NEAR(m.var / (c.std_s * c.std_s), 1.0, var_tol) << "rho " << rho;
    // Lag-1 correlation of AR(1): rho, standard error about (1 - rho^2) / sqrt(n).
    EXPECT_NEAR(m.lag1, rho, 5.0 * (1.0 - rho * rho) / std::sqrt(kN) + 1e-3) << "rho " << rho;
  }
}

TEST(Jitter, UniformMomentsBoundsAndCopulaCorrelation) {
  JitterConfig c;
  c.distribution = JitterDistribution::kUniform;
  c.mean_s = 5e-6;
  c.width_s = 4e-6;
  const double sigma = c.width_s / std::sqrt(12.0);
  for (double rho : {0.0, 0.5}) {
    c.correlation = rho;
    const Moments m = moments(draw_jitter(c, 12));
    // Through the Gaussian copula the lag-1 correlation of the uniforms is (6 / pi) asin(rho / 2):
    // /usr/bin/python3 -c "import math; print(6/math.pi*math.asin(0.25))" -> 0.4825837395309974
    const double r = rho == 0.0 ? 0.0 : 0.4825837395309974;
    EXPECT_NEAR(m.mean, c.mean_s, mean_tolerance(sigma, r));
    EXPECT_NEAR(m.var / (sigma * sigma), 1.0, 5.0 * std::sqrt(0.8 / kN) * std::sqrt((1 + r) / (1 - r)));
    EXPECT_NEAR(m.lag1, r, 0.012);
    EXPECT_GE(m.min, c.mean_s - c.width_s / 2);
    EXPECT_LE(m.max, c.mean_s + c.width_s / 2);
    EXPECT_LT(m.min, c.mean_s - 0.499 * c.width_s);  // the whole range is used
    EXPECT_GT(m.max, c.mean_s + 0.499 * c.width_s);
  }
}

TEST(Jitter, ParetoMeanAndTail) {
  JitterConfig c;
  c.distribution = JitterDistribution::kPareto;
  c.scale_s = 1e-5;
  c.shape = 3.0;
  std::vector<double> x = draw_jitter(c, 13);
  const Moments m = moments(x);
  // Mean alpha x_m / (alpha - 1) = 1.5e-5, variance alpha x_m^2 / ((alpha - 1)^2 (alpha - 2)) = 7.5e-11
  // (scipy.stats.pareto(b=3, scale=1e-5).mean(), .var()).
  EXPECT_NEAR(m.mean, 1.5e-5, mean_tolerance(std::sqrt(7.5e-11), 0.0));
  EXPECT_GE(m.min, c.scale_s);
  // Survival function (x_m / x)^alpha at a few points, each within 5 binomial standard errors.
  for (double k : {1.2, 2.0, 4.0}) {
    const double expected = std::pow(1.0 / k, c.shape);
    const double seen =
        static_cast<double>(std::count_if(x.begin(), x.end(), [&](double v) { return v > k * c.scale_s; })) /
        kN;
    EXPECT_NEAR(seen, expected, 5.0 * std::sqrt(expected * (1 - expected) / kN)) << "x = " << k << " x_m";
  }
  // Correlated Pareto keeps its marginal (median x_m 2^(1/alpha)).
  c.correlation = 0.7;
  x = draw_jitter(c, 14);
  std::nth_element(x.begin(), x.begin() + kN / 2, x.end());
  EXPECT_NEAR(x[kN / 2] / (c.scale_s * std::pow(2.0, 1.0 / c.shape)), 1.0, 0.01);
}

double loss_rate(LossProcess& p, int n, double* mean_burst = nullptr) {
  int lost = 0, bursts = 0, run = 0;
  long burst_total = 0;
  for (int i = 0; i < n; ++i) {
    if (p.next_lost()) {
      ++lost;
      ++run;
    } else if (run > 0) {
      ++bursts;
      burst_total += run;
      run = 0;
    }
  }
  if (mean_burst) *mean_burst = static_cast<double>(burst_total) / bursts;
  return static_cast<double>(lost) / n;
}

TEST(Loss, BernoulliRate) {
  LossConfig c;
  c.model = LossModel::kBernoulli;
  c.probability = 0.05;
  LossProcess p(c, 21);
  EXPECT_NEAR(loss_rate(p, kN), 0.05, 5.0 * std::sqrt(0.05 * 0.95 / kN));
  c.probability = 0.0;
  LossProcess never(c, 21);
  EXPECT_EQ(loss_rate(never, 1000), 0.0);
  c.probability = 1.0;
  LossProcess always(c, 21);
  EXPECT_EQ(loss_rate(always, 1000), 1.0);
}

TEST(Loss, GilbertStationaryRateAndBurstLength) {
  // Gilbert (loss_in_good = 0, loss_in_bad = 1): stationary loss = p_gb / (p_gb + p_bg), bursts are
  // geometric with mean 1 / p_bg.
  LossConfig c;
  c.model = LossModel::kGilbertElliott;
  c.p_good_to_bad = 0.01;
  c.p_bad_to_good = 0.2;
  const int n = 1000000;
  LossProcess p(c, 22);
  double burst = 0;
  const double rate = loss_rate(p, n, &burst);
  const double pi_bad = 0.01 / 0.21;
  // The loss indicator has lag correlation (1 - p_gb - p_bg)^k: inflate the standard error by
  // sqrt((1 + l) / (1 - l)), l = 0.79.
  const double lambda = 1.0 - c.p_good_to_bad - c.p_bad_to_good;
  EXPECT_NEAR(rate, pi_bad, 5.0 * std::sqrt(pi_bad * (1 - pi_bad) / n * (1 + lambda) / (1 - lambda)));
  // About n * pi_bad * p_bg = 9500 bursts, each of variance (1 - p) / p^2 = 20.
  EXPECT_NEAR(burst, 5.0, 5.0 * std::sqrt(20.0 / (n * pi_bad * c.p_bad_to_good)));
}

TEST(Loss, GilbertElliottGeneralStationaryRate) {
  LossConfig c;
  c.model = LossModel::kGilbertElliott;
  c.p_good_to_bad = 0.05;
  c.p_bad_to_good = 0.25;
  c.loss_in_good = 0.01;
  c.loss_in_bad = 0.5;
  const int n = 1000000;
  LossProcess p(c, 23);
  const double pi_bad = 0.05 / 0.30;
  const double expected = (1 - pi_bad) * 0.01 + pi_bad * 0.5;  // 0.09167
  const double lambda = 1.0 - c.p_good_to_bad - c.p_bad_to_good;
  EXPECT_NEAR(loss_rate(p, n), expected,
              5.0 * std::sqrt(expected * (1 - expected) / n * (1 + lambda) / (1 - lambda)));
}

TEST(Duplicate, Rate) {
  DuplicateConfig c;
  c.probability = 0.1;
  DuplicateProcess p(c, 31);
  int dup = 0;
  for (int i = 0; i < kN; ++i) dup += p.next_duplicated();
  EXPECT_NEAR(static_cast<double>(dup) / kN, 0.1, 5.0 * std::sqrt(0.09 / kN));
}

DirectionConfig everything() {
  DirectionConfig c;
  c.jitter.distribution = JitterDistribution::kNormal;
  c.jitter.std_s = 1e-6;
  c.jitter.correlation = 0.3;
  c.loss.model = LossModel::kBernoulli;
  c.loss.probability = 0.1;
  c.duplicate.probability = 0.1;
  return c;
}

struct Trace {
  std::vector<double> jitter;
  std::vector<bool> lost, dup;
  bool operator==(const Trace&) const = default;
};

Trace trace(const DirectionConfig& c, std::uint64_t seed, Direction d, int n = 1000) {
  ImpairmentState s(c, seed, d);
  Trace t;
  for (int i = 0; i < n; ++i) {
    t.jitter.push_back(s.jitter.next());
    t.lost.push_back(s.loss.next_lost());
    t.dup.push_back(s.duplicate.next_duplicated());
  }
  return t;
}

TEST(Seeds, SameSeedReplaysDifferentSeedsDiffer) {
  const DirectionConfig c = everything();
  EXPECT_EQ(trace(c, 5, Direction::kUplink), trace(c, 5, Direction::kUplink));
  EXPECT_NE(trace(c, 5, Direction::kUplink).jitter, trace(c, 6, Direction::kUplink).jitter);
  EXPECT_NE(trace(c, 5, Direction::kUplink).lost, trace(c, 6, Direction::kUplink).lost);
  // Uplink and downlink draw from independent streams of the same seed.
  EXPECT_NE(trace(c, 5, Direction::kUplink).jitter, trace(c, 5, Direction::kDownlink).jitter);
  EXPECT_NE(trace(c, 5, Direction::kUplink).dup, trace(c, 5, Direction::kDownlink).dup);
}

TEST(Seeds, StreamsAreIndependentOfEachOther) {
  // Switching loss off does not change the jitter draws.
  DirectionConfig c = everything();
  const Trace with_loss = trace(c, 9, Direction::kUplink);
  c.loss.model = LossModel::kNone;
  EXPECT_EQ(trace(c, 9, Direction::kUplink).jitter, with_loss.jitter);
  // All six stream seeds of a link seed are distinct.
  std::vector<std::uint64_t> seeds;
  for (Direction d : {Direction::kUplink, Direction::kDownlink}) {
    for (Stream s : {Stream::kJitter, Stream::kLoss, Stream::kDuplicate})
      seeds.push_back(stream_seed(1, d, s));
  }
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(std::adjacent_find(seeds.begin(), seeds.end()), seeds.end());
}

TEST(Seeds, SequenceIsFixedAcrossPlatforms) {
  // mt19937_64's 10000th output for the default seed is fixed by the C++ standard; our uniforms are its
  // top 53 bits, so the stream is the same with every standard library.
  std::mt19937_64 e;
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ull);
  RandomStream s(5489u);  // the default seed
  std::mt19937_64 ref(5489u);
  EXPECT_EQ(s.uniform(), static_cast<double>(ref() >> 11) * 0x1.0p-53);
}

}  // namespace
}  // namespace amb::link
