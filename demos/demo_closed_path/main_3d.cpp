// The closed path test of Feng, Han & Owen (2012) in 3D: translation and rotation.
//
// A box B, turned so that one corner points down, moves over a fixed box A around a rectangle
// in (x, θ): x is the translation of B's centre along the world x axis, θ a rotation of B about
// the world y axis through its centre. The rectangle's four corners all lie in contact, so its
// legs (+x at θ = 0, +θ, -x at θ1, -θ) each do work. B's lowest corner slides over A's top
// face and its +x edge. Three laws act on B with the force and torque of the model, only the
// magnitude differs:
//   linear   F = S,         T = M        φ(V) = V       (library, linearPotential(1))
//   power    F = V S,       T = V M      φ(V) = V² / 2  (library, powerPotential(1, 2))
//   volume   F = V S / |S|, T = V M / |S|   |F| = V, no potential
// (S and M: B's area vector and moment of the overlap, taken by the library; the third law
// keeps the line of action and scales the magnitude to V.) The generalised work around the
// loop is ∮ F·dp + T·k dθ, with T about B's centre and k the rotation axis.
//
// Quadrature (path_quadrature.h): pieces between the events of the overlap's shape (a vertex of
// one body crossing a face plane of the other; an edge of one crossing an edge of the other),
// found as sign changes on each leg and bisected to round-off, and the chart grid; 8-point
// Gauss-Legendre per piece. On a translation leg V is a cubic per piece and the conservative
// work is exact; on a rotation leg it is analytic per piece and the rule converges far below
// round-off at the grid used (the half-grid change is printed).
#include <bullet_ext/contact.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "../common/gnuplot.h"
#include "path_quadrature.h"

namespace {

using namespace bullet_ext;

constexpr int kLaws = 3;
const char* const kLawNames[kLaws] = {"linear", "power", "volume"};
const char* const kLawLabels[kLaws] = {"F = S (phi = V)", "F = V S (phi = V^2/2)",
                                       "|F| = V (no potential)"};
const char* const kLawCells[kLaws] = {"F = S (phi = V)", "F = V S (phi = V^2/2)",
                                      "norm F = V (no potential)"};
constexpr double kTolerance = 1e-12;  // conservative: |W| / W+ below this
constexpr double kUnbalanced = 1e-3;  // non-conservative: |W| / W+ above this

Mat3 about(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// The scene: A fixed at X_WA; B at centre p and rotation about(k, θ) R_B0.
struct Scene {
  ConvexPolyhedron A = makeBox(Vec3(0.5, 1.0 / 3.0, 0.25), "A (fixed)");
  ConvexPolyhedron B = makeBox(Vec3(0.2, 1.0 / 6.0, 0.15), "B (moving)");
  Pose3 X_WA = Pose3(about(Vec3::UnitZ(), 0.1), Vec3(0.05, -0.02, 0.0));
  Mat3 R_B0 = about(Vec3(1.0, 2.0, 0.5), 0.7);
  Vec3 k = Vec3::UnitY();
  ContactDef linear, power;

  Scene() {
    linear.potential = linearPotential(1.0);
    power.potential = powerPotential(1.0, 2.0);
  }
  Pose3 X_WB(double x, double theta, const Vec3& base) const {
    return Pose3(about(k, theta) * R_B0, Vec3(base.x() + x, base.y(), base.z()));
  }
};

// The three wrenches on B at one pose (torques about B's centre).
struct Wrenches {
  bool active = false;
  double volume = 0.0, areaVector = 0.0;
  Vec3 F[kLaws], T[kLaws];
  double lawMismatch = 0.0;  // |(F, T)_power - V (F, T)_linear| relative: the two calls agree
};

Wrenches wrenchesAt(const Scene& sc, const Pose3& X_WB) {
  const Contact3 lin = computeContact3(sc.A, sc.X_WA, sc.B, X_WB, sc.linear);
  const Contact3 pow = computeContact3(sc.A, sc.X_WA, sc.B, X_WB, sc.power);
  Wrenches w;
  for (int i = 0; i < kLaws; ++i) w.F[i] = w.T[i] = Vec3::Zero();
  if (!pow.active || lin.areaVector <= 0.0) return w;
  w.active = true;
  w.volume = pow.volume;
  w.areaVector = lin.areaVector;
  w.F[0] = lin.force_on_B;
  w.T[0] = lin.torque_on_B;
  w.F[1] = pow.force_on_B;
  w.T[1] = pow.torque_on_B;
  w.F[2] = (pow.volume / lin.areaVector) * lin.force_on_B;
  w.T[2] = (pow.volume / lin.areaVector) * lin.torque_on_B;
  w.lawMismatch = ((pow.force_on_B - pow.volume * lin.force_on_B).norm() +
                   (pow.torque_on_B - pow.volume * lin.torque_on_B).norm()) /
                  pow.force_on_B.norm();
  return w;
}

// A leg: x and θ linear in s ∈ [0, 1].
struct Leg {
  double x0, x1, th0, th1;
  double x(double s) const { return x0 + s * (x1 - x0); }
  double theta(double s) const { return th0 + s * (th1 - th0); }
};

// The events of a leg: sign changes of the vertex-plane distances (both ways) and of the
// edge-edge coplanarity determinants.
std::vector<std::pair<Vec3, Vec3>> edgesOf(const ConvexPolyhedron& P) {
  std::vector<std::pair<int, int>> ids;
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* v = P.face(f);
    const int n = P.faceSize(f);
    for (int i = 0; i < n; ++i) {
      const int a = std::min(v[i], v[(i + 1) % n]), b = std::max(v[i], v[(i + 1) % n]);
      if (std::find(ids.begin(), ids.end(), std::make_pair(a, b)) == ids.end())
        ids.emplace_back(a, b);
    }
  }
  std::vector<std::pair<Vec3, Vec3>> out;
  for (const auto& e : ids)
    out.emplace_back(P.vertices[static_cast<size_t>(e.first)],
                     P.vertices[static_cast<size_t>(e.second)]);
  return out;
}

std::vector<double> legEvents(const Scene& sc, const Leg& leg, const Vec3& base, int samples) {
  std::vector<double> roots;
  const auto X = [&](double s) { return sc.X_WB(leg.x(s), leg.theta(s), base); };
  for (int f = 0; f < sc.A.numFaces(); ++f) {
    const Vec3 n = sc.X_WA.R * sc.A.planes[static_cast<size_t>(f)].n;
    const double d = sc.A.planes[static_cast<size_t>(f)].d + n.dot(sc.X_WA.p);
    for (const Vec3& v : sc.B.vertices)
      demos::appendSignChanges([&](double s) { return n.dot(X(s) * v) - d; }, samples, roots);
  }
  for (int g = 0; g < sc.B.numFaces(); ++g) {
    const Plane3& pl = sc.B.planes[static_cast<size_t>(g)];
    for (const Vec3& w_A : sc.A.vertices) {
      const Vec3 w = sc.X_WA * w_A;
      demos::appendSignChanges(
          [&](double s) {
            const Pose3 Xs = X(s);
            return (Xs.R * pl.n).dot(w - Xs.p) - pl.d;
          },
          samples, roots);
    }
  }
  const auto edgesA = edgesOf(sc.A), edgesB = edgesOf(sc.B);
  for (const auto& ea : edgesA) {
    const Vec3 a0 = sc.X_WA * ea.first, ua = sc.X_WA.R * (ea.second - ea.first);
    for (const auto& eb : edgesB)
      demos::appendSignChanges(
          [&](double s) {
            const Pose3 Xs = X(s);
            return (Xs * eb.first - a0).dot(ua.cross(Xs.R * (eb.second - eb.first)));
          },
          samples, roots);
  }
  return roots;
}

struct LegWork {
  double W[kLaws] = {0, 0, 0};
  double Wplus[kLaws] = {0, 0, 0};
  int events = 0, pieces = 0;
};

struct Row {
  double s, x, theta;
  Wrenches w;
  double dW[kLaws];  // integrand dW/ds
  double W[kLaws];   // cumulative work
};

// dW/ds = F·dp/ds + T·k dθ/ds for each law.
void integrand(const Scene& sc, const Leg& leg, const Wrenches& w, double* v) {
  const Vec3 dp = (leg.x1 - leg.x0) * Vec3::UnitX();
  const double dth = leg.th1 - leg.th0;
  for (int i = 0; i < kLaws; ++i) v[i] = w.F[i].dot(dp) + w.T[i].dot(sc.k) * dth;
}

// eventSamples = 0: the grid alone, without the events (to show what they are for).
LegWork legWork(const Scene& sc, const Leg& leg, const Vec3& base, int grid, int eventSamples,
                double legIndex, const double* W0, std::vector<Row>* rows, double* maxMismatch) {
  const std::vector<double> events =
      eventSamples > 0 ? legEvents(sc, leg, base, eventSamples) : std::vector<double>{};
  const std::vector<double> pts = demos::partition(grid, events);
  LegWork out;
  out.events = static_cast<int>(events.size());
  out.pieces = static_cast<int>(pts.size()) - 1;
  const auto rate = [&](double s, double* v) {
    const Wrenches w = wrenchesAt(sc, sc.X_WB(leg.x(s), leg.theta(s), base));
    *maxMismatch = std::max(*maxMismatch, w.lawMismatch);
    integrand(sc, leg, w, v);
  };
  const auto addRow = [&](double s) {
    if (!rows) return;
    Row r;
    r.s = legIndex + s;
    r.x = leg.x(s);
    r.theta = leg.theta(s);
    r.w = wrenchesAt(sc, sc.X_WB(r.x, r.theta, base));
    integrand(sc, leg, r.w, r.dW);
    for (int i = 0; i < kLaws; ++i) r.W[i] = (W0 ? W0[i] : 0.0) + out.W[i];
    rows->push_back(r);
  };
  demos::legWorkSums<kLaws>(pts, grid, rate, out.W, out.Wplus, addRow);
  return out;
}

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", x);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_closed_path_3d: the closed path test of Feng, Han & Owen (2012) with rotation.\n"
      "A box B (a corner pointing down) moves over a fixed box A around a rectangle in (x, "
      "theta):\n"
      "translation of its centre along x and rotation about the world y axis through its centre,\n"
      "all four corners in contact (its corner slides over A's top face and edge). Three laws "
      "give\n"
      "B's force and torque: F = S (phi = V), F = V S (phi = V^2/2) and |F| = V on the same line\n"
      "of action (no potential). The demo prints the generalised work (integral of F.dp + T.k\n"
      "dtheta) of each around the loop: the first two must vanish to the printed tolerance\n"
      "relative to their positive work, the third must not (exit status 1 otherwise).\n"
      "Writes DIR/demo_closed_path_3d.csv (per sample of the loop: x, theta, V, |S|, the work\n"
      "integrand dW/ds and the cumulative work of each law) and DIR/demo_closed_path_3d.png.\n"
      "Chart, left: dW/ds along the loop, each law scaled by its largest value (the signed area "
      "is\n"
      "the work); right: cumulative work / positive work: a conservative law ends at 0."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  app.add_option("--out-dir", outDir, "directory for the CSV and PNG files")->capture_default_str();
  app.add_flag("--no-png", noPng, "skip the gnuplot chart");
  app.add_flag("--quick", quick, "coarser grid and event search");
  // Bad arguments: CLI11's message, exit status 2 (--help: 0).
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const auto t0 = std::chrono::steady_clock::now();

  const Scene sc;
  const int grid = quick ? 100 : 1000;
  const int eventSamples = quick ? 200 : 1000;

  // B's height: its lowest vertex 0.04 below A's top (at θ = 0); y over A's middle.
  double lowB = 1e300;
  for (const Vec3& v : sc.B.vertices) lowB = std::min(lowB, (sc.R_B0 * v).z());
  double topA = -1e300, maxA = -1e300;
  for (const Vec3& v : sc.A.vertices) {
    topA = std::max(topA, (sc.X_WA * v).z());
    maxA = std::max(maxA, (sc.X_WA * v).x());
  }
  const double depth = 0.04;
  const Vec3 base(0.0, sc.X_WA.p.y() + 0.03, topA - depth - lowB);
  // The end of contact along +x at θ = 0, by a scan from over A's top face.
  double xEnd = -1e300;
  for (int i = 0; i <= 4000; ++i) {
    const double x = sc.X_WA.p.x() + (maxA + 0.6 - sc.X_WA.p.x()) * i / 4000.0;
    if (wrenchesAt(sc, sc.X_WB(x, 0.0, base)).active) xEnd = x;
  }
  const double xa = xEnd - 0.15, xb = xEnd - 0.03, th1 = 0.25;
  const Leg legs[4] = {
      {xa, xb, 0.0, 0.0}, {xb, xb, 0.0, th1}, {xb, xa, th1, th1}, {xa, xa, th1, 0.0}};
  for (const Leg& l : legs)
    if (!wrenchesAt(sc, sc.X_WB(l.x0, l.th0, base)).active) {
      std::cerr << "a corner of the loop is out of contact: the scene is wrong\n";
      return 1;
    }

  double maxMismatch = 0.0;
  std::vector<Row> rows;
  LegWork work[4];
  double W[kLaws] = {0, 0, 0}, Wplus[kLaws] = {0, 0, 0}, Whalf[kLaws] = {0, 0, 0},
         Wgrid[kLaws] = {0, 0, 0};
  int events = 0, pieces = 0;
  for (int l = 0; l < 4; ++l) {
    work[l] = legWork(sc, legs[l], base, grid, eventSamples, l, W, &rows, &maxMismatch);
    const LegWork half =
        legWork(sc, legs[l], base, grid / 2, eventSamples, l, nullptr, nullptr, &maxMismatch);
    const LegWork noEvents = legWork(sc, legs[l], base, grid, 0, l, nullptr, nullptr, &maxMismatch);
    events += work[l].events;
    pieces += work[l].pieces;
    for (int k = 0; k < kLaws; ++k) {
      W[k] += work[l].W[k];
      Wplus[k] += work[l].Wplus[k];
      Whalf[k] += half.W[k];
      Wgrid[k] += noEvents.W[k];
    }
  }
  int outOfContact = 0;
  double minV = 1e300, maxV = 0.0;
  for (const Row& r : rows) {
    if (!r.w.active) ++outOfContact;
    minV = std::min(minV, r.w.volume);
    maxV = std::max(maxV, r.w.volume);
  }

  double rel[kLaws];
  bool ok = true;
  for (int k = 0; k < kLaws; ++k) {
    rel[k] = std::abs(W[k]) / Wplus[k];
    ok = ok && (k < 2 ? rel[k] < kTolerance : rel[k] > kUnbalanced);
  }

  // CSV.
  // The output directory, created when missing.
  std::error_code dirError;
  std::filesystem::create_directories(outDir, dirError);
  const std::string csvPath = outDir + "/demo_closed_path_3d.csv";
  const std::string pngPath = outDir + "/demo_closed_path_3d.png";
  double maxdW[kLaws] = {0, 0, 0};
  for (const Row& r : rows)
    for (int k = 0; k < kLaws; ++k) maxdW[k] = std::max(maxdW[k], std::abs(r.dW[k]));
  {
    std::ofstream csv(csvPath);
    if (!csv) {
      std::cerr << "cannot write " << csvPath << "\n";
      return 1;
    }
    csv.precision(8);
    csv << "s,x_m,theta_rad,volume_m3,area_vector_m2,dWds_linear_J,dWds_power_J,dWds_volume_J,"
           "dWds_linear_scaled,dWds_power_scaled,dWds_volume_scaled,W_linear_J,W_power_J,W_volume_"
           "J,"
           "W_linear_scaled,W_power_scaled,W_volume_scaled\n";
    for (const Row& r : rows) {
      csv << r.s << "," << r.x << "," << r.theta << "," << r.w.volume << "," << r.w.areaVector;
      for (int k = 0; k < kLaws; ++k) csv << "," << r.dW[k];
      for (int k = 0; k < kLaws; ++k) csv << "," << r.dW[k] / maxdW[k];
      for (int k = 0; k < kLaws; ++k) csv << "," << r.W[k];
      for (int k = 0; k < kLaws; ++k) csv << "," << r.W[k] / Wplus[k];
      csv << "\n";
    }
  }

  if (!noPng) {
    std::string script =
        "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
        "set output '" +
        pngPath +
        "'\n"
        "set datafile separator ','\n"
        "set multiplot layout 1,2 title 'Closed loop in (x, theta) of a box over a box: "
        "generalised work of "
        "three laws (legs: +x, +theta, -x, -theta)'\n"
        "set grid\nset key top right box opaque\nset xtics 1\n"
        "set xlabel 'loop parameter s (one unit per leg)'\n"
        "set title 'Work integrand dW/ds = F.dx/ds + T.k dtheta/ds'\n"
        "set ylabel 'dW/ds / max|dW/ds| (each law scaled by its own maximum)'\n" +
        demos::plotColumns(csvPath, 9, {kLawLabels[0], kLawLabels[1], kLawLabels[2]}) +
        "set title 'Cumulative work around the loop'\nset key top right\n"
        "set ylabel 'cumulative work / positive work of the loop'\n" +
        demos::plotColumns(csvPath, 15,
                           {std::string(kLawLabels[0]) + ": end " + fmt(W[0] / Wplus[0]),
                            std::string(kLawLabels[1]) + ": end " + fmt(W[1] / Wplus[1]),
                            std::string(kLawLabels[2]) + ": end " + fmt(W[2] / Wplus[2])}) +
        "unset multiplot\n";
    if (!demos::runGnuplot(script)) return 1;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf(
      "# demo_closed_path_3d: generalised work of three laws around a loop in (x, theta)\n\n");
  std::printf(
      "Loop: x in [%.4f, %.4f] m (contact ends at x = %.4f for theta = 0), theta in [0, %.2f] rad "
      "about y; B's corner %.2f m deep at theta = 0; V from %.3e to %.3e m^3 on the chart grid "
      "(%d samples out of contact); %d events, %d pieces x 8 Gauss points.\n\n",
      xa, xb, xEnd, th1, depth, minV, maxV, outOfContact, events, pieces);
  std::printf(
      "| law | W (J) | positive work W+ (J) | abs(W)/W+ | half-grid change of W | W per leg (J) | "
      "without events: abs(W)/W+ | verdict |\n|---|---|---|---|---|---|---|---|\n");
  for (int k = 0; k < kLaws; ++k) {
    const bool lawOk = k < 2 ? rel[k] < kTolerance : rel[k] > kUnbalanced;
    std::printf("| %s | %.3e | %.6e | %.3e | %.1e | %.4e, %.4e, %.4e, %.4e | %.1e | %s |\n",
                kLawCells[k], W[k], Wplus[k], rel[k], std::abs(W[k] - Whalf[k]), work[0].W[k],
                work[1].W[k], work[2].W[k], work[3].W[k], std::abs(Wgrid[k]) / Wplus[k],
                lawOk ? (k < 2 ? "conservative" : "not conservative") : "FAIL");
  }
  std::printf("\nTest: abs(W)/W+ < %.0e for the two potentials, > %.0e for |F| = V.\n", kTolerance,
              kUnbalanced);
  std::printf("Library check: (F, T) of power = V (F, T) of linear to %.1e relative.\n",
              maxMismatch);
  std::printf("Result: %s (%.2f s)\n\n", ok ? "PASS" : "FAIL", seconds);
  std::printf("{\"demo\":\"demo_closed_path_3d\",\"pass\":%s,\"tolerance\":%.1e",
              ok ? "true" : "false", kTolerance);
  for (int k = 0; k < kLaws; ++k)
    std::printf(",\"%s\":{\"work\":%.6e,\"positive_work\":%.6e,\"relative\":%.6e}", kLawNames[k],
                W[k], Wplus[k], rel[k]);
  std::printf(",\"seconds\":%.3f}\n", seconds);
  return ok ? 0 : 1;
}
