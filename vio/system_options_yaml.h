// YAML load/save of the System's options (vio/system.h): one file for `dvio run --config`
// and the run folder's options.yaml.
//   vo/selector/tracker/immature/initializer/keyframes/ba   the frontend (frontend/vo_options_yaml.h)
//   backend: {...}   the backend window (backend/options_yaml.h), vio only
//   vio: {imu_prediction, tracking_factor, max_imu_only_s, static_*, min_window_s, ...}
// In mode "vo" the file written is exactly the frontend's (unchanged run folders); a vo
// config file (frontend sections only) loads in either mode. Unknown keys throw ParseError
// naming the file, line and key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <istream>
#include <string>

#include "dvio/vio/system.h"

namespace dvio {

// Applies the file's keys over `options` (mode and pinhole size are not in the file).
void ApplySystemOptionsFile(const std::string& path, SystemOptions* options);
// The same from a stream (e.g. in-memory text); `name` stands for the file in messages.
void ApplySystemOptions(std::istream& in, const std::string& name, SystemOptions* options);
// ... and from a parsed YAML root (`path` for messages).
void ApplySystemOptionsYaml(const YAML::Node& root, const std::string& path, SystemOptions* options);
// The documented YAML (precision 17 for the backend: loading it gives the same options).
std::string SystemOptionsToYaml(const SystemOptions& options);

}  // namespace dvio
