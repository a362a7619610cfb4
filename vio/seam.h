// The frontend/backend seam of the vio System (vio/system.h), as free functions so a test
// pins its conventions:
//   frontend: CAMERA poses T_wf_c in its own world wf, monocular units; the tracker's
//             TrackingResult::T_cur_ref (maps reference-camera coordinates into the current
//             camera) with information_ref_cur (right perturbation of T_ref_cur, [dtheta, dp]).
//   backend:  BODY (IMU) poses T_w_b in the metric gravity-aligned world w;
//             RelativePoseMeasurement::T_ref_cur is the CAMERA pose of the current frame in
//             the reference camera, translation in metres (relative_pose_factor.h).
//   FrontendToWorld: the Sim(3) between the two worlds, p_w = s R_w_wf p_wf + t_w_wf.
#pragma once

#include <cstdint>

#include "dvio/backend/sliding_window.h"
#include "dvio/frontend/coarse_tracker.h"
#include "dvio/graph/se3.h"

namespace dvio {

struct FrontendToWorld {
  double scale = 1.0;  // metres per frontend unit
  SO3 R_w_wf;
  Eigen::Vector3d t_w_wf = Eigen::Vector3d::Zero();

  // Camera pose in the frontend world -> camera pose in the metric world, and back.
  SE3 ToWorld(const SE3& T_wf_c) const {
    return SE3(R_w_wf * T_wf_c.rotation(), scale * (R_w_wf * T_wf_c.translation()) + t_w_wf);
  }
  SE3 ToFrontend(const SE3& T_w_c) const {
    const SO3 R_wf_w = R_w_wf.inverse();
    return SE3(R_wf_w * T_w_c.rotation(), (R_wf_w * (T_w_c.translation() - t_w_wf)) / scale);
  }
  // The map that takes frontend camera pose T_wf_c onto world camera pose T_w_c, this scale.
  static FrontendToWorld Anchored(double scale, const SE3& T_wf_c, const SE3& T_w_c) {
    FrontendToWorld m;
    m.scale = scale;
    m.R_w_wf = T_w_c.rotation() * T_wf_c.rotation().inverse();
    m.t_w_wf = T_w_c.translation() - scale * (m.R_w_wf * T_wf_c.translation());
    return m;
  }
};

// The tracker's result against frontend frame `ref_frame_id` as the backend's measurement:
// T_ref_cur = T_cur_ref^-1 with the translation in metres (x scale), information
// H_m = D^-1 H D^-1 with D = diag(1, 1, 1, s, s, s) (dp_m = s dp_f).
inline RelativePoseMeasurement MeasurementFromTracking(uint64_t ref_frame_id, const TrackingResult& tracking,
                                                       double scale) {
  RelativePoseMeasurement m;
  m.ref_frame_id = ref_frame_id;
  const SE3 T_ref_cur = tracking.T_cur_ref.inverse();
  m.T_ref_cur = SE3(T_ref_cur.rotation(), scale * T_ref_cur.translation());
  Matrix6d D_inv = Matrix6d::Identity();
  D_inv.diagonal().tail<3>().setConstant(1.0 / scale);
  m.information = D_inv * tracking.information_ref_cur * D_inv;
  m.tracking_good = tracking.status == TrackingStatus::kOk;
  return m;
}

}  // namespace dvio
