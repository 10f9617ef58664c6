#pragma once
// The electronics around the rotor, each as a single-channel (SISO) continuous state-space model
// (dissertation sec. 3.2.3). Every model here has a well-scaled realisation: second-order sections are
// written as x1' = w x2, x2' = -w x1 - a x2 + w u (entries of the order of w rather than w^2), which
// keeps the 92-state model well conditioned for CVODE and for the matrix exponential.
//
//   | function                 | states        | input -> output            | equation           |
//   |--------------------------|---------------|----------------------------|--------------------|
//   | amplifier_model          | 4             | control V -> current A     | (3.6)              |
//   | chebyshev2_lowpass       | order         | 1 -> 1 (DC gain 1)         | AAF, sec. 3.2.3    |
//   | sensor_model             | aaf_order     | displacement m -> V        | 8 mV/um + AAF      |
//   | sampling_filter_model    | 2 * count     | V -> V (DC gain 1)         | ADC front end      |
//   | pade_delay               | order         | V -> V (all-pass)          | (3.9)              |
#include <complex>

#include "core/numerics/state_space.hpp"
#include "core/rig/rotor_config.hpp"

namespace amb::rotor {

/// G_a(s) = g p1 p2 w^2 / ((s + p1)(s + p2)(s^2 + 2 xi w s + w^2)): DC gain g in A/V (3.6).
numerics::StateSpace amplifier_model(const AmplifierParams& p);

/// Chebyshev type II low-pass of even `order` whose gain first reaches -attenuation_dB at
/// stopband_edge_rad_s and stays below it beyond (equiripple stop band), DC gain 1.
/// Design (Daniels, "Approximation Methods for Electronic Filter Design", 1974): with
///   eps = 1 / sqrt(10^(As/10) - 1),  mu = asinh(1/eps) / n,  theta_k = (2k - 1) pi / (2n),
/// the type I prototype poles s_k = -sinh(mu) sin(theta_k) + j cosh(mu) cos(theta_k) are inverted and
/// scaled, p_k = w_s / s_k, and the zeros sit on the imaginary axis at +-j w_s / cos(theta_k).
/// Realised as order/2 biquads (s^2 + wz^2) / (s^2 + a s + w^2) * (w^2 / wz^2) in cascade.
/// Throws std::invalid_argument for an odd or non-positive order.
numerics::StateSpace chebyshev2_lowpass(int order, double attenuation_dB, double stopband_edge_rad_s);

/// Probe gain (V/m) followed by the anti-aliasing filter.
numerics::StateSpace sensor_model(const SensorParams& p);

/// `count` identical second-order low-pass sections w^2 / (s^2 + 2 zeta w s + w^2).
numerics::StateSpace sampling_filter_model(const SamplingFilterParams& p);

/// [order/order] Pade approximant of exp(-s tau): P(-s tau) / P(s tau) with
/// P(x) = sum_k (2N - k)! N! / ((2N)! k! (N - k)!) x^k. Order 2 is (3.9) with the exact Taylor
/// coefficients: (1 - s tau/2 + (s tau)^2/12) / (1 + s tau/2 + (s tau)^2/12).
numerics::StateSpace pade_delay(double tau_s, int order);

/// The sampling filters followed by the computational delay (the 6 states per channel of A_f).
numerics::StateSpace filter_and_delay_model(const SamplingFilterParams& f, const DelayParams& d);

/// C (j w I - A)^-1 B + D of a SISO model.
std::complex<double> frequency_response(const numerics::StateSpace& siso, double w_rad_s);

/// Phase (rad, unwrapped from DC) of a SISO model on an ascending frequency grid.
Eigen::VectorXd unwrapped_phase(const numerics::StateSpace& siso, const Eigen::VectorXd& w_rad_s);

/// `channels` copies of a SISO model on the diagonal (states channel-major).
numerics::StateSpace replicate_diagonal(const numerics::StateSpace& siso, int channels);

/// The equivalent delay of a chain of SISO models with unit DC gain: least-squares fit of a pure delay
/// to the unwrapped phase on `points` log-spaced frequencies in [f_min, f_max] Hz:
///   tau = -sum(w_i phi_i) / sum(w_i^2).
double fit_equivalent_delay(const numerics::StateSpace& chain, double f_min_hz, double f_max_hz,
                            int points = 200);

}  // namespace amb::rotor
