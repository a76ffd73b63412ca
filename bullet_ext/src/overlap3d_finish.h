// The last step shared by the 3D kernel's paths: sums about a reference point into an Overlap3.
#pragma once

#include <bullet_ext/overlap3d.h>

namespace bullet_ext::internal {

// One side of ∂O: its area vector, its moment about the reference point, its scalar area.
struct SideTotals {
  Vec3 S;
  Vec3 M;
  double area;
};

// Results about A's origin from the sums about `ref` (V and the first moment ∫ (x - ref) dV with
// the volume), or nothing for a touching pair (edge case 1 of overlap3d.h). Without the volume
// only G_B is read: S_A = -S_B and M_A = -M_B by closure (edge case 5).
Overlap3 finishOverlap3(const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                        const OverlapQuery3& query, const Vec3& ref, double V,
                        const Vec3& firstMoment, const SideTotals& sideA, const SideTotals& sideB);

}  // namespace bullet_ext::internal
