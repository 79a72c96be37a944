// The closed set of layers: plain structs in one std::variant, with free forward/backward
// overloads of one uniform signature (so a model dispatches with std::visit).
//
// Parameters do not live in the layers: a layer stores offsets into the model's ONE flat
// parameter buffer (and, at the same offsets, its ONE gradient buffer). Copying a model
// therefore copies the layers and the buffers and the copy is self-consistent.
//
// Shapes: every activation is `features x batch`, column-major (see nn/tensor.h).
//
// The uniform layer contract (for every layer type L):
//   Index inner_floats(const L&, Index batch)    floats of per-sample state a workspace keeps
//                                                for the backward pass, beyond the output;
//   Index scratch_floats(const L&, Index batch)  floats of temporary storage backward needs;
//   forward(l, params, x, y, inner)
//     requires x: input_size x batch, y: output_size x batch (not aliasing x),
//              inner: inner_floats(l, batch) floats;
//     ensures  y (every entry) and inner are written; params unchanged.
//   backward(l, params, x, y, inner, dy, grads, dx, mode, scratch, grad_mode)
//     requires x, y, inner exactly as left by forward with the same params;
//              dy: dL/dy, output_size x batch;
//     ensures  the layer's parameter gradients are ASSIGNED into grads (grad_mode assign) or
//              ADDED to them (grad_mode accumulate: a batch passed in several column slices,
//              nn/train_step.h), at the layer's offsets; other entries untouched;
//              dx (input_size x batch) is ASSIGNED (mode assign), ACCUMULATED += (mode
//              accumulate) or not touched (mode skip; pass any view, e.g. an empty one);
//              dy is used as scratch: its content on return is unspecified.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include "nn/tensor.h"

namespace posemend::nn {

// ---------------------------------------------------------------------------------------------
// Activations

enum class ActivationKind { identity, relu, leaky_relu, elu };

// alpha: the negative-side slope of leaky ReLU (requires 0 <= alpha < 1) or the ELU scale
// (requires alpha > 0); ignored by identity and ReLU. Backward derives the derivative from the
// activation's OUTPUT (relu/leaky: y > 0; elu: y + alpha for y <= 0), which is why the leaky
// slope must be non-negative: then the sign of the output is the sign of the input.
inline constexpr double kDefaultActivationAlpha = 0.01;  // the configs' default (a double: configs print it)
struct ActivationSpec {
  ActivationKind kind = ActivationKind::relu;
  float alpha = static_cast<float>(kDefaultActivationAlpha);
};

std::string to_string(ActivationKind kind);
// Throws CheckError (std::invalid_argument) if alpha is out of range for the kind.
void validate(const ActivationSpec& spec);

// ---------------------------------------------------------------------------------------------
// Parameter initialisation (weights; biases start at zero). Both are the UNIFORM variants:
//   he:     U(-sqrt(6 / fan_in), +sqrt(6 / fan_in))            (Kaiming/He uniform, for ReLU)
//   glorot: U(-sqrt(6 / (fan_in + fan_out)), +...)             (Glorot/Xavier uniform, Keras' default)
// The random numbers come from std::mt19937_64 (whose sequence the standard fixes) with our own
// float conversion, so a seed gives the same weights with every standard library.
enum class Init { he, glorot };

// ---------------------------------------------------------------------------------------------
// Layers

// y = act(W x + b), bias and activation fused into one pass after the product.
struct Dense {
  Index inputs = 0;
  Index outputs = 0;
  ActivationSpec act{ActivationKind::identity, 0.0f};
  Index weight_offset = 0;  // W: outputs x inputs, column-major, at params[weight_offset]
  Index bias_offset = 0;    // b: outputs, at params[bias_offset]
  Index parameter_count() const { return outputs * inputs + outputs; }
};

// Views of a Dense's parameters inside a flat buffer (the model's params or grads).
inline MatMap weight_map(const Dense& d, float* buffer) { return MatMap(buffer + d.weight_offset, d.outputs, d.inputs); }
inline ConstMatMap weight_map(const Dense& d, const float* buffer) {
  return ConstMatMap(buffer + d.weight_offset, d.outputs, d.inputs);
}
inline VecMap bias_map(const Dense& d, float* buffer) { return VecMap(buffer + d.bias_offset, d.outputs); }
inline ConstVecMap bias_map(const Dense& d, const float* buffer) { return ConstVecMap(buffer + d.bias_offset, d.outputs); }

// y = act(x), a standalone activation (models built from a ModelSpec fuse theirs into Dense).
struct Activation {
  Index size = 0;
  ActivationSpec act;
};

// h_out = h + act(D_k(... act(D_1(h)))), every D_i a width x width Dense with the block's
// activation fused. Keeps the k dense outputs (width x batch each) for backward.
struct ResidualBlock {
  Index width = 0;
  std::vector<Dense> dense;  // k >= 1 layers, each width -> width, act == the block's activation
};

// Per-feature z-score, fitted on training data, stored in the model (not trainable, not in the
// parameter buffer).
//   normalise:   y = (x - mean) / std      (the model's first layer, input statistics)
//   denormalise: y = x * std + mean        (the model's last layer, target statistics)
// Invariant: std > 0 everywhere (fit_zscore floors it, see nn/model.h).
enum class ZScoreDirection { normalise, denormalise };
struct ZScore {
  ZScoreDirection direction = ZScoreDirection::normalise;
  Vector mean;  // features
  Vector std;   // features, > 0
};

// ---------------------------------------------------------------------------------------------
// Temporal layers (the temporal convolution network, nn/model.h ModelKind::tcn)
//
// A window of `steps` time steps travels as ONE column per sample: steps blocks of `channels`
// rows, oldest first (step t's channels at rows t * channels ...), the layout of the windowed
// network input (infer/formulation.h window_input). A contiguous `steps * C x batch` matrix is
// therefore also a `C x (steps * batch)` matrix whose column b * steps + t is step t of sample
// b: a convolution is one product over steps * batch columns.

// Causal dilated 1-D convolution over the window, the activation fused:
//   y[t] = act(b + sum_{i = 0}^{kernel - 1} W_i x[t - (kernel - 1 - i) * dilation]),
// with x[s] = 0 for s < 0 (the window's first steps see zero padding, never another sequence).
// W_i (out_channels x in_channels) is the column block i of `dense`'s weights: dense is
// (kernel * in_channels) -> out_channels and runs on the im2col matrix whose column (b, t) holds
// the kernel taps oldest first. Tap i is kernel index i of an ONNX Conv with left padding
// (kernel - 1) * dilation (W_onnx[o][c][i] = W(o, i * in_channels + c)).
// Keeps the im2col matrix (kernel * in_channels x steps * batch) for backward. Requires
// contiguous input, output and gradient matrices (outer stride = rows; checked).
struct TemporalConv {
  Index steps = 1;
  Index in_channels = 0;
  Index out_channels = 0;
  Index kernel = 1;
  Index dilation = 1;
  Dense dense;  // kernel * in_channels -> out_channels, with the activation
};

// A conv with its Dense sized for the im2col product (offsets assigned by assemble).
TemporalConv temporal_conv(Index steps, Index in_channels, Index out_channels, Index kernel, Index dilation,
                           ActivationSpec act);

// h_out = h + act(C_k(... act(C_1(h)))), every C_i a causal conv of channels -> channels over
// the same steps (each with its own dilation). Keeps each conv's output and im2col matrix.
struct TemporalBlock {
  Index steps = 1;
  Index channels = 0;
  std::vector<TemporalConv> conv;  // k >= 1
};

// y = x's block `step` (channels x batch) of a steps * channels window: the network's head reads
// the newest step, whose receptive field covers the window.
struct TakeStep {
  Index steps = 1;
  Index channels = 0;
  Index step = 0;  // 0 .. steps - 1
};

using Layer = std::variant<ZScore, Dense, Activation, ResidualBlock, TemporalConv, TemporalBlock, TakeStep>;

Index input_size(const Layer& layer);
Index output_size(const Layer& layer);
Index parameter_count(const Layer& layer);

// Fills the layer's weights (uniform, per `init`) and zeroes its bias, drawing from rng in
// column-major order of W. Layers without parameters draw nothing.
void initialise(const Layer& layer, Init init, std::mt19937_64& rng, float* params);

// Sets mean/std from data (features x N, N >= 1) in double: population std (divide by N),
// floored: std_used = max(std, min_std). Requires data.rows() == z.mean.size() or z empty.
void fit(ZScore& z, const ConstMatRef& data, float min_std);

// ---------------------------------------------------------------------------------------------
// Uniform forward/backward contract (see the top of this file).

enum class InputGrad { skip, assign, accumulate };
// What backward does with the parameter gradients: assign them, or add them to grads' content.
// Adding a slice's gradient after another's gives the same bits as one pass over both where the
// sums over the batch run in column order across the slice boundary: the bias sums always, and
// the weight-gradient products when the boundary is one of their inner-dimension blocks'
// (nn/gemm_avx512.h gemm_k_block).
enum class ParamGrad { assign, accumulate };

Index inner_floats(const ZScore&, Index batch);
Index inner_floats(const Dense&, Index batch);
Index inner_floats(const Activation&, Index batch);
Index inner_floats(const ResidualBlock& l, Index batch);  // k * width * batch
Index inner_floats(const TemporalConv& l, Index batch);    // kernel * in_channels * steps * batch
Index inner_floats(const TemporalBlock& l, Index batch);   // per conv: its output and its im2col
Index inner_floats(const TakeStep&, Index batch);
Index scratch_floats(const ZScore&, Index batch);
Index scratch_floats(const Dense&, Index batch);
Index scratch_floats(const Activation&, Index batch);
Index scratch_floats(const ResidualBlock& l, Index batch);  // 2 * width * batch
Index scratch_floats(const TemporalConv& l, Index batch);    // the im2col gradient
Index scratch_floats(const TemporalBlock& l, Index batch);   // 2 outputs + one conv's scratch
Index scratch_floats(const TakeStep&, Index batch);

void forward(const ZScore& l, const float* params, const ConstMatRef& x, MatRef y, float* inner);
void forward(const Dense& l, const float* params, const ConstMatRef& x, MatRef y, float* inner);
void forward(const Activation& l, const float* params, const ConstMatRef& x, MatRef y, float* inner);
void forward(const ResidualBlock& l, const float* params, const ConstMatRef& x, MatRef y, float* inner);
void forward(const TemporalConv& l, const float* params, const ConstMatRef& x, MatRef y, float* inner);
void forward(const TemporalBlock& l, const float* params, const ConstMatRef& x, MatRef y, float* inner);
void forward(const TakeStep& l, const float* params, const ConstMatRef& x, MatRef y, float* inner);

void backward(const ZScore& l, const float* params, const ConstMatRef& x, const ConstMatRef& y, const float* inner,
              MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch,
              ParamGrad grad_mode = ParamGrad::assign);
void backward(const Dense& l, const float* params, const ConstMatRef& x, const ConstMatRef& y, const float* inner,
              MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch,
              ParamGrad grad_mode = ParamGrad::assign);
void backward(const Activation& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch,
              ParamGrad grad_mode = ParamGrad::assign);
void backward(const ResidualBlock& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch,
              ParamGrad grad_mode = ParamGrad::assign);
void backward(const TemporalConv& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch,
              ParamGrad grad_mode = ParamGrad::assign);
void backward(const TemporalBlock& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch,
              ParamGrad grad_mode = ParamGrad::assign);
void backward(const TakeStep& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch,
              ParamGrad grad_mode = ParamGrad::assign);

}  // namespace posemend::nn
