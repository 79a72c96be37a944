// The model file is validated on load: a file with NaN parameters, a zero standard deviation, a
// foreign joint order or a bad frame rate was accepted and gave NaN or garbage poses; each is now
// an error naming the file and the attribute or dataset. Also the prepared file's per-row scales,
// which made evaluate report 0.0 mm when 0.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <map>

#include "core/error.h"
#include "core/h5.h"
#include "infer/model_file.h"
#include "mocap/kinect17.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"
#include "train/dataset.h"

namespace test_model_file {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

// A model file's parts, to rewrite one of them.
struct Parts {
  std::map<std::string, std::string> text;        // string attributes on /
  std::map<std::string, std::int64_t> integers;   // integer attributes on /
  std::map<std::string, std::vector<float>> floats;
  std::vector<std::int32_t> epochs;
  std::map<std::string, std::vector<double>> curves;

  static Parts read(const std::string& path) {
    const h5::File f = h5::File::open_read(path);
    Parts p;
    for (const char* a : {"format", "architecture", "pipeline", "training"}) p.text[a] = f.string_attribute("/", a);
    for (const char* a : {"format_version", "feature_layout_version"}) p.integers[a] = f.int_attribute("/", a);
    for (const char* d : {"/params", "/zscore/input_mean", "/zscore/input_std", "/zscore/target_mean", "/zscore/target_std"}) p.floats[d] = f.read_float(d);
    p.epochs = f.read_int32("/metrics/epoch");
    for (const char* d : {"/metrics/train_loss", "/metrics/val_loss", "/metrics/lr", "/metrics/seconds"}) p.curves[d] = f.read_double(d);
    return p;
  }
  void write(const std::string& path) const {
    h5::File f = h5::File::create(path);
    for (const auto& [k, v] : text) f.set_attribute("/", k, v);
    for (const auto& [k, v] : integers) f.set_attribute("/", k, v);
    f.create_group("/zscore");
    f.create_group("/metrics");
    for (const auto& [k, v] : floats) f.write(k, v, {static_cast<hsize_t>(v.size())});
    f.write("/metrics/epoch", epochs, {static_cast<hsize_t>(epochs.size())});
    for (const auto& [k, v] : curves) f.write(k, v, {static_cast<hsize_t>(v.size())});
  }
};

class ModelFileLoad : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir("model_file");
    nn::ModelSpec spec;
    spec.width = 8;
    spec.seed = 3;
    ModelFile m;
    m.spec = spec;
    m.model = nn::build_model(spec);
    const nn::Matrix x = nn::Matrix::Random(112, 40), y = nn::Matrix::Random(112, 40);
    nn::fit_zscore(m.model, x, y);
    m.pipeline = {{"skeleton", "kinect17"}, {"joint_order", kinect17_joint_order()}, {"feature_layout_version", kFeatureLayoutVersion},
                  {"alignment", "heading"}, {"scale", "first-frame"}, {"fps", 30.0}};
    m.training = {{"seed", 3}};
    m.metrics = {{1, 0.5, 0.4, 1e-3, 1.0}, {2, 0.4, std::nan(""), 1e-3, 1.0}};
    save_model(dir_ + "/good.h5", m);
    good_ = Parts::read(dir_ + "/good.h5");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Loads the good file changed by `damage`; returns the error with the file's path as M.
  std::string load_error(const std::function<void(Parts&)>& damage) {
    const std::string path = dir_ + "/bad" + std::to_string(++count_) + ".h5";
    Parts p = good_;
    damage(p);
    p.write(path);
    try {
      load_model(path);
    } catch (const InputError& e) {
      std::string s = e.what();
      if (s.rfind(path, 0) == 0) s = "M" + s.substr(path.size());
      return s;
    }
    return "";
  }
  void set_pipeline(Parts& p, const std::string& key, const nlohmann::json& value) const {
    nlohmann::json j = nlohmann::json::parse(p.text["pipeline"]);
    j[key] = value;
    p.text["pipeline"] = j.dump();
  }

  std::string dir_;
  Parts good_;
  int count_ = 0;
};

}  // namespace

TEST_F(ModelFileLoad, TheRewrittenGoodFileLoads) {
  EXPECT_EQ(load_error([](Parts&) {}), "");
  const ModelFile m = load_model(dir_ + "/good.h5");
  EXPECT_EQ(m.pipeline.at("alignment"), "heading");
  ASSERT_EQ(m.metrics.size(), 2u);
  EXPECT_TRUE(std::isnan(m.metrics[1].val_loss)) << "a final run's missing validation loss stays NaN";
  // The older, sparser pipeline attribute (no joint order or layout version) still loads.
  EXPECT_EQ(load_error([](Parts& p) { p.text["pipeline"] = R"({"skeleton": "kinect17", "alignment": "full", "scale": "first-frame", "fps": 30})"; }), "");
  EXPECT_EQ(load_error([](Parts& p) { p.text["pipeline"] = "{}"; }), "");
}

TEST_F(ModelFileLoad, NonFiniteParametersAreRefused) {
  EXPECT_EQ(load_error([](Parts& p) { p.floats["/params"][5] = std::nanf(""); }), "M: error: object '/params': value 5 is nan, expected a finite number");
  EXPECT_EQ(load_error([](Parts& p) { p.floats["/params"][0] = INFINITY; }), "M: error: object '/params': value 0 is inf, expected a finite number");
}

TEST_F(ModelFileLoad, StandardDeviationsMustBePositiveAndMeansFinite) {
  EXPECT_EQ(load_error([](Parts& p) { std::fill(p.floats["/zscore/input_std"].begin(), p.floats["/zscore/input_std"].end(), 0.0f); }),
            "M: error: object '/zscore/input_std': value 0 is 0, expected a finite number > 0");
  EXPECT_EQ(load_error([](Parts& p) { p.floats["/zscore/input_std"][9] = -0.5f; }),
            "M: error: object '/zscore/input_std': value 9 is -0.5, expected a finite number > 0");
  EXPECT_EQ(load_error([](Parts& p) { p.floats["/zscore/target_std"][2] = std::nanf(""); }),
            "M: error: object '/zscore/target_std': value 2 is nan, expected a finite number > 0");
  EXPECT_EQ(load_error([](Parts& p) { p.floats["/zscore/input_mean"][1] = -INFINITY; }),
            "M: error: object '/zscore/input_mean': value 1 is -inf, expected a finite number");
}

TEST_F(ModelFileLoad, ThePipelineIsValidated) {
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "joint_order", "a,b,c"); }),
            "M (pipeline): error: /joint_order: expected the Kinect17 order \"" + kinect17_joint_order() + "\", got \"a,b,c\"");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "fps", 0); }), "M (pipeline): error: /fps: expected a number in [0.001, 10000], got 0");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "fps", -30); }), "M (pipeline): error: /fps: expected a number in [0.001, 10000], got -30");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "fps", "fast"); }), "M (pipeline): error: /fps: expected a number, got \"fast\"");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "alignment", "sideways"); }),
            "M (pipeline): error: /alignment: expected one of full, heading, got \"sideways\"");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "scale", 1); }), "M (pipeline): error: /scale: expected a string, got 1");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "skeleton", "openpose25"); }),
            "M (pipeline): error: /skeleton: expected one of kinect17, got \"openpose25\"");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "feature_layout_version", 2); }),
            "M (pipeline): error: /feature_layout_version: expected an integer in [1, 1], got 2");
  EXPECT_EQ(load_error([&](Parts& p) { set_pipeline(p, "mirror", true); }).substr(0, 48), "M (pipeline): error: /mirror: unknown key, expec");
  EXPECT_EQ(load_error([](Parts& p) { p.text["pipeline"] = std::string("[]"); }), "M (pipeline): error: /: expected an object, got []");
  EXPECT_EQ(load_error([](Parts& p) { p.text["training"] = std::string("3"); }), "M (training): error: /: expected an object, got 3");
}

TEST_F(ModelFileLoad, MetricsOfDifferentLengthsAreRefused) {
  EXPECT_EQ(load_error([](Parts& p) { p.curves["/metrics/lr"].pop_back(); }), "M: error: object '/metrics/lr': 1 values, /metrics/epoch has 2");
}

// A model file's architecture nested 100,000 deep overflowed the stack in nlohmann's parser.
TEST_F(ModelFileLoad, ADeeplyNestedArchitectureIsALocatedError) {
  EXPECT_EQ(load_error([](Parts& p) { p.text["architecture"] = std::string(100000, '[') + std::string(100000, ']'); }),
            "M (architecture):1:257: error: JSON nested deeper than 256 levels");
  // Appended, not concatenated: GCC 12 at -O3 reports `"..." + std::string` here, inlined into a
  // std::function, as an out-of-bounds memcpy (a false -Warray-bounds).
  std::string deep_pipeline = "{\"fps\": ";
  deep_pipeline.append(100000, '[').append(100000, ']').append("}");
  EXPECT_EQ(load_error([&](Parts& p) { p.text["pipeline"] = deep_pipeline; }),
            "M (pipeline):1:264: error: JSON nested deeper than 256 levels");
  EXPECT_EQ(load_error([](Parts& p) { p.text["architecture"] = R"({"width": 8, "width": 9})"; }),
            "M (architecture):1:14: error: duplicate key \"width\" in one object (each key may appear once)");
}

// A prepared file whose per-row scale is 0 made every decoded error 0.0 mm in evaluate.
TEST(PreparedFile, RowTransformsAreValidated) {
  const std::string dir = test::temp_dir("prepared_rows");
  const long rows = 20;
  auto error_of = [&](const std::string& tag, std::vector<double> scale, std::size_t waist_rows) {
    const std::string path = dir + "/" + tag + ".h5";
    test::write_synthetic_prepared(path, 2, 10);
    {
      // HDF5 adds datasets to an existing file only through its C API; reopen read-write.
      h5::Handle file(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
      EXPECT_TRUE(file.valid());
      auto write = [&](const char* name, const std::vector<double>& v) {
        const hsize_t n = v.size();
        h5::Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
        h5::Handle set(H5Dcreate2(file.get(), name, H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
        EXPECT_GE(H5Dwrite(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
      };
      write("/rows/scale_m", scale);
      write("/rows/waist_position_m", std::vector<double>(waist_rows * 3, 0.5));
    }
    try {
      read_training_data(path, {"both"}, std::nullopt);
    } catch (const InputError& e) {
      return std::string(e.what()).substr(path.size());
    }
    return std::string();
  };
  std::vector<double> scale(rows, 0.9);
  EXPECT_EQ(error_of("good", scale, rows), "");
  scale[7] = 0;
  EXPECT_EQ(error_of("zero", scale, rows), ": error: object '/rows/scale_m': row 7 is 0, expected a finite number > 0");
  scale[7] = std::nan("");
  EXPECT_EQ(error_of("nan", scale, rows), ": error: object '/rows/scale_m': row 7 is nan, expected a finite number > 0");
  scale[7] = -1;
  EXPECT_EQ(error_of("negative", scale, rows), ": error: object '/rows/scale_m': row 7 is -1, expected a finite number > 0");
  scale[7] = 0.9;
  EXPECT_EQ(error_of("short", scale, rows - 1), ": error: object '/rows/waist_position_m': 57 values, expected 3 per row for 20 rows");
  fs::remove_all(dir);
}

}  // namespace test_model_file
