// Force error of tessellated smooth shapes against the exact shapes, against the cost of a
// contact, at several resolutions.
//
// Cases (linear potential unless --potential says otherwise; kn cancels in relative errors):
//   sphere-plane       a sphere of radius R pressed δ into a plane, random orientations of its
//                      polyhedron; exact force kn π a², a² = 2Rδ - δ² (power potentials use
//                      the cap volume π δ² (R - δ/3)).
//   sphere-plane-patch the same with a polyhedron refined about the contact direction
//                      (patch half angle 3a/R, coarse tolerance 0.05), contact off the patch
//                      centre by up to a/R.
//   cylinder-face      a cylinder's flat face pressed δ into a plane: exact force kn π R².
//   cylinder-parallel  two cylinders (radius R, half lengths h and 0.8h), parallel axes,
//                      overlap depth δ: exact |S_B| = 2 sqrt(R δ - δ²/4) · 1.6h.
//   cylinder-crossed   the same with perpendicular axes: exact |S_B| is the area of
//                      {(x, y): sqrt(R²-x²) + sqrt(R²-y²) > 2R - δ}, by quadrature.
//   cylinder-*-patch   both cylinders refined about the contact direction (coarse tolerance
//                      0.02, patch half angle 3a/R, a = sqrt(R δ)), each patch off the
//                      contact by up to a/R.
//   box-box            two boxes (2R × 2R × 2h) face to face at depth δ: the cost reference.
// Each cylinder pair is measured at random spins of both bodies about their own axes.
// Cost = the time of computeOverlap3 (computeOverlapHalfspace3 for planes) plus
// contactFromOverlap per call, the median over the orientations of the mean over repeats.
#include <bullet_ext/contact.h>
#include <bullet_ext/tessellation.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>

#include "../common/gnuplot.h"

namespace {

using namespace bullet_ext;
constexpr double kPi = 3.14159265358979323846;

Mat3 randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

Mat3 about(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

struct Row {
  std::string name, placement;
  int segments = 0, faces = 0, vertices = 0;
  double tolerance = 0, hOverA = 0, errMax = 0, errRms = 0, costUs = 0;
};

// Errors over orientations, and the time per call of each orientation (the cost reported is
// their median: the machine is shared, and a median ignores the orientations that were
// preempted).
struct Stats {
  double worst = 0, sumSq = 0;
  int count = 0;
  std::vector<double> perCall;
  void add(double err) {
    worst = std::max(worst, std::abs(err));
    sumSq += err * err;
    ++count;
  }
  void time(double seconds, int calls) { perCall.push_back(seconds / calls); }
  double medianSeconds() const {
    if (perCall.empty()) return 0.0;
    std::vector<double> t = perCall;
    std::nth_element(t.begin(), t.begin() + static_cast<long>(t.size() / 2), t.end());
    return t[t.size() / 2];
  }
};

// Pair contact (A at X_WA, B at X_WB): force magnitude, timing `repeats` evaluations.
double pairForce(const ConvexPolyhedron& A, const Pose3& X_WA, const ConvexPolyhedron& B,
                 const Pose3& X_WB, const ContactDef& def, int repeats, Stats& st) {
  const Pose3 X_AB = relativePose(X_WA, X_WB);
  const OverlapQuery3 q = overlapQuery3(def);
  double f = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r) {
    const Overlap3 o = computeOverlap3(A, B, X_AB, q);
    f += contactFromOverlap(o, X_WA, X_WB.p, def).force_on_A.norm();
  }
  st.time(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), repeats);
  return f / repeats;
}

// A on the half-space z ≤ 0 of the world.
double planeForce(const ConvexPolyhedron& A, const Pose3& X_WA, const ContactDef& def, int repeats,
                  Stats& st) {
  Plane3 floor_A;
  floor_A.n = X_WA.R.transpose() * Vec3::UnitZ();
  floor_A.d = -Vec3::UnitZ().dot(X_WA.p);
  const OverlapQuery3 q = overlapQuery3(def);
  double f = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r) {
    const Overlap3 o = computeOverlapHalfspace3(A, floor_A, q);
    f += contactFromOverlap(o, X_WA, Vec3::Zero(), def).force_on_A.norm();
  }
  st.time(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), repeats);
  return f / repeats;
}

// φ'(V)|S| for the exact shapes.
double exactForce(const Potential& p, double volume, double area) {
  return p.derivative(volume) * area;
}

// Area of {(x, y): sqrt(R²-x²) + sqrt(R²-y²) > d}, crossed cylinders at centre distance d.
double crossedArea(double R, double d) {
  const double xmax = std::sqrt(R * R - (d - R) * (d - R));
  const int n = 20000;
  double sum = 0;
  // x = xmax sin t removes the square-root end singularity.
  for (int i = 0; i < n; ++i) {
    const double t = (i + 0.5) / n * kPi / 2;
    const double x = xmax * std::sin(t);
    const double z = d - std::sqrt(R * R - x * x);
    sum += 2 * std::sqrt(std::max(0.0, R * R - z * z)) * xmax * std::cos(t);
  }
  return 2 * sum * (kPi / 2) / n;
}

// Volume of the crossed-cylinder overlap: ∫∫ (sqrt(R²-x²) + sqrt(R²-y²) - d)+ dx dy.
double crossedVolume(double R, double d) {
  const double xmax = std::sqrt(R * R - (d - R) * (d - R));
  const int n = 1500;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double x = -xmax + (i + 0.5) * 2 * xmax / n;
    for (int j = 0; j < n; ++j) {
      const double y = -xmax + (j + 0.5) * 2 * xmax / n;
      sum += std::max(0.0, std::sqrt(std::max(0.0, R * R - x * x)) +
                               std::sqrt(std::max(0.0, R * R - y * y)) - d);
    }
  }
  return sum * (2 * xmax / n) * (2 * xmax / n);
}

// Lens of two parallel circles of radius R at distance d (area).
double lensArea(double R, double d) {
  return 2 * R * R * std::acos(d / (2 * R)) - 0.5 * d * std::sqrt(4 * R * R - d * d);
}

const char* placementName(VertexPlacement p) {
  return p == VertexPlacement::Inscribed ? "inscribed" : "volume";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Force error of tessellated spheres and cylinders against the exact shapes, and the cost per "
      "contact.\n"
      "Writes CSV "
      "(case,placement,segments,faces,vertices,tolerance,h_over_a,err_max,err_rms,cost_us)\n"
      "and, with --png, a gnuplot chart of the worst force error against the cost."};
  std::string csvPath = "tessellation_convergence.csv", pngPath, potentialName = "linear";
  double depth = 0.01;
  int orientations = 48, repeats = 20;
  bool study = false;
  app.add_option("--out", csvPath, "CSV output path")->capture_default_str();
  app.add_option("--png", pngPath, "PNG chart path (runs gnuplot)");
  app.add_option("--depth", depth, "overlap depth relative to the radius")
      ->capture_default_str()
      ->check(CLI::Range(1e-4, 0.3));
  app.add_option("--orientations", orientations, "random orientations per resolution")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--repeats", repeats, "timed repeats per orientation")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--potential", potentialName, "linear | hertz | power (m = 2)")
      ->capture_default_str();
  app.add_flag(
      "--study", study,
      "also print the sphere-plane error against h/a at several depths (the automatic rule)");
  CLI11_PARSE(app, argc, argv);

  Potential potential;
  try {
    const PotentialModel model = parsePotentialModel(potentialName, "--potential");
    potential = model == PotentialModel::Linear  ? linearPotential(1e6)
                : model == PotentialModel::Hertz ? hertzPotential(1e6)
                                                 : powerPotential(1e6, 2.0);
  } catch (const InvalidInput& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
  ContactDef def = defaultContactDef();
  def.potential = potential;

  const double R = 0.1, h = 0.15;
  std::vector<Row> rows;
  std::mt19937 rng(7);
  const int segmentList[] = {8, 12, 16, 20, 24, 32, 40, 48, 64, 96, 128, 192, 256};
  const VertexPlacement placements[] = {VertexPlacement::Inscribed,
                                        VertexPlacement::VolumePreserving};

  auto finish = [&](Row row, const Tessellation& t, const Stats& st) {
    row.segments = t.segments;
    row.faces = t.polyhedron.numFaces();
    row.vertices = t.polyhedron.numVertices();
    row.tolerance = t.tolerance;
    row.errMax = st.worst;
    row.errRms = std::sqrt(st.sumSq / std::max(1, st.count));
    row.costUs = 1e6 * st.medianSeconds();
    rows.push_back(row);
  };

  // Sphere on a plane, uniform grids, at depth δ (and at several depths with --study).
  auto spherePlane = [&](double rel, int n, VertexPlacement pl, Row& row,
                         Stats& st) -> Tessellation {
    const Tessellation t = tessellateWithSegments(sphereShape(R), n, pl);
    const double d = rel * R;
    const double a2 = 2 * R * d - d * d;
    const double exact = exactForce(potential, kPi * d * d * (R - d / 3), kPi * a2);
    for (int i = 0; i < orientations; ++i) {
      const Pose3 X_WA(randomRotation(rng), Vec3(0, 0, R - d));
      st.add(planeForce(t.polyhedron, X_WA, def, repeats, st) / exact - 1);
    }
    row.hOverA = 2 * kPi * R / n / std::sqrt(a2);
    return t;
  };
  for (VertexPlacement pl : placements) {
    for (int n : segmentList) {
      Row row{"sphere-plane", placementName(pl)};
      Stats st;
      try {
        const Tessellation t = spherePlane(depth, n, pl, row, st);
        finish(row, t, st);
      } catch (const InvalidInput&) {
        break;  // beyond the capacity
      }
    }
  }
  if (study) {
    std::printf("# sphere-plane study: worst / rms force error over %d orientations\n",
                orientations);
    std::printf("%-10s %8s %4s %8s %10s %10s %10s %8s\n", "placement", "depth/R", "n", "h/a",
                "err_max", "err_rms", "tolerance", "tol/dep");
    for (VertexPlacement pl : placements) {
      for (double rel : {0.003, 0.01, 0.03, 0.1, 0.2}) {
        for (int n : segmentList) {
          Row row{"study", placementName(pl)};
          Stats st;
          Tessellation t;
          try {
            t = spherePlane(rel, n, pl, row, st);
          } catch (const InvalidInput&) {
            break;
          }
          std::printf("%-10s %8.3g %4d %8.3f %10.3e %10.3e %10.3e %8.4f\n", placementName(pl), rel,
                      n, row.hOverA, st.worst, std::sqrt(st.sumSq / st.count), t.tolerance,
                      t.tolerance / rel);
        }
      }
    }
  }

  // Sphere on a plane with a refined patch about the contact direction.
  {
    const double d = depth * R;
    const double a2 = 2 * R * d - d * d, a = std::sqrt(a2);
    const double exact = exactForce(potential, kPi * d * d * (R - d / 3), kPi * a2);
    for (VertexPlacement pl : placements)
      for (double fineTol : {4e-3, 2e-3, 1.4e-3, 1e-3}) {
        Row row{"sphere-plane-patch", placementName(pl)};
        Stats st;
        try {
          TessellationDef coarse = defaultTessellationDef();
          coarse.tolerance = 0.05;
          coarse.placement = pl;
          RefinementDef patch = defaultRefinementDef();
          patch.tolerance = fineTol;
          patch.halfAngle = 3 * a / R;
          Tessellation t;
          for (int i = 0; i < orientations; ++i) {
            // A patch about a random body direction; the contact off its centre by up to a/R.
            const Mat3 Rot = randomRotation(rng);
            const Vec3 down_A = Rot.transpose() * -Vec3::UnitZ();
            const Vec3 side = down_A.unitOrthogonal();
            std::uniform_real_distribution<double> u(0, 1);
            patch.direction = about(side, u(rng) * a / R) * down_A;
            patch.direction = about(down_A, 2 * kPi * u(rng)) * patch.direction;
            t = tessellateRefined(sphereShape(R), coarse, patch);
            st.add(planeForce(t.polyhedron, Pose3(Rot, Vec3(0, 0, R - d)), def, repeats, st) /
                       exact -
                   1);
          }
          // h/a of the patch: the fine facet over the patch radius.
          row.hOverA = 2 * kPi * R / t.patchSegments / a;
          finish(row, t, st);
          rows.back().tolerance = t.patchTolerance;
        } catch (const InvalidInput& e) {
          std::fprintf(stderr, "patch tolerance %g: %s\n", fineTol, e.what());
        }
      }
  }

  // Cylinder flat face on a plane (the face polygon's area against π R²).
  for (VertexPlacement pl : placements) {
    for (int n : segmentList) {
      Row row{"cylinder-face", placementName(pl)};
      Stats st;
      try {
        const Tessellation t = tessellateWithSegments(cylinderShape(R, h), n, pl);
        const double d = depth * R;
        const double exact = exactForce(potential, kPi * R * R * d, kPi * R * R);
        for (int i = 0; i < orientations; ++i) {
          std::uniform_real_distribution<double> u(0, 2 * kPi);
          const Pose3 X_WA(about(Vec3::UnitZ(), u(rng)), Vec3(0, 0, h - d));
          st.add(planeForce(t.polyhedron, X_WA, def, repeats, st) / exact - 1);
        }
        row.hOverA = 2 * kPi * R / n / R;
        finish(row, t, st);
      } catch (const InvalidInput&) {
        break;
      }
    }
  }

  // Cylinder pairs: parallel (side by side) and crossed, random spins about their axes.
  for (int crossed = 0; crossed < 2; ++crossed) {
    for (VertexPlacement pl : placements) {
      for (int n : segmentList) {
        Row row{crossed ? "cylinder-crossed" : "cylinder-parallel", placementName(pl)};
        Stats st;
        try {
          const Tessellation tA = tessellateWithSegments(cylinderShape(R, h), n, pl);
          const Tessellation tB = tessellateWithSegments(cylinderShape(R, 0.8 * h), n, pl);
          const double d = depth * R, D = 2 * R - d;
          double exact;
          if (crossed) {
            exact = exactForce(potential, potential.needsVolume() ? crossedVolume(R, D) : 0.0,
                               crossedArea(R, D));
          } else {
            const double c = 2 * std::sqrt(R * d - d * d / 4);
            exact = exactForce(potential, lensArea(R, D) * 1.6 * h, c * 1.6 * h);
          }
          // A's axis along x, B's along x (parallel) or y (crossed), B above A.
          const Mat3 toX = about(Vec3::UnitY(), kPi / 2);
          const Mat3 toY = about(Vec3::UnitX(), -kPi / 2);
          for (int i = 0; i < orientations; ++i) {
            std::uniform_real_distribution<double> u(0, 2 * kPi);
            const Pose3 X_WA(toX * about(Vec3::UnitZ(), u(rng)), Vec3::Zero());
            const Pose3 X_WB((crossed ? toY : toX) * about(Vec3::UnitZ(), u(rng)), Vec3(0, 0, D));
            st.add(pairForce(tA.polyhedron, X_WA, tB.polyhedron, X_WB, def, repeats, st) / exact -
                   1);
          }
          row.hOverA = 2 * kPi * R / n / std::sqrt(R * d);
          finish(row, tA, st);
        } catch (const InvalidInput&) {
          break;
        }
      }
    }
  }

  // Cylinder pairs with patches: coarse 0.02, finer azimuths within 3 patch half widths a of
  // the contact direction (the direction to the other body, in each body's frame), each
  // patch centred off the contact by up to a.
  for (int crossed = 0; crossed < 2; ++crossed) {
    for (double fineTol : {4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5}) {
      Row row{crossed ? "cylinder-crossed-patch" : "cylinder-parallel-patch", "volume"};
      Stats st;
      try {
        const double d = depth * R, D = 2 * R - d;
        double exact;
        if (crossed) {
          exact = exactForce(potential, potential.needsVolume() ? crossedVolume(R, D) : 0.0,
                             crossedArea(R, D));
        } else {
          exact = exactForce(potential, lensArea(R, D) * 1.6 * h,
                             2 * std::sqrt(R * d - d * d / 4) * 1.6 * h);
        }
        const Mat3 toX = about(Vec3::UnitY(), kPi / 2);
        const Mat3 toY = about(Vec3::UnitX(), -kPi / 2);
        TessellationDef coarse = defaultTessellationDef();
        coarse.tolerance = 0.02;
        RefinementDef patch = defaultRefinementDef();
        patch.tolerance = fineTol;
        patch.halfAngle = 3 * std::sqrt(R * d) / R;
        Tessellation tA;
        for (int i = 0; i < orientations; ++i) {
          std::uniform_real_distribution<double> u(0, 2 * kPi);
          const Pose3 X_WA(toX * about(Vec3::UnitZ(), u(rng)), Vec3::Zero());
          const Pose3 X_WB((crossed ? toY : toX) * about(Vec3::UnitZ(), u(rng)), Vec3(0, 0, D));
          // Each patch centred off the contact by up to ±a/R about the body's axis.
          std::uniform_real_distribution<double> off(-1, 1);
          const double aR = std::sqrt(R * d) / R;
          patch.direction =
              about(Vec3::UnitZ(), off(rng) * aR) * (X_WA.R.transpose() * Vec3::UnitZ());
          tA = tessellateRefined(cylinderShape(R, h), coarse, patch);
          patch.direction =
              about(Vec3::UnitZ(), off(rng) * aR) * (X_WB.R.transpose() * -Vec3::UnitZ());
          const Tessellation tB = tessellateRefined(cylinderShape(R, 0.8 * h), coarse, patch);
          st.add(pairForce(tA.polyhedron, X_WA, tB.polyhedron, X_WB, def, repeats, st) / exact - 1);
        }
        row.hOverA = 2 * kPi * R / tA.patchSegments / std::sqrt(R * d);
        finish(row, tA, st);
        rows.back().tolerance = tA.patchTolerance;
      } catch (const InvalidInput& e) {
        std::fprintf(stderr, "cylinder patch tolerance %g: %s\n", fineTol, e.what());
      }
    }
  }

  // Box-box reference: the same size and depth, face to face, small random offsets and twist.
  double boxCost = 0;
  {
    const ConvexPolyhedron A = makeBox(Vec3(R, R, h)), B = makeBox(Vec3(R, R, 0.8 * h));
    Stats st;
    std::uniform_real_distribution<double> u(-0.2, 0.2);
    for (int i = 0; i < orientations; ++i) {
      const Pose3 X_WA(Mat3::Identity(), Vec3::Zero());
      const Pose3 X_WB(about(Vec3::UnitZ(), u(rng)),
                       Vec3(u(rng) * R, u(rng) * R, h + 0.8 * h - depth * R));
      pairForce(A, X_WA, B, X_WB, def, repeats, st);
    }
    boxCost = 1e6 * st.medianSeconds();
    Row row{"box-box", "-"};
    row.segments = 4;
    row.faces = 6;
    row.vertices = 8;
    row.costUs = boxCost;
    rows.push_back(row);
  }

  std::ofstream csv(csvPath);
  if (!csv) {
    std::cerr << "cannot write " << csvPath << "\n";
    return 2;
  }
  csv << "case,placement,segments,faces,vertices,tolerance,h_over_a,err_max,err_rms,cost_us\n";
  std::printf("# potential %s, depth %g R, R = %g m, %d orientations x %d repeats\n",
              potentialName.c_str(), depth, R, orientations, repeats);
  std::printf("%-18s %-9s %5s %5s %5s %10s %7s %10s %10s %9s %7s\n", "case", "placement", "segs",
              "faces", "verts", "tolerance", "h/a", "err_max", "err_rms", "cost_us", "x_box");
  for (const Row& r : rows) {
    csv << r.name << "," << r.placement << "," << r.segments << "," << r.faces << "," << r.vertices
        << "," << r.tolerance << "," << r.hOverA << "," << r.errMax << "," << r.errRms << ","
        << r.costUs << "\n";
    std::printf("%-18s %-9s %5d %5d %5d %10.3e %7.3f %10.3e %10.3e %9.3f %7.2f\n", r.name.c_str(),
                r.placement.c_str(), r.segments, r.faces, r.vertices, r.tolerance, r.hOverA,
                r.errMax, r.errRms, r.costUs, r.costUs / boxCost);
  }
  // The coarsest cylinder-pair resolution at 1 % worst force error, against box-box.
  for (const char* name : {"cylinder-parallel", "cylinder-crossed", "cylinder-parallel-patch",
                           "cylinder-crossed-patch"}) {
    for (const char* pl : {"inscribed", "volume"}) {
      // The first resolution from which every finer one stays within 1 %.
      const Row* best = nullptr;
      for (const Row& r : rows) {
        if (r.name != name || r.placement != pl) continue;
        if (r.errMax > 0.01)
          best = nullptr;
        else if (!best)
          best = &r;
      }
      if (best) {
        std::printf(
            "1%% force error: %s %s at %d segments (%d faces): %.3f us = %.2f x box-box (%.3f "
            "us)\n",
            name, pl, best->segments, best->faces, best->costUs, best->costUs / boxCost, boxCost);
      } else {
        std::printf("1%% force error: %s %s not reached within the capacity\n", name, pl);
      }
    }
  }
  csv.close();
  if (!pngPath.empty()) {
    // One curve per case and placement with a finite error (box-box and exact rows have none):
    // a colour per case, solid for volume preserving, dashed for inscribed.
    std::vector<std::string> cases, keys;
    std::string plots;
    for (const Row& r : rows) {
      if (!(r.errMax > 1e-12)) continue;
      const std::string key = r.name + ":" + r.placement;
      if (std::find(keys.begin(), keys.end(), key) != keys.end()) continue;
      keys.push_back(key);
      if (std::find(cases.begin(), cases.end(), r.name) == cases.end()) cases.push_back(r.name);
      const long colour = std::find(cases.begin(), cases.end(), r.name) - cases.begin() + 1;
      plots += std::string(plots.empty() ? "" : ", ") + "'" + csvPath +
               "' using 10:(strcol(1) eq '" + r.name + "' && strcol(2) eq '" + r.placement +
               "' && $8 > 1e-12 ? $8 : 1/0) with linespoints lw 2 lc " + std::to_string(colour) +
               " dt " + (r.placement == "volume" ? "1" : "2") + " pt 7 title '" + r.name + " " +
               r.placement + "'";
    }
    char depthText[32];
    std::snprintf(depthText, sizeof depthText, "%g", depth);
    const std::string script =
        "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
        "set output '" +
        pngPath +
        "'\n"
        "set datafile separator ','\n"
        "set logscale xy\nset format y '%.0e'\n"
        "set xlabel 'cost per contact (us): overlap kernel + contactFromOverlap'\n"
        "set ylabel 'worst relative normal-force error over orientations'\n"
        "set title 'Tessellated shapes against the exact shapes: depth " +
        depthText + " R, " + potentialName +
        " potential'\n"
        "set key outside right\nset grid\nset yrange [1e-5:3]\n"
        "set arrow from graph 0, first 0.01 to graph 1, first 0.01 nohead dt 2\n"
        "plot " +
        plots + "\n";
    if (!demos::runGnuplot(script)) return 2;
  }
  return 0;
}
