// Penetration depth of two convex polyhedra by libccd: the point-method baseline that the
// overlap-volume model is compared with (the penetration method's MPR detector, the demos'
// normal sweeps, the stability suite).
//
// A penetration query answers with one depth, one normal and one point: the smallest
// translation that separates the bodies (EPA; MPR approximates it along the line between
// the centres). Its normal jumps where that translation changes face: the failure the
// overlap-volume model exists to remove.
//
// Method: both bodies are handed to libccd through their support functions (the farthest
// vertex along a direction; a box's is read off the direction's signs) in A's frame, with
// the centroids as centres. libccd computes the penetration of its second object into its
// first and returns the direction in which the second must move: A is passed second, so that
// direction is normal_A. Its tolerances are absolute; the kernel scales def.tolerance by
// A.size + B.size (the size of the Minkowski difference). MPR's portal and GJK's simplex
// live on the stack: MPR makes no heap allocation; EPA's polytope is allocated inside
// libccd (malloc) on every call.
//
// Preconditions: A and B valid (makeConvexHull, makeBox); X_AB a proper rigid transform;
// def.tolerance in (0, 1) and def.maxIterations >= 1 (else InvalidInput names the field).
// Edge cases:
//   1. Separated or touching bodies (a depth at most the scaled tolerance): intersecting =
//      false, depth 0, normal and point zero.
//   2. Identical bodies at identical poses: intersecting, a finite depth and a unit normal
//      (never NaN); the normal is then whichever libccd returns.
//   3. libccd failing (an error code, or no finite unit direction): intersecting = false.
//   4. Epa: GJK's simplex can end degenerate although the bodies overlap: from the x axis
//      two aligned equal cubes give a touching contact with no direction; from the centre
//      line a small cube deep in a corner stops on the diagonal. GJK is therefore started
//      from both, and of the two answers the one whose direction n needs the shorter
//      separating translation h(n) = n·s_B(n) - n·s_A(-n) (support of the Minkowski
//      difference) wins. When neither gives a depth and GJK has not proved the bodies apart,
//      MPR decides whether they meet; EPA is run again from MPR's direction, and if it fails
//      again MPR's answer is returned.
//   5. Mpr refines the face of the Minkowski difference that the ray from its centre (the
//      centres' difference) to the origin crosses, and measures the distance to that face:
//      at least EPA's depth (the smallest separating translation), up to the tolerance, and
//      equal when that face is EPA's. For a small body deep in a large one's corner it is
//      the distance along the diagonal (tests: the corner case).
#pragma once

#include <bullet_ext/math.h>
#include <bullet_ext/polyhedron.h>

namespace bullet_ext {

enum class PenetrationSolver {
  Mpr,  // Minkowski portal refinement (ccdMPRPenetration)
  Epa,  // GJK then the expanding polytope (ccdGJKPenetration)
};

struct Penetration3 {
  bool intersecting = false;
  double depth = 0.0;            // the separating translation's length
  Vec3 normal_A = Vec3::Zero();  // unit, in A: moving B by depth·(-normal_A) separates them;
                                 // a force along normal_A pushes A out of B
  Vec3 p_AC_A = Vec3::Zero();    // the contact point (libccd's), from A's origin, in A
};

struct PenetrationDef {
  PenetrationSolver solver = PenetrationSolver::Mpr;
  double tolerance = 1e-9;  // libccd's epa/mpr tolerance, relative to the bodies' size
  int maxIterations = 500;
};
PenetrationDef defaultPenetrationDef();

Penetration3 computePenetration3(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                                 const Pose3& X_AB,
                                 const PenetrationDef& def = defaultPenetrationDef());

}  // namespace bullet_ext
