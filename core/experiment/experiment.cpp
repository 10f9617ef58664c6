#include "core/experiment/experiment.hpp"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "core/config/limits.hpp"
#include "core/config/toml_reader.hpp"
#include "core/control/lqg_tuning.hpp"
#include "core/control/pid_controller.hpp"
#include "core/control/tpf_controller.hpp"
#include "core/experiment/safety_settings.hpp"
#include "core/link/lockstep_channel.hpp"
#include "core/rig/beam_rig.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/util/error.hpp"

// The controller headers above are read for their option structs' defaults only (the keys' defaults
// are the controllers' own); nothing of the controllers is linked into the loader.

namespace amb::experiment {

using config::TableReader;

std::filesystem::path repo_root() {
  // The binaries live in <build>/bin; the build folder is normally <repo>/build. Look upwards from
  // the executable and from the working directory for the folder that holds configs/dds/qos.xml.
  std::vector<std::filesystem::path> starts;
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n > 0)
    starts.emplace_back(std::filesystem::path(std::string(buf, static_cast<std::size_t>(n))).parent_path());
  starts.push_back(std::filesystem::current_path());
  if (const char* env = std::getenv("AMB_ROOT")) starts.insert(starts.begin(), env);
  for (auto p : starts) {
    for (int i = 0; i < 6 && !p.empty(); ++i) {
      if (std::filesystem::exists(p / "configs" / "dds" / "qos.xml")) return p;
      // A build folder outside the repository: CMake records the source folder in CMakeCache.txt.
      if (std::filesystem::exists(p / "CMakeCache.txt")) {
        std::ifstream cache(p / "CMakeCache.txt");
        std::string line;
        while (std::getline(cache, line)) {
          const std::string key = "amb_remote_SOURCE_DIR:STATIC=";
          if (line.rfind(key, 0) == 0) return line.substr(key.size());
        }
      }
      p = p.parent_path();
    }
  }
  return std::filesystem::current_path();
}

namespace {

std::filesystem::path resolve_path(const std::filesystem::path& base, const std::string& p) {
  std::filesystem::path q(p);
  if (q.is_relative()) q = base / q;
  return q.lexically_normal();
}

bool deterministic(const link::DirectionConfig& d) {
  return d.jitter.distribution == link::JitterDistribution::kNone &&
         d.profile.kind == link::ProfileKind::kConstant;
}

/// The whole-sample delays of the cable and the loop (lockstep pipelining needs the smallest one).
void derive_loop_steps(Experiment& e) {
  const link::LinkDirection up(e.link.uplink, "link.uplink"), dn(e.link.downlink, "link.downlink");
  e.uplink_steps = static_cast<int>(link::lockstep_delay(up.nominal_delay_s(), e.sample_time_s).steps);
  e.downlink_steps = static_cast<int>(link::lockstep_delay(dn.nominal_delay_s(), e.sample_time_s).steps);
  e.cable_loop_steps = e.uplink_steps + e.downlink_steps + 1;
  e.loop_steps = e.cable_loop_steps + e.jitter_budget_steps + e.hardware.exchange_steps;
  e.min_loop_steps = (deterministic(e.link.uplink) && deterministic(e.link.downlink)) ? e.loop_steps : 1;
}

}  // namespace

Experiment with_loop_delay(const Experiment& e, int loop_steps) {
  if (loop_steps < 1 || loop_steps > kMaxLoopSteps)
    throw ConfigError("loop delay = " + std::to_string(loop_steps) + " samples: must be in [1, " +
                      std::to_string(kMaxLoopSteps) + "]");
  Experiment s = e;
  const int cable = loop_steps - 1, up = (cable + 1) / 2, dn = cable - up;
  toml::table link{{"uplink", toml::table{{"delay_s", up * e.sample_time_s}}},
                   {"downlink", toml::table{{"delay_s", dn * e.sample_time_s}}}};
  s.link = link::parse_link_config(&link, e.sample_time_s, e.base_dir);
  derive_loop_steps(s);
  s.name = e.name + "_loop" + std::to_string(loop_steps);
  s.resolved.insert_or_assign("link", link::link_config_to_toml(s.link));
  s.resolved.insert_or_assign("name", s.name);
  return s;
}

namespace {
void merge_onto(toml::table& base, const toml::table& overlay) {
  for (const auto& [key, value] : overlay) {
    toml::table* sub = base[key].as_table();
    if (sub != nullptr && value.is_table()) {
      merge_onto(*sub, *value.as_table());
    } else {
      base.insert_or_assign(key, value);
    }
  }
}
}  // namespace

Experiment load_experiment(const std::filesystem::path& file,
                           const std::vector<std::filesystem::path>& overlays) {
  Experiment e;
  e.file = file;
  e.base_dir = std::filesystem::absolute(file).parent_path();
  toml::table root_table = config::parse_file(file.string());
  for (const auto& o : overlays) merge_onto(root_table, config::parse_file(o.string()));
  TableReader root(&root_table, "");
  e.name = root.string("name", std::nullopt);
  if (e.name.empty() || e.name.find('/') != std::string::npos)
    root.fail("name", '"' + e.name + '"', "must be a non-empty name without '/'");
  e.rig = root.string("rig", std::nullopt, {"beam", "rotor"});
  e.rig_file = resolve_path(e.base_dir, root.string("rig_file", "../rigs/" + e.rig + ".toml"));
  root.put_table("rig_file_resolved", toml::table{});  // placeholder, replaced below
  e.mode = root.string("mode", "lockstep", {"lockstep", "realtime"});
  e.duration_s =
      root.number("duration_s", std::nullopt, config::in_range(0.0, config::kMaxRunDuration_s, true));
  e.rig_id = static_cast<std::uint32_t>(root.integer("rig_id", 1, config::in_range(0, 4294967295.0)));

  if (!std::filesystem::exists(e.rig_file)) {
    root.fail("rig_file", '"' + e.rig_file.string() + '"', "file not found");
  }
  e.rig_table = config::parse_file(e.rig_file.string());

  // The plant: parse fully now so that errors surface before anything starts.
  if (const toml::table* p = root.table("plant")) e.plant_table = *p;
  if (e.rig == "beam") {
    const plant::BeamParameters beam =
        plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string());
    e.rig_info = plant::describe_beam(beam);
    e.sample_time_s = e.rig_info.sample_time_s;
    TableReader pr(&e.plant_table, "plant");
    (void)plant::parse_beam_scenario(pr, beam, e.base_dir.string());
    pr.finish();
    toml::table resolved_plant = pr.resolved();
    root.put_table("plant", std::move(resolved_plant));
  } else {
    const rotor::RotorRigConfig rig = rotor::parse_rotor_rig(e.rig_table);
    e.rig_info = plant::describe_rotor(rig);
    e.sample_time_s = e.rig_info.sample_time_s;
    (void)rotor::parse_rotor_scenario(&e.plant_table, rig, e.base_dir.string());
    // The rotor scenario reader checks every key; the table is recorded as given.
    root.put_table("plant", e.plant_table);
  }
  e.steps = static_cast<std::int64_t>(std::llround(e.duration_s / e.sample_time_s));
  if (e.steps < 1) root.fail("duration_s", config::format_number(e.duration_s), "shorter than one sample");

  {
    TableReader c(root.table("controller"), "controller");
    // Tuning numbers without a physical scale: positive and within kMaxWeightRatio of 1 in their units.
    const config::NumberCheck weight =
        config::in_range(1.0 / config::kMaxWeightRatio, config::kMaxWeightRatio);
    const config::NumberCheck weight_or_off = config::in_range(0.0, config::kMaxWeightRatio);
    // A noise covariance is at most the square of its channel's range: noise wider than the range is no
    // reading (sensor) or no command (process, disturbance) of this rig.
    const double sensor_range_V2 = e.rig_info.sensor_limit_V * e.rig_info.sensor_limit_V;
    const double command_range_V2 = e.rig_info.command_limit_V * e.rig_info.command_limit_V;
    const config::NumberCheck sensor_noise =
        config::in_range(1.0 / config::kMaxWeightRatio, sensor_range_V2, false, false,
                         "the square of the rig file's sensor range");
    const config::NumberCheck process_noise =
        config::in_range(1.0 / config::kMaxWeightRatio, command_range_V2, false, false,
                         "the square of the rig file's command range");
    const config::NumberCheck nyquist =
        config::in_range(0.0, 0.5 / e.sample_time_s, false, true, "the Nyquist frequency of the rig");
    // A notch at most a thousandth of its frequency wide (the designs use a Q of 3): as Q grows without
    // bound the notch's poles reach the unit circle.
    const config::NumberCheck quality = config::in_range(0.0, 1000.0, true);
    e.controller.kind = c.string("kind", "lqg", {"lqg", "statespace", "pid", "tpf", "hinf"});
    if (e.controller.kind == "hinf" && e.rig != "rotor")
      c.fail("kind", "\"hinf\"", "available for rig = \"rotor\" only");
    e.controller.design_loop_delay_steps =
        static_cast<int>(c.integer("design_loop_delay_steps", 0, config::in_range(0, kMaxLoopSteps)));
    if (e.controller.kind == "statespace") {
      e.controller.file = resolve_path(e.base_dir, c.string("file", std::nullopt)).string();
      if (!std::filesystem::exists(e.controller.file))
        c.fail("file", '"' + e.controller.file + '"', "file not found");
    }
    if (e.controller.kind == "pid") {
      const control::PidGains g = control::default_rotor_pid_gains();
      e.controller.kp = c.number("kp", g.kp, weight);
      e.controller.ki = c.number("ki", g.ki, weight_or_off);
      e.controller.kd = c.number("kd", g.kd, weight_or_off);
      e.controller.derivative_filter_s =
          c.number("derivative_filter_s", g.derivative_filter_s,
                   config::in_range(0.0, e.duration_s, true, false, "duration_s"));
      e.controller.lowpass_hz = c.number("lowpass_hz", g.lowpass_hz, nyquist);
      e.controller.notch_hz = c.number("notch_hz", g.notch_hz, nyquist);
      e.controller.notch_quality = c.number("notch_quality", g.notch_quality, quality);
    }
    // The reference is a position the rotor (beam) can reach: within the clearance (the rails).
    e.controller.reference_step =
        c.number("reference_step", 0.0,
                 config::in_range(-e.rig_info.clearance_m, e.rig_info.clearance_m, false, false,
                                  "the rig file's clearance, in " + e.rig_info.displacement_unit));
    e.controller.reference_step_time_s = c.number(
        "reference_step_time_s", 0.0, config::in_range(0.0, e.duration_s, false, false, "duration_s"));
    if (e.controller.kind == "lqg" && e.rig == "rotor") {
      // The rotor LQG baseline's weights (core/design/rotor_design.hpp); defaults are its tuned values.
      const control::RotorLqgTuning t;
      e.controller.lqg_output_weight = c.number("output_weight", t.output_weight, weight);
      e.controller.lqg_input_weight = c.number("input_weight", t.input_weight, weight);
      e.controller.lqg_integral_weight = c.number("integral_weight", t.integral_weight, weight_or_off);
      e.controller.process_noise = c.number("process_noise", t.process_noise, process_noise);
      e.controller.sensor_noise = c.number("sensor_noise", t.sensor_noise, sensor_noise);
    }
    if (e.controller.kind == "lqg" && e.rig == "beam" && !c.has("regulator")) {
      // The beam LQG's integrator and Kalman filter (core/control/lqg_tuning.hpp); with a regulator the
      // beam runs the regulator's own predictor feedback and observer, which these keys do not reach.
      const control::BeamLqgTuning t;
      e.controller.lqg_integral_weight = c.number("integral_weight", t.integral_weight, weight_or_off);
      e.controller.process_noise = c.number("process_noise", t.process_noise, process_noise);
      e.controller.sensor_noise = c.number("sensor_noise", t.sensor_noise, sensor_noise);
    }
    if (e.controller.kind == "tpf") {
      if (e.rig != "rotor") c.fail("kind", "\"tpf\"", "available for rig = \"rotor\" only");
      e.controller.tpf_file =
          resolve_path(
              e.base_dir,
              c.string("tpf_file", (repo_root() / "configs/controllers/rotor_tpf_axis.mat").string()))
              .string();
      if (!std::filesystem::exists(e.controller.tpf_file)) {
        c.fail("tpf_file", '"' + e.controller.tpf_file + '"', "file not found");
      }
      const control::TpfOptions t;
      e.controller.process_noise = c.number("process_noise", t.process_noise, process_noise);
      e.controller.sensor_noise = c.number("sensor_noise", t.sensor_noise, sensor_noise);
      e.controller.integral_gain = c.number("integral_gain", t.integral_gain, weight_or_off);
      e.controller.notch_hz = c.number("notch_hz", t.notch_hz, nyquist);
      e.controller.notch_quality = c.number("notch_quality", t.notch_quality, quality);
      e.controller.reduced_order_per_axis =
          static_cast<int>(c.integer("reduced_order_per_axis", 0, config::in_range(0, 10000)));
      e.controller.predictor = c.string("predictor", "truncated", {"truncated", "full"});
      e.controller.disturbance_noise =
          c.number("disturbance_noise", t.disturbance_noise,
                   config::in_range(0.0, command_range_V2, false, false,
                                    "the square of the rig file's command range"));
    }
    if (c.has("regulator")) {
      // The unbalance regulator (sections 4.2, 5.2 and 6): on the rotor over the TPF, on the beam with its
      // own predictor feedback in place of the LQG.
      const bool beam_lqg = e.rig == "beam" && e.controller.kind == "lqg";
      if (e.controller.kind != "tpf" && !beam_lqg) {
        c.fail("regulator", "{...}",
               "needs kind = \"tpf\" (rotor) or kind = \"lqg\" (beam), not \"" + e.controller.kind + "\"");
      }
      TableReader g(c.table("regulator"), "controller.regulator");
      auto& reg = e.controller.regulator;
      const decltype(e.controller.regulator) defaults;
      reg.enabled = true;
      reg.target = g.string("target", std::nullopt, {"displacement", "force", "voltage"});
      if (beam_lqg && reg.target != "displacement")
        g.fail("target", '"' + reg.target + '"', "the beam regulates its tilt angle: \"displacement\" only");
      reg.design_speed_rpm =
          g.number("design_speed_rpm", std::nullopt,
                   config::in_range(0.0, e.rig_info.max_speed_rad_s * 60.0 / (2.0 * std::numbers::pi), true,
                                    false, "the rig file's max_speed_rpm"));
      const config::NumberCheck within_run = config::in_range(0.0, e.duration_s, false, false, "duration_s");
      reg.on_at_s = g.number("on_at_s", defaults.on_at_s, within_run);
      reg.ramp_s = g.number("ramp_s", defaults.ramp_s, within_run);
      reg.exosystem_noise = g.number("exosystem_noise", defaults.exosystem_noise, weight);
      reg.method = g.string("method", defaults.method, {"constant", "dre", "frozen", "table"});
      const double max_rpm = e.rig_info.max_speed_rad_s * 60.0 / (2.0 * std::numbers::pi);
      const config::NumberCheck rig_speed =
          config::in_range(0.0, max_rpm, true, false, "the rig file's max_speed_rpm");
      reg.min_speed_rpm = g.number("min_speed_rpm", reg.design_speed_rpm / 4.0, rig_speed);
      reg.max_speed_rpm = g.number("max_speed_rpm", max_rpm, rig_speed);
      if (reg.max_speed_rpm < reg.min_speed_rpm) {
        g.fail("max_speed_rpm", config::format_number(reg.max_speed_rpm),
               "must be >= min_speed_rpm = " + config::format_number(reg.min_speed_rpm));
      }
      reg.table_step_rpm = g.number("table_step_rpm", defaults.table_step_rpm, rig_speed);
      reg.min_decay_rad_s = g.number("min_decay_rad_s", defaults.min_decay_rad_s,
                                     config::in_range(0.0, 1e5, true, false, "1e5 rad/s"));
      reg.anti_stable = g.string("anti_stable", defaults.anti_stable, {"stabilized", "bounded"});
      if (reg.anti_stable == "bounded" && reg.method == "constant")
        g.fail("anti_stable", "\"bounded\"", "applies to method = \"dre\", \"frozen\" or \"table\"");
      reg.feedback = g.string("feedback", defaults.feedback, {"output", "state"});
      if (reg.feedback == "state" && (reg.method == "constant" || e.rig != "rotor"))
        g.fail("feedback", "\"state\"",
               "applies to the rotor with method = \"dre\", \"frozen\" or \"table\"");
      g.finish();
      c.put_table("regulator", g.resolved());
    }
    c.finish();
    root.put_table("controller", c.resolved());
  }

  e.link = link::parse_link_config(root.table("link"), e.sample_time_s, e.base_dir);
  root.put_table("link", link::link_config_to_toml(e.link));
  {
    TableReader r(root.table("realtime"), "realtime");
    // Default: 2 ms of samples in realtime (what a loaded 2-core host needs at p99.9 with default
    // scheduling; the report of every realtime run says what this host needed), none in lockstep.
    const std::int64_t fallback =
        e.mode == "realtime"
            ? static_cast<std::int64_t>(std::ceil(kDefaultJitterBudget_s / e.sample_time_s - 1e-9))
            : 0;
    e.jitter_budget_steps = static_cast<int>(
        r.integer("jitter_budget_steps", fallback, config::in_range(0, kMaxPlayoutSteps - 1)));
    if (e.jitter_budget_steps > 0 && e.mode != "realtime")
      r.fail("jitter_budget_steps", std::to_string(e.jitter_budget_steps),
             "applies to mode = \"realtime\" only (lockstep applies every command at its step already)");
    // Packetized predictive control: every command carries the controller's forecast of its next
    // commands, which the rig plays when the commands after it do not come.
    const std::int64_t channels = std::max<std::int64_t>(
        1, static_cast<std::int64_t>(e.rig_info.command_channels.size()));
    const std::int64_t most = static_cast<std::int64_t>(kMaxForecastValues) / channels;
    e.forecast_steps = static_cast<int>(r.integer(
        "forecast_steps", 0, config::in_range(0, most)));
    e.forecast = r.string("forecast", "model", {"model", "periodic"});
    if (e.forecast_steps > 0) {
      const auto& c = e.controller;
      if (e.mode != "realtime")
        r.fail("forecast_steps", std::to_string(e.forecast_steps),
               "applies to mode = \"realtime\" only (lockstep resolves one command for every step)");
      if (e.forecast == "model" && (c.kind != "tpf" || c.regulator.enabled || c.reduced_order_per_axis > 0))
        r.fail("forecast_steps", std::to_string(e.forecast_steps),
               "with forecast = \"model\" needs a controller that forecasts its commands: controller.kind = "
               "\"tpf\" without [controller.regulator] and without reduced_order_per_axis (here kind = \"" +
                   c.kind + "\"); forecast = \"periodic\" works with any");
      if (e.forecast == "periodic" && e.rig != "rotor")
        r.fail("forecast", "\"periodic\"", "repeats the revolution before: for rig = \"rotor\" only");
    }
    r.finish();
    root.put_table("realtime", r.resolved());
  }
  root.put_table("hardware", read_hardware(root.table("hardware"), e));
  if (e.mode != "realtime") e.hardware.exchange_steps = 0;  // lockstep: the exchange ends before the step
  derive_loop_steps(e);
  if (e.loop_steps > kMaxLoopSteps)
    throw ConfigError("loop delay = " + std::to_string(e.loop_steps) + " samples (link.uplink " +
                      std::to_string(e.uplink_steps) + " + link.downlink " +
                      std::to_string(e.downlink_steps) + " + 1): must be at most " +
                      std::to_string(kMaxLoopSteps) + ", the longest loop a controller is designed for");
  read_safety(root.table("safety"), e);
  root.put_table("safety", safety_to_toml(e.safety));
  read_landing(root.table("landing"), e);
  root.put_table("landing", landing_to_toml(e.landing));
  if (toml::table f = read_fault(root.table("fault"), e); !f.empty()) root.put_table("fault", std::move(f));
  if (e.mode == "realtime" && e.loop_steps > kMaxPlayoutSteps)
    throw ConfigError("loop delay = " + std::to_string(e.loop_steps) + " samples (cable " +
                      std::to_string(e.uplink_steps) + " + " + std::to_string(e.downlink_steps) +
                      " + 1, realtime.jitter_budget_steps = " + std::to_string(e.jitter_budget_steps) +
                      "): must be at most " + std::to_string(kMaxPlayoutSteps) +
                      ", the rig's playout buffer");

  {
    TableReader d(root.table("dds"), "dds");
    e.dds.shore_domain = static_cast<int>(d.integer("shore_domain", 10, config::in_range(0, 232)));
    e.dds.subsea_domain = static_cast<int>(d.integer("subsea_domain", 11, config::in_range(0, 232)));
    if (e.dds.shore_domain == e.dds.subsea_domain) {
      d.fail("subsea_domain", std::to_string(e.dds.subsea_domain), "must differ from dds.shore_domain");
    }
    const std::string qos = d.string("qos_file", "");
    e.dds.qos_file = qos.empty() ? (repo_root() / "configs" / "dds" / "qos.xml").string()
                                 : resolve_path(e.base_dir, qos).string();
    if (!std::filesystem::exists(e.dds.qos_file))
      d.fail("qos_file", '"' + e.dds.qos_file + '"', "file not found");
    e.dds.partition = d.string("partition", "");
    e.dds.initial_peers = d.string_array("initial_peers", std::vector<std::string>{});
    e.dds.discovery_server = d.string("discovery_server", "");
    if (const std::string& ds = e.dds.discovery_server; !ds.empty()) {
      const auto colon = ds.rfind(':');
      if (colon == std::string::npos || colon == 0 || colon + 1 == ds.size() || ds.size() - colon - 1 > 5 ||
          ds.find_first_not_of("0123456789", colon + 1) != std::string::npos ||
          ds.find_first_not_of("0123456789.", 0) < colon || std::stoul(ds.substr(colon + 1)) > 65535) {
        d.fail("discovery_server", '"' + ds + '"', "must be \"IPv4:port\" of a Fast DDS discovery server");
      }
    }
    if (const std::string sec = d.string("security_dir", ""); !sec.empty()) {
      e.dds.security_dir = resolve_path(e.base_dir, sec).string();
      if (!std::filesystem::is_directory(e.dds.security_dir))
        d.fail("security_dir", '"' + e.dds.security_dir + '"',
               "not a directory (make it with `./amb pki DIR`)");
      // Fast DDS enabled secure communication through a discovery server in 2.10 (its versions.md).
      if (!e.dds.discovery_server.empty())
        d.fail("security_dir", '"' + e.dds.security_dir + '"',
               "cannot be used with dds.discovery_server (Fast DDS secures discovery through a server from "
               "2.10 on; Debian 12 has Fast DDS 2.9); use dds.initial_peers");
    }
    d.finish();
    toml::table dds_resolved = d.resolved();
    // The absolute paths: config.resolved.toml is read again from the run folder.
    dds_resolved.insert_or_assign("qos_file", e.dds.qos_file);
    if (!e.dds.security_dir.empty()) dds_resolved.insert_or_assign("security_dir", e.dds.security_dir);
    root.put_table("dds", std::move(dds_resolved));
  }
  const std::vector<const toml::table*> window_tables = root.table_array("windows");
  for (std::size_t i = 0; i < window_tables.size(); ++i) {
    TableReader wr(window_tables[i], "windows[" + std::to_string(i) + "]");
    PhaseWindow pw;
    pw.label = wr.string("label", std::nullopt);
    pw.t0_s = wr.number("t0_s", std::nullopt, config::in_range(0.0, e.duration_s, false, true, "duration_s"));
    pw.t1_s = wr.number("t1_s", std::nullopt, config::positive());
    pw.judged = wr.boolean("judged", true);
    if (pw.t1_s <= pw.t0_s) wr.fail("t1_s", config::format_number(pw.t1_s), "must be > t0_s");
    if (pw.t1_s > e.duration_s + 1e-12) {
      wr.fail("t1_s", config::format_number(pw.t1_s),
              "beyond duration_s = " + config::format_number(e.duration_s));
    }
    wr.finish();
    e.windows.push_back(pw);
  }
  if (e.windows.empty()) e.windows.push_back({"run", 0.0, e.duration_s});
  {
    toml::array wa;
    for (const auto& w : e.windows)
      wa.push_back(toml::table{{"label", w.label}, {"t0_s", w.t0_s}, {"t1_s", w.t1_s}, {"judged", w.judged}});
    root.put_table("__windows", {});
    e.resolved.insert_or_assign("windows", std::move(wa));
  }
  {
    TableReader m(root.table("monitor"), "monitor");
    e.status_period_s =
        m.number("status_period_s", 1.0, config::in_range(0.0, config::kMaxRunDuration_s, true));
    m.finish();
    root.put_table("monitor", m.resolved());
  }
  {
    TableReader run(root.table("run"), "run");
    TableReader pl(run.table("placement"), "run.placement");
    toml::table placement_resolved;
    for (const char* process : {"rig", "shore", "link", "monitor"}) {
      const toml::table* t = pl.table(process);
      if (t == nullptr) continue;
      TableReader p(t, std::string("run.placement.") + process);
      Placement pc;
      for (double c : p.number_array("cpus", std::vector<double>{}, config::in_range(0, 1023))) {
        if (c != std::floor(c)) p.fail("cpus", config::format_number(c), "must be CPU numbers (0..1023)");
        pc.cpus.push_back(static_cast<int>(c));
      }
      pc.policy = p.string("policy", "other", {"other", "fifo", "rr"});
      const bool rt = pc.policy != "other";
      pc.priority = static_cast<int>(p.integer("priority", rt ? 40 : 0, config::in_range(0, 98)));
      pc.dds_priority =
          static_cast<int>(p.integer("dds_priority", rt ? pc.priority - 5 : 0, config::in_range(0, 98)));
      if (rt && (pc.priority < 1 || pc.dds_priority < 1))
        p.fail("priority",
               std::to_string(pc.priority) + " (dds_priority " + std::to_string(pc.dds_priority) + ")",
               "policy = \"" + pc.policy + "\" needs priorities in 1..98");
      if (!rt && (pc.priority != 0 || pc.dds_priority != 0))
        p.fail("priority", std::to_string(pc.priority), "policy = \"other\" takes no priority");
      if (p.has("idle_latency_us"))
        pc.idle_latency_us =
            static_cast<int>(p.integer("idle_latency_us", std::nullopt, config::in_range(0, 1'000'000)));
      p.finish();
      placement_resolved.insert_or_assign(process, p.resolved());
      e.run.placement[process] = pc;
    }
    pl.finish();
    e.run.restart = run.string_array("restart", std::vector<std::string>{});
    toml::array restart_resolved;
    for (const std::string& r : e.run.restart) {
      if (r != "shore" && r != "link" && r != "monitor")
        run.fail("restart", '"' + r + '"',
                 "amb-run restarts \"shore\", \"link\" and \"monitor\" only (the rig holds the plant)");
      if (e.mode != "realtime")
        run.fail("restart", '"' + r + '"',
                 "applies to mode = \"realtime\" only (in lockstep time stops with the process)");
      restart_resolved.push_back(r);
    }
    e.run.host_check_s = run.number("host_check_s", 0.0, config::in_range(0.0, 600.0));
    if (e.run.host_check_s > 0.0 && e.mode != "realtime")
      run.fail("host_check_s", config::format_number(e.run.host_check_s),
               "applies to mode = \"realtime\" only (lockstep does not depend on the host's timing)");
    if (e.run.host_check_s > 0.0 && e.run.host_check_s < 0.1)
      run.fail("host_check_s", config::format_number(e.run.host_check_s),
               "must be 0 (off) or at least 0.1 s");
    run.finish();
    toml::table run_resolved;
    if (!placement_resolved.empty()) run_resolved.insert_or_assign("placement", placement_resolved);
    if (!restart_resolved.empty()) run_resolved.insert_or_assign("restart", restart_resolved);
    if (e.run.host_check_s > 0.0) run_resolved.insert_or_assign("host_check_s", e.run.host_check_s);
    if (!run_resolved.empty()) root.put_table("run", std::move(run_resolved));
  }
  root.finish();
  toml::table resolved = root.resolved();
  resolved.erase("rig_file_resolved");
  resolved.erase("__windows");
  resolved.insert_or_assign("rig_file", e.rig_file.string());
  resolved.insert_or_assign("windows", *e.resolved.get_as<toml::array>("windows"));
  e.resolved = std::move(resolved);
  return e;
}

void refuse_state_feedback(const Experiment& e, const std::string& process) {
  if (e.controller.regulator.enabled && e.controller.regulator.feedback == "state") {
    throw ConfigError(e.file.string() +
                      ": controller.regulator.feedback = \"state\": feeds the controller the "
                      "plant's truth, which only amb-sim has; " +
                      process + " runs output feedback (feedback = \"output\")");
  }
}

std::string resolved_toml(const Experiment& e) {
  std::ostringstream s;
  s << "# Resolved experiment: every default filled in. Rig file: " << e.rig_file.string() << "\n";
  s << "# loop delay: " << e.uplink_steps << " + " << e.downlink_steps << " + 1 = " << e.loop_steps
    << " samples\n";
  {
    const link::LinkDirection up(e.link.uplink, "link.uplink"), dn(e.link.downlink, "link.downlink");
    const auto u = link::lockstep_delay(up.nominal_delay_s(), e.sample_time_s);
    const auto d = link::lockstep_delay(dn.nominal_delay_s(), e.sample_time_s);
    s << "# lockstep rounding: uplink " << config::format_number(up.nominal_delay_s()) << " s -> " << u.steps
      << " samples (remainder " << config::format_number(u.remainder_s) << " s), downlink "
      << config::format_number(dn.nominal_delay_s()) << " s -> " << d.steps << " samples (remainder "
      << config::format_number(d.remainder_s) << " s)\n";
  }
  s << e.resolved << "\n";
  return s.str();
}

}  // namespace amb::experiment
