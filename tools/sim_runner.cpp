#include "tools/sim_runner.hpp"

#include <chrono>
#include <cmath>
#include <optional>
#include <vector>

#include "core/backend/plant_factory.hpp"
#include "core/backend/rotor_backend.hpp"
#include "core/backend/rotor_design_truth.hpp"
#include "core/control/dre_controller.hpp"
#include "core/dds/convert.hpp"
#include "core/design/controller_factory.hpp"
#include "core/link/lockstep_link.hpp"
#include "core/monitor/log_metadata.hpp"
#include "core/monitor/sample_log.hpp"
#include "core/safety/rig_supervisor.hpp"
#include "core/safety/shore_sync.hpp"
#include "core/util/error.hpp"

namespace amb::sim {

namespace {
std::int64_t sim_stamp_ns(std::int64_t step, double ts) {
  return static_cast<std::int64_t>(std::llround(static_cast<double>(step) * ts * 1e9));
}

/// [controller.regulator] feedback = "state": the rotor's truth as the controller's design state
/// (core/backend/rotor_design_truth.hpp), made at each step from the plant and kept in a ring by step, so
/// that the controller gets the truth of the sample it is handed (which the uplink has delayed).
class StateFeedbackTruth {
 public:
  using RotorBackend = plant::SimulatedBackend<rotor::RotorPlantModel>;
  /// Throws ConfigError unless the plant is the simulated rotor and the controller the DRE regulator.
  StateFeedbackTruth(const plant::PlantBackend& plant, const control::Controller& controller, int ring_steps)
      : plant_(dynamic_cast<const RotorBackend*>(&plant)) {
    const auto* dre = dynamic_cast<const control::DreRegulatorController*>(&controller);
    if (plant_ == nullptr || dre == nullptr || !dre->design().state_feedback) {
      throw ConfigError(
          "controller.regulator.feedback = \"state\": needs the simulated rotor and a time-varying "
          "regulator (method = \"dre\", \"frozen\" or \"table\")");
    }
    const rotor::RotorPlantModel& model = plant_->model();
    const control::DreDesign& d = dre->design();
    map_.emplace(model.models(), d.Phi, d.Gamma, model.ode().unbalance_input(), model.ode().gravity_force(),
                 static_cast<int>(d.Pd_d.cols()));
    forces_.assign(model.ode().unbalance_input().cols(), 0.0);
    ring_ = Eigen::MatrixXd::Zero(map_->size(), ring_steps);
    ring_step_.assign(static_cast<std::size_t>(ring_steps), -1);
  }
  /// The truth of step k (the plant at t_k, `held_V` over the interval before). Real-time safe.
  void record(std::int64_t k, const ChannelVector& held_V) noexcept {
    plant_->model().unbalance_forces(plant_->state(), forces_);
    const std::span<const double> t =
        map_->update(plant_->model().modal_state(plant_->state()), forces_, held_V);
    const auto slot = static_cast<long>(k % ring_.cols());
    for (long i = 0; i < ring_.rows(); ++i) ring_(i, slot) = t[static_cast<std::size_t>(i)];
    ring_step_[static_cast<std::size_t>(slot)] = k;
  }
  /// The truth of step k, or empty when it is no longer in the ring. Real-time safe.
  std::span<const double> at(std::int64_t k) const noexcept {
    const auto slot = static_cast<long>(k % ring_.cols());
    if (k < 0 || ring_step_[static_cast<std::size_t>(slot)] != k) return {};
    return {ring_.col(slot).data(), static_cast<std::size_t>(ring_.rows())};
  }
  const rotor::RotorDesignTruth& map() const { return *map_; }

 private:
  const RotorBackend* plant_;
  std::optional<rotor::RotorDesignTruth> map_;
  std::vector<double> forces_;
  Eigen::MatrixXd ring_;  // one column per step, modulo its size
  std::vector<std::int64_t> ring_step_;
};
}  // namespace

SimOutcome run_lockstep_sim(const experiment::Experiment& e, const std::filesystem::path& log_h5,
                            const std::function<void(double)>& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  auto plant = plant::make_plant(e);
  const plant::PlantInfo& info = plant->info();
  auto controller = control::make_controller(e);
  controller->activate();
  link::LockstepLink link(e.link, e.sample_time_s, e.min_loop_steps, info.command_channels.size());
  safety::RigSupervisor supervisor(e);
  monitor::SampleLogWriter log(log_h5.string(), monitor::log_metadata(e));
  std::optional<StateFeedbackTruth> state_truth;
  if (e.controller.regulator.enabled && e.controller.regulator.feedback == "state")
    state_truth.emplace(*plant, *controller, 2 * e.loop_steps + 16);

  // Every value takes the distributed run's path: plant -> message -> (link) -> controller -> message,
  // and each logged record is made from the message, as amb-monitor makes it (core/dds/convert.hpp).
  SimOutcome out;
  if (state_truth) {
    out.truth_exosystem_residual = state_truth->map().exosystem_residual();
    out.truth_gravity_residual = state_truth->map().gravity_residual();
  }
  plant::Measurement m;
  plant::Truth truth;
  control::ControllerInput cin;
  control::ControllerOutput cout;
  link::RigCommand rc, incoming;  // the shore's command of the step (the last valid one held), one taken
  rc.command_V.size = info.command_channels.size();
  std::int64_t newest_from = -1;  // the newest from_step of a valid command
  dds::RigHeld held;              // what acted over the last interval
  held.command_V.size = info.command_channels.size();
  safety::ShoreSync sync(e);
  control::ControllerInput blind_in;
  amb::msg::SensorSample sm;
  amb::msg::ActuatorCommand cm;
  amb::msg::RigTruth tm;
  amb::msg::LinkSampleEvent ev;
  monitor::SensorRecord sr;
  monitor::CommandRecord cr;
  monitor::TruthRecord tr;
  monitor::LinkSampleRecord lr;
  const std::uint32_t id = e.rig_id;
  const std::int64_t tenth = std::max<std::int64_t>(1, e.steps / 10);
  // The rig's half of step k, as amb-rig's RigLoop::apply_and_step: the supervisor decides what the coils
  // get, the truth at t_k with that command held over [t_k, t_k+1) is logged, the plant steps.
  auto rig_step = [&](std::int64_t k) {
    const ChannelVector& u = supervisor.step(k, m, rc, newest_from);
    const auto mode = static_cast<std::uint32_t>(supervisor.mode());
    supervisor.act_on(*plant);
    plant->truth(truth);
    dds::to_msg(truth, m, rc, u, mode, id, k, tm);
    tm.newest_from_step(newest_from < 0 ? dds::kNoCommand : static_cast<std::uint64_t>(newest_from));
    if (supervisor.landing()) {
      tm.landing_phase(static_cast<std::uint32_t>(supervisor.landing_phase()));
      tm.landing_reason(static_cast<std::uint32_t>(supervisor.landing_reason()));
    }
    dds::to_record(tm, tr);
    log.append(tr);
    const plant::StepStatus st = plant->step(u);
    held.from_step = rc.from_step;
    held.command_V = u;
    held.rig_mode = mode;
    if (st != plant::StepStatus::kOk) {
      out.solver_failed = true;
      out.solver_error = "plant step " + std::to_string(k) + " failed: " + plant->last_error();
      return false;
    }
    return true;
  };
  for (std::int64_t k = 0; k < e.steps; ++k) {
    plant->measure(m);
    if (state_truth) state_truth->record(k, held.command_V);
    const std::int64_t stamp = sim_stamp_ns(k, e.sample_time_s);
    dds::to_msg(m, id, stamp, k + 1 == e.steps, held, sm);
    dds::to_record(sm, sr);
    log.append(monitor::Stream::kSensorSubsea, sr);

    const link::HopFate up = link.on_sensor(k);
    dds::to_msg(id, 0, static_cast<std::uint64_t>(k), up, ev);
    dds::to_record(ev, lr);
    log.append(lr);
    if (up.delivered) {
      sm.link_delay_ns(up.delay_ns);
      dds::to_record(sm, sr);
      log.append(monitor::Stream::kSensorShore, sr);
      dds::to_controller_input(sm, static_cast<std::size_t>(controller->input_size()),
                               experiment::reference_V(e, k), cin);
      if (state_truth) cin.design_truth = state_truth->at(static_cast<std::int64_t>(sm.step()));
      if (const std::int64_t lost = sync.blind_steps(static_cast<std::int64_t>(sm.step())); lost > 0)
        safety::answer_blind(*controller, static_cast<std::int64_t>(sm.step()), lost, blind_in, cout);
      controller->update(cin, cout);
      experiment::apply_command_fault(e, static_cast<std::int64_t>(sm.step()), cout.command_V);
      dds::to_msg(cout, id, sm.step(), sm.step() + static_cast<std::uint64_t>(e.loop_steps), sm.stamp_ns(), cm);
      if (sync.on_sample(static_cast<std::int64_t>(sm.step())))
        cm.status_flags(cm.status_flags() | amb::msg::kCommandSynchronized);
      dds::to_record(cm, cr);
      log.append(monitor::Stream::kCommandShore, cr);
      dds::to_rig_command(cm, incoming);
      const link::HopFate dn = link.on_command(k, incoming.command_V, cm.status_flags());
      dds::to_msg(id, 1, static_cast<std::uint64_t>(k), dn, ev);
      dds::to_record(ev, lr);
      log.append(lr);
    }
    // The command for this step is resolved now (min_loop_steps >= 1).
    if (!link.next_rig_command(incoming)) {
      out.solver_failed = true;
      out.solver_error = "lockstep link did not resolve step " + std::to_string(k);
      break;
    }
    dds::to_msg(incoming, id, stamp, cm);
    dds::to_record(cm, cr);
    log.append(monitor::Stream::kCommandSubsea, cr);
    // The rig takes the command as amb-rig does (rig_loop.cpp): only a valid one counts.
    dds::to_rig_command(cm, incoming);
    if (safety::command_is_valid(incoming.command_V, info.command_limit_V)) {
      rc = incoming;
      newest_from = std::max(newest_from, rc.from_step);
    } else {
      rc.apply_step = k;
    }
    const bool ok = rig_step(k);
    out.steps = k + 1;
    if (!ok) break;
    if (progress && (k + 1) % tenth == 0) progress(static_cast<double>(k + 1) / static_cast<double>(e.steps));
  }
  // The rig lands after the experiment's last step (core/safety/rig_supervisor.hpp), as amb-rig does.
  if (!out.solver_failed && e.landing.enabled) {
    supervisor.request_landing(safety::LandingReason::kEndOfRun);
    const std::int64_t limit = e.steps + safety::max_landing_steps(e);
    for (std::int64_t k = e.steps; k < limit && !supervisor.landed(); ++k) {
      plant->measure(m);
      dds::to_msg(m, id, sim_stamp_ns(k, e.sample_time_s), false, held, sm);
      if (!rig_step(k)) break;
    }
  }
  out.landed = supervisor.landed();
  out.landing_reason = safety::to_string(supervisor.landing_reason());
  log.close();
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return out;
}

}  // namespace amb::sim
