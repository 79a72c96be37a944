// Exporting a trained denoiser as an ONNX model, so that any ONNX runtime can run the network
// without posemend. The protobuf is written by hand (a minimal wire-format encoder), so the
// export needs no protobuf or ONNX library.
//
// The ONNX model (IR version 8, default-domain opset 13):
//   input  "features": float [N, I]    (N symbolic): one network input row per sample. For the
//                                       paper's network I = 112, raw feature rows (the layout of
//                                       mocap/kinect17.h, feature layout version); for other
//                                       formulations I = K x B, the window's K frame blocks,
//                                       oldest first, B = 112 features (+ 16 visibility flags
//                                       for a residual model), as window_input builds them
//                                       (infer/formulation.h; the C ABI's posemend.h documents it)
//   output "denoised": float [N, 112]  the estimated features of each row's current frame
//   graph: the model's layer chain, in order:
//     ZScore normalise    -> Sub(mean), Div(std)
//     Dense (+ act)       -> Gemm(X, W, b) (+ Relu | LeakyRelu(alpha) | Elu(alpha))
//     ResidualBlock       -> its Dense layers as above, then Add(block input, last output)
//     Activation          -> Relu | LeakyRelu | Elu (nothing for identity)
//     temporal layers (a tcn): the row is first Reshape'd to [N, K, C] and Transpose'd to
//     [N, C, K]; TemporalConv -> Conv(kernel_shape k, dilations d, pads [(k - 1) d, 0]: causal)
//     (+ act); TemporalBlock -> its convs, then Add(block input, last output); TakeStep ->
//     Gather(axis 2, the step) back to [N, C]
//     ZScore denormalise  -> Mul(std), Add(mean)
//   then, for a residual model, the head (nn/residual_head.h) on the chain's 224 outputs, with
//   x and the visibility sliced from the input row's current block (Slice, GreaterOrEqual, Cast,
//   MatMul by the constant 16 x 112 "what an occluded joint hides" matrix, Relu, Tanh), so the
//   output is the estimate, as Denoiser::run_features gives it.
//   Weights are initializers (float raw_data, little-endian). Our W is outputs x inputs
//   column-major, which is byte for byte the row-major [inputs, outputs] matrix Gemm wants as
//   B for rows-as-samples input, so Gemm runs with transB = 0 and W is written unchanged.
//   metadata_props: feature_layout_version, joint_order, skeleton, fps, alignment, scale (from
//   the model's pipeline JSON; the first three fall back to this build's constants, which the
//   loader has checked match the file's feature layout), architecture (the model JSON) and
//   formulation (kind, bound, occluded_bound, window, lookahead: what builds the input rows).
//   JSON strings are written without quotes, other values as compact JSON.
#pragma once

#include <string>

#include "infer/model_file.h"

namespace posemend {

inline constexpr long kOnnxIrVersion = 8;
inline constexpr long kOnnxOpsetVersion = 13;

// The serialised ONNX ModelProto of `model`. Requires model.model to be a valid chain (as
// load_model and build_model give); throws std::invalid_argument if a layer's sizes do not fit.
std::string onnx_model_bytes(const ModelFile& model);

// Writes onnx_model_bytes(model) to `path` atomically (temporary file in the same folder,
// renamed). Throws InputError naming `path` if it cannot be written; never leaves a half file.
void write_onnx(const ModelFile& model, const std::string& path);

// load_model(model_path) then write_onnx. Throws InputError naming the file that failed.
void export_onnx(const std::string& model_path, const std::string& onnx_path);

}  // namespace posemend
