// YAML load/save of every frontend tunable (VisualOdometryOptions and the options structs
// it holds), from their field lists (config/options.h). Layout:
//   vo: {pyramid_levels: 5, ...}
//   selector: {...}  tracker: {...}  immature: {...}  initializer: {...}  keyframes: {...}
//   ba: {...}  health: {...}
// Every key is optional (`dvio run --mode vo --print-config` writes the defaults with their
// units and rules); an unknown section or key, a value of the wrong type or outside its rule
// throws ParseError naming the file, line and key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "dvio/frontend/visual_odometry.h"

namespace dvio {

VisualOdometryOptions LoadVisualOdometryOptions(const std::string& path);
// Applies the keys present in `root` (parsed from `path`, for messages) over `options`.
void ApplyVisualOdometryOptions(const YAML::Node& root, const std::string& path,
                                VisualOdometryOptions* options);
// The documented YAML (loading it gives the same options).
std::string VisualOdometryOptionsToYaml(const VisualOdometryOptions& options);

}  // namespace dvio
