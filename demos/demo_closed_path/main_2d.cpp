// The closed path test of Feng, Han & Owen (2012) Section 4.2 and Fig. 6, for two polygons.
//
// A convex quadrilateral B (the paper's body I) moves horizontally across a fixed convex
// pentagon A (body II): its lowest corner passes over A's top corner, from no contact (O)
// through corner/corner contact back to no contact (O'). The force on B has one direction, the
// direction of the area vector S_A of the overlap (n = S_A / |S_A|, Eq. 37), and three
// magnitudes:
//   linear   |F| = b_w = |S_A|      φ(A) = A        (library, linearPotential(1))
//   power    |F| = b_w A            φ(A) = A² / 2   (library, powerPotential(1, 2))
//   area     |F| = A                no potential    (A n from the library's normal)
// Work along O -> O'. Both ends are out of contact, so closing the path out of contact adds no
// work: W(O -> O') is the work around a closed path, zero for a conservative force. Since a
// force that depends on position only gives W(O -> O') = -W(O' -> O) along the same line,
// "forward and back" would be zero for any law; the demo therefore also runs a closed
// rectangle in (x, y) whose four corners all lie in contact, so that every leg does work and
// only the sum cancels.
//
// Quadrature (path_quadrature.h): the pieces between the events "a vertex crosses an edge line
// of the other polygon" (computed exactly: linear in the path parameter) and the chart grid,
// 8-point Gauss-Legendre on each. A translation makes A(s) quadratic per piece, so the work of
// the two conservative laws is exact up to round-off; the third law's integrand is smooth per
// piece and its error is estimated by halving the grid.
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
#include <vector>

#include "../common/gnuplot.h"
#include "path_quadrature.h"

namespace {

using namespace bullet_ext;

constexpr int kLaws = 3;
const char* const kLawNames[kLaws] = {"linear", "power", "area"};
const char* const kLawLabels[kLaws] = {"|F| = b_w (phi = A)", "|F| = b_w A (phi = A^2/2)",
                                       "|F| = A (no potential)"};
// The same for a markdown table cell (no bars).
const char* const kLawCells[kLaws] = {"F = b_w (phi = A)", "F = b_w A (phi = A^2/2)",
                                      "F = A (no potential)"};
constexpr double kTolerance = 1e-12;  // conservative: |W| / W+ below this
constexpr double kUnbalanced = 1e-3;  // non-conservative: |W| / W+ above this

// The scene: fixed A posed by X_WA, B at angle thetaB with its origin at p.
struct Scene {
  ConvexPolygon A = makePolygon(
      {{-0.45, -0.40}, {0.40, -0.35}, {0.42, 0.05}, {0.10, 0.30}, {-0.38, 0.12}}, "A (fixed)");
  ConvexPolygon B =
      makePolygon({{0.02, -0.27}, {0.31, 0.04}, {0.06, 0.33}, {-0.26, 0.03}}, "B (moving)");
  Pose2 X_WA = Pose2(0.07, Vec2(0.13, -0.21));
  double thetaB = 0.15;
  ContactDef linear, power;

  Scene() {
    linear.potential = linearPotential(1.0);
    power.potential = powerPotential(1.0, 2.0);
  }
  Pose2 X_WB(const Vec2& p) const { return Pose2(thetaB, p); }
};

// The three forces on B at one position, with the quantities they are made of.
struct Forces {
  bool active = false;
  double area = 0.0, width = 0.0;  // A and b_w = |S|
  Vec2 normal = Vec2::Zero();      // unit, along the force on B
  Vec2 F[kLaws] = {Vec2::Zero(), Vec2::Zero(), Vec2::Zero()};
  double lawMismatch = 0.0;  // |F_power - A F_linear| / |F_power|: the two calls agree
};

Forces forcesAt(const Scene& sc, const Vec2& p) {
  const Contact2 lin = computeContact2(sc.A, sc.X_WA, sc.B, sc.X_WB(p), sc.linear);
  const Contact2 pow = computeContact2(sc.A, sc.X_WA, sc.B, sc.X_WB(p), sc.power);
  Forces f;
  if (!pow.active || pow.areaVector <= 0.0) return f;
  f.active = true;
  f.area = pow.area;
  f.width = lin.areaVector;
  f.normal = lin.force_on_B / lin.force_on_B.norm();
  f.F[0] = lin.force_on_B;
  f.F[1] = pow.force_on_B;
  f.F[2] = pow.area * f.normal;
  f.lawMismatch = (pow.force_on_B - pow.area * lin.force_on_B).norm() / pow.force_on_B.norm();
  return f;
}

// The events of a straight leg p(s) = a + s (b - a): a vertex of B crossing an edge line of A,
// or a vertex of A crossing an edge line of B (both linear in s).
std::vector<double> legEvents(const Scene& sc, const Vec2& a, const Vec2& b) {
  std::vector<double> s;
  const Vec2 d = b - a;
  const Pose2 X_WB0 = sc.X_WB(a);
  for (int i = 0; i < sc.A.numVertices(); ++i) {
    const Vec2 n = sc.X_WA.R * sc.A.normals[i];
    const double off = sc.A.offsets[i] + n.dot(sc.X_WA.p);
    for (const Vec2& v : sc.B.vertices)
      if (std::abs(n.dot(d)) > 1e-300) s.push_back((off - n.dot(X_WB0 * v)) / n.dot(d));
  }
  for (int j = 0; j < sc.B.numVertices(); ++j) {
    const Vec2 m = X_WB0.R * sc.B.normals[j];
    const double off = sc.B.offsets[j] + m.dot(X_WB0.p);
    for (const Vec2& w : sc.A.vertices)
      if (std::abs(m.dot(d)) > 1e-300) s.push_back((m.dot(sc.X_WA * w) - off) / m.dot(d));
  }
  return s;
}

// One leg's work by the three laws, and its chart rows.
struct LegWork {
  double W[kLaws] = {0, 0, 0};
  double Wplus[kLaws] = {0, 0, 0};  // ∫ max(F·dp/ds, 0) ds
  int events = 0, pieces = 0;
};

struct Row {
  double s;  // path parameter (leg index + fraction)
  Vec2 p;
  Forces f;
  double W[kLaws];  // cumulative work up to s
};

// useEvents false: the grid alone, without the events (to show what they are for).
LegWork legWork(const Scene& sc, const Vec2& a, const Vec2& b, int grid, double legIndex,
                const double* W0, std::vector<Row>* rows, double* maxMismatch,
                bool useEvents = true) {
  const Vec2 d = b - a;
  const std::vector<double> events = useEvents ? legEvents(sc, a, b) : std::vector<double>{};
  const std::vector<double> pts = demos::partition(grid, events);
  LegWork out;
  for (double e : events) out.events += (e > 0.0 && e < 1.0) ? 1 : 0;
  out.pieces = static_cast<int>(pts.size()) - 1;
  const auto rate = [&](double s, double* v) {
    const Forces f = forcesAt(sc, a + s * d);
    *maxMismatch = std::max(*maxMismatch, f.lawMismatch);
    for (int k = 0; k < kLaws; ++k) v[k] = f.F[k].dot(d);
  };
  const auto addRow = [&](double s) {
    if (!rows) return;
    Row r;
    r.s = legIndex + s;
    r.p = a + s * d;
    r.f = forcesAt(sc, r.p);
    for (int k = 0; k < kLaws; ++k) r.W[k] = (W0 ? W0[k] : 0.0) + out.W[k];
    rows->push_back(r);
  };
  demos::legWorkSums<kLaws>(pts, grid, rate, out.W, out.Wplus, addRow);
  return out;
}

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6e", x);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_closed_path_2d: the closed path test of Feng, Han & Owen (2012), Section 4.2 / Fig. "
      "6.\n"
      "A polygon B moves horizontally across a fixed polygon A, corner over corner, from no "
      "contact\n"
      "(O) to no contact (O'). The force on B is along the overlap's area vector with magnitude\n"
      "b_w (phi = A), b_w*A (phi = A^2/2) or A (no potential). The demo prints the work of each\n"
      "over O -> O' (a closed path: its ends are out of contact) and around a rectangle in (x, y)\n"
      "with all four corners in contact. The first two must vanish to the printed tolerance\n"
      "relative to their positive work, the third must not (exit status 1 otherwise).\n"
      "Writes DIR/demo_closed_path_2d.csv (the pass O -> O': force x-components, area, b_w,\n"
      "normal), DIR/demo_closed_path_2d_loop.csv (the rectangle: integrand F.dp/ds and cumulative\n"
      "work per law) and DIR/demo_closed_path_2d.png. Chart, left: F_x along the pass, each law\n"
      "scaled by its largest |F_x| (the signed area under a curve is that law's work, as in the\n"
      "paper's Fig. 6); right: cumulative work around the rectangle, scaled by the positive work:\n"
      "a conservative law returns to 0 at the end of the loop."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  app.add_option("--out-dir", outDir, "directory for the CSV and PNG files")->capture_default_str();
  app.add_flag("--no-png", noPng, "skip the gnuplot chart");
  app.add_flag("--quick", quick,
               "coarser chart grid (the quadrature stays exact for the conservative laws)");
  // Bad arguments: CLI11's message, exit status 2 (--help: 0).
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const auto t0 = std::chrono::steady_clock::now();

  const Scene sc;
  const int grid = quick ? 200 : 2000;

  // The pass height: B's lowest vertex 0.05 below A's highest vertex (world).
  double topA = -1e300, lowB = 1e300, minA = 1e300, maxA = -1e300, minB = 1e300, maxB = -1e300;
  for (const Vec2& v : sc.A.vertices) {
    const Vec2 w = sc.X_WA * v;
    topA = std::max(topA, w.y());
    minA = std::min(minA, w.x());
    maxA = std::max(maxA, w.x());
  }
  for (const Vec2& v : sc.B.vertices) {
    const Vec2 w = sc.X_WB(Vec2::Zero()) * v;
    lowB = std::min(lowB, w.y());
    minB = std::min(minB, w.x());
    maxB = std::max(maxB, w.x());
  }
  const double depth = 0.05;
  const double y0 = topA - depth - lowB;
  // The contact interval along the pass, by a scan; O and O' lie 15 % of it outside.
  double xFirst = 1e300, xLast = -1e300;
  const double xs0 = minA - maxB - 0.01, xs1 = maxA - minB + 0.01;
  for (int i = 0; i <= 20000; ++i) {
    const double x = xs0 + (xs1 - xs0) * i / 20000.0;
    if (forcesAt(sc, Vec2(x, y0)).active) {
      xFirst = std::min(xFirst, x);
      xLast = std::max(xLast, x);
    }
  }
  if (xLast < xFirst) {
    std::cerr << "no contact along the pass: the scene is wrong\n";
    return 1;
  }
  const double span = xLast - xFirst;
  const Vec2 O(xFirst - 0.15 * span, y0), O2(xLast + 0.15 * span, y0);
  double maxMismatch = 0.0;
  if (forcesAt(sc, O).active || forcesAt(sc, O2).active) {
    std::cerr << "O or O' is in contact\n";
    return 1;
  }

  // The pass O -> O' (chart rows), and the same with half the grid (error estimate).
  std::vector<Row> passRows;
  const LegWork pass = legWork(sc, O, O2, grid, 0.0, nullptr, &passRows, &maxMismatch);
  const LegWork passHalf = legWork(sc, O, O2, grid / 2, 0.0, nullptr, nullptr, &maxMismatch);
  const LegWork passGrid = legWork(sc, O, O2, grid, 0.0, nullptr, nullptr, &maxMismatch, false);

  // The rectangle: x over the middle half of the contact interval, y from 0.07 to 0.03 deep.
  const double xm = 0.5 * (xFirst + xLast);
  const Vec2 c[4] = {{xm - 0.25 * span, topA - 0.07 - lowB},
                     {xm + 0.25 * span, topA - 0.07 - lowB},
                     {xm + 0.25 * span, topA - 0.03 - lowB},
                     {xm - 0.25 * span, topA - 0.03 - lowB}};
  for (const Vec2& q : c)
    if (!forcesAt(sc, q).active) {
      std::cerr << "a corner of the rectangle is out of contact: the scene is wrong\n";
      return 1;
    }
  std::vector<Row> loopRows;
  LegWork legs[4];
  double loopW[kLaws] = {0, 0, 0}, loopWplus[kLaws] = {0, 0, 0}, loopHalfW[kLaws] = {0, 0, 0};
  int loopEvents = 0;
  for (int l = 0; l < 4; ++l) {
    legs[l] = legWork(sc, c[l], c[(l + 1) % 4], grid, l, loopW, &loopRows, &maxMismatch);
    const LegWork half =
        legWork(sc, c[l], c[(l + 1) % 4], grid / 2, l, nullptr, nullptr, &maxMismatch);
    loopEvents += legs[l].events;
    for (int k = 0; k < kLaws; ++k) {
      loopW[k] += legs[l].W[k];
      loopWplus[k] += legs[l].Wplus[k];
      loopHalfW[k] += half.W[k];
    }
  }

  // The verdicts.
  double rel[kLaws], relLoop[kLaws];
  bool ok = true;
  for (int k = 0; k < kLaws; ++k) {
    rel[k] = std::abs(pass.W[k]) / pass.Wplus[k];
    relLoop[k] = std::abs(loopW[k]) / loopWplus[k];
    if (k < 2)
      ok = ok && rel[k] < kTolerance && relLoop[k] < kTolerance;
    else
      ok = ok && rel[k] > kUnbalanced && relLoop[k] > kUnbalanced;
  }

  // CSV files.
  // The output directory, created when missing.
  std::error_code dirError;
  std::filesystem::create_directories(outDir, dirError);
  const std::string csvPath = outDir + "/demo_closed_path_2d.csv";
  const std::string loopPath = outDir + "/demo_closed_path_2d_loop.csv";
  const std::string pngPath = outDir + "/demo_closed_path_2d.png";
  double maxFx[kLaws] = {0, 0, 0};
  for (const Row& r : passRows)
    for (int k = 0; k < kLaws; ++k) maxFx[k] = std::max(maxFx[k], std::abs(r.f.F[k].x()));
  {
    std::ofstream csv(csvPath);
    if (!csv) {
      std::cerr << "cannot write " << csvPath << "\n";
      return 1;
    }
    csv.precision(8);
    csv << "x_m,area_m2,width_bw_m,normal_x,normal_y,Fx_linear_N,Fx_power_N,Fx_area_N,"
           "Fx_linear_scaled,Fx_power_scaled,Fx_area_scaled,W_linear_J,W_power_J,W_area_J\n";
    for (const Row& r : passRows) {
      csv << r.p.x() << "," << r.f.area << "," << r.f.width << "," << r.f.normal.x() << ","
          << r.f.normal.y();
      for (int k = 0; k < kLaws; ++k) csv << "," << r.f.F[k].x();
      for (int k = 0; k < kLaws; ++k) csv << "," << r.f.F[k].x() / maxFx[k];
      for (int k = 0; k < kLaws; ++k) csv << "," << r.W[k];
      csv << "\n";
    }
  }
  {
    std::ofstream csv(loopPath);
    if (!csv) {
      std::cerr << "cannot write " << loopPath << "\n";
      return 1;
    }
    csv.precision(8);
    csv << "s,x_m,y_m,area_m2,W_linear_J,W_power_J,W_area_J,W_linear_scaled,W_power_scaled,"
           "W_area_scaled\n";
    // Every 4th row (the chart needs no more; the work comes from the full quadrature).
    for (size_t i = 0; i < loopRows.size(); ++i) {
      if (i % 4 != 0 && i + 1 != loopRows.size()) continue;
      const Row& r = loopRows[i];
      csv << r.s << "," << r.p.x() << "," << r.p.y() << "," << r.f.area;
      for (int k = 0; k < kLaws; ++k) csv << "," << r.W[k];
      for (int k = 0; k < kLaws; ++k) csv << "," << r.W[k] / loopWplus[k];
      csv << "\n";
    }
  }

  // Chart.
  if (!noPng) {
    std::string script =
        "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
        "set output '" +
        pngPath +
        "'\n"
        "set datafile separator ','\n"
        "set multiplot layout 1,2 title 'Closed path test (Feng, Han & Owen 2012, Sec. 4.2): one "
        "normal, three "
        "force magnitudes'\n"
        "set grid\nset key top left box opaque\n"
        "set title \"Pass O -> O' at 0.05 m depth: F_x on the moving body\"\n"
        "set xlabel 'x of the moving body (m)'\n"
        "set ylabel 'F_x / max|F_x| (each law scaled by its own maximum)'\n"
        "set yrange [-1.15:1.45]\n" +
        demos::plotColumns(csvPath, 9,
                           {std::string(kLawLabels[0]) + ": W(O->O') = " + fmt(pass.W[0]) + " J",
                            std::string(kLawLabels[1]) + ": W = " + fmt(pass.W[1]) + " J",
                            std::string(kLawLabels[2]) + ": W = " + fmt(pass.W[2]) + " J"}) +
        "set title 'Rectangle in (x, y), corners in contact: cumulative work'\n"
        "set xlabel 'path parameter s (one unit per leg: +x, +y, -x, -y)'\n"
        "set ylabel 'cumulative work / positive work of the loop'\n"
        "set yrange [*:*]\nset xtics 1\n" +
        demos::plotColumns(loopPath, 8,
                           {std::string(kLawLabels[0]) + ": end " + fmt(loopW[0] / loopWplus[0]),
                            std::string(kLawLabels[1]) + ": end " + fmt(loopW[1] / loopWplus[1]),
                            std::string(kLawLabels[2]) + ": end " + fmt(loopW[2] / loopWplus[2])}) +
        "unset multiplot\n";
    if (!demos::runGnuplot(script)) return 1;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // Summary.
  std::printf(
      "# demo_closed_path_2d: work of three force laws around closed paths (paper Sec. 4.2)\n\n");
  std::printf(
      "Pass O -> O': x from %.4f to %.4f m at y = %.4f m (B's corner %.2f m below A's corner); "
      "contact over x in [%.4f, %.4f]; %d events, %d pieces x 8 Gauss points.\n",
      O.x(), O2.x(), y0, depth, xFirst, xLast, pass.events, pass.pieces);
  std::printf(
      "Rectangle: x in [%.4f, %.4f] m, y in [%.4f, %.4f] m, all corners in contact; %d events.\n\n",
      c[0].x(), c[1].x(), c[0].y(), c[2].y(), loopEvents);
  std::printf(
      "| force magnitude | W(O->O') (J) | positive work W+ (J) | abs(W)/W+ | half-grid change of W "
      "| "
      "without events: abs(W)/W+ | loop W (J) | loop W+ (J) | loop abs(W)/W+ | verdict |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  for (int k = 0; k < kLaws; ++k) {
    const bool lawOk = k < 2 ? (rel[k] < kTolerance && relLoop[k] < kTolerance)
                             : (rel[k] > kUnbalanced && relLoop[k] > kUnbalanced);
    std::printf("| %s | %.3e | %.6e | %.3e | %.1e | %.1e | %.3e | %.6e | %.3e | %s |\n",
                kLawCells[k], pass.W[k], pass.Wplus[k], rel[k], std::abs(pass.W[k] - passHalf.W[k]),
                std::abs(passGrid.W[k]) / pass.Wplus[k], loopW[k], loopWplus[k], relLoop[k],
                lawOk ? (k < 2 ? "conservative" : "not conservative") : "FAIL");
  }
  std::printf(
      "\nTest: abs(W)/W+ < %.0e for the two potentials, > %.0e for |F| = A. Loop legs' work "
      "(linear law): %.4e, %.4e, %.4e, %.4e J.\n",
      kTolerance, kUnbalanced, legs[0].W[0], legs[1].W[0], legs[2].W[0], legs[3].W[0]);
  std::printf(
      "Library check: norm(F_power - A F_linear) / norm(F_power) <= %.1e over all evaluations.\n",
      maxMismatch);
  std::printf("Result: %s (%.2f s)\n\n", ok ? "PASS" : "FAIL", seconds);
  std::printf("{\"demo\":\"demo_closed_path_2d\",\"pass\":%s,\"tolerance\":%.1e",
              ok ? "true" : "false", kTolerance);
  for (int k = 0; k < kLaws; ++k)
    std::printf(
        ",\"%s\":{\"work\":%.6e,\"positive_work\":%.6e,\"relative\":%.6e,\"loop_work\":%.6e,"
        "\"loop_relative\":%.6e}",
        kLawNames[k], pass.W[k], pass.Wplus[k], rel[k], loopW[k], relLoop[k]);
  std::printf(",\"seconds\":%.3f}\n", seconds);
  return ok ? 0 : 1;
}
