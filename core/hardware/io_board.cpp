#include "core/hardware/io_board.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <limits>

#include "core/util/error.hpp"

namespace amb::hardware {

IoBoard::IoBoard(const experiment::Experiment& e, std::unique_ptr<plant::PlantBackend> plant)
    : e_(e), s_(e.hardware.io_sim), plant_(std::move(plant)), rng_(e.hardware.io_sim.seed) {
  if (e.hardware.kind != "udp_io")
    throw ConfigError("hardware.kind = \"" + e.hardware.kind +
                      "\": amb-io-sim emulates a board for kind = \"udp_io\" only");
  socket_ = UdpSocket("hardware.io_sim.listen",
                      ipv4_address("hardware.io_sim.listen", s_.listen_host, s_.listen_port));
  zero_.size = plant_->info().command_channels.size();
  held_ = zero_;
  plant_->measure(m_);
}

void IoBoard::step_plant(const ChannelVector& u) {
  const bool zero = tripped_ || !enabled_;
  plant_->step(zero ? zero_ : u);
  if (zero) ++c_.zero_output_steps;
  ++c_.steps;
  ++board_step_;
}

void IoBoard::answer(std::uint64_t echo_ts, const sockaddr_in& to, std::int64_t now, bool inject) {
  plant_->measure(m_);
  out_.seq = board_step_;
  out_.timestamp_ns = static_cast<std::uint64_t>(now);
  out_.echo_timestamp_ns = echo_ts;
  out_.sensor_V = m_.sensor_V;
  out_.speed_rad_s = m_.speed_rad_s;
  out_.rotor_angle_rad = m_.rotor_angle_rad;
  out_.status =
      (tripped_ ? kWatchdogTripped : 0u) | (m_.saturated ? kSaturated : 0u) | (m_.contact ? kContact : 0u);
  out_.bad_frames = static_cast<std::uint32_t>(c_.bad_frames);
  encode(out_, out_bytes_);
  if (inject) {
    if (s_.silent_after_s > 0.0 && static_cast<double>(board_step_) * e_.sample_time_s >= s_.silent_after_s) {
      ++c_.silent;
      return;
    }
    double u = static_cast<double>(board_step_) * e_.sample_time_s >= s_.faults_from_s
                   ? uniform_(rng_)
                   : std::numeric_limits<double>::infinity();  // before faults_from_s: none
    if ((u -= s_.lost_fraction) < 0.0) {
      ++c_.lost;
      return;
    }
    if ((u -= s_.late_fraction) < 0.0 && delayed_count_ < delayed_.size()) {
      ++c_.late;
      Delayed& d = delayed_[(delayed_head_ + delayed_count_++) % delayed_.size()];
      d.due_ns = now + static_cast<std::int64_t>(s_.late_s * 1e9);
      d.bytes = out_bytes_;
      d.to = to;
      return;
    }
    if ((u -= s_.duplicated_fraction) < 0.0) {
      ++c_.duplicated;
      socket_.send_to(out_bytes_.data(), out_bytes_.size(), to);
    } else if ((u -= s_.corrupted_fraction) < 0.0) {
      ++c_.corrupted;
      out_bytes_[40] ^= 0x5A;  // inside the first sensor value: the CRC no longer matches
    }
  }
  socket_.send_to(out_bytes_.data(), out_bytes_.size(), to);
  ++c_.answered;
}

void IoBoard::handle(const CommandFrame& f, const sockaddr_in& from, std::int64_t now) {
  if ((f.flags & kReset) != 0) {
    ++c_.resets;
    plant_->reset();
    board_step_ = 0;
    held_ = zero_;
    armed_ = tripped_ = enabled_ = false;
    answer(f.timestamp_ns, from, now, false);
    return;
  }
  if ((f.flags & kFinal) != 0) {
    ++c_.finals;
    held_ = zero_;
    armed_ = enabled_ = false;
    return;
  }
  if (f.seq < board_step_) {  // a command for a sample that is past
    ++c_.stale_frames;
    return;
  }
  if (armed_) c_.max_command_gap_ns = std::max(c_.max_command_gap_ns, now - last_frame_ns_);
  armed_ = true;
  last_frame_ns_ = now;
  const bool enable = (f.flags & kEnable) != 0;
  // The rig switched the amplifier off (its landing): the simulated amplifiers behind the board go off too.
  if (enabled_ && !enable) plant_->amplifiers_off(0.0);
  enabled_ = enable;
  // Samples whose command frame never came: the outputs held what they had (at most 100 of them).
  const std::uint64_t gap = std::min<std::uint64_t>(f.seq - board_step_, 100);
  for (std::uint64_t i = 0; i < gap; ++i) {
    step_plant(held_);
    ++c_.gap_steps;
  }
  board_step_ = f.seq;
  held_ = f.command_V;
  step_plant(held_);
  answer(f.timestamp_ns, from, now, true);
}

void IoBoard::send_due(std::int64_t now) {
  while (delayed_count_ > 0 && delayed_[delayed_head_].due_ns <= now) {
    Delayed& d = delayed_[delayed_head_];
    socket_.send_to(d.bytes.data(), d.bytes.size(), d.to);
    ++c_.answered;
    delayed_head_ = (delayed_head_ + 1) % delayed_.size();
    --delayed_count_;
  }
}

void IoBoard::poll_once(std::int64_t deadline_ns) {
  std::int64_t until = deadline_ns;
  if (delayed_count_ > 0) until = std::min(until, delayed_[delayed_head_].due_ns);
  const std::int64_t watchdog_ns = static_cast<std::int64_t>(s_.watchdog_s * 1e9);
  if (armed_ && !tripped_) until = std::min(until, last_frame_ns_ + watchdog_ns);
  sockaddr_in from{};
  const long n = socket_.receive(rx_.data(), rx_.size(), until, &from);
  const std::int64_t now = now_ns();
  if (n >= 0) {
    const Decode d = decode(rx_.data(), static_cast<std::size_t>(n), zero_.size, in_);
    if (d == Decode::kOk) {
      ++c_.command_frames;
      handle(in_, from, now);
    } else {
      ++c_.bad_frames;
    }
  }
  send_due(now);
  if (armed_ && !tripped_ && now - last_frame_ns_ > watchdog_ns) {
    tripped_ = true;
    held_ = zero_;
    ++c_.watchdog_trips;
    spdlog::warn("amb-io-sim: no command frame for {:.3f} s at board step {}: watchdog, outputs to zero",
                 s_.watchdog_s, board_step_);
  }
}

void IoBoard::serve(const std::atomic<bool>& stop) {
  while (!stop.load()) poll_once(now_ns() + 50'000'000LL);
}

}  // namespace amb::hardware
