#include "tools/design_fallback.hpp"

#include <spdlog/spdlog.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlopt.hpp>
#include <vector>

#include "core/design/closed_loop.hpp"
#include "core/design/rig_plant.hpp"
#include "core/experiment/experiment.hpp"
#include "core/rig/fallback_gains.hpp"
#include "core/safety/rig_supervisor.hpp"
#include "core/util/error.hpp"

namespace amb::tools {

namespace {

namespace fs = std::filesystem;

// The rig file in a minimal lockstep experiment, so that the plant and the fallback come out of the same
// loaders as in a run.
toml::table parse_rig(const fs::path& rig_file) {
  if (!fs::is_regular_file(rig_file)) throw ConfigError(rig_file.string() + ": no such rig file");
  try {
    return toml::parse_file(rig_file.string());
  } catch (const toml::parse_error& e) {
    throw ConfigError(rig_file.string() + ": " + std::string(e.description()));
  }
}

experiment::Experiment experiment_on(const fs::path& rig_file) {
  const toml::table rig = parse_rig(rig_file);
  const std::string kind = rig["name"].value_or(std::string());
  if (kind != "rotor" && kind != "beam")
    throw ConfigError(rig_file.string() + ": name = \"" + kind + "\": must be \"rotor\" or \"beam\"");
  const fs::path dir = fs::temp_directory_path() / ("amb_design_fallback_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path f = dir / "fallback_design.toml";
  std::ofstream(f) << "name = \"fallback_design\"\nrig = \"" << kind << "\"\nrig_file = \""
                   << fs::absolute(rig_file).string() << "\"\nmode = \"lockstep\"\nduration_s = 0.01\n"
                   << (kind == "beam" ? "[controller]\nkind = \"lqg\"\n" : "[controller]\nkind = \"pid\"\n");
  experiment::Experiment e = experiment::load_experiment(f);
  fs::remove_all(dir);
  return e;
}

// The searched gains, as logarithms; a filter that is off (0) in the start stays off.
struct Search {
  std::vector<double*> gains;
};

Search searched(rig::FallbackGains& g) {
  Search s;
  for (double* p : {&g.kp, &g.kd, &g.derivative_filter_s, &g.lowpass_hz, &g.notch_hz, &g.notch_quality})
    if (*p > 0.0) s.gains.push_back(p);
  return s;
}

struct Problem {
  experiment::Experiment e;
  numerics::StateSpace plant;
  double nyquist_hz = 0.0;
  double weight = 0.0;
  int evaluations = 0;
};

double radius(Problem& p, int delay) {
  try {
    return control::closed_loop_spectral_radius(p.plant, safety::fallback_model(p.e), delay);
  } catch (const std::exception&) {
    return 10.0;  // gains the controller refuses (a filter beyond Nyquist): far outside
  }
}

double objective(unsigned n, const double* x, double*, void* data) {
  Problem& p = *static_cast<Problem*>(data);
  Search s = searched(p.e.fallback_gains);
  for (unsigned i = 0; i < n; ++i) *s.gains[i] = std::exp(x[i]);
  ++p.evaluations;
  const double r1 = radius(p, 1);
  const double r2 = radius(p, 2);
  return r1 + p.weight * std::max(0.0, r2 - 1.0);
}

}  // namespace

int design_fallback(const FallbackDesignOptions& o) {
  if (o.rig_file.empty()) throw ConfigError("--rig-file: required");
  if (o.max_evaluations < 1 || o.max_evaluations > 100000)
    throw ConfigError("--max-evaluations = " + std::to_string(o.max_evaluations) + ": must be in [1, 100000]");
  Problem p{experiment_on(o.rig_file), {}, 0.0, o.two_sample_weight, 0};
  p.nyquist_hz = 0.5 / p.e.sample_time_s;
  if (!o.start_from.empty()) {
    const toml::table other = parse_rig(o.start_from);
    p.e.fallback_gains = rig::parse_fallback_gains(other, o.start_from, p.e.sample_time_s);
  }
  if (!p.e.fallback_gains.present)
    throw ConfigError((o.start_from.empty() ? o.rig_file : o.start_from) + ": no [fallback] to start from");
  std::string what;
  p.plant = control::rig_linear_plant(p.e, 0.0, what);
  const double start1 = radius(p, 1), start2 = radius(p, 2);
  std::fprintf(stderr, "amb-design fallback: %s at %.0f Hz, plant %s; start radius %.5f at one sample, %.5f at two\n",
               o.rig_file.c_str(), 1.0 / p.e.sample_time_s, what.c_str(), start1, start2);

  Search s = searched(p.e.fallback_gains);
  const unsigned n = static_cast<unsigned>(s.gains.size());
  std::vector<double> x(n), lo(n), hi(n);
  for (unsigned i = 0; i < n; ++i) {
    x[i] = std::log(*s.gains[i]);
    lo[i] = x[i] - std::log(20.0);
    hi[i] = x[i] + std::log(20.0);
    const double* g = s.gains[i];
    if (g == &p.e.fallback_gains.lowpass_hz || g == &p.e.fallback_gains.notch_hz)
      hi[i] = std::min(hi[i], std::log(0.95 * p.nyquist_hz));
    if (g == &p.e.fallback_gains.derivative_filter_s)
      lo[i] = std::max(lo[i], std::log(0.5 * p.e.sample_time_s / M_PI));
    x[i] = std::min(std::max(x[i], lo[i]), hi[i]);
  }
  nlopt::opt opt(nlopt::LN_NELDERMEAD, n);
  opt.set_min_objective(objective, &p);
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  opt.set_maxeval(o.max_evaluations);
  opt.set_xtol_rel(1e-5);
  opt.set_initial_step(std::vector<double>(n, 0.15));
  double best = 0.0;
  try {
    opt.optimize(x, best);
  } catch (const nlopt::roundoff_limited&) {
    // the simplex cannot improve further: x holds the best point found
  }
  for (unsigned i = 0; i < n; ++i) *s.gains[i] = std::exp(x[i]);
  const double r1 = radius(p, 1), r2 = radius(p, 2);
  const rig::FallbackGains& g = p.e.fallback_gains;
  std::printf(
      "# The rig's local controller at %.0f Hz: `amb-design fallback --rig-file %s%s%s`,\n"
      "# %d evaluations of NLopt's Nelder-Mead: spectral radius %.5f at one sample of delay, %.5f at two\n"
      "# (from %.5f / %.5f).\n"
      "[fallback]\npolarity = %.17g\nkp = %.8g\nki = %.8g\nkd = %.8g\nderivative_filter_s = %.8g\n"
      "lowpass_hz = %.8g\nnotch_hz = %.8g\nnotch_quality = %.8g\n",
      1.0 / p.e.sample_time_s, o.rig_file.c_str(), o.start_from.empty() ? "" : " --from ", o.start_from.c_str(),
      p.evaluations, r1, r2, start1, start2, g.polarity, g.kp, g.ki, g.kd, g.derivative_filter_s, g.lowpass_hz,
      g.notch_hz, g.notch_quality);
  if (r1 >= 1.0) {
    spdlog::error("amb-design fallback: the best gains found leave the closed loop unstable (radius {:.5f})", r1);
    return kExitRunFailed;
  }
  return 0;
}

}  // namespace amb::tools
