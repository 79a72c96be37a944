// Losses on raw model outputs (see nn/model.h for why raw): a mean over every entry of the
// outputs x batch matrix, optionally weighted per feature.
//
//   L = 1 / (outputs * batch) * sum_{f, j} w_f * l(prediction(f, j) - target(f, j))
//   mae:   l(e) = |e|                                   (default; the paper's loss)
//   mse:   l(e) = e^2
//   huber: l(e) = e^2 / 2 if |e| <= delta, else delta * (|e| - delta / 2)
// With all w_f = 1 this is torch's l1_loss / mse_loss / huber_loss with reduction "mean" (and
// Keras' MAE / MSE). The MAE derivative at e == 0 is taken as 0.
#pragma once

#include <string>

#include "nn/tensor.h"

namespace posemend::nn {

enum class LossKind { mae, mse, huber };

struct LossSpec {
  LossKind kind = LossKind::mae;
  float huber_delta = 1.0f;  // huber only; > 0
  Vector feature_weights;    // empty (all 1) or one weight per output feature, >= 0
};

std::string to_string(LossKind kind);

// Returns L (accumulated in double, in a fixed order: bit-identical for any thread count) and
// ASSIGNS dL/dprediction into dloss_dprediction. prediction, target and dloss_dprediction must
// all have the same shape (checked); dloss_dprediction may alias prediction.
double loss(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target, MatRef dloss_dprediction);

// The loss value only.
double loss_value(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target);

}  // namespace posemend::nn
