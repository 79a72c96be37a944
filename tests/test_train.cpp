// Training: config errors, folds, the model file, determinism, interruption and resume,
// divergence. Runs on a small synthetic prepared file, so it needs no shared data.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/h5.h"
#include "infer/model_file.h"
#include <map>
#include "core/text.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"
#include "train/folds.h"
#include "train/prepare.h"
#include "train/trainer.h"

namespace test_train {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

std::string synthetic_prepared(const std::string& dir) {
  test::write_synthetic_prepared(dir + "/synthetic.h5");
  return dir + "/synthetic.h5";
}

TrainConfig tiny_config(const std::string& extra = "{}") {
  nlohmann::json j = nlohmann::json::parse(R"({"model": {"width": 16}, "epochs": 3, "batch_size": 32, "threads": 1,
      "cross_validation": {"folds": 2}, "early_stopping": {"patience": 0}})");
  j.merge_patch(nlohmann::json::parse(extra));
  return TrainConfig::from_json(&j, "tiny.json");
}

std::string config_error(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text);
  try {
    TrainConfig::from_json(&j, "t.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(TrainConfig, EveryErrorNamesItsJsonPath) {
  EXPECT_EQ(config_error("{}"), "no error");
  EXPECT_EQ(config_error(R"({"model": {"width": -3}})"), "t.json: error: /model/width: expected an integer in [1, 65536], got -3");
  EXPECT_EQ(config_error(R"({"model": {"depth": 3}})").substr(0, 47), "t.json: error: /model/depth: unknown key, expec");
  EXPECT_EQ(config_error(R"({"optimizer": {"kind": "rmsprop"}})"), "t.json: error: /optimizer/kind: expected one of adam, sgd, got \"rmsprop\"");
  EXPECT_EQ(config_error(R"({"loss": {"joint_weights": [1, 2]}})"),
            "t.json: error: /loss/joint_weights: expected 16 weights (one per non-waist joint), got 2");
  EXPECT_EQ(config_error(R"({"batch_size": "big"})"), "t.json: error: /batch_size: expected an integer, got \"big\"");
  EXPECT_EQ(config_error(R"({"cross_validation": {"folds": 1}})"), "t.json: error: /cross_validation/folds: expected an integer in [2, 1000], got 1");
  EXPECT_EQ(config_error(R"({"model": []})"), "t.json: error: /model: expected an object, got []");
  // The reference config lists every key with a description, and reads back to the defaults.
  ConfigReference ref;
  TrainConfig::from_json(nullptr, "defaults", &ref);
  EXPECT_GE(ref.entries.size(), 30u);
  for (const auto& e : ref.entries) EXPECT_FALSE(e.description.empty()) << e.path;
  const nlohmann::json d = ref.defaults();
  EXPECT_EQ(TrainConfig::from_json(&d, "d.json").resolved, TrainConfig::from_json(nullptr, "-").resolved);
}

// The shipped configs read without errors and say what the README says they are.
// Every closed-set setting of the train and prepare configs is an enum with one spelling: each
// name reads back to its value, the JSON's names are unchanged, and an unknown value is an
// error at its JSON path listing the names.
TEST(TrainConfig, EverySettingsEnumReadsItsNamesAndAnUnknownValueIsLocated) {
  auto read = [](const std::string& text) {
    const nlohmann::json j = nlohmann::json::parse(text);
    return TrainConfig::from_json(&j, "t.json");
  };
  EXPECT_EQ(read(R"({"data": {"input": "mix-sensor"}})").input, TrainInput::kMixSensor);
  EXPECT_EQ(read(R"({"data": {"input": "displacements"}})").input, TrainInput::kDisplacements);
  EXPECT_EQ(read("{}").input, TrainInput::kBoth);
  EXPECT_EQ(read(R"({"optimizer": {"kind": "sgd"}})").optimizer, OptimizerKind::kSgd);
  EXPECT_EQ(read(R"({"schedule": {"kind": "plateau"}})").schedule, ScheduleKind::kPlateau);
  EXPECT_EQ(read(R"({"loss": {"kind": "huber"}})").loss.kind, nn::LossKind::huber);
  EXPECT_EQ(read(R"({"cross_validation": {"group": "frame", "final": "best-fold"}})").group, FoldGroup::kFrame);
  EXPECT_EQ(read(R"({"cross_validation": {"final": "best-fold"}})").final_model, FinalModel::kBestFold);
  EXPECT_FALSE(read(R"({"formulation": {"kind": "plain"}})").formulation.residual());
  EXPECT_TRUE(read(R"({"formulation": {"kind": "residual"}})").formulation.residual());
  EXPECT_EQ(config_error(R"({"data": {"input": "noisy"}})"),
            "t.json: error: /data/input: expected one of occlusions, displacements, both, mix, sensor, mix-sensor, got \"noisy\"");
  EXPECT_EQ(config_error(R"({"data": {"input": 3}})"), "t.json: error: /data/input: expected a string, got 3");
  EXPECT_EQ(config_error(R"({"schedule": {"kind": "linear"}})"),
            "t.json: error: /schedule/kind: expected one of constant, step, cosine, plateau, got \"linear\"");
  EXPECT_EQ(config_error(R"({"loss": {"kind": "l1"}})"), "t.json: error: /loss/kind: expected one of mae, mse, huber, got \"l1\"");
  EXPECT_EQ(config_error(R"({"cross_validation": {"group": "sequence"}})"),
            "t.json: error: /cross_validation/group: expected one of trial, subject, frame, got \"sequence\"");
  EXPECT_EQ(config_error(R"({"cross_validation": {"final": "best_fold"}})"),
            "t.json: error: /cross_validation/final: expected one of retrain, best-fold, got \"best_fold\"");
  EXPECT_FALSE(read("{}").split.has_value());
  EXPECT_EQ(read(R"({"data": {"split": "random_frames"}})").split, DataSplit::kRandomFrames);
  EXPECT_EQ(config_error(R"({"data": {"split": "random-frames"}})"),
            "t.json: error: /data/split: expected one of subject, random_frames, got \"random-frames\"");
  EXPECT_EQ(config_error(R"({"formulation": {"kind": "Residual"}})"),
            "t.json: error: /formulation/kind: expected one of plain, residual, got \"Residual\"");
  // The loss's names are nn's own (nn::to_string, which nn/ keeps for its messages).
  for (const nn::LossKind k : {nn::LossKind::mae, nn::LossKind::mse, nn::LossKind::huber})
    EXPECT_EQ(std::string(kLossNames.name(k)), nn::to_string(k));
  // The prepare config's two.
  auto prepare_error = [](const std::string& text) {
    const nlohmann::json j = nlohmann::json::parse(text);
    try {
      PrepareConfig::from_json(&j, "p.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const nlohmann::json frames = nlohmann::json::parse(R"({"split": {"mode": "random-frames"}})");
  EXPECT_EQ(PrepareConfig::from_json(&frames, "p.json").split_mode, DataSplit::kRandomFrames);
  EXPECT_EQ(PrepareConfig::from_json(&frames, "p.json").resolved["split"]["mode"], "random-frames");
  EXPECT_EQ(PrepareConfig::from_json(nullptr, "p.json").noise_model, NoiseModel::kPaper);
  EXPECT_EQ(prepare_error(R"({"split": {"mode": "random_frames"}})"),
            "p.json: error: /split/mode: expected one of subject, random-frames, got \"random_frames\"");
  EXPECT_EQ(prepare_error(R"({"noise": {"model": "kinect"}})"), "p.json: error: /noise/model: expected one of paper, sensor, got \"kinect\"");
}

TEST(TrainConfig, ShippedConfigsReadAndMatchTheirDescription) {
  auto load = [](const std::string& name) {
    const std::string path = test::source_dir() + "/configs/" + name;
    const nlohmann::json j = nlohmann::json::parse(read_text_file(path));
    return TrainConfig::from_json(&j, path);
  };
  const TrainConfig paper = load("paper.json");
  EXPECT_EQ(paper.model.width, 1000);
  EXPECT_EQ(paper.model.blocks, 1);
  EXPECT_EQ(paper.folds, 10);
  EXPECT_EQ(paper.epochs, 800);
  const TrainConfig short_paper = load("paper_30epochs.json");
  EXPECT_EQ(short_paper.model.width, 1000);
  EXPECT_EQ(short_paper.model.blocks, 1);
  EXPECT_EQ(short_paper.folds, 2);
  EXPECT_EQ(short_paper.epochs, 30);
  const TrainConfig fast = load("fast.json");
  EXPECT_EQ(fast.model.width, 256);
  EXPECT_EQ(fast.folds, 3);
  EXPECT_EQ(fast.epochs, 6);
  // The live model (issue 12): residual with the bone hold, a causal window of 9 frames, the
  // paper's and the sensor noise, its settings selected by the configs/sweep_sensor*.json sweeps
  // (folds grouped by subject) and MSR subjects 1-5; sensor_value.json is the model before the
  // bone hold (the README's ablation).
  const TrainConfig sensor = load("sensor.json");
  EXPECT_TRUE(sensor.formulation.residual());
  EXPECT_EQ(sensor.formulation.hold, Formulation::Hold::kBone);
  EXPECT_EQ(sensor.formulation.occluded_bound, 0.01);
  const TrainConfig offline = load("sensor_offline.json");  // the look-ahead variant
  EXPECT_EQ(offline.formulation.lookahead, 4);
  EXPECT_EQ(offline.formulation.window, 9);
  EXPECT_EQ(offline.formulation.hold, Formulation::Hold::kBone);
  // The recommended offline model: gaps interpolated by bone, occluded bound chosen on MSR 1-5,
  // gaps of 1-2 frames by the joint's own line (chosen on the subject folds, MSR 1-5 tying).
  const TrainConfig interp = load("sensor_offline_interp.json");
  EXPECT_EQ(interp.formulation.hold, Formulation::Hold::kInterp);
  EXPECT_EQ(interp.formulation.lookahead, 4);
  EXPECT_EQ(interp.formulation.occluded_bound, 0.01);
  EXPECT_EQ(interp.formulation.interp_value_gap, 2);
  EXPECT_TRUE(interp.formulation.project_bones) << "chosen on validation subjects 02 + 14 and MSR 1-5 (README)";
  EXPECT_TRUE(sensor.formulation.project_bones) << "the live model projects its bones (README)";
  EXPECT_EQ(sensor.formulation.filter.kind, FilterSettings::Kind::kOneEuro) << "its own filter, chosen on validation subjects 02 + 14 (README)";
  EXPECT_EQ(sensor.formulation.filter.one_euro.min_cutoff_hz, 4.0);
  EXPECT_EQ(sensor.formulation.filter.one_euro.beta, 64.0);
  const TrainConfig before = load("sensor_value.json");
  EXPECT_EQ(before.formulation.hold, Formulation::Hold::kValue);
  EXPECT_EQ(before.formulation.occluded_bound, 0.25);
  EXPECT_EQ(sensor.formulation.window, 9);
  EXPECT_EQ(sensor.formulation.lookahead, 0);
  EXPECT_EQ(sensor.input, TrainInput::kMixSensor);
  EXPECT_EQ(sensor.group, FoldGroup::kSubject);
  EXPECT_EQ(sensor.model.inputs, 9 * (kFeatureCount + kFeatureJointCount));
  const TrainConfig sensor_fast = load("sensor_fast.json");
  EXPECT_TRUE(sensor_fast.formulation.residual());
  EXPECT_EQ(sensor_fast.formulation.window, 1);
  EXPECT_EQ(sensor_fast.formulation.hold, Formulation::Hold::kBone) << "the live model's hold and bounds";
  EXPECT_EQ(sensor_fast.formulation.occluded_bound, sensor.formulation.occluded_bound);
  EXPECT_TRUE(fast.formulation.is_paper()) << "the shipped paper configs stay plain";
}

TEST(Folds, AreDisjointCoverTheDataKeepGroupsAndBalance) {
  std::vector<std::int64_t> groups;
  for (int g = 0; g < 50; ++g)
    for (int i = 0; i < 10 + (g * 7) % 23; ++i) groups.push_back(g);
  const std::vector<int> fold = assign_folds(groups, 10, 5);
  ASSERT_EQ(fold.size(), groups.size());
  std::vector<long> count(10, 0);
  std::map<std::int64_t, int> fold_of_group;
  for (std::size_t i = 0; i < groups.size(); ++i) {
    ASSERT_GE(fold[i], 0);
    ASSERT_LT(fold[i], 10);
    ++count[static_cast<std::size_t>(fold[i])];
    const auto [it, inserted] = fold_of_group.emplace(groups[i], fold[i]);
    EXPECT_EQ(it->second, fold[i]) << "group " << groups[i] << " straddles folds";
  }
  const auto [lo, hi] = std::minmax_element(count.begin(), count.end());
  EXPECT_LE(*hi - *lo, 33) << "folds within one group's size of each other";
  EXPECT_EQ(assign_folds(groups, 10, 5), fold) << "seeded";
  EXPECT_NE(assign_folds(groups, 10, 6), fold);
}

TEST(ModelFile, SaveThenLoadGivesIdenticalOutputsAndChecksVersions) {
  const std::string dir = test::temp_dir("model");
  nn::ModelSpec spec;
  spec.width = 24;
  spec.blocks = 2;
  spec.seed = 9;
  ModelFile m;
  m.spec = spec;
  m.model = nn::build_model(spec);
  nn::Matrix x = nn::Matrix::Random(112, 50), y = nn::Matrix::Random(112, 50) * 3.0f;
  nn::fit_zscore(m.model, x, y);
  m.metrics = {{1, 0.5, 0.4, 1e-3, 1.0}};
  m.training = {{"seed", 9}};
  save_model(dir + "/m.h5", m);
  const ModelFile back = load_model(dir + "/m.h5");
  nn::Workspace w1, w2;
  const nn::Matrix a = nn::forward(m.model, x, w1);
  const nn::Matrix b = nn::forward(back.model, x, w2);
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0f);
  ASSERT_EQ(back.metrics.size(), 1u);
  EXPECT_EQ(back.training["seed"], 9);
  {
    h5::File f = h5::File::create(dir + "/v2.h5");
    f.set_attribute("/", "format", std::string("posemend-model"));
    f.set_attribute("/", "format_version", static_cast<std::int64_t>(2));
  }
  try {
    load_model(dir + "/v2.h5");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir + "/v2.h5: error: model format version 2 is not supported; this build reads version 1");
  }
  std::ofstream(dir + "/text.h5") << "not hdf5";
  EXPECT_THROW(load_model(dir + "/text.h5"), InputError);
  fs::remove_all(dir);
}

TEST(Train, WritesItsOutputsLearnsAndIsDeterministicOnOneThread) {
  const std::string dir = test::temp_dir("train");
  const std::string data = synthetic_prepared(dir);
  const TrainConfig c = tiny_config(R"({"epochs": 6})");
  const TrainSummary s = train_model(c, data, dir + "/a", false, false);
  ASSERT_EQ(s.folds.size(), 2u);
  for (const char* f : {"model.h5", "metrics.csv", "cv.json", "config.json", "train.log"}) EXPECT_TRUE(fs::exists(dir + "/a/" + f)) << f;
  EXPECT_FALSE(fs::exists(dir + "/a/checkpoint.h5"));
  const ModelFile m = load_model(dir + "/a/model.h5");
  ASSERT_FALSE(m.metrics.empty());
  EXPECT_LT(m.metrics.back().train_loss, m.metrics.front().train_loss) << "the loss falls";
  EXPECT_EQ(m.training["data_hash"], file_hash(data));
  // Same config, same seed, one thread: bit-identical weights (the same code on the same data in
  // the same order; nothing depends on timing or addresses).
  train_model(c, data, dir + "/b", false, false);
  EXPECT_EQ(load_model(dir + "/b/model.h5").model.params, m.model.params);
  fs::remove_all(dir);
}

TEST(Train, ResumesAfterAnInterruptionToTheSameWeights) {
  const std::string dir = test::temp_dir("resume");
  const std::string data = synthetic_prepared(dir);
  const TrainConfig c = tiny_config();
  train_model(c, data, dir + "/straight", false, false);
  // In the middle of fold 1's third epoch.
  const TrainSummary cut = train_model(c, data, dir + "/cut", false, false, posemend::test::stop_after_batches(25));
  EXPECT_TRUE(cut.interrupted);
  EXPECT_TRUE(fs::exists(dir + "/cut/checkpoint.h5"));
  EXPECT_FALSE(fs::exists(dir + "/cut/model.h5"));
  // A new run into the same folder must not silently overwrite it.
  EXPECT_THROW(train_model(c, data, dir + "/cut", false, false), InputError);
  const TrainSummary resumed = train_model(c, data, dir + "/cut", true, false);
  EXPECT_FALSE(resumed.interrupted);
  EXPECT_EQ(load_model(dir + "/cut/model.h5").model.params, load_model(dir + "/straight/model.h5").model.params);
  fs::remove_all(dir);
}

TEST(Train, StopsClearlyWhenTheLossDivergesAndKeepsTheCheckpoint) {
  const std::string dir = test::temp_dir("diverge");
  const std::string data = synthetic_prepared(dir);
  const TrainConfig c = tiny_config(R"({"optimizer": {"kind": "sgd", "lr": 5.0, "momentum": 0.99}, "loss": {"kind": "mse"}, "epochs": 8})");
  try {
    train_model(c, data, dir + "/run", false, false);
    FAIL() << "expected the run to stop";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("the run diverged; the last good checkpoint is kept"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(dir + "/run/checkpoint.h5"));
  fs::remove_all(dir);
}

TEST(TrainCommand, BadConfigOrDataExitNonZeroWithTheLocation) {
  const std::string dir = test::temp_dir("train-cli");
  std::ofstream(dir + "/bad.json") << R"({"model": {"width": 0}})";
  std::string out;
  const std::string bin = test::posemend_binary();
  EXPECT_EQ(test::run_command(bin + " train --config " + dir + "/bad.json --data x.h5 --out " + dir + "/run", &out), 1);
  EXPECT_NE(out.find("bad.json: error: /model/width: expected an integer in [1, 65536], got 0"), std::string::npos) << out;
  std::ofstream(dir + "/syntax.json") << "{\n  \"epochs\": 3,\n  oops\n}";
  EXPECT_EQ(test::run_command(bin + " train --config " + dir + "/syntax.json --data x.h5 --out " + dir + "/run", &out), 1);
  EXPECT_NE(out.find("syntax.json:3:3: error: invalid JSON"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(bin + " train --data " + dir + "/missing.h5 --out " + dir + "/run", &out), 1);
  EXPECT_NE(out.find("missing.h5: error: not an HDF5 file"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/run/model.h5"));
  EXPECT_EQ(test::run_command(bin + " train --print-config", &out), 0);
  EXPECT_NE(out.find("/cross_validation/folds = 10"), std::string::npos) << out;
  fs::remove_all(dir);
}

// 3 folds on 2 trials gave a fold with 0 validation rows, "validation MAE inf +- -nan" and exit 0.
TEST(Train, MoreFoldsThanGroupsIsAConfigErrorBeforeAnythingIsWritten) {
  const std::string dir = test::temp_dir("train-groups");
  test::write_synthetic_prepared(dir + "/two.h5", 2, 40);  // 2 trials (subjects 0 and 1), both training
  const nlohmann::json j = nlohmann::json::parse(R"({"model": {"width": 16}, "epochs": 2, "threads": 1, "cross_validation": {"folds": 3}})");
  const TrainConfig c = TrainConfig::from_json(&j, "three.json");
  try {
    train_model(c, dir + "/two.h5", dir + "/run", false, false);
    FAIL() << "trained 3 folds on 2 trials";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "three.json: error: /cross_validation/folds: 3 folds need at least 3 groups, but the training split of " + dir +
                                         "/two.h5 has 2 trials (lower the folds, or group by a finer unit)");
  }
  EXPECT_FALSE(fs::exists(dir + "/run")) << "nothing is created before the checks";
  // Grouped by frame the same data has enough groups.
  const nlohmann::json by_frame = nlohmann::json::parse(R"({"model": {"width": 16}, "epochs": 2, "threads": 1,
      "cross_validation": {"folds": 3, "group": "frame"}})");
  const TrainSummary s = train_model(TrainConfig::from_json(&by_frame, "frames.json"), dir + "/two.h5", dir + "/frames", false, false);
  ASSERT_EQ(s.folds.size(), 3u);
  for (const auto& f : s.folds) {
    EXPECT_GT(f.val_rows, 0);
    EXPECT_TRUE(std::isfinite(f.best_val_mae));
  }
  fs::remove_all(dir);
}

// train created RUN/train.log and config.json before it read the data file.
TEST(TrainCommand, ChecksTheDataBeforeCreatingTheRunFolder) {
  const std::string dir = test::temp_dir("train-order");
  std::string out;
  const std::string bin = test::posemend_binary();
  EXPECT_EQ(test::run_command(bin + " train --data " + dir + "/missing.h5 --out " + dir + "/run", &out), 1);
  EXPECT_NE(out.find("missing.h5: error: "), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/run")) << "no train.log or config.json for a run that cannot start";
  test::write_synthetic_prepared(dir + "/two.h5", 2, 40);
  std::ofstream(dir + "/three.json") << R"({"model": {"width": 16}, "cross_validation": {"folds": 3}})";
  EXPECT_EQ(test::run_command(bin + " train --config " + dir + "/three.json --data " + dir + "/two.h5 --out " + dir + "/run", &out), 1);
  EXPECT_NE(out.find("three.json: error: /cross_validation/folds: 3 folds need at least 3 groups"), std::string::npos) << out;
  EXPECT_EQ(out.find("validation MAE"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/run"));
  fs::remove_all(dir);
}

// A finished run is the user's result: training again into its folder is refused (the model
// untouched) unless --force says to replace it.
TEST(TrainCommand, AFinishedRunIsReplacedOnlyWithForce) {
  const std::string dir = test::temp_dir("train-force");
  const std::string bin = test::posemend_binary();
  test::write_synthetic_prepared(dir + "/four.h5", 4, 40);
  std::ofstream(dir + "/tiny.json") << R"({"model": {"width": 16}, "cross_validation": {"folds": 2}, "epochs": 1, "threads": 1})";
  const std::string train = bin + " train --config " + dir + "/tiny.json --data " + dir + "/four.h5 --out " + dir + "/run --quiet";
  std::string out;
  ASSERT_EQ(test::run_command(train, &out), 0) << out;
  const std::string model = read_text_file(dir + "/run/model.h5");
  EXPECT_EQ(test::run_command(train, &out), 1) << out;
  EXPECT_NE(out.find(dir + "/run/model.h5: error: a finished run is here: give --force to train again over it"), std::string::npos) << out;
  EXPECT_EQ(read_text_file(dir + "/run/model.h5"), model) << "the finished model is untouched";
  EXPECT_EQ(test::run_command(train + " --force --resume", &out), 2) << out;
  EXPECT_NE(out.find("give one of them"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(train + " --force", &out), 0) << out;
  EXPECT_TRUE(fs::exists(dir + "/run/model.h5"));
  fs::remove_all(dir);
}

// A config with a key given twice is refused where the second one is (it was accepted silently,
// the last value winning).
TEST(TrainCommand, ADuplicateKeyInTheConfigIsALocatedError) {
  const std::string dir = test::temp_dir("train-dup");
  std::ofstream(dir + "/dup.json") << "{\"model\": {\"width\": 16},\n \"epochs\": 3,\n \"epochs\": 300}";
  std::string out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " train --config " + dir + "/dup.json --data x.h5 --out " + dir + "/run", &out), 1);
  EXPECT_NE(out.find(dir + "/dup.json:3:2: error: duplicate key \"epochs\" in one object"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/run"));
  fs::remove_all(dir);
}

// The prepare config's reader refuses duplicate keys too (the train and sweep readers are tested
// above and in test_sweep); and a train config that is not an object is the config's error even
// with --threads, which used to edit it as an object (an unlocated nlohmann type_error).
TEST(ConfigReaders, PrepareRefusesADuplicateKeyAndTrainANonObjectConfig) {
  const std::string dir = test::temp_dir("config-readers");
  std::ofstream(dir + "/prep.json") << "{\"fps\": 30,\n  \"noise\": {\"seed\": 1, \"seed\": 2}}";
  std::string out;
  const std::string bin = test::posemend_binary();
  EXPECT_EQ(test::run_command(bin + " prepare --cmu " + dir + " --out " + dir + "/p.h5 --config " + dir + "/prep.json", &out), 1);
  EXPECT_NE(out.find(dir + "/prep.json:2:24: error: duplicate key \"seed\" in one object"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/p.h5"));
  std::ofstream(dir + "/array.json") << "[1, 2]";
  EXPECT_EQ(test::run_command(bin + " train --config " + dir + "/array.json --threads 2 --data x.h5 --out " + dir + "/run", &out), 1);
  EXPECT_NE(out.find(dir + "/array.json: error: /: expected an object (a train config), got [1,2]"), std::string::npos) << out;
  fs::remove_all(dir);
}

}  // namespace test_train
