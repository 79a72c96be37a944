// The bone-length prior (mocap/bone_prior.h): the running mean lengths of the observed bones and
// the projection of a pose onto them, in world units and on a feature row.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <random>

#include "mocap/bone_prior.h"
#include "mocap/kinect17.h"
#include "support/walking_figure.h"

namespace test_bone_prior {

using namespace posemend;

namespace {

using Pose = std::array<Vec3, kJointCount>;

Pose frame_of(const PoseSequence& s, int f) {
  Pose p;
  for (int j = 0; j < kJointCount; ++j) p[static_cast<std::size_t>(j)] = s.position_m[PoseSequence::at(f, j)];
  return p;
}

double bone(const Pose& p, int j) { return (p[static_cast<std::size_t>(j)] - p[static_cast<std::size_t>(kJointParent[static_cast<std::size_t>(j)])]).norm(); }

constexpr std::uint32_t kAllJoints = (1u << kJointCount) - 1;

}  // namespace

TEST(BoneLengths, AreTheRunningMeanOfTheBonesWhoseEndsWereBothObserved) {
  Pose a{}, b{};
  for (int j = 0; j < kJointCount; ++j) {
    a[static_cast<std::size_t>(j)] = Vec3(0, 0.1 * j, 0);
    b[static_cast<std::size_t>(j)] = Vec3(0, 0.3 * j, 0);
  }
  BoneLengths l;
  EXPECT_EQ(l.length(kLeftWrist), 0.0) << "unknown until observed";
  l.observe(a.data(), kAllJoints);
  // The second frame did not track the left elbow: neither of its two bones counts.
  l.observe(b.data(), kAllJoints & ~(1u << kLeftElbow));
  EXPECT_NEAR(l.length(kTorso), (bone(a, kTorso) + bone(b, kTorso)) / 2, 1e-12);
  EXPECT_NEAR(l.length(kLeftElbow), bone(a, kLeftElbow), 1e-12);
  EXPECT_NEAR(l.length(kLeftWrist), bone(a, kLeftWrist), 1e-12);
  // Confidences: 0 is not tracked.
  std::array<float, kJointCount> c{};
  c.fill(1.0f);
  c[kHead] = 0.0f;
  EXPECT_EQ(observed_joints(c.data()), kAllJoints & ~(1u << kHead));
  EXPECT_EQ(observed_joints_of_mask(static_cast<std::uint16_t>(1u << (kHead - 1))), kAllJoints & ~(1u << kHead))
      << "feature joint i is joint i + 1; the waist counts as observed";
  l.reset();
  for (int j = 1; j < kJointCount; ++j) EXPECT_EQ(l.length(j), 0.0) << "reset forgets joint " << j;
}

// On the walking figure with white noise (9 mm per axis, the paper's displacement), projected onto
// the true lengths: every bone ends within 1 mm of its length after kBoneProjectionSweeps sweeps
// (the sweeps share the collar's four bones), the waist and a fixed joint do not move, and the
// pose's error falls, as removing the noise's part along the bones should.
TEST(BoneProjection, GivesTheBonesTheirLengthsKeepsFixedJointsAndRemovesPartOfWhiteNoise) {
  const PoseSequence walk = test::walking_figure(60);
  BoneLengths truth;
  for (int f = 0; f < walk.frames; ++f) truth.observe(frame_of(walk, f).data(), kAllJoints);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.009);
  double before = 0, after = 0, worst_bone = 0;
  for (int f = 0; f < walk.frames; ++f) {
    const Pose clean = frame_of(walk, f);
    Pose p = clean;
    for (int j = 1; j < kJointCount; ++j) p[static_cast<std::size_t>(j)] += Vec3(noise(rng), noise(rng), noise(rng));
    const Pose noisy = p;
    const std::uint32_t fixed = 1u << kRightKnee;
    project_bone_lengths(p.data(), truth, 1.0, fixed);
    EXPECT_EQ(p[kWaist], noisy[kWaist]);
    EXPECT_EQ(p[kRightKnee], noisy[kRightKnee]);
    for (int j = 1; j < kJointCount; ++j) {
      worst_bone = std::max(worst_bone, std::abs(bone(p, j) - truth.length(j)));
      before += (noisy[static_cast<std::size_t>(j)] - clean[static_cast<std::size_t>(j)]).norm();
      after += (p[static_cast<std::size_t>(j)] - clean[static_cast<std::size_t>(j)]).norm();
    }
  }
  std::printf("white noise 9 mm per axis: mean joint error %.2f mm -> %.2f mm projected; worst bone %.3f mm from its length\n",
              1e3 * before / (16.0 * walk.frames), 1e3 * after / (16.0 * walk.frames), 1e3 * worst_bone);
  EXPECT_LT(worst_bone, 1e-3);
  EXPECT_LT(after, 0.95 * before);
}

TEST(BoneProjection, LeavesBonesOfUnknownOrZeroLengthAndTwoFixedEndsAlone) {
  const Pose clean = frame_of(test::walking_figure(1), 0);
  BoneLengths l;
  Pose shifted = clean;
  shifted[kLeftWrist] += Vec3(0.05, 0, 0);
  l.observe(shifted.data(), kAllJoints & ~(1u << kHead));  // the neck-head bone stays unknown
  Pose p = clean;
  p[kHead] += Vec3(0, 0.1, 0);
  p[kRightAnkle] = p[kRightKnee];  // a bone of zero length has no direction
  const Pose in = p;
  project_bone_lengths(p.data(), l, 1.0, (1u << kLeftElbow) | (1u << kLeftWrist));
  EXPECT_EQ(p[kHead], in[kHead]);
  EXPECT_EQ(p[kRightAnkle], in[kRightAnkle]);
  EXPECT_EQ(p[kLeftWrist], in[kLeftWrist]) << "both ends fixed";
  EXPECT_TRUE(std::all_of(p.begin(), p.end(), [](const Vec3& v) { return v.allFinite(); }));
}

// A feature row (positions relative to the waist, divided by the scale) projects as the world
// pose does: the projection commutes with translating, rotating and scaling the pose.
TEST(BoneProjection, OnAFeatureRowEqualsTheWorldProjection) {
  const PoseSequence walk = test::walking_figure(20);
  BoneLengths l;
  for (int f = 0; f < 20; f += 3) l.observe(frame_of(walk, f).data(), kAllJoints);
  Pose world = frame_of(walk, 11);
  world[kLeftWrist] += Vec3(0.03, -0.02, 0.01);
  world[kNeck] += Vec3(0.0, 0.02, 0.0);
  const double scale = 0.27;
  std::array<float, kFeatureCount> row{};
  for (int i = 0; i < kFeatureJointCount; ++i)
    for (int c = 0; c < 3; ++c) row[static_cast<std::size_t>(i * kFeaturesPerJoint + c)] = static_cast<float>((world[static_cast<std::size_t>(i + 1)][c] - world[0][c]) / scale);
  row[3] = 0.25f;  // a rotation feature stays as it is
  const std::uint16_t fixed_feature = 1u << (kLeftHip - 1);
  project_feature_bones(row.data(), l, scale, fixed_feature);
  project_bone_lengths(world.data(), l, 1.0, 1u << kLeftHip);
  for (int i = 0; i < kFeatureJointCount; ++i)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(static_cast<double>(row[static_cast<std::size_t>(i * kFeaturesPerJoint + c)]) * scale, world[static_cast<std::size_t>(i + 1)][c] - world[0][c], 1e-6) << i << " " << c;
  EXPECT_EQ(row[3], 0.25f);
}

}  // namespace test_bone_prior
