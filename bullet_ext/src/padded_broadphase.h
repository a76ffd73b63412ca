// The broadphase of an installed world (internal): the world's own, with the AABBs of bodies
// whose polyhedra reach beyond them padded by the difference.
//
// btCollisionWorld::updateSingleAabb hands the broadphase each body's getAabb padded by
// gContactBreakingThreshold, and the broadphase frees a pair's algorithm once those AABBs part.
// A tessellated shape's polyhedron reaches beyond getAabb by up to its tolerance
// (ContactWorldImpl::aabbReach; with refined patches, also by its share of the refinement
// gap; ContactWorldImpl::broadphaseReach gives 0 for a body that never takes the volume or
// penetration model, so that its AABB and the islands it joins stay Bullet's), so with a
// reach above the threshold a pair would begin after its polyhedra overlap and end before
// they part, and φ would jump at both ends. So every AABB that updateSingleAabb
// gives this broadphase is padded by max(0, reach - gContactBreakingThreshold) of its body's
// shape, and the AABB a new proxy gets (btCollisionWorld::addCollisionObject's, without the
// threshold) by the whole reach: each proxy's AABB holds its polyhedra, two bodies' AABBs meet
// whenever their polyhedra can, and a pair lives for as long as they overlap.
//
// Everything else is the world's broadphase: proxies, the pair cache and the ray and AABB
// queries are its own (queries see the padded AABBs, which only adds candidates). The padding
// is read at every call, so a change of gContactBreakingThreshold or of a shape's reach (a
// rebuilt shape, a refined patch that reaches farther) takes effect at the body's next AABB
// update; Bullet updates every body's AABB each step unless setForceUpdateAllAabbs(false),
// in which case ContactWorldImpl::refreshAabbs updates the others when a reach grows or a
// body's model or flag changes. Padded AABBs also join nearby bodies into one island (Bullet
// unites the bodies of every broadphase pair), so they sleep and wake together.
#pragma once

#include <BulletCollision/BroadphaseCollision/btBroadphaseInterface.h>

namespace bullet_ext {

class ContactWorldImpl;

class PaddedBroadphase : public btBroadphaseInterface {
 public:
  PaddedBroadphase(btBroadphaseInterface* inner, ContactWorldImpl* world)
      : m_inner(inner), m_world(world) {}
  btBroadphaseInterface* inner() const { return m_inner; }

  btBroadphaseProxy* createProxy(const btVector3& aabbMin, const btVector3& aabbMax, int shapeType,
                                 void* userPtr, int collisionFilterGroup, int collisionFilterMask,
                                 btDispatcher* dispatcher) override;
  void destroyProxy(btBroadphaseProxy* proxy, btDispatcher* dispatcher) override {
    m_inner->destroyProxy(proxy, dispatcher);
  }
  void setAabb(btBroadphaseProxy* proxy, const btVector3& aabbMin, const btVector3& aabbMax,
               btDispatcher* dispatcher) override;
  void getAabb(btBroadphaseProxy* proxy, btVector3& aabbMin, btVector3& aabbMax) const override {
    m_inner->getAabb(proxy, aabbMin, aabbMax);
  }
  void rayTest(const btVector3& rayFrom, const btVector3& rayTo,
               btBroadphaseRayCallback& rayCallback, const btVector3& aabbMin,
               const btVector3& aabbMax) override {
    m_inner->rayTest(rayFrom, rayTo, rayCallback, aabbMin, aabbMax);
  }
  void aabbTest(const btVector3& aabbMin, const btVector3& aabbMax,
                btBroadphaseAabbCallback& callback) override {
    m_inner->aabbTest(aabbMin, aabbMax, callback);
  }
  // Once per step: also the world's own checks first (ContactWorldImpl::beginStep).
  void calculateOverlappingPairs(btDispatcher* dispatcher) override;
  btOverlappingPairCache* getOverlappingPairCache() override {
    return m_inner->getOverlappingPairCache();
  }
  const btOverlappingPairCache* getOverlappingPairCache() const override {
    return m_inner->getOverlappingPairCache();
  }
  void getBroadphaseAabb(btVector3& aabbMin, btVector3& aabbMax) const override {
    m_inner->getBroadphaseAabb(aabbMin, aabbMax);
  }
  void resetPool(btDispatcher* dispatcher) override { m_inner->resetPool(dispatcher); }
  void printStats() override { m_inner->printStats(); }

 private:
  // How far the polyhedra of the body behind userPtr (a btCollisionObject, as
  // btCollisionWorld makes its proxies) reach beyond its shape's AABB.
  btScalar reach(const void* userPtr) const;

  btBroadphaseInterface* m_inner;
  ContactWorldImpl* m_world;
};

}  // namespace bullet_ext
