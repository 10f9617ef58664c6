#pragma once
// A simulated PlantBackend: one const plant model, shared, and one state of it (Drake's system and
// context). The model holds the parameters, the scenario and the matrices built from them; the state
// holds everything a step changes (integrator, time, counters, random generator). Several states of one
// model can be stepped side by side, and the model used for analysis meanwhile.
//
// A Model provides, all const:
//   using State = ...;                      // movable, owns its integrator
//   State make_state() const;               // allocates; reset() before stepping        (may throw)
//   const PlantInfo& info() const;
//   void reset(State&) const;               // initial state at t = 0, step 0             (not real-time)
//   void measure(const State&, Measurement&) const noexcept;                              (real-time safe)
//   StepStatus step(State&, const ChannelVector& command_V) const noexcept;               (real-time safe)
//   void truth(const State&, Truth&) const noexcept;                                      (real-time safe)
//   const char* last_error(const State&) const noexcept;                                  (real-time safe)
//   void spin_down(State&, double rate_rad_s2) const noexcept;                            (real-time safe)
//   void amplifiers_off(State&, double ramp_s) const noexcept;                            (real-time safe)
// and State::current_step() const noexcept. A state refers to its model: the model outlives it.
#include <functional>
#include <memory>

#include "core/plant/plant.hpp"

namespace amb::plant {

template <class Model>
class SimulatedBackend : public PlantBackend {
 public:
  using State = typename Model::State;

  /// Steps `model`, which others (more states, an analysis) may hold and use at the same time.
  explicit SimulatedBackend(std::shared_ptr<const Model> model) : model_(std::move(model)) {}
  /// Builds the model with `make` in configure(), so that the model's validation throws there.
  explicit SimulatedBackend(std::function<std::shared_ptr<const Model>()> make) : make_(std::move(make)) {}

  /// Builds the model (if it was not given), allocates a state and resets it. May throw ConfigError.
  /// Not real-time safe.
  void configure() override {
    if (!model_) model_ = make_();
    state_ = std::make_unique<State>(model_->make_state());
    model_->reset(*state_);
  }
  /// Empty before configure().
  const PlantInfo& info() const override { return model_ ? model_->info() : no_info_; }
  /// Not real-time safe (reinitialises the solver).
  void reset() override { model_->reset(*state_); }
  /// Real-time safe.
  void measure(Measurement& out) noexcept override { model_->measure(*state_, out); }
  /// Real-time safe.
  StepStatus step(const ChannelVector& command_V) noexcept override {
    return model_->step(*state_, command_V);
  }
  /// Real-time safe.
  void truth(Truth& out) const noexcept override { model_->truth(*state_, out); }
  /// Real-time safe.
  const char* last_error() const noexcept override { return state_ ? model_->last_error(*state_) : ""; }
  std::int64_t current_step() const noexcept override { return state_ ? state_->current_step() : 0; }
  /// Real-time safe.
  void spin_down(double rate_rad_s2) noexcept override { model_->spin_down(*state_, rate_rad_s2); }
  /// Real-time safe.
  void amplifiers_off(double ramp_s) noexcept override { model_->amplifiers_off(*state_, ramp_s); }

  /// The model (after configure()), to share or to analyse.
  const std::shared_ptr<const Model>& shared_model() const { return model_; }
  const Model& model() const { return *model_; }
  /// The state (after configure()).
  const State& state() const { return *state_; }

 private:
  std::function<std::shared_ptr<const Model>()> make_;
  std::shared_ptr<const Model> model_;
  std::unique_ptr<State> state_;
  PlantInfo no_info_;
};

}  // namespace amb::plant
