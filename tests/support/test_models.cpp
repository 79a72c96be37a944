#include "support/test_models.h"

#include <random>
#include <variant>

#include "infer/settings_json.h"
#include "mocap/pipeline.h"

namespace posemend::test {

ModelFile fitted_resnet_file(const PoseSequence& fit, int width, unsigned seed, unsigned noise_seed,
                             const std::string& scale) {
  nn::ModelSpec spec;
  spec.kind = nn::ModelKind::resnet;
  spec.width = width;
  spec.blocks = 1;
  spec.layers_per_block = 1;
  spec.seed = seed;
  nn::Model model = nn::build_model(spec);
  const EncodedSequence enc = encode_sequence(fit, PipelineSettings{});
  nn::Matrix x = Eigen::Map<const nn::Matrix>(enc.features.data(), kFeatureCount, enc.frames);
  std::mt19937 rng(noise_seed);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] += noise(rng);
  nn::fit_zscore(model, x, x);
  ModelFile m;
  m.spec = spec;
  m.model = std::move(model);
  m.pipeline = {{"skeleton", "kinect17"}, {"alignment", "full"}, {"scale", scale}, {"fps", 30.0}};
  m.training = {{"note", "test model, not trained"}};
  return m;
}

ModelFile fitted_formulation_file(const PoseSequence& fit, const Formulation& f, int width, unsigned seed, unsigned noise_seed,
                                  float output_std, const std::string& scale, nn::ModelKind kind) {
  ModelFile m = fitted_resnet_file(fit, width, seed, noise_seed, scale);
  m.formulation = f;
  m.spec.kind = kind;
  if (kind == nn::ModelKind::tcn) {
    m.spec.blocks = 2;
    m.spec.kernel = 3;
  }
  apply_formulation(m.spec, f);
  m.model = nn::build_model(m.spec);
  EncodedSequence enc = encode_sequence(fit, PipelineSettings{});
  std::mt19937 rng(noise_seed);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  for (float& v : enc.features) v += noise(rng);
  if (f.residual()) hold_occluded(enc.features.data(), enc.occluded.data(), enc.frames, enc.features.data(), f);
  nn::Matrix in(f.inputs(), enc.frames), out(f.outputs(), enc.frames);
  for (int t = 0; t < enc.frames; ++t) window_input(f, enc.features.data(), enc.occluded.data(), enc.frames, t, in.col(t).data());
  for (Eigen::Index i = 0; i < out.size(); ++i) out.data()[i] = output_std * noise(rng) / 0.05f;
  nn::fit_zscore(m.model, in, out, nn::ZScoreOptions{0.05f});
  return m;
}

void make_identity(nn::Model& model) {
  model.params.setZero();
  auto& first = std::get<nn::Dense>(model.layers[1]);
  auto& last = std::get<nn::Dense>(model.layers[3]);
  auto w1 = nn::weight_map(first, model.params.data());
  auto w3 = nn::weight_map(last, model.params.data());
  for (Eigen::Index i = 0; i < kFeatureCount; ++i) {
    w1(i, i) = 1.0f;
    w1(i + kFeatureCount, i) = -1.0f;
    w3(i, i) = 1.0f;
    w3(i, i + kFeatureCount) = -1.0f;
  }
}

}  // namespace posemend::test
