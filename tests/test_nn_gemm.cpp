// nn::gemm (on the path in use) and the own AVX-512 kernel behind it (nn/gemm_avx512.h, where the CPU has it) against a double-precision
// reference: all four transpose combinations, ragged edges around the 32 x 14 register tile and
// the inner-dimension blocks, degenerate shapes, the network's shapes, alpha/beta (beta = 0 must
// not read C: it is prefilled with NaN), sub-matrix views with leading dimensions larger than the
// rows, and bit-identical results for 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "nn/gemm_avx512.h"
#include "nn/kernels.h"
#include "nn/model.h"
#include "nn/tensor.h"
#include "nn/train_step.h"
#include "support/nn_test_support.h"

namespace test_nn_gemm {

using namespace posemend::nn;

namespace {

Matrix random_matrix(Index rows, Index cols, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  return posemend::test::random_matrix(rows, cols, rng);
}

using posemend::test::with_threads;

// The own AVX-512 kernel if this CPU has it (nn/kernels.h), else nullptr.
detail::ThreadedGemmFn own_kernel() {
  const detail::Kernels* k = detail::kernels_for(Isa::avx512);
  return k != nullptr ? k->gemm_large : nullptr;
}

struct Case {
  bool ta, tb;
  Index m, n, k;
  float alpha, beta;
};

std::string name(const Case& c) {
  return std::string(c.ta ? "T" : "N") + (c.tb ? "T" : "N") + " m=" + std::to_string(c.m) +
         " n=" + std::to_string(c.n) + " k=" + std::to_string(c.k) + " alpha=" + std::to_string(c.alpha) +
         " beta=" + std::to_string(c.beta);
}

// Operands of a case, stored so that op(A) is m x k and op(B) is k x n, plus the initial C.
struct Operands {
  Matrix a, b, c0;
};

Operands operands(const Case& c, std::uint64_t seed) {
  return {c.ta ? random_matrix(c.k, c.m, seed) : random_matrix(c.m, c.k, seed),
          c.tb ? random_matrix(c.n, c.k, seed + 1) : random_matrix(c.k, c.n, seed + 1),
          random_matrix(c.m, c.n, seed + 2)};
}

// alpha * op(A) op(B) + beta * C0 in double, and the bound |alpha| |op(A)| |op(B)| + |beta C0|
// that scales the rounding error of each entry.
void reference(const Case& c, const Operands& o, Eigen::MatrixXd& value, Eigen::MatrixXd& scale) {
  const Eigen::MatrixXd a = c.ta ? Eigen::MatrixXd(o.a.cast<double>().transpose()) : Eigen::MatrixXd(o.a.cast<double>());
  const Eigen::MatrixXd b = c.tb ? Eigen::MatrixXd(o.b.cast<double>().transpose()) : Eigen::MatrixXd(o.b.cast<double>());
  value = static_cast<double>(c.alpha) * (a * b);
  scale = std::abs(static_cast<double>(c.alpha)) * (a.cwiseAbs() * b.cwiseAbs());
  if (c.beta != 0.0f) {
    value += static_cast<double>(c.beta) * o.c0.cast<double>();
    scale += (static_cast<double>(c.beta) * o.c0.cast<double>()).cwiseAbs();
  }
}

// Worst-case rounding bound (Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed.,
// section 3.1 and eq. 3.5): each term of alpha * sum_p a_ip b_pj + beta * c_ij goes through at most
// k + 2 roundings in fp32 (k - 1 additions and one product, or one FMA per term, then alpha, beta
// and the last addition), whatever the summation order, blocking or FMA use. So every computed
// entry lies within gamma_{k+2} * scale of the exact value, gamma_n = n u / (1 - n u) with
// u = 2^-24 the unit roundoff, scale = |alpha| |op(A)| |op(B)| + |beta C0| (reference()). The
// double reference's own error (relative 2^-53 k) is far below it.
double gamma_fp32(Index n) {
  const double u = std::ldexp(1.0, -24);
  return static_cast<double>(n) * u / (1.0 - static_cast<double>(n) * u);
}

void expect_close(const Case& c, const Matrix& got, const Eigen::MatrixXd& value, const Eigen::MatrixXd& scale) {
  const double tol = gamma_fp32(c.k + 2);
  Index bad = 0;
  double worst = 0.0;
  for (Index j = 0; j < c.n; ++j) {
    for (Index i = 0; i < c.m; ++i) {
      const double err = std::abs(static_cast<double>(got(i, j)) - value(i, j));
      const double rel = err / (scale(i, j) + 1e-30);
      if (!(err <= tol * scale(i, j) + 1e-30)) ++bad;  // also catches NaN
      if (!(rel <= worst)) worst = rel;
    }
  }
  EXPECT_EQ(bad, 0) << name(c) << ": worst relative error " << worst << " (tolerance " << tol << ")";
}

Matrix prefilled_c(const Case& c, const Operands& o) {
  if (c.beta != 0.0f) return o.c0;
  return Matrix::Constant(c.m, c.n, std::numeric_limits<float>::quiet_NaN());
}

// Runs the case through nn::gemm (which may pick Eigen for small shapes) on every path this CPU
// has (nn/kernels.h) and, where the CPU has it, through the own kernel directly, and checks each
// against the reference.
void check_case(const Case& c, std::uint64_t seed) {
  const Operands o = operands(c, seed);
  Eigen::MatrixXd value, scale;
  reference(c, o, value, scale);
  for (const Isa isa : {Isa::portable, Isa::avx2, Isa::avx512}) {
    if (detail::kernels_for(isa) == nullptr) continue;
    const detail::ScopedIsa path(isa);
    SCOPED_TRACE(to_string(isa));
    Matrix got = prefilled_c(c, o);
    gemm(c.ta, c.tb, c.alpha, o.a, o.b, c.beta, got);
    expect_close(c, got, value, scale);
  }
  if (own_kernel() != nullptr) {
    Matrix own = prefilled_c(c, o);
    own_kernel()(c.ta, c.tb, c.m, c.n, c.k, c.alpha, o.a.data(), o.a.rows(), o.b.data(), o.b.rows(), c.beta,
                 own.data(), own.rows(), 1);
    expect_close(c, own, value, scale);
  }
}

}  // namespace

TEST(NnGemm, ManyShapesAllTransposesMatchADoubleReference) {
  // Edges of the 32-row tile (and its 16-row half), the 14-column tile, and the 384-deep
  // inner-dimension block.
  const Index ms[] = {1, 7, 16, 17, 31, 32, 33, 48, 63, 100};
  const Index ns[] = {1, 5, 13, 14, 15, 28, 29, 45};
  const Index ks[] = {1, 3, 16, 17, 100, 385};
  std::uint64_t seed = 1;
  for (const bool ta : {false, true}) {
    for (const bool tb : {false, true}) {
      for (const Index m : ms) {
        for (const Index n : ns) {
          for (const Index k : ks) check_case({ta, tb, m, n, k, 1.0f, 0.0f}, seed++);
        }
      }
    }
  }
}

TEST(NnGemm, AlphaAndBeta) {
  std::uint64_t seed = 100;
  for (const bool ta : {false, true}) {
    for (const bool tb : {false, true}) {
      for (const float alpha : {1.0f, -0.5f, 2.0f}) {
        for (const float beta : {0.0f, 1.0f, 0.25f, -1.0f}) {
          check_case({ta, tb, 70, 33, 400, alpha, beta}, seed++);  // two inner blocks: beta applied once
          check_case({ta, tb, 5, 3, 7, alpha, beta}, seed++);      // small: Eigen through nn::gemm
        }
      }
    }
  }
}

TEST(NnGemm, DegenerateShapes) {
  std::uint64_t seed = 200;
  for (const bool ta : {false, true}) {
    for (const bool tb : {false, true}) {
      check_case({ta, tb, 1, 1000, 300, 1.0f, 0.0f}, seed++);  // 1 x N
      check_case({ta, tb, 1000, 1, 300, 1.0f, 1.0f}, seed++);  // N x 1
      check_case({ta, tb, 1, 1, 2000, 1.0f, 0.0f}, seed++);
      check_case({ta, tb, 300, 200, 1, 1.0f, 0.0f}, seed++);   // outer product
    }
  }
  // k == 0: C = beta * C (zeros for beta == 0, even over NaN).
  Matrix a(4, 0), b(0, 3);
  Matrix c = Matrix::Constant(4, 3, std::numeric_limits<float>::quiet_NaN());
  gemm(false, false, 1.0f, a, b, 0.0f, c);
  EXPECT_TRUE((c.array() == 0.0f).all());
  if (own_kernel() != nullptr) {
    Matrix d = Matrix::Constant(4, 3, 2.0f);
    own_kernel()(false, false, 4, 3, 0, 1.0f, nullptr, 4, nullptr, 1, 0.5f, d.data(), 4, 2);
    EXPECT_TRUE((d.array() == 1.0f).all());
  }
}

// The shapes and transposes the paper's network uses (nn/layers.cpp): forward W * X, dW = dY X^T,
// dX = W^T dY (beta 1 in the residual block).
TEST(NnGemm, NetworkShapes) {
  std::uint64_t seed = 300;
  for (const Index batch : {Index{256}, Index{77}}) {
    check_case({false, false, 1000, batch, 1000, 1.0f, 0.0f}, seed++);
    check_case({false, false, 1000, batch, 112, 1.0f, 0.0f}, seed++);
    check_case({false, false, 112, batch, 1000, 1.0f, 0.0f}, seed++);
    check_case({false, true, 1000, 1000, batch, 1.0f, 0.0f}, seed++);
    check_case({false, true, 112, 1000, batch, 1.0f, 0.0f}, seed++);
    check_case({false, true, 1000, 112, batch, 1.0f, 0.0f}, seed++);
    check_case({true, false, 1000, batch, 1000, 1.0f, 1.0f}, seed++);
    check_case({true, false, 1000, batch, 112, 1.0f, 0.0f}, seed++);
  }
}

// Views into larger matrices: leading dimensions larger than the rows, unaligned starts.
TEST(NnGemm, SubMatrixViews) {
  const Matrix big_a = random_matrix(301, 260, 400);
  const Matrix big_b = random_matrix(290, 203, 401);
  Matrix big_c = random_matrix(250, 210, 402);
  const Index m = 97, n = 61, k = 150;
  for (const bool ta : {false, true}) {
    for (const bool tb : {false, true}) {
      const auto a = ta ? big_a.block(3, 5, k, m) : big_a.block(3, 5, m, k);
      const auto b = tb ? big_b.block(1, 2, n, k) : big_b.block(1, 2, k, n);
      Matrix c0 = big_c.block(7, 9, m, n);
      Eigen::MatrixXd expected = 0.5 * c0.cast<double>();
      const Eigen::MatrixXd ad = a.cast<double>(), bd = b.cast<double>();
      expected += -1.5 * (ta ? Eigen::MatrixXd(ad.transpose()) : ad) * (tb ? Eigen::MatrixXd(bd.transpose()) : bd);
      Matrix outside = big_c;
      auto cview = big_c.block(7, 9, m, n);
      gemm(ta, tb, -1.5f, a, b, 0.5f, cview);
      EXPECT_LT((big_c.block(7, 9, m, n).cast<double>() - expected).cwiseAbs().maxCoeff(), 1e-4);
      // Nothing outside the view is touched.
      outside.block(7, 9, m, n) = big_c.block(7, 9, m, n);
      EXPECT_TRUE(outside == big_c);
      big_c.block(7, 9, m, n) = c0;
    }
  }
}

// The paths this CPU has (nn/kernels.h).
std::vector<Isa> available_paths() {
  std::vector<Isa> paths;
  for (const Isa isa : {Isa::portable, Isa::avx2, Isa::avx512})
    if (detail::kernels_for(isa) != nullptr) paths.push_back(isa);
  return paths;
}

// Bit-identical by construction on every path (nn/gemm.cpp): the own kernel splits the output
// between threads and sums every element in one fixed order; Eigen's products are split by nn into
// column panels at multiples of 4, which single-threaded Eigen sums exactly as the whole product.
// The shapes reach both: large ones (the own kernel on the AVX-512 path, Eigen's panels on the
// others), inner dimensions past Eigen's cache blocking (k = 1000, 900), ragged rows and columns,
// transposes, alpha and beta; 3 threads split the columns at other places than 2.
TEST(NnGemm, OneTwoAndThreeThreadsGiveBitIdenticalResultsOnEveryPath) {
  const Case cases[] = {
      {false, false, 1000, 256, 1000, 1.0f, 0.0f}, {false, true, 1000, 1000, 256, 1.0f, 0.0f},
      {true, false, 1000, 256, 1000, 1.0f, 1.0f},  {false, false, 112, 256, 1000, 1.0f, 0.0f},
      {false, true, 112, 1000, 100, 1.0f, 0.0f},   {true, true, 333, 77, 900, -2.0f, 0.5f},
      {false, false, 37, 523, 700, 1.0f, 0.0f},    {true, false, 2, 1001, 300, 1.0f, 1.0f},
  };
  for (const Isa isa : available_paths()) {
    const detail::ScopedIsa path(isa);
    std::uint64_t seed = 500;
    for (const Case& c : cases) {
      const Operands o = operands(c, seed++);
      Matrix c1 = o.c0, c2 = o.c0, c3 = o.c0;
      with_threads(1, [&] { gemm(c.ta, c.tb, c.alpha, o.a, o.b, c.beta, c1); });
      with_threads(2, [&] { gemm(c.ta, c.tb, c.alpha, o.a, o.b, c.beta, c2); });
      with_threads(3, [&] { gemm(c.ta, c.tb, c.alpha, o.a, o.b, c.beta, c3); });
      EXPECT_TRUE(c1 == c2) << to_string(isa) << " " << name(c) << ": max difference " << (c1 - c2).cwiseAbs().maxCoeff();
      EXPECT_TRUE(c1 == c3) << to_string(isa) << " " << name(c) << " (3 threads): max difference "
                            << (c1 - c3).cwiseAbs().maxCoeff();
      if (isa == Isa::avx512) continue;
      // The panels are Eigen's whole product: the path's Eigen called once gives the same bits.
      Matrix whole = o.c0;
      detail::kernels().gemm_eigen(c.ta, c.tb, c.m, c.n, c.k, c.alpha, o.a.data(), o.a.rows(), o.b.data(), o.b.rows(),
                                   c.beta, whole.data(), whole.rows());
      EXPECT_TRUE(c2 == whole) << to_string(isa) << " " << name(c) << ": max difference from one Eigen call "
                               << (c2 - whole).cwiseAbs().maxCoeff();
    }
  }
  if (const detail::ThreadedGemmFn own = own_kernel(); own != nullptr) {
    const Case c = cases[5];
    const Operands o = operands(c, 505);
    Matrix c1 = o.c0, c3 = o.c0;
    own(c.ta, c.tb, c.m, c.n, c.k, c.alpha, o.a.data(), o.a.rows(), o.b.data(), o.b.rows(), c.beta, c1.data(), c1.rows(), 1);
    own(c.ta, c.tb, c.m, c.n, c.k, c.alpha, o.a.data(), o.a.rows(), o.b.data(), o.b.rows(), c.beta, c3.data(), c3.rows(), 3);
    EXPECT_TRUE(c1 == c3) << name(c) << " (the own kernel, 3 threads)";
  }
}

// Every product, and so the whole training step, is independent of the thread count on every
// path: three Adam steps of the paper's network (width 1000, batch 256, where every product is
// large enough to be threaded) give bit-identical weights with 1 and 2 threads.
TEST(NnGemm, PaperNetworkTrainsBitIdenticallyWithOneAndTwoThreadsOnEveryPath) {
  const Matrix x = random_matrix(112, 256, 600);
  const Matrix y = random_matrix(112, 256, 601);
  auto train = [&] {
    Model model = build_model(ModelSpec{});
    fit_zscore(model, x, y);
    Workspace ws;
    Optimizer opt = Adam(model.parameter_count());
    for (int s = 0; s < 3; ++s) train_step(model, ws, opt, LossSpec{}, x, y, 1e-3f);
    return model.params;
  };
  for (const Isa isa : available_paths()) {
    const detail::ScopedIsa path(isa);
    Vector one, two;
    with_threads(1, [&] { one = train(); });
    with_threads(2, [&] { two = train(); });
    EXPECT_TRUE(one == two) << to_string(isa) << ": max weight difference " << (one - two).cwiseAbs().maxCoeff();
  }
}

TEST(NnGemm, RejectsNonConformingShapes) {
  Matrix a(3, 4), b(5, 2), c(3, 2);
  EXPECT_THROW(gemm(false, false, 1.0f, a, b, 0.0f, c), std::invalid_argument);
  Matrix b2(4, 2), c2(2, 2);
  EXPECT_THROW(gemm(false, false, 1.0f, a, b2, 0.0f, c2), std::invalid_argument);
}

}  // namespace test_nn_gemm
