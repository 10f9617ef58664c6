// DDS Liveliness at a reader (dds::MatchCounter, every dds::Reader's listener): a writer in another process
// killed with SIGKILL leaves the reader's alive set, and the reader counts it. The control_realtime profiles
// of configs/dds/qos.xml as shipped, with the participant lease cut from 10 s to 2 s so that the test does
// not wait for 10 s (Fast DDS 2.9 holds an AUTOMATIC writer alive as long as its participant).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/participant.hpp"
#include "core/util/subprocess.hpp"

namespace amb::dds {
namespace {

constexpr int kDomain = 95;
constexpr const char* kTopic = "amb_test_liveliness";

/// configs/dds/qos.xml with a 2 s participant lease announced every 0.5 s, in a file of this test.
std::string short_lease_qos() {
  std::ifstream in("configs/dds/qos.xml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  const std::string lease = "<leaseDuration><sec>10</sec></leaseDuration>";
  const std::string announce = "<leaseAnnouncement><sec>1</sec></leaseAnnouncement>";
  const auto a = xml.find(lease), b = xml.find(announce);
  if (a == std::string::npos || b == std::string::npos) return "";
  xml.replace(xml.find(lease), lease.size(), "<leaseDuration><sec>2</sec></leaseDuration>");
  xml.replace(xml.find(announce), announce.size(),
              "<leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>");
  const std::string file = "/tmp/amb_liveliness_test_" + std::to_string(getpid()) + ".xml";
  std::ofstream(file) << xml;
  return file;
}

ParticipantOptions options(const std::string& qos, const std::string& partition, const std::string& name) {
  ParticipantOptions o;
  o.domain = kDomain;
  o.qos_file = qos;
  o.partition = partition;
  o.name = name;
  return o;
}

TEST(Liveliness, AKilledWritersProcessLeavesTheAliveSetAndIsCounted) {
  const std::string qos = short_lease_qos();
  ASSERT_FALSE(qos.empty()) << "configs/dds/qos.xml no longer has the participant lease this test edits";
  const std::string partition = "liveliness-" + std::to_string(getpid());
  // The writer's process first, before this one has any participant (fork).
  amb::Subprocess child = amb::Subprocess::fork_function([&]() -> int {
    Participant p(options(qos, partition, "link-like"));
    Writer<amb::msg::ActuatorCommandPubSubType> writer(p, kTopic, "control_realtime");
    amb::msg::ActuatorCommand c;
    for (;;) {
      writer.write(c);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  Participant p(options(qos, partition, "rig-like"));
  Reader<amb::msg::ActuatorCommandPubSubType> reader(p, kTopic, "control_realtime");
  ASSERT_TRUE(reader.wait_matched(1, std::chrono::seconds(20))) << "the writer process did not match";
  ASSERT_TRUE(wait_until([&] { return reader.writers_alive() == 1; }, std::chrono::seconds(10)));
  EXPECT_EQ(reader.liveliness_lost(), 0u);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // alive past one lease while it writes
  EXPECT_EQ(reader.liveliness_lost(), 0u);
  child.kill(SIGKILL);
  child.wait();
  const auto killed = std::chrono::steady_clock::now();
  EXPECT_TRUE(wait_until([&] { return reader.liveliness_lost() >= 1; }, std::chrono::seconds(10)));
  const double after_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  std::printf("liveliness lost %.2f s after the kill (participant lease 2 s)\n", after_s);
  EXPECT_EQ(reader.liveliness_lost(), 1u);
  EXPECT_EQ(reader.writers_alive(), 0);
  std::remove(qos.c_str());
}

}  // namespace
}  // namespace amb::dds
