// Spheres and disks: the analytic overlaps of the volume model (paper §6) and the
// penetration-depth model (paper §3).
//
// A sphere (disk) of radius r is centred on its body origin. Every kernel below returns the
// same result types as the polyhedral kernels (Overlap3, Overlap2), in the first body's frame
// with moments about its origin, so contactFromOverlap (contact.h) turns them into forces.
//
// Volume model (§6). O = A ∩ B as before; V = vol(O), S_A = ∫_{G_A} n dS, M_A = ∫_{G_A} x × n dS.
// A sphere's normals all pass through its centre, so the moment of any part of its surface
// about the centre is zero, and by closure (M_A + M_B = 0) the force on or from a sphere
// always passes through the sphere's centre: a sphere in contact feels no torque.
//   sphere-sphere: O is a lens; G_A and G_B are spherical caps whose area vectors are the
//       disk of the intersection circle, |S| = π a²;
//   sphere-half-space: O is a cap; G_B is the disk of the plane inside the sphere;
//   sphere-polyhedron: exact (computeOverlapPolyhedronSphere, derivation in the source).
//
// Penetration model (§3). d = r_A + r_B - |x_A - x_B| (sphere-plane: r - height of the centre),
// the normal along the centres, F = kn d^β, φ(d) = kn d^{β+1}/(β+1): β = 1 is the linear
// spring, β = 3/2 is Hertz. The force acts through both centres: no torque.
//
// Edge cases (numbered as the tests refer to them):
//   1. Separated or touching (V at most kTouchingVolume of the smaller body, or d ≤ 0):
//      overlapping = false, every output zero.
//   2. One body wholly inside the other (a sphere inside a sphere, inside a polyhedron, or a
//      polyhedron inside a sphere), or concentric spheres: contained = true, S = 0 (the
//      volume model's limit: no restoring force). The penetration model has a direction as
//      long as the centres differ; concentric spheres give contained = true and no force.
//   3. A sphere centre exactly on a face plane or an edge line of a polyhedron is handled by
//      the limit of the formulas (no special case; the tests cover it).
//
// Preconditions: radii within [1e-50, 1e50], the range of polyhedra (validateRadius throws
// InvalidInput naming the input; the kernels themselves never throw and never allocate).
#pragma once

#include <bullet_ext/contact.h>

#include <string>

namespace bullet_ext {

// Throws InvalidInput when r is not a length within [1e-50, 1e50] (validateLength); `what`
// names the input.
void validateRadius(double r, const std::string& what);

// ---------------------------------------------------------------------------------------
// Volume model, 3D

// Sphere A (radius rA) and sphere B (radius rB, centre p_AB in A's frame).
Overlap3 computeOverlapSphereSphere(double rA, double rB, const Vec3& p_AB);

// Sphere A and the half-space n·x ≤ d (given in A's frame).
Overlap3 computeOverlapSphereHalfspace(double rA, const Plane3& plane_A);

// Polyhedron A and sphere B (radius rB, centre p_AB in A's frame), exact.
Overlap3 computeOverlapPolyhedronSphere(const ConvexPolyhedron& A, double rB, const Vec3& p_AB);

// Sphere A and polyhedron B posed in A by X_AB, exact (the above, seen from A).
Overlap3 computeOverlapSpherePolyhedron(double rA, const ConvexPolyhedron& B, const Pose3& X_AB);

// The overlap of (B, A) computed in B's frame, re-expressed as the overlap of (A, B) in A's
// frame: S and M change sides, rotate into A and move to A's origin.
Overlap3 swapOverlap(const Overlap3& o_BA, const Pose3& X_AB);

// ---------------------------------------------------------------------------------------
// Volume model, 2D (disks; the overlap measure is the area)

// Disk A (radius rA) and disk B (radius rB, centre p_AB in A's frame): the lens.
Overlap2 computeOverlapDiskDisk(double rA, double rB, const Vec2& p_AB);

// Polygon A and disk B (radius rB, centre p_AB in A's frame), exact.
Overlap2 computeOverlapPolygonDisk(const ConvexPolygon& A, double rB, const Vec2& p_AB);

// Disk A and polygon B posed in A by X_AB.
Overlap2 computeOverlapDiskPolygon(double rA, const ConvexPolygon& B, const Pose2& X_AB);

// ---------------------------------------------------------------------------------------
// Penetration model (§3)

// F = kn d^exponent. exponent 1: linear spring; 3/2: Hertz.
struct PenetrationLaw {
  double kn = 1.0;
  double exponent = 1.0;
  double force(double d) const;   // d ≥ 0
  double energy(double d) const;  // ∫_0^d F
  double stiffness(double d) const;  // dF/dd
};
PenetrationLaw linearPenetrationLaw(double kn);
PenetrationLaw hertzPenetrationLaw(double kn);
// Throws InvalidInput naming the field: kn positive and finite, exponent ≥ 1 and finite.
void validatePenetrationLaw(const PenetrationLaw& law, const std::string& what = "law");

// The Hertz constant of two elastic spheres, F = kn d^{3/2} with
//   kn = (4/3) E* sqrt(R*),  1/E* = (1 - ν_A²)/E_A + (1 - ν_B²)/E_B,  1/R* = 1/R_A + 1/R_B.
// A plane (or half-space) is a sphere of infinite radius: pass R_B = +infinity. Throws
// InvalidInput for E ≤ 0, ν outside (-1, 0.5], or R ≤ 0.
double hertzConstant(double E_A, double nu_A, double R_A, double E_B, double nu_B, double R_B);

// Sphere-sphere and sphere-plane contacts of the penetration model, world frame. The point
// is the middle of the overlap along the centre line; the normal pushes A out of B.
Contact3 computePenetrationContactSphereSphere(double rA, const Vec3& p_WA, double rB, const Vec3& p_WB,
                                               const PenetrationLaw& law);
// Plane n·x ≤ d in the world frame (n unit), the solid below it.
Contact3 computePenetrationContactSpherePlane(double rA, const Vec3& p_WA, const Plane3& plane_W,
                                              const PenetrationLaw& law);
Contact2 computePenetrationContactDiskDisk(double rA, const Vec2& p_WA, double rB, const Vec2& p_WB,
                                           const PenetrationLaw& law);

// ---------------------------------------------------------------------------------------
// Whole contacts of the volume model (world poses), as computeContact3 for polyhedra.

Contact3 computeContactSphereSphere(double rA, const Vec3& p_WA, double rB, const Vec3& p_WB,
                                    const ContactDef& def);
Contact3 computeContactSpherePolyhedron(double rA, const Pose3& X_WA, const ConvexPolyhedron& B,
                                        const Pose3& X_WB, const ContactDef& def);
Contact3 computeContactPolyhedronSphere(const ConvexPolyhedron& A, const Pose3& X_WA, double rB,
                                        const Pose3& X_WB, const ContactDef& def);

}  // namespace bullet_ext
