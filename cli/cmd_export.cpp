// posemend export: a trained model file -> an ONNX model any ONNX runtime can run.
#include <cstdint>
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "infer/onnx_export.h"

namespace posemend::cli {

int run_export(int argc, char** argv) {
  const Args a(argc, argv, {"--model", "--onnx"}, {});
  if (a.help()) {
    std::fputs("usage: posemend export --model MODEL.h5 --onnx MODEL.onnx\n\n"
               "Writes the model's network as an ONNX model (IR version 8, opset 13), written atomically.\n"
               "  input  \"features\": float [N, 112], raw feature rows (posemend's feature layout; the\n"
               "                     z-score normalisation is inside the graph)\n"
               "  output \"denoised\": float [N, 112], raw denoised feature rows\n"
               "The pipeline the rows must be made with is in the model's metadata_props:\n"
               "feature_layout_version, joint_order, skeleton, fps, alignment, scale (and architecture).\n"
               "Encoding poses into rows and decoding the output (and any temporal filter) stay outside\n"
               "the ONNX model.\n",
               stdout);
    return 0;
  }
  if (!a.positional().empty()) throw UsageError("unexpected argument '" + a.positional().front() + "'");
  const std::string model = a.required("--model");
  const std::string onnx = a.required("--onnx");
  export_onnx(model, onnx);
  std::printf("onnx            %s (%ju bytes)\n", onnx.c_str(), static_cast<std::uintmax_t>(std::filesystem::file_size(onnx)));
  return 0;
}

}  // namespace posemend::cli
