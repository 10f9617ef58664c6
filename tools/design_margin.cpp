#include "tools/design_margin.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "core/config/toml_reader.hpp"
#include "core/control/tpf_controller.hpp"
#include "core/design/beam_design.hpp"
#include "core/design/delay_margin.hpp"
#include "core/design/rig_plant.hpp"
#include "core/monitor/standards.hpp"
#include "core/numerics/discretize.hpp"
#include "core/plant/beam_model.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/experiment/experiment.hpp"
#include "core/design/controller_factory.hpp"
#include "core/util/error.hpp"

namespace amb::tools {
namespace {

using config::format_number;
using nlohmann::json;

[[noreturn]] void bad_option(const std::string& option, const std::string& value, const std::string& why) {
  throw ConfigError(option + " = " + value + ": " + why);
}

/// --json FILE, when given: the whole report.
void write_json(const MarginOptions& o, const nlohmann::json& j) {
  if (o.json.empty()) return;
  std::ofstream f(o.json);
  if (!f) bad_option("--json", '"' + o.json + '"', "cannot write the file");
  f << j.dump(2) << "\n";
  spdlog::info("margin: wrote {}", o.json);
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

const char* zone_of(double peak) {
  return std::isfinite(peak) ? monitor::zone_name(monitor::iso14839_3_zone(20.0 * std::log10(peak))) : "-";
}

numerics::StateSpace controller_model(const experiment::Experiment& e) {
  const auto c = control::make_controller(e);
  auto model = c->linear_model();
  if (!model) {
    throw ConfigError("controller.kind = \"" + e.controller.kind + "\": the controller \"" + c->name() +
                      "\" has no linear model to analyse");
  }
  return *model;
}

json margin_json(const control::LoopDelayMargin& m, double ts, double vf) {
  json points = json::array();
  for (const auto& p : m.points) {
    points.push_back({{"delay_steps", p.delay_steps},
                      {"spectral_radius", p.spectral_radius},
                      {"stable", p.stable},
                      {"controller_states", p.controller_states},
                      {"sensitivity_peak", number_or_null(p.sensitivity.peak)},
                      {"sensitivity_peak_db", number_or_null(p.sensitivity.peak_db())},
                      {"sensitivity_peak_hz", number_or_null(p.sensitivity.frequency_hz)},
                      {"iso14839_3_zone", zone_of(p.sensitivity.peak)},
                      {"cable_delay_s", control::cable_delay_s_for_loop_delay(p.delay_steps, ts)},
                      {"cable_length_km", control::cable_length_km_for_loop_delay(p.delay_steps, ts, vf)}});
  }
  json j = {
      {"margin_steps", m.margin_steps},
      {"first_unstable_steps", m.first_unstable_steps == 0 ? json(nullptr) : json(m.first_unstable_steps)},
      {"margin_cable_delay_s",
       m.margin_steps >= 1 ? json(control::cable_delay_s_for_loop_delay(m.margin_steps, ts)) : json(nullptr)},
      {"margin_cable_length_km", m.margin_steps >= 1
                                     ? json(control::cable_length_km_for_loop_delay(m.margin_steps, ts, vf))
                                     : json(nullptr)},
      {"points", points}};
  return j;
}

void print_margin_table(const char* mode, const control::LoopDelayMargin& m, double ts, double vf) {
  std::printf("\n%s:\n", mode);
  std::printf("  %4s  %10s  %6s  %8s  %7s  %10s  %4s  %9s\n", "d", "rho", "stable", "|S|max", "dB",
              "f_peak_Hz", "zone", "cable_km");
  for (const auto& p : m.points) {
    const bool s = std::isfinite(p.sensitivity.peak);
    char sbuf[16] = "-", dbbuf[16] = "-", fbuf[16] = "-";
    if (s) {
      std::snprintf(sbuf, sizeof sbuf, "%.3f", p.sensitivity.peak);
      std::snprintf(dbbuf, sizeof dbbuf, "%.2f", p.sensitivity.peak_db());
      std::snprintf(fbuf, sizeof fbuf, "%.1f", p.sensitivity.frequency_hz);
    }
    std::printf("  %4d  %10.6f  %6s  %8s  %7s  %10s  %4s  %9.3f\n", p.delay_steps, p.spectral_radius,
                p.stable ? "yes" : "NO", sbuf, dbbuf, fbuf, zone_of(p.sensitivity.peak),
                control::cable_length_km_for_loop_delay(p.delay_steps, ts, vf));
  }
  if (m.margin_steps == 0) {
    std::printf("  %s margin: unstable already at a loop delay of 1 sample\n", mode);
  } else {
    std::printf(
        "  %s margin: %d sample(s) = %.4g s loop delay; first unstable: %s; cable %.3f km each way "
        "(velocity factor %g)\n",
        mode, m.margin_steps, m.margin_steps * ts,
        m.first_unstable_steps == 0 ? "none up to --max-delay"
                                    : std::to_string(m.first_unstable_steps).c_str(),
        control::cable_length_km_for_loop_delay(m.margin_steps, ts, vf), vf);
  }
}

int experiment_margin(const MarginOptions& o) {
  const experiment::Experiment e = experiment::load_experiment(o.experiment);
  const double ts = e.sample_time_s;
  const double speed_rad_s = o.speed_rpm * std::numbers::pi / 30.0;
  std::string plant_text;
  const numerics::StateSpace P = control::rig_linear_plant(e, speed_rad_s, plant_text);
  const int design_delay =
      e.controller.design_loop_delay_steps > 0 ? e.controller.design_loop_delay_steps : e.loop_steps;
  std::printf("amb-design margin: %s (%s rig, Ts = %.6g s, experiment loop delay %d sample(s)); plant: %s\n",
              e.name.c_str(), e.rig.c_str(), ts, e.loop_steps, plant_text.c_str());

  control::LoopDelayOptions lo;
  lo.max_delay_steps = o.max_delay_steps;
  auto progress = [](const char* mode) {
    return [mode](const control::LoopDelayPoint& p) {
      spdlog::debug(
          "margin {}: d = {:3d}, rho = {:.6f}{}", mode, p.delay_steps, p.spectral_radius,
          std::isfinite(p.sensitivity.peak) ? fmt::format(", |S|max = {:.3f}", p.sensitivity.peak) : "");
    };
  };
  json j = {{"experiment", e.file.string()},
            {"name", e.name},
            {"rig", e.rig},
            {"sample_time_s", ts},
            {"experiment_loop_delay_steps", e.loop_steps},
            {"controller_kind", e.controller.kind},
            {"plant", plant_text},
            {"plant_states", P.states()},
            {"speed_rpm", o.speed_rpm},
            {"velocity_factor", o.velocity_factor},
            {"zones", "ISO 14839-3 on 20 log10 |S|max: A < 9.5 dB <= B < 12 dB <= C < 14 dB <= D"}};
  const auto t0 = std::chrono::steady_clock::now();
  if (o.mode == "fixed" || o.mode == "both") {
    const numerics::StateSpace K = controller_model(e);
    std::printf("fixed: controller \"%s\" built once for a loop delay of %d sample(s) (%d states)\n",
                e.controller.kind.c_str(), design_delay, K.states());
    const auto m = control::loop_delay_margin(
        P, [&K](int) { return K; }, lo, progress("fixed"));
    print_margin_table("fixed", m, ts, o.velocity_factor);
    j["fixed"] = margin_json(m, ts, o.velocity_factor);
    j["fixed"]["design_loop_delay_steps"] = design_delay;
  }
  if (o.mode == "matched" || o.mode == "both") {
    std::printf("\nmatched: controller \"%s\" rebuilt with design_loop_delay_steps = d for each d\n",
                e.controller.kind.c_str());
    const auto m = control::loop_delay_margin(
        P,
        [&](int d) {
          experiment::Experiment ed = e;
          ed.controller.design_loop_delay_steps = d;
          return controller_model(ed);
        },
        lo, progress("matched"));
    print_margin_table("matched", m, ts, o.velocity_factor);
    j["matched"] = margin_json(m, ts, o.velocity_factor);
  }
  j["wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_json(o, j);
  return 0;
}

int tpf_margin(const MarginOptions& o) {
  const control::TpfGain g = control::load_tpf_gain(o.tpf_mat);
  const std::vector<double> delays = parse_delays(o.delays_s);
  numerics::DdeOptions dopt;
  dopt.nodes = o.nodes;
  std::printf(
      "amb-design margin: TPF state feedback x' = A x + B K e^{AD} x(t - D) from %s (%d states, %d inputs); "
      "LMI bound Dbar = %.6g s; %zu delays, %d Chebyshev nodes\n",
      o.tpf_mat.c_str(), static_cast<int>(g.A.rows()), static_cast<int>(g.B.cols()), g.delay_bound_s,
      delays.size(), o.nodes);
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t done = 0;
  const auto scan =
      control::scan_tpf_delays(g.A, g.B, g.K, delays, dopt, [&](const numerics::DdeSpectrum& s) {
        ++done;
        if (done % 20 == 0 || done == delays.size()) {
          spdlog::info("margin tpf: {}/{} delays, D = {:.4g} s, rightmost Re = {:.4g} 1/s", done,
                       delays.size(), s.delay_s, s.rightmost_real());
        }
      });
  std::printf("  %12s  %14s  %12s  %10s\n", "D_s", "max_Re_s_1/s", "Im_s_Hz", "residual");
  json points = json::array();
  for (const auto& p : scan.points) {
    const auto& r = p.roots.front();
    std::printf("  %12.6g  %14.6g  %12.6g  %10.2e\n", p.delay_s, r.s.real(),
                r.s.imag() / (2.0 * std::numbers::pi), r.residual);
    json roots = json::array();
    for (std::size_t k = 0; k < p.roots.size() && k < 4; ++k) {
      roots.push_back({{"re", p.roots[k].s.real()},
                       {"im", p.roots[k].s.imag()},
                       {"residual", number_or_null(p.roots[k].residual)},
                       {"converged", p.roots[k].converged}});
    }
    points.push_back({{"delay_s", p.delay_s}, {"rightmost_real", p.rightmost_real()}, {"roots", roots}});
  }
  json j = {{"tpf_file", o.tpf_mat},     {"states", g.A.rows()}, {"inputs", g.B.cols()},
            {"Dbar_s", g.delay_bound_s}, {"alpha", g.alpha},     {"omega", g.omega},
            {"nodes", o.nodes},          {"points", points}};
  j["first_unstable_grid_delay_s"] =
      scan.first_unstable_grid_delay_s ? json(*scan.first_unstable_grid_delay_s) : json(nullptr);
  if (scan.crossing) {
    const auto& c = *scan.crossing;
    std::printf(
        "  crossing: D = %.9g s (between %.6g and %.6g s), root %.6g %+.6gj 1/s (%.4f Hz); check with %d "
        "nodes: rightmost Re = %.3g 1/s\n",
        c.delay_s, c.bracket_low_s, c.bracket_high_s, c.root.real(), c.root.imag(),
        c.root.imag() / (2.0 * std::numbers::pi), c.check_nodes, c.check_rightmost_real);
    std::printf(
        "  exact delay margin of the state-feedback TPF: %.6g s = %.3f x the LMI bound Dbar = %.6g s\n",
        c.delay_s, c.delay_s / g.delay_bound_s, g.delay_bound_s);
    j["crossing"] = {{"delay_s", c.delay_s},
                     {"root_re", c.root.real()},
                     {"root_im", c.root.imag()},
                     {"frequency_hz", c.root.imag() / (2.0 * std::numbers::pi)},
                     {"bracket_s", {c.bracket_low_s, c.bracket_high_s}},
                     {"check_nodes", c.check_nodes},
                     {"check_rightmost_real", c.check_rightmost_real},
                     {"ratio_to_Dbar", c.delay_s / g.delay_bound_s}};
    if (o.sample_rate_hz > 0.0) {
      // The continuous delay D is the whole loop delay: one computation sample plus both directions.
      const double ts = 1.0 / o.sample_rate_hz;
      const double one_way_s = std::max(0.0, 0.5 * (c.delay_s - ts));
      const double km = control::cable_length_km_for_delay(one_way_s, o.velocity_factor);
      std::printf("  as a cable at %g Hz: (D - Ts) / 2 = %.6g s each way = %.3f km at velocity factor %g\n",
                  o.sample_rate_hz, one_way_s, km, o.velocity_factor);
      j["crossing"]["cable_delay_s"] = one_way_s;
      j["crossing"]["cable_length_km"] = km;
      j["sample_rate_hz"] = o.sample_rate_hz;
      j["velocity_factor"] = o.velocity_factor;
    }
  } else if (scan.first_unstable_grid_delay_s) {
    std::printf("  unstable already at the first delay D = %.6g s\n", *scan.first_unstable_grid_delay_s);
  } else {
    std::printf("  stable at every delay up to %.6g s\n", delays.back());
  }
  j["wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_json(o, j);
  return 0;
}

}  // namespace

void validate_margin_options(const MarginOptions& o) {
  if (o.experiment.empty() == o.tpf_mat.empty()) {
    bad_option("--experiment / --tpf", o.experiment.empty() ? "(neither)" : "(both)",
               "give exactly one of them");
  }
  if (o.max_delay_steps < 1 || o.max_delay_steps > 1000) {
    bad_option("--max-delay", std::to_string(o.max_delay_steps), "must be in [1, 1000]");
  }
  if (o.mode != "fixed" && o.mode != "matched" && o.mode != "both") {
    bad_option("--mode", '"' + o.mode + '"', "must be \"fixed\", \"matched\" or \"both\"");
  }
  if (!(std::isfinite(o.velocity_factor) && o.velocity_factor > 0.0 && o.velocity_factor <= 1.0)) {
    bad_option("--velocity-factor", format_number(o.velocity_factor), "must be in (0, 1]");
  }
  if (!std::isfinite(o.speed_rpm)) bad_option("--speed-rpm", format_number(o.speed_rpm), "must be finite");
  if (o.nodes < 2 || o.nodes > 200) bad_option("--nodes", std::to_string(o.nodes), "must be in [2, 200]");
  if (!(std::isfinite(o.sample_rate_hz) && o.sample_rate_hz >= 0.0)) {
    bad_option("--sample-rate-hz", format_number(o.sample_rate_hz), "must be > 0 (or 0: not given)");
  }
  if (!o.tpf_mat.empty()) (void)parse_delays(o.delays_s);
}

std::vector<double> parse_delays(const std::string& spec) {
  const std::string value = '"' + spec + '"';
  auto number = [&](const std::string& text) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() || !std::isfinite(v))
      bad_option("--delays-s", value, "'" + text + "' is not a number");
    return v;
  };
  auto split = [](const std::string& s, char sep) {
    std::vector<std::string> parts;
    std::stringstream in(s);
    std::string part;
    while (std::getline(in, part, sep)) parts.push_back(part);
    if (!s.empty() && s.back() == sep) parts.emplace_back();
    return parts;
  };
  std::vector<double> out;
  if (spec.find(':') != std::string::npos) {
    const auto parts = split(spec, ':');
    if (parts.size() != 3) bad_option("--delays-s", value, "expected start:step:stop");
    const double a = number(parts[0]), h = number(parts[1]), b = number(parts[2]);
    if (!(a >= 0.0)) bad_option("--delays-s", value, "start must be >= 0");
    if (!(h > 0.0)) bad_option("--delays-s", value, "step must be > 0");
    if (!(b >= a)) bad_option("--delays-s", value, "stop must be >= start");
    const double count = std::floor((b - a) / h + 1e-9) + 1.0;
    if (count > 100000.0) bad_option("--delays-s", value, "more than 100000 delays");
    for (int i = 0; i < static_cast<int>(count); ++i) out.push_back(a + i * h);
  } else {
    for (const auto& part : split(spec, ',')) out.push_back(number(part));
    if (out.empty()) bad_option("--delays-s", value, "no delays");
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (!(out[i] >= 0.0)) bad_option("--delays-s", value, "delays must be >= 0");
      if (i > 0 && !(out[i] > out[i - 1])) bad_option("--delays-s", value, "delays must be increasing");
    }
    if (out.size() > 100000) bad_option("--delays-s", value, "more than 100000 delays");
  }
  return out;
}

int design_margin(const MarginOptions& o) {
  validate_margin_options(o);
  return o.experiment.empty() ? tpf_margin(o) : experiment_margin(o);
}

}  // namespace amb::tools
