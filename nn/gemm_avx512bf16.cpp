// The own bf16 GEMM (nn/gemm_avx512.h: gemm_own_bf16): fp32 inputs rounded to bf16 as they are
// packed, products by vdpbf16ps (_mm512_dpbf16_ps), accumulation in fp32. Compiled with
// -mavx512bf16 and the AVX-512 set (nn/CMakeLists.txt), reached only through the AVX-512 table's
// gemm_bf16 (nn/kernels.h), which is set only when cpu_features() reports AVX512-BF16. No Eigen.
//
// The blocking and threading are nn/gemm_driver.inc's (the same as the fp32 kernel's, so the
// same determinism: bit-identical results for any thread count); this file gives the panels and
// the multiply-add of one step (struct Bf16Pairs).
//
// Packed layout. vdpbf16ps multiplies 32-bit lanes holding two bf16 each and adds both products
// to the fp32 lane: acc[i] += a.lo[i] * b.lo[i] + a.hi[i] * b.hi[i]. A panel step is therefore a
// pair of inner indices (k, k + 1): k in the low half, k + 1 in the high half, of one uint32 per
// row (A) or column (B). An odd inner block ends with a pair whose high half is zero. One step of
// an A panel is 32 rows' pairs (2 zmm), of a B panel kNr columns' pairs (each broadcast); the
// 32 x 14 tile thus does 2 inner steps per instruction, on half the bytes of the fp32 panels, so
// the K block is twice as deep (768) for the same L1/L2 footprint as the fp32 kernel's 384.
//
// Rounding. _mm512_cvtne2ps_pbh rounds each input to the nearest bf16, ties to even (relative
// error <= 2^-8; NaN stays NaN). vdpbf16ps forms the bf16 x bf16 products exactly (8 + 8
// significand bits fit fp32's 24) and adds in fp32; it treats denormal inputs as zero and flushes
// denormal results (whatever MXCSR says), which only matters below 2^-126.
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

// GCC 12's __m512bh and __m512i are both 64-byte integer vectors: a cast reinterprets the bits.
__m512bh as_bh(__m512i v) { return reinterpret_cast<__m512bh>(v); }  // NOLINT
__m512i as_words(__m512bh v) { return reinterpret_cast<__m512i>(v); }  // NOLINT

// Lane r of the result: (bf16(x0[r]) low, bf16(x1[r]) high), i.e. the pairs of two inner steps.
__m512i pair_lanes(__m512 x0, __m512 x1) {
  const __m512i lo_idx = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
  const __m512i hi_idx = _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
  const __m512 lo = _mm512_permutex2var_ps(x0, lo_idx, x1);  // x0[0], x1[0], ..., x0[7], x1[7]
  const __m512 hi = _mm512_permutex2var_ps(x0, hi_idx, x1);  // x0[8], x1[8], ..., x0[15], x1[15]
  return as_words(_mm512_cvtne2ps_pbh(hi, lo));              // bf16 0..15 from lo, 16..31 from hi
}

// Lane r: (bf16(src[2r]) low, bf16(src[2r + 1]) high) for the first n (<= 32) floats of src,
// zeros beyond them: the pairs of a contiguous run of inner indices.
__m512i contiguous_pairs(const float* src, Index n) {
  const __m512 v0 = _mm512_maskz_loadu_ps(lanes(n), src);
  const __m512 v1 = _mm512_maskz_loadu_ps(lanes(n - 16), src + 16);
  return as_words(_mm512_cvtne2ps_pbh(v1, v0));
}

// The inner-index pair (2p, 2p + 1) of a run of kc vectors of stride ld (the second is zero when
// 2p + 1 == kc), `m` lanes loaded from each.
__m512i strided_pair(const float* src, Index ld, Index p, Index kc, __mmask16 m) {
  const __m512 x0 = _mm512_maskz_loadu_ps(m, src + 2 * p * ld);
  const __m512 x1 = 2 * p + 1 < kc ? _mm512_maskz_loadu_ps(m, src + (2 * p + 1) * ld) : _mm512_setzero_ps();
  return pair_lanes(x0, x1);
}

struct Bf16Pairs {
  using Elem = std::uint32_t;
  static constexpr Index kMaxKc = kBf16MaxKc;
  static constexpr Index kKGrain = kBf16KGrain;  // blocks of whole pairs (but the last)
  static Index depth(Index kc) { return (kc + 1) / 2; }

  // One step, a pair of inner indices: 16 rows' pairs of A, one column's pair of B in every
  // lane, and vdpbf16ps adding both products to each fp32 lane.
  using AVec = __m512bh;
  using BVec = __m512bh;
  static AVec load_a(const Elem* p) { return as_bh(_mm512_load_si512(p)); }
  static BVec broadcast_b(Elem e) { return as_bh(_mm512_set1_epi32(static_cast<int>(e))); }
  static __m512 madd(__m512 acc, AVec a, BVec b) { return _mm512_dpbf16_ps(acc, a, b); }

  // out[p * out_stride + c] = the pair (2p, 2p + 1) of src[. + c * ld] for p < depth(kc), c < cols
  // (<= 16): runs of kc contiguous inner indices, 16 pairs of 16 runs transposed at a time; lanes
  // c >= cols are written as zeros when store_mask covers them.
  static void pack_pairs_transposed(const float* src, Index ld, Index kc, Index cols, Elem* out, Index out_stride,
                                    __mmask16 store_mask) {
    const Index pairs = depth(kc);
    __m512 r[16];
    for (Index pb = 0; pb < pairs; pb += 16) {
      const Index n = std::min<Index>(32, kc - 2 * pb);
      for (Index c = 0; c < 16; ++c) {
        r[c] = c < cols ? _mm512_castsi512_ps(contiguous_pairs(src + c * ld + 2 * pb, n)) : _mm512_setzero_ps();
      }
      transpose16(r);
      const Index pn = std::min<Index>(16, pairs - pb);
      for (Index pp = 0; pp < pn; ++pp) {
        _mm512_mask_storeu_epi32(out + (pb + pp) * out_stride, store_mask, _mm512_castps_si512(r[pp]));
      }
    }
  }

  // The driver's A panel (nn/gemm_driver.inc): depth(kc) steps of s pairs.
  static void pack_a_panel(bool ta, const float* a, Index lda, Index i0, Index rows, Index k0, Index kc, Elem* out) {
    const Index s = rows > 16 ? 32 : 16;
    if (!ta) {  // op(A)(i, k) = a[i + k * lda]: columns k and k + 1, interleaved
      const float* src = a + i0 + k0 * lda;
      for (Index p = 0; p < depth(kc); ++p) {
        for (Index h = 0; h < s; h += 16) {
          _mm512_store_si512(out + p * s + h, strided_pair(src + h, lda, p, kc, lanes(rows - h)));
        }
      }
    } else {  // op(A)(i, k) = a[k + i * lda]: each row's run of k, transposed
      const float* src = a + k0 + i0 * lda;
      for (Index h = 0; h < s; h += 16) {
        pack_pairs_transposed(src + h * lda, lda, kc, std::max<Index>(0, std::min<Index>(16, rows - h)), out + h, s,
                              static_cast<__mmask16>(0xFFFF));
      }
    }
  }

  // The driver's B panel: depth(kc) steps of kNr pairs.
  static void pack_b_panel(bool tb, const float* b, Index ldb, Index j0, Index cols, Index k0, Index kc, Elem* out) {
    const __mmask16 m = lanes(cols);
    if (tb) {  // op(B)(k, j) = b[j + k * ldb]: rows k and k + 1, interleaved
      const float* src = b + j0 + k0 * ldb;
      for (Index p = 0; p < depth(kc); ++p) _mm512_mask_storeu_epi32(out + p * kNr, m, strided_pair(src, ldb, p, kc, m));
    } else {  // op(B)(k, j) = b[k + j * ldb]: each column's run of k, transposed
      pack_pairs_transposed(b + k0 + j0 * ldb, ldb, kc, cols, out, kNr, m);
    }
  }
};

}  // namespace

void gemm_own_bf16(bool transpose_a, bool transpose_b, Index m, Index n, Index k, float alpha, const float* a,
                   Index lda, const float* b, Index ldb, float beta, float* c, Index ldc, int threads) {
  gemm_run<Bf16Pairs>(Problem{transpose_a, transpose_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc}, threads);
}

}  // namespace posemend::nn::detail
