#include "core/graph/key.h"

#include <cctype>

namespace canopy {

std::string Key::toString() const {
  const char c = chr();
  std::string s;
  if (std::isprint(static_cast<unsigned char>(c)) != 0) {
    s.push_back(c);
  } else {
    s = "#" + std::to_string(static_cast<unsigned>(static_cast<unsigned char>(c))) + ":";
  }
  return s + std::to_string(index());
}

std::ostream& operator<<(std::ostream& os, Key key) { return os << key.toString(); }

}  // namespace canopy
