// posemend sweep: config errors with JSON paths, grid expansion and names, a tiny sweep end to
// end (leaderboard, plot, skip and resume on rerun), and --jobs 2 against --jobs 1 via the CLI.
// Runs on a small synthetic prepared file, so it needs no shared data.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/h5.h"
#include "core/text.h"
#include "infer/model_file.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"
#include "support/csv_rows.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"
#include "train/prepare.h"
#include "train/sweep.h"

namespace test_sweep {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

std::string write_prepared(const std::string& dir) {
  test::write_synthetic_prepared(dir + "/prepared.h5", 12, 30);
  return dir + "/prepared.h5";
}

// A tiny train config: 2 epochs, one thread (bit-identical runs), no early stopping.
const char* kTinyBase = R"({"model": {"width": 8}, "epochs": 2, "batch_size": 32, "threads": 1, "early_stopping": {"patience": 0}})";

nlohmann::json tiny_sweep(const std::string& data, const std::string& out) {
  nlohmann::json j = nlohmann::json::parse(R"({"folds": 2, "inference_calls": 200,
      "grid": {"/model/width": [8, 16], "/model/blocks": [1, 2]}})");
  j["base"] = nlohmann::json::parse(kTinyBase);
  j["data"] = data;
  j["out"] = out;
  return j;
}

std::string sweep_error(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text);
  try {
    SweepConfig::from_json(&j, "s.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + what.size())) ++n;
  return n;
}

}  // namespace

TEST(SweepConfig, ErrorsNameTheJsonPath) {
  EXPECT_EQ(sweep_error(R"({"grid": {"/model/width": [8]}})"), "no error");
  EXPECT_EQ(sweep_error(R"({"grid": {"/model/width": [8]}, "gird": 1})"),
            "s.json: error: /gird: unknown key, expected one of base, base_file, data, folds, grid, inference_calls, jobs, out, points, threads");
  // A pointer that is not a key of the train config.
  EXPECT_EQ(sweep_error(R"({"grid": {"/model/depth": [1, 2]}})"),
            "s.json: error: /grid/~1model~1depth: \"/model/depth\" is not a key of the train config; /model has activation, "
            "activation_alpha, blocks, init, kernel, kind, layers_per_block, width, zscore");
  EXPECT_EQ(sweep_error(R"({"points": [{"/model/width": 8}, {"/lr": 0.1}]})").substr(0, 87),
            "s.json: error: /points/1/~1lr: \"/lr\" is not a key of the train config; / has batch_size");
  EXPECT_EQ(sweep_error(R"({"grid": {"model/width": [8]}})"),
            "s.json: error: /grid/model~1width: expected a JSON pointer into the train config such as \"/model/width\", got \"model/width\"");
  // A bad value is reported where it is in the sweep config, with the train config's message.
  EXPECT_EQ(sweep_error(R"({"grid": {"/model/width": [8, -3]}})"),
            "s.json: error: /grid/~1model~1width/1: /model/width: expected an integer in [1, 65536], got -3");
  EXPECT_EQ(sweep_error(R"({"points": [{"/model/width": 8}, {"/optimizer/kind": "rmsprop"}]})"),
            "s.json: error: /points/1/~1optimizer~1kind: /optimizer/kind: expected one of adam, sgd, got \"rmsprop\"");
  EXPECT_EQ(sweep_error(R"({"grid": {"/model": [{"width": 8, "depth": 2}]}})").substr(0, 68),
            "s.json: error: /grid/~1model/0: /model/depth: unknown key, expected ");
  EXPECT_EQ(sweep_error(R"({"grid": {"/model/width": 8}})"), "s.json: error: /grid/~1model~1width: expected a non-empty array of values, got 8");
  EXPECT_EQ(sweep_error(R"({"grid": {"/model/width": [8, 8]}})"),
            "s.json: error: /grid/~1model~1width/1: the same value as /grid/~1model~1width/0");
  EXPECT_EQ(sweep_error(R"({"points": [{"/model/width": 8}, {"/model/width": 8}]})"),
            "s.json: error: /points/1: gives the point name width=8 of /points/0 again: points must differ");
  EXPECT_EQ(sweep_error(R"({"folds": 3})"),
            "s.json: error: /grid: missing: give grid (JSON pointer -> array of values) or points (an array of objects of JSON pointer -> value)");
  EXPECT_EQ(sweep_error(R"({"grid": {"/model/width": [8]}, "points": [{}]})"), "s.json: error: /points: give grid or points, not both");
  EXPECT_EQ(sweep_error(R"({"points": [3]})"), "s.json: error: /points/0: expected an object of JSON pointer -> value, got 3");
  EXPECT_EQ(sweep_error(R"({"base": {"model": {"width": 0}}, "grid": {"/model/blocks": [1]}})"),
            "s.json: error: /base/model/width: expected an integer in [1, 65536], got 0");
  EXPECT_EQ(sweep_error(R"({"base": {}, "base_file": "fast.json", "grid": {"/model/blocks": [1]}})"),
            "s.json: error: /base_file: give base or base_file, not both");
  EXPECT_EQ(sweep_error(R"({"folds": 1, "grid": {"/model/blocks": [1]}})"), "s.json: error: /folds: expected 0 (the base's) or an integer in [2, 1000], got 1");
  EXPECT_EQ(sweep_error(R"({"jobs": 0, "grid": {"/model/blocks": [1]}})"), "s.json: error: /jobs: expected an integer in [1, 256], got 0");
  // The reference config lists every key with a description.
  ConfigReference ref;
  SweepConfig::from_json(nullptr, "defaults", &ref);
  EXPECT_EQ(ref.entries.size(), 10u);
  for (const auto& e : ref.entries) EXPECT_FALSE(e.description.empty()) << e.path;
}

TEST(SweepConfig, GridExpandsToTheProductWithStableNames) {
  const nlohmann::json j = nlohmann::json::parse(R"({"folds": 3, "base": {"model": {"width": 64}, "epochs": 4},
      "grid": {"/model/width": [256, 512], "/model/blocks": [1, 2], "/optimizer/lr": [0.001], "/model/activation": ["relu", "elu"]}})");
  const SweepConfig c = SweepConfig::from_json(&j, "g.json");
  std::vector<std::string> names;
  for (const auto& p : c.points) names.push_back(p.name);
  // Keys in sorted pointer order, the first varying slowest.
  const std::vector<std::string> expected = {
      "activation=relu_blocks=1_width=256_lr=0.001", "activation=relu_blocks=1_width=512_lr=0.001",
      "activation=relu_blocks=2_width=256_lr=0.001", "activation=relu_blocks=2_width=512_lr=0.001",
      "activation=elu_blocks=1_width=256_lr=0.001",  "activation=elu_blocks=1_width=512_lr=0.001",
      "activation=elu_blocks=2_width=256_lr=0.001",  "activation=elu_blocks=2_width=512_lr=0.001"};
  ASSERT_EQ(c.points.size(), 8u);
  EXPECT_EQ(names, expected);
  EXPECT_EQ(c.pointers, (std::vector<std::string>{"/model/activation", "/model/blocks", "/model/width", "/optimizer/lr"}));
  const TrainConfig& last = c.points[7].config;
  EXPECT_EQ(last.model.width, 512);
  EXPECT_EQ(last.model.blocks, 2);
  EXPECT_EQ(last.model.activation.kind, nn::ActivationKind::elu);
  EXPECT_FLOAT_EQ(last.lr, 0.001f);
  EXPECT_EQ(last.folds, 3) << "the sweep's folds";
  EXPECT_EQ(last.epochs, 4) << "the base's keys stay";
  EXPECT_EQ(c.points[0].config.model.activation.kind, nn::ActivationKind::relu);
  EXPECT_EQ(c.points[4].config.model.activation.kind, nn::ActivationKind::elu);
  // Two pointers that end alike are named in full; a point without overrides is `base`.
  const nlohmann::json k = nlohmann::json::parse(R"({"points": [{}, {"/loss/kind": "mse", "/optimizer/kind": "sgd"}, {"/batch_size": 64}]})");
  const SweepConfig pc = SweepConfig::from_json(&k, "p.json");
  ASSERT_EQ(pc.points.size(), 3u);
  EXPECT_EQ(pc.points[0].name, "base");
  EXPECT_EQ(pc.points[1].name, "loss.kind=mse_optimizer.kind=sgd");
  EXPECT_EQ(pc.points[2].name, "batch_size=64");
  EXPECT_EQ(pc.points[1].config.loss.kind, nn::LossKind::mse);
  EXPECT_EQ(pc.points[2].config.batch_size, 64);
  EXPECT_EQ(pc.points[2].config.folds, 10) << "folds 0: the base's";
  // The shipped sweep: blocks {1, 2} x width {256, 512} on configs/fast.json with 3 folds.
  const std::string shipped = test::source_dir() + "/configs/sweep.json";
  const nlohmann::json sj = read_json_file(shipped);
  const SweepConfig s = SweepConfig::from_json(&sj, shipped);
  ASSERT_EQ(s.points.size(), 4u);
  EXPECT_EQ(s.points[0].name, "blocks=1_width=256");
  EXPECT_EQ(s.points[3].name, "blocks=2_width=512");
  EXPECT_EQ(s.points[3].config.folds, 3);
  EXPECT_EQ(s.points[3].config.epochs, 6) << "from fast.json";
  // The live model's selection (README, Results: the live model): every point of the three sweeps
  // validates on whole held-out training subjects; the first two hold the value hold fixed (so
  // they reproduce with the current configs/sensor.json as base), and configs/sensor.json is the
  // point of the third the README's rule chose, but for its final model (retrained rather than
  // the best fold's).
  std::vector<SweepPoint> points;
  for (const auto& [file, count] : {std::pair<const char*, std::size_t>{"sweep_sensor.json", 8}, {"sweep_sensor_bounds.json", 4}, {"sweep_sensor_hold.json", 3}}) {
    const std::string selection = test::source_dir() + "/configs/" + file;
    const nlohmann::json lj = read_json_file(selection);
    const SweepConfig l = SweepConfig::from_json(&lj, selection);
    EXPECT_EQ(l.points.size(), count) << file;
    for (const SweepPoint& p : l.points) {
      EXPECT_EQ(p.config.group, FoldGroup::kSubject) << p.name;
      EXPECT_EQ(p.config.final_model, FinalModel::kBestFold) << p.name;
      EXPECT_EQ(p.overrides.count("/formulation/hold"), 1u) << file << ": " << p.name << " fixes the hold";
      EXPECT_EQ(p.overrides.count("/formulation/project_bones"), 1u) << file << ": " << p.name << " fixes the projection";
      EXPECT_EQ(p.overrides.count("/formulation/filter/kind"), 1u) << file << ": " << p.name << " fixes the model's own filter (none)";
    }
    points.insert(points.end(), l.points.begin(), l.points.end());
  }
  const std::string live_file = test::source_dir() + "/configs/sensor.json";
  const nlohmann::json live_json = read_json_file(live_file);
  nlohmann::json live = TrainConfig::from_json(&live_json, live_file).resolved;
  const auto chosen = std::find_if(points.begin(), points.end(),
                                   [](const SweepPoint& p) { return p.name == "final=best-fold_bound=0.05_kind=none_hold=bone_occluded_bound=0.01_project_bones=false"; });
  ASSERT_NE(chosen, points.end());
  nlohmann::json point = chosen->config.resolved;
  EXPECT_EQ(point["cross_validation"]["final"], "best-fold");
  point["cross_validation"]["final"] = live["cross_validation"]["final"];
  // The sweeps keep the bone projection and the model's own filter off (their MSR columns in the
  // README were measured without them); both were chosen after them, on validation subjects
  // (README, the bone-length projection and the model's own filter), and are the other differences.
  EXPECT_EQ(point["formulation"]["project_bones"], false);
  point["formulation"]["project_bones"] = true;
  EXPECT_EQ(point["formulation"]["filter"]["kind"], "none");
  point["formulation"]["filter"] = live["formulation"]["filter"];
  EXPECT_EQ(live["formulation"]["filter"]["kind"], "one-euro");
  EXPECT_EQ(point, live) << "configs/sensor.json is the selected point, bones projected, its One Euro filter";
}

TEST(Sweep, TinySweepWritesASortedLeaderboardAndPlotAndARerunSkips) {
  const std::string dir = test::temp_dir("sweep");
  const std::string data = write_prepared(dir);
  const nlohmann::json j = tiny_sweep(data, dir + "/out");
  const SweepConfig c = SweepConfig::from_json(&j, "tiny.json");
  SweepOptions o;
  o.progress = false;
  const SweepSummary s = run_sweep(c, o);
  EXPECT_FALSE(s.interrupted);
  EXPECT_EQ(s.failed, 0);
  ASSERT_EQ(s.results.size(), 4u);
  for (const auto& r : s.results) {
    EXPECT_EQ(r.status, "trained") << r.name << ": " << r.message;
    EXPECT_TRUE(r.finished);
    EXPECT_GT(r.params, 0);
    EXPECT_GT(r.infer_us, 0);
    EXPECT_EQ(r.threads, 1);
    EXPECT_EQ(r.folds, 2);
    EXPECT_TRUE(fs::exists(r.dir + "/model.h5"));
    EXPECT_EQ(load_model(r.dir + "/model.h5").model.parameter_count(), r.params);
  }
  // Width 8, 1 block: 112*8+8 + (8*8+8) + 8*112+112 parameters.
  for (const auto& r : s.results)
    if (r.name == "blocks=1_width=8") {
      EXPECT_EQ(r.params, 112 * 8 + 8 + 8 * 8 + 8 + 8 * 112 + 112);
    }
  const auto rows = test::read_csv_rows(dir + "/out/leaderboard.csv");
  ASSERT_EQ(rows.size(), 4u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("rank"), std::to_string(i + 1));
    EXPECT_EQ(rows[i].at("status"), "trained");
    EXPECT_EQ(rows[i].at("name"), s.results[i].name);
    if (i > 0) {
      EXPECT_LE(std::stod(rows[i - 1].at("val_mae_mean")), std::stod(rows[i].at("val_mae_mean"))) << "sorted by mean MAE";
    }
  }
  EXPECT_EQ(rows[0].count("/model/width"), 1u) << "a column per swept pointer";
  const std::string svg = slurp(dir + "/out/mae_vs_params.svg");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>\n"), std::string::npos);
  EXPECT_EQ(count(svg, "<circle"), 4u) << "one dot per point";
  EXPECT_EQ(count(svg, "<text"), count(svg, "</text>"));
  EXPECT_EQ(count(svg, "<g"), count(svg, "</g>"));
  EXPECT_NE(svg.find(">blocks=2_width=16</text>"), std::string::npos) << "labelled dots";
  const std::string md = slurp(dir + "/out/leaderboard.md");
  EXPECT_NE(md.find("| 1 | `" + s.results[0].name + "` |"), std::string::npos) << md;

  // A rerun skips every finished point and leaves its files alone.
  const auto stamp = fs::last_write_time(s.results[0].dir + "/model.h5");
  const SweepSummary again = run_sweep(c, o);
  ASSERT_EQ(again.results.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(again.results[i].status, "skipped") << again.results[i].name;
    EXPECT_EQ(again.results[i].name, s.results[i].name);
    EXPECT_EQ(again.results[i].val_mae_mean, s.results[i].val_mae_mean);
  }
  EXPECT_EQ(fs::last_write_time(s.results[0].dir + "/model.h5"), stamp);
  // A changed base retrains (the same names, another resolved config).
  nlohmann::json changed = j;
  changed["base"]["epochs"] = 3;
  const SweepSummary retrained = run_sweep(SweepConfig::from_json(&changed, "tiny.json"), o);
  for (const auto& r : retrained.results) EXPECT_EQ(r.status, "trained") << r.name;
  fs::remove_all(dir);
}

TEST(Sweep, AnInterruptedSweepResumesToTheSameResults) {
  const std::string dir = test::temp_dir("sweep-resume");
  const std::string data = write_prepared(dir);
  nlohmann::json j = tiny_sweep(data, dir + "/straight");
  j["grid"] = nlohmann::json::parse(R"({"/model/width": [8, 16]})");
  SweepOptions o;
  o.progress = false;
  const SweepSummary straight = run_sweep(SweepConfig::from_json(&j, "r.json"), o);
  j["out"] = dir + "/cut";
  const SweepConfig c = SweepConfig::from_json(&j, "r.json");
  o.stop = posemend::test::stop_after_batches(12);  // in the first point's second fold
  const SweepSummary cut = run_sweep(c, o);
  o.stop = {};
  EXPECT_TRUE(cut.interrupted);
  ASSERT_EQ(cut.results.size(), 2u);
  EXPECT_EQ(cut.results[0].status, "interrupted");
  EXPECT_EQ(cut.results[1].status, "pending");
  EXPECT_TRUE(fs::exists(dir + "/cut/width=8/checkpoint.h5"));
  EXPECT_TRUE(fs::exists(dir + "/cut/leaderboard.csv")) << "written for the finished points, here none";
  const SweepSummary resumed = run_sweep(c, o);
  EXPECT_FALSE(resumed.interrupted);
  std::map<std::string, const SweepResult*> by_name;
  for (const auto& r : resumed.results) by_name[r.name] = &r;
  EXPECT_EQ(by_name.at("width=8")->status, "resumed");
  EXPECT_EQ(by_name.at("width=16")->status, "trained");
  for (const auto& r : straight.results) EXPECT_EQ(by_name.at(r.name)->val_mae_mean, r.val_mae_mean) << r.name;
  fs::remove_all(dir);
}

TEST(SweepCommand, TwoJobsGiveTheSameLeaderboardAsOneAndFailuresAreReported) {
  const std::string dir = test::temp_dir("sweep-cli");
  const std::string data = write_prepared(dir);
  const std::string bin = test::posemend_binary();
  {
    std::ofstream(dir + "/sweep.json") << tiny_sweep(data, dir + "/one").dump(2);
  }
  std::string out1, out2;
  ASSERT_EQ(test::run_command(bin + " sweep --quiet --config " + dir + "/sweep.json --jobs 1", &out1), 0) << out1;
  ASSERT_EQ(test::run_command(bin + " sweep --quiet --config " + dir + "/sweep.json --jobs 2 --out " + dir + "/two", &out2), 0) << out2;
  EXPECT_NE(out2.find("in a child process (1 thread"), std::string::npos) << out2;
  const auto one = test::read_csv_rows(dir + "/one/leaderboard.csv"), two = test::read_csv_rows(dir + "/two/leaderboard.csv");
  ASSERT_EQ(one.size(), 4u);
  ASSERT_EQ(two.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(one[i].at("name"), two[i].at("name"));
    EXPECT_EQ(one[i].at("val_mae_mean"), two[i].at("val_mae_mean")) << one[i].at("name");
    EXPECT_EQ(one[i].at("val_mae_std"), two[i].at("val_mae_std")) << one[i].at("name");
    EXPECT_EQ(one[i].at("params"), two[i].at("params"));
  }
  // The rerun says it skips.
  ASSERT_EQ(test::run_command(bin + " sweep --quiet --config " + dir + "/sweep.json --jobs 2 --out " + dir + "/two", &out2), 0) << out2;
  EXPECT_EQ(count(out2, ": skipped: "), 4u) << out2;
  // A point that fails (too few rows for its folds) is reported; the others still train.
  nlohmann::json bad = tiny_sweep(data, dir + "/bad");
  bad.erase("grid");
  bad["points"] = nlohmann::json::parse(R"([{"/model/width": 8}, {"/cross_validation/folds": 500}, {"/model/width": 16}])");
  {
    std::ofstream(dir + "/bad.json") << bad.dump(2);
  }
  std::string out3;
  EXPECT_EQ(test::run_command(bin + " sweep --quiet --config " + dir + "/bad.json --jobs 2", &out3), 1) << out3;
  EXPECT_NE(out3.find("[2/3] folds=500: failed (exit status 1)"), std::string::npos) << out3;
  EXPECT_NE(out3.find("/cross_validation/folds: 500 folds need at least 500 groups"), std::string::npos) << out3;
  EXPECT_NE(out3.find("1 of 3 points failed"), std::string::npos) << out3;
  const auto rows = test::read_csv_rows(dir + "/bad/leaderboard.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[2].at("name"), "folds=500");
  EXPECT_EQ(rows[2].at("status"), "failed");
  EXPECT_EQ(count(slurp(dir + "/bad/mae_vs_params.svg"), "<circle"), 2u);
  // Config errors via the CLI: exit status 1, the file and the JSON path.
  std::ofstream(dir + "/err.json") << R"({"grid": {"/model/widht": [8]}})";
  EXPECT_EQ(test::run_command(bin + " sweep --config " + dir + "/err.json", &out3), 1);
  EXPECT_NE(out3.find("err.json: error: /grid/~1model~1widht: \"/model/widht\" is not a key of the train config"), std::string::npos) << out3;
  EXPECT_EQ(test::run_command(bin + " sweep --config " + dir + "/sweep.json --jobs 0", &out3), 2) << out3;
  EXPECT_EQ(test::run_command(bin + " sweep --print-config", &out3), 0);
  EXPECT_NE(out3.find("/inference_calls = 2000"), std::string::npos) << out3;
  fs::remove_all(dir);
}

// A grid whose product is astronomically large hung while it was expanded; it is refused before
// anything is planned, with the product (computed without overflow).
TEST(SweepConfig, AGridLargerThanTheLimitIsRefusedUpFront) {
  nlohmann::json values = nlohmann::json::array();
  for (int i = 0; i < 1000; ++i) values.push_back(1e-4 * (i + 1));
  nlohmann::json j = {{"grid", {{"/optimizer/lr", values}, {"/seed", nlohmann::json::array({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11})}}}};
  try {
    SweepConfig::from_json(&j, "s.json");
    FAIL() << "accepted 11,000 points";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "s.json: error: /grid: the product of the value counts (1000 x 11) is 11,000 points, more than a sweep may have (10000); use "
              "fewer values, or a list of points");
  }
  // Twenty keys of 1,000 values: 1e60 points, beyond any integer; refused at once.
  nlohmann::json huge = nlohmann::json::object();
  const char* keys[] = {"/optimizer/lr", "/optimizer/beta1", "/optimizer/beta2", "/optimizer/eps", "/optimizer/weight_decay", "/optimizer/momentum",
                        "/schedule/gamma", "/schedule/min_lr", "/schedule/factor", "/loss/huber_delta", "/early_stopping/min_delta",
                        "/explode_factor", "/seed", "/epochs", "/batch_size", "/model/width", "/model/blocks", "/schedule/step_epochs",
                        "/schedule/patience", "/early_stopping/patience"};
  for (const char* k : keys) {
    nlohmann::json v = nlohmann::json::array();
    for (int i = 0; i < 1000; ++i) v.push_back(i + 1);
    huge[k] = v;
  }
  const nlohmann::json h = {{"grid", huge}};
  const auto t0 = std::chrono::steady_clock::now();
  try {
    SweepConfig::from_json(&h, "s.json");
    FAIL() << "accepted 1e60 points";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.json: error: /grid: the product of the value counts (1000 x 1000 x"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(") is about 1e+60 points, more than a sweep may have (10000)"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  // Exactly the limit is allowed.
  nlohmann::json ok = {{"grid", {{"/optimizer/lr", values}, {"/seed", nlohmann::json::array({1, 2, 3, 4, 5, 6, 7, 8, 9, 10})}}}};
  EXPECT_EQ(SweepConfig::from_json(&ok, "s.json").points.size(), 10000u);
  // A list of points has the same limit.
  nlohmann::json points = nlohmann::json::array();
  for (int i = 0; i < 10001; ++i) points.push_back({{"/seed", i}});
  const nlohmann::json p = {{"points", points}};
  EXPECT_EQ(sweep_error(p.dump()), "s.json: error: /points: 10001 points, more than a sweep may have (10000); split it into several sweeps");
}

// Duplicate keys are refused by the sweep config's reader, in the sweep file and in its base file.
TEST(SweepCommand, ADuplicateKeyIsALocatedErrorInTheSweepAndItsBaseFile) {
  const std::string dir = test::temp_dir("sweep-dup");
  std::ofstream(dir + "/dup.json") << "{\"grid\": {\"/seed\": [1, 2]},\n  \"folds\": 2,\n  \"folds\": 3}";
  std::string out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " sweep --config " + dir + "/dup.json --dry-run", &out), 1);
  EXPECT_NE(out.find(dir + "/dup.json:3:3: error: duplicate key \"folds\" in one object"), std::string::npos) << out;
  std::ofstream(dir + "/base.json") << "{\"model\": {\"width\": 8,\n \"width\": 16}}";
  std::ofstream(dir + "/uses_base.json") << R"({"base_file": "base.json", "grid": {"/seed": [1, 2]}})";
  EXPECT_EQ(test::run_command(test::posemend_binary() + " sweep --config " + dir + "/uses_base.json --dry-run", &out), 1);
  EXPECT_NE(out.find(dir + "/base.json:2:2: error: duplicate key \"width\" in one object"), std::string::npos) << out;
  fs::remove_all(dir);
}

// A finished point's cv.json is user data: a hand edit is reported with the file and the key.
TEST(Sweep, AHandEditedResultIsReportedWithItsLocation) {
  const std::string dir = test::temp_dir("sweep-cv");
  const std::string data = write_prepared(dir);
  nlohmann::json j = tiny_sweep(data, dir + "/out");
  j["grid"] = {{"/model/width", {8}}};
  const SweepConfig c = SweepConfig::from_json(&j, "s.json");
  ASSERT_EQ(run_sweep(c).failed, 0);
  const std::string cv = dir + "/out/width=8/cv.json";
  nlohmann::json edited = read_json_file(cv);
  edited["mean_val_mae"] = "small";
  write_file_atomically(cv, edited.dump());
  const SweepSummary s = run_sweep(c);
  ASSERT_EQ(s.results.size(), 1u);
  EXPECT_EQ(s.results[0].status, "failed");
  EXPECT_EQ(s.results[0].message, "cannot read its results: " + cv + ": error: /mean_val_mae: expected a number, got \"small\"");
  fs::remove_all(dir);
}

}  // namespace test_sweep
