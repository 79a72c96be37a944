// nn::batch_gradient over a batch in column slices (nn/train_step.h): the parameter gradients
// added slice after slice (nn/layers.h ParamGrad), the loss continued (nn/loss.h loss_slice).
// With bf16 products the slices batch_gradient chooses (gradient_chunk: one K block of the
// weight-gradient product) give the one-pass bits; any other slicing, and fp32, give the one-pass
// gradient up to the re-association of the sums over the batch. The bf16 tests skip with a
// message on a CPU or path without bf16 products.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "nn/cpu_features.h"
#include "nn/gemm_avx512.h"
#include "nn/kernels.h"
#include "nn/model.h"
#include "nn/parallel.h"
#include "nn/precision.h"
#include "nn/residual_head.h"
#include "nn/train_step.h"
#include "support/nn_test_support.h"

namespace test_batch_slices {

namespace {

using posemend::nn::Index;
using posemend::nn::Matrix;
using posemend::nn::Model;
using posemend::nn::ModelKind;
using posemend::nn::ModelSpec;
using posemend::nn::Precision;
using posemend::nn::ScopedPrecision;
using posemend::nn::Vector;
using posemend::nn::Workspace;
using posemend::test::random_matrix;
using posemend::test::with_threads;

std::string bf16_unavailable() {
  return posemend::nn::precision_unavailable(Precision::bf16, posemend::nn::cpu_features(), posemend::nn::active_isa());
}

#define TEST_BATCH_SLICES_REQUIRE_BF16()                        \
  if (const std::string why = bf16_unavailable(); !why.empty()) \
  GTEST_SKIP() << "no bf16 products here: " << why

// A small residual network: z-score in and out (fitted), 2 dense layers inside its block, so the
// chain has every kind of layer whose weight gradient sums over the batch columns.
Model resnet(Index features, Index outputs, const Matrix& in, const Matrix& target) {
  ModelSpec spec;
  spec.inputs = features;
  spec.outputs = outputs;
  spec.width = 48;
  spec.layers_per_block = 2;
  spec.seed = 5;
  Model m = posemend::nn::build_model(spec);
  if (outputs == target.rows()) {
    posemend::nn::fit_zscore(m, in, target);
  } else {  // the residual head's 2F raw outputs: fitted on the targets twice
    Matrix raw(outputs, target.cols());
    raw << target, target;
    posemend::nn::fit_zscore(m, in, raw);
  }
  return m;
}

// A small temporal network (nn/layers.h temporal layers): 6 channels over 4 steps.
Model small_tcn() {
  ModelSpec tcn;
  tcn.kind = ModelKind::tcn;
  tcn.inputs = 24;
  tcn.outputs = 6;
  tcn.steps = 4;
  tcn.width = 8;
  tcn.seed = 2;
  return posemend::nn::build_model(tcn);
}

struct Result {
  Vector grads;
  double loss = 0.0;
};

// The gradient of the batch in slices of `chunk` columns, grads prefilled with NaN (so an entry
// the first slice did not assign shows).
Result sliced(Model& m, const Matrix& in, const Matrix& target, Index chunk) {
  Workspace ws;
  m.grads.setConstant(std::numeric_limits<float>::quiet_NaN());
  const posemend::nn::LossSpec mae;
  Result r;
  r.loss = posemend::nn::batch_gradient(m, ws, mae, in, target, chunk);
  r.grads = m.grads;
  return r;
}

bool same_bits(const Vector& a, const Vector& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())) == 0;
}

// max |a - b| / max |b|.
double relative_difference(const Vector& a, const Vector& b) {
  return static_cast<double>((a - b).cwiseAbs().maxCoeff()) / static_cast<double>(b.cwiseAbs().maxCoeff());
}

}  // namespace

TEST(BatchSlices, TheRuleSlicesOnlyABf16BatchOfColumnSumsWithAKBlockOfAtLeast512ColumnsPerThread) {
  std::mt19937_64 rng(1);
  const Matrix in = random_matrix(12, 64, rng), target = random_matrix(12, 64, rng);
  const Model m = resnet(12, 12, in, target);
  const Model temporal = small_tcn();
  EXPECT_EQ(posemend::nn::gradient_chunk(m, 1024), 1024) << "fp32 products: one pass";
  if (const std::string why = bf16_unavailable(); !why.empty()) GTEST_SKIP() << "no bf16 products here: " << why;
  const ScopedPrecision bf16(Precision::bf16);
  with_threads(1, [&] {
    EXPECT_EQ(posemend::nn::gradient_chunk(m, 1024), 512);
    EXPECT_EQ(posemend::nn::gradient_chunk(m, 1100), 550);  // two K blocks of 550
    EXPECT_EQ(posemend::nn::gradient_chunk(m, 2048), 684);  // three of 684 (the last 680)
    EXPECT_EQ(posemend::nn::gradient_chunk(m, 768), 768) << "one K block: one pass";
    EXPECT_EQ(posemend::nn::gradient_chunk(m, 256), 256);
    EXPECT_EQ(posemend::nn::gradient_chunk(temporal, 2048), 2048) << "temporal layers sum over steps x batch";
  });
  with_threads(2, [&] {
    if (posemend::nn::detail::available_threads() < 2) return;  // one CPU: two threads are not available
    EXPECT_EQ(posemend::nn::gradient_chunk(m, 1024), 1024) << "a K block of 512 is 256 columns per thread";
  });
}

TEST(BatchSlices, Bf16SlicesOfOneKBlockGiveTheOnePassBits) {
  TEST_BATCH_SLICES_REQUIRE_BF16();
  const ScopedPrecision bf16(Precision::bf16);
  for (const Index batch : {Index{1024}, Index{1100}, Index{2048}}) {
    std::mt19937_64 rng(static_cast<std::uint64_t>(batch));
    const Matrix in = random_matrix(12, batch, rng), target = random_matrix(12, batch, rng);
    Model m = resnet(12, 12, in, target);
    const Index block = posemend::nn::detail::gemm_k_block(batch, posemend::nn::detail::kBf16MaxKc, posemend::nn::detail::kBf16KGrain);
    ASSERT_LT(block, batch);
    const Result whole = sliced(m, in, target, batch);
    ASSERT_TRUE(whole.grads.allFinite());
    for (const int threads : {1, 2}) {
      with_threads(threads, [&] {
        const Result parts = sliced(m, in, target, block);
        EXPECT_TRUE(same_bits(parts.grads, whole.grads))
            << "batch " << batch << " in slices of " << block << ", " << threads
            << " thread(s): max relative difference " << relative_difference(parts.grads, whole.grads);
        EXPECT_EQ(parts.loss, whole.loss) << "batch " << batch;
      });
    }
    // What batch_gradient without a width does is one of the two, and the same bits.
    Workspace ws;
    const posemend::nn::LossSpec mae;
    with_threads(1, [&] { EXPECT_EQ(posemend::nn::batch_gradient(m, ws, mae, in, target), whole.loss); });
    EXPECT_TRUE(same_bits(m.grads, whole.grads)) << "batch " << batch;
  }
}

TEST(BatchSlices, Bf16SlicesThroughTheResidualHeadGiveTheOnePassBits) {
  TEST_BATCH_SLICES_REQUIRE_BF16();
  const ScopedPrecision bf16(Precision::bf16);
  const Index f = 12, batch = 1024;
  std::mt19937_64 rng(3);
  const Matrix in = random_matrix(f, batch, rng), x = random_matrix(f, batch, rng), target = random_matrix(f, batch, rng);
  Matrix observed = Matrix::Ones(f, batch);
  for (Index j = 0; j < batch; j += 7) observed(j % f, j) = 0.0f;
  Model m = resnet(f, 2 * f, in, target);
  const posemend::nn::ResidualHead head{f, 0.2f, 0.5f, {}};
  const posemend::nn::LossSpec mae;
  auto run = [&](Index chunk) {
    Workspace ws;
    posemend::nn::HeadScratch scratch;
    m.grads.setConstant(std::numeric_limits<float>::quiet_NaN());
    Result r;
    r.loss = posemend::nn::batch_gradient(m, ws, mae, head, scratch, in, x, observed, target, chunk);
    r.grads = m.grads;
    return r;
  };
  const Result whole = run(batch), parts = run(512);
  ASSERT_TRUE(whole.grads.allFinite());
  EXPECT_TRUE(same_bits(parts.grads, whole.grads)) << "max relative difference " << relative_difference(parts.grads, whole.grads);
  EXPECT_EQ(parts.loss, whole.loss);
}

// Any slicing, either precision path: the same gradient but for the order of the sums over the
// batch. A float sum of n terms re-associated moves by at most ~2 n u (u = 2^-24) of the sum of
// the terms' magnitudes; with n <= 700 that is ~8e-5 of it, and these sums of magnitudes stay
// within a small factor of the largest gradient entry, so 1e-4 of max |g| holds with room, while
// a slice that assigned instead of adding (or skipped a slice) moves entries by O(|g|).
TEST(BatchSlices, AnySlicingAddsUpToTheOnePassGradientForEveryLayerKind) {
  const Index batch = 700;
  std::mt19937_64 rng(11);
  for (const bool temporal : {false, true}) {
    const Index inputs = temporal ? 24 : 12, outputs = temporal ? 6 : 12;
    const Matrix in = random_matrix(inputs, batch, rng), target = random_matrix(outputs, batch, rng);
    Model m = temporal ? small_tcn() : resnet(inputs, outputs, in, target);
    const Result whole = sliced(m, in, target, batch);
    ASSERT_TRUE(whole.grads.allFinite());
    for (const Index chunk : {Index{1}, Index{300}, Index{699}}) {
      const Result parts = sliced(m, in, target, chunk);
      ASSERT_TRUE(parts.grads.allFinite()) << (temporal ? "tcn" : "resnet") << ", slices of " << chunk;
      EXPECT_LT(relative_difference(parts.grads, whole.grads), 1e-4) << (temporal ? "tcn" : "resnet") << ", slices of " << chunk;
      EXPECT_NEAR(parts.loss, whole.loss, 1e-6 * whole.loss) << (temporal ? "tcn" : "resnet") << ", slices of " << chunk;
    }
  }
}

TEST(BatchSlices, ASliceWidthBelowOneOrAnEmptyBatchIsRefused) {
  std::mt19937_64 rng(4);
  const Matrix in = random_matrix(12, 8, rng), target = random_matrix(12, 8, rng);
  Model m = resnet(12, 12, in, target);
  Workspace ws;
  const posemend::nn::LossSpec mae;
  EXPECT_THROW(posemend::nn::batch_gradient(m, ws, mae, in, target, 0), std::invalid_argument);
  // No slice to run is no gradient, not a NaN loss over the previous gradient.
  const Matrix none(12, 0);
  EXPECT_THROW(posemend::nn::batch_gradient(m, ws, mae, none, none, 512), std::invalid_argument);
  const posemend::nn::ResidualHead head{12, 0.2f, 0.5f, {}};
  posemend::nn::HeadScratch scratch;
  Model wide = resnet(12, 24, in, target);
  EXPECT_THROW(posemend::nn::batch_gradient(wide, ws, mae, head, scratch, none, none, none, none, 512), std::invalid_argument);
}

}  // namespace test_batch_slices
