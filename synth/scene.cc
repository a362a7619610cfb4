// Box scenes, slab intersection and Lambertian shading: see scene.h.
#include "dvio/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "dvio/synth/random.h"

namespace dvio::synth {

Scene::Scene(std::vector<SceneBox> boxes, std::vector<SceneLight> lights, double ambient,
             std::vector<std::shared_ptr<const MipmapTexture>> textures)
    : boxes_(std::move(boxes)),
      lights_(std::move(lights)),
      ambient_(ambient),
      textures_(std::move(textures)) {
  for (const SceneBox& box : boxes_) {
    R_w_box_.push_back(box.T_w_box.rotation().matrix());
    for (int texture : box.texture) {
      if (texture < 0 || texture >= static_cast<int>(textures_.size())) {
        throw std::invalid_argument("Scene: face texture index out of range");
      }
    }
  }
}

Scene::View Scene::PrepareView(const Eigen::Vector3d& origin, const Eigen::Vector3d& axis_w,
                               double max_angle_rad) const {
  View view;
  view.origin = origin;
  for (size_t b = 0; b < boxes_.size(); ++b) {
    const SceneBox& box = boxes_[b];
    const Eigen::Vector3d to_centre = box.T_w_box.translation() - origin;
    const double distance = to_centre.norm();
    const double radius = box.half_extent_m.norm();
    if (!box.inside && distance > radius && max_angle_rad < M_PI) {
      // Bounding-sphere cone test: skip boxes entirely outside the viewing cone.
      const double angle = std::acos(std::clamp(to_centre.dot(axis_w) / distance, -1.0, 1.0));
      if (angle - std::asin(radius / distance) > max_angle_rad) continue;
    }
    View::Box prepared;
    prepared.index = static_cast<int>(b);
    prepared.inside = box.inside;
    prepared.R_box_w = R_w_box_[b].transpose();
    prepared.o_box = prepared.R_box_w * (origin - box.T_w_box.translation());
    prepared.half_extent = box.half_extent_m;
    view.boxes.push_back(prepared);
  }
  return view;
}

bool Scene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                      SceneHit* hit, double t_min) const {
  return Intersect(PrepareView(origin, Eigen::Vector3d::UnitZ(), M_PI), direction, hit, t_min);
}

bool Scene::Intersect(const View& view, const Eigen::Vector3d& direction, SceneHit* hit,
                      double t_min) const {
  double best_t = std::numeric_limits<double>::infinity();
  int best_box = -1, best_axis = 0, best_sign = 0;
  for (const View::Box& box : view.boxes) {
    const Eigen::Vector3d& o = box.o_box;
    const Eigen::Vector3d d = box.R_box_w * direction;
    double t_near = -std::numeric_limits<double>::infinity();
    double t_far = std::numeric_limits<double>::infinity();
    int axis_near = 0, axis_far = 0;
    bool miss = false;
    for (int a = 0; a < 3; ++a) {
      const double h = box.half_extent[a];
      if (std::abs(d[a]) < 1e-15) {
        if (o[a] < -h || o[a] > h) miss = true;
        continue;
      }
      const double inv = 1.0 / d[a];
      double t1 = (-h - o[a]) * inv, t2 = (h - o[a]) * inv;
      if (t1 > t2) std::swap(t1, t2);
      if (t1 > t_near) { t_near = t1; axis_near = a; }
      if (t2 < t_far) { t_far = t2; axis_far = a; }
    }
    if (miss || t_near > t_far) continue;
    if (box.inside) {
      if (t_far > t_min && t_far < best_t) {
        best_t = t_far;
        best_box = box.index;
        best_axis = axis_far;
        best_sign = d[axis_far] > 0 ? 1 : -1;
      }
    } else if (t_near > t_min && t_near < best_t) {
      best_t = t_near;
      best_box = box.index;
      best_axis = axis_near;
      best_sign = d[axis_near] > 0 ? -1 : 1;
    }
  }
  if (best_box < 0) {
    hit->face = -1;
    return false;
  }
  const Eigen::Vector3d& origin = view.origin;
  const SceneBox& box = boxes_[best_box];
  const Eigen::Matrix3d& R_w_box = R_w_box_[best_box];
  const Eigen::Vector3d p_w = origin + best_t * direction;
  const Eigen::Vector3d q = R_w_box.transpose() * (p_w - box.T_w_box.translation());
  const Eigen::Vector3d& h = box.half_extent_m;
  const int face = best_axis * 2 + (best_sign > 0 ? 1 : 0);
  hit->face = best_box * 6 + face;
  hit->t = best_t;
  hit->p_w = p_w;
  const Eigen::Vector3d outward = best_sign * R_w_box.col(best_axis);
  hit->n_w = box.inside ? -outward : outward;
  if (best_axis == 0) {
    hit->uv_m = Eigen::Vector2d(q.y() + h.y(), h.z() - q.z());
    hit->u_axis_w = R_w_box.col(1);
    hit->v_axis_w = -R_w_box.col(2);
  } else if (best_axis == 1) {
    hit->uv_m = Eigen::Vector2d(q.x() + h.x(), h.z() - q.z());
    hit->u_axis_w = R_w_box.col(0);
    hit->v_axis_w = -R_w_box.col(2);
  } else {
    hit->uv_m = Eigen::Vector2d(q.x() + h.x(), q.y() + h.y());
    hit->u_axis_w = R_w_box.col(0);
    hit->v_axis_w = R_w_box.col(1);
  }
  hit->uv_m += box.texture_offset_m[face];
  return true;
}

double Scene::Radiance(const SceneHit& hit, const Eigen::Vector3d& d_p_d_x,
                       const Eigen::Vector3d& d_p_d_y, int max_taps) const {
  if (hit.face < 0) return 0.0;
  const SceneBox& box = boxes_[hit.face / 6];
  const MipmapTexture& texture = *textures_[box.texture[hit.face % 6]];
  const double inv_texel = 1.0 / box.texel_size_m;
  const Eigen::Vector2d d_uv_d_x(d_p_d_x.dot(hit.u_axis_w) * inv_texel,
                                 d_p_d_x.dot(hit.v_axis_w) * inv_texel);
  const Eigen::Vector2d d_uv_d_y(d_p_d_y.dot(hit.u_axis_w) * inv_texel,
                                 d_p_d_y.dot(hit.v_axis_w) * inv_texel);
  const double albedo = box.albedo * texture.Sample(hit.uv_m.x() * inv_texel,
                                                    hit.uv_m.y() * inv_texel, d_uv_d_x,
                                                    d_uv_d_y, max_taps);
  double irradiance = ambient_;
  for (const SceneLight& light : lights_) {
    const Eigen::Vector3d to_light = light.p_w - hit.p_w;
    const double d2 = to_light.squaredNorm();
    const double cos_incidence = hit.n_w.dot(to_light) / std::sqrt(d2);
    if (cos_incidence > 0.0) {
      irradiance += light.intensity * cos_incidence / (1.0 + d2 / (light.radius_m * light.radius_m));
    }
  }
  return albedo * irradiance;
}

bool Scene::IsFree(const Eigen::Vector3d& p_w, double clearance_m) const {
  for (const SceneBox& box : boxes_) {
    const Eigen::Vector3d q =
        box.T_w_box.rotation().inverse() * (p_w - box.T_w_box.translation());
    const Eigen::Vector3d outside = (q.cwiseAbs() - box.half_extent_m).cwiseMax(0.0);
    if (box.inside) {
      if (((box.half_extent_m - q.cwiseAbs()).array() < clearance_m).any()) return false;
    } else if (outside.norm() < clearance_m) {
      return false;
    }
  }
  return true;
}

std::vector<std::string> Scene::TextureNames() const {
  std::vector<std::string> names;
  for (const auto& texture : textures_) names.push_back(texture->name());
  return names;
}

SceneKind ParseSceneKind(const std::string& name) {
  if (name == "room") return SceneKind::kRoom;
  if (name == "hall") return SceneKind::kHall;
  if (name == "field") return SceneKind::kField;
  throw std::invalid_argument("unknown scene '" + name + "' (expected room, hall or field)");
}

std::string SceneKindName(SceneKind kind) {
  switch (kind) {
    case SceneKind::kRoom: return "room";
    case SceneKind::kHall: return "hall";
    case SceneKind::kField: return "field";
  }
  return "unknown";
}

namespace {

// Photographs from Debian's opencv-doc (examples/data). Walls, floor, ceiling, clutter.
const char* const kWallPhotos[] = {"graf1.png", "building.jpg", "leuvenA.jpg", "home.jpg",
                                   "aloeL.jpg", "ela_original.jpg"};
const char* const kFloorPhoto = "aero1.jpg";
const char* const kCeilingPhoto = "pca_test1.jpg";
const char* const kClutterPhotos[] = {"fruits.jpg",     "baboon.jpg",   "box_in_scene.png",
                                      "rubberwhale1.png", "stuff.jpg",  "basketball1.png",
                                      "butterfly.jpg",  "messi5.jpg",   "squirrel_cls.jpg",
                                      "graf3.png"};

SE3 BoxPose(const Eigen::Vector3d& centre, double yaw, double tilt = 0.0) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  return SE3(SO3::FromMatrix(R), centre);
}

bool ClearOf(const SceneBox& box, const std::vector<Eigen::Vector3d>& keep_clear, double clearance_m) {
  for (const Eigen::Vector3d& p : keep_clear) {
    const Eigen::Vector3d q = box.T_w_box.rotation().inverse() * (p - box.T_w_box.translation());
    if ((q.cwiseAbs() - box.half_extent_m).cwiseMax(0.0).norm() < clearance_m) return false;
  }
  return true;
}

// A procedural texture with its contrast about its mean scaled by `contrast` (0..1).
std::shared_ptr<const MipmapTexture> ProceduralWithContrast(int size, uint64_t seed, double contrast) {
  cv::Mat img = ProceduralTexture(size, seed);
  cv::Mat f;
  img.convertTo(f, CV_32F);
  const double mean = cv::mean(f)[0];
  f = (f - mean) * contrast + mean;
  f.convertTo(img, CV_8U);
  return std::make_shared<MipmapTexture>(img, "procedural:" + std::to_string(seed) + "@contrast" +
                                                  std::to_string(contrast));
}

Scene MakeFieldScene(const SceneOptions& options, const std::vector<Eigen::Vector3d>& keep_clear) {
  Eigen::Vector3d lo(-5.0, -5.0, 0.0), hi(5.0, 5.0, 4.0);
  if (!keep_clear.empty()) {
    lo = hi = keep_clear.front();
    for (const Eigen::Vector3d& p : keep_clear) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const double m = options.field_margin_m;
    lo -= Eigen::Vector3d(m, m, 1.0);
    hi += Eigen::Vector3d(m, m, 1.5);
  }
  const uint64_t seed = options.layout_seed;
  std::vector<std::shared_ptr<const MipmapTexture>> textures;
  for (int k = 0; k < 6; ++k) textures.push_back(ProceduralWithContrast(512, 3000 + seed * 17 + k, 0.3));
  for (int k = 0; k < 8; ++k) textures.push_back(ProceduralWithContrast(512, 4000 + seed * 17 + k, 1.0));
  std::vector<SceneBox> boxes;
  SceneBox enclosure;
  enclosure.T_w_box = SE3(SO3(), 0.5 * (lo + hi));
  enclosure.half_extent_m = 0.5 * (hi - lo);
  enclosure.inside = true;
  enclosure.texture = {0, 1, 2, 3, 4, 5};
  enclosure.texel_size_m = 0.03;  // coarse: smooth blobs at the camera's scale
  enclosure.albedo = 0.8;
  boxes.push_back(enclosure);
  for (int k = 0; k < options.field_boxes; ++k) {
    SceneBox box;
    const Eigen::Vector3d r(Uniform(seed, 101, k), Uniform(seed, 102, k), Uniform(seed, 103, k));
    const Eigen::Vector3d centre = lo + r.cwiseProduct(hi - lo);
    const Eigen::Vector3d axis = Eigen::Vector3d(Uniform(seed, 104, k), Uniform(seed, 105, k), Uniform(seed, 106, k)).array() - 0.5;
    const double angle = M_PI * Uniform(seed, 107, k);
    box.T_w_box = SE3(axis.norm() > 1e-6 ? SO3::Exp(angle * axis.normalized()) : SO3(), centre);
    box.half_extent_m = 0.5 * Eigen::Vector3d(0.15 + 0.75 * Uniform(seed, 108, k), 0.15 + 0.75 * Uniform(seed, 109, k),
                                              0.15 + 0.75 * Uniform(seed, 110, k));
    for (int f = 0; f < 6; ++f) {
      box.texture[f] = 6 + static_cast<int>((k * 5 + f * 3) % 8);
      box.texture_offset_m[f] = Eigen::Vector2d(2.0 * Uniform(seed, 120 + f, k), 2.0 * Uniform(seed, 130 + f, k));
    }
    box.texel_size_m = 0.002 + 0.004 * Uniform(seed, 111, k);
    box.albedo = 0.5 + 0.5 * Uniform(seed, 112, k);
    if (ClearOf(box, keep_clear, options.path_clearance_m)) boxes.push_back(box);
  }
  std::vector<SceneLight> lights;
  for (int k = 0; k < 3; ++k) {
    SceneLight light;
    const Eigen::Vector3d r(Uniform(seed, 140, k), Uniform(seed, 141, k), 0.8 + 0.15 * Uniform(seed, 142, k));
    light.p_w = lo + r.cwiseProduct(hi - lo);
    light.intensity = 1.1;
    light.radius_m = 2.0;
    lights.push_back(light);
  }
  return Scene(std::move(boxes), std::move(lights), 0.2, std::move(textures));
}

}  // namespace

Scene MakeScene(const SceneOptions& options, const std::vector<Eigen::Vector3d>& keep_clear) {
  if (options.kind == SceneKind::kField) return MakeFieldScene(options, keep_clear);
  std::vector<std::shared_ptr<const MipmapTexture>> textures;
  const std::string dir = options.procedural_textures_only ? std::string() : options.texture_dir;
  uint64_t fallback = 1000;
  auto add = [&](const char* file) {
    textures.push_back(LoadTextureOrProcedural(dir, file, fallback++));
    return static_cast<int>(textures.size()) - 1;
  };
  std::vector<int> walls, clutter;
  for (const char* file : kWallPhotos) walls.push_back(add(file));
  const int floor_texture = add(kFloorPhoto);
  const int ceiling_texture = add(kCeilingPhoto);
  for (const char* file : kClutterPhotos) clutter.push_back(add(file));

  const bool room = options.kind == SceneKind::kRoom;
  // Enclosure: room x [-5.5, 4.0], y [-4.45, 5.25], z [0, 4]; hall x [-10, 25],
  // y [-14, 20], z [-2, 10] (GT extents: V1/V2 x [-3.8, 2.3], y [-2.5, 3.4], z [0.6, 2.8];
  // MH x [-2.8, 16.8], y [-5.9, 12.1], z [-1.3, 3.8]).
  const Eigen::Vector3d lo = room ? Eigen::Vector3d(-5.5, -4.45, 0.0) : Eigen::Vector3d(-10, -14, -2);
  const Eigen::Vector3d hi = room ? Eigen::Vector3d(4.0, 5.25, 4.0) : Eigen::Vector3d(25, 20, 10);
  std::vector<SceneBox> boxes;
  SceneBox enclosure;
  enclosure.T_w_box = SE3(SO3(), 0.5 * (lo + hi));
  enclosure.half_extent_m = 0.5 * (hi - lo);
  enclosure.inside = true;
  enclosure.texture = {walls[0], walls[1], walls[2], walls[3], floor_texture, ceiling_texture};
  enclosure.texel_size_m = room ? 0.006 : 0.02;
  enclosure.albedo = 0.9;
  boxes.push_back(enclosure);

  // Clutter candidates from the layout seed: mostly near the walls (mattresses, shelves,
  // crates; machines and pillars in the hall), a few low ones in the middle.
  const uint64_t seed = options.layout_seed;
  const int candidates = room ? 46 : 70;
  const double scale = room ? 1.0 : 2.8;
  for (int k = 0; k < candidates; ++k) {
    const double r0 = Uniform(seed, 1, k), r1 = Uniform(seed, 2, k), r2 = Uniform(seed, 3, k);
    const double r3 = Uniform(seed, 4, k), r4 = Uniform(seed, 5, k), r5 = Uniform(seed, 6, k);
    SceneBox box;
    const int kind = k % 4;
    Eigen::Vector3d size;
    Eigen::Vector3d centre;
    double yaw = 2.0 * M_PI * r3, tilt = 0.0;
    if (kind == 0 || kind == 1) {  // along a wall
      const int wall = static_cast<int>(r0 * 4.0) % 4;
      const double along = r1;
      const double inset = (0.2 + 0.8 * r2) * scale;
      size = Eigen::Vector3d((0.4 + 1.2 * r4) * scale, (0.3 + 0.9 * r5) * scale,
                             (0.3 + (kind == 0 ? 1.8 : 0.8) * r2) * scale);
      centre.x() = wall < 2 ? (wall == 0 ? lo.x() + inset : hi.x() - inset) : lo.x() + along * (hi.x() - lo.x());
      centre.y() = wall >= 2 ? (wall == 2 ? lo.y() + inset : hi.y() - inset) : lo.y() + along * (hi.y() - lo.y());
      yaw = (wall < 2 ? 0.0 : 0.5 * M_PI) + 0.3 * (r3 - 0.5);
      if (kind == 0 && room) {  // a mattress leaning against the wall
        size = Eigen::Vector3d(0.18, 1.0 + 0.4 * r4, 1.9);
        tilt = 0.15 * (r5 - 0.5);
      }
    } else if (kind == 2) {  // anywhere, low (floor mats, crates)
      size = Eigen::Vector3d((0.3 + 1.0 * r4) * scale, (0.3 + 0.8 * r5) * scale, (0.03 + 0.35 * r2) * scale);
      centre.x() = lo.x() + (0.1 + 0.8 * r0) * (hi.x() - lo.x());
      centre.y() = lo.y() + (0.1 + 0.8 * r1) * (hi.y() - lo.y());
    } else {  // tall: shelves in the room, pillars and machines in the hall
      size = room ? Eigen::Vector3d(0.4 + 0.5 * r4, 0.4 + 0.5 * r5, 1.0 + 1.2 * r2)
                  : Eigen::Vector3d(0.8 + 4.0 * r4, 0.8 + 3.0 * r5, 2.0 + 7.0 * r2);
      centre.x() = lo.x() + (0.05 + 0.9 * r0) * (hi.x() - lo.x());
      centre.y() = lo.y() + (0.05 + 0.9 * r1) * (hi.y() - lo.y());
    }
    centre.z() = lo.z() + 0.5 * size.z();
    box.T_w_box = BoxPose(centre, yaw, tilt);
    box.half_extent_m = 0.5 * size;
    for (int f = 0; f < 6; ++f) {
      box.texture[f] = clutter[(k * 3 + f * 7) % clutter.size()];
      box.texture_offset_m[f] = Eigen::Vector2d(3.0 * Uniform(seed, 10 + f, k), 3.0 * Uniform(seed, 20 + f, k));
    }
    box.texel_size_m = room ? 0.0025 : 0.008;
    box.albedo = 0.75 + 0.3 * Uniform(seed, 30, k);
    bool clear = true;
    for (const Eigen::Vector3d& p : keep_clear) {
      const Eigen::Vector3d q = box.T_w_box.rotation().inverse() * (p - box.T_w_box.translation());
      if ((q.cwiseAbs() - box.half_extent_m).cwiseMax(0.0).norm() < options.path_clearance_m) {
        clear = false;
        break;
      }
    }
    if (clear) boxes.push_back(box);
  }

  std::vector<SceneLight> lights;
  const int nx = room ? 2 : 4, ny = room ? 2 : 4;
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < ny; ++j) {
      SceneLight light;
      light.p_w = Eigen::Vector3d(lo.x() + (i + 0.5) / nx * (hi.x() - lo.x()),
                                  lo.y() + (j + 0.5) / ny * (hi.y() - lo.y()), hi.z() - 0.3);
      light.intensity = room ? 0.45 : 0.3;
      light.radius_m = room ? 3.5 : 10.0;
      lights.push_back(light);
    }
  }
  // The hall's photographs (aero1 floor) are brighter: less light keeps it unsaturated.
  return Scene(std::move(boxes), std::move(lights), room ? 0.6 : 0.38, std::move(textures));
}

}  // namespace dvio::synth
