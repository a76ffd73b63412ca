// Force against depth for a face, an edge and a corner of a 0.2 m cube pressed into a plane,
// for each potential: the stiffness disparity that decides which potential a scene wants.
//
// Each potential's kn is set so that the face contact carries 100 N at 0.1 mm depth; the
// chart then shows how much softer edges and corners are under the same kn.
#include <bullet_ext/contact.h>

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "../common/gnuplot.h"

namespace {

using namespace bullet_ext;

// The cube's pose for a contact kind, with its lowest feature at height -depth below z = 0.
Pose3 pressed(const ConvexPolyhedron& cube, int kind, double depth) {
  Mat3 R = Mat3::Identity();
  if (kind == 1) R = Eigen::AngleAxisd(M_PI / 4, Vec3::UnitX()).toRotationMatrix();
  if (kind == 2) {
    // A body diagonal pointing down.
    R = Eigen::Quaterniond::FromTwoVectors(Vec3(1, 1, 1).normalized(), -Vec3::UnitZ()).toRotationMatrix();
  }
  double lowest = 1e300;
  for (const Vec3& v : cube.vertices) lowest = std::min(lowest, (R * v).z());
  return Pose3(R, Vec3(0, 0, -lowest - depth));
}

double force(const ConvexPolyhedron& cube, int kind, double depth, const ContactDef& def) {
  const Pose3 X_WA = pressed(cube, kind, depth);
  Plane3 floor_A;  // the solid z <= 0, in the cube's frame
  floor_A.n = X_WA.R.transpose() * Vec3::UnitZ();
  floor_A.d = -Vec3::UnitZ().dot(X_WA.p);
  const Overlap3 o = computeOverlapHalfspace3(cube, floor_A, overlapQuery3(def));
  return contactFromOverlap(o, X_WA, Vec3::Zero(), def).force_on_A.norm();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Force against depth for face, edge and corner contacts of a cube on a plane, per potential.\n"
               "Writes CSV (potential,contact,depth,force,stiffness) and, with --png, a gnuplot chart."};
  std::string csvPath = "contact_stiffness.csv", pngPath;
  app.add_option("--out", csvPath, "CSV output path")->capture_default_str();
  app.add_option("--png", pngPath, "PNG chart path (runs gnuplot)");
  CLI11_PARSE(app, argc, argv);

  const double L = 0.2;
  const ConvexPolyhedron cube = makeBox(Vec3::Constant(L / 2));
  const char* kinds[] = {"face", "edge", "corner"};
  struct Model {
    const char* name;
    Potential p;
  };
  // kn so that the face force at d0 = 1e-4 m is F0 = 100 N: F_face = φ'(a d0) a, a = L².
  const double a = L * L, d0 = 1e-4, F0 = 100.0;
  Model models[] = {{"linear", linearPotential(F0 / a)},
                    {"hertz", hertzPotential(F0 / (a * std::sqrt(a * d0)))},
                    {"power2", powerPotential(F0 / (a * a * d0), 2.0)}};
  std::ofstream csv(csvPath);
  if (!csv) {
    std::cerr << "cannot write " << csvPath << "\n";
    return 2;
  }
  csv << "potential,contact,depth,force,stiffness\n";
  std::printf("%-8s %-7s %12s %12s %12s\n", "model", "contact", "F(1e-4 m)", "F(1e-3 m)", "F(1e-2 m)");
  for (const Model& m : models) {
    ContactDef def = defaultContactDef();
    def.potential = m.p;
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i <= 60; ++i) {
        const double d = 1e-6 * std::pow(10.0, 4.0 * i / 60.0);
        const double f = force(cube, k, d, def);
        const double f2 = force(cube, k, d * 1.001, def);
        csv << m.name << "," << kinds[k] << "," << d << "," << f << "," << (f2 - f) / (0.001 * d) << "\n";
      }
      std::printf("%-8s %-7s %12.4g %12.4g %12.4g\n", m.name, kinds[k], force(cube, k, 1e-4, def),
                  force(cube, k, 1e-3, def), force(cube, k, 1e-2, def));
    }
  }
  csv.close();
  if (!pngPath.empty()) {
    const std::string script =
        "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
        "set output '" + pngPath + "'\n"
        "set datafile separator ','\n"
        "set logscale xy\nset format x '%.0e'\nset format y '%.0e'\n"
        "set xlabel 'depth of the lowest feature (m), 0.2 m cube on a plane'\n"
        "set ylabel 'normal force (N)'\n"
        "set title 'Face, edge and corner contacts per potential (kn: 100 N for a face at 0.1 mm)'\n"
        "set key left top\nset grid\nset xrange [1e-6:1e-2]\n"
        "M = 'linear hertz power2'\nC = 'face edge corner'\n"
        "plot for [i=1:3] for [j=1:3] '" + csvPath +
        "' using 3:(strcol(1) eq word(M,i) && strcol(2) eq word(C,j) ? $4 : 1/0) with lines lw 2 lc i dt j "
        "title word(M,i).' '.word(C,j)\n";
    if (!demos::runGnuplot(script)) return 2;
  }
  return 0;
}
