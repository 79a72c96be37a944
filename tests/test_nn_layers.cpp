// Gradient checks of every layer, every loss and whole models against central differences.
//
// Method (dlib impl_test_layer, ggml test-backend-ops): the model output is scalarised with a
// random projection P, L = sum(P .* model(x)), computed in double from the float outputs. The
// analytic gradient is backward(dL/dy = P) with the gradient buffer prefilled with NaN (an entry
// never written stays NaN and fails) and d_input prefilled with random values that are subtracted
// afterwards (checks that the input gradient is accumulated). Every parameter and every input is
// checked (a random sample above a cap) with the verdict |num - ana| <= max(atol, rtol * scale),
// plus a bound on the mean error. Points near a ReLU kink are detected from the one-sided
// differences (for a kink their gap is twice the central-difference error) and re-tried with a
// smaller step; the few still kinked are skipped, and their number is bounded.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "nn/layers.h"
#include "nn/loss.h"
#include "nn/model.h"
#include "nn/residual_head.h"
#include "support/nn_test_support.h"

namespace test_nn_layers {

using namespace posemend::nn;

namespace {

using posemend::test::random_matrix;

struct Tolerance {
  double atol = 2e-3;
  double rtol = 1e-2;
  double mean_atol = 5e-4;  // bound on the mean absolute error over all checked entries
  double h = 1e-2;          // central-difference step (float model: larger is less noisy)
  Index cap = 300;          // at most this many parameters and this many inputs
  double max_skipped = 0.05;
};

struct Verdict {
  Index checked = 0;
  Index skipped = 0;
  Index failed = 0;
  double sum_err = 0.0;
  std::string first_failure;
  double mean_err() const { return checked > 0 ? sum_err / static_cast<double>(checked) : 0.0; }
};

// Central difference of f at *coord, or nullopt if the point stays near a kink. A kink is seen
// either as a change of `pattern()` (the signs of every activation) between the perturbed points
// and the base point, or as a gap between the one-sided differences (twice the error a single
// kink causes in the central difference).
template <class F, class P>
std::optional<double> central_difference(float* coord, double l0, double analytic, const Tolerance& tol, const F& f,
                                         const P& pattern) {
  const float orig = *coord;
  const auto base = pattern();
  for (double h : {tol.h, tol.h / 4.0}) {
    *coord = static_cast<float>(static_cast<double>(orig) + h);
    const double dp = static_cast<double>(*coord) - static_cast<double>(orig);
    const double lp = f();
    const bool same_p = pattern() == base;
    *coord = static_cast<float>(static_cast<double>(orig) - h);
    const double dm = static_cast<double>(orig) - static_cast<double>(*coord);
    const double lm = f();
    const bool same_m = pattern() == base;
    *coord = orig;
    const double central = (lp - lm) / (dp + dm);
    const double gap = std::fabs((lp - l0) / dp - (l0 - lm) / dm);
    const double allowed = std::max(tol.atol, tol.rtol * std::max(std::fabs(central), std::fabs(analytic)));
    if (same_p && same_m && gap <= 2.0 * allowed) return central;
  }
  return std::nullopt;
}

// The signs of every ReLU / leaky-ReLU output (the only kinks) of the last forward in ws.
bool kinked(const ActivationSpec& a) {
  return a.kind == ActivationKind::relu || a.kind == ActivationKind::leaky_relu;
}

std::vector<bool> sign_pattern(const Model& model, const Workspace& ws) {
  std::vector<bool> signs;
  auto add = [&](const float* p, Index n) {
    for (Index k = 0; k < n; ++k) signs.push_back(p[k] > 0.0f);
  };
  for (std::size_t i = 0; i < model.layers.size(); ++i) {
    const Layer& layer = model.layers[i];
    const ConstMatMap out = ws.layer_output(model, i);
    if (const auto* d = std::get_if<Dense>(&layer); d && kinked(d->act)) add(out.data(), out.size());
    if (const auto* a = std::get_if<Activation>(&layer); a && kinked(a->act)) add(out.data(), out.size());
    if (const auto* r = std::get_if<ResidualBlock>(&layer); r && kinked(r->dense.front().act)) {
      const ConstVecMap inner = ws.layer_inner(model, i);
      add(inner.data(), inner.size());
    }
    if (const auto* c = std::get_if<TemporalConv>(&layer); c && kinked(c->dense.act)) add(out.data(), out.size());
    if (const auto* t = std::get_if<TemporalBlock>(&layer); t && kinked(t->conv.front().dense.act)) {
      const ConstVecMap inner = ws.layer_inner(model, i);  // each conv's output and im2col copies of them
      add(inner.data(), inner.size());
    }
  }
  return signs;
}

void record(Verdict& v, const std::string& what, double numeric, double analytic, const Tolerance& tol) {
  const double err = std::fabs(numeric - analytic);
  const double allowed = std::max(tol.atol, tol.rtol * std::max(std::fabs(numeric), std::fabs(analytic)));
  ++v.checked;
  v.sum_err += err;
  if (!(err <= allowed)) {
    if (v.failed == 0) {
      v.first_failure = what + ": numeric " + std::to_string(numeric) + " analytic " + std::to_string(analytic);
    }
    ++v.failed;
  }
}

std::vector<Index> sample(Index n, Index cap, std::mt19937_64& rng) {
  std::vector<Index> all(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
  if (n > cap) {
    std::shuffle(all.begin(), all.end(), rng);
    all.resize(static_cast<std::size_t>(cap));
  }
  return all;
}

// Checks every parameter and every input of `model` at x; returns a verdict (never prints).
// kinks_only is set when the only defect is too many points near kinks (then resample).
::testing::AssertionResult check_model_once(Model model, const Matrix& x, std::uint64_t seed, const Tolerance& tol,
                                            bool& kinks_only) {
  kinks_only = false;
  std::mt19937_64 rng(seed);
  // Freshly built models have zero biases: a sample whose units are all off then feeds the next
  // layer exactly zero, a kink at every point. Random offsets on every parameter avoid that.
  model.params += random_matrix(model.parameter_count(), 1, rng, 0.3f);
  Workspace ws;
  const Matrix projection = random_matrix(model.outputs(), x.cols(), rng);
  Matrix xs = x;
  auto objective = [&]() {
    const ConstMatMap y = forward(model, xs, ws);
    return (y.cast<double>().array() * projection.cast<double>().array()).sum();
  };
  const double l0 = objective();
  auto pattern = [&]() { return sign_pattern(model, ws); };

  // Analytic: NaN-prefilled parameter gradients, d_input accumulated onto a random prefill.
  Vector grads = Vector::Constant(model.parameter_count(), std::numeric_limits<float>::quiet_NaN());
  const Matrix prefill = random_matrix(x.rows(), x.cols(), rng);
  Matrix d_input = prefill;
  forward(model, xs, ws);
  backward(model, xs, projection, ws, grads, &d_input);
  d_input -= prefill;
  for (Index i = 0; i < grads.size(); ++i) {
    if (!std::isfinite(grads[i])) return ::testing::AssertionFailure() << "gradient entry " << i << " never written";
  }
  // A second backward must give the same result: parameter gradients are assigned, not accumulated.
  Vector again = Vector::Constant(model.parameter_count(), 7.0f);
  Matrix d_input2 = Matrix::Zero(x.rows(), x.cols());
  backward(model, xs, projection, ws, again, &d_input2);
  if (again != grads) return ::testing::AssertionFailure() << "a second backward changed the parameter gradients";
  if (!d_input2.isApprox(d_input, 1e-4f) && d_input.norm() > 1e-6f) {
    return ::testing::AssertionFailure() << "a second backward changed the input gradient";
  }

  Verdict v;
  for (Index p : sample(model.parameter_count(), tol.cap, rng)) {
    const double analytic = static_cast<double>(grads[p]);
    const auto numeric = central_difference(model.params.data() + p, l0, analytic, tol, objective, pattern);
    if (!numeric) {
      ++v.skipped;
      continue;
    }
    record(v, "parameter " + std::to_string(p), *numeric, analytic, tol);
  }
  for (Index i : sample(x.size(), tol.cap, rng)) {
    const double analytic = static_cast<double>(d_input.data()[i]);
    const auto numeric = central_difference(xs.data() + i, l0, analytic, tol, objective, pattern);
    if (!numeric) {
      ++v.skipped;
      continue;
    }
    record(v, "input " + std::to_string(i), *numeric, analytic, tol);
  }
  const Index total = v.checked + v.skipped;
  if (v.failed > 0) {
    return ::testing::AssertionFailure() << v.failed << " of " << v.checked << " entries off, first: " << v.first_failure;
  }
  if (v.mean_err() > tol.mean_atol) return ::testing::AssertionFailure() << "mean error " << v.mean_err();
  if (static_cast<double>(v.skipped) > tol.max_skipped * static_cast<double>(total) + 2.0) {
    kinks_only = true;
    return ::testing::AssertionFailure() << v.skipped << " of " << total << " entries near kinks";
  }
  if (v.checked == 0) return ::testing::AssertionFailure() << "nothing checked";
  return ::testing::AssertionSuccess() << v.checked << " checked";
}

// check_model_once, resampling the point (other parameter offsets, input moved by up to 0.1)
// while too many entries sit near kinks; any gradient mismatch fails at once.
::testing::AssertionResult check_model(const Model& model, const Matrix& x, std::uint64_t seed, const Tolerance& tol = {}) {
  std::mt19937_64 rng(seed);
  Matrix point = x;
  for (int attempt = 0;; ++attempt) {
    bool kinks_only = false;
    auto verdict = check_model_once(model, point, seed + 1000u * static_cast<std::uint64_t>(attempt), tol, kinks_only);
    if (!kinks_only || attempt == 4) return verdict;
    point = x + random_matrix(x.rows(), x.cols(), rng, 0.1f);
  }
}

Dense dense(Index in, Index out, ActivationSpec act) {
  Dense d;
  d.inputs = in;
  d.outputs = out;
  d.act = act;
  return d;
}

ResidualBlock block(Index width, Index layers, ActivationSpec act) {
  ResidualBlock b;
  b.width = width;
  for (Index i = 0; i < layers; ++i) b.dense.push_back(dense(width, width, act));
  return b;
}

ZScore zscore(Index n, ZScoreDirection dir, std::mt19937_64& rng) {
  ZScore z;
  z.direction = dir;
  z.mean = random_matrix(n, 1, rng);
  z.std = (random_matrix(n, 1, rng).array().abs() + 0.5f).matrix();
  return z;
}

const ActivationSpec kRelu{ActivationKind::relu, 0.0f};
const ActivationSpec kLeaky{ActivationKind::leaky_relu, 0.1f};
const ActivationSpec kElu{ActivationKind::elu, 1.0f};
const ActivationSpec kIdentity{ActivationKind::identity, 0.0f};
const ActivationSpec kAll[] = {kIdentity, kRelu, kLeaky, kElu};

// The layer alone (its input gradient accumulated) and between two Dense layers (its input
// gradient assigned into the model's internal buffers).
void check_layer(const Layer& layer, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Index in = input_size(layer);
  const Index out = output_size(layer);
  const Matrix x = random_matrix(in, 3, rng);
  const Model alone = assemble({layer}, Init::glorot, seed);
  EXPECT_TRUE(check_model(alone, x, seed + 1)) << "alone";
  const Model sandwich = assemble({dense(4, in, kElu), layer, dense(out, 3, kIdentity)}, Init::glorot, seed);
  EXPECT_TRUE(check_model(sandwich, random_matrix(4, 3, rng), seed + 2)) << "between two Dense layers";
}

}  // namespace

TEST(NnGradients, DenseEveryActivation) {
  std::uint64_t seed = 10;
  for (const ActivationSpec& act : kAll) {
    SCOPED_TRACE(to_string(act.kind));
    check_layer(dense(5, 4, act), seed++);
  }
}

TEST(NnGradients, StandaloneActivationEveryKind) {
  std::uint64_t seed = 20;
  for (const ActivationSpec& act : kAll) {
    SCOPED_TRACE(to_string(act.kind));
    check_layer(Activation{6, act}, seed++);
  }
}

TEST(NnGradients, ResidualBlockOneAndThreeLayers) {
  std::uint64_t seed = 30;
  for (const ActivationSpec& act : kAll) {
    for (Index layers : {1, 3}) {
      SCOPED_TRACE(to_string(act.kind) + " x" + std::to_string(layers));
      check_layer(block(6, layers, act), seed++);
    }
  }
}

TEST(NnGradients, TemporalConvKernelsDilationsActivations) {
  std::uint64_t seed = 130;
  for (const ActivationSpec& act : kAll) {
    for (const auto& [kernel, dilation] : {std::pair<Index, Index>{1, 1}, {2, 1}, {3, 2}, {2, 4}}) {
      SCOPED_TRACE(to_string(act.kind) + " kernel " + std::to_string(kernel) + " dilation " + std::to_string(dilation));
      check_layer(temporal_conv(5, 3, 4, kernel, dilation, act), seed++);
    }
  }
}

TEST(NnGradients, TemporalBlockOneAndTwoConvs) {
  std::uint64_t seed = 150;
  for (const ActivationSpec& act : {kRelu, kLeaky, kElu}) {
    for (Index convs : {1, 2}) {
      SCOPED_TRACE(to_string(act.kind) + " x" + std::to_string(convs));
      TemporalBlock b{4, 3, {}};
      for (Index i = 0; i < convs; ++i) b.conv.push_back(temporal_conv(4, 3, 3, 2, i + 1, act));
      check_layer(b, seed++);
    }
  }
}

TEST(NnGradients, TakeStepEveryStep) {
  for (Index step = 0; step < 3; ++step) check_layer(TakeStep{3, 4, step}, 170 + static_cast<std::uint64_t>(step));
}

TEST(NnGradients, WholeTcnWithFittedZScore) {
  std::mt19937_64 rng(180);
  ModelSpec spec;
  spec.kind = ModelKind::tcn;
  spec.steps = 6;
  spec.inputs = 6 * 4;
  spec.outputs = 5;
  spec.width = 5;
  spec.blocks = 2;
  spec.layers_per_block = 2;
  spec.kernel = 2;
  spec.activation = kLeaky;
  spec.seed = 181;
  Model model = build_model(spec);
  // z-score in, input conv, two blocks, the newest step, the head, z-score out.
  ASSERT_EQ(model.layers.size(), 7u);
  EXPECT_EQ(std::get<TemporalBlock>(model.layers[3]).conv[1].dilation, 2);
  EXPECT_EQ(std::get<TakeStep>(model.layers[4]).step, 5);
  const Matrix data_in = (random_matrix(spec.inputs, 50, rng) * 0.3f).array() + 0.2f;
  const Matrix data_out = (random_matrix(5, 50, rng) * 2.0f).array() - 1.0f;
  fit_zscore(model, data_in, data_out);
  EXPECT_TRUE(check_model(model, data_in.leftCols(3), 182));
}

TEST(NnGradients, ZScoreBothDirections) {
  std::mt19937_64 rng(40);
  check_layer(zscore(5, ZScoreDirection::normalise, rng), 41);
  check_layer(zscore(5, ZScoreDirection::denormalise, rng), 42);
}

TEST(NnGradients, WholeResNetWithFittedZScore) {
  std::mt19937_64 rng(50);
  for (const ActivationSpec& act : {kRelu, kElu}) {
    SCOPED_TRACE(to_string(act.kind));
    ModelSpec spec;
    spec.kind = ModelKind::resnet;
    spec.inputs = 7;
    spec.outputs = 5;
    spec.width = 8;
    spec.blocks = 2;
    spec.layers_per_block = 2;
    spec.activation = act;
    spec.seed = 51;
    Model model = build_model(spec);
    const Matrix data_in = (random_matrix(7, 50, rng) * 0.3f).array() + 0.2f;
    const Matrix data_out = (random_matrix(5, 50, rng) * 2.0f).array() - 1.0f;
    fit_zscore(model, data_in, data_out);
    EXPECT_TRUE(check_model(model, data_in.leftCols(4), 52));
  }
}

TEST(NnGradients, WholeSimpleModel) {
  std::mt19937_64 rng(60);
  ModelSpec spec;
  spec.kind = ModelKind::simple;
  spec.inputs = 6;
  spec.outputs = 4;
  spec.width = 7;
  spec.blocks = 3;
  spec.activation = kLeaky;
  spec.init = Init::glorot;
  spec.seed = 61;
  const Model model = build_model(spec);
  EXPECT_TRUE(check_model(model, random_matrix(6, 4, rng), 62));
}

// ---------------------------------------------------------------------------------------------
// Losses

namespace {

::testing::AssertionResult check_loss(const LossSpec& spec, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Matrix target = random_matrix(5, 4, rng, 2.0f);
  Matrix prediction = random_matrix(5, 4, rng, 2.0f);
  Matrix grad = Matrix::Constant(5, 4, std::numeric_limits<float>::quiet_NaN());
  const double value = loss(spec, prediction, target, grad);
  if (std::fabs(value - loss_value(spec, prediction, target)) > 1e-12) {
    return ::testing::AssertionFailure() << "loss and loss_value disagree";
  }
  Tolerance tol;
  tol.h = 1e-3;
  tol.atol = 1e-4;
  tol.mean_atol = 3e-5;
  Verdict v;
  for (Index i = 0; i < prediction.size(); ++i) {
    const double analytic = static_cast<double>(grad.data()[i]);
    if (!std::isfinite(analytic)) return ::testing::AssertionFailure() << "gradient entry " << i << " never written";
    // The MAE and Huber kinks: resample by skipping entries within a step of them.
    const float e = prediction.data()[i] - target.data()[i];
    if (std::fabs(e) < 4.0f * static_cast<float>(tol.h) ||
        std::fabs(std::fabs(e) - spec.huber_delta) < 4.0f * static_cast<float>(tol.h)) {
      ++v.skipped;
      continue;
    }
    const auto numeric = central_difference(prediction.data() + i, value, analytic, tol,
                                            [&] { return loss_value(spec, prediction, target); }, [] { return 0; });
    if (!numeric) return ::testing::AssertionFailure() << "kink at entry " << i;
    record(v, "prediction " + std::to_string(i), *numeric, analytic, tol);
  }
  if (v.failed > 0) return ::testing::AssertionFailure() << v.first_failure;
  if (v.mean_err() > tol.mean_atol) return ::testing::AssertionFailure() << "mean error " << v.mean_err();
  if (v.checked < prediction.size() / 2) return ::testing::AssertionFailure() << "too few checked";
  return ::testing::AssertionSuccess();
}

}  // namespace

TEST(NnGradients, EveryLossWithAndWithoutFeatureWeights) {
  std::mt19937_64 rng(70);
  std::uint64_t seed = 71;
  for (LossKind kind : {LossKind::mae, LossKind::mse, LossKind::huber}) {
    for (bool weighted : {false, true}) {
      SCOPED_TRACE(to_string(kind) + (weighted ? " weighted" : ""));
      LossSpec spec;
      spec.kind = kind;
      spec.huber_delta = 0.7f;  // both regimes occur with errors in (-4, 4)
      if (weighted) spec.feature_weights = (random_matrix(5, 1, rng).array().abs() + 0.1f).matrix();
      EXPECT_TRUE(check_loss(spec, seed++));
    }
  }
}

namespace {

// The residual head's gradients against central differences of L = sum(P .* y) on every entry
// of raw and x (the head is smooth: no kinks). draw is prefilled with NaN (an entry never
// written fails) and dx with random values subtracted afterwards (dx must be accumulated).
::testing::AssertionResult check_residual_head(const ResidualHead& head, Index batch, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Index f = head.features;
  Matrix raw = random_matrix(2 * f, batch, rng, 2.0f * head.bound);
  Matrix x = random_matrix(f, batch, rng);
  Matrix observed(f, batch);
  for (Index i = 0; i < observed.size(); ++i) observed.data()[i] = i % 3 == 0 ? 0.0f : i % 3 == 1 ? 1.0f : 0.3f;
  const Matrix projection = random_matrix(f, batch, rng);
  Matrix y(f, batch);
  auto objective = [&]() {
    forward(head, raw, x, observed, y);
    return (y.cast<double>().array() * projection.cast<double>().array()).sum();
  };
  const double l0 = objective();
  Matrix draw = Matrix::Constant(2 * f, batch, std::numeric_limits<float>::quiet_NaN());
  const Matrix prefill = random_matrix(f, batch, rng);
  Matrix dx = prefill;
  backward(head, raw, observed, projection, draw, dx);
  dx -= prefill;
  if (!draw.allFinite()) return ::testing::AssertionFailure() << "an entry of draw was never written";
  Tolerance tol;
  tol.h = 1e-3;
  Verdict v;
  auto no_kinks = [] { return 0; };
  for (Index i = 0; i < raw.size(); ++i) {
    const double analytic = static_cast<double>(draw.data()[i]);
    const auto numeric = central_difference(raw.data() + i, l0, analytic, tol, objective, no_kinks);
    if (!numeric) return ::testing::AssertionFailure() << "raw " << i << ": the one-sided differences disagree";
    record(v, "raw " + std::to_string(i), *numeric, analytic, tol);
  }
  for (Index i = 0; i < x.size(); ++i) {
    const double analytic = static_cast<double>(dx.data()[i]);
    const auto numeric = central_difference(x.data() + i, l0, analytic, tol, objective, no_kinks);
    if (!numeric) return ::testing::AssertionFailure() << "x " << i << ": the one-sided differences disagree";
    record(v, "x " + std::to_string(i), *numeric, analytic, tol);
  }
  if (v.failed > 0) return ::testing::AssertionFailure() << v.failed << " of " << v.checked << " entries off, first: " << v.first_failure;
  if (v.mean_err() > tol.mean_atol) return ::testing::AssertionFailure() << "mean error " << v.mean_err();
  return ::testing::AssertionSuccess() << v.checked << " checked";
}

}  // namespace

TEST(NnGradients, ResidualHeadOnObservedOccludedAndBlendedFeatures) {
  EXPECT_TRUE(check_residual_head(ResidualHead{5, 0.2f, 0.5f, {}}, 3, 81));
  EXPECT_TRUE(check_residual_head(ResidualHead{7, 1.5f, 3.0f, {}}, 4, 82));
  // Following: a chain 0 <- 2 <- 5 <- 6, a branch 1 <- 3, and 4 alone (observed cycles through
  // 0, 1 and 0.3, so every link is seen occluded, observed and blended).
  EXPECT_TRUE(check_residual_head(ResidualHead{7, 0.2f, 0.5f, {-1, -1, 0, 1, -1, 2, 5}}, 5, 84));
}

TEST(NnResidualHead, AnOccludedFeatureFollowsTheWholeMoveOfTheFeatureItFollows) {
  std::mt19937_64 rng(85);
  const ResidualHead plain{4, 0.05f, 1.0f, {}}, following{4, 0.05f, 1.0f, {-1, 0, 1, -1}};
  const Matrix raw = random_matrix(8, 3, rng, 0.5f), x = random_matrix(4, 3, rng);
  Matrix observed = Matrix::Ones(4, 3);
  observed(1, 0) = 0.0f;                       // column 0: 1 hidden, follows observed 0
  observed(1, 1) = observed(2, 1) = 0.0f;      // column 1: 1 and 2 hidden, 2 follows 1 follows 0
  observed(0, 2) = 0.0f;                       // column 2: 0 hidden, its followers observed
  Matrix y0(4, 3), y(4, 3);
  forward(plain, raw, x, observed, y0);
  forward(following, raw, x, observed, y);
  const Matrix d0 = y0 - x;  // each feature's own move
  EXPECT_NEAR(y(1, 0), y0(1, 0) + d0(0, 0), 1e-6f);
  EXPECT_NEAR(y(1, 1), y0(1, 1) + d0(0, 1), 1e-6f);
  EXPECT_NEAR(y(2, 1), y0(2, 1) + d0(1, 1) + d0(0, 1), 1e-6f) << "a chain of hidden features adds up";
  for (const auto& [i, j] : {std::pair{0, 0}, {2, 0}, {3, 0}, {0, 1}, {3, 1}, {0, 2}, {1, 2}, {2, 2}, {3, 2}})
    EXPECT_EQ(y(i, j), y0(i, j)) << "observed features, and features that follow none, are unchanged: " << i << "," << j;
  EXPECT_THROW(forward(ResidualHead{4, 0.05f, 1.0f, {-1, 2, -1, -1}}, raw, x, observed, y), posemend::CheckError) << "a later feature";
  EXPECT_THROW(forward(ResidualHead{4, 0.05f, 1.0f, {-1, 0}}, raw, x, observed, y), posemend::CheckError) << "too few entries";
}

TEST(NnResidualHead, ObservedFeaturesMoveAtMostTheBoundAndOccludedOnesTakeTheValueOffset) {
  std::mt19937_64 rng(83);
  const ResidualHead head{6, 0.05f, 100.0f, {}};
  Matrix raw = random_matrix(12, 4, rng, 10.0f);
  raw.col(0).setZero();  // no correction and no offset: the input comes back exactly
  const Matrix x = random_matrix(6, 4, rng);
  Matrix observed = Matrix::Ones(6, 4);
  observed.row(2).setZero();
  Matrix y(6, 4);
  forward(head, raw, x, observed, y);
  for (Index j = 0; j < 4; ++j)
    for (Index i = 0; i < 6; ++i) {
      if (j == 0) {
        EXPECT_EQ(y(i, j), x(i, j)) << "no correction, no offset";
      } else if (i == 2) {
        EXPECT_NEAR(y(i, j), x(i, j) + head.occluded_bound * std::tanh(raw(i, j) / head.occluded_bound), 1e-5f)
            << "occluded: the held input plus the offset";
        EXPECT_NEAR(y(i, j), x(i, j) + raw(i, j), 0.05f) << "an offset well inside its bound passes nearly unchanged";
      } else {
        EXPECT_LE(std::fabs(y(i, j) - x(i, j)), head.bound * (1.0f + 1e-6f)) << "observed: within the bound";
      }
    }
  EXPECT_THROW(forward(ResidualHead{6, 0.0f, 1.0f, {}}, raw, x, observed, y), posemend::CheckError);
  EXPECT_THROW(forward(ResidualHead{6, 0.05f, -1.0f, {}}, raw, x, observed, y), posemend::CheckError);
}

TEST(NnLoss, ValuesMatchHandComputedMeans) {
  Matrix p(2, 2), t(2, 2), g(2, 2);
  p << 1.0f, -2.0f, 0.5f, 3.0f;
  t << 0.0f, 0.0f, 0.0f, 0.0f;
  LossSpec mae;
  EXPECT_DOUBLE_EQ(loss(mae, p, t, g), (1.0 + 2.0 + 0.5 + 3.0) / 4.0);
  EXPECT_FLOAT_EQ(g(0, 1), -0.25f);
  LossSpec mse;
  mse.kind = LossKind::mse;
  EXPECT_DOUBLE_EQ(loss(mse, p, t, g), (1.0 + 4.0 + 0.25 + 9.0) / 4.0);
  LossSpec huber;
  huber.kind = LossKind::huber;
  huber.huber_delta = 1.0f;
  EXPECT_DOUBLE_EQ(loss(huber, p, t, g), (0.5 + 1.5 + 0.125 + 2.5) / 4.0);
  LossSpec weighted;
  weighted.feature_weights = Vector(2);
  weighted.feature_weights << 2.0f, 0.0f;
  EXPECT_DOUBLE_EQ(loss(weighted, p, t, g), (2.0 * 1.0 + 2.0 * 2.0) / 4.0);
  EXPECT_FLOAT_EQ(g(1, 1), 0.0f);
}

// The MAE gradient is sign(e) / n entry by entry, 0 where the error is +-0 or NaN (the loss's
// branch-free sign must keep the old three-way ?:'s values).
TEST(NnLoss, MaeGradientIsTheSignOverTheCountWithZeroAtTheKink) {
  Matrix p(2, 3), t(2, 3), g(2, 3);
  p << 1.5f, -2.0f, 0.25f, 0.0f, -0.0f, std::numeric_limits<float>::quiet_NaN();
  t << 0.5f, 1.0f, 0.25f, 0.0f, 0.0f, 0.0f;
  g.setConstant(7.0f);
  (void)loss(LossSpec{}, p, t, g);
  EXPECT_EQ(g(0, 0), 1.0f / 6.0f);
  EXPECT_EQ(g(0, 1), -1.0f / 6.0f);
  EXPECT_EQ(g(0, 2), 0.0f);  // e == 0
  EXPECT_EQ(g(1, 0), 0.0f);  // 0 - 0
  EXPECT_EQ(g(1, 1), 0.0f);  // -0 - 0 = -0
  EXPECT_EQ(g(1, 2), 0.0f);  // NaN error
}

// Forward semantics (the gradient checks only prove backward consistent with forward).
TEST(NnForward, DenseAndResidualBlockMatchTheirDefinitions) {
  std::mt19937_64 rng(80);
  Model model = assemble({dense(3, 4, kRelu), block(4, 2, kLeaky), dense(4, 2, kIdentity)}, Init::he, 81);
  model.params += random_matrix(model.parameter_count(), 1, rng, 0.2f);
  const Matrix x = random_matrix(3, 5, rng);
  Workspace ws;
  const Matrix y = forward(model, x, ws);
  const Dense& d0 = std::get<Dense>(model.layers[0]);
  const ResidualBlock& rb = std::get<ResidualBlock>(model.layers[1]);
  const Dense& d2 = std::get<Dense>(model.layers[2]);
  const float* p = model.params.data();
  auto leaky = [](const Matrix& z) { return Matrix((z.array() > 0.0f).select(z.array(), 0.1f * z.array())); };
  const Matrix h0 = ((weight_map(d0, p) * x).colwise() + bias_map(d0, p)).cwiseMax(0.0f);
  const Matrix a1 = leaky((weight_map(rb.dense[0], p) * h0).colwise() + bias_map(rb.dense[0], p));
  const Matrix a2 = leaky((weight_map(rb.dense[1], p) * a1).colwise() + bias_map(rb.dense[1], p));
  const Matrix h1 = h0 + a2;
  const Matrix expected = (weight_map(d2, p) * h1).colwise() + bias_map(d2, p);
  EXPECT_TRUE(y.isApprox(expected, 1e-5f)) << y << "\n\n" << expected;
  // ELU and the z-score pair.
  const Matrix z = random_matrix(4, 3, rng);
  const Model elu = assemble({Activation{4, kElu}}, Init::he, 0);
  const Matrix ye = forward(elu, z, ws);
  EXPECT_TRUE(ye.isApprox(Matrix((z.array() > 0.0f).select(z.array(), z.array().exp() - 1.0f)), 1e-6f));
  ZScore zn = zscore(4, ZScoreDirection::normalise, rng);
  ZScore zd = zn;
  zd.direction = ZScoreDirection::denormalise;
  const Model roundtrip = assemble({zn, zd}, Init::he, 0);
  EXPECT_TRUE(Matrix(forward(roundtrip, z, ws)).isApprox(z, 1e-6f));
}

// ---------------------------------------------------------------------------------------------
// Temporal layers: what the convolution computes

// TemporalConv against the direct sum of its definition (nn/layers.h), causality (changing step
// s changes no output before s) and the zero padding (step 0 sees only its own newest tap).
TEST(NnTemporal, ConvIsTheCausalDilatedSumWithZeroPadding) {
  std::mt19937_64 rng(190);
  const Index steps = 7, in = 3, out = 4, kernel = 3, dilation = 2, batch = 2;
  Model model = assemble({temporal_conv(steps, in, out, kernel, dilation, kLeaky)}, Init::glorot, 191);
  model.params += random_matrix(model.parameter_count(), 1, rng, 0.2f);
  const TemporalConv& c = std::get<TemporalConv>(model.layers[0]);
  const ConstMatMap w(model.params.data() + c.dense.weight_offset, out, kernel * in);
  const ConstVecMap b(model.params.data() + c.dense.bias_offset, out);
  Matrix x = random_matrix(steps * in, batch, rng);
  Workspace ws;
  const Matrix y = forward(model, x, ws);
  for (Index n = 0; n < batch; ++n) {
    for (Index t = 0; t < steps; ++t) {
      Eigen::VectorXd z = b.cast<double>();
      for (Index i = 0; i < kernel; ++i) {
        const Index src = t - (kernel - 1 - i) * dilation;
        if (src < 0) continue;
        z += (w.middleCols(i * in, in).cast<double>() * x.col(n).segment(src * in, in).cast<double>());
      }
      for (Index o = 0; o < out; ++o) {
        const double expected = z[o] > 0 ? z[o] : 0.1 * z[o];
        EXPECT_NEAR(y(t * out + o, n), expected, 1e-5) << "sample " << n << " step " << t << " channel " << o;
      }
    }
  }
  // Causality: moving step 4 changes no output of steps 0..3 and changes step 4's.
  Matrix x2 = x;
  x2.col(0).segment(4 * in, in).array() += 1.0f;
  const Matrix y2 = forward(model, x2, ws);
  EXPECT_EQ(Matrix(y2.col(0).head(4 * out)), Matrix(y.col(0).head(4 * out)));
  EXPECT_GT((y2.col(0).segment(4 * out, out) - y.col(0).segment(4 * out, out)).norm(), 1e-3f);
  EXPECT_EQ(Matrix(y2.col(1)), Matrix(y.col(1)));
}

// A tcn's output is the newest step's: it moves with every step inside the receptive field.
TEST(NnTemporal, TcnHeadSeesTheWholeWindow) {
  ModelSpec spec;
  spec.kind = ModelKind::tcn;
  spec.steps = 9;
  spec.inputs = 9 * 2;
  spec.outputs = 3;
  spec.width = 6;
  spec.blocks = 3;  // receptive field 1 + 2 * (1 + 7) = 17 >= 9
  spec.kernel = 3;
  spec.activation = kElu;
  spec.seed = 200;
  const Model model = build_model(spec);
  std::mt19937_64 rng(201);
  const Matrix x = random_matrix(spec.inputs, 1, rng);
  Workspace ws;
  const Matrix y = forward(model, x, ws);
  for (Index t = 0; t < spec.steps; ++t) {
    Matrix moved = x;
    moved.col(0).segment(t * 2, 2).array() += 0.5f;
    EXPECT_GT((Matrix(forward(model, moved, ws)) - y).norm(), 1e-6f) << "step " << t << " does not reach the output";
  }
}

TEST(NnTemporal, BadSpecsAreRefusedByField) {
  ModelSpec spec;
  spec.kind = ModelKind::tcn;
  spec.steps = 4;
  spec.inputs = 10;  // not 4 x channels
  EXPECT_THROW(build_model(spec), posemend::CheckError);
  spec.inputs = 12;
  spec.kernel = 0;
  EXPECT_THROW(build_model(spec), posemend::CheckError);
  spec.kernel = 3;
  spec.blocks = 17;
  EXPECT_THROW(build_model(spec), posemend::CheckError);
  spec.blocks = 1;
  spec.width = 4;
  EXPECT_EQ(build_model(spec).parameter_count(), (3 * 3 * 4 + 4) + (3 * 4 * 4 + 4) + (4 * 112 + 112));
}

}  // namespace test_nn_layers
