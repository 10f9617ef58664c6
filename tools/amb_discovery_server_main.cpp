// amb-discovery-server: a Fast DDS discovery server for multi-host runs where multicast does not reach
// (docs/architecture.md section 1; configs/deploy/). It is a participant with discovery protocol SERVER and nothing
// else: the clients ([dds] discovery_server = "IP:port") send it their discovery data and it passes each
// one what it needs. Equivalent to `fastdds discovery -i ID -l IP -p PORT` of Debian's fastdds-tools.
//
//   amb-discovery-server --listen 10.0.0.2 --port 11811 [--id 0]
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <thread>

#include "core/dds/app.hpp"
#include "core/util/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"amb-discovery-server: a Fast DDS discovery server (SERVER participant) for multi-host runs"};
  std::string listen = "0.0.0.0";
  int port = 11811;
  int id = 0;
  app.add_option("--listen,-l", listen, "IPv4 address to listen on (the address clients name)");
  app.add_option("--port,-p", port, "UDP port")->check(CLI::Range(1, 65535));
  app.add_option("--id,-i", id, "server id: its position in ROS_DISCOVERY_SERVER (GUID prefix)")
      ->check(CLI::Range(0, 255));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : amb::kExitBadInput;
  }
  spdlog::set_pattern("[%H:%M:%S.%e] [amb-discovery-server] [%l] %v");
  using namespace eprosima::fastdds::dds;
  namespace rtps = eprosima::fastrtps::rtps;
  DomainParticipantQos qos = PARTICIPANT_QOS_DEFAULT;
  qos.name("amb-discovery-server");
  auto& builtin = qos.wire_protocol().builtin;
  builtin.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::SERVER;
  if (!rtps::get_server_client_default_guidPrefix(id, qos.wire_protocol().prefix)) {
    spdlog::error("--id {}: no default GUID prefix for this server id", id);
    return amb::kExitBadInput;
  }
  rtps::Locator_t locator;
  if (!rtps::IPLocator::setIPv4(locator, listen)) {
    spdlog::error("--listen \"{}\": not an IPv4 address", listen);
    return amb::kExitBadInput;
  }
  locator.port = static_cast<std::uint32_t>(port);
  builtin.metatrafficUnicastLocatorList.push_back(locator);
  amb::dds::install_stop_signals();
  DomainParticipant* participant = DomainParticipantFactory::get_instance()->create_participant(0, qos);
  if (participant == nullptr) {
    spdlog::error("create_participant failed for the discovery server on {}:{}", listen, port);
    return 1;
  }
  spdlog::info("discovery server {} listening on {}:{} (clients: [dds] discovery_server = \"{}:{}\")", id,
               listen, port, listen, port);
  while (!amb::dds::stop_requested().load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  participant->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant);
  return 0;
}
