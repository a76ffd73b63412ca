// Building and validating convex polyhedra (allocates; runs once per shape).
#include <bullet_ext/polyhedron.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <utility>

namespace bullet_ext {
namespace {

constexpr double kCoplanarTolerance = 1e-9;  // relative to the size: volume and convexity checks
constexpr double kMergeTolerance = 1e-10;    // relative to the size: facets on one plane merge

std::string fmt(const Vec3& v) {
  std::ostringstream s;
  s.precision(17);
  s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return s.str();
}

// Coordinates beyond this range would overflow volumes (size³) and their products.
constexpr double kMaxCoordinate = kMaxLength;
constexpr double kMinExtent = kMinLength;

void requireFinite(const std::vector<Vec3>& points, const std::string& what) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw InvalidInput(what + ": vertex " + std::to_string(i) + " is not finite: " +
                         fmt(points[i]));
    }
    if (points[i].cwiseAbs().maxCoeff() > kMaxCoordinate) {
      throw InvalidInput(what + ": vertex " + std::to_string(i) + " lies outside the supported range (|x| <= 1e50): " +
                         fmt(points[i]));
    }
  }
  Vec3 lo = points.empty() ? Vec3::Zero() : points[0], hi = lo;
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = (hi - lo).norm();
  if (points.size() >= 2 && extent > 0 && extent < kMinExtent) {
    std::ostringstream s;
    s << what << ": the shape's extent " << extent << " is below the supported range (1e-50)";
    throw InvalidInput(s.str());
  }
}

// Counter-clockwise 2D hull (Andrew's monotone chain) of indexed points; collinear points
// are dropped. Returns indices into `idx`'s referents.
std::vector<int> hull2d(std::vector<std::pair<Vec2, int>> pts, double tol) {
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) {
    return a.first.x() < b.first.x() || (a.first.x() == b.first.x() && a.first.y() < b.first.y());
  });
  pts.erase(std::unique(pts.begin(), pts.end(),
                        [&](const auto& a, const auto& b) { return (a.first - b.first).norm() <= tol; }),
            pts.end());
  const int n = static_cast<int>(pts.size());
  if (n < 3) return {};
  std::vector<int> h(2 * static_cast<size_t>(n));
  int k = 0;
  auto turn = [&](int o, int a, int b) {
    return cross2(pts[a].first - pts[o].first, pts[b].first - pts[o].first);
  };
  std::vector<int> chain(2 * static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    while (k >= 2 && turn(chain[k - 2], chain[k - 1], i) <= tol * tol) --k;
    chain[k++] = i;
  }
  for (int i = n - 2, t = k + 1; i >= 0; --i) {
    while (k >= t && turn(chain[k - 2], chain[k - 1], i) <= tol * tol) --k;
    chain[k++] = i;
  }
  std::vector<int> out;
  for (int i = 0; i < k - 1; ++i) out.push_back(pts[chain[i]].second);
  return out;
}

// Plane of a face loop by Newell's method, the offset averaged over its vertices.
Plane3 fitPlane(const std::vector<Vec3>& v, const int* idx, int count) {
  Vec3 n = Vec3::Zero();
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < count; ++i) {
    const Vec3& a = v[idx[i]];
    const Vec3& b = v[idx[(i + 1) % count]];
    n += a.cross(b);
    mean += a;
  }
  mean /= count;
  Plane3 plane;
  const double len = n.norm();
  plane.n = len > 0 ? Vec3(n / len) : Vec3::UnitZ();
  plane.d = plane.n.dot(mean);
  return plane;
}

// Mass properties, bounds and capacity checks of a polyhedron whose faces are set.
void finish(ConvexPolyhedron& P, const std::string& what) {
  if (P.numVertices() > kMaxPolyhedronVertices) {
    throw InvalidInput(what + ": " + std::to_string(P.numVertices()) + " hull vertices, more than " +
                       std::to_string(kMaxPolyhedronVertices) + " supported");
  }
  if (P.numFaces() > kMaxPolyhedronFaces) {
    throw InvalidInput(what + ": " + std::to_string(P.numFaces()) + " hull faces, more than " +
                       std::to_string(kMaxPolyhedronFaces) + " supported");
  }
  for (int f = 0; f < P.numFaces(); ++f) {
    if (P.faceSize(f) > kMaxFaceVertices) {
      throw InvalidInput(what + ": face " + std::to_string(f) + " has " +
                         std::to_string(P.faceSize(f)) + " vertices, more than " +
                         std::to_string(kMaxFaceVertices) + " supported");
    }
  }
  computeDerivedData(P);
  const double extent = 2.0 * P.boxHalfExtents.norm();
  if (!(P.volume > kCoplanarTolerance * extent * extent * extent)) {
    throw InvalidInput(what + ": the points span no volume (they are coplanar, collinear or coincident)");
  }
}

}  // namespace

void validateLength(double x, const std::string& what) {
  if (!(x >= kMinLength && x <= kMaxLength)) {
    std::ostringstream m;
    m.precision(17);
    m << what << " must be a positive, finite length within [1e-50, 1e50], got " << x;
    throw InvalidInput(m.str());
  }
}

// Right prisms: F = m + 2 faces and V = 2m vertices, two opposite faces of m vertices holding
// every vertex, every other face parallel to their normal, and the two caps' vertices the same
// points of the cap plane (so the side faces are rectangles, not twisted). At most three axes
// (a box's). The tolerances scale with the coordinates' magnitude, in which the planes are
// computed. The stored section drops a vertex within the tolerance of the previous one (a
// corner listed twice), so that every section edge has a length.
namespace {
void findPrismAxes(ConvexPolyhedron& P) {
  P.numPrismAxes = 0;
  const int F = P.numFaces(), m = F - 2;
  if (m < 3 || P.numVertices() != 2 * m) return;
  double extent = P.size;
  for (const Vec3& v : P.vertices) extent = std::max(extent, v.cwiseAbs().maxCoeff());
  const double kParallel = 1e-12 * extent / P.size;
  const double tol = 1e-12 * extent;
  for (int top = 0; top < F && P.numPrismAxes < 3; ++top) {
    if (P.faceSize(top) != m) continue;
    const Vec3& a = P.planes[top].n;
    // The opposite cap, each axis once (from its lower-numbered cap).
    int bottom = -1;
    for (int g = top + 1; g < F && bottom < 0; ++g)
      if (P.faceSize(g) == m && P.planes[g].n.dot(a) < -1.0 + kParallel) bottom = g;
    if (bottom < 0) continue;
    bool prism = true;
    for (int f = 0; f < F && prism; ++f)
      if (f != top && f != bottom) prism = std::abs(P.planes[f].n.dot(a)) <= kParallel;
    const double hi = P.planes[top].d, lo = -P.planes[bottom].d;
    for (int i = 0; i < P.numVertices() && prism; ++i) {
      const double x = a.dot(P.vertices[i]);
      prism = std::abs(x - hi) <= tol || std::abs(x - lo) <= tol;
    }
    if (!prism) continue;
    // Any unit p1 across the axis, p2 = axis × p1.
    const Vec3 t = std::abs(a.x()) < 0.6 ? Vec3::UnitX() : Vec3::UnitY();
    const Vec3 p1 = (t - t.dot(a) * a).normalized(), p2 = a.cross(p1);
    // Both caps' vertices in the cap plane, sorted: the same points one to one.
    const auto capPoints = [&](int f) {
      std::vector<std::pair<double, double>> q;
      for (int i = 0; i < m; ++i) {
        const Vec3& v = P.vertices[P.face(f)[i]];
        q.emplace_back(p1.dot(v), p2.dot(v));
      }
      std::sort(q.begin(), q.end());
      return q;
    };
    // Sorted alike, the pairs mostly match at the same index; near ties in the first coordinate
    // can swap neighbours, so a mismatch looks for its point among all of them.
    const auto qTop = capPoints(top), qBottom = capPoints(bottom);
    const auto near = [tol](const std::pair<double, double>& u,
                            const std::pair<double, double>& v) {
      return std::hypot(u.first - v.first, u.second - v.second) <= tol;
    };
    for (int i = 0; i < m && prism; ++i) {
      if (near(qTop[i], qBottom[i])) continue;
      prism = std::any_of(qBottom.begin(), qBottom.end(),
                          [&](const std::pair<double, double>& v) { return near(qTop[i], v); });
    }
    if (!prism) continue;
    ConvexPolyhedron::PrismAxis pa;
    pa.axis = a;
    pa.top = top;
    pa.lo = lo;
    pa.hi = hi;
    pa.p1 = p1;
    pa.p2 = p2;
    for (int i = 0; i < m; ++i) {
      const Vec3& v = P.vertices[P.face(top)[i]];
      const double x = p1.dot(v), y = p2.dot(v);
      if (!pa.sectionX.empty() &&
          std::hypot(x - pa.sectionX.back(), y - pa.sectionY.back()) <= tol) {
        continue;
      }
      pa.sectionX.push_back(x);
      pa.sectionY.push_back(y);
    }
    while (pa.sectionX.size() > 1 && std::hypot(pa.sectionX.back() - pa.sectionX[0],
                                                pa.sectionY.back() - pa.sectionY[0]) <= tol) {
      pa.sectionX.pop_back();
      pa.sectionY.pop_back();
    }
    const int n = static_cast<int>(pa.sectionX.size());
    if (n < 3) continue;
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % n;
      pa.edgeLength.push_back(
          std::hypot(pa.sectionX[j] - pa.sectionX[i], pa.sectionY[j] - pa.sectionY[i]));
    }
    // The centre of the section's bounding box in (p1, p2), and the farthest vertex from it.
    const auto [xlo, xhi] = std::minmax_element(pa.sectionX.begin(), pa.sectionX.end());
    const auto [ylo, yhi] = std::minmax_element(pa.sectionY.begin(), pa.sectionY.end());
    const double cx = 0.5 * (*xlo + *xhi), cy = 0.5 * (*ylo + *yhi);
    pa.sectionCenter = cx * pa.p1 + cy * pa.p2;
    for (int i = 0; i < n; ++i)
      pa.sectionRadius =
          std::max(pa.sectionRadius, std::hypot(pa.sectionX[i] - cx, pa.sectionY[i] - cy));
    P.prismAxes[P.numPrismAxes++] = std::move(pa);
  }
}
}  // namespace

// Volume and centroid: cones from a vertex to every face, fanned into tetrahedra; then the
// bounding box and sphere, and a bounding sphere per face centred on its vertex box.
void computeDerivedData(ConvexPolyhedron& P) {
  const Vec3 o = P.vertices[0];
  double V = 0;
  Vec3 c = Vec3::Zero();
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    const Vec3 a = P.vertices[idx[0]] - o;
    for (int i = 1; i + 1 < P.faceSize(f); ++i) {
      const Vec3 b = P.vertices[idx[i]] - o;
      const Vec3 d = P.vertices[idx[i + 1]] - o;
      const double vt = a.dot(b.cross(d)) / 6.0;
      V += vt;
      c += vt * (a + b + d) / 4.0;
    }
  }
  Vec3 lo = P.vertices[0], hi = P.vertices[0];
  for (const Vec3& v : P.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  P.volume = V;
  P.centroid = V > 0 ? Vec3(o + c / V) : o;
  P.boundingCenter = 0.5 * (lo + hi);
  P.boxHalfExtents = 0.5 * (hi - lo);
  P.boundingRadius = 0;
  P.size = 0;
  for (const Vec3& v : P.vertices) {
    P.boundingRadius = std::max(P.boundingRadius, (v - P.boundingCenter).norm());
    P.size = std::max(P.size, (v - P.centroid).norm());
  }
  P.faceCenter.assign(P.planes.size(), Vec3::Zero());
  P.faceRadius.assign(P.planes.size(), 0.0);
  P.faceHalfExtents.assign(P.planes.size(), Vec3::Zero());
  P.maxFaceSize = 0;
  P.faceFlatness = 0.0;
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* idx = P.face(f);
    Vec3 flo = P.vertices[idx[0]], fhi = flo;
    for (int i = 1; i < P.faceSize(f); ++i) {
      flo = flo.cwiseMin(P.vertices[idx[i]]);
      fhi = fhi.cwiseMax(P.vertices[idx[i]]);
    }
    for (int i = 0; i < P.faceSize(f); ++i) {
      P.faceFlatness =
          std::max(P.faceFlatness, std::abs(P.planes[f].signedDistance(P.vertices[idx[i]])));
    }
    const Vec3 fc = 0.5 * (flo + fhi);
    double r = 0.0;
    for (int i = 0; i < P.faceSize(f); ++i) r = std::max(r, (P.vertices[idx[i]] - fc).norm());
    P.faceCenter[f] = fc;
    P.faceRadius[f] = r;
    P.faceHalfExtents[f] = 0.5 * (fhi - flo);
    P.maxFaceSize = std::max(P.maxFaceSize, P.faceSize(f));
  }
  findPrismAxes(P);
}

ConvexPolyhedron makePolyhedronFromFaces(const std::vector<Vec3>& vertices,
                                         const std::vector<std::vector<int>>& faces,
                                         const std::string& what) {
  requireFinite(vertices, what);
  if (vertices.size() < 4 || faces.size() < 4) {
    throw InvalidInput(what + ": a polyhedron needs at least 4 vertices and 4 faces, got " +
                       std::to_string(vertices.size()) + " and " + std::to_string(faces.size()));
  }
  ConvexPolyhedron P;
  P.vertices = vertices;
  P.faceStart.push_back(0);
  std::map<std::pair<int, int>, int> edges;
  for (size_t f = 0; f < faces.size(); ++f) {
    const auto& loop = faces[f];
    if (loop.size() < 3) throw InvalidInput(what + ": face " + std::to_string(f) + " has fewer than 3 vertices");
    for (size_t i = 0; i < loop.size(); ++i) {
      const int a = loop[i], b = loop[(i + 1) % loop.size()];
      if (a < 0 || a >= static_cast<int>(vertices.size())) {
        throw InvalidInput(what + ": face " + std::to_string(f) + " names vertex " +
                           std::to_string(a) + ", out of range");
      }
      if (++edges[{a, b}] > 1) {
        throw InvalidInput(what + ": edge " + std::to_string(a) + "->" + std::to_string(b) +
                           " is used twice in the same direction (faces not consistently oriented)");
      }
      P.faceVertices.push_back(a);
    }
    P.faceStart.push_back(static_cast<int>(P.faceVertices.size()));
  }
  for (const auto& [e, count] : edges) {
    if (!edges.count({e.second, e.first})) {
      throw InvalidInput(what + ": edge " + std::to_string(e.first) + "->" + std::to_string(e.second) +
                         " has no opposite edge: the surface is not closed");
    }
  }
  for (size_t f = 0; f < faces.size(); ++f) {
    P.planes.push_back(fitPlane(P.vertices, P.face(static_cast<int>(f)), P.faceSize(static_cast<int>(f))));
  }
  finish(P, what);
  // Convexity: every vertex on or behind every face plane.
  const double tol = kCoplanarTolerance * std::max(P.size, 1e-300);
  for (int f = 0; f < P.numFaces(); ++f) {
    for (int i = 0; i < P.numVertices(); ++i) {
      if (P.planes[f].signedDistance(P.vertices[i]) > tol) {
        throw InvalidInput(what + ": not convex: vertex " + std::to_string(i) + " lies outside face " +
                           std::to_string(f));
      }
    }
  }
  return P;
}

ConvexPolyhedron makeBox(const Vec3& h, const std::string& what) {
  if (!h.allFinite() || !(h.minCoeff() > 0) || h.maxCoeff() > kMaxCoordinate || h.minCoeff() < kMinExtent) {
    throw InvalidInput(what + ": half extents must be positive and finite, within [1e-50, 1e50], got " + fmt(h));
  }
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i) {
    v.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  }
  // Faces -x, +x, -y, +y, -z, +z, counter-clockwise from outside.
  const std::vector<std::vector<int>> faces = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                               {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  ConvexPolyhedron P = makePolyhedronFromFaces(v, faces, what);
  P.isBox = true;
  return P;
}

ConvexPolyhedron makeConvexHull(const std::vector<Vec3>& points, const std::string& what) {
  requireFinite(points, what);
  if (points.size() < 4) {
    throw InvalidInput(what + ": a hull needs at least 4 non-coplanar points, got " +
                       std::to_string(points.size()));
  }
  Vec3 lo = points[0], hi = points[0];
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = (hi - lo).norm();
  if (!(extent > 0)) throw InvalidInput(what + ": all points coincide");
  const double tol = kMergeTolerance * extent;

  // Incremental hull over triangles: start from a tetrahedron of extreme points, then add
  // each point that lies outside some face by more than the tolerance, replacing the faces it
  // sees by a fan from the horizon to it.
  struct Tri {
    int v[3];
    Plane3 plane;
    bool alive;
  };
  const int np = static_cast<int>(points.size());
  auto makeTri = [&](int a, int b, int c) {
    Tri t{{a, b, c}, {}, true};
    const Vec3 nn = (points[b] - points[a]).cross(points[c] - points[a]);
    t.plane.n = nn.normalized();
    t.plane.d = t.plane.n.dot(points[a]);
    return t;
  };
  int i0 = 0;
  for (int i = 1; i < np; ++i)
    if (points[i].x() < points[i0].x()) i0 = i;
  int i1 = i0;
  for (int i = 0; i < np; ++i)
    if ((points[i] - points[i0]).norm() > (points[i1] - points[i0]).norm()) i1 = i;
  const Vec3 axis = (points[i1] - points[i0]).normalized();
  auto lineDist = [&](int i) { return (points[i] - points[i0]).cross(axis).norm(); };
  int i2 = i0;
  for (int i = 0; i < np; ++i)
    if (lineDist(i) > lineDist(i2)) i2 = i;
  const Vec3 normal = (points[i1] - points[i0]).cross(points[i2] - points[i0]).normalized();
  auto planeDist = [&](int i) { return std::abs(normal.dot(points[i] - points[i0])); };
  int i3 = i0;
  for (int i = 0; i < np; ++i)
    if (planeDist(i) > planeDist(i3)) i3 = i;
  if (!(lineDist(i2) > kCoplanarTolerance * extent) || !(planeDist(i3) > kCoplanarTolerance * extent)) {
    throw InvalidInput(what + ": the points span no volume (they are coplanar, collinear or coincident)");
  }
  std::vector<Tri> tris;
  if (normal.dot(points[i3] - points[i0]) < 0) {
    tris = {makeTri(i0, i1, i2), makeTri(i0, i3, i1), makeTri(i1, i3, i2), makeTri(i2, i3, i0)};
  } else {
    tris = {makeTri(i0, i2, i1), makeTri(i0, i1, i3), makeTri(i1, i2, i3), makeTri(i2, i0, i3)};
  }
  std::vector<char> visible;
  for (int p = 0; p < np; ++p) {
    if (p == i0 || p == i1 || p == i2 || p == i3) continue;
    visible.assign(tris.size(), 0);
    bool any = false;
    for (size_t t = 0; t < tris.size(); ++t) {
      if (tris[t].alive && tris[t].plane.signedDistance(points[p]) > tol) {
        visible[t] = 1;
        any = true;
      }
    }
    if (!any) continue;
    // Directed edge -> face, for the faces still alive.
    std::map<std::pair<int, int>, int> owner;
    for (size_t t = 0; t < tris.size(); ++t) {
      if (!tris[t].alive) continue;
      for (int k = 0; k < 3; ++k) owner[{tris[t].v[k], tris[t].v[(k + 1) % 3]}] = static_cast<int>(t);
    }
    const size_t before = tris.size();
    for (size_t t = 0; t < before; ++t) {
      if (!visible[t]) continue;
      for (int k = 0; k < 3; ++k) {
        const int a = tris[t].v[k], b = tris[t].v[(k + 1) % 3];
        const auto it = owner.find({b, a});
        if (it != owner.end() && !visible[it->second]) tris.push_back(makeTri(a, b, p));
      }
    }
    for (size_t t = 0; t < before; ++t)
      if (visible[t]) tris[t].alive = false;
  }
  auto coord = [&](int i) { return points[i]; };

  // Group facets by plane; each group becomes one face.
  struct Group {
    Plane3 plane;
    std::vector<int> verts;  // input point indices
  };
  std::vector<Group> groups;
  for (const Tri& t : tris) {
    if (!t.alive) continue;
    // A facet joins a group when its normal agrees and its vertices lie on the group's plane
    // within the merge tolerance.
    Group* target = nullptr;
    for (Group& g : groups) {
      if (g.plane.n.dot(t.plane.n) <= 0.5) continue;
      bool onPlane = true;
      for (int k = 0; k < 3; ++k) onPlane = onPlane && std::abs(g.plane.signedDistance(points[t.v[k]])) <= tol;
      if (onPlane) {
        target = &g;
        break;
      }
    }
    if (!target) {
      groups.push_back({t.plane, {}});
      target = &groups.back();
    }
    target->verts.insert(target->verts.end(), t.v, t.v + 3);
  }

  // Each group's outline: the 2D hull of its vertices in the plane, counter-clockwise
  // about the outward normal.
  ConvexPolyhedron P;
  std::map<int, int> remap;  // hull vertex -> output vertex
  P.faceStart.push_back(0);
  for (const Group& g : groups) {
    const Vec3 n = g.plane.n;
    const Vec3 u = n.unitOrthogonal();
    const Vec3 w = n.cross(u);
    std::vector<std::pair<Vec2, int>> pts;
    for (int i : g.verts) pts.push_back({Vec2(u.dot(coord(i)), w.dot(coord(i))), i});
    const std::vector<int> outline = hull2d(pts, tol);
    if (outline.size() < 3) continue;
    for (int i : outline) {
      auto it = remap.find(i);
      if (it == remap.end()) {
        it = remap.emplace(i, P.numVertices()).first;
        P.vertices.push_back(coord(i));
      }
      P.faceVertices.push_back(it->second);
    }
    P.faceStart.push_back(static_cast<int>(P.faceVertices.size()));
    P.planes.push_back(fitPlane(P.vertices, P.face(P.numFaces()), static_cast<int>(outline.size())));
  }
  if (P.numFaces() < 4) {
    throw InvalidInput(what + ": the points span no volume (they are coplanar, collinear or coincident)");
  }
  finish(P, what);
  // Every input point lies inside every face (within the check tolerance).
  for (int f = 0; f < P.numFaces(); ++f) {
    for (const Vec3& q : points) {
      if (P.planes[f].signedDistance(q) > kCoplanarTolerance * extent) {
        throw InvalidInput(what + ": the hull could not be built robustly (numerically degenerate input)");
      }
    }
  }
  return P;
}

}  // namespace bullet_ext
