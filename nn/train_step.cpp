#include "nn/train_step.h"

#include <algorithm>

namespace posemend::nn {

double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs, const ConstMatRef& targets) {
  const ConstMatMap prediction = forward(model, inputs, ws);
  MatMap dloss = ws.loss_gradient(model);
  const double value = loss(loss_spec, prediction, targets, dloss);
  backward(model, inputs, dloss, ws);
  return value;
}

double train_step(Model& model, Workspace& ws, Optimizer& optimizer, const LossSpec& loss_spec,
                  const ConstMatRef& inputs, const ConstMatRef& targets, float lr) {
  const double value = batch_gradient(model, ws, loss_spec, inputs, targets);
  step(optimizer, model.params, model.grads, lr);
  return value;
}

double evaluate(const Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs,
                const ConstMatRef& targets, Index max_batch) {
  POSEMEND_CHECK(inputs.cols() == targets.cols() && inputs.cols() >= 1 && max_batch >= 1,
                 "evaluate: inputs are " + shape_of(inputs) + " and targets " + shape_of(targets));
  double total = 0.0;
  for (Index start = 0; start < inputs.cols(); start += max_batch) {
    const Index n = std::min(max_batch, inputs.cols() - start);
    const ConstMatMap prediction = forward(model, inputs.middleCols(start, n), ws);
    total += loss_value(loss_spec, prediction, targets.middleCols(start, n)) * static_cast<double>(n);
  }
  return total / static_cast<double>(inputs.cols());
}

double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ResidualHead& head, HeadScratch& scratch,
                      const ConstMatRef& inputs, const ConstMatRef& x, const ConstMatRef& observed, const ConstMatRef& targets) {
  const Index batch = inputs.cols();
  const ConstMatMap raw = forward(model, inputs, ws);
  scratch.y.resize(head.features, batch);
  scratch.dy.resize(head.features, batch);
  scratch.draw.resize(2 * head.features, batch);
  forward(head, raw, x, observed, scratch.y);
  const double value = loss(loss_spec, scratch.y, targets, scratch.dy);
  MatMap none(nullptr, 0, 0);
  backward(head, raw, observed, scratch.dy, scratch.draw, none);
  backward(model, inputs, scratch.draw, ws);
  return value;
}

double train_step(Model& model, Workspace& ws, Optimizer& optimizer, const LossSpec& loss_spec, const ResidualHead& head,
                  HeadScratch& scratch, const ConstMatRef& inputs, const ConstMatRef& x, const ConstMatRef& observed,
                  const ConstMatRef& targets, float lr) {
  const double value = batch_gradient(model, ws, loss_spec, head, scratch, inputs, x, observed, targets);
  step(optimizer, model.params, model.grads, lr);
  return value;
}

void predict(const Model& model, Workspace& ws, const ResidualHead& head, const ConstMatRef& inputs, const ConstMatRef& x,
             const ConstMatRef& observed, MatRef y, Index max_batch) {
  POSEMEND_CHECK(inputs.cols() == x.cols() && y.cols() == x.cols() && max_batch >= 1,
                 "predict: inputs are " + shape_of(inputs) + ", x " + shape_of(x) + " and y " + shape_of(y));
  for (Index start = 0; start < inputs.cols(); start += max_batch) {
    const Index n = std::min(max_batch, inputs.cols() - start);
    const ConstMatMap raw = forward(model, inputs.middleCols(start, n), ws);
    forward(head, raw, x.middleCols(start, n), observed.middleCols(start, n), y.middleCols(start, n));
  }
}

}  // namespace posemend::nn
