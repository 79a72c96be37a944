// The AVX-512 reduced-precision weight products of nn/kernels.h (half_gemv: fp16/bf16;
// int8_gemv: int8, the row scale applied by the caller), for infer/half_model.cpp: compiled with
// AVX-512 flags (nn/CMakeLists.txt), reached only through kernels_avx512(). The fp16/bf16
// arithmetic is the one moved here from infer/half_model.cpp; int8 shares the loop with another
// widening (vpmovsxbd + vcvtdq2ps, exact).
#include <immintrin.h>

#include "nn/kernels.h"

namespace posemend::nn::detail {

namespace {

// 16 weights at p (32-byte aligned) widened to fp32.
struct WidenFp16 {
  static __m512 load(const std::uint16_t* p) {
    return _mm512_cvtph_ps(_mm256_load_si256(reinterpret_cast<const __m256i*>(p)));
  }
};
struct WidenBf16 {
  static __m512 load(const std::uint16_t* p) {
    const __m512i w = _mm512_cvtepu16_epi32(_mm256_load_si256(reinterpret_cast<const __m256i*>(p)));
    return _mm512_castsi512_ps(_mm512_slli_epi32(w, 16));
  }
};
// 16 int8 weights at p (16-byte aligned), sign-extended and converted exactly.
struct WidenInt8 {
  static __m512 load(const std::int8_t* p) {
    return _mm512_cvtepi32_ps(_mm512_cvtepi8_epi32(_mm_load_si128(reinterpret_cast<const __m128i*>(p))));
  }
};

// Four rows at a time, two accumulators per row: eight independent FMA chains hide the FMA
// latency; the loads stream through the buffer in order.
template <class Widen, class T>
void gemv(const T* w, Index rows, Index stride, bool reverse, const float* x, float* y) {
  const Index blocks = rows / 4;
  for (Index bi = 0; bi < blocks; ++bi) {
    const Index r = 4 * (reverse ? blocks - 1 - bi : bi);
    const T* w0 = w + r * stride;
    const T* w1 = w0 + stride;
    const T* w2 = w1 + stride;
    const T* w3 = w2 + stride;
    // Software prefetch (T0) of the next block of four rows, one line per row per step, on top
    // of the hardware prefetcher. Measured on the paper's network (Sapphire Rapids, 2.5 MB of
    // weights, more than L2): 75 -> 56 us p50; prefetching 8 or 16 rows ahead, into L2 only
    // (T1) or non-temporally (NTA: 150+ us) was slower.
    const bool prefetch = bi + 1 < blocks;
    const T* next = reverse ? w0 - 4 * stride : w0 + 4 * stride;
    __m512 a0 = _mm512_setzero_ps(), a1 = _mm512_setzero_ps(), a2 = _mm512_setzero_ps(), a3 = _mm512_setzero_ps();
    __m512 b0 = _mm512_setzero_ps(), b1 = _mm512_setzero_ps(), b2 = _mm512_setzero_ps(), b3 = _mm512_setzero_ps();
    for (Index k = 0; k < stride; k += 32) {
      const __m512 x0 = _mm512_load_ps(x + k);
      const __m512 x1 = _mm512_load_ps(x + k + 16);
      if (prefetch && k * sizeof(T) % 64 == 0) {  // one prefetch per line (int8: every other step)
        _mm_prefetch(reinterpret_cast<const char*>(next + k), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(next + stride + k), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(next + 2 * stride + k), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(next + 3 * stride + k), _MM_HINT_T0);
      }
      a0 = _mm512_fmadd_ps(Widen::load(w0 + k), x0, a0);
      a1 = _mm512_fmadd_ps(Widen::load(w1 + k), x0, a1);
      a2 = _mm512_fmadd_ps(Widen::load(w2 + k), x0, a2);
      a3 = _mm512_fmadd_ps(Widen::load(w3 + k), x0, a3);
      b0 = _mm512_fmadd_ps(Widen::load(w0 + k + 16), x1, b0);
      b1 = _mm512_fmadd_ps(Widen::load(w1 + k + 16), x1, b1);
      b2 = _mm512_fmadd_ps(Widen::load(w2 + k + 16), x1, b2);
      b3 = _mm512_fmadd_ps(Widen::load(w3 + k + 16), x1, b3);
    }
    y[r] = _mm512_reduce_add_ps(_mm512_add_ps(a0, b0));
    y[r + 1] = _mm512_reduce_add_ps(_mm512_add_ps(a1, b1));
    y[r + 2] = _mm512_reduce_add_ps(_mm512_add_ps(a2, b2));
    y[r + 3] = _mm512_reduce_add_ps(_mm512_add_ps(a3, b3));
  }
  for (Index r = 4 * blocks; r < rows; ++r) {
    const T* w0 = w + r * stride;
    __m512 a0 = _mm512_setzero_ps(), b0 = _mm512_setzero_ps();
    for (Index k = 0; k < stride; k += 32) {
      a0 = _mm512_fmadd_ps(Widen::load(w0 + k), _mm512_load_ps(x + k), a0);
      b0 = _mm512_fmadd_ps(Widen::load(w0 + k + 16), _mm512_load_ps(x + k + 16), b0);
    }
    y[r] = _mm512_reduce_add_ps(_mm512_add_ps(a0, b0));
  }
}

}  // namespace

void half_gemv_avx512(bool fp16, const std::uint16_t* w, Index rows, Index stride, bool reverse, const float* x,
                      float* y) {
  if (fp16) {
    gemv<WidenFp16>(w, rows, stride, reverse, x, y);
  } else {
    gemv<WidenBf16>(w, rows, stride, reverse, x, y);
  }
}

void int8_gemv_avx512(const std::int8_t* w, Index rows, Index stride, bool reverse, const float* x, float* y) {
  gemv<WidenInt8>(w, rows, stride, reverse, x, y);
}

}  // namespace posemend::nn::detail
