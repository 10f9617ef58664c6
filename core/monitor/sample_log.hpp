#pragma once
// The monitor's sample log: one HDF5 file per run, one dataset per stream (HDF5 1.10 C API).
//
// Use (amb-monitor; amb-sim the same without DDS):
//   amb::monitor::SampleLogWriter log(run_dir + "/log.h5", meta);      // meta: LogMetadata of the run
//   // for each DDS sample taken (one thread, or one mutex shared by all listeners):
//   dds::to_record(sample, record); log.append(Stream::kSensorShore, record);  // core/dds/convert.hpp
//   // once per second: log.flush();
//   log.close();
//   amb::monitor::write_run_folder(run_dir + "/log.h5", run_dir, extras);   // core/monitor/run_folder.hpp
//
// ---- File layout (readable by h5py and MATLAB without our code) -------------------------------------
//
//   /                       root group; attributes describe the run (LogMetadata):
//     @format               "amb-sample-log"        @format_version   1 (int32)
//     @name @rig @mode      strings ("rotor" | "beam", "lockstep" | "realtime")
//     @sample_rate_hz @duration_s @configured_delay_s @clearance_m @sensor_gain_V_per_unit  (float64)
//     @loop_steps (int64)   @expected_steps (uint64, 0 = unknown)
//     @cable_loop_steps @jitter_budget_steps (int64; realtime: loop_steps = cable_loop_steps +
//                           jitter_budget_steps; absent in older logs: read as loop_steps and 0)
//     @watchdog_steps @fallback (int64 both: the rig's watchdog threshold and whether its fallback was
//                           on; absent in older logs: -1 and 0)
//     @forecast_steps       (int64: realtime, the forecast each command carried, which the watchdog
//                           waits out before its threshold counts; absent: 0)
//     @displacement_unit    "m" (rotor) or "rad" (beam)
//     @channel_names        fixed-length strings, one per channel (e.g. NDEX NDEY DEX DEY)
//   /windows                compound {label: char[64], t0_s: f64, t1_s: f64}, one row per phase window
//   /config_resolved_toml   scalar string dataset: the resolved experiment config
//   /sensor_subsea /sensor_shore          SensorRecord rows
//   /command_shore /command_subsea        CommandRecord rows
//   /truth                                TruthRecord rows
//   /landing                              TruthRecord rows of the rig's landing (landing_phase > 0)
//   /rig_status /controller_status        RigStatusRecord, ControllerStatusRecord rows
//   /link_stats /link_sample              LinkStatsRecord, LinkSampleRecord rows
//   /events                               EventRecord rows (kind char[64], text char[128])
//
// Each stream dataset is one-dimensional, extendible (unlimited), chunked (4096 rows) and holds a
// compound type whose member names are the record's field names (records.hpp, = the IDL's names);
// channel arrays are H5T_ARRAY members of 8 float64, booleans uint8. So in Python
//   f = h5py.File("log.h5"); s = f["sensor_shore"][:]; s["sensor_V"][:, 0]
// gives a structured numpy array, and in MATLAB  s = h5read("log.h5", "/sensor_shore")  a struct of
// column arrays (s.sensor_V is 8 x N). Every dataset exists even when its stream stayed empty.
//
// ---- Writing ----------------------------------------------------------------------------------------
//
// append() copies the record into the stream's in-memory buffer (capacity = one chunk); a full buffer
// is written to the file as one extension of the dataset. HDF5's chunk cache is off (we write whole
// chunks) and its metadata cache is fixed at 128 KiB (SampleLogOptions::metadata_cache_bytes; why in
// sample_log.cpp), so memory stays flat however long the run: the buffers take one chunk of every
// stream (1440 bytes of records x 4096 = 5.9 MB), and monitor_bench measures VmRSS 23 MiB at 10 % and
// 27 MiB at the end of 10 minutes at 12 kHz.
// flush() writes every partly filled buffer and calls H5Fflush: a file whose writer is killed afterwards
// reads back complete up to that flush, as long as no chunk was written after it (flush once per second,
// and always after the last append). Chunks written after the last flush are not promised: HDF5 1.10
// without SWMR gives no guarantee for a file killed mid-write (in a trial, 200000 more records per
// stream written after the flush still left it readable up to the flush). SWMR would guarantee it but
// needs the HDF5 1.10 file format, which HDF5 1.8 readers, among them older MATLAB releases, cannot open.
// close() (or the destructor) flushes and closes the file; after close() appends are ignored.
// Not REAL-TIME SAFE in the strict sense: append() does not allocate, but every 4096th call on a
// stream writes a chunk to the file. Not thread-safe: the monitor's DDS listeners must share one lock.
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/experiment/phase_window.hpp"
#include "core/monitor/records.hpp"

namespace amb::monitor {

enum class Stream {
  kSensorSubsea,
  kSensorShore,
  kCommandShore,
  kCommandSubsea,
  kTruth,
  kRigStatus,
  kControllerStatus,
  kLinkStats,
  kLinkSample,
  kEvents,
  kLanding,  // TruthRecord rows of the rig's landing (rig_mode = landing): outside every judged window
};
inline constexpr int kStreamCount = 11;

/// The dataset name of a stream ("sensor_shore", ...).
const char* stream_name(Stream s);

using PhaseWindow = experiment::PhaseWindow;

/// The run's description, stored as attributes of the root group (layout above).
struct LogMetadata {
  std::string name;
  std::string rig = "rotor";      // "rotor" | "beam"
  std::string mode = "lockstep";  // "lockstep" | "realtime"
  double sample_rate_hz = 12000.0;
  double duration_s = 0.0;
  /// Configured loop delay (uplink + downlink + one computation sample), s; in lockstep
  /// loop_steps / sample_rate_hz. Compared with the measured loop delay in summary.json.
  double configured_delay_s = 0.0;
  std::int64_t loop_steps = 0;
  /// The cable alone: uplink + downlink + one computation sample. In realtime the design loop delay
  /// loop_steps adds the jitter budget to it; in lockstep both are loop_steps and the budget is 0.
  /// Negative: not set (the writer stores loop_steps).
  std::int64_t cable_loop_steps = -1;
  std::int64_t jitter_budget_steps = 0;
  /// The age of the newest valid command beyond which the rig's watchdog trips ([safety]); -1: not
  /// known (a log written before the watchdog), then the safety section reports modes but no delays.
  std::int64_t watchdog_steps = -1;
  std::int64_t forecast_steps = 0;  // [realtime] forecast_steps: the watchdog trips past watchdog_steps + this
  bool fallback = false;  // [safety] fallback: the rig's local controller was on
  /// Number of sampling steps the experiment was meant to run (steps 0 .. expected_steps - 1);
  /// 0 = unknown, then completeness counts up to the highest step seen.
  std::uint64_t expected_steps = 0;
  std::vector<std::string> channel_names;  // rotor: NDEX NDEY DEX DEY; beam: THETA
  double clearance_m = 0.0;                // minimum touchdown clearance Cmin (beam: rad)
  std::string displacement_unit = "m";     // "m" or "rad"
  /// Sensor gain, V per displacement unit (rotor: 8 mV/um = 8000 V/m). Used to turn sensor_V into a
  /// displacement when the log holds no truth stream (hardware); 0 = unknown.
  double sensor_gain_V_per_unit = 0.0;
  std::vector<PhaseWindow> windows;
  std::string config_toml;  // the resolved experiment config
};

/// Storage options of a sample log.
struct SampleLogOptions {
  std::size_t chunk_records = 4096;  // chunk size and in-memory buffer capacity of every stream
  int deflate_level = 0;             // 0: no compression; 1..9: shuffle + deflate (costs CPU)
  // HDF5's metadata cache, fixed at this size (it counts on-disk bytes). The default holds the working
  // set of every stream's chunk index, so memory stays flat however long the run (see sample_log.cpp).
  std::size_t metadata_cache_bytes = 128 << 10;
};

/// Appends records to an HDF5 sample log. Not thread-safe: call from one thread (or guard it).
class SampleLogWriter {
 public:
  /// Creates (truncates) `path` and writes the metadata. Throws amb::ConfigError if the file cannot be
  /// created (message names the path) and std::runtime_error naming the HDF5 call on other failures.
  explicit SampleLogWriter(const std::string& path, const LogMetadata& meta,
                           const SampleLogOptions& options = {});
  ~SampleLogWriter();
  SampleLogWriter(const SampleLogWriter&) = delete;
  SampleLogWriter& operator=(const SampleLogWriter&) = delete;
  SampleLogWriter(SampleLogWriter&&) noexcept;
  SampleLogWriter& operator=(SampleLogWriter&&) noexcept;

  /// Copies the record into the stream's buffer; writes a chunk when the buffer is full.
  /// The stream must match the record type (kSensorSubsea / kSensorShore for SensorRecord,
  /// kCommandShore / kCommandSubsea for CommandRecord); a mismatch is a programmer's error (assert).
  void append(Stream s, const SensorRecord& r);
  void append(Stream s, const CommandRecord& r);
  void append(Stream s, const TruthRecord& r);
  void append(Stream s, const RigStatusRecord& r);
  void append(Stream s, const ControllerStatusRecord& r);
  void append(Stream s, const LinkStatsRecord& r);
  void append(Stream s, const LinkSampleRecord& r);
  void append(Stream s, const EventRecord& r);
  // Stream implied by the type, for the streams that have one record type.
  /// A truth row, or a landing row (landing_phase set) into the landing's own dataset.
  void append(const TruthRecord& r) { append(r.landing_phase != 0 ? Stream::kLanding : Stream::kTruth, r); }
  void append(const RigStatusRecord& r) { append(Stream::kRigStatus, r); }
  void append(const ControllerStatusRecord& r) { append(Stream::kControllerStatus, r); }
  void append(const LinkStatsRecord& r) { append(Stream::kLinkStats, r); }
  void append(const LinkSampleRecord& r) { append(Stream::kLinkSample, r); }
  void append(const EventRecord& r) { append(Stream::kEvents, r); }

  /// Records appended to stream `s` so far (written or buffered).
  std::uint64_t count(Stream s) const;
  /// What HDF5's metadata cache holds now, in the on-disk bytes it counts (0 after close()).
  std::size_t metadata_cache_bytes() const;

  /// Writes all buffered records and calls H5Fflush (file readable from here on, see above).
  void flush();
  /// Flushes and closes the file. Idempotent.
  void close();
  bool is_open() const;
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The truth stream's timing members of one step (SampleLogReader::read_truth_timing).
struct TruthTiming {
  std::uint64_t step = 0;
  double time_s = 0.0;
  std::uint64_t applied_from_step = UINT64_MAX;
  std::uint64_t applied_apply_step = UINT64_MAX;
  std::uint64_t newest_from_step = UINT64_MAX;
  std::int64_t wake_late_ns = 0;
  std::uint32_t rig_mode = 0;  // amb::msg::kRigMode* (0 in a log written before the field)
};

/// Reads a sample log written by SampleLogWriter. Every read opens nothing new: the file stays open
/// (read-only) for the reader's lifetime.
class SampleLogReader {
 public:
  /// Throws amb::ConfigError if `path` is missing or is not a sample log (message names the path).
  explicit SampleLogReader(const std::string& path);
  ~SampleLogReader();
  SampleLogReader(const SampleLogReader&) = delete;
  SampleLogReader& operator=(const SampleLogReader&) = delete;
  SampleLogReader(SampleLogReader&&) noexcept;
  SampleLogReader& operator=(SampleLogReader&&) noexcept;

  LogMetadata metadata() const;
  /// Number of records in stream `s`.
  std::uint64_t count(Stream s) const;

  /// Whole streams (for tests and short runs; long runs: use the ranged reads below).
  std::vector<SensorRecord> sensor(Stream s) const;    // kSensorSubsea | kSensorShore
  std::vector<CommandRecord> command(Stream s) const;  // kCommandShore | kCommandSubsea
  std::vector<TruthRecord> truth() const;
  std::vector<TruthRecord> landing() const;  // empty when the rig did not land (or an older log)
  std::vector<RigStatusRecord> rig_status() const;
  std::vector<ControllerStatusRecord> controller_status() const;
  std::vector<LinkStatsRecord> link_stats() const;
  std::vector<LinkSampleRecord> link_sample() const;
  std::vector<EventRecord> events() const;

  /// Rows [first, first + out.size()) of stream `s` into `out` (which must fit in the stream).
  void read(Stream s, std::uint64_t first, std::span<SensorRecord> out) const;
  void read(Stream s, std::uint64_t first, std::span<CommandRecord> out) const;
  void read(std::uint64_t first, std::span<TruthRecord> out) const;
  void read(std::uint64_t first, std::span<LinkSampleRecord> out) const;
  /// The sequence numbers of rows [first, first + out.size()) of a sequenced stream: `step` of sensor
  /// and truth records, `from_step` of command records (reads only that member).
  /// Command streams: from_step, or apply_step when `by_apply_step` (a lockstep rig gets one per step).
  void read_sequence(Stream s, std::uint64_t first, std::span<std::uint64_t> out,
                     bool by_apply_step = false) const;
  /// The timing members of truth rows [first, first + out.size()) (reads only those members; members a
  /// log written before them lacks keep TruthTiming's defaults).
  void read_truth_timing(std::uint64_t first, std::span<TruthTiming> out) const;
  /// Every row's timing members in order, read `block_records` rows at a time.
  void for_each_truth_timing(std::size_t block_records, const std::function<void(const TruthTiming&)>& f) const;
  /// Whether stream `s`'s dataset has a member of that name (logs written before a field existed lack it).
  bool has_member(Stream s, const char* member) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Completeness of a sequenced stream (sensor by step, command by from_step, truth by step).
struct Completeness {
  std::uint64_t expected = 0;    // sequence numbers first .. last
  std::uint64_t logged = 0;      // distinct sequence numbers present in [first, last]
  std::uint64_t gaps = 0;        // runs of consecutive missing sequence numbers
  std::uint64_t missing = 0;     // missing sequence numbers (= expected - logged)
  std::uint64_t duplicates = 0;  // records whose sequence number was already seen
};

/// Streaming completeness: add() every record's sequence number as it is read (any order). Memory: one
/// bit per sequence number in the range.
class SequenceTracker {
 public:
  /// Range first .. first + expected_count - 1; expected_count = 0: up to the highest number seen.
  explicit SequenceTracker(std::uint64_t first = 0, std::uint64_t expected_count = 0);
  void add(std::uint64_t seq);
  Completeness result() const;

 private:
  std::uint64_t first_;
  std::uint64_t expected_count_;
  std::vector<bool> seen_;
  std::uint64_t logged_ = 0;
  std::uint64_t duplicates_ = 0;
  std::uint64_t highest_ = 0;
  bool any_ = false;
};

/// Completeness of sequence numbers `seq` (any order) against the range first .. last, where last is
/// `expected_count` - 1 + first if expected_count > 0, else the highest number seen.
Completeness completeness_of_sequence(std::span<const std::uint64_t> seq, std::uint64_t first = 0,
                                      std::uint64_t expected_count = 0);
Completeness completeness(std::span<const SensorRecord> records, std::uint64_t expected_count = 0);
Completeness completeness(std::span<const CommandRecord> records, std::uint64_t expected_count = 0);
Completeness completeness(std::span<const TruthRecord> records, std::uint64_t expected_count = 0);

}  // namespace amb::monitor
