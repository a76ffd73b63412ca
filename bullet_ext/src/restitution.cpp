// Restitution of a clamped linear spring-dashpot, and its inverse.
//
// Derivation. With ω = 1, a contact x'' + 2ζ x' + x = 0 from x(0) = 0, x'(0) = v0 has, for
// ζ < 1 and ω_d = sqrt(1 - ζ²),
//   x = (v0/ω_d) e^{-ζt} sin(ω_d t),   v = v0 e^{-ζt} (cos ω_d t - (ζ/ω_d) sin ω_d t).
// The contact force x + 2ζ v is never allowed to pull, so the bodies part when it reaches zero:
//   (1 - 2ζ²) sin θ + 2 ζ ω_d cos θ = 0,   θ = ω_d t  ⇒  θ* = π - atan2(2 ζ ω_d, 1 - 2ζ²),
// and the restitution is e = -v(t*)/v0 = -e^{-ζ θ*/ω_d} (cos θ* - (ζ/ω_d) sin θ*).
// e(ζ) falls monotonically from 1 at ζ = 0; below e(kMaxDampingRatio) the dashpot saturates.
#include <bullet_ext/world.h>

#include <algorithm>
#include <cmath>

namespace bullet_ext {
namespace {
constexpr double kMaxDampingRatio = 0.999;
}

double restitutionForDampingRatio(double zeta) {
  zeta = std::clamp(zeta, 0.0, kMaxDampingRatio);
  const double wd = std::sqrt(1.0 - zeta * zeta);
  const double theta = M_PI - std::atan2(2 * zeta * wd, 1 - 2 * zeta * zeta);
  return -std::exp(-zeta * theta / wd) * (std::cos(theta) - zeta / wd * std::sin(theta));
}

double dampingRatioForRestitution(double e) {
  if (e >= 1.0) return 0.0;
  double lo = 0.0, hi = kMaxDampingRatio;
  if (e <= restitutionForDampingRatio(hi)) return hi;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (restitutionForDampingRatio(mid) > e) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace bullet_ext
