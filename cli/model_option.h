// The --model option of `denoise` and `stream`: the file given, or the default model
// (infer/default_model.h: $POSEMEND_MODEL, the installed copy, the source tree's) when omitted;
// and their --precision (the network's weights, infer/denoiser.h WeightPrecision; evaluate has it too).
#pragma once

#include <cstdio>
#include <string>

#include <stdexcept>

#include "cli/commands.h"
#include "infer/default_model.h"
#include "infer/denoiser.h"

namespace posemend::cli {

// The help lines of --model, naming the default model's file.
inline constexpr const char* kModelOptionHelp =
    "  --model FILE          the trained model (posemend train's model.h5, or export's .pmd); omitted: the\n"
    "                        default model, live.pmd (the live model of configs/sensor.json that ships in\n"
    "                        models/, see its MODEL_CARD.md): $POSEMEND_MODEL if set, else the\n"
    "                        installed share/posemend/live.pmd, else the source tree's models/live.pmd\n";

// The model file to load; when --model is omitted, the default model's, said on stderr (stdout
// may carry the command's output) as "posemend COMMAND: no --model: the default model PATH (ORIGIN)".
inline std::string model_path_from_args(const Args& a, const char* command) {
  if (a.has("--model")) return a.get("--model");
  const DefaultModel m = default_model();
  std::fprintf(stderr, "posemend %s: no --model: the default model %s (%s)\n", command, m.path.c_str(), m.origin.c_str());
  return m.path;
}

// --precision (default fp32); a bad name is a UsageError naming the option.
inline WeightPrecision precision_from_args(const Args& a) {
  try {
    return parse_weight_precision(a.get("--precision", "fp32"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--precision: ") + e.what());
  }
}

}  // namespace posemend::cli
