// Work integrals along a piecewise-smooth path: composite Gauss-Legendre quadrature on a
// partition that contains every kink of the integrand.
//
// Along one leg s ∈ [0, 1] of a path the overlap of two convex bodies changes its shape
// (which vertices, edges and faces bound it) only at events: a vertex of one body crossing a
// face (edge) line of the other, or, in 3D, an edge of one crossing an edge of the other.
// Between two events the overlap measure V(s) is analytic (a polynomial for a translation), so
// its derivatives, the forces, are smooth there and kink only at the events. A Gauss rule on
// each piece between events therefore converges at its full order; for a translation, where
// V is a polynomial of degree 2 (2D) or 3 (3D), an 8-point rule integrates the conservative
// forces exactly and their work is zero up to round-off.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

namespace demos {

// The n-point Gauss-Legendre rule on [-1, 1]: nodes are the roots of P_n (Newton from the
// Chebyshev guesses), weights 2 / ((1 - x²) P_n'(x)²).
struct GaussRule {
  std::vector<double> x, w;
};

inline GaussRule gaussLegendre(int n) {
  GaussRule rule;
  for (int i = 0; i < n; ++i) {
    double x = std::cos(M_PI * (i + 0.75) / (n + 0.5));
    double dp = 0.0;
    for (int iter = 0; iter < 100; ++iter) {
      // P_n(x) and P_n'(x) by the three-term recurrence.
      double p0 = 1.0, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1.0);
      const double dx = p1 / dp;
      x -= dx;
      if (std::abs(dx) < 1e-16) break;
    }
    rule.x.push_back(x);
    rule.w.push_back(2.0 / ((1.0 - x * x) * dp * dp));
  }
  return rule;
}

// Appends to `roots` the sign changes of f on (0, 1): f is sampled at `samples` equal steps and
// each bracket is bisected down to adjacent doubles. Tangencies (no sign change) are not events
// of the overlap's shape and are skipped.
inline void appendSignChanges(const std::function<double(double)>& f, int samples,
                              std::vector<double>& roots) {
  double s0 = 0.0, f0 = f(0.0);
  for (int k = 1; k <= samples; ++k) {
    const double s1 = static_cast<double>(k) / samples;
    const double f1 = f(s1);
    if ((f0 < 0.0 && f1 > 0.0) || (f0 > 0.0 && f1 < 0.0)) {
      double lo = s0, hi = s1, flo = f0;
      for (int iter = 0; iter < 200 && hi - lo > 4e-16; ++iter) {
        const double mid = 0.5 * (lo + hi);
        const double fm = f(mid);
        if ((fm < 0.0) == (flo < 0.0)) {
          lo = mid;
          flo = fm;
        } else {
          hi = mid;
        }
      }
      roots.push_back(0.5 * (lo + hi));
    }
    s0 = s1;
    f0 = f1;
  }
}

// The partition of [0, 1]: the grid k / n and the kinks inside (0, 1), sorted, with points
// closer than 1e-13 merged (a sliver piece adds nothing but round-off).
inline std::vector<double> partition(int n, const std::vector<double>& kinks) {
  std::vector<double> pts;
  for (int k = 0; k <= n; ++k) pts.push_back(static_cast<double>(k) / n);
  for (double s : kinks)
    if (s > 0.0 && s < 1.0) pts.push_back(s);
  std::sort(pts.begin(), pts.end());
  std::vector<double> out;
  for (double s : pts)
    if (out.empty() || s - out.back() > 1e-13) out.push_back(s);
  out.back() = 1.0;
  return out;
}

// ∫ over [a, b] of each component of g (K integrands at once), by `rule`.
template <int K>
void integrate(const GaussRule& rule, double a, double b,
               const std::function<void(double s, double* values)>& g, double* sums) {
  const double half = 0.5 * (b - a), mid = 0.5 * (a + b);
  double v[K];
  for (size_t i = 0; i < rule.x.size(); ++i) {
    g(mid + half * rule.x[i], v);
    for (int k = 0; k < K; ++k) sums[k] += rule.w[i] * half * v[k];
  }
}

// The work of N force laws along one leg s ∈ [0, 1], piece by piece over the partition pts
// (8-point Gauss-Legendre on each piece): rate(s, v) fills v[0..N) with each law's work per
// unit s. W[k] accumulates the work, Wplus[k] its positive part. onGrid(s) is called at s = 0
// and after each piece that ends on the grid k / grid (events fall between grid points), with
// W holding the work up to s.
template <int N>
void legWorkSums(const std::vector<double>& pts, int grid, const std::function<void(double s, double* v)>& rate,
                 double* W, double* Wplus, const std::function<void(double s)>& onGrid) {
  static const GaussRule rule = gaussLegendre(8);
  const auto both = [&](double s, double* v) {
    rate(s, v);
    for (int k = 0; k < N; ++k) v[N + k] = std::max(v[k], 0.0);
  };
  onGrid(0.0);
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    double sums[2 * N] = {};
    integrate<2 * N>(rule, pts[i], pts[i + 1], both, sums);
    for (int k = 0; k < N; ++k) {
      W[k] += sums[k];
      Wplus[k] += sums[N + k];
    }
    const double g = pts[i + 1] * grid;
    if (std::abs(g - std::round(g)) < 1e-9) onGrid(pts[i + 1]);
  }
}

}  // namespace demos
