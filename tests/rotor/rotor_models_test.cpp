// Electronics and assembled models of the rotor AMB system (sec. 3.2.3-3.2.4): state counts, the
// Chebyshev II anti-aliasing filter against SciPy, amplifier DC gain, Pade phase, open-loop
// instability, full vs design model agreement, and the Hankel singular values behind the modal
// truncation (sec. 3.2.1).
#include "core/rotor/rotor_models.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <iterator>
#include <numbers>
#include <vector>

#include "core/numerics/model_reduction.hpp"
#include "core/rotor/electronics.hpp"
#include "tests/support/golden.hpp"

namespace amb::rotor {
namespace {

constexpr double kPi = std::numbers::pi;

double db(std::complex<double> h) { return 20.0 * std::log10(std::abs(h)); }

class RotorModelsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    models_ = new RotorModels(build_rotor_models(load_rotor_rig("configs/rigs/rotor.toml")));
  }
  static void TearDownTestSuite() { delete models_; }
  static RotorModels* models_;
};
RotorModels* RotorModelsTest::models_ = nullptr;

TEST_F(RotorModelsTest, StateCountsOfTheDissertation) {
  EXPECT_EQ(models_->modal_states(), 20);
  EXPECT_EQ(models_->amplifier.states(), 4);
  EXPECT_EQ(models_->sensor.states(), 8);
  EXPECT_EQ(models_->filter.states(), 6);
  const auto full = full_model(*models_, 0.0);
  EXPECT_EQ(full.states(), 92);
  EXPECT_EQ(full.inputs(), 4);
  EXPECT_EQ(full.outputs(), 4);
  EXPECT_NO_THROW(full.validate());
  EXPECT_EQ(gain_delay_model(*models_).states(), 16);
  const auto design = design_model(*models_);
  EXPECT_EQ(design.states(), 36);
  EXPECT_NO_THROW(design.validate());
  EXPECT_EQ(static_cast<int>(full.state_names.size()), 92);
}

TEST_F(RotorModelsTest, ChebyshevTwoMatchesScipy) {
  const double ws = 2 * kPi * 4000.0;
  const auto f = chebyshev2_lowpass(8, 30.0, ws);
  // Golden values: scipy.signal.cheby2(8, 30, ws, analog=True) evaluated by freqs at the same points
  // (tests/rotor/golden/cheby2_response.py, committed as its .txt).
  const std::vector<double> ref = test::committed_golden("tests/rotor/golden/cheby2_response", 1e-12);
  const double fr[] = {100., 1000., 2000., 3000., 4000., 5000., 8000.};
  ASSERT_EQ(ref.size(), std::size(fr));
  for (std::size_t i = 0; i < std::size(fr); ++i) {
    EXPECT_NEAR(std::abs(frequency_response(f, 2 * kPi * fr[i])), ref[i], 1e-9 + 1e-7 * ref[i])
        << fr[i] << " Hz";
  }
  EXPECT_NEAR(std::abs(frequency_response(f, 0.0)), 1.0, 1e-12);
  EXPECT_NEAR(db(frequency_response(f, ws)), -30.0, 1e-6);
  for (double f_hz = 4000.0; f_hz < 40000.0; f_hz *= 1.05) {
    EXPECT_LE(db(frequency_response(f, 2 * kPi * f_hz)), -30.0 + 1e-6) << f_hz << " Hz";
  }
}

TEST_F(RotorModelsTest, AmplifierSensorAndDelay) {
  EXPECT_NEAR(frequency_response(models_->amplifier, 0.0).real(), 2.5, 1e-12);
  EXPECT_NEAR(frequency_response(models_->sensor, 0.0).real(), 8000.0, 1e-8);
  // (3.6) at the natural frequency of the quadratic factor, directly from the formula.
  const auto& a = models_->rig.amplifier;
  const std::complex<double> s(0.0, a.natural_frequency_rad_s);
  const std::complex<double> ref = a.dc_gain_A_V * a.pole1_rad_s * a.pole2_rad_s * a.natural_frequency_rad_s *
                                   a.natural_frequency_rad_s /
                                   ((s + a.pole1_rad_s) * (s + a.pole2_rad_s) *
                                    (s * s + 2 * a.damping_ratio * a.natural_frequency_rad_s * s +
                                     a.natural_frequency_rad_s * a.natural_frequency_rad_s));
  EXPECT_NEAR(std::abs(frequency_response(models_->amplifier, s.imag()) - ref), 0.0, 1e-9);
  // Computational delay: 23 deg at 1 kHz (the sampling filters add 4 deg on top).
  const auto pade = pade_delay(models_->delay_s, 2);
  const std::complex<double> h = frequency_response(pade, 2 * kPi * 1000.0);
  EXPECT_NEAR(std::abs(h), 1.0, 1e-12);
  EXPECT_NEAR(-std::arg(h) * 180.0 / kPi, 23.0, 0.01);
  const auto samp = sampling_filter_model(models_->rig.sampling_filter);
  const double samp_deg = -std::arg(frequency_response(samp, 2 * kPi * 1000.0)) * 180.0 / kPi;
  EXPECT_LT(samp_deg, 5.0);
  EXPECT_GT(samp_deg, 0.0);
}

TEST_F(RotorModelsTest, OpenLoopIsUnstable) {
  const auto full = full_model(*models_, 0.0);
  Eigen::EigenSolver<Eigen::MatrixXd> es(full.A);
  int unstable = 0;
  for (int i = 0; i < es.eigenvalues().size(); ++i) unstable += es.eigenvalues()[i].real() > 0 ? 1 : 0;
  // Two rigid-body modes per plane on the negative stiffness: four real unstable poles.
  EXPECT_EQ(unstable, 4);
  const auto design = design_model(*models_);
  Eigen::EigenSolver<Eigen::MatrixXd> ed(design.A);
  unstable = 0;
  for (int i = 0; i < ed.eigenvalues().size(); ++i) unstable += ed.eigenvalues()[i].real() > 0 ? 1 : 0;
  EXPECT_EQ(unstable, 4);
}

TEST_F(RotorModelsTest, DesignModelFollowsFullModelInTheControlBand) {
  const auto full = full_model(*models_, 0.0);
  const auto design = design_model(*models_);
  auto resp = [](const numerics::StateSpace& s, double w, int out, int in) {
    const int n = s.states();
    const Eigen::MatrixXcd M =
        std::complex<double>(0, w) * Eigen::MatrixXcd::Identity(n, n) - s.A.cast<std::complex<double>>();
    const Eigen::VectorXcd x = M.partialPivLu().solve(s.B.col(in).cast<std::complex<double>>());
    return (s.C.row(out).cast<std::complex<double>>() * x)(0, 0) + s.D(out, in);
  };
  // Same static behaviour (all electronics have their DC gain in both) ...
  const std::complex<double> f0 = resp(full, 1e-3, 0, 0), d0 = resp(design, 1e-3, 0, 0);
  EXPECT_NEAR(std::abs(f0 - d0) / std::abs(f0), 0.0, 1e-6);
  // ... and close agreement over the identification band 10-1200 Hz away from the lightly damped peaks:
  // the gain + delay model keeps the phase within a few degrees.
  for (double f_hz : {10.0, 30.0, 150.0, 400.0, 700.0, 1200.0}) {
    const std::complex<double> a = resp(full, 2 * kPi * f_hz, 0, 0), b = resp(design, 2 * kPi * f_hz, 0, 0);
    EXPECT_NEAR(std::abs(db(a) - db(b)), 0.0, 1.0) << f_hz << " Hz";
    EXPECT_NEAR(std::abs(std::arg(a / b)) * 180 / kPi, 0.0, 5.0) << f_hz << " Hz";
  }
}

TEST_F(RotorModelsTest, HankelSingularValuesJustifyFiveModes) {
  // The full FE rotor (400 states) on 2.5 MN/m supports, inputs: bearing forces, outputs: sensor
  // displacements (a stable model, as AB13AD requires).
  const numerics::StateSpace s = supported_fe_model(*models_, 2.5e6);
  const int N = models_->fe.dofs();
  const Eigen::VectorXd hsv = numerics::hankel_singular_values(s);
  ASSERT_EQ(hsv.size(), 2 * N);
  for (int i = 1; i < hsv.size(); ++i) EXPECT_GE(hsv[i - 1], hsv[i] * (1 - 1e-9));
  // Five modes per plane, each a pair of states: the 20 kept states carry nearly all of the Hankel norm,
  // and the truncation error bound 2 sum_{i > 20} sigma_i is a tiny fraction of the largest value.
  const double kept = hsv.head(20).sum(), total = hsv.sum();
  const double tail_bound = 2.0 * hsv.tail(hsv.size() - 20).sum();
  std::printf("HSV (first 24): ");
  for (int i = 0; i < 24; ++i) std::printf("%.3g ", hsv[i]);
  std::printf("\nkept fraction %.6f, truncation bound / sigma_1 = %.3g\n", kept / total, tail_bound / hsv[0]);
  EXPECT_GT(kept / total, 0.9999);
  EXPECT_LT(tail_bound, 1e-4 * hsv[0]);
  EXPECT_LT(hsv[20], hsv[19]);
}

}  // namespace
}  // namespace amb::rotor
