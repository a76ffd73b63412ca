// The Bullet integration's boundary: what the application hands the installed world, and
// what it does to the world afterwards. Each test states what used to go wrong.
#include <bullet_ext/world.h>
#include <gtest/gtest.h>

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <cmath>
#include <memory>
#include <string>

#include "testing/bullet_world.h"

namespace bullet_ext {
namespace {

using testing::BulletWorld;
using testing::pose;

constexpr double kHalf = 0.1;

WorldContactDef elasticDef() {
  WorldContactDef def = defaultWorldContactDef();
  def.potential = powerPotential(6e8, 2.0);
  def.restitution = 1.0;
  def.friction = 0.0;
  return def;
}

std::string allWarnings(const ContactWorld& cw) {
  std::string s;
  for (const std::string& w : cw.warnings()) s += w + "\n";
  return s;
}

// Regression: a null body crashed setVolumeContact and setBodyModel; enumerators out of
// range were accepted.
TEST(WorldApi, NullBodiesAndUnknownEnumeratorsAreRefused) {
  BulletWorld W;
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, 0)));
  auto cw = install(W.world(), elasticDef());
  const auto message = [](auto call) {
    try {
      call();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message([&] { cw->setVolumeContact(nullptr, true); }), "setVolumeContact: the body is null");
  EXPECT_EQ(message([&] { cw->setBodyModel(nullptr, BodyModel::Bullet); }), "setBodyModel: the body is null");
  EXPECT_EQ(message([&] { cw->setMaterial(nullptr, Material{0.5, 0.5}); }), "setMaterial: the body is null");
  EXPECT_NE(message([&] { cw->setBodyModel(box, static_cast<BodyModel>(42)); }).find("not a BodyModel: 42"),
            std::string::npos);
  EXPECT_EQ(message([&] { cw->setBodyModel(box, BodyModel::Penetration); }), "accepted");
  cw.reset();
  WorldContactDef def = elasticDef();
  def.method = static_cast<ContactMethod>(9);
  EXPECT_NE(message([&] { install(W.world(), def); }).find("def.method"), std::string::npos);
  def = elasticDef();
  def.selection = static_cast<PairSelection>(9);
  EXPECT_NE(message([&] { install(W.world(), def); }).find("def.selection"), std::string::npos);
}

// A box-box create function of the application's, wrapping the configuration's default.
struct CountingCreateFunc : btCollisionAlgorithmCreateFunc {
  btCollisionAlgorithmCreateFunc* inner = nullptr;
  int made = 0;
  btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                 const btCollisionObjectWrapper* a,
                                                 const btCollisionObjectWrapper* b) override {
    ++made;
    return inner->CreateCollisionAlgorithm(ci, a, b);
  }
};

// The pairs the volume model does not take get the create function registered before
// install, and uninstall puts it back. Regression: both got the configuration's default.
TEST(WorldApi, TheApplicationsCreateFunctionsAreKeptAndRestored) {
  BulletWorld W;
  auto* dispatcher = static_cast<btCollisionDispatcher*>(W.world().getDispatcher());
  CountingCreateFunc mine;
  mine.inner = dispatcher->getCollisionConfiguration()->getCollisionAlgorithmCreateFunc(
      BOX_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE);
  dispatcher->registerCollisionCreateFunc(BOX_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE, &mine);
  W.addBox(btVector3(kHalf, kHalf, kHalf), 0.0, pose(btVector3(0, 0, 0)));
  btRigidBody* b = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, 0.19)));
  W.world().stepSimulation(1e-3, 0);
  ASSERT_EQ(mine.made, 1);
  {
    WorldContactDef def = elasticDef();
    def.selection = PairSelection::Flagged;  // nothing flagged: no pair takes the volume model
    auto cw = install(W.world(), def);
    W.world().stepSimulation(1e-3, 0);
    EXPECT_EQ(mine.made, 2) << "install drops the pair's algorithm; its own is made again";
    // Flagged bodies do take it.
    cw->setVolumeContact(b, true);
    cw->setVolumeContact(W.world().getCollisionObjectArray()[0], true);
    W.world().stepSimulation(1e-3, 0);
    EXPECT_EQ(mine.made, 2);
    EXPECT_EQ(cw->ledger().contacts, 1);
  }
  W.world().stepSimulation(1e-3, 0);
  EXPECT_EQ(mine.made, 3) << "uninstall drops the pair's algorithm; its own is made again";
}

// Only rigid bodies and plain collision objects take the volume model: the force stage writes
// into btRigidBody. Regression: a multibody's link collider was taken, got no force, and fell
// through the floor.
TEST(WorldApi, MultibodyLinksKeepBulletsContacts) {
  btDefaultCollisionConstructionInfo info;
  info.m_customCollisionAlgorithmMaxElementSize = 512;
  btDefaultCollisionConfiguration config(info);
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  btMultiBodyDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  world.setGravity(btVector3(0, 0, -9.81));
  btStaticPlaneShape planeShape(btVector3(0, 0, 1), 0);
  btRigidBody plane(btRigidBody::btRigidBodyConstructionInfo(0, nullptr, &planeShape));
  world.addRigidBody(&plane);
  btBoxShape boxShape(btVector3(kHalf, kHalf, kHalf));
  btVector3 inertia;
  boxShape.calculateLocalInertia(1, inertia);
  btMultiBody body(0, 1, inertia, false, false);
  body.setBasePos(btVector3(0, 0, kHalf + 0.001));
  body.finalizeMultiDof();
  btMultiBodyLinkCollider collider(&body, -1);
  collider.setCollisionShape(&boxShape);
  collider.setWorldTransform(pose(btVector3(0, 0, kHalf + 0.001)));
  world.addCollisionObject(&collider, 1, -1);
  body.setBaseCollider(&collider);
  world.addMultiBody(&body);
  {
    auto cw = install(world, elasticDef());
    for (int i = 0; i < 3000; ++i) world.stepSimulation(1e-4, 0);
    EXPECT_EQ(cw->ledger().contacts, 0);
    EXPECT_NEAR(body.getBasePos().z(), kHalf, 0.01) << "it rests on Bullet's multibody contact";
  }
  world.removeMultiBody(&body);
  world.removeCollisionObject(&collider);
  world.removeRigidBody(&plane);
}

// A solver set while installed bypasses the force stage: the handle says so, a second install
// is refused, and uninstall keeps the application's solver. Regression: no warning, a second
// install was accepted (the check looked at the solver's type), and destroying both handles
// crashed.
TEST(WorldApi, ASolverReplacedWhileInstalledIsReportedAndKept) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf)));
  btConstraintSolver* original = W.world().getConstraintSolver();
  btBroadphaseInterface* broadphase = W.world().getBroadphase();
  btSequentialImpulseConstraintSolver mine;
  auto cw = install(W.world(), elasticDef());
  W.world().setConstraintSolver(&mine);
  W.world().stepSimulation(1e-4, 0);
  EXPECT_NE(allWarnings(*cw).find("constraint solver was replaced after install"), std::string::npos)
      << allWarnings(*cw);
  EXPECT_THROW(install(W.world(), elasticDef()), InvalidInput);
  cw.reset();
  EXPECT_EQ(W.world().getConstraintSolver(), &mine);
  EXPECT_EQ(W.world().getBroadphase(), broadphase);
  // Installed again on the new solver, and uninstalled: it comes back.
  auto again = install(W.world(), elasticDef());
  again.reset();
  EXPECT_EQ(W.world().getConstraintSolver(), &mine);
  W.world().setConstraintSolver(original);  // the world's own, for its destructor
}

// A body's response flags decide its pairs' algorithm when the pairs are made: a change
// makes them again. Regression: a sensor whose CF_NO_CONTACT_RESPONSE was cleared kept
// Bullet's algorithm and rested on Bullet's impulse contact.
TEST(WorldApi, ClearingTheNoResponseFlagGivesTheVolumeModel) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf - 0.002)));
  box->setActivationState(DISABLE_DEACTIVATION);
  box->setCollisionFlags(box->getCollisionFlags() | btCollisionObject::CF_NO_CONTACT_RESPONSE);
  auto cw = install(W.world(), elasticDef());
  W.world().stepSimulation(1e-4, 0);
  EXPECT_EQ(cw->ledger().contacts, 0) << "a sensor: Bullet's algorithm, no response";
  box->setCollisionFlags(box->getCollisionFlags() & ~btCollisionObject::CF_NO_CONTACT_RESPONSE);
  W.world().stepSimulation(1e-4, 0);
  EXPECT_EQ(cw->ledger().contacts, 1);
  int points = 0;
  for (int i = 0; i < W.world().getDispatcher()->getNumManifolds(); ++i)
    points += W.world().getDispatcher()->getManifoldByIndexInternal(i)->getNumContacts();
  EXPECT_EQ(points, 0) << "no impulse contact of Bullet's";
  // And back: a sensor again has no volume contact.
  box->setCollisionFlags(box->getCollisionFlags() | btCollisionObject::CF_NO_CONTACT_RESPONSE);
  W.world().stepSimulation(1e-4, 0);
  EXPECT_EQ(cw->ledger().contacts, 0);
}

// A body the application gave a NaN velocity: its pairs are skipped and it is named, so its
// neighbour and the ledger stay finite. Regression: the neighbour's state was NaN within 5
// steps, and the ledger's dissipation stayed NaN after the body was removed.
TEST(WorldApi, ANonFiniteBodyDoesNotSpreadToItsNeighbours) {
  BulletWorld W;
  btRigidBody* a = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, 0)));
  btRigidBody* b = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(2 * kHalf - 0.001, 0, 0)));
  a->setActivationState(DISABLE_DEACTIVATION);
  b->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = elasticDef();
  def.restitution = 0.5;
  def.friction = 0.3;
  auto cw = install(W.world(), def);
  W.world().stepSimulation(1e-4, 0);
  ASSERT_EQ(cw->ledger().contacts, 1);
  a->setLinearVelocity(btVector3(NAN, 0, 0));
  for (int i = 0; i < 5; ++i) W.world().stepSimulation(1e-4, 0);
  const btVector3 p = b->getWorldTransform().getOrigin(), v = b->getLinearVelocity();
  EXPECT_TRUE(std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()));
  EXPECT_TRUE(std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()));
  EXPECT_NE(allWarnings(*cw).find("collision object 0 has a non-finite"), std::string::npos)
      << allWarnings(*cw);
  W.world().removeRigidBody(a);
  W.world().stepSimulation(1e-4, 0);
  EXPECT_TRUE(std::isfinite(cw->ledger().total())) << cw->ledger().dissipated;
  W.world().addRigidBody(a);  // the test world removes what it added
  a->setLinearVelocity(btVector3(0, 0, 0));
}

// A pair Bullet no longer dispatches while a body is awake (a fixed constraint disabling its
// collision) holds no energy. Regression: the ledger kept its 1.2 J for good.
TEST(WorldApi, APairNoLongerDispatchedHoldsNoEnergy) {
  BulletWorld W;
  btRigidBody* a = W.addBox(btVector3(kHalf, kHalf, kHalf), 0.0, pose(btVector3(0, 0, 0)));
  btRigidBody* b = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(2 * kHalf - 0.0005, 0, 0)));
  b->setActivationState(DISABLE_DEACTIVATION);
  auto cw = install(W.world(), elasticDef());
  W.world().stepSimulation(1e-5, 0);
  ASSERT_EQ(cw->ledger().contacts, 1);
  ASSERT_GT(cw->ledger().potentialContact, 0.1);
  btFixedConstraint joint(*a, *b, btTransform::getIdentity(),
                          btTransform(btQuaternion::getIdentity(), btVector3(-(2 * kHalf - 0.0005), 0, 0)));
  W.world().addConstraint(&joint, true);
  for (int i = 0; i < 3; ++i) W.world().stepSimulation(1e-5, 0);
  EXPECT_EQ(cw->ledger().contacts, 0);
  EXPECT_EQ(cw->ledger().potentialContact, 0.0);
  W.world().removeConstraint(&joint);
}

// A sleeping pair is not dispatched either, and keeps its energy (the ledger counts it).
TEST(WorldApi, ASleepingPairKeepsItsEnergy) {
  BulletWorld W(btVector3(0, 0, -9.81));
  W.addPlane(btVector3(0, 0, 1), 0.0);
  btRigidBody* box = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, kHalf)));
  WorldContactDef def = elasticDef();
  def.restitution = 0.2;
  auto cw = install(W.world(), def);
  for (int i = 0; i < 40000 && box->isActive(); ++i) W.world().stepSimulation(1e-4, 0);
  ASSERT_FALSE(box->isActive()) << "the box falls asleep";
  const double U = cw->ledger().potentialContact;
  EXPECT_GT(U, 0.0);
  W.world().stepSimulation(1e-4, 0);
  EXPECT_EQ(cw->ledger().potentialContact, U);
}

// A body held in place by zero linear and angular factors damps as an immovable one.
// Regression: the factors were ignored, and restitution 0.2 rebounded at 0.31.
TEST(WorldApi, ZeroFactorsDampLikeAStaticBody) {
  const auto rebound = [](bool factorsZero) {
    BulletWorld W;
    btRigidBody* wall = W.addBox(btVector3(kHalf, kHalf, kHalf), factorsZero ? 1.0 : 0.0,
                                 pose(btVector3(0, 0, 0)));
    if (factorsZero) {
      wall->setLinearFactor(btVector3(0, 0, 0));
      wall->setAngularFactor(btVector3(0, 0, 0));
    }
    btRigidBody* ball = W.addBox(btVector3(kHalf, kHalf, kHalf), 1.0, pose(btVector3(0, 0, 2 * kHalf + 0.01)),
                                 btVector3(0, 0, -1));
    wall->setActivationState(DISABLE_DEACTIVATION);
    ball->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = elasticDef();
    def.restitution = 0.2;
    auto cw = install(W.world(), def);
    bool touched = false;
    for (int i = 0; i < 20000; ++i) {
      W.world().stepSimulation(1e-5, 0);
      touched = touched || cw->ledger().contacts > 0;
      if (touched && cw->ledger().contacts == 0) break;
    }
    return ball->getLinearVelocity().z();
  };
  const double fixed = rebound(false), held = rebound(true);
  EXPECT_NEAR(fixed, 0.2, 0.02);
  EXPECT_NEAR(held, fixed, 1e-3);
}

}  // namespace
}  // namespace bullet_ext
