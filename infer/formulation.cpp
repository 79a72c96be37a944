#include "infer/formulation.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"
#include "core/text.h"
#include "infer/settings_json.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"

namespace posemend {

namespace {
constexpr EnumNames<Formulation::Kind, 2> kKindNames{"formulation", {"plain", "residual"}};
constexpr EnumNames<Formulation::Hold, 3> kHoldNames{"hold", {"value", "bone", "interp"}};
}  // namespace

int Formulation::frame_inputs() const { return kFeatureCount + (residual() ? kFeatureJointCount : 0); }
int Formulation::outputs() const { return residual() ? 2 * kFeatureCount : kFeatureCount; }

nn::ResidualHead Formulation::head() const {
  nn::ResidualHead h{kFeatureCount, static_cast<float>(bound), static_cast<float>(occluded_bound), {}};
  if (follow_parent) h.follow = parent_position_features();
  return h;
}

std::vector<nn::Index> parent_position_features() {
  std::vector<nn::Index> follow(static_cast<std::size_t>(kFeatureCount), -1);
  for (int joint = 0; joint < kFeatureJointCount; ++joint) {
    const int parent = kJointParent[static_cast<std::size_t>(joint + 1)] - 1;  // feature joint, -1: the waist
    if (parent < 0) continue;
    for (int axis = 0; axis < 3; ++axis)
      follow[static_cast<std::size_t>(joint * kFeaturesPerJoint + axis)] = parent * kFeaturesPerJoint + axis;
  }
  return follow;
}

std::string Formulation::describe() const {
  std::string s = residual() ? strprintf("residual (bounds %g, %g)", bound, occluded_bound) : "plain";
  if (follow_parent) s += ", following parents";
  if (interp_value_gap > 0) s += strprintf(", gaps of %d or fewer frames interpolated in value", interp_value_gap);
  if (window > 1 || lookahead > 0) s += strprintf(", window %d", window);
  if (lookahead > 0) s += strprintf(", look-ahead %d", lookahead);
  if (project_bones) s += ", bones projected";
  if (filter.kind == FilterSettings::Kind::kOneEuro)
    s += strprintf(", One Euro %g/%g/%g after", filter.one_euro.min_cutoff_hz, filter.one_euro.beta, filter.one_euro.d_cutoff_hz);
  if (filter.kind == FilterSettings::Kind::kSgCausal) s += strprintf(", causal Savitzky-Golay %d/%d after", filter.sg_window, filter.sg_order);
  return s;
}

Formulation read_formulation(ConfigNode& n) {
  Formulation f;
  f.kind = read_enum(n, "kind", f.kind, kKindNames,
                     "plain: the paper's (features in, features out); residual: visibility flags in, a bounded correction for "
                     "tracked joints and the value for occluded ones");
  f.bound = n.number("bound", f.bound, "residual: the most a correction moves a tracked feature (bone-scale units)", 1e-4, 10);
  f.occluded_bound = n.number("occluded_bound", f.occluded_bound,
                              "residual: the most an occluded feature moves from its last observed value (bone-scale units)", 1e-4, 100);
  f.window = static_cast<int>(n.integer("window", f.window, "frames the network sees (K: the frame and the K - 1 before it)", 1, 64));
  f.lookahead = static_cast<int>(n.integer("lookahead", f.lookahead, "frames of look-ahead (L, offline only; 0: causal)", 0, 63));
  if (f.lookahead >= f.window) n.fail("lookahead", strprintf("expected less than the window (%d), got %d", f.window, f.lookahead));
  f.hold = read_enum(n, "hold", f.hold, kHoldNames,
                     "residual: an occluded joint's position is held at its last observed value (value), at its last "
                     "observed offset from its parent (bone), or, offline, interpolated between its last and next "
                     "observed values (interp, needs a lookahead)");
  if (f.hold != Formulation::Hold::kValue && !f.residual())
    n.fail("hold", std::string(kHoldNames.name(f.hold)) + " is for the residual formulation (kind residual)");
  if (f.hold == Formulation::Hold::kInterp && f.lookahead < 1)
    n.fail("hold", "interp looks at the rest of the sequence: it is for offline models, with a lookahead of at least 1");
  f.interp_value_gap = static_cast<int>(n.integer("interp_value_gap", f.interp_value_gap,
                                                  "interp: gaps of at most this many frames are interpolated in value (the "
                                                  "joint's own position), longer ones by the offset from the parent; 0: all by the offset",
                                                  0, 64));
  if (f.interp_value_gap > 0 && f.hold != Formulation::Hold::kInterp)
    n.fail("interp_value_gap", strprintf("%d is for the interp hold (hold interp)", f.interp_value_gap));
  f.follow_parent = n.boolean("follow_parent", f.follow_parent,
                              "residual: an occluded joint's position also takes its parent's whole move, so that the "
                              "offset held from the parent stays attached to the corrected parent");
  if (f.follow_parent && !f.residual()) n.fail("follow_parent", "true is for the residual formulation (kind residual)");
  f.project_bones = n.boolean("project_bones", f.project_bones,
                              "the estimate's bones are projected onto the lengths the sensor has shown so far in the "
                              "sequence (the running mean of each tracked bone), after the network and the joint policy");
  ConfigNode filter = n.child("filter");  // the model's own filter (kind none: the caller's default)
  f.filter = read_filter_settings(filter);
  filter.finish();
  if (f.filter.kind == FilterSettings::Kind::kSg)
    filter.fail("kind", "\"sg\" looks ahead; a model's own filter is causal: none, sg-causal or one-euro");
  return f;
}

nlohmann::json formulation_to_json(const Formulation& f) {
  nlohmann::json j = {{"kind", kKindNames.name(f.kind)},
                      {"bound", f.bound},
                      {"occluded_bound", f.occluded_bound},
                      {"window", f.window},
                      {"lookahead", f.lookahead},
                      {"hold", kHoldNames.name(f.hold)}};
  if (f.follow_parent) j["follow_parent"] = true;  // written only when on: earlier models' bytes stay
  if (f.interp_value_gap > 0) j["interp_value_gap"] = f.interp_value_gap;  // the same
  if (f.project_bones) j["project_bones"] = true;                            // the same
  if (f.filter.kind != FilterSettings::Kind::kNone) j["filter"] = filter_settings_to_json(f.filter);  // the same
  return j;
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
    const bool bone = hold_ != Formulation::Hold::kValue;  // interp's causal part is bone
    const float base = bone && axis < 3 && parent >= 0 ? out[parent * kFeaturesPerJoint + axis] : 0.0f;
    if (observed[k] > 0.0f) {
      last_[i] = features[k] - base;
      have_[i] = true;
      out[k] = features[k];
    } else {
      out[k] = have_[i] ? base + last_[i] : features[k];
    }
  }
}

namespace {

// interp's second pass over the bone-held frames: each run of frames in which a joint is occluded
// gets its three position features as its parent's position of that frame plus an offset from
// the parent, interpolated linearly between the offsets observed at the frames around the run
// (the first observed one before a sequence's first observation, the last one after its last:
// the bone hold again, on the parent's final positions). Joints go in feature order, so a
// parent's frames are final before its children's; the waist is the features' origin. Only
// observed values are read back: out holds them unchanged. A run of at most value_gap frames
// with observations on both sides is interpolated in value instead: the joint's own position
// features, linearly between those two frames.
void interpolate_occluded_positions(const std::uint16_t* occluded, long n, int value_gap, float* out) {
  auto at = [out](long t, int k) -> float& { return out[static_cast<std::size_t>(t) * kFeatureCount + static_cast<std::size_t>(k)]; };
  for (int j = 0; j < kFeatureJointCount; ++j) {
    const auto bit = static_cast<std::uint16_t>(1u << j);
    const int parent = kJointParent[static_cast<std::size_t>(j + 1)] - 1;  // feature joint, -1: the waist
    const auto base = [&](long t, int axis) { return parent >= 0 ? at(t, parent * kFeaturesPerJoint + axis) : 0.0f; };
    long t = 0;
    while (t < n) {
      if (!(occluded[t] & bit)) {
        ++t;
        continue;
      }
      long end = t;
      while (end < n && (occluded[end] & bit)) ++end;
      const long before = t - 1;  // observed, or -1 at a sequence's start
      if (before >= 0 && end < n && end - t <= value_gap) {
        for (int axis = 0; axis < 3; ++axis) {
          const int k = j * kFeaturesPerJoint + axis;
          const float v_before = at(before, k), v_after = at(end, k);
          for (long u = t; u < end; ++u)
            at(u, k) = v_before + static_cast<float>(u - before) / static_cast<float>(end - before) * (v_after - v_before);
        }
      } else if (before >= 0 || end < n) {
        for (int axis = 0; axis < 3; ++axis) {
          const int k = j * kFeaturesPerJoint + axis;
          const float off_before = before >= 0 ? at(before, k) - base(before, axis) : 0.0f;
          const float off_after = end < n ? at(end, k) - base(end, axis) : 0.0f;
          for (long u = t; u < end; ++u) {
            float off = before < 0 ? off_after : off_before;
            if (before >= 0 && end < n)
              off = off_before + static_cast<float>(u - before) / static_cast<float>(end - before) * (off_after - off_before);
            at(u, k) = base(u, axis) + off;
          }
        }
      }
      t = end;
    }
  }
}

}  // namespace

void hold_occluded(const float* features, const std::uint16_t* occluded, long n, float* out, const Formulation& f) {
  HoldState hold(f.hold);
  hold.reset();
  for (long t = 0; t < n; ++t)
    hold.push(features + static_cast<std::size_t>(t) * kFeatureCount, occluded[t], out + static_cast<std::size_t>(t) * kFeatureCount);
  if (f.hold == Formulation::Hold::kInterp) interpolate_occluded_positions(occluded, n, f.interp_value_gap, out);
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
