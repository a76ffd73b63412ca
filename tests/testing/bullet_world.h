// A small Bullet world for the integration tests: default configuration, dynamic AABB tree,
// sequential impulse solver, no gravity unless asked.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <memory>
#include <vector>

namespace bullet_ext::testing {

class BulletWorld {
 public:
  explicit BulletWorld(const btVector3& gravity = btVector3(0, 0, 0));
  ~BulletWorld();
  btDiscreteDynamicsWorld& world() { return *m_world; }

  // A body with its own shape (owned here). Mass 0 makes it static.
  btRigidBody* add(btCollisionShape* shape, double mass, const btTransform& pose,
                   const btVector3& v = btVector3(0, 0, 0), const btVector3& w = btVector3(0, 0, 0));
  btRigidBody* addBox(const btVector3& halfExtents, double mass, const btTransform& pose,
                      const btVector3& v = btVector3(0, 0, 0), const btVector3& w = btVector3(0, 0, 0));
  btRigidBody* addPlane(const btVector3& normal, double constant);

  // Totals over the dynamic bodies: linear momentum, angular momentum about the origin.
  btVector3 momentum() const;
  btVector3 angularMomentum() const;

 private:
  std::unique_ptr<btDefaultCollisionConfiguration> m_config;
  std::unique_ptr<btCollisionDispatcher> m_dispatcher;
  std::unique_ptr<btDbvtBroadphase> m_broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> m_solver;
  std::unique_ptr<btDiscreteDynamicsWorld> m_world;
  std::vector<std::unique_ptr<btCollisionShape>> m_shapes;
  std::vector<std::unique_ptr<btRigidBody>> m_bodies;
  std::vector<std::unique_ptr<btMotionState>> m_states;
};

btTransform pose(const btVector3& p, const btQuaternion& q = btQuaternion::getIdentity());

}  // namespace bullet_ext::testing
