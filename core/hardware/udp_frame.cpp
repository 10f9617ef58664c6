#include "core/hardware/udp_frame.hpp"

#include <zlib.h>

#include <bit>
#include <cstring>

namespace amb::hardware {

static_assert(std::endian::native == std::endian::little, "the frame layout is little-endian");
static_assert(sizeof(double) == 8);

namespace {

// Header: magic u32, type u8, channels u8, flags u16, seq u64, timestamp_ns u64 (24 bytes).
constexpr std::size_t kHeaderBytes = 24;

template <class T>
void put(std::uint8_t* p, std::size_t off, T v) noexcept {
  std::memcpy(p + off, &v, sizeof(T));
}
template <class T>
T get(const std::uint8_t* p, std::size_t off) noexcept {
  T v;
  std::memcpy(&v, p + off, sizeof(T));
  return v;
}

std::uint32_t crc_of(const std::uint8_t* p, std::size_t n) noexcept {
  return static_cast<std::uint32_t>(crc32(crc32(0L, Z_NULL, 0), p, static_cast<uInt>(n)));
}

void put_header(std::uint8_t* p, std::uint8_t type, std::size_t channels, std::uint16_t flags,
                std::uint64_t seq, std::uint64_t ts) noexcept {
  put<std::uint32_t>(p, 0, kFrameMagic);
  p[4] = type;
  p[5] = static_cast<std::uint8_t>(channels);
  put<std::uint16_t>(p, 6, flags);
  put<std::uint64_t>(p, 8, seq);
  put<std::uint64_t>(p, 16, ts);
}

void put_channels(std::uint8_t* p, std::size_t off, const ChannelVector& v) noexcept {
  for (std::size_t i = 0; i < kMaxChannels; ++i) put<double>(p, off + 8 * i, i < v.size ? v[i] : 0.0);
}

void get_channels(const std::uint8_t* p, std::size_t off, std::size_t n, ChannelVector& v) noexcept {
  v.size = n;
  for (std::size_t i = 0; i < kMaxChannels; ++i) v[i] = i < n ? get<double>(p, off + 8 * i) : 0.0;
}

Decode check(const std::uint8_t* p, std::size_t size, std::size_t want_bytes, std::uint8_t type,
             std::size_t expected_channels) noexcept {
  if (size != want_bytes) return Decode::kShort;
  if (get<std::uint32_t>(p, 0) != kFrameMagic) return Decode::kMagic;
  if (crc_of(p, want_bytes - 4) != get<std::uint32_t>(p, want_bytes - 4)) return Decode::kCrc;
  if (p[4] != type) return Decode::kType;
  if (p[5] != expected_channels || p[5] > kMaxChannels) return Decode::kChannels;
  return Decode::kOk;
}

}  // namespace

void encode(const CommandFrame& f, CommandBytes& out) noexcept {
  std::uint8_t* p = out.data();
  put_header(p, kCommandType, f.command_V.size, f.flags, f.seq, f.timestamp_ns);
  put_channels(p, kHeaderBytes, f.command_V);
  put<std::uint32_t>(p, kCommandFrameBytes - 4, crc_of(p, kCommandFrameBytes - 4));
}

void encode(const SensorFrame& f, SensorBytes& out) noexcept {
  std::uint8_t* p = out.data();
  put_header(p, kSensorType, f.sensor_V.size, 0, f.seq, f.timestamp_ns);
  put<std::uint64_t>(p, 24, f.echo_timestamp_ns);
  put_channels(p, 32, f.sensor_V);
  put<double>(p, 96, f.speed_rad_s);
  put<double>(p, 104, f.rotor_angle_rad);
  put<std::uint32_t>(p, 112, f.status);
  put<std::uint32_t>(p, 116, f.bad_frames);
  put<std::uint32_t>(p, kSensorFrameBytes - 4, crc_of(p, kSensorFrameBytes - 4));
}

Decode decode(const std::uint8_t* p, std::size_t size, std::size_t expected_channels,
              CommandFrame& out) noexcept {
  const Decode d = check(p, size, kCommandFrameBytes, kCommandType, expected_channels);
  if (d != Decode::kOk) return d;
  out.flags = get<std::uint16_t>(p, 6);
  out.seq = get<std::uint64_t>(p, 8);
  out.timestamp_ns = get<std::uint64_t>(p, 16);
  get_channels(p, kHeaderBytes, p[5], out.command_V);
  return Decode::kOk;
}

Decode decode(const std::uint8_t* p, std::size_t size, std::size_t expected_channels,
              SensorFrame& out) noexcept {
  const Decode d = check(p, size, kSensorFrameBytes, kSensorType, expected_channels);
  if (d != Decode::kOk) return d;
  out.seq = get<std::uint64_t>(p, 8);
  out.timestamp_ns = get<std::uint64_t>(p, 16);
  out.echo_timestamp_ns = get<std::uint64_t>(p, 24);
  get_channels(p, 32, p[5], out.sensor_V);
  out.speed_rad_s = get<double>(p, 96);
  out.rotor_angle_rad = get<double>(p, 104);
  out.status = get<std::uint32_t>(p, 112);
  out.bad_frames = get<std::uint32_t>(p, 116);
  return Decode::kOk;
}

const char* decode_name(Decode d) noexcept {
  switch (d) {
    case Decode::kOk:
      return "ok";
    case Decode::kShort:
      return "wrong length";
    case Decode::kMagic:
      return "wrong magic";
    case Decode::kType:
      return "wrong frame type";
    case Decode::kChannels:
      return "wrong channel count";
    case Decode::kCrc:
      return "CRC mismatch";
  }
  return "?";
}

}  // namespace amb::hardware
