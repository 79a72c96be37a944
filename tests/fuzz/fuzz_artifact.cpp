// The deployment artifact's reader (infer/artifact.h parse_artifact): the preamble, the JSON
// header and the tensors, as libposemend reads them. An accepted input must write back and read
// back to the same model (artifact_bytes, then parse_artifact again).
//
// Seeds are made at fuzz time, not kept in git: with POSEMEND_FUZZ_WRITE_SEEDS=DIR the target
// writes small artifacts (simple and ResNet, fp32 and fp16, a windowed residual model) into DIR
// and exits; scripts/fuzz.sh does that before it fuzzes.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz/fuzz_common.h"
#include "infer/artifact.h"

namespace {

using namespace posemend;

ModelFile seed_model(nn::ModelKind kind, int width, bool windowed) {
  ModelFile m;
  if (windowed) {
    m.formulation.kind = Formulation::Kind::kResidual;
    m.formulation.window = 2;
  }
  m.spec.kind = kind;
  m.spec.width = width;
  m.spec.blocks = 1;
  m.spec.layers_per_block = 1;
  m.spec.zscore = !windowed;
  m.spec.inputs = m.formulation.inputs();
  m.spec.outputs = m.formulation.outputs();
  m.model = nn::build_model(m.spec);
  m.pipeline = {{"skeleton", "kinect17"}, {"alignment", "full"}, {"scale", "first-frame"}, {"fps", 30.0}};
  m.training = {{"git_revision", "fuzz-seed"}};
  return m;
}

void write_seeds(const std::string& dir) {
  int n = 0;
  auto write = [&](const ModelFile& m, ArtifactPrecision p) {
    const std::string bytes = artifact_bytes(m, p);
    const std::string path = dir + "/seed" + std::to_string(n++) + ".pmd";
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fclose(f) != 0) std::abort();
  };
  write(seed_model(nn::ModelKind::simple, 2, false), ArtifactPrecision::kFp32);
  write(seed_model(nn::ModelKind::resnet, 3, false), ArtifactPrecision::kFp16);
  write(seed_model(nn::ModelKind::resnet, 2, true), ArtifactPrecision::kFp32);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("POSEMEND_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes = fuzz::as_text(data, size);
  // The header is JSON: keep nlohmann's recursive parser within the harness's depth.
  if (fuzz::json_nesting_depth(bytes) > fuzz::kMaxJsonDepth) return 0;
  fuzz::rejecting_input_errors([&] {
    const Artifact a = parse_artifact(bytes, "fuzz.pmd");
    fuzz::require(a.model.model.parameter_count() == a.model.model.params.size(), "parameters fit the architecture");
    const Artifact b = parse_artifact(artifact_bytes(a.model, a.precision, "fuzz.pmd"), "again.pmd");
    fuzz::require(b.model.model.params == a.model.model.params, "an accepted artifact writes back and reads back the same");
  });
  return 0;
}
