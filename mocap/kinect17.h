// The project's 17-joint skeleton (Kinect17, ../shared/docs/JOINTS.md) and a posed sequence of
// it. The joint order is the network's feature order: feature layout version 1. Internal frame:
// right-handed, metres, y up, subject facing +z, subject's left on +x.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/geometry.h"

namespace posemend {

inline constexpr int kJointCount = 17;
inline constexpr int kFeatureJointCount = 16;            // every joint but the waist
inline constexpr int kFeaturesPerJoint = 7;              // tx ty tz qx qy qz qw
inline constexpr int kFeatureCount = kFeatureJointCount * kFeaturesPerJoint;  // 112
inline constexpr int kFeatureLayoutVersion = 1;

enum Joint : int {
  kWaist = 0, kTorso, kCollar, kNeck, kHead,
  kLeftShoulder, kLeftElbow, kLeftWrist,
  kRightShoulder, kRightElbow, kRightWrist,
  kLeftHip, kLeftKnee, kLeftAnkle,
  kRightHip, kRightKnee, kRightAnkle,
};

inline constexpr std::array<std::string_view, kJointCount> kJointNames = {
    "waist",          "torso",      "collar",      "neck",      "head",      "left_shoulder",
    "left_elbow",     "left_wrist", "right_shoulder", "right_elbow", "right_wrist", "left_hip",
    "left_knee",      "left_ankle", "right_hip",   "right_knee", "right_ankle"};

inline constexpr std::array<int, kJointCount> kJointParent = {
    -1, kWaist, kTorso, kCollar, kNeck, kCollar, kLeftShoulder, kLeftElbow,
    kCollar, kRightShoulder, kRightElbow, kWaist, kLeftHip, kLeftKnee,
    kWaist, kRightHip, kRightKnee};

// The child whose direction a joint's rotation aligns its canonical axis with (-1: a leaf; its
// bone comes from the source, or it inherits its parent's rotation).
inline constexpr std::array<int, kJointCount> kJointChild = {
    kTorso, kCollar, kNeck, kHead, -1, kLeftElbow, kLeftWrist, -1,
    kRightElbow, kRightWrist, -1, kLeftKnee, kLeftAnkle, -1, kRightKnee, kRightAnkle, -1};

// Canonical axes in the internal frame (the paper's Unity axes mirrored in x): spine +y, legs
// -y, left arm +x, right arm -x. The waist's rotation is the body frame itself (identity axis).
Vec3 canonical_axis(int joint);

// Index of a joint name, -1 if unknown.
int joint_index(std::string_view name);

// A posed Kinect17 sequence. Arrays are frame-major: element [f * 17 + j].
struct PoseSequence {
  std::string name;                 // trial or recording name
  double fps = 0;
  int frames = 0;
  std::vector<Vec3> position_m;     // frames x 17, metres, world frame
  std::vector<Quat> rotation;       // frames x 17, global rotation in the aligned convention
  std::vector<float> confidence;    // frames x 17, 0 = occluded / not tracked, else (0, 1]

  static std::size_t at(int frame, int joint) {
    return static_cast<std::size_t>(frame) * kJointCount + static_cast<std::size_t>(joint);
  }
  void resize(int frame_count);
};

}  // namespace posemend
