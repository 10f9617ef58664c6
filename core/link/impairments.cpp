#include "core/link/impairments.hpp"

#include <cmath>
#include <numbers>

namespace amb::link {

std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::uint64_t stream_seed(std::uint64_t link_seed, Direction direction, Stream stream) noexcept {
  const std::uint64_t tag =
      1 + 4 * static_cast<std::uint64_t>(direction) + static_cast<std::uint64_t>(stream);
  return splitmix64(splitmix64(link_seed) ^ splitmix64(tag * 0xD1B54A32D192ED03ull));
}

double RandomStream::standard_normal() noexcept {
  const double u1 = uniform_open();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

JitterProcess::JitterProcess(const JitterConfig& config, std::uint64_t seed)
    : config_(config),
      stream_(seed),
      innovation_gain_(std::sqrt(1.0 - config.correlation * config.correlation)) {}

double JitterProcess::next() noexcept {
  if (config_.distribution == JitterDistribution::kNone) return 0.0;
  const double e = stream_.standard_normal();
  latent_ = started_ ? config_.correlation * latent_ + innovation_gain_ * e : e;
  started_ = true;
  switch (config_.distribution) {
    case JitterDistribution::kNormal:
      return config_.mean_s + config_.std_s * latent_;
    case JitterDistribution::kUniform: {
      const double u = 0.5 * std::erfc(-latent_ / std::numbers::sqrt2);  // Phi(z)
      return config_.mean_s + config_.width_s * (u - 0.5);
    }
    case JitterDistribution::kPareto: {
      // The upper tail 1 - Phi(z) straight from erfc keeps full precision where the Pareto tail lives.
      const double tail = 0.5 * std::erfc(latent_ / std::numbers::sqrt2);
      return config_.scale_s * std::pow(tail, -1.0 / config_.shape);
    }
    case JitterDistribution::kNone:
      break;
  }
  return 0.0;
}

LossProcess::LossProcess(const LossConfig& config, std::uint64_t seed) : config_(config), stream_(seed) {}

bool LossProcess::next_lost() noexcept {
  switch (config_.model) {
    case LossModel::kNone:
      return false;
    case LossModel::kBernoulli:
      return stream_.uniform() < config_.probability;
    case LossModel::kGilbertElliott: {
      const bool lost = stream_.uniform() < (bad_ ? config_.loss_in_bad : config_.loss_in_good);
      const double move = stream_.uniform();
      bad_ = bad_ ? !(move < config_.p_bad_to_good) : move < config_.p_good_to_bad;
      return lost;
    }
  }
  return false;
}

DuplicateProcess::DuplicateProcess(const DuplicateConfig& config, std::uint64_t seed)
    : probability_(config.probability), stream_(seed) {}

ImpairmentState::ImpairmentState(const DirectionConfig& config, std::uint64_t link_seed, Direction direction)
    : jitter(config.jitter, stream_seed(link_seed, direction, Stream::kJitter)),
      loss(config.loss, stream_seed(link_seed, direction, Stream::kLoss)),
      duplicate(config.duplicate, stream_seed(link_seed, direction, Stream::kDuplicate)) {}

}  // namespace amb::link
