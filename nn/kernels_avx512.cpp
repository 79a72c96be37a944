// The AVX-512 path (nn/kernels.h), compiled with -mavx512f -mavx512bw -mavx512vl -mavx512dq -mfma
// -mf16c (nn/CMakeLists.txt), reached only through kernels_avx512(). Large products go to the own
// kernel (nn/gemm_avx512.cpp), the rest to a private AVX-512 Eigen (nn/eigen_product.inc). The
// bf16 product (nn/gemm_avx512bf16.cpp, its own flags) is in the table only on a CPU with
// AVX512-BF16; the w8a8 product is nn/gemv_avx512vnni.cpp's on one with AVX512-VNNI, else that of
// the AVX2 table (nn/kernels.h w8a8_kernel: AVX-VNNI's or vpmaddwd's; every AVX-512 CPU has AVX2).
#include "nn/kernels.h"

#define Eigen posemend_eigen_avx512
#include <Eigen/Core>

#include <cmath>

#include "nn/gemm_avx512.h"

namespace posemend::nn::detail {

void half_gemv_avx512(bool fp16, const std::uint16_t* w, Index rows, Index stride, bool reverse, const float* x,
                      float* y);
void int8_gemv_avx512(const std::int8_t* w, Index rows, Index stride, bool reverse, const float* x, float* y);

namespace avx512 {
#include "nn/eigen_product.inc"
#include "nn/elementwise.inc"
}  // namespace avx512

const Kernels& kernels_avx512() {
  static const Kernels k{Isa::avx512,
                         &avx512::gemm_eigen,
                         &gemm_own,
                         cpu_features().avx512_bf16 ? &gemm_own_bf16 : nullptr,
                         &avx512::adam,
                         &avx512::bias_act,
                         &avx512::act_grad,
                         &half_gemv_avx512,
                         &int8_gemv_avx512,
                         cpu_features().avx512_vnni ? &w8a8_gemv_avx512vnni
                         : cpu_features().avx_vnni  ? &w8a8_gemv_avxvnni
                                                    : &w8a8_gemv_avx2};
  return k;
}

}  // namespace posemend::nn::detail
