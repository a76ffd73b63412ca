// Adaptive patches in a btDiscreteDynamicsWorld (WorldContactDef::refinePatches): a pair of
// tessellated smooth shapes gets refined polyhedra when it comes within the refinement gap,
// the force of a shallow contact then matches the exact shape where the coarse polyhedron
// misses it, the switches make no energy, and a pair that arrives overlapping keeps the
// coarse polyhedra with a warning.
#include <bullet_ext/world.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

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
};

// The force on a cylinder lying `depth` into a plane, after approaching it from `approach`
// above it (one step there, at rest, then moved down).
PlaneForce cylinderOnPlane(bool patches, double depth, double spin, double approach) {
  BulletWorld W;
  W.addPlane(btVector3(0, 1, 0), 0);
  btRigidBody* c = W.add(new btCylinderShapeZ(btVector3(kR, kR, kL)), 1.0, lyingPose(-approach, spin));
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
  }
  EXPECT_TRUE(cw->warnings().empty()) << cw->warnings()[0];
  return out;
}

// Analytic: the plane's face in the overlap is a rectangle, the chord of the circular segment
// times the length: |S_B| = 2 sqrt(2 R d - d²) · 2 L.
double exactPlaneForce(double depth) {
  return kKn * 2.0 * std::sqrt(2.0 * kR * depth - depth * depth) * 2.0 * kL;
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
    const PlaneForce coarse = cylinderOnPlane(false, depth, spin, 1e-3);
    const PlaneForce refined = cylinderOnPlane(true, depth, spin, 1e-3);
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
// energy after the collision is the energy before it (to the step's own error, the same as
// without patches), and momentum is kept to round-off. Every contact step used the patches.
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
    double E0 = -1;
    int contactSteps = 0, unrefinedContactSteps = 0, refinedSteps = 0;
    const double dt = 2e-5;
    for (int i = 0; i < 12000; ++i) {
      W.world().stepSimulation(dt, 0, dt);
      const EnergyLedger e = cw->ledger();
      if (E0 < 0) E0 = e.total();
      contactSteps += e.contacts > 0;
      unrefinedContactSteps += e.contacts > 0 && e.refinedPairs == 0;
      refinedSteps += e.refinedPairs > 0;
    }
    const char* name = patches ? "patches" : "coarse";
    EXPECT_GT(contactSteps, 50) << name;
    EXPECT_EQ(cw->ledger().contacts, 0) << name << ": apart at the end";
    error[patches] = std::abs(cw->ledger().total() - E0) / E0;
    EXPECT_LT(error[patches], 1e-6) << name;
    EXPECT_LT((W.momentum() - p0).length(), 1e-12 * p0.length()) << name;
    EXPECT_TRUE(cw->warnings().empty()) << name << ": " << (cw->warnings().empty() ? "" : cw->warnings()[0]);
    if (patches) {
      EXPECT_EQ(unrefinedContactSteps, 0);
      EXPECT_GT(refinedSteps, contactSteps) << "refined before the contact and kept after it";
      EXPECT_EQ(cw->ledger().refinedPairs, 0) << "back to the coarse polyhedra once apart";
    } else {
      EXPECT_EQ(refinedSteps, 0);
    }
  }
  RecordProperty("energy_error_coarse", sci(error[0]));
  RecordProperty("energy_error_patches", sci(error[1]));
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
