#pragma once
// HDF5 handles and the compound types of the sample log's records (internal to amb_monitor).
#include <hdf5.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

namespace amb::monitor::detail {

/// Turns off HDF5's own printing of its error stack (library code does not print; failures become
/// exceptions carrying HDF5's innermost message instead). Called by the sample log's constructors.
void silence_hdf5_errors();

/// Throws std::runtime_error naming the HDF5 call and HDF5's innermost error message.
[[noreturn]] void h5_fail(const char* call);

/// Throws (h5_fail) if `status` < 0.
inline void h5_check(herr_t status, const char* call) {
  if (status < 0) h5_fail(call);
}

/// Owns one HDF5 identifier and closes it with its close function (H5Fclose, H5Dclose, ...).
class H5Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Handle() = default;
  /// Throws std::runtime_error naming `call` if `id` is invalid (< 0).
  H5Handle(hid_t id, Closer closer, const char* call) : id_(id), closer_(closer) {
    if (id_ < 0) h5_fail(call);
  }
  ~H5Handle() { reset(); }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  H5Handle(H5Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  H5Handle& operator=(H5Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset() {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

/// The native HDF5 type of a scalar C++ type.
template <typename T>
hid_t native_type();
template <>
inline hid_t native_type<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
inline hid_t native_type<std::int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
inline hid_t native_type<std::uint32_t>() {
  return H5T_NATIVE_UINT32;
}
template <>
inline hid_t native_type<std::int64_t>() {
  return H5T_NATIVE_INT64;
}
template <>
inline hid_t native_type<std::uint64_t>() {
  return H5T_NATIVE_UINT64;
}
template <>
inline hid_t native_type<std::uint8_t>() {
  return H5T_NATIVE_UINT8;
}

// Compound types of the records (member names = field names of records.hpp).
H5Handle sensor_type();
H5Handle command_type();
H5Handle truth_type();
H5Handle rig_status_type();
H5Handle controller_status_type();
H5Handle link_stats_type();
H5Handle link_sample_type();
H5Handle event_type();

}  // namespace amb::monitor::detail
