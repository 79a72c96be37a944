// The residual and windowed formulations (issue 12): the window over a sequence and its padding,
// the causal hold, training from whole sequences, the model file, the stream's ring buffer and
// its reset on a lost body, and what a stream refuses (look-ahead) and run_features checks (the row width).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "infer/denoiser.h"
#include "infer/formulation.h"
#include "infer/model_file.h"
#include "infer/joint_policy.h"
#include "infer/settings_json.h"
#include "mocap/bone_prior.h"
#include "mocap/kinect17.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"
#include "support/walking_figure.h"
#include "train/dataset.h"
#include "train/trainer.h"

namespace test_temporal_models {

using namespace posemend;

namespace {

Formulation formulation(const std::string& kind, int window, int lookahead = 0) {
  Formulation f;
  f.kind = kind == "residual" ? Formulation::Kind::kResidual : Formulation::Kind::kPlain;
  f.window = window;
  f.lookahead = lookahead;
  return f;
}

// An untrained model of the formulation (identity z-scores, He weights from `seed`).
ModelFile formulated_model(const Formulation& f, int width, unsigned seed, nn::ModelKind kind = nn::ModelKind::resnet) {
  ModelFile mf;
  mf.formulation = f;
  mf.spec.kind = kind;
  mf.spec.width = width;
  mf.spec.blocks = kind == nn::ModelKind::tcn ? 2 : 1;
  apply_formulation(mf.spec, f);
  mf.spec.seed = seed;
  mf.model = nn::build_model(mf.spec);
  mf.pipeline = {{"skeleton", "kinect17"}, {"joint_order", kinect17_joint_order()}, {"feature_layout_version", kFeatureLayoutVersion},
                 {"alignment", "full"},    {"scale", "first-frame"},               {"fps", 30.0}};
  mf.training = {{"note", "untrained, for tests"}};
  return mf;
}

// Frames whose 112 features are all frame index + 1 (so a window shows which frames it holds).
std::vector<float> numbered_frames(int n) {
  std::vector<float> v(static_cast<std::size_t>(n) * kFeatureCount);
  for (int t = 0; t < n; ++t)
    for (int k = 0; k < kFeatureCount; ++k) v[static_cast<std::size_t>(t * kFeatureCount + k)] = static_cast<float>(t + 1);
  return v;
}

// A residual formulation with the given hold (hold_occluded reads only the hold and its gap).
Formulation residual_hold(Formulation::Hold hold) {
  Formulation f;
  f.kind = Formulation::Kind::kResidual;
  f.hold = hold;
  return f;
}

// The frame numbers a window holds (feature 0 of each block).
std::vector<int> window_frames(const Formulation& f, const std::vector<float>& frames, const std::vector<std::uint16_t>& masks, long t) {
  std::vector<float> in(static_cast<std::size_t>(f.inputs()));
  window_input(f, frames.data(), masks.data(), static_cast<long>(masks.size()), t, in.data());
  std::vector<int> out;
  for (int k = 0; k < f.window; ++k) out.push_back(static_cast<int>(in[static_cast<std::size_t>(k * f.frame_inputs())]) - 1);
  return out;
}

}  // namespace

TEST(Window, PadsTheFirstFramesWithTheFirstAndLooksAheadWithinTheSequence) {
  const std::vector<float> frames = numbered_frames(4);
  const std::vector<std::uint16_t> masks(4, 0);
  const Formulation causal = formulation("plain", 3);
  EXPECT_EQ(window_frames(causal, frames, masks, 0), (std::vector<int>{0, 0, 0}));
  EXPECT_EQ(window_frames(causal, frames, masks, 1), (std::vector<int>{0, 0, 1}));
  EXPECT_EQ(window_frames(causal, frames, masks, 3), (std::vector<int>{1, 2, 3}));
  const Formulation ahead = formulation("plain", 3, 1);
  EXPECT_EQ(window_frames(ahead, frames, masks, 0), (std::vector<int>{0, 0, 1}));
  EXPECT_EQ(window_frames(ahead, frames, masks, 3), (std::vector<int>{2, 3, 3}));
}

TEST(Window, ResidualBlocksCarryTheVisibilityFlags) {
  const std::vector<float> frames = numbered_frames(2);
  const std::vector<std::uint16_t> masks{0, 1u << 4};
  const Formulation f = formulation("residual", 2);
  ASSERT_EQ(f.frame_inputs(), kFeatureCount + kFeatureJointCount);
  std::vector<float> in(static_cast<std::size_t>(f.inputs()));
  window_input(f, frames.data(), masks.data(), 2, 1, in.data());
  for (int j = 0; j < kFeatureJointCount; ++j) {
    EXPECT_EQ(in[static_cast<std::size_t>(kFeatureCount + j)], 1.0f) << "frame 0: all tracked";
    EXPECT_EQ(in[static_cast<std::size_t>(f.frame_inputs() + kFeatureCount + j)], j == 4 ? 0.0f : 1.0f) << "frame 1, joint " << j;
  }
}

TEST(Hold, OccludedFeaturesKeepTheirLastObservedValueWithinTheSequence) {
  std::vector<float> frames = numbered_frames(4);
  // Joint 3 occluded in frames 0 and 2: never observed before frame 0 (keeps the encoding), held
  // from frame 1 in frame 2. Its parent's rotation is reset with it (observed_features).
  const std::vector<std::uint16_t> masks{1u << 3, 0, 1u << 3, 0};
  for (int t : {0, 2})
    for (int k = 0; k < kFeaturesPerJoint; ++k) frames[static_cast<std::size_t>(t * kFeatureCount + 3 * kFeaturesPerJoint + k)] = 0.0f;
  std::vector<float> held(frames.size());
  hold_occluded(frames.data(), masks.data(), 4, held.data(), residual_hold(Formulation::Hold::kValue));
  const std::size_t j3 = 3 * kFeaturesPerJoint;
  const float never = held.at(j3), kept = held.at(2 * kFeatureCount + j3), again = held.at(3 * kFeatureCount + j3),
              other = held.at(2 * kFeatureCount);
  EXPECT_EQ(never, 0.0f) << "never observed: the occlusion encoding";
  EXPECT_EQ(kept, 2.0f) << "held from frame 1";
  EXPECT_EQ(again, 4.0f) << "observed again";
  EXPECT_EQ(other, 3.0f) << "another joint is untouched";
}

// hold "bone": an occluded joint's position keeps its last observed offset from its parent, whose
// position of the same frame may itself be held; its rotation keeps its value, as with "value".
TEST(Hold, BoneHoldFollowsTheParentDownTheChain) {
  std::vector<float> frames = numbered_frames(4);  // every feature of frame t is t + 1
  const int elbow = kLeftElbow - 1, wrist = kLeftWrist - 1, shoulder = kLeftShoulder - 1;  // feature joints
  ASSERT_EQ(kJointParent[kLeftWrist] - 1, elbow);
  ASSERT_EQ(kJointParent[kLeftElbow] - 1, shoulder);
  const auto at = [](int t, int joint, int axis) { return static_cast<std::size_t>(t * kFeatureCount + joint * kFeaturesPerJoint + axis); };
  for (int c = 0; c < 3; ++c) {
    frames[at(1, wrist, c)] = 7.0f;  // 5 from the elbow (2) in frame 1
    frames[at(2, elbow, c)] = 3.5f;  // 0.5 from the shoulder (3) in frame 2
  }
  // The wrist occluded in frames 2 and 3, the elbow in frame 3.
  const std::vector<std::uint16_t> masks{0, 0, static_cast<std::uint16_t>(1u << wrist),
                                         static_cast<std::uint16_t>((1u << wrist) | (1u << elbow))};
  for (int t : {2, 3})
    for (int k = 0; k < kFeaturesPerJoint; ++k) frames[at(t, wrist, k)] = 0.0f;
  for (int k = 0; k < kFeaturesPerJoint; ++k) frames[at(3, elbow, k)] = 0.0f;
  std::vector<float> bone(frames.size()), value(frames.size());
  hold_occluded(frames.data(), masks.data(), 4, bone.data(), residual_hold(Formulation::Hold::kBone));
  hold_occluded(frames.data(), masks.data(), 4, value.data(), residual_hold(Formulation::Hold::kValue));
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(bone[at(2, wrist, c)], 8.5f) << "elbow 3.5 + 5";
    EXPECT_EQ(bone[at(3, elbow, c)], 4.5f) << "shoulder 4 + 0.5";
    EXPECT_EQ(bone[at(3, wrist, c)], 9.5f) << "the held elbow 4.5 + 5";
    EXPECT_EQ(value[at(2, wrist, c)], 7.0f);
    EXPECT_EQ(value[at(3, wrist, c)], 7.0f);
    EXPECT_EQ(value[at(3, elbow, c)], 3.5f);
  }
  EXPECT_EQ(bone[at(3, wrist, 3)], 2.0f) << "a rotation is held at its value (frame 1's)";
  EXPECT_EQ(bone[at(3, shoulder, 0)], 4.0f) << "observed joints pass through";
  // The stream's one-frame state gives the same rows (the very same code per frame).
  HoldState stream(Formulation::Hold::kBone);
  stream.reset();
  std::vector<float> row(kFeatureCount);
  for (int t = 0; t < 4; ++t) {
    stream.push(frames.data() + static_cast<std::size_t>(t) * kFeatureCount, masks[static_cast<std::size_t>(t)], row.data());
    EXPECT_TRUE(std::equal(row.begin(), row.end(), bone.begin() + t * kFeatureCount)) << "frame " << t;
  }
}

// interp: in a gap observed again later, the offset from the parent goes in a straight line from
// the offset before the gap to the offset after it, added to the parent's position of each frame
// (per axis); a gap at the start takes the first offset, a gap to the end the last (bone);
// rotations are held, observed frames pass through; in place (out aliasing the input) too.
TEST(Hold, InterpFillsAGapWithTheParentPlusAnInterpolatedOffsetAndHoldsByBoneAfterTheLast) {
  const int wrist = kLeftWrist - 1, elbow = kLeftElbow - 1;
  const long n = 8;
  std::vector<float> frames(static_cast<std::size_t>(n * kFeatureCount), 1.0f);
  const auto at = [](long t, int joint, int axis) { return static_cast<std::size_t>(t * kFeatureCount + joint * kFeaturesPerJoint + axis); };
  const auto elbow_at = [](long t) { return t == 3 ? 10.0f : 2.0f + 0.5f * static_cast<float>(t); };  // a jump in frame 3
  for (long t = 0; t < n; ++t)
    for (int c = 0; c < 3; ++c) {
      frames[at(t, wrist, c)] = 10.0f * static_cast<float>(t) + static_cast<float>(c);
      frames[at(t, elbow, c)] = elbow_at(t);
    }
  // The wrist occluded in frame 0, frames 2-4 and frames 6-7 (the end).
  std::vector<std::uint16_t> masks(static_cast<std::size_t>(n), 0);
  for (long t : {0L, 2L, 3L, 4L, 6L, 7L}) {
    masks[static_cast<std::size_t>(t)] = static_cast<std::uint16_t>(1u << wrist);
    for (int k = 0; k < kFeaturesPerJoint; ++k) frames[at(t, wrist, k)] = 0.0f;
  }
  frames[at(1, wrist, 3)] = 0.25f;  // a rotation component seen in frame 1
  std::vector<float> out(frames.size());
  hold_occluded(frames.data(), masks.data(), n, out.data(), residual_hold(Formulation::Hold::kInterp));
  for (int c = 0; c < 3; ++c) {
    const float fc = static_cast<float>(c);
    const float off1 = 10.0f + fc - elbow_at(1), off5 = 50.0f + fc - elbow_at(5);  // the offsets around the gap
    EXPECT_FLOAT_EQ(out[at(0, wrist, c)], elbow_at(0) + off1) << "before the first observation: the first offset";
    for (long t : {2L, 3L, 4L})
      EXPECT_NEAR(out[at(t, wrist, c)], elbow_at(t) + off1 + static_cast<float>(t - 1) / 4.0f * (off5 - off1), 1e-5f) << t;
    EXPECT_NEAR(out[at(3, wrist, c)], 36.5f + fc, 1e-5f) << "with the elbow's jump, not the straight line's 30";
    EXPECT_FLOAT_EQ(out[at(5, wrist, c)], 50.0f + fc) << "observed";
    EXPECT_FLOAT_EQ(out[at(7, wrist, c)], elbow_at(7) + off5) << "after the last: bone held";
  }
  EXPECT_FLOAT_EQ(out[at(3, wrist, 3)], 0.25f) << "a rotation is held at its last observed value";
  std::vector<float> in_place = frames;
  hold_occluded(in_place.data(), masks.data(), n, in_place.data(), residual_hold(Formulation::Hold::kInterp));
  EXPECT_TRUE(std::equal(in_place.begin(), in_place.end(), out.begin())) << "the same when out is the input";
}

// interp with interp_value_gap: a gap of at most that many frames with observations on both
// sides is the joint's own straight line between them (the elbow's jump in frame 3 is not
// followed); a longer gap, and a gap at the start or the end, keep the offset interpolation.
TEST(Hold, InterpValueGapBridgesShortGapsByTheJointsOwnLine) {
  const int wrist = kLeftWrist - 1, elbow = kLeftElbow - 1;
  const long n = 10;
  std::vector<float> frames(static_cast<std::size_t>(n * kFeatureCount), 1.0f);
  const auto at = [](long t, int joint, int axis) { return static_cast<std::size_t>(t * kFeatureCount + joint * kFeaturesPerJoint + axis); };
  const auto elbow_at = [](long t) { return t == 3 ? 10.0f : 2.0f + 0.5f * static_cast<float>(t); };
  for (long t = 0; t < n; ++t)
    for (int c = 0; c < 3; ++c) {
      frames[at(t, wrist, c)] = 10.0f * static_cast<float>(t) + static_cast<float>(c);
      frames[at(t, elbow, c)] = elbow_at(t);
    }
  // The wrist occluded in frames 2-4 (3 frames) and 7 (1 frame).
  std::vector<std::uint16_t> masks(static_cast<std::size_t>(n), 0);
  for (long t : {2L, 3L, 4L, 7L}) {
    masks[static_cast<std::size_t>(t)] = static_cast<std::uint16_t>(1u << wrist);
    for (int k = 0; k < kFeaturesPerJoint; ++k) frames[at(t, wrist, k)] = 0.0f;
  }
  Formulation f;
  f.kind = Formulation::Kind::kResidual;
  f.hold = Formulation::Hold::kInterp;
  f.window = 9;
  f.lookahead = 4;
  std::vector<float> offset(frames.size()), gap1(frames.size()), gap3(frames.size());
  hold_occluded(frames.data(), masks.data(), n, offset.data(), f);  // interp_value_gap 0: the original
  f.interp_value_gap = 1;
  hold_occluded(frames.data(), masks.data(), n, gap1.data(), f);
  f.interp_value_gap = 3;
  hold_occluded(frames.data(), masks.data(), n, gap3.data(), f);
  for (int c = 0; c < 3; ++c) {
    const float fc = static_cast<float>(c);
    EXPECT_NEAR(gap1[at(7, wrist, c)], 70.0f + fc, 1e-5f) << "one frame: halfway between frames 6 and 8";
    EXPECT_NEAR(gap1[at(3, wrist, c)], offset[at(3, wrist, c)], 0.0f) << "three frames: still by the offset";
    EXPECT_NEAR(offset[at(3, wrist, c)], 36.5f + fc, 1e-5f) << "the offset follows the elbow's jump";
    for (long t : {2L, 3L, 4L}) EXPECT_NEAR(gap3[at(t, wrist, c)], 10.0f * static_cast<float>(t) + fc, 1e-5f) << t;
  }
}

TEST(TrainConfigFormulation, InterpValueGapIsForTheInterpHoldAndRoundTrips) {
  const nlohmann::json ok = nlohmann::json::parse(
      R"({"formulation": {"kind": "residual", "hold": "interp", "window": 9, "lookahead": 4, "interp_value_gap": 2}})");
  const Formulation f = TrainConfig::from_json(&ok, "t.json").formulation;
  EXPECT_EQ(f.interp_value_gap, 2);
  EXPECT_EQ(formulation_to_json(f).at("interp_value_gap"), 2);
  EXPECT_FALSE(formulation_to_json(Formulation{}).contains("interp_value_gap")) << "written only when set: earlier files' bytes stay";
  const nlohmann::json bone = nlohmann::json::parse(R"({"formulation": {"kind": "residual", "hold": "bone", "interp_value_gap": 2}})");
  const std::string e = test::input_error_of([&] { TrainConfig::from_json(&bone, "t.json"); });
  EXPECT_NE(e.find("t.json: error: /formulation/interp_value_gap: 2 is for the interp hold"), std::string::npos) << e;
}

TEST(TrainConfigFormulation, InterpHoldIsOfflineOnly) {
  const nlohmann::json ok = nlohmann::json::parse(R"({"formulation": {"kind": "residual", "hold": "interp", "window": 9, "lookahead": 4}})");
  const Formulation f = TrainConfig::from_json(&ok, "t.json").formulation;
  EXPECT_EQ(f.hold, Formulation::Hold::kInterp);
  EXPECT_EQ(formulation_to_json(f).at("hold"), "interp");
  const nlohmann::json causal = nlohmann::json::parse(R"({"formulation": {"kind": "residual", "hold": "interp", "window": 9}})");
  try {
    TrainConfig::from_json(&causal, "t.json");
    ADD_FAILURE() << "no error for a causal interp model";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/formulation/hold: interp looks at the rest of the sequence"), std::string::npos) << e.what();
  }
}

TEST(TrainConfigFormulation, HoldIsValueOrBoneAndBoneNeedsTheResidualFormulation) {
  const nlohmann::json bone = nlohmann::json::parse(R"({"formulation": {"kind": "residual", "hold": "bone"}})");
  const TrainConfig c = TrainConfig::from_json(&bone, "t.json");
  EXPECT_EQ(c.formulation.hold, Formulation::Hold::kBone);
  EXPECT_EQ(formulation_to_json(c.formulation).at("hold"), "bone");
  EXPECT_EQ(TrainConfig::from_json(nullptr, "-").formulation.hold, Formulation::Hold::kValue);
  for (const auto& [text, message] :
       {std::pair<const char*, const char*>{R"({"formulation": {"hold": "bone"}})", "/formulation/hold: bone is for the residual formulation"},
        {R"({"formulation": {"kind": "residual", "hold": "parent"}})", "/formulation/hold"}}) {
    const nlohmann::json j = nlohmann::json::parse(text);
    try {
      TrainConfig::from_json(&j, "t.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
}

TEST(TrainConfigFormulation, FollowParentIsResidualOnlyWrittenOnlyWhenOnAndBuildsTheParentMap) {
  const nlohmann::json on = nlohmann::json::parse(R"({"formulation": {"kind": "residual", "hold": "bone", "follow_parent": true}})");
  const Formulation f = TrainConfig::from_json(&on, "t.json").formulation;
  EXPECT_TRUE(f.follow_parent);
  EXPECT_EQ(formulation_to_json(f).at("follow_parent"), true);
  EXPECT_FALSE(formulation_to_json(TrainConfig::from_json(nullptr, "-").formulation).contains("follow_parent"))
      << "off: the attribute's bytes are those of earlier models";
  // The map: the left elbow's x follows the left shoulder's x; rotations and the waist's
  // children (torso, hips) follow none.
  const nn::ResidualHead h = f.head();
  ASSERT_EQ(h.follow.size(), std::size_t{kFeatureCount});
  const auto pos = [](int joint, int axis) { return static_cast<std::size_t>((joint - 1) * kFeaturesPerJoint + axis); };
  EXPECT_EQ(h.follow[pos(kLeftElbow, 0)], static_cast<nn::Index>(pos(kLeftShoulder, 0)));
  EXPECT_EQ(h.follow[pos(kRightWrist, 2)], static_cast<nn::Index>(pos(kRightElbow, 2)));
  EXPECT_EQ(h.follow[pos(kLeftElbow, 3)], -1) << "a rotation";
  EXPECT_EQ(h.follow[pos(kLeftHip, 0)], -1) << "a child of the waist";
  EXPECT_NO_THROW(nn::validate(h));
  const nlohmann::json plain = nlohmann::json::parse(R"({"formulation": {"follow_parent": true}})");
  try {
    TrainConfig::from_json(&plain, "t.json");
    ADD_FAILURE() << "no error for follow_parent on the plain formulation";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/formulation/follow_parent: true is for the residual formulation"), std::string::npos) << e.what();
  }
}

TEST(TrainingWindows, NeverCrossASequenceBoundaryAndPadTheFirstFrames) {
  const std::string dir = test::temp_dir("windows");
  test::write_synthetic_prepared(dir + "/s.h5", 4, 10);
  const TrainingData d = read_training_data(dir + "/s.h5", {"both"}, std::nullopt);
  ASSERT_EQ(d.sequence_first, (std::vector<long>{0, 10, 20, 30}));
  ASSERT_EQ(d.sequence_rows, (std::vector<long>{10, 10, 10, 10}));
  nlohmann::json j = nlohmann::json::parse(R"({"formulation": {"kind": "plain", "window": 3}, "data": {"input": "both"}})");
  const TrainConfig c = TrainConfig::from_json(&j, "w.json");
  EXPECT_EQ(c.model.inputs, 3 * kFeatureCount);
  std::vector<float> in(static_cast<std::size_t>(c.formulation.inputs()));
  auto block_is_row = [&](int k, long row) {
    for (int i = 0; i < kFeatureCount; ++i)
      if (in[static_cast<std::size_t>(k * kFeatureCount + i)] != d.row(d.both, row)[i]) return false;
    return true;
  };
  // Row 10 is the first frame of sequence 1: its window is row 10 three times, never rows 8, 9.
  training_input(c, d, 10, 0, in.data());
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(block_is_row(k, 10)) << "block " << k;
  training_input(c, d, 11, 0, in.data());
  EXPECT_TRUE(block_is_row(0, 10) && block_is_row(1, 10) && block_is_row(2, 11));
  training_input(c, d, 29, 0, in.data());
  EXPECT_TRUE(block_is_row(0, 27) && block_is_row(1, 28) && block_is_row(2, 29));
  std::filesystem::remove_all(dir);
}

TEST(TrainConfigFormulation, DefaultsToPlainAndNamesTheJsonPathOfAnError) {
  const TrainConfig plain = TrainConfig::from_json(nullptr, "-");
  EXPECT_TRUE(plain.formulation.is_paper());
  EXPECT_EQ(plain.model.inputs, kFeatureCount);
  const nlohmann::json bad = nlohmann::json::parse(R"({"formulation": {"window": 2, "lookahead": 2}})");
  try {
    TrainConfig::from_json(&bad, "t.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "t.json: error: /formulation/lookahead: expected less than the window (2), got 2");
  }
  const nlohmann::json unknown = nlohmann::json::parse(R"({"formulation": {"kind": "residual", "K": 2}})");
  EXPECT_THROW(TrainConfig::from_json(&unknown, "t.json"), InputError);
}

// A residual windowed model trains from whole sequences, deterministically, and its file records
// the formulation; the denoiser reads it back and evaluates it per sequence.
class TrainResidualWindowed : public ::testing::TestWithParam<const char*> {};

TEST_P(TrainResidualWindowed, LearnsIsDeterministicAndRecordsItsFormulation) {
  const std::string dir = test::temp_dir("train-residual");
  test::write_synthetic_prepared(dir + "/s.h5");
  const std::string kind = GetParam();
  nlohmann::json j = nlohmann::json::parse(R"({"model": {"kind": ")" + kind + R"(", "width": 16}, "epochs": 4, "batch_size": 32, "threads": 1,
      "formulation": {"kind": "residual", "bound": 0.3, "window": 3},
      "cross_validation": {"folds": 2}, "early_stopping": {"patience": 0}})");
  const TrainConfig c = TrainConfig::from_json(&j, "r.json");
  train_model(c, dir + "/s.h5", dir + "/a", false, false);
  const ModelFile m = load_model(dir + "/a/model.h5");
  EXPECT_TRUE(m.formulation.residual());
  EXPECT_EQ(m.formulation.window, 3);
  EXPECT_FLOAT_EQ(static_cast<float>(m.formulation.bound), 0.3f);
  EXPECT_EQ(m.model.inputs(), 3 * (kFeatureCount + kFeatureJointCount));
  EXPECT_EQ(m.spec.kind == nn::ModelKind::tcn, kind == "tcn");
  if (kind == "tcn") {
    EXPECT_EQ(std::get<nn::TemporalConv>(m.model.layers[1]).steps, 3) << "the file's tcn runs over the window";
  }
  EXPECT_EQ(m.model.outputs(), 2 * kFeatureCount);
  ASSERT_FALSE(m.metrics.empty());
  EXPECT_LT(m.metrics.back().train_loss, m.metrics.front().train_loss) << "the loss falls";
  train_model(c, dir + "/s.h5", dir + "/b", false, false);
  EXPECT_EQ(load_model(dir + "/b/model.h5").model.params, m.model.params) << "same config, seed and thread: same weights";
  // The denoiser runs it on a sequence (each frame's window within it) to finite estimates.
  const Denoiser den(m);
  PoseSequence seq = test::walking_figure(30);
  for (int f = 3; f < 30; f += 4) seq.confidence[PoseSequence::at(f, kLeftWrist)] = 0.0f;
  const PoseSequence out = den.denoise(seq, FilterSettings{});
  for (const Vec3& p : out.position_m) EXPECT_TRUE(p.allFinite());
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Kinds, TrainResidualWindowed, ::testing::Values("resnet", "tcn"));

TEST(ModelFileFormulation, RoundTripsAndAPaperModelKeepsNoAttribute) {
  const std::string dir = test::temp_dir("formulation-file");
  Formulation f = formulation("residual", 4, 1);
  f.bound = 0.125;
  f.occluded_bound = 0.75;
  save_model(dir + "/r.h5", formulated_model(f, 8, 3));
  const ModelFile back = load_model(dir + "/r.h5");
  EXPECT_TRUE(back.formulation.residual());
  EXPECT_EQ(back.formulation.window, 4);
  EXPECT_EQ(back.formulation.lookahead, 1);
  EXPECT_EQ(back.formulation.bound, 0.125);
  EXPECT_EQ(back.formulation.occluded_bound, 0.75);
  save_model(dir + "/p.h5", formulated_model(Formulation{}, 8, 3));
  EXPECT_TRUE(load_model(dir + "/p.h5").formulation.is_paper()) << "a model file without the attribute is the paper's";
  std::filesystem::remove_all(dir);
}

// The stream holds the last K frames; offline denoise pads the same way. With the running-median
// scale the offline encoding equals the live one, so the two agree frame by frame.
class StreamWindowKinds : public ::testing::TestWithParam<nn::ModelKind> {};

TEST_P(StreamWindowKinds, EqualsOfflineDenoiseForACausalResidualWindowedModel) {
 for (const bool project : {false, true}) {
  SCOPED_TRACE(project ? "bones projected" : "bones free");
  Formulation form = formulation("residual", 4);
  form.project_bones = project;
  const Denoiser den(formulated_model(form, 32, 5, GetParam()));
  PoseSequence seq = test::walking_figure(40);
  for (int f = 2; f < 40; f += 3) seq.confidence[PoseSequence::at(f, kRightElbow)] = 0.0f;
  for (int f = 10; f < 18; ++f) seq.confidence[PoseSequence::at(f, kLeftWrist)] = 0.0f;
  PipelineSettings live = den.pipeline();
  live.scale = ScaleMode::kRunningMedian;
  const PoseSequence offline = den.denoise(seq, FilterSettings{}, &live);
  StreamDenoiser stream(den, FilterSettings{});
  std::array<Vec3, kJointCount> p{};
  std::array<Quat, kJointCount> q{};
  for (int f = 0; f < seq.frames; ++f) {
    ASSERT_EQ(stream.push(&seq.position_m[PoseSequence::at(f, 0)], &seq.rotation[PoseSequence::at(f, 0)], &seq.confidence[PoseSequence::at(f, 0)],
                          p.data(), q.data()),
              StreamPushResult::kOk);
    // Batch 1 against batches of 40: the products may round differently (tolerance ~1e-6 m).
    for (int j = 0; j < kJointCount; ++j) EXPECT_NEAR((p[static_cast<std::size_t>(j)] - offline.position_m[PoseSequence::at(f, j)]).norm(), 0.0, 1e-5) << f << " " << j;
  }
 }
}

// project_bones (Formulation, mocap/bone_prior.h): after the network, each frame's bones take the
// mean lengths the sensor showed in frames 0..t, except where the joint policy keeps the
// sensor's joints, which stay exactly where they were; the file records the setting even on the
// paper's plain network, and the JSON carries it only when on.
TEST(ProjectBones, GivesTheEstimatesBonesTheObservedLengthsKeepsPolicyJointsAndIsRecorded) {
  Formulation form = formulation("residual", 3);
  form.hold = Formulation::Hold::kBone;
  form.project_bones = true;
  const Denoiser den(formulated_model(form, 32, 5));
  PoseSequence seq = test::walking_figure(30);
  for (int f = 4; f < 30; f += 5) seq.confidence[PoseSequence::at(f, kLeftElbow)] = 0.0f;
  const PoseSequence all = den.denoise(seq, FilterSettings{});
  JointPolicy occluded_only;
  occluded_only.kind = JointPolicy::Kind::kOccluded;
  const PoseSequence kept = den.denoise(seq, FilterSettings{}, nullptr, occluded_only);
  BoneLengths lengths;
  double worst = 0;
  for (int f = 0; f < seq.frames; ++f) {
    lengths.observe(&seq.position_m[PoseSequence::at(f, 0)], &seq.confidence[PoseSequence::at(f, 0)]);
    for (int j = 1; j < kJointCount; ++j) {
      const double l = (all.position_m[PoseSequence::at(f, j)] - all.position_m[PoseSequence::at(f, kJointParent[static_cast<std::size_t>(j)])]).norm();
      worst = std::max(worst, std::abs(l - lengths.length(j)));
      if (seq.confidence[PoseSequence::at(f, j)] > 0)
        EXPECT_NEAR((kept.position_m[PoseSequence::at(f, j)] - seq.position_m[PoseSequence::at(f, j)]).norm(), 0.0, 1e-6) << f << " " << j;
    }
  }
  EXPECT_LT(worst, 2e-3) << "an untrained network's bones, projected onto the walk's (metres)";
  // Off, the same network's bones are its own: the projection is what made them the walk's.
  form.project_bones = false;
  const PoseSequence free = Denoiser(formulated_model(form, 32, 5)).denoise(seq, FilterSettings{});
  double free_worst = 0;
  for (int f = 0; f < seq.frames; ++f)
    for (int j = 1; j < kJointCount; ++j)
      free_worst = std::max(free_worst, std::abs((free.position_m[PoseSequence::at(f, j)] - free.position_m[PoseSequence::at(f, kJointParent[static_cast<std::size_t>(j)])]).norm() -
                                                 (seq.position_m[PoseSequence::at(f, j)] - seq.position_m[PoseSequence::at(f, kJointParent[static_cast<std::size_t>(j)])]).norm()));
  EXPECT_GT(free_worst, 10 * worst);
  // The records.
  EXPECT_EQ(formulation_to_json(den.formulation()).at("project_bones"), true);
  EXPECT_FALSE(formulation_to_json(form).contains("project_bones")) << "off: earlier models' bytes";
  EXPECT_NE(den.formulation().describe().find("bones projected"), std::string::npos);
  const std::string dir = test::temp_dir("project-bones");
  Formulation paper;
  paper.project_bones = true;
  save_model(dir + "/p.h5", formulated_model(paper, 8, 3));
  const ModelFile back = load_model(dir + "/p.h5");
  EXPECT_TRUE(back.formulation.project_bones);
  EXPECT_TRUE(back.formulation.is_paper()) << "the network is still the paper's";
  std::filesystem::remove_all(dir);
}

// The model's own filter (Formulation::filter): read from the formulation section (causal kinds
// only), written only when set (a model without one keeps its bytes), kept by the model file,
// named by describe(), and the fallback of a caller that chose none (filter_or).
TEST(ModelFilter, IsReadWrittenOnlyWhenSetKeptByTheFileAndCausal) {
  auto read = [](const std::string& text) {
    const nlohmann::json j = nlohmann::json::parse(text);
    ConfigNode n(&j, "t.json", "/formulation", nullptr);
    Formulation f = read_formulation(n);
    n.finish();
    return f;
  };
  const Formulation f = read(R"({"kind": "residual", "filter": {"kind": "one-euro", "one_euro": {"min_cutoff_hz": 4, "beta": 64}}})");
  EXPECT_EQ(f.filter.kind, FilterSettings::Kind::kOneEuro);
  EXPECT_EQ(f.filter.one_euro.min_cutoff_hz, 4.0);
  EXPECT_EQ(f.filter.one_euro.beta, 64.0);
  EXPECT_EQ(f.filter.one_euro.d_cutoff_hz, 1.0);
  EXPECT_NE(f.describe().find("One Euro 4/64/1 after"), std::string::npos) << f.describe();
  const nlohmann::json j = formulation_to_json(f);
  EXPECT_EQ(j.at("filter").at("one_euro").at("beta"), 64.0);
  EXPECT_EQ(read(j.dump()).filter.one_euro.min_cutoff_hz, 4.0) << "round trip";
  EXPECT_FALSE(formulation_to_json(Formulation{}).contains("filter")) << "none: earlier models' bytes";
  EXPECT_TRUE(Formulation{}.is_default());
  Formulation paper;
  paper.filter = f.filter;
  EXPECT_FALSE(paper.is_default()) << "so the file records it";
  FilterSettings sg;
  sg.kind = FilterSettings::Kind::kSg;
  EXPECT_EQ(paper.filter_or(sg).kind, FilterSettings::Kind::kOneEuro);
  EXPECT_EQ(Formulation{}.filter_or(sg).kind, FilterSettings::Kind::kSg);
  const std::string dir = test::temp_dir("model-filter");
  save_model(dir + "/p.h5", formulated_model(paper, 8, 3));
  const ModelFile back = load_model(dir + "/p.h5");
  EXPECT_EQ(back.formulation.filter.kind, FilterSettings::Kind::kOneEuro);
  EXPECT_EQ(back.formulation.filter.one_euro.beta, 64.0);
  std::filesystem::remove_all(dir);
  // Errors name the path: an offline filter, an unknown kind, a bad parameter, an unknown key.
  auto error = [&](const std::string& text) {
    try {
      read(text);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error(R"({"filter": {"kind": "sg"}})").find("/formulation/filter/kind: \"sg\" looks ahead"), std::string::npos) << error(R"({"filter": {"kind": "sg"}})");
  EXPECT_NE(error(R"({"filter": {"kind": "median"}})").find("/formulation/filter/kind"), std::string::npos);
  EXPECT_NE(error(R"({"filter": {"kind": "one-euro", "one_euro": {"beta": -1}}})").find("beta must be finite and >= 0"), std::string::npos);
  EXPECT_NE(error(R"({"filter": {"kind": "one-euro", "cutoff": 3}})").find("/formulation/filter/cutoff"), std::string::npos)
      << error(R"({"filter": {"kind": "one-euro", "cutoff": 3}})");
}

INSTANTIATE_TEST_SUITE_P(Kinds, StreamWindowKinds, ::testing::Values(nn::ModelKind::resnet, nn::ModelKind::tcn),
                         [](const ::testing::TestParamInfo<nn::ModelKind>& i) { return i.param == nn::ModelKind::tcn ? std::string("tcn") : std::string("resnet"); });

// A model that reads only the OLDEST frame of its window of 4 (the first Dense's other columns
// zero) against the same network on one frame, both streamed over a sequence in which the body is
// lost (no joint tracked) for one frame.
TEST(StreamWindow, StartsAfreshAfterALostBody) {
  const int k = 4, width = 16;
  ModelFile one = formulated_model(formulation("plain", 1), width, 9);
  ModelFile four = formulated_model(formulation("plain", k), width, 9);
  const auto& d1 = std::get<nn::Dense>(one.model.layers[1]);
  const auto& d4 = std::get<nn::Dense>(four.model.layers[1]);
  four.model.params.setZero();
  four.model.params.segment(d4.weight_offset, width * kFeatureCount) = one.model.params.segment(d1.weight_offset, width * kFeatureCount);
  const nn::Index rest = one.model.params.size() - d1.bias_offset;
  four.model.params.segment(d4.bias_offset, rest) = one.model.params.segment(d1.bias_offset, rest);
  const Denoiser den1(one), den4(four);
  PoseSequence seq = test::walking_figure(30);
  const int lost = 14;
  for (int j = 0; j < kJointCount; ++j) seq.confidence[PoseSequence::at(lost, j)] = 0.0f;
  StreamDenoiser s1(den1, FilterSettings{}), s4(den4, FilterSettings{});
  std::vector<std::array<Vec3, kJointCount>> out1(30), out4(30);
  std::array<Quat, kJointCount> q{};
  for (int f = 0; f < 30; ++f) {
    const auto at = PoseSequence::at(f, 0);
    s1.push(&seq.position_m[at], &seq.rotation[at], &seq.confidence[at], out1[static_cast<std::size_t>(f)].data(), q.data());
    s4.push(&seq.position_m[at], &seq.rotation[at], &seq.confidence[at], out4[static_cast<std::size_t>(f)].data(), q.data());
  }
  // Both streams encode and decode every frame alike; the windowed one feeds its network the
  // window's oldest frame. That is the frame itself right after the start (the window padded with
  // it) and right after the lost body (the window started afresh), and an older frame otherwise.
  auto gap = [&](int f) {
    double most = 0;
    for (int j = 0; j < kJointCount; ++j)
      most = std::max(most, (out4[static_cast<std::size_t>(f)][static_cast<std::size_t>(j)] - out1[static_cast<std::size_t>(f)][static_cast<std::size_t>(j)]).norm());
    return most;
  };
  EXPECT_LT(gap(0), 1e-5) << "the first frame: the window padded with it";
  EXPECT_LT(gap(lost), 1e-5) << "the lost body: the window started afresh";
  EXPECT_GT(gap(1), 1e-4) << "frame 1: the window's oldest frame is frame 0";
  EXPECT_GT(gap(lost + 1), 1e-4) << "after the loss: the window's oldest frame is the lost one";
  EXPECT_GT(gap(lost - 1), 1e-4);
}

// A tcn runs in fp32 only: 16-bit and int8 streaming weights refuse it by name.
TEST(Refusals, ReducedPrecisionWeightsOfATcn) {
  const ModelFile m = formulated_model(formulation("residual", 4), 8, 3, nn::ModelKind::tcn);
  for (const WeightPrecision p : {WeightPrecision::kFp16, WeightPrecision::kBf16, WeightPrecision::kInt8}) {
    try {
      const Denoiser d(m, p);
      ADD_FAILURE() << "a tcn was accepted with reduced-precision weights";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("is a temporal layer (model kind tcn)"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(Denoiser(m, WeightPrecision::kFp32));
}

TEST(Refusals, LookAheadInAStreamAndRunFeaturesOfAWindowedModel) {
  const Denoiser ahead(formulated_model(formulation("plain", 3, 1), 8, 1));
  EXPECT_THROW(StreamDenoiser(ahead, FilterSettings{}), std::invalid_argument);
  const Denoiser windowed(formulated_model(formulation("plain", 3), 8, 1));
  std::vector<float> rows(kFeatureCount, 0.1f), out(kFeatureCount);
  nn::Workspace ws;
  EXPECT_THROW(windowed.run_features(rows, out, ws), std::invalid_argument);
}

}  // namespace test_temporal_models
