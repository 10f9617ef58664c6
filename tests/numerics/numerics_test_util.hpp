#pragma once
// Shared checks for the numerics tests.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <string>

namespace amb::numerics::testing {

/// ||X - Y||_F / max(1e-300, ||Y||_F).
inline double rel_diff(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y) {
  return (X - Y).norm() / std::max(1e-300, Y.norm());
}

inline bool is_symmetric(const Eigen::MatrixXd& X, double tol = 1e-12) {
  return (X - X.transpose()).norm() <= tol * std::max(1.0, X.norm());
}

/// Smallest eigenvalue of the symmetric part.
inline double min_eig(const Eigen::MatrixXd& X) {
  const Eigen::MatrixXd S = 0.5 * (X + X.transpose());
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S).eigenvalues().minCoeff();
}

/// Expects that fn() throws E and the message contains `part`.
template <typename E, typename Fn>
void expect_throw_with(Fn fn, const std::string& part) {
  try {
    fn();
    ADD_FAILURE() << "expected an exception containing '" << part << "'";
  } catch (const E& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << "message: " << e.what();
  }
}

}  // namespace amb::numerics::testing
