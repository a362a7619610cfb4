// `dvio backend-replay`: the sliding-window VIO backend (issue 6, backend/sliding_window.h)
// on real IMU data with a simulated dense-tracking frontend (backend/replay.h), or the
// Monte-Carlo NEES study on synthetic data (--monte-carlo N).
//
// Outputs in --out DIR: trajectory.txt (TUM, body frame, one line per frame, flushed as it
// goes; in --batch mode the batch solution, written at the end, and the per-frame online
// estimates in trajectory_online.txt), biases.csv (estimate and ground truth per frame),
// options.yaml, summary.yaml; printed: `ate_rmse_m: <value>` (SE3 alignment) and bias errors.
// --config YAML (backend/options_yaml.h; e.g. a previous run's options.yaml, which then
// reproduces that run): its keys override the sensor files, the flags given override it.
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include "app/commands.h"
#include "dvio/backend/options_yaml.h"
#include "dvio/backend/replay.h"
#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/io/calibration.h"
#include "dvio/io/imu_params_io.h"

namespace dvio::app {
namespace {

struct ReplayArgs {
  std::string imu_path, gt_path, out_dir, cam_yaml, imu_yaml, config;
  double sigma_t = 0.01;
  double sigma_r_deg = 0.5;
  int kf_every = 0;
  bool no_imu = false;
  bool batch = false;
  bool init_bias_from_gt = false;
  uint64_t seed = 1;
  double camera_rate_hz = 20.0;
  double info_scale = 1.0;
  double imu_inflation = 1.0;
  bool no_fej = false;
  int monte_carlo = 0;
  double duration_s = 20.0;
};

std::string Num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

Trajectory ToTrajectory(const std::vector<BackendState>& states) {
  Trajectory t;
  for (const BackendState& s : states) {
    TrajectoryState ts;
    ts.t_ns = s.t_ns;
    ts.T_w_b = s.T_w_b;
    t.states.push_back(ts);
  }
  return t;
}

// RMS over frames of |estimate - gt| for the bias block, after `skip_s` seconds.
void BiasErrors(const ReplayResult& r, const std::vector<BackendState>& est, double skip_s,
                double* gyro_rms, double* accel_rms) {
  double sg = 0, sa = 0;
  int n = 0;
  const int64_t t0 = r.frames.front().gt.t_ns;
  for (size_t i = 0; i < r.frames.size(); ++i) {
    const TrajectoryState& g = r.frames[i].gt;
    if (!g.gyro_bias_rad_s || !g.accel_bias_m_s2) continue;
    if ((g.t_ns - t0) * 1e-9 < skip_s) continue;
    sg += (est[i].bias.gyro - *g.gyro_bias_rad_s).squaredNorm();
    sa += (est[i].bias.accel - *g.accel_bias_m_s2).squaredNorm();
    ++n;
  }
  *gyro_rms = n ? std::sqrt(sg / n) : NAN;
  *accel_rms = n ? std::sqrt(sa / n) : NAN;
}

void RunMonteCarlo(const ReplayArgs& a, const ReplayOptions& options) {
  std::filesystem::create_directories(a.out_dir);
  const NeesStudy s = RunNeesStudy(a.monte_carlo, a.duration_s, options, a.seed);
  std::ofstream csv(a.out_dir + "/nees.csv");
  csv << "# run,nees (final state, dim " << s.dim << ")\n";
  for (size_t i = 0; i < s.nees.size(); ++i) csv << i << "," << Num(s.nees[i]) << "\n";
  std::ofstream(a.out_dir + "/options.yaml") << ReplayOptionsToYaml(options);
  std::ostringstream out;
  out << "runs: " << s.runs << "\nduration_s: " << a.duration_s << "\nstate_dim: " << s.dim
      << "\nmean_nees: " << Num(s.mean_nees) << "\nmean_nees_95_lower: " << Num(s.lower95)
      << "\nmean_nees_95_upper: " << Num(s.upper95) << "\nmean_nees_inside_95: "
      << (s.mean_nees >= s.lower95 && s.mean_nees <= s.upper95 ? "true" : "false")
      << "\nrun_chi2_95_interval: [" << Num(s.run_lower95) << ", " << Num(s.run_upper95) << "]"
      << "\nfraction_runs_inside_95: " << Num(s.fraction_runs_inside)
      << "\nmean_nees_pose_6dof: " << Num(s.mean_nees_pose) << "  # 95%: [" << Num(s.pose_lower95)
      << ", " << Num(s.pose_upper95) << "]"
      << "\nmean_nees_position_3dof: " << Num(s.mean_nees_position) << "  # 95%: ["
      << Num(s.position_lower95) << ", " << Num(s.position_upper95) << "]"
      << "\nmean_final_position_error_m: " << Num(s.mean_position_error_m) << "\n";
  std::ofstream(a.out_dir + "/summary.yaml") << out.str();
  std::cout << out.str();
}

// Flags given on the command line override the --config file, which overrides the defaults.
struct GivenFlags {
  std::set<std::string> names;
  bool has(const std::string& n) const { return names.count(n) > 0; }
};

// Order of precedence (later wins): defaults, the EuRoC sensor files (T_b_c, IMU noise;
// found next to --imu or given), the keys present in --config, the flags given.
void RunReplayCommand(const ReplayArgs& a, const GivenFlags& given) {
  ReplayOptions options;
  std::string cam_yaml = a.cam_yaml, imu_yaml = a.imu_yaml;
  auto apply_cam = [&](const std::string& path) {
    options.backend.T_b_c = LoadEurocCameraYaml(path).T_b_c;
  };
  auto apply_imu = [&](const std::string& path) {
    const ImuParams p = LoadImuParamsFromEurocSensorYaml(path);
    options.backend.imu.gyro_noise_density = p.gyro_noise_density;
    options.backend.imu.accel_noise_density = p.accel_noise_density;
    options.backend.imu.gyro_random_walk = p.gyro_random_walk;
    options.backend.imu.accel_random_walk = p.accel_random_walk;
  };
  if (a.monte_carlo <= 0) {
    if (a.imu_path.empty() || a.gt_path.empty()) {
      throw std::invalid_argument(
          "backend-replay: --imu and --gt are required (or --monte-carlo N)");
    }
    // EuRoC layout mav0/imu0/data.csv -> mav0/cam0/sensor.yaml, mav0/imu0/sensor.yaml.
    const std::filesystem::path imu_dir = std::filesystem::path(a.imu_path).parent_path();
    if (cam_yaml.empty() && std::filesystem::exists(imu_dir / "../cam0/sensor.yaml")) {
      cam_yaml = (imu_dir / "../cam0/sensor.yaml").string();
    }
    if (imu_yaml.empty() && std::filesystem::exists(imu_dir / "sensor.yaml")) {
      imu_yaml = (imu_dir / "sensor.yaml").string();
    }
    if (!cam_yaml.empty()) {
      apply_cam(cam_yaml);
    } else {
      std::cerr << "backend-replay: no camera sensor.yaml (--cam-yaml); T_b_c = identity\n";
    }
    if (!imu_yaml.empty()) apply_imu(imu_yaml);
  }
  if (!a.config.empty()) {
    const YAML::Node root = LoadYamlFile(a.config);
    if (root["backend"]) {
      ApplyReplayOptions(root, a.config, &options);
    } else {
      ApplyBackendOptions(root, a.config, &options.backend);
    }
    if (!a.cam_yaml.empty()) apply_cam(a.cam_yaml);  // explicit flags win over the file
    if (!a.imu_yaml.empty()) apply_imu(a.imu_yaml);
  }
  auto set = [&](const char* flag, auto value, auto* field) {
    if (a.config.empty() || given.has(flag)) *field = value;
  };
  set("--sigma-t", a.sigma_t, &options.sigma_t_m);
  set("--sigma-r-deg", a.sigma_r_deg * M_PI / 180.0, &options.sigma_r_rad);
  set("--seed", a.seed, &options.seed);
  set("--camera-rate", a.camera_rate_hz, &options.camera_rate_hz);
  set("--init-bias-from-gt", a.init_bias_from_gt, &options.init_bias_from_gt);
  set("--no-imu", !a.no_imu, &options.backend.use_imu);
  set("--batch", a.batch, &options.backend.batch);
  set("--kf-every", a.kf_every, &options.backend.max_frames_per_keyframe);
  set("--info-scale", a.info_scale, &options.backend.relative_pose.information_scale);
  set("--no-fej", !a.no_fej, &options.backend.first_estimate_jacobians);
  if (a.monte_carlo > 0) {
    ValidateBackendOptions(options.backend);
    RunMonteCarlo(a, options);
    return;
  }
  set("--imu-noise-inflation", a.imu_inflation, &options.backend.imu.gyro_noise_inflation);
  set("--imu-noise-inflation", a.imu_inflation, &options.backend.imu.accel_noise_inflation);
  ValidateBackendOptions(options.backend);
  const std::vector<ImuSample> imu = ReadImuCsv(a.imu_path);
  const Trajectory gt = ReadTrajectory(a.gt_path);
  std::filesystem::create_directories(a.out_dir);
  std::ofstream(a.out_dir + "/options.yaml")
      << "# dvio backend-replay inputs (recorded; --config ignores them)\nimu: " << a.imu_path
      << "\ngt: " << a.gt_path << "\ncam_yaml: " << (cam_yaml.empty() ? "none" : cam_yaml)
      << "\nimu_yaml: " << (imu_yaml.empty() ? "none" : imu_yaml) << "\n"
      << ReplayOptionsToYaml(options);
  const std::string online_name = a.batch ? "/trajectory_online.txt" : "/trajectory.txt";
  std::ofstream online(a.out_dir + online_name);
  if (!online) throw std::runtime_error("backend-replay: cannot write " + a.out_dir + online_name);
  online << "# t[s] tx ty tz qx qy qz qw (body frame, dvio backend-replay)\n";
  size_t count = 0;
  const ReplayResult r = RunReplay(imu, gt, options, [&](const ReplayFrame& f) {
    online << FormatTumLine(f.estimate.t_ns, f.estimate.T_w_b) << "\n";
    online.flush();
    if (++count % 500 == 0) std::cerr << "backend-replay: " << count << " frames\r";
  });
  std::cerr << "\n";
  std::vector<BackendState> est;
  for (const ReplayFrame& f : r.frames) est.push_back(f.estimate);
  if (a.batch) {
    est = r.batch;
    WriteTumTrajectory(a.out_dir + "/trajectory.txt", [&] {
      std::vector<TrajectoryState> v;
      for (const BackendState& s : est) v.push_back(TrajectoryState{s.t_ns, s.T_w_b, {}, {}, {}});
      return v;
    }());
    std::cout << r.batch_report << "\n";
  }
  std::ofstream biases(a.out_dir + "/biases.csv");
  biases << "# t_ns,est_bg_x,est_bg_y,est_bg_z,est_ba_x,est_ba_y,est_ba_z,gt_bg_x,gt_bg_y,gt_bg_z,"
            "gt_ba_x,gt_ba_y,gt_ba_z\n";
  biases.precision(10);
  for (size_t i = 0; i < est.size(); ++i) {
    const TrajectoryState& g = r.frames[i].gt;
    biases << est[i].t_ns;
    for (int k = 0; k < 3; ++k) biases << "," << est[i].bias.gyro(k);
    for (int k = 0; k < 3; ++k) biases << "," << est[i].bias.accel(k);
    for (int k = 0; k < 3; ++k)
      biases << "," << (g.gyro_bias_rad_s ? (*g.gyro_bias_rad_s)(k) : NAN);
    for (int k = 0; k < 3; ++k)
      biases << "," << (g.accel_bias_m_s2 ? (*g.accel_bias_m_s2)(k) : NAN);
    biases << "\n";
  }
  double us_sum = 0, us_max = 0;
  for (const ReplayFrame& f : r.frames) {
    us_sum += f.update_us;
    us_max = std::max(us_max, f.update_us);
  }
  const EvaluationResult ev = EvaluateTrajectory(gt, ToTrajectory(est));
  double gyro_rms = NAN, accel_rms = NAN;
  if (!a.no_imu) BiasErrors(r, est, 10.0, &gyro_rms, &accel_rms);
  const double duration_s = (r.frames.back().gt.t_ns - r.frames.front().gt.t_ns) * 1e-9;
  std::ostringstream s;
  s << "frames: " << r.frames.size() << "\nduration_s: " << Num(duration_s)
    << "\nmode: " << (a.batch ? "batch" : "window") << (a.no_imu ? "_no_imu" : "")
    << "\nfront_marginalizations: " << r.front_marginalizations
    << "\nback_marginalizations: " << r.back_marginalizations << "\nwarnings: " << r.warnings
    << "\nmean_update_us: " << Num(us_sum / std::max<size_t>(1, r.frames.size() - 1))
    << "\nmax_update_us: " << Num(us_max) << "\nate_rot_deg_rmse: " << Num(ev.ate_rot_deg.rmse)
    << "\ngyro_bias_rms_error_after_10s: " << Num(gyro_rms)
    << "\naccel_bias_rms_error_after_10s: " << Num(accel_rms) << "\nfinal_gyro_bias: ["
    << est.back().bias.gyro.transpose() << "]"
    << "\nfinal_accel_bias: [" << est.back().bias.accel.transpose() << "]"
    << "\nate_rmse_m: " << Num(ev.ate_m.rmse) << "\n";
  std::ofstream(a.out_dir + "/summary.yaml") << s.str();
  std::cout << s.str();
}

}  // namespace

void RegisterBackendReplayCommand(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "backend-replay",
      "Run the sliding-window VIO backend on real IMU data with a simulated tracking frontend "
      "(relative poses from ground truth plus seeded noise), or --monte-carlo N NEES runs");
  cmd->add_option("--imu", args->imu_path, "EuRoC ASL IMU csv (mav0/imu0/data.csv)");
  cmd->add_option("--gt", args->gt_path, "ground truth (ASL csv with velocity/biases, or TUM)");
  cmd->add_option("--out", args->out_dir, "output directory")->required();
  cmd->add_option("--sigma-t", args->sigma_t, "simulated tracker translation noise [m]")
      ->capture_default_str();
  cmd->add_option("--sigma-r-deg", args->sigma_r_deg, "simulated tracker rotation noise [deg]")
      ->capture_default_str();
  cmd->add_option("--kf-every", args->kf_every,
                  "force a new keyframe at least every N frames (0: distance policy only)")
      ->capture_default_str();
  cmd->add_flag("--no-imu", args->no_imu, "pose-only window: relative-pose factors alone");
  cmd->add_flag("--batch", args->batch,
                "no marginalization: keep every state, solve the full problem at the end");
  cmd->add_flag("--init-bias-from-gt", args->init_bias_from_gt,
                "start biases at the ground truth's (default zero)");
  cmd->add_option("--seed", args->seed, "measurement noise seed")->capture_default_str();
  cmd->add_option("--camera-rate", args->camera_rate_hz,
                  "frame rate taken from the ground truth [Hz]")
      ->capture_default_str();
  cmd->add_option("--info-scale", args->info_scale, "relative-pose information scale [-]")
      ->capture_default_str();
  cmd->add_option("--imu-noise-inflation", args->imu_inflation,
                  "multiplies the IMU white-noise densities (ImuParams::*_noise_inflation) [-]")
      ->capture_default_str();
  cmd->add_flag("--no-fej", args->no_fej,
                "ablation: only the marginal prior keeps first-estimate Jacobians");
  cmd->add_option("--config", args->config,
                  "replay/backend options YAML (e.g. a previous run's options.yaml); flags given "
                  "on the command line override it");
  AddPrintConfigFlag(cmd, [] { return ReplayOptionsToYaml(ReplayOptions()); });
  cmd->add_option("--cam-yaml", args->cam_yaml,
                  "EuRoC cam0 sensor.yaml for T_b_c (default: next to the IMU folder)");
  cmd->add_option("--imu-yaml", args->imu_yaml,
                  "EuRoC imu0 sensor.yaml (default: in the IMU folder)");
  cmd->add_option("--monte-carlo", args->monte_carlo,
                  "run N synthetic Monte-Carlo runs and report NEES (ignores --imu/--gt)");
  cmd->add_option("--duration", args->duration_s, "Monte-Carlo run length [s]")
      ->capture_default_str();
  cmd->callback([args, cmd] {
    GivenFlags given;
    for (const CLI::Option* opt : cmd->get_options()) {
      if (opt->count() > 0) given.names.insert(opt->get_name());
    }
    RunReplayCommand(*args, given);
  });
}

}  // namespace dvio::app
