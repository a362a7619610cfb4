// YAML load/save of the backend and replay options (see options_yaml.h).
#include "dvio/backend/options_yaml.h"

#include <cmath>
#include <cstdint>
#include <set>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "dvio/io/calibration.h"
#include "dvio/io/text_parsing.h"

namespace dvio {
namespace {

// Calls f(key, field&, comment) for every scalar backend tunable.
template <typename Options, typename F>
void VisitBackendScalars(Options& o, F&& f) {
  f("num_recent_frames", o.num_recent_frames, "regular frames besides the keyframe [states]");
  f("use_imu", o.use_imu, "false: pose-only window (--no-imu)");
  f("batch", o.batch, "also keep every factor and solve the full history (--batch)");
  f("first_estimate_jacobians", o.first_estimate_jacobians,
    "every factor on a marginal-prior variable linearized at its first estimate");
  f("front_translation_scale_m", o.front_translation_scale_m, "[m]");
  f("front_rotation_scale_rad", o.front_rotation_scale_rad, "[rad]");
  f("max_frames_per_keyframe", o.max_frames_per_keyframe, "[frames], 0 = no limit");
  f("external_keyframes", o.external_keyframes, "the caller decides keyframes (the vio System)");
  f("max_iterations", o.max_iterations, "Gauss-Newton iterations per update");
  f("step_tolerance", o.step_tolerance, "[tangent units]");
  f("relative_cost_tolerance", o.relative_cost_tolerance, "[-]");
  f("max_damping_attempts", o.max_damping_attempts, "damped retries of a non-descent step");
  f("initial_damping", o.initial_damping, "first lambda of a retry [-]");
  f("damping_factor", o.damping_factor, "lambda x this per retry, / this per accepted step [-]");
  f("acceptance_slack", o.acceptance_slack, "cost may rise by this (relative + absolute) [-]");
  f("min_step_max_norm", o.min_step_max_norm, "a rejected step below this is the minimum [tangent units]");
  f("relative_pose_huber", o.relative_pose_huber, "[sigma], 0 = none");
  f("imu_huber", o.imu_huber, "[sigma], 0 = none");
  f("relative_pose_information_scale", o.relative_pose.information_scale, "[-]");
  f("min_information_eigenvalue", o.relative_pose.min_eigenvalue, "[information units]");
  f("prior_rotation_sigma_rad", o.prior_rotation_sigma_rad, "[rad]");
  f("prior_position_sigma_m", o.prior_position_sigma_m, "[m]");
  f("prior_velocity_sigma_m_s", o.prior_velocity_sigma_m_s, "[m/s]");
  f("prior_gyro_bias_sigma", o.prior_gyro_bias_sigma, "[rad/s]");
  f("prior_accel_bias_sigma", o.prior_accel_bias_sigma, "[m/s^2]");
  f("fallback_rotation_sigma_rad", o.fallback_rotation_sigma_rad, "[rad/sqrt(s)]");
  f("fallback_position_sigma_m", o.fallback_position_sigma_m, "[m/sqrt(s)]");
  f("fallback_velocity_sigma_m_s", o.fallback_velocity_sigma_m_s, "[m/s/sqrt(s)]");
}

template <typename Options, typename F>
void VisitReplayScalars(Options& o, F&& f) {
  f("sigma_t_m", o.sigma_t_m, "simulated tracker translation noise [m]");
  f("sigma_r_rad", o.sigma_r_rad, "simulated tracker rotation noise [rad]");
  f("camera_rate_hz", o.camera_rate_hz, "[Hz]");
  f("seed", o.seed, "measurement noise seed");
  f("init_bias_from_gt", o.init_bias_from_gt, "start biases at the ground truth's");
  f("perturb_initial_state", o.perturb_initial_state, "draw the first state from its prior");
}

template <typename T>
std::string Format(const T& v) {
  std::ostringstream os;
  if constexpr (std::is_same_v<T, bool>) {
    os << (v ? "true" : "false");
  } else {
    os.precision(17);
    os << v;
  }
  return os.str();
}

int LineOf(const YAML::Node& node) { return node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

template <typename T>
void ReadField(const YAML::Node& v, const std::string& path, const std::string& key, T* field) {
  if (!v.IsScalar())
    throw ParseError(path, LineOf(v), "key '" + key + "': expected a scalar value");
  try {
    *field = v.as<T>();
  } catch (const YAML::Exception&) {
    throw ParseError(path, LineOf(v), "key '" + key + "': wrong value type ('" + v.Scalar() + "')");
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(*field)) throw ParseError(path, LineOf(v), "key '" + key + "': not finite");
  }
}

// Every key of the map `node` must be in `known` (or `ignored`).
void CheckKeys(const YAML::Node& node, const std::string& path, const std::string& prefix,
               const std::set<std::string>& known, const std::set<std::string>& ignored = {}) {
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (!known.count(key) && !ignored.count(key)) {
      throw ParseError(path, LineOf(kv.first), "unknown key '" + prefix + key + "'");
    }
  }
}

void ApplyImuParams(const YAML::Node& node, const std::string& path, ImuParams* p) {
  if (!node.IsMap()) throw ParseError(path, LineOf(node), "key 'imu': expected a map");
  std::set<std::string> known = {"gravity_w", "scheme"};
  VisitImuParamScalars(*p, [&](const char* key, auto&, const char*) { known.insert(key); });
  CheckKeys(node, path, "imu.", known);
  VisitImuParamScalars(*p, [&](const char* key, auto& field, const char*) {
    if (node[key]) ReadField(node[key], path, std::string("imu.") + key, &field);
  });
  if (node["gravity_w"]) {
    const std::vector<double> g = YamlDoubles(node, "gravity_w", path, 3);
    p->gravity_w = Eigen::Vector3d(g[0], g[1], g[2]);
  }
  if (node["scheme"]) {
    std::string name;
    ReadField(node["scheme"], path, "imu.scheme", &name);
    try {
      p->scheme = ParseImuIntegrationScheme(name);
    } catch (const std::exception& e) {
      throw ParseError(path, LineOf(node["scheme"]), std::string("key 'imu.scheme': ") + e.what());
    }
  }
}

std::string Indent(const std::string& text) {
  std::istringstream in(text);
  std::string out;
  for (std::string line; std::getline(in, line);) out += "  " + line + "\n";
  return out;
}

}  // namespace

void ApplyBackendOptions(const YAML::Node& root, const std::string& path, BackendOptions* o) {
  if (!root || root.IsNull()) return;
  if (!root.IsMap()) throw ParseError(path, LineOf(root), "backend options must be a YAML map");
  std::set<std::string> known = {"T_b_c_translation", "T_b_c_quaternion_xyzw", "imu"};
  VisitBackendScalars(*o, [&](const char* key, auto&, const char*) { known.insert(key); });
  CheckKeys(root, path, "", known);
  VisitBackendScalars(*o, [&](const char* key, auto& field, const char*) {
    if (root[key]) ReadField(root[key], path, key, &field);
  });
  Eigen::Vector3d t = o->T_b_c.translation();
  Eigen::Quaterniond q = o->T_b_c.rotation().quaternion();
  if (root["T_b_c_translation"]) {
    const std::vector<double> v = YamlDoubles(root, "T_b_c_translation", path, 3);
    t = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (root["T_b_c_quaternion_xyzw"]) {
    const std::vector<double> v = YamlDoubles(root, "T_b_c_quaternion_xyzw", path, 4);
    q = Eigen::Quaterniond(v[3], v[0], v[1], v[2]);
    if (!(std::abs(q.norm() - 1.0) < 1e-3)) {
      throw ParseError(
          path, LineOf(root["T_b_c_quaternion_xyzw"]),
          "key 'T_b_c_quaternion_xyzw': not a unit quaternion (norm " + Format(q.norm()) + ")");
    }
    q.normalize();
  }
  o->T_b_c = SE3(SO3(q), t);
  if (root["imu"]) ApplyImuParams(root["imu"], path, &o->imu);
  try {
    ValidateBackendOptions(*o);
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
}

BackendOptions LoadBackendOptions(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  BackendOptions o;
  ApplyBackendOptions(root["backend"] ? root["backend"] : root, path, &o);
  return o;
}

std::string BackendOptionsToYaml(const BackendOptions& options) {
  std::ostringstream os;
  os << "# dvio backend window options (backend/sliding_window.h, backend/options_yaml.h)\n";
  VisitBackendScalars(options, [&](const char* key, const auto& field, const char* comment) {
    os << key << ": " << Format(field) << "  # " << comment << "\n";
  });
  const Eigen::Vector3d t = options.T_b_c.translation();
  const Eigen::Quaterniond q = options.T_b_c.rotation().quaternion();
  os << "T_b_c_translation: [" << Format(t.x()) << ", " << Format(t.y()) << ", " << Format(t.z())
     << "]  # camera in body [m]\n"
     << "T_b_c_quaternion_xyzw: [" << Format(q.x()) << ", " << Format(q.y()) << ", "
     << Format(q.z()) << ", " << Format(q.w()) << "]\n"
     << "imu:\n";
  const ImuParams& p = options.imu;
  VisitImuParamScalars(p, [&](const char* key, const auto& field, const char* comment) {
    os << "  " << key << ": " << Format(field) << "  # " << comment << "\n";
  });
  os << "  gravity_w: [" << Format(p.gravity_w.x()) << ", " << Format(p.gravity_w.y()) << ", "
     << Format(p.gravity_w.z()) << "]  # [m/s^2]\n"
     << "  scheme: " << ImuIntegrationSchemeName(p.scheme) << "\n";
  return os.str();
}

void ApplyReplayOptions(const YAML::Node& root, const std::string& path, ReplayOptions* o) {
  if (!root || root.IsNull()) return;
  if (!root.IsMap()) throw ParseError(path, LineOf(root), "replay options must be a YAML map");
  std::set<std::string> known = {"sigma_r_deg", "backend"};
  VisitReplayScalars(*o, [&](const char* key, auto&, const char*) { known.insert(key); });
  CheckKeys(root, path, "", known, {"imu", "gt", "cam_yaml", "imu_yaml"});
  VisitReplayScalars(*o, [&](const char* key, auto& field, const char*) {
    if (root[key]) ReadField(root[key], path, key, &field);
  });
  if (root["sigma_r_deg"]) {
    double deg = 0.0;
    ReadField(root["sigma_r_deg"], path, "sigma_r_deg", &deg);
    if (root["sigma_r_rad"]) {
      throw ParseError(path, LineOf(root["sigma_r_deg"]),
                       "give sigma_r_deg or sigma_r_rad, not both");
    }
    o->sigma_r_rad = deg * M_PI / 180.0;
  }
  if (!(o->sigma_t_m > 0) || !(o->sigma_r_rad > 0) || !(o->camera_rate_hz > 0)) {
    throw ParseError(path, 0, "sigma_t_m, sigma_r_deg and camera_rate_hz must be > 0");
  }
  if (root["backend"]) ApplyBackendOptions(root["backend"], path, &o->backend);
}

ReplayOptions LoadReplayOptions(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  ReplayOptions o;
  if (root["backend"]) {
    ApplyReplayOptions(root, path, &o);
  } else {
    ApplyBackendOptions(root, path, &o.backend);  // a plain backend options file
  }
  return o;
}

std::string ReplayOptionsToYaml(const ReplayOptions& options) {
  std::ostringstream os;
  os << "# dvio backend-replay options (backend/replay.h, backend/options_yaml.h)\n";
  VisitReplayScalars(options, [&](const char* key, const auto& field, const char* comment) {
    os << key << ": " << Format(field) << "  # " << comment << "\n";
  });
  os << "backend:\n" << Indent(BackendOptionsToYaml(options.backend));
  return os.str();
}

}  // namespace dvio
