// Basic types of the nn library: float32 matrices with the batch as columns, views into them and
// the one GEMM entry point. API misuse (wrong shapes, bad specs, calls out of order) is checked
// with the project's one always-on check, POSEMEND_CHECK (core/error.h: throws CheckError).
//
// Layout. Every activation matrix is column-major `features x batch`: one column is one sample,
// so a sample-contiguous array of N poses (N x 112 floats, row-major, as datasets store them)
// is already a 112 x N matrix and can be viewed without a copy. Weights are column-major
// `out x in`, so a dense forward is the plain product W * X (no transpose) and the gradient
// products are dW = dY * X^T and dX = W^T * dY.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <type_traits>

#include "core/error.h"
#include "nn/index.h"

namespace posemend::nn {

static_assert(std::is_same_v<Index, Eigen::Index>, "nn/index.h: Index must be Eigen's index type");
using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
using Vector = Eigen::Matrix<float, Eigen::Dynamic, 1>;
// Views. Ref accepts matrices, maps and column blocks without copying (any outer stride).
using MatRef = Eigen::Ref<Matrix>;
using ConstMatRef = Eigen::Ref<const Matrix>;
using MatMap = Eigen::Map<Matrix>;
using ConstMatMap = Eigen::Map<const Matrix>;
using VecMap = Eigen::Map<Vector>;
using ConstVecMap = Eigen::Map<const Vector>;

// "R x C" for messages.
std::string shape_str(Index rows, Index cols);
template <class M>
std::string shape_of(const M& m) {
  return shape_str(m.rows(), m.cols());
}

// C = alpha * op(A) * op(B) + beta * C, op(X) = X or X^T. The ONE matrix-product entry point of
// the library: every layer goes through it so that the backend can be swapped. beta == 0 means
// C is overwritten (its previous content, even NaN, is ignored). Requires conforming shapes
// (checked) and C not aliasing A or B.
void gemm(bool transpose_a, bool transpose_b, float alpha, const ConstMatRef& a, const ConstMatRef& b,
          float beta, MatRef c);

}  // namespace posemend::nn
