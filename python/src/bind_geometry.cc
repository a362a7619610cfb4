// Keys and the Lie groups SO(3), SE(3), SE(2) (graph/key.h, so3.h, se3.h, se2.h). numpy
// in and out: vectors as 1-D arrays, matrices as 2-D arrays; quaternions as [w, x, y, z]
// (Hamilton; the ASL files' order, not Eigen's storage order).
#include <sstream>

#include <pybind11/operators.h>

#include "bindings.h"
#include "dvio/graph/key.h"
#include "dvio/graph/se2.h"
#include "dvio/graph/se3.h"
#include "dvio/graph/so3.h"

namespace dvio::python {
namespace {

Eigen::Vector4d Wxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }
Eigen::Quaterniond FromWxyz(const Eigen::Vector4d& q) { return {q(0), q(1), q(2), q(3)}; }

}  // namespace

void BindGeometry(py::module_& m) {
  py::class_<Key>(m, "Key", "A variable key: a letter and an index, printed like `x12` (GTSAM's Symbol).")
      .def(py::init<>())
      .def(py::init<char, uint64_t>(), py::arg("letter"), py::arg("index"))
      .def_property_readonly("letter", &Key::letter)
      .def_property_readonly("index", &Key::index)
      .def_property_readonly("id", &Key::id)
      .def("valid", &Key::valid)
      .def("__str__", &Key::ToString)
      .def("__repr__", [](const Key& k) { return "Key('" + k.ToString() + "')"; })
      .def("__hash__", [](const Key& k) { return std::hash<Key>{}(k); })
      .def(py::self == py::self)
      .def(py::self != py::self)
      .def(py::self < py::self)
      .def(py::pickle([](const Key& k) { return py::make_tuple(k.letter(), k.index()); },
                      [](py::tuple t) { return Key(t[0].cast<char>(), t[1].cast<uint64_t>()); }));
  m.def("X", &X, py::arg("i"), "Pose key x<i>.");
  m.def("V", &V, py::arg("i"), "Velocity key v<i>.");
  m.def("B", &B, py::arg("i"), "IMU bias key b<i>.");
  m.def("L", &L, py::arg("i"), "Landmark key l<i>.");

  py::class_<SO3>(m, "SO3",
                  "Rotation (unit Hamilton quaternion). Retraction R.retract(d) = R Exp(d) "
                  "(right perturbation); tangent: rotation vector [rad].")
      .def(py::init<>())
      .def_static("from_quaternion", [](const Eigen::Vector4d& wxyz) { return SO3(FromWxyz(wxyz)); },
                  py::arg("wxyz"), "From a quaternion [w, x, y, z] (normalized).")
      .def_static("from_matrix", &SO3::FromMatrix, py::arg("R"), "Projects a 3x3 matrix onto SO(3).")
      .def_static("exp", &SO3::Exp, py::arg("phi"))
      .def("log", &SO3::Log)
      .def_static("hat", &SO3::Hat, py::arg("v"))
      .def_static("vee", &SO3::Vee, py::arg("M"))
      .def_static("right_jacobian", &SO3::RightJacobian, py::arg("phi"))
      .def_static("right_jacobian_inverse", &SO3::RightJacobianInverse, py::arg("phi"))
      .def_static("left_jacobian", &SO3::LeftJacobian, py::arg("phi"))
      .def_static("left_jacobian_inverse", &SO3::LeftJacobianInverse, py::arg("phi"))
      .def("adj", &SO3::Adj)
      .def("matrix", &SO3::matrix)
      .def("quaternion", [](const SO3& R) { return Wxyz(R.quaternion()); }, "[w, x, y, z]")
      .def("inverse", &SO3::inverse)
      .def("compose", [](const SO3& a, const SO3& b) { return a * b; }, py::arg("other"))
      .def("act", [](const SO3& R, const Eigen::Vector3d& p) { return Eigen::Vector3d(R * p); }, py::arg("p"))
      .def("retract", &SO3::Retract, py::arg("delta"))
      .def("local", &SO3::Local, py::arg("other"))
      .def("__mul__", [](const SO3& a, const SO3& b) { return a * b; })
      .def("__mul__", [](const SO3& R, const Eigen::Vector3d& p) { return Eigen::Vector3d(R * p); })
      .def("__repr__", [](const SO3& R) {
        std::ostringstream s;
        s << "SO3(log=[" << R.Log().transpose() << "])";
        return s.str();
      })
      .def(py::pickle([](const SO3& R) { return Wxyz(R.quaternion()); },
                      [](const Eigen::Vector4d& q) { return SO3(FromWxyz(q)); }));

  py::class_<SE3>(m, "SE3",
                  "Rigid transform T_a_b = (R_a_b, p_a_b). Two tangents, both [rotation, translation]: "
                  "exp/log is the group exponential (twist); retract/local is the optimizer's "
                  "retraction R <- R Exp(dtheta), p <- p + R dp.")
      .def(py::init<>())
      .def(py::init<const SO3&, const Eigen::Vector3d&>(), py::arg("rotation"), py::arg("translation"))
      .def(py::init([](const Eigen::Matrix3d& R, const Eigen::Vector3d& t) { return SE3(SO3::FromMatrix(R), t); }),
           py::arg("rotation"), py::arg("translation"), "From a 3x3 rotation matrix and a translation.")
      .def_static("from_matrix", &SE3::FromMatrix, py::arg("T"), "From a 4x4 homogeneous matrix.")
      .def_static("from_quaternion",
                  [](const Eigen::Vector4d& wxyz, const Eigen::Vector3d& t) { return SE3(FromWxyz(wxyz), t); },
                  py::arg("wxyz"), py::arg("translation"))
      .def("rotation", &SE3::rotation)
      .def("translation", [](const SE3& T) { return Eigen::Vector3d(T.translation()); })
      .def("matrix", &SE3::matrix)
      .def("inverse", &SE3::inverse)
      .def("compose", [](const SE3& a, const SE3& b) { return a * b; }, py::arg("other"))
      .def("act", [](const SE3& T, const Eigen::Vector3d& p) { return Eigen::Vector3d(T * p); }, py::arg("p"))
      .def("act_points",
           [](const SE3& T, const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& p) {
             Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> out(p.rows(), 3);
             const Eigen::Matrix3d R = T.rotation().matrix();
             for (Eigen::Index i = 0; i < p.rows(); ++i) out.row(i) = (R * p.row(i).transpose() + T.translation()).transpose();
             return out;
           },
           py::arg("points"), "Transforms an (N, 3) array of points.")
      .def_static("exp", &SE3::Exp, py::arg("xi"))
      .def("log", &SE3::Log)
      .def("adj", &SE3::Adj)
      .def_static("left_jacobian", &SE3::LeftJacobian, py::arg("xi"))
      .def_static("right_jacobian", &SE3::RightJacobian, py::arg("xi"))
      .def("retract", &SE3::Retract, py::arg("delta"))
      .def("local", &SE3::Local, py::arg("other"))
      .def("__mul__", [](const SE3& a, const SE3& b) { return a * b; })
      .def("__mul__", [](const SE3& T, const Eigen::Vector3d& p) { return Eigen::Vector3d(T * p); })
      .def("__repr__", [](const SE3& T) {
        std::ostringstream s;
        const Eigen::Vector4d q = Wxyz(T.rotation().quaternion());
        s << "SE3(q_wxyz=[" << q.transpose() << "], t=[" << T.translation().transpose() << "])";
        return s.str();
      })
      .def(py::pickle([](const SE3& T) { return T.matrix(); },
                      [](const Eigen::Matrix4d& M) { return SE3::FromMatrix(M); }));

  py::class_<SE2>(m, "SE2", "Planar transform (theta, x, y); tangent [theta, x, y].")
      .def(py::init<>())
      .def(py::init<double, const Eigen::Vector2d&>(), py::arg("theta"), py::arg("translation"))
      .def(py::init([](double x, double y, double theta) { return SE2(theta, Eigen::Vector2d(x, y)); }),
           py::arg("x"), py::arg("y"), py::arg("theta"))
      .def("theta", &SE2::theta)
      .def("translation", [](const SE2& T) { return Eigen::Vector2d(T.translation()); })
      .def("rotation_matrix", &SE2::rotation_matrix)
      .def("matrix", &SE2::matrix)
      .def("inverse", &SE2::inverse)
      .def("compose", [](const SE2& a, const SE2& b) { return a * b; }, py::arg("other"))
      .def("act", [](const SE2& T, const Eigen::Vector2d& p) { return Eigen::Vector2d(T * p); }, py::arg("p"))
      .def_static("exp", &SE2::Exp, py::arg("xi"))
      .def("log", &SE2::Log)
      .def("adj", &SE2::Adj)
      .def("retract", &SE2::Retract, py::arg("delta"))
      .def("local", &SE2::Local, py::arg("other"))
      .def("__mul__", [](const SE2& a, const SE2& b) { return a * b; })
      .def("__mul__", [](const SE2& T, const Eigen::Vector2d& p) { return Eigen::Vector2d(T * p); })
      .def("__repr__", [](const SE2& T) {
        std::ostringstream s;
        s << "SE2(x=" << T.translation().x() << ", y=" << T.translation().y() << ", theta=" << T.theta() << ")";
        return s.str();
      });
}

}  // namespace dvio::python
