// No heap allocation in the narrowphase or the force stage once a scene is in steady state:
// a counting global operator new watches whole steps of a settled pile (Bullet's own code
// included), for both penalty methods.
#include <bullet_ext/world.h>
#include <gtest/gtest.h>

#include "testing/counting_new.h"
#include "testing/bullet_world.h"

namespace bullet_ext {
namespace {

using testing::BulletWorld;
using testing::pose;

TEST(WorldAllocation, SteadyStateStepsDoNotAllocate) {
  for (ContactMethod method : {ContactMethod::Volume, ContactMethod::Penetration}) {
    BulletWorld W(btVector3(0, 0, -9.81));
    W.addPlane(btVector3(0, 0, 1), 0.0);
    // Three columns of four boxes, side by side with small gaps, and a hull on top.
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 4; ++k) {
        btRigidBody* b = W.addBox(btVector3(0.1, 0.1, 0.1), 1.0, pose(btVector3(0.205 * c, 0, 0.1 + 0.2 * k)));
        b->setActivationState(DISABLE_DEACTIVATION);
      }
    }
    auto* hull = new btConvexHullShape();
    for (int i = 0; i < 8; ++i) hull->addPoint(btVector3((i & 1) ? 0.08 : -0.08, (i & 2) ? 0.08 : -0.08, (i & 4) ? 0.05 : -0.05));
    W.add(hull, 0.5, pose(btVector3(0, 0, 0.85)))->setActivationState(DISABLE_DEACTIVATION);
    WorldContactDef def = defaultWorldContactDef();
    def.method = method;
    def.potential = powerPotential(6.1e9, 2.0);
    def.penetrationKn = 1e7;
    def.restitution = 0.3;
    def.friction = 0.5;
    auto cw = install(W.world(), def);
    for (int i = 0; i < 3000; ++i) W.world().stepSimulation(1e-4, 0, 1e-4);
    int maxContacts = 0;
    const long before = testing::g_allocations.load();
    for (int i = 0; i < 500; ++i) {
      W.world().stepSimulation(1e-4, 0, 1e-4);
      maxContacts = std::max(maxContacts, cw->ledger().contacts);
    }
    const long during = testing::g_allocations.load() - before;
    // The volume pile rests on all its contacts; the point-penalty pile chatters, so only some
    // of its pairs touch at any step.
    EXPECT_GE(maxContacts, method == ContactMethod::Volume ? 13 : 1) << "method " << static_cast<int>(method);
    EXPECT_EQ(during, 0) << "allocations in 500 steady steps, method " << static_cast<int>(method);
    RecordProperty(method == ContactMethod::Volume ? "volume_pair_state_bytes" : "penetration_pair_state_bytes",
                   std::to_string(cw->pairStateBytes()));
  }
}

}  // namespace
}  // namespace bullet_ext
