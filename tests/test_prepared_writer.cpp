// The one prepared-file writer (train/prepared_file.h), which prepare and the tests' synthetic
// files share: what it writes reads back through read_training_data, the optional parts appear
// only when given, and a failed write leaves nothing under the name.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "core/h5.h"
#include "support/test_support.h"
#include "train/dataset.h"
#include "train/prepared_file.h"

namespace posemend::test_prepared_writer {
namespace {

// Two sequences of 2 and 3 rows, every feature the row index; the second sequence is the test one.
PreparedArrays five_rows() {
  PreparedArrays a;
  const std::size_t n = 5;
  for (std::size_t r = 0; r < n; ++r)
    for (int k = 0; k < kFeatureCount; ++k) a.clean.push_back(static_cast<float>(r));
  a.occlusions = a.displacements = a.both = a.clean;
  a.row_sequence = {0, 0, 1, 1, 1};
  a.row_frame = {0, 1, 0, 1, 2};
  a.row_subject = {7, 7, 8, 8, 8};
  a.occluded = {0, 1, 2, 3, 4};
  a.occluded_both = {4, 3, 2, 1, 0};
  a.split_subject = {0, 0, 1, 1, 1};
  a.split_random_frames = {1, 0, 0, 0, 0};
  a.names = {"a", "b"};
  a.starts = {0, 2};
  a.lengths = {2, 3};
  return a;
}

}  // namespace

TEST(PreparedWriter, ReadsBackAndWritesOptionalPartsOnlyWhenGiven) {
  const test::TempDir dir("prepared_writer");
  const std::string plain = dir.path() + "/plain.h5", full = dir.path() + "/full.h5";
  write_prepared_file(plain, five_rows(), {});
  const TrainingData d = read_training_data(plain, {"occlusions", "both"}, std::nullopt);
  EXPECT_EQ(d.rows, 5);
  EXPECT_EQ(d.split, "subject");
  EXPECT_EQ(d.sequence_names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(d.test, (std::vector<std::uint8_t>{0, 0, 1, 1, 1}));
  EXPECT_EQ(d.occluded_both, (std::vector<std::uint16_t>{4, 3, 2, 1, 0}));
  EXPECT_EQ(d.clean[4 * kFeatureCount], 4.0f);
  {
    const h5::File f = h5::File::open_read(plain);
    for (const char* absent : {"/features/sensor", "/rows/scale_m", "/sequences/subject", "/sequences/augmentation"})
      EXPECT_FALSE(f.exists(absent)) << absent;
    EXPECT_FALSE(f.has_attribute("/", "noise"));
  }

  PreparedArrays a = five_rows();
  a.sensor = a.clean;
  a.occluded_sensor = {1, 1, 1, 1, 1};
  a.row_scale_m.assign(5, 0.25);
  a.waist_position_m.assign(15, 0.0);
  a.waist_rotation.assign(20, 0.0);
  a.waist_residual.assign(20, 0.0);
  a.augmentation = {"", "mirror of a"};
  a.source = {0, 0};
  PreparedAttributes t;
  t.default_split = "random_frames";
  t.provenance.emplace().sensor_noise_json = "{}";
  write_prepared_file(full, a, t);
  const TrainingData s = read_training_data(full, {"sensor"}, std::nullopt);
  EXPECT_EQ(s.split, "random_frames");
  EXPECT_EQ(s.occluded_sensor, a.occluded_sensor);
  const h5::File f = h5::File::open_read(full);
  for (const char* present : {"/features/sensor", "/rows/scale_m", "/rows/waist_residual", "/sequences/augmentation", "/sequences/source"})
    EXPECT_TRUE(f.exists(present)) << present;
  EXPECT_TRUE(f.has_attribute("/", "sensor_noise"));
  EXPECT_FALSE(f.has_attribute("/", "augment"));
}

TEST(PreparedWriter, AFailedWriteLeavesNothing) {
  const test::TempDir dir("prepared_writer_fail");
  const std::string missing = dir.path() + "/no/such/folder/p.h5";
  try {
    write_prepared_file(missing, five_rows(), {});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace posemend::test_prepared_writer
