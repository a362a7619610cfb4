// Ray-traced rendering with footprint-filtered textures, edge supersampling, motion blur
// and DSO-style photometry: see renderer.h.
#include "dvio/synth/renderer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "dvio/synth/random.h"

namespace dvio::synth {
namespace {

// Runs fn(row_begin, row_end) over blocks of rows on `threads` threads. Each row is
// computed by exactly one call, independent of the others, so the result does not depend
// on the thread count.
template <typename Fn>
void ParallelRows(int height, int threads, const Fn& fn) {
  constexpr int kBlock = 8;
  if (threads <= 1) {
    fn(0, height);
    return;
  }
  std::atomic<int> next{0};
  auto worker = [&]() {
    for (;;) {
      const int begin = next.fetch_add(kBlock);
      if (begin >= height) return;
      fn(begin, std::min(height, begin + kBlock));
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(worker);
  for (std::thread& thread : pool) thread.join();
}

// Hit-point derivatives with respect to a change dD of the ray direction D for a plane
// with normal n (Igehy 1999, eq. 10): dP = t (dD - (n.dD / n.D) D).
inline Eigen::Vector3d HitDifferential(const SceneHit& hit, const Eigen::Vector3d& D,
                                       const Eigen::Vector3d& dD) {
  const double n_dot_D = hit.n_w.dot(D);
  if (std::abs(n_dot_D) < 1e-12) return Eigen::Vector3d::Constant(1e3);
  return hit.t * (dD - (hit.n_w.dot(dD) / n_dot_D) * D);
}

}  // namespace

Renderer::Renderer(const CameraModel& camera, std::shared_ptr<const Scene> scene,
                   const RenderOptions& options)
    : camera_(camera.Clone()),
      scene_(std::move(scene)),
      options_(options),
      width_(camera.width()),
      height_(camera.height()) {
  if (!scene_) throw std::invalid_argument("Renderer: null scene");
  if (options_.edge_supersampling < 1) throw std::invalid_argument("Renderer: edge_supersampling < 1");
  const size_t n = static_cast<size_t>(width_) * height_;
  rays_.assign(n, Eigen::Vector3f::Zero());
  d_ray_dx_.assign(n, Eigen::Vector3f::Zero());
  d_ray_dy_.assign(n, Eigen::Vector3f::Zero());
  ray_valid_.assign(n, 0);
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      Eigen::Vector3d bearing;
      CameraModel::Matrix32 d_bearing_d_pixel;
      const size_t i = static_cast<size_t>(y) * width_ + x;
      if (camera_->Unproject(Eigen::Vector2d(x, y), &bearing, &d_bearing_d_pixel) &&
          bearing.allFinite() && d_bearing_d_pixel.allFinite()) {
        rays_[i] = bearing.cast<float>();
        d_ray_dx_[i] = d_bearing_d_pixel.col(0).cast<float>();
        d_ray_dy_[i] = d_bearing_d_pixel.col(1).cast<float>();
        ray_valid_[i] = 1;
        max_ray_angle_rad_ = std::max(max_ray_angle_rad_, std::acos(std::clamp(bearing.normalized().z(), -1.0, 1.0)));
      }
    }
  }
  // Vignetting V = (1 + a r^2)^-2 with V(corner) = 1 - vignetting.
  vignette_.create(height_, width_, CV_32F);
  const double v_corner = std::clamp(1.0 - options_.vignetting, 0.05, 1.0);
  const double a = 1.0 / std::sqrt(v_corner) - 1.0;
  const double cx = 0.5 * (width_ - 1), cy = 0.5 * (height_ - 1);
  const double half_diagonal2 = cx * cx + cy * cy;
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / half_diagonal2;
      vignette_.at<float>(y, x) = static_cast<float>(1.0 / ((1.0 + a * r2) * (1.0 + a * r2)));
    }
  }
}

Eigen::Vector3f Renderer::RayAt(double x, double y) const {
  x = std::clamp(x, 0.0, width_ - 1.0);
  y = std::clamp(y, 0.0, height_ - 1.0);
  const int x0 = std::min(static_cast<int>(x), width_ - 2);
  const int y0 = std::min(static_cast<int>(y), height_ - 2);
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const size_t i = static_cast<size_t>(y0) * width_ + x0;
  const Eigen::Vector3f top = rays_[i] + ax * (rays_[i + 1] - rays_[i]);
  const Eigen::Vector3f bottom = rays_[i + width_] + ax * (rays_[i + width_ + 1] - rays_[i + width_]);
  return top + ay * (bottom - top);
}

void Renderer::RenderRadiance(const SE3& T_w_c, cv::Mat* radiance, cv::Mat* depth,
                              int num_threads) const {
  radiance->create(height_, width_, CV_32F);
  if (depth != nullptr) depth->create(height_, width_, CV_32F);
  std::vector<int> face(static_cast<size_t>(width_) * height_, -1);
  const Eigen::Matrix3d R_w_c = T_w_c.rotation().matrix();
  const Eigen::Vector3d origin = T_w_c.translation();
  const int taps = options_.max_anisotropy;
  const double scale = options_.brightness;
  // Boxes outside the field of view (plus half a degree) are culled once per frame.
  const Scene::View view = scene_->PrepareView(origin, R_w_c.col(2), max_ray_angle_rad_ + 0.01);

  // Pass 1: one sample per pixel at the pixel centre.
  ParallelRows(height_, num_threads, [&](int y_begin, int y_end) {
    SceneHit hit;
    for (int y = y_begin; y < y_end; ++y) {
      float* out = radiance->ptr<float>(y);
      float* z_out = depth != nullptr ? depth->ptr<float>(y) : nullptr;
      for (int x = 0; x < width_; ++x) {
        const size_t i = static_cast<size_t>(y) * width_ + x;
        out[x] = 0.0f;
        if (z_out != nullptr) z_out[x] = 0.0f;
        if (!ray_valid_[i]) continue;
        const Eigen::Vector3d D = R_w_c * rays_[i].cast<double>();
        if (!scene_->Intersect(view, D, &hit)) continue;
        const Eigen::Vector3d dPdx = HitDifferential(hit, D, R_w_c * d_ray_dx_[i].cast<double>());
        const Eigen::Vector3d dPdy = HitDifferential(hit, D, R_w_c * d_ray_dy_[i].cast<double>());
        out[x] = static_cast<float>(scale * scene_->Radiance(hit, dPdx, dPdy, taps));
        face[i] = hit.face;
        if (z_out != nullptr) z_out[x] = static_cast<float>(hit.t * rays_[i].z());
      }
    }
  });
  const int n = options_.edge_supersampling;
  if (n <= 1) return;

  // Pass 2: n x n stratified samples where the visible face changes (geometric edges).
  ParallelRows(height_, num_threads, [&](int y_begin, int y_end) {
    SceneHit hit;
    for (int y = y_begin; y < y_end; ++y) {
      float* out = radiance->ptr<float>(y);
      for (int x = 0; x < width_; ++x) {
        const size_t i = static_cast<size_t>(y) * width_ + x;
        if (!ray_valid_[i]) continue;
        const int f = face[i];
        const bool edge = (x > 0 && face[i - 1] != f) || (x + 1 < width_ && face[i + 1] != f) ||
                          (y > 0 && face[i - width_] != f) ||
                          (y + 1 < height_ && face[i + width_] != f);
        if (!edge) continue;
        const Eigen::Vector3d dDx = R_w_c * d_ray_dx_[i].cast<double>() / n;
        const Eigen::Vector3d dDy = R_w_c * d_ray_dy_[i].cast<double>() / n;
        double sum = 0.0;
        for (int sy = 0; sy < n; ++sy) {
          for (int sx = 0; sx < n; ++sx) {
            const double ox = (sx + 0.5) / n - 0.5, oy = (sy + 0.5) / n - 0.5;
            const Eigen::Vector3d D = R_w_c * RayAt(x + ox, y + oy).cast<double>();
            if (!scene_->Intersect(view, D, &hit)) continue;
            sum += scene_->Radiance(hit, HitDifferential(hit, D, dDx), HitDifferential(hit, D, dDy), taps);
          }
        }
        out[x] = static_cast<float>(scale * sum / (n * n));
      }
    }
  });
}

RenderedFrame Renderer::Render(const SE3& T_w_c, const FrameSettings& settings) const {
  const int threads = options_.num_threads > 0
                          ? options_.num_threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  RenderedFrame frame;
  cv::Mat* depth = settings.want_depth ? &frame.depth : nullptr;
  RenderRadiance(T_w_c, &frame.radiance, depth, threads);
  if (!settings.T_w_c_exposure.empty()) {
    cv::Mat sum = cv::Mat::zeros(height_, width_, CV_32F), sample;
    for (const SE3& T : settings.T_w_c_exposure) {
      RenderRadiance(T, &sample, nullptr, threads);
      sum += sample;
    }
    frame.radiance = sum / static_cast<double>(settings.T_w_c_exposure.size());
  }
  if (options_.optical_blur_sigma_px > 0.0) {
    cv::GaussianBlur(frame.radiance, frame.radiance, cv::Size(0, 0), options_.optical_blur_sigma_px,
                     options_.optical_blur_sigma_px, cv::BORDER_REPLICATE);
  }
  // Photometry: I = t V B, then noise and quantization.
  frame.radiance = frame.radiance.mul(vignette_, settings.exposure_gain);
  frame.image.create(height_, width_, CV_8U);
  ParallelRows(height_, threads, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      const float* in = frame.radiance.ptr<float>(y);
      uint8_t* out = frame.image.ptr<uint8_t>(y);
      for (int x = 0; x < width_; ++x) {
        double value = in[x];
        if (settings.sensor_noise) {
          const double sigma = std::sqrt(options_.read_noise * options_.read_noise +
                                         options_.shot_noise_gain * std::max(0.0, value));
          value += sigma * Gaussian(settings.seed, 0x1000000 + settings.frame_index,
                                    static_cast<uint64_t>(y) * width_ + x);
        }
        out[x] = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      }
    }
  });
  return frame;
}

}  // namespace dvio::synth
