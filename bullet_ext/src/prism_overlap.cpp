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
#include <limits>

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
// (counter-clockwise about the axis, which is clockwise in (u, z): e × n = -axis); lo and hi
// index a lowest and a highest vertex.
struct Section {
  int n = 0, lo = 0, hi = 0;
  const double* length = nullptr;  // edge i's, from vertex i to i + 1
  double u[kMaxFaceVertices], z[kMaxFaceVertices];
  double zmin() const { return z[lo]; }
  double zmax() const { return z[hi]; }
};

// The slab [l, r] the section covers at each of its vertex heights in [zlo, zhi], ascending,
// from zlo to zhi; and the section's edges that meet those heights: those across the axes at
// zlo (bottom) and zhi (top), and each chain's in ascending order. Edge i runs from vertex i to
// vertex i + 1.
struct Slabs {
  static constexpr int kCap = kMaxFaceVertices + 2;  // the vertices' heights, zlo and zhi
  int count = 0;
  double z[kCap], l[kCap], r[kCap];
  double inv[kCap];                                              // 1 / (z[k + 1] - z[k])
  int bottomFirst = 0, bottomEnd = 0, topFirst = 0, topEnd = 0;  // runs of edges, i != end
  int chainCount[2] = {0, 0};
  int chain[2][kMaxFaceVertices];
};

// False when the heights are not finite (a pose with NaN): the general path answers.
bool makeSection(const ConvexPolyhedron& P, int k, const Mat3& R, const Vec3& t, const Vec3& e,
                 const Vec3& n, Section& s) {
  // u = e·(R v + t), z = n·(R v + t), with v = x p1 + y p2 + (axis·v) axis and e, n across the
  // axis: two products per vertex, over the stored coordinates (the loop vectorises).
  const ConvexPolyhedron::PrismAxis& pa = P.prismAxes[k];
  const Vec3 e_P = R.transpose() * e, n_P = R.transpose() * n;
  const double e1 = e_P.dot(pa.p1), e2 = e_P.dot(pa.p2), e0 = e.dot(t);
  const double n1 = n_P.dot(pa.p1), n2 = n_P.dot(pa.p2), n0 = n.dot(t);
  const double* __restrict x = pa.sectionX.data();
  const double* __restrict y = pa.sectionY.data();
  double* __restrict u = s.u;
  double* __restrict z = s.z;
  const int count = static_cast<int>(pa.sectionX.size());
  s.n = count;
  s.length = pa.edgeLength.data();
  for (int i = 0; i < count; ++i) {
    u[i] = e1 * x[i] + e2 * y[i] + e0;
    z[i] = n1 * x[i] + n2 * y[i] + n0;
  }
  // The heights' range, four running minima and maxima so that the comparisons overlap.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double lo[4] = {kInf, kInf, kInf, kInf}, hi[4] = {-kInf, -kInf, -kInf, -kInf};
  int i = 0;
  for (; i + 4 <= count; i += 4) {
    for (int j = 0; j < 4; ++j) {
      lo[j] = z[i + j] < lo[j] ? z[i + j] : lo[j];
      hi[j] = z[i + j] > hi[j] ? z[i + j] : hi[j];
    }
  }
  for (; i < count; ++i) {
    lo[0] = z[i] < lo[0] ? z[i] : lo[0];
    hi[0] = z[i] > hi[0] ? z[i] : hi[0];
  }
  const double zmin = std::min(std::min(lo[0], lo[1]), std::min(lo[2], lo[3]));
  const double zmax = std::max(std::max(hi[0], hi[1]), std::max(hi[2], hi[3]));
  // A lowest and a highest vertex.
  if (!(std::abs(zmin) <= kMaxLength && std::abs(zmax) <= kMaxLength)) return false;
  int kLo = 0, kHi = 0;
  while (z[kLo] != zmin) ++kLo;
  while (z[kHi] != zmax) ++kHi;
  // Heights within round-off of the lowest or highest become it: vertices on one line across
  // the normal (a face facing ±n) then form one run, where their computed heights could have
  // differed by an ulp and left a flat step inside a chain, which the slabs cannot hold. Such
  // vertices are next to the extreme one (the section is convex).
  const double snap = 1e-12 * (zmax - zmin) + 8.0 * std::numeric_limits<double>::epsilon() *
                                                  std::max(std::abs(zmin), std::abs(zmax));
  const auto next = [count](int q) { return q + 1 == count ? 0 : q + 1; };
  const auto prev = [count](int q) { return q == 0 ? count - 1 : q - 1; };
  for (int q = next(kLo); q != kLo && z[q] - zmin <= snap; q = next(q)) z[q] = zmin;
  for (int q = prev(kLo); q != kLo && z[q] - zmin <= snap; q = prev(q)) z[q] = zmin;
  for (int q = next(kHi); q != kHi && zmax - z[q] <= snap; q = next(q)) z[q] = zmax;
  for (int q = prev(kHi); q != kHi && zmax - z[q] <= snap; q = prev(q)) z[q] = zmax;
  s.lo = kLo;
  s.hi = kHi;
  return true;
}

// One of the section's two monotone chains from its lowest to its highest vertices: vertex k is
// first + k·step (cyclically), k = 0 .. length. Chain F runs forwards from the forward end of
// the lowest run of vertices (a bottom edge across the axes has two) to the first highest
// vertex; chain B backwards from the run's other end to the highest run's other end. So the
// slab at a run's height spans the run.
struct Chain {
  const Section& s;
  int first, step, length;
  int vertex(int k) const {
    const int i = first + step * k;
    return i < 0 ? i + s.n : i >= s.n ? i - s.n : i;
  }
  double z(int k) const { return s.z[vertex(k)]; }
  // The edge from vertex k to k + 1, numbered in the section's order.
  int edge(int k) const { return step > 0 ? vertex(k) : vertex(k + 1); }
  // u at height z on segment k (z within it).
  double u(int k, double h) const {
    const int i = vertex(k), j = vertex(k + 1);
    const double dz = s.z[j] - s.z[i];
    const double t = dz > 0.0 ? std::clamp((h - s.z[i]) / dz, 0.0, 1.0) : 0.0;
    return s.u[i] + t * (s.u[j] - s.u[i]);
  }
  // The last segment that starts at or below h (binary search: z rises along the chain).
  int segmentAt(double h) const {
    int a = 0, b = length;
    while (b - a > 1) {
      const int m = (a + b) / 2;
      (z(m) <= h ? a : b) = m;
    }
    return a;
  }
};

// The section's two chains: F starts at the lowest run's forward end and B at its backward
// end; they end at the highest run's ends.
struct Chains {
  Chain F, B;
};

Chains makeChains(const Section& s) {
  const int n = s.n;
  const auto next = [n](int i) { return i + 1 == n ? 0 : i + 1; };
  const auto prev = [n](int i) { return i == 0 ? n - 1 : i - 1; };
  const double zmin = s.zmin(), zmax = s.zmax();
  int f0 = s.lo, b0 = s.lo, fT = s.hi, bT = s.hi;
  for (int k = 0; k < n && s.z[next(f0)] == zmin; ++k) f0 = next(f0);
  for (int k = 0; k < n && s.z[prev(b0)] == zmin; ++k) b0 = prev(b0);
  for (int k = 0; k < n && s.z[prev(fT)] == zmax; ++k) fT = prev(fT);
  for (int k = 0; k < n && s.z[next(bT)] == zmax; ++k) bT = next(bT);
  return {Chain{s, f0, 1, (fT - f0 + n) % n}, Chain{s, b0, -1, (b0 - bT + n) % n}};
}

// The slab at one height (zmin ≤ z < zmax), by binary search on both chains.
void slabAt(const Chains& ch, double z, double& l, double& r) {
  const double uF = ch.F.u(ch.F.segmentAt(z), z), uB = ch.B.u(ch.B.segmentAt(z), z);
  l = std::min(uF, uB);
  r = std::max(uF, uB);
}

// The two chains merged by height over [zlo, zhi] (zmin ≤ zlo < zhi ≤ zmax), from a binary
// search for zlo on each, so that the cost follows the heights O spans.
void makeSlabs(const Section& s, const Chains& ch, double zlo, double zhi, Slabs& out) {
  const double zmin = s.zmin(), zmax = s.zmax();
  const Chain& F = ch.F;
  const Chain& B = ch.B;
  const int f0 = F.first, b0 = B.first, fT = F.vertex(F.length), bT = B.vertex(B.length);
  out.count = 0;
  // Edges across the axes at the lowest or highest height, when O reaches it (empty runs
  // otherwise).
  out.bottomFirst = out.bottomEnd = out.topFirst = out.topEnd = 0;
  if (zmin >= zlo) {
    out.bottomFirst = b0;
    out.bottomEnd = f0;
  }
  if (zmax <= zhi) {
    out.topFirst = fT;
    out.topEnd = bT;
  }
  int kF = F.segmentAt(zlo), kB = B.segmentAt(zlo);
  int* edgesF = out.chain[0];
  int* edgesB = out.chain[1];
  int nF = 0, nB = 0;
  edgesF[nF++] = F.edge(kF);
  edgesB[nB++] = B.edge(kB);
  for (double z = zlo;;) {
    // Each chain's segment holding z: the last that starts at or below it.
    while (kF + 1 < F.length && F.z(kF + 1) <= z) edgesF[nF++] = F.edge(++kF);
    while (kB + 1 < B.length && B.z(kB + 1) <= z) edgesB[nB++] = B.edge(++kB);
    const double uF = F.u(kF, z), uB = B.u(kB, z);
    out.z[out.count] = z;
    out.l[out.count] = std::min(uF, uB);
    out.r[out.count] = std::max(uF, uB);
    ++out.count;
    if (z >= zhi) break;
    // The next vertex height on either chain, or zhi (z < zhi ≤ zmax, so z rises).
    z = std::min({F.z(kF + 1), B.z(kB + 1), zhi});
  }
  out.chainCount[0] = nF;
  out.chainCount[1] = nB;
  for (int k = 0; k + 1 < out.count; ++k) out.inv[k] = 1.0 / (out.z[k + 1] - out.z[k]);
}

// The slab at height z (within the section's heights), for heights visited in ascending order.
struct SlabCursor {
  const Slabs& s;
  int k = 0;
  void at(double z, double& l, double& r) {
    while (k + 2 < s.count && s.z[k + 1] <= z) ++k;
    const double t = std::clamp((z - s.z[k]) * s.inv[k], 0.0, 1.0);
    l = s.l[k] + t * (s.l[k + 1] - s.l[k]);
    r = s.r[k] + t * (s.r[k + 1] - s.r[k]);
  }
};

// The slicing frame and the pair's constants. The sums are taken relative to the reference
// point ref, at height zr with e_A·ref = gAr and e_B·ref = gBr: the middle of O's lowest slice.
struct Frame {
  Vec3 n, eA, eB, ref;
  double c, s, inv_s, inv_s2;
  double zr = 0.0, gAr = 0.0, gBr = 0.0;
  // The vector with n, e_A and e_B components z, gA and gB (in the sense of the dot products).
  Vec3 vector(double z, double gA, double gB) const {
    return z * n + ((gA - c * gB) * inv_s2) * eA + ((gB - c * gA) * inv_s2) * eB;
  }
};

struct FaceSums {
  Vec3 S = Vec3::Zero();
  Vec3 M = Vec3::Zero();  // about ref
  double area = 0.0;
};

// The faces of one body (its section `own`, the edges listed in ownSlabs) inside the other (its
// slabs `other`), between the heights zlo and zhi. ownIsA: the body is A (its faces' points have
// e_A·p = u, e_B·p = m of B's slab). Per face the integrals run in the frame's scalars, height z,
// u and the other slab's middle m relative to ref's, each linear on a piece, and turn into a
// vector once.
class FaceIntegrator {
 public:
  FaceIntegrator(const Section& own, const Slabs& other, const Frame& fr, const Vec3& e_own,
                 bool ownIsA, FaceSums& out)
      : own_(own),
        other_(other),
        fr_(fr),
        e_own_(e_own),
        ownIsA_(ownIsA),
        out_(out),
        ur_(ownIsA ? fr.gAr : fr.gBr),
        mr_(ownIsA ? fr.gBr : fr.gAr) {}

  // An edge across the axes at the other body's breakpoint k (0: zlo, count - 1: zhi): one
  // parallelogram, centred at the edge's middle.
  void flat(int i, int k) {
    const int j = i + 1 == own_.n ? 0 : i + 1;
    const double w = other_.r[k] - other_.l[k], m = 0.5 * (other_.l[k] + other_.r[k]);
    add(i, j, w, w * (own_.z[i] - fr_.zr), w * (0.5 * (own_.u[i] + own_.u[j]) - ur_),
        w * (m - mr_));
  }

  // A chain's edges in ascending order of height, clipped to [zlo, zhi]: the pieces between the
  // other body's breakpoints, one pointer walking up them. Simpson's rule on the quadratic
  // products, with the middle values from the means.
  void chain(const int* edges, int count, double zlo, double zhi) {
    const double* bz = other_.z;
    const int last = other_.count - 1;
    int k = 1;  // the other body's next breakpoint
    for (int e = 0; e < count; ++e) {
      const int i = edges[e];
      const int j = i + 1 == own_.n ? 0 : i + 1;
      const double z0 = own_.z[i], z1 = own_.z[j], u0 = own_.u[i], du = own_.u[j] - u0;
      const double dz = z1 - z0;
      const double za = std::max(std::min(z0, z1), zlo), zb = std::min(std::max(z0, z1), zhi);
      if (!(za < zb)) continue;
      while (k < last && bz[k] <= za) ++k;
      const double inv_dz = 1.0 / dz;
      double w0, m0, w1, m1;
      slab(k, za, w0, m0);
      double t0 = std::clamp((za - z0) * inv_dz, 0.0, 1.0);
      // ∫ w dt, ∫ w t dt and ∫ w (m - m_ref) dt; the edge's z and u are linear in t, so
      // ∫ w z dt and ∫ w u dt follow from the first two.
      double a = 0.0, It = 0.0, Im = 0.0;
      for (;;) {
        const bool end = !(k < last && bz[k] < zb);
        const double h1 = end ? zb : bz[k];
        if (end) {
          slab(k, zb, w1, m1);
        } else {
          w1 = other_.r[k] - other_.l[k];
          m1 = 0.5 * (other_.l[k] + other_.r[k]);
        }
        const double t1 = std::clamp((h1 - z0) * inv_dz, 0.0, 1.0);
        const double dt = std::abs(t1 - t0), q = dt / 6.0, wm = w0 + w1;
        const double n0 = m0 - mr_, n1 = m1 - mr_;
        a += 0.5 * dt * wm;
        It += q * (w0 * t0 + wm * (t0 + t1) + w1 * t1);
        Im += q * (w0 * n0 + wm * (n0 + n1) + w1 * n1);
        if (end) break;
        ++k;
        t0 = t1;
        w0 = w1;
        m0 = m1;
      }
      add(i, j, a, (z0 - fr_.zr) * a + dz * It, (u0 - ur_) * a + du * It, Im);
    }
  }

 private:
  // The other slab at height h, on the segment [k - 1, k] of its breakpoints.
  void slab(int k, double h, double& w, double& m) const {
    const double* bz = other_.z;
    const double t = std::clamp((h - bz[k - 1]) * other_.inv[k - 1], 0.0, 1.0);
    const double l = other_.l[k - 1] + t * (other_.l[k] - other_.l[k - 1]);
    const double r = other_.r[k - 1] + t * (other_.r[k] - other_.r[k - 1]);
    w = r - l;
    m = 0.5 * (l + r);
  }

  // Face i → j with ∫ w dt = a and ∫ w z dt, ∫ w u dt, ∫ w m dt (relative to ref's).
  void add(int i, int j, double a, double Iz, double Iu, double Im) {
    const double du = own_.u[j] - own_.u[i], dz = own_.z[j] - own_.z[i];
    const double L = own_.length[i], invL = 1.0 / L, scale = L * fr_.inv_s;
    // Outward normal: the section is clockwise in (u, z).
    const Vec3 nu = (-dz * invL) * e_own_ + (du * invL) * fr_.n;
    const double gA = ownIsA_ ? Iu : Im, gB = ownIsA_ ? Im : Iu;
    const Vec3 am = scale * fr_.vector(Iz, gA, gB);  // ∫ (p - ref) dA
    out_.S += (scale * a) * nu;
    out_.M += am.cross(nu);
    out_.area += scale * a;
  }

  const Section& own_;
  const Slabs& other_;
  const Frame& fr_;
  const Vec3& e_own_;
  const bool ownIsA_;
  FaceSums& out_;
  const double ur_, mr_;  // ref's u and m
};

void faceSums(const Section& own, const Slabs& ownSlabs, const Slabs& other, const Frame& fr,
              const Vec3& e_own, bool ownIsA, double zlo, double zhi, FaceSums& out) {
  FaceIntegrator face(own, other, fr, e_own, ownIsA, out);
  const auto next = [&own](int i) { return i + 1 == own.n ? 0 : i + 1; };
  for (int i = ownSlabs.bottomFirst; i != ownSlabs.bottomEnd; i = next(i)) face.flat(i, 0);
  for (int i = ownSlabs.topFirst; i != ownSlabs.topEnd; i = next(i)) face.flat(i, other.count - 1);
  for (int c = 0; c < 2; ++c) face.chain(ownSlabs.chain[c], ownSlabs.chainCount[c], zlo, zhi);
}

// Which axis pair. The infinite prisms' overlap keeps off A's caps when every point of it does:
// a point p has a_A·p = (g_B - c g_A) / s, with g_A = e_A·p within A's section's reach about its
// centre (e_A·c_A ± ρ_A) and g_B the same for B, so a_A·p lies within
//   x_A ± r_A = (e_B·c_B - c e_A·c_A ± (ρ_B + |c| ρ_A)) / s,
// and a_B·p = -(g_A - c g_B) / s within the same with A and B exchanged. When both ranges lie
// inside the caps by the margin, O is the infinite prisms' overlap (`proven`). The ranges use
// the whole sections, where O spans only a part of them, so a pair that fails may still keep
// off the caps: the slices then check their corners (overlapAlong). The pair taken has the
// largest least clearance (cap distance of x minus r, over both bodies), among those with a sine
// of at least kMinSine and both centres x inside the caps; none (a contact at a cap, mostly):
// the general path. These choices only save time: every pair the path takes is exact.
struct AxisChoice {
  int kA = -1, kB = -1;
  bool proven = false;
};

AxisChoice chooseAxes(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                      double margin) {
  // The centres c_A, c_B lie in their cap planes through the body origins (a·c = 0 in the own
  // frame), so with n = (a_A × a_B) / s the section coordinates of the centres are
  // e_A·c_A = -(a_B·c_A) / s and e_B·c_B = (a_A·c_B - c a_B·p_B) / s, p_B B's origin in A, and
  //   x_A = (a_A·c_B - c a_B·p_B + c a_B·c_A) / s²,
  //   x_B = (a_B·c_A + c (a_A·c_B - c a_B·p_B)) / s² - a_B·p_B.
  // Clearances and reaches compare as squares, and the score is the smaller of clear / r over
  // the bodies, squared (proven when above 1): no square root per pair.
  AxisChoice best;
  double bestScore = 0.0;
  Vec3 aB[3], cB[3];
  double tB[3];
  for (int j = 0; j < B.numPrismAxes; ++j) {
    aB[j] = X_AB.R * B.prismAxes[j].axis;
    cB[j] = X_AB * B.prismAxes[j].sectionCenter;
    tB[j] = aB[j].dot(X_AB.p);
  }
  for (int i = 0; i < A.numPrismAxes; ++i) {
    const ConvexPolyhedron::PrismAxis& pA = A.prismAxes[i];
    for (int j = 0; j < B.numPrismAxes; ++j) {
      const ConvexPolyhedron::PrismAxis& pB = B.prismAxes[j];
      const double s2 = pA.axis.cross(aB[j]).squaredNorm();
      if (!(s2 >= kMinSine * kMinSine)) continue;
      const double c = pA.axis.dot(aB[j]), inv_s2 = 1.0 / s2;
      const double bA = aB[j].dot(pA.sectionCenter), aC = pA.axis.dot(cB[j]);
      const double xA = (aC - c * tB[j] + c * bA) * inv_s2;
      const double xB = (bA + c * (aC - c * tB[j])) * inv_s2 - tB[j];
      const double clearA = std::min(xA - pA.lo, pA.hi - xA) - margin;
      const double clearB = std::min(xB - pB.lo, pB.hi - xB) - margin;
      if (!(clearA > 0.0 && clearB > 0.0)) continue;
      // A section whose reach across the other body's axis, ρ / s, is over twice that body's
      // length (a box floor under a cylinder lying on it) nearly always spans it: skipped.
      const double lenA = pA.hi - pA.lo, lenB = pB.hi - pB.lo;
      if (pB.sectionRadius * pB.sectionRadius > s2 * lenA * lenA ||
          pA.sectionRadius * pA.sectionRadius > s2 * lenB * lenB) {
        continue;
      }
      // (clear / r)², r = (ρ_other + |c| ρ_own) / s.
      const double rA = pB.sectionRadius + std::abs(c) * pA.sectionRadius;
      const double rB = pA.sectionRadius + std::abs(c) * pB.sectionRadius;
      const double score = s2 * std::min(clearA * clearA / (rA * rA), clearB * clearB / (rB * rB));
      if (best.kA < 0 || score > bestScore) {
        bestScore = score;
        best = {i, j, score > 1.0};
      }
    }
  }
  return best;
}

// The overlap with A's axis kA and B's axis kB; `proven` when chooseAxes proved that O keeps
// off the caps, else the slices' corners are checked.
bool overlapAlong(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                  const OverlapQuery3& query, int kA, int kB, bool proven, Overlap3& out) {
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
  fr.inv_s = 1.0 / fr.s;
  fr.inv_s2 = fr.inv_s * fr.inv_s;
  fr.ref = Vec3::Zero();
  const double margin = kMargin * std::max(A.size, B.size);

  // Both sections in the slicing frame.
  Section secA, secB;
  if (!makeSection(A, kA, Mat3::Identity(), Vec3::Zero(), fr.eA, fr.n, secA) ||
      !makeSection(B, kB, X_AB.R, X_AB.p, fr.eB, fr.n, secB)) {
    return false;
  }
  // O's heights. Apart along n by more than the margin: no overlap; nearly touching, or bottoms
  // or tops that may be coplanar: the general path.
  const double zlo = std::max(secA.zmin(), secB.zmin()), zhi = std::min(secA.zmax(), secB.zmax());
  if (zhi < zlo - margin) {
    out = Overlap3{};
    return true;
  }
  if (zhi - zlo <= margin || std::abs(secA.zmin() - secB.zmin()) <= margin ||
      std::abs(secA.zmax() - secB.zmax()) <= margin) {
    return false;
  }
  const Chains chA = makeChains(secA), chB = makeChains(secB);
  // Unless proven, O's lowest slice against the caps first: a contact at a cap mostly fails
  // there, before the slabs are made (the sweep below checks every slice).
  const double offB = aB.dot(X_AB.p);
  const double sA_lo = fr.s * (pA.lo + margin), sA_hi = fr.s * (pA.hi - margin);
  const double sB_lo = -fr.s * (pB.hi + offB - margin), sB_hi = -fr.s * (pB.lo + offB + margin);
  const auto cornersInside = [&](double lA, double rA, double lB, double rB) {
    for (const double gA : {lA, rA}) {
      for (const double gB : {lB, rB}) {
        const double xA = gB - fr.c * gA, xB = gA - fr.c * gB;
        if (!(xA > sA_lo && xA < sA_hi && xB > sB_lo && xB < sB_hi)) return false;
      }
    }
    return true;
  };
  if (!proven) {
    double lA, rA, lB, rB;
    slabAt(chA, zlo, lA, rA);
    slabAt(chB, zlo, lB, rB);
    if (!cornersInside(lA, rA, lB, rB)) return false;
  }
  // Their slabs over those heights.
  Slabs slA, slB;
  makeSlabs(secA, chA, zlo, zhi, slA);
  makeSlabs(secB, chB, zlo, zhi, slB);

  // The slices at every vertex height in [zlo, zhi]: unless proven, the caps' check on their
  // corners (along a_A at (g_B - c g_A) / s, along a_B at -(g_A - c g_B) / s, the bounds scaled
  // by s instead); and V and ∫ p dV.
  SlabCursor curA{slA}, curB{slB};
  int ia = 1, ib = 1;  // the next breakpoints (index 0 is zlo on both)
  // V, and ∫ over O of the heights and the slabs' middles relative to ref's.
  double V = 0.0, Iz = 0.0, IA = 0.0, IB = 0.0;
  double z0 = zlo, wA0 = 0.0, wB0 = 0.0, y0 = 0.0, a0 = 0.0, b0 = 0.0;
  for (double z = zlo;;) {
    double lA, rA, lB, rB;
    curA.at(z, lA, rA);
    curB.at(z, lB, rB);
    if (!proven && z > zlo && !cornersInside(lA, rA, lB, rB)) return false;  // zlo: above
    const double mA = 0.5 * (lA + rA), mB = 0.5 * (lB + rB);
    if (z == zlo) {
      fr.zr = z;
      fr.gAr = mA;
      fr.gBr = mB;
    }
    const double wA1 = rA - lA, wB1 = rB - lB;
    const double y1 = z - fr.zr, a1 = mA - fr.gAr, b1 = mB - fr.gBr;
    if (z > zlo && query.volume) {
      // Simpson's rule on the piece: w_A w_B quadratic, times a linear coordinate cubic; the
      // middle values from the means of the linear factors.
      const double h = (z - z0) * (fr.inv_s / 6.0);
      const double f0 = wA0 * wB0, f1 = wA1 * wB1, f2 = 0.5 * (wA0 + wA1) * (wB0 + wB1);
      V += h * (f0 + 2.0 * f2 + f1);
      Iz += h * (f0 * y0 + f2 * (y0 + y1) + f1 * y1);
      IA += h * (f0 * a0 + f2 * (a0 + a1) + f1 * a1);
      IB += h * (f0 * b0 + f2 * (b0 + b1) + f1 * b1);
    }
    z0 = z;
    wA0 = wA1;
    wB0 = wB1;
    y0 = y1;
    a0 = a1;
    b0 = b1;
    if (z >= zhi) break;
    // The next breakpoint of either body (both end at zhi).
    while (slA.z[ia] <= z) ++ia;
    while (slB.z[ib] <= z) ++ib;
    z = std::min(slA.z[ia], slB.z[ib]);
  }
  fr.ref = fr.vector(fr.zr, fr.gAr, fr.gBr);
  const Vec3 fm = fr.vector(Iz, IA, IB);  // ∫ (p - ref) dV

  // The faces: B's inside A, and A's inside B (with the volume only).
  FaceSums sideA, sideB;
  faceSums(secB, slB, slA, fr, fr.eB, false, zlo, zhi, sideB);
  if (query.volume && !(V > kTouchingVolume * std::min(A.volume, B.volume))) {
    out = Overlap3{};
    return true;
  }
  if (query.volume) faceSums(secA, slA, slB, fr, fr.eA, true, zlo, zhi, sideA);
  out = finishOverlap3(A, B, query, fr.ref, V, fm, {sideA.S, sideA.M, sideA.area},
                       {sideB.S, sideB.M, sideB.area});
  return true;
}

}  // namespace

bool crossedPrismOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const OverlapQuery3& query, Overlap3& out) {
  const AxisChoice axes = chooseAxes(A, B, X_AB, kMargin * std::max(A.size, B.size));
  if (axes.kA < 0) return false;
  return overlapAlong(A, B, X_AB, query, axes.kA, axes.kB, axes.proven, out);
}

}  // namespace bullet_ext::internal
