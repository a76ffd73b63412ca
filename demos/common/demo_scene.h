// Scenes for the headless demos: bodies as run_scene JSON (the schema of run_scene --help),
// run through the scene runner in-process (runner.h), and the little file plumbing every
// demo shares (an output directory, CSV files).
//
// A demo builds a scene document, may save it (so that `run_scene FILE` reruns it alone),
// and runs it with one contact method after another.
#pragma once

#include <bullet_ext/math.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "runner.h"
#include "scene.h"

namespace demos {

using json = nlohmann::ordered_json;
using bullet_ext::Vec3;

// The contact methods a demo compares (run_scene's contact.method values).
inline const std::vector<std::string>& allMethods() {
  static const std::vector<std::string> m = {"volume", "penetration", "penetration_mpr", "bullet"};
  return m;
}

inline json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// A unit quaternion (x, y, z, w) turning by `angle` about `axis`.
inline json quat(const Vec3& axis, double angle) {
  const Vec3 a = axis.normalized() * std::sin(0.5 * angle);
  return json::array({a.x(), a.y(), a.z(), std::cos(0.5 * angle)});
}
inline json quatIdentity() { return json::array({0.0, 0.0, 0.0, 1.0}); }

// Bodies: mass 0 makes a static body.
inline json boxBody(const std::string& id, const Vec3& halfExtents, double mass, const Vec3& position,
                    const json& orientation = quatIdentity()) {
  return json{{"id", id},          {"shape", "box"},           {"half_extents", vec(halfExtents)},
              {"mass", mass},      {"position", vec(position)}, {"orientation", orientation}};
}
// A box given as the hull of its 8 corners: Bullet treats it as a convex hull (GJK/EPA
// rather than its box-box clipper); the volume model sees the same solid.
inline json boxHullBody(const std::string& id, const Vec3& h, double mass, const Vec3& position,
                        const json& orientation = quatIdentity()) {
  json vertices = json::array();
  for (int i = 0; i < 8; ++i)
    vertices.push_back({(i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), (i & 4 ? 1 : -1) * h.z()});
  return json{{"id", id},          {"shape", "hull"},          {"vertices", vertices},
              {"mass", mass},      {"position", vec(position)}, {"orientation", orientation}};
}
inline json hullBody(const std::string& id, const std::vector<Vec3>& vertices, double mass,
                     const Vec3& position, const json& orientation = quatIdentity()) {
  json v = json::array();
  for (const Vec3& p : vertices) v.push_back(vec(p));
  return json{{"id", id},     {"shape", "hull"},           {"vertices", v},
              {"mass", mass}, {"position", vec(position)}, {"orientation", orientation}};
}
inline json sphereBody(const std::string& id, double radius, double mass, const Vec3& position) {
  return json{{"id", id}, {"shape", "sphere"}, {"radius", radius}, {"mass", mass}, {"position", vec(position)}};
}
// The half-space n·x <= c.
inline json planeBody(const std::string& id, const Vec3& normal, double constant) {
  return json{{"id", id}, {"shape", "plane"}, {"normal", vec(normal)}, {"constant", constant}};
}

// A scene document with one contact section; fill "bodies" and adjust the rest.
inline json sceneDoc(const std::string& method, double dt, long long steps, const Vec3& gravity) {
  json doc;
  doc["dimension"] = 3;
  doc["dt"] = dt;
  doc["steps"] = steps;
  doc["output_every"] = 1;
  doc["gravity"] = vec(gravity);
  doc["sleeping"] = false;
  doc["contact"] = json{{"method", method},
                        {"potential", {{"model", "power"}, {"kn", 1e9}, {"m", 2.0}}},
                        {"restitution", 1.0},
                        {"friction", 0.0}};
  doc["bodies"] = json::array();
  return doc;
}

// Parses and runs a scene document; a scene the parser refuses throws InvalidInput (a demo's
// own scene being refused is a bug in the demo, and says which field).
inline run_scene::RunResult runDoc(const json& doc, run_scene::RunOptions opt = {}) {
  const run_scene::Scene scene = run_scene::parseScene(nlohmann::json::parse(doc.dump()));
  opt.quiet = true;
  std::ostringstream err;
  run_scene::RunResult r = run_scene::runSceneCollect(scene, opt, err);
  if (r.exitStatus == run_scene::kExitBadScene) throw std::runtime_error("scene refused: " + err.str());
  return r;
}

// The summary's number, NaN where it holds null.
inline double summaryNumber(const json& summary, const char* key) {
  const auto it = summary.find(key);
  return it != summary.end() && it->is_number() ? it->get<double>() : std::nan("");
}

// Output files: `dir/name`, the directory created when missing.
inline std::string outputPath(const std::string& dir, const std::string& name) {
  if (dir.empty() || dir == ".") return name;
  std::filesystem::create_directories(dir);
  return dir + "/" + name;
}

// A CSV file written row by row, each number with full precision.
class CsvFile {
 public:
  CsvFile(const std::string& path, const std::string& header) : m_out(path, std::ios::binary | std::ios::trunc) {
    if (!m_out) throw std::runtime_error("cannot write " + path);
    m_out << header << "\n";
    m_out.precision(10);
  }
  template <typename... T>
  void row(const T&... values) {
    bool first = true;
    ((m_out << (first ? "" : ",") << values, first = false), ...);
    m_out << "\n";
  }

 private:
  std::ofstream m_out;
};

}  // namespace demos
