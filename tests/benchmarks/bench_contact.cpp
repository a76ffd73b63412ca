// bench_contact: the full energy-conserving contact against peers' narrow phases.
//
// What is timed (per call, one pair of bodies at one pose):
//   BM_Overlap3D/<shape>   computeContact3(A, X_WA, B, X_WB, def) from WORLD poses (the
//                          relative pose is computed inside the call, as in a simulation),
//                          def = power potential m = 2 with energy and contact point: volume,
//                          centroid, area vectors, moments, force, torque, normal, point.
//   BM_Overlap2D/<shape>   computeContact2(...) likewise.
//   BM_BulletBoxBox        btBoxBoxDetector::getClosestPoints into a Result that records the
//                          points (the bare detector, without btManifoldResult's cache).
//   BM_BulletGjkEpa/<hull> btGjkPairDetector + btVoronoiSimplexSolver +
//                          btGjkEpaPenetrationDepthSolver on two btConvexHullShape (default
//                          margin 0.04), a fresh detector per call as btConvexConvexAlgorithm
//                          makes one, the same maximum distance (margins + contact breaking
//                          threshold); the Result records the point. One point per call.
//   BM_BulletGjkEpaClip/<hull>  the full btConvexConvexAlgorithm::processCollision through a
//                          btCollisionDispatcher (btDefaultCollisionConfiguration) on two
//                          btCollisionObjects whose btConvexHullShapes have
//                          initializePolyhedralFeatures(): GJK-EPA for the normal, then
//                          btPolyhedralContactClipping::clipHullAgainstHull into a
//                          btPersistentManifold, which is cleared before every call (cold).
//   BM_LibccdMPR/<shape>   ccdMPRPenetration with support functions written here.
//   BM_Box2D/<shape>       b2CollidePolygons (float, local manifold only).
//   BM_FCL/box_box         fcl::collide with contacts (libccd solver; box-box specialisation),
//                          when FCL was found at configure time.
//
// Shapes: box_box = two boxes of half extents (1, 0.8, 0.6); hullN = two different hulls of
// N random points on the ellipsoid of radii (1, 0.8, 0.6) (the same point sets for every
// library); cylinder_nN = two N-sided cylinder hulls of radius 0.4 and half height 0.3 (ours
// only: with hull200, cost against size); box_hull20 / hull20_box = box_box's box and hull20's
// B, box first / hull first (ours only); square = two squares of half side 1; poly8 = two random 8-gons on the ellipse
// (1, 0.7).
//
// Poses: kPoses = 256 per (shape, regime), cycled through, from a fixed seed and a
// platform-independent generator, identical for every library. For each pose: a random
// relative rotation R_AB and direction u; B's centroid is placed at A's centroid + s u and s is
// bisected (on our kernel's `overlapping`) to the first-touch distance s0. Then
//   pen1  / pen10: s = s0 - δ with δ = 1 % / 10 % of the size L, i.e. the penetration depth
//                  measured ALONG THE APPROACH DIRECTION u (an upper bound of the minimum
//                  translational depth). L = cbrt(smaller volume) in 3D, sqrt(smaller area)
//                  in 2D. The mean overlap volume / smaller volume is reported as vol_frac.
//   separated_aabb_overlap: s = s0 + gap, gap uniform in [2 %, 10 %] of L, kept only if the
//                  world AABBs overlap (what a broadphase would hand to the narrow phase).
//                  Counters: sphere_out / plane_out = fraction rejected by our bounding-sphere
//                  / face-plane early-out, clipped = fraction that went through the full
//                  clipping and found nothing (edge-edge separations).
// The bare names (BM_Overlap3D/box_box, ...) use the pen10 poses. A is placed at a random world
// pose (rotation uniform, translation in [-10, 10]^3), X_WB = X_WA X_AB. Peers' counter
// `points` is the mean number of contact points they report per call.
//
// Results go through benchmark::DoNotOptimize; scalars as const values (benchmark 1.7.1's
// non-const overload uses a "+m,r" constraint that GCC can miscompile for scalars).
//
// Running (the machine is shared: repeat and compare medians; its processors can differ in
// speed, so pin the run to one):
//   taskset -c 0 bench_contact --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//                 --benchmark_enable_random_interleaving=true --benchmark_out=bench.json
//   python3 tests/benchmarks/ratio_table.py bench.json
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/contact.h>

#include <benchmark/benchmark.h>

#include <BulletCollision/BroadphaseCollision/btCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btBoxBoxDetector.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btCollisionObject.h>
#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <box2d/box2d.h>
#include <ccd/ccd.h>

#if defined(BULLET_EXT_BENCH_FCL)
#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace bullet_ext;

constexpr std::size_t kPoses = 256;  // a power of two: the index wraps with a mask
constexpr std::uint64_t kSeed = 20120615;
constexpr double kPi = 3.14159265358979323846;
constexpr double kWorldSpread = 10.0;
const Vec3 kBoxHalf(1.0, 0.8, 0.6);
const Vec3 kEllipsoid(1.0, 0.8, 0.6);
const Vec2 kSquareHalf(1.0, 1.0);
const Vec2 kEllipse(1.0, 0.7);

// ---------------------------------------------------------------------------------------------
// A random generator whose output does not depend on the standard library's distributions.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {  // Box-Muller
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  Vec3 direction() {
    for (;;) {
      const double x = normal();
      const double y = normal();
      const double z = normal();
      const Vec3 v(x, y, z);
      if (v.squaredNorm() > 1e-12) return v.normalized();
    }
  }
  Mat3 rotation() {  // uniform on SO(3): a normalised Gaussian quaternion
    const double w = normal();
    const double x = normal();
    const double y = normal();
    const double z = normal();
    Eigen::Quaterniond q(w, x, y, z);
    q.normalize();
    return q.toRotationMatrix();
  }
  Vec3 translation(double spread) {
    const double x = uniform(-spread, spread);
    const double y = uniform(-spread, spread);
    const double z = uniform(-spread, spread);
    return {x, y, z};
  }

 private:
  std::mt19937_64 engine_;
};

std::vector<Vec3> ellipsoidPoints(Rng& rng, int n, const Vec3& radii) {
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i) pts.push_back(radii.cwiseProduct(rng.direction()));
  return pts;
}

std::vector<Vec2> ellipsePolygon(Rng& rng, int n, const Vec2& radii) {
  std::vector<double> angles;
  for (int i = 0; i < n; ++i) angles.push_back(rng.uniform(0.0, 2.0 * kPi));
  std::sort(angles.begin(), angles.end());
  std::vector<Vec2> v;
  for (double a : angles) v.emplace_back(radii.x() * std::cos(a), radii.y() * std::sin(a));
  return v;
}

// ---------------------------------------------------------------------------------------------
// Regimes and pose sets.
enum class Regime { Pen1, Pen10, Separated };

struct Variant {
  const char* suffix;
  Regime regime;
};
// The bare name is the pen10 set (the same poses as /pen10).
constexpr Variant kVariants[] = {{"", Regime::Pen10},
                                 {"/pen1", Regime::Pen1},
                                 {"/pen10", Regime::Pen10},
                                 {"/separated_aabb_overlap", Regime::Separated}};

double penetrationFraction(Regime r) { return r == Regime::Pen1 ? 0.01 : 0.10; }

struct PoseStats {
  double volFrac = 0.0;    // mean overlap measure / smaller body's
  double sphereOut = 0.0;  // separated poses: fraction caught by the bounding spheres
  double planeOut = 0.0;   //   ... by the face planes
  double clipped = 0.0;    //   ... only by the full clipping
};

void setCounters(benchmark::State& st, const PoseStats& s, Regime r) {
  if (r == Regime::Separated) {
    st.counters["sphere_out"] = s.sphereOut;
    st.counters["plane_out"] = s.planeOut;
    st.counters["clipped"] = s.clipped;
  } else {
    st.counters["vol_frac"] = s.volFrac;
  }
}

struct PoseSet3 {
  std::vector<Pose3> X_WA, X_WB;
  std::vector<btTransform> bt_WA, bt_WB;
  PoseStats stats;
};

struct PoseSet2 {
  std::vector<Pose2> X_WA, X_WB;
  std::vector<double> angleA, angleB;  // world angles (Box2D wants them)
  PoseStats stats;
};

bool aabbOverlap3(const ConvexPolyhedron& A, const Pose3& X_WA, const ConvexPolyhedron& B,
                  const Pose3& X_WB) {
  auto box = [](const ConvexPolyhedron& P, const Pose3& X, Vec3& lo, Vec3& hi) {
    lo = Vec3::Constant(1e300);
    hi = Vec3::Constant(-1e300);
    for (const Vec3& v : P.vertices) {
      const Vec3 w = X * v;
      lo = lo.cwiseMin(w);
      hi = hi.cwiseMax(w);
    }
  };
  Vec3 loA, hiA, loB, hiB;
  box(A, X_WA, loA, hiA);
  box(B, X_WB, loB, hiB);
  return (loA.array() <= hiB.array()).all() && (loB.array() <= hiA.array()).all();
}

bool aabbOverlap2(const ConvexPolygon& A, const Pose2& X_WA, const ConvexPolygon& B,
                  const Pose2& X_WB) {
  auto box = [](const ConvexPolygon& P, const Pose2& X, Vec2& lo, Vec2& hi) {
    lo = Vec2::Constant(1e300);
    hi = Vec2::Constant(-1e300);
    for (const Vec2& v : P.vertices) {
      const Vec2 w = X * v;
      lo = lo.cwiseMin(w);
      hi = hi.cwiseMax(w);
    }
  };
  Vec2 loA, hiA, loB, hiB;
  box(A, X_WA, loA, hiA);
  box(B, X_WB, loB, hiB);
  return (loA.array() <= hiB.array()).all() && (loB.array() <= hiA.array()).all();
}

PoseSet3 makePoses3(const ConvexPolyhedron& A, const ConvexPolyhedron& B, Regime regime,
                    std::uint64_t seed) {
  Rng rng(seed);
  const double Vmin = std::min(A.volume, B.volume);
  const double L = std::cbrt(Vmin);
  const double far0 = A.boundingRadius + B.boundingRadius + (A.centroid - A.boundingCenter).norm() +
                      (B.centroid - B.boundingCenter).norm();
  PoseSet3 set;
  PoseStats sum;
  while (set.X_WA.size() < kPoses) {
    const Mat3 R = rng.rotation();
    const Vec3 u = rng.direction();
    auto at = [&](double s) { return Pose3(R, A.centroid + s * u - R * B.centroid); };
    auto overlapping = [&](double s) { return computeOverlap3(A, B, at(s)).overlapping; };
    double lo = 0.0, hi = far0;  // lo overlaps, hi does not
    if (!overlapping(lo) || overlapping(hi)) continue;
    for (int it = 0; it < 200 && hi - lo > 1e-14 * L; ++it) {
      const double mid = 0.5 * (lo + hi);
      (overlapping(mid) ? lo : hi) = mid;
    }
    const bool separated = regime == Regime::Separated;
    const double s = separated ? hi + rng.uniform(0.02, 0.10) * L : lo - penetrationFraction(regime) * L;
    const Pose3 X_AB = at(s);
    const Mat3 R_WA = rng.rotation();
    const Pose3 X_WA(R_WA, rng.translation(kWorldSpread));
    const Pose3 X_WB = X_WA * X_AB;
    // Check with exactly the relative pose the benchmarked call will compute.
    const Pose3 X_AB_call = relativePose(X_WA, X_WB);
    const Overlap3 o = computeOverlap3(A, B, X_AB_call);
    if (separated) {
      if (o.overlapping || !aabbOverlap3(A, X_WA, B, X_WB)) continue;
      const Vec3 c = X_AB_call * B.boundingCenter - A.boundingCenter;
      const double r = A.boundingRadius + B.boundingRadius;
      if (c.squaredNorm() >= r * r) {
        sum.sphereOut += 1.0;
      } else if (provablySeparated3(A, B, X_AB_call)) {
        sum.planeOut += 1.0;
      } else {
        sum.clipped += 1.0;
      }
    } else {
      if (!o.overlapping) continue;
      sum.volFrac += o.volume / Vmin;
    }
    set.X_WA.push_back(X_WA);
    set.X_WB.push_back(X_WB);
    set.bt_WA.push_back(toBullet(X_WA));
    set.bt_WB.push_back(toBullet(X_WB));
  }
  const double n = static_cast<double>(kPoses);
  set.stats = {sum.volFrac / n, sum.sphereOut / n, sum.planeOut / n, sum.clipped / n};
  return set;
}

PoseSet2 makePoses2(const ConvexPolygon& A, const ConvexPolygon& B, Regime regime,
                    std::uint64_t seed) {
  Rng rng(seed);
  const double Amin = std::min(A.area, B.area);
  const double L = std::sqrt(Amin);
  const double far0 = A.boundingRadius + B.boundingRadius + (A.centroid - A.boundingCenter).norm() +
                      (B.centroid - B.boundingCenter).norm();
  PoseSet2 set;
  PoseStats sum;
  while (set.X_WA.size() < kPoses) {
    const double theta = rng.uniform(0.0, 2.0 * kPi);
    const double phi = rng.uniform(0.0, 2.0 * kPi);
    const Vec2 u(std::cos(phi), std::sin(phi));
    const Pose2 rot(theta, Vec2::Zero());
    auto at = [&](double s) { return Pose2(rot.R, A.centroid + s * u - rot.R * B.centroid); };
    auto overlapping = [&](double s) { return computeOverlap2(A, B, at(s)).overlapping; };
    double lo = 0.0, hi = far0;
    if (!overlapping(lo) || overlapping(hi)) continue;
    for (int it = 0; it < 200 && hi - lo > 1e-14 * L; ++it) {
      const double mid = 0.5 * (lo + hi);
      (overlapping(mid) ? lo : hi) = mid;
    }
    const bool separated = regime == Regime::Separated;
    const double s = separated ? hi + rng.uniform(0.02, 0.10) * L : lo - penetrationFraction(regime) * L;
    const Pose2 X_AB = at(s);
    const double angleA = rng.uniform(0.0, 2.0 * kPi);
    const double tx = rng.uniform(-kWorldSpread, kWorldSpread);
    const double ty = rng.uniform(-kWorldSpread, kWorldSpread);
    const Pose2 X_WA(angleA, Vec2(tx, ty));
    const Pose2 X_WB(angleA + theta, X_WA * X_AB.p);
    const Pose2 X_AB_call = relativePose(X_WA, X_WB);
    const Overlap2 o = computeOverlap2(A, B, X_AB_call);
    if (separated) {
      if (o.overlapping || !aabbOverlap2(A, X_WA, B, X_WB)) continue;
      const Vec2 c = X_AB_call * B.boundingCenter - A.boundingCenter;
      const double r = A.boundingRadius + B.boundingRadius;
      if (c.squaredNorm() >= r * r) {
        sum.sphereOut += 1.0;
      } else if (provablySeparated2(A, B, X_AB_call)) {
        sum.planeOut += 1.0;
      } else {
        sum.clipped += 1.0;
      }
    } else {
      if (!o.overlapping) continue;
      sum.volFrac += o.area / Amin;
    }
    set.X_WA.push_back(X_WA);
    set.X_WB.push_back(X_WB);
    set.angleA.push_back(angleA);
    set.angleB.push_back(angleA + theta);
  }
  const double n = static_cast<double>(kPoses);
  set.stats = {sum.volFrac / n, sum.sphereOut / n, sum.planeOut / n, sum.clipped / n};
  return set;
}

// ---------------------------------------------------------------------------------------------
// Shapes, built once, with their pose sets cached per regime.
struct Shape3 {
  std::string name;
  bool isBox = false;
  std::vector<Vec3> pointsA, pointsB;  // hulls only
  ConvexPolyhedron A, B;
  std::uint64_t seed = 0;
  std::map<Regime, PoseSet3> poses;

  const PoseSet3& posesFor(Regime r) {
    auto it = poses.find(r);
    if (it == poses.end()) {
      it = poses.emplace(r, makePoses3(A, B, r, seed + 7919 * static_cast<std::uint64_t>(r))).first;
    }
    return it->second;
  }
};

struct Shape2 {
  std::string name;
  bool isSquare = false;
  std::vector<Vec2> verticesA, verticesB;
  ConvexPolygon A, B;
  std::uint64_t seed = 0;
  std::map<Regime, PoseSet2> poses;

  const PoseSet2& posesFor(Regime r) {
    auto it = poses.find(r);
    if (it == poses.end()) {
      it = poses.emplace(r, makePoses2(A, B, r, seed + 7919 * static_cast<std::uint64_t>(r))).first;
    }
    return it->second;
  }
};

Shape3& boxShape() {
  static Shape3 s = [] {
    Shape3 x;
    x.name = "box_box";
    x.isBox = true;
    x.A = makeBox(kBoxHalf, "box A");
    x.B = makeBox(kBoxHalf, "box B");
    x.seed = kSeed + 1;
    return x;
  }();
  return s;
}

Shape3& hullShape(int n) {
  static std::map<int, Shape3> cache;
  auto it = cache.find(n);
  if (it == cache.end()) {
    Shape3 x;
    x.name = "hull" + std::to_string(n);
    Rng rng(kSeed + 100 + static_cast<std::uint64_t>(n));
    x.pointsA = ellipsoidPoints(rng, n, kEllipsoid);
    x.pointsB = ellipsoidPoints(rng, n, kEllipsoid);
    x.A = makeConvexHull(x.pointsA, x.name + " A");
    x.B = makeConvexHull(x.pointsB, x.name + " B");
    x.seed = kSeed + 200 + static_cast<std::uint64_t>(n);
    it = cache.emplace(n, std::move(x)).first;
  }
  return it->second;
}

// A box and hull20's B, in both orders (ours only): a box first is clipped from one side.
Shape3& boxHullShape(bool boxFirst) {
  static std::map<bool, Shape3> cache;
  auto it = cache.find(boxFirst);
  if (it == cache.end()) {
    Shape3 x;
    x.name = boxFirst ? "box_hull20" : "hull20_box";
    const ConvexPolyhedron box = makeBox(kBoxHalf, "box");
    const ConvexPolyhedron& hull = hullShape(20).B;
    x.A = boxFirst ? box : hull;
    x.B = boxFirst ? hull : box;
    x.seed = kSeed + 300 + (boxFirst ? 1 : 0);
    it = cache.emplace(boxFirst, std::move(x)).first;
  }
  return it->second;
}

// Two n-sided cylinders (radius 0.4, half height 0.3): the hull of n points on each rim circle,
// B's rims turned by half a side against A's.
Shape3& cylinderShape(int n) {
  static std::map<int, Shape3> cache;
  auto it = cache.find(n);
  if (it == cache.end()) {
    Shape3 x;
    x.name = "cylinder_n" + std::to_string(n);
    for (int k = 0; k < n; ++k) {
      for (const double z : {-0.3, 0.3}) {
        const double a = 2.0 * kPi * k / n;
        const double b = a + kPi / n;
        x.pointsA.emplace_back(0.4 * std::cos(a), 0.4 * std::sin(a), z);
        x.pointsB.emplace_back(0.4 * std::cos(b), 0.4 * std::sin(b), z);
      }
    }
    x.A = makeConvexHull(x.pointsA, x.name + " A");
    x.B = makeConvexHull(x.pointsB, x.name + " B");
    x.seed = kSeed + 500 + static_cast<std::uint64_t>(n);
    it = cache.emplace(n, std::move(x)).first;
  }
  return it->second;
}

Shape2& squareShape() {
  static Shape2 s = [] {
    Shape2 x;
    x.name = "square";
    x.isSquare = true;
    x.A = makeRectangle(kSquareHalf, "square A");
    x.B = makeRectangle(kSquareHalf, "square B");
    x.verticesA = x.A.vertices;
    x.verticesB = x.B.vertices;
    x.seed = kSeed + 2;
    return x;
  }();
  return s;
}

Shape2& polyShape(int n) {
  static std::map<int, Shape2> cache;
  auto it = cache.find(n);
  if (it == cache.end()) {
    Shape2 x;
    x.name = "poly" + std::to_string(n);
    Rng rng(kSeed + 300 + static_cast<std::uint64_t>(n));
    x.verticesA = ellipsePolygon(rng, n, kEllipse);
    x.verticesB = ellipsePolygon(rng, n, kEllipse);
    x.A = makePolygon(x.verticesA, x.name + " A");
    x.B = makePolygon(x.verticesB, x.name + " B");
    x.verticesA = x.A.vertices;  // what survives validation, for the peers too
    x.verticesB = x.B.vertices;
    x.seed = kSeed + 400 + static_cast<std::uint64_t>(n);
    it = cache.emplace(n, std::move(x)).first;
  }
  return it->second;
}

ContactDef benchDef() {
  ContactDef def;
  def.potential = powerPotential(1.0e6, 2.0);
  def.computeEnergy = true;
  def.computeContactPoint = true;
  validateContactDef(def);
  return def;
}

// ---------------------------------------------------------------------------------------------
// Ours.
void benchOurs3(benchmark::State& st, Shape3* shape, Regime regime) {
  const PoseSet3& ps = shape->posesFor(regime);
  const ContactDef def = benchDef();
  const ConvexPolyhedron& A = shape->A;
  const ConvexPolyhedron& B = shape->B;
  std::size_t i = 0;
  for (auto _ : st) {
    const Contact3 c = computeContact3(A, ps.X_WA[i], B, ps.X_WB[i], def);
    benchmark::DoNotOptimize(c);
    i = (i + 1) & (kPoses - 1);
  }
  setCounters(st, ps.stats, regime);
}

void benchOurs2(benchmark::State& st, Shape2* shape, Regime regime) {
  const PoseSet2& ps = shape->posesFor(regime);
  const ContactDef def = benchDef();
  const ConvexPolygon& A = shape->A;
  const ConvexPolygon& B = shape->B;
  std::size_t i = 0;
  for (auto _ : st) {
    const Contact2 c = computeContact2(A, ps.X_WA[i], B, ps.X_WB[i], def);
    benchmark::DoNotOptimize(c);
    i = (i + 1) & (kPoses - 1);
  }
  setCounters(st, ps.stats, regime);
}

// ---------------------------------------------------------------------------------------------
// Bullet.
struct PointRecorder : public btDiscreteCollisionDetectorInterface::Result {
  static constexpr int kMax = 16;
  int count = 0;
  btVector3 normal[kMax];
  btVector3 point[kMax];
  btScalar depth[kMax];

  void setShapeIdentifiersA(int, int) override {}
  void setShapeIdentifiersB(int, int) override {}
  void addContactPoint(const btVector3& normalOnBInWorld, const btVector3& pointInWorld,
                       btScalar d) override {
    if (count < kMax) {
      normal[count] = normalOnBInWorld;
      point[count] = pointInWorld;
      depth[count] = d;
      ++count;
    }
  }
};

// Mean number of points a peer reports per call, counted in a pass after the timed loop.
template <class Call>
void setPointsCounter(benchmark::State& st, Call call) {
  double points = 0.0;
  for (std::size_t k = 0; k < kPoses; ++k) points += call(k);
  st.counters["points"] = points / static_cast<double>(kPoses);
}

void benchBulletBoxBox(benchmark::State& st, Shape3* shape, Regime regime) {
  const PoseSet3& ps = shape->posesFor(regime);
  btBoxShape boxA(toBullet(kBoxHalf));
  btBoxShape boxB(toBullet(kBoxHalf));
  btBoxBoxDetector detector(&boxA, &boxB);
  btDiscreteCollisionDetectorInterface::ClosestPointInput input;
  PointRecorder rec;
  auto call = [&](std::size_t k) {
    input.m_transformA = ps.bt_WA[k];
    input.m_transformB = ps.bt_WB[k];
    rec.count = 0;
    detector.getClosestPoints(input, rec, nullptr);
    return rec.count;
  };
  std::size_t i = 0;
  for (auto _ : st) {
    call(i);
    benchmark::DoNotOptimize(rec);
    i = (i + 1) & (kPoses - 1);
  }
  setPointsCounter(st, call);
  setCounters(st, ps.stats, regime);
}

std::unique_ptr<btConvexHullShape> bulletHull(const std::vector<Vec3>& points, bool polyhedral) {
  auto hull = std::make_unique<btConvexHullShape>();
  for (std::size_t k = 0; k < points.size(); ++k) hull->addPoint(toBullet(points[k]), k + 1 == points.size());
  if (polyhedral) hull->initializePolyhedralFeatures();
  return hull;
}

void benchBulletGjkEpa(benchmark::State& st, Shape3* shape, Regime regime) {
  const PoseSet3& ps = shape->posesFor(regime);
  const auto hullA = bulletHull(shape->pointsA, false);
  const auto hullB = bulletHull(shape->pointsB, false);
  btVoronoiSimplexSolver simplex;
  btGjkEpaPenetrationDepthSolver epa;
  btDiscreteCollisionDetectorInterface::ClosestPointInput input;
  // As btConvexConvexAlgorithm: report points within the margins plus the breaking threshold.
  const btScalar reach = hullA->getMargin() + hullB->getMargin() + gContactBreakingThreshold;
  input.m_maximumDistanceSquared = reach * reach;
  PointRecorder rec;
  auto call = [&](std::size_t k) {
    btGjkPairDetector gjk(hullA.get(), hullB.get(), &simplex, &epa);  // cold, as Bullet 3 does
    input.m_transformA = ps.bt_WA[k];
    input.m_transformB = ps.bt_WB[k];
    rec.count = 0;
    gjk.getClosestPoints(input, rec, nullptr);
    return rec.count;
  };
  std::size_t i = 0;
  for (auto _ : st) {
    call(i);
    benchmark::DoNotOptimize(rec);
    i = (i + 1) & (kPoses - 1);
  }
  setPointsCounter(st, call);
  setCounters(st, ps.stats, regime);
}

void benchBulletGjkEpaClip(benchmark::State& st, Shape3* shape, Regime regime) {
  const PoseSet3& ps = shape->posesFor(regime);
  const auto hullA = bulletHull(shape->pointsA, true);
  const auto hullB = bulletHull(shape->pointsB, true);
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btCollisionObject objA, objB;
  objA.setCollisionShape(hullA.get());
  objB.setCollisionShape(hullB.get());
  objA.setWorldTransform(ps.bt_WA[0]);
  objB.setWorldTransform(ps.bt_WB[0]);
  btPersistentManifold* manifold = dispatcher.getNewManifold(&objA, &objB);
  btCollisionAlgorithm* algorithm = nullptr;
  {
    const btCollisionObjectWrapper wA(nullptr, hullA.get(), &objA, ps.bt_WA[0], -1, -1);
    const btCollisionObjectWrapper wB(nullptr, hullB.get(), &objB, ps.bt_WB[0], -1, -1);
    algorithm = dispatcher.findAlgorithm(&wA, &wB, manifold, BT_CONTACT_POINT_ALGORITHMS);
  }
  const btDispatcherInfo info;
  auto call = [&](std::size_t k) {
    objA.setWorldTransform(ps.bt_WA[k]);
    objB.setWorldTransform(ps.bt_WB[k]);
    const btCollisionObjectWrapper wA(nullptr, hullA.get(), &objA, ps.bt_WA[k], -1, -1);
    const btCollisionObjectWrapper wB(nullptr, hullB.get(), &objB, ps.bt_WB[k], -1, -1);
    btManifoldResult result(&wA, &wB);
    manifold->clearManifold();  // cold: no points carried over from the previous pose
    algorithm->processCollision(&wA, &wB, info, &result);
    return manifold->getNumContacts();
  };
  std::size_t i = 0;
  for (auto _ : st) {
    // A const scalar: benchmark 1.7.1's non-const DoNotOptimize uses a "+m,r" constraint that
    // GCC can miscompile for scalars (the value read back is garbage).
    const int n = call(i);
    benchmark::DoNotOptimize(n);
    i = (i + 1) & (kPoses - 1);
  }
  setPointsCounter(st, call);
  setCounters(st, ps.stats, regime);
  algorithm->~btCollisionAlgorithm();
  dispatcher.freeCollisionAlgorithm(algorithm);
  dispatcher.releaseManifold(manifold);
}

// ---------------------------------------------------------------------------------------------
// libccd: support functions in the world frame.
struct CcdBody {
  Mat3 R;
  Vec3 p;
  Vec3 half;                        // box
  const std::vector<Vec3>* points;  // hull (body frame), or null for a box
  Vec3 center;                      // world
};

void ccdSupport(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const CcdBody& b = *static_cast<const CcdBody*>(obj);
  const Vec3 d = b.R.transpose() * Vec3(dir->v[0], dir->v[1], dir->v[2]);
  Vec3 local;
  if (b.points == nullptr) {
    local = Vec3(d.x() >= 0 ? b.half.x() : -b.half.x(), d.y() >= 0 ? b.half.y() : -b.half.y(),
                 d.z() >= 0 ? b.half.z() : -b.half.z());
  } else {
    const std::vector<Vec3>& pts = *b.points;
    std::size_t best = 0;
    double bestDot = pts[0].dot(d);
    for (std::size_t k = 1; k < pts.size(); ++k) {
      const double dk = pts[k].dot(d);
      if (dk > bestDot) {
        bestDot = dk;
        best = k;
      }
    }
    local = pts[best];
  }
  const Vec3 w = b.R * local + b.p;
  out->v[0] = w.x();
  out->v[1] = w.y();
  out->v[2] = w.z();
}

void ccdCenter(const void* obj, ccd_vec3_t* out) {
  const CcdBody& b = *static_cast<const CcdBody*>(obj);
  out->v[0] = b.center.x();
  out->v[1] = b.center.y();
  out->v[2] = b.center.z();
}

struct CcdResult {
  int status = -1;  // 0: penetrating
  ccd_real_t depth = 0;
  ccd_vec3_t dir, pos;
};

void benchLibccdMPR(benchmark::State& st, Shape3* shape, Regime regime) {
  const PoseSet3& ps = shape->posesFor(regime);
  std::vector<CcdBody> bodiesA, bodiesB;
  for (std::size_t k = 0; k < kPoses; ++k) {
    const Pose3& XA = ps.X_WA[k];
    const Pose3& XB = ps.X_WB[k];
    const std::vector<Vec3>* pa = shape->isBox ? nullptr : &shape->A.vertices;
    const std::vector<Vec3>* pb = shape->isBox ? nullptr : &shape->B.vertices;
    bodiesA.push_back({XA.R, XA.p, kBoxHalf, pa, XA * shape->A.centroid});
    bodiesB.push_back({XB.R, XB.p, kBoxHalf, pb, XB * shape->B.centroid});
  }
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = ccdSupport;
  ccd.support2 = ccdSupport;
  ccd.center1 = ccdCenter;
  ccd.center2 = ccdCenter;
  std::size_t i = 0;
  for (auto _ : st) {
    CcdResult out;
    out.status = ccdMPRPenetration(&bodiesA[i], &bodiesB[i], &ccd, &out.depth, &out.dir, &out.pos);
    benchmark::DoNotOptimize(out);
    i = (i + 1) & (kPoses - 1);
  }
  setCounters(st, ps.stats, regime);
}

// ---------------------------------------------------------------------------------------------
// Box2D (float).
b2PolygonShape box2dPolygon(const std::vector<Vec2>& v) {
  std::vector<b2Vec2> pts;
  for (const Vec2& p : v) pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  b2PolygonShape s;
  s.Set(pts.data(), static_cast<int32>(pts.size()));
  return s;
}

void benchBox2D(benchmark::State& st, Shape2* shape, Regime regime) {
  const PoseSet2& ps = shape->posesFor(regime);
  b2PolygonShape polyA, polyB;
  if (shape->isSquare) {
    polyA.SetAsBox(static_cast<float>(kSquareHalf.x()), static_cast<float>(kSquareHalf.y()));
    polyB.SetAsBox(static_cast<float>(kSquareHalf.x()), static_cast<float>(kSquareHalf.y()));
  } else {
    polyA = box2dPolygon(shape->verticesA);
    polyB = box2dPolygon(shape->verticesB);
  }
  std::vector<b2Transform> xfA, xfB;
  for (std::size_t k = 0; k < kPoses; ++k) {
    const Vec2& pa = ps.X_WA[k].p;
    const Vec2& pb = ps.X_WB[k].p;
    xfA.emplace_back(b2Vec2(static_cast<float>(pa.x()), static_cast<float>(pa.y())),
                     b2Rot(static_cast<float>(ps.angleA[k])));
    xfB.emplace_back(b2Vec2(static_cast<float>(pb.x()), static_cast<float>(pb.y())),
                     b2Rot(static_cast<float>(ps.angleB[k])));
  }
  std::size_t i = 0;
  for (auto _ : st) {
    b2Manifold m;
    b2CollidePolygons(&m, &polyA, xfA[i], &polyB, xfB[i]);
    benchmark::DoNotOptimize(m);
    i = (i + 1) & (kPoses - 1);
  }
  setCounters(st, ps.stats, regime);
}

// ---------------------------------------------------------------------------------------------
// FCL (optional).
#if defined(BULLET_EXT_BENCH_FCL)
void benchFcl(benchmark::State& st, Shape3* shape, Regime regime) {
  const PoseSet3& ps = shape->posesFor(regime);
  const fcl::Boxd boxA(2.0 * kBoxHalf.x(), 2.0 * kBoxHalf.y(), 2.0 * kBoxHalf.z());
  const fcl::Boxd boxB(2.0 * kBoxHalf.x(), 2.0 * kBoxHalf.y(), 2.0 * kBoxHalf.z());
  std::vector<fcl::Transform3d> tfA, tfB;
  for (std::size_t k = 0; k < kPoses; ++k) {
    fcl::Transform3d a = fcl::Transform3d::Identity(), b = fcl::Transform3d::Identity();
    a.linear() = ps.X_WA[k].R;
    a.translation() = ps.X_WA[k].p;
    b.linear() = ps.X_WB[k].R;
    b.translation() = ps.X_WB[k].p;
    tfA.push_back(a);
    tfB.push_back(b);
  }
  const fcl::CollisionRequestd request(4, true);  // up to 4 contacts, with contact data
  fcl::CollisionResultd result;
  std::size_t i = 0;
  for (auto _ : st) {
    result.clear();
    const std::size_t n = fcl::collide(&boxA, tfA[i], &boxB, tfB[i], request, result);
    benchmark::DoNotOptimize(n);
    benchmark::DoNotOptimize(result);
    i = (i + 1) & (kPoses - 1);
  }
  setCounters(st, ps.stats, regime);
}
#endif

// ---------------------------------------------------------------------------------------------
template <class Fn, class Shape>
void registerVariants(const std::string& base, Fn fn, Shape* shape) {
  for (const Variant& v : kVariants) {
    const Regime r = v.regime;
    benchmark::RegisterBenchmark((base + v.suffix).c_str(),
                                 [fn, shape, r](benchmark::State& st) { fn(st, shape, r); });
  }
}

void registerAll() {
  registerVariants("BM_Overlap3D/box_box", benchOurs3, &boxShape());
  registerVariants("BM_Overlap3D/hull8", benchOurs3, &hullShape(8));
  registerVariants("BM_Overlap3D/hull20", benchOurs3, &hullShape(20));
  // Cost against size: cylinders of 16, 32, 64 sides and a hull of 200 points.
  for (const int n : {16, 32, 64}) {
    registerVariants("BM_Overlap3D/cylinder_n" + std::to_string(n), benchOurs3, &cylinderShape(n));
  }
  registerVariants("BM_Overlap3D/hull200", benchOurs3, &hullShape(200));
  registerVariants("BM_Overlap3D/box_hull20", benchOurs3, &boxHullShape(true));
  registerVariants("BM_Overlap3D/hull20_box", benchOurs3, &boxHullShape(false));
  registerVariants("BM_Overlap2D/square", benchOurs2, &squareShape());
  registerVariants("BM_Overlap2D/poly8", benchOurs2, &polyShape(8));

  registerVariants("BM_BulletBoxBox", benchBulletBoxBox, &boxShape());
  registerVariants("BM_BulletGjkEpa/hull8", benchBulletGjkEpa, &hullShape(8));
  registerVariants("BM_BulletGjkEpa/hull20", benchBulletGjkEpa, &hullShape(20));
  registerVariants("BM_BulletGjkEpaClip/hull8", benchBulletGjkEpaClip, &hullShape(8));
  registerVariants("BM_BulletGjkEpaClip/hull20", benchBulletGjkEpaClip, &hullShape(20));

  registerVariants("BM_LibccdMPR/box_box", benchLibccdMPR, &boxShape());
  registerVariants("BM_LibccdMPR/hull8", benchLibccdMPR, &hullShape(8));

  registerVariants("BM_Box2D/square", benchBox2D, &squareShape());
  registerVariants("BM_Box2D/poly8", benchBox2D, &polyShape(8));

#if defined(BULLET_EXT_BENCH_FCL)
  registerVariants("BM_FCL/box_box", benchFcl, &boxShape());
#endif

  benchmark::AddCustomContext("bullet_ext.poses",
                              std::to_string(kPoses) + " per (shape, regime), seed " +
                                  std::to_string(kSeed) + ", cycled");
  benchmark::AddCustomContext(
      "bullet_ext.penetration",
      "pen1/pen10: depth 1%/10% of L = cbrt(min volume) (3D) or sqrt(min area) (2D) along the "
      "approach direction past first touch; bare names = pen10; separated_aabb_overlap: gap "
      "2-10% of L, world AABBs overlap");
  benchmark::AddCustomContext("bullet_ext.ours",
                              "computeContact3/2 from world poses, power potential m=2, energy "
                              "and contact point");
}

}  // namespace

int main(int argc, char** argv) {
  registerAll();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
