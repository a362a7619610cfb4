// YAML load/save of every backend tunable (BackendOptions, backend/sliding_window.h, and
// the replay's ReplayOptions, backend/replay.h), from their field lists (config/options.h):
// load and save cannot drift apart, and a round trip reproduces the options exactly.
// Layout of a backend options file (every key optional; `dvio backend-replay
// --print-config` writes it with the defaults, units and rules):
//   num_recent_frames: 2
//   ...
//   relative_pose: {information_scale: 1, min_eigenvalue: 1e-09}
//   imu: {gyro_noise_density: ..., scheme: midpoint, gravity_w: [0, 0, -9.81], ...}
//   T_b_c: [tx, ty, tz, qx, qy, qz, qw]    # camera in body [m], unit quaternion
// A replay options file (what `dvio backend-replay` writes as options.yaml) has the replay
// keys (sigma_t_m, sigma_r_rad or sigma_r_deg, seed, camera_rate_hz, init_bias_from_gt,
// perturb_initial_state) at the root and the backend options under `backend:`; the
// recorded inputs (imu, gt, cam_yaml, imu_yaml) are accepted and ignored (the command line
// names the inputs).
// An unknown key, a value of the wrong type or shape, or options that fail validation throw
// ParseError naming the file, the line and the key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "dvio/backend/replay.h"
#include "dvio/backend/sliding_window.h"

namespace dvio {

// Applies the keys present in `root` (parsed from `path`, for messages) over `options`.
void ApplyBackendOptions(const YAML::Node& root, const std::string& path, BackendOptions* options);
// Loads a backend options file; a file with a `backend:` section (a replay options.yaml)
// is read from that section.
BackendOptions LoadBackendOptions(const std::string& path);
// Documented YAML of the options (loading it gives the same options).
std::string BackendOptionsToYaml(const BackendOptions& options);

void ApplyReplayOptions(const YAML::Node& root, const std::string& path, ReplayOptions* options);
ReplayOptions LoadReplayOptions(const std::string& path);
std::string ReplayOptionsToYaml(const ReplayOptions& options);

}  // namespace dvio
