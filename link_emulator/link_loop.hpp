#pragma once
// The link's per-sample body, apart from its lifecycle (link_app.hpp): what amb-link does with each sample
// and command, as functions a test drives in-process with real DDS endpoints and an allocation counter
// (tests/loops/link_loop_test.cpp). Nothing here allocates, takes a lock that can block, throws or formats
// a log line once configured; the test counts allocations on both kinds of thread of the realtime path.
// Statistics and the release timing leave as snapshots through a wait-free box every 100 ms; the
// housekeeping thread publishes them (LinkStats, a reliable write) apart from the sample path.
//
// lockstep:  lockstep_serve() after each wait on the WaitSet: link::LockstepLink (the same code as
//            amb-sim) decides each hop, one command per rig step goes out as soon as the step is resolved.
// realtime:  two stages per direction (docs/architecture.md section 4):
//   reception  a DataReaderListener on Fast DDS's receive thread of that direction's participant takes
//              each sample as it arrives, decides its fate and release time (RealtimeChannel::decide:
//              delay profile, jitter, loss, outages, counters) and pushes (sample, decision) into a
//              preallocated single-producer single-consumer ring; it also measures when its callbacks come
//              (the last one, the median gap: its CarrierState). Then it runs a release pass itself.
//   release    a release pass (release_pass()) moves both rings into the delay lines (ordered by release
//              time), writes everything due in both directions (realtime_pacing.hpp, plan_release: while
//              some direction's callbacks come at most [link.realtime] carry_max_interval_s apart, what is
//              due before the midpoint to the next expected callback; else what is due within the wake
//              lead), logs the LinkSampleEvents and records its timing (LoopTimingHistograms, in all and
//              per path). Passes run on the reception threads after each callback (the arrivals carry the
//              releases, as a bare forwarder writes on its receive thread) and on one backstop thread,
//              realtime_iteration(). Whoever takes the release side's try-lock (an atomic flag, never
//              waited on) makes the pass; a thread that finds it taken leaves a request that the holder
//              serves before it lets go, so no arrival is left unlooked at.
//   backstop   realtime_iteration() sleeps with sem_clockwait(CLOCK_MONOTONIC, absolute deadline) as
//              plan_backstop says: while arrivals carry, to the next due time plus kBackstopGrace_ns, to
//              release only what no arrival carried (an outage, a slow stream, the end of a stream); else
//              to each release, asked early by the median wake-up latency it measures. A pass on a
//              reception posts its semaphore only when it leaves a message due before the threshold the
//              backstop published (ReleaseWake). It also ends the run. No spinning.
#include <semaphore.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <limits>
#include <memory>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/dds/control_writer.hpp"
#include "core/dds/log_batcher.hpp"
#include "core/dds/participant.hpp"
#include "core/experiment/experiment.hpp"
#include "core/link/link.hpp"
#include "core/link/lockstep_link.hpp"
#include "core/link/realtime_channel.hpp"
#include "core/util/latency_histogram.hpp"
#include "core/util/spsc_ring.hpp"
#include "core/util/triple_buffer.hpp"
#include "link_emulator/realtime_pacing.hpp"

namespace amb::linkemu {

/// Both directions' statistics as the loop last snapshot them (index 0 uplink, 1 downlink), and the
/// realtime release passes' timing since the start of the run (wake = write - due, cost = one pass).
struct LinkSnapshot {
  std::array<link::StatsSnapshot, 2> direction{};
  std::array<double, 2> configured_delay_s{};
  LoopTimingHistograms timing{};
  std::uint64_t seq = 0;  // counts snapshots
};

/// What the realtime release side did (reported at the end of a run). Path 0: passes on the reception
/// threads (carried by an arrival), 1: the backstop thread's.
struct PacingCounters {
  std::uint64_t waits = 0;                     // the backstop's sleeps to a deadline
  std::uint64_t carried_waits = 0;             // of which to a due time plus the grace (arrivals carried)
  std::uint64_t data_wakes = 0;                // of which cut short by a reception with an earlier release
  std::uint64_t released = 0;                  // messages written, both directions, both paths
  std::array<std::uint64_t, 2> released_by{};  // per path
  std::array<std::uint64_t, 2> passes_by{};    // passes that wrote something, per path
};

/// Where a pass on a reception thread tells the backstop thread to wake earlier than it planned: the
/// thread publishes the threshold it covers from (plan_backstop's post_before; kAwake while it is awake
/// and will plan again anyway), a pass posts the semaphore only when the earliest due time it leaves in
/// the delay lines is before it, and takes the threshold away when it does, so that one early wake costs
/// one post.
struct ReleaseWake {
  static constexpr std::int64_t kAwake = std::numeric_limits<std::int64_t>::min();
  ReleaseWake() { sem_init(&semaphore, 0, 0); }
  ~ReleaseWake() { sem_destroy(&semaphore); }
  ReleaseWake(const ReleaseWake&) = delete;
  ReleaseWake& operator=(const ReleaseWake&) = delete;
  /// A pass left a message due at `release_ns` in the delay lines. REAL-TIME SAFE.
  void on_due(std::int64_t release_ns) noexcept {
    std::int64_t until = sleeping_until_ns.load(std::memory_order_seq_cst);
    while (release_ns < until) {
      if (sleeping_until_ns.compare_exchange_weak(until, kAwake, std::memory_order_seq_cst)) {
        sem_post(&semaphore);
        return;
      }
    }
  }
  sem_t semaphore;
  std::atomic<std::int64_t> sleeping_until_ns{kAwake};
};

/// The reception stage of one realtime direction: Fast DDS calls on_data_available() on the receive thread
/// of the reader's participant. Everything it calls is REAL-TIME SAFE; set_allocation_probe() lets a test
/// count allocations on that thread.
class LinkLoop;

template <typename Msg>
class Reception : public eprosima::fastdds::dds::DataReaderListener {
 public:
  struct Arrival {
    Msg message{};
    typename link::RealtimeChannel<Msg>::Decision decision{};
  };
  /// Configure step (allocates the ring). After each callback's samples it runs `loop`'s release pass.
  Reception(link::RealtimeChannel<Msg>& channel, ReleaseWake& wake, LinkLoop& loop, bool compensate,
            std::size_t ring_capacity);

  /// Installs this listener on `reader` (data_available; the reader's own listener keeps getting
  /// subscription_matched) / puts the reader's own back and waits for a callback under way to finish.
  /// Not real-time safe (they call into Fast DDS's entity locks).
  void attach(eprosima::fastdds::dds::DataReader* reader);
  void detach();

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  void on_subscription_matched(eprosima::fastdds::dds::DataReader* reader,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& status) override;

  /// The release side only (under its try-lock). REAL-TIME SAFE.
  bool pop(Arrival& out) noexcept { return ring_.pop(out); }
  bool empty() const noexcept { return ring_.empty(); }
  /// When this direction's callbacks come (any thread). REAL-TIME SAFE.
  CarrierState carrier() const noexcept {
    return CarrierState{last_callback_ns_.load(std::memory_order_relaxed),
                        callback_interval_ns_.load(std::memory_order_relaxed)};
  }

  std::int64_t hop_compensation_ns() const noexcept;
  std::int64_t hop_reception_ns() const noexcept { return hop_rx_.estimate_ns(); }
  void set_allocation_probe(std::size_t (*thread_allocations)() noexcept) noexcept {
    probe_ = thread_allocations;
  }
  std::size_t allocations() const noexcept { return allocations_.load(std::memory_order_relaxed); }
  std::uint64_t callbacks() const noexcept { return callbacks_.load(std::memory_order_relaxed); }

 private:
  void take_all(eprosima::fastdds::dds::DataReader* reader, std::int64_t now) noexcept;

  link::RealtimeChannel<Msg>& channel_;
  ReleaseWake& wake_;
  LinkLoop& loop_;
  bool compensate_;
  SpscRing<Arrival> ring_;
  Arrival arrival_;
  HopLatencyEstimator hop_rx_, hop_app_;
  HopLatencyEstimator callback_gap_;  // the median gap between callbacks (a median, like a hop)
  std::int64_t previous_callback_ns_ = 0;
  std::atomic<std::int64_t> last_callback_ns_{0}, callback_interval_ns_{0};
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  eprosima::fastdds::dds::DataReaderListener* previous_ = nullptr;
  std::atomic<bool> enabled_{false};
  std::atomic<int> in_callback_{0};
  std::atomic<std::uint64_t> callbacks_{0};
  std::size_t (*probe_)() noexcept = nullptr;
  std::atomic<std::size_t> allocations_{0};
};

class LinkLoop {
 public:
  using SensorReader = dds::Reader<amb::msg::SensorSamplePubSubType>;
  using SensorWriter = dds::ControlWriter<amb::msg::SensorSamplePubSubType>;
  using CommandReader = dds::Reader<amb::msg::ActuatorCommandPubSubType>;
  using CommandWriter = dds::ControlWriter<amb::msg::ActuatorCommandPubSubType>;
  using Log = dds::LogBatcher<amb::msg::LinkSampleBatch>;

  /// Not real-time safe (configure step: builds the channels and the wait set).
  LinkLoop(const experiment::Experiment& e, SensorReader& sensor_in, SensorWriter& sensor_out,
           CommandReader& command_in, CommandWriter& command_out, Log& log);
  ~LinkLoop();
  LinkLoop(const LinkLoop&) = delete;
  LinkLoop& operator=(const LinkLoop&) = delete;

  // Lockstep.
  /// Waits on both readers up to `timeout_ns`, then forwards and resolves whatever arrived.
  void lockstep_serve(std::int64_t timeout_ns) noexcept;
  /// Every rig step resolved and every command the shore computed accounted for.
  bool lockstep_done() const noexcept;
  std::int64_t resolved_steps() const noexcept { return resolved_; }

  // Realtime.
  /// Starts the channels' clocks and installs the reception listeners (call once, from the thread that
  /// then calls realtime_iteration(), right before the first). Not real-time safe (Fast DDS entity calls).
  void realtime_start(std::int64_t epoch_ns);
  /// Takes the listeners off the readers (end of the run; the destructor does it too).
  void realtime_stop();
  /// One pass of the backstop thread: sleep as plan_backstop says, then a release pass. Returns false once
  /// the run is over (the final sample went through and the line has been empty for 200 ms).
  /// REAL-TIME SAFE.
  bool realtime_iteration() noexcept;
  /// The receptions call it after each callback's samples: a release pass on this thread, unless another
  /// thread is making one (then that one makes another for us). REAL-TIME SAFE, never waits.
  void release_on_arrival() noexcept;
  /// How long the backstop lets a due message wait for an arrival to carry it before it releases it.
  static constexpr std::int64_t kBackstopGrace_ns = 1000000;
  /// The events still held back, into the log (end of the run). REAL-TIME SAFE.
  void flush_events() noexcept;
  /// After realtime_stop() (the counters belong to the release side while it runs).
  const PacingCounters& pacing() const noexcept { return pacing_; }
  const LoopTimingHistograms& timing() const noexcept { return snapshot_.timing; }
  /// The timing of one path's passes (0 on arrival, 1 the backstop's); timing() is both together.
  const LoopTimingHistograms& path_timing(int path) const noexcept {
    return path_timing_[static_cast<std::size_t>(path)];
  }
  /// Passes a thread left to the one that held the release side's try-lock.
  std::uint64_t passes_handed_over() const noexcept { return handed_over_.load(std::memory_order_relaxed); }
  std::int64_t wake_lead_ns() const noexcept { return lead_ns_.load(std::memory_order_relaxed); }
  std::int64_t carry_max_interval_ns() const noexcept { return carry_max_interval_ns_; }
  std::int64_t hop_compensation_ns(int direction) const noexcept;
  std::int64_t hop_reception_ns(int direction) const noexcept;
  bool compensates() const noexcept { return compensate_; }
  /// Counts allocations on the reception threads with `thread_allocations` (a test's per-thread counter).
  void set_reception_allocation_probe(std::size_t (*thread_allocations)() noexcept) noexcept;
  /// Allocations the probe saw inside the reception callbacks, and how many callbacks ran.
  std::size_t reception_allocations() const noexcept;
  std::uint64_t reception_callbacks() const noexcept;

  /// Takes a snapshot of both directions' statistics into the box (the window restarts). The loops call it
  /// every 100 ms; the app once more at the end.
  void snapshot_stats() noexcept;
  TripleBuffer<LinkSnapshot>& stats_box() noexcept { return stats_box_; }

 private:
  void log_event(std::uint32_t direction, std::uint64_t step, const link::HopFate& fate) noexcept;
  void flush_resolved() noexcept;
  void add_event(std::uint32_t direction, std::uint64_t step, std::int64_t delay_ns, bool duplicate) noexcept;

  const experiment::Experiment& e_;
  SensorReader& sensor_in_;
  SensorWriter& sensor_out_;
  CommandReader& command_in_;
  CommandWriter& command_out_;
  Log& log_;
  eprosima::fastdds::dds::WaitSet ws_;
  eprosima::fastdds::dds::ConditionSeq active_;
  amb::msg::SensorSample sm_;
  amb::msg::ActuatorCommand cm_, out_;
  amb::msg::LinkSampleEvent event_;
  std::int64_t stats_every_ = 1;
  std::int64_t next_stats_ns_ = 0;
  TripleBuffer<LinkSnapshot> stats_box_;
  LinkSnapshot snapshot_;
  // lockstep
  std::unique_ptr<link::LockstepLink> lockstep_;
  link::RigCommand rc_;
  std::int64_t resolved_ = 0, last_forwarded_ = -1, last_command_ = -1;
  bool final_seen_ = false;
  // realtime
  enum Path : int { kOnArrival = 0, kBackstop = 1 };
  void sleep_to_backstop_deadline() noexcept;
  void run_passes(Path path) noexcept;
  void release_pass(Path path) noexcept;
  std::unique_ptr<link::RealtimeChannel<amb::msg::SensorSample>> rt_up_;
  std::unique_ptr<link::RealtimeChannel<amb::msg::ActuatorCommand>> rt_dn_;
  ReleaseWake wake_;
  std::unique_ptr<Reception<amb::msg::SensorSample>> rx_up_;
  std::unique_ptr<Reception<amb::msg::ActuatorCommand>> rx_dn_;
  Reception<amb::msg::SensorSample>::Arrival arrival_up_;
  Reception<amb::msg::ActuatorCommand>::Arrival arrival_dn_;
  link::Released<amb::msg::SensorSample> rs_;
  link::Released<amb::msg::ActuatorCommand> rcmd_;
  std::int64_t period_ns_ = 0;
  std::int64_t carry_max_interval_ns_ = 0;
  HopLatencyEstimator wake_latency_;  // timed wakes: how late after the asked time (a median, like a hop)
  std::atomic<std::int64_t> lead_ns_{0};
  bool listening_ = false;
  // The release side's try-lock, the request a thread leaves when it finds it taken, and what a pass
  // publishes for the backstop's plan.
  std::atomic_flag releasing_ = ATOMIC_FLAG_INIT;
  std::atomic<bool> pass_requested_{false};
  std::atomic<std::uint64_t> handed_over_{0};
  std::atomic<std::int64_t> next_due_ns_{kNothingDue};
  std::atomic<std::int64_t> next_stats_at_ns_{0};
  std::atomic<bool> finished_{false};
  std::array<LoopTimingHistograms, 2> path_timing_{};
  struct PendingEvent {  // a LinkSampleEvent waiting until the releases due at the same time are out
    std::uint32_t direction = 0;
    std::uint64_t step = 0;
    std::int64_t delay_ns = 0;
    bool duplicate = false;
  };
  std::array<PendingEvent, 64> pending_{};
  std::size_t n_pending_ = 0;
  bool compensate_ = false;
  PacingCounters pacing_;
  bool final_sensor_released_ = false;
  std::int64_t quiet_since_ = 0;
};

}  // namespace amb::linkemu
