// posemend prepare: the HDF5 training file, its splits, the calibrated noise, bad trials.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "infer/h5.h"
#include "mocap/pipeline.h"
#include "mocap/text.h"
#include "support/test_support.h"
#include "train/prepare.h"

using namespace posemend;
namespace fs = std::filesystem;

namespace {

std::string mapping_dir() { return test::source_dir() + "/configs/skeletons"; }

std::string config_error(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text);
  try {
    PrepareConfig::from_json(&j, "p.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

// A small CMU folder of links to real trials: subject 02 (two takes) and 16 (one take).
std::string small_cmu(const std::string& cmu) {
  const std::string dir = test::temp_dir("cmu");
  for (const auto& [s, takes] : {std::pair<std::string, std::vector<std::string>>{"02", {"02_01", "02_02"}}, {"16", {"16_01"}}}) {
    fs::create_directories(dir + "/subjects/" + s);
    fs::create_symlink(cmu + "/subjects/" + s + "/" + s + ".asf", dir + "/subjects/" + s + "/" + s + ".asf");
    for (const auto& t : takes) fs::create_symlink(cmu + "/subjects/" + s + "/" + t + ".amc", dir + "/subjects/" + s + "/" + t + ".amc");
  }
  return dir;
}

}  // namespace

TEST(PrepareConfig, ErrorsNameTheJsonPath) {
  EXPECT_EQ(config_error("{}"), "no error");
  EXPECT_EQ(config_error(R"({"fpss": 30})"), "p.json: error: /fpss: unknown key, expected one of fps, mapping, noise, pipeline, split");
  EXPECT_EQ(config_error(R"({"noise": {"displacement": {"sigma": -3}}})"),
            "p.json: error: /noise/displacement/sigma: expected a number in [0, 10], got -3");
  EXPECT_EQ(config_error(R"({"pipeline": {"scale": "median"}})"),
            "p.json: error: /pipeline/scale: expected one of first-frame, running-median, got \"median\"");
  EXPECT_EQ(config_error(R"({"split": {"test_subjects": ["16", 127]}})"), "p.json: error: /split/test_subjects/1: expected a string, got 127");
  EXPECT_EQ(config_error(R"({"noise": {"occlusion": {"min_joints": 4, "max_joints": 2}}})"),
            "p.json: error: /noise/occlusion/max_joints: expected max_joints >= min_joints");
  ConfigReference ref;
  PrepareConfig::from_json(nullptr, "defaults", &ref);
  EXPECT_GE(ref.entries.size(), 12u);
  for (const auto& e : ref.entries) EXPECT_FALSE(e.description.empty()) << e.path;
  // The printed defaults read back as a config giving the same resolved settings.
  const nlohmann::json defaults = ref.defaults();
  EXPECT_EQ(PrepareConfig::from_json(&defaults, "d.json").resolved, PrepareConfig::from_json(nullptr, "-").resolved);
}

TEST(Prepare, WritesTheDocumentedLayoutAndSkipsABadTrial) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  const std::string dir = small_cmu(cmu);
  // One unreadable trial: it is skipped and counted, not fatal.
  std::ofstream(dir + "/subjects/16/16_99.amc") << ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 zero\n";
  const std::string out = dir + "/p.h5";
  const PrepareConfig config = PrepareConfig::from_json(nullptr, "-");
  const PrepareSummary s = prepare_dataset(dir, out, config, mapping_dir(), false);
  EXPECT_EQ(s.trials, 3);
  EXPECT_EQ(s.skipped, 1);
  ASSERT_FALSE(s.warnings.empty());
  EXPECT_NE(s.warnings.back().find("16_99.amc:4:"), std::string::npos) << s.warnings.back();
  EXPECT_EQ(s.source_frames, 343 + 298 + 322);  // ../shared/data/cmu/INDEX.tsv
  const h5::File f = h5::File::open_read(out);
  std::vector<hsize_t> dims;
  const std::vector<float> clean = f.read_float("/features/clean", &dims);
  ASSERT_EQ(dims.size(), 2u);
  EXPECT_EQ(dims[1], 112u);
  const auto n = static_cast<std::size_t>(dims[0]);
  EXPECT_EQ(static_cast<long>(n), s.rows);
  for (const char* v : {"/features/occlusions", "/features/displacements", "/features/both"}) {
    std::vector<hsize_t> d;
    f.read_float(v, &d);
    EXPECT_EQ(d, dims) << v;
  }
  const auto names = f.read_strings("/sequences/name");
  EXPECT_EQ(names, (std::vector<std::string>{"02_01", "02_02", "16_01"}));
  const auto start = f.read_int64("/sequences/start"), length = f.read_int64("/sequences/length");
  const auto frame = f.read_int32("/rows/frame"), seq = f.read_int32("/rows/sequence");
  const auto test_rows = f.read_uint8("/splits/subject");
  const auto subject = f.read_int32("/rows/subject");
  for (std::size_t k = 0; k < names.size(); ++k)
    for (std::int64_t i = 0; i < length[k]; ++i) {
      const auto r = static_cast<std::size_t>(start[k] + i);
      ASSERT_EQ(seq[r], static_cast<int>(k));
      ASSERT_EQ(frame[r], i) << "rows keep time order";
      ASSERT_EQ(test_rows[r], names[k] == "16_01" ? 1 : 0) << "subject 16 is held out";
      ASSERT_EQ(subject[r], names[k] == "16_01" ? 16 : 2);
    }
  EXPECT_EQ(f.int_attribute("/", "feature_layout_version"), kFeatureLayoutVersion);
  EXPECT_EQ(f.string_attribute("/", "format"), "posemend-prepared");
  EXPECT_DOUBLE_EQ(f.double_attribute("/", "fps"), 30.0);
  EXPECT_EQ(f.read_strings("/sequences/amc_hash")[0], file_hash(cmu + "/subjects/02/02_01.amc"));
  // The stored transforms decode the clean features back to the retargeted poses' scale.
  const auto scale = f.read_double("/rows/scale_m");
  EXPECT_GT(scale[0], 0.1);
  EXPECT_LT(scale[0], 0.4);
  // Deterministic: the same config gives the same bytes.
  const std::string out2 = dir + "/p2.h5";
  prepare_dataset(dir, out2, config, mapping_dir(), false);
  EXPECT_EQ(h5::File::open_read(out2).read_float("/features/both"), f.read_float("/features/both"));
  fs::remove_all(dir);
}

TEST(Prepare, FailsCleanlyWithoutLeavingAFile) {
  const std::string dir = test::temp_dir("prep-bad");
  EXPECT_THROW(prepare_dataset(dir + "/missing", dir + "/x.h5", PrepareConfig::from_json(nullptr, "-"), mapping_dir(), false), InputError);
  EXPECT_FALSE(fs::exists(dir + "/x.h5"));
  for (const auto& e : fs::directory_iterator(dir)) ADD_FAILURE() << "left behind: " << e.path();
  fs::remove_all(dir);
}

TEST(Prepare, CalibratedNoiseMatchesThePapersCorruptRow) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  const std::string dir = test::temp_dir("prep-full");
  const PrepareSummary s = prepare_dataset(cmu, dir + "/cmu.h5", PrepareConfig::from_json(nullptr, "-"), mapping_dir(), false);
  EXPECT_EQ(s.trials, 221);
  EXPECT_EQ(s.source_frames, 258801);
  std::cout << "corruption MAE: occlusions " << s.mae_occlusions << ", displacements " << s.mae_displacements << ", both "
            << s.mae_both << " in " << s.seconds << " s\n";
  EXPECT_NEAR(s.mae_occlusions, 0.0618, 0.1 * 0.0618);
  EXPECT_NEAR(s.mae_displacements, 0.0127, 0.1 * 0.0127);
  EXPECT_NEAR(s.mae_both, 0.0724, 0.1 * 0.0724);
  fs::remove_all(dir);
}
