// A factor graph: an ordered list of shared, immutable factors.
#pragma once

#include <memory>
#include <vector>

#include "dvio/graph/factor.h"

namespace dvio {

class FactorGraph {
 public:
  using FactorPtr = std::shared_ptr<const Factor>;

  void Add(FactorPtr factor);
  template <typename F, typename... Args>
  void Emplace(Args&&... args) {
    Add(std::make_shared<F>(std::forward<Args>(args)...));
  }

  // Removes every factor (the list's capacity is kept for a graph rebuilt every frame).
  void clear() { factors_.clear(); }
  size_t size() const { return factors_.size(); }
  bool empty() const { return factors_.empty(); }
  const FactorPtr& operator[](size_t i) const { return factors_[i]; }
  const std::vector<FactorPtr>& factors() const { return factors_; }
  std::vector<FactorPtr>::const_iterator begin() const { return factors_.begin(); }
  std::vector<FactorPtr>::const_iterator end() const { return factors_.end(); }

  // Sum of factor costs 0.5 rho(|S r|^2), summed in factor order.
  double Error(const Values& values) const;
  // Sorted, unique keys touched by any factor.
  std::vector<Key> Keys() const;
  // Throws std::invalid_argument naming the first factor whose key is missing from values.
  void CheckValuesCover(const Values& values) const;

 private:
  std::vector<FactorPtr> factors_;
};

}  // namespace dvio
