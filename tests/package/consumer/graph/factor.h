// The user's own graph/factor.h: a position (GPS-like) factor on an SE3 pose. Its path is
// the same as dvio's graph/factor.h on purpose: dvio's headers are <dvio/graph/...>, so the
// two never collide.
#pragma once

#include <dvio/graph/factor.h>

namespace user {

// r = p_w_b - z_w (3-dim, metres). With dvio's retraction (R <- R Exp(dtheta),
// p <- p + R dp, tangent [dtheta, dp]): d r / d dtheta = 0, d r / d dp = R_w_b.
class PositionFactor final : public dvio::SizedFactor<3, dvio::SE3> {
 public:
  PositionFactor(dvio::Key key, const Eigen::Vector3d& z_w, dvio::NoiseModel noise)
      : SizedFactor({key}, std::move(noise)), z_w_(z_w) {}
  Residual Evaluate(const dvio::SE3& T_w_b, Jacobian<dvio::SE3>* d_res_d_T_w_b) const override {
    if (d_res_d_T_w_b) {
      d_res_d_T_w_b->leftCols<3>().setZero();
      d_res_d_T_w_b->rightCols<3>() = T_w_b.rotation().matrix();
    }
    return T_w_b.translation() - z_w_;
  }
  std::string Name() const override { return "user::PositionFactor"; }

 private:
  Eigen::Vector3d z_w_;
};

}  // namespace user
