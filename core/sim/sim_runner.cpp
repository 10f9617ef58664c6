#include "core/sim/sim_runner.hpp"

#include <chrono>
#include <cmath>

#include "core/monitor/sample_log.hpp"
#include "core/sim/lockstep_link.hpp"
#include "core/sim/records.hpp"

namespace amb::sim {

namespace {
std::int64_t sim_stamp_ns(std::int64_t step, double ts) {
  return static_cast<std::int64_t>(std::llround(static_cast<double>(step) * ts * 1e9));
}
}  // namespace

SimOutcome run_lockstep_sim(const Experiment& e, const std::filesystem::path& log_h5,
                            const std::function<void(double)>& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  auto plant = make_plant(e);
  const plant::PlantInfo& info = plant->info();
  auto controller = make_controller(e, info);
  controller->activate();
  LockstepLink link(e.link, e.sample_time_s, e.min_loop_steps, info.command_channels.size());
  monitor::SampleLogWriter log(log_h5.string(), log_metadata(e, info));

  SimOutcome out;
  plant::Measurement m;
  plant::Truth truth;
  control::ControllerInput cin;
  control::ControllerOutput cout;
  RigCommand rc;
  const std::uint32_t id = e.rig_id;
  const std::int64_t tenth = std::max<std::int64_t>(1, e.steps / 10);
  for (std::int64_t k = 0; k < e.steps; ++k) {
    plant->measure(m);
    const std::int64_t stamp = sim_stamp_ns(k, e.sample_time_s);
    monitor::SensorRecord sr = to_sensor_record(m, id, stamp);
    if (k + 1 == e.steps) sr.status_flags |= 4u;  // kSensorFinal
    log.append(monitor::Stream::kSensorSubsea, sr);

    const HopFate up = link.on_sensor(k);
    log.append(monitor::LinkSampleRecord{id, 0, static_cast<std::uint64_t>(k), up.delay_ns,
                                         static_cast<std::uint8_t>(!up.delivered),
                                         static_cast<std::uint8_t>(up.duplicated)});
    if (up.delivered) {
      monitor::SensorRecord shore = sr;
      shore.link_delay_ns = up.delay_ns;
      log.append(monitor::Stream::kSensorShore, shore);
      cin.step = k;
      cin.sensor_V = m.sensor_V;
      const double r = reference_V(e, info, k);
      for (std::size_t i = 0; i < cin.sensor_V.size; ++i) cin.sensor_V[i] -= r;
      cin.speed_rad_s = m.speed_rad_s;
      cin.rotor_angle_rad = m.rotor_angle_rad;
      controller->update(cin, cout);
      const std::uint32_t flags = cout.saturated ? 4u : 0u;
      log.append(monitor::Stream::kCommandShore,
                 to_command_record(id, k, 0, stamp, cout.command_V, flags, 0));
      const HopFate dn = link.on_command(k, cout.command_V, flags);
      log.append(monitor::LinkSampleRecord{id, 1, static_cast<std::uint64_t>(k), dn.delay_ns,
                                           static_cast<std::uint8_t>(!dn.delivered),
                                           static_cast<std::uint8_t>(dn.duplicated)});
    }
    // The command for this step is resolved now (min_loop_steps >= 1).
    if (!link.next_rig_command(rc)) {
      out.solver_failed = true;
      out.solver_error = "lockstep link did not resolve step " + std::to_string(k);
      break;
    }
    log.append(monitor::Stream::kCommandSubsea, to_command_record(id, rc.from_step, rc.apply_step, stamp,
                                                                  rc.command_V, rc.flags, rc.link_delay_ns));
    // Truth at t_k with the command held over [t_k, t_k+1), then the step.
    plant->truth(truth);
    log.append(to_truth_record(truth, m, rc, id, k));
    const plant::StepStatus st = plant->step(rc.command_V);
    out.steps = k + 1;
    if (st != plant::StepStatus::kOk) {
      out.solver_failed = true;
      out.solver_error = "plant step " + std::to_string(k) + " failed: " + plant->last_error();
      break;
    }
    if (progress && (k + 1) % tenth == 0) progress(static_cast<double>(k + 1) / static_cast<double>(e.steps));
  }
  log.close();
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return out;
}

}  // namespace amb::sim
