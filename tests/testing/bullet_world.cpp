#include "testing/bullet_world.h"

namespace bullet_ext::testing {

BulletWorld::BulletWorld(const btVector3& gravity)
    : m_config(std::make_unique<btDefaultCollisionConfiguration>()),
      m_dispatcher(std::make_unique<btCollisionDispatcher>(m_config.get())),
      m_broadphase(std::make_unique<btDbvtBroadphase>()),
      m_solver(std::make_unique<btSequentialImpulseConstraintSolver>()),
      m_world(std::make_unique<btDiscreteDynamicsWorld>(m_dispatcher.get(), m_broadphase.get(),
                                                        m_solver.get(), m_config.get())) {
  m_world->setGravity(gravity);
}

BulletWorld::~BulletWorld() {
  for (auto& b : m_bodies) m_world->removeRigidBody(b.get());
}

btRigidBody* BulletWorld::add(btCollisionShape* shape, double mass, const btTransform& X,
                              const btVector3& v, const btVector3& w) {
  m_shapes.emplace_back(shape);
  btVector3 inertia(0, 0, 0);
  if (mass > 0) shape->calculateLocalInertia(mass, inertia);
  m_states.push_back(std::make_unique<btDefaultMotionState>(X));
  btRigidBody::btRigidBodyConstructionInfo ci(mass, m_states.back().get(), shape, inertia);
  m_bodies.push_back(std::make_unique<btRigidBody>(ci));
  btRigidBody* b = m_bodies.back().get();
  b->setLinearVelocity(v);
  b->setAngularVelocity(w);
  m_world->addRigidBody(b);
  return b;
}

btRigidBody* BulletWorld::addBox(const btVector3& h, double mass, const btTransform& X, const btVector3& v,
                                 const btVector3& w) {
  return add(new btBoxShape(h), mass, X, v, w);
}

btRigidBody* BulletWorld::addPlane(const btVector3& n, double c) {
  return add(new btStaticPlaneShape(n, c), 0.0, pose(btVector3(0, 0, 0)));
}

btVector3 BulletWorld::momentum() const {
  btVector3 p(0, 0, 0);
  for (const auto& b : m_bodies)
    if (b->getInvMass() > 0) p += b->getLinearVelocity() / b->getInvMass();
  return p;
}

btVector3 BulletWorld::angularMomentum() const {
  btVector3 L(0, 0, 0);
  for (const auto& b : m_bodies) {
    if (b->getInvMass() == 0) continue;
    const btMatrix3x3& R = b->getWorldTransform().getBasis();
    const btVector3 Il = b->getLocalInertia();
    const btVector3 wl = R.transpose() * b->getAngularVelocity();
    L += R * (Il * wl) + b->getWorldTransform().getOrigin().cross(b->getLinearVelocity() / b->getInvMass());
  }
  return L;
}

btTransform pose(const btVector3& p, const btQuaternion& q) { return btTransform(q, p); }

}  // namespace bullet_ext::testing
