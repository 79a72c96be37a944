// Cross-check of the ASF/AMC kinematics against an independent conversion of the same take:
// ../shared/data/bvh/02_01.bvh is someone else's BVH of cmu/subjects/02/02_01.amc (bone lengths
// differ by up to 13% and it has no thorax), so directions, not positions, must agree.
#include <gtest/gtest.h>

#include <algorithm>

#include "mocap/amc.h"
#include "mocap/asf.h"
#include "mocap/bvh.h"
#include "mocap/retarget.h"
#include "support/test_support.h"

namespace test_crosscheck {

using namespace posemend;

namespace {

constexpr std::pair<int, int> kLimbs[] = {{kLeftHip, kLeftKnee},         {kLeftKnee, kLeftAnkle},
                                          {kRightHip, kRightKnee},       {kRightKnee, kRightAnkle},
                                          {kLeftShoulder, kLeftElbow},   {kLeftElbow, kLeftWrist},
                                          {kRightShoulder, kRightElbow}, {kRightElbow, kRightWrist}};

std::string skeletons() { return test::source_dir() + "/configs/skeletons"; }

PoseSequence from_asf(RawAsf raw, const std::string& amc) {
  const AsfSkeleton sk = AsfSkeleton::build(raw);
  const SegmentTrack tr = amc_forward_kinematics(sk, read_amc(amc, sk));
  return Retargeter(read_mapping(skeletons() + "/cmu_asf.tsv"), tr).run(tr, "02_01");
}

struct Agreement {
  double mean_deg = 0, max_deg = 0;
};

Agreement compare_limbs(const PoseSequence& a, const PoseSequence& b) {
  EXPECT_EQ(a.frames, b.frames);
  Agreement g;
  long n = 0;
  for (int f = 0; f < std::min(a.frames, b.frames); ++f)
    for (const auto& [from, to] : kLimbs) {
      const Vec3 da = a.position_m[PoseSequence::at(f, to)] - a.position_m[PoseSequence::at(f, from)];
      const Vec3 db = b.position_m[PoseSequence::at(f, to)] - b.position_m[PoseSequence::at(f, from)];
      const double deg = angle_between(da, db) * 180 / M_PI;
      g.mean_deg += deg;
      g.max_deg = std::max(g.max_deg, deg);
      ++n;
    }
  g.mean_deg /= static_cast<double>(n);
  return g;
}

}  // namespace

TEST(CrossCheck, LimbDirectionsAgreeWithAnIndependentBvhConversion) {
  POSEMEND_REQUIRE_SHARED(bvh_path, "data/bvh/02_01.bvh");
  POSEMEND_REQUIRE_SHARED(asf, "data/cmu/subjects/02/02.asf");
  const std::string amc = test::shared_path("data/cmu/subjects/02/02_01.amc");
  const BvhFile bvh = read_bvh(bvh_path);
  SegmentTrack bt = bvh_to_segments(bvh, 0.0254 / 0.45);
  bt.source = bvh_path;
  const PoseSequence from_bvh = Retargeter(read_mapping(skeletons() + "/cmu_bvh_motionbuilder.tsv"), bt).run(bt, "02_01");
  ASSERT_EQ(from_bvh.frames, 343);

  const RawAsf raw = read_asf(asf);
  const Agreement ok = compare_limbs(from_asf(raw, amc), from_bvh);
  RecordProperty("mean_deg", std::to_string(ok.mean_deg));
  RecordProperty("max_deg", std::to_string(ok.max_deg));
  std::cout << "limb directions, ASF/AMC vs BVH: mean " << ok.mean_deg << " deg, max " << ok.max_deg << " deg\n";
  EXPECT_LE(ok.mean_deg, 4.0);
  EXPECT_LE(ok.max_deg, 10.0);

  // Deliberately wrong conventions, made by editing the raw skeleton, must fail the same test.
  RawAsf no_axis = raw;  // ignoring `axis`
  for (RawBone& b : no_axis.bones) b.axis = Vec3::Zero();
  RawAsf inverted = raw;  // C^-1 R C instead of C R C^-1: C' = C^-1 is -angles in reverse order
  for (RawBone& b : inverted.bones) {
    b.axis = -b.axis;
    std::reverse(b.axis_order.begin(), b.axis_order.end());
  }
  RawAsf reversed = raw;  // the axis Euler angles applied in reversed order
  for (RawBone& b : reversed.bones) std::reverse(b.axis_order.begin(), b.axis_order.end());
  for (const auto& [name, variant] :
       {std::pair{"ignoring axis", &no_axis}, {"C^-1 R C", &inverted}, {"reversed axis order", &reversed}}) {
    const Agreement bad = compare_limbs(from_asf(*variant, amc), from_bvh);
    std::cout << name << ": mean " << bad.mean_deg << " deg, max " << bad.max_deg << " deg\n";
    EXPECT_GT(bad.mean_deg, 11.0) << name << " should not pass the cross-check";
  }
}

TEST(CrossCheck, RawChannelsOfTheTwoFilesCorrespond) {
  POSEMEND_REQUIRE_SHARED(bvh_path, "data/bvh/02_01.bvh");
  POSEMEND_REQUIRE_SHARED(asf, "data/cmu/subjects/02/02.asf");
  const BvhFile bvh = read_bvh(bvh_path);
  const AsfSkeleton sk = AsfSkeleton::build(read_asf(asf));
  // Keep degrees: compare the AMC's values as written.
  const AmcMotion amc = read_amc(test::shared_path("data/cmu/subjects/02/02_01.amc"), sk);
  ASSERT_EQ(amc.frames, bvh.frames);
  const int hips = bvh.find("Hips"), head = bvh.find("Head");
  ASSERT_GE(hips, 0);
  ASSERT_GE(head, 0);
  const auto& hj = bvh.joints[static_cast<std::size_t>(hips)];
  const auto& headj = bvh.joints[static_cast<std::size_t>(head)];
  ASSERT_EQ(hj.channels.size(), 6u);
  ASSERT_EQ(headj.channels.size(), 3u);
  const int amc_head = sk.find("head");
  ASSERT_EQ(sk.dof[static_cast<std::size_t>(amc_head)].size(), 3u);  // rx ry rz
  // The root position: one fixed multiple for every frame and axis.
  const double ratio = bvh.frame(0)[hj.channel_offset] / amc.value(0, 0);
  double worst_ratio = 0, worst_head_deg = 0;
  for (int f = 0; f < bvh.frames; ++f) {
    for (int k = 0; k < 3; ++k) {
      const double a = amc.value(f, k);
      if (std::abs(a) > 1.0) worst_ratio = std::max(worst_ratio, std::abs(bvh.frame(f)[hj.channel_offset + k] / a - ratio));
    }
    // The head: BVH channels Z Y X are the AMC's rx ry rz in reverse order.
    for (int k = 0; k < 3; ++k) {
      const double bvh_deg = bvh.frame(f)[headj.channel_offset + k];
      const double amc_deg = amc.value(f, sk.channel_offset[static_cast<std::size_t>(amc_head)] + (2 - k)) * 180 / M_PI;
      worst_head_deg = std::max(worst_head_deg, std::abs(bvh_deg - amc_deg));
    }
  }
  std::cout << "BVH root = " << ratio << " x AMC root (worst deviation " << worst_ratio << ")\n";
  EXPECT_GT(ratio, 1.0);
  EXPECT_LT(worst_ratio, 1e-3 * ratio);
  EXPECT_LT(worst_head_deg, 1e-4);
}

}  // namespace test_crosscheck
