// Sliding-window VIO backend (PAPER.md system paragraph, eq. 14-15, 18, 19); the policy and
// its documentation are in the header. The window solve is a small dense Gauss-Newton
// written here (45-60 unknowns, first-estimate Jacobians, IMU re-integration between
// iterations: dense LDLT is the right tool); batch mode uses the solvers' optimizer
// (solvers/optimizer.h) on the full history.
#include "dvio/backend/sliding_window.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "dvio/factors/between_factor.h"
#include "dvio/factors/imu_factor.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/graph/conventions.h"
#include "dvio/graph/first_estimate_factor.h"
#include "dvio/solvers/marginalizer.h"
#include "dvio/solvers/optimizer.h"
#include "dvio/solvers/trust_region.h"

namespace dvio {
namespace {

std::string TimeTag(int64_t t_ns) { return "t=" + std::to_string(t_ns) + " ns"; }

bool AllFinite(const BackendState& s) {
  return s.T_w_b.translation().allFinite() &&
         s.T_w_b.rotation().quaternion().coeffs().allFinite() && s.v_w.allFinite() &&
         s.bias.vector().allFinite();
}

}  // namespace

TrustRegionOptions WindowTrustRegionOptions(const BackendOptions& b) {
  TrustRegionOptions o;
  o.algorithm = TrustRegionOptions::Algorithm::kLevenbergMarquardt;
  o.max_iterations = b.max_iterations;  // accepted steps (max_consecutive_rejections > 0)
  o.initial_lambda = 0.0;               // Gauss-Newton first
  o.damping_update = TrustRegionOptions::DampingUpdate::kMultiplicative;
  o.lambda_restart = b.initial_damping;
  o.lambda_increase = b.damping_factor;
  o.lambda_decrease = b.damping_factor;
  o.scaling = TrustRegionOptions::Scaling::kShiftedDiagonal;
  o.acceptance = TrustRegionOptions::Acceptance::kCostNonIncrease;
  o.acceptance_slack = b.acceptance_slack;
  o.max_consecutive_rejections = b.max_damping_attempts;
  o.rejected_step_tolerance = b.min_step_max_norm;
  o.step_max_norm_tolerance = b.step_tolerance;
  o.function_tolerance = b.relative_cost_tolerance;
  o.model_decrease_tolerance = b.relative_cost_tolerance;
  // The first-estimate fixed point is not a stationary point of the cost (J_fej^T r = 0), so
  // the stationarity check would veto every stop; no gradient / relative-step tests either.
  o.stationarity_tolerance = 0.0;
  o.gradient_tolerance = -1.0;
  o.parameter_tolerance = -1.0;
  o.step_extension = false;
  return o;
}

void ValidateBackendOptions(const BackendOptions& o) {
  if (o.num_recent_frames < 1) {
    throw std::invalid_argument("BackendOptions: num_recent_frames must be >= 1");
  }
  if (o.max_iterations < 1)
    throw std::invalid_argument("BackendOptions: max_iterations must be >= 1");
  if (o.max_damping_attempts < 1 || !(o.initial_damping > 0) || !(o.damping_factor > 1) ||
      !(o.acceptance_slack >= 0) || !(o.min_step_max_norm >= 0)) {
    throw std::invalid_argument(
        "BackendOptions: need max_damping_attempts >= 1, initial_damping > 0, damping_factor > 1, "
        "acceptance_slack >= 0, min_step_max_norm >= 0");
  }
  if (!(o.front_translation_scale_m > 0) || !(o.front_rotation_scale_rad > 0)) {
    throw std::invalid_argument(
        "BackendOptions: front_translation_scale_m and front_rotation_scale_rad must be > 0");
  }
  if (o.max_frames_per_keyframe < 0) {
    throw std::invalid_argument("BackendOptions: max_frames_per_keyframe must be >= 0");
  }
  if (!(o.relative_pose_huber >= 0) || !(o.imu_huber >= 0)) {
    throw std::invalid_argument("BackendOptions: relative_pose_huber and imu_huber must be >= 0");
  }
  if (!(o.relative_pose.information_scale > 0)) {
    throw std::invalid_argument("BackendOptions: relative_pose.information_scale must be > 0");
  }
  const double sigmas[] = {o.prior_rotation_sigma_rad,  o.prior_position_sigma_m,
                           o.prior_velocity_sigma_m_s,  o.prior_gyro_bias_sigma,
                           o.prior_accel_bias_sigma,    o.fallback_rotation_sigma_rad,
                           o.fallback_position_sigma_m, o.fallback_velocity_sigma_m_s};
  for (double v : sigmas) {
    if (!(v > 0) || !std::isfinite(v)) {
      throw std::invalid_argument(
          "BackendOptions: prior_* and fallback_* sigmas must be finite and > 0");
    }
  }
  if (o.use_imu) o.imu.Validate();
}

SlidingWindowBackend::SlidingWindowBackend(BackendOptions options, WarningSink warn)
    : options_(std::move(options)), warn_(std::move(warn)) {
  ValidateBackendOptions(options_);
  if (options_.relative_pose_huber > 0) {
    rel_kernel_ = MakeRobustKernel("huber", options_.relative_pose_huber);
  }
  if (options_.imu_huber > 0) imu_kernel_ = MakeRobustKernel("huber", options_.imu_huber);
  if (!warn_) warn_ = [](const std::string& m) { std::cerr << "backend: " << m << "\n"; };
}

void SlidingWindowBackend::AddFactor(std::shared_ptr<const Factor> factor) {
  if (options_.batch) batch_factors_.push_back(factor);
  WindowFactor entry;
  entry.linearized = Linearized(factor);
  entry.factor = std::move(factor);
  factors_.push_back(std::move(entry));
}

void SlidingWindowBackend::AddImuFactor(std::shared_ptr<const ImuFactor> factor) {
  AddFactor(factor);
  factors_.back().imu = std::move(factor);
}

std::shared_ptr<const Factor> SlidingWindowBackend::Linearized(
    const std::shared_ptr<const Factor>& factor) const {
  if (!options_.first_estimate_jacobians || fej_.empty()) return factor;
  return WithFirstEstimates(factor, fej_);
}

namespace {

// Bit-equal values (a first estimate that did not change).
bool SameBits(const Variable& a, const Variable& b) {
  if (a.index() != b.index()) return false;
  const auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() &&
           std::memcmp(x.data(), y.data(), sizeof(double) * static_cast<size_t>(x.size())) == 0;
  };
  if (const auto* x = std::get_if<SE3>(&a)) {
    const SE3& y = std::get<SE3>(b);
    return same(x->rotation().quaternion().coeffs(), y.rotation().quaternion().coeffs()) &&
           same(x->translation(), y.translation());
  }
  if (const auto* x = std::get_if<Eigen::Vector3d>(&a)) return same(*x, std::get<Eigen::Vector3d>(b));
  if (const auto* x = std::get_if<ImuBias>(&a)) {
    const ImuBias& y = std::get<ImuBias>(b);
    return same(x->gyro, y.gyro) && same(x->accel, y.accel);
  }
  if (const auto* x = std::get_if<Eigen::VectorXd>(&a)) return same(*x, std::get<Eigen::VectorXd>(b));
  return false;  // other types: never taken as unchanged (re-wrapped)
}

}  // namespace

bool SlidingWindowBackend::LinearizedIsCurrent(const WindowFactor& entry) const {
  if (!options_.first_estimate_jacobians || fej_.empty()) return entry.linearized == entry.factor;
  const auto* fe = dynamic_cast<const FirstEstimateFactor*>(entry.linearized.get());
  if (fe == nullptr) {
    // Unwrapped: current while none of its keys has a first estimate.
    if (entry.linearized != entry.factor) return false;
    for (Key key : entry.factor->keys()) {
      if (fej_.contains(key)) return false;
    }
    return true;
  }
  if (fe->wrapped() != entry.factor) return false;
  for (Key key : entry.factor->keys()) {
    const bool has_fej = fej_.contains(key);
    if (has_fej != fe->first_estimates().contains(key)) return false;
    if (has_fej && !SameBits(fej_.variable(key), fe->first_estimates().variable(key))) return false;
  }
  return true;
}

void SlidingWindowBackend::RelinearizeAtFirstEstimates() {
  // A wrapper whose first estimates did not change is kept (the same Jacobians, no new
  // wrapper per factor per frame).
  for (WindowFactor& entry : factors_) {
    if (!entry.prior && !LinearizedIsCurrent(entry)) entry.linearized = Linearized(entry.factor);
  }
}

FactorGraph SlidingWindowBackend::graph() const {
  FactorGraph graph;
  for (const WindowFactor& entry : factors_) graph.Add(entry.linearized);
  return graph;
}

void SlidingWindowBackend::Warn(const std::string& message, UpdateReport* report) {
  if (report) report->warnings.push_back(message);
  warn_(message);
}

std::vector<Key> SlidingWindowBackend::StateKeys(uint64_t id) const {
  std::vector<Key> keys;
  AppendStateKeys(id, &keys);
  return keys;
}

void SlidingWindowBackend::AppendStateKeys(uint64_t id, std::vector<Key>* keys) const {
  keys->push_back(X(id));
  if (options_.use_imu) {
    keys->push_back(V(id));
    keys->push_back(B(id));
  }
}

void SlidingWindowBackend::AddStateVariables(const BackendState& s) {
  values_.Insert(X(s.frame_id), s.T_w_b);
  if (options_.use_imu) {
    values_.Insert(V(s.frame_id), s.v_w);
    values_.Insert(B(s.frame_id), s.bias);
  }
}

uint64_t SlidingWindowBackend::reference_keyframe_id() const {
  if (states_.empty()) throw std::logic_error("SlidingWindowBackend: not initialized");
  return states_.front().frame_id;
}

void SlidingWindowBackend::Initialize(int64_t t_ns, const SE3& T_w_b, const Eigen::Vector3d& v_w,
                                      const ImuBias& bias) {
  if (!states_.empty()) throw std::logic_error("SlidingWindowBackend: initialized twice");
  BackendState s;
  s.frame_id = next_id_++;
  s.t_ns = t_ns;
  s.T_w_b = T_w_b;
  s.v_w = v_w;
  s.bias = bias;
  s.keyframe = true;
  if (!AllFinite(s)) throw std::invalid_argument("SlidingWindowBackend: non-finite initial state");
  states_.push_back(s);
  history_index_[s.frame_id] = history_.size();
  history_.push_back(s);
  tracking_good_.push_back(true);
  AddStateVariables(s);
  Eigen::VectorXd pose_sigmas(6);
  pose_sigmas << Eigen::Vector3d::Constant(options_.prior_rotation_sigma_rad),
      Eigen::Vector3d::Constant(options_.prior_position_sigma_m);
  AddFactor(
      std::make_shared<PriorFactor<SE3>>(X(s.frame_id), T_w_b, NoiseModel::Diagonal(pose_sigmas)));
  if (options_.use_imu) {
    AddFactor(std::make_shared<PriorFactor<Eigen::Vector3d>>(
        V(s.frame_id), v_w, NoiseModel::Isotropic(3, options_.prior_velocity_sigma_m_s)));
    Eigen::VectorXd bias_sigmas(6);
    bias_sigmas << Eigen::Vector3d::Constant(options_.prior_gyro_bias_sigma),
        Eigen::Vector3d::Constant(options_.prior_accel_bias_sigma);
    AddFactor(std::make_shared<PriorFactor<ImuBias>>(B(s.frame_id), bias,
                                                     NoiseModel::Diagonal(bias_sigmas)));
  }
}

bool SlidingWindowBackend::AddImuFactors(const BackendState& from, int64_t t_ns,
                                         const std::vector<ImuSample>& imu, BackendState* predicted,
                                         UpdateReport* report) {
  const uint64_t i = from.frame_id, j = predicted->frame_id;
  const double dt = NsToSeconds(t_ns - from.t_ns);
  AddFactor(std::make_shared<BiasRandomWalkFactor>(B(i), B(j), dt, options_.imu));
  try {
    ImuPreintegration pim =
        ImuPreintegration::Integrate(options_.imu, from.bias, imu, from.t_ns, t_ns, "IMU stream");
    NavState nav_i;
    nav_i.R_w_b = from.T_w_b.rotation();
    nav_i.p_w_b = from.T_w_b.translation();
    nav_i.v_w_b = from.v_w;
    const NavState nav_j = pim.Predict(nav_i, from.bias);
    if (!nav_j.p_w_b.allFinite() || !nav_j.v_w_b.allFinite()) {
      throw std::invalid_argument("IMU prediction is not finite");
    }
    predicted->T_w_b = SE3(nav_j.R_w_b, nav_j.p_w_b);
    predicted->v_w = nav_j.v_w_b;
    AddImuFactor(
        std::make_shared<ImuFactor>(X(i), V(i), X(j), V(j), B(i), std::move(pim), imu_kernel_));
    return true;
  } catch (const std::exception& e) {
    Warn(TimeTag(t_ns) + ": no IMU factor for [" + std::to_string(from.t_ns) + ", " +
             std::to_string(t_ns) + "] ns (" + e.what() +
             "); using a weak constant-velocity motion prior",
         report);
    return false;
  }
}

void SlidingWindowBackend::AddMotionPrior(const BackendState& from, const BackendState& to,
                                          UpdateReport* report) {
  (void)report;
  const double dt = std::max(NsToSeconds(to.t_ns - from.t_ns), 1e-3);
  const double sq = std::sqrt(dt);
  Eigen::VectorXd sigmas(6);
  sigmas << Eigen::Vector3d::Constant(options_.fallback_rotation_sigma_rad * sq),
      Eigen::Vector3d::Constant(options_.fallback_position_sigma_m * sq);
  AddFactor(std::make_shared<BetweenFactor<SE3>>(X(from.frame_id), X(to.frame_id),
                                                 from.T_w_b.inverse() * to.T_w_b,
                                                 NoiseModel::Diagonal(sigmas)));
  if (options_.use_imu) {
    AddFactor(std::make_shared<BetweenFactor<Eigen::Vector3d>>(
        V(from.frame_id), V(to.frame_id), Eigen::Vector3d::Zero(),
        NoiseModel::Isotropic(3, options_.fallback_velocity_sigma_m_s * sq)));
  }
}

uint64_t SlidingWindowBackend::AddFrame(int64_t t_ns, const std::vector<ImuSample>& imu,
                                        const std::optional<RelativePoseMeasurement>& measurement,
                                        UpdateReport* report) {
  UpdateReport local;
  if (!report) report = &local;
  *report = UpdateReport();
  if (states_.empty())
    throw std::invalid_argument("SlidingWindowBackend: AddFrame before Initialize");
  const BackendState prev = states_.back();
  if (t_ns <= prev.t_ns) {
    throw std::invalid_argument("SlidingWindowBackend: frame " + TimeTag(t_ns) +
                                " is not after the newest state (t=" + std::to_string(prev.t_ns) +
                                " ns)");
  }
  if (measurement && measurement->ref_frame_id != reference_keyframe_id()) {
    throw std::invalid_argument(
        "SlidingWindowBackend: frame " + TimeTag(t_ns) + " measured against frame " +
        std::to_string(measurement->ref_frame_id) + ", the reference keyframe is " +
        std::to_string(reference_keyframe_id()));
  }
  BackendState s;
  s.frame_id = next_id_++;
  s.t_ns = t_ns;
  s.bias = prev.bias;
  // Constant-velocity prediction (overwritten by the IMU or the measurement).
  const double dt = NsToSeconds(t_ns - prev.t_ns);
  s.v_w = prev.v_w;
  s.T_w_b = SE3(prev.T_w_b.rotation(), prev.T_w_b.translation() + prev.v_w * dt);
  if (!options_.use_imu && states_.size() >= 2) {
    const BackendState& pp = states_[states_.size() - 2];
    const double dt_prev = NsToSeconds(prev.t_ns - pp.t_ns);
    const Eigen::Vector3d v = (prev.T_w_b.translation() - pp.T_w_b.translation()) / dt_prev;
    s.T_w_b = SE3(prev.T_w_b.rotation(), prev.T_w_b.translation() + v * dt);
  }

  bool have_imu = false;
  if (options_.use_imu) have_imu = AddImuFactors(prev, t_ns, imu, &s, report);

  // The relative-pose factor, after checking its information.
  bool have_measurement = false;
  if (measurement) {
    Matrix6d info = options_.relative_pose.information_scale * measurement->information;
    Matrix6d fixed;
    int raised = 0;
    const bool finite_pose = measurement->T_ref_cur.translation().allFinite() &&
                             measurement->T_ref_cur.rotation().quaternion().coeffs().allFinite();
    if (!finite_pose ||
        !RegularizeInformation(info, options_.relative_pose.min_eigenvalue, &fixed, &raised)) {
      Warn(TimeTag(t_ns) + ": relative pose or its information is not finite; measurement dropped",
           report);
    } else {
      if (raised > 0) {
        Warn(TimeTag(t_ns) + ": relative-pose information not positive definite; " +
                 std::to_string(raised) + " eigenvalue(s) raised to " +
                 std::to_string(options_.relative_pose.min_eigenvalue),
             report);
      }
      const uint64_t ref = measurement->ref_frame_id;
      AddFactor(std::make_shared<RelativePoseFactor>(X(ref), X(s.frame_id), measurement->T_ref_cur,
                                                     fixed, options_.T_b_c, rel_kernel_));
      have_measurement = true;
      if (!have_imu) {
        const SE3& T_w_b_ref = states_.front().T_w_b;
        s.T_w_b = T_w_b_ref * options_.T_b_c * measurement->T_ref_cur * options_.T_b_c.inverse();
        if (options_.use_imu) s.v_w = (s.T_w_b.translation() - prev.T_w_b.translation()) / dt;
      }
    }
  }
  if (!have_imu && (options_.use_imu || !have_measurement)) {
    if (!options_.use_imu) {
      Warn(TimeTag(t_ns) + ": no measurement; using a weak constant-velocity motion prior", report);
    }
    AddMotionPrior(prev, s, report);
  }
  if (!AllFinite(s)) {
    Warn(TimeTag(t_ns) + ": prediction not finite; starting from the previous state", report);
    s.T_w_b = prev.T_w_b;
    s.v_w = prev.v_w;
    s.bias = prev.bias;
  }
  states_.push_back(s);
  history_index_[s.frame_id] = history_.size();
  history_.push_back(s);
  tracking_good_.push_back(have_measurement && measurement->tracking_good);
  AddStateVariables(s);
  ++frames_since_keyframe_;

  Solve(report);
  if (static_cast<int>(states_.size()) > 1 + options_.num_recent_frames) {
    if (options_.external_keyframes) {
      MarginalizeState(states_.size() - 2, true, report);  // the second-newest (a regular frame)
    } else {
      MarginalizeOne(report);
    }
  }
  return s.frame_id;
}

void SlidingWindowBackend::Solve(UpdateReport* report) {
  // Everything below lives in solve_ (its storage reused frame after frame).
  SolveWorkspace& ws = solve_;
  ws.ordering.clear();
  for (const BackendState& s : states_) AppendStateKeys(s.frame_id, &ws.ordering);
  ws.active = ws.ordering;
  std::sort(ws.active.begin(), ws.active.end());
  const auto is_active = [&ws](Key k) {
    return std::binary_search(ws.active.begin(), ws.active.end(), k);
  };
  ws.factors.clear();
  ws.factor_index.clear();
  for (size_t i = 0; i < factors_.size(); ++i) {
    const auto& keys = factors_[i].factor->keys();
    if (std::any_of(keys.begin(), keys.end(), is_active)) {
      ws.factors.push_back(factors_[i].linearized);
      ws.factor_index.push_back(i);
    }
  }
  // The window on the trust-region core (solvers/trust_region.h): dense linearization with
  // first-estimate Jacobians, dense LDLT, key-by-key retraction, IMU re-integration after
  // every accepted step. The core's policy options reproduce the window's Gauss-Newton
  // (WindowTrustRegionOptions).
  class WindowProblem final : public TrustRegionProblem {
   public:
    explicit WindowProblem(SlidingWindowBackend& w) : w_(w), ws_(w.solve_) {
      for (Key k : ws_.ordering) dim_ += w_.values_.Dim(k);
    }
    int NumParameters() const override { return dim_; }
    double Linearize() override {
      LinearizeDense(ws_.factors, w_.values_, ws_.ordering, &ws_.sys, &ws_.linearize_scratch);
      w_.last_H_ = ws_.sys.H;  // the full system: the covariance is the prior-anchored one
      w_.last_ordering_ = ws_.ordering;
      w_.last_dims_ = ws_.sys.dims;
      ws_.rhs = -ws_.sys.b;
      return ws_.sys.cost;
    }
    const Eigen::VectorXd& Rhs() const override { return ws_.rhs; }
    void HessianDiagonal(Eigen::VectorXd* d) const override { *d = ws_.sys.H.diagonal(); }
    bool SolveDamped(const Eigen::VectorXd* damping, const Eigen::VectorXd& rhs,
                     Eigen::VectorXd* dx, double* residual_dot, IterationSummary* it) override {
      ws_.damped = ws_.sys.H;
      if (damping) ws_.damped.diagonal() += *damping;
      ws_.ldlt.compute(ws_.damped);
      *dx = ws_.ldlt.solve(rhs);
      *residual_dot = 0;
      it->factorized = true;
      return ws_.ldlt.info() == Eigen::Success && ws_.ldlt.isPositive();
    }
    double EvaluateCandidate(const Eigen::VectorXd& step, int slot) override {
      Values& trial = ws_.trial[slot];
      trial = w_.values_;  // the map's nodes are reused (same keys as the last solve's)
      for (size_t k = 0; k < ws_.ordering.size(); ++k) {
        trial.RetractInPlace(ws_.ordering[k], step.data() + ws_.sys.offsets[k]);
      }
      double cost = 0.0;
      for (const auto& f : ws_.factors) cost += f->Error(trial);
      return cost;
    }
    void AcceptCandidate(int slot) override {
      w_.values_.swap(ws_.trial[slot]);  // the old estimate's nodes stay for the next copy
      ReintegrateImu();
    }
    double StateNorm() const override { return 0.0; }  // no relative step test
    // -g^T dx - dx^T H dx / 2 as the window always computed it.
    bool UndampedModelDecrease(const Eigen::VectorXd& dx, double* decrease) const override {
      ws_.h_dx.noalias() = ws_.sys.H * dx;
      *decrease = -ws_.sys.b.dot(dx) - 0.5 * dx.dot(ws_.h_dx);
      return true;
    }

   private:
    // Re-integrate IMU factors whose bias moved past the thresholds.
    void ReintegrateImu() {
      if (!w_.options_.use_imu) return;
      for (size_t i = 0; i < w_.factors_.size(); ++i) {
        WindowFactor& entry = w_.factors_[i];
        if (!entry.imu ||
            !std::binary_search(ws_.active.begin(), ws_.active.end(), entry.imu->bias_key())) {
          continue;
        }
        std::shared_ptr<const ImuFactor> re =
            entry.imu->Reintegrated(w_.values_.at<ImuBias>(entry.imu->bias_key()));
        if (!re) continue;
        entry.factor = re;
        entry.imu = std::move(re);
        entry.linearized = w_.Linearized(entry.factor);
        const auto pos = std::find(ws_.factor_index.begin(), ws_.factor_index.end(), i);
        if (pos != ws_.factor_index.end()) {
          ws_.factors[pos - ws_.factor_index.begin()] = entry.linearized;
        }
      }
    }

    SlidingWindowBackend& w_;
    SolveWorkspace& ws_;
    int dim_ = 0;
  };
  WindowProblem problem(*this);
  TrustRegionMinimizer(WindowTrustRegionOptions(options_))
      .Minimize(&problem, &ws.trust_region, &ws.summary);
  const TrustRegionSummary& summary = ws.summary;
  report->initial_cost = summary.initial_cost;
  report->final_cost = summary.final_cost;
  for (const IterationSummary& it : summary.iterations) report->iterations += it.step_accepted;
  if (summary.termination.rfind("no descent step", 0) == 0) {
    Warn("Gauss-Newton could not find a descent step (window of " +
             std::to_string(states_.size()) + " states); keeping the estimate",
         report);
  }
  RefreshStatesFromValues();
}

void SlidingWindowBackend::RefreshStatesFromValues() {
  for (BackendState& s : states_) {
    s.T_w_b = values_.at<SE3>(X(s.frame_id));
    if (options_.use_imu) {
      s.v_w = values_.at<Eigen::Vector3d>(V(s.frame_id));
      s.bias = values_.at<ImuBias>(B(s.frame_id));
    }
    history_[history_index_.at(s.frame_id)] = s;
  }
}

void SlidingWindowBackend::MarginalizeOne(UpdateReport* report) {
  const size_t cand = states_.size() - 2;
  const BackendState& kf = states_.front();
  const BackendState& c = states_[cand];
  const SE3 T_kf_c = kf.T_w_b.inverse() * c.T_w_b;
  const double distance = T_kf_c.translation().norm() / options_.front_translation_scale_m +
                          T_kf_c.rotation().Log().norm() / options_.front_rotation_scale_rad;
  const bool kf_too_old = options_.max_frames_per_keyframe > 0 &&
                          frames_since_keyframe_ >= options_.max_frames_per_keyframe;
  const bool front = cand >= 1 && tracking_good_[cand] && distance < 1.0 && !kf_too_old;
  MarginalizeState(front ? cand : 0, front, report);
}

void SlidingWindowBackend::MarkNewestKeyframe(UpdateReport* report) {
  if (!options_.external_keyframes) throw std::logic_error("MarkNewestKeyframe: not in external-keyframe mode");
  if (states_.empty()) throw std::logic_error("MarkNewestKeyframe: not initialized");
  UpdateReport local;
  if (!report) report = &local;
  while (states_.size() > 1) MarginalizeState(0, false, report);
  states_.front().keyframe = true;
  history_[history_index_.at(states_.front().frame_id)].keyframe = true;
  frames_since_keyframe_ = 0;
}

void SlidingWindowBackend::SetNextFrameId(uint64_t id) {
  if (id < next_id_) {
    throw std::invalid_argument("SlidingWindowBackend::SetNextFrameId(" + std::to_string(id) +
                                "): ids up to " + std::to_string(next_id_ - 1) + " are used");
  }
  next_id_ = id;
}

void SlidingWindowBackend::MarginalizeState(size_t remove, bool front, UpdateReport* report) {
  const uint64_t id = states_[remove].frame_id;
  MarginalizeStateWorkspace& ws = marginalize_;
  {
    std::vector<Key>& keys = ws.keys;
    keys.clear();
    AppendStateKeys(id, &keys);
    // FEJ: the factors on first-estimate variables are linearized at them (their
    // FirstEstimateFactor wrappers), and the new prior is kept at the first estimates of the
    // variables that have one (the others: current values).
    Values& lin = ws.lin;
    lin = values_;  // the map's nodes are reused
    if (options_.first_estimate_jacobians) {
      for (const auto& [key, value] : fej_) {
        if (lin.contains(key)) lin.Update(key, value);
      }
    }
    ws.graph.clear();  // graph(), in the kept list
    for (const WindowFactor& entry : factors_) ws.graph.Add(entry.linearized);
    MarginalizationResult res =
        Marginalize(ws.graph, values_, keys, options_.marginalizer, &lin, &ws.marginalize);
    ws.graph.clear();
    if (res.eliminated_rank < res.eliminated_dim) {
      Warn("marginalizing frame " + std::to_string(id) + ": " +
               std::to_string(res.eliminated_dim - res.eliminated_rank) +
               " unconstrained direction(s) dropped",
           report);
    }
    // The factors left (Marginalize keeps the untouched ones in order, then the prior).
    std::vector<bool>& gone = ws.gone;
    gone.assign(factors_.size(), false);
    for (size_t index : res.marginalized_factors) gone.at(index) = true;
    std::vector<WindowFactor>& kept = ws.kept;
    kept.clear();
    for (size_t i = 0; i < factors_.size(); ++i) {
      if (!gone[i]) kept.push_back(std::move(factors_[i]));
    }
    if (res.prior) {
      WindowFactor entry;
      entry.factor = entry.linearized = res.prior;
      entry.prior = res.prior;
      kept.push_back(std::move(entry));
    }
    if (kept.size() != res.remaining.size()) {
      throw std::logic_error("SlidingWindowBackend: marginalization kept " +
                             std::to_string(res.remaining.size()) + " factors, the window " +
                             std::to_string(kept.size()));
    }
    factors_.swap(kept);
    kept.clear();  // the marginalized factors are released here, as before
    for (Key k : keys) values_.Erase(k);
    // First estimates = the priors' x0: the keys no prior holds any more leave, then every
    // prior's x0 in order (the same map as one rebuilt from empty, without new nodes).
    const auto in_a_prior = [this](Key key) {
      for (const WindowFactor& entry : factors_) {
        if (entry.prior && entry.prior->linearization_point().contains(key)) return true;
      }
      return false;
    };
    ws.stale.clear();
    for (const auto& [key, value] : fej_) {
      if (!in_a_prior(key)) ws.stale.push_back(key);
    }
    for (Key key : ws.stale) fej_.Erase(key);
    for (const WindowFactor& entry : factors_) {
      if (!entry.prior) continue;
      for (const auto& [key, value] : entry.prior->linearization_point())
        fej_.InsertOrAssign(key, value);
    }
    RelinearizeAtFirstEstimates();
  }
  states_.erase(states_.begin() + static_cast<long>(remove));
  tracking_good_.erase(tracking_good_.begin() + static_cast<long>(remove));
  if (!front) {
    states_.front().keyframe = true;
    history_[history_index_.at(states_.front().frame_id)].keyframe = true;
    frames_since_keyframe_ = 0;
  }
  report->marginalized = true;
  report->front_marginalization = front;
}

Eigen::MatrixXd SlidingWindowBackend::NewestCovariance() const {
  if (last_H_.size() == 0) throw std::logic_error("NewestCovariance: no solve yet");
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(last_H_);
  const std::vector<Key> keys = StateKeys(states_.back().frame_id);
  // Offsets of the newest state's keys in the last ordering.
  std::vector<int> offsets;
  int offset = 0;
  for (size_t i = 0; i < last_ordering_.size(); ++i) {
    if (std::find(keys.begin(), keys.end(), last_ordering_[i]) != keys.end()) {
      for (int d = 0; d < last_dims_[i]; ++d) offsets.push_back(offset + d);
    }
    offset += last_dims_[i];
  }
  const int n = static_cast<int>(offsets.size());
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(last_H_.rows(), n);
  for (int i = 0; i < n; ++i) E(offsets[i], i) = 1.0;
  const Eigen::MatrixXd X_cols = ldlt.solve(E);
  Eigen::MatrixXd cov(n, n);
  for (int i = 0; i < n; ++i) cov.row(i) = X_cols.row(offsets[i]);
  return 0.5 * (cov + cov.transpose());
}

std::vector<BackendState> SlidingWindowBackend::SolveBatch(std::string* report) {
  if (!options_.batch) throw std::logic_error("SolveBatch: only in batch mode");
  // The full problem: every factor ever added, every state at its latest estimate.
  Values values_all;
  for (const BackendState& s : history_) {
    values_all.Insert(X(s.frame_id), s.T_w_b);
    if (options_.use_imu) {
      values_all.Insert(V(s.frame_id), s.v_w);
      values_all.Insert(B(s.frame_id), s.bias);
    }
  }
  // Plain Gauss-Newton Jacobians: the factors as added (the window's FEJ wrappers are its own).
  FactorGraph graph_all;
  for (const auto& factor : batch_factors_) graph_all.Add(factor);
  // The solvers' optimizer (Levenberg-Marquardt, CHOLMOD), from the per-frame estimates;
  // the first-state priors fix the gauge.
  OptimizerOptions oo;
  oo.algorithm = OptimizerOptions::Algorithm::kLevenbergMarquardt;
  oo.linear_solver = "cholmod";
  oo.max_iterations = 50;
  oo.function_tolerance = 1e-10;
  Optimizer optimizer(graph_all, oo);
  const OptimizerSummary summary = optimizer.Optimize(&values_all);
  if (report) *report = summary.Report();
  for (BackendState& s : history_) {
    s.T_w_b = values_all.at<SE3>(X(s.frame_id));
    if (options_.use_imu) {
      s.v_w = values_all.at<Eigen::Vector3d>(V(s.frame_id));
      s.bias = values_all.at<ImuBias>(B(s.frame_id));
    }
  }
  return history_;
}

}  // namespace dvio
