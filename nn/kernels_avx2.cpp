// The AVX2 + FMA path (nn/kernels.h), compiled with -mavx2 -mfma -mf16c (nn/CMakeLists.txt) and
// reached only through kernels_avx2(), which nn/kernels.cpp hands out when cpuid and the OS say
// the CPU has them. Eigen here is a private copy in its own namespace (nn/eigen_product.inc).
#include "nn/kernels.h"

#define Eigen posemend_eigen_avx2
#include <Eigen/Core>

#include <cmath>

namespace posemend::nn::detail {

void half_gemv_avx2(bool fp16, const std::uint16_t* w, Index rows, Index stride, bool reverse, const float* x,
                    float* y);
void int8_gemv_avx2(const std::int8_t* w, Index rows, Index stride, bool reverse, const float* x, float* y);

namespace avx2 {
#include "nn/eigen_product.inc"
#include "nn/elementwise.inc"
}  // namespace avx2

const Kernels& kernels_avx2() {
  static const Kernels k{Isa::avx2,         &avx2::gemm_eigen, nullptr, nullptr, &avx2::adam, &avx2::bias_act,
                         &avx2::act_grad, &half_gemv_avx2, &int8_gemv_avx2,
                         cpu_features().avx_vnni ? &w8a8_gemv_avxvnni : &w8a8_gemv_avx2};
  return k;
}

}  // namespace posemend::nn::detail
