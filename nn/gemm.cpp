// The single GEMM entry point. The path is chosen at run time (nn/kernels.h, nn/cpu_features.h):
// on an AVX-512 CPU products of at least kOwnGemmMinMacs multiply-adds go to the library's own
// kernel (nn/gemm_avx512.cpp); everything else, matrix-vector products (one column: batch-1
// inference) included, goes to Eigen's product compiled for the path (AVX-512, AVX2 + FMA, or the
// build's baseline). Different paths round differently (nn/kernels.h says which results change).
//
// Threads (nn/parallel.h: nn's count, nn's own pool). The own kernel splits C into disjoint
// ranges claimed by nn's threads, and every element is summed in the same order whatever the
// split. Eigen's product is never threaded by Eigen (the project builds Eigen with
// EIGEN_DONT_PARALLELIZE, cmake/Dependencies.cmake: its threads would be OpenMP's); the shapes
// Eigen 3.4 would have threaded are split here instead, into column panels that nn's threads
// claim (gemm_eigen_panels). Single-threaded Eigen chooses its inner-dimension blocking from the
// inner dimension and the cache sizes alone and groups C's columns by 4 from the first, so a panel
// that starts at a multiple of 4 sums each of its elements exactly as the whole product does: on
// every path the results are bit-identical for any thread count (tests/test_nn_gemm.cpp), and equal
// to the one-thread product. (With OpenMP, Eigen's threaded product chose its blocking from the
// thread count, so 1 and 2 threads rounded differently on the AVX2 and portable paths.) On the
// AVX-512 path Eigen never gets such a shape: its products are one column or under 32,768
// multiply-adds, below Eigen's threshold.
//
// Precision (nn/precision.h). Under a bf16 ScopedPrecision every product, of any shape, goes to
// the bf16 kernel (kernels().gemm_bf16), which has the own kernel's threading and determinism.
#include "nn/tensor.h"

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>

#include "nn/gemm_avx512.h"
#include "nn/kernels.h"
#include "nn/parallel.h"
#include "nn/precision.h"


namespace posemend::nn {

std::string shape_str(Index rows, Index cols) { return std::to_string(rows) + " x " + std::to_string(cols); }

bool detail::own_gemm_available() { return detail::kernels().gemm_large != nullptr; }

Index detail::gemm_k_block(Index k, Index max_kc, Index grain) {
  if (k <= 0) return 0;
  const Index blocks = (k + max_kc - 1) / max_kc;
  const Index size = (k + blocks - 1) / blocks;
  return (size + grain - 1) / grain * grain;
}

namespace {
thread_local Precision tl_precision = Precision::fp32;

// Eigen 3.4's rule for threading a product (Eigen/src/Core/products/Parallelizer.h,
// parallelize_gemm): at most one thread per 4 columns of C (its register block along n, nr, for
// float) and per 50,000 multiply-adds; 1: run it whole. A product with one row or one column is a
// matrix-vector product to Eigen, which it never threads.
Index eigen_threads(Index m, Index n, double macs) {
  constexpr Index kEigenNr = 4;
  if (m <= 1 || n <= 1) return 1;
  const Index by_work = static_cast<Index>(macs / 50000.0);
  return std::min<Index>(detail::available_threads(), std::max<Index>(1, std::min(n / kEigenNr, by_work)));
}

// Eigen's product of op(A) (m x k) and op(B) (k x n) as `panels` column panels claimed by nn's
// threads, split as Eigen's own threaded product split them: each panel (n / panels) & ~3 columns
// wide, the last one taking the rest, so every panel but the last starts and ends at a multiple of
// 4 and is at least 4 columns wide (a matrix product, never Eigen's matrix-vector path).
void gemm_eigen_panels(detail::GemmFn eigen, Index panels, bool ta, bool tb, Index m, Index n, Index k, float alpha,
                       const float* a, Index lda, const float* b, Index ldb, float beta, float* c, Index ldc) {
  const Index width = (n / panels) & ~Index{3};
  std::atomic<Index> next{0};
  detail::run_team(static_cast<int>(panels), [&] {
    for (Index p = next.fetch_add(1, std::memory_order_relaxed); p < panels; p = next.fetch_add(1, std::memory_order_relaxed)) {
      const Index j0 = p * width, cols = p + 1 == panels ? n - j0 : width;
      // op(B)'s columns j0.. are B's columns, or its rows when B is stored transposed (n x k).
      const float* bp = tb ? b + j0 : b + j0 * ldb;
      eigen(ta, tb, m, cols, k, alpha, a, lda, bp, ldb, beta, c + j0 * ldc, ldc);
    }
  });
}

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
  const Index threads = eigen_threads(m, n, macs);
  if (threads > 1) {
    gemm_eigen_panels(k.gemm_eigen, threads, transpose_a, transpose_b, m, n, ka, alpha, a.data(), a.outerStride(), b.data(),
                      b.outerStride(), beta, c.data(), c.outerStride());
    return;
  }
  k.gemm_eigen(transpose_a, transpose_b, m, n, ka, alpha, a.data(), a.outerStride(), b.data(), b.outerStride(), beta,
               c.data(), c.outerStride());
}

}  // namespace posemend::nn
