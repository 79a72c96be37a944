#include "infer/formulation.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"
#include "core/text.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"

namespace posemend {

int Formulation::frame_inputs() const { return kFeatureCount + (residual() ? kFeatureJointCount : 0); }
int Formulation::outputs() const { return residual() ? 2 * kFeatureCount : kFeatureCount; }

nn::ResidualHead Formulation::head() const {
  return nn::ResidualHead{kFeatureCount, static_cast<float>(bound), static_cast<float>(occluded_bound)};
}

std::string Formulation::describe() const {
  std::string s = residual() ? strprintf("residual (bounds %g, %g)", bound, occluded_bound) : "plain";
  if (window > 1 || lookahead > 0) s += strprintf(", window %d", window);
  if (lookahead > 0) s += strprintf(", look-ahead %d", lookahead);
  return s;
}

Formulation read_formulation(ConfigNode& n) {
  Formulation f;
  f.kind = n.choice("kind", "plain", {"plain", "residual"},
                    "plain: the paper's (features in, features out); residual: visibility flags in, a bounded correction for "
                    "tracked joints and the value for occluded ones") == "residual"
               ? Formulation::Kind::kResidual
               : Formulation::Kind::kPlain;
  f.bound = n.number("bound", f.bound, "residual: the most a correction moves a tracked feature (bone-scale units)", 1e-4, 10);
  f.occluded_bound = n.number("occluded_bound", f.occluded_bound,
                              "residual: the most an occluded feature moves from its last observed value (bone-scale units)", 1e-4, 100);
  f.window = static_cast<int>(n.integer("window", f.window, "frames the network sees (K: the frame and the K - 1 before it)", 1, 64));
  f.lookahead = static_cast<int>(n.integer("lookahead", f.lookahead, "frames of look-ahead (L, offline only; 0: causal)", 0, 63));
  if (f.lookahead >= f.window) n.fail("lookahead", strprintf("expected less than the window (%d), got %d", f.window, f.lookahead));
  f.hold = n.choice("hold", "value", {"value", "bone"},
                    "residual: an occluded joint's position is held at its last observed value (value) or at its last "
                    "observed offset from its parent (bone)") == "bone"
               ? Formulation::Hold::kBone
               : Formulation::Hold::kValue;
  if (f.hold == Formulation::Hold::kBone && !f.residual()) n.fail("hold", "bone is for the residual formulation (kind residual)");
  return f;
}

nlohmann::json formulation_to_json(const Formulation& f) {
  return {{"kind", f.residual() ? "residual" : "plain"},
          {"bound", f.bound},
          {"occluded_bound", f.occluded_bound},
          {"window", f.window},
          {"lookahead", f.lookahead},
          {"hold", f.hold == Formulation::Hold::kBone ? "bone" : "value"}};
}

void observed_features(std::uint16_t occluded, float* out) {
  const std::uint16_t reset = rotation_reset_mask(occluded);
  for (int j = 0; j < kFeatureJointCount; ++j) {
    const float pos = (occluded & (1u << j)) ? 0.0f : 1.0f;
    const float rot = (reset & (1u << j)) ? 0.0f : 1.0f;
    float* o = out + j * kFeaturesPerJoint;
    o[0] = o[1] = o[2] = pos;
    o[3] = o[4] = o[5] = o[6] = rot;
  }
}

void HoldState::push(const float* features, std::uint16_t occluded, float* out) {
  float observed[kFeatureCount];
  observed_features(occluded, observed);
  for (int k = 0; k < kFeatureCount; ++k) {
    const auto i = static_cast<std::size_t>(k);
    // bone: a position feature is kept as the offset from the parent's position feature of this
    // frame's output (already written: a parent's feature joint comes before its children's); the
    // waist, the features' origin, is the parent of the torso and the hips.
    const int joint = k / kFeaturesPerJoint, axis = k % kFeaturesPerJoint;
    const int parent = kJointParent[static_cast<std::size_t>(joint + 1)] - 1;  // feature joint, -1: the waist
    const float base = hold_ == Formulation::Hold::kBone && axis < 3 && parent >= 0 ? out[parent * kFeaturesPerJoint + axis] : 0.0f;
    if (observed[k] > 0.0f) {
      last_[i] = features[k] - base;
      have_[i] = true;
      out[k] = features[k];
    } else {
      out[k] = have_[i] ? base + last_[i] : features[k];
    }
  }
}

void hold_occluded(const float* features, const std::uint16_t* occluded, long n, float* out, Formulation::Hold mode) {
  HoldState hold(mode);
  hold.reset();
  for (long t = 0; t < n; ++t)
    hold.push(features + static_cast<std::size_t>(t) * kFeatureCount, occluded[t], out + static_cast<std::size_t>(t) * kFeatureCount);
}

void frame_input(const Formulation& f, const float* features, std::uint16_t occluded, float* out) {
  std::memcpy(out, features, sizeof(float) * kFeatureCount);
  if (!f.residual()) return;
  for (int j = 0; j < kFeatureJointCount; ++j) out[kFeatureCount + j] = (occluded & (1u << j)) ? 0.0f : 1.0f;
}

void window_input(const Formulation& f, const float* features, const std::uint16_t* occluded, long n, long t, float* out) {
  POSEMEND_CHECK(n >= 1 && t >= 0 && t < n, "window_input: frame within its sequence");
  const long first = t - (f.window - 1) + f.lookahead;
  for (int k = 0; k < f.window; ++k) {
    const long i = std::clamp(first + k, 0L, n - 1);
    frame_input(f, features + static_cast<std::size_t>(i) * kFeatureCount, occluded[i], out + static_cast<std::size_t>(k) * f.frame_inputs());
  }
}

void head_inputs_of_row(const Formulation& f, const float* row, float* x, float* observed) {
  const float* block = row + static_cast<std::size_t>(f.current_block()) * static_cast<std::size_t>(f.frame_inputs());
  std::memcpy(x, block, sizeof(float) * kFeatureCount);
  std::uint16_t occluded = 0;
  if (f.residual())
    for (int j = 0; j < kFeatureJointCount; ++j)
      if (!(block[kFeatureCount + j] >= 0.5f)) occluded = static_cast<std::uint16_t>(occluded | (1u << j));
  observed_features(occluded, observed);
}

}  // namespace posemend
