#include "core/hardware/comedi_backend.hpp"

#include <algorithm>
#include <cmath>

#include "core/hardware/sensor_truth.hpp"
#include "core/util/error.hpp"

namespace amb::hardware {

double ComediConversion::to_volts(lsampl_t raw) const noexcept {
  if (polynomial) return comedi_to_physical(raw, &poly);
  comedi_range r = range;  // comedi_to_phys takes a non-const pointer
  return comedi_to_phys(raw, &r, maxdata);
}

lsampl_t ComediConversion::from_volts(double volts) const noexcept {
  if (polynomial) return std::min(comedi_from_physical(volts, &poly), maxdata);
  comedi_range r = range;
  return comedi_from_phys(volts, &r, maxdata);
}

ComediBackend::ComediBackend(plant::PlantInfo info, experiment::ComediSettings settings,
                             std::unique_ptr<ComediDevice> device)
    : info_(std::move(info)),
      s_(std::move(settings)),
      dev_(std::move(device)),
      encoder_(std::max<std::int64_t>(s_.counts_per_rev, 1), info_.sample_time_s),
      pulse_(info_.sample_time_s) {}

ComediBackend::~ComediBackend() { zero_outputs(); }

void ComediBackend::check_subdevice(const std::string& key, int subdevice, std::initializer_list<int> types,
                                    const char* what) {
  const int n = dev_->n_subdevices();
  if (subdevice < 0 || subdevice >= n)
    throw ConfigError("hardware." + key + " = " + std::to_string(subdevice) + ": " + s_.device + " has " +
                      std::to_string(n) + " subdevices (0.." + std::to_string(n - 1) + ")");
  const int t = dev_->subdevice_type(static_cast<unsigned>(subdevice));
  if (std::find(types.begin(), types.end(), t) == types.end())
    throw ConfigError("hardware." + key + " = " + std::to_string(subdevice) + ": not " + what +
                      " subdevice of " + s_.device + " (its comedi subdevice type is " + std::to_string(t) +
                      ")");
}

ComediConversion ComediBackend::conversion(const std::string& key, unsigned subdevice, unsigned channel,
                                           double range_V, comedi_conversion_direction direction) {
  const int n = dev_->n_channels(subdevice);
  if (static_cast<int>(channel) >= n)
    throw ConfigError(key + " = " + std::to_string(channel) + ": subdevice " + std::to_string(subdevice) +
                      " of " + s_.device + " has " + std::to_string(n) + " channels");
  ComediConversion c;
  const int r = dev_->find_range(subdevice, channel, -range_V, range_V);
  if (r < 0 || !dev_->range(subdevice, channel, static_cast<unsigned>(r), c.range))
    throw ConfigError(key + " = " + std::to_string(channel) + ": the card has no range covering +-" +
                      std::to_string(range_V) + " V on this channel (hardware." +
                      (direction == COMEDI_TO_PHYSICAL ? "input_range_V" : "output_range_V") + ")");
  c.range_index = static_cast<unsigned>(r);
  c.maxdata = dev_->maxdata(subdevice, channel);
  const int flags = dev_->subdevice_flags(subdevice);
  c.polynomial = s_.calibration == "auto" && flags >= 0 && (flags & SDF_SOFT_CALIBRATED) != 0 &&
                 dev_->softcal(subdevice, channel, c.range_index, direction, c.poly);
  return c;
}

void ComediBackend::configure() {
  // Raw values at the ends of a range convert to numbers (the backend flags them), not to NaN.
  comedi_set_global_oor_behavior(COMEDI_OOR_NUMBER);
  if (!dev_->open(s_.device))
    throw ConfigError("hardware.device = \"" + s_.device + "\": cannot open: " + dev_->error() +
                      " (is the card's comedi driver loaded, and the device readable?)");
  check_subdevice("analog_input_subdevice", s_.ai_subdevice, {COMEDI_SUBD_AI}, "an analog input");
  check_subdevice("analog_output_subdevice", s_.ao_subdevice, {COMEDI_SUBD_AO}, "an analog output");
  check_subdevice("digital_subdevice", s_.digital_subdevice, {COMEDI_SUBD_DIO, COMEDI_SUBD_DO},
                  "a digital output");
  if (s_.rotation == "encoder")
    check_subdevice("counter_subdevice", s_.counter_subdevice, {COMEDI_SUBD_COUNTER}, "a counter");
  if (s_.rotation == "once_per_rev")
    check_subdevice("pulse_subdevice", s_.pulse_subdevice, {COMEDI_SUBD_DIO, COMEDI_SUBD_DI},
                    "a digital input");
  aref_ = s_.analog_reference == "common"         ? AREF_COMMON
          : s_.analog_reference == "differential" ? AREF_DIFF
          : s_.analog_reference == "other"        ? AREF_OTHER
                                                  : AREF_GROUND;
  in_.clear();
  out_.clear();
  for (std::size_t i = 0; i < s_.sensor_channels.size(); ++i)
    in_.push_back(
        conversion("hardware.sensors." + info_.sensor_channels[i], static_cast<unsigned>(s_.ai_subdevice),
                   static_cast<unsigned>(s_.sensor_channels[i]), s_.input_range_V, COMEDI_TO_PHYSICAL));
  for (std::size_t i = 0; i < s_.command_channels.size(); ++i)
    out_.push_back(
        conversion("hardware.commands." + info_.command_channels[i], static_cast<unsigned>(s_.ao_subdevice),
                   static_cast<unsigned>(s_.command_channels[i]), s_.output_range_V, COMEDI_FROM_PHYSICAL));
  const auto dig = static_cast<unsigned>(s_.digital_subdevice);
  if (dev_->n_channels(dig) <= s_.enable_channel)
    throw ConfigError("hardware.amplifier_enable_channel = " + std::to_string(s_.enable_channel) +
                      ": digital subdevice " + std::to_string(dig) + " has " +
                      std::to_string(dev_->n_channels(dig)) + " channels");
  if (dev_->subdevice_type(dig) == COMEDI_SUBD_DIO &&
      dev_->dio_config(dig, static_cast<unsigned>(s_.enable_channel), COMEDI_OUTPUT) < 0)
    throw ConfigError("hardware.amplifier_enable_channel = " + std::to_string(s_.enable_channel) +
                      ": cannot make it an output: " + dev_->error());
  if (s_.rotation == "once_per_rev" &&
      dev_->subdevice_type(static_cast<unsigned>(s_.pulse_subdevice)) == COMEDI_SUBD_DIO &&
      dev_->dio_config(static_cast<unsigned>(s_.pulse_subdevice), static_cast<unsigned>(s_.pulse_channel),
                       COMEDI_INPUT) < 0)
    throw ConfigError("hardware.pulse_channel = " + std::to_string(s_.pulse_channel) +
                      ": cannot make it an input: " + dev_->error());
  configured_ = true;
  reset();
  if (health_.fault)
    throw ConfigError(std::string("hardware.device = \"") + s_.device + "\": " + health_.fault_reason);
}

void ComediBackend::reset() {
  enabled_ = true;  // so that zero_outputs() writes the enable line
  zero_outputs();
  amplifiers_off_ = false;
  k_ = 0;
  encoder_ = EncoderRotation(std::max<std::int64_t>(s_.counts_per_rev, 1), info_.sample_time_s);
  pulse_ = PulseRotation(info_.sample_time_s);
  sensor_V_.size = in_.size();
}

void ComediBackend::fail(const char* reason) noexcept {
  if (health_.fault) return;
  health_.fault = true;
  health_.fault_reason = reason;
}

void ComediBackend::measure(plant::Measurement& out) noexcept {
  const double range = info_.sensor_limit_V;
  saturated_ = false;
  for (std::size_t i = 0; i < in_.size(); ++i) {
    lsampl_t raw = 0;
    if (dev_->data_read(static_cast<unsigned>(s_.ai_subdevice), static_cast<unsigned>(s_.sensor_channels[i]),
                        in_[i].range_index, aref_, &raw) < 0) {
      fail("comedi_data_read of a sensor channel failed");
      raw = in_[i].maxdata / 2;
    }
    const double v = in_[i].to_volts(raw);
    // At either end of the converter's range the reading is clipped by the card; beyond the rig's sensor
    // range it is not trusted by a controller: both clip and flag, as the simulated plants do.
    if (raw == 0 || raw >= in_[i].maxdata || !std::isfinite(v) || std::abs(v) > range) saturated_ = true;
    sensor_V_[i] = std::isfinite(v) ? std::clamp(v, -range, range) : 0.0;
  }
  if (s_.rotation == "encoder") {
    lsampl_t count = 0;
    if (dev_->data_read(static_cast<unsigned>(s_.counter_subdevice),
                        static_cast<unsigned>(s_.counter_channel), 0, 0, &count) < 0)
      fail("comedi_data_read of the encoder counter failed");
    encoder_.update(static_cast<std::uint32_t>(count));
    speed_ = encoder_.speed_rad_s();
    angle_ = encoder_.angle_rad();
  } else if (s_.rotation == "once_per_rev") {
    unsigned bit = 0;
    if (dev_->dio_read(static_cast<unsigned>(s_.pulse_subdevice), static_cast<unsigned>(s_.pulse_channel),
                       &bit) < 0)
      fail("comedi_dio_read of the once-per-revolution pulse failed");
    pulse_.update(k_, bit != 0);
    speed_ = pulse_.speed_rad_s();
    angle_ = pulse_.angle_rad();
  }
  if (health_.fault)
    ++health_.missing;
  else
    ++health_.frames_ok;
  out.step = k_;
  out.time_s = static_cast<double>(k_) * info_.sample_time_s;
  out.sensor_V = sensor_V_;
  out.speed_rad_s = speed_;
  out.rotor_angle_rad = angle_;
  out.saturated = saturated_;
  out.contact = false;
}

plant::StepStatus ComediBackend::step(const ChannelVector& command_V) noexcept {
  const double limit = info_.command_limit_V;
  if (health_.fault || amplifiers_off_) {
    zero_outputs();
  } else {
    for (std::size_t i = 0; i < out_.size(); ++i) {
      const double u = i < command_V.size ? command_V[i] : 0.0;
      const double clipped = std::isfinite(u) ? std::clamp(u, -limit, limit) : 0.0;
      if (dev_->data_write(static_cast<unsigned>(s_.ao_subdevice),
                           static_cast<unsigned>(s_.command_channels[i]), out_[i].range_index, aref_,
                           out_[i].from_volts(clipped)) < 0)
        fail("comedi_data_write of a command channel failed");
    }
    if (!enabled_ && !health_.fault) {
      if (dev_->dio_write(static_cast<unsigned>(s_.digital_subdevice),
                          static_cast<unsigned>(s_.enable_channel), 1) < 0)
        fail("comedi_dio_write of the amplifier enable failed");
      else
        enabled_ = true;
    }
    if (health_.fault) zero_outputs();
  }
  ++k_;
  return plant::StepStatus::kOk;
}

void ComediBackend::truth(plant::Truth& out) const noexcept {
  sensor_truth(info_, k_, sensor_V_, speed_, angle_, false, out);
}

void ComediBackend::zero_outputs() noexcept {
  if (!configured_) return;
  // The enable line first: with the amplifier off, whatever the DACs still hold drives nothing.
  if (enabled_)
    dev_->dio_write(static_cast<unsigned>(s_.digital_subdevice), static_cast<unsigned>(s_.enable_channel), 0);
  enabled_ = false;
  for (std::size_t i = 0; i < out_.size(); ++i)
    dev_->data_write(static_cast<unsigned>(s_.ao_subdevice), static_cast<unsigned>(s_.command_channels[i]),
                     out_[i].range_index, aref_, out_[i].from_volts(0.0));
}

}  // namespace amb::hardware
