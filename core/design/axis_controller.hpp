#pragma once
// Rotor controllers designed on one lateral axis and applied to both (dissertation 5.1.2: at standstill,
// without gyroscopic coupling, the x and y planes of the rotor decouple and are identical), and the loop
// figures every model-based rotor baseline is tuned and tested by.
//
// replicate_axes: an axis controller K_a (inputs NDE, DE sensor V; outputs NDE, DE command V) becomes the
// block-diagonal 4-channel controller on the channel order NDEX, NDEY, DEX, DEY (rotor::kAxisChannels:
// x = {0, 2}, y = {1, 3}):
//
//   xi = [xi_x; xi_y],   A = diag(A_a, A_a),   B(:, ch_x) = [B_a; 0],   B(:, ch_y) = [0; B_a],
//   C(ch_x, :) = [C_a, 0],   C(ch_y, :) = [0, C_a],   D(ch_a, ch_a) = D_a,   all other D entries 0.
//
//   | matrix | axis   | replicated |
//   |--------|--------|------------|
//   | A      | n x n  | 2n x 2n    |
//   | B      | n x 2  | 2n x 4     |
//   | C      | 2 x n  | 4 x 2n     |
//   | D      | 2 x 2  | 4 x 4      |
//
// Loop figures, for a discrete plant P (the sampled full model, sensor V per command V) and a discrete
// controller K (u = K y, the sign inside K, as closed_loop.hpp) with a loop delay of d samples:
//
//   output sensitivity  S(z) = (I - P(z) z^-d K(z))^-1,    z = e^(j 2 pi f Ts), 0 < f < 1 / (2 Ts)
//   peak                max_f sigma_max(S)          (ISO 14839-3: zone A below 3, i.e. 9.5 dB)
//   bandwidth           lowest f where sigma_max(S) exceeds 1/sqrt(2) (-3 dB): the frequency below which
//                       the loop rejects disturbances, the AMB's stiffness requirement
//   delay margin        largest D such that the loop is stable for every delay 1..D samples
//                       (loop_delay_margin, delay_margin.hpp)
#include "core/control/observer_feedback.hpp"
#include "core/numerics/state_space.hpp"

namespace amb::control {

/// 2x2 axis controller -> 4x4 rotor controller (table above); names "NDEX".. on inputs and outputs,
/// states "x_<name>" and "y_<name>" (or x_i, y_i). Keeps Ts. Throws std::invalid_argument unless the
/// controller is valid and has 2 inputs and 2 outputs.
numerics::StateSpace replicate_axes(const numerics::StateSpace& axis_controller);

/// An observer-feedback design of one axis (2 inputs, 2 outputs) on both axes, for
/// ObserverFeedbackController: plant states [x axis; y axis], Phi, M, ... block-diagonal; Gamma, C, M, Kx
/// and the integrator gains Kq placed on the channels of each axis; the command buffer b = [u[k-L], ...,
/// u[k-1]] holds 4-channel commands. to_state_space() of the result equals replicate_axes() of
/// to_state_space() of the axis design up to the order of the states. Throws std::invalid_argument for a
/// design that is not 2x2.
ObserverFeedbackDesign replicate_axes(const ObserverFeedbackDesign& axis_design);

struct LoopSensitivity {
  double peak = 0.0;               ///< max sigma_max(S) over the frequency grid, refined locally
  double peak_frequency_hz = 0.0;  ///< where it occurs
  double bandwidth_hz = 0.0;       ///< first -3 dB crossing of sigma_max(S), refined by bisection
};

/// A dense complex LU per frequency: O(n^3) each, slow and simple, with the bandwidth that the tuning of the
/// baselines needs. amb-design margin uses the Schur-based output_sensitivity_peak of delay_margin.hpp
/// instead; the tests
/// hold the two to each other.
/// S on a logarithmic grid of `grid_points` frequencies from f_min_hz to just below Nyquist, then the peak
/// refined by golden section between the neighbours of the grid maximum and the bandwidth by bisection.
/// The closed loop must be stable for the figures to mean anything (the function does not check it).
/// Throws std::invalid_argument for continuous or mismatched systems, grid_points < 16 or f_min_hz <= 0;
/// std::runtime_error if sigma_max(S) never exceeds 1/sqrt(2) below Nyquist.
LoopSensitivity sensitivity_peak_and_bandwidth(const numerics::StateSpace& plant,
                                               const numerics::StateSpace& controller, int loop_delay_steps,
                                               int grid_points = 500, double f_min_hz = 1.0);

}  // namespace amb::control
