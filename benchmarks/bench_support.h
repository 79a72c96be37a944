// What the benchmarks share: timing (repetitions calibrated to a duration, median and range),
// the thread count, the machine's load, where ../shared is, and running the shared PyTorch
// reference script (/work/shared/bench/torch_reference.py) in a child process.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "nn/model.h"
#include "nn/threads.h"
#include "nn/train_step.h"

namespace posemend::bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Stats {
  double median = 0.0, min = 0.0, max = 0.0;
};

inline Stats stats(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return {v[n / 2], v[0], v[n - 1]};
}

// The thread count nn/ uses (nn/threads.h), and OpenMP's for the offline code's loops.
inline void set_threads(int n) {
  nn::set_threads(n);
#ifdef _OPENMP
  omp_set_num_threads(n);
#endif
}

inline std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

// Calls f repeatedly: warm-up, calibration to ~target_s per rep, then `reps` reps; returns the
// seconds per call of each rep.
inline std::vector<double> time_reps(const std::function<void()>& f, int reps, double target_s) {
  for (int i = 0; i < 3; ++i) f();
  auto t0 = Clock::now();
  int calib = 0;
  while (seconds_since(t0) < 0.1) {
    f();
    ++calib;
  }
  const int inner = std::max(1, static_cast<int>(target_s / (seconds_since(t0) / calib)));
  std::vector<double> per_call;
  for (int r = 0; r < reps; ++r) {
    t0 = Clock::now();
    for (int i = 0; i < inner; ++i) f();
    per_call.push_back(seconds_since(t0) / inner);
  }
  return per_call;
}

// work / seconds for each entry.
inline std::vector<double> rates(const std::vector<double>& seconds, double work) {
  std::vector<double> r;
  for (double s : seconds) r.push_back(work / s);
  return r;
}

// The training benchmarks' data: 8,192 random 112-feature targets and inputs = target + 10%
// noise (the step's speed does not depend on the values).
struct TrainingPairs {
  nn::Matrix clean, noisy;
};
inline TrainingPairs random_training_pairs(nn::Index samples = 8192) {
  std::mt19937_64 rng(1);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  TrainingPairs d{nn::Matrix(112, samples), nn::Matrix(112, samples)};
  for (nn::Index i = 0; i < d.clean.size(); ++i) {
    d.clean.data()[i] = normal(rng);
    d.noisy.data()[i] = d.clean.data()[i] + 0.1f * normal(rng);
  }
  return d;
}

// The paper's network (nn::ModelSpec{} defaults: 112 -> 1000 ReLU -> 1 residual block of 1000
// -> 112, z-score fitted on the data) with Adam and MAE, stepping through `batch`-column slices
// of the data in turn. step() is one full training step; next_batch() gives the next slice for
// benchmarks that time the phases themselves.
class PaperTrainStep {
 public:
  PaperTrainStep(const TrainingPairs& data, nn::Index batch)
      : data_(data), batch_(batch), batches_(data.clean.cols() / batch),
        model(nn::build_model(nn::ModelSpec{})), opt(nn::Adam(model.parameter_count())) {
    nn::fit_zscore(model, data.noisy, data.clean);
  }
  struct Batch {
    nn::ConstMatRef input, target;
  };
  Batch next_batch() {
    const nn::Index start = (next_++ % batches_) * batch_;
    return {data_.noisy.middleCols(start, batch_), data_.clean.middleCols(start, batch_)};
  }
  void step() {
    const Batch b = next_batch();
    nn::train_step(model, ws, opt, mae, b.input, b.target, 1e-3f);
  }

 private:
  const TrainingPairs& data_;
  nn::Index batch_, batches_, next_ = 0;

 public:
  nn::Model model;
  nn::Workspace ws;
  nn::Optimizer opt;
  const nn::LossSpec mae{};
};

// The shared folder: $POSEMEND_SHARED, else the one beside the checkout (set by CMake).
inline std::string shared_dir() {
  if (const char* env = std::getenv("POSEMEND_SHARED"); env != nullptr && *env != '\0') return env;
  return POSEMEND_SHARED_DEFAULT;
}

// The number after "key": in a one-line JSON object, if present.
inline std::optional<double> json_number(const std::string& line, const std::string& key) {
  const std::string pattern = "\"" + key + "\":";
  const auto pos = line.find(pattern);
  if (pos == std::string::npos) return std::nullopt;
  return std::strtod(line.c_str() + pos + pattern.size(), nullptr);
}

// One run of torch_reference.py under torch_env.sh's configuration `cfg` with `threads`
// threads: `prefix` goes before the python command (e.g. "env OPENBLAS_CORETYPE=Haswell"),
// `args` after the script. Returns the last output line that is a JSON object containing
// `key`, or an error (with the start of the output) in `error`.
struct TorchRun {
  std::string json;
  std::string error;
  bool ok() const { return error.empty(); }
};

inline TorchRun run_torch_reference(const std::string& cfg, int threads, const std::string& args, const std::string& key,
                                    const std::string& prefix = "") {
  const std::string dir = shared_dir() + "/bench";
  const std::string t = std::to_string(threads);
  const std::string cmd = "cd '" + dir + "' && bash -c '. ./torch_env.sh; with_cfg " + cfg + " " + t + " " + prefix +
                          " /usr/bin/python3 torch_reference.py --threads " + t + " " + args + "' 2>&1";
  TorchRun r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) {
    r.error = "cannot start: " + cmd;
    return r;
  }
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), pipe) != nullptr) out += buf.data();
  const int status = pclose(pipe);
  std::size_t start = 0;
  while (start < out.size()) {
    const std::size_t end = std::min(out.find('\n', start), out.size());
    const std::string line = out.substr(start, end - start);
    if (line.rfind('{', 0) == 0 && line.find("\"" + key + "\"") != std::string::npos) r.json = line;
    start = end + 1;
  }
  if (status != 0 || r.json.empty())
    r.error = "torch_reference.py failed (status " + std::to_string(status) + "): " + out.substr(0, 400);
  return r;
}

}  // namespace posemend::bench
