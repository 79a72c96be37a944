// The deployment artifact ("posemend model artifact", .pmd): everything a Denoiser needs in one
// small binary file that the runtime reads without HDF5 (posemend_runtime, libposemend).
// `posemend export MODEL.h5 --out MODEL.pmd` writes it; README "Deployment artifact" documents
// it for other readers. Version 1, little-endian throughout:
//
//   offset  size  content
//   0       8     magic 89 50 4D 44 0D 0A 1A 0A ("\x89PMD\r\n\x1a\n", the shape of PNG's and
//                 HDF5's: a text-mode transfer or a 7-bit channel breaks it visibly)
//   8       4     uint32: format version (1)
//   12      4     uint32: H, bytes of the JSON header
//   16      H     the JSON header (UTF-8), padded with spaces so that 16 + H is a multiple of 8
//   16 + H  ...   the tensors the header lists, in its order, back to back: count values each,
//                 fp32 (IEEE binary32) or fp16 (IEEE binary16); the file ends after the last one
//
// The header is one object with exactly these keys:
//   format "posemend-model-artifact"; feature_layout_version (this build's, 1);
//   architecture (nn::ModelSpec, as a config's model section); formulation (infer/formulation.h);
//   pipeline (skeleton, joint_order, feature_layout_version, alignment, scale, fps: as the HDF5
//   file's pipeline attribute); filter (the exporting build's filter defaults: kind, sg_window,
//   sg_order, one_euro; informational: the filter a caller runs when it names none is the
//   model's own, formulation/filter, Formulation::filter); git_revision (the
//   revision the model was trained with); precision "fp32" | "fp16" (of params);
//   tensors: [{"name", "dtype", "count"}], the slots of infer/model_file.h model_array_slots in
//   order: "params" of dtype `precision`, then the four z-score vectors (fp32 always).
//
// The reader checks everything before a Denoiser could compute garbage: magic, version, the
// header's length against the file, the JSON (unknown keys refused, every value type- and
// range-checked), each tensor's name, dtype and count against the architecture, the file's size
// against the tensors, and every value finite (standard deviations > 0). Errors name the file
// and the byte offset (`m.pmd: error: byte 8: format version 2 ...`) or the JSON path
// (`m.pmd (header): error: /architecture/width: ...`).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "infer/model_file.h"
#include "mocap/filter_settings.h"

namespace posemend {

inline constexpr char kArtifactMagic[9] = "\x89PMD\r\n\x1a\n";  // 8 bytes and the terminator
inline constexpr std::uint32_t kArtifactVersion = 1;
inline constexpr std::size_t kArtifactPreambleBytes = 16;
inline constexpr std::uint32_t kArtifactMaxHeaderBytes = 1u << 24;  // 16 MiB: refused beyond

// The weights' storage in the artifact. fp16 halves the file; the runtime widens the values to
// fp32 on load (fp32 arithmetic, as infer/half_model.h: relative rounding 2^-11 per weight).
enum class ArtifactPrecision { kFp32, kFp16 };
inline constexpr EnumNames<ArtifactPrecision, 2> kArtifactPrecisionNames{"precision", {"fp32", "fp16"}};

// What a file starts with (the first 8 bytes).
enum class ModelFileFormat { kArtifact, kHdf5, kUnknown };
// kUnknown also for a file that cannot be opened (the reader that is tried then says why).
ModelFileFormat model_file_format(const std::string& path);
ModelFileFormat model_file_format_of(std::string_view first_bytes);

// The artifact's bytes for `m` (a valid model, as load_model gives). Throws InputError naming
// `source` if a weight does not fit fp16 (|w| > 65504) when `precision` is fp16.
std::string artifact_bytes(const ModelFile& m, ArtifactPrecision precision, const std::string& source = "model");
// artifact_bytes written atomically (core/text.h write_file_atomically); `source` names the
// model in errors (default: `path`).
void write_artifact(const std::string& path, const ModelFile& m, ArtifactPrecision precision, const std::string& source = "");

// An artifact's content, with what the ModelFile does not hold.
struct Artifact {
  ModelFile model;  // training = {"git_revision": ...}; no metrics
  ArtifactPrecision precision = ArtifactPrecision::kFp32;
  FilterSettings filter;
};
// Parses and checks `bytes` (see above); `source` names the file in errors.
Artifact parse_artifact(std::string_view bytes, const std::string& source);
// Reads `path` (at most the header's announced size plus the preamble is trusted: the file's
// size is checked first). An HDF5 model file is refused with the command that converts it.
Artifact read_artifact_file(const std::string& path);
inline ModelFile read_artifact(const std::string& path) { return read_artifact_file(path).model; }

}  // namespace posemend
