// Damping and friction on top of the conservative contact force (internal; Eigen only).
//
// For one pair at one step, given the model's contact (force, torque, point, normal, patch
// area S = |S_B|), the bodies' motion and the pair's persistent state:
//   normal dashpot   F_d = -c v_n n at the contact point, c = 2 ζ sqrt(k m_eff), clamped so
//                    that F_n + F_d ≥ 0 (never attractive);
//   rolling dashpot  T_r = -c (S/12) ω_t            (patch: uniform dashpots over a square);
//   friction         Cundall-Strack: the spring ξ lives on the contact plane, is turned with
//                    it, grows by v_t dt, F_t = -k_t ξ - c_t v_t, capped at μ F_N (the spring
//                    is then reset to hold the cap);
//   twisting         the same with an angle ψ, k_tw = k_t S/6, c_tw = c_t S/6, capped at
//                    μ F_N r, r = (2/3) sqrt(S/π).
// Coefficients are capped at what an explicit step of the pair's mass can take (dashpots at
// m_eff/dt, the tangential spring at ω dt = 1/2), so a stiff setting or the linear
// potential's jump degrades to the strongest stable damping instead of putting energy in.
// Equal and opposite wrenches go to the two bodies (about a common point), so momentum is
// conserved. The energy these forces take out of the motion this step is reported, split
// as dissipative wrenches, with the change of the springs' stored energy.
#pragma once

#include <bullet_ext/contact.h>

#include <limits>

namespace bullet_ext {

struct PairState {
  Vec3 spring = Vec3::Zero();  // tangential spring displacement, world, on the contact plane
  double twist = 0.0;          // twisting spring angle
  double springEnergy = 0.0;   // stored in both springs at the end of the last step
  bool touching = false;
};

struct BodyMotion {
  Vec3 origin = Vec3::Zero();  // reference point (centre of mass), world
  Vec3 v = Vec3::Zero();
  Vec3 w = Vec3::Zero();
  double invMass = 0.0;
  Vec3 linearFactor = Vec3::Ones();  // Bullet's per-axis factor on the force (world axes)
};

// The inverse mass the body shows along unit n: a force f n changes its velocity by
// invMass (lf ∘ n) f, whose part along n is invMass Σ lf_i n_i² f. Regression: the factor was
// ignored, so a body held by a zero factor damped as a free one and rebounds came out high.
inline double invMassAlong(const BodyMotion& m, const Vec3& n) {
  return m.invMass * m.linearFactor.dot(n.cwiseProduct(n));
}

struct DissipationParams {
  double zeta = 0.0;      // normal damping ratio
  double friction = 0.0;  // μ
  double tangentialStiffnessRatio = 2.0 / 7.0;
  bool patch = true;
  double dt = 0.0;
  // n·(a_A - a_B): the relative normal acceleration this step's forces give the bodies at
  // the start of the step (this pair's conservative force, the other pairs', gravity and
  // the user's). The implicit dashpot damps the velocity those forces are about to produce,
  // so a body at rest under balanced forces feels none. NaN: this pair's force alone.
  double normalAcceleration = std::numeric_limits<double>::quiet_NaN();
};

// The non-conservative part of a pair's wrench, split by what it dissipates: a force at
// the contact point and a couple.
struct Dissipative {
  Vec3 force = Vec3::Zero();
  Vec3 couple = Vec3::Zero();
};

struct PairWrench {
  Vec3 force_on_A = Vec3::Zero();   // model + damping + friction
  Vec3 torque_on_A = Vec3::Zero();  // about A's origin
  Dissipative damping;              // normal and rolling dashpots, on A
  Dissipative friction;             // tangential and twisting springs and dashpots, on A
  double springEnergy = 0.0;        // stored at the end of this step
  double springEnergyChange = 0.0;
};

// The power of a dissipative wrench on A (and its opposite on B) at the bodies' velocities.
// Over a step its work is dt times the mean of the power before and after the velocity
// update: exactly the kinetic energy it removes, since ΔK = F·(v_n + v_{n+1})/2 dt.
double power(const Dissipative& d, const Vec3& point, const BodyMotion& A, const BodyMotion& B);

// The effective normal stiffness dF/dd of a contact, dF/dd = φ''(V) S² + φ'(V) dS/dd.
// Flat faces: φ''(V) S² for potentials whose φ'' is positive; for the linear potential,
// whose face contact has none, the geometric part φ'(V) S²/(2V) (exact for an edge-on
// wedge). Curved contacts (a sphere's cap or lens, S ≈ 2πR d, V ≈ πR d²): both terms, the
// geometric one being φ'(V) S²/(2V) ≈ φ'(V) dS/dd.
double effectiveStiffness(const Potential& potential, double volume, double areaVector, bool curved = false);

PairWrench dissipativeWrench(const Contact3& contact, double stiffness, const BodyMotion& A,
                             const BodyMotion& B, const DissipationParams& params, PairState& state);

}  // namespace bullet_ext
