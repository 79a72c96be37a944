#include "infer/denoiser.h"

#include <stdexcept>

#include "mocap/error.h"

namespace posemend {

FilterSettings::Kind FilterSettings::parse(const std::string& name) {
  if (name == "none") return Kind::kNone;
  if (name == "sg") return Kind::kSg;
  if (name == "sg-causal") return Kind::kSgCausal;
  if (name == "one-euro") return Kind::kOneEuro;
  throw std::invalid_argument("filter '" + name + "', expected none, sg, sg-causal or one-euro");
}

WeightPrecision parse_weight_precision(const std::string& s) {
  if (s == "fp32") return WeightPrecision::kFp32;
  if (s == "fp16") return WeightPrecision::kFp16;
  if (s == "bf16") return WeightPrecision::kBf16;
  throw std::invalid_argument("precision '" + s + "', expected fp32, fp16 or bf16");
}

Denoiser::Denoiser(ModelFile model, WeightPrecision streaming) : model_(std::move(model)) {
  if (streaming != WeightPrecision::kFp32)
    half_.emplace(model_.model, streaming == WeightPrecision::kFp16 ? HalfFormat::fp16 : HalfFormat::bf16);
  const nlohmann::json& p = model_.pipeline;
  if (p.contains("alignment") && p["alignment"] == "heading") pipeline_.alignment = WaistAlignment::kHeading;
  if (p.contains("scale") && p["scale"] == "running-median") pipeline_.scale = ScaleMode::kRunningMedian;
  if (p.contains("fps") && p["fps"].is_number()) fps_ = p["fps"].get<double>();
  POSEMEND_CHECK(model_.model.inputs() == kFeatureCount && model_.model.outputs() == kFeatureCount,
                 "a denoiser maps 112 features to 112");
}

void Denoiser::run_features(std::span<const float> in, std::span<float> out, nn::Workspace& ws) const {
  POSEMEND_CHECK(in.size() == out.size() && in.size() % kFeatureCount == 0, "rows of 112 features");
  const auto rows = static_cast<nn::Index>(in.size() / kFeatureCount);
  const nn::Index chunk = 4096;
  for (nn::Index first = 0; first < rows; first += chunk) {
    const nn::Index n = std::min(chunk, rows - first);
    const Eigen::Map<const nn::Matrix> x(in.data() + first * kFeatureCount, kFeatureCount, n);
    const auto y = nn::forward(model_.model, x, ws);
    std::copy(y.data(), y.data() + y.size(), out.data() + first * kFeatureCount);
  }
}

PoseSequence Denoiser::denoise(const PoseSequence& in, const FilterSettings& filter, const PipelineSettings* settings) const {
  const EncodedSequence enc = encode_sequence(in, settings != nullptr ? *settings : pipeline_);
  std::vector<float> out(enc.features.size());
  nn::Workspace ws;
  run_features(enc.features, out, ws);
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

StreamDenoiser::StreamDenoiser(const Denoiser& denoiser, const FilterSettings& filter, double stream_fps)
    : denoiser_(denoiser),
      filter_(filter),
      encoder_(denoiser.pipeline().alignment),
      sg_(filter.sg_window, filter.sg_order),
      one_euro_(kJointCount, stream_fps > 0 ? stream_fps : denoiser.fps(), filter.one_euro),
      in_(kFeatureCount),
      out_(kFeatureCount) {}

void StreamDenoiser::reset() {
  encoder_.reset();
  sg_.reset();
  one_euro_.reset();
}

void StreamDenoiser::push(const Vec3* position_m, const Quat* rotation, const float* confidence, Vec3* out_position_m,
                          Quat* out_rotation) {
  FrameTransform t;
  encoder_.push(position_m, rotation, confidence, in_.data(), &t);
  if (const HalfModel* h = denoiser_.half()) h->run(in_, out_, half_scratch_);
  else denoiser_.run_features(in_, out_, ws_);
  if (filter_.kind == FilterSettings::Kind::kSg || filter_.kind == FilterSettings::Kind::kSgCausal) sg_.push(out_, out_);
  decode_frame(out_.data(), t, out_position_m, out_rotation);
  if (filter_.kind == FilterSettings::Kind::kOneEuro) {
    std::array<double, kJointCount * 3> xyz{}, filtered{};
    std::array<std::uint8_t, kJointCount> valid{}, out_valid{};
    for (int j = 0; j < kJointCount; ++j) {
      for (int c = 0; c < 3; ++c) xyz[static_cast<std::size_t>(j * 3 + c)] = out_position_m[j][c];
      valid[static_cast<std::size_t>(j)] = 1;
    }
    one_euro_.push(xyz, valid, filtered, out_valid);
    for (int j = 0; j < kJointCount; ++j)
      out_position_m[j] = Vec3(filtered[static_cast<std::size_t>(j * 3)], filtered[static_cast<std::size_t>(j * 3 + 1)],
                               filtered[static_cast<std::size_t>(j * 3 + 2)]);
  }
}

}  // namespace posemend
