// Potentials of the overlap measure (paper Table 1).
#include <bullet_ext/potential.h>

#include <cmath>
#include <sstream>

namespace bullet_ext {

double Potential::value(double V) const {
  switch (model) {
    case PotentialModel::Linear:
      return kn * V;
    case PotentialModel::Hertz:
      return (2.0 / 3.0) * kn * V * std::sqrt(V);
    case PotentialModel::Power:
      return m == 2.0 ? 0.5 * kn * V * V : kn * std::pow(V, m) / m;
    case PotentialModel::Custom:
      return phi(V);
  }
  return 0.0;
}

double Potential::derivative(double V) const {
  switch (model) {
    case PotentialModel::Linear:
      return kn;
    case PotentialModel::Hertz:
      return kn * std::sqrt(V);
    case PotentialModel::Power:
      return m == 2.0 ? kn * V : kn * std::pow(V, m - 1.0);
    case PotentialModel::Custom:
      return dphi(V);
  }
  return 0.0;
}

double Potential::secondDerivative(double V) const {
  switch (model) {
    case PotentialModel::Linear:
      return 0.0;
    case PotentialModel::Hertz:
      return V > 0 ? 0.5 * kn / std::sqrt(V) : 0.0;
    case PotentialModel::Power:
      return m == 2.0 ? kn : (V > 0 ? kn * (m - 1.0) * std::pow(V, m - 2.0) : 0.0);
    case PotentialModel::Custom: {
      const double h = 1e-6 * V;
      return V > 0 ? (dphi(V + h) - dphi(V - h)) / (2 * h) : 0.0;
    }
  }
  return 0.0;
}

Potential defaultPotential() { return Potential{}; }

Potential linearPotential(double kn) {
  Potential p;
  p.model = PotentialModel::Linear;
  p.kn = kn;
  return p;
}

Potential hertzPotential(double kn) {
  Potential p;
  p.model = PotentialModel::Hertz;
  p.kn = kn;
  return p;
}

Potential powerPotential(double kn, double m) {
  Potential p;
  p.model = PotentialModel::Power;
  p.kn = kn;
  p.m = m;
  return p;
}

Potential customPotential(std::function<double(double)> phi, std::function<double(double)> dphi) {
  Potential p;
  p.model = PotentialModel::Custom;
  p.phi = std::move(phi);
  p.dphi = std::move(dphi);
  return p;
}

void validatePotential(const Potential& p, const std::string& what) {
  auto num = [](double x) {
    std::ostringstream s;
    s.precision(17);
    s << x;
    return s.str();
  };
  if (p.model == PotentialModel::Custom) {
    if (!p.phi || !p.dphi) throw InvalidInput(what + ": a custom potential needs both phi and dphi");
    const double phi0 = p.phi(0.0);
    if (!(std::abs(phi0) <= 1e-300) ) {
      throw InvalidInput(what + ": a custom potential must have phi(0) = 0, got " + num(phi0));
    }
    for (double V : {1e-12, 1e-9, 1e-6, 1e-3, 1.0}) {
      const double d = p.dphi(V);
      if (!std::isfinite(d) || d < 0) {
        throw InvalidInput(what + ": a custom potential must be increasing: dphi(" + num(V) + ") = " + num(d));
      }
    }
    return;
  }
  if (!std::isfinite(p.kn) || !(p.kn > 0)) {
    throw InvalidInput(what + ".kn must be positive and finite, got " + num(p.kn));
  }
  if (p.model == PotentialModel::Power && (!std::isfinite(p.m) || !(p.m >= 1.0))) {
    throw InvalidInput(what + ".m must be at least 1 (power potential), got " + num(p.m));
  }
}

const char* potentialModelName(PotentialModel model) {
  switch (model) {
    case PotentialModel::Linear:
      return "linear";
    case PotentialModel::Hertz:
      return "hertz";
    case PotentialModel::Power:
      return "power";
    case PotentialModel::Custom:
      return "custom";
  }
  return "?";
}

PotentialModel parsePotentialModel(const std::string& name, const std::string& what) {
  if (name == "linear") return PotentialModel::Linear;
  if (name == "hertz") return PotentialModel::Hertz;
  if (name == "power") return PotentialModel::Power;
  throw InvalidInput(what + ": unknown potential model \"" + name +
                     "\" (expected \"linear\", \"hertz\" or \"power\")");
}

}  // namespace bullet_ext
