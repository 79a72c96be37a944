// The w8a8 product of nn/kernels.h (int8 weights times int8 activations, infer/half_model.h),
// compiled with AVX-512 and AVX512-VNNI flags (nn/CMakeLists.txt), in the AVX-512 table only on a
// CPU with AVX512-VNNI. vpdpbusd multiplies 64 unsigned activation bytes (u = q + 128) by 64
// signed weight bytes and adds each group of four products into a 32-bit lane, exactly (255 x
// 127 x 4 fits; no saturation in this form). The sums are integers, so the result is the
// portable loop's to the bit.
#include <immintrin.h>

#include <cstdint>

#include "nn/kernels.h"

namespace posemend::nn::detail {

namespace {

#include "nn/w8a8_rows.inc"

struct DotAvx512Vnni {
  using Acc = __m512i;
  static constexpr Index kBytes = 64;
  static Acc zero() { return _mm512_setzero_si512(); }
  static Acc dot(Acc acc, const std::uint8_t* x, const std::int8_t* w) {
    return _mm512_dpbusd_epi32(acc, _mm512_load_si512(x), _mm512_load_si512(w));
  }
  static std::int32_t sum(Acc a, Acc b) { return _mm512_reduce_add_epi32(_mm512_add_epi32(a, b)); }
};

}  // namespace

void w8a8_gemv_avx512vnni(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                          const std::uint8_t* x, float sx, float* y) {
  w8a8_rows<DotAvx512Vnni>(w, row_sum, rows, stride, reverse, x, sx, y);
}

}  // namespace posemend::nn::detail
