// The built-in factors (factors/): PriorFactor and BetweenFactor per variable type,
// ImuFactor, BiasRandomWalkFactor, RelativePoseFactor; IMU samples, ImuParams and
// ImuPreintegration with its covariance and bias Jacobians.
#include <sstream>

#include "bindings.h"
#include "dvio/factors/between_factor.h"
#include "dvio/factors/imu_factor.h"
#include "dvio/factors/imu_params.h"
#include "dvio/factors/imu_preintegration.h"
#include "dvio/factors/prior_factor.h"
#include "dvio/factors/relative_pose_factor.h"
#include "dvio/io/imu_params_io.h"

namespace dvio::python {
namespace {

using Kernel = std::shared_ptr<RobustKernel>;

template <typename T>
void BindPriorBetween(py::module_& m, const std::string& suffix) {
  using Prior = PriorFactor<T>;
  using Between = BetweenFactor<T>;
  using Value = typename VariableTraits<T>::Value;
  py::class_<Prior, Factor, std::shared_ptr<Prior>>(m, ("PriorFactor" + suffix).c_str(),
                                                    "r = prior.local(x) (vectors, biases: x - prior)")
      .def(py::init([](Key key, const Value& prior, const NoiseModel& noise, Kernel kernel) {
             return std::make_shared<Prior>(key, prior, noise, std::move(kernel));
           }),
           py::arg("key"), py::arg("prior"), py::arg("noise_model"), py::arg("kernel") = nullptr)
      .def("prior", &Prior::prior);
  py::class_<Between, Factor, std::shared_ptr<Between>>(
      m, ("BetweenFactor" + suffix).c_str(), "r = measured.local(x_i^-1 x_j) (vectors, biases: x_j - x_i - measured)")
      .def(py::init([](Key i, Key j, const Value& measured, const NoiseModel& noise, Kernel kernel) {
             return std::make_shared<Between>(i, j, measured, noise, std::move(kernel));
           }),
           py::arg("key_i"), py::arg("key_j"), py::arg("measured"), py::arg("noise_model"), py::arg("kernel") = nullptr)
      .def("measured", &Between::measured);
}

// (N,) int64 timestamps [ns], (N, 3) gyro [rad/s], (N, 3) accel [m/s^2] -> samples.
std::vector<ImuSample> SamplesFromArrays(const Eigen::Matrix<int64_t, Eigen::Dynamic, 1>& t_ns,
                                         const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& gyro,
                                         const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& accel) {
  if (gyro.rows() != t_ns.size() || accel.rows() != t_ns.size()) {
    throw std::invalid_argument("imu samples: t_ns, gyro and accel must have the same number of rows");
  }
  std::vector<ImuSample> out(t_ns.size());
  for (Eigen::Index i = 0; i < t_ns.size(); ++i) {
    out[i].t_ns = t_ns(i);
    out[i].gyro_rad_s = gyro.row(i).transpose();
    out[i].accel_m_s2 = accel.row(i).transpose();
  }
  return out;
}

}  // namespace

namespace {

// The field of type Field named `name` (ImuParams::VisitFields).
template <typename Field>
struct ImuParamsFieldFinder {
  const std::string& name;
  Field* found = nullptr;
  template <typename T, typename... Rules>
  void operator()(const char* key, T& field, const char*, const char*, const Rules&...) {
    if constexpr (std::is_same_v<T, Field>) {
      if (name == key) found = &field;
    }
  }
};

// One Python property per scalar field of the list, documented with its unit.
struct ImuParamsPropertyBinder {
  py::class_<ImuParams>* cls;
  template <typename Field, typename... Rules>
  void operator()(const char* key, Field&, const char* unit, const char*, const Rules&...) {
    if constexpr (std::is_arithmetic_v<Field>) {
      const std::string name = key;
      auto access = [name](ImuParams& p) -> Field& {
        ImuParamsFieldFinder<Field> finder{name};
        p.VisitFields(finder);
        return *finder.found;
      };
      cls->def_property(
          key, [access](const ImuParams& p) { return access(const_cast<ImuParams&>(p)); },
          [access](ImuParams& p, Field v) { access(p) = v; }, unit);
    }
  }
};

}  // namespace

void BindFactors(py::module_& m) {
  BindPriorBetween<SE3>(m, "SE3");
  BindPriorBetween<SE2>(m, "SE2");
  BindPriorBetween<Eigen::Vector3d>(m, "Vector3");
  BindPriorBetween<ImuBias>(m, "ImuBias");

  py::class_<ImuSample>(m, "ImuSample")
      .def(py::init<>())
      .def(py::init([](int64_t t_ns, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
             return ImuSample{t_ns, gyro, accel};
           }),
           py::arg("t_ns"), py::arg("gyro"), py::arg("accel"))
      .def_readwrite("t_ns", &ImuSample::t_ns)
      .def_readwrite("gyro", &ImuSample::gyro_rad_s, "[rad/s]")
      .def_readwrite("accel", &ImuSample::accel_m_s2, "[m/s^2]");
  m.def("imu_samples_from_arrays", &SamplesFromArrays, py::arg("t_ns"), py::arg("gyro"), py::arg("accel"));

  py::enum_<ImuIntegrationScheme>(m, "ImuIntegrationScheme")
      .value("EULER", ImuIntegrationScheme::kEuler)
      .value("MIDPOINT", ImuIntegrationScheme::kMidpoint);
  py::class_<ImuParams> params(m, "ImuParams", "IMU noise model and preintegration settings (factors/imu_params.h).");
  params.def(py::init<>())
      .def_readwrite("gravity_w", &ImuParams::gravity_w, "gravity in the world frame [m/s^2]")
      .def_readwrite("scheme", &ImuParams::scheme)
      .def("validate", &ImuParams::Validate)
      .def("gyro_sigma", &ImuParams::GyroSigma, py::arg("dt"))
      .def("accel_sigma", &ImuParams::AccelSigma, py::arg("dt"))
      .def_static("from_euroc_sensor_yaml", &LoadImuParamsFromEurocSensorYaml, py::arg("path"))
      .def_static("from_kalibr_yaml", &LoadImuParamsFromKalibrYaml, py::arg("path"), py::arg("imu_name") = "imu0")
      .def_static("from_options_yaml", &LoadImuParams, py::arg("path"))
      .def("to_yaml", &ImuParamsToYaml);
  // Every scalar field, by the same list the YAML loader uses (ImuParams::VisitFields;
  // gravity_w and scheme are bound above).
  ImuParams probe;
  ImuParamsPropertyBinder binder{&params};
  probe.VisitFields(binder);

  py::class_<NavState>(m, "NavState", "Body state in the world: rotation, position, velocity.")
      .def(py::init<>())
      .def(py::init([](const SO3& R, const Eigen::Vector3d& p, const Eigen::Vector3d& v) { return NavState{R, p, v}; }),
           py::arg("R_w_b"), py::arg("p_w_b"), py::arg("v_w_b"))
      .def_readwrite("R_w_b", &NavState::R_w_b)
      .def_readwrite("p_w_b", &NavState::p_w_b)
      .def_readwrite("v_w_b", &NavState::v_w_b);

  py::class_<ImuPreintegration>(m, "ImuPreintegration",
                                "On-manifold preintegration (Forster et al., T-RO 2017) with its 9x9 "
                                "covariance of [dtheta, dv, dp].")
      .def(py::init<const ImuParams&, const ImuBias&>(), py::arg("params"), py::arg("bias_lin"))
      .def_static("integrate", &ImuPreintegration::Integrate, py::arg("params"), py::arg("bias_lin"), py::arg("samples"),
                  py::arg("t_i_ns"), py::arg("t_j_ns"), py::arg("source") = "IMU stream",
                  "Preintegrates the samples covering [t_i, t_j] (a list of ImuSample).")
      .def_static("integrate_arrays",
                  [](const ImuParams& p, const ImuBias& b, const Eigen::Matrix<int64_t, Eigen::Dynamic, 1>& t,
                     const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& gyro,
                     const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& accel, int64_t t_i, int64_t t_j) {
                    return ImuPreintegration::Integrate(p, b, SamplesFromArrays(t, gyro, accel), t_i, t_j, "numpy arrays");
                  },
                  py::arg("params"), py::arg("bias_lin"), py::arg("t_ns"), py::arg("gyro"), py::arg("accel"),
                  py::arg("t_i_ns"), py::arg("t_j_ns"), "As integrate, from (N,) t_ns and (N,3) gyro/accel arrays.")
      .def("add_measurement", &ImuPreintegration::AddMeasurement, py::arg("sample"))
      .def("reintegrate", &ImuPreintegration::Reintegrate, py::arg("bias_lin"))
      .def("maybe_reintegrate", &ImuPreintegration::MaybeReintegrate, py::arg("bias"))
      .def_property_readonly("dt", &ImuPreintegration::dt, "[s]")
      .def_property_readonly("t_i_ns", &ImuPreintegration::t_i_ns)
      .def_property_readonly("t_j_ns", &ImuPreintegration::t_j_ns)
      .def_property_readonly("num_steps", &ImuPreintegration::num_steps)
      .def("delta_R", &ImuPreintegration::delta_R)
      .def("delta_v", [](const ImuPreintegration& p) { return Eigen::Vector3d(p.delta_v()); })
      .def("delta_p", [](const ImuPreintegration& p) { return Eigen::Vector3d(p.delta_p()); })
      .def("covariance", &ImuPreintegration::covariance, "9x9, order [dtheta, dv, dp]")
      .def("bias_lin", &ImuPreintegration::bias_lin)
      .def("params", &ImuPreintegration::params)
      .def("d_R_d_bg", &ImuPreintegration::d_R_d_bg)
      .def("d_v_d_bg", [](const ImuPreintegration& p) { return Eigen::Matrix3d(p.d_v_d_bg()); })
      .def("d_v_d_ba", [](const ImuPreintegration& p) { return Eigen::Matrix3d(p.d_v_d_ba()); })
      .def("d_p_d_bg", [](const ImuPreintegration& p) { return Eigen::Matrix3d(p.d_p_d_bg()); })
      .def("d_p_d_ba", [](const ImuPreintegration& p) { return Eigen::Matrix3d(p.d_p_d_ba()); })
      .def("corrected_delta_R", &ImuPreintegration::CorrectedDeltaR, py::arg("bias"))
      .def("corrected_delta_v", &ImuPreintegration::CorrectedDeltaV, py::arg("bias"))
      .def("corrected_delta_p", &ImuPreintegration::CorrectedDeltaP, py::arg("bias"))
      .def("predict", &ImuPreintegration::Predict, py::arg("state_i"), py::arg("bias"));

  py::class_<ImuFactor, Factor, std::shared_ptr<ImuFactor>>(
      m, "ImuFactor", "(pose_i, vel_i, pose_j, vel_j, bias_i), residual [r_R, r_v, r_p] (Forster eq. 45)")
      .def(py::init([](Key pi, Key vi, Key pj, Key vj, Key bi, const ImuPreintegration& pim, Kernel kernel) {
             return std::make_shared<ImuFactor>(pi, vi, pj, vj, bi, pim, std::move(kernel));
           }),
           py::arg("pose_i"), py::arg("vel_i"), py::arg("pose_j"), py::arg("vel_j"), py::arg("bias_i"),
           py::arg("preintegration"), py::arg("kernel") = nullptr)
      .def("preintegration", &ImuFactor::preintegration);
  py::class_<BiasRandomWalkFactor, Factor, std::shared_ptr<BiasRandomWalkFactor>>(m, "BiasRandomWalkFactor",
                                                                                  "r = b_j - b_i [gyro, accel]")
      .def(py::init([](Key bi, Key bj, double dt, const ImuParams& p, Kernel kernel) {
             return std::make_shared<BiasRandomWalkFactor>(bi, bj, dt, p, std::move(kernel));
           }),
           py::arg("bias_i"), py::arg("bias_j"), py::arg("dt_s"), py::arg("params"), py::arg("kernel") = nullptr);

  py::class_<RelativePoseOptions>(m, "RelativePoseOptions")
      .def(py::init<>())
      .def_readwrite("information_scale", &RelativePoseOptions::information_scale)
      .def_readwrite("min_eigenvalue", &RelativePoseOptions::min_eigenvalue);
  py::class_<RelativePoseFactor, Factor, std::shared_ptr<RelativePoseFactor>>(
      m, "RelativePoseFactor", "Dense-tracking measurement T_hat_ref_cur between two body poses through T_b_c.")
      .def(py::init([](Key ref, Key cur, const SE3& T_hat_ref_cur, const Matrix6d& info, const SE3& T_b_c, Kernel k) {
             return std::make_shared<RelativePoseFactor>(ref, cur, T_hat_ref_cur, info, T_b_c, std::move(k));
           }),
           py::arg("key_ref"), py::arg("key_cur"), py::arg("T_hat_ref_cur"), py::arg("information"), py::arg("T_b_c"),
           py::arg("kernel") = nullptr)
      .def_static("from_tracker",
                  [](Key ref, Key cur, const SE3& T, const Matrix6d& H, const SE3& T_b_c, const RelativePoseOptions& o,
                     Kernel k) { return RelativePoseFactor::FromTracker(ref, cur, T, H, T_b_c, o, std::move(k)); },
                  py::arg("key_ref"), py::arg("key_cur"), py::arg("T_hat_ref_cur"), py::arg("H_tracker"),
                  py::arg("T_b_c"), py::arg("options") = RelativePoseOptions(), py::arg("kernel") = nullptr)
      .def("measured", &RelativePoseFactor::measured)
      .def("T_b_c", &RelativePoseFactor::T_b_c);
}

}  // namespace dvio::python
