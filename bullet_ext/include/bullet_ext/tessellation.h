// Body-fixed polyhedral approximations of smooth convex shapes, for the overlap-volume model.
//
// A smooth shape is tessellated once and the polyhedron is carried with the body: the
// contact model is then exactly conservative for the approximated shape (its force derives
// from φ(V) of that polyhedron), and the approximation error is a fixed property of the
// shape, not a per-step error.
//
// Shapes, in their own frame, axis along z, centred on the origin:
//   sphere(r); ellipsoid(a, b, c) (radii along x, y, z); cylinder(r, h) (|z| ≤ h);
//   capsule(r, h) (the segment |z| ≤ h swept by a ball of radius r); cone(r, h) (apex at
//   z = +h, base disk of radius r at z = -h, as Bullet's btConeShape); multi-sphere (the
//   convex hull of balls (c_i, r_i), then scaled by a diagonal S: the hull of the ellipsoids
//   S(c_i + r_i B), which is what Bullet's btMultiSphereShape collides as).
//
// Sizes and tolerances. size = the largest distance from the shape's origin to its surface.
// The tolerance ε (relative to size) bounds the distance between the true surface and the
// polyhedron's surface: |h_K(u) - h_P(u)| ≤ ε·size (h the support functions) at every face
// normal and at directions between the normals of the faces at every edge, and every vertex
// lies within ε·size of the true surface.
//
// Grid. Sphere, ellipsoid, capsule, cylinder and cone are surfaces of revolution sampled on
// rings (constant z, top to bottom) × azimuths (the same on every ring). Faces are exact
// planar polygons (a quad between two rings is an isosceles trapezoid; an ellipsoid is the
// affine image of a sphere grid), built with makePolyhedronFromFaces: no hull round-off, and
// flat parts (cylinder caps, cone base) are single faces. A multi-sphere is the hull
// (makeConvexHull) of the grids of its balls.
//
// Vertex placement (TessellationDef::placement):
//   Inscribed: every vertex on the true surface; the polyhedron lies inside the shape and
//     its faces are up to ε inside. A contact at a nominal depth δ of the true shapes sees a
//     shallower overlap: the force is biased low, by about ε_mean/δ for a curved patch.
//   VolumePreserving (default): every vertex moved outward along the true normal by
//     κ·σ_v, σ_v the smallest chord error of the curved faces at v, one κ per shape making the
//     polyhedron's volume exactly the true volume. The surface then crosses the true surface
//     inside every face, so the polyhedron's mean surface matches the true one and the force
//     bias of the inscribed placement cancels; what remains depends on the facet size h
//     relative to the contact patch radius a = sqrt(2 R δ). (Measured: docs/tessellation.md.)
//     Offsets are per ring (sphere, ellipsoid, capsule) or per azimuth (cylinder, cone) so
//     that every face stays planar, and raised where needed to keep the profile (or the
//     cross-section) strictly convex, which keeps the polyhedron convex. Multi-spheres are
//     always inscribed (no analytic volume).
//
// Automatic tolerance (tolerance = 0). The force error of a curved contact is governed by
// h/a, not by ε alone: a facet of size h on a surface of curvature radius R has chord error
// ε ∝ h²/R, and with a² = 2Rδ, h = c·a gives ε ∝ c²·δ, independent of R. Measured
// (demo_tessellation --study, sphere pressed into a plane, worst case over random
// orientations, linear potential): volume preserving, err_max ≈ 0.04 (h/a)², 1 % at
// h/a ≈ 0.5, where the achieved ε is 0.08 δ; inscribed, the force is biased low by about
// ε_mean/δ, 1 % at h/a ≈ 0.18, ε = 0.014 δ. Hence
//   ε_auto = kAutoTolerancePerDepth[placement] · expectedDepth.
// Within the polyhedron capacity (1024 faces: a sphere of 44 segments, ε = 3.5e-3) this
// reaches depths down to about 0.044 of the size with the volume-preserving placement; a
// shallower expected depth needs the refined patch below.
//
// Convergence: inscribed volumes converge as n⁻² in the segments n (tested: halving the
// facets quarters the error); volume-preserving volumes are exact. For an ellipsoid the
// vertex part of the achieved tolerance is bounded by the offset times the largest radius
// (conservative).
//
// Edge cases:
//   1. A tolerance that needs more vertices, faces or face vertices than polyhedron.h allows
//      throws InvalidInput naming the tolerance and the shape.
//   2. Every size must lie within [1e-50, 1e50] (validateLength; halfHeight may be 0 for a
//      capsule, which is then a sphere); tolerance in [0, 0.5), expectedDepth in (0, 0.5].
//      Violations throw InvalidInput naming the field.
#pragma once

#include <bullet_ext/polyhedron.h>

#include <string>
#include <vector>

namespace bullet_ext {

enum class SmoothShapeKind { Sphere, Ellipsoid, Cylinder, Capsule, Cone, MultiSphere };

struct SmoothShape {
  SmoothShapeKind kind = SmoothShapeKind::Sphere;
  Vec3 radii = Vec3::Ones();      // sphere (r, r, r); ellipsoid (a, b, c); others (r, r, 0)
  double halfHeight = 0.0;        // cylinder, capsule (straight part), cone
  std::vector<Vec3> centers;      // multi-sphere: ball centres
  std::vector<double> ballRadii;  // multi-sphere: ball radii
  Vec3 scaling = Vec3::Ones();    // multi-sphere: diagonal scaling of the hull
};

SmoothShape sphereShape(double radius);
SmoothShape ellipsoidShape(const Vec3& radii);
SmoothShape cylinderShape(double radius, double halfHeight);
SmoothShape capsuleShape(double radius, double halfHeight);
SmoothShape coneShape(double radius, double halfHeight);
SmoothShape multiSphereShape(const std::vector<Vec3>& centers, const std::vector<double>& radii,
                             const Vec3& scaling = Vec3::Ones());

const char* smoothShapeName(SmoothShapeKind kind);
// Throws InvalidInput naming the field (`what` prefixes the message).
void validateSmoothShape(const SmoothShape& shape, const std::string& what = "shape");
// The largest distance from the origin to the surface.
double smoothShapeSize(const SmoothShape& shape);
// h_K(u) = max over the solid of u·x, u a unit vector.
double smoothShapeSupport(const SmoothShape& shape, const Vec3& u);
// The analytic volume (multi-sphere: NaN, not known in closed form).
double smoothShapeVolume(const SmoothShape& shape);
// The smallest radius of curvature of the curved surface (sets the contact patch size).
double smoothShapeCurvatureRadius(const SmoothShape& shape);

// ε_auto / expectedDepth for 1 % worst-case force error: {inscribed, volume preserving}.
inline constexpr double kAutoTolerancePerDepth[2] = {0.014, 0.08};

enum class VertexPlacement { Inscribed, VolumePreserving };

struct TessellationDef {
  double tolerance = 0.0;       // relative to size; 0: automatic from expectedDepth
  double expectedDepth = 0.05;  // expected overlap depth, relative to size
  VertexPlacement placement = VertexPlacement::VolumePreserving;
};
TessellationDef defaultTessellationDef();
void validateTessellationDef(const TessellationDef& def, const std::string& what = "tessellation");
// The tolerance a definition asks for (ε_auto when tolerance is 0).
double tessellationTolerance(const TessellationDef& def);
double tessellationTolerance(double tolerance, double expectedDepth, VertexPlacement placement);

struct Tessellation {
  ConvexPolyhedron polyhedron;
  int segments = 0;        // azimuths around the axis (per ball for a multi-sphere)
  int rings = 0;           // profile intervals from top to bottom (0 for a multi-sphere's hull)
  double tolerance = 0.0;  // achieved, relative to size (see the header comment)
  double size = 0.0;       // the shape's size
  int patchSegments = 0;   // refined: segments per 2π inside the patch (0: not refined)
  double patchTolerance = 0.0;  // refined: achieved by the faces whose normal is in the patch
};

// The coarsest grid meeting the definition's tolerance.
Tessellation tessellate(const SmoothShape& shape,
                        const TessellationDef& def = defaultTessellationDef());
// A given number of segments around the axis (the rings follow from it, facets near square).
Tessellation tessellateWithSegments(const SmoothShape& shape, int segments,
                                    VertexPlacement placement = VertexPlacement::VolumePreserving);

// Adaptive refinement: finer facets in a patch of the surface, the tolerance elsewhere.
//
// Refining changes the shape, so a body may switch polyhedra only while every pair it is in
// has zero overlap (then φ = 0 before and after: no energy is created); per pair, a pair may
// switch its own polyhedra while its own overlap is zero, since its φ depends on nothing
// else. Rule: choose the patch when the true surfaces come within a gap g > ε_A + ε_B (the
// polyhedra then still do not overlap), keep it while the pair is in contact, and return to
// the coarse polyhedron only after the gap exceeds g again (WorldContactDef::refinePatches
// applies it in a Bullet world, checking the zero overlaps with the kernels).
//
// Patch: the surface points whose outward normal lies within halfAngle of `direction`
// (sphere, ellipsoid: a grid with its pole on the patch, fine rings inside, coarse outside;
// cylinder, cone: finer azimuths about the direction's azimuth, the flat faces are exact;
// capsule: finer azimuths and finer rings about the direction, inscribed vertices; a
// multi-sphere: finer ball grids, the hull of the points within the patch and coarse points
// elsewhere, inscribed).
struct RefinementDef {
  Vec3 direction = Vec3::UnitZ();  // outward normal at the patch centre, shape frame
  double halfAngle = 0.3;          // radians, in (0, π)
  double tolerance = 0.0;          // inside the patch, relative to size; 0: automatic
  int coarseSegments = 0;          // the coarse grid's segments (Tessellation::segments of
                                   // tessellate(shape, coarse)); 0: searched from coarse
};
RefinementDef defaultRefinementDef();
Tessellation tessellateRefined(const SmoothShape& shape, const TessellationDef& coarse,
                               const RefinementDef& patch);

}  // namespace bullet_ext
