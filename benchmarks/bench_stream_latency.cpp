// Per-frame end-to-end latency of live denoising (infer/denoiser.h StreamDenoiser::push: encode,
// network, filter, decode) on ONE thread for the paper's network (112 -> 1000 ReLU -> one
// residual block of 1000 -> 112, z-score inside; random weights), against PyTorch's batch-1
// inference of the same network in the same run (/work/shared/bench/torch_reference.py
// --mode infer, in the 'tuned' and 'asis' environments of shared/bench/torch_env.sh).
//
// posemend: a synthetic walking figure (1,000 distinct frames, cycled, a few joints occluded),
// warm-up, then every frame timed alone with steady_clock; p50, p99 and max over --frames
// frames (default 20,000) per filter (sg-causal, the live form of the paper's filter; none;
// one-euro), plus the network alone (Denoiser::run_features on one row). PyTorch reports the
// median of per-call medians (its network call only: no encode, filter or decode).
// The floor: p50 <= 60 us end to end (tuned torch ~98 us, ONNX Runtime ~86 us).
//
// --model FILE also times a trained model (a model.h5 or .pmd artifact: the live model ships as
// models/live.pmd, residual with a window of 9 frames) on the same frames, as a ratio to the
// paper's network of the same run, and with its weights as fp16 and int8 (--precision) as a
// ratio to its own fp32 stream of the same run.
//
// Needs Debian's python3-torch for the PyTorch lines (bash benchmarks/setup_bench.sh installs
// it); without it they are skipped with a message.
// Usage: bench_stream_latency [--frames N=20000] [--warmup N=2000] [--model FILE] [--no-torch] [--torch-reps N=7]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "benchmarks/latency_support.h"
#include "infer/denoiser.h"
#include "nn/kernels.h"
#include "infer/settings_json.h"
#include "mocap/pipeline.h"
#include "mocap/retarget.h"

using namespace posemend;
using namespace posemend::bench;

namespace {

// Which w8a8 integer product this process runs (nn/kernels.h: w8a8_gemv).
const char* w8a8_path() {
  const nn::detail::Kernels& k = nn::detail::kernels();
  if (k.w8a8_gemv == nullptr) return "portable integer loop";
  const nn::CpuFeatures& f = nn::cpu_features();
  if (k.isa == nn::Isa::avx512 && f.avx512_vnni) return "AVX512-VNNI";
  return f.avx_vnni ? "AVX-VNNI" : "AVX2 vpmaddwd";
}

Percentiles time_stream(const Denoiser& d, const PoseSequence& s, FilterSettings::Kind kind, int warmup, int frames) {
  FilterSettings fs;
  fs.kind = kind;
  StreamDenoiser stream(d, fs);
  std::array<Vec3, kJointCount> pos;
  std::array<Quat, kJointCount> rot;
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(frames));
  for (int i = 0; i < warmup + frames; ++i) {
    const std::size_t at = PoseSequence::at(i % s.frames, 0);
    const auto t0 = Clock::now();
    stream.push(&s.position_m[at], &s.rotation[at], &s.confidence[at], pos.data(), rot.data());
    const auto t1 = Clock::now();
    if (i >= warmup) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  return percentiles(std::move(us));
}

Percentiles time_network(const Denoiser& d, const PoseSequence& s, int warmup, int frames) {
  const EncodedSequence enc = encode_sequence(s, PipelineSettings{});
  std::vector<float> out(kFeatureCount);
  nn::Workspace ws;
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(frames));
  for (int i = 0; i < warmup + frames; ++i) {
    const std::span<const float> row(enc.features.data() + static_cast<std::size_t>(i % s.frames) * kFeatureCount, kFeatureCount);
    const auto t0 = Clock::now();
    d.run_features(row, out, ws);
    const auto t1 = Clock::now();
    if (i >= warmup) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  return percentiles(std::move(us));
}

// The stream of a trained model file against the paper network's sg-causal p50 of this run.
void time_model_file(const std::string& path, const PoseSequence& s, int warmup, int frames, double paper_sg_p50) {
  const Denoiser d = Denoiser::load(path);
  std::printf("\n%s: %s %s, %ld parameters, %ld multiply-adds per frame\n", path.c_str(),
              model_spec_to_json(d.model().spec).at("kind").get<std::string>().c_str(), d.model().formulation.describe().c_str(),
              static_cast<long>(d.model().model.parameter_count()), static_cast<long>(nn::weight_count(d.model().model)));
  double sg_p50 = 0;
  for (const auto kind : {FilterSettings::Kind::kNone, FilterSettings::Kind::kOneEuro, FilterSettings::Kind::kSgCausal}) {
    const Percentiles p = time_stream(d, s, kind, warmup, frames);
    std::printf("%-52s %9.1f %9.1f %9.1f  (%.2fx the paper network's sg-causal p50)\n",
                ("stream, " + std::string(kFilterNames.name(kind))).c_str(), p.p50, p.p99, p.max, p.p50 / paper_sg_p50);
    sg_p50 = p.p50;
  }
  for (const WeightPrecision w : {WeightPrecision::kFp16, WeightPrecision::kInt8, WeightPrecision::kW8a8}) {
    const Denoiser reduced(d.model(), w);
    const Percentiles p = time_stream(reduced, s, FilterSettings::Kind::kSgCausal, warmup, frames);
    std::printf("%-52s %9.1f %9.1f %9.1f  (%.2fx this model's fp32 sg-causal p50)\n",
                (std::string("stream --precision ") + to_string(w) + ", sg-causal").c_str(), p.p50, p.p99, p.max, p.p50 / sg_p50);
  }
  if (const FilterSettings::Kind own = d.model().formulation.filter.kind; own != FilterSettings::Kind::kNone) {
    // What a stream without --filter runs: fp16 (the shipped weights) with the model's own filter.
    const Denoiser shipped(d.model(), WeightPrecision::kFp16);
    const Percentiles p = time_stream(shipped, s, own, warmup, frames);
    std::printf("%-52s %9.1f %9.1f %9.1f  (%.2fx this model's fp32 sg-causal p50)\n",
                ("stream --precision fp16, its own filter (" + std::string(kFilterNames.name(own)) + ")").c_str(), p.p50, p.p99, p.max,
                p.p50 / sg_p50);
  }
  if (d.model().formulation.project_bones) {
    // What the bone projection costs: the same model without it, fp16 (the shipped weights),
    // interleaved round by round so that a change in the machine's load hits both alike.
    ModelFile free = d.model();
    free.formulation.project_bones = false;
    const Denoiser with(d.model(), WeightPrecision::kFp16), without(free, WeightPrecision::kFp16);
    std::vector<double> on, off;
    for (int round = 0; round < 5; ++round) {
      on.push_back(time_stream(with, s, FilterSettings::Kind::kSgCausal, warmup, frames / 5).p50);
      off.push_back(time_stream(without, s, FilterSettings::Kind::kSgCausal, warmup, frames / 5).p50);
    }
    std::sort(on.begin(), on.end());
    std::sort(off.begin(), off.end());
    std::printf("%-52s %9.1f  against %.1f without it: %+.1f us (%.3fx; median of 5 interleaved rounds' p50)\n",
                "stream --precision fp16, sg-causal, bones projected", on[2], off[2], on[2] - off[2], on[2] / off[2]);
  }
  std::fflush(stdout);
}

struct TorchResult {
  bool ok = false;
  double median_us = 0, min_us = 0, max_us = 0;
  std::string error;
};

TorchResult run_torch(const std::string& cfg, int reps) {
  const TorchRun run =
      run_torch_reference(cfg, 1, "--mode infer --arch base --reps " + std::to_string(reps), "b1_latency_us_median");
  TorchResult r;
  const auto med = json_number(run.json, "b1_latency_us_median"), lo = json_number(run.json, "b1_min"),
             hi = json_number(run.json, "b1_max");
  if (!run.ok() || !med || !lo || !hi) {
    r.error = run.ok() ? "torch_reference.py printed no figures: " + run.json : run.error;
    return r;
  }
  r.ok = true;
  r.median_us = *med;
  r.min_us = *lo;
  r.max_us = *hi;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 20000, warmup = 2000, torch_reps = 7;
  bool no_torch = false;
  std::string model_file;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (a == "--warmup" && i + 1 < argc) warmup = std::atoi(argv[++i]);
    else if (a == "--torch-reps" && i + 1 < argc) torch_reps = std::atoi(argv[++i]);
    else if (a == "--no-torch") no_torch = true;
    else if (a == "--model" && i + 1 < argc) model_file = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_stream_latency [--frames N=20000] [--warmup N=2000] [--model FILE] [--no-torch] [--torch-reps N=7]\n");
      return 2;
    }
  }
  if (frames < 1 || warmup < 0) {
    std::fprintf(stderr, "bench_stream_latency: --frames must be >= 1 and --warmup >= 0\n");
    return 2;
  }
  set_threads(1);
  const PoseSequence s = walking(1000);
  const Denoiser d = paper_network(s);
  std::printf("bench_stream_latency: the paper's network (112 -> 1000 -> 1 residual block of 1000 -> 112, %ld weights, random),\n"
              "one thread, %d frames timed one by one after %d of warm-up; load average %s\n\n",
              static_cast<long>(nn::weight_count(d.model().model)), frames, warmup, load_average().c_str());
  std::printf("%-52s %9s %9s %9s\n", "posemend (microseconds per frame)", "p50", "p99", "max");
  const Percentiles net = time_network(d, s, warmup, frames);
  std::printf("%-52s %9.1f %9.1f %9.1f\n", "network alone (run_features, 1 row)", net.p50, net.p99, net.max);
  const Percentiles none = time_stream(d, s, FilterSettings::Kind::kNone, warmup, frames);
  std::printf("%-52s %9.1f %9.1f %9.1f\n", "stream, filter none (encode+network+decode)", none.p50, none.p99, none.max);
  const Percentiles euro = time_stream(d, s, FilterSettings::Kind::kOneEuro, warmup, frames);
  std::printf("%-52s %9.1f %9.1f %9.1f\n", "stream, one-euro (encode+network+filter+decode)", euro.p50, euro.p99, euro.max);
  const Percentiles sg = time_stream(d, s, FilterSettings::Kind::kSgCausal, warmup, frames);
  std::printf("%-52s %9.1f %9.1f %9.1f\n", "stream, sg-causal (encode+network+filter+decode)", sg.p50, sg.p99, sg.max);
  std::fflush(stdout);

  // The same network with half-size weights for live use (infer/half_model.h; accuracy cost in
  // benchmarks/bench_half_latency.cpp).
  const Denoiser d16(d.model(), WeightPrecision::kFp16);
  const Percentiles sg16 = time_stream(d16, s, FilterSettings::Kind::kSgCausal, warmup, frames);
  std::printf("%-52s %9.1f %9.1f %9.1f  (%.2fx fp32)\n", "stream --precision fp16, sg-causal", sg16.p50, sg16.p99, sg16.max,
              sg16.p50 / sg.p50);
  // int8 weights, one fp32 scale per output row (a quarter of fp32's bytes).
  const Denoiser d8(d.model(), WeightPrecision::kInt8);
  const Percentiles sg8 = time_stream(d8, s, FilterSettings::Kind::kSgCausal, warmup, frames);
  std::printf("%-52s %9.1f %9.1f %9.1f  (%.2fx fp32, %.2fx fp16)\n", "stream --precision int8, sg-causal", sg8.p50, sg8.p99, sg8.max,
              sg8.p50 / sg.p50, sg8.p50 / sg16.p50);
  // int8 weights and activations (integer products: AVX512-VNNI where the CPU has it, else AVX2,
  // else the portable integer loop).
  const Denoiser dw(d.model(), WeightPrecision::kW8a8);
  const Percentiles sgw = time_stream(dw, s, FilterSettings::Kind::kSgCausal, warmup, frames);
  std::printf("%-52s %9.1f %9.1f %9.1f  (%.2fx fp32, %.2fx int8; %s)\n", "stream --precision w8a8, sg-causal", sgw.p50, sgw.p99, sgw.max,
              sgw.p50 / sg.p50, sgw.p50 / sg8.p50, w8a8_path());
  std::fflush(stdout);

  std::printf("\nfloor (issue 5): p50 <= 60 us end to end with sg-causal: fp32 %s (%.1f us), fp16 %s (%.1f us), int8 %s (%.1f us)\n",
              sg.p50 <= 60.0 ? "met" : "NOT met", sg.p50, sg16.p50 <= 60.0 ? "met" : "NOT met", sg16.p50,
              sg8.p50 <= 60.0 ? "met" : "NOT met", sg8.p50);
  std::printf("issue 13's floor: the paper network at most 25 us p50 end to end: fp16 %s, int8 %s, w8a8 %s\n", sg16.p50 <= 25.0 ? "met" : "NOT met",
              sg8.p50 <= 25.0 ? "met" : "NOT met", sgw.p50 <= 25.0 ? "met" : "NOT met");
  if (!model_file.empty()) time_model_file(model_file, s, warmup, frames, sg.p50);

  if (no_torch) {
    std::printf("PyTorch: skipped (--no-torch)\n");
    return 0;
  }
  if (std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") != 0) {
    std::printf("PyTorch not found (/usr/bin/python3 cannot import torch; run benchmarks/setup_bench.sh): skipping the comparison\n");
    return 0;
  }
  const std::string dir = shared_dir() + "/bench";
  if (!std::filesystem::exists(dir + "/torch_reference.py")) {
    std::printf("PyTorch reference not found (%s/torch_reference.py; set POSEMEND_SHARED): skipping the comparison\n", dir.c_str());
    return 0;
  }
  std::printf("\nPyTorch batch-1 inference, network only, 1 thread (%s/torch_reference.py --mode infer):\n", dir.c_str());
  for (const char* cfg : {"tuned", "asis"}) {
    const TorchResult t = run_torch(cfg, torch_reps);
    if (!t.ok) {
      std::printf("  %-6s failed: %s\n", cfg, t.error.c_str());
      continue;
    }
    std::printf("  %-6s median %.1f us [%.1f-%.1f]: torch network / posemend end to end (p50) = %.2fx fp32, %.2fx fp16, %.2fx int8, "
                "%.2fx w8a8; torch / posemend network alone = %.2fx\n",
                cfg, t.median_us, t.min_us, t.max_us, t.median_us / sg.p50, t.median_us / sg16.p50, t.median_us / sg8.p50,
                t.median_us / sgw.p50, t.median_us / net.p50);
  }
  std::printf("load average after: %s\n", load_average().c_str());
  return 0;
}
