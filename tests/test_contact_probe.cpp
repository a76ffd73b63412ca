// The contact_probe command-line contract: runs the built binary on case files and checks
// its JSON Lines output, its error reports and its exit statuses.
//
// Expected values come from closed forms (axis-aligned boxes, squares) or from properties
// that any correct implementation has (rigid-motion covariance, swap symmetry, force =
// -gradient of the printed energy); none of them is computed with bullet_ext itself.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "testing/scratch_files.h"

#ifndef CONTACT_PROBE_PATH
#error "CONTACT_PROBE_PATH must name the contact_probe binary"
#endif
#ifndef PROBE_CASES_DIR
#error "PROBE_CASES_DIR must name demos/cases"
#endif

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------------------
// Running the probe

struct ProbeRun {
  int status = -1;
  std::string out;
  std::string err;
  std::vector<json> lines;  // stdout, one parsed object per line
};

using bullet_ext::testing::quoted;
using bullet_ext::testing::readFile;
using bullet_ext::testing::scratchDir;
using bullet_ext::testing::scratchFile;
using bullet_ext::testing::writeFile;

// Runs `contact_probe <args>` (args already quoted as needed), stdin from `stdinFile` when
// given, and parses stdout as JSON Lines unless told it is text.
ProbeRun runArgs(const std::string& args, const fs::path& stdinFile = {}, bool jsonLines = true) {
  const fs::path outFile = scratchFile("out");
  const fs::path errFile = scratchFile("err");
  std::string cmd = quoted(CONTACT_PROBE_PATH) + " " + args;
  if (!stdinFile.empty()) cmd += " < " + quoted(stdinFile.string());
  cmd += " > " + quoted(outFile.string()) + " 2> " + quoted(errFile.string());
  const int rc = std::system(cmd.c_str());
  ProbeRun r;
  r.status = (rc != -1 && WIFEXITED(rc)) ? WEXITSTATUS(rc) : -1;
  r.out = readFile(outFile);
  r.err = readFile(errFile);
  std::size_t start = 0;
  while (jsonLines && start < r.out.size()) {
    const std::size_t end = r.out.find('\n', start);
    if (end == std::string::npos) {
      ADD_FAILURE() << "stdout does not end with a newline: " << r.out.substr(start);
      break;
    }
    const std::string line = r.out.substr(start, end - start);
    try {
      r.lines.push_back(json::parse(line));
    } catch (const std::exception& e) {
      ADD_FAILURE() << "stdout line is not JSON (" << e.what() << "): " << line;
    }
    start = end + 1;
  }
  return r;
}

ProbeRun runText(const std::string& text) {
  const fs::path in = scratchFile("in");
  writeFile(in, text);
  return runArgs(quoted(in.string()));
}

ProbeRun runDoc(const json& doc) {
  return runText(doc.dump(2));
}

// ---------------------------------------------------------------------------------------
// Building case files

json arr(const Vec3& v) {
  return json::array({v.x(), v.y(), v.z()});
}
json arr(const Vec2& v) {
  return json::array({v.x(), v.y()});
}
json arr(const Quat& q) {
  return json::array({q.x(), q.y(), q.z(), q.w()});
}  // Bullet's order

json box(const Vec3& h, const Vec3& p = Vec3::Zero(), const Quat& q = Quat::Identity()) {
  return {
      {"shape", "box"}, {"half_extents", arr(h)}, {"position", arr(p)}, {"orientation", arr(q)}};
}

json hull(const std::vector<Vec3>& pts, const Vec3& p = Vec3::Zero(),
          const Quat& q = Quat::Identity()) {
  json v = json::array();
  for (const Vec3& x : pts) v.push_back(arr(x));
  return {{"shape", "hull"}, {"vertices", v}, {"position", arr(p)}, {"orientation", arr(q)}};
}

json polygon(const std::vector<Vec2>& pts, const Vec2& p = Vec2::Zero(), double angle = 0.0) {
  json v = json::array();
  for (const Vec2& x : pts) v.push_back(arr(x));
  return {{"shape", "polygon"}, {"vertices", v}, {"position", arr(p)}, {"angle", angle}};
}

json pair(const json& id, const json& a, const json& b) {
  return {{"id", id}, {"a", a}, {"b", b}};
}

json document(const json& cases, const json& potential = json()) {
  json d = {{"cases", cases}};
  if (!potential.is_null()) d["potential"] = potential;
  return d;
}

std::vector<Vec2> square(double h) {
  return {{-h, -h}, {h, -h}, {h, h}, {-h, h}};
}
std::vector<Vec2> rectangle(double hx, double hy) {
  return {{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}};
}

std::vector<Vec3> boxCorners(const Vec3& h) {
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  return v;
}

// Two irregular hulls around their origins (the origins lie inside).
std::vector<Vec3> hullA() {
  return {{0.6, 0.1, 0.05},  {-0.5, 0.3, -0.1},  {0.1, 0.7, 0.2},   {0.0, -0.6, 0.3},
          {0.2, 0.1, -0.65}, {-0.3, -0.2, 0.55}, {0.4, -0.3, -0.3}, {-0.2, 0.4, 0.5}};
}
std::vector<Vec3> hullB() {
  return {{0.45, 0.0, 0.0}, {-0.5, 0.05, 0.1}, {0.0, 0.55, -0.1}, {0.1, -0.5, 0.0},
          {0.0, 0.1, 0.6},  {-0.1, 0.0, -0.5}, {0.3, 0.3, 0.3},   {-0.3, -0.3, -0.25}};
}
std::vector<Vec2> polygonA() {
  return {{0.6, -0.1}, {0.7, 0.4}, {0.1, 0.6}, {-0.5, 0.2}, {-0.4, -0.5}, {0.2, -0.6}};
}
std::vector<Vec2> polygonB() {
  return {{0.5, 0.0}, {0.2, 0.45}, {-0.45, 0.3}, {-0.35, -0.4}, {0.25, -0.45}};
}

Quat unitQuat(double w, double x, double y, double z) {
  return Quat(w, x, y, z).normalized();
}

// ---------------------------------------------------------------------------------------
// Reading answers

Vec3 v3(const json& j) {
  if (!j.is_array() || j.size() != 3) {
    ADD_FAILURE() << "expected a 3-vector, got " << j.dump();
    return Vec3::Constant(kNaN);
  }
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}
Vec2 v2(const json& j) {
  if (!j.is_array() || j.size() != 2) {
    ADD_FAILURE() << "expected a 2-vector, got " << j.dump();
    return Vec2::Constant(kNaN);
  }
  return {j[0].get<double>(), j[1].get<double>()};
}
double num(const json& j) {
  if (!j.is_number()) {
    ADD_FAILURE() << "expected a number, got " << j.dump();
    return kNaN;
  }
  return j.get<double>();
}

template <typename V>
void expectVecNear(const V& actual, const V& expected, double tol, const std::string& what) {
  EXPECT_LE((actual - expected).norm(), tol)
      << what << ": got " << actual.transpose() << ", expected " << expected.transpose();
}

std::string errorOf(const json& line) {
  return line.contains("error") ? line["error"].get<std::string>() : "";
}

// ---------------------------------------------------------------------------------------
// The closed form for two axis-aligned boxes (A centred at its position, B at A + d).

struct PotentialSpec {
  std::string model;
  double kn = 1.0;
  double m = 2.0;
  double dphi(double V) const {
    if (model == "linear") return kn;
    if (model == "hertz") return kn * std::sqrt(V);
    return kn * std::pow(V, m - 1.0);
  }
  double phi(double V) const {
    if (model == "linear") return kn * V;
    if (model == "hertz") return 2.0 / 3.0 * kn * std::pow(V, 1.5);
    return kn * std::pow(V, m) / m;
  }
  json toJson() const { return {{"model", model}, {"kn", kn}, {"m", m}}; }
};

struct BoxOverlap {
  double V = 0;
  Vec3 centroid = Vec3::Zero();  // relative to A's position
  Vec3 S_B = Vec3::Zero();       // area vector of B's faces inside A
  Vec3 M_B = Vec3::Zero();       // their moment about A's position
};

// B's faces strictly inside A's slabs make G_B; with a partial overlap on every axis this is
// one face per axis.
BoxOverlap boxOverlap(const Vec3& hA, const Vec3& hB, const Vec3& d) {
  BoxOverlap o;
  const Vec3 lo = (-hA).cwiseMax(d - hB), hi = hA.cwiseMin(d + hB);
  const Vec3 w = hi - lo;
  if ((w.array() <= 0).any()) return o;
  o.V = w.prod();
  o.centroid = 0.5 * (lo + hi);
  for (int k = 0; k < 3; ++k) {
    const double area = o.V / w[k];
    for (int side : {-1, 1}) {
      const double plane = d[k] + side * hB[k];
      if (!(plane > -hA[k] && plane < hA[k])) continue;
      Vec3 c = o.centroid;
      c[k] = plane;
      Vec3 an = Vec3::Zero();
      an[k] = side * area;
      o.S_B += an;
      o.M_B += c.cross(an);
    }
  }
  return o;
}

const Vec3 kHalfA(1.0 / 3.0, 0.5, 0.4);
const Vec3 kHalfB(0.5, 0.25, 0.3);
const Vec3 kPosA(10.0, -3.0, 2.0);
const Vec3 kOffset(0.7, 0.6, 0.2);  // overlap box [0.2, 1/3] x [0.35, 0.5] x [-0.1, 0.4] about A

void expectBoxAnswer(const json& line, const BoxOverlap& o, const Vec3& posA,
                     const PotentialSpec& pot) {
  ASSERT_FALSE(line.contains("error")) << line.dump();
  const double tol = 1e-13;
  const double dphi = pot.dphi(o.V);
  EXPECT_NEAR(num(line["volume"]), o.V, tol * o.V);
  expectVecNear(v3(line["centroid"]), Vec3(posA + o.centroid), tol * 20, "centroid");
  const Vec3 F = dphi * o.S_B;
  const Vec3 T = dphi * o.M_B;
  expectVecNear(v3(line["force_on_a"]), F, tol * F.norm() * 10, "force_on_a");
  expectVecNear(v3(line["torque_on_a"]), T, tol * (T.norm() + F.norm()) * 10, "torque_on_a");
  EXPECT_NEAR(num(line["potential_energy"]), pot.phi(o.V), tol * 10 * pot.phi(o.V));
  expectVecNear(v3(line["normal"]), F.normalized(), 1e-13, "normal");
  // The contact point: on the line of action, in the plane through the centroid normal to F.
  const Vec3 p = v3(line["contact_point"]);
  const Vec3 n = F.normalized();
  EXPECT_NEAR((p - (posA + o.centroid)).dot(n), 0.0, 1e-12);
  expectVecNear(Vec3((p - posA).cross(F)), Vec3(T - T.dot(n) * n), 1e-12 * (T.norm() + F.norm()),
                "contact point on the line of action");
}

// ---------------------------------------------------------------------------------------
// Analytic answers

TEST(ContactProbeAnalytic, ClosedFormMatchesHandValues) {
  // Guard the oracle itself with the hand-computed faces of the brief's configuration.
  const BoxOverlap o = boxOverlap(kHalfA, kHalfB, kOffset);
  EXPECT_NEAR(o.V, 0.01, 1e-16);
  expectVecNear(o.centroid, Vec3(4.0 / 15.0, 0.425, 0.15), 1e-15, "centroid");
  expectVecNear(o.S_B, Vec3(-0.075, -1.0 / 15.0, -0.02), 1e-15, "S_B");
  const Vec3 M = Vec3(0.2, 0.425, 0.15).cross(Vec3(-0.075, 0, 0)) +
                 Vec3(4.0 / 15.0, 0.35, 0.15).cross(Vec3(0, -1.0 / 15.0, 0)) +
                 Vec3(4.0 / 15.0, 0.425, -0.1).cross(Vec3(0, 0, -0.02));
  expectVecNear(o.M_B, M, 1e-15, "M_B");
}

TEST(ContactProbeAnalytic, BoxesUnderEveryPotential) {
  const BoxOverlap o = boxOverlap(kHalfA, kHalfB, kOffset);
  const json c = pair("boxes", box(kHalfA, kPosA), box(kHalfB, kPosA + kOffset));
  for (const PotentialSpec& pot :
       {PotentialSpec{"power", 2.5, 2.0}, PotentialSpec{"power", 7.0, 3.0},
        PotentialSpec{"power", 1.5, 1.0}, PotentialSpec{"linear", 3.0, 2.0},
        PotentialSpec{"hertz", 4.0, 2.0}}) {
    SCOPED_TRACE(pot.model + " kn=" + std::to_string(pot.kn) + " m=" + std::to_string(pot.m));
    const ProbeRun r = runDoc(document(json::array({c}), pot.toJson()));
    EXPECT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(r.lines.size(), 1u) << r.out;
    expectBoxAnswer(r.lines[0], o, kPosA, pot);
  }
}

TEST(ContactProbeAnalytic, DefaultPotentialIsPowerTwoWithUnitStiffness) {
  const BoxOverlap o = boxOverlap(kHalfA, kHalfB, kOffset);
  json bodyA = {{"shape", "box"},
                {"half_extents", arr(kHalfA)}};  // position and orientation absent
  json bodyB = {{"shape", "box"}, {"half_extents", arr(kHalfB)}, {"position", arr(kOffset)}};
  for (const json& doc : {document(json::array({pair("d", bodyA, bodyB)})),
                          document(json::array({pair("d", bodyA, bodyB)}), json::object())}) {
    const ProbeRun r = runDoc(doc);
    EXPECT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(r.lines.size(), 1u);
    expectBoxAnswer(r.lines[0], o, Vec3::Zero(), PotentialSpec{"power", 1.0, 2.0});
  }
}

TEST(ContactProbeAnalytic, QuaternionIsXyzwOrder) {
  // 90° about z turns B's half extents (0.5, 0.25, 0.3) into (0.25, 0.5, 0.3). Read as
  // (w, x, y, z) the same numbers are a half turn about (0, 1, 1)/√2: extents (0.5, 0.3, 0.25).
  const double s = std::sqrt(0.5);
  const Quat qz(s, 0, 0, s);  // Eigen: w first
  const Vec3 d(0.5, 0.1, 0.0);
  const BoxOverlap o = boxOverlap(kHalfA, Vec3(0.25, 0.5, 0.3), d);
  ASSERT_NEAR(o.V, (1.0 / 12.0) * 0.9 * 0.6, 1e-15);
  ASSERT_GT(std::abs(boxOverlap(kHalfA, Vec3(0.5, 0.3, 0.25), d).V - o.V), 1e-3);
  ASSERT_GT(std::abs(boxOverlap(kHalfA, kHalfB, d).V - o.V), 1e-3);

  const PotentialSpec pot{"power", 2.0, 2.0};
  json doc = document(
      json::array({pair("box", box(kHalfA, kPosA), box(kHalfB, kPosA + d, qz)),
                   pair("hull", box(kHalfA, kPosA), hull(boxCorners(kHalfB), kPosA + d, qz)),
                   pair("prerotated", box(kHalfA, kPosA),
                        hull(boxCorners(Vec3(0.25, 0.5, 0.3)), kPosA + d))}),
      pot.toJson());
  const std::string text = doc.dump();
  // The literal order in the file: [0, 0, s, s] with w last.
  ASSERT_NE(text.find("\"orientation\":[0.0,0.0,0.7071067811865476,0.7071067811865476]"),
            std::string::npos)
      << text;
  const ProbeRun r = runDoc(doc);
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 3u);
  for (const json& line : r.lines) {
    SCOPED_TRACE(line.dump());
    expectBoxAnswer(line, o, kPosA, pot);
  }
}

TEST(ContactProbeAnalytic, OrientationOfBodyARotatesItsVertices) {
  // A rotated by 90° about x: half extents (1/3, 0.5, 0.4) become (1/3, 0.4, 0.5).
  const double s = std::sqrt(0.5);
  const Quat qx(s, s, 0, 0);
  const BoxOverlap o = boxOverlap(Vec3(1.0 / 3.0, 0.4, 0.5), kHalfB, kOffset);
  const ProbeRun r = runDoc(
      document(json::array({pair("ax", box(kHalfA, kPosA, qx), box(kHalfB, kPosA + kOffset))})));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 1u);
  expectBoxAnswer(r.lines[0], o, kPosA, PotentialSpec{"power", 1.0, 2.0});
}

TEST(ContactProbeAnalytic, SquaresCornerCornerLinear) {
  // Unit squares, B at A + (0.8, 0.7): overlap [0.3, 0.5] x [0.2, 0.5] about A, area 0.06.
  // B's boundary enters A at g = (0.3, 0.5) and leaves at h = (0.5, 0.2).
  const double kn = 3.0;
  const Vec2 oA(2.0, -1.0), d(0.8, 0.7);
  const Vec2 g(0.3, 0.5), h(0.5, 0.2);
  const ProbeRun r = runDoc(
      document(json::array({pair("cc", polygon(square(0.5), oA), polygon(square(0.5), oA + d))}),
               {{"model", "linear"}, {"kn", kn}}));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 1u);
  const json& line = r.lines[0];
  ASSERT_FALSE(line.contains("error")) << line.dump();
  EXPECT_FALSE(line.contains("volume"));
  EXPECT_NEAR(num(line["area"]), 0.06, 1e-15);
  expectVecNear(v2(line["centroid"]), Vec2(oA + Vec2(0.4, 0.35)), 1e-14, "centroid");
  const Vec2 F = v2(line["force_on_a"]);
  EXPECT_NEAR(F.norm(), kn * (g - h).norm(), 1e-13);
  EXPECT_NEAR(F.dot(g - h), 0.0, 1e-13);  // the normal is perpendicular to the chord
  expectVecNear(F, Vec2(kn * Vec2(-0.3, -0.2)), 1e-13, "force_on_a");
  ASSERT_TRUE(line["torque_on_a"].is_number()) << "2D torque is a scalar";
  // Edge midpoints (0.3, 0.35) and (0.4, 0.2) about A: 0.35 * 0.3 - 0.4 * 0.2 = 0.025.
  EXPECT_NEAR(num(line["torque_on_a"]), kn * 0.025, 1e-13);
  expectVecNear(v2(line["contact_point"]), Vec2(oA + 0.5 * (g + h)), 1e-13,
                "contact point = chord midpoint");
  expectVecNear(v2(line["normal"]), Vec2(Vec2(-0.3, -0.2).normalized()), 1e-14, "normal");
  EXPECT_NEAR(num(line["potential_energy"]), kn * 0.06, 1e-14);
}

TEST(ContactProbeAnalytic, PolygonAngleIsCounterClockwiseRadians) {
  // A rectangle (0.5, 0.25) turned by +90° is (0.25, 0.5); B a unit square at (0.5, 0.3).
  // Overlap [0.25, 0.5] x [-0.2, 0.5]: area 0.175; B's left edge (length 0.7) and bottom edge
  // (length 0.25) lie inside A.
  const ProbeRun r = runDoc(
      document(json::array({pair("rot", polygon(rectangle(0.5, 0.25), Vec2::Zero(), M_PI / 2),
                                 polygon(square(0.5), Vec2(0.5, 0.3)))}),
               {{"model", "linear"}, {"kn", 1.0}}));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 1u);
  EXPECT_NEAR(num(r.lines[0]["area"]), 0.25 * 0.7, 1e-14);
  expectVecNear(v2(r.lines[0]["force_on_a"]), Vec2(-0.7, -0.25), 1e-14, "force_on_a");
}

// ---------------------------------------------------------------------------------------
// Properties

TEST(ContactProbeProperties, RigidMotionOfTheWholeSceneMovesTheAnswer) {
  const Quat qA = unitQuat(0.9, 0.2, -0.3, 0.1), qB = unitQuat(0.4, -0.5, 0.6, 0.2);
  const Vec3 pA(0.3, -0.2, 0.1), pB(0.95, 0.05, 0.25);
  const Quat q0 = unitQuat(0.3, 0.8, -0.4, 0.35);
  const Vec3 t0(-4.0, 7.5, 2.25);
  const Eigen::Matrix3d R0 = q0.toRotationMatrix();
  const Vec2 qA2(0.1, 0.2), qB2(0.85, 0.45);
  const double angle0 = 0.7;
  const Eigen::Matrix2d R2 = Eigen::Rotation2Dd(angle0).toRotationMatrix();
  const Vec2 t2(3.0, -1.0);
  json cases = json::array(
      {pair("3d", hull(hullA(), pA, qA), hull(hullB(), pB, qB)),
       pair("3d-moved", hull(hullA(), R0 * pA + t0, q0 * qA), hull(hullB(), R0 * pB + t0, q0 * qB)),
       pair("2d", polygon(polygonA(), qA2, 0.3), polygon(polygonB(), qB2, -0.4)),
       pair("2d-moved", polygon(polygonA(), R2 * qA2 + t2, 0.3 + angle0),
            polygon(polygonB(), R2 * qB2 + t2, -0.4 + angle0))});
  const ProbeRun r = runDoc(document(cases, {{"model", "hertz"}, {"kn", 50.0}}));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 4u);
  const json &a = r.lines[0], &b = r.lines[1], &c = r.lines[2], &d = r.lines[3];
  ASSERT_GT(num(a["volume"]), 1e-3) << a.dump();
  ASSERT_FALSE(a["normal"].is_null());
  const double tol = 1e-10;
  EXPECT_NEAR(num(b["volume"]), num(a["volume"]), tol * num(a["volume"]));
  EXPECT_NEAR(num(b["potential_energy"]), num(a["potential_energy"]),
              tol * num(a["potential_energy"]));
  expectVecNear(v3(b["centroid"]), Vec3(R0 * v3(a["centroid"]) + t0), tol * 10, "centroid");
  expectVecNear(v3(b["force_on_a"]), Vec3(R0 * v3(a["force_on_a"])), tol, "force");
  expectVecNear(v3(b["torque_on_a"]), Vec3(R0 * v3(a["torque_on_a"])), tol,
                "torque about A's position");
  expectVecNear(v3(b["contact_point"]), Vec3(R0 * v3(a["contact_point"]) + t0), tol * 10,
                "contact point");
  expectVecNear(v3(b["normal"]), Vec3(R0 * v3(a["normal"])), tol, "normal");

  ASSERT_GT(num(c["area"]), 1e-3) << c.dump();
  EXPECT_NEAR(num(d["area"]), num(c["area"]), tol * num(c["area"]));
  expectVecNear(v2(d["centroid"]), Vec2(R2 * v2(c["centroid"]) + t2), tol * 10, "2D centroid");
  expectVecNear(v2(d["force_on_a"]), Vec2(R2 * v2(c["force_on_a"])), tol, "2D force");
  EXPECT_NEAR(num(d["torque_on_a"]), num(c["torque_on_a"]), tol);
  expectVecNear(v2(d["contact_point"]), Vec2(R2 * v2(c["contact_point"]) + t2), tol * 10,
                "2D contact point");
}

TEST(ContactProbeProperties, SwappingTheBodiesGivesTheReactionOnTheSameLine) {
  const Quat qA = unitQuat(0.9, 0.2, -0.3, 0.1), qB = unitQuat(0.4, -0.5, 0.6, 0.2);
  const Vec3 pA(5.3, -1.2, 0.1), pB(5.95, -1.0, 0.35);
  const Vec2 pA2(-1.0, 2.0), pB2(-0.3, 2.4);
  const json A = hull(hullA(), pA, qA), B = hull(hullB(), pB, qB);
  const json A2 = polygon(polygonA(), pA2, 0.3), B2 = polygon(polygonB(), pB2, -1.1);
  const ProbeRun r = runDoc(document(
      json::array({pair("ab", A, B), pair("ba", B, A), pair("ab2", A2, B2), pair("ba2", B2, A2)}),
      {{"model", "power"}, {"kn", 1e3}, {"m", 2.0}}));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 4u);
  const json &ab = r.lines[0], &ba = r.lines[1], &ab2 = r.lines[2], &ba2 = r.lines[3];
  ASSERT_GT(num(ab["volume"]), 1e-3) << ab.dump();
  const double tol = 1e-10;
  EXPECT_NEAR(num(ba["volume"]), num(ab["volume"]), tol * num(ab["volume"]));
  EXPECT_NEAR(num(ba["potential_energy"]), num(ab["potential_energy"]),
              tol * num(ab["potential_energy"]));
  expectVecNear(v3(ba["centroid"]), v3(ab["centroid"]), tol, "centroid");
  const Vec3 F = v3(ab["force_on_a"]), T = v3(ab["torque_on_a"]);
  expectVecNear(v3(ba["force_on_a"]), Vec3(-F), tol * F.norm(), "reaction force");
  // B's torque about its own position, from the same line of action.
  expectVecNear(v3(ba["torque_on_a"]), Vec3(-T - (pA - pB).cross(F)), tol * (T.norm() + F.norm()),
                "reaction torque");
  expectVecNear(v3(ba["normal"]), Vec3(-v3(ab["normal"])), tol, "normal");
  expectVecNear(v3(ba["contact_point"]), v3(ab["contact_point"]), tol * 10, "contact point");
  // The force pushes A away from B.
  EXPECT_LT(F.dot(pB - pA), 0.0);

  ASSERT_GT(num(ab2["area"]), 1e-3) << ab2.dump();
  EXPECT_NEAR(num(ba2["area"]), num(ab2["area"]), tol * num(ab2["area"]));
  const Vec2 F2 = v2(ab2["force_on_a"]);
  const double T2 = num(ab2["torque_on_a"]);
  const Vec2 dAB = pA2 - pB2;
  expectVecNear(v2(ba2["force_on_a"]), Vec2(-F2), tol * F2.norm(), "2D reaction force");
  EXPECT_NEAR(num(ba2["torque_on_a"]), -T2 - (dAB.x() * F2.y() - dAB.y() * F2.x()),
              tol * (std::abs(T2) + F2.norm()));
  expectVecNear(v2(ba2["contact_point"]), v2(ab2["contact_point"]), tol * 10, "2D contact point");
}

TEST(ContactProbeProperties, ForceAndTorqueAreMinusTheEnergyGradient) {
  // Energy conservation through the probe: the printed force and torque are the negative
  // gradient of the printed potential energy under translations and rotations of A.
  const Quat qA = unitQuat(0.9, 0.2, -0.3, 0.1), qB = unitQuat(0.4, -0.5, 0.6, 0.2);
  const Vec3 pA(1.0, 2.0, -0.5), pB(1.7, 2.15, -0.3);
  const double h = 1e-5;
  json cases = json::array({pair("base", hull(hullA(), pA, qA), hull(hullB(), pB, qB))});
  for (int k = 0; k < 3; ++k) {
    for (double s : {1.0, -1.0}) {
      cases.push_back(
          pair("t", hull(hullA(), pA + s * h * Vec3::Unit(k), qA), hull(hullB(), pB, qB)));
      const Quat dq(Eigen::AngleAxisd(s * h, Vec3::Unit(k)));
      cases.push_back(pair("r", hull(hullA(), pA, dq * qA), hull(hullB(), pB, qB)));
    }
  }
  const Vec2 pA2(0.0, 0.0), pB2(0.75, 0.35);
  cases.push_back(pair("base2", polygon(polygonA(), pA2, 0.2), polygon(polygonB(), pB2, 0.9)));
  for (double s : {1.0, -1.0}) {
    cases.push_back(
        pair("tx", polygon(polygonA(), pA2 + Vec2(s * h, 0), 0.2), polygon(polygonB(), pB2, 0.9)));
    cases.push_back(
        pair("ty", polygon(polygonA(), pA2 + Vec2(0, s * h), 0.2), polygon(polygonB(), pB2, 0.9)));
    cases.push_back(
        pair("r", polygon(polygonA(), pA2, 0.2 + s * h), polygon(polygonB(), pB2, 0.9)));
  }
  const ProbeRun r = runDoc(document(cases, {{"model", "power"}, {"kn", 10.0}, {"m", 2.0}}));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), cases.size());
  auto E = [&](std::size_t i) { return num(r.lines[i]["potential_energy"]); };
  const Vec3 F = v3(r.lines[0]["force_on_a"]), T = v3(r.lines[0]["torque_on_a"]);
  ASSERT_GT(F.norm(), 1e-4) << r.lines[0].dump();
  const double tol = 1e-6 * (F.norm() + T.norm());
  for (int k = 0; k < 3; ++k) {
    const std::size_t i = 1 + 4 * static_cast<std::size_t>(k);  // +t, +r, -t, -r
    EXPECT_NEAR(-(E(i) - E(i + 2)) / (2 * h), F[k], tol) << "force component " << k;
    EXPECT_NEAR(-(E(i + 1) - E(i + 3)) / (2 * h), T[k], tol) << "torque component " << k;
  }
  const std::size_t b = 13;
  const Vec2 F2 = v2(r.lines[b]["force_on_a"]);
  const double T2 = num(r.lines[b]["torque_on_a"]);
  ASSERT_GT(F2.norm(), 1e-4) << r.lines[b].dump();
  const double tol2 = 1e-6 * (F2.norm() + std::abs(T2));
  EXPECT_NEAR(-(E(b + 1) - E(b + 4)) / (2 * h), F2.x(), tol2);
  EXPECT_NEAR(-(E(b + 2) - E(b + 5)) / (2 * h), F2.y(), tol2);
  EXPECT_NEAR(-(E(b + 3) - E(b + 6)) / (2 * h), T2, tol2);
}

// ---------------------------------------------------------------------------------------
// Output format

TEST(ContactProbeOutput, JsonLinesOneLinePerCaseInInputOrder) {
  const json A = box(Vec3(0.5, 0.5, 0.5)), B = box(Vec3(0.5, 0.5, 0.5), Vec3(0.9, 0.1, 0));
  json cases = json::array();
  cases.push_back(pair("zeta", A, B));
  cases.push_back(pair(17, polygon(square(0.5)), polygon(square(0.5), Vec2(0.9, 0.2))));
  cases.push_back({{"a", A}, {"b", B}});  // no id: the index, 2
  cases.push_back(pair("bad", A, {{"shape", "cone"}}));
  cases.push_back(pair("alpha", A, box(Vec3(0.5, 0.5, 0.5), Vec3(5, 0, 0))));
  cases.push_back(pair(2.5, A, B));
  const ProbeRun r = runDoc(document(cases));
  EXPECT_EQ(r.status, 1) << r.err;
  ASSERT_EQ(r.lines.size(), cases.size()) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), static_cast<long>(cases.size()));
  const std::vector<json> ids = {"zeta", 17, 2, "bad", "alpha", 2.5};
  for (std::size_t i = 0; i < ids.size(); ++i) {
    ASSERT_TRUE(r.lines[i].is_object());
    EXPECT_EQ(r.lines[i]["id"], ids[i]) << r.lines[i].dump();
  }
  EXPECT_TRUE(r.lines[1]["id"].is_number_integer());
  EXPECT_TRUE(r.lines[2]["id"].is_number_integer());
  EXPECT_EQ(r.out.find("NaN"), std::string::npos);
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
  EXPECT_EQ(r.out.find("Infinity"), std::string::npos);

  // The documented keys, and their types.
  const std::set<std::string> keys3 = {"id",         "volume",          "centroid",
                                       "force_on_a", "torque_on_a",     "contact_point",
                                       "normal",     "potential_energy"};
  const std::set<std::string> keys2 = {
      "id",          "area",          "centroid", "force_on_a",
      "torque_on_a", "contact_point", "normal",   "potential_energy"};
  auto keysOf = [](const json& j) {
    std::set<std::string> k;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() != "warnings") k.insert(it.key());
    }
    return k;
  };
  EXPECT_EQ(keysOf(r.lines[0]), keys3);
  EXPECT_EQ(keysOf(r.lines[1]), keys2);
  EXPECT_EQ(keysOf(r.lines[3]), (std::set<std::string>{"id", "error"}));
  EXPECT_EQ(keysOf(r.lines[4]), keys3);
  EXPECT_EQ(r.lines[0]["torque_on_a"].size(), 3u);
  EXPECT_TRUE(r.lines[1]["torque_on_a"].is_number());
  EXPECT_EQ(r.lines[1]["force_on_a"].size(), 2u);
  EXPECT_EQ(r.lines[1]["contact_point"].size(), 2u);
  // Two equal unit-ish cubes overlapping 0.1 x 0.9 x 1: full precision survives the output.
  EXPECT_NEAR(num(r.lines[0]["volume"]), 0.1 * 0.9 * 1.0, 1e-15);
}

TEST(ContactProbeOutput, SeparatedAndTouchingGiveZeroAndNulls) {
  const json A = box(Vec3(0.5, 0.5, 0.5), Vec3(1, 1, 1));
  const ProbeRun r = runDoc(document(json::array(
      {pair("apart", A, box(Vec3(0.5, 0.5, 0.5), Vec3(3, 1, 1))),
       pair("touching", A, box(Vec3(0.5, 0.5, 0.5), Vec3(2, 1, 1))),
       pair("apart2d", polygon(square(0.5)), polygon(square(0.5), Vec2(0, 1.5), 0.3))})));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 3u);
  for (int i = 0; i < 2; ++i) {
    const json& line = r.lines[static_cast<std::size_t>(i)];
    SCOPED_TRACE(line.dump());
    EXPECT_FALSE(line.contains("error"));
    EXPECT_EQ(num(line["volume"]), 0.0);
    EXPECT_TRUE(line["centroid"].is_null());
    EXPECT_TRUE(line["contact_point"].is_null());
    EXPECT_TRUE(line["normal"].is_null());
    EXPECT_EQ(v3(line["force_on_a"]), Vec3::Zero());
    EXPECT_EQ(v3(line["torque_on_a"]), Vec3::Zero());
    EXPECT_EQ(num(line["potential_energy"]), 0.0);
    EXPECT_FALSE(line.contains("contained"));
  }
  const json& l2 = r.lines[2];
  EXPECT_EQ(num(l2["area"]), 0.0);
  EXPECT_EQ(v2(l2["force_on_a"]), Vec2::Zero());
  EXPECT_EQ(num(l2["torque_on_a"]), 0.0);
  EXPECT_TRUE(l2["contact_point"].is_null());
  EXPECT_TRUE(l2["normal"].is_null());
  EXPECT_TRUE(l2["centroid"].is_null());
}

TEST(ContactProbeOutput, ContainedBodyIsFlaggedWithZeroForce) {
  const ProbeRun r = runDoc(document(json::array(
      {pair("inner-b", box(Vec3(1, 1, 1), Vec3(4, 0, 0)),
            box(Vec3(0.2, 0.3, 0.1), Vec3(4.3, 0.1, 0))),
       pair("inner-a", box(Vec3(0.2, 0.3, 0.1), Vec3(4.3, 0.1, 0)),
            box(Vec3(1, 1, 1), Vec3(4, 0, 0))),
       pair("inner-2d", polygon(square(1.0)), polygon(square(0.25), Vec2(0.2, -0.3), 0.4))})));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 3u);
  for (int i = 0; i < 2; ++i) {
    const json& line = r.lines[static_cast<std::size_t>(i)];
    SCOPED_TRACE(line.dump());
    EXPECT_EQ(line.value("contained", false), true);
    EXPECT_NEAR(num(line["volume"]), 0.4 * 0.6 * 0.2, 1e-15);
    expectVecNear(v3(line["centroid"]), Vec3(4.3, 0.1, 0), 1e-14, "centroid");
    EXPECT_EQ(v3(line["force_on_a"]), Vec3::Zero());
    EXPECT_EQ(v3(line["torque_on_a"]), Vec3::Zero());
    EXPECT_TRUE(line["contact_point"].is_null());
    EXPECT_TRUE(line["normal"].is_null());
  }
  const json& l2 = r.lines[2];
  EXPECT_EQ(l2.value("contained", false), true) << l2.dump();
  EXPECT_NEAR(num(l2["area"]), 0.25, 1e-15);
  EXPECT_EQ(v2(l2["force_on_a"]), Vec2::Zero());
  EXPECT_TRUE(l2["normal"].is_null());
}

TEST(ContactProbeOutput, ZeroNetForceWithoutContainmentHasNoLineOfAction) {
  // A thin slab through a cube (and a bar through a square): B's surface inside A is two
  // opposite faces, S_B = 0, so there is no normal and no contact point, but no NaN either.
  const ProbeRun r = runDoc(document(
      json::array({pair("slab", box(Vec3(0.5, 0.5, 0.5)), box(Vec3(2, 2, 0.05), Vec3(0, 0, 0.1))),
                   pair("bar", polygon(square(0.5)), polygon(rectangle(2, 0.05), Vec2(0, 0.1)))})));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 2u);
  EXPECT_NEAR(num(r.lines[0]["volume"]), 0.1, 1e-14);
  EXPECT_NEAR(num(r.lines[1]["area"]), 0.1, 1e-14);
  for (const json& line : r.lines) {
    SCOPED_TRACE(line.dump());
    EXPECT_FALSE(line.contains("error"));
    EXPECT_FALSE(line.contains("contained"));
    EXPECT_TRUE(line["normal"].is_null());
    EXPECT_TRUE(line["contact_point"].is_null());
    EXPECT_FALSE(line["centroid"].is_null());
    EXPECT_GT(num(line["potential_energy"]), 0.0);
  }
  EXPECT_LE(v3(r.lines[0]["force_on_a"]).norm(), 1e-14);
  EXPECT_LE(v2(r.lines[1]["force_on_a"]).norm(), 1e-14);
}

TEST(ContactProbeOutput, UnknownKeysWarnButTheCaseAnswers) {
  json a = box(Vec3(0.5, 0.5, 0.5));
  a["postion"] = json::array({5, 0, 0});  // a typo: position stays at its default
  const ProbeRun r =
      runDoc(document(json::array({pair("typo", a, box(Vec3(0.5, 0.5, 0.5), Vec3(0.8, 0, 0)))})));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 1u);
  EXPECT_NEAR(num(r.lines[0]["volume"]), 0.2, 1e-14);
  ASSERT_TRUE(r.lines[0].contains("warnings")) << r.lines[0].dump();
  EXPECT_NE(r.lines[0]["warnings"].dump().find("cases[0].a.postion"), std::string::npos)
      << r.lines[0].dump();
}

// ---------------------------------------------------------------------------------------
// Bad input

TEST(ContactProbeErrors, EachBadCaseNamesItsFieldAndTheRunGoesOn) {
  const json goodA = box(Vec3(0.5, 0.5, 0.5)), goodB = box(Vec3(0.5, 0.5, 0.5), Vec3(0.8, 0, 0));
  const json tri = polygon({{0, 0}, {1, 0}, {0, 1}});
  auto withKey = [](json body, const std::string& key, const json& value) {
    body[key] = value;
    return body;
  };
  auto without = [](json body, const std::string& key) {
    body.erase(key);
    return body;
  };
  struct Bad {
    json a, b;
    std::string field;  // after "cases[i]"
  };
  const std::vector<Bad> bad = {
      {hull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}), goodB, ".a.vertices"},  // 3 points
      {goodA, hull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 3, 0}}),
       ".b.vertices"},                                                             // coplanar
      {goodA, hull({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}}), ".b.vertices"},  // collinear
      {polygon({{0, 0}, {2, 0}, {1, 0.5}, {2, 2}, {0, 2}}), tri, ".a.vertices"},   // non-convex
      {tri, polygon({{0, 0}, {0, 1}, {1, 0}}), ".b.vertices"},                     // clockwise
      {tri, polygon({{0, 0}, {1, 0}}), ".b.vertices"},                             // 2 vertices
      {withKey(goodA, "orientation", {0, 0, 0, 1.01}), goodB, ".a.orientation"},
      {withKey(goodA, "orientation", {0, 0, 0, 1 + 2e-6}), goodB, ".a.orientation"},
      {goodA, withKey(goodB, "orientation", {0, 0, 0, 0}), ".b.orientation"},
      {withKey(goodA, "orientation", {nullptr, 0, 0, 1}), goodB, ".a.orientation[0]"},
      {withKey(goodA, "orientation", {0, 0, 1}), goodB, ".a.orientation"},
      {withKey(goodA, "orientation", "identity"), goodB, ".a.orientation"},
      {withKey(goodA, "shape", "torus"), goodB, ".a.shape"},
      {without(goodA, "shape"), goodB, ".a.shape"},
      {withKey(goodA, "shape", 3), goodB, ".a.shape"},
      {without(goodA, "half_extents"), goodB, ".a.half_extents"},
      {goodA, without(hull(boxCorners(Vec3(1, 1, 1))), "vertices"), ".b.vertices"},
      {without(tri, "vertices"), tri, ".a.vertices"},
      {withKey(goodA, "position", "origin"), goodB, ".a.position"},
      {withKey(goodA, "position", {1, 2}), goodB, ".a.position"},
      {withKey(goodA, "position", {1, "2", 3}), goodB, ".a.position[1]"},
      {goodA, withKey(goodB, "half_extents", {1, 1, 1, 1}), ".b.half_extents"},
      {goodA, withKey(goodB, "half_extents", {1, 0, 1}), ".b.half_extents"},
      {goodA, withKey(goodB, "half_extents", {1, -1, 1}), ".b.half_extents"},
      {goodA, withKey(goodB, "half_extents", {true, 1, 1}), ".b.half_extents[0]"},
      {goodA,
       withKey(hull(boxCorners(Vec3(1, 1, 1))), "vertices",
               json::array({{0, 0, 0}, {1, 0, 0}, {0, 1}, {0, 0, 1}})),
       ".b.vertices[2]"},
      {goodA, withKey(hull(boxCorners(Vec3(1, 1, 1))), "vertices", "cube"), ".b.vertices"},
      {withKey(tri, "position", {1, 2, 3}), tri, ".a.position"},
      {withKey(tri, "angle", "ninety"), tri, ".a.angle"},
      {withKey(tri, "vertices", json::array({{0, 0}, {1, 0, 0}, {0, 1}})), tri, ".a.vertices[1]"},
      {goodA, tri, ""},  // 3D with 2D
      {tri, goodA, ""},  // 2D with 3D
      {goodA, json(5), ".b"},
      {goodA, json(), ".b"},
      // Sizes beyond [1e-50, 1e50]. Regression: spheres and disks had no range, and a pair
      // one radius apart at r = 1e103 came out as apart; the tessellated shapes' errors
      // named neither the body nor the field.
      {{{"shape", "sphere"}, {"radius", 1e103}}, goodB, ".a.radius"},
      {{{"shape", "sphere"}, {"radius", 1e-150}}, goodB, ".a.radius"},
      {{{"shape", "disk"}, {"radius", 1e200}}, tri, ".a.radius"},
      {goodA, {{"shape", "ellipsoid"}, {"radii", {1e60, 1, 1}}}, ".b.radii[0]"},
      {goodA, {{"shape", "cylinder"}, {"radius", 1}, {"half_height", 1e200}}, ".b.half_height"},
      {goodA, {{"shape", "cone"}, {"radius", 1e-9}, {"half_height", 1}}, ".b"},  // spans no volume
      {polygon({{0, 0}, {1e200, 0}, {0, 1e200}}), tri, ".a.vertices"},
  };
  json cases = json::array({pair("first", goodA, goodB)});
  for (std::size_t i = 0; i < bad.size(); ++i)
    cases.push_back(pair("bad" + std::to_string(i), bad[i].a, bad[i].b));
  cases.push_back({{"id", "no-b"}, {"a", goodA}});
  cases.push_back(json("not a case"));
  cases.push_back({{"id", json::array({1})}, {"a", goodA}, {"b", goodB}});
  cases.push_back(pair("last", goodA, goodB));
  const ProbeRun r = runDoc(document(cases));
  EXPECT_EQ(r.status, 1) << r.err;
  ASSERT_EQ(r.lines.size(), cases.size()) << r.out;

  EXPECT_EQ(errorOf(r.lines.front()), "");
  EXPECT_EQ(errorOf(r.lines.back()), "");
  EXPECT_EQ(r.lines.back()["id"], "last");
  EXPECT_NEAR(num(r.lines.back()["volume"]), 0.2, 1e-15);
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const json& line = r.lines[i + 1];
    const std::string path = "cases[" + std::to_string(i + 1) + "]" + bad[i].field;
    SCOPED_TRACE("case " + std::to_string(i + 1) + ": " + cases[i + 1].dump());
    EXPECT_EQ(line["id"], "bad" + std::to_string(i));
    const std::string e = errorOf(line);
    ASSERT_FALSE(e.empty()) << line.dump();
    EXPECT_EQ(e.rfind(path, 0), 0u) << "error does not start with " << path << ": " << e;
    EXPECT_FALSE(line.contains("volume") || line.contains("area")) << line.dump();
    if (bad[i].field.empty()) {  // mixing 2D and 3D: the message says why
      EXPECT_NE(e.find("2D"), std::string::npos) << e;
      EXPECT_NE(e.find("3D"), std::string::npos) << e;
    }
  }
  const std::size_t n = bad.size();
  EXPECT_NE(errorOf(r.lines[n + 1]).find("cases[" + std::to_string(n + 1) + "].b"),
            std::string::npos)
      << r.lines[n + 1].dump();
  EXPECT_EQ(r.lines[n + 2]["id"], n + 2);  // not an object: the index stands in for the id
  EXPECT_NE(errorOf(r.lines[n + 2]).find("cases[" + std::to_string(n + 2) + "]"),
            std::string::npos);
  EXPECT_EQ(r.lines[n + 3]["id"], n + 3);  // ill-typed id
  EXPECT_NE(errorOf(r.lines[n + 3]).find("cases[" + std::to_string(n + 3) + "].id"),
            std::string::npos);
}

TEST(ContactProbeErrors, QuaternionNormToleranceIsOneMillionth) {
  const json A = box(Vec3(0.5, 0.5, 0.5)), B = box(Vec3(0.5, 0.5, 0.5), Vec3(0.8, 0, 0));
  auto turned = [&](const json& q) {
    json b = B;
    b["orientation"] = q;
    return b;
  };
  // A quarter turn about z (which maps the cube onto itself), scaled off unit norm.
  const double s = std::sqrt(0.5);
  auto quarter = [&](double scale) { return json::array({0.0, 0.0, s * scale, s * scale}); };
  const ProbeRun r = runDoc(document(json::array(
      {pair("in", A, turned(quarter(1 + 5e-7))), pair("in-low", A, turned(quarter(1 - 5e-7))),
       pair("out", A, turned(quarter(1 + 3e-6))), pair("out-low", A, turned(quarter(1 - 3e-6)))})));
  EXPECT_EQ(r.status, 1);
  ASSERT_EQ(r.lines.size(), 4u);
  EXPECT_EQ(errorOf(r.lines[0]), "");
  EXPECT_EQ(errorOf(r.lines[1]), "");
  // Accepted, and normalised before use: an unnormalised q would scale B by |q|^2.
  EXPECT_NEAR(num(r.lines[0]["volume"]), 0.2, 1e-13);
  EXPECT_NEAR(num(r.lines[1]["volume"]), 0.2, 1e-13);
  EXPECT_NE(errorOf(r.lines[2]).find("cases[2].b.orientation"), std::string::npos);
  EXPECT_NE(errorOf(r.lines[3]).find("cases[3].b.orientation"), std::string::npos);
}

TEST(ContactProbeErrors, InvalidJsonReportsLineAndColumn) {
  // The bad literal `tru` is followed by a space at line 3, column 13 (nlohmann stops there).
  const ProbeRun r = runText("{\"cases\": [\n  {\"id\": 1,\n    \"a\": tru }\n]}\n");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find("line 3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("column 13"), std::string::npos) << r.err;

  const ProbeRun comma = runText("{\n\"cases\":\n\n   [1,,2]}");
  EXPECT_EQ(comma.status, 2);
  EXPECT_NE(comma.err.find("line 4, column 7"), std::string::npos) << comma.err;

  // A number too large for a double is reported with its place too.
  const ProbeRun overflow = runText("{\"cases\": [\n 1e400]}");
  EXPECT_EQ(overflow.status, 2);
  EXPECT_NE(overflow.err.find("line 2"), std::string::npos) << overflow.err;

  for (const std::string& text : {std::string(""), std::string("{\"cases\": []} trailing"),
                                  std::string("{\"cases\": [}"), std::string("{'cases': []}")}) {
    const ProbeRun bad = runText(text);
    EXPECT_EQ(bad.status, 2) << text;
    EXPECT_NE(bad.err.find("line "), std::string::npos) << text << " -> " << bad.err;
    EXPECT_NE(bad.err.find("column "), std::string::npos) << text << " -> " << bad.err;
    EXPECT_TRUE(bad.out.empty());
  }
}

TEST(ContactProbeErrors, MalformedTopLevelAndBadPotentialAreFileErrors) {
  const json goodCase =
      pair("c", box(Vec3(0.5, 0.5, 0.5)), box(Vec3(0.5, 0.5, 0.5), Vec3(0.8, 0, 0)));
  struct FileBad {
    std::string text;
    std::string mention;
  };
  const std::vector<FileBad> bad = {
      {"[]", "top level"},
      {"3", "top level"},
      {"{}", "cases"},
      {"{\"case\": []}", "cases"},
      {"{\"cases\": {}}", "cases"},
      {"{\"cases\": null}", "cases"},
      {document(json::array({goodCase}), {{"kn", -1.0}}).dump(), "potential.kn"},
      {document(json::array({goodCase}), {{"kn", 0.0}}).dump(), "potential.kn"},
      {document(json::array({goodCase}), {{"kn", "stiff"}}).dump(), "potential.kn"},
      {document(json::array({goodCase}), {{"model", "quadratic"}}).dump(), "potential.model"},
      {document(json::array({goodCase}), {{"model", 2}}).dump(), "potential.model"},
      {document(json::array({goodCase}), {{"model", "power"}, {"m", 0.5}}).dump(), "potential.m"},
      {document(json::array({goodCase}), {{"m", "two"}}).dump(), "potential.m"},
      {document(json::array({goodCase}), "power").dump(), "potential"},
  };
  for (const FileBad& b : bad) {
    SCOPED_TRACE(b.text);
    const ProbeRun r = runText(b.text);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_NE(r.err.find(b.mention), std::string::npos) << r.err;
  }
  // An empty case list is fine.
  EXPECT_EQ(runText("{\"cases\": []}").status, 0);
}

TEST(ContactProbeErrors, UnreadableFileIsAFileError) {
  const fs::path missing = scratchDir() / "does_not_exist.json";
  const ProbeRun r = runArgs(quoted(missing.string()));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("does_not_exist.json"), std::string::npos) << r.err;
  EXPECT_EQ(runArgs(quoted(scratchDir().string())).status, 2);  // a directory
}

// ---------------------------------------------------------------------------------------
// Command line

TEST(ContactProbeCli, StdinWithDash) {
  const json doc = document(
      json::array({pair("s", box(kHalfA, kPosA), box(kHalfB, kPosA + kOffset)),
                   pair("t", polygon(square(0.5)), polygon(square(0.5), Vec2(0.8, 0.7)))}));
  const fs::path in = scratchFile("stdin");
  writeFile(in, doc.dump());
  const ProbeRun viaStdin = runArgs("-", in);
  const ProbeRun viaFile = runArgs(quoted(in.string()));
  EXPECT_EQ(viaStdin.status, 0) << viaStdin.err;
  ASSERT_EQ(viaStdin.lines.size(), 2u);
  EXPECT_EQ(viaStdin.out, viaFile.out);
  expectBoxAnswer(viaStdin.lines[0], boxOverlap(kHalfA, kHalfB, kOffset), kPosA,
                  PotentialSpec{"power", 1.0, 2.0});

  // Invalid JSON on stdin: still line and column.
  const fs::path bad = scratchFile("stdin_bad");
  writeFile(bad, "{\"cases\": [\n\n  nul]}");
  const ProbeRun r = runArgs("-", bad);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("line 3"), std::string::npos) << r.err;
}

// ---------------------------------------------------------------------------------------
// Spheres, disks, tessellated shapes and the penetration measure (closed forms)

constexpr double kPi = 3.14159265358979323846;

json sphere(double r, const Vec3& p) { return {{"shape", "sphere"}, {"radius", r}, {"position", arr(p)}}; }
json disk(double r, const Vec2& p) { return {{"shape", "disk"}, {"radius", r}, {"position", arr(p)}}; }

// The lens of two spheres (closed form) under the linear potential: |F| = kn π a², along
// the centres, no torque; the same with the bodies swapped.
TEST(ContactProbeShapes, SphereLensLinear) {
  const double rA = 1.0 / 3, rB = 0.5, D = 0.7, kn = 3.0;
  const Vec3 pA(0.2, -0.1, 0.4), u = Vec3(0.6, 0.0, 0.8);
  const json cases = json::array({pair("ab", sphere(rA, pA), sphere(rB, pA + D * u)),
                                  pair("ba", sphere(rB, pA + D * u), sphere(rA, pA))});
  const ProbeRun r = runDoc(document(cases, {{"model", "linear"}, {"kn", kn}}));
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 2u);
  const double V = kPi * std::pow(rA + rB - D, 2) *
                   (D * D + 2 * D * rA - 3 * rA * rA + 2 * D * rB + 6 * rA * rB - 3 * rB * rB) / (12 * D);
  const double x = (D * D + rA * rA - rB * rB) / (2 * D), a2 = rA * rA - x * x;
  EXPECT_NEAR(num(r.lines[0]["volume"]), V, 1e-12 * V);
  expectVecNear(v3(r.lines[0]["force_on_a"]), Vec3(-kn * kPi * a2 * u), 1e-12, "force");
  expectVecNear(v3(r.lines[0]["torque_on_a"]), Vec3(Vec3::Zero()), 1e-14, "torque");
  expectVecNear(v3(r.lines[1]["force_on_a"]), Vec3(kn * kPi * a2 * u), 1e-12, "swapped");
  EXPECT_NEAR(num(r.lines[0]["potential_energy"]), kn * V, 1e-12);
  EXPECT_FALSE(r.lines[0].contains("resolution"));
}

// A sphere centred on a cube's edge holds a quarter of its volume, on a vertex an eighth.
TEST(ContactProbeShapes, SphereOnCubeEdgeAndVertex) {
  const double h = 5.0;
  const json cube = box(Vec3(h, h, h));
  const json cases = json::array({pair("edge", sphere(1.0, Vec3(h, h, 0.3)), cube),
                                  pair("vertex", cube, sphere(1.0, Vec3(-h, h, -h)))});
  const ProbeRun r = runDoc(document(cases));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NEAR(num(r.lines[0]["volume"]), kPi / 3, 1e-9);
  EXPECT_NEAR(num(r.lines[1]["volume"]), kPi / 6, 1e-9);
}

// The penetration measure: F = kn d^{3/2} (hertz) along the centres, φ = (2/5) kn d^{5/2};
// other pairs are errors that name the pair, and the run goes on.
TEST(ContactProbeShapes, PenetrationMeasure) {
  const double rA = 0.4, rB = 0.25, D = 0.6, kn = 7.0;
  const Vec3 u = Vec3(0, 1, 0);
  const json cases = json::array({pair("s", sphere(rA, Vec3::Zero()), sphere(rB, D * u)),
                                  pair("d", disk(rA, Vec2::Zero()), disk(rB, Vec2(0, D))),
                                  pair("bad", sphere(rA, Vec3::Zero()), box(Vec3(1, 1, 1), D * u))});
  const ProbeRun r = runDoc(document(cases, {{"model", "hertz"}, {"kn", kn}, {"measure", "penetration"}}));
  EXPECT_EQ(r.status, 1);
  ASSERT_EQ(r.lines.size(), 3u);
  const double d = rA + rB - D;
  EXPECT_NEAR(num(r.lines[0]["depth"]), d, 1e-15);
  expectVecNear(v3(r.lines[0]["force_on_a"]), Vec3(-kn * std::pow(d, 1.5) * u), 1e-14, "force");
  EXPECT_NEAR(num(r.lines[0]["potential_energy"]), 0.4 * kn * std::pow(d, 2.5), 1e-15);
  // Volume and centroid stay the lens's: two caps of heights t, each V = π t² (3r - t)/3 with
  // its centroid 3 (2r - t)² / (4 (3r - t)) from its sphere's centre. Regression: the centroid
  // was the penetration contact point (the middle of the depth).
  const double tA = d * (rB - rA + D) / (2 * D), tB = d * (rA - rB + D) / (2 * D);
  const double vA = kPi * tA * tA * (3 * rA - tA) / 3, vB = kPi * tB * tB * (3 * rB - tB) / 3;
  const double zA = 3 * (2 * rA - tA) * (2 * rA - tA) / (4 * (3 * rA - tA));
  const double zB = D - 3 * (2 * rB - tB) * (2 * rB - tB) / (4 * (3 * rB - tB));
  EXPECT_NEAR(num(r.lines[0]["volume"]), vA + vB, 1e-15);
  expectVecNear(v3(r.lines[0]["centroid"]), Vec3((vA * zA + vB * zB) / (vA + vB) * u), 1e-14, "centroid");
  expectVecNear(v2(r.lines[1]["force_on_a"]), Vec2(0, -kn * std::pow(d, 1.5)), 1e-14, "2D force");
  ASSERT_TRUE(r.lines[2].contains("error"));
  const std::string e = r.lines[2]["error"];
  EXPECT_NE(e.find("sphere and disk pairs only"), std::string::npos) << e;
  EXPECT_NE(e.find("\"box\""), std::string::npos) << e;
  const ProbeRun bad = runDoc(document(cases, {{"measure", "depth"}}));
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("potential.measure"), std::string::npos) << bad.err;
}

// A tessellated cylinder standing on a box: its flat face is exact, so the force is the
// face's (linear: kn π r²) and the answer reports the resolution; a finer tolerance gives
// more segments; a bad tolerance names the field.
TEST(ContactProbeShapes, TessellatedShapesReportTheirResolution) {
  const double r = 0.3, hh = 0.4, kn = 2.0;
  json cyl = {{"shape", "cylinder"}, {"radius", r}, {"half_height", hh}};
  json fine = cyl;
  fine["tolerance"] = 1e-3;
  json badTol = cyl;
  badTol["tolerance"] = 0.7;
  const json floor = box(Vec3(1, 1, 1), Vec3(0, 0, -1 - hh + 0.01));
  const json cases = json::array({pair("auto", cyl, floor), pair("fine", fine, floor), pair("bad", badTol, floor),
                                  pair("capsule", {{"shape", "capsule"}, {"radius", 0.2}, {"half_height", 0.1}},
                                       sphere(0.3, Vec3(0.45, 0, 0))),
                                  pair("ellipsoid", {{"shape", "ellipsoid"}, {"radii", {0.3, 0.2, 0.1}}},
                                       box(Vec3(1, 1, 1), Vec3(0, 0, -1.09)))});
  const ProbeRun run = runDoc(document(cases, {{"model", "linear"}, {"kn", kn}}));
  EXPECT_EQ(run.status, 1);
  ASSERT_EQ(run.lines.size(), 5u);
  for (int i : {0, 1}) {
    const json& l = run.lines[static_cast<std::size_t>(i)];
    ASSERT_TRUE(l.contains("resolution")) << l.dump();
    const int n = l["resolution"]["a"]["segments"];
    // The cap is the regular n-gon inscribed in (or scaled about) the circle.
    const double area = -num(l["force_on_a"][2]) / kn;
    EXPECT_NEAR(num(l["force_on_a"][2]) / kn, kPi * r * r, 0.02 * kPi * r * r);
    (void)area;
    EXPECT_GE(n, 8);
    EXPECT_LE(num(l["resolution"]["a"]["tolerance"]), i == 1 ? 1e-3 : 0.05);
  }
  EXPECT_GT(run.lines[1]["resolution"]["a"]["segments"].get<int>(), run.lines[0]["resolution"]["a"]["segments"].get<int>());
  ASSERT_TRUE(run.lines[2].contains("error"));
  EXPECT_NE(run.lines[2]["error"].get<std::string>().find("tolerance"), std::string::npos);
  EXPECT_TRUE(run.lines[3].contains("resolution") && run.lines[3]["resolution"].contains("a") &&
              !run.lines[3]["resolution"].contains("b"));
  EXPECT_GT(num(run.lines[4]["volume"]), 0.0);
}

TEST(ContactProbeCli, HelpDocumentsTheContract) {
  const ProbeRun r = runArgs("--help", {}, false);
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* word : {"cases",
                           "potential",
                           "linear",
                           "hertz",
                           "power",
                           "hull",
                           "box",
                           "polygon",
                           "half_extents",
                           "vertices",
                           "position",
                           "orientation",
                           "angle",
                           "(x, y, z, w)",
                           "JSON Lines",
                           "volume",
                           "area",
                           "centroid",
                           "force_on_a",
                           "torque_on_a",
                           "contact_point",
                           "normal",
                           "potential_energy",
                           "contained",
                           "error",
                           "warnings",
                           "EXIT",
                           "standard input",
                           "line and column",
                           "sphere",
                           "cylinder",
                           "capsule",
                           "cone",
                           "ellipsoid",
                           "disk",
                           "measure",
                           "penetration",
                           "resolution"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << "--help does not mention " << word;
  }
}

TEST(ContactProbeCli, UsageErrorsExitTwo) {
  EXPECT_EQ(runArgs("").status, 2);
  EXPECT_EQ(runArgs("--no-such-option x.json").status, 2);
  EXPECT_EQ(runArgs("a.json b.json").status, 2);
}

// ---------------------------------------------------------------------------------------
// The shipped case files

TEST(ContactProbeCases, ExamplesRunCleanly) {
  const fs::path examples = fs::path(PROBE_CASES_DIR) / "examples.json";
  ASSERT_TRUE(fs::exists(examples)) << examples;
  const ProbeRun r = runArgs(quoted(examples.string()));
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_GE(r.lines.size(), 5u);
  std::set<std::string> ids;
  int planar = 0, separated = 0, active = 0;
  for (const json& line : r.lines) {
    SCOPED_TRACE(line.dump());
    EXPECT_FALSE(line.contains("error"));
    ids.insert(line["id"].dump());
    const bool is2D = line.contains("area");
    planar += is2D ? 1 : 0;
    const double measure = num(line[is2D ? "area" : "volume"]);
    if (measure == 0.0) ++separated;
    if (!line["normal"].is_null()) ++active;
  }
  EXPECT_EQ(ids.size(), r.lines.size()) << "ids are unique";
  EXPECT_GE(planar, 1);
  EXPECT_GE(separated, 1);
  EXPECT_GE(active, 3);
  // The input order is kept: the output ids follow the file.
  const json doc = json::parse(readFile(examples));
  ASSERT_EQ(doc["cases"].size(), r.lines.size());
  for (std::size_t i = 0; i < r.lines.size(); ++i)
    EXPECT_EQ(r.lines[i]["id"], doc["cases"][i]["id"]);
}

TEST(ContactProbeCases, EveryShippedFileParses) {
  // Every case file is valid JSON with a cases array; those named *errors* show failures.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(PROBE_CASES_DIR)) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    SCOPED_TRACE(entry.path().string());
    const ProbeRun r = runArgs(quoted(entry.path().string()));
    const bool errorsFile = entry.path().filename().string().find("errors") != std::string::npos;
    EXPECT_EQ(r.status, errorsFile ? 1 : 0) << r.err;
    EXPECT_FALSE(r.lines.empty());
    for (const json& line : r.lines) {
      EXPECT_TRUE(line.contains("id"));
      if (errorsFile) {
        EXPECT_TRUE(line.contains("error")) << line.dump();
      }
    }
  }
  EXPECT_GE(files, 1);
}

}  // namespace
