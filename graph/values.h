// Values: the current estimate of every variable, by key, in key order (so iteration and
// every reduction over it is deterministic).
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "dvio/graph/key.h"
#include "dvio/graph/variables.h"

namespace dvio {

class Values {
 public:
  using Map = std::map<Key, Variable>;

  // Throws std::invalid_argument if the key is already present.
  void Insert(Key key, Variable value);
  // Inserts or overwrites.
  void InsertOrAssign(Key key, Variable value) { values_.insert_or_assign(key, std::move(value)); }
  // Overwrites an existing key; throws if absent or of another type.
  void Update(Key key, Variable value);
  void Erase(Key key);
  void swap(Values& other) noexcept { values_.swap(other.values_); }

  // Eigen expressions: a 3-vector is stored as Vector3 (velocity, point), any other size as
  // VectorN, so `values.Insert(V(0), Eigen::Vector3d::Zero())` works as written.
  template <typename Derived>
  void Insert(Key key, const Eigen::MatrixBase<Derived>& v) { Insert(key, ToVariable(v)); }
  template <typename Derived>
  void InsertOrAssign(Key key, const Eigen::MatrixBase<Derived>& v) {
    InsertOrAssign(key, ToVariable(v));
  }
  template <typename Derived>
  void Update(Key key, const Eigen::MatrixBase<Derived>& v) { Update(key, ToVariable(v)); }

  bool contains(Key key) const { return values_.count(key) > 0; }
  size_t size() const { return values_.size(); }
  bool empty() const { return values_.empty(); }

  // Typed access; throws std::out_of_range naming the key, or std::invalid_argument naming
  // the stored and the requested type.
  template <typename T>
  const T& at(Key key) const {
    const Variable& v = variable(key);
    if (const T* p = std::get_if<T>(&v)) return *p;
    throw std::invalid_argument("Values: " + key.ToString() + " holds " + TypeName(v) +
                                ", not the requested type");
  }
  const Variable& variable(Key key) const;
  int Dim(Key key) const { return TangentDim(variable(key)); }

  // Keys in ascending order.
  std::vector<Key> keys() const;
  Map::const_iterator begin() const { return values_.begin(); }
  Map::const_iterator end() const { return values_.end(); }

  // value(key) <- Retract(value(key), delta).
  void RetractInPlace(Key key, const double* delta);

 private:
  template <typename Derived>
  static Variable ToVariable(const Eigen::MatrixBase<Derived>& v) {
    static_assert(Derived::ColsAtCompileTime == 1, "Values hold column vectors");
    if constexpr (Derived::RowsAtCompileTime == 3) {
      return Eigen::Vector3d(v);
    } else {
      return Eigen::VectorXd(v);
    }
  }
  Map values_;
};

}  // namespace dvio
