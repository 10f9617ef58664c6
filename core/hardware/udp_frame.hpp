#pragma once
// The frames amb-rig and a board (an FPGA or DSP beside the rig, or amb-io-sim) exchange over UDP each
// sample, laid out in docs/hardware.md. Fixed-size, little-endian, IEEE 754 binary64 values, a CRC-32
// (zlib's crc32, the polynomial of Ethernet) over every byte before it.
//
//   sample k:  amb-rig sends CommandFrame{seq = k, command_V held over [t_k, t_k+1)};
//              the board applies it and answers SensorFrame{seq = k + 1, sensors at t_k+1,
//              echo_timestamp_ns = the command's timestamp}.
//   start:     CommandFrame{flags = kReset, seq = 0}: the board zeroes its outputs, restarts its
//              sequence and answers SensorFrame{seq = 0}. Its watchdog arms on the first kEnable frame.
//   end:       CommandFrame{flags = kFinal, zero volts}: outputs to zero, amplifier disabled.
//
// encode_* and decode_* are REAL-TIME SAFE: no allocation, no exception; decode says why a frame is refused.
#include <array>
#include <cstddef>
#include <cstdint>

#include "core/util/channels.hpp"

namespace amb::hardware {

inline constexpr std::uint32_t kFrameMagic = 0x31424D41;  // "AMB1" in the first four bytes
inline constexpr std::uint8_t kCommandType = 1;
inline constexpr std::uint8_t kSensorType = 2;
inline constexpr std::size_t kCommandFrameBytes = 92;
inline constexpr std::size_t kSensorFrameBytes = 124;

// CommandFrame::flags
inline constexpr std::uint16_t kEnable = 1u << 0;  // amplifier enabled: the board drives command_V
inline constexpr std::uint16_t kReset = 1u << 1;   // start of a run: outputs zero, sequence restarts at 0
inline constexpr std::uint16_t kFinal = 1u << 2;   // end of a run: outputs zero, amplifier disabled
// SensorFrame::status
inline constexpr std::uint32_t kWatchdogTripped = 1u << 0;  // the board's outputs are zero (latched)
inline constexpr std::uint32_t kSaturated = 1u << 1;        // a sensor reading clipped at the ADC range
inline constexpr std::uint32_t kContact = 1u << 2;          // touchdown (emulator: the plant's contact)

struct CommandFrame {
  std::uint16_t flags = 0;
  std::uint64_t seq = 0;
  std::uint64_t timestamp_ns = 0;  // the sender's CLOCK_MONOTONIC
  ChannelVector command_V;
};

struct SensorFrame {
  std::uint64_t seq = 0;
  std::uint64_t timestamp_ns = 0;       // the board's clock
  std::uint64_t echo_timestamp_ns = 0;  // timestamp_ns of the command frame this answers (0: none)
  ChannelVector sensor_V;
  double speed_rad_s = 0.0;
  double rotor_angle_rad = 0.0;  // keyphasor angle in [0, 2 pi)
  std::uint32_t status = 0;
  std::uint32_t bad_frames = 0;  // command frames the board refused so far (bad CRC, magic, length)
};

enum class Decode { kOk, kShort, kMagic, kType, kChannels, kCrc };

using CommandBytes = std::array<std::uint8_t, kCommandFrameBytes>;
using SensorBytes = std::array<std::uint8_t, kSensorFrameBytes>;

void encode(const CommandFrame& f, CommandBytes& out) noexcept;
void encode(const SensorFrame& f, SensorBytes& out) noexcept;
/// `expected_channels`: the channel count the receiver was configured for (a frame for another rig fails).
Decode decode(const std::uint8_t* data, std::size_t size, std::size_t expected_channels,
              CommandFrame& out) noexcept;
Decode decode(const std::uint8_t* data, std::size_t size, std::size_t expected_channels,
              SensorFrame& out) noexcept;
const char* decode_name(Decode d) noexcept;

}  // namespace amb::hardware
