// Eigen's product on raw column-major arrays (nn/kernels.h GemmFn), compiled once per
// instruction set: nn/kernels.cpp includes it with the project's Eigen; nn/kernels_avx2.cpp and
// nn/kernels_avx512.cpp define the macro `Eigen` to a namespace of their own before including it,
// so their Eigen (vectorised with AVX2/FMA or AVX-512) shares no symbol with the portable one.

namespace eigen_product {

using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
using CMap = Eigen::Map<const Mat, 0, Eigen::OuterStride<>>;
using MMap = Eigen::Map<Mat, 0, Eigen::OuterStride<>>;

template <class A, class B>
void product_into(float alpha, const A& a, const B& b, float beta, MMap& c) {
  if (beta == 0.0f) {
    if (alpha == 1.0f) {
      c.noalias() = a * b;
    } else {
      c.noalias() = alpha * (a * b);
    }
    return;
  }
  if (beta != 1.0f) c *= beta;
  if (alpha == 1.0f) {
    c.noalias() += a * b;
  } else {
    c.noalias() += alpha * (a * b);
  }
}

}  // namespace eigen_product

void gemm_eigen(bool ta, bool tb, Index m, Index n, Index k, float alpha, const float* a, Index lda, const float* b,
                Index ldb, float beta, float* c, Index ldc) {
  using namespace eigen_product;
  // Stored shapes: A is m x k (k x m when transposed), B k x n (n x k).
  const CMap am(a, ta ? k : m, ta ? m : k, Eigen::OuterStride<>(lda));
  const CMap bm(b, tb ? n : k, tb ? k : n, Eigen::OuterStride<>(ldb));
  MMap cm(c, m, n, Eigen::OuterStride<>(ldc));
  if (ta) {
    if (tb) {
      product_into(alpha, am.transpose(), bm.transpose(), beta, cm);
    } else {
      product_into(alpha, am.transpose(), bm, beta, cm);
    }
  } else {
    if (tb) {
      product_into(alpha, am, bm.transpose(), beta, cm);
    } else {
      product_into(alpha, am, bm, beta, cm);
    }
  }
}
