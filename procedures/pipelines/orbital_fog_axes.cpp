#include "procedures/pipelines/orbital_fog_axes.hpp"

#include <cmath>

namespace fogrig::pipelines::orbital {

Mat43 fog_axes() {
  Mat43 a;
  const double s = -1.0 / std::sqrt(3.0);
  a << 1, 0, 0,  //
      0, 1, 0,   //
      0, 0, 1,   //
      s, s, s;
  return a;
}

Mat34 fog_pinv(const Mat43& axes) {
  const Mat3 ata = axes.transpose() * axes;
  return ata.inverse() * axes.transpose();
}

}  // namespace fogrig::pipelines::orbital
