// ASF/AMC parsing, forward kinematics and retargeting to Kinect17.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "core/text.h"
#include "mocap/amc.h"
#include "mocap/asf.h"
#include "mocap/motion_source.h"
#include "mocap/retarget.h"
#include "support/test_support.h"

namespace test_asf_amc {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

std::string fixture(const std::string& name) { return read_text_file(test::test_data("asf/" + name)); }

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << "fixture lacks '" << from << "'";
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

std::string asf_error(const std::string& text) {
  try {
    AsfSkeleton::build(parse_asf(text, "t.asf"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

std::string amc_error(const std::string& text, bool strict = true) {
  const AsfSkeleton sk = AsfSkeleton::build(parse_asf(fixture("tiny.asf"), "tiny.asf"));
  try {
    parse_amc(text, "t.amc", sk, AmcOptions{strict});
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

constexpr double kUnit = 0.0254 / 0.45;  // metres per CMU length unit

}  // namespace

TEST(Asf, ParsesEverySection) {
  const RawAsf raw = parse_asf(fixture("tiny.asf"), "tiny.asf");
  EXPECT_EQ(raw.version, "1.10");
  EXPECT_EQ(raw.name, "tiny");
  EXPECT_DOUBLE_EQ(raw.units.length, 0.45);
  EXPECT_NEAR(raw.units.metres_per_unit(), 0.056444, 1e-6);
  EXPECT_TRUE(raw.units.degrees);
  EXPECT_EQ(raw.documentation, "test fixture");
  ASSERT_EQ(raw.root_order.size(), 6u);
  ASSERT_EQ(raw.bones.size(), 3u);
  EXPECT_EQ(raw.bones[0].name, "spine");
  EXPECT_EQ(raw.bones[0].limits.size(), 3u);
  EXPECT_EQ(raw.bones[1].axis_order, "XYZ");
  EXPECT_DOUBLE_EQ(raw.bones[1].axis.z(), 90.0);
  EXPECT_TRUE(std::isinf(raw.bones[1].limits[0].second));
  EXPECT_TRUE(raw.bones[2].dof.empty());

  const AsfSkeleton sk = AsfSkeleton::build(raw);
  ASSERT_EQ(sk.segment_count(), 4);
  // Depth-first in :hierarchy order: root, spine, arm, leg.
  EXPECT_EQ(sk.names, (std::vector<std::string>{"root", "spine", "arm", "leg"}));
  EXPECT_EQ(sk.parent, (std::vector<int>{-1, 0, 1, 0}));
  EXPECT_EQ(sk.channel_count, 6 + 3 + 1);
  EXPECT_EQ(sk.channel_offset, (std::vector<int>{0, 6, 9, 10}));
}

TEST(Amc, ForwardKinematicsMatchesHandComputedPoses) {
  const AsfSkeleton sk = AsfSkeleton::build(parse_asf(fixture("tiny.asf"), "tiny.asf"));
  const AmcMotion m = parse_amc(fixture("tiny.amc"), "tiny.amc", sk);  // CRLF, trailing blanks, any order
  ASSERT_EQ(m.frames, 2);
  EXPECT_EQ(m.first_frame, 1);
  const SegmentTrack tr = amc_forward_kinematics(sk, m);
  const double u = kUnit;
  // Frame 0: root at (1, 2, 3) units, spine straight up, arm along +x.
  EXPECT_TRUE(tr.end_m[tr.at(0, 0)].isApprox(Vec3(1, 2, 3) * u, 1e-12));
  EXPECT_TRUE(tr.end_m[tr.at(0, 1)].isApprox(Vec3(1, 2 + 4.5, 3) * u, 1e-12));
  EXPECT_TRUE(tr.end_m[tr.at(0, 2)].isApprox(Vec3(1 + 9, 6.5, 3) * u, 1e-12));
  // Frame 1: spine rz 90 turns it to -x; arm rx 90 about its axis frame C = Rz(90) is a turn
  // of 90 degrees about the global y, so the arm (parent turned by Rz(90)) points along -z.
  EXPECT_TRUE(tr.end_m[tr.at(1, 1)].isApprox(Vec3(-4.5, 0, 0) * u, 1e-12));
  EXPECT_TRUE((tr.end_m[tr.at(1, 2)] - tr.end_m[tr.at(1, 1)]).isApprox(Vec3(0, 0, -9) * u, 1e-12));
  EXPECT_TRUE(tr.end_m[tr.at(1, 3)].isApprox(Vec3(0, -9, 0) * u, 1e-12));
  // Global rotation of the arm: Rz(90) * (C Rx(90) C^-1) = Rz(90) * Ry(90).
  const Quat expect(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()) * Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
  EXPECT_LT(rotation_angle_between(tr.rotation[tr.at(1, 2)], expect), 1e-12);
  // Rest pose: all values zero.
  EXPECT_TRUE(tr.rest_end_m[2].isApprox(Vec3(9, 4.5, 0) * u, 1e-12));
}

TEST(Amc, RadiansHeaderIsHonoured) {
  const AsfSkeleton sk = AsfSkeleton::build(parse_asf(fixture("tiny.asf"), "tiny.asf"));
  const AmcMotion m = parse_amc(":RADIANS\n1\nroot 0 0 0 0 0 0\nspine 0 0 1.5707963267948966\narm 0\n", "r.amc", sk);
  const SegmentTrack tr = amc_forward_kinematics(sk, m);
  EXPECT_TRUE(tr.end_m[tr.at(0, 1)].isApprox(Vec3(-4.5, 0, 0) * kUnit, 1e-12));
}

// One malformed variant per defect, with the message pinned.
TEST(AsfErrors, MessagesArePinned) {
  const std::string good = fixture("tiny.asf");
  EXPECT_EQ(asf_error(""), "t.asf:1:1: error: empty file, expected an ASF skeleton (:version, :units, :root, :bonedata, :hierarchy)");
  EXPECT_EQ(asf_error(good.substr(0, good.find(":hierarchy"))),
            "t.asf:43:1: error: missing section ':hierarchy', an ASF skeleton needs :root, :bonedata and :hierarchy");
  EXPECT_EQ(asf_error(replace_once(good, "name arm", "name spine")),
            "t.asf:29:11: error: duplicate bone 'spine' (first defined at line 16)");
  EXPECT_EQ(asf_error(replace_once(good, "spine arm", "spine hand")),
            "t.asf:46:11: error: unknown bone 'hand' in :hierarchy, expected a bone from :bonedata");
  EXPECT_EQ(asf_error(replace_once(good, "spine arm", "spine arm\n    arm spine")),
            "t.asf:47:9: error: bone 'spine' has a second parent in :hierarchy (first at line 45), expected a tree");
  EXPECT_EQ(asf_error(replace_once(replace_once(good, "root spine leg", "root leg"), "spine arm", "spine arm\n    arm spine")),
            "t.asf:47:9: error: cycle in :hierarchy: bone 'spine' is not reachable from root");
  EXPECT_EQ(asf_error(replace_once(good, "length 4.5", "length 4.x5")),
            "t.asf:20:13: error: bone length: '4.x5' is not a number, expected a finite number");
  EXPECT_EQ(asf_error(replace_once(good, "direction 0 1 0", "direction 0 nan 0")),
            "t.asf:19:18: error: bone direction component 2: 'nan' is not finite, expected a finite number");
  EXPECT_EQ(asf_error(replace_once(good, "dof rx ry rz", "dof rx ry rq")),
            "t.asf:22:15: error: unknown degree of freedom 'rq', expected one of tx ty tz rx ry rz");
  EXPECT_EQ(asf_error(replace_once(good, "order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RZ\n   scale 2")),
            "t.asf:12:4: error: unknown root field 'scale', expected order, axis, position or orientation");
  EXPECT_EQ(asf_error(std::string("\x7f" "ELF\x02\x01\x01\0\0", 9)), "t.asf:1:5: error: binary data (byte 0x02), expected a text file");
}

TEST(AmcErrors, MessagesArePinned) {
  const std::string head = ":FULLY-SPECIFIED\n:DEGREES\n";
  EXPECT_EQ(amc_error(""), "t.amc:1:1: error: empty file, expected an AMC motion (:FULLY-SPECIFIED, :DEGREES, then numbered frames)");
  // Truncated: the file ends in the middle of frame 2.
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nspine 0 0 0\narm 0\n2\nroot 0 0 0 0 0 0\n"),
            "t.amc:9:1: error: frame 2 (line 7) is missing bone 'spine', expected one line for every bone with dof");
  // A frame in the middle that lacks a bone is an error even when not strict.
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nspine 0 0 0\narm 0\n2\nroot 0 0 0 0 0 0\n3\n", false),
            "t.amc:9:1: error: frame 2 (line 7) is missing bone 'spine', expected one line for every bone with dof");
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nhand 0 0 0\n"),
            "t.amc:5:1: error: unknown bone 'hand', expected a bone of tiny.asf");
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nspine 0 0\narm 0\n"),
            "t.amc:5:1: error: bone 'spine' has 2 values, its dof needs 3");
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nspine 0 0 0 4\narm 0\n"),
            "t.amc:5:13: error: bone 'spine' has more than 3 values, its dof needs 3");
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nspine 0 0x1 0\narm 0\n"),
            "t.amc:5:9: error: bone 'spine' value 2: '0x1' is not a number, expected a finite number");
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nspine 0 inf 0\narm 0\n"),
            "t.amc:5:9: error: bone 'spine' value 2: 'inf' is not finite, expected a finite number");
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nspine 0 0 0\narm 0\n3\n"),
            "t.amc:7:1: error: frame 3 follows frame 1, expected frame 2 (frames must be consecutive)");
  EXPECT_EQ(amc_error(head + "1\nroot 0 0 0 0 0 0\nleg 0\n"),
            "t.amc:5:1: error: bone 'leg' has no dof in the skeleton, expected no line for it");
  EXPECT_EQ(amc_error(head + ":SPEED 2\n"), "t.amc:3:1: error: unknown keyword ':SPEED', expected :FULLY-SPECIFIED, :DEGREES or :RADIANS");
  EXPECT_EQ(amc_error(std::string("1\n\0\0\0", 5)), "t.amc:2:1: error: binary data (byte 0x00), expected a text file");
}

TEST(Amc, TruncatedLastFrameIsCompletedWithAWarningUnlessStrict) {
  const AsfSkeleton sk = AsfSkeleton::build(parse_asf(fixture("tiny.asf"), "tiny.asf"));
  const AmcMotion m = parse_amc("1\nroot 0 0 0 0 0 0\nspine 1 2 3\narm 4\n2\nroot 5 5 5 0 0 0\narm 7\n", "t.amc", sk);
  ASSERT_EQ(m.frames, 2);
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_EQ(m.warnings[0], "t.amc:8: warning: the file ends inside frame 2 (missing 'spine'), completed from frame 1");
  EXPECT_NEAR(m.value(1, 6 + 2), 3 * M_PI / 180, 1e-15);  // spine rz held from frame 1
  EXPECT_NEAR(m.value(1, 9), 7 * M_PI / 180, 1e-15);      // arm as written
}

// Found by fuzz_amc (UBSan: the number after frame 2147483647 overflowed int): a frame number
// beyond the limit is a located error, and the limit itself is still a frame.
TEST(Amc, AFrameNumberBeyondTheLimitIsALocatedError) {
  EXPECT_NE(amc_error("\t2147483647\t#\n").find("t.amc:1:2: error: frame number 2147483647 is beyond 1000000000"),
            std::string::npos)
      << amc_error("\t2147483647\t#\n");
  EXPECT_NE(amc_error("99999999999999999\n").find("t.amc:1:1: error:"), std::string::npos) << "beyond long long too";
  EXPECT_EQ(amc_error("1000000000\nroot 0 0 0 0 0 0\nspine 0 0 0\narm 0\n"), "no error");
}

// ---- The real CMU data (skipped when ../shared is absent) ----

namespace {

SkeletonMapping cmu_mapping() { return read_mapping(test::source_dir() + "/configs/skeletons/cmu_asf.tsv"); }

}  // namespace

TEST(CmuData, EveryTrialParsesIsRigidAndAlignsItsAxes) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu");
  const std::vector<CmuTrial> trials = find_cmu_trials(cmu);
  EXPECT_EQ(trials.size(), 221u);
  const SkeletonMapping mapping = cmu_mapping();
  long frames = 0;
  double worst_spread = 0, worst_axis_deg = 0;
  std::string last_asf;
  AsfSkeleton sk;
  for (const CmuTrial& t : trials) {
    if (t.asf != last_asf) {
      sk = AsfSkeleton::build(read_asf(t.asf));
      last_asf = t.asf;
    }
    const SegmentTrack tr = amc_forward_kinematics(sk, read_amc(t.amc, sk));
    const PoseSequence seq = Retargeter(mapping, tr).run(tr, t.name);
    frames += seq.frames;
    const auto first = bone_lengths(seq, 0);
    for (int f = 0; f < seq.frames; ++f) {
      const auto len = bone_lengths(seq, f);
      for (int j = 1; j < kJointCount; ++j)
        worst_spread = std::max(worst_spread, std::abs(len[static_cast<std::size_t>(j)] - first[static_cast<std::size_t>(j)]));
      // Each joint with a child in Kinect17 turns its canonical axis onto that bone.
      for (int j = 1; j < kJointCount; ++j) {
        const int c = kJointChild[static_cast<std::size_t>(j)];
        if (c < 0 || j == kTorso || j == kCollar || j == kNeck) continue;  // spine: source bones are not collinear
        const Vec3 bone = seq.position_m[PoseSequence::at(f, c)] - seq.position_m[PoseSequence::at(f, j)];
        worst_axis_deg = std::max(worst_axis_deg,
                                  angle_between(seq.rotation[PoseSequence::at(f, j)] * canonical_axis(j), bone) * 180 / M_PI);
      }
    }
  }
  EXPECT_EQ(frames, 258801);
  EXPECT_LT(worst_spread, 1e-5) << "Kinect17 bone lengths must be constant within a trial";
  EXPECT_LT(worst_axis_deg, 1e-6) << "rotation must turn the canonical axis onto the bone";
}

TEST(CmuData, RestPoseRotationsAreTheAxisAlignment) {
  POSEMEND_REQUIRE_SHARED(cmu, "data/cmu/subjects/02/02.asf");
  RawAsf raw = read_asf(cmu);
  {
    // As recorded: each rest rotation is the shortest turn of the canonical axis onto the rest
    // bone, so it is the identity exactly where the rest bone lies on the axis (the arms).
    const AsfSkeleton sk = AsfSkeleton::build(raw);
    const AmcMotion none;
    AmcMotion one;
    one.frames = 1;
    one.channel_count = sk.channel_count;
    one.values.assign(static_cast<std::size_t>(sk.channel_count), 0.0);
    const SegmentTrack tr = amc_forward_kinematics(sk, one);
    const PoseSequence rest = Retargeter(cmu_mapping(), tr).run(tr, "rest");
    for (int j : {kLeftShoulder, kLeftElbow, kRightShoulder, kRightElbow, kLeftWrist, kRightWrist})
      EXPECT_LT(rotation_angle_between(rest.rotation[static_cast<std::size_t>(j)], Quat::Identity()), 1e-6) << kJointNames[static_cast<std::size_t>(j)];
    EXPECT_LT(rotation_angle_between(rest.rotation[kWaist], Quat::Identity()), 1e-12);
    // The femur leans 20 degrees out from vertical in CMU's rest pose.
    EXPECT_NEAR(rotation_angle_between(rest.rotation[kLeftHip], Quat::Identity()) * 180 / M_PI, 20.0, 1e-3);
  }
  // Straighten the rest pose into the Kinect17 T-pose (every mapped bone on its canonical
  // axis): every joint's rotation is then the identity.
  for (RawBone& b : raw.bones) {
    if (b.name == "lfemur" || b.name == "ltibia" || b.name == "rfemur" || b.name == "rtibia") b.direction = Vec3(0, -1, 0);
    if (b.name == "lfoot" || b.name == "rfoot") b.direction = Vec3(0, -1, 0);
    if (b.name == "lowerback" || b.name == "upperback" || b.name == "thorax" || b.name == "lowerneck" ||
        b.name == "upperneck" || b.name == "head")
      b.direction = Vec3(0, 1, 0);
  }
  const AsfSkeleton sk = AsfSkeleton::build(raw);
  AmcMotion one;
  one.frames = 1;
  one.channel_count = sk.channel_count;
  one.values.assign(static_cast<std::size_t>(sk.channel_count), 0.0);
  const SegmentTrack tr = amc_forward_kinematics(sk, one);
  const PoseSequence tpose = Retargeter(cmu_mapping(), tr).run(tr, "tpose");
  for (int j = 0; j < kJointCount; ++j)
    EXPECT_LT(rotation_angle_between(tpose.rotation[static_cast<std::size_t>(j)], Quat::Identity()), 1e-6)
        << kJointNames[static_cast<std::size_t>(j)];
}

TEST(BoneLengths, SpreadIsTheLargestChangeOfOneBone) {
  PoseSequence s;
  s.fps = 30;
  s.resize(3);
  for (int f = 0; f < 3; ++f)
    for (int j = 0; j < kJointCount; ++j) s.position_m[PoseSequence::at(f, j)] = Vec3(0.1 * j, 0.05 * j * j, 0.3 * f);  // moved, rigid
  EXPECT_NEAR(bone_length_spread_m(s), 0.0, 1e-12);
  s.position_m[PoseSequence::at(1, kHead)] += (s.position_m[PoseSequence::at(1, kHead)] - s.position_m[PoseSequence::at(1, kNeck)]).normalized() * 0.04;
  s.position_m[PoseSequence::at(2, kLeftWrist)] += Vec3(0, 0, 0.5);  // the wrist's bone grows, the elbow's is untouched
  const double wrist = (s.position_m[PoseSequence::at(2, kLeftWrist)] - s.position_m[PoseSequence::at(2, kLeftElbow)]).norm() -
                       (s.position_m[PoseSequence::at(0, kLeftWrist)] - s.position_m[PoseSequence::at(0, kLeftElbow)]).norm();
  EXPECT_NEAR(bone_length_spread_m(s), std::max(0.04, wrist), 1e-12);
}

TEST(Mapping, ErrorsNameTheLine) {
  const std::string good = read_text_file(test::source_dir() + "/configs/skeletons/cmu_asf.tsv");
  auto err = [](const std::string& text) {
    try {
      parse_mapping(text, "m.tsv");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(err(good), "no error");
  EXPECT_EQ(err(replace_once(good, "torso           waist", "torso           collar")),
            "m.tsv:7:17: error: parent of 'torso' is 'collar', the Kinect17 layout has 'waist'");
  EXPECT_EQ(err(replace_once(good, "lhumerus   +x", "lhumerus   +y")),
            "m.tsv:11:60: error: canonical axis of 'left_shoulder' is +y, the Kinect17 layout has +x");
  EXPECT_EQ(err(replace_once(good, "head       0.5", "head       1.5")),
            "m.tsv:10:44: error: fraction t = 1.5, expected a value in [0, 1]");
  EXPECT_EQ(err(good.substr(0, good.find("right_ankle"))),
            "m.tsv:22:1: error: joint 'right_ankle' is not mapped, expected all 17 Kinect17 joints");
}

}  // namespace test_asf_amc
