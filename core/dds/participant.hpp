#pragma once
// Fast DDS plumbing shared by the four processes: one RAII participant per domain, and typed writers
// and readers created by QoS profile name from configs/dds/qos.xml.
//
//   amb::dds::Participant shore({.domain = 10, .qos_file = "...", .partition = "run-42"});
//   amb::dds::Writer<amb::msg::ActuatorCommandPubSubType> cmd(shore, amb::dds::kCommandTopic, "control_lockstep");
//   cmd.write(sample);                         // REAL-TIME SAFE: returns false on failure, never throws
//
// Every create_* is checked and a failure throws std::runtime_error naming the entity, the topic and
// the profile. The participant's destructor deletes everything it contains.
#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/dds/security.hpp"

namespace amb::dds {

// Topic names (docs/architecture.md section 3).
inline constexpr const char* kSensorTopic = "amb_sensor";
inline constexpr const char* kCommandTopic = "amb_command";
inline constexpr const char* kRigStatusTopic = "amb_rig_status";
inline constexpr const char* kControllerStatusTopic = "amb_controller_status";
inline constexpr const char* kLinkStatsTopic = "amb_link_stats";
// The log path (one batch message per ~2 ms, idl/amb_types.idl "The log path"; read by the monitor).
inline constexpr const char* kRigLogTopic = "amb_rig_log";      // RigLogBatch, subsea domain
inline constexpr const char* kShoreLogTopic = "amb_shore_log";  // ShoreLogBatch, shore domain
inline constexpr const char* kLinkLogTopic = "amb_link_log";    // LinkSampleBatch, shore domain
inline constexpr const char* kProcessStateTopic = "amb_process_state";
inline constexpr const char* kExperimentControlTopic = "amb_experiment_control";

struct ParticipantOptions {
  int domain = 0;
  std::string qos_file;                    // loaded once per process ("" = Fast DDS defaults)
  std::string name = "amb";
  std::string partition;                   // "" = the default partition
  std::vector<std::string> initial_peers;  // "IP" or "IP:port" (unicast discovery, multi-host)
  // "IP:port" of a Fast DDS discovery server ("" = simple discovery). The participant becomes a CLIENT of
  // server id 0 (GUID prefix 44.53.00.5f.45.50.52.4f.53.49.4d.41, as `fastdds discovery -i 0` and
  // amb-discovery-server use). A discovery server ignores domain ids, so the domain is appended to the
  // partition ("<partition>@d<domain>") to keep the shore and subsea domains apart through one server.
  std::string discovery_server;
  // DDS Security (core/dds/security.hpp): this participant's checked identity, permissions and the CA;
  // empty = unsecured, as the default profiles are.
  SecurityFiles security;
};

/// Parses "IP:port" into the server list of a discovery-server client (server id 0). Throws
/// std::invalid_argument naming the value when it is not an IPv4 address with a port.
eprosima::fastdds::rtps::RemoteServerList_t discovery_server_list(const std::string& ip_port);

/// The partition the participant's publisher and subscriber use (see ParticipantOptions::discovery_server).
std::string effective_partition(const ParticipantOptions& options);

/// Loads the XML profile file once per process (later calls with the same file do nothing).
void load_qos_profiles(const std::string& qos_file);
/// Builtin (discovery, liveliness) traffic between two participants of one process goes over the transport,
/// not Fast DDS's intraprocess path, which can deadlock in Fast DDS 2.9.1 (participant.cpp). User data keeps
/// its intraprocess delivery. Every Participant calls it before it is created.
void keep_builtin_traffic_between_processes();

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  Participant(Participant&&) = delete;
  Participant& operator=(Participant&&) = delete;

  /// The topic of `type_name` (registering the type on first use).
  eprosima::fastdds::dds::Topic* topic(const std::string& topic_name, eprosima::fastdds::dds::TypeSupport type);
  eprosima::fastdds::dds::Publisher* publisher() { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() { return subscriber_; }
  eprosima::fastdds::dds::DomainParticipant* get() { return participant_; }
  const ParticipantOptions& options() const { return options_; }

 private:
  ParticipantOptions options_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

/// Counts matched remote endpoints, and for a reader the Liveliness QoS's events (configs/dds/qos.xml
/// gives the control topics a lease): each time DDS declares a matched writer not alive, and how many are
/// alive now. Called on Fast DDS's threads; read from any thread.
class MatchCounter : public eprosima::fastdds::dds::DataWriterListener,
                     public eprosima::fastdds::dds::DataReaderListener {
 public:
  void on_liveliness_changed(eprosima::fastdds::dds::DataReader*,
                             const eprosima::fastdds::dds::LivelinessChangedStatus& s) override {
    // A writer leaves the alive set when its lease passes (not alive) or when discovery drops its
    // participant (the participant lease, configs/dds/qos.xml): Fast DDS 2.9 keeps an AUTOMATIC writer of a
    // killed process alive until the latter.
    if (s.alive_count_change < 0) liveliness_lost_.fetch_add(static_cast<std::uint64_t>(-s.alive_count_change));
    alive_.store(s.alive_count);
  }
  std::uint64_t liveliness_lost() const { return liveliness_lost_.load(); }
  int alive() const { return alive_.load(); }
  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& s) override {
    matched_.store(s.current_count);
  }
  void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& s) override {
    matched_.store(s.current_count);
  }
  int matched() const { return matched_.load(); }

 private:
  std::atomic<int> matched_{0};
  std::atomic<std::uint64_t> liveliness_lost_{0};
  std::atomic<int> alive_{0};
};

/// Waits until `ready()` or the timeout; returns ready().
bool wait_until(const std::function<bool()>& ready, std::chrono::milliseconds timeout);

template <typename PubSubType>
class Writer {
 public:
  using Sample = typename PubSubType::type;

  Writer(Participant& p, const std::string& topic_name, const std::string& profile) {
    auto* topic = p.topic(topic_name, eprosima::fastdds::dds::TypeSupport(new PubSubType()));
    writer_ = p.publisher()->create_datawriter_with_profile(topic, profile, &listener_,
                                                            eprosima::fastdds::dds::StatusMask::publication_matched());
    if (writer_ == nullptr) {
      throw std::runtime_error("create_datawriter failed for topic " + topic_name + " with QoS profile \"" + profile +
                               "\" (is the profile in " + p.options().qos_file + "?)");
    }
    publisher_ = p.publisher();
  }
  ~Writer() {
    if (writer_ != nullptr) publisher_->delete_datawriter(writer_);
  }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// REAL-TIME SAFE (fixed-size types, preallocated history): false if the write failed.
  bool write(const Sample& s) noexcept { return writer_->write(const_cast<Sample*>(&s)); }
  int matched() const { return listener_.matched(); }
  bool wait_matched(int n, std::chrono::milliseconds timeout) const {
    return wait_until([&] { return matched() >= n; }, timeout);
  }
  /// Blocks until every matched reliable reader acknowledged all samples (or the timeout).
  bool wait_acknowledged(std::chrono::milliseconds timeout) {
    return writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(static_cast<double>(timeout.count()) * 1e-3)) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  eprosima::fastdds::dds::DataWriter* get() { return writer_; }

 private:
  MatchCounter listener_;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

template <typename PubSubType>
class Reader {
 public:
  using Sample = typename PubSubType::type;

  /// With own_waitset = false the caller attaches condition() to a WaitSet of its own (one thread
  /// waiting on several readers); wait() must not be used then.
  Reader(Participant& p, const std::string& topic_name, const std::string& profile, bool own_waitset = true)
      : own_waitset_(own_waitset) {
    auto* topic = p.topic(topic_name, eprosima::fastdds::dds::TypeSupport(new PubSubType()));
    eprosima::fastdds::dds::StatusMask mask = eprosima::fastdds::dds::StatusMask::subscription_matched();
    mask << eprosima::fastdds::dds::StatusMask::liveliness_changed();
    reader_ = p.subscriber()->create_datareader_with_profile(topic, profile, &listener_, mask);
    if (reader_ == nullptr) {
      throw std::runtime_error("create_datareader failed for topic " + topic_name + " with QoS profile \"" + profile +
                               "\" (is the profile in " + p.options().qos_file + "?)");
    }
    subscriber_ = p.subscriber();
    reader_->get_statuscondition().set_enabled_statuses(eprosima::fastdds::dds::StatusMask::data_available());
    if (own_waitset_) {
      waitset_.attach_condition(reader_->get_statuscondition());
      waitset_.attach_condition(wake_);
      active_.reserve(4);  // every condition the wait set holds, and room to spare
    }
  }
  ~Reader() {
    if (own_waitset_) {
      waitset_.detach_condition(wake_);
      waitset_.detach_condition(reader_->get_statuscondition());
    }
    subscriber_->delete_datareader(reader_);
  }
  eprosima::fastdds::dds::Condition& condition() { return reader_->get_statuscondition(); }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// Takes the next valid sample into `out`. REAL-TIME SAFE for fixed-size types.
  bool take(Sample& out) noexcept {
    eprosima::fastdds::dds::SampleInfo info;
    while (reader_->take_next_sample(&out, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) return true;
    }
    return false;
  }
  /// Takes the next valid sample into `out` and when Fast DDS received it, in ns on the system clock
  /// (CLOCK_REALTIME, as Fast DDS stamps receptions). REAL-TIME SAFE for fixed-size types.
  bool take(Sample& out, std::int64_t& reception_realtime_ns) noexcept {
    eprosima::fastdds::dds::SampleInfo info;
    while (reader_->take_next_sample(&out, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      reception_realtime_ns = info.reception_timestamp.to_ns();
      return true;
    }
    return false;
  }
  /// Blocks until data may be available, wake() is called, or the timeout passes. It blocks by design
  /// (lockstep waits here) but allocates nothing: the list of triggered conditions is a member, sized once.
  void wait(std::chrono::nanoseconds timeout) noexcept {
    const double s = static_cast<double>(timeout.count()) * 1e-9;
    active_.clear();
    waitset_.wait(active_, eprosima::fastrtps::Duration_t(s));
    wake_.set_trigger_value(false);
  }
  /// Interrupts a wait() from another thread (for shutdown).
  void wake() { wake_.set_trigger_value(true); }
  int matched() const { return listener_.matched(); }
  /// Liveliness QoS events of the matched writers (MatchCounter).
  std::uint64_t liveliness_lost() const { return listener_.liveliness_lost(); }
  int writers_alive() const { return listener_.alive(); }
  bool wait_matched(int n, std::chrono::milliseconds timeout) const {
    return wait_until([&] { return matched() >= n; }, timeout);
  }
  eprosima::fastdds::dds::DataReader* get() { return reader_; }

 private:
  bool own_waitset_ = true;
  MatchCounter listener_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  eprosima::fastdds::dds::WaitSet waitset_;
  eprosima::fastdds::dds::GuardCondition wake_;
  eprosima::fastdds::dds::ConditionSeq active_;
};

}  // namespace amb::dds
