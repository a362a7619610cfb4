// Trajectory alignment: Umeyama's closed-form least-squares similarity (Umeyama, "Least-
// squares estimation of transformation parameters between two point patterns", PAMI 1991,
// eq. 34-43) for SE(3) and Sim(3), and the 4-DoF position + yaw alignment used for VIO
// (gravity makes roll and pitch observable; Zhang and Scaramuzza, "A Tutorial on
// Quantitative Trajectory Evaluation for Visual(-Inertial) Odometry", IROS 2018, sec. IV).
//
// All solve   min_{s,R,t} sum_i || y_i - (s R x_i + t) ||^2   with x = estimate positions
// and y = ground-truth positions; the result maps the estimate into the ground-truth frame:
// p_gt ~= s * R * p_est + t. evo's `-a` and `-as` are SE(3)/Sim(3) here; rpg's "posyaw"
// is kPosYaw (R a rotation about the world z axis, s = 1).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "dvio/graph/se3.h"

namespace dvio {

enum class AlignMode {
  kNone,    // identity
  kSe3,     // rotation + translation
  kSim3,    // rotation + translation + scale
  kPosYaw,  // yaw (about z) + translation: the 4 unobservable DoF of VIO
};
// "none", "se3", "sim3", "posyaw" (also "4dof"); throws std::invalid_argument otherwise.
AlignMode ParseAlignMode(const std::string& name);
const char* AlignModeName(AlignMode mode);

// p_gt ~= scale * (T_gt_est.rotation() * p_est) + T_gt_est.translation().
struct Alignment {
  SE3 T_gt_est;
  double scale = 1.0;
  Eigen::Vector3d Apply(const Eigen::Vector3d& p_est) const {
    return scale * (T_gt_est.rotation() * p_est) + T_gt_est.translation();
  }
  // Applies the alignment to a pose (the scale acts on the position only).
  SE3 Apply(const SE3& T_est_b) const {
    return SE3(T_gt_est.rotation() * T_est_b.rotation(), Apply(T_est_b.translation()));
  }
};

// Aligns the first `num_points` pairs (all if < 0 or > size), i.e. rpg's "first n poses".
// Throws std::invalid_argument if too few points are given (SE3/Sim3: 3, posyaw: 2; 1 for
// posyaw/se3 with num_points == 1, which aligns the first pose exactly only when the full
// poses are given; this function sees positions only, so it needs >= 2 points) or the
// points are degenerate (all identical).
Alignment AlignPositions(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
                         AlignMode mode, int num_points = -1);

}  // namespace dvio
