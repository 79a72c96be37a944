// The bone-length prior: a body's bones keep their lengths from frame to frame, while a depth
// sensor's (and the noise model's) displacements change them. BoneLengths keeps each bone's
// running mean length over the frames in which the sensor tracked both of its ends;
// project_bone_lengths moves an estimate's joints so that its bones take those lengths.
//
// Under white noise on every joint this removes the noise's part along the bones (16 of the
// pose's 48 free coordinates); measured in README *Results: the live model*, "The bone-length
// projection". Strictly causal: the lengths of frame t come from frames 0..t only, so offline and
// live runs give the same estimate.
#pragma once

#include <array>
#include <cstdint>

#include "mocap/geometry.h"
#include "mocap/kinect17.h"

namespace posemend {

// Gauss-Seidel sweeps over the 16 bones per projection (about 320 bone updates a frame). On the
// walking figure with 9 mm of white noise per axis (tests/test_bone_prior.cpp) the worst bone ends
// 6.4, 4.4, 1.6, 0.28 and 0.009 mm from its length after 3, 5, 10, 20 and 40 sweeps, the mean
// joint error 11.96, 11.83, 11.74, 11.72 and 11.72 mm (14.28 before).
inline constexpr int kBoneProjectionSweeps = 20;

class BoneLengths {
 public:
  // One frame of 17 joints (any unit, any rigid frame): every bone whose two ends are observed
  // adds its length to its running mean. observed: bit j = joint j was tracked. Non-finite lengths
  // are skipped.
  void observe(const Vec3* position17, std::uint32_t observed);
  // The same with the sensor's confidences (0 = not tracked).
  void observe(const Vec3* position17, const float* confidence17);
  void reset();
  // The bone from kJointParent[j] to joint j (j in 1..16): its mean length so far, 0 while
  // neither end pair has been observed.
  double length(int joint) const;

 private:
  std::array<double, kJointCount> sum_{};
  std::array<long, kJointCount> count_{};
};

// Observed bits (bit j = joint j) from confidences, and from a feature occlusion mask (bit i =
// feature joint i occluded; the waist, not a feature, counts as observed).
std::uint32_t observed_joints(const float* confidence17);
std::uint32_t observed_joints_of_mask(std::uint16_t occluded);

// Moves joints of `position17` so that each bone with a known length (> 0 in `length`, indexed by
// child joint; `scale` divides it: lengths in metres onto a pose in bone-scale units) gets it:
// kBoneProjectionSweeps sweeps over the bones in joint order (parents first), each bone's
// length error split equally between its two ends when both may move, all of it on the one
// that may otherwise. The waist (joint 0) and the joints in `fixed` (bit j = joint j) never move.
// A bone of (near) zero length has no direction and is left alone.
void project_bone_lengths(Vec3* position17, const BoneLengths& length, double scale, std::uint32_t fixed);

// The same on one row of 112 network features (positions relative to the waist, which is the
// origin, divided by the frame's scale in metres; rotations untouched). fixed: bit i = feature
// joint i keeps its position.
void project_feature_bones(float* features112, const BoneLengths& length, double scale_m, std::uint16_t fixed);

}  // namespace posemend
