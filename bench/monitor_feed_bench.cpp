// monitor_feed_bench: the real amb-monitor process receiving every stream over DDS at the rotor rate,
// end to end. Three OS processes on this host:
//
//   this one (the feeder)  publishes what the rig, the link and the shore publish for the monitor, on
//                          both domains, with the partition and QoS profiles the monitor subscribes with:
//                          the log batches as the producers make them (dds::LogBatcher: 24 steps or 20 ms
//                          per batch): RigLogBatch (sensor_subsea, truth, command_subsea), ShoreLogBatch
//                          (sensor_shore, command_shore), LinkSampleBatch (link events both ways), so 7
//                          records per step in 3 messages per 24 steps; and rig status, controller status
//                          and link stats both ways (10 Hz); paced on CLOCK_MONOTONIC at the sample rate,
//                          with rotor-like content (an unbalance orbit at 6000 rpm plus seeded noise,
//                          PID-like commands, a jittered 0.5 ms cable delay). The per-sample control topics
//                          are not fed: the monitor does not read them;
//   amb-monitor            started as amb-run starts it (--config, --partition, --out), on a generated
//                          rotor experiment of the requested duration; it finishes by itself when every
//                          truth sample arrived, writes its run folder and announces DONE; then STOP;
//   a baseline subscriber  this binary with --sink: the same six readers, profiles and WaitSet loop as
//                          the monitor, but it takes every sample and discards it (it only adds up the
//                          record counts of the batches: no unpacking, no HDF5, no metrics).
//
// Every --sample-s seconds of streaming the feeder reads utime + stime (/proc/PID/stat) and VmRSS
// (/proc/PID/status) of the three processes. It prints one row per window, the monitor's CPU as % of one
// core (median and max over windows), VmRSS at the start and end of streaming, records published vs
// logged per stream (from the monitor's log.h5) and the ratio of the monitor's CPU to the baseline's.
//
//   monitor_feed_bench [--monitor BIN/amb-monitor] [--seconds S | --minutes M] [--mode realtime|lockstep]
//                      [--sample-s 10] [--no-sink] [--dir DIR] [--keep] [--json FILE]
//
// Exit status: 0 when the run was measured and nothing was lost (every stream's logged rows = published),
// 1 when records were lost or a process failed, 2 for bad input. The CPU figure is a measurement: it
// does not change the exit status (the summary says whether it meets the 25 % target).
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "bench/proc_stats.hpp"
#include "core/dds/app.hpp"
#include "core/dds/log_batcher.hpp"
#include "core/monitor/sample_log.hpp"
#include "core/experiment/experiment.hpp"
#include "core/util/subprocess.hpp"

namespace {

namespace fs = std::filesystem;
using amb::dds::monotonic_ns;
using amb::monitor::Stream;
using json = nlohmann::json;

constexpr double kTwoPi = 6.283185307179586476925286766559;

// ---- /proc ------------------------------------------------------------------------------------------

using amb::bench::process_cpu_s;

/// A "Name:  N kB" field of /proc/PID/status in MiB; NAN if absent.
double status_mib(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stod(line.substr(field.size() + 1)) / 1024.0;
  }
  return NAN;
}

struct ProcSample {
  double t_s = 0.0;  // since the start of streaming
  double cpu_s = NAN;
  double rss_mib = NAN;
  double anon_mib = NAN;  // RssAnon: heap and stacks (VmRSS also counts the mapped DDS shared memory)
  double steps = 0.0;     // steps published by then
};

ProcSample sample_process(pid_t pid, double t_s, double steps) {
  return {t_s, process_cpu_s(pid), status_mib(pid, "VmRSS"), status_mib(pid, "RssAnon"), steps};
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// CPU microseconds per published step in each window between consecutive samples.
std::vector<double> window_us_per_step(const std::vector<ProcSample>& s) {
  std::vector<double> out;
  for (std::size_t i = 1; i < s.size(); ++i) {
    const double n = s[i].steps - s[i - 1].steps;
    if (s[i].t_s - s[i - 1].t_s > 0.5 && n > 0) out.push_back(1e6 * (s[i].cpu_s - s[i - 1].cpu_s) / n);
  }
  return out;
}

/// % of one core in each window between consecutive samples.
std::vector<double> window_percent(const std::vector<ProcSample>& s) {
  std::vector<double> out;
  for (std::size_t i = 1; i < s.size(); ++i) {
    const double dt = s[i].t_s - s[i - 1].t_s;
    if (dt > 0.5) out.push_back(100.0 * (s[i].cpu_s - s[i - 1].cpu_s) / dt);
  }
  return out;
}

amb::Subprocess spawn(const std::vector<std::string>& args, const fs::path& log_file) {
  amb::SpawnOptions o;
  o.output_file = log_file.string();
  return amb::Subprocess::spawn(args, o);
}

// ---- the experiment ------------------------------------------------------------------------------------

std::string write_experiment(const fs::path& dir, const std::string& mode, double seconds,
                             const std::string& partition, const std::string& qos_file) {
  const fs::path rig = amb::experiment::repo_root() / "configs" / "rigs" / "rotor.toml";
  const fs::path file = dir / "monitor_feed.toml";
  std::ofstream out(file);
  out << "# Generated by monitor_feed_bench: the monitor's view of a rotor run; nothing is simulated.\n"
      << "name = \"monitor_feed_bench\"\nrig = \"rotor\"\nrig_file = \"" << rig.string() << "\"\nmode = \""
      << mode << "\"\nduration_s = " << seconds
      << "\n\n[controller]\nkind = \"pid\"\nkp = 0.7\nki = 15.0\nkd = 1.9e-3\n"
      << "derivative_filter_s = 16e-6\nlowpass_hz = 1200.0\nnotch_hz = 546.0\nnotch_quality = 3.0\n\n"
      << "[dds]\npartition = \"" << partition << "\"\n";
  if (!qos_file.empty()) out << "qos_file = \"" << fs::absolute(qos_file).string() << "\"\n";
  return file.string();
}

// ---- the readers the monitor has (also the baseline's) ---------------------------------------------------

/// The monitor's six readers (monitor/monitor_app.cpp: same topics, profiles and participants).
struct MonitorReaders {
  amb::dds::Reader<amb::msg::RigLogBatchPubSubType> rig_log;
  amb::dds::Reader<amb::msg::ShoreLogBatchPubSubType> shore_log;
  amb::dds::Reader<amb::msg::LinkSampleBatchPubSubType> link_log;
  amb::dds::Reader<amb::msg::RigStatusPubSubType> rig_status;
  amb::dds::Reader<amb::msg::ControllerStatusPubSubType> controller_status;
  amb::dds::Reader<amb::msg::LinkStatsPubSubType> link_stats;

  MonitorReaders(amb::dds::Participant& subsea, amb::dds::Participant& shore)
      : rig_log(subsea, amb::dds::kRigLogTopic, amb::dds::log_batch_profile(subsea), false),
        shore_log(shore, amb::dds::kShoreLogTopic, amb::dds::log_batch_profile(shore), false),
        link_log(shore, amb::dds::kLinkLogTopic, amb::dds::log_batch_profile(shore), false),
        rig_status(subsea, amb::dds::kRigStatusTopic, "log", false),
        controller_status(shore, amb::dds::kControllerStatusTopic, "log", false),
        link_stats(shore, amb::dds::kLinkStatsTopic, "log", false) {}

  std::vector<eprosima::fastdds::dds::Condition*> conditions() {
    return {&rig_log.condition(),    &shore_log.condition(),         &link_log.condition(),
            &rig_status.condition(), &controller_status.condition(), &link_stats.condition()};
  }
};

/// Per-stream counts, indexed by amb::monitor::Stream.
using Counts = std::array<std::uint64_t, amb::monitor::kStreamCount>;

json counts_json(const Counts& c) {
  json j;
  for (int i = 0; i < amb::monitor::kStreamCount; ++i) {
    if (static_cast<Stream>(i) == Stream::kEvents) continue;
    j[amb::monitor::stream_name(static_cast<Stream>(i))] = c[static_cast<std::size_t>(i)];
  }
  return j;
}

/// The baseline: takes every sample of the monitor's six readers and discards it.
int run_sink(const std::string& config, const std::string& partition, const std::string& counts_file) {
  amb::dds::install_stop_signals();
  const amb::experiment::Experiment e = amb::experiment::load_experiment(config);
  amb::dds::ParticipantOptions o;
  o.qos_file = e.dds.qos_file;
  o.partition = partition;
  o.domain = e.dds.subsea_domain;
  o.name = "bench-sink-subsea";
  amb::dds::Participant subsea(o);
  o.domain = e.dds.shore_domain;
  o.name = "bench-sink-shore";
  amb::dds::Participant shore(o);
  MonitorReaders r(subsea, shore);
  amb::dds::ProcessAnnouncer announcer("bench_sink", e.rig_id, subsea, &shore);
  amb::dds::ControlListener control(shore, e.rig_id);
  announcer.announce(amb::msg::kStateReady);
  eprosima::fastdds::dds::WaitSet ws;
  for (auto* c : r.conditions()) ws.attach_condition(*c);
  eprosima::fastdds::dds::ConditionSeq active;
  Counts n{};
  auto rig_log = std::make_unique<amb::msg::RigLogBatch>();
  auto shore_log = std::make_unique<amb::msg::ShoreLogBatch>();
  auto link_log = std::make_unique<amb::msg::LinkSampleBatch>();
  amb::msg::RigStatus rig_status;
  amb::msg::ControllerStatus controller_status;
  amb::msg::LinkStats link_stats;
  auto at = [&](Stream s) -> std::uint64_t& { return n[static_cast<std::size_t>(s)]; };
  while (!amb::dds::stop_requested().load()) {
    ws.wait(active, eprosima::fastrtps::Duration_t(0.05));
    control.poll();
    while (r.rig_log.take(*rig_log)) {
      at(Stream::kSensorSubsea) += rig_log->step_count();
      at(Stream::kTruth) += rig_log->step_count();
      at(Stream::kCommandSubsea) += rig_log->command_count();
    }
    while (r.shore_log.take(*shore_log)) {
      at(Stream::kSensorShore) += shore_log->sensor_count();
      at(Stream::kCommandShore) += shore_log->command_count();
    }
    while (r.link_log.take(*link_log)) at(Stream::kLinkSample) += link_log->event_count();
    while (r.rig_status.take(rig_status)) ++at(Stream::kRigStatus);
    while (r.controller_status.take(controller_status)) ++at(Stream::kControllerStatus);
    while (r.link_stats.take(link_stats)) ++at(Stream::kLinkStats);
  }
  std::ofstream(counts_file) << counts_json(n).dump(1) << "\n";
  announcer.announce(amb::msg::kStateDone);
  return 0;
}

// ---- the feeder
// ---------------------------------------------------------------------------------------------

/// Rotor-like content of one step: 4 channels (NDEX NDEY DEX DEY), an unbalance orbit at `speed` plus
/// seeded noise; commands a PID-like function of the sensors; a jittered cable delay.
class Content {
 public:
  explicit Content(std::uint32_t rig_id, double fs) : fs_(fs) {
    sensor_.rig_id(rig_id);
    sensor_.channel_count(4);
    command_.rig_id(rig_id);
    command_.channel_count(4);
    command_.controller_mode(1);
    truth_.rig_id(rig_id);
    truth_.channel_count(4);
    truth_.coil_count(8);
    truth_.force_count(4);
    event_.rig_id(rig_id);
  }

  void fill(std::uint64_t k, std::int64_t now_ns) {
    const double t = static_cast<double>(k) / fs_;
    const double speed = 6000.0 / 60.0 * kTwoPi;  // rad/s
    const double angle = std::fmod(speed * t, kTwoPi);
    const double gain_V_per_m = 8000.0;
    const std::array<double, 4> amp_m = {12e-6, 12e-6, 9e-6, 9e-6};
    const std::array<double, 4> phase = {0.0, -0.5 * kTwoPi / 2.0, 0.6, 0.6 - kTwoPi / 4.0};
    for (std::size_t c = 0; c < 4; ++c) {
      const double x = amp_m[c] * std::cos(angle - phase[c]) + 0.3e-6 * noise_(rng_);
      truth_.displacement_bearing_m()[c] = x;
      truth_.displacement_sensor_m()[c] = 1.05 * x;
      const double v = gain_V_per_m * 1.05 * x;
      sensor_.sensor_V()[c] = v;
      truth_.sensor_V()[c] = v;
      command_.command_V()[c] = -0.7 * v;
      truth_.applied_command_V()[c] = -0.7 * v;
      truth_.current_A()[2 * c] = 2.5 - 0.3 * v;
      truth_.current_A()[2 * c + 1] = 2.5 + 0.3 * v;
      truth_.force_N()[c] = -150.0 * v;
    }
    const std::int64_t up_ns = 500000 + static_cast<std::int64_t>(20000.0 * noise_(rng_));
    const std::int64_t down_ns = 500000 + static_cast<std::int64_t>(20000.0 * noise_(rng_));
    sensor_.step(k);
    sensor_.stamp_ns(now_ns);
    sensor_.speed_rad_s(speed);
    sensor_.rotor_angle_rad(angle);
    command_.from_step(k);
    command_.apply_step(k + 13);
    command_.stamp_ns(now_ns + 20000);
    truth_.step(k);
    truth_.time_s(t);
    truth_.applied_from_step(k >= 13 ? k - 13 : std::numeric_limits<std::uint64_t>::max());
    truth_.speed_rad_s(speed);
    truth_.rotor_angle_rad(angle);
    up_delay_ns_ = up_ns;
    down_delay_ns_ = down_ns;
  }

  amb::msg::SensorSample& sensor_subsea() {
    sensor_.link_delay_ns(0);
    sensor_.link_release_ns(0);
    return sensor_;
  }
  amb::msg::SensorSample& sensor_shore() {
    sensor_.link_delay_ns(up_delay_ns_);
    sensor_.link_release_ns(sensor_.stamp_ns() + up_delay_ns_);
    return sensor_;
  }
  amb::msg::ActuatorCommand& command_shore() {
    command_.link_delay_ns(0);
    command_.link_release_ns(0);
    return command_;
  }
  amb::msg::ActuatorCommand& command_subsea() {
    command_.link_delay_ns(down_delay_ns_);
    command_.link_release_ns(command_.stamp_ns() + down_delay_ns_);
    return command_;
  }
  amb::msg::RigTruth& truth() { return truth_; }
  amb::msg::LinkSampleEvent& event(std::uint32_t direction) {
    event_.direction(direction);
    event_.step(sensor_.step());
    event_.delay_ns(direction == 0 ? up_delay_ns_ : down_delay_ns_);
    return event_;
  }

 private:
  double fs_;
  std::mt19937_64 rng_{20261213};
  std::normal_distribution<double> noise_{0.0, 1.0};
  amb::msg::SensorSample sensor_;
  amb::msg::ActuatorCommand command_;
  amb::msg::RigTruth truth_;
  amb::msg::LinkSampleEvent event_;
  std::int64_t up_delay_ns_ = 0, down_delay_ns_ = 0;
};

struct Options {
  fs::path monitor;
  double seconds = 20.0;
  std::string mode = "realtime";
  double sample_s = 10.0;
  bool sink = true;
  fs::path dir;
  bool keep = false;
  std::string json_file;
  std::string qos_file;     // "" = configs/dds/qos.xml
  double max_wall_s = 0.0;  // > 0: stop streaming after this many wall seconds even if steps remain
};

int run_feeder(const Options& opt, const std::string& self_exe) {
  const std::string partition = "amb-feed-" + std::to_string(getpid());
  fs::create_directories(opt.dir);
  const std::string exp_file = write_experiment(opt.dir, opt.mode, opt.seconds, partition, opt.qos_file);
  const amb::experiment::Experiment e = amb::experiment::load_experiment(exp_file);
  const double fs = 1.0 / e.sample_time_s;
  const auto steps = static_cast<std::uint64_t>(e.steps);

  amb::dds::ParticipantOptions o;
  o.qos_file = e.dds.qos_file;
  o.partition = partition;
  o.domain = e.dds.subsea_domain;
  o.name = "bench-feed-subsea";
  amb::dds::Participant subsea(o);
  o.domain = e.dds.shore_domain;
  o.name = "bench-feed-shore";
  amb::dds::Participant shore(o);
  using amb::dds::Writer;
  const std::string batches = amb::dds::log_batch_profile(shore);
  spdlog::info("log batches on QoS profile \"{}\" of {}", batches, e.dds.qos_file);
  Writer<amb::msg::RigLogBatchPubSubType> rig_log(subsea, amb::dds::kRigLogTopic, batches);
  Writer<amb::msg::RigStatusPubSubType> rig_status(subsea, amb::dds::kRigStatusTopic, "log");
  Writer<amb::msg::ShoreLogBatchPubSubType> shore_log(shore, amb::dds::kShoreLogTopic, batches);
  Writer<amb::msg::ControllerStatusPubSubType> controller_status(shore, amb::dds::kControllerStatusTopic,
                                                                 "log");
  Writer<amb::msg::LinkStatsPubSubType> link_stats(shore, amb::dds::kLinkStatsTopic, "log");
  Writer<amb::msg::LinkSampleBatchPubSubType> link_log(shore, amb::dds::kLinkLogTopic, batches);
  amb::dds::Reader<amb::msg::ProcessStatePubSubType> states_subsea(subsea, amb::dds::kProcessStateTopic,
                                                                   "state");
  amb::dds::Reader<amb::msg::ProcessStatePubSubType> states_shore(shore, amb::dds::kProcessStateTopic,
                                                                  "state");
  Writer<amb::msg::ExperimentControlPubSubType> control_w(shore, amb::dds::kExperimentControlTopic, "state");
  Writer<amb::msg::ExperimentControlPubSubType> control_w_subsea(subsea, amb::dds::kExperimentControlTopic,
                                                                 "state");

  const fs::path run_dir = opt.dir / "run";
  amb::Subprocess monitor = spawn({opt.monitor.string(), "--config", exp_file, "--partition", partition,
                                   "--out", fs::absolute(run_dir).string()},
                                  opt.dir / "amb-monitor.log");
  const pid_t monitor_pid = monitor.pid();
  const fs::path sink_counts = opt.dir / "sink_counts.json";
  amb::Subprocess sink = opt.sink ? spawn({self_exe, "--sink", "--config", exp_file, "--partition", partition,
                                           "--sink-out", sink_counts.string()},
                                          opt.dir / "bench_sink.log")
                                  : amb::Subprocess();
  const pid_t sink_pid = sink.pid();  // -1: no baseline
  std::uint32_t monitor_state = amb::msg::kStateStarting, sink_state = amb::msg::kStateStarting;
  std::string monitor_message;
  auto read_states = [&] {
    amb::msg::ProcessState s;
    for (auto* r : {&states_subsea, &states_shore}) {
      while (r->take(s)) {
        if (s.rig_id() != e.rig_id) continue;
        if (s.process() == "monitor") {
          monitor_state = s.state();
          monitor_message = s.message();
        }
        if (s.process() == "bench_sink") sink_state = s.state();
      }
    }
  };
  auto send = [&](std::uint32_t command) {
    static std::uint64_t seq = 0;
    amb::msg::ExperimentControl m;
    m.rig_id(e.rig_id);
    m.command(command);
    m.seq(++seq);
    control_w.write(m);
    control_w_subsea.write(m);
  };
  auto fail = [&](const std::string& why) {
    spdlog::error("{}", why);
    send(amb::msg::kControlStop);
    monitor.kill(SIGTERM);
    sink.kill(SIGTERM);
    monitor.stop(std::chrono::seconds(10), std::chrono::seconds(5));
    if (sink_pid > 0) sink.stop(std::chrono::seconds(10), std::chrono::seconds(5));
    return 1;
  };

  // 1. Discovery: the monitor READY, the baseline READY, every writer matched by both.
  const int readers = opt.sink ? 2 : 1;
  const auto t_disc = std::chrono::steady_clock::now();
  while (true) {
    read_states();
    const bool ok = monitor_state == amb::msg::kStateReady &&
                    (!opt.sink || sink_state == amb::msg::kStateReady) && rig_log.matched() >= readers &&
                    shore_log.matched() >= readers && link_log.matched() >= readers &&
                    rig_status.matched() >= readers && controller_status.matched() >= readers &&
                    link_stats.matched() >= readers && control_w.matched() >= readers;
    if (ok) break;
    if (monitor_state == amb::msg::kStateFailed) return fail("amb-monitor failed: " + monitor_message);
    if (monitor.poll().has_value()) {
      return fail("amb-monitor exited during discovery; see " + (opt.dir / "amb-monitor.log").string());
    }
    if (std::chrono::steady_clock::now() - t_disc > std::chrono::seconds(90)) {
      return fail("discovery did not complete within 90 s (monitor state " + std::to_string(monitor_state) +
                  ", baseline state " + std::to_string(sink_state) + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  spdlog::info("monitor (pid {}) and baseline (pid {}) ready after {:.1f} s; streaming {} steps at {:.0f} Hz",
               monitor_pid, sink_pid,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t_disc).count(), steps, fs);
  send(amb::msg::kControlStart);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  // 2. Stream, sampling the processes every sample_s from a second thread.
  const pid_t self = getpid();
  std::vector<ProcSample> mon_s, sink_s, feed_s;
  std::mutex mu;
  std::atomic<bool> streaming{true};
  const std::int64_t t0_ns = monotonic_ns() + 2000000;
  std::atomic<std::uint64_t> steps_done{0};
  auto take_samples = [&] {
    const double t = 1e-9 * static_cast<double>(monotonic_ns() - t0_ns);
    const auto n = static_cast<double>(steps_done.load());
    std::lock_guard<std::mutex> lock(mu);
    mon_s.push_back(sample_process(monitor_pid, t, n));
    if (sink_pid > 0) sink_s.push_back(sample_process(sink_pid, t, n));
    feed_s.push_back(sample_process(self, t, n));
  };
  std::thread sampler([&] {
    timespec ts{};
    ts.tv_sec = t0_ns / 1000000000;
    ts.tv_nsec = t0_ns % 1000000000;
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    take_samples();
    const auto period_ns = static_cast<std::int64_t>(opt.sample_s * 1e9);
    for (std::int64_t i = 1; streaming.load(); ++i) {
      const std::int64_t next = t0_ns + i * period_ns;
      while (streaming.load() && monotonic_ns() < next)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (!streaming.load()) break;
      take_samples();
    }
  });

  // Records per stream that went out (published) or were in a batch whose write failed (failed); the
  // writes themselves per topic.
  Counts published{}, failed{};
  struct WriteStats {
    std::uint64_t writes = 0, failed = 0;
    std::int64_t total_ns = 0, max_ns = 0;
  };
  std::map<std::string, WriteStats> writes;
  auto timed_write = [&](auto& writer, const auto& msg, const std::string& topic) {
    const std::int64_t w0 = monotonic_ns();
    const bool ok = writer.write(msg);
    const std::int64_t dt = monotonic_ns() - w0;
    WriteStats& w = writes[topic];
    ++(ok ? w.writes : w.failed);
    w.total_ns += dt;
    w.max_ns = std::max(w.max_ns, dt);
    return ok;
  };
  auto account = [&](bool ok, Stream s, std::uint64_t n) {
    (ok ? published : failed)[static_cast<std::size_t>(s)] += n;
  };
  auto put = [&](auto& writer, auto& msg, Stream s) {
    account(timed_write(writer, msg, amb::monitor::stream_name(s)), s, 1);
  };
  // The producers' batching (amb-rig, amb-shore, amb-link): the same batcher, capacities and age limit.
  amb::dds::LogBatcher<amb::msg::RigLogBatch> rig_batch(e.rig_id, [&](const amb::msg::RigLogBatch& b) {
    const bool ok = timed_write(rig_log, b, amb::dds::kRigLogTopic);
    account(ok, Stream::kSensorSubsea, b.step_count());
    account(ok, Stream::kTruth, b.step_count());
    account(ok, Stream::kCommandSubsea, b.command_count());
    return ok;
  });
  amb::dds::LogBatcher<amb::msg::ShoreLogBatch> shore_batch(e.rig_id, [&](const amb::msg::ShoreLogBatch& b) {
    const bool ok = timed_write(shore_log, b, amb::dds::kShoreLogTopic);
    account(ok, Stream::kSensorShore, b.sensor_count());
    account(ok, Stream::kCommandShore, b.command_count());
    return ok;
  });
  amb::dds::LogBatcher<amb::msg::LinkSampleBatch> link_batch(
      e.rig_id, [&](const amb::msg::LinkSampleBatch& b) {
        const bool ok = timed_write(link_log, b, amb::dds::kLinkLogTopic);
        account(ok, Stream::kLinkSample, b.event_count());
        return ok;
      });
  Content content(e.rig_id, fs);
  amb::msg::RigStatus rs;
  rs.rig_id(e.rig_id);
  rs.state(amb::msg::kStateRunning);
  amb::msg::ControllerStatus cs;
  cs.rig_id(e.rig_id);
  cs.mode(1);
  cs.loop_delay_steps(13);
  amb::msg::LinkStats ls;
  ls.rig_id(e.rig_id);
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / fs));
  const auto status_every = static_cast<std::uint64_t>(std::max<std::int64_t>(1, std::llround(0.1 * fs)));
  std::int64_t max_lag_ns = 0;
  std::uint64_t late_steps = 0;  // steps published more than 1 ms after their time
  const std::int64_t wall_limit_ns =
      opt.max_wall_s > 0.0 ? t0_ns + static_cast<std::int64_t>(opt.max_wall_s * 1e9) : INT64_MAX;
  std::uint64_t sent = 0;
  for (std::uint64_t k = 0; k < steps; ++k) {
    const std::int64_t deadline = t0_ns + static_cast<std::int64_t>(k) * period_ns;
    std::int64_t now = monotonic_ns();
    if (now < deadline) {
      timespec ts{};
      ts.tv_sec = deadline / 1000000000;
      ts.tv_nsec = deadline % 1000000000;
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      now = monotonic_ns();
    }
    const std::int64_t lag = now - deadline;
    max_lag_ns = std::max(max_lag_ns, lag);
    if (lag > 1000000) ++late_steps;
    if (now >= wall_limit_ns) break;
    content.fill(k, now);
    using amb::msg::LinkSampleBatch, amb::msg::RigLogBatch, amb::msg::ShoreLogBatch;
    rig_batch.append<0>(now, [&](RigLogBatch& b, std::size_t i) {
      b.sensor()[i] = content.sensor_subsea();
      b.truth()[i] = content.truth();
    });
    link_batch.append<0>(now, [&](LinkSampleBatch& b, std::size_t i) { b.event()[i] = content.event(0); });
    shore_batch.append<0>(now,
                          [&](ShoreLogBatch& b, std::size_t i) { b.sensor()[i] = content.sensor_shore(); });
    shore_batch.append<1>(now,
                          [&](ShoreLogBatch& b, std::size_t i) { b.command()[i] = content.command_shore(); });
    link_batch.append<0>(now, [&](LinkSampleBatch& b, std::size_t i) { b.event()[i] = content.event(1); });
    rig_batch.append<1>(now,
                        [&](RigLogBatch& b, std::size_t i) { b.command()[i] = content.command_subsea(); });
    rig_batch.flush_due(now);
    shore_batch.flush_due(now);
    link_batch.flush_due(now);
    if (k % status_every == 0) {
      rs.step(k);
      rs.max_step_compute_s(2.1e-5);
      put(rig_status, rs, Stream::kRigStatus);
      cs.step(k);
      cs.updates(k + 1);
      cs.max_update_s(1.2e-5);
      cs.median_update_s(4e-6);
      put(controller_status, cs, Stream::kControllerStatus);
      for (std::uint32_t d = 0; d < 2; ++d) {
        ls.direction(d);
        ls.received(k + 1);
        ls.forwarded(k + 1);
        ls.delay_p50_s(5e-4);
        ls.delay_p99_s(5.4e-4);
        ls.delay_max_s(5.8e-4);
        ls.configured_delay_s(5e-4);
        put(link_stats, ls, Stream::kLinkStats);
      }
    }
    sent = k + 1;
    steps_done.store(sent, std::memory_order_relaxed);
  }
  // The end of the run: the producers flush their partial batches before they report DONE.
  rig_batch.flush();
  shore_batch.flush();
  link_batch.flush();
  const bool cut_short = sent < steps;
  const double stream_wall_s = 1e-9 * static_cast<double>(monotonic_ns() - t0_ns);
  streaming.store(false);
  sampler.join();
  take_samples();  // the end of streaming
  spdlog::info("streamed {} of {} steps in {:.2f} s (max lag {:.2f} ms, {} steps > 1 ms late)", sent, steps,
               stream_wall_s, 1e-6 * static_cast<double>(max_lag_ns), late_steps);

  // 3. The monitor completes by itself (every truth sample), writes its run folder and reports DONE.
  const auto t_end = std::chrono::steady_clock::now();
  if (cut_short) {
    // The monitor waits for every step of the experiment: tell it the run is over once the log has had
    // time to take in what was sent (it then flushes and writes its run folder from what it has).
    std::this_thread::sleep_for(std::chrono::seconds(2));
    send(amb::msg::kControlStop);
  }
  double drained_s = NAN;
  const double limit_s = 120.0 + 2.0 * opt.seconds;
  while (monitor_state != amb::msg::kStateDone && monitor_state != amb::msg::kStateFailed) {
    read_states();
    if (std::isnan(drained_s) && fs::exists(run_dir / "summary.json")) {
      drained_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_end).count();
    }
    if (monitor.poll().has_value()) return fail("amb-monitor exited before DONE");
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t_end).count() > limit_s) {
      return fail("amb-monitor did not report DONE within " + std::to_string(static_cast<int>(limit_s)) +
                  " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double done_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_end).count();
  const ProcSample mon_done = sample_process(monitor_pid, stream_wall_s + done_s, static_cast<double>(sent));
  send(amb::msg::kControlStop);
  const int mon_status = monitor.stop(std::chrono::seconds(20), std::chrono::seconds(5));
  const int sink_status = sink_pid > 0 ? sink.stop(std::chrono::seconds(20), std::chrono::seconds(5)) : 0;

  // 4. Completeness: rows of the monitor's log against what was published.
  Counts logged{};
  {
    amb::monitor::SampleLogReader log((run_dir / "log.h5").string());
    for (int i = 0; i < amb::monitor::kStreamCount; ++i)
      logged[static_cast<std::size_t>(i)] = log.count(static_cast<Stream>(i));
  }
  Counts sunk{};
  if (sink_pid > 0 && fs::exists(sink_counts)) {
    json j = json::parse(std::ifstream(sink_counts));
    for (int i = 0; i < amb::monitor::kStreamCount; ++i) {
      const char* name = amb::monitor::stream_name(static_cast<Stream>(i));
      if (j.contains(name)) sunk[static_cast<std::size_t>(i)] = j[name].get<std::uint64_t>();
    }
  }

  // 5. Report.
  const std::vector<double> mon_pct = window_percent(mon_s);
  const std::vector<double> sink_pct = window_percent(sink_s);
  const std::vector<double> feed_pct = window_percent(feed_s);
  std::printf(
      "\nwindow   t_end_s  monitor_%%core  baseline_%%core  feeder_%%core  monitor_VmRSS_MiB  RssAnon_MiB\n");
  for (std::size_t i = 0; i < mon_pct.size(); ++i) {
    std::printf("%6zu  %8.1f  %13.1f  %14.1f  %12.1f  %17.1f  %11.1f\n", i + 1, mon_s[i + 1].t_s, mon_pct[i],
                i < sink_pct.size() ? sink_pct[i] : NAN, i < feed_pct.size() ? feed_pct[i] : NAN,
                mon_s[i + 1].rss_mib, mon_s[i + 1].anon_mib);
  }
  const double mon_med = median(mon_pct);
  const double mon_max = mon_pct.empty() ? NAN : *std::max_element(mon_pct.begin(), mon_pct.end());
  const double sink_med = median(sink_pct);
  const double feed_med = median(feed_pct);
  const double mon_total =
      100.0 * (mon_s.back().cpu_s - mon_s.front().cpu_s) / (mon_s.back().t_s - mon_s.front().t_s);
  const double sink_total = sink_s.size() >= 2 ? 100.0 * (sink_s.back().cpu_s - sink_s.front().cpu_s) /
                                                     (sink_s.back().t_s - sink_s.front().t_s)
                                               : NAN;
  std::uint64_t pub_total = 0, log_total = 0;
  bool lossless = true;
  std::printf("\nstream              published     logged   baseline   in_failed_writes\n");
  for (int i = 0; i < amb::monitor::kStreamCount; ++i) {
    const auto s = static_cast<Stream>(i);
    if (s == Stream::kEvents) continue;
    const auto u = static_cast<std::size_t>(i);
    std::printf("%-17s %11llu %10llu %10llu %18llu\n", amb::monitor::stream_name(s),
                static_cast<unsigned long long>(published[u]), static_cast<unsigned long long>(logged[u]),
                static_cast<unsigned long long>(sunk[u]), static_cast<unsigned long long>(failed[u]));
    pub_total += published[u];
    log_total += logged[u];
    if (logged[u] != published[u] || failed[u] != 0) lossless = false;
  }
  std::uint64_t messages = 0;
  std::printf("\nwrites by topic        written   failed  write_mean_us  write_max_ms\n");
  for (const auto& [topic, w] : writes) {
    const std::uint64_t n = w.writes + w.failed;
    messages += w.writes;
    std::printf("%-21s %8llu %8llu %14.2f %13.2f\n", topic.c_str(), static_cast<unsigned long long>(w.writes),
                static_cast<unsigned long long>(w.failed),
                n ? 1e-3 * static_cast<double>(w.total_ns) / static_cast<double>(n) : 0.0,
                1e-6 * static_cast<double>(w.max_ns));
  }
  std::printf("%-17s %11llu %10llu\n", "all", static_cast<unsigned long long>(pub_total),
              static_cast<unsigned long long>(log_total));
  const double achieved_hz = static_cast<double>(sent) / stream_wall_s;
  std::printf(
      "\nmode %s, %.0f Hz asked, %llu steps in %.1f s: %.0f steps/s achieved (%.3f x real time), %.0f "
      "records/s into the monitor in %.0f DDS samples/s\n",
      e.mode.c_str(), fs, static_cast<unsigned long long>(sent), stream_wall_s, achieved_hz, achieved_hz / fs,
      static_cast<double>(pub_total) / stream_wall_s, static_cast<double>(messages) / stream_wall_s);
  std::printf(
      "monitor CPU:        median %.1f %%, max %.1f %% of one core over %zu windows of %.0f s (whole: %.1f "
      "%%)\n",
      mon_med, mon_max, mon_pct.size(), opt.sample_s, mon_total);
  std::printf(
      "baseline CPU:       median %.1f %% (take and discard, same readers); ratio monitor / baseline = %.2f "
      "(whole run %.2f)\n",
      sink_med, mon_med / sink_med, mon_total / sink_total);
  std::printf("feeder CPU:         median %.1f %%\n", feed_med);
  const double mon_us = median(window_us_per_step(mon_s));
  const double sink_us = median(window_us_per_step(sink_s));
  std::printf(
      "CPU per step:       monitor median %.2f us, baseline %.2f us (ratio %.2f): at %.0f Hz that is %.0f %% "
      "and %.0f %% of one core\n",
      mon_us, sink_us, mon_us / sink_us, fs, mon_us * 1e-6 * fs * 100.0, sink_us * 1e-6 * fs * 100.0);
  // The target is at the full rate: judged on the measured % when the feed kept the rate, else on the
  // per-step cost scaled to it.
  const bool full_rate = achieved_hz >= 0.95 * fs;
  const double at_rate = full_rate ? std::max(mon_med, mon_max) : mon_us * 1e-6 * fs * 100.0;
  std::printf("target <= 25 %% of one core at %.0f Hz: %s (%s %.0f %%)\n", fs,
              at_rate <= 25.0 ? "met" : "NOT met",
              full_rate ? "measured max" : "feed below the rate; per-step cost scaled to it:", at_rate);
  std::printf(
      "monitor VmRSS MiB:  start %.1f, end %.1f (growth %.2f; RssAnon %.1f -> %.1f); after the run folder "
      "%.1f\n",
      mon_s.front().rss_mib, mon_s.back().rss_mib, mon_s.back().rss_mib - mon_s.front().rss_mib,
      mon_s.front().anon_mib, mon_s.back().anon_mib, mon_done.rss_mib);
  if (mon_s.size() >= 3) {
    std::printf("monitor VmRSS MiB:  first window %.1f, second half growth %.2f\n", mon_s[1].rss_mib,
                mon_s.back().rss_mib - mon_s[mon_s.size() / 2].rss_mib);
    if (sink_s.size() >= 3) {
      // The take-and-discard subscriber of the same topics: what Fast DDS alone grows by.
      std::printf("baseline VmRSS MiB: start %.1f, end %.1f, second half growth %.2f (RssAnon %.1f -> %.1f)\n",
                  sink_s.front().rss_mib, sink_s.back().rss_mib,
                  sink_s.back().rss_mib - sink_s[sink_s.size() / 2].rss_mib, sink_s.front().anon_mib,
                  sink_s.back().anon_mib);
    }
  }
  std::printf("records:            published %llu, logged %llu: %s\n",
              static_cast<unsigned long long>(pub_total), static_cast<unsigned long long>(log_total),
              lossless ? "nothing lost" : "RECORDS LOST");
  std::printf(
      "after streaming:    summary.json after %.1f s, DONE after %.1f s (run folder written by the "
      "monitor)\n",
      drained_s, done_s);
  std::printf("feeder pacing:      max lag %.2f ms, %llu of %llu steps > 1 ms late\n",
              1e-6 * static_cast<double>(max_lag_ns), static_cast<unsigned long long>(late_steps),
              static_cast<unsigned long long>(steps));

  if (!opt.json_file.empty()) {
    json j;
    j["mode"] = e.mode;
    j["rate_hz"] = fs;
    j["seconds"] = opt.seconds;
    j["stream_wall_s"] = stream_wall_s;
    j["sample_s"] = opt.sample_s;
    j["monitor_cpu_percent"] = {
        {"median", mon_med}, {"max", mon_max}, {"whole", mon_total}, {"windows", mon_pct}};
    j["baseline_cpu_percent"] = {{"median", sink_med}, {"whole", sink_total}, {"windows", sink_pct}};
    j["feeder_cpu_percent"] = {{"median", feed_med}, {"windows", feed_pct}};
    j["ratio_monitor_vs_baseline"] = mon_med / sink_med;
    j["steps_published"] = sent;
    j["achieved_steps_per_s"] = achieved_hz;
    j["monitor_cpu_us_per_step"] = mon_us;
    j["baseline_cpu_us_per_step"] = sink_us;
    json rss = json::array();
    for (const auto& s : mon_s)
      rss.push_back({{"t_s", s.t_s}, {"VmRSS_MiB", s.rss_mib}, {"RssAnon_MiB", s.anon_mib}});
    j["monitor_rss"] = rss;
    json sink_rss = json::array();
    for (const auto& x : sink_s)
      sink_rss.push_back({{"t_s", x.t_s}, {"VmRSS_MiB", x.rss_mib}, {"RssAnon_MiB", x.anon_mib}});
    j["baseline_rss"] = sink_rss;
    j["published"] = counts_json(published);
    j["dds_samples_per_s"] = static_cast<double>(messages) / stream_wall_s;
    j["logged"] = counts_json(logged);
    j["baseline_received"] = counts_json(sunk);
    j["lossless"] = lossless;
    j["done_after_stream_s"] = done_s;
    j["max_lag_ms"] = 1e-6 * static_cast<double>(max_lag_ns);
    std::ofstream(opt.json_file) << j.dump(1) << "\n";
  }
  // Stopped before the experiment's last step, the monitor reports an interrupted run (exit status 1).
  const int expected_exit = cut_short ? 1 : 0;
  if (!(WIFEXITED(mon_status) && WEXITSTATUS(mon_status) == expected_exit)) {
    spdlog::error("amb-monitor did not exit cleanly (status {}); see {}", mon_status,
                  (opt.dir / "amb-monitor.log").string());
    lossless = false;
  }
  if (sink_pid > 0 && !(WIFEXITED(sink_status) && WEXITSTATUS(sink_status) == 0)) {
    spdlog::warn("the baseline subscriber did not exit cleanly (status {})", sink_status);
  }
  if (!opt.keep) fs::remove_all(run_dir);
  return lossless ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"monitor_feed_bench: the real amb-monitor receiving every stream over DDS at 12 kHz"};
  Options opt;
  double minutes = 0.0;
  bool sink_mode = false;
  std::string config, partition, sink_out;
  app.add_option("--monitor", opt.monitor, "amb-monitor binary (default: next to this one)");
  app.add_option("--seconds", opt.seconds, "streaming duration in seconds (default 20)");
  app.add_option("--minutes", minutes, "streaming duration in minutes (overrides --seconds)");
  app.add_option("--mode", opt.mode,
                 "the experiment's mode: what the monitor waits for before it finishes (lockstep: every "
                 "stream whole)")
      ->check(CLI::IsMember({"realtime", "lockstep"}));
  app.add_option("--sample-s", opt.sample_s, "CPU and VmRSS sampling period (default 10 s)");
  app.add_flag(
      "--no-sink", [&](std::int64_t) { opt.sink = false; }, "no baseline subscriber");
  app.add_option("--dir", opt.dir, "working folder (default a new folder under /tmp)");
  app.add_flag("--keep", opt.keep, "keep the monitor's run folder (DIR/run)");
  app.add_option("--json", opt.json_file, "write the figures as JSON");
  app.add_option(
      "--max-wall-s", opt.max_wall_s,
      "stop streaming after this many wall seconds (when the host cannot keep the rate), then STOP");
  app.add_option("--qos", opt.qos_file, "QoS profile file for every process (default configs/dds/qos.xml)");
  app.add_flag("--sink", sink_mode, "(internal) run as the baseline subscriber");
  app.add_option("--config", config, "(internal, --sink) experiment file");
  app.add_option("--partition", partition, "(internal, --sink) partition");
  app.add_option("--sink-out", sink_out, "(internal, --sink) where to write the counts");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_pattern("[%H:%M:%S.%e] [monitor_feed_bench] [%l] %v");
  try {
    const std::string self = fs::canonical("/proc/self/exe").string();
    if (sink_mode) return run_sink(config, partition, sink_out);
    if (minutes > 0.0) opt.seconds = 60.0 * minutes;
    if (!(opt.seconds > 0.0) || !(opt.sample_s > 0.0)) {
      spdlog::error("--seconds and --sample-s must be > 0");
      return 2;
    }
    if (opt.monitor.empty()) opt.monitor = fs::path(self).parent_path() / "amb-monitor";
    if (!fs::exists(opt.monitor)) {
      spdlog::error("--monitor: {}: not found (build the amb-monitor target)", opt.monitor.string());
      return 2;
    }
    const bool temp_dir = opt.dir.empty();
    if (temp_dir) {
      char tmpl[] = "/tmp/monitor_feed_bench.XXXXXX";
      if (mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
      opt.dir = tmpl;
    }
    const int rc = run_feeder(opt, self);
    if (temp_dir && !opt.keep && rc == 0) fs::remove_all(opt.dir);
    if (rc != 0 || opt.keep) std::printf("working folder: %s\n", opt.dir.c_str());
    return rc;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
