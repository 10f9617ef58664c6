// The frame layout of docs/hardware.md, byte by byte, and the refusals of a damaged frame.
#include "core/hardware/udp_frame.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>

namespace amb::hardware {
namespace {

template <class T>
T at(const std::uint8_t* p, std::size_t off) {
  T v;
  std::memcpy(&v, p + off, sizeof(T));
  return v;
}

TEST(UdpFrame, CommandLayoutIsTheDocumentedOne) {
  CommandFrame f;
  f.flags = kEnable;
  f.seq = 0x0102030405060708ULL;
  f.timestamp_ns = 123456789;
  f.command_V.size = 2;
  f.command_V[0] = 1.25;
  f.command_V[1] = -0.5;
  CommandBytes b{};
  encode(f, b);
  EXPECT_EQ(std::memcmp(b.data(), "AMB1", 4), 0);
  EXPECT_EQ(b[4], kCommandType);
  EXPECT_EQ(b[5], 2);
  EXPECT_EQ(at<std::uint16_t>(b.data(), 6), kEnable);
  EXPECT_EQ(b[8], 0x08);  // little-endian sequence number
  EXPECT_EQ(at<std::uint64_t>(b.data(), 8), f.seq);
  EXPECT_EQ(at<std::uint64_t>(b.data(), 16), f.timestamp_ns);
  EXPECT_EQ(at<double>(b.data(), 24), 1.25);
  EXPECT_EQ(at<double>(b.data(), 32), -0.5);
  EXPECT_EQ(at<double>(b.data(), 40), 0.0);  // unused channels are zero
  // zlib's crc32 over bytes 0..87, stored at 88.
  EXPECT_EQ(at<std::uint32_t>(b.data(), 88), static_cast<std::uint32_t>(crc32(0L, b.data(), 88)));
  CommandFrame g;
  ASSERT_EQ(decode(b.data(), b.size(), 2, g), Decode::kOk);
  EXPECT_EQ(g.seq, f.seq);
  EXPECT_EQ(g.flags, f.flags);
  EXPECT_EQ(g.command_V.size, 2u);
  EXPECT_EQ(g.command_V[1], -0.5);
}

TEST(UdpFrame, SensorLayoutIsTheDocumentedOne) {
  SensorFrame f;
  f.seq = 42;
  f.timestamp_ns = 7;
  f.echo_timestamp_ns = 99;
  f.sensor_V.size = 4;
  for (std::size_t i = 0; i < 4; ++i) f.sensor_V[i] = 0.1 * static_cast<double>(i + 1);
  f.speed_rad_s = 314.0;
  f.rotor_angle_rad = 1.5;
  f.status = kSaturated | kContact;
  f.bad_frames = 3;
  SensorBytes b{};
  encode(f, b);
  EXPECT_EQ(b[4], kSensorType);
  EXPECT_EQ(b[5], 4);
  EXPECT_EQ(at<std::uint64_t>(b.data(), 24), 99u);
  EXPECT_EQ(at<double>(b.data(), 32 + 8 * 3), 0.4);
  EXPECT_EQ(at<double>(b.data(), 96), 314.0);
  EXPECT_EQ(at<double>(b.data(), 104), 1.5);
  EXPECT_EQ(at<std::uint32_t>(b.data(), 112), kSaturated | kContact);
  EXPECT_EQ(at<std::uint32_t>(b.data(), 116), 3u);
  EXPECT_EQ(at<std::uint32_t>(b.data(), 120), static_cast<std::uint32_t>(crc32(0L, b.data(), 120)));
  SensorFrame g;
  ASSERT_EQ(decode(b.data(), b.size(), 4, g), Decode::kOk);
  EXPECT_EQ(g.seq, 42u);
  EXPECT_EQ(g.echo_timestamp_ns, 99u);
  EXPECT_EQ(g.sensor_V[2], f.sensor_V[2]);
  EXPECT_EQ(g.status, f.status);
}

TEST(UdpFrame, DamagedFramesAreRefusedWithTheReason) {
  SensorFrame f;
  f.sensor_V.size = 1;
  f.sensor_V[0] = 0.3;
  SensorBytes b{};
  encode(f, b);
  SensorFrame g;
  for (std::size_t i : {0u, 9u, 40u, 119u, 121u}) {  // any byte, the CRC's own included
    SensorBytes c = b;
    c[i] ^= 0x01;
    EXPECT_NE(decode(c.data(), c.size(), 1, g), Decode::kOk) << "byte " << i;
  }
  SensorBytes c = b;
  c[40] ^= 0x5A;
  EXPECT_EQ(decode(c.data(), c.size(), 1, g), Decode::kCrc);
  EXPECT_EQ(decode(b.data(), b.size() - 1, 1, g), Decode::kShort);
  EXPECT_EQ(decode(b.data(), b.size(), 4, g), Decode::kChannels);  // a frame for another rig
  CommandFrame cf;
  EXPECT_EQ(decode(b.data(), b.size(), 1, cf), Decode::kShort);  // a sensor frame is no command frame
  EXPECT_STREQ(decode_name(Decode::kCrc), "CRC mismatch");
}

}  // namespace
}  // namespace amb::hardware
