// The own AVX-512 fp32 GEMM (see nn/gemm_avx512.h for the contract and the design summary).
//
// The blocking (kc x 14 B micro-panels, kMc x kc A blocks, 32 x 14 register tiles) and the
// threading are nn/gemm_driver.inc's, shared with the bf16 kernel; this file gives the fp32
// panels and the multiply-add of one step (struct Fp32).
// The tile's 28 accumulators live in zmm registers; per k it loads two A vectors, broadcasts
// 14 B values and issues 28 FMAs. Cache sizes here (Sapphire Rapids): 48 KiB L1d, 2 MiB L2 per
// core. kMaxKc = 384 puts one B micro-panel at <= 21 KiB (L1) and an A block of kMc x kc at
// <= 0.9 MiB (L2). (Measured on this machine: the 32 x 14 kernel alone runs at ~175 GFLOP/s
// against a ~207 GFLOP/s FMA peak; 48 x 8, 64 x 6, 32 x 12 tiles, a dup/pair-broadcast variant,
// embedded-broadcast FMAs, software prefetch, other kc/mc and reading op(A) = A in place without
// packing were all the same or slower.)
#include "nn/gemm_avx512.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <new>
#include <thread>
#include <utility>
#include <vector>

#include <immintrin.h>

#include "nn/parallel.h"

namespace posemend::nn::detail {

namespace {

#include "nn/gemm_driver.inc"

// The fp32 kernel of the driver: panels of floats, one per inner step.
struct Fp32 {
  using Elem = float;
  static constexpr Index kMaxKc = kFp32MaxKc;  // inner-dimension block
  static constexpr Index kKGrain = 1;
  static Index depth(Index kc) { return kc; }

  // One inner step: 16 floats of A, one B float broadcast, a fused multiply-add.
  using AVec = __m512;
  using BVec = __m512;
  static AVec load_a(const float* p) { return _mm512_load_ps(p); }
  static BVec broadcast_b(float e) { return _mm512_set1_ps(e); }
  static __m512 madd(__m512 acc, AVec a, BVec b) { return _mm512_fmadd_ps(a, b, acc); }

  // out[k * out_stride + c] = src[k + c * ld] for k < kc, c < cols (<= 16); lanes c >= cols are
  // written as zeros when store_mask covers them.
  static void pack_transposed(const float* src, Index ld, Index kc, Index cols, float* out, Index out_stride,
                              __mmask16 store_mask) {
    __m512 r[16];
    for (Index kb = 0; kb < kc; kb += 16) {
      const Index kn = std::min<Index>(16, kc - kb);
      const __mmask16 km = lanes(kn);
      for (Index c = 0; c < 16; ++c) {
        r[c] = c < cols ? _mm512_maskz_loadu_ps(km, src + c * ld + kb) : _mm512_setzero_ps();
      }
      transpose16(r);
      for (Index kk = 0; kk < kn; ++kk) _mm512_mask_storeu_ps(out + (kb + kk) * out_stride, store_mask, r[kk]);
    }
  }

  // One A micro-panel: rows [i0, i0 + rows) of op(A) (rows <= 32), k in [k0, k0 + kc). Layout:
  // kc steps of s floats, s = 32 if rows > 16 else 16, rows beyond `rows` zero.
  static void pack_a_panel(bool ta, const float* a, Index lda, Index i0, Index rows, Index k0, Index kc, float* out) {
    const Index s = rows > 16 ? 32 : 16;
    if (!ta) {  // op(A)(i, k) = a[i + k * lda]: 32 contiguous floats per k
      const float* src = a + i0 + k0 * lda;
      const __mmask16 m0 = lanes(rows);
      if (s == 32) {
        const __mmask16 m1 = lanes(rows - 16);
        for (Index k = 0; k < kc; ++k) {
          const float* col = src + k * lda;
          _mm512_store_ps(out + k * 32, _mm512_maskz_loadu_ps(m0, col));
          _mm512_store_ps(out + k * 32 + 16, _mm512_maskz_loadu_ps(m1, col + 16));
        }
      } else {
        for (Index k = 0; k < kc; ++k) _mm512_store_ps(out + k * 16, _mm512_maskz_loadu_ps(m0, src + k * lda));
      }
    } else {  // op(A)(i, k) = a[k + i * lda]: transpose 16 x 16 blocks
      const float* src = a + k0 + i0 * lda;
      for (Index ib = 0; ib < s; ib += 16) {
        pack_transposed(src + ib * lda, lda, kc, std::max<Index>(0, std::min<Index>(16, rows - ib)), out + ib, s,
                        static_cast<__mmask16>(0xFFFF));
      }
    }
  }

  // One B micro-panel: columns [j0, j0 + cols) of op(B) (cols <= 14), k in [k0, k0 + kc). Layout:
  // kc steps of kNr floats (entries beyond cols unspecified; the kernel for `cols` never reads them).
  static void pack_b_panel(bool tb, const float* b, Index ldb, Index j0, Index cols, Index k0, Index kc, float* out) {
    const __mmask16 m = lanes(cols);
    if (tb) {  // op(B)(k, j) = b[j + k * ldb]: cols contiguous floats per k
      const float* src = b + j0 + k0 * ldb;
      for (Index k = 0; k < kc; ++k) _mm512_mask_storeu_ps(out + k * kNr, m, _mm512_maskz_loadu_ps(m, src + k * ldb));
    } else {  // op(B)(k, j) = b[k + j * ldb]
      pack_transposed(b + k0 + j0 * ldb, ldb, kc, cols, out, kNr, m);
    }
  }
};

}  // namespace

void gemm_own(bool transpose_a, bool transpose_b, Index m, Index n, Index k, float alpha, const float* a, Index lda,
              const float* b, Index ldb, float beta, float* c, Index ldc, int threads) {
  gemm_run<Fp32>(Problem{transpose_a, transpose_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc}, threads);
}

}  // namespace posemend::nn::detail
