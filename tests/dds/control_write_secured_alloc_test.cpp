// The realtime control write of tests/dds/control_write_alloc_test.cpp with DDS Security on (the identities
// of `./amb pki`: the writer is "rig" on amb_sensor, the reader in another process is "link"): the secured
// writer must match and every write succeed; the allocations it makes are measured and printed (AES-GCM
// protection of the submessage, the payload and the RTPS message goes through Fast DDS's crypto plugin,
// which allocates its buffers). The zero-allocation guarantee is for the default, unsecured profiles; the
// figure printed here is the one docs/performance.md quotes.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/participant.hpp"
#include "core/dds/security.hpp"
#include "core/util/subprocess.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::dds {
namespace {

constexpr int kDomain = 95;

ParticipantOptions options(const std::string& partition, const std::string& name,
                           const SecurityFiles& files) {
  ParticipantOptions o;
  o.domain = kDomain;
  o.qos_file = "configs/dds/qos.xml";  // tests run from the repository top
  o.partition = partition;
  o.name = name;
  o.security = files;
  return o;
}

TEST(ControlWrite, SecuredBestEffortWritesMatchAndTheirAllocationsAreMeasured) {
  const std::string dir = "/tmp/amb_secured_alloc_" + std::to_string(getpid());
  const std::string make = "tools/amb_pki.sh " + dir + " --subsea-domain 95 --shore-domain 96 >/dev/null";
  ASSERT_EQ(std::system(make.c_str()), 0) << make;
  const SecurityFiles rig = load_security_files(dir, "rig");
  const SecurityFiles link = load_security_files(dir, "link");
  const std::string partition = "control-alloc-secured-" + std::to_string(getpid());
  amb::Subprocess child = amb::Subprocess::fork_function([&]() -> int {
    Participant p(options(partition, "link-like", link));
    Reader<amb::msg::SensorSamplePubSubType> reader(p, kSensorTopic, "control_realtime");
    amb::msg::SensorSample s;
    for (;;) {
      reader.wait(std::chrono::milliseconds(50));
      while (reader.take(s)) {
      }
    }
  });
  std::size_t allocations = 0;
  int failed_writes = 0;
  {
    Participant p(options(partition, "rig-like", rig));
    Writer<amb::msg::SensorSamplePubSubType> writer(p, kSensorTopic, "control_realtime");
    EXPECT_TRUE(writer.wait_matched(1, std::chrono::seconds(30)))
        << "the secured reader process did not match";
    // Key exchange follows the match: let it finish before counting.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    amb::msg::SensorSample s;
    s.rig_id(1);
    s.channel_count(4);
    for (int k = 0; k < 200; ++k) writer.write(s);  // warm up
    for (int k = 0; k < 1000; ++k) {
      s.step(static_cast<std::uint64_t>(k));
      amb::test::AllocationCounter counter;
      const bool ok = writer.write(s);
      allocations += counter.count();
      if (!ok) ++failed_writes;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  child.kill(SIGKILL);
  child.wait();
  std::filesystem::remove_all(dir);
  EXPECT_EQ(failed_writes, 0);
  std::printf("qos.xml with DDS Security: %zu allocations in 1000 control writes (%.1f per write)\n",
              allocations, static_cast<double>(allocations) / 1000.0);
}

}  // namespace
}  // namespace amb::dds
