// The 3D overlap kernel: analytic volumes, gradients of V against the area vectors,
// closure, swap symmetry, rigid-motion invariance and the numbered edge cases of overlap3d.h.
#include <bullet_ext/overlap3d.h>
#include <bullet_ext/tessellation.h>
#include <gtest/gtest.h>

#include "../bullet_ext/src/overlap3d_paths.h"
#include "testing/test_shapes.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace bullet_ext {
namespace {

using testing::overlappingPose;
using testing::randomHull;
using testing::randomPose;
using testing::rotationAbout;
using testing::transformed;

// A pose of B in A from two world poses.
Pose3 rel(const Pose3& X_WA, const Pose3& X_WB) { return relativePose(X_WA, X_WB); }

// Express a vector computed in A's frame in world, for comparisons across frames.
void expectVecNear(const Vec3& a, const Vec3& b, double tol, const char* what) {
  EXPECT_LE((a - b).norm(), tol) << what << ": " << a.transpose() << " vs " << b.transpose();
}

// ---------------------------------------------------------------------------------------
// Analytic volumes and centroids

// Two axis-aligned boxes overlap in a box: V, centroid and every face's share are known.
TEST(Overlap3DAnalytic, AxisAlignedBoxes) {
  const Vec3 hA(1.0 / 3, 0.5, 0.4), hB(0.5, 0.25, 0.3);
  const ConvexPolyhedron A = makeBox(hA), B = makeBox(hB);
  const Vec3 p(0.6, -0.2, 0.55);  // B's centre in A
  const Overlap3 o = computeOverlap3(A, B, Pose3(Mat3::Identity(), p));
  // Overlap interval per axis: [max(-hA, p-hB), min(hA, p+hB)].
  const Vec3 lo = (-hA).cwiseMax(p - hB), hi = hA.cwiseMin(p + hB);
  const Vec3 e = hi - lo;
  ASSERT_TRUE(o.overlapping);
  EXPECT_NEAR(o.volume, e.prod(), 1e-15);
  expectVecNear(o.p_AC_A, 0.5 * (lo + hi), 1e-15, "centroid");
  // G_A: A's +x face (x = 1/3 lies inside B's x-range) and +z face; G_B: B's -x, +y?, -z faces.
  // S_A collects A's faces that bound O: +x (area e.y*e.z), +z (area e.x*e.y); the y bounds
  // of O are B's (-y at p.y-hB.y = -0.45 > -0.5 and +y at 0.05 < 0.5).
  const Vec3 SA(e.y() * e.z(), 0.0, e.x() * e.y());
  expectVecNear(o.S_A, SA, 1e-15, "S_A");
  expectVecNear(o.S_B, -SA, 1e-15, "S_B");
  EXPECT_FALSE(o.contained);
}

// A plane cutting the corner of a cube leaves a tetrahedron with legs s: V = s³/6,
// centroid at the corner minus s/4 along each axis, and G_B the equilateral cut
// triangle with area vector -(s²/2)(1,1,1).
TEST(Overlap3DAnalytic, CubeCornerCutByPlane) {
  const double h = 1.0 / 3, s = 0.21;
  const ConvexPolyhedron A = makeBox(Vec3::Constant(h));
  const ConvexPolyhedron B = makeBox(Vec3(5.0, 5.0, 5.0));
  // B's -z face normal, rotated to (-1,-1,-1)/√3, lies on the plane x+y+z = 3h - s.
  const Vec3 n = -Vec3::Ones().normalized();
  const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3(0, 0, -1), n).toRotationMatrix();
  const Vec3 corner = Vec3::Constant(h);
  const Vec3 onPlane = corner - Vec3(s, 0, 0);
  const Pose3 X_AB(R, onPlane - R * Vec3(0, 0, -5.0));
  for (const Pose3& X_WA : {Pose3(), Pose3(rotationAbout(Vec3(1, 2, -1), 0.7), Vec3(3, -2, 8))}) {
    const Pose3 X_WB = X_WA * X_AB;
    const Overlap3 o = computeOverlap3(A, B, rel(X_WA, X_WB));
    ASSERT_TRUE(o.overlapping);
    EXPECT_NEAR(o.volume, s * s * s / 6, 1e-14);
    expectVecNear(o.p_AC_A, corner - Vec3::Constant(s / 4), 1e-13, "centroid");
    expectVecNear(o.S_B, -0.5 * s * s * Vec3::Ones(), 1e-13, "S_B");
    expectVecNear(o.S_A, 0.5 * s * s * Vec3::Ones(), 1e-13, "S_A");
  }
}

// A regular tetrahedron and its point reflection intersect in the octahedron whose
// volume is half the tetrahedron's (the stella octangula), centred on the common centre.
TEST(Overlap3DAnalytic, TwoTetrahedra) {
  const double a = 1.0 / 3;
  const std::vector<Vec3> t1 = {a * Vec3(1, 1, 1), a * Vec3(1, -1, -1), a * Vec3(-1, 1, -1),
                                a * Vec3(-1, -1, 1)};
  std::vector<Vec3> t2;
  for (const Vec3& v : t1) t2.push_back(-v);
  const ConvexPolyhedron A = makeConvexHull(t1), B = makeConvexHull(t2);
  EXPECT_NEAR(A.volume, 8.0 / 3 * a * a * a, 1e-15);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const Pose3 X_WA = randomPose(rng, 10.0);
    const Overlap3 o = computeOverlap3(A, B, rel(X_WA, X_WA));
    EXPECT_NEAR(o.volume, 4.0 / 3 * a * a * a, 1e-14);
    expectVecNear(o.p_AC_A, Vec3::Zero(), 1e-13, "centroid");
    // By symmetry each body's four faces contribute area vectors that cancel.
    expectVecNear(o.S_A, Vec3::Zero(), 1e-13, "S_A");
    EXPECT_FALSE(o.contained);
  }
}

// ---------------------------------------------------------------------------------------
// Gradients: ∂V/∂x_A = S_A and ∂V/∂θ_A = M_A by central differences.

double volumeAfterMovingA(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                          const Vec3& dx, const Vec3& dtheta) {
  // Moving A by (dx, dθ) about its origin, in A's current frame: X_A'B = X_A'A X_AB.
  Mat3 Rd = Mat3::Identity();
  if (dtheta.norm() > 0) Rd = rotationAbout(dtheta, dtheta.norm());
  const Pose3 X_AAp(Rd, dx);
  return computeOverlap3(A, B, X_AAp.inverse() * X_AB).volume;
}

TEST(Overlap3DGradient, FiniteDifferencesMatchAreaVectorsAndMoments) {
  std::mt19937 rng(2024);
  int checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 6 + trial % 20, Vec3(1.0, 0.7, 0.45));
    const ConvexPolyhedron B = (trial % 3 == 0) ? makeBox(Vec3(0.4, 1.0 / 3, 0.6))
                                                : randomHull(rng, 8 + trial % 13, Vec3(0.6, 0.8, 0.5));
    const double frac = std::pow(10.0, -3.0 + 2.5 * (trial % 7) / 6.0);
    const Pose3 X_AB = overlappingPose(rng, A, B, 0.7 * frac, 1.3 * frac);
    const Overlap3 o = computeOverlap3(A, B, X_AB);
    ASSERT_TRUE(o.overlapping) << "trial " << trial;
    const double h = 1e-6;
    Vec3 gx, gt;
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = Vec3::Unit(k) * h;
      gx[k] = (volumeAfterMovingA(A, B, X_AB, e, Vec3::Zero()) -
               volumeAfterMovingA(A, B, X_AB, -e, Vec3::Zero())) / (2 * h);
      gt[k] = (volumeAfterMovingA(A, B, X_AB, Vec3::Zero(), e) -
               volumeAfterMovingA(A, B, X_AB, Vec3::Zero(), -e)) / (2 * h);
    }
    // Central differences: O(h²) truncation plus O(eps V / h) round-off.
    const double scale = o.S_A.norm() + 1e-3 * o.area_A;
    EXPECT_LE((gx - o.S_A).norm(), 1e-5 * scale) << "trial " << trial << " gx " << gx.transpose()
                                                  << " S_A " << o.S_A.transpose();
    EXPECT_LE((gt - o.M_A).norm(), 1e-5 * (o.M_A.norm() + scale))
        << "trial " << trial << " gt " << gt.transpose() << " M_A " << o.M_A.transpose();
    ++checked;
  }
  EXPECT_EQ(checked, 60);
}

// ---------------------------------------------------------------------------------------
// Closure, swap symmetry, invariance, bounds

// Runs (A,B) and (B,A) over random hull pairs and poses and checks every identity the
// kernel must satisfy.
TEST(Overlap3DProperties, ClosureSwapInvarianceAndBounds) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 100; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 5 + trial % 25, Vec3(1.0, 0.8, 0.6));
    const ConvexPolyhedron B = randomHull(rng, 5 + (trial * 7) % 25, Vec3(0.5, 0.9, 1.0 / 3));
    const double frac = std::pow(10.0, -4.0 + 4.0 * (trial % 9) / 8.0);
    const Pose3 X_AB = overlappingPose(rng, A, B, 0.5 * frac, 2.0 * frac);
    const Overlap3 ab = computeOverlap3(A, B, X_AB);
    const Overlap3 ba = computeOverlap3(B, A, X_AB.inverse());
    ASSERT_TRUE(ab.overlapping && ba.overlapping) << "trial " << trial;
    const double V = ab.volume;
    const double area = ab.area_A + ab.area_B;
    const double L = std::cbrt(V) + 1e-3;  // characteristic size of O for round-off scales

    // Closure: S_A + S_B = 0, M_A + M_B = 0.
    EXPECT_LE((ab.S_A + ab.S_B).norm(), 1e-12 * area) << trial;
    EXPECT_LE((ab.M_A + ab.M_B).norm(), 1e-11 * area) << trial;

    // Bounds: 0 < V ≤ min(V_A, V_B); the centroid lies inside both bodies.
    EXPECT_GT(V, 0.0);
    EXPECT_LE(V, std::min(A.volume, B.volume) * (1 + 1e-12));
    for (const Plane3& pl : A.planes) EXPECT_LE(pl.signedDistance(ab.p_AC_A), 1e-12) << trial;
    const Vec3 c_B = X_AB.inverse() * ab.p_AC_A;
    for (const Plane3& pl : B.planes) EXPECT_LE(pl.signedDistance(c_B), 1e-12) << trial;

    // Swap symmetry: the same O seen from B. Area vectors swap sides and rotate into B.
    EXPECT_NEAR(ba.volume, V, 1e-12 * V) << trial;
    expectVecNear(X_AB * ba.p_AC_A, ab.p_AC_A, 1e-11 * L, "swapped centroid");
    expectVecNear(X_AB.R * ba.S_A, ab.S_B, 1e-11 * area, "swapped S");
    // Moments about B's origin, in B, from moments about A's origin: M_B(o) = M_A(o') + (o' - o) × S.
    const Vec3 M_Bside_aboutB = X_AB.R.transpose() * (ab.M_B - X_AB.p.cross(ab.S_B));
    expectVecNear(ba.M_A, M_Bside_aboutB, 1e-10 * area, "swapped moment");

    // Invariance: moving both bodies by one rigid motion (baked into the vertices) changes
    // nothing but the frame the results are expressed in.
    const Pose3 Y = randomPose(rng, 50.0);
    const ConvexPolyhedron A2 = transformed(A, Y), B2 = transformed(B, Y);
    const Overlap3 moved = computeOverlap3(A2, B2, Y * X_AB * Y.inverse());
    EXPECT_NEAR(moved.volume, V, 1e-10 * V) << trial;
    expectVecNear(moved.p_AC_A, Y * ab.p_AC_A, 1e-9 * (L + 50), "moved centroid");
    expectVecNear(moved.S_B, Y.R * ab.S_B, 1e-10 * area, "moved S_B");
  }
}

// Without the volume only G_B is clipped; S_B and M_B are the same numbers.
TEST(Overlap3DProperties, AreaOnlyQueryGivesTheSameAreaVector) {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 30; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 12), B = randomHull(rng, 9);
    const Pose3 X_AB = overlappingPose(rng, A, B, 0.01, 0.2);
    const Overlap3 full = computeOverlap3(A, B, X_AB);
    OverlapQuery3 q;
    q.volume = false;
    const Overlap3 part = computeOverlap3(A, B, X_AB, q);
    ASSERT_TRUE(part.overlapping);
    EXPECT_EQ(part.volume, 0.0);
    expectVecNear(part.S_B, full.S_B, 1e-13, "S_B");
    expectVecNear(part.M_B, full.M_B, 1e-12, "M_B");
    expectVecNear(part.S_A, -full.S_B, 1e-13, "S_A by closure");
  }
}

// ---------------------------------------------------------------------------------------
// Edge cases (numbered as in overlap3d.h)

// 1. Separated: nothing, and the early-out says so.
TEST(Overlap3DEdgeCases, SeparatedAndTouchingGiveNothing) {
  const ConvexPolyhedron A = makeBox(Vec3(0.5, 1.0 / 3, 0.25));
  const ConvexPolyhedron B = makeBox(Vec3(0.2, 0.3, 0.4));
  // Face to face, touching exactly, at several offsets, in both orders.
  for (double dy : {0.0, 0.1, -0.27}) {
    const Pose3 X(Mat3::Identity(), Vec3(0.5 + 0.2, dy, 0.05));
    for (const Overlap3& o : {computeOverlap3(A, B, X), computeOverlap3(B, A, X.inverse())}) {
      EXPECT_FALSE(o.overlapping);
      EXPECT_EQ(o.volume, 0.0);
      EXPECT_EQ(o.S_B.norm(), 0.0);
    }
  }
  // Edge on face, and vertex on face: touching, no volume.
  const Mat3 R45 = rotationAbout(Vec3::UnitY(), M_PI / 4);
  const Pose3 edge(R45, Vec3(0.0, 0.1, 0.25 + 0.2 * std::sqrt(2.0)));
  EXPECT_FALSE(computeOverlap3(A, makeBox(Vec3(0.2, 0.3, 0.2)), edge).overlapping);
  // Separated along an edge-edge axis only: A (turned 45° about x) has its top edge along x,
  // B (turned 45° about y) its bottom edge along y, 1 % apart along z, and no face plane of
  // either separates them. The bounding-box test's edge axes prove it; the clipping agrees.
  const ConvexPolyhedron C = makeBox(Vec3::Constant(0.5));
  const Pose3 X_WA(rotationAbout(Vec3::UnitX(), M_PI / 4), Vec3::Zero());
  const Pose3 X_WB(rotationAbout(Vec3::UnitY(), M_PI / 4), Vec3(0, 0, 1.01 * std::sqrt(2.0)));
  EXPECT_TRUE(provablySeparated3(C, C, rel(X_WA, X_WB)));
  EXPECT_FALSE(computeOverlap3(C, C, rel(X_WA, X_WB)).overlapping);
  EXPECT_FALSE(computeOverlap3(C, C, rel(X_WB, X_WA)).overlapping);
  // Moved 2 % closer they do overlap, edge across edge.
  const Pose3 X_WB2(X_WB.R, Vec3(0, 0, 0.99 * std::sqrt(2.0)));
  EXPECT_FALSE(provablySeparated3(C, C, rel(X_WA, X_WB2)));
  EXPECT_TRUE(computeOverlap3(C, C, rel(X_WA, X_WB2)).overlapping);
  // Far apart: the bounding spheres decide.
  EXPECT_TRUE(provablySeparated3(A, B, Pose3(Mat3::Identity(), Vec3(5, 0, 0))));
  EXPECT_FALSE(provablySeparated3(A, B, Pose3(Mat3::Identity(), Vec3(0.6, 0, 0))));
}

// 2. Regression: equal boxes lined up exactly share their side faces. Counting those faces
// on both bodies double-counted the boundary (the area vector came out 5/3 too large).
TEST(Overlap3DEdgeCases, CoplanarFacesCountOnce) {
  const Vec3 h(0.2, 0.3, 1.0 / 3);
  const ConvexPolyhedron A = makeBox(h), B = makeBox(h);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 4; ++trial) {
    const Pose3 X_WA = randomPose(rng, 100.0);
    const double d = 0.05;  // overlap depth along z, side faces exactly coplanar
    const Pose3 X_WB = X_WA * Pose3(Mat3::Identity(), Vec3(0, 0, 2 * h.z() - d));
    const Overlap3 ab = computeOverlap3(A, B, rel(X_WA, X_WB));
    const Overlap3 ba = computeOverlap3(B, A, rel(X_WB, X_WA));
    for (const Overlap3* o : {&ab, &ba}) {
      EXPECT_NEAR(o->volume, 4 * h.x() * h.y() * d, 1e-12);
      // S_B is exactly the bottom face of B (area 4 hx hy); the shared side faces close O
      // on A's side with zero net area vector.
      EXPECT_NEAR(o->S_B.norm(), 4 * h.x() * h.y(), 1e-11);
      EXPECT_NEAR(o->area_A + o->area_B, 2 * 4 * h.x() * h.y() + 2 * (2 * h.x() + 2 * h.y()) * d, 1e-11);
    }
  }
}

// 3. One body wholly inside the other, and identical bodies at identical poses.
TEST(Overlap3DEdgeCases, ContainedGivesNoAreaVector) {
  const ConvexPolyhedron big = makeBox(Vec3(1.0, 0.8, 0.7));
  const ConvexPolyhedron small = makeBox(Vec3(0.1, 0.2, 1.0 / 7));
  const Pose3 X(rotationAbout(Vec3(1, 1, 0), 0.4), Vec3(0.3, -0.2, 0.1));
  for (const Overlap3& o : {computeOverlap3(big, small, X), computeOverlap3(small, big, X.inverse())}) {
    EXPECT_TRUE(o.overlapping);
    EXPECT_TRUE(o.contained);
    EXPECT_NEAR(o.volume, small.volume, 1e-14);
    EXPECT_LE(o.S_A.norm(), 1e-14);
    EXPECT_LE(o.S_B.norm(), 1e-14);
  }
  std::mt19937 rng(3);
  const ConvexPolyhedron H = randomHull(rng, 17);
  const Pose3 X_W = randomPose(rng, 1e4);
  const Overlap3 same = computeOverlap3(H, H, rel(X_W, X_W));
  EXPECT_TRUE(same.contained);
  EXPECT_NEAR(same.volume, H.volume, 1e-12 * H.volume);
  EXPECT_LE(same.S_A.norm(), 1e-12);
}

// Faces shared by both bodies up to a tiny turn, on the general path (hulls, not boxes): two
// cubes of side 2 offset by 1, B turned by 1e-12 to 1e-9 rad about random axes, V = 4 up to
// the turn, in both orders; and a tessellated ellipsoid on itself. The reference is the
// geometry; the bounds are the documented accuracy (inside_rules.h), about 3x the worst
// measured. Regression: the shared side faces were dropped by both bodies, V = 2.67 at 1e-12
// and 7-30 % off at 1e-11, 5e-4 at 1e-9; the ellipsoid lost 0.5 % at 1e-9.
TEST(Overlap3DEdgeCases, NearlySharedFacesOnTheGeneralPath) {
  std::vector<Vec3> corners;
  for (int i = 0; i < 8; ++i) corners.emplace_back(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
  const ConvexPolyhedron H = makeConvexHull(corners);
  ASSERT_FALSE(H.isBox);
  const ConvexPolyhedron E = tessellate(ellipsoidShape(Vec3(1, 0.6, 0.4))).polyhedron;
  std::mt19937 rng(31);
  std::normal_distribution<double> g;
  for (const double angle : {1e-12, 1e-11, 1e-10, 1e-9}) {
    double worstV = 0, worstSwap = 0, worstClosure = 0, worstE = 0;
    for (int t = 0; t < 60; ++t) {
      const Vec3 axis = Vec3(g(rng), g(rng), g(rng)).normalized();
      const Pose3 X(rotationAbout(axis, angle), Vec3(1, 0, 0));
      const Overlap3 ab = computeOverlap3(H, H, X), ba = computeOverlap3(H, H, X.inverse());
      worstV = std::max(worstV, std::abs(ab.volume - 4.0) / 4.0);
      worstSwap = std::max(worstSwap, std::abs(ab.volume - ba.volume) / 4.0);
      worstClosure = std::max({worstClosure, (ab.S_A + ab.S_B).norm(), (ba.S_A + ba.S_B).norm()});
      const Overlap3 e = computeOverlap3(E, E, Pose3(rotationAbout(axis, angle), Vec3::Zero()));
      worstE = std::max(worstE, std::abs(e.volume - E.volume) / E.volume);
    }
    char key[64], value[32];
    std::snprintf(key, sizeof key, "worst_volume_error_at_%.0e_rad", angle);
    std::snprintf(value, sizeof value, "%.2e", worstV);
    RecordProperty(key, value);
    EXPECT_LE(worstV, 3e-5) << angle;
    EXPECT_LE(worstSwap, 5e-5) << angle;
    EXPECT_LE(worstClosure, 1e-4) << angle;  // of a surface area 16
    EXPECT_LE(worstE, 3e-5) << angle;
    if (angle == 1e-12) {
      EXPECT_LE(worstV, 1e-9);
    }
  }
}

// Near-parallel faces (1e-9 rad) and slivers: V is the wedge's analytic volume.
TEST(Overlap3DEdgeCases, NearParallelFacesAndSlivers) {
  const Vec3 h(0.5, 0.4, 0.3);
  const ConvexPolyhedron A = makeBox(h), B = makeBox(Vec3(0.6, 0.6, 0.2));
  for (double tilt : {1e-9, 1e-7, 1e-5}) {
    // B's bottom face tilted by `tilt` about y, touching A's top face along the line x = 0.5 (A's
    // +x edge), with depth growing towards -x: a wedge of length 1 (A's x extent) and width 0.8.
    const Mat3 R = rotationAbout(Vec3::UnitY(), -tilt);
    const Vec3 bottomEdge(0.5, 0.0, 0.3);  // where B's bottom face meets A's top face
    const Vec3 p = bottomEdge - R * Vec3(0.6 - 0.1, 0.0, -0.2);  // B's point (0.5,0,-0.2) there
    const Pose3 X(R, p);
    const Overlap3 o = computeOverlap3(A, B, X);
    // Depth at x: (0.5 - x) tan(tilt), over x in [-0.5, 0.5]: V = 0.8 * tan(tilt) * 1²/2.
    const double V = 0.8 * std::tan(tilt) * 0.5;
    ASSERT_TRUE(o.overlapping) << tilt;
    EXPECT_NEAR(o.volume, V, 1e-6 * V) << tilt;
    // The force direction is B's face normal: the area vector is almost exactly -z * area.
    EXPECT_NEAR(o.S_B.z(), -0.8, 1e-6);
    const Overlap3 ba = computeOverlap3(B, A, X.inverse());
    EXPECT_NEAR(ba.volume, V, 1e-6 * V);
  }
}

// Sizes from 1e-3 to 1e3 and positions far from the origin: the relative answer holds.
TEST(Overlap3DEdgeCases, ScaleAndFarFromOrigin) {
  std::mt19937 rng(17);
  const auto ptsA = testing::randomHullPoints(rng, 14, Vec3(1.0, 0.7, 0.5));
  const auto ptsB = testing::randomHullPoints(rng, 10, Vec3(0.6, 0.6, 0.9));
  const ConvexPolyhedron A1 = makeConvexHull(ptsA), B1 = makeConvexHull(ptsB);
  const Pose3 X_AB = overlappingPose(rng, A1, B1, 0.02, 0.05);
  const Overlap3 ref = computeOverlap3(A1, B1, X_AB);
  for (double s : {1e-3, 1.0 / 3, 1e3}) {
    std::vector<Vec3> a, b;
    for (const Vec3& v : ptsA) a.push_back(s * v);
    for (const Vec3& v : ptsB) b.push_back(s * v);
    const ConvexPolyhedron A = makeConvexHull(a), B = makeConvexHull(b);
    for (double far : {0.0, 1e4}) {
      const Pose3 X_WA(rotationAbout(Vec3(2, -1, 3), 1.1), Vec3(far, -far, 0.5 * far));
      const Pose3 X_WB = X_WA * Pose3(X_AB.R, s * X_AB.p);
      const Overlap3 o = computeOverlap3(A, B, rel(X_WA, X_WB));
      // Round-off in X_AB at |p| = 1e4 is ~1e-12 absolute, ~1e-9 of the smallest size.
      const double tol = (far > 0 ? 1e-12 * far / s : 0.0) + 1e-12;
      EXPECT_NEAR(o.volume / (s * s * s), ref.volume, 50 * tol * ref.volume) << s << " " << far;
      EXPECT_LE((o.S_B / (s * s) - ref.S_B).norm(), 50 * tol * ref.S_B.norm()) << s << " " << far;
    }
  }
}

// ---------------------------------------------------------------------------------------
// The half-space kernel (static planes)

// The corner of a cube below a plane: the same tetrahedron as CubeCornerCutByPlane.
TEST(OverlapHalfspace, CubeCorner) {
  const double h = 1.0 / 3, s = 0.21;
  const ConvexPolyhedron A = makeBox(Vec3::Constant(h));
  Plane3 plane;
  plane.n = -Vec3::Ones().normalized();
  plane.d = -(3 * h - s) / std::sqrt(3.0);
  const Overlap3 o = computeOverlapHalfspace3(A, plane);
  ASSERT_TRUE(o.overlapping);
  EXPECT_NEAR(o.volume, s * s * s / 6, 1e-15);
  expectVecNear(o.p_AC_A, Vec3::Constant(h - s / 4), 1e-14, "centroid");
  expectVecNear(o.S_B, -0.5 * s * s * Vec3::Ones(), 1e-14, "S_B");
  // Separated, touching and wholly inside.
  plane.d = -3 * h / std::sqrt(3.0);
  EXPECT_FALSE(computeOverlapHalfspace3(A, plane).overlapping);
  plane.d = 10.0;
  const Overlap3 in = computeOverlapHalfspace3(A, plane);
  EXPECT_TRUE(in.contained);
  EXPECT_NEAR(in.volume, A.volume, 1e-14);
  EXPECT_EQ(in.S_B.norm(), 0.0);
}

// The half-space agrees with a huge box whose face is the plane, and its area vector is
// the gradient of V.
TEST(OverlapHalfspace, AgreesWithHugeBoxAndGradient) {
  std::mt19937 rng(12);
  const ConvexPolyhedron big = makeBox(Vec3::Constant(50.0));
  for (int trial = 0; trial < 20; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 8 + trial);
    const Vec3 n = testing::randomRotation(rng) * Vec3::UnitZ();
    std::uniform_real_distribution<double> u(-0.5, 0.3);
    Plane3 plane;
    plane.n = n;
    plane.d = u(rng);
    // The huge box with its +z face on the plane.
    const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), n).toRotationMatrix();
    const Pose3 X_AB(R, n * (plane.d - 50.0));
    const Overlap3 hs = computeOverlapHalfspace3(A, plane);
    const Overlap3 bx = computeOverlap3(A, big, X_AB);
    ASSERT_EQ(hs.overlapping, bx.overlapping) << trial;
    if (!hs.overlapping) continue;
    EXPECT_NEAR(hs.volume, bx.volume, 1e-11) << trial;
    expectVecNear(hs.S_B, bx.S_B, 1e-11, "S_B");
    expectVecNear(hs.M_B, bx.M_B, 1e-10, "M_B");
    const double hstep = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Plane3 p1 = plane, p2 = plane;
      // Moving A by +e is moving the plane by -e in A's frame.
      p1.d -= n[k] * hstep;
      p2.d += n[k] * hstep;
      const double g = (computeOverlapHalfspace3(A, p1).volume - computeOverlapHalfspace3(A, p2).volume) / (2 * hstep);
      EXPECT_NEAR(g, hs.S_A[k], 1e-6 * (hs.S_A.norm() + 1e-3)) << trial;
    }
  }
}

// Two boxes take their own path (clipped in each other's frame); the same boxes built as
// hulls of their corners take the general one. Both must agree on every output.
// Two computations of one overlap agree (volumes relative to volumeScale).
void expectSameOverlap(const Overlap3& o, const Overlap3& g, double volumeScale, int trial) {
  ASSERT_EQ(o.overlapping, g.overlapping) << trial;
  EXPECT_EQ(o.contained, g.contained) << trial;
  const double s = o.area_A + o.area_B;
  EXPECT_NEAR(o.volume, g.volume, 1e-12 * volumeScale) << trial;
  EXPECT_LE((o.p_AC_A - g.p_AC_A).norm(), 1e-10) << trial;
  EXPECT_LE((o.S_A - g.S_A).norm(), 1e-12 * s) << trial;
  EXPECT_LE((o.S_B - g.S_B).norm(), 1e-12 * s) << trial;
  EXPECT_LE((o.M_A - g.M_A).norm(), 1e-12 * s) << trial;
  EXPECT_LE((o.M_B - g.M_B).norm(), 1e-12 * s) << trial;
  EXPECT_NEAR(o.area_A, g.area_A, 1e-12 * s) << trial;
  EXPECT_NEAR(o.area_B, g.area_B, 1e-12 * s) << trial;
}

// The box path clips A's side only when O comes near both planes of one of A's axes; the
// poses run from depth 1e-4 to 1 of the size, so both branches are reached (checked).
TEST(Overlap3DBoxes, BoxPathAgreesWithTheGeneralPath) {
  std::mt19937 rng(68);
  const ConvexPolyhedron A = makeBox(Vec3(0.5, 1.0 / 3, 0.7)), B = makeBox(Vec3(0.4, 0.6, 0.25));
  const ConvexPolyhedron hA = makeConvexHull(A.vertices), hB = makeConvexHull(B.vertices);
  ASSERT_TRUE(A.isBox && !hA.isBox);
  long both = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double frac = std::pow(10.0, -4.0 + 4.0 * (trial % 9) / 8.0);
    const Pose3 X = overlappingPose(rng, A, B, 0.7 * frac, 1.3 * frac);
    for (const bool volume : {true, false}) {
      OverlapQuery3 q;
      q.volume = volume;
      const long before = internal::boxBothSidesCount();
      const Overlap3 o = computeOverlap3(A, B, X, q);
      both += internal::boxBothSidesCount() - before;
      expectSameOverlap(o, computeOverlap3(hA, hB, X, q), A.volume, trial);
    }
  }
  // 200 calls with the volume: some, not most, clipped both sides.
  EXPECT_GT(both, 0);
  EXPECT_LT(both, 100);
}

// Most shallow contacts of two boxes are tetrahedra (a corner of either through a face of the
// other, or an edge of each across the other), which the box path integrates without clipping
// when the tetrahedron's corners prove it is all of O (boxTetra in overlap3d.cpp). The
// reference is the same path with the tetrahedra clipped (setBoxTetraPath(false)); the poses
// run from depth 1e-4 to 0.3 of the size in both orders, so every kind is taken and many poses
// fall through to the clipping (checked).
TEST(Overlap3DBoxes, TetrahedraAgreeWithClipping) {
  std::mt19937 rng(71);
  const ConvexPolyhedron A = makeBox(Vec3(0.5, 1.0 / 3, 0.7)), B = makeBox(Vec3(0.4, 0.6, 0.25));
  const internal::BoxTetraKind kinds[] = {internal::BoxTetraKind::CornerOfB,
                                          internal::BoxTetraKind::CornerOfA,
                                          internal::BoxTetraKind::Edges};
  long taken[3] = {0, 0, 0}, calls = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const double frac = std::pow(10.0, -4.0 + 3.5 * (trial % 8) / 7.0);
    const Pose3 X_AB = overlappingPose(rng, A, B, 0.7 * frac, 1.3 * frac);
    for (const bool swap : {false, true}) {
      const ConvexPolyhedron& P = swap ? B : A;
      const ConvexPolyhedron& Q = swap ? A : B;
      const Pose3 X = swap ? X_AB.inverse() : X_AB;
      for (const bool volume : {true, false}) {
        OverlapQuery3 q;
        q.volume = volume;
        long before[3];
        for (int k = 0; k < 3; ++k) before[k] = internal::boxTetraCount(kinds[k]);
        const Overlap3 o = computeOverlap3(P, Q, X, q);
        for (int k = 0; k < 3; ++k) taken[k] += internal::boxTetraCount(kinds[k]) - before[k];
        internal::setBoxTetraPath(false);
        const Overlap3 c = computeOverlap3(P, Q, X, q);
        internal::setBoxTetraPath(true);
        expectSameOverlap(o, c, A.volume, trial);
        ++calls;
      }
    }
  }
  // Each kind is taken (84, 84 and 200 of the 1200 calls), and the clipping is reached too.
  for (int k = 0; k < 3; ++k) EXPECT_GT(taken[k], calls / 20) << k;
  const long all = taken[0] + taken[1] + taken[2];
  EXPECT_GT(all, calls / 5);
  EXPECT_LT(all, calls / 2);
}

// Poses where O reaches both planes of an axis of each box, so that both sides are clipped in
// either order: two bars crossed like a plus sign (O spans A's width in y and B's in x), flat
// and tilted, against the general path.
TEST(Overlap3DBoxes, CrossedBarsClipBothSides) {
  const ConvexPolyhedron A = makeBox(Vec3(0.9, 0.2, 0.25)), B = makeBox(Vec3(0.2, 0.8, 1.0 / 3));
  const ConvexPolyhedron hA = makeConvexHull(A.vertices), hB = makeConvexHull(B.vertices);
  const Pose3 poses[] = {
      {Mat3(Eigen::AngleAxisd(0.01, Vec3(0.3, 1.0, 0.2).normalized())), Vec3(0.05, 0.02, 0.55)},
      {Mat3(Eigen::AngleAxisd(0.4, Vec3(0.1, 0.2, 1.0).normalized())), Vec3(-0.03, 0.01, 0.4)}};
  for (const Pose3& X_AB : poses) {
    for (const bool swap : {false, true}) {
      const ConvexPolyhedron& P = swap ? B : A;
      const ConvexPolyhedron& Q = swap ? A : B;
      const Pose3 X = swap ? X_AB.inverse() : X_AB;
      const long before = internal::boxBothSidesCount();
      const Overlap3 o = computeOverlap3(P, Q, X);
      const Overlap3 g = computeOverlap3(swap ? hB : hA, swap ? hA : hB, X);
      EXPECT_EQ(internal::boxBothSidesCount() - before, 1) << swap;
      ASSERT_TRUE(o.overlapping && g.overlapping) << swap;
      const double s = o.area_A + o.area_B;
      EXPECT_NEAR(o.volume, g.volume, 1e-12 * A.volume) << swap;
      EXPECT_LE((o.p_AC_A - g.p_AC_A).norm(), 1e-10) << swap;
      EXPECT_LE((o.S_B - g.S_B).norm(), 1e-12 * s) << swap;
      EXPECT_LE((o.M_B - g.M_B).norm(), 1e-12 * s) << swap;
      EXPECT_NEAR(o.area_A, g.area_A, 1e-12 * s) << swap;
    }
  }
}

// ---------------------------------------------------------------------------------------
// Large bodies: the kernel touches only the faces near the contact (overlap3d.h, step 3).

// An n-sided cylinder: the hull of n points on each of two rim circles, turned by `phase`.
ConvexPolyhedron cylinderHull(int n, double radius, double halfHeight, double phase) {
  std::vector<Vec3> pts;
  for (int k = 0; k < n; ++k) {
    const double a = phase + 2.0 * M_PI * k / n;
    pts.emplace_back(radius * std::cos(a), radius * std::sin(a), -halfHeight);
    pts.emplace_back(radius * std::cos(a), radius * std::sin(a), halfHeight);
  }
  return makeConvexHull(pts, "cylinder");
}

// A box against hulls and cylinders on the small-body path, where the other body's faces are
// clipped by the box's axis-aligned planes and the box's side comes from closure when O comes
// near at most one face of the box per axis: against the same box as a general hull, with the
// box first and second, from depth 1e-4 to 1 of the size. The one-sided branch must be taken
// in most calls of each order, and not in all.
TEST(Overlap3DBoxes, BoxAgainstSmallBodiesAgreesWithTheGeneralPath) {
  std::mt19937 rng(71);
  const ConvexPolyhedron A = makeBox(Vec3(0.5, 1.0 / 3, 0.7));
  const ConvexPolyhedron hA = makeConvexHull(A.vertices);
  ASSERT_TRUE(A.isBox && !hA.isBox);
  long boxFirst = 0, boxSecond = 0;
  const int trials = 150;
  for (int trial = 0; trial < trials; ++trial) {
    const ConvexPolyhedron B = trial % 3 == 2 ? cylinderHull(8 + trial % 13, 0.3, 0.45, 0.1 * trial)
                                              : randomHull(rng, 6 + trial % 30);
    const double frac = std::pow(10.0, -4.0 + 4.0 * (trial % 9) / 8.0);
    const Pose3 X = overlappingPose(rng, A, B, 0.7 * frac, 1.3 * frac);
    // Every call overlaps, so it takes the one-sided branch unless it clips both sides.
    long before = internal::boxSmallBothSidesCount();
    const Overlap3 o = computeOverlap3(A, B, X);
    boxFirst += 1 - (internal::boxSmallBothSidesCount() - before);
    EXPECT_TRUE(o.overlapping) << trial;
    expectSameOverlap(o, computeOverlap3(hA, B, X), A.volume, trial);
    before = internal::boxSmallBothSidesCount();
    const Overlap3 r = computeOverlap3(B, A, X.inverse());
    boxSecond += 1 - (internal::boxSmallBothSidesCount() - before);
    EXPECT_TRUE(r.overlapping) << trial;
    expectSameOverlap(r, computeOverlap3(B, hA, X.inverse()), A.volume, trial);
  }
  EXPECT_GT(boxFirst, trials / 2);
  EXPECT_LT(boxFirst, trials);
  EXPECT_GT(boxSecond, trials / 2);
  EXPECT_LT(boxSecond, trials);
}

// REFERENCE: the vertices of A ∩ B are endpoints of the edges of one body clipped by all the
// other body's half-spaces (Cyrus-Beck, no culling); the hull of those points (makeConvexHull,
// whose mass properties the shape tests check) gives V and the centroid. Returns V = 0 when
// fewer than four points survive or they span no volume.
struct Reference {
  double volume = 0.0;
  Vec3 centroid = Vec3::Zero();
};

void clippedEdgePoints(const ConvexPolyhedron& P, const Pose3& X_AP, const ConvexPolyhedron& Q,
                       const Pose3& X_AQ, std::vector<Vec3>& out) {
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    for (int i = 0; i < P.faceSize(f); ++i) {
      const Vec3 a = X_AP * P.vertices[idx[i]];
      const Vec3 b = X_AP * P.vertices[idx[(i + 1) % P.faceSize(f)]];
      double t0 = 0.0, t1 = 1.0;
      for (const Plane3& pl : Q.planes) {
        const Vec3 n = X_AQ.R * pl.n;
        const double d = pl.d + n.dot(X_AQ.p);
        const double da = n.dot(a) - d, db = n.dot(b) - d;
        if (da > 0 && db > 0) {
          t1 = -1.0;
          break;
        }
        if (da <= 0 && db <= 0) continue;
        const double t = da / (da - db);
        if (da > 0) t0 = std::max(t0, t);
        else t1 = std::min(t1, t);
      }
      if (t0 <= t1) {
        out.push_back(a + t0 * (b - a));
        out.push_back(a + t1 * (b - a));
      }
    }
  }
}

Reference referenceOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB) {
  std::vector<Vec3> pts;
  clippedEdgePoints(A, Pose3(), B, X_AB, pts);
  clippedEdgePoints(B, X_AB, A, Pose3(), pts);
  Reference r;
  if (pts.size() < 4) return r;
  try {
    const ConvexPolyhedron O = makeConvexHull(pts, "reference");
    r.volume = O.volume;
    r.centroid = O.centroid;
  } catch (const InvalidInput&) {
  }
  return r;
}

void expectMatchesReference(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                            const std::string& what) {
  const Reference ref = referenceOverlap(A, B, X_AB);
  const double size = std::max(A.size, B.size);
  const double Vmin = std::min(A.volume, B.volume);
  // As (A, B) and as (B, A), the second's results moved back into A.
  const Overlap3 ab = computeOverlap3(A, B, X_AB);
  const Overlap3 ba = computeOverlap3(B, A, X_AB.inverse());
  for (const Overlap3* o : {&ab, &ba}) {
    const bool swapped = o == &ba;
    const std::string tag = what + (swapped ? " (B,A)" : " (A,B)");
    if (ref.volume <= 1e-9 * Vmin) {
      EXPECT_LE(o->volume, 1e-9 * Vmin) << tag;
      continue;
    }
    ASSERT_TRUE(o->overlapping) << tag;
    EXPECT_NEAR(o->volume, ref.volume, 1e-9 * ref.volume) << tag;
    const Vec3 c = swapped ? Vec3(X_AB * o->p_AC_A) : o->p_AC_A;
    EXPECT_LE((c - ref.centroid).norm(), 1e-9 * size) << tag;
    EXPECT_LE((o->S_A + o->S_B).norm(), 1e-11 * (o->area_A + o->area_B)) << tag;
  }
}

// B moved out of A along the line between their centroids, from an overlapping pose (the
// volume a fraction in `overlap` of the smaller body) in `steps` steps of `stepLength`, for
// `trials` random poses: every step against the reference, both orders.
void expectLeavingMatchesReference(std::mt19937& rng, const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                                   std::pair<double, double> overlap, int trials, int steps, double stepLength) {
  for (int trial = 0; trial < trials; ++trial) {
    const Pose3 X0 = overlappingPose(rng, A, B, overlap.first, overlap.second);
    const Vec3 u = (X0 * B.centroid - A.centroid).normalized();
    for (int step = 0; step < steps; ++step) {
      const Pose3 X(X0.R, X0.p + stepLength * step * u);
      expectMatchesReference(A, B, X, "trial " + std::to_string(trial) + " step " + std::to_string(step));
    }
  }
}

TEST(Overlap3DLarge, CylindersAndBigHullsMatchTheUnculledReference) {
  std::mt19937 rng(64);
  const ConvexPolyhedron C1 = cylinderHull(64, 0.4, 0.3, 0.0);
  const ConvexPolyhedron C2 = cylinderHull(64, 1.0 / 3, 0.35, 0.02);
  const ConvexPolyhedron H1 = randomHull(rng, 500, Vec3(1.0, 0.8, 0.6));
  const ConvexPolyhedron H2 = randomHull(rng, 500, Vec3(0.7, 0.9, 0.5));
  ASSERT_GT(C1.numFaces(), 64);  // past the small bodies' path
  ASSERT_GT(H1.numFaces(), 900);
  const std::pair<const ConvexPolyhedron*, const ConvexPolyhedron*> pairs[] = {
      {&C1, &C2}, {&H1, &H2}, {&C1, &H2}};
  int trial = 0;
  for (const auto& [A, B] : pairs) {
    for (const double frac : {3e-3, 3e-2, 0.3}) {
      const Pose3 X_AB = overlappingPose(rng, *A, *B, 0.7 * frac, 1.3 * frac);
      expectMatchesReference(*A, *B, X_AB, "trial " + std::to_string(trial++));
    }
  }
}

// Long crossed cylinders: their side faces are long thin strips whose bounding balls reach
// far past the contact, so the culled pass also tests the faces' boxes (axis-aligned, then
// oriented). Regression: those box tests must never drop a face of the overlap.
TEST(Overlap3DLarge, LongCrossedCylindersMatchTheUnculledReference) {
  const ConvexPolyhedron C = cylinderHull(96, 0.3, 0.6, 0.0);
  ASSERT_GT(C.numFaces(), 64);
  const Mat3 crossed = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()).toRotationMatrix();
  int trial = 0;
  for (const double angle : {0.0, 0.13, -0.29, 0.7}) {
    for (const double depth : {0.006, 0.06}) {
      const Mat3 R_AB = Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix() * crossed;
      const Pose3 X_AB(R_AB, Vec3(0.01, 0.6 - depth, -0.02));
      expectMatchesReference(C, C, X_AB, "crossed trial " + std::to_string(trial++));
    }
  }
}

// Long crossed cylinders moved apart through first touch (depth 0.012 to a gap of 0.01): the
// side strips' boxes still meet the other body's bounds after the bodies part, so the culled
// pass must report nothing there. Every step agrees with the reference, both orders.
TEST(Overlap3DLarge, CrossedCylindersApartThroughFirstTouch) {
  const ConvexPolyhedron C = cylinderHull(96, 0.3, 0.6, 0.0);
  const Mat3 crossed = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()).toRotationMatrix();
  int trial = 0;
  for (const double angle : {0.21, -0.37}) {
    const Mat3 R_AB = Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix() * crossed;
    for (int step = 0; step < 12; ++step) {
      const Pose3 X_AB(R_AB, Vec3(0.013, 0.6 - 0.012 + 0.002 * step, -0.017));
      expectMatchesReference(C, C, X_AB, "trial " + std::to_string(trial) + " step " + std::to_string(step));
    }
    ++trial;
  }
}

// Moving B away from A through first touch: every step agrees with the reference, including
// the apart steps whose bounds still overlap (the culled pass must report nothing there).
TEST(Overlap3DLarge, ApproachThroughFirstTouch) {
  std::mt19937 rng(65);
  const ConvexPolyhedron A = randomHull(rng, 300, Vec3(1.0, 0.8, 0.6));
  const ConvexPolyhedron B = cylinderHull(48, 0.4, 0.3, 0.1);
  // Five trials: with this seed the fourth meets a step where the culled pass has no witness
  // and the unculled pass decides.
  expectLeavingMatchesReference(rng, A, B, {0.05, 0.1}, 5, 12, 0.02);
}

TEST(Overlap3DLarge, FiniteDifferencesOnLargeBodies) {
  std::mt19937 rng(66);
  const ConvexPolyhedron A = cylinderHull(64, 0.4, 0.3, 0.0);
  const ConvexPolyhedron B = randomHull(rng, 400, Vec3(0.6, 0.5, 0.45));
  for (int trial = 0; trial < 4; ++trial) {
    const Pose3 X_AB = overlappingPose(rng, A, B, 0.02, 0.1);
    const Overlap3 o = computeOverlap3(A, B, X_AB);
    ASSERT_TRUE(o.overlapping) << trial;
    const double h = 1e-6;
    Vec3 gx, gt;
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = Vec3::Unit(k) * h;
      gx[k] = (volumeAfterMovingA(A, B, X_AB, e, Vec3::Zero()) -
               volumeAfterMovingA(A, B, X_AB, -e, Vec3::Zero())) / (2 * h);
      gt[k] = (volumeAfterMovingA(A, B, X_AB, Vec3::Zero(), e) -
               volumeAfterMovingA(A, B, X_AB, Vec3::Zero(), -e)) / (2 * h);
    }
    const double scale = o.S_A.norm() + 1e-3 * o.area_A;
    EXPECT_LE((gx - o.S_A).norm(), 1e-5 * scale) << trial;
    EXPECT_LE((gt - o.M_A).norm(), 1e-5 * (o.M_A.norm() + scale)) << trial;
  }
}

// Edge case 3b: a small body deep inside a large one, no face of the large one near it (the
// culled face list is empty), and the same small body just outside.
TEST(Overlap3DLarge, SmallBodyDeepInsideOrJustOutsideALargeOne) {
  std::mt19937 rng(67);
  const ConvexPolyhedron big = randomHull(rng, 400, Vec3(1.0, 0.9, 0.8));
  const ConvexPolyhedron small = makeBox(Vec3(0.05, 1.0 / 30, 0.04));
  const Pose3 inside(rotationAbout(Vec3(1, 2, 3), 0.7), Vec3(0.1, -0.05, 0.08));
  for (const Overlap3& o :
       {computeOverlap3(big, small, inside), computeOverlap3(small, big, inside.inverse())}) {
    EXPECT_TRUE(o.overlapping);
    EXPECT_TRUE(o.contained);
    EXPECT_NEAR(o.volume, small.volume, 1e-12 * small.volume);
    EXPECT_LE(o.S_B.norm(), 1e-12);
  }
  // Inside the big body's bounds but outside the body: beyond the big hull's support point
  // along a diagonal, within its bounding box.
  const Vec3 dir = Vec3(1, 1, 1).normalized();
  double support = -1e300;
  for (const Vec3& v : big.vertices) support = std::max(support, dir.dot(v));
  const Pose3 outside(Mat3::Identity(), (support + 0.1) * dir);
  EXPECT_FALSE(computeOverlap3(big, small, outside).overlapping);
  EXPECT_FALSE(computeOverlap3(small, big, outside.inverse()).overlapping);
  expectMatchesReference(big, small, outside, "outside");
}

}  // namespace
}  // namespace bullet_ext

namespace bullet_ext {
namespace {

// The small bodies' path restricts each body's clipping to the planes of the other's faces
// near it. Fuzz against the unculled reference: random hull pairs (6 to 30 points) moved
// away through first touch in fine steps, both orders. The reference decides correctness.
// Regression: without the centroid witness, the restricted pass reported an overlap for bodies
// apart with no separating face plane (trial 14, step 13 failed).
TEST(Overlap3DSmall, RandomPairsThroughFirstTouchMatchTheReference) {
  std::mt19937 rng(68);
  for (int trial = 0; trial < 40; ++trial) {
    const int nA = 6 + trial % 5 * 6, nB = 30 - trial % 5 * 6;
    const ConvexPolyhedron A = randomHull(rng, nA, Vec3(1.0, 0.7, 0.5));
    const ConvexPolyhedron B = randomHull(rng, nB, Vec3(0.6, 0.9, 0.4));
    ASSERT_LE(std::max(A.numFaces(), B.numFaces()), 64);
    const Pose3 X0 = overlappingPose(rng, A, B, 0.05, 0.1);
    const Vec3 u = (X0 * B.centroid - A.centroid).normalized();
    for (int step = 0; step < 24; ++step) {
      const Pose3 X(X0.R, X0.p + 0.02 * step * u);
      expectMatchesReference(A, B, X, "trial " + std::to_string(trial) + " step " + std::to_string(step));
    }
  }
}

// Two small bodies take one side of ∂O from closure when the caps' planes meet in a point
// (smallSides in overlap3d.cpp): A's caps from G_B, or B's from G_A when two or more of A's
// vertices lie inside B. The reference is the same kernel with both sides clipped
// (setSmallOneSidedPath(false)). Random hull pairs (5 to 29 points, unequal sizes) from depth
// 1e-4 to 0.5 of the size, both orders; every case of the point c is reached on each side, and
// so is the clipping of both sides (checked).
TEST(Overlap3DSmall, CapsFromClosureAgreeWithClippingBothSides) {
  std::mt19937 rng(73);
  const internal::SmallCapsKind kinds[] = {
      internal::SmallCapsKind::Vertex, internal::SmallCapsKind::NoCap,
      internal::SmallCapsKind::OnePlane, internal::SmallCapsKind::TwoPlanes,
      internal::SmallCapsKind::ThreeOrMorePlanes};
  long taken[2][5] = {}, calls = 0;
  auto count = [&](int sign) {
    for (int side = 0; side < 2; ++side)
      for (int k = 0; k < 5; ++k)
        taken[side][k] += sign * internal::smallOneSidedCount(kinds[k], side == 1);
  };
  auto compare = [&](const ConvexPolyhedron& P, const ConvexPolyhedron& Q, const Pose3& X,
                     int trial) {
    count(-1);
    const Overlap3 o = computeOverlap3(P, Q, X);
    count(+1);
    internal::setSmallOneSidedPath(false);
    const Overlap3 c = computeOverlap3(P, Q, X);
    internal::setSmallOneSidedPath(true);
    expectSameOverlap(o, c, std::min(P.volume, Q.volume), trial);
    ++calls;
  };
  for (int trial = 0; trial < 480; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 5 + trial % 7 * 4, Vec3(1.0, 0.7, 0.5));
    const ConvexPolyhedron B = randomHull(rng, 29 - trial % 7 * 4, Vec3(0.6, 0.9, 1.0 / 3));
    const double frac = std::pow(10.0, -4.0 + 3.7 * (trial % 9) / 8.0);
    const Pose3 X_AB = overlappingPose(rng, A, B, 0.7 * frac, 1.3 * frac);
    compare(A, B, X_AB, trial);
    compare(B, A, X_AB.inverse(), trial);
  }
  // B wholly inside A (no cap on A), and A wholly inside B (no G_B; none on B).
  const ConvexPolyhedron big = randomHull(rng, 17, Vec3(1.0, 0.9, 0.8));
  const ConvexPolyhedron tiny = randomHull(rng, 11, Vec3(0.1, 0.07, 1.0 / 30));
  const Pose3 inner(Mat3(Eigen::AngleAxisd(0.7, Vec3(1.0, 2.0, 3.0).normalized())),
                    Vec3(0.05, -0.1, 0.02));
  compare(big, tiny, inner, -1);
  compare(tiny, big, inner.inverse(), -2);
  EXPECT_EQ(taken[0][1], 1);
  EXPECT_EQ(taken[1][1], 1);
  EXPECT_TRUE(computeOverlap3(big, tiny, inner).contained);
  EXPECT_TRUE(computeOverlap3(tiny, big, inner.inverse()).contained);
  // Each case of c is taken on each side; some calls clip both sides.
  long all = 0;
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < 5; ++k) {
      if (k != 1) {
        EXPECT_GT(taken[side][k], side == 0 ? calls / 100 : 2) << side << " " << k;
      }
      all += taken[side][k];
    }
  }
  EXPECT_GT(all, calls / 2);
  EXPECT_LT(all, calls - calls / 20);
  std::printf("closure %ld of %ld calls\n", all, calls);
  for (int side = 0; side < 2; ++side) {
    std::printf("  %s caps: vertex %ld, none %ld, planes 1/2/3+ %ld %ld %ld\n", side ? "B's" : "A's",
                taken[side][0], taken[side][1], taken[side][2], taken[side][3], taken[side][4]);
  }
}

// Regressions of the closure path, each against both sides clipped.
// 1. Nearly shared faces (edge case 2b): B's top face, turned 1e-10 or 1e-11 rad off A's top
//    plane, is cut at the rule's threshold, which left pieces of B's edges on the cap that the
//    cut-edge area did not see: area_A was 0 with |S_A| = 2.3e-3 and contained set (1e-10),
//    or 0.0115 for 0.0179 (1e-11); a box through A's side, 1e-11 rad off, 0.46299 for 0.47598.
// 2. Merged hull faces off their planes (a cube's corners moved by up to 4e-11): the caps on the
//    planes moved V by up to 5e-8 of itself; such bodies (faceFlatness above the tolerance)
//    now clip both sides.
TEST(Overlap3DSmall, CapsFromClosureRegressions) {
  auto cube = [](double h, double jitter) {
    std::vector<Vec3> pts;
    for (int i = 0; i < 8; ++i) {
      const double e = jitter * ((i * 5 % 7) / 3.0 - 1.0);
      pts.emplace_back((i & 1) ? h + e : -h, (i & 2) ? h : -h - e, (i & 4) ? h - e : -h);
    }
    return makeConvexHull(pts);
  };
  auto both = [](const ConvexPolyhedron& P, const ConvexPolyhedron& Q, const Pose3& X) {
    internal::setSmallOneSidedPath(false);
    const Overlap3 c = computeOverlap3(P, Q, X);
    internal::setSmallOneSidedPath(true);
    return c;
  };
  const ConvexPolyhedron A = cube(0.5, 0.0), B = cube(0.1, 0.0), C = cube(0.3, 0.0);
  struct Case {
    const ConvexPolyhedron* Q;
    double theta;
    Vec3 axis, pivot, centre;
  };
  const Case cases[] = {
      {&B, 1e-10, Vec3(std::cos(0.25), std::sin(0.25), 0.0), Vec3(0, 0.1, 0.5), Vec3(0, 0, 0.4)},
      {&B, 1e-11, Vec3(std::cos(0.25), std::sin(0.25), 0.0), Vec3(0, 0.1, 0.5), Vec3(0, 0, 0.4)},
      {&C, 1e-11, Vec3::UnitX(), Vec3(0.5, 0, 0.5), Vec3(0.5, 0, 0.2)}};
  for (const Case& k : cases) {
    const Mat3 T(Eigen::AngleAxisd(k.theta, k.axis));
    const Pose3 X(T, T * (k.centre - k.pivot) + k.pivot);
    for (const bool swap : {false, true}) {
      const ConvexPolyhedron& P = swap ? *k.Q : A;
      const ConvexPolyhedron& Q = swap ? A : *k.Q;
      const Pose3 X_PQ = swap ? X.inverse() : X;
      const Overlap3 o = computeOverlap3(P, Q, X_PQ), c = both(P, Q, X_PQ);
      expectSameOverlap(o, c, std::min(P.volume, Q.volume), swap);
      EXPECT_GE(o.area_A, (1.0 - 1e-12) * o.S_A.norm()) << k.theta << " " << swap;
      EXPECT_GE(o.area_B, (1.0 - 1e-12) * o.S_B.norm()) << k.theta << " " << swap;
    }
  }
  // The merged faces: flat to 1e-16 without the jitter, off by about 2e-11 with it.
  const ConvexPolyhedron J = cube(0.5, 4e-11);
  EXPECT_LE(A.faceFlatness, 1e-15);
  EXPECT_GT(J.faceFlatness, 1e-11);
  std::mt19937 rng(74);
  const ConvexPolyhedron H = randomHull(rng, 14, Vec3(0.4, 0.3, 0.25));
  const long before = internal::smallOneSidedCount();
  for (int trial = 0; trial < 20; ++trial) {
    const Pose3 X = overlappingPose(rng, J, H, 1e-3, 0.2);
    const Overlap3 o = computeOverlap3(J, H, X), c = both(J, H, X);
    EXPECT_EQ(o.volume, c.volume) << trial;
    EXPECT_TRUE(o.p_AC_A == c.p_AC_A && o.S_B == c.S_B && o.area_A == c.area_A) << trial;
  }
  EXPECT_EQ(internal::smallOneSidedCount(), before);
}

// The overlap of A and B at X by the widest instruction-set path and by the portable one
// (the reference; on a processor without AVX2 both runs take it) agree to the last bit.
// Returns whether they overlap.
bool expectSameOnEveryPath(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X,
                           const std::string& tag) {
  internal::setPlaneMaskPath(internal::PlaneMaskPath::Widest);
  const Overlap3 wide = computeOverlap3(A, B, X);
  internal::setPlaneMaskPath(internal::PlaneMaskPath::Portable);
  const Overlap3 portable = computeOverlap3(A, B, X);
  internal::setPlaneMaskPath(internal::PlaneMaskPath::Widest);
  EXPECT_EQ(wide.overlapping, portable.overlapping) << tag;
  EXPECT_EQ(wide.volume, portable.volume) << tag;
  EXPECT_TRUE(wide.p_AC_A == portable.p_AC_A) << tag;
  EXPECT_TRUE(wide.S_A == portable.S_A && wide.S_B == portable.S_B) << tag;
  EXPECT_TRUE(wide.M_A == portable.M_A && wide.M_B == portable.M_B) << tag;
  return wide.overlapping;
}

// The plane masks run four planes at a time with AVX2 where the processor has it, else two
// with SSE2, else one, with the same arithmetic in the same order: every path must give the
// same bits.
TEST(Overlap3DSmall, EveryInstructionSetPathGivesTheSameBits) {
  std::mt19937 rng(69);
  int overlapping = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 6 + trial % 5 * 6, Vec3(1.0, 0.7, 0.5));
    const ConvexPolyhedron B = randomHull(rng, 30 - trial % 5 * 6, Vec3(0.6, 0.9, 0.4));
    const Pose3 X0 = overlappingPose(rng, A, B, 0.01, 0.2);
    const Vec3 u = (X0 * B.centroid - A.centroid).normalized();
    for (int step = 0; step < 8; ++step) {
      const Pose3 X(X0.R, X0.p + 0.05 * step * u);
      const std::string tag = "trial " + std::to_string(trial) + " step " + std::to_string(step);
      overlapping += expectSameOnEveryPath(A, B, X, tag) ? 1 : 0;
    }
  }
  // Both overlapping and apart poses were compared.
  EXPECT_GT(overlapping, 30);
  EXPECT_LT(overlapping, 30 * 8);
}

// The same for two boxes, whose corners and masks take AVX2 where the processor has it
// (boxCorners in overlap3d.cpp): both paths give the same overlaps to the last bit, in both
// orders, over shallow and deep poses, apart ones, and a box face flush with the other's.
TEST(Overlap3DBoxes, EveryInstructionSetPathGivesTheSameBits) {
  std::mt19937 rng(70);
  std::uniform_real_distribution<double> size(0.05, 0.7);
  int overlapping = 0, compared = 0;
  auto compare = [&](const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X,
                     const std::string& tag) {
    overlapping += expectSameOnEveryPath(A, B, X, tag) ? 1 : 0;
    ++compared;
  };
  for (int trial = 0; trial < 40; ++trial) {
    const ConvexPolyhedron A = makeBox(Vec3(size(rng), size(rng), size(rng)));
    const ConvexPolyhedron B = makeBox(Vec3(size(rng), size(rng), size(rng)));
    const Pose3 X0 = overlappingPose(rng, A, B, 0.01, 0.2);
    const Vec3 u = (X0 * B.centroid - A.centroid).normalized();
    for (int step = 0; step < 8; ++step) {
      const Pose3 X(X0.R, X0.p + 0.05 * step * u);
      const std::string tag = "trial " + std::to_string(trial) + " step " + std::to_string(step);
      compare(A, B, X, tag);
      compare(B, A, X.inverse(), tag + " swapped");
    }
  }
  // Flush: B's bottom face on A's top face, and B sunk 1/3 into it.
  const ConvexPolyhedron A = makeBox(Vec3(0.5, 1.0 / 3, 0.25)), B = makeBox(Vec3(0.2, 0.3, 0.1));
  for (const double z : {0.35, 0.35 - 1.0 / 30}) {
    const Pose3 X(Mat3::Identity(), Vec3(0.1, -0.05, z));
    compare(A, B, X, "flush z " + std::to_string(z));
    compare(B, A, X.inverse(), "flush swapped z " + std::to_string(z));
  }
  EXPECT_GT(overlapping, 60);
  EXPECT_LT(overlapping, compared - 60);
}

}  // namespace
}  // namespace bullet_ext

namespace bullet_ext {
namespace {

// faceSeparation3: boxes apart along a face normal by a known gap give that gap and normal
// (both orders, the normal from the first body to the second); over random hull pairs a
// positive separation is never more than any vertex-to-vertex distance (it bounds the
// distance from below) and comes only with no overlap, an overlap only with a separation of
// zero or less, and moving both bodies rigidly changes nothing.
TEST(FaceSeparation3, ExactForBoxesAndALowerBoundOnTheDistance) {
  const ConvexPolyhedron A = makeBox(Vec3(0.5, 1.0 / 3, 0.25));
  const ConvexPolyhedron B = makeBox(Vec3(0.2, 0.3, 0.4));
  const double gap = 0.07;
  const Pose3 X_AB(Mat3::Identity(), Vec3(0.1, 1.0 / 3 + 0.3 + gap, -0.05));
  const FaceSeparation3 s = faceSeparation3(A, B, X_AB);
  EXPECT_NEAR(s.separation, gap, 1e-15);
  expectVecNear(s.normal_A, Vec3::UnitY(), 1e-15, "normal A to B");
  const FaceSeparation3 t = faceSeparation3(B, A, X_AB.inverse());
  EXPECT_NEAR(t.separation, gap, 1e-15);
  expectVecNear(t.normal_A, -Vec3::UnitY(), 1e-15, "normal B to A");
  // B turned about y keeps its faces normal to y: the same gap.
  const Pose3 X_turned(rotationAbout(Vec3::UnitY(), 0.3), X_AB.p);
  EXPECT_NEAR(faceSeparation3(A, B, X_turned).separation, gap, 1e-15);

  std::mt19937 rng(71);
  int apart = 0, overlapping = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const ConvexPolyhedron P = randomHull(rng, 6 + trial % 25, Vec3(0.4, 1.0 / 3, 0.3));
    const ConvexPolyhedron Q = randomHull(rng, 8 + trial % 17, Vec3(0.3, 0.25, 0.2));
    const Pose3 X_PQ = randomPose(rng, 0.7);
    const FaceSeparation3 f = faceSeparation3(P, Q, X_PQ);
    const Overlap3 o = computeOverlap3(P, Q, X_PQ);
    if (f.separation > 0) {
      ++apart;
      EXPECT_FALSE(o.overlapping) << trial;
      double closest = 1e300;
      for (const Vec3& p : P.vertices)
        for (const Vec3& q : Q.vertices) closest = std::min(closest, (p - X_PQ * q).norm());
      EXPECT_LE(f.separation, closest) << trial;
    }
    if (o.overlapping) {
      ++overlapping;
      EXPECT_LE(f.separation, 0.0) << trial;
    }
    EXPECT_NEAR(f.normal_A.norm(), 1.0, 1e-12) << trial;
    // Both bodies moved together: the same separation, the normal turned with A.
    const Pose3 X_WP = randomPose(rng, 50.0);
    const FaceSeparation3 g = faceSeparation3(transformed(P, X_WP), transformed(Q, X_WP * X_PQ), Pose3());
    EXPECT_NEAR(g.separation, f.separation, 1e-9) << trial;  // planes rebuilt 50 away
    EXPECT_LE((g.normal_A - X_WP.R * f.normal_A).norm(), 1e-9) << trial;
  }
  EXPECT_GT(apart, 20);
  EXPECT_GT(overlapping, 20);
}

}  // namespace
}  // namespace bullet_ext

namespace bullet_ext {
namespace {

// The large bodies' path without a witness: a culled volume above the bound that an exact
// overlap without a centroid inside both bodies could have proves the bodies apart (step 5).
// A tessellated cone (22 faces) moved out of a tessellated ellipsoid (703 faces) through first
// touch, both orders, against the unculled reference, which decides; with this seed trial 27
// step 18 takes that branch (counted by the kernel), which no other kernel test reaches.
TEST(Overlap3DLarge, ConeLeavingAnEllipsoidThroughTheVolumeBound) {
  std::mt19937 rng(72);
  TessellationDef def = defaultTessellationDef();
  def.tolerance = 5e-3;
  const ConvexPolyhedron ellipsoid = tessellate(ellipsoidShape(Vec3(0.1, 0.07, 0.05)), def).polyhedron;
  const ConvexPolyhedron cone = tessellate(coneShape(0.08, 0.1), def).polyhedron;
  ASSERT_GT(ellipsoid.numFaces(), 64);
  const long before = internal::volumeBoundApartCount();
  expectLeavingMatchesReference(rng, ellipsoid, cone, {0.01, 0.05}, 40, 24, 0.002);
  EXPECT_GT(internal::volumeBoundApartCount(), before) << "the volume bound was not reached";
}

}  // namespace
}  // namespace bullet_ext
