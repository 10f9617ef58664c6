#pragma once
// Description of the flexible-rotor AMB test rig (dissertation ch. 3) and of one simulated run on it.
//
//   RotorRigConfig  what the rig is: rotor geometry, AMBs, electronics, touchdown bearings
//                   (configs/rigs/rotor.toml, read by parse_rotor_rig / load_rotor_rig)
//   RotorScenario   what happens in a run: force law, speed profile, unbalance, exciter forces,
//                   initial state, integrator (an experiment's [plant] table, read by parse_rotor_scenario)
//
// Both are plain data; every parse function reads its table strictly (amb::config::TableReader: unknown
// keys are rejected) and throws amb::ConfigError naming the key and the value, e.g.
//   "rotor.shaft_section[2].outer_diameter_m = -0.05: must be > 0".
#include <toml++/toml.h>

#include <array>
#include <string>
#include <vector>

#include "core/rig/speed_profile.hpp"

namespace amb::rotor {

/// Sensor and command channels of the rotor rig, in this order.
inline const std::array<std::string, 4> kRotorChannels = {"NDEX", "NDEY", "DEX", "DEY"};
/// The channels of each axis in the 4-channel order NDEX, NDEY, DEX, DEY: x = {0, 2}, y = {1, 3}.
inline constexpr std::array<std::array<int, 2>, 2> kAxisChannels = {{{0, 2}, {1, 3}}};

struct ShaftSection {
  double z_end_m = 0.0;  ///< the section runs from the previous z_end_m (or 0) to here
  double outer_diameter_m = 0.0;
  double inner_diameter_m = 0.0;
};

/// A rigid disk on the shaft (annulus): mass and inertias added at one station.
struct Disk {
  std::string name;
  double z_m = 0.0;
  double mass_kg = 0.0;
  double outer_diameter_m = 0.0;
  double bore_diameter_m = 0.0;
  double thickness_m = 0.0;
};

/// A laminated AMB journal (mass-inertia element; its bore is the local shaft diameter).
struct Journal {
  std::string name;
  double z_m = 0.0;
  double outer_diameter_m = 0.0;
  double length_m = 0.0;
  double stacking_factor = 0.95;
};

/// Any other lumped mass-inertia item.
struct Collar {
  std::string name;
  double z_m = 0.0;
  double mass_kg = 0.0;
  double polar_inertia_kg_m2 = 0.0;
  double transverse_inertia_kg_m2 = 0.0;
};

struct RotorGeometry {
  double length_m = 0.0;
  double mass_kg = 0.0;  ///< nominal total mass; the parts must add up to it within 1 %
  double youngs_modulus_Pa = 0.0;
  double poisson_ratio = 0.0;
  double density_kg_m3 = 0.0;
  double damping_mass_1_s = 0.0;     ///< alpha in D = alpha M + beta K
  double damping_stiffness_s = 0.0;  ///< beta
  std::vector<double> stations_z_m;
  std::vector<ShaftSection> sections;
  std::vector<Disk> disks;
  std::vector<Journal> journals;
  std::vector<Collar> collars;
};

/// Table 3.2 targets and the modal truncation.
struct Calibration {
  double support_stiffness_N_m = 2.5e6;
  std::vector<double> free_free_hz;
  std::vector<double> supported_hz;
  int modes_kept = 5;
};

/// One radial AMB (support or exciter), linearised as f = k_x x + k_i i per axis (3.4).
struct AmbParams {
  std::string name;
  double z_m = 0.0;
  double sensor_z_m = 0.0;  ///< support AMBs only
  double current_gain_N_A = 0.0;
  double negative_stiffness_N_m = 0.0;
  double bias_current_A = 0.0;
  double air_gap_m = 0.0;
  /// Gap of the nonlinear law (3.3) that reproduces both k_i and k_x: g_e = I_b k_i / k_x.
  double effective_gap_m() const { return bias_current_A * current_gain_N_A / negative_stiffness_N_m; }
};

struct AmplifierParams {
  double dc_gain_A_V = 2.5;
  double pole1_rad_s = 13820.0;
  double pole2_rad_s = 28270.0;
  double damping_ratio = 0.55;
  double natural_frequency_rad_s = 16210.0;
  double command_limit_V = 10.0;
  double coil_current_limit_A = 10.0;
};

struct SensorParams {
  double gain_V_m = 8000.0;
  double range_V = 10.0;  // ADC range of the DSP board
  int aaf_order = 8;
  double aaf_stopband_attenuation_dB = 30.0;
  double aaf_stopband_edge_hz = 4000.0;
};

struct SamplingFilterParams {
  int count = 2;
  double cutoff_hz = 40000.0;
  double damping_ratio = 0.7071;
};

struct DelayParams {
  double phase_deg = 23.0;
  double at_frequency_hz = 1000.0;
  int pade_order = 2;
  double delay_s() const { return phase_deg / 360.0 / at_frequency_hz; }
};

struct GainDelayParams {
  int pade_order = 4;
  double fit_min_hz = 10.0;
  double fit_max_hz = 1200.0;
};

struct TouchdownParams {
  double clearance_m = 0.25e-3;  ///< Cmin of ISO 14839-2
  double stiffness_N_m = 1e8;
  double damping_N_s_m = 2000.0;
  double friction_coefficient = 0.1;
  double sleeve_radius_m = 0.0225;
};

struct RotorRigConfig {
  std::string name = "rotor";
  double sample_rate_hz = 12000.0;
  double max_speed_rpm = 18000.0;  ///< the drive's maximum (sec. 3.1.1); bounds every speed of a run
  RotorGeometry geometry;
  Calibration calibration;
  std::vector<AmbParams> bearings;  ///< exactly two: NDE, DE
  std::vector<AmbParams> exciters;  ///< MID, QTR (may be empty)
  AmplifierParams amplifier;
  SensorParams sensor;
  SamplingFilterParams sampling_filter;
  DelayParams delay;
  GainDelayParams gain_delay;
  TouchdownParams touchdown;
};

/// Reads the root table of a rig file (configs/rigs/rotor.toml). Throws amb::ConfigError.
RotorRigConfig parse_rotor_rig(const toml::table& root);

/// The largest force one radial AMB can give along one axis, from its rig-file values: the nonlinear law
/// (3.3) f = kappa [(Ib + i)^2 / (g - x)^2 - (Ib - i)^2 / (g + x)^2], kappa = k_i g^2 / (4 Ib), at the centre
/// with one coil at its largest current I_max and the opposite one off: f_max = k_i I_max^2 / (4 Ib).
/// I_max is the coil current limit, or less if the amplifier cannot drive that much (Ib + g_a u_max).
double load_capacity_N(const AmbParams& amb, const AmplifierParams& amplifier);

/// The largest unbalance (kg m, summed over the planes) whose force at the rig's maximum speed, U w_max^2
/// (5.8), the two support AMBs could carry together: (f_max,NDE + f_max,DE) / w_max^2. Gravity's share is
/// not subtracted: this bounds what the rotor could physically carry, not what a controller holds.
double max_unbalance_kg_m(const RotorRigConfig& rig);
/// parse_file + parse_rotor_rig. Throws amb::ConfigError (also for a missing file).
RotorRigConfig load_rotor_rig(const std::string& path);

struct UnbalancePlane {
  double z_m = 0.0;
  double unbalance_kg_m = 0.0;  ///< eccentricity times unbalance mass: force = U omega^2 (5.8)
  double phase_rad = 0.0;
};

/// A sinusoidal force from one exciter AMB (disturbance input).
struct ExciterForce {
  std::string exciter;  ///< "MID" or "QTR"
  std::string axis;     ///< "x" or "y"
  double amplitude_N = 0.0;
  double frequency_hz = 0.0;
  double phase_rad = 0.0;
  double offset_N = 0.0;
};

enum class ForceLaw { kLinear, kNonlinear };
enum class IntegratorKind { kCvode, kExact };
/// How CVODE factors its Newton matrix: SUNDIALS' dense LU, or SuiteSparse's KLU on the sparse Jacobian.
enum class LinearSolverKind { kDense, kKlu };

struct RotorScenario {
  ForceLaw force_law = ForceLaw::kNonlinear;
  IntegratorKind integrator = IntegratorKind::kCvode;
  /// KLU: the same trajectory within the tolerances at 0.46 times the dense solver's cost per sample
  /// (bench/rotor_bench.cpp, docs/performance.md 2026-12-17).
  LinearSolverKind linear_solver = LinearSolverKind::kKlu;
  bool gyroscopics = true;
  bool touchdown = true;
  double gravity_m_s2 = 9.81;
  plant::SpeedProfile speed;  ///< the lead's shared profile (core/rig/speed_profile.hpp)
  std::vector<UnbalancePlane> unbalance;
  std::vector<ExciterForce> exciter_forces;
  /// Initial rotor displacement at the NDE and DE bearing planes (x and y, m); the rotor starts at rest,
  /// electronics at zero.
  double initial_nde_x_m = 0.0, initial_nde_y_m = 0.0, initial_de_x_m = 0.0, initial_de_y_m = 0.0;
  // CVODE tolerances. The absolute one is set at the displacement level and scaled per state: 10 nm is
  // a quarter of the ADC quantum (16 bit over +-10 V at 8 mV/um: 38 nm) and far below probe noise, and it
  // keeps one sample of the full nonlinear plant near 16 us (bench/rotor_bench.cpp).
  double rel_tol = 1e-5;
  double abs_tol_displacement_m = 1e-8;
};

/// Reads a scenario table (an experiment's [plant] table; nullptr gives the defaults) for the rig `rig`.
/// Keys and their ranges (the rig's values from its file):
///   force_law = "linear" | "nonlinear", integrator = "cvode" | "exact", gyroscopics, touchdown,
///   linear_solver = "klu" | "dense" (CVODE's Newton matrix: sparse KLU, the default, or dense LU),
///   gravity_m_s2            [0, (f_max,NDE + f_max,DE) / rotor.mass_kg]: the support AMBs carry the rotor
///   rel_tol                 [1e-14, 1e-2]
///   abs_tol_displacement_m  (0, touchdown.clearance_m]
///   initial_{nde,de}_{x,y}_m  [-clearance_m, clearance_m], and each plane's radius within clearance_m
///   [speed] as plant::SpeedProfile::from_config (constant, ramp, piecewise, file), speeds within
///           [0, max_speed_rpm], times within [0, config::kMaxRunDuration_s]
///   [[unbalance]] z_m (a station), unbalance_kg_m [0, max_unbalance_kg_m] (all planes together too),
///                 phase_deg [-360, 360]
///   [[exciter_force]] exciter, axis, amplitude_N and |offset_N| (together within the exciter's
///                 load_capacity_N), frequency_hz [0, Nyquist], phase_deg [-360, 360].
/// `base_dir` resolves a relative speed-file path. Throws amb::ConfigError naming the key and the value.
RotorScenario parse_rotor_scenario(const toml::table* table, const RotorRigConfig& rig,
                                   const std::string& base_dir = ".");

}  // namespace amb::rotor
