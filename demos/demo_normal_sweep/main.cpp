// The contact normal of a cube sliding over another cube's edge and over its corner, at a small
// constant penetration depth: the volume model against three point methods.
//
// Setup, in the fixed cube B's frame (B posed in the world by a non-trivial X_WB; every query
// runs in world coordinates and the normals are mapped back to B's frame). B has half size 1/3,
// the moving cube A half size 0.2 and is turned by 0.12 rad about (2, -1, 3). A's centre follows
// a curve of constant penetration depth d = 0.01 in a vertical plane of B: from over B's top face
// (normal +z), over the edge or corner, to beside a side face or vertical edge (normal
// horizontal). The depth is the exact translational penetration depth of the two boxes: the
// distance from A's centre to the boundary of the configuration obstacle B ⊕ (-A), whose
// faces are normal to the 15 separating axes (the two cubes' face normals and the 9 products
// of their edges), so depth(c) = min over those axes n of h(n) - |n·c|, with h the obstacle's
// support (Minkowski sums add supports). The curve is found ray by ray from a point deep in B,
// at equal steps of the ray's angle, by bisection on depth(c) - d (depth is concave along a ray).
//
// Normals, all as "pushes A out of B":
//   volume   Contact3::normal of computeContact3 (power potential, m = 2)
//   box-box  btBoxBoxDetector on btBoxShape, the deepest reported point's normal on B
//   GJK/EPA  btGjkPairDetector + btGjkEpaPenetrationDepthSolver + btVoronoiSimplexSolver on
//            btConvexHullShape cubes with zero margin
//   MPR      computePenetration3 (libccd MPR), normal_A mapped to the world
// A face contact checks the sign conventions first. Per sweep and method the demo reports the
// largest turn between neighbouring samples, and that interval refined 100 times: a continuous
// normal turns about 1/100 as much per sub-step, a jump does not shrink.
#include <filesystem>
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/contact.h>
#include <bullet_ext/penetration.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#include <BulletCollision/CollisionDispatch/btBoxBoxDetector.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#pragma GCC diagnostic pop

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "../common/gnuplot.h"

namespace {

using namespace bullet_ext;

constexpr int kMethods = 4;
const char* const kMethodNames[kMethods] = {"volume", "box_box", "gjk_epa", "mpr"};
const char* const kMethodLabels[kMethods] = {
    "volume model (computeContact3)", "Bullet btBoxBoxDetector", "Bullet GJK/EPA (zero margin)",
    "libccd MPR (computePenetration3)"};
const char* const kMethodShort[kMethods] = {"volume model", "Bullet box-box", "Bullet GJK/EPA",
                                            "libccd MPR"};
constexpr double kDeg = 180.0 / M_PI;
constexpr double kDepth = 0.01;
constexpr int kRefine = 100;
constexpr double kLipschitz = 2.0;

Mat3 about(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

double angleBetween(const Vec3& a, const Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The two cubes, their Bullet shapes, and the exact penetration depth.
struct Scene {
  Vec3 halfA = Vec3::Constant(0.2), halfB = Vec3::Constant(1.0 / 3.0);
  Mat3 R_BA = about(Vec3(2.0, -1.0, 3.0), 0.12);
  Pose3 X_WB = Pose3(about(Vec3(0.4, -0.7, 0.2), 0.9), Vec3(-0.6, 0.25, 1.4));
  ConvexPolyhedron A = makeBox(halfA, "A (moving)"), B = makeBox(halfB, "B (fixed)");
  btBoxShape boxA{toBullet(halfA)}, boxB{toBullet(halfB)};
  btConvexHullShape hullA, hullB;
  std::vector<Vec3> axes;  // separating axes in B, unit

  Scene() {
    boxA.setMargin(0.0);
    boxB.setMargin(0.0);
    for (const Vec3& v : A.vertices) hullA.addPoint(toBullet(v), false);
    for (const Vec3& v : B.vertices) hullB.addPoint(toBullet(v), false);
    hullA.recalcLocalAabb();
    hullB.recalcLocalAabb();
    hullA.setMargin(0.0);
    hullB.setMargin(0.0);
    for (int i = 0; i < 3; ++i) {
      axes.push_back(Vec3::Unit(i));
      axes.push_back(R_BA.col(i));
      for (int j = 0; j < 3; ++j) {
        const Vec3 c = Vec3::Unit(i).cross(R_BA.col(j));
        if (c.norm() > 1e-9) axes.push_back(c.normalized());
      }
    }
  }
  // Support of B ⊕ (-A) along n (both boxes centred, so -A = A).
  double support(const Vec3& n) const {
    return n.cwiseAbs().dot(halfB) + (R_BA.transpose() * n).cwiseAbs().dot(halfA);
  }
  double depth(const Vec3& c) const {
    double d = std::numeric_limits<double>::infinity();
    for (const Vec3& n : axes) d = std::min(d, support(n) - std::abs(n.dot(c)));
    return d;
  }
  Pose3 X_WA(const Vec3& p_BA) const { return X_WB * Pose3(R_BA, p_BA); }
};

// A sweep: rays from `origin` (deep in B) in the vertical plane spanned by `horizontal` and z,
// at angle psi from psi0 to psi1 (90° is straight up).
struct SweepDef {
  const char* name;
  Vec3 origin, horizontal;
  double psi0, psi1;
};

Vec3 onLevelSet(const Scene& sc, const SweepDef& sw, double psi) {
  const Vec3 u = std::cos(psi) * sw.horizontal + std::sin(psi) * Vec3::UnitZ();
  double lo = 0.0, hi = 2.0;  // depth(origin) > d, depth(origin + 2u) < 0
  for (int i = 0; i < 200 && hi - lo > 1e-16; ++i) {
    const double mid = 0.5 * (lo + hi);
    (sc.depth(sw.origin + mid * u) > kDepth ? lo : hi) = mid;
  }
  return sw.origin + 0.5 * (lo + hi) * u;
}

// Bullet's result sink: the deepest point (Bullet's distance is negative in penetration; its
// normal on B points from B to A, i.e. pushes A out of B).
struct Deepest : btDiscreteCollisionDetectorInterface::Result {
  bool found = false;
  double distance = 0.0;
  btVector3 normal{0, 0, 0};
  void setShapeIdentifiersA(int, int) override {}
  void setShapeIdentifiersB(int, int) override {}
  void addContactPoint(const btVector3& normalOnBInWorld, const btVector3&, btScalar d) override {
    if (!found || d < distance) {
      found = true;
      distance = d;
      normal = normalOnBInWorld;
    }
  }
};

struct Normal {
  bool ok = false;
  Vec3 n_B = Vec3::Zero();  // in B's frame
};

// Method m's normal with A's centre at p_BA (B's frame).
Normal normalOf(const Scene& sc, int m, const Vec3& p_BA) {
  const Pose3 X_WA = sc.X_WA(p_BA);
  const Mat3 R_BW = sc.X_WB.R.transpose();
  Normal out;
  if (m == 0) {
    ContactDef def = defaultContactDef();
    def.potential = powerPotential(1.0, 2.0);
    const Contact3 c = computeContact3(sc.A, X_WA, sc.B, sc.X_WB, def);
    out.ok = c.active && c.force_on_A.norm() > 0.0;
    out.n_B = R_BW * c.normal;
  } else if (m == 1 || m == 2) {
    btDiscreteCollisionDetectorInterface::ClosestPointInput input;
    input.m_transformA = toBullet(X_WA);
    input.m_transformB = toBullet(sc.X_WB);
    Deepest result;
    if (m == 1) {
      btBoxBoxDetector detector(&sc.boxA, &sc.boxB);
      detector.getClosestPoints(input, result, nullptr);
    } else {
      btVoronoiSimplexSolver simplex;
      btGjkEpaPenetrationDepthSolver epa;
      btGjkPairDetector detector(&sc.hullA, &sc.hullB, &simplex, &epa);
      detector.getClosestPoints(input, result, nullptr);
    }
    out.ok = result.found && result.distance < 0.0 && result.normal.length() > 0.0;
    if (out.ok) out.n_B = R_BW * toEigen(result.normal).normalized();
  } else {
    PenetrationDef def = defaultPenetrationDef();
    def.solver = PenetrationSolver::Mpr;
    const Penetration3 p = computePenetration3(sc.A, sc.B, relativePose(X_WA, sc.X_WB), def);
    out.ok = p.intersecting && p.normal_A.norm() > 0.0;
    out.n_B = R_BW * (X_WA.R * p.normal_A).normalized();
  }
  return out;
}

// One method along one sweep.
struct Series {
  std::vector<Vec3> n_B;
  int failures = 0;
  double maxStep = 0.0;  // rad
  int maxStepAt = -1;
  double refined = 0.0;  // largest sub-step of the refined max-step interval, rad
  double maxRate = 0.0;  // largest turn per unit distance travelled, rad/m
};

struct SweepResult {
  SweepDef def;
  std::vector<double> psi, arc;
  std::vector<Vec3> p;
  Series series[kMethods];
  double maxDepthError = 0.0, maxSpacing = 0.0;
};

SweepResult runSweep(const Scene& sc, const SweepDef& def, int samples) {
  SweepResult r;
  r.def = def;
  for (int i = 0; i <= samples; ++i) {
    const double psi = def.psi0 + (def.psi1 - def.psi0) * i / samples;
    r.psi.push_back(psi);
    r.p.push_back(onLevelSet(sc, def, psi));
    r.maxDepthError = std::max(r.maxDepthError, std::abs(sc.depth(r.p.back()) - kDepth));
    const double step =
        i == 0 ? 0.0 : (r.p[static_cast<size_t>(i)] - r.p[static_cast<size_t>(i) - 1]).norm();
    r.maxSpacing = std::max(r.maxSpacing, step);
    r.arc.push_back(i == 0 ? 0.0 : r.arc.back() + step);
  }
  for (int m = 0; m < kMethods; ++m) {
    Series& s = r.series[m];
    for (size_t i = 0; i < r.p.size(); ++i) {
      const Normal n = normalOf(sc, m, r.p[i]);
      if (!n.ok) ++s.failures;
      s.n_B.push_back(n.ok ? n.n_B : (s.n_B.empty() ? Vec3::UnitZ() : s.n_B.back()));
      if (i > 0) {
        const double step = angleBetween(s.n_B[i - 1], s.n_B[i]);
        s.maxRate = std::max(s.maxRate, step / (r.arc[i] - r.arc[i - 1]));
        if (step > s.maxStep) {
          s.maxStep = step;
          s.maxStepAt = static_cast<int>(i);
        }
      }
    }
    // Refine the largest step's interval.
    if (s.maxStepAt > 0) {
      const double a = r.psi[static_cast<size_t>(s.maxStepAt) - 1],
                   b = r.psi[static_cast<size_t>(s.maxStepAt)];
      Vec3 prev = normalOf(sc, m, onLevelSet(sc, def, a)).n_B;
      for (int k = 1; k <= kRefine; ++k) {
        const Vec3 n = normalOf(sc, m, onLevelSet(sc, def, a + (b - a) * k / kRefine)).n_B;
        s.refined = std::max(s.refined, angleBetween(prev, n));
        prev = n;
      }
    }
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_normal_sweep: the contact normal of a cube (half size 0.2) sliding over another "
      "cube's\n"
      "(half size 1/3) edge and over its corner at a constant penetration depth of 0.01, for the\n"
      "volume model (computeContact3), Bullet's box-box detector, Bullet's GJK/EPA (zero margin)\n"
      "and libccd MPR (computePenetration3). Point methods take the normal of the deepest point,\n"
      "which jumps where the minimum-translation direction changes face; the volume model's "
      "normal\n"
      "(the area vector of the overlap) turns smoothly. Prints the largest turn between\n"
      "neighbouring samples per method, and the same interval refined 100 times (a jump does not\n"
      "shrink under refinement; a smooth turn does).\n"
      "Writes DIR/demo_normal_sweep.csv (the figures per sweep and method),\n"
      "DIR/demo_normal_sweep_edge.csv and DIR/demo_normal_sweep_corner.csv (per sample: arc "
      "length,\n"
      "A's centre, each method's normal in B's frame, its angle from B's top normal and its turn\n"
      "from the previous sample) and DIR/demo_normal_sweep.png. Chart, top: the angle of each\n"
      "normal from B's top-face normal against the distance travelled (0 deg over the top face, "
      "90\n"
      "deg beside the side); a vertical segment is a jump. Bottom: the turn between neighbouring\n"
      "samples (log scale): smooth normals stay low, jumps are spikes."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  app.add_option("--out-dir", outDir, "directory for the CSV and PNG files")->capture_default_str();
  app.add_flag("--no-png", noPng, "skip the gnuplot chart");
  app.add_flag("--quick", quick, "fewer samples per sweep");
  // Bad arguments: CLI11's message, exit status 2 (--help: 0).
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const auto t0 = std::chrono::steady_clock::now();

  const Scene sc;
  const int samples = quick ? 400 : 4000;

  // Sign conventions: A pressed 0.01 into B's top face, off centre.
  {
    const Vec3 p(0.05, -0.04, sc.halfB.z() + 0.2 - kDepth);
    for (int m = 0; m < kMethods; ++m) {
      const Normal n = normalOf(sc, m, p);
      if (!n.ok || angleBetween(n.n_B, Vec3::UnitZ()) > 1e-3) {
        std::cerr << kMethodLabels[m] << ": face contact normal [" << n.n_B.transpose()
                  << "] is not B's top normal (ok " << n.ok << ")\n";
        return 1;
      }
    }
  }

  // The sweeps: over the edge x = +h (plane y = 0.05) to beside the +x face; over the corner
  // (+h, +h, +h) in the diagonal plane to beside the vertical edge.
  const SweepDef defs[2] = {
      {"edge", Vec3(0.0, 0.05, 0.0), Vec3::UnitX(), M_PI / 2, 0.0},
      {"corner", Vec3::Zero(), Vec3(1.0, 1.0, 0.0).normalized(), M_PI / 2, 0.0}};
  std::vector<SweepResult> results;
  for (const SweepDef& d : defs) results.push_back(runSweep(sc, d, samples));

  // CSV files.
  // The output directory, created when missing.
  std::error_code dirError;
  std::filesystem::create_directories(outDir, dirError);
  const std::string summaryPath = outDir + "/demo_normal_sweep.csv";
  const std::string pngPath = outDir + "/demo_normal_sweep.png";
  std::ofstream summary(summaryPath);
  if (!summary) {
    std::cerr << "cannot write " << summaryPath << "\n";
    return 1;
  }
  summary << "sweep,method,samples,max_turn_deg,max_turn_at_arc_m,refined_max_turn_deg,max_rate_"
             "times_depth,"
             "failures,start_angle_deg,end_angle_deg\n";
  for (const SweepResult& r : results) {
    const std::string path = outDir + "/demo_normal_sweep_" + r.def.name + ".csv";
    std::ofstream csv(path);
    if (!csv) {
      std::cerr << "cannot write " << path << "\n";
      return 1;
    }
    csv.precision(8);
    csv << "arc_m,psi_deg,px_B,py_B,pz_B,depth_m";
    for (const char* m : kMethodNames)
      csv << "," << m << "_nx," << m << "_ny," << m << "_nz," << m << "_angle_deg," << m
          << "_turn_deg";
    csv << "\n";
    for (size_t i = 0; i < r.p.size(); ++i) {
      csv << r.arc[i] << "," << r.psi[i] * kDeg << "," << r.p[i].x() << "," << r.p[i].y() << ","
          << r.p[i].z() << "," << sc.depth(r.p[i]);
      for (int m = 0; m < kMethods; ++m) {
        const Vec3& n = r.series[m].n_B[i];
        const double turn = i == 0 ? 0.0 : angleBetween(r.series[m].n_B[i - 1], n) * kDeg;
        csv << "," << n.x() << "," << n.y() << "," << n.z() << ","
            << angleBetween(n, Vec3::UnitZ()) * kDeg << "," << turn;
      }
      csv << "\n";
    }
    for (int m = 0; m < kMethods; ++m) {
      const Series& s = r.series[m];
      summary << r.def.name << "," << kMethodNames[m] << "," << r.p.size() << ","
              << s.maxStep * kDeg << "," << r.arc[static_cast<size_t>(std::max(s.maxStepAt, 0))]
              << "," << s.refined * kDeg << "," << s.maxRate * kDepth << "," << s.failures << ","
              << angleBetween(s.n_B.front(), Vec3::UnitZ()) * kDeg << ","
              << angleBetween(s.n_B.back(), Vec3::UnitZ()) * kDeg << "\n";
    }
  }
  summary.close();

  // The verdict. Continuity of the volume normal: every turn at most kLipschitz / depth per unit
  // distance (an overlap of thickness ~depth turns its area vector at a rate ~1/depth), and the
  // largest turn shrinks at least 20x when its interval is refined 100x. Each point method jumps
  // by more than 30 deg, refinement or not, in at least one sweep.
  bool ok = true;
  for (const SweepResult& r : results) {
    const Series& v = r.series[0];
    ok = ok && v.failures == 0 && v.maxRate * kDepth < kLipschitz && v.refined < 0.05 * v.maxStep;
  }
  for (int m = 1; m < kMethods; ++m) {
    double worst = 0.0;
    for (const SweepResult& r : results) worst = std::max(worst, r.series[m].refined);
    ok = ok && worst * kDeg > 30.0;
  }

  if (!noPng) {
    std::string script =
        "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
        "set output '" +
        pngPath +
        "'\n"
        "set datafile separator ','\n"
        "set multiplot layout 2,2 title 'Contact normal of a cube (half size 0.2) sliding at 0.01 "
        "depth over a "
        "cube (half size 1/3)'\n"
        "set grid\n";
    for (int row = 0; row < 2; ++row)
      for (const SweepResult& r : results) {
        const std::string path = outDir + "/demo_normal_sweep_" + r.def.name + ".csv";
        const bool top = row == 0;
        script += std::string("set title 'Over the ") + r.def.name +
                  (top ? ": angle of the normal'\n" : ": turn between neighbouring samples'\n");
        script += "set xlabel 'distance travelled by the moving cube centre (m)'\n";
        if (top) {
          script +=
              "unset logscale y\nset yrange [-5:100]\nset ylabel 'angle from the top-face normal "
              "(deg)'\n";
          script += "set key bottom right box opaque font ',10' title 'largest turn per sample'\n";
        } else {
          script +=
              "set logscale y\nset yrange [1e-4:300]\nset ylabel 'turn from previous sample "
              "(deg)'\n";
          script += "unset key\n";
        }
        script += "plot ";
        for (int m = 0; m < kMethods; ++m) {
          const int col = 7 + 5 * m + (top ? 3 : 4);
          char title[160];
          std::snprintf(title, sizeof title, "%s: %.2f deg", kMethodShort[m],
                        r.series[m].maxStep * kDeg);
          script += (m ? ", \\\n  '" : "'") + path + "' using 1:" + std::to_string(col) +
                    " with lines lw " + (m == 0 ? "3" : "1.5") + (m == 3 ? " dt 2" : "") +
                    " title '" + title + "'";
        }
        script += "\n";
      }
    script += "unset multiplot\n";
    if (!demos::runGnuplot(script)) return 1;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf("# demo_normal_sweep: contact normal over a cube's edge and corner at depth %.3g\n\n",
              kDepth);
  for (const SweepResult& r : results)
    std::printf(
        "%s sweep: %zu samples, path length %.4f m, spacing <= %.2e m, depth error <= %.1e m\n",
        r.def.name, r.p.size(), r.arc.back(), r.maxSpacing, r.maxDepthError);
  std::printf(
      "\n| sweep | method | largest turn between samples (deg) | at distance (m) | that interval "
      "refined x%d (deg) | largest turn rate x depth | start / end angle (deg) | no contact |\n"
      "|---|---|---|---|---|---|---|---|\n",
      kRefine);
  for (const SweepResult& r : results)
    for (int m = 0; m < kMethods; ++m) {
      const Series& s = r.series[m];
      std::printf("| %s | %s | %.3f | %.4f | %.3f | %.3g | %.2f / %.2f | %d |\n", r.def.name,
                  kMethodLabels[m], s.maxStep * kDeg,
                  r.arc[static_cast<size_t>(std::max(s.maxStepAt, 0))], s.refined * kDeg,
                  s.maxRate * kDepth, angleBetween(s.n_B.front(), Vec3::UnitZ()) * kDeg,
                  angleBetween(s.n_B.back(), Vec3::UnitZ()) * kDeg, s.failures);
    }
  std::printf(
      "\nTest: the volume normal turns by at most %.0f / depth per unit distance and its largest "
      "turn "
      "shrinks > 20x under refinement; every point method jumps > 30 deg (after refinement) in "
      "some "
      "sweep.\n",
      kLipschitz);
  std::printf("Result: %s (%.2f s)\n\n", ok ? "PASS" : "FAIL", seconds);
  std::printf("{\"demo\":\"demo_normal_sweep\",\"pass\":%s,\"depth\":%.3g,\"samples\":%d",
              ok ? "true" : "false", kDepth, samples + 1);
  for (const SweepResult& r : results) {
    std::printf(",\"%s\":{", r.def.name);
    for (int m = 0; m < kMethods; ++m)
      std::printf("%s\"%s\":{\"max_turn_deg\":%.4f,\"refined_deg\":%.4f}", m ? "," : "",
                  kMethodNames[m], r.series[m].maxStep * kDeg, r.series[m].refined * kDeg);
    std::printf("}");
  }
  std::printf(",\"seconds\":%.3f}\n", seconds);
  return ok ? 0 : 1;
}
