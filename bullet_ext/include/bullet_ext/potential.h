// Potentials φ(V) of the overlap measure V (volume in 3D, area in 2D), paper Table 1.
//
// The contact is energy-conserving if and only if the force derives from one φ:
// F_A = φ'(V) S_B. Each potential is increasing with φ(0) = 0.
//
//   model    φ(V)                 φ'(V)          units of kn (3D, SI)
//   linear   kn V                 kn             N/m² (a pressure)
//   hertz    (2/3) kn V^{3/2}     kn V^{1/2}     N/m^3.5
//   power    kn V^m / m           kn V^{m-1}     N/m^(3m-1)      (m ≥ 1; m = 1 is linear)
//   custom   user φ               user φ'        the user's
//
// In 2D V is an area, and the units follow with m² for m³.
#pragma once

#include <bullet_ext/math.h>

#include <functional>
#include <string>

namespace bullet_ext {

enum class PotentialModel { Linear, Hertz, Power, Custom };

struct Potential {
  PotentialModel model = PotentialModel::Power;
  double kn = 1.0;
  double m = 2.0;  // power only
  std::function<double(double)> phi;   // custom only
  std::function<double(double)> dphi;  // custom only

  double value(double V) const;       // φ(V), V ≥ 0
  double derivative(double V) const;  // φ'(V), V ≥ 0
  // φ''(V), V > 0: the stiffness of the contact along its normal is about φ''(V) |S|².
  // Custom potentials get it by central differences of φ'.
  double secondDerivative(double V) const;
  // φ' depends on V: the kernel must compute the volume to get the force.
  bool needsVolume() const { return model != PotentialModel::Linear; }
};

Potential defaultPotential();  // power, kn = 1, m = 2
Potential linearPotential(double kn);
Potential hertzPotential(double kn);
Potential powerPotential(double kn, double m);
Potential customPotential(std::function<double(double)> phi, std::function<double(double)> dphi);

// Throws InvalidInput naming the field: kn must be positive and finite, m ≥ 1 and finite,
// a custom potential needs both functions and φ(0) = 0, φ'(V) ≥ 0 on a probe of points.
void validatePotential(const Potential& potential, const std::string& what = "potential");

const char* potentialModelName(PotentialModel model);
// "linear" | "hertz" | "power"; throws InvalidInput for anything else.
PotentialModel parsePotentialModel(const std::string& name, const std::string& what = "model");

}  // namespace bullet_ext
