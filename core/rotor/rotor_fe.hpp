#pragma once
// Finite-element model of the flexible rotor (dissertation sec. 3.2.1, eq. (3.1a)):
//
//   M q'' + (D + Omega G) q' + K q = B_mag F_mag + B_w F_w
//
// Timoshenko beam elements (shear deformation and rotary inertia; element matrices as in Friswell,
// Penny, Garvey, Lees, "Dynamics of Rotating Machines", 2010, ch. 5) between the stations of the rig
// file, plus disks, laminated journals and collars as mass-inertia elements at stations.
//
// Degrees of freedom, node-major, 4 per node (n = station index, 0-based):
//   4n + 0: x translation          4n + 1: y translation
//   4n + 2: section rotation in the x-z plane (~ dx/dz, a rotation about +y)
//   4n + 3: section rotation in the y-z plane (~ dy/dz, a rotation about -x)
// With these slope-like rotations the x-z and y-z planes have identical M, K, D; G couples them:
// for a disk, G(4n+2, 4n+3) = +Ip and G(4n+3, 4n+2) = -Ip, so forward whirl stiffens with speed.
//
//   | matrix | size             | property                                  |
//   |--------|------------------|-------------------------------------------|
//   | M      | 4N x 4N          | symmetric positive definite               |
//   | K      | 4N x 4N          | symmetric positive semi-definite (4 rigid-body modes free-free) |
//   | D      | 4N x 4N          | alpha M + beta K, symmetric positive definite |
//   | G      | 4N x 4N          | skew-symmetric                            |
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "core/rig/rotor_config.hpp"

namespace amb::rotor {

inline constexpr int kDofPerNode = 4;

struct RotorFe {
  Eigen::MatrixXd M, K, D, G;
  Eigen::VectorXd node_z_m;
  double mass_kg = 0.0;  ///< total mass of shaft and parts
  /// Plane matrices (2 DOF per node: translation, rotation) shared by x-z and y-z.
  Eigen::MatrixXd M_plane, K_plane, D_plane;
  /// Plane coupling block of G: G restricted to (x-z rows, y-z cols); the (y-z, x-z) block is -G_plane.
  Eigen::MatrixXd G_plane;
  int nodes() const { return static_cast<int>(node_z_m.size()); }
  int dofs() const { return kDofPerNode * nodes(); }
};

/// Assembles the FE model. Throws amb::ConfigError if the parts do not add up to rotor.mass_kg within 1 %.
RotorFe assemble_rotor_fe(const RotorGeometry& geometry);

/// Index of the station at z (within 1e-6 m). Throws std::invalid_argument if none.
int station_index(const RotorFe& fe, double z_m);

/// Undamped natural frequencies at standstill (Hz, ascending, `count` of them) of one plane with springs
/// of stiffness k (N/m) on the translation of the given stations. Rigid-body modes come out as ~0.
Eigen::VectorXd natural_frequencies_hz(const RotorFe& fe, const std::vector<int>& spring_nodes, double k_N_m,
                                       int count);

/// Mass-normalised mode shapes of one plane (2N x count, rows: translation/rotation per node), with the
/// squared natural frequencies (rad^2/s^2). Springs as above.
struct PlaneModes {
  Eigen::MatrixXd shapes;
  Eigen::VectorXd omega2;
};
PlaneModes plane_modes(const RotorFe& fe, const std::vector<int>& spring_nodes, double k_N_m, int count);

/// Campbell diagram: forward and backward whirl frequencies (Hz) of the lowest `modes` modes versus
/// speed, with springs k on the given stations. Computed from the gyroscopic eigenproblem projected on
/// the lowest 2*modes + 4 standstill modes of each plane (enough for the kept modes to converge).
/// Whirl direction from the orbit of the eigenvector at every node (sign of Im(conj(X) Y)).
struct CampbellData {
  Eigen::VectorXd speed_rad_s;
  Eigen::MatrixXd forward_hz;   ///< modes x speeds
  Eigen::MatrixXd backward_hz;  ///< modes x speeds
};
CampbellData campbell_diagram(const RotorFe& fe, const std::vector<int>& spring_nodes, double k_N_m,
                              int modes, const Eigen::VectorXd& speeds_rad_s);

}  // namespace amb::rotor
