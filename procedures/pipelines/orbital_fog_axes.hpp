// The 4-FOG redundant unit's geometry as the in-orbit calibration sees it (docs/methods/orbital.md):
// nominal sensitive axes X, Y, Z and the skew gyro −(1,1,1)/√3 (docs/methods/conventions.md), and
// the least-squares map from the four readings to body rates. Pure, thread-safe.
#pragma once

#include "core/frames.hpp"

namespace fogrig::pipelines::orbital {

using core::Mat3;
using core::Quat;
using core::Vec3;
using Mat43 = Eigen::Matrix<double, 4, 3>;
using Mat34 = Eigen::Matrix<double, 3, 4>;
using Vec4 = Eigen::Vector4d;

// Nominal sensitive axes (rows).
Mat43 fog_axes();
// Least-squares map from the four gyro readings to body rates: (AᵀA)⁻¹Aᵀ.
Mat34 fog_pinv(const Mat43& axes);

}  // namespace fogrig::pipelines::orbital
