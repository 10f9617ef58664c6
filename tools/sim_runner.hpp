#pragma once
// amb-sim: plant, cable and controller in one process, lockstep, through exactly the code paths that
// the distributed processes use (PlantBackend, LockstepLink, Controller). It is the reference that a
// distributed lockstep run must reproduce bit for bit.
#include <filesystem>
#include <functional>
#include <string>

#include "core/experiment/experiment.hpp"

namespace amb::sim {

struct SimOutcome {
  std::int64_t steps = 0;
  bool solver_failed = false;
  std::string solver_error;
  double wall_s = 0.0;
  bool landed = false;             // the rig's landing finished ([landing] enabled)
  std::string landing_reason = "none";
  /// feedback = "state" (core/backend/rotor_design_truth.hpp): how exactly the unbalance maps to
  /// bearing-plane forces and the gravity to an input disturbance (relative residuals); -1: output feedback.
  double truth_exosystem_residual = -1.0;
  double truth_gravity_residual = -1.0;
};

/// Runs the experiment and writes out_dir/log.h5 (the run folder's files are written by the caller
/// through monitor::write_run_folder). `progress` is called about once per simulated 10% with the
/// fraction done.
SimOutcome run_lockstep_sim(const experiment::Experiment& e, const std::filesystem::path& log_h5,
                            const std::function<void(double)>& progress = {});

}  // namespace amb::sim
