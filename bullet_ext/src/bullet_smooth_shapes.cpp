// The thin adapter from Bullet's smooth shapes to tessellated polyhedra.
#include <BulletCollision/BroadphaseCollision/btBroadphaseProxy.h>
#include <BulletCollision/CollisionShapes/btCapsuleShape.h>
#include <BulletCollision/CollisionShapes/btConeShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btMultiSphereShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <bullet_ext/bullet_shapes.h>
#include <bullet_ext/bullet_smooth_shapes.h>

#include <algorithm>
#include <sstream>

namespace bullet_ext {
namespace {

// The rotation taking the kernel's z axis to Bullet's up axis: a cyclic permutation of the
// axes (exact in floating point, and proper).
Mat3 upAxisRotation(int up, const char* what) {
  Mat3 R = Mat3::Zero();
  switch (up) {
    case 0:
      R.col(0) = Vec3::UnitY();
      R.col(1) = Vec3::UnitZ();
      R.col(2) = Vec3::UnitX();
      break;
    case 1:
      R.col(0) = Vec3::UnitZ();
      R.col(1) = Vec3::UnitX();
      R.col(2) = Vec3::UnitY();
      break;
    case 2:
      R = Mat3::Identity();
      break;
    default:
      throw InvalidInput(std::string(what) + ": up axis " + std::to_string(up) +
                         " is not 0, 1 or 2");
  }
  return R;
}

// A polyhedron's vertices moved rigidly, its faces kept.
ConvexPolyhedron moved(const ConvexPolyhedron& P, const Mat3& R, const Vec3& p,
                       const std::string& what) {
  std::vector<Vec3> v;
  for (const Vec3& x : P.vertices) v.push_back(R * x + p);
  std::vector<std::vector<int>> faces;
  for (int f = 0; f < P.numFaces(); ++f) faces.emplace_back(P.face(f), P.face(f) + P.faceSize(f));
  return makePolyhedronFromFaces(v, faces, what);
}

}  // namespace

bool isSmoothShape(const btCollisionShape& shape) {
  switch (shape.getShapeType()) {
    case CYLINDER_SHAPE_PROXYTYPE:
    case CAPSULE_SHAPE_PROXYTYPE:
    case CONE_SHAPE_PROXYTYPE:
    case MULTI_SPHERE_SHAPE_PROXYTYPE:
    case SPHERE_SHAPE_PROXYTYPE:
      return true;
    default:
      return false;
  }
}

SmoothShapeInFrame smoothShapeOf(const btCollisionShape& shape) {
  SmoothShapeInFrame out;
  switch (shape.getShapeType()) {
    case CYLINDER_SHAPE_PROXYTYPE: {
      const auto& c = static_cast<const btCylinderShape&>(shape);
      const int up = c.getUpAxis();
      out.shape = cylinderShape(c.getRadius(), c.getHalfExtentsWithMargin()[up]);
      out.R_SK = upAxisRotation(up, "btCylinderShape");
      break;
    }
    case CAPSULE_SHAPE_PROXYTYPE: {
      const auto& c = static_cast<const btCapsuleShape&>(shape);
      out.shape = capsuleShape(c.getRadius(), c.getHalfHeight());
      out.R_SK = upAxisRotation(c.getUpAxis(), "btCapsuleShape");
      break;
    }
    case CONE_SHAPE_PROXYTYPE: {
      const auto& c = static_cast<const btConeShape&>(shape);
      out.shape = coneShape(c.getRadius(), 0.5 * c.getHeight());
      out.R_SK = upAxisRotation(c.getConeUpIndex(), "btConeShape");
      break;
    }
    case MULTI_SPHERE_SHAPE_PROXYTYPE: {
      const auto& m = static_cast<const btMultiSphereShape&>(shape);
      std::vector<Vec3> centers;
      std::vector<double> radii;
      for (int i = 0; i < m.getSphereCount(); ++i) {
        centers.push_back(toEigen(m.getSpherePosition(i)));
        radii.push_back(m.getSphereRadius(i));
      }
      out.shape = multiSphereShape(centers, radii, toEigen(m.getLocalScaling()));
      break;
    }
    case SPHERE_SHAPE_PROXYTYPE:
      out.shape = sphereShape(static_cast<const btSphereShape&>(shape).getRadius());
      break;
    default:
      throw InvalidInput(std::string("smooth shape: Bullet shape type ") + shape.getName() +
                         " is not a cylinder, capsule, cone, multi-sphere or sphere");
  }
  validateSmoothShape(out.shape, shape.getName());
  return out;
}

namespace {

// The kernel shape of a Bullet smooth shape: one ball of a multi-sphere is the ellipsoid
// S(c + r B), tessellated on its own grid about S c (offset).
SmoothShapeInFrame kernelShape(const btCollisionShape& shape, Vec3& offset) {
  SmoothShapeInFrame s = smoothShapeOf(shape);
  offset = Vec3::Zero();
  if (s.shape.kind == SmoothShapeKind::MultiSphere && s.shape.centers.size() == 1) {
    const Vec3 S = s.shape.scaling;
    offset = S.cwiseProduct(s.shape.centers[0]);
    const Vec3 radii = s.shape.ballRadii[0] * S;
    s.shape = radii.maxCoeff() == radii.minCoeff() ? sphereShape(radii.x()) : ellipsoidShape(radii);
  }
  return s;
}

// From the kernel's z-up frame to the shape's.
Tessellation inShapeFrame(Tessellation t, const SmoothShapeInFrame& s, const Vec3& offset,
                          const btCollisionShape& shape) {
  if (s.R_SK != Mat3::Identity() || offset != Vec3::Zero()) {
    t.polyhedron = moved(t.polyhedron, s.R_SK, offset, shape.getName());
  }
  return t;
}

}  // namespace

Tessellation makeSmoothPolyhedron(const btCollisionShape& shape, const TessellationDef& def) {
  Vec3 offset;
  const SmoothShapeInFrame s = kernelShape(shape, offset);
  return inShapeFrame(tessellate(s.shape, def), s, offset, shape);
}

Tessellation makeRefinedSmoothPolyhedron(const btCollisionShape& shape,
                                         const TessellationDef& coarse,
                                         const RefinementDef& patch) {
  Vec3 offset;
  const SmoothShapeInFrame s = kernelShape(shape, offset);
  // The patch direction in the kernel's frame (R_SK is a rotation).
  RefinementDef p = patch;
  p.direction = s.R_SK.transpose() * patch.direction;
  return inShapeFrame(tessellateRefined(s.shape, coarse, p), s, offset, shape);
}

SimplifiedHull simplifiedHull(const btConvexHullShape& hull, double tolerance) {
  if (!std::isfinite(tolerance) || !(tolerance > 0) || !(tolerance < 0.5)) {
    std::ostringstream m;
    m << "btConvexHullShape simplification: tolerance must lie in (0, 0.5), got " << tolerance;
    throw InvalidInput(m.str());
  }
  std::vector<Vec3> points;
  const btVector3 scale = hull.getLocalScaling();
  for (int i = 0; i < hull.getNumPoints(); ++i)
    points.push_back(toEigen(hull.getUnscaledPoints()[i] * scale));
  SimplifiedHull out;
  try {
    out.polyhedron = makeConvexHull(points, "btConvexHullShape");
    out.pointsUsed = static_cast<int>(points.size());
    return out;
  } catch (const InvalidInput& e) {
    if (std::string(e.what()).find("supported") == std::string::npos) throw;
  }
  // Greedy: the 6 axis-extreme points and the farthest from their centre, then in rounds the
  // points farthest outside the current hull (up to 16 per round, each at least half the
  // farthest distance), until none lies farther out than the tolerance.
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : points) centre += p;
  centre /= static_cast<double>(points.size());
  double size = 0;
  for (const Vec3& p : points) size = std::max(size, (p - centre).norm());
  std::vector<char> taken(points.size(), 0);
  std::vector<Vec3> subset;
  auto take = [&](size_t i) {
    if (!taken[i]) {
      taken[i] = 1;
      subset.push_back(points[i]);
    }
  };
  for (int a = 0; a < 3; ++a) {
    size_t lo = 0, hi = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      if (points[i][a] < points[lo][a]) lo = i;
      if (points[i][a] > points[hi][a]) hi = i;
    }
    take(lo);
    take(hi);
  }
  size_t far = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    if ((points[i] - centre).norm() > (points[far] - centre).norm()) far = i;
  }
  take(far);
  for (;;) {
    try {
      out.polyhedron = makeConvexHull(subset, "btConvexHullShape (simplified)");
    } catch (const InvalidInput& e) {
      std::ostringstream m;
      m << "btConvexHullShape: " << points.size()
        << " points exceed the polyhedron capacity and tolerance " << tolerance
        << " of the simplified hull needs more than it allows (" << e.what()
        << "); use a larger tolerance";
      throw InvalidInput(m.str());
    }
    std::vector<std::pair<double, size_t>> outside;
    for (size_t i = 0; i < points.size(); ++i) {
      if (taken[i]) continue;
      double d = -1e300;
      for (const Plane3& pl : out.polyhedron.planes) d = std::max(d, pl.signedDistance(points[i]));
      if (d > 0) outside.emplace_back(d, i);
    }
    std::sort(outside.rbegin(), outside.rend());
    out.tolerance = outside.empty() ? 0.0 : outside.front().first / size;
    if (out.tolerance <= tolerance) break;
    for (size_t k = 0;
         k < outside.size() && k < 16 && outside[k].first >= 0.5 * outside.front().first; ++k) {
      take(outside[k].second);
    }
  }
  out.pointsUsed = static_cast<int>(subset.size());
  out.simplified = true;
  return out;
}

}  // namespace bullet_ext
