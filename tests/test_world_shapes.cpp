// Spheres in a btDiscreteDynamicsWorld: elastic collisions conserve energy and momentum under
// both sphere models, forces pass through the centres (no spin is made), resting depths match
// the laws, restitution is calibrated for curved contacts, and per-body model overrides.
#include <bullet_ext/mesh_solid.h>
#include <bullet_ext/sphere.h>
#include <bullet_ext/world.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>

#include "testing/bullet_world.h"

namespace bullet_ext {
namespace {

using testing::BulletWorld;
using testing::pose;

constexpr double kPi = 3.14159265358979323846;

WorldContactDef sphereDef(SphereModel model) {
  WorldContactDef def = defaultWorldContactDef();
  def.sphereModel = model;
  def.potential = powerPotential(5e11, 2.0);  // lens/cap: F ≈ kn (πR d²)(2πR d)
  def.penetrationKn = 2e7;                     // §3 Hertz: F = kn d^1.5
  def.penetrationExponent = 1.5;
  def.restitution = 1.0;
  def.friction = 0.0;
  return def;
}

btRigidBody* addSphere(BulletWorld& W, double r, double m, const btVector3& p, const btVector3& v,
                       const btVector3& w = btVector3(0, 0, 0)) {
  btRigidBody* b = W.add(new btSphereShape(r), m, pose(p), v, w);
  b->setActivationState(DISABLE_DEACTIVATION);
  return b;
}

// Three spheres of different sizes and masses meet off centre, spinning; no gravity.
TEST(ElasticSpheres, EnergyMomentumAndNoSpinChange) {
  for (SphereModel model : {SphereModel::Volume, SphereModel::Penetration}) {
    BulletWorld W;
    btRigidBody* a = addSphere(W, 0.1, 1.0, btVector3(0, 0, 0), btVector3(0.5, 0, 0), btVector3(0, 3, 1));
    btRigidBody* b = addSphere(W, 1.0 / 15, 0.4, btVector3(0.3, 0.06, -0.02), btVector3(-0.7, 0, 0.1),
                               btVector3(2, 0, -4));
    btRigidBody* c = addSphere(W, 0.13, 2.2, btVector3(0.15, -0.3, 0.01), btVector3(0, 0.6, 0));
    auto cw = install(W.world(), sphereDef(model));
    const btVector3 p0 = W.momentum(), L0 = W.angularMomentum();
    const btVector3 wa = a->getAngularVelocity(), wb = b->getAngularVelocity(), wc = c->getAngularVelocity();
    double E0 = -1, maxErr = 0;
    int contactSteps = 0;
    const double dt = 2e-5;
    for (int i = 0; i < 40000; ++i) {
      W.world().stepSimulation(dt, 0, dt);
      const EnergyLedger e = cw->ledger();
      if (E0 < 0) E0 = e.total();
      maxErr = std::max(maxErr, std::abs(e.total() - E0) / E0);
      contactSteps += e.contacts > 0 ? 1 : 0;
    }
    const char* name = model == SphereModel::Volume ? "volume" : "penetration";
    EXPECT_GT(contactSteps, 50) << name;
    EXPECT_EQ(cw->ledger().contacts, 0) << name << ": separated at the end";
    EXPECT_LT(maxErr, 5e-3) << name;
    EXPECT_LT((W.momentum() - p0).length(), 1e-12 * p0.length()) << name;
    EXPECT_LT((W.angularMomentum() - L0).length(), 1e-11 * L0.length()) << name;
    // Frictionless spheres: every force passes through the centres, spins never change.
    EXPECT_LT((a->getAngularVelocity() - wa).length(), 1e-12) << name;
    EXPECT_LT((b->getAngularVelocity() - wb).length(), 1e-12) << name;
    EXPECT_LT((c->getAngularVelocity() - wc).length(), 1e-12) << name;
    // Both bodies were hit.
    EXPECT_GT((a->getLinearVelocity() - btVector3(0.5, 0, 0)).length(), 0.05) << name;
    RecordProperty(std::string("energy_error_") + name, std::to_string(maxErr));
  }
}

// Elastic collisions of each tessellated shape kind (cylinder, capsule, cone, ellipsoid as a
// one-ball btMultiSphereShape, a two-ball multi-sphere) against each other and a sphere:
// energy back after separation, linear momentum to round-off.
TEST(ElasticSmoothShapes, EnergyAndMomentum) {
  auto cylinder = [] { return new btCylinderShapeZ(btVector3(0.08, 0.08, 0.1)); };
  auto capsule = [] { return new btCapsuleShape(0.06, 0.12); };
  auto cone = [] { return new btConeShapeX(0.08, 0.2); };
  auto ellipsoid = [] {
    const btVector3 c(0, 0, 0);
    const btScalar r = 0.1;
    auto* m = new btMultiSphereShape(&c, &r, 1);
    m->setLocalScaling(btVector3(1.0, 0.7, 0.5));
    return m;
  };
  auto twoBalls = [] {
    const btVector3 c[2] = {btVector3(-0.05, 0, 0), btVector3(0.06, 0.01, 0)};
    const btScalar r[2] = {0.07, 0.05};
    return new btMultiSphereShape(c, r, 2);
  };
  auto sphere = [] { return new btSphereShape(0.09); };
  struct Pair {
    const char* name;
    std::function<btCollisionShape*()> a, b;
  } pairs[] = {{"cylinder-capsule", cylinder, capsule}, {"cone-ellipsoid", cone, ellipsoid},
               {"multisphere-sphere", twoBalls, sphere}, {"capsule-cone", capsule, cone}};
  for (const Pair& pr : pairs) {
    BulletWorld W;
    btRigidBody* a = W.add(pr.a(), 1.0, pose(btVector3(0, 0, 0), btQuaternion(btVector3(1, 2, 0.5).normalized(), 0.7)),
                           btVector3(0.5, 0, 0), btVector3(0, 2, 1));
    btRigidBody* b = W.add(pr.b(), 0.8, pose(btVector3(0.32, 0.03, -0.02), btQuaternion(btVector3(0, 1, 1).normalized(), 0.4)),
                           btVector3(-0.6, 0, 0), btVector3(1, 0, -2));
    a->setActivationState(DISABLE_DEACTIVATION);
    b->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = sphereDef(SphereModel::Volume);
    def.potential = powerPotential(2e10, 2.0);
    def.tessellationTolerance = 5e-3;
    auto cw = install(W.world(), def);
    const btVector3 p0 = W.momentum();
    double E0 = -1, maxErr = 0;
    int contactSteps = 0;
    for (int i = 0; i < 20000; ++i) {
      W.world().stepSimulation(2e-5, 0, 2e-5);
      const EnergyLedger e = cw->ledger();
      if (E0 < 0) E0 = e.total();
      maxErr = std::max(maxErr, std::abs(e.total() - E0) / E0);
      contactSteps += e.contacts > 0 ? 1 : 0;
    }
    EXPECT_GT(contactSteps, 20) << pr.name;
    EXPECT_EQ(cw->ledger().contacts, 0) << pr.name;
    EXPECT_LT(maxErr, 1e-2) << pr.name;
    EXPECT_LT((W.momentum() - p0).length(), 1e-12 * p0.length()) << pr.name;
    EXPECT_TRUE(cw->warnings().empty()) << pr.name << ": " << (cw->warnings().empty() ? "" : cw->warnings()[0]);
    RecordProperty(std::string("energy_error_") + pr.name, std::to_string(maxErr));
  }
}

// A box resting across the shared edge of a flat two-triangle ground mesh sinks exactly as
// deep as on a plane: the mesh is one solid, its two triangles give one overlap, not two
// (per-triangle contacts would double the force over the edge). Regression for mesh walls.
TEST(MeshGround, OneOverlapAcrossTriangleEdges) {
  auto restingDepth = [](bool mesh) {
    std::unique_ptr<btTriangleMesh> tm;  // outlives the world and its shape
    BulletWorld W(btVector3(0, 0, -9.81));
    if (mesh) {
      tm = std::make_unique<btTriangleMesh>();
      tm->addTriangle(btVector3(-2, -2, 0), btVector3(2, -2, 0), btVector3(2, 2, 0));
      tm->addTriangle(btVector3(-2, -2, 0), btVector3(2, 2, 0), btVector3(-2, 2, 0));
      W.add(new btBvhTriangleMeshShape(tm.get(), true), 0.0, pose(btVector3(0, 0, 0)));
    } else {
      W.addPlane(btVector3(0, 0, 1), 0.0);
    }
    // The box straddles the diagonal edge x = y, turned so both triangles hold it; the ball
    // sits on the same edge.
    btRigidBody* box = W.addBox(btVector3(0.1, 0.1, 0.1), 1.0,
                                pose(btVector3(0.03, -0.02, 0.1), btQuaternion(btVector3(0, 0, 1), 0.3)));
    box->setActivationState(DISABLE_DEACTIVATION);
    btRigidBody* ball = W.add(new btSphereShape(0.1), 1.0, pose(btVector3(-0.7, -0.7, 0.1)));
    ball->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = defaultWorldContactDef();
    def.potential = powerPotential(6e8, 2.0);
    def.restitution = 0.2;
    auto cw = install(W.world(), def);
    for (int i = 0; i < 5000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
    EXPECT_TRUE(cw->warnings().empty());
    EXPECT_EQ(cw->ledger().contacts, 2);
    return std::make_pair(0.1 - box->getWorldTransform().getOrigin().z(),
                          0.1 - ball->getWorldTransform().getOrigin().z());
  };
  const auto onPlane = restingDepth(false), onMesh = restingDepth(true);
  EXPECT_GT(onPlane.first, 0.0);
  EXPECT_GT(onPlane.second, 0.0);
  EXPECT_NEAR(onMesh.first, onPlane.first, 1e-6 * onPlane.first);
  EXPECT_NEAR(onMesh.second, onPlane.second, 1e-6 * onPlane.second);
}

// Regression: a box corner that has just touched a mesh (depth 1e-6 of its size, so almost
// none of its surface lies inside) was reported as contained, with no force, for a step.
TEST(MeshGround, JustTouchingCornerIsNotContained) {
  TriangleMesh tm;
  tm.vertices = {{-2, -2, 0}, {2, -2, 0}, {2, 2, 0}, {-2, 2, 0}};
  tm.triangles = {{0, 1, 2}, {0, 2, 3}};
  const MeshSolid M = makeMeshSolid(tm);
  const ConvexPolyhedron box = makeBox(Vec3::Constant(0.08));
  // Corner first: the box turned so that its lowest vertex points down.
  const Mat3 R = (Eigen::AngleAxisd(0.6155, Vec3::UnitX()) * Eigen::AngleAxisd(M_PI / 4, Vec3::UnitY())).toRotationMatrix();
  double lowest = 0;
  for (const Vec3& v : box.vertices) lowest = std::min(lowest, (R * v).z());
  for (double depth : {1e-7, 1e-6, 1e-3}) {
    const Overlap3 o = computeOverlapMesh3(box, M, Pose3(R, Vec3(0.1, -0.2, -lowest - depth)));
    ASSERT_TRUE(o.overlapping) << depth;
    EXPECT_FALSE(o.contained) << depth;
    EXPECT_GT(o.S_B.norm(), 0.0) << depth;
  }
}

// A sphere rolled across a ridge edge of a height field (two planes meeting at 170°): the
// force never jumps and never exceeds the larger single-plane force (no doubling at the edge).
TEST(MeshGround, SphereAcrossARidgeIsSmooth) {
  TriangleMesh tm;
  const double s = std::tan(5.0 * M_PI / 180);
  tm.vertices = {{-2, -1, -2 * s}, {0, -1, 0}, {2, -1, -2 * s}, {-2, 1, -2 * s}, {0, 1, 0}, {2, 1, -2 * s}};
  tm.triangles = {{0, 1, 4}, {0, 4, 3}, {1, 2, 5}, {1, 5, 4}};
  const MeshSolid M = makeMeshSolid(tm);
  const double R = 0.2, depth = 0.01;
  double prev = -1, worstJump = 0, worstExcess = 0;
  for (int i = 0; i <= 400; ++i) {
    const double x = -0.2 + 0.4 * i / 400.0;
    // The centre at the offset surface's height: R - depth above the nearer plane.
    const double z = -std::abs(x) * s + (R - depth) / std::cos(5.0 * M_PI / 180);
    const Overlap3 o = computeOverlapSphereMesh3(R, M, Pose3(Mat3::Identity(), Vec3(x, 0.1, z)));
    ASSERT_TRUE(o.overlapping) << x;
    const double F = o.S_B.norm();
    // One plane at this depth: the cap's disk π (2R d - d²).
    const double single = M_PI * (2 * R * depth - depth * depth);
    worstExcess = std::max(worstExcess, F / single - 1);
    if (prev >= 0) worstJump = std::max(worstJump, std::abs(F - prev) / single);
    prev = F;
  }
  EXPECT_LT(worstJump, 0.02);
  EXPECT_LT(worstExcess, 1e-9);
}

// The penetration baseline on smooth shapes takes only a cone's margin off Bullet's depths
// (Bullet's cylinder surface is the geometric one): an upright cylinder rests at m g / (N kn).
TEST(SmoothShapesPenetration, CylinderRestsAtItsStaticDepth) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* c = W.add(new btCylinderShapeZ(btVector3(0.1, 0.1, 0.15)), 1.0, pose(btVector3(0, 0, 0.15)));
  c->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = defaultWorldContactDef();
  def.method = ContactMethod::Penetration;
  def.penetrationKn = 1e6;
  def.restitution = 0.3;
  auto cw = install(W.world(), def);
  for (int i = 0; i < 20000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  const double N = static_cast<double>(cw->contacts().size());
  ASSERT_GE(N, 1.0);
  const double depth = 0.15 - c->getWorldTransform().getOrigin().z();
  EXPECT_NEAR(depth, 9.81 / (N * 1e6), 0.05 * 9.81 / (N * 1e6));
}

// Resting depth on a plane under gravity: §3 kn d^β = m g; the cap's linear potential
// kn π (2R d - d²) = m g.
TEST(SpheresResting, StaticDepthOnAPlane) {
  const double R = 0.1, m = 0.7, g = 9.81;
  for (int k = 0; k < 2; ++k) {
    BulletWorld W(btVector3(0, 0, -g));
    W.addPlane(btVector3(0, 0, 1), 0.0);
    btRigidBody* s = addSphere(W, R, m, btVector3(0.01, 0.02, R), btVector3(0, 0, 0));
    WorldContactDef def = sphereDef(k == 0 ? SphereModel::Penetration : SphereModel::Volume);
    def.restitution = 0.2;
    def.penetrationExponent = 1.0;
    def.penetrationKn = 2e5;
    def.potential = linearPotential(1e6);
    auto cw = install(W.world(), def);
    for (int i = 0; i < 20000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
    const double d = R - s->getWorldTransform().getOrigin().z();
    const double expected = k == 0 ? m * g / 2e5 : R - std::sqrt(R * R - m * g / (kPi * 1e6));
    EXPECT_NEAR(d, expected, 1e-3 * expected) << k;
    EXPECT_LT(s->getLinearVelocity().length(), 1e-4);
    EXPECT_LT(s->getAngularVelocity().length(), 1e-9);
    EXPECT_EQ(cw->ledger().contacts, 1);
  }
}

// A sphere resting on a tilted static box's face and one in the notch between two boxes:
// exact sphere-polyhedron contact, still no spin.
TEST(SpheresResting, OnBoxesWithoutSpin) {
  BulletWorld W(btVector3(0, 0, -9.81));
  const btQuaternion tilt(btVector3(0.3, 1, 0).normalized(), 0.05);
  W.addBox(btVector3(0.5, 0.5, 0.1), 0.0, pose(btVector3(0, 0, -0.1), tilt));
  W.addBox(btVector3(0.2, 0.5, 0.2), 0.0, pose(btVector3(0.9, 0, 0.05)));
  W.addBox(btVector3(0.2, 0.5, 0.2), 0.0, pose(btVector3(1.35, 0, 0.05)));
  btRigidBody* s1 = addSphere(W, 0.05, 0.2, btVector3(0.1, 0.0, 0.06), btVector3(0, 0, 0));
  btRigidBody* s2 = addSphere(W, 0.05, 0.2, btVector3(1.125, 0.0, 0.295), btVector3(0, 0, 0));
  WorldContactDef def = sphereDef(SphereModel::Volume);
  def.restitution = 0.3;
  def.potential = powerPotential(1e14, 2.0);
  auto cw = install(W.world(), def);
  for (int i = 0; i < 10000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  // Frictionless on the tilted face: it slides down the slope, but never spins.
  EXPECT_LT(s1->getAngularVelocity().length(), 1e-9);
  EXPECT_GT(s1->getLinearVelocity().length(), 1e-3);
  // In the notch (gap 0.05 between the boxes' edges) it rests on both edges, centred.
  EXPECT_NEAR(s2->getWorldTransform().getOrigin().x(), 1.125, 1e-6);
  EXPECT_LT(s2->getLinearVelocity().length(), 1e-3);
  EXPECT_NEAR(s2->getWorldTransform().getOrigin().z(), 0.25 + std::sqrt(0.05 * 0.05 - 0.025 * 0.025), 1e-3);
  EXPECT_LT(s2->getAngularVelocity().length(), 1e-9);
  EXPECT_GE(cw->ledger().contacts, 3);
}

// Restitution of curved contacts: a head-on sphere-plane impact rebounds at the requested e
// for both models (ζ is calibrated for F ∝ d^{2m-1} and for F ∝ d^β).
TEST(SpheresResting, RestitutionOfCurvedContacts) {
  for (SphereModel model : {SphereModel::Volume, SphereModel::Penetration}) {
    for (double e : {0.3, 0.7}) {
      BulletWorld W;
      W.addPlane(btVector3(0, 0, 1), 0.0);
      btRigidBody* s = addSphere(W, 0.1, 1.0, btVector3(0, 0, 0.1005), btVector3(0, 0, -1.0));
      WorldContactDef def = sphereDef(model);
      def.restitution = e;
      auto cw = install(W.world(), def);
      for (int i = 0; i < 4000; ++i) W.world().stepSimulation(1e-5, 0, 1e-5);
      EXPECT_EQ(cw->ledger().contacts, 0);
      EXPECT_NEAR(s->getLinearVelocity().z(), e, 0.03) << (model == SphereModel::Volume ? "volume " : "depth ") << e;
    }
  }
}

// Per-body overrides: Bullet's model for one body gives Bullet's rigid contact (manifold
// points, no volume pair); Penetration for one sphere switches its pairs to §3.
TEST(SpheresModels, BodyOverrides) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* rigid = addSphere(W, 0.1, 1.0, btVector3(0, 0, 0.099), btVector3(0, 0, 0));
  btRigidBody* soft = addSphere(W, 0.1, 1.0, btVector3(1, 0, 0.1), btVector3(0, 0, 0));
  WorldContactDef def = sphereDef(SphereModel::Volume);
  def.restitution = 0.2;
  def.penetrationExponent = 1.0;
  def.penetrationKn = 1e5;
  auto cw = install(W.world(), def);
  cw->setBodyModel(rigid, BodyModel::Bullet);
  cw->setBodyModel(soft, BodyModel::Penetration);
  EXPECT_EQ(cw->bodyModel(rigid), BodyModel::Bullet);
  EXPECT_THROW(install(W.world(), [] {
                 WorldContactDef d = defaultWorldContactDef();
                 d.penetrationKn = -1;
                 d.sphereModel = SphereModel::Penetration;
                 return d;
               }()),
               InvalidInput);
  for (int i = 0; i < 10000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  // The rigid sphere rests on Bullet's contact: at its radius, within Bullet's slop.
  EXPECT_NEAR(rigid->getWorldTransform().getOrigin().z(), 0.1, 5e-3);
  int points = 0;
  for (int m = 0; m < W.world().getDispatcher()->getNumManifolds(); ++m)
    points += W.world().getDispatcher()->getManifoldByIndexInternal(m)->getNumContacts();
  EXPECT_GE(points, 1);
  // The soft one rests at the §3 depth m g / kn.
  EXPECT_NEAR(0.1 - soft->getWorldTransform().getOrigin().z(), 9.81 / 1e5, 1e-6);
  EXPECT_EQ(cw->ledger().contacts, 1);
  // Back to the default: the volume cap's depth.
  cw->setBodyModel(soft, BodyModel::Default);
  for (int i = 0; i < 10000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
  // The cap under φ = kn V²/2: kn V(d) S(d) = m g, V = π d² (R - d/3), S = π (2R d - d²).
  const double d = 0.1 - soft->getWorldTransform().getOrigin().z();
  double lo = 0, hi = 0.05;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    const double F = 5e11 * kPi * mid * mid * (0.1 - mid / 3) * kPi * (0.2 * mid - mid * mid);
    (F < 9.81 ? lo : hi) = mid;
  }
  EXPECT_NEAR(d, lo, 1e-3 * lo);
}

}  // namespace
}  // namespace bullet_ext
