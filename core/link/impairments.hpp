#pragma once
// Seeded random impairments of one link direction: jitter, loss, duplication.
//
// Determinism: every random number comes from a std::mt19937_64 (its output sequence is fixed by the C++
// standard) turned into uniforms and normals by the few lines below, not by <random>'s distributions, whose
// output is implementation-defined. Each direction has three independent streams (jitter, loss,
// duplicate) seeded by SplitMix64 from (link seed, direction, stream), and each stream advances by the
// same amount for every message whatever happens to it. Hence the same seed replays the same link, and
// switching one impairment on or off does not change the draws of the others.
//
// Jitter: a latent stationary Gaussian AR(1) process z_k = rho z_{k-1} + sqrt(1 - rho^2) e_k,
// e_k ~ N(0, 1), z_0 ~ N(0, 1), is mapped to the configured marginal:
//   normal:  j = mean_s + std_s z                          (lag-1 correlation of j = rho)
//   uniform: j = mean_s + width_s (Phi(z) - 1/2)           (Gaussian copula; lag-1 correlation of j is
//                                                           (6 / pi) asin(rho / 2), slightly below rho)
//   pareto:  j = scale_s * (1 - Phi(z))^(-1 / shape)       (Gaussian copula; marginal exactly Pareto)
// so "correlation" is always the lag-1 correlation of the latent Gaussian, and rho = 0 gives independent
// draws with the exact marginal.
//
// Loss: Bernoulli, or the Gilbert-Elliott two-state Markov chain evaluated once per message: the message is
// lost with probability loss_in_good / loss_in_bad of the current state, then the state moves (good -> bad
// with p_good_to_bad, bad -> good with p_bad_to_good). The chain starts in the good state. Stationary
// P(bad) = p_gb / (p_gb + p_bg); with loss_in_good = 0 and loss_in_bad = 1 a loss burst lasts 1 / p_bg
// messages on average.
//
// Every next() is REAL-TIME SAFE: no allocation, no exception, constant time.
#include <cstdint>
#include <random>

#include "core/link/link_config.hpp"

namespace amb::link {

/// SplitMix64 finalizer (Steele, Lea and Flood, 2014): spreads nearby seeds over the 64-bit range.
std::uint64_t splitmix64(std::uint64_t x) noexcept;

enum class Stream { kJitter = 0, kLoss = 1, kDuplicate = 2 };

/// Seed of one random stream of one direction, derived from the link seed.
std::uint64_t stream_seed(std::uint64_t link_seed, Direction direction, Stream stream) noexcept;

/// Uniform and normal numbers from a mt19937_64, with a sequence fixed across standard libraries.
class RandomStream {
 public:
  explicit RandomStream(std::uint64_t seed) : engine_(seed) {}
  /// Uniform on [0, 1), 53 random bits.
  double uniform() noexcept { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform on (0, 1): never 0, so logarithms and inverse CDFs stay finite.
  double uniform_open() noexcept { return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53; }
  /// Standard normal by the Box-Muller transform (two uniforms per draw).
  double standard_normal() noexcept;

 private:
  std::mt19937_64 engine_;
};

/// Correlated jitter of one direction, in seconds (may be negative for uniform and normal).
class JitterProcess {
 public:
  JitterProcess(const JitterConfig& config, std::uint64_t seed);
  /// The jitter of the next message. REAL-TIME SAFE.
  double next() noexcept;

 private:
  JitterConfig config_;
  RandomStream stream_;
  double innovation_gain_;  // sqrt(1 - rho^2)
  double latent_ = 0.0;
  bool started_ = false;
};

/// Random loss of one direction (Bernoulli or Gilbert-Elliott).
class LossProcess {
 public:
  LossProcess(const LossConfig& config, std::uint64_t seed);
  /// Whether the next message is lost. REAL-TIME SAFE.
  bool next_lost() noexcept;
  /// Gilbert-Elliott: the state the next message will see.
  bool in_bad_state() const noexcept { return bad_; }

 private:
  LossConfig config_;
  RandomStream stream_;
  bool bad_ = false;
};

/// Random duplication of one direction.
class DuplicateProcess {
 public:
  DuplicateProcess(const DuplicateConfig& config, std::uint64_t seed);
  /// Whether the next message is duplicated (one uniform per message). REAL-TIME SAFE.
  bool next_duplicated() noexcept { return stream_.uniform() < probability_; }

 private:
  double probability_;
  RandomStream stream_;
};

/// The changing part of a direction's impairments (the direction's LinkDirection is the const part).
struct ImpairmentState {
  ImpairmentState(const DirectionConfig& config, std::uint64_t link_seed, Direction direction);

  JitterProcess jitter;
  LossProcess loss;
  DuplicateProcess duplicate;
};

}  // namespace amb::link
