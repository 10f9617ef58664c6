#include "core/design/rotor_hinf.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>

#include "core/design/axis_controller.hpp"
#include "core/numerics/balancing.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/model_reduction.hpp"

namespace amb::control {
namespace {

using Eigen::MatrixXd;

void require(bool ok, const std::string& field, double v, const char* what) {
  if (!ok)
    throw std::invalid_argument("design_rotor_hinf: " + field + " = " + std::to_string(v) + ": " + what);
}

/// W(s) = (hf s + dc wc) / (s + wc) on each of 2 channels, sampled by ZOH at Ts.
numerics::StateSpace first_order_weight(double dc, double hf, double corner_hz, double Ts) {
  const double wc = 2.0 * std::numbers::pi * corner_hz;
  numerics::StateSpace s;
  s.A = -wc * MatrixXd::Identity(2, 2);
  s.B = MatrixXd::Identity(2, 2);
  s.C = (dc - hf) * wc * MatrixXd::Identity(2, 2);
  s.D = hf * MatrixXd::Identity(2, 2);
  return numerics::c2d_zoh(s, Ts);
}

/// The sampled axis model with the computation sample as an input delay: x = [x_axis; u[k-1]].
numerics::StateSpace delayed_axis_plant(const rotor::RotorModels& models) {
  const double Ts = 1.0 / models.rig.sample_rate_hz;
  const numerics::StateSpace axis = numerics::c2d_zoh(rotor::axis_design_model(models), Ts);
  const int n = axis.states(), m = axis.inputs(), p = axis.outputs();
  numerics::StateSpace g;
  g.Ts = Ts;
  g.A = MatrixXd::Zero(n + m, n + m);
  g.A.topLeftCorner(n, n) = axis.A;
  g.A.topRightCorner(n, m) = axis.B;
  g.B = MatrixXd::Zero(n + m, m);
  g.B.bottomRows(m).setIdentity();
  g.C = MatrixXd::Zero(p, n + m);
  g.C.leftCols(n) = axis.C;
  g.D = MatrixXd::Zero(p, m);
  return g;
}

std::optional<numerics::HinfResult> try_synthesis(const numerics::StateSpace& P, double gamma) {
  try {
    return numerics::hinf_discrete(P, 2, 2, gamma);
  } catch (const std::runtime_error&) {
    return std::nullopt;
  }
}

}  // namespace

numerics::StateSpace rotor_hinf_weighted_plant(const rotor::RotorModels& models, const RotorHinfWeights& w) {
  require(w.sensitivity_bandwidth_hz > 0, "sensitivity_bandwidth_hz", w.sensitivity_bandwidth_hz,
          "must be > 0");
  require(w.sensitivity_peak > 1, "sensitivity_peak", w.sensitivity_peak, "must be > 1");
  require(w.sensitivity_dc > 0 && w.sensitivity_dc < 1, "sensitivity_dc", w.sensitivity_dc,
          "must be in (0, 1)");
  require(w.control_dc > 0, "control_dc", w.control_dc, "must be > 0");
  require(w.control_hf > 0, "control_hf", w.control_hf, "must be > 0");
  require(w.control_corner_hz > 0, "control_corner_hz", w.control_corner_hz, "must be > 0");
  const bool use_w3 = w.complementary_hf > 0;
  require(w.complementary_hf >= 0, "complementary_hf", w.complementary_hf, "must be >= 0");
  if (use_w3) {
    require(w.complementary_dc >= 0, "complementary_dc", w.complementary_dc, "must be >= 0");
    require(w.complementary_corner_hz > 0, "complementary_corner_hz", w.complementary_corner_hz,
            "must be > 0");
  }
  const numerics::StateSpace G = delayed_axis_plant(models);
  const double Ts = G.Ts;
  const numerics::StateSpace W1 = first_order_weight(1.0 / w.sensitivity_dc, 1.0 / w.sensitivity_peak,
                                                     w.sensitivity_bandwidth_hz * w.sensitivity_dc, Ts);
  const numerics::StateSpace W2 = first_order_weight(w.control_dc, w.control_hf, w.control_corner_hz, Ts);
  const numerics::StateSpace W3 =
      first_order_weight(w.complementary_dc, w.complementary_hf, w.complementary_corner_hz, Ts);
  const int ng = G.states(), n3 = use_w3 ? 2 : 0, n = ng + 4 + n3, nz = 4 + n3;
  const int g1 = ng, g2 = ng + 2, g3 = ng + 4;  // first state of W1, W2, W3
  numerics::StateSpace P;
  P.Ts = Ts;
  P.A = MatrixXd::Zero(n, n);
  P.B = MatrixXd::Zero(n, 4);
  P.C = MatrixXd::Zero(nz + 2, n);
  P.D = MatrixXd::Zero(nz + 2, 4);
  // Plant: xg+ = Ag xg + Bg u; e = Cg xg + w.
  P.A.topLeftCorner(ng, ng) = G.A;
  P.B.block(0, 2, ng, 2) = G.B;
  // W1 on e.
  P.A.block(g1, g1, 2, 2) = W1.A;
  P.A.block(g1, 0, 2, ng) = W1.B * G.C;
  P.B.block(g1, 0, 2, 2) = W1.B;
  P.C.block(0, g1, 2, 2) = W1.C;
  P.C.block(0, 0, 2, ng) = W1.D * G.C;
  P.D.block(0, 0, 2, 2) = W1.D;
  // W2 on u.
  P.A.block(g2, g2, 2, 2) = W2.A;
  P.B.block(g2, 2, 2, 2) = W2.B;
  P.C.block(2, g2, 2, 2) = W2.C;
  P.D.block(2, 2, 2, 2) = W2.D;
  // W3 on G u = e - w.
  if (use_w3) {
    P.A.block(g3, g3, 2, 2) = W3.A;
    P.A.block(g3, 0, 2, ng) = W3.B * G.C;
    P.C.block(4, g3, 2, 2) = W3.C;
    P.C.block(4, 0, 2, ng) = W3.D * G.C;
  }
  // Measurement y = e.
  P.C.block(nz, 0, 2, ng) = G.C;
  P.D.block(nz, 0, 2, 2).setIdentity();
  return numerics::balance_states(P);
}

RotorHinfDesign design_rotor_hinf(const rotor::RotorModels& models, const RotorHinfWeights& w) {
  require(w.gamma_backoff > 1, "gamma_backoff", w.gamma_backoff, "must be > 1");
  require(w.gamma_tolerance > 0, "gamma_tolerance", w.gamma_tolerance, "must be > 0");
  require(w.reduced_order >= 0, "reduced_order", w.reduced_order, "must be >= 0");
  RotorHinfDesign d;
  d.weighted_plant = rotor_hinf_weighted_plant(models, w);
  const numerics::StateSpace& P = d.weighted_plant;
  // Bracket gamma_min: hi feasible, lo infeasible.
  double hi = 1.0;
  while (!try_synthesis(P, hi)) {
    hi *= 4.0;
    if (hi > 1e6)
      throw std::runtime_error("design_rotor_hinf: SB10DD finds no controller for gamma up to 1e6");
  }
  double lo = hi / 4.0;
  while (lo > 1e-6 && try_synthesis(P, lo)) {
    hi = lo;
    lo /= 4.0;
  }
  while (hi / lo > 1.0 + w.gamma_tolerance) {
    const double mid = std::sqrt(lo * hi);
    (try_synthesis(P, mid) ? hi : lo) = mid;
  }
  d.gamma_min = hi;
  d.gamma = w.gamma_backoff * hi;
  const numerics::HinfResult r = numerics::hinf_discrete(P, 2, 2, d.gamma);
  d.achieved_gamma = r.achieved_gamma;
  d.axis_controller = r.controller;
  if (w.reduced_order > 0 && w.reduced_order < d.axis_controller.states()) {
    if (!numerics::is_stable(d.axis_controller)) {
      throw std::invalid_argument("design_rotor_hinf: reduced_order = " + std::to_string(w.reduced_order) +
                                  ": the controller has unstable poles, balanced truncation is not possible");
    }
    d.axis_controller = numerics::balanced_truncation(d.axis_controller, w.reduced_order);
  }
  d.axis_controller.input_names = {"NDE", "DE"};
  d.axis_controller.output_names = {"NDE", "DE"};
  d.controller = replicate_axes(d.axis_controller);
  return d;
}

}  // namespace amb::control
