// The 3D overlap kernel: clip each body's faces by the other's half-spaces and integrate.
#include <bullet_ext/overlap3d.h>

#include <algorithm>
#include <cstdint>

namespace bullet_ext {
namespace {

// A clipped face gains at most one vertex per clipping plane.
constexpr int kMaxClipVertices = kMaxFaceVertices + kMaxPolyhedronFaces + 1;

// One bit per face plane of the other body: which planes a vertex lies outside of. W words
// hold 64 W planes; the kernel picks W = 1 when both bodies have at most 64 faces (boxes and
// small hulls), so that their masks live in one register. Left uninitialised: the kernel
// writes every entry it reads.
template <int W>
struct PlaneMask {
  uint64_t w[W];

  static PlaneMask filled(uint64_t x) {
    PlaneMask m;
    for (uint64_t& y : m.w) y = x;
    return m;
  }
  void setIf(int i, bool b) { w[i >> 6] |= uint64_t{b} << (i & 63); }
  bool any() const {
    uint64_t x = 0;
    for (uint64_t y : w) x |= y;
    return x != 0;
  }
  PlaneMask& operator|=(const PlaneMask& o) {
    for (int k = 0; k < W; ++k) w[k] |= o.w[k];
    return *this;
  }
  PlaneMask& operator&=(const PlaneMask& o) {
    for (int k = 0; k < W; ++k) w[k] &= o.w[k];
    return *this;
  }
};

// The two inside rules of edge case 2: A's faces keep what lies on B's planes, B's faces
// drop it, so a face shared by both bodies is counted once, on A.
struct InsideA {
  double tol;
  bool operator()(double d) const { return d <= tol; }
};
struct InsideB {
  double tol;
  bool operator()(double d) const { return d < -tol; }
};

// Sutherland-Hodgman: the part of polygon `in` on the inside of `plane`, written to `out`.
// The distances are taken first: a plane that leaves every vertex inside cuts nothing, and
// then `in` is returned as it stands (-1) instead of being copied.
template <class Plane, class Inside>
int clipByPlane(const Vec3* in, int n, Vec3* out, const Plane& plane, Inside inside) {
  double d[kMaxClipVertices];
  bool anyOut = false;
  for (int i = 0; i < n; ++i) {
    d[i] = plane.signedDistance(in[i]);
    anyOut |= !inside(d[i]);
  }
  if (!anyOut) return -1;
  int m = 0;
  int prev = n - 1;
  bool inPrev = inside(d[prev]);
  for (int i = 0; i < n; ++i) {
    const bool inCur = inside(d[i]);
    if (inCur != inPrev) {
      // The crossing of d = 0 on this edge; t is clamped for vertices inside the tolerance band.
      const double t = std::clamp(d[prev] / (d[prev] - d[i]), 0.0, 1.0);
      out[m++] = in[prev] + t * (in[i] - in[prev]);
    }
    if (inCur) out[m++] = in[i];
    prev = i;
    inPrev = inCur;
  }
  return m;
}

// Running sums over the polygons of ∂O, all relative to a reference point on ∂O.
//   per polygon (area a, unit normal n, centroid c' relative to ref, plane height h = n·c'):
//     S += a n,  M' += c' × a n,  V += a h / 3,  ∫x dV += (h/4) a c'
// The last two are the cones from ref to the polygon: V_cone = a h / 3, and its centroid
// lies 3/4 of the way from the apex to the base centroid.
struct SideSums {
  Vec3 S = Vec3::Zero();
  Vec3 M = Vec3::Zero();  // about ref
  double area = 0.0;
};

struct Integrator {
  bool haveRef = false;
  Vec3 ref = Vec3::Zero();
  double V = 0.0;
  Vec3 firstMoment = Vec3::Zero();  // ∫ (x - ref) dV

  void add(const Vec3* poly, int m, const Vec3& n, SideSums& side, bool volume) {
    if (!haveRef) {
      ref = poly[0];
      haveRef = true;
    }
    // Fan triangulation from the first vertex: area and area-weighted centroid.
    const Vec3 v0 = poly[0] - ref;
    double a = 0.0;
    Vec3 ac = Vec3::Zero();  // a * c'
    for (int i = 1; i + 1 < m; ++i) {
      const Vec3 e1 = poly[i] - poly[0];
      const Vec3 e2 = poly[i + 1] - poly[0];
      const double at = 0.5 * n.dot(e1.cross(e2));
      a += at;
      ac += at * (v0 + (e1 + e2) / 3.0);
    }
    side.S += a * n;
    side.M += ac.cross(n);
    side.area += a;
    if (volume) {
      const double h = n.dot(v0);
      V += a * h / 3.0;
      firstMoment += (h / 4.0) * ac;
    }
  }
};

// Clip every face of P (vertices already in A's frame) by the planes of the other body that
// its vertices lie outside of, and integrate what survives.
template <int W, class FacePlane, class ClipPlane, class Inside>
void clipFaces(const Vec3* verts, const ConvexPolyhedron& P, const FacePlane* facePlanes,
               const PlaneMask<W>* outside, const ClipPlane* clipPlanes, Inside inside,
               Integrator& integ, SideSums& side, bool volume) {
  Vec3 bufA[kMaxClipVertices];
  Vec3 bufB[kMaxClipVertices];
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    const int nv = P.faceSize(f);
    // Which planes cut this face; a plane with every vertex outside removes it whole.
    PlaneMask<W> any = PlaneMask<W>::filled(0), all = PlaneMask<W>::filled(~uint64_t{0});
    for (int i = 0; i < nv; ++i) {
      any |= outside[idx[i]];
      all &= outside[idx[i]];
    }
    if (all.any()) continue;
    Vec3* cur = bufA;
    Vec3* next = bufB;
    for (int i = 0; i < nv; ++i) cur[i] = verts[idx[i]];
    int n = nv;
    for (int w = 0; w < W && n >= 3; ++w) {
      uint64_t bits = any.w[w];
      while (bits && n >= 3) {
        const int k = (w << 6) + __builtin_ctzll(bits);
        bits &= bits - 1;
        const int m = clipByPlane(cur, n, next, clipPlanes[k], inside);
        if (m < 0) continue;
        n = m;
        std::swap(cur, next);
      }
    }
    if (n >= 3) integ.add(cur, n, facePlanes[f].n, side, volume);
  }
}

// A plane without default member values, so that scratch arrays of it cost nothing to make.
struct RawPlane {
  Vec3 n;
  double d;
  double signedDistance(const Vec3& x) const { return n.dot(x) - d; }
};

template <int W>
struct Frames {
  Vec3 vB[kMaxPolyhedronVertices];            // B's vertices in A
  RawPlane pB[kMaxPolyhedronFaces];           // B's planes in A
  PlaneMask<W> outA[kMaxPolyhedronVertices];  // A's vertices outside B's planes (rule A)
  PlaneMask<W> outB[kMaxPolyhedronVertices];  // B's vertices outside A's planes (rule B)
  // The same vertices by coordinate (structure of arrays), so that the plane tests below
  // run two vertices per instruction.
  double xA[kMaxPolyhedronVertices], yA[kMaxPolyhedronVertices], zA[kMaxPolyhedronVertices];
  double xB[kMaxPolyhedronVertices], yB[kMaxPolyhedronVertices], zB[kMaxPolyhedronVertices];
};

// Some vertex of one body lies inside the other (on B's boundary counts for A's vertices):
// then the bodies are not separated along an edge-edge axis by more than the tolerance.
template <int W>
bool vertexInside(const Frames<W>& fr, int nvA, int nvB) {
  for (int i = 0; i < nvA; ++i)
    if (!fr.outA[i].any()) return true;
  for (int j = 0; j < nvB; ++j)
    if (!fr.outB[j].any()) return true;
  return false;
}

// One plane against n vertices given by coordinate: sets `bit` in out[j] for every vertex
// with n·x - d ≥ lo (strictly: > lo when `strict`), and returns whether some vertex lies
// below -hi, i.e. strictly inside by more than the tolerance. Written branch-free so that the
// compiler vectorises it.
template <bool Strict>
bool markPlane(const Vec3& n, double d, const double* x, const double* y, const double* z, int nv,
               double lo, double hi, uint64_t bit, uint64_t* out, int stride) {
  uint64_t inside = 0;
  for (int j = 0; j < nv; ++j) {
    const double s = n.x() * x[j] + n.y() * y[j] + n.z() * z[j] - d;
    out[j * stride] |= (Strict ? s > lo : s >= lo) ? bit : 0;
    inside |= s < -hi ? 1 : 0;
  }
  return inside != 0;
}

// Steps 1-3: bounding spheres, B in A's frame, and the face planes of both bodies as
// separating axes (which also fills the outside masks the clipping reads).
template <int W>
bool separatedOrFill(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                     double tol, Frames<W>& fr) {
  const Vec3 c = X_AB * B.boundingCenter - A.boundingCenter;
  const double r = A.boundingRadius + B.boundingRadius;
  if (c.squaredNorm() >= r * r) return true;

  const int nvA = A.numVertices(), nvB = B.numVertices();
  for (int j = 0; j < nvB; ++j) {
    const Vec3 v = X_AB * B.vertices[j];
    fr.vB[j] = v;
    fr.xB[j] = v.x();
    fr.yB[j] = v.y();
    fr.zB[j] = v.z();
    fr.outB[j] = PlaneMask<W>::filled(0);
  }
  // A's planes against B's vertices: B wholly on or outside one of them separates.
  uint64_t* outB = &fr.outB[0].w[0];
  for (int i = 0; i < A.numFaces(); ++i) {
    const Plane3& pl = A.planes[i];
    if (!markPlane<false>(pl.n, pl.d, fr.xB, fr.yB, fr.zB, nvB, -tol, tol, uint64_t{1} << (i & 63),
                          outB + (i >> 6), W)) {
      return true;
    }
  }
  for (int i = 0; i < nvA; ++i) {
    fr.xA[i] = A.vertices[i].x();
    fr.yA[i] = A.vertices[i].y();
    fr.zA[i] = A.vertices[i].z();
    fr.outA[i] = PlaneMask<W>::filled(0);
  }
  // B's planes against A's vertices.
  uint64_t* outA = &fr.outA[0].w[0];
  for (int k = 0; k < B.numFaces(); ++k) {
    RawPlane& pl = fr.pB[k];
    pl.n = X_AB.R * B.planes[k].n;
    pl.d = B.planes[k].d + pl.n.dot(X_AB.p);
    if (!markPlane<true>(pl.n, pl.d, fr.xA, fr.yA, fr.zA, nvA, tol, tol, uint64_t{1} << (k & 63),
                         outA + (k >> 6), W)) {
      return true;
    }
  }
  return false;
}

// Edge-edge separating axes for small polyhedra, tried only when no vertex of either body is
// strictly inside the other (every face-plane-separated-but-edge-separated pair is such a
// pair, and few overlapping ones are). Each edge appears in the loops of its two faces, once
// as u -> v with u < v; parallel edges give the same axes and are merged (a box has 3
// directions). For L = eA × eB, the bodies are separated when their projections on L are
// disjoint by more than kEdgeAxisMargin |L|. The margin makes the proof agree with the
// clipping: A's faces keep points up to kPlaneTolerance outside B's planes, i.e. they reach
// into B grown by the tolerance over the sine of its sharpest half dihedral angle, and 1e-6 of
// the size exceeds that for any wedge wider than 1e-6 rad. Then no polygon survives and the
// result is the all-zero one of edge case 1.
constexpr int kMaxEdgeAxisEdges = 16;  // per body: boxes, tetrahedra, wedges, pyramids
constexpr int kMaxEdgeAxisWork = 256;  // axes × projected vertices (box-box: 9 × 16)
constexpr double kEdgeAxisMargin = 1e-6;

int edgeDirections(const ConvexPolyhedron& P, Vec3* dirs) {
  int n = 0;
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    const int nv = P.faceSize(f);
    for (int i = 0, prev = idx[nv - 1]; i < nv; prev = idx[i++]) {
      if (prev > idx[i]) continue;
      const Vec3 e = P.vertices[idx[i]] - P.vertices[prev];
      bool parallel = false;
      for (int k = 0; k < n && !parallel; ++k)
        parallel = e.cross(dirs[k]).squaredNorm() <= 1e-18 * e.squaredNorm() * dirs[k].squaredNorm();
      if (!parallel) dirs[n++] = e;
    }
  }
  return n;
}

// Edges of a polyhedron by Euler's formula, V - E + F = 2.
int numEdges(const ConvexPolyhedron& P) { return P.numVertices() + P.numFaces() - 2; }

template <int W>
bool separatedByEdgeAxis(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const Frames<W>& fr) {
  Vec3 dA[kMaxEdgeAxisEdges], dB[kMaxEdgeAxisEdges];
  const int nA = edgeDirections(A, dA), nB = edgeDirections(B, dB);
  // Worth it only while the axes cost less than the clipping they may save.
  if (nA * nB * (A.numVertices() + B.numVertices()) > kMaxEdgeAxisWork) return false;
  const double margin = kEdgeAxisMargin * std::max(A.size, B.size);
  for (int k = 0; k < nB; ++k) dB[k] = X_AB.R * dB[k];
  for (int i = 0; i < nA; ++i) {
    for (int k = 0; k < nB; ++k) {
      const Vec3 L = dA[i].cross(dB[k]);
      const double L2 = L.squaredNorm();
      if (!(L2 > 1e-18 * dA[i].squaredNorm() * dB[k].squaredNorm())) continue;  // parallel
      double loA = L.dot(A.vertices[0]), hiA = loA;
      for (int j = 1; j < A.numVertices(); ++j) {
        const double s = L.dot(A.vertices[j]);
        loA = std::min(loA, s);
        hiA = std::max(hiA, s);
      }
      double loB = L.dot(fr.vB[0]), hiB = loB;
      for (int j = 1; j < B.numVertices(); ++j) {
        const double s = L.dot(fr.vB[j]);
        loB = std::min(loB, s);
        hiB = std::max(hiB, s);
      }
      const double gap = std::max(loB - hiA, loA - hiB);
      if (gap > 0.0 && gap * gap > margin * margin * L2) return true;
    }
  }
  return false;
}

template <int W>
Overlap3 overlap3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                  const OverlapQuery3& query) {
  Overlap3 out;
  const double tol = kPlaneTolerance * std::max(A.size, B.size);
  Frames<W> fr;
  if (separatedOrFill(A, B, X_AB, tol, fr)) return out;
  if (!vertexInside(fr, A.numVertices(), B.numVertices()) && numEdges(A) <= kMaxEdgeAxisEdges &&
      numEdges(B) <= kMaxEdgeAxisEdges && separatedByEdgeAxis(A, B, X_AB, fr)) {
    return out;
  }

  // Step 4: clip. G_A only when the volume is wanted (edge case 5).
  Integrator integ;
  SideSums sideA, sideB;
  if (query.volume) {
    clipFaces(A.vertices.data(), A, A.planes.data(), fr.outA, fr.pB, InsideA{tol}, integ, sideA,
              true);
  }
  clipFaces(fr.vB, B, fr.pB, fr.outB, A.planes.data(), InsideB{tol}, integ, sideB, query.volume);

  // Step 5: results about A's origin.
  if (query.volume) {
    if (!(integ.V > kTouchingVolume * std::min(A.volume, B.volume))) return out;
    out.volume = integ.V;
    out.p_AC_A = integ.ref + integ.firstMoment / integ.V;
    out.S_A = sideA.S;
    out.M_A = integ.ref.cross(sideA.S) + sideA.M;
    const double total = sideA.area + sideB.area;
    out.contained = sideA.area <= 1e-12 * total || sideB.area <= 1e-12 * total;
  } else {
    const double size = std::min(A.size, B.size);
    if (!(sideB.area > kTouchingVolume * size * size)) return out;
  }
  out.overlapping = true;
  out.S_B = sideB.S;
  out.M_B = integ.ref.cross(sideB.S) + sideB.M;
  out.area_A = sideA.area;
  out.area_B = sideB.area;
  if (!query.volume) {
    out.S_A = -out.S_B;
    out.M_A = -out.M_B;
  }
  return out;
}

// One mask word when both bodies have at most 64 faces.
bool oneWord(const ConvexPolyhedron& A, const ConvexPolyhedron& B) {
  return std::max(A.numFaces(), B.numFaces()) <= 64;
}

}  // namespace

Overlap3 computeOverlapHalfspace3(const ConvexPolyhedron& A, const Plane3& plane,
                                  const OverlapQuery3& query) {
  Overlap3 out;
  const double tol = kPlaneTolerance * A.size;
  // Cheap reject: the bounding sphere lies outside the half-space.
  if (plane.signedDistance(A.boundingCenter) >= A.boundingRadius) return out;
  // Vertices outside (rule A); none inside means no overlap, none outside means contained.
  PlaneMask<1> outside[kMaxPolyhedronVertices];
  bool anyInside = false, anyOutside = false;
  for (int i = 0; i < A.numVertices(); ++i) {
    const double d = plane.signedDistance(A.vertices[i]);
    outside[i].w[0] = uint64_t{d > tol};
    anyOutside |= d > tol;
    anyInside |= d < -tol;
  }
  if (!anyInside) return out;
  const RawPlane clip[1] = {{plane.n, plane.d}};
  Integrator integ;
  integ.haveRef = true;
  integ.ref = A.centroid - plane.n * plane.signedDistance(A.centroid);  // on the plane
  SideSums sideA;
  clipFaces(A.vertices.data(), A, A.planes.data(), outside, clip, InsideA{tol}, integ, sideA,
            query.volume);
  if (query.volume) {
    if (!(integ.V > kTouchingVolume * A.volume)) return out;
    out.volume = integ.V;
    out.p_AC_A = integ.ref + integ.firstMoment / integ.V;
  }
  out.overlapping = true;
  out.contained = !anyOutside;
  out.S_A = sideA.S;
  out.M_A = integ.ref.cross(sideA.S) + sideA.M;
  out.S_B = -out.S_A;
  out.M_B = -out.M_A;
  out.area_A = sideA.area;
  out.area_B = out.S_B.norm();  // the section is planar: its area is |S_B|
  if (out.contained) out.S_A = out.S_B = out.M_A = out.M_B = Vec3::Zero();
  return out;
}

bool provablySeparated3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB) {
  const double tol = kPlaneTolerance * std::max(A.size, B.size);
  if (oneWord(A, B)) {
    Frames<1> fr;
    return separatedOrFill(A, B, X_AB, tol, fr);
  }
  Frames<2> fr;
  return separatedOrFill(A, B, X_AB, tol, fr);
}

Overlap3 computeOverlap3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const OverlapQuery3& query) {
  static_assert(kMaxPolyhedronFaces <= 128, "two mask words hold every face plane");
  return oneWord(A, B) ? overlap3<1>(A, B, X_AB, query) : overlap3<2>(A, B, X_AB, query);
}

}  // namespace bullet_ext
