// Full training step (forward, MAE on raw outputs, backward, Adam) of the paper's network
// (112 -> 1000 + ReLU -> 1 residual block of width 1000 -> 112, z-score inside) on random data,
// at batch 256 and 1024 with 1 and 2 OpenMP threads, in fp32 and (on a CPU with AVX512-BF16)
// with bf16 products (nn/precision.h; weights, Adam and elementwise work stay fp32), the two in
// the same run, one after the other for each point. Prints samples/s (median of the reps after
// warm-up), the achieved GFLOP/s counted as 6 * weights per sample (as torch_reference.py's
// gflops_6W), a per-phase breakdown, and bf16's speed over fp32's. Compare with
// /work/shared/bench/torch_reference.py: about 22,000 samples/s at batch 256 on 1 thread,
// 31,000-33,000 at batch 1024 on 2 threads.
//
// Usage: bench_nn_train_step [reps=5] [seconds_per_rep=0.3]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "benchmarks/bench_support.h"
#include "nn/cpu_features.h"
#include "nn/model.h"
#include "nn/precision.h"
#include "nn/train_step.h"

using namespace posemend::nn;
using namespace posemend::bench;

namespace {

// One row of the table: the step timed in `precision`; returns its samples/s.
double time_row(const TrainingPairs& data, Index batch, int threads, Precision precision, int reps, double target_s) {
  const ScopedPrecision products(precision);
  posemend::bench::set_threads(threads);
  PaperTrainStep run(data, batch);
  Model& model = run.model;
  const std::vector<double> samples_per_s =
      rates(time_reps([&] { run.step(); }, reps, target_s), static_cast<double>(batch));
  // Per-phase breakdown (median over a few steps).
  std::vector<double> tf, tl, tb, ta;
  for (int i = 0; i < 7; ++i) {
    const auto [x, y] = run.next_batch();
    auto t = Clock::now();
    const ConstMatMap pred = forward(model, x, run.ws);
    tf.push_back(seconds_since(t));
    t = Clock::now();
    MatMap dl = run.ws.loss_gradient(model);
    loss(run.mae, pred, y, dl);
    tl.push_back(seconds_since(t));
    t = Clock::now();
    backward(model, x, dl, run.ws);
    tb.push_back(seconds_since(t));
    t = Clock::now();
    posemend::nn::step(run.opt, model.params, model.grads, 1e-3f);
    ta.push_back(seconds_since(t));
  }
  const Stats s = stats(samples_per_s);
  const double gflops = s.median * 6.0 * static_cast<double>(weight_count(model)) / 1e9;
  std::printf("%6ld %7d %5s %12.0f %8.0f-%-8.0f %8.1f %8.3f %8.3f %8.3f %8.3f\n", static_cast<long>(batch), threads,
              precision == Precision::bf16 ? "bf16" : "fp32", s.median, s.min, s.max, gflops, 1e3 * stats(tf).median,
              1e3 * stats(tl).median, 1e3 * stats(tb).median, 1e3 * stats(ta).median);
  std::fflush(stdout);
  return s.median;
}

}  // namespace

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 5;
  const double target_s = argc > 2 ? std::atof(argv[2]) : 0.3;
  const TrainingPairs data = random_training_pairs();
  const std::string no_bf16 = precision_unavailable(Precision::bf16, cpu_features(), active_isa());
  std::printf("nn train step, paper network (112-1000-[1000]-112), MAE, Adam; reps=%d, ~%.2fs each\n", reps, target_s);
  std::printf("cpu: %s; load %s\n", describe_cpu().c_str(), load_average().c_str());
  if (!no_bf16.empty()) std::printf("bf16 rows skipped: %s\n", no_bf16.c_str());
  std::printf("%6s %7s %5s %12s %17s %8s %8s %8s %8s %8s\n", "batch", "threads", "prec", "samples/s", "range", "GFLOP/s",
              "fwd ms", "loss ms", "bwd ms", "adam ms");
  std::vector<std::string> ratios;
  for (const Index batch : {Index{256}, Index{1024}}) {
    for (const int threads : {1, 2}) {
      const double fp32 = time_row(data, batch, threads, Precision::fp32, reps, target_s);
      if (!no_bf16.empty()) continue;
      const double bf16 = time_row(data, batch, threads, Precision::bf16, reps, target_s);
      char line[96];
      std::snprintf(line, sizeof line, "batch %4ld, %d thread%s: bf16 / fp32 = %.2fx", static_cast<long>(batch), threads,
                    threads == 1 ? " " : "s", bf16 / fp32);
      ratios.emplace_back(line);
    }
  }
  for (const std::string& r : ratios) std::printf("%s\n", r.c_str());
  std::printf("load after: %s\n", load_average().c_str());
  return 0;
}
