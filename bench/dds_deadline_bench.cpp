// What a Deadline QoS would cost the control topics: the process's CPU (every thread, Fast DDS's event
// thread included) per best-effort SensorSample written and taken at a paced 12 kHz, with the
// control_realtime profile of configs/dds/qos.xml as it is (the baseline) and with a deadline added on
// both endpoints, measured in the same run, interleaved in rounds, printed as medians and their ratio.
// Fast DDS 2.9 restarts the deadline timer at every write and every reception (its event thread woken per
// sample), which is what this measures; configs/dds/qos.xml gives the reason the control topics carry none.
//
//   dds_deadline_bench [--qos configs/dds/qos.xml] [--rate-hz 12000] [--seconds 2] [--rounds 3]
//                      [--deadline-ms 10]                          (run from the repository top)
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <string>
#include <thread>
#include <vector>

#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/participant.hpp"

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

double process_cpu_s() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return static_cast<double>(r.ru_utime.tv_sec + r.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}

struct Result {
  double cpu_us_per_sample = 0.0;
  long taken = 0;
  long written = 0;
};

/// One case: a writer participant and a reader participant of their own (domain `domain`), the profile's
/// QoS with the deadline set when deadline_ms > 0; writes paced at rate_hz for `seconds`, each taken at once.
Result run_case(int domain, double deadline_ms, double rate_hz, double seconds) {
  amb::dds::keep_builtin_traffic_between_processes();  // the two participants of this process find each other
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pq;
  if (factory->get_participant_qos_from_profile("amb_participant", pq) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("no participant profile amb_participant in the QoS file");
  fdds::DomainParticipant* a = factory->create_participant(domain, pq);
  fdds::DomainParticipant* b = factory->create_participant(domain, pq);
  if (a == nullptr || b == nullptr) throw std::runtime_error("create_participant failed");
  fdds::TypeSupport type(new amb::msg::SensorSamplePubSubType());
  type.register_type(a);
  type.register_type(b);
  auto* ta = a->create_topic("amb_deadline_bench", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  auto* tb = b->create_topic("amb_deadline_bench", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* pub = a->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* sub = b->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataWriterQos wq;
  fdds::DataReaderQos rq;
  if (pub->get_datawriter_qos_from_profile("control_realtime", wq) != ReturnCode_t::RETCODE_OK ||
      sub->get_datareader_qos_from_profile("control_realtime", rq) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("no control_realtime profile in the QoS file");
  if (deadline_ms > 0.0) {
    wq.deadline().period = eprosima::fastrtps::Duration_t(deadline_ms * 1e-3);
    rq.deadline().period = eprosima::fastrtps::Duration_t(deadline_ms * 1e-3);
  }
  fdds::DataWriter* w = pub->create_datawriter(ta, wq);
  fdds::DataReader* r = sub->create_datareader(tb, rq);
  if (w == nullptr || r == nullptr) throw std::runtime_error("create_datawriter/datareader failed");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // discovery
  amb::msg::SensorSample s;
  fdds::SampleInfo info;
  Result out;
  const auto period = std::chrono::nanoseconds(static_cast<long>(1e9 / rate_hz));
  const long n = static_cast<long>(seconds * rate_hz);
  auto next = std::chrono::steady_clock::now();
  const double c0 = process_cpu_s();
  for (long i = 0; i < n; ++i) {
    next += period;
    std::this_thread::sleep_until(next);
    s.step(static_cast<std::uint64_t>(i));
    if (w->write(&s)) ++out.written;
    while (r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) ++out.taken;
  }
  out.cpu_us_per_sample = 1e6 * (process_cpu_s() - c0) / static_cast<double>(n);
  a->delete_contained_entities();
  b->delete_contained_entities();
  factory->delete_participant(a);
  factory->delete_participant(b);
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dds_deadline_bench: CPU per control sample with and without a Deadline QoS, same run"};
  std::string qos = "configs/dds/qos.xml";
  double rate_hz = 12000.0, seconds = 2.0, deadline_ms = 10.0;
  int rounds = 3, domain = 93;
  app.add_option("--qos", qos, "Fast DDS QoS profile file");
  app.add_option("--rate-hz", rate_hz, "samples per second")->check(CLI::Range(100.0, 50000.0));
  app.add_option("--seconds", seconds, "per case and round")->check(CLI::Range(0.1, 60.0));
  app.add_option("--rounds", rounds, "rounds of both cases, interleaved")->check(CLI::Range(1, 50));
  app.add_option("--deadline-ms", deadline_ms, "the deadline period of the second case")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232));
  CLI11_PARSE(app, argc, argv);
  try {
    if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(qos) != ReturnCode_t::RETCODE_OK)
      throw std::runtime_error("cannot load the QoS file " + qos);
    std::vector<double> base, dl;
    for (int i = 0; i < rounds; ++i) {
      const Result b = run_case(domain, 0.0, rate_hz, seconds);
      const Result d = run_case(domain, deadline_ms, rate_hz, seconds);
      std::printf("round %d: profile %.2f us CPU per sample (%ld of %ld taken), with a %.0f ms deadline %.2f us (%ld of %ld)\n",
                  i + 1, b.cpu_us_per_sample, b.taken, b.written, deadline_ms, d.cpu_us_per_sample, d.taken, d.written);
      if (b.taken == 0 || d.taken == 0) throw std::runtime_error("no sample went through: nothing was measured");
      base.push_back(b.cpu_us_per_sample);
      dl.push_back(d.cpu_us_per_sample);
    }
    const double mb = median(base), md = median(dl);
    std::printf("median CPU per sample at %.0f Hz (write + take, every thread of the process): profile %.2f us, "
                "with a deadline %.2f us; ratio %.2f\n",
                rate_hz, mb, md, md / mb);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_deadline_bench: %s\n", e.what());
    return 2;
  }
}
