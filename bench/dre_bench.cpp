// Cost of one 12 kHz update of the differential regulator (core/control/dre_controller.hpp: the DRE's
// exponential step, the speed-scheduled observer and the compensator (4.26)) on the rotor's design model
// (36 states, two unbalance planes, voltage target), the speed swept 1000 -> 7500 rpm inside the run.
// Issue 17's budget: p99 at most 30 us. Each update is timed on its own (steady_clock); the counters give
// the median, the 99th percentile and the largest, in microseconds.
//
//   BM_DreUpdate/M/L/B   M: 0 dre, 1 frozen, 2 table; L the loop delay in samples; B: 0 the zero dynamics
//                        stabilized by K_r, 1 their anti-stable part bounded (anti_stable = "bounded")
//
//   build/bin/dre_bench --benchmark_min_time=2   (run from the repository top: reads configs/)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "core/design/dre_regulator.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"

namespace {

using namespace amb;
constexpr double kRpm = 2.0 * std::numbers::pi / 60.0;

std::unique_ptr<control::DreRegulatorController> make_dre(control::DreMethod method, int L, bool bounded) {
  static const rotor::RotorModels models =
      rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml"));
  static const control::TpfGain gain = control::load_tpf_gain("configs/controllers/rotor_tpf_axis.mat");
  control::DreRegulatorOptions o;
  o.base.target = control::RegulatorTarget::kVoltage;
  o.base.design_speed_rad_s = 4000.0 * kRpm;
  o.base.loop_delay_steps = L;
  o.base.on_at_s = 0.0;  // the regulator's term on from the first sample: the cost of the whole law
  o.base.ramp_s = 0.0;
  o.method = method;
  o.min_speed_rad_s = 800.0 * kRpm;
  o.max_speed_rad_s = 8000.0 * kRpm;
  o.table_step_rad_s = 500.0 * kRpm;
  o.bounded_anti_stable = bounded;
  auto c = std::make_unique<control::DreRegulatorController>(
      control::design_dre_unbalance_regulator(models, gain.K, o).design, 4, 10.0, 10.0);
  c->configure();
  c->activate();
  return c;
}

void BM_DreUpdate(benchmark::State& state) {
  auto c = make_dre(static_cast<control::DreMethod>(state.range(0)), static_cast<int>(state.range(1)),
                    state.range(2) != 0);
  control::ControllerInput in;
  in.sensor_V.size = 4;
  control::ControllerOutput out;
  std::vector<double> us;
  us.reserve(1 << 22);
  std::int64_t k = 0;
  double angle = 0.0;
  for (auto _ : state) {
    const double sweep = static_cast<double>(k % 78000) / 78000.0;  // 1000 -> 7500 rpm in 6.5 s
    in.step = k++;
    in.speed_rad_s = (1000.0 + 6500.0 * sweep) * kRpm;
    angle += in.speed_rad_s / 12000.0;
    in.sensor_V[0] = 0.02 * std::sin(angle);
    in.sensor_V[1] = 0.02 * std::cos(angle);
    in.sensor_V[2] = 0.015 * std::sin(angle + 0.3);
    in.sensor_V[3] = 0.015 * std::cos(angle + 0.3);
    const auto t0 = std::chrono::steady_clock::now();
    c->update(in, out);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(out.command_V.value.data());
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(us.begin(), us.end());
  auto q = [&](double f) { return us.empty() ? 0.0 : us[static_cast<std::size_t>(f * (us.size() - 1))]; };
  state.counters["p50_us"] = q(0.5);
  state.counters["p99_us"] = q(0.99);
  state.counters["max_us"] = us.empty() ? 0.0 : us.back();
}
BENCHMARK(BM_DreUpdate)
    ->Args({0, 3, 0})
    ->Args({0, 3, 1})
    ->Args({0, 8, 1})
    ->Args({1, 3, 1})
    ->Args({2, 3, 1});

}  // namespace

BENCHMARK_MAIN();
