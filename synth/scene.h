// A ray-traced scene of textured oriented boxes: the room or hall itself is a box seen
// from the inside, clutter boxes are seen from the outside. Ray-box intersection by the
// slab method (Kay and Kajiya, SIGGRAPH 1986). Shading is view-independent (Lambertian
// albedo texture times an irradiance from soft point lights, no shadows), so a surface
// point has the same radiance in every frame: brightness constancy holds exactly.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/graph/se3.h"
#include "dvio/synth/texture.h"

namespace dvio::synth {

struct SceneBox {
  SE3 T_w_box;                      // box centre and orientation
  Eigen::Vector3d half_extent_m = Eigen::Vector3d::Ones();  // half sizes along the box axes [m]
  bool inside = false;              // true: the enclosing room, seen from within
  std::array<int, 6> texture{};     // per face (-x, +x, -y, +y, -z, +z): index into textures
  double texel_size_m = 0.004;      // metres per level-0 texel on this box's faces
  double albedo = 1.0;              // multiplies the texture value
  // Per-face shift of the texture [m].
  std::array<Eigen::Vector2d, 6> texture_offset_m = {
      Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
      Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
};

struct SceneLight {
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();  // position [m]
  double intensity = 1.0;       // irradiance at distance 0 on a facing surface
  double radius_m = 3.0;        // falloff 1 / (1 + d^2 / radius^2)
};

// A ray hit. `face` is a global face id (box * 6 + face), or -1 for a miss.
struct SceneHit {
  int face = -1;
  double t = 0.0;               // ray parameter: p = origin + t * direction
  Eigen::Vector3d p_w;
  Eigen::Vector3d n_w;          // unit normal towards the viewer's side
  Eigen::Vector3d u_axis_w;     // world direction of the texture u (metres)
  Eigen::Vector3d v_axis_w;     // world direction of the texture v
  Eigen::Vector2d uv_m;         // face coordinates [m]
};

class Scene {
 public:
  Scene(std::vector<SceneBox> boxes, std::vector<SceneLight> lights, double ambient,
        std::vector<std::shared_ptr<const MipmapTexture>> textures);

  // The boxes a viewer at `origin` can see within a cone of half-angle max_angle_rad
  // about `axis_w` (unit), with the origin already in each box frame: many rays from one
  // origin (a frame) then cost one rotation and one slab test per visible box.
  struct View {
    struct Box {
      int index;
      bool inside;
      Eigen::Matrix3d R_box_w;
      Eigen::Vector3d o_box;
      Eigen::Vector3d half_extent;
    };
    Eigen::Vector3d origin;
    std::vector<Box> boxes;
  };
  View PrepareView(const Eigen::Vector3d& origin, const Eigen::Vector3d& axis_w,
                   double max_angle_rad) const;

  // Nearest hit with t > t_min along origin + t direction (direction need not be unit).
  bool Intersect(const View& view, const Eigen::Vector3d& direction, SceneHit* hit,
                 double t_min = 1e-6) const;
  // The same without culling (convenience; prepares a view per call).
  bool Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                 SceneHit* hit, double t_min = 1e-6) const;

  // Radiance (about [0, 1]) at a hit, with the texture filtered over the footprint given
  // by the derivatives of the hit point with respect to image x and y (world metres per
  // pixel).
  double Radiance(const SceneHit& hit, const Eigen::Vector3d& d_p_d_x,
                  const Eigen::Vector3d& d_p_d_y, int max_taps) const;

  // True when p_w is inside the enclosing box and at least `clearance_m` from every
  // clutter box.
  bool IsFree(const Eigen::Vector3d& p_w, double clearance_m) const;

  const std::vector<SceneBox>& boxes() const { return boxes_; }
  const std::vector<SceneLight>& lights() const { return lights_; }
  // Names of the textures (file names or "procedural:<seed>").
  std::vector<std::string> TextureNames() const;

 private:
  std::vector<SceneBox> boxes_;
  std::vector<Eigen::Matrix3d> R_w_box_;  // precomputed box rotations
  std::vector<SceneLight> lights_;
  double ambient_;
  std::vector<std::shared_ptr<const MipmapTexture>> textures_;
};

enum class SceneKind { kRoom, kHall, kField };

struct SceneOptions {
  SceneKind kind = SceneKind::kRoom;
  // Folder of the photographs used as textures (Debian's opencv-doc); missing files fall
  // back to procedural textures.
  std::string texture_dir = "/usr/share/doc/opencv-doc/examples/data";
  bool procedural_textures_only = false;
  uint64_t layout_seed = 7;          // placement of the clutter boxes
  double path_clearance_m = 0.35;    // clutter within this distance of the path is dropped
  int field_boxes = 400;             // kField: box candidates before the path clearance (count)
  double field_margin_m = 3.0;       // kField: enclosure margin around the path [m]

  template <typename V>
  void VisitFields(V& v) {
    v.Skip(kind);  // the sequence's scene_kind (synth/sequence.h)
    v("texture_dir", texture_dir, "", "folder of the photographs used as textures");
    v("procedural_textures_only", procedural_textures_only, "", "");
    v("layout_seed", layout_seed, "", "placement of the clutter boxes");
    v("path_clearance_m", path_clearance_m, "m", "clutter within this distance of the path is dropped",
      opt::Min(0));
    v("field_boxes", field_boxes, "boxes", "field scene: box candidates before the path clearance", opt::Min(0));
    v("field_margin_m", field_margin_m, "m", "field scene: enclosure margin around the path", opt::Min(0));
  }
};

// The Vicon-room-like scene (about 9.5 x 9.7 x 4 m, floor at z = 0, containing the V1 and
// V2 ground truths with margin) or the machine-hall-like scene (about 34 x 34 x 12 m,
// containing MH_01..MH_05). `keep_clear` (e.g. the trajectory's camera positions) removes
// clutter that would come closer than options.path_clearance_m.
Scene MakeScene(const SceneOptions& options, const std::vector<Eigen::Vector3d>& keep_clear = {});

// kField, a scene with other geometry and texture statistics than room and hall (issue 13,
// robustness across renderers): an enclosure fitted around `keep_clear` (its bounding box
// plus field_margin_m, floor 1 m below it; [-5, 5] x [-5, 5] x [0, 4] m without a path)
// with low-contrast procedural walls (no photographs: large smooth blobs, few edges), filled
// with field_boxes small boxes of random size (0.15-0.9 m) and 3-D orientation at every
// height, textured with procedural patterns of full contrast, lit by a few close, strong
// lights (steep shading gradients) over a dim ambient.
//
// "room" / "hall" / "field" <-> SceneKind; throws std::invalid_argument on anything else.
SceneKind ParseSceneKind(const std::string& name);
std::string SceneKindName(SceneKind kind);

}  // namespace dvio::synth
