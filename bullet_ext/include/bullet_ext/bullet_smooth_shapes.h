// Polyhedra from Bullet's smooth convex shapes (via tessellation.h), and a capacity-bounded
// polyhedron for large convex hulls.
//
// Margin rule (as in bullet_shapes.h): the solid is the geometric shape the user asked for.
//   - btCylinderShape (X, Y, Z): radius and half height from getHalfExtentsWithMargin()
//     (Bullet stores the extents minus the margin and adds the margin back in its support
//     map); radius = the extent of the first radial axis, as Bullet's own support map (a
//     non-uniform scaling of the two radial axes is not an elliptic cylinder in Bullet either).
//   - btCapsuleShape (X, Y, Z): getRadius() and getHalfHeight() (Bullet's margin is the radius
//     itself, the core is the segment).
//   - btConeShape (X, Y, Z): getRadius() and getHeight() (apex at +height/2 along the up
//     axis); Bullet collides the cone inflated by its margin (0.04 by default), which does not
//     count here.
//   - btMultiSphereShape: the hull of its balls with its local scaling S: the hull of the
//     ellipsoids S(c_i + r_i B), which is what Bullet's support map traces; one ball with a
//     non-uniform scaling is an ellipsoid. Bullet subtracts its margin in the support map and
//     adds it back, so the margin does not change the solid.
//   - btSphereShape: Bullet's radius getRadius() = r · scaling.x; the y and z scalings are
//     ignored by Bullet (its support, margin and AABB are those of that sphere), so a
//     non-uniformly scaled btSphereShape is the sphere of radius r · scaling.x here too, not
//     an ellipsoid (use a one-ball btMultiSphereShape for an ellipsoid).
// The kernel tessellates along z; the polyhedron is rotated to the shape's up axis by a
// cyclic permutation of the axes.
//
// Large hulls: a btConvexHullShape whose hull exceeds the polyhedron capacity is simplified
// to a tolerance (simplifiedHull below): the hull of a subset of its points chosen greedily
// (farthest point first), which lies inside the original hull and within the tolerance of it.
#pragma once

#include <bullet_ext/tessellation.h>

class btCollisionShape;
class btConvexHullShape;

namespace bullet_ext {

// Whether makeSmoothPolyhedron handles the shape (cylinder, capsule, cone, multi-sphere, sphere).
bool isSmoothShape(const btCollisionShape& shape);

// The kernel shape in the z-up frame and the rotation R_SK from that frame to the shape's.
struct SmoothShapeInFrame {
  SmoothShape shape;
  Mat3 R_SK = Mat3::Identity();
};
SmoothShapeInFrame smoothShapeOf(const btCollisionShape& shape);  // throws InvalidInput

// The tessellation of a Bullet smooth shape, in the shape's frame (throws InvalidInput).
Tessellation makeSmoothPolyhedron(const btCollisionShape& shape,
                                  const TessellationDef& def = defaultTessellationDef());

// The tessellation refined in a patch about patch.direction, given in the shape's frame
// (tessellateRefined; throws InvalidInput). Outside the patch it meets the coarse
// definition's tolerance on tessellateRefined's own grid (for spheres and ellipsoids a grid
// with its pole on the patch), not necessarily makeSmoothPolyhedron's polyhedron.
Tessellation makeRefinedSmoothPolyhedron(const btCollisionShape& shape,
                                         const TessellationDef& coarse, const RefinementDef& patch);

// The hull of the shape's scaled points, simplified to fit the capacity when it does not:
// points are added farthest first (from the hull of those already taken) until every point
// lies within tolerance · size of the hull, or the capacity would be exceeded (InvalidInput
// naming the tolerance). tolerance relative to the hull's size, in (0, 0.5).
struct SimplifiedHull {
  ConvexPolyhedron polyhedron;
  int pointsUsed = 0;
  double tolerance = 0.0;   // achieved: largest plane distance of a dropped point outside, / size
  bool simplified = false;  // false: the exact hull fitted
};
SimplifiedHull simplifiedHull(const btConvexHullShape& hull, double tolerance = 1e-3);

}  // namespace bullet_ext
