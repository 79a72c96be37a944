// posemend export: a trained model file -> the deployment artifact libposemend opens
// (infer/artifact.h), or an ONNX model any ONNX runtime can run (infer/onnx_export.h).
#include <cstdint>
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "infer/artifact.h"
#include "infer/onnx_export.h"

namespace posemend::cli {

namespace {

constexpr const char* kExportHelp =
    "usage: posemend export MODEL.h5 --out FILE [--format artifact|onnx] [--precision fp32|fp16]\n"
    "       (--model MODEL.h5 in place of the first argument; the old form --onnx FILE is --out FILE --format onnx)\n\n"
    "Writes the model, atomically, in one of two forms; the format is --format, or else the\n"
    "extension of FILE (.pmd: artifact, .onnx: onnx):\n"
    "  artifact  the deployment artifact (README \"Deployment artifact\"): the one model file\n"
    "            libposemend, the C# binding and the Unity package open (they read no HDF5).\n"
    "            --precision fp16 stores the weights as IEEE half floats (half the size; the\n"
    "            runtime computes in fp32 on the widened values); default fp32 (bit for bit)\n"
    "  onnx      the network as an ONNX model (IR version 8, opset 13):\n"
    "            input  \"features\": float [N, I], one network input row per sample (the z-score\n"
    "                               normalisation is inside the graph): for the paper's network\n"
    "                               I = 112 raw features; for a windowed or residual model (the live\n"
    "                               model of configs/sensor.json) I = K x (112 features, + 16\n"
    "                               visibility flags if residual), the window's frames oldest first\n"
    "            output \"denoised\": float [N, 112], the denoised features of each row's frame (a\n"
    "                               residual model's head is inside the graph: the estimate, not\n"
    "                               corrections)\n"
    "            The pipeline the rows must be made with is in the model's metadata_props:\n"
    "            feature_layout_version, joint_order, skeleton, fps, alignment, scale, formulation\n"
    "            (and architecture). Encoding poses into rows (for a residual model, occluded\n"
    "            features held at their last observed value) and decoding the output (and any\n"
    "            temporal filter) stay outside the ONNX model.\n";

// What export writes: the deployment artifact (.pmd) or an ONNX model.
enum class ExportFormat { kArtifact, kOnnx };
constexpr EnumNames<ExportFormat, 2> kExportFormatNames{"format", {"artifact", "onnx"}};

ExportFormat export_format(const Args& a, const std::string& out) {
  if (a.has("--format")) {
    try {
      return kExportFormatNames.parse(a.get("--format"));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--format: ") + e.what());
    }
  }
  const std::string ext = lower_extension(out);
  if (ext == ".pmd") return ExportFormat::kArtifact;
  if (ext == ".onnx") return ExportFormat::kOnnx;
  throw UsageError("cannot tell the output format from '" + out + "'; give --format artifact|onnx or a .pmd or .onnx name");
}

std::string model_argument(const Args& a) {
  if (a.positional().size() > 1) throw UsageError("unexpected argument '" + a.positional()[1] + "'");
  if (a.has("--model") && !a.positional().empty())
    throw UsageError("two models: '" + a.positional().front() + "' and --model " + a.get("--model") + "; give one");
  if (!a.positional().empty()) return a.positional().front();
  if (!a.has("--model")) throw UsageError("no model, expected posemend export MODEL.h5 --out FILE");
  return a.get("--model");
}

}  // namespace

int run_export(int argc, char** argv) {
  const Args a(argc, argv, {"--model", "--out", "--format", "--precision", "--onnx"}, {});
  if (a.help()) {
    std::fputs(kExportHelp, stdout);
    return 0;
  }
  // Usage first, so that a wrong command line never reads a model.
  const std::string model = model_argument(a);
  if (a.has("--onnx") && (a.has("--out") || a.has("--format")))
    throw UsageError("--onnx FILE is the old form of --out FILE --format onnx; give one of them");
  const std::string out = a.has("--onnx") ? a.get("--onnx") : a.required("--out");
  const ExportFormat format = a.has("--onnx") ? ExportFormat::kOnnx : export_format(a, out);
  if (a.has("--precision") && format != ExportFormat::kArtifact) throw UsageError("--precision is the artifact's (--format artifact or a .pmd name)");
  ArtifactPrecision precision = ArtifactPrecision::kFp32;
  if (a.has("--precision")) {
    const auto p = kArtifactPrecisionNames.find(a.get("--precision"));
    if (!p) throw UsageError("--precision: unknown precision '" + a.get("--precision") + "', expected " + kArtifactPrecisionNames.alternatives());
    precision = *p;
  }
  if (!std::filesystem::exists(model)) throw InputError({model, 0, 0}, "model file not found");
  if (format == ExportFormat::kOnnx) {
    export_onnx(model, out);
  } else {
    write_artifact(out, load_model(model), precision, model);
  }
  std::printf("%-15s %s (%ju bytes)\n", std::string(kExportFormatNames.name(format)).c_str(), out.c_str(),
              static_cast<std::uintmax_t>(std::filesystem::file_size(out)));
  return 0;
}

}  // namespace posemend::cli
