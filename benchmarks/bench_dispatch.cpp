// The run-time dispatched paths (nn/kernels.h) against the portable one, in the same run: the
// paper network's full training step (batch 256 and 1024, 1 and 2 threads), one fp32 GEMM of its
// hidden layer (1000 x 256 x 1000), Adam over its 1.23 M parameters, bias + ReLU over a 1000 x 256
// activation, and batch-1 inference with fp16 and int8 weights (HalfModel). Each rep times every path in
// turn (so a load spike on the shared machine hits all of them alike); prints per path the median
// of the reps and its ratio to the portable path's median. No assertions: ratios to read.
//
// Usage: bench_dispatch [reps=5] [seconds_per_rep=0.2]
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "benchmarks/bench_support.h"
#include "infer/half_model.h"
#include "nn/cpu_features.h"
#include "nn/kernels.h"
#include "nn/model.h"
#include "nn/optim.h"

using namespace posemend;
using namespace posemend::nn;
using namespace posemend::bench;

namespace {

std::vector<Isa> available_paths() {
  std::vector<Isa> paths;
  for (const Isa isa : {Isa::portable, Isa::avx2, Isa::avx512}) {
    if (nn::detail::kernels_for(isa) != nullptr) paths.push_back(isa);
  }
  return paths;
}

// Times f on every path, interleaved rep by rep; prints "name: path median unit (ratio)".
void compare(const char* name, const char* unit, double work, int reps, double target_s,
             const std::function<void()>& f) {
  const std::vector<Isa> paths = available_paths();
  std::vector<std::vector<double>> rate(paths.size());
  for (int r = 0; r < reps; ++r) {
    for (std::size_t p = 0; p < paths.size(); ++p) {
      const nn::detail::ScopedIsa scope(paths[p]);
      for (double s : time_reps(f, 1, target_s)) rate[p].push_back(work / s);
    }
  }
  std::printf("%-34s", name);
  const double base = stats(rate[0]).median;
  for (std::size_t p = 0; p < paths.size(); ++p) {
    const Stats s = stats(rate[p]);
    std::printf("  %s %10.4g %s (%.2fx; range %.3g-%.3g)", to_string(paths[p]), s.median, unit, s.median / base, s.min,
                s.max);
  }
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 5;
  const double target_s = argc > 2 ? std::atof(argv[2]) : 0.2;
  std::printf("bench_dispatch: %s\n", describe_cpu().c_str());
  std::printf("reps=%d, ~%.2fs each, load average %s; ratios are to the portable path in the same run\n", reps,
              target_s, load_average().c_str());
  std::mt19937_64 rng(3);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  auto random = [&](Index r, Index c) {
    Matrix m(r, c);
    for (Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
    return m;
  };

  const TrainingPairs data = random_training_pairs();
  for (const Index batch : {Index{256}, Index{1024}}) {
    for (const int threads : {1, 2}) {
      bench::set_threads(threads);
      PaperTrainStep run(data, batch);
      const std::string name = "train step b" + std::to_string(batch) + " t" + std::to_string(threads);
      compare(name.c_str(), "samples/s", static_cast<double>(batch), reps, target_s, [&] { run.step(); });
    }
  }
  bench::set_threads(1);

  const Matrix w = random(1000, 1000), x = random(1000, 256);
  Matrix y(1000, 256);
  compare("gemm 1000x256x1000 t1", "GFLOP/s", 2.0 * 1000 * 256 * 1000 / 1e9, reps, target_s,
          [&] { gemm(false, false, 1.0f, w, x, 0.0f, y); });

  const Model model = build_model(ModelSpec{});
  Vector params = model.params;
  const Vector grads = Vector::Constant(params.size(), 1e-3f);
  Adam adam(params.size());
  compare("adam 1.23M params t1", "Gparam/s", static_cast<double>(params.size()) / 1e9, reps, target_s,
          [&] { adam.step(params, grads, 1e-3f); });

  const Model dense = build_model(ModelSpec{});
  Workspace ws;
  const Matrix input = random(112, 256);
  compare("forward b256 t1 (gemm + bias/relu)", "samples/s", 256.0, reps, target_s,
          [&] { forward(dense, input, ws); });

  const HalfModel half(dense, HalfFormat::fp16);
  HalfModel::Scratch scratch;
  std::vector<float> in(112, 0.5f), out(112);
  // run() takes the path's kernel, or the scalar loop on the portable path.
  compare("half fp16 batch-1 forward", "poses/s", 1.0, reps, target_s, [&] { half.run(in, out, scratch); });
  const HalfModel q8(dense, HalfFormat::int8);
  compare("int8 batch-1 forward", "poses/s", 1.0, reps, target_s, [&] { q8.run(in, out, scratch); });
  return 0;
}
