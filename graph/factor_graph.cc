#include "dvio/graph/factor_graph.h"

#include <algorithm>
#include <stdexcept>

namespace dvio {

void FactorGraph::Add(FactorPtr factor) {
  if (!factor) throw std::invalid_argument("FactorGraph::Add: null factor");
  factors_.push_back(std::move(factor));
}

double FactorGraph::Error(const Values& values) const {
  double total = 0.0;
  for (const auto& f : factors_) total += f->Error(values);
  return total;
}

std::vector<Key> FactorGraph::Keys() const {
  std::vector<Key> keys;
  for (const auto& f : factors_) keys.insert(keys.end(), f->keys().begin(), f->keys().end());
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

void FactorGraph::CheckValuesCover(const Values& values) const {
  for (size_t i = 0; i < factors_.size(); ++i) {
    for (Key key : factors_[i]->keys()) {
      if (!values.contains(key)) {
        throw std::invalid_argument("factor " + std::to_string(i) + " (" + factors_[i]->Name() +
                                    ") refers to " + key.ToString() + ", which has no value");
      }
    }
  }
}

}  // namespace dvio
