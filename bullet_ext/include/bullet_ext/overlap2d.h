// The overlap of two convex polygons: the geometric kernel of the 2D contact model.
//
// O = A ∩ B is a convex polygon. G_A is the part of A's boundary inside B, G_B the part
// of B's boundary inside A. The kernel returns, in A's frame,
//   area = |O|,  S_A = Σ_{edges on G_A} b_j n_j,  M_A = Σ c_j × b_j n_j (about A's origin),
// the same for B, and the centroid of O. S_A + S_B = 0, ∂area/∂x_A = S_A and
// ∂area/∂θ_A = M_A (paper Section 4). G_B falls into chains, the maximal runs of B's
// boundary inside A: one for corner/corner or corner/edge contact, two when B cuts
// through A (Fig. 7), none when it is wholly inside. For a single chain, g is where B's
// boundary enters A and h where it leaves, and |S_B| = |h - g| (Eqs. 34-37).
//
// Method: each polygon's edges are clipped by the other's lines. When G_B is one chain and
// at most one vertex of A lies inside B, G_A lies on lines through one point (g, or that
// vertex), and with the sums taken about it G_A adds nothing to the area and its first
// moment: A's edges are then not clipped at all, and S_A, M_A follow by closure.
//
// Edge cases: as overlap3d.h, with edges for faces: 1. separated or touching: all zero;
// 2. collinear edges with the same normal count once, on A (2b: nearly collinear ones are
// cut at the rules' thresholds, inside_rules.h); 3. contained: S = 0;
// 4. tolerance kPlaneTolerance times the larger size; 5. without area only G_B is walked.
#pragma once

#include <bullet_ext/overlap3d.h>
#include <bullet_ext/polygon.h>

namespace bullet_ext {

inline constexpr double kTouchingArea = 1e-20;

struct OverlapQuery2 {
  bool area = true;  // area and centroid; needs both sides of ∂O
};

struct Overlap2 {
  bool overlapping = false;
  bool contained = false;
  double area = 0.0;
  Vec2 p_AC_A = Vec2::Zero();
  Vec2 S_A = Vec2::Zero();
  Vec2 S_B = Vec2::Zero();
  double M_A = 0.0;
  double M_B = 0.0;
  double length_A = 0.0;  // lengths of G_A and G_B
  double length_B = 0.0;
  int chainsB = 0;          // number of chains of G_B
  Vec2 g_A = Vec2::Zero();  // entry and exit of G_B's chain when chainsB == 1, in A
  Vec2 h_A = Vec2::Zero();
};

Overlap2 computeOverlap2(const ConvexPolygon& A, const ConvexPolygon& B, const Pose2& X_AB,
                         const OverlapQuery2& query = {});

bool provablySeparated2(const ConvexPolygon& A, const ConvexPolygon& B, const Pose2& X_AB);

}  // namespace bullet_ext
