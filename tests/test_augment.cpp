// Augmentation (mocap/augment.h): the mirror is an exact involution that swaps the sides, bone
// scaling scales the bones it is asked to, and a speed change shortens or lengthens the motion.
#include <gtest/gtest.h>

#include "mocap/augment.h"
#include "support/walking_figure.h"

namespace test_augment {

using namespace posemend;

namespace {
std::size_t uj(int j) { return static_cast<std::size_t>(j); }
}

TEST(Augment, MirrorIsAnExactInvolutionThatSwapsTheSides) {
  PoseSequence s = test::walking_figure(120, 30);
  s.confidence[PoseSequence::at(5, kLeftWrist)] = 0;
  const PoseSequence m = mirror_left_right(s);
  const PoseSequence back = mirror_left_right(m);
  EXPECT_EQ(back.position_m, s.position_m);
  for (std::size_t i = 0; i < s.rotation.size(); ++i) ASSERT_EQ(back.rotation[i].coeffs(), s.rotation[i].coeffs()) << i;
  EXPECT_EQ(back.confidence, s.confidence);
  // The mirrored right wrist is the left wrist reflected; the occlusion moves with it.
  const Vec3 l = s.position_m[PoseSequence::at(10, kLeftWrist)], r = m.position_m[PoseSequence::at(10, kRightWrist)];
  EXPECT_EQ(r, Vec3(-l.x(), l.y(), l.z()));
  EXPECT_EQ(m.confidence[PoseSequence::at(5, kRightWrist)], 0.0f);
  // Still a body: the mirrored left arm points to +x (the subject's left) in the body frame when
  // the original's right arm points to -x; the aligned rotations still carry the bones.
  for (int j = 1; j < kJointCount; ++j) {
    const int c = kJointChild[uj(j)];
    if (c < 0) continue;
    const Vec3 bone = (m.position_m[PoseSequence::at(3, c)] - m.position_m[PoseSequence::at(3, j)]).normalized();
    EXPECT_NEAR((m.rotation[PoseSequence::at(3, j)] * canonical_axis(j)).dot(bone), 1.0, 1e-6) << kJointNames[uj(j)];
  }
}

TEST(Augment, BoneScalingScalesEachBoneAndKeepsMirrorPairsEqual) {
  const PoseSequence s = test::walking_figure(10, 30);
  const auto factors = draw_bone_factors(0.1, 5, 7);
  for (int j = 1; j < kJointCount; ++j) {
    EXPECT_GE(factors[uj(j)], 0.9);
    EXPECT_LE(factors[uj(j)], 1.1);
    EXPECT_EQ(factors[uj(j)], factors[uj(kMirrorJoint[uj(j)])]);
  }
  EXPECT_NE(factors, draw_bone_factors(0.1, 5, 8));
  const PoseSequence b = scale_bones(s, factors);
  for (int j = 1; j < kJointCount; ++j) {
    const int p = kJointParent[uj(j)];
    const double before = (s.position_m[PoseSequence::at(4, j)] - s.position_m[PoseSequence::at(4, p)]).norm();
    const double after = (b.position_m[PoseSequence::at(4, j)] - b.position_m[PoseSequence::at(4, p)]).norm();
    EXPECT_NEAR(after, before * factors[uj(j)], 1e-12);
  }
}

TEST(Augment, SpeedChangesTheDuration) {
  const PoseSequence s = test::walking_figure(301, 30);
  EXPECT_EQ(change_speed(s, 1.25).frames, 241);  // 10 s at 1.25x: 8 s
  EXPECT_EQ(change_speed(s, 0.8).frames, 376);   // 12.5 s
  const PoseSequence f = change_speed(s, 1.25);
  EXPECT_DOUBLE_EQ(f.fps, 30);
  // Frame 4 of the faster motion is the original's time 5 / 30 s: frame 5.
  EXPECT_LT((f.position_m[PoseSequence::at(4, kHead)] - s.position_m[PoseSequence::at(5, kHead)]).norm(), 1e-9);
}

}  // namespace test_augment
