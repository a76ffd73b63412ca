// The compound algorithm of volume pairs (internal).
//
// Bullet's btCompoundCollisionAlgorithm processes a child pair only while the child's AABB,
// as its shape's getAabb reports it, meets the other body's, and frees the child's algorithm
// as soon as they stop meeting. That suits exact shapes, which their AABBs bound. A
// tessellated shape's polyhedron reaches beyond its AABB by up to its tolerance (every vertex
// lies within it of the true surface, tessellation.h), so a child pair would begin after its
// polyhedra overlap and end before they part, and φ would jump at both ends.
//
// This algorithm does the same with both AABBs padded by those reaches
// (ContactWorldImpl::aabbReach): a child pair lives for as long as its polyhedra can overlap.
// With the compound's AABB tree (btCompoundShape's default), the children are found as the
// leaves that meet the other body's AABB in the compound's frame, padded by the other's reach
// and the largest child reach; without it every child's AABB is tested in the world frame.
// Either test holds both polyhedra, so a child it leaves out cannot overlap. The largest child
// reach is taken again when the compound's revision changes or a refined patch reaches
// farther than before (ContactWorldImpl::reachGeneration); the tree's leaves are Bullet's, so
// a child whose scaling changes needs btCompoundShape::updateChildTransform, as Bullet's own
// algorithm does. gCompoundChildShapePairCallback, when set, vetoes child pairs as it does in
// Bullet's algorithm. Children are processed in index order on both paths. Child pairs are
// dispatched, so each gets the volume algorithm, or Bullet's own for a type the volume model does
// not handle; the manifolds of those are refreshed and reported as Bullet's compound algorithm
// does. Nested compounds and pairs of compounds nest: a child that is a compound, or a child
// against a compound, is dispatched here again.
#pragma once

#include <BulletCollision/BroadphaseCollision/btDbvt.h>
#include <BulletCollision/CollisionDispatch/btActivatingCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btCollisionCreateFunc.h>
#include <LinearMath/btAlignedObjectArray.h>

namespace bullet_ext {

class ContactWorldImpl;

class CompoundVolumeAlgorithm : public btActivatingCollisionAlgorithm {
 public:
  CompoundVolumeAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                          const btCollisionObjectWrapper* body0Wrap,
                          const btCollisionObjectWrapper* body1Wrap, ContactWorldImpl* world,
                          bool swapped);
  ~CompoundVolumeAlgorithm() override;

  void processCollision(const btCollisionObjectWrapper* body0Wrap,
                        const btCollisionObjectWrapper* body1Wrap, const btDispatcherInfo& info,
                        btManifoldResult* resultOut) override;
  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return btScalar(1.0);
  }
  void getAllContactManifolds(btManifoldArray& manifolds) override;

  // Registered for a compound against every type the volume model handles, compounds
  // included; pairs the volume model does not take keep Bullet's compound algorithms.
  struct CreateFunc : public btCollisionAlgorithmCreateFunc {
    explicit CreateFunc(ContactWorldImpl* world, bool swapped) : m_world(world) {
      m_swapped = swapped;
    }
    btCollisionAlgorithm* CreateCollisionAlgorithm(
        btCollisionAlgorithmConstructionInfo& ci, const btCollisionObjectWrapper* body0Wrap,
        const btCollisionObjectWrapper* body1Wrap) override;
    ContactWorldImpl* m_world;
  };

 private:
  void freeChild(int index);
  void processChild(int index, const btCollisionObjectWrapper* compoundWrap,
                    const btCollisionObjectWrapper* otherWrap, const btDispatcherInfo& info,
                    btManifoldResult* resultOut);

  ContactWorldImpl* m_world;
  bool m_swapped;  // the compound is body 1
  int m_revision = -1;
  double m_childReach = 0.0;  // the largest child reach, at m_revision and m_generation
  long m_generation = -1;
  btAlignedObjectArray<btCollisionAlgorithm*> m_children;  // by child index, null when apart
  btAlignedObjectArray<char> m_met;                        // this step's children, by index
  btNodeStack m_stack;                                     // the tree query's
};

}  // namespace bullet_ext
