// Internals of the Bullet adapter: the shape cache, the per-step pair records, the force
// stage (a btConstraintSolver decorator) and the installed world.
#pragma once

#include <BulletCollision/BroadphaseCollision/btCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>
#include <BulletDynamics/ConstraintSolver/btConstraintSolver.h>
#include <LinearMath/btTransform.h>
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/mesh_solid.h>
#include <bullet_ext/penetration.h>
#include <bullet_ext/world.h>

#include <deque>
#include <map>
#include <memory>
#include <unordered_map>

#include "contact_dynamics.h"

class btCollisionShape;
class btRigidBody;

namespace bullet_ext {

// A Bullet shape as the kernels see it, built on first use.
struct ShapeEntry {
  enum class Kind { Polyhedron, Polygon, Plane, Sphere, Mesh } kind = Kind::Polyhedron;
  ConvexPolyhedron polyhedron;
  ConvexPolygon polygon;
  Plane3 plane;         // body frame, solid side n·x ≤ d
  double radius = 0.0;  // sphere, centred on the shape's origin
  std::shared_ptr<const MeshSolid>
      mesh;             // static triangle mesh or height field: the solid it bounds
  bool smooth = false;  // a tessellated smooth shape (its polyhedron approximates it)
  // A Bullet smooth shape that refined patches can be made for (def.refinePatches), with
  // what the patch rule needs: the coarse tolerance and segments, the curvature radius.
  const btCollisionShape* refinable = nullptr;
  double tolerance = 0.0;  // achieved by the polyhedron, absolute (0 when exact)
  double curvatureRadius = 0.0;
  int segments = 0;
  bool patchInscribed = false;  // its patches keep their vertices on the surface (tessellation.h)
  // The shape's bounding sphere in its own frame (every kind but the plane).
  Vec3 boundingCenter() const {
    if (kind == Kind::Sphere) return Vec3::Zero();
    if (kind == Kind::Mesh) return 0.5 * (mesh->boxLo + mesh->boxHi);
    if (kind == Kind::Polygon)
      return Vec3(polygon.boundingCenter.x(), polygon.boundingCenter.y(), 0);
    return polyhedron.boundingCenter;
  }
  double boundingRadius() const {
    if (kind == Kind::Sphere) return radius;
    if (kind == Kind::Mesh) return 0.5 * (mesh->boxHi - mesh->boxLo).norm();
    return kind == Kind::Polygon ? polygon.boundingRadius : polyhedron.boundingRadius;
  }
  double volume() const {
    if (kind == Kind::Sphere) return 4.0 / 3.0 * 3.14159265358979323846 * radius * radius * radius;
    return kind == Kind::Polygon ? polygon.area : polyhedron.volume;
  }
  // What the entry was built from, checked on every use: a shape whose scaling, size or
  // points changed, or a new shape at a freed one's address, is built again.
  struct Key {
    int type = -1;
    btVector3 scaling{1, 1, 1};
    // Box half extents, plane normal; a hull's or point cloud's cached local AABB (points
    // edited in place and followed by recalcLocalAabb, which Bullet's broadphase needs too,
    // change it), the minimum in size2.
    btVector3 size{0, 0, 0};
    btVector3 size2{0, 0, 0};
    double extra = 0.0;  // plane constant, or a hull's point count
    const void* points = nullptr;
    bool operator==(const Key& o) const {
      // (size2 only where it is set: the pass over a pile's boxes runs this once per pair.)
      return type == o.type && scaling == o.scaling && size == o.size && extra == o.extra &&
             points == o.points &&
             ((type != CONVEX_HULL_SHAPE_PROXYTYPE && type != CONVEX_POINT_CLOUD_SHAPE_PROXYTYPE) ||
              size2 == o.size2);
    }
  } key;
  // Bullet's detectors inflate hulls by their margin; the margin rule says it does not count,
  // so the penetration method takes it off the depths Bullet reports.
  double skin = 0.0;
};

// A pair's own refined polyhedra (def.refinePatches) and where it stands in the switching
// rule: Coarse, Refined (the refined entries serve the pair), or Blocked (the pair came
// within the gap already overlapping, or no patch could be made: coarse until it is
// farther apart than the gap again).
struct PatchPair {
  enum class State : unsigned char { Coarse, Refined, Blocked } state = State::Coarse;
  ShapeEntry::Key keyA, keyB;  // the coarse shapes the patches were made for
  ShapeEntry a, b;
  bool refinedA = false, refinedB = false;
  bool inContact = false;       // the pair overlapped at the last force stage
  Vec3 axis_A = Vec3::UnitZ();  // the last best separating axis, A's frame, from A to B
  bool haveAxis = false;
  long searchStep = 0;  // the step that found it
};

// Steps between searches of the best axis by a refined or blocked pair that stays near.
inline constexpr long kPatchSearchEvery = 16;

// Everything a pair keeps between steps: the friction springs, the resolved material and,
// for the penetration method, a private manifold that no solver sees.
struct PairSlot {
  // What the ledger's pass over every slot reads, together at the front.
  bool live = false;
  long recordedStep = -1;  // the step whose record list holds this pair
  const btCollisionObject* bodyA = nullptr;  // the pair's bodies, as last recorded
  const btCollisionObject* bodyB = nullptr;
  // The pair's stored energy (φ(V) and springs) when last computed; a pair of sleeping bodies
  // is not dispatched, and keeps it, so the ledger still counts it. A pair not dispatched
  // while one of its bodies is awake (a constraint that disables the pair's collision, a
  // filter, a shape the model cannot build) has none.
  double energy = 0.0;
  int recordIndex = -1;
  PairState state;
  int materialVersion = -1;
  double friction = 0.0;
  double zeta = 0.0;
  double forceExponent = 1.0;  // q of the pair's head-on law F ∝ d^q, for ζ
  std::unique_ptr<btPersistentManifold> manifold;  // penetration method, Bullet's detector only
  std::unique_ptr<PatchPair> patch;                // def.refinePatches, smooth pairs only
};

// How a pair's force is computed (chosen when its algorithm is made, contact-model.md §8).
enum class PairKind : unsigned char {
  Volume,       // the overlap kernels of the pair's shapes
  SphereDepth,  // sphere-sphere or sphere-plane, penetration depth (paper §3)
  Manifold,     // the penetration baseline on Bullet's contact points
  Mpr,          // the penetration baseline, one point: libccd's MPR, or a plane's deepest vertex
};

// One pair, recorded by processCollision for the force stage of the same step.
struct PairRecord {
  btCollisionObject* bodyA;
  btCollisionObject* bodyB;
  const ShapeEntry* shapeA;
  const ShapeEntry* shapeB;
  btTransform X_WA;  // the shapes' world poses (compound children: the child's)
  btTransform X_WB;
  PairSlot* slot;
  PairKind kind;         // Manifold: the slot's manifold holds Bullet's contact points; Mpr: none
  bool refined = false;  // shapeA or shapeB is the slot's refined patch
};

class ContactWorldImpl;

// The force stage: applies the recorded pairs' forces in prepareSolve and restores the
// bodies' accumulators in allSolved. Everything else goes to the wrapped solver.
class ForceStage : public btConstraintSolver {
 public:
  ForceStage(ContactWorldImpl* world, btConstraintSolver* inner) : m_world(world), m_inner(inner) {}
  void prepareSolve(int numBodies, int numManifolds) override;
  btScalar solveGroup(btCollisionObject** bodies, int numBodies, btPersistentManifold** manifold,
                      int numManifolds, btTypedConstraint** constraints, int numConstraints,
                      const btContactSolverInfo& info, btIDebugDraw* debugDrawer,
                      btDispatcher* dispatcher) override {
    return m_inner->solveGroup(bodies, numBodies, manifold, numManifolds, constraints,
                               numConstraints, info, debugDrawer, dispatcher);
  }
  void allSolved(const btContactSolverInfo& info, btIDebugDraw* debugDrawer) override;
  void reset() override { m_inner->reset(); }
  btConstraintSolverType getSolverType() const override { return m_inner->getSolverType(); }
  btConstraintSolver* inner() const { return m_inner; }

 private:
  ContactWorldImpl* m_world;
  btConstraintSolver* m_inner;
};

class ContactWorldImpl : public ContactWorld {
 public:
  ContactWorldImpl(btDiscreteDynamicsWorld& world, const WorldContactDef& def);
  ~ContactWorldImpl() override;

  EnergyLedger ledger() const override { return m_ledger; }
  const std::vector<ContactReport>& contacts() const override { return m_reports; }
  const WorldContactDef& def() const override { return m_def; }
  void setMaterial(const btCollisionObject* body, const Material& material) override;
  void setVolumeContact(const btCollisionObject* body, bool enabled) override;
  void setBodyModel(const btCollisionObject* body, BodyModel model) override;
  BodyModel bodyModel(const btCollisionObject* body) const override;
  size_t pairStateBytes() const override;
  std::vector<std::string> warnings() const override { return m_warnings; }
  void warn(const std::string& message);

  // For the algorithms.
  // A shape the model cannot build is skipped and reported once, naming `body` when given.
  const ShapeEntry* shape(const btCollisionShape* s, const btCollisionObject* body = nullptr);
  void prebuild(const btCollisionShape* s);
  // How far a pair test must pad s->getAabb along each axis: how far the polyhedra that pairs
  // of s use can reach beyond it (entryReach: a tessellated shape's achieved tolerance, or a
  // refined patch's; 0 for exact shapes), plus, with refined patches, the shape's share of the
  // refinement gap; for a compound, its largest child's.
  double aabbReach(const btCollisionShape* s, const btCollisionObject* body = nullptr);
  // The reach by which the broadphase pads body's AABB (padded_broadphase.h): its shape's
  // aabbReach, or 0 for a body that never takes the volume or penetration model.
  double broadphaseReach(const btCollisionObject* body);
  double entryReach(const ShapeEntry& e) const;
  double gapShare(const ShapeEntry& e) const;
  // Raised whenever a refined patch reaches farther than any before it for its shape, so that
  // a cached reach can tell it is stale.
  long reachGeneration() const { return m_reachGeneration; }
  // Give every body's AABB to the broadphase again (PaddedBroadphase pads it by its reach).
  void refreshAabbs();
  // Once per step, before the broadphase updates its pairs: warns when the world's solver is
  // no longer the force stage (which then applies nothing), and drops the pair algorithms of
  // bodies whose response flags changed, so that their pairs are made again (takesPair).
  void beginStep();
  bool selects(const btCollisionObject* a, const btCollisionObject* b) const;
  // The pair's model from the def, the bodies' overrides and the shape types; Bullet means
  // the pair keeps Bullet's own algorithm.
  BodyModel pairModel(const btCollisionObject* a, const btCollisionObject* b) const;
  PairKind pairKind(const btCollisionObject* a, int typeA, const btCollisionObject* b,
                    int typeB) const;
  btCollisionAlgorithmCreateFunc* defaultCreateFunc(int type0, int type1) const;
  // Whether the volume model takes a new pair; the pairs it does not take (not selected, a
  // body that asked for Bullet's model, no contact response) get the configuration's
  // default algorithm from defaultAlgorithm.
  bool takesPair(const btCollisionAlgorithmConstructionInfo& ci, const btCollisionObjectWrapper* w0,
                 const btCollisionObjectWrapper* w1) const;
  btCollisionAlgorithm* defaultAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                         const btCollisionObjectWrapper* w0,
                                         const btCollisionObjectWrapper* w1) const;
  PairSlot* newSlot();
  void freeSlot(PairSlot* slot);
  void record(const PairRecord& r);
  void release(PairSlot* slot);  // the pair separated: its springs let go
  // Adaptive patches: the entries the pair uses this step (the coarse ones, or the slot's
  // refined patches), switching by the rule of WorldContactDef::refinePatches. Returns true
  // when a refined entry is used.
  bool patchShapes(PairSlot* slot, const ShapeEntry*& sa, const ShapeEntry*& sb,
                   const btTransform& X_WA, const btTransform& X_WB);
  long step() const { return m_ledger.step; }
  btConvexPenetrationDepthSolver* penetrationSolver() { return &m_epa; }

  // For the force stage.
  void computeAndApply();
  void restore();

 protected:
  // The force stage as the world's solver (set by install), and the create functions install
  // replaced, which get the pairs it does not take (null: the configuration's default).
  const btConstraintSolver* m_stageSolver = nullptr;
  // Each collision object's response flags at the last step, by world array index.
  struct SeenFlags {
    const btCollisionObject* body;
    int flags;
  };
  std::vector<SeenFlags> m_seenFlags;
  std::vector<const btCollisionObject*> m_nonFinite;  // this step's bodies of non-finite motion
  btCollisionAlgorithmCreateFunc* m_previousFunc[MAX_BROADPHASE_COLLISION_TYPES]
                                                [MAX_BROADPHASE_COLLISION_TYPES] = {};

 private:
  void notePatchReach(const btCollisionShape& shape, double reach);
  // Cache a shape's entry (a new polyhedron); prebuild builds it and throws what buildShape
  // throws (install's check).
  const ShapeEntry& store(const btCollisionShape* s, ShapeEntry e);
  void resolveMaterial(const PairRecord& r);
  void conservativeContact(const PairRecord& r, Contact3& c, double& minVolume) const;
  void pairVolume(const PairRecord& r, const Contact3& c, double minVolume);
  double pairStiffness(const PairRecord& r, const Contact3& c) const;
  void pairPenetration(const PairRecord& r);
  void mprContact(const PairRecord& r, Contact3& c) const;
  void pairPenetrationMpr(const PairRecord& r, const Contact3& c);
  void penetrationPoint(const PairRecord& r, const BodyMotion& mA, const BodyMotion& mB,
                        double mEff, const Vec3& x, const Vec3& n, double d);
  void addWrench(btCollisionObject* body, const Vec3& F, const Vec3& T_aboutOrigin);
  void accumulateLedger();

  btDiscreteDynamicsWorld& m_world;
  WorldContactDef m_def;
  double m_faceExponent = 1.0;
  std::map<std::pair<double, double>, double> m_zetaByLaw;  // (restitution, q) → ζ
  ContactDef m_contactDef;
  PenetrationDef m_penetrationDef;  // the Mpr detector's
  btGjkEpaPenetrationDepthSolver m_epa;

  std::unordered_map<const btCollisionShape*, ShapeEntry> m_shapes;
  // The farthest any refined patch of a shape has reached beyond its AABB (aabbReach).
  std::unordered_map<const btCollisionShape*, double> m_patchReach;
  long m_reachGeneration = 0;
  // A reach above gContactBreakingThreshold appeared, or a body's model or flag changed, since
  // the last refreshAabbs: bodies whose AABBs Bullet does not update every step
  // (setForceUpdateAllAabbs(false)) need them given again.
  bool m_aabbsStale = false;
  std::unordered_map<const btCollisionObject*, Material> m_materials;
  std::unordered_map<const btCollisionObject*, bool> m_flags;
  std::unordered_map<const btCollisionObject*, BodyModel> m_models;
  int m_materialVersion = 0;

  std::deque<PairSlot> m_slotStore;
  std::vector<PairSlot*> m_freeSlots;

  std::vector<PairRecord> m_records;
  struct Accum {
    btRigidBody* body;
    Vec3 F, T;
    btVector3 savedForce, savedTorque;
    Vec3 accel;  // linear acceleration from the saved forces and every conservative contact
  };
  Vec3 stepAcceleration(const btCollisionObject* body) const;
  std::vector<int> m_accumIndex;  // by world array index, -1 when untouched this step
  std::vector<Accum> m_accum;
  std::vector<ContactReport> m_reports;
  // This step's dissipative wrenches; their work is taken in restore(), with the velocities
  // the step produced.
  struct Taken {
    btCollisionObject* bodyA;
    btCollisionObject* bodyB;
    Vec3 point;
    Dissipative damping, friction;
    double powerDamping, powerFriction;  // at the step's initial velocities
  };
  double m_dissipatedDamping = 0.0;  // running totals, through the last completed step
  double m_dissipatedFriction = 0.0;
  std::vector<Taken> m_taken;
  std::vector<Contact3> m_contacts;  // this step's conservative contacts, by record
  std::vector<double> m_minVolumes;
  EnergyLedger m_ledger;
  std::vector<std::string> m_warnings;
  bool m_warnedContained = false;
  std::unordered_map<const btCollisionShape*, ShapeEntry::Key> m_badShapes;
};

}  // namespace bullet_ext
