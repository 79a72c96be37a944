// The browser viewer (infer/viewer) and `posemend view`:
//  - view: bad input is refused naming the file and the JSON path; --no-serve writes a page folder;
//  - the JavaScript pipeline port (infer/viewer/pipeline.js) with onnxruntime-web against the
//    native `posemend denoise` on real recordings (CMU with the noise model, MSR Action3D), within
//    1e-4 on positions and rotations, and its encoding against mocap/pipeline.h (check_port.mjs);
//  - the page in Debian's chromium through playwright-core on a page served by `posemend view`:
//    three skeletons drawn, playing advances the frame counter, in-browser denoising equals the
//    native output; a screenshot in the build folder (browser_test.mjs).
// The port test's model is built, not trained: an exact identity network (relu(x) - relu(-x))
// with every weight and bias perturbed, z-scores fitted on the recording's features, so that
// every parameter shapes the output while the output stays a skeleton. The browser test trains
// a small model on the real CMU set first (about 10 s), so that its page and screenshot show
// real denoising. Tests skip, naming what is
// missing, without ../shared, node, the npm packages (scripts/setup_viewer.sh) or chromium.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>

#include <nlohmann/json.hpp>

#include "core/text.h"
#include "infer/formulation.h"
#include "infer/model_file.h"
#include "mocap/kinect17.h"
#include "mocap/motion_source.h"
#include "mocap/noise.h"
#include "mocap/pipeline.h"
#include "mocap/pose_csv.h"
#include "support/test_models.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

namespace posemend::test_viewer {
namespace {

namespace fs = std::filesystem;
using test::posemend_binary;
using test::run_command;

using test::shell_quote;
std::string viewer_src() { return test::source_dir() + "/infer/viewer"; }
std::string viewer_build() { return POSEMEND_VIEWER_BUILD_DIR; }

// The perturbed identity network described above, written to `path`.
void write_model(const std::string& path, const PoseSequence& fit, const std::string& scale) {
  ModelFile m = test::fitted_resnet_file(fit, 2 * kFeatureCount, 11, 5, scale);
  const Eigen::VectorXf he = m.model.params;  // He-initialised; the residual block keeps a share
  test::make_identity(m.model);
  std::mt19937 rng(6);
  std::normal_distribution<float> perturb(0.0f, 0.01f);
  for (Eigen::Index i = 0; i < m.model.params.size(); ++i) m.model.params[i] += perturb(rng) + 0.05f * he[i];
  m.training = {{"note", "viewer test model: perturbed identity, not trained"}};
  save_model(path, m);
}

// The input of a viewer JSON as a native-convention sequence (occluded joints: confidence 0).
PoseSequence viewer_input(const std::string& path) {
  const nlohmann::json doc = nlohmann::json::parse(read_text_file(path));
  PoseSequence s;
  s.fps = doc["fps"].get<double>();
  s.resize(doc["frames"].get<int>());
  const nlohmann::json& seq = doc["sequences"].contains("input") ? doc["sequences"]["input"] : doc["sequences"]["output"];
  for (int f = 0; f < s.frames; ++f)
    for (int j = 0; j < kJointCount; ++j) {
      const auto& p = seq[static_cast<std::size_t>(f)]["positions"][static_cast<std::size_t>(j)];
      const auto& r = seq[static_cast<std::size_t>(f)]["rotations"][static_cast<std::size_t>(j)];
      const std::size_t i = PoseSequence::at(f, j);
      s.position_m[i] = Vec3(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      s.rotation[i] = Quat(r[3].get<double>(), r[0].get<double>(), r[1].get<double>(), r[2].get<double>());
      s.confidence[i] = 1.0f;
    }
  for (int f = 0; f < s.frames; ++f)
    for (const auto& j : doc["occluded"][static_cast<std::size_t>(f)]) s.confidence[PoseSequence::at(f, j.get<int>())] = 0.0f;
  if (doc.value("convention", "native") == "unity") s = with_convention(s, Convention::kUnity);  // the mirror is its own inverse
  return s;
}

void write_f32(const std::string& path, const std::vector<float>& v) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
}

// Empty if node and the viewer's npm packages are there; else what is missing.
std::string missing_node_packages(const std::vector<std::string>& packages) {
  std::string out;
  if (run_command("node --version", &out) != 0) return "node is not on PATH";
  for (const auto& p : packages)
    if (!fs::exists(viewer_src() + "/node_modules/" + p + "/package.json"))
      return p + " is not installed in " + viewer_src() + " (run scripts/setup_viewer.sh)";
  return "";
}

std::string missing_built_viewer() {
  for (const char* f : {"index.html", "viewer.bundle.js", "vendor/ort-wasm-simd-threaded.wasm"}) {
    const std::string path = (fs::path(viewer_build()) / f).string();
    if (!fs::exists(path)) return "the viewer is not built (no " + path + "; run scripts/setup_viewer.sh and build again)";
  }
  return "";
}

// A folder with a model (h5 + onnx) and denoised recordings, made with the posemend binary.
class Recordings : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::temp_dir("viewer"); }
  void TearDown() override { fs::remove_all(dir_); }

  // The CMU trial 02_01 (walking) at 30 Hz, or "" when ../shared lacks it.
  bool load_cmu() {
    asf_ = test::shared_path("data/cmu/subjects/02/02.asf");
    amc_ = test::shared_path("data/cmu/subjects/02/02_01.amc");
    if (asf_.empty() || amc_.empty()) return false;
    MotionSourceOptions o;
    o.mapping_dir = test::source_dir() + "/configs/skeletons";
    cmu_ = resample(load_motion({asf_, amc_}, o).sequence, 30.0);
    return true;
  }
  void make_model(const std::string& scale = "first-frame") {
    model_ = dir_ + "/model.h5";
    onnx_ = dir_ + "/model.onnx";
    write_model(model_, cmu_, scale);
    std::string out;
    ASSERT_EQ(run_command(posemend_binary() + " export --model " + shell_quote(model_) + " --onnx " + shell_quote(onnx_), &out), 0) << out;
  }
  // The live formulation (configs/sensor.json's: residual, a causal window; here K = 4 and a
  // small width), z-scores fitted on the recording's network input rows, untrained; h5 + onnx.
  // `hold`: how occluded positions are held (the port builds the held rows itself).
  void make_live_model(Formulation::Hold hold = Formulation::Hold::kValue, bool project_bones = false, const FilterSettings& filter = {}) {
    model_ = dir_ + "/live.h5";
    onnx_ = dir_ + "/live.onnx";
    Formulation f;
    f.kind = Formulation::Kind::kResidual;
    f.bound = 0.2;
    f.occluded_bound = 0.5;
    f.window = 4;
    f.hold = hold;
    f.project_bones = project_bones;
    f.filter = filter;
    ModelFile m = test::fitted_formulation_file(cmu_, f, 64, 13, 7);
    m.training = {{"note", "viewer test model: residual window 4, not trained"}};
    save_model(model_, m);
    std::string out;
    ASSERT_EQ(run_command(posemend_binary() + " export --model " + shell_quote(model_) + " --onnx " + shell_quote(onnx_), &out), 0) << out;
  }
  // A model trained on the real CMU set (prepare, then configs/fast.json cut to 2 folds of 3
  // epochs: about 10 s), so that the browser shows real denoising; h5 + onnx as make_model.
  void train_model() {
    const std::string cmu = test::shared_dir() + "/data/cmu";
    model_ = dir_ + "/run/model.h5";
    onnx_ = dir_ + "/model.onnx";
    std::string out;
    ASSERT_EQ(run_command(posemend_binary() + " prepare --cmu " + shell_quote(cmu) + " --out " + shell_quote(dir_ + "/cmu.h5"), &out), 0) << out;
    ASSERT_EQ(run_command(posemend_binary() + " train --config " + shell_quote(test::source_dir() + "/configs/fast.json") +
                              " --set /epochs=3 --set /cross_validation/folds=2 --data " + shell_quote(dir_ + "/cmu.h5") + " --out " +
                              shell_quote(dir_ + "/run") + " --quiet",
                          &out),
              0)
        << out;
    ASSERT_EQ(run_command(posemend_binary() + " export --model " + shell_quote(model_) + " --onnx " + shell_quote(onnx_), &out), 0) << out;
  }
  // posemend denoise on the CMU trial with the noise model, --compare, into dir_/NAME.
  std::string denoise_cmu(const std::string& name, const std::string& extra) {
    const std::string out_path = dir_ + "/" + name;
    std::string out;
    EXPECT_EQ(run_command(posemend_binary() + " denoise --model " + shell_quote(model_) + " " + shell_quote(asf_) + " " + shell_quote(amc_) +
                              " --fps 30 --corrupt both --seed 3 --compare --format json --out " + shell_quote(out_path) + " " + extra,
                          &out),
              0)
        << out;
    return out_path;
  }

  // What the port tests need: CMU 02_01 (loaded), the MSR recording, onnxruntime-web; "" or
  // what is missing.
  std::string missing_port_inputs() {
    if (!load_cmu()) return "shared data not found: " + test::shared_dir() + "/data/cmu/subjects/02 (set POSEMEND_SHARED)";
    msr_ = test::shared_path("data/kinect/msr-action3d/a01_s01_e01_skeleton3D.txt");
    if (msr_.empty()) return "shared data not found: " + test::shared_dir() + "/data/kinect/msr-action3d";
    return missing_node_packages({"onnxruntime-web"});
  }
  // The port tests' recordings: CMU 02_01 denoised with filters none, sg, sg-causal (running
  // median) and none in the Unity convention (dir_/PREFIX_*.json), and the MSR recording.
  std::array<std::string, 4> denoise_port_recordings(const std::string& prefix) {
    std::array<std::string, 4> r = {denoise_cmu(prefix + "_none.json", "--filter none"), denoise_cmu(prefix + "_sg.json", "--filter sg"),
                                    denoise_cmu(prefix + "_causal.json", "--filter sg-causal --scale running-median"),
                                    denoise_cmu(prefix + "_unity.json", "--filter none --convention unity")};
    denoise_msr();
    return r;
  }
  // posemend denoise on the MSR recording (running median, no filter) into dir_/msr.json.
  void denoise_msr() {
    std::string out;
    ASSERT_EQ(run_command(posemend_binary() + " denoise --model " + shell_quote(model_) + " " + shell_quote(msr_) +
                              " --compare --format json --filter none --scale running-median --out " + shell_quote(dir_ + "/msr.json"),
                          &out),
              0)
        << out;
  }

  // What the browser tests need, "" or what is missing (CMU 02_01 is loaded).
  std::string missing_browser_inputs() {
    if (!load_cmu()) return "shared data not found: " + test::shared_dir() + "/data/cmu/subjects/02 (set POSEMEND_SHARED)";
    if (std::string m = missing_node_packages({"onnxruntime-web", "playwright-core", "three"}); !m.empty()) return m;
    if (std::string m = missing_built_viewer(); !m.empty()) return m;
    if (!fs::exists("/usr/bin/chromium")) return "/usr/bin/chromium is not installed (run scripts/setup_viewer.sh)";
    return "";
  }
  // browser_test.mjs on CMU 02_01 denoised with model_ (filters none and sg, dir_/PREFIX*.json),
  // its screenshot in the build's test folder as `shot_name`.
  void run_browser_test(const std::string& prefix, const std::string& shot_name) {
    const std::string none = denoise_cmu(prefix + ".json", "--filter none");
    const std::string sg = denoise_cmu(prefix + "_sg.json", "--filter sg");
    const std::string shot = std::string(POSEMEND_ARTIFACT_DIR) + "/" + shot_name;
    fs::remove(shot);
    std::string out;
    const int rc = run_command("node " + shell_quote(test::source_dir() + "/tests/viewer/browser_test.mjs") + " --posemend " + shell_quote(posemend_binary()) +
                                   " --json " + shell_quote(none) + " --json-sg " + shell_quote(sg) + " --onnx " + shell_quote(onnx_) + " --screenshot " + shell_quote(shot),
                               &out);
    std::printf("%s", out.c_str());
    if (rc == 77) GTEST_SKIP() << out;
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("0 failed"), std::string::npos) << out;
    EXPECT_TRUE(fs::is_regular_file(shot) && fs::file_size(shot) > 10000) << shot;
    std::printf("screenshot: %s\n", shot.c_str());
  }

  std::string dir_, asf_, amc_, model_, onnx_, msr_;
  PoseSequence cmu_;
};

// ---------------------------------------------------------------------------------------------
// posemend view

TEST(ViewCommand, RefusesWhatIsNotAViewerJsonNamingTheFileAndThePath) {
  const std::string dir = test::temp_dir("view-bad");
  const std::string view = posemend_binary() + " view ";
  std::string out;
  EXPECT_EQ(run_command(view + shell_quote(dir + "/none.json") + " --no-serve --out " + shell_quote(dir + "/page"), &out), 1);
  EXPECT_NE(out.find(dir + "/none.json: error: cannot open file"), std::string::npos) << out;

  write_file_atomically(dir + "/text.json", "frame,joint\n");
  EXPECT_EQ(run_command(view + shell_quote(dir + "/text.json") + " --no-serve --out " + shell_quote(dir + "/page"), &out), 1);
  EXPECT_NE(out.find(dir + "/text.json:1:2: error: invalid JSON: syntax error"), std::string::npos) << out;
  EXPECT_NE(out.find("expected a posemend-viewer document"), std::string::npos) << out;

  write_file_atomically(dir + "/other.json", R"({"format": "something-else", "frames": 1})");
  EXPECT_EQ(run_command(view + shell_quote(dir + "/other.json") + " --no-serve --out " + shell_quote(dir + "/page"), &out), 1);
  EXPECT_NE(out.find(dir + "/other.json: error: /format: expected \"posemend-viewer\""), std::string::npos) << out;

  // A real document with one joint missing in frame 1.
  nlohmann::json frame = {{"positions", nlohmann::json::array()}, {"rotations", nlohmann::json::array()}};
  for (int j = 0; j < kJointCount; ++j) {
    frame["positions"].push_back({0.0, 1.0, 0.0});
    frame["rotations"].push_back({0.0, 0.0, 0.0, 1.0});
  }
  nlohmann::json doc = {{"format", "posemend-viewer"}, {"format_version", 1}, {"fps", 30}, {"frames", 2},
                        {"sequences", {{"output", {frame, frame}}}}, {"occluded", {nlohmann::json::array(), {3}}}};
  doc["sequences"]["output"][1]["positions"].erase(16);
  write_file_atomically(dir + "/short.json", doc.dump());
  EXPECT_EQ(run_command(view + shell_quote(dir + "/short.json") + " --no-serve --out " + shell_quote(dir + "/page"), &out), 1);
  EXPECT_NE(out.find(dir + "/short.json: error: /sequences/output/1/positions: expected 17 joints"), std::string::npos) << out;
  doc["sequences"]["output"][1] = frame;
  doc["occluded"][1] = {17};
  write_file_atomically(dir + "/occ.json", doc.dump());
  EXPECT_EQ(run_command(view + shell_quote(dir + "/occ.json") + " --no-serve --out " + shell_quote(dir + "/page"), &out), 1);
  EXPECT_NE(out.find(dir + "/occ.json: error: /occluded/1: expected a list of joint indices 0..16"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/page")) << "nothing is written for bad input";

  // Usage.
  EXPECT_EQ(run_command(view, &out), 2);
  EXPECT_NE(out.find("posemend view: no input, expected FILE.json"), std::string::npos) << out;
  EXPECT_EQ(run_command(view + shell_quote(dir + "/occ.json") + " --no-serve", &out), 2);
  EXPECT_NE(out.find("--no-serve writes the page folder only: give --out DIR"), std::string::npos) << out;
  EXPECT_EQ(run_command(view + shell_quote(dir + "/occ.json") + " --port 70000", &out), 2);
  EXPECT_NE(out.find("--port: 70000 is out of range, expected 0 to 65535"), std::string::npos) << out;
  fs::remove_all(dir);
}

TEST_F(Recordings, ViewWritesAPageFolderThatOpensFromFile) {
  if (const std::string m = missing_built_viewer(); !m.empty()) GTEST_SKIP() << m;
  // Synthetic (no ../shared needed): the walking figure with two joints occluded.
  cmu_ = test::walking_figure(40);
  make_model();
  PoseSequence occluded = cmu_;
  occluded.confidence[PoseSequence::at(5, kLeftWrist)] = 0.0f;
  occluded.confidence[PoseSequence::at(6, kLeftWrist)] = 0.0f;
  write_pose_csv(occluded, dir_ + "/walk.csv", Convention::kNative);
  std::string out;
  ASSERT_EQ(run_command(posemend_binary() + " denoise --model " + shell_quote(model_) + " " + shell_quote(dir_ + "/walk.csv") + " --compare --out " +
                            shell_quote(dir_ + "/walk.json"),
                        &out),
            0)
      << out;
  ASSERT_EQ(run_command(posemend_binary() + " view " + shell_quote(dir_ + "/walk.json") + " --no-serve --out " + shell_quote(dir_ + "/page"), &out), 0) << out;
  EXPECT_NE(out.find("open file://" + dir_ + "/page/index.html"), std::string::npos) << out;
  for (const char* f : {"index.html", "style.css", "viewer.bundle.js", "vendor/ort.wasm.min.js", "vendor/ort-wasm-simd-threaded.wasm",
                        "data/walk.json", "recording.js"})
    EXPECT_TRUE(fs::is_regular_file(dir_ + "/page/" + f)) << f;
  EXPECT_EQ(read_text_file(dir_ + "/page/data/walk.json"), read_text_file(dir_ + "/walk.json"));
  EXPECT_EQ(fs::file_size(dir_ + "/page/vendor/ort-wasm-simd-threaded.wasm"), fs::file_size(viewer_build() + "/vendor/ort-wasm-simd-threaded.wasm"));
  const std::string script = read_text_file(dir_ + "/page/recording.js");
  EXPECT_EQ(script.rfind("window.posemendRecording = {\"name\": \"walk.json\", \"data\": {", 0), 0u) << script.substr(0, 80);
  // The embedded document is the file itself.
  const std::string body = script.substr(script.find("\"data\": ") + 8, script.size() - script.find("\"data\": ") - 8 - 3);
  EXPECT_EQ(nlohmann::json::parse(body), nlohmann::json::parse(read_text_file(dir_ + "/walk.json")));
}

// ---------------------------------------------------------------------------------------------
// The JavaScript port against the native pipeline

TEST_F(Recordings, JavaScriptPortWithOnnxRuntimeWebEqualsNativeDenoising) {
  if (const std::string m = missing_port_inputs(); !m.empty()) GTEST_SKIP() << m;
  make_model();
  const auto [none, sg, causal, unity] = denoise_port_recordings("cmu");
  std::string out;
  // The paper's CSV (full precision), with the noise model's occlusions and displacements.
  PoseSequence corrupted;
  corrupt_sequence_world(cmu_, corrupted, WorldNoiseParams{}, NoiseVariant::kBoth, 9);
  write_pose_csv(corrupted, dir_ + "/cmu.csv", Convention::kNative);
  ASSERT_EQ(run_command(posemend_binary() + " denoise --model " + shell_quote(model_) + " " + shell_quote(dir_ + "/cmu.csv") +
                            " --format json --filter sg --out " + shell_quote(dir_ + "/csv.json"),
                        &out),
            0)
      << out;
  // The native encoding of exactly what the JSON holds (its numbers are rounded to 1e-6).
  const PipelineSettings first_frame{};
  const PipelineSettings running{WaistAlignment::kFull, ScaleMode::kRunningMedian};
  write_f32(dir_ + "/cmu_features.f32", encode_sequence(viewer_input(none), first_frame).features);
  write_f32(dir_ + "/msr_features.f32", encode_sequence(viewer_input(dir_ + "/msr.json"), running).features);
  const nlohmann::json cases = nlohmann::json::array({
      {{"name", "cmu 02_01, both noises, filter none"}, {"json", none}, {"filter", "none"}, {"features", dir_ + "/cmu_features.f32"}},
      {{"name", "cmu 02_01, filter sg"}, {"json", sg}, {"filter", "sg"}},
      {{"name", "cmu 02_01, filter sg-causal, running median"}, {"json", causal}, {"filter", "sg-causal"}, {"scale", "running-median"}},
      {{"name", "cmu 02_01, unity convention"}, {"json", unity}, {"filter", "none"}},
      {{"name", "cmu 02_01 as the paper's CSV, filter sg"}, {"json", dir_ + "/csv.json"}, {"csv", dir_ + "/cmu.csv"}, {"filter", "sg"}},
      {{"name", "msr a01_s01_e01, running median"}, {"json", dir_ + "/msr.json"}, {"filter", "none"}, {"scale", "running-median"},
       {"features", dir_ + "/msr_features.f32"}},
  });
  write_file_atomically(dir_ + "/cases.json", cases.dump(1));
  const int rc = run_command("node " + shell_quote(test::source_dir() + "/tests/viewer/check_port.mjs") + " " + shell_quote(onnx_) + " " + shell_quote(dir_ + "/cases.json"), &out);
  std::printf("%s", out.c_str());
  EXPECT_EQ(rc, 0) << out;
  // Every case reported, and the recordings had occluded joints to encode.
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 7) << out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("\"occluded_joints\":(\\d+)"))) << out;
  EXPECT_GT(std::stoi(m[1]), 0);
}

// The live model (issue 12): the port builds the residual windowed rows itself (the causal hold of
// occluded features, here the bone hold of configs/sensor.json; the visibility flags; the window
// padded at the start), the exported graph applies the residual head, the port projects the
// bones onto the recording's lengths (project_bones, as configs/sensor.json), and the result is native `posemend denoise`'s within check_port's
// 1e-4: the same float network in another runtime (sums in another order, about 1e-6) and the
// JSON's rounding to 1e-6, as for the paper's model above.
TEST_F(Recordings, JavaScriptPortRunsAnExportedLiveModelLikeNativeDenoising) {
  if (const std::string m = missing_port_inputs(); !m.empty()) GTEST_SKIP() << m;
  FilterSettings own;  // the model's own filter, as configs/sensor.json's (4 Hz, beta 64)
  own.kind = FilterSettings::Kind::kOneEuro;
  own.one_euro = {4.0, 64.0, 1.0};
  make_live_model(Formulation::Hold::kBone, true, own);
  const auto [none, sg, causal, unity] = denoise_port_recordings("live");
  const std::string model_filter = denoise_cmu("live_own.json", "");
  std::string out;
  const nlohmann::json cases = nlohmann::json::array({
      {{"name", "live: cmu 02_01, the model's own filter (one-euro)"}, {"json", model_filter}, {"filter", "model"}},
      {{"name", "live: cmu 02_01, both noises, filter none"}, {"json", none}, {"filter", "none"}},
      {{"name", "live: cmu 02_01, filter sg"}, {"json", sg}, {"filter", "sg"}},
      {{"name", "live: cmu 02_01, filter sg-causal, running median"}, {"json", causal}, {"filter", "sg-causal"}, {"scale", "running-median"}},
      {{"name", "live: cmu 02_01, unity convention"}, {"json", unity}, {"filter", "none"}},
      {{"name", "live: msr a01_s01_e01, running median"}, {"json", dir_ + "/msr.json"}, {"filter", "none"}, {"scale", "running-median"}},
  });
  write_file_atomically(dir_ + "/cases.json", cases.dump(1));
  const int rc = run_command("node " + shell_quote(test::source_dir() + "/tests/viewer/check_port.mjs") + " " + shell_quote(onnx_) + " " + shell_quote(dir_ + "/cases.json"), &out);
  std::printf("%s", out.c_str());
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 7) << out;
  EXPECT_NE(out.find("\"formulation\":{\"kind\":\"residual\",\"window\":4,\"lookahead\":0,\"hold\":\"bone\",\"projectBones\":true,"
                     "\"filter\":{\"kind\":\"one-euro\",\"window\":7,\"order\":2,\"minCutoffHz\":4,\"beta\":64,\"dCutoffHz\":1}}"),
            std::string::npos)
      << out;
  // The filter did something: the model's own output is not the unfiltered one.
  EXPECT_NE(nlohmann::json::parse(read_text_file(model_filter)).at("sequences").at("output"),
            nlohmann::json::parse(read_text_file(none)).at("sequences").at("output"));
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("\"occluded_joints\":(\\d+)"))) << out;
  EXPECT_GT(std::stoi(m[1]), 0);
}

// ---------------------------------------------------------------------------------------------
// The page in a real browser

TEST_F(Recordings, PageInChromiumDrawsThreeSkeletonsPlaysAndDenoisesLikeTheNativeCode) {
  if (const std::string m = missing_browser_inputs(); !m.empty()) GTEST_SKIP() << m;
  train_model();
  run_browser_test("02_01_both", "viewer_screenshot.png");
}

// The same page with an exported live model (residual, window 4, untrained): the page reads the
// formulation from the model's metadata and its in-browser denoising equals the native output
// within 1e-4, with filters none and sg (with the value hold; the node test above has the bone one).
TEST_F(Recordings, PageInChromiumDenoisesWithAnExportedLiveModelLikeTheNativeCode) {
  if (const std::string m = missing_browser_inputs(); !m.empty()) GTEST_SKIP() << m;
  make_live_model();
  run_browser_test("02_01_live", "viewer_screenshot_live.png");
}

}  // namespace
}  // namespace posemend::test_viewer
