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

// loss() for one column slice of a batch of total_columns columns passed in slices: the
// gradient is ASSIGNED as the whole batch's mean gives it (scaled by 1 / (rows * total_columns)),
// and the result is running_sum plus the slice's entry losses, unnormalised, summed as loss() sums
// them (column sums in column order). Slices passed in order, each with the previous result,
// end with the whole batch's sum, and sum / (rows * total_columns) is loss()'s value to the bit.
double loss_slice(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target, MatRef dloss_dprediction,
                  Index total_columns, double running_sum);

// The loss value only.
double loss_value(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target);

}  // namespace posemend::nn
