#include "compound_algorithm.h"

#include <BulletCollision/BroadphaseCollision/btDispatcher.h>
#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btCompoundCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <LinearMath/btAabbUtil2.h>

#include "world_impl.h"

namespace bullet_ext {

CompoundVolumeAlgorithm::CompoundVolumeAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                                                 const btCollisionObjectWrapper* body0Wrap,
                                                 const btCollisionObjectWrapper* body1Wrap,
                                                 ContactWorldImpl* world, bool swapped)
    : btActivatingCollisionAlgorithm(ci, body0Wrap, body1Wrap),
      m_world(world),
      m_swapped(swapped) {}

CompoundVolumeAlgorithm::~CompoundVolumeAlgorithm() {
  for (int i = 0; i < m_children.size(); ++i) freeChild(i);
}

void CompoundVolumeAlgorithm::freeChild(int index) {
  if (btCollisionAlgorithm* algo = m_children[index]) {
    algo->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(algo);
    m_children[index] = nullptr;
  }
}

void CompoundVolumeAlgorithm::getAllContactManifolds(btManifoldArray& manifolds) {
  for (int i = 0; i < m_children.size(); ++i)
    if (m_children[i]) m_children[i]->getAllContactManifolds(manifolds);
}

void CompoundVolumeAlgorithm::processCollision(const btCollisionObjectWrapper* body0Wrap,
                                               const btCollisionObjectWrapper* body1Wrap,
                                               const btDispatcherInfo& info,
                                               btManifoldResult* resultOut) {
  const btCollisionObjectWrapper* compoundWrap = m_swapped ? body1Wrap : body0Wrap;
  const btCollisionObjectWrapper* otherWrap = m_swapped ? body0Wrap : body1Wrap;
  const auto* compound = static_cast<const btCompoundShape*>(compoundWrap->getCollisionShape());
  const btCollisionShape* other = otherWrap->getCollisionShape();
  const int n = compound->getNumChildShapes();

  // A compound whose children were added or removed: every child pair starts afresh.
  if (compound->getUpdateRevision() != m_revision || m_children.size() != n) {
    for (int i = 0; i < m_children.size(); ++i) freeChild(i);
    m_children.resize(n, nullptr);
    m_met.resize(n, 0);
    m_revision = compound->getUpdateRevision();
    m_generation = -1;
  }
  if (m_generation != m_world->reachGeneration()) {
    m_childReach = m_world->aabbReach(compound);
    m_generation = m_world->reachGeneration();
  }

  // Bullet's own child algorithms: their points are refreshed against the current poses.
  if (resultOut) {
    btManifoldArray manifolds;
    getAllContactManifolds(manifolds);
    for (int m = 0; m < manifolds.size(); ++m) {
      if (manifolds[m]->getNumContacts() == 0) continue;
      resultOut->setPersistentManifold(manifolds[m]);
      resultOut->refreshContactPoints();
      resultOut->setPersistentManifold(nullptr);
    }
  }

  // Which children can meet the other body: padded AABBs, by the tree or one by one.
  const btScalar otherReach = btScalar(m_world->aabbReach(other));
  if (const btDbvt* tree = compound->getDynamicAabbTree()) {
    // The other's AABB in the compound's frame against the leaves (the children's AABBs there).
    const btTransform X_CO =
        compoundWrap->getWorldTransform().inverse() * otherWrap->getWorldTransform();
    btVector3 lo, hi;
    other->getAabb(X_CO, lo, hi);
    const btScalar pad = otherReach + btScalar(m_childReach);
    lo -= btVector3(pad, pad, pad);
    hi += btVector3(pad, pad, pad);
    struct Mark : btDbvt::ICollide {
      btAlignedObjectArray<char>* met;
      void Process(const btDbvtNode* leaf) override { (*met)[leaf->dataAsInt] = 1; }
    } mark;
    mark.met = &m_met;
    for (int i = 0; i < n; ++i) m_met[i] = 0;
    tree->collideTVNoStackAlloc(tree->m_root, btDbvtVolume::FromMM(lo, hi), m_stack, mark);
  } else {
    // Each child's AABB in the world against the other's.
    btVector3 otherLo, otherHi;
    other->getAabb(otherWrap->getWorldTransform(), otherLo, otherHi);
    otherLo -= btVector3(otherReach, otherReach, otherReach);
    otherHi += btVector3(otherReach, otherReach, otherReach);
    for (int i = 0; i < n; ++i) {
      btVector3 lo, hi;
      compound->getChildShape(i)->getAabb(
          compoundWrap->getWorldTransform() * compound->getChildTransform(i), lo, hi);
      const btScalar reach = btScalar(m_world->aabbReach(compound->getChildShape(i)));
      lo -= btVector3(reach, reach, reach);
      hi += btVector3(reach, reach, reach);
      m_met[i] = TestAabbAgainstAabb2(lo, hi, otherLo, otherHi);
    }
  }

  // In index order: a child that meets is processed, a child apart (or vetoed by Bullet's
  // child-pair callback) loses its pair.
  for (int i = 0; i < n; ++i) {
    if (m_met[i] && (!gCompoundChildShapePairCallback ||
                     gCompoundChildShapePairCallback(other, compound->getChildShape(i))))
      processChild(i, compoundWrap, otherWrap, info, resultOut);
    else
      freeChild(i);
  }
}

void CompoundVolumeAlgorithm::processChild(int i, const btCollisionObjectWrapper* compoundWrap,
                                           const btCollisionObjectWrapper* otherWrap,
                                           const btDispatcherInfo& info,
                                           btManifoldResult* resultOut) {
  const auto* compound = static_cast<const btCompoundShape*>(compoundWrap->getCollisionShape());
  // The child as a body of its own, posed in the world; its pair made on first meeting.
  const btTransform& X_CK = compound->getChildTransform(i);
  const btTransform X_WK = compoundWrap->getWorldTransform() * X_CK;
  btTransform preTransform = X_CK;
  if (compoundWrap->m_preTransform) preTransform = preTransform * *compoundWrap->m_preTransform;
  const btCollisionObjectWrapper childWrap(compoundWrap, compound->getChildShape(i),
                                           compoundWrap->getCollisionObject(), X_WK, preTransform,
                                           -1, i);
  if (!m_children[i])
    m_children[i] =
        m_dispatcher->findAlgorithm(&childWrap, otherWrap, nullptr, BT_CONTACT_POINT_ALGORITHMS);

  // The result names the child while it runs (Bullet's child algorithms write points
  // through it).
  const bool compoundFirst =
      resultOut && resultOut->getBody0Internal() == compoundWrap->getCollisionObject();
  const btCollisionObjectWrapper* saved = nullptr;
  if (resultOut) {
    if (compoundFirst) {
      saved = resultOut->getBody0Wrap();
      resultOut->setBody0Wrap(&childWrap);
      resultOut->setShapeIdentifiersA(-1, i);
    } else {
      saved = resultOut->getBody1Wrap();
      resultOut->setBody1Wrap(&childWrap);
      resultOut->setShapeIdentifiersB(-1, i);
    }
  }
  m_children[i]->processCollision(&childWrap, otherWrap, info, resultOut);
  if (resultOut) {
    if (compoundFirst)
      resultOut->setBody0Wrap(saved);
    else
      resultOut->setBody1Wrap(saved);
  }
}

btCollisionAlgorithm* CompoundVolumeAlgorithm::CreateFunc::CreateCollisionAlgorithm(
    btCollisionAlgorithmConstructionInfo& ci, const btCollisionObjectWrapper* body0Wrap,
    const btCollisionObjectWrapper* body1Wrap) {
  // Pairs the volume model does not take keep Bullet's compound algorithms.
  if (!m_world->takesPair(ci, body0Wrap, body1Wrap))
    return m_world->defaultAlgorithm(ci, body0Wrap, body1Wrap);
  void* mem = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(CompoundVolumeAlgorithm));
  return new (mem) CompoundVolumeAlgorithm(ci, body0Wrap, body1Wrap, m_world, m_swapped);
}

}  // namespace bullet_ext
