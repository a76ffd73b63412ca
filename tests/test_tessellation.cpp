// Tessellated smooth shapes (tessellation.h, bullet_smooth_shapes.h): volumes converging to
// the analytic ones at the documented rate, vertices and surface within the tolerance,
// closed convex polyhedra, the normal force against the analytic sphere-plane answer and the
// exact flat-face contact, energy across a refinement switch, Bullet's axis variants and
// margins against Bullet's own AABBs, and bad input named.
#include <BulletCollision/CollisionShapes/btCapsuleShape.h>
#include <BulletCollision/CollisionShapes/btConeShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btMultiSphereShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/bullet_smooth_shapes.h>
#include <bullet_ext/contact.h>
#include <bullet_ext/tessellation.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

using testing::randomRotation;
using testing::rotationAbout;

constexpr double kPi = 3.14159265358979323846;

// Non-trivial sizes: every shape with unequal, non-round dimensions.
std::vector<SmoothShape> allShapes() {
  return {sphereShape(1.0 / 3),
          ellipsoidShape(Vec3(0.4, 0.25, 1.0 / 3)),
          cylinderShape(0.3, 0.45),
          capsuleShape(0.2, 0.35),
          coneShape(0.3, 0.4),
          multiSphereShape({Vec3(-0.2, 0.05, 0), Vec3(0.25, 0, 0.1)}, {0.15, 0.22},
                           Vec3(1.0, 0.8, 1.2))};
}

// An independent distance from a point to the true surface (multi-sphere: not used).
// Ellipsoid: the implicit value | |D⁻¹x| - 1 | times the smallest radius, a lower bound of
// the distance (the test only needs "within ε").
double surfaceDistance(const SmoothShape& s, const Vec3& x) {
  const double R = s.radii.x(), h = s.halfHeight;
  const double rho = std::hypot(x.x(), x.y()), z = x.z();
  auto box2 = [](double a, double b) {  // signed distance from (a, b) offsets to a 2D box
    const double oa = std::max(a, 0.0), ob = std::max(b, 0.0);
    return std::hypot(oa, ob) + std::min(std::max(a, b), 0.0);
  };
  auto segment = [](const Vec2& p, const Vec2& a, const Vec2& b) {
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return (p - a - t * (b - a)).norm();
  };
  switch (s.kind) {
    case SmoothShapeKind::Sphere:
      return std::abs(x.norm() - R);
    case SmoothShapeKind::Ellipsoid:
      return std::abs(x.cwiseQuotient(s.radii).norm() - 1.0) * s.radii.minCoeff();
    case SmoothShapeKind::Cylinder:
      return std::abs(box2(rho - R, std::abs(z) - h));
    case SmoothShapeKind::Capsule: {
      const double zc = std::clamp(z, -h, h);
      return std::abs(std::hypot(rho, z - zc) - R);
    }
    case SmoothShapeKind::Cone: {
      const Vec2 p(rho, z);
      return std::min(segment(p, Vec2(0, h), Vec2(R, -h)), segment(p, Vec2(R, -h), Vec2(0, -h)));
    }
    case SmoothShapeKind::MultiSphere:
      break;
  }
  return 0.0;
}

// A point of the true surface with outward normal u (the support point).
Vec3 surfacePoint(const SmoothShape& s, const Vec3& u) {
  const double R = s.radii.x(), h = s.halfHeight;
  const double rho = std::hypot(u.x(), u.y());
  const Vec3 radial = rho > 0 ? Vec3(u.x() / rho, u.y() / rho, 0) : Vec3::Zero();
  switch (s.kind) {
    case SmoothShapeKind::Sphere:
      return R * u;
    case SmoothShapeKind::Ellipsoid: {
      const Vec3 D2u = s.radii.cwiseProduct(s.radii).cwiseProduct(u);
      return D2u / s.radii.cwiseProduct(u).norm();
    }
    case SmoothShapeKind::Cylinder:
      return R * radial + Vec3(0, 0, u.z() >= 0 ? h : -h);
    case SmoothShapeKind::Capsule:
      return R * u + Vec3(0, 0, u.z() >= 0 ? h : -h);
    case SmoothShapeKind::Cone:
      return h * u.z() >= -h * u.z() + R * rho ? Vec3(0, 0, h) : Vec3(R * radial + Vec3(0, 0, -h));
    case SmoothShapeKind::MultiSphere: {
      size_t best = 0;
      double bestValue = -1e300;
      const Vec3 S = s.scaling;
      for (size_t i = 0; i < s.centers.size(); ++i) {
        const double v =
            S.cwiseProduct(s.centers[i]).dot(u) + s.ballRadii[i] * S.cwiseProduct(u).norm();
        if (v > bestValue) bestValue = v, best = i;
      }
      // The ellipsoid S(c + r B) at normal u: S c + r S² u / |S u|.
      return S.cwiseProduct(s.centers[best]) +
             s.ballRadii[best] * S.cwiseProduct(S).cwiseProduct(u) / S.cwiseProduct(u).norm();
    }
  }
  return Vec3::Zero();
}

// Σ a_f n_f over the faces (zero for a closed surface) and its scale Σ a_f.
std::pair<Vec3, double> areaVectorSum(const ConvexPolyhedron& P) {
  Vec3 S = Vec3::Zero();
  double total = 0;
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    Vec3 a = Vec3::Zero();
    for (int i = 1; i + 1 < P.faceSize(f); ++i) {
      a += 0.5 * (P.vertices[idx[i]] - P.vertices[idx[0]])
                     .cross(P.vertices[idx[i + 1]] - P.vertices[idx[0]]);
    }
    S += a;
    total += a.norm();
    EXPECT_GT(a.dot(P.planes[f].n), 0) << "face " << f << " is not oriented outward";
  }
  return {S, total};
}

// ---------------------------------------------------------------------------------------
// Geometry

// Inscribed grids converge in volume as n⁻² (halving the facet quarters the error), and the
// volume-preserving placement has the analytic volume.
TEST(Tessellation, VolumesConvergeAtSecondOrder) {
  for (const SmoothShape& s : allShapes()) {
    if (s.kind == SmoothShapeKind::MultiSphere) continue;
    const double V = smoothShapeVolume(s);
    double previous = 0;
    for (int n : {12, 24}) {
      const Tessellation t = tessellateWithSegments(s, n, VertexPlacement::Inscribed);
      const double err = (V - t.polyhedron.volume) / V;
      EXPECT_GT(err, 0) << smoothShapeName(s.kind) << ": an inscribed polyhedron is smaller";
      if (previous > 0) {
        EXPECT_NEAR(previous / err, 4.0, 0.6) << smoothShapeName(s.kind) << " n = " << n;
      }
      previous = err;
      const Tessellation tv = tessellateWithSegments(s, n, VertexPlacement::VolumePreserving);
      EXPECT_NEAR(tv.polyhedron.volume / V, 1.0, 1e-10) << smoothShapeName(s.kind);
    }
  }
}

// Requested tolerances are met: every vertex within ε·size of the true surface, every face
// plane within ε·size of the support along its normal, every true surface point within
// ε·size outside the polyhedron; the polyhedron is closed (Σ a n = 0) and convex.
TEST(Tessellation, VerticesAndSurfaceWithinTheTolerance) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 1);
  for (const SmoothShape& s : allShapes()) {
    for (VertexPlacement pl : {VertexPlacement::Inscribed, VertexPlacement::VolumePreserving}) {
      for (double tol : {0.02, 0.006}) {
        TessellationDef def = defaultTessellationDef();
        def.tolerance = tol;
        def.placement = pl;
        const Tessellation t = tessellate(s, def);
        const ConvexPolyhedron& P = t.polyhedron;
        const double eps = tol * t.size * (1 + 1e-9);
        const std::string what =
            std::string(smoothShapeName(s.kind)) + " tol " + std::to_string(tol);
        EXPECT_LE(t.tolerance, tol) << what;
        EXPECT_GT(t.tolerance, tol / 8) << what << ": not the coarsest grid";
        if (s.kind != SmoothShapeKind::MultiSphere) {
          for (const Vec3& v : P.vertices) EXPECT_LE(surfaceDistance(s, v), eps) << what;
        }
        for (const Plane3& pl3 : P.planes)
          EXPECT_LE(smoothShapeSupport(s, pl3.n) - pl3.d, eps) << what;
        for (int i = 0; i < 400; ++i) {
          const Vec3 u = Vec3(g(rng), g(rng), g(rng)).normalized();
          const Vec3 x = surfacePoint(s, u);
          double outside = -1e300;
          for (const Plane3& pl3 : P.planes) outside = std::max(outside, pl3.signedDistance(x));
          EXPECT_LE(outside, eps) << what;
          // The polyhedron's support is within ε of the shape's in every direction.
          double hP = -1e300;
          for (const Vec3& v : P.vertices) hP = std::max(hP, u.dot(v));
          EXPECT_LE(std::abs(hP - smoothShapeSupport(s, u)), eps) << what;
        }
        const auto [S, total] = areaVectorSum(P);
        EXPECT_LT(S.norm(), 1e-13 * total) << what;
        for (const Plane3& pl3 : P.planes) {
          for (const Vec3& v : P.vertices) ASSERT_LE(pl3.signedDistance(v), 1e-12 * t.size) << what;
        }
      }
    }
  }
}

// The automatic tolerance follows the documented rule, and a tolerance beyond the capacity
// names the tolerance and the shape.
TEST(Tessellation, AutomaticToleranceAndCapacity) {
  TessellationDef def = defaultTessellationDef();
  EXPECT_EQ(def.tolerance, 0.0);
  EXPECT_DOUBLE_EQ(tessellationTolerance(def), kAutoTolerancePerDepth[1] * def.expectedDepth);
  const Tessellation t = tessellate(sphereShape(0.3), def);
  EXPECT_LE(t.tolerance, tessellationTolerance(def));
  EXPECT_LE(t.polyhedron.numFaces(), kMaxPolyhedronFaces);
  def.tolerance = 1e-6;
  try {
    tessellate(sphereShape(0.3), def);
    ADD_FAILURE() << "1e-6 fitted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("tolerance 1e-06"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sphere"), std::string::npos) << e.what();
  }
}

// Bad input names the field.
TEST(Tessellation, BadInputIsNamed) {
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message([] { tessellate(sphereShape(-1)); }).find("radius"), std::string::npos);
  EXPECT_NE(message([] { tessellate(sphereShape(NAN)); }).find("radius"), std::string::npos);
  EXPECT_NE(message([] { tessellate(cylinderShape(0.2, 0)); }).find("halfHeight"),
            std::string::npos);
  EXPECT_NE(message([] { tessellate(coneShape(0.2, INFINITY)); }).find("halfHeight"),
            std::string::npos);
  EXPECT_NE(message([] { tessellate(ellipsoidShape(Vec3(1, 0, 1))); }).find("radii.y"),
            std::string::npos);
  EXPECT_NE(message([] {
              tessellate(multiSphereShape({Vec3::Zero()}, {0.1, 0.2}));
            }).find("equal length"),
            std::string::npos);
  EXPECT_EQ(message([] { tessellate(capsuleShape(0.2, 0)); }), "accepted");
  TessellationDef def = defaultTessellationDef();
  def.tolerance = 0.6;
  EXPECT_NE(message([&] { tessellate(sphereShape(1), def); }).find("tolerance"), std::string::npos);
  def.tolerance = NAN;
  EXPECT_NE(message([&] { tessellate(sphereShape(1), def); }).find("tolerance"), std::string::npos);
  def = defaultTessellationDef();
  def.expectedDepth = 0;
  EXPECT_NE(message([&] { tessellate(sphereShape(1), def); }).find("expectedDepth"),
            std::string::npos);
  RefinementDef patch = defaultRefinementDef();
  patch.halfAngle = -1;
  EXPECT_NE(message([&] {
              tessellateRefined(sphereShape(1), defaultTessellationDef(), patch);
            }).find("halfAngle"),
            std::string::npos);
  patch = defaultRefinementDef();
  patch.direction = Vec3(NAN, 0, 0);
  EXPECT_NE(message([&] {
              tessellateRefined(sphereShape(1), defaultTessellationDef(), patch);
            }).find("direction"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Forces against analytic answers

// A tessellated sphere pressed δ into a plane: the linear potential's force converges to
// kn π a², a² = 2Rδ - δ², with the documented worst case 0.04 (h/a)² (checked with a factor
// 2.5 of slack over 24 orientations), and the cap volume π δ² (R - δ/3) converges too.
TEST(TessellationForce, SphereOnPlaneConvergesAtTheDocumentedRate) {
  const double R = 1.0 / 3, d = 0.2 * R, kn = 7.0;
  ContactDef def = defaultContactDef();
  def.potential = linearPotential(kn);
  const double a2 = 2 * R * d - d * d;
  const double exactF = kn * kPi * a2, exactV = kPi * d * d * (R - d / 3);
  std::mt19937 rng(5);
  double rmsPrev = 0;
  for (int n : {12, 24, 40}) {
    const Tessellation t =
        tessellateWithSegments(sphereShape(R), n, VertexPlacement::VolumePreserving);
    const double hOverA = 2 * kPi * R / n / std::sqrt(a2);
    double worst = 0, sumSq = 0, worstV = 0;
    for (int i = 0; i < 24; ++i) {
      const Pose3 X_WA(randomRotation(rng), Vec3(0.1, -0.2, R - d));
      Plane3 floor_A;
      floor_A.n = X_WA.R.transpose() * Vec3::UnitZ();
      floor_A.d = -Vec3::UnitZ().dot(X_WA.p);
      const Overlap3 o = computeOverlapHalfspace3(t.polyhedron, floor_A);
      const Contact3 c = contactFromOverlap(o, X_WA, Vec3::Zero(), def);
      const double err = c.force_on_A.norm() / exactF - 1;
      worst = std::max(worst, std::abs(err));
      sumSq += err * err;
      worstV = std::max(worstV, std::abs(o.volume / exactV - 1));
      EXPECT_GT(c.force_on_A.z(), 0);
    }
    EXPECT_LE(worst, 2.5 * 0.04 * hOverA * hOverA) << "n = " << n << " h/a = " << hOverA;
    EXPECT_LE(worstV, 4 * 0.04 * hOverA * hOverA + 1e-3) << "n = " << n;
    const double rms = std::sqrt(sumSq / 24);
    if (rmsPrev > 0) {
      EXPECT_LT(rms, rmsPrev / 2) << "n = " << n;
    }
    rmsPrev = rms;
  }
}

// A cylinder's flat face on a plane is an exact face contact: the volume-preserving n-gon has
// the disk's area, so force and volume are exact; the inscribed n-gon's force is short by
// exactly 1 - n sin(2π/n) / (2π).
TEST(TessellationForce, CylinderFlatFaceOnPlane) {
  const double R = 0.3, h = 0.45, d = 0.01, kn = 3.0;
  ContactDef def = defaultContactDef();
  def.potential = hertzPotential(kn);
  for (int n : {9, 24, 64}) {
    for (VertexPlacement pl : {VertexPlacement::Inscribed, VertexPlacement::VolumePreserving}) {
      const Tessellation t = tessellateWithSegments(cylinderShape(R, h), n, pl);
      const Pose3 X_WA(rotationAbout(Vec3::UnitZ(), 0.37 * n), Vec3(0.2, 0.1, h - d));
      Plane3 floor_A;
      floor_A.n = X_WA.R.transpose() * Vec3::UnitZ();
      floor_A.d = -Vec3::UnitZ().dot(X_WA.p);
      const Overlap3 o = computeOverlapHalfspace3(t.polyhedron, floor_A);
      const Contact3 c = contactFromOverlap(o, X_WA, Vec3::Zero(), def);
      const double area =
          pl == VertexPlacement::Inscribed ? 0.5 * n * R * R * std::sin(2 * kPi / n) : kPi * R * R;
      const double exact = kn * std::sqrt(area * d) * area;
      EXPECT_NEAR(o.volume, area * d, 1e-12 * area * d) << n;
      EXPECT_NEAR(c.force_on_A.norm(), exact, 1e-10 * exact) << n;
      EXPECT_NEAR(c.normal.z(), 1.0, 1e-12);
    }
  }
}

// ---------------------------------------------------------------------------------------
// Refinement and energy

// A refined patch: closed, convex, finer inside the patch than the coarse tolerance, within
// the capacity, the same volume for the volume-preserving placement; for every shape kind.
TEST(TessellationRefined, PatchIsFinerAndStillConvex) {
  for (const SmoothShape& s : allShapes()) {
    TessellationDef coarse = defaultTessellationDef();
    coarse.tolerance = 0.03;
    RefinementDef patch = defaultRefinementDef();
    patch.direction = Vec3(0.6, -0.3, -0.5);
    patch.halfAngle = 0.35;
    patch.tolerance = 0.002;
    const Tessellation c = tessellate(s, coarse);
    const Tessellation t = tessellateRefined(s, coarse, patch);
    const std::string what = smoothShapeName(s.kind);
    EXPECT_GT(t.polyhedron.numFaces(), c.polyhedron.numFaces()) << what;
    EXPECT_LE(t.patchTolerance, 0.35 * c.tolerance) << what;
    EXPECT_LE(t.tolerance, 1.5 * coarse.tolerance) << what;
    const auto [S, total] = areaVectorSum(t.polyhedron);
    EXPECT_LT(S.norm(), 1e-13 * total) << what;
    if (s.kind == SmoothShapeKind::Sphere || s.kind == SmoothShapeKind::Ellipsoid ||
        s.kind == SmoothShapeKind::Cylinder) {
      EXPECT_NEAR(t.polyhedron.volume / smoothShapeVolume(s), 1.0, 1e-10) << what;
    }
  }
}

// Two spheres approach along x, collide and rebound (power potential m = 2, symplectic
// Euler with the force at the step's positions). Coarse polyhedra are replaced by polyhedra
// refined about the line of centres. Switching while the true gap exceeds ε_A + ε_B (both
// polyhedra apart, φ = 0 before and after) keeps the energy of the coarse-only run; switching
// in contact, at the step of deepest overlap, changes φ there and the energy after the rebound.
struct RunResult {
  double energyError = 0;  // |E_end - E_0| / E_0
  double jump = 0;         // |Δφ| at the switch / E_0
};

RunResult approachRebound(int switchMode) {  // 0 none, 1 at a gap, 2 at deepest overlap
  const double R = 1.0 / 3, m = 0.7, v0 = 0.5;
  ContactDef def = defaultContactDef();
  // kn so that the peak overlap is ~2 % of R: E0 ~ kn V² / 2 with V ~ π δ² R.
  const double E0 = 2 * 0.5 * m * v0 * v0;
  const double Vpeak = kPi * std::pow(0.02 * R, 2) * R;
  def.potential = powerPotential(2 * E0 / (Vpeak * Vpeak), 2.0);
  TessellationDef coarseDef = defaultTessellationDef();
  coarseDef.tolerance = 0.02;
  coarseDef.expectedDepth = 0.02;
  const Tessellation coarse = tessellate(sphereShape(R), coarseDef);
  // Non-trivial body rotations; each patch about the line of centres in its body frame.
  const Mat3 RA = rotationAbout(Vec3(0.3, 1, 0.2), 0.4),
             RB = rotationAbout(Vec3(-0.5, 0.2, 1), 1.1);
  RefinementDef patch = defaultRefinementDef();
  patch.halfAngle = 0.6;
  patch.tolerance = 0.002;
  patch.direction = RA.transpose() * Vec3::UnitX();
  const Tessellation fineA = tessellateRefined(sphereShape(R), coarseDef, patch);
  patch.direction = RB.transpose() * -Vec3::UnitX();
  const Tessellation fineB = tessellateRefined(sphereShape(R), coarseDef, patch);
  const double gapSwitch = 2 * (coarse.tolerance + std::max(fineA.tolerance, fineB.tolerance)) * R;
  double xA = -R - 0.05, xB = R + 0.05, vA = v0, vB = -v0;
  const ConvexPolyhedron* A = &coarse.polyhedron;
  const ConvexPolyhedron* B = &coarse.polyhedron;
  bool refined = false;
  const double dt = 2e-5;
  double deepest = 0, deepestX = 0;
  RunResult out;
  auto contact = [&](const ConvexPolyhedron* PA, const ConvexPolyhedron* PB) {
    return computeContact3(*PA, Pose3(RA, Vec3(xA, 0, 0)), *PB, Pose3(RB, Vec3(xB, 0, 0)), def);
  };
  // The deepest overlap of the coarse run, for the in-contact switch.
  if (switchMode == 2) {
    double a = xA, b = xB, va = vA, vb = vB;
    for (int step = 0; step < 40000 && !(b - a > 2 * R + 0.06 && vb > va); ++step) {
      const Contact3 c = computeContact3(coarse.polyhedron, Pose3(RA, Vec3(a, 0, 0)),
                                         coarse.polyhedron, Pose3(RB, Vec3(b, 0, 0)), def);
      if (c.volume > deepest) deepest = c.volume, deepestX = b - a;
      va += dt * c.force_on_A.x() / m;
      vb += dt * c.force_on_B.x() / m;
      a += dt * va;
      b += dt * vb;
    }
  }
  double energyEnd = 0;
  for (int step = 0; step < 40000; ++step) {
    const double gap = xB - xA - 2 * R;
    if (switchMode == 1) {
      // Refine when within the switch gap, back to coarse after separating beyond it.
      if (!refined && gap < gapSwitch && gap > 0) {
        EXPECT_FALSE(contact(A, B).active);
        A = &fineA.polyhedron, B = &fineB.polyhedron, refined = true;
        EXPECT_FALSE(contact(A, B).active);
      } else if (refined && gap > gapSwitch && vB > vA) {
        A = &coarse.polyhedron, B = &coarse.polyhedron, refined = false;
      }
    }
    if (switchMode == 2 && !refined && xB - xA <= deepestX) {
      const double before = contact(A, B).energy;
      A = &fineA.polyhedron, B = &fineB.polyhedron, refined = true;
      out.jump = std::abs(contact(A, B).energy - before) / E0;
    }
    const Contact3 c = contact(A, B);
    vA += dt * c.force_on_A.x() / m;
    vB += dt * c.force_on_B.x() / m;
    xA += dt * vA;
    xB += dt * vB;
    if (gap > 0.06 && vB > vA) {
      energyEnd = 0.5 * m * (vA * vA + vB * vB);
      break;
    }
  }
  out.energyError = std::abs(energyEnd - E0) / E0;
  return out;
}

TEST(TessellationRefined, SwitchAtAGapConservesEnergyInContactDoesNot) {
  const RunResult none = approachRebound(0), gap = approachRebound(1),
                  inContact = approachRebound(2);
  std::printf(
      "energy error after rebound: coarse only %.3e, switch at a gap %.3e, switch in contact %.3e "
      "(jump of phi %.3e of E0)\n",
      none.energyError, gap.energyError, inContact.energyError, inContact.jump);
  EXPECT_LT(none.energyError, 1e-3);
  EXPECT_LT(gap.energyError, 1e-3);
  EXPECT_GT(inContact.jump, 1e-2);
  EXPECT_GT(inContact.energyError, 10 * std::max(gap.energyError, 1e-4));
}

// ---------------------------------------------------------------------------------------
// Bullet adapter

// Bullet's AABB of a shape at the identity (with margins as Bullet collides it).
std::pair<Vec3, Vec3> bulletAabb(const btCollisionShape& s) {
  btVector3 lo, hi;
  btTransform I;
  I.setIdentity();
  s.getAabb(I, lo, hi);
  return {toEigen(lo), toEigen(hi)};
}

// The polyhedron's box agrees with Bullet's AABB to the tolerance, along the right axes.
void expectSameBox(const btCollisionShape& s, const TessellationDef& def, double margin = 0.0) {
  const Tessellation t = makeSmoothPolyhedron(s, def);
  const auto [lo, hi] = bulletAabb(s);
  const Vec3 pLo = t.polyhedron.boundingCenter - t.polyhedron.boxHalfExtents;
  const Vec3 pHi = t.polyhedron.boundingCenter + t.polyhedron.boxHalfExtents;
  const double eps = t.tolerance * t.size + 1e-12;
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(pLo[a], lo[a] + margin, eps) << s.getName() << " axis " << a;
    EXPECT_NEAR(pHi[a], hi[a] - margin, eps) << s.getName() << " axis " << a;
  }
}

TEST(BulletSmoothShapes, AxisVariantsAndSizesMatchBullet) {
  TessellationDef def = defaultTessellationDef();
  def.tolerance = 0.004;
  const btVector3 he(0.3, 0.45, 0.3);  // Y up: radius 0.3, half height 0.45
  btCylinderShape cy(he);
  btCylinderShapeX cx(btVector3(0.45, 0.3, 0.3));
  btCylinderShapeZ cz(btVector3(0.3, 0.3, 0.45));
  cy.setMargin(0.02);  // the solid is the full half extents, margin included
  for (const btCylinderShape* c :
       {static_cast<btCylinderShape*>(&cy), static_cast<btCylinderShape*>(&cx),
        static_cast<btCylinderShape*>(&cz)}) {
    expectSameBox(*c, def);
    const Tessellation t = makeSmoothPolyhedron(*c, def);
    EXPECT_NEAR(t.polyhedron.volume, 2 * kPi * 0.09 * 0.45, 1e-10) << c->getName();
    EXPECT_NEAR(t.polyhedron.boxHalfExtents[c->getUpAxis()], 0.45, 1e-12)
        << c->getName();  // flat caps
  }
  btCapsuleShape py(0.2, 0.7);
  btCapsuleShapeX px(0.2, 0.7);
  btCapsuleShapeZ pz(0.2, 0.7);
  for (const btCapsuleShape* p :
       {static_cast<btCapsuleShape*>(&py), static_cast<btCapsuleShape*>(&px),
        static_cast<btCapsuleShape*>(&pz)}) {
    expectSameBox(*p, def);
    const Tessellation t = makeSmoothPolyhedron(*p, def);
    EXPECT_NEAR(t.polyhedron.boxHalfExtents[p->getUpAxis()], 0.55, t.tolerance * t.size)
        << p->getName();
    EXPECT_NEAR(t.polyhedron.volume, kPi * 0.04 * 0.7 + 4.0 / 3 * kPi * 0.008, 1e-10)
        << p->getName();
  }
  btConeShape ky(0.3, 0.8);
  btConeShapeX kx(0.3, 0.8);
  btConeShapeZ kz(0.3, 0.8);
  for (btConeShape* k : {&ky, static_cast<btConeShape*>(&kx), static_cast<btConeShape*>(&kz)}) {
    // Bullet's AABB of a cone is the geometric cone's box grown by twice its margin
    // (measured); the solid is the geometric cone.
    const double margin = k->getMargin();
    EXPECT_GT(margin, 0);
    expectSameBox(*k, def, 2 * margin);
    const Tessellation t = makeSmoothPolyhedron(*k, def);
    const int up = k->getConeUpIndex();
    // Apex at +height/2 along the up axis.
    double top = -1e300;
    for (const Vec3& v : t.polyhedron.vertices) top = std::max(top, v[up]);
    EXPECT_NEAR(top, 0.4, 1e-12) << k->getName();
    EXPECT_NEAR(t.polyhedron.volume, kPi * 0.09 * 0.8 / 3, 1e-10) << k->getName();
  }
}

// The bound the world's compound algorithm pads Bullet's AABBs by (world.cpp, aabbReach):
// under any pose, every vertex of a shape's polyhedron lies within its AABB, as getAabb
// reports it, grown by the polyhedron's achieved tolerance (for a refined patch the larger of
// its patch and outside tolerances). The reference is Bullet's getAabb at the same pose.
// Regression: the cylinder's vertices do reach beyond the AABB, by which Bullet's compound
// algorithm used to drop a child pair that still overlapped.
TEST(BulletSmoothShapes, PolyhedraReachBeyondTheAabbByAtMostTheTolerance) {
  btCylinderShape cylinder(btVector3(0.3, 0.45, 0.3));
  btCapsuleShapeX capsule(0.2, 0.7);
  btConeShapeZ cone(0.3, 0.8);
  const btVector3 c(0.1, -0.05, 0.2);
  const btScalar r = 0.25;
  btMultiSphereShape ellipsoid(&c, &r, 1);
  ellipsoid.setLocalScaling(btVector3(1.2, 0.8, 1.5));
  const btVector3 cs[2] = {btVector3(-0.2, 0, 0.05), btVector3(0.25, 0.1, 0)};
  const btScalar rs[2] = {0.15, 0.22};
  btMultiSphereShape twoBalls(cs, rs, 2);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  double cylinderPoke = 0;
  for (const btCollisionShape* s : std::initializer_list<const btCollisionShape*>{
           &cylinder, &capsule, &cone, &ellipsoid, &twoBalls}) {
    int patches = 0;
    for (const double tolerance : {0.0, 0.01, 0.03}) {
      TessellationDef def = defaultTessellationDef();
      def.tolerance = tolerance;
      const Tessellation coarse = makeSmoothPolyhedron(*s, def);
      std::vector<std::pair<Tessellation, double>> polyhedra{
          {coarse, coarse.tolerance * coarse.size}};
      // Patches as the world makes them (world.cpp, patchShapes): the patch tolerance of the
      // default patchDepth, the automatic half angle's order or wider ones a user may set, on the
      // coarse grid or on a grid of their own. The bound is each patch's own achieved
      // tolerance, which the world records when it makes one; it can exceed the coarse one.
      for (const double halfAngle : {0.3, 0.8, 1.15}) {
        for (const bool ownGrid : {false, true}) {
          if (ownGrid && halfAngle > 0.3) continue;  // searching the grid is slow
          RefinementDef patch = defaultRefinementDef();
          patch.direction = Vec3(u(rng), u(rng), u(rng)).normalized();
          patch.tolerance = tessellationTolerance(0.0, 0.01, VertexPlacement::VolumePreserving);
          patch.halfAngle = halfAngle;
          if (!ownGrid) patch.coarseSegments = coarse.segments;
          try {
            Tessellation t = makeRefinedSmoothPolyhedron(*s, def, patch);
            const double allowed = std::max(t.tolerance, t.patchTolerance) * t.size;
            polyhedra.emplace_back(std::move(t), allowed);
            ++patches;
          } catch (const InvalidInput&) {
            // Beyond the capacity: the world then asks for a coarser patch.
          }
        }
      }
      // Random poses, and poses near the axes, where the AABB is tight.
      for (int pose = 0; pose < 40; ++pose) {
        const Mat3 R = pose % 2 ? randomRotation(rng)
                                : Mat3(rotationAbout(Vec3::UnitX(), kPi / 2 * (pose / 2 % 4)) *
                                       rotationAbout(Vec3::UnitY(), kPi / 2 * (pose / 8 % 4)) *
                                       rotationAbout(Vec3(u(rng), u(rng), u(rng)).normalized(),
                                                     1e-3 * u(rng)));
        btTransform X;
        X.setBasis(btMatrix3x3(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                               R(2, 1), R(2, 2)));
        X.setOrigin(btVector3(u(rng), u(rng), u(rng)));
        btVector3 lo, hi;
        s->getAabb(X, lo, hi);
        for (const auto& [t, allowed] : polyhedra) {
          double poke = 0;
          for (const Vec3& v : t.polyhedron.vertices) {
            const btVector3 w = X * btVector3(v.x(), v.y(), v.z());
            for (int a = 0; a < 3; ++a) poke = std::max({poke, w[a] - hi[a], lo[a] - w[a]});
          }
          EXPECT_LE(poke, allowed + 1e-12) << s->getName() << " tolerance " << tolerance;
          if (s == &cylinder) cylinderPoke = std::max(cylinderPoke, poke);
        }
      }
    }
    EXPECT_GE(patches, 4) << s->getName();
  }
  EXPECT_GT(cylinderPoke, 1e-5);
}

// Multi-spheres: one ball with a non-uniform scaling is the ellipsoid S(c + r B); two balls
// are their hull, and the box matches Bullet's. A non-uniformly scaled btSphereShape is the
// sphere of radius r · scaling.x, as Bullet collides it.
TEST(BulletSmoothShapes, MultiSphereEllipsoidAndScaledSphere) {
  TessellationDef def = defaultTessellationDef();
  def.tolerance = 0.004;
  const btVector3 c(0.1, -0.05, 0.2);
  const btScalar r = 0.25;
  btMultiSphereShape one(&c, &r, 1);
  one.setLocalScaling(btVector3(1.2, 0.8, 1.5));
  const Tessellation e = makeSmoothPolyhedron(one, def);
  EXPECT_NEAR(e.polyhedron.volume, 4.0 / 3 * kPi * r * r * r * 1.2 * 0.8 * 1.5, 1e-10);
  EXPECT_NEAR(e.polyhedron.centroid.x(), 0.12, 1e-10);
  EXPECT_NEAR(e.polyhedron.centroid.z(), 0.3, 1e-10);
  // Bullet's AABB of a multi-sphere is the geometric box grown by its margin (measured).
  expectSameBox(one, def, one.getMargin());

  const btVector3 cs[2] = {btVector3(-0.2, 0, 0.05), btVector3(0.25, 0.1, 0)};
  const btScalar rs[2] = {0.15, 0.22};
  btMultiSphereShape two(cs, rs, 2);
  two.setLocalScaling(btVector3(1.0, 0.9, 1.1));
  expectSameBox(two, def, two.getMargin());

  btSphereShape s(0.3);
  s.setLocalScaling(btVector3(1.5, 0.5, 2.0));
  EXPECT_NEAR(s.getRadius(), 0.45, 1e-15);
  const Tessellation ts = makeSmoothPolyhedron(s, def);
  EXPECT_NEAR(ts.polyhedron.volume, 4.0 / 3 * kPi * std::pow(0.45, 3), 1e-10);
  expectSameBox(s, def);
}

// A dense btConvexHullShape beyond the capacity is simplified to the tolerance: every input
// point within ε·size outside the simplified hull, which fits the capacity; a hull that fits
// is kept exactly.
TEST(BulletSmoothShapes, LargeHullIsSimplifiedToTheTolerance) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  btConvexHullShape big;
  std::vector<Vec3> pts;
  for (int i = 0; i < 600; ++i) {
    const Vec3 u = Vec3(g(rng), g(rng), g(rng)).normalized();
    pts.push_back(Vec3(0.4, 0.3, 0.25).cwiseProduct(u));
    big.addPoint(toBullet(pts.back()), false);
  }
  big.recalcLocalAabb();
  EXPECT_THROW(makePolyhedron(big), InvalidInput);
  const SimplifiedHull s = simplifiedHull(big, 0.01);
  EXPECT_TRUE(s.simplified);
  EXPECT_LE(s.polyhedron.numFaces(), kMaxPolyhedronFaces);
  EXPECT_LE(s.tolerance, 0.01);
  for (const Vec3& p : pts) {
    double out = -1e300;
    for (const Plane3& pl : s.polyhedron.planes) out = std::max(out, pl.signedDistance(p));
    EXPECT_LE(out, 0.01 * 0.4 * (1 + 1e-9));
  }
  btConvexHullShape small;
  for (int i = 0; i < 40; ++i) small.addPoint(toBullet(pts[i]), false);
  const SimplifiedHull exact = simplifiedHull(small, 0.01);
  EXPECT_FALSE(exact.simplified);
  EXPECT_NEAR(exact.polyhedron.volume, makePolyhedron(small).volume, 1e-15);
  EXPECT_THROW(simplifiedHull(big, 0.0), InvalidInput);
  EXPECT_THROW(simplifiedHull(big, 1e-9), InvalidInput);
}


// RefinementDef::coarseSegments: given as the coarse tessellation's own segments (what the
// world passes) the patch is the one the search finds, vertex for vertex, for every shape
// whose coarse grid is not chosen for inscribed patches; a negative count is refused.
TEST(TessellationRefined, GivenCoarseSegmentsGiveTheSearchedPatch) {
  TessellationDef coarse = defaultTessellationDef();
  coarse.tolerance = 0.02;
  RefinementDef patch = defaultRefinementDef();
  patch.direction = Vec3(0.3, -1.0, 0.2);
  patch.halfAngle = 0.4;
  patch.tolerance = 2e-3;
  for (const SmoothShape& s : {cylinderShape(0.1, 0.15), coneShape(0.08, 0.1), sphereShape(1.0 / 3),
                               ellipsoidShape(Vec3(0.1, 0.07, 0.05))}) {
    SCOPED_TRACE(smoothShapeName(s.kind));
    const Tessellation searched = tessellateRefined(s, coarse, patch);
    RefinementDef given = patch;
    given.coarseSegments = tessellate(s, coarse).segments;
    const Tessellation hinted = tessellateRefined(s, coarse, given);
    ASSERT_EQ(hinted.polyhedron.vertices.size(), searched.polyhedron.vertices.size());
    ASSERT_EQ(hinted.polyhedron.numFaces(), searched.polyhedron.numFaces());
    for (std::size_t i = 0; i < searched.polyhedron.vertices.size(); ++i)
      EXPECT_EQ(hinted.polyhedron.vertices[i], searched.polyhedron.vertices[i]) << i;
  }
  RefinementDef bad = patch;
  bad.coarseSegments = -1;
  try {
    tessellateRefined(cylinderShape(0.1, 0.15), coarse, bad);
    ADD_FAILURE() << "a negative coarseSegments was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("coarseSegments"), std::string::npos) << e.what();
  }
}

// A resolution far beyond the capacity is refused before anything is allocated. Regression:
// the vertex and face counts overflowed int, passed the check, and the grid was allocated
// (std::bad_alloc, or tens of gigabytes).
TEST(Tessellation, HugeResolutionsAreRefusedByTheCapacityCheck) {
  for (const int n : {70000, 1 << 20}) {
    try {
      tessellateWithSegments(sphereShape(1.0), n);
      ADD_FAILURE() << n << " accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("capacity"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace bullet_ext
