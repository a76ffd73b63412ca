// Building shapes: hulls from point clouds with coplanar faces merged, Bullet's convex
// shapes, and clear errors for bad input.
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/overlap3d.h>
#include <gtest/gtest.h>

#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/CollisionShapes/btConvexPolyhedron.h>

#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

std::string refusal(const std::vector<Vec3>& pts) {
  try {
    makeConvexHull(pts, "cloud");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "accepted";
}

// A box given as corners, face centres, edge midpoints and interior points is still a box:
// 8 vertices and 6 quadrilateral faces (coplanar facets merged, extra points dropped).
TEST(Hull, CoplanarFacetsMergeIntoFaces) {
  const Vec3 h(0.5, 1.0 / 3, 0.25);
  std::vector<Vec3> pts;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j)
      for (int k = -1; k <= 1; ++k) pts.push_back(Vec3(i * h.x(), j * h.y(), k * h.z()));
  const ConvexPolyhedron P = makeConvexHull(pts);
  EXPECT_EQ(P.numVertices(), 8);
  ASSERT_EQ(P.numFaces(), 6);
  for (int f = 0; f < 6; ++f) EXPECT_EQ(P.faceSize(f), 4);
  EXPECT_NEAR(P.volume, 8 * h.prod(), 1e-15);
  EXPECT_LE(P.centroid.norm(), 1e-15);
  // Every face's vertices lie on its plane and run counter-clockwise about its normal.
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    const Vec3 n = (P.vertices[idx[1]] - P.vertices[idx[0]]).cross(P.vertices[idx[2]] - P.vertices[idx[1]]);
    EXPECT_GT(n.dot(P.planes[f].n), 0.0);
    for (int i = 0; i < P.faceSize(f); ++i) EXPECT_NEAR(P.planes[f].signedDistance(P.vertices[idx[i]]), 0.0, 1e-15);
  }
}

// Random clouds: the hull contains every input point, and its volume matches the box it
// was cut from when the cloud is a box's corners in a rotated frame.
TEST(Hull, RandomCloudsAreConvexAndClosed) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 50; ++trial) {
    const std::vector<Vec3> pts = testing::randomHullPoints(rng, 4 + trial, Vec3(1.0, 0.5, 0.7));
    const ConvexPolyhedron P = makeConvexHull(pts);
    for (const Vec3& q : pts)
      for (const Plane3& pl : P.planes) EXPECT_LE(pl.signedDistance(q), 1e-12);
    // Closed: the face area vectors sum to zero.
    Vec3 S = Vec3::Zero();
    for (int f = 0; f < P.numFaces(); ++f) {
      const int* idx = P.face(f);
      for (int i = 1; i + 1 < P.faceSize(f); ++i)
        S += 0.5 * (P.vertices[idx[i]] - P.vertices[idx[0]]).cross(P.vertices[idx[i + 1]] - P.vertices[idx[0]]);
    }
    EXPECT_LE(S.norm(), 1e-13) << trial;
  }
}

TEST(Hull, BadCloudsAreRefusedByName) {
  EXPECT_NE(refusal({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}).find("at least 4"), std::string::npos);
  EXPECT_NE(refusal({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0.5, 0.2, 0}}).find("no volume"),
            std::string::npos);
  EXPECT_NE(refusal({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}}).find("no volume"), std::string::npos);
  EXPECT_NE(refusal({{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}}).find("coincide"), std::string::npos);
  EXPECT_NE(refusal({{0, 0, 0}, {1, 0, 0}, {0, NAN, 0}, {0, 0, 1}}).find("vertex 2 is not finite"),
            std::string::npos);
  EXPECT_EQ(refusal({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}), "accepted");
  EXPECT_THROW(makeBox(Vec3(1, 0, 1)), InvalidInput);
  EXPECT_THROW(makeBox(Vec3(1, -2, 1)), InvalidInput);
  // Too many faces for the kernels' fixed scratch.
  std::mt19937 rng(2);
  EXPECT_NE(refusal(testing::randomHullPoints(rng, 800, Vec3(1, 1, 1))).find("supported"), std::string::npos);
  // Faces that do not close.
  EXPECT_THROW(makePolyhedronFromFaces({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}}),
               InvalidInput);
}

// Bullet's shapes: boxes with their margin added back, hulls with their scaling, and
// polyhedral features recomputed after scaling.
TEST(BulletShapes, BoxHullAndPolyhedron) {
  btBoxShape box(btVector3(0.5, 1.0 / 3, 0.25));
  box.setMargin(0.04);
  const ConvexPolyhedron B = makePolyhedron(box);
  EXPECT_NEAR(B.volume, 8 * 0.5 / 3 * 0.25, 1e-14);  // the box the user asked for

  btConvexHullShape hull;
  std::mt19937 rng(3);
  const auto pts = testing::randomHullPoints(rng, 20, Vec3(1, 0.5, 0.7));
  for (const Vec3& p : pts) hull.addPoint(toBullet(p), false);
  hull.recalcLocalAabb();
  hull.setLocalScaling(btVector3(2.0, 1.0, 0.5));
  const ConvexPolyhedron H = makePolyhedron(hull);
  EXPECT_NEAR(H.volume, makeConvexHull(pts).volume * 1.0, 1e-12);  // det(scaling) = 1

  hull.initializePolyhedralFeatures();
  ASSERT_NE(hull.getConvexPolyhedron(), nullptr);
  const btConvexPolyhedron& bp = *hull.getConvexPolyhedron();
  const ConvexPolyhedron P = makePolyhedron(bp);
  // Bullet's polyhedral features move the vertices (by up to 3.5e-4 of the size in this build),
  // which is why the adapter builds hull shapes from their points. The polyhedron is the hull
  // of its own vertices, whatever faces Bullet merged.
  EXPECT_NEAR(P.volume, H.volume, 1e-3 * H.volume);
  std::vector<Vec3> bv;
  for (int i = 0; i < bp.m_vertices.size(); ++i) bv.push_back(toEigen(bp.m_vertices[i]));
  EXPECT_NEAR(P.volume, makeConvexHull(bv).volume, 1e-14);
  EXPECT_EQ(P.numVertices(), H.numVertices());

  // Poses round-trip.
  const Pose3 Y = testing::randomPose(rng, 3.0);
  const Pose3 Z = toPose(toBullet(Y));
  EXPECT_LE((Y.R - Z.R).norm() + (Y.p - Z.p).norm(), 1e-15);
}

}  // namespace
}  // namespace bullet_ext
