// The scene in Bullet: one rigid body per scene body, at its centre of mass along its
// principal axes (mass_properties.h), the contact model installed or not, and the stepping
// loop with its measurements.
//
// When is a state measured? The contact world's ledger describes the state at the start of
// the step that computed it (the force stage runs inside stepSimulation). The runner
// therefore takes a row's momenta in the pre-tick callback of step s+1 and its energies from
// the ledger in the post-tick callback of the same step: both describe state s, the state
// after s steps, at time s·dt. The final state N has no step after it: it is measured by one
// force-stage pass without integration (collision detection, prepareSolve, allSolved), which
// computes the ledger at the current positions and puts the bodies' forces back.
#include "runner.h"

#include <BulletCollision/CollisionDispatch/btConvex2dConvex2dAlgorithm.h>
#include <BulletCollision/CollisionShapes/btConvex2dShape.h>
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <BulletCollision/CollisionShapes/btMultiSphereShape.h>
#include <BulletCollision/NarrowPhaseCollision/btMinkowskiPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <btBulletDynamicsCommon.h>
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/tessellation.h>
#include <bullet_ext/world.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <memory>
#include <ostream>
#include <sstream>

#include "mass_properties.h"

namespace run_scene {
namespace {

using bullet_ext::toBullet;
using bullet_ext::toEigen;
using ojson = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kBulletDefaultMargin = 0.04;
// Overlaps deeper than this fraction of the smaller body's volume are outside the model's
// small-overlap regime (the force of a corner grows with V^(1/3) per unit depth): a warning.
constexpr double kDeepOverlapRatio = 0.1;

std::string fmt(double x, int precision = 6) {
  std::ostringstream s;
  s.precision(precision);
  s << x;
  return s.str();
}

// No NaN or Inf in the summary: null instead.
ojson number(double x) {
  return std::isfinite(x) ? ojson(x == 0.0 ? 0.0 : x) : ojson(nullptr);
}
ojson array(const Vec3& v) {
  return ojson::array({number(v.x()), number(v.y()), number(v.z())});
}

// Bullet's default collision margin is for metre-sized bodies: the default here is 1 % of
// the smallest bounding-box extent of the piece, at most Bullet's 0.04 m.
double defaultMargin(const Vec3& lo, const Vec3& hi, int dimension) {
  const Vec3 e = hi - lo;
  const double smallest = dimension == 2 ? std::min(e.x(), e.y()) : e.minCoeff();
  return std::min(kBulletDefaultMargin, 0.01 * smallest);
}

double pieceMargin(const Piece& p, int dimension) {
  if (p.margin >= 0) return p.margin;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  switch (p.kind) {
    case Piece::Kind::Box:
      lo = -p.halfExtents;
      hi = p.halfExtents;
      break;
    case Piece::Kind::Hull:
      for (const Vec3& v : p.hull.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      break;
    case Piece::Kind::Polygon:
      for (const Vec2& v : p.polygon.vertices) {
        lo = lo.cwiseMin(Vec3(v.x(), v.y(), 0));
        hi = hi.cwiseMax(Vec3(v.x(), v.y(), 0));
      }
      break;
    case Piece::Kind::Sphere:
      lo = -Vec3::Constant(p.radius);
      hi = -lo;
      break;
    case Piece::Kind::Smooth: {
      const double size = bullet_ext::smoothShapeSize(p.smooth);
      lo = -Vec3::Constant(size);
      hi = -lo;
      break;
    }
  }
  return defaultMargin(lo, hi, dimension);
}

SolidMoments pieceMoments(const Piece& p) {
  switch (p.kind) {
    case Piece::Kind::Box:
      return boxMoments(p.halfExtents);
    case Piece::Kind::Hull:
      return polyhedronMoments(p.hull);
    case Piece::Kind::Polygon:
      return polygonMoments(p.polygon);
    case Piece::Kind::Sphere: {
      SolidMoments m;
      m.volume = 4.0 / 3.0 * M_PI * p.radius * p.radius * p.radius;
      m.second = Mat3::Identity() * (m.volume * p.radius * p.radius / 5.0);
      return m;
    }
    case Piece::Kind::Smooth:
      // The moments of a 40-segment tessellation (volume-preserving: its volume is exact; the
      // second moments of a cylinder, cone and ellipsoid were within 2e-4 of the closed forms).
      return polyhedronMoments(bullet_ext::tessellateWithSegments(p.smooth, 40).polyhedron);
  }
  return {};
}

// The same, with what the tessellation refuses (a shape too thin to span a volume) reported
// against the body at `path`.
SolidMoments pieceMoments(const Piece& p, const std::string& path) {
  try {
    return pieceMoments(p);
  } catch (const bullet_ext::InvalidInput& e) {
    throw bullet_ext::InvalidInput(path + ": cannot tessellate this body: " + e.what());
  }
}

using Row = SeriesRow;

const char* kCsvHeader =
    "step,time,kinetic,potential_gravity,potential_contact,dissipated,total,contacts,px,py,pz,Lx,"
    "Ly,Lz,dissipated_damping,dissipated_friction,max_overlap_ratio,critical_dt";

// The default configuration, with pool elements large enough for Bullet's 2D algorithm.
btDefaultCollisionConstructionInfo configurationInfo() {
  btDefaultCollisionConstructionInfo info;
  info.m_customCollisionAlgorithmMaxElementSize =
      static_cast<int>(sizeof(btConvex2dConvex2dAlgorithm));
  return info;
}

class Runner {
 public:
  Runner(const Scene& scene, const RunOptions& opt, std::ostream& err)
      : m_scene(scene),
        m_opt(opt),
        m_err(err),
        m_config(configurationInfo()),
        m_dispatcher(&m_config),
        m_world(&m_dispatcher, &m_broadphase, &m_solver, &m_config),
        m_convex2d(&m_simplex, &m_pd) {}

  ~Runner() {
    m_contact.reset();  // uninstall before the world changes
    for (auto& b : m_bodies) m_world.removeRigidBody(b.rb.get());
  }

  Runner(const Runner&) = delete;
  Runner& operator=(const Runner&) = delete;

  // Throws InvalidInput (field-prefixed) when the library refuses the scene.
  void build();
  RunResult run();

 private:
  struct Body {
    const BodySpec* spec = nullptr;
    std::unique_ptr<btRigidBody> rb;
    Pose3 X_UC;  // Bullet's body frame C (centre of mass, principal axes) in the user's U
    bool dynamic = false;
  };

  static void preTick(btDynamicsWorld* w, btScalar) {
    static_cast<Runner*>(w->getWorldUserInfo())->onPreTick();
  }
  static void postTick(btDynamicsWorld* w, btScalar) {
    static_cast<Runner*>(w->getWorldUserInfo())->onPostTick();
  }
  void onPreTick();
  void onPostTick();

  btCollisionShape* own(btCollisionShape* s) {
    m_shapes.emplace_back(s);
    return s;
  }
  btCollisionShape* pieceShape(const Piece& p, const Pose3& X_SP);
  void addBody(const BodySpec& spec);
  bool penalty() const { return m_scene.contact.method != Method::Bullet; }

  // Measurements of the current state.
  void momenta(Vec3& p, Vec3& L) const;
  void mechanical(double& kinetic, double& gravity) const;
  int manifoldsWithPoints();
  void fromLedger(const bullet_ext::EnergyLedger& e, Row& r) const;
  void direct(Row& r);  // everything computed here: the bullet method, or a blown-up run
  void track(double E);
  void writeRow(Row r);
  void reportBodies();
  bool checkFinite();
  void progress(bool final);
  ojson bodySummary(const Body& b) const;

  const Scene& m_scene;
  const RunOptions& m_opt;
  std::ostream& m_err;

  btDefaultCollisionConfiguration m_config;
  btCollisionDispatcher m_dispatcher;
  btDbvtBroadphase m_broadphase;
  btSequentialImpulseConstraintSolver m_solver;
  btDiscreteDynamicsWorld m_world;
  btVoronoiSimplexSolver m_simplex;
  btMinkowskiPenetrationDepthSolver m_pd;
  btConvex2dConvex2dAlgorithm::CreateFunc m_convex2d;
  std::vector<std::unique_ptr<btTriangleMesh>> m_meshes;  // outlive the mesh shapes below
  std::vector<std::unique_ptr<btCollisionShape>> m_shapes;
  std::vector<Body> m_bodies;
  std::unique_ptr<bullet_ext::ContactWorld> m_contact;

  std::ofstream m_csv;
  long long m_done = 0;    // steps completed
  bool m_pending = false;  // a row whose momenta were taken in the pre-tick
  Row m_row;
  bool m_haveE0 = false;
  double m_E0 = 0, m_maxAbsErr = 0, m_lastE = kNaN;
  double m_minCritical = 0;  // smallest critical step seen (0: none)
  double m_worstRatio = 0;   // largest dt / critical step among the steps that warn
  double m_worstCritical = 0;
  long long m_worstStep = -1;
  double m_maxOverlap = 0;
  long long m_maxOverlapStep = -1;
  int m_maxContacts = 0;
  long long m_containedStep = -1;
  int m_containedPairs = 0;
  bool m_blewUp = false;
  std::string m_blowUpWarning;
  bullet_ext::EnergyLedger m_lastLedger;
  Clock::time_point m_start, m_lastProgress;
  std::clock_t m_cpuStart = 0;
  std::vector<BodyState> m_states;  // reportBodies' buffer
  bool m_progressShown = false;
};

btCollisionShape* Runner::pieceShape(const Piece& p, const Pose3& X_SP) {
  // X_SP: the piece's geometry frame in the Bullet shape's frame; boxes are only ever
  // centred (X_SP identity), hull points are moved.
  const double margin = pieceMargin(p, m_scene.dimension);
  switch (p.kind) {
    case Piece::Kind::Box: {
      auto* box = new btBoxShape(toBullet(p.halfExtents));
      box->setMargin(std::min(margin, 0.5 * p.halfExtents.minCoeff()));
      return own(box);
    }
    case Piece::Kind::Hull: {
      auto* hull = new btConvexHullShape();
      for (const Vec3& v : p.hull.vertices) hull->addPoint(toBullet(X_SP * v), false);
      hull->setMargin(margin);
      hull->recalcLocalAabb();
      return own(hull);
    }
    case Piece::Kind::Polygon: {
      auto* hull = new btConvexHullShape();
      for (const Vec2& v : p.polygon.vertices)
        hull->addPoint(toBullet(X_SP * Vec3(v.x(), v.y(), 0)), false);
      hull->setMargin(margin);
      hull->recalcLocalAabb();
      own(hull);
      return own(new btConvex2dShape(hull));
    }
    case Piece::Kind::Sphere:
    case Piece::Kind::Smooth: {
      // Bullet's own shape, axis along z; posed in the shape frame by a one-child compound
      // when the centre of mass or the principal axes are not the piece's own.
      btCollisionShape* round = nullptr;
      if (p.kind == Piece::Kind::Sphere) {
        round = new btSphereShape(p.radius);
      } else {
        const bullet_ext::SmoothShape& k = p.smooth;
        const double r = k.radii.x(), h = k.halfHeight;
        switch (k.kind) {
          case bullet_ext::SmoothShapeKind::Cylinder:
            round = new btCylinderShapeZ(btVector3(r, r, h));
            break;
          case bullet_ext::SmoothShapeKind::Capsule:
            round = new btCapsuleShapeZ(r, 2 * h);
            break;
          case bullet_ext::SmoothShapeKind::Cone:
            round = new btConeShapeZ(r, 2 * h);
            break;
          default: {
            const btVector3 centre(0, 0, 0);
            const btScalar one = 1.0;
            auto* e = new btMultiSphereShape(&centre, &one, 1);
            e->setLocalScaling(toBullet(k.radii));
            round = e;
            break;
          }
        }
        round->setMargin(std::min(margin, 0.25 * bullet_ext::smoothShapeSize(k)));
      }
      own(round);
      const bool centred = X_SP.p.norm() == 0.0 && (X_SP.R - Mat3::Identity()).norm() == 0.0;
      if (centred) return round;
      auto* holder = new btCompoundShape();
      holder->addChildShape(bullet_ext::toBullet(X_SP), round);
      return own(holder);
    }
  }
  return nullptr;
}

void Runner::addBody(const BodySpec& spec) {
  Body b;
  b.spec = &spec;
  b.dynamic = !spec.isStatic();
  btCollisionShape* shape = nullptr;
  btVector3 inertia(0, 0, 0);
  if (spec.shape == BodySpec::Shape::Plane) {
    shape = own(new btStaticPlaneShape(toBullet(spec.planeNormal), spec.planeConstant));
  } else if (spec.shape == BodySpec::Shape::Mesh) {
    auto mesh = std::make_unique<btTriangleMesh>();
    for (const auto& t : spec.mesh.triangles)
      mesh->addTriangle(toBullet(spec.mesh.vertices[t[0]]), toBullet(spec.mesh.vertices[t[1]]),
                        toBullet(spec.mesh.vertices[t[2]]));
    shape = own(new btBvhTriangleMeshShape(mesh.get(), true));
    m_meshes.push_back(std::move(mesh));
  } else if (spec.shape == BodySpec::Shape::HeightField) {
    // Bullet centres the terrain on its bounding box: the body frame's z = mid-height goes
    // to the shape's origin.
    const auto [lo, hi] = std::minmax_element(spec.heights.begin(), spec.heights.end());
    auto* terrain = new btHeightfieldTerrainShape(spec.columns, spec.rows, spec.heights.data(), *lo,
                                                  *hi, 2, false);
    terrain->setLocalScaling(btVector3(spec.spacing.x(), spec.spacing.y(), 1));
    shape = own(terrain);
    b.X_UC = Pose3(Mat3::Identity(), Vec3(0, 0, 0.5 * (*lo + *hi)));
  } else if (spec.shape == BodySpec::Shape::Compound) {
    const auto moments = [&](std::size_t i) {
      const std::string childPath = spec.path + ".children[" + std::to_string(i) + "]";
      return transformed(pieceMoments(spec.pieces[i], childPath), spec.pieces[i].X_UP);
    };
    SolidMoments all = moments(0);
    for (std::size_t i = 1; i < spec.pieces.size(); ++i) all = combined(all, moments(i));
    if (b.dynamic) {
      const PrincipalFrame f = principalFrame(all, spec.mass);
      b.X_UC = f.X_UC;
      inertia = toBullet(f.moments);
    }
    auto* compound = new btCompoundShape();
    own(compound);
    const Pose3 X_CU = b.X_UC.inverse();
    for (const Piece& piece : spec.pieces) {
      btCollisionShape* child = pieceShape(piece, Pose3());
      compound->addChildShape(bullet_ext::toBullet(X_CU * piece.X_UP), child);
    }
    shape = compound;
  } else {
    const Piece& piece = spec.pieces[0];
    if (b.dynamic && piece.kind == Piece::Kind::Hull) {
      const PrincipalFrame f = principalFrame(polyhedronMoments(piece.hull), spec.mass);
      b.X_UC = f.X_UC;
      inertia = toBullet(f.moments);
    } else if (b.dynamic &&
               (piece.kind == Piece::Kind::Sphere || piece.kind == Piece::Kind::Smooth)) {
      // Spheres, bodies of revolution about z and ellipsoids: the body's own axes are
      // principal; only the centre of mass may lie off the origin (a cone's, at z = -h/2).
      const SolidMoments m = pieceMoments(piece, spec.path);
      const Mat3 J = inertiaTensor(m, spec.mass);
      const double size = piece.kind == Piece::Kind::Sphere
                              ? piece.radius
                              : bullet_ext::smoothShapeSize(piece.smooth);
      b.X_UC = Pose3(Mat3::Identity(), m.centroid.norm() > 1e-9 * size ? m.centroid : Vec3::Zero());
      inertia = btVector3(J(0, 0), J(1, 1), J(2, 2));
    } else if (b.dynamic && piece.kind == Piece::Kind::Polygon) {
      // A lamina turning about z only: z is a principal axis; the x and y moments (taken
      // without the product of inertia) never act under the angular factor (0, 0, 1).
      const SolidMoments m = polygonMoments(piece.polygon);
      const Mat3 J = inertiaTensor(m, spec.mass);
      b.X_UC = Pose3(Mat3::Identity(), m.centroid);
      inertia = btVector3(J(0, 0), J(1, 1), J(2, 2));
    }
    shape = pieceShape(piece, b.X_UC.inverse());
    if (b.dynamic && piece.kind == Piece::Kind::Box) {
      shape->calculateLocalInertia(spec.mass, inertia);  // exact for a box
    }
  }
  const Pose3 X_WC = spec.X_WU * b.X_UC;
  btRigidBody::btRigidBodyConstructionInfo ci(spec.mass, nullptr, shape, inertia);
  ci.m_startWorldTransform = bullet_ext::toBullet(X_WC);
  const ContactSpec& c = m_scene.contact;
  ci.m_friction = spec.friction >= 0 ? spec.friction : c.friction;
  ci.m_restitution = spec.restitution >= 0 ? spec.restitution : c.restitution;
  b.rb = std::make_unique<btRigidBody>(ci);
  if (b.dynamic) {
    // The velocity given is that of U's origin; Bullet's is the centre of mass's.
    const Vec3 vC = spec.v + spec.w.cross(X_WC.p - spec.X_WU.p);
    b.rb->setLinearVelocity(toBullet(vC));
    b.rb->setAngularVelocity(toBullet(spec.w));
    if (m_scene.dimension == 2) {
      b.rb->setLinearFactor(btVector3(1, 1, 0));
      b.rb->setAngularFactor(btVector3(0, 0, 1));
    }
    if (!m_scene.sleeping) b.rb->setActivationState(DISABLE_DEACTIVATION);
  }
  m_world.addRigidBody(b.rb.get());
  m_bodies.push_back(std::move(b));
}

void Runner::build() {
  m_world.setGravity(toBullet(m_scene.gravity));
  // Bullet's own algorithm for pairs of btConvex2dShape, registered as Bullet's 2D demo does
  // (the bullet method's planar pairs; the contact world replaces it for the others).
  m_dispatcher.registerCollisionCreateFunc(CONVEX_2D_SHAPE_PROXYTYPE, CONVEX_2D_SHAPE_PROXYTYPE,
                                           &m_convex2d);
  m_bodies.reserve(m_scene.bodies.size());
  for (const BodySpec& spec : m_scene.bodies) addBody(spec);

  if (penalty()) {
    const ContactSpec& c = m_scene.contact;
    bullet_ext::WorldContactDef def = bullet_ext::defaultWorldContactDef();
    def.method = c.method == Method::Volume ? bullet_ext::ContactMethod::Volume
                                            : bullet_ext::ContactMethod::Penetration;
    if (c.method == Method::PenetrationMpr)
      def.penetrationDetector = bullet_ext::PenetrationDetector::Mpr;
    def.potential = c.potential;
    def.restitution = c.restitution;
    def.friction = c.friction;
    def.tangentialStiffnessRatio = c.tangentialStiffnessRatio;
    def.patchDamping = c.patchDamping;
    def.penetrationKn = c.penetrationKn;
    def.penetrationExponent = c.penetrationExponent;
    def.safeTimeStepFraction = c.safeTimeStepFraction;
    def.tessellationTolerance = c.tessellationTolerance;
    def.refinePatches = c.refinePatches;
    def.patchDepth = c.patchDepth;
    def.patchHalfAngle = c.patchHalfAngle;
    def.refinementGap = c.refinementGap;
    def.computeEnergy = true;
    try {
      m_contact = bullet_ext::install(m_world, def);
    } catch (const bullet_ext::InvalidInput& e) {
      // "install: collision object i: ..." names a body by its index in the world, which is
      // its index in the scene; anything else is about the contact definition.
      std::string m = e.what();
      const std::string prefix = "install: collision object ";
      if (m.rfind(prefix, 0) == 0) {
        const std::size_t colon = m.find(": ", prefix.size());
        const std::string i = m.substr(prefix.size(), colon - prefix.size());
        throw bullet_ext::InvalidInput("bodies[" + i + "]: " + m.substr(colon + 2));
      }
      throw bullet_ext::InvalidInput("contact: " + m);
    }
    for (const Body& b : m_bodies) {
      if (b.spec->friction >= 0 || b.spec->restitution >= 0) {
        try {
          m_contact->setMaterial(b.rb.get(),
                                 bullet_ext::Material{b.spec->friction, b.spec->restitution});
        } catch (const bullet_ext::InvalidInput& e) {
          throw bullet_ext::InvalidInput(b.spec->path + "." + e.what());
        }
      }
    }
  }
  m_world.setInternalTickCallback(&Runner::preTick, this, true);
  m_world.setInternalTickCallback(&Runner::postTick, this, false);
  if (m_opt.hooks.onBuilt) {
    std::vector<btRigidBody*> bodies;
    for (const Body& b : m_bodies) bodies.push_back(b.rb.get());
    m_opt.hooks.onBuilt(m_world, m_contact.get(), bodies);
  }
}

void Runner::reportBodies() {
  std::vector<BodyState>& states = m_states;  // reused: no allocation per report after the first
  states.clear();
  for (const Body& b : m_bodies) {
    const Pose3 X_WC = bullet_ext::toPose(b.rb->getWorldTransform());
    BodyState st;
    st.X_WU = X_WC * b.X_UC.inverse();
    st.w = toEigen(b.rb->getAngularVelocity());
    st.v = toEigen(b.rb->getLinearVelocity()) + st.w.cross(st.X_WU.p - X_WC.p);
    states.push_back(st);
  }
  m_opt.hooks.onBodies(m_done, states);
}

void Runner::momenta(Vec3& p, Vec3& L) const {
  p = L = Vec3::Zero();
  for (const Body& b : m_bodies) {
    const btRigidBody& rb = *b.rb;
    if (rb.getInvMass() == 0) continue;
    const double m = 1.0 / rb.getInvMass();
    const Mat3 R = bullet_ext::toPose(rb.getWorldTransform()).R;
    const Vec3 x = toEigen(rb.getWorldTransform().getOrigin());
    const Vec3 v = toEigen(rb.getLinearVelocity());
    const Vec3 w = toEigen(rb.getAngularVelocity());
    const Vec3 I = toEigen(rb.getLocalInertia());
    p += m * v;
    L += x.cross(m * v) + R * I.cwiseProduct(R.transpose() * w);
  }
}

void Runner::mechanical(double& kinetic, double& gravity) const {
  kinetic = gravity = 0;
  for (const Body& b : m_bodies) {
    const btRigidBody& rb = *b.rb;
    if (rb.getInvMass() == 0) continue;
    const double m = 1.0 / rb.getInvMass();
    const Mat3 R = bullet_ext::toPose(rb.getWorldTransform()).R;
    const Vec3 v = toEigen(rb.getLinearVelocity());
    const Vec3 wl = R.transpose() * toEigen(rb.getAngularVelocity());
    const Vec3 I = toEigen(rb.getLocalInertia());
    kinetic += 0.5 * m * v.squaredNorm() + 0.5 * wl.dot(I.cwiseProduct(wl));
    gravity -= m * toEigen(rb.getGravity()).dot(toEigen(rb.getWorldTransform().getOrigin()));
  }
}

int Runner::manifoldsWithPoints() {
  int n = 0;
  for (int i = 0; i < m_dispatcher.getNumManifolds(); ++i)
    if (m_dispatcher.getManifoldByIndexInternal(i)->getNumContacts() > 0) ++n;
  return n;
}

void Runner::fromLedger(const bullet_ext::EnergyLedger& e, Row& r) const {
  r.kinetic = e.kinetic;
  r.gravity = e.potentialGravity;
  r.contact = e.potentialContact;
  r.dissipated = e.dissipated;
  r.total = e.total();
  r.contacts = e.contacts;
  r.dissipatedDamping = e.dissipatedDamping;
  r.dissipatedFriction = e.dissipatedFriction;
  r.maxOverlapRatio = e.maxOverlapRatio;
  r.criticalDt = e.criticalTimeStep;
}

void Runner::direct(Row& r) {
  mechanical(r.kinetic, r.gravity);
  if (penalty()) {  // a blown-up run: contact terms as the last ledger had them
    r.contact = m_lastLedger.potentialContact;
    r.dissipated = m_lastLedger.dissipated;
    r.dissipatedDamping = m_lastLedger.dissipatedDamping;
    r.dissipatedFriction = m_lastLedger.dissipatedFriction;
    r.contacts = m_lastLedger.contacts;
  } else {
    r.contacts = manifoldsWithPoints();
  }
  r.total = r.kinetic + r.gravity + r.contact + r.dissipated;
  momenta(r.p, r.L);
}

void Runner::track(double E) {
  m_lastE = E;
  if (!std::isfinite(E)) return;
  if (!m_haveE0) {
    m_haveE0 = true;
    m_E0 = E;
  }
  m_maxAbsErr = std::max(m_maxAbsErr, std::abs(E - m_E0));
}

void Runner::writeRow(Row r) {
  r.time = static_cast<double>(r.step) * m_scene.dt;
  if (m_opt.hooks.onRow) m_opt.hooks.onRow(r);
  if (!m_csv.is_open()) return;
  char line[1024];
  std::snprintf(line, sizeof line,
                "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%."
                "17g,%.17g,%."
                "17g,%.17g\n",
                r.step, r.time, r.kinetic, r.gravity, r.contact, r.dissipated, r.total, r.contacts,
                r.p.x(), r.p.y(), r.p.z(), r.L.x(), r.L.y(), r.L.z(), r.dissipatedDamping,
                r.dissipatedFriction, r.maxOverlapRatio, r.criticalDt);
  m_csv << line;
}

void Runner::onPreTick() {
  if (penalty() && m_done % m_scene.outputEvery == 0) {
    m_pending = true;
    m_row = Row();
    m_row.step = m_done;
    momenta(m_row.p, m_row.L);
  }
}

void Runner::onPostTick() {
  const long long state = m_done;  // the state the ledger describes
  ++m_done;
  if (penalty()) {
    const bullet_ext::EnergyLedger e = m_contact->ledger();
    m_lastLedger = e;
    track(e.total());
    if (m_pending) {
      fromLedger(e, m_row);
      writeRow(m_row);
      m_pending = false;
    }
    m_maxContacts = std::max(m_maxContacts, e.contacts);
    if (std::isfinite(e.maxOverlapRatio) && e.maxOverlapRatio > m_maxOverlap) {
      m_maxOverlap = e.maxOverlapRatio;
      m_maxOverlapStep = state;
    }
    const double crit = e.criticalTimeStep;
    if (crit > 0 && std::isfinite(crit)) {
      if (m_minCritical == 0 || crit < m_minCritical) m_minCritical = crit;
      const double ratio = m_scene.dt / crit;
      if (m_scene.dt > m_scene.contact.safeTimeStepFraction * crit && ratio > m_worstRatio) {
        m_worstRatio = ratio;
        m_worstCritical = crit;
        m_worstStep = state;
      }
    }
    if (e.containedPairs > 0) {
      if (m_containedStep < 0) m_containedStep = state;
      m_containedPairs = std::max(m_containedPairs, e.containedPairs);
    }
  } else {
    Row r;
    r.step = m_done;
    direct(r);
    track(r.total);
    m_maxContacts = std::max(m_maxContacts, r.contacts);
    if (m_done % m_scene.outputEvery == 0 && m_done < m_scene.steps) writeRow(r);
  }
  if (!m_blewUp) checkFinite();
  const RunHooks& h = m_opt.hooks;
  if (h.onBodies && h.bodiesEvery > 0 && m_done % h.bodiesEvery == 0) reportBodies();
}

bool Runner::checkFinite() {
  for (const Body& b : m_bodies) {
    if (!b.dynamic) continue;
    const btRigidBody& rb = *b.rb;
    const btTransform& X = rb.getWorldTransform();
    // Squared norms too: a velocity whose kinetic energy overflows has blown up as well.
    bool finite = toEigen(X.getOrigin()).allFinite() &&
                  std::isfinite(toEigen(rb.getLinearVelocity()).squaredNorm()) &&
                  std::isfinite(toEigen(rb.getAngularVelocity()).squaredNorm());
    for (int i = 0; i < 3; ++i) finite = finite && toEigen(X.getBasis().getRow(i)).allFinite();
    const std::string who = "body " + b.spec->id.dump() + " (" + b.spec->path + ")";
    if (!finite) {
      m_blewUp = true;
      m_blowUpWarning = "step " + std::to_string(m_done) + ": " + who +
                        " has a non-finite state (NaN or Inf): the run blew up and was stopped";
      return false;
    }
    if (rb.getActivationState() == DISABLE_SIMULATION) {
      m_blewUp = true;
      m_blowUpWarning = "step " + std::to_string(m_done) + ": " + who +
                        " was removed from the simulation by Bullet (its bounding box overflowed): "
                        "the run blew up and was stopped";
      return false;
    }
  }
  return true;
}

void Runner::progress(bool final) {
  if (!m_opt.progress) return;
  const Clock::time_point now = Clock::now();
  if (final) {
    if (m_progressShown) m_err << "\r" << std::string(72, ' ') << "\r" << std::flush;
    return;
  }
  if (now - m_lastProgress < std::chrono::seconds(2)) return;
  m_lastProgress = now;
  const double elapsed = std::chrono::duration<double>(now - m_start).count();
  const double rate = elapsed > 0 ? static_cast<double>(m_done) / elapsed : 0.0;
  const double left = rate > 0 ? static_cast<double>(m_scene.steps - m_done) / rate : 0.0;
  char line[160];
  std::snprintf(line, sizeof line,
                "\rrun_scene: %5.1f%%  step %lld of %lld  %.0f steps/s  %.0f s left   ",
                100.0 * static_cast<double>(m_done) / static_cast<double>(m_scene.steps), m_done,
                m_scene.steps, rate, left);
  m_err << line << std::flush;
  m_progressShown = true;
}

ojson Runner::bodySummary(const Body& b) const {
  const Pose3 X_WC = bullet_ext::toPose(b.rb->getWorldTransform());
  const Pose3 X_WU = X_WC * b.X_UC.inverse();
  const Vec3 w = toEigen(b.rb->getAngularVelocity());
  const Vec3 vU = toEigen(b.rb->getLinearVelocity()) + w.cross(X_WU.p - X_WC.p);
  Eigen::Quaterniond q(X_WU.R);
  q.normalize();
  ojson j;
  j["id"] = b.spec->id;
  j["position"] = array(X_WU.p);
  j["orientation"] = ojson::array({number(q.x()), number(q.y()), number(q.z()), number(q.w())});
  j["linear_velocity"] = array(vU);
  j["angular_velocity"] = array(w);
  if (m_scene.dimension == 2) j["angle"] = number(std::atan2(X_WU.R(1, 0), X_WU.R(0, 0)));
  j["static"] = !b.dynamic;
  return j;
}

RunResult Runner::run() {
  if (!m_opt.quiet) {
    for (const std::string& w : m_scene.warnings)
      m_err << "run_scene: " << m_opt.source << ": warning: " << w << "\n";
  }
  if (!m_opt.csvPath.empty()) {
    m_csv.open(m_opt.csvPath, std::ios::binary | std::ios::trunc);
    if (!m_csv) {
      m_err << "run_scene: cannot write " << m_opt.csvPath << "\n";
      RunResult bad;
      bad.exitStatus = kExitBadScene;
      bad.summary["status"] = "bad_scene";
      bad.summary["error"] = "cannot write " + m_opt.csvPath;
      return bad;
    }
    m_csv << kCsvHeader << "\n";
  }
  m_start = m_lastProgress = Clock::now();
  m_cpuStart = std::clock();
  const double dt = m_scene.dt;
  const long long N = m_scene.steps;
  if (!penalty()) {
    Row r;
    direct(r);
    track(r.total);
    writeRow(r);
  }
  while (m_done < N && !m_blewUp) {
    const long long want = std::min(m_scene.substeps, N - m_done);
    if (m_scene.substeps == 1) {
      m_world.stepSimulation(dt, 0, dt);
    } else {
      // Fixed steps of dt; a step that rounding leaves over is taken by the next call.
      m_world.stepSimulation(static_cast<double>(want) * dt, static_cast<int>(want), dt);
    }
    progress(false);
  }
  progress(true);

  // The final state.
  Row last;
  last.step = m_done;
  if (penalty() && !m_blewUp) {
    m_world.performDiscreteCollisionDetection();
    btConstraintSolver* stage = m_world.getConstraintSolver();
    stage->prepareSolve(m_world.getNumCollisionObjects(), m_dispatcher.getNumManifolds());
    const bullet_ext::EnergyLedger e = m_contact->ledger();
    stage->allSolved(m_world.getSolverInfo(), nullptr);
    fromLedger(e, last);
    momenta(last.p, last.L);
    m_maxContacts = std::max(m_maxContacts, e.contacts);
  } else {
    direct(last);
  }
  track(last.total);
  writeRow(last);
  m_csv.flush();
  const double wall = std::chrono::duration<double>(Clock::now() - m_start).count();
  const double cpu = static_cast<double>(std::clock() - m_cpuStart) / CLOCKS_PER_SEC;

  std::vector<std::string> warnings = m_scene.warnings;
  if (m_contact) {
    for (const std::string& w : m_contact->warnings()) warnings.push_back(w);
  }
  if (m_worstStep >= 0) {
    warnings.push_back("dt " + fmt(dt) + " exceeds " + fmt(m_scene.contact.safeTimeStepFraction) +
                       " × the critical time step " + fmt(m_worstCritical) + " (at step " +
                       std::to_string(m_worstStep) +
                       ", the worst seen): the contacts are under-resolved; use dt < " +
                       fmt(m_scene.contact.safeTimeStepFraction * m_worstCritical));
  }
  if (m_containedStep >= 0) {
    warnings.push_back("step " + std::to_string(m_containedStep) + ": " +
                       std::to_string(m_containedPairs) +
                       " pair(s) with one body wholly inside the other: the overlap model gives no "
                       "restoring force there (reduce dt or stiffen the contact)");
  }
  if (m_maxOverlap > kDeepOverlapRatio) {
    warnings.push_back(
        "step " + std::to_string(m_maxOverlapStep) + ": an overlap reached " +
        fmt(m_maxOverlap, 3) + " of the smaller body's volume (above " + fmt(kDeepOverlapRatio) +
        "): contacts this deep are outside the small-overlap regime; stiffen the contact (kn)");
  }
  if (m_haveE0 && m_E0 == 0) {
    warnings.push_back("the initial energy is 0 J: max_rel_energy_error is not defined (null); "
                       "max_abs_energy_error is " + fmt(m_maxAbsErr) + " J");
  }
  if (m_blewUp) warnings.push_back(m_blowUpWarning);
  if (m_csv.is_open() && !m_csv) warnings.push_back("--out " + m_opt.csvPath + ": writing failed");

  ojson s;
  s["method"] = methodName(m_scene.contact.method);
  s["dimension"] = m_scene.dimension;
  s["steps"] = m_done;
  s["steps_requested"] = N;
  s["dt"] = dt;
  s["substeps"] = m_scene.substeps;
  s["sim_time"] = static_cast<double>(m_done) * dt;
  s["wall_seconds"] = wall;
  s["cpu_seconds"] = cpu;  // the process's processor time: on a shared machine, the cost
  s["steps_per_second"] = wall > 0 ? number(static_cast<double>(m_done) / wall) : ojson(nullptr);
  s["energy_initial"] = m_haveE0 ? number(m_E0) : ojson(nullptr);
  s["energy_final"] = number(m_lastE);
  s["max_rel_energy_error"] =
      m_haveE0 && m_E0 != 0 ? number(m_maxAbsErr / std::abs(m_E0)) : ojson(nullptr);
  s["max_abs_energy_error"] = m_haveE0 ? number(m_maxAbsErr) : ojson(nullptr);
  s["critical_dt"] = m_minCritical > 0 ? number(m_minCritical) : ojson(nullptr);
  // Measured for volume-model pairs only: the penetration methods compute no overlap volume.
  s["max_overlap_ratio"] =
      m_scene.contact.method == Method::Volume ? number(m_maxOverlap) : ojson(nullptr);
  s["max_contacts"] = m_maxContacts;
  s["status"] = m_blewUp ? "blew_up" : "ok";
  s["out"] = m_opt.csvPath.empty() ? ojson(nullptr) : ojson(m_opt.csvPath);
  s["warnings"] = warnings;
  ojson bodies = ojson::array();
  for (const Body& b : m_bodies) bodies.push_back(bodySummary(b));
  s["bodies"] = bodies;

  if (!m_opt.quiet) {  // the scene's own warnings were printed before the run
    for (std::size_t i = m_scene.warnings.size(); i < warnings.size(); ++i)
      m_err << "run_scene: " << m_opt.source << ": warning: " << warnings[i] << "\n";
  }
  RunResult result;
  result.exitStatus = m_blewUp ? kExitBlewUp : kExitOk;
  result.summary = std::move(s);
  return result;
}

}  // namespace

RunResult runSceneCollect(const Scene& scene, const RunOptions& opt, std::ostream& err) {
  RunResult failed;
  try {
    auto runner = std::make_unique<Runner>(scene, opt, err);
    runner->build();
    return runner->run();
  } catch (const bullet_ext::InvalidInput& e) {
    err << "run_scene: " << opt.source << ": " << e.what() << "\n";
    failed.exitStatus = kExitBadScene;
    failed.summary["status"] = "bad_scene";
    failed.summary["error"] = e.what();
  } catch (const std::exception& e) {
    err << "run_scene: " << opt.source << ": internal error: " << e.what() << "\n";
    failed.exitStatus = kExitBlewUp;
    failed.summary["status"] = "blew_up";
    failed.summary["error"] = std::string("internal error: ") + e.what();
  }
  return failed;
}

int runScene(const Scene& scene, const RunOptions& opt, std::ostream& out, std::ostream& err) {
  const RunResult r = runSceneCollect(scene, opt, err);
  // A scene that never ran prints no summary (its problem went to `err`).
  if (r.summary.contains("method")) {
    out << r.summary.dump(-1, ' ', false, ojson::error_handler_t::replace) << "\n" << std::flush;
  }
  return r.exitStatus;
}

}  // namespace run_scene
