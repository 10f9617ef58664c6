// One DDS hop against a raw UDP socket ping-pong, measured in the same run and printed as a ratio.
//
// Two OS processes on one host: this one (the pinger) and an echo process, the same binary started again
// with --role echo (fork + exec before any DDS participant exists). Cases, all ping-pong:
//
//   udp_socket             a 150-byte datagram over a UDP socket on 127.0.0.1 (the baseline)
//   dds_realtime_builtin   SensorSample, QoS profile control_realtime (best effort), Fast DDS builtin
//                          transports (shared memory + UDPv4: two processes on one host use shared memory)
//   dds_lockstep_builtin   the same with control_lockstep (reliable, keep-all, synchronous writer)
//   dds_realtime_udp       control_realtime with the shared-memory transport disabled in the participant QoS
//   dds_lockstep_udp       control_lockstep, UDPv4 only
//   dds_realtime_udp_secure, dds_lockstep_udp_secure (with --security-dir DIR of `./amb pki DIR
//                          --subsea-domain <domain>`): the UDPv4-only cases with DDS Security as the
//                          project configures it (core/dds/security.hpp): the pinger is identity "link"
//                          writing amb_command, the echo is "rig" writing amb_sensor, each case in a
//                          participant and partition of its own
//
// The one-way latency is half the round trip, timed with steady_clock on the pinger. The cases run
// interleaved in blocks, so that the load of a shared machine falls on all of them alike. A round trip
// without an answer within --loss-timeout-ms counts as lost and is left out of the percentiles.
// DDS entities are isolated by domain (--domain, default 77) and a partition unique to this run.
//
//   dds_hop_bench [--round-trips 5000] [--warmup 500] [--json FILE]     (run from the repository top:
//                                                                        reads configs/dds/qos.xml)
#include <arpa/inet.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/participant.hpp"
#include "core/dds/security.hpp"
#include "core/util/subprocess.hpp"

namespace {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using eprosima::fastrtps::types::ReturnCode_t;

constexpr std::uint64_t kStopSeq = ~std::uint64_t{0};
constexpr std::uint64_t kHelloSeq = kStopSeq - 1;
constexpr std::size_t kUdpPayloadBytes = 150;

enum class Transport { kBuiltin, kUdpOnly, kUdpSecure };

struct DdsCase {
  const char* name;
  const char* profile;  // QoS profile of configs/dds/qos.xml
  Transport transport;
};

constexpr DdsCase kDdsCases[] = {
    {"dds_realtime_builtin", "control_realtime", Transport::kBuiltin},
    {"dds_lockstep_builtin", "control_lockstep", Transport::kBuiltin},
    {"dds_realtime_udp", "control_realtime", Transport::kUdpOnly},
    {"dds_lockstep_udp", "control_lockstep", Transport::kUdpOnly},
    {"dds_realtime_udp_secure", "control_realtime", Transport::kUdpSecure},
    {"dds_lockstep_udp_secure", "control_lockstep", Transport::kUdpSecure},
};

const char* describe(Transport t) {
  return t == Transport::kBuiltin   ? "Fast DDS builtin (SHM + UDPv4; same host: SHM)"
         : t == Transport::kUdpOnly ? "Fast DDS UDPv4 only (SHM off)"
                                    : "UDPv4 only, DDS Security (PKI-DH, AES-GCM)";
}

struct Options {
  std::string role = "pinger";
  int round_trips = 5000;
  int warmup = 500;
  int block = 250;
  int domain = 77;
  std::string qos_file = "configs/dds/qos.xml";
  std::string partition;
  int udp_port = 0;  // echo: the pinger's UDP port
  double loss_timeout_ms = 200.0;
  double budget_s = 25.0;
  bool udp_only_cases = true;
  std::string json_file;
  std::string security_dir;  // "" = no secured cases
};

bool case_runs(const Options& o, const DdsCase& c) {
  if (c.transport == Transport::kUdpSecure) return !o.security_dir.empty();
  return c.transport == Transport::kBuiltin || o.udp_only_cases;
}

// ---------------------------------------------------------------------------------------------------
// Fast DDS: one participant (per transport) and one ping-pong endpoint pair per case.

/// Owns a participant with its publisher and subscriber; the destructor deletes everything it contains.
/// Participant QoS: the profile amb_participant of the QoS file, then the transport override.
class DdsPeer {
 public:
  /// `security`: the identity of a kUdpSecure peer; `partition` overrides o.partition when not empty.
  DdsPeer(const Options& o, Transport transport, const std::string& name,
          const amb::dds::SecurityFiles& security = {}, const std::string& partition = "") {
    amb::dds::keep_builtin_traffic_between_processes();  // as every amb::dds::Participant
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos qos;
    if (factory->get_participant_qos_from_profile("amb_participant", qos) != ReturnCode_t::RETCODE_OK) {
      qos = fdds::PARTICIPANT_QOS_DEFAULT;
    }
    qos.name(name);
    if (transport == Transport::kBuiltin) {
      // Whatever the profile says (configs/dds/qos.xml is UDP only): Fast DDS's builtin transports.
      qos.transport().use_builtin_transports = true;
      qos.transport().user_transports.clear();
    }
    if (transport == Transport::kUdpOnly || transport == Transport::kUdpSecure) {
      qos.transport().use_builtin_transports = false;
      qos.transport().user_transports.clear();
      qos.transport().user_transports.push_back(
          std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
    }
    amb::dds::apply_security(security, qos);
    participant_ = factory->create_participant(o.domain, qos);
    if (participant_ == nullptr)
      throw std::runtime_error("create_participant failed (domain " + std::to_string(o.domain) + ")");
    fdds::PublisherQos pq = fdds::PUBLISHER_QOS_DEFAULT;
    fdds::SubscriberQos sq = fdds::SUBSCRIBER_QOS_DEFAULT;
    const std::string& part = partition.empty() ? o.partition : partition;
    pq.partition().push_back(part.c_str());
    sq.partition().push_back(part.c_str());
    publisher_ = participant_->create_publisher(pq);
    if (publisher_ == nullptr) throw std::runtime_error("create_publisher failed");
    subscriber_ = participant_->create_subscriber(sq);
    if (subscriber_ == nullptr) throw std::runtime_error("create_subscriber failed");
    type_ = fdds::TypeSupport(new amb::msg::SensorSamplePubSubType());
    if (type_.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("register_type failed for " + type_.get_type_name());
    }
  }
  ~DdsPeer() {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  DdsPeer(const DdsPeer&) = delete;
  DdsPeer& operator=(const DdsPeer&) = delete;

  fdds::Topic* topic(const std::string& name) {
    auto* t = participant_->create_topic(name, type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (t == nullptr) throw std::runtime_error("create_topic failed for " + name);
    return t;
  }
  fdds::Publisher* publisher() { return publisher_; }
  fdds::Subscriber* subscriber() { return subscriber_; }

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  fdds::TypeSupport type_;
};

/// Writes on one topic and reads the other, waiting on a WaitSet as the lockstep processes do.
/// The entities belong to the DdsPeer (deleted with it).
class DdsChannel {
 public:
  DdsChannel(DdsPeer& peer, const std::string& out_topic, const std::string& in_topic,
             const std::string& profile) {
    writer_ = peer.publisher()->create_datawriter_with_profile(peer.topic(out_topic), profile);
    if (writer_ == nullptr)
      throw std::runtime_error("create_datawriter failed for " + out_topic + " with profile " + profile);
    reader_ = peer.subscriber()->create_datareader_with_profile(peer.topic(in_topic), profile);
    if (reader_ == nullptr)
      throw std::runtime_error("create_datareader failed for " + in_topic + " with profile " + profile);
    reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
    waitset_.attach_condition(reader_->get_statuscondition());
    sample_.rig_id(1);
    sample_.channel_count(1);
  }
  ~DdsChannel() { waitset_.detach_condition(reader_->get_statuscondition()); }
  DdsChannel(const DdsChannel&) = delete;
  DdsChannel& operator=(const DdsChannel&) = delete;

  bool matched() const {
    fdds::PublicationMatchedStatus pub;
    fdds::SubscriptionMatchedStatus sub;
    writer_->get_publication_matched_status(pub);
    reader_->get_subscription_matched_status(sub);
    return pub.current_count > 0 && sub.current_count > 0;
  }
  bool send(std::uint64_t seq) {
    sample_.step(seq);
    sample_.stamp_ns(static_cast<std::int64_t>(seq));
    sample_.sensor_V()[0] = static_cast<double>(seq % 1000) * 1e-3;
    return writer_->write(&sample_);
  }
  /// The next sample before `deadline` into `out`; false on timeout.
  bool receive(amb::msg::SensorSample& out, Clock::time_point deadline) {
    fdds::SampleInfo info;
    while (true) {
      while (reader_->take_next_sample(&out, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) return true;
      }
      const auto left = deadline - Clock::now();
      if (left <= Clock::duration::zero()) return false;
      fdds::ConditionSeq active;
      waitset_.wait(active, eprosima::fastrtps::Duration_t(std::chrono::duration<double>(left).count()));
    }
  }
  /// Waits for the answer to `seq` (older answers are skipped).
  bool await(std::uint64_t seq, Clock::time_point deadline) {
    while (receive(in_, deadline)) {
      if (in_.step() == seq) return true;
    }
    return false;
  }
  /// Echo side: sends every sample back until the stop sample or `deadline`.
  void echo(Clock::time_point deadline) {
    amb::msg::SensorSample s;
    while (receive(s, deadline)) {
      if (s.step() == kStopSeq) return;
      writer_->write(&s);
    }
  }

 private:
  fdds::DataWriter* writer_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  fdds::WaitSet waitset_;
  amb::msg::SensorSample sample_, in_;
};

// ---------------------------------------------------------------------------------------------------
// UDP socket on 127.0.0.1.

class UdpChannel {
 public:
  UdpChannel() {
    fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);  // not inherited by the echo process
    if (fd_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    sockaddr_in a = loopback(0);
    if (bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      throw std::runtime_error(std::string("bind 127.0.0.1: ") + std::strerror(errno));
    }
    socklen_t len = sizeof a;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~UdpChannel() { close(fd_); }
  UdpChannel(const UdpChannel&) = delete;
  UdpChannel& operator=(const UdpChannel&) = delete;

  int port() const { return port_; }
  void connect_to(int port) {
    sockaddr_in a = loopback(port);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      throw std::runtime_error(std::string("connect 127.0.0.1: ") + std::strerror(errno));
    }
  }
  bool send(std::uint64_t seq) {
    std::memcpy(buffer_, &seq, sizeof seq);
    return ::send(fd_, buffer_, kUdpPayloadBytes, 0) == static_cast<ssize_t>(kUdpPayloadBytes);
  }
  /// The sequence number of the next datagram before `deadline`, and its sender's port.
  bool receive(std::uint64_t& seq, Clock::time_point deadline, int* from_port = nullptr) {
    while (true) {
      const auto left_ms = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left_ms <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left_ms)) <= 0) continue;
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n = recvfrom(fd_, buffer_, sizeof buffer_, 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n < static_cast<ssize_t>(sizeof seq)) continue;
      std::memcpy(&seq, buffer_, sizeof seq);
      if (from_port != nullptr) *from_port = ntohs(from.sin_port);
      return true;
    }
  }
  bool await(std::uint64_t seq, Clock::time_point deadline) {
    std::uint64_t got = 0;
    while (receive(got, deadline)) {
      if (got == seq) return true;
    }
    return false;
  }
  void echo(Clock::time_point deadline) {
    std::uint64_t seq = 0;
    while (receive(seq, deadline)) {
      if (seq == kStopSeq) return;
      ::send(fd_, buffer_, kUdpPayloadBytes, 0);
    }
  }

 private:
  static sockaddr_in loopback(int port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return a;
  }
  int fd_ = -1;
  int port_ = 0;
  unsigned char buffer_[2048] = {};
};

std::string topic_name(const char* direction, const DdsCase& c, const std::string& partition) {
  // The secured cases use the topics the identities are granted (ping: link -> rig, pong: rig -> link).
  if (c.transport == Transport::kUdpSecure)
    return std::string(direction) == "ping" ? "amb_command" : "amb_sensor";
  return std::string("dds_hop_") + direction + "_" + c.name + "_" + partition;
}

/// The peers of the secured cases: one participant and partition per case, as identity `identity`.
std::vector<std::unique_ptr<DdsPeer>> secure_peers(const Options& o, const std::string& identity,
                                                   const std::string& name) {
  std::vector<std::unique_ptr<DdsPeer>> peers;
  if (o.security_dir.empty()) return peers;
  const amb::dds::SecurityFiles files = amb::dds::load_security_files(o.security_dir, identity);
  for (const DdsCase& c : kDdsCases) {
    if (c.transport != Transport::kUdpSecure) continue;
    peers.push_back(std::make_unique<DdsPeer>(o, Transport::kUdpSecure, name + "_" + c.name, files,
                                              o.partition + "_" + c.name));
  }
  return peers;
}

// ---------------------------------------------------------------------------------------------------
// Echo process.

int run_echo(const Options& o) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(o.budget_s + 30.0));
  UdpChannel udp;
  udp.connect_to(o.udp_port);
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(o.qos_file) !=
      ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot load " + o.qos_file);
  }
  std::unique_ptr<DdsPeer> builtin =
      std::make_unique<DdsPeer>(o, Transport::kBuiltin, "dds_hop_echo_builtin");
  std::unique_ptr<DdsPeer> udp_only;
  if (o.udp_only_cases) udp_only = std::make_unique<DdsPeer>(o, Transport::kUdpOnly, "dds_hop_echo_udp");
  std::vector<std::unique_ptr<DdsPeer>> secure = secure_peers(o, "rig", "dds_hop_echo");
  std::vector<std::unique_ptr<DdsChannel>> channels;
  std::size_t next_secure = 0;
  for (const DdsCase& c : kDdsCases) {
    if (!case_runs(o, c)) continue;
    DdsPeer* peer = c.transport == Transport::kBuiltin   ? builtin.get()
                    : c.transport == Transport::kUdpOnly ? udp_only.get()
                                                         : secure[next_secure++].get();
    channels.push_back(std::make_unique<DdsChannel>(*peer, topic_name("pong", c, o.partition),
                                                    topic_name("ping", c, o.partition), c.profile));
  }
  udp.send(kHelloSeq);  // tells the pinger our port
  std::vector<std::thread> threads;
  threads.emplace_back([&] { udp.echo(deadline); });
  for (auto& ch : channels) threads.emplace_back([&ch, deadline] { ch->echo(deadline); });
  for (auto& t : threads) t.join();
  channels.clear();
  return 0;
}

// ---------------------------------------------------------------------------------------------------
// Pinger process.

struct Result {
  std::string name, transport;
  std::vector<double> one_way_us;
  int lost = 0;
  double median_us = 0.0, p99_us = 0.0;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

/// `n` round trips; records RTT / 2 unless `record` is false (warm-up).
template <typename Channel>
void ping_block(Channel& ch, std::uint64_t& seq, int n, bool record, const Options& o, Result& r) {
  const auto timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::milli>(o.loss_timeout_ms));
  for (int i = 0; i < n; ++i) {
    ++seq;
    const auto t0 = Clock::now();
    const bool ok = ch.send(seq) && ch.await(seq, t0 + timeout);
    const auto t1 = Clock::now();
    if (!record) continue;
    if (ok) {
      r.one_way_us.push_back(0.5e6 * std::chrono::duration<double>(t1 - t0).count());
    } else {
      ++r.lost;
    }
  }
}

/// Fast DDS shared-memory segments mapped into this process (port files excluded). The receiver of a
/// shared-memory message maps the sender's segment, so two or more (its own and the echo's) show that
/// the builtin cases really went through shared memory.
int mapped_shm_segments() {
  std::ifstream maps("/proc/self/maps");
  std::vector<std::string> seen;
  std::string line;
  while (std::getline(maps, line)) {
    const auto at = line.find("/dev/shm/fastrtps_");
    if (at == std::string::npos || line.find("fastrtps_port", at) != std::string::npos) continue;
    const std::string path = line.substr(at);
    if (std::find(seen.begin(), seen.end(), path) == seen.end()) seen.push_back(path);
  }
  return static_cast<int>(seen.size());
}

amb::Subprocess start_echo(const Options& o, int udp_port) {
  const std::string self = std::filesystem::canonical("/proc/self/exe").string();
  std::vector<std::string> args{self,
                                "--role",
                                "echo",
                                "--domain",
                                std::to_string(o.domain),
                                "--qos",
                                std::filesystem::absolute(o.qos_file).string(),
                                "--partition",
                                o.partition,
                                "--udp-port",
                                std::to_string(udp_port),
                                "--budget-s",
                                std::to_string(o.budget_s)};
  if (!o.udp_only_cases) args.push_back("--no-udp-only");
  if (!o.security_dir.empty()) args.insert(args.end(), {"--security-dir", o.security_dir});
  amb::SpawnOptions spawn_options;
  spawn_options.null_stdin = false;
  spawn_options.terminate_with_parent = true;  // never outlive the pinger
  return amb::Subprocess::spawn(args, spawn_options);
}

void stop_echo(amb::Subprocess& echo) {
  if (echo.wait_for(std::chrono::seconds(5))) return;
  std::fprintf(stderr, "dds_hop_bench: the echo process (pid %d) did not stop; sending SIGTERM\n",
               echo.pid());
  echo.kill(SIGTERM);
  echo.wait();
}

int run_pinger(Options o) {
  if (!std::filesystem::exists(o.qos_file)) {
    std::fprintf(stderr, "dds_hop_bench: --qos %s: file not found (run from the repository top)\n",
                 o.qos_file.c_str());
    return 2;
  }
  if (o.partition.empty()) o.partition = "dds_hop_bench_" + std::to_string(getpid());
  // The echo process first: fork before this process creates any DDS entity.
  UdpChannel udp;
  amb::Subprocess echo = start_echo(o, udp.port());
  int rc = 0;
  std::vector<Result> results;
  try {
    const auto t_setup = Clock::now();
    std::uint64_t hello = 0;
    int echo_port = 0;
    if (!udp.receive(hello, t_setup + std::chrono::seconds(20), &echo_port) || hello != kHelloSeq) {
      throw std::runtime_error("no hello from the echo process within 20 s");
    }
    udp.connect_to(echo_port);

    if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(o.qos_file) !=
        ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("cannot load " + o.qos_file);
    }
    DdsPeer builtin(o, Transport::kBuiltin, "dds_hop_ping_builtin");
    std::unique_ptr<DdsPeer> udp_only;
    if (o.udp_only_cases) udp_only = std::make_unique<DdsPeer>(o, Transport::kUdpOnly, "dds_hop_ping_udp");
    std::vector<std::unique_ptr<DdsPeer>> secure = secure_peers(o, "link", "dds_hop_ping");
    std::vector<std::unique_ptr<DdsChannel>> channels;
    results.push_back({"udp_socket", "UDP socket 127.0.0.1, 150-byte payload", {}, 0, 0.0, 0.0});
    std::size_t next_secure = 0;
    for (const DdsCase& c : kDdsCases) {
      if (!case_runs(o, c)) continue;
      DdsPeer* peer = c.transport == Transport::kBuiltin   ? &builtin
                      : c.transport == Transport::kUdpOnly ? udp_only.get()
                                                           : secure[next_secure++].get();
      channels.push_back(std::make_unique<DdsChannel>(*peer, topic_name("ping", c, o.partition),
                                                      topic_name("pong", c, o.partition), c.profile));
      results.push_back({c.name, std::string(describe(c.transport)) + ", " + c.profile, {}, 0, 0.0, 0.0});
    }
    const bool matched = [&] {
      while (Clock::now() - t_setup < std::chrono::seconds(20)) {
        if (std::all_of(channels.begin(), channels.end(), [](const auto& ch) { return ch->matched(); }))
          return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      return false;
    }();
    if (!matched)
      throw std::runtime_error("DDS discovery with the echo process did not complete within 20 s");
    const double setup_s = std::chrono::duration<double>(Clock::now() - t_setup).count();

    // Every case once through its warm-up, then all cases interleaved block by block.
    std::vector<std::uint64_t> seq(results.size(), 0);
    auto run_case = [&](std::size_t i, int n, bool record) {
      if (i == 0) {
        ping_block(udp, seq[i], n, record, o, results[i]);
      } else {
        ping_block(*channels[i - 1], seq[i], n, record, o, results[i]);
      }
    };
    for (std::size_t i = 0; i < results.size(); ++i) run_case(i, o.warmup, false);
    const auto t_run = Clock::now();
    bool out_of_time = false;
    for (int done = 0; done < o.round_trips && !out_of_time; done += o.block) {
      const int n = std::min(o.block, o.round_trips - done);
      for (std::size_t i = 0; i < results.size(); ++i) run_case(i, n, true);
      out_of_time = std::chrono::duration<double>(Clock::now() - t_run).count() > o.budget_s;
    }
    const int shm_segments = mapped_shm_segments();
    // Best effort may drop one: say it three times.
    for (int k = 0; k < 3; ++k) {
      udp.send(kStopSeq);
      for (auto& ch : channels) ch->send(kStopSeq);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }

    for (Result& r : results) {
      r.median_us = percentile(r.one_way_us, 0.5);
      r.p99_us = percentile(r.one_way_us, 0.99);
    }
    const Result& base = results[0];
    std::printf("dds_hop_bench: one-way latency = round trip / 2 between two processes on one host\n");
    std::printf(
        "  %d round trips per case after %d warm-up, cases interleaved in blocks of %d; discovery took %.2f "
        "s\n",
        o.round_trips, o.warmup, o.block, setup_s);
    amb::msg::SensorSample probe;
    std::printf(
        "  SensorSample: %zu bytes serialized (CDR); UDP payload: %zu bytes; DDS domain %d, partition %s\n",
        amb::msg::SensorSample::getCdrSerializedSize(probe), kUdpPayloadBytes, o.domain, o.partition.c_str());
    std::printf("  shared memory: this process maps %d Fast DDS segment(s)%s\n", shm_segments,
                shm_segments >= 2 ? " (its own and the echo's: the builtin cases went through SHM)"
                                  : " (the echo's is missing: the builtin cases did not use SHM)");
    if (out_of_time) std::printf("  (stopped early: the time budget of %.0f s ran out)\n", o.budget_s);
    std::printf("\n  %-22s %-62s %7s %10s %10s %8s %8s\n", "case", "transport, QoS profile", "samples",
                "median_us", "p99_us", "x_median", "x_p99");
    for (const Result& r : results) {
      std::printf("  %-22s %-62s %7zu %10.2f %10.2f %8.2f %8.2f%s\n", r.name.c_str(), r.transport.c_str(),
                  r.one_way_us.size(), r.median_us, r.p99_us,
                  base.median_us > 0 ? r.median_us / base.median_us : 0.0,
                  base.p99_us > 0 ? r.p99_us / base.p99_us : 0.0,
                  r.lost > 0 ? ("  (" + std::to_string(r.lost) + " lost)").c_str() : "");
    }
    std::printf("  x_median, x_p99: ratio to udp_socket measured in the same run\n");

    if (!o.json_file.empty()) {
      nlohmann::json j;
      j["benchmark"] = "dds_hop_bench";
      j["round_trips"] = o.round_trips;
      j["warmup"] = o.warmup;
      j["udp_payload_bytes"] = kUdpPayloadBytes;
      j["sensor_sample_bytes"] = amb::msg::SensorSample::getCdrSerializedSize(probe);
      j["discovery_s"] = setup_s;
      j["stopped_early"] = out_of_time;
      j["shm_segments_mapped"] = shm_segments;
      for (const Result& r : results) {
        j["cases"][r.name] = {
            {"transport", r.transport},
            {"samples", r.one_way_us.size()},
            {"lost", r.lost},
            {"one_way_median_us", r.median_us},
            {"one_way_p99_us", r.p99_us},
            {"ratio_median_vs_udp", base.median_us > 0 ? r.median_us / base.median_us : 0.0},
            {"ratio_p99_vs_udp", base.p99_us > 0 ? r.p99_us / base.p99_us : 0.0}};
      }
      std::ofstream(o.json_file) << j.dump(2) << "\n";
      std::printf("  wrote %s\n", o.json_file.c_str());
    }
    channels.clear();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_hop_bench: %s\n", e.what());
    udp.send(kStopSeq);
    echo.kill(SIGTERM);
    rc = 1;
  }
  stop_echo(echo);
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dds_hop_bench: one DDS hop against a UDP socket ping-pong, as a ratio measured in the same run"};
  Options o;
  app.add_option("--round-trips", o.round_trips, "measured round trips per case")->check(CLI::PositiveNumber);
  app.add_option("--warmup", o.warmup, "unrecorded round trips per case before measuring")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--block", o.block, "round trips per case before switching to the next case")
      ->check(CLI::PositiveNumber);
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos", o.qos_file, "Fast DDS QoS profile file");
  app.add_option("--loss-timeout-ms", o.loss_timeout_ms,
                 "a round trip without an answer after this counts as lost")
      ->check(CLI::PositiveNumber);
  app.add_option("--budget-s", o.budget_s, "stop measuring after this many seconds")
      ->check(CLI::PositiveNumber);
  app.add_flag("!--no-udp-only", o.udp_only_cases, "skip the DDS cases with shared memory disabled");
  app.add_option("--json", o.json_file, "also write the figures to this JSON file");
  app.add_option("--security-dir", o.security_dir,
                 "also the secured UDP cases, with the identities link and rig of this `./amb pki` folder "
                 "(made with --subsea-domain equal to --domain)");
  app.add_option("--role", o.role, "pinger (default) or echo (internal: started by the pinger)")
      ->check(CLI::IsMember({"pinger", "echo"}))
      ->group("Internal");
  app.add_option("--partition", o.partition, "DDS partition (default: unique to this run)")
      ->group("Internal");
  app.add_option("--udp-port", o.udp_port, "echo: the pinger's UDP port")->group("Internal");
  CLI11_PARSE(app, argc, argv);
  try {
    return o.role == "echo" ? run_echo(o) : run_pinger(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_hop_bench (%s): %s\n", o.role.c_str(), e.what());
    return 1;
  }
}
