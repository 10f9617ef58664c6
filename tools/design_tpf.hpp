#pragma once
// `amb-design tpf --model design.mat --out tpf.mat`: the TPF law with the largest delay bound
// (dissertation 5.1.1) for a design model, by LMI path-following (core/tpf/path_following.hpp).
#include <string>

#include "core/tpf/path_following.hpp"

namespace amb::tools {

/// Loads A and B from `model_mat` (as written by numerics::save_state_space), runs the path-following
/// with `options`, logging every iteration with spdlog (iteration, Dbar, alpha, omega, h_step, progress
/// and ETA), writes W, K, alpha, omega, Dbar, A, B and path to `out_mat`, then checks (4.9) on the file's
/// contents by eigenvalues.
/// Returns 0 on success, amb::kExitBadInput (2) for bad input (unreadable or malformed model, bad
/// options, no feasible starting point; the reason is logged), amb::kExitRunFailed (1) if the written
/// design fails the final check.
int design_tpf(const std::string& model_mat, const std::string& out_mat, const tpf::TpfOptions& options);

}  // namespace amb::tools
