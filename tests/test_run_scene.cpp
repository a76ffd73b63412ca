// The run_scene command-line contract: runs the built binary on the shipped scenes and on
// scenes written here, and checks its CSV series, its JSON summary, its error reports and
// its exit statuses.
//
// Expected values come from the scene files themselves (m g h), from closed forms (free
// fall under symplectic Euler, inertia of a tetrahedron, an L of two boxes, a triangle
// lamina) or from conservation laws; none is computed with bullet_ext.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "testing/scratch_files.h"

#ifndef RUN_SCENE_PATH
#error "RUN_SCENE_PATH must name the run_scene binary"
#endif
#ifndef SCENES_DIR
#error "SCENES_DIR must name demos/scenes"
#endif

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::vector<std::string> kMethods = {"volume", "penetration", "bullet"};
const std::vector<std::string> kRequiredColumns = {"step",
                                                   "time",
                                                   "kinetic",
                                                   "potential_gravity",
                                                   "potential_contact",
                                                   "dissipated",
                                                   "total",
                                                   "contacts",
                                                   "px",
                                                   "py",
                                                   "pz",
                                                   "Lx",
                                                   "Ly",
                                                   "Lz"};

// ---------------------------------------------------------------------------------------
// Running the tool

using bullet_ext::testing::quoted;
using bullet_ext::testing::readFile;
using bullet_ext::testing::scratchDir;
using bullet_ext::testing::scratchFile;
using bullet_ext::testing::writeFile;

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  int column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  double at(std::size_t row, const std::string& name) const {
    return rows[row][static_cast<std::size_t>(column(name))];
  }
};

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, sep)) out.push_back(cell);
  return out;
}

Csv parseCsv(const std::string& text) {
  Csv csv;
  std::istringstream s(text);
  std::string line;
  if (!std::getline(s, line)) return csv;
  csv.header = split(line, ',');
  while (std::getline(s, line)) {
    std::vector<double> row;
    for (const std::string& cell : split(line, ','))
      row.push_back(std::strtod(cell.c_str(), nullptr));
    EXPECT_EQ(row.size(), csv.header.size()) << line;
    csv.rows.push_back(row);
  }
  return csv;
}

struct SceneRun {
  int status = -1;
  std::string out, err;
  json summary;  // the last line of stdout
  Csv csv;       // when --out was asked for
};

// Runs `run_scene <args>` (already quoted as needed); with `csv`, adds --out and reads it.
SceneRun runArgs(const std::string& args, bool csv = false, bool summary = true) {
  const fs::path outFile = scratchFile("out"), errFile = scratchFile("err"),
                 csvFile = scratchFile("csv");
  std::string cmd = quoted(RUN_SCENE_PATH) + " " + args;
  if (csv) cmd += " --out " + quoted(csvFile.string());
  cmd += " > " + quoted(outFile.string()) + " 2> " + quoted(errFile.string());
  const int rc = std::system(cmd.c_str());
  SceneRun r;
  r.status = (rc != -1 && WIFEXITED(rc)) ? WEXITSTATUS(rc) : -1;
  r.out = readFile(outFile);
  r.err = readFile(errFile);
  if (summary && !r.out.empty()) {
    std::string last = r.out;
    if (last.back() == '\n') last.pop_back();
    const std::size_t nl = last.rfind('\n');
    if (nl != std::string::npos) last = last.substr(nl + 1);
    try {
      r.summary = json::parse(last);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "the last line of stdout is not JSON (" << e.what() << "): " << last;
    }
  }
  if (csv) r.csv = parseCsv(readFile(csvFile));
  return r;
}

SceneRun runScene(const fs::path& scene, const std::string& extra = "", bool csv = false) {
  return runArgs(quoted(scene.string()) + " " + extra, csv);
}

SceneRun runDoc(const json& doc, const std::string& extra = "", bool csv = false) {
  const fs::path in = scratchFile("scene");
  writeFile(in, doc.dump(2));
  return runScene(in, extra, csv);
}

fs::path scenePath(const std::string& name) {
  return fs::path(SCENES_DIR) / name;
}
json loadScene(const std::string& name) {
  return json::parse(readFile(scenePath(name)));
}

double num(const json& j) {
  if (!j.is_number()) {
    ADD_FAILURE() << "expected a number, got " << j.dump();
    return kNaN;
  }
  return j.get<double>();
}
Vec3 v3(const json& j) {
  if (!j.is_array() || j.size() != 3) {
    ADD_FAILURE() << "expected a 3-vector, got " << j.dump();
    return Vec3::Constant(kNaN);
  }
  return {num(j[0]), num(j[1]), num(j[2])};
}

std::string warningsOf(const json& summary) {
  std::string all;
  if (summary.contains("warnings"))
    for (const json& w : summary["warnings"]) all += w.get<std::string>() + "\n";
  return all;
}

json summaryBody(const json& summary, const std::string& id) {
  for (const json& b : summary["bodies"])
    if (b["id"] == id) return b;
  ADD_FAILURE() << "no body " << id << " in the summary";
  return json::object();
}

void expectRequiredHeader(const Csv& csv) {
  ASSERT_GE(csv.header.size(), kRequiredColumns.size());
  for (std::size_t i = 0; i < kRequiredColumns.size(); ++i)
    EXPECT_EQ(csv.header[i], kRequiredColumns[i]) << i;
}

// ---------------------------------------------------------------------------------------
// box_drop: the energy's reference, the series' layout and what a row describes

TEST(RunSceneBoxDrop, VolumeLedgerMatchesTheSceneAndFreeFall) {
  const json scene = loadScene("box_drop.json");
  const SceneRun r = runScene(scenePath("box_drop.json"), "--method volume", true);
  ASSERT_EQ(r.status, 0) << r.err;
  const json& s = r.summary;
  EXPECT_EQ(s["method"], "volume");

  // The energy at rest before the drop, from the file: m g z (+ kinetic), the plane static.
  const Vec3 g = v3(scene["gravity"]);
  const double dt = num(scene["dt"]);
  const long long steps = scene["steps"].get<long long>();
  const long long every = scene["output_every"].get<long long>();
  double expectedE0 = 0, mass = 0, z0 = 0;
  for (const json& b : scene["bodies"]) {
    if (b["shape"] == "plane" || num(b["mass"]) == 0) continue;
    mass = num(b["mass"]);
    const Vec3 x = v3(b["position"]);
    z0 = x.z();
    const Vec3 v = b.contains("linear_velocity") ? v3(b["linear_velocity"]) : Vec3::Zero();
    expectedE0 += -mass * g.dot(x) + 0.5 * mass * v.squaredNorm();
  }
  ASSERT_GT(expectedE0, 0);
  EXPECT_NEAR(num(s["energy_initial"]), expectedE0, 1e-12 * expectedE0);
  EXPECT_LT(num(s["max_rel_energy_error"]), 0.01);
  EXPECT_GT(num(s["max_rel_energy_error"]), 0.0);  // it is measured, not assumed
  EXPECT_NEAR(num(s["energy_final"]), expectedE0, 0.01 * expectedE0);
  EXPECT_NEAR(num(s["sim_time"]), static_cast<double>(steps) * dt, 1e-12);
  EXPECT_TRUE(s["warnings"].is_array());
  EXPECT_TRUE(s["warnings"].empty()) << s["warnings"].dump();
  EXPECT_GT(num(s["critical_dt"]), dt);
  EXPECT_GE(num(s["max_overlap_ratio"]), 0.0);
  for (const char* key :
       {"steps", "wall_seconds", "energy_initial", "energy_final", "max_rel_energy_error"})
    EXPECT_TRUE(s.contains(key)) << key;
  // stderr is not a terminal here: no progress, and this scene has no warnings.
  EXPECT_TRUE(r.err.empty()) << r.err;

  // The series: the required columns first, rows every output_every steps, and the last.
  const Csv& csv = r.csv;
  expectRequiredHeader(csv);
  ASSERT_GE(csv.rows.size(), 3u);
  EXPECT_EQ(csv.at(0, "step"), 0);
  for (std::size_t i = 1; i + 1 < csv.rows.size(); ++i)
    EXPECT_EQ(csv.at(i, "step") - csv.at(i - 1, "step"), static_cast<double>(every)) << i;
  EXPECT_EQ(csv.at(csv.rows.size() - 1, "step"), static_cast<double>(steps));
  EXPECT_EQ(csv.rows.size(), static_cast<std::size_t>(steps / every + 1));

  bool bounced = false;
  const double tImpact = std::sqrt(2 * (z0 - 0.1) / 9.81);  // the box's half height is 0.1
  for (std::size_t i = 0; i < csv.rows.size(); ++i) {
    const double n = csv.at(i, "step"), t = csv.at(i, "time");
    EXPECT_NEAR(t, n * dt, 1e-12);
    for (const char* c : {"px", "py", "pz", "Lx", "Ly", "Lz", "kinetic", "total"})
      EXPECT_TRUE(std::isfinite(csv.at(i, c))) << c << " row " << i;
    EXPECT_NEAR(csv.at(i, "total"),
                csv.at(i, "kinetic") + csv.at(i, "potential_gravity") +
                    csv.at(i, "potential_contact") + csv.at(i, "dissipated"),
                1e-12 * expectedE0);
    // Straight drop: no sideways momentum, no angular momentum.
    EXPECT_NEAR(csv.at(i, "px"), 0.0, 1e-12);
    EXPECT_NEAR(csv.at(i, "py"), 0.0, 1e-12);
    EXPECT_LT(Vec3(csv.at(i, "Lx"), csv.at(i, "Ly"), csv.at(i, "Lz")).norm(), 1e-10);
    if (t < 0.9 * tImpact) {
      // Free fall under symplectic Euler, state after n steps: v = -g n dt,
      // z = z0 - g dt² n(n+1)/2. A row describes the state after `step` steps.
      const double gz = 9.81;
      const double v = -gz * n * dt;
      const double z = z0 - gz * dt * dt * n * (n + 1) / 2;
      EXPECT_NEAR(csv.at(i, "pz"), mass * v, 1e-9) << "row " << i;
      EXPECT_NEAR(csv.at(i, "kinetic"), 0.5 * mass * v * v, 1e-9) << "row " << i;
      EXPECT_NEAR(csv.at(i, "potential_gravity"), mass * gz * z, 1e-9) << "row " << i;
      EXPECT_EQ(csv.at(i, "contacts"), 0) << "row " << i;
    }
    if (csv.at(i, "contacts") > 0) {
      EXPECT_GT(csv.at(i, "potential_contact"), 0.0);
    }
    if (t > tImpact && csv.at(i, "pz") > 0.5) bounced = true;
  }
  EXPECT_TRUE(bounced) << "the box comes back up";
  // An elastic bounce: the box climbs back to (about) its starting height.
  double zmaxAfter = 0;
  for (std::size_t i = 0; i < csv.rows.size(); ++i)
    if (csv.at(i, "time") > 1.5 * tImpact)
      zmaxAfter = std::max(zmaxAfter, csv.at(i, "potential_gravity") / (mass * 9.81));
  EXPECT_NEAR(zmaxAfter, z0, 0.01 * z0);
}

TEST(RunSceneBoxDrop, BulletMethodReportsItsOwnContactsAndNoLedger) {
  const SceneRun r = runScene(scenePath("box_drop.json"), "--method bullet --steps 20000", true);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.summary["method"], "bullet");
  expectRequiredHeader(r.csv);
  bool touched = false;
  for (std::size_t i = 0; i < r.csv.rows.size(); ++i) {
    EXPECT_EQ(r.csv.at(i, "potential_contact"), 0.0);
    EXPECT_EQ(r.csv.at(i, "dissipated"), 0.0);
    touched = touched || r.csv.at(i, "contacts") > 0;
  }
  EXPECT_TRUE(touched) << "Bullet's manifold with points is counted";
  EXPECT_NEAR(num(r.summary["energy_initial"]), 1.0 * 9.81 * 0.2, 1e-12);
}

// ---------------------------------------------------------------------------------------
// corner_impact: conservation in a closed elastic system

TEST(RunSceneCornerImpact, MomentumAngularMomentumAndEnergyAreConserved) {
  const SceneRun r = runScene(scenePath("corner_impact.json"), "--method volume", true);
  ASSERT_EQ(r.status, 0) << r.err;
  const Csv& csv = r.csv;
  expectRequiredHeader(csv);
  ASSERT_GE(csv.rows.size(), 10u);
  auto p = [&](std::size_t i) { return Vec3(csv.at(i, "px"), csv.at(i, "py"), csv.at(i, "pz")); };
  auto L = [&](std::size_t i) { return Vec3(csv.at(i, "Lx"), csv.at(i, "Ly"), csv.at(i, "Lz")); };
  // Independently: p0 and L0 from the file (cubes, so the spin is I ω with I = m (2h)²/6).
  const json scene = loadScene("corner_impact.json");
  Vec3 p0 = Vec3::Zero(), L0 = Vec3::Zero();
  for (const json& b : scene["bodies"]) {
    const double m = num(b["mass"]), h = num(b["half_extents"][0]);
    const Vec3 x = v3(b["position"]), v = v3(b["linear_velocity"]), w = v3(b["angular_velocity"]);
    p0 += m * v;
    L0 += x.cross(m * v) + m * (2 * h) * (2 * h) / 6.0 * w;
  }
  EXPECT_LE((p(0) - p0).norm(), 1e-12 * p0.norm());
  EXPECT_LE((L(0) - L0).norm(), 1e-12 * L0.norm());
  bool collided = false;
  for (std::size_t i = 0; i < csv.rows.size(); ++i) {
    EXPECT_LE((p(i) - p0).norm(), 1e-10 * p0.norm()) << "row " << i;
    EXPECT_LE((L(i) - L0).norm(), 1e-9 * L0.norm()) << "row " << i;
    collided = collided || csv.at(i, "contacts") > 0;
  }
  EXPECT_TRUE(collided);
  EXPECT_EQ(csv.at(csv.rows.size() - 1, "contacts"), 0) << "they separated";
  EXPECT_LT(num(r.summary["max_rel_energy_error"]), 0.02);
  // The impact changed the motion: b no longer moves at its initial velocity.
  const Vec3 vb = v3(summaryBody(r.summary, "b")["linear_velocity"]);
  EXPECT_GT((vb - Vec3(-0.6, 0, 0)).norm(), 0.05);
}

// ---------------------------------------------------------------------------------------
// Every shipped scene with every method

TEST(RunSceneExamples, EverySceneRunsWithEveryMethod) {
  const std::vector<std::string> expected = {"box_drop.json", "tower10.json", "corner_impact.json",
                                             "incline.json",  "hulls.json",   "compound_l.json",
                                             "planar_2d.json", "shapes.json"};
  for (const std::string& name : expected) EXPECT_TRUE(fs::exists(scenePath(name))) << name;
  int scenes = 0;
  for (const auto& entry : fs::directory_iterator(SCENES_DIR)) {
    if (entry.path().extension() != ".json") continue;
    ++scenes;
    const json scene = json::parse(readFile(entry.path()));
    const double dt = num(scene["dt"]);
    const long long steps = scene["steps"].get<long long>();
    for (const std::string& method : kMethods) {
      SCOPED_TRACE(entry.path().filename().string() + " " + method);
      const auto start = std::chrono::steady_clock::now();
      const SceneRun r = runScene(entry.path(), "--method " + method, true);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      ASSERT_EQ(r.status, 0) << r.err;
      EXPECT_EQ(r.summary["method"], method);
      EXPECT_EQ(r.summary["status"], "ok");
      EXPECT_EQ(r.summary["steps"].get<long long>(), steps);
      EXPECT_NEAR(num(r.summary["sim_time"]), static_cast<double>(steps) * dt, 1e-12);
      EXPECT_TRUE(std::isfinite(num(r.summary["max_rel_energy_error"])));
      EXPECT_EQ(r.summary["bodies"].size(), scene["bodies"].size());
      EXPECT_LT(seconds, 10.0) << "an example should take a few seconds at most";
      expectRequiredHeader(r.csv);
      EXPECT_EQ(r.csv.at(r.csv.rows.size() - 1, "step"), static_cast<double>(steps));
      for (const json& b : r.summary["bodies"]) {
        for (const char* key :
             {"id", "position", "orientation", "linear_velocity", "angular_velocity"})
          EXPECT_TRUE(b.contains(key)) << key;
        EXPECT_TRUE(v3(b["position"]).allFinite()) << b.dump();
      }
      RecordProperty(entry.path().stem().string() + "_" + method,
                     "energy error " + std::to_string(num(r.summary["max_rel_energy_error"])) +
                         ", wall " + std::to_string(num(r.summary["wall_seconds"])) + " s");
    }
  }
  EXPECT_GE(scenes, 8);
}

// What the examples show, beyond running: the tower stands, the slider slides and the
// sticker sticks (materials reach both the contact world and Bullet), the L rests on its leg.
TEST(RunSceneExamples, OutcomesAreRight) {
  for (const std::string& method : kMethods) {
    SCOPED_TRACE(method);
    const SceneRun tower = runScene(scenePath("tower10.json"), "--method " + method);
    ASSERT_EQ(tower.status, 0) << tower.err;
    const Vec3 top = v3(summaryBody(tower.summary, "box9")["position"]);
    EXPECT_NEAR(top.z(), 1.9, 0.01);
    EXPECT_LT(std::hypot(top.x(), top.y()), 0.01);

    const SceneRun incline = runScene(scenePath("incline.json"), "--method " + method);
    ASSERT_EQ(incline.status, 0) << incline.err;
    const json scene = loadScene("incline.json");
    const Vec3 slider0 = v3(scene["bodies"][1]["position"]),
               sticker0 = v3(scene["bodies"][2]["position"]);
    EXPECT_GT((v3(summaryBody(incline.summary, "slider")["position"]) - slider0).norm(), 0.5);
    EXPECT_LT((v3(summaryBody(incline.summary, "sticker")["position"]) - sticker0).norm(), 0.01);

    const SceneRun L = runScene(scenePath("compound_l.json"), "--method " + method);
    ASSERT_EQ(L.status, 0) << L.err;
    EXPECT_NEAR(v3(summaryBody(L.summary, "L")["position"]).z(), 0.05, 3e-3);
  }
  // The volume model's incline: a = g (sin 30 - 0.3 cos 30) from rest, s = a t² / 2.
  const SceneRun incline = runScene(scenePath("incline.json"), "--method volume");
  const double a = 9.81 * (0.5 - 0.3 * std::sqrt(3.0) / 2), t = num(incline.summary["sim_time"]);
  const json scene = loadScene("incline.json");
  const double s =
      (v3(summaryBody(incline.summary, "slider")["position"]) - v3(scene["bodies"][1]["position"]))
          .norm();
  EXPECT_NEAR(s, 0.5 * a * t * t, 0.03 * 0.5 * a * t * t);
}

// Every round and smooth shape lands on the height field (none falls through the terrain or
// the mesh) with every method; round bodies go on rolling over the bumps.
TEST(RunSceneExamples, ShapesLandOnTheTerrain) {
  for (const std::string& method : kMethods) {
    SCOPED_TRACE(method);
    const SceneRun r = runScene(scenePath("shapes.json"), "--method " + method);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(warningsOf(r.summary), "");
    for (const char* id : {"ball", "drum", "pill", "cone", "egg"}) {
      const json& b = summaryBody(r.summary, id);
      // On the terrain (its lowest point is -0.08, the start 0.45-0.5), rolling at most.
      EXPECT_GT(v3(b["position"]).z(), -0.1) << id;
      EXPECT_LT(v3(b["position"]).z(), 0.3) << id;
      EXPECT_LT(v3(b["linear_velocity"]).norm(), 1.5) << id;
    }
  }
}

// Mesh and height-field bodies: static only, closed or height-field meshes only.
TEST(RunSceneErrors, MeshBodiesAreStaticAndValid) {
  // Written to a scratch directory: the mesh file is named by its full path.
  auto load = [] {
    json scene = loadScene("shapes.json");
    scene["bodies"][1]["file"] = (fs::path(SCENES_DIR) / "meshes" / "l_shape.obj").string();
    return scene;
  };
  json scene = load();
  SceneRun r = runDoc(scene, "");
  EXPECT_EQ(r.status, 0) << r.err;
  scene["bodies"][0]["mass"] = 2.0;
  r = runDoc(scene, "");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bodies[0].mass"), std::string::npos) << r.err;
  scene = load();
  scene["bodies"][1]["file"] = "no_such_file.obj";
  r = runDoc(scene, "");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("no_such_file.obj"), std::string::npos) << r.err;
  scene = load();
  scene["bodies"][0]["heights"][1] = {0.0, 0.1};
  r = runDoc(scene, "");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bodies[0].heights[1]"), std::string::npos) << r.err;
  scene = load();
  scene["bodies"][3]["half_height"] = -0.1;
  r = runDoc(scene, "");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bodies[3].half_height"), std::string::npos) << r.err;
}

// ---------------------------------------------------------------------------------------
// Command-line overrides

TEST(RunSceneCli, DtStepsAndMethodOverridesAreHonoured) {
  const SceneRun r =
      runScene(scenePath("box_drop.json"), "--dt 5e-5 --steps 1234 --method penetration", true);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.summary["steps"].get<long long>(), 1234);
  EXPECT_DOUBLE_EQ(num(r.summary["dt"]), 5e-5);
  EXPECT_NEAR(num(r.summary["sim_time"]), 1234 * 5e-5, 1e-15);
  EXPECT_EQ(r.summary["method"], "penetration");
  ASSERT_FALSE(r.csv.rows.empty());
  const std::size_t last = r.csv.rows.size() - 1;
  EXPECT_EQ(r.csv.at(last, "step"), 1234);
  EXPECT_NEAR(r.csv.at(last, "time"), 1234 * 5e-5, 1e-15);
  // Free fall for 1234 steps of 5e-5: v = -g n dt.
  EXPECT_NEAR(r.csv.at(last, "pz"), -9.81 * 1234 * 5e-5, 1e-9);

  // Substeps: the same steps of dt, in calls of `substeps` (the trajectory is the same).
  json scene = loadScene("tower10.json");
  scene["steps"] = 3001;
  const SceneRun one = runDoc(scene, "--method volume");
  scene["substeps"] = 7;
  const SceneRun seven = runDoc(scene, "--method volume");
  ASSERT_EQ(one.status, 0) << one.err;
  ASSERT_EQ(seven.status, 0) << seven.err;
  EXPECT_EQ(seven.summary["steps"].get<long long>(), 3001);
  EXPECT_EQ(v3(summaryBody(one.summary, "box9")["position"]),
            v3(summaryBody(seven.summary, "box9")["position"]));
}

TEST(RunSceneCli, HelpExplainsTheFormatAndOutputs) {
  const SceneRun r = runArgs("--help", false, false);
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* word : {"--method",
                           "--out",
                           "--dt",
                           "--steps",
                           "volume",
                           "bullet",
                           "penetration",
                           "dimension",
                           "substeps",
                           "output_every",
                           "gravity",
                           "bodies",
                           "box",
                           "hull",
                           "compound",
                           "plane",
                           "polygon",
                           "half_extents",
                           "vertices",
                           "children",
                           "normal",
                           "constant",
                           "mass",
                           "orientation",
                           "(x, y, z, w)",
                           "linear_velocity",
                           "angular_velocity",
                           "material",
                           "restitution",
                           "friction",
                           "kinetic",
                           "potential_gravity",
                           "potential_contact",
                           "dissipated",
                           "px",
                           "Lx",
                           "critical",
                           "warnings",
                           "max_rel_energy_error",
                           "EXIT",
                           "line and column",
                           "NaN"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << "--help does not mention " << word;
  }
}

TEST(RunSceneCli, UsageErrorsExitTwo) {
  EXPECT_EQ(runArgs("").status, 2);
  EXPECT_EQ(runArgs(quoted(scenePath("box_drop.json").string()) + " --method magic").status, 2);
  EXPECT_EQ(runArgs(quoted(scenePath("box_drop.json").string()) + " --dt -1").status, 2);
  EXPECT_EQ(runArgs(quoted(scenePath("box_drop.json").string()) + " --steps 0").status, 2);
  EXPECT_EQ(runArgs(quoted(scenePath("box_drop.json").string()) + " --no-such-option").status, 2);
  const SceneRun missing = runArgs(quoted((scratchDir() / "nope.json").string()));
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("nope.json"), std::string::npos) << missing.err;
}

// ---------------------------------------------------------------------------------------
// Bad scenes: exit 2, the field's path in the message, nothing on stdout

json goodBox() {
  return {{"id", "a"},
          {"shape", "box"},
          {"half_extents", {0.1, 0.1, 0.1}},
          {"mass", 1.0},
          {"position", {0, 0, 0.3}}};
}
json goodScene() {
  return {{"dt", 1e-4},
          {"steps", 10},
          {"bodies",
           {{{"id", "floor"}, {"shape", "plane"}, {"normal", {0, 0, 1}}, {"constant", 0.0}},
            goodBox()}}};
}

TEST(RunSceneErrors, BadScenesNameTheField) {
  EXPECT_EQ(runDoc(goodScene()).status, 0);
  struct Bad {
    std::function<void(json&)> edit;
    std::string mention;
  };
  const std::vector<Bad> bad = {
      {[](json& s) {
         s["bodies"][1]["half_extents"] = {0.1, -1, 0.2};
       },
       "bodies[1].half_extents: expected an array of 3 positive numbers, got [0.1, -1, 0.2]"},
      {[](json& s) { s["bodies"][1]["half_extents"] = "big"; }, "bodies[1].half_extents"},
      {[](json& s) { s["bodies"][1]["mass"] = -1.0; }, "bodies[1].mass"},
      {[](json& s) { s["bodies"][1]["mass"] = "heavy"; }, "bodies[1].mass"},
      {[](json& s) { s["bodies"][1].erase("mass"); }, "bodies[1].mass: missing"},
      {[](json& s) {
         s["bodies"][1]["orientation"] = {0, 0, 0, 2};
       },
       "bodies[1].orientation"},
      {[](json& s) {
         s["bodies"][1]["orientation"] = {0, 0, 1};
       },
       "bodies[1].orientation"},
      {[](json& s) {
         s["bodies"][1]["position"] = {0, "x", 0};
       },
       "bodies[1].position"},
      {[](json& s) { s["bodies"][1]["linear_velocity"] = 3; }, "bodies[1].linear_velocity"},
      // Sizes beyond the kernels' range, and a shape too thin to tessellate. Regression: a
      // sphere of radius 1e200 ran (and blew up); the cone's error named no body.
      {[](json& s) { s["bodies"][1] = {{"shape", "sphere"}, {"radius", 1e200}, {"mass", 1}}; },
       "bodies[1].radius: expected a size within the supported range"},
      {[](json& s) {
         s["bodies"][1] = {{"shape", "cone"}, {"radius", 1e-9}, {"half_height", 1}, {"mass", 1}};
       },
       "bodies[1]: cannot tessellate this body: cone"},
      {[](json& s) {
         s["bodies"][1] = {{"shape", "ellipsoid"}, {"radii", {1, 1e60, 1}}, {"mass", 1}};
       },
       "bodies[1].radii[1]"},
      {[](json& s) { s["bodies"][1]["shape"] = "torus"; },
       "bodies[1].shape: unknown shape \"torus\""},
      {[](json& s) { s["bodies"][1]["shape"] = 7; }, "bodies[1].shape"},
      {[](json& s) {
         s["bodies"][1]["material"] = {{"restitution", 1.5}};
       },
       "bodies[1].material.restitution"},
      {[](json& s) {
         s["bodies"][1]["material"] = {{"friction", -0.5}};
       },
       "bodies[1].material.friction"},
      {[](json& s) { s["bodies"][1]["id"] = "floor"; }, "bodies[1].id"},
      {[](json& s) {
         s["bodies"][0]["normal"] = {0, 0, 0};
       },
       "bodies[0].normal"},
      {[](json& s) { s["bodies"][0].erase("constant"); }, "bodies[0].constant"},
      {[](json& s) {
         s["bodies"][1] = {{"shape", "hull"},
                           {"mass", 1},
                           {"vertices", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}}};
       },
       "bodies[1].vertices"},
      {[](json& s) {
         s["bodies"][1] = {{"shape", "compound"}, {"mass", 1}, {"children", {{{"shape", "cone"}}}}};
       },
       "bodies[1].children[0].shape"},
      {[](json& s) {
         s["bodies"][1] = {{"shape", "compound"}, {"mass", 1}, {"children", json::array()}};
       },
       "bodies[1].children"},
      {[](json& s) {
         s["contact"] = {{"method", "magic"}};
       },
       "contact.method: unknown method \"magic\""},
      {[](json& s) {
         s["contact"] = {{"restitution", 2}};
       },
       "contact.restitution"},
      {[](json& s) {
         s["contact"] = {{"friction", "lots"}};
       },
       "contact.friction"},
      {[](json& s) {
         s["contact"] = {{"potential", {{"kn", -5}}}};
       },
       "contact.potential.kn"},
      {[](json& s) {
         s["contact"] = {{"potential", {{"model", "cubic"}}}};
       },
       "contact.potential.model"},
      {[](json& s) {
         s["contact"] = {{"penetration", {{"exponent", 0.5}}}};
       },
       "contact.penetration.exponent"},
      {[](json& s) { s["contact"] = "volume"; }, "contact"},
      {[](json& s) { s["dt"] = "fast"; }, "dt"},
      {[](json& s) { s["dt"] = 0; }, "dt"},
      {[](json& s) { s["steps"] = 1.5; }, "steps"},
      {[](json& s) { s["steps"] = -3; }, "steps"},
      {[](json& s) { s["output_every"] = 0; }, "output_every"},
      {[](json& s) {
         s["gravity"] = {0, 0};
       },
       "gravity"},
      {[](json& s) { s["dimension"] = 4; }, "dimension"},
      {[](json& s) { s["sleeping"] = "no"; }, "sleeping"},
      {[](json& s) { s.erase("bodies"); }, "bodies: missing"},
      {[](json& s) { s["bodies"] = json::array(); }, "bodies"},
      {[](json& s) { s["bodies"][1] = 42; }, "bodies[1]"},
      // 2D: only polygons, counter-clockwise.
      {[](json& s) { s["dimension"] = 2; }, "bodies[0].shape"},
      {[](json& s) {
         s["dimension"] = 2;
         s["bodies"] = {
             {{"shape", "polygon"}, {"mass", 1}, {"vertices", {{0, 0}, {0, 1}, {1, 0}}}}};
       },
       "bodies[0].vertices"},
      {[](json& s) {
         s["dimension"] = 2;
         s["bodies"] = {{{"shape", "polygon"},
                         {"mass", 1},
                         {"vertices", {{0, 0}, {1, 0}, {0, 1}}},
                         {"position", {0, 0, 0}}}};
       },
       "bodies[0].position"},
  };
  for (const Bad& b : bad) {
    json scene = goodScene();
    b.edit(scene);
    SCOPED_TRACE(scene.dump());
    const SceneRun r = runDoc(scene);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_NE(r.err.find(b.mention), std::string::npos) << r.err;
  }
  // The top level must be an object.
  const SceneRun top = runDoc(json::array({1, 2}));
  EXPECT_EQ(top.status, 2);
  EXPECT_FALSE(top.err.empty());
}

TEST(RunSceneErrors, InvalidJsonGivesLineAndColumn) {
  const fs::path in = scratchFile("broken");
  writeFile(
      in, "{\n  \"dt\": 1e-4,\n  \"bodies\": [\n    {\"shape\": \"box\",, \"mass\": 1}\n  ]\n}\n");
  const SceneRun r = runScene(in);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("line 4, column 21"), std::string::npos) << r.err;
  writeFile(in, "{\"dt\": 1e400, \"bodies\": []}");
  const SceneRun overflow = runScene(in);
  EXPECT_EQ(overflow.status, 2);
  EXPECT_NE(overflow.err.find("line 1"), std::string::npos) << overflow.err;
  writeFile(in, "");
  EXPECT_EQ(runScene(in).status, 2);
}

TEST(RunSceneErrors, UnknownKeysWarnButRun) {
  json scene = goodScene();
  scene["bodies"][1]["colour"] = "red";
  const SceneRun r = runDoc(scene);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(warningsOf(r.summary).find("bodies[1].colour"), std::string::npos) << r.summary.dump();
  EXPECT_NE(r.err.find("bodies[1].colour"), std::string::npos) << r.err;
  EXPECT_TRUE(runDoc(scene, "--quiet").err.empty());
}

// contact.tessellation_tolerance reaches the contact world: a cylinder lying on its side,
// pressed δ into a plane, at rest without gravity. Its initial energy is φ(V) of its
// polyhedron's overlap, and the exact cylinder's is kn V²/2 (power m = 2) with V the
// circular segment L (R² acos((R - δ)/R) - (R - δ) sqrt(2Rδ - δ²)). A fine tolerance comes
// close to it and a coarse one does not; bad values are refused naming the field.
TEST(RunSceneContact, TessellationToleranceIsHonouredAndChecked) {
  const double R = 0.1, h = 0.15, delta = 0.1 * R, kn = 1e9;
  const double pi = std::acos(-1.0);
  auto scene = [&](const json* tolerance) {
    json s = {{"dt", 1e-5},
              {"steps", 1},
              {"gravity", {0, 0, 0}},
              {"contact",
               {{"method", "volume"}, {"potential", {{"model", "power"}, {"kn", kn}, {"m", 2}}}}},
              {"bodies",
               {{{"id", "floor"}, {"shape", "plane"}, {"normal", {0, 0, 1}}, {"constant", 0.0}},
                {{"id", "drum"},
                 {"shape", "cylinder"},
                 {"radius", R},
                 {"half_height", h},
                 {"mass", 1.0},
                 {"position", {0.01, -0.02, R - delta}},
                 {"orientation", {0.0, std::sin(pi / 4), 0.0, std::cos(pi / 4)}}}}}};
    if (tolerance) s["contact"]["tessellation_tolerance"] = *tolerance;
    return s;
  };
  const double V =
      2 * h *
      (R * R * std::acos((R - delta) / R) - (R - delta) * std::sqrt(2 * R * delta - delta * delta));
  const double exact = 0.5 * kn * V * V;
  auto energy = [&](const json* tolerance) {
    const SceneRun r = runDoc(scene(tolerance));
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(warningsOf(r.summary), "");
    return num(r.summary["energy_initial"]);
  };
  const json fine = 1e-3, coarse = 0.2, automatic = 0.0;
  const double eFine = energy(&fine), eCoarse = energy(&coarse);
  EXPECT_NEAR(eFine, exact, 0.02 * exact);
  EXPECT_GT(std::abs(eCoarse - exact), 0.1 * exact) << eCoarse << " vs " << exact;
  // Absent is 0 (automatic).
  EXPECT_EQ(energy(nullptr), energy(&automatic));

  for (const json& bad : {json(-0.01), json(0.5), json("fine"), json(nullptr)}) {
    SCOPED_TRACE(bad.dump());
    const SceneRun r = runDoc(scene(&bad));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_NE(r.err.find("contact.tessellation_tolerance: expected a number in [0, 0.5)"),
              std::string::npos)
        << r.err;
  }
}

// contact.patches reaches the contact world: a cylinder that starts pressed into the plane
// arrives overlapping, so the world keeps its coarse polyhedron and says so in the warnings
// (without "patches" it says nothing); bad values are refused naming the field.
TEST(RunSceneContact, PatchesReachTheWorldAndAreChecked) {
  const double R = 0.1, pi = std::acos(-1.0);
  auto scene = [&](const json* patches) {
    json s = {{"dt", 1e-5},
              {"steps", 2},
              {"gravity", {0, 0, 0}},
              {"contact", {{"method", "volume"}, {"potential", {{"model", "power"}, {"kn", 1e9}, {"m", 2}}}}},
              {"bodies",
               {{{"id", "floor"}, {"shape", "plane"}, {"normal", {0, 0, 1}}, {"constant", 0.0}},
                {{"id", "drum"},
                 {"shape", "cylinder"},
                 {"radius", R},
                 {"half_height", 0.15},
                 {"mass", 1.0},
                 {"position", {0.01, -0.02, 0.99 * R}},
                 {"orientation", {0.0, std::sin(pi / 4), 0.0, std::cos(pi / 4)}}}}}};
    if (patches) s["contact"]["patches"] = *patches;
    return s;
  };
  const json on = {{"depth", 0.02}, {"half_angle", 0.4}, {"gap", 0.01}};
  const SceneRun with = runDoc(scene(&on));
  EXPECT_EQ(with.status, 0) << with.err;
  EXPECT_NE(warningsOf(with.summary).find("refined patches: a pair came within the refinement gap already overlapping"),
            std::string::npos)
      << with.summary.dump();
  const SceneRun without = runDoc(scene(nullptr));
  EXPECT_EQ(without.status, 0) << without.err;
  EXPECT_EQ(warningsOf(without.summary), "");
  // The coarse polyhedron served both runs: the same energy.
  EXPECT_EQ(num(with.summary["energy_initial"]), num(without.summary["energy_initial"]));

  const std::pair<json, std::string> bad[] = {
      {json(true), "contact.patches: expected an object"},
      {json{{"depth", 0.0}}, "contact.patches.depth: expected a number in (0, 0.5]"},
      {json{{"half_angle", 4.0}}, "contact.patches.half_angle: expected a number of radians in [0, pi)"},
      {json{{"gap", -1.0}}, "contact.patches.gap: expected a non-negative number"}};
  for (const auto& [value, message] : bad) {
    SCOPED_TRACE(value.dump());
    const SceneRun r = runDoc(scene(&value));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }
}

// ---------------------------------------------------------------------------------------
// Mass properties and frames: checked against closed forms through the initial energy

// A regular tetrahedron of edge a has the isotropic inertia m a² / 20 about its centroid;
// its vertices are given off the body origin, so the centroid moves with ω × r.
TEST(RunSceneMassProperties, HullInertiaIsExactAndTheFrameIsTheUsers) {
  const double s = 0.1, m = 2.0;
  const Vec3 offset(0.3, -0.1, 0.2);  // the centroid in the body frame
  json vertices = json::array();
  for (const Vec3& v : {Vec3(s, s, s), Vec3(s, -s, -s), Vec3(-s, s, -s), Vec3(-s, -s, s)}) {
    const Vec3 x = v + offset;
    vertices.push_back({x.x(), x.y(), x.z()});
  }
  const double edge = 2 * std::sqrt(2.0) * s;
  const Vec3 w(1.0, -2.0, 3.0);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()));
  const Vec3 origin(1.0, 2.0, 3.0);
  json scene = {{"dt", 1e-3},
                {"steps", 1000},
                {"gravity", {0, 0, 0}},
                {"sleeping", false},
                {"bodies",
                 {{{"id", "t"},
                   {"shape", "hull"},
                   {"vertices", vertices},
                   {"mass", m},
                   {"position", {origin.x(), origin.y(), origin.z()}},
                   {"orientation", {q.x(), q.y(), q.z(), q.w()}},
                   {"angular_velocity", {w.x(), w.y(), w.z()}}}}}};
  for (const std::string& method : kMethods) {
    SCOPED_TRACE(method);
    const SceneRun r = runDoc(scene, "--method " + method, true);
    ASSERT_EQ(r.status, 0) << r.err;
    const Vec3 r0 = q * offset;  // centroid relative to the origin, world frame
    const double expected =
        0.5 * m * w.cross(r0).squaredNorm() + 0.5 * (m * edge * edge / 20.0) * w.squaredNorm();
    EXPECT_NEAR(num(r.summary["energy_initial"]), expected, 1e-9 * expected);
    EXPECT_LT(num(r.summary["max_rel_energy_error"]), 1e-9);  // a free isotropic body
    // The origin was given at rest, so the centroid moves at ω × r0 along a line: after a
    // time T it is at c0 + T ω × r0 (the position reported is the origin's).
    const json body = summaryBody(r.summary, "t");
    const double T = num(r.summary["sim_time"]);
    const Eigen::Quaterniond qT(num(body["orientation"][3]), num(body["orientation"][0]),
                                num(body["orientation"][1]), num(body["orientation"][2]));
    const Vec3 cT = v3(body["position"]) + qT * offset;
    EXPECT_LE((cT - (origin + r0 + T * w.cross(r0))).norm(), 1e-9);
    // Isotropic: the angular velocity stays; the orientation turned by |ω| T about ω.
    EXPECT_LE((v3(body["angular_velocity"]) - w).norm(), 1e-9);
    const Eigen::Quaterniond expectedQ =
        Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * T, w.normalized())) * q;
    EXPECT_NEAR(std::abs(qT.dot(expectedQ)), 1.0, 1e-6);
    // The reported velocity is the origin's: v_c + ω × (o - c).
    EXPECT_LE((v3(body["linear_velocity"]) - (w.cross(r0) + w.cross(-(qT * offset)))).norm(), 1e-9);
  }
}

// An L of two boxes (equal density): the inertia about its centroid by the parallel axis
// theorem, and the kinetic energy of a spin about the body origin.
TEST(RunSceneMassProperties, CompoundInertiaIsThatOfItsChildren) {
  const Vec3 h1(0.2, 0.05, 0.05), c1(0, 0, 0), h2(0.05, 0.05, 0.15), c2(-0.15, 0, 0.2);
  const double m = 2.0;
  const double V1 = 8 * h1.prod(), V2 = 8 * h2.prod();
  const double m1 = m * V1 / (V1 + V2), m2 = m * V2 / (V1 + V2);
  const Vec3 c = (m1 * c1 + m2 * c2) / m;
  auto boxI = [](double mass, const Vec3& h) {
    return Mat3(Vec3(mass / 3 * (h.y() * h.y() + h.z() * h.z()),
                     mass / 3 * (h.x() * h.x() + h.z() * h.z()),
                     mass / 3 * (h.x() * h.x() + h.y() * h.y()))
                    .asDiagonal());
  };
  auto shift = [](double mass, const Vec3& d) {
    return Mat3(mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose()));
  };
  const Mat3 J = boxI(m1, h1) + shift(m1, c1 - c) + boxI(m2, h2) + shift(m2, c2 - c);
  const Vec3 w(0.5, 2.0, -1.0);
  json scene = {{"dt", 1e-3},
                {"steps", 500},
                {"gravity", {0, 0, 0}},
                {"sleeping", false},
                {"bodies",
                 {{{"id", "L"},
                   {"shape", "compound"},
                   {"mass", m},
                   {"angular_velocity", {w.x(), w.y(), w.z()}},
                   {"children",
                    {{{"shape", "box"},
                      {"half_extents", {h1.x(), h1.y(), h1.z()}},
                      {"position", {c1.x(), c1.y(), c1.z()}}},
                     {{"shape", "box"},
                      {"half_extents", {h2.x(), h2.y(), h2.z()}},
                      {"position", {c2.x(), c2.y(), c2.z()}}}}}}}}};
  const SceneRun r = runDoc(scene, "--method bullet", true);
  ASSERT_EQ(r.status, 0) << r.err;
  const double expected = 0.5 * m * w.cross(c).squaredNorm() + 0.5 * w.dot(J * w);
  EXPECT_NEAR(num(r.summary["energy_initial"]), expected, 1e-9 * expected);
  // The series' angular momentum about the world origin, orbital and spin: exact at the
  // start, then conserved up to Bullet's implicit gyroscopic step (first order in dt).
  const Vec3 L0 = m * c.cross(w.cross(c)) + J * w;
  ASSERT_FALSE(r.csv.rows.empty());
  EXPECT_LE((Vec3(r.csv.at(0, "Lx"), r.csv.at(0, "Ly"), r.csv.at(0, "Lz")) - L0).norm(),
            1e-12 * L0.norm());
  for (std::size_t i = 0; i < r.csv.rows.size(); ++i) {
    const Vec3 L(r.csv.at(i, "Lx"), r.csv.at(i, "Ly"), r.csv.at(i, "Lz"));
    EXPECT_LE((L - L0).norm(), 1e-3 * L0.norm()) << "row " << i;
  }
}

// ---------------------------------------------------------------------------------------
// 2D

TEST(RunScenePlanar, TheSquareStaysInThePlaneAndKeepsItsEnergy) {
  const SceneRun r = runScene(scenePath("planar_2d.json"), "--method volume", true);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.summary["dimension"], 2);
  EXPECT_LT(num(r.summary["max_rel_energy_error"]), 0.01);
  const json sq = summaryBody(r.summary, "square");
  EXPECT_EQ(num(sq["position"][2]), 0.0);
  EXPECT_EQ(num(sq["linear_velocity"][2]), 0.0);
  EXPECT_EQ(num(sq["angular_velocity"][0]), 0.0);
  EXPECT_EQ(num(sq["angular_velocity"][1]), 0.0);
  EXPECT_EQ(num(sq["orientation"][0]), 0.0);
  EXPECT_EQ(num(sq["orientation"][1]), 0.0);
  EXPECT_GT(num(sq["position"][1]), 0.05) << "it stays above the ground";
  EXPECT_TRUE(sq.contains("angle"));
  bool touched = false;
  for (std::size_t i = 0; i < r.csv.rows.size(); ++i) {
    EXPECT_EQ(r.csv.at(i, "pz"), 0.0);
    EXPECT_EQ(r.csv.at(i, "Lx"), 0.0);
    EXPECT_EQ(r.csv.at(i, "Ly"), 0.0);
    touched = touched || r.csv.at(i, "contacts") > 0;
  }
  EXPECT_TRUE(touched);
}

// A right triangle lamina: polar moment about its centroid m (a² + b² + c²) / 36.
TEST(RunScenePlanar, PolygonInertiaIsTheLaminas) {
  const double a = 0.3, b = 0.2, m = 1.5, wz = 2.0;
  const json scene = {{"dimension", 2},
                      {"dt", 1e-3},
                      {"steps", 100},
                      {"gravity", {0, 0}},
                      {"bodies",
                       {{{"id", "tri"},
                         {"shape", "polygon"},
                         {"vertices", {{0, 0}, {a, 0}, {0, b}}},
                         {"mass", m},
                         {"position", {0.5, 0.5}},
                         {"angular_velocity", wz}}}}};
  const SceneRun r = runDoc(scene, "--method bullet");
  ASSERT_EQ(r.status, 0) << r.err;
  const double Iz = m * (a * a + b * b + (a * a + b * b)) / 36.0;
  const double rc2 = (a / 3) * (a / 3) + (b / 3) * (b / 3);  // |centroid - origin|²
  const double expected = 0.5 * Iz * wz * wz + 0.5 * m * wz * wz * rc2;
  EXPECT_NEAR(num(r.summary["energy_initial"]), expected, 1e-9 * expected);
  EXPECT_LT(num(r.summary["max_rel_energy_error"]), 1e-9);
}

// ---------------------------------------------------------------------------------------
// Warnings: a time step far beyond the critical one, and a run that blows up

TEST(RunSceneWarnings, TooLargeTimeStepIsReported) {
  json scene = loadScene("box_drop.json");
  scene["contact"]["potential"]["kn"] = 1e12;
  scene["dt"] = 1e-3;
  scene["steps"] = 2000;
  const SceneRun r = runDoc(scene, "--method volume");
  ASSERT_TRUE(r.status == 0 || r.status == 3) << r.status << " " << r.err;
  const std::string w = warningsOf(r.summary);
  EXPECT_NE(w.find("dt 0.001 exceeds 0.3 × the critical time step"), std::string::npos) << w;
  EXPECT_NE(r.err.find("critical time step"), std::string::npos) << r.err;
  if (r.status == 3) {
    EXPECT_NE(w.find("NaN"), std::string::npos) << w;
  }
  EXPECT_LT(num(r.summary["critical_dt"]), 1e-3 * 0.3);
  // The scene as shipped does not warn.
  const SceneRun ok = runScene(scenePath("box_drop.json"), "--method volume --steps 10000");
  EXPECT_EQ(warningsOf(ok.summary), "");
}

TEST(RunSceneWarnings, BodyWhollyInsideAnotherIsReported) {
  const json scene = {
      {"dt", 1e-4},
      {"steps", 20},
      {"gravity", {0, 0, 0}},
      {"bodies",
       {{{"id", "big"}, {"shape", "box"}, {"half_extents", {1, 1, 1}}, {"mass", 0}},
        {{"id", "small"}, {"shape", "box"}, {"half_extents", {0.1, 0.1, 0.1}}, {"mass", 1}}}}};
  const SceneRun r = runDoc(scene, "--method volume");
  EXPECT_EQ(r.status, 0) << r.err;
  const std::string w = warningsOf(r.summary);
  EXPECT_NE(w.find("step 0: 1 pair(s) with one body wholly inside the other"), std::string::npos)
      << w;
  // Bullet's own contacts have no such notion (they push the box out, from an initial energy
  // of 0 J, which is reported as such).
  const std::string wb = warningsOf(runDoc(scene, "--method bullet").summary);
  EXPECT_EQ(wb.find("wholly inside"), std::string::npos) << wb;
  EXPECT_NE(wb.find("the initial energy is 0 J"), std::string::npos) << wb;
}

// An overlap of a third of the smaller box (a 0.3 m cube pushed 0.1 m into a static slab) is
// far outside the small-overlap regime: the runner names the fraction; a 1 % overlap is quiet.
TEST(RunSceneWarnings, DeepOverlapIsReported) {
  const auto scene = [](double depth) {
    return json{{"dt", 1e-5},
                {"steps", 3},
                {"gravity", {0, 0, 0}},
                {"bodies",
                 {{{"id", "slab"}, {"shape", "box"}, {"half_extents", {1, 1, 0.5}}, {"mass", 0}},
                  {{"id", "cube"},
                   {"shape", "box"},
                   {"half_extents", {0.15, 0.15, 0.15}},
                   {"mass", 1},
                   {"position", {0.1, -0.2, 0.5 + 0.15 - depth}}}}}};
  };
  const SceneRun deep = runDoc(scene(0.1), "--method volume");
  EXPECT_EQ(deep.status, 0) << deep.err;
  const std::string w = warningsOf(deep.summary);
  EXPECT_NE(w.find("step 0: an overlap reached 0.333 of the smaller body's volume"), std::string::npos) << w;
  const SceneRun shallow = runDoc(scene(0.003), "--method volume");
  EXPECT_EQ(warningsOf(shallow.summary), "");
  // The penetration methods compute no overlap volume: the ratio is null, not 0. Regression:
  // they reported 0 for this same third-deep overlap.
  for (const char* method : {"penetration", "penetration_mpr"}) {
    const SceneRun pen = runDoc(scene(0.1), std::string("--method ") + method);
    EXPECT_EQ(pen.status, 0) << pen.err;
    EXPECT_TRUE(pen.summary["max_overlap_ratio"].is_null()) << method << pen.summary.dump();
  }
  EXPECT_NEAR(num(deep.summary["max_overlap_ratio"]), 1.0 / 3, 1e-9);
}

// With an initial energy of 0 J the relative error is not defined: null, with a warning and
// the absolute error. Regression: the absolute error was reported as the relative one.
TEST(RunSceneWarnings, ZeroInitialEnergyHasNoRelativeError) {
  const json scene = {{"steps", 10},
                      {"bodies", {{{"shape", "box"}, {"half_extents", {1, 1, 1}}, {"mass", 1}}}}};
  const SceneRun r = runDoc(scene, "--method volume");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(num(r.summary["energy_initial"]), 0.0);
  EXPECT_TRUE(r.summary["max_rel_energy_error"].is_null()) << r.summary.dump();
  EXPECT_GT(num(r.summary["max_abs_energy_error"]), 0.0);
  EXPECT_NE(warningsOf(r.summary).find("the initial energy is 0 J"), std::string::npos);
  // A nonzero initial energy: both, and their ratio is |E0|.
  const SceneRun drop = runScene(scenePath("box_drop.json"), "--method volume --steps 2000");
  ASSERT_EQ(drop.status, 0) << drop.err;
  EXPECT_NEAR(num(drop.summary["max_abs_energy_error"]) / num(drop.summary["max_rel_energy_error"]),
              std::abs(num(drop.summary["energy_initial"])), 1e-9);
}

TEST(RunSceneWarnings, BlowUpStopsWithStatusThree) {
  // Undamped (restitution 1): the implicit dashpot would otherwise hold even this contact.
  json scene = loadScene("box_drop.json");
  scene["contact"]["potential"]["kn"] = 1e60;
  scene["contact"]["restitution"] = 1.0;
  scene["dt"] = 1e-2;
  scene["steps"] = 500;
  const SceneRun r = runDoc(scene, "--method volume", true);
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_EQ(r.summary["status"], "blew_up");
  EXPECT_LT(r.summary["steps"].get<long long>(), 500);
  const std::string w = warningsOf(r.summary);
  EXPECT_NE(w.find("NaN or Inf"), std::string::npos) << w;
  EXPECT_NE(w.find("\"box\""), std::string::npos) << w;
  EXPECT_NE(w.find("critical time step"), std::string::npos) << w;
  EXPECT_EQ(r.summary["bodies"].size(), 2u);
}

}  // namespace
