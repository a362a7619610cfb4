#include "dvio/graph/values.h"

namespace dvio {

void Values::Insert(Key key, Variable value) {
  if (!values_.emplace(key, std::move(value)).second) {
    throw std::invalid_argument("Values::Insert: " + key.ToString() + " already present");
  }
}

void Values::Update(Key key, Variable value) {
  auto it = values_.find(key);
  if (it == values_.end()) {
    throw std::out_of_range("Values::Update: " + key.ToString() + " not present");
  }
  if (it->second.index() != value.index()) {
    throw std::invalid_argument("Values::Update: " + key.ToString() + " holds " +
                                TypeName(it->second) + ", not " + TypeName(value));
  }
  it->second = std::move(value);
}

void Values::Erase(Key key) { values_.erase(key); }

const Variable& Values::variable(Key key) const {
  auto it = values_.find(key);
  if (it == values_.end()) throw std::out_of_range("Values: no variable " + key.ToString());
  return it->second;
}

std::vector<Key> Values::keys() const {
  std::vector<Key> keys;
  keys.reserve(values_.size());
  for (const auto& [key, value] : values_) keys.push_back(key);
  return keys;
}

void Values::RetractInPlace(Key key, const double* delta) {
  auto it = values_.find(key);
  if (it == values_.end()) throw std::out_of_range("Values: no variable " + key.ToString());
  it->second = Retract(it->second, delta);
}

}  // namespace dvio
