// The AVX2 reduced-precision weight products of nn/kernels.h (half_gemv, int8_gemv, w8a8_gemv):
// the AVX-512 ones (nn/half_gemv_avx512.cpp) at half the width, F16C for fp16, vpmovsxbd for int8,
// and for w8a8 16-bit widening with vpmaddwd (exact integer sums, so the portable loop's bits).
// Compiled with -mavx2 -mfma -mf16c (nn/CMakeLists.txt), reached only through kernels_avx2() and
// the AVX-512 table of a CPU without AVX512-VNNI.
#include <immintrin.h>

#include <cstdint>

#include "nn/kernels.h"

namespace posemend::nn::detail {

namespace {

// 8 weights at p (16-byte aligned) widened to fp32.
struct WidenFp16 {
  static __m256 load(const std::uint16_t* p) {
    return _mm256_cvtph_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(p)));
  }
};
struct WidenBf16 {
  static __m256 load(const std::uint16_t* p) {
    const __m256i w = _mm256_cvtepu16_epi32(_mm_load_si128(reinterpret_cast<const __m128i*>(p)));
    return _mm256_castsi256_ps(_mm256_slli_epi32(w, 16));
  }
};
// 8 int8 weights at p (8-byte aligned), sign-extended and converted exactly.
struct WidenInt8 {
  static __m256 load(const std::int8_t* p) {
    return _mm256_cvtepi32_ps(_mm256_cvtepi8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
  }
};

float reduce(__m256 v) {
  const __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 h = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(h, _mm_shuffle_ps(h, h, 1)));
}

// Four rows at a time, four accumulators per row (one per 8 of the 32 halves of a step): 16
// independent FMA chains; prefetch of the next four rows as in the AVX-512 kernel.
template <class Widen, class T>
void gemv(const T* w, Index rows, Index stride, bool reverse, const float* x, float* y) {
  const Index blocks = rows / 4;
  for (Index bi = 0; bi < blocks; ++bi) {
    const Index r = 4 * (reverse ? blocks - 1 - bi : bi);
    const T* row[4] = {w + r * stride, w + (r + 1) * stride, w + (r + 2) * stride, w + (r + 3) * stride};
    const bool prefetch = bi + 1 < blocks;
    const T* next = reverse ? row[0] - 4 * stride : row[0] + 4 * stride;
    __m256 acc[4][4];
    for (auto& a : acc) {
      for (auto& v : a) v = _mm256_setzero_ps();
    }
    for (Index k = 0; k < stride; k += 32) {
      if (prefetch && k * sizeof(T) % 64 == 0) {  // one prefetch per line (int8: every other step)
        for (int q = 0; q < 4; ++q) _mm_prefetch(reinterpret_cast<const char*>(next + q * stride + k), _MM_HINT_T0);
      }
      for (int h = 0; h < 4; ++h) {
        const __m256 xv = _mm256_load_ps(x + k + 8 * h);
        for (int q = 0; q < 4; ++q) acc[q][h] = _mm256_fmadd_ps(Widen::load(row[q] + k + 8 * h), xv, acc[q][h]);
      }
    }
    for (int q = 0; q < 4; ++q) {
      y[r + q] = reduce(_mm256_add_ps(_mm256_add_ps(acc[q][0], acc[q][1]), _mm256_add_ps(acc[q][2], acc[q][3])));
    }
  }
  for (Index r = 4 * blocks; r < rows; ++r) {
    const T* w0 = w + r * stride;
    __m256 a[4] = {_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps()};
    for (Index k = 0; k < stride; k += 32) {
      for (int h = 0; h < 4; ++h) a[h] = _mm256_fmadd_ps(Widen::load(w0 + k + 8 * h), _mm256_load_ps(x + k + 8 * h), a[h]);
    }
    y[r] = reduce(_mm256_add_ps(_mm256_add_ps(a[0], a[1]), _mm256_add_ps(a[2], a[3])));
  }
}

}  // namespace

void half_gemv_avx2(bool fp16, const std::uint16_t* w, Index rows, Index stride, bool reverse, const float* x,
                    float* y) {
  if (fp16) {
    gemv<WidenFp16>(w, rows, stride, reverse, x, y);
  } else {
    gemv<WidenBf16>(w, rows, stride, reverse, x, y);
  }
}

void int8_gemv_avx2(const std::int8_t* w, Index rows, Index stride, bool reverse, const float* x, float* y) {
  gemv<WidenInt8>(w, rows, stride, reverse, x, y);
}

namespace {

#include "nn/w8a8_rows.inc"

// Without VNNI, vpmaddubsw's 16-bit pair sums would saturate (255 x 127 x 2 > 32767), so both
// operands are widened to 16 bits and vpmaddwd adds each pair of products into a 32-bit lane:
// exact (|u w| <= 255 x 127), the same integers as the portable loop and vpdpbusd.
struct DotAvx2 {
  using Acc = __m256i;
  static constexpr Index kBytes = 16;
  static Acc zero() { return _mm256_setzero_si256(); }
  static Acc dot(Acc acc, const std::uint8_t* x, const std::int8_t* w) {
    const __m256i u = _mm256_cvtepu8_epi16(_mm_load_si128(reinterpret_cast<const __m128i*>(x)));
    const __m256i v = _mm256_cvtepi8_epi16(_mm_load_si128(reinterpret_cast<const __m128i*>(w)));
    return _mm256_add_epi32(acc, _mm256_madd_epi16(u, v));
  }
  static std::int32_t sum(Acc a, Acc b) { return reduce_epi32(_mm256_add_epi32(a, b)); }
};

}  // namespace

void w8a8_gemv_avx2(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                    const std::uint8_t* x, float sx, float* y) {
  w8a8_rows<DotAvx2>(w, row_sum, rows, stride, reverse, x, sx, y);
}

}  // namespace posemend::nn::detail
