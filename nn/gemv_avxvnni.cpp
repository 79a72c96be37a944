// The w8a8 product of nn/kernels.h on a CPU with AVX-VNNI but without AVX512-VNNI (Intel's client
// cores from Alder Lake on, which lack AVX-512): the VEX form of vpdpbusd on 256-bit vectors, as
// nn/gemv_avx512vnni.cpp at half the width. Exact integer sums (255 x 127 x 4 fits in a 32-bit
// lane; no saturation in this form), so the portable loop's bits. Compiled with the AVX2 flags and
// -mavxvnni (cmake/Options.cmake), in the AVX2 table only where cpuid reports AVX-VNNI.
#include <immintrin.h>

#include "nn/kernels.h"

namespace posemend::nn::detail {

namespace {

#include "nn/reduce_avx2.inc"

__m256i load(const void* p) { return _mm256_load_si256(static_cast<const __m256i*>(p)); }

}  // namespace

// Four rows at a time, two accumulators each (a step of 64 bytes is two vectors), and a prefetch of
// the next four rows, as the other w8a8 kernels.
void w8a8_gemv_avxvnni(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                       const std::uint8_t* x, float sx, float* y) {
  const Index blocks = rows / 4;
  for (Index bi = 0; bi < blocks; ++bi) {
    const Index r = 4 * (reverse ? blocks - 1 - bi : bi);
    const std::int8_t* row[4] = {w + r * stride, w + (r + 1) * stride, w + (r + 2) * stride, w + (r + 3) * stride};
    const bool prefetch = bi + 1 < blocks;
    const std::int8_t* next = reverse ? row[0] - 4 * stride : row[0] + 4 * stride;
    __m256i acc[4][2];
    for (auto& a : acc) a[0] = a[1] = _mm256_setzero_si256();
    for (Index k = 0; k < stride; k += 64) {
      if (prefetch) {
        for (int q = 0; q < 4; ++q) _mm_prefetch(reinterpret_cast<const char*>(next + q * stride + k), _MM_HINT_T0);
      }
      const __m256i u0 = load(x + k), u1 = load(x + k + 32);
      for (int q = 0; q < 4; ++q) {
        acc[q][0] = _mm256_dpbusd_avx_epi32(acc[q][0], u0, load(row[q] + k));
        acc[q][1] = _mm256_dpbusd_avx_epi32(acc[q][1], u1, load(row[q] + k + 32));
      }
    }
    for (int q = 0; q < 4; ++q) {
      y[r + q] = static_cast<float>(reduce_epi32(_mm256_add_epi32(acc[q][0], acc[q][1])) - 128 * row_sum[r + q]) * sx;
    }
  }
  for (Index r = 4 * blocks; r < rows; ++r) {
    const std::int8_t* w0 = w + r * stride;
    __m256i a = _mm256_setzero_si256();
    for (Index k = 0; k < stride; k += 32) a = _mm256_dpbusd_avx_epi32(a, load(x + k), load(w0 + k));
    y[r] = static_cast<float>(reduce_epi32(a) - 128 * row_sum[r]) * sx;
  }
}

}  // namespace posemend::nn::detail
