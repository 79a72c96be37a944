#include "infer/joint_policy.h"

#include <stdexcept>

#include "core/text.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"

namespace posemend {

void JointPolicy::validate() const {
  if (!(threshold > 0 && threshold <= 1))
    throw std::invalid_argument("joint policy: the confidence threshold must be in (0, 1], got " + std::to_string(threshold));
}

std::uint16_t JointPolicy::replaced(const float* confidence17, std::uint16_t occluded) const {
  switch (kind) {
    case Kind::kAll:
      return static_cast<std::uint16_t>((1u << kFeatureJointCount) - 1);
    case Kind::kOccluded:
      return occluded;
    case Kind::kLowConfidence: {
      auto mask = static_cast<unsigned>(occluded);
      for (int j = 0; j < kFeatureJointCount; ++j)
        if (static_cast<double>(confidence17[j + 1]) < threshold) mask |= 1u << j;
      return static_cast<std::uint16_t>(mask);
    }
  }
  return occluded;
}

std::string JointPolicy::describe() const {
  if (kind != Kind::kLowConfidence) return std::string(kJointPolicyNames.name(kind));
  return strprintf("low-confidence < %g", threshold);
}

void apply_to_joints(const float* input, const float* predicted, std::uint16_t replaced, std::uint16_t occluded, float* out) {
  const std::uint16_t reset = rotation_reset_mask(occluded);
  for (int j = 0; j < kFeatureJointCount; ++j) {
    const int o = j * kFeaturesPerJoint;
    // From `first` on, the joint's features are the prediction's (3 onwards: its rotation).
    const int first = (replaced & (1u << j)) ? 0 : (reset & (1u << j)) ? 3 : kFeaturesPerJoint;
    for (int k = 0; k < kFeaturesPerJoint; ++k) out[o + k] = k >= first ? predicted[o + k] : input[o + k];
  }
}

}  // namespace posemend
