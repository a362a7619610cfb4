// YAML load/save of the frontend options (see vo_options_yaml.h).
#include "dvio/frontend/vo_options_yaml.h"

#include <functional>
#include <map>
#include <set>
#include <stdexcept>

namespace dvio {
namespace {

// Calls f(section, key, field&) for every tunable.
template <typename Options, typename F>
void VisitVoOptions(Options& o, F&& f) {
  f("vo", "pyramid_levels", o.pyramid_levels);
  f("vo", "window_keyframes", o.window_keyframes);
  f("vo", "candidates_per_keyframe", o.candidates_per_keyframe);
  f("vo", "max_active_points", o.max_active_points);
  f("vo", "refine_photometric_sigma", o.refine_photometric_sigma);
  f("vo", "refine_outlier_energy", o.refine_outlier_energy);
  f("vo", "min_reference_points", o.min_reference_points);
  f("vo", "starved_interval_factor", o.starved_interval_factor);
  f("vo", "activation_reference_median", o.activation_reference_median);
  f("vo", "dso_keyframe_dropping", o.dso_keyframe_dropping);
  f("vo", "min_visible_fraction", o.min_visible_fraction);
  auto& s = o.selector;
  f("selector", "target_points", s.target_points);
  f("selector", "histogram_block", s.histogram_block);
  f("selector", "gradient_quantile", s.gradient_quantile);
  f("selector", "gradient_offset", s.gradient_offset);
  f("selector", "coarse_factor", s.coarse_factor);
  f("selector", "initial_potential", s.initial_potential);
  f("selector", "max_recursions", s.max_recursions);
  f("selector", "border", s.border);
  f("selector", "seed", s.seed);
  auto& t = o.tracker;
  f("tracker", "num_levels", t.num_levels);
  f("tracker", "max_iterations", t.max_iterations);
  f("tracker", "huber_threshold", t.huber_threshold);
  f("tracker", "outlier_cutoff", t.outlier_cutoff);
  f("tracker", "max_outlier_fraction", t.max_outlier_fraction);
  f("tracker", "lambda_initial", t.lambda_initial);
  f("tracker", "lambda_decrease", t.lambda_decrease);
  f("tracker", "lambda_increase", t.lambda_increase);
  f("tracker", "lambda_min", t.lambda_min);
  f("tracker", "lambda_max", t.lambda_max);
  f("tracker", "convergence_step", t.convergence_step);
  f("tracker", "estimate_a", t.estimate_a);
  f("tracker", "estimate_b", t.estimate_b);
  f("tracker", "brightness_prior", t.brightness_prior);
  f("tracker", "photometric_sigma", t.photometric_sigma);
  f("tracker", "min_residuals", t.min_residuals);
  f("tracker", "max_rmse", t.max_rmse);
  f("tracker", "min_inlier_fraction", t.min_inlier_fraction);
  f("tracker", "max_abs_log_gain", t.max_abs_log_gain);
  auto& i = o.immature;
  f("immature", "max_search_px", i.max_search_px);
  f("immature", "step_px", i.step_px);
  f("immature", "slack_px", i.slack_px);
  f("immature", "min_improvement", i.min_improvement);
  f("immature", "huber_threshold", i.huber_threshold);
  f("immature", "outlier_energy", i.outlier_energy);
  f("immature", "gn_iterations", i.gn_iterations);
  f("immature", "border", i.border);
  f("immature", "min_quality", i.min_quality);
  f("immature", "max_pixel_interval", i.max_pixel_interval);
  f("immature", "max_relative_interval", i.max_relative_interval);
  auto& n = o.initializer;
  f("initializer", "num_points", n.num_points);
  f("initializer", "num_levels", n.num_levels);
  f("initializer", "iterations_per_level", n.iterations_per_level);
  f("initializer", "lambda_initial", n.lambda_initial);
  f("initializer", "lambda_decrease", n.lambda_decrease);
  f("initializer", "lambda_increase", n.lambda_increase);
  f("initializer", "lambda_min", n.lambda_min);
  f("initializer", "lambda_max", n.lambda_max);
  f("initializer", "convergence_step", n.convergence_step);
  f("initializer", "min_idepth", n.min_idepth);
  f("initializer", "max_idepth", n.max_idepth);
  f("initializer", "huber_threshold", n.huber_threshold);
  f("initializer", "outlier_cutoff", n.outlier_cutoff);
  f("initializer", "idepth_prior_weight", n.idepth_prior_weight);
  f("initializer", "coupling_weight", n.coupling_weight);
  f("initializer", "neighbour_weight", n.neighbour_weight);
  f("initializer", "num_neighbours", n.num_neighbours);
  f("initializer", "constant_velocity_from_first", n.constant_velocity_from_first);
  f("initializer", "recheck_directions", n.recheck_directions);
  f("initializer", "recheck_min_angle_deg", n.recheck_min_angle_deg);
  f("initializer", "alpha_weight", n.alpha_weight);
  f("initializer", "alpha_cap", n.alpha_cap);
  f("initializer", "frames_after_snap", n.frames_after_snap);
  f("initializer", "snap_hypotheses", n.snap_hypotheses);
  f("initializer", "min_parallax", n.min_parallax);
  f("initializer", "min_frames", n.min_frames);
  f("initializer", "max_frames", n.max_frames);
  f("initializer", "max_rmse", n.max_rmse);
  f("initializer", "min_inlier_fraction", n.min_inlier_fraction);
  auto& k = o.keyframes;
  f("keyframes", "flow_translation_px", k.flow_translation_px);
  f("keyframes", "flow_full_px", k.flow_full_px);
  f("keyframes", "max_log_gain", k.max_log_gain);
  f("keyframes", "rmse_factor", k.rmse_factor);
  f("keyframes", "max_interval_s", k.max_interval_s);
  f("keyframes", "min_interval_s", k.min_interval_s);
  auto& b = o.ba;
  f("ba", "enabled", b.enabled);
  f("ba", "max_iterations", b.max_iterations);
  f("ba", "fixed_keyframes", b.fixed_keyframes);
  f("ba", "huber_threshold", b.huber_threshold);
  f("ba", "outlier_energy", b.outlier_energy);
  f("ba", "lambda_initial", b.lambda_initial);
  f("ba", "lambda_decrease", b.lambda_decrease);
  f("ba", "lambda_increase", b.lambda_increase);
  f("ba", "lambda_min", b.lambda_min);
  f("ba", "lambda_max", b.lambda_max);
  f("ba", "idepth_hessian_offset", b.idepth_hessian_offset);
  f("ba", "min_idepth", b.min_idepth);
  f("ba", "max_idepth", b.max_idepth);
  f("ba", "pose_prior_weight", b.pose_prior_weight);
  f("ba", "brightness_prior_weight", b.brightness_prior_weight);
  f("ba", "min_relative_decrease", b.min_relative_decrease);
  f("ba", "marginalize", b.marginalize);
  f("ba", "first_estimate_jacobians", b.first_estimate_jacobians);
  f("ba", "project_gauge", b.project_gauge);
  f("ba", "anchor_oldest_pose", b.anchor_oldest_pose);
  f("ba", "min_pairs_to_marginalize", b.min_pairs_to_marginalize);
  f("ba", "marginalize_out_of_view", b.marginalize_out_of_view);
  f("ba", "prior_rank_tolerance", b.prior_rank_tolerance);
  auto& h = o.health;
  f("health", "baseline_frames", h.baseline_frames);
  f("health", "max_energy_ratio", h.max_energy_ratio);
  f("health", "energy_persistence", h.energy_persistence);
  f("health", "min_inlier_fraction", h.min_inlier_fraction);
  f("health", "min_active_fraction", h.min_active_fraction);
  f("health", "scale_window_keyframes", h.scale_window_keyframes);
  f("health", "max_window_scale", h.max_window_scale);
  f("health", "max_depth_ratio", h.max_depth_ratio);
}

std::string Where(const std::string& path, const YAML::Node& node, const std::string& key) {
  return path + ":" + std::to_string(node.Mark().line + 1) + ": key '" + key + "'";
}

}  // namespace

void ApplyVisualOdometryOptions(const YAML::Node& root, const std::string& path, VisualOdometryOptions* o) {
  if (!root || root.IsNull()) return;
  if (!root.IsMap()) throw std::runtime_error(path + ": options file must be a map of sections");
  std::map<std::string, std::set<std::string>> known;
  VisitVoOptions(*o, [&](const char* section, const char* key, auto&) { known[section].insert(key); });
  for (const auto& sec : root) {
    const std::string name = sec.first.as<std::string>();
    if (!known.count(name)) throw std::runtime_error(Where(path, sec.first, name) + ": unknown section");
    if (!sec.second.IsMap()) throw std::runtime_error(Where(path, sec.first, name) + ": section must be a map");
    for (const auto& kv : sec.second) {
      const std::string key = kv.first.as<std::string>();
      if (!known[name].count(key)) throw std::runtime_error(Where(path, kv.first, name + "." + key) + ": unknown key");
    }
  }
  VisitVoOptions(*o, [&](const char* section, const char* key, auto& field) {
    const YAML::Node sec = root[section];
    if (!sec) return;
    const YAML::Node v = sec[key];
    if (!v) return;
    try {
      field = v.as<std::remove_reference_t<decltype(field)>>();
    } catch (const YAML::Exception&) {
      throw std::runtime_error(Where(path, v, std::string(section) + "." + key) + ": wrong value type");
    }
  });
}

VisualOdometryOptions LoadVisualOdometryOptions(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(path + ": cannot open options file");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  VisualOdometryOptions o;
  ApplyVisualOdometryOptions(root, path, &o);
  return o;
}

YAML::Node VisualOdometryOptionsToYaml(const VisualOdometryOptions& options) {
  YAML::Node root;
  VisualOdometryOptions copy = options;
  VisitVoOptions(copy, [&](const char* section, const char* key, auto& field) { root[section][key] = field; });
  return root;
}

}  // namespace dvio
