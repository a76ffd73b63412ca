// The 3D overlap kernel: clip each body's faces by the other's half-spaces and integrate.
#include <bullet_ext/overlap3d.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define BULLET_EXT_X86_DISPATCH 1
#endif

#include "inside_rules.h"
#include "overlap3d_finish.h"
#include "overlap3d_paths.h"
#include "prism_overlap.h"

namespace bullet_ext {
namespace {

// A plane without default member values, so that scratch arrays of it cost nothing to make.
struct RawPlane {
  Vec3 n;
  double d;
  double signedDistance(const Vec3& x) const { return n.dot(x) - d; }
};
const Vec3& planeNormal(const RawPlane& p) { return p.n; }
const Vec3& planeNormal(const Plane3& p) { return p.n; }

// Sutherland-Hodgman: the part of polygon `in` (unit normal n_f) on the inside of `plane`, at
// most `cap` vertices (a convex polygon gains at most one vertex per plane; the cap only
// guards round-off). Cut at cutLevel (inside_rules.h); n_f = 0 always cuts at d = 0 (the
// one-sided paths, whose other side follows by closure).
// Tagged: each vertex carries a tag naming what the edge from it to the next vertex lies on
// (tagIn, tagOut): an edge that leaves the inside is followed by the cut, tagged `cut`; the
// point where an edge enters keeps that edge's tag. A cut off the plane (a nearly coplanar
// pair, cut at the rule's threshold) sets *offPlane.
template <bool Tagged = false, class Plane, class Inside>
int clipByPlane(const Vec3* in, int n, Vec3* out, int cap, const Plane& plane, Inside inside,
                const Vec3& n_f, const int8_t* tagIn = nullptr, int8_t* tagOut = nullptr,
                int8_t cut = -1, bool* offPlane = nullptr) {
  int m = 0;
  Vec3 prev = in[n - 1];
  [[maybe_unused]] int8_t tagPrev = Tagged ? tagIn[n - 1] : int8_t{-1};
  double dPrev = plane.signedDistance(prev);
  bool inPrev = inside(dPrev);
  for (int i = 0; i < n && m + 2 <= cap; ++i) {
    const Vec3& cur = in[i];
    const double dCur = plane.signedDistance(cur);
    const bool inCur = inside(dCur);
    if (inCur != inPrev) {
      // The crossing of the cut level on this edge; t is clamped for vertices inside the
      // tolerance band.
      const double level = cutLevel(dPrev, dCur, inside, [&](double& c, double& s2) {
        const Vec3 n_g = planeNormal(plane);
        c = n_f.dot(n_g);
        s2 = n_f.cross(n_g).squaredNorm();
      });
      const double t = std::clamp((dPrev - level) / (dPrev - dCur), 0.0, 1.0);
      if constexpr (Tagged) {
        tagOut[m] = inPrev ? cut : tagPrev;
        if (level != 0.0) *offPlane = true;
      }
      out[m++] = prev + t * (cur - prev);
    }
    if constexpr (Tagged) {
      if (inCur) tagOut[m] = tagIn[i];
      tagPrev = tagIn[i];
    }
    if (inCur) out[m++] = cur;
    prev = cur;
    dPrev = dCur;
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
  Vec3 M = Vec3::Zero();   // about ref
  Vec3 ac = Vec3::Zero();  // Σ a c' (area-weighted centroid relative to ref)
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
    // Fan triangulation from the first vertex: area and area-weighted centroid, a c' =
    // Σ a_t (v0 + (e1 + e2)/3) = a v0 + Σ a_t (e1 + e2) / 3.
    const Vec3 v0 = poly[0] - ref;
    double a = 0.0;
    Vec3 ae = Vec3::Zero();  // Σ a_t (e1 + e2)
    Vec3 e1 = poly[1] - poly[0];
    for (int i = 1; i + 1 < m; ++i) {
      const Vec3 e2 = poly[i + 1] - poly[0];
      const double at = 0.5 * n.dot(e1.cross(e2));
      a += at;
      ae += at * (e1 + e2);
      e1 = e2;
    }
    const Vec3 ac = a * v0 + ae * (1.0 / 3.0);  // a * c'
    side.S += a * n;
    side.M += ac.cross(n);
    side.ac += ac;
    side.area += a;
    if (volume) {
      const double h = n.dot(v0);
      V += a * h / 3.0;
      firstMoment += (h / 4.0) * ac;
    }
  }
};

// Two oriented boxes: half extents a about A's origin along A's axes, half extents b about T
// (in A) along the columns of R, absR = |R| padded. The 15 axes of the separating-axis test,
// 3 face normals of each and the 9 cross products of their edges: for an axis L the boxes are
// apart when |T·L| > r_A(L) + r_B(L), r the box's projected radius, r(L) = Σ_k h_k |e_k·L|.
bool boxesApart(const Vec3& a, const Vec3& b, const Mat3& R, const Mat3& absR, const Vec3& T) {
  // A's face normals.
  for (int i = 0; i < 3; ++i)
    if (std::abs(T[i]) > a[i] + absR.row(i).dot(b)) return true;
  // B's face normals.
  for (int j = 0; j < 3; ++j)
    if (std::abs(T.dot(R.col(j))) > absR.col(j).dot(a) + b[j]) return true;
  // Edge cross products a_i × b_j.
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = a[i1] * absR(i2, j) + a[i2] * absR(i1, j);
      const double rb = b[j1] * absR(i, j2) + b[j2] * absR(i, j1);
      if (std::abs(T[i2] * R(i1, j) - T[i1] * R(i2, j)) > ra + rb) return true;
    }
  }
  return false;
}

// |R| padded so that near-parallel edges (a cross product near zero) never claim a gap.
Mat3 paddedAbs(const Mat3& R) {
  return R.cwiseAbs().array() + 1e-12;
}

// The bodies' bounding boxes, each in its own frame. They contain the bodies, so apart boxes
// prove apart bodies; for two boxes the test is exact.
bool boundingBoxesApart(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB) {
  return boxesApart(A.boxHalfExtents, B.boxHalfExtents, X_AB.R, paddedAbs(X_AB.R),
                    X_AB * B.boundingCenter - A.boundingCenter);
}

// Steps 1-2: bounding spheres, then bounding boxes.
bool boundsApart(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB) {
  const Vec3 c = X_AB * B.boundingCenter - A.boundingCenter;
  const double r = A.boundingRadius + B.boundingRadius;
  if (c.squaredNorm() >= r * r) return true;
  return boundingBoxesApart(A, B, X_AB);
}

// x strictly inside every face plane of P (by more than tol).
bool strictlyInside(const ConvexPolyhedron& P, const Vec3& x_P, double tol) {
  for (const Plane3& pl : P.planes)
    if (!(pl.signedDistance(x_P) < -tol)) return false;
  return true;
}

// Does the ball (c, r) meet X = P's bounding box ∩ P's bounding sphere (P's frame)? Conservative:
// true whenever it meets both, which it does when it meets X.
bool ballMeetsBounds(const Vec3& c, double r, const ConvexPolyhedron& P) {
  const Vec3 rel = c - P.boundingCenter;
  const double R = r + P.boundingRadius;
  if (rel.squaredNorm() > R * R) return false;
  const Vec3 out = (rel.cwiseAbs() - P.boxHalfExtents).cwiseMax(0.0);
  return out.squaredNorm() <= r * r;
}

// Does the box (c, e) meet P's bounding box (P's frame)?
bool boxMeetsBounds(const Vec3& c, const Vec3& e, const ConvexPolyhedron& P) {
  return ((c - P.boundingCenter).cwiseAbs() - P.boxHalfExtents - e).maxCoeff() <= 0.0;
}

// Results about A's origin, or nothing for a touching pair (edge case 1).
Overlap3 finishOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                       const OverlapQuery3& query, const Integrator& integ, const SideSums& sideA,
                       const SideSums& sideB) {
  return internal::finishOverlap3(A, B, query, integ.ref, integ.V, integ.firstMoment,
                                  {sideA.S, sideA.M, sideA.area}, {sideB.S, sideB.M, sideB.area});
}

// The listed faces of one body, packed for the pair loops: ball centre and radius, the half
// extents of a box about the same centre that holds the face, plane, all in A's frame.
template <int MaxF>
struct PackedFaces {
  int count;
  double cx[MaxF], cy[MaxF], cz[MaxF], r[MaxF], ex[MaxF], ey[MaxF], ez[MaxF], nx[MaxF], ny[MaxF],
      nz[MaxF], d[MaxF];
  void push(const Vec3& c, double radius, const Vec3& e, const Vec3& n, double offset) {
    cx[count] = c.x();
    cy[count] = c.y();
    cz[count] = c.z();
    r[count] = radius;
    ex[count] = e.x();
    ey[count] = e.y();
    ez[count] = e.z();
    nx[count] = n.x();
    ny[count] = n.y();
    nz[count] = n.z();
    d[count] = offset;
    ++count;
  }
  double distance(int k, const Vec3& x) const {
    return nx[k] * x.x() + ny[k] * x.y() + nz[k] * x.z() - d[k];
  }
  RawPlane plane(int k) const { return {Vec3(nx[k], ny[k], nz[k]), d[k]}; }
};

// Scratch of the culled pass, one per thread, sized by the capacity limits of polyhedron.h:
// about 300 KiB, too much for the stacks of some worker threads, and the kernel may not
// allocate. B's vertices are moved into A lazily, only those of faces near A.
struct LargeScratch {
  static constexpr int kMaxClip = kMaxFaceVertices + kMaxPolyhedronFaces + 1;
  int listA[kMaxPolyhedronFaces];  // A's faces that may meet B's bounds
  int listB[kMaxPolyhedronFaces];  // B's faces that may meet A's bounds
  int cut[kMaxPolyhedronFaces];    // faces near the face being clipped, then the planes cutting it
  PackedFaces<kMaxPolyhedronFaces> qA, qB;  // the listed faces, in A
  Vec3 cB[kMaxPolyhedronFaces];             // B's face centres in A (of listed faces)
  Vec3 nB[kMaxPolyhedronFaces];             // B's face normals in A (of listed faces)
  Vec3 eB[kMaxPolyhedronFaces];             // half extents of boxes holding B's faces, in A
  Vec3 vB[kMaxPolyhedronVertices];          // B's vertices in A
  uint32_t stamp[kMaxPolyhedronVertices];   // vB[j] is valid when stamp[j] == generation
  uint32_t generation;
  Vec3 bufA[kMaxClip], bufB[kMaxClip];
};

// The small bodies' path (below): at most 64 faces, 128 vertices and 64 vertices per face.
constexpr int kSmallFaces = 64;
constexpr int kSmallVertices = 128;

bool isSmall(const ConvexPolyhedron& P) {
  return P.numFaces() <= kSmallFaces && P.numVertices() <= kSmallVertices &&
         P.maxFaceSize <= kSmallFaces;
}

constexpr double kPi = 3.14159265358979323846;

// Margin of the locality tests, relative to the larger body size: far above round-off and the
// plane tolerance, so that a face left out is well clear of the region it was tested against.
constexpr double kCullPad = 1e-6;

// Clip one face by the other body's listed faces Q and integrate it. The face lies in
// X = ball (c, r) ∩ box (c, e), convex. By the locality argument, when the other body meets X
// only the planes of Q's faces that meet X matter, and a face of Q can meet X only if its own
// ball and box meet X's (the boxes matter for long thin faces, whose balls are large): of
// those, one with X wholly inside leaves the face alone, one with X wholly outside removes the
// face, the others clip it. Over X a plane (n, d) ranges within n·c - d ± min(r, |n|·e). A
// polygon that survives is checked against every plane of Q: its vertex mean lies in X, so if
// it satisfies them the other body meets X and the polygon is exact; if not, the body misses
// X, the face has no part inside it and is dropped.
template <class Vertex, class Inside, class Packed>
void clipFace(Vertex vertex, const int* idx, int nv, const Vec3& c, double r, const Vec3& e,
              const Vec3& normal, const Packed& Q, Inside inside, LargeScratch& s,
              Integrator& integ, SideSums& side, bool volume) {
  // The faces of Q whose balls and boxes meet this one's (branch-free: the test is unpredictable).
  int nNear = 0;
  for (int k = 0; k < Q.count; ++k) {
    const double dx = Q.cx[k] - c.x(), dy = Q.cy[k] - c.y(), dz = Q.cz[k] - c.z();
    const double rr = r + Q.r[k];
    const bool ball = dx * dx + dy * dy + dz * dz <= rr * rr;
    const bool box = std::abs(dx) <= e.x() + Q.ex[k] && std::abs(dy) <= e.y() + Q.ey[k] &&
                     std::abs(dz) <= e.z() + Q.ez[k];
    s.cut[nNear] = k;
    nNear += ball && box ? 1 : 0;
  }
  int nc = 0;
  for (int i = 0; i < nNear; ++i) {
    const int k = s.cut[i];
    const double d = Q.distance(k, c);
    const double reach = std::min(
        r, std::abs(Q.nx[k]) * e.x() + std::abs(Q.ny[k]) * e.y() + std::abs(Q.nz[k]) * e.z());
    if (inside(d + reach)) continue;
    if (!inside(d - reach)) return;
    s.cut[nc++] = k;
  }
  Vec3* cur = s.bufA;
  Vec3* next = s.bufB;
  for (int i = 0; i < nv; ++i) cur[i] = vertex(idx[i]);
  int n = nv;
  for (int i = 0; i < nc && n >= 3; ++i) {
    n = clipByPlane(cur, n, next, LargeScratch::kMaxClip, Q.plane(s.cut[i]), inside, normal);
    std::swap(cur, next);
  }
  if (n < 3) return;
  if (nNear < Q.count) {
    Vec3 mean = Vec3::Zero();
    for (int i = 0; i < n; ++i) mean += cur[i];
    mean /= n;
    bool in = true;
    for (int k = 0; k < Q.count; ++k) in = in && inside(Q.distance(k, mean));
    if (!in) return;
  }
  integ.add(cur, n, normal, side, volume);
}

// Calls proved apart by the witness step's volume bound (internal::volumeBoundApartCount).
std::atomic<long> gVolumeBoundApart{0};

// Steps 3-5 (overlap3d.h) for large bodies: locality, clipping, integration and the witness.
// With cull false every face of each body is clipped by every plane of the other (the reference
// the culled pass falls back to).
Overlap3 overlapClipped(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                        const OverlapQuery3& query, double tol, LargeScratch& s, bool cull) {
  Overlap3 out;
  const Mat3& R = X_AB.R;
  const Mat3 Rt = R.transpose();
  const Vec3 p_BAo = -(Rt * X_AB.p);  // A's origin in B
  const double pad = kCullPad * std::max(A.size, B.size);
  if (++s.generation == 0) {
    std::fill(s.stamp, s.stamp + kMaxPolyhedronVertices, 0u);
    s.generation = 1;
  }
  auto vertexA = [&](int i) -> const Vec3& { return A.vertices[i]; };
  auto vertexB = [&](int j) -> const Vec3& {
    if (s.stamp[j] != s.generation) {
      s.stamp[j] = s.generation;
      s.vB[j] = X_AB * B.vertices[j];
    }
    return s.vB[j];
  };

  // Step 3, locality: X_A = A's bounding sphere ∩ bounding box is convex and holds A.
  // When B meets X_A, a point of X_A lies in B iff it satisfies the planes of B's faces that
  // meet X_A (from a point z of B ∩ X_A, the segment to a point y of X_A outside B stays in X_A
  // and leaves B through such a face, whose plane y is outside of). So A's faces need clipping
  // only by the planes of B's faces that meet X_A, and only those can be part of ∂O; the same
  // with A and B swapped. A face meets X_A only if its ball and its box both do; a face's box
  // moved into the other frame is held by the box of half extents |R| e, and a face that
  // passes that test is tested as the oriented box it is (the separating axes).
  const Mat3 absR = R.cwiseAbs(), absRt = absR.transpose();
  const Mat3 absRp = paddedAbs(R), absRtp = absRp.transpose();
  const Vec3 pads = Vec3::Constant(pad);
  int nB = 0;
  for (int g = 0; g < B.numFaces(); ++g) {
    const Vec3 c = X_AB * B.faceCenter[g];
    const Vec3 e = absR * B.faceHalfExtents[g] + pads;
    if (cull && !(ballMeetsBounds(c, B.faceRadius[g] + pad, A) && boxMeetsBounds(c, e, A) &&
                  !boxesApart(A.boxHalfExtents, B.faceHalfExtents[g] + pads, R, absRp,
                              c - A.boundingCenter))) {
      continue;
    }
    s.cB[g] = c;
    s.eB[g] = e;
    s.listB[nB++] = g;
  }
  int nA = 0;
  for (int f = 0; f < A.numFaces(); ++f) {
    const Vec3 c = Rt * A.faceCenter[f] + p_BAo;
    if (cull && !(ballMeetsBounds(c, A.faceRadius[f] + pad, B) &&
                  boxMeetsBounds(c, absRt * A.faceHalfExtents[f] + pads, B) &&
                  !boxesApart(B.boxHalfExtents, A.faceHalfExtents[f] + pads, Rt, absRtp,
                              c - B.boundingCenter))) {
      continue;
    }
    s.listA[nA++] = f;
  }
  // Both lists packed.
  s.qB.count = s.qA.count = 0;
  for (int i = 0; i < nB; ++i) {
    const int g = s.listB[i];
    const Vec3 n = R * B.planes[g].n;
    s.nB[g] = n;
    s.qB.push(s.cB[g], B.faceRadius[g], s.eB[g] - pads, n, B.planes[g].d + n.dot(X_AB.p));
  }
  for (int i = 0; i < nA; ++i) {
    const int f = s.listA[i];
    s.qA.push(A.faceCenter[f], A.faceRadius[f], A.faceHalfExtents[f], A.planes[f].n, A.planes[f].d);
  }
  // Edge case 3b: no face of B near A means A lies inside B or apart from it, and one vertex
  // tells which; the same for B. Either way the listed faces are then exact.
  bool proven = !cull;
  if (nA == 0 || nB == 0) {
    if (nA == 0 && nB == 0) return out;
    const bool inside = nB == 0 ? strictlyInside(B, Rt * A.vertices[0] + p_BAo, 0.0)
                                : strictlyInside(A, X_AB * B.vertices[0], 0.0);
    if (!inside) return out;
    proven = true;
  }

  // Step 4: clip. G_A only when the volume is wanted (edge case 5).
  Integrator integ;
  SideSums sideA, sideB;
  if (query.volume) {
    for (int i = 0; i < nA; ++i) {
      const int f = s.listA[i];
      clipFace(vertexA, A.face(f), A.faceSize(f), A.faceCenter[f], A.faceRadius[f] + pad,
               A.faceHalfExtents[f] + pads, A.planes[f].n, s.qB, InsideA{tol}, s, integ, sideA,
               true);
    }
  }
  for (int i = 0; i < nB; ++i) {
    const int g = s.listB[i];
    clipFace(vertexB, B.face(g), B.faceSize(g), s.cB[g], B.faceRadius[g] + pad, s.eB[g], s.nB[g],
             s.qA, InsideB{tol}, s, integ, sideB, query.volume);
  }

  // Step 5, the witness: the culled sums are exact whenever A and B meet (then B meets X_A and
  // A meets X_B). A point strictly inside both proves they meet. Without one: the exact centroid
  // of a convex O lies at least w/4 inside it (w its least width) and V ≤ w π D² (D its
  // diameter), so a volume above 8π D² tol (twice the bound, for round-off) whose centroid is
  // not inside proves that the sums are not exact, hence that A and B are apart. Below it the
  // unculled pass decides.
  if (query.volume) {
    if (!(integ.V > kTouchingVolume * std::min(A.volume, B.volume))) return out;
    const Vec3 c = integ.ref + integ.firstMoment / integ.V;
    if (!proven && !(strictlyInside(A, c, tol) && strictlyInside(B, Rt * c + p_BAo, tol))) {
      const double D = 2.0 * std::min(A.size, B.size);
      if (integ.V > 8.0 * kPi * D * D * tol) {
        gVolumeBoundApart.fetch_add(1, std::memory_order_relaxed);
        return out;
      }
      return overlapClipped(A, B, X_AB, query, tol, s, false);
    }
  } else if (!proven &&
             sideB.area > kTouchingVolume * std::min(A.size, B.size) * std::min(A.size, B.size)) {
    // G_B lies on B, so its area centroid lies in B; inside A it proves that A meets B.
    if (!strictlyInside(A, integ.ref + sideB.ac / sideB.area, tol)) {
      return overlapClipped(A, B, X_AB, query, tol, s, false);
    }
  }
  return finishOverlap(A, B, query, integ, sideA, sideB);
}

// ---------------------------------------------------------------------------------------------
// Small bodies (at most 64 faces each): every face plane of each body against every vertex of
// the other, which is both the separating-plane early-out and, as one bit per plane and vertex,
// the record of which planes can cut which face.
struct SmallFrames {
  Vec3 vB[kSmallVertices];        // B's vertices in A
  RawPlane pB[kSmallFaces];       // B's planes in A
  uint64_t outA[kSmallVertices];  // A's vertices outside B's planes (rule A)
  uint64_t outB[kSmallVertices];  // B's vertices outside A's planes (rule B)
  uint64_t farB[kSmallVertices];  // B's vertices more than pad outside A's planes
  uint64_t facesA, facesB;        // the faces whose planes the other body crosses
  uint64_t nearB;                 // B's faces that can meet A (with a margin)
  Vec3 bufA[2 * kSmallFaces + 1], bufB[2 * kSmallFaces + 1];
};

// Bits 0 .. n-1 set (n ≤ 64).
uint64_t lowBits(int n) {
  return n >= 64 ? ~uint64_t{0} : (uint64_t{1} << n) - 1;
}

// One body's planes (in A), column-wise for the masks below; padded to a multiple of four with
// planes that every point lies strictly inside, so that the pad never sets a bit.
struct PlaneColumns {
  alignas(32) double nx[kSmallFaces];
  alignas(32) double ny[kSmallFaces];
  alignas(32) double nz[kSmallFaces];
  alignas(32) double d[kSmallFaces];
  int padded = 0;
  void set(int k, const Vec3& n, double offset) {
    nx[k] = n.x();
    ny[k] = n.y();
    nz[k] = n.z();
    d[k] = offset;
  }
  void pad(int count) {
    padded = (count + 3) & ~3;
    for (int k = count; k < padded; ++k) set(k, Vec3::Zero(), 1e300);
  }
};

// For each point v and plane k's signed distance s_k: bit k of atLeast when s_k ≥ lo, of
// above when s_k > hi. The distance is (nx x + ny y) + nz z - d,
// the order of RawPlane's and Plane3's signedDistance, so the bits agree with the clipping's
// own tests. Four planes at a time with AVX2 where the processor has it (chosen once, at run
// time), else two with SSE2, else one; every path gives the same bits (test_overlap3d).
struct PlaneBits {
  uint64_t atLeast, above;
};

void planeMasksPortable(const PlaneColumns& P, const Vec3* v, int count, double lo, double hi,
                        PlaneBits* out) {
  for (int j = 0; j < count; ++j) {
    PlaneBits m{0, 0};
#if defined(__SSE2__)
    const __m128d x = _mm_set1_pd(v[j].x()), y = _mm_set1_pd(v[j].y()), z = _mm_set1_pd(v[j].z());
    const __m128d vlo = _mm_set1_pd(lo), vhi = _mm_set1_pd(hi);
    for (int k = 0; k < P.padded; k += 2) {
      const __m128d xy =
          _mm_add_pd(_mm_mul_pd(_mm_load_pd(P.nx + k), x), _mm_mul_pd(_mm_load_pd(P.ny + k), y));
      const __m128d dist =
          _mm_sub_pd(_mm_add_pd(xy, _mm_mul_pd(_mm_load_pd(P.nz + k), z)), _mm_load_pd(P.d + k));
      m.atLeast |= static_cast<uint64_t>(_mm_movemask_pd(_mm_cmpge_pd(dist, vlo))) << k;
      m.above |= static_cast<uint64_t>(_mm_movemask_pd(_mm_cmpgt_pd(dist, vhi))) << k;
    }
#else
    for (int k = 0; k < P.padded; ++k) {
      const double dist = P.nx[k] * v[j].x() + P.ny[k] * v[j].y() + P.nz[k] * v[j].z() - P.d[k];
      m.atLeast |= uint64_t{dist >= lo} << k;
      m.above |= uint64_t{dist > hi} << k;
    }
#endif
    out[j] = m;
  }
}

#if defined(BULLET_EXT_X86_DISPATCH)
__attribute__((target("avx2"))) void planeMasksAvx2(const PlaneColumns& P, const Vec3* v, int count,
                                                    double lo, double hi, PlaneBits* out) {
  const __m256d vlo = _mm256_set1_pd(lo), vhi = _mm256_set1_pd(hi);
  for (int j = 0; j < count; ++j) {
    PlaneBits m{0, 0};
    const __m256d x = _mm256_set1_pd(v[j].x()), y = _mm256_set1_pd(v[j].y()),
                  z = _mm256_set1_pd(v[j].z());
    for (int k = 0; k < P.padded; k += 4) {
      const __m256d xy = _mm256_add_pd(_mm256_mul_pd(_mm256_load_pd(P.nx + k), x),
                                       _mm256_mul_pd(_mm256_load_pd(P.ny + k), y));
      const __m256d dist = _mm256_sub_pd(
          _mm256_add_pd(xy, _mm256_mul_pd(_mm256_load_pd(P.nz + k), z)), _mm256_load_pd(P.d + k));
      m.atLeast |= static_cast<uint64_t>(_mm256_movemask_pd(_mm256_cmp_pd(dist, vlo, _CMP_GE_OQ)))
                   << k;
      m.above |= static_cast<uint64_t>(_mm256_movemask_pd(_mm256_cmp_pd(dist, vhi, _CMP_GT_OQ)))
                 << k;
    }
    out[j] = m;
  }
}
#endif

bool gPortablePlaneMasks = false;  // internal::setPlaneMaskPath

void planeMasks(const PlaneColumns& P, const Vec3* v, int count, double lo, double hi,
                PlaneBits* out) {
#if defined(BULLET_EXT_X86_DISPATCH)
  static const bool avx2 = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  if (avx2 && !gPortablePlaneMasks) return planeMasksAvx2(P, v, count, lo, hi, out);
#endif
  planeMasksPortable(P, v, count, lo, hi, out);
}

// Step 3: the face planes of both bodies as separating axes, filling the outside masks. One
// vertex at a time against all planes of the other body at once. A plane with the other body
// wholly on or outside it separates. A face whose plane no vertex of the other body crosses
// cannot meet that body (it lies in the plane, and the body strictly inside it), so only the
// faces in the masks' union are clipped: fr.facesA and fr.facesB. fr.nearB holds every face
// of B that can meet A's interior: A reaches its plane (a vertex at d ≥ -tol; an interior point
// of A on the plane would put vertices beyond it) and no plane of A has the whole face more than
// the margin pad outside.
bool smallSeparatedOrFill(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                          double tol, double pad, SmallFrames& fr) {
  const int nvA = A.numVertices(), nvB = B.numVertices();
  const int nfA = A.numFaces(), nfB = B.numFaces();
  PlaneColumns colA, colB;
  for (int i = 0; i < nfA; ++i) colA.set(i, A.planes[i].n, A.planes[i].d);
  colA.pad(nfA);
  for (int k = 0; k < nfB; ++k) {
    fr.pB[k].n = X_AB.R * B.planes[k].n;
    fr.pB[k].d = B.planes[k].d + fr.pB[k].n.dot(X_AB.p);
    colB.set(k, fr.pB[k].n, fr.pB[k].d);
  }
  colB.pad(nfB);
  // B's vertices against A's planes: bit i when not strictly inside plane i (rule B).
  uint64_t allB = lowBits(nfA), anyB = 0;
  uint64_t* farB = fr.farB;  // bit i when more than pad outside plane i
  PlaneBits bits[kSmallVertices];
  for (int j = 0; j < nvB; ++j) fr.vB[j] = X_AB * B.vertices[j];
  planeMasks(colA, fr.vB, nvB, -tol, pad, bits);
  for (int j = 0; j < nvB; ++j) {
    const PlaneBits& m = bits[j];
    fr.outB[j] = m.atLeast;
    farB[j] = m.above;
    allB &= m.atLeast;
    anyB |= m.atLeast;
  }
  if (allB) return true;
  // A's vertices against B's planes: bit k when outside plane k (rule A); separation asks
  // for every vertex on or outside.
  uint64_t allA = lowBits(nfB), anyA = 0, reachA = 0;
  planeMasks(colB, A.vertices.data(), nvA, -tol, tol, bits);
  for (int i = 0; i < nvA; ++i) {
    const PlaneBits& m = bits[i];
    fr.outA[i] = m.above;
    allA &= m.atLeast;
    anyA |= m.above;
    reachA |= m.atLeast;
  }
  if (allA) return true;
  fr.facesA = anyB;
  fr.facesB = anyA;
  fr.nearB = 0;
  for (uint64_t faces = reachA; faces; faces &= faces - 1) {
    const int k = __builtin_ctzll(faces);
    const int* idx = B.face(k);
    uint64_t all = ~uint64_t{0};
    for (int i = 0; i < B.faceSize(k); ++i) all &= farB[idx[i]];
    if (!all) fr.nearB |= uint64_t{1} << k;
  }
  return false;
}

// A side's cut edges (Tagged below): relative to the first vertex r0, P = Σ a c' n^T over its
// polygons, s = Σ n_k · (p × q) and w = Σ n_k × (q - p) over its edges p → q cut by plane k of
// the other body, and the set of those planes (derivation above smallCapsPoint).
struct SmallCut {
  Mat3 P = Mat3::Zero();
  double s = 0.0;
  Vec3 w = Vec3::Zero();
  uint64_t cut = 0;       // the other body's planes that cut an edge of this side
  bool offPlane = false;  // some cut was made off its plane (clipByPlane)
};

// Step 4: clip the faces of P in `faces` (vertices already in A's frame) by the planes in
// `planes` of the other body that their vertices lie outside of, and integrate what survives.
// Returns the faces that kept a polygon. Tagged: the cut edges are tagged with the plane that
// cut them and summed into `cut` (which needs the volume).
template <bool Tagged = false, class FacePlane, class ClipPlane, class Inside>
uint64_t smallClipFaces(const Vec3* verts, const ConvexPolyhedron& P, uint64_t faces,
                        const FacePlane* facePlanes, const uint64_t* outside, uint64_t planes,
                        const ClipPlane* clipPlanes, Inside inside, SmallFrames& fr,
                        Integrator& integ, SideSums& side, bool volume, SmallCut* cut = nullptr) {
  constexpr int kCap = 2 * kSmallFaces + 1;
  [[maybe_unused]] int8_t tagA[Tagged ? kCap : 1], tagB[Tagged ? kCap : 1];
  uint64_t kept = 0;
  for (; faces; faces &= faces - 1) {
    const int f = __builtin_ctzll(faces);
    const int* idx = P.face(f);
    const int nv = P.faceSize(f);
    // Which planes cut this face; a plane with every vertex outside removes it whole.
    uint64_t any = 0, all = ~uint64_t{0};
    for (int i = 0; i < nv; ++i) {
      any |= outside[idx[i]];
      all &= outside[idx[i]];
    }
    if (all) continue;
    any &= planes;
    Vec3* cur = fr.bufA;
    Vec3* next = fr.bufB;
    [[maybe_unused]] int8_t* tagCur = tagA;
    [[maybe_unused]] int8_t* tagNext = tagB;
    for (int i = 0; i < nv; ++i) cur[i] = verts[idx[i]];
    if constexpr (Tagged) std::fill(tagCur, tagCur + nv, int8_t{-1});
    const Vec3& n_f = planeNormal(facePlanes[f]);
    int n = nv;
    while (any && n >= 3) {
      const int k = __builtin_ctzll(any);
      any &= any - 1;
      if constexpr (Tagged) {
        n = clipByPlane<true>(cur, n, next, kCap, clipPlanes[k], inside, n_f, tagCur, tagNext,
                              static_cast<int8_t>(k), &cut->offPlane);
        std::swap(tagCur, tagNext);
      } else {
        n = clipByPlane(cur, n, next, kCap, clipPlanes[k], inside, n_f);
      }
      std::swap(cur, next);
    }
    if (n < 3) continue;
    kept |= uint64_t{1} << f;
    if constexpr (!Tagged) {
      integ.add(cur, n, n_f, side, volume);
    } else {
      // Its sums on their own, for P.
      SideSums one;
      integ.add(cur, n, n_f, one, true);
      side.S += one.S;
      side.M += one.M;
      side.ac += one.ac;
      side.area += one.area;
      cut->P += one.ac * n_f.transpose();
      // The cut edges, relative to r0.
      for (int i = 0; i < n; ++i) {
        if (tagCur[i] < 0) continue;
        const Vec3& n_k = planeNormal(clipPlanes[tagCur[i]]);
        const Vec3 p = cur[i] - integ.ref, q = cur[i + 1 < n ? i + 1 : 0] - integ.ref;
        cut->s += n_k.dot(p.cross(q));
        cut->w += n_k.cross(q - p);
        cut->cut |= uint64_t{1} << tagCur[i];
      }
    }
  }
  return kept;
}

// A's faces that can meet B's interior: B reaches their planes (fr.facesA: a vertex at
// d ≥ -tol), and no plane of B has every vertex of the face outside it (rule A, by more than
// tol).
uint64_t nearFacesA(const ConvexPolyhedron& A, const SmallFrames& fr) {
  uint64_t near = 0;
  for (uint64_t faces = fr.facesA; faces; faces &= faces - 1) {
    const int f = __builtin_ctzll(faces);
    const int* idx = A.face(f);
    uint64_t all = ~uint64_t{0};
    for (int i = 0; i < A.faceSize(f); ++i) all &= fr.outA[idx[i]];
    if (!all) near |= uint64_t{1} << f;
  }
  return near;
}

// ---------------------------------------------------------------------------------------------
// One side of two small bodies from the other's alone (with the volume), written for G_B; the
// same holds with A and B swapped (B's caps from G_A), which smallSides takes when two or more
// of A's vertices lie inside B and at most one of B's inside A. B's faces that can meet A
// (fr.nearB) are clipped by the planes of A's faces that can meet B (nearFacesA), exact when A
// and B meet (the caller's witness), or by every plane (exact). ∂O is G_B plus the caps, the
// parts of A's faces inside B. As for two boxes (boxCapsThroughOnePoint), the cone sums (V,
// ∫x dV) about a point c on every cap's plane are G_B's alone, since each cap's cone to c is
// flat; S_A = -S_B and M_A = -M_B by closure.
//
// Which planes hold caps. A cap of positive area has at least three vertices of O on its plane
// f, each one of
//   (a) a vertex of A inside B;
//   (b) a point where an edge of A crosses a face g of B, or an edge of B crosses f: on G_B,
//       where g's polygon has an edge cut by f.
// A cap with no vertex of kind (b) is a whole face of A inside B, whose vertices are all of
// kind (a). So with at most one vertex of A inside B, the caps lie on the planes that cut an
// edge of G_B (the tags of clipByPlane) and, with one such vertex v, on faces through v.
// The point c:
//   1. with one vertex v of A inside B: v;
//   2. with none: on the cutting planes, near G_B's first vertex r0 (on the one plane, on the
//      two planes' line, or where three of them meet);
// checked to lie on every cutting plane (to the tolerance). Otherwise the caller clips A's
// faces too: two or more of A's vertices inside B; planes without a common point; c farther
// from r0 than 4 √area(G_B), where the cones' sums could cancel; a cut of a nearly coplanar
// pair (edge case 2b), made at the rule's threshold off the plane, which leaves untagged
// pieces of B's edges on a cap's boundary (and the area below wrong, though V stays right); or
// a body whose faces' vertices lie off their planes by more than the tolerance
// (ConvexPolyhedron::faceFlatness, a merged hull face), since the caps are taken to lie on the
// planes.
//
// Moving the reference point. G_B is integrated about r0 as it is clipped; with d = c - r0,
// the cone of polygon i (area a_i, unit normal n_i, centroid c_i relative to r0, height
// h_i = n_i · c_i) to c has height h_i - n_i · d, so
//   V_c = Σ a_i (h_i - n_i · d) / 3 = V_0 - S_B · d / 3,
//   ∫ (x - c) dV = Σ (a_i / 4) (h_i - n_i · d) (c_i - d)
//               = F_0 - (3/4) V_0 d - (1/4) P d + (1/4) (S_B · d) d,   P = Σ a_i c_i n_i^T,
// with F_0 = ∫ (x - r0) dV about r0 (the cone sums as clipped); and ∫ (x - r0) dV = ∫ (x - c) dV
// + V_c d.
// The caps' area. About c, cap f's boundary is made of the edges of G_B cut by f (run the
// other way round) and of pieces of A's edges between two caps, which lie on lines through c
// (c is on both planes) and add nothing to ½ ∮ (x - c) × dx. So
//   area(f) = -½ n_f · Σ (p - c) × (q - c) over G_B's edges p → q cut by f,
// and with p, q relative to r0, (p - d) × (q - d) = p × q + (q - p) × d: the sums
// s = Σ n_f · (p × q) and w = Σ n_f × (q - p) give area(G_A) = -½ (s + w · d).
//
// The point c of the caps' planes (above) relative to r0, and which case gave it
// (internal::SmallCapsKind); false when there is none. `vertex` is the capped body's one
// vertex inside the other, or null for none; `planes` the capped body's planes.
template <class Plane>
bool smallCapsPoint(const Vec3* vertex, const Plane* planes, const Vec3& r0, uint64_t cut,
                    double tol, Vec3& d, int& kind) {
  if (vertex) {
    d = *vertex - r0;
    kind = 0;
  } else if (cut == 0) {
    d = Vec3::Zero();
    kind = 1;
  } else {
    // The first plane, the one least parallel to it, and the one most independent of both.
    const Plane& p1 = planes[__builtin_ctzll(cut)];
    const double r1 = -p1.signedDistance(r0);
    const uint64_t rest = cut & (cut - 1);
    if (!rest) {
      d = r1 * p1.n;
      kind = 2;
    } else {
      int k2 = -1;
      double g = 2.0;
      for (uint64_t m = rest; m; m &= m - 1) {
        const int k = __builtin_ctzll(m);
        const double gk = std::abs(p1.n.dot(planes[k].n));
        if (gk < g) {
          g = gk;
          k2 = k;
        }
      }
      const Plane& p2 = planes[k2];
      const double r2 = -p2.signedDistance(r0);
      const uint64_t third = rest & ~(uint64_t{1} << k2);
      if (!third) {
        // c = r0 + α n1 + β n2 on both planes: [1 g; g 1] [α β] = [r1 r2].
        const double g12 = p1.n.dot(p2.n), det = 1.0 - g12 * g12;
        if (!(det > 1e-12)) return false;
        d = ((r1 - g12 * r2) / det) * p1.n + ((r2 - g12 * r1) / det) * p2.n;
        kind = 3;
      } else {
        const Vec3 n12 = p1.n.cross(p2.n);
        int k3 = -1;
        double best = 0.0;
        for (uint64_t m = third; m; m &= m - 1) {
          const int k = __builtin_ctzll(m);
          const double t = std::abs(n12.dot(planes[k].n));
          if (t > best) {
            best = t;
            k3 = k;
          }
        }
        if (!(best > 1e-6)) return false;
        const Plane& p3 = planes[k3];
        const double r3 = -p3.signedDistance(r0);
        const double det = n12.dot(p3.n);
        d = (r1 * p2.n.cross(p3.n) + r2 * p3.n.cross(p1.n) + r3 * n12) / det;
        kind = 4;
      }
    }
  }
  // On every cutting plane.
  const Vec3 c = r0 + d;
  for (uint64_t m = cut; m; m &= m - 1)
    if (!(std::abs(planes[__builtin_ctzll(m)].signedDistance(c)) <= tol)) return false;
  return true;
}

// Calls of two small bodies on this thread that took one side from closure, by the side (A's
// caps, B's caps) and the case that gave c (internal::smallOneSidedCount), and the switch of
// that path.
thread_local long tSmallOneSided[2][5] = {};
bool gSmallOneSidedPath = true;

// The capped body's side from the clipped one's (`clipped`, with its cut edges `cut`), moving
// the reference point to c; false, with nothing changed, when there is no c.
// `planes` are the capped body's planes in A.
template <class Plane>
bool smallOneSided(const Vec3* vertex, const Plane* planes, double tol, const SmallCut& cut,
                   Integrator& integ, const SideSums& clipped, SideSums& capped, bool capsOnB) {
  if (!integ.haveRef) return false;
  // Cuts off their planes (nearly coplanar faces, edge case 2b) leave pieces of the clipped
  // body's edges on the caps' boundary that the area formula does not see.
  if (cut.offPlane) return false;
  Vec3 d;
  int kind = 0;
  if (!smallCapsPoint(vertex, planes, integ.ref, cut.cut, tol, d, kind)) return false;
  // c near O (a guard against the cones' sums cancelling, not a bound on the error).
  if (!(d.squaredNorm() <= 16.0 * clipped.area)) return false;
  const double V0 = integ.V, Sd = clipped.S.dot(d);
  const double Vc = V0 - Sd / 3.0;
  const Vec3 Fc = integ.firstMoment - (0.75 * V0) * d - 0.25 * (cut.P * d) + (0.25 * Sd) * d;
  integ.V = Vc;
  integ.firstMoment = Fc + Vc * d;
  capped.S = -clipped.S;
  capped.M = -clipped.M;
  capped.area = std::max(-0.5 * (cut.s + cut.w.dot(d)), 0.0);
  ++tSmallOneSided[capsOnB][kind];
  return true;
}

// The one vertex i with mask[i] == 0, -1 for none, -2 for two or more.
int onlyZero(const uint64_t* mask, int n) {
  int only = -1;
  for (int i = 0; i < n && only != -2; ++i)
    if (!mask[i]) only = only == -1 ? i : -2;
  return only;
}

// Steps 4-5 with the volume, restricted (`restricted`: to the planes of faces that can meet the
// other body, exact when A and B meet) or not. With at most one vertex of A inside B, G_B first
// and G_A from closure when the caps' planes meet in a point; else, with at most one vertex of B
// inside A, G_A first and G_B from closure; else, or when the planes have no common point, both
// sides clipped. False when no face of A keeps a polygon while B crosses A's planes: then O has
// no interior.
bool smallSides(const ConvexPolyhedron& A, const ConvexPolyhedron& B, double tol, bool restricted,
                SmallFrames& fr, Integrator& integ, SideSums& sideA, SideSums& sideB) {
  constexpr uint64_t kEvery = ~uint64_t{0};
  const uint64_t planesB = restricted ? fr.nearB : kEvery;
  // Both bodies' faces flat (the caps are taken to lie on the planes: a face whose vertices are
  // off its plane, a merged hull face, leaves ∂O open by that much, and V then moves with the
  // reference point; the order below, A's side first, keeps it where it was).
  const bool closure = gSmallOneSidedPath && A.faceFlatness <= tol && B.faceFlatness <= tol;
  // Vertices inside the other body (with the tolerance, or B's with the margin: a vertex
  // counted that is not inside only forgoes the closure, or becomes c, where the check that c
  // lies on every cutting plane still decides). With two or more the caps' planes have no
  // common point (each face through one and not the other has an edge cut).
  const int insideA = closure ? onlyZero(fr.outA, A.numVertices()) : -2;
  if (insideA != -2) {
    SmallCut cut;
    const uint64_t planesA = restricted ? nearFacesA(A, fr) : kEvery;
    smallClipFaces<true>(fr.vB, B, fr.facesB & fr.nearB, fr.pB, fr.outB, planesA, A.planes.data(),
                         InsideB{tol}, fr, integ, sideB, true, &cut);
    const Vec3* vertex = insideA >= 0 ? &A.vertices[insideA] : nullptr;
    if (smallOneSided(vertex, A.planes.data(), tol, cut, integ, sideB, sideA, false)) return true;
    if (!cut.offPlane) {
      const uint64_t keptA =
          smallClipFaces(A.vertices.data(), A, fr.facesA, A.planes.data(), fr.outA, planesB, fr.pB,
                         InsideA{tol}, fr, integ, sideA, true);
      return keptA != 0 || fr.facesA == 0;
    }
    // A nearly shared face (edge case 2b): its split between the bodies leaves ∂O open by
    // round-off-sized gaps, so V moves with the reference point; A's side first, as below, puts
    // it on A's face, where the gaps' cones are flattest (a cube inside another, top faces
    // 1e-11 rad apart: V 0.00799994 for 0.008 with the reference point on B's side).
    integ = Integrator{};
    sideB = SideSums{};
  }
  const int insideB = closure ? onlyZero(fr.farB, B.numVertices()) : -2;
  uint64_t keptA;
  if (insideB != -2) {
    SmallCut cut;
    keptA =
        smallClipFaces<true>(A.vertices.data(), A, fr.facesA & nearFacesA(A, fr), A.planes.data(),
                             fr.outA, planesB, fr.pB, InsideA{tol}, fr, integ, sideA, true, &cut);
    const Vec3* vertex = insideB >= 0 ? &fr.vB[insideB] : nullptr;
    if (smallOneSided(vertex, fr.pB, tol, cut, integ, sideA, sideB, true)) return true;
  } else {
    keptA = smallClipFaces(A.vertices.data(), A, fr.facesA, A.planes.data(), fr.outA, planesB,
                           fr.pB, InsideA{tol}, fr, integ, sideA, true);
  }
  // B's faces by the planes of A's faces that kept a polygon (rule A keeps every face meeting
  // B; extra planes of A never cut B ∩ A).
  if (restricted && keptA == 0 && fr.facesA != 0) return false;
  smallClipFaces(fr.vB, B, fr.facesB, fr.pB, fr.outB, restricted ? keptA : kEvery, A.planes.data(),
                 InsideB{tol}, fr, integ, sideB, true);
  return true;
}

// Steps 3-5 for two small bodies. When A and B meet (O has an interior point z), only the planes
// of faces that meet the other body cut it: a point y of A outside B is cut off by the plane of
// a face of B that meets A, since the segment from z to y leaves B through one. So with the
// volume A's faces are clipped by the planes of fr.nearB (a superset, with a margin), and B's
// faces by the planes of A's faces that kept a polygon (rule A keeps every face meeting B;
// extra planes of A never cut B ∩ A). No face of A kept while B crosses A's planes means O
// has no interior. Step 5, the witness: the centroid of O strictly inside both bodies proves
// that they meet, hence that the restricted sums are exact; failing that (bodies apart with no
// separating face plane, or an O thinner than the tolerance), every face is clipped by every
// plane its vertices lie outside of.
// Box-and-small-body calls that clipped the box's side too (internal::boxSmallBothSidesCount).
std::atomic<long> gBoxSmallBothSides{0};
bool boxSmallOneSided(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const SmallFrames& fr,
                      double tol, double m, Integrator& integ, SideSums& sideA, SideSums& sideB);
bool smallBoxOneSided(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                      const SmallFrames& fr, double tol, double m, Integrator& integ,
                      SideSums& sideA, SideSums& sideB);

Overlap3 smallOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                      const OverlapQuery3& query, double tol) {
  Overlap3 out;
  SmallFrames fr;
  const double pad = kCullPad * std::max(A.size, B.size);
  if (smallSeparatedOrFill(A, B, X_AB, tol, pad, fr)) return out;
  constexpr uint64_t kEvery = ~uint64_t{0};
  Integrator integ;
  SideSums sideA, sideB;
  if (!query.volume) {
    smallClipFaces(fr.vB, B, fr.facesB, fr.pB, fr.outB, kEvery, A.planes.data(), InsideB{tol}, fr,
                   integ, sideB, false);
    return finishOverlap(A, B, query, integ, sideA, sideB);
  }
  // One box: the other body's faces clipped by the box's axis-aligned planes, and the box's
  // side from closure when O comes near at most one face of the box per axis.
  if ((A.isBox && boxSmallOneSided(A, B, fr, tol, pad, integ, sideA, sideB)) ||
      (B.isBox && smallBoxOneSided(A, B, X_AB, fr, tol, pad, integ, sideA, sideB))) {
    return finishOverlap(A, B, query, integ, sideA, sideB);
  }
  if (A.isBox || B.isBox) gBoxSmallBothSides.fetch_add(1, std::memory_order_relaxed);
  // Restricted to the faces that can meet the other body (exact when A and B meet), then,
  // without a witness, every face and plane.
  if (!smallSides(A, B, tol, true, fr, integ, sideA, sideB)) return out;
  if (!(integ.V > kTouchingVolume * std::min(A.volume, B.volume))) return out;
  const Vec3 c = integ.ref + integ.firstMoment / integ.V;
  if (!(strictlyInside(A, c, tol) && strictlyInside(B, X_AB.inverse() * c, tol))) {
    integ = Integrator{};
    sideA = sideB = SideSums{};
    smallSides(A, B, tol, false, fr, integ, sideA, sideB);
  }
  return finishOverlap(A, B, query, integ, sideA, sideB);
}

// ---------------------------------------------------------------------------------------------
// Two boxes (ConvexPolyhedron::isBox). In its own frame a box's face f (axis f/2, side f%2) has
// the plane distance d = ±x_{f/2} - h_{f/2}, one subtraction. So each body's faces are clipped in
// the other body's frame: B's faces in A by A's planes, A's faces in B by B's planes, with the
// same inside rules as the general path. The sums of A's side, taken in B about the same
// reference point, are rotated back into A (heights and areas do not change).
struct BoxPlane {
  int axis;
  double sign, h;
  double signedDistance(const Vec3& x) const { return sign * x[axis] - h; }
};

BoxPlane boxPlane(int f, const Vec3& h) {
  return {f >> 1, (f & 1) ? 1.0 : -1.0, h[f >> 1]};
}
Vec3 planeNormal(const BoxPlane& p) { return p.sign * Vec3::Unit(p.axis); }

// Bit f set when v lies outside box face f by the rule `inside`.
template <class Inside>
uint32_t boxOutsideMask(const Vec3& v, const Vec3& h, Inside inside) {
  uint32_t m = 0;
  for (int i = 0; i < 3; ++i) {
    if (!inside(-v[i] - h[i])) m |= 1u << (2 * i);
    if (!inside(v[i] - h[i])) m |= 2u << (2 * i);
  }
  return m;
}

// A box's corners in another box's frame Q, c ± u0 ± u1 ± u2 by the bits of i (makeBox's
// order), with their outside masks against Q's faces (boxOutsideMask) and the masks'
// intersection and union. Both paths below add and compare in the same order as
// boxOutsideMask does, so they give the same coordinates and bits (test_overlap3d).
struct BoxCorners {
  alignas(32) double x[3][8];  // coordinate j of corner i
  uint32_t out[8];
  uint32_t all, any;
  Vec3 vertex(int i) const { return Vec3(x[0][i], x[1][i], x[2][i]); }
};

template <class Inside>
void boxCornersPortable(const Vec3& c, const Vec3* u, const Vec3& h, Inside inside, BoxCorners& k) {
  k.all = 0x3f;
  k.any = 0;
  for (int i = 0; i < 8; ++i) {
    const Vec3 v = c + ((i & 1) ? u[0] : Vec3(-u[0])) + ((i & 2) ? u[1] : Vec3(-u[1])) +
                   ((i & 4) ? u[2] : Vec3(-u[2]));
    for (int j = 0; j < 3; ++j) k.x[j][i] = v[j];
    k.out[i] = boxOutsideMask(v, h, inside);
    k.all &= k.out[i];
    k.any |= k.out[i];
  }
}

#if defined(BULLET_EXT_X86_DISPATCH)
// Byte i of kSpreadBits[b] is bit i of b: one face's set of outside corners turned into one
// bit in each corner's byte.
struct SpreadBits {
  uint64_t v[256];
  constexpr SpreadBits() : v() {
    for (int b = 0; b < 256; ++b)
      for (int i = 0; i < 8; ++i) v[b] |= uint64_t((b >> i) & 1) << (8 * i);
  }
};
constexpr SpreadBits kSpreadBits;

// Four corners at a time: corners 0-3 take -u2 and 4-7 +u2. The face distances are
// -x - h and x - h, as in boxOutsideMask; a corner is outside unless the rule's comparison
// holds (so NaN counts as outside, as there).
template <class Inside>
__attribute__((target("avx2"))) void boxCornersAvx2(const Vec3& c, const Vec3* u, const Vec3& h,
                                                    Inside inside, BoxCorners& k) {
  constexpr bool ruleB = std::is_same<Inside, InsideB>::value;
  const __m256d bound = _mm256_set1_pd(ruleB ? -inside.tol : inside.tol);
  const __m256d s0 = _mm256_setr_pd(-1, 1, -1, 1), s1 = _mm256_setr_pd(-1, -1, 1, 1);
  const __m256d sign = _mm256_set1_pd(-0.0);
  uint32_t faceSet[6];  // bit i: corner i outside face f
  for (int j = 0; j < 3; ++j) {
    const __m256d base = _mm256_add_pd(
        _mm256_add_pd(_mm256_set1_pd(c[j]), _mm256_mul_pd(s0, _mm256_set1_pd(u[0][j]))),
        _mm256_mul_pd(s1, _mm256_set1_pd(u[1][j])));
    const __m256d u2 = _mm256_set1_pd(u[2][j]), hj = _mm256_set1_pd(h[j]);
    const __m256d lo = _mm256_sub_pd(base, u2), hi = _mm256_add_pd(base, u2);
    _mm256_store_pd(k.x[j], lo);
    _mm256_store_pd(k.x[j] + 4, hi);
    const __m256d mLo = _mm256_sub_pd(_mm256_xor_pd(lo, sign), hj),
                  mHi = _mm256_sub_pd(_mm256_xor_pd(hi, sign), hj);
    const __m256d pLo = _mm256_sub_pd(lo, hj), pHi = _mm256_sub_pd(hi, hj);
    __m256d oMLo, oMHi, oPLo, oPHi;
    if (ruleB) {
      oMLo = _mm256_cmp_pd(mLo, bound, _CMP_NLT_UQ);
      oMHi = _mm256_cmp_pd(mHi, bound, _CMP_NLT_UQ);
      oPLo = _mm256_cmp_pd(pLo, bound, _CMP_NLT_UQ);
      oPHi = _mm256_cmp_pd(pHi, bound, _CMP_NLT_UQ);
    } else {
      oMLo = _mm256_cmp_pd(mLo, bound, _CMP_NLE_UQ);
      oMHi = _mm256_cmp_pd(mHi, bound, _CMP_NLE_UQ);
      oPLo = _mm256_cmp_pd(pLo, bound, _CMP_NLE_UQ);
      oPHi = _mm256_cmp_pd(pHi, bound, _CMP_NLE_UQ);
    }
    faceSet[2 * j] = static_cast<uint32_t>(_mm256_movemask_pd(oMLo)) |
                     static_cast<uint32_t>(_mm256_movemask_pd(oMHi)) << 4;
    faceSet[2 * j + 1] = static_cast<uint32_t>(_mm256_movemask_pd(oPLo)) |
                         static_cast<uint32_t>(_mm256_movemask_pd(oPHi)) << 4;
  }
  uint64_t bytes = 0;
  k.all = k.any = 0;
  for (int f = 0; f < 6; ++f) {
    bytes |= kSpreadBits.v[faceSet[f]] << f;
    k.all |= uint32_t{faceSet[f] == 0xff} << f;
    k.any |= uint32_t{faceSet[f] != 0} << f;
  }
  for (int i = 0; i < 8; ++i) k.out[i] = static_cast<uint32_t>(bytes >> (8 * i)) & 0x3f;
}
#endif

template <class Inside>
void boxCorners(const Vec3& c, const Vec3* u, const Vec3& h, Inside inside, BoxCorners& k) {
#if defined(BULLET_EXT_X86_DISPATCH)
  static const bool avx2 = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  if (avx2 && !gPortablePlaneMasks) return boxCornersAvx2(c, u, h, inside, k);
#endif
  boxCornersPortable(c, u, h, inside, k);
}

// The polygons of G_B for two boxes, kept until the reference point is chosen.
struct BoxPolygons {
  static constexpr int kCap = 4 + 6 + 1;  // a quad gains at most one vertex per plane
  int count = 0;
  int size[6];
  Vec3 normal[6];
  Vec3 v[6][kCap];
};

// Clip the faces of box P in `faces` (its corners in the other box Q's frame, with their
// outside masks against Q's faces) by Q's planes into `polys`; R_QP turns P's face normals
// into Q.
template <class Inside>
void boxClipFaces(const ConvexPolyhedron& P, uint32_t faces, const BoxCorners& corners,
                  const Mat3& R_QP, const Vec3& hQ, Inside inside, BoxPolygons& polys) {
  const uint32_t* out = corners.out;
  Vec3 buf[BoxPolygons::kCap];
  for (; faces; faces &= faces - 1) {
    const int f = __builtin_ctz(faces);
    const int* idx = P.face(f);
    uint32_t any = 0, all = 0x3f;
    for (int i = 0; i < 4; ++i) {
      any |= out[idx[i]];
      all &= out[idx[i]];
    }
    if (all) continue;
    // Clip back and forth between the output slot and buf, ending in the slot when every
    // plane clips: start in buf for an odd number of planes (the parity of the 6-bit set
    // `any`, by a table of nibble parities: the portable build has no popcount instruction).
    Vec3* slot = polys.v[polys.count];
    const bool odd = (0x6996u >> ((any ^ (any >> 4)) & 15u)) & 1u;
    Vec3* cur = odd ? buf : slot;
    Vec3* next = odd ? slot : buf;
    for (int i = 0; i < 4; ++i) cur[i] = corners.vertex(idx[i]);
    const Vec3 normal = ((f & 1) ? 1.0 : -1.0) * R_QP.col(f >> 1);
    int n = 4;
    while (any && n >= 3) {
      const int k = __builtin_ctz(any);
      any &= any - 1;
      n = clipByPlane(cur, n, next, BoxPolygons::kCap, boxPlane(k, hQ), inside, normal);
      std::swap(cur, next);
    }
    if (n < 3) continue;
    if (cur != slot) std::copy(cur, cur + n, slot);
    polys.size[polys.count] = n;
    polys.normal[polys.count] = normal;
    ++polys.count;
  }
}

void integrate(const BoxPolygons& polys, Integrator& integ, SideSums& side, bool volume) {
  for (int i = 0; i < polys.count; ++i)
    integ.add(polys.v[i], polys.size[i], polys.normal[i], side, volume);
}

// Two-box calls that clipped both sides (internal::boxBothSidesCount).
std::atomic<long> gBoxBothSides{0};
// Two-box calls on this thread whose overlap was a tetrahedron (internal::boxTetraCount): per
// thread, because this path takes many calls and a shared counter would bounce between the
// threads of a parallel force stage. And the switch of that path (internal::setBoxTetraPath).
thread_local long tBoxTetra[3] = {0, 0, 0};
bool gBoxTetraPath = true;

// The point c where the planes of a box Q that O comes near meet (Q's frame), from O's extent
// [lo, hi] over one side's polygons and Q's vertices inside the other body (`insideQ`, vertex
// i ± h by its bits as in makeBox); capped[i] when O comes near a plane of axis i. False when
// some axis comes near both planes. For an axis near neither plane c_i is the middle of O's
// extent, which keeps c near O.
bool capsPoint(Vec3 lo, Vec3 hi, uint32_t insideQ, const Vec3& hQ, double m, Vec3& c,
               bool* capped) {
  for (; insideQ; insideQ &= insideQ - 1) {
    const int i = __builtin_ctz(insideQ);
    const Vec3 x((i & 1) ? hQ.x() : -hQ.x(), (i & 2) ? hQ.y() : -hQ.y(),
                 (i & 4) ? hQ.z() : -hQ.z());
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  for (int i = 0; i < 3; ++i) {
    const bool plus = hi[i] > hQ[i] - m, minus = lo[i] < -hQ[i] + m;
    if (plus && minus) return false;
    capped[i] = plus || minus;
    c[i] = plus ? hQ[i] : minus ? -hQ[i] : 0.5 * (lo[i] + hi[i]);
  }
  return true;
}

// Bit i when vertex i of a box (numbered as in makeBox) lies inside the other body: its
// outside mask against that body's planes is empty.
template <class Mask>
uint32_t boxVerticesInside(const Mask* out) {
  uint32_t inside = 0;
  for (int i = 0; i < 8; ++i) inside |= uint32_t{out[i] == 0} << i;
  return inside;
}

// The caps' area: |S_i| on the face of each capped axis.
double capArea(const Vec3& S, const bool* capped) {
  double a = 0.0;
  for (int i = 0; i < 3; ++i) a += capped[i] ? std::abs(S[i]) : 0.0;
  return a;
}

// G_A of two boxes from G_B alone, when it lies on at most one face of A per axis.
// ∂O is G_B plus the caps: the parts of A's faces inside B, each on a plane of A. The cone
// sums (V, ∫x dV) take every polygon's cone to the reference point, and a cap whose plane
// holds the reference point has a flat cone: it adds nothing. A cap of positive area has
// vertices of O on its plane, so when, for each axis i, O's vertices do not come near both
// planes x_i = ±h_i, the caps lie on at most one plane per axis. Those planes meet in a point
// c (c_i = ±h_i, and for an axis whose planes O comes near neither, any value: the middle of
// O's extent keeps c near O), and with the reference point at c the cone sums of G_B alone
// are those of ∂O. O's vertices are G_B's and A's vertices inside B: every other vertex of O
// (B's inside A, B's edges through A's faces, A's edges through B's faces) is a vertex of
// G_B. The margin m only makes "near" generous; an axis wrongly called near costs nothing,
// since the caps on its other plane are still empty.
// The area sums follow by closure (∂O is closed: S_A = -S_B, and about any point
// M_A = -M_B), and the caps on the face of axis i have area |S_B,i|.
// Returns false (nothing written) when some axis comes near both planes.
bool boxCapsThroughOnePoint(const BoxPolygons& polys, const uint32_t* outA, const Vec3& hA,
                            double m, Integrator& integ, SideSums& sideA, SideSums& sideB) {
  if (polys.count == 0) return false;
  Vec3 lo = polys.v[0][0], hi = lo;
  for (int i = 0; i < polys.count; ++i) {
    for (int j = 0; j < polys.size[i]; ++j) {
      lo = lo.cwiseMin(polys.v[i][j]);
      hi = hi.cwiseMax(polys.v[i][j]);
    }
  }
  const uint32_t insideA = boxVerticesInside(outA);
  Vec3 c;
  bool capped[3];
  if (!capsPoint(lo, hi, insideA, hA, m, c, capped)) return false;
  integ.haveRef = true;
  integ.ref = c;
  integrate(polys, integ, sideB, true);
  sideA.S = -sideB.S;
  sideA.M = -sideB.M;
  sideA.area = capArea(sideB.S, capped);
  return true;
}

// A box Q and a small body P, in Q's frame. P's faces whose planes Q crosses, clipped by the
// box planes their vertices lie outside of (each a subtraction), are P's side of ∂O exactly.
// As for two boxes (boxCapsThroughOnePoint), when O's vertices (those polygons' and Q's
// vertices inside P) come near at most one face of Q per axis, the reference point c where
// those planes meet makes the polygons' cone sums those of ∂O, and Q's side follows by
// closure. Returns false, with nothing written, otherwise (and when the side is empty: Q
// inside P, or apart).
struct SmallBoxSide {
  // The polygons one after another: at most Σ face sizes (2 E) plus one vertex per clip.
  static constexpr int kFlat = 2 * (kSmallVertices + kSmallFaces) + 6 * kSmallFaces;
  Vec3 v[kFlat];
  int first[kSmallFaces + 1];
  int face[kSmallFaces];
  int count = 0;
};

template <class Mask, class Inside>
bool smallSideInBox(const ConvexPolyhedron& P, uint64_t faces, const Vec3* v, const Mask* out,
                    const Vec3& hQ, Inside inside, uint32_t insideQ, double m, SmallBoxSide& side,
                    Vec3& c, bool* capped) {
  constexpr int kClip = kSmallFaces + 6 + 1;
  Vec3 bufA[kClip], bufB[kClip];
  int used = 0;
  for (; faces; faces &= faces - 1) {
    const int f = __builtin_ctzll(faces);
    const int* idx = P.face(f);
    const int nv = P.faceSize(f);
    uint64_t any = 0, all = 0x3f;
    for (int i = 0; i < nv; ++i) {
      any |= out[idx[i]];
      all &= out[idx[i]];
    }
    if (all) continue;
    Vec3* cur = bufA;
    Vec3* next = bufB;
    for (int i = 0; i < nv; ++i) cur[i] = v[idx[i]];
    int n = nv;
    for (any &= 0x3f; any && n >= 3; any &= any - 1) {
      n = clipByPlane(cur, n, next, kClip, boxPlane(__builtin_ctzll(any), hQ), inside,
                      Vec3::Zero());
      std::swap(cur, next);
    }
    if (n < 3) continue;
    if (used + n > SmallBoxSide::kFlat) return false;
    std::copy(cur, cur + n, side.v + used);
    side.first[side.count] = used;
    side.face[side.count++] = f;
    used += n;
  }
  if (side.count == 0) return false;
  side.first[side.count] = used;
  // O's extent along Q's axes.
  Vec3 lo = side.v[0], hi = side.v[0];
  for (int i = 1; i < used; ++i) {
    lo = lo.cwiseMin(side.v[i]);
    hi = hi.cwiseMax(side.v[i]);
  }
  return capsPoint(lo, hi, insideQ, hQ, m, c, capped);
}

// A a box: B's faces in A's frame (smallSeparatedOrFill's vB, outB, pB).
bool boxSmallOneSided(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const SmallFrames& fr,
                      double tol, double m, Integrator& integ, SideSums& sideA, SideSums& sideB) {
  const uint32_t insideA = boxVerticesInside(fr.outA);
  SmallBoxSide side;
  Vec3 c;
  bool capped[3];
  if (!smallSideInBox(B, fr.facesB, fr.vB, fr.outB, A.boxHalfExtents, InsideB{tol}, insideA, m,
                      side, c, capped)) {
    return false;
  }
  integ.haveRef = true;
  integ.ref = c;
  for (int k = 0; k < side.count; ++k) {
    integ.add(side.v + side.first[k], side.first[k + 1] - side.first[k], fr.pB[side.face[k]].n,
              sideB, true);
  }
  sideA.S = -sideB.S;
  sideA.M = -sideB.M;
  sideA.area = capArea(sideB.S, capped);
  return true;
}

// B a box: the mirror image, A's faces clipped in B's frame (rule A) and the sums turned into
// A's frame about the same point (heights and areas do not change).
bool smallBoxOneSided(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                      const SmallFrames& fr, double tol, double m, Integrator& integ,
                      SideSums& sideA, SideSums& sideB) {
  const Mat3& R = X_AB.R;
  const Mat3 Rt = R.transpose();
  const Vec3 p_BAo = -(Rt * X_AB.p);
  const Vec3& hB = B.boxHalfExtents;
  Vec3 vA[kSmallVertices];
  uint32_t out[kSmallVertices];
  for (int i = 0; i < A.numVertices(); ++i) {
    vA[i] = Rt * A.vertices[i] + p_BAo;
    out[i] = boxOutsideMask(vA[i], hB, InsideA{tol});
  }
  const uint32_t insideB = boxVerticesInside(fr.outB);
  SmallBoxSide side;
  Vec3 c;
  bool capped[3];
  if (!smallSideInBox(A, fr.facesA, vA, out, hB, InsideA{tol}, insideB, m, side, c, capped)) {
    return false;
  }
  Integrator integB;
  integB.haveRef = true;
  integB.ref = c;
  SideSums sideA_B;
  for (int k = 0; k < side.count; ++k) {
    integB.add(side.v + side.first[k], side.first[k + 1] - side.first[k],
               Rt * A.planes[side.face[k]].n, sideA_B, true);
  }
  integ.haveRef = true;
  integ.ref = X_AB * c;
  integ.V = integB.V;
  integ.firstMoment = R * integB.firstMoment;
  sideA.S = R * sideA_B.S;
  sideA.M = R * sideA_B.M;
  sideA.ac = R * sideA_B.ac;
  sideA.area = sideA_B.area;
  sideB.S = -sideA.S;
  sideB.M = -sideA.M;
  sideB.area = capArea(sideA_B.S, capped);
  return true;
}

// u · (v × w) in scalars (Eigen's packet form writes the cross product one coordinate at a
// time and reads it back two at a time, which defeats store-to-load forwarding).
double tripleProduct(const Vec3& u, const Vec3& v, const Vec3& w) {
  return u.x() * (v.y() * w.z() - v.z() * w.y()) + u.y() * (v.z() * w.x() - v.x() * w.z()) +
         u.z() * (v.x() * w.y() - v.y() * w.x());
}

// ---------------------------------------------------------------------------------------------
// Two boxes whose overlap is a tetrahedron: most shallow contacts, a corner of one box through
// a face of the other, or an edge of each across an edge of the other. Four face planes, three
// of one box and one of the other or two of each, meet three at a time in four points w_0..w_3;
// let T be their hull, face m the triangle opposite w_m. O lies inside all four planes. When
// every w_i lies strictly inside every face plane of both boxes (so in O), each plane holds a
// face of T with the fourth point strictly on its inner side: T is the intersection of the
// four half-spaces, which holds O, and O holds T (O is convex). So O = T, and a guess of the
// four planes from the corners' masks, checked this way, replaces the clipping; a guess that
// fails its check costs a few products, and the clipping decides.
// Sums of T about w_0, with d_i = w_i - w_0: V = |d_1 · (d_2 × d_3)| / 6, ∫ (x - w_0) dV =
// V (d_1 + d_2 + d_3) / 4; face m, of centroid c_m and outward unit normal n_m (its plane's), has
// area a_m = |n_m · ((y - x) × (z - x))| / 2 over its corners x, y, z, S_m = a_m n_m and moment
// (c_m - w_0) × S_m about w_0.
struct BoxTetra {
  Vec3 w[4];    // in A
  Vec3 n[4];    // outward normal of face m (opposite w_m), in A
  bool onA[4];  // face m lies on A
};

// x lies inside every face of the box h except those in `skip` (bits) by more than tol: B's
// rule (boxOutsideMask) sets no other bit.
bool strictlyInBox(const Vec3& x, const Vec3& h, uint32_t skip, double tol) {
  return !(boxOutsideMask(x, h, InsideB{tol}) & ~skip);
}

// Corner p of box P lies inside box Q and its three neighbours p ^ 1, p ^ 2, p ^ 4 lie
// beyond face k of Q: w_0 = p, and w_{1+j} where the edge towards p ^ (1 << j) crosses face k
// (all in Q's frame). Face 0 lies on Q's face k; face 1+j on P's face of axis j through p.
bool cornerTetra(const BoxCorners& c, int p, const Vec3& hQ, double tol, Vec3* w, int& k) {
  const Vec3 x = c.vertex(p);
  // A's rule counts a corner within tol outside as inside; the certificate needs it strictly in.
  if (!strictlyInBox(x, hQ, 0, tol)) return false;
  w[0] = x;
  // Of the faces all three neighbours lie beyond, the one whose crossings lie inside the others.
  for (uint32_t m = c.out[p ^ 1] & c.out[p ^ 2] & c.out[p ^ 4]; m; m &= m - 1) {
    k = __builtin_ctz(m);
    const double dp = boxPlane(k, hQ).signedDistance(x);
    bool in = true;
    for (int j = 0; j < 3 && in; ++j) {
      const Vec3 y = c.vertex(p ^ (1 << j));
      const double dy = boxPlane(k, hQ).signedDistance(y);
      w[1 + j] = x + (dp / (dp - dy)) * (y - x);
      in = dy > 0.0 && strictlyInBox(w[1 + j], hQ, 1u << k, tol);
    }
    if (in) return true;
  }
  return false;
}

// The point where edge x → y crosses box face f, if x lies beyond it and y inside by more
// than tol (either way round), and the point lies inside the box's other faces by tol.
bool edgeCrossesFace(const Vec3& x, const Vec3& y, int f, const Vec3& h, double tol, Vec3& z) {
  const double dx = boxPlane(f, h).signedDistance(x), dy = boxPlane(f, h).signedDistance(y);
  if (!((dx > 0.0 && dy < -tol) || (dy > 0.0 && dx < -tol))) return false;
  z = x + (dx / (dx - dy)) * (y - x);
  return strictlyInBox(z, h, 1u << f, tol);
}

// Edge e0 → e1 of B, along B's axis b, enters A through face k1 and leaves through face k2 of
// another axis, at w_0 and w_1 (e0 lies beyond k1 and e1 does not, e1 beyond k2 and e0 does
// not). A's edge where k1 and k2 meet crosses B's faces f1 and f2 through B's edge at w_2 and
// w_3. Faces: 0 on k2, 1 on k1, 2 on f2, 3 on f1.
bool edgeTetra(const BoxCorners& cB, const BoxCorners& cA, const Pose3& X_AB, const Vec3& hA,
               const Vec3& hB, double tol, BoxTetra& t) {
  for (int b = 0; b < 3; ++b) {
    for (int e0 = 0; e0 < 8; ++e0) {
      // Each edge once, from its corner on the minus side of axis b (entering through k1 one way
      // is leaving through it the other way: the same tetrahedron).
      if (e0 >> b & 1) continue;
      const int e1 = e0 | (1 << b);
      // One face of A beyond each end and not the other.
      const uint32_t only0 = cB.out[e0] & ~cB.out[e1], only1 = cB.out[e1] & ~cB.out[e0];
      if (!only0 || !only1) continue;
      const Vec3 x0 = cB.vertex(e0), x1 = cB.vertex(e1);
      // The faces where the edge enters and leaves A: of those each end lies beyond, the one
      // whose crossing lies inside A's other faces; they are on two different axes.
      int k1 = -1, k2 = -1;
      for (uint32_t m = only0; m && k1 < 0; m &= m - 1)
        if (edgeCrossesFace(x0, x1, __builtin_ctz(m), hA, tol, t.w[0])) k1 = __builtin_ctz(m);
      if (k1 < 0) continue;
      for (uint32_t m = only1; m && k2 < 0; m &= m - 1)
        if (edgeCrossesFace(x0, x1, __builtin_ctz(m), hA, tol, t.w[1])) k2 = __builtin_ctz(m);
      if (k2 < 0 || (k1 >> 1) == (k2 >> 1)) continue;
      // A's edge on k1 and k2: its corners u, v differ along the third axis a.
      const int a1 = k1 >> 1, a2 = k2 >> 1, a = 3 - a1 - a2;
      const int u = ((k1 & 1) << a1) | ((k2 & 1) << a2), v = u | (1 << a);
      // B's faces through its edge: the other two axes, on e0's sides.
      const int b1 = (b + 1) % 3, b2 = (b + 2) % 3;
      const int f1 = 2 * b1 + (e0 >> b1 & 1), f2 = 2 * b2 + (e0 >> b2 & 1);
      Vec3 q1, q2;
      if (!edgeCrossesFace(cA.vertex(u), cA.vertex(v), f1, hB, tol, q1)) continue;
      if (!edgeCrossesFace(cA.vertex(u), cA.vertex(v), f2, hB, tol, q2)) continue;
      t.w[2] = X_AB * q1;
      t.w[3] = X_AB * q2;
      t.n[0] = ((k2 & 1) ? 1.0 : -1.0) * Vec3::Unit(a2);
      t.n[1] = ((k1 & 1) ? 1.0 : -1.0) * Vec3::Unit(a1);
      t.n[2] = ((f2 & 1) ? 1.0 : -1.0) * X_AB.R.col(b2);
      t.n[3] = ((f1 & 1) ? 1.0 : -1.0) * X_AB.R.col(b1);
      t.onA[0] = t.onA[1] = true;
      t.onA[2] = t.onA[3] = false;
      return true;
    }
  }
  return false;
}

// Which tetrahedron, if any: B's corner in A, A's corner in B, or two edges (the cases above,
// numbered as internal::BoxTetraKind), or -1.
int boxTetra(const BoxCorners& cB, const BoxCorners& cA, const Pose3& X_AB, const Vec3& hA,
             const Vec3& hB, double tol, BoxTetra& t) {
  const uint32_t insideB = boxVerticesInside(cB.out), insideA = boxVerticesInside(cA.out);
  if (!insideA && !insideB) return edgeTetra(cB, cA, X_AB, hA, hB, tol, t) ? 2 : -1;
  // One corner of B in A (found in A's frame), or one of A in B (in B's frame, turned into A's).
  if (insideA && insideB) return -1;
  const bool cornerOfB = insideB != 0;
  const uint32_t inside = cornerOfB ? insideB : insideA;
  if (inside & (inside - 1)) return -1;
  const int p = __builtin_ctz(inside);
  int k;
  if (!cornerTetra(cornerOfB ? cB : cA, p, cornerOfB ? hA : hB, tol, t.w, k)) return -1;
  // Face 0 on the other box's face k, faces 1-3 on the corner's own faces through it.
  const Vec3 n_k = ((k & 1) ? 1.0 : -1.0) * Vec3::Unit(k >> 1);
  t.n[0] = cornerOfB ? n_k : Vec3(X_AB.R * n_k);
  t.onA[0] = cornerOfB;
  for (int j = 0; j < 3; ++j) {
    const double side = (p >> j & 1) ? 1.0 : -1.0;
    t.n[1 + j] = cornerOfB ? Vec3(side * X_AB.R.col(j)) : Vec3(side * Vec3::Unit(j));
    t.onA[1 + j] = !cornerOfB;
  }
  if (!cornerOfB)
    for (Vec3& w : t.w) w = X_AB * w;
  return cornerOfB ? 0 : 1;
}

Overlap3 tetraOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                      const OverlapQuery3& query, const BoxTetra& t) {
  Integrator integ;
  SideSums sideA, sideB;
  integ.haveRef = true;
  integ.ref = t.w[0];
  const Vec3 d[4] = {Vec3::Zero(), t.w[1] - t.w[0], t.w[2] - t.w[0], t.w[3] - t.w[0]};
  integ.V = std::abs(tripleProduct(d[1], d[2], d[3])) * (1.0 / 6.0);
  integ.firstMoment = (0.25 * integ.V) * (d[1] + d[2] + d[3]);
  for (int m = 0; m < 4; ++m) {
    // The face's corners: the other three points.
    const Vec3& x = d[m == 0 ? 1 : 0];
    const Vec3& y = d[m <= 1 ? 2 : 1];
    const Vec3& z = d[m <= 2 ? 3 : 2];
    const double a = 0.5 * std::abs(tripleProduct(t.n[m], y - x, z - x));
    const Vec3 ac = (a * (1.0 / 3.0)) * (x + y + z);
    SideSums& side = t.onA[m] ? sideA : sideB;
    side.S += a * t.n[m];
    side.M += ac.cross(t.n[m]);
    side.ac += ac;
    side.area += a;
  }
  // Without the volume only G_B is reported, as when it is clipped (edge case 5).
  if (!query.volume) sideA = SideSums{};
  return finishOverlap(A, B, query, integ, sideA, sideB);
}

Overlap3 boxBoxOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                       const OverlapQuery3& query, double tol) {
  const Mat3& R = X_AB.R;
  const Mat3 Rt = R.transpose();
  const Vec3 p_BAo = -(Rt * X_AB.p);
  const Vec3& hA = A.boxHalfExtents;
  const Vec3& hB = B.boxHalfExtents;
  // Each box's corners in the other's frame, and which of the other's planes they lie outside.
  const Vec3 uB[3] = {R.col(0) * hB.x(), R.col(1) * hB.y(), R.col(2) * hB.z()};
  const Vec3 uA[3] = {Rt.col(0) * hA.x(), Rt.col(1) * hA.y(), Rt.col(2) * hA.z()};
  BoxCorners cB, cA;
  boxCorners(X_AB.p, uB, hA, InsideB{tol}, cB);
  boxCorners(p_BAo, uA, hB, InsideA{tol}, cA);
  // One plane with the other box wholly outside: apart or touching. Only the faces whose
  // planes the other box crosses can meet it (as for small bodies).
  if (cB.all || cA.all) return {};
  // A tetrahedron needs no clipping.
  BoxTetra tetra;
  const int kind = gBoxTetraPath ? boxTetra(cB, cA, X_AB, hA, hB, tol, tetra) : -1;
  if (kind >= 0) {
    ++tBoxTetra[kind];
    return tetraOverlap(A, B, query, tetra);
  }
  BoxPolygons polysB;
  boxClipFaces(B, cA.any, cB, R, hA, InsideB{tol}, polysB);
  Integrator integ;
  SideSums sideA, sideB;
  if (!query.volume) {
    integrate(polysB, integ, sideB, false);
    return finishOverlap(A, B, query, integ, sideA, sideB);
  }
  // Shallow contacts: G_B alone (above). Otherwise A's side too.
  if (boxCapsThroughOnePoint(polysB, cA.out, hA, kCullPad * std::max(A.size, B.size), integ, sideA,
                             sideB)) {
    return finishOverlap(A, B, query, integ, sideA, sideB);
  }
  gBoxBothSides.fetch_add(1, std::memory_order_relaxed);
  integrate(polysB, integ, sideB, true);
  // A's side in B, about the same reference point.
  BoxPolygons polysA;
  boxClipFaces(A, cB.any, cA, Rt, hB, InsideA{tol}, polysA);
  Integrator integB;
  SideSums sideA_B;
  if (integ.haveRef) {
    integB.haveRef = true;
    integB.ref = Rt * integ.ref + p_BAo;
  }
  integrate(polysA, integB, sideA_B, true);
  if (!integ.haveRef && integB.haveRef) {
    integ.haveRef = true;
    integ.ref = X_AB * integB.ref;
  }
  integ.V += integB.V;
  integ.firstMoment += R * integB.firstMoment;
  sideA.S = R * sideA_B.S;
  sideA.M = R * sideA_B.M;
  sideA.ac = R * sideA_B.ac;
  sideA.area = sideA_B.area;
  return finishOverlap(A, B, query, integ, sideA, sideB);
}

// Calls on this thread that took the crossed-prism path (internal::crossedPrismCount), and the
// path's switch (internal::setCrossedPrismPath).
thread_local long tCrossedPrism = 0;
bool gCrossedPrismPath = true;

LargeScratch& largeScratch() {
  static thread_local LargeScratch s;
  return s;
}

}  // namespace

Overlap3 internal::finishOverlap3(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                                  const OverlapQuery3& query, const Vec3& ref, double V,
                                  const Vec3& firstMoment, const SideTotals& sideA,
                                  const SideTotals& sideB) {
  Overlap3 out;
  if (query.volume) {
    if (!(V > kTouchingVolume * std::min(A.volume, B.volume))) return out;
    out.volume = V;
    out.p_AC_A = ref + firstMoment / V;
    out.S_A = sideA.S;
    out.M_A = ref.cross(sideA.S) + sideA.M;
    const double total = sideA.area + sideB.area;
    out.contained = sideA.area <= 1e-12 * total || sideB.area <= 1e-12 * total;
  } else {
    const double size = std::min(A.size, B.size);
    if (!(sideB.area > kTouchingVolume * size * size)) return out;
  }
  out.overlapping = true;
  out.S_B = sideB.S;
  out.M_B = ref.cross(sideB.S) + sideB.M;
  out.area_A = sideA.area;
  out.area_B = sideB.area;
  if (!query.volume) {
    out.S_A = -out.S_B;
    out.M_A = -out.M_B;
  }
  return out;
}

long internal::volumeBoundApartCount() {
  return gVolumeBoundApart.load(std::memory_order_relaxed);
}

long internal::boxSmallBothSidesCount() {
  return gBoxSmallBothSides.load(std::memory_order_relaxed);
}

long internal::boxBothSidesCount() {
  return gBoxBothSides.load(std::memory_order_relaxed);
}

long internal::boxTetraCount(internal::BoxTetraKind kind) {
  return tBoxTetra[static_cast<int>(kind)];
}

void internal::setBoxTetraPath(bool enabled) {
  gBoxTetraPath = enabled;
}

long internal::crossedPrismCount() {
  return tCrossedPrism;
}

void internal::setCrossedPrismPath(bool enabled) {
  gCrossedPrismPath = enabled;
}

long internal::smallOneSidedCount(internal::SmallCapsKind kind, bool capsOnB) {
  return tSmallOneSided[capsOnB][static_cast<int>(kind)];
}

long internal::smallOneSidedCount() {
  long n = 0;
  for (const auto& side : tSmallOneSided)
    for (const long k : side) n += k;
  return n;
}

void internal::setSmallOneSidedPath(bool enabled) {
  gSmallOneSidedPath = enabled;
}

void internal::setPlaneMaskPath(internal::PlaneMaskPath path) {
  gPortablePlaneMasks = path == internal::PlaneMaskPath::Portable;
}

Overlap3 computeOverlapHalfspace3(const ConvexPolyhedron& A, const Plane3& plane,
                                  const OverlapQuery3& query) {
  Overlap3 out;
  const double tol = kPlaneTolerance * A.size;
  // Cheap reject: the bounding sphere lies outside the half-space.
  if (plane.signedDistance(A.boundingCenter) >= A.boundingRadius) return out;
  // None of A's vertices inside means no overlap, none outside means contained.
  bool anyInside = false, anyOutside = false;
  for (const Vec3& v : A.vertices) {
    const double d = plane.signedDistance(v);
    anyOutside = anyOutside || d > tol;
    anyInside = anyInside || d < -tol;
  }
  if (!anyInside) return out;
  const InsideA inside{tol};
  Integrator integ;
  integ.haveRef = true;
  integ.ref = A.centroid - plane.n * plane.signedDistance(A.centroid);  // on the plane
  SideSums sideA;
  // Each face clipped by the one plane: it gains at most one vertex.
  Vec3 bufA[kMaxFaceVertices + 1], bufB[kMaxFaceVertices + 1];
  for (int f = 0; f < A.numFaces(); ++f) {
    const int* idx = A.face(f);
    const int nv = A.faceSize(f);
    for (int i = 0; i < nv; ++i) bufA[i] = A.vertices[idx[i]];
    const int n = clipByPlane(bufA, nv, bufB, kMaxFaceVertices + 1, plane, inside, Vec3::Zero());
    if (n >= 3) integ.add(bufB, n, A.planes[f].n, sideA, query.volume);
  }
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

FaceSeparation3 faceSeparation3(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                                const Pose3& X_AB) {
  FaceSeparation3 out;
  out.separation = -std::numeric_limits<double>::infinity();
  // A's planes in B's frame: n_B·x - d_B is the distance of B's point x beyond the plane.
  const Mat3 Rt = X_AB.R.transpose();
  for (const Plane3& pl : A.planes) {
    const Vec3 n_B = Rt * pl.n;
    const double d_B = pl.d - pl.n.dot(X_AB.p);
    double lo = std::numeric_limits<double>::infinity();
    for (const Vec3& v : B.vertices) lo = std::min(lo, n_B.dot(v) - d_B);
    if (lo > out.separation) out = {lo, pl.n};
  }
  // B's planes in A's frame; the direction from A to B is minus B's outward normal.
  for (const Plane3& pl : B.planes) {
    const Vec3 n_A = X_AB.R * pl.n;
    const double d_A = pl.d + n_A.dot(X_AB.p);
    double lo = std::numeric_limits<double>::infinity();
    for (const Vec3& v : A.vertices) lo = std::min(lo, n_A.dot(v) - d_A);
    if (lo > out.separation) out = {lo, -n_A};
  }
  return out;
}

// Step 3 of the early-out: a face plane of either body with the other wholly on or outside it.
bool provablySeparated3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB) {
  if (boundsApart(A, B, X_AB)) return true;
  return faceSeparation3(A, B, X_AB).separation >= -kPlaneTolerance * std::max(A.size, B.size);
}

Overlap3 computeOverlap3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const OverlapQuery3& query) {
  // Steps 1-2: bounding spheres and boxes.
  if (boundsApart(A, B, X_AB)) return {};
  const double tol = kPlaneTolerance * std::max(A.size, B.size);
  if (A.isBox && B.isBox) return boxBoxOverlap(A, B, X_AB, query, tol);
  // Two prisms whose axes cross: slices instead of clipping, when O keeps off their caps.
  if (gCrossedPrismPath && A.numPrismAxes > 0 && B.numPrismAxes > 0) {
    Overlap3 o;
    if (internal::crossedPrismOverlap(A, B, X_AB, query, o)) {
      ++tCrossedPrism;
      return o;
    }
  }
  if (isSmall(A) && isSmall(B)) return smallOverlap(A, B, X_AB, query, tol);
  return overlapClipped(A, B, X_AB, query, tol, largeScratch(), true);
}

}  // namespace bullet_ext
