#include "core/control/regulator_controller.hpp"

#include <cmath>
#include <stdexcept>

#include "core/util/error.hpp"

namespace amb::control {

RegulatorTarget parse_regulator_target(const std::string& name) {
  if (name == "displacement") return RegulatorTarget::kDisplacement;
  if (name == "force") return RegulatorTarget::kForce;
  if (name == "voltage") return RegulatorTarget::kVoltage;
  throw ConfigError("controller.regulator.target = \"" + name +
                    "\": must be \"displacement\", \"force\" or \"voltage\"");
}

const char* to_string(RegulatorTarget t) {
  switch (t) {
    case RegulatorTarget::kForce:
      return "force";
    case RegulatorTarget::kVoltage:
      return "voltage";
    default:
      return "displacement";
  }
}

RegulatorController::RegulatorController(RegulatorDesign design, int channels, double command_limit_V,
                                         double sensor_limit_V)
    : d_(std::move(design)),
      channels_(channels),
      command_limit_V_(command_limit_V),
      sensor_limit_V_(sensor_limit_V) {}

void RegulatorController::configure() {
  const auto n = d_.Phi.rows(), m = d_.Gamma.cols(), p = d_.C.rows(), s = d_.Sd.rows();
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("RegulatorController: ") + what);
  };
  require(d_.Phi.cols() == n && d_.Gamma.rows() == n && d_.C.cols() == n, "Phi, Gamma, C do not agree on n");
  require(d_.Pd.rows() == n && d_.Pd.cols() == s && d_.Sd.cols() == s, "Pd, Sd do not agree on s");
  require(m == p && m == channels_, "the model needs as many inputs and outputs as channels");
  require(channels_ >= 1 && channels_ <= static_cast<int>(kMaxChannels), "1 to 8 channels");
  require(d_.M.rows() == n + s && d_.M.cols() == p, "M must be (n + s) x p");
  require(d_.Kx.rows() == m && d_.Kx.cols() == n, "Kx must be m x n");
  require(d_.Kw0.rows() == m && d_.Kw0.cols() == s && d_.Kw.rows() == m && d_.Kw.cols() == s,
          "Kw0 and Kw must be m x s");
  require(d_.CPi.rows() == p && d_.CPi.cols() == s, "CPi must be p x s");
  require(d_.L >= 1, "L must be >= 1");
  require(d_.Kb.size() == 0 || (d_.Kb.rows() == m && d_.Kb.cols() == d_.L * m), "Kb must be m x (L m)");
  xp_ = Eigen::VectorXd::Zero(n);
  xf_ = Eigen::VectorXd::Zero(n);
  scratch_ = Eigen::VectorXd::Zero(n);
  wp_ = Eigen::VectorXd::Zero(s);
  wf_ = Eigen::VectorXd::Zero(s);
  e_ = Eigen::VectorXd::Zero(p);
  u_ = Eigen::VectorXd::Zero(m);
  q_ = Eigen::VectorXd::Zero(p);
  y_ = Eigen::VectorXd::Zero(p);
  io_.configure(static_cast<int>(m), d_.L);
}

void RegulatorController::activate() {
  xp_.setZero();
  wp_.setZero();
  wf_.setZero();
  q_.setZero();
  io_.reset();
  active_ = true;
}

void RegulatorController::update(const ControllerInput& in, ControllerOutput& out) noexcept {
  const int p = channels_;
  const auto n = d_.Phi.rows();
  out.command_V.size = static_cast<std::size_t>(p);
  out.saturated = false;
  out.input_rejected = false;
  for (int c = 0; c < p; ++c) out.command_V[static_cast<std::size_t>(c)] = 0.0;
  if (!active_) return;
  // What the coils really held over the last interval, when it is not what the prediction assumed (the
  // rig's fallback, a blend, a late or lost command): the prediction is corrected by the difference, as the
  // TPF does (tpf_controller.hpp).
  if (io_.applied_delta(in, e_)) xp_.noalias() += d_.Gamma * e_;
  bool rejected = false;
  const std::uint32_t missing = io_.read_sensors(in, d_.notch, sensor_limit_V_, y_, rejected);
  out.input_rejected = rejected;
  e_ = y_;
  e_.noalias() -= d_.C * xp_;
  for (int i = 0; i < p; ++i)
    if ((missing >> i) & 1u) e_[i] = 0.0;
  xf_ = xp_;
  xf_.noalias() += d_.M.topRows(n) * e_;
  wf_ = wp_;
  wf_.noalias() += d_.M.bottomRows(wf_.size()) * e_;
  const double sigma = regulator_switch(d_, in.step);
  u_.noalias() = d_.Kx * xf_;
  u_.noalias() += d_.Kw0 * wf_;
  if (sigma > 0.0) u_.noalias() += sigma * (d_.Kw * wf_);
  if (d_.Kb.size() > 0) {
    const auto m = u_.size();
    for (int j = 0; j < d_.L; ++j) u_.noalias() += d_.Kb.middleCols(j * m, m) * io_.in_flight(j);
  }
  if (d_.ki > 0.0) u_.noalias() -= d_.ki * q_;
  bool saturated = false;
  for (int i = 0; i < p; ++i) {
    const double v = bounded_command(u_[i], command_limit_V_, saturated);
    u_[i] = v;
    out.command_V[static_cast<std::size_t>(i)] = v;
  }
  out.saturated = saturated;
  // Conditional integration against windup, of the output less the exosystem's steady part.
  if (d_.ki > 0.0 && !saturated) {
    q_.noalias() += d_.Ts * y_;
    if (sigma > 0.0) q_.noalias() -= (d_.Ts * sigma) * (d_.CPi * wf_);
  }
  // The plant gets u[k-L] over this sample; then that slot takes u[k].
  scratch_.noalias() = d_.Phi * xf_;
  scratch_.noalias() += d_.Pd * wf_;
  scratch_.noalias() += d_.Gamma * io_.oldest();
  xp_.swap(scratch_);
  wp_.noalias() = d_.Sd * wf_;
  io_.push(u_, in.step);
}

void RegulatorController::deactivate() noexcept { active_ = false; }

}  // namespace amb::control
