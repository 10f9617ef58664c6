// Cost of one 12 kHz update of the rotor's output-feedback TPF controller (budget: 3 us median, issue 4),
// against two baselines measured in the same run:
//
//   BM_TpfUpdate/L        TpfController::update, both axes (notch, Kalman update, predictor, integrator,
//                         ring of L commands), L = loop delay in samples
//   BM_TpfAsStateSpace/L  the same controller as one dense discrete state-space system (its linear_model()
//                         in a StateSpaceController): what a generic implementation would cost
//   BM_PidUpdate          the decentralized PID baseline (4 channels, notch and low-pass)
//   BM_RegulatorUpdate/L  the unbalance regulator (regulator_controller.hpp, force target at 6000 rpm, past
//   its
//                         switch): the two-axis augmented observer with the exosystem (40 states) and the
//                         control law (4.17b), both axes; issue 16 budget: at most 3 x BM_TpfUpdate/L
//   BM_FullRegulatorUpdate/L  the same with the full predictor
//
//   build/bin/tpf_bench --benchmark_min_time=0.5   (run from the repository top: reads configs/)
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <numbers>

#include "core/control/pid_controller.hpp"
#include "core/control/state_space_controller.hpp"
#include "core/control/tpf_controller.hpp"
#include "core/design/unbalance_regulator.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"

namespace {

using namespace amb;

std::unique_ptr<control::TpfController> make_tpf(
    int L, control::TpfOptions::Predictor predictor = control::TpfOptions::Predictor::kTruncated) {
  static const rotor::RotorModels models =
      rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml"));
  static const control::TpfGain gain = control::load_tpf_gain("configs/controllers/rotor_tpf_axis.mat");
  control::TpfOptions o;
  o.loop_delay_steps = L;
  o.predictor = predictor;
  auto c = std::make_unique<control::TpfController>(
      control::design_tpf_axis(rotor::axis_design_model(models), gain.K, o),
      std::vector<std::vector<int>>{{0, 2}, {1, 3}}, 4, 10.0, 10.0);
  c->configure();
  c->activate();
  return c;
}

std::unique_ptr<control::RegulatorController> make_regulator(
    int L, control::TpfOptions::Predictor predictor = control::TpfOptions::Predictor::kTruncated) {
  static const rotor::RotorModels models =
      rotor::build_rotor_models(rotor::load_rotor_rig("configs/rigs/rotor.toml"));
  static const control::TpfGain gain = control::load_tpf_gain("configs/controllers/rotor_tpf_axis.mat");
  control::UnbalanceRegulatorOptions o;
  o.target = control::RegulatorTarget::kForce;
  o.design_speed_rad_s = 6000.0 * 2.0 * std::numbers::pi / 60.0;
  o.loop_delay_steps = L;
  o.predictor = predictor;
  o.on_at_s = 0.0;  // the regulator's term on from the first sample: the cost of the whole law
  o.ramp_s = 0.0;
  auto c = std::make_unique<control::RegulatorController>(
      control::design_unbalance_regulator(models, gain.K, o).design, 4, 10.0, 10.0);
  c->configure();
  c->activate();
  return c;
}

/// A small, bounded sensor signal (a few um of orbit in volts) so the controller never saturates.
void run(benchmark::State& state, control::Controller& c) {
  control::ControllerInput in;
  in.sensor_V.size = 4;
  control::ControllerOutput out;
  std::int64_t k = 0;
  for (auto _ : state) {
    in.step = k;
    const double ph = 0.0261 * static_cast<double>(k++);
    in.sensor_V[0] = 0.02 * std::sin(ph);
    in.sensor_V[1] = 0.02 * std::cos(ph);
    in.sensor_V[2] = 0.015 * std::sin(ph + 0.3);
    in.sensor_V[3] = 0.015 * std::cos(ph + 0.3);
    c.update(in, out);
    benchmark::DoNotOptimize(out.command_V.value.data());
  }
}

void BM_TpfUpdate(benchmark::State& state) {
  auto c = make_tpf(static_cast<int>(state.range(0)));
  run(state, *c);
}
BENCHMARK(BM_TpfUpdate)->Arg(3)->Arg(8)->Arg(15);

/// The predictor with the commands in flight: L more m x m products per axis.
void BM_FullPredictorUpdate(benchmark::State& state) {
  auto c = make_tpf(static_cast<int>(state.range(0)), control::TpfOptions::Predictor::kFull);
  run(state, *c);
}
BENCHMARK(BM_FullPredictorUpdate)->Arg(8)->Arg(20)->Arg(35);

void BM_TpfAsStateSpace(benchmark::State& state) {
  auto tpf = make_tpf(static_cast<int>(state.range(0)));
  control::StateSpaceControllerOptions o;
  o.loop_delay_steps = static_cast<int>(state.range(0));
  control::StateSpaceController c(*tpf->linear_model(), o);
  c.configure();
  c.activate();
  state.counters["states"] = c.linear_model() ? static_cast<double>(c.linear_model()->states()) : 0.0;
  run(state, c);
}
BENCHMARK(BM_TpfAsStateSpace)->Arg(3)->Arg(8)->Arg(15);

void BM_RegulatorUpdate(benchmark::State& state) {
  auto c = make_regulator(static_cast<int>(state.range(0)));
  run(state, *c);
}
BENCHMARK(BM_RegulatorUpdate)->Arg(3)->Arg(8)->Arg(15);

void BM_FullRegulatorUpdate(benchmark::State& state) {
  auto c = make_regulator(static_cast<int>(state.range(0)), control::TpfOptions::Predictor::kFull);
  run(state, *c);
}
BENCHMARK(BM_FullRegulatorUpdate)->Arg(8)->Arg(20);

void BM_PidUpdate(benchmark::State& state) {
  control::PidControllerOptions o;
  o.channels = 4;
  control::PidController c(control::default_rotor_pid_gains(), o);
  c.configure();
  c.activate();
  run(state, c);
}
BENCHMARK(BM_PidUpdate);

}  // namespace

BENCHMARK_MAIN();
