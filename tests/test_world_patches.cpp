// Adaptive patches in a btDiscreteDynamicsWorld (WorldContactDef::refinePatches): a pair of
// tessellated smooth shapes gets refined polyhedra when it comes within the refinement gap,
// the force of a shallow contact then matches the exact shape where the coarse polyhedron
// misses it, the switches make no energy, and a pair that arrives overlapping keeps the
// coarse polyhedra with a warning.
#include <bullet_ext/bullet_smooth_shapes.h>
#include <bullet_ext/world.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "../bullet_ext/src/overlap3d_paths.h"
#include "testing/bullet_world.h"

namespace bullet_ext {
namespace {

using testing::BulletWorld;
using testing::pose;

constexpr double kR = 0.1;   // cylinder radius
constexpr double kL = 0.15;  // cylinder half length
constexpr double kKn = 1e6;  // linear potential: |F| = kn |S_B|

std::string sci(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", x);
  return text;
}

// Places a body at rest at a pose.
void teleport(btRigidBody* b, const btTransform& X) {
  b->setWorldTransform(X);
  b->setInterpolationWorldTransform(X);
  b->setLinearVelocity(btVector3(0, 0, 0));
  b->setAngularVelocity(btVector3(0, 0, 0));
  b->setInterpolationLinearVelocity(btVector3(0, 0, 0));
  b->setInterpolationAngularVelocity(btVector3(0, 0, 0));
}

// The cylinder's axis along z, spun by `spin` about it, its side `depth` into the plane y = 0.
btTransform lyingPose(double depth, double spin) {
  return pose(btVector3(0.01, kR - depth, -0.02), btQuaternion(btVector3(0, 0, 1), spin));
}

struct PlaneForce {
  double force = 0.0;  // |F| on the cylinder
  bool refined = false;
  int refinedPairs = 0;
  bool cylinderIsA = false;
};

// The ground y ≤ 0: a plane, or the top face of a large static box.
enum class Ground { Plane, Box };

// The force on a cylinder lying `depth` into the ground, after approaching it from
// `approach` above it (one step there, at rest, then moved down). groundFirst: the ground is
// added to the world first (the pair's order follows the order of the bodies).
PlaneForce cylinderOnGround(Ground ground, bool groundFirst, bool patches, double depth, double spin,
                            double approach) {
  BulletWorld W;
  auto addGround = [&] {
    if (ground == Ground::Plane) W.addPlane(btVector3(0, 1, 0), 0);
    else W.addBox(btVector3(0.6, 0.05, 0.6), 0.0, pose(btVector3(0.03, -0.05, 0.01)));
  };
  if (groundFirst) addGround();
  btRigidBody* c = W.add(new btCylinderShapeZ(btVector3(kR, kR, kL)), 1.0, lyingPose(-approach, spin));
  if (!groundFirst) addGround();
  c->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = defaultWorldContactDef();
  def.potential = linearPotential(kKn);
  def.refinePatches = patches;
  def.patchDepth = depth / std::sqrt(kR * kR + kL * kL);
  auto cw = install(W.world(), def);
  W.world().stepSimulation(1e-5, 0, 1e-5);
  EXPECT_EQ(cw->ledger().contacts, 0);
  teleport(c, lyingPose(depth, spin));
  W.world().stepSimulation(1e-5, 0, 1e-5);
  PlaneForce out;
  out.refinedPairs = cw->ledger().refinedPairs;
  if (cw->contacts().size() == 1) {
    out.force = cw->contacts()[0].force_on_A.norm();
    out.refined = cw->contacts()[0].refined;
    out.cylinderIsA = cw->contacts()[0].bodyA == c;
  }
  EXPECT_TRUE(cw->warnings().empty()) << cw->warnings()[0];
  return out;
}

// Analytic: the plane's face in the overlap is a rectangle, the chord of the circular segment
// times the length: |S_B| = 2 sqrt(2 R d - d²) · 2 L.
double exactPlaneForce(double depth) {
  return kKn * 2.0 * std::sqrt(2.0 * kR * depth - depth * depth) * 2.0 * kL;
}

// The same against the top face of a large box, both orders of the pair: the patch's
// direction comes from the best face plane of either body (faceSeparation3), a face of the
// box or of the cylinder depending on the spin, and each body's direction from it. A patch on
// the wrong side leaves the coarse error.
TEST(RefinedPatches, ShallowCylinderOnABoxMatchesTheExactForceInBothOrders) {
  const double depth = 0.01 * kR;
  const double exact = exactPlaneForce(depth);
  bool seen[2] = {false, false};  // the cylinder as B, as A
  for (bool groundFirst : {true, false}) {
    double worstCoarse = 0.0, worstRefined = 0.0;
    for (int k = 0; k < 6; ++k) {
      const double spin = 0.41 * k + 0.11;
      const PlaneForce coarse = cylinderOnGround(Ground::Box, groundFirst, false, depth, spin, 1e-3);
      const PlaneForce refined = cylinderOnGround(Ground::Box, groundFirst, true, depth, spin, 1e-3);
      EXPECT_TRUE(refined.refined) << "spin " << spin;
      seen[refined.cylinderIsA] = true;
      worstCoarse = std::max(worstCoarse, std::abs(coarse.force - exact) / exact);
      worstRefined = std::max(worstRefined, std::abs(refined.force - exact) / exact);
    }
    EXPECT_LT(worstRefined, 0.01) << "ground first " << groundFirst;
    EXPECT_GT(worstCoarse, 5 * worstRefined) << "ground first " << groundFirst;
  }
  EXPECT_TRUE(seen[0] && seen[1]) << "both orders of the pair";
}

// A sphere pressed into a cylinder's side, both orders of the pair: the patch is centred by
// the cylinder's face planes against the sphere's centre. No closed form: the reference is
// the cylinder tessellated uniformly to a tolerance of 3e-4 of its size (no patches).
TEST(RefinedPatches, SphereOnACylinderSideMatchesAFineTessellationInBothOrders) {
  const double r = 0.06, depth = 0.002;
  auto force = [&](bool sphereFirst, bool patches, double tolerance, double spin, bool& sphereIsA) {
    BulletWorld W;
    btRigidBody* sphere = nullptr;
    auto addSphere = [&] {
      sphere = W.add(new btSphereShape(r), 1.0, pose(btVector3(0.004, kR + r + 1e-3, 0.03)));
    };
    if (sphereFirst) addSphere();
    W.add(new btCylinderShapeZ(btVector3(kR, kR, kL)), 0.0, pose(btVector3(0, 0, 0), btQuaternion(btVector3(0, 0, 1), spin)));
    if (!sphereFirst) addSphere();
    sphere->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = defaultWorldContactDef();
    def.potential = linearPotential(kKn);
    def.refinePatches = patches;
    def.patchDepth = 0.005;
    def.tessellationTolerance = tolerance;
    auto cw = install(W.world(), def);
    W.world().stepSimulation(1e-5, 0, 1e-5);
    teleport(sphere, pose(btVector3(0.004, kR + r - depth, 0.03)));
    W.world().stepSimulation(1e-5, 0, 1e-5);
    EXPECT_EQ(cw->contacts().size(), 1u);
    EXPECT_EQ(cw->ledger().refinedPairs, patches ? 1 : 0);
    EXPECT_TRUE(cw->warnings().empty()) << cw->warnings()[0];
    if (cw->contacts().empty()) return 0.0;
    sphereIsA = cw->contacts()[0].bodyA == sphere;
    return cw->contacts()[0].force_on_A.norm();
  };
  bool seen[2] = {false, false};  // the sphere as B, as A
  double worstCoarse = 0.0, worstRefined = 0.0;
  for (bool sphereFirst : {true, false}) {
    for (int k = 0; k < 4; ++k) {
      const double spin = 0.53 * k + 0.07;
      bool isA = false;
      const double reference = force(sphereFirst, false, 3e-4, spin, isA);
      const double coarse = force(sphereFirst, false, 0.0, spin, isA);
      const double refined = force(sphereFirst, true, 0.0, spin, isA);
      seen[isA] = true;
      worstCoarse = std::max(worstCoarse, std::abs(coarse - reference) / reference);
      worstRefined = std::max(worstRefined, std::abs(refined - reference) / reference);
    }
  }
  EXPECT_TRUE(seen[0] && seen[1]) << "both orders of the pair";
  EXPECT_LT(worstRefined, 0.02);
  EXPECT_GT(worstCoarse, 3 * worstRefined);
  RecordProperty("sphere_worst_error_coarse", sci(worstCoarse));
  RecordProperty("sphere_worst_error_refined", sci(worstRefined));
}

// Steps a world through a collision, counting the steps in contact, those in contact without
// patches, and those on patches; the energy error after it, relative.
struct Collision {
  int contactSteps = 0, unrefinedContactSteps = 0, refinedSteps = 0;
  double energyError = 0.0;
};
Collision collide(BulletWorld& W, const ContactWorld& cw, int steps, double dt) {
  Collision out;
  double E0 = -1;
  for (int i = 0; i < steps; ++i) {
    W.world().stepSimulation(dt, 0, dt);
    const EnergyLedger e = cw.ledger();
    if (E0 < 0) E0 = e.total();
    out.contactSteps += e.contacts > 0;
    out.unrefinedContactSteps += e.contacts > 0 && e.refinedPairs == 0;
    out.refinedSteps += e.refinedPairs > 0;
  }
  out.energyError = std::abs(cw.ledger().total() - E0) / E0;
  return out;
}

// A cylinder's side 0.01 R into a plane: the default coarse tessellation (made for depths
// of 5 % of the size) is far off at this depth; the refined patch, made when the cylinder
// came within the gap, is within the 1 % of the automatic tolerance rule (tessellation.h)
// at every spin of its facets about the axis.
TEST(RefinedPatches, ShallowCylinderOnAPlaneMatchesTheExactForce) {
  const double depth = 0.01 * kR;
  double worstCoarse = 0.0, worstRefined = 0.0;
  for (int k = 0; k < 8; ++k) {
    const double spin = 0.37 * k + 0.05;
    const double exact = exactPlaneForce(depth);
    const PlaneForce coarse = cylinderOnGround(Ground::Plane, true, false, depth, spin, 1e-3);
    const PlaneForce refined = cylinderOnGround(Ground::Plane, true, true, depth, spin, 1e-3);
    EXPECT_FALSE(coarse.refined);
    EXPECT_TRUE(refined.refined) << "spin " << spin;
    EXPECT_EQ(refined.refinedPairs, 1);
    worstCoarse = std::max(worstCoarse, std::abs(coarse.force - exact) / exact);
    worstRefined = std::max(worstRefined, std::abs(refined.force - exact) / exact);
  }
  EXPECT_LT(worstRefined, 0.01);
  EXPECT_GT(worstCoarse, 5 * worstRefined);
  RecordProperty("worst_error_coarse", sci(worstCoarse));
  RecordProperty("worst_error_refined", sci(worstRefined));
}

// Two crossed cylinders meet head on and part, elastic: the pair switches to its patches on
// the way in and back to the coarse polyhedra on the way out, both at zero overlap, so the
// energy after the collision is the energy before it to the integrator's error (larger than
// without patches on the finer facets, and shrinking with the step: a switch at nonzero
// overlap would jump by φ, 0.23 E0 in test_tessellation), and momentum is kept to
// round-off. Every contact step used the patches.
TEST(RefinedPatches, CrossedCylindersCollideElasticallyThroughTheSwitches) {
  double error[2] = {0, 0};
  for (bool patches : {false, true}) {
    BulletWorld W;
    btRigidBody* a = W.add(new btCylinderShapeZ(btVector3(kR, kR, kL)), 1.0,
                           pose(btVector3(0, 0, 0), btQuaternion(btVector3(0, 0, 1), 0.3)), btVector3(0.5, 0, 0));
    btRigidBody* b = W.add(new btCylinderShape(btVector3(kR, 0.12, kR)), 0.8,
                           pose(btVector3(0.22, 0.013, -0.009), btQuaternion(btVector3(0, 1, 0), 1.1)),
                           btVector3(-0.6, 0, 0));
    a->setActivationState(DISABLE_DEACTIVATION);
    b->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = defaultWorldContactDef();
    def.potential = powerPotential(2e10, 2.0);
    def.refinePatches = patches;
    def.patchDepth = 0.02;
    auto cw = install(W.world(), def);
    const btVector3 p0 = W.momentum();
    const long prismCalls = internal::crossedPrismCount();
    const Collision c = collide(W, *cw, 12000, 2e-5);
    const char* name = patches ? "patches" : "coarse";
    // The crossed cylinders' overlaps came from the crossed-prism path (the force stage runs on
    // this thread unless the library was built with OpenMP).
    RecordProperty(std::string("crossed_prism_calls_") + name,
                   std::to_string(internal::crossedPrismCount() - prismCalls));
    EXPECT_GT(c.contactSteps, 50) << name;
    EXPECT_EQ(cw->ledger().contacts, 0) << name << ": apart at the end";
    error[patches] = c.energyError;
    EXPECT_LT(c.energyError, 1e-6) << name;
    EXPECT_LT((W.momentum() - p0).length(), 1e-12 * p0.length()) << name;
    EXPECT_TRUE(cw->warnings().empty()) << name << ": " << (cw->warnings().empty() ? "" : cw->warnings()[0]);
    if (patches) {
      EXPECT_EQ(c.unrefinedContactSteps, 0);
      EXPECT_GT(c.refinedSteps, c.contactSteps) << "refined before the contact and kept after it";
      EXPECT_EQ(cw->ledger().refinedPairs, 0) << "back to the coarse polyhedra once apart";
    } else {
      EXPECT_EQ(c.refinedSteps, 0);
    }
  }
  RecordProperty("energy_error_coarse", sci(error[0]));
  RecordProperty("energy_error_patches", sci(error[1]));
}

// The other pair kinds of the rule: a sphere (exact, never refined) against a capsule
// (inscribed patches), a capsule against a cone, an ellipsoid (a one-ball multi-sphere)
// against a cylinder, each meeting off centre and parting, elastic: every contact step used
// the patches, the energy after the collision is the energy before it, momentum is kept.
TEST(RefinedPatches, EveryShapeKindCollidesElasticallyThroughTheSwitches) {
  auto ellipsoid = [] {
    const btVector3 c(0, 0, 0);
    const btScalar r = 0.1;
    auto* m = new btMultiSphereShape(&c, &r, 1);
    m->setLocalScaling(btVector3(1.0, 0.7, 0.5));
    return static_cast<btCollisionShape*>(m);
  };
  struct Pair {
    const char* name;
    btCollisionShape* a;
    btCollisionShape* b;
  } pairs[] = {{"sphere-capsule", new btSphereShape(0.09), new btCapsuleShape(0.06, 0.12)},
               {"capsule-cone", new btCapsuleShapeX(0.07, 0.1), new btConeShapeZ(0.08, 0.2)},
               {"ellipsoid-cylinder", ellipsoid(), new btCylinderShapeX(btVector3(0.12, 0.08, 0.08))}};
  for (const Pair& pr : pairs) {
    BulletWorld W;
    btRigidBody* a = W.add(pr.a, 1.0, pose(btVector3(0, 0, 0), btQuaternion(btVector3(1, 2, 0.5).normalized(), 0.7)),
                           btVector3(0.5, 0, 0));
    btRigidBody* b = W.add(pr.b, 0.8, pose(btVector3(0.26, 0.03, -0.02), btQuaternion(btVector3(0, 1, 1).normalized(), 0.4)),
                           btVector3(-0.6, 0, 0));
    a->setActivationState(DISABLE_DEACTIVATION);
    b->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = defaultWorldContactDef();
    def.potential = powerPotential(2e10, 2.0);
    def.refinePatches = true;
    def.patchDepth = 0.02;
    def.patchHalfAngle = 0.6;
    auto cw = install(W.world(), def);
    const btVector3 p0 = W.momentum();
    const Collision c = collide(W, *cw, 12000, 2e-5);
    EXPECT_GT(c.contactSteps, 20) << pr.name;
    EXPECT_EQ(c.unrefinedContactSteps, 0) << pr.name;
    EXPECT_EQ(cw->ledger().contacts, 0) << pr.name << ": apart at the end";
    EXPECT_EQ(cw->ledger().refinedPairs, 0) << pr.name << ": back to the coarse polyhedra";
    const double error = c.energyError;
    EXPECT_LT(error, 1e-6) << pr.name;
    EXPECT_LT((W.momentum() - p0).length(), 1e-12 * p0.length()) << pr.name;
    // These patches (half angle 0.6 about the contact, 2 % depth) exceed the capacity at the
    // tolerance asked for: the finest that fits serves, with that one warning.
    ASSERT_EQ(cw->warnings().size(), 1u) << pr.name;
    EXPECT_NE(cw->warnings()[0].find("the finest patch that fits is used"), std::string::npos)
        << pr.name << ": " << cw->warnings()[0];
    RecordProperty(std::string("energy_error_") + pr.name, sci(error));
  }
}

// A cylinder first seen overlapping the plane (it arrived faster than the gap per step)
// keeps the coarse polyhedron for that contact, with a warning; lifted clear of the gap and
// brought back slowly it gets its patch.
TEST(RefinedPatches, ArrivingOverlappingKeepsTheCoarsePolyhedron) {
  BulletWorld W;
  W.addPlane(btVector3(0, 1, 0), 0);
  btRigidBody* c = W.add(new btCylinderShapeZ(btVector3(kR, kR, kL)), 1.0, lyingPose(0.002, 0.2));
  c->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = defaultWorldContactDef();
  def.potential = linearPotential(kKn);
  def.refinePatches = true;
  auto cw = install(W.world(), def);
  W.world().stepSimulation(1e-5, 0, 1e-5);
  ASSERT_EQ(cw->contacts().size(), 1u);
  EXPECT_FALSE(cw->contacts()[0].refined);
  EXPECT_EQ(cw->ledger().refinedPairs, 0);
  ASSERT_EQ(cw->warnings().size(), 1u);
  EXPECT_NE(cw->warnings()[0].find("already overlapping"), std::string::npos) << cw->warnings()[0];
  EXPECT_TRUE(std::isfinite(cw->contacts()[0].force_on_A.norm()));
  // Still overlapping: still coarse.
  teleport(c, lyingPose(0.001, 0.2));
  W.world().stepSimulation(1e-5, 0, 1e-5);
  EXPECT_EQ(cw->ledger().refinedPairs, 0);
  // Clear of the gap, then within it, then in contact: refined.
  teleport(c, lyingPose(-0.05, 0.2));
  W.world().stepSimulation(1e-5, 0, 1e-5);
  teleport(c, lyingPose(-0.001, 0.2));
  W.world().stepSimulation(1e-5, 0, 1e-5);
  EXPECT_EQ(cw->ledger().refinedPairs, 1);
  teleport(c, lyingPose(0.001, 0.2));
  W.world().stepSimulation(1e-5, 0, 1e-5);
  ASSERT_EQ(cw->contacts().size(), 1u);
  EXPECT_TRUE(cw->contacts()[0].refined);
  EXPECT_EQ(cw->warnings().size(), 1u);
}

// A patch that cannot be made within the capacity even at the coarse tolerance (an
// ellipsoid's grid turned to put its pole on a patch of half angle 1.35): the pair keeps the
// coarse polyhedron for the contact, with one warning, and bounces elastically. Regression:
// the pair tried again, tessellating, at every step of the contact (this test failed, in 51 s).
TEST(RefinedPatches, APatchThatCannotBeMadeKeepsTheCoarsePolyhedron) {
  BulletWorld W;
  W.addPlane(btVector3(0, 1, 0), 0);
  const btVector3 c(0, 0, 0);
  const btScalar r = 0.1;
  auto* m = new btMultiSphereShape(&c, &r, 1);
  m->setLocalScaling(btVector3(1.0, 0.7, 0.5));
  btRigidBody* e = W.add(m, 1.0, pose(btVector3(0, 0.08, 0), btQuaternion(btVector3(1, 0, 1).normalized(), 0.3)),
                         btVector3(0, -0.5, 0));
  e->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = defaultWorldContactDef();
  def.potential = powerPotential(2e10, 2.0);
  def.refinePatches = true;
  def.patchDepth = 0.02;
  auto cw = install(W.world(), def);
  const auto start = std::chrono::steady_clock::now();
  const Collision run = collide(W, *cw, 6000, 2e-5);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GT(run.contactSteps, 20);
  EXPECT_EQ(run.refinedSteps, 0);
  EXPECT_EQ(cw->ledger().contacts, 0) << "bounced clear";
  EXPECT_LT(run.energyError, 1e-6);
  ASSERT_FALSE(cw->warnings().empty());
  EXPECT_NE(cw->warnings().back().find("no patch could be made"), std::string::npos) << cw->warnings().back();
  RecordProperty("seconds", sci(seconds));
}

// Within the gap the coarse polyhedron may be apart while the refined one already overlaps
// (its vertices stick out farther where a coarse face points down): the pair then keeps the
// coarse polyhedron, with a warning, rather than switch at a nonzero overlap. The pose is
// found from the same two polyhedra the world makes.
TEST(RefinedPatches, RefinedAlreadyOverlappingKeepsTheCoarsePolyhedron) {
  btCylinderShapeZ shape(btVector3(kR, kR, kL));
  TessellationDef coarse = defaultTessellationDef();
  const Tessellation t = makeSmoothPolyhedron(shape, coarse);
  const double depth = 0.01 * kR, size = std::sqrt(kR * kR + kL * kL);
  double spin = 0.0, height = 0.0;
  bool found = false;
  for (int k = 0; k < 64 && !found; ++k) {
    spin = 0.0173 + k * 2 * M_PI / 64;
    // The plane's normal in the cylinder's frame, and each polyhedron's lowest vertex along it.
    const Vec3 n = Eigen::AngleAxisd(spin, Vec3::UnitZ()).toRotationMatrix().transpose() * Vec3::UnitY();
    RefinementDef patch = defaultRefinementDef();
    patch.direction = -n;
    patch.tolerance = tessellationTolerance(0.0, depth / size, VertexPlacement::VolumePreserving);
    patch.halfAngle = 0.5;
    patch.coarseSegments = t.segments;
    const Tessellation r = makeRefinedSmoothPolyhedron(shape, coarse, patch);
    double lowCoarse = 1e300, lowRefined = 1e300;
    for (const Vec3& v : t.polyhedron.vertices) lowCoarse = std::min(lowCoarse, n.dot(v));
    for (const Vec3& v : r.polyhedron.vertices) lowRefined = std::min(lowRefined, n.dot(v));
    if (lowRefined < lowCoarse - 2e-6) {
      found = true;
      height = -0.5 * (lowCoarse + lowRefined);  // the plane between the two
    }
  }
  ASSERT_TRUE(found) << "no spin with the refined polyhedron below the coarse one";
  BulletWorld W;
  W.addPlane(btVector3(0, 1, 0), 0);
  W.add(new btCylinderShapeZ(btVector3(kR, kR, kL)), 1.0,
        pose(btVector3(0.01, height, -0.02), btQuaternion(btVector3(0, 0, 1), spin)))
      ->setActivationState(DISABLE_DEACTIVATION);
  WorldContactDef def = defaultWorldContactDef();
  def.potential = linearPotential(kKn);
  def.refinePatches = true;
  def.patchDepth = depth / size;
  def.patchHalfAngle = 0.5;
  auto cw = install(W.world(), def);
  W.world().stepSimulation(1e-6, 0, 1e-6);
  EXPECT_EQ(cw->ledger().contacts, 0) << "the coarse polyhedron is apart";
  EXPECT_EQ(cw->ledger().refinedPairs, 0);
  ASSERT_EQ(cw->warnings().size(), 1u);
  EXPECT_NE(cw->warnings()[0].find("refined polyhedra of a pair already overlapped"), std::string::npos)
      << cw->warnings()[0];
}

// Bad patch settings are rejected at install, naming the field.
TEST(RefinedPatches, BadSettingsNameTheField) {
  struct Bad {
    const char* field;
    void (*set)(WorldContactDef&);
  } bad[] = {{"def.patchDepth", [](WorldContactDef& d) { d.patchDepth = 0.0; }},
             {"def.patchDepth", [](WorldContactDef& d) { d.patchDepth = 0.7; }},
             {"def.patchHalfAngle", [](WorldContactDef& d) { d.patchHalfAngle = -0.1; }},
             {"def.patchHalfAngle", [](WorldContactDef& d) { d.patchHalfAngle = 3.2; }},
             {"def.refinementGap", [](WorldContactDef& d) { d.refinementGap = std::nan(""); }},
             {"def.refinementGap", [](WorldContactDef& d) { d.refinementGap = -1.0; }}};
  for (const Bad& b : bad) {
    WorldContactDef def = defaultWorldContactDef();
    def.refinePatches = true;
    b.set(def);
    try {
      validateWorldContactDef(def);
      ADD_FAILURE() << b.field << " accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(b.field), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace bullet_ext
