// The 2D overlap kernel: analytic areas (paper Section 4 and Fig. 7), gradients of the
// area against the edge area vectors, closure, swap symmetry and the edge cases.
#include <bullet_ext/overlap2d.h>
#include <gtest/gtest.h>

#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

using testing::overlappingPose2;
using testing::randomPolygon;

void expectVecNear(const Vec2& a, const Vec2& b, double tol, const char* what) {
  EXPECT_LE((a - b).norm(), tol) << what << ": " << a.transpose() << " vs " << b.transpose();
}

// Two axis-aligned rectangles overlap in a rectangle.
TEST(Overlap2DAnalytic, AxisAlignedRectangles) {
  const Vec2 hA(0.5, 1.0 / 3), hB(0.25, 0.4);
  const ConvexPolygon A = makeRectangle(hA), B = makeRectangle(hB);
  const Vec2 p(0.6, 0.2);
  for (const Pose2& X_WA : {Pose2(), Pose2(0.9, Vec2(-4, 7))}) {
    const Pose2 X_WB = X_WA * Pose2(0.0, p);
    const Overlap2 o = computeOverlap2(A, B, relativePose(X_WA, X_WB));
    const Vec2 lo = (-hA).cwiseMax(p - hB), hi = hA.cwiseMin(p + hB);
    ASSERT_TRUE(o.overlapping);
    EXPECT_NEAR(o.area, (hi - lo).prod(), 1e-14);
    expectVecNear(o.p_AC_A, 0.5 * (lo + hi), 1e-14, "centroid");
    // G_B is B's left edge (normal -x, length e.y) and bottom edge (normal -y, length e.x),
    // one chain.
    const Vec2 e = hi - lo;
    expectVecNear(o.S_B, Vec2(-e.y(), -e.x()), 1e-14, "S_B");
    EXPECT_EQ(o.chainsB, 1);
    // |S_B| is the chord between where B's boundary enters and leaves A.
    EXPECT_NEAR(o.S_B.norm(), (o.h_A - o.g_A).norm(), 1e-14);
  }
}

// Corner/corner (Fig. 5): two squares turned 45°, corners meeting on the y axis with overlap
// depth d, overlap in a square of diagonal d: area d²/2, and the chord g-h has length d.
TEST(Overlap2DAnalytic, CornerCorner) {
  const double s = 1.0 / 3;  // half side
  const ConvexPolygon Q = makeRectangle(Vec2(s, s));
  const double r = s * std::sqrt(2.0);  // centre-to-corner
  for (double d : {1e-6, 1e-3, 0.05}) {
    const Pose2 X_WA(M_PI / 4, Vec2(0.2, -0.1));
    const Pose2 X_WB(M_PI / 4, Vec2(0.2, -0.1 + 2 * r - d));
    for (int order = 0; order < 2; ++order) {
      const Overlap2 o = order == 0 ? computeOverlap2(Q, Q, relativePose(X_WA, X_WB))
                                    : computeOverlap2(Q, Q, relativePose(X_WB, X_WA));
      ASSERT_TRUE(o.overlapping) << d;
      EXPECT_NEAR(o.area, d * d / 2, 1e-12 * d * d + 1e-15) << d;
      EXPECT_EQ(o.chainsB, 1);
      EXPECT_NEAR((o.h_A - o.g_A).norm(), d, 1e-12);  // the contact width b_w
      EXPECT_NEAR(o.S_B.norm(), d, 1e-12);
    }
  }
}

// Corner/edge: the force is normal to the edge that is cut (Section 4.3 (1)).
TEST(Overlap2DAnalytic, CornerEdgeNormalIsEdgeNormal) {
  const ConvexPolygon A = makeRectangle(Vec2(0.5, 0.3));
  const ConvexPolygon B = makeRectangle(Vec2(0.2, 0.2));
  const double d = 0.01;
  // B turned 0.4 rad, its lowest corner d below A's top edge.
  const Pose2 turn(0.4, Vec2::Zero());
  double lowest = 1e9;
  for (const Vec2& v : B.vertices) lowest = std::min(lowest, (turn * v).y());
  const Pose2 X_AB(0.4, Vec2(0.1, 0.3 - lowest - d));
  const Overlap2 o = computeOverlap2(A, B, X_AB);
  ASSERT_TRUE(o.overlapping);
  // G_A is part of A's top edge: S_A points along +y.
  EXPECT_NEAR(o.S_A.x(), 0.0, 1e-15);
  EXPECT_GT(o.S_A.y(), 0.0);
  EXPECT_NEAR(o.area, 0.5 * d * d * (std::tan(0.4) + 1 / std::tan(0.4)), 1e-14);
}

// Fig. 7: several penetrating corners, and one body cutting through the other.
TEST(Overlap2DAnalytic, SeveralCornersAndThroughPenetration) {
  const ConvexPolygon A = makeRectangle(Vec2(0.5, 0.4));
  // (a) B's whole bottom edge (two corners) below A's top edge, tilted slightly.
  const ConvexPolygon B = makeRectangle(Vec2(0.2, 0.1));
  const Overlap2 a = computeOverlap2(A, B, Pose2(0.05, Vec2(0.1, 0.4 + 0.1 - 0.03)));
  ASSERT_TRUE(a.overlapping);
  EXPECT_EQ(a.chainsB, 1);
  EXPECT_NEAR(a.S_B.norm(), (a.h_A - a.g_A).norm(), 1e-14);
  // (b) A long thin bar through A: two chains of G_B, and |S_B| = 0 by symmetry when it is
  // centred, the force vanishes (the bar is pushed equally both ways).
  const ConvexPolygon bar = makeRectangle(Vec2(2.0, 0.05));
  const Overlap2 b = computeOverlap2(A, bar, Pose2(0.3, Vec2(0.0, 0.0)));
  ASSERT_TRUE(b.overlapping);
  EXPECT_EQ(b.chainsB, 2);
  EXPECT_FALSE(b.contained);
  EXPECT_LE(b.S_B.norm(), 1e-14);
  // Off centre, the bar is pushed towards A's nearer side: S_B has the offset's direction... the
  // area of the strip is still exact: width 0.1 across A at angle 0.3.
  const Overlap2 c = computeOverlap2(A, bar, Pose2(0.0, Vec2(0.0, 0.2)));
  EXPECT_NEAR(c.area, 1.0 * 0.1, 1e-14);
  EXPECT_EQ(c.chainsB, 2);
}

// Gradients: ∂A/∂x_A = S_A and ∂A/∂θ_A = M_A by central differences.
TEST(Overlap2DGradient, FiniteDifferencesMatchAreaVectorsAndMoments) {
  std::mt19937 rng(31);
  for (int trial = 0; trial < 80; ++trial) {
    const ConvexPolygon A = randomPolygon(rng, 3 + trial % 12, Vec2(1.0, 0.6));
    const ConvexPolygon B = randomPolygon(rng, 3 + (trial * 5) % 14, Vec2(0.5, 0.8));
    const double frac = std::pow(10.0, -3.0 + 2.5 * (trial % 6) / 5.0);
    const Pose2 X_AB = overlappingPose2(rng, A, B, 0.7 * frac, 1.3 * frac);
    const Overlap2 o = computeOverlap2(A, B, X_AB);
    ASSERT_TRUE(o.overlapping) << trial;
    const double h = 1e-6;
    auto moved = [&](const Vec2& dx, double dth) {
      return computeOverlap2(A, B, Pose2(dth, dx).inverse() * X_AB).area;
    };
    const Vec2 gx((moved(Vec2(h, 0), 0) - moved(Vec2(-h, 0), 0)) / (2 * h),
                  (moved(Vec2(0, h), 0) - moved(Vec2(0, -h), 0)) / (2 * h));
    const double gt = (moved(Vec2::Zero(), h) - moved(Vec2::Zero(), -h)) / (2 * h);
    const double scale = o.S_A.norm() + 1e-3 * o.length_A;
    EXPECT_LE((gx - o.S_A).norm(), 1e-6 * scale) << trial;
    EXPECT_NEAR(gt, o.M_A, 1e-6 * (std::abs(o.M_A) + scale)) << trial;
  }
}

// Closure, swap symmetry, bounds and invariance over random pairs, both orders.
TEST(Overlap2DProperties, ClosureSwapAndBounds) {
  std::mt19937 rng(77);
  for (int trial = 0; trial < 150; ++trial) {
    const ConvexPolygon A = randomPolygon(rng, 3 + trial % 20);
    const ConvexPolygon B = randomPolygon(rng, 3 + (trial * 3) % 20, Vec2(0.4, 0.9));
    const double frac = std::pow(10.0, -4.0 + 4.0 * (trial % 9) / 8.0);
    const Pose2 X_AB = overlappingPose2(rng, A, B, 0.5 * frac, 2 * frac);
    const Overlap2 ab = computeOverlap2(A, B, X_AB);
    const Overlap2 ba = computeOverlap2(B, A, X_AB.inverse());
    ASSERT_TRUE(ab.overlapping && ba.overlapping) << trial;
    const double len = ab.length_A + ab.length_B;
    EXPECT_LE((ab.S_A + ab.S_B).norm(), 1e-13 * len) << trial;
    EXPECT_NEAR(ab.M_A + ab.M_B, 0.0, 1e-12 * len) << trial;
    EXPECT_LE(ab.area, std::min(A.area, B.area) * (1 + 1e-12));
    for (int i = 0; i < A.numVertices(); ++i) {
      EXPECT_LE(A.normals[i].dot(ab.p_AC_A) - A.offsets[i], 1e-12) << trial;
    }
    EXPECT_NEAR(ba.area, ab.area, 1e-12 * ab.area) << trial;
    expectVecNear(X_AB * ba.p_AC_A, ab.p_AC_A, 1e-12, "swapped centroid");
    expectVecNear(X_AB.R * ba.S_A, ab.S_B, 1e-12 * len, "swapped S");
    EXPECT_NEAR(ba.M_A, ab.M_B - cross2(X_AB.p, ab.S_B), 1e-11 * len) << trial;
    // G_A's length: in the swapped order it is the side that is always clipped.
    EXPECT_NEAR(ab.length_A, ba.length_B, 1e-12 * len) << trial;
    EXPECT_NEAR(ab.length_B, ba.length_A, 1e-12 * len) << trial;
    if (!ab.contained) {
      EXPECT_GE(ab.chainsB, 1) << trial;
    }
  }
}

// Edge cases: touching, collinear edges counted once, containment, identical polygons.
// Edges shared by both polygons up to a tiny turn: two squares of side 2 offset by 1, B turned
// by 1e-12 to 1e-9 rad: area 2 - O(angle) in both orders, closed up to the angle (the shared
// edge is counted on A, with A's normal). Regression: at 1e-12 the shared top edge was dropped
// by both (area 1, S_A + S_B = (0, -1)). The bound at the larger angles is the accuracy
// measured there (5.7e-8 at 1e-9).
TEST(Overlap2DEdgeCases, NearlySharedEdges) {
  const ConvexPolygon Q = makeRectangle(Vec2(1, 1));
  for (const double angle : {1e-12, -1e-12, 1e-10, 1e-9}) {
    const Pose2 X(angle, Vec2(1, 0));
    const double bound = std::abs(angle) < 1e-11 ? 1e-10 : 1e-7;
    for (const bool swap : {false, true}) {
      const Overlap2 o = swap ? computeOverlap2(Q, Q, X.inverse()) : computeOverlap2(Q, Q, X);
      EXPECT_NEAR(o.area, 2.0, bound) << angle << " " << swap;
      EXPECT_LE((o.S_A + o.S_B).norm(), bound) << angle << " " << swap;
    }
  }
}

TEST(Overlap2DEdgeCases, TouchingCollinearAndContained) {
  const ConvexPolygon A = makeRectangle(Vec2(0.5, 1.0 / 3));
  const ConvexPolygon B = makeRectangle(Vec2(0.2, 0.25));
  // Touching edge to edge: nothing.
  EXPECT_FALSE(computeOverlap2(A, B, Pose2(0.0, Vec2(0.7, 0.1))).overlapping);
  EXPECT_FALSE(computeOverlap2(B, A, Pose2(0.0, Vec2(-0.7, -0.1))).overlapping);
  // Corner on edge: nothing.
  EXPECT_FALSE(computeOverlap2(A, B, Pose2(M_PI / 4, Vec2(0.1, 1.0 / 3 + 0.25 * std::sqrt(2.0)))).overlapping);
  // Regression: equal rectangles stacked with a small overlap share their side edges, which
  // were counted on both bodies; S_B must be exactly the bottom edge of B.
  const double d = 0.01;
  const Overlap2 stacked = computeOverlap2(A, A, Pose2(0.0, Vec2(0.0, 2.0 / 3 - d)));
  EXPECT_NEAR(stacked.area, 1.0 * d, 1e-14);
  expectVecNear(stacked.S_B, Vec2(0.0, -1.0), 1e-14, "S_B");
  // Contained.
  const Overlap2 in = computeOverlap2(A, B, Pose2(0.3, Vec2(0.05, 0.0)));
  EXPECT_TRUE(in.contained);
  EXPECT_EQ(in.chainsB, 0);
  EXPECT_NEAR(in.area, B.area, 1e-14);
  EXPECT_LE(in.S_B.norm(), 1e-14);
  const Overlap2 same = computeOverlap2(A, A, Pose2());
  EXPECT_TRUE(same.contained);
  EXPECT_NEAR(same.area, A.area, 1e-14);
}

// Bad polygons are refused with a message naming the problem.
TEST(Overlap2DShapes, BadPolygonsAreRefused) {
  auto message = [](const std::vector<Vec2>& v) {
    try {
      makePolygon(v, "poly");
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message({{0, 0}, {0, 1}, {1, 0}}).find("clockwise"), std::string::npos);
  EXPECT_NE(message({{0, 0}, {1, 0}, {0.2, 0.2}, {0, 1}}).find("not convex"), std::string::npos);
  EXPECT_NE(message({{0, 0}, {1, 0}}).find("at least 3"), std::string::npos);
  EXPECT_NE(message({{0, 0}, {1, 0}, {2, 0}}).find("no area"), std::string::npos);
  EXPECT_NE(message({{0, 0}, {1, 0}, {NAN, 1}}).find("not finite"), std::string::npos);
  // Sizes beyond the supported range. Regression: vertices of 1e200 were refused as spanning
  // no area (their cross products overflowed), and 1e-60 ones likewise.
  EXPECT_NE(message({{0, 0}, {1e200, 0}, {0, 1e200}}).find("supported range (|x| <= 1e50)"),
            std::string::npos);
  EXPECT_NE(message({{0, 0}, {1e-60, 0}, {0, 1e-60}}).find("below the supported range"),
            std::string::npos);
  EXPECT_EQ(message({{0, 0}, {1e49, 0}, {0, 1e49}}), "accepted");
  // A pentagram's outline turns twice.
  std::vector<Vec2> star;
  for (int i = 0; i < 5; ++i) star.emplace_back(std::cos(4 * M_PI * i / 5), std::sin(4 * M_PI * i / 5));
  EXPECT_NE(message(star).find("winds"), std::string::npos);
  // Collinear vertices are dropped, not refused.
  EXPECT_EQ(makePolygon({{0, 0}, {0.5, 0}, {1, 0}, {1, 1}, {0, 1}}).numVertices(), 4);
}

}  // namespace
}  // namespace bullet_ext
