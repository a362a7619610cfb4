// Renders gray images (and depth) of a synthetic Scene through any CameraModel,
// distortion included: one bearing per pixel is precomputed with the camera's Unproject,
// so a radial-tangential EuRoC camera produces distorted images directly, no remapping.
//
// Per pixel: a primary ray; texture filtering over the pixel footprint from ray
// differentials (Igehy, SIGGRAPH 1999); at geometric edges (the face id differs from a
// neighbour) n x n stratified supersampling (anti-aliasing). Optional motion blur averages
// sub-renders over the exposure. Camera photometry follows the DSO model (Engel et al.,
// "A photometrically calibrated benchmark for monocular visual odometry", 2016, eq. 1):
//   I(x) = G(t V(x) B(x)) + noise,  G linear here (EuRoC's response is close to linear),
// with exposure gain t, B the radiance convolved with a Gaussian optical PSF, vignetting V(x) = (1 + a r^2)^-2 (r = distance from the image
// centre normalized by the half-diagonal, a chosen so V = 1 - vignetting at the corner),
// and Gaussian read + shot noise, then 8-bit quantization.
//
// Deterministic: every pixel is a pure function of (pose, options, seed, frame index), and
// rows are split across threads, so results do not depend on the thread count.
//
// Minimal use (e.g. a frontend test):
//   auto camera = MakeEuRoCCam0();                               // 752 x 480 radtan
//   auto scene = std::make_shared<synth::Scene>(synth::MakeScene({}));
//   synth::Renderer renderer(*camera, scene);
//   synth::RenderedFrame frame = renderer.Render(T_w_c);        // frame.image, frame.depth
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "dvio/config/options.h"
#include "dvio/camera/camera_model.h"
#include "dvio/camera/reference_cameras.h"
#include "dvio/graph/se3.h"
#include "dvio/synth/scene.h"

namespace dvio::synth {

struct RenderOptions {
  int edge_supersampling = 3;     // n: n x n samples per pixel on geometric edges (1 = off)
  int max_anisotropy = 4;         // anisotropic texture taps along the footprint's major axis
  // Optical point-spread function: Gaussian blur of the radiance [px] (0 = none). Real
  // lenses are not pixel-sharp; EuRoC's cam0 images are slightly soft.
  double optical_blur_sigma_px = 0.6;
  double vignetting = 0.25;       // relative brightness loss at the image corner (0 = none)
  double brightness = 280.0;      // gray value of radiance 1 at exposure gain 1 [gray levels]
  double read_noise = 1.0;        // std of the additive sensor noise [gray levels]
  double shot_noise_gain = 0.015; // shot noise variance per gray level [gray levels]
  int num_threads = 0;            // 0: std::thread::hardware_concurrency()

  template <typename V>
  void VisitFields(V& v) {
    v("edge_supersampling", edge_supersampling, "samples", "n x n samples per pixel on edges, 1: off", opt::Min(1));
    v("max_anisotropy", max_anisotropy, "taps", "anisotropic texture taps", opt::Min(1));
    v("optical_blur_sigma_px", optical_blur_sigma_px, "px", "Gaussian point-spread function, 0: none", opt::Min(0));
    v("vignetting", vignetting, "-", "relative brightness loss at the corner, 0: none", opt::Min(0), opt::Max(1));
    v("brightness", brightness, "gray levels", "gray value of radiance 1 at gain 1", opt::Above(0));
    v("read_noise", read_noise, "gray levels", "std of the additive sensor noise", opt::Min(0));
    v("shot_noise_gain", shot_noise_gain, "gray levels", "shot noise variance per gray level", opt::Min(0));
    v.Skip(num_threads);  // the sequence's num_threads
  }
};

// What varies from frame to frame.
struct FrameSettings {
  double exposure_gain = 1.0;     // multiplies the image brightness (auto-exposure changes)
  bool sensor_noise = false;      // add read + shot noise
  uint64_t seed = 1;              // noise seed
  uint64_t frame_index = 0;       // noise stream: one per frame
  // Motion blur: camera poses spread over the exposure (including the central one); empty
  // means no blur. The depth map always uses the central pose.
  std::vector<SE3> T_w_c_exposure;
  bool want_depth = true;
};

struct RenderedFrame {
  cv::Mat image;     // CV_8UC1
  cv::Mat radiance;  // CV_32FC1: noise-free t V B before quantization [gray levels]
  cv::Mat depth;     // CV_32FC1: camera-frame z of the central sample [m]; 0 = no surface
};

class Renderer {
 public:
  // `camera` is cloned; its Unproject is called once per pixel here.
  Renderer(const CameraModel& camera, std::shared_ptr<const Scene> scene,
           const RenderOptions& options = RenderOptions());

  RenderedFrame Render(const SE3& T_w_c, const FrameSettings& settings = FrameSettings()) const;

  // Noise-free radiance B (no exposure, no vignetting, brightness scaled) and depth at a
  // pose, single-threaded: for callers that parallelize over frames themselves.
  void RenderRadiance(const SE3& T_w_c, cv::Mat* radiance, cv::Mat* depth,
                      int num_threads) const;

  const CameraModel& camera() const { return *camera_; }
  const Scene& scene() const { return *scene_; }
  const RenderOptions& options() const { return options_; }
  // V(x) (CV_32F, 1 at the image centre).
  const cv::Mat& vignette() const { return vignette_; }

 private:
  Eigen::Vector3f RayAt(double x, double y) const;  // bilinear in the bearing table

  std::unique_ptr<CameraModel> camera_;
  std::shared_ptr<const Scene> scene_;
  RenderOptions options_;
  int width_, height_;
  std::vector<Eigen::Vector3f> rays_;      // camera-frame bearings, row-major
  std::vector<Eigen::Vector3f> d_ray_dx_;  // central differences of the bearings
  std::vector<Eigen::Vector3f> d_ray_dy_;
  std::vector<uint8_t> ray_valid_;
  double max_ray_angle_rad_ = 0.0;         // widest bearing from the optical axis
  cv::Mat vignette_;                       // CV_32F, V(x)
};

}  // namespace dvio::synth
