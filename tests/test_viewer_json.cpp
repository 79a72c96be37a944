// The viewer document's reader check (infer/pose_json.h validate_viewer_json), against what the
// writer (viewer_json) produces: the written document passes, one defect each fails at its path.
#include <gtest/gtest.h>

#include <functional>

#include "infer/pose_json.h"
#include "support/test_support.h"

namespace posemend::test_viewer_json {
namespace {

nlohmann::json written(int frames, bool with_input) {
  PoseSequence s;
  s.fps = 30;
  s.resize(frames);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < kJointCount; ++j) {
      s.position_m[PoseSequence::at(f, j)] = Vec3(0.1 * j, 1.0 + 0.01 * f, 2.0);
      s.rotation[PoseSequence::at(f, j)] = Quat::Identity();
      s.confidence[PoseSequence::at(f, j)] = j == 3 && f == 1 ? 0.0f : 1.0f;
    }
  return viewer_json(s, with_input ? &s : nullptr, nullptr, &s, Convention::kNative);
}

std::string error_of(const nlohmann::json& doc) {
  return test::input_error_of([&] { validate_viewer_json(doc, "v.json"); });
}

std::string error_after(const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json doc = written(3, true);
  edit(doc);
  return error_of(doc);
}

}  // namespace

TEST(ViewerJson, TheWrittenDocumentPasses) {
  EXPECT_EQ(error_of(written(3, true)), "no error");
  EXPECT_EQ(error_of(written(1, false)), "no error");
}

TEST(ViewerJson, EachDefectIsNamedByItsJsonPath) {
  EXPECT_EQ(error_of(nlohmann::json::array()),
            "v.json: error: /: expected a JSON object (a posemend-viewer document from posemend denoise --format json)");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["format"] = "other"; }),
            "v.json: error: /format: expected \"posemend-viewer\" (write one with posemend denoise --format json), got \"other\"");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["format_version"] = 2; }),
            "v.json: error: /format_version: version 2 is not supported (supported: 1)");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["fps"] = 0; }), "v.json: error: /fps: expected a positive number");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["frames"] = 2.5; }), "v.json: error: /frames: expected a positive integer");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["convention"] = "left"; }), "v.json: error: /convention: expected \"native\" or \"unity\"");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["convention"] = 1; }), "v.json: error: /convention: expected \"native\" or \"unity\"");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["sequences"].erase("output"); }), "v.json: error: /sequences/output: missing");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["sequences"]["truth"] = d["sequences"]["output"]; }),
            "v.json: error: /sequences/truth: unknown sequence (expected output, input, ground_truth)");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["sequences"]["input"].erase(2); }), "v.json: error: /sequences/input: expected 3 frames");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["sequences"]["output"][1]["positions"].erase(16); }),
            "v.json: error: /sequences/output/1/positions: expected 17 joints");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["sequences"]["input"][2]["rotations"][5] = {0, 0, 1}; }),
            "v.json: error: /sequences/input/2/rotations/5: expected 4 numbers");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["occluded"][1] = {17}; }),
            "v.json: error: /occluded/1: expected a list of joint indices 0..16");
  EXPECT_EQ(error_after([](nlohmann::json& d) { d["occluded"].erase(0); }),
            "v.json: error: /occluded: expected 3 lists of joint indices");
}

}  // namespace posemend::test_viewer_json
