// Training-data augmentation on world-space Kinect17 sequences (`prepare`'s "augment" keys):
// left/right mirroring, per-sequence bone-proportion scaling and playback-speed resampling. Each
// returns a new sequence; none touches confidences (an occluded joint stays occluded).
#pragma once

#include <array>
#include <cstdint>

#include "mocap/kinect17.h"

namespace posemend {

// The joint each joint becomes under a left/right mirror (its own index for the spine and head).
inline constexpr std::array<int, kJointCount> kMirrorJoint = {
    kWaist, kTorso, kCollar, kNeck, kHead, kRightShoulder, kRightElbow, kRightWrist, kLeftShoulder, kLeftElbow, kLeftWrist,
    kRightHip, kRightKnee, kRightAnkle, kLeftHip, kLeftKnee, kLeftAnkle};

// The subject's mirror image: the reflection x -> -x (the subject's left is +x) applied to every
// position and rotation (geometry.h mirror_x: (x, y, z, w) -> (x, -y, -z, w), which keeps the
// aligned convention's canonical axes, since the left arm's +x maps onto the right arm's -x), and
// left and right joints swapped. Sign flips and swaps only, so mirroring twice returns the input
// bit for bit.
PoseSequence mirror_left_right(const PoseSequence& seq);

// Scales each bone (joint j to its parent) by factors[j] (factors[0], the waist, is unused),
// moving each joint's subtree with it; rotations are kept (bone directions do not change).
PoseSequence scale_bones(const PoseSequence& seq, const std::array<double, kJointCount>& factors);

// Bone factors uniform in [1 - max_relative, 1 + max_relative], one per bone, the same for a
// left bone and its right mirror (a body stays symmetric), counter-based on (seed, key).
std::array<double, kJointCount> draw_bone_factors(double max_relative, std::uint64_t seed, std::uint64_t key);

// The motion played `speed` times faster (speed > 1: shorter), resampled at the sequence's own
// frame rate (linear positions, slerp rotations: pose_csv.h resample).
PoseSequence change_speed(const PoseSequence& seq, double speed);

}  // namespace posemend
