#include "core/experiment/hardware_settings.hpp"

#include <arpa/inet.h>

#include <cmath>

#include "core/config/toml_reader.hpp"
#include "core/experiment/experiment.hpp"
#include "core/util/channels.hpp"
#include "core/util/error.hpp"

namespace amb::experiment {

using config::in_range;
using config::TableReader;

void parse_host_port(const std::string& key, const std::string& text, std::string& host, int& port) {
  const auto colon = text.rfind(':');
  in_addr a{};
  const bool ok = colon != std::string::npos && colon > 0 && colon + 1 < text.size() &&
                  text.size() - colon - 1 <= 5 &&
                  text.find_first_not_of("0123456789", colon + 1) == std::string::npos &&
                  std::stoul(text.substr(colon + 1)) <= 65535 &&
                  inet_pton(AF_INET, text.substr(0, colon).c_str(), &a) == 1;
  if (!ok) throw ConfigError(key + " = \"" + text + "\": must be \"IPv4:port\" (port 0..65535)");
  host = text.substr(0, colon);
  port = static_cast<int>(std::stoul(text.substr(colon + 1)));
}

namespace {

/// [hardware.sensors] / [hardware.commands]: one DAQ channel for every rig channel, nothing else.
std::vector<int> read_channel_map(TableReader& hw, const std::string& key,
                                  const std::vector<std::string>& rig_channels, toml::table& resolved) {
  const toml::table* t = hw.table(key);
  TableReader r(t, hw.key_path(key));
  std::vector<int> out;
  toml::table res;
  for (const std::string& ch : rig_channels) {
    if (!r.has(ch))
      r.fail(ch, "(absent)",
             "the channel map must give a DAQ channel for every " +
                 std::string(key == "sensors" ? "sensor" : "command") + " channel of the rig");
    const auto c = static_cast<int>(r.integer(ch, std::nullopt, in_range(0, 4095)));
    for (std::size_t i = 0; i < out.size(); ++i)
      if (out[i] == c) r.fail(ch, std::to_string(c), "DAQ channel already mapped to " + rig_channels[i]);
    out.push_back(c);
    res.insert_or_assign(ch, c);
  }
  r.finish();
  resolved.insert_or_assign(key, std::move(res));
  return out;
}

}  // namespace

toml::table read_hardware(const toml::table* hardware, Experiment& e) {
  TableReader r(hardware, "hardware");
  HardwareSettings& h = e.hardware;
  const double ts = e.sample_time_s;
  h.kind = r.string("kind", "simulated", {"simulated", "udp_io", "comedi"});
  toml::table resolved;
  if (h.kind == "udp_io") {
    UdpIoSettings& u = h.udp;
    parse_host_port("hardware.board", r.string("board", "127.0.0.1:47100"), u.board_host, u.board_port);
    if (u.board_port == 0) r.fail("board", "\"" + u.board_host + ":0\"", "the board's port must not be 0");
    parse_host_port("hardware.local", r.string("local", "0.0.0.0:0"), u.local_host, u.local_port);
    u.receive_timeout_s =
        r.number("receive_timeout_s", 0.5 * ts, in_range(0.0, ts, true, false, "one sample of the rig"));
    u.connect_timeout_s = r.number("connect_timeout_s", 5.0, in_range(0.0, 600.0, true));
    u.fault_after_bad_frames =
        static_cast<int>(r.integer("fault_after_bad_frames", 20, in_range(1, 1000000)));
    u.land_after_bad_fraction = r.number("land_after_bad_fraction", 0.1, in_range(0.0, 1.0, true, false));
    u.land_window_s = r.number("land_window_s", 0.1,
                               in_range(ts, kMaxLandWindowSamples * ts, false, false, "one sample .. 65536 samples"));
    h.exchange_steps = static_cast<int>(std::ceil(u.receive_timeout_s / ts - 1e-9));
    TableReader s(r.table("io_sim"), "hardware.io_sim");
    IoSimSettings& io = h.io_sim;
    io.start = s.boolean("start", true);
    parse_host_port("hardware.io_sim.listen",
                    s.string("listen", u.board_host + ":" + std::to_string(u.board_port)), io.listen_host,
                    io.listen_port);
    io.watchdog_s = s.number("watchdog_s", 0.05, in_range(ts, 60.0, false, false, "one sample .. 60 s"));
    const config::NumberCheck fraction = in_range(0.0, 1.0);
    io.lost_fraction = s.number("lost_fraction", 0.0, fraction);
    io.late_fraction = s.number("late_fraction", 0.0, fraction);
    io.late_s = s.number("late_s", 2.0 * ts, in_range(0.0, 1.0, true));
    io.duplicated_fraction = s.number("duplicated_fraction", 0.0, fraction);
    io.corrupted_fraction = s.number("corrupted_fraction", 0.0, fraction);
    io.seed = static_cast<std::uint64_t>(s.integer("seed", 1, in_range(0, 9.0e15)));
    io.silent_after_s =
        s.number("silent_after_s", 0.0, in_range(0.0, e.duration_s, false, false, "duration_s"));
    io.faults_from_s = s.number("faults_from_s", 0.0, in_range(0.0, e.duration_s, false, false, "duration_s"));
    for (double c : s.number_array("cpus", std::vector<double>{}, in_range(0, 1023))) {
      if (c != std::floor(c)) s.fail("cpus", config::format_number(c), "must be CPU numbers (0..1023)");
      io.cpus.push_back(static_cast<int>(c));
    }
    io.priority = static_cast<int>(s.integer("priority", 0, in_range(0, 98)));
    if (io.lost_fraction + io.late_fraction + io.duplicated_fraction + io.corrupted_fraction > 1.0)
      s.fail("lost_fraction", config::format_number(io.lost_fraction),
             "lost + late + duplicated + corrupted fractions must add up to at most 1");
    s.finish();
    resolved.insert_or_assign("io_sim", s.resolved());
  } else if (h.kind == "comedi") {
    ComediSettings& c = h.comedi;
    c.device = r.string("device", "/dev/comedi0");
    const config::NumberCheck subdevice = in_range(0, 255);
    c.ai_subdevice = static_cast<int>(r.integer("analog_input_subdevice", std::nullopt, subdevice));
    c.ao_subdevice = static_cast<int>(r.integer("analog_output_subdevice", std::nullopt, subdevice));
    c.input_range_V = r.number("input_range_V", 10.0, in_range(0.0, 100.0, true));
    c.output_range_V = r.number("output_range_V", 10.0, in_range(0.0, 100.0, true));
    if (c.input_range_V < e.rig_info.sensor_limit_V)
      r.fail("input_range_V", config::format_number(c.input_range_V),
             "must cover the rig file's sensor range, " + config::format_number(e.rig_info.sensor_limit_V) +
                 " V");
    if (c.output_range_V < e.rig_info.command_limit_V)
      r.fail("output_range_V", config::format_number(c.output_range_V),
             "must cover the rig file's command range, " + config::format_number(e.rig_info.command_limit_V) +
                 " V");
    c.analog_reference =
        r.string("analog_reference", "ground", {"ground", "common", "differential", "other"});
    c.calibration = r.string("calibration", "auto", {"auto", "none"});
    c.digital_subdevice = static_cast<int>(r.integer("digital_subdevice", std::nullopt, subdevice));
    c.enable_channel =
        static_cast<int>(r.integer("amplifier_enable_channel", std::nullopt, in_range(0, 4095)));
    c.rotation = r.string("rotation", "none", {"none", "encoder", "once_per_rev"});
    if (c.rotation == "encoder") {
      c.counter_subdevice = static_cast<int>(r.integer("counter_subdevice", std::nullopt, subdevice));
      c.counter_channel = static_cast<int>(r.integer("counter_channel", 0, in_range(0, 4095)));
      c.counts_per_rev = r.integer("counts_per_rev", std::nullopt, in_range(1, 1e9));
    } else if (c.rotation == "once_per_rev") {
      c.pulse_subdevice = static_cast<int>(r.integer("pulse_subdevice", c.digital_subdevice, subdevice));
      c.pulse_channel = static_cast<int>(r.integer("pulse_channel", std::nullopt, in_range(0, 4095)));
      if (c.pulse_subdevice == c.digital_subdevice && c.pulse_channel == c.enable_channel)
        r.fail("pulse_channel", std::to_string(c.pulse_channel), "is the amplifier_enable_channel");
    } else if (e.rig == "rotor") {
      r.fail("rotation", "\"none\"",
             "the rotor's regulators need the speed and keyphasor: \"encoder\" or \"once_per_rev\"");
    }
    c.sensor_channels = read_channel_map(r, "sensors", e.rig_info.sensor_channels, resolved);
    c.command_channels = read_channel_map(r, "commands", e.rig_info.command_channels, resolved);
    if (c.sensor_channels.size() > kMaxChannels || c.command_channels.size() > kMaxChannels)
      r.fail("sensors", std::to_string(c.sensor_channels.size()), "more channels than the rig carries");
  }
  r.finish();
  toml::table out = r.resolved();
  for (auto&& [k, v] : resolved) out.insert_or_assign(k, v);
  return out;
}

}  // namespace amb::experiment
