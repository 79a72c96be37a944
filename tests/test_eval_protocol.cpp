// The honest protocol of posemend evaluate end to end on a small real set (the figures' presence
// and their hand-checkable properties), and the command's errors for the --noise option.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "mocap/sensor_noise.h"
#include "support/test_support.h"
#include "mocap/msr.h"
#include "train/eval_kinect.h"
#include "train/evaluate.h"
#include "train/noise_config.h"
#include "train/prepare.h"
#include "train/trainer.h"

namespace test_eval_protocol {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

const MethodResult& find(const EvalResult& r, const std::string& name) {
  for (const auto& m : r.methods)
    if (m.name == name) return m;
  ADD_FAILURE() << "no method " << name;
  return r.methods.front();
}

// CMU subjects 02 (training) and 16 (held out), a few trials each, prepared with `prepare_json`,
// and a small model trained on it.
void prepare_and_train(const std::string& cmu, const std::string& dir, const nlohmann::json& prepare_json) {
  for (const auto& [s, takes] : {std::pair<std::string, std::vector<std::string>>{"02", {"02_01", "02_02", "02_03"}}, {"16", {"16_01", "16_02"}}}) {
    fs::create_directories(dir + "/cmu/subjects/" + s);
    fs::create_symlink(cmu + "/subjects/" + s + "/" + s + ".asf", dir + "/cmu/subjects/" + s + "/" + s + ".asf");
    for (const auto& t : takes) fs::create_symlink(cmu + "/subjects/" + s + "/" + t + ".amc", dir + "/cmu/subjects/" + s + "/" + t + ".amc");
  }
  prepare_dataset(dir + "/cmu", dir + "/p.h5", PrepareConfig::from_json(&prepare_json, "prepare.json"), test::source_dir() + "/configs/skeletons", false);
  const nlohmann::json j = nlohmann::json::parse(R"({"model": {"width": 32}, "epochs": 3, "batch_size": 64, "threads": 1,
      "cross_validation": {"folds": 2}, "early_stopping": {"patience": 0}})");
  train_model(TrainConfig::from_json(&j, "t.json"), dir + "/p.h5", dir + "/run", false, false);
}

}  // namespace

TEST(EvalProtocol, HonestFiguresOnASmallRealSet) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  POSEMEND_REQUIRE_SHARED(msr, "data/kinect/msr-action3d");
  const std::string dir = test::temp_dir("eval_protocol");
  prepare_and_train(cmu, dir, nlohmann::json::object());
  // A few MSR recordings for the Kinect analogs.
  fs::create_directories(dir + "/msr");
  int n = 0;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(msr)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& p : files)
    if (p.filename().string().find("_skeleton3D.txt") != std::string::npos && n++ < 12) fs::create_symlink(p, dir + "/msr/" + p.filename().string());
  EvalConfig c;
  c.msr_dir = dir + "/msr";
  c.msr_mapping = test::source_dir() + "/configs/skeletons/msr_action3d.tsv";
  const SensorNoiseParams params = read_sensor_noise_file(test::source_dir() + "/configs/noise/kinect_v1_msr.json");
  c.kinect_hide = [params](int frames, double fps, std::uint64_t key) { return sample_occlusion_masks(frames, fps, params, 7, key); };
  c.kinect_hide_source = "kinect_v1_msr.json";
  c.deployment_sensor = params;
  const EvalResult r = evaluate_models({dir + "/run/model.h5"}, dir + "/p.h5", c, false);
  EXPECT_EQ(r.noises, (std::vector<std::string>{"both", "occlusions", "displacements"}));
  EXPECT_EQ(r.test_subjects, std::vector<int>{16});
  for (const auto& m : r.methods)
    for (const auto& [noise, cell] : m.cells) {
      EXPECT_TRUE(std::isfinite(cell.mpjpe_visible_mm)) << m.name << " " << noise;
      // The overall MPJPE is the visible and occluded errors weighted by their counts: between them.
      if (std::isfinite(cell.mpjpe_occluded_mm)) {
        EXPECT_LE(cell.mpjpe_mm, std::max(cell.mpjpe_visible_mm, cell.mpjpe_occluded_mm) + 1e-9) << m.name;
        EXPECT_GE(cell.mpjpe_mm, std::min(cell.mpjpe_visible_mm, cell.mpjpe_occluded_mm) - 1e-9) << m.name;
        EXPECT_GT(cell.gap.count[0], 0) << m.name;
      }
    }
  // The input's visible joints are exact under occlusions alone, and so are those of the model
  // used on occluded joints only; with no occlusion there is no gap curve to double.
  const MethodResult& input = find(r, "corrupt (the input)");
  EXPECT_NEAR(input.cells.at("occlusions").mpjpe_visible_mm, 0.0, 1e-9);
  EXPECT_NEAR(find(r, "trained on both, occluded only").cells.at("occlusions").mpjpe_visible_mm, 0.0, 1e-9);
  EXPECT_EQ(input.cells.at("displacements").gap.doubling_frames, -1);
  // The tuned baselines name their settings; on noise 'both' the per-noise One Euro tuning is the
  // paper table's tuned setting.
  const MethodResult& euro = find(r, "One Euro tuned on training (+hold)");
  EXPECT_FALSE(euro.cells.at("occlusions").setting.empty());
  bool paper_row = false;
  for (const auto& m : r.methods) paper_row = paper_row || m.name == "One Euro tuned " + euro.cells.at("both").setting + ".0 (+hold)";
  EXPECT_TRUE(paper_row) << euro.cells.at("both").setting;
  EXPECT_FALSE(find(r, "Kinect Holt tuned on training (+hold)").cells.at("both").setting.empty());
  // Deployment: occluded joints measured from the world noise's own masks.
  EXPECT_GT(input.deployment_cells.at("both").mpjpe_occluded_mm, 5 * find(r, "hold last valid").deployment_cells.at("both").mpjpe_occluded_mm);
  // Deployment under the sensor noise: hold-last leaves the visible (jittered) joints as the input
  // has them, and fills the occluded ones far better than the input's zeros.
  const Cell& sensor_in = input.deployment_cells.at("sensor");
  const Cell& sensor_hold = find(r, "hold last valid").deployment_cells.at("sensor");
  EXPECT_GT(sensor_in.mpjpe_visible_mm, 0.5);
  EXPECT_NEAR(sensor_hold.mpjpe_visible_mm, sensor_in.mpjpe_visible_mm, 1e-9);
  EXPECT_GT(sensor_in.counts.occluded, 0);
  EXPECT_GT(sensor_in.mpjpe_occluded_mm, 5 * sensor_hold.mpjpe_occluded_mm);
  EXPECT_TRUE(find(r, "trained on both").deployment_cells.count("sensor"));
  // The honest Kinect analog: hidden joints scored, visible joints untouched by the gap fillers
  // and by the model used on occluded joints only.
  EXPECT_GT(r.kinect_hidden_joints, 0);
  for (const char* name : {"hold last valid", "linear interpolation (offline)", "trained on both, occluded only", "corrupt (the input)"}) {
    const Cell& k = find(r, name).kinect_hidden_cells.at("hidden");
    EXPECT_NEAR(k.mpjpe_visible_mm, 0.0, 1e-9) << name;
    EXPECT_TRUE(std::isfinite(k.mpjpe_occluded_mm)) << name;
  }
  EXPECT_LT(find(r, "linear interpolation (offline)").kinect_hidden_cells.at("hidden").mpjpe_occluded_mm,
            input.kinect_hidden_cells.at("hidden").mpjpe_occluded_mm);
  const nlohmann::json js = r.to_json();
  EXPECT_EQ(js["test_subjects"], nlohmann::json::array({16}));
  EXPECT_TRUE(js["methods"][0]["cells"]["both"]["gap"]["error_mm_by_age"].is_array());
  EXPECT_TRUE(js["methods"][0]["kinect_hidden"]["hidden"]["mpjpe_occluded_mm"].is_number());
  EXPECT_NE(r.tables().find("Honest protocol: test subjects 16;"), std::string::npos);
  EXPECT_NE(r.tables().find("Kinect, honest:"), std::string::npos);
  // Leave-subjects-out over two identical folds pools to the single fold's figures.
  EvalConfig plain;
  plain.deployment = false;
  const std::pair<std::string, std::string> fold{dir + "/p.h5", dir + "/run/model.h5"};
  const EvalResult pooled = evaluate_folds({fold, fold}, plain, false);
  ASSERT_EQ(pooled.folds.size(), 2u);
  EXPECT_EQ(pooled.test_rows, 2 * r.test_rows);
  EXPECT_EQ(pooled.test_subjects, std::vector<int>{16});
  ASSERT_EQ(pooled.methods.size(), r.methods.size());
  for (std::size_t i = 0; i < r.methods.size(); ++i)
    for (const auto& [noise, cell] : r.methods[i].cells) {
      const Cell& p = pooled.methods[i].cells.at(noise);
      EXPECT_NEAR(p.mpjpe_mm, cell.mpjpe_mm, 1e-9 * cell.mpjpe_mm) << r.methods[i].name << " " << noise;
      EXPECT_EQ(std::isfinite(p.mpjpe_occluded_mm), std::isfinite(cell.mpjpe_occluded_mm));
      if (std::isfinite(cell.mae)) {
        EXPECT_NEAR(p.mae, cell.mae, 1e-9 * cell.mae);
      }
      EXPECT_EQ(p.gap.doubling_frames, cell.gap.doubling_frames) << r.methods[i].name << " " << noise;
      EXPECT_EQ(p.counts.joints, 2 * cell.counts.joints);
    }
  EXPECT_EQ(pooled.to_json()["folds"].size(), 2u);
  fs::remove_all(dir);
}

// A bad --noise file gets the located JSON error and status 1 before anything is evaluated;
// --noise without the deployment protocol and the Kinect analog is a usage error.
TEST(EvalProtocol, NoiseOptionErrors) {
  const std::string dir = test::temp_dir("eval_noise_opt");
  std::ofstream(dir + "/bad.json") << R"({"fps": 15, "occlusion": {"run_length_pmf": [0.5, 0.2]}})";
  fs::create_directories(dir + "/msr");
  std::string out;
  const std::string base = test::posemend_binary() + " evaluate --models " + dir + "/none.h5 --data " + dir + "/none.h5 --msr " + dir + "/msr";
  EXPECT_EQ(test::run_command(base + " --noise " + dir + "/bad.json", &out), 1) << out;
  EXPECT_NE(out.find("bad.json: error: /occlusion/run_length_pmf"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(base + " --no-kinect --noise " + dir + "/bad.json", &out), 1) << out;
  EXPECT_EQ(test::run_command(base + " --no-kinect --no-deployment --noise " + dir + "/bad.json", &out), 2) << out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " evaluate --folds a.h5 --no-kinect", &out), 2) << out;
  EXPECT_NE(out.find("--folds takes pairs"), std::string::npos) << out;
  // --split is one of the data file's split names, checked before any file is read.
  EXPECT_EQ(test::run_command(base + " --split random-frames", &out), 2) << out;
  EXPECT_NE(out.find("--split: unknown split 'random-frames', expected subject or random_frames"), std::string::npos) << out;
  fs::remove_all(dir);
}

// --msr-subjects: the Kinect analogs read the files of those subjects only; its errors.
TEST(EvalProtocol, MsrSubjectsSelectTheFiles) {
  const std::string dir = test::temp_dir("eval_msr_subjects");
  fs::create_directories(dir + "/msr");
  std::string out;
  const std::string base = test::posemend_binary() + " evaluate --models " + dir + "/none.h5 --data " + dir + "/none.h5 --msr " + dir + "/msr";
  for (const char* bad : {"0", "3-1", "1,", "1;2", "100", "a"}) {
    EXPECT_EQ(test::run_command(base + " --msr-subjects '" + bad + "'", &out), 2) << bad << ": " << out;
    EXPECT_NE(out.find("--msr-subjects " + std::string(bad) + ": "), std::string::npos) << out;
  }
  EXPECT_EQ(test::run_command(base + " --no-kinect --msr-subjects 1-5", &out), 2) << out;
  EXPECT_NE(out.find("--no-kinect skips"), std::string::npos) << out;
  fs::remove_all(dir);
  POSEMEND_REQUIRE_SHARED(msr, "data/kinect/msr-action3d");
  const std::string mapping = test::source_dir() + "/configs/skeletons/msr_action3d.tsv";
  const std::vector<PoseSequence> all = msr_tracked_runs(msr, mapping, 7);
  const std::vector<PoseSequence> low = msr_tracked_runs(msr, mapping, 7, {1, 2, 3, 4, 5});
  const std::vector<PoseSequence> high = msr_tracked_runs(msr, mapping, 7, {6, 7, 8, 9, 10});
  EXPECT_EQ(low.size() + high.size(), all.size());
  EXPECT_GT(low.size(), 100u);
  EXPECT_GT(high.size(), 100u);
  for (const PoseSequence& q : high) EXPECT_GE(msr_subject_of(q.name + "_skeleton3D.txt"), 6) << q.name;
  try {
    msr_tracked_runs(msr, mapping, 7, {42});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no MSR Action3D file (*_skeleton3D.txt) of the subjects asked for"), std::string::npos) << e.what();
  }
}

}  // namespace test_eval_protocol
