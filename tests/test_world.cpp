// Volume contact inside a btDiscreteDynamicsWorld: energy and momentum of elastic scenes,
// substeps, restitution, stacking, friction, coexistence with Bullet's own contacts and
// joints, sleeping, compounds, the planar model and bad input.
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/world.h>
#include <gtest/gtest.h>

#include <BulletCollision/CollisionShapes/btBox2dShape.h>

#include "../bullet_ext/src/contact_dynamics.h"
#include "testing/bullet_world.h"
#include "testing/test_shapes.h"

#include <memory>
#include <sstream>

namespace bullet_ext {
namespace {

using testing::BulletWorld;
using testing::pose;

// Boxes of 0.2 m and 1 kg; kn gives a face stiffness kn a² ≈ 1e6 N/m for m = 2.
constexpr double kHalf = 0.1;
constexpr double kKn = 6e8;

WorldContactDef elasticDef(const Potential& p = powerPotential(kKn, 2.0)) {
  WorldContactDef def = defaultWorldContactDef();
  def.potential = p;
  def.restitution = 1.0;
  def.friction = 0.0;
  return def;
}

double horizontal(const btVector3& v) { return std::sqrt(v.x() * v.x() + v.y() * v.y()); }

// ---------------------------------------------------------------------------------------
// Elastic closed systems

struct ElasticRun {
  double maxRelError = 0;   // max |E - E0| / E0 over the run
  double finalRelError = 0; // after separation
  double maxMomentumError = 0;
  double maxAngularMomentumError = 0;
  bool collided = false;
  bool separated = false;
};

// Two cubes, corner first, off centre, both spinning; no gravity, no damping, no friction.
ElasticRun runCubes(double dt, const Potential& p) {
  BulletWorld W;
  const btQuaternion cornerFirst(btVector3(1, -1, 0.3).normalized(), 0.9);
  btRigidBody* a = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, 0), cornerFirst),
                            btVector3(0.4, 0, 0), btVector3(0, 3, 1));
  btRigidBody* b = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0,
                            pose(btVector3(0.42, 0.05, -0.03), btQuaternion(btVector3(0, 1, 1).normalized(), 0.5)),
                            btVector3(-0.6, 0, 0), btVector3(2, 0, -4));
  a->setActivationState(DISABLE_DEACTIVATION);
  b->setActivationState(DISABLE_DEACTIVATION);
  auto cw = install(W.world(), elasticDef(p));
  const btVector3 p0 = W.momentum(), L0 = W.angularMomentum();
  ElasticRun r;
  double E0 = -1;
  const int steps = static_cast<int>(0.5 / dt);
  for (int i = 0; i < steps; ++i) {
    W.world().stepSimulation(dt, 0, dt);
    const EnergyLedger e = cw->ledger();
    if (E0 < 0) E0 = e.total();
    r.collided = r.collided || e.contacts > 0;
    if (r.collided && e.contacts == 0) r.separated = true;
    const double err = std::abs(e.total() - E0) / E0;
    r.maxRelError = std::max(r.maxRelError, err);
    if (r.separated) r.finalRelError = err;
    r.maxMomentumError = std::max(r.maxMomentumError, (W.momentum() - p0).length() / p0.length());
    r.maxAngularMomentumError = std::max(r.maxAngularMomentumError, (W.angularMomentum() - L0).length() / L0.length());
  }
  return r;
}

TEST(ElasticClosedSystem, CubesCornerFirstWithSpin) {
  for (const Potential& p : {linearPotential(1e8), powerPotential(kKn, 2.0)}) {
    const ElasticRun coarse = runCubes(2e-5, p), fine = runCubes(1e-5, p);
    ASSERT_TRUE(coarse.collided && coarse.separated) << potentialModelName(p.model);
    ASSERT_TRUE(fine.collided && fine.separated);
    // The energy error is the O(dt) oscillation of symplectic Euler: it halves with dt.
    EXPECT_LT(coarse.maxRelError, 0.02) << potentialModelName(p.model);
    EXPECT_GT(coarse.maxRelError / fine.maxRelError, 1.5) << coarse.maxRelError << " " << fine.maxRelError;
    EXPECT_LT(coarse.maxRelError / fine.maxRelError, 2.6);
    // No drift: after separation the energy is back within the same bound, and smaller.
    EXPECT_LT(fine.finalRelError, fine.maxRelError + 1e-12);
    EXPECT_LT(fine.finalRelError, 1e-3);
    // Momentum to round-off; angular momentum too, since a cube's inertia is isotropic and the
    // two wrenches share one line of action.
    EXPECT_LT(fine.maxMomentumError, 1e-12);
    EXPECT_LT(fine.maxAngularMomentumError, 1e-11);
    RecordProperty(std::string("energy_error_") + potentialModelName(p.model),
                   std::to_string(coarse.maxRelError) + " at dt 2e-5, " + std::to_string(fine.maxRelError) +
                       " at 1e-5");
  }
}

TEST(ElasticClosedSystem, RandomHulls) {
  std::mt19937 rng(5);
  const auto ptsA = testing::randomHullPoints(rng, 14, Vec3(0.12, 0.1, 0.08));
  const auto ptsB = testing::randomHullPoints(rng, 20, Vec3(0.1, 0.13, 0.09));
  double errs[2];
  for (int run = 0; run < 2; ++run) {
    const double dt = run == 0 ? 4e-5 : 2e-5;
    BulletWorld W;
    auto* ha = new btConvexHullShape();
    auto* hb = new btConvexHullShape();
    for (const Vec3& v : ptsA) ha->addPoint(toBullet(v));
    for (const Vec3& v : ptsB) hb->addPoint(toBullet(v));
    btRigidBody* a = W.add(ha, 0.8, pose(btVector3(0, 0, 0)), btVector3(0.5, 0.02, 0), btVector3(1, 2, 0));
    btRigidBody* b = W.add(hb, 1.3, pose(btVector3(0.3, 0.03, 0.02), btQuaternion(0.2, 0.3, 0.1)),
                           btVector3(-0.3, 0, 0), btVector3(0, -1, 3));
    a->setActivationState(DISABLE_DEACTIVATION);
    b->setActivationState(DISABLE_DEACTIVATION);
    auto cw = install(W.world(), elasticDef());
    const btVector3 p0 = W.momentum();
    double E0 = -1, maxErr = 0, maxP = 0;
    bool hit = false;
    for (int i = 0; i < static_cast<int>(0.4 / dt); ++i) {
      W.world().stepSimulation(dt, 0, dt);
      const EnergyLedger e = cw->ledger();
      if (E0 < 0) E0 = e.total();
      hit = hit || e.contacts > 0;
      maxErr = std::max(maxErr, std::abs(e.total() - E0) / E0);
      maxP = std::max(maxP, (W.momentum() - p0).length() / p0.length());
    }
    ASSERT_TRUE(hit);
    EXPECT_LT(maxP, 1e-12);
    errs[run] = maxErr;
  }
  EXPECT_LT(errs[0], 0.02);
  EXPECT_GT(errs[0] / errs[1], 1.5) << errs[0] << " " << errs[1];
}

// ---------------------------------------------------------------------------------------
// Substeps: N calls of one step and one call of N substeps give the same trajectory (the
// force stage neither accumulates nor misses a substep).

TEST(ForceStage, SubstepsGiveTheSameTrajectory) {
  const double dt = 1.0 / 8192;  // exact in binary, so N dt / dt is exactly N
  const int N = 4;
  std::vector<btTransform> out[2];
  for (int mode = 0; mode < 2; ++mode) {
    BulletWorld W(btVector3(0, 0, -9.81));
    W.addPlane(btVector3(0, 0, 1), 0.0);
    btRigidBody* box = W.addBox(btVector3(kHalf, 0.08, 0.06), 1.0,
                                pose(btVector3(0, 0, 0.08), btQuaternion(btVector3(1, 1, 0).normalized(), 0.3)),
                                btVector3(0.1, 0, -0.5), btVector3(1, 0, 0));
    box->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = elasticDef();
    def.restitution = 0.5;
    def.friction = 0.4;
    auto cw = install(W.world(), def);
    for (int k = 0; k < 400; ++k) {
      if (mode == 0) {
        for (int i = 0; i < N; ++i) W.world().stepSimulation(dt, 0, dt);
      } else {
        W.world().stepSimulation(N * dt, N, dt);
      }
      out[mode].push_back(box->getWorldTransform());
    }
    EXPECT_EQ(cw->ledger().step, 400 * N);
  }
  double maxDiff = 0;
  for (size_t k = 0; k < out[0].size(); ++k) {
    maxDiff = std::max(maxDiff, (out[0][k].getOrigin() - out[1][k].getOrigin()).length());
  }
  EXPECT_LE(maxDiff, 1e-12);
}

// ---------------------------------------------------------------------------------------
// Restitution

// Head-on face impacts without gravity: the measured restitution is the requested one.
double measuredRestitution(double e, bool onPlane, const Potential& potential = powerPotential(kKn, 2.0)) {
  BulletWorld W;
  btRigidBody* target = onPlane ? W.addPlane(btVector3(0, 0, 1), 0.0)
                                : W.addBox(btVector3(0.15, 0.15, kHalf), 2.0, pose(btVector3(0, 0, -kHalf)));
  (void)target;
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf + 0.01)),
                              btVector3(0, 0, -1.0));
  box->setActivationState(DISABLE_DEACTIVATION);
  if (!onPlane) target->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = elasticDef(potential);
  def.restitution = e;
  auto cw = install(W.world(), def);
  const double dt = 2e-5;
  for (int i = 0; i < 5000; ++i) W.world().stepSimulation(dt, 0, dt);
  const double vIn = 1.0;
  const double vBox = box->getLinearVelocity().z();
  const double vTarget = onPlane ? 0.0 : target->getLinearVelocity().z();
  return (vBox - vTarget) / vIn;
}

TEST(Restitution, HeadOnImpactReproducesRequestedRestitution) {
  // Power m = 2 (face contacts are linear springs: the analytic law) and m = 3 (the
  // numerically calibrated law for F ∝ d²), same face stiffness scale.
  const Potential cubic = powerPotential(1.5e14, 3.0);  // 96 N at 0.1 mm, as m = 2 with kKn
  for (double e : {0.2, 0.35, 0.5, 0.75, 0.9, 1.0}) {
    EXPECT_NEAR(measuredRestitution(e, true), e, 0.05) << "plane, e = " << e;
    EXPECT_NEAR(measuredRestitution(e, false), e, 0.05) << "box, e = " << e;
    EXPECT_NEAR(measuredRestitution(e, true, cubic), e, 0.05) << "plane, m = 3, e = " << e;
  }
}

// Characterisation: Hertz face contacts (F ∝ d^{1/2}, unbounded stiffness at onset) get the
// linear law, and rebound a little above the request (measured 0.267, 0.572, 0.838 for 0.2,
// 0.5, 0.8). This fails if that gets worse than documented.
TEST(Restitution, HertzFaceImpactWithinDocumentedError) {
  const Potential hertz = hertzPotential(kKn * 0.04 * std::sqrt(0.04 * 1e-4) / (0.04 * std::sqrt(0.04)));
  std::string rebounds;
  for (double e : {0.2, 0.5, 0.8, 1.0}) {
    const double got = measuredRestitution(e, true, hertz);
    EXPECT_GE(got, e - 0.01) << e;
    EXPECT_LE(got, e + 0.075) << e;
    rebounds += std::to_string(got) + " ";
  }
  RecordProperty("rebounds_for_0.2_0.5_0.8_1", rebounds);
}

// Damping never pulls: a fast separating contact gets no attractive normal force.
TEST(Restitution, DampingNeverAttracts) {
  Contact3 c;
  c.active = c.hasPoint = true;
  c.normal = Vec3::UnitZ();
  c.force_on_A = Vec3(0, 0, 10.0);
  c.point = Vec3::Zero();
  c.areaVector = 0.04;
  BodyMotion A, B;
  A.origin = Vec3(0, 0, 0.1);
  A.v = Vec3(0, 0, 50.0);  // separating fast
  A.invMass = 1.0;
  DissipationParams p;
  p.zeta = dampingRatioForRestitution(0.2);
  p.dt = 1e-4;
  PairState s;
  const PairWrench w = dissipativeWrench(c, 1e6, A, B, p, s);
  EXPECT_GE(w.force_on_A.z(), 0.0);
  EXPECT_NEAR(w.force_on_A.z(), 0.0, 1e-12);  // clamped to exactly zero
  EXPECT_LE(power(w.damping, c.point, A, B), 0.0);  // it takes energy, never gives
  // e(ζ) and ζ(e) are inverses, and e = 1 means no damping.
  for (double e : {0.15, 0.3, 0.6, 0.95}) EXPECT_NEAR(restitutionForDampingRatio(dampingRatioForRestitution(e)), e, 1e-9);
  EXPECT_EQ(dampingRatioForRestitution(1.0), 0.0);
}

// q < 1 takes the linear law both ways, and bad arguments are refused. Regression:
// restitutionForDampingRatio(ζ, 0) was 1 and (ζ, 0.5) was 0, so a round trip from e = 0.5
// failed; dampingRatioForRestitution(NaN) was 3.9e-31 and (2) was 0, without an error.
TEST(Restitution, ForceExponentsBelowOneTakeTheLinearLaw) {
  for (const double q : {0.0, 0.5, 1.0}) {
    for (const double e : {0.2, 0.5, 0.8}) {
      const double zeta = dampingRatioForRestitution(e, q);
      EXPECT_NEAR(zeta, dampingRatioForRestitution(e), 1e-15) << q;
      EXPECT_NEAR(restitutionForDampingRatio(zeta, q), e, 1e-9) << "q " << q << " e " << e;
    }
  }
  // q > 1: the integrated law, its own inverse to the bisection's accuracy.
  EXPECT_NEAR(restitutionForDampingRatio(dampingRatioForRestitution(0.5, 2.0), 2.0), 0.5, 1e-6);
  for (const double e : {double(NAN), -0.5, 2.0}) EXPECT_THROW(dampingRatioForRestitution(e), InvalidInput) << e;
  EXPECT_THROW(dampingRatioForRestitution(0.5, -1.0), InvalidInput);
  EXPECT_THROW(dampingRatioForRestitution(0.5, NAN), InvalidInput);
  EXPECT_THROW(restitutionForDampingRatio(-0.1), InvalidInput);
  EXPECT_THROW(restitutionForDampingRatio(NAN, 2.0), InvalidInput);
}

// Unset (negative) values take the other material's. Regression: ({-1, -1}, {0.5, 0.5})
// combined to {0, -1}.
TEST(Restitution, CombinedMaterialsKeepSetValues) {
  const Material unset, set{0.5, 0.25}, other{0.125, 0.75};
  const Material a = combineMaterials(unset, set), b = combineMaterials(set, unset);
  EXPECT_EQ(a.friction, 0.5);
  EXPECT_EQ(a.restitution, 0.25);
  EXPECT_EQ(b.friction, 0.5);
  EXPECT_EQ(b.restitution, 0.25);
  const Material both = combineMaterials(set, other);
  EXPECT_DOUBLE_EQ(both.friction, 0.25);
  EXPECT_EQ(both.restitution, 0.25);
  EXPECT_LT(combineMaterials(unset, unset).friction, 0.0);
}

// e = 1: a box bouncing on a plane under gravity keeps its energy within 1 % for 100 bounces
// (measured in flight, where the total is kinetic + gravitational exactly). A flat landing
// is unstable in tilt (the uniform pressure of a face contact has no restoring moment, see
// contact-model.md §7): round-off tilts grow ~30x per bounce and after about ten bounces the
// box tumbles onto edges and corners, which the count includes.
TEST(Restitution, ElasticBoxKeepsItsEnergyOver100Bounces) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf + 0.05)));
  box->setActivationState(DISABLE_DEACTIVATION);
  auto cw = install(W.world(), elasticDef());
  const double dt = 1e-4;
  double E0 = -1, maxErr = 0, maxTilt = 0;
  int bounces = 0, prevContacts = 0;
  for (int i = 0; bounces < 100 && i < 400000; ++i) {
    W.world().stepSimulation(dt, 0, dt);
    const EnergyLedger L = cw->ledger();
    if (E0 < 0) E0 = L.total();
    if (prevContacts > 0 && L.contacts == 0) {
      ++bounces;
      maxErr = std::max(maxErr, std::abs(L.total() - E0) / E0);
      const btVector3 up = box->getWorldTransform().getBasis().getColumn(2);
      maxTilt = std::max(maxTilt, std::acos(std::min(1.0, std::abs(up.z()))));
    }
    prevContacts = L.contacts;
  }
  EXPECT_EQ(bounces, 100);
  EXPECT_LT(maxErr, 0.01);
  RecordProperty("energy_error_100_bounces", std::to_string(maxErr));
  RecordProperty("max_tilt_in_flight", std::to_string(maxTilt));
}

// e = 0.5: each rebound speed is half the impact speed, and the ledger accounts for what the
// dashpot took: kinetic + potential + dissipated is back within 0.5 % after each contact
// (during one it oscillates by O(dt), here under 3 %).
TEST(Restitution, DampedBoxReboundsAtHalfSpeed) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf + 0.2)));
  box->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = elasticDef();
  def.restitution = 0.5;
  auto cw = install(W.world(), def);
  const double dt = 1e-4;
  double E0 = -1, maxErr = 0, maxFlightErr = 0, prevVz = 0, vIn = 0;
  std::vector<double> ratios;
  for (int i = 0; ratios.size() < 3 && i < 200000; ++i) {
    W.world().stepSimulation(dt, 0, dt);
    const EnergyLedger L = cw->ledger();
    if (E0 < 0) E0 = L.total();
    const double err = std::abs(L.total() - E0) / E0;
    maxErr = std::max(maxErr, err);
    if (L.contacts == 0) maxFlightErr = std::max(maxFlightErr, err);
    const double vz = box->getLinearVelocity().z();
    if (L.contacts > 0 && vIn == 0) vIn = -prevVz;
    if (L.contacts == 0 && vIn > 0) {
      ratios.push_back(vz / vIn);
      vIn = 0;
    }
    prevVz = vz;
  }
  ASSERT_EQ(ratios.size(), 3u);
  // Gravity acts during the ~3 ms contact too: about 1.5 % of the 2 m/s first impact.
  for (double r : ratios) EXPECT_NEAR(r, 0.5, 0.05);
  EXPECT_LT(maxFlightErr, 0.005) << "kinetic + potential + dissipated, between contacts";
  EXPECT_LT(maxErr, 0.03) << "kinetic + potential + dissipated, during contacts";
  // Three rebounds at e = 0.5 keep (1/4)³ of the energy above rest: most of it was taken.
  EXPECT_GT(cw->ledger().dissipatedDamping, 0.5 * (E0 - cw->ledger().potentialGravity));
  RecordProperty("rebound_ratios", std::to_string(ratios[0]) + " " + std::to_string(ratios[1]) + " " +
                                       std::to_string(ratios[2]));
  RecordProperty("ledger_error", std::to_string(maxFlightErr) + " between contacts, " + std::to_string(maxErr) +
                                     " during");
}

// ---------------------------------------------------------------------------------------
// Stacking and friction

// A tower of 10 boxes with damping and friction stands for 10 s.
TEST(Stacking, TenBoxTowerStands) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  std::vector<btRigidBody*> boxes;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> off(-1e-3, 1e-3);
  for (int i = 0; i < 10; ++i) {
    const btQuaternion twist(btVector3(0, 0, 1), 0.01 * off(rng) * 1e3);
    boxes.push_back(W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0,
                             pose(btVector3(off(rng), off(rng), kHalf + 2 * kHalf * i), twist)));
    boxes.back()->setActivationState(DISABLE_DEACTIVATION);  // the dynamics, not sleep, must hold it
  }
  WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
  def.restitution = 0.3;
  def.friction = 0.5;
  auto cw = install(W.world(), def);
  const btVector3 top0 = boxes.back()->getWorldTransform().getOrigin();
  const double dt = 1e-4;
  double maxTilt = 0;
  for (int i = 0; i < 100000; ++i) {
    W.world().stepSimulation(dt, 0, dt);
    if (i % 1000 == 0) {
      for (btRigidBody* b : boxes) {
        const btVector3 up = b->getWorldTransform().getBasis().getColumn(2);
        maxTilt = std::max(maxTilt, std::acos(std::min(1.0, up.z())));
      }
    }
  }
  const btVector3 top = boxes.back()->getWorldTransform().getOrigin();
  EXPECT_LT(horizontal(top - top0), 0.01 * 2 * kHalf) << "top box drift";
  EXPECT_NEAR(top.z(), top0.z(), 0.01 * 2 * kHalf);
  EXPECT_LT(maxTilt, 0.01);
  EXPECT_LT(cw->ledger().criticalTimeStep, 1.0);
  RecordProperty("top_drift_m", std::to_string(horizontal(top - top0)));
  RecordProperty("max_tilt_rad", std::to_string(maxTilt));
  EXPECT_TRUE(cw->warnings().empty());
}

// Twist: a tower whose boxes start turned ±0.01 rad about z. With damping and friction only at
// a point (patchDamping off) nothing resists twisting, and the boxes keep turning (the
// model's twist cusp feeds it, contact-model.md §7); over the patch the twisting spring holds
// each box where it stands and the tower comes to rest.
TEST(Stacking, PatchFrictionHoldsTwist) {
  double endSpin[2], yawChange[2];
  for (int patch = 0; patch < 2; ++patch) {
    BulletWorld W(btVector3(0, 0, -9.81));
    W.addPlane(btVector3(0, 0, 1), 0.0);
    std::vector<btRigidBody*> boxes;
    for (int k = 0; k < 10; ++k) {
      boxes.push_back(W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0,
                               pose(btVector3(0.001 * (k % 3), 0, kHalf + 2 * kHalf * k),
                                    btQuaternion(btVector3(0, 0, 1), 0.02 * (k % 2)))));
      boxes.back()->setActivationState(DISABLE_DEACTIVATION);
    }
    WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
    def.restitution = 0.3;
    def.friction = 0.5;
    def.patchDamping = patch == 1;
    auto cw = install(W.world(), def);
    double spin = 0;
    for (int i = 0; i < 50000; ++i) {
      W.world().stepSimulation(1e-4, 0, 1e-4);
      if (i >= 45000)
        for (btRigidBody* b : boxes) spin = std::max(spin, static_cast<double>(b->getAngularVelocity().length()));
    }
    const btMatrix3x3& R = boxes.back()->getWorldTransform().getBasis();
    endSpin[patch] = spin;
    yawChange[patch] = std::abs(std::atan2(R[1][0], R[0][0]) - 0.02);
  }
  EXPECT_LT(endSpin[1], 1e-3);
  EXPECT_LT(yawChange[1], 1e-3);
  EXPECT_GT(endSpin[0], 10 * endSpin[1]) << "point friction should not hold the twist";
  EXPECT_GT(yawChange[0], 10 * yawChange[1]);
  RecordProperty("spin_point_vs_patch", std::to_string(endSpin[0]) + " " + std::to_string(endSpin[1]));
  RecordProperty("top_yaw_change_point_vs_patch", std::to_string(yawChange[0]) + " " + std::to_string(yawChange[1]));
}

// A box on a 30° incline: with μ = 0.3 it slides at g (sin θ - μ cos θ); with μ = 0.7 it stays.
TEST(Friction, InclineSlidesOrSticks) {
  const double theta = M_PI / 6;
  const btVector3 n(-std::sin(theta), 0, std::cos(theta));
  const btVector3 down(-std::cos(theta), 0, -std::sin(theta));  // along the slope
  for (double mu : {0.3, 0.7}) {
    BulletWorld W(btVector3(0, 0, -9.81));
    W.addPlane(n, 0.0);
    btRigidBody* box =
        W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(n * (kHalf - 1e-5), btQuaternion(btVector3(0, 1, 0), -theta)));
    box->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
    def.restitution = 0.3;
    def.friction = mu;
    auto cw = install(W.world(), def);
    const double dt = 1e-4;
    double v1 = 0, s1 = 0;
    for (int i = 1; i <= 20000; ++i) {
      W.world().stepSimulation(dt, 0, dt);
      if (i == 5000) {
        v1 = box->getLinearVelocity().dot(down);
        s1 = box->getWorldTransform().getOrigin().dot(down);
      }
    }
    const double v2 = box->getLinearVelocity().dot(down);
    const double s2 = box->getWorldTransform().getOrigin().dot(down);
    if (mu == 0.3) {
      const double a = (v2 - v1) / 1.5;
      const double expected = 9.81 * (std::sin(theta) - mu * std::cos(theta));
      EXPECT_NEAR(a, expected, 0.02 * expected);
      RecordProperty("incline_acceleration", std::to_string(a) + " expected " + std::to_string(expected));
    } else {
      EXPECT_LT(std::abs(s2 - s1), 1e-3) << "stuck box drift over 1.5 s";
      EXPECT_LT(std::abs(v2), 1e-3);
    }
  }
}

// ---------------------------------------------------------------------------------------
// Coexistence, sleeping, compounds, planar bodies

// In one world: a box on a box by volume contact, a sphere on the plane by Bullet's own
// contact, and a pendulum on a hinge.
TEST(Coexistence, VolumePairBulletContactAndHinge) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* base = W.addBox(btVector3(0.3, 0.3, kHalf), 0.0, pose(btVector3(0, 0, kHalf)));
  (void)base;
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0.05, 0, 3 * kHalf + 0.01)));
  btRigidBody* ball = W.add(new btSphereShape(0.1), 1.0, pose(btVector3(2, 0, 0.3)));
  btRigidBody* bob = W.addBox(btVector3(0.05, 0.05, 0.05), 1.0, pose(btVector3(-2 + 0.5, 0, 1.0)));
  bob->setActivationState(DISABLE_DEACTIVATION);
  btHingeConstraint hinge(*bob, btVector3(-0.5, 0, 0), btVector3(0, 1, 0));
  W.world().addConstraint(&hinge);
  WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
  def.restitution = 0.3;
  def.friction = 0.5;
  auto cw = install(W.world(), def);
  // The ball keeps Bullet's own rigid contact.
  cw->setBodyModel(ball, BodyModel::Bullet);
  int maxManifoldsWithPoints = 0;
  double maxHingeError = 0;
  for (int i = 0; i < 20000; ++i) {
    W.world().stepSimulation(1e-4, 0, 1e-4);
    int withPoints = 0;
    for (int m = 0; m < W.world().getDispatcher()->getNumManifolds(); ++m)
      if (W.world().getDispatcher()->getManifoldByIndexInternal(m)->getNumContacts() > 0) ++withPoints;
    maxManifoldsWithPoints = std::max(maxManifoldsWithPoints, withPoints);
    const btVector3 pivot = bob->getWorldTransform() * btVector3(-0.5, 0, 0);
    maxHingeError = std::max(maxHingeError, (pivot - btVector3(-2, 0, 1.0)).length());
  }
  // The box rests on the base: by the volume model (no manifold), at its resting height.
  EXPECT_NEAR(box->getWorldTransform().getOrigin().z(), 3 * kHalf, 1e-4);
  EXPECT_LT(box->getLinearVelocity().length(), 1e-2);
  // The ball rests on the plane through Bullet's own manifold, the only one with points.
  EXPECT_NEAR(ball->getWorldTransform().getOrigin().z(), 0.1, 1e-2);
  EXPECT_EQ(maxManifoldsWithPoints, 1);
  // The pendulum swung (it started horizontal) and its hinge held.
  EXPECT_LT(bob->getWorldTransform().getOrigin().z(), 0.9);
  EXPECT_LT(maxHingeError, 1e-2);
  W.world().removeConstraint(&hinge);
}

// A resting stack falls asleep without any manifold, and wakes when hit.
TEST(Sleeping, RestingStackSleepsAndWakes) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  std::vector<btRigidBody*> stack;
  for (int i = 0; i < 3; ++i)
    stack.push_back(W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf + 2 * kHalf * i))));
  WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
  def.restitution = 0.2;
  def.friction = 0.5;
  auto cw = install(W.world(), def);
  double awakeContactEnergy = 0;
  for (int i = 0; i < 40000; ++i) {
    W.world().stepSimulation(1e-4, 0, 1e-4);
    if (i == 10000) awakeContactEnergy = cw->ledger().potentialContact;
  }
  for (btRigidBody* b : stack) EXPECT_EQ(b->getActivationState(), ISLAND_SLEEPING);
  // Regression: sleeping pairs are not dispatched, and their stored energy used to drop out
  // of the ledger.
  EXPECT_GT(awakeContactEnergy, 0.0);
  EXPECT_NEAR(cw->ledger().potentialContact, awakeContactEnergy, 0.05 * awakeContactEnergy);
  const btVector3 z0 = stack[0]->getWorldTransform().getOrigin();
  // A box thrown at the middle one wakes the stack through the volume contact.
  btRigidBody* shot = W.addBox(btVector3(0.05, 0.05, 0.05), 0.5, pose(btVector3(-0.6, 0, 3 * kHalf)), btVector3(4, 0, 0));
  (void)shot;
  for (int i = 0; i < 3000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  for (btRigidBody* b : stack) EXPECT_NE(b->getActivationState(), ISLAND_SLEEPING);
  // The middle box was pushed along x; the bottom one still stands on the plane.
  EXPECT_GT(stack[1]->getWorldTransform().getOrigin().x(), 0.005);
  EXPECT_NEAR(stack[0]->getWorldTransform().getOrigin().z(), z0.z(), 5e-3);
}

// A compound of two boxes (an L) lands on a plane and rests; its children reach the volume
// algorithm through Bullet's compound algorithm.
TEST(Compound, LShapeLandsAndRests) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  auto* L = new btCompoundShape();
  auto* leg1 = new btBoxShape(btVector3(0.2, 0.05, 0.05));
  auto* leg2 = new btBoxShape(btVector3(0.05, 0.05, 0.15));
  L->addChildShape(pose(btVector3(0, 0, 0)), leg1);
  L->addChildShape(pose(btVector3(-0.15, 0, 0.2)), leg2);
  btRigidBody* body = W.add(L, 2.0, pose(btVector3(0, 0, 0.2), btQuaternion(btVector3(1, 0, 0), 0.1)));
  WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
  def.restitution = 0.2;
  def.friction = 0.6;
  auto cw = install(W.world(), def);
  int maxContacts = 0;
  for (int i = 0; i < 30000; ++i) {
    W.world().stepSimulation(1e-4, 0, 1e-4);
    maxContacts = std::max(maxContacts, cw->ledger().contacts);
  }
  EXPECT_GE(maxContacts, 1);
  EXPECT_LT(body->getLinearVelocity().length(), 1e-2);
  EXPECT_LT(body->getAngularVelocity().length(), 5e-2);
  // It rests on the long leg: the compound's origin sits at the leg's half height.
  EXPECT_NEAR(body->getWorldTransform().getOrigin().z(), 0.05, 2e-3);
  delete leg1;
  delete leg2;
}

// One elastic bounce on a static floor, without gravity: a body made of `shape` (lying with
// its local z along x) moves down at 0.3 m/s from 2 mm above the floor, under the power
// potential of stiffness kn. The floor is `floor` (a box of half extents (1, 1, 0.1) below
// z = 0 when null). Bullet dispatches a pair in the order its bodies were added: floorFirst
// makes the floor body 0. Returns the relative energy error once the body has left, and the
// steps in contact.
struct Bounce {
  double energyError;
  int contactSteps;
};
struct BounceDef {
  btCollisionShape* floor = nullptr;  // owned by the world
  bool floorFirst = false;
  bool refinePatches = false;
};
Bounce bounceOn(btCollisionShape* shape, double bottom, double kn, const BounceDef& bd = {}) {
  BulletWorld W;
  btCollisionShape* floor = bd.floor ? bd.floor : new btBoxShape(btVector3(1, 1, 0.1));
  const btTransform floorPose = bd.floor ? pose(btVector3(0, 0, 0)) : pose(btVector3(0, 0, -0.1));
  if (bd.floorFirst) W.add(floor, 0.0, floorPose);
  btRigidBody* a = W.add(shape, 1.0, pose(btVector3(0.01, -0.02, bottom + 0.002), btQuaternion(btVector3(0, 1, 0), SIMD_HALF_PI)),
                         btVector3(0, 0, -0.3));
  a->setActivationState(DISABLE_DEACTIVATION);
  if (!bd.floorFirst) W.add(floor, 0.0, floorPose);
  WorldContactDef def = elasticDef(powerPotential(kn, 2.0));
  def.refinePatches = bd.refinePatches;
  auto cw = install(W.world(), def);
  double E0 = -1;
  int steps = 0;
  for (int i = 0; i < 4000; ++i) {
    W.world().stepSimulation(2e-5, 0, 2e-5);
    if (E0 < 0) E0 = cw->ledger().total();
    steps += cw->ledger().contacts > 0 ? 1 : 0;
  }
  EXPECT_EQ(cw->ledger().contacts, 0) << "still in contact";
  EXPECT_GT(a->getLinearVelocity().z(), 0.2) << "bounced";
  // No pair arrived overlapping (with refined patches it would keep the coarse polyhedra).
  for (const std::string& w : cw->warnings())
    EXPECT_EQ(w.find("already overlapping"), std::string::npos) << w;
  return {std::abs(cw->ledger().total() - E0) / E0, steps};
}
Bounce bounceOnABox(btCollisionShape* shape, double bottom, double kn) {
  return bounceOn(shape, bottom, kn);
}

// The default floor as a compound's child, posed by both the compound and the child.
btCollisionShape* compoundFloor(btBoxShape* box) {
  auto* floor = new btCompoundShape();
  floor->addChildShape(pose(btVector3(0.3, -0.2, -0.1), btQuaternion(btVector3(0, 0, 1), 0.7)), box);
  return floor;
}

// A compound of a hull and a box child bounces on its hull child as the hull alone does: those
// children's polyhedra lie inside their AABBs.
TEST(Compound, HullAndBoxChildrenBounceAsTheHullAlone) {
  std::vector<btScalar> pts;
  for (int i = 0; i < 8; ++i) {
    for (const double c : {(i & 1) ? 0.05 : -0.05, (i & 2) ? 0.08 : -0.08, (i & 4) ? 0.1 : -0.1})
      pts.push_back(btScalar(c));
  }
  auto hull = [&] { return new btConvexHullShape(pts.data(), 8, 3 * sizeof(btScalar)); };
  // The world owns the bodies' shapes, not a compound's children.
  std::unique_ptr<btCollisionShape> child(hull());
  btBoxShape side(btVector3(0.05, 0.08, 0.1));
  auto* compound = new btCompoundShape();
  compound->addChildShape(pose(btVector3(0, 0, 0)), child.get());
  compound->addChildShape(pose(btVector3(-0.2, 0, 0)), &side);
  const Bounce alone = bounceOnABox(hull(), 0.05, 2e8);
  const Bounce inCompound = bounceOnABox(compound, 0.05, 2e8);
  EXPECT_GT(alone.contactSteps, 50);
  EXPECT_EQ(inCompound.contactSteps, alone.contactSteps);
  EXPECT_LT(alone.energyError, 1e-5);  // the integrator's, O(dt²)
  EXPECT_NEAR(inCompound.energyError, alone.energyError, 1e-9);
}

// Regression: a tessellated child's volume-preserving polyhedron reaches slightly outside
// its shape's AABB, by which Bullet's compound algorithm decides which child pairs to
// process, and the pair began late and was dropped while the polyhedra still overlapped. A
// cylinder bounced with an energy error of 6e-11 alone and 2.7e-3 as a compound's only
// child, in contact for 440 and 209 steps. The compound algorithm pads the AABBs by the
// tessellation's tolerance: each tessellated body, as a child or against a compound's child,
// in either order, with coarse or refined polyhedra, bounces as the shape alone.
TEST(Compound, TessellatedChildrenBounceAsTheShapeAlone) {
  using Make = btCollisionShape* (*)();
  const Make cylinder = []() -> btCollisionShape* {
    return new btCylinderShapeZ(btVector3(0.1, 0.1, 0.15));
  };
  const Make capsule = []() -> btCollisionShape* { return new btCapsuleShapeZ(0.1, 0.3); };
  for (const bool refine : {false, true}) {
    for (const Make make : {cylinder, capsule}) {
      SCOPED_TRACE(::testing::Message() << (make == cylinder ? "cylinder" : "capsule")
                                        << (refine ? ", refined" : ""));
      BounceDef plain;
      plain.refinePatches = refine;
      const Bounce alone = bounceOn(make(), 0.1, 2e10, plain);
      EXPECT_GT(alone.contactSteps, 100);
      EXPECT_LT(alone.energyError, refine ? 1e-4 : 1e-6);
      for (const bool floorFirst : {false, true}) {
        SCOPED_TRACE(floorFirst ? "floor first" : "floor second");
        BounceDef bd = plain;
        bd.floorFirst = floorFirst;
        // The tessellated shape as a compound's child.
        std::unique_ptr<btCollisionShape> child(make());
        auto* compound = new btCompoundShape();
        compound->addChildShape(pose(btVector3(0, 0, 0)), child.get());
        const Bounce asChild = bounceOn(compound, 0.1, 2e10, bd);
        EXPECT_EQ(asChild.contactSteps, alone.contactSteps);
        EXPECT_NEAR(asChild.energyError, alone.energyError, 1e-9);
        if (make == cylinder && !refine && !floorFirst) {
          std::ostringstream e0, e1;
          e0 << alone.energyError;
          e1 << asChild.energyError;
          RecordProperty("cylinder_alone_energy_error", e0.str());
          RecordProperty("cylinder_child_energy_error", e1.str());
          RecordProperty("cylinder_alone_contact_steps", alone.contactSteps);
          RecordProperty("cylinder_child_contact_steps", asChild.contactSteps);
        }
        // The tessellated body against a compound's box child.
        btBoxShape box(btVector3(1, 1, 0.1));
        bd.floor = compoundFloor(&box);
        const Bounce onCompound = bounceOn(make(), 0.1, 2e10, bd);
        EXPECT_EQ(onCompound.contactSteps, alone.contactSteps);
        EXPECT_NEAR(onCompound.energyError, alone.energyError, 1e-9);
        // Both: a pair of compounds.
        std::unique_ptr<btCollisionShape> child2(make());
        auto* compound2 = new btCompoundShape();
        compound2->addChildShape(pose(btVector3(0, 0, 0)), child2.get());
        btBoxShape box2(btVector3(1, 1, 0.1));
        bd.floor = compoundFloor(&box2);
        const Bounce both = bounceOn(compound2, 0.1, 2e10, bd);
        EXPECT_EQ(both.contactSteps, alone.contactSteps);
        EXPECT_NEAR(both.energyError, alone.energyError, 1e-9);
      }
    }
  }
}

// A compound of many children: a plate of 16 boxes above a cylinder that lies on its side,
// bouncing on the cylinder. With the compound's AABB tree the children are found through
// it, padded by the largest child reach; without it each child's AABB is tested. Both must
// give the same bounce to the last bit (children run in index order either way), and an
// elastic one: the tree's padding must cover the cylinder's reach as the per-child test does.
TEST(Compound, TreeAndPerChildSearchesAgree) {
  btCylinderShapeZ cylinder(btVector3(0.1, 0.1, 0.15));
  btBoxShape tile(btVector3(0.04, 0.04, 0.04));
  auto plate = [&](bool tree) {
    auto* compound = new btCompoundShape(tree);
    for (int i = 0; i < 16; ++i) {
      // Compound x is the world's -z once the body lies on its side: the tiles sit above.
      const btVector3 at(-0.2, -0.15 + 0.1 * (i % 4), -0.15 + 0.1 * (i / 4));
      compound->addChildShape(pose(at), &tile);
    }
    compound->addChildShape(pose(btVector3(0, 0, 0)), &cylinder);
    EXPECT_EQ(compound->getDynamicAabbTree() != nullptr, tree);
    return compound;
  };
  for (const bool floorFirst : {false, true}) {
    SCOPED_TRACE(floorFirst ? "floor first" : "floor second");
    BounceDef bd;
    bd.floorFirst = floorFirst;
    const Bounce withTree = bounceOn(plate(true), 0.1, 2e10, bd);
    const Bounce perChild = bounceOn(plate(false), 0.1, 2e10, bd);
    EXPECT_GT(withTree.contactSteps, 100);
    EXPECT_EQ(withTree.contactSteps, perChild.contactSteps);
    EXPECT_EQ(withTree.energyError, perChild.energyError);
    EXPECT_LT(withTree.energyError, 1e-6);
  }
}

// A child of a type the volume model does not handle (a btConvexTriangleMeshShape) keeps
// Bullet's algorithm inside the compound algorithm, with its manifold: the compound lands on
// a box and rests on that child, posed off the compound's origin, directly or through a nested
// compound, in both dispatch orders. Every manifold point obeys Bullet's invariant: its local
// points, carried by the manifold's two bodies, are its world points (a point filed under the
// wrong body's frame, by a result that named the wrong body, breaks it).
TEST(Compound, UnhandledChildKeepsBulletsContacts) {
  btTriangleMesh mesh;
  const btVector3 p[4] = {{-0.1, -0.1, 0}, {0.15, -0.1, 0}, {0, 0.12, 0}, {0, 0, 0.2}};
  mesh.addTriangle(p[0], p[2], p[1]);
  mesh.addTriangle(p[0], p[1], p[3]);
  mesh.addTriangle(p[1], p[2], p[3]);
  mesh.addTriangle(p[2], p[0], p[3]);
  btConvexTriangleMeshShape tetra(&mesh);
  const btTransform X_CK = pose(btVector3(0.07, -0.05, 0.03), btQuaternion(btVector3(0, 0, 1), 0.6));
  for (const bool floorFirst : {false, true}) {
    for (const bool nested : {false, true}) {
      SCOPED_TRACE(::testing::Message() << (floorFirst ? "floor first" : "floor second")
                                        << (nested ? ", nested" : ""));
      BulletWorld W(btVector3(0, 0, -9.81));
      auto addFloor = [&] {
        return W.add(new btBoxShape(btVector3(1, 1, 0.1)), 0.0, pose(btVector3(0.1, 0.2, -0.1)));
      };
      if (floorFirst) addFloor();
      btCompoundShape inner;
      inner.addChildShape(X_CK, &tetra);
      auto* compound = new btCompoundShape();
      // Nested: the inner compound holds the tetrahedron, posed by the identity.
      if (nested)
        compound->addChildShape(pose(btVector3(0, 0, 0)), &inner);
      else
        compound->addChildShape(X_CK, &tetra);
      btRigidBody* body = W.add(compound, 1.0, pose(btVector3(0.3, 0.2, 0.05)));
      if (!floorFirst) addFloor();
      auto cw = install(W.world(), elasticDef());
      for (int i = 0; i < 3000; ++i) W.world().stepSimulation(1e-3, 0, 1e-3);
      EXPECT_EQ(cw->ledger().contacts, 0);  // no volume pair
      // It rests on the tetrahedron's base, inflated by Bullet's margin.
      EXPECT_NEAR(body->getWorldTransform().getOrigin().z(), tetra.getMargin() - 0.03, 2e-3);
      EXPECT_LT(body->getLinearVelocity().length(), 1e-2);
      int points = 0;
      btDispatcher* d = W.world().getDispatcher();
      for (int m = 0; m < d->getNumManifolds(); ++m) {
        const btPersistentManifold* mf = d->getManifoldByIndexInternal(m);
        for (int k = 0; k < mf->getNumContacts(); ++k) {
          const btManifoldPoint& pt = mf->getContactPoint(k);
          const btVector3 a = mf->getBody0()->getWorldTransform() * pt.m_localPointA;
          const btVector3 b = mf->getBody1()->getWorldTransform() * pt.m_localPointB;
          EXPECT_LT((a - pt.getPositionWorldOnA()).length(), 1e-4);  // it moved since
          EXPECT_LT((b - pt.getPositionWorldOnB()).length(), 1e-4);
          ++points;
        }
      }
      EXPECT_GE(points, 3);  // a face resting: several points
    }
  }
}

// Bullet's broadphase pads each AABB by gContactBreakingThreshold (0.02) and frees a pair's
// algorithm once the padded AABBs part. A coarse tessellation of a large cylinder (radius 2,
// tolerance 5 %: its polygon's vertices up to 0.11 beyond the circle) reaches farther than
// that, and the installed world's broadphase pads the cylinder's AABB by the difference
// (padded_broadphase.h). Regression: without it the pair began and ended while the polyhedra
// overlapped, and the energy errors were 2.9e-4 (the cylinder) and 2.8 (the ball, which
// arrived deep in the polyhedron). Cases, each padded by a different path:
//   the cylinder bouncing on a floor (every step's AABB update);
//   a ball bouncing on a static cylinder whose AABB Bullet sets once (setForceUpdateAllAabbs
//   false), the cylinder added before install (install's refresh), after it (its proxy, and
//   the refresh after its shape is built), after a step with a shape already built (its
//   proxy alone), and flagged for volume contact only after install (the refresh after a
//   flag).
// Once the handle is gone, Bullet's own AABBs are back.
TEST(Broadphase, PolyhedraReachingBeyondBulletsPaddingKeepTheirPairs) {
  const btScalar t = gContactBreakingThreshold;
  const btQuaternion onSide(btVector3(0, 1, 0), SIMD_HALF_PI);
  // How far a body's proxy AABB reaches beyond its shape's, at the least.
  auto padding = [](const btCollisionObject* o) {
    btVector3 lo, hi;
    o->getCollisionShape()->getAabb(o->getWorldTransform(), lo, hi);
    const btBroadphaseProxy* p = o->getBroadphaseHandle();
    const btVector3 below = lo - p->m_aabbMin, above = p->m_aabbMax - hi;
    return std::min({below.x(), below.y(), below.z(), above.x(), above.y(), above.z()});
  };
  enum class Case { CylinderFalls, BeforeInstall, AfterInstall, SharedShapeAfterInstall, FlaggedAfterInstall };
  struct Run {
    double energyError;
    std::vector<std::string> warnings;
  };
  auto run = [&](Case k, double tolerance) {
    BulletWorld W;
    const bool falls = k == Case::CylinderFalls;
    if (!falls) W.world().setForceUpdateAllAabbs(false);
    auto* shape = new btCylinderShapeZ(btVector3(2, 2, 1));
    auto cylinder = [&](btCollisionShape* s, const btVector3& at) {
      return W.add(s, falls ? 1.0 : 0.0, pose(at, onSide), btVector3(0, 0, falls ? -0.3 : 0.0));
    };
    const btVector3 origin(0.01, -0.02, falls ? 2.2 : 0.0);
    btRigidBody* c = nullptr;
    std::unique_ptr<btRigidBody> shared;  // a second body of the first cylinder's shape
    if (k == Case::SharedShapeAfterInstall) {
      cylinder(shape, btVector3(8, 0, 0));  // far away: only its shape is used
    } else if (k != Case::AfterInstall) {
      c = cylinder(shape, origin);
    }
    btRigidBody* mover = c;
    if (falls)
      W.add(new btBoxShape(btVector3(5, 5, 0.1)), 0.0, pose(btVector3(0, 0, -0.1)));
    else
      mover = W.add(new btSphereShape(0.2), 1.0, pose(btVector3(0.01, 0.0, 2.4)),
                    btVector3(0, 0, -0.3));
    WorldContactDef def = elasticDef(powerPotential(falls ? 3e2 : 3e5, 2.0));
    def.tessellationTolerance = tolerance;
    if (k == Case::FlaggedAfterInstall) def.selection = PairSelection::Flagged;
    auto cw = install(W.world(), def);
    if (k == Case::AfterInstall) c = cylinder(shape, origin);
    if (k == Case::SharedShapeAfterInstall) {
      // After a step, so that install's refresh is spent: the new proxy is on its own.
      W.world().stepSimulation(1e-4, 0, 1e-4);
      btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shape);
      info.m_startWorldTransform = pose(origin, onSide);
      shared = std::make_unique<btRigidBody>(info);
      W.world().addRigidBody(shared.get());
      c = shared.get();
    }
    if (k == Case::FlaggedAfterInstall) {
      EXPECT_NEAR(padding(c), t, 1e-12) << "not flagged: Bullet's padding";
      cw->setVolumeContact(c, true);
      cw->setVolumeContact(mover, true);
    }
    mover->setActivationState(DISABLE_DEACTIVATION);
    double E0 = -1;
    int steps = 0;
    for (int i = 0; i < 16000; ++i) {
      W.world().stepSimulation(1e-4, 0, 1e-4);
      if (E0 < 0) E0 = cw->ledger().total();
      steps += cw->ledger().contacts > 0;
    }
    EXPECT_GT(steps, 100);
    EXPECT_EQ(cw->ledger().contacts, 0);
    EXPECT_GT(mover->getLinearVelocity().z(), 0.2) << "bounced";
    // The polyhedron reaches 0.108 at 5 %: Bullet's 0.02 and at least 0.08 more.
    if (tolerance > 0.01) {
      EXPECT_GT(padding(c), t + 0.08);
    }
    const Run r{std::abs(cw->ledger().total() - E0) / E0, cw->warnings()};
    cw.reset();
    EXPECT_NEAR(padding(c), t, 1e-12) << "Bullet's own padding once uninstalled";
    if (shared) W.world().removeRigidBody(shared.get());
    return r;
  };
  for (const Case k : {Case::CylinderFalls, Case::BeforeInstall, Case::AfterInstall,
                       Case::SharedShapeAfterInstall, Case::FlaggedAfterInstall}) {
    for (const double tolerance : {0.005, 0.05}) {
      SCOPED_TRACE(::testing::Message() << "case " << int(k) << ", tolerance " << tolerance);
      const Run r = run(k, tolerance);
      EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
      EXPECT_LT(r.energyError, 1e-9);
    }
  }
}

// One installation per world: a second is refused, and the first keeps working.
TEST(Install, ASecondInstallIsRefused) {
  BulletWorld W;
  W.addBox(btVector3(0.1, 0.1, 0.1), 1.0, pose(btVector3(0, 0, 0.5)));
  auto cw = install(W.world(), elasticDef());
  try {
    auto again = install(W.world(), elasticDef());
    ADD_FAILURE() << "a second install was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("already has volume contact installed"),
              std::string::npos)
        << e.what();
  }
  W.world().stepSimulation(1e-4, 0, 1e-4);
  EXPECT_EQ(cw->ledger().step, 1);
}

// Planar bodies (2D model): a square dropped on a static square bounces elastically and
// keeps its energy; motion stays in the plane.
TEST(Planar, SquareOnSquareConservesEnergy) {
  BulletWorld W(btVector3(0, -9.81, 0));
  btRigidBody* floor = W.add(new btBox2dShape(btVector3(1.0, 0.1, 0.1)), 0.0, pose(btVector3(0, -0.1, 0)));
  (void)floor;
  btRigidBody* sq = W.add(new btBox2dShape(btVector3(kHalf, kHalf, kHalf)), 1.0,
                          pose(btVector3(0, 0.3, 0), btQuaternion(btVector3(0, 0, 1), 0.4)), btVector3(0, 0, 0),
                          btVector3(0, 0, 2));
  sq->setLinearFactor(btVector3(1, 1, 0));
  sq->setAngularFactor(btVector3(0, 0, 1));
  sq->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = elasticDef(powerPotential(1e8, 2.0));  // area potential: kn per m²
  auto cw = install(W.world(), def);
  double E0 = -1, maxErr = 0;
  int contacts = 0;
  for (int i = 0; i < 20000; ++i) {
    W.world().stepSimulation(5e-5, 0, 5e-5);
    const EnergyLedger L = cw->ledger();
    if (E0 < 0) E0 = L.total();
    contacts += L.contacts;
    maxErr = std::max(maxErr, std::abs(L.total() - E0) / E0);
  }
  EXPECT_GT(contacts, 0);
  EXPECT_LT(maxErr, 0.01);
  EXPECT_EQ(sq->getWorldTransform().getOrigin().z(), 0.0);
}

// ---------------------------------------------------------------------------------------
// The penetration baseline through the same force stage

// F = kn d at Bullet's contact points: a box lands on a plane and rests at the depth where its
// N manifold points carry its weight, N kn d = m g (the point count sets the stiffness: the
// heuristic the volume model replaces), with no manifold points for the solver.
TEST(PenetrationMethod, BoxRestsAtItsStaticDepth) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0.02, 0, kHalf + 0.01)));
  box->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = defaultWorldContactDef();
  def.method = ContactMethod::Penetration;
  def.penetrationKn = 1e6;
  def.restitution = 0.3;
  def.friction = 0.5;
  auto cw = install(W.world(), def);
  for (int i = 0; i < 20000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  EXPECT_EQ(cw->ledger().contacts, 1);
  EXPECT_GE(cw->contacts().size(), 3u);  // the manifold's points
  const double depth = kHalf - box->getWorldTransform().getOrigin().z();
  const double N = static_cast<double>(cw->contacts().size());
  EXPECT_NEAR(depth, 9.81 / (N * 1e6), 0.05 * 9.81 / (N * 1e6));
  EXPECT_LT(box->getLinearVelocity().length(), 1e-3);
  EXPECT_GT(cw->ledger().dissipated, 0.0);
  for (int m = 0; m < W.world().getDispatcher()->getNumManifolds(); ++m)
    EXPECT_EQ(W.world().getDispatcher()->getManifoldByIndexInternal(m)->getNumContacts(), 0);
}

// ---------------------------------------------------------------------------------------
// Install, uninstall, selection, bad input

TEST(Install, UninstallRestoresBulletContacts) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf)));
  btConstraintSolver* original = W.world().getConstraintSolver();
  auto points = [&] {
    int n = 0;
    for (int m = 0; m < W.world().getDispatcher()->getNumManifolds(); ++m)
      n += W.world().getDispatcher()->getManifoldByIndexInternal(m)->getNumContacts();
    return n;
  };
  for (int i = 0; i < 10; ++i) W.world().stepSimulation(1e-3, 0, 1e-3);
  EXPECT_GT(points(), 0);  // Bullet's own contact
  {
    auto cw = install(W.world(), elasticDef());
    EXPECT_NE(W.world().getConstraintSolver(), original);
    for (int i = 0; i < 10; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
    EXPECT_EQ(points(), 0);  // no manifold points: the volume model carries the box
    EXPECT_EQ(cw->ledger().contacts, 1);
    EXPECT_LE(cw->pairStateBytes(), 1024u);
  }
  EXPECT_EQ(W.world().getConstraintSolver(), original);
  for (int i = 0; i < 10; ++i) W.world().stepSimulation(1e-3, 0, 1e-3);
  EXPECT_GT(points(), 0);
  EXPECT_NEAR(box->getWorldTransform().getOrigin().z(), kHalf, 1e-2);
}

TEST(Install, SelectionByFlagAndFilter) {
  for (PairSelection sel : {PairSelection::Flagged, PairSelection::Filter}) {
    BulletWorld W(btVector3(0, 0, -9.81));
    btRigidBody* plane = W.addPlane(btVector3(0, 0, 1), 0.0);
    btRigidBody* a = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf)));
    btRigidBody* b = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(1, 0, kHalf)));
    WorldContactDef def = elasticDef();
    def.selection = sel;
    def.filter = [a](const btCollisionObject* x, const btCollisionObject* y) { return x == a || y == a; };
    auto cw = install(W.world(), def);
    if (sel == PairSelection::Flagged) {
      cw->setVolumeContact(plane, true);
      cw->setVolumeContact(a, true);
    }
    for (int i = 0; i < 20; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
    // a-plane by volume contact, b-plane by Bullet's manifold.
    EXPECT_EQ(cw->ledger().contacts, 1);
    int points = 0;
    for (int m = 0; m < W.world().getDispatcher()->getNumManifolds(); ++m) {
      const btPersistentManifold* pm = W.world().getDispatcher()->getManifoldByIndexInternal(m);
      if (pm->getNumContacts() > 0) {
        EXPECT_TRUE(pm->getBody0() == b || pm->getBody1() == b);
        ++points;
      }
    }
    EXPECT_GT(points, 0);
  }
}

TEST(Install, BadDefinitionsAreRefusedByName) {
  auto refusal = [](const WorldContactDef& d) {
    BulletWorld W;
    try {
      install(W.world(), d);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  WorldContactDef d = defaultWorldContactDef();
  EXPECT_EQ(refusal(d), "accepted");
  d.potential.kn = -1;
  EXPECT_NE(refusal(d).find("def.potential.kn"), std::string::npos);
  d = defaultWorldContactDef();
  d.restitution = 1.5;
  EXPECT_NE(refusal(d).find("def.restitution"), std::string::npos);
  d.restitution = NAN;
  EXPECT_NE(refusal(d).find("def.restitution"), std::string::npos);
  d = defaultWorldContactDef();
  d.friction = -0.1;
  EXPECT_NE(refusal(d).find("def.friction"), std::string::npos);
  d = defaultWorldContactDef();
  d.selection = PairSelection::Filter;
  EXPECT_NE(refusal(d).find("def.filter"), std::string::npos);
  d = defaultWorldContactDef();
  d.method = ContactMethod::Penetration;
  d.penetrationExponent = 0.5;
  EXPECT_NE(refusal(d).find("def.penetrationExponent"), std::string::npos);
  // A degenerate hull in the world is refused at install, naming the object.
  BulletWorld W;
  auto* flat = new btConvexHullShape();
  for (const btVector3& p : {btVector3(0, 0, 0), btVector3(1, 0, 0), btVector3(0, 1, 0), btVector3(1, 1, 0)})
    flat->addPoint(p);
  W.add(flat, 1.0, pose(btVector3(0, 0, 0)));
  try {
    install(W.world(), defaultWorldContactDef());
    ADD_FAILURE() << "a flat hull was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("collision object 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no volume"), std::string::npos) << e.what();
  }
  // Bad materials.
  BulletWorld W2;
  auto cw = install(W2.world(), defaultWorldContactDef());
  EXPECT_THROW(cw->setMaterial(nullptr, Material{0.5, 2.0}), InvalidInput);
}

// Scaling a hull after install rebuilds its polyhedron: a cube hull resting on a plane, lifted,
// scaled by 2 along z and dropped, comes to rest twice as high.
TEST(Install, LocalScalingIsFollowed) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  auto* cube = new btConvexHullShape();
  for (int i = 0; i < 8; ++i) cube->addPoint(btVector3((i & 1) ? kHalf : -kHalf, (i & 2) ? kHalf : -kHalf, (i & 4) ? kHalf : -kHalf));
  btRigidBody* b = W.add(cube, 1.0, pose(btVector3(0, 0, kHalf)));
  b->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
  def.restitution = 0.2;
  auto cw = install(W.world(), def);
  for (int i = 0; i < 2000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  EXPECT_NEAR(b->getWorldTransform().getOrigin().z(), kHalf, 1e-4);
  b->setWorldTransform(pose(btVector3(0, 0, 0.3)));
  b->setLinearVelocity(btVector3(0, 0, 0));
  cube->setLocalScaling(btVector3(1, 1, 2));
  W.world().updateSingleAabb(b);
  for (int i = 0; i < 20000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  EXPECT_NEAR(b->getWorldTransform().getOrigin().z(), 2 * kHalf, 1e-3);
}

// Regression: sensors (no contact response) were pushed like solids.
TEST(Install, NoContactResponseBodiesGetNoForce) {
  BulletWorld W;
  btRigidBody* a = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, 0)));
  btRigidBody* sensor = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0.05, 0.02, 0.03)));
  sensor->setCollisionFlags(sensor->getCollisionFlags() | btCollisionObject::CF_NO_CONTACT_RESPONSE);
  auto cw = install(W.world(), elasticDef());
  for (int i = 0; i < 10; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  EXPECT_EQ(a->getLinearVelocity().length(), 0.0);
  EXPECT_EQ(sensor->getLinearVelocity().length(), 0.0);
  EXPECT_EQ(cw->ledger().contacts, 0);
}

// Regression: a kinematic body pushing into a sleeping one did not wake it (kinematic bodies
// merge no islands, and Bullet wakes through manifolds, which volume contact does not make).
TEST(Sleeping, KinematicPusherWakesASleepingBody) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf)));
  btRigidBody* pusher = W.addBox(btVector3(kHalf, kHalf, kHalf), 0.0, pose(btVector3(-0.25, 0, kHalf + 0.01)));
  pusher->setCollisionFlags(pusher->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
  pusher->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = elasticDef(powerPotential(6.1e9, 2.0));
  def.restitution = 0.2;
  def.friction = 0.3;
  auto cw = install(W.world(), def);
  for (int i = 0; i < 30000 && box->getActivationState() != ISLAND_SLEEPING; ++i)
    W.world().stepSimulation(1e-4, 0, 1e-4);
  ASSERT_EQ(box->getActivationState(), ISLAND_SLEEPING);
  for (int i = 0; i < 2000; ++i) {  // the pusher moves +x at 0.5 m/s
    btTransform X = pusher->getWorldTransform();
    X.setOrigin(X.getOrigin() + btVector3(0.5e-4, 0, 0));
    pusher->getMotionState()->setWorldTransform(X);
    pusher->setWorldTransform(X);
    W.world().stepSimulation(1e-4, 0, 1e-4);
  }
  EXPECT_NE(box->getActivationState(), ISLAND_SLEEPING);
  EXPECT_GT(box->getWorldTransform().getOrigin().x(), 0.02);
}

// Regression: a pair recorded by a user's own collision pass and found apart by the step's
// pass kept its stale record and got a phantom force.
TEST(ForceStage, SecondDispatchReplacesTheRecord) {
  BulletWorld W;
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf - 0.001)));
  box->setActivationState(DISABLE_DEACTIVATION);
  auto cw = install(W.world(), elasticDef());
  W.world().performDiscreteCollisionDetection();  // records the overlapping pair
  box->setWorldTransform(pose(btVector3(0, 0, 0.9)));
  W.world().updateSingleAabb(box);
  W.world().stepSimulation(1e-4, 0, 1e-4);
  EXPECT_EQ(box->getLinearVelocity().length(), 0.0);
  EXPECT_EQ(cw->ledger().contacts, 0);
}

// A shape added after install that cannot be built is skipped with a warning, not thrown
// mid-step, and the step stays finite.
TEST(Install, BadShapeMidRunWarnsAndSkips) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  auto cw = install(W.world(), elasticDef());
  auto* flat = new btConvexHullShape();
  for (const btVector3& p : {btVector3(0, 0, 0), btVector3(0.1, 0, 0), btVector3(0, 0.1, 0), btVector3(0.1, 0.1, 0)})
    flat->addPoint(p);
  btRigidBody* b = W.add(flat, 1.0, pose(btVector3(0, 0, 0.05)));
  for (int i = 0; i < 100; ++i) W.world().stepSimulation(1e-3, 0, 1e-3);
  ASSERT_EQ(cw->warnings().size(), 1u);
  EXPECT_NE(cw->warnings()[0].find("no volume"), std::string::npos);
  // It names the body (regression: only the shape's values were given).
  EXPECT_EQ(cw->warnings()[0].rfind("collision object 1: ", 0), 0u) << cw->warnings()[0];
  EXPECT_TRUE(std::isfinite(b->getWorldTransform().getOrigin().z()));
}

// Points edited in place, then recalcLocalAabb (as Bullet's broadphase needs): the
// polyhedron is made again. Regression: only a change of the first point was noticed.
TEST(Install, HullPointsEditedInPlaceAreNoticed) {
  BulletWorld W;
  auto* hull = new btConvexHullShape();
  for (int i = 0; i < 8; ++i)
    hull->addPoint(btVector3((i & 1) ? kHalf : -kHalf, (i & 2) ? kHalf : -kHalf, (i & 4) ? kHalf : -kHalf));
  W.addBox(btVector3(kHalf, kHalf, kHalf), 0.0, pose(btVector3(0, 0, 0)));
  btRigidBody* b = W.add(hull, 1.0, pose(btVector3(0, 0, 2 * kHalf + 0.02)));
  b->setActivationState(DISABLE_DEACTIVATION);
  auto cw = install(W.world(), elasticDef());
  W.world().stepSimulation(1e-5, 0);
  EXPECT_EQ(cw->ledger().contacts, 0);
  // Three bottom corners (points 1, 2, 3; the first point stays) pushed 0.03 down, into the box.
  for (int i = 1; i < 4; ++i) hull->getUnscaledPoints()[i].setZ(-kHalf - 0.03);
  hull->recalcLocalAabb();
  W.world().updateSingleAabb(b);
  W.world().stepSimulation(1e-5, 0);
  EXPECT_EQ(cw->ledger().contacts, 1);
}

}  // namespace
}  // namespace bullet_ext
