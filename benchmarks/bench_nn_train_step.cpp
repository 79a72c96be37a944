// Full training step (forward, MAE on raw outputs, backward, Adam) of the paper's network
// (112 -> 1000 + ReLU -> 1 residual block of width 1000 -> 112, z-score inside) on random data,
// at batch 256 and 1024 with 1 and 2 OpenMP threads. Prints samples/s (median of the reps after
// warm-up), the achieved GFLOP/s counted as 6 * weights per sample (as torch_reference.py's
// gflops_6W), and a per-phase breakdown. Compare with /work/shared/bench/torch_reference.py:
// about 22,000 samples/s at batch 256 on 1 thread, 31,000-33,000 at batch 1024 on 2 threads.
//
// Usage: bench_nn_train_step [reps=5] [seconds_per_rep=0.3]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "benchmarks/bench_support.h"
#include "nn/model.h"
#include "nn/train_step.h"

using namespace posemend::nn;
using namespace posemend::bench;


int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 5;
  const double target_s = argc > 2 ? std::atof(argv[2]) : 0.3;
  const TrainingPairs data = random_training_pairs();
  std::printf("nn train step, paper network (112-1000-[1000]-112), MAE, Adam; reps=%d, ~%.2fs each\n", reps, target_s);
  std::printf("%6s %7s %12s %10s %10s %10s %10s %10s\n", "batch", "threads", "samples/s", "GFLOP/s", "fwd ms",
              "loss ms", "bwd ms", "adam ms");
  for (const Index batch : {Index{256}, Index{1024}}) {
    for (const int threads : {1, 2}) {
      set_threads(threads);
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
      const double sps = stats(samples_per_s).median;
      const double gflops = sps * 6.0 * static_cast<double>(weight_count(model)) / 1e9;
      std::printf("%6ld %7d %12.0f %10.1f %10.3f %10.3f %10.3f %10.3f\n", static_cast<long>(batch), threads, sps, gflops,
                  1e3 * stats(tf).median, 1e3 * stats(tl).median, 1e3 * stats(tb).median,
                  1e3 * stats(ta).median);
      std::fflush(stdout);
    }
  }
  return 0;
}
