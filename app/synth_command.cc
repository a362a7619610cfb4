// `dvio synth`: EuRoC-replay, a synthetic EuRoC ASL folder (cam0 20 Hz 752x480 with the
// EuRoC optics, imu0 200 Hz with EuRoC noise, 200 Hz ground truth with velocity and
// biases) rendered along a real ground-truth trajectory or the built-in flight
// (synth/sequence.h). Prints a summary with the frames' gradient statistics
// (synth/image_stats.h); the last line is `wrote: DIR/mav0`.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "app/commands.h"
#include "dvio/synth/image_stats.h"
#include "dvio/synth/sequence.h"

namespace dvio::app {
namespace {

struct SynthArgs {
  std::string trajectory;
  std::string real_imu;
  double start_s = 0.0;
  double duration_s = 0.0;
  std::string scene;
  uint64_t seed = 1;
  std::string noise = "on";
  std::string out;
  std::string config;
  bool depth = false;
  int threads = 0;
  int motion_blur = 0;
  std::string compare_real;
  std::string contact_sheet;
  std::string camera;
  int camera_downscale = 0;
  int camera_width = 0, camera_height = 0;
};

// Sorted PNG paths of an ASL camera folder: accepts DIR (containing mav0), DIR/mav0 or
// DIR/mav0/cam0.
std::vector<std::string> CameraImages(const std::string& dir) {
  namespace fs = std::filesystem;
  fs::path data;
  for (const fs::path& candidate : {fs::path(dir) / "mav0/cam0/data", fs::path(dir) / "cam0/data",
                                    fs::path(dir) / "data", fs::path(dir)}) {
    if (fs::is_directory(candidate)) {
      data = candidate;
      break;
    }
  }
  std::vector<std::string> paths;
  if (!data.empty()) {
    for (const auto& entry : fs::directory_iterator(data)) {
      if (entry.path().extension() == ".png") paths.push_back(entry.path().string());
    }
  }
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) throw std::runtime_error("no cam0 PNG images under '" + dir + "'");
  return paths;
}

// `count` evenly spaced entries of paths, as labelled images.
std::vector<std::pair<std::string, cv::Mat>> Pick(const std::vector<std::string>& paths, int count,
                                                  const std::string& label) {
  std::vector<std::pair<std::string, cv::Mat>> row;
  for (int k = 0; k < count; ++k) {
    const size_t index = (paths.size() - 1) * (2 * k + 1) / (2 * count);
    auto stamp = [](const std::string& path) {
      return std::stoll(std::filesystem::path(path).stem().string());
    };
    const double t = (stamp(paths[index]) - stamp(paths.front())) * 1e-9;
    char text[160];
    std::snprintf(text, sizeof(text), "%s  +%.2f s", label.c_str(), t);
    row.emplace_back(text, cv::imread(paths[index], cv::IMREAD_GRAYSCALE));
  }
  return row;
}

void RunSynth(const SynthArgs& a) {
  synth::SequenceOptions options;
  if (!a.config.empty()) synth::LoadSequenceOptions(a.config, &options);
  if (!a.trajectory.empty()) options.trajectory_path = a.trajectory;
  if (!a.real_imu.empty()) options.real_imu_path = a.real_imu;
  if (a.start_s != 0.0) options.start_s = a.start_s;
  if (a.duration_s != 0.0) options.duration_s = a.duration_s;
  if (!a.scene.empty()) {
    options.scene.kind = synth::ParseSceneKind(a.scene);
    options.scene_given = true;
  }
  options.seed = a.seed;
  if (a.noise != "on" && a.noise != "off") {
    throw std::invalid_argument("--noise must be on or off, not '" + a.noise + "'");
  }
  options.noise = a.noise == "on";
  if (a.depth) options.write_depth = true;
  if (a.threads > 0) options.num_threads = a.threads;
  if (a.motion_blur > 0) options.motion_blur_samples = a.motion_blur;
  if (!a.camera.empty()) options.camera.model = a.camera;
  if (a.camera_downscale > 0) options.camera.downscale = a.camera_downscale;
  if (a.camera_width > 0) options.camera.width = a.camera_width;
  if (a.camera_height > 0) options.camera.height = a.camera_height;

  if (!options.real_imu_path.empty()) std::printf("synth: real IMU %s\n", options.real_imu_path.c_str());
  std::printf("synth: trajectory %s, start %.3f s, duration %s, seed %llu, noise %s\n",
              options.trajectory_path.empty() ? "(built-in flight)" : options.trajectory_path.c_str(),
              options.start_s,
              options.duration_s > 0 ? (std::to_string(options.duration_s) + " s").c_str() : "(default)",
              static_cast<unsigned long long>(options.seed), options.noise ? "on" : "off");
  std::fflush(stdout);
  int last_percent = -1;
  const synth::SequenceReport report =
      synth::GenerateSequence(options, a.out, [&last_percent](int done, int total) {
        // Called from the render threads; a 10% progress line to stderr.
        const int percent = 100 * done / total;
        if (percent / 10 != last_percent / 10) {
          last_percent = percent;
          std::fprintf(stderr, "\rsynth: rendering %3d%% (%d/%d frames)", percent, done, total);
          if (done == total) std::fprintf(stderr, "\n");
        }
      });
  std::printf("scene: %s\n", report.scene.c_str());
  std::printf("duration_s: %.3f\n", report.duration_s);
  std::printf("frames: %d\n", report.num_frames);
  std::printf("imu_samples: %d\n", report.num_imu);
  std::printf("spline_fit_position_rms_m: %.3g\n", report.fit.position_rms_m);
  std::printf("spline_fit_rotation_rms_rad: %.3g\n", report.fit.rotation_rms_rad);
  std::printf("render_s: %.2f\n", report.render_seconds);
  std::printf("render_fps: %.2f\n", report.num_frames / report.render_seconds);
  const std::vector<std::string> generated = CameraImages(report.mav0_path);
  std::printf("%s\n", synth::FormatGradientStats("gradient_stats synthetic",
                                                 synth::ComputeGradientStats(generated)).c_str());
  std::vector<std::vector<std::pair<std::string, cv::Mat>>> sheet;
  if (!a.compare_real.empty()) {
    const std::vector<std::string> real = CameraImages(a.compare_real);
    std::printf("%s\n", synth::FormatGradientStats("gradient_stats real",
                                                   synth::ComputeGradientStats(real)).c_str());
    sheet.push_back(Pick(real, 4, "real " + std::filesystem::path(a.compare_real).filename().string()));
  }
  if (!a.contact_sheet.empty()) {
    const std::string name = options.trajectory_path.empty()
                                 ? std::string("built-in flight")
                                 : std::filesystem::path(options.trajectory_path).stem().string();
    sheet.push_back(Pick(generated, 4, "synth " + name + " (" + report.scene + ")"));
    if (!cv::imwrite(a.contact_sheet, synth::MakeContactSheet(sheet, 376))) {
      throw std::runtime_error("cannot write contact sheet '" + a.contact_sheet + "'");
    }
    std::printf("contact_sheet: %s\n", a.contact_sheet.c_str());
  }
  std::printf("wrote: %s\n", report.mav0_path.c_str());
}

}  // namespace

void RegisterSynthCommand(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  auto* cmd = app.add_subcommand(
      "synth", "Render a synthetic EuRoC ASL sequence (EuRoC-replay) along a ground truth");
  cmd->add_option("--trajectory", args->trajectory,
                  "ground truth to replay (TUM txt or ASL csv); default: a built-in 10 s flight");
  cmd->add_option("--real-imu", args->real_imu,
                  "real ASL IMU csv on the trajectory's clock (EuRoC imu0/data.csv): its samples replace the "
                  "simulated IMU and frames fall on every 10th of them (EuRoC's camera trigger)");
  cmd->add_option("--start", args->start_s, "segment start after the first pose [s] (default 0)");
  cmd->add_option("--duration", args->duration_s,
                  "segment length [s] (default: to the end; 10 s for the built-in flight)");
  cmd->add_option("--scene", args->scene, "room, hall or field (default: hall for MH_*, else room)");
  cmd->add_option("--seed", args->seed, "noise seed (default 1)");
  cmd->add_option("--noise", args->noise, "on (EuRoC IMU + sensor noise, default) or off (exact)");
  cmd->add_option("--out", args->out, "output folder; DIR/mav0 is written")->required();
  cmd->add_option("--config", args->config, "options YAML (see DIR/mav0/synth_options.yaml)");
  AddPrintConfigFlag(cmd, [] { return synth::SequenceOptionsYaml(synth::SequenceOptions()); });
  cmd->add_flag("--depth", args->depth, "also write depth0/data/*.png (16-bit, mm)");
  cmd->add_option("--threads", args->threads, "render threads (default: all cores)");
  cmd->add_option("--motion-blur", args->motion_blur, "sub-poses over the 5 ms exposure (default 1: off)");
  cmd->add_option("--camera", args->camera,
                  "euroc (EuRoC cam0, pinhole-radtan, sensor.yaml; default) or equidistant (TUM-VI-like "
                  "Kannala-Brandt fisheye, Kalibr camchain-imucam.yaml + imu.yaml, mocap0 ground truth)")
      ->check(CLI::IsMember({"euroc", "equidistant"}));
  cmd->add_option("--camera-downscale", args->camera_downscale, "euroc camera: divide the 752x480 image by this");
  cmd->add_option("--camera-width", args->camera_width, "equidistant camera width [px] (default 512)");
  cmd->add_option("--camera-height", args->camera_height, "equidistant camera height [px] (default 512)");
  cmd->add_option("--compare-real", args->compare_real,
                  "real ASL folder (e.g. V1_01_easy_head): print its gradient statistics too");
  cmd->add_option("--contact-sheet", args->contact_sheet,
                  "write a PNG of 4 generated frames (and 4 real ones with --compare-real)");
  cmd->callback([args] { RunSynth(*args); });
}

}  // namespace dvio::app
