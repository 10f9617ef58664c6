#include "core/rotor/model_export.hpp"

#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "core/numerics/mat_file.hpp"
#include "core/numerics/model_reduction.hpp"
#include "core/rotor/electronics.hpp"
#include "core/rotor/rotor_fe.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/util/error.hpp"

namespace amb::rotor {
namespace {

constexpr double kPi = std::numbers::pi;

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), f, v);
  return b;
}

double db(std::complex<double> h) { return 20.0 * std::log10(std::abs(h)); }

/// -3 dB frequency (Hz) of a SISO model relative to its DC gain: first crossing on a fine log grid,
/// refined by bisection.
double bandwidth_hz(const numerics::StateSpace& s) {
  const double dc = std::abs(frequency_response(s, 0.0));
  auto below = [&](double f) { return std::abs(frequency_response(s, 2 * kPi * f)) < dc / std::sqrt(2.0); };
  double lo = 1.0, hi = 1.0;
  while (!below(hi) && hi < 1e7) {
    lo = hi;
    hi *= 1.02;
  }
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (below(mid) ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

numerics::StateSpace named(numerics::StateSpace s, const std::string& state_prefix,
                           const std::vector<std::string>& in, const std::vector<std::string>& out,
                           int per_channel) {
  s.input_names = in;
  s.output_names = out;
  s.state_names.clear();
  for (int c = 0; c < 4; ++c) {
    for (int k = 0; k < per_channel; ++k) {
      s.state_names.push_back(state_prefix + kRotorChannels[c] + "_" + std::to_string(k + 1));
    }
  }
  return s;
}

}  // namespace

std::string export_design_models(const std::string& rig_toml, const std::string& out_dir) {
  const RotorRigConfig rig = load_rotor_rig(rig_toml);
  const RotorModels m = build_rotor_models(rig);
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec)
    throw ConfigError("--out = \"" + out_dir + "\": cannot create the directory (" + ec.message() + ")");
  const auto path = [&](const char* f) { return (std::filesystem::path(out_dir) / f).string(); };
  const std::vector<std::string> ch(kRotorChannels.begin(), kRotorChannels.end());

  std::ostringstream r;
  r << "Rotor AMB model report (" << rig_toml << ")\n\n";

  // --- rotor FE and table 3.2
  const std::vector<int> bearings = {m.nde_node, m.de_node};
  const Eigen::VectorXd ff = natural_frequencies_hz(m.fe, {}, 0.0, 5);
  const Eigen::VectorXd sup =
      natural_frequencies_hz(m.fe, bearings, rig.calibration.support_stiffness_N_m, 5);
  r << "Rotor FE: " << m.fe.nodes() << " stations, " << m.fe.dofs() << " DOF, mass "
    << fmt("%.2f", m.fe.mass_kg) << " kg, length " << fmt("%.3f", m.fe.node_z_m[m.fe.nodes() - 1]) << " m\n";
  r << "Natural frequencies at standstill vs table 3.2 (Hz):\n";
  r << "  mode   free-free  table  error    " << fmt("%.1f", rig.calibration.support_stiffness_N_m / 1e6)
    << " MN/m  table  error\n";
  for (int i = 0; i < 5; ++i) {
    r << "  Nc" << i + 1 << "  ";
    if (i < 2) {
      r << fmt("%9.2f", ff[i]) << "      0       -   ";
    } else {
      const double t = i - 2 < static_cast<int>(rig.calibration.free_free_hz.size())
                           ? rig.calibration.free_free_hz[i - 2]
                           : NAN;
      r << fmt("%9.2f", ff[i]) << fmt("%7.1f", t) << fmt("%+7.2f%%", 100 * (ff[i] / t - 1)) << " ";
    }
    const double t =
        i < static_cast<int>(rig.calibration.supported_hz.size()) ? rig.calibration.supported_hz[i] : NAN;
    r << fmt("%11.2f", sup[i]) << fmt("%7.1f", t) << fmt("%+7.2f%%", 100 * (sup[i] / t - 1)) << "\n";
  }

  // --- models
  const numerics::StateSpace full = full_model(m, 0.0);
  const numerics::StateSpace gd = gain_delay_model(m);
  const numerics::StateSpace design = design_model(m, 0.0);
  r << "\nState counts: modal rotor " << m.modal_states() << " (" << m.modes_kept
    << " modes per plane), amplifiers " << 4 * m.amplifier.states() << ", sensors + AAF "
    << 4 * m.sensor.states() << ", sampling filters + delay " << 4 * m.filter.states()
    << "; full model (3.10) " << full.states() << ", gain + delay (3.11) " << gd.states()
    << ", design model (3.12) " << design.states() << "\n";
  Eigen::EigenSolver<Eigen::MatrixXd> es(full.A);
  r << "Open-loop unstable poles of the full model (rad/s):";
  int unstable = 0;
  for (int i = 0; i < es.eigenvalues().size(); ++i) {
    if (es.eigenvalues()[i].real() > 0) {
      r << " " << fmt("%.2f", es.eigenvalues()[i].real());
      ++unstable;
    }
  }
  r << "  (" << unstable << " unstable)\n";

  // --- electronics
  const double w1k = 2 * kPi * 1000.0;
  const numerics::StateSpace aaf =
      chebyshev2_lowpass(rig.sensor.aaf_order, rig.sensor.aaf_stopband_attenuation_dB,
                         2 * kPi * rig.sensor.aaf_stopband_edge_hz);
  double worst_stop = -1e9;
  for (double f = rig.sensor.aaf_stopband_edge_hz; f < 20 * rig.sensor.aaf_stopband_edge_hz; f *= 1.01) {
    worst_stop = std::max(worst_stop, db(frequency_response(aaf, 2 * kPi * f)));
  }
  const numerics::StateSpace samp = sampling_filter_model(rig.sampling_filter);
  const numerics::StateSpace pade = pade_delay(m.delay_s, rig.delay.pade_order);
  r << "\nAmplifier (3.6): DC gain " << fmt("%.3f", std::abs(frequency_response(m.amplifier, 0.0)))
    << " A/V, -3 dB bandwidth " << fmt("%.0f", bandwidth_hz(m.amplifier)) << " Hz, phase at 1 kHz "
    << fmt("%.1f", std::arg(frequency_response(m.amplifier, w1k)) * 180 / kPi) << " deg\n";
  r << "Sensor: " << fmt("%.0f", rig.sensor.gain_V_m) << " V/m (" << fmt("%.1f", rig.sensor.gain_V_m / 1000)
    << " mV/um); AAF Chebyshev II order " << rig.sensor.aaf_order << ": "
    << fmt("%.2f", db(frequency_response(aaf, 2 * kPi * rig.sensor.aaf_stopband_edge_hz))) << " dB at "
    << fmt("%.0f", rig.sensor.aaf_stopband_edge_hz) << " Hz (at most " << fmt("%.2f", worst_stop)
    << " dB beyond), phase at 1 kHz " << fmt("%.1f", std::arg(frequency_response(aaf, w1k)) * 180 / kPi)
    << " deg\n";
  r << "Sampling filters: phase at 1 kHz " << fmt("%.2f", std::arg(frequency_response(samp, w1k)) * 180 / kPi)
    << " deg\n";
  r << "Computational delay: tau = " << fmt("%.2f", m.delay_s * 1e6) << " us, Pade order "
    << rig.delay.pade_order << ", phase at 1 kHz "
    << fmt("%.2f", std::arg(frequency_response(pade, w1k)) * 180 / kPi) << " deg\n";
  r << "Gain + delay model: equivalent delay " << fmt("%.1f", m.equivalent_delay_s * 1e6) << " us (fit "
    << fmt("%.0f", rig.gain_delay.fit_min_hz) << "-" << fmt("%.0f", rig.gain_delay.fit_max_hz)
    << " Hz), Pade order " << rig.gain_delay.pade_order << "\n";

  // --- Hankel singular values of the unreduced FE rotor
  const numerics::StateSpace fe_ss = supported_fe_model(m, rig.calibration.support_stiffness_N_m);
  const Eigen::VectorXd hsv = numerics::hankel_singular_values(fe_ss);
  const int kept = 4 * m.modes_kept;
  r << "\nHankel singular values of the FE rotor (" << fe_ss.states()
    << " states, 2.5 MN/m supports, N -> um), first " << kept + 4 << ":\n ";
  for (int i = 0; i < kept + 4 && i < hsv.size(); ++i)
    r << " " << fmt("%.4g", hsv[i]) << (i + 1 == kept ? " |" : "");
  r << "\n  kept " << kept << " states carry " << fmt("%.6f", hsv.head(kept).sum() / hsv.sum())
    << " of the sum; truncation bound 2 sum(discarded) = "
    << fmt("%.3g", 2 * hsv.tail(hsv.size() - kept).sum()) << " um/N vs sigma_1 = " << fmt("%.4g", hsv[0])
    << "\n";

  // --- files
  {
    numerics::MatWriter w(path("full.mat"));
    numerics::put_state_space(w, full);
    w.put("Bw", full_disturbance_input(m));
    w.put_strings("disturbance_names", m.exciter_names);
  }
  numerics::save_state_space(path("design.mat"), design);
  numerics::save_state_space(path("axis_design.mat"), axis_design_model(m));  // single axis, sec. 5.1.2
  numerics::save_state_space(path("gain_delay.mat"), gd);
  numerics::save_state_space(path("amplifier.mat"),
                             named(replicate_diagonal(m.amplifier, 4), "amp_", ch,
                                   {"i_NDEX_A", "i_NDEY_A", "i_DEX_A", "i_DEY_A"}, m.amplifier.states()));
  numerics::save_state_space(path("sensor.mat"),
                             named(replicate_diagonal(m.sensor, 4), "aaf_",
                                   {"y_NDEX_m", "y_NDEY_m", "y_DEX_m", "y_DEY_m"}, ch, m.sensor.states()));
  {
    numerics::MatWriter w(path("rotor_fe.mat"));
    w.put("M", m.fe.M);
    w.put("K", m.fe.K);
    w.put("D", m.fe.D);
    w.put("G", m.fe.G);
    w.put("node_position_m", Eigen::MatrixXd(m.fe.node_z_m));
    Eigen::MatrixXd bx(2, 1), by(2, 1), sx(2, 1), sy(2, 1);
    bx << kDofPerNode * m.nde_node + 1, kDofPerNode * m.de_node + 1;
    by << kDofPerNode * m.nde_node + 2, kDofPerNode * m.de_node + 2;
    sx << kDofPerNode * m.nde_sensor_node + 1, kDofPerNode * m.de_sensor_node + 1;
    sy << kDofPerNode * m.nde_sensor_node + 2, kDofPerNode * m.de_sensor_node + 2;
    w.put("bearing_dof_x", bx);
    w.put("bearing_dof_y", by);
    w.put("sensor_dof_x", sx);
    w.put("sensor_dof_y", sy);
    w.put("free_free_hz", Eigen::MatrixXd(ff));
    w.put("supported_hz", Eigen::MatrixXd(sup));
    // Mode shapes on the x-plane DOFs of the full vector (zeros elsewhere): free-free, the kept modes.
    Eigen::MatrixXd shapes = Eigen::MatrixXd::Zero(m.fe.dofs(), m.modes_kept);
    for (int n = 0; n < m.fe.nodes(); ++n) {
      shapes.row(kDofPerNode * n) = m.modes.shapes.row(2 * n);
      shapes.row(kDofPerNode * n + 2) = m.modes.shapes.row(2 * n + 1);
    }
    w.put("mode_shapes_free_free", shapes);
    const PlaneModes supm = plane_modes(m.fe, bearings, rig.calibration.support_stiffness_N_m, m.modes_kept);
    Eigen::MatrixXd sshapes = Eigen::MatrixXd::Zero(m.fe.dofs(), m.modes_kept);
    for (int n = 0; n < m.fe.nodes(); ++n) {
      sshapes.row(kDofPerNode * n) = supm.shapes.row(2 * n);
      sshapes.row(kDofPerNode * n + 2) = supm.shapes.row(2 * n + 1);
    }
    w.put("mode_shapes_supported", sshapes);
    Eigen::VectorXd speeds(19);
    for (int i = 0; i < 19; ++i) speeds[i] = (1.0 + 1000.0 * i) * kPi / 30.0;  // ~0 to 18000 rpm
    const CampbellData c = campbell_diagram(m.fe, bearings, 5e6, 5, speeds);
    w.put("campbell_speed_rad_s", Eigen::MatrixXd(c.speed_rad_s));
    w.put("campbell_forward_hz", c.forward_hz);
    w.put("campbell_backward_hz", c.backward_hz);
    w.put("campbell_support_stiffness_N_m", 5e6);
    w.put("hankel_singular_values", Eigen::MatrixXd(hsv));
  }
  {
    const int pts = 300;
    Eigen::MatrixXd f(pts, 1), fm(pts, 2), fp(pts, 2), dm(pts, 2), dp(pts, 2);
    for (int i = 0; i < pts; ++i) {
      f(i, 0) = 10.0 * std::pow(120.0, static_cast<double>(i) / (pts - 1));
      for (int j = 0; j < 2; ++j) {
        const int in = j == 0 ? 0 : 2;  // NDEX or DEX command -> NDEX output
        const std::complex<double> a = frequency_response(full, 2 * kPi * f(i, 0), 0, in);
        const std::complex<double> b = frequency_response(design, 2 * kPi * f(i, 0), 0, in);
        fm(i, j) = db(a);
        fp(i, j) = std::arg(a) * 180 / kPi;
        dm(i, j) = db(b);
        dp(i, j) = std::arg(b) * 180 / kPi;
      }
    }
    numerics::MatWriter w(path("bode.mat"));
    w.put("frequency_hz", f);
    w.put("full_magnitude_dB", fm);
    w.put("full_phase_deg", fp);
    w.put("design_magnitude_dB", dm);
    w.put("design_phase_deg", dp);
    w.put_strings("columns", {"NDEX->NDEX", "DEX->NDEX"});
  }
  r << "\nWrote full.mat, design.mat, axis_design.mat, gain_delay.mat, amplifier.mat, sensor.mat, "
       "rotor_fe.mat, bode.mat to "
    << out_dir << "\n";
  return r.str();
}

}  // namespace amb::rotor
