#include "procedures/pipelines/lsq.hpp"

#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace fogrig::pipelines {

LsqFit least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& weights,
                     bool known_weights) {
  const auto m = A.rows(), n = A.cols();
  if (b.size() != m) throw std::invalid_argument("least_squares: A and b differ in rows");
  if (weights.size() != 0 && weights.size() != m) throw std::invalid_argument("least_squares: weights size");
  if (m < n)
    throw std::invalid_argument("least_squares: fewer equations (" + std::to_string(m) + ") than unknowns (" +
                                std::to_string(n) + ")");
  Eigen::VectorXd sw = weights.size() == 0 ? Eigen::VectorXd::Ones(m) : Eigen::VectorXd(weights.cwiseSqrt());
  const Eigen::MatrixXd Aw = sw.asDiagonal() * A;
  const Eigen::VectorXd bw = sw.asDiagonal() * b;
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Aw);
  qr.setThreshold(1e-12);
  if (qr.rank() < n)
    throw std::invalid_argument("least_squares: design is rank deficient (rank " + std::to_string(qr.rank()) +
                                " of " + std::to_string(n) + ")");
  LsqFit f;
  f.x = qr.solve(bw);
  f.residuals = b - A * f.x;
  f.rss = (sw.asDiagonal() * f.residuals).squaredNorm();
  f.dof = static_cast<int>(m - n);
  f.rms = m > 0 ? std::sqrt(f.residuals.squaredNorm() / static_cast<double>(m)) : 0.0;
  f.sigma2 = known_weights ? 1.0 : (f.dof > 0 ? f.rss / f.dof : std::numeric_limits<double>::quiet_NaN());
  const Eigen::MatrixXd R = qr.matrixR().topLeftCorner(n, n).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd Rinv = R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(n, n));
  const Eigen::MatrixXd P = qr.colsPermutation();
  f.cov = f.sigma2 * (P * (Rinv * Rinv.transpose()) * P.transpose());
  return f;
}

int matrix_rank(const Eigen::MatrixXd& A) {
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  qr.setThreshold(1e-10);
  return static_cast<int>(qr.rank());
}

}  // namespace fogrig::pipelines
