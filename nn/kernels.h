// Internal: the per-instruction-set kernels behind nn::gemm, Adam and the dense layers'
// elementwise passes (and infer/half_model's products), and the one choice between them.
//
// Each path's kernels live in their own translation units (nn/kernels.cpp: portable;
// nn/kernels_avx2.cpp, nn/kernels_avx512.cpp, nn/gemm_avx512.cpp, nn/gemm_avx512bf16.cpp:
// compiled with that set's -m flags by nn/CMakeLists.txt, on x86 only), reached only through
// the function pointers of the table here, so no instruction of a set the CPU lacks ever runs.
// This header includes no Eigen: the ISA files must not instantiate the project's Eigen with
// their flags (an inline function compiled with -mavx512f could be the copy the linker keeps
// for everyone).
//
// Which results change bits between paths:
//  - adam, bias_act, act_grad: none. Every path does the same IEEE operations in the same
//    order for each element (nn/elementwise.inc; those files are compiled with
//    -ffp-contract=off, sqrt and division are exact), so portable, AVX2 and AVX-512 agree bit for bit.
//  - gemm_eigen / gemm_large: yes. Vector width, blocking and FMA change the summation order
//    and rounding; each path is within the gamma_{k+2} bound of the exact product
//    (tests/test_nn_dispatch.cpp), and for a fixed path the thread-count guarantees of
//    nn/gemm.cpp hold.
//  - gemm_bf16: a different product (inputs rounded to bf16), used only when asked for
//    (nn::ScopedPrecision); never by the fp32 path.
#pragma once

#include <cstddef>
#include <cstdint>

#include "nn/cpu_features.h"
#include "nn/index.h"

namespace posemend::nn::detail {

struct AdamCoefficients {
  float b1, c1, b2, c2, eps, step_size, inv_sqrt_bc2, decay;
  bool decoupled;  // multiply p by decay first (AdamW)
};

// The activations with a path per ISA (elu stays on Eigen's expm1 in nn/layers.cpp).
enum class SimpleAct { identity, relu, leaky_relu };

// C = alpha * op(A) * op(B) + beta * C, column-major, op(A) m x k, op(B) k x n, leading dimensions
// lda/ldb/ldc; beta == 0: C is not read. C must not overlap A or B.
using GemmFn = void (*)(bool ta, bool tb, Index m, Index n, Index k, float alpha, const float* a, Index lda,
                        const float* b, Index ldb, float beta, float* c, Index ldc);
// The same, on up to `threads` threads (nn/gemm_avx512.h).
using ThreadedGemmFn = void (*)(bool ta, bool tb, Index m, Index n, Index k, float alpha, const float* a,
                                Index lda, const float* b, Index ldb, float beta, float* c, Index ldc, int threads);

struct Kernels {
  Isa isa;
  // Eigen's product compiled for this ISA (any shape; Eigen threads large ones itself).
  GemmFn gemm_eigen;
  // The own blocked kernel for large products, or nullptr (then gemm_eigen does them).
  ThreadedGemmFn gemm_large;
  // The bf16 mixed-precision product (nn/gemm_avx512.h: gemm_own_bf16), or nullptr when the CPU
  // lacks AVX512-BF16 (and on every table but the AVX-512 one).
  ThreadedGemmFn gemm_bf16;
  // One Adam update of n parameters (nn/optim.h's formula).
  void (*adam)(Index n, float* p, const float* g, float* m, float* v, const AdamCoefficients& k);
  // y[i] = act(y[i] + b[i]) for i < n; b == nullptr: y[i] = act(y[i]).
  void (*bias_act)(SimpleAct act, float alpha, float* y, const float* b, Index n);
  // d[i] = s[i] * act'(y[i]) (read from the output y; s and d may be the same array); db != nullptr:
  // db[i] += d[i].
  void (*act_grad)(SimpleAct act, float alpha, const float* y, const float* s, float* d, float* db, Index n);
  // Half-precision weight rows times x (infer/half_model.cpp): y[r] = sum_k w[r][k] x[k] for r <
  // rows, rows of `stride` halves (a multiple of 32, 32-byte aligned), x 64-byte aligned and zero
  // padded to stride. fp16: IEEE half, else bf16. reverse: visit the rows last to first (same
  // results). nullptr on the portable path (HalfModel's scalar loop).
  void (*half_gemv)(bool fp16, const std::uint16_t* w, Index rows, Index stride, bool reverse, const float* x,
                    float* y);
  // The same for int8 weight rows (infer/half_model.h's int8 format): y[r] = sum_k float(w[r][k]) x[k],
  // rows of `stride` int8 (a multiple of 32, 32-byte aligned), each int8 widened exactly to fp32
  // and FMA'd with x in fp32. The row's scale is applied by the caller, the same on every path.
  // nullptr on the portable path.
  void (*int8_gemv)(const std::int8_t* w, Index rows, Index stride, bool reverse, const float* x, float* y);
  // int8 weight rows times int8 activations (infer/half_model.h's w8a8 format): x holds the
  // activations as u = q + 128 (uint8, q in [-127, 127]), row_sum[r] = sum_k w[r][k], and
  // y[r] = float(sum_k w[r][k] u[k] - 128 row_sum[r]) * sx, the integer sum exact (so every path
  // gives the same bits). Rows of `stride` int8, a multiple of 64, 64-byte aligned. vpdpbusd on a
  // CPU with AVX512-VNNI (zmm) or AVX-VNNI (ymm), vpmaddwd on 16-bit widened operands on the
  // others with AVX2 (all exact: w8a8_kernel); nullptr on the portable path (HalfModel then runs
  // the same integer loop).
  void (*w8a8_gemv)(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                    const std::uint8_t* x, float sx, float* y);
};

// The table for `isa`, or nullptr when this CPU (or this build: non-x86) lacks it.
const Kernels* kernels_for(Isa isa);

// Each x86 w8a8 kernel by name, so that tests can check every one the CPU can run against the
// integer loop (the tables hold only the best): nullptr where the CPU or the build lacks its set.
enum class W8a8Kernel { avx2, avx_vnni, avx512_vnni };
using W8a8Fn = void (*)(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                        const std::uint8_t* x, float sx, float* y);
W8a8Fn w8a8_kernel(W8a8Kernel which);
// Those kernels (x86 only: nn/half_gemv_avx2.cpp, nn/gemv_avxvnni.cpp, nn/gemv_avx512vnni.cpp),
// declared here for the tables and w8a8_kernel; reach them only through those.
void w8a8_gemv_avx2(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                    const std::uint8_t* x, float sx, float* y);
void w8a8_gemv_avxvnni(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                       const std::uint8_t* x, float sx, float* y);
void w8a8_gemv_avx512vnni(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                          const std::uint8_t* x, float sx, float* y);

// The table in use: a ScopedIsa's while one is alive, else active_isa()'s.
const Kernels& kernels();

// Forces a path for the scope (tests and benchmarks comparing paths in one process). Not
// thread-safe against kernels running concurrently; the path must be one kernels_for() has
// (checked: CheckError naming the path).
class ScopedIsa {
 public:
  explicit ScopedIsa(Isa isa);
  ~ScopedIsa();
  ScopedIsa(const ScopedIsa&) = delete;
  ScopedIsa& operator=(const ScopedIsa&) = delete;

 private:
  const Kernels* previous_;
};

// Per-ISA tables (defined in the ISA files, which exist on x86 only).
const Kernels& kernels_avx2();
const Kernels& kernels_avx512();

}  // namespace posemend::nn::detail
