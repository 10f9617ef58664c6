// link_accuracy_bench: how exactly amb-link meets its configured delay in realtime mode, and what it
// costs in CPU at 12 kHz each way. Two processes on this host: this one (a rig-like sender that stamps
// every SensorSample on CLOCK_MONOTONIC, a shore-like receiver that measures and echoes a command per
// sample, and a drain for the link's event batches, as the monitor reads them) and the real
// amb-link, started on a generated realtime experiment with time_base = "source_stamp" and delay_s = the
// configured delay each way.
//
//   experienced (uplink)   = shore reception - SensorSample.stamp_ns   (rig stamp to shore, end to end)
//   experienced (downlink) = rig reception - ActuatorCommand.stamp_ns  (shore stamp to rig)
//   error                  = |experienced - configured|, reported as p50 / p99 / max per direction
//   egress hop             = reception - link_release_ns: one DDS hop, link to receiver, per sample
//   link release           = |link_release_ns - (stamp + configured - median egress hop)|: the link's own
//                            part (its pacing and its estimate of the hop it compensates for)
//
// Baselines in the same run: a raw clock_nanosleep(TIMER_ABSTIME) loop at the link loop's priority (how
// late any sleeping thread wakes on this host), and for delay 0 the ratio of the end-to-end latency to one
// direct DDS hop (the median egress hop): the emulator adds (ratio - 1) hops. With --forwarder-baseline
// (default on) the CPU case runs again with two bare take-and-write forwarders in the link's place (this
// binary, --role forward: a WaitSet thread; --role forward-listener: the readers' listeners on Fast DDS's
// receive threads), --cpu-repeats times, interleaved, and the hop case with the WaitSet one: their CPU and
// added hops are the floor of any Fast DDS forwarder with these endpoints and QoS on this host. The
// summary line gives the medians and the link's CPU as a ratio to the listener forwarder.
//
// Scheduling: this process's threads, Fast DDS's included, run SCHED_FIFO 30 (--endpoint-priority; 0 =
// SCHED_OTHER) with the sender and receivers at 40, as amb-link arranges its own: a real-time rig and
// shore. On a loaded host SCHED_OTHER reception threads wake milliseconds late, and that, not the link,
// would then be what the error measures.
//
//   link_accuracy_bench [--link BIN/amb-link] [--delays-ms 0.2,0.5,1] [--rate-hz 2000] [--seconds 5]
//                       [--cpu-rate-hz 12000] [--cpu-seconds 5] [--bound-us 20] [--hop-case true]
//                       [--endpoint-priority 30] [--baseline-seconds 2] [--forwarder-baseline true]
//                       [--cpu-repeats 3]
//                       [--qos-file configs/dds/qos.xml] [--json FILE]
//
// Prints one row per case and "p99 <= bound: yes/no"; the link CPU% column is the link's utime+stime from
// /proc/PID/stat over the streaming period, as a percentage of one core (the cpu case: 12 kHz each way).
// Exit status 0 whatever the outcome (it is a measurement), 1 if a run could not be made.
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bench/proc_stats.hpp"
#include "core/dds/app.hpp"
#include "core/experiment/experiment.hpp"
#include "core/util/subprocess.hpp"
#include "link_emulator/realtime_pacing.hpp"

namespace {

namespace fs = std::filesystem;
using amb::dds::monotonic_ns;

// SCHED_FIFO of the sender and receiver threads: the same as amb-link's loop, above Fast DDS's threads
// (--endpoint-priority, 30 like the link's), so that the hops into and out of the link are alike.
constexpr int kAppPriority = 40;

struct Percentiles {
  double p50_us = 0.0, p99_us = 0.0, max_us = 0.0, mean_signed_us = 0.0;
  std::size_t n = 0;
};

Percentiles percentiles(const std::vector<std::int64_t>& signed_err_ns) {
  Percentiles p;
  p.n = signed_err_ns.size();
  if (p.n == 0) return p;
  std::vector<double> a;
  a.reserve(p.n);
  double sum = 0.0;
  for (std::int64_t e : signed_err_ns) {
    a.push_back(std::abs(static_cast<double>(e)) * 1e-3);
    sum += static_cast<double>(e) * 1e-3;
  }
  std::sort(a.begin(), a.end());
  auto at = [&](double q) {
    return a[std::min(a.size() - 1, static_cast<std::size_t>(std::ceil(q * a.size())) - 1)];
  };
  p.p50_us = at(0.50);
  p.p99_us = at(0.99);
  p.max_us = a.back();
  p.mean_signed_us = sum / static_cast<double>(p.n);
  return p;
}

using amb::bench::process_cpu_s;

// What each forwarded sample says about the link's own part: egress = reception - link_release_ns (the DDS
// hop from the link's write to the receiver taking it), release = link_release_ns - (stamp + delay -
// median egress), i.e. how far the link's release was from the one that would have been exact for a hop
// of median latency.
struct Decomposed {
  Percentiles egress, release;
};

Decomposed decompose(const std::vector<std::int64_t>& release_minus_nominal_ns,
                     const std::vector<std::int64_t>& egress_ns) {
  Decomposed d;
  d.egress = percentiles(egress_ns);
  if (egress_ns.empty()) return d;
  std::vector<std::int64_t> sorted = egress_ns;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const std::int64_t median = sorted[sorted.size() / 2];
  std::vector<std::int64_t> rel;
  rel.reserve(release_minus_nominal_ns.size());
  for (std::int64_t r : release_minus_nominal_ns) rel.push_back(r + median);
  d.release = percentiles(rel);
  return d;
}

struct CaseResult {
  std::string label;
  double rate_hz = 0.0, delay_s = 0.0;
  Percentiles up, down;
  Decomposed up_parts, down_parts;
  double hop_direct_us = NAN;  // median egress hop over both directions: one DDS hop in this run
  double link_cpu_percent = NAN;
  double link_loop_cpu_percent = NAN;  // the link's main thread (its backstop); the rest is Fast DDS's
  double link_hop_up_us = NAN, link_hop_down_us = NAN;  // the link's own median of its ingress hops
  std::string link_log_tail;
};

amb::dds::ParticipantOptions participant_options(const amb::experiment::Experiment& e,
                                                 const std::string& partition, int domain,
                                                 const std::string& name) {
  amb::dds::ParticipantOptions o;
  o.qos_file = e.dds.qos_file;
  o.partition = partition;
  o.domain = domain;
  o.name = name;
  return o;
}

std::string g_qos_file;  // --qos-file: the [dds] qos_file of every generated experiment (empty: the default)

std::string write_experiment(const fs::path& dir, const std::string& label, double rate_hz, double delay_s,
                             double seconds, const std::string& partition) {
  const fs::path root = amb::experiment::repo_root();
  const fs::path rig = root / "configs" / "rigs" / (rate_hz == 2000.0 ? "beam.toml" : "beam_12khz.toml");
  if (rate_hz != 2000.0 && rate_hz != 12000.0)
    throw std::invalid_argument("rates: 2000 or 12000 Hz (the rig files)");
  const fs::path file = dir / ("link_accuracy_" + label + ".toml");
  std::ofstream out(file);
  out << "name = \"link_accuracy_" << label << "\"\nrig = \"beam\"\nrig_file = \"" << rig.string()
      << "\"\nmode = \"realtime\"\nduration_s = " << seconds << "\n\n[controller]\nkind = \"lqg\"\n\n"
      << "[link.realtime]\ntime_base = \"source_stamp\"\n\n[link.uplink]\ndelay_s = " << delay_s
      << "\n[link.downlink]\ndelay_s = " << delay_s << "\n\n[dds]\npartition = \"" << partition << "\"\n";
  if (!g_qos_file.empty()) out << "qos_file = \"" << fs::absolute(g_qos_file).string() << "\"\n";
  return file.string();
}

// With a `forwarder` role ("forward": the WaitSet forwarder, "forward-listener": the listener one) the
// process in the link's place is this binary with --role <role> (run_forwarder): it has no state
// handshake, so the case starts once its four endpoints matched ours and ends with SIGTERM.
CaseResult run_case(const fs::path& link_bin, const fs::path& dir, const std::string& label, double rate_hz,
                    double delay_s, double seconds, const std::string& forwarder_role = "") {
  const bool forwarder = !forwarder_role.empty();
  static int cases = 0;  // repeats of one label get partitions of their own
  CaseResult r;
  r.label = label;
  r.rate_hz = rate_hz;
  r.delay_s = delay_s;
  const std::string partition =
      "amb-bench-" + std::to_string(getpid()) + "-" + label + "-" + std::to_string(++cases);
  const std::string exp_file = write_experiment(dir, label, rate_hz, delay_s, seconds, partition);
  const amb::experiment::Experiment e = amb::experiment::load_experiment(exp_file);

  const std::int64_t delay_ns = std::llround(delay_s * 1e9);

  amb::dds::Participant subsea(participant_options(e, partition, e.dds.subsea_domain, "bench-rig"));
  amb::dds::Participant shore(participant_options(e, partition, e.dds.shore_domain, "bench-shore"));
  const std::string control = "control_realtime";
  amb::dds::Writer<amb::msg::SensorSamplePubSubType> sensor_out(subsea, amb::dds::kSensorTopic, control);
  amb::dds::Reader<amb::msg::ActuatorCommandPubSubType> command_in(subsea, amb::dds::kCommandTopic, control);
  amb::dds::Reader<amb::msg::SensorSamplePubSubType> sensor_in(shore, amb::dds::kSensorTopic, control);
  amb::dds::Writer<amb::msg::ActuatorCommandPubSubType> command_out(shore, amb::dds::kCommandTopic, control);
  // The monitor's reader of the link's event batches (amb-link waits for it; the monitor reads nothing
  // else of the link's).
  amb::dds::Reader<amb::msg::LinkSampleBatchPubSubType> events(shore, amb::dds::kLinkLogTopic,
                                                               amb::dds::log_batch_profile(shore));
  amb::msg::LinkSampleBatch event_batch;
  amb::dds::Reader<amb::msg::ProcessStatePubSubType> states(shore, amb::dds::kProcessStateTopic, "state");
  amb::dds::Writer<amb::msg::ExperimentControlPubSubType> control_w(shore, amb::dds::kExperimentControlTopic,
                                                                    "state");

  const fs::path log = dir / ("amb-link_" + label + "_" + std::to_string(cases) + ".log");
  const fs::path self = fs::canonical("/proc/self/exe");
  std::vector<std::string> args{link_bin.string(), "--config", exp_file, "--partition", partition};
  if (forwarder)
    args = {self.string(), "--role", forwarder_role, "--config", exp_file, "--partition", partition};
  amb::SpawnOptions spawn_options;
  spawn_options.output_file = log.string();
  spawn_options.null_stdin = false;
  amb::Subprocess child = amb::Subprocess::spawn(args, spawn_options);
  const pid_t pid = child.pid();

  std::uint32_t link_state = amb::msg::kStateStarting;
  auto read_state = [&] {
    amb::msg::ProcessState s;
    while (states.take(s)) {
      if (s.process() == "link") link_state = s.state();
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  if (forwarder) {
    const bool matched = sensor_out.wait_matched(1, std::chrono::seconds(30)) &&
                         sensor_in.wait_matched(1, std::chrono::seconds(30)) &&
                         command_out.wait_matched(1, std::chrono::seconds(30)) &&
                         command_in.wait_matched(1, std::chrono::seconds(30));
    if (!matched) {
      child.kill(SIGTERM);
      child.wait();
      throw std::runtime_error("the forwarder did not match; see " + log.string());
    }
    link_state = amb::msg::kStateReady;
  }
  while (link_state < amb::msg::kStateReady &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    read_state();
    while (events.take(event_batch)) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (link_state != amb::msg::kStateReady) {
    child.kill(SIGTERM);
    child.wait();
    throw std::runtime_error("amb-link did not become ready; see " + log.string());
  }
  amb::msg::ExperimentControl start;
  start.rig_id(e.rig_id);
  start.command(amb::msg::kControlStart);
  start.seq(1);
  if (!forwarder) control_w.write(start);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the link's loop is running

  const std::int64_t steps = std::llround(seconds * rate_hz);
  const std::int64_t period_ns = std::llround(1e9 / rate_hz);
  const std::int64_t warmup = std::llround(0.5 * rate_hz);  // the hop estimate settles; caches warm up
  std::vector<std::int64_t> up_err, down_err, up_egress, down_egress, up_release, down_release;
  for (auto* v : {&up_err, &down_err, &up_egress, &down_egress, &up_release, &down_release})
    v->reserve(static_cast<std::size_t>(steps));
  std::atomic<bool> done{false};

  std::thread shore_thread([&] {
    amb::linkemu::raise_realtime_priority(kAppPriority);
    amb::msg::SensorSample s;
    amb::msg::ActuatorCommand c;
    c.rig_id(e.rig_id);
    c.channel_count(1);
    while (!done.load()) {
      sensor_in.wait(std::chrono::milliseconds(20));
      while (sensor_in.take(s)) {
        const std::int64_t now = monotonic_ns();
        if (static_cast<std::int64_t>(s.step()) >= warmup) {
          up_err.push_back(now - s.stamp_ns() - delay_ns);
          up_egress.push_back(now - s.link_release_ns());
          up_release.push_back(s.link_release_ns() - s.stamp_ns() - delay_ns);
        }
        c.from_step(s.step());
        c.stamp_ns(monotonic_ns());
        command_out.write(c);
      }
    }
  });
  std::thread rig_rx_thread([&] {
    amb::linkemu::raise_realtime_priority(kAppPriority);
    amb::msg::ActuatorCommand c;
    while (!done.load()) {
      command_in.wait(std::chrono::milliseconds(20));
      while (command_in.take(c)) {
        const std::int64_t now = monotonic_ns();
        if (static_cast<std::int64_t>(c.from_step()) >= warmup) {
          down_err.push_back(now - c.stamp_ns() - delay_ns);
          down_egress.push_back(now - c.link_release_ns());
          down_release.push_back(c.link_release_ns() - c.stamp_ns() - delay_ns);
        }
      }
    }
  });
  std::thread drain_thread([&] {
    while (!done.load()) {
      events.wait(std::chrono::milliseconds(20));
      while (events.take(event_batch)) {
      }
    }
  });

  amb::linkemu::raise_realtime_priority(kAppPriority);
  amb::msg::SensorSample s;
  s.rig_id(e.rig_id);
  s.channel_count(1);
  double cpu0 = NAN, loop_cpu0 = NAN;
  std::int64_t t_cpu0 = 0;
  const std::int64_t first = monotonic_ns() + 1000000;
  for (std::int64_t k = 0; k < steps; ++k) {
    amb::linkemu::sleep_until_ns(first + k * period_ns, 20000);
    if (k == warmup) {
      cpu0 = process_cpu_s(pid);
      loop_cpu0 = amb::bench::thread_cpu_s(pid, pid);
      t_cpu0 = monotonic_ns();
    }
    s.step(static_cast<std::uint64_t>(k));
    s.status_flags(k + 1 == steps ? amb::msg::kSensorFinal : 0);
    s.stamp_ns(monotonic_ns());
    sensor_out.write(s);
  }
  const double cpu1 = process_cpu_s(pid);
  const double loop_cpu1 = amb::bench::thread_cpu_s(pid, pid);
  const std::int64_t t_cpu1 = monotonic_ns();
  r.link_cpu_percent = 100.0 * (cpu1 - cpu0) / (1e-9 * static_cast<double>(t_cpu1 - t_cpu0));
  r.link_loop_cpu_percent = 100.0 * (loop_cpu1 - loop_cpu0) / (1e-9 * static_cast<double>(t_cpu1 - t_cpu0));

  // The link finishes once the line has been quiet for 0.2 s; then STOP.
  const auto t_end = std::chrono::steady_clock::now();
  if (forwarder) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last samples go through
    link_state = amb::msg::kStateDone;
  }
  while (link_state != amb::msg::kStateDone && link_state != amb::msg::kStateFailed &&
         std::chrono::steady_clock::now() - t_end < std::chrono::seconds(20)) {
    read_state();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  done.store(true);
  shore_thread.join();
  rig_rx_thread.join();
  drain_thread.join();
  amb::msg::ExperimentControl stop = start;
  stop.command(amb::msg::kControlStop);
  stop.seq(2);
  if (forwarder) {
    child.kill(SIGTERM);
  } else {
    control_w.write(stop);
  }
  if (!child.wait_for(std::chrono::seconds(10))) {
    child.kill(SIGTERM);
    child.wait();
  }
  r.up = percentiles(up_err);
  r.down = percentiles(down_err);
  r.up_parts = decompose(up_release, up_egress);
  r.down_parts = decompose(down_release, down_egress);
  std::vector<std::int64_t> both = up_egress;
  both.insert(both.end(), down_egress.begin(), down_egress.end());
  if (!both.empty()) {
    std::nth_element(both.begin(), both.begin() + static_cast<std::ptrdiff_t>(both.size() / 2), both.end());
    r.hop_direct_us = 1e-3 * static_cast<double>(both[both.size() / 2]);
  }
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("scheduling") != std::string::npos || line.find("one-hop") != std::string::npos ||
        line.find("pacing") != std::string::npos || line.find("memory") != std::string::npos ||
        line.find("release timing") != std::string::npos) {
      r.link_log_tail += line + "\n";
    }
    if (const auto u = line.find("uplink "), d = line.find("downlink ");
        line.find("one-hop") != std::string::npos && u != std::string::npos && d != std::string::npos) {
      r.link_hop_up_us = 1e-3 * std::stod(line.substr(u + 7));
      r.link_hop_down_us = 1e-3 * std::stod(line.substr(d + 9));
    }
  }
  return r;
}

// The floor of any DDS forwarder, measured in the same run (--forwarder-baseline): this binary started
// again with --role forward or forward-listener, in the link's place. It has the link's four control-path
// endpoints (same participants, domains, partition and QoS profile) and writes every sample the moment it
// takes it: no delay line, no pacing, no log, no statistics. What it costs at 12 kHz each way is what
// Fast DDS's reception and writes alone cost; the link cannot cost less than that.
//   forward           one thread waits on a WaitSet of both readers, takes and writes (a wake-up per
//                     arrival);
//   forward-listener  each reader's DataReaderListener takes and writes on Fast DDS's receive thread (no
//                     wake-up of another thread at all): the floor amb-link's listener design is held to.
// Scheduled as amb-link schedules itself: with AMB_LINK_SCHED_FIFO=1, Fast DDS's threads SCHED_FIFO 30 and
// the loop 40; it stamps link_release_ns as the link does, so the egress hop is measured alike.
template <typename Reader, typename Writer>
class ForwardingListener : public eprosima::fastdds::dds::DataReaderListener {
 public:
  ForwardingListener(Reader& in, Writer& out) : in_(in), out_(out) {}
  void on_data_available(eprosima::fastdds::dds::DataReader*) override {
    while (in_.take(sample_)) {
      sample_.link_release_ns(monotonic_ns());
      out_.write(sample_);
    }
  }

 private:
  Reader& in_;
  Writer& out_;
  typename Writer::Sample sample_;
};

int run_forwarder(const std::string& exp_file, const std::string& partition, bool listener) {
  const amb::experiment::Experiment e = amb::experiment::load_experiment(exp_file);
  const char* fifo_env = std::getenv("AMB_LINK_SCHED_FIFO");
  const bool fifo = fifo_env != nullptr && std::string(fifo_env) == "1";
  if (fifo) amb::linkemu::raise_realtime_priority(30);
  amb::dds::Participant subsea(participant_options(e, partition, e.dds.subsea_domain, "forwarder-subsea"));
  amb::dds::Participant shore(participant_options(e, partition, e.dds.shore_domain, "forwarder-shore"));
  const std::string control = "control_realtime";
  using SensorReader = amb::dds::Reader<amb::msg::SensorSamplePubSubType>;
  using CommandReader = amb::dds::Reader<amb::msg::ActuatorCommandPubSubType>;
  using SensorWriter = amb::dds::Writer<amb::msg::SensorSamplePubSubType>;
  using CommandWriter = amb::dds::Writer<amb::msg::ActuatorCommandPubSubType>;
  SensorReader sensor_in(subsea, amb::dds::kSensorTopic, control, false);
  CommandWriter command_out(subsea, amb::dds::kCommandTopic, control);
  SensorWriter sensor_out(shore, amb::dds::kSensorTopic, control);
  CommandReader command_in(shore, amb::dds::kCommandTopic, control, false);
  amb::dds::install_stop_signals();
  if (listener) {
    ForwardingListener<SensorReader, SensorWriter> up(sensor_in, sensor_out);
    ForwardingListener<CommandReader, CommandWriter> down(command_in, command_out);
    // The readers' own listeners count matches; the bench side waits for the match, not this process.
    sensor_in.get()->set_listener(&up, eprosima::fastdds::dds::StatusMask::data_available());
    command_in.get()->set_listener(&down, eprosima::fastdds::dds::StatusMask::data_available());
    while (!amb::dds::stop_requested().load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    sensor_in.get()->set_listener(nullptr, eprosima::fastdds::dds::StatusMask::none());
    command_in.get()->set_listener(nullptr, eprosima::fastdds::dds::StatusMask::none());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // a callback under way finishes
    return 0;
  }
  eprosima::fastdds::dds::WaitSet ws;
  ws.attach_condition(sensor_in.condition());
  ws.attach_condition(command_in.condition());
  eprosima::fastdds::dds::ConditionSeq active;
  amb::msg::SensorSample sm;
  amb::msg::ActuatorCommand cm;
  if (fifo) amb::linkemu::raise_realtime_priority(40);
  while (!amb::dds::stop_requested().load()) {
    ws.wait(active, eprosima::fastrtps::Duration_t(0, 100000000));
    while (sensor_in.take(sm)) {
      sm.link_release_ns(monotonic_ns());
      sensor_out.write(sm);
    }
    while (command_in.take(cm)) {
      cm.link_release_ns(monotonic_ns());
      command_out.write(cm);
    }
  }
  ws.detach_condition(sensor_in.condition());
  ws.detach_condition(command_in.condition());
  return 0;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v.size() % 2 == 1 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// The floor of any sleeping loop on this host, measured in the same run: a thread at the link loop's
// SCHED_FIFO priority sleeps with clock_nanosleep(TIMER_ABSTIME) to deadlines `period` apart; the error is
// how late it wakes (never early).
Percentiles raw_sleep_baseline(double rate_hz, double seconds, int priority) {
  std::vector<std::int64_t> late;
  std::thread t([&] {
    amb::linkemu::raise_realtime_priority(priority);
    const std::int64_t period_ns = std::llround(1e9 / rate_hz);
    const auto n = static_cast<std::size_t>(std::llround(seconds * rate_hz));
    late.reserve(n);
    std::int64_t deadline = monotonic_ns() + 1000000;
    for (std::size_t k = 0; k < n; ++k, deadline += period_ns) {
      timespec ts{};
      ts.tv_sec = static_cast<time_t>(deadline / 1000000000LL);
      ts.tv_nsec = static_cast<long>(deadline % 1000000000LL);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
      late.push_back(monotonic_ns() - deadline);
    }
  });
  t.join();
  return percentiles(late);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "link_accuracy_bench: amb-link's realtime delay accuracy and CPU use (two processes, loopback)"};
  std::string link_bin, json_file;
  std::vector<double> delays_ms{0.2, 0.5, 1.0};
  double rate_hz = 2000.0, seconds = 5.0, cpu_rate_hz = 12000.0, cpu_seconds = 5.0, bound_us = 20.0;
  app.add_option("--link", link_bin, "the amb-link binary (default: beside this one)");
  app.add_option("--delays-ms", delays_ms, "configured one-way delays in ms")->delimiter(',');
  app.add_option("--rate-hz", rate_hz, "sample rate of the accuracy cases (2000 or 12000)");
  app.add_option("--seconds", seconds, "streaming time per accuracy case");
  app.add_option("--cpu-rate-hz", cpu_rate_hz, "rate each way of the CPU case (0 = skip it)");
  app.add_option("--cpu-seconds", cpu_seconds, "streaming time of the CPU case");
  app.add_option("--bound-us", bound_us, "the p99 bound on |experienced - configured|");
  bool hop_case = true;
  int endpoint_priority = 30;
  double baseline_seconds = 2.0;
  app.add_option("--endpoint-priority", endpoint_priority,
                 "SCHED_FIFO priority of this process's threads, Fast DDS's included (0 = leave them "
                 "SCHED_OTHER)");
  app.add_option("--baseline-seconds", baseline_seconds,
                 "length of the raw clock_nanosleep baseline (0 = skip)");
  app.add_option("--json", json_file, "also write the results as JSON");
  app.add_option("--hop-case", hop_case, "also run delay 0: the latency the emulator adds, in DDS hops");
  bool forwarder_baseline = true;
  app.add_option("--forwarder-baseline", forwarder_baseline,
                 "also run the CPU and hop cases with a bare take-and-write forwarder in the link's place");
  app.add_option("--qos-file", g_qos_file,
                 "Fast DDS profiles for every process of the run (default: "
                 "configs/dds/qos.xml)")
      ->check(CLI::ExistingFile);
  std::string role, role_config, role_partition;
  int cpu_repeats = 3;
  app.add_option("--cpu-repeats", cpu_repeats,
                 "runs of the CPU case and its two forwarders, interleaved; the summary takes medians");
  app.add_option("--role", role,
                 "internal: 'forward' runs the bare WaitSet forwarder, 'forward-listener' the listener one")
      ->check(CLI::IsMember({"forward", "forward-listener"}));
  app.add_option("--config", role_config, "internal (--role forward): the generated experiment");
  app.add_option("--partition", role_partition, "internal (--role forward): the partition");
  CLI11_PARSE(app, argc, argv);
  if (!role.empty()) {
    try {
      return run_forwarder(role_config, role_partition, role == "forward-listener");
    } catch (const std::exception& ex) {
      std::fprintf(stderr, "forwarder: %s\n", ex.what());
      return 1;
    }
  }
  spdlog::set_pattern("[%H:%M:%S.%e] [link_accuracy_bench] [%l] %v");
  if (link_bin.empty()) link_bin = (fs::canonical("/proc/self/exe").parent_path() / "amb-link").string();
  const fs::path dir = fs::temp_directory_path() / ("amb_link_bench_" + std::to_string(getpid()));
  fs::create_directories(dir);
  // The sender and receiver stand for a real-time rig and shore: with endpoint_priority > 0 the main thread
  // takes SCHED_FIFO before any participant exists, so every thread of this process (Fast DDS's
  // reception threads included) inherits it.
  const std::string endpoint_sched = endpoint_priority > 0
                                         ? amb::linkemu::raise_realtime_priority(endpoint_priority)
                                         : "SCHED_OTHER (asked)";
  Percentiles raw;
  if (baseline_seconds > 0) raw = raw_sleep_baseline(rate_hz, baseline_seconds, 40);
  std::vector<CaseResult> results;
  try {
    for (double d : delays_ms) {
      std::ostringstream label;
      label << d << "ms";
      results.push_back(run_case(link_bin, dir, label.str(), rate_hz, d * 1e-3, seconds));
    }
    // The CPU case and its floors take turns, so that a change of the host's load falls on all three.
    for (int rep = 0; cpu_rate_hz > 0 && rep < std::max(1, cpu_repeats); ++rep) {
      results.push_back(run_case(link_bin, dir, "cpu", cpu_rate_hz, 0.5e-3, cpu_seconds));
      if (!forwarder_baseline) continue;
      results.push_back(run_case(link_bin, dir, "fwd-cpu", cpu_rate_hz, 0.0, cpu_seconds, "forward"));
      results.push_back(
          run_case(link_bin, dir, "lfwd-cpu", cpu_rate_hz, 0.0, cpu_seconds, "forward-listener"));
    }
    if (hop_case) results.push_back(run_case(link_bin, dir, "hop", rate_hz, 0.0, seconds));
    if (forwarder_baseline && hop_case)
      results.push_back(run_case(link_bin, dir, "fwd-hop", rate_hz, 0.0, seconds, "forward"));
  } catch (const std::exception& ex) {
    spdlog::error("{}", ex.what());
    return 1;
  }
  std::printf(
      "\n|experienced - configured| per sample, end to end (sender stamp to receiver), realtime mode\n");
  std::printf("%-8s %8s %9s | %-30s | %-30s | %9s | %s\n", "case", "rate_Hz", "delay_ms",
              "uplink p50/p99/max us (n)", "downlink p50/p99/max us (n)", "link CPU%", "p99<=bound");
  nlohmann::json j = nlohmann::json::array();
  for (const auto& r : results) {
    const bool ok = r.up.n > 0 && r.down.n > 0 && r.up.p99_us <= bound_us && r.down.p99_us <= bound_us;
    char up[64], dn[64];
    std::snprintf(up, sizeof up, "%.1f/%.1f/%.1f (%zu)", r.up.p50_us, r.up.p99_us, r.up.max_us, r.up.n);
    std::snprintf(dn, sizeof dn, "%.1f/%.1f/%.1f (%zu)", r.down.p50_us, r.down.p99_us, r.down.max_us,
                  r.down.n);
    std::printf("%-8s %8.0f %9.3f | %-30s | %-30s | %9.1f | %s\n", r.label.c_str(), r.rate_hz,
                r.delay_s * 1e3, up, dn, r.link_cpu_percent, ok ? "yes" : "NO");
    std::printf("%-8s %18s | egress hop p50/p99 %.1f/%.1f us | egress hop p50/p99 %.1f/%.1f us |\n", "", "",
                r.up_parts.egress.p50_us, r.up_parts.egress.p99_us, r.down_parts.egress.p50_us,
                r.down_parts.egress.p99_us);
    std::printf("%-8s %18s | link release p50/p99 %.1f/%.1f us | link release p50/p99 %.1f/%.1f us |\n", "",
                "", r.up_parts.release.p50_us, r.up_parts.release.p99_us, r.down_parts.release.p50_us,
                r.down_parts.release.p99_us);
    j.push_back({{"case", r.label},
                 {"rate_hz", r.rate_hz},
                 {"delay_s", r.delay_s},
                 {"uplink",
                  {{"p50_us", r.up.p50_us},
                   {"p99_us", r.up.p99_us},
                   {"max_us", r.up.max_us},
                   {"mean_signed_us", r.up.mean_signed_us},
                   {"n", r.up.n}}},
                 {"downlink",
                  {{"p50_us", r.down.p50_us},
                   {"p99_us", r.down.p99_us},
                   {"max_us", r.down.max_us},
                   {"mean_signed_us", r.down.mean_signed_us},
                   {"n", r.down.n}}},
                 {"link_cpu_percent", r.link_cpu_percent},
                 {"link_loop_thread_cpu_percent", r.link_loop_cpu_percent},
                 {"egress_hop_us",
                  {{"up_p50", r.up_parts.egress.p50_us},
                   {"up_p99", r.up_parts.egress.p99_us},
                   {"down_p50", r.down_parts.egress.p50_us},
                   {"down_p99", r.down_parts.egress.p99_us}}},
                 {"link_release_error_us",
                  {{"up_p50", r.up_parts.release.p50_us},
                   {"up_p99", r.up_parts.release.p99_us},
                   {"down_p50", r.down_parts.release.p50_us},
                   {"down_p99", r.down_parts.release.p99_us}}},
                 {"p99_within_bound", ok}});
  }
  for (const auto& r : results) {
    if (r.label != "hop" && r.label != "fwd-hop") continue;
    // Delay 0: what arrives end to end is the latency of the path through the link. A direct connection
    // takes one DDS hop: measured in the same run on the same samples as the hop from the link's write to
    // the receiver (reception - link_release_ns, median of both directions). The link's own estimate of
    // its ingress hop is printed beside it.
    const double ratio_up = r.up.p50_us / r.hop_direct_us;
    const double ratio_dn = r.down.p50_us / r.hop_direct_us;
    std::printf(
        "%s, delay 0: end to end p50 uplink %.1f us, downlink %.1f us; one direct DDS hop (median, same run) "
        "%.1f us; ratio %.2f / %.2f, i.e. it adds %.2f / %.2f hops (bound 1: %s); the link's ingress "
        "hop estimate %.1f / %.1f us\n",
        r.label == "hop" ? "amb-link" : "bare forwarder", r.up.p50_us, r.down.p50_us, r.hop_direct_us,
        ratio_up, ratio_dn, ratio_up - 1.0, ratio_dn - 1.0, ratio_up <= 2.0 && ratio_dn <= 2.0 ? "yes" : "NO",
        r.link_hop_up_us, r.link_hop_down_us);
    j.push_back({{"case", r.label == "hop" ? "hop_summary" : "forwarder_hop_summary"},
                 {"ratio_up", ratio_up},
                 {"ratio_down", ratio_dn},
                 {"added_hops_up", ratio_up - 1.0},
                 {"added_hops_down", ratio_dn - 1.0},
                 {"direct_hop_us", r.hop_direct_us},
                 {"link_hop_up_us", r.link_hop_up_us},
                 {"link_hop_down_us", r.link_hop_down_us}});
  }
  if (baseline_seconds > 0) {
    std::printf(
        "baseline (same run): raw clock_nanosleep(TIMER_ABSTIME) at %.0f Hz, SCHED_FIFO 40: late p50 %.1f "
        "us, "
        "p99 %.1f us, max %.1f us (n %zu)\n",
        rate_hz, raw.p50_us, raw.p99_us, raw.max_us, raw.n);
    j.push_back({{"case", "raw_sleep_baseline"},
                 {"p50_us", raw.p50_us},
                 {"p99_us", raw.p99_us},
                 {"max_us", raw.max_us}});
  }
  for (const auto& r : results) {
    std::printf(
        "link CPU (%s): %.1f %% of one core = main thread (amb-link: the backstop) %.1f %% + other threads "
        "(Fast DDS) %.1f %%\n",
        r.label.c_str(), r.link_cpu_percent, r.link_loop_cpu_percent,
        r.link_cpu_percent - r.link_loop_cpu_percent);
  }
  std::vector<double> link_cpu, fwd_cpu, lfwd_cpu, ratios;
  for (const auto& r : results) {
    if (r.label == "cpu") link_cpu.push_back(r.link_cpu_percent);
    if (r.label == "fwd-cpu") fwd_cpu.push_back(r.link_cpu_percent);
    if (r.label == "lfwd-cpu") lfwd_cpu.push_back(r.link_cpu_percent);
  }
  // The ratio of each repeat (the link and the listener forwarder ran back to back), then their median.
  for (std::size_t i = 0; i < std::min(link_cpu.size(), lfwd_cpu.size()); ++i)
    ratios.push_back(link_cpu[i] / lfwd_cpu[i]);
  if (!link_cpu.empty() && !fwd_cpu.empty() && !lfwd_cpu.empty()) {
    auto list = [](const std::vector<double>& v) {
      std::string out;
      char one[32];
      for (double x : v) {
        std::snprintf(one, sizeof one, "%s%.1f", out.empty() ? "" : ", ", x);
        out += one;
      }
      return out;
    };
    std::printf(
        "CPU at %.0f Hz each way, %% of one core, median of %zu runs: amb-link %.1f %% [%s]; bare WaitSet "
        "forwarder %.1f %% [%s]; bare listener forwarder %.1f %% [%s] (the floor of Fast DDS's reception and "
        "writes); amb-link / listener forwarder %.2f (median of the per-run ratios), amb-link / WaitSet "
        "forwarder %.2f\n",
        cpu_rate_hz, link_cpu.size(), median_of(link_cpu), list(link_cpu).c_str(), median_of(fwd_cpu),
        list(fwd_cpu).c_str(), median_of(lfwd_cpu), list(lfwd_cpu).c_str(), median_of(ratios),
        median_of(link_cpu) / median_of(fwd_cpu));
    j.push_back({{"case", "cpu_summary"},
                 {"runs", link_cpu.size()},
                 {"link_cpu_percent", median_of(link_cpu)},
                 {"forwarder_cpu_percent", median_of(fwd_cpu)},
                 {"listener_forwarder_cpu_percent", median_of(lfwd_cpu)},
                 {"ratio", median_of(ratios)},
                 {"ratio_waitset", median_of(link_cpu) / median_of(fwd_cpu)}});
  }
  std::printf("endpoints (this process): %s\n", endpoint_sched.c_str());
  std::printf("mean signed error (us, >0 = late):");
  for (const auto& r : results)
    std::printf(" %s up %+.1f down %+.1f;", r.label.c_str(), r.up.mean_signed_us, r.down.mean_signed_us);
  std::printf(
      "\nbound: p99 <= %.0f us; CPU%% = the link's utime+stime over the streaming time, %% of one core\n",
      bound_us);
  for (const auto& r : results)
    std::printf("amb-link said (%s):\n%s", r.label.c_str(), r.link_log_tail.c_str());
  if (!json_file.empty()) std::ofstream(json_file) << j.dump(2) << "\n";
  fs::remove_all(dir);
  return 0;
}
