#include "core/hardware/udp_backend.hpp"

#include <algorithm>
#include <cmath>

#include "core/hardware/sensor_truth.hpp"
#include "core/util/error.hpp"

namespace amb::hardware {

UdpBackend::UdpBackend(plant::PlantInfo info, experiment::UdpIoSettings settings)
    : info_(std::move(info)), s_(std::move(settings)) {}

UdpBackend::~UdpBackend() { zero_outputs(); }

void UdpBackend::configure() {
  socket_ = UdpSocket("hardware.local", ipv4_address("hardware.local", s_.local_host, s_.local_port));
  socket_.connect("hardware.board", ipv4_address("hardware.board", s_.board_host, s_.board_port));
  cmd_.command_V.size = info_.command_channels.size();
  const auto window = static_cast<std::size_t>(std::max(1.0, std::round(s_.land_window_s / info_.sample_time_s)));
  window_.assign(window, 0);
  degraded_after_ = static_cast<std::uint32_t>(std::max(1.0, std::ceil(s_.land_after_bad_fraction * static_cast<double>(window) - 1e-9)));
  handshake();
}

void UdpBackend::reset() {
  amplifiers_off_ = false;
  handshake();
}

void UdpBackend::handshake() {
  cmd_.flags = kReset;
  cmd_.seq = 0;
  for (std::size_t i = 0; i < cmd_.command_V.size; ++i) cmd_.command_V[i] = 0.0;
  const std::int64_t give_up = now_ns() + static_cast<std::int64_t>(s_.connect_timeout_s * 1e9);
  bool answered = false;
  while (!answered && now_ns() < give_up) {
    cmd_.timestamp_ns = static_cast<std::uint64_t>(now_ns());
    encode(cmd_, cmd_bytes_);
    socket_.send(cmd_bytes_.data(), cmd_bytes_.size());
    const std::int64_t retry = std::min<std::int64_t>(give_up, now_ns() + 100'000'000LL);
    for (;;) {
      const long n = socket_.receive(rx_.data(), rx_.size(), retry);
      if (n < 0) break;
      if (decode(rx_.data(), static_cast<std::size_t>(n), info_.sensor_channels.size(), in_) == Decode::kOk &&
          in_.seq == 0) {
        answered = true;
        break;
      }
    }
  }
  if (!answered)
    throw ConfigError("hardware.board = \"" + s_.board_host + ":" + std::to_string(s_.board_port) +
                      "\": no answer to the reset frame within hardware.connect_timeout_s = " +
                      std::to_string(s_.connect_timeout_s) +
                      " s (is the board, or amb-io-sim, running there?)");
  last_ = in_;
  // Answers to the repeated reset frames, if any, are not part of the run.
  const std::int64_t settle = now_ns() + 20'000'000LL;
  while (socket_.receive(rx_.data(), rx_.size(), settle) >= 0) {
  }
  k_ = 0;
  have_ = true;
  measured_ = -1;
  last_seq_ = 0;
  health_ = plant::BackendHealth{};
  std::fill(window_.begin(), window_.end(), std::uint8_t{0});
  window_at_ = 0;
  exchange_.reset();
  final_sent_ = false;
}

void UdpBackend::count_bad_sample() noexcept {
  ++health_.consecutive_bad;
  if (!health_.fault && health_.consecutive_bad >= static_cast<std::uint32_t>(s_.fault_after_bad_frames)) {
    health_.fault = true;
    health_.fault_reason = "sensor frames missing, late or refused past hardware.fault_after_bad_frames";
  }
}

void UdpBackend::record_window(bool bad) noexcept {
  if (window_.empty()) return;
  health_.bad_in_window -= window_[window_at_];
  window_[window_at_] = bad ? 1 : 0;
  health_.bad_in_window += window_[window_at_];
  window_at_ = window_at_ + 1 == window_.size() ? 0 : window_at_ + 1;
  if (!health_.degraded && health_.bad_in_window >= degraded_after_) health_.degraded = true;
}

bool UdpBackend::receive_until(std::uint64_t want, std::int64_t deadline_ns) noexcept {
  for (;;) {
    const long n = socket_.receive(rx_.data(), rx_.size(), deadline_ns);
    if (n < 0) return false;
    const Decode d = decode(rx_.data(), static_cast<std::size_t>(n), info_.sensor_channels.size(), in_);
    if (d == Decode::kCrc) {
      ++health_.crc_failed;
      continue;
    }
    if (d != Decode::kOk) {
      ++health_.malformed;
      continue;
    }
    if (in_.seq == want) {
      last_ = in_;
      last_seq_ = want;
      health_.board_bad_frames = in_.bad_frames;
      if ((in_.status & kWatchdogTripped) != 0 && !health_.board_watchdog) {
        health_.board_watchdog = true;
        if (!health_.fault) {
          health_.fault = true;
          health_.fault_reason = "the board's watchdog zeroed its outputs";
        }
      }
      return true;
    }
    if (in_.seq == last_seq_) {
      ++health_.duplicated;
    } else if (in_.seq < want) {
      ++health_.late;
    } else {
      ++health_.out_of_sequence;
    }
  }
}

void UdpBackend::measure(plant::Measurement& out) noexcept {
  if (!have_) have_ = receive_until(static_cast<std::uint64_t>(k_), now_ns());  // arrived since: no wait
  if (measured_ != k_) {
    measured_ = k_;
    if (have_) {
      ++health_.frames_ok;
      health_.consecutive_bad = 0;
    } else {
      ++health_.missing;
      count_bad_sample();
    }
    record_window(!have_);
  }
  out.step = k_;
  out.time_s = static_cast<double>(k_) * info_.sample_time_s;
  const double range = info_.sensor_limit_V;
  bool saturated = (last_.status & kSaturated) != 0;
  out.sensor_V.size = info_.sensor_channels.size();
  for (std::size_t i = 0; i < out.sensor_V.size; ++i) {
    const double v = last_.sensor_V[i];
    // A reading beyond the ADC range (or not a number) is not trusted: clipped and flagged.
    if (!std::isfinite(v) || std::abs(v) > range) saturated = true;
    out.sensor_V[i] = std::isfinite(v) ? std::clamp(v, -range, range) : 0.0;
  }
  out.saturated = saturated;
  out.speed_rad_s = last_.speed_rad_s;
  out.rotor_angle_rad = last_.rotor_angle_rad;
  out.contact = (last_.status & kContact) != 0;
}

plant::StepStatus UdpBackend::step(const ChannelVector& command_V) noexcept {
  const double limit = info_.command_limit_V;
  for (std::size_t i = 0; i < cmd_.command_V.size; ++i) {
    const double u = i < command_V.size ? command_V[i] : 0.0;
    cmd_.command_V[i] = amplifiers_off_ || !std::isfinite(u) ? 0.0 : std::clamp(u, -limit, limit);
  }
  cmd_.flags = amplifiers_off_ ? 0 : kEnable;
  cmd_.seq = static_cast<std::uint64_t>(k_);
  const std::int64_t sent = now_ns();
  cmd_.timestamp_ns = static_cast<std::uint64_t>(sent);
  encode(cmd_, cmd_bytes_);
  socket_.send(cmd_bytes_.data(), cmd_bytes_.size());  // refused by the kernel: the answer goes missing
  ++k_;
  have_ = receive_until(static_cast<std::uint64_t>(k_),
                        sent + static_cast<std::int64_t>(s_.receive_timeout_s * 1e9));
  if (have_) exchange_.record(now_ns() - sent);
  return plant::StepStatus::kOk;
}

void UdpBackend::truth(plant::Truth& out) const noexcept {
  sensor_truth(info_, k_, last_.sensor_V, last_.speed_rad_s, last_.rotor_angle_rad,
               (last_.status & kContact) != 0, out);
}

void UdpBackend::zero_outputs() noexcept {
  if (!socket_.is_open() || final_sent_) return;
  final_sent_ = true;
  cmd_.flags = kFinal;
  cmd_.seq = static_cast<std::uint64_t>(k_);
  cmd_.timestamp_ns = static_cast<std::uint64_t>(now_ns());
  for (std::size_t i = 0; i < cmd_.command_V.size; ++i) cmd_.command_V[i] = 0.0;
  encode(cmd_, cmd_bytes_);
  socket_.send(cmd_bytes_.data(), cmd_bytes_.size());
}

}  // namespace amb::hardware
