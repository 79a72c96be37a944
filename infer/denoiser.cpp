#include "infer/denoiser.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "infer/pose_json.h"
#include "nn/train_step.h"

#include "core/enum_names.h"
#include "core/error.h"
#include "core/text.h"

namespace posemend {

namespace {
constexpr EnumNames<WeightPrecision, 5> kWeightPrecisionNames{"weight precision", {"fp32", "fp16", "bf16", "int8", "w8a8"}};
}  // namespace

WeightPrecision parse_weight_precision(const std::string& s) {
  if (const auto p = kWeightPrecisionNames.find(s)) return *p;
  throw std::invalid_argument("precision '" + s + "', expected " + kWeightPrecisionNames.alternatives());
}

const char* to_string(WeightPrecision p) { return kWeightPrecisionNames.name(p).data(); }

namespace {
WeightFormat format_of(WeightPrecision p) {
  switch (p) {
    case WeightPrecision::kFp16:
      return WeightFormat::fp16;
    case WeightPrecision::kBf16:
      return WeightFormat::bf16;
    case WeightPrecision::kW8a8:
      return WeightFormat::w8a8;
    default:
      return WeightFormat::int8;
  }
}
// A residual model's head on one frame: the network's raw output (224 floats), the frame's
// features x and observed flags (112 each) in, the estimate (112) out.
void apply_head(const Formulation& f, const float* raw, const float* x, const float* observed, float* out) {
  nn::forward(f.head(), Eigen::Map<const nn::Matrix>(raw, 2 * kFeatureCount, 1), Eigen::Map<const nn::Matrix>(x, kFeatureCount, 1),
              Eigen::Map<const nn::Matrix>(observed, kFeatureCount, 1), Eigen::Map<nn::Matrix>(out, kFeatureCount, 1));
}
}  // namespace

Denoiser::Denoiser(ModelFile model, WeightPrecision streaming, WeightUse use) : model_(std::move(model)) {
  if (streaming != WeightPrecision::kFp32) {
    half_.emplace(model_.model, format_of(streaming));
    half_offline_ = use == WeightUse::kEverywhere;
  }
  // The one reader of the pipeline attribute (load_model checked it; a ModelFile built in memory
  // is checked here): an unknown value is an error, never a silent default.
  const ModelPipeline p = read_model_pipeline(model_.pipeline, "model (pipeline)");
  pipeline_ = p.settings;
  fps_ = p.fps;
  POSEMEND_CHECK(model_.model.inputs() == model_.formulation.inputs() && model_.model.outputs() == model_.formulation.outputs(),
                 "the network's sizes are its formulation's");
}

void Denoiser::run_features(std::span<const float> in, std::span<float> out, nn::Workspace& ws) const {
  const Formulation& f = formulation();
  const auto width = static_cast<std::size_t>(f.inputs());
  const std::size_t rows = in.size() / width;
  if (in.size() % width != 0 || out.size() != rows * kFeatureCount)
    throw std::invalid_argument(strprintf("run_features: %zu input and %zu output floats are not rows of the network's %zu inputs "
                                          "(%s) and %d outputs",
                                          in.size(), out.size(), width, f.describe().c_str(), kFeatureCount));
  if (half_offline_) return run_features_half(in, out);
  // Chunk by chunk, so that in and out may share a buffer: a chunk's output rows (112 floats
  // each, never wider than an input row) end before the next chunk's input rows begin, and the
  // head's x and observed are copied out of the chunk's input before its output is written.
  const std::size_t chunk = 4096;
  nn::Matrix x, observed;
  for (std::size_t first = 0; first < rows; first += chunk) {
    const auto n = static_cast<nn::Index>(std::min(chunk, rows - first));
    const Eigen::Map<const nn::Matrix> input(in.data() + first * width, static_cast<nn::Index>(width), n);
    Eigen::Map<nn::Matrix> o(out.data() + first * kFeatureCount, kFeatureCount, n);
    if (!f.residual()) {
      const auto y = nn::forward(model_.model, input, ws);
      o = y;
      continue;
    }
    x.resize(kFeatureCount, n);
    observed.resize(kFeatureCount, n);
    for (nn::Index t = 0; t < n; ++t) head_inputs_of_row(f, input.col(t).data(), x.col(t).data(), observed.col(t).data());
    nn::predict(model_.model, ws, f.head(), input, x, observed, o);
  }
}

// run_features through the reduced copy: each row's network output (then its head) into a
// per-row buffer before the output row is written, so in and out may share a buffer as above.
void Denoiser::run_features_half(std::span<const float> in, std::span<float> out) const {
  const Formulation& f = formulation();
  const auto width = static_cast<std::size_t>(f.inputs());
  const std::size_t rows = in.size() / width;
  HalfModel::Scratch scratch;
  std::vector<float> raw(static_cast<std::size_t>(f.outputs()));
  float x[kFeatureCount], observed[kFeatureCount];
  for (std::size_t r = 0; r < rows; ++r) {
    const float* row = in.data() + r * width;
    float* o = out.data() + r * kFeatureCount;
    if (f.residual()) head_inputs_of_row(f, row, x, observed);
    half_->run(std::span<const float>(row, width), raw, scratch);
    if (!f.residual()) {
      std::copy(raw.begin(), raw.end(), o);
      continue;
    }
    apply_head(f, raw.data(), x, observed, o);
  }
}

void Denoiser::run_sequence(std::span<const float> features, std::span<const std::uint16_t> occluded, std::span<float> out,
                            nn::Workspace& ws) const {
  POSEMEND_CHECK(features.size() == out.size() && features.size() == occluded.size() * kFeatureCount, "rows of 112 features, one mask each");
  if (formulation().is_paper()) return run_features(features, out, ws);
  const Formulation& f = formulation();
  const auto rows = static_cast<long>(occluded.size());
  std::vector<float> held;
  if (f.residual()) {  // the residual input: occluded features held at their last observed value
    held.resize(features.size());
    hold_occluded(features.data(), occluded.data(), rows, held.data(), f);
    features = held;
  }
  // The network's input rows, a chunk at a time, then run_features (the network and the head).
  const long chunk = 2048;
  const auto width = static_cast<std::size_t>(f.inputs());
  std::vector<float> input;
  for (long first = 0; first < rows; first += chunk) {
    const long n = std::min(chunk, rows - first);
    input.resize(static_cast<std::size_t>(n) * width);
    for (long t = 0; t < n; ++t)
      window_input(f, features.data(), occluded.data(), rows, first + t, input.data() + static_cast<std::size_t>(t) * width);
    run_features(input, out.subspan(static_cast<std::size_t>(first) * kFeatureCount, static_cast<std::size_t>(n) * kFeatureCount), ws);
  }
}

void Denoiser::run_frame(const float* input, const float* x, std::uint16_t occluded, float* out, std::vector<float>& raw,
                         nn::Workspace& ws, const HalfModel* half, HalfModel::Scratch* half_scratch) const {
  const Formulation& f = formulation();
  raw.resize(static_cast<std::size_t>(f.outputs()));
  if (half != nullptr) {
    half->run(std::span<const float>(input, static_cast<std::size_t>(f.inputs())), raw, *half_scratch);
  } else {
    const Eigen::Map<const nn::Matrix> in(input, f.inputs(), 1);
    const auto y = nn::forward(model_.model, in, ws);
    std::copy(y.data(), y.data() + y.size(), raw.data());
  }
  if (!f.residual()) {
    std::copy(raw.begin(), raw.end(), out);
    return;
  }
  float observed[kFeatureCount];
  observed_features(occluded, observed);
  apply_head(f, raw.data(), x, observed, out);
}

PoseSequence Denoiser::denoise(const PoseSequence& in, const FilterSettings& filter, const PipelineSettings* settings,
                               const JointPolicy& policy) const {
  policy.validate();
  const EncodedSequence enc = encode_sequence(in, settings != nullptr ? *settings : pipeline_);
  std::vector<float> out(enc.features.size());
  nn::Workspace ws;
  run_sequence(enc.features, enc.occluded, out, ws);
  BoneLengths bones;
  for (int f = 0; f < enc.frames; ++f) {
    const auto r = static_cast<std::size_t>(f);
    float* row = out.data() + r * kFeatureCount;
    const float* confidence = in.confidence.data() + PoseSequence::at(f, 0);
    const std::uint16_t replaced = policy.replaced(confidence, enc.occluded[r]);
    if (policy.kind != JointPolicy::Kind::kAll) apply_to_joints(enc.features.data() + r * kFeatureCount, row, replaced, enc.occluded[r], row);
    if (formulation().project_bones) {
      bones.observe(in.position_m.data() + PoseSequence::at(f, 0), confidence);
      project_feature_bones(row, bones, enc.transforms[r].scale_m, static_cast<std::uint16_t>(~replaced));
    }
  }
  if (filter.kind == FilterSettings::Kind::kSg || filter.kind == FilterSettings::Kind::kSgCausal)
    savgol_filter_features(out, out, filter.sg_window, filter.sg_order,
                           filter.kind == FilterSettings::Kind::kSg ? SavgolMode::kCentered : SavgolMode::kCausal);
  PoseSequence result = decode_sequence(enc, out, in.fps);
  result.name = in.name;
  if (filter.kind == FilterSettings::Kind::kOneEuro) {
    const PointSequence smoothed = one_euro(points_from_pose(result), in.fps, filter.one_euro);
    for (int f = 0; f < result.frames; ++f)
      for (int j = 0; j < kJointCount; ++j) result.position_m[PoseSequence::at(f, j)] = smoothed.point(f, j);
  }
  return result;
}

namespace {

bool all_finite(std::span<const float> v) {
  // Summing would overflow on large finite values; test each.
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

bool frame_finite(const Vec3* position_m, const Quat* rotation) {
  for (int j = 0; j < kJointCount; ++j) {
    // As float too: the stream's text output and the C API carry floats.
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(static_cast<float>(position_m[j][c]))) return false;
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(static_cast<float>(rotation[j].coeffs()[c]))) return false;
  }
  return true;
}

// The plausibility check of StreamDenoiser::push (its contract), for frames that do not come
// through the stream's text parsers (the C API, callers of the class).
void check_stream_frame(const Vec3* position_m, const Quat* rotation, const float* confidence) {
  for (int j = 0; j < kJointCount; ++j) {
    // The joint's name is only put together when the frame is refused (this runs every frame).
    auto joint = [j] { return "joint " + std::to_string(j) + " (" + std::string(kJointNames[static_cast<std::size_t>(j)]) + ")"; };
    if (!(position_m[j].norm() <= kStreamMaxDistanceM))  // also catches NaN and inf
      throw std::invalid_argument("frame refused: " + joint() + " position is not finite or farther than " +
                                  std::to_string(static_cast<int>(kStreamMaxDistanceM)) + " m from the origin");
    if (!rotation[j].coeffs().allFinite() || rotation[j].norm() > 1e3)
      throw std::invalid_argument("frame refused: " + joint() + " rotation is not a finite quaternion of moderate norm");
    if (!(confidence[j] >= 0.0f && confidence[j] <= 1.0f))
      throw std::invalid_argument("frame refused: " + joint() + " confidence is not in [0, 1]");
  }
}

}  // namespace

StreamDenoiser::StreamDenoiser(const Denoiser& denoiser, const FilterSettings& filter, double stream_fps, const JointPolicy& policy)
    : denoiser_(denoiser),
      filter_(filter),
      policy_(policy),
      encoder_(denoiser.pipeline().alignment),
      sg_(filter.sg_window, filter.sg_order),
      one_euro_(kJointCount, stream_fps > 0 ? stream_fps : denoiser.fps(), filter.one_euro),
      in_(kFeatureCount),
      out_(kFeatureCount),
      filtered_(kFeatureCount),
      window_(static_cast<std::size_t>(denoiser.formulation().inputs())),
      hold_(denoiser.formulation().hold) {
  if (denoiser.formulation().lookahead > 0)
    throw std::invalid_argument("the model looks " + std::to_string(denoiser.formulation().lookahead) +
                                " frames ahead: it runs offline only (posemend denoise), not in a live stream");
  policy_.validate();
}

void StreamDenoiser::reset() {
  window_empty_ = true;
  encoder_.reset();
  sg_.reset();
  one_euro_.reset();
  have_last_ = false;
}

void StreamDenoiser::push_window(std::uint16_t occluded) {
  const Formulation& f = denoiser_.formulation();
  const auto block = static_cast<std::size_t>(f.frame_inputs());
  if (window_empty_) {
    for (int k = 0; k < f.window; ++k) frame_input(f, in_.data(), occluded, window_.data() + k * block);
    window_empty_ = false;
    return;
  }
  std::copy(window_.begin() + static_cast<std::ptrdiff_t>(block), window_.end(), window_.begin());
  frame_input(f, in_.data(), occluded, window_.data() + (window_.size() - block));
}

bool StreamDenoiser::filter_features() {
  if (filter_.kind != FilterSettings::Kind::kSg && filter_.kind != FilterSettings::Kind::kSgCausal) return true;
  sg_.push(out_, filtered_);
  bool clean = all_finite(filtered_);
  if (!clean) {
    // The window's weighted sum overflowed float: start the filter afresh from this frame, whose
    // first output is the frame itself.
    sg_.reset();
    sg_.push(out_, filtered_);
  }
  std::copy(filtered_.begin(), filtered_.end(), out_.begin());
  return clean;
}

bool StreamDenoiser::filter_positions(Vec3* position_m) {
  if (filter_.kind != FilterSettings::Kind::kOneEuro) return true;
  std::array<double, kJointCount * 3> xyz{}, filtered{};
  std::array<std::uint8_t, kJointCount> valid{}, out_valid{};
  for (int j = 0; j < kJointCount; ++j) {
    for (int c = 0; c < 3; ++c) xyz[static_cast<std::size_t>(j * 3 + c)] = position_m[j][c];
    valid[static_cast<std::size_t>(j)] = 1;
  }
  const long resets_before = one_euro_.non_finite_resets();
  one_euro_.push(xyz, valid, filtered, out_valid);
  for (int j = 0; j < kJointCount; ++j)
    position_m[j] = Vec3(filtered[static_cast<std::size_t>(j * 3)], filtered[static_cast<std::size_t>(j * 3 + 1)],
                         filtered[static_cast<std::size_t>(j * 3 + 2)]);
  return one_euro_.non_finite_resets() == resets_before;
}

StreamPushResult StreamDenoiser::push(const Vec3* position_m, const Quat* rotation, const float* confidence,
                                      Vec3* out_position_m, Quat* out_rotation) {
  check_stream_frame(position_m, rotation, confidence);
  auto drop = [&] {
    std::copy(have_last_ ? last_position_m_.data() : position_m, (have_last_ ? last_position_m_.data() : position_m) + kJointCount,
              out_position_m);
    std::copy(have_last_ ? last_rotation_.data() : rotation, (have_last_ ? last_rotation_.data() : rotation) + kJointCount,
              out_rotation);
    return StreamPushResult::kDropped;
  };
  FrameTransform t;
  const std::uint16_t occluded = encoder_.push(position_m, rotation, confidence, in_.data(), &t);
  // A dropped frame or a lost body (no joint tracked) is a gap: the window starts afresh.
  const bool lost = std::all_of(confidence, confidence + kJointCount, [](float c) { return c == 0.0f; });
  auto gap = [&] {
    window_empty_ = true;
    return drop();
  };
  if (!all_finite(in_)) return gap();
  if (lost) window_empty_ = true;
  if (window_empty_) {
    hold_.reset();
    bones_.reset();
  }
  if (denoiser_.formulation().residual()) hold_.push(in_.data(), occluded, in_.data());
  push_window(occluded);
  denoiser_.run_frame(window_.data(), in_.data(), occluded, out_.data(), raw_, ws_, denoiser_.half(), &half_scratch_);
  if (!all_finite(out_)) return gap();
  // The joints the policy keeps take the frame's own features (a residual model's in_ holds the
  // held values of occluded joints only, which every policy replaces).
  const std::uint16_t replaced = policy_.replaced(confidence, occluded);
  if (policy_.kind != JointPolicy::Kind::kAll) apply_to_joints(in_.data(), out_.data(), replaced, occluded, out_.data());
  if (denoiser_.formulation().project_bones) {
    bones_.observe(position_m, confidence);
    project_feature_bones(out_.data(), bones_, t.scale_m, static_cast<std::uint16_t>(~replaced));
  }
  // Only finite features reach the filter, so its window stays finite; what can still go wrong
  // is an overflow of its weighted sum, which filter_features() catches.
  bool clean = filter_features();
  decode_frame(out_.data(), t, out_position_m, out_rotation);
  if (!frame_finite(out_position_m, out_rotation)) {
    // Finite features that decode to no float (only a broken model gets here): the frame is not
    // answered, and the filter forgets it.
    sg_.reset();
    return drop();
  }
  clean = filter_positions(out_position_m) && clean;
  std::copy(out_position_m, out_position_m + kJointCount, last_position_m_.begin());
  std::copy(out_rotation, out_rotation + kJointCount, last_rotation_.begin());
  have_last_ = true;
  return clean ? StreamPushResult::kOk : StreamPushResult::kFilterReset;
}

}  // namespace posemend
