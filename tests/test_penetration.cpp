// The libccd penetration kernel (penetration.h) and the world's MPR detector.
//
// Kernel: analytic box-box depths and face normals at non-trivial sizes and poses, swap
// symmetry, invariance under rigid motions (also 1e3 from the origin), separated and
// touching bodies, the aligned-cube case where libccd's GJK meets a degenerate simplex, a
// small cube deep in a corner (where MPR and EPA differ), identical bodies, and on random
// hulls the separation property decided by the overlap-volume kernel (computeOverlap3):
// moving B by the reported translation separates the bodies, and for EPA no shorter
// translation along sampled directions does.
// World: a box resting on a static box at depth m g / kn, and an elastic drop on a plane that
// keeps the ledger's energy.
#include <bullet_ext/overlap3d.h>
#include <bullet_ext/penetration.h>
#include <bullet_ext/world.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "testing/bullet_world.h"
#include "testing/counting_new.h"
#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

using testing::BulletWorld;
using testing::pose;
using testing::rotationAbout;

constexpr PenetrationSolver kSolvers[] = {PenetrationSolver::Mpr, PenetrationSolver::Epa};

const char* name(PenetrationSolver s) { return s == PenetrationSolver::Mpr ? "MPR" : "EPA"; }

PenetrationDef defFor(PenetrationSolver s) {
  PenetrationDef def = defaultPenetrationDef();
  def.solver = s;
  return def;
}

double angleBetween(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

// ---------------------------------------------------------------------------------------
// Box-box: B lies on A's top face, turned about A's z axis, so that the smallest separating
// translation is along A's z with depth hA.z + hB.z - (B's height above A): every other SAT
// axis (x, y of either box, and their cross products, all in A's xy plane) overlaps by more.
// The centre line crosses that face of the Minkowski difference, so MPR is exact too.

struct BoxScene {
  Vec3 hA{1.0 / 3.0, 0.25, 0.2};
  Vec3 hB{0.4, 1.0 / 3.0, 0.3};
  double depth = 0.0311;
  Pose3 X_AB() const {
    return Pose3(rotationAbout(Vec3::UnitZ(), 0.37), Vec3(0.05, -0.03, hA.z() + hB.z() - depth));
  }
};

TEST(PenetrationBoxes, AnalyticDepthAndFaceNormalBothOrdersAndRigidMotions) {
  const BoxScene s;
  const ConvexPolyhedron A = makeBox(s.hA, "A"), B = makeBox(s.hB, "B");
  const Pose3 X_WA(rotationAbout(Vec3(1, -2, 0.5), 0.8), Vec3(0.3, -0.7, 1.1));
  const Pose3 X_WB = X_WA * s.X_AB();
  // Rigid motions of both bodies: near and 1e3 from the origin.
  const Pose3 motions[] = {Pose3(), Pose3(rotationAbout(Vec3(0.2, 1, -0.4), 2.1), Vec3(-0.4, 0.9, 0.2)),
                           Pose3(rotationAbout(Vec3(-1, 0.3, 0.7), -1.3), Vec3(1e3, -1e3, 1e3))};
  for (PenetrationSolver solver : kSolvers) {
    SCOPED_TRACE(name(solver));
    const PenetrationDef def = defFor(solver);
    Penetration3 first;
    for (const Pose3& G : motions) {
      const Pose3 GA = G * X_WA, GB = G * X_WB;
      const Pose3 X_AB = relativePose(GA, GB);
      const Penetration3 ab = computePenetration3(A, B, X_AB, def);
      const Penetration3 ba = computePenetration3(B, A, relativePose(GB, GA), def);
      ASSERT_TRUE(ab.intersecting && ba.intersecting);
      // Depth: analytic (to the tolerance scale 1e-9 (|A| + |B|) and the poses' round-off).
      EXPECT_NEAR(ab.depth, s.depth, 1e-9);
      EXPECT_NEAR(ba.depth, s.depth, 1e-9);
      // Normal: B is above A, so A is pushed down its own z; in B's frame the opposite.
      EXPECT_LT(angleBetween(ab.normal_A, -Vec3::UnitZ()), 1e-8);
      EXPECT_LT(angleBetween(ba.normal_A, -(X_AB.R.transpose() * ab.normal_A)), 1e-8);
      EXPECT_NEAR(ab.normal_A.norm(), 1.0, 1e-14);
      // The point lies in the overlap slab of A's top face.
      EXPECT_GE(ab.p_AC_A.z(), s.hA.z() - s.depth - 1e-9);
      EXPECT_LE(ab.p_AC_A.z(), s.hA.z() + 1e-9);
      EXPECT_LE(std::abs(ab.p_AC_A.x()), s.hA.x() + 1e-9);
      EXPECT_LE(std::abs(ab.p_AC_A.y()), s.hA.y() + 1e-9);
      // Invariance: the answers in A's frame do not depend on where the pair is. MPR's point
      // too (its portal starts from the centres); EPA's point on the contact face depends on
      // its polytope's history, which round-off changes (measured: 0.03 apart), so only the
      // slab above is required of it.
      if (&G == &motions[0]) {
        first = ab;
      } else {
        EXPECT_NEAR(ab.depth, first.depth, 1e-11);
        EXPECT_LT((ab.normal_A - first.normal_A).norm(), 1e-10);
        if (solver == PenetrationSolver::Mpr) {
          EXPECT_LT((ab.p_AC_A - first.p_AC_A).norm(), 1e-9);
        }
      }
    }
  }
}

// Separated (a gap of 1e-3 along the face normal, and past an edge) and touching (face on
// face, exactly): not intersecting, every output zero.
TEST(PenetrationBoxes, SeparatedAndTouchingDoNotIntersect) {
  const BoxScene s;
  const ConvexPolyhedron A = makeBox(s.hA), B = makeBox(s.hB);
  const Pose3 X_WA(rotationAbout(Vec3(0.3, 0.4, -1), 0.6), Vec3(2.0, 0.5, -0.25));
  const Mat3 R = rotationAbout(Vec3::UnitZ(), 0.37);
  const Pose3 cases[] = {
      Pose3(R, Vec3(0.05, -0.03, s.hA.z() + s.hB.z() + 1e-3)),                  // gap above
      Pose3(Mat3::Identity(), Vec3(s.hA.x() + s.hB.x() + 1e-3, 0.9, 0.1)),      // gap beside
      Pose3(Mat3::Identity(), Vec3(0.05, -0.03, s.hA.z() + s.hB.z())),          // face on face
      Pose3(Mat3::Identity(), Vec3(s.hA.x() + s.hB.x(), s.hA.y() + s.hB.y(), 0)),  // edge on edge
  };
  for (PenetrationSolver solver : kSolvers) {
    for (const Pose3& X_AB : cases) {
      for (bool worldPosed : {false, true}) {
        SCOPED_TRACE(std::string(name(solver)) + (worldPosed ? " world-posed" : ""));
        const Pose3 X = worldPosed ? relativePose(X_WA, X_WA * X_AB) : X_AB;
        for (const Penetration3& p : {computePenetration3(A, B, X, defFor(solver)),
                                      computePenetration3(B, A, X.inverse(), defFor(solver))}) {
          EXPECT_FALSE(p.intersecting);
          EXPECT_EQ(p.depth, 0.0);
          EXPECT_EQ(p.normal_A, Vec3::Zero());
          EXPECT_EQ(p.p_AC_A, Vec3::Zero());
        }
      }
    }
  }
}

// Two cubes of unit half extents, one 1.9 above the other: a face overlap of 0.1 with the
// centre line through both face centres. libccd's GJK started along x meets the origin on a
// face of its simplex here and reports a touching contact with a NaN direction (edge case 4).
TEST(PenetrationBoxes, AlignedUnitCubesOverlappingByATenth) {
  const ConvexPolyhedron C = makeBox(Vec3(1, 1, 1));
  const Pose3 X_AB(Mat3::Identity(), Vec3(0, 0, 1.9));
  for (PenetrationSolver solver : kSolvers) {
    SCOPED_TRACE(name(solver));
    const Penetration3 ab = computePenetration3(C, C, X_AB, defFor(solver));
    const Penetration3 ba = computePenetration3(C, C, X_AB.inverse(), defFor(solver));
    for (const Penetration3* p : {&ab, &ba}) {
      ASSERT_TRUE(p->intersecting);
      EXPECT_TRUE(std::isfinite(p->depth) && p->normal_A.allFinite() && p->p_AC_A.allFinite());
      EXPECT_NEAR(p->depth, 0.1, 1e-12);
    }
    EXPECT_LT(angleBetween(ab.normal_A, -Vec3::UnitZ()), 1e-12);
    EXPECT_LT(angleBetween(ba.normal_A, Vec3::UnitZ()), 1e-12);
  }
}

// A cube of half size 0.05 centred at (0.4, 0.4, 0.4) in a unit cube (half 0.5) at the
// origin: wholly inside, 0.15 from each of the three faces at the corner. EPA finds the
// smallest translation, 0.15 along one of those face normals (a tie: any of the three).
// MPR measures along the centre line, the diagonal: it reports 0.15 √3 = 0.2598 along
// (1, 1, 1)/√3 (measured, asserted here as what libccd's MPR gives: edge case 5).
TEST(PenetrationBoxes, SmallCubeDeepInACorner) {
  const ConvexPolyhedron big = makeBox(Vec3::Constant(0.5)), small = makeBox(Vec3::Constant(0.05));
  const Pose3 X_AB(Mat3::Identity(), Vec3(0.4, 0.4, 0.4));
  for (PenetrationSolver solver : kSolvers) {
    SCOPED_TRACE(name(solver));
    // The small cube leaves through the corner: pushing the big one out moves it towards -x
    // (or -y, -z); in the small one's frame the opposite.
    const Penetration3 bs = computePenetration3(big, small, X_AB, defFor(solver));
    const Penetration3 sb = computePenetration3(small, big, X_AB.inverse(), defFor(solver));
    ASSERT_TRUE(bs.intersecting && sb.intersecting);
    if (solver == PenetrationSolver::Epa) {
      for (const Penetration3* p : {&bs, &sb}) {
        EXPECT_NEAR(p->depth, 0.15, 1e-9);
        EXPECT_NEAR(p->normal_A.cwiseAbs().maxCoeff(), 1.0, 1e-12);  // a coordinate axis
      }
      EXPECT_NEAR(bs.normal_A.minCoeff(), -1.0, 1e-12);
      EXPECT_NEAR(sb.normal_A.maxCoeff(), 1.0, 1e-12);
    } else {
      const Vec3 diagonal = Vec3::Ones().normalized();
      for (const Penetration3* p : {&bs, &sb}) EXPECT_NEAR(p->depth, 0.15 * std::sqrt(3.0), 1e-9);
      EXPECT_LT(angleBetween(bs.normal_A, -diagonal), 1e-9);
      EXPECT_LT(angleBetween(sb.normal_A, diagonal), 1e-9);
    }
  }
}

// Identical bodies at identical poses (edge case 2): intersecting, a finite positive depth
// no larger than the Minkowski difference's extent, and a unit normal.
TEST(PenetrationBoxes, IdenticalBodiesAtIdenticalPoses) {
  std::mt19937 rng(7);
  const ConvexPolyhedron bodies[] = {makeBox(Vec3(1.0 / 3.0, 0.25, 0.2)), testing::randomHull(rng, 20)};
  for (PenetrationSolver solver : kSolvers) {
    for (const ConvexPolyhedron& P : bodies) {
      SCOPED_TRACE(name(solver));
      const Penetration3 p = computePenetration3(P, P, Pose3(), defFor(solver));
      ASSERT_TRUE(p.intersecting);
      EXPECT_TRUE(std::isfinite(p.depth) && p.depth > 0 && p.depth <= 2 * P.size);
      EXPECT_NEAR(p.normal_A.norm(), 1.0, 1e-12);
      EXPECT_TRUE(p.p_AC_A.allFinite());
    }
  }
}

// Random hull pairs (20 points each) at overlapping poses. The reference is the overlap
// kernel: moving B by the reported translation, depth (1 + 1e-6) along -normal_A, leaves the
// bodies apart (both solvers: each reports the distance to a face of the Minkowski
// difference along that face's normal); moving it by 0.999 depth does not. For EPA the
// depth is the smallest separating translation: no direction of 64 sampled ones separates
// them at 0.99 depth. MPR's depth is at least EPA's (edge case 5).
TEST(PenetrationHulls, TheTranslationSeparatesAndEpaIsMinimal) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(-1, 1);
  int pairs = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const ConvexPolyhedron A = testing::randomHull(rng, 20, Vec3(1.0 / 3.0, 0.3, 0.25));
    const ConvexPolyhedron B = testing::randomHull(rng, 20, Vec3(0.3, 0.25, 0.4));
    const Pose3 X_AB = testing::overlappingPose(rng, A, B, 0.01, 0.2);
    auto overlaps = [&](const Vec3& shift) {
      return computeOverlap3(A, B, Pose3(X_AB.R, X_AB.p + shift)).overlapping;
    };
    const Penetration3 mpr = computePenetration3(A, B, X_AB, defFor(PenetrationSolver::Mpr));
    const Penetration3 epa = computePenetration3(A, B, X_AB, defFor(PenetrationSolver::Epa));
    ASSERT_TRUE(mpr.intersecting && epa.intersecting) << "trial " << trial;
    for (const Penetration3* p : {&mpr, &epa}) {
      EXPECT_FALSE(overlaps(-(1 + 1e-6) * p->depth * p->normal_A)) << "trial " << trial;
      EXPECT_TRUE(overlaps(-0.999 * p->depth * p->normal_A)) << "trial " << trial;
    }
    EXPECT_GE(mpr.depth, epa.depth * (1 - 1e-9)) << "trial " << trial;
    for (int k = 0; k < 64; ++k) {
      const Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
      EXPECT_TRUE(overlaps(0.99 * epa.depth * dir)) << "trial " << trial << ", direction " << k;
    }
    // Swap symmetry of EPA (unique minimiser for generic hulls).
    const Penetration3 ba = computePenetration3(B, A, X_AB.inverse(), defFor(PenetrationSolver::Epa));
    EXPECT_NEAR(ba.depth, epa.depth, 1e-8 * (A.size + B.size));
    EXPECT_LT(angleBetween(ba.normal_A, -(X_AB.R.transpose() * epa.normal_A)), 1e-6);
    ++pairs;
  }
  EXPECT_EQ(pairs, 12);
}

TEST(PenetrationDefs, BadDefinitionsAreRefusedByName) {
  const ConvexPolyhedron A = makeBox(Vec3::Constant(0.5));
  PenetrationDef def = defaultPenetrationDef();
  def.tolerance = 0.0;
  try {
    computePenetration3(A, A, Pose3(), def);
    ADD_FAILURE() << "tolerance 0 accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("PenetrationDef.tolerance"), std::string::npos) << e.what();
  }
  def = defaultPenetrationDef();
  def.maxIterations = 0;
  try {
    computePenetration3(A, A, Pose3(), def);
    ADD_FAILURE() << "maxIterations 0 accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("PenetrationDef.maxIterations"), std::string::npos) << e.what();
  }
}

// MPR makes no heap allocation (counted by the binary's operator new; libccd's MPR has no
// malloc of its own).
TEST(PenetrationDefs, MprDoesNotAllocate) {
  std::mt19937 rng(3);
  const ConvexPolyhedron H = testing::randomHull(rng, 20);
  const ConvexPolyhedron Bx = makeBox(Vec3(1.0 / 3.0, 0.25, 0.2));
  const Pose3 X(rotationAbout(Vec3(1, 2, 3), 0.4), Vec3(0.3, 0.1, 0.2));
  const long before = testing::g_allocations.load();
  double sum = 0;
  for (int i = 0; i < 1000; ++i) sum += computePenetration3(i % 2 ? H : Bx, H, X).depth;
  EXPECT_EQ(testing::g_allocations.load() - before, 0);
  EXPECT_GT(sum, 0);
}

// ---------------------------------------------------------------------------------------
// The world's MPR detector

WorldContactDef mprDef(double kn) {
  WorldContactDef def = defaultWorldContactDef();
  def.method = ContactMethod::Penetration;
  def.penetrationDetector = PenetrationDetector::Mpr;
  def.penetrationKn = kn;
  def.penetrationExponent = 1.0;
  return def;
}

// A box of edge 1/3 m on a static box: one point carries it, at kn d = m g. The MPR point of
// a face contact lies off the centre (libccd's barycentric point of the portal's corners):
// the box's rotation is locked so that the test measures the normal law alone.
TEST(WorldMpr, BoxRestsOnAStaticBoxAtItsStaticDepth) {
  const double kn = 1e5, m = 2.0, g = 9.81, h = 1.0 / 6.0, top = 0.1;
  BulletWorld W(btVector3(0, 0, -g));
  W.addBox(btVector3(0.5, 0.4, top), 0.0, pose(btVector3(0, 0, 0)));
  btRigidBody* box = W.addBox(btVector3(h, h, h), m, pose(btVector3(0.03, -0.02, top + h + 1e-4)));
  box->setActivationState(DISABLE_DEACTIVATION);
  box->setAngularFactor(0.0);
  WorldContactDef def = mprDef(kn);
  def.restitution = 0.3;
  auto cw = install(W.world(), def);
  for (int i = 0; i < 4000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  const double depth = top + h - box->getWorldTransform().getOrigin().z();
  std::printf("[ mpr rest ] depth %.9g, m g / kn %.9g, relative error %.3g\n", depth, m * g / kn,
              depth / (m * g / kn) - 1);
  EXPECT_NEAR(depth, m * g / kn, 1e-3 * m * g / kn);
  EXPECT_EQ(cw->ledger().contacts, 1);
  ASSERT_EQ(cw->contacts().size(), 1u);  // one point per pair
  // The report's A may be either body: its normal and force push that body up or down.
  const double up = cw->contacts()[0].bodyA == box ? 1.0 : -1.0;
  EXPECT_NEAR(cw->contacts()[0].normal.z(), up, 1e-12);
  EXPECT_NEAR(cw->contacts()[0].force_on_A.z(), up * m * g, 1e-3 * m * g);
  EXPECT_GT(cw->ledger().dissipated, 0.0);
  // The critical step is that of the one point: 2 / sqrt(kn / m).
  EXPECT_NEAR(cw->ledger().criticalTimeStep, 2.0 / std::sqrt(kn / m), 1e-9);
  // No manifold points for the solver, and no manifold kept by the pair.
  for (int k = 0; k < W.world().getDispatcher()->getNumManifolds(); ++k)
    EXPECT_EQ(W.world().getDispatcher()->getManifoldByIndexInternal(k)->getNumContacts(), 0);
  WorldContactDef bulletDetector = def;
  bulletDetector.penetrationDetector = PenetrationDetector::Bullet;
  BulletWorld W2;
  EXPECT_LT(cw->pairStateBytes(), install(W2.world(), bulletDetector)->pairStateBytes());
}

// An elastic drop (restitution 1, no friction) of a tilted, spinning box on a plane: the
// deepest vertex carries φ = kn d²/2, a conservative force (the gradient of kn max_i(d_i)²/2,
// continuous where the deepest vertex changes), so the ledger's total is constant up to the
// integrator's error.
struct DropRun {
  double maxErr = 0;    // max |E - E0| / E0 over the run
  double finalErr = 0;  // after the box has left the plane
  int contactSteps = 0;
  double dtOverCritical = 0;
};

DropRun runDrop(double dt) {
  const double kn = 1e5, m = 1.0, h = 0.1;
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  const btQuaternion tilt(btVector3(1, 0.4, 0).normalized(), 0.3);
  btRigidBody* box = W.addBox(btVector3(h, 0.8 * h, 0.6 * h), m, pose(btVector3(0.1, -0.2, 0.25), tilt),
                              btVector3(0.2, 0, 0), btVector3(0, 0, 1));
  box->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = mprDef(kn);
  def.restitution = 1.0;
  def.friction = 0.0;
  auto cw = install(W.world(), def);
  DropRun r;
  double E0 = 0, minCritical = 1e9;
  const int steps = static_cast<int>(std::lround(0.6 / dt));
  for (int i = 0; i < steps; ++i) {
    W.world().stepSimulation(dt, 0, dt);
    const EnergyLedger L = cw->ledger();
    if (i == 0) E0 = L.total();
    const double err = std::abs(L.total() - E0) / std::abs(E0);
    r.maxErr = std::max(r.maxErr, err);
    if (L.contacts > 0) {
      ++r.contactSteps;
      minCritical = std::min(minCritical, L.criticalTimeStep);
    } else if (r.contactSteps > 0) {
      r.finalErr = err;
    }
  }
  EXPECT_EQ(cw->ledger().contacts, 0) << "the box should be in flight at the end";
  EXPECT_EQ(cw->ledger().dissipated, 0.0);
  r.dtOverCritical = dt / minCritical;
  return r;
}

TEST(WorldMpr, ElasticDropOnAPlaneKeepsTheEnergy) {
  const DropRun coarse = runDrop(2e-5), fine = runDrop(1e-5);
  for (const DropRun* r : {&coarse, &fine}) {
    std::printf("[ mpr drop ] %d contact steps, dt / critical step %.3g: max |E - E0| / E0 = %.3g, after "
                "the bounce %.3g\n",
                r->contactSteps, r->dtOverCritical, r->maxErr, r->finalErr);
    EXPECT_GT(r->contactSteps, 100);
  }
  // Symplectic Euler's energy error in a contact is of first order in ω dt (ω dt = 2 dt /
  // critical step ≈ 0.006 for the coarse run; the ledger reads K and φ at staggered times):
  // measured 3.3e-3 of E0 during the contact. Its first-order nature is the check: halving dt
  // must about halve it (ratio > 1.6); the bound 1e-2 is that of the project's other elastic
  // scenes. After the bounce the error is smaller than during it (the shadow energy).
  EXPECT_LT(coarse.maxErr, 1e-2);
  EXPECT_GT(coarse.maxErr / fine.maxErr, 1.6);
  EXPECT_LT(coarse.finalErr, coarse.maxErr);
}

}  // namespace
}  // namespace bullet_ext
