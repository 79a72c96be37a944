#include "nn/train_step.h"

#include <algorithm>
#include <string>
#include <variant>

#include "nn/gemm_avx512.h"
#include "nn/parallel.h"
#include "nn/precision.h"

namespace posemend::nn {

namespace {

// Layers whose weight gradient is a product over the batch columns alone (or that have none).
bool sums_over_columns(const Layer& layer) {
  return std::holds_alternative<ZScore>(layer) || std::holds_alternative<Dense>(layer) ||
         std::holds_alternative<Activation>(layer) || std::holds_alternative<ResidualBlock>(layer);
}

// The loss's entries: the divisor of its mean.
double entries(const ConstMatRef& targets) {
  return static_cast<double>(targets.rows()) * static_cast<double>(targets.cols());
}

ParamGrad grad_mode(Index c0) { return c0 == 0 ? ParamGrad::assign : ParamGrad::accumulate; }

// The batch's loss from slice(c0, n, sum), run over [0, batch) in slices of `chunk` columns, each
// returning the running loss sum (nn/loss.h loss_slice) continued from `sum`.
template <class Slice>
double over_slices(Index chunk, const ConstMatRef& targets, const Slice& slice) {
  const Index batch = targets.cols();
  double sum = 0.0;
  for (Index c0 = 0; c0 < batch; c0 += chunk) sum = slice(c0, std::min(chunk, batch - c0), sum);
  return sum / entries(targets);
}

}  // namespace

Index gradient_chunk(const Model& model, Index batch) {
  if (product_precision() != Precision::bf16) return batch;
  if (!std::all_of(model.layers.begin(), model.layers.end(), sums_over_columns)) return batch;
  const Index block = detail::gemm_k_block(batch, detail::kBf16MaxKc, detail::kBf16KGrain);
  if (block >= batch || block < kGradientChunkPerThread * detail::available_threads()) return batch;
  return block;
}

double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs, const ConstMatRef& targets) {
  return batch_gradient(model, ws, loss_spec, inputs, targets, gradient_chunk(model, inputs.cols()));
}

double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs, const ConstMatRef& targets,
                      Index chunk) {
  POSEMEND_CHECK(chunk >= 1 && inputs.cols() >= 1 && inputs.cols() == targets.cols(),
                 "batch_gradient: slices of " + std::to_string(chunk) + " columns, inputs " + shape_of(inputs) + ", targets " +
                        shape_of(targets));
  return over_slices(chunk, targets, [&](Index c0, Index n, double sum) {
    const ConstMatRef in = inputs.middleCols(c0, n);
    const ConstMatMap prediction = forward(model, in, ws);
    MatMap dloss = ws.loss_gradient(model);
    sum = loss_slice(loss_spec, prediction, targets.middleCols(c0, n), dloss, targets.cols(), sum);
    backward(model, in, dloss, ws, nullptr, grad_mode(c0));
    return sum;
  });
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
  return batch_gradient(model, ws, loss_spec, head, scratch, inputs, x, observed, targets,
                        gradient_chunk(model, inputs.cols()));
}

double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ResidualHead& head, HeadScratch& scratch,
                      const ConstMatRef& inputs, const ConstMatRef& x, const ConstMatRef& observed, const ConstMatRef& targets,
                      Index chunk) {
  const Index batch = inputs.cols();
  POSEMEND_CHECK(chunk >= 1 && batch >= 1 && x.cols() == batch && observed.cols() == batch && targets.cols() == batch,
                 "batch_gradient: slices of " + std::to_string(chunk) + " columns, inputs " + shape_of(inputs) + ", x " +
                        shape_of(x) + ", observed " + shape_of(observed) + ", targets " + shape_of(targets));
  const Index width = std::min(chunk, batch);
  scratch.y.resize(head.features, width);
  scratch.dy.resize(head.features, width);
  scratch.draw.resize(2 * head.features, width);
  return over_slices(chunk, targets, [&](Index c0, Index n, double sum) {
    const ConstMatRef in = inputs.middleCols(c0, n);
    const ConstMatRef obs = observed.middleCols(c0, n);
    auto y = scratch.y.leftCols(n);
    auto dy = scratch.dy.leftCols(n);
    auto draw = scratch.draw.leftCols(n);
    const ConstMatMap raw = forward(model, in, ws);
    forward(head, raw, x.middleCols(c0, n), obs, y);
    sum = loss_slice(loss_spec, y, targets.middleCols(c0, n), dy, batch, sum);
    MatMap none(nullptr, 0, 0);
    backward(head, raw, obs, dy, draw, none);
    backward(model, in, draw, ws, nullptr, grad_mode(c0));
    return sum;
  });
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
