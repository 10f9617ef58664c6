#pragma once
// The writer of a control-path topic (SensorSample, ActuatorCommand) as a loop uses it:
//
//   realtime:  a best-effort write straight from the loop (control_realtime: allocation-free over UDP,
//              never waits; tests/dds/control_write_alloc_test.cpp).
//   lockstep:  the write is reliable (control_lockstep: no sample of the simulated-time pipeline may be
//              lost), and a reliable Fast DDS 2.9 write allocates (about 10 times per SensorSample, in the
//              StatefulWriter) and can wait for acknowledgements. So the loop only copies the sample into
//              the preallocated ring of a BatchPublisher (Overflow::kWait: lockstep loses nothing) and its
//              thread makes the write, in order.
//
//   dds::ControlWriter<amb::msg::SensorSamplePubSubType> sensor(dp, dds::kSensorTopic, e.mode);
//   sensor.write(sample);                          // the loop: REAL-TIME SAFE in both modes
//   sensor.drain(10 s); sensor.writer().wait_acknowledged(...);   // end of the run
#include <chrono>
#include <memory>
#include <string>

#include "core/dds/app.hpp"
#include "core/dds/batch_publisher.hpp"
#include "core/dds/participant.hpp"

namespace amb::dds {

template <typename PubSubType>
class ControlWriter {
 public:
  using Sample = typename PubSubType::type;
  /// Lockstep keeps up to this many samples queued for the thread (a loop delay of up to that many
  /// samples in flight without the loop waiting for a slot).
  static constexpr std::size_t kLockstepSlots = 256;

  /// Configure step. `mode` is the experiment's ("lockstep" or "realtime").
  ControlWriter(Participant& p, const std::string& topic, const std::string& mode)
      : writer_(p, topic, control_profile(mode)) {
    if (mode == "lockstep") {
      queue_ = std::make_unique<BatchPublisher<Sample>>([this](const Sample& s) { return writer_.write(s); },
                                                        Overflow::kWait, kLockstepSlots);
    }
  }
  ControlWriter(const ControlWriter&) = delete;
  ControlWriter& operator=(const ControlWriter&) = delete;

  /// REAL-TIME SAFE (see above). False if the sample could not be written (realtime) or queued.
  bool write(const Sample& s) noexcept { return queue_ ? queue_->push(s) : writer_.write(s); }

  /// Lockstep: waits until the thread has handed every queued sample to DDS. Not real-time safe.
  bool drain(std::chrono::milliseconds timeout) { return !queue_ || queue_->drain(timeout); }
  /// Samples the thread could not write (lockstep; 0 in realtime).
  std::uint64_t write_failures() const noexcept { return queue_ ? queue_->write_failures() : 0; }

  int matched() const { return writer_.matched(); }
  bool wait_matched(int n, std::chrono::milliseconds timeout) const {
    return writer_.wait_matched(n, timeout);
  }
  Writer<PubSubType>& writer() noexcept { return writer_; }

 private:
  Writer<PubSubType> writer_;
  std::unique_ptr<BatchPublisher<Sample>> queue_;  // lockstep only; declared after writer_: stops first
};

}  // namespace amb::dds
