// The control path's realtime DDS writes (SensorSample from the rig's step, ActuatorCommand from the
// controller's update, both from the link's release) are made in the real-time loops. With the default
// profiles (configs/dds/qos.xml, UDPv4 only) a best-effort write of the control_realtime profile allocates
// nothing; this test holds it to that, against a reader in another process. (Fast DDS's shared-memory
// transport, configs/dds/qos_shm.xml, allocates in every write, in SharedMemTransport::copy_to_shared_buffer:
// that is why it is not the default.)
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/participant.hpp"
#include "core/util/subprocess.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::dds {
namespace {

constexpr int kDomain = 94;
constexpr const char* kTopic = "amb_test_sensor";

ParticipantOptions options(const std::string& qos_file, const std::string& partition,
                           const std::string& name) {
  ParticipantOptions o;
  o.domain = kDomain;
  o.qos_file = qos_file;  // tests run from the repository top
  o.partition = partition;
  o.name = name;
  return o;
}

// Allocations of 1000 best-effort writes at 5 kHz to a reader in a child process that takes everything.
// Forks before this process has any DDS participant: call it once per test binary.
std::size_t allocations_per_1000_writes(const std::string& qos_file) {
  const std::string partition = "control-alloc-" + std::to_string(getpid());
  amb::Subprocess child = amb::Subprocess::fork_function([&]() -> int {
    Participant p(options(qos_file, partition, "shore-like"));
    Reader<amb::msg::SensorSamplePubSubType> reader(p, kTopic, "control_realtime");
    amb::msg::SensorSample s;
    for (;;) {
      reader.wait(std::chrono::milliseconds(50));
      while (reader.take(s)) {
      }
    }
  });
  std::size_t allocations = 0;
  {
    Participant p(options(qos_file, partition, "rig-like"));
    Writer<amb::msg::SensorSamplePubSubType> writer(p, kTopic, "control_realtime");
    EXPECT_TRUE(writer.wait_matched(1, std::chrono::seconds(20))) << "the reader process did not match";
    amb::msg::SensorSample s;
    s.rig_id(1);
    s.channel_count(4);
    for (int k = 0; k < 200; ++k) writer.write(s);  // warm up
    for (int k = 0; k < 1000; ++k) {
      s.step(static_cast<std::uint64_t>(k));
      amb::test::AllocationCounter counter;
      EXPECT_TRUE(writer.write(s));
      allocations += counter.count();
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  child.kill(SIGKILL);
  child.wait();
  return allocations;
}

TEST(ControlWrite, BestEffortWritesWithTheDefaultProfilesAllocateNothing) {
  const std::size_t n = allocations_per_1000_writes("configs/dds/qos.xml");
  std::printf("qos.xml: %zu allocations in 1000 control writes\n", n);
  EXPECT_EQ(n, 0u);
}

}  // namespace
}  // namespace amb::dds
