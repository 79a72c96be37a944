#include "mocap/geometry.h"

#include <numbers>
#include <cmath>

namespace posemend {

Mat3 axis_rotation(int axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Vec3::Unit(axis)).toRotationMatrix();
}

Mat3 euler_applied_in_order(const Vec3& angles_xyz_rad, std::string_view order) {
  Mat3 r = Mat3::Identity();
  for (const char c : order) {
    const int axis = (c == 'X' || c == 'x') ? 0 : (c == 'Y' || c == 'y') ? 1 : 2;
    r = axis_rotation(axis, angles_xyz_rad[axis]) * r;  // each later rotation is applied after
  }
  return r;
}

Quat shortest_rotation(const Vec3& from, const Vec3& to) {
  const Vec3 a = from.normalized();
  const Vec3 b = to.normalized();
  const double d = a.dot(b);
  if (d < -1.0 + 1e-12) {
    // Half turn about any axis perpendicular to a: pick the one closest to a world axis for
    // determinism.
    Vec3 axis = a.cross(Vec3::UnitX());
    if (axis.squaredNorm() < 1e-12) axis = a.cross(Vec3::UnitY());
    return Quat(Eigen::AngleAxisd(std::numbers::pi, axis.normalized()));
  }
  Quat q = Quat::FromTwoVectors(a, b);
  return positive_hemisphere(q.normalized());
}

double rotation_angle_between(const Quat& a, const Quat& b) {
  // atan2 of the relative rotation's vector and scalar parts: accurate near zero, where
  // acos(|a.b|) loses half the digits.
  const Quat r = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(r.vec().norm(), std::abs(r.w()));
}

double angle_between(const Vec3& a, const Vec3& b) {
  const double na = a.norm(), nb = b.norm();
  if (na == 0 || nb == 0) return 0;
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Quat slerp_shortest(const Quat& a, const Quat& b, double t) {
  Quat bb = a.dot(b) < 0 ? Quat(-b.w(), -b.x(), -b.y(), -b.z()) : b;
  return a.slerp(t, bb).normalized();
}

}  // namespace posemend
