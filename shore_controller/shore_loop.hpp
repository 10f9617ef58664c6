#pragma once
// The shore's per-sample body, apart from its lifecycle (shore_app.hpp): one controller update per sensor
// sample, the command back through the cable, the log, the counters. REAL-TIME SAFE throughout (no
// allocation, lock, exception or log line; tests/loops/shore_loop_test.cpp counts allocations around it).
// The housekeeping thread reads the counters and the recent update times without stopping the loop.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include "amb/idl/amb_types.h"
#include "amb/idl/amb_typesPubSubTypes.h"
#include "core/control/controller.hpp"
#include "core/control/periodic_forecast.hpp"
#include "core/dds/control_writer.hpp"
#include "core/dds/log_batcher.hpp"
#include "core/dds/participant.hpp"
#include "core/experiment/experiment.hpp"
#include "core/safety/shore_sync.hpp"
#include "core/util/latency_histogram.hpp"
#include "core/util/triple_buffer.hpp"

namespace amb::shore {

/// What the loop counts; the housekeeping thread publishes it as ControllerStatus at 10 Hz.
struct ShoreCounters {
  std::uint64_t step = 0;  // the step of the last sample answered
  std::uint64_t updates = 0;
  std::uint64_t rejected_samples = 0;
  std::uint64_t saturated_updates = 0;
  std::uint64_t failed_command_writes = 0;
  double max_update_s = 0.0;
  std::int64_t measured_loop_delay_steps = -1;  // the last sample's step - 1 - the from_step that acted
  std::uint64_t delay_departures = 0;           // samples whose measured loop delay was not the design's
  bool final_answered = false;                  // the experiment's last sample has been answered
  bool synchronized = false;                    // the commands say kCommandSynchronized (safety/shore_sync)
  std::uint64_t samples_on_fallback = 0;        // samples that say the rig's fallback acted before them
  std::uint64_t forecast_commands = 0;          // commands that carried a forecast ([realtime] forecast_steps)
  std::uint64_t periodic_forecasts = 0;         // of them, forecast as the revolution before
};

class ShoreLoop {
 public:
  using SensorReader = dds::Reader<amb::msg::SensorSamplePubSubType>;
  using CommandWriter = dds::ControlWriter<amb::msg::ActuatorCommandPubSubType>;
  using Log = dds::LogBatcher<amb::msg::ShoreLogBatch>;
  static constexpr std::size_t kUpdateWindow = 1024;
  /// The longest revolution the periodic forecast covers, in samples (4096: down to 88 rpm at 6 kHz).
  static constexpr std::size_t kPeriodicHistory = 4096;

  /// Not real-time safe (configure step). The controller must be active before serve() is called.
  ShoreLoop(const experiment::Experiment& e, control::Controller& controller, SensorReader& sensor,
            CommandWriter& command, Log& log);

  /// Answers every sample that has arrived (the caller waits on the reader in between). Returns the
  /// number answered.
  int serve() noexcept;
  /// One sample: the controller's update and the command it gives. `received_ns` (CLOCK_MONOTONIC, 0:
  /// unknown) is when Fast DDS received it: the loop's wake-up latency is measured from there.
  void answer(const amb::msg::SensorSample& sm, std::int64_t received_ns = 0) noexcept;
  /// Hands the timing histograms to the housekeeping thread (every 100 ms from the loop). REAL-TIME SAFE.
  void publish_timing() noexcept { timing_box_.write(timing_); }
  TripleBuffer<LoopTimingHistograms>& timing_box() noexcept { return timing_box_; }
  const LoopTimingHistograms& timing() const noexcept { return timing_; }

  const ShoreCounters& counters() const noexcept { return counters_; }
  TripleBuffer<ShoreCounters>& counters_box() noexcept { return box_; }
  /// The median of the last kUpdateWindow update times; any thread (a relaxed read of the loop's window).
  double median_update_s() const noexcept;

 private:
  const experiment::Experiment& e_;
  control::Controller& controller_;
  SensorReader& sensor_;
  CommandWriter& command_;
  Log& log_;
  bool lockstep_;
  amb::msg::SensorSample sm_;
  amb::msg::ActuatorCommand cm_;
  control::ControllerInput in_;
  control::ControllerOutput out_;
  control::ControllerInput blind_in_;  // the samples the uplink lost (safety::answer_blind)
  safety::ShoreSync sync_;
  std::unique_ptr<control::PeriodicForecast> periodic_;  // [realtime] forecast = "periodic"
  ShoreCounters counters_;
  TripleBuffer<ShoreCounters> box_;
  LoopTimingHistograms timing_;
  TripleBuffer<LoopTimingHistograms> timing_box_;
  std::int64_t next_timing_ns_ = 0;
  std::array<std::atomic<float>, kUpdateWindow> recent_update_s_{};
  std::atomic<std::uint64_t> recent_count_{0};
};

}  // namespace amb::shore
