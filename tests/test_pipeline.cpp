// The pose pipeline: encode/decode round trips, invariances, the T-pose, occlusion encoding.
#include <gtest/gtest.h>

#include "mocap/motion_source.h"
#include "mocap/noise.h"
#include "mocap/pipeline.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "support/test_support.h"

namespace test_pipeline {

using namespace posemend;

namespace {

// Kinect17 T-pose positions: every bone along its canonical axis (metres).
std::array<Vec3, kJointCount> tpose_positions() {
  std::array<double, kJointCount> len = {0, 0.2, 0.25, 0.1, 0.15, 0.18, 0.28, 0.26, 0.18, 0.28, 0.26, 0.1, 0.42, 0.4, 0.1, 0.42, 0.4};
  std::array<Vec3, kJointCount> p{};
  p[kWaist] = Vec3(0, 1.0, 0);
  for (int j = 1; j < kJointCount; ++j) {
    Vec3 axis = canonical_axis(j);
    if (j == kLeftHip || j == kRightHip) axis = Vec3(j == kLeftHip ? 1 : -1, -0.5, 0).normalized();  // hips sit aside
    p[static_cast<std::size_t>(j)] = p[static_cast<std::size_t>(kJointParent[static_cast<std::size_t>(j)])] + len[static_cast<std::size_t>(j)] * axis;
  }
  return p;
}

// A moving synthetic sequence with position-derived rotations (not a recording).
PoseSequence moving(int frames) {
  const auto base = tpose_positions();
  PoseSequence s;
  s.name = "moving";
  s.fps = 30;
  s.resize(frames);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 30.0;
    const Quat body(Eigen::AngleAxisd(0.7 * t, Vec3(0.1, 1, 0.2).normalized()));
    for (int j = 0; j < kJointCount; ++j) {
      Vec3 p = base[static_cast<std::size_t>(j)] - base[0];
      if (j == kLeftElbow || j == kLeftWrist) p += Vec3(0, 0.1 * std::sin(3 * t), 0.05 * j * std::cos(2 * t));
      s.position_m[PoseSequence::at(f, j)] = Vec3(0.3 * t, 1.0, -0.5 * t) + body * p;
    }
  }
  rotations_from_positions(s);
  return s;
}

PoseSequence transformed(const PoseSequence& s, const Quat& r, const Vec3& t, double scale) {
  PoseSequence o = s;
  for (auto& p : o.position_m) p = r * (p * scale) + t;
  for (auto& q : o.rotation) q = positive_hemisphere(r * q);
  return o;
}

double max_feature_diff(const EncodedSequence& a, const EncodedSequence& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.features.size(); ++i) d = std::max(d, static_cast<double>(std::abs(a.features[i] - b.features[i])));
  return d;
}

void expect_round_trip(const PoseSequence& s, const PipelineSettings& settings) {
  const EncodedSequence enc = encode_sequence(s, settings);
  const PoseSequence back = decode_sequence(enc, enc.features, s.fps);
  double worst_pos = 0, worst_rot = 0;
  for (std::size_t i = 0; i < s.position_m.size(); ++i) {
    worst_pos = std::max(worst_pos, (s.position_m[i] - back.position_m[i]).norm());
    worst_rot = std::max(worst_rot, rotation_angle_between(s.rotation[i], back.rotation[i]));
  }
  EXPECT_LT(worst_pos, 1e-5) << "metres";
  EXPECT_LT(worst_rot, 1e-4) << "radians";
}

const PipelineSettings kAllSettings[] = {{WaistAlignment::kFull, ScaleMode::kFirstFrame},
                                         {WaistAlignment::kHeading, ScaleMode::kFirstFrame},
                                         {WaistAlignment::kFull, ScaleMode::kRunningMedian},
                                         {WaistAlignment::kHeading, ScaleMode::kRunningMedian}};

}  // namespace

TEST(Pipeline, DecodeInvertsEncode) {
  const PoseSequence s = moving(90);
  for (const auto& settings : kAllSettings) expect_round_trip(s, settings);
}

TEST(Pipeline, DecodeInvertsEncodeOnARealTrial) {
  POSEMEND_REQUIRE_SHARED(asf, "data/cmu/subjects/02/02.asf");
  MotionSourceOptions o;
  o.mapping_dir = test::source_dir() + "/configs/skeletons";
  const PoseSequence s = resample(load_motion({asf, test::shared_path("data/cmu/subjects/02/02_03.amc")}, o).sequence, 30);
  for (const auto& settings : kAllSettings) expect_round_trip(s, settings);
}

TEST(Pipeline, FeaturesIgnoreTranslationVerticalTurnAndScale) {
  const PoseSequence s = moving(40);
  const Quat yaw(Eigen::AngleAxisd(2.1, Vec3::UnitY()));
  const PoseSequence moved = transformed(s, yaw, Vec3(3, -0.2, 7), 1.37);
  for (const auto& settings : kAllSettings) {
    EXPECT_LT(max_feature_diff(encode_sequence(s, settings), encode_sequence(moved, settings)), 2e-5);
  }
  // Removing the whole waist rotation makes any turn invisible; the heading option only the
  // vertical one (a tilt must show).
  const Quat tilt(Eigen::AngleAxisd(0.4, Vec3(1, 0, 0.3).normalized()));
  const PoseSequence tilted = transformed(s, tilt, Vec3::Zero(), 1.0);
  EXPECT_LT(max_feature_diff(encode_sequence(s, kAllSettings[0]), encode_sequence(tilted, kAllSettings[0])), 2e-5);
  EXPECT_GT(max_feature_diff(encode_sequence(s, kAllSettings[1]), encode_sequence(tilted, kAllSettings[1])), 0.05);
}

TEST(Pipeline, TPoseEncodesToIdentityRotations) {
  PoseSequence s;
  s.fps = 30;
  s.resize(1);
  const auto p = tpose_positions();
  std::copy(p.begin(), p.end(), s.position_m.begin());
  rotations_from_positions(s);
  const EncodedSequence enc = encode_sequence(s, {});
  for (int j = 0; j < kFeatureJointCount; ++j) {
    const float* q = enc.features.data() + j * kFeaturesPerJoint + 3;
    EXPECT_NEAR(q[0], 0, 1e-6) << kJointNames[static_cast<std::size_t>(j + 1)];
    EXPECT_NEAR(q[1], 0, 1e-6);
    EXPECT_NEAR(q[2], 0, 1e-6);
    EXPECT_NEAR(q[3], 1, 1e-6);
  }
  // Normalised positions: bone lengths divided by their mean.
  EXPECT_NEAR(enc.transforms[0].scale_m, mean_bone_length(s, 0), 1e-12);
}

TEST(Pipeline, OccludedJointsGetTheOcclusionEncoding) {
  PoseSequence s = moving(2);
  s.confidence[PoseSequence::at(1, kLeftElbow)] = 0;
  const EncodedSequence enc = encode_sequence(s, {});
  EXPECT_EQ(enc.occluded[0], 0);
  EXPECT_EQ(enc.occluded[1], 1u << (kLeftElbow - 1));
  const float* row = enc.features.data() + kFeatureCount;
  const float* elbow = row + (kLeftElbow - 1) * kFeaturesPerJoint;
  const float* shoulder = row + (kLeftShoulder - 1) * kFeaturesPerJoint;
  for (int k = 0; k < 6; ++k) EXPECT_EQ(elbow[k], 0.0f);
  EXPECT_EQ(elbow[6], 1.0f);
  EXPECT_NE(shoulder[0], 0.0f) << "the parent keeps its position";
  for (int k = 3; k < 6; ++k) EXPECT_EQ(shoulder[k], 0.0f) << "the parent's rotation is reset";
  EXPECT_EQ(shoulder[6], 1.0f);
}

TEST(Pipeline, RunningMedianScaleIgnoresOutliersAndMatchesTheStream) {
  PoseSequence s = moving(31);
  // Every fourth frame a wild, stretched detection.
  for (int f = 3; f < s.frames; f += 4)
    for (int j = 1; j < kJointCount; ++j) {
      Vec3& p = s.position_m[PoseSequence::at(f, j)];
      p = s.position_m[PoseSequence::at(f, 0)] + 2.5 * (p - s.position_m[PoseSequence::at(f, 0)]);
    }
  const EncodedSequence enc = encode_sequence(s, {WaistAlignment::kFull, ScaleMode::kRunningMedian});
  double lo = 1e9, hi = 0;  // the range of the clean frames' mean bone lengths
  for (int f = 0; f < s.frames; ++f)
    if (f % 4 != 3) {
      lo = std::min(lo, mean_bone_length(s, f));
      hi = std::max(hi, mean_bone_length(s, f));
    }
  for (int f = 0; f < s.frames; ++f) {
    EXPECT_GE(enc.transforms[static_cast<std::size_t>(f)].scale_m, lo) << f;
    EXPECT_LE(enc.transforms[static_cast<std::size_t>(f)].scale_m, hi) << f;
  }
  StreamEncoder live;
  std::vector<float> row(kFeatureCount);
  for (int f = 0; f < s.frames; ++f) {
    FrameTransform t;
    live.push(&s.position_m[PoseSequence::at(f, 0)], &s.rotation[PoseSequence::at(f, 0)], &s.confidence[PoseSequence::at(f, 0)],
              row.data(), &t);
    // Bit-identical by construction: encode_sequence with the running median is this
    // StreamEncoder pushed frame by frame (mocap/pipeline.cpp), the same code on the same input.
    EXPECT_EQ(t.scale_m, enc.transforms[static_cast<std::size_t>(f)].scale_m);
    for (int k = 0; k < kFeatureCount; ++k) ASSERT_EQ(row[static_cast<std::size_t>(k)], enc.features[static_cast<std::size_t>(f * kFeatureCount + k)]);
  }
}

TEST(Pipeline, SensorOcclusionsEncodeExactlyAsTheNoiseModelCorruptsFeatures) {
  // A joint a sensor reports with confidence 0 must reach the network exactly as a training
  // occlusion does: encode(confidence 0 at mask) == corrupt(encode(clean)) with that mask.
  const PoseSequence clean = moving(50);
  const EncodedSequence enc = encode_sequence(clean, {});
  NoiseParams p;
  p.occlusion_prob = 1.0;
  std::vector<float> corrupted(enc.features.size());
  std::vector<RowCorruption> masks(static_cast<std::size_t>(clean.frames));
  corrupt_rows(enc.features, corrupted, 0, p, NoiseVariant::kOcclusions, 7, masks);
  PoseSequence sensor = clean;
  for (int f = 0; f < clean.frames; ++f)
    for (int j = 1; j < kJointCount; ++j)
      if (masks[static_cast<std::size_t>(f)].occluded & (1u << (j - 1))) sensor.confidence[PoseSequence::at(f, j)] = 0;
  // The scale comes from the clean first frame in both (the sensor's occluded bones are skipped).
  std::vector<float> from_sensor(enc.features.size(), -1.0f);
  for (int f = 0; f < clean.frames; ++f) {
    const std::size_t i = PoseSequence::at(f, 0);
    encode_frame(&sensor.position_m[i], &sensor.rotation[i], &sensor.confidence[i], enc.transforms[0].scale_m, WaistAlignment::kFull,
                 from_sensor.data() + static_cast<std::size_t>(f) * kFeatureCount, nullptr);
  }
  // Exact by construction: both sides are encode_frame on the same poses with the same scale,
  // and an occluded joint's features are the same constants (0 position, identity rotation)
  // written by encode_frame and by the noise model alike; no arithmetic differs.
  EXPECT_EQ(from_sensor, corrupted);
}

}  // namespace test_pipeline
