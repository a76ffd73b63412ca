// Two right prisms whose axes cross (overlap3d.h, step 3): the overlap as a stack of
// parallelograms, in O(n_A + n_B) for sections of n_A and n_B vertices, without clipping.
#pragma once

#include <bullet_ext/overlap3d.h>

namespace bullet_ext::internal {

// The overlap of A and B (B posed in A by X_AB) when both are right prisms
// (ConvexPolyhedron::prismAxes) whose axes make an angle of at least asin(0.05), and O touches
// neither body's caps. Returns false, with `out` untouched, when the path does not apply or the
// pair is near a degenerate case (O thinner than its margin, a cap within it, or the two bodies'
// faces across the axes coplanar); the general path decides those.
bool crossedPrismOverlap(const ConvexPolyhedron& A, const ConvexPolyhedron& B, const Pose3& X_AB,
                         const OverlapQuery3& query, Overlap3& out);

}  // namespace bullet_ext::internal
