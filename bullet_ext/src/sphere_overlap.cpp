// Spheres and disks: analytic overlaps (paper §6) and the penetration model (paper §3).
#include <bullet_ext/sphere.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "number_text.h"

namespace bullet_ext {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string num(double x) { return numberText(x, 17); }

double sphereVolume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

// A spherical cap of height t (0 ≤ t ≤ 2r) of a sphere of radius r:
//   volume π t² (3r - t) / 3, centroid at 3 (2r - t)² / (4 (3r - t)) from the centre.
struct Cap {
  double volume;
  double centroidDistance;
};
Cap cap(double r, double t) {
  return {kPi * t * t * (3.0 * r - t) / 3.0, 3.0 * (2.0 * r - t) * (2.0 * r - t) / (4.0 * (3.0 * r - t))};
}

// Two unit vectors completing the unit vector n to a right-handed frame (e1 × e2 = n), without
// a square root: with σ = sgn n_z, a = -1/(σ + n_z) and b = n_x n_y a,
//   e1 = (1 + σ n_x² a, σ b, -σ n_x),   e2 = (b, σ + n_y² a, -n_y)
// (Duff et al., "Building an orthonormal basis, revisited", JCGT 2017). σ + n_z is at least 1
// in magnitude, so a stays bounded.
void basis(const Vec3& n, Vec3& e1, Vec3& e2) {
  const double sg = std::copysign(1.0, n.z());
  const double a = -1.0 / (sg + n.z());
  const double b = n.x() * n.y() * a;
  e1 = Vec3(1.0 + sg * n.x() * n.x() * a, sg * b, -sg * n.x());
  e2 = Vec3(b, sg + n.y() * n.y() * a, -n.y());
}

// The part of segment a→b (2D, relative to a circle's centre) inside the circle of radius
// ρ is [t1, t2] ∩ [0, 1]; false when the line misses the circle.
bool circleCut(const Vec2& a, const Vec2& d, double rho2, double& t1, double& t2) {
  const double A = d.squaredNorm();
  const double B = a.dot(d);
  const double C = a.squaredNorm() - rho2;
  const double disc = B * B - A * C;
  if (!(A > 0) || disc <= 0) return false;
  // The root of larger magnitude first, the other from the product of roots (no cancellation).
  // disc > 0 makes |q| positive; one division serves both roots, q/A and C/q.
  const double q = -(B + std::copysign(std::sqrt(disc), B));
  const double inv = 1.0 / (q * A);
  double r1 = q * q * inv, r2 = C * A * inv;
  if (r1 > r2) std::swap(r1, r2);
  t1 = r1;
  t2 = r2;
  return true;
}

double angleBetween(const Vec2& a, const Vec2& b) { return std::atan2(cross2(a, b), a.dot(b)); }

// Two balls (or disks) of radii rA, rB at centre distance D: apart, one inside the other, or
// a lens of two caps of heights tA (A's, towards B) and tB, written with the depth δ so that
// shallow overlaps keep their precision (derivation at computeOverlapSphereSphere).
struct Lens {
  enum { Apart, Contained, Overlapping } kind = Apart;
  bool aSmaller = true;
  double tA = 0.0, tB = 0.0;
};
Lens lens(double rA, double rB, double D) {
  Lens l;
  const double delta = rA + rB - D;
  if (!(delta > 0)) return l;
  l.aSmaller = rA <= rB;
  if (D <= std::abs(rA - rB)) {
    l.kind = Lens::Contained;
    return l;
  }
  l.kind = Lens::Overlapping;
  l.tA = delta * (rB - rA + D) / (2.0 * D);
  l.tB = delta * (rA - rB + D) / (2.0 * D);
  return l;
}

}  // namespace

void validateRadius(double r, const std::string& what) {
  validateLength(r, what);
}

// ---------------------------------------------------------------------------------------
// Sphere-sphere: the lens
//
// With D = |p_AB|, u = p_AB / D and the depth δ = r_A + r_B - D, the intersection circle's
// plane lies at x = (D² + r_A² - r_B²)/(2D) from A's centre. The lens is two caps, of heights
//   t_A = r_A - x = δ (r_B - r_A + D) / (2D),   t_B = δ (r_A - r_B + D) / (2D)
// (written with δ so that shallow overlaps keep their precision), and the circle's radius is
// a² = t_A (2 r_A - t_A). G_A is A's cap: its area vector is that of the disk, S_A = π a² u,
// and S_B = -S_A. Both moments vanish: each cap's normals pass through its own centre, and
// B's centre lies on the line through A's origin along S.
Overlap3 computeOverlapSphereSphere(double rA, double rB, const Vec3& p_AB) {
  Overlap3 o;
  const double D = p_AB.norm();
  const Lens l = lens(rA, rB, D);
  if (l.kind == Lens::Apart) return o;
  // Edge case 2: one sphere inside the other.
  if (l.kind == Lens::Contained) {
    o.overlapping = true;
    o.contained = true;
    o.volume = sphereVolume(l.aSmaller ? rA : rB);
    o.p_AC_A = l.aSmaller ? Vec3::Zero() : p_AB;
    return o;
  }
  const Vec3 u = p_AB / D;
  const double tA = l.tA, tB = l.tB;
  const Cap cA = cap(rA, tA), cB = cap(rB, tB);
  o.volume = cA.volume + cB.volume;
  if (o.volume <= kTouchingVolume * sphereVolume(std::min(rA, rB))) return Overlap3();
  o.overlapping = true;
  // A's cap lies towards B, B's towards A.
  const double along = (cA.volume * cA.centroidDistance + cB.volume * (D - cB.centroidDistance)) / o.volume;
  o.p_AC_A = along * u;
  const double a2 = tA * (2.0 * rA - tA);
  o.S_A = kPi * a2 * u;
  o.S_B = -o.S_A;
  o.area_A = 2.0 * kPi * rA * tA;
  o.area_B = 2.0 * kPi * rB * tB;
  return o;
}

// ---------------------------------------------------------------------------------------
// Sphere-half-space: the cap
//
// With h = d (the centre's signed depth below the plane), the sphere's part in the solid is the
// cap of height t = r + h on the side of -n. G_B is the plane's disk inside the sphere, of
// radius a² = t (2r - t): S_B = π a² n, S_A = -S_B; both moments vanish (the disk's centre
// lies on the line through A's centre along n).
Overlap3 computeOverlapSphereHalfspace(double rA, const Plane3& plane_A) {
  Overlap3 o;
  const double t = rA + plane_A.d;
  if (!(t > 0)) return o;
  if (t >= 2.0 * rA) {
    // Edge case 2: the sphere lies wholly in the solid.
    o.overlapping = true;
    o.contained = true;
    o.volume = sphereVolume(rA);
    return o;
  }
  const Cap c = cap(rA, t);
  if (c.volume <= kTouchingVolume * sphereVolume(rA)) return o;
  o.overlapping = true;
  o.volume = c.volume;
  o.p_AC_A = -c.centroidDistance * plane_A.n;
  const double a2 = t * (2.0 * rA - t);
  o.S_B = kPi * a2 * plane_A.n;
  o.S_A = -o.S_B;
  o.area_A = 2.0 * kPi * rA * t;
  o.area_B = kPi * a2;
  return o;
}

// ---------------------------------------------------------------------------------------
// Polyhedron-sphere, exact
//
// Let c be the sphere's centre, R its radius, and for face f of A (outward n_f, plane
// n_f·x = d_f) let h_f = d_f - n_f·c (positive when c is on the inner side), foot
// c + h_f n_f, and ρ_f² = R² - h_f² the squared radius of the plane's disk inside the sphere.
//
// Volume. Split A into the signed cones from c to its faces. The cone over face f, cut by
// the ball, holds (h_f/3) dA for each area element inside the disk (the cone reaches the face)
// and (R³/3) dΩ for each element outside it (the cone stops at the sphere). With Σ_f Ω_f = 4π
// when c is inside A and 0 when outside, the far parts sum to a constant and
//   V = (4π/3) R³ [c ∈ A] + Σ_f ( h_f A_f / 3 - R³ Ω_f / 3 ),
// where A_f = area(f ∩ disk_f) and Ω_f the solid angle of f ∩ disk_f seen from c (signed as
// h_f). Only faces whose plane cuts the sphere (|h_f| < R) contribute.
//
// Face integrals. For a weight w(r) of the distance r from the foot, Green's theorem in the
// face plane gives ∫_f w dA = ∮_{∂f} W(r) dθ with W(r) = ∫_0^r w(s) s ds (θ is the polar
// angle about the foot, W(0) = 0). Each edge is split where it crosses the circle r = ρ:
//   outside pieces: r clamps to ρ, W is constant and the piece gives W(ρ) Δθ (the pieces
//                   between two inside pieces sweep the arc between them: one angle);
//   inside pieces:  area       W = r²/2          → cross(a, b) / 2
//                   polar mom. W = r⁴/4          → cross(a, b) (a·a + a·b + b·b) / 12
//                   solid ang. W = sgn h - h / sqrt(r² + h²)
//                              → sgn h Δθ - [atan(h s / (p₀ sqrt(|y|² + h²)))]_a^b,
// with p₀ = cross(y, t̂) constant along the edge (t̂ its direction) and s = y·t̂. At r ≥ ρ the
// solid-angle weight is sgn h (R - |h|) / R, computed without cancellation. A face with h = 0
// takes sgn h = +1, consistent with counting c inside when every h_f ≥ 0.
//
// Area vectors and moments. S_A = Σ_f n_f A_f is G_A's (A's faces inside the sphere) and
// S_B = -S_A. The sphere's normals pass through c, so M_B = c × S_B and M_A = -M_B.
//
// Centroid. ∫_O (x - c) dV = ½ ∮_{∂O} |x - c|² n dS; on the sphere |x - c|² = R², so
//   ∫_O (x - c) dV = ½ Σ_f n_f ( I_f - ρ_f² A_f ),   I_f = ∫_{f ∩ disk} r² dA.
namespace {
// The face sums of one centre: V, S_A, ∫_O (x - c) dV, Σ A_f and Σ h_f A_f.
struct SphereSums {
  double V = 0.0;
  Vec3 S = Vec3::Zero();
  Vec3 first = Vec3::Zero();
  double areaSum = 0.0;
  double coneSum = 0.0;
  int cutFaces = 0;  // faces whose plane cuts the sphere
};

SphereSums sphereSums(const ConvexPolyhedron& A, double R, const Vec3& c, bool inside) {
  SphereSums out;
  out.V = inside ? 4.0 / 3.0 * kPi * R * R * R : 0.0;
  const int nf = A.numFaces();
  for (int f = 0; f < nf; ++f) {
    const Plane3& pl = A.planes[f];
    const double h = pl.d - pl.n.dot(c);
    const double ah = std::abs(h);
    if (ah >= R) continue;
    ++out.cutFaces;
    const double sg = h >= 0 ? 1.0 : -1.0;
    const double rho2 = (R - ah) * (R + ah);
    const double outsideOmega = sg * (R - ah) / R;
    Vec3 e1, e2;
    basis(pl.n, e1, e2);
    const int* idx = A.face(f);
    const int m = A.faceSize(f);
    // The face about the foot, and each edge's part inside the circle, [s1, s2] (empty: 1, 1).
    Vec2 v[kMaxFaceVertices];
    double s1[kMaxFaceVertices], s2[kMaxFaceVertices];
    for (int k = 0; k < m; ++k) {
      const Vec3 q = A.vertices[idx[k]] - c;
      v[k] = Vec2(q.dot(e1), q.dot(e2));
    }
    double Af = 0.0, If = 0.0, Of = 0.0;
    int firstIn = -1;
    bool footInside = true;
    for (int k = 0; k < m; ++k) {
      const Vec2& a = v[k == 0 ? m - 1 : k - 1];
      const Vec2& b = v[k];
      const Vec2 d = b - a;
      footInside = footInside && cross2(a, b) > 0.0;
      double t1 = 1.0, t2 = 1.0;
      if (!circleCut(a, d, rho2, t1, t2) || t2 <= 0.0 || t1 >= 1.0) t1 = t2 = 1.0;  // wholly outside
      s1[k] = std::clamp(t1, 0.0, 1.0);
      s2[k] = std::clamp(t2, 0.0, 1.0);
      if (!(s2[k] > s1[k])) continue;
      if (firstIn < 0) firstIn = k;
      // The inside piece [s1, s2].
      const Vec2 y1 = a + s1[k] * d, y2 = a + s2[k] * d;
      const double cr = cross2(y1, y2);
      Af += 0.5 * cr;
      If += cr * (y1.squaredNorm() + y1.dot(y2) + y2.squaredNorm()) * (1.0 / 12.0);
      // sgn h Δθ - Δ atan(h s/(p₀ Q)) as one arctangent per end: with x = s/p₀ and
      // y = |h| s/(p₀ Q), xy ≥ 0 and atan x - atan y = atan((x - y)/(1 + xy)), which is
      //   atan( s p₀ (p₀² + s²) / ((Q + |h|)(p₀² Q + |h| s²)) ),
      // smooth through p₀ = 0 (a piece on a line through the foot subtends nothing).
      const Vec2 tHat = d * (1.0 / std::sqrt(d.squaredNorm()));
      const double p0 = cross2(y1, tHat);
      // Q = |y - c| is R for an end on the circle (|y|² = ρ² = R² - h²).
      auto F = [&](const Vec2& y, bool onCircle) {
        const double sy = y.dot(tHat);
        const double Q = onCircle ? R : std::sqrt(p0 * p0 + sy * sy + h * h);
        const double den = (Q + ah) * (p0 * p0 * Q + ah * sy * sy);
        return den > 0 ? std::atan(sy * p0 * (p0 * p0 + sy * sy) / den) : 0.0;
      };
      Of += sg * (F(y2, s2[k] < 1.0) - F(y1, s1[k] > 0.0));
    }
    // The outside pieces: the boundary between the end P of one inside piece and the start Q
    // of the next stays outside the circle, and the region it cuts off with the arc from P to
    // Q (the arc bounds f ∩ disk, counter-clockwise about the foot) holds no foot, so the
    // angle it sweeps is that arc's, in (0, 2π): atan2 of P and Q, plus 2π when negative.
    // Near 0 the two readings (0 and 2π) are not told apart by round-off, and the pieces'
    // own angles are summed instead. With no inside piece the outside angle is 2π when the
    // disk lies in the face (the foot inside it) and 0 otherwise.
    double outsideAngle = 0.0;
    if (firstIn < 0) {
      outsideAngle = footInside ? 2.0 * kPi : 0.0;
    } else {
      int k = firstIn;
      do {
        // The next edge with an inside piece after k (cyclically; k itself when it is alone).
        int j = k + 1 == m ? 0 : k + 1;
        while (!(s2[j] > s1[j])) j = j + 1 == m ? 0 : j + 1;
        const Vec2& ak = v[k == 0 ? m - 1 : k - 1];
        const Vec2& aj = v[j == 0 ? m - 1 : j - 1];
        const Vec2 P = ak + s2[k] * (v[k] - ak), Q = aj + s1[j] * (v[j] - aj);
        const bool joined = j == (k + 1 == m ? 0 : k + 1) && s2[k] == 1.0 && s1[j] == 0.0;
        if (!joined) {
          double theta = angleBetween(P, Q);
          if (std::abs(theta) < 1e-3) {
            // Sum the pieces: P to k's end, the whole edges between, j's start to Q.
            theta = s2[k] < 1.0 ? angleBetween(P, v[k]) : 0.0;
            for (int i = k + 1 == m ? 0 : k + 1; i != j; i = i + 1 == m ? 0 : i + 1) {
              theta += angleBetween(v[i == 0 ? m - 1 : i - 1], v[i]);
            }
            if (s1[j] > 0.0) theta += angleBetween(aj, Q);
          } else if (theta < 0.0) {
            theta += 2.0 * kPi;
          }
          outsideAngle += theta;
        }
        k = j;
      } while (k != firstIn);
    }
    Af += 0.5 * rho2 * outsideAngle;
    If += 0.25 * rho2 * rho2 * outsideAngle;
    Of += outsideOmega * outsideAngle;
    out.V += h * Af / 3.0 - R * R * R * Of / 3.0;
    out.first += 0.5 * pl.n * (If - rho2 * Af);
    out.S += Af * pl.n;
    out.areaSum += Af;
    out.coneSum += h * Af;
  }
  return out;
}

bool centreInside(const ConvexPolyhedron& A, const Vec3& c) {
  for (const Plane3& pl : A.planes)
    if (pl.d - pl.n.dot(c) < 0) return false;
  return true;
}
}  // namespace

Overlap3 computeOverlapPolyhedronSphere(const ConvexPolyhedron& A, double R, const Vec3& c) {
  Overlap3 o;
  // Bounding spheres.
  const double reach = R + A.boundingRadius;
  if ((c - A.boundingCenter).squaredNorm() >= reach * reach) return o;
  // Face planes: a plane with the sphere wholly outside separates. Count the planes the
  // centre nearly lies on.
  const double tau = 1e-6 * R;
  int onPlanes = 0;
  bool inside = true;  // c on the inner side of every face plane
  for (const Plane3& pl : A.planes) {
    const double h = pl.d - pl.n.dot(c);
    if (h <= -R) return o;
    if (std::abs(h) <= tau) ++onPlanes;
    if (h < 0) inside = false;
  }
  SphereSums sums = sphereSums(A, R, c, inside);
  // A centre on (or within τ of) an edge line or a vertex: the per-face solid angles there
  // depend on how the centre approaches, and round-off in them does not cancel. V is smooth
  // in c (its gradient is S_B), so it is taken from two centres c ± δw off those planes by
  // the two-point Hermite rule (the S_B terms cancel the δ² term of the average),
  //   V(c) = ½ [V(c+δw) + V(c-δw)] - ¼ δw·[S_B(c+δw) - S_B(c-δw)] + O(δ⁴),
  // with w the candidate direction farthest from every nearby plane.
  if (onPlanes >= 2) {
    static const Vec3 kCandidates[] = {Vec3(0.5393, 0.6518, 0.5332), Vec3(-0.7071, 0.3015, 0.6396),
                                       Vec3(0.2673, -0.8018, 0.5345), Vec3(0.6667, 0.3333, -0.6667),
                                       Vec3(-0.1826, -0.3651, -0.9129)};
    Vec3 w = kCandidates[0];
    double best = -1.0;
    for (const Vec3& cand : kCandidates) {
      const Vec3 u = cand.normalized();
      double worst = 1.0;
      for (const Plane3& pl : A.planes)
        if (std::abs(pl.d - pl.n.dot(c)) <= tau) worst = std::min(worst, std::abs(pl.n.dot(u)));
      if (worst > best) {
        best = worst;
        w = u;
      }
    }
    const Vec3 dw = 1e-4 * R * w;
    const SphereSums plus = sphereSums(A, R, c + dw, centreInside(A, c + dw));
    const SphereSums minus = sphereSums(A, R, c - dw, centreInside(A, c - dw));
    // S_B = -S (A's area vector), and ∂V/∂c = S_B.
    sums.V = 0.5 * (plus.V + minus.V) + 0.25 * dw.dot(plus.S - minus.S);
  }
  const double V = sums.V;
  // Edge case 1: touching. The face terms are O(R³) each and cancel to V, so a V within their
  // round-off (or a centre outside A whose sphere meets no face of A) is a touch.
  if (!inside && sums.areaSum == 0.0) return Overlap3();
  const double roundOff = 64.0 * std::numeric_limits<double>::epsilon() * R * R * R * sums.cutFaces;
  if (!(V > kTouchingVolume * std::min(A.volume, sphereVolume(R))) || !(V > roundOff)) return Overlap3();
  o.overlapping = true;
  o.volume = V;
  o.p_AC_A = c + sums.first / V;
  o.S_A = sums.S;
  o.S_B = -sums.S;
  o.M_B = c.cross(o.S_B);
  o.M_A = -o.M_B;
  o.area_A = sums.areaSum;
  // V = (R A_sphere + Σ h_f A_f) / 3 by the divergence theorem about c.
  o.area_B = std::max(0.0, (3.0 * V - sums.coneSum) / R);
  // Edge case 2: the sphere inside A (no face cuts it) or A inside the sphere (∂O is ∂A).
  if (sums.areaSum == 0.0 || sums.S.norm() <= 1e-10 * sums.areaSum) {
    o.contained = true;
    o.S_A = o.S_B = o.M_A = o.M_B = Vec3::Zero();
  }
  return o;
}

Overlap3 swapOverlap(const Overlap3& o, const Pose3& X_AB) {
  Overlap3 s = o;
  if (!o.overlapping) return s;
  s.p_AC_A = X_AB * o.p_AC_A;
  s.S_A = X_AB.R * o.S_B;
  s.S_B = X_AB.R * o.S_A;
  // Moments about A's origin: x_A = p_AB + R x_B.
  s.M_A = X_AB.R * o.M_B + X_AB.p.cross(s.S_A);
  s.M_B = X_AB.R * o.M_A + X_AB.p.cross(s.S_B);
  s.area_A = o.area_B;
  s.area_B = o.area_A;
  return s;
}

Overlap3 computeOverlapSpherePolyhedron(double rA, const ConvexPolyhedron& B, const Pose3& X_AB) {
  const Pose3 X_BA = X_AB.inverse();
  return swapOverlap(computeOverlapPolyhedronSphere(B, rA, X_BA.p), X_AB);
}

// ---------------------------------------------------------------------------------------
// 2D: disks
//
// Disk-disk: the lens of two circular segments. With D, u and δ as for spheres, the chord
// lies at x = r_A - t_A from A's centre, t_A = δ (r_B - r_A + D)/(2D), half chord
// a = sqrt(t_A (2 r_A - t_A)). A segment of height t of a disk of radius r has area
// r² acos((r - t)/r) - (r - t) sqrt(2 r t - t²) and centroid 2 a³ / (3 area) from the centre
// (a the half chord). G_A's edge area vector is the chord's, S_A = 2a u, S_B = -S_A; both
// moments vanish; G_B is one chain with ends g, h the chord's ends.
namespace {
struct Segment2 {
  double area;
  double centroidDistance;
};
Segment2 segment(double r, double t, double halfChord) {
  const double k = r - t;  // signed distance of the chord from the centre
  const double area = r * r * std::acos(std::clamp(k / r, -1.0, 1.0)) - k * halfChord;
  return {area, area > 0 ? 2.0 * halfChord * halfChord * halfChord / (3.0 * area) : r};
}
double diskArea(double r) { return kPi * r * r; }

Overlap2 swapOverlap2(const Overlap2& o, const Pose2& X_AB) {
  Overlap2 s = o;
  if (!o.overlapping) return s;
  s.p_AC_A = X_AB * o.p_AC_A;
  s.S_A = X_AB.R * o.S_B;
  s.S_B = X_AB.R * o.S_A;
  s.M_A = o.M_B + cross2(X_AB.p, s.S_A);
  s.M_B = o.M_A + cross2(X_AB.p, s.S_B);
  s.length_A = o.length_B;
  s.length_B = o.length_A;
  s.g_A = X_AB * o.g_A;
  s.h_A = X_AB * o.h_A;
  return s;
}
}  // namespace

Overlap2 computeOverlapDiskDisk(double rA, double rB, const Vec2& p_AB) {
  Overlap2 o;
  const double D = p_AB.norm();
  const Lens l = lens(rA, rB, D);
  if (l.kind == Lens::Apart) return o;
  if (l.kind == Lens::Contained) {
    o.overlapping = true;
    o.contained = true;
    o.area = diskArea(l.aSmaller ? rA : rB);
    o.p_AC_A = l.aSmaller ? Vec2::Zero() : p_AB;
    return o;
  }
  const Vec2 u = p_AB / D;
  const double tA = l.tA, tB = l.tB;
  const double half = std::sqrt(std::max(0.0, tA * (2.0 * rA - tA)));
  const Segment2 sA = segment(rA, tA, half), sB = segment(rB, tB, half);
  o.area = sA.area + sB.area;
  if (!(o.area > kTouchingArea * diskArea(std::min(rA, rB)))) return Overlap2();
  o.overlapping = true;
  o.p_AC_A = ((sA.area * sA.centroidDistance + sB.area * (D - sB.centroidDistance)) / o.area) * u;
  o.S_A = 2.0 * half * u;
  o.S_B = -o.S_A;
  o.length_A = 2.0 * rA * std::acos(std::clamp((rA - tA) / rA, -1.0, 1.0));
  o.length_B = 2.0 * rB * std::acos(std::clamp((rB - tB) / rB, -1.0, 1.0));
  o.chainsB = 1;
  const Vec2 mid = (rA - tA) * u, perp(-u.y(), u.x());
  o.g_A = mid - half * perp;
  o.h_A = mid + half * perp;
  return o;
}

// Polygon-disk, exact. With c the disk's centre and R its radius, Green's theorem about c
// over the polygon's edges, each split where it crosses the circle:
//   inside pieces a→b:  area cross(a, b)/2, first moment cross(a, b)(a + b)/6,
//                       G_A's edge area vector n_e |b - a|;
//   outside pieces:     the sector R²/2 Δθ, first moment (R³/3)(sin θ_b - sin θ_a, cos θ_a - cos θ_b).
// S_B = -S_A; the disk's normals pass through c, so M_B = c × S_B and M_A = -M_B. ∂O alternates
// between runs of polygon edges inside the disk and arcs of the circle inside the polygon,
// so G_B has as many chains as there are exits of the polygon's boundary from the disk.
Overlap2 computeOverlapPolygonDisk(const ConvexPolygon& A, double R, const Vec2& c) {
  Overlap2 o;
  const double reach = R + A.boundingRadius;
  if ((c - A.boundingCenter).squaredNorm() >= reach * reach) return o;
  const int n = A.numVertices();
  for (int i = 0; i < n; ++i)
    if (A.normals[i].dot(c) - A.offsets[i] >= R) return o;
  double area = 0.0, lenA = 0.0, cones = 0.0;
  Vec2 first = Vec2::Zero(), S = Vec2::Zero();
  int exits = 0;
  Vec2 entry = Vec2::Zero(), exitPoint = Vec2::Zero();
  const double R2 = R * R;
  auto sector = [&](const Vec2& a, const Vec2& b) {
    const double dth = angleBetween(a, b);
    area += 0.5 * R2 * dth;
    const double ta = std::atan2(a.y(), a.x()), tb = ta + dth;
    first += (R2 * R / 3.0) * Vec2(std::sin(tb) - std::sin(ta), std::cos(ta) - std::cos(tb));
  };
  for (int i = 0; i < n; ++i) {
    const Vec2 a = A.vertices[i] - c, b = A.vertices[(i + 1) % n] - c;
    const Vec2 d = b - a;
    double t1 = 1.0, t2 = 1.0;
    if (!circleCut(a, d, R2, t1, t2) || t2 <= 0.0 || t1 >= 1.0) t1 = t2 = 1.0;
    const double s1 = std::clamp(t1, 0.0, 1.0), s2 = std::clamp(t2, 0.0, 1.0);
    const Vec2 y1 = a + s1 * d, y2 = a + s2 * d;
    if (s1 > 0.0) sector(a, y1);
    if (s2 > s1) {
      const double cr = cross2(y1, y2);
      area += 0.5 * cr;
      first += cr * (y1 + y2) / 6.0;
      const double len = (s2 - s1) * d.norm();
      S += len * A.normals[i];
      lenA += len;
      cones += (A.offsets[i] - A.normals[i].dot(c)) * len;
      // The boundary enters the disk at s1 > 0 and leaves it at s2 < 1.
      if (s1 > 0.0) entry = y1 + c;
      if (s2 < 1.0) {
        ++exits;
        exitPoint = y2 + c;
      }
    }
    if (s2 < 1.0) sector(y2, b);
  }
  if (!(area > kTouchingArea * std::min(A.area, diskArea(R)))) return o;
  o.overlapping = true;
  o.area = area;
  o.p_AC_A = c + first / area;
  o.S_A = S;
  o.S_B = -S;
  o.M_B = cross2(c, o.S_B);
  o.M_A = -o.M_B;
  o.length_A = lenA;
  o.chainsB = exits;
  if (exits == 1) {
    o.g_A = exitPoint;
    o.h_A = entry;
  }
  // The arc length inside A, by the divergence theorem about c: 2 area = R L_arc + Σ h_e len_e.
  o.length_B = std::max(0.0, (2.0 * area - cones) / R);
  if (lenA == 0.0 || S.norm() <= 1e-10 * lenA) {
    o.contained = true;
    o.S_A = o.S_B = Vec2::Zero();
    o.M_A = o.M_B = 0.0;
    o.chainsB = 0;
  }
  return o;
}

Overlap2 computeOverlapDiskPolygon(double rA, const ConvexPolygon& B, const Pose2& X_AB) {
  const Pose2 X_BA = X_AB.inverse();
  return swapOverlap2(computeOverlapPolygonDisk(B, rA, X_BA.p), X_AB);
}

// ---------------------------------------------------------------------------------------
// Penetration model

double PenetrationLaw::force(double d) const { return d > 0 ? kn * std::pow(d, exponent) : 0.0; }
double PenetrationLaw::energy(double d) const {
  return d > 0 ? kn * std::pow(d, exponent + 1.0) / (exponent + 1.0) : 0.0;
}
double PenetrationLaw::stiffness(double d) const {
  if (!(d > 0)) return exponent == 1.0 ? kn : 0.0;
  return kn * exponent * std::pow(d, exponent - 1.0);
}
PenetrationLaw linearPenetrationLaw(double kn) { return {kn, 1.0}; }
PenetrationLaw hertzPenetrationLaw(double kn) { return {kn, 1.5}; }

void validatePenetrationLaw(const PenetrationLaw& law, const std::string& what) {
  if (!(law.kn > 0) || !std::isfinite(law.kn)) {
    throw InvalidInput(what + ".kn must be positive and finite, got " + num(law.kn));
  }
  if (!(law.exponent >= 1.0) || !std::isfinite(law.exponent)) {
    throw InvalidInput(what + ".exponent must be at least 1 and finite, got " + num(law.exponent));
  }
}

double hertzConstant(double EA, double nuA, double RA, double EB, double nuB, double RB) {
  auto check = [](double E, double nu, double Rr, const char* body) {
    const std::string b(body);
    if (!(E > 0) || !std::isfinite(E)) throw InvalidInput("E_" + b + " must be positive and finite, got " + num(E));
    if (!(nu > -1.0 && nu <= 0.5)) throw InvalidInput("nu_" + b + " must lie in (-1, 0.5], got " + num(nu));
    if (!(Rr > 0)) throw InvalidInput("R_" + b + " must be positive (infinity for a plane), got " + num(Rr));
  };
  check(EA, nuA, RA, "A");
  check(EB, nuB, RB, "B");
  const double invE = (1.0 - nuA * nuA) / EA + (1.0 - nuB * nuB) / EB;
  const double invR = (std::isinf(RA) ? 0.0 : 1.0 / RA) + (std::isinf(RB) ? 0.0 : 1.0 / RB);
  // Two planes, or moduli whose combination leaves the double range (regression: R_A = R_B =
  // inf gave inf, E = 1e-320 gave 0).
  if (!(invR > 0)) throw InvalidInput("R_A and R_B: at most one may be infinite (a plane)");
  const double kn = 4.0 / 3.0 * (1.0 / invE) * std::sqrt(1.0 / invR);
  if (!(kn > 0) || !std::isfinite(kn)) {
    throw InvalidInput("the Hertz constant of these moduli and radii is not a positive finite "
                       "number: " + num(kn));
  }
  return kn;
}

namespace {
// The penetration contact along unit normal n (pushing A out of B) at depth d, with A's
// surface point sA: the point is the middle of the overlap on the centre line.
Contact3 penetrationContact(const Vec3& n, double d, const Vec3& surfaceA, const PenetrationLaw& law) {
  Contact3 c;
  c.active = true;
  c.hasPoint = true;
  c.volume = d;  // the measure of this model is the depth
  c.energy = law.energy(d);
  c.normal = n;
  c.point = surfaceA + 0.5 * d * n;
  c.centroid = c.point;
  c.force_on_A = law.force(d) * n;
  c.force_on_B = -c.force_on_A;
  return c;
}
}  // namespace

Contact3 computePenetrationContactSphereSphere(double rA, const Vec3& p_WA, double rB, const Vec3& p_WB,
                                               const PenetrationLaw& law) {
  const Vec3 r = p_WA - p_WB;
  const double D = r.norm();
  const double d = rA + rB - D;
  if (!(d > 0)) return Contact3();
  if (!(D > 0)) {
    Contact3 c;
    c.active = true;
    c.contained = true;
    c.volume = d;
    c.energy = law.energy(d);
    c.centroid = p_WA;
    return c;
  }
  const Vec3 n = r / D;
  return penetrationContact(n, d, p_WA - rA * n, law);
}

Contact3 computePenetrationContactSpherePlane(double rA, const Vec3& p_WA, const Plane3& plane_W,
                                              const PenetrationLaw& law) {
  const double d = rA - plane_W.signedDistance(p_WA);
  if (!(d > 0)) return Contact3();
  return penetrationContact(plane_W.n, d, p_WA - rA * plane_W.n, law);
}

Contact2 computePenetrationContactDiskDisk(double rA, const Vec2& p_WA, double rB, const Vec2& p_WB,
                                           const PenetrationLaw& law) {
  Contact2 c;
  const Vec2 r = p_WA - p_WB;
  const double D = r.norm();
  const double d = rA + rB - D;
  if (!(d > 0)) return c;
  c.active = true;
  c.area = d;
  c.energy = law.energy(d);
  if (!(D > 0)) {
    c.contained = true;
    c.centroid = p_WA;
    return c;
  }
  c.normal = r / D;
  c.point = p_WA - (rA - 0.5 * d) * c.normal;
  c.centroid = c.point;
  c.hasPoint = true;
  c.force_on_A = law.force(d) * c.normal;
  c.force_on_B = -c.force_on_A;
  return c;
}

// ---------------------------------------------------------------------------------------
// Whole contacts

Contact3 computeContactSphereSphere(double rA, const Vec3& p_WA, double rB, const Vec3& p_WB,
                                    const ContactDef& def) {
  const Pose3 X_WA(Mat3::Identity(), p_WA);
  return contactFromOverlap(computeOverlapSphereSphere(rA, rB, p_WB - p_WA), X_WA, p_WB, def);
}

Contact3 computeContactSpherePolyhedron(double rA, const Pose3& X_WA, const ConvexPolyhedron& B,
                                        const Pose3& X_WB, const ContactDef& def) {
  const Overlap3 o = computeOverlapSpherePolyhedron(rA, B, relativePose(X_WA, X_WB));
  return contactFromOverlap(o, X_WA, X_WB.p, def);
}

Contact3 computeContactPolyhedronSphere(const ConvexPolyhedron& A, const Pose3& X_WA, double rB,
                                        const Pose3& X_WB, const ContactDef& def) {
  const Overlap3 o = computeOverlapPolyhedronSphere(A, rB, X_WA.R.transpose() * (X_WB.p - X_WA.p));
  return contactFromOverlap(o, X_WA, X_WB.p, def);
}

}  // namespace bullet_ext
