#include <bullet_ext/penetration.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wshadow"
#include <ccd/ccd.h>
#include <ccd/vec3.h>
#pragma GCC diagnostic pop

#include <cmath>
#include <initializer_list>
#include <limits>
#include <string>
#include <type_traits>

#include "number_text.h"

namespace bullet_ext {
namespace {

static_assert(std::is_same<ccd_real_t, double>::value, "libccd must be built in double precision");

// A polyhedron posed in A's frame, as libccd's support and centre callbacks read it. The query
// runs in A's frame, so that A needs no transform and bodies far from the world origin keep
// their precision (relativePose took the difference first).
struct PosedPolyhedron {
  const ConvexPolyhedron* P;
  Pose3 X;        // pose of the body in A's frame
  bool identity;  // X is the identity (body A)
  Vec3 firstDir;  // obj1 only: GJK's first search direction
};

Vec3 fromCcd(const ccd_vec3_t& v) {
  return Vec3(v.v[0], v.v[1], v.v[2]);
}
void toCcd(const Vec3& x, ccd_vec3_t* v) {
  ccdVec3Set(v, x.x(), x.y(), x.z());
}

// The vertex of P farthest along d (body frame). A box's is read off the signs of d (vertex i
// of makeBox has +h on the axes whose bit of i is set); other bodies scan their vertices.
const Vec3& supportVertex(const ConvexPolyhedron& P, const Vec3& d) {
  if (P.isBox) {
    const int i = (d.x() >= 0 ? 1 : 0) | (d.y() >= 0 ? 2 : 0) | (d.z() >= 0 ? 4 : 0);
    return P.vertices[static_cast<size_t>(i)];
  }
  size_t best = 0;
  double bestDot = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < P.vertices.size(); ++i) {
    const double s = P.vertices[i].dot(d);
    if (s > bestDot) {
      bestDot = s;
      best = i;
    }
  }
  return P.vertices[best];
}

void support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const PosedPolyhedron& b = *static_cast<const PosedPolyhedron*>(obj);
  const Vec3 d = fromCcd(*dir);
  if (b.identity) {
    toCcd(supportVertex(*b.P, d), out);
  } else {
    toCcd(b.X * supportVertex(*b.P, b.X.R.transpose() * d), out);
  }
}

void center(const void* obj, ccd_vec3_t* out) {
  const PosedPolyhedron& b = *static_cast<const PosedPolyhedron*>(obj);
  toCcd(b.identity ? b.P->centroid : b.X * b.P->centroid, out);
}

// GJK's first search direction, carried by obj1 (B): see computePenetration3.
void firstDir(const void* obj1, const void*, ccd_vec3_t* dir) {
  toCcd(static_cast<const PosedPolyhedron*>(obj1)->firstDir, dir);
}

// One libccd query (B as obj1, A as obj2). `ok` only for a depth beyond the tolerance with a
// finite unit direction and a finite point.
struct Raw {
  int code = -1;
  bool ok = false;
  Penetration3 result;
};

Raw runCcd(PenetrationSolver solver, const PosedPolyhedron& b, const PosedPolyhedron& a,
           const ccd_t& ccd, double tol) {
  Raw raw;
  ccd_real_t depth = 0.0;
  ccd_vec3_t dir, pos;
  ccdVec3Set(&dir, 0, 0, 0);
  ccdVec3Set(&pos, 0, 0, 0);
  raw.code = solver == PenetrationSolver::Mpr ? ccdMPRPenetration(&b, &a, &ccd, &depth, &dir, &pos)
                                              : ccdGJKPenetration(&b, &a, &ccd, &depth, &dir, &pos);
  if (raw.code != 0 || !std::isfinite(depth) || !(depth > tol)) return raw;
  const Vec3 n = fromCcd(dir);
  const double len = n.norm();
  const Vec3 p = fromCcd(pos);
  if (!std::isfinite(len) || !(len > 0.5) || !p.allFinite()) return raw;
  raw.ok = true;
  raw.result.intersecting = true;
  raw.result.depth = depth;
  raw.result.normal_A = n / len;
  raw.result.p_AC_A = p;
  return raw;
}

}  // namespace

PenetrationDef defaultPenetrationDef() {
  return PenetrationDef{};
}

Penetration3 computePenetration3(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                                 const Pose3& X_AB, const PenetrationDef& def) {
  if (!(def.tolerance > 0.0 && def.tolerance < 1.0)) {
    throw InvalidInput("PenetrationDef.tolerance must lie in (0, 1), got " +
                       numberText(def.tolerance));
  }
  if (def.maxIterations < 1) {
    throw InvalidInput("PenetrationDef.maxIterations must be at least 1, got " +
                       std::to_string(def.maxIterations));
  }
  if (A.vertices.empty() || B.vertices.empty()) return {};

  // libccd's tolerances are absolute: scale them by the size of the Minkowski difference.
  const double tol = def.tolerance * (A.size + B.size);

  // libccd computes the penetration of obj2 into obj1 and answers with the direction in which
  // obj2 must move to separate (it searches the Minkowski difference obj1 - obj2). With
  // obj1 = B and obj2 = A that direction pushes A out of B: it is normal_A as it stands.
  // GJK's first start: the line of the centres (B's minus A's, libccd's obj1 - obj2).
  const Vec3 cB = X_AB * B.centroid;
  const Vec3 c = cB - A.centroid;
  PosedPolyhedron a{&A, Pose3(), true, Vec3::UnitX()};
  PosedPolyhedron b{&B, X_AB, false, c.squaredNorm() > 0 ? c : Vec3::UnitX()};
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.first_dir = firstDir;
  ccd.support1 = support;
  ccd.support2 = support;
  ccd.center1 = center;
  ccd.center2 = center;
  ccd.max_iterations = static_cast<unsigned long>(def.maxIterations);
  ccd.mpr_tolerance = tol;
  ccd.epa_tolerance = tol;
  ccd.dist_tolerance = tol;

  // MPR: its answer, or none (apart, touching, no finite direction).
  if (def.solver == PenetrationSolver::Mpr)
    return runCcd(PenetrationSolver::Mpr, b, a, ccd, tol).result;

  // EPA from two GJK starts, the centre line and the x axis: either can end on a degenerate
  // simplex (the aligned cubes fail from x, a small cube deep in a corner stops on the
  // diagonal from the centre line). An answer n is checked against the support functions:
  // moving A by h(n) n separates the bodies, h(n) = n·s_B(n) - n·s_A(-n) (the support of the
  // Minkowski difference B - A), and the depth is the least h; the smaller h wins.
  const auto separation = [&](const Vec3& n) {
    return n.dot(X_AB * supportVertex(B, X_AB.R.transpose() * n)) - n.dot(supportVertex(A, -n));
  };
  Raw best;
  double bestH = std::numeric_limits<double>::infinity();
  for (const Vec3& start : {b.firstDir, Vec3(Vec3::UnitX())}) {
    b.firstDir = start;
    const Raw raw = runCcd(PenetrationSolver::Epa, b, a, ccd, tol);
    // GJK proving the bodies apart is final from the first start; after a valid answer it is
    // the numerical failure the second start exists for, and the first answer stands.
    if (raw.code == -1) {
      if (best.ok) break;
      return {};
    }
    if (!raw.ok) continue;
    const double h = separation(raw.result.normal_A);
    if (h < bestH) {
      bestH = h;
      best = raw;
    }
  }
  if (best.ok) return best.result;
  // Both degenerate (zero depth or no direction): MPR decides whether the bodies meet; EPA
  // is retried from MPR's direction, and MPR's answer stands if it fails again (edge case 4).
  const Raw mpr = runCcd(PenetrationSolver::Mpr, b, a, ccd, tol);
  if (!mpr.ok) return {};
  b.firstDir = mpr.result.normal_A;  // in the Minkowski difference, towards its nearest face
  const Raw retry = runCcd(PenetrationSolver::Epa, b, a, ccd, tol);
  return retry.ok ? retry.result : mpr.result;
}

}  // namespace bullet_ext
