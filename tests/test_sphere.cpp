// Spheres and disks (sphere.h): analytic lens and cap volumes, the sphere-cube oracles (¼ on
// an edge, ⅛ on a vertex), an independent ray-quadrature reference for sphere-polyhedron,
// gradients of V against the area vectors, swap symmetry, invariance, forces through the
// centres, and the penetration model with its Hertz constant.
#include <bullet_ext/sphere.h>
#include <gtest/gtest.h>

#include <cmath>

#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

using testing::randomHull;
using testing::randomPose;
using testing::randomRotation;
using testing::rotationAbout;

constexpr double kPi = 3.14159265358979323846;
double ball(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

// The lens of two spheres at distance D (standard closed form).
double lensVolume(double R, double r, double D) {
  return kPi * (R + r - D) * (R + r - D) * (D * D + 2 * D * r - 3 * r * r + 2 * D * R + 6 * r * R - 3 * R * R) /
         (12 * D);
}

// Reference for ball ∩ P: for each direction ω the ray from the centre meets the convex
// polyhedron in one interval (exact, by its planes), whose part within R contributes
// ∫ t² dt to the volume and ∫ t³ dt ω to the first moment. Midpoint rule in cos θ and φ
// (area-uniform); the kinks where rays graze edges limit it to about 1e-5 relative.
struct Reference {
  double volume = 0.0;
  Vec3 first = Vec3::Zero();  // ∫ (x - c) dV
};
Reference rayQuadrature(const ConvexPolyhedron& P, double R, const Vec3& c, int nMu = 500, int nPhi = 1000) {
  Reference ref;
  const double dMu = 2.0 / nMu, dPhi = 2.0 * kPi / nPhi;
  for (int i = 0; i < nMu; ++i) {
    const double mu = -1.0 + (i + 0.5) * dMu, s = std::sqrt(1.0 - mu * mu);
    for (int j = 0; j < nPhi; ++j) {
      const double phi = (j + 0.5) * dPhi;
      const Vec3 w(s * std::cos(phi), s * std::sin(phi), mu);
      double t1 = 0.0, t2 = R;
      for (const Plane3& pl : P.planes) {
        const double a = pl.n.dot(w), b = pl.d - pl.n.dot(c);
        if (a > 0) t2 = std::min(t2, b / a);
        else if (a < 0) t1 = std::max(t1, b / a);
        else if (b < 0) t2 = -1.0;
      }
      if (t2 <= t1) continue;
      ref.volume += (t2 * t2 * t2 - t1 * t1 * t1) / 3.0 * dMu * dPhi;
      ref.first += (t2 * t2 * t2 * t2 - t1 * t1 * t1 * t1) / 4.0 * dMu * dPhi * w;
    }
  }
  return ref;
}

void expectVecNear(const Vec3& a, const Vec3& b, double tol, const std::string& what) {
  EXPECT_LE((a - b).norm(), tol) << what << ": " << a.transpose() << " vs " << b.transpose();
}

// ---------------------------------------------------------------------------------------
// Sphere-sphere and sphere-half-space

TEST(SphereSphere, LensVolumeAreaVectorAndBothOrders) {
  const double rA = 1.0 / 3, rB = 0.7;
  const Vec3 dir = Vec3(0.3, -0.8, 0.52).normalized();
  for (double D : {1.0, 0.9, 0.75, 0.5, 0.4, 1.0 - 1e-6}) {
    const Vec3 p = D * dir;
    const Overlap3 ab = computeOverlapSphereSphere(rA, rB, p);
    const Overlap3 ba = computeOverlapSphereSphere(rB, rA, -p);
    ASSERT_TRUE(ab.overlapping) << D;
    EXPECT_NEAR(ab.volume, lensVolume(rB, rA, D), 1e-13 * ab.volume + 1e-300) << D;
    EXPECT_NEAR(ba.volume, ab.volume, 1e-14 * ab.volume);
    // The disk of the intersection circle: a² = r_A² - x², x = (D² + r_A² - r_B²)/(2D).
    const double x = (D * D + rA * rA - rB * rB) / (2 * D);
    const double a2 = rA * rA - x * x;
    expectVecNear(ab.S_A, kPi * a2 * dir, 1e-12 * kPi * a2, "S_A");
    expectVecNear(ab.S_A + ab.S_B, Vec3::Zero(), 1e-15, "closure");
    // No moments: the force passes through both centres.
    EXPECT_LE(ab.M_A.norm() + ab.M_B.norm(), 1e-15);
    // The same lens seen from B: centroid and area vectors move with the frame.
    expectVecNear(ba.p_AC_A + p, ab.p_AC_A, 1e-14, "centroid");
    expectVecNear(ba.S_A, ab.S_B, 1e-14, "swap");
    // The centroid lies on the centre line, inside both spheres.
    EXPECT_LE(ab.p_AC_A.norm(), rA);
    EXPECT_LE((ab.p_AC_A - p).norm(), rB);
  }
}

// Gradient: dV/dD = -π a² (moving B away shrinks the lens by the disk's area).
TEST(SphereSphere, VolumeGradientIsTheDisk) {
  const double rA = 0.41, rB = 1.0 / 3;
  const Vec3 dir = Vec3(-0.2, 0.5, 0.7).normalized();
  for (double D : {0.7, 0.55, 0.2}) {
    const double h = 1e-6;
    const Overlap3 o = computeOverlapSphereSphere(rA, rB, D * dir);
    const double g = (computeOverlapSphereSphere(rA, rB, (D + h) * dir).volume -
                      computeOverlapSphereSphere(rA, rB, (D - h) * dir).volume) / (2 * h);
    // ∂V/∂x_B = S_B.
    EXPECT_NEAR(g, o.S_B.dot(dir), 1e-7) << D;
  }
}

TEST(SphereSphere, ContainedAndSeparated) {
  EXPECT_FALSE(computeOverlapSphereSphere(0.3, 0.4, Vec3(0.7, 0, 0)).overlapping);  // touching
  EXPECT_FALSE(computeOverlapSphereSphere(0.3, 0.4, Vec3(0.0, 0.9, 0)).overlapping);
  const Overlap3 in = computeOverlapSphereSphere(1.0, 0.25, Vec3(0.2, 0.3, -0.1));
  EXPECT_TRUE(in.contained);
  EXPECT_NEAR(in.volume, ball(0.25), 1e-15);
  EXPECT_EQ(in.S_A, Vec3::Zero());
  const Overlap3 same = computeOverlapSphereSphere(0.5, 0.5, Vec3::Zero());
  EXPECT_TRUE(same.contained);
  EXPECT_NEAR(same.volume, ball(0.5), 1e-15);
}

TEST(SphereHalfspace, CapVolumeCentroidAndDisk) {
  const double r = 1.0 / 3;
  const Vec3 n = Vec3(0.2, 0.9, -0.3).normalized();
  for (double depth : {1e-4, 0.01, 0.1, 1.0 / 3, 0.5}) {
    // The centre lies r - depth above the plane: d = n·0 - (r - depth) relative.
    Plane3 pl;
    pl.n = n;
    pl.d = -(r - depth);
    const Overlap3 o = computeOverlapSphereHalfspace(r, pl);
    ASSERT_TRUE(o.overlapping);
    EXPECT_NEAR(o.volume, kPi * depth * depth * (r - depth / 3), 1e-12 * o.volume);
    const double a2 = 2 * r * depth - depth * depth;
    expectVecNear(o.S_B, kPi * a2 * n, 1e-12 * a2, "S_B");
    EXPECT_LE(o.M_A.norm() + o.M_B.norm(), 1e-15);
    // The cap's centroid lies below the plane, on the normal through the centre.
    EXPECT_LE(pl.signedDistance(o.p_AC_A), 0.0);
    EXPECT_NEAR(o.p_AC_A.cross(n).norm(), 0.0, 1e-15);
  }
  Plane3 far;
  far.d = -0.34;
  EXPECT_FALSE(computeOverlapSphereHalfspace(r, far).overlapping);
  Plane3 deep;
  deep.d = 0.4;
  EXPECT_TRUE(computeOverlapSphereHalfspace(r, deep).contained);
}

// ---------------------------------------------------------------------------------------
// Sphere-polyhedron

// The sphere-cube oracles: a unit sphere centred on an edge of a much larger cube has ¼ of
// its volume inside, on a vertex ⅛, centred on a face ½, and tangent to a face none. The
// cube is rotated and moved, and each query runs in both orders.
TEST(SpherePolyhedron, QuarterOnAnEdgeEighthOnAVertex) {
  std::mt19937 rng(11);
  const double h = 7.3;
  const ConvexPolyhedron cube = makeBox(Vec3::Constant(h));
  struct Case {
    Vec3 p_local;
    double fraction;
  } cases[] = {{Vec3(h, h, 0.37), 0.25}, {Vec3(h, h, h), 0.125}, {Vec3(0.2, -h, 1.1), 0.5},
               {Vec3(-h, 0.3, h), 0.25}, {Vec3(0, 0, h + 1.0), 0.0}, {Vec3(0.1, 0.2, -0.3), 1.0}};
  for (int trial = 0; trial < 3; ++trial) {
    const Pose3 X_WC = randomPose(rng, 40.0);
    for (const Case& k : cases) {
      const Pose3 X_WS(randomRotation(rng), X_WC * k.p_local);
      const Pose3 X_CS = relativePose(X_WC, X_WS);
      const Overlap3 cs = computeOverlapPolyhedronSphere(cube, 1.0, X_CS.p);
      const Overlap3 sc = computeOverlapSpherePolyhedron(1.0, cube, relativePose(X_WS, X_WC));
      EXPECT_NEAR(cs.volume, k.fraction * ball(1.0), 1e-11) << k.p_local.transpose();
      EXPECT_NEAR(sc.volume, cs.volume, 1e-11);
      if (k.fraction == 0.0) {
        EXPECT_FALSE(cs.overlapping);
      }
      if (k.fraction == 1.0) {
        EXPECT_TRUE(cs.contained);
      }
      if (k.fraction > 0 && k.fraction < 1) {
        // Centroid in both frames agrees; S_A + S_B = 0.
        expectVecNear(X_WC * cs.p_AC_A, X_WS * sc.p_AC_A, 1e-10, "centroid");
        expectVecNear(cs.S_A + cs.S_B, Vec3::Zero(), 1e-12, "closure");
        expectVecNear(X_WC.R * cs.S_A, X_WS.R * sc.S_B, 1e-11, "swap");
      }
    }
  }
}

// A sphere meeting one face only gives exactly the half-space cap.
TEST(SpherePolyhedron, OneFaceIsTheCap) {
  const ConvexPolyhedron box = makeBox(Vec3(2.0, 1.5, 1.0));
  for (double depth : {1e-3, 0.05, 0.2}) {
    const double r = 1.0 / 3;
    const Vec3 c(0.4, -0.3, 1.0 + r - depth);
    const Overlap3 o = computeOverlapPolyhedronSphere(box, r, c);
    ASSERT_TRUE(o.overlapping);
    EXPECT_NEAR(o.volume, kPi * depth * depth * (r - depth / 3), 1e-13 * r * r * r);
    const double a2 = 2 * r * depth - depth * depth;
    expectVecNear(o.S_A, Vec3(0, 0, kPi * a2), 1e-13, "S_A");
    EXPECT_NEAR(o.p_AC_A.x(), 0.4, 1e-12);
    EXPECT_NEAR(o.p_AC_A.y(), -0.3, 1e-12);
  }
}

// Fuzz against the ray-quadrature reference: random hulls and spheres of several sizes,
// from shallow to deep overlaps (reference accuracy about 1e-5 of the ball).
TEST(SpherePolyhedron, MatchesRayQuadratureOnRandomHulls) {
  std::mt19937 rng(5);
  int compared = 0;
  for (int trial = 0; trial < 8; ++trial) {
    const ConvexPolyhedron P = randomHull(rng, 8 + 3 * trial, Vec3(1.0, 0.7, 0.5));
    const double R = (trial % 3 == 0) ? 0.25 : (trial % 3 == 1 ? 0.6 : 1.5);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const Vec3 c(u(rng), 0.8 * u(rng), 0.6 * u(rng));
    const Overlap3 o = computeOverlapPolyhedronSphere(P, R, c);
    const Reference ref = rayQuadrature(P, R, c);
    if (ref.volume < 1e-3 * ball(R)) continue;
    ASSERT_TRUE(o.overlapping) << trial;
    EXPECT_NEAR(o.volume, ref.volume, 3e-5 * ball(R)) << trial;
    expectVecNear(o.p_AC_A, c + ref.first / ref.volume, 1e-3 * R, "centroid");
    ++compared;
  }
  EXPECT_GE(compared, 5);
}

// ∂V/∂x_B = S_B (moving the sphere) and ∂V/∂θ_A = M_A (turning the polyhedron about its
// origin), by central differences, over random hulls and poses.
TEST(SpherePolyhedron, FiniteDifferencesMatchAreaVectorsAndMoments) {
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const ConvexPolyhedron P = trial % 4 == 0 ? makeBox(Vec3(0.5, 1.0 / 3, 0.6))
                                              : randomHull(rng, 6 + trial % 17, Vec3(1.0, 0.7, 0.45));
    const double R = 0.2 + 0.5 * (trial % 5) / 4.0;
    // A centre near the surface: from a random direction, at a random depth.
    const Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
    double far = 0;
    for (const Vec3& v : P.vertices) far = std::max(far, v.dot(dir));
    const Vec3 c = (far + R * (0.2 + 0.7 * (u(rng) + 1) / 2) - R) * dir + 0.1 * Vec3(u(rng), u(rng), u(rng));
    const Overlap3 o = computeOverlapPolyhedronSphere(P, R, c);
    if (!o.overlapping || o.contained) continue;
    const double h = 1e-6;
    Vec3 gx, gt;
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = Vec3::Unit(k) * h;
      gx[k] = (computeOverlapPolyhedronSphere(P, R, c + e).volume -
               computeOverlapPolyhedronSphere(P, R, c - e).volume) / (2 * h);
      // Turning A by +ε about axis k is, seen from A, turning the sphere's centre by -ε.
      const Mat3 Rp = rotationAbout(Vec3::Unit(k), h), Rm = rotationAbout(Vec3::Unit(k), -h);
      gt[k] = (computeOverlapPolyhedronSphere(P, R, Rp.transpose() * c).volume -
               computeOverlapPolyhedronSphere(P, R, Rm.transpose() * c).volume) / (2 * h);
    }
    const double scale = o.S_B.norm() + 1e-3 * o.area_A;
    EXPECT_LE((gx - o.S_B).norm(), 1e-5 * scale) << trial << " gx " << gx.transpose() << " S_B " << o.S_B.transpose();
    EXPECT_LE((gt - o.M_A).norm(), 1e-5 * (o.M_A.norm() + scale)) << trial;
    ++checked;
  }
  EXPECT_GE(checked, 25);
}

// Edge case 3: a centre exactly on a face plane, on an edge line, or at a vertex.
TEST(SpherePolyhedron, CentreOnFacesEdgesAndVertices) {
  const Vec3 hx(1.0 / 3, 0.25, 0.2);
  const ConvexPolyhedron box = makeBox(hx);
  const double R = 0.1;
  EXPECT_NEAR(computeOverlapPolyhedronSphere(box, R, Vec3(hx.x(), 0.05, -0.03)).volume, ball(R) / 2, 1e-12 * ball(R));
  EXPECT_NEAR(computeOverlapPolyhedronSphere(box, R, Vec3(hx.x(), hx.y(), 0.01)).volume, ball(R) / 4, 1e-12 * ball(R));
  EXPECT_NEAR(computeOverlapPolyhedronSphere(box, R, Vec3(-hx.x(), hx.y(), -hx.z())).volume, ball(R) / 8, 1e-12 * ball(R));
  // Continuity across the face plane: just inside and just outside.
  const double e = 1e-12;
  const double vIn = computeOverlapPolyhedronSphere(box, R, Vec3(hx.x() - e, 0.05, 0)).volume;
  const double vOut = computeOverlapPolyhedronSphere(box, R, Vec3(hx.x() + e, 0.05, 0)).volume;
  EXPECT_NEAR(vIn - vOut, 2 * e * kPi * R * R, 1e-15);
}

TEST(SpherePolyhedron, ContainedBothWays) {
  const ConvexPolyhedron box = makeBox(Vec3(0.3, 0.2, 0.1));
  const Overlap3 big = computeOverlapPolyhedronSphere(box, 2.0, Vec3(0.1, 0.2, -0.3));
  EXPECT_TRUE(big.contained);
  EXPECT_NEAR(big.volume, box.volume, 1e-14);
  EXPECT_EQ(big.S_A, Vec3::Zero());
  const ConvexPolyhedron large = makeBox(Vec3(3.0, 2.0, 1.0));
  const Overlap3 small = computeOverlapPolyhedronSphere(large, 0.5, Vec3(0.1, 0.2, -0.3));
  EXPECT_TRUE(small.contained);
  EXPECT_NEAR(small.volume, ball(0.5), 1e-14);
}

// A sphere rolling over a box's edge: V and the force direction change smoothly.
TEST(SpherePolyhedron, RollingOverAnEdgeIsSmooth) {
  const ConvexPolyhedron box = makeBox(Vec3(1.0, 1.0, 1.0));
  const double R = 0.3, depth = 0.02;
  Vec3 prevS = Vec3::Zero();
  double worstTurn = 0, worstJump = 0, prevV = -1;
  for (int i = 0; i <= 2000; ++i) {
    // The centre moves on the offset surface: over the top face, around the edge, down the side.
    const double s = -0.3 + 0.6 * i / 2000.0;  // arc parameter around the edge x = z = 1
    Vec3 c;
    if (s < 0) c = Vec3(1.0 + s, 0.1, 1.0 + R - depth);
    else c = Vec3(1.0, 0.1, 1.0) + (R - depth) * Vec3(std::sin(s / 0.3 * kPi / 2), 0, std::cos(s / 0.3 * kPi / 2));
    const Overlap3 o = computeOverlapPolyhedronSphere(box, R, c);
    ASSERT_TRUE(o.overlapping);
    if (prevV >= 0) {
      worstTurn = std::max(worstTurn, std::acos(std::clamp(o.S_A.normalized().dot(prevS.normalized()), -1.0, 1.0)));
      worstJump = std::max(worstJump, std::abs(o.volume - prevV) / prevV);
    }
    prevS = o.S_A;
    prevV = o.volume;
  }
  EXPECT_LT(worstTurn, 2e-3);  // radians per step of 3e-4
  EXPECT_LT(worstJump, 0.02);
}

// Regression: the sphere's circle on a face plane passing through a vertex of the face. The
// outside angle of the arc between the two cuts beside the vertex is 0 or 2π by the sign of a
// round-off-sized atan2 when read from its ends; the kernel sums the pieces' own angles
// there. V is C¹ in the centre, so V at such a centre lies within O(ε²) of the mean of two
// centres ε to either side (a 2π slip changes V by a cap's worth).
TEST(SpherePolyhedron, CircleThroughAVertexKeepsVolumeContinuous) {
  const Vec3 h(0.7, 1.0 / 3, 0.45);
  const ConvexPolyhedron box = makeBox(h);
  const double R = 0.35;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(0.15, kPi / 2 - 0.15), depth(0.02, 0.3);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    // The circle on the top face z = h_z has radius ρ and passes through the vertex h.
    const double t = depth(rng), rho = std::sqrt(t * (2 * R - t)), a = angle(rng);
    const Vec3 foot = h - rho * Vec3(std::cos(a), std::sin(a), 0.0);
    const Vec3 c = foot - (R - t) * Vec3::UnitZ();
    const Vec3 w = Vec3(0.3, -0.5, 0.8).normalized();
    const double eps = 1e-7;
    const Overlap3 o = computeOverlapPolyhedronSphere(box, R, c);
    const Overlap3 p = computeOverlapPolyhedronSphere(box, R, c + eps * w);
    const Overlap3 m = computeOverlapPolyhedronSphere(box, R, c - eps * w);
    if (!o.overlapping || !p.overlapping || !m.overlapping) continue;
    ++checked;
    EXPECT_NEAR(o.volume, 0.5 * (p.volume + m.volume), 1e-9 * o.volume) << trial;
    expectVecNear(o.S_A, 0.5 * (p.S_A + m.S_A), 1e-6 * o.S_A.norm(), "S_A");
  }
  EXPECT_GT(checked, 250);
}

// Forces through the sphere's centre; the same contact in both orders.
TEST(SpherePolyhedron, ContactIsOneLineThroughTheCentre) {
  std::mt19937 rng(3);
  ContactDef def = defaultContactDef();
  def.potential = hertzPotential(2.5e6);
  const ConvexPolyhedron P = randomHull(rng, 14);
  for (int trial = 0; trial < 10; ++trial) {
    const Pose3 X_WP = randomPose(rng, 3.0);
    const Pose3 X_WS(randomRotation(rng), X_WP * (Vec3(0.9, 0.1, 0.2) * (0.6 + 0.05 * trial)));
    const Contact3 ps = computeContactPolyhedronSphere(P, X_WP, 0.4, X_WS, def);
    const Contact3 sp = computeContactSpherePolyhedron(0.4, X_WS, P, X_WP, def);
    if (!ps.active) continue;
    expectVecNear(ps.force_on_A, -sp.force_on_A, 1e-9 * ps.force_on_A.norm(), "F_A = -F_B");
    EXPECT_LE(sp.torque_on_A.norm(), 1e-9 * sp.force_on_A.norm());  // about the sphere's centre
    // The polyhedron's torque is that of the force through the sphere's centre.
    expectVecNear(ps.torque_on_A, (X_WS.p - X_WP.p).cross(ps.force_on_A), 1e-9 * ps.force_on_A.norm(), "T");
    EXPECT_NEAR(ps.energy, sp.energy, 1e-12 * ps.energy);
    expectVecNear(ps.point, sp.point, 1e-9, "point");
  }
}

// Rigid motion of both bodies moves the overlap with them.
TEST(SpherePolyhedron, InvariantUnderRigidMotion) {
  std::mt19937 rng(8);
  ContactDef def = defaultContactDef();
  const ConvexPolyhedron P = randomHull(rng, 12);
  const Pose3 X_WP = randomPose(rng, 1.0);
  const Pose3 X_WS(Mat3::Identity(), X_WP * Vec3(0.8, 0.0, 0.1));
  const Contact3 c0 = computeContactPolyhedronSphere(P, X_WP, 0.35, X_WS, def);
  ASSERT_TRUE(c0.active);
  const Pose3 M = randomPose(rng, 1e4);
  const Contact3 c1 = computeContactPolyhedronSphere(P, M * X_WP, 0.35, M * X_WS, def);
  EXPECT_NEAR(c1.volume, c0.volume, 1e-9 * c0.volume);
  expectVecNear(c1.force_on_A, M.R * c0.force_on_A, 1e-8 * c0.force_on_A.norm(), "force");
  expectVecNear(c1.point, M * c0.point, 1e-8, "point");
}

// ---------------------------------------------------------------------------------------
// 2D disks

TEST(Disks, LensAreaChordAndBothOrders) {
  const double rA = 1.0 / 3, rB = 0.6;
  const Vec2 dir = Vec2(0.6, -0.8);
  for (double D : {0.9, 0.7, 0.4}) {
    const Overlap2 ab = computeOverlapDiskDisk(rA, rB, D * dir);
    const Overlap2 ba = computeOverlapDiskDisk(rB, rA, -D * dir);
    // Area of the lens of two circles (standard closed form).
    const double d1 = (D * D + rA * rA - rB * rB) / (2 * D), d2 = D - d1;
    const double ref = rA * rA * std::acos(d1 / rA) - d1 * std::sqrt(rA * rA - d1 * d1) + rB * rB * std::acos(d2 / rB) -
                       d2 * std::sqrt(rB * rB - d2 * d2);
    EXPECT_NEAR(ab.area, ref, 1e-14);
    EXPECT_NEAR(ba.area, ref, 1e-14);
    const double half = std::sqrt(rA * rA - d1 * d1);
    EXPECT_NEAR(ab.S_A.norm(), 2 * half, 1e-14);
    EXPECT_EQ(ab.chainsB, 1);
    EXPECT_NEAR((0.5 * (ab.g_A + ab.h_A) - d1 * dir).norm(), 0.0, 1e-14);
    // dA/dD = -2a.
    const double h = 1e-7;
    const double g = (computeOverlapDiskDisk(rA, rB, (D + h) * dir).area - computeOverlapDiskDisk(rA, rB, (D - h) * dir).area) / (2 * h);
    EXPECT_NEAR(g, ab.S_B.dot(dir), 1e-7);
  }
}

// Polygon-disk against a fine polygon that approximates the disk from inside and outside.
TEST(Disks, PolygonDiskBracketedByPolygonsAndGradients) {
  std::mt19937 rng(17);
  const ConvexPolygon A = testing::randomPolygon(rng, 7);
  const double R = 0.45;
  std::vector<Vec2> in, out;
  const int n = kMaxPolygonVertices;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * kPi * i / n;
    in.emplace_back(R * std::cos(t), R * std::sin(t));
    out.emplace_back(R / std::cos(kPi / n) * std::cos(t), R / std::cos(kPi / n) * std::sin(t));
  }
  const ConvexPolygon inner = makePolygon(in), outer = makePolygon(out);
  for (const Vec2& c : {Vec2(0.9, 0.1), Vec2(0.3, 0.5), Vec2(-0.2, -0.6), Vec2(0.1, 0.0)}) {
    const Overlap2 o = computeOverlapPolygonDisk(A, R, c);
    const double lo = computeOverlap2(A, inner, Pose2(0.0, c)).area;
    const double hi = computeOverlap2(A, outer, Pose2(0.0, c)).area;
    if (hi == 0) continue;
    EXPECT_GE(o.area, lo - 1e-15);
    EXPECT_LE(o.area, hi + 1e-15);
    const Overlap2 back = computeOverlapDiskPolygon(R, A, Pose2(0.0, -c));
    EXPECT_NEAR(back.area, o.area, 1e-14);
    if (o.contained) continue;
    // ∂area/∂x_B = S_B.
    const double h = 1e-7;
    for (int k = 0; k < 2; ++k) {
      const Vec2 e = Vec2::Unit(k) * h;
      const double g = (computeOverlapPolygonDisk(A, R, c + e).area - computeOverlapPolygonDisk(A, R, c - e).area) / (2 * h);
      EXPECT_NEAR(g, o.S_B[k], 1e-6) << c.transpose();
    }
  }
}

// ---------------------------------------------------------------------------------------
// The penetration model (§3)

TEST(Penetration, RecoversTheStandardSphereModel) {
  const PenetrationLaw law = hertzPenetrationLaw(3e5);
  const double rA = 1.0 / 3, rB = 0.5;
  const Vec3 pA(0.1, 0.2, 0.3), dir = Vec3(0.3, 0.4, -0.5).normalized();
  const double D = 0.8;
  const Vec3 pB = pA + D * dir;
  const Contact3 ab = computePenetrationContactSphereSphere(rA, pA, rB, pB, law);
  const Contact3 ba = computePenetrationContactSphereSphere(rB, pB, rA, pA, law);
  const double d = rA + rB - D;
  ASSERT_TRUE(ab.active);
  expectVecNear(ab.force_on_A, -3e5 * std::pow(d, 1.5) * dir, 1e-9, "F = kn d^1.5 along the centres");
  expectVecNear(ba.force_on_A, -ab.force_on_A, 1e-12, "F_A = -F_B");
  EXPECT_EQ(ab.torque_on_A, Vec3::Zero());
  // The point lies on the centre line, and the energy is the integral of the force.
  EXPECT_NEAR((ab.point - pA).cross(dir).norm(), 0.0, 1e-15);
  const double h = 1e-7;
  EXPECT_NEAR((law.energy(d + h) - law.energy(d - h)) / (2 * h), law.force(d), 1e-6 * law.force(d));
  // Sphere on a plane.
  Plane3 ground;
  ground.n = Vec3(0, 0, 1);
  ground.d = 0.0;
  const Contact3 g = computePenetrationContactSpherePlane(rA, Vec3(0.3, 0.1, rA - 0.01), ground, linearPenetrationLaw(1e4));
  expectVecNear(g.force_on_A, Vec3(0, 0, 1e4 * 0.01), 1e-10, "plane");
}

TEST(Penetration, HertzConstant) {
  // Two steel spheres (E = 210 GPa, ν = 0.3) of radius 1 cm: E* = E/(2(1-ν²)), R* = R/2.
  const double E = 2.1e11, nu = 0.3, R = 0.01;
  const double Es = E / (2 * (1 - nu * nu)), Rs = R / 2;
  EXPECT_NEAR(hertzConstant(E, nu, R, E, nu, R), 4.0 / 3.0 * Es * std::sqrt(Rs), 1e-6 * Es);
  // A plane: R* = R.
  EXPECT_NEAR(hertzConstant(E, nu, R, E, nu, INFINITY), 4.0 / 3.0 * Es * std::sqrt(R), 1e-6 * Es);
  EXPECT_THROW(hertzConstant(-1.0, nu, R, E, nu, R), InvalidInput);
  // Two planes, and moduli whose constant underflows (regression: inf and 0 were returned).
  EXPECT_THROW(hertzConstant(E, nu, INFINITY, E, nu, INFINITY), InvalidInput);
  EXPECT_THROW(hertzConstant(1e-320, nu, R, 1e-320, nu, R), InvalidInput);
  EXPECT_THROW(hertzConstant(E, 0.7, R, E, nu, R), InvalidInput);
  EXPECT_THROW(validatePenetrationLaw({1.0, 0.5}), InvalidInput);
  EXPECT_THROW(validateRadius(0.0, "radius"), InvalidInput);
  // The range of polyhedra. Regression: r = 1e103 and 1e-150 were accepted, and a pair of
  // them one radius apart came out as apart (the lens volume overflowed or underflowed).
  EXPECT_THROW(validateRadius(1e103, "radius"), InvalidInput);
  EXPECT_THROW(validateRadius(1e-150, "radius"), InvalidInput);
  EXPECT_NO_THROW(validateRadius(1e50, "radius"));
  EXPECT_NO_THROW(validateRadius(1e-50, "radius"));
  try {
    validateRadius(NAN, "a.radius");
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("a.radius"), std::string::npos);
  }
}

}  // namespace
}  // namespace bullet_ext
