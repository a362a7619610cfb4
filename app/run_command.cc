// `dvio run --dataset DIR/mav0 --mode vo --out DIR`: runs the monocular direct VO frontend
// (frontend/visual_odometry.h; PAPER.md eq. 12-13, 16-17) over an EuRoC ASL sequence and
// writes the run outputs (issue 4's contract):
// (benchmarks/harness/run_outputs.h), world = the first frame's body frame:
//   trajectory.txt, keyframes.txt, map.ply, timing.csv (preprocess_ms, frontend_ms),
//   summary.yaml (counts, losses, initialized or why not), plus
//   frames.csv      per frame: state (initializing/initialized/tracked/lost), keyframe,
//                   tracking rmse, residuals, inlier fraction, rotation-compensated flow
//   log.txt         initialization, loss and re-initialization events
//   options.yaml    the frontend options, loadable with --config
// Only --mode vo exists in this build (the IMU-coupled mode comes with the backend coupling).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "dvio/benchmarks/harness/run_outputs.h"
#include "dvio/frontend/camera_from_calibration.h"
#include "dvio/frontend/image_preprocessor.h"
#include "dvio/frontend/visual_odometry.h"
#include "dvio/frontend/vo_options_yaml.h"
#include "dvio/graph/conventions.h"
#include "dvio/io/euroc_dataset.h"
#include "dvio/io/ground_truth.h"

namespace dvio::app {
namespace {

struct RunArgs {
  std::string dataset;
  std::string mode = "vo";
  std::string out;
  std::string config;
  double start_s = 0.0;
  double duration_s = 0.0;
  int width = 640;
  int height = 480;
  std::string pcalib;
  std::string vignette;
  bool no_progress = false;
  bool no_auto_vignette = false;
};

void Progress(size_t done, size_t total, bool enabled) {
  if (!enabled || total == 0) return;
  const int width = 40;
  const int filled = static_cast<int>(width * done / total);
  std::fprintf(stderr, "\r[%s%s] %zu/%zu frames", std::string(filled, '=').c_str(),
               std::string(width - filled, ' ').c_str(), done, total);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

void Run(const RunArgs& a, const std::string& command_line) {
  if (a.mode != "vo") {
    throw std::invalid_argument("--mode '" + a.mode + "': only 'vo' (monocular visual odometry) exists in this build");
  }
  VisualOdometryOptions options;
  if (!a.config.empty()) options = LoadVisualOdometryOptions(a.config);

  EurocOptions euroc;
  euroc.require_images = true;
  const EurocDataset dataset(a.dataset, euroc);
  if (!dataset.rig()) throw std::runtime_error(dataset.mav0() + ": no cam0/sensor.yaml calibration");
  const CameraCalibration& calib = dataset.rig()->Camera("cam0");
  const std::unique_ptr<CameraModel> source = MakeCameraModel(calib);
  // Vignette: --vignette, else the sequence's own cam0/vignette.png when present (TUM-mono
  // convention; EuRoC-replay writes one, real EuRoC has none), unless --no-auto-vignette.
  std::string vignette = a.vignette;
  const std::string auto_vignette = dataset.mav0() + "/cam0/vignette.png";
  if (vignette.empty() && !a.no_auto_vignette && std::filesystem::exists(auto_vignette)) vignette = auto_vignette;
  PhotometricCalibration photometric;
  if (!a.pcalib.empty() || !vignette.empty()) photometric = PhotometricCalibration::Load(a.pcalib, vignette);
  const ImagePreprocessor preprocessor(*source, a.width, a.height, photometric);
  const PinholeCamera& camera = preprocessor.target();

  const std::vector<ImageEntry>& images = dataset.Images("cam0");
  if (images.empty()) throw std::runtime_error(dataset.mav0() + "/cam0/data.csv: no images");
  const int64_t t_first = images.front().t_ns;
  const int64_t t_begin = t_first + SecondsToNs(a.start_s);
  const int64_t t_end = a.duration_s > 0 ? t_begin + SecondsToNs(a.duration_s) : INT64_MAX;
  std::vector<size_t> selected;
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].t_ns >= t_begin && images[i].t_ns <= t_end) selected.push_back(i);
  }
  if (selected.empty()) throw std::invalid_argument("--start/--duration select no image of " + dataset.mav0());

  RunInfo info;
  info.command = command_line;
  info.version = Version();
  info.git_revision = GitRevision();
  info.dataset = dataset.mav0();
  info.options["run"]["mode"] = a.mode;
  info.options["run"]["start_s"] = a.start_s;
  info.options["run"]["duration_s"] = a.duration_s;
  info.options["run"]["pinhole_size"] = std::vector<int>{a.width, a.height};
  info.options["run"]["pcalib"] = a.pcalib;
  info.options["run"]["vignette"] = vignette;
  info.options["frontend"] = VisualOdometryOptionsToYaml(options);
  RunOutputs outputs(a.out, info);
  std::ofstream frames_csv(outputs.Path("frames.csv")), log(outputs.Path("log.txt"));
  if (!frames_csv || !log) throw std::runtime_error(a.out + ": cannot write frames.csv / log.txt");
  frames_csv << "t_ns,state,keyframe,rmse,residuals,inlier_fraction,flow_translation_px,active_points,"
                "immature_points,reference_points\n";
  {
    std::ofstream opt(outputs.Path("options.yaml"));
    opt << VisualOdometryOptionsToYaml(options) << "\n";
  }
  if (!vignette.empty()) std::printf("run: vignette %s\n", vignette.c_str());
  std::printf("run: %s, %zu frames (%.1f s), camera %s -> pinhole %dx%d f=%.2f\n", dataset.mav0().c_str(),
              selected.size(), 1e-9 * static_cast<double>(images[selected.back()].t_ns - images[selected.front()].t_ns),
              source->Name().c_str(), camera.width(), camera.height(), camera.fx());
  std::fflush(stdout);

  VisualOdometry vo(camera, options);
  // World = the first body frame: T_w_b = T_b_c T_c0_c T_c_b.
  const SE3 T_b_c = calib.T_b_c, T_c_b = T_b_c.inverse();
  std::vector<double> ms_pre(selected.size()), ms_track(selected.size());
  size_t written = 0;
  int frames_with_pose = 0;
  std::string last_state;
  auto flush_settled = [&](size_t upto) {
    const std::vector<FrameOutput>& frames = vo.frames();
    for (; written < upto; ++written) {
      const FrameOutput& f = frames[written];
      if (f.has_pose) {
        outputs.WriteFrame(f.t_ns, T_b_c * f.T_w_c * T_c_b);
        if (f.is_keyframe) outputs.WriteKeyframe(f.t_ns, T_b_c * f.T_w_c * T_c_b);
        ++frames_with_pose;
      }
      outputs.WriteTiming(f.t_ns, ms_pre[written] + ms_track[written],
                          {{"preprocess_ms", ms_pre[written]}, {"frontend_ms", ms_track[written]}});
      frames_csv << f.t_ns << "," << f.state << "," << (f.is_keyframe ? 1 : 0) << "," << f.tracking.rmse << ","
                 << f.tracking.num_residuals << "," << f.tracking.inlier_fraction << ","
                 << f.tracking.flow_translation << "," << f.num_active << "," << f.num_immature << ","
                 << f.num_reference << "\n";
    }
    frames_csv.flush();
  };
  for (size_t k = 0; k < selected.size(); ++k) {
    const ImageEntry& entry = images[selected[k]];
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat raw = dataset.LoadImage(selected[k]);
    const cv::Mat img = preprocessor.Process(raw);
    const auto t1 = std::chrono::steady_clock::now();
    const FrameOutput f = vo.AddFrame(entry.t_ns, img);
    const auto t2 = std::chrono::steady_clock::now();
    ms_pre[k] = std::chrono::duration<double, std::milli>(t1 - t0).count();
    ms_track[k] = std::chrono::duration<double, std::milli>(t2 - t1).count();
    const bool restarted = f.detail.rfind("restarted", 0) == 0;
    if (f.state == "lost" || f.state == "initialized" || restarted ||
        (f.state != last_state && f.state == "initializing")) {
      std::ostringstream line;
      line << "t_ns " << entry.t_ns << " (" << dataset.mav0() << "/cam0/data.csv:" << entry.csv_line << "): "
           << f.state << (f.detail.empty() ? "" : ": " + f.detail);
      log << line.str() << "\n";
      log.flush();
      if (f.state != "initializing") std::fprintf(stderr, "%s%s\n", a.no_progress ? "" : "\n", line.str().c_str());
    }
    last_state = f.state;
    flush_settled(vo.first_unsettled_frame());
    Progress(k + 1, selected.size(), !a.no_progress);
  }
  flush_settled(vo.frames().size());
  const std::vector<FrameOutput>& frames = vo.frames();
  std::string not_initialized;
  if (vo.num_initializations() == 0) {
    not_initialized = frames.empty() ? std::string("no frames") : frames.back().detail;
    if (not_initialized.find("parallax") != std::string::npos) {
      not_initialized = "the camera did not move enough for monocular initialization: " + not_initialized;
    }
    log << "never initialized: " << not_initialized << "\n";
  } else if (!frames.empty() && frames.back().state == "initializing") {
    log << "end of data while re-initializing: " << frames.back().detail << "\n";
  }
  const std::vector<MapPoint> map = vo.MapPoints();
  if (!map.empty()) {
    std::vector<Eigen::Vector3d> pts;
    std::vector<uint8_t> grey;
    for (const MapPoint& p : map) {
      pts.push_back(T_b_c * p.p_w);
      grey.push_back(static_cast<uint8_t>(std::clamp(static_cast<int>(p.intensity), 0, 255)));
    }
    outputs.WriteMap(pts, grey);
  }
  double sum_track = 0;
  for (double m : ms_track) sum_track += m;
  outputs.SetCount("frames", static_cast<int64_t>(frames.size()));
  outputs.SetCount("frames_with_pose", frames_with_pose);
  outputs.SetCount("keyframes", vo.num_keyframes());
  outputs.SetCount("initializations", vo.num_initializations());
  outputs.SetCount("tracking_losses", vo.num_losses());
  outputs.SetCount("map_points", static_cast<int64_t>(map.size()));
  std::string losses;
  for (const FrameOutput& f : frames) {
    if (f.state == "lost") losses += (losses.empty() ? "" : "; ") + std::to_string(f.t_ns) + ": " + f.detail;
  }
  outputs.SetResult("losses", losses.empty() ? "none" : losses);
  outputs.SetResult("initialized", vo.num_initializations() > 0 ? "true" : "false");
  if (!not_initialized.empty()) outputs.SetResult("not_initialized_reason", not_initialized);
  outputs.SetResult("camera_source_model", source->Name());
  outputs.SetResult("ms_per_frame_frontend", std::to_string(sum_track / selected.size()));
  outputs.Finish("ok", vo.num_initializations() > 0 ? "" : "not initialized: " + not_initialized);
  std::printf("frames: %zu\nframes_with_pose: %d\nkeyframes: %d\ninitializations: %d\ntracking_losses: %d\n",
              frames.size(), frames_with_pose, vo.num_keyframes(), vo.num_initializations(), vo.num_losses());
  if (!not_initialized.empty()) std::printf("not initialized: %s\n", not_initialized.c_str());
  std::printf("ms_per_frame: %.2f\nwrote: %s\n", sum_track / selected.size(), a.out.c_str());
}

}  // namespace

void RegisterRunCommand(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run the direct frontend over an EuRoC ASL sequence and write the run outputs\n"
      "(trajectory.txt, keyframes.txt, map.ply, timing.csv, summary.yaml, log.txt) to --out.");
  cmd->add_option("--dataset", args->dataset, "EuRoC sequence folder or its mav0 folder")->required();
  cmd->add_option("--mode", args->mode, "vo: monocular direct visual odometry (the only mode so far)");
  cmd->add_option("--out", args->out, "output folder (created)")->required();
  cmd->add_option("--config", args->config, "YAML with frontend options (sections vo, selector, tracker, "
                                            "immature, initializer, keyframes); options.yaml in --out lists all")
      ->check(CLI::ExistingFile);
  cmd->add_option("--start", args->start_s, "skip this many seconds from the first image [s]");
  cmd->add_option("--duration", args->duration_s, "process this many seconds (0: to the end) [s]");
  cmd->add_option("--width", args->width, "undistorted pinhole width [px]");
  cmd->add_option("--height", args->height, "undistorted pinhole height [px]");
  cmd->add_option("--pcalib", args->pcalib, "DSO pcalib.txt inverse response (default: identity)");
  cmd->add_option("--vignette", args->vignette, "vignette PNG (default: cam0/vignette.png if present, else none)");
  cmd->add_flag("--no-progress", args->no_progress, "no progress bar on stderr");
  cmd->add_flag("--no-auto-vignette", args->no_auto_vignette,
                "do not use DIR/mav0/cam0/vignette.png when --vignette is not given");
  cmd->callback([args]() {
    std::string line = "dvio run";
    line += " --dataset " + args->dataset + " --mode " + args->mode + " --out " + args->out;
    if (!args->config.empty()) line += " --config " + args->config;
    if (args->start_s != 0.0) line += " --start " + std::to_string(args->start_s);
    if (args->duration_s != 0.0) line += " --duration " + std::to_string(args->duration_s);
    Run(*args, line);
  });
}

}  // namespace dvio::app
