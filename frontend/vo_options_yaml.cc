// YAML load/save of the frontend options (see vo_options_yaml.h).
#include "dvio/frontend/vo_options_yaml.h"

#include "dvio/config/options_yaml.h"

namespace dvio {

void ApplyVisualOdometryOptions(const YAML::Node& root, const std::string& path, VisualOdometryOptions* o) {
  ApplyOptionsYaml(root, path, o);
}

VisualOdometryOptions LoadVisualOdometryOptions(const std::string& path) {
  return LoadOptionsFile<VisualOdometryOptions>(path);
}

std::string VisualOdometryOptionsToYaml(const VisualOdometryOptions& options) { return OptionsToYaml(options); }

}  // namespace dvio
