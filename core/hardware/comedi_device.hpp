#pragma once
// The seam between the Comedi backend and comedilib: the handful of device calls the backend makes, so that
// tests drive the backend through a fake card (tests/hardware/comedi_backend_test.cpp) and amb-rig through
// comedilib (make_comedilib_device, comedilib_device.cpp). The conversions between raw samples and volts are
// comedilib's pure functions (comedi_to_physical / comedi_from_physical on the card's calibration polynomial,
// comedi_to_phys / comedi_from_phys on the range), called directly by the backend on every path.
//
// Setup calls may allocate; the sample calls (data_read, data_write, dio_read, dio_write) are one ioctl
// each on a real card: REAL-TIME SAFE in the sense of the rig loop (no allocation, no exception, bounded).
#include <comedilib.h>

#include <memory>
#include <string>

namespace amb::hardware {

class ComediDevice {
 public:
  virtual ~ComediDevice() = default;
  /// comedi_open. False when it fails (error() says why).
  virtual bool open(const std::string& path) = 0;
  /// comedi_strerror(comedi_errno()) of the last failed call.
  virtual std::string error() const = 0;
  virtual int n_subdevices() = 0;
  /// comedi_get_subdevice_type (COMEDI_SUBD_AI, ...), -1 on error.
  virtual int subdevice_type(unsigned subdevice) = 0;
  /// comedi_get_subdevice_flags (SDF_SOFT_CALIBRATED, ...), -1 on error.
  virtual int subdevice_flags(unsigned subdevice) = 0;
  virtual int n_channels(unsigned subdevice) = 0;
  /// comedi_find_range in volts: the smallest range containing [min_V, max_V], -1 if none.
  virtual int find_range(unsigned subdevice, unsigned channel, double min_V, double max_V) = 0;
  /// comedi_get_range. False on error.
  virtual bool range(unsigned subdevice, unsigned channel, unsigned range, comedi_range& out) = 0;
  virtual lsampl_t maxdata(unsigned subdevice, unsigned channel) = 0;
  /// The card's software calibration for one channel and range: comedi_get_default_calibration_path,
  /// comedi_parse_calibration_file, comedi_get_softcal_converter. False when the card has none.
  virtual bool softcal(unsigned subdevice, unsigned channel, unsigned range,
                       comedi_conversion_direction direction, comedi_polynomial_t& out) = 0;
  /// comedi_dio_config (COMEDI_INPUT / COMEDI_OUTPUT). Negative on error.
  virtual int dio_config(unsigned subdevice, unsigned channel, unsigned direction) = 0;

  // The sample path. Each returns a negative value on error, as comedilib does.
  virtual int data_read(unsigned subdevice, unsigned channel, unsigned range, unsigned aref,
                        lsampl_t* data) noexcept = 0;
  virtual int data_write(unsigned subdevice, unsigned channel, unsigned range, unsigned aref,
                         lsampl_t data) noexcept = 0;
  virtual int dio_read(unsigned subdevice, unsigned channel, unsigned* bit) noexcept = 0;
  virtual int dio_write(unsigned subdevice, unsigned channel, unsigned bit) noexcept = 0;
};

/// The comedilib implementation (closes the device and frees the calibration when destroyed).
std::unique_ptr<ComediDevice> make_comedilib_device();

}  // namespace amb::hardware
