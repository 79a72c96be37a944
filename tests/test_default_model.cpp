// The default model that ships in the repository (models/live.pmd, its card
// models/MODEL_CARD.md; infer/default_model.h): the file opens, stays within issue 14's
// 1.5 MB, is the formulation and architecture its card states, and denoises the synthetic Kinect v2
// walk of tests/data/walk without NaN; `denoise` and `stream` without --model use it and give the
// bytes they give with --model naming it; $POSEMEND_MODEL, the installed copy and the source
// tree's are looked for in that order, and a missing one is a clear error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "infer/artifact.h"
#include "infer/posemend.h"
#include "infer/default_model.h"
#include "infer/denoiser.h"
#include "core/error.h"
#include "infer/sensor_json.h"
#include "mocap/motion_source.h"
#include "mocap/pose_csv.h"
#include "core/text.h"
#include "support/test_support.h"

namespace posemend::test_default_model {
namespace {

namespace fs = std::filesystem;
using test::posemend_binary;
using test::run_command;

std::string shipped_model() { return test::source_dir() + "/models/live.pmd"; }
std::string model_card() { return test::source_dir() + "/models/MODEL_CARD.md"; }
std::string walk_fixture() { return test::test_data("walk/walk_kinect_v2.txt"); }
using test::shell_quote;
// A command line with $POSEMEND_MODEL unset, whatever the environment of the tests holds.
std::string without_env(const std::string& cmd) { return "env -u POSEMEND_MODEL " + cmd; }

// The artifact's JSON header (infer/artifact.h: bytes 16 to 16 + H).
nlohmann::json artifact_header(const std::string& path) {
  const std::string bytes = read_text_file(path);
  EXPECT_GE(bytes.size(), kArtifactPreambleBytes);
  std::uint32_t h = 0;
  for (int i = 3; i >= 0; --i) h = h << 8 | static_cast<unsigned char>(bytes[12 + static_cast<std::size_t>(i)]);
  return nlohmann::json::parse(bytes.substr(kArtifactPreambleBytes, h));
}

// The card's machine-checked block: the one ```json fence after "## Formulation and architecture".
nlohmann::json card_block() {
  const std::string card = read_text_file(model_card());
  const std::size_t section = card.find("## Formulation and architecture");
  EXPECT_NE(section, std::string::npos) << model_card() << " has no 'Formulation and architecture' section";
  const std::size_t start = card.find("```json\n", section);
  const std::size_t end = card.find("```", start + 8);
  EXPECT_NE(start, std::string::npos);
  EXPECT_NE(end, std::string::npos);
  return nlohmann::json::parse(card.substr(start + 8, end - start - 8));
}

// Every number of the paper's CSV written by denoise, checked finite; returns the frame count.
int finite_frames_of_csv(const std::string& path) {
  const PoseSequence s = read_pose_csv(path).sequence;
  for (std::size_t i = 0; i < s.position_m.size(); ++i) {
    EXPECT_TRUE(s.position_m[i].allFinite()) << path << ": position " << i;
    EXPECT_TRUE(s.rotation[i].coeffs().allFinite()) << path << ": rotation " << i;
  }
  return s.frames;
}

TEST(DefaultModelFile, IsSmallAndWhatItsCardSays) {
  ASSERT_TRUE(fs::is_regular_file(shipped_model())) << shipped_model() << " is not in the source tree (scripts/train_default.sh --install)";
  const auto bytes = fs::file_size(shipped_model());
  EXPECT_LE(bytes, 1500000u) << "issue 14: the shipped model must stay within 1.5 MB, or it is not shipped";
  const Artifact a = read_artifact_file(shipped_model());  // every check of the reader
  EXPECT_EQ(a.precision, ArtifactPrecision::kFp16);
  const nlohmann::json header = artifact_header(shipped_model());
  const nlohmann::json card = card_block();
  EXPECT_EQ(header.at("architecture"), card.at("architecture")) << "the card's architecture is not the file's";
  EXPECT_EQ(header.at("formulation"), card.at("formulation")) << "the card's formulation is not the file's";
  EXPECT_EQ(header.at("precision"), card.at("precision"));
  EXPECT_EQ(header.at("pipeline").at("fps"), card.at("fps"));
  // And what configs/sensor.json, the live model, trains: the residual window of 9 frames.
  EXPECT_EQ(a.model.formulation.describe(), card.at("formulation_describe").get<std::string>());
  // The card states the file's size in bytes.
  EXPECT_NE(read_text_file(model_card()).find(std::to_string(bytes) + " bytes"), std::string::npos)
      << "the card does not state the file's size, " << bytes << " bytes";
}

TEST(DefaultModelFile, DenoisesTheWalkFixtureWithoutNaN) {
  MotionSourceOptions o;
  o.layout = "kinect-v2";
  o.mapping_dir = test::source_dir() + "/configs/skeletons";
  const PoseSequence walk = load_any_motion({walk_fixture()}, o).sequence;
  ASSERT_EQ(walk.frames, 90);
  const Denoiser d = Denoiser::load(shipped_model());
  FilterSettings none;
  none.kind = FilterSettings::Kind::kNone;
  const PoseSequence out = d.denoise(walk, none);
  ASSERT_EQ(out.frames, walk.frames);
  double moved = 0;
  for (std::size_t i = 0; i < out.position_m.size(); ++i) {
    ASSERT_TRUE(out.position_m[i].allFinite()) << "joint-frame " << i;
    ASSERT_TRUE(out.rotation[i].coeffs().allFinite()) << "joint-frame " << i;
    moved = std::max(moved, (out.position_m[i] - walk.position_m[i]).norm());
  }
  EXPECT_GT(moved, 0.0) << "the network changed nothing";
  EXPECT_LT(moved, 1.0) << "a joint moved more than 1 m: not a denoised walk";
}

// The engines' library runs the shipped file too (ABI 4): it opens as the live formulation and
// streams the walk fixture as StreamDenoiser does, within float rounding (the C frames are floats).
TEST(DefaultModelFile, StreamsThroughTheCLibraryLikeStreamDenoiser) {
  MotionSourceOptions o;
  o.layout = "kinect-v2";
  o.mapping_dir = test::source_dir() + "/configs/skeletons";
  const PoseSequence walk = load_any_motion({walk_fixture()}, o).sequence;
  posemend_model* model = nullptr;
  ASSERT_EQ(posemend_model_open(shipped_model().c_str(), &model), POSEMEND_OK) << posemend_last_error();
  std::int32_t window = 0, residual = 0;
  EXPECT_EQ(posemend_model_window(model, &window), POSEMEND_OK);
  EXPECT_EQ(posemend_model_is_residual(model, &residual), POSEMEND_OK);
  EXPECT_EQ(window, 9);
  EXPECT_EQ(residual, 1);
  posemend_options options;
  ASSERT_EQ(posemend_options_default(&options), POSEMEND_OK);
  options.filter = POSEMEND_FILTER_NONE;
  posemend_stream* stream = nullptr;
  ASSERT_EQ(posemend_stream_create(model, &options, &stream), POSEMEND_OK) << posemend_last_error();
  FilterSettings none;
  none.kind = FilterSettings::Kind::kNone;
  const Denoiser denoiser = Denoiser::load(shipped_model());
  StreamDenoiser reference(denoiser, none);
  double worst = 0;
  for (int f = 0; f < walk.frames; ++f) {
    // The same float-rounded frame into both.
    posemend_joint in[kJointCount], out[kJointCount];
    Vec3 pos[kJointCount], ref_pos[kJointCount];
    Quat rot[kJointCount], ref_rot[kJointCount];
    float conf[kJointCount];
    for (int j = 0; j < kJointCount; ++j) {
      const auto i = PoseSequence::at(f, j);
      const Eigen::Vector4d xyzw = walk.rotation[i].coeffs();
      for (int k = 0; k < 3; ++k) in[j].position[k] = static_cast<float>(walk.position_m[i][k]);
      for (int k = 0; k < 4; ++k) in[j].rotation[k] = static_cast<float>(xyzw[k]);
      in[j].confidence = conf[j] = walk.confidence[i];
      pos[j] = Vec3(in[j].position[0], in[j].position[1], in[j].position[2]);
      rot[j] = Quat(in[j].rotation[3], in[j].rotation[0], in[j].rotation[1], in[j].rotation[2]);
    }
    ASSERT_EQ(posemend_stream_push(stream, in, out), POSEMEND_OK) << "frame " << f << ": " << posemend_last_error();
    reference.push(pos, rot, conf, ref_pos, ref_rot);
    for (int j = 0; j < kJointCount; ++j)
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(double{out[j].position[k]} - ref_pos[j][k]));
  }
  posemend_stream_destroy(stream);
  posemend_model_close(model);
  // The same computation on the same inputs: only the final rounding of the output to float
  // (~6e-8 m at 1 m) separates them.
  EXPECT_LT(worst, 1e-6);
}

// posemend denoise without --model: the default model, said on stderr; the same bytes as with it.
TEST(DefaultModelCli, DenoiseWithoutModelUsesTheShippedFile) {
  const std::string dir = test::temp_dir("default-model-denoise");
  const std::string in = shell_quote(walk_fixture()) + " --layout kinect-v2 --filter sg-causal --convention native";
  std::string out;
  ASSERT_EQ(run_command(without_env(shell_quote(posemend_binary()) + " denoise " + in + " --out " + shell_quote(dir + "/default.csv")), &out), 0) << out;
  EXPECT_NE(out.find("no --model: the default model "), std::string::npos) << out;
  EXPECT_NE(out.find("live.pmd"), std::string::npos) << out;
  ASSERT_EQ(run_command(shell_quote(posemend_binary()) + " denoise --model " + shell_quote(shipped_model()) + " " + in + " --out " + shell_quote(dir + "/given.csv"), &out), 0)
      << out;
  EXPECT_EQ(out.find("no --model"), std::string::npos) << out;
  EXPECT_EQ(finite_frames_of_csv(dir + "/default.csv"), 90);
  EXPECT_EQ(read_text_file(dir + "/default.csv"), read_text_file(dir + "/given.csv")) << "the default model is not the shipped file";
  // $POSEMEND_MODEL decides when set: a missing file is an error, not a fall-back.
  EXPECT_EQ(run_command("POSEMEND_MODEL=" + shell_quote(dir + "/none.pmd") + " " + shell_quote(posemend_binary()) + " denoise " + in + " --out " +
                            shell_quote(dir + "/env.csv"), &out), 1) << out;
  EXPECT_NE(out.find("none.pmd: error: no such file (named by $POSEMEND_MODEL)"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/env.csv"));
  ASSERT_EQ(run_command(without_env(shell_quote(posemend_binary()) + " denoise --help"), &out), 0) << out;
  EXPECT_NE(out.find("omitted: the"), std::string::npos) << out;
  EXPECT_NE(out.find("live.pmd"), std::string::npos) << out;
  fs::remove_all(dir);
}

// posemend stream without --model: the same frames as with --model naming the shipped file.
TEST(DefaultModelCli, StreamWithoutModelUsesTheShippedFile) {
  const std::string dir = test::temp_dir("default-model-stream");
  const std::string in = " --layout kinect-v2 --filter sg-causal < " + shell_quote(walk_fixture());
  std::string out;
  // Frames to a file; the notes and the latency report (stderr) to the captured output.
  auto frames_to = [](const std::string& cmd, const std::string& file) { return "{ " + cmd + " > " + shell_quote(file) + "; }"; };
  ASSERT_EQ(run_command(frames_to(without_env(shell_quote(posemend_binary()) + " stream" + in), dir + "/default.txt"), &out), 0) << out;
  EXPECT_NE(out.find("posemend stream: no --model: the default model "), std::string::npos) << out;
  ASSERT_EQ(run_command(frames_to(shell_quote(posemend_binary()) + " stream --model " + shell_quote(shipped_model()) + in, dir + "/given.txt"), &out), 0)
      << out;
  const std::string got = read_text_file(dir + "/default.txt");
  EXPECT_EQ(got, read_text_file(dir + "/given.txt"));
  std::istringstream lines(got);
  std::string line;
  int frames = 0;
  while (std::getline(lines, line)) {
    ++frames;
    EXPECT_EQ(line.find("nan"), std::string::npos) << "frame " << frames;
  }
  EXPECT_EQ(frames, 90);
  ASSERT_EQ(run_command(without_env(shell_quote(posemend_binary()) + " stream --help"), &out), 0) << out;
  EXPECT_NE(out.find("live.pmd"), std::string::npos) << out;
  fs::remove_all(dir);
}

// The order of infer/default_model.h, on files in a temporary folder.
TEST(DefaultModelSearch, EnvThenInstalledThenSourceTree) {
  const std::string dir = test::temp_dir("default-model-search");
  for (const char* f : {"env.pmd", "installed.pmd", "source.pmd"}) write_file_atomically(dir + "/" + f, "x");
  DefaultModelSearch s;
  s.env_value = dir + "/env.pmd";
  s.installed = {dir + "/missing/live.pmd", dir + "/installed.pmd"};
  s.source = dir + "/source.pmd";
  EXPECT_EQ(resolve_default_model(s).path, dir + "/env.pmd");
  EXPECT_EQ(resolve_default_model(s).origin, "$POSEMEND_MODEL");
  s.env_value.clear();
  EXPECT_EQ(resolve_default_model(s).path, dir + "/installed.pmd");
  EXPECT_EQ(resolve_default_model(s).origin, "installed");
  s.installed = {dir + "/missing/live.pmd", dir};  // a folder is not a model file
  EXPECT_EQ(resolve_default_model(s).path, dir + "/source.pmd");
  EXPECT_EQ(resolve_default_model(s).origin, "source tree");
  s.source = dir + "/gone.pmd";
  try {
    resolve_default_model(s);
    ADD_FAILURE() << "no error without any model";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("live.pmd: error: no default model found"), std::string::npos) << m;
    EXPECT_NE(m.find(dir + "/missing/live.pmd"), std::string::npos) << m;
    EXPECT_NE(m.find(dir + "/gone.pmd"), std::string::npos) << m;
    EXPECT_NE(m.find("give --model FILE"), std::string::npos) << m;
  }
  s.env_value = dir + "/nothing.pmd";
  EXPECT_THROW(resolve_default_model(s), InputError);
  fs::remove_all(dir);
}

// This build's search ends at the source tree's copy, which exists.
TEST(DefaultModelSearch, ThisBuildFindsTheSourceTreesCopy) {
  const DefaultModelSearch s = default_model_search();
  EXPECT_EQ(fs::weakly_canonical(s.source), fs::weakly_canonical(shipped_model()));
  ASSERT_FALSE(s.installed.empty());
  EXPECT_EQ(s.installed.back().filename(), "live.pmd");
}

// `cmake --install` puts the model beside the CLI, which then finds it there (not the source tree's).
TEST(DefaultModelInstall, InstalledCliUsesTheInstalledCopy) {
  const std::string dir = test::temp_dir("default-model-install");
  const std::string prefix = dir + "/prefix";
  std::string out;
  ASSERT_EQ(run_command(shell_quote(POSEMEND_CMAKE_COMMAND) + " --install " + shell_quote(POSEMEND_CAPI_BUILD_DIR) + " --prefix " + shell_quote(prefix), &out), 0) << out;
  const std::string installed = prefix + "/share/posemend/live.pmd";
  ASSERT_TRUE(fs::is_regular_file(installed)) << out;
  EXPECT_TRUE(fs::is_regular_file(prefix + "/share/posemend/MODEL_CARD.md"));
  EXPECT_EQ(read_text_file(installed), read_text_file(shipped_model()));
  ASSERT_EQ(run_command(without_env(shell_quote(prefix + "/bin/posemend") + " denoise " + shell_quote(walk_fixture()) + " --layout kinect-v2 --out " +
                                    shell_quote(dir + "/o.csv")), &out), 0) << out;
  // The executable's own path as the system gives it (/proc/self/exe: symbolic links resolved).
  const std::string expected = (fs::canonical(prefix + "/bin").parent_path() / "share/posemend/live.pmd").string();
  EXPECT_NE(out.find("the default model " + expected + " (installed)"), std::string::npos) << out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace posemend::test_default_model
