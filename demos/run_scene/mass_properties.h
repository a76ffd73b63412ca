// Exact mass properties of uniform solids: boxes, convex polyhedra (tetrahedral
// decomposition), compounds of them (equal density), and planar polygons (laminae).
//
// Bullet wants a body frame at the centre of mass along the principal axes; a user's body
// frame U may be neither. principalFrame gives that frame C in U's coordinates (X_UC) and
// the principal moments, so that the Bullet body sits at X_WC = X_WU · X_UC and the
// shape's geometry is expressed in C.
#pragma once

#include <bullet_ext/math.h>
#include <bullet_ext/polygon.h>
#include <bullet_ext/polyhedron.h>

namespace run_scene {

// Volume, centroid and second moment about the centroid, ∫ (x-c)(x-c)ᵀ dV, of a solid of
// unit density, in the frame its geometry is given in.
struct SolidMoments {
  double volume = 0.0;
  bullet_ext::Vec3 centroid = bullet_ext::Vec3::Zero();
  bullet_ext::Mat3 second = bullet_ext::Mat3::Zero();
};

SolidMoments boxMoments(const bullet_ext::Vec3& halfExtents);
SolidMoments polyhedronMoments(const bullet_ext::ConvexPolyhedron& P);
// A lamina in the z = 0 plane: `volume` is the area, second(2,*) and second(*,2) are zero.
SolidMoments polygonMoments(const bullet_ext::ConvexPolygon& P);
// The moments of a solid posed by X in a parent frame, in the parent's coordinates.
SolidMoments transformed(const SolidMoments& m, const bullet_ext::Pose3& X);
// The union of disjoint solids of one density.
SolidMoments combined(const SolidMoments& a, const SolidMoments& b);

// The inertia tensor about the centroid of a body of mass `mass` with these moments.
bullet_ext::Mat3 inertiaTensor(const SolidMoments& m, double mass);

struct PrincipalFrame {
  bullet_ext::Pose3 X_UC;                               // centroid, principal axes
  bullet_ext::Vec3 moments = bullet_ext::Vec3::Zero();  // principal moments of inertia
};

// The principal frame of a body; when the tensor is already diagonal (to 1e-12 of its
// trace) the axes are kept as they are, so symmetric bodies are not turned.
PrincipalFrame principalFrame(const SolidMoments& m, double mass);

}  // namespace run_scene
