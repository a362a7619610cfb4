#include "dvio/graph/key.h"

#include <cctype>
#include <stdexcept>

namespace dvio {

Key::Key(char letter, uint64_t index) {
  if (!std::isalpha(static_cast<unsigned char>(letter))) {
    throw std::invalid_argument(std::string("Key: letter must be a-z, got '") + letter + "'");
  }
  if (index > kIndexMask) throw std::invalid_argument("Key: index exceeds 2^56 - 1");
  const auto lower = static_cast<uint64_t>(std::tolower(static_cast<unsigned char>(letter)));
  id_ = (lower << 56) | index;
}

std::string Key::ToString() const {
  if (!valid()) return "<invalid key>";
  return std::string(1, letter()) + std::to_string(index());
}

std::ostream& operator<<(std::ostream& os, const Key& key) { return os << key.ToString(); }

}  // namespace dvio
