#include "dvio/vio/final_trajectory.h"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

namespace dvio {

std::vector<std::optional<SE3>> ComposeFinalCameraPoses(const std::vector<FinalFrameInput>& frames,
                                                        const std::vector<std::optional<SE3>>& final_keyframe_pose) {
  if (final_keyframe_pose.size() != frames.size()) {
    throw std::invalid_argument("ComposeFinalCameraPoses: one keyframe entry per frame needed");
  }
  std::vector<std::optional<SE3>> out(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const FinalFrameInput& f = frames[i];
    if (!f.has_pose) continue;
    const bool with_reference = f.use_tracking && f.reference_frame >= 0 &&
                                static_cast<size_t>(f.reference_frame) < frames.size() &&
                                final_keyframe_pose[static_cast<size_t>(f.reference_frame)].has_value();
    if (f.is_keyframe && final_keyframe_pose[i]) {
      out[i] = *final_keyframe_pose[i];
    } else if (with_reference) {
      out[i] = *final_keyframe_pose[static_cast<size_t>(f.reference_frame)] * f.T_cur_ref.inverse();
    } else {
      out[i] = f.T_wf_c;
    }
  }
  return out;
}

Sim3Fit FitSim3ToReference(const std::vector<SE3>& src, const std::vector<SE3>& ref) {
  if (src.size() != ref.size()) throw std::invalid_argument("FitSim3ToReference: src and ref differ in size");
  const size_t n = src.size();
  if (n < 3) throw std::invalid_argument("FitSim3ToReference: needs at least 3 pose pairs");
  // Rotation: the chordal mean, argmax_R tr(R^T M) with M = sum R_ref R_src^T (SVD, det +1).
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean_src = Eigen::Vector3d::Zero(), mean_ref = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    M += ref[i].rotation().matrix() * src[i].rotation().matrix().transpose();
    mean_src += src[i].translation();
    mean_ref += ref[i].translation();
  }
  mean_src /= static_cast<double>(n);
  mean_ref /= static_cast<double>(n);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) D(2, 2) = -1.0;
  Sim3Fit fit;
  fit.R = SO3::FromMatrix(svd.matrixU() * D * svd.matrixV().transpose());
  double num = 0.0, den = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d xs = fit.R * (src[i].translation() - mean_src);
    num += (ref[i].translation() - mean_ref).dot(xs);
    den += xs.squaredNorm();
  }
  if (!(den > 0.0)) throw std::invalid_argument("FitSim3ToReference: the source positions do not spread");
  fit.scale = num / den;
  if (!(fit.scale > 0.0) || !std::isfinite(fit.scale)) {
    throw std::invalid_argument("FitSim3ToReference: no positive scale (the paths disagree)");
  }
  fit.t = mean_ref - fit.scale * (fit.R * mean_src);
  fit.num_pairs = static_cast<int>(n);
  double sp = 0.0, sr = 0.0;
  for (size_t i = 0; i < n; ++i) {
    sp += (ref[i].translation() - fit.Apply(src[i].translation())).squaredNorm();
    sr += (ref[i].rotation() * (fit.R * src[i].rotation()).inverse()).Log().squaredNorm();
  }
  fit.position_rms = std::sqrt(sp / static_cast<double>(n));
  fit.rotation_rms_deg = std::sqrt(sr / static_cast<double>(n)) * 180.0 / M_PI;
  return fit;
}

}  // namespace dvio
