#include "volume_algorithm.h"

#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btConvexConvexAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btConvexPlaneCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionShapes/btCollisionShape.h>

namespace bullet_ext {

VolumeContactAlgorithm::VolumeContactAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                                               const btCollisionObjectWrapper* body0Wrap,
                                               const btCollisionObjectWrapper* body1Wrap,
                                               ContactWorldImpl* world, bool swapped)
    : btActivatingCollisionAlgorithm(ci, body0Wrap, body1Wrap),
      m_world(world),
      m_slot(world->newSlot()),
      m_swapped(swapped) {
  const btCollisionObjectWrapper* a = swapped ? body1Wrap : body0Wrap;
  const btCollisionObjectWrapper* b = swapped ? body0Wrap : body1Wrap;
  m_kind = world->pairKind(a->getCollisionObject(), a->getCollisionShape()->getShapeType(),
                           b->getCollisionObject(), b->getCollisionShape()->getShapeType());
  if (m_kind == PairKind::Manifold) {
    // Bullet's own algorithm for the pair, writing into the slot's private manifold.
    m_slot->manifold = std::make_unique<btPersistentManifold>(
        a->getCollisionObject(), b->getCollisionObject(), 0, btScalar(0.02), btScalar(0.02));
    // Constructed here rather than through the default create functions, some of which
    // ignore the construction info's manifold and would hand the solver one of their own.
    btCollisionAlgorithmConstructionInfo inner(ci.m_dispatcher1, 0);
    btPersistentManifold* mf = m_slot->manifold.get();
    if (b->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE) {
      void* mem =
          ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(btConvexPlaneCollisionAlgorithm));
      m_inner = new (mem) btConvexPlaneCollisionAlgorithm(mf, inner, a, b, false, 3, 3);
    } else {
      void* mem = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(btConvexConvexAlgorithm));
      m_inner =
          new (mem) btConvexConvexAlgorithm(mf, inner, a, b, world->penetrationSolver(), 0, 3);
    }
  }
}

VolumeContactAlgorithm::~VolumeContactAlgorithm() {
  if (m_inner) {
    m_inner->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(m_inner);
  }
  m_world->freeSlot(m_slot);
}

void VolumeContactAlgorithm::processCollision(const btCollisionObjectWrapper* body0Wrap,
                                              const btCollisionObjectWrapper* body1Wrap,
                                              const btDispatcherInfo& info, btManifoldResult*) {
  const btCollisionObjectWrapper* a = m_swapped ? body1Wrap : body0Wrap;
  const btCollisionObjectWrapper* b = m_swapped ? body0Wrap : body1Wrap;
  // Sensors and ghosts (no contact response) get no force, whatever their flags were when the
  // pair was made.
  if (!a->getCollisionObject()->hasContactResponse() ||
      !b->getCollisionObject()->hasContactResponse()) {
    m_world->release(m_slot);
    return;
  }
  const ShapeEntry* sa = m_world->shape(a->getCollisionShape(), a->getCollisionObject());
  const ShapeEntry* sb = m_world->shape(b->getCollisionShape(), b->getCollisionObject());
  if (!sa || !sb) return;
  const btTransform& X_WA = a->getWorldTransform();
  const btTransform& X_WB = b->getWorldTransform();
  bool refined = false;

  if (m_inner) {
    // Penetration method: Bullet's contact points, in a manifold only the force stage reads.
    btManifoldResult result(a, b);
    result.setPersistentManifold(m_slot->manifold.get());
    m_inner->processCollision(a, b, info, &result);
    result.refreshContactPoints();
    if (m_slot->manifold->getNumContacts() == 0) {
      m_world->release(m_slot);
      return;
    }
  } else {
    // A pair on refined patches tests the patches' bounding spheres, which cover the coarse
    // polyhedra as well (world.cpp, patchShapes).
    const ShapeEntry* coarseA = sa;
    const ShapeEntry* coarseB = sb;
    PatchPair* patch = m_slot->patch.get();
    if (patch && patch->state == PatchPair::State::Refined && patch->keyA == sa->key &&
        patch->keyB == sb->key) {
      if (patch->refinedA) sa = &patch->a;
      if (patch->refinedB) sb = &patch->b;
    }
    // Early-out: bounding spheres, or the sphere of A against B's plane.
    bool apart = false;
    if (sb->kind == ShapeEntry::Kind::Plane) {
      const btVector3 n = X_WB.getBasis() * toBullet(sb->plane.n);
      const btScalar d = btScalar(sb->plane.d) + n.dot(X_WB.getOrigin());
      apart = n.dot(X_WA * toBullet(sa->boundingCenter())) - d >= sa->boundingRadius();
    } else if (sa->kind == ShapeEntry::Kind::Polygon) {
      const Vec2& ca = sa->polygon.boundingCenter;
      const Vec2& cb = sb->polygon.boundingCenter;
      const btVector3 d = X_WA * btVector3(ca.x(), ca.y(), 0) - X_WB * btVector3(cb.x(), cb.y(), 0);
      const double r = sa->polygon.boundingRadius + sb->polygon.boundingRadius;
      apart = d.x() * d.x() + d.y() * d.y() >= r * r;
    } else {
      const btVector3 d =
          X_WA * toBullet(sa->boundingCenter()) - X_WB * toBullet(sb->boundingCenter());
      const double r = sa->boundingRadius() + sb->boundingRadius();
      apart = d.length2() >= r * r;
    }
    if (apart) {
      // Apart with either polyhedra: the patches may be dropped or made afresh.
      if (patch) patch->state = PatchPair::State::Coarse;
      m_world->release(m_slot);
      return;
    }
    sa = coarseA;
    sb = coarseB;
    if (m_kind == PairKind::Volume) refined = m_world->patchShapes(m_slot, sa, sb, X_WA, X_WB);
  }
  m_world->record({const_cast<btCollisionObject*>(a->getCollisionObject()),
                   const_cast<btCollisionObject*>(b->getCollisionObject()), sa, sb, X_WA, X_WB,
                   m_slot, m_kind, refined});
}

btCollisionAlgorithm* VolumeContactAlgorithm::CreateFunc::CreateCollisionAlgorithm(
    btCollisionAlgorithmConstructionInfo& ci, const btCollisionObjectWrapper* body0Wrap,
    const btCollisionObjectWrapper* body1Wrap) {
  // Pairs the volume model does not take keep Bullet's algorithm.
  if (!m_world->takesPair(ci, body0Wrap, body1Wrap))
    return m_world->defaultAlgorithm(ci, body0Wrap, body1Wrap);
  void* mem = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(VolumeContactAlgorithm));
  return new (mem) VolumeContactAlgorithm(ci, body0Wrap, body1Wrap, m_world, m_swapped);
}

}  // namespace bullet_ext
