// Trajectory and IMU files (io/ground_truth.h, io/imu_data.h) and trajectory evaluation:
// association, alignment (SE3, Sim3, position + yaw), ATE, RPE (benchmarks/harness).
#include "bindings.h"
#include "dvio/benchmarks/harness/alignment.h"
#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/io/ground_truth.h"
#include "dvio/io/imu_data.h"

namespace dvio::python {
namespace {

using RowsX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowsX4 = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;

RowsX3 ToRows(const std::vector<Eigen::Vector3d>& v) {
  RowsX3 out(v.size(), 3);
  for (size_t i = 0; i < v.size(); ++i) out.row(i) = v[i].transpose();
  return out;
}
std::vector<Eigen::Vector3d> FromRows(const RowsX3& m) {
  std::vector<Eigen::Vector3d> out(m.rows());
  for (Eigen::Index i = 0; i < m.rows(); ++i) out[i] = m.row(i).transpose();
  return out;
}

Trajectory FromArrays(const Eigen::Matrix<int64_t, Eigen::Dynamic, 1>& t_ns, const RowsX3& p, const RowsX4& q_wxyz) {
  if (p.rows() != t_ns.size() || q_wxyz.rows() != t_ns.size()) {
    throw std::invalid_argument("Trajectory.from_arrays: t_ns, positions and quaternions differ in length");
  }
  Trajectory t;
  t.states.resize(t_ns.size());
  for (Eigen::Index i = 0; i < t_ns.size(); ++i) {
    if (i > 0 && t_ns(i) <= t_ns(i - 1)) {
      throw std::invalid_argument("Trajectory.from_arrays: timestamps must increase (row " + std::to_string(i) + ")");
    }
    t.states[i].t_ns = t_ns(i);
    t.states[i].T_w_b = SE3(Eigen::Quaterniond(q_wxyz(i, 0), q_wxyz(i, 1), q_wxyz(i, 2), q_wxyz(i, 3)), p.row(i).transpose());
  }
  return t;
}

}  // namespace

void BindIoEval(py::module_& m) {
  py::enum_<TrajectoryFormat>(m, "TrajectoryFormat")
      .value("TUM", TrajectoryFormat::kTum)
      .value("ASL_POSE", TrajectoryFormat::kAslPose)
      .value("ASL_GROUND_TRUTH", TrajectoryFormat::kAslGroundTruth);
  py::class_<TrajectoryState>(m, "TrajectoryState")
      .def(py::init<>())
      .def(py::init([](int64_t t, const SE3& T) { return TrajectoryState{t, T, {}, {}, {}}; }), py::arg("t_ns"),
           py::arg("T_w_b"))
      .def_readwrite("t_ns", &TrajectoryState::t_ns)
      .def_readwrite("T_w_b", &TrajectoryState::T_w_b)
      .def_readwrite("v_w_b", &TrajectoryState::v_w_b, "[m/s] or None")
      .def_readwrite("gyro_bias", &TrajectoryState::gyro_bias_rad_s, "[rad/s] or None")
      .def_readwrite("accel_bias", &TrajectoryState::accel_bias_m_s2, "[m/s^2] or None");
  py::class_<Trajectory>(m, "Trajectory", "Timestamped body poses T_w_b (TUM or EuRoC ASL files).")
      .def(py::init<>())
      .def_readwrite("format", &Trajectory::format)
      .def_readwrite("states", &Trajectory::states)
      .def("__len__", [](const Trajectory& t) { return t.states.size(); })
      .def("has_velocity_and_biases", &Trajectory::HasVelocityAndBiases)
      .def_property_readonly("t_ns",
                             [](const Trajectory& t) {
                               Eigen::Matrix<int64_t, Eigen::Dynamic, 1> out(t.states.size());
                               for (size_t i = 0; i < t.states.size(); ++i) out(i) = t.states[i].t_ns;
                               return out;
                             }, "(N,) int64 [ns]")
      .def_property_readonly("positions",
                             [](const Trajectory& t) {
                               RowsX3 out(t.states.size(), 3);
                               for (size_t i = 0; i < t.states.size(); ++i) out.row(i) = t.states[i].T_w_b.translation().transpose();
                               return out;
                             }, "(N, 3) [m]")
      .def_property_readonly("quaternions",
                             [](const Trajectory& t) {
                               RowsX4 out(t.states.size(), 4);
                               for (size_t i = 0; i < t.states.size(); ++i) {
                                 const Eigen::Quaterniond& q = t.states[i].T_w_b.rotation().quaternion();
                                 out.row(i) << q.w(), q.x(), q.y(), q.z();
                               }
                               return out;
                             }, "(N, 4) [w, x, y, z]")
      .def_static("from_arrays", &FromArrays, py::arg("t_ns"), py::arg("positions"), py::arg("quaternions_wxyz"));
  m.def("read_trajectory", [](const std::string& path) { return ReadTrajectory(path); }, py::arg("path"),
        "TUM or EuRoC ASL (pose or 17-column ground truth), detected from the content. Errors name file:line.");
  m.def("write_tum_trajectory",
        [](const std::string& path, const Trajectory& t) { WriteTumTrajectory(path, t.states); }, py::arg("path"),
        py::arg("trajectory"));
  m.def("write_asl_pose_csv", [](const std::string& path, const Trajectory& t) { WriteAslPoseCsv(path, t.states); },
        py::arg("path"), py::arg("trajectory"));
  m.def("write_asl_ground_truth",
        [](const std::string& path, const Trajectory& t) { WriteAslGroundTruth(path, t.states); }, py::arg("path"),
        py::arg("trajectory"));
  m.def("read_imu_csv", [](const std::string& path) { return ReadImuCsv(path); }, py::arg("path"),
        "EuRoC ASL imu0/data.csv -> list of ImuSample. Errors name file:line.");
  m.def("write_imu_csv", &WriteImuCsv, py::arg("path"), py::arg("samples"));

  py::enum_<AlignMode>(m, "AlignMode")
      .value("NONE", AlignMode::kNone)
      .value("SE3", AlignMode::kSe3)
      .value("SIM3", AlignMode::kSim3)
      .value("POSYAW", AlignMode::kPosYaw);
  m.def("parse_align_mode", &ParseAlignMode, py::arg("name"), "'none', 'se3', 'sim3', 'posyaw'");
  py::class_<Alignment>(m, "Alignment", "p_gt ~= scale * R p_est + t")
      .def_readonly("T_gt_est", &Alignment::T_gt_est)
      .def_readonly("scale", &Alignment::scale)
      .def("apply", py::overload_cast<const Eigen::Vector3d&>(&Alignment::Apply, py::const_), py::arg("p_est"))
      .def("apply_pose", py::overload_cast<const SE3&>(&Alignment::Apply, py::const_), py::arg("T_est_b"));
  m.def("align_positions",
        [](const RowsX3& est, const RowsX3& gt, AlignMode mode, int n) { return AlignPositions(FromRows(est), FromRows(gt), mode, n); },
        py::arg("est"), py::arg("gt"), py::arg("mode") = AlignMode::kSe3, py::arg("num_points") = -1,
        "Umeyama alignment of (N, 3) estimate positions onto (N, 3) ground truth.");

  py::class_<EvaluationOptions>(m, "EvaluationOptions")
      .def(py::init<>())
      .def_readwrite("max_dt_ns", &EvaluationOptions::max_dt_ns, "association window [ns] (10 ms)")
      .def_readwrite("align", &EvaluationOptions::align)
      .def_readwrite("align_num_poses", &EvaluationOptions::align_num_poses, "-1: all")
      .def_readwrite("rpe_segment_lengths_m", &EvaluationOptions::rpe_segment_lengths_m)
      .def_readwrite("completion_max_gap_s", &EvaluationOptions::completion_max_gap_s);
  py::class_<ErrorStats>(m, "ErrorStats")
      .def_readonly("count", &ErrorStats::count)
      .def_readonly("rmse", &ErrorStats::rmse)
      .def_readonly("mean", &ErrorStats::mean)
      .def_readonly("median", &ErrorStats::median)
      .def_readonly("std", &ErrorStats::std)
      .def_readonly("min", &ErrorStats::min)
      .def_readonly("max", &ErrorStats::max);
  py::class_<RpeSegment>(m, "RpeSegment")
      .def_readonly("length_m", &RpeSegment::length_m)
      .def_readonly("translation_m", &RpeSegment::translation_m)
      .def_readonly("translation_pct", &RpeSegment::translation_pct)
      .def_readonly("rotation_deg", &RpeSegment::rotation_deg);
  py::class_<EvaluationResult>(m, "EvaluationResult")
      .def_readonly("num_gt", &EvaluationResult::num_gt)
      .def_readonly("num_est", &EvaluationResult::num_est)
      .def_readonly("num_pairs", &EvaluationResult::num_pairs)
      .def_readonly("align", &EvaluationResult::align)
      .def_readonly("alignment", &EvaluationResult::alignment)
      .def_readonly("ate_m", &EvaluationResult::ate_m)
      .def_readonly("ate_rot_deg", &EvaluationResult::ate_rot_deg)
      .def_readonly("rpe_frame_m", &EvaluationResult::rpe_frame_m)
      .def_readonly("rpe_frame_deg", &EvaluationResult::rpe_frame_deg)
      .def_readonly("rpe_segments", &EvaluationResult::rpe_segments)
      .def_readonly("sim3_scale", &EvaluationResult::sim3_scale)
      .def_readonly("scale_error_pct", &EvaluationResult::scale_error_pct)
      .def_readonly("completion", &EvaluationResult::completion)
      .def_readonly("gt_path_length_m", &EvaluationResult::gt_path_length_m)
      .def_readonly("t_s", &EvaluationResult::t_s)
      .def_property_readonly("p_gt", [](const EvaluationResult& r) { return ToRows(r.p_gt); })
      .def_property_readonly("p_est_aligned", [](const EvaluationResult& r) { return ToRows(r.p_est_aligned); })
      .def_readonly("ate_errors_m", &EvaluationResult::ate_errors_m);
  m.def("evaluate_trajectory", &EvaluateTrajectory, py::arg("gt"), py::arg("est"),
        py::arg("options") = EvaluationOptions(),
        "evo-compatible ATE / RPE after alignment (benchmarks/harness/evaluation.h).");
}

}  // namespace dvio::python
