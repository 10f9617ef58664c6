// HDF5 sample log (layout in sample_log.hpp).
#include "core/monitor/sample_log.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <cstddef>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "core/monitor/h5_types.hpp"
#include "core/util/error.hpp"

namespace amb::monitor {

const char* stream_name(Stream s) {
  switch (s) {
    case Stream::kSensorSubsea:
      return "sensor_subsea";
    case Stream::kSensorShore:
      return "sensor_shore";
    case Stream::kCommandShore:
      return "command_shore";
    case Stream::kCommandSubsea:
      return "command_subsea";
    case Stream::kTruth:
      return "truth";
    case Stream::kRigStatus:
      return "rig_status";
    case Stream::kControllerStatus:
      return "controller_status";
    case Stream::kLinkStats:
      return "link_stats";
    case Stream::kLinkSample:
      return "link_sample";
    case Stream::kEvents:
      return "events";
    case Stream::kLanding:
      return "landing";
  }
  return "?";
}

namespace {

using detail::h5_check;
using detail::H5Handle;

constexpr int kFormatVersion = 1;
constexpr const char* kFormatName = "amb-sample-log";

constexpr std::array<Stream, kStreamCount> kAllStreams = {
    Stream::kSensorSubsea, Stream::kSensorShore, Stream::kCommandShore,     Stream::kCommandSubsea,
    Stream::kTruth,        Stream::kRigStatus,   Stream::kControllerStatus, Stream::kLinkStats,
    Stream::kLinkSample,   Stream::kEvents,      Stream::kLanding};

/// The memory (= file) compound type of a stream's record, and its size.
H5Handle stream_type(Stream s) {
  switch (s) {
    case Stream::kSensorSubsea:
    case Stream::kSensorShore:
      return detail::sensor_type();
    case Stream::kCommandShore:
    case Stream::kCommandSubsea:
      return detail::command_type();
    case Stream::kTruth:
    case Stream::kLanding:
      return detail::truth_type();
    case Stream::kRigStatus:
      return detail::rig_status_type();
    case Stream::kControllerStatus:
      return detail::controller_status_type();
    case Stream::kLinkStats:
      return detail::link_stats_type();
    case Stream::kLinkSample:
      return detail::link_sample_type();
    case Stream::kEvents:
      return detail::event_type();
  }
  return {};
}

std::size_t record_size(Stream s) {
  switch (s) {
    case Stream::kSensorSubsea:
    case Stream::kSensorShore:
      return sizeof(SensorRecord);
    case Stream::kCommandShore:
    case Stream::kCommandSubsea:
      return sizeof(CommandRecord);
    case Stream::kTruth:
    case Stream::kLanding:
      return sizeof(TruthRecord);
    case Stream::kRigStatus:
      return sizeof(RigStatusRecord);
    case Stream::kControllerStatus:
      return sizeof(ControllerStatusRecord);
    case Stream::kLinkStats:
      return sizeof(LinkStatsRecord);
    case Stream::kLinkSample:
      return sizeof(LinkSampleRecord);
    case Stream::kEvents:
      return sizeof(EventRecord);
  }
  return 0;
}

// ---- attributes -------------------------------------------------------------------------------------

H5Handle string_type(std::size_t size) {
  H5Handle t(H5Tcopy(H5T_C_S1), H5Tclose, "H5Tcopy");
  h5_check(H5Tset_size(t.get(), std::max<std::size_t>(size, 1)), "H5Tset_size");
  h5_check(H5Tset_strpad(t.get(), H5T_STR_NULLTERM), "H5Tset_strpad");
  h5_check(H5Tset_cset(t.get(), H5T_CSET_UTF8), "H5Tset_cset");
  return t;
}

void write_string_attr(hid_t obj, const char* name, const std::string& value) {
  H5Handle type = string_type(value.size() + 1);
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
  H5Handle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                "H5Acreate2");
  std::vector<char> buf(value.size() + 1, '\0');
  std::copy(value.begin(), value.end(), buf.begin());
  h5_check(H5Awrite(attr.get(), type.get(), buf.data()), "H5Awrite");
}

template <typename T>
void write_scalar_attr(hid_t obj, const char* name, T value) {
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
  const hid_t type = detail::native_type<T>();
  H5Handle attr(H5Acreate2(obj, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose, "H5Acreate2");
  h5_check(H5Awrite(attr.get(), type, &value), "H5Awrite");
}

void write_string_array_attr(hid_t obj, const char* name, const std::vector<std::string>& values) {
  std::size_t width = 1;
  for (const auto& v : values) width = std::max(width, v.size() + 1);
  H5Handle type = string_type(width);
  const hsize_t n = values.size();
  H5Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose, "H5Screate_simple");
  H5Handle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                "H5Acreate2");
  std::vector<char> buf(std::max<std::size_t>(values.size(), 1) * width, '\0');
  for (std::size_t i = 0; i < values.size(); ++i)
    std::copy(values[i].begin(), values[i].end(), &buf[i * width]);
  h5_check(H5Awrite(attr.get(), type.get(), buf.data()), "H5Awrite");
}

bool has_attr(hid_t obj, const char* name) { return H5Aexists(obj, name) > 0; }

std::string read_string_attr(hid_t obj, const char* name) {
  if (!has_attr(obj, name)) return {};
  H5Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose, "H5Aopen");
  H5Handle ftype(H5Aget_type(attr.get()), H5Tclose, "H5Aget_type");
  if (H5Tget_class(ftype.get()) != H5T_STRING || H5Tis_variable_str(ftype.get()) > 0) return {};
  const std::size_t size = H5Tget_size(ftype.get());
  H5Handle mtype = string_type(size);
  std::vector<char> buf(size + 1, '\0');
  h5_check(H5Aread(attr.get(), mtype.get(), buf.data()), "H5Aread");
  return std::string(buf.data(), ::strnlen(buf.data(), size));
}

template <typename T>
T read_scalar_attr(hid_t obj, const char* name, T fallback) {
  if (!has_attr(obj, name)) return fallback;
  H5Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose, "H5Aopen");
  T value{};
  h5_check(H5Aread(attr.get(), detail::native_type<T>(), &value), "H5Aread");
  return value;
}

std::vector<std::string> read_string_array_attr(hid_t obj, const char* name) {
  std::vector<std::string> out;
  if (!has_attr(obj, name)) return out;
  H5Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose, "H5Aopen");
  H5Handle ftype(H5Aget_type(attr.get()), H5Tclose, "H5Aget_type");
  H5Handle space(H5Aget_space(attr.get()), H5Sclose, "H5Aget_space");
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  const std::size_t width = H5Tget_size(ftype.get());
  if (n <= 0) return out;
  H5Handle mtype = string_type(width);
  std::vector<char> buf(static_cast<std::size_t>(n) * width, '\0');
  h5_check(H5Aread(attr.get(), mtype.get(), buf.data()), "H5Aread");
  for (hssize_t i = 0; i < n; ++i) {
    const char* p = &buf[static_cast<std::size_t>(i) * width];
    out.emplace_back(p, ::strnlen(p, width));
  }
  return out;
}

// ---- windows and config ------------------------------------------------------------------------------

struct WindowRow {
  std::array<char, 64> label{};
  double t0_s = 0.0;
  double t1_s = 0.0;
  std::uint8_t judged = 1;  // absent in logs written before it existed: stays 1 when read
};

H5Handle window_type() {
  H5Handle t(H5Tcreate(H5T_COMPOUND, sizeof(WindowRow)), H5Tclose, "H5Tcreate");
  H5Handle label = string_type(64);
  h5_check(H5Tinsert(t.get(), "label", offsetof(WindowRow, label), label.get()), "H5Tinsert");
  h5_check(H5Tinsert(t.get(), "t0_s", offsetof(WindowRow, t0_s), H5T_NATIVE_DOUBLE), "H5Tinsert");
  h5_check(H5Tinsert(t.get(), "t1_s", offsetof(WindowRow, t1_s), H5T_NATIVE_DOUBLE), "H5Tinsert");
  h5_check(H5Tinsert(t.get(), "judged", offsetof(WindowRow, judged), H5T_NATIVE_UINT8), "H5Tinsert");
  return t;
}

void write_metadata(hid_t file, const LogMetadata& m) {
  H5Handle root(H5Gopen2(file, "/", H5P_DEFAULT), H5Gclose, "H5Gopen2");
  const hid_t g = root.get();
  write_string_attr(g, "format", kFormatName);
  write_scalar_attr<std::int32_t>(g, "format_version", kFormatVersion);
  write_string_attr(g, "name", m.name);
  write_string_attr(g, "rig", m.rig);
  write_string_attr(g, "mode", m.mode);
  write_scalar_attr<double>(g, "sample_rate_hz", m.sample_rate_hz);
  write_scalar_attr<double>(g, "duration_s", m.duration_s);
  write_scalar_attr<double>(g, "configured_delay_s", m.configured_delay_s);
  write_scalar_attr<std::int64_t>(g, "loop_steps", m.loop_steps);
  write_scalar_attr<std::int64_t>(g, "cable_loop_steps",
                                  m.cable_loop_steps >= 0 ? m.cable_loop_steps : m.loop_steps);
  write_scalar_attr<std::int64_t>(g, "jitter_budget_steps", m.jitter_budget_steps);
  write_scalar_attr<std::int64_t>(g, "watchdog_steps", m.watchdog_steps);
  write_scalar_attr<std::int64_t>(g, "forecast_steps", m.forecast_steps);
  write_scalar_attr<std::int64_t>(g, "fallback", m.fallback ? 1 : 0);
  write_scalar_attr<std::uint64_t>(g, "expected_steps", m.expected_steps);
  write_string_array_attr(g, "channel_names", m.channel_names);
  write_scalar_attr<double>(g, "clearance_m", m.clearance_m);
  write_string_attr(g, "displacement_unit", m.displacement_unit);
  write_scalar_attr<double>(g, "sensor_gain_V_per_unit", m.sensor_gain_V_per_unit);

  std::vector<WindowRow> rows(m.windows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    set_event_text(rows[i].label, m.windows[i].label);
    rows[i].t0_s = m.windows[i].t0_s;
    rows[i].t1_s = m.windows[i].t1_s;
    rows[i].judged = m.windows[i].judged ? 1 : 0;
  }
  H5Handle wtype = window_type();
  const hsize_t n = rows.size();
  H5Handle wspace(H5Screate_simple(1, &n, nullptr), H5Sclose, "H5Screate_simple");
  H5Handle wset(H5Dcreate2(file, "windows", wtype.get(), wspace.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                H5Dclose, "H5Dcreate2(windows)");
  if (n > 0)
    h5_check(H5Dwrite(wset.get(), wtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()), "H5Dwrite");

  H5Handle ctype = string_type(m.config_toml.size() + 1);
  H5Handle cspace(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
  H5Handle cset(H5Dcreate2(file, "config_resolved_toml", ctype.get(), cspace.get(), H5P_DEFAULT, H5P_DEFAULT,
                           H5P_DEFAULT),
                H5Dclose, "H5Dcreate2(config_resolved_toml)");
  std::vector<char> cbuf(m.config_toml.size() + 1, '\0');
  std::copy(m.config_toml.begin(), m.config_toml.end(), cbuf.begin());
  h5_check(H5Dwrite(cset.get(), ctype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, cbuf.data()), "H5Dwrite");
}

LogMetadata read_metadata(hid_t file) {
  LogMetadata m;
  H5Handle root(H5Gopen2(file, "/", H5P_DEFAULT), H5Gclose, "H5Gopen2");
  const hid_t g = root.get();
  m.name = read_string_attr(g, "name");
  m.rig = read_string_attr(g, "rig");
  m.mode = read_string_attr(g, "mode");
  m.sample_rate_hz = read_scalar_attr<double>(g, "sample_rate_hz", 0.0);
  m.duration_s = read_scalar_attr<double>(g, "duration_s", 0.0);
  m.configured_delay_s = read_scalar_attr<double>(g, "configured_delay_s", 0.0);
  m.loop_steps = read_scalar_attr<std::int64_t>(g, "loop_steps", 0);
  m.cable_loop_steps = read_scalar_attr<std::int64_t>(g, "cable_loop_steps", m.loop_steps);
  m.jitter_budget_steps = read_scalar_attr<std::int64_t>(g, "jitter_budget_steps", 0);
  m.watchdog_steps = read_scalar_attr<std::int64_t>(g, "watchdog_steps", -1);
  m.forecast_steps = read_scalar_attr<std::int64_t>(g, "forecast_steps", 0);
  m.fallback = read_scalar_attr<std::int64_t>(g, "fallback", 0) != 0;
  m.expected_steps = read_scalar_attr<std::uint64_t>(g, "expected_steps", 0);
  m.channel_names = read_string_array_attr(g, "channel_names");
  m.clearance_m = read_scalar_attr<double>(g, "clearance_m", 0.0);
  m.displacement_unit = read_string_attr(g, "displacement_unit");
  m.sensor_gain_V_per_unit = read_scalar_attr<double>(g, "sensor_gain_V_per_unit", 0.0);

  if (H5Lexists(file, "windows", H5P_DEFAULT) > 0) {
    H5Handle wset(H5Dopen2(file, "windows", H5P_DEFAULT), H5Dclose, "H5Dopen2(windows)");
    H5Handle space(H5Dget_space(wset.get()), H5Sclose, "H5Dget_space");
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    if (n > 0) {
      std::vector<WindowRow> rows(static_cast<std::size_t>(n));
      H5Handle wtype = window_type();
      h5_check(H5Dread(wset.get(), wtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()), "H5Dread");
      for (const auto& r : rows) {
        m.windows.push_back({std::string(r.label.data(), ::strnlen(r.label.data(), r.label.size())), r.t0_s,
                             r.t1_s, r.judged != 0});
      }
    }
  }
  if (H5Lexists(file, "config_resolved_toml", H5P_DEFAULT) > 0) {
    H5Handle cset(H5Dopen2(file, "config_resolved_toml", H5P_DEFAULT), H5Dclose, "H5Dopen2");
    H5Handle ftype(H5Dget_type(cset.get()), H5Tclose, "H5Dget_type");
    const std::size_t size = H5Tget_size(ftype.get());
    H5Handle mtype = string_type(size);
    std::vector<char> buf(size + 1, '\0');
    h5_check(H5Dread(cset.get(), mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), "H5Dread");
    m.config_toml.assign(buf.data(), ::strnlen(buf.data(), size));
  }
  return m;
}

}  // namespace

// ---- writer -----------------------------------------------------------------------------------------

namespace {

/// One stream's dataset and its in-memory buffer of at most `capacity` records.
struct StreamBuffer {
  H5Handle dataset;
  H5Handle type;
  std::size_t record_bytes = 0;
  std::size_t capacity = 0;
  std::vector<std::byte> buffer;  // capacity * record_bytes, allocated once
  std::size_t buffered = 0;
  std::uint64_t written = 0;

  void write_buffer() {
    if (buffered == 0) return;
    const hsize_t new_size = written + buffered;
    h5_check(H5Dset_extent(dataset.get(), &new_size), "H5Dset_extent");
    H5Handle file_space(H5Dget_space(dataset.get()), H5Sclose, "H5Dget_space");
    const hsize_t start = written;
    const hsize_t count = buffered;
    h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, &start, nullptr, &count, nullptr),
             "H5Sselect_hyperslab");
    H5Handle mem_space(H5Screate_simple(1, &count, nullptr), H5Sclose, "H5Screate_simple");
    h5_check(
        H5Dwrite(dataset.get(), type.get(), mem_space.get(), file_space.get(), H5P_DEFAULT, buffer.data()),
        "H5Dwrite");
    written = new_size;
    buffered = 0;
  }
};

}  // namespace

struct SampleLogWriter::Impl {
  std::string path;
  H5Handle file;
  std::array<StreamBuffer, kStreamCount> streams;

  template <typename R>
  void append(Stream s, const R& r) {
    assert(file.valid() && "SampleLogWriter used after close()");
    if (!file.valid()) return;  // after close(): nothing to write to
    StreamBuffer& b = streams[static_cast<std::size_t>(s)];
    assert(b.record_bytes == sizeof(R) && "record type does not match the stream");
    std::memcpy(b.buffer.data() + b.buffered * sizeof(R), &r, sizeof(R));
    if (++b.buffered == b.capacity) b.write_buffer();
  }
};

SampleLogWriter::SampleLogWriter(const std::string& path, const LogMetadata& meta,
                                 const SampleLogOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (options.chunk_records == 0) throw ConfigError("SampleLogWriter: chunk_records = 0: must be > 0");
  if (options.deflate_level < 0 || options.deflate_level > 9) {
    throw ConfigError("SampleLogWriter: deflate_level = " + std::to_string(options.deflate_level) +
                      ": must be in [0, 9]");
  }
  impl_->path = path;
  detail::silence_hdf5_errors();
  hid_t f = H5I_INVALID_HID;
  // HDF5's metadata cache, fixed in size. The chunk index of every stream (a version 1 B-tree, the
  // format that HDF5 1.8 readers and older MATLAB releases open) gains a node per 64 chunks. The cache
  // keeps nodes until it is full, and holds each in memory at about 9 times the on-disk size it counts.
  // With the default adaptive cache (1 MiB initially) the writer's memory rose by 12 MiB over 22 minutes
  // of 12 kHz data before it levelled off. 128 KiB holds the working set of the ten streams (the root and
  // the current leaf of each index, the object headers) with room to spare, and memory is flat from the
  // first minute (bench/monitor_bench.cpp). The newer chunk indexes (libver 1.10) would not grow either,
  // but a file of that format that a killed monitor leaves behind cannot be opened without h5clear.
  if (options.metadata_cache_bytes < (16 << 10)) {
    throw ConfigError("SampleLogWriter: metadata_cache_bytes = " +
                      std::to_string(options.metadata_cache_bytes) + ": must be at least 16384");
  }
  H5Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "H5Pcreate(H5P_FILE_ACCESS)");
  H5AC_cache_config_t mdc{};
  mdc.version = H5AC__CURR_CACHE_CONFIG_VERSION;
  h5_check(H5Pget_mdc_config(fapl.get(), &mdc), "H5Pget_mdc_config");
  mdc.set_initial_size = true;
  mdc.initial_size = options.metadata_cache_bytes;
  mdc.min_size = options.metadata_cache_bytes;
  mdc.max_size = options.metadata_cache_bytes;
  mdc.incr_mode = H5C_incr__off;
  mdc.flash_incr_mode = H5C_flash_incr__off;
  mdc.decr_mode = H5C_decr__off;
  h5_check(H5Pset_mdc_config(fapl.get(), &mdc), "H5Pset_mdc_config");
  H5E_BEGIN_TRY { f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()); }
  H5E_END_TRY;
  if (f < 0) throw ConfigError("sample log " + path + ": cannot create the HDF5 file");
  impl_->file = H5Handle(f, H5Fclose, "H5Fcreate");
  write_metadata(f, meta);

  for (Stream s : kAllStreams) {
    StreamBuffer& b = impl_->streams[static_cast<std::size_t>(s)];
    b.type = stream_type(s);
    b.record_bytes = record_size(s);
    b.capacity = options.chunk_records;
    b.buffer.resize(b.capacity * b.record_bytes);
    const hsize_t zero = 0;
    const hsize_t unlimited = H5S_UNLIMITED;
    H5Handle space(H5Screate_simple(1, &zero, &unlimited), H5Sclose, "H5Screate_simple");
    H5Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "H5Pcreate");
    const hsize_t chunk = options.chunk_records;
    h5_check(H5Pset_chunk(dcpl.get(), 1, &chunk), "H5Pset_chunk");
    if (options.deflate_level > 0) {
      h5_check(H5Pset_shuffle(dcpl.get()), "H5Pset_shuffle");
      h5_check(H5Pset_deflate(dcpl.get(), static_cast<unsigned>(options.deflate_level)), "H5Pset_deflate");
    }
    // No chunk cache: whole chunks are written at once from our own buffer, so caching them again would
    // only hold memory (a partial chunk left by flush() is read back once when it is completed).
    H5Handle dapl(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose, "H5Pcreate(H5P_DATASET_ACCESS)");
    h5_check(H5Pset_chunk_cache(dapl.get(), 0, 0, H5D_CHUNK_CACHE_W0_DEFAULT), "H5Pset_chunk_cache");
    b.dataset = H5Handle(
        H5Dcreate2(f, stream_name(s), b.type.get(), space.get(), H5P_DEFAULT, dcpl.get(), dapl.get()),
        H5Dclose, "H5Dcreate2");
  }
  h5_check(H5Fflush(f, H5F_SCOPE_GLOBAL), "H5Fflush");
}

SampleLogWriter::~SampleLogWriter() {
  try {
    close();
  } catch (...) {
    // A destructor must not throw; the data already flushed stays readable.
  }
}

SampleLogWriter::SampleLogWriter(SampleLogWriter&&) noexcept = default;
SampleLogWriter& SampleLogWriter::operator=(SampleLogWriter&&) noexcept = default;

void SampleLogWriter::append(Stream s, const SensorRecord& r) {
  assert(s == Stream::kSensorSubsea || s == Stream::kSensorShore);
  impl_->append(s, r);
}
void SampleLogWriter::append(Stream s, const CommandRecord& r) {
  assert(s == Stream::kCommandShore || s == Stream::kCommandSubsea);
  impl_->append(s, r);
}
void SampleLogWriter::append(Stream s, const TruthRecord& r) {
  assert(s == Stream::kTruth || s == Stream::kLanding);
  impl_->append(s, r);
}
void SampleLogWriter::append(Stream s, const RigStatusRecord& r) {
  assert(s == Stream::kRigStatus);
  impl_->append(s, r);
}
void SampleLogWriter::append(Stream s, const ControllerStatusRecord& r) {
  assert(s == Stream::kControllerStatus);
  impl_->append(s, r);
}
void SampleLogWriter::append(Stream s, const LinkStatsRecord& r) {
  assert(s == Stream::kLinkStats);
  impl_->append(s, r);
}
void SampleLogWriter::append(Stream s, const LinkSampleRecord& r) {
  assert(s == Stream::kLinkSample);
  impl_->append(s, r);
}
void SampleLogWriter::append(Stream s, const EventRecord& r) {
  assert(s == Stream::kEvents);
  impl_->append(s, r);
}

std::uint64_t SampleLogWriter::count(Stream s) const {
  const StreamBuffer& b = impl_->streams[static_cast<std::size_t>(s)];
  return b.written + b.buffered;
}

std::size_t SampleLogWriter::metadata_cache_bytes() const {
  if (!impl_ || !impl_->file.valid()) return 0;
  std::size_t max_size = 0, min_clean = 0, current = 0;
  int entries = 0;
  h5_check(H5Fget_mdc_size(impl_->file.get(), &max_size, &min_clean, &current, &entries), "H5Fget_mdc_size");
  return current;
}

void SampleLogWriter::flush() {
  if (!impl_ || !impl_->file.valid()) return;
  for (auto& b : impl_->streams) b.write_buffer();
  h5_check(H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL), "H5Fflush");
}

void SampleLogWriter::close() {
  if (!impl_ || !impl_->file.valid()) return;
  flush();
  for (auto& b : impl_->streams) {
    b.dataset.reset();
    b.type.reset();
    b.buffer = {};
  }
  impl_->file.reset();
}

bool SampleLogWriter::is_open() const { return impl_ && impl_->file.valid(); }
const std::string& SampleLogWriter::path() const { return impl_->path; }

// ---- reader -----------------------------------------------------------------------------------------

struct SampleLogReader::Impl {
  std::string path;
  H5Handle file;
  std::array<H5Handle, kStreamCount> datasets;
  std::array<H5Handle, kStreamCount> types;
  std::array<std::uint64_t, kStreamCount> counts{};

  template <typename R>
  void read(Stream s, std::uint64_t first, std::span<R> out) const {
    const auto i = static_cast<std::size_t>(s);
    assert(record_size(s) == sizeof(R) && "record type does not match the stream");
    if (out.empty()) return;
    if (first + out.size() > counts[i]) {
      throw std::out_of_range("SampleLogReader::read: rows " + std::to_string(first) + " + " +
                              std::to_string(out.size()) + " beyond " + stream_name(s) + " (" +
                              std::to_string(counts[i]) + " rows)");
    }
    read_rows(i, types[i].get(), first, out.size(), out.data());
  }

  /// Rows [first, first + count) of stream i's dataset into `out`, as memory type `mtype` (a compound
  /// with some of the members converts only those).
  void read_rows(std::size_t i, hid_t mtype, std::uint64_t first, std::size_t rows, void* out) const {
    H5Handle file_space(H5Dget_space(datasets[i].get()), H5Sclose, "H5Dget_space");
    const hsize_t start = first;
    const hsize_t count = rows;
    h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, &start, nullptr, &count, nullptr),
             "H5Sselect_hyperslab");
    H5Handle mem_space(H5Screate_simple(1, &count, nullptr), H5Sclose, "H5Screate_simple");
    h5_check(H5Dread(datasets[i].get(), mtype, mem_space.get(), file_space.get(), H5P_DEFAULT, out),
             "H5Dread");
  }

  template <typename R>
  std::vector<R> read_all(Stream s) const {
    std::vector<R> out(counts[static_cast<std::size_t>(s)]);
    if (out.empty()) return out;
    read<R>(s, 0, std::span<R>(out));
    return out;
  }
};

SampleLogReader::SampleLogReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  detail::silence_hdf5_errors();
  hid_t f = H5I_INVALID_HID;
  H5E_BEGIN_TRY { f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT); }
  H5E_END_TRY;
  if (f < 0) throw ConfigError("sample log " + path + ": cannot open as an HDF5 file");
  impl_->file = H5Handle(f, H5Fclose, "H5Fopen");
  {
    H5Handle root(H5Gopen2(f, "/", H5P_DEFAULT), H5Gclose, "H5Gopen2");
    if (read_string_attr(root.get(), "format") != kFormatName) {
      throw ConfigError("sample log " + path + ": not an amb sample log (root attribute format != \"" +
                        kFormatName + "\")");
    }
  }
  for (Stream s : kAllStreams) {
    const auto i = static_cast<std::size_t>(s);
    if (H5Lexists(f, stream_name(s), H5P_DEFAULT) <= 0) {
      if (s == Stream::kLanding) continue;  // a log written before the rig landed: no landing rows
      throw ConfigError("sample log " + path + ": dataset /" + stream_name(s) + " is missing");
    }
    impl_->datasets[i] = H5Handle(H5Dopen2(f, stream_name(s), H5P_DEFAULT), H5Dclose, "H5Dopen2");
    impl_->types[i] = stream_type(s);
    H5Handle space(H5Dget_space(impl_->datasets[i].get()), H5Sclose, "H5Dget_space");
    impl_->counts[i] = static_cast<std::uint64_t>(H5Sget_simple_extent_npoints(space.get()));
  }
}

SampleLogReader::~SampleLogReader() = default;
SampleLogReader::SampleLogReader(SampleLogReader&&) noexcept = default;
SampleLogReader& SampleLogReader::operator=(SampleLogReader&&) noexcept = default;

LogMetadata SampleLogReader::metadata() const { return read_metadata(impl_->file.get()); }
std::uint64_t SampleLogReader::count(Stream s) const { return impl_->counts[static_cast<std::size_t>(s)]; }

std::vector<SensorRecord> SampleLogReader::sensor(Stream s) const {
  assert(s == Stream::kSensorSubsea || s == Stream::kSensorShore);
  return impl_->read_all<SensorRecord>(s);
}
std::vector<CommandRecord> SampleLogReader::command(Stream s) const {
  assert(s == Stream::kCommandShore || s == Stream::kCommandSubsea);
  return impl_->read_all<CommandRecord>(s);
}
std::vector<TruthRecord> SampleLogReader::truth() const {
  return impl_->read_all<TruthRecord>(Stream::kTruth);
}
std::vector<TruthRecord> SampleLogReader::landing() const {
  return impl_->read_all<TruthRecord>(Stream::kLanding);
}
std::vector<RigStatusRecord> SampleLogReader::rig_status() const {
  return impl_->read_all<RigStatusRecord>(Stream::kRigStatus);
}
std::vector<ControllerStatusRecord> SampleLogReader::controller_status() const {
  return impl_->read_all<ControllerStatusRecord>(Stream::kControllerStatus);
}
std::vector<LinkStatsRecord> SampleLogReader::link_stats() const {
  return impl_->read_all<LinkStatsRecord>(Stream::kLinkStats);
}
std::vector<LinkSampleRecord> SampleLogReader::link_sample() const {
  return impl_->read_all<LinkSampleRecord>(Stream::kLinkSample);
}
std::vector<EventRecord> SampleLogReader::events() const {
  return impl_->read_all<EventRecord>(Stream::kEvents);
}

void SampleLogReader::read(Stream s, std::uint64_t first, std::span<SensorRecord> out) const {
  assert(s == Stream::kSensorSubsea || s == Stream::kSensorShore);
  impl_->read(s, first, out);
}
void SampleLogReader::read(Stream s, std::uint64_t first, std::span<CommandRecord> out) const {
  assert(s == Stream::kCommandShore || s == Stream::kCommandSubsea);
  impl_->read(s, first, out);
}
void SampleLogReader::read(std::uint64_t first, std::span<TruthRecord> out) const {
  impl_->read(Stream::kTruth, first, out);
}
void SampleLogReader::read(std::uint64_t first, std::span<LinkSampleRecord> out) const {
  impl_->read(Stream::kLinkSample, first, out);
}

void SampleLogReader::read_sequence(Stream s, std::uint64_t first, std::span<std::uint64_t> out,
                                    bool by_apply_step) const {
  const char* member = nullptr;
  switch (s) {
    case Stream::kSensorSubsea:
    case Stream::kSensorShore:
    case Stream::kTruth:
      member = "step";
      break;
    case Stream::kCommandShore:
    case Stream::kCommandSubsea:
      member = by_apply_step ? "apply_step" : "from_step";
      break;
    default:
      throw std::invalid_argument(std::string("SampleLogReader::read_sequence: stream ") + stream_name(s) +
                                  " has no sequence number");
  }
  const auto i = static_cast<std::size_t>(s);
  if (out.empty()) return;
  if (first + out.size() > impl_->counts[i]) {
    throw std::out_of_range(std::string("SampleLogReader::read_sequence: rows beyond ") + stream_name(s));
  }
  // A compound memory type with the one member: HDF5 converts only that field.
  H5Handle mtype(H5Tcreate(H5T_COMPOUND, sizeof(std::uint64_t)), H5Tclose, "H5Tcreate");
  h5_check(H5Tinsert(mtype.get(), member, 0, H5T_NATIVE_UINT64), "H5Tinsert");
  impl_->read_rows(i, mtype.get(), first, out.size(), out.data());
}

void SampleLogReader::read_truth_timing(std::uint64_t first, std::span<TruthTiming> out) const {
  const auto i = static_cast<std::size_t>(Stream::kTruth);
  if (out.empty()) return;
  if (first + out.size() > impl_->counts[i]) {
    throw std::out_of_range("SampleLogReader::read_truth_timing: rows beyond truth");
  }
  // Only the members the file has: HDF5 leaves the others as they are in `out` (the defaults).
  H5Handle ftype(H5Dget_type(impl_->datasets[i].get()), H5Tclose, "H5Dget_type");
  H5Handle mtype(H5Tcreate(H5T_COMPOUND, sizeof(TruthTiming)), H5Tclose, "H5Tcreate");
  const auto member = [&](const char* name, std::size_t offset, hid_t type) {
    if (H5Tget_member_index(ftype.get(), name) >= 0)
      h5_check(H5Tinsert(mtype.get(), name, offset, type), "H5Tinsert");
  };
  member("step", offsetof(TruthTiming, step), H5T_NATIVE_UINT64);
  member("time_s", offsetof(TruthTiming, time_s), H5T_NATIVE_DOUBLE);
  member("applied_from_step", offsetof(TruthTiming, applied_from_step), H5T_NATIVE_UINT64);
  member("applied_apply_step", offsetof(TruthTiming, applied_apply_step), H5T_NATIVE_UINT64);
  member("newest_from_step", offsetof(TruthTiming, newest_from_step), H5T_NATIVE_UINT64);
  member("wake_late_ns", offsetof(TruthTiming, wake_late_ns), H5T_NATIVE_INT64);
  member("rig_mode", offsetof(TruthTiming, rig_mode), H5T_NATIVE_UINT32);
  std::fill(out.begin(), out.end(), TruthTiming{});
  impl_->read_rows(i, mtype.get(), first, out.size(), out.data());
}

void SampleLogReader::for_each_truth_timing(std::size_t block_records,
                                            const std::function<void(const TruthTiming&)>& f) const {
  const std::uint64_t n = count(Stream::kTruth);
  // The timing members are 48 bytes a row: a larger block than the whole records' costs little.
  std::vector<TruthTiming> rows(
      static_cast<std::size_t>(std::min<std::uint64_t>(n, std::max<std::size_t>(block_records, 1))));
  for (std::uint64_t first = 0; first < n; first += rows.size()) {
    const auto m = static_cast<std::size_t>(std::min<std::uint64_t>(rows.size(), n - first));
    read_truth_timing(first, std::span<TruthTiming>(rows.data(), m));
    for (std::size_t i = 0; i < m; ++i) f(rows[i]);
  }
}

bool SampleLogReader::has_member(Stream s, const char* member) const {
  H5Handle ftype(H5Dget_type(impl_->datasets[static_cast<std::size_t>(s)].get()), H5Tclose, "H5Dget_type");
  return H5Tget_member_index(ftype.get(), member) >= 0;
}

// ---- completeness -----------------------------------------------------------------------------------

SequenceTracker::SequenceTracker(std::uint64_t first, std::uint64_t expected_count)
    : first_(first), expected_count_(expected_count) {
  if (expected_count_ > 0) seen_.assign(expected_count_, false);
}

void SequenceTracker::add(std::uint64_t seq) {
  // UINT64_MAX marks "none" (a lockstep rig step before any command arrived): not a sequence number.
  if (seq < first_ || seq == std::numeric_limits<std::uint64_t>::max()) return;
  const std::uint64_t i = seq - first_;
  if (expected_count_ > 0 && i >= expected_count_) return;
  if (i >= seen_.size()) seen_.resize(std::max<std::uint64_t>(i + 1, seen_.size() * 3 / 2), false);
  if (seen_[i]) {
    ++duplicates_;
  } else {
    seen_[i] = true;
    ++logged_;
  }
  highest_ = any_ ? std::max(highest_, i) : i;
  any_ = true;
}

Completeness SequenceTracker::result() const {
  Completeness c;
  c.expected = expected_count_ > 0 ? expected_count_ : (any_ ? highest_ + 1 : 0);
  c.logged = logged_;
  c.duplicates = duplicates_;
  c.missing = c.expected - c.logged;
  bool in_gap = false;
  for (std::uint64_t i = 0; i < c.expected; ++i) {
    const bool missing = !seen_[i];
    if (missing && !in_gap) ++c.gaps;
    in_gap = missing;
  }
  return c;
}

Completeness completeness_of_sequence(std::span<const std::uint64_t> seq, std::uint64_t first,
                                      std::uint64_t expected_count) {
  SequenceTracker t(first, expected_count);
  for (std::uint64_t k : seq) t.add(k);
  return t.result();
}

namespace {
template <typename R, typename F>
Completeness completeness_by(std::span<const R> records, std::uint64_t expected_count, F seq_of) {
  std::vector<std::uint64_t> seq;
  seq.reserve(records.size());
  for (const R& r : records) seq.push_back(seq_of(r));
  return completeness_of_sequence(seq, 0, expected_count);
}
}  // namespace

Completeness completeness(std::span<const SensorRecord> records, std::uint64_t expected_count) {
  return completeness_by(records, expected_count, [](const SensorRecord& r) { return r.step; });
}
Completeness completeness(std::span<const CommandRecord> records, std::uint64_t expected_count) {
  return completeness_by(records, expected_count, [](const CommandRecord& r) { return r.from_step; });
}
Completeness completeness(std::span<const TruthRecord> records, std::uint64_t expected_count) {
  return completeness_by(records, expected_count, [](const TruthRecord& r) { return r.step; });
}

}  // namespace amb::monitor
