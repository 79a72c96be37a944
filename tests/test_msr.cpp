// The MSR Action3D reader (mocap/msr.h), its mapping file, and posemend inspect.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/text.h"
#include "mocap/msr.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "support/test_support.h"

namespace test_msr {

using namespace posemend;

namespace {


std::string mapping_path() { return test::source_dir() + "/configs/skeletons/msr_action3d.tsv"; }

const MsrMapping& shipped_mapping() {
  static const MsrMapping m = read_msr_mapping(mapping_path());
  return m;
}

std::string fixture_path() { return test::test_data("msr/a00_s00_e00_skeleton3D.txt"); }

// `frames` frames of 20 copies of the same line.
std::string frames_text(int frames, const std::string& line = "0.1 0.2 2.5 1") {
  std::string s;
  for (int i = 0; i < frames * kMsrPointCount; ++i) s += line + "\n";
  return s;
}

std::string msr_error(const std::string& text) {
  try {
    parse_msr(text, "a.txt", shipped_mapping());
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

std::string mapping_error(const std::string& text) {
  try {
    parse_msr_mapping(text, "m.tsv");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

// A compact mapping (the shipped one without comments), so that pinned line numbers stay put.
const char* const kMapping[] = {
    "source msr-action3d",                                        // line 1
    "axes -x +y -z",                                              // 2
    "waist - hip_centre 0 hip_centre",                            // 3
    "torso waist spine 0 spine",                                  // 4
    "collar torso shoulder_centre 0 shoulder_centre",             // 5
    "neck collar shoulder_centre 0.5 head",                       // 6
    "head neck head 0 head",                                      // 7
    "left_shoulder collar right_shoulder 0 right_shoulder",       // 8
    "left_elbow left_shoulder right_elbow 0 right_elbow",         // 9
    "left_wrist left_elbow right_wrist 0 right_wrist",            // 10
    "right_shoulder collar left_shoulder 0 left_shoulder",        // 11
    "right_elbow right_shoulder left_elbow 0 left_elbow",         // 12
    "right_wrist right_elbow left_wrist 0 left_wrist",            // 13
    "left_hip waist right_hip 0 right_hip",                       // 14
    "left_knee left_hip right_knee 0 right_knee",                 // 15
    "left_ankle left_knee right_ankle 0 right_ankle",             // 16
    "right_hip waist left_hip 0 left_hip",                        // 17
    "right_knee right_hip left_knee 0 left_knee",                 // 18
    "right_ankle right_knee left_ankle 0 left_ankle",             // 19
    "leaf left_wrist right_hand",                                 // 20
    "leaf right_wrist left_hand",                                 // 21
    "leaf left_ankle right_foot",                                 // 22
    "leaf right_ankle left_foot",                                 // 23
};

// kMapping with line `line` (1-based) replaced.
std::string mapping_with(int line, const std::string& replacement) {
  std::string out;
  int n = 0;
  for (const char* l : kMapping) out += (++n == line ? replacement : std::string(l)) + "\n";
  return out;
}

Vec3 pos(const PoseSequence& s, int f, int j) { return s.position_m[PoseSequence::at(f, j)]; }
float conf(const PoseSequence& s, int f, int j) { return s.confidence[PoseSequence::at(f, j)]; }
double rot_angle(const PoseSequence& s, int f, int j) {
  return rotation_angle_between(s.rotation[PoseSequence::at(f, j)], Quat::Identity());
}

// Every recording of the real dataset, read once.
struct RealData {
  std::vector<std::string> files;
  std::vector<MsrRecording> recordings;
};
const RealData& real_data(const std::string& dir) {
  static RealData d;
  if (d.files.empty()) {
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (is_msr_file_name(e.path().string())) d.files.push_back(e.path().string());
    std::sort(d.files.begin(), d.files.end());
    for (const auto& f : d.files) d.recordings.push_back(read_msr(f, shipped_mapping()));
  }
  return d;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

bool tracked(const MsrRecording& r, int f, std::initializer_list<int> joints) {
  if (r.no_skeleton[idx(f)]) return false;
  for (int j : joints)
    if (conf(r.sequence, f, j) == 0.0f) return false;
  return true;
}

}  // namespace

// ---- The mapping file ------------------------------------------------------------------------

TEST(MsrMapping, ShippedFileEncodesTheLeftRightSwapAndNoMirror) {
  const MsrMapping& m = shipped_mapping();
  EXPECT_EQ(m.source, "msr-action3d");
  // The README's "right" points are the subject's left (mocap/msr.h).
  EXPECT_EQ(m.joints[kLeftShoulder].point_a, msr_point_index("right_shoulder"));
  EXPECT_EQ(m.joints[kRightWrist].point_a, msr_point_index("left_wrist"));
  EXPECT_EQ(m.joints[kLeftAnkle].point_a, msr_point_index("right_ankle"));
  EXPECT_EQ(m.leaf_target[kLeftWrist], msr_point_index("right_hand"));
  EXPECT_EQ(m.leaf_target[kRightAnkle], msr_point_index("left_foot"));
  EXPECT_EQ(m.leaf_target[kHead], -1);
  // The neck: midway between shoulder centre and head.
  EXPECT_EQ(m.joints[kNeck].point_a, msr_point_index("shoulder_centre"));
  EXPECT_EQ(m.joints[kNeck].point_b, msr_point_index("head"));
  EXPECT_DOUBLE_EQ(m.joints[kNeck].t, 0.5);
  // A half turn about y: a rotation, not a mirror.
  EXPECT_TRUE(m.camera_to_internal.isApprox(Vec3(-1, 1, -1).asDiagonal().toDenseMatrix()));
  EXPECT_DOUBLE_EQ(m.camera_to_internal.determinant(), 1.0);
}

TEST(MsrMapping, CompactCopyMatchesTheShippedFile) {
  const MsrMapping a = parse_msr_mapping(mapping_with(0, ""), "m.tsv");
  const MsrMapping& b = shipped_mapping();
  EXPECT_EQ(a.source, b.source);
  EXPECT_TRUE(a.camera_to_internal.isApprox(b.camera_to_internal));
  EXPECT_EQ(a.leaf_target, b.leaf_target);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(a.joints[idx(j)].point_a, b.joints[idx(j)].point_a) << kJointNames[idx(j)];
    EXPECT_EQ(a.joints[idx(j)].point_b, b.joints[idx(j)].point_b) << kJointNames[idx(j)];
    EXPECT_EQ(a.joints[idx(j)].t, b.joints[idx(j)].t) << kJointNames[idx(j)];
  }
}

TEST(MsrMapping, ErrorsAreLocated) {
  EXPECT_EQ(mapping_error(""), "m.tsv:1:1: error: empty mapping file, expected 'source NAME', 'axes AX AY AZ' and one line per Kinect17 joint");
  EXPECT_EQ(mapping_error(mapping_with(6, "neck collar shoulder_center 0.5 head")),
            "m.tsv:6:13: error: unknown MSR point 'shoulder_center', expected a name from mocap/msr.h kMsrPointNames");
  EXPECT_EQ(mapping_error(mapping_with(6, "neck torso shoulder_centre 0.5 head")),
            "m.tsv:6:6: error: parent of 'neck' is 'torso', the Kinect17 layout has 'collar'");
  EXPECT_EQ(mapping_error(mapping_with(6, "neck collar shoulder_centre 1.5 head")),
            "m.tsv:6:29: error: fraction t = 1.5, expected a value in [0, 1]");
  EXPECT_EQ(mapping_error(mapping_with(6, "neck collar shoulder_centre half head")),
            "m.tsv:6:29: error: fraction t: 'half' is not a number, expected a finite number");
  EXPECT_EQ(mapping_error(mapping_with(6, "neck collar shoulder_centre 0.5")),
            "m.tsv:6:32: error: missing point name, expected one of the 20 MSR point names (mocap/msr.h kMsrPointNames)");
  EXPECT_EQ(mapping_error(mapping_with(6, "neck collar shoulder_centre 0.5 head extra")),
            "m.tsv:6:38: error: unexpected 'extra', expected the end of the line after JOINT PARENT POINT_A T POINT_B");
  EXPECT_EQ(mapping_error(mapping_with(6, "# no neck")),
            "m.tsv:24:1: error: joint 'neck' is not mapped, expected all 17 Kinect17 joints");
  EXPECT_EQ(mapping_error(mapping_with(6, "nek collar shoulder_centre 0.5 head")),
            "m.tsv:6:1: error: unknown Kinect17 joint 'nek', expected a statement (source, points, structural, midpoint, units, "
            "confidence, axes, leaf) or a name from mocap/kinect17.h");
  EXPECT_EQ(mapping_error(mapping_with(7, "neck collar shoulder_centre 0.5 head")), "m.tsv:7:1: error: joint 'neck' mapped twice");
  EXPECT_EQ(mapping_error(mapping_with(2, "axes -x +y -x")),
            "m.tsv:2:12: error: camera axis x used twice, expected a permutation of x, y, z");
  EXPECT_EQ(mapping_error(mapping_with(2, "axes -x up -z")),
            "m.tsv:2:9: error: camera axis 'up', expected +x, -x, +y, -y, +z or -z");
  EXPECT_EQ(mapping_error(mapping_with(2, "")),
            "m.tsv:24:1: error: no 'axes AX AY AZ' line, expected how camera space maps to the internal frame");
  EXPECT_EQ(mapping_error(mapping_with(1, "axes +x +y +z")), "m.tsv:2:1: error: 'axes' given twice, expected it once");
  EXPECT_EQ(mapping_error(mapping_with(20, "leaf left_elbow right_hand")),
            "m.tsv:20:6: error: joint 'left_elbow' is not a leaf, expected head, left_wrist, right_wrist, left_ankle or right_ankle");
  EXPECT_EQ(mapping_error(mapping_with(20, "leaf right_wrist right_hand")),
            "m.tsv:21:6: error: leaf target of 'right_wrist' given twice");
  EXPECT_EQ(mapping_error(mapping_with(20, "leaf left_wrist right_palm")),
            "m.tsv:20:17: error: unknown MSR point 'right_palm', expected a name from mocap/msr.h kMsrPointNames");
  // A mirror is expressible (and then visible in the file), not silently assumed.
  EXPECT_DOUBLE_EQ(parse_msr_mapping(mapping_with(2, "axes +x +y -z"), "m.tsv").camera_to_internal.determinant(), -1.0);
}

// ---- The reader on the hand-made fixture -----------------------------------------------------

TEST(Msr, FixtureMapsPositionsIntoTheInternalFrame) {
  const MsrRecording r = read_msr(fixture_path(), shipped_mapping());
  const PoseSequence& s = r.sequence;
  ASSERT_EQ(s.frames, 3);
  EXPECT_EQ(s.name, "a00_s00_e00");
  EXPECT_EQ(parse_msr(frames_text(1), "dir/take.txt", shipped_mapping()).sequence.name, "take");
  EXPECT_DOUBLE_EQ(s.fps, 15.0);
  EXPECT_DOUBLE_EQ(read_msr(fixture_path(), shipped_mapping(), 30.0).sequence.fps, 30.0);
  // internal = (-x, y, -z) of camera space; the README's right_* points become left_* joints.
  EXPECT_TRUE(pos(s, 0, kWaist).isApprox(Vec3(0, -0.05, -2.5)));
  EXPECT_TRUE(pos(s, 0, kTorso).isApprox(Vec3(0, 0.1, -2.5)));
  EXPECT_TRUE(pos(s, 0, kCollar).isApprox(Vec3(0, 0.4, -2.5)));
  EXPECT_TRUE(pos(s, 0, kNeck).isApprox(Vec3(0, 0.5, -2.5)));  // midway collar-head
  EXPECT_TRUE(pos(s, 0, kHead).isApprox(Vec3(0, 0.6, -2.5)));
  EXPECT_TRUE(pos(s, 0, kLeftShoulder).isApprox(Vec3(0.2, 0.4, -2.5)));   // line 1
  EXPECT_TRUE(pos(s, 0, kRightShoulder).isApprox(Vec3(-0.2, 0.4, -2.5)));  // line 2
  EXPECT_TRUE(pos(s, 0, kLeftWrist).isApprox(Vec3(0.8, 0.4, -2.5)));      // line 10
  EXPECT_TRUE(pos(s, 0, kLeftHip).isApprox(Vec3(0.1, -0.1, -2.5)));       // line 5
  EXPECT_TRUE(pos(s, 0, kRightAnkle).isApprox(Vec3(-0.1, -0.9, -2.5)));   // line 17
  // Leaf targets: hands and feet, in the internal frame.
  EXPECT_TRUE(r.leaf_targets[PoseSequence::at(0, kLeftWrist)].isApprox(Vec3(0.9, 0.4, -2.5)));
  EXPECT_TRUE(r.leaf_targets[PoseSequence::at(0, kLeftAnkle)].isApprox(Vec3(0.1, -0.95, -2.4)));
  EXPECT_FALSE(r.leaf_targets[PoseSequence::at(0, kHead)].allFinite());
  // Raw points are kept as read.
  EXPECT_TRUE(r.points[0].camera_m.isApprox(Vec3(-0.2, 0.4, 2.5)));
  EXPECT_FLOAT_EQ(r.points[5].c, 0.75f);
}

TEST(Msr, FixtureTPoseHasIdentityRotationsAndLeavesFollowTheirTargets) {
  const MsrRecording r = read_msr(fixture_path(), shipped_mapping());
  const PoseSequence& s = r.sequence;
  for (int j = 0; j < kJointCount; ++j) {
    if (j == kLeftAnkle || j == kRightAnkle) continue;
    EXPECT_LT(rot_angle(s, 0, j), 1e-9) << kJointNames[idx(j)];
  }
  // The ankle turns its -y axis towards the foot (10 cm forward, 5 cm down).
  const Vec3 axis = s.rotation[PoseSequence::at(0, kLeftAnkle)] * canonical_axis(kLeftAnkle);
  EXPECT_LT(angle_between(axis, Vec3(0, -0.05, 0.1)), 1e-9);
  // Frame 2: the right hand is not tracked (and moved up): the wrist keeps the elbow's rotation.
  EXPECT_FALSE(r.leaf_targets[PoseSequence::at(1, kRightWrist)].allFinite());
  EXPECT_LT(rotation_angle_between(s.rotation[PoseSequence::at(1, kRightWrist)], s.rotation[PoseSequence::at(1, kRightElbow)]), 1e-12);
}

TEST(Msr, FixtureConfidenceSemantics) {
  const MsrRecording r = read_msr(fixture_path(), shipped_mapping());
  const PoseSequence& s = r.sequence;
  // Frame 1: structural zeros (shoulder centre, spine, hip centre, feet) are not occlusions.
  for (int j = 0; j < kJointCount; ++j) EXPECT_GT(conf(s, 0, j), 0.0f) << kJointNames[idx(j)];
  EXPECT_FLOAT_EQ(conf(s, 0, kWaist), 1.0f);
  EXPECT_FLOAT_EQ(conf(s, 0, kCollar), 1.0f);
  EXPECT_FLOAT_EQ(conf(s, 0, kRightHip), 0.75f);  // the README's left_hip, c = 0.75
  EXPECT_FLOAT_EQ(conf(s, 0, kLeftHip), 1.0f);
  // Frame 2: the README's right_elbow and the head are untracked.
  std::vector<int> occluded;
  for (int j = 0; j < kJointCount; ++j)
    if (conf(s, 1, j) == 0.0f) occluded.push_back(j);
  EXPECT_EQ(occluded, (std::vector<int>{kNeck, kHead, kLeftElbow}));
  // Frame 3: no skeleton, every joint occluded.
  EXPECT_EQ(r.no_skeleton, (std::vector<char>{0, 0, 1}));
  EXPECT_EQ(r.no_skeleton_frames, 1);
  for (int j = 0; j < kJointCount; ++j) EXPECT_EQ(conf(s, 2, j), 0.0f);
}

TEST(Msr, NoSkeletonNeedsEveryLineAtZero) {
  // Only the structural points are nonzero: still a skeleton (the structural c are ignored for
  // occlusion, but they are not all zero, so the frame is not "no skeleton").
  std::string text;
  for (int k = 0; k < kMsrPointCount; ++k) text += k == 2 ? "0 0 2 0.5\n" : "0 0 2 0\n";
  const MsrRecording r = parse_msr(text, "a.txt", shipped_mapping());
  EXPECT_EQ(r.no_skeleton_frames, 0);
  EXPECT_FLOAT_EQ(conf(r.sequence, 0, kCollar), 1.0f);
  EXPECT_EQ(conf(r.sequence, 0, kLeftShoulder), 0.0f);
}

TEST(Msr, ErrorsAreLocated) {
  EXPECT_EQ(msr_error(""), "a.txt:1:1: error: empty file, expected 20 lines 'x y z c' per frame");
  EXPECT_EQ(msr_error("\n\n  \n"), "a.txt:1:1: error: empty file, expected 20 lines 'x y z c' per frame");
  std::string binary = frames_text(1);
  binary += std::string("0 0 1 \0 1\n", 10);
  EXPECT_EQ(msr_error(binary), "a.txt:21:7: error: binary data (byte 0x00), expected a text file");
  EXPECT_EQ(msr_error(frames_text(1).substr(0, frames_text(1).size() - 14)),
            "a.txt:19:1: error: the file ends in the middle of frame 1 (this is its line 19 of 20): 19 lines, expected a "
            "multiple of 20 (one line per point, 20 points per frame)");
  EXPECT_EQ(msr_error(frames_text(2) + "1 2 3 1\n"),
            "a.txt:41:1: error: the file ends in the middle of frame 3 (this is its line 1 of 20): 41 lines, expected a "
            "multiple of 20 (one line per point, 20 points per frame)");
  EXPECT_EQ(msr_error(frames_text(1) + "0.1 abc 2.5 1\n" + frames_text(1)),
            "a.txt:21:5: error: right_shoulder (line 1 of its frame) y: 'abc' is not a number, expected a finite number");
  EXPECT_EQ(msr_error(frames_text(1) + "0.1 0.2 nan 1\n"),
            "a.txt:21:9: error: right_shoulder (line 1 of its frame) z: 'nan' is not finite, expected a finite number");
  EXPECT_EQ(msr_error("0.1 0.2 2.5 1\n-inf 0.2 2.5 1\n"),
            "a.txt:2:1: error: left_shoulder (line 2 of its frame) x: '-inf' is not finite, expected a finite number");
  EXPECT_EQ(msr_error("0.1 0.2 2.5 1\n0.1 0.2 2.5 1\n0.1 0.2 2.5\n"),
            "a.txt:3:12: error: shoulder_centre (line 3 of its frame) c: missing value, expected 4 numbers 'x y z c' on the line, found 3");
  EXPECT_EQ(msr_error("0.1 0.2 2.5 1 7\n"),
            "a.txt:1:15: error: unexpected '7', expected 4 numbers 'x y z c' on the line");
  EXPECT_EQ(msr_error("0.1 0.2 2.5 1.5\n"),
            "a.txt:1:13: error: right_shoulder (line 1 of its frame) c = 1.5, expected a confidence in [0, 1]");
  EXPECT_EQ(msr_error("0.1 0.2 2.5 -0.1\n"),
            "a.txt:1:13: error: right_shoulder (line 1 of its frame) c = -0.1, expected a confidence in [0, 1]");
  EXPECT_EQ(msr_error("0.1 0.2 2.5 1\n\n" + frames_text(1)),
            "a.txt:2:1: error: empty line, expected 'x y z c' (point 2 of 20 of frame 1)");
  // Trailing blank lines and CRLF line ends are fine.
  EXPECT_EQ(msr_error(frames_text(1) + "\n\n"), "no error");
  EXPECT_EQ(msr_error(frames_text(1, "0.1 0.2 2.5 1\r")), "no error");
  try {
    read_msr("/nonexistent/a01_s01_e01_skeleton3D.txt", shipped_mapping());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/a01_s01_e01_skeleton3D.txt: error: cannot open file for reading");
  }
}

TEST(Msr, FileNamePattern) {
  EXPECT_TRUE(is_msr_file_name("/x/a01_s02_e03_skeleton3D.txt"));
  EXPECT_FALSE(is_msr_file_name("/x/files_used_in_cvpr12_paper.txt"));
  EXPECT_FALSE(is_msr_file_name("_skeleton3D.txt"));
  // The subject of aAA_sSS_eEE (evaluate --msr-subjects), or -1.
  EXPECT_EQ(msr_subject_of("/x/a01_s02_e03_skeleton3D.txt"), 2);
  EXPECT_EQ(msr_subject_of("a20_s10_e01_skeleton3D.txt"), 10);
  EXPECT_EQ(msr_subject_of("a20_s00_e01_skeleton3D.txt"), -1);
  EXPECT_EQ(msr_subject_of("a20_sx0_e01_skeleton3D.txt"), -1);
  EXPECT_EQ(msr_subject_of("b20_s10_e01_skeleton3D.txt"), -1);
  EXPECT_EQ(msr_subject_of("a20_s10_e1_skeleton3D.txt"), -1);
  EXPECT_EQ(msr_subject_of("a20_s10_e01_skeleton.txt"), -1);
}

// ---- The real dataset ------------------------------------------------------------------------

TEST(MsrReal, EveryFileParsesAndTheFrameCountMatchesTheReadme) {
  POSEMEND_REQUIRE_SHARED(dir, "data/kinect/msr-action3d");
  const RealData& d = real_data(dir);
  EXPECT_GE(d.files.size(), 560u);
  EXPECT_LE(d.files.size(), 570u);
  long frames = 0, none = 0;
  for (const auto& r : d.recordings) {
    frames += r.sequence.frames;
    none += r.no_skeleton_frames;
  }
  EXPECT_EQ(frames, 23478);  // README: 23,478 frames
  EXPECT_EQ(none, 1113);     // README: 1,113 frames with c = 0 on all 20 lines
}

TEST(MsrReal, BoneLengthsAreSymmetricLeftRight) {
  POSEMEND_REQUIRE_SHARED(dir, "data/kinect/msr-action3d");
  const RealData& d = real_data(dir);
  const std::pair<int, int> pairs[] = {{kLeftShoulder, kRightShoulder}, {kLeftElbow, kRightElbow}, {kLeftWrist, kRightWrist},
                                       {kLeftHip, kRightHip},           {kLeftKnee, kRightKnee},   {kLeftAnkle, kRightAnkle}};
  for (const auto& [l, r] : pairs) {
    std::vector<double> left, right;
    for (const auto& rec : d.recordings)
      for (int f = 0; f < rec.sequence.frames; ++f) {
        const auto len = bone_lengths(rec.sequence, f);
        if (tracked(rec, f, {l, kJointParent[idx(l)]})) left.push_back(len[idx(l)]);
        if (tracked(rec, f, {r, kJointParent[idx(r)]})) right.push_back(len[idx(r)]);
      }
    const double ml = median(left), mr = median(right);
    EXPECT_NEAR(ml / mr, 1.0, 0.10) << kJointNames[idx(l)] << " " << ml << " m vs " << mr << " m";
    RecordProperty(std::string(kJointNames[idx(l)]) + "_over_right_median", std::to_string(ml / mr));
  }
  // And they agree with the README's medians (shoulder-elbow 0.273 m, knee-ankle 0.422 m).
  std::vector<double> upper_arm, shin;
  for (const auto& rec : d.recordings)
    for (int f = 0; f < rec.sequence.frames; ++f) {
      const auto len = bone_lengths(rec.sequence, f);
      if (tracked(rec, f, {kLeftShoulder, kLeftElbow})) upper_arm.push_back(len[kLeftElbow]);
      if (tracked(rec, f, {kLeftKnee, kLeftAnkle})) shin.push_back(len[kLeftAnkle]);
    }
  EXPECT_NEAR(median(upper_arm), 0.273, 0.03);
  EXPECT_NEAR(median(shin), 0.422, 0.04);
}

// The subject's left, from the geometry: y up, forward = the way the feet point from the
// ankles, left = up x forward (right-handed). The Kinect17 left shoulder must lie on that side.
TEST(MsrReal, LeftShoulderIsOnTheSubjectsLeft) {
  POSEMEND_REQUIRE_SHARED(dir, "data/kinect/msr-action3d");
  const RealData& d = real_data(dir);
  long agree = 0, total = 0, facing_plus_z = 0;
  for (const auto& rec : d.recordings)
    for (int f = 0; f < rec.sequence.frames; ++f) {
      if (!tracked(rec, f, {kLeftShoulder, kRightShoulder, kLeftAnkle, kRightAnkle})) continue;
      const Vec3 fwd = rec.leaf_targets[PoseSequence::at(f, kLeftAnkle)] - pos(rec.sequence, f, kLeftAnkle) +
                       rec.leaf_targets[PoseSequence::at(f, kRightAnkle)] - pos(rec.sequence, f, kRightAnkle);
      const Vec3 forward(fwd.x(), 0, fwd.z());
      const Vec3 left = Vec3::UnitY().cross(forward);
      ++total;
      agree += (pos(rec.sequence, f, kLeftShoulder) - pos(rec.sequence, f, kRightShoulder)).dot(left) > 0 ? 1 : 0;
      facing_plus_z += forward.z() > 0 ? 1 : 0;
    }
  ASSERT_GT(total, 10000);
  RecordProperty("left_shoulder_on_left", std::to_string(agree) + " of " + std::to_string(total));
  RecordProperty("facing_plus_z", std::to_string(facing_plus_z) + " of " + std::to_string(total));
  EXPECT_GE(static_cast<double>(agree) / static_cast<double>(total), 0.95) << agree << " of " << total;
  // And the half turn makes subjects who face the camera face +z in the internal frame.
  EXPECT_GE(static_cast<double>(facing_plus_z) / static_cast<double>(total), 0.95) << facing_plus_z << " of " << total;
}

// The motion cue that fixes handedness (mocap/msr.h): single-arm actions (a01-a09) were
// performed with the right arm, so the Kinect17 right wrist must travel farther.
TEST(MsrReal, SingleArmActionsMoveTheRightWrist) {
  POSEMEND_REQUIRE_SHARED(dir, "data/kinect/msr-action3d");
  const RealData& d = real_data(dir);
  int right_more = 0, files = 0;
  for (std::size_t i = 0; i < d.files.size(); ++i) {
    const std::string name = std::filesystem::path(d.files[i]).filename().string();
    const int action = std::stoi(name.substr(1, 2));
    if (action < 1 || action > 9) continue;
    const PoseSequence& s = d.recordings[i].sequence;
    double path_l = 0, path_r = 0;
    for (int f = 1; f < s.frames; ++f) {
      if (d.recordings[i].no_skeleton[idx(f)] || d.recordings[i].no_skeleton[idx(f - 1)]) continue;
      path_l += (pos(s, f, kLeftWrist) - pos(s, f - 1, kLeftWrist)).norm();
      path_r += (pos(s, f, kRightWrist) - pos(s, f - 1, kRightWrist)).norm();
    }
    ++files;
    right_more += path_r > path_l ? 1 : 0;
  }
  ASSERT_GT(files, 200);
  RecordProperty("right_wrist_travels_farther", std::to_string(right_more) + " of " + std::to_string(files));
  EXPECT_GE(static_cast<double>(right_more) / files, 0.95) << right_more << " of " << files;
}

TEST(MsrReal, RotationsTurnTheCanonicalAxisOntoTheBone) {
  POSEMEND_REQUIRE_SHARED(dir, "data/kinect/msr-action3d");
  const RealData& d = real_data(dir);
  long checked = 0;
  double worst = 0;
  for (const auto& rec : d.recordings) {
    const PoseSequence& s = rec.sequence;
    for (int f = 0; f < s.frames; ++f) {
      if (rec.no_skeleton[idx(f)]) continue;
      for (int j = 1; j < kJointCount; ++j) {
        const int child = kJointChild[idx(j)];
        Vec3 target;
        if (child >= 0) target = pos(s, f, child);
        else target = rec.leaf_targets[PoseSequence::at(f, j)];  // wrists, ankles: hand, foot
        const Vec3 bone = target - pos(s, f, j);
        if (!bone.allFinite() || bone.norm() < 1e-6) continue;
        const Vec3 axis = s.rotation[PoseSequence::at(f, j)] * canonical_axis(j);
        worst = std::max(worst, angle_between(axis, bone));
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 200000);
  EXPECT_LT(worst, 1e-6);
}

// ---- posemend inspect ------------------------------------------------------------------------

TEST(MsrInspect, FixtureHistogramAndJson) {
  const std::string dir = test::temp_dir("inspect");
  const std::string json = dir + "/out.json";
  std::string out;
  const int rc = test::run_command(test::posemend_binary() + " inspect " + fixture_path() + " --json " + json, &out);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("frames           3: 2 with a skeleton, 1 without (counted apart, 33.33%)"), std::string::npos) << out;
  EXPECT_NE(out.find("         0         1   50.00%"), std::string::npos) << out;
  EXPECT_NE(out.find("         3         1   50.00%"), std::string::npos) << out;
  EXPECT_NE(out.find("with occlusion   1 of 2 frames (50.00%), 1 to 3 occluded joints per pose"), std::string::npos) << out;
  EXPECT_NE(out.find("  head             50.00%  (1)"), std::string::npos) << out;
  const std::string j = read_text_file(json);
  EXPECT_NE(j.find("\"occluded_joints_histogram\": [1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]"), std::string::npos) << j;
  EXPECT_NE(j.find("\"frames_without_skeleton\": 1,"), std::string::npos) << j;
  EXPECT_NE(j.find("\"share_with_occlusion\": 0.500000,"), std::string::npos) << j;
  EXPECT_NE(j.find("\"left_elbow\": 0.500000"), std::string::npos) << j;
  std::filesystem::remove_all(dir);
}

TEST(MsrInspect, ReadsKinect17CsvAndFolders) {
  const std::string dir = test::temp_dir("inspect-csv");
  PoseSequence s;
  s.name = "x";
  s.fps = 30;
  s.resize(4);
  s.confidence[PoseSequence::at(1, kLeftWrist)] = 0;
  s.confidence[PoseSequence::at(1, kRightWrist)] = 0;
  for (int j = 0; j < kJointCount; ++j) s.confidence[PoseSequence::at(3, j)] = 0;  // no skeleton
  write_pose_csv(s, dir + "/x.csv", Convention::kNative);
  std::filesystem::copy_file(fixture_path(), dir + "/a00_s00_e00_skeleton3D.txt");
  std::ofstream(dir + "/notes.txt") << "not a skeleton file\n";  // ignored in a folder
  std::string out;
  ASSERT_EQ(test::run_command(test::posemend_binary() + " inspect " + dir + "/x.csv", &out), 0) << out;
  EXPECT_NE(out.find("frames           4: 3 with a skeleton, 1 without"), std::string::npos) << out;
  EXPECT_NE(out.find("         2         1   33.33%"), std::string::npos) << out;
  ASSERT_EQ(test::run_command(test::posemend_binary() + " inspect " + dir, &out), 0) << out;
  EXPECT_NE(out.find("(1 MSR file, 1 CSV file)"), std::string::npos) << out;
  EXPECT_NE(out.find("frames           7: 5 with a skeleton, 2 without"), std::string::npos) << out;
  EXPECT_NE(out.find("inspect: 2/2 files"), std::string::npos) << out;  // progress on stderr
  std::filesystem::remove_all(dir);
}

TEST(MsrInspect, BadInputFailsClearly) {
  const std::string dir = test::temp_dir("inspect-bad");
  std::ofstream(dir + "/a01_s01_e01_skeleton3D.txt") << "0.1 0.2 2.5 1\n";
  std::string out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " inspect " + dir + "/a01_s01_e01_skeleton3D.txt", &out), 1);
  EXPECT_NE(out.find("a01_s01_e01_skeleton3D.txt:1:1: error: the file ends in the middle of frame 1"), std::string::npos) << out;
  // In a folder the good files are still counted, but the exit status is 1 and no JSON is written.
  std::filesystem::copy_file(fixture_path(), dir + "/a00_s00_e00_skeleton3D.txt");
  EXPECT_EQ(test::run_command(test::posemend_binary() + " inspect " + dir + " --json " + dir + "/o.json", &out), 1);
  EXPECT_NE(out.find("1 of 2 files could not be read; no JSON written"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.json"));
  const std::string empty = dir + "/empty";
  std::filesystem::create_directories(empty);
  EXPECT_EQ(test::run_command(test::posemend_binary() + " inspect " + empty, &out), 1);
  EXPECT_NE(out.find("error: no MSR skeleton files (*_skeleton3D.txt) or Kinect17 CSVs (*.csv) in this folder"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " inspect " + dir + "/missing.txt", &out), 1);
  EXPECT_NE(out.find("missing.txt: error: no such file or folder"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " inspect", &out), 2);
  EXPECT_EQ(test::run_command(test::posemend_binary() + " inspect " + fixture_path() + " --mapping " + dir + "/nope.tsv", &out), 1);
  EXPECT_NE(out.find("nope.tsv: error: cannot open file for reading"), std::string::npos) << out;
  std::filesystem::remove_all(dir);
}

TEST(MsrInspect, RealFilePrintsTheHistogram) {
  POSEMEND_REQUIRE_SHARED(file, "data/kinect/msr-action3d/a01_s01_e01_skeleton3D.txt");
  std::string out;
  ASSERT_EQ(test::run_command(test::posemend_binary() + " inspect " + file, &out), 0) << out;
  EXPECT_NE(out.find("occluded Kinect17 joints per frame (frames with a skeleton):"), std::string::npos) << out;
  EXPECT_NE(out.find("  occluded    frames    share"), std::string::npos) << out;
  EXPECT_NE(out.find("with occlusion "), std::string::npos) << out;
}

}  // namespace test_msr
