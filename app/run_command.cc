// `dvio run --dataset DIR/mav0 --mode vo --out DIR`: parses the flags, opens the EuRoC
// source (vio/sensor_source.h), builds the System (vio/system.h) and runs it into the
// run-outputs folder (vio/run_folder_sink.h; issue 4's contract,
// benchmarks/harness/run_outputs.h):
//   trajectory.txt, keyframes.txt, map.ply, timing.csv (preprocess_ms, frontend_ms),
//   summary.yaml (counts, losses, initialized or why not), plus
//   frames.csv      per frame: state (initializing/initialized/tracked/lost), keyframe,
//                   tracking rmse, residuals, inlier fraction, rotation-compensated flow
//   segments.csv    where each trajectory segment starts (a re-initialization after a loss
//                   begins a new one: its own scale/frame; `dvio eval --per-segment`)
//   log.txt         initialization, loss and re-initialization events
//   options.yaml    the frontend options, loadable with --config
//   profile.md      per-stage time table (ms per frame, per keyframe, share); --profile
//                   also prints it
// --realtime: the mapping thread (vo.mapping_thread) and playback at the dataset's rate,
// images arriving while the system is busy dropped (counted in summary.yaml).
// The per-frame loop is vio/runner.h's RunSource; this file only parses flags.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "app/run_guard.h"
#include "dvio/frontend/vo_options_yaml.h"
#include "dvio/vio/run_folder_sink.h"
#include "dvio/vio/rosbag_source.h"
#include "dvio/vio/runner.h"
#include "dvio/vio/sensor_source.h"
#include "dvio/vio/system.h"
#include "dvio/vio/system_options_yaml.h"

namespace dvio::app {
namespace {

struct RunArgs {
  std::string dataset;
  std::string mode;  // empty: vio if the dataset has imu0, else vo
  std::string out;
  std::string config;
  double start_s = 0.0;
  double duration_s = 0.0;
  int width = 640;
  int height = 480;
  std::string pcalib;
  std::string calib, imu_calib;
  std::string vignette;
  bool no_progress = false;
  bool no_auto_vignette = false;
  bool allow_float_notation = false;
  bool strict = false;
  bool realtime = false;
  bool profile = false;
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

void Run(RunArgs a, std::string command_line) {
  SystemOptions options;
  options.mode = a.mode.empty() ? "vo" : a.mode;
  options.pinhole_width = a.width;
  options.pinhole_height = a.height;
  ValidateSystemOptions(options);

  EurocSourceOptions source_options;
  source_options.start_s = a.start_s;
  source_options.duration_s = a.duration_s;
  source_options.strict = a.strict;
  if (!a.imu_calib.empty() && a.calib.empty()) throw std::invalid_argument("--imu-calib needs --calib");
  if (!a.calib.empty()) source_options.rig = LoadRigFromKalibr(a.calib, a.imu_calib);
  // A ROS1 bag is read directly (it has no calibration: --calib is required); anything else
  // is an ASL folder.
  std::unique_ptr<SensorSource> source_ptr;
  std::string default_vignette;
  if (IsRosbagPath(a.dataset)) {
    if (!source_options.rig) throw std::invalid_argument(a.dataset + ": a bag has no calibration; pass --calib camchain-imucam.yaml");
    if (a.start_s != 0.0 || a.duration_s != 0.0) throw std::invalid_argument("--start/--duration: not supported for bags yet (dvio convert first)");
    source_ptr = std::make_unique<RosbagSource>(a.dataset, *source_options.rig);
  } else {
    EurocOptions euroc_options = EurocSource::DefaultEurocOptions(a.strict);
    euroc_options.timestamps.allow_float_notation = a.allow_float_notation;
    euroc_options.imu.timestamps.allow_float_notation = a.allow_float_notation;
    euroc_options.ground_truth.timestamps.allow_float_notation = a.allow_float_notation;
    auto euroc = std::make_unique<EurocSource>(a.dataset, source_options, euroc_options);
    default_vignette = euroc->DefaultVignette();
    source_ptr = std::move(euroc);
  }
  SensorSource& source = *source_ptr;
  // Mode: --mode, else vio when the dataset has an IMU stream.
  if (a.mode.empty()) a.mode = source.has_imu() ? "vio" : "vo";
  options.mode = a.mode;
  const size_t mode_at = command_line.find(" --mode ");
  if (mode_at == std::string::npos) command_line.insert(command_line.find(" --out "), " --mode " + a.mode);
  ApplySourceCalibration(source, &options);
  if (!a.config.empty()) ApplySystemOptionsFile(a.config, &options);
  if (a.realtime) options.frontend.mapping_thread = true;
  // Before anything large is allocated (the policy of this process; vio/runner.h).
  const bool retained = options.retain_freed_memory && RetainFreedMemory();
  // Vignette: --vignette, else the sequence's own cam0/vignette.png when present (TUM-mono
  // convention; EuRoC-replay writes one, real EuRoC has none), unless --no-auto-vignette.
  std::string vignette = a.vignette;
  if (vignette.empty() && !a.no_auto_vignette) vignette = default_vignette;
  PhotometricCalibration photometric;
  if (!a.pcalib.empty() || !vignette.empty()) photometric = PhotometricCalibration::Load(a.pcalib, vignette);

  RunInfo info;
  info.command = command_line;
  info.version = Version();
  info.git_revision = GitRevision();
  info.dataset = source.Description();
  info.options["run"]["mode"] = a.mode;
  info.options["run"]["start_s"] = a.start_s;
  info.options["run"]["duration_s"] = a.duration_s;
  info.options["run"]["pinhole_size"] = std::vector<int>{a.width, a.height};
  info.options["run"]["pcalib"] = a.pcalib;
  info.options["run"]["calib"] = a.calib;
  info.options["run"]["imu_calib"] = a.imu_calib;
  info.options["run"]["vignette"] = vignette;
  info.options["run"]["strict"] = a.strict;
  info.options["run"]["allow_float_notation"] = a.allow_float_notation;
  info.options["run"]["realtime"] = a.realtime;
  info.options["run"]["retain_freed_memory_applied"] = retained;
  info.options["frontend"] = YAML::Load(VisualOdometryOptionsToYaml(options.frontend));
  std::ostringstream options_yaml;
  options_yaml << SystemOptionsToYaml(options);
  // The bar redraws one line with \r: only on a terminal (into a log it would be one
  // ever-growing line); --no-progress turns it off there too.
  const bool progress = !a.no_progress && isatty(STDERR_FILENO) != 0;
  RunFolderSink sink(a.out, info, options_yaml.str(), [progress](const std::string& line) {
    std::fprintf(stderr, "%s%s\n", progress ? "\n" : "", line.c_str());
  });
  System system(options, source.camera(), photometric, &sink);

  if (!vignette.empty()) std::printf("run: vignette %s\n", vignette.c_str());
  const PinholeCamera& camera = system.camera();
  std::printf("run: %s, %zu frames (%.1f s), camera %s -> pinhole %dx%d f=%.2f\n", source.Description().c_str(),
              source.num_images(), 1e-9 * static_cast<double>(source.last_image_t_ns() - source.first_image_t_ns()),
              system.source_camera().Name().c_str(), camera.width(), camera.height(), camera.fx());
  std::fflush(stdout);

  RunLoopOptions loop;
  loop.progress = [progress](size_t done, size_t total) { Progress(done, total, progress); };
  loop.stop_requested = StopRequested;
  loop.realtime = a.realtime;
  loop.on_skip = [&sink](const SkippedItem& item) {
    if (item.cause.empty()) {
      sink.OnEvent("warning: " + item.message, true);
      return;
    }
    sink.outputs().AddSkipped(item.cause);
    sink.OnEvent("skipped (" + item.cause + "): " + item.message, true);
  };
  const RunSummary summary = RunSource(source, system, loop);

  auto count = [&summary](const char* name) {
    const auto it = summary.counts.find(name);
    return it == summary.counts.end() ? int64_t{0} : it->second;
  };
  std::printf("frames: %lld\nframes_with_pose: %lld\nkeyframes: %lld\ninitializations: %lld\ntracking_losses: %lld\n",
              static_cast<long long>(count("frames")), static_cast<long long>(count("frames_with_pose")),
              static_cast<long long>(count("keyframes")), static_cast<long long>(count("initializations")),
              static_cast<long long>(count("tracking_losses")));
  const auto reason = summary.results.find("not_initialized_reason");
  if (reason != summary.results.end()) std::printf("not initialized: %s\n", reason->second.c_str());
  if (options.mode == "vio") {
    auto result = [&summary](const char* name) {
      const auto it = summary.results.find(name);
      return it == summary.results.end() ? std::string("-") : it->second;
    };
    std::printf("vi_initialized: %s\nvi_init_scale: %s\nstatic_start: %s\nimu_only_frames: %lld\n",
                result("vi_initialized").c_str(), result("vi_init_scale").c_str(), result("static_start").c_str(),
                static_cast<long long>(count("imu_only_frames")));
  }
  if (a.realtime) {
    const auto fraction = summary.results.find("realtime_processed_fraction");
    std::printf("frames_dropped_realtime: %lld\nrealtime_processed_fraction: %s\n",
                static_cast<long long>(count("frames_dropped_realtime")),
                fraction == summary.results.end() ? "-" : fraction->second.c_str());
  }
  if (a.profile) std::printf("\n%s\n", summary.profile.c_str());
  std::printf("ms_per_frame: %.2f\nwrote: %s\n", std::stod(summary.results.at("ms_per_frame_frontend")), a.out.c_str());
}

}  // namespace

void RegisterRunCommand(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run the direct frontend over an EuRoC ASL sequence and write the run outputs\n"
      "(trajectory.txt, keyframes.txt, map.ply, timing.csv, summary.yaml, log.txt) to --out.");
  cmd->add_option("--dataset", args->dataset, "EuRoC sequence folder or its mav0 folder")->required();
  cmd->add_option("--mode", args->mode,
                  "vio: camera + IMU (metric, gravity-aligned; default when the dataset has imu0); "
                  "vo: monocular direct visual odometry (arbitrary scale)");
  cmd->add_option("--out", args->out, "output folder (created)")->required();
  cmd->add_option("--config", args->config, "YAML with options (frontend sections vo, selector, tracker, "
                                            "immature, initializer, keyframes, ba; vio: backend, vio); "
                                            "options.yaml in --out lists all")
      ->check(CLI::ExistingFile);
  AddPrintConfigFlag(cmd, [] {
    SystemOptions o;
    o.mode = "vio";
    return "# dvio run --config: every key is optional; the values shown are the defaults (mode vio;\n"
           "# mode vo reads the frontend sections only and ignores backend and vio)\n" +
           SystemOptionsToYaml(o);
  });
  cmd->add_option("--start", args->start_s, "skip this many seconds from the first image [s]");
  cmd->add_option("--duration", args->duration_s, "process this many seconds (0: to the end) [s]");
  cmd->add_option("--width", args->width, "undistorted pinhole width [px]");
  cmd->add_option("--height", args->height, "undistorted pinhole height [px]");
  cmd->add_option("--calib", args->calib,
                  "Kalibr camchain-imucam.yaml replacing the folder's sensor.yaml (TUM-VI-style folders; "
                  "pinhole radtan/equidistant)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--imu-calib", args->imu_calib, "Kalibr imu.yaml (noise densities) with --calib")
      ->check(CLI::ExistingFile);
  cmd->add_option("--pcalib", args->pcalib, "DSO pcalib.txt inverse response (default: identity)");
  cmd->add_option("--vignette", args->vignette, "vignette PNG (default: cam0/vignette.png if present, else none)");
  cmd->add_flag("--no-progress", args->no_progress, "no progress bar on stderr (it is shown only when stderr is a terminal)");
  cmd->add_flag("--strict", args->strict,
                "fail on the first bad input item (image missing/undecodable/wrong size or type, bad or out-of-order "
                "csv row, non-finite IMU row) instead of dropping it (default: dropped, logged with file:line, "
                "counted in summary.yaml skipped:)");
  cmd->add_flag("--allow-float-notation", args->allow_float_notation,
                "accept integer-ns timestamps written in floating-point notation (a spreadsheet's "
                "1.40363657975856E+018) in cam/imu/ground-truth csv files, converted as written with a warning "
                "(default: refused, the digits are lost)");
  cmd->add_flag("--realtime", args->realtime,
                "real-time mode: keyframes, BA, marginalization and immature tracing on a mapping thread "
                "(vo.mapping_thread), images played back at the dataset's rate and dropped (counted) when they "
                "arrive while the system is busy; not deterministic (default: offline, every image, bit-for-bit "
                "repeatable)");
  cmd->add_flag("--profile", args->profile,
                "print the per-stage time table at the end (ms per frame, per keyframe, share; always written to "
                "profile.md)");
  cmd->add_flag("--no-auto-vignette", args->no_auto_vignette,
                "do not use DIR/mav0/cam0/vignette.png when --vignette is not given");
  cmd->callback([args]() {
    std::string line = "dvio run";
    line += " --dataset " + args->dataset + (args->mode.empty() ? "" : " --mode " + args->mode) + " --out " + args->out;
    if (!args->config.empty()) line += " --config " + args->config;
    if (!args->calib.empty()) line += " --calib " + args->calib;
    if (!args->imu_calib.empty()) line += " --imu-calib " + args->imu_calib;
    if (args->start_s != 0.0) line += " --start " + std::to_string(args->start_s);
    if (args->duration_s != 0.0) line += " --duration " + std::to_string(args->duration_s);
    if (args->allow_float_notation) line += " --allow-float-notation";
    if (args->strict) line += " --strict";
    if (args->realtime) line += " --realtime";
    RunGuarded(args->out, line, [&] { Run(*args, line); });
  });
}

}  // namespace dvio::app
