// Running dvio's system (vio/system.h) on a dataset folder or on data streamed from Python:
//   dvio.run(dataset, mode="vo", out=None, ...)   the whole sequence (EurocSource + System +
//                                                 RunSource), results in memory, and the
//                                                 run-outputs folder too when `out` is given
//   dvio.EurocSource(path)                        the events of an ASL folder, in time order
//   dvio.System(camera, ...)                      add_imu / add_image / finish, frame by frame
// The modes are those of SystemOptions::mode (the system library's; "vo" so far).
#include <opencv2/core.hpp>
#include <sstream>

#include "bindings.h"

#ifdef DVIO_PYTHON_HAS_VIO
#include "dvio/frontend/vo_options_yaml.h"
#include "dvio/io/ground_truth.h"
#include "dvio/vio/run_folder_sink.h"
#include "dvio/vio/runner.h"
#include "dvio/vio/system_options_yaml.h"
#include "dvio/vio/sensor_source.h"
#include "dvio/vio/system.h"
#endif

namespace dvio::python {

#ifdef DVIO_PYTHON_HAS_VIO
namespace {

// Forwards everything to the in-memory sink and, when there is one, the run folder.
class TeeSink final : public RunSink {
 public:
  TeeSink(MemorySink* memory, RunSink* folder) : memory_(memory), folder_(folder) {}
  void OnFrame(const FrameRecord& f) override {
    memory_->OnFrame(f);
    if (folder_) folder_->OnFrame(f);
  }
  void OnEvent(const std::string& line, bool notable) override {
    memory_->OnEvent(line, notable);
    if (folder_) folder_->OnEvent(line, notable);
  }
  void OnKeyframes(const std::vector<KeyframeRecord>& k) override {
    memory_->OnKeyframes(k);
    if (folder_) folder_->OnKeyframes(k);
  }
  void OnFinalTrajectory(const std::vector<FinalPoseRecord>& p) override {
    memory_->OnFinalTrajectory(p);
    if (folder_) folder_->OnFinalTrajectory(p);
  }
  void OnMap(const std::vector<MapPointRecord>& p) override {
    memory_->OnMap(p);
    if (folder_) folder_->OnMap(p);
  }
  void OnFinish(const RunSummary& s) override {
    memory_->OnFinish(s);
    if (folder_) folder_->OnFinish(s);
  }

 private:
  MemorySink* memory_;
  RunSink* folder_;
};

// The trajectory (frames with a pose, or keyframes only) of a finished or running system.
Trajectory ToTrajectory(const std::vector<FrameRecord>& frames, bool keyframes_only) {
  Trajectory t;
  for (const FrameRecord& f : frames) {
    if (!f.has_pose || (keyframes_only && !f.is_keyframe)) continue;
    TrajectoryState s;
    s.t_ns = f.t_ns;
    s.T_w_b = f.T_w_b;
    t.states.push_back(s);
  }
  return t;
}

// Records with t_ns and T_w_b (KeyframeRecord, FinalPoseRecord) as a Trajectory.
template <typename Record>
Trajectory PosesOf(const std::vector<Record>& records) {
  Trajectory t;
  for (const Record& r : records) {
    TrajectoryState s;
    s.t_ns = r.t_ns;
    s.T_w_b = r.T_w_b;
    t.states.push_back(s);
  }
  return t;
}

// The keyframe poses of a run: the final ones (KeyframeRecord, after the last BA, what
// keyframes.txt holds) once the run finished, else the online poses of the keyframe frames.
Trajectory KeyframeTrajectory(const MemorySink& sink) {
  if (sink.keyframes.empty()) return ToTrajectory(sink.frames, true);
  return PosesOf(sink.keyframes);
}

cv::Mat ImageFromNumpy(const py::array& array) {
  const py::array_t<uint8_t, py::array::c_style | py::array::forcecast> a(array);
  if (a.ndim() != 2) throw std::invalid_argument("image: a 2-D uint8 array (rows, cols) is expected");
  cv::Mat view(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC1, const_cast<uint8_t*>(a.data()));
  return view.clone();
}

py::array ImageToNumpy(const cv::Mat& image) {
  cv::Mat m = image;
  if (m.type() != CV_8UC1) image.convertTo(m, CV_8U);
  if (m.channels() != 1) throw std::runtime_error("image: only single-channel images are returned");
  py::array_t<uint8_t> out({m.rows, m.cols});
  for (int r = 0; r < m.rows; ++r) std::memcpy(out.mutable_data(r, 0), m.ptr<uint8_t>(r), static_cast<size_t>(m.cols));
  return out;
}

PhotometricCalibration Photometric(const std::string& pcalib, const std::string& vignette) {
  if (pcalib.empty() && vignette.empty()) return PhotometricCalibration();
  return PhotometricCalibration::Load(pcalib, vignette);
}

SystemOptions MakeOptions(const std::string& mode, int width, int height) {
  SystemOptions o;
  o.mode = mode;
  o.pinhole_width = width;
  o.pinhole_height = height;
  ValidateSystemOptions(o);
  return o;
}

// dvio.System: a System with its own in-memory sink, fed from Python.
class PySystem {
 public:
  PySystem(const SystemOptions& options, const CameraCalibration& camera, const PhotometricCalibration& photometric)
      : sink_(std::make_unique<MemorySink>()), system_(std::make_unique<System>(options, camera, photometric, sink_.get())) {}
  void AddImu(const ImuSample& s) { system_->AddImu(s); }
  void AddImage(int64_t t_ns, const py::array& image, const std::string& origin) {
    const cv::Mat m = ImageFromNumpy(image);
    py::gil_scoped_release release;
    system_->AddImage(t_ns, m, origin);
  }
  RunSummary Finish() {
    py::gil_scoped_release release;
    return system_->Finish();
  }
  const MemorySink& sink() const { return *sink_; }
  const System& system() const { return *system_; }

 private:
  std::unique_ptr<MemorySink> sink_;
  std::unique_ptr<System> system_;
};

std::shared_ptr<MemorySink> Run(const std::string& dataset, const std::string& mode, const std::string& out,
                                const std::string& config, double start_s, double duration_s, int width, int height,
                                const std::string& pcalib, py::object vignette_arg) {
  SystemOptions options = MakeOptions(mode, width, height);
  EurocSourceOptions so;
  so.start_s = start_s;
  so.duration_s = duration_s;
  EurocSource source(dataset, so);
  // As `dvio run`: the dataset's IMU noise (mode vio), then the config file over it.
  ApplySourceCalibration(source, &options);
  if (!config.empty()) ApplySystemOptionsFile(config, &options);
  // As `dvio run`: the sequence's own cam0/vignette.png unless vignette=False / a path.
  std::string vignette;
  if (vignette_arg.is_none()) {
    vignette = source.DefaultVignette();
  } else if (py::isinstance<py::str>(vignette_arg)) {
    vignette = vignette_arg.cast<std::string>();
  } else if (vignette_arg.cast<bool>()) {
    vignette = source.DefaultVignette();
  }
  const PhotometricCalibration photometric = Photometric(pcalib, vignette);
  auto memory = std::make_shared<MemorySink>();
  std::unique_ptr<RunFolderSink> folder;
  if (!out.empty()) {
    RunInfo info;
    std::ostringstream cmd;
    cmd << "dvio.run(" << dataset << ", mode=" << mode << ", out=" << out << ")";
    info.command = cmd.str();
    info.version = "python";
    info.git_revision = "unknown";
    info.dataset = source.Description();
    info.options["run"]["mode"] = mode;
    info.options["run"]["start_s"] = start_s;
    info.options["run"]["duration_s"] = duration_s;
    info.options["run"]["pinhole_size"] = std::vector<int>{width, height};
    info.options["run"]["pcalib"] = pcalib;
    info.options["run"]["vignette"] = vignette;
    info.options["frontend"] = YAML::Load(VisualOdometryOptionsToYaml(options.frontend));
    folder = std::make_unique<RunFolderSink>(out, info, SystemOptionsToYaml(options));
  }
  TeeSink tee(memory.get(), folder.get());
  System system(options, source.camera(), photometric, &tee);
  py::gil_scoped_release release;
  RunSource(source, system);
  return memory;
}

}  // namespace
#endif  // DVIO_PYTHON_HAS_VIO

void BindSystem(py::module_& m) {
#ifndef DVIO_PYTHON_HAS_VIO
  m.attr("HAS_SYSTEM") = false;
#else
  m.attr("HAS_SYSTEM") = true;

  py::class_<CameraCalibration>(m, "CameraCalibration", "A camera's model, intrinsics and T_b_c (io/calibration.h).")
      .def(py::init<>())
      .def_readwrite("name", &CameraCalibration::name)
      .def_readwrite("camera_model", &CameraCalibration::camera_model)
      .def_readwrite("width", &CameraCalibration::width)
      .def_readwrite("height", &CameraCalibration::height)
      .def_readwrite("intrinsics", &CameraCalibration::intrinsics, "fu, fv, cu, cv [px]")
      .def_readwrite("distortion_model", &CameraCalibration::distortion_model)
      .def_readwrite("distortion", &CameraCalibration::distortion)
      .def_readwrite("T_b_c", &CameraCalibration::T_b_c)
      .def_readwrite("rate_hz", &CameraCalibration::rate_hz)
      .def_readwrite("time_offset_s", &CameraCalibration::time_offset_s);

  py::class_<TrackingResult>(m, "TrackingResult")
      .def_readonly("rmse", &TrackingResult::rmse)
      .def_readonly("num_residuals", &TrackingResult::num_residuals)
      .def_readonly("inlier_fraction", &TrackingResult::inlier_fraction)
      .def_readonly("T_cur_ref", &TrackingResult::T_cur_ref)
      .def_readonly("information_ref_cur", &TrackingResult::information_ref_cur,
                    "6x6 information on the right perturbation of T_ref_cur (what RelativePoseFactor takes)");
  py::class_<FrameRecord>(m, "FrameRecord", "One settled frame of a run (vio/run_sink.h).")
      .def_readonly("id", &FrameRecord::id)
      .def_readonly("t_ns", &FrameRecord::t_ns)
      .def_readonly("origin", &FrameRecord::origin)
      .def_readonly("has_pose", &FrameRecord::has_pose)
      .def_readonly("T_w_b", &FrameRecord::T_w_b, "body pose in the world (valid if has_pose)")
      .def_readonly("is_keyframe", &FrameRecord::is_keyframe)
      .def_property_readonly("state", [](const FrameRecord& r) { return std::string(ToString(r.state)); })
      .def_readonly("detail", &FrameRecord::detail)
      .def_readonly("tracking", &FrameRecord::tracking)
      .def_readonly("num_active", &FrameRecord::num_active)
      .def_readonly("num_immature", &FrameRecord::num_immature)
      .def_readonly("total_ms", &FrameRecord::total_ms)
      .def_readonly("stages_ms", &FrameRecord::stages_ms);
  py::class_<RunSummary>(m, "RunSummary")
      .def_readonly("counts", &RunSummary::counts)
      .def_readonly("results", &RunSummary::results)
      .def_readonly("exit_status", &RunSummary::exit_status)
      .def_readonly("message", &RunSummary::message);
  py::class_<MemorySink, std::shared_ptr<MemorySink>>(m, "RunResult", "What a run produced, in memory.")
      .def_readonly("frames", &MemorySink::frames)
      .def_readonly("events", &MemorySink::events)
      .def_readonly("summary", &MemorySink::summary)
      .def_property_readonly("map_points", [](const MemorySink& s) {
        Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> out(s.map.size(), 3);
        for (size_t i = 0; i < s.map.size(); ++i) out.row(i) = s.map[i].transpose();
        return out;
      }, "(N, 3) semi-dense map in the world frame [m]")
      .def("trajectory", [](const MemorySink& s) { return ToTrajectory(s.frames, false); },
           "Frames with a pose, as a Trajectory (evaluate it with dvio.evaluate).")
      .def("keyframes", &KeyframeTrajectory,
           "Keyframe poses: the final ones (as keyframes.txt) after the run, else the online ones.")
      .def("final_trajectory", [](const MemorySink& s) { return PosesOf(s.final_trajectory); },
           "Every frame from the final keyframe poses (as trajectory_final.txt), once the run finished; empty before.");

  m.def("run", &Run, py::arg("dataset"), py::arg("mode") = "vo", py::arg("out") = "", py::arg("config") = "",
        py::arg("start_s") = 0.0, py::arg("duration_s") = 0.0, py::arg("width") = 640, py::arg("height") = 480,
        py::arg("pcalib") = "", py::arg("vignette") = py::none(),
        "Runs the system (mode 'vo': monocular direct VO; 'vio': camera + IMU, metric, with the dataset's\n"
        "imu0 noise) on an EuRoC ASL folder (or its mav0) and returns a RunResult; with out=DIR it also\n"
        "writes the run-outputs folder as `dvio run` does. config: an options YAML as `dvio run --config`\n"
        "takes (a run's options.yaml). vignette: None = the sequence's cam0/vignette.png if any,\n"
        "a path, or False.");

  py::class_<EurocSource>(m, "EurocSource", "An EuRoC ASL folder as time-ordered IMU and image events.")
      .def(py::init([](const std::string& path, double start_s, double duration_s, bool with_imu) {
             EurocSourceOptions o;
             o.start_s = start_s;
             o.duration_s = duration_s;
             o.with_imu = with_imu;
             return std::make_unique<EurocSource>(path, o);
           }),
           py::arg("path"), py::arg("start_s") = 0.0, py::arg("duration_s") = 0.0, py::arg("with_imu") = true)
      .def("description", &EurocSource::Description)
      .def("camera", &EurocSource::camera)
      .def("has_imu", &EurocSource::has_imu)
      .def("num_images", &EurocSource::num_images)
      .def("default_vignette", &EurocSource::DefaultVignette)
      .def("next", [](EurocSource& s) -> py::object {
        SourceEvent e;
        if (!s.Next(&e)) return py::none();
        if (e.kind == SourceEvent::Kind::kImu) return py::make_tuple("imu", e.t_ns, e.imu, e.origin);
        return py::make_tuple("image", e.t_ns, ImageToNumpy(e.image), e.origin);
      }, "('imu', t_ns, ImuSample, origin) or ('image', t_ns, uint8 array, origin), None at the end.");

  py::class_<SystemOptions>(m, "SystemOptions")
      .def(py::init([](const std::string& mode, const std::string& config, int w, int h) {
             SystemOptions o = MakeOptions(mode, w, h);
             if (!config.empty()) ApplySystemOptionsFile(config, &o);  // as dvio run --config
             return o;
           }),
           py::arg("mode") = "vo", py::arg("config") = "", py::arg("width") = 640, py::arg("height") = 480)
      .def_readwrite("mode", &SystemOptions::mode)
      .def_readwrite("pinhole_width", &SystemOptions::pinhole_width)
      .def_readwrite("pinhole_height", &SystemOptions::pinhole_height)
      .def("frontend_yaml", [](const SystemOptions& o) { return VisualOdometryOptionsToYaml(o.frontend); },
           "The frontend options as YAML (loadable with config=...).")
      .def("yaml", [](const SystemOptions& o) { return SystemOptionsToYaml(o); },
           "All options as YAML, as a run's options.yaml (loadable with config=...).");

  py::class_<PySystem>(m, "System",
                       "The system fed frame by frame: System(options, camera, pcalib='', vignette='');\n"
                       "add_imu(sample), add_image(t_ns, uint8 array, origin), finish() -> RunSummary;\n"
                       "frames / trajectory() so far (settled frames only).")
      .def(py::init([](const SystemOptions& o, const CameraCalibration& c, const std::string& pcalib,
                       const std::string& vignette) { return std::make_unique<PySystem>(o, c, Photometric(pcalib, vignette)); }),
           py::arg("options"), py::arg("camera"), py::arg("pcalib") = "", py::arg("vignette") = "")
      .def("add_imu", &PySystem::AddImu, py::arg("sample"))
      .def("add_image", &PySystem::AddImage, py::arg("t_ns"), py::arg("image"), py::arg("origin") = "python")
      .def("finish", &PySystem::Finish)
      .def_property_readonly("frames", [](const PySystem& s) { return s.sink().frames; })
      .def("result", [](const PySystem& s) { return std::make_shared<MemorySink>(s.sink()); },
           "A copy of everything emitted so far, as a RunResult.")
      .def("trajectory", [](const PySystem& s) { return ToTrajectory(s.sink().frames, false); });
#endif
}

}  // namespace dvio::python
