// Non-convex static bodies: the solid bounded by a triangle mesh, and its exact overlap with a
// convex polyhedron.
//
// Two kinds of mesh bound a solid M:
//   - closed: every edge is shared by exactly two triangles, traversed in opposite directions
//     (consistently oriented, edge-manifold). M is the region the surface encloses; the
//     triangles' outward normals follow the right-hand rule of their vertex order.
//   - height field: an open mesh whose triangles all face up along `up` and whose footprints
//     (projections along `up`) do not overlap. M is the region below the surface, down to the
//     level `base` = (lowest vertex height) - heightFieldDepth, with vertical side walls over
//     the footprint's boundary.
//
// Overlap by columns (derivation of computeOverlapMesh3). Let d be the unit `up` and h(x) = d·x.
// The column of a triangle τ is the triangular prism P_τ of the points below τ along -d inside
// its footprint, truncated at h = base. With s_τ = sign(n_τ·d),
//   1_M(x) = Σ_τ s_τ 1_{P_τ}(x)   for every x with h(x) > base:
// the triangles whose columns hold x are those the ray from x along +d crosses; it crosses
// up-facing triangles (s = +1) where it leaves M and down-facing ones (s = -1) where it
// enters, so the signed count is 1 inside M and 0 outside. Vertical triangles (s = 0) are met by
// no ray through their interior and drop out. Below the lowest vertex both sides are zero,
// so base may be any level below it (closed meshes use base = lowest - 0.1 × the box diagonal;
// a height field's base is its fixed depth). Every quantity of the overlap O = A ∩ M is an
// integral of 1_M against a measure on space or on A's surface, so it is the signed sum of the
// same quantity for A ∩ P_τ, each of which the convex kernel computeOverlap3 gives exactly:
//   V = Σ s_τ V_τ,   ∫x dV = Σ s_τ V_τ c_τ,   S_A = Σ s_τ S_A,τ,   M_A = Σ s_τ M_A,τ,
// and, by the closure of each A ∩ P_τ, S_B = Σ s_τ S_B,τ (likewise M_B). The surface of the
// prisms inside A is τ itself plus walls and a bottom: the wall below an edge shared by τ and
// τ' appears in P_τ and P_τ' with opposite outward normals when s_τ = s_τ' (the footprints lie
// on either side of the edge) and with equal normals when s_τ = -s_τ' (the same side), so the
// signed sum cancels it either way. Where vertical triangles separate two columns, the walls
// left over are exactly those vertical triangles. The bottoms cancel point by point for a
// closed mesh (the signs over any vertical line sum to zero). What is left in S_B is the mesh's own
// surface inside A (and, for a height field, its side walls and bottom): one overlap, one force,
// however many triangles A meets. A body pressed over an edge or a vertex gets a single
// smooth force, not one contact per triangle.
//
// Only triangles whose column can meet A are visited: a bounding-volume tree over the
// footprints, each node holding the highest point of its triangles, is walked with A's
// shadow (the footprint of A's bounding box) and pruned where the triangles lie wholly below
// A's lowest point (their columns end below A).
//
// Edge cases (numbered as the tests refer to them):
//   1. Touching is not overlapping: V at most kTouchingVolume × vol(A), or below the round-off
//      of the signed sum (1e-12 × Σ |V_τ|), gives overlapping = false and zero outputs.
//   2. Coplanar faces: a face of A on the plane of a column's face with the same outward
//      normal is counted on A's side by computeOverlap3 (its edge case 2). On a column top
//      this is A's face flush with the mesh surface from inside; on a wall it is A's face on
//      the vertical plane through a mesh edge, where the wall would have cancelled anyway. A
//      box resting flat on coplanar triangles meets their tops with the opposite normal
//      (touching) and, sunk in, meets every column's top once: nothing is counted twice.
//   3. A wholly inside M (A's surface inside M is all of A's surface), or M wholly inside A:
//      contained = true and the area vectors and moments are zero (no restoring force), as
//      computeOverlap3's edge case 3.
//   4. Nearly vertical triangles, |n_τ·d| < verticalTolerance: their columns are skipped.
//      The solid then has vertical walls below the triangle's edges in its place; it changes
//      only inside the triangle's footprint (area a_τ ≤ verticalTolerance × area(τ)), so
//      |ΔV| ≤ Σ_skipped a_τ × (A's extent along d) and the surface moves sideways by at most
//      the footprint's width, verticalTolerance × (τ's extent along d). Exactly vertical
//      triangles are exact (s = 0).
//   5. Without the volume (OverlapQuery3::volume false) each column gives S_B and M_B (and
//      S_A = -S_B, M_A = -M_B); V, the centroid and contained are not computed, and
//      overlapping means that mesh triangles lie inside A (area_B > 0).
//   6. area_A is A's surface inside M (signed sums are exact for it); area_B is the area of
//      the mesh triangles inside A (a height field's side walls and bottom not included).
//
// Preconditions not checked: the closed surface does not intersect itself (the signed sum
// is then the winding number, not an indicator). Everything else is validated when the solid
// is built (makeMeshSolid throws InvalidInput naming the problem).
//
// The query never allocates and never throws: the tree walk uses a fixed stack (the tree's
// depth is at most log2 of the triangle count plus one, far below its 64 entries), and each
// column is a ConvexPolyhedron built once.
#pragma once

#include <bullet_ext/overlap3d.h>

#include <array>
#include <string>
#include <vector>

namespace bullet_ext {

// An indexed triangle mesh: each triangle's vertex order is counter-clockwise about its
// outward normal.
struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};

enum class MeshSolidKind { Closed, HeightField };

struct MeshSolidDef {
  Vec3 up = Vec3::UnitZ();  // the column direction d; a height field's up (need not be unit)
  // Depth of a height field's region below its lowest vertex; 0 means the larger of the
  // height range and 1/10 of the footprint's diagonal.
  double heightFieldDepth = 0.0;
  // Triangles with |n·d| below this are vertical for the columns (edge case 4).
  double verticalTolerance = 1e-9;
  // A closed mesh with negative volume (inside out), or an open one whose triangles all face
  // down, is reversed (MeshSolid::flipped) when true, rejected when false.
  bool flipInsideOut = true;
  // Open meshes are accepted as height fields when true; rejected (as open) when false.
  bool allowHeightField = true;
};
MeshSolidDef defaultMeshSolidDef();

// A column: the prism below one triangle, with what the tree walk and the sum read. Vertical
// triangles (edge case 4) have sign 0 and no prism; they stay in the tree for area_B.
struct MeshColumn {
  ConvexPolyhedron prism;                     // in M's frame; empty when sign is 0
  double sign = 1.0;                          // s_τ: +1 facing up, -1 facing down, 0 vertical
  int triangle = 0;                           // index into MeshSolid::triangles
  double top = 0.0;                           // the triangle's highest point along d
  Vec2 lo = Vec2::Zero(), hi = Vec2::Zero();  // footprint bounds, in (e1, e2)
};

// A node of the footprint tree: a leaf when count > 0 (columns first .. first + count of
// MeshSolid::columns), otherwise children at `first` and `first + 1`.
struct MeshTreeNode {
  Vec2 lo = Vec2::Zero(), hi = Vec2::Zero();  // footprint bounds, in (e1, e2)
  double top = 0.0;                           // highest point of its triangles along d
  int first = 0;
  int count = 0;
};

struct MeshSolid {
  MeshSolidKind kind = MeshSolidKind::Closed;
  std::vector<Vec3> vertices;                       // M's frame
  std::vector<std::array<int, 3>> triangles;        // outward (after a flip)
  bool flipped = false;                             // the input was inside out and was reversed
  Vec3 up = Vec3::UnitZ();                          // unit d
  Vec3 e1 = Vec3::UnitX(), e2 = Vec3::UnitY();      // footprint axes: (e1, e2, d) right-handed
  double base = 0.0;                                // columns end at h = base
  double volume = 0.0;                              // of M
  Vec3 centroid = Vec3::Zero();                     // of M
  Vec3 boxLo = Vec3::Zero(), boxHi = Vec3::Zero();  // M's bounding box (columns included)
  std::vector<MeshColumn> columns;                  // one per triangle, in the tree's leaf order
  std::vector<MeshTreeNode> nodes;                  // nodes[0] is the root
  int skippedVertical = 0;                          // triangles without a column (edge case 4)
};

// The solid of a closed or height-field mesh. Throws InvalidInput naming the problem and
// `what`: too few triangles (closed: 4, height field: 1), a vertex index out of range,
// non-finite coordinates, zero-area triangles, an open mesh that is no height field (with the
// first boundary edge's vertex indices), non-manifold edges (used by more than two triangles,
// or twice in one direction: inconsistent orientation), a closed surface enclosing no volume,
// an inside-out surface when def.flipInsideOut is false, a height field whose triangle faces
// down or whose footprints overlap.
MeshSolid makeMeshSolid(const TriangleMesh& mesh, const MeshSolidDef& def = defaultMeshSolidDef(),
                        const std::string& what = "mesh");

// Vertices closer than `tolerance` (0: equal coordinates) merged into one, triangles
// re-indexed; triangles left with a repeated vertex are dropped. Meshes read from formats
// that repeat shared vertices (Bullet's btTriangleMesh, some OBJ files) need this before
// makeMeshSolid sees their edges shared.
TriangleMesh weldVertices(const TriangleMesh& mesh, double tolerance = 0.0);

// Volume enclosed by a triangle mesh (divergence theorem; meaningful for closed meshes).
double enclosedVolume(const TriangleMesh& mesh);

// Counts of one query's work, for tests and profiling.
struct MeshQueryStats {
  int columnsTested = 0;       // columns handed to computeOverlap3
  int columnsOverlapping = 0;  // of which overlapped A
};

// The overlap of convex A with the mesh solid M, A posed in M by X_MA. Results as
// computeOverlap3(A, M, X_AM): in A's frame, B := M, moments about A's origin. Feed it to
// contactFromOverlap(o, X_WA, p_WMo, def) for the force.
Overlap3 computeOverlapMesh3(const ConvexPolyhedron& A, const MeshSolid& M, const Pose3& X_MA,
                             const OverlapQuery3& query = {}, MeshQueryStats* stats = nullptr);

// The early-out alone: true when A's bounding box (posed in M) misses M's bounding box or
// reaches no column (the tree walk finds none). False means "maybe overlapping".
bool provablySeparatedMesh3(const ConvexPolyhedron& A, const MeshSolid& M, const Pose3& X_MA);

// A sphere of radius R (centred on A's origin, A posed in M by X_MA) against M, exactly:
// the signed column sums with the sphere-polyhedron kernel of sphere.h. Results in A's frame;
// both moments are zero (the force passes through the centre).
Overlap3 computeOverlapSphereMesh3(double R, const MeshSolid& M, const Pose3& X_MA);

}  // namespace bullet_ext
