#pragma once
// Exact delay margins of the AMB loop (amb-design margin): the largest loop delay a controller holds,
// computed from eigenvalues rather than bounded.
//
// 1. The sampled loop. The plant P (ZOH at Ts, sensor V out, command V in, D = 0) and a discrete
//    controller K are closed through a loop delay of d samples (the command computed from sample k is
//    applied over [t_{k+d}, t_{k+d+1}), closed_loop.hpp), which adds d*m delay states. The loop delay
//    margin is the largest d such that the closed loop is Schur for every delay 1..d; the first unstable
//    delay is reported with it. The controller may be the same for every d ("fixed": built once for the
//    experiment's delay while the cable varies) or rebuilt for each d ("matched": a predictor designed for
//    the actual cable), which is why it is passed as a function of d.
//
//    Output sensitivity with the delay: y = P z^-d u + w at the sensor, u = K y (K carries its own sign,
//    e.g. the PID's u = -(...)), so
//        S_o(z) = (I - z^-d P(z) K(z))^-1,    |S|max = max over f in [0, f_Nyquist] of sigma_max(S_o(e^{j 2
//        pi f Ts})),
//    the stability-margin measure of ISO 14839-3 (zones in core/monitor/standards.hpp). The frequency
//    responses P(e^{jwTs}), K(e^{jwTs}) come from a complex Schur form computed once per system.
//
// 2. The continuous state-feedback delay system of the truncated predictor feedback (TPF): the input-delay
//    plant (4.1) x'(t) = A x(t) + B u(t - D) under the TPF law (4.5) / (5.5b) u(t) = K e^{AD} x(t):
//        x'(t) = A x(t) + B K e^{AD} x(t - D),     det(s I - A - B K e^{AD} e^{-sD}) = 0.
//    Its rightmost characteristic roots, and the first delay where they cross the imaginary axis, come from
//    numerics::scan_dde_delays (core/numerics/dde_roots.hpp: Chebyshev collocation of the infinitesimal
//    generator, then Newton on the determinant) with A0 = A, A1(D) = B K e^{AD}.
//    The first delay where the rightmost real part reaches 0 is the exact delay margin of the
//    state-feedback TPF, to compare with the LMI bound Dbar of (4.9).
//
// Cable length: a loop delay of d samples is one computation sample plus the two directions of the
// cable, (d - 1) Ts / 2 each way; the length is that delay times velocity_factor * c (the inverse of
// link::propagation_delay_s, core/link/delay_profile.hpp).
#include <Eigen/Dense>
#include <complex>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "core/numerics/dde_roots.hpp"
#include "core/numerics/state_space.hpp"

namespace amb::control {

// ------------------------------------------------------------------------------------------------------
// Sampled loop

struct SensitivityOptions {
  int grid_points = 1500;                    ///< log-spaced frequencies in [lowest, Nyquist], plus f = 0
  double lowest_fraction_of_nyquist = 1e-5;  ///< lowest grid frequency / f_Nyquist
  int refined_peaks = 4;                     ///< local maxima refined by golden-section search
  int refine_iterations = 40;                ///< golden-section steps per peak
};

struct SensitivityPeak {
  double peak = std::numeric_limits<double>::quiet_NaN();          ///< max sigma_max(S_o), linear
  double frequency_hz = std::numeric_limits<double>::quiet_NaN();  ///< where it occurs
  double peak_db() const;                                          ///< 20 log10(peak)
};

/// S_o(e^{j 2 pi f Ts}) = (I - e^{-j 2 pi f d Ts} P K)^-1 for the discrete plant and controller (same Ts,
/// plant D = 0; std::invalid_argument otherwise). Throws std::runtime_error where e^{j 2 pi f Ts} is a
/// pole of P or K (the loop gain is infinite there and S_o = 0 in the limit).
Eigen::MatrixXcd output_sensitivity_matrix(const numerics::StateSpace& plant,
                                           const numerics::StateSpace& controller, int loop_delay_steps,
                                           double frequency_hz);

/// |S|max over [0, Nyquist]: the dense log grid of `options`, the frequencies `extra_hz` (for example
/// the angles of lightly damped closed-loop poles, where narrow peaks sit), then golden-section search
/// around the largest local maxima. Meaningful for a stable loop only. Frequencies where P or K has a
/// pole on the unit circle are skipped (S_o = 0 there).
SensitivityPeak output_sensitivity_peak(const numerics::StateSpace& plant,
                                        const numerics::StateSpace& controller, int loop_delay_steps,
                                        const SensitivityOptions& options = {},
                                        std::span<const double> extra_hz = {});

struct LoopDelayPoint {
  int delay_steps = 0;
  double spectral_radius =
      std::numeric_limits<double>::quiet_NaN();  ///< of discrete_closed_loop(plant, K(d), d)
  bool stable = false;                           ///< spectral_radius < 1
  int controller_states = 0;
  SensitivityPeak sensitivity;  ///< only for stable points (NaN otherwise or when not computed)
};

struct LoopDelayMargin {
  std::vector<LoopDelayPoint> points;  ///< d = 1 .. max_delay_steps (.. first unstable, if stopped there)
  int margin_steps = 0;                ///< largest d with every delay 1..d stable (0: unstable at d = 1)
  int first_unstable_steps = 0;        ///< smallest unstable d; 0 if every scanned delay is stable
};

struct LoopDelayOptions {
  int max_delay_steps = 40;  ///< >= 1
  bool compute_sensitivity = true;
  bool stop_at_first_unstable = false;  ///< end the scan at the first unstable delay
  SensitivityOptions sensitivity;
};

/// The controller (discrete, sensor V -> command V, at the plant's Ts) to close the loop with at a loop
/// delay of d samples.
using ControllerForDelay = std::function<numerics::StateSpace(int loop_delay_steps)>;
using LoopDelayProgress = std::function<void(const LoopDelayPoint&)>;

/// Scans d = 1 .. options.max_delay_steps (the one delay-margin scanner of the project). `plant` discrete
/// with D = 0. Throws std::invalid_argument for bad sizes or options (max_delay_steps < 1).
LoopDelayMargin loop_delay_margin(const numerics::StateSpace& plant, const ControllerForDelay& controller,
                                  const LoopDelayOptions& options = {},
                                  const LoopDelayProgress& progress = {});

/// One-way delay of the cable for a loop delay of d >= 1 samples: (d - 1) Ts / 2.
double cable_delay_s_for_loop_delay(int loop_delay_steps, double sample_time_s);
/// The cable length of that delay, km: delay * velocity_factor * c / 1000. velocity_factor in (0, 1].
double cable_length_km_for_loop_delay(int loop_delay_steps, double sample_time_s, double velocity_factor);
/// The cable length of a one-way delay, km.
double cable_length_km_for_delay(double delay_s, double velocity_factor);

// ------------------------------------------------------------------------------------------------------
// The TPF's continuous delay system (the root finder is numerics::scan_dde_delays,
// core/numerics/dde_roots.hpp)

/// scan_dde_delays for the TPF closed loop: A0 = A, A1(D) = B K e^{AD}. A n x n, B n x m, K m x n.
numerics::DdeDelayScan scan_tpf_delays(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                       const Eigen::Ref<const Eigen::MatrixXd>& B,
                                       const Eigen::Ref<const Eigen::MatrixXd>& K,
                                       const std::vector<double>& delays_s,
                                       const numerics::DdeOptions& options = {},
                                       const numerics::DdeProgress& progress = {});

}  // namespace amb::control
