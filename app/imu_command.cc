// `dvio imu`: IMU dead reckoning against ground truth, and the real-data consistency
// tables of factors/imu_consistency.h (Forster et al. T-RO 2017 preintegration).
//
//   dvio imu --imu IMU.csv --gt GT --from T0_NS --duration S [--tables] ...
// Dead reckoning starts from the first ground-truth state at or after T0 (pose, velocity,
// and the ground-truth biases where the file has them, else zero; velocity by central
// differences where it has none), integrates the IMU to the ground-truth state nearest to
// T0 + S, and prints the errors there. The last line is `position_error_m: <value>`.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "app/commands.h"
#include "dvio/benchmarks/harness/imu_consistency.h"
#include "dvio/factors/imu_params.h"
#include "dvio/factors/imu_preintegration.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"
#include "dvio/io/imu_params_io.h"

namespace dvio::app {
namespace {

struct ImuCommandOptions {
  std::string imu_path;
  std::string gt_path;
  int64_t from_ns = 0;         // 0: the first ground-truth state covered by the IMU
  double duration_s = 1.0;
  std::string sensor_yaml;     // EuRoC imu0/sensor.yaml
  std::string kalibr_yaml;     // Kalibr imu.yaml
  std::string options_yaml;    // dvio ImuParams YAML
  std::string scheme;          // euler | midpoint (overrides)
  double max_gap_ms = -1.0;    // < 0: ImuParams default
  bool tables = false;
  std::string params_out;
  bool allow_short_span = false;      // a span the data does not cover: warn instead of fail
  bool allow_float_notation = false;  // timestamps.allow_float_notation for both files
  double span_tolerance_ms = 50.0;    // the end state may be this far from --from + --duration
};

void Run(const ImuCommandOptions& o) {
  ImuParams params;
  if (!o.options_yaml.empty()) params = LoadImuParams(o.options_yaml);
  if (!o.sensor_yaml.empty() && !o.kalibr_yaml.empty()) {
    throw std::invalid_argument("imu: give --sensor-yaml or --kalibr-yaml, not both");
  }
  if (!o.sensor_yaml.empty() || !o.kalibr_yaml.empty()) {
    const ImuParams noise = o.sensor_yaml.empty() ? LoadImuParamsFromKalibrYaml(o.kalibr_yaml)
                                                  : LoadImuParamsFromEurocSensorYaml(o.sensor_yaml);
    params.gyro_noise_density = noise.gyro_noise_density;
    params.accel_noise_density = noise.accel_noise_density;
    params.gyro_random_walk = noise.gyro_random_walk;
    params.accel_random_walk = noise.accel_random_walk;
    params.rate_hz = noise.rate_hz;
  }
  if (!o.scheme.empty()) params.scheme = ParseImuIntegrationScheme(o.scheme);
  if (o.max_gap_ms >= 0.0) params.max_sample_gap_ns = static_cast<int64_t>(std::llround(o.max_gap_ms * 1e6));
  params.Validate();
  if (!(o.duration_s > 0.0 && std::isfinite(o.duration_s))) {
    throw std::invalid_argument("imu: --duration must be > 0 s");
  }

  ImuReadOptions read;
  read.max_gap_ns = params.max_sample_gap_ns;
  read.timestamps.allow_float_notation = o.allow_float_notation;
  const std::vector<ImuSample> imu = ReadImuCsv(o.imu_path, read);
  TrajectoryReadOptions gt_read;
  gt_read.timestamps.allow_float_notation = o.allow_float_notation;
  const Trajectory gt = ReadTrajectory(o.gt_path, gt_read);
  std::cout << "imu: " << imu.size() << " samples [" << imu.front().t_ns << ", " << imu.back().t_ns << "] ns from "
            << o.imu_path << "\n"
            << "ground_truth: " << gt.states.size() << " states (" << TrajectoryFormatName(gt.format) << ") from "
            << o.gt_path << "\n"
            << "scheme: " << ImuIntegrationSchemeName(params.scheme) << "\n";
  if (!o.params_out.empty()) {
    std::FILE* f = std::fopen(o.params_out.c_str(), "w");
    if (!f) throw std::runtime_error("imu: cannot write " + o.params_out);
    const std::string yaml = ImuParamsToYaml(params);
    std::fwrite(yaml.data(), 1, yaml.size(), f);
    std::fclose(f);
  }

  if (o.tables) {
    if (gt.HasVelocityAndBiases()) {
      std::cout << "\nconsistency (ImuFactor residual at ground-truth states, ground-truth bias):\n"
                << FormatConsistencyTable(EvaluateImuConsistency(imu, gt, params));
    } else {
      std::cout << "\nconsistency: skipped (ground truth has no velocity/biases)\n";
    }
    std::cout << "\ndead reckoning (starts every 1 s):\n" << FormatDeadReckoningTable(EvaluateDeadReckoning(imu, gt, params))
              << "\n";
  }

  // Start: first ground-truth state at or after --from that the IMU covers.
  const auto& st = gt.states;
  size_t k0 = 0;
  while (k0 < st.size() && (st[k0].t_ns < o.from_ns || st[k0].t_ns < imu.front().t_ns)) ++k0;
  if (k0 >= st.size()) {
    throw std::invalid_argument("imu: no ground-truth state at or after --from " + std::to_string(o.from_ns) +
                                " ns covered by the IMU");
  }
  const int64_t target = st[k0].t_ns + static_cast<int64_t>(std::llround(o.duration_s * 1e9));
  size_t k1 = k0 + 1;
  while (k1 + 1 < st.size() && std::llabs(st[k1 + 1].t_ns - target) <= std::llabs(st[k1].t_ns - target)) ++k1;
  // The span must be the one asked for (issue 19): an end state far from the target (the
  // data ends early, or a hole in the ground truth) is an error, or with --allow-short-span
  // a warning on stderr and a `span_shortened:` line.
  while (k1 > k0 + 1 && st[k1].t_ns > imu.back().t_ns) --k1;
  if (k1 >= st.size() || k1 <= k0 || st[k1].t_ns > imu.back().t_ns) {
    throw std::invalid_argument("imu: ground truth/IMU end before --from + --duration (" + std::to_string(target) +
                                " ns)");
  }
  const int64_t tolerance_ns = static_cast<int64_t>(std::llround(o.span_tolerance_ms * 1e6));
  std::string shortened;
  if (std::llabs(st[k1].t_ns - target) > tolerance_ns) {
    shortened = "the data covers " + std::to_string(1e-9 * static_cast<double>(st[k1].t_ns - st[k0].t_ns)) +
                " s from the start state, not the " + std::to_string(o.duration_s) + " s asked (nearest state to " +
                std::to_string(target) + " ns is " + std::to_string(st[k1].t_ns) + " ns; IMU ends " +
                std::to_string(imu.back().t_ns) + ", ground truth " + std::to_string(st.back().t_ns) + ")";
    if (!o.allow_short_span) throw std::invalid_argument("imu: " + shortened + "; pass --allow-short-span to accept");
    std::cerr << "warning: imu: " << shortened << "\n";
  }
  const bool has_bias = st[k0].gyro_bias_rad_s && st[k0].accel_bias_m_s2;
  const ImuBias bias = GroundTruthBias(st[k0]);
  const ImuPreintegration pim = ImuPreintegration::Integrate(params, bias, imu, st[k0].t_ns, st[k1].t_ns, o.imu_path);
  const NavState pred = pim.Predict(GroundTruthNavState(gt, k0), bias);
  const NavState truth = GroundTruthNavState(gt, k1);
  const double rot_err_deg = (pred.R_w_b.inverse() * truth.R_w_b).Log().norm() * 180.0 / M_PI;
  const double vel_err = (pred.v_w_b - truth.v_w_b).norm();
  const double pos_err = (pred.p_w_b - truth.p_w_b).norm();
  std::printf("start_t_ns: %lld\nend_t_ns: %lld\nduration_s: %.6f\nsamples_integrated: %d\n",
              static_cast<long long>(st[k0].t_ns), static_cast<long long>(st[k1].t_ns), pim.dt(), pim.num_steps());
  std::printf("bias: %s gyro [%.6g %.6g %.6g] accel [%.6g %.6g %.6g]\n", has_bias ? "ground truth" : "zero (none in file)",
              bias.gyro.x(), bias.gyro.y(), bias.gyro.z(), bias.accel.x(), bias.accel.y(), bias.accel.z());
  std::printf("predicted_position_m: %.6f %.6f %.6f\nground_truth_position_m: %.6f %.6f %.6f\n", pred.p_w_b.x(),
              pred.p_w_b.y(), pred.p_w_b.z(), truth.p_w_b.x(), truth.p_w_b.y(), truth.p_w_b.z());
  if (!shortened.empty()) std::printf("span_shortened: %s\n", shortened.c_str());
  std::printf("velocity_error_m_s: %.6g\nrotation_error_deg: %.6g\nposition_error_m: %.6g\n", vel_err, rot_err_deg,
              pos_err);
}

}  // namespace

void RegisterImuCommand(CLI::App& app) {
  auto opts = std::make_shared<ImuCommandOptions>();
  auto* cmd = app.add_subcommand("imu", "IMU dead reckoning and preintegration consistency against ground truth");
  cmd->add_option("--imu", opts->imu_path, "EuRoC imu0/data.csv")->required()->check(CLI::ExistingFile);
  cmd->add_option("--gt", opts->gt_path, "ground truth: ASL csv (with v and biases), ASL pose or TUM")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--from", opts->from_ns, "start time [ns] (first ground-truth state at or after it)");
  cmd->add_option("--duration", opts->duration_s, "dead-reckoning duration [s]")->capture_default_str();
  cmd->add_option("--sensor-yaml", opts->sensor_yaml, "EuRoC imu0/sensor.yaml (noise densities)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--kalibr-yaml", opts->kalibr_yaml, "Kalibr imu.yaml (noise densities)")->check(CLI::ExistingFile);
  cmd->add_option("--params", opts->options_yaml, "dvio ImuParams YAML")->check(CLI::ExistingFile);
  cmd->add_option("--scheme", opts->scheme, "euler | midpoint (default: ImuParams, midpoint)");
  cmd->add_option("--max-gap-ms", opts->max_gap_ms, "largest allowed IMU sample gap [ms] (default 50)");
  cmd->add_flag("--tables", opts->tables, "print the consistency and dead-reckoning tables first");
  cmd->add_option("--params-out", opts->params_out, "write the ImuParams used as YAML");
  cmd->add_flag("--allow-short-span", opts->allow_short_span,
                "accept a span the data does not fully cover (warning + span_shortened: line) instead of an error");
  cmd->add_option("--span-tolerance-ms", opts->span_tolerance_ms,
                  "largest distance of the end state from --from + --duration [ms]")
      ->capture_default_str();
  cmd->add_flag("--allow-float-notation", opts->allow_float_notation,
                "accept integer-ns timestamps in floating-point notation (converted as written, with a warning)");
  cmd->callback([opts] { Run(*opts); });
}

}  // namespace dvio::app
