#include "core/rotor/rotor_fe.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "core/config/toml_reader.hpp"
#include "core/util/error.hpp"

namespace amb::rotor {
namespace {

using Mat4 = Eigen::Matrix4d;

struct ElementMatrices {
  Mat4 K, M;   // plane matrices for (w1, psi1, w2, psi2); M = translational + rotary
  Mat4 M_rot;  // rotary part alone (rho I), from which the gyroscopic matrix follows
  double mass_kg = 0.0;
};

// Timoshenko beam element in one plane. phi = 12 E I / (kappa G A l^2) is the shear parameter; the
// shear coefficient kappa of a (hollow) circular section is Hutchinson's / Cowper's
// 6 (1 + nu)(1 + m^2)^2 / ((7 + 6 nu)(1 + m^2)^2 + (20 + 12 nu) m^2), m = d_i / d_o.
ElementMatrices timoshenko_element(double l, double d_o, double d_i, double E, double nu, double rho) {
  const double pi = std::numbers::pi;
  const double A = pi / 4.0 * (d_o * d_o - d_i * d_i);
  const double I = pi / 64.0 * (std::pow(d_o, 4) - std::pow(d_i, 4));
  const double m = d_i / d_o;
  const double m2 = (1 + m * m) * (1 + m * m);
  const double kappa = 6 * (1 + nu) * m2 / ((7 + 6 * nu) * m2 + (20 + 12 * nu) * m * m);
  const double G = E / (2 * (1 + nu));
  const double P = 12 * E * I / (kappa * G * A * l * l);
  const double l2 = l * l;

  ElementMatrices e;
  e.K << 12, 6 * l, -12, 6 * l,                   //
      6 * l, (4 + P) * l2, -6 * l, (2 - P) * l2,  //
      -12, -6 * l, 12, -6 * l,                    //
      6 * l, (2 - P) * l2, -6 * l, (4 + P) * l2;
  e.K *= E * I / ((1 + P) * l2 * l);

  const double m1 = 312 + 588 * P + 280 * P * P, mm2 = 44 + 77 * P + 35 * P * P,
               m3 = 108 + 252 * P + 140 * P * P;
  const double m4 = 26 + 63 * P + 35 * P * P, m5 = 8 + 14 * P + 7 * P * P, m6 = 6 + 14 * P + 7 * P * P;
  Mat4 Mt;
  Mt << m1, mm2 * l, m3, -m4 * l,          //
      mm2 * l, m5 * l2, m4 * l, -m6 * l2,  //
      m3, m4 * l, m1, -mm2 * l,            //
      -m4 * l, -m6 * l2, -mm2 * l, m5 * l2;
  Mt *= rho * A * l / (840 * (1 + P) * (1 + P));

  const double m7 = 3 - 15 * P, m8 = 4 + 5 * P + 10 * P * P, m9 = 1 + 5 * P - 5 * P * P;
  Mat4 Mr;
  Mr << 36, m7 * l, -36, m7 * l,           //
      m7 * l, m8 * l2, -m7 * l, -m9 * l2,  //
      -36, -m7 * l, 36, -m7 * l,           //
      m7 * l, -m9 * l2, -m7 * l, m8 * l2;
  Mr *= rho * I / (30 * (1 + P) * (1 + P) * l);

  e.M = Mt + Mr;
  e.M_rot = Mr;
  e.mass_kg = rho * A * l;
  return e;
}

const ShaftSection& section_at(const RotorGeometry& g, double z_mid) {
  for (const auto& s : g.sections) {
    if (z_mid < s.z_end_m) return s;
  }
  return g.sections.back();
}

/// Shaft outer diameter under a part at a station: the larger of the two adjacent elements.
double shaft_diameter_at(const RotorGeometry& g, int node) {
  const auto& z = g.stations_z_m;
  const int n = static_cast<int>(z.size());
  double d = 0.0;
  if (node > 0) d = std::max(d, section_at(g, 0.5 * (z[node - 1] + z[node])).outer_diameter_m);
  if (node < n - 1) d = std::max(d, section_at(g, 0.5 * (z[node] + z[node + 1])).outer_diameter_m);
  return d;
}

int node_of(const RotorGeometry& g, double z) {
  for (std::size_t i = 0; i < g.stations_z_m.size(); ++i) {
    if (std::abs(g.stations_z_m[i] - z) <= 1e-6) return static_cast<int>(i);
  }
  throw std::invalid_argument("rotor FE: no station at z = " + config::format_number(z));
}

/// x-plane DOF indices (translation, rotation) into the plane matrices.
Eigen::MatrixXd plane_system(const RotorFe& fe, const std::vector<int>& spring_nodes, double k) {
  Eigen::MatrixXd Kp = fe.K_plane;
  for (int n : spring_nodes) Kp(2 * n, 2 * n) += k;
  return Kp;
}

}  // namespace

RotorFe assemble_rotor_fe(const RotorGeometry& g) {
  const int n = static_cast<int>(g.stations_z_m.size());
  const int np = 2 * n;
  RotorFe fe;
  fe.node_z_m = Eigen::Map<const Eigen::VectorXd>(g.stations_z_m.data(), n);
  fe.M_plane = Eigen::MatrixXd::Zero(np, np);
  fe.K_plane = Eigen::MatrixXd::Zero(np, np);
  fe.G_plane = Eigen::MatrixXd::Zero(np, np);
  double mass = 0.0;

  for (int e = 0; e < n - 1; ++e) {
    const double z0 = g.stations_z_m[e], z1 = g.stations_z_m[e + 1];
    const ShaftSection& s = section_at(g, 0.5 * (z0 + z1));
    const ElementMatrices em = timoshenko_element(z1 - z0, s.outer_diameter_m, s.inner_diameter_m,
                                                  g.youngs_modulus_Pa, g.poisson_ratio, g.density_kg_m3);
    fe.K_plane.block<4, 4>(2 * e, 2 * e) += em.K;
    fe.M_plane.block<4, 4>(2 * e, 2 * e) += em.M;
    // Polar second moment = 2 x diametral for a circular section, so the shaft's gyroscopic block is
    // twice its rotary-inertia matrix.
    fe.G_plane.block<4, 4>(2 * e, 2 * e) += 2.0 * em.M_rot;
    mass += em.mass_kg;
  }

  auto add_lump = [&](int node, double m, double Ip, double Id) {
    fe.M_plane(2 * node, 2 * node) += m;
    fe.M_plane(2 * node + 1, 2 * node + 1) += Id;
    fe.G_plane(2 * node + 1, 2 * node + 1) += Ip;
    mass += m;
  };
  for (const auto& d : g.disks) {
    const double ro = d.outer_diameter_m / 2, ri = d.bore_diameter_m / 2;
    add_lump(node_of(g, d.z_m), d.mass_kg, d.mass_kg * (ro * ro + ri * ri) / 2,
             d.mass_kg * (3 * (ro * ro + ri * ri) + d.thickness_m * d.thickness_m) / 12);
  }
  for (const auto& j : g.journals) {
    const int node = node_of(g, j.z_m);
    const double ro = j.outer_diameter_m / 2, ri = shaft_diameter_at(g, node) / 2;
    if (ri >= ro) {
      throw ConfigError(
          "rotor.journal " + j.name + ".outer_diameter_m = " + config::format_number(j.outer_diameter_m) +
          ": must exceed the shaft diameter under it (" + config::format_number(2 * ri) + " m)");
    }
    const double m =
        g.density_kg_m3 * j.stacking_factor * std::numbers::pi * (ro * ro - ri * ri) * j.length_m;
    add_lump(node, m, m * (ro * ro + ri * ri) / 2,
             m * (3 * (ro * ro + ri * ri) + j.length_m * j.length_m) / 12);
  }
  for (const auto& c : g.collars) {
    add_lump(node_of(g, c.z_m), c.mass_kg, c.polar_inertia_kg_m2, c.transverse_inertia_kg_m2);
  }
  fe.mass_kg = mass;
  if (std::abs(mass - g.mass_kg) > 0.01 * g.mass_kg) {
    throw ConfigError("rotor.mass_kg = " + config::format_number(g.mass_kg) +
                      ": the shaft and parts add up to " + config::format_number(mass) +
                      " kg (more than 1 % off)");
  }
  fe.D_plane = g.damping_mass_1_s * fe.M_plane + g.damping_stiffness_s * fe.K_plane;

  // Full 4-DOF-per-node matrices: node-major ordering (x, y, rot_xz, rot_yz).
  const int N = 4 * n;
  fe.M = Eigen::MatrixXd::Zero(N, N);
  fe.K = Eigen::MatrixXd::Zero(N, N);
  fe.D = Eigen::MatrixXd::Zero(N, N);
  fe.G = Eigen::MatrixXd::Zero(N, N);
  auto xdof = [](int p) { return 4 * (p / 2) + (p % 2 == 0 ? 0 : 2); };  // plane index -> x-z plane DOF
  auto ydof = [](int p) { return 4 * (p / 2) + (p % 2 == 0 ? 1 : 3); };  // plane index -> y-z plane DOF
  for (int a = 0; a < np; ++a) {
    for (int b = 0; b < np; ++b) {
      fe.M(xdof(a), xdof(b)) = fe.M(ydof(a), ydof(b)) = fe.M_plane(a, b);
      fe.K(xdof(a), xdof(b)) = fe.K(ydof(a), ydof(b)) = fe.K_plane(a, b);
      fe.D(xdof(a), xdof(b)) = fe.D(ydof(a), ydof(b)) = fe.D_plane(a, b);
      fe.G(xdof(a), ydof(b)) = fe.G_plane(a, b);
      fe.G(ydof(a), xdof(b)) = -fe.G_plane(a, b);
    }
  }
  return fe;
}

int station_index(const RotorFe& fe, double z) {
  for (int i = 0; i < fe.nodes(); ++i) {
    if (std::abs(fe.node_z_m[i] - z) <= 1e-6) return i;
  }
  throw std::invalid_argument("station_index: no station at z = " + config::format_number(z));
}

PlaneModes plane_modes(const RotorFe& fe, const std::vector<int>& spring_nodes, double k, int count) {
  const Eigen::MatrixXd Kp = plane_system(fe, spring_nodes, k);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(Kp, fe.M_plane);
  if (es.info() != Eigen::Success) throw std::runtime_error("plane_modes: generalized eigenproblem failed");
  PlaneModes pm;
  pm.omega2 = es.eigenvalues().head(count).cwiseMax(0.0);
  pm.shapes = es.eigenvectors().leftCols(count);  // M-orthonormal
  return pm;
}

Eigen::VectorXd natural_frequencies_hz(const RotorFe& fe, const std::vector<int>& spring_nodes, double k,
                                       int count) {
  const PlaneModes pm = plane_modes(fe, spring_nodes, k, count);
  return pm.omega2.cwiseSqrt() / (2 * std::numbers::pi);
}

CampbellData campbell_diagram(const RotorFe& fe, const std::vector<int>& spring_nodes, double k, int modes,
                              const Eigen::VectorXd& speeds) {
  const int p = std::min(2 * modes + 4, 2 * fe.nodes());
  const PlaneModes pm = plane_modes(fe, spring_nodes, k, p);
  const Eigen::MatrixXd Gr = pm.shapes.transpose() * fe.G_plane * pm.shapes;
  const int n2 = 2 * p;
  CampbellData out;
  out.speed_rad_s = speeds;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.forward_hz = Eigen::MatrixXd::Constant(modes, speeds.size(), nan);
  out.backward_hz = Eigen::MatrixXd::Constant(modes, speeds.size(), nan);
  // Translation rows of the plane mode shapes: x (or y) = T * eta.
  Eigen::MatrixXd T(fe.nodes(), p);
  for (int i = 0; i < fe.nodes(); ++i) T.row(i) = pm.shapes.row(2 * i);

  for (int s = 0; s < speeds.size(); ++s) {
    const double W = speeds[s];
    // [eta_x; eta_y]'' + W Gfull [..]' + Lambda [..] = 0, first-order form of size 2 n2.
    Eigen::MatrixXd Gfull = Eigen::MatrixXd::Zero(n2, n2);
    Gfull.topRightCorner(p, p) = Gr;
    Gfull.bottomLeftCorner(p, p) = -Gr;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n2, 2 * n2);
    A.topRightCorner(n2, n2).setIdentity();
    Eigen::VectorXd lam(n2);
    lam << pm.omega2, pm.omega2;
    A.bottomLeftCorner(n2, n2) = -lam.asDiagonal().toDenseMatrix();
    A.bottomRightCorner(n2, n2) = -W * Gfull;
    Eigen::EigenSolver<Eigen::MatrixXd> es(A);
    std::vector<double> fwd, bwd;
    for (int i = 0; i < 2 * n2; ++i) {
      const std::complex<double> l = es.eigenvalues()[i];
      if (l.imag() <= 1e-9) continue;
      const Eigen::VectorXcd v = es.eigenvectors().col(i);
      const Eigen::VectorXcd X = T.cast<std::complex<double>>() * v.head(p);
      const Eigen::VectorXcd Y = T.cast<std::complex<double>>() * v.segment(p, p);
      double dir = 0.0;
      for (int j = 0; j < X.size(); ++j) dir += (std::conj(X[j]) * Y[j]).imag();
      // x = cos(wt), y = sin(wt) (forward: the whirl turns like the spin, from x to y) has Y = -i X.
      (dir < 0 ? fwd : bwd).push_back(l.imag() / (2 * std::numbers::pi));
    }
    std::sort(fwd.begin(), fwd.end());
    std::sort(bwd.begin(), bwd.end());
    for (int m = 0; m < modes; ++m) {
      if (m < static_cast<int>(fwd.size())) out.forward_hz(m, s) = fwd[m];
      if (m < static_cast<int>(bwd.size())) out.backward_hz(m, s) = bwd[m];
    }
  }
  return out;
}

}  // namespace amb::rotor
