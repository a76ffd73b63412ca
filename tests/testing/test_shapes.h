// Shapes and poses shared by the test suites: seeded random hulls, non-trivial poses.
#pragma once

#include <bullet_ext/contact.h>

#include <random>
#include <vector>

namespace bullet_ext::testing {

// A random rotation (uniform on SO(3)) and a translation drawn from a cube of half side `spread`.
Pose3 randomPose(std::mt19937& rng, double spread);
Mat3 randomRotation(std::mt19937& rng);
Mat3 rotationAbout(const Vec3& axis, double angle);

// The hull of `n` random points on an ellipsoid of radii `radii`, centred at the origin
// (so that the body origin lies inside the hull).
ConvexPolyhedron randomHull(std::mt19937& rng, int n, const Vec3& radii = Vec3(1.0, 0.8, 0.6));
std::vector<Vec3> randomHullPoints(std::mt19937& rng, int n, const Vec3& radii);

// A random convex polygon: `n` angles on an ellipse, counter-clockwise.
ConvexPolygon randomPolygon(std::mt19937& rng, int n, const Vec2& radii = Vec2(1.0, 0.7));

// A pose of B in A at which the two overlap, found by moving B towards A along a random
// direction from a random rotation until the volume lies in [lo, hi] of the smaller body.
Pose3 overlappingPose(std::mt19937& rng, const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                      double lo, double hi);
Pose2 overlappingPose2(std::mt19937& rng, const ConvexPolygon& A, const ConvexPolygon& B, double lo,
                       double hi);

// Rigid motions of a polyhedron or polygon: the same shape with its vertices moved.
ConvexPolyhedron transformed(const ConvexPolyhedron& P, const Pose3& X);

}  // namespace bullet_ext::testing
