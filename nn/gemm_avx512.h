// Internal: the library's own AVX-512 fp32 GEMM behind nn::gemm (nn/tensor.h), on raw
// column-major arrays. Declared here so that tests and benchmarks can call the kernel directly
// (bypassing the small-shape fallback to Eigen) and compare it with Eigen's product. Compiled
// with AVX-512 flags on x86 only (nn/CMakeLists.txt), and called only through
// kernels_for(Isa::avx512)->gemm_large, which exists only on a CPU that has AVX-512.
//
// Design (nn/gemm_driver.inc, shared with the bf16 kernel): GotoBLAS/BLIS-style. op(A) is
// packed into 32-row micro-panels, op(B) into 14-column micro-panels (thread-local, 64-byte
// aligned buffers that grow to the largest block seen and are then reused, so no allocation
// after warm-up), and a 32 x 14 register tile (28 zmm accumulators, broadcast-FMA) runs over
// each inner-dimension block of at most kMaxKc. Edge tiles use the same kernel with fewer
// columns / a 16-row half and masked stores, so no C element outside the matrix is read or
// written.
//
// Determinism. Every element of C is computed by exactly one thread, as one FMA chain per
// inner-dimension block in increasing k, and the blocks (a function of K alone) are added to C
// in increasing order. Threads only split C into disjoint strips of rows or columns (whichever
// thread takes a strip computes it the same way), so the result is bit-identical for any thread
// count (tested in tests/test_nn_gemm.cpp).
#pragma once

#include "nn/kernels.h"

namespace posemend::nn::detail {

// True when this process may run the kernel: the CPU has AVX-512 and the path in use
// (nn/kernels.h: POSEMEND_ISA, a ScopedIsa) is the AVX-512 one. nn::gemm then sends large
// products to it; reach it through kernels().gemm_large, never by name (it exists on x86 only).
bool own_gemm_available();

// C = alpha * op(A) * op(B) + beta * C, all column-major with leading dimensions lda/ldb/ldc,
// op(A): m x k, op(B): k x n, C: m x n; m, n, k >= 0. beta == 0: C is not read. threads >= 1
// (capped by the work; 1 inside an OpenMP parallel region or an nn team, nn/parallel.h). Requires an AVX-512 CPU
// and C not overlapping A or B. Throws std::bad_alloc if a pack buffer cannot be allocated.
void gemm_own(bool transpose_a, bool transpose_b, Index m, Index n, Index k, float alpha, const float* a, Index lda,
              const float* b, Index ldb, float beta, float* c, Index ldc, int threads);

// The same contract, with op(A) and op(B) rounded to bf16 (nearest, ties to even) as they are
// packed and the products accumulated in fp32 by vdpbf16ps (nn/gemm_avx512bf16.cpp): the bf16
// mixed-precision product of nn::ScopedPrecision (nn/tensor.h). Same blocking and threading as
// gemm_own, so also bit-identical for any thread count. Requires AVX512-BF16; reach it through
// kernels().gemm_bf16, never by name.
void gemm_own_bf16(bool transpose_a, bool transpose_b, Index m, Index n, Index k, float alpha, const float* a,
                   Index lda, const float* b, Index ldb, float beta, float* c, Index ldc, int threads);

// The own kernels' inner-dimension blocking, a function of k alone: ceil(k / max_kc) blocks of
// one size, rounded up to a multiple of grain (the last block takes the rest). Each element of C
// is summed block by block in increasing k (above), so a product over a slice of K that starts
// and ends on these block boundaries, added to C (beta = 1) after the preceding slices', gives
// the whole product's bits; nn::batch_gradient relies on it (nn/train_step.h). Portable code
// (nn/gemm.cpp); nn/gemm_driver.inc calls it with its kernel's constants below.
Index gemm_k_block(Index k, Index max_kc, Index grain);
inline constexpr Index kFp32MaxKc = 384;  // fp32 kernel: one B micro-panel of kc x 14 floats in L1
inline constexpr Index kBf16MaxKc = 768;  // bf16 kernel: the same bytes, two inner steps per uint32
inline constexpr Index kBf16KGrain = 2;   // bf16 blocks are whole pairs of inner steps

// Below this many multiply-adds (m * n * k) nn::gemm uses Eigen's product instead: packing
// does not pay for itself, and Eigen never threads such a small product (its threshold is far
// above this), so the result does not depend on the thread count either.
inline constexpr double kOwnGemmMinMacs = 32768.0;

}  // namespace posemend::nn::detail
