// Per-frame end-to-end latency of live denoising with fp32 weights (infer/denoiser.h
// StreamDenoiser, Eigen GEMV) against reduced weights (infer/half_model.h: fp16, bf16 and int8
// with one scale per output row, all with fp32 accumulation) in the same run, on ONE thread, for the paper's network (112 -> 1000 ReLU
// -> one residual block of 1000 -> 112, z-score inside; random weights fitted to a synthetic
// walk, or a trained model with --model), plus the accuracy cost of the reduced weights.
//
// Latency: a synthetic walking figure (1,000 distinct frames, cycled, a few joints occluded);
// every frame timed alone with steady_clock after a warm-up; p50, p99 and max over --frames
// frames (default 20,000). The 16-bit streams repeat StreamDenoiser::push step by step
// (StreamEncoder, network, causal Savitzky-Golay / One Euro, decode_frame), only the network
// call differs. COLD rows: 8 MiB of other memory traffic (untimed) before every frame, as the
// rest of an application would do in the 33 ms between frames; --frames / 4 frames. Variants are measured round-robin over --rounds rounds so that a load change
// (another build on the machine) hits all of them alike; every round is printed.
//
// Accuracy: outputs of the 16-bit models against the fp32 model on many realistic rows (the
// synthetic walk and, if ../shared is present, a few CMU trials: load_motion, resampled to
// 30 Hz, encode_sequence, corrupted with corrupt_rows(calibrated_noise(), both)): max and mean
// |y16 - y32|, and the MAE against the clean features of fp32 and of each 16-bit model.
//
// Usage: bench_half_latency [--frames N=20000] [--warmup N=2000] [--rounds N=2] [--model FILE.h5]
//                           [--trials 02_01,02_05,...] [--no-cmu]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "benchmarks/latency_support.h"
#include "infer/denoiser.h"
#include "infer/half_model.h"
#include "nn/cpu_features.h"
#include "mocap/motion_source.h"
#include "mocap/noise.h"
#include "mocap/pipeline.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "train/prepare.h"

using namespace posemend;
using namespace posemend::bench;

namespace {

// Stands for the rest of an application between two frames (33 ms at 30 Hz): reads and writes
// 8 MiB, so that the weights are no longer in L2 (and partly not in L3) when the next frame
// comes. Not timed.
void other_work() {
  static std::vector<std::uint64_t> junk(std::size_t{1} << 20);
  for (std::size_t i = 0; i < junk.size(); i += 8) junk[i] += i;
}

// Times `step(i)` for warmup + frames calls, one by one (other_work() between calls if `cold`).
Percentiles time_calls(const std::function<void(int)>& step, int warmup, int frames, bool cold = false) {
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(frames));
  for (int i = 0; i < warmup + frames; ++i) {
    if (cold) other_work();
    const auto t0 = Clock::now();
    step(i);
    const auto t1 = Clock::now();
    if (i >= warmup) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  return percentiles(std::move(us));
}

template <class Stream>
Percentiles time_stream(Stream& stream, const PoseSequence& s, int warmup, int frames, bool cold = false) {
  std::array<Vec3, kJointCount> pos;
  std::array<Quat, kJointCount> rot;
  return time_calls(
      [&](int i) {
        const std::size_t at = PoseSequence::at(i % s.frames, 0);
        stream.push(&s.position_m[at], &s.rotation[at], &s.confidence[at], pos.data(), rot.data());
      },
      warmup, frames, cold);
}

struct RowSet {
  std::string name;
  std::vector<float> clean, noisy;  // rows x 112
};

struct Accuracy {
  double max_diff = 0, sum_diff = 0, sum_err = 0;
  std::size_t n = 0;
};

void print_accuracy(const Denoiser& d, const std::vector<const Denoiser*>& reduced, const RowSet& set) {
  const std::size_t rows = set.noisy.size() / kFeatureCount;
  std::vector<float> y32(set.noisy.size());
  nn::Workspace ws;
  d.run_features(set.noisy, y32, ws);
  double err32 = 0, err_in = 0;
  for (std::size_t i = 0; i < y32.size(); ++i) {
    err32 += std::abs(static_cast<double>(y32[i]) - static_cast<double>(set.clean[i]));
    err_in += std::abs(static_cast<double>(set.noisy[i]) - static_cast<double>(set.clean[i]));
  }
  const auto n = static_cast<double>(y32.size());
  std::printf("  %-34s %6zu rows: corrupted input MAE %.5f, fp32 MAE %.6f\n", set.name.c_str(), rows, err_in / n, err32 / n);
  for (const Denoiser* r : reduced) {
    const HalfModel& h = *r->half();
    std::vector<float> y(set.noisy.size());
    HalfModel::Scratch scratch;
    h.run_rows(set.noisy, y, scratch);
    double max_diff = 0, sum_diff = 0, err = 0, scale = 0;
    for (std::size_t i = 0; i < y.size(); ++i) {
      const double diff = std::abs(static_cast<double>(y[i]) - static_cast<double>(y32[i]));
      max_diff = std::max(max_diff, diff);
      sum_diff += diff;
      err += std::abs(static_cast<double>(y[i]) - static_cast<double>(set.clean[i]));
      scale = std::max(scale, std::abs(static_cast<double>(y32[i])));
    }
    std::printf("    %s: |y - y_fp32| max %.2e mean %.2e (max |y_fp32| %.2f); MAE %.6f, change vs fp32 %+.2e (%+.4f %%)\n",
                to_string(h.format()), max_diff, sum_diff / n, scale, err / n, (err - err32) / n,
                100.0 * (err - err32) / err32);
  }
}

RowSet corrupted(const std::string& name, const EncodedSequence& enc, std::size_t first_row) {
  RowSet r;
  r.name = name;
  r.clean = enc.features;
  r.noisy.resize(r.clean.size());
  corrupt_rows(r.clean, r.noisy, first_row, calibrated_noise(), NoiseVariant::kBoth, 20240311);
  return r;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 20000, warmup = 2000, rounds = 2;
  std::string model_path, trials = "02_01,02_05,02_06,07_01,09_01,16_15";
  bool no_cmu = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (a == "--warmup" && i + 1 < argc) warmup = std::atoi(argv[++i]);
    else if (a == "--rounds" && i + 1 < argc) rounds = std::atoi(argv[++i]);
    else if (a == "--model" && i + 1 < argc) model_path = argv[++i];
    else if (a == "--trials" && i + 1 < argc) trials = argv[++i];
    else if (a == "--no-cmu") no_cmu = true;
    else {
      std::fprintf(stderr,
                   "usage: bench_half_latency [--frames N=20000] [--warmup N=2000] [--rounds N=2] [--model FILE.h5] "
                   "[--trials 02_01,...] [--no-cmu]\n");
      return 2;
    }
  }
  if (frames < 1 || warmup < 0 || rounds < 1) {
    std::fprintf(stderr, "bench_half_latency: --frames and --rounds must be >= 1 and --warmup >= 0\n");
    return 2;
  }
  set_threads(1);
  const PoseSequence s = walking(1000);
  const Denoiser d = model_path.empty() ? paper_network(s) : Denoiser::load(model_path);
  // The same model with half-size weights: StreamDenoiser then runs them (Denoiser::half()).
  const Denoiser d16(d.model(), WeightPrecision::kFp16), d_bf16(d.model(), WeightPrecision::kBf16),
      d8(d.model(), WeightPrecision::kInt8);
  const std::vector<const Denoiser*> reduced{&d16, &d_bf16, &d8};
  std::printf("bench_half_latency: %s (%ld weights: %.2f MB fp32, %.2f MB as 16-bit, %.2f MB as int8 + scales, incl. padding), SIMD kernel %s,\n"
              "one thread, %d frames timed one by one after %d of warm-up, %d round(s); load average %s\n\n",
              model_path.empty() ? "the paper's network, random weights" : model_path.c_str(),
              static_cast<long>(nn::weight_count(d.model().model)), 4e-6 * static_cast<double>(nn::weight_count(d.model().model)),
              1e-6 * static_cast<double>(d16.half()->weight_bytes()), 1e-6 * static_cast<double>(d8.half()->weight_bytes()), HalfModel::simd() ? nn::to_string(nn::active_isa()) : "OFF (scalar)", frames,
              warmup, rounds, load_average().c_str());

  const EncodedSequence enc = encode_sequence(s, PipelineSettings{});
  auto row = [&](int i) {
    return std::span<const float>(enc.features.data() + static_cast<std::size_t>(i % s.frames) * kFeatureCount, kFeatureCount);
  };
  std::vector<float> out(kFeatureCount);
  nn::Workspace ws;
  HalfModel::Scratch scratch;

  struct Variant {
    std::string name;
    std::function<Percentiles()> run;
  };
  std::vector<Variant> variants;
  variants.push_back({"network alone, fp32 (Denoiser::run_features)", [&] {
                        return time_calls([&](int i) { d.run_features(row(i), out, ws); }, warmup, frames);
                      }});
  for (const Denoiser* r : reduced)
    variants.push_back({std::string("network alone, ") + to_string(r->half()->format()) + " (HalfModel::run)", [&, r] {
                          return time_calls([&](int i) { r->half()->run(row(i), out, scratch); }, warmup, frames);
                        }});
  for (auto kind : {FilterSettings::Kind::kSgCausal, FilterSettings::Kind::kNone}) {
    const char* fname = kind == FilterSettings::Kind::kSgCausal ? "sg-causal" : "none";
    variants.push_back({std::string("stream ") + fname + ", fp32 (StreamDenoiser)", [&d, &s, kind, warmup, frames] {
                          FilterSettings fs;
                          fs.kind = kind;
                          StreamDenoiser st(d, fs);
                          return time_stream(st, s, warmup, frames);
                        }});
    for (const Denoiser* r : reduced)
      variants.push_back({std::string("stream ") + fname + ", " + to_string(r->half()->format()) + " (StreamDenoiser)",
                          [r, &s, kind, warmup, frames] {
                            FilterSettings fs;
                            fs.kind = kind;
                            StreamDenoiser st(*r, fs);
                            return time_stream(st, s, warmup, frames);
                          }});
  }

  // The same with 8 MiB of other memory traffic between frames (caches no longer warm).
  const int cold_frames = std::max(1, frames / 4), cold_warmup = std::min(warmup, 200);
  variants.push_back({"COLD stream sg-causal, fp32 (StreamDenoiser)", [&d, &s, cold_warmup, cold_frames] {
                        FilterSettings fs;
                        fs.kind = FilterSettings::Kind::kSgCausal;
                        StreamDenoiser st(d, fs);
                        return time_stream(st, s, cold_warmup, cold_frames, true);
                      }});
  for (const Denoiser* r : reduced)
    variants.push_back({std::string("COLD stream sg-causal, ") + to_string(r->half()->format()) + " (StreamDenoiser)",
                        [r, &s, cold_warmup, cold_frames] {
                          FilterSettings fs;
                          fs.kind = FilterSettings::Kind::kSgCausal;
                          StreamDenoiser st(*r, fs);
                          return time_stream(st, s, cold_warmup, cold_frames, true);
                        }});

  std::printf("%-52s %5s %9s %9s %9s\n", "microseconds per frame", "round", "p50", "p99", "max");
  std::vector<std::vector<Percentiles>> results(variants.size());
  for (int r = 0; r < rounds; ++r) {
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const Percentiles p = variants[v].run();
      results[v].push_back(p);
      std::printf("%-52s %5d %9.1f %9.1f %9.1f\n", variants[v].name.c_str(), r + 1, p.p50, p.p99, p.max);
      std::fflush(stdout);
    }
    std::printf("  (load average %s)\n", load_average().c_str());
  }
  std::printf("\nbest p50 over rounds (us):\n");
  for (std::size_t v = 0; v < variants.size(); ++v) {
    double best = results[v].front().p50;
    for (const Percentiles& p : results[v]) best = std::min(best, p.p50);
    std::printf("  %-52s %9.1f\n", variants[v].name.c_str(), best);
  }

  std::printf("\naccuracy cost of the reduced weights (outputs on corrupted rows, raw feature units):\n");
  print_accuracy(d, reduced, corrupted("synthetic walk", enc, 0));
  const std::string cmu = shared_dir() + "/data/cmu";
  if (no_cmu) {
    std::printf("  CMU trials: skipped (--no-cmu)\n");
  } else if (!std::filesystem::exists(cmu)) {
    std::printf("  CMU trials: %s not found (set POSEMEND_SHARED): skipped\n", cmu.c_str());
  } else {
    MotionSourceOptions o;
    o.mapping_dir = std::string(POSEMEND_SOURCE_DIR) + "/configs/skeletons";
    RowSet all;
    all.name = "CMU, all listed trials";
    std::size_t first_row = 0;
    for (const std::string& t : split(trials)) {
      const std::string subject = t.substr(0, t.find('_'));
      const std::string dir = cmu + "/subjects/" + subject + "/";
      try {
        const PoseSequence p = resample(load_motion({dir + subject + ".asf", dir + t + ".amc"}, o).sequence, 30);
        const EncodedSequence e = encode_sequence(p, d.pipeline());
        RowSet r = corrupted("CMU " + t, e, first_row);
        first_row += static_cast<std::size_t>(e.frames);
        print_accuracy(d, reduced, r);
        all.clean.insert(all.clean.end(), r.clean.begin(), r.clean.end());
        all.noisy.insert(all.noisy.end(), r.noisy.begin(), r.noisy.end());
      } catch (const std::exception& e) {
        std::printf("  CMU %s: skipped (%s)\n", t.c_str(), e.what());
      }
    }
    if (!all.clean.empty()) print_accuracy(d, reduced, all);
  }
  std::printf("load average after: %s\n", load_average().c_str());
  return 0;
}
