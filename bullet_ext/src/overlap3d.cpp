// The 3D overlap kernel: clip each body's faces by the other's half-spaces and integrate.
#include <bullet_ext/overlap3d.h>

#include "inside_rules.h"

#include <algorithm>
#include <cstdint>

namespace bullet_ext {
namespace {

// A clipped face gains at most one vertex per clipping plane.
constexpr int kMaxClipVertices = kMaxFaceVertices + kMaxPolyhedronFaces + 1;
constexpr int kMaskWords = (kMaxPolyhedronFaces + 63) / 64;

// One bit per face plane of the other body: which planes a vertex lies outside of.
// Left uninitialised: the kernel zeroes only the entries it uses.
struct PlaneMask {
  uint64_t w[kMaskWords];
  void clear() {
    for (uint64_t& x : w) x = 0;
  }
  void set(int i) { w[i >> 6] |= uint64_t{1} << (i & 63); }
  bool any() const {
    for (uint64_t x : w)
      if (x) return true;
    return false;
  }
};

// Sutherland-Hodgman: the part of polygon `in` on the inside of `plane`.
template <class Plane, class Inside>
int clipByPlane(const Vec3* in, int n, Vec3* out, const Plane& plane, Inside inside) {
  int m = 0;
  Vec3 prev = in[n - 1];
  double dPrev = plane.signedDistance(prev);
  bool inPrev = inside(dPrev);
  for (int i = 0; i < n; ++i) {
    const Vec3& cur = in[i];
    const double dCur = plane.signedDistance(cur);
    const bool inCur = inside(dCur);
    if (inCur != inPrev) {
      // The crossing of d = 0 on this edge; t is clamped for vertices inside the tolerance band.
      const double t = std::clamp(dPrev / (dPrev - dCur), 0.0, 1.0);
      out[m++] = prev + t * (cur - prev);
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
template <class FacePlane, class ClipPlane, class Inside>
void clipFaces(const Vec3* verts, const ConvexPolyhedron& P, const FacePlane* facePlanes,
               const PlaneMask* outside, const ClipPlane* clipPlanes, Inside inside,
               Integrator& integ, SideSums& side, bool volume) {
  Vec3 bufA[kMaxClipVertices];
  Vec3 bufB[kMaxClipVertices];
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    const int nv = P.faceSize(f);
    // Which planes cut this face; a plane with every vertex outside removes it whole.
    PlaneMask any, all;
    for (int w = 0; w < kMaskWords; ++w) {
      any.w[w] = 0;
      all.w[w] = ~uint64_t{0};
    }
    for (int i = 0; i < nv; ++i) {
      for (int w = 0; w < kMaskWords; ++w) {
        any.w[w] |= outside[idx[i]].w[w];
        all.w[w] &= outside[idx[i]].w[w];
      }
    }
    if (all.any()) continue;
    Vec3* cur = bufA;
    Vec3* next = bufB;
    for (int i = 0; i < nv; ++i) cur[i] = verts[idx[i]];
    int n = nv;
    for (int w = 0; w < kMaskWords && n >= 3; ++w) {
      uint64_t bits = any.w[w];
      while (bits && n >= 3) {
        const int k = (w << 6) + __builtin_ctzll(bits);
        bits &= bits - 1;
        n = clipByPlane(cur, n, next, clipPlanes[k], inside);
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

struct Frames {
  Vec3 vB[kMaxPolyhedronVertices];   // B's vertices in A
  RawPlane pB[kMaxPolyhedronFaces];  // B's planes in A
  PlaneMask outA[kMaxPolyhedronVertices];  // A's vertices outside B's planes (rule A)
  PlaneMask outB[kMaxPolyhedronVertices];  // B's vertices outside A's planes (rule B)
};

// The bodies' bounding boxes (each in its own frame) as oriented boxes: the 15 axes of the
// separating-axis test, 3 face normals of each and the 9 cross products of their edges. For
// an axis L the boxes are apart when |T·L| > r_A(L) + r_B(L), with T the centre offset and
// r the box's projected radius, r(L) = Σ_k h_k |e_k·L|. The boxes contain the bodies, so
// apart boxes prove apart bodies; for two boxes the test is exact.
bool boundingBoxesApart(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB) {
  const Mat3& R = X_AB.R;
  const Vec3 T = X_AB * B.boundingCenter - A.boundingCenter;
  const Vec3& a = A.boxHalfExtents;
  const Vec3& b = B.boxHalfExtents;
  // |R| padded so that near-parallel edges (a cross product near zero) never claim a gap.
  const Mat3 absR = R.cwiseAbs().array() + 1e-12;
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

// Steps 1-3: bounding spheres and boxes, B in A's frame, and the face planes of both bodies
// as separating axes (which also fills the outside masks the clipping reads).
bool separatedOrFill(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                     double tol, Frames& fr) {
  const Vec3 c = X_AB * B.boundingCenter - A.boundingCenter;
  const double r = A.boundingRadius + B.boundingRadius;
  if (c.squaredNorm() >= r * r) return true;
  if (boundingBoxesApart(A, B, X_AB)) return true;

  const int nvA = A.numVertices(), nvB = B.numVertices();
  for (int j = 0; j < nvB; ++j) {
    fr.vB[j] = X_AB * B.vertices[j];
    fr.outB[j].clear();
  }
  for (int i = 0; i < nvA; ++i) fr.outA[i].clear();
  for (int k = 0; k < B.numFaces(); ++k) {
    fr.pB[k].n = X_AB.R * B.planes[k].n;
    fr.pB[k].d = B.planes[k].d + fr.pB[k].n.dot(X_AB.p);
  }
  // A's planes against B's vertices: B wholly on or outside one of them separates.
  for (int i = 0; i < A.numFaces(); ++i) {
    const Plane3& pl = A.planes[i];
    bool allOut = true;
    for (int j = 0; j < nvB; ++j) {
      if (pl.signedDistance(fr.vB[j]) >= -tol) {
        fr.outB[j].set(i);
      } else {
        allOut = false;
      }
    }
    if (allOut) return true;
  }
  // B's planes against A's vertices.
  for (int k = 0; k < B.numFaces(); ++k) {
    const RawPlane& pl = fr.pB[k];
    bool allOut = true;
    for (int i = 0; i < nvA; ++i) {
      const double d = pl.signedDistance(A.vertices[i]);
      if (d > tol) fr.outA[i].set(k);
      if (d < -tol) allOut = false;
    }
    if (allOut) return true;
  }
  return false;
}

}  // namespace

Overlap3 computeOverlapHalfspace3(const ConvexPolyhedron& A, const Plane3& plane,
                                  const OverlapQuery3& query) {
  Overlap3 out;
  const double tol = kPlaneTolerance * A.size;
  // Cheap reject: the bounding sphere lies outside the half-space.
  if (plane.signedDistance(A.boundingCenter) >= A.boundingRadius) return out;
  // Vertices outside (rule A); none inside means no overlap, none outside means contained.
  PlaneMask outside[kMaxPolyhedronVertices];
  bool anyInside = false, anyOutside = false;
  for (int i = 0; i < A.numVertices(); ++i) {
    const double d = plane.signedDistance(A.vertices[i]);
    outside[i].clear();
    if (d > tol) {
      outside[i].set(0);
      anyOutside = true;
    }
    if (d < -tol) anyInside = true;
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
  Frames fr;
  return separatedOrFill(A, B, X_AB, kPlaneTolerance * std::max(A.size, B.size), fr);
}

Overlap3 computeOverlap3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const OverlapQuery3& query) {
  Overlap3 out;
  const double tol = kPlaneTolerance * std::max(A.size, B.size);
  Frames fr;
  if (separatedOrFill(A, B, X_AB, tol, fr)) return out;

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

}  // namespace bullet_ext
