#include "procedures/pipelines/gls_ar1.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "procedures/pipelines/lsq.hpp"

namespace fogrig::pipelines {
namespace {

Eigen::MatrixXd line_design(int n) {
  Eigen::MatrixXd A(n, 2);
  for (int i = 0; i < n; ++i) A.row(i) << 1.0, -1.0 + 2.0 * i / (n - 1);
  return A;
}

TEST(GlsAr1, WhiteNoiseGivesTheLeastSquaresFit) {
  const int n = 800;
  const Eigen::MatrixXd A = line_design(n);
  std::mt19937 rng(3);
  std::normal_distribution<double> white(0.0, 0.5);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) b(i) = 1.0 + 0.3 * A(i, 1) + white(rng);
  const GlsAr1Fit g = gls_ar1_white(A, b);
  const LsqFit ols = least_squares(A, b);
  // The noise model finds (almost) nothing correlated; the estimates and errors are the plain ones.
  EXPECT_GT(g.white_fraction(), 0.8) << "phi " << g.phi << " lambda " << g.white_ratio;
  EXPECT_NEAR(std::sqrt(g.noise_variance()), 0.5, 0.03);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(g.x(k), ols.x(k), 0.2 * ols.std_errors()(k));
    EXPECT_NEAR(g.std_errors(k) / ols.std_errors()(k), 1.0, 0.15);
    EXPECT_GT(g.dof(k), 50.0);
  }
}

TEST(GlsAr1, Ar1NoiseIsFoundAndEvenStepsAreTheDefault) {
  const int n = 1500;
  const Eigen::MatrixXd A = line_design(n);
  std::mt19937 rng(5);
  std::normal_distribution<double> white(0.0, 0.1);
  Eigen::VectorXd b(n);
  double ar = 0.0;
  for (int i = 0; i < n; ++i) {
    ar = 0.8 * ar + white(rng);
    b(i) = 2.0 - 0.5 * A(i, 1) + ar;
  }
  const GlsAr1Fit g = gls_ar1_white(A, b);
  EXPECT_NEAR(g.phi, 0.8, 0.04);
  EXPECT_LT(g.white_fraction(), 0.1);
  EXPECT_NEAR(std::sqrt(g.sigma2), 0.1, 0.01);
  // The constant's error: the long-run standard deviation σ/(1 − φ) over √n.
  EXPECT_NEAR(g.std_errors(0), 0.1 / 0.2 / std::sqrt(n), 0.25 * 0.1 / 0.2 / std::sqrt(n));
  EXPECT_LT(std::abs(g.x(0) - 2.0), 4.0 * g.std_errors(0));
  EXPECT_LT(std::abs(g.x(1) + 0.5), 4.0 * g.std_errors(1));
  const GlsAr1Fit same = gls_ar1_white(A, b, std::vector<double>(n, 1.0));
  EXPECT_DOUBLE_EQ(same.phi, g.phi);
  EXPECT_DOUBLE_EQ(same.x(1), g.x(1));
}

TEST(GlsAr1, BadInputsAreNamed) {
  const Eigen::MatrixXd A = line_design(10);
  EXPECT_THROW(gls_ar1_white(A, Eigen::VectorXd::Zero(9)), std::invalid_argument);
  EXPECT_THROW(gls_ar1_white(A, Eigen::VectorXd::Zero(10), std::vector<double>(9, 1.0)),
               std::invalid_argument);
  std::vector<double> back(10, 1.0);
  back[4] = -1.0;
  EXPECT_THROW(gls_ar1_white(A, Eigen::VectorXd::Zero(10), back), std::invalid_argument);
  EXPECT_THROW(gls_ar1_white(line_design(4), Eigen::VectorXd::Zero(4)), std::invalid_argument);
  Eigen::MatrixXd twice(10, 2);
  twice.col(0).setOnes();
  twice.col(1).setOnes();
  EXPECT_THROW(gls_ar1_white(twice, Eigen::VectorXd::Zero(10)), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::pipelines
