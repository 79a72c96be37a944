// The single GEMM backend: Eigen's own blocked product. Eigen parallelises a large product
// with OpenMP over blocks of the result (never over the inner dimension), but it chooses its
// inner-dimension blocking from the thread count, so the same product can round differently
// with 1 and 2 threads. With a fixed thread count it is reproducible.
#include "nn/tensor.h"

#include <string>

namespace posemend::nn {

void nn_check_failed(const char* file, int line, const std::string& message) {
  throw ShapeError(std::string(file) + ":" + std::to_string(line) + ": " + message);
}

std::string shape_str(Index rows, Index cols) { return std::to_string(rows) + " x " + std::to_string(cols); }

namespace {

template <class A, class B>
void product_into(float alpha, const A& a, const B& b, float beta, MatRef& c) {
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

}  // namespace

void gemm(bool transpose_a, bool transpose_b, float alpha, const ConstMatRef& a, const ConstMatRef& b,
          float beta, MatRef c) {
  const Index m = transpose_a ? a.cols() : a.rows();
  const Index ka = transpose_a ? a.rows() : a.cols();
  const Index kb = transpose_b ? b.cols() : b.rows();
  const Index n = transpose_b ? b.rows() : b.cols();
  POSEMEND_NN_CHECK(ka == kb && c.rows() == m && c.cols() == n,
                    "gemm: op(A) is " + shape_str(m, ka) + ", op(B) is " + shape_str(kb, n) + ", C is " +
                        shape_of(c));
  if (transpose_a) {
    if (transpose_b) {
      product_into(alpha, a.transpose(), b.transpose(), beta, c);
    } else {
      product_into(alpha, a.transpose(), b, beta, c);
    }
  } else {
    if (transpose_b) {
      product_into(alpha, a, b.transpose(), beta, c);
    } else {
      product_into(alpha, a, b, beta, c);
    }
  }
}

}  // namespace posemend::nn
