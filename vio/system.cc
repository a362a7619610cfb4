#include "dvio/vio/system.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>

#include "dvio/factors/imu_preintegration.h"
#include "dvio/camera/camera_from_calibration.h"

namespace dvio {

BackendOptions SystemOptions::DefaultVioBackendOptions() {
  BackendOptions b;
  b.external_keyframes = true;
  // The tracker's Hessian (photometric_sigma 1 intensity unit, ~10^4 correlated pixel
  // residuals) trusted as is overrules the IMU completely (see RelativePoseOptions). On the
  // default rendered flight (scripts/run_default.sh's sequence, 3 s alignment window) 0.005
  // gave SE(3) ATE 8.6 mm / 0.5% scale error, 0.05 17 mm / 0.85% (reports/vio.md).
  b.relative_pose.information_scale = 0.005;
  return b;
}

void ValidateSystemOptions(const SystemOptions& options) {
  if (options.mode != "vo" && options.mode != "vio") {
    throw std::invalid_argument("mode '" + options.mode + "': expected 'vo' (monocular visual odometry) or 'vio' "
                                "(visual-inertial)");
  }
  if (options.mode == "vio") {
    ValidateBackendOptions(options.backend);
    ValidateViInitOptions(options.init);
    if (!(options.max_imu_only_s >= 0)) throw std::invalid_argument("max_imu_only_s must be >= 0");
    if (options.imu_scale_keyframes < 1) throw std::invalid_argument("imu_scale_keyframes must be >= 1");
    if (!(options.imu_scale_min_path_m > 0)) throw std::invalid_argument("imu_scale_min_path_m must be > 0");
    if (!(options.max_imu_scale_error > 0)) throw std::invalid_argument("max_imu_scale_error must be > 0");
    if (!(options.scale_refresh_interval_s >= 0)) throw std::invalid_argument("scale_refresh_interval_s must be >= 0");
    if (!(options.scale_refresh_window_s > 0) || !(options.scale_refresh_max_rel_sigma > 0) ||
        !(options.scale_refresh_max_change > 0) || !(options.scale_refresh_gain > 0 && options.scale_refresh_gain <= 1)) {
      throw std::invalid_argument("scale_refresh_window_s, scale_refresh_max_rel_sigma and scale_refresh_max_change "
                                  "must be > 0, scale_refresh_gain in (0, 1]");
    }
    if (options.pose_feedback != "relative" && options.pose_feedback != "absolute" && options.pose_feedback != "none") {
      throw std::invalid_argument("pose_feedback '" + options.pose_feedback + "': expected relative, absolute or none");
    }
  }
  if (options.pinhole_width <= 0 || options.pinhole_height <= 0) {
    throw std::invalid_argument("pinhole size " + std::to_string(options.pinhole_width) + "x" +
                                std::to_string(options.pinhole_height) + ": must be positive");
  }
}

System::System(const SystemOptions& options, const CameraCalibration& camera,
               const PhotometricCalibration& photometric, RunSink* sink)
    : options_(options), calibration_(camera), sink_(sink) {
  ValidateSystemOptions(options_);
  if (!sink_) throw std::invalid_argument("System: no sink");
  source_camera_ = MakeCameraModel(calibration_);
  preprocessor_ = std::make_unique<ImagePreprocessor>(*source_camera_, options_.pinhole_width,
                                                      options_.pinhole_height, photometric, options_.preprocess);
  vo_ = std::make_unique<VisualOdometry>(preprocessor_->target(), options_.frontend);
  T_b_c_ = calibration_.T_b_c;
  T_c_b_ = T_b_c_.inverse();
  vio_ = options_.mode == "vio";
  if (vio_) {
    options_.backend.T_b_c = T_b_c_;
    options_.backend.external_keyframes = true;
    vo_->SetTrackedPoseHook(
        [this](size_t index, const FrameOutput& tracked) { return OnTracked(index, tracked); });
  }
}

System::~System() = default;

SE3 System::BodyPose(const SE3& T_w_c) const {
  // World = the first body frame: T_w_b = T_b_c T_c0_c T_c_b.
  return T_b_c_ * T_w_c * T_c_b_;
}

void System::AddImu(const ImuSample& sample) {
  if (!vio_) return;
  if (!imu_.empty() && sample.t_ns <= imu_.back().t_ns) {
    sink_->OnEvent("IMU sample at t_ns " + std::to_string(sample.t_ns) + " is not after the previous one; dropped",
                   false);
    return;
  }
  if (!sample.gyro_rad_s.allFinite() || !sample.accel_m_s2.allFinite()) {
    sink_->OnEvent("IMU sample at t_ns " + std::to_string(sample.t_ns) + " is not finite; dropped", false);
    return;
  }
  imu_.push_back(sample);
  // Keep what the backend, the prediction and the scale refresh still need (a margin before
  // the backend's oldest state and the refresh window).
  if (backend_ && imu_.size() > 4000) {
    const double keep_s = 1.0 + (options_.scale_refresh_interval_s > 0.0 ? options_.scale_refresh_window_s : 0.0);
    const int64_t keep_from = backend_->window().front().t_ns - static_cast<int64_t>(std::llround(keep_s * 1e9));
    const auto it = std::lower_bound(imu_.begin(), imu_.end(), keep_from,
                                     [](const ImuSample& a, int64_t t) { return a.t_ns < t; });
    if (it - imu_.begin() > 1000) imu_.erase(imu_.begin(), it - 1);
  }
}

void System::AddImage(int64_t t_ns, const cv::Mat& raw, const std::string& origin, double read_ms) {
  if (finished_) throw std::logic_error("System::AddImage after Finish");
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat img = preprocessor_->Process(raw);
  const auto t1 = std::chrono::steady_clock::now();
  const size_t index = records_.size();
  FrameRecord record;
  record.id = index;
  record.t_ns = t_ns;
  record.origin = origin;
  records_.push_back(std::move(record));
  double ms_track = 0.0, ms_backend = 0.0, ms_init = 0.0;
  if (vio_) {
    AddImageVio(index, t_ns, img, &ms_track, &ms_backend, &ms_init);
  } else {
    vo_->AddFrame(t_ns, img);
    ms_track = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  }
  const FrameOutput& f = vo_->frames()[index];
  const double ms_pre = read_ms + std::chrono::duration<double, std::milli>(t1 - t0).count();
  sum_frontend_ms_ += ms_track;
  sum_preprocess_ms_ += ms_pre;
  FrameRecord& r = records_[index];
  r.total_ms = ms_pre + ms_track + ms_backend + ms_init;
  // The frontend's stages (parts of frontend_ms; with the mapping thread only the calling
  // thread's), after the columns above (kept as they were: scripts read them).
  r.stages_ms.clear();
  r.stages_ms.reserve(4 + FrontendStageTimes::kNumStages);  // one allocation, not one per growth
  r.stages_ms.emplace_back("preprocess_ms", ms_pre);
  r.stages_ms.emplace_back("frontend_ms", ms_track);
  if (vio_) {
    r.stages_ms.emplace_back("backend_ms", ms_backend);
    r.stages_ms.emplace_back("init_ms", ms_init);
  }
  for (int i = 0; i < FrontendStageTimes::kNumStages; ++i) {
    r.stages_ms.emplace_back(FrontendStageTimes::Column(i), f.timing.Ms(i));
  }

  const bool restarted = f.detail.rfind("restarted", 0) == 0;
  if (f.state == FrameState::kLost || f.state == FrameState::kInitialized || restarted ||
      (f.state != last_state_ && f.state == FrameState::kInitializing)) {
    std::ostringstream line;
    line << "t_ns " << t_ns << " (" << origin << "): " << ToString(f.state) << (f.detail.empty() ? "" : ": " + f.detail);
    sink_->OnEvent(line.str(), f.state != FrameState::kInitializing);
  }
  last_state_ = f.state;
  EmitSettled(vio_ ? EmittableVio() : vo_->first_unsettled_frame());
}

void System::DropImage(int64_t t_ns, const std::string& origin) {
  if (finished_) throw std::logic_error("System::DropImage after Finish");
  ++dropped_images_;
  sink_->OnEvent("t_ns " + std::to_string(t_ns) + " (" + origin + "): dropped (real time: arrived while busy)", false);
}

SE3 System::ToMetricCamera(const SE3& T_wf_c) const { return map_.ToWorld(T_wf_c); }

SE3 System::ToFrontendCamera(const SE3& T_w_c) const { return map_.ToFrontend(T_w_c); }

namespace {
void ImuCoveringInto(const std::vector<ImuSample>& imu, int64_t t_from_ns, int64_t t_to_ns,
                     std::vector<ImuSample>* out_samples) {
  // The samples from the last one at or before t_from to the first at or after t_to; if
  // the stream has not reached t_to yet (a camera stamp between IMU samples), the last
  // sample is held until t_to (zero-order hold, at most one IMU period in practice).
  auto first = std::upper_bound(imu.begin(), imu.end(), t_from_ns,
                                [](int64_t t, const ImuSample& a) { return t < a.t_ns; });
  if (first != imu.begin()) --first;
  auto last = std::lower_bound(imu.begin(), imu.end(), t_to_ns,
                               [](const ImuSample& a, int64_t t) { return a.t_ns < t; });
  std::vector<ImuSample>& out = *out_samples;
  out.assign(first, last == imu.end() ? last : last + 1);
  if (!out.empty() && out.back().t_ns < t_to_ns) {
    ImuSample held = out.back();
    held.t_ns = t_to_ns;
    out.push_back(held);
  }
}
}  // namespace

std::vector<ImuSample> System::ImuCovering(int64_t t_from_ns, int64_t t_to_ns) const {
  std::vector<ImuSample> out;
  ImuCoveringInto(imu_, t_from_ns, t_to_ns, &out);
  return out;
}

const std::vector<ImuSample>& System::ImuCoveringScratch(int64_t t_from_ns, int64_t t_to_ns) {
  ImuCoveringInto(imu_, t_from_ns, t_to_ns, &imu_covering_);
  return imu_covering_;
}

std::optional<SE3> System::PredictFrontendCamera(int64_t t_ns) {
  const BackendState& n = backend_->Newest();
  try {
    const ImuPreintegration pim = ImuPreintegration::Integrate(options_.backend.imu, n.bias,
                                                               ImuCoveringScratch(n.t_ns, t_ns), n.t_ns, t_ns);
    NavState nav;
    nav.R_w_b = n.T_w_b.rotation();
    nav.p_w_b = n.T_w_b.translation();
    nav.v_w_b = n.v_w;
    const NavState p = pim.Predict(nav, n.bias);
    if (!p.p_w_b.allFinite()) return std::nullopt;
    return ToFrontendCamera(SE3(p.R_w_b, p.p_w_b) * T_b_c_);
  } catch (const std::exception&) {
    return std::nullopt;  // the backend logs the gap when the frame is added
  }
}

void System::AddBackendFrame(size_t index, int64_t t_ns, const std::optional<RelativePoseMeasurement>& m) {
  backend_->SetNextFrameId(index);
  UpdateReport report;
  const BackendState& prev = backend_->Newest();
  backend_->AddFrame(t_ns, ImuCoveringScratch(prev.t_ns, t_ns), m, &report);
  VioFrame& v = vio_frames_[index];
  v.in_backend = true;
  v.history_index = backend_->history().size() - 1;
  v.imu_only = !m;
  v.segment = backend_restarts_;
  if (m) last_measured_t_ns_ = t_ns;
  added_this_frame_ = true;
}

std::optional<SE3> System::OnTracked(size_t index, const FrameOutput& tracked) {
  if (!backend_) return std::nullopt;
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<RelativePoseMeasurement> m;
  if (options_.tracking_factor) {
    if (tracked.reference_frame < 0 ||
        static_cast<uint64_t>(tracked.reference_frame) != backend_->reference_keyframe_id()) {
      ++reference_mismatches_;
      sink_->OnEvent("t_ns " + std::to_string(tracked.t_ns) + ": tracked against frame " +
                         std::to_string(tracked.reference_frame) + " but the backend's keyframe is frame " +
                         std::to_string(backend_->reference_keyframe_id()) + "; measurement dropped",
                     false);
    } else {
      const ImuConsistency c = TrackedVsImu(static_cast<size_t>(tracked.reference_frame), tracked);
      vio_frames_[index].imu_rotation_deg = c.rotation_deg;
      vio_frames_[index].imu_translation_m = c.translation_m;
      const bool bad_rotation = options_.tracking_gate_max_rotation_deg > 0.0 && std::isfinite(c.rotation_deg) &&
                                c.rotation_deg > options_.tracking_gate_max_rotation_deg;
      const bool bad_translation =
          options_.tracking_gate_max_translation_m > 0.0 && std::isfinite(c.translation_m) &&
          c.translation_m > options_.tracking_gate_max_translation_m +
                                options_.tracking_gate_max_translation_rel * c.imu_translation_m;
      if (bad_rotation || bad_translation) {
        vio_frames_[index].gated = true;
        ++tracking_gated_;
        sink_->OnEvent("t_ns " + std::to_string(tracked.t_ns) + ": tracking disagrees with the IMU (rotation " +
                           std::to_string(c.rotation_deg) + " deg, translation " + std::to_string(c.translation_m) +
                           " m of " + std::to_string(c.imu_translation_m) +
                           " m); measurement dropped, IMU-only frame",
                       false);
      } else {
        m = MeasurementFromTracking(static_cast<uint64_t>(tracked.reference_frame), tracked.tracking, map_.scale);
      }
    }
  }
  AddBackendFrame(index, tracked.t_ns, m);
  backend_ms_in_hook_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (options_.pose_feedback == "none") return std::nullopt;
  if (options_.pose_feedback == "absolute") return ToFrontendCamera(backend_->Newest().T_w_b * T_b_c_);
  // relative: the backend's T_ref_cur (camera frames, metres -> frontend units) onto the
  // frontend's pose of the reference keyframe (the one the tracker used).
  const SE3 T_wf_ref = tracked.T_w_c * tracked.tracking.T_cur_ref;
  const BackendState& ref = backend_->window().front();
  if (ref.frame_id != static_cast<uint64_t>(tracked.reference_frame)) return std::nullopt;
  const SE3 T_ref_cur_m = (ref.T_w_b * T_b_c_).inverse() * (backend_->Newest().T_w_b * T_b_c_);
  return T_wf_ref * SE3(T_ref_cur_m.rotation(), T_ref_cur_m.translation() / map_.scale);
}

double System::VisualVsGyroDeg(const SO3& R_ba_bb_gyro, const SO3& R_ca_cb_visual) const {
  // The gyro's body rotation a -> b in camera frames: R_ca_cb = R_c_b R_ba_bb R_b_c.
  const SO3 R_ca_cb_gyro = T_c_b_.rotation() * R_ba_bb_gyro * T_b_c_.rotation();
  return (R_ca_cb_gyro.inverse() * R_ca_cb_visual).Log().norm() * 180.0 / M_PI;
}

System::ImuConsistency System::TrackedVsImu(size_t reference_index, const FrameOutput& tracked) {
  ImuConsistency c;
  const int64_t t_ref = records_.at(reference_index).t_ns;
  if (!(tracked.t_ns > t_ref)) return c;
  try {
    const ImuPreintegration pim = ImuPreintegration::Integrate(options_.backend.imu, backend_->Newest().bias,
                                                               ImuCoveringScratch(t_ref, tracked.t_ns), t_ref, tracked.t_ns);
    const SE3 T_ref_cur_trk = tracked.tracking.T_cur_ref.inverse();
    c.rotation_deg = VisualVsGyroDeg(pim.delta_R(), T_ref_cur_trk.rotation());
    // Translation: the IMU's prediction from the backend's state of the reference keyframe
    // (when the window holds it) against the tracked one in metres (alignment scale).
    const BackendState& ref = backend_->window().front();
    if (ref.frame_id == static_cast<uint64_t>(reference_index) && ref.t_ns == t_ref) {
      NavState nav;
      nav.R_w_b = ref.T_w_b.rotation();
      nav.p_w_b = ref.T_w_b.translation();
      nav.v_w_b = ref.v_w;
      const NavState p = pim.Predict(nav, backend_->Newest().bias);
      const SE3 T_cref_ccur_imu = (ref.T_w_b * T_b_c_).inverse() * (SE3(p.R_w_b, p.p_w_b) * T_b_c_);
      c.imu_translation_m = T_cref_ccur_imu.translation().norm();
      c.translation_m = (map_.scale * T_ref_cur_trk.translation() - T_cref_ccur_imu.translation()).norm();
    }
  } catch (const std::exception&) {
    // IMU not covering the span (a gap): no statistic.
  }
  return c;
}

void System::AddImageVio(size_t index, int64_t t_ns, const cv::Mat& img, double* frontend_ms, double* backend_ms,
                         double* init_ms) {
  vio_frames_.emplace_back();
  current_t_ns_ = t_ns;
  added_this_frame_ = false;
  backend_ms_in_hook_ = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<SE3> prediction;
  if (backend_ && options_.imu_prediction) prediction = PredictFrontendCamera(t_ns);
  const auto t1 = std::chrono::steady_clock::now();
  const FrameOutput f = vo_->AddFrame(t_ns, img, prediction);
  const auto t2 = std::chrono::steady_clock::now();
  *frontend_ms = std::chrono::duration<double, std::milli>(t2 - t1).count() - backend_ms_in_hook_;
  double ms_backend = backend_ms_in_hook_ + std::chrono::duration<double, std::milli>(t1 - t0).count();
  if (backend_) {
    const auto b0 = std::chrono::steady_clock::now();
    if (!added_this_frame_) {
      // Not tracked (lost, or the initializer holds it): the IMU alone carries the state.
      if (last_measured_t_ns_ > 0 && 1e-9 * static_cast<double>(t_ns - last_measured_t_ns_) > options_.max_imu_only_s) {
        // Beyond the bridge: the backend is dropped; a new alignment restarts it.
        sink_->OnEvent("t_ns " + std::to_string(t_ns) + ": no visual measurement for more than " +
                           std::to_string(options_.max_imu_only_s) +
                           " s; IMU-only bridge ended, frames get no pose until the visual-inertial alignment "
                           "succeeds again",
                       true);
        for (VioFrame& v : vio_frames_) {
          if (!v.in_backend) continue;
          const BackendState& b = backend_->history()[v.history_index];
          v = VioFrame{true, b.T_w_b, b.v_w, b.bias, false, 0, v.imu_only, v.segment, v.imu_scale};
        }
        backend_.reset();
        scale_check_.clear();
        ++backend_restarts_;
      } else {
        AddBackendFrame(index, t_ns, std::nullopt);
        ++imu_only_frames_;
      }
    }
    if (backend_ && f.is_keyframe) {
      const bool joined = f.state != FrameState::kInitialized || JoinReinitializedSegment(index, t_ns);
      if (joined) {
        backend_->MarkNewestKeyframe();
        UpdateImuScaleCheck(index);
        if (f.state == FrameState::kTracked) RefreshScale(index);
      }
    }
    ms_backend += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - b0).count();
  }
  *backend_ms = ms_backend;
  const auto i0 = std::chrono::steady_clock::now();
  if (!backend_ && vo_->initialized() && f.is_keyframe) TryAlignment(index);
  *init_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - i0).count();
  sum_backend_ms_ += *backend_ms;
  sum_init_ms_ += *init_ms;
}

bool System::JoinReinitializedSegment(size_t index, int64_t t_ns) {
  // The frontend re-initialized: its new segment is mapped onto the backend's pose of
  // this frame (same world, the alignment's scale kept; the new segment's monocular
  // scale follows the old median depth).
  // Its monocular scale is re-measured against the backend's (IMU-propagated) motion
  // over the initializer's frames when that baseline is long enough.
  const std::vector<FrameOutput>& fr = vo_->frames();
  size_t j0 = index;
  while (j0 > 0 && fr[j0 - 1].has_pose && fr[j0 - 1].state == FrameState::kInitializing &&
         vio_frames_[j0 - 1].in_backend)
    --j0;
  const SE3 T_w_c = backend_->Newest().T_w_b * T_b_c_;
  const SE3& T_wf_c = fr[index].T_w_c;
  double scale = map_.scale;
  std::string how = "scale kept";
  if (j0 < index && vio_frames_[j0].in_backend) {
    const SE3 T_w_c0 = backend_->history()[vio_frames_[j0].history_index].T_w_b * T_b_c_;
    const double d_w = (T_w_c.translation() - T_w_c0.translation()).norm();
    const double d_f = (T_wf_c.translation() - fr[j0].T_w_c.translation()).norm();
    if (d_w > options_.reinit_min_baseline_m && d_f > 0) {
      scale = d_w / d_f;
      how = "scale " + std::to_string(scale) + " from the IMU-propagated baseline " +
            std::to_string(d_w) + " m";
    }
  }
  // The initializer's relative rotation (its first frame -> this one) against the gyro's.
  double init_rotation_deg = std::numeric_limits<double>::quiet_NaN();
  if (j0 < index) {
    try {
      const int64_t ta = records_[j0].t_ns, tb = records_[index].t_ns;
      const ImuPreintegration pim = ImuPreintegration::Integrate(
          options_.backend.imu, backend_->Newest().bias, ImuCovering(ta, tb), ta, tb);
      init_rotation_deg = VisualVsGyroDeg(pim.delta_R(), fr[j0].T_w_c.rotation().inverse() * T_wf_c.rotation());
    } catch (const std::exception&) {
    }
  }
  how += ", initializer rotation " + std::to_string(init_rotation_deg) +
         " deg from the gyro's over " + std::to_string(index - j0) + " frames";
  if (options_.reinit_max_rotation_deg > 0.0 && std::isfinite(init_rotation_deg) &&
      init_rotation_deg > options_.reinit_max_rotation_deg) {
    // A map initialized on garbage (noise frames, a blinded camera) tracks "well" against
    // itself; its measurements would pull the backend. The IMU keeps bridging.
    vo_->Reinitialize();
    sink_->OnEvent("t_ns " + std::to_string(t_ns) + ": frontend re-initialization rejected (" +
                       how + ", limit " + std::to_string(options_.reinit_max_rotation_deg) +
                       "); the IMU bridges, the frontend initializes again",
                   true);
    return false;
  }
  map_ = FrontendToWorld::Anchored(scale, T_wf_c, T_w_c);
  scale_provisional_ = true;  // no quality measure: the next refresh may replace it freely
  scale_check_.clear();
  sink_->OnEvent("t_ns " + std::to_string(t_ns) +
                     ": frontend re-initialized; its segment joins the backend's "
                     "world at this frame (" +
                     how + ")",
                 true);
  return true;
}

void System::UpdateImuScaleCheck(size_t index) {
  const FrameOutput& f = vo_->frames()[index];
  if (f.state != FrameState::kTracked || f.reference_frame < 0) return;
  const VioFrame& cur = vio_frames_[index];
  const VioFrame& ref = vio_frames_[static_cast<size_t>(f.reference_frame)];
  if (!cur.in_backend || !ref.in_backend || cur.segment != ref.segment) return;
  const Eigen::Vector3d c_cur = (backend_->history()[cur.history_index].T_w_b * T_b_c_).translation();
  const Eigen::Vector3d c_ref = (backend_->history()[ref.history_index].T_w_b * T_b_c_).translation();
  // |translation of T_cur_ref| is the distance between the two camera centres.
  scale_check_.emplace_back((c_cur - c_ref).norm(), map_.scale * f.tracking.T_cur_ref.translation().norm());
  while (static_cast<int>(scale_check_.size()) > std::max(1, options_.imu_scale_keyframes)) scale_check_.pop_front();
  double backend_path = 0.0, visual_path = 0.0;
  for (const auto& [b, v] : scale_check_) {
    backend_path += b;
    visual_path += v;
  }
  if (visual_path >= options_.imu_scale_min_path_m) vio_frames_[index].imu_scale = backend_path / visual_path;
}

size_t System::SegmentWindowStart(size_t index, double window_s) const {
  // Back to the segment's initialization or a loss (the frontend's poses of one segment
  // share one scale and frame), at most window_s; the alignment uses frontend poses and the
  // IMU only, so the backend's world does not matter.
  const std::vector<FrameOutput>& frames = vo_->frames();
  const int64_t t_ns = frames[index].t_ns;
  size_t first = index;
  while (first > 0 && frames[first - 1].has_pose && frames[first - 1].state != FrameState::kLost &&
         frames[first - 1].segment == frames[index].segment &&
         1e-9 * static_cast<double>(t_ns - frames[first - 1].t_ns) <= window_s) {
    --first;
  }
  return first;
}

void System::RefreshScale(size_t index) {
  if (!(options_.scale_refresh_interval_s > 0.0)) return;
  const std::vector<FrameOutput>& frames = vo_->frames();
  const int64_t t_ns = frames[index].t_ns;
  if (last_refresh_t_ns_ == 0) last_refresh_t_ns_ = aligned_t_ns_;
  if (1e-9 * static_cast<double>(t_ns - last_refresh_t_ns_) < options_.scale_refresh_interval_s) return;
  last_refresh_t_ns_ = t_ns;
  const size_t first = SegmentWindowStart(index, options_.scale_refresh_window_s);
  if (1e-9 * static_cast<double>(t_ns - frames[first].t_ns) < options_.init.min_window_s) return;
  std::vector<AlignmentFrame> af;
  for (size_t k = first; k <= index; ++k) af.push_back({k, frames[k].t_ns, frames[k].T_w_c});
  // A provisional scale has no quality measure: a refresh at the relaxed sigma is better.
  const double max_rel_sigma = scale_provisional_ ? std::max(options_.scale_refresh_max_rel_sigma,
                                                             options_.scale_refresh_provisional_max_rel_sigma)
                                                  : options_.scale_refresh_max_rel_sigma;
  ViInitOptions init = options_.init;
  init.max_scale_rel_sigma = std::max(init.max_scale_rel_sigma, max_rel_sigma);
  const AlignmentResult res = AlignVisualInertial(af, imu_, T_b_c_, options_.backend.imu, init, backend_->Newest().bias.gyro);
  const double change = res.success ? res.scale / map_.scale - 1.0 : 0.0;
  std::string what = "t_ns " + std::to_string(t_ns) + ": scale refresh over " +
                     std::to_string(1e-9 * static_cast<double>(t_ns - frames[first].t_ns)) + " s" +
                     (scale_provisional_ ? " (provisional scale)" : "") + ": ";
  if (!res.success || !(res.scale_rel_sigma < max_rel_sigma)) {
    sink_->OnEvent(what + "kept " + std::to_string(map_.scale) + " (" + res.message + ")", false);
    return;
  }
  if (!scale_provisional_ && !(std::abs(change) <= options_.scale_refresh_max_change)) {
    ++scale_refreshes_refused_;
    sink_->OnEvent(what + "refused " + std::to_string(res.scale) + " (a change of " + std::to_string(100.0 * change) +
                       " % from " + std::to_string(map_.scale) + ")",
                   true);
    return;
  }
  ++scale_refreshes_;
  // A provisional scale (a re-initialization's, from the IMU-propagated baseline) is replaced
  // whole; an alignment's is moved by the gain.
  const double scale =
      scale_provisional_ ? res.scale : map_.scale * std::pow(res.scale / map_.scale, options_.scale_refresh_gain);
  scale_provisional_ = false;
  sink_->OnEvent(what + std::to_string(map_.scale) + " -> " + std::to_string(scale) + " (estimate " +
                     std::to_string(res.scale) + ", " + std::to_string(100.0 * change) + " %, rel. sigma " +
                     std::to_string(res.scale_rel_sigma) + ")",
                 false);
  map_ = FrontendToWorld::Anchored(scale, frames[index].T_w_c, backend_->Newest().T_w_b * T_b_c_);
  scale_check_.clear();
}

void System::TryAlignment(size_t index) {
  const std::vector<FrameOutput>& frames = vo_->frames();
  const int64_t t_ns = frames[index].t_ns;
  const size_t first = SegmentWindowStart(index, options_.init.max_window_s);
  const double span = 1e-9 * static_cast<double>(t_ns - frames[first].t_ns);
  if (span < options_.init.min_window_s) return;
  if (last_attempt_t_ns_ > 0 &&
      1e-9 * static_cast<double>(t_ns - last_attempt_t_ns_) < options_.init.retry_interval_s) {
    return;
  }
  last_attempt_t_ns_ = t_ns;
  if (first_attempt_t_ns_ == 0) first_attempt_t_ns_ = t_ns;
  if (!static_checked_) {
    static_checked_ = true;
    static_start_ = DetectStaticStart(imu_, options_.backend.imu, options_.init);
    sink_->OnEvent(static_start_.message, static_start_.detected);
  }
  std::vector<AlignmentFrame> af;
  for (size_t k = first; k <= index; ++k) af.push_back({k, frames[k].t_ns, frames[k].T_w_c});
  ++alignment_attempts_;
  const Eigen::Vector3d bg0 = static_start_.detected ? static_start_.gyro_bias : Eigen::Vector3d::Zero();
  ViInitOptions init = options_.init;
  const bool relaxed = 1e-9 * static_cast<double>(t_ns - first_attempt_t_ns_) >= init.relax_after_s;
  if (relaxed) init.max_scale_rel_sigma = std::max(init.max_scale_rel_sigma, init.relaxed_scale_rel_sigma);
  AlignmentResult res = AlignVisualInertial(af, imu_, T_b_c_, options_.backend.imu, init, bg0);
  if (relaxed) res.message += " (relaxed acceptance: rel. sigma below " + std::to_string(init.max_scale_rel_sigma) + ")";
  sink_->OnEvent("t_ns " + std::to_string(t_ns) + ": visual-inertial alignment attempt " +
                     std::to_string(alignment_attempts_) + ": " + res.message,
                 res.success);
  if (!res.success) {
    alignment_rejections_.push_back(std::to_string(t_ns) + ": " + res.message);
    return;
  }
  alignment_ = res;
  aligned_t_ns_ = t_ns;
  aligned_frame_ = index;
  map_ = FrontendToWorld{res.scale, res.R_w_wf, Eigen::Vector3d::Zero()};
  // Frames before the window: posed only back to the first whose rotation to the window's
  // first frame disagrees with the gyro's (options_.pre_alignment_max_rotation_deg).
  size_t pose_from = 0;
  if (options_.pre_alignment_max_rotation_deg > 0.0) {
    SO3 R_imu_b;  // body rotation from frame k to frame `first`, by the gyro
    bool imu_ok = true;
    for (size_t k = first; k-- > 0;) {
      try {
        const int64_t ta = frames[k].t_ns, tb = frames[k + 1].t_ns;
        R_imu_b = ImuPreintegration::Integrate(options_.backend.imu, res.bias, ImuCovering(ta, tb), ta, tb)
                      .delta_R() *
                  R_imu_b;
      } catch (const std::exception&) {
        imu_ok = false;
      }
      if (!frames[k].has_pose || vio_frames_[k].has_state) continue;
      double deg = std::numeric_limits<double>::infinity();  // another frontend segment, or no IMU
      if (imu_ok && frames[k].segment == frames[first].segment) {
        deg = VisualVsGyroDeg(R_imu_b, frames[k].T_w_c.rotation().inverse() * frames[first].T_w_c.rotation());
      }
      if (!(deg <= options_.pre_alignment_max_rotation_deg)) {
        pose_from = k + 1;
        int unposed = 0;
        for (size_t j = 0; j <= k; ++j) unposed += frames[j].has_pose && !vio_frames_[j].has_state ? 1 : 0;
        sink_->OnEvent("t_ns " + std::to_string(t_ns) + ": " + std::to_string(unposed) +
                           " frontend poses before the alignment window left without pose: frame " +
                           std::to_string(k) + "'s rotation is " + std::to_string(deg) +
                           " deg from the gyro's (limit " + std::to_string(options_.pre_alignment_max_rotation_deg) +
                           ")",
                       true);
        break;
      }
    }
  }
  // Frames so far get metric poses (the aligned segment's with its velocities).
  for (size_t k = pose_from; k <= index; ++k) {
    if (!frames[k].has_pose || vio_frames_[k].has_state || vio_frames_[k].in_backend) continue;
    VioFrame& v = vio_frames_[k];
    v.has_state = true;
    v.from_alignment = true;
    v.T_w_b = ToMetricCamera(frames[k].T_w_c) * T_c_b_;
    v.bias = res.bias;
    v.segment = backend_restarts_;
    if (k >= first) v.v_w = res.velocities_w[k - first];
  }
  backend_ = std::make_unique<SlidingWindowBackend>(options_.backend, [this](const std::string& m) {
    sink_->OnEvent("backend: " + m, false);
  });
  backend_->SetNextFrameId(index);
  backend_->Initialize(t_ns, vio_frames_[index].T_w_b, vio_frames_[index].v_w, res.bias);
  vio_frames_[index].in_backend = true;
  vio_frames_[index].history_index = backend_->history().size() - 1;
  vio_frames_[index].segment = backend_restarts_;
  vio_frames_[index].from_alignment = false;  // its state is the backend's first
  last_measured_t_ns_ = t_ns;
}

size_t System::EmittableVio() const {
  // Frames whose estimate is final: not in the backend's window any more (or never there),
  // and settled in the frontend; before the alignment nothing is final.
  if (!backend_) return emitted_;
  size_t upto = std::min(vo_->first_unsettled_frame(), vio_frames_.size());
  const uint64_t oldest = backend_->window().front().frame_id;
  return std::max(emitted_, std::min<size_t>(upto, oldest));
}

void System::EmitSettled(size_t upto) {
  const std::vector<FrameOutput>& frames = vo_->frames();
  for (; emitted_ < upto; ++emitted_) {
    const FrameOutput& f = frames[emitted_];
    FrameRecord& r = records_[emitted_];
    if (vio_) {
      VioFrame& v = vio_frames_[emitted_];
      if (v.in_backend && backend_) {
        const BackendState& b = backend_->history()[v.history_index];
        v.has_state = true;
        v.T_w_b = b.T_w_b;
        v.v_w = b.v_w;
        v.bias = b.bias;
      }
      r.has_pose = v.has_state;
      if (v.has_state) {
        r.T_w_b = v.T_w_b;
        r.segment = v.segment;
        r.pose_source = v.from_vo ? "vo" : v.from_alignment ? "alignment" : v.imu_only ? "imu_only" : "backend";
        r.has_imu_state = true;
        r.v_w = v.v_w;
        r.bias = v.bias;
        ++frames_with_pose_;
      }
    } else {
      r.has_pose = f.has_pose;
      if (f.has_pose) {
        r.T_w_b = BodyPose(f.T_w_c);
        r.segment = f.segment;
        r.pose_source = "vo";
        ++frames_with_pose_;
      }
    }
    r.is_keyframe = f.is_keyframe;
    r.state = f.state;
    r.detail = f.detail;
    r.tracking = f.tracking;
    r.num_active = f.num_active;
    r.num_immature = f.num_immature;
    r.num_reference = f.num_reference;
    r.health = f.health;
    if (vio_) {
      const VioFrame& v = vio_frames_[emitted_];
      if (std::isfinite(v.imu_scale)) {
        r.health.imu_scale = v.imu_scale;
        if (std::abs(std::log(v.imu_scale)) > std::log1p(options_.max_imu_scale_error)) r.health.AddFlag("imu_scale");
      }
      r.health.imu_rotation_deg = v.imu_rotation_deg;
      r.health.imu_translation_m = v.imu_translation_m;
      if (v.gated) r.health.AddFlag("imu_gate");
    }
    sink_->OnFrame(r);
  }
}

RunSummary System::Finish(const std::string& ended_early) {
  if (finished_) throw std::logic_error("System::Finish called twice");
  finished_ = true;
  vo_->Flush();  // mapping thread: the queued frames first
  if (vio_ && !static_checked_) {
    // No alignment attempt (e.g. the camera never moved enough): still say what the IMU saw.
    static_checked_ = true;
    static_start_ = DetectStaticStart(imu_, options_.backend.imu, options_.init);
    sink_->OnEvent(static_start_.message, static_start_.detected);
  }
  if (vio_ && !backend_ && alignment_attempts_ >= 0 && aligned_t_ns_ == 0) {
    // Never aligned: the frames keep the frontend's poses (arbitrary scale), said loudly.
    for (size_t k = 0; k < vio_frames_.size(); ++k) {
      const FrameOutput& f = vo_->frames()[k];
      if (f.has_pose && !vio_frames_[k].has_state) {
        vio_frames_[k].has_state = true;
        vio_frames_[k].from_vo = true;
        vio_frames_[k].T_w_b = BodyPose(f.T_w_c);
        vio_frames_[k].segment = f.segment;
        vio_failed_emitted_vo_ = true;
      }
    }
    if (vio_failed_emitted_vo_) {
      sink_->OnEvent("visual-inertial alignment never succeeded: the trajectory is the VO's (not metric, not "
                     "gravity-aligned)",
                     true);
    }
  }
  EmitSettled(vo_->frames().size());
  const std::vector<FrameOutput>& frames = vo_->frames();
  std::string not_initialized;
  if (vo_->num_initializations() == 0) {
    not_initialized = frames.empty() ? std::string("no frames") : frames.back().detail;
    if (not_initialized.find("parallax") != std::string::npos) {
      not_initialized = "the camera did not move enough for monocular initialization: " + not_initialized;
    }
    sink_->OnEvent("never initialized: " + not_initialized, false);
  } else if (!frames.empty() && frames.back().state == FrameState::kInitializing) {
    sink_->OnEvent("end of data while re-initializing: " + frames.back().detail, false);
  }
  // The final trajectory, then the final keyframe poses (the window's last estimates) and
  // the map with final depths.
  const bool final_on = options_.final_trajectory.enabled;
  const std::vector<KeyframePose> keyframe_poses = vo_->KeyframePoses();
  const FinalOutputs fin = final_on ? ComputeFinal(keyframe_poses) : FinalOutputs{};
  if (final_on) sink_->OnFinalTrajectory(fin.poses);
  std::vector<KeyframeRecord> keyframes;
  // vio: the final trajectory's pose of the keyframe's frame (through its segment's Sim(3)),
  // without it the trajectory's (backend) pose, when the frame has one.
  for (const KeyframePose& k : keyframe_poses) {
    SE3 T_w_b = BodyPose(k.T_w_c);
    if (vio_) {
      if (k.frame >= records_.size() || !records_[k.frame].has_pose) continue;
      T_w_b = final_on && fin.T_w_b[k.frame] ? *fin.T_w_b[k.frame] : records_[k.frame].T_w_b;
    }
    keyframes.push_back({k.id, k.frame, k.t_ns, T_w_b});
  }
  sink_->OnKeyframes(keyframes);
  const std::vector<MapPoint> map = vo_->MapPoints();
  if (!map.empty()) {
    std::map<int, size_t> frame_of_keyframe;
    for (const KeyframePose& k : keyframe_poses) frame_of_keyframe[k.id] = k.frame;
    std::vector<MapPointRecord> pts;
    for (const MapPoint& p : map) {
      // vo: world = the first body frame; vio: the frontend world through the host's segment
      // Sim(3) of the final trajectory, else through the alignment's last map_.
      const bool metric = vio_ && aligned_t_ns_ > 0;
      const Sim3Fit* fit = nullptr;
      if (metric && final_on) {
        const auto kf = frame_of_keyframe.find(p.host_keyframe);
        if (kf != frame_of_keyframe.end() && kf->second < fin.group.size()) {
          const auto g = fin.fits.find(fin.group[kf->second]);
          if (g != fin.fits.end()) fit = &g->second;
        }
      }
      Eigen::Vector3d p_w = T_b_c_ * p.p_w;
      double depth = p.depth;
      if (fit) {
        p_w = fit->Apply(p.p_w);
        depth = fit->scale * p.depth;
      } else if (metric) {
        p_w = map_.scale * (map_.R_w_wf * p.p_w) + map_.t_w_wf;
        depth = map_.scale * p.depth;
      }
      pts.push_back({p_w, static_cast<uint8_t>(std::clamp(static_cast<int>(p.intensity), 0, 255)), p.host_keyframe,
                     depth});
    }
    sink_->OnMap(pts);
  }
  RunSummary s;
  s.counts["frames"] = static_cast<int64_t>(frames.size());
  s.counts["frames_with_pose"] = frames_with_pose_;
  s.counts["keyframes"] = vo_->num_keyframes();
  s.counts["initializations"] = vo_->num_initializations();
  s.counts["tracking_losses"] = vo_->num_losses();
  s.counts["tracker_full_retracks"] = vo_->num_full_retracks();
  s.counts["tracker_finer_tracks"] = vo_->num_finer_tracks();
  s.counts["tracker_finer_tracks_kept"] = vo_->num_finer_tracks_kept();
  s.counts["initializer_frames_retracked"] = vo_->num_retracked_initializer_frames();
  s.counts["map_points"] = static_cast<int64_t>(map.size());
  std::string losses;
  for (const FrameOutput& f : frames) {
    if (f.state == FrameState::kLost) losses += (losses.empty() ? "" : "; ") + std::to_string(f.t_ns) + ": " + f.detail;
  }
  s.results["losses"] = losses.empty() ? "none" : losses;
  s.results["initialized"] = vo_->num_initializations() > 0 ? "true" : "false";
  if (!not_initialized.empty()) s.results["not_initialized_reason"] = not_initialized;
  s.results["camera_source_model"] = source_camera_->Name();
  const double ms_per_frame = frames.empty() ? 0.0 : sum_frontend_ms_ / static_cast<double>(frames.size());
  s.results["ms_per_frame_frontend"] = std::to_string(ms_per_frame);
  if (!ended_early.empty()) s.results["ended_early"] = ended_early;
  s.results["mapping_thread"] = options_.frontend.mapping_thread ? "true" : "false";
  if (options_.frontend.mapping_thread) s.counts["mapping_traces_skipped"] = vo_->num_skipped_traces();
  if (dropped_images_ > 0 || options_.frontend.mapping_thread) {
    const int64_t offered = static_cast<int64_t>(frames.size()) + dropped_images_;
    s.counts["frames_dropped_realtime"] = dropped_images_;
    s.results["realtime_processed_fraction"] =
        std::to_string(offered > 0 ? static_cast<double>(frames.size()) / static_cast<double>(offered) : 0.0);
  }
  if (vio_) WriteVioSummary(&s);
  if (final_on) WriteFinalSummary(fin, &s);
  s.profile = ProfileTable();
  s.exit_status = "ok";
  s.message = vo_->num_initializations() > 0 ? "" : "not initialized: " + not_initialized;
  sink_->OnFinish(s);
  return s;
}

System::FinalOutputs System::ComputeFinal(const std::vector<KeyframePose>& keyframe_poses) const {
  const std::vector<FrameOutput>& frames = vo_->frames();
  const size_t n = std::min(frames.size(), records_.size());
  std::vector<FinalFrameInput> in(n);
  std::vector<std::optional<SE3>> keyframe_pose(n);
  for (const KeyframePose& k : keyframe_poses) {
    if (k.frame < n) keyframe_pose[k.frame] = k.T_w_c;
  }
  for (size_t i = 0; i < n; ++i) {
    const FrameOutput& f = frames[i];
    in[i].has_pose = f.has_pose;
    in[i].T_wf_c = f.T_w_c;
    in[i].is_keyframe = f.is_keyframe;
    // The tracker's relative pose (tracked frames, and the initializer's frames tracked again
    // at its success), unless the IMU gate refused it (vio).
    in[i].use_tracking = f.state != FrameState::kLost && f.reference_frame >= 0 &&
                         f.tracking.status == TrackingStatus::kOk &&
                         !(vio_ && i < vio_frames_.size() && vio_frames_[i].gated);
    in[i].reference_frame = f.reference_frame;
    in[i].T_cur_ref = f.tracking.T_cur_ref;
  }
  const std::vector<std::optional<SE3>> cam = ComposeFinalCameraPoses(in, keyframe_pose);
  FinalOutputs out;
  out.T_w_b.assign(n, std::nullopt);
  out.group.assign(n, {-1, -1});
  if (vio_) {
    // Pairs per (frontend segment, world segment): the final frontend camera pose against the
    // backend's online camera pose of frames the backend estimated with a visual measurement.
    std::map<std::pair<int, int>, std::pair<std::vector<SE3>, std::vector<SE3>>> pairs;
    for (size_t i = 0; i < n; ++i) {
      const FrameRecord& r = records_[i];
      if (!cam[i] || !r.has_pose || frames[i].segment < 0) continue;
      out.group[i] = {frames[i].segment, r.segment};
      if (r.pose_source != "backend" || i >= vio_frames_.size() || vio_frames_[i].gated) continue;
      auto& [src, ref] = pairs[out.group[i]];
      src.push_back(*cam[i]);
      ref.push_back(r.T_w_b * T_b_c_);
    }
    for (const auto& [key, pr] : pairs) {
      if (static_cast<int>(pr.first.size()) < options_.final_trajectory.min_fit_frames) continue;
      try {
        out.fits[key] = FitSim3ToReference(pr.first, pr.second);
      } catch (const std::invalid_argument&) {
        // Degenerate (no spread, negative scale): this group keeps its online poses.
      }
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const FrameRecord& r = records_[i];
    if (!r.has_pose) continue;
    FinalPoseRecord p;
    p.id = r.id;
    p.t_ns = r.t_ns;
    p.segment = r.segment;
    p.T_w_b = r.T_w_b;
    if (cam[i] && !vio_) {
      p.T_w_b = BodyPose(*cam[i]);
      p.from_final = true;
    } else if (cam[i]) {
      const auto g = out.fits.find(out.group[i]);
      if (g != out.fits.end()) {
        p.T_w_b = g->second.Apply(*cam[i]) * T_c_b_;
        p.from_final = true;
      }
    }
    (p.from_final ? out.composed : out.online) += 1;
    out.T_w_b[i] = p.T_w_b;
    out.poses.push_back(p);
  }
  return out;
}

void System::WriteFinalSummary(const FinalOutputs& fin, RunSummary* s) const {
  s->counts["final_frames_composed"] = fin.composed;
  s->counts["final_frames_online"] = fin.online;
  if (!vio_) return;
  int i = 0;
  char line[256];
  for (const auto& [key, fit] : fin.fits) {
    std::snprintf(line, sizeof(line),
                  "frontend segment %d, world segment %d: %d frames, scale %.6f m/unit (online map %.6f), "
                  "position rms %.4f m, rotation rms %.3f deg",
                  key.first, key.second, fit.num_pairs, fit.scale, map_.scale, fit.position_rms, fit.rotation_rms_deg);
    s->results["final_fit_" + std::to_string(i++)] = line;
  }
  if (fin.fits.empty()) s->results["final_fit"] = "none (no segment with enough backend frames): online poses";
}

std::string System::ProfileTable() const {
  // Totals over the run per stage; the frontend's from its own sums (both threads).
  const FrontendStageTimes fe = vo_->StageTotals();
  const double frames = static_cast<double>(std::max<size_t>(1, records_.size()));
  const double keyframes = static_cast<double>(std::max(1, vo_->num_keyframes()));
  std::vector<std::pair<std::string, double>> rows = {{"preprocess (read, undistort, photometric)", sum_preprocess_ms_}};
  for (const auto& row : fe.Labelled()) rows.push_back(row);
  // frontend_ms is the calling thread's frontend time: what the stages above do not cover
  // there (frame bookkeeping, health, the vio hook's frontend part).
  const double caller_stages = options_.frontend.mapping_thread
                                   ? fe.pyramid_ms + fe.initializer_ms + fe.tracking_ms + fe.keyframe_decision_ms
                                   : fe.Sum();
  rows.emplace_back("frontend other", std::max(0.0, sum_frontend_ms_ - caller_stages));
  if (vio_) {
    rows.emplace_back("backend (IMU prediction, window update)", sum_backend_ms_);
    rows.emplace_back("visual-inertial alignment", sum_init_ms_);
  }
  double total = 0.0;
  for (const auto& [name, ms] : rows) total += ms;
  std::ostringstream o;
  o << "# Stage profile: " << records_.size() << " frames, " << vo_->num_keyframes() << " keyframes, mode "
    << options_.mode << (options_.frontend.mapping_thread ? ", mapping thread (its stages' wall time on that thread)" : "")
    << "\n\n| stage | ms per frame | ms per keyframe | share |\n|---|---:|---:|---:|\n";
  char line[256];
  for (const auto& [name, ms] : rows) {
    std::snprintf(line, sizeof(line), "| %s | %.3f | %.3f | %.1f %% |\n", name.c_str(), ms / frames, ms / keyframes,
                  total > 0 ? 100.0 * ms / total : 0.0);
    o << line;
  }
  std::snprintf(line, sizeof(line), "| **total** | %.3f | %.3f | 100 %% |\n", total / frames, total / keyframes);
  o << line
    << "\nms per frame = stage total / frames; ms per keyframe = stage total / keyframes (the keyframe stages run "
       "only at keyframes); share = of the sum of all rows.\n";
  return o.str();
}

namespace {
std::string Vec(const Eigen::Vector3d& v) {
  std::ostringstream o;
  o.precision(6);
  o << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return o.str();
}
}  // namespace

void System::WriteVioSummary(RunSummary* s) const {
  s->counts["vi_alignment_attempts"] = alignment_attempts_;
  s->counts["imu_only_frames"] = imu_only_frames_;
  s->counts["scale_refreshes"] = scale_refreshes_;
  s->counts["scale_refreshes_refused"] = scale_refreshes_refused_;
  s->counts["backend_restarts"] = backend_restarts_;
  s->counts["reference_mismatches"] = reference_mismatches_;
  s->counts["tracking_gated"] = tracking_gated_;
  s->counts["rejected_reinitializations"] = vo_->num_rejected_initializations();
  s->results["static_start"] = static_checked_ ? static_start_.message : "not checked (no alignment attempt)";
  if (static_start_.detected) {
    s->results["static_start_gravity_b"] = Vec(static_start_.gravity_b);
    s->results["static_start_gyro_bias"] = Vec(static_start_.gyro_bias);
  }
  s->results["vi_initialized"] = aligned_t_ns_ > 0 ? "true" : "false";
  if (aligned_t_ns_ > 0) {
    const AlignmentResult& a = alignment_;
    s->results["vi_init_t_ns"] = std::to_string(aligned_t_ns_);
    s->results["vi_init_frame"] = std::to_string(aligned_frame_);
    s->results["vi_init_time_after_start_s"] =
        std::to_string(1e-9 * static_cast<double>(aligned_t_ns_ - (records_.empty() ? 0 : records_[0].t_ns)));
    s->results["vi_init_scale"] = std::to_string(a.scale);
    s->results["vi_init_gravity_frontend_world"] = Vec(a.gravity_wf);
    s->results["vi_init_gravity_norm_free"] = std::to_string(a.gravity_norm_free);
    s->results["vi_init_gyro_bias"] = Vec(a.bias.gyro);
    s->results["vi_init_accel_bias"] = Vec(a.bias.accel);
    s->results["vi_init_scale_rel_sigma"] = std::to_string(a.scale_rel_sigma);
    s->results["vi_init_condition_number"] = std::to_string(a.condition_number);
    s->results["vi_init_pairs"] = std::to_string(a.pairs);
  }
  std::string rejections;
  for (const std::string& r : alignment_rejections_) rejections += (rejections.empty() ? "" : "; ") + r;
  s->results["vi_init_rejections"] = rejections.empty() ? "none" : rejections;
  if (vio_failed_emitted_vo_) s->results["trajectory_metric"] = "false (alignment failed: VO poses)";
  else s->results["trajectory_metric"] = aligned_t_ns_ > 0 ? "true" : "false";
  if (backend_) {
    s->results["final_gyro_bias"] = Vec(backend_->Newest().bias.gyro);
    s->results["final_accel_bias"] = Vec(backend_->Newest().bias.accel);
  }
  const double n = records_.empty() ? 1.0 : static_cast<double>(records_.size());
  s->results["ms_per_frame_backend"] = std::to_string(sum_backend_ms_ / n);
  s->results["ms_per_frame_init"] = std::to_string(sum_init_ms_ / n);
}

}  // namespace dvio
