// demo_stack: a tower of ten 0.2 m, 1 kg boxes on a static ground, with friction, settling and
// standing, run with every contact method at two or three time steps each. Per run it charts the
// energy, the number of contacts and the top box's drift and tilt against time, and reports the
// final resting state.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "demo_scene.h"
#include "demo_text.h"
#include "gnuplot.h"

namespace {

using demos::json;
using bullet_ext::Vec3;

constexpr const char* kDemo = "demo_stack";
constexpr int kBoxes = 10;
constexpr double kHalf = 0.1;   // box half size (m)
constexpr double kMass = 1.0;   // kg
constexpr double kVolumeKn = 6.1e9;  // power m = 2: face stiffness kn a² = 9.76e6 N/m
constexpr double kRestitution = 0.3;
constexpr double kFriction = 0.5;

constexpr const char* kFooter = R"(SCENE
  Ten 0.2 m boxes of 1 kg stacked on a static plane (z = 0), each shifted by up to 1 mm
  and twisted by up to 5 mrad about z (seeded, --seed), released at rest touching each
  other. Gravity 9.81 m/s². Every body is kept awake. Contact: restitution 0.3, friction
  0.5 for every method:
    volume           power potential m = 2, kn = 6.1e9 N/m^5 (a face: kn a² = 9.76e6 N/m),
                     patch damping and friction (the library's defaults);
    penetration      F = kn d at each of Bullet's points (box-box clipping: 4 per resting
                     face), kn = 2.44e6 N/m per point, so a face is as stiff as volume's;
    penetration_mpr  the same law at libccd MPR's one point per pair, kn = 9.76e6 N/m
                     (one point carries the face; a lone point gives no restoring moment);
    bullet           Bullet's impulses; each body's Bullet friction sqrt(0.5) and
                     restitution sqrt(0.3), as Bullet multiplies the two bodies' values.
  Time steps: volume at 4e-4, 2e-4 and 1e-4 s (the ledger's critical step 2/sqrt(k/m_eff)
  of a face is 4.5e-4 s: 0.9, 0.45 and 0.22 of it; the runner warns above 0.3);
  penetration and penetration_mpr at 2e-4, 1e-4 and 5e-5 s (the ledger counts one point's
  stiffness, but a tower's stiffest modes, four points in parallel along a chain of ten
  boxes, rock at several times that frequency); bullet at 1/60, 1/240 and 1e-4 s.
  --quick: one dt per method (volume 2e-4, penetration 1e-4, bullet 1/240), 0.5 s.

MEASURES (per run)
  drift: the top box's horizontal distance from where it started (mm); tilt: the angle
  between its z axis and the world's z (mrad); both at the end and the largest over the run.
  stands: every box's centre within 5 cm horizontally and 2 cm vertically of its start.
  energy: E_mech = kinetic + gravity + contact potential, its change from the start (J);
  dissipated: what the penalty methods' ledger counts as lost to damping and friction;
  ledger error: max |E_mech + dissipated - E0| / |E0| over the run (the runner's
  max_rel_energy_error; for bullet, which reports no dissipation, it is Bullet's own loss).
  wall s / sim s and CPU s / sim s: the run's wall time and this process's processor time
  per simulated second (the machine may be shared: the processor time is the steadier).

OUTPUT
  DIR/demo_stack.csv         one row per run: the figures above.
  DIR/demo_stack_series.csv  run,method,dt,time,kinetic,energy_change,dissipated,contacts,
                             drift_mm,tilt_mrad (every run's series, rows grouped by run).
  DIR/demo_stack.png         four panels against time: the mechanical energy change (falling:
                             dissipation; rising: energy made by the method), the active
                             contacts (pairs, or manifolds with points for bullet), the top
                             box's drift (mm) and its tilt (mrad). Colour: method; dash: dt.
  stdout: a markdown table, then a JSON line with every run's figures.)";

struct Case {
  std::string method;
  double dt = 0;
};

struct Sample {
  double time = 0, kinetic = 0, energyChange = 0, dissipated = 0;
  int contacts = 0;
  double driftMm = NAN, tiltMrad = NAN;
};

struct Outcome {
  Case c;
  std::string label, status, error;
  long long steps = 0;
  double simTime = 0, wall = 0, cpu = 0, criticalDt = NAN, ledgerError = NAN;
  double driftMm = NAN, tiltMrad = NAN, maxDriftMm = 0, maxTiltMrad = 0;
  double energyChange = NAN, dissipated = NAN, finalKinetic = NAN;
  bool stands = false;
  int warnings = 0;
  std::vector<std::string> warningText;
  std::vector<Sample> series;
};

using demos::dtLabel;
using demos::fmtNum;
using demos::numberOrNull;
using demos::processSeconds;

// The tower's initial body frames (box i at index i + 1 of the scene; 0 is the ground).
struct Tower {
  std::vector<Vec3> position;
  std::vector<double> twist;
};

Tower makeTower(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> shift(-1e-3, 1e-3), twist(-5e-3, 5e-3);
  Tower t;
  for (int i = 0; i < kBoxes; ++i) {
    const double x = shift(rng), y = shift(rng);
    t.position.emplace_back(x, y, kHalf + 2 * kHalf * i);
    t.twist.push_back(twist(rng));
  }
  return t;
}

json towerScene(const Tower& tower, const Case& c, long long steps, long long every) {
  json doc = demos::sceneDoc(c.method, c.dt, steps, Vec3(0, 0, -9.81));
  doc["output_every"] = every;
  json& contact = doc["contact"];
  contact["potential"] = json{{"model", "power"}, {"kn", kVolumeKn}, {"m", 2.0}};
  const double faceStiffness = kVolumeKn * std::pow(2 * kHalf, 4);
  if (c.method == "bullet") {
    // Bullet multiplies the two bodies' values.
    contact["restitution"] = std::sqrt(kRestitution);
    contact["friction"] = std::sqrt(kFriction);
  } else {
    contact["restitution"] = kRestitution;
    contact["friction"] = kFriction;
    contact["patch_damping"] = true;
    const double perPoint = c.method == "penetration_mpr" ? faceStiffness : faceStiffness / 4;
    contact["penetration"] = json{{"kn", perPoint}, {"exponent", 1.0}};
  }
  doc["bodies"].push_back(demos::planeBody("ground", Vec3::UnitZ(), 0.0));
  for (int i = 0; i < kBoxes; ++i) {
    doc["bodies"].push_back(demos::boxBody("box" + std::to_string(i), Vec3::Constant(kHalf), kMass,
                                           tower.position[static_cast<std::size_t>(i)],
                                           demos::quat(Vec3::UnitZ(), tower.twist[static_cast<std::size_t>(i)])));
  }
  return doc;
}

Outcome runCase(const Tower& tower, const Case& c, double duration) {
  Outcome o;
  o.c = c;
  o.label = c.method + " dt " + dtLabel(c.dt);
  // About 400 samples per run; the step count a multiple of the sampling interval.
  long long steps = std::max(1LL, std::llround(duration / c.dt));
  const long long every = std::max(1LL, steps / 400);
  steps = (steps + every - 1) / every * every;
  const json doc = towerScene(tower, c, steps, every);

  std::map<long long, Sample> byStep;
  bool haveE0 = false;
  double E0 = 0;
  std::map<long long, std::pair<double, double>> topState;  // step -> drift mm, tilt mrad
  run_scene::RunOptions opt;
  opt.hooks.onRow = [&](const run_scene::SeriesRow& r) {
    Sample s;
    s.time = r.time;
    s.kinetic = r.kinetic;
    const double mech = r.kinetic + r.gravity + r.contact;
    if (!haveE0) {
      haveE0 = true;
      E0 = mech;
    }
    s.energyChange = mech - E0;
    s.dissipated = r.dissipated;
    s.contacts = r.contacts;
    byStep[r.step] = s;
  };
  const Vec3 top0 = tower.position.back();
  bool standing = true;
  opt.hooks.bodiesEvery = every;
  opt.hooks.onBodies = [&](long long step, const std::vector<run_scene::BodyState>& bodies) {
    const run_scene::BodyState& top = bodies.back();
    const double drift = 1e3 * (top.X_WU.p - top0).head<2>().norm();
    const double tilt = 1e3 * std::acos(std::clamp(top.X_WU.R(2, 2), -1.0, 1.0));
    topState[step] = {drift, tilt};
    o.maxDriftMm = std::max(o.maxDriftMm, drift);
    o.maxTiltMrad = std::max(o.maxTiltMrad, tilt);
    // Standing: every box near where it started (the last call is the final state).
    standing = true;
    for (int i = 0; i < kBoxes; ++i) {
      const Vec3 d = bodies[static_cast<std::size_t>(i + 1)].X_WU.p - tower.position[static_cast<std::size_t>(i)];
      if (d.head<2>().norm() > 0.05 || std::abs(d.z()) > 0.02) standing = false;
    }
  };
  // The state before the first step (onBodies reports after steps only).
  topState[0] = {0.0, 0.0};

  const double cpu0 = processSeconds();
  const run_scene::RunResult r = demos::runDoc(doc, opt);
  o.cpu = processSeconds() - cpu0;
  const json& s = r.summary;
  o.status = s.value("status", std::string("?"));
  if (s.contains("error")) o.error = s["error"].get<std::string>();
  o.steps = s.value("steps", 0LL);
  o.simTime = demos::summaryNumber(s, "sim_time");
  o.wall = demos::summaryNumber(s, "wall_seconds");
  o.criticalDt = demos::summaryNumber(s, "critical_dt");
  o.ledgerError = demos::summaryNumber(s, "max_rel_energy_error");
  if (s.contains("warnings")) {
    for (const auto& w : s["warnings"]) o.warningText.push_back(w.get<std::string>());
  }
  o.warnings = static_cast<int>(o.warningText.size());

  for (auto& [step, sample] : byStep) {
    const auto it = topState.find(step);
    if (it != topState.end()) {
      sample.driftMm = it->second.first;
      sample.tiltMrad = it->second.second;
    }
    o.series.push_back(sample);
  }
  if (!o.series.empty()) {
    const Sample& last = o.series.back();
    o.energyChange = last.energyChange;
    o.dissipated = c.method == "bullet" ? NAN : last.dissipated;
    o.finalKinetic = last.kinetic;
  }
  if (!topState.empty()) {
    o.driftMm = topState.rbegin()->second.first;
    o.tiltMrad = topState.rbegin()->second.second;
  }
  o.stands = standing && o.status == "ok" && o.steps == steps;
  return o;
}

std::string chartScript(const std::string& seriesCsv, const std::string& png,
                        const std::vector<Outcome>& runs, double duration) {
  // Colour per method, dash per dt rank within the method.
  const std::vector<std::string> methods = demos::allMethods();
  const char* colours[] = {"#1f77b4", "#d62728", "#ff7f0e", "#2ca02c"};
  auto curves = [&](const std::string& expr) {
    std::ostringstream p;
    p << "plot ";
    bool first = true;
    std::map<std::string, int> seen;
    for (const Outcome& o : runs) {
      const auto m = std::find(methods.begin(), methods.end(), o.c.method) - methods.begin();
      const int dash = 1 + seen[o.c.method]++;
      if (!first) p << ", \\\n     ";
      first = false;
      p << "'" << seriesCsv << "' using 4:(strcol(1) eq '" << o.label << "' ? " << expr
        << " : NaN) with lines lw 1.6 dt " << dash << " lc rgb '" << colours[m % 4] << "' title '"
        << o.label << "'";
    }
    return p.str();
  };
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
    << "set output '" << png << "'\n"
    << "set datafile separator ','\n"
    << "set multiplot title 'Ten-box tower on a plane (0.2 m, 1 kg boxes, e = 0.3, mu = 0.5): "
       "each method at several dt'\n"
    << "set grid\nset key off\nset xlabel 'time (s)'\nset xrange [0:" << duration << "]\n"
    << "set lmargin at screen 0.07\nset rmargin at screen 0.40\nset tmargin at screen 0.90\n"
    << "set bmargin at screen 0.56\n"
    << "set title '|E - E0|, mechanical energy change (above 1 J: the run blew up)'\nset ylabel 'J'\n"
    << "set logscale y\nset format y '%.0e'\nset yrange [1e-6:1e6]\n"
    << curves("abs($6)") << "\n"
    << "unset logscale y\nset format y '%g'\n"
    << "set lmargin at screen 0.48\nset rmargin at screen 0.81\n"
    << "set title 'active contacts'\nset ylabel 'pairs (bullet: manifolds)'\nset yrange [0:15]\n"
    << curves("$8") << "\n"
    << "set lmargin at screen 0.07\nset rmargin at screen 0.40\nset tmargin at screen 0.42\n"
    << "set bmargin at screen 0.09\n"
    << "set title 'top box horizontal drift'\nset ylabel 'mm'\nset logscale y\nset yrange [1e-3:1e4]\n"
    << curves("$9") << "\n"
    << "set lmargin at screen 0.48\nset rmargin at screen 0.81\n"
    << "set title 'top box tilt'\nset ylabel 'mrad'\nset yrange [1e-3:1e4]\n"
    << "set key at screen 0.995,0.5 right center font ',9'\n"
    << curves("$10") << "\n"
    << "unset multiplot\n";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_stack: a tower of ten boxes on a static ground with friction, settling and standing, "
      "run with the overlap-volume model, the penetration penalty (Bullet's points and libccd "
      "MPR's) and Bullet's own contacts, each at two or three time steps. It shows how far the "
      "top box drifts and tilts, whether the tower stands, the energy each method makes or "
      "dissipates, and the wall time per simulated second."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  double duration = 5.0;
  unsigned seed = 7;
  std::vector<std::string> only;
  app.add_option("--out-dir", outDir, "directory for demo_stack.csv, demo_stack_series.csv, demo_stack.png")
      ->capture_default_str();
  app.add_flag("--no-png", noPng, "do not run gnuplot");
  app.add_flag("--quick", quick, "one dt per method and 0.5 s of simulated time");
  app.add_option("--duration", duration, "simulated time per run (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 100.0));
  app.add_option("--seed", seed, "seed of the boxes' offsets and twists")->capture_default_str();
  app.add_option("--methods", only, "only these methods")
      ->check(CLI::IsMember({"volume", "penetration", "penetration_mpr", "bullet"}));
  app.footer(kFooter);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help: 0; bad arguments: 2
  }

  std::vector<Case> cases;
  for (const std::string& m : demos::allMethods()) {
    if (!only.empty() && std::find(only.begin(), only.end(), m) == only.end()) continue;
    std::vector<double> dts;
    if (m == "bullet") {
      dts = quick ? std::vector<double>{1.0 / 240} : std::vector<double>{1.0 / 60, 1.0 / 240, 1e-4};
    } else if (m == "volume") {
      dts = quick ? std::vector<double>{2e-4} : std::vector<double>{4e-4, 2e-4, 1e-4};
    } else {
      dts = quick ? std::vector<double>{1e-4} : std::vector<double>{2e-4, 1e-4, 5e-5};
    }
    for (double dt : dts) cases.push_back({m, dt});
  }
  if (quick) duration = std::min(duration, 0.5);

  const Tower tower = makeTower(seed);
  std::vector<Outcome> runs;
  const auto t0 = std::chrono::steady_clock::now();
  bool failed = false;
  for (const Case& c : cases) {
    runs.push_back(runCase(tower, c, duration));
    const Outcome& o = runs.back();
    std::cerr << kDemo << ": " << o.label << ": " << o.status << ", " << fmtNum(o.wall) << " s\n";
    if (!o.error.empty()) {
      std::cerr << kDemo << ": " << o.label << ": " << o.error << "\n";
      failed = true;
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // Files.
  const std::string summaryCsv = demos::outputPath(outDir, std::string(kDemo) + ".csv");
  const std::string seriesCsv = demos::outputPath(outDir, std::string(kDemo) + "_series.csv");
  const std::string png = demos::outputPath(outDir, std::string(kDemo) + ".png");
  {
    demos::CsvFile f(summaryCsv,
                     "run,method,dt,steps,sim_time,status,stands,top_drift_mm,top_tilt_mrad,max_drift_mm,"
                     "max_tilt_mrad,energy_change_J,dissipated_J,final_kinetic_J,ledger_error,critical_dt,"
                     "dt_over_critical,wall_s,wall_per_sim_s,cpu_per_sim_s,warnings");
    for (const Outcome& o : runs) {
      f.row(o.label, o.c.method, o.c.dt, o.steps, o.simTime, o.status, o.stands ? 1 : 0, o.driftMm, o.tiltMrad,
            o.maxDriftMm, o.maxTiltMrad, o.energyChange, o.dissipated, o.finalKinetic, o.ledgerError, o.criticalDt,
            o.c.dt / o.criticalDt, o.wall, o.wall / o.simTime, o.cpu / o.simTime, o.warnings);
    }
    demos::CsvFile g(seriesCsv, "run,method,dt,time,kinetic,energy_change,dissipated,contacts,drift_mm,tilt_mrad");
    for (const Outcome& o : runs) {
      for (const Sample& s : o.series)
        g.row(o.label, o.c.method, o.c.dt, s.time, s.kinetic, s.energyChange, s.dissipated, s.contacts, s.driftMm,
              s.tiltMrad);
    }
  }
  if (!noPng && !demos::runGnuplot(chartScript(seriesCsv, png, runs, duration))) failed = true;

  // Summary.
  std::cout << "# demo_stack: ten-box tower, " << fmtNum(duration) << " s per run\n\n"
            << "| run | stands | top drift (mm) | top tilt (mrad) | max drift (mm) | E - E0 (J) | dissipated (J) "
               "| ledger error | dt / critical | wall s / sim s | CPU s / sim s | warnings |\n"
            << "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
  for (const Outcome& o : runs) {
    std::cout << "| " << o.label << " | " << (o.stands ? "yes" : (o.status == "ok" ? "no" : o.status)) << " | "
              << fmtNum(o.driftMm) << " | " << fmtNum(o.tiltMrad) << " | " << fmtNum(o.maxDriftMm) << " | "
              << fmtNum(o.energyChange) << " | " << fmtNum(o.dissipated) << " | " << fmtNum(o.ledgerError, 2)
              << " | " << fmtNum(o.c.dt / o.criticalDt, 2) << " | " << fmtNum(o.wall / o.simTime) << " | "
              << fmtNum(o.cpu / o.simTime) << " | " << o.warnings << " |\n";
  }
  std::cout << "\nWarnings:\n";
  for (const Outcome& o : runs)
    for (const std::string& w : o.warningText) std::cout << "- " << o.label << ": " << w << "\n";
  std::cout << "\nTotal wall time " << fmtNum(total) << " s. Files: " << summaryCsv << ", " << seriesCsv
            << (noPng ? "" : ", " + png) << "\n";

  json j;
  j["demo"] = kDemo;
  j["duration"] = duration;
  j["wall_seconds"] = total;
  j["runs"] = json::array();
  for (const Outcome& o : runs) {
    j["runs"].push_back(json{{"method", o.c.method},
                             {"dt", o.c.dt},
                             {"status", o.status},
                             {"stands", o.stands},
                             {"top_drift_mm", numberOrNull(o.driftMm)},
                             {"top_tilt_mrad", numberOrNull(o.tiltMrad)},
                             {"max_drift_mm", numberOrNull(o.maxDriftMm)},
                             {"energy_change_J", numberOrNull(o.energyChange)},
                             {"dissipated_J", numberOrNull(o.dissipated)},
                             {"ledger_error", numberOrNull(o.ledgerError)},
                             {"critical_dt", numberOrNull(o.criticalDt)},
                             {"wall_per_sim_s", numberOrNull(o.wall / o.simTime)},
                             {"cpu_per_sim_s", numberOrNull(o.cpu / o.simTime)},
                             {"warnings", o.warnings}});
  }
  std::cout << j.dump() << "\n";
  return failed ? 1 : 0;
}
