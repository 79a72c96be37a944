#include "nn/loss.h"

#include <cmath>

namespace posemend::nn {

std::string to_string(LossKind kind) {
  switch (kind) {
    case LossKind::mae:
      return "mae";
    case LossKind::mse:
      return "mse";
    case LossKind::huber:
      return "huber";
  }
  return "?";
}

namespace {

void check(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target) {
  POSEMEND_NN_CHECK(prediction.rows() == target.rows() && prediction.cols() == target.cols() && prediction.size() > 0,
                    "loss: prediction is " + shape_of(prediction) + " but target is " + shape_of(target));
  POSEMEND_NN_CHECK(spec.feature_weights.size() == 0 || spec.feature_weights.size() == prediction.rows(),
                    "loss: " + std::to_string(spec.feature_weights.size()) + " feature weights for " +
                        std::to_string(prediction.rows()) + " output features");
  POSEMEND_NN_CHECK(spec.kind != LossKind::huber || spec.huber_delta > 0.0f,
                    "loss: huber delta must be > 0, got " + std::to_string(spec.huber_delta));
}

// One pass: value (double) and, if grad is non-null, the gradient. Columns in order.
template <bool WithGrad>
double run(const LossSpec& spec, const ConstMatRef& p, const ConstMatRef& t, MatRef* grad) {
  const Index rows = p.rows();
  const Index cols = p.cols();
  const bool weighted = spec.feature_weights.size() > 0;
  const auto n = static_cast<double>(p.size());
  const auto inv_n = static_cast<float>(1.0 / n);
  const float delta = spec.huber_delta;
  double total = 0.0;
  for (Index j = 0; j < cols; ++j) {
    double column = 0.0;
    for (Index i = 0; i < rows; ++i) {
      const float e = p(i, j) - t(i, j);
      const float w = weighted ? spec.feature_weights[i] : 1.0f;
      const float ae = std::fabs(e);
      float value = 0.0f;
      float d = 0.0f;
      switch (spec.kind) {
        case LossKind::mae:
          value = ae;
          d = e > 0.0f ? 1.0f : (e < 0.0f ? -1.0f : 0.0f);
          break;
        case LossKind::mse:
          value = e * e;
          d = 2.0f * e;
          break;
        case LossKind::huber:
          if (ae <= delta) {
            value = 0.5f * e * e;
            d = e;
          } else {
            value = delta * (ae - 0.5f * delta);
            d = e > 0.0f ? delta : -delta;
          }
          break;
      }
      column += static_cast<double>(w * value);
      if constexpr (WithGrad) (*grad)(i, j) = w * d * inv_n;
    }
    total += column;
  }
  return total / n;
}

}  // namespace

double loss(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target, MatRef dloss_dprediction) {
  check(spec, prediction, target);
  POSEMEND_NN_CHECK(dloss_dprediction.rows() == prediction.rows() && dloss_dprediction.cols() == prediction.cols(),
                    "loss: gradient is " + shape_of(dloss_dprediction) + " but prediction is " + shape_of(prediction));
  return run<true>(spec, prediction, target, &dloss_dprediction);
}

double loss_value(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target) {
  check(spec, prediction, target);
  return run<false>(spec, prediction, target, nullptr);
}

}  // namespace posemend::nn
