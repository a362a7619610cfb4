// NIST StRD models as factors (nist_factors.h). Formulas from the NIST dataset pages.
#include "dvio/factors/nist_factors.h"

#include <ceres/jet.h>

#include <cmath>
#include <stdexcept>

namespace dvio {
namespace {

using std::atan;
using std::cos;
using std::exp;
using std::pow;
using std::sin;
using ceres::atan;
using ceres::cos;
using ceres::exp;
using ceres::pow;
using ceres::sin;

constexpr double kPi = 3.14159265358979323846;

// Each model: static constexpr P, template <T> T F(const T* b, double x1, double x2).
#define DVIO_NIST_MODEL(NAME, P_, EXPR)                                  \
  struct NAME {                                                          \
    static constexpr int P = P_;                                         \
    template <typename T>                                                \
    static T F(const T* b, double x, double x2) {                        \
      (void)x2;                                                          \
      return EXPR;                                                       \
    }                                                                    \
  };

DVIO_NIST_MODEL(Misra1a, 2, b[0] * (1.0 - exp(-b[1] * x)))
DVIO_NIST_MODEL(Chwirut, 3, exp(-b[0] * x) / (b[1] + b[2] * x))
DVIO_NIST_MODEL(Lanczos, 6, b[0] * exp(-b[1] * x) + b[2] * exp(-b[3] * x) + b[4] * exp(-b[5] * x))
DVIO_NIST_MODEL(Gauss, 8,
                b[0] * exp(-b[1] * x) + b[2] * exp(-(x - b[3]) * (x - b[3]) / (b[4] * b[4])) +
                    b[5] * exp(-(x - b[6]) * (x - b[6]) / (b[7] * b[7])))
DVIO_NIST_MODEL(DanWood, 2, b[0] * pow(x, b[1]))
DVIO_NIST_MODEL(Misra1b, 2, b[0] * (1.0 - pow(1.0 + b[1] * x / 2.0, -2.0)))
DVIO_NIST_MODEL(Kirby2, 5, (b[0] + b[1] * x + b[2] * x * x) / (1.0 + b[3] * x + b[4] * x * x))
DVIO_NIST_MODEL(Hahn1, 7,
                (b[0] + b[1] * x + b[2] * x * x + b[3] * x * x * x) /
                    (1.0 + b[4] * x + b[5] * x * x + b[6] * x * x * x))
DVIO_NIST_MODEL(Nelson, 3, b[0] - b[1] * x * exp(-b[2] * x2))
DVIO_NIST_MODEL(MGH17, 5, b[0] + b[1] * exp(-x * b[3]) + b[2] * exp(-x * b[4]))
DVIO_NIST_MODEL(Misra1c, 2, b[0] * (1.0 - pow(1.0 + 2.0 * b[1] * x, -0.5)))
DVIO_NIST_MODEL(Misra1d, 2, b[0] * b[1] * x / (1.0 + b[1] * x))
DVIO_NIST_MODEL(Roszman1, 4, b[0] - b[1] * x - atan(b[2] / (x - b[3])) / kPi)
DVIO_NIST_MODEL(ENSO, 9,
                b[0] + b[1] * cos(2.0 * kPi * x / 12.0) + b[2] * sin(2.0 * kPi * x / 12.0) +
                    b[4] * cos(2.0 * kPi * x / b[3]) + b[5] * sin(2.0 * kPi * x / b[3]) +
                    b[7] * cos(2.0 * kPi * x / b[6]) + b[8] * sin(2.0 * kPi * x / b[6]))
DVIO_NIST_MODEL(MGH09, 4, b[0] * (x * x + x * b[1]) / (x * x + x * b[2] + b[3]))
DVIO_NIST_MODEL(Thurber, 7,
                (b[0] + b[1] * x + b[2] * x * x + b[3] * x * x * x) /
                    (1.0 + b[4] * x + b[5] * x * x + b[6] * x * x * x))
DVIO_NIST_MODEL(BoxBOD, 2, b[0] * (1.0 - exp(-b[1] * x)))
DVIO_NIST_MODEL(Rat42, 3, b[0] / (1.0 + exp(b[1] - b[2] * x)))
DVIO_NIST_MODEL(MGH10, 3, b[0] * exp(b[1] / (x + b[2])))
DVIO_NIST_MODEL(Eckerle4, 3, (b[0] / b[1]) * exp(-0.5 * ((x - b[2]) / b[1]) * ((x - b[2]) / b[1])))
DVIO_NIST_MODEL(Rat43, 4, b[0] / pow(1.0 + exp(b[1] - b[2] * x), 1.0 / b[3]))
DVIO_NIST_MODEL(Bennett5, 3, b[0] * pow(b[1] + x, -1.0 / b[2]))
#undef DVIO_NIST_MODEL

// r = y - f(x; b); d r / d b by forward-mode dual numbers.
template <typename Model>
class NistFactor final : public SizedFactor<1, VectorN<Model::P>> {
  using Base = SizedFactor<1, VectorN<Model::P>>;
  static constexpr int P = Model::P;

 public:
  using typename Base::Residual;
  using Params = Eigen::Matrix<double, P, 1>;
  NistFactor(std::string name, Key key, double y, double x1, double x2)
      : Base({key}, NoiseModel::Unit(1)), name_(std::move(name)), y_(y), x1_(x1), x2_(x2) {}

  Residual Evaluate(const Params& b,
                    typename Base::template Jacobian<VectorN<P>>* d_res_d_b) const override {
    Residual r;
    if (d_res_d_b == nullptr) {
      r(0) = y_ - Model::F(b.data(), x1_, x2_);
      return r;
    }
    using Jet = ceres::Jet<double, P>;
    Jet bj[P];
    for (int i = 0; i < P; ++i) bj[i] = Jet(b(i), i);
    const Jet f = Model::F(bj, x1_, x2_);
    r(0) = y_ - f.a;
    *d_res_d_b = -f.v.transpose();
    return r;
  }
  std::string Name() const override { return "NistFactor<" + name_ + ">"; }

 private:
  std::string name_;
  double y_, x1_, x2_;
};

struct Entry {
  NistModelInfo info;
  double (*value)(const double*, double, double);
  std::shared_ptr<const Factor> (*make)(const std::string&, Key, double, double, double);
};

template <typename Model>
Entry MakeEntry(const char* name, int predictors, const char* formula) {
  return {{name, Model::P, predictors, formula},
          [](const double* b, double x1, double x2) { return Model::F(b, x1, x2); },
          [](const std::string& n, Key k, double y, double x1, double x2) -> std::shared_ptr<const Factor> {
            return std::make_shared<NistFactor<Model>>(n, k, y, x1, x2);
          }};
}

const std::vector<Entry>& Entries() {
  static const std::vector<Entry> entries = {
      // Lower difficulty
      MakeEntry<Misra1a>("Misra1a", 1, "y = b1*(1-exp[-b2*x])"),
      MakeEntry<Chwirut>("Chwirut2", 1, "y = exp[-b1*x]/(b2+b3*x)"),
      MakeEntry<Chwirut>("Chwirut1", 1, "y = exp[-b1*x]/(b2+b3*x)"),
      MakeEntry<Lanczos>("Lanczos3", 1, "y = b1*exp(-b2*x) + b3*exp(-b4*x) + b5*exp(-b6*x)"),
      MakeEntry<Gauss>("Gauss1", 1, "y = b1*exp(-b2*x) + b3*exp(-(x-b4)**2/b5**2) + b6*exp(-(x-b7)**2/b8**2)"),
      MakeEntry<Gauss>("Gauss2", 1, "y = b1*exp(-b2*x) + b3*exp(-(x-b4)**2/b5**2) + b6*exp(-(x-b7)**2/b8**2)"),
      MakeEntry<DanWood>("DanWood", 1, "y = b1*x**b2"),
      MakeEntry<Misra1b>("Misra1b", 1, "y = b1 * (1-(1+b2*x/2)**(-2))"),
      // Average difficulty
      MakeEntry<Kirby2>("Kirby2", 1, "y = (b1 + b2*x + b3*x**2) / (1 + b4*x + b5*x**2)"),
      MakeEntry<Hahn1>("Hahn1", 1, "y = (b1+b2*x+b3*x**2+b4*x**3) / (1+b5*x+b6*x**2+b7*x**3)"),
      MakeEntry<Nelson>("Nelson", 2, "log[y] = b1 - b2*x1 * exp[-b3*x2]"),
      MakeEntry<MGH17>("MGH17", 1, "y = b1 + b2*exp[-x*b4] + b3*exp[-x*b5]"),
      MakeEntry<Lanczos>("Lanczos1", 1, "y = b1*exp(-b2*x) + b3*exp(-b4*x) + b5*exp(-b6*x)"),
      MakeEntry<Lanczos>("Lanczos2", 1, "y = b1*exp(-b2*x) + b3*exp(-b4*x) + b5*exp(-b6*x)"),
      MakeEntry<Gauss>("Gauss3", 1, "y = b1*exp(-b2*x) + b3*exp(-(x-b4)**2/b5**2) + b6*exp(-(x-b7)**2/b8**2)"),
      MakeEntry<Misra1c>("Misra1c", 1, "y = b1 * (1-(1+2*b2*x)**(-.5))"),
      MakeEntry<Misra1d>("Misra1d", 1, "y = b1*b2*x*((1+b2*x)**(-1))"),
      MakeEntry<Roszman1>("Roszman1", 1, "y = b1 - b2*x - arctan[b3/(x-b4)]/pi"),
      MakeEntry<ENSO>("ENSO", 1, "y = b1 + b2*cos(2*pi*x/12) + b3*sin(2*pi*x/12) + b5*cos(2*pi*x/b4) + b6*sin(2*pi*x/b4) + b8*cos(2*pi*x/b7) + b9*sin(2*pi*x/b7)"),
      // Higher difficulty
      MakeEntry<MGH09>("MGH09", 1, "y = b1*(x**2+x*b2) / (x**2+x*b3+b4)"),
      MakeEntry<Thurber>("Thurber", 1, "y = (b1 + b2*x + b3*x**2 + b4*x**3) / (1 + b5*x + b6*x**2 + b7*x**3)"),
      MakeEntry<BoxBOD>("BoxBOD", 1, "y = b1*(1-exp[-b2*x])"),
      MakeEntry<Rat42>("Rat42", 1, "y = b1 / (1+exp[b2-b3*x])"),
      MakeEntry<MGH10>("MGH10", 1, "y = b1 * exp[b2/(x+b3)]"),
      MakeEntry<Eckerle4>("Eckerle4", 1, "y = (b1/b2) * exp[-0.5*((x-b3)/b2)**2]"),
      MakeEntry<Rat43>("Rat43", 1, "y = b1 / ((1+exp[b2-b3*x])**(1/b4))"),
      MakeEntry<Bennett5>("Bennett5", 1, "y = b1 * (b2+x)**(-1/b3)"),
  };
  return entries;
}

const Entry& Find(const std::string& name) {
  for (const Entry& e : Entries()) {
    if (e.info.name == name) return e;
  }
  throw std::invalid_argument("unknown NIST StRD model '" + name + "'");
}

}  // namespace

const std::vector<NistModelInfo>& NistModels() {
  static const std::vector<NistModelInfo> infos = [] {
    std::vector<NistModelInfo> v;
    for (const Entry& e : Entries()) v.push_back(e.info);
    return v;
  }();
  return infos;
}

const NistModelInfo& NistModel(const std::string& name) { return Find(name).info; }

double NistModelValue(const std::string& name, const double* b, double x1, double x2) {
  return Find(name).value(b, x1, x2);
}

std::shared_ptr<const Factor> MakeNistFactor(const std::string& name, Key parameters, double y,
                                             double x1, double x2) {
  // Nelson is a model of log(y).
  return Find(name).make(name, parameters, name == "Nelson" ? std::log(y) : y, x1, x2);
}

}  // namespace dvio
