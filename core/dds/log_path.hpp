#pragma once
// A producer's log path in one object (amb-rig, amb-shore, amb-link): the reliable writer of its log-batch
// topic (QoS profile log_batch), the BatchPublisher whose thread makes the writes, and the LogBatcher the
// loop appends to. Declared in that order, so that the batcher goes first and the publisher's thread has
// stopped before the writer is deleted.
//
//   dds::LogPath<amb::msg::RigLogBatchPubSubType> log(dp, dds::kRigLogTopic, rig_id, e.mode);  // configure
//   log.batcher().append<0>(now, fill); log.batcher().flush_due(now);   // the loop (REAL-TIME SAFE)
//   log.finish("amb-rig"); log.writer().wait_acknowledged(30 s);        // end of the run
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdint>
#include <string>

#include "core/dds/app.hpp"
#include "core/dds/batch_publisher.hpp"
#include "core/dds/log_batcher.hpp"
#include "core/dds/participant.hpp"

namespace amb::dds {

/// Realtime loops drop a batch rather than wait; lockstep waits and loses nothing.
inline Overflow overflow_for_mode(const std::string& mode) {
  return mode == "lockstep" ? Overflow::kWait : Overflow::kDrop;
}

template <typename PubSubType>
class LogPath {
 public:
  using Batch = typename PubSubType::type;

  /// Configure step: creates the writer, starts the publisher's thread. `mode` is the experiment's
  /// ("lockstep" or "realtime"), see overflow_for_mode().
  LogPath(Participant& p, const std::string& topic, std::uint32_t rig_id, const std::string& mode)
      : writer_(p, topic, log_batch_profile(p)),
        publisher_([this](const Batch& b) { return writer_.write(b); }, overflow_for_mode(mode)),
        batcher_(rig_id, [this](const Batch& b) { return publisher_.push(b); }) {}
  LogPath(const LogPath&) = delete;
  LogPath& operator=(const LogPath&) = delete;

  LogBatcher<Batch>& batcher() noexcept { return batcher_; }
  /// Lockstep: the loop is waiting for the monitor to take the batches (the ring is full).
  bool waiting_for_reader() const noexcept { return publisher_.waiting(); }
  Writer<PubSubType>& writer() noexcept { return writer_; }

  /// The end of the run: the partial last batch, then every queued batch handed to DDS (the caller then
  /// waits for the writer's acknowledgements). Warns, naming `who`, when batches were lost: refused by a
  /// full ring or failed in DDS. Returns the number lost. Not real-time safe.
  std::uint64_t finish(const char* who) {
    batcher_.flush();
    if (!publisher_.drain(std::chrono::seconds(30)))
      spdlog::warn("{}: log batches still queued after 30 s", who);
    const std::uint64_t lost = batcher_.write_failures() + publisher_.write_failures();
    if (lost > 0) {
      spdlog::warn("{}: {} of {} log batches lost ({} refused by the full queue, {} failed in DDS)", who,
                   lost, batcher_.next_seq(), batcher_.write_failures(), publisher_.write_failures());
    }
    return lost;
  }

 private:
  Writer<PubSubType> writer_;
  BatchPublisher<Batch> publisher_;
  LogBatcher<Batch> batcher_;
};

}  // namespace amb::dds
