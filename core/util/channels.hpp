#pragma once
// Fixed-capacity channel vectors used on the real-time path (no allocation). The capacity matches
// the DDS types in idl/amb_types.idl.
#include <array>
#include <cstddef>
#include <limits>

namespace amb {

inline constexpr std::size_t kMaxChannels = 8;
/// The forecast an actuator command carries: steps times channels at most (amb::msg::kMaxForecastValues).
inline constexpr std::size_t kMaxForecastValues = 128;

/// A small vector of doubles with fixed capacity; `size` entries are in use. NaN means "no value".
struct ChannelVector {
  std::array<double, kMaxChannels> value{};
  std::size_t size = 0;

  double& operator[](std::size_t i) { return value[i]; }
  double operator[](std::size_t i) const { return value[i]; }
  const double* data() const { return value.data(); }
  double* data() { return value.data(); }
};

inline constexpr double kNoValue = std::numeric_limits<double>::quiet_NaN();

}  // namespace amb
