// One factor written three ways, checked against each other and by the library's Jacobian
// checker (graph/jacobian_checker.h): a 3D point observed in the body frame,
//     r = T_w_b^-1 p_w - measured_b = R^T (p_w - t) - measured_b,
// on an SE3 pose and a Vector3 point.
//  1. analytic: with the right perturbation R <- R Exp(dtheta), t <- t + R dt,
//     r(dtheta, dt) ~= (I - [dtheta]x) (p_b - dt) - m, so d r/d theta = [p_b]x,
//     d r/d t = -I, d r/d p_w = R^T;
//  2. numeric: central differences through the optimizer's retraction (NumericalJacobian);
//  3. Ceres autodiff: the residual as a templated functor on the ambient parameters
//     (qx qy qz qw tx ty tz), differentiated by ceres::AutoDiffCostFunction and mapped to
//     tangent coordinates by the SE3Manifold's PlusJacobian (solvers/ceres_bridge.h).
// Then the three solve the same small problem (a pose from 12 observed points) with dvio's LM.
//   build/bin/custom_factor        (exit code 0 iff all checks pass)
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cstdio>

#include "dvio/factors/prior_factor.h"
#include "dvio/graph/factor.h"
#include "dvio/graph/jacobian_checker.h"
#include "dvio/solvers/ceres_bridge.h"
#include "dvio/solvers/optimizer.h"

namespace dvio {

using PointFactorBase = SizedFactor<3, SE3, Eigen::Vector3d>;

// 1. Analytic.
class AnalyticPointFactor final : public PointFactorBase {
 public:
  AnalyticPointFactor(Key x, Key l, const Eigen::Vector3d& measured_b, NoiseModel noise)
      : PointFactorBase({x, l}, std::move(noise)), measured_b_(measured_b) {}
  Residual Evaluate(const SE3& T_w_b, const Eigen::Vector3d& p_w, Jacobian<SE3>* d_res_d_T,
                    Jacobian<Eigen::Vector3d>* d_res_d_p) const override {
    const Eigen::Matrix3d Rt = T_w_b.rotation().matrix().transpose();
    const Eigen::Vector3d p_b = Rt * (p_w - T_w_b.translation());
    if (d_res_d_T) {
      d_res_d_T->leftCols<3>() = SO3::Hat(p_b);
      d_res_d_T->rightCols<3>() = -Eigen::Matrix3d::Identity();
    }
    if (d_res_d_p) *d_res_d_p = Rt;
    return p_b - measured_b_;
  }
  std::string Name() const override { return "AnalyticPointFactor"; }

 private:
  Eigen::Vector3d measured_b_;
};

// 2. Numeric: only the residual is written; Jacobians by central differences.
class NumericPointFactor final : public PointFactorBase {
 public:
  NumericPointFactor(Key x, Key l, const Eigen::Vector3d& measured_b, NoiseModel noise)
      : PointFactorBase({x, l}, std::move(noise)), measured_b_(measured_b) {}
  Residual Evaluate(const SE3& T_w_b, const Eigen::Vector3d& p_w, Jacobian<SE3>* d_res_d_T,
                    Jacobian<Eigen::Vector3d>* d_res_d_p) const override {
    if (d_res_d_T || d_res_d_p) {
      Values at;
      at.Insert(keys()[0], T_w_b);
      at.Insert(keys()[1], p_w);
      if (d_res_d_T) *d_res_d_T = NumericalJacobian(*this, at, 0);
      if (d_res_d_p) *d_res_d_p = NumericalJacobian(*this, at, 1);
    }
    return T_w_b.rotation().inverse() * (p_w - T_w_b.translation()) - measured_b_;
  }
  std::string Name() const override { return "NumericPointFactor"; }

 private:
  Eigen::Vector3d measured_b_;
};

// 3. Ceres autodiff on ambient parameters.
struct PointFunctor {
  Eigen::Vector3d measured_b;
  template <typename T>
  bool operator()(const T* pose, const T* point, T* residual) const {
    // Ceres' quaternions are (w, x, y, z); dvio's ambient order is (x, y, z, w). Conjugate: R^T.
    const T q_inv[4] = {pose[3], -pose[0], -pose[1], -pose[2]};
    const T d[3] = {point[0] - pose[4], point[1] - pose[5], point[2] - pose[6]};
    T p_b[3];
    ceres::QuaternionRotatePoint(q_inv, d, p_b);
    for (int i = 0; i < 3; ++i) residual[i] = p_b[i] - T(measured_b(i));
    return true;
  }
};

class AutodiffPointFactor final : public PointFactorBase {
 public:
  AutodiffPointFactor(Key x, Key l, const Eigen::Vector3d& measured_b, NoiseModel noise)
      : PointFactorBase({x, l}, std::move(noise)),
        cost_(new PointFunctor{measured_b}) {}
  Residual Evaluate(const SE3& T_w_b, const Eigen::Vector3d& p_w, Jacobian<SE3>* d_res_d_T,
                    Jacobian<Eigen::Vector3d>* d_res_d_p) const override {
    const std::vector<double> pose = ToAmbient(T_w_b);
    const double* params[2] = {pose.data(), p_w.data()};
    Eigen::Matrix<double, 3, 7, Eigen::RowMajor> j_pose;
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> j_point;
    double* jacobians[2] = {j_pose.data(), j_point.data()};
    Residual r;
    cost_.Evaluate(params, r.data(), jacobians);
    if (d_res_d_T) {
      Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus;
      SE3Manifold().PlusJacobian(pose.data(), plus.data());
      *d_res_d_T = j_pose * plus;   // ambient -> tangent: J_tangent = J_ambient * P
    }
    if (d_res_d_p) *d_res_d_p = j_point;
    return r;
  }
  std::string Name() const override { return "AutodiffPointFactor"; }

 private:
  ceres::AutoDiffCostFunction<PointFunctor, 3, 7, 3> cost_;
};

}  // namespace dvio

int main() {
  using namespace dvio;
  bool ok = true;
  const SE3 truth(SO3::Exp(Eigen::Vector3d(0.3, -0.5, 1.2)), Eigen::Vector3d(1, -2, 0.5));
  Values base;
  base.Insert(X(0), truth);
  base.Insert(L(0), Eigen::Vector3d(4, 1, -2));
  const Eigen::Vector3d measured(0.5, 2.0, -1.0);  // far from the truth: large residuals
  const NoiseModel noise = NoiseModel::Isotropic(3, 0.1);
  const AnalyticPointFactor analytic(X(0), L(0), measured, noise);
  const NumericPointFactor numeric(X(0), L(0), measured, noise);
  const AutodiffPointFactor autodiff(X(0), L(0), measured, noise);
  for (int point = 0; point < 5; ++point) {
    const Values x = RandomlyPerturbed(base, 0.7, 100 + point);
    for (const Factor* f : std::initializer_list<const Factor*>{&analytic, &numeric, &autodiff}) {
      JacobianCheckOptions o;
      o.abs_tol = 1e-5;  // the numeric factor's own differences are checked by differences
      const JacobianCheckReport report = CheckJacobians(*f, x, o);
      std::printf("point %d %-22s %s\n", point, f->Name().c_str(), report.ok ? "ok" : "FAILED");
      if (!report.ok) std::printf("%s\n", report.ToString().c_str());
      ok = ok && report.ok;
    }
    // The three agree with each other.
    Eigen::Matrix<double, 3, 6> ja, jn, jd;
    Eigen::Matrix3d pa, pn, pd;
    double r[3];
    double* a[2] = {ja.data(), pa.data()};
    double* n[2] = {jn.data(), pn.data()};
    double* d[2] = {jd.data(), pd.data()};
    analytic.EvaluateUnwhitened(x, r, a);
    numeric.EvaluateUnwhitened(x, r, n);
    autodiff.EvaluateUnwhitened(x, r, d);
    const double diff_num = std::max((ja - jn).cwiseAbs().maxCoeff(), (pa - pn).cwiseAbs().maxCoeff());
    const double diff_ad = std::max((ja - jd).cwiseAbs().maxCoeff(), (pa - pd).cwiseAbs().maxCoeff());
    std::printf("  max |analytic - numeric| %.2e, max |analytic - autodiff| %.2e\n", diff_num, diff_ad);
    ok = ok && diff_num < 1e-5 && diff_ad < 1e-12;
  }

  // Solve a pose from 12 known points with each variant.
  for (int variant = 0; variant < 3; ++variant) {
    FactorGraph graph;
    Values values;
    values.Insert(X(0), SE3());
    std::set<Key> fixed;
    for (int k = 0; k < 12; ++k) {
      const Eigen::Vector3d p_w(std::cos(k), std::sin(2.0 * k), 0.3 * k - 1.5);
      const Eigen::Vector3d m = truth.inverse() * p_w;
      values.Insert(L(k), p_w);
      fixed.insert(L(k));
      if (variant == 0) graph.Emplace<AnalyticPointFactor>(X(0), L(k), m, noise);
      if (variant == 1) graph.Emplace<NumericPointFactor>(X(0), L(k), m, noise);
      if (variant == 2) graph.Emplace<AutodiffPointFactor>(X(0), L(k), m, noise);
    }
    const OptimizerSummary s = Optimizer(graph, OptimizerOptions{}, fixed).Optimize(&values);
    const double err = truth.Local(values.at<SE3>(X(0))).norm();
    std::printf("variant %d: %zu iterations, final cost %.3e, pose error %.2e (%s)\n", variant,
                s.iterations.size(), s.final_cost, err, s.termination.c_str());
    ok = ok && err < 1e-6;
  }
  std::printf("%s\n", ok ? "all checks passed" : "CHECKS FAILED");
  return ok ? 0 : 1;
}
