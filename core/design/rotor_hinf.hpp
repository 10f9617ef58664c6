#pragma once
// The model-based H-infinity baseline for the flexible rotor: a delay-unaware mixed-sensitivity design on
// one lateral axis of the design model (rotor::axis_design_model, NDE/DE volts), replicated to both axes
// (axis_controller.hpp). It stands for the mu-synthesis controller of the dissertation's comparison
// (sec. 5.1.4: designed for the best robustness and performance, it fails at an input delay of 3 samples).
//
// Design plant: the axis model sampled by zero-order hold at the rig rate, with the one computation
// sample of the nominal loop (closed_loop.hpp, loop delay 1) as an input delay:
//   G(z) = C (zI - Phi)^-1 Gamma z^-1,    2 x 2, 18 + 2 states.
// Weighted loop (the controller's sign inside K, u = K y, as SLICOT and closed_loop.hpp), w an output
// disturbance, e = w + G u the measured sensor volts:
//
//        | z1 |   | W1 S     |                                 S = (I - G K)^-1
//   z =  | z2 | = | W2 K S   | w,   ||.||_inf < gamma,         K S: command per disturbance
//        | z3 |   | W3 (S-I) |                                 S - I = G K S = -T
//
// Every weight is a first-order filter per channel, the same on both channels,
//   W(s) = (hf s + dc wc) / (s + wc)   (DC gain dc, high-frequency gain hf, pole wc = 2 pi corner_hz),
// discretised by ZOH (numerics::c2d_zoh):
//   W1: dc = 1 / sensitivity_dc, hf = 1 / sensitivity_peak, wc = 2 pi sensitivity_bandwidth_hz *
//       sensitivity_dc, i.e. W1 = (s / M + wb) / (s + wb eps): |S| < gamma |W1|^-1 asks for |S| <= eps at
//       DC, a rise through -3 dB near wb and a peak below M.
//   W2: dc = control_dc, hf = control_hf, corner = control_corner_hz: limits the controller gain, and with
//       hf > dc rolls it off above the corner (the bending modes, sensor noise).
//   W3: dc = complementary_dc, hf = complementary_hf, corner = complementary_corner_hz; only when
//       complementary_hf > 0: a bound on T at high frequency, the robustness to multiplicative
//       uncertainty (unmodelled dynamics, extra delay).
// Synthesis by SLICOT SB10DD (numerics::hinf_discrete) at gamma = gamma_backoff * gamma_min, with gamma_min
// found by bisection (relative tolerance gamma_tolerance) between a feasible and an infeasible gamma. The
// controller has the order of the weighted plant (20 + 2 per weight); optionally reduced by balanced
// truncation (numerics::balanced_truncation, only if the controller is stable) to reduced_order states.
//
// The tuned defaults meet |S|max < 3 and a sensitivity bandwidth >= 50 Hz on the 92-state full model at
// loop delay 1 with the largest delay margin found (tests/control/rotor_baselines_test.cpp): a random
// search over the weights, then a local one. The margin is bought mostly by W3: a T weight rising from
// 0.0022 to 2.8 above ~1 kHz keeps the loop gain small where an extra delay turns the phase most; W2
// (0.0068 -> 0.017 above 950 Hz) rolls the controller off past the bending modes. Measured: gamma_min
// 1.114, gamma 1.170, achieved 1.163; |S|max 1.69 (at 335 Hz), bandwidth 51.7 Hz, stable for loop delays
// 1..10 samples, unstable at 11. Balanced truncation to 18 states per axis keeps these figures; 14 does
// not (|S|max 3.1). The margin is sensitive to the weights (neighbouring designs give 5 or 9) and to
// gamma_backoff (1.2: bandwidth 46 Hz).
#include "core/numerics/hinf.hpp"
#include "core/numerics/state_space.hpp"
#include "core/rotor/rotor_models.hpp"

namespace amb::control {

struct RotorHinfWeights {
  double sensitivity_bandwidth_hz = 80.0;   ///< wb / (2 pi) of W1
  double sensitivity_peak = 2.2;            ///< M
  double sensitivity_dc = 1e-3;             ///< eps
  double control_dc = 0.0068;               ///< W2 at DC (V/V)
  double control_hf = 0.017;                ///< W2 at high frequency (V/V)
  double control_corner_hz = 950.0;         ///< pole of W2
  double complementary_dc = 0.0022;         ///< W3 at DC
  double complementary_hf = 2.8;            ///< W3 at high frequency; 0: no W3
  double complementary_corner_hz = 1400.0;  ///< pole of W3
  double gamma_backoff = 1.05;              ///< design gamma / gamma_min (> 1)
  double gamma_tolerance = 0.01;            ///< relative bisection tolerance on gamma_min
  int reduced_order = 0;                    ///< 0: keep the full controller order
};

struct RotorHinfDesign {
  numerics::StateSpace weighted_plant;   ///< discrete, inputs [w (2); u (2)], outputs [z; y (2)]
  numerics::StateSpace axis_controller;  ///< discrete 2x2 (NDE, DE), u = K y
  numerics::StateSpace controller;       ///< discrete 4x4 (NDEX, NDEY, DEX, DEY), replicate_axes()
  double gamma_min = 0.0;                ///< smallest feasible gamma found by the bisection
  double gamma = 0.0;                    ///< requested gamma of the final synthesis
  double achieved_gamma = 0.0;           ///< ||Fl(P, K)||_inf of the final (unreduced) controller
};

/// The weighted axis plant P (inputs [w (2); u (2)]; outputs [z1 (2); z2 (2); z3 (0 or 2); y (2)]) in
/// balanced state coordinates (numerics::balance_states, core/numerics/balancing.hpp: SB10DD fails near the
/// optimum in the raw modal coordinates). Throws std::invalid_argument naming the field for
/// sensitivity_bandwidth_hz <= 0, sensitivity_peak <= 1, sensitivity_dc outside (0, 1), control_* <= 0,
/// complementary_hf < 0, or (with W3) complementary_dc < 0 or complementary_corner_hz <= 0.
numerics::StateSpace rotor_hinf_weighted_plant(const rotor::RotorModels& models, const RotorHinfWeights& w);

/// Designs the controller. Throws std::invalid_argument for bad weights (above) or bad options
/// (gamma_backoff <= 1, gamma_tolerance <= 0, reduced_order < 0), std::runtime_error if no gamma up to
/// 1e6 is feasible or SB10DD fails at the design gamma.
RotorHinfDesign design_rotor_hinf(const rotor::RotorModels& models, const RotorHinfWeights& w = {});

}  // namespace amb::control
