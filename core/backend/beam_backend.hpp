#pragma once
// amb-rig's `beam` backend: the BeamModel integrated by CVODE under zero-order hold.
#include <memory>
#include <random>

#include "core/plant/beam_model.hpp"
#include "core/backend/cvode_integrator.hpp"
#include "core/plant/plant.hpp"

namespace amb::plant {

class BeamBackend final : public PlantBackend {
 public:
  BeamBackend(BeamParameters params, BeamScenario scenario, CvodeOptions options = {});

  void configure() override;
  const PlantInfo& info() const override { return info_; }
  void reset() override;
  void measure(Measurement& out) noexcept override;
  StepStatus step(const ChannelVector& command_V) noexcept override;
  void truth(Truth& out) const noexcept override;
  std::int64_t current_step() const noexcept override { return step_; }
  const char* last_error() const noexcept override { return integrator_->last_error(); }

  const BeamModel& model() const { return model_; }
  const CvodeIntegrator& integrator() const { return *integrator_; }

 private:
  void sample_sensor() noexcept;

  BeamModel model_;
  BeamScenario scenario_;
  CvodeOptions options_;
  PlantInfo info_;
  std::unique_ptr<CvodeIntegrator> integrator_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  double noise_std_V_ = 0.0;
  double ts_ = 0.0;
  std::int64_t step_ = 0;
  double sensor_V_ = 0.0;
  bool in_contact_ = false;
  std::uint32_t touchdowns_ = 0;
  bool saturated_ = false;
};

}  // namespace amb::plant
