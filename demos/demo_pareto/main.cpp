// demo_pareto: speed against accuracy of the contact methods, in two panels.
//
// (a) Dynamics. An elastic closed system: two boxes (one a btBoxShape, one the hull of its
//     corners), two random convex hulls, three cylinders and a sphere tumbling without
//     gravity inside a closed static box of six planes; no friction, restitution 1. Each
//     method runs at several dt through run_scene_core. X = processor seconds of the
//     stepping per simulated second (this thread's CPU time from the end of the build, the
//     least of the repeated runs: on a shared machine wall time also counts other
//     programs; on an idle core the two agree; the CSV has both). Y = max over every step
//     of |E(t) - E_0| / E_0 (the runner's energy series: the ledger's total for the penalty
//     methods, kinetic energy for bullet). The cylinders are tessellated
//     (contact.tessellation_tolerance; 0: automatic).
// (b) Kernels. Fixed contact poses against a box B: a sphere over B's face, edges and
//     corners; a cylinder's flat face and a cylinder's side on B's face; a box A at random
//     (corner), edge-down and nearly face-down orientations. Error of one method on one pose,
//     with its force scaled to the exact magnitude (so force laws compare):
//       e = |F̂ - F̂_ex| + |τ/|F| - τ_ex/|F_ex|| / L
//     F̂ unit force on A, τ the torque on A about A's centre, L A's size (the largest
//     distance from its centre to its surface); the second term is the distance between the
//     lines of action, relative to L. Exact answers: the sphere, closed form (the force on a
//     sphere passes through its centre along S_B, the area vector of B's faces inside the
//     ball, each face's part a rectangle ∩ disk, integrated in closed form); the cylinder's
//     face and side, closed form (the force along B's normal through the cylinder's centre);
//     box-box, the exact overlap kernel (computeContact3), so there the volume methods are
//     the reference and are not plotted. X = the cost of one contact query in µs (the median
//     over poses of the mean over repeats); dt does not apply to a static query.
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPointCollector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/contact.h>
#include <bullet_ext/penetration.h>
#include <bullet_ext/sphere.h>
#include <bullet_ext/tessellation.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "demo_scene.h"
#include "gnuplot.h"

namespace {

using namespace bullet_ext;
using demos::json;
using Clock = std::chrono::steady_clock;
constexpr double kPi = 3.14159265358979323846;
volatile double g_sink = 0;  // keeps the timed loops

constexpr const char* kErrorDefinition =
    "e = |Fhat - Fhat_ex| + |tau/|F| - tau_ex/|F_ex|| / L: unit force on A against the exact one, "
    "plus the "
    "distance between the lines of action relative to L (A's size); tau about A's centre; each "
    "method's force "
    "scaled to the exact magnitude, so force laws compare";

std::string fmt(double x, int precision = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", precision, x);
  return b;
}

double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Processor time of this thread: the cost measure of both panels. The machine is shared, and
// a preempted thread's wall time counts other programs' work; its processor time does not.
double cpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

Mat3 randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}
Mat3 about(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}
json quatOf(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  return json::array({q.x(), q.y(), q.z(), q.w()});
}

// ---------------------------------------------------------------------------------------
// (a) The elastic closed system

struct DynamicSetup {
  double simTime = 1.0;
  int repeats = 1;  // runs per point; the cost is the least processor time
  std::vector<double> penaltyDts, bulletDts, tolerances;
};

// Stiffness: the volume model's power potential m = 2 with kn = 3e11 gives a 0.02 m² face a
// spring of 1.2e8 N/m; the penalty methods' points get kn = 3e7 N/m each (four manifold
// points: the same face spring).
constexpr double kVolumeKn = 3e11;
constexpr double kPenetrationKn = 3e7;
constexpr double kWall = 0.45;  // the closed box is [-kWall, kWall]³

std::vector<Vec3> randomHullPoints(std::mt19937& rng, const Vec3& radii, int n) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> jitter(0.85, 1.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i) {
    const Vec3 u = Vec3(g(rng), g(rng), g(rng)).normalized();
    pts.push_back(jitter(rng) * radii.cwiseProduct(u));
  }
  return makeConvexHull(pts, "hull").vertices;  // only the hull's vertices: no parser warning
}

json cylinderBody(const std::string& id, double radius, double halfHeight, const Vec3& position,
                  const json& orientation) {
  return json{{"id", id},
              {"shape", "cylinder"},
              {"radius", radius},
              {"half_height", halfHeight},
              {"mass", 1.0},
              {"position", demos::vec(position)},
              {"orientation", orientation}};
}

json closedSystem(const std::string& method, double dt, long long steps, double tolerance) {
  json doc = demos::sceneDoc(method, dt, steps, Vec3::Zero());
  doc["description"] =
      "demo_pareto (a): eight bodies tumbling elastically in a closed box without gravity or "
      "friction";
  doc["output_every"] = steps;  // the error is tracked at every step; rows are not needed
  doc["contact"]["potential"]["kn"] = kVolumeKn;
  doc["contact"]["penetration"] = json{{"kn", kPenetrationKn}, {"exponent", 1.0}};
  doc["contact"]["tessellation_tolerance"] = tolerance;
  json& b = doc["bodies"];
  // The walls: the solids n·x <= c outside the cube.
  for (int axis = 0; axis < 3; ++axis) {
    for (int s = -1; s <= 1; s += 2) {
      Vec3 n = Vec3::Zero();
      n[axis] = s;
      b.push_back(
          demos::planeBody("wall" + std::to_string(axis) + (s < 0 ? "-" : "+"), -n, -kWall));
    }
  }
  // Bodies on a 2 × 2 × 2 grid (no initial overlap), random velocities (|v| 1.2 m/s) and spins,
  // fixed seed.
  std::mt19937 rng(20120917);
  std::vector<Vec3> at;
  for (int i = 0; i < 8; ++i)
    at.emplace_back(i & 1 ? 0.2 : -0.2, i & 2 ? 0.2 : -0.2, i & 4 ? 0.2 : -0.2);
  std::vector<json> bodies = {
      demos::boxBody("box", Vec3(0.1, 0.07, 0.05), 1.0, at[0], quatOf(randomRotation(rng))),
      demos::boxHullBody("box_hull", Vec3(0.08, 0.08, 0.06), 1.0, at[1],
                         quatOf(randomRotation(rng))),
      demos::hullBody("hull0", randomHullPoints(rng, Vec3(0.1, 0.08, 0.07), 12), 1.0, at[2],
                      quatOf(randomRotation(rng))),
      demos::hullBody("hull1", randomHullPoints(rng, Vec3(0.09, 0.09, 0.06), 16), 1.0, at[3],
                      quatOf(randomRotation(rng))),
      cylinderBody("cylinder", 0.07, 0.09, at[4], quatOf(randomRotation(rng))),
      cylinderBody("disk", 0.09, 0.04, at[5], quatOf(randomRotation(rng))),
      cylinderBody("rod", 0.05, 0.12, at[6], quatOf(randomRotation(rng))),
      demos::sphereBody("sphere", 0.09, 1.0, at[7])};
  std::normal_distribution<double> g(0.0, 1.0);
  for (json& body : bodies) {
    body["linear_velocity"] = demos::vec(1.2 * Vec3(g(rng), g(rng), g(rng)).normalized());
    body["angular_velocity"] = demos::vec(4.0 * Vec3(g(rng), g(rng), g(rng)).normalized());
    b.push_back(body);
  }
  return doc;
}

struct DynamicPoint {
  std::string series, method;
  double tolerance = 0, dt = 0;
  long long steps = 0;
  double simTime = 0, wall = 0, cpu = 0, cost = 0, error = 0, energy0 = 0, maxOverlap = 0,
         criticalDt = 0;
  std::string status;
  std::size_t warnings = 0;
};

std::string toleranceSeries(double t) {
  return "volume_tol_" + fmt(t, 2);
}

std::vector<DynamicPoint> runDynamics(const DynamicSetup& setup, bool verbose) {
  struct Series {
    std::string name, method;
    double tolerance;
    const std::vector<double>* dts;
  };
  std::vector<Series> series = {{"volume", "volume", 0.0, &setup.penaltyDts}};
  for (double t : setup.tolerances)
    series.push_back({toleranceSeries(t), "volume", t, &setup.penaltyDts});
  series.push_back({"penetration", "penetration", 0.0, &setup.penaltyDts});
  series.push_back({"penetration_mpr", "penetration_mpr", 0.0, &setup.penaltyDts});
  series.push_back({"bullet", "bullet", 0.0, &setup.bulletDts});
  std::vector<DynamicPoint> out;
  for (const Series& s : series) {
    for (double dt : *s.dts) {
      const long long steps = std::max<long long>(1, std::llround(setup.simTime / dt));
      // The stepping's processor time (from the end of the build), the least of `repeats` runs.
      double cpu = 0;
      run_scene::RunResult r;
      for (int k = 0; k < setup.repeats; ++k) {
        double cpu0 = 0;
        run_scene::RunOptions opt;
        opt.hooks.onBuilt = [&cpu0](btDiscreteDynamicsWorld&, ContactWorld*,
                                    const std::vector<btRigidBody*>&) { cpu0 = cpuSeconds(); };
        r = demos::runDoc(closedSystem(s.method, dt, steps, s.tolerance), opt);
        const double used = cpuSeconds() - cpu0;
        cpu = k == 0 ? used : std::min(cpu, used);
      }
      DynamicPoint p;
      p.series = s.name;
      p.method = s.method;
      p.tolerance = s.tolerance;
      p.dt = dt;
      p.steps = r.summary.value("steps", 0LL);
      p.simTime = demos::summaryNumber(r.summary, "sim_time");
      p.wall = demos::summaryNumber(r.summary, "wall_seconds");
      p.cpu = cpu;
      p.cost = cpu / p.simTime;
      p.error = demos::summaryNumber(r.summary, "max_rel_energy_error");
      p.energy0 = demos::summaryNumber(r.summary, "energy_initial");
      p.maxOverlap = demos::summaryNumber(r.summary, "max_overlap_ratio");
      p.criticalDt = demos::summaryNumber(r.summary, "critical_dt");
      p.status = r.summary.value("status", std::string("?"));
      p.warnings = r.summary.contains("warnings") ? r.summary["warnings"].size() : 0;
      if (verbose) {
        std::cerr << "demo_pareto: (a) " << p.series << " dt " << fmt(dt) << ": error "
                  << fmt(p.error) << ", " << fmt(p.cost) << " s per simulated s, " << p.status
                  << "\n";
      }
      out.push_back(p);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// (b) Contact poses and their exact answers

// The target box B and the bodies pressed into it.
const Vec3 kBoxB(0.3, 0.25, 0.2);
constexpr double kSphereR = 0.1;
constexpr double kCylR = 0.1, kCylH = 0.12;
const Vec3 kBoxA(0.1, 0.08, 0.06);

enum class Family {
  SphereFace,
  SphereEdge,
  SphereCorner,
  CylinderFace,
  CylinderSide,
  BoxCorner,
  BoxEdge,
  BoxFace
};
const char* familyName(Family f) {
  switch (f) {
    case Family::SphereFace:
      return "sphere_face";
    case Family::SphereEdge:
      return "sphere_edge";
    case Family::SphereCorner:
      return "sphere_corner";
    case Family::CylinderFace:
      return "cylinder_flat_face";
    case Family::CylinderSide:
      return "cylinder_side";
    case Family::BoxCorner:
      return "box_corner";
    case Family::BoxEdge:
      return "box_edge";
    case Family::BoxFace:
      return "box_face";
  }
  return "?";
}
enum class Body { Sphere, Cylinder, Box };
Body bodyOf(Family f) {
  if (f == Family::SphereFace || f == Family::SphereEdge || f == Family::SphereCorner)
    return Body::Sphere;
  if (f == Family::CylinderFace || f == Family::CylinderSide) return Body::Cylinder;
  return Body::Box;
}

struct Pose {
  Family family;
  Pose3 X_WA, X_WB;
  bool haveExact = false;  // a closed-form answer (else the exact overlap kernel is the reference)
  Vec3 Fhat_ex = Vec3::Zero(),
       lineEx = Vec3::Zero();  // unit force on A; τ_ex/|F_ex| about A's centre
  double magnitudeEx = 0;      // |F_ex| of the exact shapes (0: unknown)
};

// Area of the rectangle [x0, x1] × [y0, y1] inside the disk of radius rho about the origin.
// Q(a, b): the disk ∩ [0, a] × [0, b] for a, b ≥ 0, from ∫_0^a min(b, sqrt(ρ² - u²)) du with
// ∫ sqrt(ρ² - u²) du = H(u) = (u sqrt(ρ² - u²) + ρ² asin(u/ρ)) / 2; the rectangle's area is the
// signed sum over its corners.
double diskQuadrant(double a, double b, double rho) {
  a = std::min(a, rho);
  b = std::min(b, rho);
  if (a * a + b * b <= rho * rho) return a * b;
  const auto H = [rho](double u) {
    return 0.5 * (u * std::sqrt(std::max(0.0, rho * rho - u * u)) +
                  rho * rho * std::asin(std::min(1.0, u / rho)));
  };
  const double us = std::sqrt(std::max(0.0, rho * rho - b * b));
  return b * us + H(a) - H(us);
}
double diskSigned(double x, double y, double rho) {
  const double s = (x < 0 ? -1.0 : 1.0) * (y < 0 ? -1.0 : 1.0);
  return s * diskQuadrant(std::abs(x), std::abs(y), rho);
}
double rectangleInDisk(double x0, double x1, double y0, double y1, double rho) {
  return diskSigned(x1, y1, rho) - diskSigned(x0, y1, rho) - diskSigned(x1, y0, rho) +
         diskSigned(x0, y0, rho);
}

// S_B of an axis-aligned box (half extents h, its frame) and a ball (centre c, radius R): the
// sum over the faces of n · area(face ∩ ball), each face's part a rectangle ∩ disk.
Vec3 boxAreaVectorInBall(const Vec3& h, const Vec3& c, double R) {
  Vec3 S = Vec3::Zero();
  for (int k = 0; k < 3; ++k) {
    const int u = (k + 1) % 3, v = (k + 2) % 3;
    for (int s = -1; s <= 1; s += 2) {
      const double off = c[k] - s * h[k];
      if (std::abs(off) >= R) continue;
      const double rho = std::sqrt(R * R - off * off);
      const double area =
          rectangleInDisk(-h[u] - c[u], h[u] - c[u], -h[v] - c[v], h[v] - c[v], rho);
      S[k] += s * area;
    }
  }
  return S;
}

double sizeOf(Body b) {
  switch (b) {
    case Body::Sphere:
      return kSphereR;
    case Body::Cylinder:
      return std::hypot(kCylR, kCylH);
    case Body::Box:
      return kBoxA.norm();
  }
  return 1.0;
}

std::vector<Pose> makePoses(int perFamily, const Potential& potential) {
  std::mt19937 rng(31337);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<Pose> poses;
  const Vec3 n = Vec3::UnitZ();  // B's top face
  for (int fi = 0; fi <= static_cast<int>(Family::BoxFace); ++fi) {
    const Family f = static_cast<Family>(fi);
    for (int i = 0; i < perFamily; ++i) {
      Pose p;
      p.family = f;
      // Every pose is moved by one random rigid motion of both bodies.
      const Pose3 X_W0(randomRotation(rng), Vec3(U(rng) - 0.5, U(rng) - 0.5, U(rng) - 0.5));
      Pose3 X_0A;
      if (bodyOf(f) == Body::Sphere) {
        // The ball's centre at R - δ from its closest point q of B, along a direction u of
        // q's normal cone: a top-face point, a point of the edge y = hy, z = hz, or the corner.
        const double delta = (0.02 + 0.04 * U(rng)) * kSphereR;
        Vec3 q, u;
        if (f == Family::SphereFace) {
          q = Vec3((2 * U(rng) - 1) * (kBoxB.x() - kSphereR),
                   (2 * U(rng) - 1) * (kBoxB.y() - kSphereR), kBoxB.z());
          u = n;
        } else if (f == Family::SphereEdge) {
          q = Vec3((2 * U(rng) - 1) * (kBoxB.x() - kSphereR), kBoxB.y(), kBoxB.z());
          const double t = (0.05 + 0.9 * U(rng)) * kPi / 2;
          u = Vec3(0, std::sin(t), std::cos(t));
        } else {
          q = kBoxB;
          u = Vec3(0.1 + U(rng), 0.1 + U(rng), 0.1 + U(rng)).normalized();
        }
        X_0A = Pose3(randomRotation(rng), q + (kSphereR - delta) * u);
        const Vec3 S = boxAreaVectorInBall(kBoxB, X_0A.p, kSphereR);
        p.haveExact = true;
        p.Fhat_ex = X_W0.R * S.normalized();
        p.lineEx = Vec3::Zero();  // through the centre
      } else if (bodyOf(f) == Body::Cylinder) {
        const double delta = (0.01 + 0.04 * U(rng)) * kCylR;
        const double spin = 2 * kPi * U(rng);
        double V = 0, S = 0;
        if (f == Family::CylinderFace) {
          // Axis along n, the lower cap δ inside B's face.
          const Vec3 c((2 * U(rng) - 1) * (kBoxB.x() - kCylR),
                       (2 * U(rng) - 1) * (kBoxB.y() - kCylR), kBoxB.z() + kCylH - delta);
          X_0A = Pose3(about(n, spin), c);
          S = kPi * kCylR * kCylR;
          V = S * delta;
        } else {
          // Axis in the face plane at a random azimuth, the side δ inside: a circular segment
          // of chord 2 sqrt(2Rδ - δ²) swept over the length 2h.
          const double az = kPi * U(rng);
          const Mat3 R = about(n, az) * about(Vec3::UnitY(), kPi / 2) * about(Vec3::UnitZ(), spin);
          const double reach = kCylH + kCylR;
          const Vec3 c((2 * U(rng) - 1) * (kBoxB.x() - reach),
                       (2 * U(rng) - 1) * (kBoxB.y() - reach), kBoxB.z() + kCylR - delta);
          X_0A = Pose3(R, c);
          const double r = kCylR, d = delta;
          S = 2 * kCylH * 2 * std::sqrt(2 * r * d - d * d);
          V = 2 * kCylH * (r * r * std::acos((r - d) / r) - (r - d) * std::sqrt(2 * r * d - d * d));
        }
        p.haveExact = true;
        p.Fhat_ex = X_W0.R * n;
        p.lineEx = Vec3::Zero();  // through the centre, by symmetry
        p.magnitudeEx = potential.derivative(V) * S;
      } else {
        Mat3 R;
        if (f == Family::BoxCorner) {
          R = randomRotation(rng);
        } else if (f == Family::BoxEdge) {
          R = about(n, 2 * kPi * U(rng)) * about(Vec3::UnitX(), (25.0 + 40.0 * U(rng)) * kPi / 180);
        } else {
          const Vec3 tiltAxis(std::cos(2 * kPi * U(rng)), std::sin(2 * kPi * U(rng)), 0);
          R = about(n, 2 * kPi * U(rng)) * about(tiltAxis, (0.2 + 1.0 * U(rng)) * kPi / 180);
        }
        // A's lowest corner δ below B's face.
        double lowest = 1e9;
        for (int k = 0; k < 8; ++k) {
          const Vec3 v((k & 1 ? 1 : -1) * kBoxA.x(), (k & 2 ? 1 : -1) * kBoxA.y(),
                       (k & 4 ? 1 : -1) * kBoxA.z());
          lowest = std::min(lowest, (R * v).z());
        }
        const double delta = 0.003 + 0.009 * U(rng);
        const double reach = kBoxA.norm();
        const Vec3 c((2 * U(rng) - 1) * (kBoxB.x() - reach), (2 * U(rng) - 1) * (kBoxB.y() - reach),
                     kBoxB.z() - delta - lowest);
        X_0A = Pose3(R, c);
      }
      p.X_WA = X_W0 * X_0A;
      p.X_WB = X_W0;
      poses.push_back(p);
    }
  }
  return poses;
}

// One method's answer on one pose: the force on A and the torque on A about its centre.
struct Answer {
  bool ok = false;
  Vec3 F = Vec3::Zero(), T = Vec3::Zero();
};

struct Shapes {
  ConvexPolyhedron boxB = makeBox(kBoxB, "B");
  ConvexPolyhedron boxA = makeBox(kBoxA, "A");
  // The polyhedra libccd sees for the smooth shapes: fine volume-preserving grids.
  ConvexPolyhedron spherePoly = tessellateWithSegments(sphereShape(kSphereR), 40).polyhedron;
  ConvexPolyhedron cylinderPoly =
      tessellateWithSegments(cylinderShape(kCylR, kCylH), 128).polyhedron;
  // Bullet's own shapes for its GJK/EPA (margins 1e-4 m: nearly sharp edges).
  btSphereShape btSphere{kSphereR};
  btCylinderShapeZ btCylinder{btVector3(kCylR, kCylR, kCylH)};
  btBoxShape btBoxA{toBullet(kBoxA)};
  btBoxShape btBoxB{toBullet(kBoxB)};
  Shapes() {
    btCylinder.setMargin(1e-4);
    btBoxA.setMargin(1e-4);
    btBoxB.setMargin(1e-4);
  }
};

// The penalty force of a point method: along its normal through its point (unit magnitude:
// the error scales it to the exact one anyway).
Answer pointForce(const Vec3& normal_W, const Vec3& point_W, const Pose3& X_WA) {
  Answer a;
  a.ok = true;
  a.F = normal_W;
  a.T = (point_W - X_WA.p).cross(normal_W);
  return a;
}

Answer bulletGjkEpa(const btConvexShape& A, const btConvexShape& B, const Pose& p) {
  btVoronoiSimplexSolver simplex;
  btGjkEpaPenetrationDepthSolver epa;
  btGjkPairDetector gjk(&A, &B, &simplex, &epa);
  btGjkPairDetector::ClosestPointInput in;
  in.m_transformA = toBullet(p.X_WA);
  in.m_transformB = toBullet(p.X_WB);
  btPointCollector out;
  gjk.getClosestPoints(in, out, nullptr);
  if (!out.m_hasResult || !(out.m_distance < 0)) return {};
  // Bullet's normal on B points from B to A: it pushes A out of B.
  return pointForce(toEigen(out.m_normalOnBInWorld), toEigen(out.m_pointInWorld), p.X_WA);
}

Answer libccd(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose& p,
              PenetrationSolver solver) {
  PenetrationDef def = defaultPenetrationDef();
  def.solver = solver;
  const Penetration3 r = computePenetration3(A, B, relativePose(p.X_WA, p.X_WB), def);
  if (!r.intersecting) return {};
  return pointForce(p.X_WA.R * r.normal_A, p.X_WA * r.p_AC_A, p.X_WA);
}

Answer fromContact(const Contact3& c) {
  Answer a;
  a.ok = c.active && c.force_on_A.norm() > 0;
  a.F = c.force_on_A;
  a.T = c.torque_on_A;
  return a;
}

struct PoseError {
  double total = 0, direction = 0, line = 0, magnitude = std::nan("");
};

PoseError poseError(const Answer& a, const Vec3& Fhat_ex, const Vec3& lineEx, double magnitudeEx,
                    double L) {
  PoseError e;
  if (!a.ok) {  // no contact found: as wrong as a force can be
    e.total = e.direction = 2.0;
    e.line = 0;
    return e;
  }
  const double m = a.F.norm();
  e.direction = (a.F / m - Fhat_ex).norm();
  e.line = (a.T / m - lineEx).norm() / L;
  e.total = e.direction + e.line;
  if (magnitudeEx > 0) e.magnitude = std::abs(m / magnitudeEx - 1);
  return e;
}

struct KernelMethod {
  std::string series, label;
  double tolerance = 0;  // tessellated volume: the asked tolerance
  int sphereSegments = 0, cylinderSegments = 0;
  ConvexPolyhedron sphere, cylinder;  // tessellated volume: the polyhedra
};

struct KernelPoint {
  std::string series, label;
  double tolerance = 0;
  int sphereSegments = 0, cylinderSegments = 0;
  int poses = 0;
  double costUs = 0, errMean = 0, errMax = 0, dirMean = 0, lineMean = 0, magMean = std::nan("");
  std::map<std::string, std::pair<double, int>> perFamily;  // sum, count
};

struct PoseRow {
  std::string family, series;
  int pose = 0;
  PoseError err;
  double costUs = 0;
};

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

std::vector<KernelPoint> runKernels(const std::vector<double>& tolerances, int perFamily,
                                    int repeats, std::vector<PoseRow>& rows) {
  ContactDef def = defaultContactDef();
  def.potential = powerPotential(1e9, 2.0);
  const std::vector<Pose> poses = makePoses(perFamily, def.potential);
  const Shapes sh;

  std::vector<KernelMethod> methods;
  methods.push_back({"volume_exact", "volume exact", 0, 0, 0, {}, {}});
  for (double t : tolerances) {
    TessellationDef td = defaultTessellationDef();
    td.tolerance = t;
    const Tessellation s = tessellate(sphereShape(kSphereR), td);
    const Tessellation c = tessellate(cylinderShape(kCylR, kCylH), td);
    methods.push_back({"volume_tessellated", "volume tessellated", t, s.segments, c.segments,
                       s.polyhedron, c.polyhedron});
  }
  methods.push_back({"penetration", "penetration (Bullet GJK/EPA)", 0, 0, 0, {}, {}});
  methods.push_back({"penetration_mpr", "penetration_mpr (libccd MPR)", 0, 0, 0, {}, {}});
  methods.push_back({"penetration_ccd_epa", "libccd GJK/EPA", 0, 0, 0, {}, {}});

  std::vector<KernelPoint> out;
  for (const KernelMethod& m : methods) {
    KernelPoint kp;
    kp.series = m.series;
    kp.label = m.label;
    kp.tolerance = m.tolerance;
    kp.sphereSegments = m.sphereSegments;
    kp.cylinderSegments = m.cylinderSegments;
    std::vector<double> costs;
    double magSum = 0;
    int magCount = 0;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const Pose& p = poses[i];
      const Body body = bodyOf(p.family);
      const bool volumeFamily = m.series.rfind("volume", 0) == 0;
      // The volume methods on box-box are the reference itself; a cylinder has no exact volume
      // kernel.
      if (volumeFamily && body == Body::Box) continue;
      if (m.series == "volume_exact" && body == Body::Cylinder) continue;
      const auto query = [&]() -> Answer {
        if (m.series == "volume_exact")
          return fromContact(
              computeContactSpherePolyhedron(kSphereR, p.X_WA, sh.boxB, p.X_WB, def));
        if (m.series == "volume_tessellated")
          return fromContact(computeContact3(body == Body::Sphere ? m.sphere : m.cylinder, p.X_WA,
                                             sh.boxB, p.X_WB, def));
        const ConvexPolyhedron& A = body == Body::Sphere     ? sh.spherePoly
                                    : body == Body::Cylinder ? sh.cylinderPoly
                                                             : sh.boxA;
        if (m.series == "penetration") {
          const btConvexShape& bA =
              body == Body::Sphere     ? static_cast<const btConvexShape&>(sh.btSphere)
              : body == Body::Cylinder ? static_cast<const btConvexShape&>(sh.btCylinder)
                                       : static_cast<const btConvexShape&>(sh.btBoxA);
          return bulletGjkEpa(bA, sh.btBoxB, p);
        }
        return libccd(
            A, sh.boxB, p,
            m.series == "penetration_mpr" ? PenetrationSolver::Mpr : PenetrationSolver::Epa);
      };
      // Timing: the mean over `repeats` calls.
      Answer a = query();
      double sink = 0;
      const double t0 = cpuSeconds();
      for (int r = 0; r < repeats; ++r) sink += query().F.x();
      const double us = 1e6 * (cpuSeconds() - t0) / repeats;
      g_sink = sink;
      costs.push_back(us);
      // The reference.
      Vec3 Fhat = p.Fhat_ex, line = p.lineEx;
      double magnitude = p.magnitudeEx;
      if (!p.haveExact) {
        const Contact3 ref = computeContact3(sh.boxA, p.X_WA, sh.boxB, p.X_WB, def);
        Fhat = ref.force_on_A.normalized();
        line = ref.torque_on_A / ref.force_on_A.norm();
        magnitude = 0;
      }
      if (body == Body::Sphere && volumeFamily) {
        // The exact sphere kernel's magnitude (the closed form gives the direction only).
        magnitude = computeContactSpherePolyhedron(kSphereR, p.X_WA, sh.boxB, p.X_WB, def)
                        .force_on_A.norm();
      }
      if (!volumeFamily || m.series == "volume_exact")
        magnitude = 0;  // another law, or the kernel itself
      const PoseError e = poseError(a, Fhat, line, magnitude, sizeOf(body));
      rows.push_back({familyName(p.family),
                      m.series + (m.tolerance > 0 ? "_" + fmt(m.tolerance, 2) : ""),
                      static_cast<int>(i), e, us});
      ++kp.poses;
      kp.errMean += e.total;
      kp.errMax = std::max(kp.errMax, e.total);
      kp.dirMean += e.direction;
      kp.lineMean += e.line;
      if (std::isfinite(e.magnitude)) {
        magSum += e.magnitude;
        ++magCount;
      }
      auto& fam = kp.perFamily[familyName(p.family)];
      fam.first += e.total;
      fam.second += 1;
    }
    kp.errMean /= kp.poses;
    kp.dirMean /= kp.poses;
    kp.lineMean /= kp.poses;
    if (magCount > 0) kp.magMean = magSum / magCount;
    kp.costUs = median(costs);
    out.push_back(kp);
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Output

constexpr const char* kHelpFooter = R"(WHAT IT SHOWS
  The project's speed-versus-accuracy chart: two log-log panels, one colour and line per
  method.
  (a) Dynamics. An elastic closed system: a box, a box given as a hull, two random hulls,
      three cylinders and a sphere (1 kg each) tumbling at 1.2 m/s inside a closed 0.9 m
      box of six static planes; no gravity, no friction, restitution 1. Each method runs
      at several dt (the points of its curve):
        volume           exact polyhedra and sphere, cylinders at the automatic tessellation
        volume, tol T    the same with contact.tessellation_tolerance = T for the cylinders
        penetration      kn d at Bullet's contact points (GJK/EPA, box-box clipping)
        penetration_mpr  kn d at libccd MPR's one point per pair
        bullet           Bullet's impulses, restitution 1
      Volume: power potential m = 2, kn = 3e11; penetration: kn = 3e7 N/m per point.
      X = the cost to simulate one second: processor seconds of the stepping (this
      thread's CPU time, the least of the repeated runs) / simulated time. On an idle core
      that is the wall time; on a shared machine wall time also counts other programs (the
      CSV has both). Y = max over the run of |E(t) - E_0| / E_0 from the runner's energy
      series (every step; the ledger's total for the penalty methods).
  (b) Kernels. Fixed contact poses against a box B (0.6 x 0.5 x 0.4 m): a sphere
      (R 0.1 m) over B's face, an edge and a corner; a cylinder (R 0.1, half length 0.12)
      on its flat face and on its side; a box A (0.2 x 0.16 x 0.12) corner-, edge- and
      nearly face-down; every pose moved by a random rigid motion. X = the cost of ONE
      contact query in microseconds of processor time (the median over poses of the mean
      over repeats; dt does not apply to a static query). Y = the mean over the poses of
        e = |Fhat - Fhat_ex| + |tau/|F| - tau_ex/|F_ex|| / L
      Fhat is the unit force on A, tau the torque on A about its centre, L A's size (its
      centre to its farthest surface point): each method's force scaled to the exact
      magnitude (so different force laws compare), e is the error of the force's direction
      plus the distance between the lines of action relative to L. Exact answers: the
      sphere in closed form (its force passes through its centre along the area vector of
      B's faces inside the ball, each face's part a rectangle inside a disk); the cylinder
      in closed form (along B's normal through its centre, by symmetry); box-box: the exact
      overlap kernel, which is the volume method itself, so volume points leave box-box
      out. Points: volume exact (sphere poses), volume tessellated at several tolerances
      (sphere and cylinder poses; labels: tolerance), penetration (Bullet's GJK/EPA on
      btSphereShape, btCylinderShapeZ, btBoxShape, margins 1e-4 m), penetration_mpr and
      libccd GJK/EPA (computePenetration3 on polyhedra: a 40-segment sphere, a 128-segment
      cylinder). A point method's force acts along its normal through its point.

HOW TO READ IT
  Lower-left is better: cheaper and more accurate. In (a) a curve runs from its largest
  dt (left, cheap) to its smallest (right); a method whose curve lies below another's at
  the same cost conserves energy better for the money. In (b) the tessellated curve runs
  from coarse (left) to fine (right).

WHAT IT WRITES (in --out-dir)
  demo_pareto.csv               panel (a): one row per method and dt
  demo_pareto_kernel.csv        panel (b): one row per method (and tolerance)
  demo_pareto_kernel_poses.csv  panel (b): every method on every pose
  demo_pareto_scene.json        panel (a)'s scene (run_scene FILE --method M --dt DT
                                --steps N reruns one point)
  demo_pareto.png               the chart (unless --no-png)
  stdout: a table per panel, then one JSON line with the key figures.)";

void writeCharts(const std::string& dir, const std::vector<DynamicPoint>& dyn,
                 const std::vector<KernelPoint>& ker, const std::vector<double>& tolerances) {
  const std::string dynCsv = demos::outputPath(dir, "demo_pareto.csv");
  const std::string kerCsv = demos::outputPath(dir, "demo_pareto_kernel.csv");
  const std::string png = demos::outputPath(dir, "demo_pareto.png");
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
    << "set output '" << png << "'\n"
    << "set datafile separator ','\n"
    << "set logscale xy\nset format x '%.0e'\nset format y '%.0e'\nset grid\n"
    << "set key bottom left box opaque font ',9' spacing 1.1\n"
    << "set multiplot layout 1,2 title 'Speed against accuracy (lower-left is better)'\n";
  // (a)
  // Ranges from the data, with room around the points (log axes would put them on the border).
  double xa0 = 1e300, xa1 = 0, xb0 = 1e300, xb1 = 0, yb0 = 1e300;
  for (const DynamicPoint& p : dyn) {
    if (std::isfinite(p.cost) && p.cost > 0)
      xa0 = std::min(xa0, p.cost), xa1 = std::max(xa1, p.cost);
  }
  for (const KernelPoint& k : ker) {
    if (std::isfinite(k.costUs) && k.costUs > 0)
      xb0 = std::min(xb0, k.costUs), xb1 = std::max(xb1, k.costUs);
    if (k.errMean > 0) yb0 = std::min(yb0, k.errMean);
  }
  s << "set title '(a) elastic closed system: energy error against cost, points = dt'\n";
  if (xa1 > 0) s << "set xrange [" << xa0 / 2 << ":" << xa1 * 2 << "]\n";
  s << "set xlabel 'processor seconds per simulated second'\n"
    << "set ylabel 'max |E(t) - E0| / E0'\n";
  struct Style {
    std::string series, title, colour;
    int pointType;
  };
  std::vector<Style> a = {{"volume", "volume (auto tessellation)", "#1f4e9c", 7}};
  const std::vector<std::string> tolColours = {"#6baed6", "#17becf", "#9467bd", "#8c564b"};
  for (std::size_t i = 0; i < tolerances.size(); ++i)
    a.push_back({toleranceSeries(tolerances[i]), "volume, tol " + fmt(tolerances[i], 2),
                 tolColours[i % tolColours.size()], 6});
  a.push_back({"penetration", "penetration (GJK/EPA)", "#d62728", 5});
  a.push_back({"penetration_mpr", "penetration_mpr (MPR)", "#ff7f0e", 9});
  a.push_back({"bullet", "bullet (restitution 1)", "#2ca02c", 13});
  s << "plot ";
  for (std::size_t i = 0; i < a.size(); ++i) {
    s << (i ? ", \\\n     " : "") << "'" << dynCsv << "' using (strcol(1) eq '" << a[i].series
      << "' ? $9 : NaN):10 with linespoints lw 2 pt " << a[i].pointType << " ps 1 lc rgb '"
      << a[i].colour << "' title '" << a[i].title << "'";
  }
  s << "\n";
  // (b)
  s << "set title '(b) contact poses: force and torque error against query cost'\n";
  if (xb1 > 0) s << "set xrange [" << xb0 / 2 << ":" << xb1 * 2 << "]\n";
  s << "set xlabel 'cost of one contact query (microseconds of processor time)'\n"
    << "set ylabel 'mean error |dFhat| + |d(tau/|F|)| / L'\n"
    << "set yrange [" << (yb0 < 1e300 ? yb0 / 10 : 1e-16)
    << ":3]\nset key at graph 0.98, graph 0.62 right top\n";
  const std::vector<Style> b = {
      {"volume_exact", "volume exact (sphere poses)", "#1f4e9c", 7},
      {"volume_tessellated", "volume tessellated (label: tolerance)", "#9467bd", 6},
      {"penetration", "penetration: Bullet GJK/EPA", "#d62728", 5},
      {"penetration_mpr", "penetration_mpr: libccd MPR", "#ff7f0e", 9},
      {"penetration_ccd_epa", "libccd GJK/EPA", "#8c564b", 11}};
  s << "plot ";
  for (std::size_t i = 0; i < b.size(); ++i) {
    s << (i ? ", \\\n     " : "") << "'" << kerCsv << "' using (strcol(1) eq '" << b[i].series
      << "' ? $6 : NaN):7 with linespoints lw 2 pt " << b[i].pointType << " ps 1.4 lc rgb '"
      << b[i].colour << "' title '" << b[i].title << "'";
  }
  s << ", \\\n     '" << kerCsv
    << "' using (strcol(1) eq 'volume_tessellated' ? $6 : NaN):7:(sprintf('%g', $3)) with labels "
       "offset 0,1 font ',8' textcolor rgb '#9467bd' notitle\n";
  s << "unset multiplot\n";
  demos::runGnuplot(s.str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_pareto: the speed-versus-accuracy chart of the contact methods. (a) energy error of an "
      "elastic "
      "closed system against the processor time per simulated second, each method at several dt; "
      "(b) "
      "force and "
      "torque error on fixed contact poses against the cost of one contact query (µs)."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  app.add_option("--out-dir", outDir,
                 "directory for demo_pareto.csv, demo_pareto_kernel*.csv and demo_pareto.png");
  app.add_flag("--no-png", noPng, "skip the chart (gnuplot)");
  app.add_flag("--quick", quick, "a reduced run (fewer dt, tolerances and poses; a few seconds)");
  app.footer(kHelpFooter);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help: 0; a bad argument: 2
  }

  try {
    const Clock::time_point start = Clock::now();
    DynamicSetup setup;
    std::vector<double> kernelTolerances;
    int perFamily = 0, repeats = 0;
    if (quick) {
      setup.simTime = 0.02;
      setup.penaltyDts = {1e-4, 5e-5};
      setup.bulletDts = {1.0 / 60, 1.0 / 240};
      setup.tolerances = {0.03};
      kernelTolerances = {0.05, 0.02};
      perFamily = 3;
      repeats = 5;
    } else {
      setup.simTime = 0.6;
      setup.repeats = 2;
      setup.penaltyDts = {1e-4, 5e-5, 2e-5, 1e-5};
      setup.bulletDts = {1.0 / 60, 1.0 / 120, 1.0 / 300, 1.0 / 600};
      setup.tolerances = {0.03, 0.003, 0.0003};
      kernelTolerances = {0.05, 0.02, 0.01, 0.004};
      perFamily = 24;
      repeats = 100;
    }

    // (a); its scene, for run_scene (any method and dt on the command line).
    {
      std::ofstream f(demos::outputPath(outDir, "demo_pareto_scene.json"));
      f << closedSystem("volume", 1e-5, std::llround(setup.simTime / 1e-5), 0.0).dump(1) << "\n";
    }
    const std::vector<DynamicPoint> dyn = runDynamics(setup, !quick);
    const double wallA = seconds(start, Clock::now());
    {
      demos::CsvFile csv(
          demos::outputPath(outDir, "demo_pareto.csv"),
          "# demo_pareto (a): elastic closed system (8 bodies in a closed box, no gravity, no "
          "friction, "
          "restitution 1), simulated " +
              fmt(setup.simTime) +
              " s per run\n# cost_per_sim_second = cpu_seconds / sim_time (this thread's processor "
              "time; "
              "wall_seconds: the runner's, on a shared machine); "
              "max_rel_energy_error = max over every step of |E(t) - E0| / E0 (the runner's energy "
              "series)\n# tessellation_tolerance: contact.tessellation_tolerance (0: automatic)\n"
              "series,method,tessellation_tolerance,dt,steps,sim_time,wall_seconds,cpu_seconds,"
              "cost_per_sim_"
              "second,max_rel_energy_error,energy_initial,max_overlap_ratio,critical_dt,status,"
              "warnings");
      for (const DynamicPoint& p : dyn)
        csv.row(p.series, p.method, p.tolerance, p.dt, p.steps, p.simTime, p.wall, p.cpu, p.cost,
                p.error, p.energy0, p.maxOverlap, p.criticalDt, p.status, p.warnings);
    }

    // (b)
    std::vector<PoseRow> rows;
    const Clock::time_point startB = Clock::now();
    const std::vector<KernelPoint> ker = runKernels(kernelTolerances, perFamily, repeats, rows);
    const double wallB = seconds(startB, Clock::now());
    {
      demos::CsvFile csv(
          demos::outputPath(outDir, "demo_pareto_kernel.csv"),
          std::string("# demo_pareto (b): error on fixed contact poses against the cost of one "
                      "contact query (us: median over poses of the mean over repeats)\n# ") +
              kErrorDefinition +
              "\n# error_mean over the poses the method has a reference for; rel_magnitude_error: "
              "| |F|/|F_ex| - 1 | (volume methods only: same force law)\n"
              "series,label,tolerance,sphere_segments,cylinder_segments,cost_us,error_mean,error_"
              "max,direction_error_mean,line_error_mean,rel_magnitude_error_mean,poses");
      for (const KernelPoint& k : ker)
        csv.row(k.series, k.label, k.tolerance, k.sphereSegments, k.cylinderSegments, k.costUs,
                k.errMean, k.errMax, k.dirMean, k.lineMean, k.magMean, k.poses);
    }
    {
      demos::CsvFile csv(
          demos::outputPath(outDir, "demo_pareto_kernel_poses.csv"),
          std::string("# demo_pareto (b), every pose: ") + kErrorDefinition +
              "\nfamily,pose,series,error,direction_error,line_error,rel_magnitude_error,cost_us");
      for (const PoseRow& r : rows)
        csv.row(r.family, r.pose, r.series, r.err.total, r.err.direction, r.err.line,
                r.err.magnitude, r.costUs);
    }
    if (!noPng) writeCharts(outDir, dyn, ker, setup.tolerances);

    // Summary.
    std::cout << "## (a) elastic closed system, " << fmt(setup.simTime)
              << " s simulated per run\n\n"
              << "| series | dt (s) | cost (CPU s per simulated s) | wall s per simulated s | max "
                 "rel. energy "
                 "error | max overlap ratio | status | warnings |\n"
              << "| --- | ---: | ---: | ---: | ---: | ---: | --- | ---: |\n";
    for (const DynamicPoint& p : dyn)
      std::cout << "| " << p.series << " | " << fmt(p.dt) << " | " << fmt(p.cost) << " | "
                << fmt(p.wall / p.simTime) << " | " << fmt(p.error) << " | "
                << (std::isfinite(p.maxOverlap) ? fmt(p.maxOverlap) : "-") << " | " << p.status
                << " | " << p.warnings << " |\n";
    std::cout << "\n## (b) contact poses (" << perFamily << " per family), error "
              << kErrorDefinition << "\n\n"
              << "| method | tolerance | segments (sphere/cyl) | cost per query (us) | mean error "
                 "| max error | "
                 "mean direction | mean line | mean rel. magnitude | poses |\n"
              << "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
    for (const KernelPoint& k : ker)
      std::cout << "| " << k.label << " | " << (k.tolerance > 0 ? fmt(k.tolerance) : "-") << " | "
                << (k.sphereSegments > 0 ? std::to_string(k.sphereSegments) + "/" +
                                               std::to_string(k.cylinderSegments)
                                         : "-")
                << " | " << fmt(k.costUs) << " | " << fmt(k.errMean) << " | " << fmt(k.errMax)
                << " | " << fmt(k.dirMean) << " | " << fmt(k.lineMean) << " | "
                << (std::isfinite(k.magMean) ? fmt(k.magMean) : "-") << " | " << k.poses << " |\n";
    std::cout << "\nper family (mean error):\n\n| method | tolerance |";
    std::vector<std::string> families;
    for (int fi = 0; fi <= static_cast<int>(Family::BoxFace); ++fi)
      families.push_back(familyName(static_cast<Family>(fi)));
    for (const std::string& f : families) std::cout << " " << f << " |";
    std::cout << "\n| --- | ---: |";
    for (std::size_t i = 0; i < families.size(); ++i) std::cout << " ---: |";
    std::cout << "\n";
    for (const KernelPoint& k : ker) {
      std::cout << "| " << k.label << " | " << (k.tolerance > 0 ? fmt(k.tolerance) : "-") << " |";
      for (const std::string& f : families) {
        const auto it = k.perFamily.find(f);
        std::cout << " "
                  << (it == k.perFamily.end() ? "-" : fmt(it->second.first / it->second.second))
                  << " |";
      }
      std::cout << "\n";
    }
    const double total = seconds(start, Clock::now());
    std::cout << "\nwall time: (a) " << fmt(wallA) << " s, (b) " << fmt(wallB) << " s, total "
              << fmt(total) << " s (shared machine)\n";

    json j;
    j["demo"] = "demo_pareto";
    j["quick"] = quick;
    j["sim_time"] = setup.simTime;
    json ja = json::array();
    for (const DynamicPoint& p : dyn)
      ja.push_back(
          {{"series", p.series},
           {"dt", p.dt},
           {"cost_per_sim_second", p.cost},
           {"max_rel_energy_error", std::isfinite(p.error) ? json(p.error) : json(nullptr)},
           {"status", p.status}});
    j["dynamics"] = ja;
    json jb = json::array();
    for (const KernelPoint& k : ker)
      jb.push_back({{"series", k.series},
                    {"tolerance", k.tolerance},
                    {"cost_us", k.costUs},
                    {"error_mean", k.errMean},
                    {"error_max", k.errMax}});
    j["kernels"] = jb;
    j["wall_seconds"] = total;
    std::cout << j.dump() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "demo_pareto: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
