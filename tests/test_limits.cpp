// Physical plausibility limits (mocap/limits.h) in every reader, text encodings (UTF-8 BOM,
// CRLF, bare CR) in the shared scanner, and inputs that are not regular files.
#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/text.h"
#include "mocap/amc.h"
#include "mocap/asf.h"
#include "mocap/bvh.h"
#include "mocap/limits.h"
#include "mocap/msr.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "mocap/savgol.h"
#include "support/test_support.h"

namespace test_limits {

using namespace posemend;

namespace {

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << "fixture lacks '" << from << "'";
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

std::string with_line_ends(const std::string& s, const std::string& end) {
  std::string out;
  for (char c : s) {
    if (c == '\n') out += end;
    else out += c;
  }
  return out;
}

const std::string kBom = "\xEF\xBB\xBF";

std::string tiny_asf() { return read_text_file(test::test_data("asf/tiny.asf")); }
std::string tiny_amc() { return read_text_file(test::test_data("asf/tiny.amc")); }

const char* const kBvh =
    "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zrotation\n  JOINT Leg\n  {\n"
    "    OFFSET 0 -1 0\n    End Site\n    {\n      OFFSET 0 -1 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3\n4 5 6\n";

std::string csv_rows(const std::string& waist_row) {
  std::string s = "frame,joint,x,y,z,qx,qy,qz,qw,confidence\n" + waist_row + "\n";
  for (int j = 1; j < kJointCount; ++j) s += "0," + std::string(kJointNames[static_cast<std::size_t>(j)]) + ",0,0,0,0,0,0,1,1\n";
  return s;
}

}  // namespace

TEST(Limits, AsfLengthsPositionsAndAnglesAreBoundedInMetres) {
  const std::string asf = tiny_asf();
  EXPECT_EQ(error_of([&] { parse_asf(replaced(asf, "length 4.5", "length 1e308"), "t.asf"); }),
            "t.asf:20:13: error: bone length 1e+308 is not plausible (expected at most 1771.65 units (100 m) in magnitude)");
  EXPECT_NE(error_of([&] { parse_asf(replaced(asf, "position 0 0 0", "position 0 1e20 0"), "t.asf"); })
                .find("t.asf:13:15: error: root position component 2 1e+20 is not plausible"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_asf(replaced(asf, "axis 0 0 90  XYZ", "axis 0 0 1e6  XYZ"), "t.asf"); })
                .find("bone axis component 3 1e+06 is not plausible (expected at most 100000 degrees"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_asf(replaced(asf, "length 0.45", "length 1e-9"), "t.asf"); }).find("t.asf:6:10: error: units length 1e-09 is not plausible"),
            std::string::npos);
  // Plausible values still read.
  EXPECT_NO_THROW(parse_asf(replaced(asf, "length 4.5", "length 1700"), "t.asf"));
}

TEST(Limits, AmcAnglesAndRootPositions) {
  const AsfSkeleton sk = AsfSkeleton::build(parse_asf(tiny_asf(), "t.asf"));
  const std::string amc = tiny_amc();
  EXPECT_EQ(error_of([&] { parse_amc(replaced(amc, "spine 0 0 90", "spine 0 1e308 90"), "t.amc", sk); }),
            "t.amc:8:9: error: bone 'spine' value 2: angle 1e+308 is not plausible (expected at most 100000 degrees in magnitude)");
  EXPECT_NE(error_of([&] { parse_amc(replaced(amc, "root 1 2 3", "root 1e9 2 3"), "t.amc", sk); })
                .find("t.amc:4:6: error: bone 'root' value 1: position 1e+09 is not plausible (expected at most 17716.5 units (1000 m)"),
            std::string::npos);
}

TEST(Limits, BvhOffsetsAndPositionsInMetresAfterTheUnits) {
  EXPECT_EQ(error_of([&] { parse_bvh(replaced(kBvh, "OFFSET 0 -1 0\n    End", "OFFSET 0 -1e308 0\n    End"), "f.bvh"); }),
            "f.bvh:8:14: error: OFFSET of joint 'Leg' y -1e+308 is not plausible (expected at most 1e+07 units (100 m at 1e-05 m per unit) "
            "in magnitude)");
  // With the caller's units (metres): a 200 m bone is refused, a 50 m one is not.
  EXPECT_NE(error_of([&] { parse_bvh(replaced(kBvh, "OFFSET 0 -1 0\n    End", "OFFSET 0 -200 0\n    End"), "f.bvh", 1.0); })
                .find("f.bvh:8:14: error: OFFSET of joint 'Leg' y -200 is not plausible"),
            std::string::npos);
  EXPECT_NO_THROW(parse_bvh(replaced(kBvh, "OFFSET 0 -1 0\n    End", "OFFSET 0 -50 0\n    End"), "f.bvh", 1.0));
  EXPECT_EQ(error_of([&] { parse_bvh(replaced(kBvh, "4 5 6", "4 5 1e308"), "f.bvh"); }),
            "f.bvh:19:5: error: frame 2 value 3 (Hips Zrotation) 1e+308 is not plausible (expected at most 100000 degrees in magnitude)");
  EXPECT_NE(error_of([&] { parse_bvh(replaced(kBvh, "4 5 6", "4e4 5 6"), "f.bvh", 0.1); }).find("f.bvh:19:1: error: frame 2 value 1"),
            std::string::npos);
  EXPECT_EQ(error_of([&] { parse_bvh(replaced(kBvh, "Frame Time: 0.5", "Frame Time: 1e-9"), "f.bvh"); }),
            "f.bvh:17:13: error: Frame Time: 1e-09 is not plausible (expected 0.0001 to 10 s per frame)");
}

TEST(Limits, CsvPositionsRotationsAndRate) {
  EXPECT_EQ(error_of([&] { parse_pose_csv(csv_rows("0,waist,1e308,0,0,0,0,0,1,1"), "p.csv"); }),
            "p.csv:2:9: error: position x 1e+308 is not plausible (expected at most 1000 m in magnitude)");
  // An occluded joint's rotation is ignored, but not one of 1e308.
  EXPECT_EQ(error_of([&] { parse_pose_csv(csv_rows("0,waist,0,0,0,1e308,0,0,1,0"), "p.csv"); }),
            "p.csv:2:15: error: rotation of 'waist' has norm 1e+308, expected a unit quaternion (norm within 0.001 of 1; an occluded "
            "joint's may be shorter)");
  EXPECT_NO_THROW(parse_pose_csv(csv_rows("0,waist,0,0,0,0,0,0,0,0"), "p.csv"));
  EXPECT_NE(error_of([&] { parse_pose_csv("# posemend kinect17 csv v1 convention=native fps=1e9\n" + csv_rows("0,waist,0,0,0,0,0,0,1,1"), "p.csv"); })
                .find("p.csv:1:1: error: fps in the comment line: 1e+09 is not plausible (expected 0.1 to 10000 Hz)"),
            std::string::npos);
}

TEST(Limits, MsrPositions) {
  const MsrMapping mapping = read_msr_mapping(test::source_dir() + "/configs/skeletons/msr_action3d.tsv");
  std::string text;
  for (int i = 0; i < kMsrPointCount; ++i) text += i == 3 ? "0.1 1e308 2 1\n" : "0.1 0.2 2 1\n";
  EXPECT_NE(error_of([&] { parse_msr(text, "a01_s01_e01_skeleton3D.txt", mapping); }).find("a01_s01_e01_skeleton3D.txt:4:5: error: "),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_msr(text, "x_skeleton3D.txt", mapping); }).find("y 1e+308 is not plausible (expected at most 1000 m"),
            std::string::npos);
}

TEST(Limits, ResamplingIsBoundedAndSavgolWindowsToo) {
  PoseSequence seq;
  seq.fps = 120;
  seq.resize(2000);
  EXPECT_NE(error_of([&] { resample(seq, 1e9); }).find("more than the limit of 1000000"), std::string::npos);
  EXPECT_THROW(validate_savgol(1000001, 2), std::invalid_argument);
  EXPECT_THROW(SavitzkyGolay(1000001, 2), std::invalid_argument);
  EXPECT_NO_THROW(validate_savgol(limits::kMaxSavgolWindow, 2));
}

TEST(TextEncodings, ByteOrderMarkAndLineEndsReadAlike) {
  const RawAsf asf = parse_asf(tiny_asf(), "t.asf");
  const AsfSkeleton sk = AsfSkeleton::build(asf);
  const AmcMotion amc = parse_amc(tiny_amc(), "t.amc", sk);
  const BvhFile bvh = parse_bvh(kBvh, "f.bvh");
  const std::string csv = csv_rows("0,waist,0.5,1,0,0,0,0,1,1");
  const PoseCsv pc = parse_pose_csv(csv, "p.csv");
  const std::string mapping_text = read_text_file(test::source_dir() + "/configs/skeletons/cmu_asf.tsv");
  const SkeletonMapping mapping = parse_mapping(mapping_text, "m.tsv");
  for (const std::string end : {"\n", "\r\n", "\r"}) {
    for (const std::string& prefix : {std::string(), kBom}) {
      SCOPED_TRACE("line end " + std::to_string(end.size()) + (prefix.empty() ? "" : ", BOM"));
      const RawAsf a = parse_asf(prefix + with_line_ends(tiny_asf(), end), "t.asf");
      EXPECT_EQ(a.bones.size(), asf.bones.size());
      const AmcMotion m = parse_amc(prefix + with_line_ends(tiny_amc(), end), "t.amc", AsfSkeleton::build(a));
      EXPECT_EQ(m.values, amc.values);
      EXPECT_EQ(parse_bvh(prefix + with_line_ends(kBvh, end), "f.bvh").values, bvh.values);
      const PoseCsv p = parse_pose_csv(prefix + with_line_ends(csv, end), "p.csv");
      EXPECT_EQ(p.sequence.position_m[0], pc.sequence.position_m[0]);
      EXPECT_EQ(parse_mapping(prefix + with_line_ends(mapping_text, end), "m.tsv").joints[3].position_segment,
                mapping.joints[3].position_segment);
      // Line and column numbers stay those an editor shows (the BOM is not a column).
      EXPECT_EQ(error_of([&] { parse_bvh(prefix + with_line_ends(replaced(kBvh, "4 5 6", "4 x 6"), end), "f.bvh"); }),
                "f.bvh:19:3: error: frame 2 value 2 (Hips Yposition): 'x' is not a number, expected a finite number");
      EXPECT_EQ(error_of([&] { parse_bvh(prefix + "HIERARCHX" + end, "f.bvh"); }),
                "f.bvh:1:1: error: expected HIERARCHY at the start of a BVH file, got 'HIERARCHX'");
    }
  }
  const MsrMapping msr_mapping = read_msr_mapping(test::source_dir() + "/configs/skeletons/msr_action3d.tsv");
  const std::string msr = read_text_file(test::test_data("msr/a00_s00_e00_skeleton3D.txt"));
  const MsrRecording r0 = parse_msr(msr, "a00_s00_e00_skeleton3D.txt", msr_mapping);
  const MsrRecording r1 = parse_msr(kBom + with_line_ends(msr, "\r"), "a00_s00_e00_skeleton3D.txt", msr_mapping);
  EXPECT_EQ(r1.sequence.position_m, r0.sequence.position_m);
}

TEST(TextFiles, DirectoriesAndDevicesAreRefusedByName) {
  const std::string dir = test::temp_dir("limits_dir");
  std::filesystem::create_directories(dir + "/x.amc");
  EXPECT_EQ(error_of([&] { read_text_file(dir + "/x.amc"); }), dir + "/x.amc: error: is a directory, expected a file");
  std::filesystem::create_directories(dir + "/x.bvh");
  EXPECT_EQ(error_of([&] { read_bvh(dir + "/x.bvh"); }), dir + "/x.bvh: error: is a directory, expected a file");
  EXPECT_NE(error_of([&] { read_text_file("/dev/null"); }).find("is not a regular file"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace test_limits
