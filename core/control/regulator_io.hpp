#pragma once
// What the constant-speed and the differential regulator (regulator_controller.hpp, dre_controller.hpp) do
// alike around their observer: the commands in flight over the loop delay, the commands sent (to correct
// the prediction when the rig reports that the coils held another command, as the TPF does,
// tpf_controller.hpp), and the sensors taken through the one acceptance rule and the TPF's notch.
//
// configure() allocates; everything else is REAL-TIME SAFE (no allocation, no exceptions).
#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "core/control/biquad.hpp"
#include "core/control/controller.hpp"

namespace amb::control {

class RegulatorIo {
 public:
  /// m channels, L commands in flight.
  void configure(int m, int L);
  void reset() noexcept;

  /// The correction of the prediction for the interval before this sample: delta = what the coils held -
  /// what the prediction assumed (from the applied voltages, else from the reported from_step and the
  /// commands sent). False when there is nothing to correct.
  bool applied_delta(const ControllerInput& in, Eigen::VectorXd& delta) noexcept;

  /// The sensors through accept_sensor_value and the notch into y (m); a bit per rejected channel.
  std::uint32_t read_sensors(const ControllerInput& in, const Biquad& notch, double limit, Eigen::VectorXd& y,
                             bool& rejected) noexcept;

  /// u[k - L], the command the plant gets over this sample.
  auto oldest() const noexcept { return buffer_.col(head_); }
  /// u[k - L + j], j = 0 .. L - 1 (the full predictor's commands in flight).
  auto in_flight(int j) const noexcept { return buffer_.col((head_ + j) % L_); }
  /// Sends u for sample `step`: it takes the oldest slot, which the prediction assumes for this sample.
  void push(const Eigen::VectorXd& u, std::int64_t step) noexcept;

 private:
  static constexpr std::int64_t kHistory = 512;
  int L_ = 1;
  Eigen::MatrixXd buffer_;   ///< m x L ring: column head_ holds u[k-L]
  Eigen::MatrixXd history_;  ///< m x kHistory ring of the commands sent
  Eigen::VectorXd assumed_;
  std::vector<std::int64_t> buffer_step_, history_step_;
  std::vector<BiquadState> notch_z_;
  std::int64_t assumed_step_ = -1;
  int head_ = 0;
  ChannelVector last_good_y_{};
};

}  // namespace amb::control
