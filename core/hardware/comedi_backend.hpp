#pragma once
// `[hardware] kind = "comedi"`: the rig's plant is a DAQ card (National Instruments and the other cards of
// the Linux Comedi drivers) read and written each sample through comedilib, behind the ComediDevice seam.
//
//   configure(): opens hardware.device; checks every subdevice's type and every mapped channel; finds the
//                bipolar input and output ranges; takes the card's polynomial calibration where it has one
//                (calibration = "auto" and SDF_SOFT_CALIBRATED), else the linear conversion of the range;
//                writes 0 V to every command channel and drives the amplifier-enable output low.
//                ConfigError naming the key and the value for each failure, before anything moves.
//   measure(k):  comedi_data_read of every sensor channel (mapped by [hardware.sensors]) to volts; a raw
//                value at either end of the range, or a reading beyond the rig's sensor range, is clipped
//                and flagged saturated; the speed and keyphasor from the encoder counter or the
//                once-per-revolution pulse (rotation.hpp).
//   step(u):     u clipped to the amplifier range (NaN/Inf -> 0), converted and written to the mapped
//                outputs; the first step drives the amplifier enable high (the rig is in control).
//   zero_outputs() and the destructor: 0 V on every output, amplifier enable low (a DAC holds its last
//                value when the process dies, so the enable line is what makes the exit safe).
// A failed read or write sets health().fault (latched) with the call named: the rig's cue for its safe state.
// Not run on a card here: the tests drive it through a fake ComediDevice.
#include <memory>
#include <vector>

#include "core/experiment/hardware_settings.hpp"
#include "core/hardware/comedi_device.hpp"
#include "core/hardware/rotation.hpp"
#include "core/plant/plant.hpp"

namespace amb::hardware {

/// One channel's conversion between raw samples and volts.
struct ComediConversion {
  bool polynomial = false;  // the card's calibration (else the range's linear conversion)
  comedi_polynomial_t poly{};
  comedi_range range{};
  lsampl_t maxdata = 0;
  unsigned range_index = 0;
  /// REAL-TIME SAFE (comedilib's conversion functions are arithmetic).
  double to_volts(lsampl_t raw) const noexcept;
  lsampl_t from_volts(double volts) const noexcept;
};

class ComediBackend : public plant::PlantBackend {
 public:
  ComediBackend(plant::PlantInfo info, experiment::ComediSettings settings,
                std::unique_ptr<ComediDevice> device);
  ~ComediBackend() override;

  void configure() override;
  const plant::PlantInfo& info() const override { return info_; }
  /// Outputs to zero, amplifier disabled, step 0. Not real-time safe.
  void reset() override;
  void measure(plant::Measurement& out) noexcept override;
  plant::StepStatus step(const ChannelVector& command_V) noexcept override;
  void truth(plant::Truth& out) const noexcept override;
  std::int64_t current_step() const noexcept override { return k_; }
  const plant::BackendHealth& health() const noexcept override { return health_; }
  void zero_outputs() noexcept override;
  /// The rig does not drive the speed through the card: nothing to brake. Real-time safe.
  void spin_down(double /*rate_rad_s2*/) noexcept override {}
  /// The enable line low and the DACs at 0 V from now on, for good (the landing's last phase; the inputs
  /// are still read, so the rig watches the rotor settle). Real-time safe.
  void amplifiers_off(double /*ramp_s*/) noexcept override {
    amplifiers_off_ = true;
    zero_outputs();
  }
  bool has_plant_truth() const noexcept override { return false; }
  const char* last_error() const noexcept override { return health_.fault_reason; }

  const ComediConversion& input_conversion(std::size_t rig_channel) const { return in_[rig_channel]; }
  const ComediConversion& output_conversion(std::size_t rig_channel) const { return out_[rig_channel]; }
  bool amplifier_enabled() const noexcept { return enabled_; }

 private:
  ComediConversion conversion(const std::string& key, unsigned subdevice, unsigned channel, double range_V,
                              comedi_conversion_direction direction);
  void check_subdevice(const std::string& key, int subdevice, std::initializer_list<int> types,
                       const char* what);
  void fail(const char* reason) noexcept;

  plant::PlantInfo info_;
  experiment::ComediSettings s_;
  std::unique_ptr<ComediDevice> dev_;
  unsigned aref_ = AREF_GROUND;
  std::vector<ComediConversion> in_, out_;
  EncoderRotation encoder_;
  PulseRotation pulse_;
  plant::BackendHealth health_;
  ChannelVector sensor_V_;
  bool saturated_ = false;
  double speed_ = 0.0, angle_ = 0.0;
  std::int64_t k_ = 0;
  bool configured_ = false, enabled_ = false;
  bool amplifiers_off_ = false;  // the landing switched the amplifier off: step() never enables it again
};

}  // namespace amb::hardware
