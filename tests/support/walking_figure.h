// A rigid Kinect17 figure walking forward and turning: arms and legs swing, the body yaws;
// rotations from positions, every joint tracked. Synthetic motion for tests and benchmarks
// (not a recording); callers add occlusions as they need them.
#pragma once

#include <array>
#include <cmath>

#include "mocap/kinect17.h"
#include "mocap/retarget.h"

namespace posemend::test {

// `phase` shifts the motion in time (seconds), so that two calls give different sequences.
inline PoseSequence walking_figure(int frames, double fps = 30, double phase = 0) {
  auto u = [](int i) { return static_cast<std::size_t>(i); };
  PoseSequence s;
  s.name = "synthetic";
  s.fps = fps;
  s.resize(frames);
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps + phase;
    const Quat yaw(Eigen::AngleAxisd(0.4 * std::sin(0.7 * t), Vec3::UnitY()));
    const Vec3 root(0.1 * std::sin(t), 1.0 + 0.02 * std::sin(4 * t), 0.5 * t);
    std::array<Vec3, kJointCount> local;  // body frame, relative to the waist
    local[kWaist] = Vec3::Zero();
    local[kTorso] = Vec3(0, 0.20, 0);
    local[kCollar] = local[kTorso] + Vec3(0, 0.25, 0.01);
    local[kNeck] = local[kCollar] + Vec3(0, 0.10, 0);
    local[kHead] = local[kNeck] + Vec3(0, 0.15, 0.02);
    const double arm = 1.2 + 0.3 * std::sin(2 * t);
    const double leg = 0.4 * std::sin(2 * t);
    for (int side = 0; side < 2; ++side) {
      const double sx = side == 0 ? 1.0 : -1.0;
      const int sh = side == 0 ? kLeftShoulder : kRightShoulder;
      const Vec3 arm_dir = Vec3(sx * std::sin(arm), -std::cos(arm), 0.2 * sx * std::sin(2 * t)).normalized();
      local[u(sh)] = local[kCollar] + Vec3(sx * 0.18, -0.02, 0);
      local[u(sh + 1)] = local[u(sh)] + 0.28 * arm_dir;
      local[u(sh + 2)] = local[u(sh + 1)] + 0.25 * arm_dir;
      const int hip = side == 0 ? kLeftHip : kRightHip;
      const double a = sx * leg;
      local[u(hip)] = Vec3(sx * 0.10, -0.05, 0);
      local[u(hip + 1)] = local[u(hip)] + 0.42 * Vec3(0, -std::cos(a), std::sin(a));
      local[u(hip + 2)] = local[u(hip + 1)] + 0.40 * Vec3(0, -std::cos(a * 0.5), std::sin(a * 0.5) - 0.1).normalized();
    }
    for (int j = 0; j < kJointCount; ++j) {
      s.position_m[PoseSequence::at(f, j)] = root + yaw * local[u(j)];
      s.confidence[PoseSequence::at(f, j)] = 1.0f;
    }
  }
  rotations_from_positions(s);
  return s;
}

}  // namespace posemend::test
