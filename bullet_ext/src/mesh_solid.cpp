// Mesh solids: validation, columns and their tree (built once), and the overlap by signed
// columns (mesh_solid.h has the derivation).
#include <bullet_ext/mesh_solid.h>
#include <bullet_ext/sphere.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace bullet_ext {
namespace {

constexpr double kZeroAreaTolerance = 1e-12;  // |cross| relative to the longest edge squared
constexpr double kNoVolumeTolerance = 1e-12;  // |V| relative to the box diagonal cubed
constexpr double kFootprintTolerance = 1e-9;  // footprint overlap, relative to the diagonal
constexpr double kClosedBaseMargin =
    0.1;                                 // closed meshes: base below the lowest vertex, × diagonal
constexpr double kCancellation = 1e-12;  // signed sums below this × Σ|terms| are round-off
constexpr double kContainedTolerance = 1e-9;  // area_A relative to A's surface area
constexpr int kLeafSize = 4;
constexpr int kTreeStack = 64;

std::string fmt(const Vec3& v) {
  std::ostringstream s;
  s.precision(17);
  s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return s.str();
}

std::string edgeName(int a, int b) {
  return std::to_string(a) + "-" + std::to_string(b);
}

// The column below triangle (p0, p1, p2), counter-clockwise seen from above (+d), down to
// h = base. Vertices 0-2 the top, 3-5 their projections on the base plane. Planes are exact
// rather than fitted: the top's normal from the cross product, the bottom -d, and the wall
// below edge (pi, pj) has normal (pj - pi) × d through the edge's midpoint, so the wall that
// two neighbouring columns share has bitwise opposite (or equal) planes in both.
ConvexPolyhedron makeColumn(const Vec3 p[3], const Vec3& d, double base) {
  ConvexPolyhedron P;
  P.vertices.resize(6);
  for (int i = 0; i < 3; ++i) {
    P.vertices[i] = p[i];
    P.vertices[3 + i] = p[i] - (d.dot(p[i]) - base) * d;
  }
  P.faceVertices = {0, 1, 2, 3, 5, 4, 0, 3, 4, 1, 1, 4, 5, 2, 2, 5, 3, 0};
  P.faceStart = {0, 3, 6, 10, 14, 18};
  P.planes.resize(5);
  const Vec3 nTop = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
  P.planes[0] = {nTop, nTop.dot((p[0] + p[1] + p[2]) / 3.0)};
  P.planes[1] = {-d, -base};
  for (int i = 0; i < 3; ++i) {
    const Vec3& a = p[i];
    const Vec3& b = p[(i + 1) % 3];
    const Vec3 n = (b - a).cross(d).normalized();
    P.planes[2 + i] = {n, n.dot(0.5 * (a + b))};
  }
  computeDerivedData(P);  // no relative volume check: a tall thin column is a valid prism
  return P;
}

// 2D triangles' interiors overlap by more than tol: no edge normal of either separates them.
bool footprintsOverlap(const Vec2 a[3], const Vec2 b[3], double tol) {
  auto separates = [&](const Vec2* t) {
    for (int i = 0; i < 3; ++i) {
      const Vec2 e = t[(i + 1) % 3] - t[i];
      const double len = e.norm();
      if (!(len > 0)) continue;
      const Vec2 n(e.y() / len, -e.x() / len);
      double aLo = 1e300, aHi = -1e300, bLo = 1e300, bHi = -1e300;
      for (int k = 0; k < 3; ++k) {
        aLo = std::min(aLo, n.dot(a[k]));
        aHi = std::max(aHi, n.dot(a[k]));
        bLo = std::min(bLo, n.dot(b[k]));
        bHi = std::max(bHi, n.dot(b[k]));
      }
      if (aHi <= bLo + tol || bHi <= aLo + tol) return true;
    }
    return false;
  };
  return !separates(a) && !separates(b);
}

bool boxesMeet(const Vec2& lo1, const Vec2& hi1, const Vec2& lo2, const Vec2& hi2) {
  return lo1.x() <= hi2.x() && lo2.x() <= hi1.x() && lo1.y() <= hi2.y() && lo2.y() <= hi1.y();
}

// Median-split tree over the columns' footprints; reorders the columns into leaf order.
void buildTree(MeshSolid& M) {
  const int n = static_cast<int>(M.columns.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::vector<Vec2> centre(n);
  for (int i = 0; i < n; ++i) centre[i] = 0.5 * (M.columns[i].lo + M.columns[i].hi);
  M.nodes.clear();
  M.nodes.emplace_back();
  struct Task {
    int node, begin, end;
  };
  std::vector<Task> tasks = {{0, 0, n}};
  while (!tasks.empty()) {
    const Task t = tasks.back();
    tasks.pop_back();
    MeshTreeNode node;
    node.lo = Vec2::Constant(1e300);
    node.hi = Vec2::Constant(-1e300);
    node.top = -1e300;
    Vec2 cLo = node.lo, cHi = node.hi;
    for (int i = t.begin; i < t.end; ++i) {
      const MeshColumn& c = M.columns[order[i]];
      node.lo = node.lo.cwiseMin(c.lo);
      node.hi = node.hi.cwiseMax(c.hi);
      node.top = std::max(node.top, c.top);
      cLo = cLo.cwiseMin(centre[order[i]]);
      cHi = cHi.cwiseMax(centre[order[i]]);
    }
    if (t.end - t.begin <= kLeafSize) {
      node.first = t.begin;
      node.count = t.end - t.begin;
    } else {
      const int axis = (cHi.x() - cLo.x()) >= (cHi.y() - cLo.y()) ? 0 : 1;
      const int mid = (t.begin + t.end) / 2;
      std::nth_element(order.begin() + t.begin, order.begin() + mid, order.begin() + t.end,
                       [&](int a, int b) { return centre[a][axis] < centre[b][axis]; });
      node.first = static_cast<int>(M.nodes.size());
      node.count = 0;
      M.nodes.emplace_back();
      M.nodes.emplace_back();
      tasks.push_back({node.first, t.begin, mid});
      tasks.push_back({node.first + 1, mid, t.end});
    }
    M.nodes[t.node] = node;
  }
  std::vector<MeshColumn> sorted;
  sorted.reserve(n);
  for (int i : order) sorted.push_back(std::move(M.columns[i]));
  M.columns = std::move(sorted);
}

// Calls visit(column index) for every column whose footprint meets [lo, hi] and whose top
// lies above `floor`. Fixed stack: a median-split tree over n columns is at most
// ceil(log2(n)) + 1 deep, and the walk holds at most one pending sibling per level.
template <class Visit>
void walkTree(const MeshSolid& M, const Vec2& lo, const Vec2& hi, double floor, Visit visit) {
  if (M.nodes.empty()) return;
  int stack[kTreeStack];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const MeshTreeNode& node = M.nodes[stack[--top]];
    if (!(node.top > floor) || !boxesMeet(node.lo, node.hi, lo, hi)) continue;
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const MeshColumn& c = M.columns[i];
        if (c.top > floor && boxesMeet(c.lo, c.hi, lo, hi)) visit(i);
      }
    } else if (top + 2 <= kTreeStack) {
      stack[top++] = node.first;
      stack[top++] = node.first + 1;
    }
  }
}

// The first boundary, non-manifold or inconsistently oriented edge, as an error text, and
// whether the mesh has boundary edges at all.
struct EdgeReport {
  bool open = false;
  std::string firstBoundary;  // "a-b" of the first boundary edge
  std::string problem;        // non-manifold or orientation problem, empty when none
};

EdgeReport checkEdges(const TriangleMesh& mesh) {
  struct HalfEdge {
    int lo, hi, tri;
    bool forward;  // lo -> hi in the triangle's order
  };
  std::vector<HalfEdge> edges;
  edges.reserve(3 * mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (int i = 0; i < 3; ++i) {
      const int a = tri[i], b = tri[(i + 1) % 3];
      edges.push_back({std::min(a, b), std::max(a, b), static_cast<int>(t), a < b});
    }
  }
  std::stable_sort(edges.begin(), edges.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.lo < y.lo || (x.lo == y.lo && x.hi < y.hi);
  });
  EdgeReport r;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
    const HalfEdge& e = edges[i];
    const size_t count = j - i;
    if (count == 1 && !r.open) {
      r.open = true;
      const int a = e.forward ? e.lo : e.hi, b = e.forward ? e.hi : e.lo;
      r.firstBoundary = edgeName(a, b) + " (triangle " + std::to_string(e.tri) + ")";
    }
    if (count > 2 && r.problem.empty()) {
      std::string tris;
      for (size_t k = i; k < j; ++k) tris += (k > i ? ", " : "") + std::to_string(edges[k].tri);
      r.problem = "non-manifold: edge " + edgeName(e.lo, e.hi) + " is used by " +
                  std::to_string(count) + " triangles (" + tris + ")";
    }
    if (count == 2 && edges[i].forward == edges[i + 1].forward && r.problem.empty()) {
      const int a = e.forward ? e.lo : e.hi, b = e.forward ? e.hi : e.lo;
      r.problem = "non-manifold: edge " + std::to_string(a) + "->" + std::to_string(b) +
                  " is used twice in the same direction (triangles " +
                  std::to_string(edges[i].tri) + " and " + std::to_string(edges[i + 1].tri) +
                  "): inconsistent orientation";
    }
    i = j;
  }
  return r;
}

}  // namespace

MeshSolidDef defaultMeshSolidDef() {
  return MeshSolidDef{};
}

double enclosedVolume(const TriangleMesh& mesh) {
  // Divergence theorem: V = Σ a·(b × c) / 6, taken about the first vertex for precision.
  // Regression: an index out of range read past the vertices.
  const long long nv = static_cast<long long>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (const int k : mesh.triangles[i]) {
      if (k < 0 || k >= nv) {
        throw InvalidInput("enclosedVolume: triangle " + std::to_string(i) + " has vertex index " +
                           std::to_string(k) + ", outside [0, " + std::to_string(nv) + ")");
      }
    }
  }
  if (mesh.vertices.empty()) return 0.0;
  const Vec3 o = mesh.vertices[0];
  double V = 0;
  for (const auto& t : mesh.triangles) {
    V += (mesh.vertices[t[0]] - o).dot((mesh.vertices[t[1]] - o).cross(mesh.vertices[t[2]] - o));
  }
  return V / 6.0;
}

TriangleMesh weldVertices(const TriangleMesh& mesh, double tolerance) {
  // Sort by x, then merge each vertex into the first earlier one within the tolerance (a sweep
  // over the window of x within it).
  const int n = static_cast<int>(mesh.vertices.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const Vec3 &p = mesh.vertices[a], &q = mesh.vertices[b];
    return p.x() < q.x() ||
           (p.x() == q.x() && (p.y() < q.y() || (p.y() == q.y() && p.z() < q.z())));
  });
  std::vector<int> rep(n, -1);
  TriangleMesh out;
  for (int k = 0; k < n; ++k) {
    const int i = order[k];
    const Vec3& p = mesh.vertices[i];
    for (int m = k - 1; m >= 0; --m) {
      const int j = order[m];
      if (p.x() - mesh.vertices[j].x() > tolerance) break;
      if ((p - mesh.vertices[j]).cwiseAbs().maxCoeff() <= tolerance) {
        rep[i] = rep[j];
        break;
      }
    }
    if (rep[i] < 0) {
      rep[i] = static_cast<int>(out.vertices.size());
      out.vertices.push_back(p);
    }
  }
  for (const auto& t : mesh.triangles) {
    bool inRange = true;
    for (int v : t) inRange = inRange && v >= 0 && v < n;
    if (!inRange) {
      out.triangles.push_back(t);  // left for makeMeshSolid to report
      continue;
    }
    const std::array<int, 3> w = {rep[t[0]], rep[t[1]], rep[t[2]]};
    if (w[0] != w[1] && w[1] != w[2] && w[2] != w[0]) out.triangles.push_back(w);
  }
  return out;
}

MeshSolid makeMeshSolid(const TriangleMesh& mesh, const MeshSolidDef& def,
                        const std::string& what) {
  // Definition.
  // up need not be unit: scaled by its largest coordinate first, so that neither 1e300 nor
  // 1e-170 loses it (regression: the one normalised to 0, the other was called zero).
  const double upMax = def.up.allFinite() ? def.up.cwiseAbs().maxCoeff() : 0.0;
  if (!(upMax > 0)) {
    throw InvalidInput(what + ": def.up must be a finite non-zero vector, got " + fmt(def.up));
  }
  const Vec3 up = (def.up / upMax).normalized();
  if (!std::isfinite(def.heightFieldDepth) || def.heightFieldDepth < 0 ||
      def.heightFieldDepth > kMaxLength) {
    throw InvalidInput(what + ": def.heightFieldDepth must be finite, >= 0 and at most 1e50, got " +
                       std::to_string(def.heightFieldDepth));
  }
  if (!std::isfinite(def.verticalTolerance) || def.verticalTolerance < 0 ||
      def.verticalTolerance >= 1) {
    throw InvalidInput(what + ": def.verticalTolerance must lie in [0, 1)");
  }
  if (mesh.triangles.empty()) throw InvalidInput(what + ": too few triangles: the mesh has none");
  // Indices and coordinates.
  const int nv = static_cast<int>(mesh.vertices.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int v : mesh.triangles[t]) {
      if (v < 0 || v >= nv) {
        throw InvalidInput(what + ": triangle " + std::to_string(t) + " names vertex " +
                           std::to_string(v) + ", out of range (" + std::to_string(nv) +
                           " vertices)");
      }
    }
  }
  for (int i = 0; i < nv; ++i) {
    if (!mesh.vertices[i].allFinite() || mesh.vertices[i].cwiseAbs().maxCoeff() > 1e50) {
      throw InvalidInput(what + ": vertex " + std::to_string(i) +
                         " has non-finite coordinates (or beyond 1e50): " + fmt(mesh.vertices[i]));
    }
  }
  // Zero-area triangles: collinear or coincident vertices.
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Vec3 &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]], &c = mesh.vertices[tri[2]];
    const double longest =
        std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    if (!((b - a).cross(c - a).norm() > kZeroAreaTolerance * longest)) {
      throw InvalidInput(what + ": zero-area triangle " + std::to_string(t) + " (vertices " +
                         std::to_string(tri[0]) + ", " + std::to_string(tri[1]) + ", " +
                         std::to_string(tri[2]) + ")");
    }
  }
  // Edges: manifold and consistently oriented; boundary edges make the mesh open.
  const EdgeReport edges = checkEdges(mesh);
  if (!edges.problem.empty()) throw InvalidInput(what + ": " + edges.problem);

  MeshSolid M;
  M.vertices = mesh.vertices;
  M.triangles = mesh.triangles;
  M.up = up;
  const Vec3& d = M.up;
  const Vec3 seed = std::abs(d.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  M.e1 = (seed - d * d.dot(seed)).normalized();
  M.e2 = d.cross(M.e1);
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  double hMin = 1e300, hMax = -1e300;
  Vec2 fLo = Vec2::Constant(1e300), fHi = Vec2::Constant(-1e300);
  for (const auto& tri : mesh.triangles) {
    for (int v : tri) {
      const Vec3& p = mesh.vertices[v];
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      hMin = std::min(hMin, d.dot(p));
      hMax = std::max(hMax, d.dot(p));
      const Vec2 f(M.e1.dot(p), M.e2.dot(p));
      fLo = fLo.cwiseMin(f);
      fHi = fHi.cwiseMax(f);
    }
  }
  const double diag = (hi - lo).norm();
  auto normalUp = [&](const std::array<int, 3>& t) {
    const Vec3 &a = M.vertices[t[0]], &b = M.vertices[t[1]], &c = M.vertices[t[2]];
    return (b - a).cross(c - a).normalized().dot(d);
  };
  auto flipAll = [&]() {
    for (auto& t : M.triangles) std::swap(t[1], t[2]);
    M.flipped = true;
  };

  if (!edges.open) {
    // Closed: at least a tetrahedron, enclosing a volume, outward.
    M.kind = MeshSolidKind::Closed;
    if (mesh.triangles.size() < 4) {
      throw InvalidInput(what + ": too few triangles for a closed surface: " +
                         std::to_string(mesh.triangles.size()) + " (at least 4)");
    }
    const double V = enclosedVolume(mesh);
    if (!(std::abs(V) > kNoVolumeTolerance * diag * diag * diag)) {
      throw InvalidInput(what + ": the closed surface encloses no volume");
    }
    if (V < 0) {
      if (!def.flipInsideOut) {
        throw InvalidInput(what + ": inside out: the closed surface has negative volume " +
                           std::to_string(V) + " (def.flipInsideOut is false)");
      }
      flipAll();
    }
    M.base = hMin - kClosedBaseMargin * diag;
  } else {
    // Open: a height field along up, or an error naming the first boundary edge.
    const std::string openText = what + ": open: boundary edge " + edges.firstBoundary;
    if (!def.allowHeightField) throw InvalidInput(openText + " (height fields not allowed by def)");
    M.kind = MeshSolidKind::HeightField;
    int down = 0;
    for (const auto& t : M.triangles) down += normalUp(t) < 0 ? 1 : 0;
    if (down == static_cast<int>(M.triangles.size()) && def.flipInsideOut) flipAll();
    for (size_t t = 0; t < M.triangles.size(); ++t) {
      const double c = normalUp(M.triangles[t]);
      if (!(c > def.verticalTolerance)) {
        std::ostringstream s;
        s << openText << ", and not a height field along up " << fmt(d) << ": triangle " << t
          << (c < 0 ? " faces down" : " is vertical") << " (n·up = " << c << ")";
        throw InvalidInput(s.str());
      }
    }
    // A region far deeper than the field is wide makes columns whose size (and with it the
    // kernels' tolerance, kPlaneTolerance times the size) swamps small bodies' contacts.
    // Regression: at a depth of 1e12 a 0.1 box sunk 0.05 into a unit field had no overlap.
    const double extent = std::max(hMax - hMin, (fHi - fLo).norm());
    if (def.heightFieldDepth > 1e3 * extent) {
      throw InvalidInput(what + ": def.heightFieldDepth " + std::to_string(def.heightFieldDepth) +
                         " is more than 1000 times the height field's extent " +
                         std::to_string(extent) +
                         " (the kernels' tolerance grows with the columns' size)");
    }
    const double depth = def.heightFieldDepth > 0 ? def.heightFieldDepth
                                                  : std::max(hMax - hMin, 0.1 * (fHi - fLo).norm());
    M.base = hMin - depth;
  }

  // Columns: every triangle that is not vertical (edge case 4).
  for (size_t t = 0; t < M.triangles.size(); ++t) {
    const auto& tri = M.triangles[t];
    const double c = normalUp(tri);
    MeshColumn col;
    col.triangle = static_cast<int>(t);
    // Counter-clockwise seen from above: the mesh order when the triangle faces up.
    const Vec3 p[3] = {M.vertices[tri[0]], M.vertices[c > 0 ? tri[1] : tri[2]],
                       M.vertices[c > 0 ? tri[2] : tri[1]]};
    if (!(std::abs(c) >= def.verticalTolerance) || c == 0.0) {
      // Vertical: no column (sign 0), kept in the tree for area_B alone.
      ++M.skippedVertical;
      col.sign = 0.0;
    } else {
      col.sign = c > 0 ? 1.0 : -1.0;
      col.prism = makeColumn(p, d, M.base);
    }
    col.top = std::max({d.dot(p[0]), d.dot(p[1]), d.dot(p[2])});
    col.lo = Vec2::Constant(1e300);
    col.hi = Vec2::Constant(-1e300);
    for (const Vec3& q : p) {
      const Vec2 f(M.e1.dot(q), M.e2.dot(q));
      col.lo = col.lo.cwiseMin(f);
      col.hi = col.hi.cwiseMax(f);
    }
    M.columns.push_back(std::move(col));
  }
  if (M.skippedVertical == static_cast<int>(M.columns.size())) {
    throw InvalidInput(what + ": every triangle is vertical along up " + fmt(d));
  }
  buildTree(M);

  // A height field is single-valued: no two footprints overlap.
  if (M.kind == MeshSolidKind::HeightField) {
    const double tol = kFootprintTolerance * diag;
    auto footprint = [&](int i, Vec2 out[3]) {
      const auto& tri = M.triangles[M.columns[i].triangle];
      for (int k = 0; k < 3; ++k)
        out[k] = Vec2(M.e1.dot(M.vertices[tri[k]]), M.e2.dot(M.vertices[tri[k]]));
    };
    for (int i = 0; i < static_cast<int>(M.columns.size()); ++i) {
      Vec2 a[3];
      footprint(i, a);
      walkTree(M, M.columns[i].lo, M.columns[i].hi, -1e300, [&](int j) {
        if (j <= i) return;
        Vec2 b[3];
        footprint(j, b);
        if (footprintsOverlap(a, b, tol)) {
          throw InvalidInput(what + ": not a height field along up " + fmt(d) +
                             ": the footprints of triangles " +
                             std::to_string(M.columns[i].triangle) + " and " +
                             std::to_string(M.columns[j].triangle) +
                             " overlap (the surface is not single-valued)");
        }
      });
    }
  }

  // Mass properties and bounds from the signed columns.
  double V = 0;
  Vec3 first = Vec3::Zero();
  Vec3 bLo = Vec3::Constant(1e300), bHi = Vec3::Constant(-1e300);
  for (const MeshColumn& c : M.columns) {
    if (c.sign == 0.0) continue;
    V += c.sign * c.prism.volume;
    first += c.sign * c.prism.volume * c.prism.centroid;
    for (const Vec3& p : c.prism.vertices) {
      bLo = bLo.cwiseMin(p);
      bHi = bHi.cwiseMax(p);
    }
  }
  M.volume = V;
  M.centroid = first / V;
  if (M.kind == MeshSolidKind::Closed) {
    M.boxLo = lo;  // the columns below the surface hold no solid
    M.boxHi = hi;
  } else {
    M.boxLo = bLo;
    M.boxHi = bHi;
  }
  return M;
}

namespace {

// A's bounding box posed in M: its centre and half extent along a unit axis u of M.
struct ShadowBox {
  Vec3 centre;
  Mat3 R;
  Vec3 h;
  double radius(const Vec3& u) const { return (R.transpose() * u).cwiseAbs().dot(h); }
};

// Area of triangle t of M inside A (t's vertices mapped into A's frame, clipped by A's planes).
double triangleAreaInside(const ConvexPolyhedron& A, const MeshSolid& M, int t, const Pose3& X_AM) {
  constexpr int kCap = 3 + kMaxPolyhedronFaces + 1;
  Vec3 bufA[kCap], bufB[kCap];
  Vec3* cur = bufA;
  Vec3* next = bufB;
  for (int k = 0; k < 3; ++k) cur[k] = X_AM * M.vertices[M.triangles[t][k]];
  int n = 3;
  for (int f = 0; f < A.numFaces() && n >= 3; ++f) {
    const Plane3& pl = A.planes[f];
    int m = 0;
    Vec3 prev = cur[n - 1];
    double dPrev = pl.signedDistance(prev);
    for (int i = 0; i < n; ++i) {
      const double dCur = pl.signedDistance(cur[i]);
      if ((dCur <= 0) != (dPrev <= 0))
        next[m++] = prev + (dPrev / (dPrev - dCur)) * (cur[i] - prev);
      if (dCur <= 0) next[m++] = cur[i];
      prev = cur[i];
      dPrev = dCur;
    }
    n = m;
    std::swap(cur, next);
  }
  double twice = 0;
  for (int i = 1; i + 1 < n; ++i) twice += (cur[i] - cur[0]).cross(cur[i + 1] - cur[0]).norm();
  return 0.5 * twice;
}

double surfaceArea(const ConvexPolyhedron& A) {
  double twice = 0;
  for (int f = 0; f < A.numFaces(); ++f) {
    const int* idx = A.face(f);
    const Vec3& o = A.vertices[idx[0]];
    for (int i = 1; i + 1 < A.faceSize(f); ++i) {
      twice += A.planes[f].n.dot((A.vertices[idx[i]] - o).cross(A.vertices[idx[i + 1]] - o));
    }
  }
  return 0.5 * twice;
}

// A's footprint box and lowest height in M, or false when A's box misses M's box.
bool shadowOf(const ConvexPolyhedron& A, const MeshSolid& M, const Pose3& X_MA, Vec2& lo, Vec2& hi,
              double& floor) {
  const ShadowBox box{X_MA * A.boundingCenter, X_MA.R, A.boxHalfExtents};
  for (int k = 0; k < 3; ++k) {
    const double r = std::min(box.radius(Vec3::Unit(k)), A.boundingRadius);
    if (box.centre[k] - r >= M.boxHi[k] || box.centre[k] + r <= M.boxLo[k]) return false;
  }
  const double r1 = std::min(box.radius(M.e1), A.boundingRadius);
  const double r2 = std::min(box.radius(M.e2), A.boundingRadius);
  const double rd = std::min(box.radius(M.up), A.boundingRadius);
  const Vec2 c(M.e1.dot(box.centre), M.e2.dot(box.centre));
  lo = c - Vec2(r1, r2);
  hi = c + Vec2(r1, r2);
  floor = M.up.dot(box.centre) - rd;
  return true;
}

}  // namespace

bool provablySeparatedMesh3(const ConvexPolyhedron& A, const MeshSolid& M, const Pose3& X_MA) {
  Vec2 lo, hi;
  double floor;
  if (!shadowOf(A, M, X_MA, lo, hi, floor)) return true;
  bool any = false;
  walkTree(M, lo, hi, floor, [&](int) { any = true; });
  return !any;
}

Overlap3 computeOverlapMesh3(const ConvexPolyhedron& A, const MeshSolid& M, const Pose3& X_MA,
                             const OverlapQuery3& query, MeshQueryStats* stats) {
  Overlap3 out;
  Vec2 lo, hi;
  double floor;
  if (!shadowOf(A, M, X_MA, lo, hi, floor)) return out;
  const Pose3 X_AM = X_MA.inverse();

  // Signed sums over the columns that meet A (mesh_solid.h); the first moment relative to A's
  // centroid keeps shallow overlaps precise.
  double V = 0, Vabs = 0, areaA = 0, areaB = 0;
  Vec3 first = Vec3::Zero(), SA = Vec3::Zero(), SB = Vec3::Zero(), MA = Vec3::Zero(),
       MB = Vec3::Zero();
  int tested = 0, hits = 0;
  walkTree(M, lo, hi, floor, [&](int i) {
    const MeshColumn& c = M.columns[i];
    if (c.sign == 0.0) {
      // A vertical triangle: no column, only its area inside A.
      areaB += triangleAreaInside(A, M, c.triangle, X_AM);
      return;
    }
    ++tested;
    const Overlap3 o = computeOverlap3(A, c.prism, X_AM, query);
    if (!o.overlapping) return;
    ++hits;
    const double s = c.sign;
    V += s * o.volume;
    Vabs += o.volume;
    first += (s * o.volume) * (o.p_AC_A - A.centroid);
    SA += s * o.S_A;
    SB += s * o.S_B;
    MA += s * o.M_A;
    MB += s * o.M_B;
    areaA += s * o.area_A;
    areaB += triangleAreaInside(A, M, c.triangle, X_AM);
  });
  if (stats) {
    stats->columnsTested = tested;
    stats->columnsOverlapping = hits;
  }
  if (hits == 0) return out;

  if (query.volume) {
    // Edge case 1: touching, or a sum that is round-off.
    if (!(V > kTouchingVolume * A.volume) || !(V > kCancellation * Vabs)) return out;
    out.volume = V;
    out.p_AC_A = A.centroid + first / V;
    // Edge case 3: A inside M, or M inside A.
    const double total = surfaceArea(A);
    // (A's surface all inside M, or the area vector nothing but round-off: a corner that
    // has just touched has little surface inside M, but an area vector of its own size.)
    out.contained = areaA >= (1 - kContainedTolerance) * total ||
                    SB.norm() <= kContainedTolerance * std::max(std::abs(areaA), areaB);
  } else {
    // Edge case 5: overlapping when mesh triangles lie inside A.
    if (!(areaB > kTouchingVolume * A.size * A.size)) return out;
  }
  out.overlapping = true;
  out.area_A = std::max(areaA, 0.0);
  out.area_B = areaB;
  if (!out.contained) {
    out.S_A = SA;
    out.S_B = SB;
    out.M_A = MA;
    out.M_B = MB;
  }
  return out;
}

// A sphere against M: the same signed column sums with the exact sphere-polyhedron kernel
// (sphere.h) per prism. The sphere's normals pass through its centre, so both moments vanish
// about it; its bounds are the cube around it.
Overlap3 computeOverlapSphereMesh3(double R, const MeshSolid& M, const Pose3& X_MA) {
  Overlap3 out;
  const Vec3& c = X_MA.p;
  for (int k = 0; k < 3; ++k)
    if (c[k] - R >= M.boxHi[k] || c[k] + R <= M.boxLo[k]) return out;
  const Vec2 mid(M.e1.dot(c), M.e2.dot(c));
  const Vec2 lo = mid - Vec2(R, R), hi = mid + Vec2(R, R);
  const double floor = M.up.dot(c) - R;
  double V = 0, Vabs = 0, areaA = 0;
  Vec3 first = Vec3::Zero(), S_mesh = Vec3::Zero();
  int hits = 0;
  walkTree(M, lo, hi, floor, [&](int i) {
    const MeshColumn& col = M.columns[i];
    if (col.sign == 0.0) return;
    const Overlap3 o = computeOverlapPolyhedronSphere(col.prism, R, c);
    if (!o.overlapping) return;
    ++hits;
    const double s = col.sign;
    V += s * o.volume;
    Vabs += o.volume;
    first += (s * o.volume) * (o.p_AC_A - c);
    S_mesh += s * o.S_A;
    areaA += s * o.area_B;
  });
  const double ball = 4.0 / 3.0 * 3.14159265358979323846 * R * R * R;
  if (hits == 0 || !(V > kTouchingVolume * ball) || !(V > kCancellation * Vabs)) return out;
  const Mat3 R_AM = X_MA.R.transpose();
  out.overlapping = true;
  out.volume = V;
  out.p_AC_A = R_AM * (first / V);
  out.area_A = std::max(areaA, 0.0);
  out.area_B = S_mesh.norm();
  // Edge case 3: the sphere wholly inside M (no mesh surface inside it).
  if (S_mesh.norm() <= kContainedTolerance * std::max(out.area_A, 1e-300) || V >= (1 - 1e-12) * ball) {
    out.contained = true;
    return out;
  }
  out.S_B = R_AM * S_mesh;
  out.S_A = -out.S_B;
  return out;
}

}  // namespace bullet_ext
