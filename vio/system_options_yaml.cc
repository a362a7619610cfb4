#include "dvio/vio/system_options_yaml.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <sstream>
#include <type_traits>

#include "dvio/backend/options_yaml.h"
#include "dvio/frontend/vo_options_yaml.h"
#include "dvio/io/calibration.h"
#include "dvio/io/text_parsing.h"

namespace dvio {
namespace {

template <typename Options, typename F>
void VisitVioScalars(Options& o, F&& f) {
  f("imu_prediction", o.imu_prediction, "IMU-predicted pose as the tracker's start");
  f("tracking_factor", o.tracking_factor, "dense-tracking factor into the backend");
  f("pose_feedback", o.pose_feedback, "backend pose into the frontend: relative, absolute or none");
  f("max_imu_only_s", o.max_imu_only_s, "IMU-only bridge of a tracking loss [s]");
  f("reinit_min_baseline_m", o.reinit_min_baseline_m, "re-initialization scale from the IMU above this baseline [m]");
  f("imu_scale_keyframes", o.imu_scale_keyframes, "keyframes summed in the visual-vs-IMU scale check [keyframes]");
  f("imu_scale_min_path_m", o.imu_scale_min_path_m, "the scale check needs this much visual path [m]");
  f("max_imu_scale_error", o.max_imu_scale_error, "flag imu_scale when |log ratio| exceeds log(1 + this) [-]");
  f("static_window_s", o.init.static_window_s, "static start test window [s]");
  f("static_accel_std", o.init.static_accel_std, "[m/s^2]");
  f("static_gyro_std", o.init.static_gyro_std, "[rad/s]");
  f("static_gravity_tolerance", o.init.static_gravity_tolerance, "[m/s^2]");
  f("static_mean_accel_change", o.init.static_mean_accel_change, "[m/s^2]");
  f("static_mean_gyro_change", o.init.static_mean_gyro_change, "[rad/s]");
  f("static_min_duration_s", o.init.static_min_duration_s, "[s]");
  f("min_window_s", o.init.min_window_s, "alignment: first attempt after this much tracking [s]");
  f("retry_interval_s", o.init.retry_interval_s, "[s]");
  f("max_window_s", o.init.max_window_s, "[s]");
  f("pair_interval_s", o.init.pair_interval_s, "[s]");
  f("max_gravity_norm_error", o.init.max_gravity_norm_error, "[-]");
  f("max_scale_rel_sigma", o.init.max_scale_rel_sigma, "[-]");
  f("estimate_accel_bias", o.init.estimate_accel_bias, "accel bias in the alignment");
  f("max_condition_number", o.init.max_condition_number, "[-]");
}

int LineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

}  // namespace

void ApplySystemOptionsFile(const std::string& path, SystemOptions* options) {
  ApplySystemOptionsYaml(LoadYamlFile(path), path, options);
}

void ApplySystemOptions(std::istream& in, const std::string& name, SystemOptions* options) {
  ApplySystemOptionsYaml(LoadYamlText(ReadTextStream(in), name), name, options);
}

void ApplySystemOptionsYaml(const YAML::Node& root, const std::string& path, SystemOptions* options) {
  if (!root.IsMap()) throw ParseError(path, LineOf(root), "options must be a YAML map");
  YAML::Node frontend = YAML::Clone(root);
  if (root["backend"]) {
    ApplyBackendOptions(root["backend"], path, &options->backend);
    frontend.remove("backend");
  }
  if (const YAML::Node vio = root["vio"]) {
    if (!vio.IsMap()) throw ParseError(path, LineOf(vio), "key 'vio': expected a map");
    for (const auto& kv : vio) {
      const std::string key = kv.first.as<std::string>();
      bool found = false;
      VisitVioScalars(*options, [&](const char* name, auto& field, const char*) {
        if (key != name) return;
        found = true;
        using T = std::decay_t<decltype(field)>;
        try {
          field = kv.second.as<T>();
        } catch (const YAML::Exception&) {
          throw ParseError(path, LineOf(kv.second), "key 'vio." + key + "': wrong value type");
        }
        if constexpr (std::is_floating_point_v<T>) {
          if (!std::isfinite(field)) throw ParseError(path, LineOf(kv.second), "key 'vio." + key + "': not finite");
        }
      });
      if (!found) throw ParseError(path, LineOf(kv.first), "unknown key 'vio." + key + "'");
    }
    frontend.remove("vio");
  }
  ApplyVisualOdometryOptions(frontend, path, &options->frontend);
  try {
    ValidateSystemOptions(*options);
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
}

std::string SystemOptionsToYaml(const SystemOptions& options) {
  std::ostringstream os;
  os << VisualOdometryOptionsToYaml(options.frontend);
  if (options.mode != "vio") return os.str();
  os << "\nbackend:\n";
  std::istringstream backend(BackendOptionsToYaml(options.backend));
  std::string line;
  while (std::getline(backend, line)) os << (line.empty() ? "" : "  " + line) << "\n";
  os << "vio:\n";
  VisitVioScalars(options, [&](const char* name, const auto& field, const char* comment) {
    std::ostringstream v;
    v.precision(17);
    if constexpr (std::is_same_v<std::decay_t<decltype(field)>, bool>) {
      v << (field ? "true" : "false");
    } else if constexpr (std::is_same_v<std::decay_t<decltype(field)>, std::string>) {
      v << "\"" << field << "\"";
    } else {
      v << field;
    }
    os << "  " << name << ": " << v.str() << "  # " << comment << "\n";
  });
  return os.str();
}

}  // namespace dvio
