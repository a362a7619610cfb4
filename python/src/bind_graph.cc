// Values, noise models, robust kernels, the Factor base, FactorGraph, the Jacobian checker
// and CustomFactor: a factor whose residual and Jacobians come from a Python callable (as
// GTSAM's CustomFactor), checked by the same checker and solved by the same optimizer.
#include <chrono>
#include <sstream>

#include "bindings.h"
#include "dvio/graph/factor.h"
#include "dvio/graph/factor_graph.h"
#include "dvio/graph/first_estimate_factor.h"
#include "dvio/graph/jacobian_checker.h"
#include "dvio/graph/noise_model.h"
#include "dvio/graph/robust_kernel.h"
#include "dvio/graph/values.h"

namespace dvio::python {
namespace {

// A factor defined in Python. `function(factor, values, jacobians)` returns the unwhitened
// residual (length residual_dim); when `jacobians` is not None it is a list with one entry
// per key, and the function puts there each d r / d delta_i as a residual_dim x dims[i]
// array (tangent coordinates of the optimizer's retraction, graph/conventions.h). Noise
// model, robust kernel and first-estimate Jacobians are the base's, as for C++ factors.
// The callable runs with the GIL held (acquired here, so the optimizer may run without it).
class PythonFactor final : public Factor {
 public:
  PythonFactor(std::vector<Key> keys, NoiseModel noise, py::function function, std::vector<int> dims,
               std::shared_ptr<const RobustKernel> kernel, std::string name)
      : Factor(std::move(keys), std::move(noise), std::move(kernel)),
        function_(std::move(function)), dims_(std::move(dims)), name_(std::move(name)) {
    if (dims_.size() != this->keys().size()) {
      throw std::invalid_argument("CustomFactor: " + std::to_string(this->keys().size()) + " keys but " +
                                  std::to_string(dims_.size()) + " dims");
    }
    for (int d : dims_) {
      if (d <= 0) throw std::invalid_argument("CustomFactor: dims must be positive");
    }
  }
  ~PythonFactor() override {
    py::gil_scoped_acquire gil;
    function_ = py::function();
  }

  int variable_dim(size_t i) const override { return dims_.at(i); }
  std::string Name() const override { return name_; }
  const py::function& function() const { return function_; }

  void EvaluateUnwhitened(const Values& values, double* residual, double* const* jacobians) const override {
    py::gil_scoped_acquire gil;
    const size_t n = keys().size();
    const int rows = residual_dim();
    py::object jac_list = py::none();
    if (jacobians != nullptr) {
      py::list list(n);
      for (size_t i = 0; i < n; ++i) list[i] = py::none();
      jac_list = list;
    }
    // The values by reference (no copy per evaluation); `self` is the Python object.
    py::object self = py::cast(this, py::return_value_policy::reference);
    py::object r = function_(self, py::cast(&values, py::return_value_policy::reference), jac_list);
    const Eigen::VectorXd res = r.cast<Eigen::VectorXd>();
    if (res.size() != rows) {
      throw std::runtime_error(name_ + ": the function returned a residual of size " + std::to_string(res.size()) +
                               ", the noise model has dim " + std::to_string(rows));
    }
    Eigen::Map<Eigen::VectorXd>(residual, rows) = res;
    if (jacobians == nullptr) return;
    const py::list list = jac_list.cast<py::list>();
    for (size_t i = 0; i < n; ++i) {
      if (jacobians[i] == nullptr) continue;
      if (list[i].is_none()) {
        throw std::runtime_error(name_ + ": the function did not fill jacobians[" + std::to_string(i) + "] (key " +
                                 keys()[i].ToString() + ")");
      }
      const Eigen::MatrixXd J = list[i].cast<Eigen::MatrixXd>();
      if (J.rows() != rows || J.cols() != dims_[i]) {
        throw std::runtime_error(name_ + ": jacobians[" + std::to_string(i) + "] is " + std::to_string(J.rows()) + "x" +
                                 std::to_string(J.cols()) + ", expected " + std::to_string(rows) + "x" +
                                 std::to_string(dims_[i]));
      }
      Eigen::Map<Eigen::MatrixXd>(jacobians[i], rows, dims_[i]) = J;
    }
  }

 private:
  py::function function_;
  std::vector<int> dims_;
  std::string name_;
};

// All unwhitened Jacobian blocks of a factor at `values`.
std::pair<Eigen::VectorXd, std::vector<Eigen::MatrixXd>> EvaluateWithJacobians(const Factor& f, const Values& v) {
  const int rows = f.residual_dim();
  Eigen::VectorXd r(rows);
  std::vector<Eigen::MatrixXd> blocks(f.size());
  std::vector<double*> ptrs(f.size());
  for (size_t i = 0; i < f.size(); ++i) {
    blocks[i].resize(rows, f.variable_dim(i));
    ptrs[i] = blocks[i].data();
  }
  f.EvaluateUnwhitened(v, r.data(), ptrs.data());
  return {r, blocks};
}

// Seconds per EvaluateUnwhitened call (residual and all Jacobians), timed in C++ over
// `repeats` calls: what one evaluation costs inside the optimizer, for C++ and Python
// factors alike (the benchmark python/benchmarks/custom_factor_bench.py).
double TimeEvaluation(const Factor& f, const Values& v, int repeats) {
  const int rows = f.residual_dim();
  Eigen::VectorXd r(rows);
  std::vector<Eigen::MatrixXd> blocks(f.size());
  std::vector<double*> ptrs(f.size());
  for (size_t i = 0; i < f.size(); ++i) {
    blocks[i].resize(rows, f.variable_dim(i));
    ptrs[i] = blocks[i].data();
  }
  py::gil_scoped_release release;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < repeats; ++k) f.EvaluateUnwhitened(v, r.data(), ptrs.data());
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double>(t1 - t0).count() / std::max(1, repeats);
}

}  // namespace

void BindGraph(py::module_& m) {
  py::class_<ImuBias>(m, "ImuBias", "IMU biases: gyro [rad/s] and accel [m/s^2]; tangent order [gyro, accel].")
      .def(py::init<>())
      .def(py::init<const Eigen::Vector3d&, const Eigen::Vector3d&>(), py::arg("gyro"), py::arg("accel"))
      .def_readwrite("gyro", &ImuBias::gyro)
      .def_readwrite("accel", &ImuBias::accel)
      .def("vector", &ImuBias::vector)
      .def_static("from_vector", &ImuBias::FromVector, py::arg("v"))
      .def("retract", &ImuBias::Retract, py::arg("delta"))
      .def("local", &ImuBias::Local, py::arg("other"))
      .def("__repr__", [](const ImuBias& b) {
        std::ostringstream s;
        s << "ImuBias(gyro=[" << b.gyro.transpose() << "], accel=[" << b.accel.transpose() << "])";
        return s.str();
      });

  py::class_<Values>(m, "Values",
                     "The estimate of every variable by key (key order). A value is an SE3, SE2, "
                     "ImuBias, a 3-vector or any other vector (numpy).")
      .def(py::init<>())
      .def(py::init<const Values&>(), "A copy.")
      .def("insert", [](Values& v, Key k, Variable x) { v.Insert(k, std::move(x)); }, py::arg("key"), py::arg("value"),
           "Raises ValueError if the key is present.")
      .def("update", [](Values& v, Key k, Variable x) { v.Update(k, std::move(x)); }, py::arg("key"), py::arg("value"),
           "Overwrites an existing key of the same type.")
      .def("insert_or_assign", [](Values& v, Key k, Variable x) { v.InsertOrAssign(k, std::move(x)); }, py::arg("key"),
           py::arg("value"))
      .def("erase", &Values::Erase, py::arg("key"))
      .def("at", &Values::variable, py::arg("key"), "The value (KeyError-like IndexError if absent).")
      .def("__getitem__", &Values::variable)
      .def("__setitem__", [](Values& v, Key k, Variable x) { v.InsertOrAssign(k, std::move(x)); })
      .def("__contains__", &Values::contains)
      .def("__len__", &Values::size)
      .def("contains", &Values::contains, py::arg("key"))
      .def("dim", &Values::Dim, py::arg("key"), "Tangent dimension of the value at key.")
      .def("keys", &Values::keys)
      .def("retract", [](const Values& v, Key key, const Eigen::VectorXd& delta) {
             if (delta.size() != v.Dim(key)) throw std::invalid_argument("retract: delta has the wrong size for " + key.ToString());
             Values out = v;
             out.RetractInPlace(key, delta.data());
             return out;
           },
           py::arg("key"), py::arg("delta"), "A copy with value(key) retracted by delta.")
      .def("__repr__", [](const Values& v) { return "Values(" + std::to_string(v.size()) + " variables)"; });

  py::class_<NoiseModel>(m, "NoiseModel", "Gaussian noise as square-root information S (S^T S = Sigma^-1).")
      .def_static("isotropic", &NoiseModel::Isotropic, py::arg("dim"), py::arg("sigma"))
      .def_static("diagonal", &NoiseModel::Diagonal, py::arg("sigmas"))
      .def_static("from_covariance", &NoiseModel::FromCovariance, py::arg("covariance"))
      .def_static("from_information", &NoiseModel::FromInformation, py::arg("information"))
      .def_static("from_sqrt_information", &NoiseModel::FromSqrtInformation, py::arg("sqrt_information"))
      .def_static("unit", &NoiseModel::Unit, py::arg("dim"))
      .def_property_readonly("dim", &NoiseModel::dim)
      .def("sqrt_information", &NoiseModel::sqrt_information)
      .def("information", &NoiseModel::information)
      .def("covariance", &NoiseModel::covariance)
      .def("whiten", [](const NoiseModel& n, Eigen::VectorXd r) {
             if (r.size() != n.dim()) throw std::invalid_argument("whiten: residual size differs from the model's dim");
             n.WhitenInPlace(r.data());
             return r;
           }, py::arg("residual"))
      .def("__repr__", &NoiseModel::ToString);

  py::class_<RobustValue>(m, "RobustValue")
      .def_readonly("rho", &RobustValue::rho)
      .def_readonly("drho", &RobustValue::drho)
      .def_readonly("d2rho", &RobustValue::d2rho);
  py::class_<RobustKernel, std::shared_ptr<RobustKernel>>(
      m, "RobustKernel", "rho(s) of the squared whitened norm s; threshold in whitened units (sigmas).")
      .def("evaluate", &RobustKernel::Evaluate, py::arg("s"), "rho(s), rho'(s), rho''(s)")
      .def_property_readonly("threshold", &RobustKernel::threshold)
      .def("name", &RobustKernel::Name);
  py::class_<HuberKernel, RobustKernel, std::shared_ptr<HuberKernel>>(m, "HuberKernel").def(py::init<double>(), py::arg("threshold"));
  py::class_<CauchyKernel, RobustKernel, std::shared_ptr<CauchyKernel>>(m, "CauchyKernel").def(py::init<double>(), py::arg("threshold"));
  py::class_<TukeyKernel, RobustKernel, std::shared_ptr<TukeyKernel>>(m, "TukeyKernel").def(py::init<double>(), py::arg("threshold"));
  m.def("make_robust_kernel",
        [](const std::string& name, double k) { return std::const_pointer_cast<RobustKernel>(MakeRobustKernel(name, k)); },
        py::arg("name"), py::arg("threshold"), "'none' (None), 'huber', 'cauchy' or 'tukey'.");

  py::class_<Factor, std::shared_ptr<Factor>>(m, "Factor", "Base of every factor.")
      .def("keys", &Factor::keys)
      .def_property_readonly("residual_dim", &Factor::residual_dim)
      .def("variable_dim", &Factor::variable_dim, py::arg("i"))
      .def("name", &Factor::Name)
      .def("noise_model", &Factor::noise_model)
      .def("robust_kernel",
           [](const Factor& f) -> py::object {
             if (f.robust_kernel() == nullptr) return py::none();
             return py::str(f.robust_kernel()->Name());
           }, "The kernel's name, or None.")
      .def("error", &Factor::Error, py::arg("values"), "0.5 rho(|S r|^2)")
      .def("unwhitened_residual", &Factor::UnwhitenedResidual, py::arg("values"))
      .def("whitened_residual", &Factor::WhitenedResidual, py::arg("values"))
      .def("evaluate", &EvaluateWithJacobians, py::arg("values"),
           "(unwhitened residual, [d r / d delta_i for each key])")
      .def_property_readonly("has_fixed_linearization_point", &Factor::has_fixed_linearization_point)
      .def("__repr__", [](const Factor& f) {
        std::string s = f.Name() + "(";
        for (size_t i = 0; i < f.size(); ++i) s += (i ? ", " : "") + f.keys()[i].ToString();
        return s + ")";
      });
  m.def("with_first_estimates",
        [](const std::shared_ptr<Factor>& factor, const Values& first_estimates) {
          return std::const_pointer_cast<Factor>(WithFirstEstimates(factor, first_estimates));
        },
        py::arg("factor"), py::arg("first_estimates"),
        "First-estimate Jacobians: a new factor whose Jacobians are evaluated at the first\n"
        "estimates of its keys (the current values for keys without one), its residual at the\n"
        "current values; `factor` itself is unchanged. Returns `factor` if none of its keys has\n"
        "a first estimate.");
  m.def("time_factor_evaluation", &TimeEvaluation, py::arg("factor"), py::arg("values"), py::arg("repeats"),
        "Seconds per evaluation (residual + all Jacobians), timed in C++ over `repeats` calls.");

  py::class_<PythonFactor, Factor, std::shared_ptr<PythonFactor>>(
      m, "CustomFactor",
      "A factor defined in Python (GTSAM's CustomFactor):\n"
      "  CustomFactor(noise_model, keys, function, dims, kernel=None, name='CustomFactor')\n"
      "function(factor, values, jacobians) returns the unwhitened residual; if `jacobians` is not\n"
      "None it is a list with one slot per key to fill with d r / d delta_i, a\n"
      "residual_dim x dims[i] array in the tangent coordinates of the optimizer's retraction.\n"
      "dims[i] is the tangent dimension of keys[i] (SE3 6, SE2 3, vector n, ImuBias 6).")
      .def(py::init([](const NoiseModel& noise, std::vector<Key> keys, py::function function, std::vector<int> dims,
                       std::shared_ptr<RobustKernel> kernel, std::string name) {
             return std::make_shared<PythonFactor>(std::move(keys), noise, std::move(function), std::move(dims),
                                                   std::move(kernel), std::move(name));
           }),
           py::arg("noise_model"), py::arg("keys"), py::arg("function"), py::arg("dims"), py::arg("kernel") = nullptr,
           py::arg("name") = "CustomFactor")
      .def_property_readonly("function", &PythonFactor::function);

  py::class_<FactorGraph>(m, "FactorGraph", "An ordered list of shared factors.")
      .def(py::init<>())
      .def("add", [](FactorGraph& g, std::shared_ptr<Factor> f) { g.Add(std::move(f)); }, py::arg("factor"))
      .def("__len__", &FactorGraph::size)
      .def("size", &FactorGraph::size)
      .def("__getitem__", [](const FactorGraph& g, size_t i) {
        if (i >= g.size()) throw py::index_error("factor index out of range");
        return std::const_pointer_cast<Factor>(g[i]);
      })
      .def("error", &FactorGraph::Error, py::arg("values"), "Sum of factor costs 0.5 rho(|S r|^2).")
      .def("keys", &FactorGraph::Keys)
      .def("check_values_cover", &FactorGraph::CheckValuesCover, py::arg("values"));

  py::class_<JacobianCheckOptions>(m, "JacobianCheckOptions")
      .def(py::init<>())
      .def_readwrite("step", &JacobianCheckOptions::step, "central-difference step in tangent units (1e-6)")
      .def_readwrite("abs_tol", &JacobianCheckOptions::abs_tol, "1e-6")
      .def_readwrite("rel_tol", &JacobianCheckOptions::rel_tol, "1e-5");
  py::class_<JacobianBlockReport>(m, "JacobianBlockReport")
      .def_readonly("key", &JacobianBlockReport::key)
      .def_readonly("index", &JacobianBlockReport::index)
      .def_readonly("max_abs_error", &JacobianBlockReport::max_abs_error)
      .def_readonly("max_rel_error", &JacobianBlockReport::max_rel_error)
      .def_readonly("ok", &JacobianBlockReport::ok)
      .def_readonly("analytic", &JacobianBlockReport::analytic)
      .def_readonly("numeric", &JacobianBlockReport::numeric);
  py::class_<JacobianCheckReport>(m, "JacobianCheckReport")
      .def_readonly("ok", &JacobianCheckReport::ok)
      .def_readonly("factor_name", &JacobianCheckReport::factor_name)
      .def_readonly("residual", &JacobianCheckReport::residual)
      .def_readonly("blocks", &JacobianCheckReport::blocks)
      .def("__bool__", [](const JacobianCheckReport& r) { return r.ok; })
      .def("__str__", &JacobianCheckReport::ToString);
  m.def("check_jacobians", &CheckJacobians, py::arg("factor"), py::arg("values"),
        py::arg("options") = JacobianCheckOptions(),
        "Central differences through the optimizer's retraction vs the factor's Jacobians, block by block.");
  m.def("numerical_jacobian", &NumericalJacobian, py::arg("factor"), py::arg("values"), py::arg("index"),
        py::arg("step") = 1e-6);
  m.def("randomly_perturbed", &RandomlyPerturbed, py::arg("values"), py::arg("sigma"), py::arg("seed"),
        "Each variable retracted by a Gaussian tangent vector of std sigma (deterministic per seed).");
}

}  // namespace dvio::python
