// Running a trained model on poses: the inference side of the one pose pipeline
// (mocap/pipeline.h), the network (nn/) and the temporal filters (mocap/savgol.h,
// mocap/filters.h). Offline for whole sequences, and a strictly causal streaming form.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>

#include "infer/formulation.h"
#include "infer/half_model.h"
#include "infer/joint_policy.h"
#include "infer/model_file.h"
#include "mocap/bone_prior.h"
#include "mocap/filter_settings.h"
#include "mocap/kinect17.h"
#include "mocap/pipeline.h"
#include "mocap/savgol.h"

namespace posemend {

// The weights live streaming uses at batch 1: fp32 as trained, or a reduced copy (fp16 or bf16:
// half the bytes read per frame; int8 with per-row scales: a quarter; fp32 arithmetic throughout;
// infer/half_model.h). On the paper's network fp16 costs about 1e-3 in the outputs and 0.0005% in
// MAE; measured in benchmarks/bench_half_latency.cpp (int8 too). Offline and batched runs use
// fp32 unless the Denoiser is made with WeightUse::kEverywhere (`denoise --precision`, the C ABI's
// posemend_model_open_precision): then they run the reduced copy too, one row at a time.
// w8a8: the int8 weights with each Dense's input quantised to int8 too (one scale per vector;
// integer products: AVX512-VNNI, else AVX2, else a portable loop; infer/half_model.h).
enum class WeightPrecision { kFp32, kFp16, kBf16, kInt8, kW8a8 };
WeightPrecision parse_weight_precision(const std::string& s);  // fp32 | fp16 | bf16 | int8 | w8a8; std::invalid_argument
const char* to_string(WeightPrecision p);
// Where a reduced precision applies: to StreamDenoiser only, or to every run of the network.
enum class WeightUse { kStreaming, kEverywhere };

class Denoiser {
 public:
  explicit Denoiser(ModelFile model, WeightPrecision streaming = WeightPrecision::kFp32,
                    WeightUse use = WeightUse::kStreaming);
  // An HDF5 model file or a deployment artifact (load_model tells them apart; posemend_infer).
  // The HDF5-free runtime builds one from read_artifact (infer/artifact.h) instead.
  static Denoiser load(const std::string& path, WeightPrecision streaming = WeightPrecision::kFp32,
                       WeightUse use = WeightUse::kStreaming) {
    return Denoiser(load_model(path), streaming, use);
  }
  // The half-size copy used by StreamDenoiser, or null for fp32.
  const HalfModel* half() const { return half_ ? &*half_ : nullptr; }

  const ModelFile& model() const { return model_; }
  const Formulation& formulation() const { return model_.formulation; }
  // The pipeline the model was trained with (alignment, scale), from the model file.
  const PipelineSettings& pipeline() const { return pipeline_; }
  double fps() const { return fps_; }

  // The network, and for a residual model its head, on assembled input rows: rows x
  // formulation().inputs() floats in (each row the window of K frame blocks that window_input
  // builds, oldest first; infer/formulation.h), rows x 112 estimated features out (row-major).
  // A residual row's head takes x and the visibility from the row's current-frame block
  // (head_inputs_of_row). For the paper's network both widths are 112: raw features in and out.
  // in and out may be the same buffer. Throws std::invalid_argument, naming both sizes, when
  // they are not whole rows of those widths. Thread-safe with one workspace per thread. With
  // WeightUse::kEverywhere and a reduced precision: the half() copy, row by row.
  void run_features(std::span<const float> in, std::span<float> out, nn::Workspace& ws) const;

  // Any formulation on ONE sequence in time order: features rows x 112 (row-major), occluded one
  // mask per row (bit i: feature joint i), out rows x 112 (may not alias features). Each frame's
  // window stays inside the sequence (infer/formulation.h). Thread-safe with one workspace per thread.
  void run_sequence(std::span<const float> features, std::span<const std::uint16_t> occluded, std::span<float> out,
                    nn::Workspace& ws) const;

  // One frame from its assembled network input (formulation().inputs() floats), its features x
  // (112) and occlusion mask: the network (fp32, or the half copy when given) and the head.
  // out: 112 floats. raw: caller-owned scratch (grown to formulation().outputs()).
  void run_frame(const float* input, const float* x, std::uint16_t occluded, float* out, std::vector<float>& raw,
                 nn::Workspace& ws, const HalfModel* half, HalfModel::Scratch* half_scratch) const;

  // A whole sequence: encode (joints with confidence 0 get the occlusion encoding), network,
  // the joint policy (which joints take the network's estimate; the others keep the input's
  // features), filter, decode. `settings` overrides the model's pipeline (e.g. running median for
  // a sensor recording). The result has confidence 1 everywhere: every joint is an estimate (the
  // network's, or the sensor's own where the policy keeps it). A formulation with project_bones
  // projects each frame's estimate onto the bone lengths of frames 0..t (the joints the policy
  // keeps stay fixed), as the stream does.
  PoseSequence denoise(const PoseSequence& in, const FilterSettings& filter, const PipelineSettings* settings = nullptr,
                       const JointPolicy& policy = {}) const;

 private:
  ModelFile model_;
  PipelineSettings pipeline_;
  double fps_ = 30;
  std::optional<HalfModel> half_;
  bool half_offline_ = false;  // WeightUse::kEverywhere: run_features runs half_ too

  void run_features_half(std::span<const float> in, std::span<float> out) const;
};

// What StreamDenoiser::push did with a frame.
//  - kOk: denoised.
//  - kFilterReset: denoised, but the filter step would have given a non-finite value (an
//    overflow in its state), so the filter was reset and restarted from this frame.
//  - kDropped: the frame encodes to, or the network returns, non-finite values (e.g. a skeleton
//    so small that the running-median scale makes its features overflow float): nothing of it
//    reached the filter, and the output is the last answered frame again (on a first frame, the
//    input, with rotations as given). The caller should report the frame as not answered.
enum class StreamPushResult { kOk, kFilterReset, kDropped };

// Frame-by-frame denoising for live use: the scale is the running median of the frames seen so
// far (StreamEncoder), the filter is causal (sg is treated as sg-causal), nothing looks ahead.
// A windowed model keeps the last K frames' network inputs in a ring; after reset(), a dropped
// frame or a frame without any tracked joint (the body was lost), the window starts afresh with
// the next frame repeated K times, as training pads a sequence's first frames. A model with
// look-ahead (L > 0) is refused (std::invalid_argument): it runs offline only.
// `stream_fps` is the rate the frames arrive at, which the One Euro filter's cutoffs (in Hz)
// depend on; 0 = the model's frame rate (what the offline denoise uses for a source at that rate).
// Invariant: no state (scale median, filter) ever holds a non-finite value, whatever is pushed.
class StreamDenoiser {
 public:
  // `policy`: which joints take the network's estimate (the others keep the frame's own, before
  // the filter).
  StreamDenoiser(const Denoiser& denoiser, const FilterSettings& filter, double stream_fps = 0, const JointPolicy& policy = {});
  // One frame of 17 joints in (positions in metres, rotations, confidences; native convention),
  // the denoised frame out. Throws std::invalid_argument, with the state unchanged and nothing
  // written, unless every value is finite, every position lies within kStreamMaxDistanceM
  // (infer/pose_json.h) of the origin and every confidence is in [0, 1].
  StreamPushResult push(const Vec3* position_m, const Quat* rotation, const float* confidence, Vec3* out_position_m,
                        Quat* out_rotation);
  void reset();

 private:
  bool filter_features();  // sg on out_; false if it had to be reset
  void push_window(std::uint16_t occluded);  // in_ (this frame) into the ring window_
  bool filter_positions(Vec3* position_m);  // One Euro; false if it reset a joint

  const Denoiser& denoiser_;
  FilterSettings filter_;
  JointPolicy policy_;
  StreamEncoder encoder_;
  FeatureSavgolStream sg_;
  OneEuroFilter one_euro_;
  nn::Workspace ws_;
  HalfModel::Scratch half_scratch_;
  std::vector<float> in_, out_, filtered_;
  std::vector<float> window_, raw_;  // the network input (K frames, oldest first); the network's raw output
  bool window_empty_ = true;
  HoldState hold_;  // residual models: occluded features held since the window started
  BoneLengths bones_;  // project_bones: the bones' lengths since the window started
  std::array<Vec3, kJointCount> last_position_m_;  // the last answered frame, for kDropped
  std::array<Quat, kJointCount> last_rotation_;
  bool have_last_ = false;
};

}  // namespace posemend
