#include "dvio/vio/system_options_yaml.h"

#include "dvio/config/options_yaml.h"
#include "dvio/frontend/vo_options_yaml.h"

namespace dvio {

void ApplySystemOptionsFile(const std::string& path, SystemOptions* options) {
  ApplySystemOptionsYaml(ParseYamlFile(path), path, options);
}

void ApplySystemOptions(std::istream& in, const std::string& name, SystemOptions* options) {
  ApplySystemOptionsYaml(ParseYamlText(ReadStreamText(in), name), name, options);
}

void ApplySystemOptionsYaml(const YAML::Node& root, const std::string& path, SystemOptions* options) {
  if (!root || root.IsNull() || !root.IsMap()) {
    throw ParseError(path, root && root.Mark().line >= 0 ? root.Mark().line + 1 : 0, "options must be a YAML map");
  }
  ApplyOptionsYaml(root, path, options);
}

std::string SystemOptionsToYaml(const SystemOptions& options) {
  // Mode "vo": exactly the frontend's file (the run folders of VO runs keep their layout).
  if (options.mode != "vio") return VisualOdometryOptionsToYaml(options.frontend);
  return OptionsToYaml(options);
}

}  // namespace dvio
