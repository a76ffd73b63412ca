// Restitution of a clamped spring-dashpot contact, and its inverse.
//
// Linear spring (analytic). With ω = 1, x'' + 2ζ x' + x = 0 from x(0) = 0, x'(0) = v0 has, for
// ζ < 1 and ω_d = sqrt(1 - ζ²),
//   x = (v0/ω_d) e^{-ζt} sin(ω_d t),   v = v0 e^{-ζt} (cos ω_d t - (ζ/ω_d) sin ω_d t).
// The contact force x + 2ζ v is never allowed to pull, so the bodies part when it reaches zero:
//   (1 - 2ζ²) sin θ + 2 ζ ω_d cos θ = 0,   θ = ω_d t  ⇒  θ* = π - atan2(2 ζ ω_d, 1 - 2ζ²),
// and the restitution is e = -v(t*)/v0 = -e^{-ζ θ*/ω_d} (cos θ* - (ζ/ω_d) sin θ*).
//
// Power-law spring F = K d^q (numerical). The dashpot c = 2ζ sqrt(k m) with k = dF/dd =
// q K d^{q-1} makes the problem scale-free: with d = X s and t = T τ, (K/m) X^{q-1} T² = 1,
// it reads s'' = -s^q - 2ζ sqrt(q) s^{(q-1)/2} s', so e depends on ζ and q only, not on the
// impact speed. It is integrated once per query with a fine symplectic step and the same
// implicit dashpot the force stage uses.
#include <bullet_ext/world.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace bullet_ext {
namespace {
constexpr double kMaxDampingRatio = 0.999;

std::string text(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

void requireDampingRatio(double zeta) {
  if (!(zeta >= 0.0) || !std::isfinite(zeta))
    throw InvalidInput("the damping ratio zeta must be finite and at least 0, got " + text(zeta));
}

// q < 1 gets the linear law (world.h).
double forceExponent(double q) {
  if (!(q >= 0.0) || !std::isfinite(q))
    throw InvalidInput("the force exponent q must be finite and at least 0, got " + text(q));
  return std::max(q, 1.0);
}

double restitutionPowerLaw(double zeta, double q) {
  // The impact speed is 1 and the scaled contact lasts about π for q = 1; step it finely.
  const double dt = 2e-4;
  double x = 0.0, v = -1.0;  // x: depth ≥ 0 while in contact; v: velocity (negative: into contact)
  for (int i = 0; i < 200000; ++i) {
    // Depth after this step's move happens at the start of the next; forces at the current depth.
    const double depth = -x;
    if (i > 0 && depth <= 0) return v;
    const double d = std::max(depth, 1e-300);
    const double F = std::pow(d, q);
    const double k = q * std::pow(d, q - 1.0);
    const double c = 2.0 * zeta * std::sqrt(k);
    const double vPred = v + F * dt;
    const double Fd = std::max(-c * vPred / (1.0 + c * dt), -F);
    v += (F + Fd) * dt;
    x += v * dt;
  }
  return std::max(v, 0.0);
}
}  // namespace

double restitutionForDampingRatio(double zeta) {
  requireDampingRatio(zeta);
  zeta = std::min(zeta, kMaxDampingRatio);
  const double wd = std::sqrt(1.0 - zeta * zeta);
  const double theta = M_PI - std::atan2(2 * zeta * wd, 1 - 2 * zeta * zeta);
  return -std::exp(-zeta * theta / wd) * (std::cos(theta) - zeta / wd * std::sin(theta));
}

// For q < 1 the stiffness q K d^{q-1}, and with it the dashpot, is unbounded at contact onset
// (Hertz faces: q = 1/2; linear: q = 0): the scaled problem has no resolved solution, and
// those potentials get the linear law, both ways. Regression: restitutionForDampingRatio
// integrated q < 1 as given (1 for q = 0, 0 for q = 1/2), so a round trip failed.
double restitutionForDampingRatio(double zeta, double q) {
  requireDampingRatio(zeta);
  q = forceExponent(q);
  if (q == 1.0) return restitutionForDampingRatio(zeta);
  return restitutionPowerLaw(std::min(zeta, kMaxDampingRatio), q);
}

double dampingRatioForRestitution(double e, double q) {
  if (!(e >= 0.0 && e <= 1.0))
    throw InvalidInput("the restitution e must lie in [0, 1], got " + text(e));
  q = forceExponent(q);
  if (e == 1.0) return 0.0;
  double lo = 0.0, hi = kMaxDampingRatio;
  if (e <= restitutionForDampingRatio(hi, q)) return hi;
  for (int i = 0; i < (q == 1.0 ? 100 : 40); ++i) {
    const double mid = 0.5 * (lo + hi);
    if (restitutionForDampingRatio(mid, q) > e) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

double dampingRatioForRestitution(double e) { return dampingRatioForRestitution(e, 1.0); }

double faceForceExponent(const Potential& p) {
  switch (p.model) {
    case PotentialModel::Linear:
      return 0.0;
    case PotentialModel::Hertz:
      return 0.5;
    case PotentialModel::Power:
      return p.m - 1.0;
    case PotentialModel::Custom:
      return 1.0;
  }
  return 1.0;
}

}  // namespace bullet_ext
