// posemend evaluate on a small real prepared set: the tables' structure, the input's own row,
// baselines, the hybrid, the JSON.
#include <gtest/gtest.h>

#include <filesystem>

#include "support/test_support.h"
#include "train/evaluate.h"
#include "train/prepare.h"
#include "train/trainer.h"

namespace test_evaluate {

using namespace posemend;
namespace fs = std::filesystem;

TEST(Evaluate, TablesOnASmallRealSet) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  const std::string dir = test::temp_dir("eval");
  // Subjects 02 (training) and 16 (held out, the default test subject).
  for (const auto& [s, takes] : {std::pair<std::string, std::vector<std::string>>{"02", {"02_01", "02_02", "02_03"}}, {"16", {"16_01", "16_02"}}}) {
    fs::create_directories(dir + "/cmu/subjects/" + s);
    fs::create_symlink(cmu + "/subjects/" + s + "/" + s + ".asf", dir + "/cmu/subjects/" + s + "/" + s + ".asf");
    for (const auto& t : takes) fs::create_symlink(cmu + "/subjects/" + s + "/" + t + ".amc", dir + "/cmu/subjects/" + s + "/" + t + ".amc");
  }
  prepare_dataset(dir + "/cmu", dir + "/p.h5", PrepareConfig::from_json(nullptr, "-"), test::source_dir() + "/configs/skeletons", false);
  const nlohmann::json j = nlohmann::json::parse(R"({"model": {"width": 32}, "epochs": 4, "batch_size": 64, "threads": 1,
      "cross_validation": {"folds": 2}, "early_stopping": {"patience": 0}})");
  train_model(TrainConfig::from_json(&j, "t.json"), dir + "/p.h5", dir + "/run", false, false);
  EvalConfig c;
  const EvalResult r = evaluate_models({dir + "/run/model.h5"}, dir + "/p.h5", c, false);
  EXPECT_EQ(r.split, "subject");
  EXPECT_EQ(r.test_sequences, 2);
  const auto find = [&](const std::string& name) -> const MethodResult& {
    for (const auto& m : r.methods)
      if (m.name == name) return m;
    ADD_FAILURE() << "no method " << name;
    return r.methods.front();
  };
  const MethodResult& model = find("trained on both");
  const MethodResult& hybrid = find("trained on both, occluded only");
  const MethodResult& input = find("corrupt (the input)");
  EXPECT_EQ(model.hash, file_hash(dir + "/run/model.h5"));
  for (const char* n : {"both", "occlusions", "displacements"}) {
    ASSERT_TRUE(model.cells.count(n));
    EXPECT_GT(input.cells.at(n).mae, 0.0) << n;
    EXPECT_TRUE(std::isfinite(model.cells.at(n).mae_sg)) << n;
    EXPECT_EQ(model.cells.at(n).per_joint_mm.size(), 16u);
  }
  // Without occlusions the hybrid is the input itself (blend_occluded copies nothing over it), and
  // both MAEs are feature_mae on the same floats: the same bits. The input's rotations of
  // displaced joints are exact.
  EXPECT_EQ(hybrid.cells.at("displacements").mae, input.cells.at("displacements").mae);
  EXPECT_NEAR(input.cells.at("displacements").rotation_deg, 0.0, 1e-3);
  // Occluded joints decode to the waist in the input: far worse than on visible joints.
  EXPECT_GT(input.cells.at("occlusions").mpjpe_occluded_mm, 5 * input.cells.at("occlusions").mpjpe_mm);
  // Every classic baseline is there with its latency; interpolation is offline.
  EXPECT_EQ(find("linear interpolation (offline)").latency, "offline");
  EXPECT_EQ(find("Kinect Holt default").latency, "0");
  EXPECT_FALSE(find("trained on both").deployment_cells.empty());
  const nlohmann::json js = r.to_json();
  EXPECT_EQ(js["data_hash"], file_hash(dir + "/p.h5"));
  EXPECT_EQ(js["methods"][0]["hash"], model.hash);
  EXPECT_NE(r.tables().find("the paper's Table 2"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace test_evaluate
