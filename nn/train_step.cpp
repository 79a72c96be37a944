#include "nn/train_step.h"

#include <algorithm>

namespace posemend::nn {

double train_step(Model& model, Workspace& ws, Optimizer& optimizer, const LossSpec& loss_spec,
                  const ConstMatRef& inputs, const ConstMatRef& targets, float lr) {
  const ConstMatMap prediction = forward(model, inputs, ws);
  MatMap dloss = ws.loss_gradient(model);
  const double value = loss(loss_spec, prediction, targets, dloss);
  backward(model, inputs, dloss, ws);
  step(optimizer, model.params, model.grads, lr);
  return value;
}

double evaluate(const Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs,
                const ConstMatRef& targets, Index max_batch) {
  POSEMEND_NN_CHECK(inputs.cols() == targets.cols() && inputs.cols() >= 1 && max_batch >= 1,
                    "evaluate: inputs are " + shape_of(inputs) + " and targets " + shape_of(targets));
  double total = 0.0;
  for (Index start = 0; start < inputs.cols(); start += max_batch) {
    const Index n = std::min(max_batch, inputs.cols() - start);
    const ConstMatMap prediction = forward(model, inputs.middleCols(start, n), ws);
    total += loss_value(loss_spec, prediction, targets.middleCols(start, n)) * static_cast<double>(n);
  }
  return total / static_cast<double>(inputs.cols());
}

}  // namespace posemend::nn
