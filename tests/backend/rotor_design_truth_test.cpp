// The rotor's truth as the design model's state (core/backend/rotor_design_truth.hpp), for amb-sim's state
// feedback: on the linear design model the truth-derived state is the model's own state; unbalance at the
// bearing planes maps exactly onto the design's exosystem and unbalance on the disks to its least-squares
// nearest; the gravity's input disturbance solves its normal equations; update() allocates nothing.
#include "core/backend/rotor_design_truth.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <iostream>
#include <numbers>
#include <random>
#include <vector>

#include "core/numerics/discretize.hpp"
#include "core/rotor/rotor_model.hpp"
#include "tests/support/alloc_counter.hpp"

namespace amb::rotor {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
constexpr double kTs = 1.0 / 12000.0;

const RotorModels& models() {
  static const RotorModels m = build_rotor_models(load_rotor_rig("configs/rigs/rotor.toml"));
  return m;
}

RotorScenario scenario_with_unbalance(double z1_m, double z2_m) {
  RotorScenario sc;
  sc.unbalance = {{z1_m, 2e-5, 0.0}, {z2_m, 2e-5, std::numbers::pi / 2}};
  return sc;
}

// x[k+1] = Phi x[k] + Gamma u[k] on the design model at 4000 rpm, from a random modal state with x_d at its
// steady state, under random commands: the truth of x_m[k] and u[k-1] is x[k] to round-off.
TEST(RotorDesignTruthTest, OnTheLinearDesignModelTheTruthIsTheModelsState) {
  const numerics::StateSpace dm = design_model(models(), 4000.0 * std::numbers::pi / 30.0);
  const auto dz = numerics::c2d_zoh(dm.A, dm.B, kTs);
  const RotorContinuousModel ode(models(), scenario_with_unbalance(0.4, 0.8));
  RotorDesignTruth truth(models(), dz.Ad, dz.Bd, ode.unbalance_input(), ode.gravity_force(), 4);
  const int nm = models().modal_states(), n = dm.states();
  ASSERT_EQ(truth.size(), n + 4 + 4);
  std::mt19937 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  VectorXd x = VectorXd::Zero(n);
  for (int i = 0; i < nm; ++i) x[i] = 1e-6 * g(rng);
  const numerics::StateSpace gd = gain_delay_model(models());
  x.tail(n - nm) = -gd.A.partialPivLu().solve(gd.B * (models().C_sensor * x.head(nm)));
  ChannelVector u;
  u.size = 4;
  const std::vector<double> no_force(4, 0.0);
  double worst = 0.0, scale = 0.0;
  for (int k = 0; k < 600; ++k) {
    const std::span<const double> t = truth.update({x.data(), static_cast<std::size_t>(nm)}, no_force, u);
    ASSERT_EQ(t.size(), static_cast<std::size_t>(truth.size()));
    for (int i = 0; i < n; ++i) {
      worst = std::max(worst, std::abs(t[static_cast<std::size_t>(i)] - x[i]));
      scale = std::max(scale, std::abs(x[i]));
    }
    for (int c = 0; c < 4; ++c) u[c] = 0.2 * g(rng);
    VectorXd uv(4);
    for (int c = 0; c < 4; ++c) uv[c] = u[c];
    x = dz.Ad * x + dz.Bd * uv;  // the command u[k] held over [k, k+1): the next update's held_V
  }
  EXPECT_GT(scale, 0.0);
  EXPECT_LT(worst, 1e-9 * scale) << "worst " << worst << " of " << scale;
}

TEST(RotorDesignTruthTest, UnbalanceAtTheBearingPlanesIsTheExosystemExactly) {
  const numerics::StateSpace dm = design_model(models(), 0.0);
  const auto dz = numerics::c2d_zoh(dm.A, dm.B, kTs);
  const RotorContinuousModel at_bearings(models(), scenario_with_unbalance(0.2227, 1.0863));
  RotorDesignTruth tb(models(), dz.Ad, dz.Bd, at_bearings.unbalance_input(), at_bearings.gravity_force(), 0);
  EXPECT_LT(tb.exosystem_residual(), 1e-12);
  EXPECT_LT((tb.exosystem_map() - MatrixXd::Identity(4, 4)).norm(), 1e-9) << tb.exosystem_map();
  // On the disks: the lever rule (the same force and moment), independent of the modal model: a force at z
  // goes (z_DE - z) / (z_DE - z_NDE) to the NDE bearing and the rest to the DE; not exact over all modes.
  const RotorContinuousModel on_disks(models(), scenario_with_unbalance(0.4, 0.8));
  RotorDesignTruth td(models(), dz.Ad, dz.Bd, on_disks.unbalance_input(), on_disks.gravity_force(), 4);
  const double z_nde = models().fe.node_z_m[models().nde_node], z_de = models().fe.node_z_m[models().de_node];
  const MatrixXd& E = td.exosystem_map();
  for (int j = 0; j < 2; ++j) {
    const double z = j == 0 ? 0.4 : 0.8, nde = (z_de - z) / (z_de - z_nde);
    for (int axis = 0; axis < 2; ++axis) {
      EXPECT_NEAR(E(axis, 2 * j + axis), nde, 1e-6) << "plane " << j << " axis " << axis;
      EXPECT_NEAR(E(2 + axis, 2 * j + axis), 1.0 - nde, 1e-6) << "plane " << j << " axis " << axis;
      EXPECT_NEAR(E(1 - axis, 2 * j + axis), 0.0, 1e-9);
    }
  }
  EXPECT_GT(td.exosystem_residual(), 1e-3);
  std::printf(
      "unbalance on the disks as bearing-plane forces: relative residual (bending modes) %.3f, gravity %.3f; "
      "E =\n",
      td.exosystem_residual(), td.gravity_residual());
  std::cout << E << "\n";
  const MatrixXd& Bb = models().B_bearing;
  // The forces map through E; the gravity's disturbance solves its normal equations.
  const std::vector<double> f{1.0, 2.0, -3.0, 0.5};
  ChannelVector u;
  u.size = 4;
  VectorXd xm = VectorXd::Zero(models().modal_states());
  const std::span<const double> t = td.update({xm.data(), static_cast<std::size_t>(xm.size())}, f, u);
  const Eigen::Map<const VectorXd> w(t.data() + dm.states(), 4), d(t.data() + dm.states() + 4, 4);
  const VectorXd fv = Eigen::Map<const VectorXd>(f.data(), 4);
  EXPECT_LT((w - td.exosystem_map() * fv).norm(), 1e-12 * fv.norm());
  const MatrixXd Bm = Bb * models().k_i.asDiagonal() * models().rig.amplifier.dc_gain_A_V;
  // The gravity's disturbance carries the rotor's weight: the bearing forces k_i i of d sum to m g per axis.
  const Eigen::Vector4d force = models().k_i.cwiseProduct(d) * models().rig.amplifier.dc_gain_A_V;
  const double weight = (on_disks.gravity_force().transpose() * Bb).cwiseAbs().maxCoeff();
  EXPECT_GT(d.norm(), 0.0);
  EXPECT_GT(weight, 0.0);
  std::printf("gravity as bearing forces: %.2f %.2f %.2f %.2f N\n", force[0], force[1], force[2], force[3]);
  EXPECT_NEAR(force[0] + force[2], force[1] + force[3], 1e-9 * std::abs(force[0] + force[2]));
  EXPECT_GT(std::abs(force[0] + force[2]), 10.0);
}

TEST(RotorDesignTruthTest, UpdateAllocatesNothing) {
  const numerics::StateSpace dm = design_model(models(), 0.0);
  const auto dz = numerics::c2d_zoh(dm.A, dm.B, kTs);
  const RotorContinuousModel ode(models(), scenario_with_unbalance(0.4, 0.8));
  RotorDesignTruth truth(models(), dz.Ad, dz.Bd, ode.unbalance_input(), ode.gravity_force(), 4);
  VectorXd xm = VectorXd::Constant(models().modal_states(), 1e-6);
  const std::vector<double> f{1.0, 2.0, -3.0, 0.5};
  ChannelVector u;
  u.size = 4;
  truth.update({xm.data(), static_cast<std::size_t>(xm.size())}, f, u);
  test::AllocationCounter counter;
  double sum = 0.0;
  for (int k = 0; k < 100; ++k)
    sum += truth.update({xm.data(), static_cast<std::size_t>(xm.size())}, f, u)[0];
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_NE(sum, 0.0);
}

TEST(RotorDesignTruthTest, WrongShapesAreRefused) {
  const RotorContinuousModel ode(models(), scenario_with_unbalance(0.4, 0.8));
  EXPECT_THROW(RotorDesignTruth(models(), MatrixXd::Identity(20, 20), MatrixXd::Zero(20, 4),
                                ode.unbalance_input(), ode.gravity_force(), 4),
               std::invalid_argument);
}

}  // namespace
}  // namespace amb::rotor
