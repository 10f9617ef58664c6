#include "core/design/controller_factory.hpp"

#include <cmath>
#include <numbers>

#include "core/config/toml_reader.hpp"
#include "core/control/dre_controller.hpp"
#include "core/control/observer_feedback.hpp"
#include "core/control/pid_controller.hpp"
#include "core/control/regulator_controller.hpp"
#include "core/control/state_space_controller.hpp"
#include "core/control/tpf_controller.hpp"
#include "core/design/axis_controller.hpp"
#include "core/design/beam_design.hpp"
#include "core/design/rotor_design.hpp"
#include "core/design/rotor_hinf.hpp"
#include "core/design/unbalance_regulator.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/model_reduction.hpp"
#include "core/rig/beam_rig.hpp"
#include "core/rig/rotor_config.hpp"
#include "core/rotor/rotor_models.hpp"
#include "core/util/error.hpp"

namespace amb::control {

UnbalanceRegulatorOptions regulator_options(const experiment::Experiment& e) {
  const auto& reg = e.controller.regulator;
  UnbalanceRegulatorOptions o;
  o.target = parse_regulator_target(reg.target);
  o.design_speed_rad_s = reg.design_speed_rpm * 2.0 * std::numbers::pi / 60.0;
  o.loop_delay_steps =
      e.controller.design_loop_delay_steps > 0 ? e.controller.design_loop_delay_steps : e.loop_steps;
  o.sample_time_s = e.sample_time_s;
  o.process_noise = e.controller.process_noise;
  o.sensor_noise = e.controller.sensor_noise;
  o.exosystem_noise = reg.exosystem_noise;
  o.integral_gain = e.controller.integral_gain;
  o.disturbance_noise = e.controller.disturbance_noise;
  o.notch_hz = e.controller.notch_hz;
  o.notch_quality = e.controller.notch_quality;
  o.predictor = parse_tpf_predictor(e.controller.predictor);
  o.on_at_s = reg.on_at_s;
  o.ramp_s = reg.ramp_s;
  return o;
}

namespace {

/// The beam's fixed choices over regulator_options (design_experiment_regulator's comment).
void set_beam_regulator_options(UnbalanceRegulatorOptions& ro) {
  const LqgWeights w = default_beam_weights();
  ro.process_noise = w.process_noise(0, 0);
  ro.sensor_noise = w.sensor_noise(0, 0);
  ro.integral_gain = 0.0;
  ro.disturbance_noise = kBeamDisturbanceNoise_V2;
  ro.notch_hz = 0.0;
  ro.predictor = TpfOptions::Predictor::kFull;
}

}  // namespace

bool uses_dre_regulator(const experiment::Experiment& e) {
  return e.controller.regulator.enabled && e.controller.regulator.method != "constant";
}

DreRegulatorResult design_experiment_dre_regulator(const experiment::Experiment& e) {
  if (!uses_dre_regulator(e)) {
    throw ConfigError(e.file.string() + ": [controller.regulator] method = \"" +
                      e.controller.regulator.method +
                      "\": not a time-varying regulator (\"dre\", \"frozen\" or \"table\")");
  }
  const auto& reg = e.controller.regulator;
  const double rpm = 2.0 * std::numbers::pi / 60.0;
  DreRegulatorOptions o;
  o.base = regulator_options(e);
  o.method = parse_dre_method(reg.method);
  o.min_speed_rad_s = reg.min_speed_rpm * rpm;
  o.max_speed_rad_s = reg.max_speed_rpm * rpm;
  o.table_step_rad_s = reg.table_step_rpm * rpm;
  o.min_decay_rad_s = reg.min_decay_rad_s;
  o.bounded_anti_stable = reg.anti_stable == "bounded";
  if (e.rig == "beam") {
    set_beam_regulator_options(o.base);
    return design_dre_beam_regulator(
        plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string()), o);
  }
  const auto models = rotor::build_rotor_models(rotor::parse_rotor_rig(e.rig_table));
  return design_dre_unbalance_regulator(models, load_tpf_gain(e.controller.tpf_file).K, o);
}

UnbalanceRegulatorResult design_experiment_regulator(const experiment::Experiment& e) {
  if (!e.controller.regulator.enabled) {
    throw ConfigError(e.file.string() +
                      ": no [controller.regulator] (kind = \"tpf\" on the rotor, \"lqg\" on the beam)");
  }
  UnbalanceRegulatorOptions ro = regulator_options(e);
  if (e.rig == "beam") {
    const auto params = plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string());
    set_beam_regulator_options(ro);
    return design_beam_regulator(params, ro);
  }
  const auto models = rotor::build_rotor_models(rotor::parse_rotor_rig(e.rig_table));
  return design_unbalance_regulator(models, load_tpf_gain(e.controller.tpf_file).K, ro);
}

std::unique_ptr<Controller> make_controller(const experiment::Experiment& e) {
  const plant::PlantInfo& info = e.rig_info;
  const int design_delay =
      e.controller.design_loop_delay_steps > 0 ? e.controller.design_loop_delay_steps : e.loop_steps;
  std::unique_ptr<Controller> c;
  if (e.controller.kind == "statespace") {
    auto model = numerics::load_state_space(e.controller.file);
    if (std::abs(model.Ts - e.sample_time_s) > 1e-9 * e.sample_time_s) {
      throw ConfigError(e.controller.file + ": Ts = " + config::format_number(model.Ts) +
                        " does not match the rig's sample time " + config::format_number(e.sample_time_s));
    }
    StateSpaceControllerOptions o;
    o.name = "statespace";
    o.loop_delay_steps = design_delay;
    o.command_limit_V = info.command_limit_V;
    c = std::make_unique<StateSpaceController>(std::move(model), o);
  } else if (e.controller.kind == "pid") {
    PidGains g;
    g.kp = e.controller.kp;
    g.ki = e.controller.ki;
    g.kd = e.controller.kd;
    g.derivative_filter_s = e.controller.derivative_filter_s;
    g.lowpass_hz = e.controller.lowpass_hz;
    g.notch_hz = e.controller.notch_hz;
    g.notch_quality = e.controller.notch_quality;
    PidControllerOptions o;
    o.channels = static_cast<int>(info.sensor_channels.size());
    o.sample_time_s = e.sample_time_s;
    o.loop_delay_steps = design_delay;
    o.command_limit_V = info.command_limit_V;
    c = std::make_unique<PidController>(g, o);
  } else if (e.controller.kind == "tpf") {
    const auto rig = rotor::parse_rotor_rig(e.rig_table);
    const auto models = rotor::build_rotor_models(rig);
    const numerics::StateSpace axis = rotor::axis_design_model(models);
    const TpfGain gain = load_tpf_gain(e.controller.tpf_file);
    // The gain belongs to a model; a rig file changed since the design would make it meaningless.
    if (gain.A.rows() != axis.A.rows() || gain.B.cols() != axis.B.cols() ||
        (gain.A - axis.A).norm() > 1e-6 * axis.A.norm() || (gain.B - axis.B).norm() > 1e-6 * axis.B.norm()) {
      throw ConfigError("controller.tpf_file = \"" + e.controller.tpf_file +
                        "\": designed for another model than this rig's axis design model; rerun `amb-design "
                        "model` and `amb-design tpf --model axis_design.mat`");
    }
    TpfOptions o;
    o.loop_delay_steps = design_delay;
    o.sample_time_s = e.sample_time_s;
    o.process_noise = e.controller.process_noise;
    o.sensor_noise = e.controller.sensor_noise;
    o.integral_gain = e.controller.integral_gain;
    o.notch_hz = e.controller.notch_hz;
    o.notch_quality = e.controller.notch_quality;
    o.predictor = parse_tpf_predictor(e.controller.predictor);
    o.disturbance_noise = e.controller.disturbance_noise;
    std::vector<std::vector<int>> axes;
    for (const auto& a : rotor::kAxisChannels) axes.push_back({a[0], a[1]});
    if (e.controller.regulator.enabled) {
      // The unbalance regulator with this TPF as its stabilizing part (core/design/unbalance_regulator.hpp).
      if (e.controller.reduced_order_per_axis > 0) {
        throw ConfigError(
            "controller.regulator: runs the TPF's full-order observer with the exosystem; it does not "
            "combine "
            "with reduced_order_per_axis = " +
            std::to_string(e.controller.reduced_order_per_axis));
      }
      if (uses_dre_regulator(e)) {
        // At time-varying speed (core/design/dre_regulator.hpp, core/control/dre_controller.hpp).
        DreRegulatorResult r = design_experiment_dre_regulator(e);
        // feedback = "state": the truth amb-sim passes in ControllerInput::design_truth.
        r.design.state_feedback = e.controller.regulator.feedback == "state";
        c = std::make_unique<DreRegulatorController>(std::move(r.design),
                                                     static_cast<int>(info.sensor_channels.size()),
                                                     info.command_limit_V, info.sensor_limit_V);
        c->configure();
        return c;
      }
      const UnbalanceRegulatorOptions ro = regulator_options(e);
      UnbalanceRegulatorResult r = design_unbalance_regulator(models, gain.K, ro);
      c = std::make_unique<RegulatorController>(std::move(r.design),
                                                static_cast<int>(info.sensor_channels.size()),
                                                info.command_limit_V, info.sensor_limit_V);
      c->configure();
      return c;
    }
    TpfAxisDesign design = design_tpf_axis(axis, gain.K, o);
    if (e.controller.reduced_order_per_axis > 0) {
      // The optional Hankel reduction of section 5.1.4: the axis controller as one LTI system, its
      // unstable part (the integrators) kept, the rest reduced by singular-perturbation balancing.
      const numerics::StateSpace full_axis = to_state_space(design);
      if (e.controller.reduced_order_per_axis >= full_axis.states()) {
        throw ConfigError(
            "controller.reduced_order_per_axis = " + std::to_string(e.controller.reduced_order_per_axis) +
            ": the axis controller has only " + std::to_string(full_axis.states()) + " states");
      }
      StateSpaceControllerOptions so;
      so.name = "tpf_reduced";
      so.loop_delay_steps = design_delay;
      so.command_limit_V = info.command_limit_V;
      c = std::make_unique<StateSpaceController>(replicate_axes(numerics::balanced_reduction_unstable(
                                                     full_axis, e.controller.reduced_order_per_axis)),
                                                 so);
    } else {
      c = std::make_unique<TpfController>(std::move(design), std::move(axes),
                                          static_cast<int>(info.sensor_channels.size()), info.command_limit_V,
                                          info.sensor_limit_V);
    }
  } else if (e.controller.kind == "hinf") {
    // The delay-unaware H-infinity baseline (core/design/rotor_hinf.hpp): designed for the computation
    // sample only, whatever the cable.
    RotorHinfDesign d = design_rotor_hinf(rotor::build_rotor_models(rotor::parse_rotor_rig(e.rig_table)));
    StateSpaceControllerOptions o;
    o.name = "hinf";
    o.loop_delay_steps = 1;
    o.command_limit_V = info.command_limit_V;
    c = std::make_unique<StateSpaceController>(std::move(d.controller), o);
  } else if (e.rig == "beam" && uses_dre_regulator(e)) {
    // The beam at time-varying motor speed (chapter 6): the DRE regulator over the full-predictor LQR.
    DreRegulatorResult r = design_experiment_dre_regulator(e);
    c = std::make_unique<DreRegulatorController>(std::move(r.design), 1, info.command_limit_V,
                                                 info.sensor_limit_V);
  } else if (e.rig == "beam" && e.controller.regulator.enabled) {
    // The beam's unbalance regulator (chapter 6 at constant speed): its own full-predictor LQR in place of
    // the LQG, the observer estimating the motor's weight as an input disturbance.
    UnbalanceRegulatorResult r = design_experiment_regulator(e);
    c = std::make_unique<RegulatorController>(std::move(r.design), 1, info.command_limit_V,
                                              info.sensor_limit_V);
  } else if (e.rig == "beam") {
    const auto params = plant::parse_beam_parameters(e.rig_table, e.rig_file.filename().string());
    BeamLqgTuning t;  // the keys of [controller] (experiment.cpp), defaults from BeamLqgTuning
    t.integral_weight = e.controller.lqg_integral_weight;
    t.process_noise = e.controller.process_noise;
    t.sensor_noise = e.controller.sensor_noise;
    auto design = design_beam_lqg(params, design_delay, beam_lqg_weights(t));
    c = std::make_unique<ObserverFeedbackController>(std::move(design), "lqg", info.command_limit_V,
                                                     info.sensor_limit_V);
  } else {
    const auto rig = rotor::parse_rotor_rig(e.rig_table);
    RotorLqgTuning t;
    t.output_weight = e.controller.lqg_output_weight;
    t.input_weight = e.controller.lqg_input_weight;
    t.integral_weight = e.controller.lqg_integral_weight;
    t.process_noise = e.controller.process_noise;
    t.sensor_noise = e.controller.sensor_noise;
    auto design = design_rotor_lqg(rig, design_delay, t);
    c = std::make_unique<ObserverFeedbackController>(std::move(design), "lqg", info.command_limit_V,
                                                     info.sensor_limit_V);
  }
  if (c->input_size() != static_cast<int>(info.sensor_channels.size()) ||
      c->output_size() != static_cast<int>(info.command_channels.size())) {
    throw ConfigError("controller: has " + std::to_string(c->input_size()) + " inputs and " +
                      std::to_string(c->output_size()) + " outputs; the " + e.rig + " rig has " +
                      std::to_string(info.sensor_channels.size()) + " sensors and " +
                      std::to_string(info.command_channels.size()) + " commands");
  }
  c->configure();
  return c;
}

}  // namespace amb::control
