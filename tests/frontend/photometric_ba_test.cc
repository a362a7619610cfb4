// Windowed photometric BA (frontend/photometric_ba.h): the pair residual's Jacobian w.r.t.
// host and target keyframe (pose through the BA's retraction, brightness) and inverse depth
// by central differences, with large residuals; one LM step against a dense Gauss-Newton
// reference without the Schur complement; and convergence on noise-free rendered frames.
#include "dvio/frontend/photometric_ba.h"

#include <gtest/gtest.h>

#include <random>

#include "dvio/frontend/pixel_selector.h"
#include "tests/frontend/test_scene.h"

namespace dvio {
namespace {

// A smooth analytic image with its exact gradient (float interface of PyramidLevel).
struct AnalyticImage {
  bool Inside(float x, float y, float border) const {
    return x >= border && y >= border && x < 752 - 1 - border && y < 480 - 1 - border;
  }
  Eigen::Vector3f Interpolate(float xf, float yf) const {
    const double x = xf, y = yf;
    return Eigen::Vector3d(100 + 30 * std::sin(0.1 * x + 0.05 * y) + 20 * std::cos(0.04 * x - 0.1 * y),
                           3 * std::cos(0.1 * x + 0.05 * y) - 0.8 * std::sin(0.04 * x - 0.1 * y),
                           1.5 * std::cos(0.1 * x + 0.05 * y) + 2 * std::sin(0.04 * x - 0.1 * y))
        .cast<float>();
  }
};

// The BA's retraction of a keyframe: T <- T (Exp(dtheta), dp), a += da, b += db.
void Retract(const Eigen::Matrix<double, 8, 1>& x, SE3* T, AffineBrightness* ab) {
  *T = *T * SE3(SO3::Exp(x.head<3>()), x.segment<3>(3));
  ab->a += x[6];
  ab->b += x[7];
}

TEST(PhotometricBATest, PairJacobianMatchesCentralDifferences) {
  const PinholeCamera cam = testing::TestPinhole();
  const AnalyticImage image;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int checked = 0;
  double max_residual = 0.0;
  for (int trial = 0; trial < 200 && checked < 40; ++trial) {
    const SE3 T_w_h(SO3::Exp(0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng))), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const SE3 T_w_t = T_w_h * SE3(SO3::Exp(0.05 * Eigen::Vector3d(u(rng), u(rng), u(rng))),
                                  0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const AffineBrightness ab_h{0.3 * u(rng), 20 * u(rng)}, ab_t{0.3 * u(rng), 20 * u(rng)};
    const Eigen::Vector2d pixel(376 + 250 * u(rng), 240 + 150 * u(rng));
    const double rho = 0.5 + 0.4 * u(rng);
    std::array<float, kPatternSize> host;
    for (float& v : host) v = static_cast<float>(128 + 100 * u(rng));  // large residuals
    const int k = checked % kPatternSize;
    auto residual = [&](const SE3& Th, const AffineBrightness& ah, const SE3& Tt, const AffineBrightness& at,
                        double r_idepth, double* r, Vector17* J) {
      bool found = false;
      EvaluatePhotometricBAPair(cam, Th, ah, Tt, at, image, pixel, r_idepth, host, J != nullptr,
                                [&](int kk, double rk, const Vector17& Jk) {
                                  if (kk != k) return;
                                  *r = rk;
                                  if (J) *J = Jk;
                                  found = true;
                                });
      return found;
    };
    double r0;
    Vector17 J;
    if (!residual(T_w_h, ab_h, T_w_t, ab_t, rho, &r0, &J)) continue;
    max_residual = std::max(max_residual, std::abs(r0));
    // Truncation error ~ (0.1 rad/px * f h)^2 / 6 = 4e-4 relative; the float pixel
    // coordinates of the image interface add ~1e-4 px of noise, hence the tolerance below.
    const double h = 1e-3;
    Vector17 numeric;
    bool ok = true;
    for (int d = 0; d < 17; ++d) {
      double rp = 0, rm = 0;
      for (int s : {1, -1}) {
        SE3 Th = T_w_h, Tt = T_w_t;
        AffineBrightness ah = ab_h, at = ab_t;
        double rd = rho;
        Eigen::Matrix<double, 8, 1> x = Eigen::Matrix<double, 8, 1>::Zero();
        if (d < 8) {
          x[d] = s * h;
          Retract(x, &Th, &ah);
        } else if (d < 16) {
          x[d - 8] = s * h;
          Retract(x, &Tt, &at);
        } else {
          rd += s * h;
        }
        ok = ok && residual(Th, ah, Tt, at, rd, s > 0 ? &rp : &rm, nullptr);
      }
      numeric[d] = (rp - rm) / (2 * h);
    }
    if (!ok) continue;
    const double scale = std::max(1.0, J.cwiseAbs().maxCoeff());
    for (int d = 0; d < 17; ++d) {
      EXPECT_NEAR(J[d], numeric[d], 2e-3 * std::max(std::abs(numeric[d]), 0.1 * scale))
          << "entry " << d << " case " << checked;
    }
    ++checked;
  }
  EXPECT_GE(checked, 40);
  EXPECT_GT(max_residual, 50.0);  // the check covered large residuals
}

// Three keyframes of the rendered room; points of keyframe 0 and 1 with true inverse depths.
struct Window {
  testing::TestRoom room;
  PinholeCamera cam = testing::TestPinhole();
  std::vector<SE3> T_true;
  std::vector<ImagePyramid> pyramids;
  std::vector<PhotometricBAPoint> points_true;

  explicit Window(int points_per_host) {
    const SE3 T0(SO3::Exp(Eigen::Vector3d(0.05, 0.1, 0.0)), Eigen::Vector3d(0.2, -0.1, 0.3));
    T_true = {T0, T0 * SE3(SO3::Exp(Eigen::Vector3d(0.01, -0.02, 0.01)), Eigen::Vector3d(0.08, 0.01, 0.03)),
              T0 * SE3(SO3::Exp(Eigen::Vector3d(-0.01, -0.04, 0.02)), Eigen::Vector3d(0.16, -0.02, 0.05)),
              T0 * SE3(SO3::Exp(Eigen::Vector3d(0.02, -0.05, 0.0)), Eigen::Vector3d(0.22, 0.03, 0.09))};
    for (int h = 0; h < static_cast<int>(T_true.size()); ++h) {
      cv::Mat depth;
      pyramids.emplace_back(room.Render(cam, T_true[h], &depth), 3);
      if (h >= 2) continue;
      for (const SelectedPixel& p : PixelSelector().Select(pyramids.back(), points_per_host)) {
        if (p.x < 8 || p.y < 8 || p.x >= cam.width() - 8 || p.y >= cam.height() - 8) continue;
        PhotometricBAPoint b;
        b.host = h;
        b.pixel = Eigen::Vector2d(p.x, p.y);
        b.idepth = 1.0 / depth.at<float>(p.y, p.x);
        points_true.push_back(b);
      }
    }
  }
  std::vector<PhotometricBAKeyframe> Keyframes(const std::vector<SE3>& T) const {
    std::vector<PhotometricBAKeyframe> k;
    for (size_t i = 0; i < T.size(); ++i) k.push_back({T[i], {}, &pyramids[i].level(0)});
    return k;
  }
};

double RotDeg(const SE3& a, const SE3& b) { return (a.inverse() * b).rotation().Log().norm() * 180.0 / M_PI; }

TEST(PhotometricBATest, OneStepMatchesDenseGaussNewton) {
  // Small problem: 2 fixed keyframes, 2 free, ~60 points; quadratic cost (no Huber), no
  // priors, negligible damping: the Schur-complement LM step must equal the dense GN step
  // of the full system [keyframes, inverse depths].
  const Window w(40);
  const int np = static_cast<int>(w.points_true.size());
  ASSERT_GT(np, 40);
  std::vector<SE3> T = w.T_true;
  T[2] = T[2] * SE3(SO3::Exp(Eigen::Vector3d(0.001, -0.002, 0.001)), Eigen::Vector3d(0.004, -0.003, 0.002));
  T[3] = T[3] * SE3(SO3::Exp(Eigen::Vector3d(-0.002, 0.001, 0.0)), Eigen::Vector3d(-0.003, 0.002, 0.004));
  std::vector<PhotometricBAPoint> pts = w.points_true;
  for (int i = 0; i < np; ++i) pts[i].idepth *= 1.0 + 0.03 * ((i % 7) - 3) / 3.0;
  PhotometricBAOptions opt;
  opt.max_iterations = 1;
  opt.fixed_keyframes = 2;
  opt.huber_threshold = 1e9;
  opt.outlier_energy = 1e12;
  opt.lambda_initial = 1e-12;
  opt.pose_prior_weight = 0.0;
  opt.brightness_prior_weight = 0.0;

  // Dense reference: stack all residuals of in-view pairs.
  const std::vector<PhotometricBAKeyframe> k0 = w.Keyframes(T);
  const int dim = 16 + np;
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> res;
  for (int i = 0; i < np; ++i) {
    std::array<float, kPatternSize> hp;
    for (int k = 0; k < kPatternSize; ++k) {
      hp[k] = k0[pts[i].host].image->InterpolateIntensity(static_cast<float>(pts[i].pixel.x() + kResidualPattern[k][0]),
                                                          static_cast<float>(pts[i].pixel.y() + kResidualPattern[k][1]));
    }
    for (int t = 0; t < 4; ++t) {
      if (t == pts[i].host) continue;
      EvaluatePhotometricBAPair(w.cam, k0[pts[i].host].T_w_c, {}, k0[t].T_w_c, {}, *k0[t].image, pts[i].pixel,
                                pts[i].idepth, hp, true, [&](int, double r, const Vector17& J) {
                                  Eigen::VectorXd row = Eigen::VectorXd::Zero(dim);
                                  const int blocks[2] = {pts[i].host - 2, t - 2};
                                  for (int a = 0; a < 2; ++a) {
                                    if (blocks[a] >= 0) row.segment<8>(8 * blocks[a]) += J.segment<8>(8 * a);
                                  }
                                  row[16 + i] = J[16];
                                  rows.push_back(row);
                                  res.push_back(r);
                                });
    }
  }
  Eigen::MatrixXd A(rows.size(), dim);
  Eigen::VectorXd b(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    A.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
    b[static_cast<Eigen::Index>(r)] = res[r];
  }
  const Eigen::VectorXd dense = -(A.transpose() * A).ldlt().solve(A.transpose() * b);

  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(T);
  std::vector<PhotometricBAPoint> out = pts;
  const PhotometricBASummary s = RunPhotometricBA(w.cam, opt, &kfs, &out);
  ASSERT_EQ(s.accepted, 1);
  for (int f = 2; f < 4; ++f) {
    SE3 Tf = T[f];
    AffineBrightness ab;
    Retract(dense.segment<8>(8 * (f - 2)), &Tf, &ab);
    EXPECT_LT((Tf.translation() - kfs[f].T_w_c.translation()).norm(), 1e-7) << "keyframe " << f;
    EXPECT_LT(RotDeg(Tf, kfs[f].T_w_c), 1e-5) << "keyframe " << f;
    EXPECT_NEAR(kfs[f].brightness.a, ab.a, 1e-7);
    EXPECT_NEAR(kfs[f].brightness.b, ab.b, 1e-5);
  }
  for (int i = 0; i < np; ++i) EXPECT_NEAR(out[i].idepth, pts[i].idepth + dense[16 + i], 1e-7) << "point " << i;
}

TEST(PhotometricBATest, ConvergesToTruthOnRenderedFrames) {
  const Window w(600);
  std::vector<SE3> T = w.T_true;
  // Tracking-sized errors: 5-8 mm / 0.2-0.3 deg off on the free keyframes, inverse depths
  // up to 5% off (a few pixels of reprojection error at level 0).
  T[2] = T[2] * SE3(SO3::Exp(Eigen::Vector3d(0.003, -0.004, 0.002)), Eigen::Vector3d(0.005, -0.003, 0.004));
  T[3] = T[3] * SE3(SO3::Exp(Eigen::Vector3d(-0.004, 0.002, 0.001)), Eigen::Vector3d(-0.004, 0.006, -0.003));
  std::vector<PhotometricBAPoint> pts = w.points_true;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (PhotometricBAPoint& p : pts) p.idepth *= 1.0 + 0.05 * u(rng);
  std::vector<PhotometricBAKeyframe> kfs = w.Keyframes(T);
  PhotometricBAOptions opt;
  opt.fixed_keyframes = 2;
  opt.max_iterations = 30;
  opt.min_relative_decrease = 0.0;
  // Reference: the same BA started at the truth. The model has a small bias of its own
  // (level 0 only, the pattern is not warped, point-sampled textures), ~1 mm here.
  std::vector<PhotometricBAPoint> pts_ref = w.points_true;
  std::vector<PhotometricBAKeyframe> kfs_ref = w.Keyframes(w.T_true);
  const PhotometricBASummary ref = RunPhotometricBA(w.cam, opt, &kfs_ref, &pts_ref);
  const PhotometricBASummary s = RunPhotometricBA(w.cam, opt, &kfs, &pts);
  EXPECT_GT(s.accepted, 2);
  EXPECT_LT(s.final_energy, 0.5 * s.initial_energy);
  EXPECT_LT(s.final_energy, 1.05 * ref.final_energy);
  EXPECT_LT(s.num_outlier_pairs, 0.05 * s.num_pairs);
  for (int f = 2; f < 4; ++f) {
    EXPECT_LT((kfs[f].T_w_c.translation() - w.T_true[f].translation()).norm(), 2e-3) << "keyframe " << f;
    EXPECT_LT(RotDeg(kfs[f].T_w_c, w.T_true[f]), 0.05) << "keyframe " << f;
  }
  std::vector<double> rel;
  for (size_t i = 0; i < pts.size(); ++i) rel.push_back(std::abs(pts[i].idepth / w.points_true[i].idepth - 1.0));
  std::sort(rel.begin(), rel.end());
  EXPECT_LT(rel[rel.size() / 2], 0.01);  // median inverse-depth error under 1%
  EXPECT_LT(rel[rel.size() * 9 / 10], 0.05);
}

}  // namespace
}  // namespace dvio
