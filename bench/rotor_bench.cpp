// Cost of one 83.3 us sample of the simulated rotor rig (issue 3): the full nonlinear plant (92 states:
// electronics, gyroscopics at 3000 rpm, nonlinear AMB force law (3.3), unbalance, touchdown roots)
// integrated by CVODE across samples, against the exact ZOH discretisation of the linear 92-state
// model measured in the same run. A decentralised PD loop (Kp = 0.8 V/V, Kd = 0.6 ms; closed loop Schur, see
// tests/rotor/rotor_backend_test.cpp) keeps the rotor levitated.
//
// Target: p99 <= 40 us per sample on the 2-core reference machine. Google Benchmark reports the mean;
// the manual per-sample timing below adds the median and the 99th percentile as counters, both in wall
// time (steady_clock) and in thread CPU time (CLOCK_THREAD_CPUTIME_ID: what the sample costs without the
// preemption of a shared machine), and main() prints the ratio nonlinear / exact.
//
// CVODE's Newton matrix is factored by KLU on the sparse Jacobian (the default) or by the dense LU
// (BM_RotorNonlinearSample/0: dense, /1: KLU). main() then steps a dense and a KLU plant alternately, in
// blocks of 500 samples, in the same run (so both see the same machine load), and prints both medians, their
// ratio and CVODE's work per sample (steps, Newton iterations, linear setups, Jacobian evaluations).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>
#include <tuple>
#include <vector>

#include "core/rig/rotor_config.hpp"
#include "core/backend/rotor_backend.hpp"

namespace {

using amb::ChannelVector;
using namespace amb::rotor;

struct Percentiles {
  double median_us = 0.0, p99_us = 0.0;
  double cpu_median_us = 0.0, cpu_p99_us = 0.0;
};

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}
Percentiles g_nonlinear, g_exact;

RotorScenario nonlinear_scenario(LinearSolverKind solver) {
  RotorScenario sc;
  sc.linear_solver = solver;
  sc.force_law = ForceLaw::kNonlinear;
  sc.touchdown = true;
  sc.gyroscopics = true;
  sc.speed = amb::plant::SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
  sc.unbalance.push_back({0.4, 2e-5, 0.0});
  // No gravity: this simple PD loop is soft enough that the static sag would bring the rotor close to
  // the touchdown bearings, and the benchmark is about levitated operation.
  sc.gravity_m_s2 = 0.0;
  return sc;
}

// The PD loop every case closes around the plant: proportional and derivative on each sensor voltage.
ChannelVector pd_command(const amb::plant::Measurement& m, double (&prev)[4]) {
  ChannelVector u;
  u.size = 4;
  for (int c = 0; c < 4; ++c) {
    const double y = m.sensor_V[c];
    u[c] = -0.8 * y - 6e-4 * 12000.0 * (y - prev[c]);
    prev[c] = y;
  }
  return u;
}

// One plant with its PD loop, stepped by the alternating comparison in main().
struct Stepper {
  explicit Stepper(const RotorRigConfig& rig, LinearSolverKind solver)
      : model(rig, nonlinear_scenario(solver)), state(model.make_state()) {
    model.reset(state);
  }
  void step() {
    model.measure(state, m);
    benchmark::DoNotOptimize(model.step(state, pd_command(m, prev)));
  }
  RotorPlantModel model;
  RotorPlantState state;
  amb::plant::Measurement m;
  double prev[4] = {0, 0, 0, 0};
};

Percentiles percentiles(std::vector<double>& v) {
  std::sort(v.begin(), v.end());
  Percentiles p;
  if (v.empty()) return p;
  p.median_us = v[v.size() / 2];
  p.p99_us = v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))];
  return p;
}

void run_samples(benchmark::State& state, RotorScenario sc, Percentiles& out) {
  const RotorRigConfig rig = load_rotor_rig("configs/rigs/rotor.toml");
  auto plant = make_rotor_backend(rig, sc);
  plant->configure();
  amb::plant::Measurement m;
  double prev[4] = {0, 0, 0, 0};
  auto control = [&]() { return pd_command(m, prev); };
  // Settle (levitation transient) before timing.
  for (int k = 0; k < 2000; ++k) {
    plant->measure(m);
    plant->step(control());
  }
  std::vector<double> samples_us, cpu_us;
  samples_us.reserve(1 << 20);
  cpu_us.reserve(1 << 20);
  for (auto _ : state) {
    plant->measure(m);
    const ChannelVector u = control();
    const double c0 = thread_cpu_us();
    const auto t0 = std::chrono::steady_clock::now();
    const auto status = plant->step(u);
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = thread_cpu_us();
    benchmark::DoNotOptimize(status);
    samples_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    cpu_us.push_back(c1 - c0);
  }
  out = percentiles(samples_us);
  const Percentiles cpu = percentiles(cpu_us);
  out.cpu_median_us = cpu.median_us;
  out.cpu_p99_us = cpu.p99_us;
  state.counters["median_us"] = out.median_us;
  state.counters["p99_us"] = out.p99_us;
  state.counters["cpu_median_us"] = out.cpu_median_us;
  state.counters["cpu_p99_us"] = out.cpu_p99_us;
}

void BM_RotorNonlinearSample(benchmark::State& state) {
  const bool klu = state.range(0) == 1;
  state.SetLabel(klu ? "klu" : "dense");
  Percentiles p;
  run_samples(state, nonlinear_scenario(klu ? LinearSolverKind::kKlu : LinearSolverKind::kDense), p);
  if (klu) g_nonlinear = p;
}
BENCHMARK(BM_RotorNonlinearSample)->Arg(0)->Arg(1)->Iterations(24000)->Unit(benchmark::kMicrosecond);

void BM_RotorExactLinearSample(benchmark::State& state) {
  RotorScenario sc;
  sc.force_law = ForceLaw::kLinear;
  sc.touchdown = false;
  sc.integrator = IntegratorKind::kExact;
  sc.gravity_m_s2 = 0.0;
  sc.speed = amb::plant::SpeedProfile::constant(3000.0 * std::numbers::pi / 30.0);
  run_samples(state, sc, g_exact);
}
BENCHMARK(BM_RotorExactLinearSample)->Iterations(24000)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  {
    // Dense and KLU alternately, 24 blocks of 500 samples each, after 2000 samples of settling each.
    const RotorRigConfig rig = load_rotor_rig("configs/rigs/rotor.toml");
    Stepper dense(rig, LinearSolverKind::kDense), klu(rig, LinearSolverKind::kKlu);
    for (int k = 0; k < 2000; ++k) {
      dense.step();
      klu.step();
    }
    const amb::plant::CvodeStats d0 = dense.state.integrator()->stats(), k0 = klu.state.integrator()->stats();
    std::vector<double> dense_us, klu_us;
    constexpr int kBlocks = 24, kBlock = 500;
    for (int b = 0; b < kBlocks; ++b) {
      for (Stepper* st : {&dense, &klu}) {
        std::vector<double>& out = st == &dense ? dense_us : klu_us;
        for (int k = 0; k < kBlock; ++k) {
          const double c0 = thread_cpu_us();
          st->step();
          out.push_back(thread_cpu_us() - c0);
        }
      }
    }
    const Percentiles pd = percentiles(dense_us), pk = percentiles(klu_us);
    const int n = kBlocks * kBlock;
    for (const auto& [name, st, s0, p] : {std::tuple{"dense", &dense, d0, pd}, std::tuple{"klu", &klu, k0, pk}}) {
      const amb::plant::CvodeStats s1 = st->state.integrator()->stats();
      std::printf(
          "rotor sample, %-5s (%ld stored Jacobian entries): thread CPU median %.2f us, p99 %.2f us; per "
          "sample %.3f steps, %.3f Newton iterations, %.4f linear setups, %.5f Jacobians, %.3f rhs\n",
          name, st->state.integrator()->jacobian_nonzeros(), p.median_us, p.p99_us,
          double(s1.steps - s0.steps) / n, double(s1.newton_iters - s0.newton_iters) / n,
          double(s1.lin_setups - s0.lin_setups) / n, double(s1.jac_evals - s0.jac_evals) / n,
          double(s1.rhs_evals - s0.rhs_evals) / n);
    }
    std::printf("ratio klu / dense, alternated in the same run (thread CPU median): %.3f (p99: %.3f)\n",
                pk.median_us / pd.median_us, pk.p99_us / pd.p99_us);
  }
  if (g_exact.median_us > 0.0 && g_nonlinear.median_us > 0.0) {
    std::printf(
        "rotor sample, nonlinear CVODE (klu): wall median %.2f us, p99 %.2f us (target p99 <= 40 us: %s); "
        "thread CPU median %.2f us, p99 %.2f us\n",
        g_nonlinear.median_us, g_nonlinear.p99_us, g_nonlinear.p99_us <= 40.0 ? "PASS" : "FAIL",
        g_nonlinear.cpu_median_us, g_nonlinear.cpu_p99_us);
    std::printf("rotor sample, exact linear: wall median %.2f us, p99 %.2f us; thread CPU median %.2f us\n",
                g_exact.median_us, g_exact.p99_us, g_exact.cpu_median_us);
    std::printf("ratio nonlinear CVODE / exact linear (median wall): %.1f\n",
                g_nonlinear.median_us / g_exact.median_us);
  }
  return 0;
}
