#include "core/sim/experiment.hpp"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/design/axis_controller.hpp"
#include "core/design/beam_design.hpp"
#include "core/control/observer_feedback.hpp"
#include "core/control/pid_controller.hpp"
#include "core/design/rotor_design.hpp"
#include "core/design/rotor_hinf.hpp"
#include "core/control/state_space_controller.hpp"
#include "core/control/tpf_controller.hpp"
#include "core/link/lockstep_channel.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/model_reduction.hpp"
#include "core/plant/beam_backend.hpp"
#include "core/rotor/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/rotor/rotor_plant.hpp"

namespace amb::sim {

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
  e.loop_steps = e.uplink_steps + e.downlink_steps + 1;
  e.min_loop_steps = (deterministic(e.link.uplink) && deterministic(e.link.downlink)) ? e.loop_steps : 1;
}

}  // namespace

Experiment with_loop_delay(const Experiment& e, int loop_steps) {
  if (loop_steps < 1)
    throw ConfigError("loop delay = " + std::to_string(loop_steps) + " samples: must be >= 1");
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

Experiment load_experiment(const std::filesystem::path& file) {
  Experiment e;
  e.file = file;
  e.base_dir = std::filesystem::absolute(file).parent_path();
  const toml::table root_table = config::parse_file(file.string());
  TableReader root(&root_table, "");
  e.name = root.string("name", std::nullopt);
  if (e.name.empty() || e.name.find('/') != std::string::npos)
    root.fail("name", '"' + e.name + '"', "must be a non-empty name without '/'");
  e.rig = root.string("rig", std::nullopt, {"beam", "rotor"});
  e.rig_file = resolve_path(e.base_dir, root.string("rig_file", "../rigs/" + e.rig + ".toml"));
  root.put_table("rig_file_resolved", toml::table{});  // placeholder, replaced below
  e.mode = root.string("mode", "lockstep", {"lockstep", "realtime"});
  e.duration_s = root.number("duration_s", std::nullopt, config::positive());
  e.rig_id = static_cast<std::uint32_t>(root.integer("rig_id", 1, config::in_range(0, 4294967295.0)));

  if (!std::filesystem::exists(e.rig_file)) {
    root.fail("rig_file", '"' + e.rig_file.string() + '"', "file not found");
  }
  e.rig_table = config::parse_file(e.rig_file.string());

  // The plant: parse fully now so that errors surface before anything starts.
  if (const toml::table* p = root.table("plant")) e.plant_table = *p;
  if (e.rig == "beam") {
    const auto params = plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string());
    e.sample_time_s = 1.0 / params.sample_rate_hz;
    TableReader pr(&e.plant_table, "plant");
    (void)plant::parse_beam_scenario(pr, e.base_dir.string());
    pr.finish();
    toml::table resolved_plant = pr.resolved();
    root.put_table("plant", std::move(resolved_plant));
  } else {
    const auto rig = rotor::parse_rotor_rig(e.rig_table);
    e.sample_time_s = 1.0 / rig.sample_rate_hz;
    (void)rotor::parse_rotor_scenario(&e.plant_table, e.base_dir.string());
    // The rotor scenario reader checks every key; the table is recorded as given.
    root.put_table("plant", e.plant_table);
  }
  e.steps = static_cast<std::int64_t>(std::llround(e.duration_s / e.sample_time_s));
  if (e.steps < 1) root.fail("duration_s", config::format_number(e.duration_s), "shorter than one sample");

  {
    TableReader c(root.table("controller"), "controller");
    e.controller.kind = c.string("kind", "lqg", {"lqg", "statespace", "pid", "tpf", "hinf"});
    if (e.controller.kind == "hinf" && e.rig != "rotor")
      c.fail("kind", "\"hinf\"", "available for rig = \"rotor\" only");
    e.controller.design_loop_delay_steps =
        static_cast<int>(c.integer("design_loop_delay_steps", 0, config::in_range(0, 1000)));
    if (e.controller.kind == "statespace") {
      e.controller.file = resolve_path(e.base_dir, c.string("file", std::nullopt)).string();
      if (!std::filesystem::exists(e.controller.file))
        c.fail("file", '"' + e.controller.file + '"', "file not found");
    }
    if (e.controller.kind == "pid") {
      const control::PidGains g = control::default_rotor_pid_gains();
      e.controller.kp = c.number("kp", g.kp, config::positive());
      e.controller.ki = c.number("ki", g.ki, config::non_negative());
      e.controller.kd = c.number("kd", g.kd, config::non_negative());
      e.controller.derivative_filter_s =
          c.number("derivative_filter_s", g.derivative_filter_s, config::positive());
      e.controller.lowpass_hz =
          c.number("lowpass_hz", g.lowpass_hz, config::in_range(0.0, 0.5 / e.sample_time_s, false, true));
      e.controller.notch_hz =
          c.number("notch_hz", g.notch_hz, config::in_range(0.0, 0.5 / e.sample_time_s, false, true));
      e.controller.notch_quality = c.number("notch_quality", g.notch_quality, config::positive());
    }
    e.controller.reference_step = c.number("reference_step", 0.0, config::in_range(-1.0, 1.0));
    e.controller.reference_step_time_s = c.number("reference_step_time_s", 0.0, config::non_negative());
    if (e.controller.kind == "lqg" && e.rig == "rotor") {
      // The rotor LQG baseline's weights (core/control/rotor_design.hpp); defaults are its tuned values.
      const control::RotorLqgTuning t;
      e.controller.lqg_output_weight = c.number("output_weight", t.output_weight, config::positive());
      e.controller.lqg_input_weight = c.number("input_weight", t.input_weight, config::positive());
      e.controller.lqg_integral_weight =
          c.number("integral_weight", t.integral_weight, config::non_negative());
      e.controller.process_noise = c.number("process_noise", t.process_noise, config::positive());
      e.controller.sensor_noise = c.number("sensor_noise", t.sensor_noise, config::positive());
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
      e.controller.process_noise = c.number("process_noise", t.process_noise, config::positive());
      e.controller.sensor_noise = c.number("sensor_noise", t.sensor_noise, config::positive());
      e.controller.integral_gain = c.number("integral_gain", t.integral_gain, config::non_negative());
      e.controller.notch_hz =
          c.number("notch_hz", t.notch_hz, config::in_range(0.0, 0.5 / e.sample_time_s, false, true));
      e.controller.notch_quality = c.number("notch_quality", t.notch_quality, config::positive());
      e.controller.reduced_order_per_axis =
          static_cast<int>(c.integer("reduced_order_per_axis", 0, config::in_range(0, 10000)));
      e.controller.predictor = c.string("predictor", "truncated", {"truncated", "full"});
      e.controller.disturbance_noise =
          c.number("disturbance_noise", t.disturbance_noise, config::non_negative());
    }
    c.finish();
    root.put_table("controller", c.resolved());
  }

  e.link = link::parse_link_config(root.table("link"), e.sample_time_s, e.base_dir);
  root.put_table("link", link::link_config_to_toml(e.link));
  derive_loop_steps(e);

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
    d.finish();
    toml::table dds_resolved = d.resolved();
    // The absolute path: config.resolved.toml is read again from the run folder.
    dds_resolved.insert_or_assign("qos_file", e.dds.qos_file);
    root.put_table("dds", std::move(dds_resolved));
  }
  for (const toml::table* w : root.table_array("windows")) {
    TableReader wr(w, "windows");
    monitor::PhaseWindow pw;
    pw.label = wr.string("label", std::nullopt);
    pw.t0_s = wr.number("t0_s", std::nullopt, config::non_negative());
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
    e.status_period_s = m.number("status_period_s", 1.0, config::positive());
    m.finish();
    root.put_table("monitor", m.resolved());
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

std::unique_ptr<plant::PlantBackend> make_plant(const Experiment& e) {
  std::unique_ptr<plant::PlantBackend> p;
  if (e.rig == "beam") {
    auto params = plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string());
    TableReader pr(&e.plant_table, "plant");
    auto scenario = plant::parse_beam_scenario(pr, e.base_dir.string());
    pr.finish();
    p = std::make_unique<plant::BeamBackend>(params, std::move(scenario));
  } else {
    const auto rig = rotor::parse_rotor_rig(e.rig_table);
    p = rotor::make_rotor_backend(rig, rotor::parse_rotor_scenario(&e.plant_table, e.base_dir.string()));
  }
  p->configure();
  return p;
}

std::unique_ptr<control::Controller> make_controller(const Experiment& e, const plant::PlantInfo& info) {
  const int design_delay =
      e.controller.design_loop_delay_steps > 0 ? e.controller.design_loop_delay_steps : e.loop_steps;
  std::unique_ptr<control::Controller> c;
  if (e.controller.kind == "statespace") {
    auto model = numerics::load_state_space(e.controller.file);
    if (std::abs(model.Ts - e.sample_time_s) > 1e-9 * e.sample_time_s) {
      throw ConfigError(e.controller.file + ": Ts = " + config::format_number(model.Ts) +
                        " does not match the rig's sample time " + config::format_number(e.sample_time_s));
    }
    control::StateSpaceControllerOptions o;
    o.name = "statespace";
    o.loop_delay_steps = design_delay;
    o.command_limit_V = info.command_limit_V;
    c = std::make_unique<control::StateSpaceController>(std::move(model), o);
  } else if (e.controller.kind == "pid") {
    control::PidGains g;
    g.kp = e.controller.kp;
    g.ki = e.controller.ki;
    g.kd = e.controller.kd;
    g.derivative_filter_s = e.controller.derivative_filter_s;
    g.lowpass_hz = e.controller.lowpass_hz;
    g.notch_hz = e.controller.notch_hz;
    g.notch_quality = e.controller.notch_quality;
    control::PidControllerOptions o;
    o.channels = static_cast<int>(info.sensor_channels.size());
    o.sample_time_s = e.sample_time_s;
    o.loop_delay_steps = design_delay;
    o.command_limit_V = info.command_limit_V;
    c = std::make_unique<control::PidController>(g, o);
  } else if (e.controller.kind == "tpf") {
    const auto rig = rotor::parse_rotor_rig(e.rig_table);
    const auto models = rotor::build_rotor_models(rig);
    const numerics::StateSpace axis = rotor::axis_design_model(models);
    const control::TpfGain gain = control::load_tpf_gain(e.controller.tpf_file);
    // The gain belongs to a model; a rig file changed since the design would make it meaningless.
    if (gain.A.rows() != axis.A.rows() || gain.B.cols() != axis.B.cols() ||
        (gain.A - axis.A).norm() > 1e-6 * axis.A.norm() || (gain.B - axis.B).norm() > 1e-6 * axis.B.norm()) {
      throw ConfigError("controller.tpf_file = \"" + e.controller.tpf_file +
                        "\": designed for another model than this rig's axis design model; rerun `amb-design "
                        "model` and `amb-design tpf --model axis_design.mat`");
    }
    control::TpfOptions o;
    o.loop_delay_steps = design_delay;
    o.sample_time_s = e.sample_time_s;
    o.process_noise = e.controller.process_noise;
    o.sensor_noise = e.controller.sensor_noise;
    o.integral_gain = e.controller.integral_gain;
    o.notch_hz = e.controller.notch_hz;
    o.notch_quality = e.controller.notch_quality;
    o.predictor = control::parse_tpf_predictor(e.controller.predictor);
    o.disturbance_noise = e.controller.disturbance_noise;
    std::vector<std::vector<int>> axes;
    for (const auto& a : rotor::kAxisChannels) axes.push_back({a[0], a[1]});
    control::TpfAxisDesign design = control::design_tpf_axis(axis, gain.K, o);
    if (e.controller.reduced_order_per_axis > 0) {
      // The optional Hankel reduction of section 5.1.4: the axis controller as one LTI system, its
      // unstable part (the integrators) kept, the rest reduced by singular-perturbation balancing.
      const numerics::StateSpace full_axis = control::to_state_space(design);
      if (e.controller.reduced_order_per_axis >= full_axis.states()) {
        throw ConfigError(
            "controller.reduced_order_per_axis = " + std::to_string(e.controller.reduced_order_per_axis) +
            ": the axis controller has only " + std::to_string(full_axis.states()) + " states");
      }
      control::StateSpaceControllerOptions so;
      so.name = "tpf_reduced";
      so.loop_delay_steps = design_delay;
      so.command_limit_V = info.command_limit_V;
      c = std::make_unique<control::StateSpaceController>(
          control::replicate_axes(
              numerics::balanced_reduction_unstable(full_axis, e.controller.reduced_order_per_axis)),
          so);
    } else {
      c = std::make_unique<control::TpfController>(std::move(design), std::move(axes),
                                                   static_cast<int>(info.sensor_channels.size()),
                                                   info.command_limit_V, 10.0);
    }
  } else if (e.controller.kind == "hinf") {
    // The delay-unaware H-infinity baseline (core/control/rotor_hinf.hpp): designed for the computation
    // sample only, whatever the cable.
    control::RotorHinfDesign d =
        control::design_rotor_hinf(rotor::build_rotor_models(rotor::parse_rotor_rig(e.rig_table)));
    control::StateSpaceControllerOptions o;
    o.name = "hinf";
    o.loop_delay_steps = 1;
    o.command_limit_V = info.command_limit_V;
    c = std::make_unique<control::StateSpaceController>(std::move(d.controller), o);
  } else if (e.rig == "beam") {
    const auto params = plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string());
    auto design = control::design_beam_lqg(params, design_delay, control::default_beam_weights());
    c = std::make_unique<control::ObserverFeedbackController>(std::move(design), "lqg", info.command_limit_V,
                                                              10.0);
  } else {
    const auto rig = rotor::parse_rotor_rig(e.rig_table);
    control::RotorLqgTuning t;
    t.output_weight = e.controller.lqg_output_weight;
    t.input_weight = e.controller.lqg_input_weight;
    t.integral_weight = e.controller.lqg_integral_weight;
    t.process_noise = e.controller.process_noise;
    t.sensor_noise = e.controller.sensor_noise;
    auto design = control::design_rotor_lqg(rig, design_delay, t);
    c = std::make_unique<control::ObserverFeedbackController>(std::move(design), "lqg", info.command_limit_V,
                                                              10.0);
  }
  if (c->input_size() != static_cast<int>(info.sensor_channels.size()) ||
      c->output_size() != static_cast<int>(info.command_channels.size())) {
    throw ConfigError("controller: has " + std::to_string(c->input_size()) + " inputs and " +
                      std::to_string(c->output_size()) + " outputs; the " + e.rig + " rig has " +
                      std::to_string(info.sensor_channels.size()) + " sensors and " +
                      std::to_string(info.command_channels.size()) + " commands");
  }
  c->configure();
  return c;
}

monitor::LogMetadata log_metadata(const Experiment& e, const plant::PlantInfo& info) {
  monitor::LogMetadata m;
  m.name = e.name;
  m.rig = e.rig;
  m.mode = e.mode;
  m.sample_rate_hz = 1.0 / e.sample_time_s;
  m.duration_s = e.duration_s;
  m.configured_delay_s = e.loop_steps * e.sample_time_s;
  m.loop_steps = e.loop_steps;
  m.expected_steps = static_cast<std::uint64_t>(e.steps);
  m.channel_names = info.sensor_channels;
  m.clearance_m = info.clearance_m;
  m.displacement_unit = info.displacement_unit;
  m.windows = e.windows;
  m.config_toml = resolved_toml(e);
  return m;
}

}  // namespace amb::sim
