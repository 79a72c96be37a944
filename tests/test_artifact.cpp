// The deployment artifact (infer/artifact.h): the round trip from the HDF5 model file gives the
// same denoiser (bit for bit in fp32, within the fp16 bound of tests/test_half_model.cpp in
// fp16), every malformed file is refused with the byte offset or JSON path, `posemend export`
// writes it, and `denoise` reads both formats.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include "core/error.h"
#include "core/text.h"
#include "infer/artifact.h"
#include "infer/denoiser.h"
#include "infer/model_file.h"
#include "infer/settings_json.h"
#include "support/test_models.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

namespace posemend::test_artifact {
namespace {

namespace fs = std::filesystem;

using test::shell_quote;

PoseSequence walk(int frames) {
  PoseSequence s = test::walking_figure(frames, 30, 0.3);
  for (int f = 4; f < frames; f += 5) s.confidence[PoseSequence::at(f, kRightKnee)] = 0.0f;  // some occlusions
  return s;
}

ModelFile test_model() { return test::fitted_resnet_file(walk(60), 64, 7, 3); }

// A residual model with a causal window of 3 (the live formulation's shape), random weights.
ModelFile windowed_model() {
  ModelFile m = test::fitted_resnet_file(walk(60), 32, 5, 4);
  m.formulation.kind = Formulation::Kind::kResidual;
  m.formulation.window = 3;
  m.spec.inputs = m.formulation.inputs();
  m.spec.outputs = m.formulation.outputs();
  m.spec.zscore = false;
  m.model = nn::build_model(m.spec);
  m.model.params *= 0.1f;
  return m;
}

std::vector<float> random_rows(int rows, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::vector<float> v(static_cast<std::size_t>(rows) * kFeatureCount);
  for (float& x : v) x = n(rng);
  return v;
}

std::vector<float> run(const Denoiser& d, const std::vector<float>& rows) {
  std::vector<float> out(rows.size());
  nn::Workspace ws;
  d.run_features(rows, out, ws);
  return out;
}

// The positions and rotations of a sequence, to compare two denoisers' outputs.
std::vector<double> flat(const PoseSequence& s) {
  std::vector<double> v;
  for (const Vec3& p : s.position_m) v.insert(v.end(), {p.x(), p.y(), p.z()});
  for (const Quat& r : s.rotation) v.insert(v.end(), {r.x(), r.y(), r.z(), r.w()});
  return v;
}

std::vector<double> streamed(const Denoiser& d, const PoseSequence& s) {
  FilterSettings f;
  f.kind = FilterSettings::Kind::kSgCausal;
  StreamDenoiser stream(d, f);
  std::vector<double> v;
  std::array<Vec3, kJointCount> p{};
  std::array<Quat, kJointCount> r{};
  for (int t = 0; t < s.frames; ++t) {
    const std::size_t at = static_cast<std::size_t>(PoseSequence::at(t, 0));
    stream.push(&s.position_m[at], &s.rotation[at], &s.confidence[at], p.data(), r.data());
    for (const Vec3& x : p) v.insert(v.end(), {x.x(), x.y(), x.z()});
  }
  return v;
}

// The header of artifact `bytes` changed by `edit`, re-serialised (length and padding updated).
std::string with_header(const std::string& bytes, const std::function<void(nlohmann::json&)>& edit) {
  const std::uint32_t h = static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[12])) |
                          static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[13])) << 8 |
                          static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[14])) << 16 |
                          static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[15])) << 24;
  nlohmann::json header = nlohmann::json::parse(bytes.substr(16, h));
  edit(header);
  const std::string text = header.dump();
  std::string out = bytes.substr(0, 12);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((text.size() >> (8 * i)) & 0xff));
  return out + text + bytes.substr(16 + h);
}

std::size_t header_end(const std::string& bytes) {
  return 16 + (static_cast<std::size_t>(static_cast<unsigned char>(bytes[12])) | static_cast<std::size_t>(static_cast<unsigned char>(bytes[13])) << 8 |
               static_cast<std::size_t>(static_cast<unsigned char>(bytes[14])) << 16);
}

// The message parse_artifact gives for `bytes` ("" if it accepts them).
std::string error_of(const std::string& bytes) {
  try {
    parse_artifact(bytes, "m.pmd");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Artifact, Fp32RoundTripGivesTheSameDenoiserBitForBit) {
  const std::string dir = test::temp_dir("artifact-fp32");
  const ModelFile m = test_model();
  save_model(dir + "/m.h5", m);
  const ModelFile from_h5 = load_model(dir + "/m.h5");
  write_artifact(dir + "/m.pmd", from_h5, ArtifactPrecision::kFp32);
  EXPECT_EQ(model_file_format(dir + "/m.pmd"), ModelFileFormat::kArtifact);
  EXPECT_EQ(model_file_format(dir + "/m.h5"), ModelFileFormat::kHdf5);
  const Artifact a = read_artifact_file(dir + "/m.pmd");
  EXPECT_EQ(a.precision, ArtifactPrecision::kFp32);
  EXPECT_EQ(model_spec_to_json(a.model.spec), model_spec_to_json(from_h5.spec));
  EXPECT_EQ(a.model.model.params, from_h5.model.params);
  EXPECT_EQ(a.model.training.at("git_revision"), from_h5.training.at("git_revision"));
  EXPECT_EQ(filter_settings_to_json(a.filter), filter_settings_to_json(FilterSettings{}));
  // load_model tells the formats apart by their first bytes: denoise and stream take either.
  const Denoiser h5 = Denoiser::load(dir + "/m.h5"), pmd = Denoiser::load(dir + "/m.pmd");
  EXPECT_EQ(pmd.fps(), h5.fps());
  const std::vector<float> rows = random_rows(50, 1);
  EXPECT_EQ(run(pmd, rows), run(h5, rows));  // the same weights through the same kernels
  FilterSettings sg;
  sg.kind = FilterSettings::Kind::kSg;
  const PoseSequence s = walk(40);
  EXPECT_EQ(flat(pmd.denoise(s, sg)), flat(h5.denoise(s, sg)));
  EXPECT_EQ(streamed(pmd, s), streamed(h5, s));
  fs::remove_all(dir);
}

TEST(Artifact, AWindowedResidualModelRoundTrips) {
  const std::string dir = test::temp_dir("artifact-window");
  const ModelFile m = windowed_model();
  save_model(dir + "/w.h5", m);
  write_artifact(dir + "/w.pmd", load_model(dir + "/w.h5"), ArtifactPrecision::kFp32);
  const Denoiser h5 = Denoiser::load(dir + "/w.h5"), pmd = Denoiser::load(dir + "/w.pmd");
  EXPECT_EQ(pmd.formulation().describe(), h5.formulation().describe());
  EXPECT_EQ(pmd.formulation().window, 3);
  const PoseSequence s = walk(30);
  EXPECT_EQ(flat(pmd.denoise(s, FilterSettings{})), flat(h5.denoise(s, FilterSettings{})));
  EXPECT_EQ(streamed(pmd, s), streamed(h5, s));
  fs::remove_all(dir);
}

// fp16 weights: the same bound as tests/test_half_model.cpp (4e-3 of the outputs' scale), and the
// file is half the size plus the header and the fp32 z-scores.
TEST(Artifact, Fp16IsHalfTheSizeAndWithinTheHalfModelsBound) {
  const ModelFile m = test_model();
  const std::string b32 = artifact_bytes(m, ArtifactPrecision::kFp32), b16 = artifact_bytes(m, ArtifactPrecision::kFp16);
  const auto params = static_cast<std::size_t>(m.model.params.size());
  EXPECT_EQ(b32.size() - header_end(b32), 4 * params + 4 * 4 * kFeatureCount);
  EXPECT_EQ(b16.size() - header_end(b16), 2 * params + 4 * 4 * kFeatureCount);
  EXPECT_EQ(header_end(b32) % 8, 0u);
  const Artifact a = parse_artifact(b16, "m16.pmd");
  EXPECT_EQ(a.precision, ArtifactPrecision::kFp16);
  for (Eigen::Index i = 0; i < m.model.params.size(); ++i)
    ASSERT_EQ(a.model.model.params[i], fp16_to_float(float_to_fp16(m.model.params[i]))) << i;
  const Denoiser d32(m), d16(a.model);
  const std::vector<float> rows = random_rows(50, 2);
  const std::vector<float> y32 = run(d32, rows), y16 = run(d16, rows);
  for (int r = 0; r < 50; ++r) {
    float scale = 0, diff = 0;
    for (int k = 0; k < kFeatureCount; ++k) {
      const auto i = static_cast<std::size_t>(r * kFeatureCount + k);
      scale = std::max(scale, std::abs(y32[i]));
      diff = std::max(diff, std::abs(y32[i] - y16[i]));
    }
    EXPECT_LE(diff, 4e-3f * scale) << "row " << r;
  }
  // A weight beyond fp16's range is refused, not written as infinity.
  ModelFile big = m;
  big.model.params[3] = 1e5f;
  try {
    artifact_bytes(big, ArtifactPrecision::kFp16, "big.h5");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "big.h5: error: params value 3 is 100000, beyond fp16's range (65504): export with --precision fp32");
  }
}

TEST(Artifact, MalformedPreamblesAreRefusedAtTheirByte) {
  const std::string good = artifact_bytes(test_model(), ArtifactPrecision::kFp32);
  ASSERT_EQ(error_of(good), "");
  EXPECT_EQ(error_of(""), "m.pmd: error: byte 0: the file is empty, expected a posemend model artifact (magic bytes 89 50 4D 44 0D 0A 1A 0A)");
  EXPECT_EQ(error_of(good.substr(0, 5)), "m.pmd: error: byte 5: the file ends inside the 16-byte preamble (magic, version, header length)");
  EXPECT_EQ(error_of("PK\x03\x04"), "m.pmd: error: byte 0: not a posemend model artifact: the file starts with [50 4B 03 04], expected the magic "
                                      "bytes 89 50 4D 44 0D 0A 1A 0A");
  EXPECT_EQ(error_of(good.substr(0, 11)), "m.pmd: error: byte 11: the file ends inside the 16-byte preamble (magic, version, header length)");
  std::string bad = good;
  bad[1] = 'X';
  EXPECT_EQ(error_of(bad), "m.pmd: error: byte 0: not a posemend model artifact: the file starts with [89 58 4D 44 0D 0A 1A 0A], expected the magic "
                           "bytes 89 50 4D 44 0D 0A 1A 0A");
  bad = good;
  bad[8] = 2;
  EXPECT_EQ(error_of(bad), "m.pmd: error: byte 8: format version 2 is not supported; this build reads version 1");
  bad = good;
  bad[14] = 0x10;  // H + 2^20, more than the file holds
  EXPECT_NE(error_of(bad).find("m.pmd: error: byte 12: header length " + std::to_string(header_end(good) - 16 + (1u << 20)) +
                               " runs past the end of the file (" + std::to_string(good.size()) + " bytes)"),
            std::string::npos)
      << error_of(bad);
  bad = good;
  bad[15] = 0x7f;
  EXPECT_NE(error_of(bad).find("byte 12: header length 2130"), std::string::npos) << error_of(bad);
  EXPECT_NE(error_of(bad).find("exceeds the limit of 16777216 bytes"), std::string::npos) << error_of(bad);
  // An HDF5 file: the command that converts it.
  EXPECT_EQ(error_of(std::string("\x89HDF\r\n\x1a\n", 8) + std::string(100, '\0')),
            "m.pmd: error: byte 0: an HDF5 model file, not a deployment artifact; the runtime (libposemend) reads no HDF5: export it "
            "first: posemend export m.pmd --out m.pmd");
}

TEST(Artifact, TruncatedOrPaddedTensorsAreRefusedAtTheirByte) {
  const ModelFile m = test_model();
  const std::string good = artifact_bytes(m, ArtifactPrecision::kFp32);
  const std::size_t data = header_end(good);
  const std::size_t params_bytes = 4 * static_cast<std::size_t>(m.model.params.size());
  EXPECT_EQ(error_of(good.substr(0, good.size() - 1)),
            "m.pmd: error: byte " + std::to_string(good.size() - 1) + ": the file ends inside tensor 'zscore/target_std' (448 bytes from byte " +
                std::to_string(good.size() - 448) + ", as the header says)");
  EXPECT_EQ(error_of(good.substr(0, data + 10)), "m.pmd: error: byte " + std::to_string(data + 10) + ": the file ends inside tensor 'params' (" +
                                                     std::to_string(params_bytes) + " bytes from byte " + std::to_string(data) + ", as the header says)");
  EXPECT_EQ(error_of(good.substr(0, 40)).rfind("m.pmd: error: byte 12: header length ", 0), 0u) << error_of(good.substr(0, 40));
  EXPECT_EQ(error_of(good + "xyz"), "m.pmd: error: byte " + std::to_string(good.size()) + ": 3 bytes after the last tensor, expected the file to end here");
}

TEST(Artifact, NonFiniteOrNonPositiveValuesAreRefusedAtTheirByte) {
  const ModelFile m = test_model();
  const std::string good = artifact_bytes(m, ArtifactPrecision::kFp32);
  const std::size_t data = header_end(good);
  std::string bad = good;
  const float nan = std::nanf("");
  std::memcpy(&bad[data + 7 * 4], &nan, 4);  // x86-64 is little-endian, as the file
  EXPECT_EQ(error_of(bad), "m.pmd: error: byte " + std::to_string(data + 28) + ": tensor 'params' value 7 is nan, expected a finite number");
  // The input standard deviations follow params and the input means.
  bad = good;
  const std::size_t std0 = data + 4 * static_cast<std::size_t>(m.model.params.size()) + 4 * kFeatureCount;
  const float zero = 0.0f;
  std::memcpy(&bad[std0 + 4 * 5], &zero, 4);
  EXPECT_EQ(error_of(bad), "m.pmd: error: byte " + std::to_string(std0 + 20) +
                               ": tensor 'zscore/input_std' value 5 is 0, expected a finite number > 0");
  // fp16: an infinity (0x7c00) in the weights.
  std::string half = artifact_bytes(m, ArtifactPrecision::kFp16);
  const std::size_t hdata = header_end(half);
  half[hdata + 2] = 0x00;
  half[hdata + 3] = 0x7c;
  EXPECT_EQ(error_of(half), "m.pmd: error: byte " + std::to_string(hdata + 2) + ": tensor 'params' value 1 is inf, expected a finite number");
}

TEST(Artifact, HeaderErrorsNameTheJsonPath) {
  const std::string good = artifact_bytes(test_model(), ArtifactPrecision::kFp32);
  auto error = [&](const std::function<void(nlohmann::json&)>& edit) { return error_of(with_header(good, edit)); };
  EXPECT_EQ(error([](nlohmann::json& h) { h["extra"] = 1; }).rfind("m.pmd (header): error: /extra: unknown key, expected one of ", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h["architecture"]["depth"] = 3; }).rfind("m.pmd (header): error: /architecture/depth: unknown key", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h["pipeline"]["colour"] = "red"; }).rfind("m.pmd (header): error: /pipeline/colour: unknown key", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h["tensors"][1]["shape"] = 112; }).rfind("m.pmd (header): error: /tensors/1/shape: unknown key", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h.erase("filter"); }), "m.pmd (header): error: /filter: missing; a version-1 header has every one of its keys");
  EXPECT_EQ(error([](nlohmann::json& h) { h["tensors"][0]["count"] = 100; }),
            "m.pmd (header): error: /tensors/0/count: 100 values, the architecture needs " + std::to_string(test_model().model.params.size()));
  EXPECT_EQ(error([](nlohmann::json& h) { h["tensors"][2]["count"] = 111; }), "m.pmd (header): error: /tensors/2/count: 111 values, expected 112");
  EXPECT_EQ(error([](nlohmann::json& h) { h["tensors"][0]["dtype"] = "fp16"; }),
            "m.pmd (header): error: /tensors/0/dtype: expected \"fp32\" (the header's precision)");
  EXPECT_EQ(error([](nlohmann::json& h) { h["tensors"][3]["name"] = "zscore/target_std"; }),
            "m.pmd (header): error: /tensors/3/name: \"zscore/target_std\", expected \"zscore/target_mean\" (the tensors' order is fixed)");
  EXPECT_EQ(error([](nlohmann::json& h) { h["tensors"].erase(4); }).rfind("m.pmd (header): error: /tensors: 4 entries, the architecture needs 5 (params, ", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h["architecture"]["width"] = 65; }),
            "m.pmd (header): error: /tensors/0/count: " + std::to_string(test_model().model.params.size()) + " values, the architecture needs " +
                std::to_string(static_cast<long>(model_parameter_count([] { nn::ModelSpec s = test_model().spec; s.width = 65; return s; }()))));
  EXPECT_EQ(error([](nlohmann::json& h) { h["pipeline"]["fps"] = -1; }).rfind("m.pmd (header): error: /pipeline/fps: ", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h["format"] = "onnx"; }), "m.pmd (header): error: /format: expected \"posemend-model-artifact\"");
  EXPECT_EQ(error([](nlohmann::json& h) { h["precision"] = "int8"; }).rfind("m.pmd (header): error: /precision: ", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h["filter"]["sg_order"] = 9; }).rfind("m.pmd (header): error: /filter/", 0), 0u);
  EXPECT_EQ(error([](nlohmann::json& h) { h = nlohmann::json::array(); }), "m.pmd (header): error: /: expected an object, got []");
  // Not JSON at all: the line and column inside the header.
  std::string bad = good;
  bad[16] = '#';
  EXPECT_EQ(error_of(bad).rfind("m.pmd (header):1:1: error: ", 0), 0u) << error_of(bad);
}

// The export command: --out with the format from --format or the extension; the old --onnx
// form still works; a bad model writes nothing.
TEST(ArtifactCli, ExportWritesTheArtifactAndDenoiseReadsIt) {
  const std::string dir = test::temp_dir("artifact-cli");
  const std::string bin = shell_quote(test::posemend_binary());
  save_model(dir + "/m.h5", test_model());
  std::string out;
  ASSERT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/m.h5") + " --out " + shell_quote(dir + "/m.pmd"), &out), 0) << out;
  EXPECT_EQ(out, "artifact        " + dir + "/m.pmd (" + std::to_string(fs::file_size(dir + "/m.pmd")) + " bytes)\n");
  EXPECT_EQ(read_text_file(dir + "/m.pmd"), artifact_bytes(load_model(dir + "/m.h5"), ArtifactPrecision::kFp32));
  ASSERT_EQ(test::run_command(bin + " export --model " + shell_quote(dir + "/m.h5") + " --out " + shell_quote(dir + "/m16.bin") + " --format artifact --precision fp16", &out), 0)
      << out;
  EXPECT_EQ(read_artifact_file(dir + "/m16.bin").precision, ArtifactPrecision::kFp16);
  ASSERT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/m.h5") + " --out " + shell_quote(dir + "/m.onnx"), &out), 0) << out;
  ASSERT_EQ(test::run_command(bin + " export --model " + shell_quote(dir + "/m.h5") + " --onnx " + shell_quote(dir + "/old.onnx"), &out), 0) << out;
  EXPECT_EQ(read_text_file(dir + "/m.onnx"), read_text_file(dir + "/old.onnx"));
  EXPECT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/m.h5") + " --out " + shell_quote(dir + "/m.bin"), &out), 2);
  EXPECT_NE(out.find("cannot tell the output format from '" + dir + "/m.bin'; give --format artifact|onnx or a .pmd or .onnx name"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/m.h5") + " --out " + shell_quote(dir + "/m.bin") + " --format tflite", &out), 2);
  EXPECT_NE(out.find("--format: unknown format 'tflite', expected artifact or onnx"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/m.h5") + " --out " + shell_quote(dir + "/x.onnx") + " --precision fp16", &out), 2);
  EXPECT_NE(out.find("--precision is the artifact's"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/m.h5") + " --out " + shell_quote(dir + "/x.pmd") + " --precision int4", &out), 2);
  EXPECT_NE(out.find("--precision: unknown precision 'int4', expected fp32 or fp16"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/x.pmd"));
  EXPECT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/m.h5") + " --onnx " + shell_quote(dir + "/x.onnx") + " --out " + shell_quote(dir + "/y.onnx"), &out), 2);
  EXPECT_NE(out.find("--onnx FILE is the old form of --out FILE --format onnx"), std::string::npos) << out;
  std::ofstream(dir + "/text.h5") << "not hdf5";
  EXPECT_EQ(test::run_command(bin + " export " + shell_quote(dir + "/text.h5") + " --out " + shell_quote(dir + "/t.pmd"), &out), 1);
  EXPECT_FALSE(fs::exists(dir + "/t.pmd"));
  // denoise takes either file, with the same result (fp32).
  const std::string csv = dir + "/walk.csv";
  ASSERT_EQ(test::run_command(bin + " convert " + shell_quote(test::test_data("sensors/kinect_v2.txt")) + " --layout kinect-v2 --convention native --out " + shell_quote(csv), &out), 0) << out;
  ASSERT_EQ(test::run_command(bin + " denoise --model " + shell_quote(dir + "/m.h5") + " " + shell_quote(csv) + " --out " + shell_quote(dir + "/a.csv"), &out), 0) << out;
  ASSERT_EQ(test::run_command(bin + " denoise --model " + shell_quote(dir + "/m.pmd") + " " + shell_quote(csv) + " --out " + shell_quote(dir + "/b.csv"), &out), 0) << out;
  EXPECT_EQ(read_text_file(dir + "/a.csv"), read_text_file(dir + "/b.csv"));
  fs::remove_all(dir);
}

// The sizes the README quotes: the test model, the live model's architecture (configs/sensor.json,
// 676,832 parameters) and the paper's (configs/paper.json), in fp32 and fp16. Reproduce with
//   build/tests/posemend_tests --gtest_filter=Artifact.SizesOfTheTestLiveAndPaperNetworks
TEST(Artifact, SizesOfTheTestLiveAndPaperNetworks) {
  auto of_config = [](const std::string& name) {
    const nlohmann::json c = read_json_file(test::source_dir() + "/configs/" + name);
    ModelFile m = test_model();
    ConfigNode model(&c.at("model"), name, "/model", nullptr);
    m.spec = read_model_spec(model);
    m.formulation = Formulation{};
    if (c.contains("formulation")) {
      ConfigNode f(&c.at("formulation"), name, "/formulation", nullptr);
      m.formulation = read_formulation(f);
    }
    m.spec.inputs = m.formulation.inputs();
    m.spec.outputs = m.formulation.outputs();
    m.model = nn::build_model(m.spec);  // initialised weights: the size does not depend on them
    return m;
  };
  const ModelFile live = of_config("sensor.json"), paper = of_config("paper.json");
  EXPECT_EQ(live.model.params.size(), 676832);
  for (const auto& [name, m] : {std::pair<const char*, const ModelFile*>{"test", nullptr}, {"live", &live}, {"paper", &paper}}) {
    const ModelFile model = m != nullptr ? *m : test_model();
    const std::size_t b32 = artifact_bytes(model, ArtifactPrecision::kFp32).size(), b16 = artifact_bytes(model, ArtifactPrecision::kFp16).size();
    std::printf("artifact %-5s %9ld params: fp32 %9zu bytes, fp16 %9zu bytes\n", name, static_cast<long>(model.model.params.size()), b32, b16);
    RecordProperty(std::string(name) + "_fp32_bytes", std::to_string(b32));
    RecordProperty(std::string(name) + "_fp16_bytes", std::to_string(b16));
    if (m == &live) {
      EXPECT_LE(b16, 1500000u) << "issue 14 item 3: the shipped model is 1.5 MB at most";
    }
  }
}

}  // namespace
}  // namespace posemend::test_artifact
