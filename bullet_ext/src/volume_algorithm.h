// The collision algorithm that hands pairs to the force stage (internal).
//
// processCollision adds no manifold points (the impulse solver would treat them as rigid
// contacts). It resolves both shapes, runs the cheapest test that can prove the pair apart
// (bounding spheres, or a sphere against a plane), and otherwise records the pair for this
// step's force stage. Under the penetration method with Bullet's detector (PairKind::Manifold)
// it runs Bullet's own algorithm into the slot's private manifold instead of the early-out;
// with the MPR detector (PairKind::Mpr) it records the pair as above and the force stage
// finds the point. The per-pair state lives in a slot owned by the installed world, so
// the algorithm object stays small enough for the default collision-algorithm pool.
#pragma once

#include <BulletCollision/CollisionDispatch/btActivatingCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btCollisionCreateFunc.h>

#include "world_impl.h"

namespace bullet_ext {

class VolumeContactAlgorithm : public btActivatingCollisionAlgorithm {
 public:
  VolumeContactAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                         const btCollisionObjectWrapper* body0Wrap,
                         const btCollisionObjectWrapper* body1Wrap, ContactWorldImpl* world,
                         bool swapped);
  ~VolumeContactAlgorithm() override;

  void processCollision(const btCollisionObjectWrapper* body0Wrap,
                        const btCollisionObjectWrapper* body1Wrap, const btDispatcherInfo& info,
                        btManifoldResult* resultOut) override;
  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return btScalar(1.0);
  }
  void getAllContactManifolds(btManifoldArray&) override {}

  struct CreateFunc : public btCollisionAlgorithmCreateFunc {
    explicit CreateFunc(ContactWorldImpl* world, bool swapped) : m_world(world) {
      m_swapped = swapped;
    }
    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper* body0Wrap,
                                                   const btCollisionObjectWrapper* body1Wrap) override;
    ContactWorldImpl* m_world;
  };

 private:
  ContactWorldImpl* m_world;
  PairSlot* m_slot;
  btCollisionAlgorithm* m_inner = nullptr;  // PairKind::Manifold: Bullet's own algorithm
  bool m_swapped;
  PairKind m_kind = PairKind::Volume;
};

}  // namespace bullet_ext
