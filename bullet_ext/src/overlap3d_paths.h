// Test access to the 3D overlap kernel's instruction-set paths. The kernel picks the widest
// path the processor has (AVX2, else SSE2, else scalar) once, at run time; a test can force the
// portable path (SSE2 or scalar) to check that every path gives the same bits. Counters show
// which calls took a branch that the tests must reach.
#pragma once

namespace bullet_ext::internal {

enum class PlaneMaskPath { Widest, Portable };

// Not for use while other threads run the kernel.
void setPlaneMaskPath(PlaneMaskPath path);

// How many calls the large bodies' path has proved apart by the volume bound of its witness
// step (a culled volume too large to be exact without a witness) since the program started,
// so that a test can show it reaches that branch.
long volumeBoundApartCount();

// How many two-box calls with the volume clipped A's side too, because O came near both
// planes of one of A's axes (boxCapsThroughOnePoint failed), since the program started.
long boxBothSidesCount();

// How many two-box calls on the calling thread found their overlap to be a tetrahedron of each
// kind and skipped the clipping (boxTetra in overlap3d.cpp) since the thread started: a corner
// of B through a face of A, a corner of A through a face of B, or an edge of each across the
// other. setBoxTetraPath(false) makes every two-box call clip, the reference that
// test_overlap3d compares that path with; it is not for use while other threads run the
// kernel.
enum class BoxTetraKind { CornerOfB, CornerOfA, Edges };
long boxTetraCount(BoxTetraKind kind);
void setBoxTetraPath(bool enabled);

// How many calls of a box with a small body (in either order) with the volume clipped the
// box's side too, because O came near both box planes of one axis (the box's side from
// closure failed), since the program started.
long boxSmallBothSidesCount();

// How many calls of two small bodies with the volume on the calling thread took one side of ∂O
// from closure (smallSides in overlap3d.cpp) since the thread started: A's side (the caps on
// A's faces) or, with capsOnB, B's; by where the caps' planes meet: at a vertex of the capped
// body inside the other, no cap at all (the clipped body inside the other), or on the one,
// two, or three or more planes that cut the clipped body's faces. setSmallOneSidedPath(false)
// makes them clip both sides, the reference that the tests compare that path with; not for use
// while other threads run the kernel.
enum class SmallCapsKind { Vertex, NoCap, OnePlane, TwoPlanes, ThreeOrMorePlanes };
long smallOneSidedCount(SmallCapsKind kind, bool capsOnB);
long smallOneSidedCount();  // every kind, both sides
void setSmallOneSidedPath(bool enabled);

// How many calls on the calling thread took the crossed-prism path (prism_overlap.h) since the
// thread started. setCrossedPrismPath(false) sends those pairs down the general path, the
// reference that the tests compare it with; not for use while other threads run the kernel.
long crossedPrismCount();
void setCrossedPrismPath(bool enabled);

}  // namespace bullet_ext::internal
