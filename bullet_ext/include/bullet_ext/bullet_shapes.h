// Polyhedra from Bullet's convex shapes, and Bullet's pose types to ours.
//
// Margin rule (used everywhere in bullet_ext): a shape's solid is its geometric core.
//   - btBoxShape: the full half extents, getHalfExtentsWithMargin() (Bullet stores the
//     extents minus the margin; with the margin added back, the box is the box the user
//     asked for).
//   - btConvexHullShape: the hull of its (scaled) points; the margin, which Bullet keeps
//     outside the points, does not count.
//   - btConvexPolyhedron: the hull of its vertices (Bullet's own faces are merged with an
//     angular tolerance and are not exactly planar).
#pragma once

#include <bullet_ext/polyhedron.h>

#include <LinearMath/btTransform.h>

class btBoxShape;
class btConvexHullShape;
struct btConvexPolyhedron;

namespace bullet_ext {

ConvexPolyhedron makePolyhedron(const btBoxShape& box);
ConvexPolyhedron makePolyhedron(const btConvexHullShape& hull);
ConvexPolyhedron makePolyhedron(const btConvexPolyhedron& polyhedron);

inline Vec3 toEigen(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
inline btVector3 toBullet(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
Pose3 toPose(const btTransform& X);
btTransform toBullet(const Pose3& X);

}  // namespace bullet_ext
