// What the vio tests share: the small system options (a 250x160 pinhole, 800 points), the
// built-in flight rendered at a third of EuRoC's resolution, and the evaluation of a run's
// frames against the rendered ground truth.
#pragma once

#include <string>
#include <vector>

#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/io/ground_truth.h"
#include "dvio/synth/sequence.h"
#include "dvio/vio/run_sink.h"
#include "dvio/vio/system.h"
#include "tests/support/temp_dir.h"

namespace dvio::testing {

inline SystemOptions SmallSystemOptions(const std::string& mode) {
  SystemOptions o;
  o.mode = mode;
  o.pinhole_width = 250;
  o.pinhole_height = 160;
  o.init.min_window_s = 2.0;  // a 5-10 s flight
  // The default (0.01) waits about a second longer for the first alignment: on a 6 s flight
  // most frames would come before it (RenderedFlightIsMetricWithinTwoPercent: 65 alignment-
  // posed frames vs 55 backend ones, vi init at 3.25 s).
  o.init.max_scale_rel_sigma = 0.02;
  o.frontend.pyramid_levels = 4;
  o.frontend.candidates_per_keyframe = 800;
  o.frontend.tracker.num_levels = 4;
  o.frontend.initializer.num_levels = 3;
  o.frontend.initializer.num_points = 800;
  o.frontend.selector.target_points = 800;
  return o;
}

// The built-in flight (hover, take-off, figure-eight; seed 3), duration_s long, rendered
// with `threads` into dir/name; returns its mav0 path.
inline std::string RenderTestFlight(TempDir& dir, const std::string& name, double duration_s, int threads) {
  synth::SequenceOptions so;
  so.duration_s = duration_s;
  so.camera.downscale = 3;
  so.num_threads = threads;
  so.seed = 3;
  return synth::GenerateSequence(so, dir.Path(name)).mav0_path;
}

// The posed frames against mav0's ground truth, aligned by `align`.
inline EvaluationResult EvaluateFrames(const std::string& mav0, const std::vector<FrameRecord>& frames,
                                       AlignMode align) {
  const Trajectory gt = ReadTrajectory(mav0 + "/state_groundtruth_estimate0/data.csv");
  Trajectory est;
  for (const FrameRecord& f : frames) {
    if (!f.has_pose) continue;
    TrajectoryState s;
    s.t_ns = f.t_ns;
    s.T_w_b = f.T_w_b;
    est.states.push_back(s);
  }
  EvaluationOptions eo;
  eo.align = align;
  return EvaluateTrajectory(gt, est, eo);
}

}  // namespace dvio::testing
