// EuRoC-replay: a complete synthetic EuRoC ASL folder (Burri et al., IJRR 2016, sec. 3)
// from a trajectory (a real ground truth, spline-fitted, or the built-in flight), the
// analytic IMU with the Kalibr noise model, and the ray-traced scene:
//
//   DIR/mav0/cam0/data/<t_ns>.png      752 x 480, 8-bit, 20 Hz, EuRoC cam0 optics
//   DIR/mav0/cam0/data.csv, sensor.yaml (EuRoC intrinsics, radtan, T_BS)
//   DIR/mav0/cam0/exposure.csv          per-frame exposure gain (synthetic extra; drift x steps)
//   DIR/mav0/cam0/vignette.png          16-bit vignetting map, 65535 = 1 (TUM-mono style)
//   DIR/mav0/imu0/data.csv, sensor.yaml 200 Hz (simulated, or the real IMU: real_imu_path)
//   DIR/mav0/state_groundtruth_estimate0/data.csv  200 Hz pose, velocity, biases
//   DIR/mav0/depth0/data/<t_ns>.png     optional 16-bit depth [mm] (camera z)
//   DIR/mav0/body.yaml, DIR/mav0/synth_options.yaml (everything that produced the folder)
// With camera.model = "equidistant" the folder is TUM-VI-like instead (SynthCameraOptions).
//
// The folder is assembled as DIR/mav0.partial and renamed to DIR/mav0 only when complete;
// on any error the partial folder is removed, so a DIR/mav0 is always whole.
#pragma once

#include <cstdint>
#include <functional>
#include <istream>
#include <string>

#include "dvio/config/options.h"
#include "dvio/synth/imu_simulator.h"
#include "dvio/synth/renderer.h"
#include "dvio/synth/scene.h"
#include "dvio/synth/trajectory.h"

namespace YAML {
class Node;
}  // namespace YAML

namespace dvio::synth {

// The rendered camera. "euroc": EuRoC's cam0 (752x480 pinhole-radtan, written as
// cam0/sensor.yaml), `downscale` an integer factor for fast tests. "equidistant": a
// TUM-VI-like Kannala-Brandt fisheye at width x height, written the TUM-VI way: Kalibr
// DIR/camchain-imucam.yaml + DIR/imu.yaml (no sensor.yaml) and the ground truth as
// mav0/mocap0/data.csv (ASL pose, body = IMU) instead of state_groundtruth_estimate0.
struct SynthCameraOptions {
  std::string model = "euroc";  // "euroc" or "equidistant"
  int downscale = 1;            // euroc only: image and intrinsics divided by this
  int width = 512;              // equidistant only [px]
  int height = 512;             // equidistant only [px]

  template <typename V>
  void VisitFields(V& v) {
    v("model", model, "", "the rendered camera", opt::OneOf{{"euroc", "equidistant"}});
    v("downscale", downscale, "-", "euroc only: image and intrinsics divided by this", opt::Min(1));
    v("width", width, "px", "equidistant only", opt::Min(1));
    v("height", height, "px", "equidistant only", opt::Min(1));
  }
};

struct SequenceOptions {
  std::string trajectory_path;   // ground truth (TUM or ASL); empty: built-in flight
  // A real ASL IMU csv on the ground truth's clock (EuRoC: imu0/data.csv): its samples in the
  // rendered span replace the simulated IMU, frames are every (imu.rate_hz / camera_rate_hz)-th
  // real sample (EuRoC's cameras are triggered so), and the ground-truth biases are the
  // trajectory's own (an ASL ground truth with biases), or the ground truth is written as an
  // ASL pose file (no velocity, no biases) when the trajectory has none. Empty: simulate.
  std::string real_imu_path;
  double start_s = 0.0;          // segment start after the first ground-truth pose [s]
  double duration_s = 0.0;       // segment length [s]; 0: to the end (10 s for the flight)
  bool scene_given = false;      // false: hall for MH_* trajectories, room otherwise
  uint64_t seed = 1;             // IMU noise, sensor noise, exposure phase
  bool noise = true;             // false: exact IMU (zero biases) and noise-free images
  double camera_rate_hz = 20.0;  // [Hz]; must divide the IMU rate
  double exposure_variation = 0.12;  // relative amplitude of the auto-exposure drift
  double exposure_period_s = 7.0;    // period of the exposure drift [s]
  // Auto-exposure-like steps on top of the drift: every exposure_step_interval_s (0 = none)
  // the gain moves to a new level exp(u * ln(exposure_step_max_ratio)), u uniform in [-1, 1]
  // from the seed, linearly over exposure_step_ramp_s (0 = an instant step between frames).
  double exposure_step_interval_s = 0.0;  // [s]
  double exposure_step_max_ratio = 1.6;   // largest level / 1 and 1 / level (>= 1)
  double exposure_step_ramp_s = 0.0;      // [s]
  double exposure_time_s = 0.005;    // exposure window for motion blur [s]
  int motion_blur_samples = 1;       // sub-poses over the exposure (1 = no blur)
  bool write_depth = false;          // write depth0/
  int num_threads = 0;               // frame-parallel rendering; 0 = all cores
  SynthCameraOptions camera;
  ImuSimOptions imu;
  RenderOptions render;
  SceneOptions scene;
  SplineFitOptions fit;
  ProceduralFlightOptions flight;

  // The field list (config/options.h). scene_kind (root key, room | hall; sets scene.kind
  // and scene_given) is read and written by the sequence's own loader (synth/sequence.cc).
  template <typename V>
  void VisitFields(V& v) {
    v("trajectory_path", trajectory_path, "", "ground truth (TUM or ASL); empty: built-in flight");
    v("real_imu_path", real_imu_path, "", "real ASL IMU csv for the span instead of the simulated IMU; empty: simulate");
    v("start_s", start_s, "s", "segment start after the first ground-truth pose", opt::Min(0));
    v("duration_s", duration_s, "s", "segment length; 0: to the end (10 s for the flight)", opt::Min(0));
    v.Skip(scene_given);
    v("seed", seed, "", "IMU noise, sensor noise, exposure phase");
    v("noise", noise, "", "false: exact IMU (zero biases) and noise-free images");
    v("camera_rate_hz", camera_rate_hz, "Hz", "must divide the IMU rate", opt::Above(0));
    v("exposure_variation", exposure_variation, "-", "relative amplitude of the auto-exposure drift", opt::Min(0));
    v("exposure_period_s", exposure_period_s, "s", "period of the exposure drift", opt::Above(0));
    v("exposure_step_interval_s", exposure_step_interval_s, "s", "auto-exposure-like steps every this long, 0: none",
      opt::Min(0));
    v("exposure_step_max_ratio", exposure_step_max_ratio, "-", "largest step level / 1 and 1 / level", opt::Min(1));
    v("exposure_step_ramp_s", exposure_step_ramp_s, "s", "a step's linear ramp, 0: instant", opt::Min(0));
    v("exposure_time_s", exposure_time_s, "s", "exposure window for motion blur", opt::Min(0));
    v("motion_blur_samples", motion_blur_samples, "samples", "sub-poses over the exposure, 1: no blur", opt::Min(1));
    v("write_depth", write_depth, "", "write depth0/");
    v("num_threads", num_threads, "threads", "frame-parallel rendering, 0: all cores", opt::Min(0));
    v.Section("camera", camera, "");
    v.Section("imu", imu, "");
    v.Section("render", render, "");
    v.Section("scene", scene, "");
    v.Section("fit", fit, "spline fit of the ground truth");
    v.Section("flight", flight, "the built-in flight");
  }
};

// Loads options from a YAML file (keys as the field names; nested maps imu, render,
// scene, fit, flight); unknown keys are an error naming the file. Missing keys keep
// their defaults.
void LoadSequenceOptions(const std::string& path, SequenceOptions* options);
// The same from a stream (e.g. in-memory text); `name` stands for the file in messages.
void LoadSequenceOptions(std::istream& in, const std::string& name, SequenceOptions* options);
// ... and from a parsed YAML root (`path` for messages).
void ApplySequenceOptionsYaml(const YAML::Node& root, const std::string& path, SequenceOptions* options);
// The options as YAML text (written as synth_options.yaml).
std::string SequenceOptionsYaml(const SequenceOptions& options);

struct SequenceReport {
  int num_frames = 0;
  int num_imu = 0;
  double duration_s = 0.0;
  double render_seconds = 0.0;   // wall time of rendering + PNG writing
  SplineFitReport fit;
  std::string scene;
  std::string mav0_path;
};

// Writes DIR/mav0. Throws std::runtime_error (naming the file, line, time or option at
// fault) on bad input: unreadable or malformed trajectory, gaps, too few poses, a start
// outside the trajectory, a trajectory leaving the scene, an existing DIR/mav0, or an
// unwritable DIR. `progress(done, total)` is called after each frame (any thread order).
SequenceReport GenerateSequence(const SequenceOptions& options, const std::string& out_dir,
                                const std::function<void(int, int)>& progress = {});

}  // namespace dvio::synth
