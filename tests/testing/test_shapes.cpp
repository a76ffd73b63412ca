#include "testing/test_shapes.h"

#include <cmath>

namespace bullet_ext::testing {

Mat3 randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

Mat3 rotationAbout(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

Pose3 randomPose(std::mt19937& rng, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread);
  return {randomRotation(rng), Vec3(u(rng), u(rng), u(rng))};
}

std::vector<Vec3> randomHullPoints(std::mt19937& rng, int n, const Vec3& radii) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i) {
    Vec3 d(g(rng), g(rng), g(rng));
    pts.push_back(radii.cwiseProduct(d.normalized()));
  }
  return pts;
}

ConvexPolyhedron randomHull(std::mt19937& rng, int n, const Vec3& radii) {
  return makeConvexHull(randomHullPoints(rng, n, radii), "random hull");
}

ConvexPolygon randomPolygon(std::mt19937& rng, int n, const Vec2& radii) {
  std::uniform_real_distribution<double> u(0.0, 2 * M_PI);
  std::vector<double> angles;
  for (int i = 0; i < n; ++i) angles.push_back(u(rng));
  std::sort(angles.begin(), angles.end());
  std::vector<Vec2> v;
  for (double a : angles) v.emplace_back(radii.x() * std::cos(a), radii.y() * std::sin(a));
  return makePolygon(v, "random polygon");
}

Pose3 overlappingPose(std::mt19937& rng, const ConvexPolyhedron& A, const ConvexPolyhedron& B,
                      double lo, double hi) {
  const double Vmin = std::min(A.volume, B.volume);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const Mat3 R = randomRotation(rng);
    std::normal_distribution<double> g(0.0, 1.0);
    const Vec3 dir = Vec3(g(rng), g(rng), g(rng)).normalized();
    // Bisect the distance along dir for a volume inside [lo, hi] * Vmin.
    double near = 0.0, far = A.boundingRadius + B.boundingRadius + (A.boundingCenter.norm() + B.boundingCenter.norm());
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (near + far);
      const Pose3 X(R, A.centroid + mid * dir - R * B.centroid);
      const double V = computeOverlap3(A, B, X).volume / Vmin;
      if (V >= lo && V <= hi) return X;
      if (V > hi) near = mid; else far = mid;
    }
  }
  return Pose3();
}

Pose2 overlappingPose2(std::mt19937& rng, const ConvexPolygon& A, const ConvexPolygon& B, double lo,
                       double hi) {
  const double Amin = std::min(A.area, B.area);
  std::uniform_real_distribution<double> u(0.0, 2 * M_PI);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const double angle = u(rng);
    const double phi = u(rng);
    const Vec2 dir(std::cos(phi), std::sin(phi));
    const Mat2 R = Pose2(angle, Vec2::Zero()).R;
    double near = 0.0, far = A.boundingRadius + B.boundingRadius + A.boundingCenter.norm() + B.boundingCenter.norm();
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (near + far);
      const Pose2 X(R, A.centroid + mid * dir - R * B.centroid);
      const double a = computeOverlap2(A, B, X).area / Amin;
      if (a >= lo && a <= hi) return X;
      if (a > hi) near = mid; else far = mid;
    }
  }
  return Pose2();
}

ConvexPolyhedron transformed(const ConvexPolyhedron& P, const Pose3& X) {
  std::vector<Vec3> v;
  for (const Vec3& p : P.vertices) v.push_back(X * p);
  std::vector<std::vector<int>> faces;
  for (int f = 0; f < P.numFaces(); ++f) faces.emplace_back(P.face(f), P.face(f) + P.faceSize(f));
  return makePolyhedronFromFaces(v, faces, "transformed");
}

}  // namespace bullet_ext::testing
