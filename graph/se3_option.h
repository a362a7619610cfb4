// SE3 as an option value (config/options.h): the list [tx, ty, tz, qx, qy, qz, qw]
// (translation [m], then the rotation's unit quaternion x, y, z, w; normalized on load, a
// norm off 1 by more than 1e-3 is an error).
#pragma once

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dvio/config/options.h"
#include "dvio/graph/se3.h"

namespace dvio {

template <>
struct OptionTraits<SE3> {
  static constexpr int kSize = 7;
  static constexpr const char* kShape = "[tx, ty, tz, qx, qy, qz, qw]";
  static std::array<double, 7> ToNumbers(const SE3& T) {
    const Eigen::Vector3d t = T.translation();
    const Eigen::Quaterniond q = T.rotation().quaternion();
    return {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
  }
  static SE3 FromNumbers(const std::array<double, 7>& a) {
    Eigen::Quaterniond q(a[6], a[3], a[4], a[5]);
    if (!(std::abs(q.norm() - 1.0) < 1e-3)) {
      throw std::invalid_argument("not a unit quaternion (norm " + std::to_string(q.norm()) + ")");
    }
    q.normalize();
    return SE3(SO3(q), Eigen::Vector3d(a[0], a[1], a[2]));
  }
};

}  // namespace dvio
