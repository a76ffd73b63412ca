// The two inside rules of the clipping kernels (edge case 2 of overlap3d.h and overlap2d.h):
// A's faces (edges) keep what lies on B's planes within the tolerance, B's faces drop it, so a
// face shared by both bodies is counted once, on A.
#pragma once

namespace bullet_ext {

struct InsideA {
  double tol;
  bool operator()(double d) const { return d <= tol; }
};
struct InsideB {
  double tol;
  bool operator()(double d) const { return d < -tol; }
};

}  // namespace bullet_ext
