// The w8a8 product of nn/kernels.h (int8 weights times int8 activations, infer/half_model.h),
// compiled with AVX-512 and AVX512-VNNI flags (nn/CMakeLists.txt), in the AVX-512 table only on a
// CPU with AVX512-VNNI. vpdpbusd multiplies 64 unsigned activation bytes (u = q + 128) by 64
// signed weight bytes and adds each group of four products into a 32-bit lane, exactly (255 x
// 127 x 4 fits; no saturation in this form). The sums are integers, so the result is the
// portable loop's to the bit.
#include <immintrin.h>

#include "nn/kernels.h"

namespace posemend::nn::detail {

void w8a8_gemv_avx512vnni(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                          const std::uint8_t* x, float sx, float* y) {
  // Four rows at a time, one accumulator each (vpdpbusd's 32-bit lanes), and a prefetch of the
  // next four rows, as the int8 kernel (nn/half_gemv_avx512.cpp).
  const Index blocks = rows / 4;
  for (Index bi = 0; bi < blocks; ++bi) {
    const Index r = 4 * (reverse ? blocks - 1 - bi : bi);
    const std::int8_t* w0 = w + r * stride;
    const std::int8_t* w1 = w0 + stride;
    const std::int8_t* w2 = w1 + stride;
    const std::int8_t* w3 = w2 + stride;
    const bool prefetch = bi + 1 < blocks;
    const std::int8_t* next = reverse ? w0 - 4 * stride : w0 + 4 * stride;
    __m512i a0 = _mm512_setzero_si512(), a1 = _mm512_setzero_si512(), a2 = _mm512_setzero_si512(), a3 = _mm512_setzero_si512();
    for (Index k = 0; k < stride; k += 64) {
      if (prefetch) {
        _mm_prefetch(reinterpret_cast<const char*>(next + k), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(next + stride + k), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(next + 2 * stride + k), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(next + 3 * stride + k), _MM_HINT_T0);
      }
      const __m512i u = _mm512_load_si512(x + k);
      a0 = _mm512_dpbusd_epi32(a0, u, _mm512_load_si512(w0 + k));
      a1 = _mm512_dpbusd_epi32(a1, u, _mm512_load_si512(w1 + k));
      a2 = _mm512_dpbusd_epi32(a2, u, _mm512_load_si512(w2 + k));
      a3 = _mm512_dpbusd_epi32(a3, u, _mm512_load_si512(w3 + k));
    }
    y[r] = static_cast<float>(_mm512_reduce_add_epi32(a0) - 128 * row_sum[r]) * sx;
    y[r + 1] = static_cast<float>(_mm512_reduce_add_epi32(a1) - 128 * row_sum[r + 1]) * sx;
    y[r + 2] = static_cast<float>(_mm512_reduce_add_epi32(a2) - 128 * row_sum[r + 2]) * sx;
    y[r + 3] = static_cast<float>(_mm512_reduce_add_epi32(a3) - 128 * row_sum[r + 3]) * sx;
  }
  for (Index r = 4 * blocks; r < rows; ++r) {
    const std::int8_t* w0 = w + r * stride;
    __m512i a0 = _mm512_setzero_si512();
    for (Index k = 0; k < stride; k += 64) a0 = _mm512_dpbusd_epi32(a0, _mm512_load_si512(x + k), _mm512_load_si512(w0 + k));
    y[r] = static_cast<float>(_mm512_reduce_add_epi32(a0) - 128 * row_sum[r]) * sx;
  }
}

}  // namespace posemend::nn::detail
