// `dvio view RUN_DIR [--gt GT] --out PAGE.html`: a self-contained static 3-D page of a run
// (opens from file:// offline; nothing is fetched when it is viewed):
//   * the estimated trajectory, each pose colored by its ATE error against the ground truth
//     (blue = small, red = the largest; gray where no ground truth associates),
//   * the ground truth (white), keyframe camera frustums, the semi-dense map from map.ply
//     (intensity-colored), all in the ground-truth frame when aligned,
//   * a time slider (trajectory and frustums up to t, a marker at t), orbit controls
//     (drag: rotate, right-drag: pan, wheel: zoom).
// Alignment as `dvio bench`: from the run's mode in summary.yaml (vo: Sim(3), vio: SE(3))
// unless --align. Ground truth: --gt, else the dataset the run's summary.yaml names
// (mav0/state_groundtruth_estimate0, gt0 or mocap0), else none (no colors, no alignment).
//
// three.js: Debian's libjs-three (r111, scripts/install_deps.sh) is inlined into the page:
// /usr/share/javascript/three/three.min.js and examples/js/controls/OrbitControls.js, or
// the folder in $DVIO_THREE_DIR / --three-dir holding those two files (same layout).
// The page sets document.title to "dvio view: ready" after its first frame (or
// "dvio view: error: ..." on any script error) and writes, into <pre id="probe">, the
// screen positions and colors of the lowest- and highest-error poses: the page test
// (tests/harness/view_page_test.cc) checks a headless-Chromium screenshot against them.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "dvio/benchmarks/harness/bench.h"
#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/rig_calibration.h"
#include "dvio/io/text_parsing.h"

namespace dvio::app {
namespace {

namespace fs = std::filesystem;

struct ViewArgs {
  std::string run_dir, gt, out, align = "auto", three_dir, title;
  int max_map_points = 200000;
};

struct PlyCloud {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> grey;  // 0-255 per point (128 when the file has no color)
};

// ASCII PLY as RunOutputs::WriteMap writes it (x y z [red green blue]); ParseError naming
// file:line on anything else.
PlyCloud ReadAsciiPly(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ParseError(path, 0, "cannot open");
  std::string line;
  int line_no = 0;
  size_t count = 0;
  std::vector<std::string> properties;
  bool ascii = false, in_vertex = false;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream words(line);
    std::string w;
    words >> w;
    if (line_no == 1 && w != "ply") throw ParseError(path, 1, "not a PLY file");
    if (w == "format") {
      std::string f;
      words >> f;
      ascii = f == "ascii";
      if (!ascii) throw ParseError(path, line_no, "only ASCII PLY is supported (format " + f + ")");
    } else if (w == "element") {
      std::string name;
      words >> name;
      in_vertex = name == "vertex";
      if (in_vertex) words >> count;
    } else if (w == "property" && in_vertex) {
      std::string type, name;
      words >> type >> name;
      properties.push_back(name);
    } else if (w == "end_header") {
      break;
    }
  }
  if (!ascii) throw ParseError(path, line_no, "no 'format ascii' header line");
  const auto index = [&](const char* name) {
    const auto it = std::find(properties.begin(), properties.end(), name);
    return it == properties.end() ? -1 : static_cast<int>(it - properties.begin());
  };
  const int ix = index("x"), iy = index("y"), iz = index("z"), ir = index("red");
  if (ix < 0 || iy < 0 || iz < 0) throw ParseError(path, line_no, "vertex needs x, y, z properties");
  PlyCloud cloud;
  for (size_t k = 0; k < count; ++k) {
    if (!std::getline(in, line)) throw ParseError(path, line_no, "ends after " + std::to_string(k) + " of " +
                                                                     std::to_string(count) + " vertices");
    ++line_no;
    const auto f = SplitFields(line, Delimiter::kWhitespace);
    if (f.size() != properties.size()) throw ParseError(path, line_no, "wrong number of values");
    double v[4] = {0, 0, 0, 128};
    const int cols[4] = {ix, iy, iz, ir};
    for (int c = 0; c < 4; ++c) {
      if (cols[c] < 0) continue;
      if (!ParseDouble(f[cols[c]], &v[c]) || !std::isfinite(v[c])) {
        throw ParseError(path, line_no, "'" + std::string(f[cols[c]]) + "' is not a finite number");
      }
    }
    cloud.points.emplace_back(v[0], v[1], v[2]);
    cloud.grey.push_back(std::clamp(static_cast<int>(v[3]), 0, 255));
  }
  return cloud;
}

// Blue -> cyan -> green -> yellow -> red for u in [0, 1].
Eigen::Vector3d ErrorColor(double u) {
  u = std::clamp(u, 0.0, 1.0);
  static const double stops[5][3] = {{0.13, 0.25, 0.95}, {0.0, 0.8, 0.9}, {0.1, 0.85, 0.2}, {0.98, 0.85, 0.05},
                                     {0.95, 0.1, 0.1}};
  const double x = u * 4.0;
  const int i = std::min(3, static_cast<int>(x));
  const double t = x - i;
  Eigen::Vector3d c;
  for (int k = 0; k < 3; ++k) c[k] = (1 - t) * stops[i][k] + t * stops[i + 1][k];
  return c;
}

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.5g", v);
  return b;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '<') {
      out += "\\u003c";  // never close the <script> element
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof(b), "\\u%04x", c);
      out += b;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("view: cannot read " + path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string ThreeDir(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* env = std::getenv("DVIO_THREE_DIR"); env != nullptr && *env != '\0') return env;
  return "/usr/share/javascript/three";
}

constexpr const char* kPageScript = R"JS(
(function () {
  'use strict';
  function fail(message) {
    document.title = 'dvio view: error: ' + message;
    var e = document.getElementById('error');
    e.textContent = 'error: ' + message;
    e.style.display = 'block';
  }
  window.addEventListener('error', function (ev) { fail(ev.message); });
  var D = window.DVIO_DATA;
  var W = window.innerWidth, H = window.innerHeight;
  var renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  } catch (err) {
    fail('WebGL is not available (' + err.message + ')');
    return;
  }
  renderer.setPixelRatio(1);
  renderer.setSize(W, H);
  renderer.setClearColor(0x202228);
  document.getElementById('view').appendChild(renderer.domElement);
  var scene = new THREE.Scene();
  // Fit the view to the trajectory: look down from above the centre (world z up).
  var lo = D.bbox_min, hi = D.bbox_max;
  var centre = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  var extent = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.1);
  var camera = new THREE.PerspectiveCamera(45, W / H, extent * 0.01, extent * 100);
  camera.up.set(0, 0, 1);
  camera.position.set(centre.x, centre.y - 0.35 * extent, centre.z + 1.6 * extent);
  var controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.copy(centre);
  controls.update();

  function lineFrom(points, colors, material) {
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
    if (colors) g.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
    return new THREE.Line(g, material);
  }
  function pointsFrom(points, colors, size) {
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
    return new THREE.Points(g, new THREE.PointsMaterial({ size: size, sizeAttenuation: false, vertexColors: true }));
  }
  if (D.map.length > 0) scene.add(pointsFrom(D.map, D.map_colors, 1.5));
  if (D.gt.length > 0) scene.add(lineFrom(D.gt, null, new THREE.LineBasicMaterial({ color: 0xffffff })));
  var est = pointsFrom(D.est, D.est_colors, 5);
  var estLine = lineFrom(D.est, D.est_colors, new THREE.LineBasicMaterial({ vertexColors: true }));
  scene.add(estLine);
  scene.add(est);
  // Keyframe frustums: apex at the camera centre, a rectangle 0.6 * depth wide in front.
  var frustums = [];
  var depth = D.frustum_depth;
  D.keyframes.forEach(function (k) {
    var m = new THREE.Matrix4();
    var q = new THREE.Quaternion(k.q[0], k.q[1], k.q[2], k.q[3]);
    m.compose(new THREE.Vector3(k.p[0], k.p[1], k.p[2]), q, new THREE.Vector3(1, 1, 1));
    var w = 0.4 * depth, h = 0.3 * depth;
    var c = [[-w, -h, depth], [w, -h, depth], [w, h, depth], [-w, h, depth]];
    var v = [];
    for (var i = 0; i < 4; ++i) {
      v.push(0, 0, 0, c[i][0], c[i][1], c[i][2]);
      v.push(c[i][0], c[i][1], c[i][2], c[(i + 1) % 4][0], c[(i + 1) % 4][1], c[(i + 1) % 4][2]);
    }
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
    var s = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0xff9f1c }));
    s.applyMatrix(m);
    s.userData.t = k.t;
    frustums.push(s);
    scene.add(s);
  });
  var marker = new THREE.Mesh(new THREE.SphereBufferGeometry(extent * 0.012, 12, 8),
                              new THREE.MeshBasicMaterial({ color: 0xffffff }));
  scene.add(marker);

  var n = D.est_t.length;
  var slider = document.getElementById('slider'), label = document.getElementById('time');
  slider.max = Math.max(0, n - 1);
  slider.value = slider.max;
  function setTime(i) {
    i = Math.min(Math.max(0, i), n - 1);
    est.geometry.setDrawRange(0, i + 1);
    estLine.geometry.setDrawRange(0, i + 1);
    frustums.forEach(function (f) { f.visible = f.userData.t <= D.est_t[i] + 1e-9; });
    if (n > 0) marker.position.set(D.est[3 * i], D.est[3 * i + 1], D.est[3 * i + 2]);
    label.textContent = n > 0 ? D.est_t[i].toFixed(2) + ' s' +
        (D.est_err[i] >= 0 ? ', error ' + (100 * D.est_err[i]).toFixed(2) + ' cm' : '') : '';
  }
  slider.addEventListener('input', function () { setTime(parseInt(slider.value, 10)); render(); });
  setTime(n - 1);

  function render() { renderer.render(scene, camera); }
  controls.addEventListener('change', render);
  render();
  // Probe for the page test: screen pixels and colors of the lowest/highest error poses.
  var probes = [];
  [D.probe_low, D.probe_high].forEach(function (i) {
    if (i < 0) return;
    var p = new THREE.Vector3(D.est[3 * i], D.est[3 * i + 1], D.est[3 * i + 2]).project(camera);
    probes.push({ index: i, x: Math.round((p.x + 1) / 2 * W), y: Math.round((1 - p.y) / 2 * H),
                  rgb: [D.est_colors[3 * i], D.est_colors[3 * i + 1], D.est_colors[3 * i + 2]].map(function (c) {
                    return Math.round(255 * c); }) });
  });
  document.getElementById('probe').textContent = JSON.stringify(probes);
  if (document.title.indexOf('error') < 0) document.title = 'dvio view: ready';
})();
)JS";

void RunView(const ViewArgs& a) {
  const fs::path run(a.run_dir);
  const std::string traj_path = (run / "trajectory.txt").string();
  if (!fs::exists(traj_path)) throw std::runtime_error("view: " + traj_path + " not found (is this a run folder?)");
  Trajectory est;
  {
    std::ifstream probe(traj_path);
    std::string line;
    bool any = false;
    while (std::getline(probe, line)) any |= !line.empty() && line[0] != '#';
    if (!any) throw std::runtime_error("view: " + traj_path + " has no pose (the run never initialized?)");
  }
  est = ReadTrajectory(traj_path);
  Trajectory keyframes;
  if (fs::exists(run / "keyframes.txt") && fs::file_size(run / "keyframes.txt") > 0) {
    try {
      keyframes = ReadTrajectory((run / "keyframes.txt").string());
    } catch (const ParseError& e) {
      if (e.line() != 0) throw;  // an empty keyframe file is no error
    }
  }
  PlyCloud map;
  if (fs::exists(run / "map.ply")) map = ReadAsciiPly((run / "map.ply").string());

  // Ground truth, mode and camera extrinsics from the run's summary.
  std::string dataset, mode = RunModeFromSummary(run.string());
  if (fs::exists(run / "summary.yaml")) {
    try {
      const YAML::Node s = YAML::LoadFile((run / "summary.yaml").string());
      if (s["dataset"]) dataset = s["dataset"].as<std::string>();
    } catch (const YAML::Exception&) {
    }
  }
  std::string gt_path = a.gt;
  if (gt_path.empty() && !dataset.empty()) gt_path = FindGroundTruth(dataset, "");
  SE3 T_b_c;  // frustums at the camera; identity if the calibration is unknown
  if (!dataset.empty()) {
    try {
      T_b_c = LoadRigFromEuroc(dataset).Camera("cam0").T_b_c;
    } catch (const std::exception&) {
    }
  }
  EvaluationOptions eval;
  eval.align = a.align == "auto" ? AlignForMode(mode, AlignMode::kSe3) : ParseAlignMode(a.align);
  Alignment alignment;
  std::vector<double> err(est.states.size(), -1.0);
  Trajectory gt;
  std::string stats = "no ground truth: trajectory uncolored";
  if (!gt_path.empty()) {
    gt = ReadTrajectory(gt_path);
    const EvaluationResult r = EvaluateTrajectory(gt, est, eval);
    alignment = r.alignment;
    std::vector<int64_t> est_t;
    for (const auto& s : est.states) est_t.push_back(s.t_ns);
    std::vector<int64_t> gt_t;
    for (const auto& s : gt.states) gt_t.push_back(s.t_ns);
    const Association assoc = AssociateByTime(gt_t, est_t, eval.max_dt_ns);
    for (size_t k = 0; k < assoc.est_index.size(); ++k) {
      const Eigen::Vector3d p = alignment.Apply(est.states[assoc.est_index[k]].T_w_b.translation());
      err[assoc.est_index[k]] = (p - gt.states[assoc.gt_index[k]].T_w_b.translation()).norm();
    }
    stats = "ATE rmse " + Num(r.ate_m.rmse) + " m (" + AlignModeName(eval.align) + ", " + std::to_string(r.num_pairs) +
            " poses), max " + Num(r.ate_m.max) + " m, gt path " + Num(r.gt_path_length_m) + " m";
  }
  double max_err = 0;
  for (double e : err) max_err = std::max(max_err, e);

  std::ostringstream js;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  auto grow = [&](const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  js << "window.DVIO_DATA = {";
  js << "\"est\":[";
  int probe_low = -1, probe_high = -1;
  for (size_t i = 0; i < est.states.size(); ++i) {
    const Eigen::Vector3d p = alignment.Apply(est.states[i].T_w_b.translation());
    grow(p);
    js << (i ? "," : "") << Num(p.x()) << "," << Num(p.y()) << "," << Num(p.z());
    if (err[i] >= 0) {
      if (probe_low < 0 || err[i] < err[probe_low]) probe_low = static_cast<int>(i);
      if (probe_high < 0 || err[i] > err[probe_high]) probe_high = static_cast<int>(i);
    }
  }
  js << "],\"est_colors\":[";
  for (size_t i = 0; i < est.states.size(); ++i) {
    const Eigen::Vector3d c = err[i] < 0 ? Eigen::Vector3d(0.6, 0.6, 0.6) : ErrorColor(err[i] / std::max(max_err, 1e-12));
    js << (i ? "," : "") << Num(c.x()) << "," << Num(c.y()) << "," << Num(c.z());
  }
  // Times in seconds from the first pose (absolute ns do not survive 5 significant digits).
  const int64_t t0 = est.states.empty() ? 0 : est.states.front().t_ns;
  js << "],\"est_t\":[";
  for (size_t i = 0; i < est.states.size(); ++i) js << (i ? "," : "") << Num((est.states[i].t_ns - t0) * 1e-9);
  js << "],\"est_err\":[";
  for (size_t i = 0; i < est.states.size(); ++i) js << (i ? "," : "") << Num(err[i]);
  js << "],\"gt\":[";
  for (size_t i = 0; i < gt.states.size(); ++i) {
    const Eigen::Vector3d p = gt.states[i].T_w_b.translation();
    js << (i ? "," : "") << Num(p.x()) << "," << Num(p.y()) << "," << Num(p.z());
  }
  js << "],\"keyframes\":[";
  for (size_t i = 0; i < keyframes.states.size(); ++i) {
    const SE3 T_w_c = alignment.Apply(keyframes.states[i].T_w_b) * T_b_c;
    const Eigen::Quaterniond q(T_w_c.rotation().matrix());
    const Eigen::Vector3d p = T_w_c.translation();
    js << (i ? "," : "") << "{\"t\":" << Num((keyframes.states[i].t_ns - t0) * 1e-9) << ",\"p\":[" << Num(p.x()) << ","
       << Num(p.y()) << "," << Num(p.z()) << "],\"q\":[" << Num(q.x()) << "," << Num(q.y()) << "," << Num(q.z()) << ","
       << Num(q.w()) << "]}";
  }
  js << "],\"map\":[";
  const size_t stride = std::max<size_t>(1, map.points.size() / std::max(1, a.max_map_points));
  bool first = true;
  for (size_t i = 0; i < map.points.size(); i += stride) {
    const Eigen::Vector3d p = alignment.Apply(map.points[i]);
    js << (first ? "" : ",") << Num(p.x()) << "," << Num(p.y()) << "," << Num(p.z());
    first = false;
  }
  js << "],\"map_colors\":[";
  first = true;
  for (size_t i = 0; i < map.points.size(); i += stride) {
    const double g = map.grey[i] / 255.0;
    js << (first ? "" : ",") << Num(g) << "," << Num(g) << "," << Num(g);
    first = false;
  }
  if (est.states.empty()) lo = hi = Eigen::Vector3d::Zero();
  const double extent = std::max({hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z(), 0.1});
  js << "],\"bbox_min\":[" << Num(lo.x()) << "," << Num(lo.y()) << "," << Num(lo.z()) << "],\"bbox_max\":["
     << Num(hi.x()) << "," << Num(hi.y()) << "," << Num(hi.z()) << "],\"frustum_depth\":" << Num(0.04 * extent)
     << ",\"probe_low\":" << probe_low << ",\"probe_high\":" << probe_high << "};\n";

  const std::string three_dir = ThreeDir(a.three_dir);
  const std::string three = ReadWholeFile(three_dir + "/three.min.js");
  const std::string orbit = ReadWholeFile(three_dir + "/examples/js/controls/OrbitControls.js");
  const std::string title = a.title.empty() ? fs::absolute(run).lexically_normal().string() : a.title;
  std::ofstream out(a.out, std::ios::binary);
  if (!out) throw std::runtime_error("view: cannot write " + a.out);
  out << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>dvio view: loading</title>\n"
      << "<!-- written by dvio view; three.js r111 (MIT license, Debian libjs-three) is inlined below -->\n"
      << "<style>html,body{margin:0;height:100%;overflow:hidden;background:#202228;color:#ddd;"
         "font:13px sans-serif}#view{position:absolute;inset:0}#panel{position:absolute;left:10px;top:8px;"
         "background:rgba(0,0,0,.55);padding:6px 10px;border-radius:4px;max-width:60%}#bar{position:absolute;"
         "left:10px;right:10px;bottom:10px;display:flex;gap:10px;align-items:center;background:rgba(0,0,0,.55);"
         "padding:6px 10px;border-radius:4px}#slider{flex:1}#legend{width:160px;height:10px;background:linear-"
         "gradient(90deg,#2140f2,#00ccE6,#1ad933,#fad90d,#f21a1a)}#error{display:none;color:#f66}"
         "#probe{display:none}</style></head><body>\n"
      << "<div id=\"view\"></div><div id=\"panel\"><b>" << JsonString(title).substr(1, JsonString(title).size() - 2)
      << "</b><br>" << stats << "<br>estimate colored by error: 0 <span id=\"legend\" style=\"display:inline-block\">"
      << "</span> " << Num(max_err) << " m; white: ground truth; orange: keyframes; gray: map (" << map.points.size()
      << " points)<div id=\"error\"></div></div>\n"
      << "<div id=\"bar\"><span>time</span><input id=\"slider\" type=\"range\" min=\"0\" step=\"1\"><span "
         "id=\"time\"></span></div><pre id=\"probe\"></pre>\n"
      << "<script>\n" << three << "\n</script>\n<script>\n" << orbit << "\n</script>\n<script>\n"
      << js.str() << kPageScript << "</script>\n</body></html>\n";
  out.close();
  if (!out) throw std::runtime_error("view: write failed: " + a.out);
  std::printf("view: %zu poses, %zu keyframes, %zu map points, %s\n", est.states.size(), keyframes.states.size(),
              map.points.size(), stats.c_str());
  std::printf("page_bytes: %llu\nwrote: %s\n", static_cast<unsigned long long>(fs::file_size(a.out)), a.out.c_str());
}

}  // namespace

void RegisterViewCommand(CLI::App& app) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand(
      "view",
      "Write a self-contained 3-D page of a run (trajectory colored by error, ground truth, keyframe frustums, "
      "map, time slider; opens offline from file://)");
  cmd->add_option("run_dir", args->run_dir, "run folder (trajectory.txt, keyframes.txt, map.ply, summary.yaml)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--gt", args->gt, "ground truth (default: the run's dataset ground truth)")->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "page to write (.html)")->required();
  cmd->add_option("--align", args->align, "auto (from the run's mode), se3, sim3, posyaw, none")
      ->check(CLI::IsMember({"auto", "se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  cmd->add_option("--three-dir", args->three_dir,
                  "folder with three.min.js and examples/js/controls/OrbitControls.js (default $DVIO_THREE_DIR, "
                  "else Debian libjs-three's /usr/share/javascript/three)");
  cmd->add_option("--max-map-points", args->max_map_points, "subsample the map to about this many points")
      ->capture_default_str();
  cmd->add_option("--title", args->title, "page heading (default: the run folder)");
  cmd->callback([args] { RunView(*args); });
}

}  // namespace dvio::app
