// Model-level invariants: a known linear map is recovered, the same seed with one thread gives
// bit-identical weights, the z-score floor on a constant feature, wrong shapes are rejected.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "nn/model.h"
#include "nn/train_step.h"
#include "support/nn_test_support.h"

namespace test_nn_model {

using namespace posemend::nn;

namespace {

using posemend::test::random_matrix;

using posemend::test::with_threads;

ModelSpec small_resnet() {
  ModelSpec spec;
  spec.inputs = 12;
  spec.outputs = 12;
  spec.width = 48;
  spec.blocks = 2;
  spec.layers_per_block = 2;
  spec.seed = 5;
  return spec;
}

// N training steps of a fixed problem; returns the final parameters.
Vector train_steps(const ModelSpec& spec, int steps) {
  std::mt19937_64 rng(77);
  const Matrix x = random_matrix(spec.inputs, 64, rng);
  const Matrix y = random_matrix(spec.outputs, 64, rng);
  Model model = build_model(spec);
  fit_zscore(model, x, y);
  Workspace ws;
  Optimizer opt = Adam(model.parameter_count());
  for (int s = 0; s < steps; ++s) train_step(model, ws, opt, LossSpec{}, x.middleCols(s % 2 * 32, 32), y.middleCols(s % 2 * 32, 32), 1e-3f);
  return model.params;
}

template <class F>
std::string thrown_message(const F& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(nothing thrown)";
}

}  // namespace

TEST(NnModel, PaperNetworkHasTheExpectedParameterCount) {
  const Model model = build_model(ModelSpec{});
  EXPECT_EQ(model.parameter_count(), 112 * 1000 + 1000 + 1000 * 1000 + 1000 + 1000 * 112 + 112);
  EXPECT_EQ(weight_count(model), 112 * 1000 + 1000 * 1000 + 1000 * 112);
  EXPECT_EQ(model.inputs(), 112);
  EXPECT_EQ(model.outputs(), 112);
  EXPECT_EQ(model.layers.size(), 5u);  // zscore, dense+relu, residual block, dense, de-zscore
}

TEST(NnModel, RecoversAKnownLinearMap) {
  std::mt19937_64 rng(3);
  const Matrix a = random_matrix(3, 5, rng);
  const Vector c = random_matrix(3, 1, rng);
  const Matrix x = (random_matrix(5, 2048, rng, 2.0f).array() + 1.0f).matrix();  // not centred: z-score matters
  const Matrix y = ((a * x).colwise() + c).eval();
  for (ModelKind kind : {ModelKind::simple, ModelKind::resnet}) {
    SCOPED_TRACE(kind == ModelKind::simple ? "simple, identity" : "resnet, relu");
    ModelSpec spec;
    spec.kind = kind;
    spec.inputs = 5;
    spec.outputs = 3;
    spec.width = 16;
    spec.blocks = 1;
    spec.activation = kind == ModelKind::simple ? ActivationSpec{ActivationKind::identity, 0.0f} : ActivationSpec{};
    spec.seed = 9;
    Model model = build_model(spec);
    fit_zscore(model, x, y);
    Workspace ws;
    Optimizer opt = Adam(model.parameter_count());
    LossSpec mse;
    mse.kind = LossKind::mse;
    const double before = evaluate(model, ws, mse, x, y);
    for (int epoch = 0; epoch < 60; ++epoch) {
      for (Index start = 0; start < x.cols(); start += 64) {
        train_step(model, ws, opt, mse, x.middleCols(start, 64), y.middleCols(start, 64), 3e-3f);
      }
    }
    const Matrix x_test = (random_matrix(5, 256, rng, 2.0f).array() + 1.0f).matrix();
    const Matrix y_test = ((a * x_test).colwise() + c).eval();
    const double after = evaluate(model, ws, mse, x_test, y_test);
    EXPECT_LT(after, 1e-3 * before) << "before " << before << " after " << after;
    EXPECT_LT(after, kind == ModelKind::simple ? 1e-5 : 1e-2);
  }
}

TEST(NnModel, SameSeedOneThreadGivesBitIdenticalWeights) {
  Vector a, b, c;
  with_threads(1, [&] {
    a = train_steps(small_resnet(), 20);
    b = train_steps(small_resnet(), 20);
  });
  EXPECT_TRUE(a == b);  // the same code on the same data, one thread: the same bits
  ModelSpec other = small_resnet();
  other.seed = 6;
  with_threads(1, [&] { c = train_steps(other, 20); });
  EXPECT_FALSE(a == c);
}

TEST(NnModel, SameThreadCountIsReproducibleAcrossRuns) {
  Vector a, b;
  with_threads(2, [&] {
    a = train_steps(small_resnet(), 10);
    b = train_steps(small_resnet(), 10);
  });
  EXPECT_TRUE(a == b);
}

TEST(NnModel, OneModelServesManyWorkspaces) {
  std::mt19937_64 rng(4);
  const Model model = build_model(small_resnet());
  const Matrix x = random_matrix(12, 40, rng);
  Workspace serial;
  const Matrix expected = forward(model, x, serial);
  Matrix got[4];
#ifdef _OPENMP
#pragma omp parallel for num_threads(2)
#endif
  for (int t = 0; t < 4; ++t) {
    Workspace ws;
    got[t] = forward(model, x, ws);
  }
  for (const Matrix& g : got) EXPECT_TRUE(g == expected);
  // The column-major layout: one sample is one column, so a batch's column is the model of that sample alone.
  Workspace single;
  const Matrix one = forward(model, x.col(7), single);
  EXPECT_TRUE(one.isApprox(expected.col(7), 1e-5f));
}

TEST(NnZScore, FloorOnAConstantFeature) {
  std::mt19937_64 rng(8);
  Matrix x = random_matrix(4, 100, rng);
  x.row(2).setConstant(5.0f);
  Matrix y = random_matrix(4, 100, rng);
  y.row(1).setConstant(-3.0f);
  ModelSpec spec;
  spec.inputs = 4;
  spec.outputs = 4;
  spec.width = 8;
  Model model = build_model(spec);
  fit_zscore(model, x, y, ZScoreOptions{1e-4f});
  const auto& in = std::get<ZScore>(model.layers.front());
  const auto& out = std::get<ZScore>(model.layers.back());
  EXPECT_FLOAT_EQ(in.mean[2], 5.0f);
  EXPECT_FLOAT_EQ(in.std[2], 1e-4f);
  EXPECT_GT(in.std[0], 0.3f);  // U(-1, 1): std ~ 0.577
  EXPECT_FLOAT_EQ(out.std[1], 1e-4f);
  Workspace ws;
  const Matrix pred = forward(model, x, ws);
  EXPECT_TRUE(pred.allFinite());
  // The normalised constant feature is exactly 0, and the constant target is reproduced to within
  // floor * |network output|.
  EXPECT_TRUE((ws.layer_output(model, 0).row(2).array() == 0.0f).all());
  EXPECT_LT((pred.row(1).array() + 3.0f).abs().maxCoeff(), 1e-2f);
}

TEST(NnShapes, WrongShapesAreRejectedWithTheShapesInTheMessage) {
  const Model model = build_model(ModelSpec{});
  Workspace ws;
  const Matrix bad(100, 4);
  const std::string m = thrown_message([&] { forward(model, bad, ws); });
  EXPECT_NE(m.find("100 x 4"), std::string::npos) << m;
  EXPECT_NE(m.find("112 x batch"), std::string::npos) << m;
  EXPECT_NE(m.find("model.cpp:"), std::string::npos) << m;

  const Matrix x = Matrix::Zero(112, 4);
  forward(model, x, ws);
  Vector grads(model.parameter_count());
  const Matrix dout_bad = Matrix::Zero(112, 5);
  const std::string mb = thrown_message([&] { backward(model, x, dout_bad, ws, grads); });
  EXPECT_NE(mb.find("112 x 5"), std::string::npos) << mb;
  Vector short_grads(10);
  EXPECT_THROW(backward(model, x, Matrix::Zero(112, 4), ws, short_grads), std::invalid_argument);
  const Model other = build_model(ModelSpec{});
  EXPECT_THROW(backward(other, x, Matrix::Zero(112, 4), ws, grads), std::invalid_argument);

  Matrix g(3, 3);
  const std::string ml = thrown_message([&] { loss(LossSpec{}, Matrix::Zero(3, 3), Matrix::Zero(3, 2), g); });
  EXPECT_NE(ml.find("3 x 3"), std::string::npos) << ml;
  EXPECT_NE(ml.find("3 x 2"), std::string::npos) << ml;

  ModelSpec spec;
  spec.width = -3;
  const std::string ms = thrown_message([&] { build_model(spec); });
  EXPECT_NE(ms.find("ModelSpec.width"), std::string::npos) << ms;
  EXPECT_NE(ms.find("-3"), std::string::npos) << ms;

  Dense a;
  a.inputs = 3;
  a.outputs = 4;
  Dense b;
  b.inputs = 5;
  b.outputs = 2;
  EXPECT_THROW(assemble({a, b}, Init::he, 0), std::invalid_argument);
  EXPECT_THROW(validate(ActivationSpec{ActivationKind::leaky_relu, -0.5f}), std::invalid_argument);
}

}  // namespace test_nn_model
