// demo_corner_impact: two spinning cubes meet corner to corner, then edge to edge, in a world
// without gravity, elastic and frictionless; energy, linear and angular momentum before and
// after the impact for each contact method.
//
// Each case is designed at the instant of first contact and run backwards to t = 0: a cube's
// inertia is isotropic, so its free motion is x(t) = x_c + v (t - t_c), R(t) = exp([w] (t - t_c)) R_c
// exactly. At t_c a body's leading feature is its unique extreme set along world x (a corner:
// the body's local image of x lies in an open octant; an edge: one component zero), and the
// two features meet at one point P off both centres, so the impact has a lever arm on each
// body.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <bullet_ext/penetration.h>
#include <bullet_ext/polyhedron.h>

#include "demo_scene.h"
#include "gnuplot.h"

namespace {

using demos::json;
using bullet_ext::Mat3;
using bullet_ext::Vec3;
constexpr double kPi = 3.14159265358979323846;

constexpr const char* kFooter = R"(WHAT IT SHOWS
  Two 0.2 m, 1 kg cubes (convex hulls of their 8 corners, so that Bullet's GJK/EPA gives
  the penetration method its normal), no gravity, restitution 1, friction 0, both spinning:
  (corner) corner meets corner; (edge) edge meets a crossed edge; the contact point lies
  off both centres. Methods: volume (power potential, m = 2), penetration (penalty kn d at
  Bullet's manifold points), penetration_mpr (the same penalty at libccd's MPR point),
  bullet (Bullet's impulses, restitution 1) at the same dt and at 1/240 s. Measured after
  separation: (E_end - E_0)/E_0, |L_end - L_0|/|L_0| (L about the world origin) and
  |p_end - p_0|/|p_0|. The first-contact time of the volume run checks the design (t_c).

WRITES (in --out-dir)
  demo_corner_impact.csv          the energy series around the impact: case, method, step,
                                  time_ms, kinetic, potential (contact), total, rel_energy_error,
                                  contacts, px..pz, Lx..Lz (every few steps in the window)
  demo_corner_impact_summary.csv  one row per case and method (the table on stdout)
  demo_corner_impact.png          the corner case; demo_corner_impact_edge.png the edge case

READING THE CHART
  One panel per method: kinetic, contact potential and total energy (J) against time (ms)
  over the impact. An energy-conserving contact shows kinetic energy turned into potential
  and back with a flat total. The last panel is |E - E_0|/E_0 on a log scale for every method:
  where it settles after the impact is the energy error the table reports.)";

struct Variant {
  std::string name;    // as in the CSV and the table
  std::string method;  // run_scene's contact.method
  double dt = 0;
};

// A body's state at the designed instant of first contact.
struct BodyAtContact {
  Mat3 R = Mat3::Identity();
  Vec3 x = Vec3::Zero(), v = Vec3::Zero(), w = Vec3::Zero();
};

struct ImpactCase {
  std::string name, title;
  BodyAtContact a, b;
  Vec3 P = Vec3::Zero();     // the contact point at t_c
  Vec3 cA = Vec3::Zero(), cB = Vec3::Zero();  // P in A's and B's frames (material points)
  double approachSpeed = 0;  // along x, of A's material point at P relative to B's
  double edgeAngleDeg = 0;   // edge case: angle between the two edges
};

Mat3 about(const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(); }

// The rotation taking unit vector `from` to unit vector `to` (the shortest arc).
Mat3 rotationTaking(const Vec3& from, const Vec3& to) {
  return Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
}

json quatOf(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  return json::array({q.x(), q.y(), q.z(), q.w()});
}

double angleInYz(const Vec3& e) { return std::atan2(e.z(), e.y()); }

// The velocities shared by both cases (world frame); the approach along x is checked per case.
void setVelocities(ImpactCase& c) {
  c.a.v = Vec3(1.0, 0.05, -0.03);
  c.a.w = Vec3(0.5, 1.5, 1.0);
  c.b.v = Vec3(-0.8, -0.02, 0.05);
  c.b.w = Vec3(1.0, -0.5, -2.0);
  const Vec3 vPA = c.a.v + c.a.w.cross(c.P - c.a.x);
  const Vec3 vPB = c.b.v + c.b.w.cross(c.P - c.b.x);
  c.approachSpeed = (vPA - vPB).x();
}

// Corner case: A's (+,+,+) corner leads along +x, B's (-,-,-) corner leads along -x.
ImpactCase cornerCase(double h) {
  ImpactCase c;
  c.name = "corner";
  c.title = "corner to corner";
  const Vec3 x = Vec3::UnitX();
  const Vec3 uA = Vec3(1.0, 0.8, 0.6).normalized();    // world +x in A's frame: an open octant
  const Vec3 uB = -Vec3(0.7, 1.0, 0.85).normalized();  // world -x in B's frame: the opposite octant
  c.a.R = about(x, 0.4) * rotationTaking(uA, x);
  c.b.R = about(x, -0.9) * rotationTaking(uB, -x);
  c.P = Vec3(0.12, 0.03, -0.02);
  c.cA = Vec3(h, h, h);
  c.cB = Vec3(-h, -h, -h);
  c.a.x = c.P - c.a.R * c.cA;
  c.b.x = c.P - c.b.R * c.cB;
  setVelocities(c);
  return c;
}

// Edge case: A's edge {(h, h, s)} (along its z) leads along +x, B's edge {(s, -h, -h)} (along
// its x) leads along -x; both lie in the plane x = P.x at t_c, crossed at 65 degrees, and meet
// at P, 0.4 h and -0.3 h along them from their midpoints.
ImpactCase edgeCase(double h) {
  ImpactCase c;
  c.name = "edge";
  c.title = "edge to edge";
  const Vec3 x = Vec3::UnitX();
  const Vec3 uA = Vec3(1.0, 0.75, 0.0).normalized();
  const Vec3 uB = -Vec3(0.0, 1.0, 0.6).normalized();
  c.a.R = about(x, 0.3) * rotationTaking(uA, x);
  const Mat3 RB0 = rotationTaking(uB, -x);
  const double cross = 65.0 * kPi / 180.0;
  const double twist = angleInYz(c.a.R * Vec3::UnitZ()) + cross - angleInYz(RB0 * Vec3::UnitX());
  c.b.R = about(x, twist) * RB0;
  const Vec3 eA = c.a.R * Vec3::UnitZ(), eB = c.b.R * Vec3::UnitX();
  c.edgeAngleDeg = std::acos(std::clamp(std::abs(eA.dot(eB)), 0.0, 1.0)) * 180.0 / kPi;
  c.P = Vec3(0.12, 0.03, -0.02);
  c.cA = Vec3(h, h, 0.4 * h);
  c.cB = Vec3(-0.3 * h, -h, -h);
  c.a.x = c.P - c.a.R * c.cA;
  c.b.x = c.P - c.b.R * c.cB;
  setVelocities(c);
  return c;
}

// The body at t = 0, t_c before the contact: free motion run backwards.
json bodyAtStart(const std::string& id, const BodyAtContact& s, double h, double tc) {
  const double wn = s.w.norm();
  const Mat3 back = wn > 0 ? about(s.w, -wn * tc) : Mat3::Identity();
  json b = demos::boxHullBody(id, Vec3::Constant(h), 1.0, s.x - s.v * tc, quatOf(back * s.R));
  b["linear_velocity"] = demos::vec(s.v);
  b["angular_velocity"] = demos::vec(s.w);
  return b;
}

struct Sample {
  long long step = 0;
  double time = 0, kinetic = 0, potential = 0, total = 0;
  int contacts = 0;
  Vec3 p = Vec3::Zero(), L = Vec3::Zero();
};

struct Result {
  std::string caseName, variant, method;
  double dt = 0;
  long long steps = 0;
  std::vector<Sample> series;
  double firstContact = -1, lastContact = -1;  // s; -1: no contact
  bool separated = false;
  double E0 = 0, Eend = 0, relE = 0, maxRelE = 0, relL = 0, relP = 0;
  double criticalDt = 0;
  double maxDepth = 0;  // m: the largest penetration depth of the two cubes (EPA)
  bool dtWarning = false;
  std::vector<std::string> warnings;
  double wall = 0;
  std::string status;
};

Result runCase(const ImpactCase& c, const Variant& var, double h, double tc, double duration, double kn,
               double penKn) {
  Result r;
  r.caseName = c.name;
  r.variant = var.name;
  r.method = var.method;
  r.dt = var.dt;
  r.steps = static_cast<long long>(std::llround(duration / var.dt));
  json doc = demos::sceneDoc(var.method, var.dt, r.steps, Vec3::Zero());
  doc["contact"]["potential"]["kn"] = kn;
  doc["contact"]["penetration"] = json{{"kn", penKn}, {"exponent", 1.0}};
  doc["bodies"].push_back(bodyAtStart("a", c.a, h, tc));
  doc["bodies"].push_back(bodyAtStart("b", c.b, h, tc));

  run_scene::RunOptions opt;
  opt.hooks.onRow = [&r](const run_scene::SeriesRow& row) {
    Sample s;
    s.step = row.step;
    s.time = row.time;
    s.kinetic = row.kinetic;
    s.potential = row.contact;
    s.total = row.total;
    s.contacts = row.contacts;
    s.p = row.p;
    s.L = row.L;
    r.series.push_back(s);
  };
  // The cubes' penetration depth (EPA: the smallest separating translation) at every step.
  const bullet_ext::ConvexPolyhedron cube = bullet_ext::makeBox(Vec3::Constant(h));
  bullet_ext::PenetrationDef pd = bullet_ext::defaultPenetrationDef();
  pd.solver = bullet_ext::PenetrationSolver::Epa;
  opt.hooks.bodiesEvery = 1;
  opt.hooks.onBodies = [&](long long, const std::vector<run_scene::BodyState>& st) {
    const bullet_ext::Penetration3 q = bullet_ext::computePenetration3(cube, cube, st[0].X_WU.inverse() * st[1].X_WU, pd);
    if (q.intersecting) r.maxDepth = std::max(r.maxDepth, q.depth);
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
  if (r.series.empty()) return r;

  // Contact interval, and the state after it. Penalty methods: rows with an active pair.
  // bullet counts manifolds whose points may lie apart (within Bullet's breaking threshold),
  // so its contact is where an impulse acts: rows whose kinetic energy changed.
  const bool impulses = var.method == "bullet";
  const double tiny = 1e-12 * std::abs(r.series.front().total);
  for (std::size_t i = 0; i < r.series.size(); ++i) {
    const Sample& s = r.series[i];
    const bool touching = impulses ? i > 0 && std::abs(s.kinetic - r.series[i - 1].kinetic) > tiny : s.contacts > 0;
    if (!touching) continue;
    if (r.firstContact < 0) r.firstContact = s.time;
    r.lastContact = s.time;
  }
  const Sample& first = r.series.front();
  const Sample& last = r.series.back();
  r.separated = r.firstContact >= 0 && r.lastContact < last.time - 0.1 * (last.time - r.firstContact);
  r.E0 = first.total;
  r.Eend = last.total;
  r.relE = (r.Eend - r.E0) / r.E0;
  r.relL = (last.L - first.L).norm() / first.L.norm();
  r.relP = (last.p - first.p).norm() / first.p.norm();
  return r;
}

std::string sci(double x, int digits = 2) {
  if (!std::isfinite(x)) return "n/a";
  char b[40];
  std::snprintf(b, sizeof b, "%.*e", digits, x);
  return b;
}

json num(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

// One chart per case: a panel per method (energies over the impact window) and a panel of
// |E - E_0|/E_0 for all methods.
std::string chartScript(const std::string& csv, const std::string& png, const ImpactCase& c,
                        const std::vector<Variant>& variants, double t0ms, double t1ms, double yMax,
                        const std::string& setup) {
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
    << "set output '" << png << "'\n"
    << "set datafile separator ','\n"
    << "set multiplot layout 2,3 title 'Two spinning 0.2 m cubes, " << c.title
    << " (no gravity, elastic, frictionless): " << setup << "'\n"
    << "set xrange [" << t0ms << ":" << t1ms << "]\n"
    << "set xlabel 'time (ms)'\nset grid\nset key top right font ',9'\n";
  auto sel = [&](const std::string& v, int col) {
    return "(strcol(1) eq '" + c.name + "' && strcol(2) eq '" + v + "' ? $" + std::to_string(col) + " : NaN)";
  };
  for (const Variant& v : variants) {
    char dt[40];
    std::snprintf(dt, sizeof dt, "%.3g", v.dt);
    const bool impulses = v.method == "bullet";
    s << "set title '" << v.name << " (dt " << dt << " s" << (impulses ? "; impulses, no potential" : "") << ")'\n"
      << "set ylabel 'kinetic, total (J)'\nset ytics nomirror\nunset logscale y\nset yrange [0:" << yMax
      << "]\nset format y '%g'\nset key at graph 0.03, graph 0.62 left Left reverse samplen 2 font ',9'\n";
    if (impulses) {
      s << "unset y2label\nunset y2tics\n";
    } else {
      s << "set y2label 'potential (J)'\nset y2tics\nset y2range [0:*]\n";
    }
    s << "plot '" << csv << "' using 4:" << sel(v.name, 5) << " with lines lw 2 title 'kinetic', \\\n"
      << "     '' using 4:" << sel(v.name, 7) << " with lines lw 2 dt 2 title 'total'";
    if (!impulses)
      s << ", \\\n     '' using 4:" << sel(v.name, 6)
        << " axes x1y2 with lines lw 2 title 'potential (right axis)'";
    s << "\n";
  }
  s << "set title '|E - E_0| / E_0, every method'\nset ylabel 'relative energy error'\nunset y2label\n"
    << "unset y2tics\nset ytics mirror\n"
    << "set logscale y\nset yrange [1e-16:1e4]\nset format y '%.0e'\n"
    << "set key default\nset key inside top left maxrows 3 Left reverse samplen 2 font ',9'\n"
    << "plot ";
  for (std::size_t i = 0; i < variants.size(); ++i) {
    s << (i ? ", \\\n     " : "") << "'" << csv << "' using 4:(abs(" << sel(variants[i].name, 8)
      << ")) with lines lw 2 title '" << variants[i].name << "'";
  }
  s << "\nunset multiplot\n";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_corner_impact: two spinning cubes meet corner to corner and edge to edge (no gravity, "
      "elastic, frictionless); energy, angular and linear momentum across the impact for the volume "
      "model, the two penetration penalties and Bullet's impulses."};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  double kn = 1e16, penKn = 1e5, dt = 1e-5;
  app.add_option("--out-dir", outDir, "directory for the CSV and PNG files")->capture_default_str();
  app.add_flag("--no-png", noPng, "do not run gnuplot");
  app.add_flag("--quick", quick, "a reduced run (larger dt, shorter tail) that writes every file");
  app.add_option("--kn", kn, "volume model: power potential kn V^2/2 (N/m^5)")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--pen-kn", penKn, "penetration methods: F = kn d per point (N/m)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--dt", dt, "time step of every method but bullet_240 (s)")->capture_default_str()->check(CLI::PositiveNumber);
  app.footer(kFooter);
  CLI11_PARSE(app, argc, argv);

  const auto start = std::chrono::steady_clock::now();
  const double h = 0.1;           // half extent (m)
  const double tc = 0.03;         // designed first contact (s)
  const double duration = quick ? 0.07 : 0.1;
  if (quick) dt = std::max(dt, 5e-5);

  const std::vector<ImpactCase> cases = {cornerCase(h), edgeCase(h)};
  const std::vector<Variant> variants = {{"volume", "volume", dt},
                                         {"penetration", "penetration", dt},
                                         {"penetration_mpr", "penetration_mpr", dt},
                                         {"bullet", "bullet", dt},
                                         {"bullet_240", "bullet", 1.0 / 240.0}};
  for (const ImpactCase& c : cases) {
    if (c.approachSpeed <= 0) {
      std::cerr << "demo_corner_impact: case " << c.name << " does not approach at t_c\n";
      return 1;
    }
  }

  std::vector<Result> results;
  try {
    for (const ImpactCase& c : cases)
      for (const Variant& v : variants) results.push_back(runCase(c, v, h, tc, duration, kn, penKn));
  } catch (const std::exception& e) {
    std::cerr << "demo_corner_impact: " << e.what() << "\n";
    return 1;
  }

  // The CSV: every method's series over each case's impact window, thinned to ~400 rows per run.
  const std::string csvName = "demo_corner_impact.csv";
  const std::string csvPath = demos::outputPath(outDir, csvName);
  std::vector<std::pair<double, double>> windows;  // ms, per case
  try {
    demos::CsvFile csv(csvPath,
                       "case,method,step,time_ms,kinetic,potential,total,rel_energy_error,contacts,px,py,pz,Lx,"
                       "Ly,Lz");
    for (const ImpactCase& c : cases) {
      double t0 = 1e9, t1 = -1e9;
      for (const Result& r : results) {
        if (r.caseName != c.name || r.firstContact < 0) continue;
        t0 = std::min(t0, r.firstContact);
        t1 = std::max(t1, r.lastContact);
      }
      if (t1 < t0) t0 = t1 = tc;
      const double pad = std::max(0.3 * (t1 - t0), 2e-3);
      const double w0 = std::max(0.0, t0 - pad), w1 = std::min(duration, t1 + pad);
      windows.emplace_back(1e3 * w0, 1e3 * w1);
      for (const Result& r : results) {
        if (r.caseName != c.name) continue;
        const long long every = std::max(1LL, static_cast<long long>((w1 - w0) / r.dt / 400.0));
        for (std::size_t i = 0; i < r.series.size(); ++i) {
          const Sample& s = r.series[i];
          const bool inside = s.time >= w0 - r.dt && s.time <= w1 + r.dt;
          const bool edge = i == 0 || i + 1 == r.series.size();
          if (!edge && !(inside && s.step % every == 0)) continue;
          csv.row(c.name, r.variant, s.step, 1e3 * s.time, s.kinetic, s.potential, s.total,
                  (s.total - r.E0) / r.E0, s.contacts, s.p.x(), s.p.y(), s.p.z(), s.L.x(), s.L.y(), s.L.z());
        }
      }
    }
    demos::CsvFile sum(demos::outputPath(outDir, "demo_corner_impact_summary.csv"),
                       "case,method,dt,steps,first_contact_s,last_contact_s,separated,E0,E_end,rel_energy_error,"
                       "max_rel_energy_error,rel_L_error,rel_p_error,max_depth_m,critical_dt,dt_warning,wall_s");
    for (const Result& r : results)
      sum.row(r.caseName, r.variant, r.dt, r.steps, r.firstContact, r.lastContact, r.separated ? 1 : 0, r.E0,
              r.Eend, r.relE, r.maxRelE, r.relL, r.relP, r.maxDepth, r.criticalDt, r.dtWarning ? 1 : 0, r.wall);
  } catch (const std::exception& e) {
    std::cerr << "demo_corner_impact: " << e.what() << "\n";
    return 1;
  }

  // The table.
  std::printf("# demo_corner_impact\n\n");
  std::printf("Two 0.2 m, 1 kg cube hulls, no gravity, elastic, frictionless; volume kn = %.3g N/m^5 (power, "
              "m = 2), penetration kn = %.3g N/m (F = kn d), dt = %.3g s, designed first contact t_c = %.3g s, "
              "run %.3g s.\n\n",
              kn, penKn, dt, tc, duration);
  for (const ImpactCase& c : cases) {
    std::printf("%s: contact point P = (%.3f, %.3f, %.3f) m, approach speed at P %.3f m/s", c.title.c_str(),
                c.P.x(), c.P.y(), c.P.z(), c.approachSpeed);
    if (c.name == "edge") std::printf(", edges crossed at %.1f deg", c.edgeAngleDeg);
    std::printf("\n");
  }
  std::printf("\n| case | method | dt (s) | first contact (s) | contact (ms) | max depth (mm) | (E_end-E_0)/E_0 | max |E-E_0|/E_0 | "
              "|dL|/|L_0| | |dp|/|p_0| | critical dt (s) | wall (s) |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  bool volumeWarned = false, allSeparated = true, blewUp = false;
  for (const Result& r : results) {
    const double contactMs = r.firstContact >= 0 ? 1e3 * (r.lastContact - r.firstContact + r.dt) : 0.0;
    std::printf("| %s | %s | %.3g | %.5f | %.2f | %.2f | %s | %s | %s | %s | %s | %.2f |\n", r.caseName.c_str(),
                r.variant.c_str(), r.dt, r.firstContact, contactMs, 1e3 * r.maxDepth, sci(r.relE).c_str(), sci(r.maxRelE).c_str(),
                sci(r.relL).c_str(), sci(r.relP).c_str(), r.criticalDt > 0 ? sci(r.criticalDt).c_str() : "-",
                r.wall);
    if (r.method == "volume" && r.dtWarning) volumeWarned = true;
    if (!r.separated) allSeparated = false;
    if (r.status != "ok") blewUp = true;
  }
  std::printf("\n");
  for (const Result& r : results)
    for (const std::string& w : r.warnings)
      std::printf("warning (%s, %s): %s\n", r.caseName.c_str(), r.variant.c_str(), w.c_str());
  if (volumeWarned) std::printf("NOTE: the volume run's critical-step warning fired: lower --dt or --kn.\n");
  if (!allSeparated) std::printf("NOTE: some run ended in contact (not separated): its end figures are not final.\n");

  // Charts: energies from 0 to above the largest total seen in the case.
  auto yMaxOf = [&](const std::string& name) {
    double m = 0;
    for (const Result& r : results)
      if (r.caseName == name)
        for (const Sample& x : r.series) m = std::max(m, x.total);
    return 1.15 * m;
  };
  bool pngOk = true;
  if (!noPng) {
    char setup[160];
    std::snprintf(setup, sizeof setup, "kn %.3g (volume), %.3g (penalty), dt %.3g s", kn, penKn, dt);
    for (std::size_t i = 0; i < cases.size(); ++i) {
      const std::string png = i == 0 ? "demo_corner_impact.png" : "demo_corner_impact_" + cases[i].name + ".png";
      pngOk = demos::runGnuplot(chartScript(csvPath, demos::outputPath(outDir, png), cases[i], variants,
                                            windows[i].first, windows[i].second, yMaxOf(cases[i].name), setup)) &&
              pngOk;
    }
  }

  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("\nwall time %.2f s\n", wall);
  json j;
  j["demo"] = "demo_corner_impact";
  j["quick"] = quick;
  j["dt"] = dt;
  j["kn_volume"] = kn;
  j["kn_penetration"] = penKn;
  j["volume_dt_warning"] = volumeWarned;
  j["all_separated"] = allSeparated;
  json byCase = json::object();
  for (const Result& r : results) {
    byCase[r.caseName][r.variant] = json{{"dt", r.dt},
                                         {"first_contact_s", num(r.firstContact)},
                                         {"max_depth_m", num(r.maxDepth)},
                                         {"rel_energy_error", num(r.relE)},
                                         {"max_rel_energy_error", num(r.maxRelE)},
                                         {"rel_L_error", num(r.relL)},
                                         {"rel_p_error", num(r.relP)}};
  }
  j["cases"] = byCase;
  j["wall_seconds"] = wall;
  std::cout << j.dump() << std::endl;
  if (blewUp || !pngOk) return 1;
  return 0;
}
