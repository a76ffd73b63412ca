// The two inside rules of the clipping kernels (edge case 2 of overlap3d.h and overlap2d.h):
// A's faces (edges) keep what lies on B's planes within the tolerance, B's faces drop it, so a
// face shared by both bodies is counted once, on A.
//
// Nearly coplanar faces. A clip cuts at d = 0, but the vertices' verdicts use the band, and
// two faces within the band of each other's planes over part of their extent can then both
// drop the same region: the face of B that lies less than tol inside A is dropped by rule B,
// and the face of A above it, with a vertex beyond the band, is cut at d = 0. Such a pair
// (the same outward direction within about 1e-7 rad: a face shared by both bodies, edge case
// 2) is cut at the rules' own thresholds instead, d = tol for A and d = -tol for B: the
// verdicts and the cuts then describe the regions {d <= tol} and {d < -tol}, which split the
// shared face between the bodies. Other pairs keep the cut at d = 0, which is exact; that
// includes opposite faces pressed together, where both belong to ∂O (a thin wedge). Between 1e-8
// and 1e-7 rad the threshold fades linearly in the angle, the same on both sides, so the split
// stays consistent and continuous. Regression: two cubes offset by 1 with one turned by 1e-12 rad
// lost a 1 × 2 side face (V 2.67 for 4); a tessellated sphere turned by 1e-10 rad lost 5 % of its
// volume.
#pragma once

#include <cmath>

namespace bullet_ext {

// An edge of a face nearly coplanar with a plane (sine below 1.4e-6, where coplanarShare may be
// nonzero) has its ends' distances within 1.4e-6 of its length, at most the tolerance's body
// size (tol = kPlaneTolerance × size) twice: so within kNearCoplanarDelta × tol.
inline constexpr double kNearCoplanarDelta = 4e6;

// The share of the threshold for a face of unit normal n_f cut by a plane of unit normal n_g,
// from the cross product's squared norm s2 (called only for n_f · n_g near 1).
inline double coplanarShare(double s2) {
  constexpr double kFull = 1e-8, kNone = 1e-7;  // sin of the angle
  if (s2 <= kFull * kFull) return 1.0;
  if (s2 >= kNone * kNone) return 0.0;
  return (kNone - std::sqrt(s2)) / (kNone - kFull);
}

// The level at which a clip cuts an edge whose ends lie at dA and dB from the plane: 0, or the
// rule's threshold for a nearly coplanar pair. angle(c, s2) gives the cosine and the squared
// sine between the face's (edge's) and the plane's (line's) unit normals; it is asked only for
// an edge whose ends differ by little (kNearCoplanarDelta), which most edges do not.
// (Out of the clip loops: it is rarely reached.)
template <class Inside, class Angle>
[[gnu::noinline, gnu::cold]] double nearCoplanarLevel(Inside inside, Angle angle) {
  double c = 0.0, s2 = 1.0;
  angle(c, s2);
  return c > 1.0 - 1e-12 ? inside.threshold() * coplanarShare(s2) : 0.0;
}
template <class Inside, class Angle>
inline double cutLevel(double dA, double dB, Inside inside, Angle angle) {
  return std::abs(dA - dB) < kNearCoplanarDelta * inside.tol ? nearCoplanarLevel(inside, angle)
                                                             : 0.0;
}

struct InsideA {
  double tol;
  bool operator()(double d) const { return d <= tol; }
  double threshold() const { return tol; }
};
struct InsideB {
  double tol;
  bool operator()(double d) const { return d < -tol; }
  double threshold() const { return -tol; }
};

}  // namespace bullet_ext
