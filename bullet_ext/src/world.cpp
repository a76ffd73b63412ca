// The installed world: shapes, pair slots, the force stage's computation, install/uninstall.
#include <BulletCollision/CollisionDispatch/btCollisionConfiguration.h>
#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionShapes/btBox2dShape.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btConvex2dShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/CollisionShapes/btConvexPointCloudShape.h>
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <BulletCollision/CollisionShapes/btMultiSphereShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletCollision/CollisionShapes/btStaticPlaneShape.h>
#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>
#include <LinearMath/btPoolAllocator.h>
#include <bullet_ext/bullet_mesh.h>
#include <bullet_ext/bullet_smooth_shapes.h>
#include <bullet_ext/sphere.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>

#include "compound_algorithm.h"
#include "number_text.h"
#include "padded_broadphase.h"
#include "volume_algorithm.h"
#include "world_impl.h"

namespace bullet_ext {
namespace {

// Read access to the world's solver ownership flag: setConstraintSolver frees an owned
// solver, so install clears the flag first and uninstall puts it back.
struct SolverOwnership : btDiscreteDynamicsWorld {
  using btDiscreteDynamicsWorld::m_ownsConstraintSolver;
};
bool& ownsSolver(btDiscreteDynamicsWorld& w) {
  return w.*(&SolverOwnership::m_ownsConstraintSolver);
}

// The dispatcher's create function of a pair of shape types, as registered (the collision
// configuration's default, or whatever the application registered since): install keeps the
// ones it replaces, hands them the pairs it does not take, and puts them back.
struct DispatchTable : btCollisionDispatcher {
  using btCollisionDispatcher::m_doubleDispatchContactPoints;
};
btCollisionAlgorithmCreateFunc* registeredCreateFunc(btCollisionDispatcher& d, int a, int b) {
  return (d.*(&DispatchTable::m_doubleDispatchContactPoints))[a][b];
}

// The worlds with volume contact installed (install refuses a second one whatever the world's
// solver has become since).
std::mutex gInstalledMutex;
std::set<const btDiscreteDynamicsWorld*> gInstalled;

void requireBody(const btCollisionObject* body, const char* call) {
  if (body == nullptr) throw InvalidInput(std::string(call) + ": the body is null");
}

// The shape types the volume model handles, and which of them are planar.
constexpr int kSolidTypes[] = {
    BOX_SHAPE_PROXYTYPE,    CONVEX_HULL_SHAPE_PROXYTYPE, CONVEX_POINT_CLOUD_SHAPE_PROXYTYPE,
    SPHERE_SHAPE_PROXYTYPE, CYLINDER_SHAPE_PROXYTYPE,    CAPSULE_SHAPE_PROXYTYPE,
    CONE_SHAPE_PROXYTYPE,   MULTI_SPHERE_SHAPE_PROXYTYPE};
constexpr int kPlanarTypes[] = {CONVEX_2D_SHAPE_PROXYTYPE, BOX_2D_SHAPE_PROXYTYPE};
// Static meshes and height fields, the solids they bound (mesh_solid.h), against every
// solid type.
constexpr int kMeshTypes[] = {TRIANGLE_MESH_SHAPE_PROXYTYPE, TERRAIN_SHAPE_PROXYTYPE};
// The solid types whose entry is a polyhedron (every solid type but the sphere).
bool polyhedral(int type) {
  return type != SPHERE_SHAPE_PROXYTYPE &&
         std::find(std::begin(kSolidTypes), std::end(kSolidTypes), type) != std::end(kSolidTypes);
}

std::string num(double x) {
  return numberText(x, 17);
}

// 2D convex hull (counter-clockwise, collinear points dropped) of a planar point set.
std::vector<Vec2> hull2d(std::vector<Vec2> p) {
  std::sort(p.begin(), p.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Vec2> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross2(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross2(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k > 1 ? k - 1 : k);
  return h;
}

ShapeEntry::Key keyOf(const btCollisionShape* s) {
  ShapeEntry::Key k;
  k.type = s->getShapeType();
  k.scaling = s->getLocalScaling();
  switch (k.type) {
    case BOX_SHAPE_PROXYTYPE:
      k.size = static_cast<const btBoxShape*>(s)->getHalfExtentsWithMargin();
      break;
    case BOX_2D_SHAPE_PROXYTYPE:
      k.size = static_cast<const btBox2dShape*>(s)->getHalfExtentsWithMargin();
      break;
    case SPHERE_SHAPE_PROXYTYPE:
      k.size = btVector3(static_cast<const btSphereShape*>(s)->getRadius(), 0, 0);
      break;
    case CYLINDER_SHAPE_PROXYTYPE:
    case CAPSULE_SHAPE_PROXYTYPE:
    case CONE_SHAPE_PROXYTYPE: {
      const auto* c = static_cast<const btConvexInternalShape*>(s);
      k.size = c->getImplicitShapeDimensions();
      k.extra = c->getMargin();
      break;
    }
    case MULTI_SPHERE_SHAPE_PROXYTYPE: {
      const auto* m = static_cast<const btMultiSphereShape*>(s);
      k.extra = m->getSphereCount();
      if (m->getSphereCount() > 0)
        k.size = m->getSpherePosition(0) + btVector3(m->getSphereRadius(0), 0, 0);
      break;
    }
    case CONVEX_HULL_SHAPE_PROXYTYPE: {
      const auto* h = static_cast<const btConvexHullShape*>(s);
      k.points = h->getUnscaledPoints();
      k.extra = h->getNumPoints();
      h->getNonvirtualAabb(btTransform::getIdentity(), k.size2, k.size, 0);
      break;
    }
    case CONVEX_POINT_CLOUD_SHAPE_PROXYTYPE: {
      const auto* c = static_cast<const btConvexPointCloudShape*>(s);
      k.points = c->getUnscaledPoints();
      k.extra = c->getNumPoints();
      c->getNonvirtualAabb(btTransform::getIdentity(), k.size2, k.size, 0);
      break;
    }
    case TRIANGLE_MESH_SHAPE_PROXYTYPE:
      k.points = static_cast<const btBvhTriangleMeshShape*>(s)->getMeshInterface();
      break;
    case TERRAIN_SHAPE_PROXYTYPE:
      k.points = s;
      break;
    case STATIC_PLANE_PROXYTYPE: {
      const auto* p = static_cast<const btStaticPlaneShape*>(s);
      k.size = p->getPlaneNormal();
      k.extra = p->getPlaneConstant();
      break;
    }
    case CONVEX_2D_SHAPE_PROXYTYPE: {
      const btConvexShape* child = static_cast<const btConvex2dShape*>(s)->getChildShape();
      k.points = child;
      if (child->getShapeType() == CONVEX_HULL_SHAPE_PROXYTYPE) {
        const auto* h = static_cast<const btConvexHullShape*>(child);
        k.extra = h->getNumPoints();
        if (h->getNumPoints() > 0) k.size = h->getUnscaledPoints()[0] * h->getLocalScaling();
      }
      break;
    }
    default:
      break;
  }
  return k;
}

ShapeEntry buildShape(const btCollisionShape* s, double tessellationTolerance) {
  ShapeEntry e;
  e.key = keyOf(s);
  switch (s->getShapeType()) {
    case BOX_SHAPE_PROXYTYPE:
      e.polyhedron = makePolyhedron(*static_cast<const btBoxShape*>(s));
      break;
    case CONVEX_HULL_SHAPE_PROXYTYPE: {
      const auto& hull = *static_cast<const btConvexHullShape*>(s);
      // A hull beyond the polyhedron capacity is simplified to the tessellation tolerance.
      if (hull.getNumPoints() <= kMaxPolyhedronVertices) {
        e.polyhedron = makePolyhedron(hull);
      } else {
        const SimplifiedHull h =
            simplifiedHull(hull, tessellationTolerance > 0 ? tessellationTolerance : 1e-3);
        e.polyhedron = h.polyhedron;
        e.smooth = h.simplified;
      }
      e.skin = s->getMargin();
      break;
    }
    case CYLINDER_SHAPE_PROXYTYPE:
    case CAPSULE_SHAPE_PROXYTYPE:
    case CONE_SHAPE_PROXYTYPE:
    case MULTI_SPHERE_SHAPE_PROXYTYPE: {
      // Smooth shapes: a body-fixed tessellation, made once (tessellation.h).
      TessellationDef def = defaultTessellationDef();
      def.tolerance = tessellationTolerance;
      Tessellation t = makeSmoothPolyhedron(*s, def);
      e.polyhedron = std::move(t.polyhedron);
      e.smooth = true;
      e.refinable = s;
      e.tolerance = t.tolerance * t.size;
      e.segments = t.segments;
      const SmoothShape k = smoothShapeOf(*s).shape;
      e.curvatureRadius = smoothShapeCurvatureRadius(k);
      e.patchInscribed = k.kind == SmoothShapeKind::Capsule ||
                         (k.kind == SmoothShapeKind::MultiSphere && k.centers.size() > 1);
      // Bullet's cylinder, capsule and multi-sphere surfaces are the geometric ones (their
      // margins are inside); its cone is inflated by its margin, which the depths lose.
      e.skin = s->getShapeType() == CONE_SHAPE_PROXYTYPE ? s->getMargin() : 0.0;
      break;
    }
    case CONVEX_POINT_CLOUD_SHAPE_PROXYTYPE: {
      const auto* c = static_cast<const btConvexPointCloudShape*>(s);
      std::vector<Vec3> pts;
      for (int i = 0; i < c->getNumPoints(); ++i)
        pts.push_back(toEigen(c->getUnscaledPoints()[i] * e.key.scaling));
      e.polyhedron = makeConvexHull(pts, "btConvexPointCloudShape");
      e.skin = s->getMargin();
      break;
    }
    case SPHERE_SHAPE_PROXYTYPE: {
      // Bullet's sphere: the radius it reports (the first component of its local scaling
      // applies; a sphere does not scale non-uniformly).
      e.kind = ShapeEntry::Kind::Sphere;
      e.radius = static_cast<const btSphereShape*>(s)->getRadius();
      validateRadius(e.radius, "btSphereShape radius");
      break;
    }
    case TRIANGLE_MESH_SHAPE_PROXYTYPE:
      e.kind = ShapeEntry::Kind::Mesh;
      e.mesh = std::make_shared<MeshSolid>(
          makeMeshSolid(*static_cast<const btBvhTriangleMeshShape*>(s), defaultMeshSolidDef(),
                        "btBvhTriangleMeshShape"));
      break;
    case TERRAIN_SHAPE_PROXYTYPE:
      e.kind = ShapeEntry::Kind::Mesh;
      e.mesh = std::make_shared<MeshSolid>(
          makeMeshSolid(*static_cast<const btHeightfieldTerrainShape*>(s), defaultMeshSolidDef(),
                        "btHeightfieldTerrainShape"));
      break;
    case STATIC_PLANE_PROXYTYPE: {
      const auto* p = static_cast<const btStaticPlaneShape*>(s);
      const Vec3 n = toEigen(p->getPlaneNormal());
      if (!(n.norm() > 0) || !n.allFinite())
        throw InvalidInput("btStaticPlaneShape: the normal is zero or not finite");
      e.kind = ShapeEntry::Kind::Plane;
      e.plane.n = n.normalized();
      e.plane.d = p->getPlaneConstant() / n.norm();
      break;
    }
    case BOX_2D_SHAPE_PROXYTYPE: {
      const btVector3 h = static_cast<const btBox2dShape*>(s)->getHalfExtentsWithMargin();
      e.kind = ShapeEntry::Kind::Polygon;
      e.polygon = makeRectangle(Vec2(h.x(), h.y()), "btBox2dShape");
      break;
    }
    case CONVEX_2D_SHAPE_PROXYTYPE: {
      const btConvexShape* child = static_cast<const btConvex2dShape*>(s)->getChildShape();
      std::vector<Vec2> pts;
      if (child->getShapeType() == CONVEX_HULL_SHAPE_PROXYTYPE) {
        const auto* h = static_cast<const btConvexHullShape*>(child);
        for (int i = 0; i < h->getNumPoints(); ++i) {
          const btVector3 q = h->getUnscaledPoints()[i] * h->getLocalScaling();
          pts.emplace_back(q.x(), q.y());
        }
      } else if (child->getShapeType() == BOX_SHAPE_PROXYTYPE) {
        const btVector3 h = static_cast<const btBoxShape*>(child)->getHalfExtentsWithMargin();
        pts = {{-h.x(), -h.y()}, {h.x(), -h.y()}, {h.x(), h.y()}, {-h.x(), h.y()}};
      } else {
        throw InvalidInput("btConvex2dShape: the child must be a btConvexHullShape or btBoxShape");
      }
      e.kind = ShapeEntry::Kind::Polygon;
      e.polygon = makePolygon(hull2d(pts), "btConvex2dShape");
      // No skin in 2D: Bullet's detectors find in-plane normals for flat shapes only through
      // their margins (with the margin taken off, overlapping flat polygons report depths
      // along z, which the planar bodies cannot feel).
      break;
    }
    default:
      throw InvalidInput("shape type " + std::to_string(s->getShapeType()) +
                         " is not handled by volume contact");
  }
  return e;
}

bool handled(int type) {
  for (int t : kSolidTypes)
    if (t == type) return true;
  for (int t : kPlanarTypes)
    if (t == type) return true;
  for (int t : kMeshTypes)
    if (t == type) return true;
  return type == STATIC_PLANE_PROXYTYPE;
}

// Every shape an object uses, compound children included.
void forEachShape(const btCollisionShape* s,
                  const std::function<void(const btCollisionShape*)>& f) {
  if (s->getShapeType() == COMPOUND_SHAPE_PROXYTYPE) {
    const auto* c = static_cast<const btCompoundShape*>(s);
    for (int i = 0; i < c->getNumChildShapes(); ++i) forEachShape(c->getChildShape(i), f);
  } else {
    f(s);
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Definitions

WorldContactDef defaultWorldContactDef() {
  return WorldContactDef{};
}

Material combineMaterials(const Material& a, const Material& b) {
  // An unset value (negative) takes the other's; both unset stay unset.
  const auto pick = [](double x, double y) { return x < 0 ? y : y < 0 ? x : -1.0; };
  Material m;
  m.friction = a.friction >= 0 && b.friction >= 0 ? std::sqrt(a.friction * b.friction)
                                                  : pick(a.friction, b.friction);
  m.restitution = a.restitution >= 0 && b.restitution >= 0
                      ? std::min(a.restitution, b.restitution)
                      : pick(a.restitution, b.restitution);
  return m;
}

void validateWorldContactDef(const WorldContactDef& d) {
  validatePotential(d.potential, "def.potential");
  if (!(d.restitution >= 0.0 && d.restitution <= 1.0)) {
    throw InvalidInput("def.restitution must lie in [0, 1], got " + num(d.restitution));
  }
  if (!(d.friction >= 0.0) || !std::isfinite(d.friction)) {
    throw InvalidInput("def.friction must be finite and not negative, got " + num(d.friction));
  }
  if (!(d.tangentialStiffnessRatio > 0.0) || !std::isfinite(d.tangentialStiffnessRatio)) {
    throw InvalidInput("def.tangentialStiffnessRatio must be positive and finite, got " +
                       num(d.tangentialStiffnessRatio));
  }
  // The penetration law serves the penetration method, §3 spheres and per-body overrides.
  if (!(d.penetrationKn > 0.0) || !std::isfinite(d.penetrationKn)) {
    throw InvalidInput("def.penetrationKn must be positive and finite, got " +
                       num(d.penetrationKn));
  }
  if (!(d.penetrationExponent >= 1.0) || !std::isfinite(d.penetrationExponent)) {
    throw InvalidInput("def.penetrationExponent must be at least 1, got " +
                       num(d.penetrationExponent));
  }
  if (!(d.tessellationTolerance >= 0.0 && d.tessellationTolerance < 0.5)) {
    throw InvalidInput("def.tessellationTolerance must lie in [0, 0.5) (0: automatic), got " +
                       num(d.tessellationTolerance));
  }
  if (!(d.patchDepth > 0.0 && d.patchDepth <= 0.5)) {
    throw InvalidInput("def.patchDepth must lie in (0, 0.5], got " + num(d.patchDepth));
  }
  if (!(d.patchHalfAngle >= 0.0 && d.patchHalfAngle < 3.14159265358979323846)) {
    throw InvalidInput("def.patchHalfAngle must lie in [0, pi) radians (0: automatic), got " +
                       num(d.patchHalfAngle));
  }
  if (!(d.refinementGap >= 0.0) || !std::isfinite(d.refinementGap)) {
    throw InvalidInput("def.refinementGap must be finite and not negative (0: automatic), got " +
                       num(d.refinementGap));
  }
  if (static_cast<int>(d.method) < 0 || d.method > ContactMethod::Penetration) {
    throw InvalidInput("def.method is not a ContactMethod: " +
                       std::to_string(static_cast<int>(d.method)));
  }
  if (static_cast<int>(d.selection) < 0 || d.selection > PairSelection::Filter) {
    throw InvalidInput("def.selection is not a PairSelection: " +
                       std::to_string(static_cast<int>(d.selection)));
  }
  if (static_cast<int>(d.sphereModel) < 0 || d.sphereModel > SphereModel::Penetration) {
    throw InvalidInput("def.sphereModel is not a SphereModel: " +
                       std::to_string(static_cast<int>(d.sphereModel)));
  }
  if (static_cast<int>(d.penetrationDetector) < 0 ||
      d.penetrationDetector > PenetrationDetector::Mpr) {
    throw InvalidInput("def.penetrationDetector is not a PenetrationDetector: " +
                       std::to_string(static_cast<int>(d.penetrationDetector)));
  }
  if (d.selection == PairSelection::Filter && !d.filter) {
    throw InvalidInput("def.selection is Filter but def.filter is empty");
  }
  if (!(d.safeTimeStepFraction > 0.0 && d.safeTimeStepFraction <= 1.0)) {
    throw InvalidInput("def.safeTimeStepFraction must lie in (0, 1], got " +
                       num(d.safeTimeStepFraction));
  }
}

// ---------------------------------------------------------------------------------------
// The installed world

ContactWorldImpl::ContactWorldImpl(btDiscreteDynamicsWorld& world, const WorldContactDef& def)
    : m_world(world), m_def(def) {
  m_faceExponent = faceForceExponent(def.potential);
  m_contactDef.potential = def.potential;
  m_contactDef.computeEnergy = def.computeEnergy;
  m_contactDef.computeContactPoint = true;
  m_records.reserve(1024);
  m_accum.reserve(1024);
  m_reports.reserve(1024);
  m_taken.reserve(1024);
  m_contacts.reserve(1024);
  m_minVolumes.reserve(1024);
}

ContactWorldImpl::~ContactWorldImpl() = default;

void ContactWorldImpl::warn(const std::string& message) {
  if (std::find(m_warnings.begin(), m_warnings.end(), message) == m_warnings.end() &&
      m_warnings.size() < 100) {
    m_warnings.push_back(message);
  }
}

const ShapeEntry* ContactWorldImpl::shape(const btCollisionShape* s,
                                          const btCollisionObject* body) {
  const ShapeEntry::Key key = keyOf(s);
  auto it = m_shapes.find(s);
  if (it != m_shapes.end() && it->second.key == key) return &it->second;
  if (auto bad = m_badShapes.find(s); bad != m_badShapes.end() && bad->second == key)
    return nullptr;
  try {
    return &store(s, buildShape(s, m_def.tessellationTolerance));
  } catch (const InvalidInput& e) {
    // Mid-step: never throw. The pair is skipped and the problem reported once.
    m_badShapes[s] = key;
    const std::string who =
        body ? "collision object " + std::to_string(body->getWorldArrayIndex()) + ": " : "";
    warn(who + "shape skipped by volume contact: " + e.what());
    return nullptr;
  }
}

const ShapeEntry& ContactWorldImpl::store(const btCollisionShape* s, ShapeEntry e) {
  ShapeEntry& stored = m_shapes[s] = std::move(e);
  // A new polyhedron: cached reaches are stale, and one reaching beyond the broadphase's own
  // padding needs the AABBs given again (padded_broadphase.h).
  ++m_reachGeneration;
  if (entryReach(stored) + gapShare(stored) > gContactBreakingThreshold) m_aabbsStale = true;
  return stored;
}

void ContactWorldImpl::prebuild(const btCollisionShape* s) {
  store(s, buildShape(s, m_def.tessellationTolerance));
}

double ContactWorldImpl::aabbReach(const btCollisionShape* s, const btCollisionObject* body) {
  // Only tessellated shapes and simplified hulls reach beyond their AABBs (buildShape); the
  // others are not built for the question.
  switch (s->getShapeType()) {
    case CONVEX_HULL_SHAPE_PROXYTYPE:
    case CYLINDER_SHAPE_PROXYTYPE:
    case CAPSULE_SHAPE_PROXYTYPE:
    case CONE_SHAPE_PROXYTYPE:
    case MULTI_SPHERE_SHAPE_PROXYTYPE:
    case COMPOUND_SHAPE_PROXYTYPE:
      break;
    default:
      return 0.0;
  }
  if (s->getShapeType() == COMPOUND_SHAPE_PROXYTYPE) {
    const auto* c = static_cast<const btCompoundShape*>(s);
    double reach = 0.0;
    for (int i = 0; i < c->getNumChildShapes(); ++i)
      reach = std::max(reach, aabbReach(c->getChildShape(i), body));
    return reach;
  }
  const ShapeEntry* e = shape(s, body);
  if (!e) return 0.0;
  return entryReach(*e) + gapShare(*e);
}

double ContactWorldImpl::broadphaseReach(const btCollisionObject* body) {
  // A body that never takes the volume or penetration model keeps Bullet's AABB: no contact
  // response, Bullet's model asked for, or not flagged when pairs are selected by flags.
  if (!body->hasContactResponse() || bodyModel(body) == BodyModel::Bullet) return 0.0;
  if (m_def.selection == PairSelection::Flagged) {
    auto f = m_flags.find(body);
    if (f == m_flags.end() || !f->second) return 0.0;
  }
  return body->getCollisionShape() ? aabbReach(body->getCollisionShape(), body) : 0.0;
}

double ContactWorldImpl::gapShare(const ShapeEntry& e) const {
  // With refined patches a pair must also exist from when its polyhedra come within the
  // refinement gap (patchShapes), or it would arrive overlapping and keep the coarse ones.
  // Each side pads by its own share: refinementGap · size, or 4 · tolerance.
  if (!m_def.refinePatches || !e.refinable) return 0.0;
  return m_def.refinementGap > 0 ? m_def.refinementGap * e.polyhedron.size : 4.0 * e.tolerance;
}

void ContactWorldImpl::beginStep() {
  if (m_stageSolver != nullptr && m_world.getConstraintSolver() != m_stageSolver) {
    warn("the world's constraint solver was replaced after install: the volume contact forces "
         "are not applied (replace the solver before install, or destroy the handle, replace it "
         "and install again)");
  }
  // A pair's algorithm is chosen when the pair is made, by the bodies' flags then. Regression:
  // a sensor (CF_NO_CONTACT_RESPONSE) whose flag was cleared kept Bullet's algorithm, and
  // rested on Bullet's impulses without a word.
  constexpr int kResponseFlags = btCollisionObject::CF_NO_CONTACT_RESPONSE |
                                 btCollisionObject::CF_STATIC_OBJECT |
                                 btCollisionObject::CF_KINEMATIC_OBJECT;
  const btCollisionObjectArray& objs = m_world.getCollisionObjectArray();
  m_seenFlags.resize(static_cast<size_t>(objs.size()), SeenFlags{nullptr, 0});
  for (int i = 0; i < objs.size(); ++i) {
    btCollisionObject* o = objs[i];
    const int flags = o->getCollisionFlags() & kResponseFlags;
    SeenFlags& seen = m_seenFlags[static_cast<size_t>(i)];
    if (seen.body == o && seen.flags != flags && o->getBroadphaseHandle()) {
      m_world.getBroadphase()->getOverlappingPairCache()->cleanProxyFromPairs(
          o->getBroadphaseHandle(), m_world.getDispatcher());
    }
    seen = {o, flags};
  }
}

void ContactWorldImpl::refreshAabbs() {
  const btCollisionObjectArray& objs = m_world.getCollisionObjectArray();
  for (int i = 0; i < objs.size(); ++i)
    if (objs[i]->getBroadphaseHandle()) m_world.updateSingleAabb(objs[i]);
}

double ContactWorldImpl::entryReach(const ShapeEntry& e) const {
  // A tessellation's vertices lie within its achieved tolerance of the true surface, which
  // getAabb bounds; so do a refined patch's, within its own (the larger of its patch and
  // outside tolerances, which may exceed the coarse one: its vertex offsets are its own).
  if (!e.smooth) return 0.0;
  double reach = e.tolerance;
  if (e.refinable) {
    if (auto it = m_patchReach.find(e.refinable); it != m_patchReach.end())
      reach = std::max(reach, it->second);
  }
  return reach;
}

void ContactWorldImpl::notePatchReach(const btCollisionShape& shape, double reach) {
  double& r = m_patchReach[&shape];
  if (!(reach > r)) return;
  r = reach;
  ++m_reachGeneration;
  m_aabbsStale = true;
}

bool ContactWorldImpl::selects(const btCollisionObject* a, const btCollisionObject* b) const {
  switch (m_def.selection) {
    case PairSelection::All:
      return true;
    case PairSelection::Flagged: {
      auto fa = m_flags.find(a), fb = m_flags.find(b);
      return fa != m_flags.end() && fa->second && fb != m_flags.end() && fb->second;
    }
    case PairSelection::Filter:
      return m_def.filter(a, b);
  }
  return false;
}

btCollisionAlgorithmCreateFunc* ContactWorldImpl::defaultCreateFunc(int t0, int t1) const {
  if (btCollisionAlgorithmCreateFunc* f = m_previousFunc[t0][t1]) return f;
  auto* dispatcher = static_cast<btCollisionDispatcher*>(m_world.getDispatcher());
  return dispatcher->getCollisionConfiguration()->getCollisionAlgorithmCreateFunc(t0, t1);
}

bool ContactWorldImpl::takesPair(const btCollisionAlgorithmConstructionInfo& ci,
                                 const btCollisionObjectWrapper* w0,
                                 const btCollisionObjectWrapper* w1) const {
  const btCollisionObject* o0 = w0->getCollisionObject();
  const btCollisionObject* o1 = w1->getCollisionObject();
  // Rigid bodies and plain collision objects only: the force stage writes into btRigidBody,
  // so multibody links, soft bodies and ghosts keep Bullet's algorithms. Regression: a
  // multibody link's pairs were taken, and it fell through the floor.
  const auto rigid = [](const btCollisionObject* o) {
    const int t = o->getInternalType();
    return t == btCollisionObject::CO_RIGID_BODY || t == btCollisionObject::CO_COLLISION_OBJECT;
  };
  return rigid(o0) && rigid(o1) && selects(o0, o1) && pairModel(o0, o1) != BodyModel::Bullet &&
         ci.m_dispatcher1->needsResponse(o0, o1);
}

btCollisionAlgorithm* ContactWorldImpl::defaultAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                         const btCollisionObjectWrapper* w0,
                                                         const btCollisionObjectWrapper* w1) const {
  return defaultCreateFunc(w0->getCollisionShape()->getShapeType(),
                           w1->getCollisionShape()->getShapeType())
      ->CreateCollisionAlgorithm(ci, w0, w1);
}

PairSlot* ContactWorldImpl::newSlot() {
  if (!m_freeSlots.empty()) {
    PairSlot* s = m_freeSlots.back();
    m_freeSlots.pop_back();
    s->~PairSlot();
    new (s) PairSlot();
    s->live = true;
    return s;
  }
  m_slotStore.emplace_back();
  m_slotStore.back().live = true;
  return &m_slotStore.back();
}

void ContactWorldImpl::freeSlot(PairSlot* slot) {
  // A pair that ends without a last dispatch (a compound's child pair) lets its springs go.
  if (slot->state.touching) m_dissipatedFriction += slot->state.springEnergy;
  // A record of this step may still point at it: neutralise.
  if (slot->recordedStep == m_ledger.step && slot->recordIndex >= 0)
    m_records[slot->recordIndex].slot = nullptr;
  slot->live = false;
  slot->energy = 0.0;
  m_freeSlots.push_back(slot);
}

void ContactWorldImpl::record(const PairRecord& r) {
  // A second dispatch in the same step (a user's own performDiscreteCollisionDetection)
  // replaces the pair's record instead of adding a second one.
  PairSlot* s = r.slot;
  if (s->recordedStep == m_ledger.step && s->recordIndex >= 0) {
    m_records[s->recordIndex] = r;
    return;
  }
  s->recordedStep = m_ledger.step;
  s->recordIndex = static_cast<int>(m_records.size());
  s->bodyA = r.bodyA;
  s->bodyB = r.bodyB;
  m_records.push_back(r);
}

void ContactWorldImpl::release(PairSlot* slot) {
  // A record of this step (an earlier dispatch in the same step) no longer holds.
  if (slot->recordedStep == m_ledger.step && slot->recordIndex >= 0) {
    m_records[slot->recordIndex].slot = nullptr;
    slot->recordIndex = -1;
  }
  slot->energy = 0.0;
  if (slot->state.touching) {
    m_dissipatedFriction += slot->state.springEnergy;
    slot->state = PairState();
  }
}

namespace {
// A plane given in F's frame (its solid side n·x ≤ d), expressed in G's frame.
Plane3 planeInFrame(const Plane3& plane_F, const Pose3& X_WF, const Pose3& X_WG) {
  const Vec3 n_W = X_WF.R * plane_F.n;
  Plane3 p;
  p.n = X_WG.R.transpose() * n_W;
  p.d = plane_F.d + n_W.dot(X_WF.p - X_WG.p);
  return p;
}
}  // namespace

// Adaptive patches. The switching rule (WorldContactDef::refinePatches):
//   - distances are bounded from below by separations along an axis u from A to B: the least
//     u·x over B less the greatest over A (any unit axis gives a lower bound). The pair keeps
//     the best axis it last found; each step costs one pass over both bodies' vertices along
//     it. Only when that says "within the gap" while the pair is coarse is the best face axis
//     searched (faceSeparation3: every face plane of either body against the other's vertices;
//     for a sphere, the polyhedron's face planes against its centre; for a plane, its normal);
//   - the patch of each refinable body is centred on that face's normal, which points from
//     the one body to the other (for a face against a vertex or face, within a facet angle of
//     the normal at the closest points; edge against edge may be farther off);
//   - a refined or blocked pair that stays within the gap along its axis searches again every
//     kPatchSearchEvery steps, so that a pair that has turned or slid apart is recognised;
//   - a switch in either direction is made only at a step where the coarse and the refined
//     polyhedra both have zero overlap, checked with the kernels themselves: the pair's φ is
//     zero before and after, so the switch does no work;
//   - a patch beyond the polyhedron capacity is made again with its tolerance doubled, up to
//     the coarse tolerance (the finest patch that fits).
bool ContactWorldImpl::patchShapes(PairSlot* slot, const ShapeEntry*& sa, const ShapeEntry*& sb,
                                   const btTransform& X_WA_bt, const btTransform& X_WB_bt) {
  using Kind = ShapeEntry::Kind;
  using State = PatchPair::State;
  const bool refineA = sa->refinable != nullptr, refineB = sb->refinable != nullptr;
  if (!m_def.refinePatches || (!refineA && !refineB)) return false;
  // Pairs the rule serves: polyhedra and spheres, against those or a plane.
  const bool kindsServed =
      (sa->kind == Kind::Polyhedron || sa->kind == Kind::Sphere) &&
      (sb->kind == Kind::Polyhedron || sb->kind == Kind::Sphere || sb->kind == Kind::Plane);
  if (!kindsServed) return false;
  if (!slot->patch) slot->patch = std::make_unique<PatchPair>();
  PatchPair& p = *slot->patch;
  // A shape rebuilt since the patches were made (its scaling or size changed): start again.
  if (p.state != State::Coarse && (!(p.keyA == sa->key) || !(p.keyB == sb->key))) {
    p.state = State::Coarse;
    p.haveAxis = false;
  }
  auto use = [&](bool refined) {
    if (!refined) return false;
    if (p.refinedA) sa = &p.a;
    if (p.refinedB) sb = &p.b;
    return true;
  };
  // In contact at the last step: nothing can switch.
  if (p.inContact && p.state != State::Coarse) return use(p.state == State::Refined);

  const Pose3 X_WA = toPose(X_WA_bt), X_WB = toPose(X_WB_bt);
  const Pose3 X_AB = relativePose(X_WA, X_WB);
  // The plane in A's frame (n·x ≤ d solid): the direction from A to it is -n.
  const Plane3 plane_A = sb->kind == Kind::Plane ? planeInFrame(sb->plane, X_WB, X_WA) : Plane3();
  const Vec3& n_A = plane_A.n;
  const double d_A = plane_A.d;
  // The separation along u (A's frame, from A to B); for a plane, A's lowest vertex above it.
  auto along = [&](const Vec3& u) {
    double hiA = sa->kind == Kind::Sphere ? sa->radius : -std::numeric_limits<double>::infinity();
    if (sb->kind == Kind::Plane) {
      double lo = std::numeric_limits<double>::infinity();
      for (const Vec3& v : sa->polyhedron.vertices) lo = std::min(lo, n_A.dot(v) - d_A);
      return lo;
    }
    if (sa->kind != Kind::Sphere)
      for (const Vec3& v : sa->polyhedron.vertices) hiA = std::max(hiA, u.dot(v));
    const Vec3 u_B = X_AB.R.transpose() * u;
    double loB = u.dot(X_AB.p);
    if (sb->kind == Kind::Sphere) {
      loB -= sb->radius;
    } else {
      double m = std::numeric_limits<double>::infinity();
      for (const Vec3& v : sb->polyhedron.vertices) m = std::min(m, u_B.dot(v));
      loB += m;
    }
    return loB - hiA;
  };
  // The best face axis (and its separation).
  auto bestAxis = [&](Vec3& u) {
    if (sb->kind == Kind::Plane) {
      u = -n_A;
      return along(u);
    }
    if (sa->kind == Kind::Sphere || sb->kind == Kind::Sphere) {
      const bool sphereIsA = sa->kind == Kind::Sphere;
      const ShapeEntry& P = sphereIsA ? *sb : *sa;
      const double r = sphereIsA ? sa->radius : sb->radius;
      const Vec3 c_P = sphereIsA ? X_AB.inverse().p : X_AB.p;  // the centre in P's frame
      double best = -std::numeric_limits<double>::infinity();
      Vec3 n_P = Vec3::UnitZ();
      for (const Plane3& pl : P.polyhedron.planes) {
        const double sep = pl.n.dot(c_P) - pl.d - r;
        if (sep > best) best = sep, n_P = pl.n;
      }
      u = sphereIsA ? Vec3(-(X_AB.R * n_P)) : n_P;
      return best;
    }
    const FaceSeparation3 f = faceSeparation3(sa->polyhedron, sb->polyhedron, X_AB);
    u = f.normal_A;
    return f.separation;
  };
  const double sizeA = sa->kind == Kind::Sphere ? sa->radius : sa->polyhedron.size;
  const double sizeB = sb->kind == Kind::Sphere  ? sb->radius
                       : sb->kind == Kind::Plane ? sizeA
                                                 : sb->polyhedron.size;
  const double gap = m_def.refinementGap > 0 ? m_def.refinementGap * std::min(sizeA, sizeB)
                                             : 4.0 * (sa->tolerance + sb->tolerance);
  // Whether the pair overlaps with the given entries (the kernels decide).
  auto overlaps = [&](const ShapeEntry* A, const ShapeEntry* B) {
    PairRecord r{nullptr, nullptr, A, B, X_WA_bt, X_WB_bt, slot, PairKind::Volume};
    Contact3 c;
    double minVolume = 0.0;
    conservativeContact(r, c, minVolume);
    return c.active || c.contained;
  };
  double cached = p.haveAxis ? along(p.axis_A) : -std::numeric_limits<double>::infinity();
  // A refined or blocked pair that stays near (the axis says "within the gap") searches the
  // best axis again now and then, so that a pair that has moved apart along another axis, or
  // turned, is recognised.
  if (p.state != State::Coarse && !(cached > gap) &&
      m_ledger.step - p.searchStep >= kPatchSearchEvery) {
    Vec3 u_A;
    const double best = bestAxis(u_A);
    p.axis_A = u_A;
    p.searchStep = m_ledger.step;
    cached = std::max(cached, best);
  }
  const ShapeEntry* ra = p.refinedA ? &p.a : sa;
  const ShapeEntry* rb = p.refinedB ? &p.b : sb;

  switch (p.state) {
    case State::Refined:
      // Kept within the gap along the approach axis; dropped beyond it once both are apart.
      if (!(cached > gap) || overlaps(ra, rb)) break;
      p.state = State::Coarse;
      p.a = ShapeEntry();
      p.b = ShapeEntry();
      p.refinedA = p.refinedB = false;
      break;
    case State::Blocked:
      if (cached > gap) p.state = State::Coarse;
      break;
    case State::Coarse: {
      if (cached > gap) break;
      Vec3 u_A;
      const double separation = bestAxis(u_A);
      p.axis_A = u_A;
      p.haveAxis = true;
      p.searchStep = m_ledger.step;
      if (separation > gap) break;
      if (!(separation > 0) && overlaps(sa, sb)) {
        p.state = State::Blocked;
        warn(
            "refined patches: a pair came within the refinement gap already overlapping (it "
            "moved farther than the gap in one step); it keeps the coarse polyhedra for this "
            "contact");
        break;
      }
      // The patches, centred on the direction to the other body.
      TessellationDef coarse = defaultTessellationDef();
      coarse.tolerance = m_def.tessellationTolerance;
      auto refine = [&](const ShapeEntry& e, const Vec3& direction, ShapeEntry& out) {
        RefinementDef patch = defaultRefinementDef();
        patch.direction = direction;
        patch.tolerance = tessellationTolerance(
            0.0, m_def.patchDepth,
            e.patchInscribed ? VertexPlacement::Inscribed : VertexPlacement::VolumePreserving);
        if (m_def.patchHalfAngle > 0) {
          patch.halfAngle = m_def.patchHalfAngle;
        } else {
          const double delta = m_def.patchDepth * e.polyhedron.size;
          const double facet = e.segments > 0 ? 2.0 * 3.14159265358979323846 / e.segments : 0.0;
          patch.halfAngle = std::min(3.0 * std::sqrt(2.0 * delta / e.curvatureRadius) + facet,
                                     0.5 * 3.14159265358979323846);
        }
        // The coarse grid is the shape's own (the world's coarse polyhedron), not searched again;
        // capsules and multi-spheres choose theirs for inscribed patches.
        if (!e.patchInscribed) patch.coarseSegments = e.segments;
        const double coarseTolerance = e.tolerance / e.polyhedron.size;
        for (;;) {
          try {
            Tessellation t = makeRefinedSmoothPolyhedron(*e.refinable, coarse, patch);
            out = e;
            out.polyhedron = std::move(t.polyhedron);
            out.tolerance = t.patchTolerance * t.size;
            notePatchReach(*e.refinable, std::max(t.tolerance, t.patchTolerance) * t.size);
            break;
          } catch (const InvalidInput& error) {
            // Beyond the capacity: the finest patch that fits.
            const bool capacity = std::string(error.what()).find("capacity") != std::string::npos;
            if (!capacity || !(patch.tolerance < coarseTolerance)) throw;
            patch.tolerance = std::min(2.0 * patch.tolerance, coarseTolerance);
            warn(
                "refined patches: a patch at the tolerance def.patchDepth asks for exceeds the "
                "polyhedron capacity; the finest patch that fits is used");
          }
        }
        // The early-out's bounding sphere covers the coarse polyhedron too, so that "apart"
        // holds for both.
        ConvexPolyhedron& P = out.polyhedron;
        P.boundingRadius =
            std::max(P.boundingRadius, (P.boundingCenter - e.polyhedron.boundingCenter).norm() +
                                           e.polyhedron.boundingRadius);
      };
      p.keyA = sa->key;
      p.keyB = sb->key;
      const btCollisionShape* building = nullptr;
      try {
        p.refinedA = refineA;
        p.refinedB = refineB;
        if (refineA) {
          building = sa->refinable;
          refine(*sa, u_A, p.a);
        }
        if (refineB) {
          building = sb->refinable;
          refine(*sb, Vec3(-(X_AB.R.transpose() * u_A)), p.b);
        }
      } catch (const InvalidInput&) {
        p.state = State::Blocked;
        p.refinedA = p.refinedB = false;
        p.a = ShapeEntry();
        p.b = ShapeEntry();
        // One message per shape kind, not per direction.
        const btCollisionShape* failed = building;
        warn(std::string("refined patches: no patch could be made for a ") + failed->getName() +
             " (beyond the polyhedron capacity even at the coarse tolerance); the pair keeps "
             "the coarse polyhedra");
        break;
      }
      ra = p.refinedA ? &p.a : sa;
      rb = p.refinedB ? &p.b : sb;
      if (overlaps(ra, rb)) {
        p.state = State::Blocked;
        p.refinedA = p.refinedB = false;
        p.a = ShapeEntry();
        p.b = ShapeEntry();
        warn(
            "refined patches: the refined polyhedra of a pair already overlapped within the "
            "refinement gap; it keeps the coarse polyhedra for this contact (a larger "
            "def.refinementGap avoids it)");
        break;
      }
      p.state = State::Refined;
      break;
    }
  }
  return use(p.state == State::Refined);
}

void ContactWorldImpl::setMaterial(const btCollisionObject* body, const Material& m) {
  requireBody(body, "setMaterial");
  if (!(m.friction < 0 || std::isfinite(m.friction)))
    throw InvalidInput("material.friction must be finite");
  if (m.restitution > 1.0 || !(m.restitution < 0 || std::isfinite(m.restitution))) {
    throw InvalidInput("material.restitution must lie in [0, 1], got " + num(m.restitution));
  }
  m_materials[body] = m;
  ++m_materialVersion;
}

void ContactWorldImpl::setVolumeContact(const btCollisionObject* body, bool enabled) {
  requireBody(body, "setVolumeContact");
  m_flags[body] = enabled;
  m_aabbsStale = true;  // its broadphase padding (broadphaseReach)
  // Existing pairs of this body get their algorithm again from the create functions.
  btBroadphaseProxy* proxy = const_cast<btCollisionObject*>(body)->getBroadphaseHandle();
  if (proxy) {
    m_world.getBroadphase()->getOverlappingPairCache()->cleanProxyFromPairs(
        proxy, m_world.getDispatcher());
  }
}

void ContactWorldImpl::setBodyModel(const btCollisionObject* body, BodyModel model) {
  requireBody(body, "setBodyModel");
  if (static_cast<int>(model) < 0 || model > BodyModel::Bullet) {
    throw InvalidInput("setBodyModel: not a BodyModel: " +
                       std::to_string(static_cast<int>(model)));
  }
  if (model == BodyModel::Default) {
    m_models.erase(body);
  } else {
    m_models[body] = model;
  }
  ++m_materialVersion;
  m_aabbsStale = true;  // its broadphase padding (broadphaseReach)
  // Existing pairs of this body get their algorithm again from the create functions.
  btBroadphaseProxy* proxy = const_cast<btCollisionObject*>(body)->getBroadphaseHandle();
  if (proxy) {
    m_world.getBroadphase()->getOverlappingPairCache()->cleanProxyFromPairs(
        proxy, m_world.getDispatcher());
  }
}

BodyModel ContactWorldImpl::bodyModel(const btCollisionObject* body) const {
  auto it = m_models.find(body);
  return it == m_models.end() ? BodyModel::Default : it->second;
}

BodyModel ContactWorldImpl::pairModel(const btCollisionObject* a,
                                      const btCollisionObject* b) const {
  // Bullet > Penetration > Volume > Default: the enumerators are in that order.
  const BodyModel m = std::max(bodyModel(a), bodyModel(b));
  if (m != BodyModel::Default) return m;
  return m_def.method == ContactMethod::Penetration ? BodyModel::Penetration : BodyModel::Volume;
}

PairKind ContactWorldImpl::pairKind(const btCollisionObject* a, int typeA,
                                    const btCollisionObject* b, int typeB) const {
  const BodyModel m = pairModel(a, b);
  const bool spherePair = (typeA == SPHERE_SHAPE_PROXYTYPE || typeA == STATIC_PLANE_PROXYTYPE) &&
                          (typeB == SPHERE_SHAPE_PROXYTYPE || typeB == STATIC_PLANE_PROXYTYPE);
  if (spherePair) {
    const bool depth = m == BodyModel::Penetration ||
                       (std::max(bodyModel(a), bodyModel(b)) == BodyModel::Default &&
                        m_def.sphereModel == SphereModel::Penetration);
    return depth ? PairKind::SphereDepth : PairKind::Volume;
  }
  // The penetration baseline runs Bullet's convex algorithms: meshes keep the volume model.
  const bool mesh = typeA == TRIANGLE_MESH_SHAPE_PROXYTYPE || typeA == TERRAIN_SHAPE_PROXYTYPE ||
                    typeB == TRIANGLE_MESH_SHAPE_PROXYTYPE || typeB == TERRAIN_SHAPE_PROXYTYPE;
  if (m != BodyModel::Penetration || mesh) return PairKind::Volume;
  // The MPR detector takes the pairs of two polyhedra, or a polyhedron and a plane (always B);
  // pairs with a sphere and planar pairs keep Bullet's detector.
  const bool polyA = polyhedral(typeA),
             polyB = polyhedral(typeB) || typeB == STATIC_PLANE_PROXYTYPE;
  const bool mpr = m_def.penetrationDetector == PenetrationDetector::Mpr && polyA && polyB;
  return mpr ? PairKind::Mpr : PairKind::Manifold;
}

size_t ContactWorldImpl::pairStateBytes() const {
  size_t bytes = sizeof(VolumeContactAlgorithm) + sizeof(PairSlot);
  // Bullet's detector keeps a manifold for every non-sphere pair; MPR keeps none for pairs of
  // polyhedra and planes, the figure given here (pairs with a sphere, and planar pairs, still
  // have one: add sizeof(btPersistentManifold) for those).
  if (m_def.method == ContactMethod::Penetration &&
      m_def.penetrationDetector == PenetrationDetector::Bullet)
    bytes += sizeof(btPersistentManifold);
  return bytes;
}

void ContactWorldImpl::resolveMaterial(const PairRecord& r) {
  PairSlot& s = *r.slot;
  if (s.materialVersion == m_materialVersion) return;
  Material a{m_def.friction, m_def.restitution}, b = a;
  if (auto it = m_materials.find(r.bodyA); it != m_materials.end()) {
    if (it->second.friction >= 0) a.friction = it->second.friction;
    if (it->second.restitution >= 0) a.restitution = it->second.restitution;
  }
  if (auto it = m_materials.find(r.bodyB); it != m_materials.end()) {
    if (it->second.friction >= 0) b.friction = it->second.friction;
    if (it->second.restitution >= 0) b.restitution = it->second.restitution;
  }
  const Material m = combineMaterials(a, b);
  s.friction = m.friction;
  // The head-on law F ∝ d^q of the pair: Bullet's points and §3 spheres follow the
  // penetration law; volume contacts of a sphere are curved (V ∝ d², S ∝ d, so F ∝ d^{2m-1}
  // under the power potential, d² under Hertz, d under linear); the others meet face first.
  double q = m_faceExponent;
  const bool curved =
      r.shapeA->kind == ShapeEntry::Kind::Sphere || r.shapeB->kind == ShapeEntry::Kind::Sphere;
  if (r.kind != PairKind::Volume) {
    q = m_def.penetrationExponent;
  } else if (curved) {
    switch (m_def.potential.model) {
      case PotentialModel::Linear:
        q = 1.0;
        break;
      case PotentialModel::Hertz:
        q = 2.0;
        break;
      case PotentialModel::Power:
        q = 2.0 * m_def.potential.m - 1.0;
        break;
      case PotentialModel::Custom:
        break;
    }
  }
  s.forceExponent = q;
  // The law's inversion integrates a contact when q ≠ 1 (tens of ms): once per law.
  auto it = m_zetaByLaw.find({m.restitution, q});
  if (it == m_zetaByLaw.end())
    it =
        m_zetaByLaw
            .emplace(std::make_pair(m.restitution, q), dampingRatioForRestitution(m.restitution, q))
            .first;
  s.zeta = it->second;
  s.materialVersion = m_materialVersion;
}

// ---------------------------------------------------------------------------------------
// The force stage's work

namespace {
BodyMotion motionOf(const btCollisionObject* o) {
  BodyMotion m;
  m.origin = toEigen(o->getWorldTransform().getOrigin());
  if (const btRigidBody* b = btRigidBody::upcast(o)) {
    m.v = toEigen(b->getLinearVelocity());
    m.w = toEigen(b->getAngularVelocity());
    m.invMass = b->getInvMass();
    m.linearFactor = toEigen(b->getLinearFactor());
  }
  return m;
}
bool finiteMotion(const btCollisionObject* o) {
  const btTransform& X = o->getWorldTransform();
  bool ok = toEigen(X.getOrigin()).allFinite();
  for (int i = 0; i < 3; ++i) ok = ok && toEigen(X.getBasis()[i]).allFinite();
  if (const btRigidBody* b = btRigidBody::upcast(o)) {
    ok = ok && toEigen(b->getLinearVelocity()).allFinite() &&
         toEigen(b->getAngularVelocity()).allFinite();
  }
  return ok;
}
Pose2 planarPose(const btTransform& X) {
  const btMatrix3x3& R = X.getBasis();
  return Pose2(std::atan2(R[1][0], R[0][0]), Vec2(X.getOrigin().x(), X.getOrigin().y()));
}
}  // namespace

// A kinematic body merges no islands, and Bullet wakes what it pushes through manifolds,
// which volume contact does not make: a touching kinematic body wakes its partner (which
// then moves from the next step on).
namespace {
void wakeByKinematic(btCollisionObject* a, btCollisionObject* b) {
  if (a->isKinematicObject() && a->isActive() && !b->isActive()) b->activate();
  if (b->isKinematicObject() && b->isActive() && !a->isActive()) a->activate();
}
}  // namespace

void ContactWorldImpl::addWrench(btCollisionObject* o, const Vec3& F, const Vec3& T) {
  btRigidBody* b = btRigidBody::upcast(o);
  if (!b || b->getInvMass() == 0) return;
  const int idx = o->getWorldArrayIndex();
  if (idx < 0) return;
  if (static_cast<int>(m_accumIndex.size()) <= idx) m_accumIndex.resize(idx + 1, -1);
  int& slot = m_accumIndex[idx];
  if (slot < 0) {
    slot = static_cast<int>(m_accum.size());
    m_accum.push_back({b, Vec3::Zero(), Vec3::Zero(), b->getTotalForce(), b->getTotalTorque(),
                       toEigen(b->getTotalForce()) * b->getInvMass()});
  }
  m_accum[slot].F += F;
  m_accum[slot].T += T;
}

Vec3 ContactWorldImpl::stepAcceleration(const btCollisionObject* o) const {
  const btRigidBody* b = btRigidBody::upcast(o);
  if (!b || b->getInvMass() == 0) return Vec3::Zero();
  const int idx = o->getWorldArrayIndex();
  if (idx >= 0 && idx < static_cast<int>(m_accumIndex.size()) && m_accumIndex[idx] >= 0)
    return m_accum[m_accumIndex[idx]].accel;
  return toEigen(b->getTotalForce()) * b->getInvMass();
}

// The conservative contact of one recorded pair, torque about body A's centre. Pure: it
// reads the record and the shapes only, so the stage may run many at once.
void ContactWorldImpl::conservativeContact(const PairRecord& r, Contact3& c,
                                           double& minVolume) const {
  const ShapeEntry& A = *r.shapeA;
  const ShapeEntry& B = *r.shapeB;
  const Pose3 X_WA = toPose(r.X_WA);
  const Pose3 X_WB = toPose(r.X_WB);
  using Kind = ShapeEntry::Kind;
  // The plane as the world sees it, and in A's frame.
  auto planeIn = [&](const Pose3& X_WF) { return planeInFrame(B.plane, X_WB, X_WF); };
  if (r.kind == PairKind::Mpr) {
    mprContact(r, c);
    minVolume = A.polyhedron.volume;
    return;
  }
  if (r.kind == PairKind::SphereDepth) {
    // Paper §3: the penetration depth along the centres (sphere-sphere or sphere-plane).
    const PenetrationLaw law{m_def.penetrationKn, m_def.penetrationExponent};
    c = B.kind == Kind::Plane
            ? computePenetrationContactSpherePlane(A.radius, X_WA.p, planeIn(Pose3()), law)
            : computePenetrationContactSphereSphere(A.radius, X_WA.p, B.radius, X_WB.p, law);
    minVolume = B.kind == Kind::Plane ? A.radius : std::min(A.radius, B.radius);
  } else if (A.kind == Kind::Sphere || B.kind == Kind::Sphere) {
    Overlap3 o;
    const Pose3 X_AB = relativePose(X_WA, X_WB);
    if (B.kind == Kind::Plane) {
      o = computeOverlapSphereHalfspace(A.radius, planeIn(X_WA));
    } else if (B.kind == Kind::Mesh) {
      o = computeOverlapSphereMesh3(A.radius, *B.mesh, relativePose(X_WB, X_WA));
    } else if (A.kind == Kind::Sphere && B.kind == Kind::Sphere) {
      o = computeOverlapSphereSphere(A.radius, B.radius, X_AB.p);
    } else if (A.kind == Kind::Sphere) {
      o = computeOverlapSpherePolyhedron(A.radius, B.polyhedron, X_AB);
    } else {
      o = computeOverlapPolyhedronSphere(A.polyhedron, B.radius, X_AB.p);
    }
    c = contactFromOverlap(o, X_WA, X_WB.p, m_contactDef);
    minVolume = B.kind == Kind::Plane || B.kind == Kind::Mesh ? A.volume()
                                                              : std::min(A.volume(), B.volume());
  } else if (A.kind == Kind::Polygon) {
    const Pose2 P_WA = planarPose(r.X_WA), P_WB = planarPose(r.X_WB);
    const Contact2 c2 = computeContact2(A.polygon, P_WA, B.polygon, P_WB, m_contactDef);
    c = Contact3();
    c.active = c2.active;
    c.contained = c2.contained;
    c.hasPoint = c2.hasPoint;
    c.volume = c2.area;
    c.energy = c2.energy;
    c.areaVector = c2.areaVector;
    c.force_on_A = Vec3(c2.force_on_A.x(), c2.force_on_A.y(), 0);
    c.torque_on_A = Vec3(0, 0, c2.torque_on_A);
    c.normal = Vec3(c2.normal.x(), c2.normal.y(), 0);
    c.point = Vec3(c2.point.x(), c2.point.y(), X_WA.p.z());
    minVolume = std::min(A.polygon.area, B.polygon.area);
  } else if (B.kind == Kind::Mesh) {
    // The solid the mesh bounds: one overlap however many triangles A meets.
    const Overlap3 o = computeOverlapMesh3(A.polyhedron, *B.mesh, relativePose(X_WB, X_WA),
                                           overlapQuery3(m_contactDef));
    c = contactFromOverlap(o, X_WA, X_WB.p, m_contactDef);
    minVolume = A.polyhedron.volume;
  } else if (B.kind == Kind::Plane) {
    const Overlap3 o =
        computeOverlapHalfspace3(A.polyhedron, planeIn(X_WA), overlapQuery3(m_contactDef));
    c = contactFromOverlap(o, X_WA, X_WB.p, m_contactDef);
    minVolume = A.polyhedron.volume;
  } else {
    c = computeContact3(A.polyhedron, X_WA, B.polyhedron, X_WB, m_contactDef);
    minVolume = std::min(A.polyhedron.volume, B.polyhedron.volume);
  }
  // Torques about the bodies' centres (compound children sit away from them).
  // (No bodies: the overlap test of the patch rule, patchShapes.)
  if (c.active && r.bodyA)
    c.torque_on_A +=
        (X_WA.p - toEigen(r.bodyA->getWorldTransform().getOrigin())).cross(c.force_on_A);
}

double ContactWorldImpl::pairStiffness(const PairRecord& r, const Contact3& c) const {
  if (r.kind == PairKind::SphereDepth)
    return PenetrationLaw{m_def.penetrationKn, m_def.penetrationExponent}.stiffness(c.volume);
  const bool curved = r.shapeA->kind == ShapeEntry::Kind::Sphere ||
                      r.shapeB->kind == ShapeEntry::Kind::Sphere || r.shapeA->smooth ||
                      r.shapeB->smooth;
  return effectiveStiffness(m_def.potential, c.volume, c.areaVector, curved);
}

void ContactWorldImpl::pairVolume(const PairRecord& r, const Contact3& c, double minVolume) {
  PairSlot& slot = *r.slot;
  if (slot.patch) slot.patch->inContact = c.active || c.contained;
  if (r.refined) ++m_ledger.refinedPairs;
  if (!c.active) {
    release(&slot);
    return;
  }
  const Vec3 oA = toEigen(r.bodyA->getWorldTransform().getOrigin());
  const Vec3 oB = toEigen(r.bodyB->getWorldTransform().getOrigin());

  // Damping and friction.
  resolveMaterial(r);
  BodyMotion mA = motionOf(r.bodyA), mB = motionOf(r.bodyB);
  const double k = pairStiffness(r, c);
  DissipationParams p;
  p.zeta = slot.zeta;
  p.friction = slot.friction;
  p.tangentialStiffnessRatio = m_def.tangentialStiffnessRatio;
  p.patch = m_def.patchDamping;
  p.dt = m_world.getSolverInfo().m_timeStep;
  if (c.hasPoint)
    p.normalAcceleration = c.normal.dot(stepAcceleration(r.bodyA) - stepAcceleration(r.bodyB));
  const PairWrench w = dissipativeWrench(c, k, mA, mB, p, slot.state);
  m_taken.push_back({r.bodyA, r.bodyB, c.point, w.damping, w.friction,
                     power(w.damping, c.point, mA, mB), power(w.friction, c.point, mA, mB)});

  wakeByKinematic(r.bodyA, r.bodyB);
  // Equal and opposite on one line: B's torque about its centre. The conservative part was
  // added in the first pass; this is the dissipative rest.
  const Vec3 dF = w.force_on_A - c.force_on_A, dT = w.torque_on_A - c.torque_on_A;
  addWrench(r.bodyA, dF, dT);
  addWrench(r.bodyB, -dF, -dT - (oA - oB).cross(dF));

  // Ledger.
  m_ledger.contacts += 1;
  slot.energy = c.energy + w.springEnergy;
  m_dissipatedFriction -= w.springEnergyChange;
  m_ledger.maxOverlapRatio = std::max(m_ledger.maxOverlapRatio, c.volume / minVolume);
  const double invMassSum = invMassAlong(mA, c.normal) + invMassAlong(mB, c.normal);
  m_ledger.maxStiffnessPerMass = std::max(m_ledger.maxStiffnessPerMass, k * invMassSum);
  if (c.contained) {
    ++m_ledger.containedPairs;
    if (m_ledger.containedPairs == 1 && !m_warnedContained) {
      m_warnedContained = true;
      warn("a body lies wholly inside another: the overlap model has no restoring force there");
    }
  }
  m_reports.push_back(
      {r.bodyA, r.bodyB, c.point, c.normal, w.force_on_A, c.volume, c.contained, r.refined});
}

// The penetration baseline: F = kn d^β along Bullet's normal at each of its contact points,
// with the same normal dashpot (and Coulomb friction without a spring, by a regularised
// viscous law capped at μ F_n).
void ContactWorldImpl::pairPenetration(const PairRecord& r) {
  PairSlot& slot = *r.slot;
  resolveMaterial(r);
  const btPersistentManifold& m = *slot.manifold;
  const BodyMotion mA = motionOf(r.bodyA), mB = motionOf(r.bodyB);
  const bool aIsBody0 = m.getBody0() == r.bodyA;
  // Along the manifold's normal (its points share one, up to the detector's round-off).
  const Vec3 n0 = m.getNumContacts() > 0 ? toEigen(m.getContactPoint(0).m_normalWorldOnB)
                                         : Vec3::UnitZ();
  const double invMassSum = invMassAlong(mA, n0) + invMassAlong(mB, n0);
  // The points share the pair's mass: each dashpot is sized for m_eff / N, so that N of them
  // in parallel damp the pair as one contact of N times the stiffness would.
  const double skin = r.shapeA->skin + r.shapeB->skin;
  int penetrating = 0;
  for (int i = 0; i < m.getNumContacts(); ++i)
    penetrating += m.getContactPoint(i).getDistance() + skin < 0 ? 1 : 0;
  const double mEff = invMassSum > 0 && penetrating > 0 ? 1.0 / (invMassSum * penetrating) : 0.0;
  bool any = false;
  slot.energy = 0.0;
  for (int i = 0; i < m.getNumContacts(); ++i) {
    const btManifoldPoint& pt = m.getContactPoint(i);
    const double d = -(pt.getDistance() + skin);
    if (!(d > 0)) continue;
    any = true;
    // normalWorldOnB points from B to body0: it pushes body0 out.
    Vec3 n = toEigen(pt.m_normalWorldOnB);
    if (!aIsBody0) n = -n;
    const Vec3 x = 0.5 * (toEigen(pt.getPositionWorldOnA()) + toEigen(pt.getPositionWorldOnB()));
    penetrationPoint(r, mA, mB, mEff, x, n, d);
  }
  if (any) {
    m_ledger.contacts += 1;
    wakeByKinematic(r.bodyA, r.bodyB);
  }
}

// One point of the penetration baseline: depth d > 0, normal n (world, pushes A out of B) at
// x, its dashpot sized for the mass mEff. Adds the wrenches, the work taken, the spring's
// energy kn d^(β+1)/(β+1) to the slot, the stiffness to the ledger and the report.
void ContactWorldImpl::penetrationPoint(const PairRecord& r, const BodyMotion& mA,
                                        const BodyMotion& mB, double mEff, const Vec3& x,
                                        const Vec3& n, double d) {
  PairSlot& slot = *r.slot;
  const double invMassSum = invMassAlong(mA, n) + invMassAlong(mB, n);
  const double kn = m_def.penetrationKn, beta = m_def.penetrationExponent;
  const double Fn0 = kn * std::pow(d, beta);
  const double k = kn * beta * std::pow(d, beta - 1.0);
  const Vec3 vRel = (mA.v + mA.w.cross(x - mA.origin)) - (mB.v + mB.w.cross(x - mB.origin));
  const double vn = n.dot(vRel);
  const double cn = 2.0 * slot.zeta * std::sqrt(k * mEff);
  const double Fd = std::max(-cn * vn, -Fn0);
  const double FN = Fn0 + Fd;
  Vec3 F = FN * n;
  const Vec3 vt = vRel - vn * n;
  Taken taken{r.bodyA, r.bodyB, x, {}, {}, 0.0, 0.0};
  taken.damping.force = Fd * n;
  taken.powerDamping = Fd * vn;
  if (slot.friction > 0) {
    const double ct = 2.0 * std::sqrt(k * mEff);  // critically damped sliding regularisation
    Vec3 Ft = -ct * vt;
    if (Ft.norm() > slot.friction * FN) Ft *= slot.friction * FN / Ft.norm();
    F += Ft;
    taken.friction.force = Ft;
    taken.powerFriction = Ft.dot(vt);
  }
  m_taken.push_back(taken);
  addWrench(r.bodyA, F, (x - mA.origin).cross(F));
  addWrench(r.bodyB, -F, -(x - mB.origin).cross(F));
  slot.energy += kn * std::pow(d, beta + 1.0) / (beta + 1.0);
  // N points in parallel on the pair's mass: each point's share of the mass is mEff, so the
  // pair's frequency is that of k on mEff (not on the whole mass, which would hide a factor
  // sqrt(N) in the critical step).
  m_ledger.maxStiffnessPerMass =
      std::max(m_ledger.maxStiffnessPerMass, mEff > 0 ? k / mEff : k * invMassSum);
  m_reports.push_back({r.bodyA, r.bodyB, x, n, F, 0.0, false});
}

// The MPR detector's one point per pair (world frame, in c: active, volume = depth, normal,
// point; no force yet). Two polyhedra: computePenetration3 in A's frame. A polyhedron against
// a plane: its deepest vertex, at depth its distance below the plane, along the plane's
// normal (exact for the plane; a face resting flat reports one of its vertices, and the
// pair's stiffness is that of one point). Pure, like conservativeContact.
void ContactWorldImpl::mprContact(const PairRecord& r, Contact3& c) const {
  const ShapeEntry& A = *r.shapeA;
  const ShapeEntry& B = *r.shapeB;
  const Pose3 X_WA = toPose(r.X_WA);
  const Pose3 X_WB = toPose(r.X_WB);
  c = Contact3();
  if (B.kind == ShapeEntry::Kind::Plane) {
    // The plane in A's frame; the vertex farthest below it.
    const Vec3 n_W = X_WB.R * B.plane.n;
    Plane3 plane_A;
    plane_A.n = X_WA.R.transpose() * n_W;
    plane_A.d = B.plane.d + n_W.dot(X_WB.p - X_WA.p);
    int deepest = -1;
    double lowest = 0.0;
    for (int i = 0; i < A.polyhedron.numVertices(); ++i) {
      const double s = plane_A.signedDistance(A.polyhedron.vertices[i]);
      if (s < lowest) {
        lowest = s;
        deepest = i;
      }
    }
    if (deepest < 0) return;
    // A face resting flat ties its vertices: the first index wins, every step, so the pair's
    // force acts at that corner (a fixed bias of this baseline, not of the volume model).
    c.active = true;
    c.hasPoint = true;
    c.volume = -lowest;
    c.normal = n_W;
    c.point = X_WA * A.polyhedron.vertices[deepest];
    return;
  }
  const Penetration3 p =
      computePenetration3(A.polyhedron, B.polyhedron, relativePose(X_WA, X_WB), m_penetrationDef);
  if (!p.intersecting) return;
  c.active = true;
  c.hasPoint = true;
  c.volume = p.depth;
  c.normal = X_WA.R * p.normal_A;
  c.point = X_WA * p.p_AC_A;
}

// The penetration baseline with the MPR detector: the law of pairPenetration at one point,
// its dashpot sized for the pair's whole effective mass.
void ContactWorldImpl::pairPenetrationMpr(const PairRecord& r, const Contact3& c) {
  PairSlot& slot = *r.slot;
  if (!c.active) {
    release(&slot);
    return;
  }
  resolveMaterial(r);
  const BodyMotion mA = motionOf(r.bodyA), mB = motionOf(r.bodyB);
  const double invMassSum = invMassAlong(mA, c.normal) + invMassAlong(mB, c.normal);
  const double mEff = invMassSum > 0 ? 1.0 / invMassSum : 0.0;
  slot.energy = 0.0;
  penetrationPoint(r, mA, mB, mEff, c.point, c.normal, c.volume);
  m_ledger.contacts += 1;
  wakeByKinematic(r.bodyA, r.bodyB);
}

void ContactWorldImpl::accumulateLedger() {
  double K = 0, U = 0;
  const btCollisionObjectArray& objs = m_world.getCollisionObjectArray();
  for (int i = 0; i < objs.size(); ++i) {
    const btRigidBody* b = btRigidBody::upcast(objs[i]);
    if (!b || b->getInvMass() == 0) continue;
    const double m = 1.0 / b->getInvMass();
    const Vec3 v = toEigen(b->getLinearVelocity());
    const Vec3 w = toEigen(b->getAngularVelocity());
    const Mat3 R = toPose(b->getWorldTransform()).R;
    const Vec3 Il = toEigen(b->getLocalInertia());
    const Vec3 wl = R.transpose() * w;
    K += 0.5 * m * v.squaredNorm() + 0.5 * wl.dot(Il.cwiseProduct(wl));
    U -= m * toEigen(b->getGravity()).dot(toEigen(b->getWorldTransform().getOrigin()));
  }
  m_ledger.kinetic = K;
  m_ledger.potentialGravity = U;
}

void ContactWorldImpl::computeAndApply() {
  const auto start = std::chrono::steady_clock::now();
  m_ledger.contacts = 0;
  m_ledger.potentialContact = 0.0;
  m_ledger.maxOverlapRatio = 0.0;
  m_ledger.maxStiffnessPerMass = 0.0;
  m_ledger.containedPairs = 0;
  m_ledger.refinedPairs = 0;
  m_reports.clear();
  // Bodies whose AABBs Bullet leaves alone get the padding of a reach that changed.
  if (m_aabbsStale) {
    m_aabbsStale = false;
    if (!m_world.getForceUpdateAllAabbs()) refreshAabbs();
  }
  m_accum.clear();
  m_taken.clear();
  // A body with a non-finite pose or velocity (the application's) would spread NaN to its
  // partners and into the ledger's sums for good: its pairs are skipped and the body named.
  // Regression: a box given a NaN velocity made its neighbour's state NaN within 5 steps.
  // The bodies are checked once each; the records only when one fails.
  m_nonFinite.clear();
  const btCollisionObjectArray& objs = m_world.getCollisionObjectArray();
  for (int i = 0; i < objs.size(); ++i) {
    if (finiteMotion(objs[i])) continue;
    m_nonFinite.push_back(objs[i]);
    warn("collision object " + std::to_string(i) +
         " has a non-finite position, orientation or velocity: its contacts are skipped");
  }
  if (!m_nonFinite.empty()) {
    const auto bad = [&](const btCollisionObject* o) {
      return std::find(m_nonFinite.begin(), m_nonFinite.end(), o) != m_nonFinite.end();
    };
    for (PairRecord& r : m_records) {
      if (!r.slot || !(bad(r.bodyA) || bad(r.bodyB))) continue;
      r.slot->energy = 0.0;
      r.slot = nullptr;
    }
  }
  // The overlaps first, in parallel when there are enough of them; then, in record order,
  // everything that touches shared state (deterministic whatever the thread count).
  const int n = static_cast<int>(m_records.size());
  m_contacts.resize(m_records.size());
  m_minVolumes.resize(m_records.size());
#if defined(_OPENMP)
#pragma omp parallel for schedule(dynamic, 8) if (n >= 64)
#endif
  for (int i = 0; i < n; ++i) {
    const PairRecord& r = m_records[i];
    if (r.slot && r.kind != PairKind::Manifold)
      conservativeContact(r, m_contacts[i], m_minVolumes[i]);
  }
  // The conservative forces first, so that every dashpot sees the accelerations of the step.
  for (int i = 0; i < n; ++i) {
    const PairRecord& r = m_records[i];
    const Contact3& c = m_contacts[i];
    if (!r.slot || r.kind == PairKind::Manifold || r.kind == PairKind::Mpr || !c.active) continue;
    const Vec3 oA = toEigen(r.bodyA->getWorldTransform().getOrigin());
    const Vec3 oB = toEigen(r.bodyB->getWorldTransform().getOrigin());
    addWrench(r.bodyA, c.force_on_A, c.torque_on_A);
    addWrench(r.bodyB, -c.force_on_A, -c.torque_on_A - (oA - oB).cross(c.force_on_A));
  }
  // Bullet scales a force by the body's linear factor as it accumulates it (savedForce already
  // carries it).
  for (Accum& a : m_accum) {
    const Vec3 F = toEigen(a.body->getLinearFactor()).cwiseProduct(a.F);
    a.accel = (toEigen(a.savedForce) + F) * a.body->getInvMass();
  }
  for (int i = 0; i < n; ++i) {
    const PairRecord& r = m_records[i];
    if (!r.slot) continue;
    if (r.kind == PairKind::Manifold) {
      pairPenetration(r);
    } else if (r.kind == PairKind::Mpr) {
      pairPenetrationMpr(r, m_contacts[i]);
    } else {
      pairVolume(r, m_contacts[i], m_minVolumes[i]);
    }
  }
  // (Summed in a local: the slots' stores would otherwise keep the sum in memory.)
  double potentialContact = 0.0;
  for (PairSlot& slot : m_slotStore) {
    if (!slot.live) continue;
    // Not dispatched this step although a body is awake: no longer a contact (PairSlot).
    // Regression: a pair whose collision a fixed constraint disabled kept its energy.
    if (slot.recordedStep != m_ledger.step && slot.bodyA &&
        (slot.bodyA->isActive() || slot.bodyB->isActive()))
      slot.energy = 0.0;
    potentialContact += slot.energy;
  }
  m_ledger.potentialContact = potentialContact;
  // The ledger describes the start of this step: the dashpots' work through the last step,
  // and the springs as they stand now (their change this step is this step's state).
  m_ledger.dissipatedDamping = m_dissipatedDamping;
  m_ledger.dissipatedFriction = m_dissipatedFriction;
  m_ledger.dissipated = m_dissipatedDamping + m_dissipatedFriction;
  m_ledger.criticalTimeStep =
      m_ledger.maxStiffnessPerMass > 0 ? 2.0 / std::sqrt(m_ledger.maxStiffnessPerMass) : 0.0;
  if (m_def.computeEnergy) accumulateLedger();
  // The one place that writes contact forces into bodies.
  for (const Accum& a : m_accum) {
    a.body->applyCentralForce(toBullet(a.F));
    a.body->applyTorque(toBullet(a.T));
  }
  m_ledger.stageSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void ContactWorldImpl::restore() {
  // What damping and friction took: their work over the step's displacement.
  const double dt = m_world.getSolverInfo().m_timeStep;
  for (const Taken& t : m_taken) {
    const BodyMotion A = motionOf(t.bodyA), B = motionOf(t.bodyB);
    m_dissipatedDamping -= 0.5 * (t.powerDamping + power(t.damping, t.point, A, B)) * dt;
    m_dissipatedFriction -= 0.5 * (t.powerFriction + power(t.friction, t.point, A, B)) * dt;
  }
  m_taken.clear();
  // Put the accumulators back exactly as they were (gravity and the user's forces stay).
  for (const Accum& a : m_accum) {
    a.body->clearForces();
    a.body->applyCentralForce(a.savedForce);
    a.body->applyTorque(a.savedTorque);
    m_accumIndex[a.body->getWorldArrayIndex()] = -1;
  }
  m_accum.clear();
  for (const PairRecord& r : m_records) {
    if (r.slot) r.slot->recordIndex = -1;
  }
  m_records.clear();
  ++m_ledger.step;
}

void ForceStage::prepareSolve(int numBodies, int numManifolds) {
  m_world->computeAndApply();
  m_inner->prepareSolve(numBodies, numManifolds);
}

void ForceStage::allSolved(const btContactSolverInfo& info, btIDebugDraw* debugDrawer) {
  m_inner->allSolved(info, debugDrawer);
  m_world->restore();
}

// ---------------------------------------------------------------------------------------
// Install and uninstall

namespace {
void dropPairAlgorithms(btDiscreteDynamicsWorld& world) {
  struct Drop : btOverlapCallback {
    btDispatcher* d;
    bool processOverlap(btBroadphasePair& pair) override {
      if (pair.m_algorithm) {
        pair.m_algorithm->~btCollisionAlgorithm();
        d->freeCollisionAlgorithm(pair.m_algorithm);
        pair.m_algorithm = nullptr;
      }
      return false;
    }
  } drop;
  drop.d = world.getDispatcher();
  world.getBroadphase()->getOverlappingPairCache()->processAllOverlappingPairs(
      &drop, world.getDispatcher());
}

class InstalledWorld : public ContactWorldImpl {
 public:
  InstalledWorld(btDiscreteDynamicsWorld& world, const WorldContactDef& def)
      : ContactWorldImpl(world, def), m_w(world) {
    {
      std::lock_guard<std::mutex> lock(gInstalledMutex);
      if (gInstalled.count(&world) || dynamic_cast<ForceStage*>(world.getConstraintSolver()))
        throw InvalidInput("install: this world already has volume contact installed");
    }
    auto* dispatcher = dynamic_cast<btCollisionDispatcher*>(world.getDispatcher());
    if (!dispatcher)
      throw InvalidInput("install: the world's dispatcher is not a btCollisionDispatcher");
    btCollisionConfiguration* config = dispatcher->getCollisionConfiguration();
    const int pool = config->getCollisionAlgorithmPool()->getElementSize();
    const size_t needed = std::max(sizeof(VolumeContactAlgorithm), sizeof(CompoundVolumeAlgorithm));
    if (pool < static_cast<int>(needed)) {
      throw InvalidInput("install: the collision configuration's algorithm pool holds " +
                         std::to_string(pool) + "-byte elements; volume contact needs " +
                         std::to_string(needed) +
                         " (set m_customCollisionAlgorithmMaxElementSize)");
    }
    // Every shape already in the world must build: errors belong here, not mid-step.
    const btCollisionObjectArray& objs = world.getCollisionObjectArray();
    for (int i = 0; i < objs.size(); ++i) {
      forEachShape(objs[i]->getCollisionShape(), [&](const btCollisionShape* s) {
        if (handled(s->getShapeType())) {
          try {
            prebuild(s);
          } catch (const InvalidInput& e) {
            throw InvalidInput("install: collision object " + std::to_string(i) + ": " + e.what());
          }
        }
      });
    }
    // Create functions for every ordered pair of handled shapes; the ones they replace are
    // kept, for the pairs the volume model does not take and for uninstall.
    const auto take = [&](int a, int b, btCollisionAlgorithmCreateFunc* f) {
      if (!m_replaced[a][b]) {
        m_previousFunc[a][b] = registeredCreateFunc(*dispatcher, a, b);
        m_replaced[a][b] = true;
      }
      dispatcher->registerCollisionCreateFunc(a, b, f);
    };
    m_straight = std::make_unique<VolumeContactAlgorithm::CreateFunc>(this, false);
    m_swapped = std::make_unique<VolumeContactAlgorithm::CreateFunc>(this, true);
    for (int a : kSolidTypes) {
      for (int b : kSolidTypes) take(a, b, m_straight.get());
      take(a, STATIC_PLANE_PROXYTYPE, m_straight.get());
      take(STATIC_PLANE_PROXYTYPE, a, m_swapped.get());
      for (int m : kMeshTypes) {
        take(a, m, m_straight.get());
        take(m, a, m_swapped.get());
      }
    }
    for (int a : kPlanarTypes)
      for (int b : kPlanarTypes) take(a, b, m_straight.get());
    // Compounds against all of those and each other: child AABBs padded by their reach.
    m_compound = std::make_unique<CompoundVolumeAlgorithm::CreateFunc>(this, false);
    m_compoundSwapped = std::make_unique<CompoundVolumeAlgorithm::CreateFunc>(this, true);
    forCompoundPairs([&](int other) {
      take(COMPOUND_SHAPE_PROXYTYPE, other, m_compound.get());
      if (other != COMPOUND_SHAPE_PROXYTYPE)
        take(other, COMPOUND_SHAPE_PROXYTYPE, m_compoundSwapped.get());
    });
    dropPairAlgorithms(world);
    // The force stage around the world's solver; the world must not free that solver.
    m_owned = ownsSolver(world);
    ownsSolver(world) = false;
    m_stage = std::make_unique<ForceStage>(this, world.getConstraintSolver());
    world.setConstraintSolver(m_stage.get());
    // The broadphase around the world's, padding the AABBs of polyhedra that reach beyond
    // them; the bodies already there get it now.
    m_broadphase = std::make_unique<PaddedBroadphase>(world.getBroadphase(), this);
    world.setBroadphase(m_broadphase.get());
    refreshAabbs();
    m_stageSolver = m_stage.get();
    std::lock_guard<std::mutex> lock(gInstalledMutex);
    gInstalled.insert(&world);
  }

  ~InstalledWorld() override {
    // The create functions install replaced, as they were.
    auto* dispatcher = static_cast<btCollisionDispatcher*>(m_w.getDispatcher());
    for (int a = 0; a < MAX_BROADPHASE_COLLISION_TYPES; ++a) {
      for (int b = 0; b < MAX_BROADPHASE_COLLISION_TYPES; ++b) {
        if (m_replaced[a][b]) dispatcher->registerCollisionCreateFunc(a, b, m_previousFunc[a][b]);
      }
    }
    dropPairAlgorithms(m_w);
    // The solver back, unless the application replaced the force stage since: then its solver
    // stays, and the world's own solver, if the world owned it, is freed as the world would have.
    if (m_w.getConstraintSolver() == m_stage.get()) {
      m_w.setConstraintSolver(m_stage->inner());
      ownsSolver(m_w) = m_owned;
    } else if (m_owned) {
      btConstraintSolver* own = m_stage->inner();
      own->~btConstraintSolver();
      btAlignedFree(own);
    }
    if (m_w.getBroadphase() == m_broadphase.get()) m_w.setBroadphase(m_broadphase->inner());
    refreshAabbs();
    std::lock_guard<std::mutex> lock(gInstalledMutex);
    gInstalled.erase(&m_w);
  }

 private:
  btDiscreteDynamicsWorld& m_w;
  // The types a compound meets through CompoundVolumeAlgorithm.
  template <class F>
  static void forCompoundPairs(F f) {
    for (int t : kSolidTypes) f(t);
    for (int t : kPlanarTypes) f(t);
    for (int t : kMeshTypes) f(t);
    f(STATIC_PLANE_PROXYTYPE);
    f(COMPOUND_SHAPE_PROXYTYPE);
  }

  std::unique_ptr<VolumeContactAlgorithm::CreateFunc> m_straight, m_swapped;
  std::unique_ptr<CompoundVolumeAlgorithm::CreateFunc> m_compound, m_compoundSwapped;
  std::unique_ptr<ForceStage> m_stage;
  std::unique_ptr<PaddedBroadphase> m_broadphase;
  bool m_owned = false;
  bool m_replaced[MAX_BROADPHASE_COLLISION_TYPES][MAX_BROADPHASE_COLLISION_TYPES] = {};
};
}  // namespace

std::unique_ptr<ContactWorld> install(btDiscreteDynamicsWorld& world, const WorldContactDef& def) {
  validateWorldContactDef(def);
  return std::make_unique<InstalledWorld>(world, def);
}

}  // namespace bullet_ext
