// Rotor FE model: matrix properties (symmetry, skew-symmetry, definiteness) and the natural
// frequencies of table 3.2 (free-free and with 2.5 MN/m supports at the NDE and DE bearings).
#include "core/rotor/rotor_fe.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/rig/rotor_config.hpp"

namespace amb::rotor {
namespace {

class RotorFeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    rig_ = new RotorRigConfig(load_rotor_rig("configs/rigs/rotor.toml"));
    fe_ = new RotorFe(assemble_rotor_fe(rig_->geometry));
  }
  static void TearDownTestSuite() {
    delete fe_;
    delete rig_;
  }
  static std::vector<int> bearing_nodes() {
    return {station_index(*fe_, rig_->bearings[0].z_m), station_index(*fe_, rig_->bearings[1].z_m)};
  }
  static RotorRigConfig* rig_;
  static RotorFe* fe_;
};
RotorRigConfig* RotorFeTest::rig_ = nullptr;
RotorFe* RotorFeTest::fe_ = nullptr;

TEST_F(RotorFeTest, SizesAndMass) {
  EXPECT_EQ(fe_->nodes(), 50);
  EXPECT_EQ(fe_->M.rows(), 200);
  EXPECT_NEAR(fe_->mass_kg, 44.9, 0.449);
  EXPECT_NEAR(fe_->node_z_m[fe_->nodes() - 1], 1.23, 1e-9);
  // Rigid translation: 1' M 1 over the x DOFs is the total mass.
  Eigen::VectorXd ux = Eigen::VectorXd::Zero(fe_->dofs());
  for (int n = 0; n < fe_->nodes(); ++n) ux[4 * n] = 1.0;
  EXPECT_NEAR(ux.dot(fe_->M * ux), fe_->mass_kg, 1e-9 * fe_->mass_kg);
  // ... and it is a zero-energy mode of K.
  EXPECT_LT((fe_->K * ux).norm(), 1e-6 * fe_->K.norm());
}

TEST_F(RotorFeTest, SymmetryAndDefiniteness) {
  const double tol = 1e-12;
  EXPECT_LT((fe_->M - fe_->M.transpose()).norm(), tol * fe_->M.norm());
  EXPECT_LT((fe_->K - fe_->K.transpose()).norm(), tol * fe_->K.norm());
  EXPECT_LT((fe_->D - fe_->D.transpose()).norm(), tol * fe_->D.norm());
  EXPECT_LT((fe_->G + fe_->G.transpose()).norm(), tol * fe_->G.norm());
  EXPECT_GT(fe_->G.norm(), 0.0);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(fe_->M), ed(fe_->D), ek(fe_->K);
  EXPECT_GT(em.eigenvalues().minCoeff(), 0.0);
  EXPECT_GT(ed.eigenvalues().minCoeff(), 0.0);
  // K: positive semi-definite with exactly four rigid-body modes (two per plane).
  const double kmax = ek.eigenvalues().maxCoeff();
  int zero = 0;
  for (int i = 0; i < ek.eigenvalues().size(); ++i) {
    EXPECT_GT(ek.eigenvalues()[i], -1e-9 * kmax);
    if (std::abs(ek.eigenvalues()[i]) < 1e-9 * kmax) ++zero;
  }
  EXPECT_EQ(zero, 4);
}

TEST_F(RotorFeTest, FreeFreeFrequenciesMatchTable32) {
  const Eigen::VectorXd f = natural_frequencies_hz(*fe_, {}, 0.0, 5);
  EXPECT_LT(f[0], 1e-3);
  EXPECT_LT(f[1], 1e-3);
  const double target[] = {224.0, 549.0, 982.0};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(f[i + 2] / target[i], 1.0, 0.03)
        << "free-free bending mode " << i + 1 << ": " << f[i + 2] << " Hz";
  }
}

TEST_F(RotorFeTest, SupportedFrequenciesMatchTable32) {
  const Eigen::VectorXd f = natural_frequencies_hz(*fe_, bearing_nodes(), 2.5e6, 5);
  const double target[] = {52.2, 88.8, 243.0, 552.0, 982.0};
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(f[i] / target[i], 1.0, 0.03) << "supported mode Nc" << i + 1 << ": " << f[i] << " Hz";
  }
}

TEST_F(RotorFeTest, CampbellForwardWhirlStiffensBackwardSoftens) {
  Eigen::VectorXd speeds(2);
  speeds << 100.0, 1500.0;  // rad/s
  const CampbellData c = campbell_diagram(*fe_, bearing_nodes(), 5e6, 5, speeds);
  for (int m = 2; m < 5; ++m) {  // bending modes: gyroscopic splitting is clear
    EXPECT_GT(c.forward_hz(m, 1), c.forward_hz(m, 0)) << "mode " << m;
    EXPECT_LT(c.backward_hz(m, 1), c.backward_hz(m, 0)) << "mode " << m;
    EXPECT_GT(c.forward_hz(m, 1), c.backward_hz(m, 1));
  }
}

}  // namespace
}  // namespace amb::rotor
