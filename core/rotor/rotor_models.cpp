#include "core/rotor/rotor_models.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "core/rotor/electronics.hpp"

namespace amb::rotor {
namespace {

using numerics::StateSpace;

std::vector<std::string> channel_names() { return {kRotorChannels.begin(), kRotorChannels.end()}; }

std::vector<std::string> modal_state_names(int m) {
  std::vector<std::string> names;
  for (const char* plane : {"x", "y"}) {
    for (int i = 0; i < m; ++i) names.push_back(std::string("eta_") + plane + std::to_string(i + 1));
    for (int i = 0; i < m; ++i) names.push_back(std::string("etadot_") + plane + std::to_string(i + 1));
  }
  return names;
}

StateSpace scaled(StateSpace s, double k) {
  s.C *= k;
  s.D *= k;
  return s;
}

/// Copies a SISO block into the global model at the given state indices.
void place(Eigen::MatrixXd& A, const std::vector<int>& idx, const Eigen::MatrixXd& block) {
  for (std::size_t r = 0; r < idx.size(); ++r) {
    for (std::size_t c = 0; c < idx.size(); ++c) A(idx[r], idx[c]) = block(r, c);
  }
}

std::vector<int> range(int start, int count) {
  std::vector<int> v(count);
  for (int i = 0; i < count; ++i) v[i] = start + i;
  return v;
}

}  // namespace

Eigen::MatrixXd RotorModels::force_input_at(int node) const {
  const int m = modes_kept;
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(4 * m, 2);
  B.block(m, 0, m, 1) = modes.shapes.row(2 * node).transpose();
  B.block(3 * m, 1, m, 1) = modes.shapes.row(2 * node).transpose();
  return B;
}

Eigen::MatrixXd RotorModels::displacement_output_at(int node) const {
  const int m = modes_kept;
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(2, 4 * m);
  C.block(0, 0, 1, m) = modes.shapes.row(2 * node);
  C.block(1, 2 * m, 1, m) = modes.shapes.row(2 * node);
  return C;
}

RotorModels build_rotor_models(const RotorRigConfig& rig) {
  RotorModels r;
  r.rig = rig;
  r.fe = assemble_rotor_fe(rig.geometry);
  const int m = r.modes_kept = rig.calibration.modes_kept;
  r.modes = plane_modes(r.fe, {}, 0.0, m);
  r.nde_node = station_index(r.fe, rig.bearings[0].z_m);
  r.de_node = station_index(r.fe, rig.bearings[1].z_m);
  r.nde_sensor_node = station_index(r.fe, rig.bearings[0].sensor_z_m);
  r.de_sensor_node = station_index(r.fe, rig.bearings[1].sensor_z_m);

  // Modal rotor (3.2): per plane [[0, I], [-Lambda, -Phi' D Phi]]; gyroscopic coupling of the velocities.
  const Eigen::MatrixXd& Phi = r.modes.shapes;
  const Eigen::MatrixXd Dm = Phi.transpose() * r.fe.D_plane * Phi;
  const Eigen::MatrixXd Gm = Phi.transpose() * r.fe.G_plane * Phi;
  r.A_m0 = Eigen::MatrixXd::Zero(4 * m, 4 * m);
  r.G_m = Eigen::MatrixXd::Zero(4 * m, 4 * m);
  for (int p = 0; p < 2; ++p) {
    const int o = 2 * m * p;
    r.A_m0.block(o, o + m, m, m).setIdentity();
    r.A_m0.block(o + m, o, m, m) = -r.modes.omega2.asDiagonal().toDenseMatrix();
    r.A_m0.block(o + m, o + m, m, m) = -Dm;
  }
  r.G_m.block(m, 3 * m, m, m) = -Gm;  // x-plane: M q_x'' + Omega G_xy q_y' ...
  r.G_m.block(3 * m, m, m, m) = Gm;   // y-plane: ... - Omega G_xy q_x'
  r.B_bearing = Eigen::MatrixXd::Zero(4 * m, 4);
  r.C_bearing = Eigen::MatrixXd::Zero(4, 4 * m);
  r.C_sensor = Eigen::MatrixXd::Zero(4, 4 * m);
  const int bnodes[2] = {r.nde_node, r.de_node};
  const int snodes[2] = {r.nde_sensor_node, r.de_sensor_node};
  for (int b = 0; b < 2; ++b) {
    r.B_bearing.middleCols(2 * b, 2) = r.force_input_at(bnodes[b]);
    r.C_bearing.middleRows(2 * b, 2) = r.displacement_output_at(bnodes[b]);
    r.C_sensor.middleRows(2 * b, 2) = r.displacement_output_at(snodes[b]);
    r.k_x[2 * b] = r.k_x[2 * b + 1] = rig.bearings[b].negative_stiffness_N_m;
    r.k_i[2 * b] = r.k_i[2 * b + 1] = rig.bearings[b].current_gain_N_A;
  }
  r.B_exciter = Eigen::MatrixXd::Zero(4 * m, 2 * static_cast<int>(rig.exciters.size()));
  for (std::size_t e = 0; e < rig.exciters.size(); ++e) {
    r.B_exciter.middleCols(2 * e, 2) = r.force_input_at(station_index(r.fe, rig.exciters[e].z_m));
    r.exciter_names.push_back(rig.exciters[e].name + "X");
    r.exciter_names.push_back(rig.exciters[e].name + "Y");
  }
  // Gravity: the quadrants are turned 45 deg from vertical, so g / sqrt(2) loads -x and -y alike.
  Eigen::VectorXd unit_trans = Eigen::VectorXd::Zero(2 * r.fe.nodes());
  for (int n = 0; n < r.fe.nodes(); ++n) unit_trans[2 * n] = 1.0;
  const Eigen::VectorXd gm = -(Phi.transpose() * r.fe.M_plane * unit_trans) / std::sqrt(2.0);
  r.gravity_modal = Eigen::VectorXd::Zero(4 * m);
  r.gravity_modal.segment(m, m) = gm;
  r.gravity_modal.segment(3 * m, m) = gm;

  r.amplifier = amplifier_model(rig.amplifier);
  r.sensor = sensor_model(rig.sensor);
  r.filter = filter_and_delay_model(rig.sampling_filter, rig.delay);
  r.delay_s = rig.delay.delay_s();
  r.equivalent_delay_s =
      fit_equivalent_delay(electronics_chain(r), rig.gain_delay.fit_min_hz, rig.gain_delay.fit_max_hz);
  r.gain_delay_channel =
      scaled(pade_delay(r.equivalent_delay_s, rig.gain_delay.pade_order), rig.sensor.gain_V_m);
  return r;
}

StateSpace electronics_chain(const RotorModels& r) {
  StateSpace s = numerics::series(scaled(r.amplifier, 1.0 / r.rig.amplifier.dc_gain_A_V),
                                  scaled(r.sensor, 1.0 / r.rig.sensor.gain_V_m));
  return numerics::series(s, r.filter);
}

StateSpace rotor_amb_model(const RotorModels& r, double W) {
  StateSpace s;
  s.A = r.A_m0 + W * r.G_m + r.B_bearing * r.k_x.asDiagonal() * r.C_bearing;
  s.B = r.B_bearing * r.k_i.asDiagonal();
  s.C = r.C_sensor;
  s.D = Eigen::MatrixXd::Zero(4, 4);
  s.input_names = {"i_NDEX", "i_NDEY", "i_DEX", "i_DEY"};
  s.output_names = channel_names();
  s.state_names = modal_state_names(r.modes_kept);
  return s;
}

StateSpace full_model(const RotorModels& r, double W) {
  const int nm = r.modal_states();
  const int ns = r.sensor.states(), na = r.amplifier.states(), nf = r.filter.states();
  const int xs0 = nm, xa0 = nm + 4 * ns, xf0 = nm + 4 * ns + 4 * na, n = xf0 + 4 * nf;
  const StateSpace meas = numerics::series(r.sensor, r.filter);  // sensor states first, then filter
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(n, n);
  s.B = Eigen::MatrixXd::Zero(n, 4);
  s.C = Eigen::MatrixXd::Zero(4, n);
  s.D = Eigen::MatrixXd::Zero(4, 4);
  const StateSpace rot = rotor_amb_model(r, W);
  s.A.topLeftCorner(nm, nm) = rot.A;
  s.state_names = rot.state_names;
  s.state_names.resize(n);
  for (int c = 0; c < 4; ++c) {
    std::vector<int> mi = range(xs0 + ns * c, ns);
    const std::vector<int> fi = range(xf0 + nf * c, nf);
    mi.insert(mi.end(), fi.begin(), fi.end());
    place(s.A, mi, meas.A);
    for (std::size_t k = 0; k < mi.size(); ++k) {
      s.A.row(mi[k]).head(nm) += meas.B(k, 0) * r.C_sensor.row(c);
      s.C(c, mi[k]) = meas.C(0, k);
    }
    s.C.row(c).head(nm) += meas.D(0, 0) * r.C_sensor.row(c);
    const std::vector<int> ai = range(xa0 + na * c, na);
    place(s.A, ai, r.amplifier.A);
    for (int k = 0; k < na; ++k) {
      s.B(ai[k], c) = r.amplifier.B(k, 0);
      s.A.col(ai[k]).head(nm) += r.B_bearing.col(c) * r.k_i[c] * r.amplifier.C(0, k);
    }
    const std::string ch = kRotorChannels[c];
    for (int k = 0; k < ns; ++k) s.state_names[xs0 + ns * c + k] = "aaf_" + ch + "_" + std::to_string(k + 1);
    for (int k = 0; k < na; ++k) s.state_names[xa0 + na * c + k] = "amp_" + ch + "_" + std::to_string(k + 1);
    for (int k = 0; k < nf; ++k) s.state_names[xf0 + nf * c + k] = "filt_" + ch + "_" + std::to_string(k + 1);
  }
  s.input_names = channel_names();
  s.output_names = channel_names();
  return s;
}

Eigen::MatrixXd full_disturbance_input(const RotorModels& r) {
  const int n = r.modal_states() + 4 * (r.sensor.states() + r.amplifier.states() + r.filter.states());
  Eigen::MatrixXd Bw = Eigen::MatrixXd::Zero(n, r.B_exciter.cols());
  Bw.topRows(r.modal_states()) = r.B_exciter;
  return Bw;
}

StateSpace gain_delay_model(const RotorModels& r) {
  StateSpace s = replicate_diagonal(r.gain_delay_channel, 4);
  s.input_names = {"y_NDEX_m", "y_NDEY_m", "y_DEX_m", "y_DEY_m"};
  s.output_names = channel_names();
  for (int c = 0; c < 4; ++c) {
    for (int k = 0; k < r.gain_delay_channel.states(); ++k) {
      s.state_names.push_back("delay_" + kRotorChannels[c] + "_" + std::to_string(k + 1));
    }
  }
  return s;
}

StateSpace design_model(const RotorModels& r, double W) {
  const StateSpace rot = rotor_amb_model(r, W);
  StateSpace rotv = rot;
  rotv.B = rot.B * r.rig.amplifier.dc_gain_A_V;  // B_m^ : the amplifier as its DC gain
  rotv.input_names = channel_names();
  StateSpace s = numerics::series(rotv, gain_delay_model(r));
  s.input_names = channel_names();
  s.output_names = channel_names();
  return s;
}

StateSpace axis_design_model(const RotorModels& r) {
  const StateSpace full = design_model(r, 0.0);
  const int m = r.modes_kept, g = r.gain_delay_channel.states();
  std::vector<int> keep = range(0, 2 * m);  // eta_x, eta_x'
  for (int c : kAxisChannels[0]) {
    const std::vector<int> d = range(4 * m + g * c, g);
    keep.insert(keep.end(), d.begin(), d.end());
  }
  const std::vector<int> io(kAxisChannels[0].begin(), kAxisChannels[0].end());
  const int n = static_cast<int>(keep.size());
  StateSpace s;
  s.A.resize(n, n);
  s.B.resize(n, 2);
  s.C.resize(2, n);
  s.D = Eigen::MatrixXd::Zero(2, 2);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) s.A(i, j) = full.A(keep[i], keep[j]);
    for (int j = 0; j < 2; ++j) {
      s.B(i, j) = full.B(keep[i], io[j]);
      s.C(j, i) = full.C(io[j], keep[i]);
    }
    s.state_names.push_back(full.state_names.empty() ? "x" + std::to_string(i) : full.state_names[keep[i]]);
  }
  // The x plane must not see the y plane at standstill; if it did, the axis model would be wrong.
  double coupling = 0.0;
  for (int i : keep) {
    for (int j = 0; j < full.states(); ++j) {
      if (std::find(keep.begin(), keep.end(), j) == keep.end())
        coupling = std::max(coupling, std::abs(full.A(i, j)));
    }
  }
  if (coupling != 0.0) throw std::runtime_error("axis_design_model: the x plane is coupled to the y plane");
  s.input_names = {"NDEX", "DEX"};
  s.output_names = {"NDEX", "DEX"};
  return s;
}

}  // namespace amb::rotor

namespace amb::rotor {

numerics::StateSpace supported_fe_model(const RotorModels& r, double k) {
  const RotorFe& fe = r.fe;
  const int N = fe.dofs();
  Eigen::MatrixXd K = fe.K;
  const int bn[2] = {r.nde_node, r.de_node};
  const int sn[2] = {r.nde_sensor_node, r.de_sensor_node};
  for (int b = 0; b < 2; ++b) {
    K(kDofPerNode * bn[b], kDofPerNode * bn[b]) += k;
    K(kDofPerNode * bn[b] + 1, kDofPerNode * bn[b] + 1) += k;
  }
  const Eigen::LLT<Eigen::MatrixXd> Mllt(fe.M);
  numerics::StateSpace s;
  s.A = Eigen::MatrixXd::Zero(2 * N, 2 * N);
  s.A.topRightCorner(N, N).setIdentity();
  s.A.bottomLeftCorner(N, N) = -Mllt.solve(K);
  s.A.bottomRightCorner(N, N) = -Mllt.solve(fe.D);
  Eigen::MatrixXd Bf = Eigen::MatrixXd::Zero(N, 4);
  s.C = Eigen::MatrixXd::Zero(4, 2 * N);
  for (int b = 0; b < 2; ++b) {
    for (int p = 0; p < 2; ++p) {
      Bf(kDofPerNode * bn[b] + p, 2 * b + p) = 1.0;
      s.C(2 * b + p, kDofPerNode * sn[b] + p) = 1e6;
    }
  }
  s.B = Eigen::MatrixXd::Zero(2 * N, 4);
  s.B.bottomRows(N) = Mllt.solve(Bf);
  s.D = Eigen::MatrixXd::Zero(4, 4);
  return s;
}

std::complex<double> frequency_response(const numerics::StateSpace& s, double w, int out, int in) {
  const int n = s.states();
  const Eigen::MatrixXcd M =
      std::complex<double>(0, w) * Eigen::MatrixXcd::Identity(n, n) - s.A.cast<std::complex<double>>();
  const Eigen::VectorXcd x = M.partialPivLu().solve(s.B.col(in).cast<std::complex<double>>());
  return (s.C.row(out).cast<std::complex<double>>() * x)(0, 0) + s.D(out, in);
}

}  // namespace amb::rotor
