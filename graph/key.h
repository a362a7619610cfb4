// Typed variable keys: a letter and an index, printed `x12` (GTSAM's Symbol, without the
// 8-bit character limit surprises: the letter is lower-cased and must be a-z).
#pragma once

#include <compare>
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>

namespace dvio {

class Key {
 public:
  constexpr Key() = default;
  // letter in a-z or A-Z (stored lower case), index < 2^56. Throws std::invalid_argument.
  Key(char letter, uint64_t index);

  char letter() const { return static_cast<char>(id_ >> 56); }
  uint64_t index() const { return id_ & kIndexMask; }
  uint64_t id() const { return id_; }
  bool valid() const { return id_ != 0; }
  std::string ToString() const;

  auto operator<=>(const Key&) const = default;

 private:
  static constexpr uint64_t kIndexMask = (uint64_t{1} << 56) - 1;
  uint64_t id_ = 0;
};

std::ostream& operator<<(std::ostream& os, const Key& key);

// The project's standard letters.
inline Key X(uint64_t i) { return Key('x', i); }  // pose (SE3 or SE2)
inline Key V(uint64_t i) { return Key('v', i); }  // velocity (R3)
inline Key B(uint64_t i) { return Key('b', i); }  // IMU bias
inline Key L(uint64_t i) { return Key('l', i); }  // landmark

}  // namespace dvio

template <>
struct std::hash<dvio::Key> {
  size_t operator()(const dvio::Key& key) const noexcept { return std::hash<uint64_t>{}(key.id()); }
};
