// Fixed-size Eigen types and rigid poses shared by every kernel.
//
// Frames follow the monogram notation: X_AB is the pose of frame B in frame A, so that
// p_AQ_A = X_AB * p_BQ_B maps a point Q from B's coordinates to A's. Rotations are
// proper orthonormal matrices; the kernels do not re-orthonormalise them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <stdexcept>
#include <string>

namespace bullet_ext {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;

// The error every validating builder and the API boundary throw: the message names the
// problem and the input. Kernels themselves never throw.
class InvalidInput : public std::invalid_argument {
 public:
  explicit InvalidInput(const std::string& what) : std::invalid_argument(what) {}
};

// The sizes and coordinates the kernels support: volumes are cubes of sizes and forces
// products of volumes and areas, and within this range they stay finite and normal.
inline constexpr double kMaxLength = 1e50;
inline constexpr double kMinLength = 1e-50;

// Throws InvalidInput ("<what> must be a positive, finite length within [1e-50, 1e50], got x")
// unless kMinLength <= x <= kMaxLength.
void validateLength(double x, const std::string& what);

// 2D cross product: the z component of (a, 0) x (b, 0).
inline double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// A rigid pose in 3D: p_AQ = R * p_BQ + p for X_AB.
struct Pose3 {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();

  Pose3() = default;
  Pose3(const Mat3& rotation, const Vec3& translation) : R(rotation), p(translation) {}
  // From a unit quaternion (Eigen stores w separately; pass it normalised).
  Pose3(const Eigen::Quaterniond& q, const Vec3& translation)
      : R(q.toRotationMatrix()), p(translation) {}

  Vec3 operator*(const Vec3& p_B) const { return R * p_B + p; }
  Pose3 operator*(const Pose3& X_BC) const { return {R * X_BC.R, R * X_BC.p + p}; }
  Pose3 inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
};

// A rigid pose in 2D: rotation by `angle` (radians, counter-clockwise) then translation.
struct Pose2 {
  Mat2 R = Mat2::Identity();
  Vec2 p = Vec2::Zero();

  Pose2() = default;
  Pose2(double angle, const Vec2& translation) : p(translation) {
    const double c = std::cos(angle), s = std::sin(angle);
    R << c, -s, s, c;
  }
  Pose2(const Mat2& rotation, const Vec2& translation) : R(rotation), p(translation) {}

  Vec2 operator*(const Vec2& p_B) const { return R * p_B + p; }
  Pose2 operator*(const Pose2& X_BC) const { return {R * X_BC.R, R * X_BC.p + p}; }
  Pose2 inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
};

// X_AB from two world poses, computed so that far-from-origin bodies keep their precision
// (the translation difference is taken before the rotation).
inline Pose3 relativePose(const Pose3& X_WA, const Pose3& X_WB) {
  return {X_WA.R.transpose() * X_WB.R, X_WA.R.transpose() * (X_WB.p - X_WA.p)};
}
inline Pose2 relativePose(const Pose2& X_WA, const Pose2& X_WB) {
  return {X_WA.R.transpose() * X_WB.R, X_WA.R.transpose() * (X_WB.p - X_WA.p)};
}

}  // namespace bullet_ext
