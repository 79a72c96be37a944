// The occlusion statistics of `posemend inspect` (train/occlusion_stats.h), on hand-made frames.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "train/occlusion_stats.h"

namespace posemend::test_occlusion_stats {
namespace {

// `occluded[f]` joints occluded in frame f (joints 0..n-1); -1: the frame has no skeleton (all 17).
PoseSequence frames_with(const std::vector<int>& occluded) {
  PoseSequence s;
  s.fps = 30;
  s.resize(static_cast<int>(occluded.size()));
  for (int f = 0; f < s.frames; ++f) {
    const int n = occluded[static_cast<std::size_t>(f)] < 0 ? kJointCount : occluded[static_cast<std::size_t>(f)];
    for (int j = 0; j < kJointCount; ++j) s.confidence[PoseSequence::at(f, j)] = j < n ? 0.0f : 0.8f;
  }
  return s;
}

}  // namespace

TEST(OcclusionStats, HistogramPerJointRatesAndFramesWithoutASkeleton) {
  OcclusionStats st;
  st.add(frames_with({0, 2, 2, -1, 5}), nullptr);
  EXPECT_EQ(st.frames, 5);
  EXPECT_EQ(st.no_skeleton, 1);
  EXPECT_EQ(st.skeleton_frames(), 4);
  EXPECT_EQ(st.histogram[0], 1);
  EXPECT_EQ(st.histogram[2], 2);
  EXPECT_EQ(st.histogram[5], 1);
  EXPECT_EQ(st.with_occlusion(), 3);
  EXPECT_EQ(st.max_occluded(), 5);
  EXPECT_EQ(st.per_joint[0], 3);  // frames 1, 2, 4
  EXPECT_EQ(st.per_joint[4], 1);
  EXPECT_EQ(st.per_joint[5], 0);
  // An explicit no-skeleton flag wins over the all-occluded rule, both ways.
  OcclusionStats flagged;
  const std::vector<char> missing = {1, 0};
  flagged.add(frames_with({0, -1}), &missing);
  EXPECT_EQ(flagged.no_skeleton, 1);
  EXPECT_EQ(flagged.histogram[0], 0);
  EXPECT_EQ(flagged.histogram[kJointCount], 1);
  EXPECT_EQ(OcclusionStats{}.max_occluded(), 0);
  EXPECT_DOUBLE_EQ(occlusion_share(1, 0), 0.0);
}

TEST(OcclusionStats, JsonReadsBackWithTheFiguresAndAnyPath) {
  OcclusionStats st;
  st.msr_files = 2;
  st.add(frames_with({0, 1, 1, -1}), nullptr);
  // Quotes, a backslash, control characters, UTF-8 and a stray byte in the path (a folder name).
  const std::string path = "dir \"q\"\\\t\n\x01 caf\xC3\xA9 \xFF.txt";
  const std::string text = occlusion_stats_json(path, st);
  ASSERT_EQ(text.back(), '\n');
  const nlohmann::json j = nlohmann::json::parse(text);
  EXPECT_EQ(j["input"].get<std::string>(), "dir \"q\"\\\t\n\x01 caf\xC3\xA9 \xEF\xBF\xBD.txt");  // the stray byte replaced
  EXPECT_EQ(j["msr_files"], 2);
  EXPECT_FALSE(j.contains("sensor_files"));
  EXPECT_EQ(j["frames"], 4);
  EXPECT_EQ(j["frames_without_skeleton"], 1);
  EXPECT_EQ(j["occluded_joints_histogram"].size(), static_cast<std::size_t>(kJointCount + 1));
  EXPECT_EQ(j["occluded_joints_histogram"][1], 2);
  EXPECT_NEAR(j["share_with_occlusion"].get<double>(), 2.0 / 3.0, 1e-6);
  EXPECT_NEAR(j["per_joint_occlusion_rate"]["waist"].get<double>(), 2.0 / 3.0, 1e-6);
  EXPECT_EQ(j["max_occluded_per_frame"], 1);
  const std::string report = occlusion_stats_report("x", st, 1);
  EXPECT_NE(report.find("input            x (2 MSR files, 0 CSV files, 1 unreadable)\n"), std::string::npos) << report;
  EXPECT_NE(report.find("with occlusion   2 of 3 frames (66.67%), 1 to 1 occluded joints per pose\n"), std::string::npos) << report;
}

}  // namespace posemend::test_occlusion_stats
