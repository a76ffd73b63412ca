// Building and validating convex polygons (allocates; runs once per shape).
#include <bullet_ext/polygon.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace bullet_ext {

ConvexPolygon makePolygon(const std::vector<Vec2>& input, const std::string& what) {
  for (size_t i = 0; i < input.size(); ++i) {
    if (!input[i].allFinite()) {
      std::ostringstream s;
      s << what << ": vertex " << i << " is not finite: [" << input[i].x() << ", " << input[i].y() << "]";
      throw InvalidInput(s.str());
    }
  }
  for (size_t i = 0; i < input.size(); ++i) {
    if (input[i].cwiseAbs().maxCoeff() > kMaxLength) {
      std::ostringstream s;
      s.precision(17);
      s << what << ": vertex " << i << " lies outside the supported range (|x| <= 1e50): ["
        << input[i].x() << ", " << input[i].y() << "]";
      throw InvalidInput(s.str());
    }
  }
  if (input.size() < 3) {
    throw InvalidInput(what + ": a polygon needs at least 3 vertices, got " + std::to_string(input.size()));
  }
  double extent = 0;
  for (const Vec2& v : input) extent = std::max(extent, (v - input[0]).norm());
  if (extent > 0 && extent < kMinLength) {
    std::ostringstream s;
    s << what << ": the shape's extent " << extent << " is below the supported range (1e-50)";
    throw InvalidInput(s.str());
  }
  const double tol = 1e-12 * extent;

  // Drop coincident and collinear vertices; reject reflex ones and clockwise order.
  std::vector<Vec2> v = input;
  bool changed = true;
  while (changed && v.size() >= 3) {
    changed = false;
    for (size_t i = 0; i < v.size() && v.size() >= 3; ++i) {
      const Vec2& prev = v[(i + v.size() - 1) % v.size()];
      const Vec2& next = v[(i + 1) % v.size()];
      const Vec2 e1 = v[i] - prev, e2 = next - v[i];
      const double turn = cross2(e1, e2);
      if (e1.norm() <= tol || (std::abs(turn) <= tol * (e1.norm() + e2.norm()) && e1.dot(e2) >= 0)) {
        v.erase(v.begin() + static_cast<long>(i));
        changed = true;
        break;
      }
    }
  }
  if (v.size() < 3) throw InvalidInput(what + ": the vertices span no area");
  double twiceArea = 0;
  for (size_t i = 0; i < v.size(); ++i) twiceArea += cross2(v[i], v[(i + 1) % v.size()]);
  if (!(twiceArea > 0)) {
    throw InvalidInput(what + ": vertices are clockwise (or span no area); give them counter-clockwise");
  }
  for (size_t i = 0; i < v.size(); ++i) {
    const Vec2& prev = v[(i + v.size() - 1) % v.size()];
    const Vec2& next = v[(i + 1) % v.size()];
    if (cross2(v[i] - prev, next - v[i]) <= 0) {
      throw InvalidInput(what + ": not convex at vertex " + std::to_string(i) +
                         " (vertices must be counter-clockwise and convex)");
    }
  }
  // A convex polygon turns once: the edge directions' winding is 2π.
  double winding = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const Vec2 e1 = v[i] - v[(i + v.size() - 1) % v.size()];
    const Vec2 e2 = v[(i + 1) % v.size()] - v[i];
    winding += std::atan2(cross2(e1, e2), e1.dot(e2));
  }
  if (std::abs(winding - 2 * M_PI) > 1e-6) {
    throw InvalidInput(what + ": the outline winds more than once: it is not a simple convex polygon");
  }
  if (static_cast<int>(v.size()) > kMaxPolygonVertices) {
    throw InvalidInput(what + ": " + std::to_string(v.size()) + " vertices, more than " +
                       std::to_string(kMaxPolygonVertices) + " supported");
  }

  ConvexPolygon P;
  P.vertices = v;
  const size_t n = v.size();
  Vec2 c = Vec2::Zero();
  double A = 0;
  for (size_t i = 0; i < n; ++i) {
    const Vec2& a = v[i];
    const Vec2& b = v[(i + 1) % n];
    const Vec2 e = b - a;
    const Vec2 nrm = Vec2(e.y(), -e.x()).normalized();
    P.normals.push_back(nrm);
    P.offsets.push_back(nrm.dot(a));
    const double cr = cross2(a - v[0], b - v[0]);
    A += 0.5 * cr;
    c += cr * ((a - v[0]) + (b - v[0])) / 6.0;
  }
  P.area = A;
  P.centroid = v[0] + c / A;
  Vec2 lo = v[0], hi = v[0];
  for (const Vec2& p : v) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  P.boundingCenter = 0.5 * (lo + hi);
  for (const Vec2& p : v) {
    P.boundingRadius = std::max(P.boundingRadius, (p - P.boundingCenter).norm());
    P.size = std::max(P.size, (p - P.centroid).norm());
  }
  return P;
}

ConvexPolygon makeRectangle(const Vec2& h, const std::string& what) {
  if (!h.allFinite() || !(h.minCoeff() > 0)) {
    throw InvalidInput(what + ": half extents must be positive and finite");
  }
  return makePolygon({{-h.x(), -h.y()}, {h.x(), -h.y()}, {h.x(), h.y()}, {-h.x(), h.y()}}, what);
}

}  // namespace bullet_ext
