// EuRoC-replay sequence writer: see sequence.h.
#include "dvio/synth/sequence.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <type_traits>

#include "dvio/config/options_yaml.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"
#include "dvio/synth/random.h"

namespace dvio::synth {
namespace fs = std::filesystem;
namespace {

// EuRoC's V1_01 first cam0 timestamp: the built-in flight starts there so names look real.
constexpr int64_t kFlightT0Ns = 1'403'715'273'262'142'976;

// The step part of the exposure gain at t seconds into the segment (1 without steps).
double ExposureStepGain(const SequenceOptions& o, double t) {
  if (o.exposure_step_interval_s <= 0.0) return 1.0;
  const double log_max = std::log(std::max(1.0, o.exposure_step_max_ratio));
  auto level = [&](int64_t k) {  // level after step k (k = 0: the start, gain 1)
    return k <= 0 ? 0.0 : log_max * (2.0 * Uniform(o.seed, 0x5100, static_cast<uint64_t>(k)) - 1.0);
  };
  const int64_t k = static_cast<int64_t>(std::floor(t / o.exposure_step_interval_s));
  const double since = t - static_cast<double>(k) * o.exposure_step_interval_s;
  const double f = o.exposure_step_ramp_s > 0.0 ? std::clamp(since / o.exposure_step_ramp_s, 0.0, 1.0) : 1.0;
  return std::exp(level(k - 1) + f * (level(k) - level(k - 1)));
}

// ---- writers -------------------------------------------------------------------------------
void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string MatrixRows(const SE3& T) {
  const Eigen::Matrix4d M = T.matrix();
  std::ostringstream out;
  out << std::setprecision(12);
  out << "  data: [";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      out << M(r, c) << (r == 3 && c == 3 ? "]\n" : ", ");
    }
    if (r < 3) out << "\n         ";
  }
  return out.str();
}

std::string CameraYaml(const CameraModel& camera, const SE3& T_b_c, double rate_hz) {
  const std::vector<double> p = camera.Parameters();
  std::ostringstream out;
  out << std::setprecision(12);
  out << "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\n"
         "comment: dvio synthetic cam0 (EuRoC-replay; EuRoC VI-Sensor cam0 optics)\n\n"
         "# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n"
      << MatrixRows(T_b_c) << "\n# Camera specific definitions.\nrate_hz: " << rate_hz
      << "\nresolution: [" << camera.width() << ", " << camera.height() << "]\n"
      << "camera_model: pinhole\nintrinsics: [" << p[0] << ", " << p[1] << ", " << p[2] << ", "
      << p[3] << "] #fu, fv, cu, cv\ndistortion_model: radial-tangential\n"
      << "distortion_coefficients: [" << p[4] << ", " << p[5] << ", " << p[6] << ", " << p[7]
      << "]\n";
  return out.str();
}

std::string ImuYaml(const ImuSimOptions& imu) {
  std::ostringstream out;
  out << std::setprecision(12);
  out << "%YAML:1.0\nsensor_type: imu\ncomment: dvio synthetic imu0 (EuRoC-replay; ADIS16448 "
         "noise model)\n\n# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n"
      << MatrixRows(SE3()) << "rate_hz: " << imu.rate_hz
      << "\n\n# inertial sensor noise model parameters (static)\n"
      << "gyroscope_noise_density: " << imu.gyro_noise_density << "     # [ rad / s / sqrt(Hz) ]\n"
      << "gyroscope_random_walk: " << imu.gyro_random_walk << "       # [ rad / s^2 / sqrt(Hz) ]\n"
      << "accelerometer_noise_density: " << imu.accel_noise_density << "  # [ m / s^2 / sqrt(Hz) ]\n"
      << "accelerometer_random_walk: " << imu.accel_random_walk << "    # [ m / s^3 / sqrt(Hz) ]\n";
  return out.str();
}

// Kalibr camchain-imucam.yaml for cam0 (T_cam_imu = T_c_b with body = IMU).
std::string KalibrCamchainYaml(const CameraModel& camera, const SE3& T_b_c) {
  const std::vector<double> p = camera.Parameters();
  const Eigen::Matrix4d T = T_b_c.inverse().matrix();
  std::ostringstream out;
  out << std::setprecision(17);
  out << "# dvio synth: TUM-VI-like equidistant fisheye (Kalibr camchain-imucam format)\ncam0:\n  T_cam_imu:\n";
  for (int r = 0; r < 4; ++r) {
    out << "  - [" << T(r, 0) << ", " << T(r, 1) << ", " << T(r, 2) << ", " << T(r, 3) << "]\n";
  }
  out << "  camera_model: pinhole\n  distortion_coeffs: [" << p[4] << ", " << p[5] << ", " << p[6] << ", " << p[7]
      << "]\n  distortion_model: equidistant\n  intrinsics: [" << p[0] << ", " << p[1] << ", " << p[2] << ", " << p[3]
      << "]\n  resolution: [" << camera.width() << ", " << camera.height() << "]\n  rostopic: /cam0/image_raw\n"
      << "  timeshift_cam_imu: 0.0\n";
  return out.str();
}

// Kalibr's input imu.yaml (flat keys).
std::string KalibrImuYaml(const ImuSimOptions& imu) {
  std::ostringstream out;
  out << std::setprecision(12);
  out << "# dvio synth IMU noise (Kalibr imu.yaml format)\n"
      << "accelerometer_noise_density: " << imu.accel_noise_density << "\n"
      << "accelerometer_random_walk: " << imu.accel_random_walk << "\n"
      << "gyroscope_noise_density: " << imu.gyro_noise_density << "\n"
      << "gyroscope_random_walk: " << imu.gyro_random_walk << "\n"
      << "rostopic: /imu0\nupdate_rate: " << imu.rate_hz << "\n";
  return out.str();
}

std::unique_ptr<CameraModel> MakeSynthCamera(const SynthCameraOptions& o) {
  if (o.model == "euroc") return MakeEuRoCCam0(o.downscale);
  if (o.model == "equidistant") return MakeTumViLikeCam0(o.width, o.height);
  throw std::runtime_error("camera.model '" + o.model + "': use euroc or equidistant");
}

// Removes the partial folder unless released (so an error never leaves one behind).
class PartialFolder {
 public:
  explicit PartialFolder(fs::path path) : path_(std::move(path)) {}
  ~PartialFolder() {
    if (!released_) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  void Release() { released_ = true; }

 private:
  fs::path path_;
  bool released_ = false;
};

}  // namespace

void LoadSequenceOptions(const std::string& path, SequenceOptions* options) {
  ApplySequenceOptionsYaml(ParseYamlFile(path), path, options);
}

void LoadSequenceOptions(std::istream& in, const std::string& name, SequenceOptions* options) {
  ApplySequenceOptionsYaml(ParseYamlText(ReadStreamText(in), name), name, options);
}

void ApplySequenceOptionsYaml(const YAML::Node& root, const std::string& path, SequenceOptions* options) {
  SequenceOptions read = *options;
  // scene_kind: the one key outside the field list (it also records that the scene was
  // chosen, which turns off the per-trajectory default).
  const YAML::Node kind = root && root.IsMap() ? root["scene_kind"] : YAML::Node();
  ApplyOptionsYaml(root, path, &read, {"scene_kind"});
  if (kind) {
    const int line = kind.Mark().line + 1;
    if (!kind.IsScalar()) throw ParseError(path, line, "scene_kind", "expected a single value");
    try {
      read.scene.kind = ParseSceneKind(kind.Scalar());
    } catch (const std::invalid_argument& e) {
      throw ParseError(path, line, "scene_kind", e.what());
    }
    read.scene_given = true;
  }
  *options = read;
}

std::string SequenceOptionsYaml(const SequenceOptions& options) {
  return "# dvio synth options (load with --config; every key optional)\nscene_kind: " +
         SceneKindName(options.scene.kind) + "  # room | hall; absent: hall for MH_* trajectories, room otherwise\n" +
         OptionsToYaml(options);
}

namespace {

// The samples of the real IMU csv `path` in [trajectory begin, end], checked to cover the
// span at `rate_hz` without gaps; each carries the ground truth's bias at or before its
// time when `gt` has biases (else zero, and the caller writes no biases).
std::vector<SimulatedImuSample> RealImuInSpan(const std::string& path, const SplineTrajectory& trajectory,
                                              const Trajectory& gt, double rate_hz) {
  std::vector<ImuSample> all;
  try {
    all = ReadImuCsv(path);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("reading the real IMU: ") + e.what());
  }
  const auto period_ns = static_cast<int64_t>(std::llround(1e9 / rate_hz));
  const int64_t begin = trajectory.begin_ns(), end = trajectory.end_ns();
  auto seconds = [](int64_t t_ns) { return std::to_string(t_ns * 1e-9); };
  if (all.empty() || all.front().t_ns > begin + period_ns / 2 || all.back().t_ns < end - period_ns / 2) {
    throw std::runtime_error(
        path + ": the real IMU (" + (all.empty() ? std::string("no samples") :
                                     seconds(all.front().t_ns) + " s to " + seconds(all.back().t_ns) + " s") +
        ") does not cover the rendered span " + seconds(begin) + " s to " + seconds(end) +
        " s (ground-truth clock); choose --start/--duration inside it");
  }
  const bool with_biases = gt.HasVelocityAndBiases();
  std::vector<SimulatedImuSample> out;
  size_t g = 0;
  for (const ImuSample& sample : all) {
    if (sample.t_ns < begin || sample.t_ns > end) continue;
    if (!out.empty()) {
      const int64_t dt = sample.t_ns - out.back().t_ns;
      if (std::abs(static_cast<double>(dt - period_ns)) > 0.25 * static_cast<double>(period_ns)) {
        throw std::runtime_error(path + ": the real IMU's sample interval at t = " + std::to_string(sample.t_ns) +
                                 " ns is " + std::to_string(dt * 1e-6) + " ms, not the " +
                                 std::to_string(period_ns * 1e-6) + " ms of imu.rate_hz (a gap or another rate)");
      }
    }
    SimulatedImuSample s;
    s.t_ns = sample.t_ns;
    s.gyro_rad_s = sample.gyro_rad_s;
    s.accel_m_s2 = sample.accel_m_s2;
    if (with_biases) {
      while (g + 1 < gt.states.size() && gt.states[g + 1].t_ns <= sample.t_ns) ++g;
      s.gyro_bias = *gt.states[g].gyro_bias_rad_s;
      s.accel_bias = *gt.states[g].accel_bias_m_s2;
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace

SequenceReport GenerateSequence(const SequenceOptions& options_in, const std::string& out_dir,
                                const std::function<void(int, int)>& progress) {
  SequenceOptions options = options_in;
  if (!(options.camera_rate_hz > 0.0) || !(options.imu.rate_hz > 0.0)) {
    throw std::runtime_error("camera_rate_hz and imu.rate_hz must be > 0");
  }
  const double ratio = options.imu.rate_hz / options.camera_rate_hz;
  if (std::abs(ratio - std::round(ratio)) > 1e-9) {
    throw std::runtime_error("camera_rate_hz must divide imu.rate_hz");
  }
  if (options.start_s < 0.0 || options.duration_s < 0.0) {
    throw std::runtime_error("--start and --duration must be >= 0");
  }
  if (options.motion_blur_samples < 1) throw std::runtime_error("motion_blur_samples must be >= 1");
  if (!(options.exposure_step_interval_s >= 0.0) || !(options.exposure_step_max_ratio >= 1.0) ||
      !(options.exposure_step_ramp_s >= 0.0)) {
    throw std::runtime_error("exposure_step_interval_s and exposure_step_ramp_s must be >= 0, "
                             "exposure_step_max_ratio >= 1");
  }
  auto camera = MakeSynthCamera(options.camera);  // fails early on bad camera options
  const bool tumvi_layout = options.camera.model == "equidistant";

  // Output folder first: fail before any work if it cannot be written.
  const fs::path root(out_dir);
  const fs::path final_dir = root / "mav0";
  const fs::path partial = root / "mav0.partial";
  std::error_code ec;
  // A folder this call creates is removed again on failure (when still empty).
  struct CreatedRoot {
    fs::path path;
    bool created = false;
    ~CreatedRoot() {
      std::error_code ignored;
      if (created && fs::is_empty(path, ignored)) fs::remove(path, ignored);
    }
  } created_root{root, !fs::exists(root)};
  fs::create_directories(root, ec);
  if (ec || !fs::is_directory(root)) {
    throw std::runtime_error("cannot create output folder '" + out_dir + "': " + ec.message());
  }
  if (fs::exists(final_dir)) {
    throw std::runtime_error("'" + final_dir.string() +
                             "' already exists; remove it or choose another --out");
  }

  // Trajectory.
  std::unique_ptr<SplineTrajectory> trajectory;
  Trajectory gt;
  if (!options.real_imu_path.empty() && options.trajectory_path.empty()) {
    throw std::runtime_error("real_imu_path needs a ground-truth trajectory on the IMU's clock "
                             "(--trajectory), not the built-in flight");
  }
  if (options.trajectory_path.empty()) {
    const double duration = options.duration_s > 0.0 ? options.duration_s : 10.0;
    trajectory = std::make_unique<SplineTrajectory>(MakeProceduralFlight(
        options.flight, kFlightT0Ns + static_cast<int64_t>(std::llround(options.start_s * 1e9)),
        duration, options.fit));
  } else {
    try {
      gt = ReadTrajectory(options.trajectory_path);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("reading trajectory: ") + e.what());
    }
    std::vector<PoseSample> poses;
    for (const auto& s : gt.states) poses.push_back({s.t_ns, s.T_w_b});
    if (poses.size() < static_cast<size_t>(std::max(2, options.fit.min_poses))) {
      throw std::runtime_error(options.trajectory_path + ": only " + std::to_string(poses.size()) +
                               " poses; need at least " + std::to_string(options.fit.min_poses));
    }
    // Whole microseconds from the first pose keep the names tidy.
    const int64_t begin = poses.front().t_ns + std::llround(options.start_s * 1e6) * 1000;
    if (begin >= poses.back().t_ns) {
      throw std::runtime_error(options.trajectory_path + ": --start " +
                               std::to_string(options.start_s) + " s is outside the trajectory (" +
                               std::to_string((poses.back().t_ns - poses.front().t_ns) * 1e-9) +
                               " s long)");
    }
    const int64_t end = options.duration_s > 0.0
                            ? begin + std::llround(options.duration_s * 1e6) * 1000
                            : poses.back().t_ns;
    if (!options.scene_given) {
      const std::string name = fs::path(options.trajectory_path).filename().string();
      options.scene.kind = name.rfind("MH", 0) == 0 ? SceneKind::kHall : SceneKind::kRoom;
    }
    trajectory = std::make_unique<SplineTrajectory>(
        SplineTrajectory::Fit(poses, begin, end, options.fit, options.trajectory_path));
    if (gt.HasVelocityAndBiases() && options.noise && options.real_imu_path.empty()) {
      // Start from the ground truth's own bias estimate at the segment start.
      const auto it = std::lower_bound(gt.states.begin(), gt.states.end(), begin,
                                       [](const auto& s, int64_t t) { return s.t_ns < t; });
      if (it != gt.states.end()) {
        options.imu.initial_gyro_bias = *it->gyro_bias_rad_s;
        options.imu.initial_accel_bias = *it->accel_bias_m_s2;
      }
    }
  }
  options.imu.noise = options.noise;
  options.imu.seed = options.seed;

  // IMU and ground truth at the IMU rate.
  const std::vector<SimulatedImuSample> imu =
      options.real_imu_path.empty() ? SimulateImu(*trajectory, options.imu)
                                    : RealImuInSpan(options.real_imu_path, *trajectory, gt, options.imu.rate_hz);
  const bool biases_known = options.real_imu_path.empty() || gt.HasVelocityAndBiases();
  const int imu_per_frame = static_cast<int>(std::lround(ratio));
  const SE3 T_b_c = EuRoCCam0ToBody();

  // Scene, with clutter kept clear of the camera path; the path must stay in the scene.
  std::vector<Eigen::Vector3d> path;
  for (size_t k = 0; k < imu.size(); k += 4) {
    path.push_back((trajectory->Evaluate(imu[k].t_ns).T_w_b * T_b_c).translation());
  }
  auto scene = std::make_shared<Scene>(MakeScene(options.scene, path));
  for (size_t k = 0; k < imu.size(); k += 4) {
    if (!scene->IsFree(path[k / 4], 0.05)) {
      throw std::runtime_error("trajectory leaves the " + SceneKindName(options.scene.kind) +
                               " scene at t = " + std::to_string(imu[k].t_ns) + " ns (" +
                               std::to_string((imu[k].t_ns - imu.front().t_ns) * 1e-9) +
                               " s into the segment); try --scene hall");
    }
  }

  fs::remove_all(partial, ec);
  PartialFolder guard(partial);
  for (const char* sub : {"cam0/data", "imu0", tumvi_layout ? "mocap0" : "state_groundtruth_estimate0"}) {
    fs::create_directories(partial / sub, ec);
    if (ec) throw std::runtime_error("cannot create '" + (partial / sub).string() + "': " + ec.message());
  }
  if (options.write_depth) fs::create_directories(partial / "depth0/data");

  std::vector<ImuSample> imu_rows;
  std::vector<TrajectoryState> gt_rows;
  for (const SimulatedImuSample& s : imu) {
    imu_rows.push_back({s.t_ns, s.gyro_rad_s, s.accel_m_s2});
    const KinematicState k = trajectory->Evaluate(s.t_ns);
    TrajectoryState row;
    row.t_ns = s.t_ns;
    row.T_w_b = k.T_w_b;
    row.v_w_b = k.v_w;
    row.gyro_bias_rad_s = s.gyro_bias;
    row.accel_bias_m_s2 = s.accel_bias;
    gt_rows.push_back(row);
  }
  WriteImuCsv((partial / "imu0/data.csv").string(), imu_rows);
  if (tumvi_layout) {
    WriteAslPoseCsv((partial / "mocap0/data.csv").string(), gt_rows);
  } else if (!biases_known) {
    // The real IMU's biases are unknown here: the pose only (readers detect the format).
    WriteAslPoseCsv((partial / "state_groundtruth_estimate0/data.csv").string(), gt_rows);
  } else {
    WriteAslGroundTruth((partial / "state_groundtruth_estimate0/data.csv").string(), gt_rows);
  }

  // Frames: times of every imu_per_frame-th IMU sample; exposure gain drifts smoothly.
  std::vector<int64_t> frame_times;
  // Frames in [begin, end): a 10 s segment has 200 frames and IMU up to its end.
  for (size_t k = 0; k < imu.size(); k += imu_per_frame) {
    if (imu[k].t_ns < trajectory->end_ns() || frame_times.empty()) frame_times.push_back(imu[k].t_ns);
  }
  const double phase = 2.0 * M_PI * Uniform(options.seed, 0x5000, 0);
  std::vector<double> gains(frame_times.size());
  for (size_t j = 0; j < frame_times.size(); ++j) {
    const double t = (frame_times[j] - frame_times.front()) * 1e-9;
    gains[j] = (1.0 + options.exposure_variation * std::sin(2.0 * M_PI * t / options.exposure_period_s + phase)) *
               ExposureStepGain(options, t);
  }

  RenderOptions render = options.render;
  render.num_threads = 1;  // parallel over frames instead
  const Renderer renderer(*camera, scene, render);
  const int threads = options.num_threads > 0
                          ? options.num_threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::atomic<int> next{0}, done{0};
  std::mutex error_mutex;
  std::string error;
  const auto start_time = std::chrono::steady_clock::now();
  auto worker = [&]() {
    for (;;) {
      const int j = next.fetch_add(1);
      if (j >= static_cast<int>(frame_times.size())) return;
      try {
        const int64_t t = frame_times[j];
        FrameSettings settings;
        settings.exposure_gain = gains[j];
        settings.sensor_noise = options.noise;
        settings.seed = options.seed;
        settings.frame_index = static_cast<uint64_t>(j);
        settings.want_depth = options.write_depth;
        if (options.motion_blur_samples > 1) {
          const int n = options.motion_blur_samples;
          for (int k = 0; k < n; ++k) {
            const double offset = ((k + 0.5) / n - 0.5) * options.exposure_time_s;
            const int64_t tk = std::clamp(t + static_cast<int64_t>(std::llround(offset * 1e9)),
                                          trajectory->begin_ns(), trajectory->end_ns());
            settings.T_w_c_exposure.push_back(trajectory->Evaluate(tk).T_w_b * T_b_c);
          }
        }
        const RenderedFrame frame = renderer.Render(trajectory->Evaluate(t).T_w_b * T_b_c, settings);
        const std::string name = std::to_string(t) + ".png";
        if (!cv::imwrite((partial / "cam0/data" / name).string(), frame.image)) {
          throw std::runtime_error("cannot write " + (partial / "cam0/data" / name).string());
        }
        if (options.write_depth) {
          cv::Mat depth_mm;
          frame.depth.convertTo(depth_mm, CV_16U, 1000.0);
          cv::imwrite((partial / "depth0/data" / name).string(), depth_mm);
        }
        const int finished = ++done;
        if (progress) progress(finished, static_cast<int>(frame_times.size()));
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (error.empty()) error = e.what();
        next = static_cast<int>(frame_times.size());
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(worker);
  for (std::thread& thread : pool) thread.join();
  if (!error.empty()) throw std::runtime_error(error);
  const double render_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();

  std::ostringstream cam_csv, exposure_csv;
  cam_csv << "#timestamp [ns],filename\n";
  exposure_csv << std::setprecision(10) << "#timestamp [ns],exposure_gain\n";
  for (size_t j = 0; j < frame_times.size(); ++j) {
    cam_csv << frame_times[j] << "," << frame_times[j] << ".png\n";
    exposure_csv << frame_times[j] << "," << gains[j] << "\n";
  }
  WriteText(partial / "cam0/data.csv", cam_csv.str());
  WriteText(partial / "cam0/exposure.csv", exposure_csv.str());
  if (tumvi_layout) {
    // TUM-VI ships Kalibr files beside mav0 (dvio run --calib DIR/camchain-imucam.yaml
    // --imu-calib DIR/imu.yaml); written at the end so a failed render leaves none behind.
  } else {
    WriteText(partial / "cam0/sensor.yaml", CameraYaml(*camera, T_b_c, options.camera_rate_hz));
    WriteText(partial / "imu0/sensor.yaml", ImuYaml(options.imu));
  }
  WriteText(partial / "body.yaml", "%YAML:1.0\ncomment: dvio synthetic MAV (EuRoC-replay)\n");
  {
    // Vignetting map as rendered (V = 1 at the centre), 16-bit.
    cv::Mat vignette;
    renderer.vignette().convertTo(vignette, CV_16U, 65535.0);
    cv::imwrite((partial / "cam0/vignette.png").string(), vignette);
  }
  std::ostringstream provenance;
  provenance << SequenceOptionsYaml(options) << "# textures:";
  for (const std::string& name : scene->TextureNames()) provenance << " " << name;
  const SplineFitReport& fit = trajectory->fit_report();
  provenance << "\n# spline fit to the input: " << fit.num_poses << " poses, position rms "
             << fit.position_rms_m << " m (max " << fit.position_max_m << "), rotation rms "
             << fit.rotation_rms_rad << " rad (max " << fit.rotation_max_rad << ")\n";
  WriteText(partial / "synth_options.yaml", provenance.str());

  fs::rename(partial, final_dir, ec);
  if (ec) throw std::runtime_error("cannot rename '" + partial.string() + "' to '" + final_dir.string() + "': " + ec.message());
  guard.Release();
  if (tumvi_layout) {
    WriteText(root / "camchain-imucam.yaml", KalibrCamchainYaml(*camera, T_b_c));
    WriteText(root / "imu.yaml", KalibrImuYaml(options.imu));
  }

  SequenceReport report;
  report.num_frames = static_cast<int>(frame_times.size());
  report.num_imu = static_cast<int>(imu.size());
  report.duration_s = trajectory->duration_s();
  report.render_seconds = render_seconds;
  report.fit = fit;
  report.scene = SceneKindName(options.scene.kind);
  report.mav0_path = final_dir.string();
  return report;
}

}  // namespace dvio::synth
