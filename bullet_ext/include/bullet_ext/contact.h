// The energy-conserving contact model of Feng, Han & Owen (2012) on top of the overlap
// kernels: forces, torques, normal, contact point and potential energy.
//
// Derivation (contact-model.md §2). With the potential φ of the overlap measure V,
//   F_A = -φ'(V) S_A = φ'(V) S_B,        T_A = φ'(V) M_B(o_A)   (about A's reference point),
//   F_B = -F_A,                          T_B = -T_A - (o_A - o_B) × F_A  (about o_B),
// so the two wrenches are equal and opposite about any common point: one line of action,
//   x(λ) = o_A + (F_A × T_A)/|F_A|² + λ n_c,   n_c = F_A / |F_A|.
// The contact point is where that line meets the plane through O's centroid with normal
// n_c (§5.2); in 2D it is the midpoint of the chord g-h when G_B is one chain (Eq. 43),
// and otherwise the point of the line nearest O's centroid.
//
// Reference points are the bodies' frame origins (a simulation puts them at the centres of
// mass). Inputs and outputs are in the world frame W.
#pragma once

#include <bullet_ext/overlap2d.h>
#include <bullet_ext/overlap3d.h>
#include <bullet_ext/potential.h>

namespace bullet_ext {

// What to compute. Ask for less to pay for less: without energy and contact point a linear
// potential does not need the volume, and only G_B is clipped.
struct ContactDef {
  Potential potential = defaultPotential();
  bool computeEnergy = true;        // φ(V)
  bool computeContactPoint = true;  // needs the centroid, hence the volume
};
ContactDef defaultContactDef();
void validateContactDef(const ContactDef& def);  // throws InvalidInput

struct Contact3 {
  bool active = false;          // the bodies overlap
  bool contained = false;       // one wholly inside the other: no restoring force
  bool hasPoint = false;        // contact point and normal are meaningful
  double volume = 0.0;          // computed when the potential, energy or point needs it
  double energy = 0.0;          // φ(V) when computeEnergy
  double areaVector = 0.0;      // |S_B|: the projected area of the contact patch
  Vec3 force_on_A = Vec3::Zero();
  Vec3 torque_on_A = Vec3::Zero();  // about A's origin
  Vec3 force_on_B = Vec3::Zero();
  Vec3 torque_on_B = Vec3::Zero();  // about B's origin
  Vec3 normal = Vec3::Zero();       // unit, along force_on_A (pushes A out of B)
  Vec3 point = Vec3::Zero();
  Vec3 centroid = Vec3::Zero();
};

struct Contact2 {
  bool active = false;
  bool contained = false;
  bool hasPoint = false;
  double area = 0.0;
  double energy = 0.0;
  double areaVector = 0.0;      // |S_B|: the contact width b_w for one chain
  Vec2 force_on_A = Vec2::Zero();
  double torque_on_A = 0.0;
  Vec2 force_on_B = Vec2::Zero();
  double torque_on_B = 0.0;
  Vec2 normal = Vec2::Zero();
  Vec2 point = Vec2::Zero();
  Vec2 centroid = Vec2::Zero();
};

// The query a definition needs.
OverlapQuery3 overlapQuery3(const ContactDef& def);
OverlapQuery2 overlapQuery2(const ContactDef& def);

// The contact from an overlap already computed in A's frame (A posed in W by X_WA).
Contact3 contactFromOverlap(const Overlap3& overlap, const Pose3& X_WA, const Vec3& p_WBo,
                            const ContactDef& def);
Contact2 contactFromOverlap(const Overlap2& overlap, const Pose2& X_WA, const Vec2& p_WBo,
                            const ContactDef& def);

// Overlap and contact in one call.
Contact3 computeContact3(const ConvexPolyhedron& A, const Pose3& X_WA, const ConvexPolyhedron& B,
                         const Pose3& X_WB, const ContactDef& def);
Contact2 computeContact2(const ConvexPolygon& A, const Pose2& X_WA, const ConvexPolygon& B,
                         const Pose2& X_WB, const ContactDef& def);

}  // namespace bullet_ext
