#include "contact_dynamics.h"

#include <algorithm>
#include <cmath>

namespace bullet_ext {

double effectiveStiffness(const Potential& potential, double V, double S, bool curved) {
  if (!(V > 0) || !(S > 0)) return 0.0;
  const double k = potential.secondDerivative(V) * S * S;
  if (curved) return std::max(k, 0.0) + potential.derivative(V) * S * S / (2 * V);
  if (k > 0) return k;
  return potential.derivative(V) * S * S / (2 * V);
}

double power(const Dissipative& d, const Vec3& x, const BodyMotion& A, const BodyMotion& B) {
  const Vec3 vRel = (A.v + A.w.cross(x - A.origin)) - (B.v + B.w.cross(x - B.origin));
  return d.force.dot(vRel) + d.couple.dot(A.w - B.w);
}

PairWrench dissipativeWrench(const Contact3& c, double k, const BodyMotion& A, const BodyMotion& B,
                             const DissipationParams& p, PairState& s) {
  PairWrench out;
  out.force_on_A = c.force_on_A;
  out.torque_on_A = c.torque_on_A;
  if (!c.hasPoint) return out;
  const Vec3& n = c.normal;
  const Vec3& x = c.point;
  const double invMassSum = invMassAlong(A, n) + invMassAlong(B, n);
  const double mEff = invMassSum > 0 ? 1.0 / invMassSum : 0.0;
  const double S = c.areaVector;

  // Relative motion of A against B at the contact point.
  const Vec3 vRel = (A.v + A.w.cross(x - A.origin)) - (B.v + B.w.cross(x - B.origin));
  const Vec3 wRel = A.w - B.w;
  const double vn = n.dot(vRel);
  const Vec3 vt = vRel - vn * n;
  const double wn = n.dot(wRel);
  const Vec3 wt = wRel - wn * n;

  // Normal dashpot, implicit in the step: it acts on the normal velocity v' the step's forces
  // leave, v' = v_n + a_n dt (a_n = F_n / m_eff when only this pair's force is known), and
  // solves v'' = v' - (c dt / m_eff) v'', so
  //   F_d = -c v' / (1 + c dt / m_eff),
  // which never reverses the velocity it damps (an explicit dashpot with c dt > 2 m_eff, or
  // one fed the pre-step velocity across a force jump, puts energy in). For a resolved contact
  // (c dt ≪ m_eff) it is the plain dashpot -c v_n. Clamped so the normal force never pulls.
  const double Fn = c.force_on_A.dot(n);
  const double cMax = p.dt > 0 ? mEff / p.dt : 0.0;
  const double cn = 2.0 * p.zeta * std::sqrt(k * mEff);
  const double an = std::isnan(p.normalAcceleration) ? Fn * invMassSum : p.normalAcceleration;
  const double vPred = vn + an * p.dt;
  const double Fd = std::max(-cn * vPred / (1.0 + cn * p.dt * invMassSum), -Fn);
  const double FN = Fn + Fd;
  out.damping.force = Fd * n;  // at the contact point

  // Rolling dashpot over the patch.
  if (p.patch && cn > 0) out.damping.couple = -cn * (S / 12.0) * wt;

  // Friction: tangential and twisting Cundall-Strack springs.
  double springEnergy = 0.0;
  if (p.friction > 0 && k > 0) {
    // The spring is capped at ω dt = 1/2 for the pair's mass, the dashpot as above.
    const double kt = std::min(p.tangentialStiffnessRatio * k, p.dt > 0 ? 0.25 * mEff / (p.dt * p.dt) : 0.0);
    const double ct = std::min(2.0 * p.zeta * std::sqrt(kt * mEff), cMax);
    const double cap = p.friction * FN;
    // Turn the spring onto this step's contact plane, keeping its length.
    const double len = s.spring.norm();
    Vec3 xi = s.spring - n * n.dot(s.spring);
    const double lenNow = xi.norm();
    xi = lenNow > 0 ? Vec3(xi * (len / lenNow)) : Vec3::Zero();
    xi += vt * p.dt;
    Vec3 Ft = -kt * xi - ct * vt;
    const double ftn = Ft.norm();
    if (ftn > cap) {
      Ft *= cap / ftn;
      xi = -Ft / kt;
    }
    s.spring = xi;
    out.friction.force = Ft;
    springEnergy += 0.5 * kt * xi.squaredNorm();
    if (p.patch && S > 0) {
      const double ktw = kt * S / 6.0, ctw = ct * S / 6.0;
      const double capTw = cap * (2.0 / 3.0) * std::sqrt(S / M_PI);
      double psi = s.twist + wn * p.dt;
      double Ttw = -ktw * psi - ctw * wn;
      if (std::abs(Ttw) > capTw) {
        Ttw = std::copysign(capTw, Ttw);
        psi = -Ttw / ktw;
      }
      s.twist = psi;
      out.friction.couple = Ttw * n;
      springEnergy += 0.5 * ktw * psi * psi;
    }
  } else {
    s.spring.setZero();
    s.twist = 0.0;
  }

  // Wrench on A about its origin.
  const Vec3 F = out.damping.force + out.friction.force;
  out.force_on_A += F;
  out.torque_on_A += (x - A.origin).cross(F) + out.damping.couple + out.friction.couple;
  out.springEnergy = springEnergy;
  out.springEnergyChange = springEnergy - s.springEnergy;
  s.springEnergy = springEnergy;
  s.touching = true;
  return out;
}

}  // namespace bullet_ext
