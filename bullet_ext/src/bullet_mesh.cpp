// Bullet's concave shapes read as triangles, and HACD's convex decomposition (bullet_mesh.h).
#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <BulletCollision/CollisionShapes/btStridingMeshInterface.h>
#include <BulletCollision/CollisionShapes/btTriangleCallback.h>
#include <HACD/hacdHACD.h>
#include <bullet_ext/bullet_mesh.h>

#include <algorithm>

namespace bullet_ext {
namespace {

Vec3 toVec(const btVector3& v) {
  return {v.x(), v.y(), v.z()};
}

// Collects triangles as positions, three new vertices each (welded afterwards).
struct Collector : btInternalTriangleIndexCallback, btTriangleCallback {
  TriangleMesh mesh;
  void add(const btVector3* t) {
    const int k = static_cast<int>(mesh.vertices.size());
    for (int i = 0; i < 3; ++i) mesh.vertices.push_back(toVec(t[i]));
    mesh.triangles.push_back({k, k + 1, k + 2});
  }
  void internalProcessTriangleIndex(btVector3* t, int, int) override { add(t); }
  void processTriangle(btVector3* t, int, int) override { add(t); }
};

}  // namespace

TriangleMesh triangleMeshFromBullet(const btStridingMeshInterface& mesh) {
  // InternalProcessAllTriangles visits every triangle of every subpart with the scaling applied.
  Collector c;
  const btVector3 big(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT);
  mesh.InternalProcessAllTriangles(&c, -big, big);
  return weldVertices(c.mesh);
}

MeshSolid makeMeshSolid(const btStridingMeshInterface& mesh, const MeshSolidDef& def,
                        const std::string& what) {
  return makeMeshSolid(triangleMeshFromBullet(mesh), def, what);
}

MeshSolid makeMeshSolid(const btBvhTriangleMeshShape& shape, const MeshSolidDef& def,
                        const std::string& what) {
  // The shape's local scaling is its mesh interface's scaling.
  const btStridingMeshInterface* mesh = shape.getMeshInterface();
  if (!mesh) throw InvalidInput(what + ": the shape has no mesh interface");
  return makeMeshSolid(*mesh, def, what);
}

MeshSolid makeMeshSolid(const btHeightfieldTerrainShape& shape, const MeshSolidDef& def,
                        const std::string& what) {
  // Every triangle within the shape's own bounds (local frame, scaling and origin shift applied).
  btTransform identity;
  identity.setIdentity();
  btVector3 lo, hi;
  shape.getAabb(identity, lo, hi);
  const btVector3 pad = (hi - lo) * 0.01 + btVector3(1, 1, 1);
  Collector c;
  shape.processAllTriangles(&c, lo - pad, hi + pad);
  MeshSolidDef d = def;
  d.up = Vec3::Unit(shape.getUpAxis());
  d.flipInsideOut = true;  // Bullet's winding may face down: reversed as a whole
  d.allowHeightField = true;
  return makeMeshSolid(weldVertices(c.mesh), d, what);
}

ConvexDecompositionDef defaultConvexDecompositionDef() {
  return ConvexDecompositionDef{};
}

ConvexDecomposition decomposeConvex(const TriangleMesh& mesh, const ConvexDecompositionDef& def,
                                    const std::string& what) {
  // Inputs: the def, and a closed mesh (the solid's validation names any problem).
  if (!(def.concavity > 0) || !std::isfinite(def.concavity)) {
    throw InvalidInput(what + ": def.concavity must be positive and finite");
  }
  if (def.minPieces < 1) throw InvalidInput(what + ": def.minPieces must be at least 1");
  if (def.maxVerticesPerPiece < 4 || def.maxVerticesPerPiece > kMaxPolyhedronVertices) {
    throw InvalidInput(what + ": def.maxVerticesPerPiece must lie in [4, " +
                       std::to_string(kMaxPolyhedronVertices) + "]");
  }
  MeshSolidDef sd = defaultMeshSolidDef();
  sd.allowHeightField = false;
  const MeshSolid solid = makeMeshSolid(mesh, sd, what);

  // HACD on a copy (it normalises the points in place). With scale factor s it maps the
  // bounding-box diagonal to 2 s, so a concavity fraction c of the diagonal is 2 s c.
  constexpr double kScale = 1000.0;
  std::vector<HACD::Vec3<HACD::Real>> points;
  std::vector<HACD::Vec3<long>> tris;
  for (const Vec3& v : solid.vertices) points.emplace_back(v.x(), v.y(), v.z());
  for (const auto& t : solid.triangles) tris.emplace_back(t[0], t[1], t[2]);
  HACD::HACD hacd;
  hacd.SetPoints(points.data());
  hacd.SetNPoints(points.size());
  hacd.SetTriangles(tris.data());
  hacd.SetNTriangles(tris.size());
  hacd.SetScaleFactor(kScale);
  hacd.SetConcavity(2.0 * kScale * def.concavity);
  hacd.SetNClusters(static_cast<size_t>(def.minPieces));
  hacd.SetNVerticesPerCH(static_cast<size_t>(def.maxVerticesPerPiece));
  hacd.SetCompacityWeight(def.compacityWeight);
  hacd.SetVolumeWeight(def.volumeWeight);
  hacd.SetAddExtraDistPoints(true);
  hacd.SetAddNeighboursDistPoints(true);
  hacd.SetAddFacesPoints(true);
  if (!hacd.Compute()) throw InvalidInput(what + ": HACD failed to decompose the mesh");

  // Each cluster's hull as a ConvexPolyhedron.
  ConvexDecomposition out;
  out.meshVolume = solid.volume;
  for (size_t c = 0; c < hacd.GetNClusters(); ++c) {
    std::vector<HACD::Vec3<HACD::Real>> hp(hacd.GetNPointsCH(c));
    std::vector<HACD::Vec3<long>> ht(hacd.GetNTrianglesCH(c));
    if (hp.empty() || !hacd.GetCH(c, hp.data(), ht.data())) continue;
    std::vector<Vec3> pts;
    for (const auto& p : hp) pts.emplace_back(p.X(), p.Y(), p.Z());
    out.pieces.push_back(makeConvexHull(pts, what + " piece " + std::to_string(c)));
    out.piecesVolume += out.pieces.back().volume;
  }
  if (out.pieces.empty()) throw InvalidInput(what + ": HACD returned no pieces");
  // Double cover: pairwise overlaps of the pieces.
  for (size_t i = 0; i < out.pieces.size(); ++i) {
    for (size_t j = i + 1; j < out.pieces.size(); ++j) {
      out.pairwiseOverlap += computeOverlap3(out.pieces[i], out.pieces[j], Pose3()).volume;
    }
  }
  return out;
}

}  // namespace bullet_ext
