// The w8a8 product of nn/kernels.h on a CPU with AVX-VNNI but without AVX512-VNNI (Intel's client
// cores from Alder Lake on, which lack AVX-512): the VEX form of vpdpbusd on 256-bit vectors, as
// nn/gemv_avx512vnni.cpp at half the width. Exact integer sums (255 x 127 x 4 fits in a 32-bit
// lane; no saturation in this form), so the portable loop's bits. Compiled with the AVX2 flags and
// -mavxvnni (cmake/Options.cmake), in the tables only where cpuid reports AVX-VNNI.
#include <immintrin.h>

#include <cstdint>

#include "nn/kernels.h"

namespace posemend::nn::detail {

namespace {

#include "nn/w8a8_rows.inc"

struct DotAvxVnni {
  using Acc = __m256i;
  static constexpr Index kBytes = 32;
  static Acc zero() { return _mm256_setzero_si256(); }
  static Acc dot(Acc acc, const std::uint8_t* x, const std::int8_t* w) {
    return _mm256_dpbusd_avx_epi32(acc, _mm256_load_si256(reinterpret_cast<const __m256i*>(x)),
                                   _mm256_load_si256(reinterpret_cast<const __m256i*>(w)));
  }
  static std::int32_t sum(Acc a, Acc b) { return reduce_epi32(_mm256_add_epi32(a, b)); }
};

}  // namespace

void w8a8_gemv_avxvnni(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
                       const std::uint8_t* x, float sx, float* y) {
  w8a8_rows<DotAvxVnni>(w, row_sum, rows, stride, reverse, x, sx, y);
}

}  // namespace posemend::nn::detail
