// The installed world's broadphase: the world's own, with AABBs padded by the polyhedra's reach.
#include "padded_broadphase.h"

#include <BulletCollision/CollisionDispatch/btCollisionObject.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>

#include "world_impl.h"

namespace bullet_ext {

void PaddedBroadphase::calculateOverlappingPairs(btDispatcher* dispatcher) {
  m_world->beginStep();
  m_inner->calculateOverlappingPairs(dispatcher);
}

btScalar PaddedBroadphase::reach(const void* userPtr) const {
  const auto* body = static_cast<const btCollisionObject*>(userPtr);
  return body ? btScalar(m_world->broadphaseReach(body)) : btScalar(0);
}

btBroadphaseProxy* PaddedBroadphase::createProxy(const btVector3& aabbMin, const btVector3& aabbMax,
                                                 int shapeType, void* userPtr,
                                                 int collisionFilterGroup, int collisionFilterMask,
                                                 btDispatcher* dispatcher) {
  // btCollisionWorld makes a proxy with the shape's AABB as it is, without the threshold.
  const btScalar r = reach(userPtr);
  const btVector3 pad(r, r, r);
  return m_inner->createProxy(aabbMin - pad, aabbMax + pad, shapeType, userPtr,
                              collisionFilterGroup, collisionFilterMask, dispatcher);
}

void PaddedBroadphase::setAabb(btBroadphaseProxy* proxy, const btVector3& aabbMin,
                               const btVector3& aabbMax, btDispatcher* dispatcher) {
  // btCollisionWorld::updateSingleAabb pads by gContactBreakingThreshold already.
  const btScalar r = reach(proxy->m_clientObject);
  const btScalar e = r > gContactBreakingThreshold ? r - gContactBreakingThreshold : btScalar(0);
  if (e == 0) return m_inner->setAabb(proxy, aabbMin, aabbMax, dispatcher);
  const btVector3 pad(e, e, e);
  m_inner->setAabb(proxy, aabbMin - pad, aabbMax + pad, dispatcher);
}

}  // namespace bullet_ext
