#pragma once
// `amb-design model`: builds every model of the rotor rig from its rig file and writes them as .mat
// files (docs/architecture.md section 8), returning the model report (frequencies against table 3.2, state counts,
// open-loop unstable poles, electronics figures, Hankel singular values).
//
// Files written into out_dir (created if missing):
//   full.mat        (3.10)  A, B, C, D, Ts = 0, input_names, output_names, state_names, plus Bw and
//                           disturbance_names (exciter forces in N)
//   design.mat      (3.12)  36 states
//   gain_delay.mat  (3.11)  16 states
//   amplifier.mat   (3.6)   16 states, 4 channels, V -> A
//   sensor.mat              32 states, 4 channels, m -> V (probe gain and anti-aliasing filter)
//   rotor_fe.mat            M, K, D, G (SI), node_position_m, bearing_dof_x, bearing_dof_y (1-based,
//                           NDE then DE), sensor_dof_x, sensor_dof_y, free_free_hz, supported_hz,
//                           mode_shapes_free_free (200 x 5, x-plane DOFs), campbell_speed_rad_s,
//                           campbell_forward_hz, campbell_backward_hz (5 MN/m supports, as fig. 3.8),
//                           hankel_singular_values (FE rotor on 2.5 MN/m supports)
//   bode.mat                frequency_hz and magnitude (dB) / phase (deg) of the full and the design
//                           model, NDEX -> NDEX and DEX -> NDEX (as fig. 3.10)
#include <string>

namespace amb::rotor {

/// Throws amb::ConfigError for a bad rig file or an unwritable directory.
std::string export_design_models(const std::string& rig_toml, const std::string& out_dir);

}  // namespace amb::rotor
