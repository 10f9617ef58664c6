// The real card: ComediDevice through comedilib. Not run on a card here (there is none on the build
// machines); compiled, linked, and its failure to open a missing device is tested.
#include <cstdlib>

#include "core/hardware/comedi_device.hpp"

namespace amb::hardware {

namespace {

class ComedilibDevice final : public ComediDevice {
 public:
  ~ComedilibDevice() override {
    if (calibration_ != nullptr) comedi_cleanup_calibration(calibration_);
    if (dev_ != nullptr) comedi_close(dev_);
  }

  bool open(const std::string& path) override {
    dev_ = comedi_open(path.c_str());
    if (dev_ == nullptr) return false;
    if (char* cal = comedi_get_default_calibration_path(dev_)) {
      calibration_ = comedi_parse_calibration_file(cal);  // null: the card has not been calibrated
      std::free(cal);
    }
    return true;
  }
  std::string error() const override { return comedi_strerror(comedi_errno()); }
  int n_subdevices() override { return comedi_get_n_subdevices(dev_); }
  int subdevice_type(unsigned s) override { return comedi_get_subdevice_type(dev_, s); }
  int subdevice_flags(unsigned s) override { return comedi_get_subdevice_flags(dev_, s); }
  int n_channels(unsigned s) override { return comedi_get_n_channels(dev_, s); }
  int find_range(unsigned s, unsigned c, double lo, double hi) override {
    return comedi_find_range(dev_, s, c, UNIT_volt, lo, hi);
  }
  bool range(unsigned s, unsigned c, unsigned r, comedi_range& out) override {
    const comedi_range* p = comedi_get_range(dev_, s, c, r);
    if (p == nullptr) return false;
    out = *p;
    return true;
  }
  lsampl_t maxdata(unsigned s, unsigned c) override { return comedi_get_maxdata(dev_, s, c); }
  bool softcal(unsigned s, unsigned c, unsigned r, comedi_conversion_direction d,
               comedi_polynomial_t& out) override {
    return calibration_ != nullptr && comedi_get_softcal_converter(s, c, r, d, calibration_, &out) == 0;
  }
  int dio_config(unsigned s, unsigned c, unsigned d) override { return comedi_dio_config(dev_, s, c, d); }
  int data_read(unsigned s, unsigned c, unsigned r, unsigned a, lsampl_t* data) noexcept override {
    return comedi_data_read(dev_, s, c, r, a, data);
  }
  int data_write(unsigned s, unsigned c, unsigned r, unsigned a, lsampl_t data) noexcept override {
    return comedi_data_write(dev_, s, c, r, a, data);
  }
  int dio_read(unsigned s, unsigned c, unsigned* bit) noexcept override {
    return comedi_dio_read(dev_, s, c, bit);
  }
  int dio_write(unsigned s, unsigned c, unsigned bit) noexcept override {
    return comedi_dio_write(dev_, s, c, bit);
  }

 private:
  comedi_t* dev_ = nullptr;
  comedi_calibration_t* calibration_ = nullptr;
};

}  // namespace

std::unique_ptr<ComediDevice> make_comedilib_device() { return std::make_unique<ComedilibDevice>(); }

}  // namespace amb::hardware
