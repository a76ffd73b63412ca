// Numbers as the demos print them: table cells, JSON values that may be missing, step labels,
// and the process's processor time (the cost measure on a shared machine).
#pragma once

#include <cmath>
#include <ctime>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace demos {

// x with `precision` significant digits; "n/a" when it is not finite.
inline std::string fmtNum(double x, int precision = 3) {
  if (!std::isfinite(x)) return "n/a";
  std::ostringstream s;
  s.precision(precision);
  s << x;
  return s.str();
}

// A time step as people write it: 1/60 and 1/240 by name, others as numbers.
inline std::string dtLabel(double dt) {
  if (std::abs(dt - 1.0 / 60) < 1e-12) return "1/60";
  if (std::abs(dt - 1.0 / 240) < 1e-12) return "1/240";
  return fmtNum(dt, 2);
}

// JSON null for a missing (NaN) or infinite figure.
inline nlohmann::ordered_json numberOrNull(double x) {
  return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json(nullptr);
}

// The process's processor time in seconds (all its threads).
inline double processSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace demos
