// posemend prepare: the HDF5 training file, its splits, the calibrated noise, bad trials.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <omp.h>

#include "core/h5.h"
#include "core/text.h"
#include "mocap/pipeline.h"
#include "support/test_support.h"
#include "train/dataset.h"
#include "train/prepare.h"

namespace test_prepare {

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
  EXPECT_EQ(config_error(R"({"fpss": 30})"), "p.json: error: /fpss: unknown key, expected one of augment, fps, mapping, noise, pipeline, split");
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

namespace {

PrepareConfig sensor_config(const std::string& extra_split = "[\"16\"]", bool position_rotations = false) {
  nlohmann::json j = nlohmann::json::parse(
      R"({"noise": {"model": "sensor", "sensor_file": ")" + test::source_dir() +
      R"(/configs/noise/kinect_v1_msr.json"}, "augment": {"mirror": true, "bone_scale": 0.1, "speed": [0.8, 1.25]},
          "split": {"test_subjects": )" + extra_split + "}}");
  if (position_rotations) j["augment"]["position_rotations"] = true;
  return PrepareConfig::from_json(&j, "s.json");
}

std::string file_bytes(const std::string& path) { return read_text_file(path); }

}  // namespace

TEST(PrepareSensor, AddsTheSensorVariantAndTrainingOnlyAugmentedCopies) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  const std::string dir = small_cmu(cmu);
  const PrepareConfig config = sensor_config();
  const PrepareSummary s = prepare_dataset(dir, dir + "/s.h5", config, mapping_dir(), false);
  EXPECT_EQ(s.augmented_sequences, 2);  // 02_01 and 02_02; 16_01 is a test trial
  const h5::File f = h5::File::open_read(dir + "/s.h5");
  std::vector<hsize_t> dims, sd;
  const auto clean = f.read_float("/features/clean", &dims);
  const auto sensor = f.read_float("/features/sensor", &sd);
  EXPECT_EQ(sd, dims);
  const auto occ = f.read_uint16("/rows/occluded_sensor");
  ASSERT_EQ(occ.size(), dims[0]);
  long occluded = 0;
  for (std::size_t r = 0; r < occ.size(); ++r)
    for (int j = 0; j < kFeatureJointCount; ++j) {
      const float* x = sensor.data() + r * 112 + static_cast<std::size_t>(j) * 7;
      if (((occ[r] >> j) & 1u) == 0) continue;
      ++occluded;
      ASSERT_EQ(x[0], 0.0f);
      ASSERT_EQ(x[1], 0.0f);
      ASSERT_EQ(x[2], 0.0f);
      ASSERT_EQ(x[6], 1.0f);
    }
  EXPECT_GT(occluded, 0);
  EXPECT_GT(s.mae_sensor, 0.0);
  // Augmented copies: after the originals, from training trials, never test rows.
  const auto names = f.read_strings("/sequences/name");
  const auto what = f.read_strings("/sequences/augmentation");
  const auto source = f.read_int64("/sequences/source");
  ASSERT_EQ(names.size(), 5u);
  EXPECT_EQ(what[0], "");
  EXPECT_NE(what[3].find("mirror"), std::string::npos);
  EXPECT_NE(what[3].find("of 02_01"), std::string::npos);
  EXPECT_EQ(source[3], 0);
  const auto seq = f.read_int32("/rows/sequence");
  const auto test_rows = f.read_uint8("/splits/subject"), random_test = f.read_uint8("/splits/random_frames");
  long random_original = 0;
  for (std::size_t r = 0; r < seq.size(); ++r)
    if (seq[r] >= 3) {
      ASSERT_EQ(test_rows[r], 0);
      ASSERT_EQ(random_test[r], 0) << "augmented rows are training rows in the random split too";
    } else {
      random_original += random_test[r];
    }
  EXPECT_GT(random_original, 0);
  EXPECT_NE(f.string_attribute("/", "augment").find("\"mirror\":true"), std::string::npos);
  EXPECT_TRUE(f.has_attribute("/", "sensor_noise"));
  // The originals keep their rows: the paper's variants of those rows are the default file's.
  const std::string plain = dir + "/plain.h5";
  prepare_dataset(dir, plain, PrepareConfig::from_json(nullptr, "-"), mapping_dir(), false);
  const h5::File g = h5::File::open_read(plain);
  const auto both = f.read_float("/features/both"), plain_both = g.read_float("/features/both");
  ASSERT_GT(both.size(), plain_both.size());
  EXPECT_TRUE(std::equal(plain_both.begin(), plain_both.end(), both.begin()));
  EXPECT_FALSE(g.exists("/features/sensor"));
  // Training reads the variant (train's data.input "sensor"); a file without it says how to make one.
  const TrainingData d = read_training_data(dir + "/s.h5", {"sensor"}, std::nullopt);
  EXPECT_EQ(d.sensor, sensor);
  try {
    read_training_data(plain, {"sensor"}, std::nullopt);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plain.h5: error: object '/features/sensor' is missing"), std::string::npos) << e.what();
  }
  EXPECT_EQ(g.string_attribute("/", "config").find("augment"), std::string::npos) << "the default file's metadata is unchanged";
  fs::remove_all(dir);
}

namespace {

// Over rows [rows] of a features array: the mean and the largest angle (radians) between a joint's
// rotated canonical axis and the direction to its child, over joints that have a child and are
// tracked with all their children (a lost child resets its parent's rotation; `occluded`: the
// rows' masks, bit j - 1 for joint j).
std::pair<double, double> axis_to_child_angles(const std::vector<float>& x, const std::vector<std::uint16_t>& occluded,
                                               const std::vector<std::size_t>& rows) {
  double sum = 0, most = 0;
  long n = 0;
  for (std::size_t r : rows)
    for (int j = 1; j < kJointCount; ++j) {
      const int c = kJointChild[static_cast<std::size_t>(j)];
      bool lost = c < 0 || ((occluded[r] >> (j - 1)) & 1u);
      for (int k = 1; k < kJointCount; ++k) lost = lost || (kJointParent[static_cast<std::size_t>(k)] == j && ((occluded[r] >> (k - 1)) & 1u));
      if (lost) continue;
      const float* o = x.data() + r * 112 + static_cast<std::size_t>(j - 1) * 7;
      const float* oc = x.data() + r * 112 + static_cast<std::size_t>(c - 1) * 7;
      const Quat q = test::quat_of_xyzw(o + 3);
      const Vec3 d = test::vec3_of(oc) - test::vec3_of(o);
      const double a = std::acos(std::clamp((q.normalized() * canonical_axis(j)).dot(d.normalized()), -1.0, 1.0));
      sum += a;
      most = std::max(most, a);
      ++n;
    }
  return {n > 0 ? sum / static_cast<double>(n) : 0.0, most};
}

}  // namespace

// augment.position_rotations: the copies carry the rotations a position-only sensor reports (each
// joint's canonical axis on the direction to its child), in the clean rows and, from the jittered
// positions, in the sensor rows; the originals keep the mocap's rotations and their sensor rows the
// clean rotations under jittered positions.
TEST(PrepareSensor, PositionRotationsDeriveTheCopiesRotationsFromTheirPositions) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  const std::string dir = small_cmu(cmu);
  const PrepareConfig config = sensor_config("[\"16\"]", true);
  prepare_dataset(dir, dir + "/s.h5", config, mapping_dir(), false);
  const h5::File f = h5::File::open_read(dir + "/s.h5");
  const auto clean = f.read_float("/features/clean"), sensor = f.read_float("/features/sensor");
  const auto occ = f.read_uint16("/rows/occluded_sensor");
  const auto seq = f.read_int32("/rows/sequence");
  const std::vector<std::uint16_t> none(occ.size(), 0);
  std::vector<std::size_t> originals, copies;
  for (std::size_t r = 0; r < seq.size(); ++r) (seq[r] >= 3 ? copies : originals).push_back(r);
  ASSERT_FALSE(copies.empty());
  const auto copy_clean = axis_to_child_angles(clean, none, copies), copy_sensor = axis_to_child_angles(sensor, occ, copies);
  const auto orig_clean = axis_to_child_angles(clean, none, originals), orig_sensor = axis_to_child_angles(sensor, occ, originals);
  std::cout << "axis-to-child angle, mean / max degrees: copies clean " << copy_clean.first * 180 / M_PI << " / "
            << copy_clean.second * 180 / M_PI << ", sensor " << copy_sensor.first * 180 / M_PI << " / " << copy_sensor.second * 180 / M_PI
            << "; originals clean " << orig_clean.first * 180 / M_PI << ", sensor " << orig_sensor.first * 180 / M_PI << "\n";
  EXPECT_LT(copy_clean.second, 1e-3);
  EXPECT_LT(copy_sensor.second, 1e-3);
  EXPECT_GT(orig_sensor.first, 3 * orig_clean.first + 1e-3) << "the originals' sensor rows keep the clean rotations";
  const auto what = f.read_strings("/sequences/augmentation");
  EXPECT_NE(what[3].find("position-rotations"), std::string::npos) << what[3];
  EXPECT_EQ(what[0], "");
  EXPECT_NE(f.string_attribute("/", "augment").find("\"position_rotations\":true"), std::string::npos);
  // Without the key the file's metadata does not name it (older files keep their bytes).
  EXPECT_EQ(sensor_config().resolved["augment"].count("position_rotations"), 0u);
  fs::remove_all(dir);
}

TEST(PrepareSensor, SameBytesAtAnyThreadCount) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  const std::string dir = small_cmu(cmu);
  const PrepareConfig config = sensor_config();
  omp_set_num_threads(1);
  prepare_dataset(dir, dir + "/one.h5", config, mapping_dir(), false);
  omp_set_num_threads(2);
  prepare_dataset(dir, dir + "/two.h5", config, mapping_dir(), false);
  omp_set_num_threads(omp_get_num_procs());
  EXPECT_TRUE(file_bytes(dir + "/one.h5") == file_bytes(dir + "/two.h5"));
  fs::remove_all(dir);
}

TEST(PrepareSensor, BadSensorFileGetsItsLocatedError) {
  const std::string dir = test::temp_dir("prep-noise");
  write_file_atomically(dir + "/n.json", "{\"fps\": 15, \"jitter\": {\"rho\": 2}}\n");
  std::string e = config_error(R"({"noise": {"model": "sensor", "sensor_file": ")" + dir + R"(/n.json"}})");
  EXPECT_NE(e.find(dir + "/n.json: error: /jitter/rho: expected a number in [0, "), std::string::npos) << e;
  write_file_atomically(dir + "/n.json", "{\"fps\": 15,\n \"jitter\": }\n");
  e = config_error(R"({"noise": {"model": "sensor", "sensor_file": ")" + dir + R"(/n.json"}})");
  EXPECT_NE(e.find(dir + "/n.json:2:"), std::string::npos) << e;
  e = config_error(R"({"augment": {"speed": [1.5, 1.2]}})");
  EXPECT_NE(e.find("p.json: error: /augment/speed: expected [min, max]"), std::string::npos) << e;
  fs::remove_all(dir);
}

}  // namespace test_prepare
