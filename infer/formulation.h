// What a denoiser's network sees and how its output becomes the estimate (issue 12):
//  - plain (the paper's): one frame's 112 features in, 112 features out;
//  - residual: each frame's 112 features, occluded ones HELD (their last observed value in the
//    sequence, causal; the occlusion encoding until first observed), and its 16 joint visibility
//    flags (1 = tracked, 0 = occluded) in; out 224 = a value offset and a correction per feature,
//    which the residual head (nn/residual_head.h) turns into input + bounded correction for the
//    features the sensor observed and held value + offset for the occluded ones;
//  - either over a window of the last `window` frames (K, oldest first), shifted `lookahead`
//    frames (L) into the future for offline use: frames t - K + 1 + L .. t + L. The window never
//    leaves its sequence: frames before the first are the first frame repeated, frames after the
//    last the last frame repeated.
// The train config's "formulation" section and the model file's "formulation" attribute hold it;
// a model file without it is plain with a window of 1.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/json_config.h"
#include "mocap/filter_settings.h"
#include "nn/residual_head.h"

namespace posemend {

struct Formulation {
  enum class Kind { kPlain, kResidual };
  // How the residual input holds an occluded joint's position (rotations always keep their last
  // observed value): value = its last observed feature; bone = its last observed offset from its
  // parent added to the parent's (held) position of this frame, so that a hidden wrist follows its
  // elbow and a hidden hip the waist (the world-space baseline is mocap/filters.h HoldBoneFilter).
  // interp (offline: needs a look-ahead) = bone, with the offset from the parent interpolated
  // across each gap: an occluded position is its parent's position of that frame plus the offset,
  // linear in time between the offsets observed before and after the gap (before the first
  // observation: the first offset; after the last: the last, i.e. bone). A hidden wrist thus
  // follows its elbow and turns from where it was to where it reappears.
  enum class Hold { kValue, kBone, kInterp };
  Kind kind = Kind::kPlain;
  Hold hold = Hold::kValue;
  // interp: a gap of at most this many frames is interpolated in value instead (the joint's own
  // position features, linearly between the frames around the gap), longer ones by the offset
  // from the parent as above. Under white noise on every joint a one-frame gap is better bridged
  // by the joint's two noisy neighbours in time (half their noise) than by its parent's noisy
  // position plus an offset of four noisy values; over long gaps the parent's motion is what
  // counts. 0 = every gap by the offset (the original interp).
  int interp_value_gap = 0;
  double bound = 0.05;           // residual: the most a correction moves an observed feature (feature units: bone-scale lengths)
  double occluded_bound = 1.0;   // residual: the most an occluded feature moves from its held value
  // residual: an occluded joint's position also takes its parent's whole move (correction, or
  // its own followed move when hidden too; nn/residual_head.h follow), so the offset held from
  // the parent stays attached to the parent's corrected position.
  bool follow_parent = false;
  // Any kind: the estimate's bones are projected onto the lengths the sensor has shown so far in
  // the sequence (mocap/bone_prior.h: the running mean of each bone over the frames that tracked
  // both its ends), after the network and the joint policy, before the filter. A step after the
  // network, not in it: training and its validation MAE do not see it, the ONNX graph leaves it
  // to the caller (the viewer's port applies it), and the joints the policy keeps stay fixed.
  bool project_bones = false;
  // Any kind: the model's own temporal filter after the bone projection (kind none, sg-causal or
  // one-euro: causal ones, so that a stream and a batch run agree), chosen with the model and
  // used wherever the caller does not choose one (denoise and stream without --filter, the C ABI's
  // POSEMEND_FILTER_MODEL, the viewer's port, evaluate's model rows). Kind none: the callers'
  // own defaults, as before it existed.
  FilterSettings filter;
  int window = 1;       // K frames, 1..64
  int lookahead = 0;    // L frames, 0..K-1 (0: causal)

  bool residual() const { return kind == Kind::kResidual; }
  // The paper's network (one frame's 112 features in, 112 out): the rows every path took before
  // the live formulations, and what the C ABI's ABI 3 call posemend_model_run_features takes.
  // (Whatever project_bones says: it is a step after the network.)
  bool is_paper() const { return kind == Kind::kPlain && window == 1 && lookahead == 0; }
  int frame_inputs() const;  // 112, or 128 (residual)
  int inputs() const { return window * frame_inputs(); }
  int outputs() const;       // 112, or 224 (residual)
  // Which of a window's K blocks is the frame being estimated: K - 1 - L (the newest when causal).
  int current_block() const { return window - 1 - lookahead; }
  nn::ResidualHead head() const;
  std::string describe() const;  // "plain", "residual (bound 0.25), window 5"
  // The paper's plain formulation with nothing after the network: what a model file without the
  // formulation attribute means (so save_model writes the attribute for anything else).
  bool is_default() const { return is_paper() && !project_bones && filter.kind == FilterSettings::Kind::kNone; }
  // The filter a caller that chose none runs: the model's own, else `fallback` (kind and parameters).
  FilterSettings filter_or(const FilterSettings& fallback) const { return filter.kind == FilterSettings::Kind::kNone ? fallback : filter; }
};

// The head's follow map for follow_parent (112 entries): each position feature of a joint whose
// parent is a feature joint follows the parent's same axis; the rest (rotations, the waist's
// children) follow none.
std::vector<nn::Index> parent_position_features();

// Reads (and documents) the section; errors name the JSON path.
Formulation read_formulation(ConfigNode& node);
nlohmann::json formulation_to_json(const Formulation& f);

// Which of a frame's 112 features are the sensor's (1) or the occlusion encoding (0): an
// occluded joint's position and rotation, and the rotation of its parent (mocap/noise.h
// rotation_reset_mask).
void observed_features(std::uint16_t occluded, float* out112);

// The causal hold of one sequence (n frames, rows x 112, row-major; out may alias features):
// every feature that observed_features marks occluded takes its last observed value at an
// earlier frame of the sequence, or keeps the occlusion encoding when it was never observed.
// The residual formulation's input; training, denoise and evaluate apply it per sequence.
// The formulation's hold (bone: positions as offsets from the parent; interp: looks at the whole
// sequence, see there) and its interp_value_gap.
void hold_occluded(const float* features, const std::uint16_t* occluded, long n, float* out, const Formulation& f);

// The same, one frame at a time (StreamDenoiser); reset() at a gap starts a new sequence. Causal:
// interp holds as bone here (an interp model has a look-ahead, which streams refuse).
class HoldState {
 public:
  explicit HoldState(Formulation::Hold hold = Formulation::Hold::kValue) : hold_(hold) {}
  void reset() { have_.fill(false); }
  void push(const float* features, std::uint16_t occluded, float* out);  // out: 112, may alias

 private:
  Formulation::Hold hold_;
  std::array<float, 112> last_{};  // the last observed feature (bone: a position is the offset from the parent)
  std::array<bool, 112> have_{};
};

// One frame's block of the network input: its 112 features, then (residual) the 16 visibility
// flags. out: frame_inputs() floats.
void frame_input(const Formulation& f, const float* features, std::uint16_t occluded, float* out);

// The network input of frame t of a sequence of n >= 1 frames (features: n x 112 row-major,
// occluded: n masks), padded at both ends by repeating the end frame. out: inputs() floats.
void window_input(const Formulation& f, const float* features, const std::uint16_t* occluded, long n, long t, float* out);

// What the residual head needs for one assembled network input row (inputs() floats, as
// window_input builds it): x, the current block's 112 features (for a residual model, occluded
// ones already held), and observed (observed_features of the occlusion its 16 flags give: a flag
// below 0.5 is an occluded joint). For a plain model observed is all ones.
void head_inputs_of_row(const Formulation& f, const float* row, float* x112, float* observed112);

}  // namespace posemend
