// Volume contact inside a btDiscreteDynamicsWorld: one call installs it.
//
//   bullet_ext::WorldContactDef def = bullet_ext::defaultWorldContactDef();
//   def.potential = bullet_ext::powerPotential(6e8, 2.0);
//   auto contact = bullet_ext::install(world, def);   // throws InvalidInput on a bad def
//   world.stepSimulation(dt, ...);                     // as before
//   bullet_ext::EnergyLedger e = contact->ledger();
//
// What install does:
//   1. registers the volume contact algorithm with the world's collision dispatcher for
//      every ordered pair of the shapes it handles (box, convex hull, convex point cloud,
//      sphere, cylinder, capsule, cone and multi-sphere against each other and against a
//      static plane, a triangle mesh or a height field; 2D convex and 2D box shapes for the
//      planar model), and a compound
//      algorithm for a btCompoundShape against any of those or another compound, which pads
//      the AABBs by which it picks child pairs by the tessellations' reach beyond them;
//      pairs the selection rejects, and pairs with a multibody link, soft body or ghost
//      (only rigid bodies and plain collision objects take the volume model), keep the
//      create functions registered before install (the configuration's defaults, or your
//      own);
//   2. wraps the world's constraint solver in the force stage, the one place that writes
//      penalty forces into bodies: it computes every recorded pair's contact at this step's
//      positions, applies the forces in prepareSolve (so they enter this step's velocity
//      update, symplectic Euler) and restores the bodies' force accumulators in allSolved
//      (so nothing accumulates over substeps);
//   3. wraps the world's broadphase, so that world.getBroadphase() is a wrapper while
//      installed: everything is the original broadphase's (proxies, pair cache, queries),
//      except that a body whose polyhedra reach beyond its shape's AABB (a tessellation's
//      tolerance, a refined patch's, the refinement gap) by more than
//      gContactBreakingThreshold gets its AABB padded by the difference, so that no pair
//      is made late or freed while its polyhedra overlap. Keep your own pointer to the
//      broadphase you made: world.getBroadphase() is not a btDbvtBroadphase (or whatever
//      you made) while installed, so do not cast it to one. Proxies made on it directly
//      must carry their btCollisionObject as user pointer, as the world's do;
//   4. drops the algorithms of existing broadphase pairs so they are recreated.
// Destroying the returned handle uninstalls: the create functions registered before, the
// original solver and the original broadphase come back, with Bullet's own AABBs. The handle
// must not outlive the world, and a world takes one installation at a time (a second install
// throws). Replace the world's solver before install, not after: a solver set while installed
// bypasses the force stage (the handle warns once per run), and stays when the handle goes.
//
// Shapes (the margin rule of bullet_shapes.h): a box is its full half extents; a hull is
// the hull of its scaled points, its margin does not count; a sphere is exact; cylinders,
// capsules, cones and multi-spheres are tessellated once (bullet_smooth_shapes.h), and with
// def.refinePatches refined per pair about an approaching contact; a
// btBvhTriangleMeshShape or btHeightfieldTerrainShape is the solid it bounds (bullet_mesh.h).
// A shape's polyhedron is built on first use and rebuilt when its local scaling changes, or,
// for a hull or point cloud, its points' count or cached local AABB: after editing points in
// place call recalcLocalAabb(), as Bullet's broadphase needs anyway.
// Which kernel serves which pair: README, "Which algorithm handles which pair".
#pragma once

#include <bullet_ext/contact.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

class btDiscreteDynamicsWorld;
class btCollisionObject;

namespace bullet_ext {

enum class ContactMethod {
  Volume,       // the overlap-volume model
  Penetration,  // penalty on penetration depth: F = kn d^β at Bullet's contact points
};

// The measure of sphere-sphere and sphere-plane pairs.
enum class SphereModel {
  Volume,       // the overlap volume: a lens or a cap (paper §6)
  Penetration,  // the penetration depth d along the centres (paper §3)
};

// A body's override of the model its pairs use (setBodyModel). For a pair, Bullet wins over
// Penetration, which wins over Volume, which wins over Default (the def's choice).
enum class BodyModel {
  Default,      // def.method, and def.sphereModel for sphere pairs
  Volume,       // the overlap-volume model for every pair of this body
  Penetration,  // §3 for sphere pairs, the penetration baseline for the others
  Bullet,       // Bullet's own algorithm and rigid contacts (impulses)
};

// Where the penetration baseline takes its contact points from.
enum class PenetrationDetector {
  Bullet,  // Bullet's own algorithm for the pair: GJK with EPA, box-box clipping, a manifold
  Mpr,     // libccd's Minkowski portal refinement: one point per pair, the pair's polyhedra
};

enum class PairSelection {
  All,      // every pair of handled shapes
  Flagged,  // pairs where both bodies were flagged with setVolumeContact(body, true)
  Filter,   // pairs the filter accepts
};

// Per-body material; a negative value means "use the def's".
struct Material {
  double friction = -1.0;
  double restitution = -1.0;
};

// The rule that combines two materials: friction sqrt(μ_A μ_B), restitution min(e_A, e_B); a
// value unset in one (negative) is the other's.
Material combineMaterials(const Material& a, const Material& b);

struct WorldContactDef {
  ContactMethod method = ContactMethod::Volume;
  Potential potential = powerPotential(1e9, 2.0);

  // Normal damping as a coefficient of restitution in [0, 1] (1: elastic). The dashpot
  // coefficient is c = 2 ζ sqrt(k m_eff), k = dF/dd, with ζ chosen so that a head-on face
  // contact of this potential, its force clamped at zero (never attractive), rebounds with
  // exactly this restitution (dampingRatioForRestitution). The linear potential's face
  // force jumps at contact onset: no step resolves it, and its rebound is not controlled.
  double restitution = 1.0;

  // Coulomb friction with a Cundall-Strack tangential spring of stiffness
  // tangentialStiffnessRatio times the normal stiffness, capped at μ |F_n|.
  double friction = 0.0;
  double tangentialStiffnessRatio = 2.0 / 7.0;

  // Damping and friction over the contact patch rather than at one point: a rolling
  // dashpot c S/12 and a twisting spring-dashpot (k_t, c_t) S/6 capped at μ |F_n| r,
  // r = (2/3) sqrt(S/π), with S the patch's projected area |S_B| (contact-model.md §7).
  bool patchDamping = true;

  // Sphere-sphere and sphere-plane pairs under the volume method: lens/cap volume, or the
  // penetration depth with the law below (F = penetrationKn d^penetrationExponent; 1 linear,
  // 1.5 Hertz, see hertzConstant in sphere.h).
  SphereModel sphereModel = SphereModel::Volume;

  // Smooth shapes (btCylinderShape, btCapsuleShape, btConeShape, btMultiSphereShape) are
  // tessellated once per shape: the largest distance between the surface and its polyhedron,
  // relative to the shape's size; 0 chooses it from the expected overlap depth (tessellation.h).
  double tessellationTolerance = 0.0;

  // Adaptive patches for those smooth shapes (tessellation.h, tessellateRefined). When a
  // pair's polyhedra come within refinementGap of each other without overlapping, the pair
  // gets its own polyhedra of its smooth shapes, refined about the direction of the other
  // body (finer facets where the contact will be, the coarse tessellation elsewhere); other
  // pairs of the same bodies keep theirs. The pair returns to the coarse polyhedra when its
  // bodies are again farther apart than the gap. Energy: the pair's potential φ(V) depends
  // only on its own two polyhedra, and every switch happens at a step where neither the
  // coarse nor the refined polyhedra overlap (checked; φ = 0 on both sides of the switch), so
  // no energy is made or lost (except when a shape's scaling changes: its pairs drop their
  // patches at once, the shape having changed). A pair that arrives overlapping (faster than the
  // gap per step) keeps the coarse polyhedra for that contact and is reported in warnings(); so is
  // a patch beyond the polyhedron capacity (the finest that fits is used, or none). The patch is
  // fixed to the bodies while in contact: a contact that rolls or slides out of it is served
  // by the coarse facets. Pairs with a triangle mesh or height field, and the penetration
  // method's pairs, keep the coarse ones.
  bool refinePatches = false;
  double patchDepth = 0.01;     // expected overlap depth in the patch, relative to size: the
                                // patch tolerance is ε_auto(patchDepth) (tessellation.h)
  double patchHalfAngle = 0.0;  // radians, in [0, π); 0: 3 sqrt(2 δ / R) plus the coarse facet
                                // angle 2π/n, at most π/2 (δ = patchDepth·size, R the
                                // smallest curvature radius, n the coarse segments)
  double refinementGap = 0.0;   // relative to the smaller body's size; 0: four times the sum
                                // of the pair's coarse tolerances (absolute)

  // Penetration method: F = penetrationKn d^penetrationExponent per contact point.
  double penetrationKn = 1e7;
  double penetrationExponent = 1.0;
  // Bullet: Bullet's algorithm for the pair writes a private manifold (hulls lose their
  // margin); each of its points carries kn d^β with a dashpot sized for m_eff / N.
  // Mpr: one point per pair and no manifold. Two polyhedra (boxes, hulls, tessellated smooth
  // shapes) take computePenetration3 (penetration.h, MPR) on the shapes' polyhedra; a
  // polyhedron against a static plane takes its deepest vertex (depth: its distance below
  // the plane, normal: the plane's, point: the vertex; a face resting flat ties, and its
  // first vertex takes the whole force: a torque bias). The one point carries the pair, its
  // dashpot sized for the whole m_eff. Pairs with a sphere, and planar pairs, keep Bullet's.
  PenetrationDetector penetrationDetector = PenetrationDetector::Bullet;

  // Energy ledger (kinetic, gravitational, contact, dissipated) each step.
  bool computeEnergy = true;

  PairSelection selection = PairSelection::All;
  std::function<bool(const btCollisionObject*, const btCollisionObject*)> filter;

  // The runner's warning threshold: dt above this fraction of the critical step warns.
  double safeTimeStepFraction = 0.3;
};
WorldContactDef defaultWorldContactDef();

// Throws InvalidInput naming the field.
void validateWorldContactDef(const WorldContactDef& def);

// The state of energy at the start of the last step (positions and velocities of that step).
struct EnergyLedger {
  double kinetic = 0.0;
  double potentialGravity = 0.0;  // -Σ m g·x
  double potentialContact = 0.0;  // Σ φ(V) + tangential springs
  double dissipated = 0.0;        // by damping and friction, accumulated since install
  double dissipatedDamping = 0.0;
  double dissipatedFriction = 0.0;
  double total() const { return kinetic + potentialGravity + potentialContact + dissipated; }
  int contacts = 0;                  // active pairs
  double maxOverlapRatio = 0.0;      // largest V / min(V_A, V_B)
  double maxStiffnessPerMass = 0.0;  // largest k_eff / m_eff seen this step
  double criticalTimeStep = 0.0;     // 2 / sqrt(maxStiffnessPerMass); 0 when no contact
  int containedPairs = 0;            // one body wholly inside another: no restoring force
  int refinedPairs = 0;              // pairs using refined patches (def.refinePatches) this step
  long step = 0;                     // steps (substeps) taken since install
  double stageSeconds = 0.0;         // wall time of the last force stage (all overlap kernels)
};

// One active contact of the last step, for inspection.
struct ContactReport {
  const btCollisionObject* bodyA = nullptr;
  const btCollisionObject* bodyB = nullptr;
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::Zero();      // pushes A out of B
  Vec3 force_on_A = Vec3::Zero();  // total: model, damping and friction
  double volume = 0.0;             // the overlap measure: volume (area in 2D), depth under §3
  bool contained = false;
  bool refined = false;  // the pair used refined patches (def.refinePatches)
};

class ContactWorld {
 public:
  virtual ~ContactWorld() = default;
  virtual EnergyLedger ledger() const = 0;
  virtual const std::vector<ContactReport>& contacts() const = 0;
  virtual const WorldContactDef& def() const = 0;
  // Per-body settings (validated; throw InvalidInput).
  virtual void setMaterial(const btCollisionObject* body, const Material& material) = 0;
  virtual void setVolumeContact(const btCollisionObject* body, bool enabled) = 0;
  // The model this body's pairs use (BodyModel); takes effect from the next step.
  virtual void setBodyModel(const btCollisionObject* body, BodyModel model) = 0;
  virtual BodyModel bodyModel(const btCollisionObject* body) const = 0;
  // Persistent state per pair, in bytes (the algorithm object plus its pair state; a pair on
  // refined patches also holds its two polyhedra).
  virtual size_t pairStateBytes() const = 0;
  // Problems met during steps (a shape that could not be built, a body wholly inside
  // another): each distinct message once. Steps never throw.
  virtual std::vector<std::string> warnings() const = 0;
};

std::unique_ptr<ContactWorld> install(btDiscreteDynamicsWorld& world, const WorldContactDef& def);

// The damping ratio ζ whose clamped contact F = K d^q rebounds with restitution e (q = 1: a
// linear spring, analytic; q > 1 integrated once). A face contact has q = m - 1 under the
// power potential (faceForceExponent). For q < 1 (Hertz faces q = 1/2, linear q = 0) the
// stiffness is unbounded at onset and the linear law is used, both ways: measured rebounds are
// listed in the README. Throws InvalidInput for e outside [0, 1], ζ < 0, q < 0 or NaN.
double dampingRatioForRestitution(double e);
double dampingRatioForRestitution(double e, double q);
// The restitution of a clamped spring-dashpot with damping ratio ζ (the inverse).
double restitutionForDampingRatio(double zeta);
double restitutionForDampingRatio(double zeta, double q);
double faceForceExponent(const Potential& potential);

}  // namespace bullet_ext
