// Convex polyhedra in their own body frame: the 3D shape the overlap kernel reads.
//
// A ConvexPolyhedron is built once, validated, and then only read. Building allocates;
// the kernels never do. Faces are maximal: coplanar facets of the input are merged, so
// every face has its own plane and a face's vertices are listed counter-clockwise seen
// from outside.
//
// Preconditions of the builders (each violation throws InvalidInput naming the input):
//   1. every coordinate is finite, |x| ≤ 1e50, and the extent is at least 1e-50 (volumes are
//      cubes of sizes; the tests cover sizes 1e-3 to 1e3 and positions up to 1e4);
//   2. the points span a volume: at least 4 points, not all coplanar (relative
//      tolerance 1e-9 of the size);
//   3. the hull has at most kMaxPolyhedronVertices vertices, kMaxPolyhedronFaces faces
//      and kMaxFaceVertices vertices per face (the kernels' fixed scratch is sized by
//      these limits, see overlap3d.h).
// Besides the mass properties, the builders store per-face bounding spheres: the overlap
// kernel uses them to touch only the faces near the contact.
#pragma once

#include <bullet_ext/math.h>

#include <limits>
#include <vector>

namespace bullet_ext {

// Capacity limits, large enough for tessellated smooth shapes. The overlap kernel keeps small
// shapes' scratch on the stack and large shapes' in one fixed per-thread buffer sized by these
// limits (a clipped face holds at most kMaxFaceVertices + kMaxPolyhedronFaces vertices).
inline constexpr int kMaxPolyhedronVertices = 2048;
inline constexpr int kMaxPolyhedronFaces = 1024;
inline constexpr int kMaxFaceVertices = 256;

// A face plane: points x of the face satisfy n·x = d; n is the outward unit normal.
struct Plane3 {
  Vec3 n = Vec3::UnitZ();
  double d = 0.0;
  double signedDistance(const Vec3& x) const { return n.dot(x) - d; }
};

struct ConvexPolyhedron {
  std::vector<Vec3> vertices;     // body frame
  std::vector<Plane3> planes;     // one per face
  std::vector<int> faceStart;     // face f uses faceVertices[faceStart[f] .. faceStart[f+1])
  std::vector<int> faceVertices;  // vertex indices, counter-clockwise about the outward normal

  double volume = 0.0;
  Vec3 centroid = Vec3::Zero();      // of the solid
  Vec3 boundingCenter = Vec3::Zero();  // also the centre of the vertices' bounding box
  Vec3 boxHalfExtents = Vec3::Zero();  // half extents of that box, in the body frame
  double boundingRadius = 0.0;       // every vertex lies within this of boundingCenter
  double size = 0.0;                 // largest vertex distance from the centroid

  // Per-face bounds (body frame): every vertex of face f lies within faceRadius[f] of
  // faceCenter[f], the centre of that face's vertex bounding box, whose half extents are
  // faceHalfExtents[f]. The overlap kernel reads them for bodies of more than 64 faces; code
  // that fills a ConvexPolyhedron itself must set them (computeDerivedData).
  std::vector<Vec3> faceCenter;
  std::vector<double> faceRadius;
  std::vector<Vec3> faceHalfExtents;
  int maxFaceSize = 0;  // most vertices on one face
  // The largest distance of a face's vertex from its face's plane (computeDerivedData; until
  // then infinite). Merged hull faces can be off by up to the merge tolerance; the overlap
  // kernel takes one side of ∂O from closure, which puts the caps on the planes, only for
  // bodies whose faces are flat to its tolerance.
  double faceFlatness = std::numeric_limits<double>::infinity();
  // Made by makeBox: centred on the body origin, axis-aligned, vertex i at (±h) by the bits of
  // i (x, y, z), faces -x, +x, -y, +y, -z, +z in that order.
  bool isBox = false;
  // Right prisms (computeDerivedData): the body is a prism along prismAxes[k].axis when face
  // `top` (outward normal axis) and the face opposite it hold every vertex, project onto the
  // same points of the cap plane, and every other face is parallel to the axis (within 1e-12,
  // scaled by the coordinates' magnitude over the size). The cross-section is face top's
  // polygon (a corner listed twice once), and the caps lie at axis·x = lo and hi. Tessellated
  // cylinders have one axis, boxes three. The overlap kernel reads them for crossed prisms,
  // with the section's vertices in the cap plane's basis (p1, p2, axis right-handed) stored
  // coordinate-wise: vertex i of face top is sectionX[i] p1 + sectionY[i] p2 + (axis·v) axis;
  // edgeLength[i] is the length of its edge from vertex i to vertex i + 1. Every section vertex
  // lies within sectionRadius of sectionCenter (a point of the cap plane through the origin).
  struct PrismAxis {
    Vec3 axis = Vec3::UnitZ();
    Vec3 p1 = Vec3::UnitX(), p2 = Vec3::UnitY();
    int top = 0;
    double lo = 0.0, hi = 0.0;
    std::vector<double> sectionX, sectionY, edgeLength;
    Vec3 sectionCenter = Vec3::Zero();
    double sectionRadius = 0.0;
  };
  int numPrismAxes = 0;
  PrismAxis prismAxes[3];

  int numVertices() const { return static_cast<int>(vertices.size()); }
  int numFaces() const { return static_cast<int>(planes.size()); }
  int faceSize(int f) const { return faceStart[f + 1] - faceStart[f]; }
  const int* face(int f) const { return faceVertices.data() + faceStart[f]; }
};

// The derived data the kernels read, from the vertices, planes and faces: volume, centroid,
// bounding box and sphere, size and the per-face bounds. The builders below call it; code
// that fills a ConvexPolyhedron by hand must call it too (the kernels index the face
// bounds). It validates nothing: without volume, the centroid is the first vertex.
void computeDerivedData(ConvexPolyhedron& P);

// The convex hull of a point cloud (body frame). Coplanar facets are merged; interior and
// duplicate points are dropped. Throws InvalidInput; `what` names the input in messages.
ConvexPolyhedron makeConvexHull(const std::vector<Vec3>& points, const std::string& what = "hull");

// An axis-aligned box centred on the body origin. Half extents must be positive and finite.
ConvexPolyhedron makeBox(const Vec3& halfExtents, const std::string& what = "box");

// A polyhedron from explicit faces (each a list of vertex indices counter-clockwise about
// the outward normal). Checks convexity and closure; merges nothing.
ConvexPolyhedron makePolyhedronFromFaces(const std::vector<Vec3>& vertices,
                                         const std::vector<std::vector<int>>& faces,
                                         const std::string& what = "polyhedron");

}  // namespace bullet_ext
