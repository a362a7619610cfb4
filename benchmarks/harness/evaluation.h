// Trajectory evaluation as evo and rpg_trajectory_evaluation compute it.
//
//  * Association (evo, core/sync.py): for every pose of the SHORTER trajectory, the
//    nearest-in-time pose of the longer one, kept if |dt| <= max_dt (default 10 ms); the
//    first of equally near poses wins. A long-trajectory pose may be used twice.
//  * ATE (absolute trajectory error; Sturm et al. IROS 2012, evo's APE "translation
//    part"): e_i = || p_gt_i - (s R p_est_i + t) || after alignment (alignment.h), with
//    rmse, mean, median, population std, min, max. Rotation part: angle of
//    R_gt_i^T (R R_est_i) in degrees.
//  * RPE per frame (evo's default delta = 1 frame): E_i = (G_i^-1 G_{i+1})^-1 (P_i^-1
//    P_{i+1}) on consecutive associated pairs; translation norm [m], angle [deg].
//  * RPE over distance segments (rpg, Zhang and Scaramuzza IROS 2018, sec. V): for each
//    length d and each start pair i, the first pair j with gt path length from i >= d;
//    E = (G_i^-1 G_j)^-1 (P_i^-1 P_j) with the estimate scaled by the alignment scale;
//    translation error [m] and [% of d], rotation error [deg].
//  * Scale error: the Sim(3) Umeyama scale s between estimate and ground truth (whatever
//    the chosen alignment): scale_error_pct = 100 |1 - s|.
//  * Completion: the part of the ground-truth time span covered by associated estimates,
//    where consecutive associated estimates more than completion_max_gap_s apart leave
//    the gap uncovered; in [0, 1].
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dvio/benchmarks/harness/alignment.h"
#include "dvio/io/ground_truth.h"

namespace dvio {

struct EvaluationOptions {
  int64_t max_dt_ns = 10'000'000;  // association: max |t_gt - t_est| [ns] (evo: 0.01 s)
  AlignMode align = AlignMode::kSe3;  // alignment applied before the ATE
  int align_num_poses = -1;           // align on the first n associated pairs; -1: all
  // RPE segment lengths [m]; empty: 10, 20, 30, 40, 50 % of the gt path length (rpg).
  std::vector<double> rpe_segment_lengths_m;
  double completion_max_gap_s = 1.0;  // gaps between estimates longer than this [s] are uncovered
};

struct ErrorStats {
  size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
};
// evo/numpy semantics: median of an even count averages the two middle values; std is
// the population standard deviation. All zero for an empty input.
ErrorStats ComputeStats(std::vector<double> values);

// Indices into the two timestamp lists (both strictly increasing).
struct Association {
  std::vector<size_t> gt_index;
  std::vector<size_t> est_index;
};
Association AssociateByTime(const std::vector<int64_t>& gt_t_ns, const std::vector<int64_t>& est_t_ns,
                            int64_t max_dt_ns);

struct RpeSegment {
  double length_m = 0;
  ErrorStats translation_m;
  ErrorStats translation_pct;
  ErrorStats rotation_deg;
};

struct EvaluationResult {
  size_t num_gt = 0, num_est = 0, num_pairs = 0;
  AlignMode align = AlignMode::kSe3;
  Alignment alignment;
  ErrorStats ate_m;          // translation ATE
  ErrorStats ate_rot_deg;    // rotation ATE
  ErrorStats rpe_frame_m;    // per-frame RPE, translation
  ErrorStats rpe_frame_deg;  // per-frame RPE, rotation
  std::vector<RpeSegment> rpe_segments;
  double sim3_scale = 1.0;
  double scale_error_pct = 0.0;
  double completion = 0.0;
  double gt_path_length_m = 0.0;  // along associated gt poses
  // Per associated pair, for plots and JSON: time [s], gt and aligned estimate positions,
  // and the ATE translation error [m].
  std::vector<double> t_s;
  std::vector<Eigen::Vector3d> p_gt, p_est_aligned;
  std::vector<double> ate_errors_m;
};

// Evaluates `est` against `gt`. Throws std::invalid_argument with a clear message when
// no (or too few) poses associate.
EvaluationResult EvaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                    const EvaluationOptions& options = {});

// Moves a body trajectory to a sensor rigidly mounted on the body: every pose T_w_b becomes
// T_w_b * T_b_s (velocity and biases are dropped: they belong to the body). Evaluate a
// monocular VO in the camera frame (both trajectories moved with the camera's T_BS): its body
// poses carry the metric lever arm T_b_c under the VO's arbitrary scale, which no Sim(3)
// alignment of body positions can fit (docs/DESIGN.md, issue 13), while DSO and the
// literature score the camera.
Trajectory ToSensorFrame(const Trajectory& body, const SE3& T_b_s);

// ---- Per-segment evaluation (a run's segments.csv, vio/run_folder_sink.h) ----
// After a tracking loss and re-initialization, monocular VO continues in a new segment
// with its own scale (and frame); one alignment over all segments would score the
// segments' mutual misplacement, not the odometry. Per segment: each segment's poses are
// aligned on their own (options.align, options.align_num_poses per segment); segments
// whose poses do not associate with at least 3 ground-truth poses are not evaluated (said
// in SegmentEvaluation::not_evaluated) and count as not covered.
// `combined` is the evaluation of all evaluated segments' aligned poses together without
// further alignment: its ATE is over every evaluated pose (each in its own segment's
// alignment), its completion counts only evaluated segments (so a run that loses half its
// frames in short unalignable pieces shows it); its per-frame RPE includes the pairs that
// straddle two segments (the step between their alignments): read the segments' own RPE.
struct SegmentStart {
  int segment = 0;
  uint64_t first_frame_id = 0;
  int64_t first_t_ns = 0;
  std::string cause;       // "start", "reinit_after_loss"
  int64_t loss_t_ns = -1;  // the last lost frame before it (-1: none)
};
// Reads segments.csv (header `segment,first_frame_id,first_t_ns,cause,loss_t_ns`); rows in
// strictly increasing segment and first_t_ns. ParseError naming file and line otherwise.
std::vector<SegmentStart> ReadSegments(const std::string& path);

struct SegmentEvaluation {
  int segment = 0;
  int64_t first_t_ns = 0, last_t_ns = 0;  // of its estimated poses
  size_t num_est = 0;                     // estimated poses in it
  bool evaluated = false;
  std::string not_evaluated;  // why not (too few associated poses, degenerate alignment)
  EvaluationResult result;    // valid if evaluated
};

struct SegmentedEvaluation {
  std::vector<SegmentEvaluation> segments;
  size_t num_evaluated = 0;
  EvaluationResult combined;  // see above; combined.align = the per-segment mode
};

// Throws std::invalid_argument when no segment can be evaluated.
SegmentedEvaluation EvaluatePerSegment(const Trajectory& gt, const Trajectory& est,
                                       const std::vector<SegmentStart>& segments,
                                       const EvaluationOptions& options = {});

}  // namespace dvio
