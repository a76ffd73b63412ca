// Parsing and validating a scene file: every message starts with the field's path.
#include "scene.h"

#include <bullet_ext/obj_file.h>
#include <bullet_ext/world.h>

#include <cmath>
#include <initializer_list>
#include <map>
#include <sstream>

#include "json_text.h"

namespace run_scene {
namespace {

using json = nlohmann::json;
using bullet_ext::InvalidInput;
using contact_probe::fail;
using contact_probe::findKey;
using contact_probe::fmt;
using contact_probe::join;
using contact_probe::requireKey;
using contact_probe::warnUnknownKeys;

constexpr double kQuaternionNormTolerance = 1e-6;

std::string index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

void requireObject(const json& j, const std::string& path, const std::string& what) {
  if (!j.is_object()) fail(path, "expected " + what + ", got " + show(j));
}

double number(const json& j, const std::string& path, const std::string& what = "a number") {
  if (!j.is_number()) fail(path, "expected " + what + ", got " + show(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "expected " + what + ", got a number that is not finite");
  return v;
}

double positive(const json& j, const std::string& path, const std::string& unit) {
  const std::string what = "a positive number" + unit;
  const double v = number(j, path, what);
  if (!(v > 0)) fail(path, "expected " + what + ", got " + show(j));
  return v;
}

// A size in metres, within the range the kernels support (bullet_ext::validateLength).
double length(const json& j, const std::string& path) {
  const double v = positive(j, path, " (metres)");
  if (!(v >= bullet_ext::kMinLength && v <= bullet_ext::kMaxLength))
    fail(path, "expected a size within the supported range [1e-50, 1e50] metres, got " + show(j));
  return v;
}

double nonNegative(const json& j, const std::string& path, const std::string& what) {
  const double v = number(j, path, what);
  if (!(v >= 0)) fail(path, "expected " + what + ", got " + show(j));
  return v;
}

double unitInterval(const json& j, const std::string& path) {
  const std::string what = "a number in [0, 1]";
  const double v = number(j, path, what);
  if (!(v >= 0 && v <= 1)) fail(path, "expected " + what + ", got " + show(j));
  return v;
}

bool boolean(const json& j, const std::string& path) {
  if (!j.is_boolean()) fail(path, "expected true or false, got " + show(j));
  return j.get<bool>();
}

// A positive integer; 2e4 (an integral float) is accepted.
long long positiveInteger(const json& j, const std::string& path, long long max = 1000000000000LL) {
  const std::string what = "a positive integer";
  if (j.is_number_unsigned() || j.is_number_integer()) {
    const long long v = j.get<long long>();
    if (v >= 1 && v <= max) return v;
  } else if (j.is_number_float()) {
    const double v = j.get<double>();
    if (std::isfinite(v) && v == std::floor(v) && v >= 1 && v <= static_cast<double>(max))
      return static_cast<long long>(v);
  }
  fail(path, "expected " + what + (max < 1000000000000LL ? " up to " + std::to_string(max) : "") +
                 ", got " + show(j));
}

// An array of N finite numbers; `positiveOnly` demands each > 0.
template <int N>
Eigen::Matrix<double, N, 1> vec(const json& j, const std::string& path, const char* layout,
                                bool positiveOnly = false) {
  const std::string what =
      "an array of " + std::to_string(N) +
      (positiveOnly ? std::string(" positive numbers") : std::string(" numbers ") + layout);
  bool ok = j.is_array() && j.size() == static_cast<std::size_t>(N);
  Eigen::Matrix<double, N, 1> v = Eigen::Matrix<double, N, 1>::Zero();
  for (int i = 0; ok && i < N; ++i) {
    const json& c = j[static_cast<std::size_t>(i)];
    ok = c.is_number() && std::isfinite(c.get<double>()) && (!positiveOnly || c.get<double>() > 0);
    if (ok) v[i] = c.get<double>();
  }
  if (!ok) fail(path, "expected " + what + ", got " + show(j));
  return v;
}

template <int N>
std::vector<Eigen::Matrix<double, N, 1>> points(const json& j, const std::string& path,
                                                const char* layout, std::size_t minimum) {
  if (!j.is_array() || j.size() < minimum) {
    fail(path, "expected an array of at least " + std::to_string(minimum) + " points " + layout +
                   ", got " + show(j));
  }
  std::vector<Eigen::Matrix<double, N, 1>> out;
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(vec<N>(j[i], index(path, i), layout));
  return out;
}

// Bullet's order (x, y, z, w).
Eigen::Quaterniond quaternion(const json& j, const std::string& path) {
  const Eigen::Vector4d c = vec<4>(j, path, "[qx, qy, qz, qw]");
  const double n = c.norm();
  if (!(std::abs(n - 1.0) <= kQuaternionNormTolerance)) {
    fail(path, "expected a unit quaternion [qx, qy, qz, qw] (w last, norm 1 within 1e-6), got " +
                   show(j) + " of norm " + fmt(n));
  }
  return Eigen::Quaterniond(c[3] / n, c[0] / n, c[1] / n, c[2] / n);
}

double margin(const json& body, const std::string& path) {
  const json* m = findKey(body, "margin");
  if (m == nullptr) return -1.0;
  return nonNegative(*m, join(path, "margin"), "a number >= 0 (metres; 0: no margin)");
}

Piece boxPiece(const json& j, const std::string& path) {
  Piece p;
  p.kind = Piece::Kind::Box;
  p.halfExtents = vec<3>(requireKey(j, "half_extents", path, "a box's half extents [hx, hy, hz]"),
                         join(path, "half_extents"), "[hx, hy, hz]", true);
  bullet_ext::makeBox(p.halfExtents, join(path, "half_extents"));  // the library's range check
  p.margin = margin(j, path);
  return p;
}

Piece hullPiece(const json& j, const std::string& path, std::vector<std::string>& warnings) {
  Piece p;
  p.kind = Piece::Kind::Hull;
  const std::string vpath = join(path, "vertices");
  const auto pts =
      points<3>(requireKey(j, "vertices", path, "a hull's points [x, y, z] in the body frame"),
                vpath, "[x, y, z]", 4);
  p.hull = bullet_ext::makeConvexHull(pts, vpath);
  const std::size_t used = p.hull.vertices.size();
  if (used < pts.size()) {
    warnings.push_back(vpath + ": " + std::to_string(pts.size() - used) + " of the " +
                       std::to_string(pts.size()) +
                       " points are not vertices of the hull (interior, repeated, or on a face "
                       "or an edge) and were ignored");
  }
  p.margin = margin(j, path);
  return p;
}

const char* kShapes3 =
    "\"box\", \"hull\", \"sphere\", \"cylinder\", \"capsule\", \"cone\", \"ellipsoid\", "
    "\"compound\", "
    "\"mesh\", \"heightfield\" or \"plane\"";

// Sphere and the tessellated smooth shapes (axis along the body's z).
bool roundShape(const std::string& shape) {
  return shape == "sphere" || shape == "cylinder" || shape == "capsule" || shape == "cone" ||
         shape == "ellipsoid";
}
Piece roundPiece(const json& j, const std::string& path, const std::string& shape) {
  Piece p;
  if (shape == "sphere") {
    p.kind = Piece::Kind::Sphere;
    p.radius = length(requireKey(j, "radius", path, "a sphere's radius"), join(path, "radius"));
    return p;
  }
  p.kind = Piece::Kind::Smooth;
  if (shape == "ellipsoid") {
    const json& rj = requireKey(j, "radii", path, "an ellipsoid's radii [a, b, c]");
    const Vec3 r = vec<3>(rj, join(path, "radii"), "[a, b, c]", true);
    for (std::size_t i = 0; i < 3; ++i) length(rj[i], index(join(path, "radii"), i));
    p.smooth = bullet_ext::ellipsoidShape(r);
  } else {
    const double r = length(requireKey(j, "radius", path, "the radius"), join(path, "radius"));
    const double h =
        length(requireKey(j, "half_height", path, "the half height along the body's z"),
               join(path, "half_height"));
    p.smooth = shape == "cylinder"  ? bullet_ext::cylinderShape(r, h)
               : shape == "capsule" ? bullet_ext::capsuleShape(r, h)
                                    : bullet_ext::coneShape(r, h);
  }
  bullet_ext::validateSmoothShape(p.smooth, path);
  p.margin = margin(j, path);
  return p;
}

const char* kShapes2 = "\"polygon\"";

void parseMaterial(const json& body, const std::string& path, BodySpec& b,
                   std::vector<std::string>& warnings) {
  const json* m = findKey(body, "material");
  if (m == nullptr) return;
  const std::string mpath = join(path, "material");
  requireObject(*m, mpath, "an object {\"friction\", \"restitution\"}");
  if (const json* f = findKey(*m, "friction"))
    b.friction = nonNegative(*f, join(mpath, "friction"), "a non-negative number");
  if (const json* r = findKey(*m, "restitution"))
    b.restitution = unitInterval(*r, join(mpath, "restitution"));
  warnUnknownKeys(*m, {"friction", "restitution"}, mpath, "a material", warnings);
}

double parseMass(const json& body, const std::string& path) {
  const json& m = requireKey(body, "mass", path, "the body's mass in kg; 0 makes it static");
  return nonNegative(m, join(path, "mass"), "a non-negative number (kg; 0 makes the body static)");
}

void staticMotionIgnored(const json& body, const BodySpec& b, std::vector<std::string>& warnings) {
  if (!b.isStatic()) return;
  for (const char* key : {"linear_velocity", "angular_velocity"}) {
    if (findKey(body, key)) {
      warnings.push_back(join(b.path, key) + ": ignored: the body is static (mass 0)");
    }
  }
}

BodySpec parseBody3(const json& j, const std::string& path, const std::string& shape,
                    std::vector<std::string>& warnings, const std::string& baseDir) {
  BodySpec b;
  b.path = path;
  const std::string context = "a \"" + shape + "\" body";
  if (shape == "mesh" || shape == "heightfield") {
    // Static environments: the solid a closed mesh bounds, or the region below a height field.
    if (const json* m = findKey(j, "mass"); m && number(*m, join(path, "mass")) != 0.0) {
      fail(join(path, "mass"),
           "a \"" + shape + "\" is a static environment: its mass must be 0 (or absent)");
    }
    if (shape == "mesh") {
      b.shape = BodySpec::Shape::Mesh;
      const json& f =
          requireKey(j, "file", path, "the OBJ file of the mesh, relative to the scene file");
      if (!f.is_string()) fail(join(path, "file"), "expected a file name, got " + show(f));
      std::string file = f.get<std::string>();
      if (!file.empty() && file[0] != '/') file = baseDir + "/" + file;
      b.mesh = bullet_ext::readObjFile(file);
      // The solid must build (closed, manifold, no zero-area triangle; or a height field).
      bullet_ext::makeMeshSolid(b.mesh, bullet_ext::defaultMeshSolidDef(),
                                join(path, "file") + " (" + file + ")");
      warnUnknownKeys(j, {"id", "shape", "file", "mass", "position", "orientation", "material"},
                      path, context, warnings);
    } else {
      b.shape = BodySpec::Shape::HeightField;
      const std::string hpath = join(path, "heights");
      const json& h =
          requireKey(j, "heights", path, "the rows of heights [[z, ...], ...], rows along y");
      if (!h.is_array() || h.size() < 2)
        fail(hpath, "expected at least 2 rows of heights, got " + show(h));
      for (std::size_t r = 0; r < h.size(); ++r) {
        const std::string rp = index(hpath, r);
        if (!h[r].is_array() || h[r].size() < 2)
          fail(rp, "expected a row of at least 2 heights, got " + show(h[r]));
        if (r > 0 && h[r].size() != h[0].size()) {
          fail(rp, "has " + std::to_string(h[r].size()) + " heights, row 0 has " +
                       std::to_string(h[0].size()));
        }
        for (std::size_t c = 0; c < h[r].size(); ++c)
          b.heights.push_back(number(h[r][c], index(rp, c)));
      }
      b.rows = static_cast<int>(h.size());
      b.columns = static_cast<int>(h[0].size());
      if (const json* sp = findKey(j, "spacing"))
        b.spacing = vec<2>(*sp, join(path, "spacing"), "[dx, dy]", true);
      warnUnknownKeys(
          j, {"id", "shape", "heights", "spacing", "mass", "position", "orientation", "material"},
          path, context, warnings);
    }
    Vec3 pos = Vec3::Zero();
    if (const json* pj = findKey(j, "position"))
      pos = vec<3>(*pj, join(path, "position"), "[x, y, z]");
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (const json* oj = findKey(j, "orientation")) q = quaternion(*oj, join(path, "orientation"));
    b.X_WU = Pose3(q, pos);
    parseMaterial(j, path, b, warnings);
    return b;
  }
  if (roundShape(shape)) {
    b.shape = shape == "sphere" ? BodySpec::Shape::Sphere : BodySpec::Shape::Smooth;
    b.pieces.push_back(roundPiece(j, path, shape));
    if (shape == "sphere") {
      warnUnknownKeys(j,
                      {"id", "shape", "radius", "mass", "position", "orientation",
                       "linear_velocity", "angular_velocity", "material"},
                      path, context, warnings);
    } else if (shape == "ellipsoid") {
      warnUnknownKeys(j,
                      {"id", "shape", "radii", "margin", "mass", "position", "orientation",
                       "linear_velocity", "angular_velocity", "material"},
                      path, context, warnings);
    } else {
      warnUnknownKeys(j,
                      {"id", "shape", "radius", "half_height", "margin", "mass", "position",
                       "orientation", "linear_velocity", "angular_velocity", "material"},
                      path, context, warnings);
    }
  }
  if (shape == "plane") {
    b.shape = BodySpec::Shape::Plane;
    const Vec3 n = vec<3>(requireKey(j, "normal", path, "the plane's normal [nx, ny, nz]"),
                          join(path, "normal"), "[nx, ny, nz]");
    if (!(n.norm() > 0))
      fail(join(path, "normal"), "expected a non-zero vector, got " + show(j["normal"]));
    const double c = number(requireKey(j, "constant", path, "the solid is normal·x <= constant"),
                            join(path, "constant"));
    b.planeNormal = n / n.norm();
    b.planeConstant = c / n.norm();
    if (const json* m = findKey(j, "mass")) {
      const double mass = number(*m, join(path, "mass"));
      if (mass != 0.0) warnings.push_back(join(path, "mass") + ": ignored: a plane is static");
    }
    parseMaterial(j, path, b, warnings);
    warnUnknownKeys(j, {"id", "shape", "normal", "constant", "mass", "material"}, path, context,
                    warnings);
    return b;
  }
  if (roundShape(shape)) {
    // Parsed above, with the pose and motion below.
  } else if (shape == "box") {
    b.shape = BodySpec::Shape::Box;
    b.pieces.push_back(boxPiece(j, path));
    warnUnknownKeys(j,
                    {"id", "shape", "half_extents", "mass", "position", "orientation",
                     "linear_velocity", "angular_velocity", "material", "margin"},
                    path, context, warnings);
  } else if (shape == "hull") {
    b.shape = BodySpec::Shape::Hull;
    b.pieces.push_back(hullPiece(j, path, warnings));
    warnUnknownKeys(j,
                    {"id", "shape", "vertices", "mass", "position", "orientation",
                     "linear_velocity", "angular_velocity", "material", "margin"},
                    path, context, warnings);
  } else if (shape == "compound") {
    b.shape = BodySpec::Shape::Compound;
    const std::string cpath = join(path, "children");
    const json& children = requireKey(
        j, "children", path, "the compound's pieces [{\"shape\": \"box\" or \"hull\", ...}]");
    if (!children.is_array() || children.empty()) {
      fail(cpath,
           "expected a non-empty array of pieces {\"shape\": \"box\" or \"hull\", ...}, got " +
               show(children));
    }
    for (std::size_t i = 0; i < children.size(); ++i) {
      const std::string p = index(cpath, i);
      const json& c = children[i];
      requireObject(c, p, "a piece {\"shape\": \"box\" or \"hull\", ...}");
      const json& s = requireKey(c, "shape", p, "\"box\" or \"hull\"");
      if (!s.is_string()) fail(join(p, "shape"), "expected \"box\" or \"hull\", got " + show(s));
      Piece piece;
      const std::string childShape = s.get<std::string>();
      if (childShape == "box") {
        piece = boxPiece(c, p);
        warnUnknownKeys(c, {"shape", "half_extents", "position", "orientation", "margin"}, p,
                        "a \"box\" piece", warnings);
      } else if (childShape == "hull") {
        piece = hullPiece(c, p, warnings);
        warnUnknownKeys(c, {"shape", "vertices", "position", "orientation", "margin"}, p,
                        "a \"hull\" piece", warnings);
      } else {
        fail(join(p, "shape"),
             "unknown piece shape " + show(s) + " (a compound's pieces are \"box\" or \"hull\")");
      }
      Vec3 pos = Vec3::Zero();
      if (const json* pj = findKey(c, "position"))
        pos = vec<3>(*pj, join(p, "position"), "[x, y, z]");
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      if (const json* oj = findKey(c, "orientation")) q = quaternion(*oj, join(p, "orientation"));
      piece.X_UP = Pose3(q, pos);
      b.pieces.push_back(std::move(piece));
    }
    warnUnknownKeys(j,
                    {"id", "shape", "children", "mass", "position", "orientation",
                     "linear_velocity", "angular_velocity", "material"},
                    path, context, warnings);
  } else {
    fail(join(path, "shape"),
         "unknown shape " + show(j["shape"]) + " (expected " + kShapes3 + " in a 3D scene)");
  }
  b.mass = parseMass(j, path);
  Vec3 pos = Vec3::Zero();
  if (const json* pj = findKey(j, "position"))
    pos = vec<3>(*pj, join(path, "position"), "[x, y, z]");
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if (const json* oj = findKey(j, "orientation")) q = quaternion(*oj, join(path, "orientation"));
  b.X_WU = Pose3(q, pos);
  if (!b.isStatic()) {
    if (const json* v = findKey(j, "linear_velocity"))
      b.v = vec<3>(*v, join(path, "linear_velocity"), "[vx, vy, vz]");
    if (const json* w = findKey(j, "angular_velocity"))
      b.w = vec<3>(*w, join(path, "angular_velocity"), "[wx, wy, wz]");
  }
  staticMotionIgnored(j, b, warnings);
  parseMaterial(j, path, b, warnings);
  return b;
}

BodySpec parseBody2(const json& j, const std::string& path, const std::string& shape,
                    std::vector<std::string>& warnings) {
  if (shape != "polygon") {
    const bool is3D = shape == "box" || shape == "hull" || shape == "compound" || shape == "plane";
    fail(join(path, "shape"),
         "unknown shape " + show(j["shape"]) + " (expected " + kShapes2 + " in a 2D scene" +
             (is3D ? "; \"" + shape + "\" is a 3D shape, and a 2D ground is a static polygon)"
                   : ")"));
  }
  BodySpec b;
  b.path = path;
  b.shape = BodySpec::Shape::Polygon;
  Piece p;
  p.kind = Piece::Kind::Polygon;
  const std::string vpath = join(path, "vertices");
  const auto pts =
      points<2>(requireKey(j, "vertices", path,
                           "a polygon's corners [x, y], counter-clockwise, in the body frame"),
                vpath, "[x, y]", 3);
  p.polygon = bullet_ext::makePolygon(pts, vpath);
  p.margin = margin(j, path);
  b.pieces.push_back(std::move(p));
  b.mass = parseMass(j, path);
  Vec2 pos = Vec2::Zero();
  if (const json* pj = findKey(j, "position")) pos = vec<2>(*pj, join(path, "position"), "[x, y]");
  double angle = 0.0;
  if (const json* aj = findKey(j, "angle"))
    angle = number(*aj, join(path, "angle"), "a number (radians)");
  b.X_WU =
      Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(angle, Vec3::UnitZ())), Vec3(pos.x(), pos.y(), 0));
  if (!b.isStatic()) {
    if (const json* v = findKey(j, "linear_velocity")) {
      const Vec2 v2 = vec<2>(*v, join(path, "linear_velocity"), "[vx, vy]");
      b.v = Vec3(v2.x(), v2.y(), 0);
    }
    if (const json* w = findKey(j, "angular_velocity")) {
      b.w = Vec3(0, 0,
                 number(*w, join(path, "angular_velocity"), "a number (rad/s, counter-clockwise)"));
    }
  }
  staticMotionIgnored(j, b, warnings);
  parseMaterial(j, path, b, warnings);
  warnUnknownKeys(j,
                  {"id", "shape", "vertices", "mass", "position", "angle", "linear_velocity",
                   "angular_velocity", "material", "margin"},
                  path, "a \"polygon\" body", warnings);
  return b;
}

BodySpec parseBody(const json& j, std::size_t i, int dimension, std::vector<std::string>& warnings,
                   const std::string& baseDir) {
  const std::string path = index("bodies", i);
  requireObject(j, path, "a body object with a \"shape\"");
  const char* shapes = dimension == 3 ? kShapes3 : kShapes2;
  const json& shape = requireKey(j, "shape", path, std::string("one of ") + shapes);
  if (!shape.is_string()) {
    fail(join(path, "shape"),
         std::string("expected a string, one of ") + shapes + ", got " + show(shape));
  }
  const std::string s = shape.get<std::string>();
  BodySpec b =
      dimension == 3 ? parseBody3(j, path, s, warnings, baseDir) : parseBody2(j, path, s, warnings);
  b.id = i;
  if (const json* id = findKey(j, "id")) {
    if (id->is_string()) {
      b.id = id->get<std::string>();
    } else if (id->is_number_integer() || id->is_number_unsigned()) {
      b.id = id->get<long long>();
    } else {
      fail(join(path, "id"), "expected a string or an integer, got " + show(*id));
    }
  }
  return b;
}

bullet_ext::Potential parsePotential(const json& pj, const std::string& path,
                                     const bullet_ext::Potential& defaults,
                                     std::vector<std::string>& warnings) {
  bullet_ext::Potential p = defaults;
  requireObject(pj, path, "an object {\"model\", \"kn\", \"m\"}");
  if (const json* mj = findKey(pj, "model")) {
    if (!mj->is_string()) {
      fail(join(path, "model"),
           "expected a string (\"linear\", \"hertz\" or \"power\"), got " + show(*mj));
    }
    p.model = bullet_ext::parsePotentialModel(mj->get<std::string>(), join(path, "model"));
  }
  if (const json* kj = findKey(pj, "kn")) p.kn = positive(*kj, join(path, "kn"), "");
  if (const json* ej = findKey(pj, "m")) {
    p.m = number(*ej, join(path, "m"), "a number >= 1");
    if (p.model != bullet_ext::PotentialModel::Power) {
      warnings.push_back(join(path, "m") + ": ignored by the " +
                         bullet_ext::potentialModelName(p.model) + " model");
    }
  }
  warnUnknownKeys(pj, {"model", "kn", "m"}, path, "the potential", warnings);
  bullet_ext::validatePotential(p, path);
  return p;
}

ContactSpec parseContact(const json* cj, long long& substeps, bool& substepsGiven,
                         std::vector<std::string>& warnings) {
  const bullet_ext::WorldContactDef d = bullet_ext::defaultWorldContactDef();
  ContactSpec c;
  c.potential = d.potential;
  c.restitution = d.restitution;
  c.friction = d.friction;
  c.patchDamping = d.patchDamping;
  c.tangentialStiffnessRatio = d.tangentialStiffnessRatio;
  c.penetrationKn = d.penetrationKn;
  c.penetrationExponent = d.penetrationExponent;
  c.safeTimeStepFraction = d.safeTimeStepFraction;
  c.tessellationTolerance = d.tessellationTolerance;
  c.patchDepth = d.patchDepth;
  c.patchHalfAngle = d.patchHalfAngle;
  c.refinementGap = d.refinementGap;
  if (cj == nullptr) return c;
  const std::string path = "contact";
  requireObject(*cj, path,
                "an object {\"method\", \"potential\", \"restitution\", \"friction\", ...}");
  if (const json* m = findKey(*cj, "method")) {
    if (!m->is_string()) {
      fail("contact.method",
           "expected a string (\"volume\", \"bullet\", \"penetration\" or \"penetration_mpr\"), "
           "got " +
               show(*m));
    }
    c.method = parseMethod(m->get<std::string>(), "contact.method");
  }
  if (const json* p = findKey(*cj, "potential"))
    c.potential = parsePotential(*p, "contact.potential", c.potential, warnings);
  if (const json* r = findKey(*cj, "restitution"))
    c.restitution = unitInterval(*r, "contact.restitution");
  if (const json* f = findKey(*cj, "friction"))
    c.friction = nonNegative(*f, "contact.friction", "a non-negative number");
  if (const json* pd = findKey(*cj, "patch_damping"))
    c.patchDamping = boolean(*pd, "contact.patch_damping");
  if (const json* t = findKey(*cj, "tangential_stiffness_ratio"))
    c.tangentialStiffnessRatio = positive(*t, "contact.tangential_stiffness_ratio", "");
  if (const json* s = findKey(*cj, "safe_time_step_fraction")) {
    c.safeTimeStepFraction = positive(*s, "contact.safe_time_step_fraction", " in (0, 1]");
    if (c.safeTimeStepFraction > 1) {
      fail("contact.safe_time_step_fraction",
           "expected a positive number in (0, 1], got " + show(*s));
    }
  }
  if (const json* t = findKey(*cj, "tessellation_tolerance")) {
    const std::string what = "a number in [0, 0.5) (relative to the shape's size; 0: automatic)";
    c.tessellationTolerance = number(*t, "contact.tessellation_tolerance", what);
    if (!(c.tessellationTolerance >= 0 && c.tessellationTolerance < 0.5))
      fail("contact.tessellation_tolerance", "expected " + what + ", got " + show(*t));
  }
  if (const json* pt = findKey(*cj, "patches")) {
    const std::string pp = "contact.patches";
    requireObject(*pt, pp, "an object {\"depth\", \"half_angle\", \"gap\"}");
    c.refinePatches = true;
    if (const json* v = findKey(*pt, "depth")) {
      c.patchDepth =
          number(*v, pp + ".depth", "a number in (0, 0.5] (relative to the shape's size)");
      if (!(c.patchDepth > 0 && c.patchDepth <= 0.5))
        fail(pp + ".depth",
             "expected a number in (0, 0.5] (relative to the shape's size), got " + show(*v));
    }
    if (const json* v = findKey(*pt, "half_angle")) {
      c.patchHalfAngle =
          number(*v, pp + ".half_angle", "a number of radians in [0, pi) (0: automatic)");
      if (!(c.patchHalfAngle >= 0 && c.patchHalfAngle < 3.14159265358979323846))
        fail(pp + ".half_angle",
             "expected a number of radians in [0, pi) (0: automatic), got " + show(*v));
    }
    if (const json* v = findKey(*pt, "gap"))
      c.refinementGap = nonNegative(
          *v, pp + ".gap", "a non-negative number (relative to the smaller size; 0: automatic)");
    warnUnknownKeys(*pt, {"depth", "half_angle", "gap"}, pp, "the patches", warnings);
  }
  if (const json* pen = findKey(*cj, "penetration")) {
    const std::string pp = "contact.penetration";
    requireObject(*pen, pp, "an object {\"kn\", \"exponent\"}");
    if (const json* k = findKey(*pen, "kn"))
      c.penetrationKn = positive(*k, pp + ".kn", " (N/m^exponent)");
    if (const json* e = findKey(*pen, "exponent")) {
      c.penetrationExponent = number(*e, pp + ".exponent", "a number >= 1");
      if (!(c.penetrationExponent >= 1))
        fail(pp + ".exponent", "expected a number >= 1, got " + show(*e));
    }
    warnUnknownKeys(*pen, {"kn", "exponent"}, pp, "the penetration model", warnings);
  }
  if (const json* s = findKey(*cj, "substeps")) {
    substeps = positiveInteger(*s, "contact.substeps", 1000000);
    substepsGiven = true;
  }
  warnUnknownKeys(*cj,
                  {"method", "potential", "restitution", "friction", "patch_damping",
                   "tangential_stiffness_ratio", "penetration", "substeps",
                   "safe_time_step_fraction", "tessellation_tolerance", "patches"},
                  path, "the contact", warnings);
  return c;
}

}  // namespace

const char* methodName(Method m) {
  switch (m) {
    case Method::Volume:
      return "volume";
    case Method::Bullet:
      return "bullet";
    case Method::Penetration:
      return "penetration";
    case Method::PenetrationMpr:
      return "penetration_mpr";
  }
  return "?";
}

Method parseMethod(const std::string& name, const std::string& path) {
  if (name == "volume") return Method::Volume;
  if (name == "bullet") return Method::Bullet;
  if (name == "penetration") return Method::Penetration;
  if (name == "penetration_mpr") return Method::PenetrationMpr;
  fail(path, "unknown method " + show(json(name)) +
                 " (expected \"volume\", \"bullet\", \"penetration\" or \"penetration_mpr\")");
}

std::string show(const json& j) {
  std::string s;
  switch (j.type()) {
    case json::value_t::array: {
      s = "[";
      for (std::size_t i = 0; i < j.size() && s.size() < 80; ++i) s += (i ? ", " : "") + show(j[i]);
      s += "]";
      break;
    }
    case json::value_t::object: {
      s = "{";
      bool first = true;
      for (auto it = j.begin(); it != j.end() && s.size() < 80; ++it) {
        s += (first ? "" : ", ") +
             json(it.key()).dump(-1, ' ', false, json::error_handler_t::replace) + ": " +
             show(it.value());
        first = false;
      }
      s += "}";
      break;
    }
    case json::value_t::null:
      s = "null";
      break;
    default:
      s = j.dump(-1, ' ', false, json::error_handler_t::replace);
  }
  if (s.size() > 100) s = s.substr(0, 97) + "...";
  return s;
}

Scene parseScene(const json& doc, const std::string& baseDir) {
  Scene scene;
  std::vector<std::string>& warnings = scene.warnings;
  if (!doc.is_object()) {
    fail("(top level)",
         "expected a scene object {\"dt\", \"steps\", \"contact\", \"bodies\", ...}, got " +
             show(doc));
  }
  if (const json* d = findKey(doc, "dimension")) {
    if (!(d->is_number_integer() || d->is_number_unsigned()) ||
        (d->get<long long>() != 2 && d->get<long long>() != 3)) {
      fail("dimension", "expected 2 or 3, got " + show(*d));
    }
    scene.dimension = static_cast<int>(d->get<long long>());
  }
  if (const json* dt = findKey(doc, "dt")) scene.dt = positive(*dt, "dt", " (seconds)");
  if (const json* s = findKey(doc, "steps")) scene.steps = positiveInteger(*s, "steps");
  bool substepsGiven = false;
  if (const json* s = findKey(doc, "substeps")) {
    scene.substeps = positiveInteger(*s, "substeps", 1000000);
    substepsGiven = true;
  }
  if (const json* o = findKey(doc, "output_every"))
    scene.outputEvery = positiveInteger(*o, "output_every");
  if (const json* sl = findKey(doc, "sleeping")) scene.sleeping = boolean(*sl, "sleeping");
  if (scene.dimension == 3) {
    if (const json* g = findKey(doc, "gravity"))
      scene.gravity = vec<3>(*g, "gravity", "[gx, gy, gz]");
  } else {
    scene.gravity = Vec3(0, -9.81, 0);
    if (const json* g = findKey(doc, "gravity")) {
      const Vec2 g2 = vec<2>(*g, "gravity", "[gx, gy] (a 2D scene)");
      scene.gravity = Vec3(g2.x(), g2.y(), 0);
    }
  }
  long long contactSubsteps = scene.substeps;
  bool contactSubstepsGiven = false;
  scene.contact =
      parseContact(findKey(doc, "contact"), contactSubsteps, contactSubstepsGiven, warnings);
  if (contactSubstepsGiven) {
    if (substepsGiven && contactSubsteps != scene.substeps) {
      fail("contact.substeps", "is " + std::to_string(contactSubsteps) + " but substeps is " +
                                   std::to_string(scene.substeps) + ": give one of them");
    }
    scene.substeps = contactSubsteps;
  }

  const json* bodies = findKey(doc, "bodies");
  if (bodies == nullptr) fail("bodies", "missing (the scene needs a \"bodies\" array)");
  if (!bodies->is_array() || bodies->empty()) {
    fail("bodies", "expected a non-empty array of bodies, got " + show(*bodies));
  }
  std::map<std::string, std::string> ids;
  for (std::size_t i = 0; i < bodies->size(); ++i) {
    BodySpec b = parseBody((*bodies)[i], i, scene.dimension, warnings, baseDir);
    const std::string key = b.id.dump();
    const auto seen = ids.find(key);
    if (seen != ids.end())
      fail(join(b.path, "id"), "duplicate id " + key + " (also " + seen->second + ".id)");
    ids[key] = b.path;
    scene.bodies.push_back(std::move(b));
  }
  bool anyDynamic = false;
  for (const BodySpec& b : scene.bodies) anyDynamic = anyDynamic || !b.isStatic();
  if (!anyDynamic) warnings.emplace_back("bodies: every body is static (mass 0): nothing moves");
  warnUnknownKeys(doc,
                  {"description", "dimension", "dt", "steps", "substeps", "gravity", "output_every",
                   "sleeping", "contact", "bodies"},
                  "", "a scene", warnings);
  return scene;
}

}  // namespace run_scene
