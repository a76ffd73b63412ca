// Test access to the 3D overlap kernel's instruction-set paths. The kernel picks the widest
// path the processor has (AVX2, else SSE2, else scalar) once, at run time; a test can force the
// portable path (SSE2 or scalar) to check that every path gives the same bits.
#pragma once

namespace bullet_ext::internal {

enum class PlaneMaskPath { Widest, Portable };

// Not for use while other threads run the kernel.
void setPlaneMaskPath(PlaneMaskPath path);

}  // namespace bullet_ext::internal
