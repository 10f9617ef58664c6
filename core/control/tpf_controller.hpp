#pragma once
// Output-feedback truncated predictor feedback (TPF), dissertation (5.5), sampled for the shore computer.
//
// The state-feedback gain K = -B' W^-1 comes from the LMI path-following (core/tpf/path_following.hpp,
// `amb-design tpf`) on a continuous design model (A, B, C) of one lateral axis (5.1.2: without gyroscopic
// coupling the x and y planes are the same plant, so one design serves both). Per axis and per sample k,
// with L the loop delay in samples (uplink + downlink + one computation sample):
//
//   y_n   = notch(y[k])                              notch at 1005 Hz on every output (5.1.2)
//   xf    = xp + M (y_n - C xp)                      Kalman filter update, M from the DARE of (Phi, Gamma, C)
//                                                    with input / output noise covariances 5e-2 / 1e-5
//   u[k]  = K e^{A L Ts} xf  -  ki q                 the truncated predictor (5.5b) and a light integrator
//   q    += Ts y_n                                   against the gravity offset (5.1.4)
//   xp    = Phi xf + Gamma u[k-L]                    prediction with the command the plant really gets now
//   buffer: u[k-L] <- sat(u[k])                      the L commands in flight (what was really sent)
//   xp   += Gamma (u[f] - u_assumed)                 when sample k says the plant held the command of sample
//                                                    f over the last interval, not the one the prediction
//                                                    assumed (a command late at the rig, one the link lost)
//
// The observer (5.5a) is driven by the delayed input u(phi(t)) = u[k-L], which the controller knows
// exactly because it sent it; the predictor e^{AD} uses D = L Ts. The integral term of the full
// predictor (the commands in flight) is what TPF truncates: only e^{AD} x is fed back, which is why the
// low-gain K of the LMI design is needed (section 4.1).
//
// Predictor::kFull keeps that term. In continuous time it is a distributed integral whose numerical
// approximation is fragile, the reason section 4.1 truncates it; sampled, it is a finite sum over the L
// commands in flight, exact for the design model:
//
//   u[k]  = K ( Phi^L xf + sum_{j=0}^{L-1} Phi^{L-1-j} Gamma u[k-L+j] )  -  ki q
//
// With disturbance_noise > 0 the observer carries a constant input disturbance d (gravity) as m more
// states, and the command cancels it where it acts: u[k] = K x_pred - d, with x_pred including the
// disturbance's own effect over the horizon (full: + K sum_i Phi^i Gamma d). Unlike the integrator, the
// estimate is predicted across the cable instead of acting on delayed errors.
//
// i.e. K applied to the model's prediction of the state at the sample where u[k] takes effect. Phi^L
// equals e^{A L Ts}, so the two predictors differ by the sum alone.
//
// update() is REAL-TIME SAFE: every vector is sized in configure(), products use noalias() on
// preallocated storage, the command buffer is a ring.
#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "core/control/biquad.hpp"
#include "core/control/controller.hpp"
#include "core/numerics/state_space.hpp"

namespace amb::control {

/// The state-feedback part as written by `amb-design tpf` (K, and the model it was designed on).
struct TpfGain {
  Eigen::MatrixXd A, B, K;                               ///< n x n, n x m, m x n
  double delay_bound_s = 0.0, alpha = 0.0, omega = 0.0;  ///< Dbar and the scalars of (4.9)
  std::string file;
};

/// Reads W-free essentials (A, B, K, Dbar, alpha, omega) from a TPF design .mat. Throws amb::ConfigError
/// naming the file and the variable.
TpfGain load_tpf_gain(const std::string& path);

struct TpfOptions {
  int loop_delay_steps = 1;  ///< L: predictor horizon L Ts and command buffer length
  double sample_time_s = 1.0 / 12000.0;
  double process_noise = 5e-2;  ///< Kalman: covariance of the noise entering with each input (V^2)
  double sensor_noise = 1e-5;   ///< Kalman: covariance of each output's noise (V^2)
  double notch_hz = 1005.0;     ///< 0: no notch
  double notch_quality = 3.0;   ///< centre / -3 dB bandwidth
  double integral_gain = 50.0;  ///< ki, V per (V s); 0: no integrator
  /// > 0: the observer also estimates a constant disturbance at each input (gravity, a bias), a random
  /// walk with this covariance per sample (V^2), and the command cancels it; 0: no such states.
  double disturbance_noise = 0.0;
  enum class Predictor { kTruncated, kFull };
  Predictor predictor = Predictor::kTruncated;  ///< truncated (5.5b) or with the commands in flight
};

/// "truncated" or "full"; throws amb::ConfigError naming controller.predictor otherwise.
TpfOptions::Predictor parse_tpf_predictor(const std::string& name);
const char* to_string(TpfOptions::Predictor p);

/// One axis, ready to run.
struct TpfAxisDesign {
  /// Discrete design model (ZOH at Ts); with disturbance_noise > 0 the m input-disturbance states are
  /// appended: Phi = [Phi0 Gamma0; 0 I], Gamma = [Gamma0; 0], C = [C0 0].
  Eigen::MatrixXd Phi, Gamma, C;
  Eigen::MatrixXd M;   ///< Kalman filter gain, n x p
  Eigen::MatrixXd Kp;  ///< K e^{A L Ts}, m x n
  /// Full predictor only (else empty): m x (L m), block j = K Phi^{L-1-j} Gamma acting on u[k-L+j].
  Eigen::MatrixXd Kb;
  double ki = 0.0;
  double Ts = 0.0;
  int L = 1;
  Biquad notch;  ///< the sensor notch (biquad.hpp); identity when off
};

/// Designs one axis from the continuous model (A, B, C) and the TPF gain K (m x n). Throws
/// amb::ConfigError for bad options (naming the field and value) and std::runtime_error if the Kalman
/// DARE fails.
TpfAxisDesign design_tpf_axis(const numerics::StateSpace& axis_model, const Eigen::MatrixXd& K,
                              const TpfOptions& options);

/// The map from one axis controller's state after an update, z = [xp (n); the L commands in flight, oldest
/// first (L m); q (p, if ki > 0)], to its next `steps` commands when no sample brings a value (the
/// observer's innovation zero, no saturation): rows i m .. i m + m - 1 give u[k+1+i]. Built by running
/// that recursion on each unit state. Not real-time.
Eigen::MatrixXd forecast_map(const TpfAxisDesign& d, int steps);

/// The axis controller as one discrete LTI system y -> u (no saturation). States: [xp (n); commands in
/// flight, oldest first (L m); q (p, if ki > 0); notch states (2 p, if on)].
numerics::StateSpace to_state_space(const TpfAxisDesign& d);

class TpfController final : public Controller {
 public:
  /// axes[i] lists the channels (sensor index = command index) of axis i, in the order of the design
  /// model's inputs and outputs; every axis runs the same design. channels: the total count.
  TpfController(TpfAxisDesign design, std::vector<std::vector<int>> axes, int channels,
                double command_limit_V, double sensor_limit_V);

  std::string name() const override { return "tpf"; }
  void configure() override;
  void activate() override;
  void update(const ControllerInput& in, ControllerOutput& out) noexcept override;
  /// The steps of zero innovation that update() takes when a sample carries no value, from the state
  /// update() left: u[k+i] = F_i [xp; the commands in flight, oldest first; q] with F of
  /// forecast_map(), one product per axis. The notch and the integrator hold.
  int forecast(int steps, std::span<double> out) noexcept override;
  int max_forecast_steps() const override { return max_forecast_; }
  void deactivate() noexcept override;
  int loop_delay_steps() const override { return d_.L; }
  int input_size() const override { return channels_; }
  int output_size() const override { return channels_; }
  std::optional<numerics::StateSpace> linear_model() const override;
  const TpfAxisDesign& design() const { return d_; }

 private:
  struct Axis {
    Eigen::VectorXd xp, xf, e, u, q;
    Eigen::MatrixXd buffer;  ///< m x L ring: column `head` holds u[k-L]
    Eigen::VectorXd y;
    std::vector<BiquadState> notch_z;
    int head = 0;
    Eigen::MatrixXd history;  ///< m x kHistory ring of the commands sent, column step % kHistory
    Eigen::VectorXd assumed;  ///< the command the last prediction assumed the plant held
    Eigen::VectorXd z, f;     ///< forecast(): the state as forecast_map() orders it, and its commands
  };
  Eigen::MatrixXd forecast_map_;  ///< forecast_map(d_, max_forecast_)
  int max_forecast_ = 0;
  static constexpr std::int64_t kHistory = 512;
  /// The from_step of each buffer column (-1: the zero command) and of each history column.
  std::vector<std::int64_t> buffer_step_, history_step_;
  std::int64_t assumed_step_ = -1;
  TpfAxisDesign d_;
  std::vector<std::vector<int>> axes_;
  int channels_;
  double command_limit_V_, sensor_limit_V_;
  std::vector<Axis> state_;
  ChannelVector last_good_y_{};
  bool active_ = false;
};

}  // namespace amb::control
