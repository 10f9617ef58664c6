// Cost of the link emulator's real-time path: schedule + pop_due per message with a given number of
// messages in flight, one impairment draw (LinkDirection::fate) per distribution, a lockstep delivery,
// and a statistics snapshot.
//
//   link_bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <cstdint>

#include "core/link/lockstep_channel.hpp"
#include "core/link/realtime_channel.hpp"

namespace {

using namespace amb::link;

constexpr double kTs = 1.0 / 12000.0;
constexpr std::int64_t kTsNs = 83333;

// About the size of a SensorSample.
struct Message {
  std::uint64_t step = 0;
  std::int64_t stamp_ns = 0;
  double payload[17] = {};
};

DirectionConfig fixed(double delay_s) {
  DirectionConfig c;
  c.propagation = PropagationForm::kDelay;
  c.delay_s = delay_s;
  return c;
}

// Steady state with state.range(0) messages in flight: each iteration schedules one and releases one.
void run_schedule_pop(benchmark::State& state, DirectionConfig config) {
  const auto in_flight = state.range(0);
  config.delay_s = static_cast<double>(in_flight) * kTs;
  RealtimeChannel<Message> ch(LinkDirection(config, "link.uplink"), 1, Direction::kUplink, RealtimeConfig{},
                              kTs, static_cast<std::size_t>(4 * in_flight + 64));
  Released<Message> out;
  Message m;
  std::int64_t now = 0;
  for (int k = 0; k < in_flight; ++k, now += kTsNs) ch.schedule(m, now);
  for (auto _ : state) {
    ++m.step;
    ch.schedule(m, now);
    while (ch.pop_due(now, out)) benchmark::DoNotOptimize(out.message.step);
    now += kTsNs;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ScheduleAndPop_FixedDelay(benchmark::State& state) { run_schedule_pop(state, fixed(0.0)); }
BENCHMARK(BM_ScheduleAndPop_FixedDelay)->Arg(8)->Arg(64)->Arg(1024);

void BM_ScheduleAndPop_NormalJitterReorder(benchmark::State& state) {
  DirectionConfig c = fixed(0.0);
  c.jitter.distribution = JitterDistribution::kNormal;
  c.jitter.mean_s = 2 * kTs;
  c.jitter.std_s = kTs;
  c.jitter.order = OrderPolicy::kReorder;
  run_schedule_pop(state, c);
}
BENCHMARK(BM_ScheduleAndPop_NormalJitterReorder)->Arg(8)->Arg(64)->Arg(1024);

void run_fate(benchmark::State& state, const DirectionConfig& config) {
  const LinkDirection direction(config, "link.uplink");
  ImpairmentState impairments(config, 1, Direction::kUplink);
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(direction.fate(t, impairments));
    t += kTs;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Fate_NoImpairment(benchmark::State& state) { run_fate(state, fixed(3e-4)); }
BENCHMARK(BM_Fate_NoImpairment);

void BM_Fate_JitterUniform(benchmark::State& state) {
  DirectionConfig c = fixed(3e-4);
  c.jitter.distribution = JitterDistribution::kUniform;
  c.jitter.width_s = 1e-5;
  run_fate(state, c);
}
BENCHMARK(BM_Fate_JitterUniform);

void BM_Fate_JitterNormalCorrelated(benchmark::State& state) {
  DirectionConfig c = fixed(3e-4);
  c.jitter.distribution = JitterDistribution::kNormal;
  c.jitter.std_s = 1e-5;
  c.jitter.correlation = 0.5;
  run_fate(state, c);
}
BENCHMARK(BM_Fate_JitterNormalCorrelated);

void BM_Fate_JitterPareto(benchmark::State& state) {
  DirectionConfig c = fixed(3e-4);
  c.jitter.distribution = JitterDistribution::kPareto;
  c.jitter.scale_s = 1e-6;
  c.jitter.shape = 2.5;
  run_fate(state, c);
}
BENCHMARK(BM_Fate_JitterPareto);

void BM_Fate_GilbertElliottAndDuplicate(benchmark::State& state) {
  DirectionConfig c = fixed(3e-4);
  c.loss.model = LossModel::kGilbertElliott;
  c.loss.p_good_to_bad = 0.01;
  c.loss.p_bad_to_good = 0.3;
  c.duplicate.probability = 0.01;
  run_fate(state, c);
}
BENCHMARK(BM_Fate_GilbertElliottAndDuplicate);

void BM_Fate_SineProfile(benchmark::State& state) {
  DirectionConfig c = fixed(3e-4);
  c.profile.kind = ProfileKind::kSine;
  c.profile.amplitude_s = 1e-4;
  c.profile.frequency_hz = 50.0;
  run_fate(state, c);
}
BENCHMARK(BM_Fate_SineProfile);

void BM_LockstepDeliver(benchmark::State& state) {
  DirectionConfig c = fixed(3e-4);
  c.jitter.distribution = JitterDistribution::kNormal;
  c.jitter.std_s = 1e-5;
  LockstepChannel ch(LinkDirection(c, "link.uplink"), 1, Direction::kUplink, kTs);
  std::int64_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(ch.deliver(k++));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LockstepDeliver);

void BM_StatsSnapshot(benchmark::State& state) {
  DirectionStats stats;
  for (int i = 0; i < 100000; ++i) stats.on_forwarded(300000 + 37 * (i % 1000));
  for (auto _ : state) benchmark::DoNotOptimize(stats.snapshot(false));
}
BENCHMARK(BM_StatsSnapshot);

}  // namespace

BENCHMARK_MAIN();
