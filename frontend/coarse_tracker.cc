// Coarse-to-fine direct alignment (PAPER.md eq. 12-13; DSO TPAMI 2018, sec. IV-A).
#include "dvio/frontend/coarse_tracker.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <functional>
#include <map>

#include "dvio/solvers/trust_region.h"

namespace dvio {

TrustRegionOptions TrackerTrustRegionOptions(const CoarseTrackerOptions& options, int max_iterations) {
  TrustRegionOptions o = MultiplicativeLmOptions({.max_iterations = max_iterations,
                                                  .initial_lambda = options.lambda_initial,
                                                  .lambda_decrease = options.lambda_decrease,
                                                  .lambda_increase = options.lambda_increase,
                                                  .min_lambda = options.lambda_min,
                                                  .max_lambda = options.lambda_max});
  o.step_norm_tolerance = options.convergence_step;
  return o;
}

namespace {

using Matrix8d = Eigen::Matrix<double, 8, 8>;
using Vector8d = Eigen::Matrix<double, 8, 1>;

// One pyramid level of the tracker as a trust-region problem over [dtheta, dp, a, b]
// (frontend left increment T <- (Exp(dtheta), dp) T). Its cost is the mean energy per
// valid residual, which is what the accept test compares (the set of valid residuals
// changes with the pose); a candidate's Linearize (H, g) is computed with its energy and
// kept, so an accepted step costs no extra accumulation.
class TrackerLevelProblem final : public TrustRegionProblem {
 public:
  using Prior = std::function<void(const AffineBrightness&, double*, Matrix8d*, Vector8d*)>;
  struct State {
    SE3 T;
    AffineBrightness ab;
    Matrix8d H;
    Vector8d g;
    double E = 0;
    int n = 0, n_out = 0;
  };
  TrackerLevelProblem(const CoarseTracker& tracker, const ImagePyramid& current, int level, double cutoff,
                      const Prior& prior, State start)
      : tracker_(tracker), current_(current), level_(level), cutoff_(cutoff), prior_(prior), state_(std::move(start)) {}
  const State& state() const { return state_; }

  int NumParameters() const override { return 8; }
  double Linearize() override {
    b_ = -state_.g;
    return MeanEnergy(state_);
  }
  const Eigen::VectorXd& Rhs() const override { return b_; }
  void HessianDiagonal(Eigen::VectorXd* d) const override { *d = state_.H.diagonal(); }
  bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs, Eigen::VectorXd* dx, double* residual_dot,
                   IterationSummary* it) override {
    // D = diag(H) (Scaling::kDiagonal): H_ii + lambda H_ii as the product H_ii (1 + lambda).
    Matrix8d Hl = state_.H;
    if (damping) {
      for (int i = 0; i < 8; ++i) Hl(i, i) *= 1.0 + it->lambda;
    }
    const Vector8d inc = Hl.ldlt().solve(Vector8d(rhs));
    *dx = inc;
    *residual_dot = 0;
    return inc.allFinite();
  }
  double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
    const CoarseTrackerOptions& o = tracker_.options();
    State& c = candidate_[slot];
    c.T = ApplyLeftIncrement(state_.T, step.head<6>());
    c.ab = {state_.ab.a + (o.estimate_a ? step[6] : 0.0), state_.ab.b + (o.estimate_b ? step[7] : 0.0)};
    c.E = tracker_.Linearize(current_, level_, c.T, c.ab, cutoff_, &c.H, &c.g, &c.n, &c.n_out);
    prior_(c.ab, &c.E, &c.H, &c.g);
    return c.n >= 6 ? MeanEnergy(c) : std::numeric_limits<double>::infinity();
  }
  void AcceptCandidate(int slot) override { std::swap(state_, candidate_[slot]); }
  double StateNorm() const override { return 0.0; }
  double StepNorm(const Eigen::VectorXd& dx) const override { return Vector8d(dx).norm(); }

 private:
  static double MeanEnergy(const State& s) { return s.E / std::max(1, s.n); }
  const CoarseTracker& tracker_;
  const ImagePyramid& current_;
  const int level_;
  const double cutoff_;
  const Prior& prior_;
  State state_;
  State candidate_[2];
  Eigen::VectorXd b_;
};

}  // namespace

const char* ToString(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kOk: return "ok";
    case TrackingStatus::kNoReference: return "no_reference";
    case TrackingStatus::kTooFewPoints: return "too_few_points";
    case TrackingStatus::kDiverged: return "diverged";
  }
  return "unknown";
}

SE3 ConstantVelocityStart(const SE3& T_last_ref, const SE3& T_prev_ref) {
  return (T_last_ref * T_prev_ref.inverse()) * T_last_ref;
}

void CoarseTracker::SetReference(const ImagePyramid& reference, const PinholeCamera& camera,
                                 const std::vector<ReferencePoint>& points) {
  levels_.clear();
  const int n = std::min(options_.num_levels, reference.num_levels());
  const float border = kPatternRadius + 1.0f;
  for (int l = 0; l < n; ++l) {
    Level level;
    level.camera = camera.AtLevel(l);
    const PyramidLevel& img = reference.level(l);
    // Cell averages (weighted) of pixel and inverse depth; level 0 keeps every point.
    struct Acc { double w = 0, x = 0, y = 0, idepth = 0; };
    std::map<std::pair<int, int>, Acc> cells;
    std::vector<Acc> singles;
    const double s = std::ldexp(1.0, -l);
    for (const ReferencePoint& p : points) {
      if (!(p.idepth > 0.0) || !std::isfinite(p.idepth) || !(p.weight > 0.0)) continue;
      const double x = (p.pixel.x() + 0.5) * s - 0.5, y = (p.pixel.y() + 0.5) * s - 0.5;
      Acc a{p.weight, p.weight * x, p.weight * y, p.weight * p.idepth};
      if (l == 0) {
        singles.push_back(a);
        continue;
      }
      Acc& c = cells[{static_cast<int>(std::lround(y)), static_cast<int>(std::lround(x))}];
      c.w += a.w;
      c.x += a.x;
      c.y += a.y;
      c.idepth += a.idepth;
    }
    if (l > 0) {
      for (const auto& [key, acc] : cells) singles.push_back(acc);
    }
    for (const Acc& a : singles) {
      LevelPoint lp;
      lp.pixel = Eigen::Vector2d(a.x / a.w, a.y / a.w);
      lp.idepth = a.idepth / a.w;
      if (!img.Inside(static_cast<float>(lp.pixel.x()), static_cast<float>(lp.pixel.y()), border)) continue;
      lp.ray = Eigen::Vector3d((lp.pixel.x() - level.camera.cx()) / level.camera.fx(),
                               (lp.pixel.y() - level.camera.cy()) / level.camera.fy(), 1.0);
      for (int k = 0; k < kPatternSize; ++k) {
        lp.ref_intensity[k] = img.InterpolateIntensity(
            static_cast<float>(lp.pixel.x() + kResidualPattern[k][0]),
            static_cast<float>(lp.pixel.y() + kResidualPattern[k][1]));
      }
      level.points.push_back(lp);
    }
    levels_.push_back(std::move(level));
  }
}

double CoarseTracker::Linearize(const ImagePyramid& current, int level_index, const SE3& T_cur_ref,
                                const AffineBrightness& ab, double cutoff,
                                Eigen::Matrix<double, 8, 8>* H, Eigen::Matrix<double, 8, 1>* g,
                                int* num_residuals, int* num_outliers) const {
  const Level& level = levels_.at(level_index);
  const PyramidLevel& img = current.level(level_index);
  H->setZero();
  g->setZero();
  *num_residuals = 0;
  *num_outliers = 0;
  double energy = 0.0;
  const double ea = std::exp(ab.a), k = options_.huber_threshold;
  const float border = kPatternRadius + 1.0f;
  const bool est_a = options_.estimate_a, est_b = options_.estimate_b;
  for (const LevelPoint& p : level.points) {
    Eigen::Vector2d u;
    Matrix26 d_u_d_xi;
    if (!ProjectReferencePoint(level.camera, T_cur_ref, p.ray, p.idepth, &u, &d_u_d_xi)) continue;
    if (!img.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), border)) continue;
    // Factored accumulation (DSO): the pattern shares d u / d xi (D, 2x6), so the pose part
    // of J is grad^T D and the point's normal equations are D^T (sum w grad grad^T) D etc.;
    // sums in the 2-D gradient space, mapped through D once per point.
    Eigen::Matrix2d gg = Eigen::Matrix2d::Zero();
    Eigen::Vector2d g_a = Eigen::Vector2d::Zero(), g_b = Eigen::Vector2d::Zero(), g_r = Eigen::Vector2d::Zero();
    double aa = 0.0, ab_ = 0.0, bb = 0.0, ra = 0.0, rb = 0.0;
    bool any = false;
    for (int i = 0; i < kPatternSize; ++i) {
      const Eigen::Vector3f s = img.Interpolate(static_cast<float>(u.x() + kResidualPattern[i][0]),
                                                static_cast<float>(u.y() + kResidualPattern[i][1]));
      const double r = s[0] - (ea * p.ref_intensity[i] + ab.b);
      ++*num_residuals;
      const double abs_r = std::abs(r);
      if (abs_r > cutoff) {
        ++*num_outliers;
        energy += cutoff * cutoff;
        continue;
      }
      const double w = abs_r <= k ? 1.0 : k / abs_r;
      energy += abs_r <= k ? r * r : k * (2.0 * abs_r - k);
      const Eigen::Vector2d grad(s[1], s[2]);
      const double ja = est_a ? -ea * p.ref_intensity[i] : 0.0, jb = est_b ? -1.0 : 0.0;
      const Eigen::Vector2d wg = w * grad;
      gg.noalias() += wg * grad.transpose();
      g_a += wg * ja;
      g_b += wg * jb;
      g_r += wg * r;
      aa += w * ja * ja;
      ab_ += w * ja * jb;
      bb += w * jb * jb;
      ra += w * r * ja;
      rb += w * r * jb;
      any = true;
    }
    if (!any) continue;
    H->topLeftCorner<6, 6>().noalias() += d_u_d_xi.transpose() * gg * d_u_d_xi;
    H->block<6, 1>(0, 6).noalias() += d_u_d_xi.transpose() * g_a;
    H->block<6, 1>(0, 7).noalias() += d_u_d_xi.transpose() * g_b;
    (*H)(6, 6) += aa;
    (*H)(6, 7) += ab_;
    (*H)(7, 7) += bb;
    g->head<6>().noalias() += d_u_d_xi.transpose() * g_r;
    (*g)(6) += ra;
    (*g)(7) += rb;
  }
  *H = H->selfadjointView<Eigen::Upper>();
  if (!options_.estimate_a) (*H)(6, 6) = 1.0;
  if (!options_.estimate_b) (*H)(7, 7) = 1.0;
  return energy;
}

TrackingResult CoarseTracker::Track(const ImagePyramid& current, const SE3& T_cur_ref_init,
                                    const AffineBrightness& brightness_init) const {
  TrackingResult result;
  result.T_cur_ref = T_cur_ref_init;
  result.brightness = brightness_init;
  if (levels_.empty()) return result;
  const int num_levels = std::min<int>(levels_.size(), current.num_levels());
  result.level_rmse.assign(num_levels, 0.0);
  SE3 T = T_cur_ref_init;
  AffineBrightness ab = brightness_init;
  const double wp = options_.brightness_prior;
  const TrackerLevelProblem::Prior add_prior = [&](const AffineBrightness& x, double* E,
                                                   Eigen::Matrix<double, 8, 8>* H, Eigen::Matrix<double, 8, 1>* g) {
    if (wp <= 0.0) return;
    const double da = x.a - brightness_init.a, db = x.b - brightness_init.b;
    *E += wp * (da * da + db * db);
    (*H)(6, 6) += wp;
    (*H)(7, 7) += wp;
    (*g)(6) += wp * da;
    (*g)(7) += wp * db;
  };
  Eigen::Matrix<double, 8, 8> H;
  Eigen::Matrix<double, 8, 1> g;
  int n = 0, n_out = 0;
  double cutoff = options_.outlier_cutoff;
  for (int level = num_levels - 1; level >= 0; --level) {
    cutoff = options_.outlier_cutoff;
    double E = Linearize(current, level, T, ab, cutoff, &H, &g, &n, &n_out);
    for (int tries = 0; tries < 3 && n > 0 && n_out > options_.max_outlier_fraction * n; ++tries) {
      cutoff *= 2.0;
      E = Linearize(current, level, T, ab, cutoff, &H, &g, &n, &n_out);
    }
    add_prior(ab, &E, &H, &g);
    const int max_it = level < static_cast<int>(options_.max_iterations.size())
                           ? options_.max_iterations[level] : options_.max_iterations.back();
    if (n >= 6) {
      TrackerLevelProblem problem(*this, current, level, cutoff, add_prior, {T, ab, H, g, E, n, n_out});
      const TrustRegionSummary s = TrustRegionMinimizer(TrackerTrustRegionOptions(options_, max_it)).Minimize(&problem);
      result.iterations += static_cast<int>(s.iterations.size());
      const TrackerLevelProblem::State& st = problem.state();
      T = st.T;
      ab = st.ab;
      H = st.H;
      g = st.g;
      E = st.E;
      n = st.n;
      n_out = st.n_out;
    }
    result.level_rmse[level] = n > 0 ? std::sqrt(E / n) : 0.0;
  }
  result.T_cur_ref = T;
  result.brightness = ab;
  result.num_residuals = n;
  result.num_outliers = n_out;
  result.inlier_fraction = n > 0 ? 1.0 - static_cast<double>(n_out) / n : 0.0;
  result.rmse = result.level_rmse.empty() ? 0.0 : result.level_rmse[0];
  // Pose information: Schur complement of the brightness block.
  const Eigen::Matrix<double, 6, 6> Hpp = H.topLeftCorner<6, 6>();
  const Eigen::Matrix<double, 6, 2> Hpb = H.topRightCorner<6, 2>();
  const Eigen::Matrix2d Hbb = H.bottomRightCorner<2, 2>();
  // In the tracker's internal left tangent; the result holds only the graph convention.
  const Matrix6d information_left = (Hpp - Hpb * Hbb.ldlt().solve(Hpb.transpose())) /
                                    (options_.photometric_sigma * options_.photometric_sigma);
  result.information_right = InformationRightOfCurRef(T, information_left);
  result.information_ref_cur = InformationRightOfRefCur(T, information_left);
  // Flow statistics on level 0.
  const Level& l0 = levels_[0];
  double sf = 0, st = 0, sr = 0;
  int nf = 0;
  const SE3 T_trans(SO3(), T.translation()), T_rot(T.rotation(), Eigen::Vector3d::Zero());
  for (const LevelPoint& p : l0.points) {
    Eigen::Vector2d uf, ut, ur;
    if (!ProjectReferencePoint(l0.camera, T, p.ray, p.idepth, &uf) ||
        !ProjectReferencePoint(l0.camera, T_trans, p.ray, p.idepth, &ut) ||
        !ProjectReferencePoint(l0.camera, T_rot, p.ray, p.idepth, &ur)) {
      continue;
    }
    sf += (uf - p.pixel).squaredNorm();
    st += (ut - p.pixel).squaredNorm();
    sr += (ur - p.pixel).squaredNorm();
    ++nf;
  }
  if (nf > 0) {
    result.flow_full = std::sqrt(sf / nf);
    result.flow_translation = std::sqrt(st / nf);
    result.flow_rotation = std::sqrt(sr / nf);
  }
  if (n < options_.min_residuals) {
    result.status = TrackingStatus::kTooFewPoints;
  } else if (!T.translation().allFinite() || result.rmse > options_.max_rmse ||
             result.inlier_fraction < options_.min_inlier_fraction ||
             std::abs(ab.a) > options_.max_abs_log_gain) {
    result.status = TrackingStatus::kDiverged;
  } else {
    result.status = TrackingStatus::kOk;
  }
  return result;
}

}  // namespace dvio
