// The kernels make no heap allocation per call: a counting global operator new proves it.
#include <bullet_ext/contact.h>
#include <bullet_ext/tessellation.h>
#include <gtest/gtest.h>

#include "../bullet_ext/src/overlap3d_paths.h"

#include "testing/counting_new.h"
#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

TEST(Allocation, KernelsAndContactModelDoNotAllocate) {
  std::mt19937 rng(9);
  // Boxes, small hulls and (below) large hulls: each of the kernel's paths.
  const ConvexPolyhedron A = testing::randomHull(rng, 60), B = makeBox(Vec3(0.3, 0.4, 1.0 / 3));
  const ConvexPolyhedron C = testing::randomHull(rng, 12);
  const ConvexPolygon P = testing::randomPolygon(rng, 40), Q = makeRectangle(Vec2(0.3, 0.2));
  // Large bodies take the per-thread scratch of the culled pass.
  const ConvexPolyhedron L1 = testing::randomHull(rng, 400), L2 = testing::randomHull(rng, 300);
  std::vector<Pose3> posesL;
  for (int i = 0; i < 10; ++i) posesL.push_back(testing::overlappingPose(rng, L1, L2, 1e-3, 0.3));
  // Crossed tessellated cylinders take the crossed-prism path (checked below).
  const ConvexPolyhedron cyl = tessellateWithSegments(cylinderShape(0.3, 0.6), 48).polyhedron;
  std::vector<Pose3> posesC;
  for (int i = 0; i < 10; ++i) {
    const Mat3 R = Eigen::AngleAxisd(0.3 + 0.1 * i, Vec3::UnitY()).toRotationMatrix();
    posesC.emplace_back(R, Vec3(0.01 * i, 0.6 - 0.002 * (i + 1), 0.02));
  }
  // Two small hulls take one side from closure (checked below).
  const ConvexPolyhedron D = testing::randomHull(rng, 16, Vec3(0.7, 0.5, 1.0 / 3));
  std::vector<Pose3> posesS;
  for (int i = 0; i < 10; ++i) posesS.push_back(testing::overlappingPose(rng, C, D, 1e-3, 0.1));
  std::vector<Pose3> poses3;
  std::vector<Pose2> poses2;
  for (int i = 0; i < 50; ++i) {
    poses3.push_back(testing::overlappingPose(rng, A, i % 2 ? B : C, 1e-3, 0.3));
    poses2.push_back(testing::overlappingPose2(rng, P, Q, 1e-3, 0.3));
  }
  const ContactDef defs[2] = {defaultContactDef(), [] {
                                ContactDef d;
                                d.potential = linearPotential(1.0);
                                d.computeEnergy = d.computeContactPoint = false;
                                return d;
                              }()};
  double sink = 0;
  const long before = testing::g_allocations.load();
  for (const ContactDef& def : defs) {
    for (int i = 0; i < 50; ++i) {
      const Contact3 c = computeContact3(A, Pose3(), i % 2 ? B : C, poses3[i], def);
      const Contact2 d = computeContact2(P, Pose2(), Q, poses2[i], def);
      sink += c.force_on_A.norm() + d.force_on_A.norm();
      sink += provablySeparated3(A, B, poses3[i]) ? 1 : 0;
    }
    for (const Pose3& X : posesL) sink += computeContact3(L1, Pose3(), L2, X, def).force_on_A.norm();
    for (const Pose3& X : posesC)
      sink += computeContact3(cyl, Pose3(), cyl, X, def).force_on_A.norm();
    for (const Pose3& X : posesS) sink += computeContact3(C, Pose3(), D, X, def).force_on_A.norm();
  }
  const long after = testing::g_allocations.load();
  EXPECT_EQ(internal::crossedPrismCount(), 20);
  EXPECT_GT(internal::smallOneSidedCount(), 0);
  EXPECT_GT(sink, 0.0);
  EXPECT_EQ(after - before, 0) << "heap allocations in the kernels";
  // The counter works: building a shape does allocate.
  const long b2 = testing::g_allocations.load();
  (void)makeBox(Vec3(1, 1, 1));
  EXPECT_GT(testing::g_allocations.load(), b2);
}

}  // namespace
}  // namespace bullet_ext
