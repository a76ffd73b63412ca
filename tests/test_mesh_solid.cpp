// Mesh solids: the signed-column overlap against the convex kernel on shapes whose solid is
// convex or a union of boxes, finite-difference gradients, one smooth force across mesh edges
// (no doubling), validation errors, the OBJ reader, Bullet's concave shapes and HACD.
#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <BulletCollision/CollisionShapes/btTriangleIndexVertexArray.h>
#include <BulletCollision/CollisionShapes/btTriangleMesh.h>
#include <bullet_ext/bullet_mesh.h>
#include <bullet_ext/contact.h>
#include <bullet_ext/mesh_solid.h>
#include <bullet_ext/obj_file.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

// The counting allocator pairs malloc with its own deletes; GCC cannot see that through inlining.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#include "testing/counting_new.h"
#pragma GCC diagnostic pop
#include "testing/scratch_files.h"
#include "testing/test_shapes.h"

namespace bullet_ext {
namespace {

using testing::randomHull;
using testing::randomHullPoints;
using testing::randomRotation;
using testing::rotationAbout;

const std::filesystem::path kMeshDir =
    std::filesystem::path(__FILE__).parent_path().parent_path() / "demos" / "scenes" / "meshes";

// ---------------------------------------------------------------------------------------
// Meshes built as triangles

// The 12 outward triangles of the box [lo, hi], vertices moved by X.
TriangleMesh boxMesh(const Vec3& lo, const Vec3& hi, const Pose3& X = Pose3()) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.push_back(
        X * Vec3((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z()));
  }
  // Faces -x, +x, -y, +y, -z, +z as quads counter-clockwise from outside, split in two.
  const int q[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  for (const auto& f : q) {
    m.triangles.push_back({f[0], f[1], f[2]});
    m.triangles.push_back({f[0], f[2], f[3]});
  }
  return m;
}

// A prism over a simple polygon (counter-clockwise in xy) between z0 and z1, the polygon
// fanned from vertex `fan` (the polygon must be star-shaped about it).
TriangleMesh extrudedMesh(const std::vector<Vec2>& poly, double z0, double z1, int fan) {
  TriangleMesh m;
  const int n = static_cast<int>(poly.size());
  for (const Vec2& p : poly) m.vertices.emplace_back(p.x(), p.y(), z0);
  for (const Vec2& p : poly) m.vertices.emplace_back(p.x(), p.y(), z1);
  for (int k = 1; k + 1 < n; ++k) {
    const int a = fan, b = (fan + k) % n, c = (fan + k + 1) % n;
    m.triangles.push_back({n + a, n + b, n + c});  // top, facing +z
    m.triangles.push_back({a, c, b});              // bottom, facing -z
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.triangles.push_back({i, j, n + j});
    m.triangles.push_back({i, n + j, n + i});
  }
  return m;
}

// An L in xy: the union of boxes [0,2]x[0,1] and [0,1]x[1,3] (z in [z0, z1]); the polygon is
// star-shaped about its reflex corner (1, 1), vertex 3.
const std::vector<Vec2> kL = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 3}, {0, 3}};
TriangleMesh lMesh(double z0, double z1, const Pose3& X = Pose3()) {
  TriangleMesh m = extrudedMesh(kL, z0, z1, 3);
  for (Vec3& v : m.vertices) v = X * v;
  return m;
}

// A height field over the grid [x0, x1] x [y0, y1] with nx x ny squares, each split along
// alternating diagonals, heights z(x, y).
template <class Height>
TriangleMesh gridMesh(double x0, double x1, double y0, double y1, int nx, int ny, Height z) {
  TriangleMesh m;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double x = x0 + (x1 - x0) * i / nx, y = y0 + (y1 - y0) * j / ny;
      m.vertices.emplace_back(x, y, z(x, y));
    }
  }
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if ((i + j) % 2 == 0) {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({a, c, d});
      } else {
        m.triangles.push_back({a, b, d});
        m.triangles.push_back({b, c, d});
      }
    }
  }
  return m;
}

// A box polyhedron spanning [lo, hi] (not centred: vertices moved).
ConvexPolyhedron boxPolyhedron(const Vec3& lo, const Vec3& hi, const Pose3& X = Pose3()) {
  std::vector<Vec3> pts;
  for (int i = 0; i < 8; ++i) {
    pts.push_back(
        X * Vec3((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z()));
  }
  return makeConvexHull(pts, "box");
}

void expectOverlapsEqual(const Overlap3& a, const Overlap3& b, double scale,
                         const std::string& what) {
  // scale: a length of the bodies; tolerances relative to its powers.
  const double l2 = scale * scale, l3 = l2 * scale, tol = 1e-10;
  ASSERT_EQ(a.overlapping, b.overlapping) << what;
  EXPECT_NEAR(a.volume, b.volume, tol * l3) << what;
  if (a.volume > 1e-6 * l3) {
    EXPECT_LE((a.p_AC_A - b.p_AC_A).norm(), tol * l3 / a.volume * scale) << what;
  }
  EXPECT_LE((a.S_A - b.S_A).norm(), tol * l2)
      << what << " S_A " << a.S_A.transpose() << " vs " << b.S_A.transpose();
  EXPECT_LE((a.S_B - b.S_B).norm(), tol * l2)
      << what << " S_B " << a.S_B.transpose() << " vs " << b.S_B.transpose();
  EXPECT_LE((a.M_A - b.M_A).norm(), tol * l3) << what;
  EXPECT_LE((a.M_B - b.M_B).norm(), tol * l3) << what;
}

// The sum of overlaps with disjoint convex pieces (moments and area vectors add; the centroid
// is the volume-weighted mean).
Overlap3 sumOfPieces(const ConvexPolyhedron& A, const std::vector<ConvexPolyhedron>& pieces,
                     const Pose3& X_AM) {
  Overlap3 s;
  Vec3 first = Vec3::Zero();
  for (const ConvexPolyhedron& P : pieces) {
    const Overlap3 o = computeOverlap3(A, P, X_AM);
    if (!o.overlapping) continue;
    s.overlapping = true;
    s.volume += o.volume;
    first += o.volume * o.p_AC_A;
    s.S_A += o.S_A;
    s.S_B += o.S_B;
    s.M_A += o.M_A;
    s.M_B += o.M_B;
  }
  if (s.volume > 0) s.p_AC_A = first / s.volume;
  return s;
}

// A pose of A in M placing A's centroid at p with a random rotation.
Pose3 poseAt(std::mt19937& rng, const ConvexPolyhedron& A, const Vec3& p) {
  const Mat3 R = randomRotation(rng);
  return {R, p - R * A.centroid};
}

// ---------------------------------------------------------------------------------------
// Closed meshes against the convex kernel

// A closed box mesh is the box: every output equals computeOverlap3's for the same box, at
// random poses of both, in both orders (the mesh's S_B is the box's surface inside A, which the
// swapped kernel call returns as its S_A).
TEST(MeshSolidClosed, BoxMeshEqualsConvexKernel) {
  std::mt19937 rng(11);
  const Vec3 lo(-0.4, -1.0 / 3, -0.25), hi(0.5, 0.3, 1.0 / 3);
  int overlapping = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const Pose3 X_WM = testing::randomPose(rng, 2.0);
    const MeshSolid M = makeMeshSolid(boxMesh(lo, hi), defaultMeshSolidDef(), "box mesh");
    ASSERT_EQ(M.kind, MeshSolidKind::Closed);
    const ConvexPolyhedron B = boxPolyhedron(lo, hi);
    const ConvexPolyhedron A = (trial % 3 == 0)
                                   ? makeBox(Vec3(0.3, 0.2, 1.0 / 7))
                                   : randomHull(rng, 8 + trial % 17, Vec3(0.4, 0.3, 0.25));
    std::uniform_real_distribution<double> u(-0.7, 0.7);
    const Pose3 X_MA = poseAt(rng, A, Vec3(u(rng), u(rng), u(rng)));
    const Pose3 X_WA = X_WM * X_MA;
    const Overlap3 mesh = computeOverlapMesh3(A, M, X_MA);
    const Overlap3 conv = computeOverlap3(A, B, relativePose(X_WA, X_WM));
    expectOverlapsEqual(mesh, conv, 1.0, "trial " + std::to_string(trial));
    // The other order: the box's surface inside A, from the box's side, expressed in A.
    const Overlap3 swapped = computeOverlap3(B, A, X_MA);
    if (swapped.overlapping && !swapped.contained && !mesh.contained) {
      EXPECT_LE((X_MA.R.transpose() * swapped.S_A - mesh.S_B).norm(), 1e-10) << trial;
      EXPECT_NEAR(swapped.volume, mesh.volume, 1e-10) << trial;
    }
    overlapping += mesh.overlapping ? 1 : 0;
  }
  EXPECT_GT(overlapping, 60);
}

// Edge case 2 on a mesh: A's face flush with a box mesh's face (from inside, same normal),
// and A resting on its top (touching, opposite normal), agree with the convex kernel.
TEST(MeshSolidClosed, FlushFacesAgreeWithConvexKernel) {
  const Vec3 lo(-0.5, -0.4, -1.0 / 3), hi(0.5, 0.4, 0.2);
  const MeshSolid M = makeMeshSolid(boxMesh(lo, hi));
  const ConvexPolyhedron B = boxPolyhedron(lo, hi);
  const ConvexPolyhedron A = makeBox(Vec3(0.1, 0.15, 1.0 / 9));
  for (double top : {hi.z(), hi.z() - 0.05, hi.z() + 1.0 / 9, hi.z() + 0.02}) {
    const Pose3 X_MA(rotationAbout(Vec3::UnitZ(), 0.3), Vec3(0.1, -0.05, top - 1.0 / 9));
    expectOverlapsEqual(computeOverlapMesh3(A, M, X_MA), computeOverlap3(A, B, X_MA.inverse()), 1.0,
                        "top " + std::to_string(top));
  }
  // Flush with the +x side, straddling the two triangles of that side.
  const Pose3 X_MA(Mat3::Identity(), Vec3(hi.x() - 0.1, 0.0, 0.0));
  expectOverlapsEqual(computeOverlapMesh3(A, M, X_MA), computeOverlap3(A, B, X_MA.inverse()), 1.0,
                      "side");
}

// A non-convex closed mesh (an L extruded, posed) against a small body near its reflex
// edge: the overlap equals the sum over the hand decomposition into two disjoint boxes.
TEST(MeshSolidClosed, LShapeEqualsSumOfDisjointBoxes) {
  std::mt19937 rng(5);
  const Pose3 X_WM(rotationAbout(Vec3(1, 2, 3), 0.7), Vec3(0.3, -0.2, 1.1));
  const MeshSolid M = makeMeshSolid(lMesh(-0.25, 0.4));
  EXPECT_NEAR(M.volume, 4.0 * 0.65, 1e-12);
  const std::vector<ConvexPolyhedron> pieces = {boxPolyhedron(Vec3(0, 0, -0.25), Vec3(2, 1, 0.4)),
                                                boxPolyhedron(Vec3(0, 1, -0.25), Vec3(1, 3, 0.4))};
  int overlapping = 0;
  std::uniform_real_distribution<double> u(-0.35, 0.35);
  for (int trial = 0; trial < 80; ++trial) {
    const ConvexPolyhedron A =
        (trial % 2) ? makeBox(Vec3(0.3, 0.2, 1.0 / 7)) : randomHull(rng, 12, Vec3(0.3, 0.25, 0.2));
    // Around the reflex edge x = 1, y = 1 and its ends.
    const Vec3 c(1.0 + u(rng), 1.0 + u(rng), (trial % 4 == 0) ? 0.4 + 0.5 * u(rng) : u(rng));
    const Pose3 X_MA = poseAt(rng, A, c);
    const Overlap3 mesh = computeOverlapMesh3(A, M, X_MA);
    const Overlap3 ref = sumOfPieces(A, pieces, X_MA.inverse());
    ASSERT_EQ(mesh.overlapping, ref.overlapping) << trial;
    if (!mesh.overlapping) continue;
    ++overlapping;
    if (mesh.contained) {
      EXPECT_NEAR(mesh.volume, A.volume, 1e-10) << trial;
      continue;
    }
    expectOverlapsEqual(mesh, ref, 1.0, "trial " + std::to_string(trial));
    // Invariance under a rigid motion of both: the mesh moved by X_WM, A by the same motion.
    const MeshSolid Mw = makeMeshSolid(lMesh(-0.25, 0.4, X_WM));
    const Overlap3 moved = computeOverlapMesh3(A, Mw, X_WM * X_MA);
    expectOverlapsEqual(moved, mesh, 1.0, "moved " + std::to_string(trial));
  }
  EXPECT_GT(overlapping, 50);
}

// A closed mesh of genus one (torus.obj: 16 x 8 planar quads, so every ring segment between
// two cross-sections is convex): the overlap with bodies through the tube and across the hole
// equals the sum over the 16 segments, which have disjoint interiors.
TEST(MeshSolidClosed, TorusEqualsSumOfSegments) {
  const TriangleMesh torus = readObjFile((kMeshDir / "torus.obj").string());
  const MeshSolid M = makeMeshSolid(torus, defaultMeshSolidDef(), "torus");
  EXPECT_FALSE(M.flipped);
  EXPECT_NEAR(M.volume, enclosedVolume(torus), 1e-12);
  const int nu = 16, nv = 8;
  std::vector<ConvexPolyhedron> segments;
  double segmentsVolume = 0;
  for (int i = 0; i < nu; ++i) {
    std::vector<Vec3> pts;
    for (int k : {i, (i + 1) % nu})
      for (int j = 0; j < nv; ++j) pts.push_back(torus.vertices[k * nv + j]);
    segments.push_back(makeConvexHull(pts, "segment"));
    segmentsVolume += segments.back().volume;
  }
  EXPECT_NEAR(segmentsVolume, M.volume, 1e-12);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int overlapping = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const ConvexPolyhedron A =
        (trial % 2) ? makeBox(Vec3(0.5, 0.15, 0.1)) : randomHull(rng, 14, Vec3(0.45, 0.3, 0.2));
    // Around the tube (radius 1) and through the hole.
    const double a = 3.2 * u(rng),
                 rad = (trial % 3 == 0) ? 0.4 * std::abs(u(rng)) : 1.0 + 0.3 * u(rng);
    const Pose3 X_MA = poseAt(rng, A, Vec3(rad * std::cos(a), rad * std::sin(a), 0.25 * u(rng)));
    const Overlap3 mesh = computeOverlapMesh3(A, M, X_MA);
    const Overlap3 ref = sumOfPieces(A, segments, X_MA.inverse());
    ASSERT_EQ(mesh.overlapping, ref.overlapping) << trial;
    if (!mesh.overlapping) continue;
    ++overlapping;
    expectOverlapsEqual(mesh, ref, 1.0, "trial " + std::to_string(trial));
  }
  EXPECT_GT(overlapping, 25);
}

// dV/dx_A = S_A and dV/dθ_A = M_A for A against the L mesh (central differences), at poses
// where A meets several faces and the reflex edge.
TEST(MeshSolidClosed, FiniteDifferenceGradients) {
  std::mt19937 rng(99);
  const MeshSolid M = makeMeshSolid(lMesh(-0.25, 0.4));
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 10 + trial % 11, Vec3(0.35, 0.3, 0.2));
    const Pose3 X_MA = poseAt(rng, A, Vec3(1.0 + u(rng), 1.0 + u(rng), 0.4 + u(rng)));
    const Overlap3 o = computeOverlapMesh3(A, M, X_MA);
    if (!o.overlapping || o.contained) continue;
    auto volumeAfter = [&](const Vec3& dx, const Vec3& dth) {
      Mat3 Rd = Mat3::Identity();
      if (dth.norm() > 0) Rd = rotationAbout(dth, dth.norm());
      return computeOverlapMesh3(A, M, X_MA * Pose3(Rd, dx)).volume;
    };
    const double h = 1e-6;
    Vec3 gx, gt;
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = Vec3::Unit(k) * h;
      gx[k] = (volumeAfter(e, Vec3::Zero()) - volumeAfter(-e, Vec3::Zero())) / (2 * h);
      gt[k] = (volumeAfter(Vec3::Zero(), e) - volumeAfter(Vec3::Zero(), -e)) / (2 * h);
    }
    const double scale = o.S_A.norm() + 1e-3 * o.area_A;
    EXPECT_LE((gx - o.S_A).norm(), 1e-5 * scale)
        << trial << " gx " << gx.transpose() << " S_A " << o.S_A.transpose();
    EXPECT_LE((gt - o.M_A).norm(), 1e-5 * (o.M_A.norm() + scale)) << trial;
    // Closure and the contact's action-reaction on one line.
    EXPECT_LE((o.S_A + o.S_B).norm(), 1e-10);
    EXPECT_LE((o.M_A + o.M_B).norm(), 1e-10);
    ++checked;
  }
  EXPECT_GT(checked, 20);
}

// ---------------------------------------------------------------------------------------
// Height fields: one smooth force across edges

// A tilted box sunk into a flat height field of 40 triangles slides across edges (both
// diagonal directions and grid lines) and a vertex: at every step the overlap equals the flat
// slab's (a convex box) exactly, so the force never doubles and never jumps.
TEST(MeshSolidHeightField, FlatFieldSlideEqualsOnePlane) {
  const TriangleMesh grid = gridMesh(-2, 2, -1.5, 1.5, 5, 4, [](double, double) { return 0.1; });
  MeshSolidDef def = defaultMeshSolidDef();
  def.heightFieldDepth = 0.6;
  const MeshSolid M = makeMeshSolid(grid, def, "flat field");
  ASSERT_EQ(M.kind, MeshSolidKind::HeightField);
  EXPECT_NEAR(M.volume, 4 * 3 * 0.6, 1e-12);
  const ConvexPolyhedron slab = boxPolyhedron(Vec3(-2, -1.5, 0.1 - 0.6), Vec3(2, 1.5, 0.1));
  const ConvexPolyhedron A = makeBox(Vec3(0.2, 1.0 / 7, 0.1));
  const Mat3 R = rotationAbout(Vec3(1, 0.4, 0.2), 0.35);
  ContactDef cdef = defaultContactDef();
  cdef.potential = powerPotential(1e6, 2.0);
  Vec3 lastF = Vec3::Zero();
  double maxJump = 0, maxF = 0;
  const int steps = 400;
  for (int k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    // Across the field, passing the vertex (-0.4, 0) at t = 0.5.
    const Vec3 p(-1.2 + 1.6 * t, -0.6 + 1.2 * t, 0.1 + 0.02);
    const Pose3 X_MA(R, p);
    const Overlap3 o = computeOverlapMesh3(A, M, X_MA);
    const Overlap3 ref = computeOverlap3(A, slab, X_MA.inverse());
    expectOverlapsEqual(o, ref, 1.0, "step " + std::to_string(k));
    const Contact3 c = contactFromOverlap(o, X_MA, Vec3::Zero(), cdef);
    if (k > 0) maxJump = std::max(maxJump, (c.force_on_A - lastF).norm());
    maxF = std::max(maxF, c.force_on_A.norm());
    lastF = c.force_on_A;
  }
  EXPECT_GT(maxF, 0);
  EXPECT_LE(maxJump, 1e-9 * maxF);  // translation along a plane leaves the force unchanged
}

// A sphere-like hull rolls over the convex ridge of a tent-roof height field: the region
// below the roof is convex, so the overlap equals the convex kernel's with that region at
// every step (one force, never double), and the force turns smoothly over the ridge.
TEST(MeshSolidHeightField, SphereOverRidgeIsSmoothAndSingle) {
  auto roof = [](double x, double) { return 0.5 - 0.3 * std::abs(x); };
  const TriangleMesh tent = gridMesh(-2, 2, -1, 1, 4, 3, roof);  // the ridge x = 0 is a grid line
  MeshSolidDef def = defaultMeshSolidDef();
  def.heightFieldDepth = 0.5;
  const MeshSolid M = makeMeshSolid(tent, def, "tent");
  const double base = -0.1 - 0.5;
  EXPECT_NEAR(M.base, base, 1e-12);
  std::vector<Vec3> hullPts = {{-2, -1, base}, {2, -1, base}, {-2, 1, base}, {2, 1, base},
                               {-2, -1, -0.1}, {2, -1, -0.1}, {-2, 1, -0.1}, {2, 1, -0.1},
                               {0, -1, 0.5},   {0, 1, 0.5}};
  const ConvexPolyhedron region = makeConvexHull(hullPts, "roof region");
  EXPECT_NEAR(M.volume, region.volume, 1e-12);
  std::mt19937 rng(3);
  const double r = 1.0 / 3;
  const ConvexPolyhedron A = makeConvexHull(randomHullPoints(rng, 160, Vec3::Constant(r)), "ball");
  ContactDef cdef = defaultContactDef();
  cdef.potential = powerPotential(1e6, 2.0);
  // The largest relative force change and normal turn of one step, over n steps.
  auto roll = [&](int steps, double& maxJump, double& maxTurn) {
    Vec3 lastF = Vec3::Zero(), lastN = Vec3::Zero();
    maxJump = maxTurn = 0;
    for (int k = 0; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      // Centre at a fixed depth below the roof's offset surface, rolling about y.
      const double x = -0.8 + 1.6 * t;
      const Pose3 X_MA(rotationAbout(Vec3::UnitY(), x / r), Vec3(x, 0.13, roof(x, 0) + r - 0.04));
      const Overlap3 o = computeOverlapMesh3(A, M, X_MA);
      const Overlap3 ref = computeOverlap3(A, region, X_MA.inverse());
      expectOverlapsEqual(o, ref, 1.0, "step " + std::to_string(k));
      const Contact3 c = contactFromOverlap(o, X_MA, Vec3::Zero(), cdef);
      ASSERT_TRUE(c.active);
      if (k > 0) {
        maxJump = std::max(maxJump, (c.force_on_A - lastF).norm() / c.force_on_A.norm());
        maxTurn = std::max(maxTurn, (c.normal - lastN).norm());
      }
      lastF = c.force_on_A;
      lastN = c.normal;
    }
  };
  // Continuous: halving the step halves the largest change (a jump would stay). Measured:
  // 0.203 and 0.099 of the force over 300 and 600 steps, at the ridge, where the normal turns
  // through 2 atan(0.3) ≈ 0.58 rad within the patch's width.
  double jump1, turn1, jump2, turn2;
  roll(300, jump1, turn1);
  roll(600, jump2, turn2);
  EXPECT_LE(jump1, 0.3);
  EXPECT_LE(jump2, 0.6 * jump1);
  EXPECT_LE(turn2, 0.6 * turn1);
  EXPECT_LE(turn1, 0.1);
}

// Only the columns near A are visited on a large field, and far bodies leave early.
TEST(MeshSolidHeightField, TreeVisitsOnlyNearbyColumns) {
  const TriangleMesh field = gridMesh(-10, 10, -10, 10, 40, 40, [](double x, double y) {
    return 0.2 * std::sin(0.7 * x) * std::cos(0.4 * y);
  });
  const MeshSolid M = makeMeshSolid(field);
  EXPECT_EQ(M.columns.size(), 3200u);
  EXPECT_EQ(M.skippedVertical, 0);
  const ConvexPolyhedron A = makeBox(Vec3(0.3, 0.2, 0.25));
  MeshQueryStats stats;
  const Pose3 X_MA(rotationAbout(Vec3(1, 1, 0), 0.2), Vec3(1.3, -2.1, 0.1));
  const Overlap3 o = computeOverlapMesh3(A, M, X_MA, {}, &stats);
  EXPECT_TRUE(o.overlapping);
  EXPECT_GT(stats.columnsOverlapping, 0);
  EXPECT_LE(stats.columnsTested, 24);  // the 0.5 m cells under a ~0.8 m shadow, two triangles each
  EXPECT_FALSE(provablySeparatedMesh3(A, M, X_MA));
  EXPECT_TRUE(provablySeparatedMesh3(A, M, Pose3(Mat3::Identity(), Vec3(1.3, -2.1, 3.0))));
  EXPECT_TRUE(provablySeparatedMesh3(A, M, Pose3(Mat3::Identity(), Vec3(12.0, 0.0, 0.0))));
  EXPECT_FALSE(
      computeOverlapMesh3(A, M, Pose3(Mat3::Identity(), Vec3(1.3, -2.1, 3.0))).overlapping);
}

// The query makes no heap allocation (counting operator new), with and without the volume.
TEST(MeshSolidHeightField, QueryDoesNotAllocate) {
  const TriangleMesh field =
      gridMesh(-3, 3, -3, 3, 12, 12, [](double x, double y) { return 0.1 * x * y; });
  const MeshSolid M = makeMeshSolid(field);
  const MeshSolid L = makeMeshSolid(lMesh(-0.25, 0.4));
  std::mt19937 rng(8);
  const ConvexPolyhedron A = randomHull(rng, 20, Vec3(0.4, 0.3, 0.25));
  std::vector<Pose3> poses;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 40; ++i)
    poses.push_back(poseAt(rng, A, Vec3(1 + u(rng), 1 + u(rng), 0.2 * u(rng))));
  OverlapQuery3 noVolume;
  noVolume.volume = false;
  double sink = 0;
  const long before = testing::g_allocations.load();
  for (const Pose3& X : poses) {
    sink += computeOverlapMesh3(A, M, X).volume + computeOverlapMesh3(A, L, X).volume;
    sink += computeOverlapMesh3(A, M, X, noVolume).S_B.norm();
    sink += provablySeparatedMesh3(A, L, X) ? 1 : 0;
  }
  EXPECT_EQ(testing::g_allocations.load() - before, 0) << "heap allocations in the mesh query";
  EXPECT_GT(sink, 0);
}

// Without the volume (edge case 5): S_B and M_B as with it, S_A = -S_B.
TEST(MeshSolidHeightField, AreaVectorsWithoutVolume) {
  const MeshSolid M = makeMeshSolid(lMesh(-0.25, 0.4));
  std::mt19937 rng(21);
  OverlapQuery3 noVolume;
  noVolume.volume = false;
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int trial = 0; trial < 30; ++trial) {
    const ConvexPolyhedron A = randomHull(rng, 12, Vec3(0.3, 0.25, 0.2));
    const Pose3 X_MA = poseAt(rng, A, Vec3(1 + u(rng), 1 + u(rng), 0.4 + u(rng)));
    const Overlap3 full = computeOverlapMesh3(A, M, X_MA);
    const Overlap3 fast = computeOverlapMesh3(A, M, X_MA, noVolume);
    if (full.contained) continue;
    ASSERT_EQ(full.overlapping, fast.overlapping)
        << trial << " V " << full.volume << " aA " << full.area_A << " aB " << full.area_B << " "
        << fast.area_B << " SB " << full.S_B.transpose();
    EXPECT_LE((full.S_B - fast.S_B).norm(), 1e-10) << trial;
    EXPECT_LE((full.M_B - fast.M_B).norm(), 1e-10) << trial;
    EXPECT_LE((fast.S_A + fast.S_B).norm(), 1e-10) << trial;
    EXPECT_NEAR(full.area_B, fast.area_B, 1e-12) << trial;
  }
}

// ---------------------------------------------------------------------------------------
// Columns and validation

// The columns are built without the hull builders' relative volume check (tall thin columns
// are valid); every derived field must still match what makePolyhedronFromFaces computes.
TEST(MeshSolidColumns, MatchPolyhedronBuilder) {
  const MeshSolid M =
      makeMeshSolid(lMesh(-0.25, 0.4, Pose3(rotationAbout(Vec3(1, 0.2, 0.1), 0.3), Vec3::Zero())));
  for (const MeshColumn& c : M.columns) {
    if (c.sign == 0.0) continue;  // vertical: no prism
    const ConvexPolyhedron& P = c.prism;
    std::vector<std::vector<int>> faces;
    for (int f = 0; f < P.numFaces(); ++f) faces.emplace_back(P.face(f), P.face(f) + P.faceSize(f));
    const ConvexPolyhedron Q = makePolyhedronFromFaces(P.vertices, faces, "column");
    EXPECT_NEAR(P.volume, Q.volume, 1e-12);
    EXPECT_LE((P.centroid - Q.centroid).norm(), 1e-12);
    EXPECT_LE((P.boundingCenter - Q.boundingCenter).norm(), 1e-15);
    EXPECT_LE((P.boxHalfExtents - Q.boxHalfExtents).norm(), 1e-15);
    EXPECT_NEAR(P.boundingRadius, Q.boundingRadius, 1e-15);
    EXPECT_NEAR(P.size, Q.size, 1e-12);
    ASSERT_EQ(P.faceCenter.size(), Q.faceCenter.size());
    for (int f = 0; f < P.numFaces(); ++f) {
      EXPECT_LE((P.planes[f].n - Q.planes[f].n).norm(), 1e-12);
      EXPECT_NEAR(P.planes[f].d, Q.planes[f].d, 1e-12);
      EXPECT_LE((P.faceCenter[f] - Q.faceCenter[f]).norm(), 1e-15);
      EXPECT_NEAR(P.faceRadius[f], Q.faceRadius[f], 1e-15);
    }
    EXPECT_EQ(P.maxFaceSize, Q.maxFaceSize);
  }
}

// Edge case 4: a box whose +x side leans by 1e-10 (below verticalTolerance) has that side's
// columns skipped; the error stays within the stated bound, footprint area × A's height.
TEST(MeshSolidColumns, NearlyVerticalTrianglesWithinBound) {
  const double lean = 1e-10;
  TriangleMesh box = boxMesh(Vec3(-0.5, -0.4, -1.0 / 3), Vec3(0.5, 0.4, 0.3));
  for (Vec3& v : box.vertices)
    if (v.x() > 0 && v.z() > 0) v.x() += lean;
  const MeshSolid M = makeMeshSolid(box);
  EXPECT_EQ(M.skippedVertical, 8);  // the four sides, two triangles each
  std::vector<Vec3> pts = box.vertices;
  const ConvexPolyhedron exact = makeConvexHull(pts, "leaning box");
  const ConvexPolyhedron A = makeBox(Vec3(0.2, 0.15, 0.25));
  const double footprint = lean * 0.8;  // the +x side's footprint: lean × its length in y
  const double bound = footprint * 2 * 0.25 * 1.8;  // × A's extent along z (≤ √3 × 0.5, rounded up)
  std::mt19937 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose3 X_MA = poseAt(rng, A, Vec3(0.5 + 0.1 * (trial % 5 - 2), 0.1, 0.05 * (trial % 3)));
    const Overlap3 o = computeOverlapMesh3(A, M, X_MA);
    const Overlap3 ref = computeOverlap3(A, exact, X_MA.inverse());
    EXPECT_LE(std::abs(o.volume - ref.volume), bound + 1e-13) << trial;
  }
}

void expectInvalid(const TriangleMesh& m, const std::vector<std::string>& words,
                   const MeshSolidDef& def = defaultMeshSolidDef()) {
  try {
    makeMeshSolid(m, def, "test mesh");
    ADD_FAILURE() << "no error; expected " << words[0];
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("test mesh"), std::string::npos) << msg;
    for (const std::string& w : words)
      EXPECT_NE(msg.find(w), std::string::npos) << "'" << w << "' not in: " << msg;
  }
}

TEST(MeshSolidValidation, BadMeshesNameTheProblem) {
  const TriangleMesh box = boxMesh(Vec3(0, 0, 0), Vec3(1, 0.5, 1.0 / 3));
  // Open: the +z face's second triangle {4, 6, 7} removed; the boundary edges are 4-6, 6-7, 7-4.
  TriangleMesh open = box;
  open.triangles.erase(open.triangles.begin() + 11);
  expectInvalid(open, {"open", "boundary edge", "not a height field"});
  {
    std::string msg;
    try {
      makeMeshSolid(open);
    } catch (const InvalidInput& e) {
      msg = e.what();
    }
    const bool namesEdge = msg.find("4-6") != std::string::npos ||
                           msg.find("6-7") != std::string::npos ||
                           msg.find("7-4") != std::string::npos;
    EXPECT_TRUE(namesEdge) << msg;
  }
  // Non-manifold: a fin on edge 0-4.
  TriangleMesh fin = box;
  fin.vertices.emplace_back(-1, -1, 0.1);
  fin.triangles.push_back({0, 4, 8});
  expectInvalid(fin, {"non-manifold", "used by 3 triangles"});
  // Inconsistent orientation: one triangle reversed.
  TriangleMesh flippedOne = box;
  std::swap(flippedOne.triangles[3][1], flippedOne.triangles[3][2]);
  expectInvalid(flippedOne, {"non-manifold", "same direction", "inconsistent orientation"});
  // Zero area: collinear vertices.
  TriangleMesh flat = box;
  flat.vertices.emplace_back(2, 0, 0);
  flat.vertices.emplace_back(3, 0, 0);
  flat.triangles.push_back({0, 8, 9});
  expectInvalid(flat, {"zero-area triangle 12"});
  // Non-finite coordinates.
  TriangleMesh nan = box;
  nan.vertices[5].y() = std::nan("");
  expectInvalid(nan, {"vertex 5", "non-finite"});
  // Too few triangles, and an index out of range.
  TriangleMesh two;
  two.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  two.triangles = {{0, 1, 2}, {0, 2, 1}};
  expectInvalid(two, {"too few triangles"});
  TriangleMesh bad = box;
  bad.triangles[2][1] = 8;
  expectInvalid(bad, {"triangle 2", "out of range"});
  expectInvalid(TriangleMesh{}, {"too few triangles"});
  // Inside out: flipped by default (positive volume, flagged), rejected on request.
  TriangleMesh inside = box;
  for (auto& t : inside.triangles) std::swap(t[0], t[1]);
  const MeshSolid M = makeMeshSolid(inside);
  EXPECT_TRUE(M.flipped);
  EXPECT_NEAR(M.volume, 0.5 / 3, 1e-14);
  MeshSolidDef strict = defaultMeshSolidDef();
  strict.flipInsideOut = false;
  expectInvalid(inside, {"inside out"}, strict);
  // A folded open surface is no height field: its footprints overlap.
  TriangleMesh fold = gridMesh(0, 1, 0, 1, 1, 1, [](double, double) { return 0.0; });
  fold.vertices.emplace_back(0.2, 0.2, 0.5);
  fold.vertices.emplace_back(0.8, 0.3, 0.5);
  fold.vertices.emplace_back(0.3, 0.8, 0.5);
  fold.triangles.push_back({4, 5, 6});
  expectInvalid(fold, {"not a height field", "overlap"});
}

// ---------------------------------------------------------------------------------------
// OBJ files

TEST(ObjFile, RoundTripAndPolygonForms) {
  const TriangleMesh box = lMesh(-0.25, 1.0 / 3);
  const std::string path = testing::scratchFile("l.obj").string();
  writeObjFile(path, box);
  const TriangleMesh back = readObjFile(path);
  ASSERT_EQ(back.vertices.size(), box.vertices.size());
  ASSERT_EQ(back.triangles, box.triangles);
  for (size_t i = 0; i < box.vertices.size(); ++i) EXPECT_EQ(back.vertices[i], box.vertices[i]);
  // Quads fanned, slash forms, negative indices, other statements skipped.
  std::istringstream in(
      "# a unit square twice\n"
      "o square\nv 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0\nvn 0 0 1\nvt 0 0\n"
      "f 1/1/1 2/1/1 3//1 4\n"
      "g other\ns off\nf -4 -3 -2 -1\n");
  const TriangleMesh q = parseObj(in, "square.obj");
  ASSERT_EQ(q.vertices.size(), 4u);
  const std::vector<std::array<int, 3>> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(q.triangles, expected);
}

TEST(ObjFile, ErrorsNameFileAndLine) {
  auto expectError = [](const std::string& text, const std::string& where,
                        const std::string& words) {
    std::istringstream in(text);
    try {
      parseObj(in, "bad.obj");
      ADD_FAILURE() << "no error for: " << text;
    } catch (const InvalidInput& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("bad.obj:" + where + ":"), std::string::npos) << msg;
      EXPECT_NE(msg.find(words), std::string::npos) << msg;
    }
  };
  expectError("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 9\n", "5", "names no vertex");
  expectError("v 0 0 0\nv 1 0\n", "2", "three coordinates");
  expectError("v 0 0 0\nv nan 0 0\n", "2", "not finite");
  expectError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "4", "index 0");
  expectError("v 0 0 0\nv 1 0 0\nf 1 2\n", "3", "at least 3");
  expectError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "4", "not an index");
  expectError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", "4", "names no vertex");
  try {
    readObjFile("/nonexistent/dir/none.obj");
    ADD_FAILURE();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/none.obj"), std::string::npos);
  }
}

// The OBJ assets of demos/scenes/meshes/ build the solids they describe.
TEST(ObjFile, AssetsBuildSolids) {
  const MeshSolid L = makeMeshSolid(readObjFile((kMeshDir / "l_shape.obj").string()));
  EXPECT_EQ(L.kind, MeshSolidKind::Closed);
  EXPECT_NEAR(L.volume, 4.0 * 0.5, 1e-12);  // the L of 4 unit squares, 0.5 thick
  const MeshSolid R = makeMeshSolid(readObjFile((kMeshDir / "ridge_terrain.obj").string()));
  EXPECT_EQ(R.kind, MeshSolidKind::HeightField);
}

// ---------------------------------------------------------------------------------------
// Bullet's shapes

TEST(BulletMesh, TriangleMeshShapesWithScaling) {
  // A btTriangleMesh of the L (each triangle's vertices stored separately), scaled.
  const TriangleMesh L = lMesh(-0.25, 0.4);
  btTriangleMesh tm;
  for (const auto& t : L.triangles) {
    auto v = [&](int i) {
      return btVector3(L.vertices[t[i]].x(), L.vertices[t[i]].y(), L.vertices[t[i]].z());
    };
    tm.addTriangle(v(0), v(1), v(2));
  }
  const MeshSolid M = makeMeshSolid(tm);
  EXPECT_EQ(M.kind, MeshSolidKind::Closed);
  EXPECT_NEAR(M.volume, 4 * 0.65, 1e-12);
  btBvhTriangleMeshShape shape(&tm, true);
  shape.setLocalScaling(btVector3(2.0, 0.5, 1.5));
  const MeshSolid S = makeMeshSolid(shape);
  EXPECT_NEAR(S.volume, 4 * 0.65 * 1.5, 1e-12);
  // Against a box: the scaled mesh behaves as the scaled union of boxes.
  const std::vector<ConvexPolyhedron> pieces = {
      boxPolyhedron(Vec3(0, 0, -0.375), Vec3(4, 0.5, 0.6)),
      boxPolyhedron(Vec3(0, 0.5, -0.375), Vec3(2, 1.5, 0.6))};
  const ConvexPolyhedron A = makeBox(Vec3(0.3, 0.2, 0.25));
  const Pose3 X_MA(rotationAbout(Vec3(0.3, 1, 0.2), 0.4), Vec3(2.1, 0.55, 0.5));
  expectOverlapsEqual(computeOverlapMesh3(A, S, X_MA), sumOfPieces(A, pieces, X_MA.inverse()), 1.0,
                      "scaled");
  // The same L as a btTriangleIndexVertexArray (shared vertices, int indices).
  std::vector<double> xyz;
  std::vector<int> idx;
  for (const Vec3& v : L.vertices) xyz.insert(xyz.end(), {v.x(), v.y(), v.z()});
  for (const auto& t : L.triangles) idx.insert(idx.end(), t.begin(), t.end());
  btTriangleIndexVertexArray array(static_cast<int>(L.triangles.size()), idx.data(),
                                   3 * sizeof(int), static_cast<int>(L.vertices.size()), xyz.data(),
                                   3 * sizeof(double));
  const MeshSolid Ma = makeMeshSolid(array);
  EXPECT_EQ(Ma.vertices.size(), L.vertices.size());
  EXPECT_NEAR(Ma.volume, 4 * 0.65, 1e-12);
  // An open mesh that is no height field is rejected with the solid's error.
  btTriangleMesh openMesh;
  openMesh.addTriangle(btVector3(0, 0, 0), btVector3(1, 0, 0), btVector3(0, 1, 0));
  openMesh.addTriangle(btVector3(0, 0, 0), btVector3(0, 0, 1), btVector3(1, 0, 0));
  EXPECT_THROW(makeMeshSolid(openMesh), InvalidInput);
}

TEST(BulletMesh, HeightfieldTerrainRegionBelowSurface) {
  // 5 x 4 samples, heights 0.1 .. 0.9 along x, up axis y; Bullet centres the data's AABB on
  // the local origin, so the local heights run from -0.4 to 0.4.
  const int w = 5, l = 4;
  std::vector<double> heights(w * l);
  for (int j = 0; j < l; ++j)
    for (int i = 0; i < w; ++i) heights[j * w + i] = 0.1 + 0.2 * i;
  btHeightfieldTerrainShape hf(w, l, heights.data(), 0.1, 0.9, 1, false);
  hf.setLocalScaling(btVector3(0.5, 1.0, 0.75));
  MeshSolidDef def = defaultMeshSolidDef();
  def.heightFieldDepth = 0.3;
  const MeshSolid M = makeMeshSolid(hf, def);
  EXPECT_EQ(M.kind, MeshSolidKind::HeightField);
  EXPECT_LE((M.up - Vec3::UnitY()).norm(), 1e-15);
  EXPECT_NEAR(M.base, -0.4 - 0.3, 1e-12);
  // The region is the slanted slab below y = -0.4 + 0.4 (x / 1.0) over x in [-1, 1], z in
  // [-1.125, 1.125]: a convex polyhedron.
  const double xh = 0.5 * (w - 1) * 0.5, zh = 0.5 * (l - 1) * 0.75;
  const std::vector<Vec3> pts = {{-xh, -0.7, -zh}, {xh, -0.7, -zh}, {-xh, -0.7, zh}, {xh, -0.7, zh},
                                 {-xh, -0.4, -zh}, {xh, 0.4, -zh},  {-xh, -0.4, zh}, {xh, 0.4, zh}};
  const ConvexPolyhedron region = makeConvexHull(pts, "terrain region");
  EXPECT_NEAR(M.volume, region.volume, 1e-12);
  const ConvexPolyhedron A = makeBox(Vec3(0.2, 0.15, 0.25));
  // Inside the footprint, and across its +x and -z side walls.
  for (const Vec3& p : {Vec3(0.3, 0.2, 0.4), Vec3(0.95, 0.3, -0.2), Vec3(-0.2, -0.45, -1.1)}) {
    const Pose3 X_MA(rotationAbout(Vec3(1, 0.5, 0.3), 0.5), p);
    const Overlap3 o = computeOverlapMesh3(A, M, X_MA);
    EXPECT_TRUE(o.overlapping);
    expectOverlapsEqual(o, computeOverlap3(A, region, X_MA.inverse()), 1.0, "terrain");
  }
}

// ---------------------------------------------------------------------------------------
// Convex decomposition

// HACD pieces of the L: their volumes sum to the mesh volume and they barely overlap each
// other (the measured double cover, see docs/meshes.md).
TEST(ConvexDecomposition, LShapePiecesCoverTheMesh) {
  const TriangleMesh L =
      lMesh(-0.25, 0.4, Pose3(rotationAbout(Vec3(1, 2, 0.5), 0.4), Vec3(0.2, 0.1, 0)));
  const ConvexDecomposition d = decomposeConvex(L);
  EXPECT_NEAR(d.meshVolume, 4 * 0.65, 1e-12);
  EXPECT_GE(d.pieces.size(), 2u);
  EXPECT_NEAR(d.piecesVolume, d.meshVolume, 1e-6 * d.meshVolume);
  EXPECT_LE(d.pairwiseOverlap, 1e-6 * d.meshVolume);
  // Each piece lies inside the mesh solid: its overlap with the solid is its whole volume.
  const MeshSolid M = makeMeshSolid(L);
  for (const ConvexPolyhedron& P : d.pieces) {
    EXPECT_NEAR(computeOverlapMesh3(P, M, Pose3()).volume, P.volume, 1e-6 * P.volume);
  }
  ConvexDecompositionDef bad = defaultConvexDecompositionDef();
  bad.concavity = -1;
  EXPECT_THROW(decomposeConvex(L, bad), InvalidInput);
  TriangleMesh open = L;
  open.triangles.pop_back();
  EXPECT_THROW(decomposeConvex(open), InvalidInput);
}

// The double counting of a decomposition with overlapping pieces, measured (docs/meshes.md):
// HACD's pieces of the torus overlap each other at a fine concavity and tile it at a coarser
// one; the reference is computeOverlap3 between the pieces (pairwiseOverlap).
TEST(ConvexDecomposition, TorusPiecesOverlapIsMeasured) {
  const TriangleMesh torus = readObjFile((kMeshDir / "torus.obj").string());
  for (const double concavity : {0.01, 0.05}) {
    ConvexDecompositionDef def = defaultConvexDecompositionDef();
    def.concavity = concavity;
    const ConvexDecomposition d = decomposeConvex(torus, def);
    double pairs = 0;
    for (std::size_t i = 0; i < d.pieces.size(); ++i)
      for (std::size_t j = i + 1; j < d.pieces.size(); ++j)
        pairs += computeOverlap3(d.pieces[i], d.pieces[j], Pose3()).volume;
    EXPECT_NEAR(d.pairwiseOverlap, pairs, 1e-9 * d.meshVolume);
    const std::string key = "torus_concavity_" + std::to_string(concavity);
    RecordProperty(key + "_pieces", static_cast<int>(d.pieces.size()));
    RecordProperty(key + "_excess", std::to_string(d.piecesVolume / d.meshVolume - 1));
    RecordProperty(key + "_overlap", std::to_string(d.pairwiseOverlap / d.meshVolume));
    if (concavity == 0.01) {
      EXPECT_GT(d.pairwiseOverlap, 0.01 * d.meshVolume);  // the documented double counting
    }
  }
}

// Regressions at the boundary: enclosedVolume read past the vertices for an index out of
// range; an up of 1e300 normalised to 0 and one of 1e-170 was called zero; a depth of 1e12
// under a unit field made columns whose tolerance swamped contacts.
TEST(MeshSolidErrors, IndicesUpAndDepthAreChecked) {
  TriangleMesh bad = boxMesh(Vec3(0, 0, 0), Vec3(1, 1, 1));
  bad.triangles[3][1] = 99;
  EXPECT_THROW(enclosedVolume(bad), InvalidInput);
  EXPECT_NEAR(enclosedVolume(boxMesh(Vec3(0, 0, 0), Vec3(1, 1.0 / 3, 1))), 1.0 / 3, 1e-15);
  const TriangleMesh grid = gridMesh(-1, 1, -1, 1, 4, 4, [](double x, double y) { return 0.1 * x * y; });
  MeshSolidDef def = defaultMeshSolidDef();
  def.heightFieldDepth = 0.5;
  const MeshSolid ref = makeMeshSolid(grid, def, "field");
  for (const double scale : {1e300, 1e-170}) {
    def.up = Vec3(0, 0, scale);
    const MeshSolid M = makeMeshSolid(grid, def, "field");
    EXPECT_EQ(M.kind, MeshSolidKind::HeightField) << scale;
    EXPECT_NEAR(M.volume, ref.volume, 1e-12) << scale;
  }
  def.up = Vec3::UnitZ();
  def.heightFieldDepth = 1e12;
  try {
    makeMeshSolid(grid, def, "field");
    ADD_FAILURE() << "accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("more than 1000 times"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bullet_ext
