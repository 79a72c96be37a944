// posemend's full training step (forward, MAE on raw outputs, backward, Adam) of the paper's
// network (112 -> 1000 ReLU -> 1 residual block of 1000 -> 112, z-score inside) against Debian's
// PyTorch 1.13 running the same step (/work/shared/bench/torch_reference.py), in ONE run, at
// batch 256 and 1024 with 1 and 2 threads. PyTorch runs in the two environments that
// shared/bench/torch_env.sh defines: 'asis' (thread counts set, the machine's environment
// otherwise) and 'tuned' (OpenBLAS's AVX-512 kernels, malloc kept from trimming, passive OpenMP
// waiting). For each point it prints samples/s (median of the reps after warm-up; min-max in
// brackets), the ratios posemend/tuned and posemend/asis, posemend's GFLOP/s (6 * weights per
// sample, torch_reference.py's gflops_6W convention) and its share of the product-only bound
// (the step's eight matrix products timed alone, same shapes, same threads). Where the CPU has
// a bf16 path (nn/precision.h: AVX512-BF16), the same step with bf16 products is timed at each
// point right after the fp32 one and printed against the same PyTorch fp32 runs (issue 13's
// floor: 2x tuned PyTorch).
//
// Then (and alone with --products-only) one 1000 x 1000 x 256 product, nn::gemm (the own
// AVX-512 kernel on AVX-512 builds) against Eigen's product, in GFLOP/s.
//
// Needs Debian's python3-torch for the PyTorch columns (bash benchmarks/setup_bench.sh installs
// it); without it, only posemend's figures are printed. The reference script is run from where
// it lives: $POSEMEND_SHARED/bench, else the shared/ folder beside the checkout.
//
// OpenMP waiting. 'tuned' PyTorch runs with OMP_WAIT_POLICY=PASSIVE; on this shared 2-core
// machine that setting decides PyTorch's 2-thread figures when another process keeps a core busy
// (spinning workers lose their time slice to it). posemend's step runs on nn's own pool
// (nn/parallel.h: short spin, then sleep), which does not read the variable; it is measured
// twice all the same, as inherited (the headline column) and, in a child process of this
// binary, with OMP_WAIT_POLICY=PASSIVE added as 'tuned' does for PyTorch (column "passive"), to
// show that the setting makes no difference to it.
//
// Usage: bench_train_vs_torch [--products-only] [--no-torch] [--no-passive] [--reps N=5] [--seconds S=0.5]
//        bench_train_vs_torch --posemend-only ...   (machine-readable posemend points, used for the child)
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <dlfcn.h>
#include <sys/syscall.h>
#include <unistd.h>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#ifdef _OPENMP
#include <omp.h>
#endif

#include "benchmarks/bench_support.h"
#include "nn/cpu_features.h"
#include "nn/gemm_avx512.h"
#include "nn/model.h"
#include "nn/precision.h"
#include "nn/train_step.h"

using namespace posemend::nn;
using namespace posemend::bench;

namespace {


// ---------------------------------------------------------------------------------------------
// posemend

struct PosemendPoint {
  Stats sps;            // samples/s of the full step
  Stats product_sps;    // samples/s bound of the step's products alone
  Stats bf16_sps;       // the same step with bf16 products (nn/precision.h), when the CPU has a path
  bool bf16 = false;
  double weights = 0.0;
};

// Why the bf16 step cannot run here ("" when it can).
std::string bf16_unavailable() { return precision_unavailable(Precision::bf16, cpu_features(), active_isa()); }

PosemendPoint measure_posemend(Index batch, int threads, int reps, double target_s, const TrainingPairs& data,
                               bool with_bf16 = false) {
  posemend::bench::set_threads(threads);
  PaperTrainStep run(data, batch);
  PosemendPoint p;
  p.weights = static_cast<double>(weight_count(run.model));
  p.sps = stats(rates(time_reps([&] { run.step(); }, reps, target_s), static_cast<double>(batch)));

  // The step's products alone, with the shapes, transposes and betas the layers use
  // (nn/layers.cpp): forward W * X for the three Dense layers; backward dW = dY * X^T for all
  // three and dX = W^T * dY for the last two (the residual block's accumulates, beta = 1).
  const Index w = 1000, d = 112;
  Matrix w1 = Matrix::Random(w, d), w2 = Matrix::Random(w, w), w3 = Matrix::Random(d, w);
  Matrix x0 = Matrix::Random(d, batch), h1 = Matrix::Random(w, batch), h2 = Matrix::Random(w, batch);
  Matrix h3 = Matrix::Random(w, batch), y = Matrix::Random(d, batch);
  Matrix g3 = Matrix::Random(d, batch), g2 = Matrix::Random(w, batch), gx = Matrix::Random(w, batch);
  Matrix dw1(w, d), dw2(w, w), dw3(d, w);
  auto products = [&] {
    gemm(false, false, 1.0f, w1, x0, 0.0f, h1);
    gemm(false, false, 1.0f, w2, h1, 0.0f, h2);
    gemm(false, false, 1.0f, w3, h3, 0.0f, y);
    gemm(false, true, 1.0f, g3, h3, 0.0f, dw3);
    gemm(true, false, 1.0f, w3, g3, 0.0f, gx);
    gemm(false, true, 1.0f, g2, h1, 0.0f, dw2);
    gemm(true, false, 1.0f, w2, g2, 1.0f, gx);
    gemm(false, true, 1.0f, g2, x0, 0.0f, dw1);
  };
  p.product_sps = stats(rates(time_reps(products, reps, target_s), static_cast<double>(batch)));
  if (with_bf16 && bf16_unavailable().empty()) {
    const ScopedPrecision bf16(Precision::bf16);
    PaperTrainStep mixed(data, batch);
    p.bf16_sps = stats(rates(time_reps([&] { mixed.step(); }, reps, target_s), static_cast<double>(batch)));
    p.bf16 = true;
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// PyTorch (a child process per point)

struct TorchPoint {
  bool ok = false;
  Stats sps;
  std::string error;
};


// One PyTorch training point; `prefix` goes before the python command inside with_cfg (e.g.
// "env OPENBLAS_CORETYPE=Haswell").
TorchPoint run_torch(const std::string& cfg, Index batch, int threads, int reps, const std::string& prefix = "") {
  const TorchRun run = run_torch_reference(cfg, threads,
                                           "--mode train --arch base --batch " + std::to_string(batch) + " --reps " +
                                               std::to_string(reps),
                                           "samples_per_s_median", prefix);
  TorchPoint r;
  const auto med = json_number(run.json, "samples_per_s_median");
  const auto lo = json_number(run.json, "min");
  const auto hi = json_number(run.json, "max");
  if (!run.ok() || !med || !lo || !hi) {
    r.error = run.ok() ? "torch_reference.py printed no figures: " + run.json : run.error;
    return r;
  }
  r.ok = true;
  r.sps = {*med, *lo, *hi};
  return r;
}

// posemend's four points measured by a child process of this binary with OMP_WAIT_POLICY=PASSIVE.
std::vector<TorchPoint> run_passive_child(int reps, double target_s) {
  const std::string cmd = "OMP_WAIT_POLICY=PASSIVE /proc/" + std::to_string(getpid()) +
                          "/exe --posemend-only --reps " + std::to_string(reps) + " --seconds " +
                          std::to_string(target_s) + " 2>&1";
  std::vector<TorchPoint> points(4);
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return points;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), pipe) != nullptr) {
    long batch = 0;
    int threads = 0;
    double med = 0, lo = 0, hi = 0;
    if (std::sscanf(buf.data(), "POINT %ld %d %lf %lf %lf", &batch, &threads, &med, &lo, &hi) == 5) {
      const std::size_t i = (batch == 256 ? 0u : 2u) + (threads == 1 ? 0u : 1u);
      points[i].ok = true;
      points[i].sps = {med, lo, hi};
    }
  }
  pclose(pipe);
  return points;
}

bool torch_available() { return std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0; }


// ---------------------------------------------------------------------------------------------
// The core's fp32 FMA peak: 16 independent chains of 512-bit FMAs (enough to cover the FMA
// latency on two ports), nothing else. The ceiling of any fp32 implementation of the step.

#ifdef __AVX512F__
__attribute__((noinline)) double fma_peak_once(long iterations) {
  volatile float init[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};  // distinct: no CSE
  __m512 a[16];
  for (int i = 0; i < 16; ++i) a[i] = _mm512_set1_ps(init[i]);
  const __m512 mul = _mm512_set1_ps(0.999f), add = _mm512_set1_ps(1e-3f);
  const auto t0 = Clock::now();
  for (long r = 0; r < iterations; ++r) {
#pragma GCC unroll 16
    for (int i = 0; i < 16; ++i) a[i] = _mm512_fmadd_ps(a[i], mul, add);
  }
  const double s = seconds_since(t0);
  __m512 sum = a[0];
  for (int i = 1; i < 16; ++i) sum = _mm512_add_ps(sum, a[i]);
  alignas(64) float lanes[16];
  _mm512_store_ps(lanes, sum);
  volatile float sink = lanes[0] + lanes[15];  // keeps the chains live
  (void)sink;
  return 2.0 * 16.0 * 16.0 * static_cast<double>(iterations) / s / 1e9;
}

// Best of five runs of ~0.1 s, in GFLOP/s, on the calling thread.
double fma_peak_gflops() {
  double best = 0;
  for (int i = 0; i < 5; ++i) best = std::max(best, fma_peak_once(20'000'000));
  return best;
}
#else
double fma_peak_gflops() { return 0; }
#endif

// The core's AMX bf16 peak (TDPBF16PS on four 16 x 16 fp32 accumulator tiles, operands in
// tiles), for reference only: posemend's step is float32 and does not use AMX. 0 when the build
// or the kernel has no AMX (the tile data needs arch_prctl(ARCH_REQ_XCOMP_PERM) on Linux).
#if defined(__AMX_TILE__) && defined(__AMX_BF16__) && defined(__linux__)
double amx_bf16_peak_gflops() {
  constexpr long kReqXcompPerm = 0x1023, kXfeatureXtiledata = 18;
  if (syscall(SYS_arch_prctl, kReqXcompPerm, kXfeatureXtiledata) != 0) return 0;
  struct alignas(64) TileConfig {
    std::uint8_t palette = 1, start_row = 0;
    std::uint8_t reserved[14] = {};
    std::uint16_t colsb[16] = {};
    std::uint8_t rows[16] = {};
  } cfg;
  for (int i = 0; i < 8; ++i) {
    cfg.colsb[i] = 64;
    cfg.rows[i] = 16;
  }
  _tile_loadconfig(&cfg);
  alignas(64) static std::uint16_t a[16 * 32], b[16 * 32];
  for (int i = 0; i < 16 * 32; ++i) a[i] = b[i] = 0x3c00;  // small bf16 values
  _tile_zero(0);
  _tile_zero(1);
  _tile_zero(2);
  _tile_zero(3);
  _tile_loadd(4, a, 64);
  _tile_loadd(5, a, 64);
  _tile_loadd(6, b, 64);
  _tile_loadd(7, b, 64);
  double best = 0;
  for (int rep = 0; rep < 3; ++rep) {
    const long n = 2'000'000;
    const auto t0 = Clock::now();
    for (long i = 0; i < n; ++i) {
      _tile_dpbf16ps(0, 4, 6);
      _tile_dpbf16ps(1, 4, 7);
      _tile_dpbf16ps(2, 5, 6);
      _tile_dpbf16ps(3, 5, 7);
    }
    best = std::max(best, 4.0 * static_cast<double>(n) * 16 * 16 * 32 * 2 / seconds_since(t0) / 1e9);
  }
  alignas(64) static float c[16 * 16];
  _tile_stored(0, c, 64);
  _tile_release();
  volatile float sink = c[0];
  (void)sink;
  return best;
}
#else
double amx_bf16_peak_gflops() { return 0; }
#endif

// ---------------------------------------------------------------------------------------------
// One product, own kernel vs Eigen

// Debian's OpenBLAS (libopenblas.so.0, when installed: benchmarks/setup_bench.sh brings it for
// PyTorch), opened at run time so that posemend never links a BLAS. Its kernels follow
// OPENBLAS_CORETYPE as this process inherited it.
struct OpenBlas {
  using Sgemm = void (*)(const char*, const char*, const int*, const int*, const int*, const float*, const float*,
                         const int*, const float*, const int*, const float*, float*, const int*);
  using SetThreads = void (*)(int);
  Sgemm sgemm = nullptr;
  SetThreads set_threads = nullptr;
  OpenBlas() {
    void* lib = dlopen("libopenblas.so.0", RTLD_NOW | RTLD_LOCAL);
    if (lib == nullptr) return;
    sgemm = reinterpret_cast<Sgemm>(dlsym(lib, "sgemm_"));
    set_threads = reinterpret_cast<SetThreads>(dlsym(lib, "openblas_set_num_threads"));
    if (set_threads == nullptr) sgemm = nullptr;
  }
};

void products_only(int reps, double target_s) {
  const Index m = 1000, n = 256, k = 1000;
  const double flop = 2.0 * static_cast<double>(m * n * k);
  Matrix a = Matrix::Random(m, k), b = Matrix::Random(k, n), c(m, n), ce(m, n), cb(m, n);
  const OpenBlas blas;
  const char* coretype = std::getenv("OPENBLAS_CORETYPE");
  std::printf("\nGEMM alone, C(%ld x %ld) = A(%ld x %ld) * B(%ld x %ld), GFLOP/s median [min-max] of %d reps (%s)\n",
              static_cast<long>(m), static_cast<long>(n), static_cast<long>(m), static_cast<long>(k),
              static_cast<long>(k), static_cast<long>(n), reps,
              detail::own_gemm_available() ? "nn::gemm = own AVX-512 kernel" : "no AVX-512 path: nn::gemm = Eigen");
  std::printf("OpenBLAS: %s\n", blas.sgemm == nullptr ? "libopenblas.so.0 not found (column empty)"
                                  : coretype != nullptr ? (std::string("OPENBLAS_CORETYPE=") + coretype).c_str()
                                                        : "OPENBLAS_CORETYPE unset (its AVX-512 kernels)");
  // Eigen's product as the project builds it: EIGEN_DONT_PARALLELIZE (cmake/Dependencies.cmake), so
  // one thread in both rows; nn::gemm threads Eigen's products itself on paths without AVX-512.
  std::printf("%7s %22s %22s %22s %8s %8s\n", "threads", "nn::gemm", "Eigen (1 thread)", "OpenBLAS", "/Eigen", "/OpenBLAS");
  for (const int threads : {1, 2}) {
    posemend::bench::set_threads(threads);
    const Stats own = stats(rates(time_reps([&] { gemm(false, false, 1.0f, a, b, 0.0f, c); }, reps, target_s), flop / 1e9));
    const Stats eig = stats(rates(time_reps([&] { ce.noalias() = a * b; }, reps, target_s), flop / 1e9));
    Stats ob{0, 0, 0};
    if (blas.sgemm != nullptr) {
      blas.set_threads(threads);
      const int mi = static_cast<int>(m), ni = static_cast<int>(n), ki = static_cast<int>(k);
      const float one = 1.0f, zero = 0.0f;
      ob = stats(rates(time_reps([&] { blas.sgemm("N", "N", &mi, &ni, &ki, &one, a.data(), &mi, b.data(), &ki, &zero,
                                                  cb.data(), &mi); },
                                 reps, target_s),
                       flop / 1e9));
    }
    std::printf("%7d %8.1f [%5.1f-%5.1f] %8.1f [%5.1f-%5.1f] %8.1f [%5.1f-%5.1f] %8.2f %8.2f\n", threads, own.median,
                own.min, own.max, eig.median, eig.min, eig.max, ob.median, ob.min, ob.max, own.median / eig.median,
                ob.median > 0 ? own.median / ob.median : 0.0);
    std::fflush(stdout);
  }
  const double diff = (c - ce).cwiseAbs().maxCoeff() / ce.cwiseAbs().maxCoeff();
  std::printf("max |nn::gemm - Eigen| / max |Eigen| = %.2e\n", diff);
}

}  // namespace

int main(int argc, char** argv) {
  bool only_products = false, no_torch = false, posemend_only = false, no_passive = false;
  int reps = 5;
  double target_s = 0.5;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--products-only") {
      only_products = true;
    } else if (arg == "--no-torch") {
      no_torch = true;
    } else if (arg == "--posemend-only") {
      posemend_only = true;
    } else if (arg == "--no-passive") {
      no_passive = true;
    } else if (arg == "--reps" && i + 1 < argc) {
      reps = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--seconds" && i + 1 < argc) {
      target_s = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--products-only] [--no-torch] [--no-passive] [--posemend-only] [--reps N] [--seconds S]\n", argv[0]);
      return 2;
    }
  }
  std::printf("CPU and kernel path: %s\n", posemend::nn::describe_cpu().c_str());
  if (!posemend_only) std::printf("load average at start: %s\n", load_average().c_str());
  if (only_products) {
    products_only(reps, target_s);
    std::printf("load average at end: %s\n", load_average().c_str());
    return 0;
  }
  const bool torch = !no_torch && torch_available();
  if (!no_torch && !torch) {
    std::printf("PyTorch not found (/usr/bin/python3 cannot import torch; run benchmarks/setup_bench.sh): "
                "posemend's figures only\n");
  }

  const TrainingPairs data = random_training_pairs();
  if (posemend_only) {
    for (const Index batch : {Index{256}, Index{1024}}) {
      for (const int threads : {1, 2}) {
        const PosemendPoint p = measure_posemend(batch, threads, reps, target_s, data);
        std::printf("POINT %ld %d %.1f %.1f %.1f\n", static_cast<long>(batch), threads, p.sps.median, p.sps.min,
                    p.sps.max);
        std::fflush(stdout);
      }
    }
    return 0;
  }
  const char* wait_policy = std::getenv("OMP_WAIT_POLICY");
  std::printf("posemend: OMP_WAIT_POLICY=%s (as inherited); OPENBLAS_CORETYPE=%s in this environment\n",
              wait_policy != nullptr ? wait_policy : "(unset)",
              std::getenv("OPENBLAS_CORETYPE") != nullptr ? std::getenv("OPENBLAS_CORETYPE") : "(unset)");
  std::printf("training step, paper network (112-1000-[1000]-112), MAE, Adam, fp32; samples/s median [min-max], "
              "%d reps\n",
              reps);
  struct Row {
    Index batch;
    int threads;
    PosemendPoint p;
    TorchPoint tuned, asis, haswell;
  };
  // shared/bench/README.md: "this machine's environment sets OPENBLAS_CORETYPE=Haswell", which
  // makes 'asis' PyTorch use OpenBLAS's AVX2 kernels. When this environment does not set it,
  // 'asis' is really AVX-512 OpenBLAS; the documented as-run setting is then measured too
  // (column "asis Haswell": 'asis' plus OPENBLAS_CORETYPE=Haswell, nothing else).
  const bool coretype_unset = std::getenv("OPENBLAS_CORETYPE") == nullptr;
  std::vector<Row> rows;
  for (const Index batch : {Index{256}, Index{1024}}) {
    for (const int threads : {1, 2}) {
      Row r{batch, threads, measure_posemend(batch, threads, reps, target_s, data, true), {}, {}, {}};
      if (torch) {
        r.tuned = run_torch("tuned", batch, threads, reps);
        r.asis = run_torch("asis", batch, threads, reps);
        if (coretype_unset) r.haswell = run_torch("asis", batch, threads, reps, "env OPENBLAS_CORETYPE=Haswell");
      }
      std::printf("  measured batch %ld, %d thread(s): posemend %.0f samples/s; load average %s\n",
                  static_cast<long>(batch), threads, r.p.sps.median, load_average().c_str());
      std::fflush(stdout);
      rows.push_back(r);
    }
  }
  const bool passive = !no_passive && (wait_policy == nullptr || std::string(wait_policy) != "PASSIVE");
  const std::vector<TorchPoint> passive_points = passive ? run_passive_child(reps, target_s) : std::vector<TorchPoint>(4);
  auto cell = [](const TorchPoint& t) {
    char s[64];
    if (t.ok) {
      std::snprintf(s, sizeof s, "%7.0f [%6.0f-%6.0f]", t.sps.median, t.sps.min, t.sps.max);
    } else {
      std::snprintf(s, sizeof s, "%23s", "-");
    }
    return std::string(s);
  };
  auto ratio = [](double num, const TorchPoint& t) {
    char s[16];
    if (t.ok) {
      std::snprintf(s, sizeof s, "%6.2f", num / t.sps.median);
    } else {
      std::snprintf(s, sizeof s, "%6s", "-");
    }
    return std::string(s);
  };
  std::printf("\n%5s %3s | %23s %7s %5s %7s | %23s %23s %23s | %6s %6s %6s | %23s %6s %6s\n", "batch", "thr",
              "posemend", "GFLOP/s", "prod%", "prodGF", "torch tuned", "torch asis", "torch asis Haswell", "/tuned",
              "/asis", "/Hasw", "posemend passive", "/tuned", "/asis");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    const TorchPoint& pp = passive_points[i];
    const double gf = r.p.sps.median * 6.0 * r.p.weights / 1e9;
    const double prod_gf = r.p.product_sps.median * 6.0 * r.p.weights / 1e9;
    std::printf("%5ld %3d | %7.0f [%6.0f-%6.0f] %7.1f %4.0f%% %7.1f | %s %s %s | %s %s %s | %s %s %s\n",
                static_cast<long>(r.batch), r.threads, r.p.sps.median, r.p.sps.min, r.p.sps.max, gf,
                100.0 * r.p.sps.median / r.p.product_sps.median, prod_gf, cell(r.tuned).c_str(), cell(r.asis).c_str(),
                cell(r.haswell).c_str(), ratio(r.p.sps.median, r.tuned).c_str(), ratio(r.p.sps.median, r.asis).c_str(),
                ratio(r.p.sps.median, r.haswell).c_str(), cell(pp).c_str(),
                pp.ok ? ratio(pp.sps.median, r.tuned).c_str() : "     -", pp.ok ? ratio(pp.sps.median, r.asis).c_str() : "     -");
    for (const TorchPoint* t : {&r.tuned, &r.asis, &r.haswell}) {
      if (torch && !t->ok && !(t == &r.haswell && !coretype_unset)) std::printf("      %s\n", t->error.c_str());
    }
  }
  // bf16 mixed precision (issue 13 item 2: bf16 products, fp32 accumulation, master weights and
  // Adam): the same step, same points, against the same PyTorch fp32 runs.
  if (const std::string why = bf16_unavailable(); !why.empty()) {
    std::printf("\nbf16 step not measured: %s\n", why.c_str());
  } else {
    std::printf("\nbf16 mixed-precision step (bf16 products, fp32 accumulation and Adam), same points:\n");
    std::printf("%5s %3s | %23s %7s | %6s %6s %6s\n", "batch", "thr", "posemend bf16", "/fp32", "/tuned", "/asis",
                "/Hasw");
    for (const Row& r : rows) {
      std::printf("%5ld %3d | %7.0f [%6.0f-%6.0f] %7.2f | %s %s %s\n", static_cast<long>(r.batch), r.threads,
                  r.p.bf16_sps.median, r.p.bf16_sps.min, r.p.bf16_sps.max, r.p.bf16_sps.median / r.p.sps.median,
                  ratio(r.p.bf16_sps.median, r.tuned).c_str(), ratio(r.p.bf16_sps.median, r.asis).c_str(),
                  ratio(r.p.bf16_sps.median, r.haswell).c_str());
    }
  }
  if (!coretype_unset) std::printf("(OPENBLAS_CORETYPE is set here, so 'asis' already runs as the machine documents it)\n");
  std::printf("GFLOP/s = samples/s x 6 x %.0f weights; prod%% = step rate / rate of the step's products alone "
              "(prodGF/s, same convention)\n",
              static_cast<double>(weight_count(build_model(ModelSpec{}))));
  // The arithmetic ceiling: no fp32 implementation of this step can exceed the FMA peak.
  posemend::bench::set_threads(1);
  const double peak = fma_peak_gflops();
  if (peak > 0) {
    const double flop_per_sample = 6.0 * static_cast<double>(rows.front().p.weights);
    const double ceiling = peak * 1e9 / flop_per_sample;
    std::printf("\none core's fp32 FMA peak (16 chains of 512-bit FMAs): %.1f GFLOP/s = %.0f samples/s at 100%% of peak "
                "(6 x weights flop per sample); per thread count, posemend reaches:\n",
                peak, ceiling);
    for (const Row& r : rows) {
      const TorchPoint& as_run = coretype_unset ? r.haswell : r.asis;
      std::printf("  batch %4ld, %d thread(s): %5.1f%% of %d x peak", static_cast<long>(r.batch), r.threads,
                  100.0 * r.p.sps.median / (ceiling * r.threads), r.threads);
      if (as_run.ok) {
        std::printf("; 3 x torch as run (%s) = %.0f samples/s = %.1f%% of %d x peak", coretype_unset ? "Haswell" : "asis",
                    3.0 * as_run.sps.median, 100.0 * 3.0 * as_run.sps.median / (ceiling * r.threads), r.threads);
      }
      std::printf("\n");
    }
  }
  if (const double amx = amx_bf16_peak_gflops(); amx > 0) {
    std::printf("for reference, one core's AMX bf16 peak (TDPBF16PS, operands in tiles): %.0f GFLOP/s = %.1fx the fp32 FMA "
                "peak; posemend's steps do not use AMX (its bf16 step runs on AVX512-BF16, vdpbf16ps)\n",
                amx, peak > 0 ? amx / peak : 0.0);
  }
  products_only(reps, target_s);
  std::printf("load average at end: %s\n", load_average().c_str());
  return 0;
}
