// One training step (forward, loss on raw outputs, backward, optimiser update) and evaluation,
// composed from nn/model.h, nn/loss.h and nn/optim.h. No allocation while the batch does not grow.
#pragma once

#include "nn/loss.h"
#include "nn/model.h"
#include "nn/optim.h"
#include "nn/residual_head.h"

namespace posemend::nn {

// inputs: model.inputs() x batch, targets: model.outputs() x batch (raw features). Returns the
// loss BEFORE the update. Writes model.grads, then updates model.params with lr.
double train_step(Model& model, Workspace& ws, Optimizer& optimizer, const LossSpec& loss_spec,
                  const ConstMatRef& inputs, const ConstMatRef& targets, float lr);

// train_step without the update: the loss, with its gradient in model.grads (a data-parallel
// caller sums the gradients of several batch slices, then steps once).
double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs, const ConstMatRef& targets);

// The loss of the model on (inputs, targets), processed in chunks of at most max_batch
// columns; the mean over all entries, like loss().
double evaluate(const Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs,
                const ConstMatRef& targets, Index max_batch = 4096);

// The chain followed by the residual head (nn/residual_head.h): inputs (model.inputs() x batch)
// through the model to raw (model.outputs() = 2F rows), the head with x and observed (F x batch)
// to the estimate, the loss against targets (F x batch, raw features). Buffers for the head live
// in HeadScratch (grown, then reused). Returns the loss BEFORE the update.
struct HeadScratch {
  Matrix y, dy, draw;
};
double train_step(Model& model, Workspace& ws, Optimizer& optimizer, const LossSpec& loss_spec, const ResidualHead& head,
                  HeadScratch& scratch, const ConstMatRef& inputs, const ConstMatRef& x, const ConstMatRef& observed,
                  const ConstMatRef& targets, float lr);
double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ResidualHead& head, HeadScratch& scratch,
                      const ConstMatRef& inputs, const ConstMatRef& x, const ConstMatRef& observed, const ConstMatRef& targets);

// The model and head's estimate for inputs (chunks of at most max_batch columns) into y (F x N).
void predict(const Model& model, Workspace& ws, const ResidualHead& head, const ConstMatRef& inputs, const ConstMatRef& x,
             const ConstMatRef& observed, MatRef y, Index max_batch = 4096);

}  // namespace posemend::nn
