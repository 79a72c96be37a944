// Sensor layouts as data (configs/skeletons/*.tsv through mocap/point_mapping.h), the generic
// point-row reader (mocap/point_rows.h), OpenPose and Azure Kinect JSON (infer/sensor_json.h),
// format detection (mocap/motion_source.h) and the way back into a sensor's camera frame. The
// fixtures in tests/data/sensors are one T-pose in each layout's published joint order, units and
// camera frame (make_fixtures.py there says how they were written).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/json_config.h"
#include "core/text.h"
#include "infer/pose_json.h"
#include "infer/sensor_json.h"
#include "mocap/motion_source.h"
#include "mocap/msr.h"
#include "mocap/point_mapping.h"
#include "mocap/point_rows.h"
#include "support/test_support.h"

namespace test_sensors {

using namespace posemend;

namespace {

std::size_t u(int i) { return static_cast<std::size_t>(i); }

std::string fixture(const std::string& name) { return test::test_data("sensors/" + name); }

MotionSourceOptions options(const std::string& layout = "") {
  MotionSourceOptions o;
  o.mapping_dir = test::source_dir() + "/configs/skeletons";
  o.layout = layout;
  return o;
}

PointMapping layout(const std::string& name) { return read_layout_mapping(name, options()); }

Vec3 pos(const PoseSequence& s, int f, int j) { return s.position_m[PoseSequence::at(f, j)]; }
float conf(const PoseSequence& s, int f, int j) { return s.confidence[PoseSequence::at(f, j)]; }

double angle_of(const Quat& q) { return Eigen::AngleAxisd(q.normalized()).angle(); }

std::string error_of(const std::function<void()>& f) { return test::input_error_of(f); }

// The T-pose of the fixtures in the internal frame, 2.5 m in front of the sensor: the subject
// faces it (-z from the subject to the sensor... the subject faces +z, the sensor at z = 0 behind
// the camera's image plane), left on +x.
// `feet`: the layout has foot points (the ankles turn towards them; else they keep the knees'
// rotation); `skip`: joints whose rotation an occluded child's position spoils.
void expect_tpose(const PoseSequence& s, int f, double shift_x, const Vec3& origin, bool feet = true,
                  const std::vector<int>& skip = {}) {
  const Vec3 o = origin + Vec3(shift_x, 0, 0);
  EXPECT_LT((pos(s, f, kLeftShoulder) - (o + Vec3(0.2, 0.5, 0))).norm(), 1e-9) << "frame " << f;
  EXPECT_LT((pos(s, f, kRightShoulder) - (o + Vec3(-0.2, 0.5, 0))).norm(), 1e-9);
  EXPECT_LT((pos(s, f, kLeftWrist) - (o + Vec3(0.7, 0.5, 0))).norm(), 1e-9);
  EXPECT_LT((pos(s, f, kRightKnee) - (o + Vec3(-0.1, -0.5, 0))).norm(), 1e-9);
  EXPECT_LT((pos(s, f, kLeftAnkle) - (o + Vec3(0.1, -0.9, 0))).norm(), 1e-9);
  // Every bone on its canonical axis: identity rotations, but for the ankles, whose feet point
  // forward (+z) and down.
  for (int j = 0; j < kJointCount; ++j) {
    if ((feet && (j == kLeftAnkle || j == kRightAnkle)) || std::find(skip.begin(), skip.end(), j) != skip.end()) continue;
    EXPECT_LT(angle_of(s.rotation[PoseSequence::at(f, j)]), 1e-9) << kJointNames[u(j)] << " frame " << f;
  }
  if (!feet) return;
  const Vec3 foot = s.rotation[PoseSequence::at(f, kLeftAnkle)] * canonical_axis(kLeftAnkle);
  EXPECT_GT(foot.z(), 0.5);
  EXPECT_LT(foot.y(), 0);
}

void expect_occluded_only(const PoseSequence& s, int f, std::vector<int> occluded) {
  for (int j = 0; j < kJointCount; ++j) {
    const bool want = std::find(occluded.begin(), occluded.end(), j) != occluded.end();
    if (want) EXPECT_EQ(conf(s, f, j), 0.0f) << kJointNames[u(j)] << " frame " << f;
    else EXPECT_GT(conf(s, f, j), 0.0f) << kJointNames[u(j)] << " frame " << f;
  }
}

const Vec3 kAtSensor(0, 0, -2.5);  // the pelvis of the fixtures, internal frame

}  // namespace

// ---- The shipped layouts ---------------------------------------------------------------------

TEST(SensorLayouts, EveryShippedLayoutParsesWithItsPublishedPointCount) {
  const std::vector<std::pair<std::string, int>> counts = {{"kinect-v1", 20}, {"kinect-v2", 25},      {"azure-kinect", 32},
                                                           {"nuitrack", 25},  {"mediapipe-pose", 33}, {"openpose-body25", 25},
                                                           {"msr-action3d", 20}};
  for (const auto& [name, n] : counts) {
    const PointMapping m = layout(name);
    EXPECT_EQ(m.point_count(), n) << name;
    EXPECT_EQ(m.source, name);
  }
  // Spot checks of the published orders (../shared/docs/JOINTS.md, MediaPipe's PoseLandmark,
  // OpenPose's BODY_25).
  EXPECT_EQ(layout("kinect-v2").point_index("SpineShoulder"), 20);
  EXPECT_EQ(layout("azure-kinect").point_index("HEAD"), 26);
  EXPECT_EQ(layout("nuitrack").point_index("LEFT_COLLAR"), 5);
  EXPECT_EQ(layout("mediapipe-pose").point_index("left_hip"), 23);
  EXPECT_EQ(layout("openpose-body25").point_index("MidHip"), 8);
  EXPECT_EQ(layout("kinect-v1").point_index("FootRight"), 19);
  // Proper rotations but for Nuitrack's (assumed) left-handed frame.
  for (const char* name : {"kinect-v1", "kinect-v2", "azure-kinect", "mediapipe-pose", "openpose-body25", "msr-action3d"})
    EXPECT_DOUBLE_EQ(layout(name).camera_to_internal.determinant(), 1.0) << name;
  EXPECT_DOUBLE_EQ(layout("nuitrack").camera_to_internal.determinant(), -1.0);
}

TEST(SensorLayouts, UnknownLayoutListsTheKnownOnes) {
  EXPECT_EQ(error_of([] { layout("kinect-v3"); }),
            "--layout: error: unknown layout 'kinect-v3', expected one of kinect-v1, kinect-v2, azure-kinect, nuitrack, "
            "mediapipe-pose, openpose-body25, msr-action3d");
  EXPECT_EQ(error_of([] { layout(""); }),
            "--layout: error: sensor point rows need a layout, expected --layout NAME (kinect-v1, kinect-v2, azure-kinect, "
            "nuitrack, mediapipe-pose, openpose-body25, msr-action3d) or --mapping FILE");
}

TEST(SensorLayouts, MappingStatementErrorsAreLocated) {
  const std::string body =
      "waist - a 0 a\ntorso waist a 0 a\ncollar torso a 0 a\nneck collar a 0 a\nhead neck a 0 a\n"
      "left_shoulder collar a 0 a\nleft_elbow left_shoulder a 0 a\nleft_wrist left_elbow a 0 a\n"
      "right_shoulder collar a 0 a\nright_elbow right_shoulder a 0 a\nright_wrist right_elbow a 0 a\n"
      "left_hip waist a 0 a\nleft_knee left_hip a 0 a\nleft_ankle left_knee a 0 a\nright_hip waist a 0 a\n"
      "right_knee right_hip a 0 a\nright_ankle right_knee a 0 a\n";
  auto err = [&](const std::string& head) { return error_of([&] { parse_point_mapping(head + body, "m.tsv"); }); };
  EXPECT_EQ(err("points a b\naxes +x +y +z\n"), "no error");
  EXPECT_EQ(err("axes +x +y +z\n"),
            "m.tsv:2:9: error: no 'points' line before the first use of a point, expected 'points NAME...' listing the layout's points");
  EXPECT_EQ(err("points a a\naxes +x +y +z\n"), "m.tsv:1:10: error: point 'a' listed twice");
  EXPECT_EQ(err("points a\nmidpoint m a z\naxes +x +y +z\n"),
            "m.tsv:2:14: error: unknown point 'z', expected a name from the mapping's 'points' lines");
  EXPECT_EQ(err("points a\nmidpoint a a a\naxes +x +y +z\n"), "m.tsv:2:10: error: point 'a' already exists, expected a new name");
  EXPECT_EQ(err("points a\nunits 1000\naxes +x +y +z\n"),
            "m.tsv:2:7: error: metres per unit 1000 is not plausible (expected 1e-05 to 100 m)");
  EXPECT_EQ(err("points a\nconfidence 3 2\naxes +x +y +z\n"),
            "m.tsv:2:15: error: confidence tracked_from is above max, expected 'confidence FROM MAX' with FROM <= MAX");
  EXPECT_EQ(err("points a\nstructural b\naxes +x +y +z\n"),
            "m.tsv:2:12: error: unknown point 'b', expected a name from the mapping's 'points' lines");
  EXPECT_EQ(error_of([&] { parse_point_mapping("points a\naxes +x +y +z\n" + body + "points b\n", "m.tsv"); }),
            "m.tsv:20:1: error: 'points' after a line that names points, expected every 'points' line first");
}

// ---- The fixtures, one per layout --------------------------------------------------------------

TEST(SensorRows, KinectV2JointPerLineWithTrackingState) {
  const LoadedMotion m = load_motion({fixture("kinect_v2.txt")}, options("kinect-v2"));
  EXPECT_EQ(m.format, MotionFormat::kRows);
  const PoseSequence& s = m.sequence;
  ASSERT_EQ(s.frames, 3);
  EXPECT_DOUBLE_EQ(s.fps, 30.0);
  expect_tpose(s, 0, 0, kAtSensor);
  expect_tpose(s, 1, 0.1, kAtSensor);
  expect_occluded_only(s, 0, {});
  expect_occluded_only(s, 1, {kLeftElbow});  // Inferred is occluded
  for (int j = 0; j < kJointCount; ++j) EXPECT_EQ(conf(s, 2, j), 0.0f);  // NotTracked everywhere: no body
  EXPECT_FLOAT_EQ(conf(s, 0, kHead), 1.0f);
}

TEST(SensorRows, NuitrackFramePerLineCommaSeparatedMillimetres) {
  const LoadedMotion m = load_motion({fixture("nuitrack.csv")}, options("nuitrack"));
  const PoseSequence& s = m.sequence;
  ASSERT_EQ(s.frames, 2);
  expect_tpose(s, 0, 0, kAtSensor, false);  // Nuitrack tracks no feet
  expect_tpose(s, 1, 0.1, kAtSensor, false);
  EXPECT_FLOAT_EQ(conf(s, 0, kLeftKnee), 0.9f);
  expect_occluded_only(s, 1, {kLeftKnee});
}

TEST(SensorRows, MediaPipeWorldLandmarksWithDerivedSpine) {
  const LoadedMotion m = load_motion({fixture("mediapipe_pose.txt")}, options("mediapipe-pose"));
  const PoseSequence& s = m.sequence;
  ASSERT_EQ(s.frames, 2);
  // World landmarks: the origin between the hips (the fixture's hips are 5 cm below its pelvis).
  expect_tpose(s, 0, 0, Vec3(0, 0.05, 0));
  EXPECT_LT(pos(s, 0, kWaist).norm(), 1e-9);
  EXPECT_LT((pos(s, 0, kTorso) - Vec3(0, 0.275, 0)).norm(), 1e-9);  // halfway hips-shoulders
  EXPECT_LT((pos(s, 0, kCollar) - Vec3(0, 0.55, 0)).norm(), 1e-9);
  EXPECT_LT((pos(s, 0, kHead) - Vec3(0, 0.8, 0)).norm(), 1e-9);     // between the ears
  EXPECT_LT((pos(s, 0, kNeck) - Vec3(0, 0.675, 0)).norm(), 1e-9);
  EXPECT_FLOAT_EQ(conf(s, 0, kLeftWrist), 0.99f);
  expect_occluded_only(s, 1, {kLeftWrist});  // visibility 0.2 < 0.5
}

TEST(SensorJson, AzureKinectOfflineProcessorOutput) {
  const LoadedMotion m = load_any_motion({fixture("azure_kinect.json")}, options());
  EXPECT_EQ(m.format, MotionFormat::kAzureKinectJson);
  const PoseSequence& s = m.sequence;
  ASSERT_EQ(s.frames, 3);
  EXPECT_NEAR(s.fps, 1e6 / 33333, 1e-9);  // from the timestamps
  expect_tpose(s, 0, 0, kAtSensor);
  expect_tpose(s, 1, 0.1, kAtSensor);     // body 1; body 2, a metre away, is not read
  expect_occluded_only(s, 0, {});
  EXPECT_FLOAT_EQ(conf(s, 0, kHead), 1.0f);
  for (int j = 0; j < kJointCount; ++j) EXPECT_EQ(conf(s, 2, j), 0.0f);  // no body
}

TEST(SensorJson, OpenPoseFolderOfFrames) {
  const LoadedMotion m = load_any_motion({fixture("openpose")}, options());
  EXPECT_EQ(m.format, MotionFormat::kOpenPoseJson);
  const PoseSequence& s = m.sequence;
  ASSERT_EQ(s.frames, 3);
  expect_tpose(s, 0, 0, kAtSensor);
  // Frame 2's left elbow was not reconstructed (0, 0, 0): the shoulder, and the elbow and wrist
  // (which has no hand point and takes the elbow's), point elsewhere.
  expect_tpose(s, 1, 0.1, kAtSensor, true, {kLeftShoulder, kLeftElbow, kLeftWrist});
  EXPECT_LT((pos(s, 0, kCollar) - (kAtSensor + Vec3(0, 0.5, 0))).norm(), 1e-9);   // BODY_25's Neck
  EXPECT_LT((pos(s, 0, kNeck) - (kAtSensor + Vec3(0, 0.625, 0))).norm(), 1e-9);   // towards the ears' midpoint
  expect_occluded_only(s, 1, {kLeftElbow});
  for (int j = 0; j < kJointCount; ++j) EXPECT_EQ(conf(s, 2, j), 0.0f);  // no people
  // One frame's file alone is a recording of one frame.
  EXPECT_EQ(load_any_motion({fixture("openpose/tpose_000000000000_keypoints.json")}, options()).sequence.frames, 1);
}

// ---- Back into the sensor's frame ------------------------------------------------------------

TEST(SensorFrames, CameraFrameRoundTripsForEveryLayout) {
  struct Case {
    std::string file, layout;
  };
  for (const Case& c : std::vector<Case>{{"kinect_v2.txt", "kinect-v2"}, {"nuitrack.csv", "nuitrack"},
                                         {"mediapipe_pose.txt", "mediapipe-pose"}}) {
    const PointMapping m = layout(c.layout);
    const SensorPoints raw = read_point_rows(fixture(c.file), m);
    const PoseSequence s = map_sensor_points(raw, m, "x", 30);
    const PoseSequence cam = to_camera_frame(s, m);
    // Joints read straight from one sensor point come back at that point (in metres).
    for (int f = 0; f < s.frames; ++f)
      for (int j = 0; j < kJointCount; ++j) {
        const MsrJointSource& js = m.joints[u(j)];
        if (js.t != 0 || js.point_a >= m.point_count()) continue;
        const Vec3 want = raw.camera[u(f) * u(m.point_count()) + u(js.point_a)] * m.metres_per_unit;
        EXPECT_LT((cam.position_m[PoseSequence::at(f, j)] - want).norm(), 1e-9) << c.layout << " " << kJointNames[u(j)];
      }
    // And the camera frame reads back into the internal one exactly.
    const PoseSequence back = from_camera_frame(cam, m);
    for (std::size_t i = 0; i < s.position_m.size(); ++i) {
      EXPECT_LT((back.position_m[i] - s.position_m[i]).norm(), 1e-9) << c.layout;
      EXPECT_LT(rotation_angle_between(back.rotation[i], s.rotation[i]), 1e-9) << c.layout;
    }
    // In the camera frame a rotation still turns the joint's axis (mirrored with the frame, for
    // a left-handed sensor) onto its bone.
    const Mat3 D = Vec3(m.camera_to_internal.determinant() < 0 ? -1.0 : 1.0, 1, 1).asDiagonal();
    const Vec3 bone = pos(cam, 0, kLeftElbow) - pos(cam, 0, kLeftShoulder);
    const Vec3 axis = cam.rotation[PoseSequence::at(0, kLeftShoulder)] * (D * canonical_axis(kLeftShoulder));
    EXPECT_LT((axis - bone.normalized()).norm(), 1e-9) << c.layout;
  }
}

TEST(SensorFrames, CsvWithAFrameReadsBackIntoTheInternalFrame) {
  const std::string dir = test::temp_dir("sensor_frames");
  const LoadedMotion m = load_motion({fixture("kinect_v2.txt")}, options("kinect-v2"));
  write_pose_csv(to_camera_frame(m.sequence, *m.points), dir + "/k.csv", Convention::kNative, "kinect-v2");
  const LoadedMotion back = load_motion({dir + "/k.csv"}, options());
  EXPECT_EQ(back.format, MotionFormat::kCsv);
  ASSERT_NE(back.points, nullptr);
  EXPECT_EQ(back.points->source, "kinect-v2");
  for (std::size_t i = 0; i < m.sequence.position_m.size(); ++i)
    ASSERT_LT((back.sequence.position_m[i] - m.sequence.position_m[i]).norm(), 1e-6);
  // A frame no layout knows is refused at the comment line.
  std::string text = read_text_file(dir + "/k.csv");
  text.replace(text.find("frame=kinect-v2"), 15, "frame=kinect-v9");
  std::ofstream(dir + "/bad.csv") << text;
  EXPECT_EQ(error_of([&] { load_motion({dir + "/bad.csv"}, options()); }),
            dir + "/bad.csv:1:1: error: frame=kinect-v9: unknown layout 'kinect-v9', expected one of kinect-v1, kinect-v2, "
                  "azure-kinect, nuitrack, mediapipe-pose, openpose-body25, msr-action3d");
  std::filesystem::remove_all(dir);
}

// ---- Detection -----------------------------------------------------------------------------

TEST(SensorDetection, FormatsAreToldFromTheContent) {
  const std::string dir = test::temp_dir("sensor_detect");
  auto detect = [&](const std::vector<std::string>& paths, const MotionSourceOptions& o = options()) {
    return detect_motion_format(paths, o);
  };
  // Extensions say nothing here: every file is named .dat.
  auto copy = [&](const std::string& from, const std::string& name) {
    std::filesystem::copy_file(from, dir + "/" + name);
    return dir + "/" + name;
  };
  EXPECT_EQ(detect({copy(fixture("azure_kinect.json"), "a.dat")}), MotionFormat::kAzureKinectJson);
  EXPECT_EQ(detect({copy(fixture("openpose/tpose_000000000000_keypoints.json"), "o.dat")}), MotionFormat::kOpenPoseJson);
  EXPECT_EQ(detect({fixture("openpose")}), MotionFormat::kOpenPoseJson);
  EXPECT_EQ(detect({copy(test::test_data("msr/a00_s00_e00_skeleton3D.txt"), "m.dat")}), MotionFormat::kMsr);
  EXPECT_EQ(detect({copy(fixture("kinect_v2.txt"), "k.dat")}, options("kinect-v2")), MotionFormat::kRows);
  EXPECT_EQ(detect({copy(test::test_data("bvh/chain2.bvh"), "b.dat")}), MotionFormat::kBvh);
  EXPECT_EQ(detect({copy(test::test_data("asf/tiny.asf"), "s.dat"), "x.amc"}), MotionFormat::kAsf);
  std::ofstream(dir + "/c.dat") << "frame,joint,x,y,z,qx,qy,qz,qw,confidence\n";
  EXPECT_EQ(detect({dir + "/c.dat"}), MotionFormat::kCsv);
  // --input-format overrides; unknown names (parse_motion_format, which --input-format goes
  // through) and content list every format.
  MotionSourceOptions o = options();
  o.format = parse_motion_format("rows");
  EXPECT_EQ(detect({dir + "/c.dat"}, o), MotionFormat::kRows);
  EXPECT_NE(error_of([&] { parse_motion_format("kinect"); }).find("--input-format: error: unknown input format 'kinect', expected one of: asf (SKELETON.asf MOTION.amc"),
            std::string::npos);
  std::ofstream(dir + "/x.dat") << "hello\n";
  const std::string e = error_of([&] { detect({dir + "/x.dat"}); });
  EXPECT_EQ(e.rfind(dir + "/x.dat: error: cannot tell the format from the content, expected one of (or --input-format NAME):", 0), 0u) << e;
  for (std::size_t i = 0; i < kMotionFormatNames.names.size(); ++i)
    EXPECT_NE(e.find(std::string(kMotionFormatNames.names[i]) + " (" + std::string(kMotionFormatDescriptions[i]) + ")"), std::string::npos)
        << kMotionFormatNames.names[i];
  EXPECT_EQ(error_of([&] { detect({copy(fixture("kinect_v2.txt"), "k2.dat")}); }),
            dir + "/k2.dat: error: rows of 4 numbers, but in which layout? expected --layout NAME (kinect-v1, kinect-v2, "
                  "azure-kinect, nuitrack, mediapipe-pose, openpose-body25, msr-action3d) or --mapping FILE");
  std::filesystem::remove_all(dir);
}

// ---- One frame per line: what `stream --layout` reads (infer/pose_json.h) ---------------------

TEST(SensorStreamLines, APointsLineIsTheFrameTheRowsReaderMaps) {
  const PointMapping m = layout("kinect-v2");  // 25 points, tracking state 0..2
  std::string line;
  for (int k = 0; k < 25; ++k) line += strprintf("%s%.3f %.3f %.3f %d", k > 0 ? " " : "", 0.01 * k - 0.1, 0.9 + 0.02 * k, 2.5 - 0.01 * k, k == 7 ? 0 : 2);
  const StreamFrame f = parse_stream_points_line("body=7 " + line, {"stdin", 3, 0}, m);
  const PoseSequence want = map_sensor_points(parse_point_rows(line, "x", m), m, "x", 30.0);
  ASSERT_TRUE(f.body.has_value());
  EXPECT_EQ(*f.body, 7u);
  EXPECT_TRUE(f.has_rotations);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_LT((f.position_m[static_cast<std::size_t>(j)] - pos(want, 0, j)).norm(), 1e-12) << j;
    EXPECT_EQ(f.confidence[static_cast<std::size_t>(j)], conf(want, 0, j)) << j;
  }
  // Back to the camera frame: what from_camera_frame turns into the internal one again.
  StreamFrame c = f;
  stream_frame_to_camera(c, m);
  PoseSequence one;
  one.resize(1);
  std::copy(c.position_m.begin(), c.position_m.end(), one.position_m.begin());
  std::copy(c.rotation.begin(), c.rotation.end(), one.rotation.begin());
  const PoseSequence back = from_camera_frame(one, m);
  for (int j = 0; j < kJointCount; ++j) EXPECT_LT((pos(back, 0, j) - f.position_m[static_cast<std::size_t>(j)]).norm(), 1e-12) << j;
  EXPECT_EQ(error_of([&] { parse_stream_points_line("0.1 0.2 2.5 2", {"stdin", 3, 0}, m); }),
            "stdin:3:1: error: one point on the line, expected one frame per line (75 or 100 values for layout 'kinect-v2')");
  EXPECT_EQ(error_of([&] { parse_stream_points_line("body=1 " + line + " x", {"stdin", 4, 0}, m); }).rfind("stdin:4:", 0), 0u);
}

// ---- Malformed input: one defect per case, the message pinned -------------------------------

TEST(SensorRows, ErrorsAreLocated) {
  const PointMapping m = layout("kinect-v2");  // 25 points, confidence max 2
  auto err = [&](const std::string& text) { return error_of([&] { parse_point_rows(text, "k.txt", m); }); };
  std::string frame;
  for (int k = 0; k < 25; ++k) frame += "0.1 0.2 2.5 2\n";
  EXPECT_EQ(err(frame + frame), "no error");
  EXPECT_EQ(err(""), "k.txt:1:1: error: no data, expected rows of 'x y z [confidence]' for layout 'kinect-v2'");
  EXPECT_EQ(err("# only a comment\n"), "k.txt:2:1: error: no data, expected rows of 'x y z [confidence]' for layout 'kinect-v2'");
  EXPECT_EQ(err("1 2 3 4 5\n"),
            "k.txt:1:1: error: 5 values on the line, expected 3 or 4 (one point per line: x y z [confidence]) or 75 or 100 "
            "(one frame per line) for layout 'kinect-v2' (25 points)");
  EXPECT_EQ(err("0.1 0.2 2.5 2\n0.1 0.2 2.5\n"), "k.txt:2:1: error: 3 values on the line, expected 4 like line 1 (one point per line)");
  EXPECT_EQ(err("0.1 0.2 2.5 2\n0.1 abc 2.5 2\n"), "k.txt:2:5: error: value 2: 'abc' is not a number, expected a finite number");
  EXPECT_EQ(err("0.1 0.2 nan 2\n"), "k.txt:1:9: error: value 3: 'nan' is not finite, expected a finite number");
  EXPECT_EQ(err("0.1, 0.2,, 2.5, 2\n"), "k.txt:1:10: error: empty value before ',', expected a number");
  EXPECT_EQ(err("0.1, 0.2, 2.5, 2,\n"), "k.txt:1:18: error: empty value after ',', expected a number");
  EXPECT_EQ(err("0.1 0.2 2.5 3\n"),
            "k.txt:1:13: error: point 'SpineBase' confidence = 3, expected a value in [0, 2] (the layout's 'confidence' line)");
  EXPECT_EQ(err("0.1 0.2 2.5 2\n0.1 2e3 2.5 2\n"),
            "k.txt:2:5: error: point 'SpineMid' y (m) 2000 is not plausible (expected at most 1000 m in magnitude)");
  EXPECT_EQ(err(frame + "0.1 0.2 2.5 2\n"),
            "k.txt:26:1: error: the file ends in the middle of a frame: 26 points, expected a multiple of 25 (layout 'kinect-v2')");
  std::string binary = frame;
  binary += std::string("0 0 1 \0 1\n", 10);
  EXPECT_EQ(err(binary), "k.txt:26:7: error: binary data (byte 0x00), expected a text file");
  // Comma-separated, CRLF and a byte-order mark are fine; millimetres are checked in metres.
  std::string csv = "\xEF\xBB\xBF";
  for (int k = 0; k < 25; ++k) csv += "0.1,0.2,2.5\r\n";
  EXPECT_EQ(err(csv), "no error");
  const PointMapping az = layout("azure-kinect");
  std::string mm;
  for (int k = 0; k < 32; ++k) mm += k == 3 ? "0 2000000 0 2\n" : "0 0 2500 2\n";
  EXPECT_EQ(error_of([&] { parse_point_rows(mm, "a.txt", az); }),
            "a.txt:4:3: error: point 'NECK' y (m) 2000 is not plausible (expected at most 1000 m in magnitude)");
}

TEST(SensorJson, OpenPoseErrorsNameTheJsonPath) {
  const PointMapping m = layout("openpose-body25");
  auto err = [&](const std::string& text) {
    return error_of([&] {
      SensorPoints out;
      append_openpose_frame(parse_json_text(text, "f.json"), "f.json", m, out);
    });
  };
  std::string k3;
  for (int k = 0; k < 25; ++k) k3 += std::string(k ? "," : "") + "10,20,2500,1";
  EXPECT_EQ(err("{\"people\": [{\"pose_keypoints_3d\": [" + k3 + "]}]}"), "no error");
  EXPECT_EQ(err("{\"people\": []}"), "no error");  // nobody in this frame
  EXPECT_EQ(err("[]"), "f.json: error: /: expected an object, got []");
  EXPECT_EQ(err("{\"version\": 1.3}"), "f.json: error: /: missing \"people\"");
  EXPECT_EQ(err("{\"people\": [{\"pose_keypoints_2d\": [1, 2, 0.5], \"pose_keypoints_3d\": []}]}"),
            "f.json: error: /people/0/pose_keypoints_3d: empty: only 2-D image keypoints, expected 3-D ones (run OpenPose with --3d)");
  EXPECT_EQ(err("{\"people\": [{\"pose_keypoints_3d\": [1, 2, 3, 1]}]}"),
            "f.json: error: /people/0/pose_keypoints_3d: 4 numbers, expected 100 (x y z c for the 25 points of layout "
            "'openpose-body25')");
  std::string bad = k3;
  bad.replace(bad.find("20"), 2, "\"y\"");
  EXPECT_EQ(err("{\"people\": [{\"pose_keypoints_3d\": [" + bad + "]}]}"),
            "f.json: error: /people/0/pose_keypoints_3d/1: expected a number, got \"y\"");
  std::string far = k3;
  far.replace(far.find("2500"), 4, "5e6");
  EXPECT_EQ(err("{\"people\": [{\"pose_keypoints_3d\": [" + far + "]}]}"),
            "f.json: error: /people/0/pose_keypoints_3d/2: point 'Nose' (m) 5000 is not plausible (expected at most 1000 m in "
            "magnitude)");
  std::string c = k3;
  c.replace(c.find(",1"), 2, ",1.5");
  EXPECT_EQ(err("{\"people\": [{\"pose_keypoints_3d\": [" + c + "]}]}"),
            "f.json: error: /people/0/pose_keypoints_3d/3: confidence 1.5, expected a value in [0, 1]");
  EXPECT_EQ(error_of([] { load_any_motion({"/nonexistent/x_keypoints.json"}, options()); }),
            "/nonexistent/x_keypoints.json: error: cannot open file for reading");
}

TEST(SensorJson, AzureKinectErrorsNameTheJsonPath) {
  const PointMapping m = layout("azure-kinect");
  auto err = [&](const std::string& text) { return error_of([&] { parse_azure_kinect_json(parse_json_text(text, "a.json"), "a.json", m); }); };
  std::string joints;
  for (int k = 0; k < 32; ++k) joints += std::string(k ? "," : "") + "[1,2,2500]";
  const std::string body = "{\"body_id\": 1, \"joint_positions\": [" + joints + "]}";
  EXPECT_EQ(err("{\"frames\": [{\"bodies\": [" + body + "], \"timestamp_usec\": 0}]}"), "no error");
  EXPECT_EQ(err("{\"frames\": []}"), "no error");
  EXPECT_EQ(err("[]"), "a.json: error: /: expected an object (the offline processor's output), got []");
  EXPECT_EQ(err("{}"), "a.json: error: /: missing \"frames\"");
  EXPECT_EQ(err("{\"frames\": [{}]}"), "a.json: error: /frames/0: missing \"bodies\"");
  EXPECT_EQ(err("{\"frames\": [{\"bodies\": [{\"joint_positions\": []}]}]}"), "a.json: error: /frames/0/bodies/0: missing \"body_id\"");
  EXPECT_EQ(err("{\"frames\": [{\"bodies\": [{\"body_id\": 1, \"joint_positions\": [[1,2,3]]}]}]}"),
            "a.json: error: /frames/0/bodies/0/joint_positions: 1 joints, expected 32 (layout 'azure-kinect')");
  std::string two = joints;
  two.replace(two.find("[1,2,2500]"), 10, "[1,2]");
  EXPECT_EQ(err("{\"frames\": [{\"bodies\": [{\"body_id\": 1, \"joint_positions\": [" + two + "]}]}]}"),
            "a.json: error: /frames/0/bodies/0/joint_positions/0: expected [x, y, z], got [1,2]");
  EXPECT_EQ(err("{\"frames\": [{\"bodies\": [" + body + "]}], \"joint_names\": [\"PELVIS\"]}"),
            "a.json: error: /joint_names: expected the 32 joint names of layout 'azure-kinect'");
  std::string names;
  for (int k = 0; k < 32; ++k) names += std::string(k ? "," : "") + "\"" + (k == 2 ? std::string("CHEST") : m.points.names[u(k)]) + "\"";
  EXPECT_EQ(err("{\"frames\": [], \"joint_names\": [" + names + "]}"),
            "a.json: error: /joint_names/2: \"CHEST\", expected \"SPINE_CHEST\" (layout 'azure-kinect', " + m.file + ")");
  EXPECT_EQ(err("{\"frames\": [{\"bodies\": [" + body + "], \"timestamp_usec\": 0}, {\"bodies\": [], \"timestamp_usec\": 0}]}"),
            "a.json: error: /frames: median timestamp step 0 is not plausible (expected 0.0001 to 10 s)");
}

TEST(SensorCli, ConvertAndInspectReadTheNewFormats) {
  const std::string dir = test::temp_dir("sensor_cli");
  const std::string bin = test::posemend_binary();
  std::string out;
  // convert: a sensor recording to the CSV, in the sensor's frame, and inspect's occlusion count.
  ASSERT_EQ(test::run_command(bin + " convert '" + fixture("kinect_v2.txt") + "' --layout kinect-v2 --out '" + dir + "/k.csv'", &out), 0)
      << out;
  EXPECT_NE(out.find("(rows, mapping "), std::string::npos) << out;
  EXPECT_NE(out.find("(kinect-v2 camera frame)"), std::string::npos) << out;
  ASSERT_EQ(test::run_command(bin + " inspect '" + fixture("azure_kinect.json") + "'", &out), 0) << out;
  EXPECT_NE(out.find("1 other sensor recording(s)"), std::string::npos) << out;
  EXPECT_NE(out.find("3: 2 with a skeleton, 1 without"), std::string::npos) << out;
  ASSERT_EQ(test::run_command(bin + " inspect '" + fixture("openpose") + "' --input-format openpose-json", &out), 0) << out;
  EXPECT_NE(out.find("3: 2 with a skeleton, 1 without"), std::string::npos) << out;
  // A usage mistake is named with the option.
  EXPECT_EQ(test::run_command(bin + " convert '" + fixture("nuitrack.csv") + "' --layout kinect-v9 --out '" + dir + "/x.csv'", &out), 1);
  EXPECT_NE(out.find("--layout: error: unknown layout 'kinect-v9'"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.csv"));
  // An unknown --input-format is refused by every command that reads motion, before any file is
  // read, with the whole list of formats (an input error at the option, as before it was typed).
  const std::string unknown =
      "--input-format: error: unknown input format 'kinect', expected one of: asf (SKELETON.asf MOTION.amc, Acclaim as "
      "CMU's); bvh (a BVH file); csv (the paper's Kinect17 CSV); msr (an MSR Action3D skeleton file, 20 lines 'x y z c' per "
      "frame); rows (sensor point rows 'x y z [confidence]' in a layout, with --layout NAME or --mapping FILE); openpose-json "
      "(OpenPose --write_json output with --3d, one frame's file or their folder); azure-kinect-json (the Azure Kinect body "
      "tracking offline processor's JSON)\n";
  for (const std::string& command :
       {" convert '" + fixture("nuitrack.csv") + "' --out '" + dir + "/x.csv'", " denoise '" + fixture("nuitrack.csv") + "' --out '" + dir + "/x.csv'",
        " inspect '" + fixture("nuitrack.csv") + "'", " convert --cmu '" + dir + "/none' --out-dir '" + dir + "/x'"}) {
    EXPECT_EQ(test::run_command(bin + command + " --input-format kinect", &out), 1) << command;
    EXPECT_EQ(out, unknown) << command;
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/x"));
  std::filesystem::remove_all(dir);
}

}  // namespace test_sensors
