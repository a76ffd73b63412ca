// The crossed-prism path of the 3D kernel (prism_overlap.cpp): two right prisms whose axes cross
// are sliced into parallelograms instead of clipped. The reference that decides correctness is
// the general path (internal::setCrossedPrismPath(false)), and for square rods the analytic
// overlap.
#include <bullet_ext/overlap3d.h>
#include <bullet_ext/tessellation.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../bullet_ext/src/overlap3d_paths.h"
#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

using testing::randomRotation;
using testing::rotationAbout;
using testing::transformed;

// A rod of half length L along x with a rectangular section of half sides hy, hz, as a hull
// (so not a makeBox box, which takes the box path).
ConvexPolyhedron rod(double L, double hy, double hz) {
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back((i & 1) ? L : -L, (i & 2) ? hy : -hy, (i & 4) ? hz : -hz);
  return makeConvexHull(v, "rod");
}

ConvexPolyhedron cylinder(double R, double h, int n) {
  return tessellateWithSegments(cylinderShape(R, h), n).polyhedron;
}

// The general path's answer.
Overlap3 reference(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                   const OverlapQuery3& q) {
  internal::setCrossedPrismPath(false);
  const Overlap3 g = computeOverlap3(A, B, X_AB, q);
  internal::setCrossedPrismPath(true);
  return g;
}

// Every output within round-off of the general path's: the volume relative to its own, the
// centroid relative to O's size, areas and moments relative to O's surface area (moments about
// A's origin, within a unit of it in these tests); `volumeScale` and `size` (the bodies') only
// set a floor far below those.
void expectSame(const Overlap3& o, const Overlap3& g, double volumeScale, double size,
                const std::string& what) {
  ASSERT_EQ(o.overlapping, g.overlapping) << what;
  EXPECT_EQ(o.contained, g.contained) << what;
  const double s = g.area_A + g.area_B;
  EXPECT_NEAR(o.volume, g.volume, 1e-9 * g.volume + 1e-15 * volumeScale) << what;
  EXPECT_LE((o.p_AC_A - g.p_AC_A).norm(), 1e-9 * std::cbrt(g.volume) + 1e-14 * size) << what;
  EXPECT_LE((o.S_A - g.S_A).norm(), 1e-11 * s) << what;
  EXPECT_LE((o.S_B - g.S_B).norm(), 1e-11 * s) << what;
  EXPECT_LE((o.M_A - g.M_A).norm(), 1e-11 * s * size) << what;
  EXPECT_LE((o.M_B - g.M_B).norm(), 1e-11 * s * size) << what;
  EXPECT_NEAR(o.area_A, g.area_A, 1e-11 * s) << what;
  EXPECT_NEAR(o.area_B, g.area_B, 1e-11 * s) << what;
}

// Which shapes are right prisms, and along which axes.
TEST(PrismAxes, FoundOnPrismsOnly) {
  const ConvexPolyhedron cyl = cylinder(0.3, 0.45, 24);
  ASSERT_EQ(cyl.numPrismAxes, 1);
  EXPECT_NEAR(std::abs(cyl.prismAxes[0].axis.z()), 1.0, 1e-15);
  EXPECT_NEAR(cyl.prismAxes[0].hi - cyl.prismAxes[0].lo, 0.9, 1e-14);
  EXPECT_EQ(cyl.faceSize(cyl.prismAxes[0].top), 24);
  EXPECT_EQ(makeBox(Vec3(0.5, 1.0 / 3, 0.7)).numPrismAxes, 3);
  EXPECT_EQ(rod(1.0, 0.2, 1.0 / 3).numPrismAxes, 3);
  // A hexagonal prism from its 12 corners, turned: one axis, along the turned z.
  const Mat3 R = rotationAbout(Vec3(0.2, -0.5, 1.0).normalized(), 0.7);
  std::vector<Vec3> hex;
  for (int i = 0; i < 12; ++i) {
    const double t = (i % 6) * M_PI / 3;
    hex.push_back(R * Vec3(0.4 * std::cos(t), 0.4 * std::sin(t), i < 6 ? -0.25 : 0.25));
  }
  const ConvexPolyhedron h = makeConvexHull(hex);
  ASSERT_EQ(h.numPrismAxes, 1);
  EXPECT_NEAR(std::abs(h.prismAxes[0].axis.dot(R.col(2))), 1.0, 1e-12);
  // Not prisms: a cone, a capsule, a random hull, an oblique prism.
  EXPECT_EQ(tessellateWithSegments(coneShape(0.3, 0.4), 16).polyhedron.numPrismAxes, 0);
  EXPECT_EQ(tessellateWithSegments(capsuleShape(0.3, 0.4), 16).polyhedron.numPrismAxes, 0);
  std::mt19937 rng(3);
  EXPECT_EQ(testing::randomHull(rng, 20).numPrismAxes, 0);
  std::vector<Vec3> oblique;
  for (int i = 0; i < 6; ++i) {
    const double t = (i % 3) * 2 * M_PI / 3;
    oblique.emplace_back(0.4 * std::cos(t) + (i < 3 ? 0.0 : 0.1), 0.4 * std::sin(t),
                         i < 3 ? 0.0 : 0.5);
  }
  EXPECT_EQ(makeConvexHull(oblique).numPrismAxes, 0);
}

// Two square-section rods crossed at angle θ, one raised by d: every slice is the same
// parallelogram of area a = w_A w_B / sin θ over the heights both cover, so
//   V = a (z_hi - z_lo), centroid at the middle of those heights on the z axis,
//   S_A = +z a (A's top face; its side faces cancel), S_B = -S_A (B's bottom face).
// A's top face is centred on the z axis; its side faces y = ±h_A, of area
// a_s = w_B (z_hi - z_lo) / sin θ each, are centred at ±(h_A cot θ, h_A, z_mid), so
// M_A = (0, 0, 2 h_A a_s cot θ).
TEST(PrismOverlap, CrossedRodsAnalytic) {
  const double hA = 1.0 / 3, hB = 0.25, d = 0.4, theta = 1.1;
  const ConvexPolyhedron A = rod(2.0, hA, hA), B = rod(1.5, hB, hB);
  const Pose3 X_AB(rotationAbout(Vec3::UnitZ(), theta), Vec3(0, 0, d));
  const double zlo = d - hB, zhi = hA, area = (2 * hA) * (2 * hB) / std::sin(theta);
  const double sideA = (2 * hB) / std::sin(theta) * (zhi - zlo);
  const double sideB = (2 * hA) / std::sin(theta) * (zhi - zlo);
  for (const bool swap : {false, true}) {
    const long before = internal::crossedPrismCount();
    const Overlap3 o = swap ? computeOverlap3(B, A, X_AB.inverse()) : computeOverlap3(A, B, X_AB);
    EXPECT_EQ(internal::crossedPrismCount() - before, 1) << swap;
    ASSERT_TRUE(o.overlapping);
    EXPECT_NEAR(o.volume, area * (zhi - zlo), 1e-14) << swap;
    // Results in the first body's frame.
    const Pose3 X = swap ? X_AB.inverse() : Pose3();
    EXPECT_LE((o.p_AC_A - X * Vec3(0, 0, 0.5 * (zlo + zhi))).norm(), 1e-14) << swap;
    const Vec3 SA = (swap ? -area : area) * (X.R * Vec3::UnitZ());
    EXPECT_LE((o.S_A - SA).norm(), 1e-14) << swap;
    EXPECT_LE((o.S_B + SA).norm(), 1e-14) << swap;
    const Vec3 M(0, 0, 2 * hA * sideA / std::tan(theta));
    EXPECT_LE((o.M_A - (swap ? Vec3(-(X.R * M)) : M)).norm(), 1e-14) << swap;
    EXPECT_LE((o.M_A + o.M_B).norm(), 1e-14) << swap;
    // Both faces across the axes, and each body's two side faces.
    EXPECT_NEAR(o.area_A, area + 2 * (swap ? sideB : sideA), 1e-14) << swap;
    EXPECT_NEAR(o.area_B, area + 2 * (swap ? sideA : sideB), 1e-14) << swap;
  }
}

// Crossed cylinders (uniform and refined-patch tessellations), a hexagonal prism and a box
// against a cylinder, at random crossing angles, spins, offsets and depths from 1e-4 to 0.5 of
// the diameter, both orders, with and without the volume. Some poses put O against a cap, where
// the general path answers (both are counted).
TEST(PrismOverlap, AgreesWithTheGeneralPath) {
  std::mt19937 rng(2012);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  TessellationDef coarse = defaultTessellationDef();
  coarse.tolerance = 0.02;
  RefinementDef patch = defaultRefinementDef();
  patch.tolerance = 4e-4;
  patch.halfAngle = 0.3;
  patch.direction = Vec3(0.3, -1.0, 0.1).normalized();
  std::vector<Vec3> hex;
  for (int i = 0; i < 12; ++i) {
    const double t = (i % 6) * M_PI / 3 + 0.2;
    hex.emplace_back(0.35 * std::cos(t), 0.3 * std::sin(t), i < 6 ? -0.5 : 0.45);
  }
  const ConvexPolyhedron shapes[] = {
      cylinder(0.3, 0.6, 24), cylinder(0.25, 0.5, 96),
      tessellateRefined(cylinderShape(0.3, 0.45), coarse, patch).polyhedron, makeConvexHull(hex),
      makeBox(Vec3(0.6, 0.2, 1.0 / 3))};
  const int pairs[][2] = {{0, 0}, {0, 1}, {1, 1}, {2, 2}, {2, 0}, {3, 0}, {3, 3}, {4, 0}, {4, 2}};
  // taken counts the calls on the path, fallback those it left to the clipping (trials away
  // from the smallest angle).
  long taken = 0, fallback = 0;
  for (const auto& pr : pairs) {
    const ConvexPolyhedron& A = shapes[pr[0]];
    const ConvexPolyhedron& B = shapes[pr[1]];
    const Vec3 aA = A.prismAxes[0].axis, aB_B = B.prismAxes[0].axis;
    for (int trial = 0; trial < 40; ++trial) {
      // B's axis at angle θ to A's, about a random common normal n; B spun about its axis.
      const Vec3 n =
          (A.prismAxes[0].axis.cross(Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5))).normalized();
      // Every fifth trial near the path's smallest angle, asin(0.05), on either side of it.
      const double theta =
          trial % 5 == 4 ? std::asin(0.05) * (0.97 + 0.06 * u(rng)) : 0.2 + (M_PI - 0.4) * u(rng);
      const Vec3 aB = rotationAbout(n, theta) * aA;
      const Mat3 spin = rotationAbout(aB_B, 2 * M_PI * u(rng));
      // The rotation taking B's axis to aB, then the spin first.
      const Mat3 R = Eigen::Quaterniond::FromTwoVectors(aB_B, aB).toRotationMatrix() * spin;
      // Along n: B's lowest point at A's highest, then down by the depth; along both axes a
      // random offset, now and then far enough for O to reach a cap.
      const double depth = std::pow(10.0, -4.0 + 3.7 * u(rng)) * 2 * std::min(A.size, B.size);
      const double reach = trial % 4 == 0 ? 1.0 : 0.3;
      Vec3 p = (reach * (u(rng) - 0.5) * 2 * A.size) * aA;
      p += (reach * (u(rng) - 0.5) * 2 * B.size) * aB;
      double topA = -1e300, botB = 1e300;
      for (const Vec3& v : A.vertices) topA = std::max(topA, n.dot(v));
      for (const Vec3& v : B.vertices) botB = std::min(botB, n.dot(R * v + p));
      p += (topA - botB - depth) * n;
      const Pose3 X_AB(R, p);
      for (const bool swap : {false, true}) {
        const ConvexPolyhedron& P = swap ? B : A;
        const ConvexPolyhedron& Q = swap ? A : B;
        const Pose3 X = swap ? X_AB.inverse() : X_AB;
        for (const bool volume : {true, false}) {
          OverlapQuery3 q;
          q.volume = volume;
          const long before = internal::crossedPrismCount();
          const Overlap3 o = computeOverlap3(P, Q, X, q);
          if (trial % 5 != 4) (internal::crossedPrismCount() > before ? taken : fallback) += 1;
          const Overlap3 g = reference(P, Q, X, q);
          expectSame(o, g, std::min(A.volume, B.volume), std::max(A.size, B.size),
                     "pair " + std::to_string(pr[0]) + "," + std::to_string(pr[1]) + " trial " +
                         std::to_string(trial) + (swap ? " swapped" : "") +
                         (volume ? "" : " no volume"));
        }
      }
    }
  }
  // Away from the smallest angle most poses take the path, and some fall back to the general
  // one (O against a cap); near it the path mostly declines.
  const long calls = taken + fallback;
  ::testing::Test::RecordProperty("taken", std::to_string(taken));
  ::testing::Test::RecordProperty("general", std::to_string(fallback));
  EXPECT_GT(taken, calls / 2);
  EXPECT_GT(fallback, calls / 20);
}

// Faces across the common normal (normal ±n) on both bodies: rods and hexagonal prisms whose
// side faces are turned to face n, at random crossing angles, offsets and depths, so that the
// lowest or highest slice is a face of A or B; against the general path, both orders.
TEST(PrismOverlap, FacesAcrossTheNormalAgreeWithTheGeneralPath) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> hex;
  for (int i = 0; i < 12; ++i) {
    const double t = (i % 6) * M_PI / 3;
    hex.emplace_back(0.35 * std::cos(t), 0.35 * std::sin(t), i < 6 ? -1.3 : 1.2);
  }
  // Along z: the rod turned onto z, the hexagon (corners at k 60°, so faces at ±y); long enough
  // that O keeps off the caps at most angles.
  const Mat3 toZ = rotationAbout(Vec3::UnitY(), -M_PI / 2);
  const ConvexPolyhedron rodZ = transformed(rod(0.9, 0.2, 1.0 / 3), Pose3(toZ, Vec3::Zero()));
  const ConvexPolyhedron hexZ = makeConvexHull(hex);
  const ConvexPolyhedron* shapes[] = {&rodZ, &hexZ};
  long taken = 0, calls = 0;
  for (int trial = 0; trial < 80; ++trial) {
    const ConvexPolyhedron& A = *shapes[trial % 2];
    const ConvexPolyhedron& B = *shapes[(trial / 2) % 2];
    // Both axes along z, B turned about y (the common normal) by θ; each has faces at ±y.
    const double theta = 0.6 + (M_PI - 1.2) * u(rng);
    const Mat3 R = rotationAbout(Vec3::UnitY(), theta);
    double topA = -1e300, botB = 1e300;
    for (const Vec3& v : A.vertices) topA = std::max(topA, v.y());
    for (const Vec3& v : B.vertices) botB = std::min(botB, (R * v).y());
    const double depth = std::pow(10.0, -3.0 + 2.5 * u(rng)) * 0.4;
    const Pose3 X_AB(R, Vec3(0.2 * (u(rng) - 0.5), topA - botB - depth, 0.2 * (u(rng) - 0.5)));
    for (const bool swap : {false, true}) {
      const Pose3 X = swap ? X_AB.inverse() : X_AB;
      const ConvexPolyhedron& P = swap ? B : A;
      const ConvexPolyhedron& Q = swap ? A : B;
      const long before = internal::crossedPrismCount();
      const Overlap3 o = computeOverlap3(P, Q, X);
      taken += internal::crossedPrismCount() - before;
      ++calls;
      expectSame(o, reference(P, Q, X, {}), std::min(A.volume, B.volume), 1.0,
                 "trial " + std::to_string(trial) + (swap ? " swapped" : ""));
    }
  }
  EXPECT_GT(taken, calls * 3 / 4);
}

// Regression: a section with three vertices on one line across the normal (explicit faces, not
// merged) left a flat step inside a chain, where the heights differed by an ulp: the slab lost
// a piece (V 0.000412560 for 0.000416852) or a face was dropped (|S_A + S_B| 1e-3). And a
// corner listed twice gave a side face of no length: NaN in S_A.
TEST(PrismOverlap, CollinearAndRepeatedSectionVertices) {
  // Along z, or along x with the section in (y, z): the builder takes the repeated corner's
  // side face (no area) for a plane across the axis only then.
  const auto prismFrom = [](const std::vector<Vec2>& sec, double h, bool alongX,
                            const std::string& what) {
    const int n = static_cast<int>(sec.size());
    std::vector<Vec3> v;
    for (int k = 0; k < 2; ++k) {
      for (const Vec2& q : sec) {
        v.push_back(alongX ? Vec3(k ? h : -h, q.x(), q.y()) : Vec3(q.x(), q.y(), k ? h : -h));
      }
    }
    std::vector<std::vector<int>> f(2);
    for (int i = n - 1; i >= 0; --i) f[0].push_back(i);
    for (int i = 0; i < n; ++i) f[1].push_back(n + i);
    for (int i = 0; i < n; ++i) f.push_back({i, (i + 1) % n, n + (i + 1) % n, n + i});
    return makePolyhedronFromFaces(v, f, what);
  };
  const ConvexPolyhedron plank = prismFrom({{-0.3, -0.2},
                                            {0.29, -0.2},
                                            {0.3, -0.2},
                                            {0.3, 0.03},
                                            {0.3, 0.2},
                                            {0.29, 0.2},
                                            {-0.3, 0.2},
                                            {-0.3, -0.05}},
                                           0.5, false, "plank");
  const ConvexPolyhedron twice = prismFrom(
      {{-0.2, -0.2}, {0.2, -0.2}, {0.2, 0.2}, {0.2, 0.2}, {-0.2, 0.2}}, 1.0, true, "corner twice");
  ASSERT_EQ(plank.numPrismAxes, 1);
  ASSERT_EQ(twice.numPrismAxes, 1);
  EXPECT_EQ(twice.prismAxes[0].sectionX.size(), 4u);
  const ConvexPolyhedron cyl = cylinder(0.1, 0.6, 24);
  long taken = 0, calls = 0;
  // B's axis at 1 rad from z in the plane y = 0, tilted towards y by k 1e-17 (so that the
  // collinear vertices' heights differ by ulps), resting 0.01 deep on either face y = ±0.2.
  const auto check = [&](const ConvexPolyhedron& A, const Pose3& X, const std::string& what) {
    const long before = internal::crossedPrismCount();
    const Overlap3 o = computeOverlap3(A, cyl, X);
    taken += internal::crossedPrismCount() - before;
    ++calls;
    expectSame(o, reference(A, cyl, X, {}), cyl.volume, 1.0, what);
    EXPECT_LE((o.S_A + o.S_B).norm(), 1e-12) << what;
  };
  for (int k = -40; k <= 40; ++k) {
    const Vec3 aB = Vec3(std::sin(1.0), k * 1e-17, std::cos(1.0)).normalized();
    const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), aB).toRotationMatrix();
    for (const double side : {1.0, -1.0})
      check(plank, Pose3(R, Vec3(0.05, side * (0.2 + 0.1 - 0.01), 0.02)),
            "plank, k " + std::to_string(k));
  }
  // The doubled corner (0.2, 0.2) of the square along x: B across its top face, and across the
  // corner itself along the diagonal.
  const Mat3 toX = rotationAbout(Vec3::UnitY(), M_PI / 2);
  const Vec3 d = Vec3(0, 1, 1).normalized();
  check(twice, Pose3(rotationAbout(Vec3::UnitZ(), 0.8) * toX, Vec3(0.1, 0.05, 0.2 + 0.1 - 0.02)),
        "corner twice, top");
  check(twice,
        Pose3(rotationAbout(d, 0.8) * toX, Vec3(0.1, 0, 0) + (0.2 * std::sqrt(2.0) + 0.08) * d),
        "corner twice, corner");
  EXPECT_EQ(taken, calls);
}

// Regression: a box whose top face is turned by 1e-9 rad about the axis has twisted side faces,
// whose normals still lie across the axis; it was taken for a prism. Turned by 1e-13 it is one
// within the tolerance.
TEST(PrismAxes, TwistedCapsAreNotPrisms) {
  for (const double twist : {1e-9, 1e-13}) {
    std::vector<Vec3> v;
    for (int i = 0; i < 8; ++i) {
      const Vec3 c((i & 1) ? 0.3 : -0.3, (i & 2) ? 0.2 : -0.2, (i & 4) ? 0.5 : -0.5);
      v.push_back((i & 4) ? Vec3(rotationAbout(Vec3::UnitZ(), twist) * c) : c);
    }
    const std::vector<std::vector<int>> faces = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                                 {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    const ConvexPolyhedron P = makePolyhedronFromFaces(v, faces, "twisted");
    EXPECT_EQ(P.numPrismAxes, twist > 1e-12 ? 0 : 3) << twist;
  }
}

// ∂V/∂p_B = S_B and ∂V/∂θ_B = M_B (B moved and turned about A's origin) by central differences,
// on crossed refined-patch cylinders at a shallow depth, where the path is taken throughout.
TEST(PrismOverlap, FiniteDifferenceGradients) {
  TessellationDef coarse = defaultTessellationDef();
  coarse.tolerance = 0.02;
  RefinementDef patch = defaultRefinementDef();
  patch.tolerance = 4e-4;
  patch.halfAngle = 0.25;
  patch.direction = Vec3::UnitY();
  const ConvexPolyhedron A = tessellateRefined(cylinderShape(0.1, 0.15), coarse, patch).polyhedron;
  patch.direction = -Vec3::UnitY();
  const ConvexPolyhedron B = tessellateRefined(cylinderShape(0.1, 0.12), coarse, patch).polyhedron;
  // A along z, B along x above it in y, crossed at 1.2 rad, 0.003 deep.
  const Mat3 R = rotationAbout(Vec3::UnitY(), 1.2);
  const Pose3 X_AB(R, Vec3(0.01, 0.2 - 0.003, -0.02));
  const long before = internal::crossedPrismCount();
  const Overlap3 o = computeOverlap3(A, B, X_AB);
  ASSERT_TRUE(o.overlapping);
  const double h = 1e-8, ha = 1e-8;
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = Vec3::Unit(k);
    const double vp = computeOverlap3(A, B, Pose3(R, X_AB.p + h * e)).volume;
    const double vm = computeOverlap3(A, B, Pose3(R, X_AB.p - h * e)).volume;
    EXPECT_NEAR((vp - vm) / (2 * h), o.S_B[k], 1e-5 * o.S_B.norm()) << k;
    const Mat3 Rp = rotationAbout(e, ha), Rm = rotationAbout(e, -ha);
    const double wp = computeOverlap3(A, B, Pose3(Rp * R, Rp * X_AB.p)).volume;
    const double wm = computeOverlap3(A, B, Pose3(Rm * R, Rm * X_AB.p)).volume;
    EXPECT_NEAR((wp - wm) / (2 * ha), o.M_B[k], 1e-5 * o.M_B.norm() + 1e-12) << k;
  }
  EXPECT_EQ(internal::crossedPrismCount() - before, 13);
}

// Degenerate cases that the path leaves to the general one, which then decides as before:
// faces across the axes coplanar with the same normal (two rods' bottoms at one height),
// touching (B's bottom on A's top), and O against a cap (a cylinder standing on another's side).
TEST(PrismOverlap, DegenerateCasesFallBack) {
  const ConvexPolyhedron A = rod(2.0, 1.0 / 3, 0.3), B = rod(1.5, 0.25, 0.2);
  const Mat3 R = rotationAbout(Vec3::UnitZ(), 0.9);
  const ConvexPolyhedron cyl = cylinder(0.3, 0.45, 24);
  const Pose3 cases[] = {{R, Vec3(0.1, -0.05, -0.1)},  // bottoms both at z = -0.3
                         {R, Vec3(0.1, -0.05, 0.5)}};  // B's bottom on A's top
  for (const Pose3& X : cases) {
    for (const bool swap : {false, true}) {
      const Pose3 Y = swap ? X.inverse() : X;
      const long before = internal::crossedPrismCount();
      const Overlap3 o = swap ? computeOverlap3(B, A, Y) : computeOverlap3(A, B, Y);
      EXPECT_EQ(internal::crossedPrismCount(), before);
      const Overlap3 g = swap ? reference(B, A, Y, {}) : reference(A, B, Y, {});
      expectSame(o, g, B.volume, 2.0, swap ? "swapped" : "");
    }
  }
  EXPECT_FALSE(computeOverlap3(A, B, cases[1]).overlapping);
  // Standing: B's axis along A's x, B's bottom cap 0.01 into A's side.
  const Pose3 X_AB(rotationAbout(Vec3::UnitY(), M_PI / 2), Vec3(0.3 + 0.45 - 0.01, 0.02, 0.1));
  const long before = internal::crossedPrismCount();
  const Overlap3 o = computeOverlap3(cyl, cyl, X_AB);
  EXPECT_EQ(internal::crossedPrismCount(), before);
  EXPECT_TRUE(o.overlapping);
  // A pose with a NaN, crossed: no path, no crash, no volume.
  for (int k = 0; k < 3; ++k) {
    Pose3 X(rotationAbout(Vec3::UnitY(), M_PI / 2), Vec3(0.1, 0.55, 0.0));
    X.p[k] = std::nan("");
    const Overlap3 n = computeOverlap3(cyl, cyl, X);
    EXPECT_FALSE(n.overlapping) << k;
    EXPECT_EQ(n.volume, 0.0) << k;
  }
  EXPECT_EQ(internal::crossedPrismCount(), before);
}

// Apart along the common normal, though the bounding boxes overlap: no overlap, from the path
// itself. The normal points between two of A's vertices, where its section reaches less far.
TEST(PrismOverlap, ApartAcrossTheNormal) {
  const ConvexPolyhedron A = cylinder(0.3, 0.6, 24);
  const Vec3 n(std::cos(M_PI / 24), std::sin(M_PI / 24), 0.0);
  const Mat3 R = rotationAbout(n, 1.0);
  double top = -1e300, bottom = 1e300;
  for (const Vec3& v : A.vertices) {
    top = std::max(top, n.dot(v));
    bottom = std::min(bottom, n.dot(R * v));
  }
  const Pose3 X_AB(R, (top - bottom + 1e-4) * n + Vec3(0, 0, 0.05));
  const long before = internal::crossedPrismCount();
  const Overlap3 o = computeOverlap3(A, A, X_AB);
  EXPECT_FALSE(o.overlapping);
  EXPECT_EQ(o.volume, 0.0);
  EXPECT_EQ(internal::crossedPrismCount() - before, 1);
  EXPECT_FALSE(reference(A, A, X_AB, {}).overlapping);
}

}  // namespace
}  // namespace bullet_ext
