// Polyhedral approximations of smooth convex shapes (allocates; runs once per shape).
#include <bullet_ext/tessellation.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "number_text.h"

namespace bullet_ext {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMinSegments = 3;

std::string num(double x) { return numberText(x, 6); }

void requirePositive(double x, const std::string& what, const std::string& field) {
  validateLength(x, what + ": " + field);
}

// A surface of revolution sampled on rings × azimuths. Rings run top to bottom; a ring of
// radius 0 is a pole (one vertex), the first and last rings of radius > 0 are closed by a
// flat cap. Vertex offsets move each vertex along the profile's outward normal.
struct Grid {
  std::vector<double> phi;      // azimuths, increasing, in [φ0, φ0 + 2π)
  std::vector<Vec2> ring;       // (r, z)
  std::vector<Vec2> normal;     // outward unit normal of the profile at the ring, (r, z)
  bool perAzimuth = false;      // offsets per azimuth (rings without z offsets) or per ring
  Mat3 map = Mat3::Identity();  // grid domain -> shape frame (ellipsoid radii times a rotation)
  bool unitSphere = false;      // the domain is the unit sphere (support 1, volume 4π/3)
};

struct Mesh {
  std::vector<Vec3> vertices;
  std::vector<std::vector<int>> faces;
  std::vector<int> vertexRing, vertexAzimuth;  // -1 for a pole's azimuth
  std::vector<double> vertexOffset;            // outward, in the grid domain
};

// In 64 bits: a grid far beyond the capacity must not wrap to a count that passes the check.
// Regression: tessellateWithSegments(sphere, 70000) overflowed int and went on to allocate.
long long faceCount(const Grid& g) {
  const long long n = static_cast<long long>(g.phi.size());
  long long faces = n * (static_cast<long long>(g.ring.size()) - 1);
  if (g.ring.front().x() > 0) ++faces;
  if (g.ring.back().x() > 0) ++faces;
  return faces;
}

long long vertexCount(const Grid& g) {
  long long count = 0;
  for (const Vec2& r : g.ring) count += r.x() > 0 ? static_cast<long long>(g.phi.size()) : 1;
  return count;
}

bool fitsCapacity(const Grid& g) {
  const long long n = static_cast<long long>(g.phi.size());
  const bool caps = g.ring.front().x() > 0 || g.ring.back().x() > 0;
  return vertexCount(g) <= kMaxPolyhedronVertices && faceCount(g) <= kMaxPolyhedronFaces &&
         (!caps || n <= kMaxFaceVertices);
}

// Vertices and faces of a grid in its domain, with offsets (per ring or per azimuth).
Mesh buildMesh(const Grid& g, const std::vector<double>& offset) {
  Mesh m;
  const int n = static_cast<int>(g.phi.size());
  const int K = static_cast<int>(g.ring.size());
  std::vector<int> first(K);
  for (int k = 0; k < K; ++k) {
    first[k] = static_cast<int>(m.vertices.size());
    const Vec2& p = g.ring[k];
    const Vec2& nn = g.normal[k];
    if (p.x() <= 0) {
      const double o = offset.empty() || g.perAzimuth ? 0.0 : offset[k];
      m.vertices.emplace_back(0.0, 0.0, p.y() + o * nn.y());
      m.vertexOffset.push_back(o);
      m.vertexRing.push_back(k);
      m.vertexAzimuth.push_back(-1);
      continue;
    }
    for (int j = 0; j < n; ++j) {
      const double o = offset.empty() ? 0.0 : offset[g.perAzimuth ? j : k];
      const double r = p.x() + o * nn.x();
      m.vertices.emplace_back(r * std::cos(g.phi[j]), r * std::sin(g.phi[j]), p.y() + o * nn.y());
      m.vertexOffset.push_back(o);
      m.vertexRing.push_back(k);
      m.vertexAzimuth.push_back(j);
    }
  }
  auto at = [&](int k, int j) { return g.ring[k].x() > 0 ? first[k] + (j % n) : first[k]; };
  // Caps: counter-clockwise seen from outside (+z on top, -z at the bottom).
  if (g.ring.front().x() > 0) {
    std::vector<int> cap;
    for (int j = 0; j < n; ++j) cap.push_back(at(0, j));
    m.faces.push_back(cap);
  }
  // Bands: (k, j), (k+1, j), (k+1, j+1), (k, j+1) is counter-clockwise from outside.
  for (int k = 0; k + 1 < K; ++k) {
    for (int j = 0; j < n; ++j) {
      std::vector<int> f;
      f.push_back(at(k, j));
      f.push_back(at(k + 1, j));
      if (g.ring[k + 1].x() > 0) f.push_back(at(k + 1, j + 1));
      if (g.ring[k].x() > 0) f.push_back(at(k, j + 1));
      m.faces.push_back(f);
    }
  }
  if (g.ring.back().x() > 0) {
    std::vector<int> cap;
    for (int j = n - 1; j >= 0; --j) cap.push_back(at(K - 1, j));
    m.faces.push_back(cap);
  }
  return m;
}

// Newell plane of a face loop.
Plane3 facePlane(const std::vector<Vec3>& v, const std::vector<int>& f) {
  Vec3 n = Vec3::Zero(), mean = Vec3::Zero();
  for (size_t i = 0; i < f.size(); ++i) {
    n += v[f[i]].cross(v[f[(i + 1) % f.size()]]);
    mean += v[f[i]];
  }
  Plane3 p;
  p.n = n.normalized();
  p.d = p.n.dot(mean / static_cast<double>(f.size()));
  return p;
}

// Volume of a closed mesh: cones from the origin.
double meshVolume(const Mesh& m) {
  double V = 0;
  for (const auto& f : m.faces) {
    for (size_t i = 1; i + 1 < f.size(); ++i) {
      V += m.vertices[f[0]].dot(m.vertices[f[i]].cross(m.vertices[f[i + 1]])) / 6.0;
    }
  }
  return V;
}

// The support function of the grid's domain shape.
double domainSupport(const SmoothShape& s, const Grid& g, const Vec3& u) {
  return g.unitSphere ? 1.0 : smoothShapeSupport(s, u);
}

double domainVolume(const SmoothShape& s, const Grid& g) {
  return g.unitSphere ? 4.0 * kPi / 3.0 : smoothShapeVolume(s);
}

// Raises offsets until the offset profile (per ring) or cross-section (per azimuth) is
// strictly convex: a point that lies on or inside the chord of its neighbours is moved out
// along its normal to just beyond that chord. Grids of revolution are convex exactly when
// both are (faces between rings are planar, the azimuth polygons regular or convex).
void makeConvex(const Grid& g, std::vector<double>& o) {
  const bool cyclic = g.perAzimuth;
  const int count = static_cast<int>(o.size());
  auto point = [&](int i) {
    if (cyclic) {
      const double r = g.ring.back().x() + o[i];
      return Vec2(r * std::cos(g.phi[i]), r * std::sin(g.phi[i]));
    }
    return Vec2(g.ring[i] + o[i] * g.normal[i]);
  };
  auto normal = [&](int i) {
    return cyclic ? Vec2(std::cos(g.phi[i]), std::sin(g.phi[i])) : g.normal[i];
  };
  // Profiles run clockwise in (r, z), cross-sections counter-clockwise in (x, y).
  const double sign = cyclic ? 1.0 : -1.0;
  const double margin = 1e-12;
  for (int sweep = 0; sweep < 200; ++sweep) {
    bool changed = false;
    for (int i = cyclic ? 0 : 1; i < (cyclic ? count : count - 1); ++i) {
      if (!cyclic && (g.ring[i].x() <= 0)) continue;  // poles
      const Vec2 a = point((i + count - 1) % count), b = point(i), c = point((i + 1) % count);
      const double turn = sign * cross2(b - a, c - b);
      const double scale = (c - a).squaredNorm();
      if (turn > margin * scale) continue;
      const double t = -cross2(b - a, c - a) / cross2(normal(i), c - a);
      o[i] += std::max(t, 0.0) + margin * std::sqrt(scale);
      changed = true;
    }
    if (!changed) break;
  }
}

// Vertex offsets: inscribed (none) or volume preserving. σ is the smallest chord error
// h(n_f) - d_f of the curved faces at a ring (or azimuth) of the inscribed grid (the
// smallest, so that a ring between a fine patch and coarse facets keeps the patch's
// accuracy); the offsets are κσ, made convex, with the one κ that makes the mesh volume
// equal to the true volume (bisection: the volume grows monotonically with κ).
std::vector<double> placementOffsets(const SmoothShape& s, const Grid& g,
                                     VertexPlacement placement) {
  if (placement == VertexPlacement::Inscribed || s.kind == SmoothShapeKind::MultiSphere) return {};
  const Mesh base = buildMesh(g, {});
  const size_t count = g.perAzimuth ? g.phi.size() : g.ring.size();
  std::vector<double> sigma(count, std::numeric_limits<double>::infinity());
  for (const auto& f : base.faces) {
    const Plane3 p = facePlane(base.vertices, f);
    const double gap = domainSupport(s, g, p.n) - p.d;
    if (!(gap > 1e-9 * p.d)) continue;  // flat faces (caps) set no offset
    for (int v : f) {
      const int slot = g.perAzimuth ? base.vertexAzimuth[v] : base.vertexRing[v];
      if (slot >= 0) sigma[slot] = std::min(sigma[slot], gap);
    }
  }
  for (double& x : sigma)
    if (!std::isfinite(x)) x = 0.0;
  const double target = domainVolume(s, g);
  auto offsetsAt = [&](double kappa) {
    std::vector<double> o(count);
    for (size_t i = 0; i < count; ++i) o[i] = kappa * sigma[i];
    makeConvex(g, o);
    return o;
  };
  auto volumeAt = [&](double kappa) { return meshVolume(buildMesh(g, offsetsAt(kappa))); };
  double lo = 0.0, hi = 1.0;
  while (volumeAt(hi) < target && hi < 64) hi *= 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (volumeAt(mid) < target ? lo : hi) = mid;
  }
  return offsetsAt(0.5 * (lo + hi));
}

// Evenly spaced azimuths, or finer ones within ±halfWidth of `center`.
std::vector<double> azimuths(int coarse, int fine = 0, double center = 0.0,
                             double halfWidth = 0.0) {
  std::vector<double> phi;
  if (fine <= coarse || halfWidth <= 0) {
    for (int j = 0; j < coarse; ++j) phi.push_back(2 * kPi * j / coarse);
    return phi;
  }
  const double w = std::min(halfWidth, kPi);
  const int nf = std::max(1, static_cast<int>(std::ceil(2 * w * fine / (2 * kPi))));
  const int nc =
      2 * w >= 2 * kPi
          ? 0
          : std::max(1, static_cast<int>(std::ceil((2 * kPi - 2 * w) * coarse / (2 * kPi))));
  const double start = center - w;
  for (int j = 0; j < nf; ++j) phi.push_back(start + 2 * w * j / nf);
  for (int j = 0; j < nc; ++j) phi.push_back(start + 2 * w + (2 * kPi - 2 * w) * j / nc);
  return phi;
}

// Polar angles from 0 to π: `fine` intervals per π inside [lo, hi], `coarse` elsewhere.
std::vector<double> polarAngles(double from, double to, int coarse, int fine, double lo,
                                double hi) {
  std::vector<double> t;
  auto span = [&](double a, double b, int perPi) {
    if (b <= a) return;
    const int k = std::max(1, static_cast<int>(std::ceil((b - a) * perPi / kPi - 1e-9)));
    // The ends exactly: a pole must come out as a pole (sin π rounds to 1e-16).
    for (int i = t.empty() ? 0 : 1; i <= k; ++i) t.push_back(i == k ? b : a + (b - a) * i / k);
  };
  lo = std::clamp(lo, from, to);
  hi = std::clamp(hi, from, to);
  if (fine <= coarse || hi <= lo) {
    span(from, to, coarse);
    return t;
  }
  span(from, lo, coarse);
  span(lo, hi, fine);
  span(hi, to, coarse);
  return t;
}

// The grid of a shape of revolution: segments around, rings per π of polar angle, and an
// optional refined patch (azimuth and polar angle intervals).
struct Patch {
  bool active = false;
  int fine = 0;          // segments per 2π inside the patch
  double azimuth = 0.0;  // centre
  double azWidth = 0.0;  // half width in azimuth
  double polarLo = 0.0, polarHi = 0.0;
};

Grid makeGrid(const SmoothShape& s, int segments, const Patch& patch = {}) {
  Grid g;
  const int n = std::max(segments, kMinSegments);
  const int finePi = patch.active ? patch.fine / 2 : 0;
  const double R = s.radii.x(), h = s.halfHeight;
  switch (s.kind) {
    case SmoothShapeKind::Sphere:
    case SmoothShapeKind::Ellipsoid: {
      g.unitSphere = true;
      g.map = s.radii.asDiagonal();
      g.phi = azimuths(n);
      for (double t :
           polarAngles(0, kPi, std::max(2, (n + 1) / 2), finePi, patch.polarLo, patch.polarHi)) {
        g.ring.emplace_back(t <= 0 || t >= kPi ? 0.0 : std::sin(t), t >= kPi ? -1.0 : std::cos(t));
        g.normal.emplace_back(std::sin(t), std::cos(t));
      }
      break;
    }
    case SmoothShapeKind::Capsule: {
      g.phi = patch.active ? azimuths(n, patch.fine, patch.azimuth, patch.azWidth) : azimuths(n);
      const int q = std::max(2, (n + 1) / 2);
      for (double t : polarAngles(0, kPi / 2, q, finePi, patch.polarLo, patch.polarHi)) {
        g.ring.emplace_back(t <= 0 ? 0.0 : R * std::sin(t), h + R * std::cos(t));
        g.normal.emplace_back(std::sin(t), std::cos(t));
      }
      const std::vector<double> lower =
          polarAngles(kPi / 2, kPi, q, finePi, patch.polarLo, patch.polarHi);
      for (size_t i = h > 0 ? 0 : 1; i < lower.size(); ++i) {
        const double t = lower[i];
        g.ring.emplace_back(t >= kPi ? 0.0 : R * std::sin(t),
                            t >= kPi ? -h - R : -h + R * std::cos(t));
        g.normal.emplace_back(std::sin(t), std::cos(t));
      }
      break;
    }
    case SmoothShapeKind::Cylinder:
      g.perAzimuth = true;
      g.phi = patch.active ? azimuths(n, patch.fine, patch.azimuth, patch.azWidth) : azimuths(n);
      g.ring = {Vec2(R, h), Vec2(R, -h)};
      g.normal = {Vec2(1, 0), Vec2(1, 0)};
      break;
    case SmoothShapeKind::Cone:
      g.perAzimuth = true;
      g.phi = patch.active ? azimuths(n, patch.fine, patch.azimuth, patch.azWidth) : azimuths(n);
      g.ring = {Vec2(0, h), Vec2(R, -h)};
      g.normal = {Vec2(0, 1), Vec2(1, 0)};
      break;
    case SmoothShapeKind::MultiSphere:
      break;
  }
  return g;
}

// Achieved tolerance of a mesh in the shape frame, relative to size: the Hausdorff distance
// max_u |h_K(u) - h_P(u)| sampled at every face normal (h_P = d_f) and at three directions
// between the normals of the two faces at every edge (h_P from the edge's end points: exact
// in that edge's normal cone), together with the largest distance of a vertex outside the
// true surface (its offset times the largest stretch of the map). With a patch (u, cos of
// its half angle), only the faces and edges whose normals lie in it count.
double achievedTolerance(const SmoothShape& s, const std::vector<Vec3>& v,
                         const std::vector<std::vector<int>>& faces,
                         const std::vector<double>& vertexOut, const Vec3* u = nullptr,
                         double cosHalf = -1.0) {
  double worst = 0.0;
  std::vector<Plane3> planes;
  for (const auto& f : faces) planes.push_back(facePlane(v, f));
  std::map<std::pair<int, int>, int> edgeFace;
  for (size_t f = 0; f < faces.size(); ++f) {
    const Plane3& p = planes[f];
    for (size_t i = 0; i < faces[f].size(); ++i) {
      edgeFace[{faces[f][i], faces[f][(i + 1) % faces[f].size()]}] = static_cast<int>(f);
    }
    if (u && p.n.dot(*u) < cosHalf) continue;
    worst = std::max(worst, smoothShapeSupport(s, p.n) - p.d);
    if (!vertexOut.empty()) {
      for (int i : faces[f]) worst = std::max(worst, vertexOut[i]);
    }
  }
  for (const auto& [e, f1] : edgeFace) {
    if (e.first > e.second) continue;
    const auto twin = edgeFace.find({e.second, e.first});
    if (twin == edgeFace.end()) continue;
    const Vec3& n1 = planes[f1].n;
    const Vec3& n2 = planes[twin->second].n;
    for (double t : {0.25, 0.5, 0.75}) {
      const Vec3 w = ((1 - t) * n1 + t * n2).normalized();
      if (u && w.dot(*u) < cosHalf) continue;
      worst = std::max(worst,
                       smoothShapeSupport(s, w) - std::max(w.dot(v[e.first]), w.dot(v[e.second])));
    }
  }
  return worst / smoothShapeSize(s);
}

std::string tooFine(const SmoothShape& s, double tol, const std::string& need) {
  return std::string(smoothShapeName(s.kind)) + ": tolerance " + num(tol) + " needs " + need +
         ", more than the polyhedron capacity (" + std::to_string(kMaxPolyhedronVertices) +
         " vertices, " + std::to_string(kMaxPolyhedronFaces) + " faces, " +
         std::to_string(kMaxFaceVertices) +
         " vertices per face); use a larger tolerance or refine only the contact patch";
}

// A grid's polyhedron in the shape frame with its achieved tolerance (and the patch's).
Tessellation fromGrid(const SmoothShape& s, const Grid& g, VertexPlacement placement, int segments,
                      double requested, const Vec3* u = nullptr, double halfAngle = 0.0) {
  if (!fitsCapacity(g)) {
    throw InvalidInput(tooFine(s, requested,
                               std::to_string(vertexCount(g)) + " vertices and " +
                                   std::to_string(faceCount(g)) + " faces"));
  }
  Mesh m = buildMesh(g, placementOffsets(s, g, placement));
  for (Vec3& x : m.vertices) x = g.map * x;
  const double stretch = g.unitSphere ? s.radii.maxCoeff() : 1.0;
  std::vector<double> out(m.vertexOffset.size());
  for (size_t i = 0; i < out.size(); ++i) out[i] = std::max(0.0, stretch * m.vertexOffset[i]);
  Tessellation t;
  t.size = smoothShapeSize(s);
  t.tolerance = achievedTolerance(s, m.vertices, m.faces, out);
  if (u) t.patchTolerance = achievedTolerance(s, m.vertices, m.faces, out, u, std::cos(halfAngle));
  t.segments = segments;
  t.rings = static_cast<int>(g.ring.size()) - 1;
  t.polyhedron = makePolyhedronFromFaces(m.vertices, m.faces, smoothShapeName(s.kind));
  return t;
}

// Unit-sphere grid points of a ball of a multi-sphere, optionally only those whose normal
// lies within `halfAngle` of u (cos test), mapped to the shape frame.
void ballPoints(const SmoothShape& s, size_t i, int segments, const Vec3* u, double cosHalf,
                std::vector<Vec3>& out) {
  const int n = std::max(segments, kMinSegments);
  const int m = std::max(2, (n + 1) / 2);
  const Vec3 S = s.scaling;
  for (int k = 0; k <= m; ++k) {
    const double t = kPi * k / m;
    const int count = (k == 0 || k == m) ? 1 : n;
    for (int j = 0; j < count; ++j) {
      const double p = 2 * kPi * j / n;
      const Vec3 d(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
      if (u && S.cwiseInverse().cwiseProduct(d).normalized().dot(*u) < cosHalf) continue;
      out.push_back(S.cwiseProduct(s.centers[i] + s.ballRadii[i] * d));
    }
  }
}

Tessellation multiSphereHull(const SmoothShape& s, int coarse, int fine, const Vec3* u,
                             double halfAngle, double requested) {
  std::vector<Vec3> pts;
  for (size_t i = 0; i < s.centers.size(); ++i) {
    ballPoints(s, i, coarse, nullptr, 0.0, pts);
    if (u) ballPoints(s, i, fine, u, std::cos(halfAngle), pts);
  }
  Tessellation t;
  try {
    t.polyhedron = makeConvexHull(pts, smoothShapeName(s.kind));
  } catch (const InvalidInput& e) {
    throw InvalidInput(tooFine(s, requested, std::to_string(pts.size()) + " points on the balls") +
                       " (" + e.what() + ")");
  }
  std::vector<std::vector<int>> faces;
  const ConvexPolyhedron& P = t.polyhedron;
  for (int f = 0; f < P.numFaces(); ++f) faces.emplace_back(P.face(f), P.face(f) + P.faceSize(f));
  t.size = smoothShapeSize(s);
  t.tolerance = achievedTolerance(s, P.vertices, faces, {});
  if (u) {
    t.patchTolerance = achievedTolerance(s, P.vertices, faces, {}, u, std::cos(halfAngle));
    t.patchSegments = fine;
  }
  t.segments = coarse;
  t.rings = 0;
  return t;
}

// The multi-sphere's tolerance is set by its largest (scaled) ball.
double largestBall(const SmoothShape& s) {
  double r = 0;
  for (double ri : s.ballRadii) r = std::max(r, ri * s.scaling.maxCoeff());
  return r;
}

// Segments of a uniform grid meeting a tolerance: the smallest n, by bisection between the
// coarsest grid and the finest within the capacity (the achieved tolerance decreases with n).
// A multi-sphere starts from its largest ball's unit grid (tessellate checks the hull).
int segmentsFor(const SmoothShape& s, double tol, VertexPlacement placement) {
  if (s.kind == SmoothShapeKind::MultiSphere) {
    // A unit sphere grid scaled to the largest ball: its chord error relative to the size.
    const double rel = tol * smoothShapeSize(s) / largestBall(s);
    const SmoothShape unit = sphereShape(1.0);
    return segmentsFor(unit, std::min(rel, 0.49), VertexPlacement::Inscribed);
  }
  auto achieved = [&](int n) {
    const Grid g = makeGrid(s, n);
    Mesh m = buildMesh(g, placementOffsets(s, g, placement));
    for (Vec3& x : m.vertices) x = g.map * x;
    const double stretch = g.unitSphere ? s.radii.maxCoeff() : 1.0;
    for (double& o : m.vertexOffset) o = std::max(0.0, stretch * o);
    return achievedTolerance(s, m.vertices, m.faces, m.vertexOffset);
  };
  // Largest n within the capacity.
  int cap = kMinSegments;
  if (!fitsCapacity(makeGrid(s, cap))) {
    throw InvalidInput(tooFine(s, tol, "more than the coarsest grid"));
  }
  while (fitsCapacity(makeGrid(s, cap * 2)) && cap < (1 << 20)) cap *= 2;
  int lo = cap, hi = cap * 2;  // fits at lo, not at hi
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    (fitsCapacity(makeGrid(s, mid)) ? lo : hi) = mid;
  }
  cap = lo;
  if (achieved(cap) > tol) {
    throw InvalidInput(tooFine(s, tol,
                               "more than " + std::to_string(cap) + " segments around (" +
                                   num(achieved(cap)) + " reached at " + std::to_string(cap) +
                                   ")"));
  }
  lo = kMinSegments - 1;
  hi = cap;  // achieved(hi) <= tol
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    (achieved(mid) <= tol ? hi : lo) = mid;
  }
  return hi;
}

// Segments of a grid whose near-square facets (2π/n in both directions, half diagonal
// √2 π/n) have chord error tol·size on the radius Rg of the grid's balls or cylinder:
// Rg (1 - cos(√2 π/n)) = tol·size. Used for patches, whose grids are not uniform.
int segmentsEstimate(const SmoothShape& s, double tol) {
  double Rg = s.radii.x();
  if (s.kind == SmoothShapeKind::Ellipsoid) Rg = s.radii.maxCoeff();
  if (s.kind == SmoothShapeKind::MultiSphere) Rg = largestBall(s);
  const double c = std::min(1.0, tol * smoothShapeSize(s) / Rg);
  const double n = std::sqrt(2.0) * kPi / std::acos(1.0 - c);
  return std::max(kMinSegments, static_cast<int>(std::ceil(std::min(n, 1e6))));
}

}  // namespace

SmoothShape sphereShape(double radius) {
  SmoothShape s;
  s.kind = SmoothShapeKind::Sphere;
  s.radii = Vec3::Constant(radius);
  return s;
}

SmoothShape ellipsoidShape(const Vec3& radii) {
  SmoothShape s;
  s.kind = SmoothShapeKind::Ellipsoid;
  s.radii = radii;
  return s;
}

SmoothShape cylinderShape(double radius, double halfHeight) {
  SmoothShape s;
  s.kind = SmoothShapeKind::Cylinder;
  s.radii = Vec3(radius, radius, 0.0);
  s.halfHeight = halfHeight;
  return s;
}

SmoothShape capsuleShape(double radius, double halfHeight) {
  SmoothShape s = cylinderShape(radius, halfHeight);
  s.kind = SmoothShapeKind::Capsule;
  return s;
}

SmoothShape coneShape(double radius, double halfHeight) {
  SmoothShape s = cylinderShape(radius, halfHeight);
  s.kind = SmoothShapeKind::Cone;
  return s;
}

SmoothShape multiSphereShape(const std::vector<Vec3>& centers, const std::vector<double>& radii,
                             const Vec3& scaling) {
  SmoothShape s;
  s.kind = SmoothShapeKind::MultiSphere;
  s.centers = centers;
  s.ballRadii = radii;
  s.scaling = scaling;
  return s;
}

const char* smoothShapeName(SmoothShapeKind kind) {
  switch (kind) {
    case SmoothShapeKind::Sphere:
      return "sphere";
    case SmoothShapeKind::Ellipsoid:
      return "ellipsoid";
    case SmoothShapeKind::Cylinder:
      return "cylinder";
    case SmoothShapeKind::Capsule:
      return "capsule";
    case SmoothShapeKind::Cone:
      return "cone";
    case SmoothShapeKind::MultiSphere:
      return "multi-sphere";
  }
  return "shape";
}

void validateSmoothShape(const SmoothShape& s, const std::string& what) {
  const std::string w = what + " (" + smoothShapeName(s.kind) + ")";
  switch (s.kind) {
    case SmoothShapeKind::Sphere:
      requirePositive(s.radii.x(), w, "radius");
      break;
    case SmoothShapeKind::Ellipsoid:
      requirePositive(s.radii.x(), w, "radii.x");
      requirePositive(s.radii.y(), w, "radii.y");
      requirePositive(s.radii.z(), w, "radii.z");
      break;
    case SmoothShapeKind::Cylinder:
    case SmoothShapeKind::Cone:
      requirePositive(s.radii.x(), w, "radius");
      requirePositive(s.halfHeight, w, "halfHeight");
      break;
    case SmoothShapeKind::Capsule:
      requirePositive(s.radii.x(), w, "radius");
      if (!std::isfinite(s.halfHeight) || s.halfHeight < 0 || s.halfHeight > 1e50) {
        throw InvalidInput(w + ": halfHeight must be finite and non-negative, got " +
                           num(s.halfHeight));
      }
      break;
    case SmoothShapeKind::MultiSphere:
      if (s.centers.empty() || s.centers.size() != s.ballRadii.size()) {
        throw InvalidInput(w + ": centers and radii must be non-empty and of equal length, got " +
                           std::to_string(s.centers.size()) + " and " +
                           std::to_string(s.ballRadii.size()));
      }
      for (size_t i = 0; i < s.centers.size(); ++i) {
        requirePositive(s.ballRadii[i], w, "radii[" + std::to_string(i) + "]");
        if (!s.centers[i].allFinite() || s.centers[i].cwiseAbs().maxCoeff() > 1e50) {
          throw InvalidInput(w + ": centers[" + std::to_string(i) + "] must be finite");
        }
      }
      for (int a = 0; a < 3; ++a) requirePositive(s.scaling[a], w, "scaling");
      break;
  }
}

double smoothShapeSupport(const SmoothShape& s, const Vec3& u) {
  const double R = s.radii.x(), h = s.halfHeight;
  const double radial = std::hypot(u.x(), u.y());
  switch (s.kind) {
    case SmoothShapeKind::Sphere:
      return R * u.norm();
    case SmoothShapeKind::Ellipsoid:
      return s.radii.cwiseProduct(u).norm();
    case SmoothShapeKind::Cylinder:
      return R * radial + h * std::abs(u.z());
    case SmoothShapeKind::Capsule:
      return R * u.norm() + h * std::abs(u.z());
    case SmoothShapeKind::Cone:
      return std::max(h * u.z(), -h * u.z() + R * radial);
    case SmoothShapeKind::MultiSphere: {
      double best = -std::numeric_limits<double>::infinity();
      const double stretch = s.scaling.cwiseProduct(u).norm();
      for (size_t i = 0; i < s.centers.size(); ++i) {
        best =
            std::max(best, s.scaling.cwiseProduct(s.centers[i]).dot(u) + s.ballRadii[i] * stretch);
      }
      return best;
    }
  }
  return 0.0;
}

double smoothShapeSize(const SmoothShape& s) {
  const double R = s.radii.x(), h = s.halfHeight;
  switch (s.kind) {
    case SmoothShapeKind::Sphere:
      return R;
    case SmoothShapeKind::Ellipsoid:
      return s.radii.maxCoeff();
    case SmoothShapeKind::Cylinder:
    case SmoothShapeKind::Cone:
      return std::hypot(R, h);
    case SmoothShapeKind::Capsule:
      return R + h;
    case SmoothShapeKind::MultiSphere: {
      double best = 0;
      for (size_t i = 0; i < s.centers.size(); ++i) {
        best = std::max(best, s.scaling.cwiseProduct(s.centers[i]).norm() +
                                  s.ballRadii[i] * s.scaling.maxCoeff());
      }
      return best;
    }
  }
  return 0.0;
}

double smoothShapeVolume(const SmoothShape& s) {
  const double R = s.radii.x(), h = s.halfHeight;
  switch (s.kind) {
    case SmoothShapeKind::Sphere:
      return 4.0 * kPi / 3.0 * R * R * R;
    case SmoothShapeKind::Ellipsoid:
      return 4.0 * kPi / 3.0 * s.radii.prod();
    case SmoothShapeKind::Cylinder:
      return 2.0 * kPi * R * R * h;
    case SmoothShapeKind::Capsule:
      return 2.0 * kPi * R * R * h + 4.0 * kPi / 3.0 * R * R * R;
    case SmoothShapeKind::Cone:
      return 2.0 * kPi * R * R * h / 3.0;
    case SmoothShapeKind::MultiSphere:
      return std::numeric_limits<double>::quiet_NaN();
  }
  return 0.0;
}

double smoothShapeCurvatureRadius(const SmoothShape& s) {
  switch (s.kind) {
    case SmoothShapeKind::Ellipsoid: {
      const double lo = s.radii.minCoeff(), hi = s.radii.maxCoeff();
      return lo * lo / hi;
    }
    case SmoothShapeKind::MultiSphere: {
      double r = std::numeric_limits<double>::infinity();
      for (double ri : s.ballRadii)
        r = std::min(r, ri * s.scaling.minCoeff() * s.scaling.minCoeff() / s.scaling.maxCoeff());
      return r;
    }
    default:
      return s.radii.x();
  }
}

TessellationDef defaultTessellationDef() {
  return {};
}

void validateTessellationDef(const TessellationDef& def, const std::string& what) {
  if (!std::isfinite(def.tolerance) || def.tolerance < 0 || def.tolerance >= 0.5) {
    throw InvalidInput(what + ": tolerance must lie in [0, 0.5) (0: automatic), got " +
                       num(def.tolerance));
  }
  if (!std::isfinite(def.expectedDepth) || !(def.expectedDepth > 0) || def.expectedDepth > 0.5) {
    throw InvalidInput(what + ": expectedDepth must lie in (0, 0.5], got " +
                       num(def.expectedDepth));
  }
}

double tessellationTolerance(double tolerance, double expectedDepth, VertexPlacement placement) {
  if (tolerance > 0) return tolerance;
  return kAutoTolerancePerDepth[placement == VertexPlacement::Inscribed ? 0 : 1] * expectedDepth;
}

double tessellationTolerance(const TessellationDef& def) {
  return tessellationTolerance(def.tolerance, def.expectedDepth, def.placement);
}

Tessellation tessellate(const SmoothShape& shape, const TessellationDef& def) {
  validateSmoothShape(shape);
  validateTessellationDef(def);
  const double tol = tessellationTolerance(def);
  int n = segmentsFor(shape, tol, def.placement);
  if (shape.kind == SmoothShapeKind::MultiSphere) {
    // The hull's tolerance can exceed its balls' (scaled balls are stretched): refine until met.
    Tessellation t = multiSphereHull(shape, n, 0, nullptr, 0.0, tol);
    while (t.tolerance > tol) {
      n = n + std::max(1, n / 10);
      t = multiSphereHull(shape, n, 0, nullptr, 0.0, tol);
    }
    return t;
  }
  return fromGrid(shape, makeGrid(shape, n), def.placement, n, tol);
}

Tessellation tessellateWithSegments(const SmoothShape& shape, int segments,
                                    VertexPlacement placement) {
  validateSmoothShape(shape);
  if (segments < kMinSegments || segments > (1 << 20)) {
    throw InvalidInput(std::string(smoothShapeName(shape.kind)) +
                       ": segments must lie in [3, 2^20], got " + std::to_string(segments));
  }
  if (shape.kind == SmoothShapeKind::MultiSphere)
    return multiSphereHull(shape, segments, 0, nullptr, 0.0, 0.0);
  return fromGrid(shape, makeGrid(shape, segments), placement, segments, 0.0);
}

RefinementDef defaultRefinementDef() {
  return {};
}

Tessellation tessellateRefined(const SmoothShape& shape, const TessellationDef& coarse,
                               const RefinementDef& patch) {
  validateSmoothShape(shape);
  validateTessellationDef(coarse);
  const std::string w = std::string(smoothShapeName(shape.kind)) + " refinement";
  if (!patch.direction.allFinite() || !(patch.direction.norm() > 0)) {
    throw InvalidInput(w + ": direction must be a finite non-zero vector");
  }
  if (!std::isfinite(patch.halfAngle) || !(patch.halfAngle > 0) || !(patch.halfAngle < kPi)) {
    throw InvalidInput(w + ": halfAngle must lie in (0, pi), got " + num(patch.halfAngle));
  }
  if (!std::isfinite(patch.tolerance) || patch.tolerance < 0 || patch.tolerance >= 0.5) {
    throw InvalidInput(w + ": tolerance must lie in [0, 0.5) (0: automatic), got " +
                       num(patch.tolerance));
  }
  const double tolCoarse = tessellationTolerance(coarse);
  const double tolFine =
      tessellationTolerance(patch.tolerance, coarse.expectedDepth, coarse.placement);
  const Vec3 u = patch.direction.normalized();
  // Capsule patches are inscribed (see the header): the coarse grid is chosen for that.
  const VertexPlacement gridPlacement =
      shape.kind == SmoothShapeKind::Capsule ? VertexPlacement::Inscribed : coarse.placement;
  if (patch.coarseSegments < 0) {
    throw InvalidInput(w + ": coarseSegments must not be negative (0: searched), got " +
                       std::to_string(patch.coarseSegments));
  }
  const int nc = patch.coarseSegments > 0 ? std::max(patch.coarseSegments, kMinSegments)
                                          : segmentsFor(shape, tolCoarse, gridPlacement);
  // Fine segments per 2π from the chord error of near-square facets.
  const int nf = std::max(nc, segmentsEstimate(shape, tolFine));
  if (shape.kind == SmoothShapeKind::MultiSphere) {
    return multiSphereHull(shape, nc, nf, &u, patch.halfAngle, tolFine);
  }
  Patch p;
  p.active = true;
  p.fine = nf;
  VertexPlacement placement = coarse.placement;
  Grid g;
  int segments = nc;
  if (shape.kind == SmoothShapeKind::Sphere || shape.kind == SmoothShapeKind::Ellipsoid) {
    // A grid with its pole on the patch: the preimage on the unit sphere of the point with
    // normal u is w = D u / |D u|; azimuthal facets shrink as sin θ towards the pole.
    const Vec3 wdir = shape.radii.cwiseProduct(u).normalized();
    p.polarLo = 0.0;
    p.polarHi = patch.halfAngle;
    segments = std::max(
        nc, static_cast<int>(std::ceil(nf * std::sin(std::min(patch.halfAngle, kPi / 2)))));
    g = makeGrid(shape, segments, p);
    const Mat3 Q = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), wdir).toRotationMatrix();
    g.map = shape.radii.asDiagonal() * Q;
  } else {
    const double radial = std::hypot(u.x(), u.y());
    p.azimuth = std::atan2(u.y(), u.x());
    p.azWidth = radial > 1e-9 ? patch.halfAngle : 0.0;
    const double polar = std::acos(std::clamp(u.z(), -1.0, 1.0));
    p.polarLo = polar - patch.halfAngle;
    p.polarHi = polar + patch.halfAngle;
    placement = gridPlacement;
    g = makeGrid(shape, nc, p);
    segments = static_cast<int>(g.phi.size());
  }
  Tessellation t = fromGrid(shape, g, placement, segments, tolFine, &u, patch.halfAngle);
  t.patchSegments = nf;
  return t;
}

}  // namespace bullet_ext
