// What the latency benchmarks share: the synthetic walking sequence they stream, the paper's
// network with random weights fitted to it, percentiles (the machine's load and the timing
// helpers come from bench_support.h).
#pragma once

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "benchmarks/bench_support.h"
#include "infer/denoiser.h"
#include "mocap/pipeline.h"
#include "mocap/retarget.h"
#include "tests/support/walking_figure.h"

namespace posemend::bench {

struct Percentiles {
  double p50 = 0, p99 = 0, max = 0;
};

inline Percentiles percentiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    const auto i = static_cast<std::size_t>(std::min<double>(static_cast<double>(v.size() - 1),
                                                             std::ceil(p / 100.0 * static_cast<double>(v.size())) - 1));
    return v[i];
  };
  return {at(50), at(99), v.back()};
}

// The tests' walking, turning figure, with a few occlusions as a sensor has them.
inline PoseSequence walking(int frames) {
  PoseSequence s = test::walking_figure(frames);
  for (int f = 3; f < frames; f += 11) s.confidence[PoseSequence::at(f, kLeftWrist)] = 0.0f;
  for (int f = 7; f < frames; f += 17) s.confidence[PoseSequence::at(f, kRightElbow)] = 0.0f;
  return s;
}

inline Denoiser paper_network(const PoseSequence& fit) {
  ModelFile m;
  m.spec = nn::ModelSpec{};  // resnet, width 1000, 1 block of 1 layer, relu, z-score: the paper's
  m.spec.seed = 1;
  m.model = nn::build_model(m.spec);
  const EncodedSequence enc = encode_sequence(fit, PipelineSettings{});
  nn::Matrix x = Eigen::Map<const nn::Matrix>(enc.features.data(), kFeatureCount, enc.frames);
  std::mt19937 rng(2);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] += noise(rng);
  nn::fit_zscore(m.model, x, x);
  m.pipeline = {{"alignment", "full"}, {"scale", "first-frame"}, {"fps", 30.0}};
  return Denoiser(std::move(m));
}

}  // namespace posemend::bench
