// Case file in, JSON Lines out: parsing and validating bodies, running the contact model,
// and writing each case's answer.
#include "probe.h"

#include <bullet_ext/contact.h>
#include <bullet_ext/polygon.h>
#include <bullet_ext/polyhedron.h>
#include <bullet_ext/potential.h>
#include <bullet_ext/sphere.h>
#include <bullet_ext/tessellation.h>

#include <cmath>
#include <cstdint>
#include <exception>
#include <initializer_list>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "json_text.h"

namespace contact_probe {
namespace {

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;
using bullet_ext::InvalidInput;
using bullet_ext::Vec2;
using bullet_ext::Vec3;

constexpr double kQuaternionNormTolerance = 1e-6;
constexpr const char* kShapes =
    "\"hull\", \"box\", \"sphere\", \"cylinder\", \"capsule\", \"cone\", \"ellipsoid\" (3D), "
    "\"polygon\" or \"disk\" (2D)";

// A short description of a JSON value for messages: its type and, when short, its text.
std::string describe(const json& j) {
  if (j.is_null()) return "null";
  std::string text = j.dump(-1, ' ', false, json::error_handler_t::replace);
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return std::string(j.type_name()) + " " + text;
}

double number(const json& j, const std::string& path) {
  if (!j.is_number()) fail(path, "expected a number, got " + describe(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "not a finite number");
  return v;
}

template <int N>
Eigen::Matrix<double, N, 1> vec(const json& j, const std::string& path, const char* layout) {
  if (!j.is_array()) {
    fail(path, "expected an array of " + std::to_string(N) + " numbers " + layout + ", got " +
                   describe(j));
  }
  if (j.size() != static_cast<std::size_t>(N)) {
    fail(path, "expected " + std::to_string(N) + " numbers " + layout + ", got " +
                   std::to_string(j.size()));
  }
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) {
    v[i] = number(j[static_cast<std::size_t>(i)], path + "[" + std::to_string(i) + "]");
  }
  return v;
}

template <int N>
std::vector<Eigen::Matrix<double, N, 1>> points(const json& j, const std::string& path,
                                                const char* layout) {
  if (!j.is_array())
    fail(path, std::string("expected an array of points ") + layout + ", got " + describe(j));
  std::vector<Eigen::Matrix<double, N, 1>> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    out.push_back(vec<N>(j[i], path + "[" + std::to_string(i) + "]", layout));
  }
  return out;
}

// Bullet's order (x, y, z, w); Eigen's constructor takes w first.
Eigen::Quaterniond quaternion(const json& j, const std::string& path) {
  const Eigen::Vector4d c = vec<4>(j, path, "[qx, qy, qz, qw]");
  const double n = c.norm();
  if (!(std::abs(n - 1.0) <= kQuaternionNormTolerance)) {
    fail(path,
         "a rotation quaternion [qx, qy, qz, qw] (w last) must have norm 1 within 1e-6, got norm " +
             fmt(n));
  }
  return Eigen::Quaterniond(c[3] / n, c[0] / n, c[1] / n, c[2] / n);
}

struct Body {
  bool planar = false;
  bool round = false;  // a sphere (3D) or a disk (2D): `radius`, no polyhedron or polygon
  std::string shape;
  double radius = 0.0;
  bullet_ext::ConvexPolyhedron polyhedron;
  bullet_ext::Pose3 X_WB;
  bullet_ext::ConvexPolygon polygon;
  bullet_ext::Pose2 X_WB2;
  bool tessellated = false;
  bullet_ext::Tessellation tessellation;  // polyhedron moved out; the resolution fields remain
};

double positive(const json& j, const std::string& path) {
  const double v = number(j, path);
  if (!(v > 0)) fail(path, "must be positive, got " + fmt(v));
  return v;
}

// A size: positive, and within the range the kernels support (bullet_ext::validateLength).
double length(const json& j, const std::string& path) {
  const double v = positive(j, path);
  if (!(v >= bullet_ext::kMinLength && v <= bullet_ext::kMaxLength))
    fail(path, "must lie within the supported range [1e-50, 1e50], got " + fmt(v));
  return v;
}

Body parseBody(const json& j, const std::string& path, std::vector<std::string>& warnings) {
  if (!j.is_object()) fail(path, "expected a body object with a \"shape\", got " + describe(j));
  const json& shape = requireKey(j, "shape", path, std::string("one of ") + kShapes);
  if (!shape.is_string()) {
    fail(path + ".shape",
         std::string("expected a string, one of ") + kShapes + ", got " + describe(shape));
  }
  Body b;
  b.shape = shape.get<std::string>();
  const std::string context = "a \"" + b.shape + "\" body";
  const bool smooth = b.shape == "cylinder" || b.shape == "capsule" || b.shape == "cone" || b.shape == "ellipsoid";
  if (b.shape == "hull" || b.shape == "box" || b.shape == "sphere" || smooth) {
    if (b.shape == "sphere") {
      b.round = true;
      b.radius = length(requireKey(j, "radius", path, "a sphere's radius"), path + ".radius");
      warnUnknownKeys(j, {"shape", "radius", "position", "orientation"}, path, context, warnings);
    } else if (smooth) {
      // Tessellated once, to the body's "tolerance" (relative to its size; 0 or absent: automatic).
      bullet_ext::SmoothShape shapeDef;
      if (b.shape == "ellipsoid") {
        const Vec3 r = vec<3>(requireKey(j, "radii", path, "an ellipsoid's radii [a, b, c]"), path + ".radii",
                              "[a, b, c]");
        for (int i = 0; i < 3; ++i) {
          const std::string ri = path + ".radii[" + std::to_string(i) + "]";
          if (!(r[i] > 0)) fail(ri, "must be positive, got " + fmt(r[i]));
          if (!(r[i] >= bullet_ext::kMinLength && r[i] <= bullet_ext::kMaxLength))
            fail(ri, "must lie within the supported range [1e-50, 1e50], got " + fmt(r[i]));
        }
        shapeDef = bullet_ext::ellipsoidShape(r);
        warnUnknownKeys(j, {"shape", "radii", "tolerance", "position", "orientation"}, path, context, warnings);
      } else {
        const double r = length(requireKey(j, "radius", path, "the radius"), path + ".radius");
        const json& hj = requireKey(j, "half_height", path, "the half height along the local z");
        const double h = number(hj, path + ".half_height");
        if (!(h > 0) && !(b.shape == "capsule" && h == 0)) fail(path + ".half_height", "must be positive, got " + fmt(h));
        if (h > bullet_ext::kMaxLength || (h > 0 && h < bullet_ext::kMinLength))
          fail(path + ".half_height",
               "must lie within the supported range [1e-50, 1e50], got " + fmt(h));
        shapeDef = b.shape == "cylinder" ? bullet_ext::cylinderShape(r, h)
                   : b.shape == "capsule" ? bullet_ext::capsuleShape(r, h)
                                          : bullet_ext::coneShape(r, h);
        warnUnknownKeys(j, {"shape", "radius", "half_height", "tolerance", "position", "orientation"}, path, context,
                        warnings);
      }
      bullet_ext::TessellationDef tdef = bullet_ext::defaultTessellationDef();
      if (const json* tj = findKey(j, "tolerance")) tdef.tolerance = number(*tj, path + ".tolerance");
      bullet_ext::validateTessellationDef(tdef, path);
      // What the tessellation refuses (a tolerance that needs too many faces, a shape too thin
      // to span a volume) is reported against this body.
      try {
        b.tessellation = bullet_ext::tessellate(shapeDef, tdef);
      } catch (const InvalidInput& e) {
        fail(path, std::string("cannot tessellate this body: ") + e.what());
      }
      b.polyhedron = std::move(b.tessellation.polyhedron);
      b.tessellated = true;
    } else if (b.shape == "hull") {
      const std::string vpath = path + ".vertices";
      const auto pts =
          points<3>(requireKey(j, "vertices", path, "a hull's points [x, y, z] in the body frame"),
                    vpath, "[x, y, z]");
      b.polyhedron = bullet_ext::makeConvexHull(pts, vpath);
      const std::size_t used = b.polyhedron.vertices.size();
      if (used < pts.size()) {
        warnings.push_back(
            vpath + ": " + std::to_string(pts.size() - used) + " of the " +
            std::to_string(pts.size()) +
            " points are not vertices of the hull (interior, repeated, or on a face or "
            "an edge) and were ignored");
      }
      warnUnknownKeys(j, {"shape", "vertices", "position", "orientation"}, path, context, warnings);
    } else {
      const std::string hpath = path + ".half_extents";
      const Vec3 h = vec<3>(requireKey(j, "half_extents", path, "a box's half extents [hx, hy, hz]"),
                            hpath, "[hx, hy, hz]");
      b.polyhedron = bullet_ext::makeBox(h, hpath);
      warnUnknownKeys(j, {"shape", "half_extents", "position", "orientation"}, path, context,
                      warnings);
    }
    Vec3 p = Vec3::Zero();
    if (const json* pj = findKey(j, "position")) p = vec<3>(*pj, path + ".position", "[x, y, z]");
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (const json* oj = findKey(j, "orientation")) q = quaternion(*oj, path + ".orientation");
    b.X_WB = bullet_ext::Pose3(q, p);
    return b;
  }
  if (b.shape == "polygon" || b.shape == "disk") {
    b.planar = true;
    if (b.shape == "disk") {
      b.round = true;
      b.radius = length(requireKey(j, "radius", path, "a disk's radius"), path + ".radius");
    } else {
      const std::string vpath = path + ".vertices";
      const auto pts =
          points<2>(requireKey(j, "vertices", path,
                            "a polygon's corners [x, y], counter-clockwise, in the body frame"),
                    vpath, "[x, y]");
      b.polygon = bullet_ext::makePolygon(pts, vpath);
    }
    Vec2 p = Vec2::Zero();
    if (const json* pj = findKey(j, "position")) p = vec<2>(*pj, path + ".position", "[x, y]");
    double angle = 0.0;
    if (const json* aj = findKey(j, "angle")) angle = number(*aj, path + ".angle");
    b.X_WB2 = bullet_ext::Pose2(angle, p);
    warnUnknownKeys(j, {"shape", b.round ? "radius" : "vertices", "position", "angle"}, path, context, warnings);
    return b;
  }
  fail(path + ".shape", "unknown shape \"" + b.shape + "\" (expected " + kShapes + ")");
}

double clean(double x) {
  return x == 0.0 ? 0.0 : x;
}  // no "-0.0" in the output

template <typename V>
ojson array(const V& v) {
  ojson a = ojson::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(clean(v[i]));
  return a;
}

ojson zeros(int n) {
  ojson a = ojson::array();
  for (int i = 0; i < n; ++i) a.push_back(0.0);
  return a;
}

const char* kContainedWarning =
    "one body lies wholly inside the other: the model gives no restoring force";
const char* kNoLineWarning =
    "the net force is zero (does one body pass right through the other?): there is no line of "
    "action, hence no contact point or normal";

// Appends the 3D answer fields to `r`.
// The measure and, for the penetration measure, its law (paper §3: F = kn d^exponent).
struct Model {
  bullet_ext::ContactDef def;
  bool penetration = false;
  bullet_ext::PenetrationLaw law;
};

bullet_ext::Contact3 contact3(const Body& a, const Body& b, const Model& m) {
  using namespace bullet_ext;
  if (m.penetration) return computePenetrationContactSphereSphere(a.radius, a.X_WB.p, b.radius, b.X_WB.p, m.law);
  if (a.round && b.round) return computeContactSphereSphere(a.radius, a.X_WB.p, b.radius, b.X_WB.p, m.def);
  if (a.round) return computeContactSpherePolyhedron(a.radius, a.X_WB, b.polyhedron, b.X_WB, m.def);
  if (b.round) return computeContactPolyhedronSphere(a.polyhedron, a.X_WB, b.radius, b.X_WB, m.def);
  return computeContact3(a.polyhedron, a.X_WB, b.polyhedron, b.X_WB, m.def);
}

bullet_ext::Contact2 contact2(const Body& a, const Body& b, const Model& m) {
  using namespace bullet_ext;
  if (m.penetration) return computePenetrationContactDiskDisk(a.radius, a.X_WB2.p, b.radius, b.X_WB2.p, m.law);
  const Pose2 X_AB = relativePose(a.X_WB2, b.X_WB2);
  Overlap2 o;
  if (a.round && b.round) {
    o = computeOverlapDiskDisk(a.radius, b.radius, X_AB.p);
  } else if (a.round) {
    o = computeOverlapDiskPolygon(a.radius, b.polygon, X_AB);
  } else if (b.round) {
    o = computeOverlapPolygonDisk(a.polygon, b.radius, X_AB.p);
  } else {
    return computeContact2(a.polygon, a.X_WB2, b.polygon, b.X_WB2, m.def);
  }
  return contactFromOverlap(o, a.X_WB2, b.X_WB2.p, m.def);
}

ojson resolution(const Body& b) {
  ojson r;
  r["segments"] = b.tessellation.segments;
  r["rings"] = b.tessellation.rings;
  r["faces"] = b.polyhedron.numFaces();
  r["vertices"] = b.polyhedron.numVertices();
  r["tolerance"] = b.tessellation.tolerance;
  return r;
}

void answer3(const Body& a, const Body& b, const Model& m, ojson& r, std::vector<std::string>& warnings) {
  const bullet_ext::Contact3 c = contact3(a, b, m);
  const bool pushes = c.active && !c.contained;
  const bool line = pushes && c.hasPoint;
  if (m.penetration) {
    // The measure is the depth; the volume and centroid are still the lens's. Regression: the
    // centroid was the penetration model's contact point.
    const bullet_ext::Overlap3 lens =
        bullet_ext::computeOverlapSphereSphere(a.radius, b.radius, b.X_WB.p - a.X_WB.p);
    r["volume"] = clean(lens.volume);
    r["depth"] = c.active ? clean(c.volume) : 0.0;
    r["centroid"] = lens.overlapping ? array(Vec3(a.X_WB.p + lens.p_AC_A)) : ojson(nullptr);
  } else {
    r["volume"] = c.active ? clean(c.volume) : 0.0;
    r["centroid"] = c.active ? array(c.centroid) : ojson(nullptr);
  }
  r["force_on_a"] = pushes ? array(c.force_on_A) : zeros(3);
  r["torque_on_a"] = pushes ? array(c.torque_on_A) : zeros(3);
  r["contact_point"] = line ? array(c.point) : ojson(nullptr);
  r["normal"] = line ? array(c.normal) : ojson(nullptr);
  r["potential_energy"] = c.active ? clean(c.energy) : 0.0;
  if (c.contained) {
    r["contained"] = true;
    warnings.emplace_back(kContainedWarning);
  } else if (c.active && !line) {
    warnings.emplace_back(kNoLineWarning);
  }
}

void answer2(const Body& a, const Body& b, const Model& m, ojson& r, std::vector<std::string>& warnings) {
  const bullet_ext::Contact2 c = contact2(a, b, m);
  const bool pushes = c.active && !c.contained;
  const bool line = pushes && c.hasPoint;
  if (m.penetration) {
    const bullet_ext::Overlap2 lens =
        bullet_ext::computeOverlapDiskDisk(a.radius, b.radius, b.X_WB2.p - a.X_WB2.p);
    r["area"] = clean(lens.area);
    r["depth"] = c.active ? clean(c.area) : 0.0;
    r["centroid"] = lens.overlapping ? array(Vec2(a.X_WB2.p + lens.p_AC_A)) : ojson(nullptr);
  } else {
    r["area"] = c.active ? clean(c.area) : 0.0;
    r["centroid"] = c.active ? array(c.centroid) : ojson(nullptr);
  }
  r["force_on_a"] = pushes ? array(c.force_on_A) : zeros(2);
  r["torque_on_a"] = pushes ? clean(c.torque_on_A) : 0.0;
  r["contact_point"] = line ? array(c.point) : ojson(nullptr);
  r["normal"] = line ? array(c.normal) : ojson(nullptr);
  r["potential_energy"] = c.active ? clean(c.energy) : 0.0;
  if (c.contained) {
    r["contained"] = true;
    warnings.emplace_back(kContainedWarning);
  } else if (c.active && !line) {
    warnings.emplace_back(kNoLineWarning);
  }
}

bool allFinite(const ojson& j) {
  if (j.is_number_float()) return std::isfinite(j.get<double>());
  if (j.is_array() || j.is_object()) {
    for (const auto& v : j) {
      if (!allFinite(v)) return false;
    }
  }
  return true;
}

// The first field of an answer with a non-finite number, or "" when all are finite.
std::string nonFiniteField(const ojson& answer) {
  for (auto it = answer.begin(); it != answer.end(); ++it) {
    if (!allFinite(it.value())) return it.key();
  }
  return "";
}

// A case's id as given (a string or a number), for the output document type.
ojson idValue(const json& id) {
  if (id.is_string()) return id.get<std::string>();
  if (id.is_number_unsigned()) return id.get<std::uint64_t>();
  if (id.is_number_integer()) return id.get<std::int64_t>();
  return id.get<double>();
}

struct CaseAnswer {
  ojson line;
  bool ok = false;
};

CaseAnswer runCase(const json& c, std::size_t index, const Model& model) {
  const std::string path = "cases[" + std::to_string(index) + "]";
  ojson id = index;
  try {
    if (!c.is_object())
      fail(path, "expected a case object {\"id\", \"a\", \"b\"}, got " + describe(c));
    if (const json* idj = findKey(c, "id")) {
      if (!idj->is_string() && !idj->is_number()) {
        fail(path + ".id", "expected a string or a number, got " + describe(*idj));
      }
      id = idValue(*idj);
    }
    std::vector<std::string> warnings;
    warnUnknownKeys(c, {"id", "a", "b"}, path, "a case", warnings);
    const Body a = parseBody(requireKey(c, "a", path, "body A"), path + ".a", warnings);
    const Body b = parseBody(requireKey(c, "b", path, "body B"), path + ".b", warnings);
    if (a.planar != b.planar) {
      auto kind = [](const Body& x) {
        return "a \"" + x.shape + "\" (" + (x.planar ? "2D" : "3D") + ")";
      };
      fail(path, "a is " + kind(a) + " but b is " + kind(b) +
                     ": both bodies must be polygons (2D) or neither (3D)");
    }
    if (model.penetration && !(a.round && b.round)) {
      fail(path, std::string("the \"penetration\" measure (paper §3) is defined for sphere and disk pairs only; ") +
                     "this case pairs a \"" + a.shape + "\" with a \"" + b.shape + "\" (use \"measure\": \"volume\")");
    }
    ojson line;
    line["id"] = id;
    if (a.planar) {
      answer2(a, b, model, line, warnings);
    } else {
      answer3(a, b, model, line, warnings);
    }
    if (a.tessellated || b.tessellated) {
      ojson res;
      if (a.tessellated) res["a"] = resolution(a);
      if (b.tessellated) res["b"] = resolution(b);
      line["resolution"] = res;
    }
    const std::string bad = nonFiniteField(line);
    if (!bad.empty()) {
      fail(path, "the result's " + bad +
                     " is not finite (overflow: are the coordinates, sizes or kn too large?)");
    }
    if (!warnings.empty()) line["warnings"] = warnings;
    return {line, true};
  } catch (const std::exception& e) {
    ojson line;
    line["id"] = id;
    line["error"] = e.what();
    return {line, false};
  } catch (...) {
    ojson line;
    line["id"] = id;
    line["error"] = path + ": internal error";
    return {line, false};
  }
}

bullet_ext::Potential parsePotential(const json& doc, std::vector<std::string>& warnings) {
  bullet_ext::Potential p = bullet_ext::defaultPotential();
  const json* pj = findKey(doc, "potential");
  if (pj == nullptr) return p;
  if (!pj->is_object()) {
    fail("potential", "expected an object {\"model\", \"kn\", \"m\"}, got " + describe(*pj));
  }
  if (const json* mj = findKey(*pj, "model")) {
    if (!mj->is_string()) {
      fail("potential.model",
           "expected a string (\"linear\", \"hertz\" or \"power\"), got " + describe(*mj));
    }
    p.model = bullet_ext::parsePotentialModel(mj->get<std::string>(), "potential.model");
  }
  if (const json* kj = findKey(*pj, "kn")) p.kn = number(*kj, "potential.kn");
  if (const json* ej = findKey(*pj, "m")) {
    p.m = number(*ej, "potential.m");
    if (p.model != bullet_ext::PotentialModel::Power) {
      warnings.push_back(std::string("potential.m: ignored by the ") +
                         bullet_ext::potentialModelName(p.model) + " model");
    }
  }
  warnUnknownKeys(*pj, {"model", "kn", "m", "measure"}, "potential", "the potential", warnings);
  bullet_ext::validatePotential(p, "potential");
  return p;
}

}  // namespace

int runDocument(const json& doc, const std::string& source, std::ostream& out, std::ostream& err) {
  const std::string prefix = "contact_probe: " + source + ": ";
  auto fileError = [&](const std::string& message) {
    err << prefix << message << '\n';
    return kExitFileError;
  };
  if (!doc.is_object()) {
    return fileError(
        "the top level must be an object {\"potential\": {...}, \"cases\": [...]}, got " +
        describe(doc));
  }
  const json* cases = findKey(doc, "cases");
  if (cases == nullptr) return fileError("cases: missing (the top level needs a \"cases\" array)");
  if (!cases->is_array())
    return fileError("cases: expected an array of cases, got " + describe(*cases));

  std::vector<std::string> warnings;
  Model model;
  model.def.computeEnergy = true;
  model.def.computeContactPoint = true;
  try {
    model.def.potential = parsePotential(doc, warnings);
    if (const json* pj = findKey(doc, "potential"); pj && pj->is_object()) {
      if (const json* mj = findKey(*pj, "measure")) {
        if (!mj->is_string() || (mj->get<std::string>() != "volume" && mj->get<std::string>() != "penetration")) {
          fail("potential.measure", "expected \"volume\" or \"penetration\", got " + describe(*mj));
        }
        model.penetration = mj->get<std::string>() == "penetration";
      }
    }
    if (model.penetration) {
      // §3 laws: linear F = kn d, hertz F = kn d^{3/2}, power F = kn d^{m-1} (φ = kn d^m / m).
      const bullet_ext::Potential& p = model.def.potential;
      model.law.kn = p.kn;
      model.law.exponent = p.model == bullet_ext::PotentialModel::Linear  ? 1.0
                           : p.model == bullet_ext::PotentialModel::Hertz ? 1.5
                                                                          : p.m - 1.0;
      if (p.model == bullet_ext::PotentialModel::Power && !(p.m >= 2.0)) {
        fail("potential.m", "the penetration measure's power law F = kn d^(m-1) needs m >= 2, got " + fmt(p.m));
      }
      bullet_ext::validatePenetrationLaw(model.law, "potential");
    }
  } catch (const std::exception& e) {
    return fileError(e.what());
  }
  warnUnknownKeys(doc, {"potential", "cases"}, "", "the top level", warnings);
  if (cases->empty()) warnings.emplace_back("cases: empty, nothing to do");
  for (const std::string& w : warnings) err << prefix << "warning: " << w << '\n';

  int status = kExitOk;
  for (std::size_t i = 0; i < cases->size(); ++i) {
    const CaseAnswer a = runCase((*cases)[i], i, model);
    out << a.line.dump(-1, ' ', false, ojson::error_handler_t::replace) << '\n';
    if (!a.ok) status = kExitCaseError;
  }
  out.flush();
  return status;
}

int runText(const std::string& text, const std::string& source, std::ostream& out,
            std::ostream& err) {
  const JsonParseResult parsed = parseJson(text);
  if (!parsed.ok) {
    err << "contact_probe: " << source << ": invalid JSON at line " << parsed.where.line
        << ", column " << parsed.where.column << ": " << parsed.message << '\n';
    return kExitFileError;
  }
  return runDocument(parsed.value, source, out, err);
}

}  // namespace contact_probe
