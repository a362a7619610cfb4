#include "dvio/graph/variables.h"

#include <type_traits>

namespace dvio {

int TangentDim(const Variable& v) {
  return std::visit(
      [](const auto& x) -> int {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          return static_cast<int>(x.size());
        } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
          return 3;
        } else {
          return T::kDim;
        }
      },
      v);
}

Variable Retract(const Variable& v, const double* delta) {
  return std::visit(
      [delta](const auto& x) -> Variable {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          return Eigen::VectorXd(x + Eigen::Map<const Eigen::VectorXd>(delta, x.size()));
        } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
          return Eigen::Vector3d(x + Eigen::Map<const Eigen::Vector3d>(delta));
        } else {
          return x.Retract(Eigen::Map<const typename T::Tangent>(delta));
        }
      },
      v);
}

Eigen::VectorXd Local(const Variable& from, const Variable& to) {
  if (from.index() != to.index()) {
    throw std::invalid_argument("Local: variables of different types (" + TypeName(from) +
                                " vs " + TypeName(to) + ")");
  }
  return std::visit(
      [&to](const auto& x) -> Eigen::VectorXd {
        using T = std::decay_t<decltype(x)>;
        const T& y = std::get<T>(to);
        if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          if (x.size() != y.size()) throw std::invalid_argument("Local: vector sizes differ");
          return y - x;
        } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
          return y - x;
        } else {
          return x.Local(y);
        }
      },
      from);
}

void Local(const Variable& from, const Variable& to, double* out) {
  if (from.index() != to.index()) {
    throw std::invalid_argument("Local: variables of different types (" + TypeName(from) +
                                " vs " + TypeName(to) + ")");
  }
  std::visit(
      [&to, out](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        const T& y = std::get<T>(to);
        if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          if (x.size() != y.size()) throw std::invalid_argument("Local: vector sizes differ");
          Eigen::Map<Eigen::VectorXd> local(out, x.size());
          local = y - x;
        } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
          Eigen::Map<Eigen::Vector3d> local(out);
          local = y - x;
        } else {
          Eigen::Map<typename T::Tangent> local(out);
          local = x.Local(y);
        }
      },
      from);
}

std::string TypeName(const Variable& v) {
  switch (v.index()) {
    case 0: return "SE3";
    case 1: return "SE2";
    case 2: return "Vector3";
    case 3: return "ImuBias";
    default: return "VectorN(" + std::to_string(std::get<Eigen::VectorXd>(v).size()) + ")";
  }
}

}  // namespace dvio
