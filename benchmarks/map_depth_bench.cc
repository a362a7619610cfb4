// Map accuracy of a `dvio run --mode vo` on an EuRoC-replay sequence (`dvio synth`): the
// final depth of every map.ply point in its host keyframe against the renderer's true depth
// (issue 13, "the map: median and 90th percentile of |estimated - true| depth").
//
//   map_depth_bench RUN_DIR DATASET_MAV0 [room|hall]
//
// The scene is rebuilt as `dvio synth` builds it with its default scene options (kind from
// the argument; default: hall when the run's dataset path names MH_, else room; clutter kept
// clear of the camera path taken from the dataset's ground truth at every 4th IMU-rate row).
// The run's final keyframe poses (keyframes.txt, camera frame through T_b_c) are Sim(3)-
// aligned to the ground truth; each point's host-frame position X_c (map.ply x y z and the
// host's final pose) gives its bearing; a ray from the host's TRUE camera pose along it hits
// the scene at the true depth z_true; the error is |s * X_c.z - z_true| with the alignment's
// scale s. Needs map.ply with host_keyframe (keyframes.txt row index). Prints one summary line.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dvio/benchmarks/harness/alignment.h"
#include "dvio/io/ground_truth.h"
#include "dvio/synth/renderer.h"
#include "dvio/synth/scene.h"

namespace dvio {
namespace {

struct PlyPoint {
  Eigen::Vector3d p;
  int host = -1;
};

std::vector<PlyPoint> ReadMap(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  std::vector<std::string> props;
  size_t count = 0;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream w(line);
    std::string a, b, c;
    w >> a >> b >> c;
    if (a == "element" && b == "vertex") count = std::stoul(c);
    if (a == "property") props.push_back(c);
  }
  const auto it = std::find(props.begin(), props.end(), "host_keyframe");
  if (it == props.end()) throw std::runtime_error(path + ": no host_keyframe property (run with a newer dvio)");
  const size_t host_col = static_cast<size_t>(it - props.begin());
  std::vector<PlyPoint> out;
  for (size_t k = 0; k < count && std::getline(in, line); ++k) {
    std::istringstream w(line);
    std::vector<double> v(props.size());
    for (double& x : v) w >> x;
    out.push_back({Eigen::Vector3d(v[0], v[1], v[2]), static_cast<int>(v[host_col])});
  }
  return out;
}

const TrajectoryState* Nearest(const Trajectory& t, int64_t t_ns, int64_t max_dt_ns) {
  const auto it = std::lower_bound(t.states.begin(), t.states.end(), t_ns,
                                   [](const TrajectoryState& s, int64_t x) { return s.t_ns < x; });
  const TrajectoryState* best = nullptr;
  if (it != t.states.end()) best = &*it;
  if (it != t.states.begin() && (!best || std::llabs(std::prev(it)->t_ns - t_ns) < std::llabs(best->t_ns - t_ns))) {
    best = &*std::prev(it);
  }
  return best && std::llabs(best->t_ns - t_ns) <= max_dt_ns ? best : nullptr;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

int Main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s RUN_DIR DATASET_MAV0 [room|hall]\n", argv[0]);
    return 2;
  }
  const std::string run = argv[1], mav0 = argv[2];
  synth::SceneOptions scene_options;
  scene_options.kind = argc > 3 ? synth::ParseSceneKind(argv[3])
                                : (mav0.find("MH_") != std::string::npos ? synth::SceneKind::kHall
                                                                          : synth::SceneKind::kRoom);
  const Trajectory gt = ReadTrajectory(mav0 + "/state_groundtruth_estimate0/data.csv");
  const SE3 T_b_c = EuRoCCam0ToBody();
  std::vector<Eigen::Vector3d> path;
  for (size_t k = 0; k < gt.states.size(); k += 4) path.push_back((gt.states[k].T_w_b * T_b_c).translation());
  const synth::Scene scene = synth::MakeScene(scene_options, path);

  const Trajectory kfs = ReadTrajectory(run + "/keyframes.txt");
  std::vector<Eigen::Vector3d> est, tru;
  std::vector<const TrajectoryState*> kf_gt;
  for (const TrajectoryState& k : kfs.states) {
    const TrajectoryState* g = Nearest(gt, k.t_ns, 10'000'000);
    kf_gt.push_back(g);
    if (!g) continue;
    est.push_back((k.T_w_b * T_b_c).translation());
    tru.push_back((g->T_w_b * T_b_c).translation());
  }
  const Alignment align = AlignPositions(est, tru, AlignMode::kSim3);
  const std::vector<PlyPoint> map = ReadMap(run + "/map.ply");
  const SE3 T_c_b = T_b_c.inverse();
  std::vector<double> err_mm, rel;
  size_t missed = 0;
  for (const PlyPoint& p : map) {
    if (p.host < 0 || p.host >= static_cast<int>(kfs.states.size()) || !kf_gt[p.host]) {
      ++missed;
      continue;
    }
    const Eigen::Vector3d X_c = T_c_b * (kfs.states[p.host].T_w_b.inverse() * p.p);
    if (X_c.z() <= 0.0) {
      ++missed;
      continue;
    }
    const SE3 T_w_c_true = kf_gt[p.host]->T_w_b * T_b_c;
    const Eigen::Vector3d d = T_w_c_true.rotation() * X_c.normalized();
    synth::SceneHit hit;
    if (!scene.Intersect(T_w_c_true.translation(), d, &hit)) {
      ++missed;
      continue;
    }
    const double z_true = hit.t * X_c.normalized().z();
    err_mm.push_back(1e3 * std::abs(align.scale * X_c.z() - z_true));
    rel.push_back(std::abs(align.scale * X_c.z() / z_true - 1.0));
  }
  std::printf("map_points %zu evaluated %zu missed %zu sim3_scale %.5f depth_err_median_mm %.2f depth_err_p90_mm %.2f "
              "rel_err_median %.4f rel_err_p90 %.4f\n",
              map.size(), err_mm.size(), missed, align.scale, Percentile(err_mm, 0.5), Percentile(err_mm, 0.9),
              Percentile(rel, 0.5), Percentile(rel, 0.9));
  return 0;
}

}  // namespace
}  // namespace dvio

int main(int argc, char** argv) {
  try {
    return dvio::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "map_depth_bench: %s\n", e.what());
    return 1;
  }
}
