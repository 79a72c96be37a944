// Which joints the network's estimate replaces (`--apply`, posemend_options.apply): all of them
// (the default), only the occluded ones (the sensor's confidence 0: every tracked joint keeps the
// sensor's value exactly), or the ones whose confidence is below a threshold. `evaluate` reports
// the "occluded only" variant of every model; on joints the sensor tracks well the classic
// filters can beat the network, and this is how a user keeps them.
#pragma once

#include <cstdint>
#include <string>

#include "core/enum_names.h"

namespace posemend {

struct JointPolicy {
  enum class Kind { kAll, kOccluded, kLowConfidence };
  Kind kind = Kind::kAll;
  double threshold = 0.5;  // kLowConfidence: joints with confidence below it are replaced

  // Throws std::invalid_argument unless threshold is in (0, 1] (whatever the kind, so that a bad
  // option is refused before it matters).
  void validate() const;
  // The joints replaced in one frame, bit i: feature joint i (Kinect17 joint i + 1), from the
  // frame's 17 confidences and its occlusion mask (confidence 0).
  std::uint16_t replaced(const float* confidence17, std::uint16_t occluded) const;
  std::string describe() const;  // "all", "occluded", "low-confidence < 0.5"
};

inline constexpr EnumNames<JointPolicy::Kind, 3> kJointPolicyNames{"joint policy", {"all", "occluded", "low-confidence"}};

// One feature row (112) with the estimate applied to some joints: the features of the joints in
// `replaced` become the prediction's, and so do the rotation features the occlusion encoding
// reset (mocap/noise.h rotation_reset_mask(occluded): they hold no sensor value); every other
// feature keeps the input's. out may alias input or predicted.
void apply_to_joints(const float* input, const float* predicted, std::uint16_t replaced, std::uint16_t occluded, float* out);

}  // namespace posemend
