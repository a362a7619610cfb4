// Map accuracy of a `dvio run --mode vo` on an EuRoC-replay sequence (`dvio synth`): the
// final depth of every map.ply point in its host keyframe against the renderer's true depth
// (issue 13, "the map: median and 90th percentile of |estimated - true| depth").
//
//   map_depth_bench RUN_DIR DATASET_MAV0 [room|hall|field] [--per-host] [--points-csv FILE]
//
// The scene is rebuilt as `dvio synth` built it: from the options the render wrote next to
// its data (DATASET_MAV0/synth_options.yaml: scene kind, layout seed, clutter, textures), or,
// for a render without that file, from the default scene options (kind from the argument;
// default: hall when the run's dataset path names MH_, else room). Clutter is kept clear of
// the camera path taken from the dataset's ground truth at every 4th IMU-rate row, as synth
// does with its own spline. An explicit kind argument overrides the file's.
// The run's final keyframe poses (keyframes.txt, camera frame through T_b_c) are Sim(3)-
// aligned to the ground truth; each point's host-frame position X_c (map.ply x y z and the
// host's final pose) gives its bearing; a ray from the host's TRUE camera pose along it hits
// the scene at the true depth z_true; the error is |s * X_c.z - z_true| with the alignment's
// scale s. Needs map.ply with host_keyframe (keyframes.txt row index). Prints one summary line;
// --per-host adds one line per host keyframe (its time, points, the median and 10th / 90th
// percentiles of the signed ratio s * z_est / z_true, the fractions above 1.5 and below
// 1 / 1.5): where in a run the map went wrong. --points-csv writes every evaluated point
// (host, normalized image coordinates x/z and y/z in the host camera, s * z_est, z_true [m]).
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
#include "dvio/synth/sequence.h"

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
  std::vector<std::string> args;
  bool per_host = false;
  std::string points_csv;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--per-host") {
      per_host = true;
    } else if (std::string(argv[i]) == "--points-csv") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "map_depth_bench: --points-csv needs a file name\n");
        return 2;
      }
      points_csv = argv[++i];
    } else {
      args.emplace_back(argv[i]);
    }
  }
  if (args.size() < 2 || args.size() > 3) {
    std::fprintf(stderr, "usage: %s RUN_DIR DATASET_MAV0 [room|hall|field] [--per-host] [--points-csv FILE]\n",
                 argv[0]);
    return 2;
  }
  const std::string run = args[0], mav0 = args[1];
  synth::SequenceOptions sequence;
  const std::string synth_yaml = mav0 + "/synth_options.yaml";
  if (std::ifstream(synth_yaml).good()) synth::LoadSequenceOptions(synth_yaml, &sequence);
  synth::SceneOptions scene_options = sequence.scene;
  if (args.size() > 2) {
    scene_options.kind = synth::ParseSceneKind(args[2]);
  } else if (!sequence.scene_given) {
    scene_options.kind = mav0.find("MH_") != std::string::npos ? synth::SceneKind::kHall : synth::SceneKind::kRoom;
  }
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
  std::vector<std::vector<double>> ratio_per_host(kfs.states.size());
  std::ofstream csv;
  if (!points_csv.empty()) {
    csv.open(points_csv);
    if (!csv) throw std::runtime_error(points_csv + ": cannot write");
    csv << "host,x_over_z,y_over_z,z_est_m,z_true_m\n";
  }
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
    ratio_per_host[p.host].push_back(align.scale * X_c.z() / z_true);
    if (csv.is_open()) {
      csv << p.host << ',' << X_c.x() / X_c.z() << ',' << X_c.y() / X_c.z() << ',' << align.scale * X_c.z() << ','
          << z_true << '\n';
    }
  }
  if (per_host) {
    const int64_t t0 = kfs.states.empty() ? 0 : kfs.states.front().t_ns;
    for (size_t h = 0; h < kfs.states.size(); ++h) {
      const std::vector<double>& r = ratio_per_host[h];
      if (r.empty()) continue;
      const auto far = std::count_if(r.begin(), r.end(), [](double x) { return x > 1.5; });
      const auto near = std::count_if(r.begin(), r.end(), [](double x) { return x < 1.0 / 1.5; });
      std::printf("host %zu t_s %.3f points %zu ratio_median %.4f ratio_p10 %.4f ratio_p90 %.4f far %.3f near %.3f\n",
                  h, 1e-9 * static_cast<double>(kfs.states[h].t_ns - t0), r.size(), Percentile(r, 0.5),
                  Percentile(r, 0.1), Percentile(r, 0.9), static_cast<double>(far) / static_cast<double>(r.size()),
                  static_cast<double>(near) / static_cast<double>(r.size()));
    }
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
