// The overlap of two convex polyhedra: the geometric kernel of the 3D contact model.
//
// O = A ∩ B is a convex polyhedron. Its boundary has two parts: G_A, the part of A's
// surface inside B, and G_B, the part of B's surface inside A. The kernel returns
//   V    = vol(O),
//   S_A  = ∫_{G_A} n dS,   M_A = ∫_{G_A} x × n dS   (x about A's frame origin),
//   S_B  = ∫_{G_B} n dS,   M_B = ∫_{G_B} x × n dS,
// and the centroid of O, all expressed in A's frame. n is O's outward normal, which on
// G_A is A's outward normal and on G_B is B's. O is closed, so S_A + S_B = 0 and
// M_A + M_B = 0 up to round-off; V's gradients are ∂V/∂x_A = S_A and ∂V/∂θ_A = M_A.
//
// Method (no case analysis): each face of A is clipped by the half-spaces of B, and each
// face of B by the half-spaces of A (Sutherland-Hodgman). The surviving polygons are
// exactly ∂O; each polygon contributes its area vector and moment to its own side, and its
// cone to the reference point to V and to the centroid. All sums are taken relative to a
// point on ∂O, so shallow overlaps keep their relative precision. Steps:
//   1-2. early-out: bounding spheres, then the 15-axis test of the bounding boxes;
//   3. which faces can take part. For boxes and small bodies, a face whose plane no vertex of
//      the other body crosses cannot meet it. Two boxes (makeBox) are clipped in each other's
//      frame, where a plane distance is one subtraction. Most shallow contacts of two boxes
//      are tetrahedra: a corner of either through a face of the other, or an edge of each
//      across the other. Such a tetrahedron is guessed from the corners' masks and proved to be
//      all of O by its four corners lying strictly inside both boxes (derivation above BoxTetra
//      in overlap3d.cpp); its sums come from its four triangles, without clipping. Otherwise,
//      when O's vertices come near at most one face of A per axis (the usual shallow contact),
//      A's side is not clipped at all: the reference point is put where those faces' planes
//      meet, so that their polygons add nothing to V and the centroid, and S_A = -S_B,
//      M_A = -M_B by closure (derivation above boxCapsThroughOnePoint). A box and a body of
//      at most 64 faces (either order) do the same: the other body's faces are clipped by the
//      box planes, and the box's side comes from closure under the same condition
//      (smallSideInBox). Bodies of at most 64 faces test
//      every face plane against every vertex of the other body (a separating-plane early-out whose
//      outcome also says which planes can cut which face), and when A and B meet only the planes of
//      faces that meet the other body can cut it (found with a margin), and the centroid of O
//      strictly inside both bodies is the witness that they meet (failing it, every face is
//      clipped by every plane its vertices lie outside of). With at most one vertex of A inside
//      B, B's faces are clipped first, each cut edge tagged with the plane that cut it. A's
//      side (the caps) then lies on the cutting planes, and on the faces through that vertex;
//      when those planes meet in a point near O the reference point is put there and A's side
//      comes from closure, its area from the cut edges (derivation above smallCapsPoint in
//      overlap3d.cpp). Else, with at most one vertex of B inside A, the same with A and B
//      swapped. Otherwise both sides are clipped, and so they are for a nearly shared face
//      (edge case 2b, cut off its plane) and for bodies whose faces are not flat to the
//      tolerance (ConvexPolyhedron::faceFlatness).
//      Larger bodies use locality: for a convex X holding A (A's bounding sphere ∩ bounding
//      box) that B meets, a point of X lies in B iff it satisfies the planes of B's faces that
//      meet X; so only B's faces whose bounding balls meet X are clipped and clip A, and the
//      same with A and B swapped. Per face, the same argument with X = the face's ball keeps
//      only the other body's faces whose balls meet it, and a point of the result checked
//      against the other planes confirms it.
//      Two right prisms whose axes cross at more than asin(0.05) (tessellated cylinders, prism
//      hulls, a box with a prism; polyhedron.h finds the axes) need no clipping when O keeps
//      off both bodies' caps: sliced across the axes' common normal, every slice of O is a
//      parallelogram of the two sections' slabs, so V, the centroid and each lateral face's
//      part of ∂O are exact integrals over the heights between the sections' vertices
//      (derivation in prism_overlap.cpp). A bound from the sections' radii proves the caps
//      clear, or the slices' corners are checked; pairs against a cap, with nearly parallel
//      axes, thinner than 1e-9 of the size across the normal, or with faces across the normal
//      at a common lowest or highest height (coplanar, edge case 2) take the clipping;
//   4. clip and integrate;
//   5. (large bodies) the witness: the sums are exact when A and B meet, which the centroid
//      of O strictly inside both proves. Failing that, a volume above 8π D² tol (D = twice
//      the smaller size) proves the bodies apart: an exact centroid lies at least a quarter
//      of O's least width w inside O, and V ≤ w π D², so it would lie deeper than 2 tol.
//      Below that volume the unculled pass decides. Without the volume (edge case 5), the
//      area centroid of G_B strictly inside A is the witness.
// Cost: boxes and small bodies as above; large bodies one pass over their faces' balls plus
// the pairs of listed faces, and clips only between faces whose balls meet; crossed prisms one
// pass over both sections' vertices plus the vertices O spans.
//
// Precondition: X_AB.R is a rotation to round-off (math.h; the kernel does not
// re-orthonormalise it). The tolerance of edge case 4 is 1e-12 of the size, and a rotation off
// by more moves a shared face's vertices across the other body's plane: in a pair with an
// exactly shared face, |RᵀR - I| = 9.2e-12 lost that face on both bodies (∂O open by 0.0226 of
// area, V 0.5-1.4 % low), where the same rotation made orthonormal gave the exact V. Poses from
// Bullet, from Pose3's quaternion constructor and from composing such poses satisfy it.
//
// Edge cases (numbered as the tests refer to them):
//   1. Separated or touching (a face plane of either body has the other wholly on or
//      outside it, or V at most kTouchingVolume of the smaller body): overlapping = false,
//      every output zero. Touching is not overlapping.
//   2. Coplanar faces with the same outward normal lie on both bodies; such a face is
//      counted once, on A's side (a face of B within the tolerance of A's plane is dropped).
//      2b. Nearly so (within about 1e-7 rad): such pairs are cut at the inside rules' own
//      thresholds, which split the shared face between the bodies (inside_rules.h). Measured
//      on the general path, two hull cubes offset by half a side, one turned about 60 random
//      axes: worst relative V error 2.9e-13 at 1e-12 rad, 1.3e-5 at 1e-11, 9.1e-7 at 1e-10,
//      3.2e-7 at 1e-9 (`test_overlap3d --gtest_filter=*NearlyShared* --gtest_output=json`,
//      its recorded properties).
//   3. One body wholly inside the other, or identical bodies at identical poses: ∂O lies on
//      one body, S_A = S_B = 0 and contained = true: no restoring force (the model's limit).
//      3b. Large bodies with no face of one body near the other's bounds: one vertex decides
//      between contained and apart.
//   4. The tolerance for "on a plane" is kPlaneTolerance times the larger body size.
//   5. Without the volume (OverlapQuery3::volume false) only G_B is clipped: S_B and M_B are
//      exact, S_A = -S_B and M_A = -M_B by closure, V and the centroid are not computed, and
//      contained is not detected.
//
// The kernel never allocates and never throws. Boxes' and small bodies' scratch is on the
// stack (the largest frames GCC 12 reports with -fstack-usage at -O3: 6 KiB for two boxes,
// 41 KiB for small bodies or a box with a small body and 1 KiB more in the call below it,
// 29 KiB for crossed prisms);
// large bodies use one fixed per-thread buffer sized by the capacity limits of polyhedron.h
// (about 300 KiB, kept off the stack for threads with small stacks).
#pragma once

#include <bullet_ext/polyhedron.h>

namespace bullet_ext {

inline constexpr double kPlaneTolerance = 1e-12;
inline constexpr double kTouchingVolume = 1e-20;

struct OverlapQuery3 {
  bool volume = true;  // volume and centroid; needs both sides of ∂O
};

struct Overlap3 {
  bool overlapping = false;
  bool contained = false;  // ∂O lies wholly on one body (edge case 3)
  double volume = 0.0;
  Vec3 p_AC_A = Vec3::Zero();  // centroid of O, in A
  Vec3 S_A = Vec3::Zero();     // area vector of G_A, in A
  Vec3 S_B = Vec3::Zero();     // area vector of G_B, in A
  Vec3 M_A = Vec3::Zero();     // moment of G_A about A's origin, in A
  Vec3 M_B = Vec3::Zero();     // moment of G_B about A's origin, in A
  double area_A = 0.0;         // scalar areas of G_A and G_B
  double area_B = 0.0;
};

// The overlap of A and B, B posed in A by X_AB.
Overlap3 computeOverlap3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const OverlapQuery3& query = {});

// The overlap of A with the half-space n·x ≤ d (the solid side of a plane, given in A's
// frame). G_B is A's section by the plane: its area vector and moment follow from closure,
// S_B = -S_A and M_B = -M_A, and with the reference point on the plane its cone has no
// volume, so only A's faces are clipped (one plane each). Edge cases as above; A wholly
// inside the half-space is contained.
Overlap3 computeOverlapHalfspace3(const ConvexPolyhedron& A, const Plane3& plane_A,
                                  const OverlapQuery3& query = {});

// The early-out alone: true when a cheap test proves A and B do not overlap (bounding
// spheres; the 15-axis test of their bounding boxes, exact for two boxes; then every face
// plane of both bodies as a separating axis, O(F V)). False means "maybe overlapping".
// computeOverlap3 runs the plane test only for bodies of at most 64 faces.
bool provablySeparated3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB);

// The largest separation of the bodies along a face normal of either: over the face planes
// (n, d) of A, the smallest n·x - d of B's vertices, and the same with A and B exchanged.
// Any unit axis separates the bodies by no more than their distance, so a positive value is
// a lower bound on the distance between A and B; zero or less means "maybe overlapping".
// normal_A is that face's outward normal in A's frame, oriented from A towards B (for a face
// of B, minus its normal). O(F_A V_B + F_B V_A).
struct FaceSeparation3 {
  double separation = 0.0;
  Vec3 normal_A = Vec3::UnitZ();
};
FaceSeparation3 faceSeparation3(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                                const Pose3& X_AB);

}  // namespace bullet_ext
