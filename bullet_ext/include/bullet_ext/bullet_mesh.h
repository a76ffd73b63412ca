// Bullet's concave shapes as mesh solids (mesh_solid.h), and convex decomposition of closed
// meshes with Bullet's HACD.
//
// Shapes are read in their local frame with their local scaling applied; the MeshSolid is in
// that frame, so a body's world transform is X_WM. Triangles are read as positions and their
// exactly equal vertices welded (btTriangleMesh stores shared vertices once per triangle
// unless asked otherwise).
//   - A triangle mesh (btStridingMeshInterface: btTriangleMesh, btTriangleIndexVertexArray;
//     or a btBvhTriangleMeshShape's) that is closed gives the solid it encloses; an open one
//     whose triangles all face up along def.up gives a height field; anything else throws
//     makeMeshSolid's InvalidInput.
//   - A btHeightfieldTerrainShape gives the region below its surface, with def.up replaced
//     by the shape's up axis. Its local origin is the centre of the AABB of the height data
//     (Bullet shifts the grid so), and its triangles are read through processAllTriangles;
//     triangles facing down along the up axis (Bullet's winding) are reversed.
//
// Convex decomposition (decomposeConvex). HACD clusters the mesh's triangles and returns the
// convex hull of each cluster. Pieces are hulls of surface patches, so neighbouring pieces
// generally overlap each other and bulge past the mesh where a patch is not quite convex.
// Used as the children of one compound body, two pieces that overlap both meet a third body
// there and their overlaps with it add: the shared region counts twice (and the force with
// it). decomposeConvex measures both effects: piecesVolume against meshVolume (bulge plus
// double cover) and pairwiseOverlap = Σ_{i<j} vol(P_i ∩ P_j) (double cover alone, exact from
// computeOverlap3). Use a decomposition only when pairwiseOverlap is small for the contacts
// the scene needs; for static non-convex bodies use the MeshSolid instead, which has no double
// counting at all. docs/meshes.md has the measured numbers.
#pragma once

#include <bullet_ext/mesh_solid.h>

class btStridingMeshInterface;
class btBvhTriangleMeshShape;
class btHeightfieldTerrainShape;

namespace bullet_ext {

// The triangles of a Bullet mesh interface (its scaling applied, exact duplicates welded).
TriangleMesh triangleMeshFromBullet(const btStridingMeshInterface& mesh);

// Mesh solids of Bullet's concave shapes; `what` names the shape in error messages.
MeshSolid makeMeshSolid(const btStridingMeshInterface& mesh,
                        const MeshSolidDef& def = defaultMeshSolidDef(),
                        const std::string& what = "triangle mesh");
MeshSolid makeMeshSolid(const btBvhTriangleMeshShape& shape,
                        const MeshSolidDef& def = defaultMeshSolidDef(),
                        const std::string& what = "btBvhTriangleMeshShape");
// def.up is ignored: the shape's up axis is used.
MeshSolid makeMeshSolid(const btHeightfieldTerrainShape& shape,
                        const MeshSolidDef& def = defaultMeshSolidDef(),
                        const std::string& what = "btHeightfieldTerrainShape");

struct ConvexDecompositionDef {
  // Largest concavity a cluster may have, as a fraction of the mesh's bounding-box diagonal
  // (HACD measures it as the distance from the cluster's surface to its hull). Smaller gives
  // more, tighter pieces.
  double concavity = 0.01;
  int minPieces = 1;             // HACD stops merging at this many clusters
  int maxVerticesPerPiece = 64;  // hull vertices kept per piece (at most kMaxPolyhedronVertices)
  double compacityWeight = 0.1;  // HACD's alpha: favours compact clusters
  double volumeWeight = 0.0;     // HACD's beta
};
ConvexDecompositionDef defaultConvexDecompositionDef();

struct ConvexDecomposition {
  std::vector<ConvexPolyhedron> pieces;  // in the mesh's frame
  double meshVolume = 0.0;               // enclosed by the input
  double piecesVolume = 0.0;             // Σ vol(P_i)
  double pairwiseOverlap = 0.0;  // Σ_{i<j} vol(P_i ∩ P_j): what a third body counts twice
};

// Convex pieces of a closed mesh (validated by makeMeshSolid first). Throws InvalidInput for
// a bad mesh or def, or when HACD fails.
ConvexDecomposition decomposeConvex(
    const TriangleMesh& mesh, const ConvexDecompositionDef& def = defaultConvexDecompositionDef(),
    const std::string& what = "mesh");

}  // namespace bullet_ext
