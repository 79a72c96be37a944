// BVH reader, writer and forward kinematics: hand-made fixtures with known answers, one
// malformed variant per defect with its message pinned, and the CMU data when present.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "mocap/bvh.h"
#include "support/test_support.h"

namespace posemend::test_bvh {
namespace {

constexpr double kCmuMetresPerUnit = (1.0 / 0.45) * 2.54 / 100.0;

void expect_near(const Vec3& a, const Vec3& b, double tol, const std::string& what) {
  EXPECT_LT((a - b).norm(), tol) << what << ": got " << a.transpose() << ", expected " << b.transpose();
}

// A small valid file. Line numbers matter to the pinned messages below.
const char* const kGood =
    "HIERARCHY\n"                                  // 1
    "ROOT Hips\n"                                  // 2
    "{\n"                                          // 3
    "  OFFSET 0 0 0\n"                             // 4
    "  CHANNELS 3 Xposition Yposition Zrotation\n" // 5
    "  JOINT Leg\n"                                // 6
    "  {\n"                                        // 7
    "    OFFSET 0 -1 0\n"                          // 8
    "    End Site\n"                               // 9
    "    {\n"                                      // 10
    "      OFFSET 0 -1 0\n"                        // 11
    "    }\n"                                      // 12
    "  }\n"                                        // 13
    "}\n"                                          // 14
    "MOTION\n"                                     // 15
    "Frames: 2\n"                                  // 16
    "Frame Time: 0.5\n"                            // 17
    "1 2 3\n"                                      // 18
    "4 5 6\n";                                     // 19

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << "fixture lacks '" << from << "'";
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

// The message parse_bvh throws for `text`, or "no error".
std::string error_of(std::string_view text) {
  try {
    parse_bvh(text, "f.bvh");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Bvh, ParsesTheSmallFile) {
  const BvhFile b = parse_bvh(kGood, "f.bvh");
  ASSERT_EQ(b.joints.size(), 2u);
  EXPECT_EQ(b.joints[0].name, "Hips");
  EXPECT_EQ(b.joints[0].parent, -1);
  EXPECT_EQ(b.joints[1].name, "Leg");
  EXPECT_EQ(b.joints[1].parent, 0);
  EXPECT_EQ(b.joints[1].channel_offset, 3);
  EXPECT_TRUE(b.joints[1].channels.empty());
  EXPECT_TRUE(b.joints[1].has_end_site);
  EXPECT_FALSE(b.joints[0].has_end_site);
  EXPECT_EQ(b.joints[1].end_site_offset, Vec3(0, -1, 0));
  ASSERT_EQ(b.joints[0].channels.size(), 3u);
  EXPECT_EQ(b.joints[0].channels[2], BvhChannel::Zrotation);
  EXPECT_EQ(b.channel_count(), 3);
  EXPECT_EQ(b.frames, 2);
  EXPECT_DOUBLE_EQ(b.frame_time_s, 0.5);
  EXPECT_EQ(b.values, (std::vector<double>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(b.find("Leg"), 1);
  EXPECT_EQ(b.find("Arm"), -1);
}

TEST(Bvh, ToleratesCrlfTabsTrailingBlanksBlankLinesAndCase) {
  std::string text;
  for (const char c : std::string(kGood)) {
    if (c == '\n') {
      text += " \t\r\n\r\n";
    } else {
      text += c == ' ' ? '\t' : c;
    }
  }
  text = replaced(text, "CHANNELS", "channels");
  text = replaced(text, "Zrotation", "ZROTATION");
  text = replaced(text, "Frame\tTime:", "Frame \t Time:");
  const BvhFile a = parse_bvh(kGood, "a.bvh");
  const BvhFile b = parse_bvh(text, "b.bvh");
  ASSERT_EQ(b.joints.size(), a.joints.size());
  EXPECT_EQ(b.joints[0].channels, a.joints[0].channels);
  EXPECT_EQ(b.values, a.values);
  // No final newline, and a leading '+' that some exporters write.
  const BvhFile c = parse_bvh(replaced(std::string(kGood), "4 5 6\n", "+4 5 6"), "c.bvh");
  EXPECT_EQ(c.values, a.values);
}

// The pinned error texts: one malformed variant per defect.
TEST(BvhErrors, EmptyAndBinary) {
  EXPECT_EQ(error_of(""), "f.bvh:1:1: error: empty file, expected a BVH file starting with HIERARCHY");
  EXPECT_EQ(error_of(" \r\n\t\n"), "f.bvh:3:1: error: empty file, expected a BVH file starting with HIERARCHY");
  EXPECT_EQ(error_of(std::string("HIE\0RARCHY", 10)), "f.bvh:1:4: error: binary data (byte 0x00), expected a text file");
}

TEST(BvhErrors, MissingSections) {
  EXPECT_EQ(error_of(replaced(kGood, "HIERARCHY\n", "")),
            "f.bvh:1:1: error: expected HIERARCHY at the start of a BVH file, got 'ROOT'");
  const std::string good(kGood);
  EXPECT_EQ(error_of(good.substr(0, good.find("MOTION"))),
            "f.bvh:15:1: error: the file ends after the hierarchy, expected MOTION");
  EXPECT_EQ(error_of(replaced(kGood, "MOTION", "MOTON")),
            "f.bvh:15:1: error: unexpected 'MOTON' after the hierarchy, expected MOTION");
  EXPECT_EQ(error_of(replaced(kGood, "Frames: 2", "Frame: 2")),
            "f.bvh:16:1: error: expected 'Frames:' after MOTION, got 'Frame:'");
  EXPECT_EQ(error_of(replaced(kGood, "Frame Time: 0.5", "FrameTime: 0.5")),
            "f.bvh:17:1: error: expected 'Frame Time:' after the frame count, got 'FrameTime:'");
  EXPECT_EQ(error_of(replaced(kGood, "Frame Time: 0.5", "Frame Time: 0")),
            "f.bvh:17:13: error: Frame Time: 0 is not positive, expected seconds per frame > 0");
  EXPECT_EQ(error_of(replaced(kGood, "  OFFSET 0 -1 0\n    End", "    End")),
            "f.bvh:12:3: error: joint 'Leg' has no OFFSET, expected OFFSET before '}'");
}

TEST(BvhErrors, UnknownKeywordAndChannel) {
  EXPECT_EQ(error_of(replaced(kGood, "  OFFSET 0 0 0", "  OFSET 0 0 0")),
            "f.bvh:4:3: error: unknown keyword 'OFSET' in joint 'Hips', expected OFFSET, CHANNELS, JOINT, End Site or '}'");
  EXPECT_EQ(error_of(replaced(kGood, "Zrotation", "Wrotation")),
            "f.bvh:5:34: error: unknown channel 'Wrotation' in joint 'Hips', expected Xposition, Yposition, "
            "Zposition, Xrotation, Yrotation or Zrotation");
  EXPECT_EQ(error_of(replaced(kGood, "Yposition Zrotation", "Yposition Yposition")),
            "f.bvh:5:34: error: channel 'Yposition' listed twice in joint 'Hips', expected each at most once");
}

TEST(BvhErrors, ChannelsCountDisagreesWithNames) {
  EXPECT_EQ(error_of(replaced(kGood, "CHANNELS 3", "CHANNELS 4")),
            "f.bvh:5:43: error: CHANNELS of joint 'Hips' says 4 but lists 3 channel names, expected 4 names");
  EXPECT_EQ(error_of(replaced(kGood, "CHANNELS 3", "CHANNELS 2")),
            "f.bvh:5:34: error: CHANNELS of joint 'Hips' says 2 but lists 3 channel names, expected 2 names");
  EXPECT_EQ(error_of(replaced(kGood, "CHANNELS 3", "CHANNELS 9")),
            "f.bvh:5:12: error: CHANNELS count 9 of joint 'Hips' is out of range, expected 0 to 6");
}

TEST(BvhErrors, MotionLineValueCount) {
  EXPECT_EQ(error_of(replaced(kGood, "4 5 6", "4 5")),
            "f.bvh:19:4: error: frame 2 has 2 values, the hierarchy's CHANNELS need 3");
  EXPECT_EQ(error_of(replaced(kGood, "4 5 6", "4 5 6 7 8")),
            "f.bvh:19:7: error: frame 2 has 5 values, the hierarchy's CHANNELS need 3");
}

TEST(BvhErrors, FramesCountDisagreesWithLines) {
  EXPECT_EQ(error_of(replaced(kGood, "4 5 6\n", "")),
            "f.bvh:19:1: error: the file ends after 1 of the 2 frames that 'Frames:' announces (line 16), "
            "expected 2 frame lines");
  EXPECT_EQ(error_of(std::string(kGood) + "7 8 9\n"),
            "f.bvh:20:1: error: a frame line beyond the 2 frames that 'Frames:' announces (line 16), expected the "
            "end of the file");
  EXPECT_EQ(error_of(replaced(kGood, "Frames: 2", "Frames: -2")),
            "f.bvh:16:9: error: frame count -2 is out of range, expected 0 to 2147483647");
  EXPECT_EQ(error_of(replaced(kGood, "Frames: 2", "Frames: two")), "f.bvh:16:9: error: the frame count: 'two' is not an integer");
}

TEST(BvhErrors, NonNumbers) {
  EXPECT_EQ(error_of(replaced(kGood, "4 5 6", "4 x5 6")),
            "f.bvh:19:3: error: frame 2 value 2 (Hips Yposition): 'x5' is not a number, expected a finite number");
  EXPECT_EQ(error_of(replaced(kGood, "4 5 6", "4 5 nan")),
            "f.bvh:19:5: error: frame 2 value 3 (Hips Zrotation): 'nan' is not finite, expected a finite number");
  EXPECT_EQ(error_of(replaced(kGood, "1 2 3", "inf 2 3")),
            "f.bvh:18:1: error: frame 1 value 1 (Hips Xposition): 'inf' is not finite, expected a finite number");
  EXPECT_EQ(error_of(replaced(kGood, "OFFSET 0 -1 0\n    End", "OFFSET 0 -1,5 0\n    End")),
            "f.bvh:8:14: error: OFFSET of joint 'Leg' y: '-1,5' is not a number, expected a finite number");
  EXPECT_EQ(error_of(replaced(kGood, "OFFSET 0 -1 0\n    End", "OFFSET 0 -1\n    End")),
            "f.bvh:8:16: error: OFFSET of joint 'Leg' z: missing value, expected a number");
  EXPECT_EQ(error_of(replaced(kGood, "OFFSET 0 -1 0\n    End", "OFFSET 0 -1 0 0\n    End")),
            "f.bvh:8:19: error: unexpected '0' after the three numbers of OFFSET, expected the end of the line");
}

TEST(BvhErrors, DuplicateJointName) {
  EXPECT_EQ(error_of(replaced(kGood, "JOINT Leg", "JOINT Hips")),
            "f.bvh:6:9: error: duplicate joint name 'Hips' (first at line 2), expected unique names");
}

TEST(BvhErrors, UnbalancedBraces) {
  EXPECT_EQ(error_of(replaced(kGood, "  }\n}\n", "  }\n")),
            "f.bvh:14:1: error: unbalanced braces: 'MOTION' inside joint 'Hips' (opened at line 2), expected '}' first");
  EXPECT_EQ(error_of(replaced(kGood, "  }\n}\n", "  }\n}\n}\n")),
            "f.bvh:15:1: error: unbalanced braces: '}' closes nothing, expected MOTION");
  const std::string good(kGood);
  EXPECT_EQ(error_of(good.substr(0, good.find("  }\n}\n"))),
            "f.bvh:13:1: error: unbalanced braces: joint 'Leg' opened at line 6 is never closed, expected '}'");
  EXPECT_EQ(error_of(replaced(kGood, "  JOINT Leg\n  {", "  JOINT Leg\n")),
            "f.bvh:8:5: error: expected '{' after JOINT Leg, got 'OFFSET'");
}

// fuzz_bvh (2026-12-24, a 15 s timeout at 3.2 million executions): a hierarchy without any
// CHANNELS has nothing per frame, so no value in the file bounds its frame count, and 22 million
// announced frames became 22 million poses. Such a count is refused; Frames: 0 still reads.
TEST(BvhErrors, FramesWithoutChannelsAreRefusedBeforeAnyPoseIsBuilt) {
  const std::string bare = "HIERARCHY\nROOT Hips\n{\n  OFFSET 1 2 3\n}\nMOTION\nFrames: 22222256\nFrame Time: 0.1\n";
  EXPECT_EQ(error_of(bare),
            "f.bvh:7:9: error: Frames: 22222256 for a hierarchy without CHANNELS, which gives its frames no values; "
            "expected Frames: 0, or CHANNELS on at least one joint");
  EXPECT_EQ(error_of(replaced(bare, "Frames: 22222256", "Frames: 0")), "no error");
}

TEST(BvhErrors, EndSiteWithChannels) {
  EXPECT_EQ(error_of(replaced(kGood, "      OFFSET 0 -1 0\n", "      OFFSET 0 -1 0\n      CHANNELS 1 Xrotation\n")),
            "f.bvh:12:7: error: End Site of joint 'Leg' has CHANNELS, expected only an OFFSET (an End Site has no "
            "channels)");
  EXPECT_EQ(error_of(replaced(kGood, "  JOINT Leg", "  CHANNELS 0\n  JOINT Leg")),
            "f.bvh:6:3: error: joint 'Hips' has a second CHANNELS, expected one");
}

// A 2-joint chain: the base (no position channels, so at its OFFSET) turned 90 degrees about
// Z carries the tip from +x to +y.
TEST(BvhFk, ChainTurnedAboutZ) {
  const BvhFile b = read_bvh(test::test_data("bvh/chain2.bvh"));
  const SegmentTrack t = bvh_to_segments(b, 0.5);
  ASSERT_EQ(t.segment_count(), 2);
  ASSERT_EQ(t.frames, 2);
  EXPECT_DOUBLE_EQ(t.fps, 25.0);
  EXPECT_EQ(t.names, (std::vector<std::string>{"base", "tip"}));
  EXPECT_EQ(t.parent, (std::vector<int>{-1, 0}));
  const double h = 0.5;  // metres per unit
  expect_near(t.start_m[t.at(0, 0)], h * Vec3(1, 2, 3), 1e-12, "frame 0 base");
  expect_near(t.start_m[t.at(0, 1)], h * Vec3(3, 2, 3), 1e-12, "frame 0 tip");
  expect_near(t.end_m[t.at(0, 1)], h * Vec3(3, 3, 3), 1e-12, "frame 0 tip end site");
  EXPECT_EQ(t.end_m[t.at(0, 0)], t.start_m[t.at(0, 1)]) << "base ends at its child";
  expect_near(t.start_m[t.at(1, 0)], h * Vec3(1, 2, 3), 1e-12, "frame 1 base");
  expect_near(t.start_m[t.at(1, 1)], h * Vec3(1, 4, 3), 1e-12, "frame 1 tip");
  expect_near(t.end_m[t.at(1, 1)], h * Vec3(0, 4, 3), 1e-12, "frame 1 tip end site");
  const Quat qz(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  EXPECT_LT(rotation_angle_between(t.rotation[t.at(1, 0)], qz), 1e-12);
  EXPECT_LT(rotation_angle_between(t.rotation[t.at(1, 1)], qz), 1e-12);
  EXPECT_NEAR(t.rotation[t.at(1, 1)].norm(), 1.0, 1e-15);
  // Rest pose equals frame 0 here (all channels zero, no position channels).
  for (int s = 0; s < 2; ++s) {
    expect_near(t.rest_start_m[s], t.start_m[t.at(0, s)], 1e-12, "rest start");
    expect_near(t.rest_end_m[s], t.end_m[t.at(0, s)], 1e-12, "rest end");
    EXPECT_LT(rotation_angle_between(t.rest_rotation[s], Quat::Identity()), 1e-12);
  }
}

// Channels in an unusual order, a subset of them, position channels interleaved with
// rotations, a joint with no CHANNELS and a joint with neither child nor End Site.
TEST(BvhFk, UnusualChannelOrderAndSubset) {
  const BvhFile b = read_bvh(test::test_data("bvh/unusual.bvh"));
  ASSERT_EQ(b.joints.size(), 4u);
  EXPECT_EQ(b.joints[0].channels, (std::vector<BvhChannel>{BvhChannel::Yrotation, BvhChannel::Zposition,
                                                            BvhChannel::Xrotation, BvhChannel::Xposition}));
  EXPECT_EQ(b.joints[1].channel_offset, 4);
  EXPECT_EQ(b.joints[2].channel_offset, 6);
  EXPECT_EQ(b.joints[3].parent, 0);
  const SegmentTrack t = bvh_to_segments(b, 1.0);
  // hips: R = Ry(90) Rx(90); the position channels replace the OFFSET, the absent Yposition
  // is 0 (Blender's convention), so the root is at (7, 0, 5).
  expect_near(t.start_m[t.at(0, 0)], Vec3(7, 0, 5), 1e-12, "hips");
  expect_near(t.start_m[t.at(0, 1)], Vec3(7, -1, 5), 1e-12, "arm");
  expect_near(t.end_m[t.at(0, 0)], Vec3(7, -1, 5), 1e-12, "hips ends at its first child");
  expect_near(t.start_m[t.at(0, 2)], Vec3(7, -1, 7), 1e-12, "hand");
  expect_near(t.end_m[t.at(0, 2)], Vec3(7, 0, 7), 1e-12, "hand end site");
  expect_near(t.start_m[t.at(0, 3)], Vec3(6, 0, 5), 1e-12, "stub");
  expect_near(t.end_m[t.at(0, 3)], Vec3(6, 0, 5), 1e-12, "stub ends at its start");
  const Mat3 rh = axis_rotation(1, M_PI / 2) * axis_rotation(0, M_PI / 2);
  const Mat3 ra = rh * axis_rotation(0, -M_PI / 2) * axis_rotation(2, M_PI / 2);
  EXPECT_LT(rotation_angle_between(t.rotation[t.at(0, 0)], Quat(rh)), 1e-12);
  EXPECT_LT(rotation_angle_between(t.rotation[t.at(0, 1)], Quat(ra)), 1e-12);
  EXPECT_LT(rotation_angle_between(t.rotation[t.at(0, 2)], Quat(ra)), 1e-12);
  // Rest pose: every joint at its OFFSET, position channels not applied.
  expect_near(t.rest_start_m[0], Vec3(10, 20, 30), 1e-12, "rest hips");
  expect_near(t.rest_start_m[2], Vec3(10, 22, 31), 1e-12, "rest hand");
  expect_near(t.rest_end_m[2], Vec3(11, 22, 31), 1e-12, "rest hand end site");
  expect_near(t.rest_start_m[3], Vec3(10, 19, 30), 1e-12, "rest stub");
}

TEST(BvhWrite, RoundTripsTheFixturesExactly) {
  for (const char* name : {"bvh/chain2.bvh", "bvh/unusual.bvh"}) {
    const BvhFile a = read_bvh(test::test_data(name));
    const std::string text = write_bvh(a);
    const BvhFile b = parse_bvh(text, "written.bvh");
    EXPECT_EQ(write_bvh(b), text) << name;
    EXPECT_EQ(b.values, a.values) << name;
  }
}

TEST(BvhWrite, WritesNumbersThatReadBackExactly) {
  BvhFile a = parse_bvh(kGood, "f.bvh");
  a.values = {1.0 / 3.0, -2.5e-300, 12345.6789123456789, -0.0, 99999.9999999999, 0.1};  // within the limits
  a.joints[1].offset = Vec3(M_PI, -M_E, 1e-9);
  a.frame_time_s = 1.0 / 120.0;
  const BvhFile b = parse_bvh(write_bvh(a), "w.bvh");
  EXPECT_EQ(b.values, a.values);
  EXPECT_EQ(b.joints[1].offset, a.joints[1].offset);
  EXPECT_EQ(b.frame_time_s, a.frame_time_s);
}

TEST(BvhWrite, FileIsRenamedIntoPlace) {
  const test::TempDir tmp("bvh_write");
  const std::string& dir = tmp.path();
  const std::string path = dir + "/out.bvh";
  const BvhFile a = read_bvh(test::test_data("bvh/unusual.bvh"));
  write_bvh_file(a, path);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_EQ(read_bvh(path).values, a.values);
  EXPECT_THROW(write_bvh_file(a, dir + "/no/such/dir/out.bvh"), InputError);
}

TEST(BvhWrite, BrokenInvariantsAreProgrammerErrors) {
  BvhFile a = parse_bvh(kGood, "f.bvh");
  a.values.pop_back();
  EXPECT_THROW(write_bvh(a), std::logic_error);
  EXPECT_THROW(bvh_to_segments(a, 1.0), std::logic_error);
  BvhFile c = parse_bvh(kGood, "f.bvh");
  c.joints[1].name = "Two words";
  EXPECT_THROW(write_bvh(c), std::logic_error);
}

// Every truncation and every single-byte damage of a valid file is either read or reported
// as an InputError: never a crash, never another exception.
TEST(BvhErrors, DamagedInputOnlyEverThrowsInputError) {
  const std::string good = std::string(kGood) + "7 8 9\n";
  const std::string base = replaced(good, "Frames: 2", "Frames: 3");
  int parsed = 0, rejected = 0;
  auto attempt = [&](const std::string& text) {
    try {
      const BvhFile b = parse_bvh(text, "f.bvh");
      bvh_to_segments(b, 1.0);
      parse_bvh(write_bvh(b), "w.bvh");
      ++parsed;
    } catch (const InputError&) {
      ++rejected;
    }
  };
  for (std::size_t n = 0; n <= base.size(); ++n) attempt(base.substr(0, n));
  for (std::size_t i = 0; i < base.size(); ++i) {
    for (const char c : {'\0', ' ', '\n', '{', '}', '-', 'x', '9', '.'}) {
      std::string t = base;
      t[i] = c;
      attempt(t);
    }
    std::string t = base;
    t.erase(i, 1);
    attempt(t);
  }
  EXPECT_GT(parsed, 0);
  EXPECT_GT(rejected, 0);
}

TEST(BvhErrors, ReadMissingFileNamesIt) {
  try {
    read_bvh("/nonexistent/x.bvh");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/x.bvh: error: cannot open file for reading");
  }
}

// ---- The CMU data (skipped when ../shared is absent) ----

// Joint positions of frame f computed independently with the geometry helpers: the rotation
// of "Zrotation Yrotation Xrotation" is Euler angles applied in the order X, Y, Z.
std::vector<Vec3> reference_positions(const BvhFile& b, int f, std::vector<Mat3>* rotations = nullptr) {
  std::vector<Vec3> pos(b.joints.size());
  std::vector<Mat3> rot(b.joints.size());
  const double* v = b.frame(f);
  for (std::size_t i = 0; i < b.joints.size(); ++i) {
    const BvhJoint& j = b.joints[i];
    Vec3 angles = Vec3::Zero();
    Vec3 t = j.offset;
    std::string order;  // applied order: the listed order reversed
    for (std::size_t k = 0; k < j.channels.size(); ++k) {
      const int axis = bvh_channel_axis(j.channels[k]);
      if (bvh_channel_is_rotation(j.channels[k])) {
        angles[axis] = v[j.channel_offset + static_cast<int>(k)] * M_PI / 180.0;
        order.insert(order.begin(), "XYZ"[axis]);
      } else {
        t[axis] = v[j.channel_offset + static_cast<int>(k)];  // CMU: all three present
      }
    }
    const Mat3 local = order.size() == 3 ? euler_applied_in_order(angles, order) : Mat3::Identity();
    if (j.parent < 0) {
      rot[i] = local;
      pos[i] = t;
    } else {
      const auto p = static_cast<std::size_t>(j.parent);
      rot[i] = rot[p] * local;
      pos[i] = pos[p] + rot[p] * t;
    }
  }
  if (rotations != nullptr) *rotations = rot;
  return pos;
}

TEST(BvhCmu, Parses02_01) {
  POSEMEND_REQUIRE_SHARED(path, "data/bvh/02_01.bvh");
  const BvhFile b = read_bvh(path);
  EXPECT_EQ(b.joints.size(), 31u);
  EXPECT_EQ(b.frames, 343);
  EXPECT_DOUBLE_EQ(b.frame_time_s, 0.008333);
  EXPECT_EQ(b.channel_count(), 96);
  EXPECT_EQ(b.values.size(), 343u * 96u);
  int end_sites = 0;
  for (const BvhJoint& j : b.joints) end_sites += j.has_end_site ? 1 : 0;
  EXPECT_EQ(end_sites, 7);
  const std::vector<std::string> names = {
      "Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RHipJoint", "RightUpLeg",
      "RightLeg", "RightFoot", "RightToeBase", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head",
      "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase", "LeftHandIndex1", "LThumb",
      "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightFingerBase", "RightHandIndex1", "RThumb"};
  for (std::size_t i = 0; i < names.size(); ++i) EXPECT_EQ(b.joints[i].name, names[i]);
  EXPECT_EQ(b.joints[static_cast<std::size_t>(b.find("LeftUpLeg"))].parent, b.find("LHipJoint"));
  EXPECT_EQ(b.joints[static_cast<std::size_t>(b.find("LThumb"))].parent, b.find("LeftHand"));
  EXPECT_EQ(b.joints[0].channels.size(), 6u);
  EXPECT_DOUBLE_EQ(b.values[0], 11.077051);
  EXPECT_DOUBLE_EQ(b.values.back(), 3.377900);
}

TEST(BvhCmu, Parses131WithItsOwnNames) {
  const std::vector<std::pair<const char*, int>> files = {
      {"data/bvh/131_01.bvh", 994}, {"data/bvh/131_02.bvh", 1247}, {"data/bvh/131_03.bvh", 1102}};
  for (const auto& [rel, frames] : files) {
    POSEMEND_REQUIRE_SHARED(path, rel);
    const BvhFile b = read_bvh(path);
    EXPECT_EQ(b.joints.size(), 31u) << rel;
    EXPECT_EQ(b.frames, frames) << rel;
    EXPECT_NEAR(b.frame_time_s, 0.0083333, 1e-12) << rel;
    EXPECT_EQ(b.channel_count(), 96) << rel;
    for (const char* n : {"Hips", "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe", "lowerback", "Chest", "Chest2",
                          "lowerneck", "Neck", "Head", "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist",
                          "lhand", "LFingers", "LThumb", "RightCollar", "RightWrist", "RThumb"}) {
      EXPECT_GE(b.find(n), 0) << rel << " lacks " << n;
    }
    // The arms use another rotation order than the legs.
    const BvhJoint& elbow = b.joints[static_cast<std::size_t>(b.find("LeftElbow"))];
    EXPECT_EQ(elbow.channels, (std::vector<BvhChannel>{BvhChannel::Zrotation, BvhChannel::Xrotation,
                                                        BvhChannel::Yrotation}));
    const SegmentTrack t = bvh_to_segments(b, kCmuMetresPerUnit);
    EXPECT_EQ(t.frames, frames);
    // Matches the independent reference on a few frames.
    for (const int f : {0, frames / 2, frames - 1}) {
      const std::vector<Vec3> ref = reference_positions(b, f);
      for (int s = 0; s < t.segment_count(); ++s) {
        expect_near(t.start_m[t.at(f, s)], ref[static_cast<std::size_t>(s)] * kCmuMetresPerUnit, 1e-9,
                    std::string(rel) + " " + t.names[static_cast<std::size_t>(s)]);
      }
    }
  }
}

TEST(BvhCmu, ForwardKinematicsMatchesReferenceAndIsRigid) {
  POSEMEND_REQUIRE_SHARED(path, "data/bvh/02_01.bvh");
  const BvhFile b = read_bvh(path);
  const SegmentTrack t = bvh_to_segments(b, kCmuMetresPerUnit);
  ASSERT_EQ(t.frames, 343);
  ASSERT_EQ(t.segment_count(), 31);
  EXPECT_NEAR(t.fps, 1.0 / 0.008333, 1e-9);
  for (const int f : {0, 100, 342}) {
    std::vector<Mat3> ref_rot;
    const std::vector<Vec3> ref = reference_positions(b, f, &ref_rot);
    for (int s = 0; s < 31; ++s) {
      const auto si = static_cast<std::size_t>(s);
      expect_near(t.start_m[t.at(f, s)], ref[si] * kCmuMetresPerUnit, 1e-9, t.names[si]);
      // (rotation_angle_between resolves only ~3e-8 rad near 0: acos near 1.)
      EXPECT_LT((t.rotation[t.at(f, s)].toRotationMatrix() - ref_rot[si]).norm(), 1e-12) << t.names[si];
    }
  }
  // Rigid: every segment keeps its rest length in every frame, and rotations are unit.
  double worst = 0, worst_norm = 0;
  for (int s = 0; s < 31; ++s) {
    const double rest = (t.rest_end_m[s] - t.rest_start_m[s]).norm();
    for (int f = 0; f < t.frames; ++f) {
      worst = std::max(worst, std::abs((t.end_m[t.at(f, s)] - t.start_m[t.at(f, s)]).norm() - rest));
      worst_norm = std::max(worst_norm, std::abs(t.rotation[t.at(f, s)].norm() - 1.0));
    }
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worst_norm, 1e-12);
  // The subject stands: the head is above the feet in frame 0 (y up), about a body height.
  const double head_y = t.start_m[t.at(0, t.find("Head"))].y();
  const double toe_y = t.start_m[t.at(0, t.find("LeftToeBase"))].y();
  EXPECT_GT(head_y - toe_y, 1.3);
  EXPECT_LT(head_y - toe_y, 2.0);
}

TEST(BvhCmu, WriteReadRoundTrip02_01) {
  POSEMEND_REQUIRE_SHARED(path, "data/bvh/02_01.bvh");
  const BvhFile a = read_bvh(path);
  const BvhFile b = parse_bvh(write_bvh(a), "written.bvh");
  ASSERT_EQ(b.joints.size(), a.joints.size());
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    EXPECT_EQ(b.joints[i].name, a.joints[i].name);
    EXPECT_EQ(b.joints[i].parent, a.joints[i].parent);
    EXPECT_EQ(b.joints[i].channels, a.joints[i].channels);
    EXPECT_EQ(b.joints[i].channel_offset, a.joints[i].channel_offset);
    EXPECT_EQ(b.joints[i].has_end_site, a.joints[i].has_end_site);
    EXPECT_EQ(b.joints[i].offset, a.joints[i].offset);
    EXPECT_EQ(b.joints[i].end_site_offset, a.joints[i].end_site_offset);
  }
  EXPECT_EQ(b.frames, a.frames);
  EXPECT_EQ(b.frame_time_s, a.frame_time_s);
  ASSERT_EQ(b.values.size(), a.values.size());
  for (std::size_t k = 0; k < a.values.size(); ++k) {
    ASSERT_LE(std::abs(b.values[k] - a.values[k]), 1e-6 * std::max(1.0, std::abs(a.values[k]))) << k;
  }
  const SegmentTrack ta = bvh_to_segments(a, kCmuMetresPerUnit);
  const SegmentTrack tb = bvh_to_segments(b, kCmuMetresPerUnit);
  double worst = 0;
  for (std::size_t k = 0; k < ta.start_m.size(); ++k) {
    worst = std::max(worst, (ta.start_m[k] - tb.start_m[k]).norm());
    worst = std::max(worst, (ta.end_m[k] - tb.end_m[k]).norm());
  }
  EXPECT_LE(worst, 1e-9);
}

}  // namespace
}  // namespace posemend::test_bvh
