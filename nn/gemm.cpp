// The single GEMM entry point. The path is chosen at run time (nn/kernels.h, nn/cpu_features.h):
// on an AVX-512 CPU products of at least kOwnGemmMinMacs multiply-adds go to the library's own
// kernel (nn/gemm_avx512.cpp); everything else, matrix-vector products (one column: batch-1
// inference) included, goes to Eigen's product compiled for the path (AVX-512, AVX2 + FMA, or the
// build's baseline). Different paths round differently (nn/kernels.h says which results change).
//
// Threads. The own kernel splits C into disjoint ranges claimed by nn's threads (nn/parallel.h:
// OpenMP's thread count, nn's own pool), and every element is summed in the same order whatever the split, so its results are bit-identical for
// any thread count. Eigen only handles products too small for it to thread. (Eigen's own
// threaded GEMM, used by non-AVX-512 builds for large products, chooses its inner-dimension
// blocking from the thread count, so there the same product can round differently with 1 and 2
// threads; with a fixed thread count it is reproducible. That is the AVX2 and portable paths.)
//
// Precision (nn/precision.h). Under a bf16 ScopedPrecision every product, of any shape, goes to
// the bf16 kernel (kernels().gemm_bf16), which has the own kernel's threading and determinism.
#include "nn/tensor.h"

#include <stdexcept>
#include <string>

#include "nn/gemm_avx512.h"
#include "nn/kernels.h"
#include "nn/parallel.h"
#include "nn/precision.h"


namespace posemend::nn {

std::string shape_str(Index rows, Index cols) { return std::to_string(rows) + " x " + std::to_string(cols); }

bool detail::own_gemm_available() { return detail::kernels().gemm_large != nullptr; }

namespace {
thread_local Precision tl_precision = Precision::fp32;
}  // namespace

std::string precision_unavailable(Precision precision, const CpuFeatures& features, Isa isa) {
  if (precision == Precision::fp32) return "";
  const std::string cpu = features.model.empty() ? "this CPU" : "this CPU (" + features.model + ")";
  if (!features.avx512_bf16) return "bf16 products need AVX512-BF16 (vdpbf16ps), which " + cpu + " lacks";
  if (isa != Isa::avx512) {
    return std::string("bf16 products need the avx512 path; this process runs the ") + to_string(isa) +
           " path (is POSEMEND_ISA capping it?)";
  }
  return "";
}

Precision product_precision() { return tl_precision; }

ScopedPrecision::ScopedPrecision(Precision precision) : previous_(tl_precision) {
  const detail::Kernels& k = detail::kernels();
  if (precision == Precision::bf16 && k.gemm_bf16 == nullptr) {
    const std::string why = precision_unavailable(precision, cpu_features(), k.isa);
    throw std::invalid_argument(why.empty() ? "bf16 products are not available on this path" : why);
  }
  tl_precision = precision;
}

ScopedPrecision::~ScopedPrecision() { tl_precision = previous_; }

void gemm(bool transpose_a, bool transpose_b, float alpha, const ConstMatRef& a, const ConstMatRef& b,
          float beta, MatRef c) {
  const Index m = transpose_a ? a.cols() : a.rows();
  const Index ka = transpose_a ? a.rows() : a.cols();
  const Index kb = transpose_b ? b.cols() : b.rows();
  const Index n = transpose_b ? b.rows() : b.cols();
  POSEMEND_CHECK(ka == kb && c.rows() == m && c.cols() == n,
                 "gemm: op(A) is " + shape_str(m, ka) + ", op(B) is " + shape_str(kb, n) + ", C is " +
                        shape_of(c));
  const double macs = static_cast<double>(m) * static_cast<double>(n) * static_cast<double>(ka);
  // One column (batch 1, live inference): a matrix-vector product, bound by reading A once;
  // Eigen runs it as GEMV, unthreaded, in a fixed order.
  const detail::Kernels& k = detail::kernels();
  if (tl_precision == Precision::bf16) {
    POSEMEND_CHECK(k.gemm_bf16 != nullptr, "gemm: bf16 products requested on a path without them");
    k.gemm_bf16(transpose_a, transpose_b, m, n, ka, alpha, a.data(), a.outerStride(), b.data(), b.outerStride(), beta,
                c.data(), c.outerStride(), detail::available_threads());
    return;
  }
  if (n > 1 && k.gemm_large != nullptr && macs >= detail::kOwnGemmMinMacs) {
    k.gemm_large(transpose_a, transpose_b, m, n, ka, alpha, a.data(), a.outerStride(), b.data(), b.outerStride(), beta,
                 c.data(), c.outerStride(), detail::available_threads());
    return;
  }
  k.gemm_eigen(transpose_a, transpose_b, m, n, ka, alpha, a.data(), a.outerStride(), b.data(), b.outerStride(), beta,
               c.data(), c.outerStride());
}

}  // namespace posemend::nn
