// demo_bounce: an elastic box (flat and tilted) and an elastic sphere dropped on a static plane
// and left to bounce; the rebound height of each bounce for each contact method.
//
// Heights are of the body's centre above its resting height (h for a box lying on a face, r for
// a sphere): for the flat box and the sphere that is the gap under the body. The rebound ratio
// of bounce k is (apex_k - z_rest) / (z_0 - z_rest). A tilted box turns part of its energy into
// spin at each impact, so its apexes fall even for an elastic contact; its mechanical energy at
// the apex, (E - m g z_rest) / (E_0 - m g z_rest) with E = kinetic + m g z, is what an elastic
// contact keeps at 1.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "demo_scene.h"
#include "gnuplot.h"

namespace {

using demos::json;
using bullet_ext::Mat3;
using bullet_ext::Vec3;
constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.81;

constexpr const char* kFooter = R"(WHAT IT SHOWS
  A 0.2 m, 1 kg box (flat, and tilted 10 degrees about x) and a 0.1 m radius, 1 kg sphere
  released at rest with 0.5 m of clearance above a static plane (gravity 9.81 m/s^2),
  restitution 1, friction 0, left to bounce. Methods: volume (power potential, m = 2),
  penetration (penalty kn d at Bullet's manifold points; for the sphere the paper's §3 depth
  along the normal through the centre, which penetration_mpr uses as well, so the sphere runs
  it once), penetration_mpr (boxes: the penalty at libccd's MPR point), bullet (Bullet's
  impulses, restitution 1) at the same dt and at 1/240 s, and volume with restitution 0.5
  (its calibration: the apex ratio of a bounce should be e^2 = 0.25 of the one before).

WRITES (in --out-dir)
  demo_bounce.csv          one row per apex: case, method, bounce, time_s, apex_height_m,
                           apex_ratio, energy_ratio
  demo_bounce_height.csv   the centre height above rest against time (every 10 ms)
  demo_bounce_summary.csv  one row per case and method (the table on stdout)
  demo_bounce.png          apex ratio per bounce (top row) and the mechanical energy at each
                           apex (bottom row), for the flat box, the tilted box and the sphere
  demo_bounce_height.png   the height against time

READING THE CHART
  An elastic contact keeps every apex of the flat box and the sphere at 1 (a flat line at the
  top); a contact that loses or gains energy drifts below or above it, bounce after bounce.
  The dashed line is 0.25^k, what the restitution 0.5 runs should follow. The bottom row
  (energy at the apex) separates energy lost or gained from energy passed into spin or
  sideways motion, which lowers the apex of an elastic contact too (the tilted box, or a flat
  box that starts to rock). Values above 1.6 are off the top. A bounce whose apex gap falls
  under 2 mm (or which never leaves the plane) is not counted.)";

struct Variant {
  std::string name, method;
  double dt = 0, restitution = 1.0;
};

enum class Body { BoxFlat, BoxTilted, Sphere };

struct DropCase {
  std::string name, title;
  Body body = Body::BoxFlat;
  double tilt = 0;           // about world x (rad)
  double z0 = 0, zRest = 0;  // centre heights: release, resting
  double penKn = 0;          // the penetration law's kn
};

struct Apex {
  int bounce = 0;
  double time = 0, height = 0, ratio = 0, energyRatio = 0;
};

struct Result {
  std::string caseName, variant;
  double dt = 0, restitution = 1;
  std::vector<Apex> apexes;
  std::vector<std::pair<double, double>> heights;  // time, centre height above rest
  double maxRelE = 0, criticalDt = 0, wall = 0;
  bool dtWarning = false;
  std::string status;
  std::vector<std::string> warnings;
};

constexpr double kHalf = 0.1, kRadius = 0.1, kMass = 1.0, kClearance = 0.5;
constexpr double kMinGap = 2e-3;  // an apex counts when the body is at least this far above the plane

// The lowest point's height above the plane z = 0.
double lowestPoint(const DropCase& c, const run_scene::BodyState& s) {
  if (c.body == Body::Sphere) return s.X_WU.p.z() - kRadius;
  double lo = 1e300;
  for (int i = 0; i < 8; ++i) {
    const Vec3 corner((i & 1 ? 1 : -1) * kHalf, (i & 2 ? 1 : -1) * kHalf, (i & 4 ? 1 : -1) * kHalf);
    lo = std::min(lo, (s.X_WU * corner).z());
  }
  return lo;
}

// Kinetic plus gravitational energy (the plane at z = 0); both bodies have isotropic inertia.
double mechanicalEnergy(const DropCase& c, const run_scene::BodyState& s) {
  const double I = c.body == Body::Sphere ? 0.4 * kMass * kRadius * kRadius
                                          : kMass * (2 * kHalf) * (2 * kHalf) / 6.0;
  return 0.5 * kMass * s.v.squaredNorm() + 0.5 * I * s.w.squaredNorm() + kMass * kG * s.X_WU.p.z();
}

Result runCase(const DropCase& c, const Variant& var, double duration, double kn) {
  Result r;
  r.caseName = c.name;
  r.variant = var.name;
  r.dt = var.dt;
  r.restitution = var.restitution;
  const long long steps = static_cast<long long>(std::llround(duration / var.dt));
  json doc = demos::sceneDoc(var.method, var.dt, steps, Vec3(0, 0, -kG));
  doc["output_every"] = 1000;
  doc["contact"]["potential"]["kn"] = kn;
  doc["contact"]["restitution"] = var.restitution;
  doc["contact"]["penetration"] = json{{"kn", c.penKn}, {"exponent", 1.0}};
  const Vec3 start(0, 0, c.z0);
  json body = c.body == Body::Sphere
                  ? demos::sphereBody("body", kRadius, kMass, start)
                  : demos::boxBody("body", Vec3::Constant(kHalf), kMass, start, demos::quat(Vec3::UnitX(), c.tilt));
  doc["bodies"].push_back(body);
  doc["bodies"].push_back(demos::planeBody("ground", Vec3::UnitZ(), 0.0));

  // Apexes: vz turns from positive to non-positive, with the body clear of the plane.
  const double E0 = kMass * kG * c.z0, Erest = kMass * kG * c.zRest, drop = c.z0 - c.zRest;
  const long long heightEvery = std::max(1LL, static_cast<long long>(std::llround(0.01 / var.dt)));
  bool havePrev = false;
  run_scene::BodyState prev;
  r.heights.emplace_back(0.0, drop);
  run_scene::RunOptions opt;
  opt.hooks.bodiesEvery = 1;
  opt.hooks.onBodies = [&](long long step, const std::vector<run_scene::BodyState>& states) {
    const run_scene::BodyState& s = states[0];
    const double t = static_cast<double>(step) * var.dt;
    if (step % heightEvery == 0) r.heights.emplace_back(t, s.X_WU.p.z() - c.zRest);
    if (havePrev && prev.v.z() > 0 && s.v.z() <= 0) {
      const bool prevHigher = prev.X_WU.p.z() >= s.X_WU.p.z();
      const run_scene::BodyState& top = prevHigher ? prev : s;
      if (lowestPoint(c, top) > kMinGap) {
        Apex a;
        a.bounce = static_cast<int>(r.apexes.size()) + 1;
        a.time = prevHigher ? t - var.dt : t;
        a.height = top.X_WU.p.z() - c.zRest;
        a.ratio = a.height / drop;
        a.energyRatio = (mechanicalEnergy(c, top) - Erest) / (E0 - Erest);
        r.apexes.push_back(a);
      }
    }
    prev = s;
    havePrev = true;
  };
  const run_scene::RunResult rr = demos::runDoc(doc, opt);
  r.status = rr.summary.value("status", std::string("?"));
  r.wall = demos::summaryNumber(rr.summary, "wall_seconds");
  r.criticalDt = demos::summaryNumber(rr.summary, "critical_dt");
  r.maxRelE = demos::summaryNumber(rr.summary, "max_rel_energy_error");
  for (const auto& w : rr.summary.value("warnings", json::array())) {
    r.warnings.push_back(w.get<std::string>());
    if (r.warnings.back().find("critical time step") != std::string::npos) r.dtWarning = true;
  }
  return r;
}

std::string sci(double x) {
  if (!std::isfinite(x)) return "-";
  char b[40];
  std::snprintf(b, sizeof b, "%.2e", x);
  return b;
}

json num(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

std::string fixed(double x, int digits = 3) {
  if (!std::isfinite(x)) return "-";
  char b[40];
  std::snprintf(b, sizeof b, "%.*f", digits, x);
  return b;
}

// The geometric mean of the apex ratio from one bounce to the next: (r_n / 1)^(1/n).
double perBounce(const Result& r) {
  if (r.apexes.empty()) return std::nan("");
  return std::pow(r.apexes.back().ratio, 1.0 / static_cast<double>(r.apexes.size()));
}

std::string sel(const std::string& c, const std::string& m, int col) {
  return "(strcol(1) eq '" + c + "' && strcol(2) eq '" + m + "' ? $" + std::to_string(col) + " : NaN)";
}

std::string styleOf(const std::string& v) {
  if (v == "volume") return "lc rgb '#1f77b4'";
  if (v == "penetration") return "lc rgb '#ff7f0e'";
  if (v == "penetration_mpr") return "lc rgb '#2ca02c'";
  if (v == "bullet") return "lc rgb '#d62728'";
  if (v == "bullet_240") return "lc rgb '#9467bd'";
  return "lc rgb '#8c564b'";
}

std::string panel(const std::string& csv, const DropCase& c, const std::vector<Variant>& vs, int col,
                  const std::string& title, const std::string& ylabel, bool reference) {
  std::ostringstream s;
  s << "set title '" << title << "'\nset ylabel '" << ylabel << "'\nplot ";
  bool first = true;
  for (const Variant& v : vs) {
    s << (first ? "" : ", \\\n     ") << "'" << csv << "' using (" << sel(c.name, v.name, 3) << "):" << col
      << " with linespoints lw 2 pt 7 ps 0.8 " << styleOf(v.name) << " title '" << v.name << "'";
    first = false;
  }
  if (reference) s << ", \\\n     0.25**x with lines dt 2 lc rgb 'black' title '0.25^k (e = 0.5)'";
  s << "\n";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_bounce: an elastic box (flat and tilted) and an elastic sphere bounce on a plane; the rebound "
      "height of each bounce for the volume model, the penetration penalties and Bullet's impulses."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  double kn = 6.1e9, dt = 1e-4;
  int bounces = 10;
  app.add_option("--out-dir", outDir, "directory for the CSV and PNG files")->capture_default_str();
  app.add_flag("--no-png", noPng, "do not run gnuplot");
  app.add_flag("--quick", quick, "a reduced run (2 bounces) that writes every file");
  app.add_option("--kn", kn, "volume model: power potential kn V^2/2 (N/m^5)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--dt", dt, "time step of every method but bullet_240 (s)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--bounces", bounces, "elastic bounces to simulate")->capture_default_str()->check(CLI::Range(1, 100));
  app.footer(kFooter);
  CLI11_PARSE(app, argc, argv);
  if (quick) {
    bounces = std::min(bounces, 2);
  }

  const auto start = std::chrono::steady_clock::now();
  const double tilt = 10.0 * kPi / 180.0;
  // Penetration kn: 2.5e6 N/m per point for the boxes (a face's 4 manifold points: 1e7 N/m, the
  // volume model's face stiffness kn a^2 = 6.1e9 * 0.04^2), 1e7 N/m for the sphere's one point.
  std::vector<DropCase> cases = {
      {"box_flat", "box, flat", Body::BoxFlat, 0.0, kHalf + kClearance, kHalf, 2.5e6},
      {"box_tilted", "box, tilted 10 deg", Body::BoxTilted, tilt,
       kClearance + kHalf * (std::cos(tilt) + std::sin(tilt)), kHalf, 2.5e6},
      {"sphere", "sphere", Body::Sphere, 0.0, kRadius + kClearance, kRadius, 1e7}};
  const std::vector<Variant> boxVariants = {{"volume", "volume", dt, 1.0},
                                            {"penetration", "penetration", dt, 1.0},
                                            {"penetration_mpr", "penetration_mpr", dt, 1.0},
                                            {"bullet", "bullet", dt, 1.0},
                                            {"bullet_240", "bullet", 1.0 / 240.0, 1.0},
                                            {"volume_e0.5", "volume", dt, 0.5}};
  const std::vector<Variant> sphereVariants = {{"volume", "volume", dt, 1.0},
                                               {"penetration", "penetration", dt, 1.0},
                                               {"bullet", "bullet", dt, 1.0},
                                               {"bullet_240", "bullet", 1.0 / 240.0, 1.0},
                                               {"volume_e0.5", "volume", dt, 0.5}};
  auto variantsOf = [&](const DropCase& c) -> const std::vector<Variant>& {
    return c.body == Body::Sphere ? sphereVariants : boxVariants;
  };
  // The first fall, `bounces` elastic flights, and a little more.
  const double fall = std::sqrt(2.0 * kClearance / kG);
  const double duration = fall * (2.0 * bounces + 1.0) + 0.05;

  std::vector<Result> results;
  try {
    for (const DropCase& c : cases)
      for (const Variant& v : variantsOf(c)) results.push_back(runCase(c, v, duration, kn));
  } catch (const std::exception& e) {
    std::cerr << "demo_bounce: " << e.what() << "\n";
    return 1;
  }

  const std::string csvPath = demos::outputPath(outDir, "demo_bounce.csv");
  const std::string heightPath = demos::outputPath(outDir, "demo_bounce_height.csv");
  try {
    demos::CsvFile csv(csvPath, "case,method,bounce,time_s,apex_height_m,apex_ratio,energy_ratio");
    demos::CsvFile hc(heightPath, "case,method,time_s,height_m");
    demos::CsvFile sum(demos::outputPath(outDir, "demo_bounce_summary.csv"),
                       "case,method,dt,restitution,bounces,apex_ratio_1,apex_ratio_last,per_bounce_ratio,"
                       "energy_ratio_last,max_rel_energy_error,critical_dt,dt_warning,wall_s");
    for (const Result& r : results) {
      for (const Apex& a : r.apexes)
        csv.row(r.caseName, r.variant, a.bounce, a.time, a.height, a.ratio, a.energyRatio);
      for (const auto& [t, z] : r.heights) hc.row(r.caseName, r.variant, t, z);
      const double first = r.apexes.empty() ? std::nan("") : r.apexes.front().ratio;
      const double last = r.apexes.empty() ? std::nan("") : r.apexes.back().ratio;
      const double lastE = r.apexes.empty() ? std::nan("") : r.apexes.back().energyRatio;
      sum.row(r.caseName, r.variant, r.dt, r.restitution, r.apexes.size(), first, last, perBounce(r), lastE,
              r.maxRelE, r.criticalDt, r.dtWarning ? 1 : 0, r.wall);
    }
  } catch (const std::exception& e) {
    std::cerr << "demo_bounce: " << e.what() << "\n";
    return 1;
  }

  // The table.
  std::printf("# demo_bounce\n\n");
  std::printf("0.2 m, 1 kg box and 0.1 m, 1 kg sphere released with %.2f m clearance, gravity %.2f, friction 0; "
              "volume kn = %.3g N/m^5 (power, m = 2), penetration kn = 2.5e6 N/m per point (boxes) and 1e7 N/m "
              "(sphere, §3), dt = %.3g s, %.3g s simulated.\n\n",
              kClearance, kG, kn, dt, duration);
  std::printf("| case | method | e | dt (s) | bounces | apex 1 | apex 2 | apex 3 | apex last | per bounce | "
              "implied e | energy at last apex | max ledger error | wall (s) |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  bool volumeWarned = false, blewUp = false;
  json j;
  j["demo"] = "demo_bounce";
  j["quick"] = quick;
  j["dt"] = dt;
  j["kn_volume"] = kn;
  json byCase = json::object();
  for (const Result& r : results) {
    auto apex = [&](std::size_t i) { return i < r.apexes.size() ? r.apexes[i].ratio : std::nan(""); };
    const double last = r.apexes.empty() ? std::nan("") : r.apexes.back().ratio;
    const double lastE = r.apexes.empty() ? std::nan("") : r.apexes.back().energyRatio;
    const double pb = perBounce(r);
    std::printf("| %s | %s | %.2g | %.3g | %zu | %s | %s | %s | %s | %s | %s | %s | %s | %.2f |\n",
                r.caseName.c_str(), r.variant.c_str(), r.restitution, r.dt, r.apexes.size(),
                fixed(apex(0), 4).c_str(), fixed(apex(1), 4).c_str(), fixed(apex(2), 4).c_str(),
                fixed(last, 4).c_str(), fixed(pb, 4).c_str(), fixed(std::sqrt(pb), 4).c_str(),
                fixed(lastE, 4).c_str(), sci(r.maxRelE).c_str(), r.wall);
    if (r.variant.rfind("volume", 0) == 0 && r.dtWarning) volumeWarned = true;
    if (r.status != "ok") blewUp = true;
    json ratios = json::array();
    for (const Apex& a : r.apexes) ratios.push_back(a.ratio);
    byCase[r.caseName][r.variant] = json{{"bounces", r.apexes.size()},
                                         {"apex_ratios", ratios},
                                         {"per_bounce_ratio", num(pb)},
                                         {"energy_ratio_last_apex", num(lastE)}};
  }
  std::printf("\nper bounce = (apex last)^(1/bounces); implied e = sqrt(per bounce); energy = (E - m g z_rest) / "
              "(E_0 - m g z_rest) at the apex.\n");
  for (const Result& r : results)
    for (const std::string& w : r.warnings)
      std::printf("warning (%s, %s): %s\n", r.caseName.c_str(), r.variant.c_str(), w.c_str());
  if (volumeWarned) std::printf("NOTE: a volume run's critical-step warning fired: lower --dt or --kn.\n");

  bool pngOk = true;
  if (!noPng) {
    std::ostringstream s;
    s << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
      << "set output '" << demos::outputPath(outDir, "demo_bounce.png") << "'\n"
      << "set datafile separator ','\nset multiplot layout 2,3 title 'Drops on a plane from 0.5 m clearance "
      << "(restitution 1 unless named; values above 1.6 are off the top)'\n"
      << "set xlabel 'bounce'\nset grid\nset key top center horizontal maxrows 3 samplen 2 font ',8'\nset xrange [0.5:"
      << bounces + 0.5 << "]\nset yrange [0:1.6]\n";
    for (const DropCase& c : cases)
      s << panel(csvPath, c, variantsOf(c), 6, c.title + ": apex / drop height", "apex ratio", true);
    for (const DropCase& c : cases)
      s << panel(csvPath, c, variantsOf(c), 7, c.title + ": energy at the apex / E_0", "energy ratio", false);
    s << "unset multiplot\n";
    pngOk = demos::runGnuplot(s.str());

    std::ostringstream h;
    h << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
      << "set output '" << demos::outputPath(outDir, "demo_bounce_height.png") << "'\n"
      << "set datafile separator ','\nset multiplot layout 3,1 title 'Height of the centre above its resting "
      << "height'\nset grid\nset key outside right font ',9'\nset ylabel 'height (m)'\nset yrange [0:*]\n";
    for (std::size_t i = 0; i < cases.size(); ++i) {
      h << "set title '" << cases[i].title << "'\n";
      if (i + 1 == cases.size()) h << "set xlabel 'time (s)'\n";
      h << "plot ";
      bool first = true;
      for (const Variant& v : variantsOf(cases[i])) {
        h << (first ? "" : ", \\\n     ") << "'" << heightPath << "' using (" << sel(cases[i].name, v.name, 3)
          << "):4 with lines " << styleOf(v.name) << " lw 1 title '" << v.name << "'";
        first = false;
      }
      h << "\n";
    }
    h << "unset multiplot\n";
    pngOk = demos::runGnuplot(h.str()) && pngOk;
  }

  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("\nwall time %.2f s\n", wall);
  j["volume_dt_warning"] = volumeWarned;
  j["cases"] = byCase;
  j["wall_seconds"] = wall;
  std::cout << j.dump() << std::endl;
  if (blewUp || !pngOk) return 1;
  return 0;
}
