// Cost of the balancing-beam rig at 2 kHz (budget 500 us per step):
//
//   BM_BeamRigStep/0        BeamBackend::step + measure + truth, replaying the commands of a recorded closed
//                           loop (delay-aware LQG, L = 3, beam levitated, 980 rpm unbalance, sensor noise)
//   BM_BeamRigStep/1        the same with CvodeOptions::reinit_on_input_change (a restart at every command)
//   BM_BeamClosedLoopStep   the same plus the controller update and the L-sample command FIFO
//   BM_BeamLqgUpdate        ObserverFeedbackController::update alone, on the recorded sensor samples
//   BM_BeamStateSpaceUpdate the exported controller (to_state_space) in a StateSpaceController
//
//   beam_bench --benchmark_min_time=0.5        (run from the repository top: reads configs/rigs/beam.toml)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "core/control/state_space_controller.hpp"
#include "core/backend/beam_backend.hpp"
#include "core/design/beam_design.hpp"

namespace {

using namespace amb;

constexpr int kLoopDelay = 3;       // 1.5 ms, about the dissertation's 1.54 ms bound
constexpr int kRecordSteps = 4000;  // 2 s

const plant::BeamParameters& params() {
  static const plant::BeamParameters p =
      plant::parse_beam_parameters(config::parse_file("configs/rigs/beam.toml"), "beam.toml");
  return p;
}

plant::BeamScenario scenario() {
  plant::BeamScenario s;
  s.speed = plant::SpeedProfile::constant(980 * plant::kRpmToRadS);
  s.sensor_noise_std_V = 2e-3;
  s.noise_seed = 3;
  return s;
}

std::unique_ptr<control::ObserverFeedbackController> make_controller() {
  auto c = std::make_unique<control::ObserverFeedbackController>(
      control::design_beam_lqg(params(), kLoopDelay, control::default_beam_weights()), "beam_lqg",
      params().command_limit_V, 10.0);
  c->configure();
  c->activate();
  return c;
}

// The closed loop from the centre: the commands applied at every step and the sensor samples seen.
struct Record {
  std::vector<ChannelVector> applied, sensor;
  double max_abs_theta = 0.0;
  bool ok = true;
};

const Record& recorded() {
  static const Record r = [] {
    Record rec;
    plant::BeamBackend rig(params(), scenario());
    rig.configure();
    auto c = make_controller();
    std::vector<ChannelVector> fifo(kLoopDelay);
    for (auto& v : fifo) v.size = 1;
    plant::Measurement m;
    plant::Truth tr;
    control::ControllerInput in;
    control::ControllerOutput out;
    for (int k = 0; k < kRecordSteps; ++k) {
      rig.measure(m);
      in.step = k;
      in.sensor_V = m.sensor_V;
      c->update(in, out);
      const ChannelVector applied = fifo[k % kLoopDelay];
      fifo[k % kLoopDelay] = out.command_V;
      rec.sensor.push_back(m.sensor_V);
      rec.applied.push_back(applied);
      rec.ok = rec.ok && rig.step(applied) == plant::StepStatus::kOk;
      rig.truth(tr);
      rec.max_abs_theta = std::max(rec.max_abs_theta, std::abs(tr.displacement_sensor_m[0]));
    }
    return rec;
  }();
  return r;
}

bool levitated(benchmark::State& state, const Record& rec) {
  if (!rec.ok) {
    state.SkipWithError("the recorded closed loop failed");
    return false;
  }
  if (rec.max_abs_theta >= params().rail_angle_rad) {
    state.SkipWithError("the recorded closed loop touched a rail");
    return false;
  }
  return true;
}

void BM_BeamRigStep(benchmark::State& state) {
  const Record& rec = recorded();
  if (!levitated(state, rec)) return;
  plant::CvodeOptions options;
  options.reinit_on_input_change = state.range(0) != 0;  // 1: restart CVODE at every new command
  plant::BeamBackend rig(params(), scenario(), options);
  rig.configure();
  plant::Measurement m;
  plant::Truth tr;
  std::size_t k = 0;
  bool ok = true;
  for (auto _ : state) {
    if (k == rec.applied.size()) {  // replay from the start (deterministic: the same trajectory again)
      state.PauseTiming();
      rig.reset();
      k = 0;
      state.ResumeTiming();
    }
    rig.measure(m);
    ok = rig.step(rec.applied[k]) == plant::StepStatus::kOk && ok;
    rig.truth(tr);
    benchmark::DoNotOptimize(m);
    benchmark::DoNotOptimize(tr);
    ++k;
  }
  if (!ok) state.SkipWithError(rig.last_error());
  if (!options.reinit_on_input_change) {  // (CVodeReInit restarts CVODE's step counter)
    state.counters["cvode_steps_per_rig_step"] =
        static_cast<double>(rig.integrator().total_steps()) /
        static_cast<double>(std::max<std::int64_t>(1, rig.current_step()));
  }
  state.counters["rig_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BeamRigStep)->ArgName("reinit_on_input_change")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_BeamClosedLoopStep(benchmark::State& state) {
  const Record& rec = recorded();
  if (!levitated(state, rec)) return;
  plant::BeamBackend rig(params(), scenario());
  rig.configure();
  auto c = make_controller();
  std::vector<ChannelVector> fifo(kLoopDelay);
  for (auto& v : fifo) v.size = 1;
  plant::Measurement m;
  plant::Truth tr;
  control::ControllerInput in;
  control::ControllerOutput out;
  std::int64_t k = 0;
  bool ok = true;
  double max_abs_theta = 0.0;
  for (auto _ : state) {
    rig.measure(m);
    in.step = k;
    in.sensor_V = m.sensor_V;
    c->update(in, out);
    const ChannelVector applied = fifo[static_cast<std::size_t>(k % kLoopDelay)];
    fifo[static_cast<std::size_t>(k % kLoopDelay)] = out.command_V;
    ok = rig.step(applied) == plant::StepStatus::kOk && ok;
    rig.truth(tr);
    max_abs_theta = std::max(max_abs_theta, std::abs(tr.displacement_sensor_m[0]));
    ++k;
  }
  if (!ok) state.SkipWithError(rig.last_error());
  state.counters["max_abs_theta_mrad"] = 1e3 * max_abs_theta;
  state.counters["touchdowns"] = static_cast<double>(tr.touchdown_events);
}
BENCHMARK(BM_BeamClosedLoopStep)->Unit(benchmark::kMicrosecond);

template <typename C>
void run_updates(benchmark::State& state, C& c) {
  const Record& rec = recorded();
  control::ControllerInput in;
  control::ControllerOutput out;
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == rec.sensor.size()) k = 0;
    in.step = static_cast<std::int64_t>(k);
    in.sensor_V = rec.sensor[k];
    c.update(in, out);
    benchmark::DoNotOptimize(out);
    ++k;
  }
}

void BM_BeamLqgUpdate(benchmark::State& state) {
  auto c = make_controller();
  run_updates(state, *c);
}
BENCHMARK(BM_BeamLqgUpdate);

void BM_BeamStateSpaceUpdate(benchmark::State& state) {
  control::StateSpaceControllerOptions o;
  o.loop_delay_steps = kLoopDelay;
  o.command_limit_V = params().command_limit_V;
  control::StateSpaceController c(control::to_state_space(control::design_beam_lqg(
                                      params(), kLoopDelay, control::default_beam_weights())),
                                  o);
  c.configure();
  c.activate();
  run_updates(state, c);
}
BENCHMARK(BM_BeamStateSpaceUpdate);

}  // namespace

BENCHMARK_MAIN();
