#include "infer/artifact.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/error.h"
#include "core/text.h"
#include "infer/build_info.h"
#include "infer/half_model.h"
#include "infer/settings_json.h"
#include "mocap/kinect17.h"

namespace posemend {

namespace {

constexpr std::string_view kFormatName = "posemend-model-artifact";
constexpr std::string_view kHdf5Signature("\x89HDF\r\n\x1a\n", 8);
const std::vector<std::string> kHeaderKeys{"format",   "feature_layout_version", "architecture", "formulation", "pipeline",
                                           "filter",   "git_revision",           "precision",    "tensors"};

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}
void put_u16(std::string& out, std::uint16_t v) {
  out.push_back(static_cast<char>(v & 0xffu));
  out.push_back(static_cast<char>(v >> 8));
}
std::uint32_t get_u32(std::string_view b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)]);
  return v;
}
std::uint16_t get_u16(std::string_view b, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) | (static_cast<unsigned char>(b[at + 1]) << 8));
}

std::size_t element_bytes(ArtifactPrecision p) { return p == ArtifactPrecision::kFp16 ? 2 : 4; }

[[noreturn]] void fail_at(const std::string& source, std::size_t offset, const std::string& what) {
  throw InputError({source, 0, 0}, "byte " + std::to_string(offset) + ": " + what);
}

// The revision the model was trained with, as save_model records it.
std::string training_revision(const ModelFile& m) {
  if (m.training.is_object() && m.training.contains("git_revision") && m.training.at("git_revision").is_string())
    return m.training.at("git_revision").get<std::string>();
  return std::string(build_git_revision());
}

// The command that turns an HDF5 model file `path` into an artifact beside it.
std::string export_hint(const std::string& path) {
  std::filesystem::path out(path);
  out.replace_extension(".pmd");
  return "posemend export " + path + " --out " + out.string();
}

// The magic, version and header length; returns H.
std::uint32_t check_preamble(std::string_view b, const std::string& source) {
  const std::string_view magic(kArtifactMagic, 8);
  if (b.empty()) fail_at(source, 0, "the file is empty, expected a posemend model artifact (magic bytes 89 50 4D 44 0D 0A 1A 0A)");
  if (b.size() < 8 && magic.substr(0, b.size()) == b)
    fail_at(source, b.size(), "the file ends inside the 16-byte preamble (magic, version, header length)");
  if (b.substr(0, 8) != magic) {
    if (b.substr(0, 8) == kHdf5Signature)
      fail_at(source, 0, "an HDF5 model file, not a deployment artifact; the runtime (libposemend) reads no HDF5: export it first: " +
                             export_hint(source));
    std::string seen;
    for (std::size_t i = 0; i < std::min<std::size_t>(b.size(), 8); ++i) seen += strprintf("%s%02X", i ? " " : "", static_cast<unsigned char>(b[i]));
    fail_at(source, 0, "not a posemend model artifact: the file starts with [" + seen + "], expected the magic bytes 89 50 4D 44 0D 0A 1A 0A");
  }
  if (b.size() < kArtifactPreambleBytes)
    fail_at(source, b.size(), "the file ends inside the 16-byte preamble (magic, version, header length)");
  if (const std::uint32_t v = get_u32(b, 8); v != kArtifactVersion)
    fail_at(source, 8, "format version " + std::to_string(v) + " is not supported; this build reads version " + std::to_string(kArtifactVersion));
  const std::uint32_t h = get_u32(b, 12);
  if (h > kArtifactMaxHeaderBytes)
    fail_at(source, 12, "header length " + std::to_string(h) + " exceeds the limit of " + std::to_string(kArtifactMaxHeaderBytes) + " bytes");
  if (kArtifactPreambleBytes + h > b.size())
    fail_at(source, 12, "header length " + std::to_string(h) + " runs past the end of the file (" + std::to_string(b.size()) + " bytes)");
  return h;
}

// The header's content, checked, and the tensor table against the architecture.
struct Header {
  Artifact artifact;  // everything but the arrays
  std::vector<ModelArraySlot> slots;
  std::vector<ArtifactPrecision> dtypes;
};

void read_tensor_table(ConfigNode& root, const std::string& source, Header& h) {
  const nlohmann::json& tensors = root.array("tensors", "the tensors after the header, in order");
  h.slots = model_array_slots(h.artifact.model.spec);
  if (tensors.size() != h.slots.size()) {
    std::string names;
    for (const auto& s : h.slots) names += (names.empty() ? "" : ", ") + s.name;
    root.fail("tensors", std::to_string(tensors.size()) + " entries, the architecture needs " + std::to_string(h.slots.size()) + " (" + names + ")");
  }
  for (std::size_t i = 0; i < h.slots.size(); ++i) {
    const std::string path = root.path_of("tensors") + "/" + std::to_string(i);
    if (!tensors[i].is_object()) throw InputError({source, 0, 0}, path + ": expected an object, got " + printable(tensors[i].dump(), 80));
    ConfigNode t(&tensors[i], source, path, nullptr);
    const ModelArraySlot& slot = h.slots[i];
    if (const std::string name = t.string("name", "", "tensor name"); name != slot.name)
      t.fail("name", "\"" + printable(name, 80) + "\", expected \"" + slot.name + "\" (the tensors' order is fixed)");
    const ArtifactPrecision want = i == 0 ? h.artifact.precision : ArtifactPrecision::kFp32;
    const ArtifactPrecision dtype = read_enum(t, "dtype", want, kArtifactPrecisionNames, "element type");
    if (!t.has("dtype") || dtype != want)
      t.fail("dtype", "expected \"" + std::string(kArtifactPrecisionNames.name(want)) + "\"" + (i == 0 ? " (the header's precision)" : ""));
    if (const double count = t.number("count", -1, "values", 0, 1e18); count != slot.count)
      t.fail("count", strprintf("%.0f values, %s %.0f", count, slot.expected, slot.count));
    t.finish();
    h.dtypes.push_back(dtype);
  }
}

Header read_header(std::string_view text, const std::string& source) {
  const nlohmann::json header = parse_json_text(text, source);
  if (!header.is_object()) throw InputError({source, 0, 0}, "/: expected an object, got " + printable(header.dump(), 80));
  ConfigNode root(&header, source, "", nullptr);
  for (const std::string& key : kHeaderKeys)
    if (!root.has(key)) root.fail(key, "missing; a version-1 header has every one of its keys");
  Header h;
  ModelFile& m = h.artifact.model;
  if (root.string("format", "", "format name") != kFormatName) root.fail("format", "expected \"" + std::string(kFormatName) + "\"");
  root.integer("feature_layout_version", kFeatureLayoutVersion, "feature layout version", kFeatureLayoutVersion, kFeatureLayoutVersion);
  read_network_sections(root, "architecture", m.spec, m.formulation);
  root.child("pipeline");  // marks the key read and checks it is an object
  m.pipeline = header.at("pipeline");
  read_model_pipeline(m.pipeline, source, root.path_of("pipeline"));
  ConfigNode filter = root.child("filter");
  h.artifact.filter = read_filter_settings(filter);
  filter.finish();
  m.training = {{"git_revision", root.string("git_revision", "", "git revision the model was trained with")}};
  h.artifact.precision = read_enum(root, "precision", ArtifactPrecision::kFp32, kArtifactPrecisionNames, "precision of params");
  read_tensor_table(root, source, h);
  root.finish();
  return h;
}

// The arrays after the header at `offset`: the file's size against the table first (nothing is
// allocated for counts the file cannot hold), then each value.
std::vector<std::vector<float>> read_tensors(std::string_view b, std::size_t offset, const Header& h, const std::string& source) {
  std::size_t end = offset;
  for (std::size_t i = 0; i < h.slots.size(); ++i) {
    const double bytes = h.slots[i].count * static_cast<double>(element_bytes(h.dtypes[i]));
    if (static_cast<double>(end) + bytes > static_cast<double>(b.size()))
      fail_at(source, b.size(), "the file ends inside tensor '" + h.slots[i].name + "' (" + strprintf("%.0f", bytes) + " bytes from byte " +
                                    std::to_string(end) + ", as the header says)");
    end += static_cast<std::size_t>(bytes);
  }
  if (end != b.size()) fail_at(source, end, std::to_string(b.size() - end) + " bytes after the last tensor, expected the file to end here");
  std::vector<std::vector<float>> arrays;
  for (std::size_t i = 0; i < h.slots.size(); ++i) {
    const ModelArraySlot& slot = h.slots[i];
    const std::size_t n = static_cast<std::size_t>(slot.count), size = element_bytes(h.dtypes[i]);
    std::vector<float>& v = arrays.emplace_back(n);
    for (std::size_t k = 0; k < n; ++k, offset += size) {
      v[k] = size == 2 ? fp16_to_float(get_u16(b, offset)) : std::bit_cast<float>(get_u32(b, offset));
      if (!std::isfinite(v[k]) || (slot.positive && !(v[k] > 0)))
        fail_at(source, offset, "tensor '" + slot.name + "' value " + std::to_string(k) + " is " + strprintf("%g", static_cast<double>(v[k])) +
                                    (slot.positive ? ", expected a finite number > 0" : ", expected a finite number"));
    }
  }
  return arrays;
}

}  // namespace

ModelFileFormat model_file_format_of(std::string_view first) {
  if (first.substr(0, 8) == std::string_view(kArtifactMagic, 8)) return ModelFileFormat::kArtifact;
  if (first.substr(0, 8) == kHdf5Signature) return ModelFileFormat::kHdf5;
  return ModelFileFormat::kUnknown;
}

ModelFileFormat model_file_format(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return ModelFileFormat::kUnknown;
  char first[8] = {};
  const std::size_t n = std::fread(first, 1, sizeof first, f);
  std::fclose(f);
  return model_file_format_of(std::string_view(first, n));
}

std::string artifact_bytes(const ModelFile& m, ArtifactPrecision precision, const std::string& source) {
  const std::vector<ModelArraySlot> slots = model_array_slots(m.spec);
  const std::vector<std::vector<float>> arrays = model_arrays(m);
  POSEMEND_CHECK(arrays.size() == slots.size(), "a model's arrays are its spec's slots");
  nlohmann::json tensors = nlohmann::json::array();
  for (std::size_t i = 0; i < slots.size(); ++i)
    tensors.push_back({{"name", slots[i].name},
                       {"dtype", std::string(kArtifactPrecisionNames.name(i == 0 ? precision : ArtifactPrecision::kFp32))},
                       {"count", arrays[i].size()}});
  const nlohmann::json header = {{"format", kFormatName},
                                 {"feature_layout_version", kFeatureLayoutVersion},
                                 {"architecture", model_spec_to_json(m.spec)},
                                 {"formulation", formulation_to_json(m.formulation)},
                                 {"pipeline", model_pipeline_to_json(read_model_pipeline(m.pipeline, source + " (pipeline)"))},
                                 {"filter", filter_settings_to_json(FilterSettings{})},
                                 {"git_revision", training_revision(m)},
                                 {"precision", std::string(kArtifactPrecisionNames.name(precision))},
                                 {"tensors", tensors}};
  std::string text = header.dump();
  while ((kArtifactPreambleBytes + text.size()) % 8 != 0) text.push_back(' ');
  std::string out(kArtifactMagic, 8);
  put_u32(out, kArtifactVersion);
  put_u32(out, static_cast<std::uint32_t>(text.size()));
  out += text;
  for (std::size_t i = 0; i < arrays.size(); ++i)
    for (std::size_t k = 0; k < arrays[i].size(); ++k) {
      const float v = arrays[i][k];
      if (i != 0 || precision == ArtifactPrecision::kFp32) {
        put_u32(out, std::bit_cast<std::uint32_t>(v));
        continue;
      }
      const std::uint16_t half = float_to_fp16(v);
      if (!std::isfinite(fp16_to_float(half)))
        throw InputError({source, 0, 0}, "params value " + std::to_string(k) + " is " + strprintf("%g", static_cast<double>(v)) +
                                             ", beyond fp16's range (65504): export with --precision fp32");
      put_u16(out, half);
    }
  return out;
}

void write_artifact(const std::string& path, const ModelFile& m, ArtifactPrecision precision, const std::string& source) {
  write_file_atomically(path, artifact_bytes(m, precision, source.empty() ? path : source));
}

Artifact parse_artifact(std::string_view b, const std::string& source) {
  const std::uint32_t h = check_preamble(b, source);
  Header header = read_header(b.substr(kArtifactPreambleBytes, h), source + " (header)");
  const auto arrays = read_tensors(b, kArtifactPreambleBytes + h, header, source);
  install_model_arrays(header.artifact.model, arrays);
  return std::move(header.artifact);
}

Artifact read_artifact_file(const std::string& path) { return parse_artifact(read_text_file(path), path); }

}  // namespace posemend
