// The final trajectory of a run (trajectory_final.txt): every frame's pose from the
// photometric window's FINAL keyframe poses, written once at the end of the run, next to the
// online trajectory.txt (each frame's pose when it was settled, which stays as it is).
//
// This is the trajectory DSO and DM-VIO write at the end of a run and evaluate (DSO's and
// DM-VIO's printResult: a keyframe at its last BA estimate, any other frame as its tracking
// reference's final pose composed with the tracker's relative pose; DM-VIO's resultScaled.txt
// then maps all of it into the metric IMU world by ONE transform, its final DSO-to-IMU
// Sim(3)). dvio does the same:
//   1. ComposeFinalCameraPoses: in the frontend's world, keyframe = its final pose
//      (VisualOdometry::KeyframePoses), a tracked frame = T_wf_ref,final * T_cur_ref^-1 with
//      the tracker's own T_cur_ref (not the pose the frame had online, which in vio is the
//      IMU-fused one), any other frame (initializer frames, frames without a reference) its
//      online frontend pose.
//   2. vio only: one Sim(3) per group of frames that share a frontend world and a metric world
//      (frontend segment x backend segment: System::FinalOutputs::fits), fitted to the
//      backend's ONLINE metric camera poses of the same frames (FitSim3ToReference): the
//      final trajectory has the photometric window's shape and the backend's (IMU) metric scale, gravity direction and
//      position on average over the segment, instead of the scale the system layer had when
//      each frame was settled (vio/system.h scale_refresh_*: every re-anchoring bends the
//      online trajectory; docs/DESIGN.md "Final trajectory").
// A vio frame without a frontend pose (IMU-only bridge of a loss) or in a group with too few
// fitted frames keeps its online pose; FinalPose::source says which.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/graph/se3.h"

namespace dvio {

struct FinalTrajectoryOptions {
  bool enabled = true;     // write trajectory_final.txt (and in vio keyframes.txt / map.ply through the fit)
  int min_fit_frames = 20;  // [frames] a vio group fits its Sim(3) from at least this many frames, else online poses
  template <typename V>
  void VisitFields(V& v) {
    v("enabled", enabled, "", "final trajectory (trajectory_final.txt) from the final keyframe poses");
    v("min_fit_frames", min_fit_frames, "frames",
      "vio: a frontend segment's Sim(3) to the backend's metric poses needs this many frames", opt::Min(3));
  }
};

// One frame of the frontend (frames() order), what the composition needs.
struct FinalFrameInput {
  bool has_pose = false;     // the frontend posed it (online)
  SE3 T_wf_c;                // its online frontend camera pose (valid if has_pose)
  bool is_keyframe = false;
  // The tracker's relative pose against reference_frame is used (a tracked frame whose
  // measurement is trusted; in vio not one the IMU gate refused).
  bool use_tracking = false;
  int reference_frame = -1;  // frames() index of its tracking reference keyframe
  SE3 T_cur_ref;             // the tracker's result (valid if use_tracking)
};

// Final frontend camera poses, one per input frame (nullopt where the input has no pose).
// `final_keyframe_pose[i]`: frame i's final keyframe pose if frame i is a keyframe with one.
std::vector<std::optional<SE3>> ComposeFinalCameraPoses(const std::vector<FinalFrameInput>& frames,
                                                        const std::vector<std::optional<SE3>>& final_keyframe_pose);

// A similarity T_ref_src: p_ref = scale * R * p_src + t, R_ref_c = R * R_src_c.
struct Sim3Fit {
  double scale = 1.0;
  SO3 R;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int num_pairs = 0;
  double position_rms = 0.0;  // rms |p_ref - (s R p_src + t)| over the pairs (reference units)
  double rotation_rms_deg = 0.0;  // rms angle of R_ref_c (R R_src_c)^-1 over the pairs [deg]
  SE3 Apply(const SE3& T_src_c) const { return SE3(R * T_src_c.rotation(), scale * (R * T_src_c.translation()) + t); }
  Eigen::Vector3d Apply(const Eigen::Vector3d& p_src) const { return scale * (R * p_src) + t; }
};

// The Sim(3) mapping the `src` camera poses onto the `ref` ones (same frames, pairwise):
// R = the chordal L2 mean of R_ref,i R_src,i^T (orientations decide the rotation, so a straight
// path's roll about its own line is still fixed, and in vio the gravity direction is the
// backend's), then scale and translation by least squares on the positions given R:
// s = sum (p_ref - mean_ref) . R (p_src - mean_src) / sum |p_src - mean_src|^2.
// Throws std::invalid_argument if the sizes differ, fewer than 3 pairs are given, or the
// source positions do not spread (all equal) or give a scale <= 0.
Sim3Fit FitSim3ToReference(const std::vector<SE3>& src, const std::vector<SE3>& ref);

}  // namespace dvio
