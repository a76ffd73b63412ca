// Moments of uniform solids from their simplices: a tetrahedron (0, a, b, c) of signed
// volume V = det[a b c] / 6 has ∫ x xᵀ dV = V/20 (a aᵀ + b bᵀ + c cᵀ + s sᵀ), s = a + b + c,
// and a triangle (0, a, b) of signed area A = (a × b) / 2 has ∫ x xᵀ dA = A/12 (a aᵀ + b bᵀ +
// s sᵀ), s = a + b. Sums are taken about a point inside the solid (the library's centroid)
// for precision, then moved to the exact centroid of the sum.
#include "mass_properties.h"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace run_scene {

using bullet_ext::Mat3;
using bullet_ext::Pose3;
using bullet_ext::Vec2;
using bullet_ext::Vec3;

namespace {

// Moves a second moment taken about a point p to the centroid c of the solid: with
// d = c - p, ∫ (x-c)(x-c)ᵀ = ∫ (x-p)(x-p)ᵀ - V d dᵀ.
SolidMoments fromSums(double volume, const Vec3& firstAboutP, const Mat3& secondAboutP,
                      const Vec3& p) {
  SolidMoments m;
  m.volume = volume;
  const Vec3 d = firstAboutP / volume;
  m.centroid = p + d;
  m.second = secondAboutP - volume * d * d.transpose();
  m.second = 0.5 * (m.second + m.second.transpose());
  return m;
}

}  // namespace

SolidMoments boxMoments(const Vec3& h) {
  SolidMoments m;
  m.volume = 8.0 * h.x() * h.y() * h.z();
  m.centroid = Vec3::Zero();
  m.second = (m.volume / 3.0) * h.cwiseProduct(h).asDiagonal();
  return m;
}

SolidMoments polyhedronMoments(const bullet_ext::ConvexPolyhedron& P) {
  const Vec3 p = P.centroid;
  double volume = 0.0;
  Vec3 first = Vec3::Zero();
  Mat3 second = Mat3::Zero();
  for (int f = 0; f < P.numFaces(); ++f) {
    const int* face = P.face(f);
    const Vec3 a = P.vertices[face[0]] - p;
    for (int i = 1; i + 1 < P.faceSize(f); ++i) {
      const Vec3 b = P.vertices[face[i]] - p;
      const Vec3 c = P.vertices[face[i + 1]] - p;
      const double V = a.dot(b.cross(c)) / 6.0;  // counter-clockwise from outside: positive
      const Vec3 s = a + b + c;
      volume += V;
      first += V * s / 4.0;
      second += (V / 20.0) *
                (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
    }
  }
  return fromSums(volume, first, second, p);
}

SolidMoments polygonMoments(const bullet_ext::ConvexPolygon& P) {
  const Vec2 p = P.centroid;
  double area = 0.0;
  Vec2 first = Vec2::Zero();
  Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
  const int n = P.numVertices();
  for (int i = 0; i < n; ++i) {
    const Vec2 a = P.vertices[i] - p;
    const Vec2 b = P.vertices[(i + 1) % n] - p;
    const double A = bullet_ext::cross2(a, b) / 2.0;
    const Vec2 s = a + b;
    area += A;
    first += A * s / 3.0;
    second += (A / 12.0) * (a * a.transpose() + b * b.transpose() + s * s.transpose());
  }
  Vec3 first3 = Vec3::Zero();
  first3.head<2>() = first;
  Mat3 second3 = Mat3::Zero();
  second3.topLeftCorner<2, 2>() = second;
  return fromSums(area, first3, second3, Vec3(p.x(), p.y(), 0.0));
}

SolidMoments transformed(const SolidMoments& m, const Pose3& X) {
  SolidMoments t;
  t.volume = m.volume;
  t.centroid = X * m.centroid;
  t.second = X.R * m.second * X.R.transpose();
  return t;
}

SolidMoments combined(const SolidMoments& a, const SolidMoments& b) {
  SolidMoments m;
  m.volume = a.volume + b.volume;
  m.centroid = (a.volume * a.centroid + b.volume * b.centroid) / m.volume;
  const Vec3 da = a.centroid - m.centroid, db = b.centroid - m.centroid;
  m.second = a.second + a.volume * da * da.transpose() + b.second + b.volume * db * db.transpose();
  return m;
}

Mat3 inertiaTensor(const SolidMoments& m, double mass) {
  const double density = mass / m.volume;
  return density * (m.second.trace() * Mat3::Identity() - m.second);
}

PrincipalFrame principalFrame(const SolidMoments& m, double mass) {
  PrincipalFrame f;
  const Mat3 J = inertiaTensor(m, mass);
  f.X_UC = Pose3(Mat3::Identity(), m.centroid);
  const Mat3 off = J - Mat3(J.diagonal().asDiagonal());
  if (off.cwiseAbs().maxCoeff() <= 1e-12 * J.trace()) {
    f.moments = J.diagonal();
    return f;
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(J);
  Mat3 Q = eig.eigenvectors();
  if (Q.determinant() < 0) Q.col(2) = -Q.col(2);  // a proper rotation
  f.X_UC.R = Q;
  f.moments = eig.eigenvalues();
  return f;
}

}  // namespace run_scene
