// Normal continuity: the volume model's contact normal turns smoothly when one box slides over
// another's edge or corner, while the deepest-point normals of Bullet's box-box detector
// (btBoxBoxDetector) and of libccd's MPR (ccdMPRPenetration) jump.
//
// Setup (B's frame; B is posed in the world by a fixed non-trivial X_WB, so every query runs in
// world coordinates). B is a cube of half size 0.5, A a cube of half size 0.4 turned by 0.1 rad
// about the off axis (1, 2, 3). A's centre moves along a path of constant penetration depth
// kDepth: the exact SAT penetration depth of the two boxes (the distance from A's centre to the
// boundary of the configuration obstacle B ⊕ (-A), a minimum over the 15 SAT axes, computed
// here independently of every library). The path is the level set "depth = kDepth" in a
// vertical plane, parametrised by rays from B's centre (deep inside): from over B's top face,
// over the edge (or corner), to beside B's side face (vertical edge). Steps along the path are
// at most kStep = 1e-4 of A's edge length.
//
// All normals are normalised to "pushes A out of B":
//   - ours: Contact3::normal (along force_on_A);
//   - Bullet: normalOnBInWorld of the deepest point (Bullet's normal points from B to A);
//   - libccd: ccdMPRPenetration(B, A) returns the direction in which A must move.
// Every query is also run as (B, A). For the volume model its normal must be the opposite one
// (to 1e-9 rad; for the linear potential the two orders clip different bodies' faces, G_B vs
// G_A, so this compares two independent computations). For Bullet and MPR the asymmetry is
// only reported: Bullet's is exact, MPR's is not (its portal search depends on the order).
//
// The smoothness bound. The volume normal is the direction of S_B, the area vector of the part
// of B's surface inside A. Along the path its rate of turn is |dS_B/ds| / |S_B|: S_B is an area
// of linear size ℓ and its derivative a length of size ℓ, so the rate is O(1/ℓ) with ℓ the
// smallest dimension of the overlap, which at constant penetration is of the order of the
// depth. We therefore require every step to turn by at most kLipschitz * (step length) / kDepth
// radians with kLipschitz = 2. Measured (printed as "max rate ... / depth"): 0.59 over the edge,
// 0.55 over the corner, i.e. at most 0.0030 rad (0.17°) per step of <= 6.6e-5; the bound
// leaves a factor ~3.4, while Bullet's and MPR's jumps reach 176-310 / depth. A bound
// proportional to the step is what continuity means; to make that explicit, the step
// with the largest turn is subdivided 100 times: a continuous normal turns by about 1/100 as
// much per sub-step, a jump does not shrink. The sweep must also cover the whole turn (start
// within 1° of B's top normal, end within 1° of horizontal, and of +x for the edge), so
// smoothness is not vacuous. For Bullet and MPR we require a step that turns by more than
// kJumpAngle = 45° (measured: Bullet 70° at the edge, 87° at the corner; MPR 70° and 49.5°)
// and that survives the same subdivision (the jump is still > 45° over a sub-step).
#include <gtest/gtest.h>

#include "testing/test_shapes.h"

#include <bullet_ext/bullet_shapes.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#include <BulletCollision/CollisionDispatch/btBoxBoxDetector.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/NarrowPhaseCollision/btDiscreteCollisionDetectorInterface.h>
#include <ccd/ccd.h>
#include <ccd/vec3.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace {

using bullet_ext::ConvexPolyhedron;
using bullet_ext::Mat3;
using bullet_ext::Pose3;
using bullet_ext::Vec3;

constexpr double kHalfB = 0.5;
constexpr double kHalfA = 0.4;
constexpr double kDepth = 0.01;                   // SAT penetration depth along the path
constexpr double kStep = 1e-4 * (2.0 * kHalfA);   // 1e-4 of A's edge length
constexpr double kLipschitz = 2.0;                // max turn per step: kLipschitz * length / kDepth
constexpr double kJumpAngle = 45.0 * M_PI / 180.0;
constexpr double kCoverAngle = 1.0 * M_PI / 180.0;
constexpr int kSubdivisions = 100;

double angleBetween(const Vec3& a, const Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// ---------------------------------------------------------------------------------------------
// The scene and the constant-depth path (all in B's frame, then mapped to the world).

struct Scene {
  Vec3 halfA = Vec3::Constant(kHalfA);
  Vec3 halfB = Vec3::Constant(kHalfB);
  Mat3 R_BA = bullet_ext::testing::rotationAbout(Vec3(1, 2, 3), 0.1);
  Pose3 X_WB = Pose3(bullet_ext::testing::rotationAbout(Vec3(-0.3, 0.5, 0.8), 0.7),
                     Vec3(0.37, -1.2, 2.05));
  std::vector<Vec3> axes;  // SAT axes in B: both boxes' face normals and edge cross products

  Scene() {
    std::vector<Vec3> dirs;
    for (int i = 0; i < 3; ++i) {
      dirs.push_back(Vec3::Unit(i));
      dirs.push_back(R_BA.col(i));
      for (int j = 0; j < 3; ++j) {
        const Vec3 c = Vec3::Unit(i).cross(R_BA.col(j));
        if (c.norm() > 1e-9) dirs.push_back(c.normalized());
      }
    }
    for (const Vec3& d : dirs) {
      axes.push_back(d);
      axes.push_back(-d);
    }
  }
  // Support of the configuration obstacle B ⊕ (-A) (A's centre at the origin) along n.
  double obstacleSupport(const Vec3& n) const {
    return n.cwiseAbs().dot(halfB) + (R_BA.transpose() * n).cwiseAbs().dot(halfA);
  }
  // Exact penetration depth for A's centre at c (in B): distance to the obstacle's boundary.
  double depth(const Vec3& c) const {
    double d = std::numeric_limits<double>::infinity();
    for (const Vec3& n : axes) d = std::min(d, obstacleSupport(n) - n.dot(c));
    return d;
  }
  // The point c0 + r u with depth(c) = kDepth (depth is concave along the ray, c0 is deep).
  Vec3 onLevelSet(const Vec3& c0, const Vec3& u) const {
    double r = std::numeric_limits<double>::infinity();
    for (const Vec3& n : axes) {
      const double nu = n.dot(u);
      if (nu > 1e-12) r = std::min(r, (obstacleSupport(n) - n.dot(c0) - kDepth) / nu);
    }
    return c0 + r * u;
  }
  Pose3 X_WA(const Vec3& p_BA) const { return X_WB * Pose3(R_BA, p_BA); }
};

// A path: rays from c0 in the vertical plane spanned by `horizontal` and B's z, at angles psi
// from psi0 down to psi1 (psi = 90° points straight up).
struct Path {
  Vec3 c0;
  Vec3 horizontal;
  double psi0, psi1;
  Vec3 direction(double psi) const { return std::cos(psi) * horizontal + std::sin(psi) * Vec3::UnitZ(); }
};

// The positions of A's centre (in B) along the path, consecutive points at most kStep apart.
std::vector<Vec3> samplePath(const Scene& s, const Path& path) {
  double rMax = 0.0;
  for (int i = 0; i <= 1000; ++i) {
    const double psi = path.psi0 + (path.psi1 - path.psi0) * i / 1000.0;
    rMax = std::max(rMax, (s.onLevelSet(path.c0, path.direction(psi)) - path.c0).norm());
  }
  // The level set is a polygon; its arc per unit angle is at most rMax / cos(max incidence),
  // so a margin of 2 on the angle step keeps every step below kStep (checked below).
  const double dpsi = kStep / (2.0 * rMax);
  const int n = static_cast<int>(std::ceil(std::abs(path.psi1 - path.psi0) / dpsi));
  std::vector<Vec3> points;
  for (int i = 0; i <= n; ++i) {
    const double psi = path.psi0 + (path.psi1 - path.psi0) * i / n;
    points.push_back(s.onLevelSet(path.c0, path.direction(psi)));
  }
  return points;
}

// ---------------------------------------------------------------------------------------------
// The three normals, each as "pushes A out of B", in the world. `ok` false: no contact found.

struct Normal {
  bool ok = false;
  Vec3 n = Vec3::Zero();
};

// The volume model: A as first body, and the swapped query for the symmetry check.
Normal volumeNormal(const ConvexPolyhedron& A, const Pose3& X_WA, const ConvexPolyhedron& B,
                    const Pose3& X_WB, const bullet_ext::ContactDef& def) {
  const bullet_ext::Contact3 c = bullet_ext::computeContact3(A, X_WA, B, X_WB, def);
  Normal out;
  out.ok = c.active && c.force_on_A.norm() > 0.0;
  out.n = c.normal;
  return out;
}

// Bullet's box-box: the normal of the deepest reported point (normalOnB points from B to A).
struct DeepestPoint : btDiscreteCollisionDetectorInterface::Result {
  bool found = false;
  double depth = std::numeric_limits<double>::infinity();
  btVector3 normal{0, 0, 0};
  void setShapeIdentifiersA(int, int) override {}
  void setShapeIdentifiersB(int, int) override {}
  void addContactPoint(const btVector3& normalOnBInWorld, const btVector3&, btScalar d) override {
    if (!found || d < depth) {  // Bullet's depth is negative for penetration
      found = true;
      depth = d;
      normal = normalOnBInWorld;
    }
  }
};

Normal bulletNormal(const btBoxShape& A, const Pose3& X_WA, const btBoxShape& B, const Pose3& X_WB) {
  btBoxBoxDetector detector(&A, &B);
  btDiscreteCollisionDetectorInterface::ClosestPointInput input;
  input.m_transformA = bullet_ext::toBullet(X_WA);
  input.m_transformB = bullet_ext::toBullet(X_WB);
  DeepestPoint result;
  detector.getClosestPoints(input, result, nullptr);
  Normal out;
  out.ok = result.found && result.depth < 0.0;
  out.n = bullet_ext::toEigen(result.normal).normalized();
  return out;
}

// libccd: a posed box with the support and centre functions MPR needs.
struct CcdBox {
  Vec3 half;
  Pose3 X_W;
};

void ccdBoxSupport(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* v) {
  const CcdBox& box = *static_cast<const CcdBox*>(obj);
  const Vec3 d_local = box.X_W.R.transpose() * Vec3(dir->v[0], dir->v[1], dir->v[2]);
  Vec3 p;
  for (int i = 0; i < 3; ++i) p[i] = d_local[i] >= 0.0 ? box.half[i] : -box.half[i];
  const Vec3 w = box.X_W * p;
  ccdVec3Set(v, w.x(), w.y(), w.z());
}

void ccdBoxCenter(const void* obj, ccd_vec3_t* c) {
  const CcdBox& box = *static_cast<const CcdBox*>(obj);
  ccdVec3Set(c, box.X_W.p.x(), box.X_W.p.y(), box.X_W.p.z());
}

// ccdMPRPenetration(obj1, obj2) gives the direction in which obj2 must move to separate:
// with obj1 = B and obj2 = A that is "pushes A out of B".
Normal mprNormal(const Vec3& halfA, const Pose3& X_WA, const Vec3& halfB, const Pose3& X_WB) {
  const CcdBox a{halfA, X_WA}, b{halfB, X_WB};
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = ccdBoxSupport;
  ccd.support2 = ccdBoxSupport;
  ccd.center1 = ccdBoxCenter;
  ccd.center2 = ccdBoxCenter;
  ccd.mpr_tolerance = 1e-12;
  ccd.max_iterations = 1000;
  ccd_real_t depth = 0.0;
  ccd_vec3_t dir, pos;
  const int code = ccdMPRPenetration(&b, &a, &ccd, &depth, &dir, &pos);
  Normal out;
  out.ok = code == 0;
  out.n = Vec3(dir.v[0], dir.v[1], dir.v[2]).normalized();
  return out;
}

// ---------------------------------------------------------------------------------------------
// A sweep: one method's normals along the path, with the symmetry check.

using NormalFn = std::function<Normal(bool swapped, const Vec3& p_BA)>;

struct Sweep {
  std::string method;
  std::vector<Vec3> n_B;     // normals in B's frame
  int failures = 0;          // steps without a contact
  int asymmetric = 0;        // steps where (B, A) is not the opposite of (A, B)
  double maxAsymmetry = 0.0; // largest angle between n(A,B) and -n(B,A)
  double maxStep = 0.0;      // largest angle between consecutive normals
  int maxStepIndex = -1;
  double maxRate = 0.0;      // largest turn per unit path length (rad per unit length)
  int maxRateIndex = -1;
};

Sweep sweep(const std::string& method, const Scene& s, const std::vector<Vec3>& path,
            const NormalFn& normal, double symmetryTol) {
  Sweep out;
  out.method = method;
  const Mat3 R_BW = s.X_WB.R.transpose();
  for (size_t i = 0; i < path.size(); ++i) {
    const Normal ab = normal(false, path[i]);
    const Normal ba = normal(true, path[i]);
    if (!ab.ok || !ba.ok) {
      ++out.failures;
      out.n_B.push_back(out.n_B.empty() ? Vec3::UnitZ() : out.n_B.back());
      continue;
    }
    const double asym = angleBetween(ab.n, -ba.n);
    out.maxAsymmetry = std::max(out.maxAsymmetry, asym);
    if (asym > symmetryTol) ++out.asymmetric;
    out.n_B.push_back(R_BW * ab.n);
    if (i > 0) {
      const double step = angleBetween(out.n_B[i - 1], out.n_B[i]);
      if (step > out.maxStep) {
        out.maxStep = step;
        out.maxStepIndex = static_cast<int>(i);
      }
      const double rate = step / (path[i] - path[i - 1]).norm();
      if (rate > out.maxRate) {
        out.maxRate = rate;
        out.maxRateIndex = static_cast<int>(i);
      }
    }
  }
  return out;
}

// The largest turn between consecutive points of a kSubdivisions-fold refinement of the path
// between positions p and q (both on the level set: the refinement re-projects every point).
double refinedMaxStep(const Scene& s, const Path& path, const Vec3& p, const Vec3& q,
                      const NormalFn& normal) {
  const double psiP = std::atan2((p - path.c0).z(), (p - path.c0).dot(path.horizontal));
  const double psiQ = std::atan2((q - path.c0).z(), (q - path.c0).dot(path.horizontal));
  const Mat3 R_BW = s.X_WB.R.transpose();
  double maxStep = 0.0;
  Vec3 prev = R_BW * normal(false, p).n;
  for (int k = 1; k <= kSubdivisions; ++k) {
    const double psi = psiP + (psiQ - psiP) * k / kSubdivisions;
    const Vec3 n = R_BW * normal(false, s.onLevelSet(path.c0, path.direction(psi))).n;
    maxStep = std::max(maxStep, angleBetween(prev, n));
    prev = n;
  }
  return maxStep;
}

void report(const Sweep& sw, double refined, size_t steps) {
  std::printf(
      "[ normals  ] %-22s %zu steps: max step %.4g rad (%.3g deg) at step %d, refined x%d: %.4g "
      "rad; max rate %.3g / depth; start [% .4f % .4f % .4f] end [% .4f % .4f % .4f]; (B,A) asymmetry max %.3g rad, %d "
      "steps over tolerance; %d steps without contact\n",
      sw.method.c_str(), steps, sw.maxStep, sw.maxStep * 180.0 / M_PI, sw.maxStepIndex,
      kSubdivisions, refined, sw.maxRate * kDepth, sw.n_B.front().x(), sw.n_B.front().y(), sw.n_B.front().z(),
      sw.n_B.back().x(), sw.n_B.back().y(), sw.n_B.back().z(), sw.maxAsymmetry, sw.asymmetric,
      sw.failures);
}

// The whole experiment for one path: checks and report for the four normals.
// `sideNormal_B`, when given, is the normal the sweep must end at; the end normal must in any
// case be horizontal (A beside B, the turn from B's top normal complete).
void runPath(const Path& path, const Vec3* sideNormal_B, const char* label) {
  const Scene s;
  const std::vector<Vec3> points = samplePath(s, path);
  ASSERT_GT(points.size(), 1000u);
  double maxSpacing = 0.0, maxDepthErr = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    maxDepthErr = std::max(maxDepthErr, std::abs(s.depth(points[i]) - kDepth));
    if (i > 0) maxSpacing = std::max(maxSpacing, (points[i] - points[i - 1]).norm());
  }
  EXPECT_LE(maxSpacing, kStep) << label;
  EXPECT_LE(maxDepthErr, 1e-12) << label;

  const ConvexPolyhedron A = bullet_ext::makeBox(s.halfA, "A");
  const ConvexPolyhedron B = bullet_ext::makeBox(s.halfB, "B");
  bullet_ext::ContactDef power;
  power.potential = bullet_ext::powerPotential(1.0, 2.0);
  bullet_ext::ContactDef linear;  // the G_B-only path of the kernel (no volume needed)
  linear.potential = bullet_ext::linearPotential(1.0);
  linear.computeEnergy = false;
  linear.computeContactPoint = false;
  const btBoxShape btA(bullet_ext::toBullet(s.halfA)), btB(bullet_ext::toBullet(s.halfB));

  const auto ours = [&](const bullet_ext::ContactDef& def) -> NormalFn {
    return [&s, &A, &B, def](bool swapped, const Vec3& p) {
      return swapped ? volumeNormal(B, s.X_WB, A, s.X_WA(p), def)
                     : volumeNormal(A, s.X_WA(p), B, s.X_WB, def);
    };
  };
  const NormalFn bullet = [&](bool swapped, const Vec3& p) {
    return swapped ? bulletNormal(btB, s.X_WB, btA, s.X_WA(p)) : bulletNormal(btA, s.X_WA(p), btB, s.X_WB);
  };
  const NormalFn mpr = [&](bool swapped, const Vec3& p) {
    return swapped ? mprNormal(s.halfB, s.X_WB, s.halfA, s.X_WA(p))
                   : mprNormal(s.halfA, s.X_WA(p), s.halfB, s.X_WB);
  };

  const double smoothBound = kLipschitz * kStep / kDepth;
  struct Method {
    std::string name;
    NormalFn fn;
    bool smooth;
    double symmetryTol;
  };
  const std::vector<Method> methods = {
      {"volume (power m=2)", ours(power), true, 1e-9},
      {"volume (linear, G_B)", ours(linear), true, 1e-9},
      {"Bullet btBoxBox", bullet, false, 1e-6},
      {"libccd MPR", mpr, false, 1e-6},
  };
  std::printf("[ normals  ] %s: %zu path points, spacing <= %.3g, smooth bound %.4g rad/step\n",
              label, points.size(), maxSpacing, smoothBound);
  for (const Method& m : methods) {
    SCOPED_TRACE(std::string(label) + ", " + m.name);
    const Sweep sw = sweep(m.name, s, points, m.fn, m.symmetryTol);
    ASSERT_GT(sw.maxStepIndex, 0);
    const Vec3& p = points[static_cast<size_t>(sw.maxStepIndex) - 1];
    const Vec3& q = points[static_cast<size_t>(sw.maxStepIndex)];
    const double refined = refinedMaxStep(s, path, p, q, m.fn);
    report(sw, refined, points.size());
    EXPECT_EQ(sw.failures, 0) << "steps without contact";
    if (m.smooth) {
      EXPECT_EQ(sw.asymmetric, 0) << "(B, A) is not opposite to (A, B); max angle " << sw.maxAsymmetry;
      // Lipschitz: every step turns by at most kLipschitz * (its length) / kDepth.
      const Vec3& pr = points[static_cast<size_t>(sw.maxRateIndex) - 1];
      const Vec3& qr = points[static_cast<size_t>(sw.maxRateIndex)];
      EXPECT_LE(sw.maxRate, kLipschitz / kDepth)
          << "normal turns too fast at step " << sw.maxRateIndex << ": A's centre in B ["
          << qr.transpose() << "], previous [" << pr.transpose() << "]";
      EXPECT_LE(sw.maxStep, smoothBound)
          << "normal jump at step " << sw.maxStepIndex << ": A's centre in B [" << q.transpose()
          << "], previous [" << p.transpose() << "]";
      EXPECT_LE(refined, 2.0 * sw.maxStep / kSubdivisions) << "the largest step does not shrink";
      // The sweep covers the whole turn.
      EXPECT_LE(angleBetween(sw.n_B.front(), Vec3::UnitZ()), kCoverAngle);
      EXPECT_LE(std::abs(angleBetween(sw.n_B.back(), Vec3::UnitZ()) - M_PI / 2), kCoverAngle);
      if (sideNormal_B != nullptr) {
        EXPECT_LE(angleBetween(sw.n_B.back(), *sideNormal_B), kCoverAngle);
      }
    } else {
      // Bullet's and MPR's (B, A) symmetry is reported, not required: it is their property.
      EXPECT_GT(sw.maxStep, kJumpAngle) << "expected a jump of the deepest-point normal";
      EXPECT_GT(refined, kJumpAngle) << "the jump should survive subdivision";
    }
  }
}

// ---------------------------------------------------------------------------------------------

// Sign conventions on an unambiguous case: A resting a little into B's top face.
TEST(NormalContinuity, SignConventionsAgreeOnAFaceContact) {
  const Scene s;
  const Vec3 p_BA(0.05, -0.02, kHalfB + kHalfA - 0.01);
  const Pose3 X_WA = s.X_WB * Pose3(Mat3::Identity(), p_BA);
  const Vec3 up_W = s.X_WB.R * Vec3::UnitZ();
  const ConvexPolyhedron A = bullet_ext::makeBox(s.halfA), B = bullet_ext::makeBox(s.halfB);
  const btBoxShape btA(bullet_ext::toBullet(s.halfA)), btB(bullet_ext::toBullet(s.halfB));
  const Normal ours = volumeNormal(A, X_WA, B, s.X_WB, bullet_ext::defaultContactDef());
  const Normal bt = bulletNormal(btA, X_WA, btB, s.X_WB);
  const Normal mpr = mprNormal(s.halfA, X_WA, s.halfB, s.X_WB);
  ASSERT_TRUE(ours.ok && bt.ok && mpr.ok);
  EXPECT_LT(angleBetween(ours.n, up_W), 1e-9);
  EXPECT_LT(angleBetween(bt.n, up_W), 1e-9);
  EXPECT_LT(angleBetween(mpr.n, up_W), 1e-6);
}

// Over B's top edge (along B's y): rays from B's centre in the plane y = 0.02, from straight
// up (A over the middle of the top face, normal +z) to straight out along +x (A beside the
// middle of the side face, normal +x), passing over the edge at about 45°.
TEST(NormalContinuity, SlidingOverAnEdge) {
  const Path path{Vec3(0.0, 0.02, 0.0), Vec3::UnitX(), M_PI / 2, 0.0};
  const Vec3 side = Vec3::UnitX();
  runPath(path, &side, "edge");
}

// Over B's top corner (+x, +y, +z): rays from B's centre in the vertical plane through B's
// diagonal, from straight up to horizontal, where A lies beside B's vertical edge x = y = 0.5
// (normal horizontal, between +x and +y), passing over the corner at about 35°.
TEST(NormalContinuity, SlidingOverACorner) {
  const Path path{Vec3::Zero(), Vec3(1, 1, 0).normalized(), M_PI / 2, 0.0};
  runPath(path, nullptr, "corner");
}

}  // namespace
