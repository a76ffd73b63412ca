// A scene file, parsed and validated: the bodies, the contact model and the stepping.
//
// parseScene checks everything a run needs before any Bullet object exists, so that a bad
// file fails with the path of the offending field (bodies[2].half_extents: ...), never
// mid-run. Warnings (unknown keys, ignored values) are collected, not thrown.
#pragma once

#include <bullet_ext/math.h>
#include <bullet_ext/mesh_solid.h>
#include <bullet_ext/polygon.h>
#include <bullet_ext/polyhedron.h>
#include <bullet_ext/potential.h>
#include <bullet_ext/tessellation.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace run_scene {

using bullet_ext::Mat3;
using bullet_ext::Pose3;
using bullet_ext::Vec2;
using bullet_ext::Vec3;

enum class Method {
  Volume,          // the overlap-volume model
  Bullet,          // Bullet's own contacts and impulse solver
  Penetration,     // penalty on depth at Bullet's contact points (GJK/EPA, box-box clipping)
  PenetrationMpr,  // penalty on depth at libccd MPR's one point per pair
};
const char* methodName(Method m);
// "volume" | "bullet" | "penetration" | "penetration_mpr"; throws InvalidInput naming `path`
// otherwise.
Method parseMethod(const std::string& name, const std::string& path);

// One convex piece: a body's shape, or a compound's child.
struct Piece {
  enum class Kind { Box, Hull, Polygon, Sphere, Smooth } kind = Kind::Box;
  double radius = 0.0;                // sphere
  bullet_ext::SmoothShape smooth;     // cylinder, capsule, cone, ellipsoid (axis along local z)
  Vec3 halfExtents = Vec3::Zero();    // box
  bullet_ext::ConvexPolyhedron hull;  // hull: validated, its vertices are the hull's
  bullet_ext::ConvexPolygon polygon;  // polygon (2D)
  double margin = -1.0;               // Bullet's collision margin; < 0: the default rule
  Pose3 X_UP;                         // the piece in its body's frame (children only)
};

struct BodySpec {
  nlohmann::ordered_json id;  // as given (string or number), or the index
  std::string path;           // "bodies[i]"
  enum class Shape {
    Box,
    Hull,
    Compound,
    Plane,
    Polygon,
    Sphere,
    Smooth,
    Mesh,
    HeightField
  } shape = Shape::Box;
  bullet_ext::TriangleMesh mesh;  // mesh: the OBJ file's triangles, body frame (static only)
  std::vector<double> heights;    // height field: row-major, rows along y, columns along x
  int columns = 0, rows = 0;
  Vec2 spacing = Vec2::Ones();  // grid spacing along x and y; the grid is centred on the origin
  std::vector<Piece> pieces;    // one for box, hull, polygon; the children for compound
  Vec3 planeNormal = Vec3::UnitZ();  // plane: unit normal, solid n·x ≤ planeConstant
  double planeConstant = 0.0;
  double mass = 0.0;       // 0: static
  Pose3 X_WU;              // the body frame U (the one the user gave) in the world
  Vec3 v = Vec3::Zero();   // velocity of U's origin, world frame
  Vec3 w = Vec3::Zero();   // angular velocity, world frame
  double friction = -1.0;  // material; < 0: the contact's
  double restitution = -1.0;
  bool isStatic() const { return mass == 0.0; }
};

struct ContactSpec {
  Method method = Method::Volume;
  bullet_ext::Potential potential = bullet_ext::powerPotential(1e9, 2.0);
  double restitution = 1.0;
  double friction = 0.0;
  bool patchDamping = true;
  double tangentialStiffnessRatio = 2.0 / 7.0;
  double penetrationKn = 1e7;
  double penetrationExponent = 1.0;
  double safeTimeStepFraction = 0.3;
  // Smooth shapes' tessellation (WorldContactDef::tessellationTolerance): the largest
  // surface-to-polyhedron distance relative to the shape's size, in [0, 0.5); 0: automatic.
  double tessellationTolerance = 0.0;
  // Adaptive patches (WorldContactDef::refinePatches), on when "patches" is given.
  bool refinePatches = false;
  double patchDepth = 0.01;
  double patchHalfAngle = 0.0;
  double refinementGap = 0.0;
};

struct Scene {
  int dimension = 3;
  double dt = 1e-4;
  long long steps = 10000;
  long long substeps = 1;
  long long outputEvery = 10;
  Vec3 gravity = Vec3(0, 0, -9.81);
  bool sleeping = true;
  ContactSpec contact;
  std::vector<BodySpec> bodies;
  std::vector<std::string> warnings;
};

// Throws bullet_ext::InvalidInput whose message starts with the field's path.
// Mesh files are read relative to baseDir (the scene file's directory).
Scene parseScene(const nlohmann::json& doc, const std::string& baseDir = ".");

// A short, readable rendering of a JSON value for messages: [0.1, -1, 0.2], "text", ...
std::string show(const nlohmann::json& j);

}  // namespace run_scene
