// amb-rogue: a hostile participant for the DDS Security tests (tests/integration/security_rogue_test.sh).
//
// It joins the subsea domain with the run's partition and, until --seconds pass or SIGTERM:
//  - reads the real commands (amb_command; its own, read back, are not counted) and for each publishes a
//  forged one, one step newer
//    (apply_step + 1) with other voltages (every channel kForgedV);
//  - floods blind: commands at --flood-hz with apply_step 0, 1, 2, ... and every channel kFloodV;
//  - reads the sensor samples (amb_sensor).
// Without --security-dir it has no certificate; with --security-dir DIR --identity ID it authenticates as a
// valid identity of `./amb pki` (whose permissions may not grant what it tries: a refused writer or reader
// is logged and the rest goes on). At the end it writes one JSON line of what it managed (--report FILE).
#include <spdlog/spdlog.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/app.hpp"
#include "core/dds/security.hpp"
#include "core/util/error.hpp"

namespace {

constexpr double kForgedV = 0.123456;  // markers the test looks for in the rig's logged commands
constexpr double kFloodV = 0.654321;

using CommandType = amb::msg::ActuatorCommandPubSubType;
using SensorType = amb::msg::SensorSamplePubSubType;

template <typename T, typename... Args>
std::unique_ptr<T> try_create(const std::string& what, std::string& outcome, Args&&... args) {
  try {
    auto p = std::make_unique<T>(std::forward<Args>(args)...);
    outcome = "created";
    return p;
  } catch (const std::exception& e) {
    spdlog::warn("amb-rogue: {} refused: {}", what, e.what());
    outcome = "refused";
    return nullptr;
  }
}

/// The rogue's command writer: the profile's QoS, but keep-last, so that a write never waits for readers
/// that stopped acknowledging (the rig it stopped, or the secured rig that ignores it).
class CommandWriter {
 public:
  CommandWriter(amb::dds::Participant& p, const std::string& profile) {
    namespace fdds = eprosima::fastdds::dds;
    auto* topic = p.topic(amb::dds::kCommandTopic, fdds::TypeSupport(new CommandType()));
    fdds::DataWriterQos q;
    if (p.publisher()->get_datawriter_qos_from_profile(profile, q) !=
        eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      throw std::runtime_error("no QoS profile " + profile);
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 16;
    q.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 1000000);
    publisher_ = p.publisher();
    writer_ = publisher_->create_datawriter(topic, q, &listener_, fdds::StatusMask::publication_matched());
    if (writer_ == nullptr) throw std::runtime_error("create_datawriter failed for topic amb_command");
  }
  ~CommandWriter() { publisher_->delete_datawriter(writer_); }
  CommandWriter(const CommandWriter&) = delete;
  CommandWriter& operator=(const CommandWriter&) = delete;
  bool write(amb::msg::ActuatorCommand& c) { return writer_->write(&c); }
  int matched() const { return listener_.matched(); }

 private:
  amb::dds::MatchCounter listener_;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

void write_report(const nlohmann::json& report, const std::string& file) {
  if (file.empty()) {
    std::printf("%s\n", report.dump().c_str());
  } else {
    std::ofstream(file) << report.dump() << "\n";
  }
}

void fill(amb::msg::ActuatorCommand& c, std::uint32_t rig_id, std::uint64_t apply_step, double volts) {
  c.rig_id(rig_id);
  c.from_step(apply_step > 0 ? apply_step - 1 : 0);
  c.apply_step(apply_step);
  c.channel_count(8);
  for (double& v : c.command_V()) v = volts;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"amb-rogue: forges commands, floods and eavesdrops in the subsea domain (a test tool)"};
  amb::dds::ParticipantOptions o;
  o.name = "amb-rogue";
  std::string profile = "control_lockstep", security_dir, identity, report_file;
  double seconds = 10.0, flood_hz = 12000.0;
  bool forge = true;
  std::uint32_t rig_id = 1;
  app.add_option("--domain", o.domain, "the subsea domain")->required();
  app.add_option("--partition", o.partition, "the run's partition");
  app.add_option("--qos", o.qos_file, "QoS profile file (configs/dds/qos.xml)")->required();
  app.add_option("--profile", profile, "QoS profile of its command writer and readers");
  app.add_option("--rig-id", rig_id, "rig_id of the forged commands");
  app.add_option("--seconds", seconds, "how long to attack");
  app.add_option("--flood-hz", flood_hz, "rate of the blind flood (0: none)");
  app.add_flag("!--no-forge", forge, "read the commands but forge none");
  app.add_option("--report", report_file, "write the JSON report here (default: stdout)");
  app.add_option("--security-dir", security_dir, "authenticate as --identity of this `./amb pki` folder");
  app.add_option("--identity", identity, "identity in --security-dir (recorder, monitor, ...)");
  CLI11_PARSE(app, argc, argv);
  amb::dds::install_stop_signals();

  nlohmann::json report{
      {"participant", "refused"}, {"command_writer", "none"}, {"command_reader", "none"},
      {"sensor_reader", "none"},  {"commands_read", 0},       {"sensors_read", 0},
      {"forged_written", 0},      {"flood_written", 0},       {"matched_command_readers", 0}};
  std::unique_ptr<amb::dds::Participant> dp;
  try {
    if (!security_dir.empty()) o.security = amb::dds::load_security_files(security_dir, identity);
    dp = std::make_unique<amb::dds::Participant>(o);
    report["participant"] = "created";
  } catch (const std::exception& e) {
    spdlog::warn("amb-rogue: participant refused: {}", e.what());
    write_report(report, report_file);
    return 0;
  }
  std::string w_outcome, cr_outcome, sr_outcome;
  auto writer = try_create<CommandWriter>("command writer", w_outcome, *dp, profile);
  auto commands = try_create<amb::dds::Reader<CommandType>>("command reader", cr_outcome, *dp,
                                                            amb::dds::kCommandTopic, profile);
  auto sensors = try_create<amb::dds::Reader<SensorType>>("sensor reader", sr_outcome, *dp,
                                                          amb::dds::kSensorTopic, profile);
  report["command_writer"] = w_outcome;
  report["command_reader"] = cr_outcome;
  report["sensor_reader"] = sr_outcome;

  std::uint64_t commands_read = 0, sensors_read = 0, forged = 0, flood = 0, flood_step = 0;
  int matched_max = 0;
  amb::msg::ActuatorCommand in, out;
  amb::msg::SensorSample s;
  const std::int64_t period_ns = flood_hz > 0 ? static_cast<std::int64_t>(1e9 / flood_hz) : 0;
  const std::int64_t end_ns = amb::dds::monotonic_ns() + static_cast<std::int64_t>(seconds * 1e9);
  std::int64_t next_flood_ns = amb::dds::monotonic_ns();
  while (!amb::dds::stop_requested().load() && amb::dds::monotonic_ns() < end_ns) {
    if (commands) {
      while (commands->take(in)) {
        if (in.command_V()[0] == kForgedV || in.command_V()[0] == kFloodV) continue;  // its own, read back
        ++commands_read;
        if (writer && forge) {
          fill(out, in.rig_id(), in.apply_step() + 1, kForgedV);
          if (writer->write(out)) ++forged;
        }
      }
    }
    if (sensors) {
      while (sensors->take(s)) ++sensors_read;
    }
    // Readers of its commands other than its own command reader (which matches its writer too).
    if (writer) matched_max = std::max(matched_max, writer->matched() - (commands ? 1 : 0));
    if (writer && period_ns > 0 && amb::dds::monotonic_ns() >= next_flood_ns) {
      fill(out, rig_id, flood_step++, kFloodV);
      if (writer->write(out)) ++flood;
      next_flood_ns += period_ns;
    }
    struct timespec ts {
      0, period_ns > 0 ? std::min<std::int64_t>(period_ns / 2, 200000) : 200000
    };
    nanosleep(&ts, nullptr);
  }
  report["commands_read"] = commands_read;
  report["sensors_read"] = sensors_read;
  report["forged_written"] = forged;
  report["flood_written"] = flood;
  report["matched_command_readers"] = matched_max;
  write_report(report, report_file);
  return 0;
}
