// YAML load/save of every backend tunable (BackendOptions, backend/sliding_window.h, and
// the replay's ReplayOptions, backend/replay.h). One field list serves loading and
// writing, so the two cannot drift apart (a round trip reproduces the options exactly).
// Layout of a backend options file (every key optional; defaults documented in the
// structs):
//   num_recent_frames: 2
//   ...
//   T_b_c_translation: [x, y, z]           # camera in body [m]
//   T_b_c_quaternion_xyzw: [x, y, z, w]    # normalized on load
//   imu: {gyro_noise_density: ..., scheme: midpoint, gravity_w: [0, 0, -9.81], ...}
// A replay options file (what `dvio backend-replay` writes as options.yaml) has the replay
// keys (sigma_t_m, sigma_r_rad or sigma_r_deg, seed, camera_rate_hz, init_bias_from_gt,
// perturb_initial_state) at the root and
// the backend options under `backend:`; the recorded inputs (imu, gt, cam_yaml, imu_yaml)
// are accepted and ignored (the command line names the inputs).
// An unknown key, a value of the wrong type or shape, or options that fail validation throw
// ParseError (io/text_parsing.h) naming the file, the line and the key.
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
// Documented YAML of the options (precision 17: loading it gives the same options).
std::string BackendOptionsToYaml(const BackendOptions& options);

void ApplyReplayOptions(const YAML::Node& root, const std::string& path, ReplayOptions* options);
ReplayOptions LoadReplayOptions(const std::string& path);
std::string ReplayOptionsToYaml(const ReplayOptions& options);

}  // namespace dvio
