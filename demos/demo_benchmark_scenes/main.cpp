// demo_benchmark_scenes: three scenes of Bullet's own benchmark (examples/Benchmarks in the
// Bullet sources), rebuilt here from their published setups and run with Bullet's impulse
// solver and with the overlap-volume model: cost per step and per simulated second, energy,
// overlaps and the runner's warnings.
//
// The setups (Bullet's BenchmarkDemo: y up, gravity 10 m/s², a static ground box of half
// extents 250 × 50 × 250 m whose top face is y = 0, Bullet's default material: friction 0.5,
// restitution 0; 5 solver iterations with friction-direction caching; collision margin 0.04 m):
//   falling boxes (test 1): 47 layers of 8 × 8 cubes of side 2 m, 2 kg, 1 m apart, the first
//     layer's centres at y = 2, layers 3 m apart, each shifted by -0.35 m in x and z;
//   pyramid and walls (test 2): a 12-level pyramid of 1 kg cubes of side 2 m (pitch 2.04 m,
//     650 boxes), three 12-row walls (78 boxes each, touching), and a circular tower of 8
//     rings of 24 boxes (radius 1.3 · 24 / π m, each ring turned by 7.5°);
//   convex stack (test 4): 15 layers of 8 × 8 convex hulls of 1 kg, spacing growing by 1 %
//     per layer. Bullet's hull is the 43-point "Taru" barrel; here it is an octagonal barrel
//     of the same dimensions (rings of 8 points: radius 1.08664 m at y = ±1.99237 m, 1.82224 m
//     at y = 0), which is the convex hull of Bullet's points up to their rounding.
#include <btBulletDynamicsCommon.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "demo_scene.h"
#include "demo_text.h"
#include "gnuplot.h"

namespace {

using bullet_ext::Vec3;
using demos::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kDemo = "demo_benchmark_scenes";
constexpr double kGravity = 10.0;  // Bullet's benchmark: (0, -10, 0)
constexpr double kMargin = 0.04;   // Bullet's default collision margin, as the benchmark has it
constexpr double kFriction = 0.5;  // btRigidBodyConstructionInfo's default
constexpr double kBulletRestitution = 0.0;

// One benchmark scene: its dynamic bodies plus the ground.
struct BenchScene {
  std::string name;   // for files and JSON
  std::string title;  // for the table and chart
  json bodies = json::array();
  double mass = 1.0;      // of each dynamic body
  double faceArea = 1.0;  // of the face a body rests on (the stiffest contact)
  double volume = 1.0;    // of each dynamic body
  int dynamicBodies = 0;
};

json withMargin(json body) {
  body["margin"] = kMargin;
  return body;
}

void addGround(BenchScene& s) {
  s.bodies.push_back(
      withMargin(demos::boxBody("ground", Vec3(250, 50, 250), 0.0, Vec3(0, -50, 0))));
}

void addBox(BenchScene& s, const Vec3& p, double mass, const json& q = demos::quatIdentity()) {
  s.bodies.push_back(
      withMargin(demos::boxBody("b" + std::to_string(s.dynamicBodies), Vec3(1, 1, 1), mass, p, q)));
  ++s.dynamicBodies;
}

// Test 1: layers of size × size cubes of side 2 m, 1 m apart; each layer 3 m above the last
// and shifted by -0.05 · spacing · (size - 1) in x and z.
BenchScene fallingBoxes(int layers, int size) {
  BenchScene s;
  s.name = "falling_boxes";
  s.title = "falling boxes";
  s.mass = 2.0;
  s.faceArea = 4.0;
  s.volume = 8.0;
  addGround(s);
  const double half = 1.0, spacing = 1.0, pitch = 2.0 * half + spacing;
  double offset = -size * pitch * 0.5;
  double y = 2.0 * half;
  for (int k = 0; k < layers; ++k) {
    for (int j = 0; j < size; ++j)
      for (int i = 0; i < size; ++i)
        addBox(s, Vec3(offset + i * pitch, y, offset + j * pitch), s.mass);
    offset -= 0.05 * spacing * (size - 1);
    y += pitch;
  }
  return s;
}

// Test 2's wall: rows along z of n, n-1, ... touching cubes, each row half a box further.
void addWall(BenchScene& s, const Vec3& origin, int n) {
  double offset = -n * 2.0 * 0.5, y = 1.0;
  for (; n > 0; --n) {
    for (int i = 0; i < n; ++i) addBox(s, origin + Vec3(0, y, offset + 2.0 * i), 1.0);
    offset += 1.0;
    y += 2.0;
  }
}

// Test 2's pyramid: square layers of n², (n-1)², ... cubes at a pitch of 2.04 m (+0.1 mm).
void addPyramid(BenchScene& s, const Vec3& origin, int n) {
  const double space = 1e-4, diff = 1.02;
  const double pitch = 2.0 * diff + space;
  double offsetX = -n * pitch * 0.5, offsetZ = offsetX, y = 1.0;
  for (; n > 0; --n) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        addBox(s, origin + Vec3(offsetX + i * pitch, y, offsetZ + j * pitch), 1.0);
    offsetX += diff;
    offsetZ += diff;
    y += pitch;
  }
}

// Test 2's tower: rings of `ring` cubes on a circle of radius 1.3 ring / π, each cube turned
// about y by its angle around the circle (local z radial); each ring 2 m above the last and
// turned on by half a cube's angle. The first cube sits at angle π, as in Bullet's setup.
void addTowerCircle(BenchScene& s, const Vec3& origin, int rings, int ring) {
  const double radius = 1.3 * ring / M_PI;
  const double step = 2.0 * M_PI / ring;
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < ring; ++j) {
      const double a = M_PI + j * step + i * 0.5 * step;
      const Vec3 p(radius * std::sin(a), 1.0 + 2.0 * i, radius * std::cos(a));
      addBox(s, origin + p, 1.0, demos::quat(Vec3(0, 1, 0), a));
    }
  }
}

BenchScene pyramidAndWalls(int levels, int rings) {
  BenchScene s;
  s.name = "pyramid_walls";
  s.title = "pyramid and walls";
  s.mass = 1.0;
  s.faceArea = 4.0;
  s.volume = 8.0;
  addGround(s);
  addPyramid(s, Vec3(-20, 0, 0), levels);
  for (double x : {-2.0, 4.0, 10.0}) addWall(s, Vec3(x, 0, 0), levels);
  addTowerCircle(s, Vec3(25, 0, 0), rings, 24);
  return s;
}

// The barrel: three octagonal rings (end rings of radius rEnd at y = ±h, the middle ring of
// radius rMid at y = 0), corners at multiples of 45°.
std::vector<Vec3> barrelVertices() {
  const double rEnd = 1.08664, rMid = 1.82224, h = 1.99237;
  std::vector<Vec3> v;
  for (int k = 0; k < 8; ++k) {
    const double a = k * M_PI / 4;
    v.emplace_back(rEnd * std::cos(a), -h, rEnd * std::sin(a));
    v.emplace_back(rMid * std::cos(a), 0.0, rMid * std::sin(a));
    v.emplace_back(rEnd * std::cos(a), h, rEnd * std::sin(a));
  }
  return v;
}

// Test 4: layers of size × size barrels, pitch 3 m + spacing, spacing 1.5 m growing by 1 %
// per layer; each layer shifted by -0.05 · spacing · (size - 1) in x and z.
BenchScene convexStack(int layers, int size) {
  BenchScene s;
  s.name = "convex_stack";
  s.title = "convex stack";
  s.mass = 1.0;
  // The octagonal end face (area 2 sqrt(2) r²) and two octagonal frusta of height h:
  // V = 2 (h/3) (A_end + A_mid + sqrt(A_end A_mid)).
  const double octagon = 2.0 * std::sqrt(2.0);
  const double aEnd = octagon * 1.08664 * 1.08664, aMid = octagon * 1.82224 * 1.82224;
  s.faceArea = aEnd;
  s.volume = 2.0 * 1.99237 / 3.0 * (aEnd + aMid + std::sqrt(aEnd * aMid));
  addGround(s);
  const std::vector<Vec3> barrel = barrelVertices();
  const double cube = 1.5;
  double spacing = cube;
  double offset = -size * (2.0 * cube + spacing) * 0.5;
  double y = 2.0 * cube;
  for (int k = 0; k < layers; ++k) {
    for (int j = 0; j < size; ++j) {
      for (int i = 0; i < size; ++i) {
        const double pitch = 2.0 * cube + spacing;
        s.bodies.push_back(
            withMargin(demos::hullBody("h" + std::to_string(s.dynamicBodies), barrel, s.mass,
                                       Vec3(offset + i * pitch, y, offset + j * pitch))));
        ++s.dynamicBodies;
      }
    }
    offset -= 0.05 * spacing * (size - 1);
    spacing *= 1.01;
    y += 2.0 * cube + spacing;
  }
  return s;
}

// One run of one scene.
struct RunSpec {
  std::string method;  // run_scene's contact.method
  std::string label;   // "bullet 1/60", ...
  double dt = 0;
  long long steps = 0;
  double kn = 0;  // volume only
};

struct RunOutcome {
  RunSpec spec;
  json summary;
  std::vector<run_scene::SeriesRow> rows;
  double wall = 0;  // the run's stepping time (the runner's wall_seconds)
  double cpu = 0;   // processor time from the built scene to the last row (the stepping)
};

std::string csvText(const std::string& t) {
  std::string out = "\"";
  for (char c : t) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string joined(const json& warnings, const char* sep) {
  std::string out;
  for (const auto& w : warnings) out += (out.empty() ? "" : sep) + w.get<std::string>();
  return out;
}

RunOutcome runOne(const BenchScene& scene, const RunSpec& spec, double restitution,
                  long long rowsWanted) {
  const bool bullet = spec.method == "bullet";
  json doc = demos::sceneDoc(spec.method, spec.dt, spec.steps, Vec3(0, -kGravity, 0));
  doc["output_every"] = std::max(1LL, spec.steps / rowsWanted);
  doc["sleeping"] = false;
  doc["contact"]["friction"] = kFriction;
  doc["contact"]["restitution"] = bullet ? kBulletRestitution : restitution;
  if (!bullet) doc["contact"]["potential"] = json{{"model", "power"}, {"kn", spec.kn}, {"m", 2.0}};
  doc["bodies"] = scene.bodies;

  RunOutcome out;
  out.spec = spec;
  run_scene::RunOptions opt;
  opt.source = scene.name + " " + spec.label;
  double cpuStart = 0, cpuLast = 0;
  opt.hooks.onRow = [&out, &cpuLast](const run_scene::SeriesRow& r) {
    out.rows.push_back(r);
    cpuLast = demos::processSeconds();
  };
  // Bullet's benchmark solver settings (its contacts only; the volume model has no manifolds).
  // Bullet's benchmark settings: 5 solver iterations, friction-direction caching, and hulls
  // with polyhedral features (Bullet then clips faces for hull contacts). They concern
  // Bullet's contacts only: the volume model adds no manifold points.
  opt.hooks.onBuilt = [bullet, &cpuStart](btDiscreteDynamicsWorld& world, bullet_ext::ContactWorld*,
                                          const std::vector<btRigidBody*>& bodies) {
    cpuStart = demos::processSeconds();
    if (!bullet) return;
    world.getSolverInfo().m_numIterations = 5;
    world.getSolverInfo().m_solverMode |= SOLVER_ENABLE_FRICTION_DIRECTION_CACHING;
    for (btRigidBody* b : bodies) {
      if (b->getCollisionShape()->getShapeType() == CONVEX_HULL_SHAPE_PROXYTYPE)
        static_cast<btConvexHullShape*>(b->getCollisionShape())->initializePolyhedralFeatures();
    }
  };
  const run_scene::RunResult r = demos::runDoc(doc, opt);
  out.summary = r.summary;
  out.summary.erase("bodies");  // thousands of states: not needed here
  out.wall = demos::summaryNumber(out.summary, "wall_seconds");
  out.cpu = cpuLast - cpuStart;
  return out;
}

std::string chartScript(const std::string& summaryCsv, const std::string& seriesCsv,
                        const std::string& png, const std::vector<BenchScene>& scenes,
                        const std::vector<RunSpec>& runs, double simTime, double barTop,
                        const std::vector<bool>& earlyRise) {
  std::ostringstream g;
  g << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
    << "set output '" << png << "'\n"
    << "set datafile separator ','\n"
    << "set multiplot layout 2,2 title \"Bullet's benchmark scenes: Bullet's impulses against the "
       "overlap-volume model (2 shared cores)\"\n";
  // Bars: x = scene index * (runs + 1) + run index; one plot entry per run for the key.
  const int nr = static_cast<int>(runs.size());
  const int ns = static_cast<int>(scenes.size());
  g << "set title 'cost per simulated second: bars CPU time, points wall time (shared machine)'\n"
    << "set logscale y\nset ylabel 'ms per simulated second (log)'\nset grid ytics\n"
    << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset key top left\n"
    << "set yrange [*:" << barTop << "]\nset xrange [-0.8:" << ns * (nr + 1) - 1.2 << "]\n"
    << "set xtics (";
  for (int i = 0; i < ns; ++i)
    g << (i ? ", " : "") << "'" << scenes[static_cast<std::size_t>(i)].title << "' "
      << i * (nr + 1) + 0.5 * (nr - 1);
  g << ")\nplot ";
  for (int k = 0; k < nr; ++k) {
    g << (k ? ", " : "") << "'" << summaryCsv << "' skip 1 using ($1*" << nr + 1
      << "+$2):($2 == " << k << " ? $15 : NaN) with boxes lc " << k + 1 << " title '"
      << runs[static_cast<std::size_t>(k)].label << "'";
  }
  g << ", '" << summaryCsv << "' skip 1 using ($1*" << nr + 1
    << "+$2):13 with points pt 7 ps 1 lc rgb 'black' title 'wall'";
  g << "\nunset logscale y\nunset xtics\nset xtics\nset xrange [*:*]\nset grid xtics ytics\n";
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    g << "set title '" << scenes[i].title << " (" << scenes[i].dynamicBodies
      << " bodies): mechanical energy lost, E0 - (K + U)'\n"
      << "set xlabel 'simulated time (s)'\nset ylabel 'energy lost (J)'\n"
      << "set key " << (earlyRise[i] ? "bottom right" : "top left") << "\n"
      << "set xrange [0:" << simTime << "]\nset yrange [0:*]\nplot ";
    for (int k = 0; k < nr; ++k) {
      g << (k ? ", " : "") << "'" << seriesCsv << "' skip 1 using ($1 == " << i << " && $2 == " << k
        << " ? $4 : NaN):12 with lines lw 2 lc " << k + 1 << " title '"
        << runs[static_cast<std::size_t>(k)].label << "'";
    }
    g << "\n";
  }
  g << "unset multiplot\n";
  return g.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_benchmark_scenes: three of Bullet's own benchmark scenes (examples/Benchmarks/"
      "BenchmarkDemo.cpp: the 3008 falling boxes, the pyramid and walls, the 960-hull convex "
      "stack), rebuilt from their published setups and run with Bullet's impulse solver (at the "
      "benchmark's dt 1/60 s and at 1/240 s) and with the overlap-volume model (power potential "
      "m = 2, at a dt that resolves its contacts). It shows what the volume model costs on scenes "
      "Bullet is tuned for."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  double simTime = 1.0, faceStiffness = 1e6, dtFraction = 0.2, restitution = 0.1;
  app.add_option("--out-dir", outDir, "directory for the CSV and PNG files")->capture_default_str();
  app.add_flag("--no-png", noPng, "skip the chart (gnuplot)");
  app.add_flag("--quick", quick, "a reduced run: fewer layers, 0.5 s (a few seconds)");
  app.add_option("--sim-time", simTime, "simulated seconds per run (the full run)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--face-stiffness", faceStiffness,
                 "volume model: stiffness kn a² (N/m) of a full face contact; kn follows from "
                 "each scene's face area a")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option(
         "--dt-fraction", dtFraction,
         "volume model: dt as this fraction of the critical step 2 sqrt(m_eff / k) of two "
         "bodies face to face (m_eff = m / 2); the runner warns above 0.3 of the step it sees")
      ->check(CLI::Range(1e-3, 1.0))
      ->capture_default_str();
  app.add_option("--restitution", restitution, "volume model: normal restitution (damping)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.footer(R"(WRITES
  OUT/demo_benchmark_scenes.csv: one row per scene and run: scene_index, run_index, scene,
    run, method, bodies, dt, steps, sim_time, wall_seconds, cpu_seconds (this process's
    processor time while stepping), ms_per_step, ms_per_sim_second (wall), cpu_ms_per_step,
    cpu_ms_per_sim_second, kn (volume), energy_initial, energy_final (the runner's total: for volume it includes
    the ledger's dissipated energy, for bullet it is kinetic + gravity), mechanical_final
    (kinetic + potentials), mechanical_change, kinetic_final, dissipated_final,
    max_rel_energy_error, max_overlap_ratio (largest V / min(V_A, V_B); volume only),
    critical_dt (smallest seen; volume only), max_contacts, status, warnings.
  OUT/demo_benchmark_scenes_series.csv: the energy series of every run (scene_index,
    run_index, run, time, kinetic, potential_gravity, potential_contact, dissipated, total,
    contacts, max_overlap_ratio, mechanical_lost = E0 - (kinetic + potentials)), about 200
    rows per run.
  OUT/demo_benchmark_scenes.png: top left, the processor time per simulated second of every
    scene and run as bars, the wall time as black points (log scale: lower is cheaper); the
    other panels, the mechanical energy lost E0 - (K + U) of each scene against time: zero
    while the bodies fall freely, each step up an impact (Bullet's impulses, the volume
    model's damping and friction); the curves of the methods should stay close.
  stdout: a markdown table of every figure, then a JSON line with the key figures.
READING THE FIGURES
  Gravity potential is m g y (y up, ground top at y = 0), so the initial energy is that of
  the bodies' heights. Bullet's impulses lose energy at every impact: its mechanical change
  is that loss. The volume model's ledger counts what damping and friction take, so its
  total (mechanical + dissipated) should stay at the initial value: energy_final -
  energy_initial is the integrator's error. Timings come from a 2-core machine shared with
  other jobs: compare ratios of one run rather than absolute numbers.)");
  CLI11_PARSE(app, argc, argv);

  // The scenes: the benchmark's sizes, or a few hundred bodies with --quick.
  std::vector<BenchScene> scenes;
  if (quick) {
    simTime = 0.5;
    scenes.push_back(fallingBoxes(4, 8));
    scenes.push_back(pyramidAndWalls(6, 3));
    scenes.push_back(convexStack(3, 8));
  } else {
    scenes.push_back(fallingBoxes(47, 8));
    scenes.push_back(pyramidAndWalls(12, 8));
    scenes.push_back(convexStack(15, 8));
  }

  // The runs of each scene; the volume model's kn and dt from the face stiffness k: for two
  // bodies of mass m face to face m_eff = m / 2 and the critical step is 2 sqrt(m_eff / k).
  auto runsFor = [&](const BenchScene& s) {
    std::vector<RunSpec> r;
    r.push_back({"bullet", "bullet 1/60", 1.0 / 60, std::llround(simTime * 60), 0});
    r.push_back({"bullet", "bullet 1/240", 1.0 / 240, std::llround(simTime * 240), 0});
    const double dtVolume = dtFraction * 2.0 * std::sqrt(0.5 * s.mass / faceStiffness);
    r.push_back({"volume", "volume", dtVolume, std::llround(simTime / dtVolume),
                 faceStiffness / (s.faceArea * s.faceArea)});
    return r;
  };

  std::vector<std::vector<RunOutcome>> results;
  const Clock::time_point start = Clock::now();
  try {
    for (const BenchScene& s : scenes) {
      std::vector<RunOutcome> row;
      for (const RunSpec& spec : runsFor(s)) {
        std::cerr << kDemo << ": " << s.title << " (" << s.dynamicBodies << " bodies), "
                  << spec.label << ", dt " << demos::fmtNum(spec.dt, 4) << " s, " << spec.steps << " steps\n";
        row.push_back(runOne(s, spec, restitution, 200));
        const json& sum = row.back().summary;
        std::cerr << kDemo << ":   " << demos::fmtNum(row.back().wall, 3) << " s, status "
                  << sum.value("status", std::string("?")) << "\n";
      }
      results.push_back(std::move(row));
    }
  } catch (const std::exception& e) {
    std::cerr << kDemo << ": " << e.what() << "\n";
    return 1;
  }
  const double totalWall = std::chrono::duration<double>(Clock::now() - start).count();

  // Files.
  const std::string summaryCsv = demos::outputPath(outDir, std::string(kDemo) + ".csv");
  const std::string seriesCsv = demos::outputPath(outDir, std::string(kDemo) + "_series.csv");
  const std::string png = demos::outputPath(outDir, std::string(kDemo) + ".png");
  bool ok = true;
  json key = json::array();
  std::ostringstream cost, physics;
  cost << "| scene | run | bodies | dt (s) | steps | sim (s) | wall (s) | CPU (s) | ms/step wall | "
          "ms/step CPU | "
          "ms per sim s wall | ms per sim s CPU |\n"
       << "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n";
  physics << "| scene | run | kn (N/m^5) | E0 (J) | E_end (J) | E_end - E0 (J) | ΔE_mech (J) | "
             "K_end (J) | "
             "dissipated (J) | max overlap | as face depth (mm) | critical dt (s) | dt / critical "
             "| warnings |\n"
          << "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|\n";
  try {
    demos::CsvFile sum(
        summaryCsv,
        "scene_index,run_index,scene,run,method,bodies,dt,steps,sim_time,wall_seconds,"
        "cpu_seconds,ms_per_step,ms_per_sim_second,cpu_ms_per_step,cpu_ms_per_sim_second,kn,"
        "energy_initial,energy_final,mechanical_final,mechanical_change,kinetic_final,"
        "dissipated_final,max_rel_energy_error,max_overlap_ratio,critical_dt,max_contacts,status,"
        "warnings");
    demos::CsvFile ser(seriesCsv,
                       "scene_index,run_index,run,time,kinetic,potential_gravity,potential_contact,"
                       "dissipated,total,contacts,max_overlap_ratio,mechanical_lost");
    for (std::size_t i = 0; i < scenes.size(); ++i) {
      json sceneKey;
      sceneKey["scene"] = scenes[i].name;
      sceneKey["bodies"] = scenes[i].dynamicBodies;
      for (std::size_t k = 0; k < results[i].size(); ++k) {
        const RunOutcome& r = results[i][k];
        const json& s = r.summary;
        const double steps = demos::summaryNumber(s, "steps");
        const double sim = demos::summaryNumber(s, "sim_time");
        const double msSim = sim > 0 ? 1e3 * r.wall / sim : std::nan("");
        const double msStep = steps > 0 ? 1e3 * r.wall / steps : std::nan("");
        const double cpuSim = sim > 0 ? 1e3 * r.cpu / sim : std::nan("");
        const double cpuStep = steps > 0 ? 1e3 * r.cpu / steps : std::nan("");
        const double E0 = demos::summaryNumber(s, "energy_initial");
        const double Eend = demos::summaryNumber(s, "energy_final");
        const run_scene::SeriesRow last = r.rows.empty() ? run_scene::SeriesRow() : r.rows.back();
        const double mech = last.kinetic + last.gravity + last.contact;
        const bool volume = r.spec.method != "bullet";
        const double kn = volume ? r.spec.kn : std::nan("");
        const double overlap = volume ? demos::summaryNumber(s, "max_overlap_ratio") : std::nan("");
        const double crit = volume ? demos::summaryNumber(s, "critical_dt") : std::nan("");
        // The overlap as the depth of a face contact: V = a d with V = ratio · (body volume).
        const double faceDepth = overlap * scenes[i].volume / scenes[i].faceArea;
        const json warnings = s.value("warnings", json::array());
        const std::string status = s.value("status", std::string("?"));
        if (status != "ok") ok = false;
        sum.row(i, k, scenes[i].name, r.spec.label, r.spec.method, scenes[i].dynamicBodies,
                r.spec.dt, static_cast<long long>(steps), sim, r.wall, r.cpu, msStep, msSim,
                cpuStep, cpuSim, kn, E0, Eend, mech, mech - E0, last.kinetic, last.dissipated,
                demos::summaryNumber(s, "max_rel_energy_error"), overlap, crit,
                s.value("max_contacts", 0), status, csvText(joined(warnings, " | ")));
        for (const run_scene::SeriesRow& row : r.rows)
          ser.row(i, k, r.spec.label, row.time, row.kinetic, row.gravity, row.contact,
                  row.dissipated, row.total, row.contacts, row.maxOverlapRatio,
                  E0 - (row.kinetic + row.gravity + row.contact));
        const std::string head = "| " + scenes[i].title + " | " + r.spec.label + " | ";
        cost << head << scenes[i].dynamicBodies << " | " << demos::fmtNum(r.spec.dt, 3) << " | "
             << static_cast<long long>(steps) << " | " << demos::fmtNum(sim) << " | " << demos::fmtNum(r.wall) << " | "
             << demos::fmtNum(r.cpu) << " | " << demos::fmtNum(msStep) << " | " << demos::fmtNum(cpuStep) << " | " << demos::fmtNum(msSim)
             << " | " << demos::fmtNum(cpuSim) << " |\n";
        physics << head << (volume ? demos::fmtNum(kn) : "") << " | " << demos::fmtNum(E0, 6) << " | " << demos::fmtNum(Eend, 6)
                << " | " << demos::fmtNum(Eend - E0, 3) << " | " << demos::fmtNum(mech - E0, 4) << " | "
                << demos::fmtNum(last.kinetic, 4) << " | " << (volume ? demos::fmtNum(last.dissipated, 4) : "n/a")
                << " | " << demos::fmtNum(overlap) << " | " << demos::fmtNum(1e3 * faceDepth) << " | " << demos::fmtNum(crit)
                << " | " << demos::fmtNum(r.spec.dt / crit) << " | "
                << (warnings.empty() ? "none" : joined(warnings, "; "))
                << (status != "ok" ? " **" + status + "**" : "") << " |\n";
        auto finite = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
        json runKey;
        runKey["dt"] = r.spec.dt;
        runKey["steps"] = static_cast<long long>(steps);
        runKey["ms_per_step"] = finite(msStep);
        runKey["ms_per_sim_second"] = finite(msSim);
        runKey["cpu_ms_per_step"] = finite(cpuStep);
        runKey["cpu_ms_per_sim_second"] = finite(cpuSim);
        runKey["energy_initial"] = finite(E0);
        runKey["energy_final"] = finite(Eend);
        runKey["mechanical_change"] = finite(mech - E0);
        runKey["kinetic_final"] = finite(last.kinetic);
        if (volume) {
          runKey["kn"] = kn;
          runKey["dissipated"] = finite(last.dissipated);
          runKey["max_overlap_ratio"] = finite(overlap);
          runKey["max_overlap_face_depth"] = finite(faceDepth);
          runKey["critical_dt"] = finite(crit);
        }
        runKey["warnings"] = warnings.size();
        runKey["status"] = status;
        sceneKey[r.spec.label] = runKey;
      }
      key.push_back(sceneKey);
    }
  } catch (const std::exception& e) {
    std::cerr << kDemo << ": " << e.what() << "\n";
    return 1;
  }

  std::cout << "# Bullet's benchmark scenes: Bullet's impulses and the overlap-volume model\n\n"
            << "Volume model: power potential m = 2, face stiffness kn a² = " << demos::fmtNum(faceStiffness)
            << " N/m, restitution " << demos::fmtNum(restitution) << ", friction " << kFriction
            << ", dt = " << demos::fmtNum(dtFraction)
            << " × 2 sqrt((m/2) / k). Bullet: restitution 0, friction 0.5, "
            << "5 iterations. " << demos::fmtNum(simTime) << " s simulated per run. Wall times on a shared "
            << "2-core machine; CPU is this process's processor time.\n\n";
  // What the stiffness implies: a face pressed by one body's weight sinks m g / k, and a face
  // impact at 1 m/s between two bodies (m_eff = m / 2) reaches v sqrt(m_eff / k).
  for (const BenchScene& sc : scenes) {
    std::cout << "- " << sc.title << ": kn = " << demos::fmtNum(faceStiffness / (sc.faceArea * sc.faceArea))
              << " N/m^5 (face " << demos::fmtNum(sc.faceArea) << " m², body " << demos::fmtNum(sc.mass)
              << " kg); one body's weight sinks a face "
              << demos::fmtNum(1e6 * sc.mass * kGravity / faceStiffness) << " µm, a 1 m/s face impact "
              << demos::fmtNum(1e3 * std::sqrt(0.5 * sc.mass / faceStiffness))
              << " mm (depth grows with the speed); dt "
              << demos::fmtNum(dtFraction * 2.0 * std::sqrt(0.5 * sc.mass / faceStiffness)) << " s.\n";
  }
  std::cout
      << "\n## Cost\n\n"
      << cost.str() << "\n## Energy, overlap, warnings\n\n"
      << physics.str()
      << "\nE0: kinetic + m g y at the start; E_end: the runner's total at the end (volume: "
         "mechanical + the ledger's dissipated energy, so E_end - E0 is the integration error; "
         "bullet: mechanical only, Bullet reports no dissipation). ΔE_mech: change of kinetic + "
         "potentials (for bullet, minus what its impulses removed). Max overlap: largest V / "
         "min(V_A, V_B).\n";
  // Semi-implicit Euler in free fall: v_n = v_0 - n g dt, y_n = y_0 + dt Σ v_k, so the energy of
  // the state at the step ends drifts by -½ m g² dt per second, with no contact at all.
  std::cout << "\nFree-fall drift of the integrator (every method: semi-implicit Euler, energy at "
               "step ends "
               "falls by ½ M g² dt per simulated second while bodies of total mass M fly): at most";
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const double M = scenes[i].mass * scenes[i].dynamicBodies;
    std::cout << (i ? ";" : "") << " " << scenes[i].title;
    for (const RunOutcome& r : results[i])
      std::cout << (&r == &results[i].front() ? " " : ", ") << r.spec.label << " "
                << demos::fmtNum(0.5 * M * kGravity * kGravity * r.spec.dt * simTime) << " J";
  }
  std::cout << " of the losses above.\n";

  // The cost ratio that matters: volume against Bullet, per simulated second of CPU.
  std::cout
      << "\nCPU cost ratio per simulated second, volume / bullet 1/60 and volume / bullet 1/240:";
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const double b60 = results[i][0].cpu, b240 = results[i][1].cpu, v = results[i][2].cpu;
    std::cout << (i ? ";" : "") << " " << scenes[i].title << " " << demos::fmtNum(v / b60) << ", "
              << demos::fmtNum(v / b240);
  }
  std::cout << "\nTotal wall time " << demos::fmtNum(totalWall) << " s.\n\n";

  bool chart = false;
  if (!noPng) {
    // The energy panels' key goes where the curves are not: bottom right when the volume run had
    // lost half its final loss within the first half of the run, top left otherwise.
    std::vector<bool> earlyRise;
    for (const auto& row : results) {
      const std::vector<run_scene::SeriesRow>& rows = row.back().rows;
      auto lost = [&](const run_scene::SeriesRow& r) {
        return rows.front().total - (r.kinetic + r.gravity + r.contact);
      };
      bool early = false;
      if (rows.empty()) {
        earlyRise.push_back(false);
        continue;
      }
      for (const run_scene::SeriesRow& r : rows)
        if (r.time <= 0.5 * simTime && lost(r) > 0.5 * lost(rows.back())) early = true;
      earlyRise.push_back(early);
    }
    // Room above the tallest bar or point for the key (log scale: a factor of 30).
    double top = 0;
    for (const auto& row : results)
      for (const RunOutcome& r : row) top = std::max({top, r.wall, r.cpu});
    chart = demos::runGnuplot(chartScript(summaryCsv, seriesCsv, png, scenes, runsFor(scenes[0]),
                                          simTime, 30.0 * 1e3 * top / simTime, earlyRise));
  }

  json line;
  line["demo"] = kDemo;
  line["quick"] = quick;
  line["sim_time"] = simTime;
  line["face_stiffness"] = faceStiffness;
  line["restitution"] = restitution;
  line["scenes"] = key;
  line["total_wall_seconds"] = totalWall;
  line["csv"] = summaryCsv;
  line["series_csv"] = seriesCsv;
  line["png"] = chart ? json(png) : json(nullptr);
  line["status"] = ok ? "ok" : "failed";
  std::cout << line.dump() << "\n";
  if (!noPng && !chart) return 1;
  return ok ? 0 : 1;
}
