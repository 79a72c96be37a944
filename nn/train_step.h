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
//
// A large batch runs forward and backward in column slices of gradient_chunk(model, batch)
// columns, the parameter gradients added slice after slice (nn/layers.h ParamGrad), so that the
// activations of one slice stay in cache between its forward and backward passes. The result is
// the one-pass result to the bit: the slices end on the weight-gradient products' K blocks, the
// bias sums and the loss continue in column order. `chunk` (>= 1) forces a slice width (the
// bits then match the one pass only where the rule above holds: tests).
double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs, const ConstMatRef& targets);
double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ConstMatRef& inputs, const ConstMatRef& targets,
                      Index chunk);

// The slice width batch_gradient uses for this model and batch on the calling thread: batch (one
// pass) unless the products are bf16 (nn/precision.h) on the own kernel, every layer's weight
// gradient sums over the batch columns alone (Dense, ResidualBlock; not the temporal layers, whose
// products sum over steps x batch), and one K block of the weight-gradient product over `batch`
// (nn/gemm_avx512.h gemm_k_block) has at least kGradientChunkPerThread columns per thread of nn's
// pool; then that K block. Measured on Zen 5 (README "Batch 1024 in slices"): the paper network
// at batch 1024, one thread, bf16, 4.6% faster in slices of 512 (bench_train_vs_torch); on two
// threads slices of 512 were 5% slower, and fp32 (K blocks of at most 384) gained nothing.
inline constexpr Index kGradientChunkPerThread = 512;
Index gradient_chunk(const Model& model, Index batch);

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
double batch_gradient(Model& model, Workspace& ws, const LossSpec& loss_spec, const ResidualHead& head, HeadScratch& scratch,
                      const ConstMatRef& inputs, const ConstMatRef& x, const ConstMatRef& observed, const ConstMatRef& targets,
                      Index chunk);

// The model and head's estimate for inputs (chunks of at most max_batch columns) into y (F x N).
void predict(const Model& model, Workspace& ws, const ResidualHead& head, const ConstMatRef& inputs, const ConstMatRef& x,
             const ConstMatRef& observed, MatRef y, Index max_batch = 4096);

}  // namespace posemend::nn
