// The contact model: forces, torques, normal, contact point and energy from an overlap.
#include <bullet_ext/contact.h>

namespace bullet_ext {

ContactDef defaultContactDef() { return ContactDef{}; }

void validateContactDef(const ContactDef& def) { validatePotential(def.potential, "potential"); }

OverlapQuery3 overlapQuery3(const ContactDef& def) {
  OverlapQuery3 q;
  q.volume = def.potential.needsVolume() || def.computeEnergy || def.computeContactPoint;
  return q;
}

OverlapQuery2 overlapQuery2(const ContactDef& def) {
  OverlapQuery2 q;
  q.area = def.potential.needsVolume() || def.computeEnergy || def.computeContactPoint;
  return q;
}

// Forces and torques (contact.h):
//   F_A = φ'(V) S_B,  T_A = φ'(V) M_B about o_A,  F_B = -F_A,  T_B = -T_A - (o_A - o_B) × F_A.
// The line of action is x(λ) = o_A + (F × T)/|F|² + λ n_c; the contact point is the point of
// it on the plane through the centroid with normal n_c, base + n_c (n_c · (c - base)).
Contact3 contactFromOverlap(const Overlap3& o, const Pose3& X_WA, const Vec3& p_WBo,
                            const ContactDef& def) {
  Contact3 c;
  if (!o.overlapping) return c;
  const bool haveVolume = overlapQuery3(def).volume;
  c.active = true;
  c.contained = o.contained;
  c.volume = o.volume;
  if (def.computeEnergy) c.energy = def.potential.value(o.volume);
  // Contained: S_A = S_B = 0 exactly; what the sums hold is round-off, not a direction.
  if (o.contained) {
    if (haveVolume) c.centroid = X_WA * o.p_AC_A;
    return c;
  }
  const double dphi = def.potential.derivative(o.volume);
  c.areaVector = o.S_B.norm();
  c.force_on_A = X_WA.R * (dphi * o.S_B);
  c.torque_on_A = X_WA.R * (dphi * o.M_B);
  c.force_on_B = -c.force_on_A;
  c.torque_on_B = -c.torque_on_A - (X_WA.p - p_WBo).cross(c.force_on_A);
  if (haveVolume) c.centroid = X_WA * o.p_AC_A;
  // The normal and the line of action are geometric: n_c = sgn(φ') S_B/|S_B|, and
  // (F × T)/|F|² = (S_B × M_B)/|S_B|² = (ŝ × M_B)/|S_B| with ŝ = S_B/|S_B|, free of φ'. Taken
  // from |F| they would depend on kn, and |F|² leaves the double range for extreme
  // stiffnesses; |S_B|² (S_B ~ size²) stays within it for the sizes polyhedron.h admits.
  if (dphi != 0.0 && c.areaVector > 0.0) {
    const double inv = 1.0 / c.areaVector;
    const Vec3 sHat_A = o.S_B * inv;
    c.normal = X_WA.R * (dphi > 0.0 ? sHat_A : Vec3(-sHat_A));
    if (def.computeContactPoint) {
      const Vec3 base = X_WA.p + X_WA.R * (sHat_A.cross(o.M_B) * inv);
      c.point = base + c.normal * c.normal.dot(c.centroid - base);
      c.hasPoint = true;
    }
  }
  return c;
}

// 2D: T is a scalar; the line of action's point nearest o_A is o_A + T (F_y, -F_x)/|F|².
// With one chain of G_B the contact point is the chord midpoint (g + h)/2 (Eq. 43), which lies
// on that line; otherwise the point of the line nearest the centroid.
Contact2 contactFromOverlap(const Overlap2& o, const Pose2& X_WA, const Vec2& p_WBo,
                            const ContactDef& def) {
  Contact2 c;
  if (!o.overlapping) return c;
  const bool haveArea = overlapQuery2(def).area;
  c.active = true;
  c.contained = o.contained;
  c.area = o.area;
  if (def.computeEnergy) c.energy = def.potential.value(o.area);
  if (o.contained) {
    if (haveArea) c.centroid = X_WA * o.p_AC_A;
    return c;
  }
  const double dphi = def.potential.derivative(o.area);
  c.areaVector = o.S_B.norm();
  c.force_on_A = X_WA.R * (dphi * o.S_B);
  c.torque_on_A = dphi * o.M_B;  // rotations leave 2D moments unchanged
  c.force_on_B = -c.force_on_A;
  c.torque_on_B = -c.torque_on_A - cross2(X_WA.p - p_WBo, c.force_on_A);
  if (haveArea) c.centroid = X_WA * o.p_AC_A;
  // Geometric as in 3D: T (F_y, -F_x)/|F|² = M_B (ŝ_y, -ŝ_x)/|S_B|.
  if (dphi != 0.0 && c.areaVector > 0.0) {
    const double inv = 1.0 / c.areaVector;
    const Vec2 sHat_A = o.S_B * inv;
    c.normal = X_WA.R * (dphi > 0.0 ? sHat_A : Vec2(-sHat_A));
    if (def.computeContactPoint) {
      if (o.chainsB == 1) {
        c.point = X_WA * (0.5 * (o.g_A + o.h_A));
      } else {
        const Vec2 base =
            X_WA.p + X_WA.R * (o.M_B * inv * Vec2(sHat_A.y(), -sHat_A.x()));
        c.point = base + c.normal * c.normal.dot(c.centroid - base);
      }
      c.hasPoint = true;
    }
  }
  return c;
}

Contact3 computeContact3(const ConvexPolyhedron& A, const Pose3& X_WA, const ConvexPolyhedron& B,
                         const Pose3& X_WB, const ContactDef& def) {
  const Overlap3 o = computeOverlap3(A, B, relativePose(X_WA, X_WB), overlapQuery3(def));
  return contactFromOverlap(o, X_WA, X_WB.p, def);
}

Contact2 computeContact2(const ConvexPolygon& A, const Pose2& X_WA, const ConvexPolygon& B,
                         const Pose2& X_WB, const ContactDef& def) {
  const Overlap2 o = computeOverlap2(A, B, relativePose(X_WA, X_WB), overlapQuery2(def));
  return contactFromOverlap(o, X_WA, X_WB.p, def);
}

}  // namespace bullet_ext
