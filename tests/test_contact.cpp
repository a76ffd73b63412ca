// The contact model: potentials, equal and opposite wrenches on one line of action, the
// contact point, asking for less, and work around closed paths (paper Sections 2, 4.2, 5).
#include <bullet_ext/contact.h>
#include <gtest/gtest.h>

#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

using testing::overlappingPose;
using testing::randomHull;
using testing::randomPolygon;
using testing::randomPose;
using testing::rotationAbout;

ContactDef defWith(const Potential& p) {
  ContactDef def = defaultContactDef();
  def.potential = p;
  return def;
}

// ---------------------------------------------------------------------------------------
// Potentials

// Table 1 values, and φ' is the derivative of φ (central differences).
TEST(Potential, ValuesAndDerivatives) {
  const double kn = 3.7;
  const std::vector<Potential> all = {linearPotential(kn), hertzPotential(kn), powerPotential(kn, 2.0),
                                      powerPotential(kn, 2.5), customPotential([](double V) { return V * V * V; },
                                                                               [](double V) { return 3 * V * V; })};
  EXPECT_NEAR(all[0].value(0.2), kn * 0.2, 1e-15);
  EXPECT_NEAR(all[1].value(0.2), 2.0 / 3 * kn * std::pow(0.2, 1.5), 1e-15);
  EXPECT_NEAR(all[2].value(0.2), kn * 0.04 / 2, 1e-15);
  EXPECT_NEAR(all[3].derivative(0.2), kn * std::pow(0.2, 1.5), 1e-15);
  for (const Potential& p : all) {
    EXPECT_EQ(p.value(0.0), 0.0);
    for (double V : {1e-3, 0.1, 1.0 / 3, 2.0}) {
      const double h = 1e-6 * V;
      const double fd = (p.value(V + h) - p.value(V - h)) / (2 * h);
      EXPECT_NEAR(p.derivative(V), fd, 1e-7 * std::abs(fd) + 1e-12) << potentialModelName(p.model) << " " << V;
    }
  }
  EXPECT_FALSE(linearPotential(1).needsVolume());
  EXPECT_TRUE(hertzPotential(1).needsVolume());
}

TEST(Potential, BadParametersAreRefusedByName) {
  auto message = [](const Potential& p) {
    try {
      validatePotential(p);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message(powerPotential(2.0, 1.5)), "accepted");
  EXPECT_NE(message(linearPotential(-1.0)).find("potential.kn"), std::string::npos);
  EXPECT_NE(message(linearPotential(0.0)).find("positive"), std::string::npos);
  EXPECT_NE(message(hertzPotential(NAN)).find("potential.kn"), std::string::npos);
  EXPECT_NE(message(powerPotential(1.0, 0.5)).find("potential.m"), std::string::npos);
  EXPECT_NE(message(powerPotential(1.0, INFINITY)).find("potential.m"), std::string::npos);
  EXPECT_NE(message(customPotential(nullptr, nullptr)).find("phi and dphi"), std::string::npos);
  EXPECT_NE(message(customPotential([](double V) { return V + 1; }, [](double) { return 1.0; })).find("phi(0)"),
            std::string::npos);
  EXPECT_NE(message(customPotential([](double V) { return -V; }, [](double) { return -1.0; })).find("increasing"),
            std::string::npos);
  EXPECT_THROW(parsePotentialModel("quadratic"), InvalidInput);
  EXPECT_EQ(parsePotentialModel("hertz"), PotentialModel::Hertz);
}

// ---------------------------------------------------------------------------------------
// Forces and torques

// Each pair is computed as (A,B) and as (B,A), independently: the second run integrates G_A
// where the first integrates G_B. The wrenches must be equal and opposite on one line.
TEST(Contact3D, EqualAndOppositeOnOneLineOfAction) {
  std::mt19937 rng(123);
  for (int trial = 0; trial < 60; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 6 + trial % 18, Vec3(1.0, 0.7, 0.5));
    const ConvexPolyhedron B = trial % 2 ? makeBox(Vec3(0.3, 0.45, 1.0 / 3)) : randomHull(rng, 10);
    const Pose3 X_AB = overlappingPose(rng, A, B, 1e-3, 0.1);
    const Pose3 X_WA = randomPose(rng, 20.0);
    const Pose3 X_WB = X_WA * X_AB;
    const ContactDef def = defWith(trial % 3 == 0 ? hertzPotential(2.0) : powerPotential(1.5, 2.0));
    const Contact3 ab = computeContact3(A, X_WA, B, X_WB, def);
    const Contact3 ba = computeContact3(B, X_WB, A, X_WA, def);
    ASSERT_TRUE(ab.active && ba.active) << trial;
    const double F = ab.force_on_A.norm();
    const double Lsz = 20.0 + 2.0;
    EXPECT_LE((ab.force_on_A + ba.force_on_A).norm(), 1e-11 * F) << trial;
    EXPECT_LE((ab.force_on_A + ab.force_on_B).norm(), 1e-15 * F) << trial;
    // The torque on B computed from G_A (run ba) equals the one the model derives for B.
    EXPECT_LE((ab.torque_on_B - ba.torque_on_A).norm(), 1e-10 * F * Lsz) << trial;
    // Total moment about the world origin vanishes.
    const Vec3 total = ab.torque_on_A + X_WA.p.cross(ab.force_on_A) + ab.torque_on_B + X_WB.p.cross(ab.force_on_B);
    EXPECT_LE(total.norm(), 1e-11 * F * Lsz) << trial;
    // Normal and point: the same from both sides.
    EXPECT_LE((ab.normal + ba.normal).norm(), 1e-11) << trial;
    EXPECT_LE((ab.point - ba.point).norm(), 1e-9) << trial;
    // The point lies on the line of action (the torque's part normal to F is r × F) and on the
    // plane through O's centroid with normal n_c.
    const Vec3 r = ab.point - X_WA.p;
    const Vec3 Tperp = ab.torque_on_A - ab.normal * ab.normal.dot(ab.torque_on_A);
    EXPECT_LE((r.cross(ab.force_on_A) - Tperp).norm(), 1e-10 * F * Lsz) << trial;
    EXPECT_NEAR(ab.normal.dot(ab.point - ab.centroid), 0.0, 1e-10) << trial;
    // The force pushes A out of B: it points along B's outward normals, so moving A along
    // it reduces the overlap volume.
    const Overlap3 o = computeOverlap3(A, B, relativePose(X_WA, X_WB));
    EXPECT_LT((X_WA.R * o.S_A).dot(ab.normal), 0.0);
    EXPECT_NEAR(ab.energy, def.potential.value(o.volume), 1e-15 * (1 + ab.energy));
  }
}

// Flat face contact: V = a d, the force is φ'(V) a along the face normal through the
// middle of the footprint (Table 1, right column).
TEST(Contact3D, FaceContactMatchesTable1) {
  const ConvexPolyhedron floor = makeBox(Vec3(2.0, 2.0, 0.5));
  const Vec3 h(0.2, 1.0 / 3, 0.25);
  const ConvexPolyhedron box = makeBox(h);
  const double d = 1e-3, a = 4 * h.x() * h.y();
  const Pose3 X_WF(Mat3::Identity(), Vec3(0.1, -0.3, -0.5));
  const Pose3 X_WA(rotationAbout(Vec3::UnitZ(), 0.6), Vec3(0.3, 0.2, h.z() - d));
  for (const Potential& p : {linearPotential(5.0), hertzPotential(5.0), powerPotential(5.0, 2.0)}) {
    const Contact3 c = computeContact3(box, X_WA, floor, X_WF, defWith(p));
    ASSERT_TRUE(c.active);
    EXPECT_NEAR(c.volume, a * d, 1e-15);
    const Vec3 expected = Vec3::UnitZ() * p.derivative(a * d) * a;
    EXPECT_LE((c.force_on_A - expected).norm(), 1e-12 * expected.norm()) << potentialModelName(p.model);
    // Pressure is uniform: the resultant acts below the box's centre, so no torque on A.
    EXPECT_LE(c.torque_on_A.norm(), 1e-12 * expected.norm());
    EXPECT_LE((c.point - Vec3(0.3, 0.2, -d / 2)).norm(), 1e-12);
  }
}

// Asking for less: a linear potential without energy and point clips only G_B, and gives the
// same force and torque.
TEST(Contact3D, AskingForLessGivesTheSameForce) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 20; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 14), B = randomHull(rng, 9);
    const Pose3 X_WA = randomPose(rng, 3.0);
    const Pose3 X_WB = X_WA * overlappingPose(rng, A, B, 0.01, 0.1);
    ContactDef full = defWith(linearPotential(2.5));
    ContactDef lean = full;
    lean.computeEnergy = false;
    lean.computeContactPoint = false;
    EXPECT_TRUE(overlapQuery3(full).volume);
    EXPECT_FALSE(overlapQuery3(lean).volume);
    const Contact3 a = computeContact3(A, X_WA, B, X_WB, full);
    const Contact3 b = computeContact3(A, X_WA, B, X_WB, lean);
    EXPECT_LE((a.force_on_A - b.force_on_A).norm(), 1e-12 * a.force_on_A.norm());
    EXPECT_LE((a.torque_on_A - b.torque_on_A).norm(), 1e-11 * (1 + a.torque_on_A.norm()));
    EXPECT_FALSE(b.hasPoint);
    EXPECT_EQ(b.volume, 0.0);  // not computed
    EXPECT_GT(a.volume, 0.0);
  }
}

// Contained: the overlap is reported but there is no force (the model's known limit).
TEST(Contact3D, ContainedHasNoForceAndIsFlagged) {
  const Contact3 c = computeContact3(makeBox(Vec3(1, 1, 1)), Pose3(), makeBox(Vec3(0.1, 0.2, 0.3)),
                                     Pose3(rotationAbout(Vec3(1, 0, 1), 0.3), Vec3(0.2, 0.1, 0)),
                                     defaultContactDef());
  EXPECT_TRUE(c.active);
  EXPECT_TRUE(c.contained);
  EXPECT_FALSE(c.hasPoint);
  EXPECT_LE(c.force_on_A.norm(), 1e-12);
  EXPECT_GT(c.energy, 0.0);
}

// ---------------------------------------------------------------------------------------
// 2D

TEST(Contact2D, EqualAndOppositeAndChordMidpoint) {
  std::mt19937 rng(55);
  for (int trial = 0; trial < 80; ++trial) {
    const ConvexPolygon A = randomPolygon(rng, 3 + trial % 9);
    const ConvexPolygon B = randomPolygon(rng, 4 + trial % 7, Vec2(0.5, 0.8));
    std::uniform_real_distribution<double> u(-5, 5);
    const Pose2 X_WA(u(rng), Vec2(u(rng), u(rng)));
    const Pose2 X_WB = X_WA * testing::overlappingPose2(rng, A, B, 1e-3, 0.1);
    const ContactDef def = defWith(powerPotential(2.0, 2.0));
    const Contact2 ab = computeContact2(A, X_WA, B, X_WB, def);
    const Contact2 ba = computeContact2(B, X_WB, A, X_WA, def);
    ASSERT_TRUE(ab.active && ba.active) << trial;
    const double F = ab.force_on_A.norm();
    EXPECT_LE((ab.force_on_A + ba.force_on_A).norm(), 1e-12 * F) << trial;
    EXPECT_NEAR(ab.torque_on_B, ba.torque_on_A, 1e-11 * F * 10) << trial;
    // The contact point is on the line of action: (x - o_A) × F = T_A.
    EXPECT_NEAR(cross2(ab.point - X_WA.p, ab.force_on_A), ab.torque_on_A, 1e-11 * F * 10) << trial;
    EXPECT_NEAR(cross2(ba.point - X_WB.p, ba.force_on_A), ba.torque_on_A, 1e-11 * F * 10) << trial;
    // With one chain, |F| = φ'(A) b_w and the point is the chord midpoint (Eqs. 37, 43).
    const Overlap2 o = computeOverlap2(A, B, relativePose(X_WA, X_WB));
    if (o.chainsB == 1) {
      EXPECT_NEAR(F, def.potential.derivative(o.area) * (o.h_A - o.g_A).norm(), 1e-12 * F);
      EXPECT_LE((ab.point - X_WA * (0.5 * (o.g_A + o.h_A))).norm(), 1e-12);
      // The normal is perpendicular to the chord g-h.
      EXPECT_NEAR(ab.normal.dot(X_WA.R * (o.h_A - o.g_A)), 0.0, 1e-12);
    }
  }
}

// Through-penetration (Fig. 7b): two chains; the point is the line's point nearest the
// centroid of O.
TEST(Contact2D, ThroughPenetrationPoint) {
  const ConvexPolygon A = makeRectangle(Vec2(0.5, 0.4));
  const ConvexPolygon bar = makeRectangle(Vec2(2.0, 0.05));
  const Pose2 X_WA(0.2, Vec2(1, 2));
  const Pose2 X_WB = X_WA * Pose2(0.3, Vec2(0.1, 0.25));
  const Contact2 c = computeContact2(A, X_WA, bar, X_WB, defWith(linearPotential(1.0)));
  ASSERT_TRUE(c.hasPoint);
  EXPECT_NEAR(cross2(c.point - X_WA.p, c.force_on_A), c.torque_on_A, 1e-12);
  EXPECT_NEAR(c.normal.dot(c.point - c.centroid), 0.0, 1e-12);
  EXPECT_GT(c.force_on_A.norm(), 0.0);
}

// The normal and the contact point are geometric: the same for every stiffness. Regression:
// they were taken from |F|, so kn = 1e160 gave the normal [0, 0, 0] (|F|² overflowed) with a
// nonzero force, and kn = 1e-160 in 2D a normal off by 1e-3 (|F| subnormal).
TEST(Contact3D, NormalAndPointDoNotDependOnStiffness) {
  std::mt19937 rng(77);
  for (int trial = 0; trial < 10; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 12, Vec3(1.0, 0.7, 0.5));
    const ConvexPolyhedron B = makeBox(Vec3(0.3, 0.45, 1.0 / 3));
    const Pose3 X_AB = overlappingPose(rng, A, B, 1e-3, 0.1);
    const Pose3 X_WA = randomPose(rng, 20.0);
    const Pose3 X_WB = X_WA * X_AB;
    const Contact3 ref = computeContact3(A, X_WA, B, X_WB, defWith(powerPotential(1.0, 2.0)));
    ASSERT_TRUE(ref.hasPoint) << trial;
    for (const double kn : {1e-160, 1e-60, 1e60, 1e160}) {
      for (const bool swap : {false, true}) {
        const ContactDef def = defWith(powerPotential(kn, 2.0));
        const Contact3 c = swap ? computeContact3(B, X_WB, A, X_WA, def)
                                : computeContact3(A, X_WA, B, X_WB, def);
        ASSERT_TRUE(c.hasPoint) << trial << " kn " << kn;
        const Vec3 n = swap ? Vec3(-c.normal) : c.normal;
        EXPECT_LE((n - ref.normal).norm(), 1e-12) << trial << " kn " << kn << " swap " << swap;
        EXPECT_LE((c.point - ref.point).norm(), 1e-9) << trial << " kn " << kn << " swap " << swap;
        EXPECT_NEAR(c.normal.norm(), 1.0, 1e-15);
      }
    }
  }
}

TEST(Contact2D, NormalAndPointDoNotDependOnStiffness) {
  // Through-penetration (two chains of G_B): the point comes from the line of action.
  const ConvexPolygon A = makeRectangle(Vec2(0.5, 0.4));
  const ConvexPolygon bar = makeRectangle(Vec2(2.0, 0.05));
  const Pose2 X_WA(0.2, Vec2(1, 2));
  const Pose2 X_WB = X_WA * Pose2(0.3, Vec2(0.1, 0.25));
  // And a corner contact (one chain), the chord midpoint.
  const ConvexPolygon P = makeRectangle(Vec2(1.0 / 3, 0.25));
  const Pose2 X_WP = X_WA * Pose2(0.7, Vec2(0.75, 0.5));
  for (const ConvexPolygon* B : {&bar, &P}) {
    const Pose2& X_WBb = B == &bar ? X_WB : X_WP;
    const Contact2 ref = computeContact2(A, X_WA, *B, X_WBb, defWith(linearPotential(1.0)));
    ASSERT_TRUE(ref.hasPoint);
    for (const double kn : {1e-160, 1e160}) {
      for (const bool swap : {false, true}) {
        const ContactDef def = defWith(linearPotential(kn));
        const Contact2 c = swap ? computeContact2(*B, X_WBb, A, X_WA, def)
                                : computeContact2(A, X_WA, *B, X_WBb, def);
        ASSERT_TRUE(c.hasPoint) << kn;
        const Vec2 n = swap ? Vec2(-c.normal) : c.normal;
        EXPECT_LE((n - ref.normal).norm(), 1e-12) << kn << " swap " << swap;
        EXPECT_LE((c.point - ref.point).norm(), 1e-9) << kn << " swap " << swap;
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// Work (energy conservation of the force field)

// Paper Section 4.2: a polygon moves across a fixed one from no contact, through corner/corner
// contact, to no contact. |F| = b_w (φ = A) and |F| = b_w A (φ = A²/2) do no net work;
// |F| = A along the same normal derives from no potential and does.
TEST(ClosedPathWork, Paper42ThreeForceLaws) {
  const ConvexPolygon A = makeRectangle(Vec2(1.0 / 3, 1.0 / 3));
  const ConvexPolygon B = makeRectangle(Vec2(0.5, 0.25));
  const Pose2 X_WB(0.4, Vec2(0.0, 0.0));
  const double y = 0.55;  // A's lowest corner passes through B's upper corner
  const int N = 20000;
  const double x0 = -1.6, x1 = 1.6, dx = (x1 - x0) / N;
  double W[3] = {0, 0, 0}, Wpos[3] = {0, 0, 0};
  double prev[3] = {0, 0, 0};
  bool touched = false;
  for (int i = 0; i <= N; ++i) {
    const Pose2 X_WA(0.3, Vec2(x0 + i * dx, y));
    const Contact2 lin = computeContact2(A, X_WA, B, X_WB, defWith(linearPotential(1.0)));
    const Contact2 quad = computeContact2(A, X_WA, B, X_WB, defWith(powerPotential(1.0, 2.0)));
    touched = touched || lin.active;
    const double f[3] = {lin.force_on_A.x(), quad.force_on_A.x(), lin.area * lin.normal.x()};
    for (int k = 0; k < 3; ++k) {
      if (i > 0) {
        const double w = 0.5 * (prev[k] + f[k]) * dx;  // trapezoid
        W[k] += w;
        Wpos[k] += std::max(w, 0.0);
      }
      prev[k] = f[k];
    }
  }
  ASSERT_TRUE(touched);
  EXPECT_EQ(prev[0], 0.0);  // ends out of contact
  for (int k = 0; k < 3; ++k) ASSERT_GT(Wpos[k], 0.0);
  EXPECT_LE(std::abs(W[0]), 1e-6 * Wpos[0]) << W[0] << " of " << Wpos[0];
  EXPECT_LE(std::abs(W[1]), 1e-6 * Wpos[1]) << W[1] << " of " << Wpos[1];
  EXPECT_GE(std::abs(W[2]), 0.1 * Wpos[2]) << W[2] << " of " << Wpos[2];
  RecordProperty("unbalanced_fraction_F_eq_A", std::to_string(std::abs(W[2]) / Wpos[2]));
}

// 3D: the work of force and torque around a closed path in (x, θ) vanishes, and along an
// open path it is minus the change of φ(V).
TEST(ClosedPathWork, ThreeDimensionalPathsWithRotation) {
  std::mt19937 rng(4);
  const ConvexPolyhedron A = randomHull(rng, 16, Vec3(0.5, 0.4, 1.0 / 3));
  const ConvexPolyhedron B = makeBox(Vec3(0.6, 0.5, 0.4));
  const Pose3 X_WB(rotationAbout(Vec3(1, -2, 1), 0.3), Vec3(0.2, 0.1, -0.1));
  const Pose3 X_AB0 = overlappingPose(rng, A, B, 0.02, 0.05);
  const Pose3 X_WA0 = X_WB * X_AB0.inverse();
  const Vec3 axis = Vec3(0.3, 1.0, -0.5).normalized();
  const double beta = 0.25, rad = 0.08;
  // q(s): a loop in position and a swing of the rotation about a world axis through o_A.
  auto pose = [&](double s) {
    const double c = std::cos(2 * M_PI * s), sn = std::sin(2 * M_PI * s);
    const Vec3 p = X_WA0.p + rad * Vec3(c - 1, sn, 0.5 * sn);
    return Pose3(rotationAbout(axis, beta * sn) * X_WA0.R, p);
  };
  auto rate = [&](double s, Vec3* v, Vec3* w) {
    const double c = std::cos(2 * M_PI * s), sn = std::sin(2 * M_PI * s);
    *v = rad * 2 * M_PI * Vec3(-sn, c, 0.5 * c);
    *w = axis * beta * 2 * M_PI * c;
  };
  for (const Potential& p : {linearPotential(1.0), hertzPotential(1.0), powerPotential(1.0, 2.0)}) {
    const ContactDef def = defWith(p);
    auto power = [&](double s) {
      const Contact3 c = computeContact3(A, pose(s), B, X_WB, def);
      Vec3 v, w;
      rate(s, &v, &w);
      return c.force_on_A.dot(v) + c.torque_on_A.dot(w);
    };
    // Composite Simpson over the loop, and over its first half.
    const int N = 4000;
    double W = 0, Wabs = 0, Whalf = 0;
    for (int i = 0; i < N; ++i) {
      const double s0 = double(i) / N, s1 = double(i + 1) / N;
      const double w = (power(s0) + 4 * power(0.5 * (s0 + s1)) + power(s1)) * (s1 - s0) / 6;
      W += w;
      Wabs += std::abs(w);
      if (i < N / 2) Whalf += w;
    }
    ASSERT_GT(Wabs, 0.0);
    EXPECT_LE(std::abs(W), 1e-6 * Wabs) << potentialModelName(p.model) << " W " << W << " of " << Wabs;
    const double phi0 = computeContact3(A, pose(0.0), B, X_WB, def).energy;
    const double phiHalf = computeContact3(A, pose(0.5), B, X_WB, def).energy;
    EXPECT_NEAR(Whalf, phi0 - phiHalf, 1e-6 * Wabs) << potentialModelName(p.model);
  }
}

}  // namespace
}  // namespace bullet_ext
