// The pose pipeline: Kinect17 poses <-> the network's 112 features (feature layout version 1).
// Training (train/) and inference (infer/) both call this, and nothing else, to go between
// world poses and features.
//
// Encoding a frame (the paper's section 3.2.2 and 3.3):
//  1. waist-local: subtract the waist position and remove the waist rotation (or, as an option,
//     only its heading: the rotation about the vertical axis y);
//  2. bone-length normalisation, equation (2): p_norm = p_norm_parent + (p - p_parent) / mu.
//     With the waist at the origin this is p_local / mu, mu being the mean of the 16 bone lengths
//     of the sequence's first frame (the paper) or the running median of the per-frame mean over
//     the frames seen so far (what a live sensor allows);
//  3. rotations in the aligned convention (mocap/retarget.h), expressed in the waist frame, on
//     the qw >= 0 hemisphere;
//  4. 16 joints (all but the waist, in Kinect17 order) x [tx, ty, tz, qx, qy, qz, qw].
// Occluded joints (confidence 0) get the noise model's occlusion encoding: position (0, 0, 0),
// rotation (0, 0, 0, 1), and the parent's rotation (0, 0, 0, 1) too, exactly as at training time.
// Decoding is the exact inverse given the per-frame scale and waist transform kept alongside.
#pragma once

#include <cstdint>
#include <vector>

#include "core/enum_names.h"
#include "mocap/kinect17.h"

namespace posemend {

enum class WaistAlignment { kFull, kHeading };   // remove the whole waist rotation, or its yaw only
enum class ScaleMode { kFirstFrame, kRunningMedian };

// The one spelling of each value, as configs, model files, the ONNX metadata and the viewer's
// pipeline.js write them.
inline constexpr EnumNames<WaistAlignment, 2> kWaistAlignmentNames{"alignment", {"full", "heading"}};
inline constexpr EnumNames<ScaleMode, 2> kScaleModeNames{"scale mode", {"first-frame", "running-median"}};

// How poses become features. The defaults are the paper's. JSON: infer/settings_json.h.
struct PipelineSettings {
  WaistAlignment alignment = WaistAlignment::kFull;
  ScaleMode scale = ScaleMode::kFirstFrame;
  // Throws std::invalid_argument when a field holds no value of its enum (a bad cast).
  void validate() const;
};

// What encoding removed from one frame, needed to decode it.
struct FrameTransform {
  Vec3 waist_position_m = Vec3::Zero();
  Quat waist_rotation = Quat::Identity();   // the rotation removed (full, or heading only)
  Quat waist_residual = Quat::Identity();   // waist rotation in the aligned frame (identity for kFull)
  double scale_m = 1;                       // mu, metres
};

// An encoded sequence: features are frames x 112 float32, row-major.
struct EncodedSequence {
  int frames = 0;
  std::vector<float> features;
  std::vector<FrameTransform> transforms;
  std::vector<std::uint16_t> occluded;      // bit i: feature joint i (Kinect17 joint i + 1) occluded
};

// Mean of the 16 bone lengths of frame `f`, counting only bones whose two joints are tracked;
// 0 if none is.
double mean_bone_length(const PoseSequence& seq, int frame);

// The yaw part of a rotation: the rotation about +y that turns +z onto the horizontal
// projection of q * +z (identity when that projection vanishes).
Quat heading_of(const Quat& q);

// Encodes one frame given its scale. `out` receives 112 floats. Returns the occlusion mask.
std::uint16_t encode_frame(const Vec3* position_m, const Quat* rotation, const float* confidence, double scale_m,
                           WaistAlignment alignment, float* out, FrameTransform* transform);

// Decodes 112 features with the transform of their frame into world poses (17 joints; the
// waist from the transform).
void decode_frame(const float* features, const FrameTransform& transform, Vec3* position_m, Quat* rotation);

// Whole-sequence encode/decode. The scale follows settings.scale (running median: frame f uses
// frames 0..f only, so the result equals what StreamEncoder gives live).
EncodedSequence encode_sequence(const PoseSequence& seq, const PipelineSettings& settings);
PoseSequence decode_sequence(const EncodedSequence& enc, const std::vector<float>& features, double fps);

// The live encoder: frames arrive one at a time; the scale is the running median of the
// per-frame mean bone length over the frames seen so far (frames with no tracked bone are
// skipped). A frame whose waist is not tracked reuses the last waist transform.
class StreamEncoder {
 public:
  explicit StreamEncoder(WaistAlignment alignment = WaistAlignment::kFull) : alignment_(alignment) {}
  std::uint16_t push(const Vec3* position_m, const Quat* rotation, const float* confidence, float* out,
                     FrameTransform* transform);
  void reset();
  double scale_m() const;

 private:
  WaistAlignment alignment_;
  std::vector<double> low_, high_;  // max-heap of the lower half, min-heap of the upper half
  FrameTransform last_{};
  bool have_last_ = false;
};

}  // namespace posemend
