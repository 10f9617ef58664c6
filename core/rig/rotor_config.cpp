#include "core/rig/rotor_config.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include "core/config/limits.hpp"
#include "core/config/toml_reader.hpp"
#include "core/rig/speed_profile.hpp"
#include "core/util/error.hpp"

namespace amb::rotor {
namespace {

using config::format_number;
using config::non_negative;
using config::positive;
using config::TableReader;

std::string indexed(const std::string& path, const std::string& key, std::size_t i) {
  return (path.empty() ? key : path + "." + key) + "[" + std::to_string(i) + "]";
}

/// Checks that z lies on a station (within 1e-6 m) and fails naming the key otherwise.
void require_station(const TableReader& r, const std::string& key, double z, const std::vector<double>& st) {
  for (double s : st) {
    if (std::abs(s - z) <= 1e-6) return;
  }
  r.fail(key, format_number(z), "must coincide with one of rotor.stations_z_m");
}

RotorGeometry parse_geometry(const toml::table* t) {
  TableReader r(t, "rotor");
  RotorGeometry g;
  g.length_m = r.number("length_m", std::nullopt, positive());
  g.mass_kg = r.number("mass_kg", std::nullopt, positive());
  g.youngs_modulus_Pa = r.number("youngs_modulus_Pa", 2.07e11, positive());
  g.poisson_ratio = r.number("poisson_ratio", 0.29, config::in_range(0.0, 0.5, false, true));
  g.density_kg_m3 = r.number("density_kg_m3", 7850.0, positive());
  g.damping_mass_1_s = r.number("damping_mass_1_s", 0.0, non_negative());
  g.damping_stiffness_s = r.number("damping_stiffness_s", 0.0, non_negative());
  g.stations_z_m = r.number_array("stations_z_m", std::nullopt);
  const auto& st = g.stations_z_m;
  if (st.size() < 2)
    r.fail("stations_z_m", std::to_string(st.size()) + " entries", "needs at least 2 stations");
  for (std::size_t i = 0; i < st.size(); ++i) {
    const std::string key = "stations_z_m[" + std::to_string(i) + "]";
    if (i == 0 && std::abs(st[0]) > 1e-9) r.fail(key, format_number(st[0]), "the first station must be at 0");
    if (i > 0 && !(st[i] > st[i - 1])) {
      r.fail(key, format_number(st[i]),
             "stations must increase strictly (previous is " + format_number(st[i - 1]) + ")");
    }
  }
  if (std::abs(st.back() - g.length_m) > 1e-6) {
    r.fail("stations_z_m[" + std::to_string(st.size() - 1) + "]", format_number(st.back()),
           "the last station must be at rotor.length_m = " + format_number(g.length_m));
  }

  const auto sections = r.table_array("shaft_section");
  if (sections.empty()) r.fail("shaft_section", "none", "at least one [[rotor.shaft_section]] is required");
  double z_prev = 0.0;
  for (std::size_t i = 0; i < sections.size(); ++i) {
    TableReader s(sections[i], indexed("rotor", "shaft_section", i));
    ShaftSection sec;
    sec.z_end_m = s.number("z_end_m", std::nullopt, positive());
    if (!(sec.z_end_m > z_prev)) {
      s.fail("z_end_m", format_number(sec.z_end_m),
             "sections must end at increasing z (previous ends at " + format_number(z_prev) + ")");
    }
    sec.outer_diameter_m = s.number("outer_diameter_m", std::nullopt, positive());
    sec.inner_diameter_m = s.number("inner_diameter_m", 0.0, non_negative());
    if (sec.inner_diameter_m >= sec.outer_diameter_m) {
      s.fail("inner_diameter_m", format_number(sec.inner_diameter_m),
             "must be smaller than outer_diameter_m = " + format_number(sec.outer_diameter_m));
    }
    s.finish();
    z_prev = sec.z_end_m;
    g.sections.push_back(sec);
  }
  if (std::abs(z_prev - g.length_m) > 1e-6) {
    r.fail("shaft_section[" + std::to_string(sections.size() - 1) + "].z_end_m", format_number(z_prev),
           "the last section must end at rotor.length_m = " + format_number(g.length_m));
  }

  const auto disks = r.table_array("disk");
  for (std::size_t i = 0; i < disks.size(); ++i) {
    TableReader s(disks[i], indexed("rotor", "disk", i));
    Disk d;
    d.name = s.string("name", "disk" + std::to_string(i + 1));
    d.z_m = s.number("z_m", std::nullopt, non_negative());
    require_station(s, "z_m", d.z_m, st);
    d.mass_kg = s.number("mass_kg", std::nullopt, positive());
    d.outer_diameter_m = s.number("outer_diameter_m", std::nullopt, positive());
    d.bore_diameter_m = s.number("bore_diameter_m", 0.0, non_negative());
    if (d.bore_diameter_m >= d.outer_diameter_m) {
      s.fail("bore_diameter_m", format_number(d.bore_diameter_m),
             "must be smaller than outer_diameter_m = " + format_number(d.outer_diameter_m));
    }
    d.thickness_m = s.number("thickness_m", std::nullopt, positive());
    s.finish();
    g.disks.push_back(d);
  }
  const auto journals = r.table_array("journal");
  for (std::size_t i = 0; i < journals.size(); ++i) {
    TableReader s(journals[i], indexed("rotor", "journal", i));
    Journal j;
    j.name = s.string("name", std::nullopt);
    j.z_m = s.number("z_m", std::nullopt, non_negative());
    require_station(s, "z_m", j.z_m, st);
    j.outer_diameter_m = s.number("outer_diameter_m", std::nullopt, positive());
    j.length_m = s.number("length_m", std::nullopt, positive());
    j.stacking_factor = s.number("stacking_factor", 0.95, config::in_range(0.0, 1.0, true, false));
    s.finish();
    g.journals.push_back(j);
  }
  const auto collars = r.table_array("collar");
  for (std::size_t i = 0; i < collars.size(); ++i) {
    TableReader s(collars[i], indexed("rotor", "collar", i));
    Collar c;
    c.name = s.string("name", "collar" + std::to_string(i + 1));
    c.z_m = s.number("z_m", std::nullopt, non_negative());
    require_station(s, "z_m", c.z_m, st);
    c.mass_kg = s.number("mass_kg", std::nullopt, positive());
    c.polar_inertia_kg_m2 = s.number("polar_inertia_kg_m2", 0.0, non_negative());
    c.transverse_inertia_kg_m2 = s.number("transverse_inertia_kg_m2", 0.0, non_negative());
    s.finish();
    g.collars.push_back(c);
  }
  (void)r.table("calibration");  // read by parse_calibration
  r.finish();
  return g;
}

Calibration parse_calibration(const toml::table* t) {
  TableReader r(t, "rotor.calibration");
  Calibration c;
  c.support_stiffness_N_m = r.number("support_stiffness_N_m", 2.5e6, positive());
  c.free_free_hz = r.number_array("free_free_hz", std::vector<double>{224.0, 549.0, 982.0});
  c.supported_hz = r.number_array("supported_hz", std::vector<double>{52.2, 88.8, 243.0, 552.0, 982.0});
  c.modes_kept = static_cast<int>(r.integer("modes_kept", 5, config::in_range(2, 20)));
  r.finish();
  return c;
}

AmbParams parse_amb(const toml::table* t, const std::string& path, bool support, const RotorGeometry& g) {
  TableReader r(t, path);
  AmbParams a;
  a.name = r.string("name", std::nullopt);
  a.z_m = r.number("z_m", std::nullopt, non_negative());
  require_station(r, "z_m", a.z_m, g.stations_z_m);
  if (support) {
    a.sensor_z_m = r.number("sensor_z_m", std::nullopt, non_negative());
    require_station(r, "sensor_z_m", a.sensor_z_m, g.stations_z_m);
  }
  a.current_gain_N_A = r.number("current_gain_N_A", std::nullopt, positive());
  a.negative_stiffness_N_m = r.number("negative_stiffness_N_m", std::nullopt, positive());
  a.bias_current_A = r.number("bias_current_A", std::nullopt, positive());
  a.air_gap_m = r.number("air_gap_m", std::nullopt, positive());
  r.finish();
  return a;
}

}  // namespace

RotorRigConfig parse_rotor_rig(const toml::table& root) {
  TableReader r(&root, "");
  RotorRigConfig c;
  c.name = r.string("name", "rotor");
  c.sample_rate_hz = r.number("sample_rate_hz", 12000.0, positive());
  c.max_speed_rpm = r.number("max_speed_rpm", std::nullopt, positive());
  const toml::table* rotor = r.table("rotor");
  if (rotor == nullptr) throw ConfigError("rotor: required table is missing");
  c.geometry = parse_geometry(rotor);
  {
    TableReader rr(rotor, "rotor");
    c.calibration = parse_calibration(rr.table("calibration"));
  }

  const auto bearings = r.table_array("bearing");
  if (bearings.size() != 2) {
    r.fail("bearing", std::to_string(bearings.size()) + " tables",
           "exactly two [[bearing]] (NDE, DE) are required");
  }
  for (std::size_t i = 0; i < bearings.size(); ++i) {
    c.bearings.push_back(parse_amb(bearings[i], indexed("", "bearing", i), true, c.geometry));
  }
  const auto exciters = r.table_array("exciter");
  for (std::size_t i = 0; i < exciters.size(); ++i) {
    c.exciters.push_back(parse_amb(exciters[i], indexed("", "exciter", i), false, c.geometry));
  }
  {
    TableReader a(r.table("amplifier"), "amplifier");
    auto& p = c.amplifier;
    p.dc_gain_A_V = a.number("dc_gain_A_V", 2.5, positive());
    p.pole1_rad_s = a.number("pole1_rad_s", 13820.0, positive());
    p.pole2_rad_s = a.number("pole2_rad_s", 28270.0, positive());
    p.damping_ratio = a.number("damping_ratio", 0.55, positive());
    p.natural_frequency_rad_s = a.number("natural_frequency_rad_s", 16210.0, positive());
    p.command_limit_V = a.number("command_limit_V", 10.0, positive());
    p.coil_current_limit_A = a.number("coil_current_limit_A", 10.0, positive());
    a.finish();
  }
  {
    TableReader s(r.table("sensor"), "sensor");
    auto& p = c.sensor;
    p.gain_V_m = s.number("gain_V_m", 8000.0, positive());
    p.range_V = s.number("range_V", 10.0, positive());
    p.aaf_order = static_cast<int>(s.integer("aaf_order", 8, config::in_range(2, 16)));
    if (p.aaf_order % 2 != 0) s.fail("aaf_order", std::to_string(p.aaf_order), "must be even");
    p.aaf_stopband_attenuation_dB = s.number("aaf_stopband_attenuation_dB", 30.0, positive());
    p.aaf_stopband_edge_hz = s.number("aaf_stopband_edge_hz", 4000.0, positive());
    s.finish();
  }
  {
    TableReader s(r.table("sampling_filter"), "sampling_filter");
    auto& p = c.sampling_filter;
    p.count = static_cast<int>(s.integer("count", 2, config::in_range(0, 4)));
    p.cutoff_hz = s.number("cutoff_hz", 40000.0, positive());
    p.damping_ratio = s.number("damping_ratio", 0.7071, positive());
    s.finish();
  }
  {
    TableReader s(r.table("computational_delay"), "computational_delay");
    auto& p = c.delay;
    p.phase_deg = s.number("phase_deg", 23.0, config::in_range(0.0, 180.0, true, true));
    p.at_frequency_hz = s.number("at_frequency_hz", 1000.0, positive());
    p.pade_order = static_cast<int>(s.integer("pade_order", 2, config::in_range(1, 8)));
    s.finish();
  }
  {
    TableReader s(r.table("gain_delay"), "gain_delay");
    auto& p = c.gain_delay;
    p.pade_order = static_cast<int>(s.integer("pade_order", 4, config::in_range(1, 8)));
    p.fit_min_hz = s.number("fit_min_hz", 10.0, positive());
    p.fit_max_hz = s.number("fit_max_hz", 1200.0, positive());
    if (p.fit_max_hz <= p.fit_min_hz) {
      s.fail("fit_max_hz", format_number(p.fit_max_hz),
             "must exceed fit_min_hz = " + format_number(p.fit_min_hz));
    }
    s.finish();
  }
  {
    TableReader s(r.table("touchdown"), "touchdown");
    auto& p = c.touchdown;
    p.clearance_m = s.number("clearance_m", 0.25e-3, positive());
    p.stiffness_N_m = s.number("stiffness_N_m", 1e8, positive());
    p.damping_N_s_m = s.number("damping_N_s_m", 2000.0, non_negative());
    p.friction_coefficient = s.number("friction_coefficient", 0.1, non_negative());
    p.sleeve_radius_m = s.number("sleeve_radius_m", 0.0225, positive());
    for (const auto& b : c.bearings) {
      if (p.clearance_m >= b.air_gap_m) {
        s.fail("clearance_m", format_number(p.clearance_m),
               "must be smaller than the air gap of bearing " + b.name + " (" + format_number(b.air_gap_m) +
                   " m)");
      }
    }
    s.finish();
  }
  r.table("fallback");  // the rig's fallback controller: rig/fallback_gains.hpp
  r.table("landing");   // the rest position of a landing: experiment/safety_settings.hpp
  r.finish();
  return c;
}

RotorRigConfig load_rotor_rig(const std::string& path) {
  const toml::table root = config::parse_file(path);
  try {
    return parse_rotor_rig(root);
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

double load_capacity_N(const AmbParams& amb, const AmplifierParams& amplifier) {
  const double i_max = std::min(amplifier.coil_current_limit_A,
                                amb.bias_current_A + amplifier.dc_gain_A_V * amplifier.command_limit_V);
  return amb.current_gain_N_A * i_max * i_max / (4.0 * amb.bias_current_A);
}

double max_unbalance_kg_m(const RotorRigConfig& rig) {
  double force_N = 0.0;
  for (const AmbParams& b : rig.bearings) force_N += load_capacity_N(b, rig.amplifier);
  const double w_max = rig.max_speed_rpm * plant::kRpmToRadS;
  return force_N / (w_max * w_max);
}

RotorScenario parse_rotor_scenario(const toml::table* table, const RotorRigConfig& rig,
                                   const std::string& base_dir) {
  TableReader r(table, "plant");
  RotorScenario s;
  double support_capacity_N = 0.0;
  for (const AmbParams& b : rig.bearings) support_capacity_N += load_capacity_N(b, rig.amplifier);
  const double clearance_m = rig.touchdown.clearance_m;
  const config::NumberCheck within_clearance =
      config::in_range(-clearance_m, clearance_m, false, false, "the rig file's touchdown.clearance_m");
  const config::NumberCheck phase = config::in_range(-config::kMaxPhase_deg, config::kMaxPhase_deg);

  s.force_law = r.string("force_law", "nonlinear", {"linear", "nonlinear"}) == "linear"
                    ? ForceLaw::kLinear
                    : ForceLaw::kNonlinear;
  s.integrator = r.string("integrator", "cvode", {"cvode", "exact"}) == "exact" ? IntegratorKind::kExact
                                                                                : IntegratorKind::kCvode;
  s.linear_solver = r.string("linear_solver", "klu", {"dense", "klu"}) == "dense" ? LinearSolverKind::kDense
                                                                                  : LinearSolverKind::kKlu;
  s.gyroscopics = r.boolean("gyroscopics", true);
  s.touchdown = r.boolean("touchdown", true);
  // The rotor's weight must be within what the two support AMBs can carry together (load_capacity_N).
  s.gravity_m_s2 = r.number("gravity_m_s2", 9.81,
                            config::in_range(0.0, support_capacity_N / rig.geometry.mass_kg, false, false,
                                             "the support AMBs' load capacity over rotor.mass_kg"));
  s.rel_tol = r.number("rel_tol", 1e-5, config::in_range(1e-14, 1e-2));
  // A tolerance beyond the clearance would not resolve the rotor's position at all.
  s.abs_tol_displacement_m =
      r.number("abs_tol_displacement_m", 1e-8,
               config::in_range(0.0, clearance_m, true, false, "the rig file's touchdown.clearance_m"));
  s.initial_nde_x_m = r.number("initial_nde_x_m", 0.0, within_clearance);
  s.initial_nde_y_m = r.number("initial_nde_y_m", 0.0, within_clearance);
  s.initial_de_x_m = r.number("initial_de_x_m", 0.0, within_clearance);
  s.initial_de_y_m = r.number("initial_de_y_m", 0.0, within_clearance);
  // The touchdown bearing is round: each plane's radial displacement is within the clearance too.
  for (const auto& [plane, x, y] : {std::tuple{"nde", s.initial_nde_x_m, s.initial_nde_y_m},
                                    std::tuple{"de", s.initial_de_x_m, s.initial_de_y_m}}) {
    if (std::hypot(x, y) > clearance_m) {
      r.fail(std::string("initial_") + plane + "_y_m", format_number(y),
             "with initial_" + std::string(plane) + "_x_m = " + format_number(x) + " the radius " +
                 format_number(std::hypot(x, y)) +
                 " m is beyond the rig file's touchdown.clearance_m = " + format_number(clearance_m));
    }
  }

  if (const toml::table* sp = r.table("speed")) {
    TableReader q(sp, "plant.speed");
    s.speed = plant::SpeedProfile::from_config(q, base_dir, rig.max_speed_rpm);
    q.finish();
  }
  // U w_max^2 of all the planes together within what the support AMBs carry (max_unbalance_kg_m).
  const double max_unbalance = max_unbalance_kg_m(rig);
  const config::NumberCheck unbalance_range = config::in_range(
      0.0, max_unbalance, false, false, "the support AMBs' load capacity at the rig file's max_speed_rpm");
  double unbalance_sum = 0.0;
  const auto unb = r.table_array("unbalance");
  for (std::size_t i = 0; i < unb.size(); ++i) {
    TableReader q(unb[i], indexed("plant", "unbalance", i));
    UnbalancePlane u;
    u.z_m = q.number("z_m", std::nullopt,
                     config::in_range(0.0, rig.geometry.length_m, false, false, "rotor.length_m"));
    require_station(q, "z_m", u.z_m, rig.geometry.stations_z_m);
    u.unbalance_kg_m = q.number("unbalance_kg_m", std::nullopt, unbalance_range);
    unbalance_sum += u.unbalance_kg_m;
    if (unbalance_sum > max_unbalance) {
      q.fail("unbalance_kg_m", format_number(u.unbalance_kg_m),
             "the planes together (" + format_number(unbalance_sum) + " kg m) exceed " +
                 format_number(max_unbalance) +
                 " kg m, what the support AMBs carry at the rig file's max_speed_rpm");
    }
    u.phase_rad = q.number("phase_deg", 0.0, phase) * std::numbers::pi / 180.0;
    q.finish();
    s.unbalance.push_back(u);
  }
  const auto exc = r.table_array("exciter_force");
  for (std::size_t i = 0; i < exc.size(); ++i) {
    TableReader q(exc[i], indexed("plant", "exciter_force", i));
    ExciterForce f;
    f.exciter = q.string("exciter", std::nullopt, {"MID", "QTR"});
    const AmbParams* exciter = nullptr;
    for (const AmbParams& e : rig.exciters) {
      if (e.name == f.exciter) exciter = &e;
    }
    if (exciter == nullptr)
      q.fail("exciter", '"' + f.exciter + '"', "the rig file has no exciter of that name");
    const double capacity_N = load_capacity_N(*exciter, rig.amplifier);
    const std::string capacity_source = "the load capacity of exciter " + f.exciter;
    f.axis = q.string("axis", std::nullopt, {"x", "y"});
    f.amplitude_N = q.number("amplitude_N", std::nullopt,
                             config::in_range(0.0, capacity_N, false, false, capacity_source));
    f.frequency_hz = q.number("frequency_hz", 0.0,
                              config::in_range(0.0, 0.5 * rig.sample_rate_hz, false, false,
                                               "the Nyquist frequency of the rig file's sample_rate_hz"));
    f.phase_rad = q.number("phase_deg", 0.0, phase) * std::numbers::pi / 180.0;
    f.offset_N =
        q.number("offset_N", 0.0, config::in_range(-capacity_N, capacity_N, false, false, capacity_source));
    if (f.amplitude_N + std::abs(f.offset_N) > capacity_N) {
      q.fail("offset_N", format_number(f.offset_N),
             "with amplitude_N = " + format_number(f.amplitude_N) + " the force reaches " +
                 format_number(f.amplitude_N + std::abs(f.offset_N)) + " N, beyond " + capacity_source +
                 " (" + format_number(capacity_N) + " N)");
    }
    q.finish();
    s.exciter_forces.push_back(f);
  }
  r.finish();
  return s;
}

}  // namespace amb::rotor
