// Models: a chain of layers built at run time from a plain ModelSpec, with ONE flat parameter
// buffer and ONE gradient buffer, and a const forward pass that writes into a caller-owned
// Workspace (so one model serves many threads and folds; give each its own Workspace).
//
// Built models map RAW features to RAW features:
//   [ZScore normalise (input stats)] -> body -> [ZScore denormalise (target stats)]
// so the loss is computed on RAW outputs against RAW targets (the paper's TensorFlow model does
// the same: MAE on raw features). To weight features as if the loss were computed on z-scored
// outputs, pass LossSpec::feature_weights = 1 / target std (MAE) or 1 / std^2 (MSE).
//
// Bodies:
//   simple: Dense(in -> W) + act, (blocks - 1) x [Dense(W -> W) + act], Dense(W -> out)
//   resnet: Dense(in -> W) + act, blocks x ResidualBlock(W, layers_per_block), Dense(W -> out)
//   tcn:    over `steps` time steps of inputs / steps channels each (nn/layers.h, temporal layers):
//           TemporalConv(channels -> W, kernel, dilation 1) + act,
//           blocks x TemporalBlock(W, layers_per_block convs of dilation 2^b, b = 0 .. blocks - 1),
//           TakeStep(the newest step), Dense(W -> out). Receptive field
//           1 + (kernel - 1) * (1 + layers_per_block * (2^blocks - 1)) steps: the newest step sees
//           the whole window when that is >= steps.
// The paper's network is resnet with width 1000, blocks 1, layers_per_block 1, relu.
//
// Determinism. Same seed + same data order + ONE thread gives bit-identical weights (tested).
// Our own loops never depend on the thread count: elementwise passes and the bias-gradient
// reductions over the batch are split by rows (each row summed by one thread in column order),
// Adam by fixed chunks, the loss is summed serially. The products (nn/gemm.cpp) do not depend on
// it either: on AVX-512 machines the project's kernel computes each output element in one thread
// in a fixed order, and small products (or other CPUs) use Eigen unthreaded. So the same seed
// gives the same bits with 1 or 2 threads (tested). Only a build without AVX-512, where large
// products fall back to Eigen's threaded GEMM, rounds differently with different thread counts.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nn/layers.h"
#include "nn/tensor.h"

namespace posemend::nn {

enum class ModelKind { simple, resnet, tcn };

struct ModelSpec {
  ModelKind kind = ModelKind::resnet;
  Index inputs = 112;                                 // features per input sample
  Index outputs = 112;                                // features per output sample
  Index width = 1000;                                 // hidden width
  Index blocks = 1;                                   // resnet: residual blocks (>= 0); simple: hidden dense layers (>= 1)
  Index layers_per_block = 1;                         // resnet: dense layers inside each block (>= 1); tcn: convs per block
  Index steps = 1;                                    // tcn: time steps of the input window (inputs = steps x channels)
  Index kernel = 3;                                   // tcn: taps of each causal convolution (1 .. 64)
  ActivationSpec activation{ActivationKind::relu};    // hidden activation everywhere
  Init init = Init::he;                               // weight initialisation
  std::uint64_t seed = 0;                             // initialisation seed
  bool zscore = true;                                 // z-score in, de-normalise out (identity until fitted)
};

// Throws CheckError (std::invalid_argument) naming the bad field.
void validate(const ModelSpec& spec);

struct Model {
  std::vector<Layer> layers;  // a chain: output_size(layers[i]) == input_size(layers[i + 1])
  Vector params;              // parameter_count(): every Dense's W (column-major) then b, in layer order
  Vector grads;               // parameter_count(): written by backward at the same offsets

  Index inputs() const;
  Index outputs() const;
  Index parameter_count() const { return params.size(); }
};

// Builds the model of `spec`, weights initialised from spec.seed (same seed, same weights).
Model build_model(const ModelSpec& spec);

// Builds a model from an explicit chain of layers: assigns every Dense its parameter offsets
// (the offsets already in `layers` are ignored), checks the chain's sizes and initialises the
// weights from `seed`. grads is filled with zeros.
Model assemble(std::vector<Layer> layers, Init init, std::uint64_t seed);

// Floor on the fitted standard deviation, ABSOLUTE, in the features' own units (metres for
// positions, unit-quaternion components for rotations): std_used = max(std, min_std). A
// constant feature therefore normalises to 0 instead of dividing by zero, and a constant target
// feature de-normalises to (nearly) its constant value.
struct ZScoreOptions {
  float min_std = 1e-4f;
};

// Fits the first layer (ZScore normalise) on inputs and the last (ZScore denormalise) on
// targets. inputs: model.inputs() x N, targets: model.outputs() x N. Requires a model built with
// zscore = true (checked).
void fit_zscore(Model& model, const ConstMatRef& inputs, const ConstMatRef& targets, const ZScoreOptions& options = {});

// Caller-owned activations and scratch for one forward/backward at a time. Buffers grow to the
// largest batch seen and are reused (no allocation while the batch does not grow).
class Workspace {
 public:
  Index batch() const { return batch_; }
  // Output of layer i of the last forward: output_size(layer i) x batch().
  ConstMatMap layer_output(const Model& model, std::size_t i) const;
  // Per-sample state layer i keeps for backward (a ResidualBlock's k dense outputs, each
  // width x batch, one after the other); empty for the other layers. For inspection and tests.
  ConstVecMap layer_inner(const Model& model, std::size_t i) const;
  // Scratch for dLoss/dOutput: outputs x batch (used by train_step; free for callers).
  MatMap loss_gradient(const Model& model);

 private:
  friend ConstMatMap forward(const Model&, const ConstMatRef&, Workspace&);
  friend void backward(const Model&, const ConstMatRef&, const ConstMatRef&, Workspace&, Eigen::Ref<Vector>,
                       Matrix*, ParamGrad);
  void prepare(const Model& model, Index batch);

  Index batch_ = 0;
  const void* model_ = nullptr;     // the model of the last forward, to catch mismatched backward
  std::vector<Vector> out_;         // per layer: output_size x batch
  std::vector<Vector> inner_;       // per layer: inner_floats(layer, batch)
  Vector scratch_;                  // max scratch_floats over layers
  Vector grad_[2];                  // max layer size x batch: ping-pong dL/d(activation)
  Vector loss_grad_;                // outputs x batch
};

// Runs the model on input (inputs() x batch, batch >= 1; checked) and returns a view of the
// output (outputs() x batch) inside ws, valid until the next forward with ws. Const: model is
// not modified; several threads may call it at once with different workspaces.
ConstMatMap forward(const Model& model, const ConstMatRef& input, Workspace& ws);

// Back-propagates dloss_doutput (outputs() x batch) through the forward pass stored in ws.
// Requires: ws was last used by forward(model, input, ws) with this same model, the same input
// and unchanged parameters (shapes and model identity are checked).
// Ensures: every entry of grads (size parameter_count()) is ASSIGNED dLoss/dparams
// (grad_mode assign), or dLoss/dparams is ADDED to it (grad_mode accumulate: the batch's
// columns passed in slices, see nn/layers.h ParamGrad); if d_input is given (inputs() x batch),
// dLoss/dinput is ACCUMULATED into it (+=). Computing d_input costs one extra product; it is
// skipped when d_input is null.
void backward(const Model& model, const ConstMatRef& input, const ConstMatRef& dloss_doutput, Workspace& ws,
              Eigen::Ref<Vector> grads, Matrix* d_input = nullptr, ParamGrad grad_mode = ParamGrad::assign);
// Same, into model.grads.
void backward(Model& model, const ConstMatRef& input, const ConstMatRef& dloss_doutput, Workspace& ws,
              Matrix* d_input = nullptr, ParamGrad grad_mode = ParamGrad::assign);

// Multiply-adds of one forward pass per sample: the weights of every Dense, and of every
// temporal conv times its steps. A training step
// (forward, dW and dX products) costs about 6 * weight_count() FLOP per sample.
Index weight_count(const Model& model);

}  // namespace posemend::nn
