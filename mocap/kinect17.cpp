#include "mocap/kinect17.h"

namespace posemend {

Vec3 canonical_axis(int joint) {
  switch (joint) {
    case kLeftShoulder: case kLeftElbow: case kLeftWrist: return Vec3::UnitX();
    case kRightShoulder: case kRightElbow: case kRightWrist: return -Vec3::UnitX();
    case kLeftHip: case kLeftKnee: case kLeftAnkle:
    case kRightHip: case kRightKnee: case kRightAnkle: return -Vec3::UnitY();
    default: return Vec3::UnitY();
  }
}

int joint_index(std::string_view name) {
  for (int i = 0; i < kJointCount; ++i)
    if (kJointNames[static_cast<std::size_t>(i)] == name) return i;
  return -1;
}

void PoseSequence::resize(int frame_count) {
  frames = frame_count;
  const std::size_t n = static_cast<std::size_t>(frame_count) * kJointCount;
  position_m.assign(n, Vec3::Zero());
  rotation.assign(n, Quat::Identity());
  confidence.assign(n, 1.0f);
}

}  // namespace posemend
