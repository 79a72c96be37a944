// Optimisers and learning-rate schedules against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "nn/model.h"
#include "nn/optim.h"

namespace test_nn_optim {

using namespace posemend::nn;

namespace {

Dense dense11() {
  Dense d;
  d.inputs = 1;
  d.outputs = 1;
  return d;
}

}  // namespace

// Two Dense layers = four tensors (W1, b1, W2, b2) in the one flat buffer. Two Adam steps with
// lr 0.1, betas (0.9, 0.999), eps 1e-8. Expected, by hand:
//   step 1: m_hat = g, v_hat = g^2, so p -= 0.1 * g / (|g| + eps) (and 0 where g == 0).
//   step 2, last entry (g1 = 0, g2 = 0.2): m = 0.02, v = 4e-5, m_hat = 0.02 / 0.19,
//   v_hat = 4e-5 / 0.001999, p = 0.1 - 0.1 * 0.105263 / 0.141457 = 0.0255863.
// Advancing the step counter once per TENSOR (t = 1, 2, 3, 4 in step one) gives other values.
TEST(NnAdam, TwoStepGoldenOverTwoLayers) {
  Model model = assemble({dense11(), dense11()}, Init::he, 1);
  ASSERT_EQ(model.parameter_count(), 4);
  model.params << 0.5f, -0.3f, 0.2f, 0.1f;
  Adam adam(model.parameter_count());
  Vector g1(4), g2(4);
  g1 << 0.1f, -0.2f, 0.3f, 0.0f;
  g2 << -0.05f, 0.4f, 0.3f, 0.2f;
  adam.step(model.params, g1, 0.1f);
  EXPECT_EQ(adam.steps(), 1);
  EXPECT_NEAR(model.params[0], 0.4f, 1e-6f);
  EXPECT_NEAR(model.params[1], -0.2f, 1e-6f);
  EXPECT_NEAR(model.params[2], 0.1f, 1e-6f);
  EXPECT_EQ(model.params[3], 0.1f);
  adam.step(model.params, g2, 0.1f);
  EXPECT_EQ(adam.steps(), 2);
  EXPECT_NEAR(model.params[0], 0.373366309f, 2e-6f);
  EXPECT_NEAR(model.params[1], -0.236610357f, 2e-6f);
  EXPECT_NEAR(model.params[2], 0.0f, 2e-6f);
  EXPECT_NEAR(model.params[3], 0.025586323f, 2e-6f);
}

TEST(NnAdam, DecoupledWeightDecayShrinksBeforeTheUpdate) {
  AdamConfig config;
  config.weight_decay = 0.5f;
  Adam adam(2, config);
  Vector p(2), g(2);
  p << 1.0f, -2.0f;
  g << 0.0f, 1.0f;
  adam.step(p, g, 0.1f);
  // p * (1 - 0.1 * 0.5) - 0.1 * sign(g)
  EXPECT_NEAR(p[0], 0.95f, 1e-6f);
  EXPECT_NEAR(p[1], -1.9f - 0.1f, 1e-6f);
}

TEST(NnAdam, RejectsWrongSizes) {
  Adam adam(3);
  Vector p(3), g(4);
  p.setZero();
  g.setZero();
  EXPECT_THROW(adam.step(p, g, 0.1f), std::invalid_argument);
}

TEST(NnSgd, MomentumTwoSteps) {
  Sgd sgd(2, SgdConfig{0.9f, 0.0f});
  Vector p(2), g1(2), g2(2);
  p << 1.0f, 2.0f;
  g1 << 0.5f, -1.0f;
  g2 << 0.1f, 0.2f;
  sgd.step(p, g1, 0.1f);
  EXPECT_FLOAT_EQ(p[0], 1.0f - 0.05f);
  sgd.step(p, g2, 0.1f);
  // u2 = 0.9 g1 + g2
  EXPECT_NEAR(p[0], 0.95f - 0.1f * (0.45f + 0.1f), 1e-6f);
  EXPECT_NEAR(p[1], 2.1f - 0.1f * (-0.9f + 0.2f), 1e-6f);
}

TEST(NnSchedules, ConstantStepCosine) {
  const double none = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FLOAT_EQ(ConstantLr{0.01f}.lr(7, none), 0.01f);
  const StepLr step{1.0f, 3, 0.5f};
  EXPECT_FLOAT_EQ(step.lr(0, none), 1.0f);
  EXPECT_FLOAT_EQ(step.lr(2, none), 1.0f);
  EXPECT_FLOAT_EQ(step.lr(3, none), 0.5f);
  EXPECT_FLOAT_EQ(step.lr(6, none), 0.25f);
  const CosineLr cosine{1.0f, 0.1f, 10};
  EXPECT_FLOAT_EQ(cosine.lr(0, none), 1.0f);
  EXPECT_FLOAT_EQ(cosine.lr(5, none), 0.55f);
  EXPECT_FLOAT_EQ(cosine.lr(10, none), 0.1f);
  EXPECT_FLOAT_EQ(cosine.lr(20, none), 0.1f);
}

TEST(NnSchedules, PlateauReducesAfterPatienceAndStopsAtMin) {
  LrSchedule schedule = PlateauLr{1.0f, 2, 0.5f, 0.3f, 0.0f};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double losses[] = {nan, 1.0, 0.9, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.5};
  const float expected[] = {1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 0.5f, 0.5f, 0.5f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f};
  for (int e = 0; e < 13; ++e) {
    EXPECT_FLOAT_EQ(learning_rate(schedule, e, losses[e]), expected[e]) << "epoch " << e;
  }
}

}  // namespace test_nn_optim
