#pragma once
// The log path's batching (idl/amb_types.idl, "The log path"): a producer appends the records it logs to a
// preallocated batch message from its real-time loop, and writes the message when one of its arrays is
// full or its oldest record is older than max_age (flush_due(), at a point of the loop where a write does
// not delay the control path), and at the end of the run (flush()).
//
//   dds::Writer<amb::msg::LinkSampleBatchPubSubType> w(shore, dds::kLinkLogTopic, "log");
//   dds::LogBatcher<amb::msg::LinkSampleBatch> log(rig_id, [&w](const auto& b) { return w.write(b); });
//   log.append<0>(now_ns, [&](amb::msg::LinkSampleBatch& b, std::size_t i) { b.event()[i] = event; });
//   log.flush_due(now_ns);                        // after the step's control-path writes
//   log.flush(); w.wait_acknowledged(...);        // end of the run, before announcing kStateDone
//
// A batch type has one or more "lanes": arrays that fill independently (RigLogBatch: the steps and the
// commands the rig took). BatchLayout<Batch> gives each lane's capacity and stores the counts into the
// message; every batch type has rig_id() and batch_seq() (0, 1, 2, ... per batcher: the monitor counts a
// gap as lost batches).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <type_traits>
#include <utility>

#include "amb/idl/amb_types.h"

namespace amb::dds {

/// Lanes of a batch type: kLanes, kCapacity[lane], set_counts(batch, counts). Specialized below for the
/// three log batches of idl/amb_types.idl (tests specialize it for types of their own).
template <typename Batch>
struct BatchLayout;

namespace detail {
template <typename Array>
constexpr std::size_t array_size_v = std::tuple_size_v<std::remove_cvref_t<Array>>;
}  // namespace detail

template <>
struct BatchLayout<amb::msg::RigLogBatch> {
  static constexpr std::size_t kLanes = 2;  // 0: steps (sensor[i] and truth[i]), 1: commands taken
  static constexpr std::array<std::size_t, kLanes> kCapacity{amb::msg::kLogBatchCapacity,
                                                             amb::msg::kLogBatchCommandCapacity};
  static void set_counts(amb::msg::RigLogBatch& b, const std::array<std::uint32_t, kLanes>& n) noexcept {
    b.step_count(n[0]);
    b.command_count(n[1]);
  }
};
static_assert(detail::array_size_v<decltype(std::declval<amb::msg::RigLogBatch&>().sensor())> ==
                      amb::msg::kLogBatchCapacity &&
                  detail::array_size_v<decltype(std::declval<amb::msg::RigLogBatch&>().truth())> ==
                      amb::msg::kLogBatchCapacity &&
                  detail::array_size_v<decltype(std::declval<amb::msg::RigLogBatch&>().command())> ==
                      amb::msg::kLogBatchCommandCapacity,
              "idl/amb_types.idl: RigLogBatch's arrays must have the capacities its constants say");

template <>
struct BatchLayout<amb::msg::ShoreLogBatch> {
  static constexpr std::size_t kLanes = 2;  // 0: samples taken, 1: commands written
  static constexpr std::array<std::size_t, kLanes> kCapacity{amb::msg::kLogBatchCapacity,
                                                             amb::msg::kLogBatchCapacity};
  static void set_counts(amb::msg::ShoreLogBatch& b, const std::array<std::uint32_t, kLanes>& n) noexcept {
    b.sensor_count(n[0]);
    b.command_count(n[1]);
  }
};
static_assert(detail::array_size_v<decltype(std::declval<amb::msg::ShoreLogBatch&>().sensor())> ==
                      amb::msg::kLogBatchCapacity &&
                  detail::array_size_v<decltype(std::declval<amb::msg::ShoreLogBatch&>().command())> ==
                      amb::msg::kLogBatchCapacity,
              "idl/amb_types.idl: ShoreLogBatch's arrays must hold kLogBatchCapacity entries");

template <>
struct BatchLayout<amb::msg::LinkSampleBatch> {
  static constexpr std::size_t kLanes = 1;
  static constexpr std::array<std::size_t, kLanes> kCapacity{amb::msg::kLinkBatchCapacity};
  static void set_counts(amb::msg::LinkSampleBatch& b, const std::array<std::uint32_t, kLanes>& n) noexcept {
    b.event_count(n[0]);
  }
};
static_assert(detail::array_size_v<decltype(std::declval<amb::msg::LinkSampleBatch&>().event())> ==
                  amb::msg::kLinkBatchCapacity,
              "idl/amb_types.idl: LinkSampleBatch's array must hold kLinkBatchCapacity entries");

template <typename Batch>
class LogBatcher {
 public:
  using Layout = BatchLayout<Batch>;
  static constexpr std::size_t kLanes = Layout::kLanes;
  /// Publishes one batch; false when it could not (the batch is then lost, and its batch_seq skipped).
  using WriteFn = std::function<bool(const Batch&)>;
  /// Realtime: records wait at most this long for their batch to fill (the monitor's live view lags by it).
  static constexpr std::int64_t kDefaultMaxAge_ns = 20'000'000;

  /// Allocates the batch message. Not real-time safe.
  LogBatcher(std::uint32_t rig_id, WriteFn write, std::int64_t max_age_ns = kDefaultMaxAge_ns)
      : batch_(std::make_unique<Batch>()), write_(std::move(write)), max_age_ns_(max_age_ns) {
    batch_->rig_id(rig_id);
  }

  /// Appends one record to lane `Lane`: fill(batch, i) fills entry i of that lane's arrays. REAL-TIME SAFE
  /// (no allocation, no write) as long as the caller writes full batches with flush_due(): only an append
  /// to a lane that is already full writes the batch first. Returns false if that write failed.
  template <std::size_t Lane, typename Fill>
  bool append(std::int64_t now_ns, Fill&& fill) noexcept {
    static_assert(Lane < kLanes, "no such lane in this batch type");
    const bool ok = counts_[Lane] < Layout::kCapacity[Lane] || write_batch();
    if (empty()) oldest_ns_ = now_ns;
    std::forward<Fill>(fill)(*batch_, static_cast<std::size_t>(counts_[Lane]));
    ++counts_[Lane];
    ++records_[Lane];
    return ok;
  }

  /// Writes the batch if a lane is full or its oldest record was appended max_age or more before `now_ns`.
  /// The write has the cost and the blocking of the writer's QoS. Returns false if the write failed.
  bool flush_due(std::int64_t now_ns) noexcept {
    if (empty() || (!full() && now_ns - oldest_ns_ < max_age_ns_)) return true;
    return write_batch();
  }

  /// Writes the pending records, if any (end of the run). Returns false if the write failed.
  bool flush() noexcept { return empty() || write_batch(); }

  /// A lane is at its capacity.
  bool full() const noexcept {
    for (std::size_t l = 0; l < kLanes; ++l)
      if (counts_[l] >= Layout::kCapacity[l]) return true;
    return false;
  }
  bool empty() const noexcept {
    for (std::uint32_t n : counts_)
      if (n != 0) return false;
    return true;
  }
  /// Records of lane `lane` waiting in the current batch.
  std::size_t pending(std::size_t lane) const noexcept { return counts_[lane]; }
  /// Records appended to lane `lane` since construction (written, lost or pending).
  std::uint64_t records(std::size_t lane) const noexcept { return records_[lane]; }
  std::uint64_t batches_written() const noexcept { return written_; }
  std::uint64_t write_failures() const noexcept { return failed_; }
  /// batch_seq of the next batch.
  std::uint64_t next_seq() const noexcept { return seq_; }

 private:
  bool write_batch() noexcept {
    batch_->batch_seq(seq_++);
    Layout::set_counts(*batch_, counts_);
    const bool ok = write_(*batch_);
    if (ok) {
      ++written_;
    } else {
      ++failed_;
    }
    counts_.fill(0);
    return ok;
  }

  std::unique_ptr<Batch> batch_;
  WriteFn write_;
  std::int64_t max_age_ns_;
  std::array<std::uint32_t, kLanes> counts_{};
  std::array<std::uint64_t, kLanes> records_{};
  std::int64_t oldest_ns_ = 0;
  std::uint64_t seq_ = 0;
  std::uint64_t written_ = 0;
  std::uint64_t failed_ = 0;
};

/// The reader's side: counts the batches of one producer by batch_seq. A batch_seq beyond the next one
/// expected means the batches between were lost (a reliable writer that gave up, or a writer that
/// restarted); one below it (a repeat) is counted as received and changes nothing else.
struct BatchSequenceCounter {
  std::uint64_t received = 0;
  std::uint64_t lost = 0;
  std::uint64_t next_seq = 0;
  bool count_from_first = false;  // a monitor that joined mid-run: the batches before its first are not lost to it
  bool any = false;

  void add(std::uint64_t seq) noexcept {
    if (!any && count_from_first) next_seq = seq;
    any = true;
    if (seq > next_seq) lost += seq - next_seq;
    if (seq >= next_seq) next_seq = seq + 1;
    ++received;
  }
};

}  // namespace amb::dds
