// Two right prisms whose axes cross: the overlap as a stack of parallelograms.
//
// Let a_A, a_B be the axes (unit, in A's frame), s = |a_A × a_B| > 0, c = a_A · a_B, and
// n = (a_A × a_B) / s the common normal. With e_A = a_A × n and e_B = a_B × n (unit, e_A · e_B =
// c), each prism without its caps is a cylinder over its section: p lies in A iff (e_A·p, n·p) lies
// in A's section polygon P_A, and the same for B. At the height z = n·p, A occupies the slab
// l_A(z) ≤ e_A·p ≤ r_A(z) of the plane, B the slab across it, so the slice of O is a
// parallelogram of area w_A w_B / s (w = r - l) centred where e_A·p = m_A, e_B·p = m_B (m the
// slabs' middles). Between the heights of the sections' vertices every l, r is linear in z, so
//   V = ∫ w_A w_B / s dz  and  ∫ p dV
// are sums of Simpson's rule over those pieces (the integrands are cubic at most), exact.
//
// The faces. Edge j of B's section, from (u_0, z_0) to (u_1, z_1), length L, outward unit normal
// ν_j (in the plane of e_B and n), is the face of B swept along a_B. At the edge's point of
// parameter t its line along a_B crosses A's slab over a length w_A(z(t)) / s (e_A·a_B = -s),
// centred where e_A·p = m_A. So the face's part in A has area (L / s) ∫ w_A dt and first moment
// (L / s) ∫ w_A p dt over the pieces between A's vertex heights; it adds a ν_j to S_B and
// (∫ p dA) × ν_j to M_B. A's faces are the same with A and B exchanged. A point with
// e_A·p = g_A, e_B·p = g_B at height z is p = z n + α e_A + β e_B with α = (g_A - c g_B) / s²,
// β = (g_B - c g_A) / s².
//
// The caps. The infinite prisms' overlap is O when its vertices, the parallelograms' corners at
// the breakpoints, lie strictly between both bodies' caps: along a_A a corner lies at
// (g_B - c g_A) / s, along a_B at -(g_A - c g_B) / s (a_A·e_B = s, a_B·e_A = -s). Otherwise, or
// within a margin of it, the general path decides. It also decides where O is thinner than the
// margin along n (touching), and where the bodies' lowest or highest heights agree within it: the
// only faces of A and B that can be coplanar with the same normal are those across the axes
// (normal ±n), at those heights, and the general path's rules count such a face once.
#include "prism_overlap.h"

#include <algorithm>
#include <cmath>

#include "overlap3d_finish.h"

namespace bullet_ext::internal {
namespace {

// Below this sine of the angle between the axes the parallelograms are long and thin, and the
// general path is used.
constexpr double kMinSine = 0.05;
// Margin of the degenerate cases, relative to the larger body size: far above the plane
// tolerance, so that the general path takes every pair its tolerance rules could affect.
constexpr double kMargin = 1e-9;

// A prism's section in the slicing frame: vertex i at (u_i, z_i), in the order of the top face
// (counter-clockwise about the axis, which is clockwise in (u, z): e × n = -axis).
struct Section {
  int n = 0;
  double u[kMaxFaceVertices], z[kMaxFaceVertices];
};

// The slab [l, r] the section covers at each of its vertex heights, ascending (strictly).
struct Slabs {
  int count = 0;
  double z[kMaxFaceVertices], l[kMaxFaceVertices], r[kMaxFaceVertices];
  double zmin() const { return z[0]; }
  double zmax() const { return z[count - 1]; }
};

void makeSection(const ConvexPolyhedron& P, int k, const Mat3& R, const Vec3& t, const Vec3& e,
                 const Vec3& n, Section& s) {
  // u = e·(R v + t), z = n·(R v + t): the directions turned into P's frame once.
  const Vec3 e_P = R.transpose() * e, n_P = R.transpose() * n;
  const double e0 = e.dot(t), n0 = n.dot(t);
  const int top = P.prismAxes[k].top;
  const int* idx = P.face(top);
  s.n = P.faceSize(top);
  for (int i = 0; i < s.n; ++i) {
    const Vec3& v = P.vertices[idx[i]];
    s.u[i] = e_P.dot(v) + e0;
    s.z[i] = n_P.dot(v) + n0;
  }
}

// The section's two chains from its lowest to its highest vertices, merged by height. Each chain
// starts at its own end of the lowest run of vertices (a bottom edge across the axis has both)
// and stops at the first highest vertex, so that the slab at a run's height spans the run.
void makeSlabs(const Section& s, Slabs& out) {
  const int n = s.n;
  int lo = 0, hi = 0;
  for (int i = 1; i < n; ++i) {
    if (s.z[i] < s.z[lo]) lo = i;
    if (s.z[i] > s.z[hi]) hi = i;
  }
  const double zmin = s.z[lo], zmax = s.z[hi];
  const auto next = [n](int i) { return i + 1 == n ? 0 : i + 1; };
  const auto prev = [n](int i) { return i == 0 ? n - 1 : i - 1; };
  int f = lo, b = lo;
  for (int k = 0; k < n && s.z[next(f)] == zmin; ++k) f = next(f);
  for (int k = 0; k < n && s.z[prev(b)] == zmin; ++k) b = prev(b);
  // Walk both chains upwards: f forwards, b backwards; their next vertices are nf, nb.
  int nf = f, nb = b;
  double z = zmin;
  out.count = 0;
  for (int guard = 0; guard < 2 * n; ++guard) {
    // Advance each chain past the vertices at or below z.
    while (s.z[nf] <= z && s.z[nf] < zmax) {
      f = nf;
      nf = next(nf);
    }
    while (s.z[nb] <= z && s.z[nb] < zmax) {
      b = nb;
      nb = prev(nb);
    }
    const auto at = [&s, z](int i, int j) {
      if (s.z[j] <= z) return s.u[j];
      const double dz = s.z[j] - s.z[i];
      return dz > 0.0 ? s.u[i] + (z - s.z[i]) / dz * (s.u[j] - s.u[i]) : s.u[i];
    };
    const double uf = z == zmin ? s.u[f] : at(f, nf), ub = z == zmin ? s.u[b] : at(b, nb);
    out.z[out.count] = z;
    out.l[out.count] = std::min(uf, ub);
    out.r[out.count] = std::max(uf, ub);
    ++out.count;
    if (z >= zmax) break;
    z = std::min(s.z[nf], s.z[nb]);
  }
}

// The slab at height z (within the section's heights), for heights visited in ascending order.
struct SlabCursor {
  const Slabs& s;
  int k = 0;
  void at(double z, double& l, double& r) {
    while (k + 2 < s.count && s.z[k + 1] <= z) ++k;
    const double z0 = s.z[k], z1 = s.z[k + 1];
    const double t = std::clamp((z - z0) / (z1 - z0), 0.0, 1.0);
    l = s.l[k] + t * (s.l[k + 1] - s.l[k]);
    r = s.r[k] + t * (s.r[k + 1] - s.r[k]);
  }
};

// The slicing frame and the pair's constants.
struct Frame {
  Vec3 n, eA, eB, ref;
  double c, s, inv_s2;
  // The point at height z with e_A·p = gA and e_B·p = gB, relative to ref.
  Vec3 point(double z, double gA, double gB) const {
    return z * n + ((gA - c * gB) * inv_s2) * eA + ((gB - c * gA) * inv_s2) * eB - ref;
  }
};

struct FaceSums {
  Vec3 S = Vec3::Zero();
  Vec3 M = Vec3::Zero();  // about ref
  double area = 0.0;
};

// The faces of one body (its section `own`) inside the other (its slabs `other`), between the
// heights zlo and zhi. ownIsA: the body is A (its faces' points have e_A·p = u, e_B·p = m_B).
void faceSums(const Section& own, const Slabs& other, const Frame& fr, const Vec3& e_own,
              bool ownIsA, double zlo, double zhi, FaceSums& out) {
  const auto point = [&](double z, double u, double m) {
    return ownIsA ? fr.point(z, u, m) : fr.point(z, m, u);
  };
  const double* bz = other.z;
  for (int i = 0; i < own.n; ++i) {
    const int j = i + 1 == own.n ? 0 : i + 1;
    const double z0 = own.z[i], z1 = own.z[j], u0 = own.u[i], u1 = own.u[j];
    const double za = std::max(std::min(z0, z1), zlo), zb = std::min(std::max(z0, z1), zhi);
    if (za > zb) continue;
    const double du = u1 - u0, dz = z1 - z0;
    const double L = std::sqrt(du * du + dz * dz);
    // Outward normal: the section is clockwise in (u, z).
    const Vec3 nu = (-dz / L) * e_own + (du / L) * fr.n;
    double a = 0.0;
    Vec3 am = Vec3::Zero();  // ∫ (p - ref) dA
    if (dz == 0.0) {
      // Across the axes: one parallelogram.
      double l, r;
      SlabCursor cur{other};
      cur.at(z0, l, r);
      a = L * (r - l) / fr.s;
      am = a * point(z0, 0.5 * (u0 + u1), 0.5 * (l + r));
    } else {
      if (za == zb) continue;
      // The pieces between the other body's vertex heights in (za, zb).
      SlabCursor cur{other};
      int k = static_cast<int>(std::upper_bound(bz, bz + other.count, za) - bz);
      cur.k = std::max(0, std::min(k - 1, other.count - 2));
      const auto sample = [&](double z, double& w, Vec3& p) {
        double l, r;
        cur.at(z, l, r);
        w = r - l;
        const double t = std::clamp((z - z0) / dz, 0.0, 1.0);
        p = point(z, u0 + t * du, 0.5 * (l + r));
        return t;
      };
      double w0, w1;
      Vec3 p0, p1;
      double t0 = sample(za, w0, p0);
      for (;;) {
        const double zn = k < other.count && bz[k] < zb ? bz[k] : zb;
        const double t1 = sample(zn, w1, p1);
        const double dt = std::abs(t1 - t0);
        a += dt * 0.5 * (w0 + w1);
        // Simpson's rule on w p (quadratic): the middle values are the means.
        am += (dt / 6.0) * (w0 * p0 + (w0 + w1) * (p0 + p1) + w1 * p1);
        if (zn >= zb) break;
        ++k;
        t0 = t1;
        w0 = w1;
        p0 = p1;
      }
      a *= L / fr.s;
      am *= L / fr.s;
    }
    out.S += a * nu;
    out.M += am.cross(nu);
    out.area += a;
  }
}

// The axis pairs worth a try, best first. A pair fails when O reaches a cap, which it cannot do
// on a body whose caps the other body's bounding sphere lies between; so pairs are ranked by
// how far inside the caps those spheres lie (summed over both bodies), and need a sine of the
// angle between the axes of at least kMinSine.
struct AxisPair {
  int kA, kB;
  double score;
};

int rankAxisPairs(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                  AxisPair* pairs) {
  // The other body's bounding sphere along each axis, in the axis' own body frame.
  const Vec3 cB_A = X_AB * B.boundingCenter;
  const Vec3 cA_B = X_AB.R.transpose() * (A.boundingCenter - X_AB.p);
  int count = 0;
  for (int i = 0; i < A.numPrismAxes; ++i) {
    const ConvexPolyhedron::PrismAxis& pA = A.prismAxes[i];
    const double x = pA.axis.dot(cB_A);
    const double inA = std::min(pA.hi - x, x - pA.lo) - B.boundingRadius;
    for (int j = 0; j < B.numPrismAxes; ++j) {
      const ConvexPolyhedron::PrismAxis& pB = B.prismAxes[j];
      if (pA.axis.cross(X_AB.R * pB.axis).norm() < kMinSine) continue;
      const double y = pB.axis.dot(cA_B);
      const double inB = std::min(pB.hi - y, y - pB.lo) - A.boundingRadius;
      // Insert in descending order of score.
      AxisPair p{i, j, inA + inB};
      int k = count++;
      for (; k > 0 && pairs[k - 1].score < p.score; --k) pairs[k] = pairs[k - 1];
      pairs[k] = p;
    }
  }
  return count;
}

// One try with A's axis kA and B's axis kB.
bool overlapAlong(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                  const OverlapQuery3& query, int kA, int kB, Overlap3& out) {
  Frame fr;
  const ConvexPolyhedron::PrismAxis& pA = A.prismAxes[kA];
  const ConvexPolyhedron::PrismAxis& pB = B.prismAxes[kB];
  const Vec3& aA = pA.axis;
  const Vec3 aB = X_AB.R * pB.axis;
  fr.s = aA.cross(aB).norm();
  fr.n = aA.cross(aB) / fr.s;
  fr.eA = aA.cross(fr.n);
  fr.eB = aB.cross(fr.n);
  fr.c = aA.dot(aB);
  fr.inv_s2 = 1.0 / (fr.s * fr.s);
  fr.ref = Vec3::Zero();
  const double margin = kMargin * std::max(A.size, B.size);

  // Both sections in the slicing frame, and their slabs.
  Section secA, secB;
  makeSection(A, kA, Mat3::Identity(), Vec3::Zero(), fr.eA, fr.n, secA);
  makeSection(B, kB, X_AB.R, X_AB.p, fr.eB, fr.n, secB);
  Slabs slA, slB;
  makeSlabs(secA, slA);
  makeSlabs(secB, slB);
  // O's heights. Apart along n by more than the margin: no overlap; nearly touching, or bottoms
  // or tops that may be coplanar: the general path.
  const double zlo = std::max(slA.zmin(), slB.zmin()), zhi = std::min(slA.zmax(), slB.zmax());
  if (zhi < zlo - margin) {
    out = Overlap3{};
    return true;
  }
  if (zhi - zlo <= margin || std::abs(slA.zmin() - slB.zmin()) <= margin ||
      std::abs(slA.zmax() - slB.zmax()) <= margin) {
    return false;
  }

  // The slices at every vertex height in [zlo, zhi]: the caps' check, and V and ∫ p dV.
  const double capA_lo = pA.lo + margin, capA_hi = pA.hi - margin;
  const double offB = aB.dot(X_AB.p);
  const double capB_lo = pB.lo + offB + margin, capB_hi = pB.hi + offB - margin;
  SlabCursor curA{slA}, curB{slB};
  int ia = static_cast<int>(std::upper_bound(slA.z, slA.z + slA.count, zlo) - slA.z);
  int ib = static_cast<int>(std::upper_bound(slB.z, slB.z + slB.count, zlo) - slB.z);
  double V = 0.0;
  Vec3 fm = Vec3::Zero();  // ∫ (p - ref) dV
  double z0 = zlo, wA0 = 0.0, wB0 = 0.0;
  Vec3 p0 = Vec3::Zero();
  for (double z = zlo;;) {
    double lA, rA, lB, rB;
    curA.at(z, lA, rA);
    curB.at(z, lB, rB);
    // The four corners along each axis.
    for (const double gA : {lA, rA}) {
      for (const double gB : {lB, rB}) {
        const double xA = (gB - fr.c * gA) / fr.s, xB = -(gA - fr.c * gB) / fr.s;
        if (!(xA > capA_lo && xA < capA_hi && xB > capB_lo && xB < capB_hi)) return false;
      }
    }
    const double mA = 0.5 * (lA + rA), mB = 0.5 * (lB + rB);
    if (z == zlo) fr.ref = fr.point(z, mA, mB);  // the sums are relative to this point
    const double wA1 = rA - lA, wB1 = rB - lB;
    const Vec3 p1 = fr.point(z, mA, mB);
    if (z > zlo && query.volume) {
      // Simpson's rule on the piece: w_A w_B quadratic, w_A w_B p cubic; the middle values
      // from the means of the linear factors.
      const double h = (z - z0) / (6.0 * fr.s);
      const double f0 = wA0 * wB0, f1 = wA1 * wB1, fmid = 0.25 * (wA0 + wA1) * (wB0 + wB1);
      V += h * (f0 + 4.0 * fmid + f1);
      fm += h * (f0 * p0 + (2.0 * fmid) * (p0 + p1) + f1 * p1);
    }
    z0 = z;
    wA0 = wA1;
    wB0 = wB1;
    p0 = p1;
    if (z >= zhi) break;
    // The next vertex height of either section, or zhi.
    while (ia < slA.count && slA.z[ia] <= z) ++ia;
    while (ib < slB.count && slB.z[ib] <= z) ++ib;
    z = std::min({ia < slA.count ? slA.z[ia] : zhi, ib < slB.count ? slB.z[ib] : zhi, zhi});
  }

  // The faces: B's inside A, and A's inside B (with the volume only).
  FaceSums sideA, sideB;
  faceSums(secB, slA, fr, fr.eB, false, zlo, zhi, sideB);
  if (query.volume && !(V > kTouchingVolume * std::min(A.volume, B.volume))) {
    out = Overlap3{};
    return true;
  }
  if (query.volume) faceSums(secA, slB, fr, fr.eA, true, zlo, zhi, sideA);
  out = finishOverlap3(A, B, query, fr.ref, V, fm, {sideA.S, sideA.M, sideA.area},
                       {sideB.S, sideB.M, sideB.area});
  return true;
}

}  // namespace

bool crossedPrismOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const OverlapQuery3& query, Overlap3& out) {
  AxisPair pairs[9];
  const int count = rankAxisPairs(A, B, X_AB, pairs);
  // Two tries at most: a box has nine pairs, and a failed try costs both sections.
  for (int k = 0; k < std::min(count, 2); ++k)
    if (overlapAlong(A, B, X_AB, query, pairs[k].kA, pairs[k].kB, out)) return true;
  return false;
}

}  // namespace bullet_ext::internal
