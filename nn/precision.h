// The precision of nn::gemm's products (nn/tensor.h) on the calling thread.
//
//   fp32  the default: products in fp32 (the kernels of nn/kernels.h's path).
//   bf16  mixed precision: both operands rounded to bf16 (nearest, ties to even) and the
//         products accumulated in fp32, by vdpbf16ps (nn/gemm_avx512bf16.cpp); AVX512-BF16
//         CPUs only, on the AVX-512 path.
//
// Only the products change: what the caller keeps (weights, gradients, optimiser state) and every
// elementwise pass, loss and optimiser step stay fp32. bf16 mixed-precision training sets it
// around its training steps (train/trainer.h: "precision"). The bf16 product has the same
// determinism as the fp32 kernel (bit-identical for any thread count) but other bits than fp32.
// No loss scaling: bf16 keeps fp32's 8-bit exponent, so small gradients do not underflow as they
// would in fp16; only the significand is shortened (to 8 bits).
#pragma once

#include <string>

#include "nn/cpu_features.h"

namespace posemend::nn {

enum class Precision { fp32 = 0, bf16 = 1 };

// "" when products in `precision` can run on a CPU with `features` on path `isa`, else why not,
// for an error message ("bf16 products need AVX512-BF16 (vdpbf16ps), which this CPU (NAME)
// lacks"). The check behind ScopedPrecision, testable with any feature set.
std::string precision_unavailable(Precision precision, const CpuFeatures& features, Isa isa);

// The precision of nn::gemm on this thread: fp32 unless a ScopedPrecision is alive on it.
Precision product_precision();

// Sets the calling thread's product precision for the scope (then restores the previous one).
// Throws std::invalid_argument with precision_unavailable's reason when the path in use cannot
// run it, so a bf16 request never silently runs in fp32.
class ScopedPrecision {
 public:
  explicit ScopedPrecision(Precision precision);
  ~ScopedPrecision();
  ScopedPrecision(const ScopedPrecision&) = delete;
  ScopedPrecision& operator=(const ScopedPrecision&) = delete;

 private:
  Precision previous_;
};

}  // namespace posemend::nn
