// Rotation helpers shared by the formats, retargeting and the pose pipeline. Right-handed
// frames, column vectors, angles in radians unless a name says _deg.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string_view>

namespace posemend {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

// Elementary rotation about axis 0 (x), 1 (y) or 2 (z).
Mat3 axis_rotation(int axis, double angle_rad);

// Euler angles applied in `order` (e.g. "XYZ": X first, then Y, then Z: the Acclaim
// convention, R = R_Z * R_Y * R_X). angles_xyz_rad is indexed by axis (x, y, z) whatever the
// order. `order` is three distinct letters from XYZ (either case); callers validate it.
Mat3 euler_applied_in_order(const Vec3& angles_xyz_rad, std::string_view order);

// The same quaternion on the qw >= 0 hemisphere (q and -q are the same rotation).
inline Quat positive_hemisphere(const Quat& q) {
  return q.w() < 0 ? Quat(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

// The shortest rotation taking unit-or-not vector `from` onto `to`. Antiparallel vectors get a
// half turn about an axis perpendicular to `from` (deterministic choice).
Quat shortest_rotation(const Vec3& from, const Vec3& to);

// Angle between two rotations in radians, in [0, pi].
double rotation_angle_between(const Quat& a, const Quat& b);

// Angle between two vectors in radians (0 when either is zero).
double angle_between(const Vec3& a, const Vec3& b);

// The mirror of the x axis that maps this project's right-handed frame to Unity's left-handed
// one (the paper's equation (1)): positions (x, y, z) -> (-x, y, z), quaternions
// (x, y, z, w) -> (x, -y, -z, w). It is its own inverse.
inline Vec3 mirror_x(const Vec3& p) { return {-p.x(), p.y(), p.z()}; }
inline Quat mirror_x(const Quat& q) { return Quat(q.w(), q.x(), -q.y(), -q.z()); }

// Spherical linear interpolation on the shortest arc.
Quat slerp_shortest(const Quat& a, const Quat& b, double t);

}  // namespace posemend
