// A new factor as a newcomer writes one: a GPS position fix of an antenna mounted at a lever
// arm l_b from the body origin,
//     r = t_w_b + R_w_b l_b - p_w_gps           (3 residuals, one SE3 variable).
// With the optimizer's right perturbation (graph/conventions.h: R <- R Exp(dtheta),
// t <- t + R dt), r(dtheta, dt) ~= r + R dt - R [l_b]x dtheta, so
//     d r / d theta = -R [l_b]x,   d r / d t = R.
// The program (1) checks the Jacobians with the library's checker at random poses with
// large residuals (the unwhitened Jacobians; a robust kernel only rescales them), (2) shows the checker naming the wrong
// block of a factor whose translation Jacobian was written as the identity, and (3) fuses
// GPS with odometry on a small trajectory: modelling the lever arm brings the position error
// to the noise level, ignoring it does not.
//   build/bin/gps_factor        (exit code 0 iff all checks pass; a CTest test)
#include <cmath>
#include <cstdio>
#include <random>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/graph/factor.h"
#include "dvio/graph/factor_graph.h"
#include "dvio/graph/jacobian_checker.h"
#include "dvio/solvers/optimizer.h"

namespace dvio {

class GpsFactor final : public SizedFactor<3, SE3> {
 public:
  GpsFactor(Key pose, const Eigen::Vector3d& p_w_gps, const Eigen::Vector3d& lever_b,
            NoiseModel noise, std::shared_ptr<const RobustKernel> kernel = nullptr)
      : SizedFactor({pose}, std::move(noise), std::move(kernel)), p_w_gps_(p_w_gps),
        lever_b_(lever_b) {}

  Residual Evaluate(const SE3& T_w_b, Jacobian<SE3>* d_res_d_T) const override {
    const Eigen::Matrix3d R = T_w_b.rotation().matrix();
    if (d_res_d_T) {
      d_res_d_T->leftCols<3>() = -R * SO3::Hat(lever_b_);
      d_res_d_T->rightCols<3>() = R;
    }
    return T_w_b.translation() + R * lever_b_ - p_w_gps_;
  }
  std::string Name() const override { return "GpsFactor"; }

 private:
  Eigen::Vector3d p_w_gps_, lever_b_;
};

// The mistake the checker must catch: the translation block written as the identity.
class WrongGpsFactor final : public SizedFactor<3, SE3> {
 public:
  WrongGpsFactor(Key pose, const Eigen::Vector3d& p_w_gps, const Eigen::Vector3d& lever_b)
      : SizedFactor({pose}, NoiseModel::Unit(3)), p_w_gps_(p_w_gps), lever_b_(lever_b) {}
  Residual Evaluate(const SE3& T_w_b, Jacobian<SE3>* d_res_d_T) const override {
    const Eigen::Matrix3d R = T_w_b.rotation().matrix();
    if (d_res_d_T) {
      d_res_d_T->leftCols<3>() = -R * SO3::Hat(lever_b_);
      d_res_d_T->rightCols<3>() = Eigen::Matrix3d::Identity();
    }
    return T_w_b.translation() + R * lever_b_ - p_w_gps_;
  }
  std::string Name() const override { return "WrongGpsFactor"; }

 private:
  Eigen::Vector3d p_w_gps_, lever_b_;
};

SE3 RandomPose(std::mt19937& rng, double scale) {
  std::normal_distribution<double> n(0.0, 1.0);
  return SE3(SO3::Exp(Eigen::Vector3d(n(rng), n(rng), n(rng))),
             scale * Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

// Mean position error of the optimized trajectory; `lever_b` is what the factors assume.
double FuseGpsAndOdometry(const Eigen::Vector3d& lever_true, const Eigen::Vector3d& lever_b) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const int kPoses = 40;
  std::vector<SE3> truth;
  for (int k = 0; k < kPoses; ++k) {  // a turning, pitching flight along a 20 m circle
    const double a = 0.15 * k;
    truth.emplace_back(SO3::Exp(Eigen::Vector3d(0.1 * std::sin(a), 0.2 * std::cos(a), a)),
                       Eigen::Vector3d(10 * std::cos(a), 10 * std::sin(a), 2 + std::sin(a)));
  }
  FactorGraph graph;
  Values x;
  const double gps_sigma = 0.05, odo_t = 0.02, odo_r = 0.002;
  Eigen::VectorXd odo_sigmas(6);
  odo_sigmas << Eigen::Vector3d::Constant(odo_r), Eigen::Vector3d::Constant(odo_t);
  SE3 dead_reckoned = truth[0];
  for (int k = 0; k < kPoses; ++k) {
    const Eigen::Vector3d antenna = truth[k].translation() + truth[k].rotation() * lever_true;
    graph.Emplace<GpsFactor>(X(k), antenna + gps_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng)),
                             lever_b, NoiseModel::Isotropic(3, gps_sigma));
    if (k > 0) {
      Eigen::Matrix<double, 6, 1> noise;
      for (int i = 0; i < 6; ++i) noise(i) = n(rng) * odo_sigmas(i);
      const SE3 measured = (truth[k - 1].inverse() * truth[k]) *
                           SE3(SO3::Exp(noise.head<3>()), noise.tail<3>());
      graph.Emplace<BetweenFactor<SE3>>(X(k - 1), X(k), measured, NoiseModel::Diagonal(odo_sigmas));
      dead_reckoned = dead_reckoned * measured;
    }
    x.Insert(X(k), SE3(dead_reckoned.rotation(), dead_reckoned.translation() + Eigen::Vector3d(1, -1, 0.5)));
  }
  Optimizer(graph, OptimizerOptions{}).Optimize(&x);
  double error = 0.0;
  for (int k = 0; k < kPoses; ++k) {
    error += (x.at<SE3>(X(k)).translation() - truth[k].translation()).norm() / kPoses;
  }
  return error;
}

int Run() {
  bool ok = true;
  std::mt19937 rng(3);
  const Eigen::Vector3d lever(0.3, -0.1, 0.5);
  // (1) The checker at random poses with large residuals (fixes 10-100 m away).
  for (int trial = 0; trial < 6; ++trial) {
    Values at;
    at.Insert(X(0), RandomPose(rng, 20.0));
    const Eigen::Vector3d fix = RandomPose(rng, 50.0).translation();
    const GpsFactor factor(X(0), fix, lever, NoiseModel::Isotropic(3, 0.05));
    const JacobianCheckReport report = CheckJacobians(factor, at);
    std::printf("check %d  |r| = %7.2f m  max abs error %.2e  %s\n", trial, report.residual.norm(),
                report.blocks[0].max_abs_error, report.ok ? "ok" : "FAILED");
    ok = ok && report.ok && report.residual.norm() > 1.0;
  }
  // (2) The wrong factor fails, and the report names its only block, x0.
  Values at;
  at.Insert(X(0), RandomPose(rng, 5.0));
  const JacobianCheckReport wrong = CheckJacobians(WrongGpsFactor(X(0), Eigen::Vector3d(1, 2, 3), lever), at);
  std::printf("wrong translation Jacobian: %s (block %s)\n", wrong.ok ? "NOT caught" : "caught",
              wrong.blocks[0].key.ToString().c_str());
  ok = ok && !wrong.ok && !wrong.blocks[0].ok;
  // (3) Fusion: with the lever arm modelled vs ignored.
  const double modelled = FuseGpsAndOdometry(lever, lever);
  const double ignored = FuseGpsAndOdometry(lever, Eigen::Vector3d::Zero());
  std::printf("mean position error: lever arm modelled %.4f m, ignored %.4f m\n", modelled, ignored);
  // Per fix the 3D GPS noise is ~0.087 m (sqrt(3) x 0.05); fused with odometry the error must
  // be below that with the lever arm, and the ignored 0.58 m offset must show.
  ok = ok && modelled < 0.087 && ignored > 5.0 * modelled;
  std::printf("%s\n", ok ? "all checks passed" : "CHECKS FAILED");
  return ok ? 0 : 1;
}

}  // namespace dvio

int main() { return dvio::Run(); }
