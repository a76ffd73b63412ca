// The thin adapter from Bullet's convex shapes to bullet_ext polyhedra.
#include <bullet_ext/bullet_shapes.h>

#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/CollisionShapes/btConvexPolyhedron.h>

namespace bullet_ext {

ConvexPolyhedron makePolyhedron(const btBoxShape& box) {
  return makeBox(toEigen(box.getHalfExtentsWithMargin()), "btBoxShape");
}

ConvexPolyhedron makePolyhedron(const btConvexHullShape& hull) {
  std::vector<Vec3> points;
  const btVector3 scale = hull.getLocalScaling();
  for (int i = 0; i < hull.getNumPoints(); ++i) points.push_back(toEigen(hull.getUnscaledPoints()[i] * scale));
  return makeConvexHull(points, "btConvexHullShape");
}

// Bullet merges a polyhedron's facets with an angular tolerance, so its faces are not exactly
// planar (the volume from its faces differed by 3e-4 relative in a test). The hull of its
// vertices is exact, and its faces are merged by bullet_ext's own rule.
ConvexPolyhedron makePolyhedron(const btConvexPolyhedron& poly) {
  std::vector<Vec3> vertices;
  for (int i = 0; i < poly.m_vertices.size(); ++i) vertices.push_back(toEigen(poly.m_vertices[i]));
  return makeConvexHull(vertices, "btConvexPolyhedron");
}

Pose3 toPose(const btTransform& X) {
  Mat3 R;
  const btMatrix3x3& B = X.getBasis();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = B[i][j];
  return {R, toEigen(X.getOrigin())};
}

btTransform toBullet(const Pose3& X) {
  btMatrix3x3 B(X.R(0, 0), X.R(0, 1), X.R(0, 2), X.R(1, 0), X.R(1, 1), X.R(1, 2), X.R(2, 0),
                X.R(2, 1), X.R(2, 2));
  return btTransform(B, toBullet(X.p));
}

}  // namespace bullet_ext
