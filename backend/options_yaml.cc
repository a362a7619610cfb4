// YAML load/save of the backend and replay options (see options_yaml.h).
#include "dvio/backend/options_yaml.h"

#include <cmath>

#include "dvio/config/options_yaml.h"

namespace dvio {

void ApplyBackendOptions(const YAML::Node& root, const std::string& path, BackendOptions* o) {
  ApplyOptionsYaml(root, path, o);
}

BackendOptions LoadBackendOptions(const std::string& path) {
  const YAML::Node root = ParseYamlFile(path);
  BackendOptions o;
  ApplyBackendOptions(root.IsMap() && root["backend"] ? root["backend"] : root, path, &o);
  return o;
}

std::string BackendOptionsToYaml(const BackendOptions& options) {
  return OptionsToYaml(options, "dvio backend window options (backend/sliding_window.h, backend/options_yaml.h)");
}

void ApplyReplayOptions(const YAML::Node& root, const std::string& path, ReplayOptions* o) {
  ReplayOptions read = *o;
  // sigma_r_deg: the command line's unit, accepted in place of sigma_r_rad.
  const YAML::Node deg = root && root.IsMap() ? root["sigma_r_deg"] : YAML::Node();
  ApplyOptionsYaml(root, path, &read, {"sigma_r_deg", "imu", "gt", "cam_yaml", "imu_yaml"});
  if (deg) {
    const int line = deg.Mark().line + 1;
    if (root["sigma_r_rad"]) throw ParseError(path, line, "sigma_r_deg", "give sigma_r_deg or sigma_r_rad, not both");
    double value = 0;
    if (!deg.IsScalar() || !YAML::convert<double>::decode(deg, value) || !std::isfinite(value) || !(value > 0)) {
      throw ParseError(path, line, "sigma_r_deg", "must be a finite number > 0");
    }
    read.sigma_r_rad = value * M_PI / 180.0;
  }
  *o = read;
}

ReplayOptions LoadReplayOptions(const std::string& path) {
  const YAML::Node root = ParseYamlFile(path);
  ReplayOptions o;
  if (root.IsMap() && root["backend"]) {
    ApplyReplayOptions(root, path, &o);
  } else {
    ApplyBackendOptions(root, path, &o.backend);  // a plain backend options file
  }
  return o;
}

std::string ReplayOptionsToYaml(const ReplayOptions& options) {
  return OptionsToYaml(options, "dvio backend-replay options (backend/replay.h, backend/options_yaml.h)");
}

}  // namespace dvio
