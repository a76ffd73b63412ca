// bench_shapes: spheres and tessellated shapes against Bullet's sphere-sphere algorithm and
// our own box-box, in one run (the targets of the shapes work are ratios of these).
//
//   BM_Sphere/sphere_sphere      computeContactSphereSphere (lens: volume, centroid, force, point)
//   BM_BulletSphereSphere        btSphereSphereCollisionAlgorithm::processCollision into a
//                                btManifoldResult (the manifold is cleared before each call)
//   BM_Sphere/sphere_box         computeContactSpherePolyhedron, exact sphere ∩ box
//   BM_Overlap3D/box_box_ref     computeContact3 on two boxes of the same size as the sphere
//   BM_Tessellated/cylinder_crossed_n<N>  computeContact3 on two crossed N-sided cylinders
//   BM_Tessellated/cylinder_crossed_patch  the same pair as refined patches about the contact,
//                                (docs/tessellation.md's cylinder-crossed-patch row at 1 % force
//                                error: R 0.1, half lengths 0.15 and 0.12, depth 0.01 R, coarse
//                                0.02, patch 4e-4 over 3a/R; each patch off the contact by up
//                                to a/R), one refined pair per pose
//   BM_Tessellated/refine_cylinder_patch/<0|1>  tessellateRefined for that cylinder's patch, the
//                                coarse grid searched (0) or given (1, as the world does)
//
// Poses: 256 per benchmark from a fixed seed, A at a random world pose, B at a random
// direction with a penetration of 1 % / 10 % of the size along it (bisected on first touch).
//
//   taskset -c 0 bench_shapes --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// (pinned: the machine's processors can differ in speed, and a run that moves skews ratios)
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/contact.h>
#include <bullet_ext/sphere.h>
#include <bullet_ext/tessellation.h>

#include <benchmark/benchmark.h>

#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionDispatch/btSphereSphereCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

namespace {

using namespace bullet_ext;

constexpr std::size_t kPoses = 256;

Mat3 randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n;
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

struct Poses {
  std::vector<Pose3> X_WA, X_WB;
};

// B approaches A along a random direction; first touch by bisection on `overlaps`, then B
// moves `depth` further in.
Poses makePoses(const std::function<bool(const Pose3&)>& overlaps, double reach, double depth, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  Poses p;
  while (p.X_WA.size() < kPoses) {
    const Mat3 R_AB = randomRotation(rng);
    const Vec3 dir = randomRotation(rng).col(0);
    double lo = 0.0, hi = reach;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (overlaps(Pose3(R_AB, mid * dir)) ? lo : hi) = mid;
    }
    const Pose3 X_AB(R_AB, (hi - depth) * dir);
    if (!overlaps(X_AB)) continue;
    const Pose3 X_WA(randomRotation(rng), Vec3(u(rng), u(rng), u(rng)));
    p.X_WA.push_back(X_WA);
    p.X_WB.push_back(X_WA * X_AB);
  }
  return p;
}

ContactDef fullDef() {
  ContactDef def = defaultContactDef();
  def.potential = powerPotential(1e6, 2.0);
  def.computeEnergy = true;
  def.computeContactPoint = true;
  return def;
}

constexpr double kR = 0.5;                     // sphere radius
const Vec3 kBoxHalf = Vec3::Constant(0.4030);  // a box of the sphere's volume

const ConvexPolyhedron& box() {
  static const ConvexPolyhedron b = makeBox(kBoxHalf);
  return b;
}

double depthFor(int pct) { return pct * 0.01 * 2 * kR; }

void BM_SphereSphere(benchmark::State& st) {
  const ContactDef def = fullDef();
  const Poses ps = makePoses([](const Pose3& X) { return computeOverlapSphereSphere(kR, kR, X.p).overlapping; },
                             4 * kR, depthFor(static_cast<int>(st.range(0))), 1);
  std::size_t i = 0;
  for (auto _ : st) {
    const Contact3 c = computeContactSphereSphere(kR, ps.X_WA[i].p, kR, ps.X_WB[i].p, def);
    benchmark::DoNotOptimize(c);
    i = (i + 1) & (kPoses - 1);
  }
}

void BM_BulletSphereSphere(benchmark::State& st) {
  const Poses ps = makePoses([](const Pose3& X) { return computeOverlapSphereSphere(kR, kR, X.p).overlapping; },
                             4 * kR, depthFor(static_cast<int>(st.range(0))), 1);
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btSphereShape sA(kR), sB(kR);
  btCollisionObject oA, oB;
  oA.setCollisionShape(&sA);
  oB.setCollisionShape(&sB);
  btPersistentManifold manifold(&oA, &oB, 0, btScalar(0.02), btScalar(0.02));
  btCollisionAlgorithmConstructionInfo ci(&dispatcher, 0);
  ci.m_manifold = &manifold;
  std::vector<btTransform> tA, tB;
  for (std::size_t k = 0; k < kPoses; ++k) {
    tA.push_back(toBullet(ps.X_WA[k]));
    tB.push_back(toBullet(ps.X_WB[k]));
  }
  btDispatcherInfo info;
  std::size_t i = 0;
  for (auto _ : st) {
    oA.setWorldTransform(tA[i]);
    oB.setWorldTransform(tB[i]);
    btCollisionObjectWrapper wA(nullptr, &sA, &oA, tA[i], -1, -1);
    btCollisionObjectWrapper wB(nullptr, &sB, &oB, tB[i], -1, -1);
    btSphereSphereCollisionAlgorithm alg(&manifold, ci, &wA, &wB);
    btManifoldResult result(&wA, &wB);
    manifold.clearManifold();
    alg.processCollision(&wA, &wB, info, &result);
    benchmark::DoNotOptimize(manifold.getNumContacts());
    i = (i + 1) & (kPoses - 1);
  }
}

void BM_SphereBox(benchmark::State& st) {
  const ContactDef def = fullDef();
  const Poses ps = makePoses(
      [](const Pose3& X) { return computeOverlapSpherePolyhedron(kR, box(), X).overlapping; }, 4 * kR,
      depthFor(static_cast<int>(st.range(0))), 2);
  std::size_t i = 0;
  for (auto _ : st) {
    const Contact3 c = computeContactSpherePolyhedron(kR, ps.X_WA[i], box(), ps.X_WB[i], def);
    benchmark::DoNotOptimize(c);
    i = (i + 1) & (kPoses - 1);
  }
}

void BM_BoxBoxRef(benchmark::State& st) {
  const ContactDef def = fullDef();
  const Poses ps = makePoses([](const Pose3& X) { return computeOverlap3(box(), box(), X).overlapping; }, 4 * kR,
                             depthFor(static_cast<int>(st.range(0))), 3);
  std::size_t i = 0;
  for (auto _ : st) {
    const Contact3 c = computeContact3(box(), ps.X_WA[i], box(), ps.X_WB[i], def);
    benchmark::DoNotOptimize(c);
    i = (i + 1) & (kPoses - 1);
  }
}

void BM_CylindersCrossed(benchmark::State& st) {
  const ContactDef def = fullDef();
  const int n = static_cast<int>(st.range(0));
  const ConvexPolyhedron cyl = tessellateWithSegments(cylinderShape(0.3, 0.6), n).polyhedron;
  // Crossed: B's axis along A's x, B below A along -y... approach along y at a random angle.
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-10.0, 10.0), a(-0.3, 0.3);
  Poses ps;
  const Mat3 crossed = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()).toRotationMatrix();
  while (ps.X_WA.size() < kPoses) {
    const Mat3 R_AB = Eigen::AngleAxisd(a(rng), Vec3::UnitZ()).toRotationMatrix() * crossed;
    const Vec3 dir = Vec3::UnitY();
    const Pose3 X_AB(R_AB, (0.6 - 0.01 * 0.6) * dir);  // 1 % of the diameter deep
    const Pose3 X_WA(randomRotation(rng), Vec3(u(rng), u(rng), u(rng)));
    ps.X_WA.push_back(X_WA);
    ps.X_WB.push_back(X_WA * X_AB);
  }
  std::size_t i = 0;
  for (auto _ : st) {
    const Contact3 c = computeContact3(cyl, ps.X_WA[i], cyl, ps.X_WB[i], def);
    benchmark::DoNotOptimize(c);
    i = (i + 1) & (kPoses - 1);
  }
  st.counters["faces"] = cyl.numFaces();
}

// Making one refined patch, as a world pair does when it comes within the gap: the study's
// cylinder and patch (coarse 0.02, patch 4e-4 over 3a/R), its coarse grid searched again
// (arg 0) or given as the coarse tessellation's segments (arg 1, what the world passes).
void BM_RefineCylinderPatch(benchmark::State& st) {
  const double R = 0.1, h = 0.15, d = 0.01 * R;
  TessellationDef coarse = defaultTessellationDef();
  coarse.tolerance = 0.02;
  RefinementDef patch = defaultRefinementDef();
  patch.tolerance = 4e-4;
  patch.halfAngle = 3 * std::sqrt(R * d) / R;
  patch.direction = Vec3(0.3, -1.0, 0.1).normalized();
  if (st.range(0) == 1) patch.coarseSegments = tessellate(cylinderShape(R, h), coarse).segments;
  int faces = 0;
  for (auto _ : st) {
    const Tessellation t = tessellateRefined(cylinderShape(R, h), coarse, patch);
    faces = t.polyhedron.numFaces();
    benchmark::DoNotOptimize(faces);
  }
  st.counters["faces"] = faces;
}

void BM_CylindersCrossedPatch(benchmark::State& st) {
  const ContactDef def = fullDef();
  const double R = 0.1, h = 0.15, d = 0.01 * R, D = 2 * R - d;
  const double aR = std::sqrt(R * d) / R;
  TessellationDef coarse = defaultTessellationDef();
  coarse.tolerance = 0.02;
  RefinementDef patch = defaultRefinementDef();
  patch.tolerance = 4e-4;
  patch.halfAngle = 3 * aR;
  patch.coarseSegments = tessellate(cylinderShape(R, h), coarse).segments;  // the same for 0.8 h
  const Mat3 toX = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()).toRotationMatrix();
  const Mat3 toY = Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitX()).toRotationMatrix();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> spin(0, 2 * M_PI), off(-1, 1), u(-10.0, 10.0);
  std::vector<ConvexPolyhedron> As, Bs;
  Poses ps;
  while (ps.X_WA.size() < kPoses) {
    // Crossed axes (A along x, B along y), B above A by D, random spins about the axes.
    const Pose3 X_CA(toX * Eigen::AngleAxisd(spin(rng), Vec3::UnitZ()).toRotationMatrix(), Vec3::Zero());
    const Pose3 X_CB(toY * Eigen::AngleAxisd(spin(rng), Vec3::UnitZ()).toRotationMatrix(), Vec3(0, 0, D));
    patch.direction = Eigen::AngleAxisd(off(rng) * aR, Vec3::UnitZ()).toRotationMatrix() *
                      (X_CA.R.transpose() * Vec3::UnitZ());
    As.push_back(tessellateRefined(cylinderShape(R, h), coarse, patch).polyhedron);
    patch.direction = Eigen::AngleAxisd(off(rng) * aR, Vec3::UnitZ()).toRotationMatrix() *
                      (X_CB.R.transpose() * -Vec3::UnitZ());
    Bs.push_back(tessellateRefined(cylinderShape(R, 0.8 * h), coarse, patch).polyhedron);
    // The pair at a random world pose.
    const Pose3 X_WC(randomRotation(rng), Vec3(u(rng), u(rng), u(rng)));
    ps.X_WA.push_back(X_WC * X_CA);
    ps.X_WB.push_back(X_WC * X_CB);
  }
  std::size_t i = 0;
  for (auto _ : st) {
    const Contact3 c = computeContact3(As[i], ps.X_WA[i], Bs[i], ps.X_WB[i], def);
    benchmark::DoNotOptimize(c);
    i = (i + 1) & (kPoses - 1);
  }
  st.counters["faces"] = As[0].numFaces();
}

BENCHMARK(BM_SphereSphere)->Name("BM_Sphere/sphere_sphere")->Arg(10)->Arg(1);
BENCHMARK(BM_BulletSphereSphere)->Name("BM_BulletSphereSphere")->Arg(10)->Arg(1);
BENCHMARK(BM_SphereBox)->Name("BM_Sphere/sphere_box")->Arg(10)->Arg(1);
BENCHMARK(BM_BoxBoxRef)->Name("BM_Overlap3D/box_box_ref")->Arg(10)->Arg(1);
BENCHMARK(BM_CylindersCrossed)->Name("BM_Tessellated/cylinder_crossed")->Arg(24)->Arg(48)->Arg(96);
BENCHMARK(BM_CylindersCrossedPatch)->Name("BM_Tessellated/cylinder_crossed_patch");
BENCHMARK(BM_RefineCylinderPatch)
    ->Name("BM_Tessellated/refine_cylinder_patch")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
