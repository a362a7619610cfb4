// YAML load/save of every frontend tunable (VisualOdometryOptions and the options structs
// it holds). One field list (VisitVoOptions) serves loading and writing, so the two cannot
// drift apart. Layout:
//   vo: {pyramid_levels: 5, ...}
//   selector: {...}  tracker: {...}  immature: {...}  initializer: {...}  keyframes: {...}
// Every key is optional (defaults documented in the structs); an unknown section or key,
// or a value of the wrong type, throws std::runtime_error naming the file, line and key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "dvio/frontend/visual_odometry.h"

namespace dvio {

VisualOdometryOptions LoadVisualOdometryOptions(const std::string& path);
// Applies the keys present in `root` (parsed from `path`, for messages) over `options`.
void ApplyVisualOdometryOptions(const YAML::Node& root, const std::string& path,
                                VisualOdometryOptions* options);
YAML::Node VisualOdometryOptionsToYaml(const VisualOdometryOptions& options);

}  // namespace dvio
