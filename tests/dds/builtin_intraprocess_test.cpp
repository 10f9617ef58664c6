// Two participants of one process that discover each other match their builtin liveliness (WLP) endpoints,
// and with Fast DDS 2.9.1's intraprocess delivery of builtin traffic their two event threads can deadlock,
// each holding its own participant's discovery mutex and waiting for the other's
// (dds::keep_builtin_traffic_between_processes). In a run this is amb-link's, amb-monitor's and amb-run's
// subsea and shore participants with [dds] discovery_server, which relays across domains; here two
// participants of one domain, which discover each other without a server. Their writers assert liveliness
// every 2 ms, so that the event threads meet often. The test fails when tearing the participants down does
// not finish: without the remedy it deadlocked in 5 runs of 5, with it it passed 6 of 6 (3 s each).
#include <gtest/gtest.h>
#include <unistd.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/participant.hpp"

namespace amb::dds {
namespace {

using namespace eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

constexpr int kDomain = 96;

/// A writer whose AUTOMATIC liveliness is asserted every 2 ms (lease 10 ms).
DataWriter* fast_liveliness_writer(Participant& p) {
  DataWriterQos qos = DATAWRITER_QOS_DEFAULT;
  qos.liveliness().kind = AUTOMATIC_LIVELINESS_QOS;
  qos.liveliness().lease_duration = eprosima::fastrtps::Duration_t(0, 10'000'000);
  qos.liveliness().announcement_period = eprosima::fastrtps::Duration_t(0, 2'000'000);
  TypeSupport type(new amb::msg::ActuatorCommandPubSubType());
  return p.publisher()->create_datawriter(p.topic("amb_test_builtin_intraprocess", type), qos);
}

/// The names of the participants a participant has discovered.
class DiscoveredNames : public DomainParticipantListener {
 public:
  void on_participant_discovery(DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) return;
    std::lock_guard<std::mutex> lock(mu_);
    names_.insert(info.info.m_participantName.to_string());
  }
  bool saw(const std::string& name) {
    std::lock_guard<std::mutex> lock(mu_);
    return names_.count(name) > 0;
  }

 private:
  std::mutex mu_;
  std::set<std::string> names_;
};

TEST(BuiltinIntraprocess, TwoParticipantsOfOneProcessThatDiscoverEachOtherStopInTime) {
  const auto options = [](const char* name) {
    ParticipantOptions o;
    o.domain = kDomain;
    o.name = name;
    o.qos_file = "configs/dds/qos.xml";  // UDP only, as the netns test runs
    o.partition = "builtin-intraprocess-" + std::to_string(getpid());
    return o;
  };
  DiscoveredNames seen_by_subsea;  // outlives both participants
  auto subsea = std::make_unique<Participant>(options("subsea-like"));
  subsea->get()->set_listener(&seen_by_subsea);
  auto shore = std::make_unique<Participant>(options("shore-like"));
  EXPECT_EQ(eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings().intraprocess_delivery,
            eprosima::fastrtps::INTRAPROCESS_USER_DATA_ONLY);
  ASSERT_NE(fast_liveliness_writer(*subsea), nullptr);
  ASSERT_NE(fast_liveliness_writer(*shore), nullptr);
  // Each participant discovers the other (and with it its builtin endpoints).
  const bool discovered = wait_until([&] { return seen_by_subsea.saw("shore-like"); }, std::chrono::seconds(10));
  ASSERT_TRUE(discovered) << "the two participants did not discover each other";
  std::this_thread::sleep_for(std::chrono::seconds(3));  // about 1500 liveliness assertions each

  // Tear down on another thread: a deadlocked participant never finishes, and nothing here can free it.
  auto done = std::async(std::launch::async, [&] {
    subsea.reset();
    shore.reset();
  });
  if (done.wait_for(std::chrono::seconds(20)) != std::future_status::ready) {
    std::fprintf(stderr, "[  FAILED  ] the participants did not stop within 20 s: deadlocked\n");
    std::fflush(stderr);
    std::_Exit(1);
  }
}

}  // namespace
}  // namespace amb::dds
