// ONNX export: the file's structure and metadata (read back with a minimal protobuf reader,
// and with onnx.checker when python3-onnx is installed), and the numbers, checked against an
// independent runtime (onnxruntime-node, installed by scripts/setup_node.sh) on 1,000 rows for
// every activation and block layout, the paper-sized network and real CMU poses. The runtime
// checks skip, naming what is missing, when node or the package is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include "infer/model_file.h"
#include "infer/onnx_export.h"
#include "core/error.h"
#include "mocap/kinect17.h"
#include "mocap/motion_source.h"
#include "mocap/pipeline.h"
#include "infer/denoiser.h"
#include "support/test_models.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

namespace test_onnx {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------------------------
// A minimal protobuf reader: a message is a list of fields (number, wire type, value).

struct Field {
  int number = 0;
  int wire = 0;
  std::uint64_t varint = 0;  // wire 0 and 5 (the 32 bits)
  std::string bytes;         // wire 2
};

std::uint64_t read_varint(const std::string& b, std::size_t& at) {
  std::uint64_t v = 0;
  for (int shift = 0; at < b.size(); shift += 7) {
    const auto c = static_cast<unsigned char>(b[at++]);
    v |= static_cast<std::uint64_t>(c & 0x7fu) << shift;
    if ((c & 0x80u) == 0) return v;
  }
  throw std::runtime_error("truncated varint");
}

std::vector<Field> parse(const std::string& b) {
  std::vector<Field> out;
  std::size_t at = 0;
  while (at < b.size()) {
    const std::uint64_t key = read_varint(b, at);
    Field f;
    f.number = static_cast<int>(key >> 3);
    f.wire = static_cast<int>(key & 7);
    if (f.wire == 0) {
      f.varint = read_varint(b, at);
    } else if (f.wire == 2) {
      const std::uint64_t n = read_varint(b, at);
      if (at + n > b.size()) throw std::runtime_error("truncated length-delimited field");
      f.bytes = b.substr(at, n);
      at += n;
    } else if (f.wire == 5) {
      if (at + 4 > b.size()) throw std::runtime_error("truncated fixed32");
      for (int i = 0; i < 4; ++i) f.varint |= static_cast<std::uint64_t>(static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)])) << (8 * i);
      at += 4;
    } else {
      throw std::runtime_error("unexpected wire type " + std::to_string(f.wire));
    }
    out.push_back(std::move(f));
  }
  return out;
}

std::vector<Field> all(const std::vector<Field>& fs_, int number) {
  std::vector<Field> out;
  for (const Field& f : fs_)
    if (f.number == number) out.push_back(f);
  return out;
}

Field one(const std::vector<Field>& fs_, int number) {
  const auto v = all(fs_, number);
  if (v.size() != 1) throw std::runtime_error("field " + std::to_string(number) + " occurs " + std::to_string(v.size()) + " times");
  return v.front();
}

std::map<std::string, std::string> metadata(const std::vector<Field>& model) {
  std::map<std::string, std::string> m;
  for (const Field& e : all(model, 14)) {
    const auto kv = parse(e.bytes);
    m[one(kv, 1).bytes] = one(kv, 2).bytes;
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Models and rows

// Rows x 112 row-major "feature-like" rows: per feature an offset and a scale (positions in
// units of the mean bone length, rotation components), plus noise.
std::vector<float> random_rows(int rows, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> offset(-1.5f, 1.5f), scale(0.05f, 1.0f);
  std::normal_distribution<float> z(0.0f, 1.0f);
  std::vector<float> o(kFeatureCount), s(kFeatureCount);
  for (int k = 0; k < kFeatureCount; ++k) {
    o[static_cast<std::size_t>(k)] = offset(rng);
    s[static_cast<std::size_t>(k)] = scale(rng);
  }
  std::vector<float> x(static_cast<std::size_t>(rows) * kFeatureCount);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = o[i % kFeatureCount] + s[i % kFeatureCount] * z(rng);
  return x;
}

nn::ConstMatMap as_columns(const std::vector<float>& rows) {
  return nn::ConstMatMap(rows.data(), kFeatureCount, static_cast<Eigen::Index>(rows.size() / kFeatureCount));
}

// A model of `spec` with z-score fitted on `rows` (targets: the rows shifted and scaled, so the
// two statistics differ) and random non-zero biases (the initialisation leaves them at zero).
ModelFile make_model(const nn::ModelSpec& spec, const std::vector<float>& rows) {
  ModelFile m;
  m.spec = spec;
  m.model = nn::build_model(spec);
  if (spec.zscore) {
    const nn::Matrix x = as_columns(rows);
    const nn::Matrix y = (x.array() * 2.5f + 0.3f).matrix();
    nn::fit_zscore(m.model, x, y);
  }
  std::mt19937 rng(static_cast<unsigned>(spec.seed) + 100);
  std::uniform_real_distribution<float> bias(-0.2f, 0.2f);
  auto biases = [&](const nn::Dense& d) {
    auto b = nn::bias_map(d, m.model.params.data());
    for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = bias(rng);
  };
  for (const nn::Layer& l : m.model.layers) {
    if (const auto* d = std::get_if<nn::Dense>(&l)) biases(*d);
    if (const auto* r = std::get_if<nn::ResidualBlock>(&l))
      for (const nn::Dense& d : r->dense) biases(d);
  }
  std::string joints;
  for (std::size_t j = 0; j < kJointNames.size(); ++j) {
    if (j > 0) joints += ',';
    joints += kJointNames[j];
  }
  m.pipeline = {{"skeleton", "kinect17"}, {"joint_order", joints}, {"feature_layout_version", kFeatureLayoutVersion},
                {"alignment", "heading"}, {"scale", "running-median"}, {"fps", 30.0}};
  m.training = {{"note", "onnx test model, not trained"}};
  return m;
}

nn::ModelSpec spec_of(nn::ModelKind kind, Eigen::Index width, Eigen::Index blocks, Eigen::Index layers_per_block,
                      nn::ActivationKind act, float alpha = 0.01f) {
  nn::ModelSpec s;
  s.kind = kind;
  s.width = width;
  s.blocks = blocks;
  s.layers_per_block = layers_per_block;
  s.activation = {act, alpha};
  s.seed = static_cast<std::uint64_t>(width * 31 + blocks * 7 + layers_per_block) + static_cast<std::uint64_t>(act);
  return s;
}

void write_raw(const std::string& path, const std::vector<float>& v) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
}

std::vector<float> read_raw(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<float> v(fs::exists(path) ? fs::file_size(path) / sizeof(float) : 0);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
  return v;
}

using test::shell_quote;

std::string onnx_dir() { return test::source_dir() + "/tests/onnx"; }

// Empty if node and onnxruntime-node can run; else what is missing.
std::string missing_runtime() {
  std::string out;
  if (test::run_command("node --version", &out) != 0) return "node is not on PATH (install nodejs, then run scripts/setup_node.sh)";
  if (!fs::exists(onnx_dir() + "/node_modules/onnxruntime-node/package.json"))
    return "onnxruntime-node is not installed in " + onnx_dir() + " (run scripts/setup_node.sh)";
  return "";
}

bool python_onnx() {
  std::string out;
  return test::run_command("/usr/bin/python3 -c 'import onnx'", &out) == 0;
}

#define REQUIRE_ONNX_RUNTIME()                                     \
  if (const std::string missing = missing_runtime(); !missing.empty()) { \
    GTEST_SKIP() << "ONNX runtime check skipped: " << missing;     \
  }

// posemend's forward on the model in `model_path` (as loaded back) against onnxruntime-node on
// the exported file: returns the max abs difference (or fails).
float compare_with_runtime(const std::string& dir, const ModelFile& m, const std::vector<float>& rows) {
  const std::string h5 = dir + "/m.h5", onnx = dir + "/m.onnx", in = dir + "/in.f32", out = dir + "/out.f32";
  save_model(h5, m);
  std::string log;
  EXPECT_EQ(test::run_command(shell_quote(test::posemend_binary()) + " export --model " + shell_quote(h5) + " --onnx " + shell_quote(onnx), &log), 0) << log;
  const ModelFile back = load_model(h5);
  nn::Workspace ws;
  const nn::Matrix ours = nn::forward(back.model, as_columns(rows), ws);
  write_raw(in, rows);
  EXPECT_EQ(test::run_command("node " + shell_quote(onnx_dir() + "/run_onnx.mjs") + " " + shell_quote(onnx) + " " + shell_quote(in) + " " + shell_quote(out), &log), 0) << log;
  const std::vector<float> theirs = read_raw(out);
  EXPECT_EQ(theirs.size(), rows.size()) << log;
  if (theirs.size() != rows.size()) return INFINITY;
  const nn::ConstMatMap t(theirs.data(), kFeatureCount, ours.cols());
  EXPECT_TRUE(t.allFinite());
  EXPECT_GT(ours.cwiseAbs().maxCoeff(), 0.1f) << "a non-trivial output";
  return (ours - t).cwiseAbs().maxCoeff();
}

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST(OnnxExport, StructureMetadataAndWeightLayout) {
  const std::vector<float> rows = random_rows(200, 1);
  ModelFile m = make_model(spec_of(nn::ModelKind::resnet, 16, 1, 1, nn::ActivationKind::relu), rows);
  const auto model = parse(onnx_model_bytes(m));
  EXPECT_EQ(one(model, 1).varint, 8u) << "ir_version";
  const auto opset = parse(one(model, 8).bytes);
  EXPECT_EQ(one(opset, 1).bytes, "");
  EXPECT_EQ(one(opset, 2).varint, 13u);
  EXPECT_EQ(one(model, 2).bytes, "posemend");
  const auto meta = metadata(model);
  EXPECT_EQ(meta.at("feature_layout_version"), std::to_string(kFeatureLayoutVersion));
  EXPECT_EQ(meta.at("joint_order").substr(0, 5), std::string(kJointNames[0]).substr(0, 5));
  EXPECT_EQ(meta.at("joint_order"), m.pipeline["joint_order"].get<std::string>());
  EXPECT_EQ(meta.at("fps"), "30.0");
  EXPECT_EQ(meta.at("skeleton"), "kinect17");
  EXPECT_EQ(meta.at("alignment"), "heading");
  EXPECT_EQ(meta.at("scale"), "running-median");
  EXPECT_EQ(nlohmann::json::parse(meta.at("architecture"))["width"], 16);

  const auto graph = parse(one(model, 7).bytes);
  std::vector<std::string> ops;
  for (const Field& n : all(graph, 1)) ops.push_back(one(parse(n.bytes), 4).bytes);
  EXPECT_EQ(ops, (std::vector<std::string>{"Sub", "Div", "Gemm", "Relu", "Gemm", "Relu", "Add", "Gemm", "Mul", "Add"}));
  EXPECT_EQ(one(parse(all(graph, 1).back().bytes), 2).bytes, "denoised") << "the last node writes the graph output";
  for (const auto& [field, name] : {std::pair{11, "features"}, {12, "denoised"}}) {
    const auto vi = parse(one(graph, field).bytes);
    EXPECT_EQ(one(vi, 1).bytes, name);
    const auto tensor = parse(one(parse(one(vi, 2).bytes), 1).bytes);
    EXPECT_EQ(one(tensor, 1).varint, 1u) << "float";
    const auto dims = all(parse(one(tensor, 2).bytes), 1);
    ASSERT_EQ(dims.size(), 2u);
    EXPECT_EQ(one(parse(dims[0].bytes), 2).bytes, "N");
    EXPECT_EQ(one(parse(dims[1].bytes), 1).varint, 112u);
  }
  // The first Gemm's B is [112, 16] and its bytes are our column-major W unchanged.
  const auto& dense = std::get<nn::Dense>(m.model.layers[1]);
  bool found = false;
  for (const Field& init : all(graph, 5)) {
    const auto t = parse(init.bytes);
    if (one(t, 8).bytes != "layer1_W") continue;
    found = true;
    const auto dims = all(t, 1);
    ASSERT_EQ(dims.size(), 2u);
    EXPECT_EQ(dims[0].varint, 112u);
    EXPECT_EQ(dims[1].varint, 16u);
    const std::string raw = one(t, 9).bytes;
    ASSERT_EQ(raw.size(), sizeof(float) * 112 * 16);
    EXPECT_EQ(std::memcmp(raw.data(), m.model.params.data() + dense.weight_offset, raw.size()), 0);
  }
  EXPECT_TRUE(found);
}

TEST(OnnxExport, MetadataFallsBackToTheBuildsLayoutWithoutPipelineKeys) {
  ModelFile m = make_model(spec_of(nn::ModelKind::simple, 8, 1, 1, nn::ActivationKind::elu, 0.5f), random_rows(20, 2));
  m.pipeline = nlohmann::json::object();
  const auto meta = metadata(parse(onnx_model_bytes(m)));
  EXPECT_EQ(meta.at("feature_layout_version"), std::to_string(kFeatureLayoutVersion));
  EXPECT_EQ(meta.at("skeleton"), "kinect17");
  EXPECT_EQ(std::count(meta.at("joint_order").begin(), meta.at("joint_order").end(), ','), kJointCount - 1);
  EXPECT_EQ(meta.count("fps"), 0u);
  const auto graph = parse(one(parse(onnx_model_bytes(m)), 7).bytes);
  std::vector<std::string> ops;
  for (const Field& n : all(graph, 1)) ops.push_back(one(parse(n.bytes), 4).bytes);
  EXPECT_EQ(ops, (std::vector<std::string>{"Sub", "Div", "Gemm", "Elu", "Gemm", "Mul", "Add"}));
}

TEST(OnnxExport, PassesOnnxChecker) {
  if (!python_onnx()) GTEST_SKIP() << "onnx.checker skipped: /usr/bin/python3 has no onnx module (run scripts/setup_node.sh)";
  const std::string dir = test::temp_dir("onnx-checker");
  std::vector<ModelFile> models;
  for (const auto& spec : {spec_of(nn::ModelKind::resnet, 32, 2, 2, nn::ActivationKind::leaky_relu, 0.1f),
                           spec_of(nn::ModelKind::resnet, 32, 0, 1, nn::ActivationKind::elu, 1.0f),
                           spec_of(nn::ModelKind::simple, 32, 3, 1, nn::ActivationKind::relu)})
    models.push_back(make_model(spec, random_rows(50, 3)));
  Formulation live;  // configs/sensor.json's formulation: the residual head and its Slice/Cast/MatMul nodes
  live.kind = Formulation::Kind::kResidual;
  live.window = 9;
  models.push_back(test::fitted_formulation_file(test::walking_figure(30), live, 32, 3, 4));
  for (const ModelFile& model : models) {
    write_onnx(model, dir + "/m.onnx");
    std::string out;
    const std::string py =
        "import onnx\n"
        "m = onnx.load('" + dir + "/m.onnx')\n"
        "onnx.checker.check_model(m, full_check=True)\n"
        "meta = {p.key: p.value for p in m.metadata_props}\n"
        "need = ['feature_layout_version', 'joint_order', 'fps', 'skeleton', 'alignment', 'scale']\n"
        "missing = [k for k in need if k not in meta]\n"
        "assert not missing, missing\n"
        "print(m.ir_version, m.opset_import[0].version, m.graph.input[0].type.tensor_type.shape.dim[0].dim_param)\n";
    std::ofstream(dir + "/check.py") << py;
    EXPECT_EQ(test::run_command("/usr/bin/python3 " + shell_quote(dir + "/check.py"), &out), 0) << out;
    EXPECT_EQ(out, "8 13 N\n");
  }
  fs::remove_all(dir);
}

struct RuntimeCase {
  const char* name;
  nn::ModelSpec spec;
};

void PrintTo(const RuntimeCase& c, std::ostream* os) { *os << c.name; }

class OnnxRuntime : public ::testing::TestWithParam<RuntimeCase> {};

TEST_P(OnnxRuntime, MatchesPosemendsForwardOn1000Rows) {
  REQUIRE_ONNX_RUNTIME();
  const std::string dir = test::temp_dir("onnx-rt");
  const std::vector<float> rows = random_rows(1000, 5);
  const float diff = compare_with_runtime(dir, make_model(GetParam().spec, rows), rows);
  RecordProperty("max_abs_diff", std::to_string(diff * 1e6f) + "e-6");
  EXPECT_LE(diff, 1e-4f) << GetParam().name;
  fs::remove_all(dir);
}

nn::ModelSpec no_zscore(nn::ModelSpec s) {
  s.zscore = false;
  return s;
}

INSTANTIATE_TEST_SUITE_P(
    Layouts, OnnxRuntime,
    ::testing::Values(RuntimeCase{"relu", spec_of(nn::ModelKind::resnet, 48, 1, 1, nn::ActivationKind::relu)},
                      RuntimeCase{"leaky_relu", spec_of(nn::ModelKind::resnet, 48, 1, 1, nn::ActivationKind::leaky_relu, 0.2f)},
                      RuntimeCase{"elu", spec_of(nn::ModelKind::resnet, 48, 1, 1, nn::ActivationKind::elu, 0.7f)},
                      RuntimeCase{"blocks0", spec_of(nn::ModelKind::resnet, 48, 0, 1, nn::ActivationKind::relu)},
                      RuntimeCase{"blocks2_lpb2", spec_of(nn::ModelKind::resnet, 48, 2, 2, nn::ActivationKind::elu, 1.0f)},
                      RuntimeCase{"simple3", spec_of(nn::ModelKind::simple, 48, 3, 1, nn::ActivationKind::leaky_relu, 0.01f)},
                      RuntimeCase{"no_zscore", no_zscore(spec_of(nn::ModelKind::resnet, 48, 1, 2, nn::ActivationKind::relu))},
                      RuntimeCase{"paper", spec_of(nn::ModelKind::resnet, 1000, 1, 1, nn::ActivationKind::relu)}),
    [](const ::testing::TestParamInfo<RuntimeCase>& case_info) { return std::string(case_info.param.name); });

TEST(OnnxRuntimeCmu, PaperModelMatchesOnRealPoses) {
  REQUIRE_ONNX_RUNTIME();
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  MotionSourceOptions opts;
  opts.mapping_dir = test::source_dir() + "/configs/skeletons";
  // 1,000 real rows: every 3rd frame of the trials in order, so several motions are covered.
  std::vector<float> rows;
  for (const CmuTrial& trial : find_cmu_trials(cmu)) {
    const LoadedMotion motion = load_motion({trial.asf, trial.amc}, opts);
    const EncodedSequence enc = encode_sequence(motion.sequence, PipelineSettings{});
    for (int f = 0; f < enc.frames; f += 3) {
      const auto first = enc.features.begin() + static_cast<std::ptrdiff_t>(f) * kFeatureCount;
      rows.insert(rows.end(), first, first + kFeatureCount);
    }
    if (rows.size() >= 1000u * kFeatureCount) break;
  }
  if (rows.size() > 1000u * kFeatureCount) rows.resize(1000u * kFeatureCount);
  ASSERT_GE(rows.size(), 100u * kFeatureCount) << "real rows";
  const std::string dir = test::temp_dir("onnx-cmu");
  const float diff = compare_with_runtime(dir, make_model(spec_of(nn::ModelKind::resnet, 1000, 1, 1, nn::ActivationKind::relu), rows), rows);
  RecordProperty("max_abs_diff", std::to_string(diff * 1e6f) + "e-6");
  RecordProperty("rows", std::to_string(rows.size() / kFeatureCount));
  EXPECT_LE(diff, 1e-4f) << rows.size() / kFeatureCount << " CMU rows";
  fs::remove_all(dir);
}

// ---------------------------------------------------------------------------------------------
// The live formulations (issue 12): residual and windowed models export with the network's input
// row as the graph's input and the estimate (the residual head inside the graph) as its output.

namespace {

Formulation formulation_of(bool residual, int window, int lookahead = 0) {
  Formulation f;
  f.kind = residual ? Formulation::Kind::kResidual : Formulation::Kind::kPlain;
  f.bound = 0.2;
  f.occluded_bound = 0.5;
  f.window = window;
  f.lookahead = lookahead;
  return f;
}

// The walking figure with a wrist occluded for 12 frames, an elbow every third frame and one
// frame with no joint tracked: the network input rows Denoiser::run_sequence builds (held
// features, flags, padded windows) and its estimates for them.
struct LiveRows {
  std::vector<float> rows, estimate;
};
LiveRows live_rows(const Denoiser& d) {
  PoseSequence s = test::walking_figure(80, 30, 0.7);
  for (int f = 8; f < 20; ++f) s.confidence[PoseSequence::at(f, kRightWrist)] = 0.0f;
  for (int f = 2; f < s.frames; f += 3) s.confidence[PoseSequence::at(f, kLeftElbow)] = 0.0f;
  for (int j = 0; j < kJointCount; ++j) s.confidence[PoseSequence::at(40, j)] = 0.0f;
  const Formulation& f = d.formulation();
  const EncodedSequence enc = encode_sequence(s, d.pipeline());
  std::vector<float> held = enc.features;
  if (f.residual()) hold_occluded(enc.features.data(), enc.occluded.data(), enc.frames, held.data(), f);
  const auto width = static_cast<std::size_t>(f.inputs());
  LiveRows r{std::vector<float>(static_cast<std::size_t>(enc.frames) * width), std::vector<float>(enc.features.size())};
  for (int t = 0; t < enc.frames; ++t)
    window_input(f, held.data(), enc.occluded.data(), enc.frames, t, r.rows.data() + static_cast<std::size_t>(t) * width);
  nn::Workspace ws;
  d.run_sequence(enc.features, enc.occluded, r.estimate, ws);
  return r;
}

struct LiveCase {
  const char* name;
  bool residual;
  int window, lookahead;
  nn::ModelKind kind = nn::ModelKind::resnet;
  bool follow_parent = false;  // with hold bone (the head's following: the graph's follow passes)
};
void PrintTo(const LiveCase& c, std::ostream* os) { *os << c.name; }

}  // namespace

class OnnxRuntimeLive : public ::testing::TestWithParam<LiveCase> {};

// The tolerance: onnxruntime and Eigen sum the products of each Dense in other orders (float,
// relative 6e-8 per operation, over at most 1152 inputs: about 1e-6 on features of about 1 after
// the output de-normalisation), and tanh is evaluated by two implementations (a few ulp); the
// head's bounded tanh terms (slope <= 1) pass these on without growth. 1e-4, as for the paper's
// network above, is a wide margin over the few 1e-6 expected; the measured value is recorded.
TEST_P(OnnxRuntimeLive, MatchesTheDenoisersEstimate) {
  REQUIRE_ONNX_RUNTIME();
  const LiveCase& c = GetParam();
  const std::string dir = test::temp_dir("onnx-live");
  Formulation f = formulation_of(c.residual, c.window, c.lookahead);
  if (c.follow_parent) {
    f.follow_parent = true;
    f.hold = Formulation::Hold::kBone;
  }
  const ModelFile m = test::fitted_formulation_file(test::walking_figure(90), f, 48, 3, 4, 0.05f, "first-frame", c.kind);
  const std::string h5 = dir + "/m.h5", onnx = dir + "/m.onnx", in = dir + "/in.f32", out = dir + "/out.f32";
  save_model(h5, m);
  std::string log;
  ASSERT_EQ(test::run_command(shell_quote(test::posemend_binary()) + " export --model " + shell_quote(h5) + " --onnx " + shell_quote(onnx), &log), 0) << log;
  const Denoiser d(load_model(h5));
  const LiveRows r = live_rows(d);
  write_raw(in, r.rows);
  ASSERT_EQ(test::run_command("node " + shell_quote(onnx_dir() + "/run_onnx.mjs") + " " + shell_quote(onnx) + " " + shell_quote(in) + " " + shell_quote(out) + " " +
                                  std::to_string(f.inputs()),
                              &log),
            0)
      << log;
  EXPECT_NE(log.find("\"output\":[80,112]"), std::string::npos) << log;
  const std::vector<float> theirs = read_raw(out);
  ASSERT_EQ(theirs.size(), r.estimate.size());
  float diff = 0, moved = 0;
  for (std::size_t i = 0; i < theirs.size(); ++i) {
    diff = std::max(diff, std::abs(theirs[i] - r.estimate[i]));
    ASSERT_TRUE(std::isfinite(theirs[i]));
  }
  // Not a trivial identity: the estimate differs from the current frame's input features.
  const std::size_t width = static_cast<std::size_t>(f.inputs()), block = static_cast<std::size_t>(f.current_block() * f.frame_inputs());
  for (std::size_t t = 0; t < 80; ++t)
    for (std::size_t k = 0; k < kFeatureCount; ++k)
      moved = std::max(moved, std::abs(r.estimate[t * kFeatureCount + k] - r.rows[t * width + block + k]));
  EXPECT_GT(moved, 0.01f);
  RecordProperty("max_abs_diff", std::to_string(diff * 1e6f) + "e-6");
  std::printf("%s: ONNX (onnxruntime-node) against Denoiser::run_sequence: %.3g at most (features)\n", c.name, static_cast<double>(diff));
  EXPECT_LE(diff, 1e-4f) << c.name;
  // The metadata names the formulation that builds the rows.
  const auto meta = metadata(parse(onnx_model_bytes(load_model(h5))));
  ASSERT_TRUE(meta.count("formulation"));
  EXPECT_EQ(nlohmann::json::parse(meta.at("formulation")).at("window"), c.window);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Formulations, OnnxRuntimeLive,
                         ::testing::Values(LiveCase{"residual_window4", true, 4, 0}, LiveCase{"residual_window1", true, 1, 0},
                                           LiveCase{"plain_window3", false, 3, 0}, LiveCase{"residual_window3_lookahead1", true, 3, 1},
                                           LiveCase{"sensor_json_shape", true, 9, 0},
                                           LiveCase{"tcn_residual_window9", true, 9, 0, nn::ModelKind::tcn},
                                           LiveCase{"tcn_plain_window5_lookahead2", false, 5, 2, nn::ModelKind::tcn},
                                           LiveCase{"residual_bone_follow_window9", true, 9, 0, nn::ModelKind::resnet, true}),
                         [](const ::testing::TestParamInfo<LiveCase>& case_info) { return std::string(case_info.param.name); });

TEST(OnnxExportCli, HelpAndErrors) {
  const std::string dir = test::temp_dir("onnx-cli");
  const std::string bin = shell_quote(test::posemend_binary());
  std::string out;
  EXPECT_EQ(test::run_command(bin + " export --help", &out), 0);
  EXPECT_NE(out.find("usage: posemend export MODEL.h5 --out FILE [--format artifact|onnx]"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(bin + " export --model " + shell_quote(dir + "/m.h5"), &out), 2);
  EXPECT_NE(out.find("missing required option --out"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(bin + " export --model " + shell_quote(dir + "/nope.h5") + " --onnx " + shell_quote(dir + "/m.onnx"), &out), 1);
  EXPECT_EQ(out, dir + "/nope.h5: error: model file not found\n");
  std::ofstream(dir + "/text.h5") << "not hdf5";
  EXPECT_EQ(test::run_command(bin + " export --model " + shell_quote(dir + "/text.h5") + " --onnx " + shell_quote(dir + "/m.onnx"), &out), 1);
  EXPECT_EQ(out, dir + "/text.h5: error: not an HDF5 file (or unreadable)\n");
  EXPECT_FALSE(fs::exists(dir + "/m.onnx")) << "no file written for a bad model";
  // An unwritable destination: an error naming it, and no temporary left behind.
  save_model(dir + "/m.h5", make_model(spec_of(nn::ModelKind::resnet, 8, 1, 1, nn::ActivationKind::relu), random_rows(10, 4)));
  EXPECT_EQ(test::run_command(bin + " export --model " + shell_quote(dir + "/m.h5") + " --onnx " + shell_quote(dir + "/no/such/dir/m.onnx"), &out), 1);
  EXPECT_NE(out.find(dir + "/no/such/dir/m.onnx: error: the folder '" + dir + "/no/such/dir' does not exist"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(bin + " export --model " + shell_quote(dir + "/m.h5") + " --onnx " + shell_quote(dir + "/m.onnx"), &out), 0) << out;
  EXPECT_TRUE(fs::exists(dir + "/m.onnx"));
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 3u) << "text.h5, m.h5, m.onnx: no temporaries";
  fs::remove_all(dir);
}

}  // namespace test_onnx

#undef REQUIRE_ONNX_RUNTIME
