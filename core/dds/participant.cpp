#include "core/dds/participant.hpp"

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <cstdlib>
#include <mutex>
#include <set>
#include <thread>

namespace amb::dds {

using eprosima::fastdds::dds::DomainParticipantFactory;
using eprosima::fastrtps::types::ReturnCode_t;

void load_qos_profiles(const std::string& qos_file) {
  static std::mutex mu;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mu);
  if (qos_file.empty() || loaded.count(qos_file)) return;
  if (DomainParticipantFactory::get_instance()->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot load the DDS QoS profile file " + qos_file);
  }
  loaded.insert(qos_file);
}

void keep_builtin_traffic_between_processes() {
  // Two participants of one process that discover each other match their builtin endpoints too. With
  // intraprocess delivery, Fast DDS 2.9.1 delivers one participant's liveliness (WLP) message into the
  // other's reader on its event thread while holding its own discovery (PDP) mutex; when both event threads
  // do so at once, each waits for the other's mutex for ever (an ABBA deadlock, eProsima/Fast-DDS pull
  // request 3115 "Fixing deadlock in WLP"). It happens with [dds] discovery_server: the server ignores
  // domains, so amb-link's, amb-monitor's and amb-run's subsea and shore participants discover each other
  // (tests/integration/netns_test.sh discovery_server hung 2 runs in 12 that way; tests/dds/
  // builtin_intraprocess_test.cpp deadlocks every time without this). Builtin traffic over the transport has
  // no such path; user data keeps its intraprocess delivery.
  using eprosima::fastrtps::xmlparser::XMLProfileManager;
  auto settings = XMLProfileManager::library_settings();
  if (settings.intraprocess_delivery == eprosima::fastrtps::INTRAPROCESS_FULL) {
    settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_USER_DATA_ONLY;
    XMLProfileManager::library_settings(settings);
  }
}

eprosima::fastdds::rtps::RemoteServerList_t discovery_server_list(const std::string& ip_port) {
  const auto colon = ip_port.rfind(':');
  eprosima::fastrtps::rtps::Locator_t probe;
  const bool port_ok = colon != std::string::npos && colon + 1 < ip_port.size() &&
                       ip_port.find_first_not_of("0123456789", colon + 1) == std::string::npos &&
                       std::stoul(ip_port.substr(colon + 1)) > 0 && std::stoul(ip_port.substr(colon + 1)) < 65536;
  if (!port_ok || !eprosima::fastrtps::rtps::IPLocator::setIPv4(probe, ip_port.substr(0, colon))) {
    throw std::invalid_argument("dds.discovery_server = \"" + ip_port + "\": must be \"IPv4:port\"");
  }
  eprosima::fastdds::rtps::RemoteServerList_t servers;
  // Fast DDS's own parser of ROS_DISCOVERY_SERVER: position 0 in the list = server id 0 (its GUID prefix).
  if (!eprosima::fastdds::rtps::load_environment_server_info(ip_port, servers) || servers.empty()) {
    throw std::invalid_argument("dds.discovery_server = \"" + ip_port + "\": not accepted by Fast DDS");
  }
  return servers;
}

std::string effective_partition(const ParticipantOptions& options) {
  if (options.discovery_server.empty()) return options.partition;
  return options.partition + "@d" + std::to_string(options.domain);
}

bool wait_until(const std::function<bool()>& ready, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!ready()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

Participant::Participant(const ParticipantOptions& options) : options_(options) {
  // AMB_FASTDDS_VERBOSE=1: Fast DDS's warnings and infos too (its security plugins explain themselves there).
  if (std::getenv("AMB_FASTDDS_VERBOSE") != nullptr)
    eprosima::fastdds::dds::Log::SetVerbosity(eprosima::fastdds::dds::Log::Kind::Info);
  load_qos_profiles(options_.qos_file);
  keep_builtin_traffic_between_processes();
  auto* factory = DomainParticipantFactory::get_instance();
  eprosima::fastdds::dds::DomainParticipantQos qos;
  if (options_.qos_file.empty() ||
      factory->get_participant_qos_from_profile("amb_participant", qos) != ReturnCode_t::RETCODE_OK) {
    qos = eprosima::fastdds::dds::PARTICIPANT_QOS_DEFAULT;
  }
  qos.name(options_.name);
  for (const std::string& peer : options_.initial_peers) {
    eprosima::fastrtps::rtps::Locator_t loc;
    std::string host = peer;
    std::uint32_t port = 0;
    if (const auto colon = peer.rfind(':'); colon != std::string::npos) {
      host = peer.substr(0, colon);
      port = static_cast<std::uint32_t>(std::stoul(peer.substr(colon + 1)));
    }
    if (!eprosima::fastrtps::rtps::IPLocator::setIPv4(loc, host)) {
      throw std::runtime_error("dds.initial_peers: \"" + peer + "\" is not an IPv4 address");
    }
    if (port != 0) {
      loc.port = port;
      qos.wire_protocol().builtin.initialPeersList.push_back(loc);
    } else {
      // Without a port, announce to the metatraffic unicast ports of the first participants of the domain
      // (RTPS well-known ports: 7400 + 250 d + 10 + 2 i).
      for (std::uint32_t i = 0; i < 4; ++i) {
        loc.port = 7400 + 250 * static_cast<std::uint32_t>(options_.domain) + 10 + 2 * i;
        qos.wire_protocol().builtin.initialPeersList.push_back(loc);
      }
    }
  }
  if (!options_.discovery_server.empty()) {
    auto& discovery = qos.wire_protocol().builtin.discovery_config;
    discovery.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT;
    discovery.m_DiscoveryServers = discovery_server_list(options_.discovery_server);
  }
  apply_security(options_.security, qos);
  participant_ = factory->create_participant(options_.domain, qos);
  if (participant_ == nullptr) {
    throw std::runtime_error("create_participant failed for domain " + std::to_string(options_.domain) +
                             (options_.security.enabled()
                                  ? " with DDS Security as identity \"" + options_.security.identity +
                                        "\" (are its permissions granted for this domain? see the Fast DDS "
                                        "messages above)"
                                  : std::string()));
  }
  eprosima::fastdds::dds::PublisherQos pq = eprosima::fastdds::dds::PUBLISHER_QOS_DEFAULT;
  eprosima::fastdds::dds::SubscriberQos sq = eprosima::fastdds::dds::SUBSCRIBER_QOS_DEFAULT;
  if (const std::string partition = effective_partition(options_); !partition.empty()) {
    pq.partition().push_back(partition.c_str());
    sq.partition().push_back(partition.c_str());
  }
  publisher_ = participant_->create_publisher(pq);
  if (publisher_ == nullptr) throw std::runtime_error("create_publisher failed (domain " + std::to_string(options_.domain) + ")");
  subscriber_ = participant_->create_subscriber(sq);
  if (subscriber_ == nullptr) throw std::runtime_error("create_subscriber failed (domain " + std::to_string(options_.domain) + ")");
}

Participant::~Participant() {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

eprosima::fastdds::dds::Topic* Participant::topic(const std::string& topic_name, eprosima::fastdds::dds::TypeSupport type) {
  if (auto it = topics_.find(topic_name); it != topics_.end()) return it->second;
  const std::string type_name = type.get_type_name();
  if (participant_->find_type(type_name).empty()) {
    if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("register_type failed for " + type_name);
    }
  }
  auto* t = participant_->create_topic(topic_name, type_name, eprosima::fastdds::dds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw std::runtime_error("create_topic failed for " + topic_name + " (" + type_name + ")");
  topics_[topic_name] = t;
  return t;
}

}  // namespace amb::dds
