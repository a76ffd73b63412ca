// Numbers in error messages (internal).
#pragma once

#include <sstream>
#include <string>

namespace bullet_ext {

// x with `digits` significant digits: 17 round-trips a double exactly.
inline std::string numberText(double x, int digits = 17) {
  std::ostringstream s;
  s.precision(digits);
  s << x;
  return s.str();
}

}  // namespace bullet_ext
