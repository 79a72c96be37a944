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
  // Four rows at a time, two accumulators each (eight independent vpdpbusd chains: one per row
  // left the unit waiting on its latency; the AVX-VNNI kernel, with two per row at half the width,
  // measured faster than one per row here), and a prefetch of the next four rows, as the int8
  // kernel (nn/half_gemv_avx512.cpp). stride is a multiple of 64: pairs of 64-byte steps, then
  // at most one more.
  const Index blocks = rows / 4;
  const Index pairs_end = stride / 128 * 128;
  for (Index bi = 0; bi < blocks; ++bi) {
    const Index r = 4 * (reverse ? blocks - 1 - bi : bi);
    const std::int8_t* row[4] = {w + r * stride, w + (r + 1) * stride, w + (r + 2) * stride, w + (r + 3) * stride};
    const bool prefetch = bi + 1 < blocks;
    const std::int8_t* next = reverse ? row[0] - 4 * stride : row[0] + 4 * stride;
    __m512i acc[4][2];
    for (auto& a : acc) a[0] = a[1] = _mm512_setzero_si512();
    for (Index k = 0; k < pairs_end; k += 128) {
      if (prefetch) {
        for (int q = 0; q < 4; ++q) {
          _mm_prefetch(reinterpret_cast<const char*>(next + q * stride + k), _MM_HINT_T0);
          _mm_prefetch(reinterpret_cast<const char*>(next + q * stride + k + 64), _MM_HINT_T0);
        }
      }
      const __m512i u0 = _mm512_load_si512(x + k), u1 = _mm512_load_si512(x + k + 64);
      for (int q = 0; q < 4; ++q) {
        acc[q][0] = _mm512_dpbusd_epi32(acc[q][0], u0, _mm512_load_si512(row[q] + k));
        acc[q][1] = _mm512_dpbusd_epi32(acc[q][1], u1, _mm512_load_si512(row[q] + k + 64));
      }
    }
    if (pairs_end < stride) {
      if (prefetch) {
        for (int q = 0; q < 4; ++q) _mm_prefetch(reinterpret_cast<const char*>(next + q * stride + pairs_end), _MM_HINT_T0);
      }
      const __m512i u = _mm512_load_si512(x + pairs_end);
      for (int q = 0; q < 4; ++q) acc[q][0] = _mm512_dpbusd_epi32(acc[q][0], u, _mm512_load_si512(row[q] + pairs_end));
    }
    for (int q = 0; q < 4; ++q) {
      y[r + q] = static_cast<float>(_mm512_reduce_add_epi32(_mm512_add_epi32(acc[q][0], acc[q][1])) - 128 * row_sum[r + q]) * sx;
    }
  }
  for (Index r = 4 * blocks; r < rows; ++r) {
    const std::int8_t* w0 = w + r * stride;
    __m512i a0 = _mm512_setzero_si512();
    for (Index k = 0; k < stride; k += 64) a0 = _mm512_dpbusd_epi32(a0, _mm512_load_si512(x + k), _mm512_load_si512(w0 + k));
    y[r] = static_cast<float>(_mm512_reduce_add_epi32(a0) - 128 * row_sum[r]) * sx;
  }
}

}  // namespace posemend::nn::detail
