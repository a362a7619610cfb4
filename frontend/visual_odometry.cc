// Monocular direct VO orchestration (see visual_odometry.h; DSO TPAMI 2018 sec. IV, the
// windowed BA without its marginalization prior).
#include "dvio/frontend/visual_odometry.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

namespace dvio {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double MedianDepth(const std::vector<double>& idepths) {
  if (idepths.empty()) return 0.0;
  std::vector<double> d = idepths;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2] > 0 ? 1.0 / d[d.size() / 2] : 0.0;
}

}  // namespace

namespace {
// The stages in their one order: timing.csv column, profile.md label, field.
struct StageField {
  const char* column;
  const char* label;
  double FrontendStageTimes::*ms;
};
constexpr StageField kStageFields[] = {
    {"pyramid_ms", "pyramid", &FrontendStageTimes::pyramid_ms},
    {"initializer_ms", "initializer", &FrontendStageTimes::initializer_ms},
    {"tracking_ms", "tracking", &FrontendStageTimes::tracking_ms},
    {"trace_ms", "trace immature points", &FrontendStageTimes::trace_ms},
    {"keyframe_decision_ms", "keyframe decision", &FrontendStageTimes::keyframe_decision_ms},
    {"activation_ms", "activation", &FrontendStageTimes::activation_ms},
    {"marginalization_ms", "marginalization", &FrontendStageTimes::marginalization_ms},
    {"selection_ms", "pixel selection", &FrontendStageTimes::selection_ms},
    {"ba_ms", "window BA", &FrontendStageTimes::ba_ms},
    {"reference_ms", "tracker reference", &FrontendStageTimes::reference_ms},
};
}  // namespace

void FrontendStageTimes::Add(const FrontendStageTimes& o) {
  for (const StageField& f : kStageFields) this->*f.ms += o.*f.ms;
}

static_assert(std::size(kStageFields) == FrontendStageTimes::kNumStages);

const char* FrontendStageTimes::Column(int i) { return kStageFields[i].column; }

double FrontendStageTimes::Ms(int i) const { return this->*kStageFields[i].ms; }

std::vector<std::pair<std::string, double>> FrontendStageTimes::Named() const {
  std::vector<std::pair<std::string, double>> out;
  for (const StageField& f : kStageFields) out.emplace_back(f.column, this->*f.ms);
  return out;
}

std::vector<std::pair<std::string, double>> FrontendStageTimes::Labelled() const {
  std::vector<std::pair<std::string, double>> out;
  for (const StageField& f : kStageFields) out.emplace_back(f.label, this->*f.ms);
  return out;
}

double FrontendStageTimes::Sum() const {
  double sum = 0.0;
  for (const StageField& f : kStageFields) sum += this->*f.ms;
  return sum;
}

const char* ToString(FrameState state) {
  switch (state) {
    case FrameState::kInitializing: return "initializing";
    case FrameState::kInitialized: return "initialized";
    case FrameState::kTracked: return "tracked";
    case FrameState::kLost: return "lost";
  }
  return "unknown";
}

namespace {

// Angle between a tracked rotation and the guess's [deg] (the finer starts' and the jump
// rule's test).
double DegreesFromGuess(const SE3& T_w_guess, const SO3& R_w_cur) {
  return (T_w_guess.rotation().inverse() * R_w_cur).Log().norm() * 180.0 / M_PI;
}

}  // namespace

bool PlausibleTrack(const TrackingResult& r, const SE3& T_w_ref, const SE3& T_w_guess, double a_guess,
                    double max_rotation_deg, double max_gain_step) {
  if (!(std::abs(r.brightness.a - a_guess) <= max_gain_step)) return false;
  return DegreesFromGuess(T_w_guess, T_w_ref.rotation() * r.T_cur_ref.rotation().inverse()) <= max_rotation_deg;
}

bool BetterTrack(const TrackingResult& a, bool a_plausible, const TrackingResult& b, bool b_plausible) {
  const bool a_ok = a.status == TrackingStatus::kOk, b_ok = b.status == TrackingStatus::kOk;
  if (a_ok != b_ok) return a_ok;
  if (a_plausible != b_plausible) return a_plausible;
  return a.rmse < b.rmse;
}

VisualOdometry::VisualOdometry(const PinholeCamera& camera, const VisualOdometryOptions& options)
    : camera_(camera),
      options_(options),
      selector_(options.selector),
      tracker_(options.tracker),
      initializer_(options.initializer, options.selector),
      health_(options.health) {
  if (options_.mapping_thread) mapper_ = std::thread([this] { MappingLoop(); });
}

VisualOdometry::~VisualOdometry() {
  if (!mapper_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  mapper_.join();
}

void VisualOdometry::Flush() {
  if (options_.mapping_thread) WaitMappingIdle();
}

void VisualOdometry::WaitMappingIdle() {
  std::unique_lock<std::mutex> lock(mutex_);
  idle_.wait(lock, [this] { return jobs_.empty() && !mapping_busy_; });
  if (mapping_error_) std::rethrow_exception(std::exchange(mapping_error_, nullptr));
}

FrontendStageTimes VisualOdometry::StageTotals() const {
  FrontendStageTimes t = caller_totals_;
  std::lock_guard<std::mutex> lock(mutex_);
  t.Add(mapping_totals_);
  return t;
}

int VisualOdometry::num_skipped_traces() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return num_skipped_traces_;
}

void VisualOdometry::CountWindowPoints(int* active, int* immature) const {
  *active = 0;
  *immature = 0;
  for (const Keyframe& kf : window_) {
    *active += static_cast<int>(kf.active.size());
    for (const ImmaturePoint& p : kf.immature) *immature += p.ShouldDelete() ? 0 : 1;
  }
}

void VisualOdometry::Enqueue(MappingJob job) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push_back(std::move(job));
    // Real time: the tracker must not wait for tracing; the oldest waiting non-keyframes go.
    int waiting = 0;
    for (const MappingJob& j : jobs_) waiting += j.keyframe ? 0 : 1;
    for (auto it = jobs_.begin(); waiting > options_.mapping_queue_frames && it != jobs_.end();) {
      if (it->keyframe) {
        ++it;
        continue;
      }
      it = jobs_.erase(it);
      --waiting;
      ++num_skipped_traces_;
    }
  }
  wake_.notify_one();
}

void VisualOdometry::MappingLoop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
    if (jobs_.empty()) return;  // stop_ with nothing left
    MappingJob job = std::move(jobs_.front());
    jobs_.pop_front();
    mapping_busy_ = true;
    lock.unlock();
    FrontendStageTimes t;
    std::optional<PublishedReference> published;
    std::exception_ptr error;
    try {
      published = ProcessMappingJob(job, &t);
    } catch (...) {
      error = std::current_exception();
    }
    int active = 0, immature = 0;
    CountWindowPoints(&active, &immature);
    lock.lock();
    if (error) {
      mapping_error_ = error;
      jobs_.clear();
    }
    mapping_totals_.Add(t);
    mapped_active_ = active;
    mapped_immature_ = immature;
    if (published) published_ = std::move(published);
    mapping_busy_ = false;
    if (jobs_.empty()) idle_.notify_all();
  }
}

std::optional<VisualOdometry::PublishedReference> VisualOdometry::ProcessMappingJob(const MappingJob& job,
                                                                                   FrontendStageTimes* t) {
  const Clock::time_point t0 = Clock::now();
  // The frame in the window's current state: a keyframe finished after the frame was
  // tracked moved its reference (the BA); the tracked motion relative to it stays.
  SE3 T_w_c = job.T_w_c;
  AffineBrightness ab = job.ab;
  for (const Keyframe& kf : window_) {
    if (kf.id != job.ref_id) continue;
    T_w_c = kf.T_w_c * job.T_ref_c;
    ab = AffineBrightness::Compose(job.ab_rel, kf.brightness);
  }
  TraceImmature(job.pyramid, T_w_c, ab);
  t->trace_ms = MsSince(t0);
  if (!job.keyframe) return std::nullopt;
  MakeKeyframe(job.pyramid, job.t_ns, T_w_c, ab, {}, job.frame, t);
  PublishedReference p{CoarseTracker(options_.tracker), NewestReference(), job.T_w_c, {}};
  const Clock::time_point r0 = Clock::now();
  SetTrackerReference(&p.tracker);
  t->reference_ms += MsSince(r0);
  p.health = KeyframeHealth(job.ref_id, job.baseline_before);
  return p;
}

VisualOdometry::TrackingReference VisualOdometry::NewestReference() const {
  const Keyframe& k = window_.back();
  return {k.id, k.frame, k.t_ns, k.T_w_c, k.brightness};
}

void VisualOdometry::InstallNewestReference(FrontendStageTimes* times) {
  const Clock::time_point t0 = Clock::now();
  SetTrackerReference(&tracker_);
  times->reference_ms += MsSince(t0);
  ref_ = NewestReference();
  first_rmse_on_reference_ = 0.0;
  last_brightness_rel_ = {};
}

void VisualOdometry::AdoptPublishedReference() {
  std::optional<PublishedReference> p;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    p.swap(published_);
  }
  if (!p) return;
  // The BA moved the new keyframe: the motion model follows (as AdoptNewestKeyframePose).
  const SE3 correction = p->ref.T_w_c * p->T_w_c_entered.inverse();
  T_w_last_ = correction * T_w_last_;
  T_w_prev_ = correction * T_w_prev_;
  tracker_ = std::move(p->tracker);
  ref_ = p->ref;
  first_rmse_on_reference_ = 0.0;
  last_brightness_rel_ = {};
  pending_health_ = p->health;
  if (keyframe_pending_ && pending_frame_ == ref_.frame) keyframe_pending_ = false;
}

FrameOutput VisualOdometry::AddFrame(int64_t t_ns, const cv::Mat& image,
                                     const std::optional<SE3>& prediction) {
  if (image.cols != camera_.width() || image.rows != camera_.height()) {
    throw std::invalid_argument("VisualOdometry::AddFrame: image at t_ns " + std::to_string(t_ns) + " is " +
                                std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                ", camera is " + std::to_string(camera_.width()) + "x" +
                                std::to_string(camera_.height()));
  }
  if (options_.mapping_thread) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (mapping_error_) std::rethrow_exception(std::exchange(mapping_error_, nullptr));
  }
  FrontendStageTimes times;
  const Clock::time_point t0 = Clock::now();
  frame_pyramid_.Build(image, options_.pyramid_levels, &pyramid_scratch_);
  ImagePyramid& pyramid = frame_pyramid_;  // moved into the mapping thread's job, if any
  times.pyramid_ms = MsSince(t0);
  FrameOutput out;
  out.t_ns = t_ns;
  frames_.push_back(out);
  const size_t index = frames_.size() - 1;
  if (!tracking_) {
    HandleInitialization(pyramid, index, &times);
  } else {
    TrackFrame(pyramid, index, prediction, &times);
  }
  FrameOutput& done = frames_[index];
  if (options_.mapping_thread && tracking_) {  // the window's counts after the mapping thread's last frame
    std::lock_guard<std::mutex> lock(mutex_);
    done.num_active = mapped_active_;
    done.num_immature = mapped_immature_;
  } else {
    CountWindowPoints(&done.num_active, &done.num_immature);
  }
  done.num_reference = tracker_.has_reference() ? tracker_.num_reference_points(0) : 0;
  if (done.state == FrameState::kTracked) {
    health_.OnTracked(done.tracking.rmse, done.tracking.inlier_fraction, done.num_active, options_.max_active_points,
                      &done.health);
    if (pending_health_.valid) {
      health_.OnKeyframe(pending_health_.baseline_before, pending_health_.baseline_after, pending_health_.median_depth,
                         &done.health);
      const double bound = options_.health.loss_window_scale;
      if (bound > 0.0 && !prediction && !tracked_pose_hook_ && std::isfinite(done.health.window_scale) &&
          std::abs(done.health.window_scale) > bound) {
        // Scale collapse (TrackingHealthOptions::loss_window_scale): a loss at this frame.
        done.state = FrameState::kLost;
        done.has_pose = false;
        done.is_keyframe = false;
        done.detail = "scale check: |window_scale| " + std::to_string(std::abs(done.health.window_scale)) +
                      " above " + std::to_string(bound) + " (the window rescaled the tracked baselines)";
        ++num_losses_;
        ++num_scale_losses_;
        StartReinitialization();
      }
    }
  }
  pending_health_ = {};
  done.timing = times;
  caller_totals_.Add(times);
  return done;
}

void VisualOdometry::HandleInitialization(const ImagePyramid& pyramid, size_t index, FrontendStageTimes* times) {
  const Clock::time_point t0 = Clock::now();
  FrameOutput& out = frames_[index];
  out.state = FrameState::kInitializing;
  if (initializer_.state() == MonocularInitializer::State::kNoFirstFrame ||
      initializer_.state() == MonocularInitializer::State::kFailed) {
    const bool restarted = initializer_.state() == MonocularInitializer::State::kFailed;
    const std::string why = initializer_.message();
    init_frames_.clear();
    init_images_.clear();
    if (initializer_.SetFirstFrame(pyramid, camera_)) {
      init_frames_.push_back(index);
      out.detail = restarted ? "restarted initialization (" + why + ")" : "first frame";
    } else {
      out.detail = initializer_.message();
    }
    times->initializer_ms += MsSince(t0);
    return;
  }
  const MonocularInitializer::State state = initializer_.AddFrame(pyramid);
  init_frames_.push_back(index);
  out.detail = initializer_.message();
  // A held frame (not the new keyframe, nor one the initializer gave up on) keeps its image.
  const bool held = state != MonocularInitializer::State::kSuccess && state != MonocularInitializer::State::kFailed;
  if (held && options_.retrack_max_frames > 0) {
    if (static_cast<int>(init_images_.size()) >= options_.retrack_max_frames) init_images_.pop_front();
    init_images_.emplace_back(index, pyramid.IntensityImage(0));
  }
  times->initializer_ms += MsSince(t0);
  if (state != MonocularInitializer::State::kSuccess) return;
  // The mapping thread is idle here (tracking_ is false: at the start, or after a loss,
  // which waited for it): the first two keyframes are made on this thread.

  // Scale: keep the previous segment's median depth on re-initialization.
  const double s = origin_median_depth_ > 0.0 ? origin_median_depth_ : 1.0;
  std::vector<ActivePoint> points;
  for (const ReferencePoint& p : initializer_.points()) {
    ActivePoint a;
    a.pixel = p.pixel;
    a.idepth = p.idepth / s;
    a.variance = std::pow(0.1 * a.idepth, 2);
    a.intensity = initializer_.first_frame().level(0).InterpolateIntensity(static_cast<float>(p.pixel.x()),
                                                                           static_cast<float>(p.pixel.y()));
    points.push_back(a);
  }
  const SE3 T_w_0 = T_w_origin_;
  std::vector<SE3> T_w_k;
  for (size_t j = 0; j < init_frames_.size(); ++j) {
    SE3 T_k_0;
    if (j > 0) {
      const SE3& P = initializer_.poses()[j - 1];
      T_k_0 = SE3(P.rotation(), P.translation() * s);
    }
    T_w_k.push_back(T_w_0 * T_k_0.inverse());
    FrameOutput& f = frames_[init_frames_[j]];
    f.has_pose = true;
    f.T_w_c = T_w_k.back();
    f.segment = num_initializations_;
    if (j + 1 < init_frames_.size()) f.state = j == 0 ? FrameState::kInitialized : FrameState::kInitializing;
  }
  out.state = FrameState::kInitialized;
  health_.Reset();
  frames_[init_frames_[0]].is_keyframe = true;
  MakeKeyframe(initializer_.first_frame(), frames_[init_frames_[0]].t_ns, T_w_0, {}, points, init_frames_[0], times);
  InstallNewestReference(times);
  const AffineBrightness ab_cur = initializer_.brightness();
  MakeKeyframe(pyramid, out.t_ns, T_w_k.back(), ab_cur, {}, index, times);
  InstallNewestReference(times);
  keyframe_pending_ = false;
  RetrackInitializerFrames(&T_w_k, times);
  if (options_.mapping_thread) {
    std::lock_guard<std::mutex> lock(mutex_);
    CountWindowPoints(&mapped_active_, &mapped_immature_);
  }
  out.is_keyframe = true;
  tracking_ = true;
  ++num_initializations_;
  T_w_last_ = T_w_k.back();
  T_w_prev_ = T_w_k.size() >= 2 ? T_w_k[T_w_k.size() - 2] : T_w_k.back();
  have_prev_ = T_w_k.size() >= 2;
  t_last_ns_ = out.t_ns;
  t_prev_ns_ = have_prev_ ? frames_[init_frames_[init_frames_.size() - 2]].t_ns : out.t_ns;
  AdoptNewestKeyframePose(&out);
  init_frames_.clear();
  init_images_.clear();
}

void VisualOdometry::RetrackInitializerFrames(std::vector<SE3>* T_w_k, FrontendStageTimes* times) {
  // T_w_k: the held frames' poses, init_frames_ order (updated where a track succeeds).
  const Clock::time_point t0 = Clock::now();
  const TrackingReference& ref = ref_;
  ImagePyramid pyramid;
  for (const auto& [frame, image] : init_images_) {
    const auto it = std::find(init_frames_.begin(), init_frames_.end(), frame);
    if (it == init_frames_.end()) continue;
    FrameOutput& f = frames_[frame];
    pyramid.Build(image, options_.pyramid_levels, &pyramid_scratch_);
    const TrackingResult res =
        tracker_.Track(pyramid, f.T_w_c.inverse() * ref.T_w_c, {}, -1, &track_workspace_);
    if (res.status != TrackingStatus::kOk) continue;
    f.T_w_c = ref.T_w_c * res.T_cur_ref.inverse();
    f.tracking = res;
    f.reference_frame = static_cast<int>(ref.frame);
    (*T_w_k)[static_cast<size_t>(it - init_frames_.begin())] = f.T_w_c;
    ++num_retracked_;
  }
  init_images_.clear();
  times->tracking_ms += MsSince(t0);
}

void VisualOdometry::TrackFrame(ImagePyramid& pyramid, size_t index, const std::optional<SE3>& prediction,
                                FrontendStageTimes* times) {
  const bool mapping = options_.mapping_thread;
  if (mapping) AdoptPublishedReference();
  FrameOutput& out = frames_[index];
  const TrackingReference ref = ref_;
  const Clock::time_point t0 = Clock::now();
  SE3 guess = prediction ? *prediction
                         : (have_prev_ ? T_w_last_ * (T_w_prev_.inverse() * T_w_last_) : T_w_last_);
  if (!prediction && have_prev_ && t_last_ns_ > t_prev_ns_) {
    // Constant velocity over unequal intervals (dropped or missing frames, real-time
    // playback): the last motion scaled by the time ratio. Equal intervals (within 1 %)
    // keep the plain composition above.
    const double ratio = static_cast<double>(out.t_ns - t_last_ns_) / static_cast<double>(t_last_ns_ - t_prev_ns_);
    if (std::abs(ratio - 1.0) > 0.01 && ratio > 0.0 && ratio < 10.0) {
      guess = T_w_last_ * SE3::Exp(ratio * (T_w_prev_.inverse() * T_w_last_).Log());
    }
  }
  const int num_reference = tracker_.has_reference() ? tracker_.num_reference_points(0) : 0;
  // A prediction on a reference that has tracked a frame: from a finer level first, all
  // levels again if that result is not ok or its RMSE is well above the reference's first.
  const bool from_fine = prediction && options_.predicted_coarsest_level >= 0 && first_rmse_on_reference_ > 0.0;
  TrackingResult res = tracker_.Track(pyramid, guess.inverse() * ref.T_w_c, last_brightness_rel_,
                                      from_fine ? options_.predicted_coarsest_level : -1, &track_workspace_);
  if (from_fine && (res.status != TrackingStatus::kOk ||
                    res.rmse > options_.predicted_recheck_rmse * first_rmse_on_reference_)) {
    const TrackingResult all =
        tracker_.Track(pyramid, guess.inverse() * ref.T_w_c, last_brightness_rel_, -1, &track_workspace_);
    if ((all.status == TrackingStatus::kOk) > (res.status == TrackingStatus::kOk) ||
        ((all.status == TrackingStatus::kOk) == (res.status == TrackingStatus::kOk) && all.rmse < res.rmse)) {
      res = all;
    }
    ++num_full_retracks_;
  }
  // Finer starts: a suspect track from the coarsest level is redone from finer levels.
  if (!from_fine && options_.finer_track_levels > 0 && last_rmse_ > 0.0 &&
      num_reference >= options_.min_reference_points) {
    const auto plausible = [&](const TrackingResult& r) {
      return PlausibleTrack(r, ref.T_w_c, guess, last_brightness_rel_.a, options_.finer_track_max_rotation_deg,
                            options_.finer_track_max_gain_step);
    };
    bool res_plausible = plausible(res);
    if (res.status != TrackingStatus::kOk || res.rmse > options_.finer_track_rmse_ratio * last_rmse_ ||
        !res_plausible) {
      const int coarsest = tracker_.NumLevelsFor(pyramid) - 1;
      bool replaced = false;
      for (int c = coarsest - 1; c >= std::max(0, coarsest - options_.finer_track_levels); --c) {
        TrackingResult finer =
            tracker_.Track(pyramid, guess.inverse() * ref.T_w_c, last_brightness_rel_, c, &track_workspace_);
        const bool finer_plausible = plausible(finer);
        if (BetterTrack(finer, finer_plausible, res, res_plausible)) {
          res = std::move(finer);
          res_plausible = finer_plausible;
          replaced = true;
        }
      }
      ++num_finer_tracks_;
      num_finer_tracks_kept_ += replaced ? 1 : 0;
    }
  }
  if (num_reference < options_.min_reference_points) res.status = TrackingStatus::kTooFewPoints;
  if (res.status != TrackingStatus::kOk && num_reference >= options_.min_reference_points) {
    const TrackingResult second =
        tracker_.Track(pyramid, T_w_last_.inverse() * ref.T_w_c, last_brightness_rel_, -1, &track_workspace_);
    if (second.status == TrackingStatus::kOk || second.rmse < res.rmse) res = second;
  }
  out.tracking = res;
  out.reference_frame = static_cast<int>(ref.frame);
  // Frozen frame: the same image again (a stalled driver) tracks "perfectly" with zero
  // motion; it is detected by comparing coarse images.
  pyramid.IntensityImageTo(std::min(2, pyramid.num_levels() - 1), &coarse_);
  const bool frozen = !last_coarse_.empty() && coarse_.size() == last_coarse_.size() &&
                      cv::norm(coarse_, last_coarse_, cv::NORM_L1) < 1e-3 * coarse_.total();
  std::swap(last_coarse_, coarse_);  // coarse_'s buffer is refilled by the next frame
  times->tracking_ms += MsSince(t0);
  if (res.status != TrackingStatus::kOk || frozen) {
    out.state = FrameState::kLost;
    out.detail = frozen ? std::string("frozen frame (identical to the previous one)")
                        : std::string("tracking ") + ToString(res.status) + " (" + std::to_string(num_reference) +
                              " reference points, rmse " +
                              std::to_string(res.rmse) + ", inliers " + std::to_string(res.inlier_fraction) + ")";
    ++num_losses_;
    StartReinitialization();
    return;
  }
  SE3 T_w_cur = ref.T_w_c * res.T_cur_ref.inverse();
  const AffineBrightness ab_abs = AffineBrightness::Compose(res.brightness, ref.brightness);
  out.state = FrameState::kTracked;
  out.has_pose = true;
  out.T_w_c = T_w_cur;
  out.segment = num_initializations_ - 1;
  if (mapping && keyframe_pending_) {
    // Tracked against the last finished keyframe while the newest one is being mapped: the
    // motion relative to the pending keyframe (its tracked pose), T_cur_pending =
    // T_cur_ref T_ref_pending. The information (right perturbation of T_ref_cur) carries
    // over unchanged: T_pending_cur exp(xi) = T_pending_ref (T_ref_cur exp(xi)).
    out.tracking.T_cur_ref = res.T_cur_ref * (ref.T_w_c.inverse() * pending_T_w_c_);
    out.reference_frame = static_cast<int>(pending_frame_);
  }
  if (tracked_pose_hook_) {
    if (const std::optional<SE3> external = tracked_pose_hook_(index, out)) {
      T_w_cur = *external;
      out.T_w_c = T_w_cur;
    }
  }
  // Jump frame (VisualOdometryOptions::jump_rmse_ratio): VO only, the tracked pose as is.
  bool jump = false;
  if (!prediction && !tracked_pose_hook_ && options_.jump_rmse_ratio > 0.0 && options_.jump_rotation_deg > 0.0 &&
      have_prev_ && last_rmse_ > 0.0 && consecutive_jumps_ < options_.jump_max_frames &&
      res.rmse > options_.jump_rmse_ratio * last_rmse_) {
    const double deviation_deg = DegreesFromGuess(guess, T_w_cur.rotation());
    if (deviation_deg > options_.jump_rotation_deg) {
      jump = true;
      out.detail = "jump: rmse " + std::to_string(res.rmse) + " (previous " + std::to_string(last_rmse_) +
                   "), rotation " + std::to_string(deviation_deg) +
                   " deg from the constant-velocity guess: no keyframe, not traced";
      out.health.AddFlag("jump");
    }
  }
  consecutive_jumps_ = jump ? consecutive_jumps_ + 1 : 0;
  if (jump) {
    ++num_jump_frames_;
    T_w_prev_ = T_w_last_;
    T_w_last_ = guess;
    t_prev_ns_ = t_last_ns_;
    t_last_ns_ = out.t_ns;
    return;
  }
  last_rmse_ = res.rmse;
  last_brightness_rel_ = res.brightness;
  T_w_prev_ = T_w_last_;
  T_w_last_ = T_w_cur;
  t_prev_ns_ = t_last_ns_;
  t_last_ns_ = out.t_ns;
  have_prev_ = true;
  if (!mapping) {
    const Clock::time_point t1 = Clock::now();
    TraceImmature(pyramid, T_w_cur, ab_abs);
    times->trace_ms += MsSince(t1);
  }
  if (first_rmse_on_reference_ <= 0.0) first_rmse_on_reference_ = res.rmse;
  std::string reason;
  const Clock::time_point t2 = Clock::now();
  // Mapping thread: one keyframe at a time (the next decision is made against it).
  const bool need = !(mapping && keyframe_pending_) &&
                    NeedKeyframe(res, 1e-9 * static_cast<double>(out.t_ns - ref.t_ns), first_rmse_on_reference_,
                                 options_.keyframes, &reason);
  times->keyframe_decision_ms += MsSince(t2);
  if (mapping) {
    MappingJob job;
    job.pyramid = std::move(pyramid);
    job.frame = index;
    job.t_ns = out.t_ns;
    job.T_w_c = T_w_cur;
    job.ab = ab_abs;
    job.ref_id = ref.id;
    job.T_ref_c = ref.T_w_c.inverse() * T_w_cur;
    job.ab_rel = res.brightness;
    job.keyframe = need;
    if (need) {
      job.baseline_before = (T_w_cur.translation() - ref.T_w_c.translation()).norm();
      keyframe_pending_ = true;
      pending_frame_ = index;
      pending_T_w_c_ = T_w_cur;
      out.is_keyframe = true;
      out.detail = "keyframe: " + reason;
    }
    Enqueue(std::move(job));
    return;
  }
  if (need) {
    // Health (tracker vs window scale): the new keyframe's baseline to its reference as
    // tracked, and after the BA (the reference may leave the window in MakeKeyframe).
    const double baseline_before = (T_w_cur.translation() - ref.T_w_c.translation()).norm();
    MakeKeyframe(pyramid, out.t_ns, T_w_cur, ab_abs, {}, index, times);
    InstallNewestReference(times);
    pending_health_ = KeyframeHealth(ref.id, baseline_before);
    out.is_keyframe = true;
    out.detail = "keyframe: " + reason;
    AdoptNewestKeyframePose(&out);
  }
}

VisualOdometry::PendingKeyframeHealth VisualOdometry::KeyframeHealth(int ref_id, double baseline_before) const {
  PendingKeyframeHealth h;
  for (const Keyframe& kf : window_) {
    if (kf.id != ref_id) continue;
    h.valid = true;
    h.baseline_before = baseline_before;
    h.baseline_after = (window_.back().T_w_c.translation() - kf.T_w_c.translation()).norm();
  }
  // Median depth of the window's active points in the new keyframe (what it will track).
  const SE3 T_new_w = window_.back().T_w_c.inverse();
  std::vector<double> idepths;
  idepths.reserve(NumWindowActivePoints());
  for (const Keyframe& h2 : window_) {
    const SE3 T_n_h = T_new_w * h2.T_w_c;
    for (const ActivePoint& p : h2.active) {
      const double z = (T_n_h * PointInHost(p)).z();
      if (z > 0.0) idepths.push_back(1.0 / z);
    }
  }
  const double median = MedianDepth(idepths);
  if (median > 0.0) {
    h.valid = true;
    h.median_depth = median;
  }
  return h;
}

Eigen::Vector3d VisualOdometry::PointInHost(const ActivePoint& p) const {
  return Eigen::Vector3d((p.pixel.x() - camera_.cx()) / camera_.fx(), (p.pixel.y() - camera_.cy()) / camera_.fy(), 1.0) /
         p.idepth;
}

std::vector<int> VisualOdometry::VisibleActivePoints(const SE3& T_w_new) const {
  const SE3 T_new_w = T_w_new.inverse();
  std::vector<int> visible;
  for (const Keyframe& h : window_) {
    const SE3 T_n_h = T_new_w * h.T_w_c;
    int n = 0;
    for (const ActivePoint& p : h.active) {
      Eigen::Vector2d u;
      if (camera_.Project(T_n_h * PointInHost(p), &u) && camera_.InImage(u, kPatternRadius + 2)) ++n;
    }
    visible.push_back(n);
  }
  return visible;
}

int VisualOdometry::LeavingKeyframe(const SE3& T_w_new, const std::vector<int>& visible) const {
  if (static_cast<int>(window_.size()) + 1 <= options_.window_keyframes || window_.empty()) return -1;
  if (!options_.dso_keyframe_dropping || window_.size() < 2) return 0;
  // DSO's rule, optionally with empty keyframes leaving first (frontend/keyframe_policy.h).
  std::vector<WindowKeyframeInfo> info(window_.size());
  for (size_t i = 0; i < window_.size(); ++i) {
    info[i].center = window_[i].T_w_c.translation();
    info[i].num_active = static_cast<int>(window_[i].active.size());
    info[i].num_immature = static_cast<int>(window_[i].immature.size());
    info[i].num_active_visible = visible[i];
  }
  return DsoLeavingKeyframe(info, T_w_new.translation(), options_.min_visible_fraction,
                            options_.evict_empty_keyframes);
}

void VisualOdometry::AdoptNewestKeyframePose(FrameOutput* out) {
  // The window BA moved the new keyframe (this frame): report the refined pose and keep the
  // constant-velocity model's last motion.
  const SE3& T_new = window_.back().T_w_c;
  T_w_prev_ = T_new * (T_w_last_.inverse() * T_w_prev_);
  T_w_last_ = T_new;
  out->T_w_c = T_new;
}

void VisualOdometry::TraceImmature(const ImagePyramid& pyramid, const SE3& T_w_c, const AffineBrightness& ab) {
  const SE3 T_c_w = T_w_c.inverse();
  for (Keyframe& host : window_) {
    const SE3 T_c_h = T_c_w * host.T_w_c;
    const AffineBrightness ab_c_h = AffineBrightness::Compose(ab, host.brightness.Inverse());
    const ImmatureTraceGeometry geometry(camera_, T_c_h, ab_c_h);  // once per host
    for (ImmaturePoint& p : host.immature) {
      if (!p.ShouldDelete()) p.TraceOn(pyramid.level(0), geometry, options_.immature);
    }
  }
}

void VisualOdometry::MakeKeyframe(const ImagePyramid& pyramid, int64_t t_ns, const SE3& T_w_c,
                                  const AffineBrightness& ab, std::vector<ActivePoint> initial_points, size_t frame,
                                  FrontendStageTimes* times) {
  Clock::time_point t0 = Clock::now();
  Keyframe kf;
  kf.id = next_keyframe_id_++;
  kf.frame = frame;
  kf.t_ns = t_ns;
  std::swap(kf.pyramid, spare_pyramid_);  // a retired keyframe's storage, if any
  kf.pyramid = pyramid;                   // copied into it (no allocation at the same size)
  kf.T_w_c = T_w_c;
  kf.brightness = ab;
  kf.active = std::move(initial_points);
  // Activate converged candidates of the window keyframes, best quality first.
  // The budget applies to the window after it slides: the leaving keyframe's points are not
  // counted. Counting them starves the newer keyframes (their converged candidates wait),
  // and when the leaving keyframe holds most points (e.g. the initializer's) the window then
  // loses almost all of them at once and tracking is lost for too few reference points.
  // It counts the points the new keyframe sees (DSO's point density target): with DSO's
  // keyframe dropping the window keeps keyframes whose points are mostly out of view.
  const std::vector<int> visible = VisibleActivePoints(T_w_c);
  int leaving = LeavingKeyframe(T_w_c, visible);
  size_t total = kf.active.size();
  for (size_t i = 0; i < window_.size(); ++i) {
    if (static_cast<int>(i) != leaving) total += visible[i];
  }
  const bool marginalize = options_.ba.enabled && options_.ba.marginalize;
  if (leaving >= 0 && marginalize) {  // at the state of the last BA, before new points join
    times->activation_ms += MsSince(t0);
    t0 = Clock::now();
    RemoveKeyframe(static_cast<size_t>(leaving), T_w_c);
    leaving = -1;
    times->marginalization_ms += MsSince(t0);
    t0 = Clock::now();
  }
  // Starved window (few points, e.g. far scenes with little parallax): relaxed interval.
  ImmaturePointOptions criteria = options_.immature;
  if (static_cast<int>(total) < options_.max_active_points / 2) {
    criteria.max_relative_interval *= options_.starved_interval_factor;
  }
  // Interval test against the window's median inverse depth (unbiased selection), or each
  // point's own estimate (options_.activation_reference_median = false).
  double reference_idepth = 0.0;
  if (options_.activation_reference_median) {
    std::vector<double> idepths;
    idepths.reserve(kf.active.size() + NumWindowActivePoints());
    for (const ActivePoint& p : kf.active) idepths.push_back(p.idepth);
    for (const Keyframe& h : window_) {
      for (const ActivePoint& p : h.active) idepths.push_back(p.idepth);
    }
    const double median_depth = MedianDepth(idepths);
    reference_idepth = median_depth > 0.0 ? 1.0 / median_depth : 0.0;
  }
  for (size_t hi = 0; hi < window_.size(); ++hi) {
    if (static_cast<int>(hi) == leaving) continue;
    Keyframe& host = window_[hi];
    // Kept buffers (keyframe bookkeeping): `keep` trades storage with host.immature below.
    std::vector<ImmaturePoint>& keep = immature_keep_scratch_;
    std::vector<const ImmaturePoint*>& ready = immature_ready_scratch_;
    keep.clear();
    ready.clear();
    for (const ImmaturePoint& p : host.immature) {
      if (p.ShouldDelete()) continue;
      if (p.CanActivate(criteria, reference_idepth)) ready.push_back(&p);
      else keep.push_back(p);
    }
    std::sort(ready.begin(), ready.end(), [](const ImmaturePoint* a, const ImmaturePoint* b) {
      return a->quality() > b->quality();
    });
    for (const ImmaturePoint* p : ready) {
      if (static_cast<int>(total) >= options_.max_active_points) {
        keep.push_back(*p);
        continue;
      }
      ActivePoint a;
      a.pixel = p->pixel();
      a.idepth = p->idepth();
      a.variance = p->idepth_variance();
      a.intensity = p->host_intensity()[4];
      host.active.push_back(a);
      ++total;
    }
    host.immature.swap(keep);
  }
  immature_ready_scratch_.clear();  // no pointers into the window left behind
  times->activation_ms += MsSince(t0);
  t0 = Clock::now();
  if (!options_.ba.enabled) {
    for (Keyframe& host : window_) RefineActivePoints(&host, kf);
  }
  times->ba_ms += MsSince(t0);
  t0 = Clock::now();
  const int border = kPatternRadius + 2;
  const std::vector<SelectedPixel> selected = selector_.Select(pyramid, options_.candidates_per_keyframe);
  kf.immature.reserve(selected.size());
  for (const SelectedPixel& p : selected) {
    if (p.x < border || p.y < border || p.x >= camera_.width() - border || p.y >= camera_.height() - border) continue;
    kf.immature.emplace_back(pyramid.level(0), Eigen::Vector2d(p.x, p.y));
  }
  if (leaving >= 0) {
    Retire(window_[leaving]);
    window_.erase(window_.begin() + leaving);
  }
  window_.push_back(std::move(kf));
  ++num_keyframes_;
  times->selection_ms += MsSince(t0);
  t0 = Clock::now();
  while (static_cast<int>(window_.size()) > options_.window_keyframes) {  // window_keyframes lowered
    if (marginalize) {
      RemoveKeyframe(0, std::nullopt);
    } else {
      Retire(window_.front());
      window_.pop_front();
    }
  }
  times->marginalization_ms += MsSince(t0);
  t0 = Clock::now();
  if (options_.ba.enabled) BundleAdjustWindow();
  times->ba_ms += MsSince(t0);
}

void VisualOdometry::RefineActivePoints(Keyframe* host, const Keyframe& target) {
  const SE3 T_t_h = target.T_w_c.inverse() * host->T_w_c;
  const AffineBrightness ab = AffineBrightness::Compose(target.brightness, host->brightness.Inverse());
  const double ea = std::exp(ab.a), k = 9.0, inv_s2 = 1.0 / std::pow(options_.refine_photometric_sigma, 2);
  const PyramidLevel& hi = host->pyramid.level(0);
  const PyramidLevel& ti = target.pyramid.level(0);
  std::vector<ActivePoint> keep;
  keep.reserve(host->active.size());
  for (ActivePoint p : host->active) {
    const Eigen::Vector3d ray((p.pixel.x() - camera_.cx()) / camera_.fx(), (p.pixel.y() - camera_.cy()) / camera_.fy(), 1.0);
    std::array<float, kPatternSize> Ih;
    for (int i = 0; i < kPatternSize; ++i) {
      Ih[i] = hi.InterpolateIntensity(static_cast<float>(p.pixel.x() + kResidualPattern[i][0]),
                                      static_cast<float>(p.pixel.y() + kResidualPattern[i][1]));
    }
    const double rho0 = p.idepth, var0 = std::max(p.variance, 1e-12);
    double rho = rho0, H = 0.0, energy = 0.0;
    bool visible = true;
    for (int it = 0; it < 4 && visible; ++it) {
      Eigen::Vector2d u, d_u_d_rho;
      if (!ProjectReferencePoint(camera_, T_t_h, ray, rho, &u, nullptr, &d_u_d_rho) ||
          !ti.Inside(static_cast<float>(u.x()), static_cast<float>(u.y()), kPatternRadius + 1.0f)) {
        visible = false;
        break;
      }
      double g = (rho - rho0) / var0;
      H = 1.0 / var0;
      energy = 0.0;
      for (int i = 0; i < kPatternSize; ++i) {
        const Eigen::Vector3f s = ti.Interpolate(static_cast<float>(u.x() + kResidualPattern[i][0]),
                                                 static_cast<float>(u.y() + kResidualPattern[i][1]));
        const double r = s[0] - (ea * Ih[i] + ab.b), ar = std::abs(r);
        const double w = ar <= k ? 1.0 : k / ar;
        const double J = s[1] * d_u_d_rho.x() + s[2] * d_u_d_rho.y();
        H += w * J * J * inv_s2;
        g += w * r * J * inv_s2;
        energy += ar <= k ? r * r : k * (2 * ar - k);
      }
      const double step = std::clamp(-g / H, -0.5 * rho, 0.5 * rho);
      rho = std::max(1e-4, rho + step);
      if (std::abs(step) < 1e-6 * rho) break;
    }
    if (visible) {
      if (energy / kPatternSize > options_.refine_outlier_energy) continue;  // inconsistent: drop
      p.idepth = rho;
      p.variance = 1.0 / H;
    }
    keep.push_back(p);
  }
  host->active = std::move(keep);
}

std::vector<PhotometricBAKeyframe> VisualOdometry::WindowKeyframesForBA() const {
  std::vector<PhotometricBAKeyframe> kfs;
  kfs.reserve(window_.size());
  for (const Keyframe& k : window_) {
    PhotometricBAKeyframe b;
    b.T_w_c = k.T_w_c;
    b.brightness = k.brightness;
    b.image = &k.pyramid.level(0);
    b.id = k.id;
    b.has_lin = k.has_lin;
    b.lin_T_w_c = k.lin_T_w_c;
    b.lin_brightness = k.lin_brightness;
    kfs.push_back(b);
  }
  return kfs;
}

std::vector<PhotometricBAPoint> VisualOdometry::WindowPointsForBA() const {
  std::vector<PhotometricBAPoint> pts;
  pts.reserve(NumWindowActivePoints());
  for (size_t h = 0; h < window_.size(); ++h) {
    for (const ActivePoint& p : window_[h].active) {
      PhotometricBAPoint b;
      b.host = static_cast<int>(h);
      b.pixel = p.pixel;
      b.idepth = p.idepth;
      pts.push_back(b);
    }
  }
  return pts;
}

void VisualOdometry::RemoveKeyframe(size_t index, const std::optional<SE3>& T_w_new) {
  if (options_.ba.enabled && options_.ba.marginalize && window_.size() >= 2) {
    std::vector<PhotometricBAKeyframe> kfs = WindowKeyframesForBA();
    const std::vector<PhotometricBAPoint> pts = WindowPointsForBA();
    std::vector<uint8_t> out_of_view(pts.size(), 0);
    if (T_w_new) {
      const SE3 T_new_w = T_w_new->inverse();
      size_t j = 0;
      for (const Keyframe& h : window_) {
        const SE3 T_n_h = T_new_w * h.T_w_c;
        for (const ActivePoint& p : h.active) {
          Eigen::Vector2d u;
          out_of_view[j++] = !(camera_.Project(T_n_h * PointInHost(p), &u) && camera_.InImage(u, kPatternRadius + 2));
        }
      }
    }
    const PhotometricMarginalization m = MarginalizePhotometricKeyframe(
        camera_, options_.ba, static_cast<int>(index), &kfs, pts, out_of_view, prior_.get());
    prior_ = m.prior;
    num_prior_resets_ += m.non_finite ? 1 : 0;
    num_marginalized_points_ += m.num_marginalized;
    num_dropped_points_ += m.num_dropped;
    size_t j = 0;
    for (size_t h = 0; h < window_.size(); ++h) {
      Keyframe& kf = window_[h];
      kf.has_lin = kfs[h].has_lin;
      kf.lin_T_w_c = kfs[h].lin_T_w_c;
      kf.lin_brightness = kfs[h].lin_brightness;
      std::vector<ActivePoint> keep;
      keep.reserve(kf.active.size());
      for (const ActivePoint& p : kf.active) {
        const PointFate fate = m.fate[j++];
        if (fate == PointFate::kKept || (h == index && fate == PointFate::kMarginalized)) {
          keep.push_back(p);  // the leaving keyframe's marginalized points retire with it
        } else if (fate == PointFate::kMarginalized) {
          retired_points_.push_back({kf.id, p});
        }
      }
      kf.active = std::move(keep);
    }
  }
  Retire(window_[index]);
  spare_pyramid_ = std::move(window_[index].pyramid);  // the next keyframe's storage
  window_.erase(window_.begin() + static_cast<std::ptrdiff_t>(index));
}

void VisualOdometry::BundleAdjustWindow() {
  std::vector<PhotometricBAKeyframe> kfs = WindowKeyframesForBA();
  std::vector<PhotometricBAPoint> pts = WindowPointsForBA();
  if (kfs.size() < 2 || pts.empty()) return;
  RunPhotometricBA(camera_, options_.ba, &kfs, &pts, options_.ba.marginalize ? prior_.get() : nullptr);
  size_t j = 0;
  for (size_t h = 0; h < window_.size(); ++h) {
    Keyframe& kf = window_[h];
    kf.T_w_c = kfs[h].T_w_c;
    kf.brightness = kfs[h].brightness;
    std::vector<ActivePoint> keep;
    keep.reserve(kf.active.size());
    for (ActivePoint p : kf.active) {
      const PhotometricBAPoint& b = pts[j++];
      // Inconsistent with the window: outlier in most targets or a high mean energy.
      if (b.num_outlier_pairs > b.num_pairs) continue;
      if (b.num_pairs > 0 && b.energy / (kPatternSize * b.num_pairs) > options_.refine_outlier_energy) continue;
      p.idepth = b.idepth;
      if (b.hessian > 0.0) p.variance = 1.0 / b.hessian;
      keep.push_back(p);
    }
    kf.active = std::move(keep);
  }
}

void VisualOdometry::SetTrackerReference(CoarseTracker* tracker) const {
  const Keyframe& newest = window_.back();
  const SE3 T_n_w = newest.T_w_c.inverse();
  std::vector<ReferencePoint> pts;
  pts.reserve(NumWindowActivePoints());
  for (const Keyframe& host : window_) {
    const SE3 T_n_h = T_n_w * host.T_w_c;
    for (const ActivePoint& p : host.active) {
      const Eigen::Vector3d X_n = T_n_h * PointInHost(p);
      Eigen::Vector2d u;
      if (!camera_.Project(X_n, &u) || !camera_.InImage(u, kPatternRadius + 2)) continue;
      pts.push_back({u, 1.0 / X_n.z(), 1.0});
    }
  }
  tracker->SetReference(newest.pyramid, camera_, pts);
}

void VisualOdometry::Reinitialize() {
  if (!tracking_ && init_frames_.empty()) return;
  ++num_rejected_initializations_;
  StartReinitialization();
}

void VisualOdometry::StartReinitialization() {
  if (options_.mapping_thread) {
    // The window belongs to the mapping thread until it has finished its queue.
    WaitMappingIdle();
    std::lock_guard<std::mutex> lock(mutex_);
    published_.reset();
  }
  keyframe_pending_ = false;
  tracking_ = false;
  last_rmse_ = 0.0;
  consecutive_jumps_ = 0;
  T_w_origin_ = T_w_last_;
  std::vector<double> idepths;
  if (!window_.empty()) {
    for (const ActivePoint& p : window_.back().active) idepths.push_back(p.idepth);
  }
  const double median = MedianDepth(idepths);
  if (median > 0.0) origin_median_depth_ = median;
  for (const Keyframe& kf : window_) Retire(kf);
  window_.clear();
  prior_.reset();  // the new segment has its own gauge and scale
  initializer_ = MonocularInitializer(options_.initializer, options_.selector);
  init_frames_.clear();
  init_images_.clear();
  have_prev_ = false;
  last_brightness_rel_ = {};
  last_coarse_ = cv::Mat();
}

size_t VisualOdometry::NumWindowActivePoints() const {
  size_t n = 0;
  for (const Keyframe& kf : window_) n += kf.active.size();
  return n;
}

void VisualOdometry::Retire(const Keyframe& kf) {
  for (const ActivePoint& p : kf.active) retired_points_.push_back({kf.id, p});
  retired_keyframes_.push_back({kf.id, kf.frame, kf.t_ns, kf.T_w_c, false});
}

std::vector<MapPoint> VisualOdometry::MapPoints() const {
  // Each point at its final depth in its host's final pose.
  std::map<int, SE3> host_pose;
  for (const KeyframePose& k : retired_keyframes_) host_pose[k.id] = k.T_w_c;
  for (const Keyframe& kf : window_) host_pose[kf.id] = kf.T_w_c;
  std::vector<MapPoint> out;
  for (const RetiredPoint& r : retired_points_) {
    out.push_back({host_pose.at(r.host) * PointInHost(r.point), r.point.intensity, r.host, 1.0 / r.point.idepth});
  }
  for (const Keyframe& kf : window_) {
    for (const ActivePoint& p : kf.active) {
      out.push_back({kf.T_w_c * PointInHost(p), p.intensity, kf.id, 1.0 / p.idepth});
    }
  }
  return out;
}

std::vector<KeyframePose> VisualOdometry::KeyframePoses() const {
  std::vector<KeyframePose> out = retired_keyframes_;
  for (const Keyframe& kf : window_) out.push_back({kf.id, kf.frame, kf.t_ns, kf.T_w_c, true});
  std::sort(out.begin(), out.end(), [](const KeyframePose& a, const KeyframePose& b) { return a.id < b.id; });
  return out;
}

}  // namespace dvio
