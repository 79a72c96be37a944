// The paper's CSV, conventions, resampling, and the convert command end to end.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/text.h"
#include "mocap/motion_source.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "support/test_support.h"

namespace test_pose_csv {

using namespace posemend;

namespace {

// A deterministic, moving, non-trivial sequence (not a real recording).
PoseSequence synthetic(int frames, double fps) {
  PoseSequence s;
  s.name = "synthetic";
  s.fps = fps;
  s.resize(frames);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < kJointCount; ++j) {
      const double t = f / fps;
      const std::size_t i = PoseSequence::at(f, j);
      s.position_m[i] = Vec3(0.1 * j + 0.3 * t, 1.0 + 0.05 * j * std::sin(t), 2.0 - 0.2 * t);
      s.rotation[i] = positive_hemisphere(Quat(Eigen::AngleAxisd(0.1 * j + t, Vec3(1, j, 2).normalized())));
      s.confidence[i] = (f + j) % 7 == 0 ? 0.0f : 1.0f;
    }
  return s;
}

void expect_same(const PoseSequence& a, const PoseSequence& b, double pos_tol, double rot_tol_rad) {
  ASSERT_EQ(a.frames, b.frames);
  for (std::size_t i = 0; i < a.position_m.size(); ++i) {
    EXPECT_LT((a.position_m[i] - b.position_m[i]).norm(), pos_tol) << "element " << i;
    EXPECT_LT(rotation_angle_between(a.rotation[i], b.rotation[i]), rot_tol_rad) << "element " << i;
    EXPECT_EQ(a.confidence[i], b.confidence[i]) << "element " << i;
  }
}

std::string csv_error(const std::string& text) {
  try {
    parse_pose_csv(text, "p.csv");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(PoseCsv, RoundTripsInBothConventions) {
  const PoseSequence s = synthetic(12, 30);
  for (Convention c : {Convention::kNative, Convention::kUnity}) {
    const PoseCsv back = parse_pose_csv(format_pose_csv(s, c), "x.csv");
    EXPECT_EQ(back.file_convention, c);
    EXPECT_TRUE(back.had_fps);
    EXPECT_DOUBLE_EQ(back.sequence.fps, 30);
    expect_same(s, back.sequence, 1e-8, 1e-7);
  }
}

TEST(PoseCsv, UnityConventionMirrorsX) {
  const PoseSequence s = synthetic(1, 30);
  const PoseSequence u = with_convention(s, Convention::kUnity);
  EXPECT_DOUBLE_EQ(u.position_m[3].x(), -s.position_m[3].x());
  EXPECT_DOUBLE_EQ(u.position_m[3].y(), s.position_m[3].y());
  // Equation (1): [w, x, y, z] -> [x, -y, -z, w].
  EXPECT_DOUBLE_EQ(u.rotation[3].x(), s.rotation[3].x());
  EXPECT_DOUBLE_EQ(u.rotation[3].y(), -s.rotation[3].y());
  EXPECT_DOUBLE_EQ(u.rotation[3].z(), -s.rotation[3].z());
  EXPECT_DOUBLE_EQ(u.rotation[3].w(), s.rotation[3].w());
}

TEST(PoseCsv, ErrorsAreLocated) {
  const std::string h = "frame,joint,x,y,z,qx,qy,qz,qw,confidence\n";
  EXPECT_EQ(csv_error(""), "p.csv:1:1: error: empty file, expected a Kinect17 CSV (frame,joint,x,y,z,qx,qy,qz,qw,confidence)");
  EXPECT_EQ(csv_error("f,j\n"), "p.csv:1:1: error: header 'f,j', expected 'frame,joint,x,y,z,qx,qy,qz,qw,confidence'");
  EXPECT_EQ(csv_error(h + "0,waist,0,0,0,0,0,0,1\n"), "p.csv:2:1: error: row has 9 fields, expected 10 (frame,joint,x,y,z,qx,qy,qz,qw,confidence)");
  EXPECT_EQ(csv_error(h + "0,nose,0,0,0,0,0,0,1,1\n"), "p.csv:2:3: error: unknown joint 'nose', expected a Kinect17 joint name");
  EXPECT_EQ(csv_error(h + "0,waist,0,NaN,0,0,0,0,1,1\n"), "p.csv:2:11: error: y: 'NaN' is not finite, expected a finite number");
  EXPECT_EQ(csv_error(h + "0,waist,0,0,0,0,0,0,1,1\n1,waist,0,0,0,0,0,0,1,1\n"),
            "p.csv:3:1: error: frame 0 (from line 2) has no row for joint 'torso'");
  EXPECT_EQ(csv_error(h + "2,waist,0,0,0,0,0,0,1,1\n"),
            "p.csv:2:1: error: first frame is 2, expected 0 (frames are numbered from 0)");
  EXPECT_EQ(csv_error(h + "0,waist,0,0,0,0,0,0,1,1\n3,waist,0,0,0,0,0,0,1,1\n"),
            "p.csv:3:1: error: frame 3 after frame 0, expected frame 0 or 1 (frames must be consecutive from 0)");
  EXPECT_EQ(csv_error(h + "0,waist,0,0,0,0,0,0,2,1\n"), "p.csv:2:15: error: rotation of 'waist' has norm 2, expected a unit quaternion (norm within 0.001 of 1)");
}

TEST(Resample, KeepsTheFirstFrameAndTheDuration) {
  const PoseSequence s = synthetic(121, 120);  // exactly one second
  const PoseSequence r = resample(s, 30);
  ASSERT_EQ(r.frames, 31);
  EXPECT_DOUBLE_EQ(r.fps, 30);
  EXPECT_DOUBLE_EQ((r.frames - 1) / r.fps, (s.frames - 1) / s.fps);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(r.position_m[static_cast<std::size_t>(j)], s.position_m[static_cast<std::size_t>(j)]);
    // Frame k of 30 Hz is frame 4k of 120 Hz: exact, not interpolated.
    EXPECT_LT((r.position_m[PoseSequence::at(7, j)] - s.position_m[PoseSequence::at(28, j)]).norm(), 1e-12);
  }
  // Between samples: linear positions, slerp rotations.
  const PoseSequence up = resample(s, 240);
  EXPECT_LT((up.position_m[PoseSequence::at(1, 5)] - 0.5 * (s.position_m[PoseSequence::at(0, 5)] + s.position_m[PoseSequence::at(1, 5)])).norm(), 1e-12);
  const Quat mid = s.rotation[PoseSequence::at(0, 5)].slerp(0.5, s.rotation[PoseSequence::at(1, 5)]);
  EXPECT_LT(rotation_angle_between(up.rotation[PoseSequence::at(1, 5)], mid), 1e-9);
  // A take whose duration is not a multiple of the new period keeps every whole period.
  const PoseSequence odd = resample(synthetic(343, 120), 30);
  EXPECT_EQ(odd.frames, 86);  // 342/120 s = 2.85 s -> frames at 0 .. 85/30 s
}

TEST(PoseCsv, CmuTrialRoundTripsThroughCsv) {
  POSEMEND_REQUIRE_SHARED(asf, "data/cmu/subjects/02/02.asf");
  MotionSourceOptions opts;
  opts.mapping_dir = test::source_dir() + "/configs/skeletons";
  const LoadedMotion m = load_motion({asf, test::shared_path("data/cmu/subjects/02/02_01.amc")}, opts);
  EXPECT_EQ(m.sequence.frames, 343);
  const PoseCsv back = parse_pose_csv(format_pose_csv(m.sequence, Convention::kUnity), "x.csv");
  expect_same(m.sequence, back.sequence, 1e-6, 1e-7);
}

// ---- the command line ----

TEST(ConvertCommand, WritesCsvAndRejectsBadInputWithoutOutput) {
  const std::string dir = test::temp_dir("convert");
  const std::string bin = test::posemend_binary();
  std::string out;
  // Bad input: a non-zero exit, the located error, and no output file.
  {
    std::ofstream(dir + "/bad.asf") << ":version 1.10\n:root\n  order TX TY TZ RX RY RZ\n:bonedata\n  begin\n    name a\n    length x\n";
    std::ofstream(dir + "/bad.amc") << "1\n";
    const int rc = test::run_command(bin + " convert " + dir + "/bad.asf " + dir + "/bad.amc --out " + dir + "/bad.csv", &out);
    EXPECT_EQ(rc, 1);
    EXPECT_NE(out.find("bad.asf:7:12: error: bone length: 'x' is not a number"), std::string::npos) << out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/bad.csv"));
  }
  // Unknown option: usage error, exit 2.
  EXPECT_EQ(test::run_command(bin + " convert --frobnicate", &out), 2);
  EXPECT_NE(out.find("unknown option '--frobnicate'"), std::string::npos) << out;
  const std::string asf = test::shared_path("data/cmu/subjects/02/02.asf");
  if (asf.empty()) GTEST_SKIP() << "shared data not found: " << test::shared_dir() << " (the real-file part is skipped)";
  const std::string amc = test::shared_path("data/cmu/subjects/02/02_01.amc");
  ASSERT_EQ(test::run_command(bin + " convert " + asf + " " + amc + " --fps 30 --convention unity --out " + dir + "/02_01.csv", &out), 0) << out;
  const PoseCsv csv = read_pose_csv(dir + "/02_01.csv");
  EXPECT_EQ(csv.file_convention, Convention::kUnity);
  EXPECT_EQ(csv.sequence.frames, 86);
  EXPECT_DOUBLE_EQ(csv.sequence.fps, 30);
  std::filesystem::remove_all(dir);
}

}  // namespace test_pose_csv
