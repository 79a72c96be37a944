// posemend denoise and stream (issue 5, inference side): outputs parse back, the BVH writer's
// forward kinematics reproduces the joints, the viewer JSON's sequences, MSR input, the stream's
// line protocol (errors, recovery, latency report) and offline sg-causal == stream.
// Models are made without training (nn::build_model + fit_zscore + save_model): an exact
// identity network for checks against the input, a random one for plumbing.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "infer/denoiser.h"
#include "infer/model_file.h"
#include "infer/pose_json.h"
#include "mocap/bvh.h"
#include "core/error.h"
#include "mocap/filters.h"
#include "mocap/kinect17_bvh.h"
#include "mocap/msr.h"
#include "mocap/pipeline.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "core/text.h"
#include "support/walking_figure.h"
#include "support/test_models.h"
#include "support/test_support.h"

namespace posemend::test_denoise {
namespace {

using test::posemend_binary;
using test::run_command;
using test::temp_dir;

std::size_t u(int i) { return static_cast<std::size_t>(i); }

// A rigid Kinect17 figure walking forward and turning: arms and legs swing, the body yaws.
PoseSequence synthetic_sequence(int frames, double fps = 30) { return test::walking_figure(frames, fps); }

enum class ModelKind { kIdentity, kRandom };

// Writes a model to `path`. kIdentity: width 224, the first Dense [I; -I], the residual block
// zero, the last Dense [I, -I], so that relu(x) - relu(-x) = x and the network returns its
// input (up to float rounding of the z-score round trip). kRandom: width 64, He-initialised.
// Z-scores are fitted on features of `fit` with some noise (no feature is constant).
void write_model(const std::string& path, ModelKind kind, const PoseSequence& fit, const std::string& scale = "first-frame") {
  ModelFile m = test::fitted_resnet_file(fit, kind == ModelKind::kIdentity ? 2 * kFeatureCount : 64, 7, 3, scale);
  if (kind == ModelKind::kIdentity) test::make_identity(m.model);
  save_model(path, m);
}

std::string msr_mapping_path() { return test::source_dir() + "/configs/skeletons/msr_action3d.tsv"; }

std::string read_file(const std::string& p) { return read_text_file(p); }

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n' ? 1 : 0;
  return n;
}

// Runs `cmd` with its own redirections kept (run_command adds 2>&1 outside).
int sh(const std::string& cmd, std::string* out = nullptr) { return run_command("{ " + cmd + "; }", out); }

using test::shell_quote;

// A fixture with a temp dir, a clean CSV input and both models.
class DenoiseCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir("denoise");
    clean_ = synthetic_sequence(60);
    csv_ = dir_ + "/walk.csv";
    write_pose_csv(clean_, csv_, Convention::kNative);
    identity_ = dir_ + "/identity.h5";
    random_ = dir_ + "/random.h5";
    write_model(identity_, ModelKind::kIdentity, clean_);
    write_model(random_, ModelKind::kRandom, clean_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string denoise(const std::string& args) { return posemend_binary() + " denoise " + args; }

  std::string dir_, csv_, identity_, random_;
  PoseSequence clean_;
};

// ------------------------------------------------------------------------------------------
// denoise: outputs parse back

TEST_F(DenoiseCli, CsvOutputParsesBackAndTheIdentityModelReturnsTheInput) {
  std::string out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(identity_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/out.csv") + " --filter none"), &out), 0)
      << out;
  EXPECT_NE(out.find("60 frames at 30 Hz (csv), filter none, scale first-frame"), std::string::npos) << out;
  const PoseCsv back = read_pose_csv(dir_ + "/out.csv");
  ASSERT_EQ(back.sequence.frames, clean_.frames);
  double worst = 0, worst_rot = 0;
  for (std::size_t i = 0; i < clean_.position_m.size(); ++i) {
    worst = std::max(worst, (back.sequence.position_m[i] - clean_.position_m[i]).norm());
    worst_rot = std::max(worst_rot, rotation_angle_between(back.sequence.rotation[i], clean_.rotation[i]));
    EXPECT_EQ(back.sequence.confidence[i], 1.0f);
  }
  EXPECT_LT(worst, 1e-5);      // float features, 9-digit CSV
  EXPECT_LT(worst_rot, 1e-4);  // radians
}

// --apply: which joints the network replaces. A random model moves every joint it replaces; the
// joints a policy keeps come back as the input gave them (up to the float features' rounding).
TEST_F(DenoiseCli, ApplyKeepsTheJointsThePolicyDoesNotReplace) {
  PoseSequence input = clean_;
  for (int f = 10; f < 20; ++f) input.confidence[PoseSequence::at(f, kLeftWrist)] = 0.3f;
  for (int f = 30; f < 36; ++f) input.confidence[PoseSequence::at(f, kRightElbow)] = 0.0f;
  const std::string in_csv = dir_ + "/low.csv";
  write_pose_csv(input, in_csv, Convention::kNative);
  // The largest move of the joints whose input confidence is in [lo, hi].
  auto moved = [&](const std::string& apply, float lo, float hi) {
    std::string out;
    const std::string out_csv = dir_ + "/apply.csv";
    EXPECT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(in_csv) + " --out " + shell_quote(out_csv) + " --filter none " + apply), &out), 0)
        << out;
    const PoseCsv back = read_pose_csv(out_csv);
    double worst = 0;
    for (std::size_t i = 0; i < input.position_m.size(); ++i)
      if (input.confidence[i] >= lo && input.confidence[i] <= hi)
        worst = std::max(worst, (back.sequence.position_m[i] - clean_.position_m[i]).norm());
    return worst;
  };
  EXPECT_GT(moved("", 1, 1), 1e-3);  // all (the default): the tracked joints move too
  EXPECT_LT(moved("--apply occluded", 0.3f, 1), 1e-5);
  EXPECT_GT(moved("--apply occluded", 0, 0), 1e-3);
  EXPECT_LT(moved("--apply low-confidence", 0.5f, 1), 1e-5);  // threshold 0.5 by default
  EXPECT_GT(moved("--apply low-confidence", 0.3f, 0.3f), 1e-3);
  EXPECT_LT(moved("--apply low-confidence --apply-threshold 0.2", 0.3f, 1), 1e-5);
  std::string out;
  EXPECT_EQ(run_command(denoise("--model m.h5 x.csv --out o.csv --apply sometimes"), &out), 2) << out;
  EXPECT_NE(out.find("--apply: unknown joint policy 'sometimes', expected all, occluded or low-confidence"), std::string::npos) << out;
  EXPECT_EQ(run_command(denoise("--model m.h5 x.csv --out o.csv --apply occluded --apply-threshold 0.3"), &out), 2) << out;
  EXPECT_NE(out.find("--apply-threshold applies to --apply low-confidence only"), std::string::npos) << out;
  EXPECT_EQ(run_command(denoise("--model m.h5 x.csv --out o.csv --apply low-confidence --apply-threshold 0"), &out), 2) << out;
  EXPECT_NE(out.find("--apply-threshold: joint policy: the confidence threshold must be in (0, 1]"), std::string::npos) << out;
}

// A recording at another rate than the model's runs, with a warning naming both rates and the fix.
TEST_F(DenoiseCli, AnotherFrameRateThanTheModelsIsWarnedAbout) {
  PoseSequence fast = clean_;
  fast.fps = 60;
  const std::string in60 = dir_ + "/walk60.csv";
  write_pose_csv(fast, in60, Convention::kNative);
  const std::string warning = "warning: the input runs at 60 Hz, the model was trained at 30 Hz; resample with --fps 30";
  std::string out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(in60) + " --out " + shell_quote(dir_ + "/o.csv")), &out), 0) << out;
  EXPECT_NE(out.find(warning), std::string::npos) << out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(in60) + " --fps 30 --out " + shell_quote(dir_ + "/o.csv")), &out), 0) << out;
  EXPECT_EQ(out.find("warning"), std::string::npos) << out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/o.csv")), &out), 0) << out;
  EXPECT_EQ(out.find("warning"), std::string::npos) << out;
}

TEST_F(DenoiseCli, UnityConventionMirrorsTheCsvOutput) {
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(identity_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/u.csv") +
                                " --filter none --convention unity"),
                        nullptr),
            0);
  const std::string text = read_file(dir_ + "/u.csv");
  EXPECT_NE(text.find("convention=unity"), std::string::npos);
  const PoseCsv back = read_pose_csv(dir_ + "/u.csv");  // back to native by its comment line
  EXPECT_NEAR(back.sequence.position_m[PoseSequence::at(5, kLeftWrist)].x(), clean_.position_m[PoseSequence::at(5, kLeftWrist)].x(), 1e-5);
}

TEST_F(DenoiseCli, BvhOutputReadsBackAndItsForwardKinematicsReproducesTheJoints) {
  // Identity model on a rigid figure: the BVH reproduces the denoised joints to float rounding.
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(identity_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/out.bvh") + " --filter none"), nullptr), 0);
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(identity_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/out.csv") + " --filter none"), nullptr), 0);
  const BvhFile bvh = read_bvh(dir_ + "/out.bvh");
  ASSERT_EQ(bvh.joints.size(), u(kJointCount));
  ASSERT_EQ(bvh.frames, 60);
  EXPECT_NEAR(bvh.frame_time_s, 1.0 / 30, 1e-12);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(bvh.joints[u(j)].name, kJointNames[u(j)]);
    EXPECT_EQ(bvh.joints[u(j)].parent, kJointParent[u(j)]);
    ASSERT_EQ(bvh.joints[u(j)].channels.size(), j == 0 ? 6u : 3u);
    const std::size_t r = j == 0 ? 3 : 0;
    EXPECT_EQ(bvh.joints[u(j)].channels[r], BvhChannel::Zrotation);
    EXPECT_EQ(bvh.joints[u(j)].channels[r + 1], BvhChannel::Yrotation);
    EXPECT_EQ(bvh.joints[u(j)].channels[r + 2], BvhChannel::Xrotation);
  }
  // OFFSET lengths are the bone lengths (metres): upper arm 0.28, shin 0.40.
  EXPECT_NEAR(bvh.joints[kLeftElbow].offset.norm(), 0.28, 1e-5);
  EXPECT_NEAR(bvh.joints[kRightAnkle].offset.norm(), 0.40, 1e-5);
  // The rest pose is the Kinect17 T-pose: the left arm along +x, the legs along -y.
  EXPECT_NEAR(bvh.joints[kLeftElbow].offset.normalized().x(), 1.0, 1e-9);
  EXPECT_NEAR(bvh.joints[kLeftKnee].offset.normalized().y(), -1.0, 1e-9);
  const SegmentTrack fk = bvh_to_segments(bvh, 1.0);
  const PoseSequence denoised = read_pose_csv(dir_ + "/out.csv").sequence;
  double worst = 0;
  for (int f = 0; f < fk.frames; ++f)
    for (int j = 0; j < kJointCount; ++j)
      worst = std::max(worst, (fk.start_m[fk.at(f, j)] - denoised.position_m[PoseSequence::at(f, j)]).norm());
  EXPECT_LT(worst, 2e-6) << "max FK error " << worst << " m";
}

TEST_F(DenoiseCli, BvhOfARandomModelStillAimsEveryOneChildBoneExactly) {
  std::string out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/r.bvh") + " --filter sg --bvh-out-units cm"), &out), 0)
      << out;
  EXPECT_NE(out.find("BVH (centimetres, ZYX) reproduces the denoised joints to mean"), std::string::npos) << out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/r.csv") + " --filter sg"), nullptr), 0);
  const BvhFile bvh = read_bvh(dir_ + "/r.bvh");
  const SegmentTrack fk = bvh_to_segments(bvh, 0.01);
  const PoseSequence d = read_pose_csv(dir_ + "/r.csv").sequence;
  // The random network's bones stretch from frame to frame, so positions cannot be exact; but every
  // bone below a one-child joint points from its FK parent exactly at the denoised child.
  double worst_angle = 0;
  for (int f = 0; f < fk.frames; ++f)
    for (int c = 1; c < kJointCount; ++c) {
      const int p = kJointParent[u(c)];
      if (p == kWaist || p == kCollar) continue;  // branching joints: best fit, not exact
      const Vec3 fk_dir = fk.start_m[fk.at(f, c)] - fk.start_m[fk.at(f, p)];
      const Vec3 target = d.position_m[PoseSequence::at(f, c)] - fk.start_m[fk.at(f, p)];
      worst_angle = std::max(worst_angle, angle_between(fk_dir, target));
    }
  EXPECT_LT(worst_angle, 1e-5);
}

TEST(Kinect17Bvh, FitMatchesWhatTheFileGivesAndBoundsTheErrorByTheBoneLengthChange) {
  // A rigid figure with noise on every joint: each one-child bone's error is at most its length
  // change, and the library's own FK equals the written file's.
  PoseSequence s = synthetic_sequence(40);
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 0.005);
  for (auto& p : s.position_m) p += Vec3(n(rng), n(rng), n(rng));
  const Kinect17Bvh fit = kinect17_to_bvh(s);
  const BvhFile back = parse_bvh(write_bvh(fit.bvh), "fit.bvh");
  const SegmentTrack fk = bvh_to_segments(back, 1.0);
  for (int f = 0; f < s.frames; ++f)
    for (int j = 0; j < kJointCount; ++j)
      EXPECT_LT((fk.start_m[fk.at(f, j)] - fit.fk_position_m[PoseSequence::at(f, j)]).norm(), 1e-9);
  EXPECT_GT(fit.mean_error_m, 0.0);
  EXPECT_LT(fit.mean_error_m, 0.02);   // 5 mm noise per axis
  EXPECT_LT(fit.max_error_m, 0.08);
  // Waist exact (position channels).
  for (int f = 0; f < s.frames; ++f)
    EXPECT_LT((fit.fk_position_m[PoseSequence::at(f, 0)] - s.position_m[PoseSequence::at(f, 0)]).norm(), 1e-9);
}

TEST(Kinect17Bvh, ARigidFigureIsReproducedToRoundingError) {
  // Rigid bones and rigid branches (waist: torso + hips, collar: neck + shoulders), while the
  // body yaws and the limbs swing: FK of the written file gives back every joint (measured:
  // 7e-8 m at the shoulders, 1e-16 elsewhere; the 1e-6 tie of the branch fit to the input
  // rotation is what remains).
  const PoseSequence s = synthetic_sequence(60);
  const Kinect17Bvh fit = kinect17_to_bvh(s);
  EXPECT_LT(fit.max_error_m, 1e-6);
  EXPECT_NEAR(fit.bone_length_m[kLeftElbow], 0.28, 1e-12);
}

TEST(Kinect17Bvh, EulerZyxRoundTrips) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> a(-3.1, 3.1), b(-1.5, 1.5);
  for (int i = 0; i < 200; ++i) {
    const Vec3 e(a(rng), b(rng), a(rng));
    const Mat3 r = axis_rotation(2, e.z()) * axis_rotation(1, e.y()) * axis_rotation(0, e.x());
    const Vec3 back = euler_zyx_from_matrix(r);
    const Mat3 r2 = axis_rotation(2, back.z()) * axis_rotation(1, back.y()) * axis_rotation(0, back.x());
    EXPECT_LT((r - r2).norm(), 1e-9);
  }
  const Mat3 lock = axis_rotation(2, 0.3) * axis_rotation(1, std::numbers::pi / 2) * axis_rotation(0, 0.2);
  const Vec3 e = euler_zyx_from_matrix(lock);
  EXPECT_LT((axis_rotation(2, e.z()) * axis_rotation(1, e.y()) * axis_rotation(0, e.x()) - lock).norm(), 1e-9);
}

// ------------------------------------------------------------------------------------------
// denoise: the viewer JSON

TEST_F(DenoiseCli, CompareJsonHasInputOutputAndGroundTruth) {
  std::string out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/v.json") +
                                " --compare --corrupt both --seed 3"),
                        &out),
            0)
      << out;
  EXPECT_NE(out.find("against the clean source: input"), std::string::npos) << out;
  const nlohmann::json doc = nlohmann::json::parse(read_file(dir_ + "/v.json"));
  EXPECT_EQ(doc["format"], "posemend-viewer");
  EXPECT_EQ(doc["fps"], 30.0);
  EXPECT_EQ(doc["frames"], 60);
  ASSERT_EQ(doc["joint_names"].size(), u(kJointCount));
  EXPECT_EQ(doc["joint_names"][u(kLeftElbow)], "left_elbow");
  EXPECT_EQ(doc["parents"][u(kLeftElbow)], kLeftShoulder);
  const auto& seqs = doc["sequences"];
  ASSERT_TRUE(seqs.contains("input") && seqs.contains("output") && seqs.contains("ground_truth")) << seqs.dump().substr(0, 200);
  for (const char* name : {"input", "output", "ground_truth"}) {
    ASSERT_EQ(seqs[name].size(), 60u) << name;
    ASSERT_EQ(seqs[name][0]["positions"].size(), u(kJointCount));
    ASSERT_EQ(seqs[name][0]["rotations"][0].size(), 4u);
  }
  // Ground truth = the clean source; input differs from it (corrupted), and its occluded joints
  // are listed.
  double gt_err = 0, in_diff = 0;
  long occluded = 0;
  for (int f = 0; f < 60; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      const auto& g = seqs["ground_truth"][u(f)]["positions"][u(j)];
      const Vec3 gv(g[0].get<double>(), g[1].get<double>(), g[2].get<double>());
      gt_err = std::max(gt_err, (gv - clean_.position_m[PoseSequence::at(f, j)]).norm());
      const auto& in = seqs["input"][u(f)]["positions"][u(j)];
      in_diff = std::max(in_diff, (Vec3(in[0].get<double>(), in[1].get<double>(), in[2].get<double>()) - gv).norm());
    }
    occluded += static_cast<long>(doc["occluded"][u(f)].size());
  }
  EXPECT_LT(gt_err, 2e-6);
  EXPECT_GT(in_diff, 0.01);
  EXPECT_GT(occluded, 0);
  ASSERT_EQ(doc["occluded"].size(), 60u);
}

TEST_F(DenoiseCli, PlainJsonHasTheOutputOnly) {
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/p.json")), nullptr), 0);
  const nlohmann::json doc = nlohmann::json::parse(read_file(dir_ + "/p.json"));
  EXPECT_TRUE(doc["sequences"].contains("output"));
  EXPECT_FALSE(doc["sequences"].contains("input"));
  EXPECT_FALSE(doc["sequences"].contains("ground_truth"));
}

// ------------------------------------------------------------------------------------------
// denoise: MSR input

TEST_F(DenoiseCli, MsrFixtureDenoises) {
  std::string out;
  const std::string msr = test::test_data("msr/a00_s00_e00_skeleton3D.txt");
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(msr) + " --out " + shell_quote(dir_ + "/m.json") + " --compare"), &out), 0)
      << out;
  EXPECT_NE(out.find("3 frames at 15 Hz (msr)"), std::string::npos) << out;
  const nlohmann::json doc = nlohmann::json::parse(read_file(dir_ + "/m.json"));
  EXPECT_TRUE(doc["sequences"].contains("input"));
  EXPECT_FALSE(doc["sequences"].contains("ground_truth"));  // a real recording has none
  EXPECT_EQ(doc["occluded"][2].size(), u(kJointCount));     // frame 3: no skeleton
  EXPECT_GT(doc["occluded"][1].size(), 0u);                 // frame 2: elbow, head, neck
}

// The MSR frame bug: denoised CSV output used to come back in the internal frame (x and z negated
// against the input). The waist is the origin of the features, so decoding restores it exactly:
// the output's waist must be the input's hip centre (line 7 of each frame) in camera space.
TEST_F(DenoiseCli, MsrCsvOutputComesBackInTheInputsCameraFrame) {
  const std::string msr = test::test_data("msr/a00_s00_e00_skeleton3D.txt");
  std::string out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(msr) + " --out " + shell_quote(dir_ + "/m.csv")), &out), 0) << out;
  EXPECT_NE(out.find("in the msr-action3d camera frame"), std::string::npos) << out;
  const PoseCsv csv = read_pose_csv(dir_ + "/m.csv");
  EXPECT_EQ(csv.frame, "msr-action3d");
  const MsrRecording rec = read_msr(msr, read_msr_mapping(msr_mapping_path()));
  ASSERT_EQ(csv.sequence.frames, rec.sequence.frames);
  for (int f = 0; f < rec.sequence.frames; ++f) {
    const Vec3 hip_centre = rec.points[u(f) * kMsrPointCount + u(msr_point_index("hip_centre"))].camera_m;
    EXPECT_LT((csv.sequence.position_m[PoseSequence::at(f, kWaist)] - hip_centre).norm(), 1e-6) << "frame " << f;
  }
  // Read back by posemend, the file is in the internal frame again: the waist where read_msr puts it.
  ASSERT_EQ(run_command(posemend_binary() + " convert " + shell_quote(dir_ + "/m.csv") + " --out " + shell_quote(dir_ + "/i.csv") +
                            " --convention native", &out), 0) << out;
  const PoseSequence internal = read_pose_csv(dir_ + "/i.csv").sequence;
  for (int f = 0; f < rec.sequence.frames; ++f)
    EXPECT_LT((internal.position_m[PoseSequence::at(f, kWaist)] - rec.sequence.position_m[PoseSequence::at(f, kWaist)]).norm(), 1e-6);
  // --convention asks for the internal frame instead.
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(msr) + " --out " + shell_quote(dir_ + "/n.csv") + " --convention native"), &out), 0);
  const PoseCsv native = read_pose_csv(dir_ + "/n.csv");
  EXPECT_EQ(native.frame, "");
  EXPECT_LT((native.sequence.position_m[PoseSequence::at(0, kWaist)] - rec.sequence.position_m[PoseSequence::at(0, kWaist)]).norm(), 1e-6);
}

// Every sensor format denoises, and its CSV comes back in the sensor's own frame: the waist is the
// sensor's pelvis point (Azure Kinect: millimetres, y down; the fixture's pelvis is 2.5 m ahead).
TEST_F(DenoiseCli, SensorRecordingsDenoiseBackIntoTheirCameraFrames) {
  struct Case {
    std::string input, extra, frame;
  };
  const std::vector<Case> cases = {{test::test_data("sensors/azure_kinect.json"), "", "azure-kinect"},
                                   {test::test_data("sensors/openpose"), "", "openpose-body25"},
                                   {test::test_data("sensors/kinect_v2.txt"), " --layout kinect-v2", "kinect-v2"},
                                   {test::test_data("sensors/mediapipe_pose.txt"), " --layout mediapipe-pose", "mediapipe-pose"}};
  for (const Case& c : cases) {
    std::string out;
    ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(c.input) + c.extra + " --out " + shell_quote(dir_ + "/s.csv") +
                                  " --filter none"), &out), 0) << out;
    const PoseCsv csv = read_pose_csv(dir_ + "/s.csv");
    EXPECT_EQ(csv.frame, c.frame);
    // Frame 1 of every fixture: the pelvis 2.5 m from the sensor along its axis (MediaPipe's world
    // landmarks: at their origin, the hips' midpoint).
    const Vec3 waist = csv.sequence.position_m[PoseSequence::at(0, kWaist)];
    const Vec3 want = c.frame == "mediapipe-pose" ? Vec3(0, 0, 0) : Vec3(0, 0, 2.5);
    EXPECT_LT((waist - want).norm(), 1e-6) << c.frame << " " << waist.transpose();
  }
}

// stream --layout: each line one frame of a sensor's points (here Kinect v2's 25 joints, the
// fixture's first two frames); output Kinect17 lines in the sensor's camera frame, the waist
// where the sensor put SpineBase (2.5 m ahead), and a short line refused at its stdin line.
TEST_F(DenoiseCli, StreamReadsSensorPointLines) {
  std::vector<std::string> rows;
  std::istringstream fixture(read_file(test::test_data("sensors/kinect_v2.txt")));
  for (std::string l; std::getline(fixture, l);)
    if (!l.empty() && l[0] != '#') rows.push_back(l);
  std::string text;
  for (int f = 0; f < 2; ++f) {
    for (int k = 0; k < 25; ++k) text += rows[u(f * 25 + k)] + (k < 24 ? " " : "\n");
  }
  text += "0.1 0.2 2.5 2\n";
  std::ofstream(dir_ + "/k.txt") << text;
  std::string ignored;
  const int rc = sh(posemend_binary() + " stream --model " + shell_quote(random_) + " --layout kinect-v2 --filter none < " + shell_quote(dir_ + "/k.txt") +
                        " > " + shell_quote(dir_ + "/out.txt") + " 2> " + shell_quote(dir_ + "/err.txt"), &ignored);
  EXPECT_EQ(rc, 1);
  const std::string err = read_file(dir_ + "/err.txt");
  EXPECT_NE(err.find("stdin:3:1: error: one point on the line, expected one frame per line (75 or 100 values for layout 'kinect-v2')"),
            std::string::npos) << err;
  std::istringstream lines(read_file(dir_ + "/out.txt"));
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    const StreamFrame f = parse_stream_csv_line(line, {"out", ++n, 0});
    const Vec3 spine_base = n == 1 ? Vec3(0, 0, 2.5) : Vec3(-0.1, 0, 2.5);  // frame 2: 0.1 m to the subject's left
    EXPECT_LT((f.position_m[kWaist] - spine_base).norm(), 1e-5) << f.position_m[kWaist].transpose();
  }
  EXPECT_EQ(n, 2) << err;
}

TEST_F(DenoiseCli, RealMsrRecordingDenoisesToCsv) {
  POSEMEND_REQUIRE_SHARED(msr, "data/kinect/msr-action3d/a01_s01_e01_skeleton3D.txt");
  std::string out;
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(msr) + " --out " + shell_quote(dir_ + "/m.csv") + " --scale running-median"), &out), 0)
      << out;
  const PoseSequence back = read_pose_csv(dir_ + "/m.csv").sequence;
  const MsrRecording rec = read_msr(msr, read_msr_mapping(msr_mapping_path()));
  EXPECT_EQ(back.frames, rec.sequence.frames);
  for (const auto& p : back.position_m) ASSERT_TRUE(p.allFinite());
}

// ------------------------------------------------------------------------------------------
// denoise: errors (pinned text, exit status, no file left behind)

TEST_F(DenoiseCli, UsageErrorsArePinned) {
  struct Case {
    std::string args, expected;
  };
  const std::string m = " --model " + shell_quote(random_) + " ";
  const std::vector<Case> cases = {
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.txt"),
       "cannot tell the output format from '" + dir_ + "/x.txt'; give --format csv|bvh|json or a .csv, .bvh or .json name"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.csv") + " --compare", "--compare needs JSON output (--format json or OUT.json)"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.csv") + " --format xml", "--format: unknown format 'xml', expected csv, bvh or json"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.bvh") + " --bvh-out-units mm", "--bvh-out-units: expected m or cm, got 'mm'"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.csv") + " --filter kalman",
       "--filter: unknown filter 'kalman', expected none, sg, sg-causal, one-euro"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.csv") + " --sg-window 6", "--sg-window/--sg-order:"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.json") + " --corrupt noise",
       "--corrupt: unknown variant 'noise', expected occlusions, displacements or both"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.json") + " --seed 4", "--seed is the seed of --corrupt; give --corrupt too"},
      {m + shell_quote(test::test_data("msr/a00_s00_e00_skeleton3D.txt")) + " --out " + shell_quote(dir_ + "/x.json") + " --corrupt both",
       "--corrupt needs a clean source (ASF/AMC, BVH or CSV); a sensor recording (msr) is a real, already noisy one"},
      {m + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/x.bvh") + " --convention unity",
       "--convention unity does not apply to BVH output (BVH is right-handed, y up: native)"},
      {m + " --out " + shell_quote(dir_ + "/x.csv"), "no input, expected SKELETON.asf MOTION.amc, MOTION.bvh, POSES.csv or a sensor recording"},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_EQ(run_command(denoise(c.args), &out), 2) << c.args << "\n" << out;
    EXPECT_NE(out.find("posemend denoise: " + c.expected), std::string::npos) << c.args << "\n" << out;
  }
}

TEST_F(DenoiseCli, InputErrorsNameTheFileAndLineAndLeaveNoOutput) {
  // A CSV with a bad number on line 3.
  std::string text = read_file(csv_);
  std::size_t line3 = 0;
  for (int i = 0; i < 2; ++i) line3 = text.find('\n', line3) + 1;
  const std::size_t comma = text.find(',', text.find(',', line3) + 1);
  text.replace(comma + 1, 0, "x");
  const std::string bad = dir_ + "/bad.csv";
  std::ofstream(bad) << text;
  std::string out;
  EXPECT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(bad) + " --out " + shell_quote(dir_ + "/o.csv")), &out), 1);
  EXPECT_EQ(out.rfind(bad + ":3:", 0), 0u) << out;
  EXPECT_NE(out.find("error:"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/o.csv"));
  // A model that is not one.
  EXPECT_EQ(run_command(denoise("--model " + shell_quote(csv_) + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/o.csv")), &out), 1);
  EXPECT_NE(out.find(csv_), std::string::npos) << out;
  EXPECT_EQ(run_command(denoise("--model " + shell_quote(dir_ + "/none.h5") + " " + shell_quote(csv_) + " --out " + shell_quote(dir_ + "/o.csv")), &out), 1);
  EXPECT_NE(out.find(dir_ + "/none.h5"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/o.csv"));
}

// ------------------------------------------------------------------------------------------
// Stream line codec

TEST(StreamLines, CsvRoundTripsAndPositionsOnlyIsDetected) {
  StreamFrame f;
  for (int j = 0; j < kJointCount; ++j) {
    f.position_m[u(j)] = Vec3(0.1 * j, 1.0 + 0.01 * j, -0.5);
    f.rotation[u(j)] = Quat(Eigen::AngleAxisd(0.1 * j, Vec3(1, 2, 3).normalized()));
    f.confidence[u(j)] = j == 4 ? 0.0f : 1.0f;
  }
  const StreamFrame back = parse_stream_csv_line(format_stream_csv_line(f), {"stdin", 1, 0});
  EXPECT_TRUE(back.has_rotations);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_LT((back.position_m[u(j)] - f.position_m[u(j)]).norm(), 1e-6);
    EXPECT_LT(rotation_angle_between(back.rotation[u(j)], f.rotation[u(j)]), 1e-6);
    EXPECT_EQ(back.confidence[u(j)], f.confidence[u(j)]);
  }
  const StreamFrame jb = parse_stream_json_line(format_stream_json_line(f), {"stdin", 1, 0});
  EXPECT_LT((jb.position_m[7] - f.position_m[7]).norm(), 1e-6);
  std::string zeros;
  for (int j = 0; j < kJointCount; ++j) zeros += std::string(j ? "," : "") + "0.1,1,2,0,0,0,0,1";
  EXPECT_FALSE(parse_stream_csv_line(zeros, {"stdin", 1, 0}).has_rotations);
  std::string pj = "{\"joints\": [";
  for (int j = 0; j < kJointCount; ++j) pj += std::string(j ? "," : "") + "[0.1, 1, 2, 1]";
  EXPECT_FALSE(parse_stream_json_line(pj + "]}", {"stdin", 1, 0}).has_rotations);
}

std::string error_of(bool json, const std::string& line) {
  try {
    if (json) parse_stream_json_line(line, {"stdin", 9, 0});
    else parse_stream_csv_line(line, {"stdin", 9, 0});
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(StreamLines, ErrorsArePinned) {
  std::string good;
  for (int j = 0; j < kJointCount; ++j) good += std::string(j ? "," : "") + "0.1,1,2,0,0,0,1,1";
  EXPECT_EQ(error_of(false, "1,2,3"),
            "stdin:9: error: expected 136 comma-separated numbers (17 joints x [x, y, z, qx, qy, qz, qw, confidence]), got 3");
  EXPECT_EQ(error_of(false, good + ",5"),
            "stdin:9:" + std::to_string(good.size() + 2) + ": error: more than 136 values; expected 17 joints x [x, y, z, qx, qy, qz, qw, confidence]");
  EXPECT_EQ(error_of(false, "0.1,abc" + good.substr(good.find(',', 4))), "stdin:9:5: error: joint 'waist' y: 'abc' is not a finite number");
  EXPECT_EQ(error_of(false, "0.1,,1" + good.substr(good.find(',', 5))), "stdin:9:5: error: joint 'waist' y: empty value, expected a number");
  std::string bad_c = good;
  bad_c.replace(bad_c.size() - 1, 1, "2");
  EXPECT_EQ(error_of(false, bad_c), "stdin:9:" + std::to_string(bad_c.size()) + ": error: joint 'right_ankle' confidence 2 is outside [0, 1]");
  std::string one_zero = good;
  one_zero.replace(one_zero.find("0,0,0,1,1"), 9, "0,0,0,0,1");
  EXPECT_EQ(error_of(false, one_zero),
            "stdin:9: error: joint 'waist' has the quaternion (0, 0, 0, 0) but is tracked; give a unit quaternion, or zeros on all 17 "
            "joints for positions-only input");
  EXPECT_EQ(error_of(true, "{\"joints\": [], \"t\": 1}"), "stdin:9: error: unknown key 't', expected only \"joints\"");
  EXPECT_EQ(error_of(true, "{\"joints\": [[1,2,3,1]]}"), "stdin:9: error: /joints: expected an array of 17 joints, got 1 entries");
  EXPECT_EQ(error_of(true, "[1]"), "stdin:9: error: expected an object {\"joints\": [[x, y, z, qx, qy, qz, qw, confidence] x 17]}");
  EXPECT_EQ(error_of(true, "{\"joints\": ").rfind("stdin:9:", 0), 0u);
  EXPECT_NE(error_of(true, "{\"joints\": ").find("error: invalid JSON: "), std::string::npos);
}

// Issue 15: a frame with a value of 1e38 or a joint 1e6 m away used to be accepted and turned
// the output into NaN; it is now refused at parse time with the limit in the message.
TEST(StreamLines, ImplausibleFramesAreRefusedWithTheLimit) {
  std::string good;
  for (int j = 0; j < kJointCount; ++j) good += std::string(j ? "," : "") + "0.1,1,2,0,0,0,1,1";
  EXPECT_EQ(error_of(false, good), "(no error)");
  auto with_waist = [&](const std::string& joint0) { return joint0 + good.substr(std::string("0.1,1,2,0,0,0,1,1").size()); };
  EXPECT_EQ(error_of(false, with_waist("1e6,0,0,0,0,0,1,1")),
            "stdin:9:1: error: joint 'waist' position (1e+06, 0, 0) is 1e+06 m from the origin; a frame's joints must lie "
            "within 1000 m (metres expected)");
  EXPECT_NE(error_of(false, with_waist("0,1e38,0,0,0,0,1,1")).find("stdin:9:1: error: joint 'waist' position (0, 1e+38, 0)"),
            std::string::npos);
  // Just inside the limit is accepted; an occluded joint is checked as well.
  EXPECT_EQ(error_of(false, with_waist("999,0,0,0,0,0,1,1")), "(no error)");
  EXPECT_NE(error_of(false, with_waist("0,0,-2000,0,0,0,1,0")).find("1000 m"), std::string::npos);
  EXPECT_EQ(error_of(false, with_waist("0,0,0,0,0,0,2,1")),
            "stdin:9:7: error: joint 'waist' quaternion has the norm 2; expected a unit quaternion (norm 1 +- 0.1), or (0, "
            "0, 0, 0) for none");
  EXPECT_NE(error_of(false, with_waist("0,0,0,1e38,0,0,0,1")).find("quaternion has the norm 1e+38"), std::string::npos);
  EXPECT_NE(error_of(false, with_waist("0,0,0,1e-30,0,0,0,1")).find("quaternion has the norm 1e-30"), std::string::npos);
  EXPECT_EQ(error_of(false, with_waist("0,0,0,0,0,0,1.05,1")), "(no error)");  // rounded input stays accepted
  std::string json = "{\"joints\": [[1e38, 0, 0, 1]";
  for (int j = 1; j < kJointCount; ++j) json += ", [0, 1, 2, 1]";
  EXPECT_NE(error_of(true, json + "]}").find("stdin:9: error: joint 'waist' position (1e+38, 0, 0) is 1e+38 m from the origin"),
            std::string::npos);
}

// ------------------------------------------------------------------------------------------
// stream: a real MSR recording

// The recording as stream lines: 17 x [x y z qx qy qz qw c], written with 17 significant digits
// so that the stream sees exactly the doubles a CSV reader gets.
std::string stream_lines(const PoseSequence& s) {
  std::string text;
  char buf[64];
  for (int f = 0; f < s.frames; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      const Vec3& p = s.position_m[i];
      const Quat& r = s.rotation[i];
      const double v[8] = {p.x(), p.y(), p.z(), r.x(), r.y(), r.z(), r.w(), static_cast<double>(s.confidence[i])};
      for (int k = 0; k < 8; ++k) {
        std::snprintf(buf, sizeof buf, "%s%.17g", j == 0 && k == 0 ? "" : ",", v[k]);
        text += buf;
      }
    }
    text += '\n';
  }
  return text;
}

class StreamCli : public DenoiseCli {};

TEST_F(StreamCli, RealMsrRecordingOneLinePerFrameRecoversFromAMalformedLineAndReportsLatency) {
  POSEMEND_REQUIRE_SHARED(msr, "data/kinect/msr-action3d/a01_s01_e01_skeleton3D.txt");
  const MsrRecording rec = read_msr(msr, read_msr_mapping(msr_mapping_path()));
  const PoseSequence& s = rec.sequence;
  ASSERT_GT(s.frames, 20);
  // Inject a malformed line after frame 10 (input line 11).
  std::string text = stream_lines(s);
  std::size_t at = 0;
  for (int i = 0; i < 10; ++i) at = text.find('\n', at) + 1;
  text.insert(at, "0.1,0.2,oops\n");
  std::ofstream(dir_ + "/in.txt") << text;
  std::string ignored;
  const int rc = sh(posemend_binary() + " stream --model " + shell_quote(random_) + " < " + shell_quote(dir_ + "/in.txt") + " > " + shell_quote(dir_ + "/out.txt") +
                        " 2> " + shell_quote(dir_ + "/err.txt"),
                    &ignored);
  EXPECT_EQ(rc, 1);  // a line was rejected
  const std::string out = read_file(dir_ + "/out.txt");
  const std::string err = read_file(dir_ + "/err.txt");
  EXPECT_EQ(count_lines(out), s.frames) << err;
  EXPECT_NE(err.find("stdin:11:9: error: joint 'waist' z: 'oops' is not a finite number"), std::string::npos) << err;
  EXPECT_NE(err.find("stream: " + std::to_string(s.frames) + " frames, 1 line(s) rejected"), std::string::npos) << err;
  EXPECT_NE(err.find("latency per frame (encode + network + filter + decode): p50 "), std::string::npos) << err;
  EXPECT_NE(err.find(" us, p99 "), std::string::npos) << err;
  EXPECT_NE(err.find(" us, max "), std::string::npos) << err;
  // Every output line parses, with confidence 1 on every joint.
  std::istringstream lines(out);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    const StreamFrame f = parse_stream_csv_line(line, {"out", ++n, 0});
    for (float c : f.confidence) ASSERT_EQ(c, 1.0f);
  }
}

// The model's own filter (Formulation::filter, configs/sensor.json's One Euro): without --filter,
// denoise and stream run it, exactly as the explicit options with its parameters; a parameter
// option alone changes it; a model without one keeps the commands' own defaults (sg, sg-causal).
TEST_F(DenoiseCli, WithoutFilterOptionsTheModelsOwnFilterRuns) {
  ModelFile m = test::fitted_resnet_file(clean_, 64, 7, 3, "first-frame");
  m.formulation.filter.kind = FilterSettings::Kind::kOneEuro;
  m.formulation.filter.one_euro = {4.0, 64.0, 1.0};
  const std::string own = dir_ + "/own.h5";
  save_model(own, m);
  PoseSequence noisy = clean_;
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 0.01);
  for (Vec3& p : noisy.position_m) p += Vec3(n(rng), n(rng), n(rng));
  const std::string in = dir_ + "/noisy.csv";
  write_pose_csv(noisy, in, Convention::kNative);
  auto run = [&](const std::string& model, const std::string& options, std::string* said = nullptr) {
    const std::string out = dir_ + "/o" + std::to_string(std::hash<std::string>{}(model + options)) + ".csv";
    std::string text;
    EXPECT_EQ(run_command(denoise("--model " + shell_quote(model) + " " + shell_quote(in) + " --out " + shell_quote(out) + " " + options), &text), 0) << text;
    if (said != nullptr) *said = text;
    return read_file(out);
  };
  std::string said;
  const std::string by_default = run(own, "", &said);
  EXPECT_NE(said.find("filter one-euro (the model's)"), std::string::npos) << said;
  EXPECT_EQ(by_default, run(own, "--filter one-euro --min-cutoff 4 --beta 64 --d-cutoff 1"));
  EXPECT_NE(by_default, run(own, "--filter none")) << "it filters";
  EXPECT_EQ(run(own, "--beta 8"), run(own, "--filter one-euro --min-cutoff 4 --beta 8"));
  EXPECT_NE(run(own, "--filter sg"), by_default) << "an explicit --filter wins";
  EXPECT_EQ(run(random_, ""), run(random_, "--filter sg")) << "no filter of its own: denoise's default, sg";
  // stream, the same.
  std::ofstream(dir_ + "/s.txt") << stream_lines(read_pose_csv(in).sequence);
  auto stream = [&](const std::string& model, const std::string& options) {
    const std::string out = dir_ + "/stream.txt";
    EXPECT_EQ(sh(posemend_binary() + " stream --model " + shell_quote(model) + " " + options + " < " + shell_quote(dir_ + "/s.txt") + " > " +
                 shell_quote(out) + " 2> /dev/null"),
              0);
    return read_file(out);
  };
  const std::string streamed = stream(own, "");
  EXPECT_EQ(streamed, stream(own, "--filter one-euro --min-cutoff 4 --beta 64"));
  EXPECT_NE(streamed, stream(own, "--filter sg-causal"));
  EXPECT_EQ(stream(random_, ""), stream(random_, "--filter sg-causal")) << "no filter of its own: stream's default, sg-causal";
}

TEST_F(StreamCli, OfflineSgCausalEqualsTheStream) {
  // Both strictly causal with the running-median scale: the same frames give the same poses
  // (up to the GEMM's summation order at batch 1 vs batch N and the 9-digit text).
  PoseSequence s = synthetic_sequence(50);
  // Some occlusions, as a sensor would have them.
  for (int f = 5; f < 50; f += 7) s.confidence[PoseSequence::at(f, kLeftWrist)] = 0.0f;
  write_pose_csv(s, dir_ + "/s.csv", Convention::kNative);
  const PoseSequence as_read = read_pose_csv(dir_ + "/s.csv").sequence;
  std::ofstream(dir_ + "/s.txt") << stream_lines(as_read);
  ASSERT_EQ(run_command(denoise("--model " + shell_quote(random_) + " " + shell_quote(dir_ + "/s.csv") + " --out " + shell_quote(dir_ + "/off.csv") +
                                " --filter sg-causal --scale running-median"),
                        nullptr),
            0);
  ASSERT_EQ(sh(posemend_binary() + " stream --model " + shell_quote(random_) + " --filter sg-causal < " + shell_quote(dir_ + "/s.txt") + " > " +
               shell_quote(dir_ + "/on.txt") + " 2> /dev/null"),
            0);
  const PoseSequence off = read_pose_csv(dir_ + "/off.csv").sequence;
  std::istringstream lines(read_file(dir_ + "/on.txt"));
  std::string line;
  int f = 0;
  double worst = 0, worst_rot = 0;
  while (std::getline(lines, line)) {
    const StreamFrame on = parse_stream_csv_line(line, {"on", f + 1, 0});
    for (int j = 0; j < kJointCount; ++j) {
      worst = std::max(worst, (on.position_m[u(j)] - off.position_m[PoseSequence::at(f, j)]).norm());
      worst_rot = std::max(worst_rot, rotation_angle_between(on.rotation[u(j)], off.rotation[PoseSequence::at(f, j)]));
    }
    ++f;
  }
  EXPECT_EQ(f, 50);
  EXPECT_LT(worst, 1e-5);
  EXPECT_LT(worst_rot, 1e-4);
}

TEST_F(StreamCli, JsonPositionsOnlyInputGetsRotationsAndJsonOutput) {
  std::string text;
  for (int f = 0; f < 5; ++f) {
    text += "{\"joints\": [";
    for (int j = 0; j < kJointCount; ++j) {
      const Vec3& p = clean_.position_m[PoseSequence::at(f, j)];
      char buf[128];
      std::snprintf(buf, sizeof buf, "%s[%.9g, %.9g, %.9g, 1]", j ? "," : "", p.x(), p.y(), p.z());
      text += buf;
    }
    text += "]}\n";
  }
  text += "\n# a comment\n";
  std::ofstream(dir_ + "/j.txt") << text;
  ASSERT_EQ(sh(posemend_binary() + " stream --model " + shell_quote(identity_) + " --input-format json --filter none < " + shell_quote(dir_ + "/j.txt") + " > " +
               shell_quote(dir_ + "/j.out") + " 2> /dev/null"),
            0);
  std::istringstream lines(read_file(dir_ + "/j.out"));
  std::string line;
  int f = 0;
  while (std::getline(lines, line)) {
    const nlohmann::json doc = nlohmann::json::parse(line);
    ASSERT_EQ(doc["joints"].size(), u(kJointCount));
    ASSERT_EQ(doc["joints"][0].size(), 8u);
    const StreamFrame fr = parse_stream_json_line(line, {"j.out", f + 1, 0});
    // Identity model: positions come back (the running-median scale cancels in decode).
    EXPECT_LT((fr.position_m[kLeftWrist] - clean_.position_m[PoseSequence::at(f, kLeftWrist)]).norm(), 1e-5);
    ++f;
  }
  EXPECT_EQ(f, 5);
}

// Issue 15: one frame with a value of 1e38 poisoned 7 frames with sg-causal and every later one
// with One Euro. Now such frames get one located error each and the output is exactly that of the
// valid frames alone (the refused frames never touched the state).
TEST_F(StreamCli, ImplausibleFramesAreRefusedAndDoNotPoisonTheFrames) {
  const PoseSequence s = synthetic_sequence(30);
  const std::string valid = stream_lines(s);
  std::string mixed;
  std::istringstream lines(valid);
  std::string line;
  int n = 0;
  std::vector<std::string> bad;
  while (std::getline(lines, line)) {
    mixed += line + "\n";
    if (++n == 10) {
      // The waist 1e6 m away, then a value of 1e38.
      bad.push_back("1e6" + line.substr(line.find(',')));
      bad.push_back(line.substr(0, line.find(',') + 1) + "1e38" + line.substr(line.find(',', line.find(',') + 1)));
      for (const std::string& b : bad) mixed += b + "\n";
    }
  }
  std::ofstream(dir_ + "/valid.txt") << valid;
  std::ofstream(dir_ + "/mixed.txt") << mixed;
  for (const char* filter : {"sg-causal", "one-euro"}) {
    const std::string run = posemend_binary() + " stream --model " + shell_quote(random_) + " --filter " + filter;
    ASSERT_EQ(sh(run + " < " + shell_quote(dir_ + "/valid.txt") + " > " + shell_quote(dir_ + "/a.txt") + " 2> /dev/null"), 0) << filter;
    EXPECT_EQ(sh(run + " < " + shell_quote(dir_ + "/mixed.txt") + " > " + shell_quote(dir_ + "/b.txt") + " 2> " + shell_quote(dir_ + "/err.txt")), 1) << filter;
    const std::string err = read_file(dir_ + "/err.txt");
    EXPECT_NE(err.find("stdin:11:1: error: joint 'waist' position (1e+06, "), std::string::npos) << err;
    EXPECT_NE(err.find("stdin:12:1: error: joint 'waist' position ("), std::string::npos) << err;
    EXPECT_NE(err.find("stream: 30 frames, 2 line(s) rejected"), std::string::npos) << err;
    const std::string out = read_file(dir_ + "/b.txt");
    EXPECT_EQ(out.find("nan"), std::string::npos) << filter;
    EXPECT_EQ(out, read_file(dir_ + "/a.txt")) << filter;
  }
}

TEST_F(StreamCli, AnOverlongLineIsRefusedAndTheStreamGoesOn) {
  const PoseSequence s = synthetic_sequence(12);
  const std::string valid = stream_lines(s);
  // Line 6 is 2 MiB of digits and commas, beyond the 1 MiB bound.
  std::string huge(std::size_t{2} << 20, '1');
  for (std::size_t i = 1; i < huge.size(); i += 2) huge[i] = ',';
  std::string mixed;
  std::istringstream lines(valid);
  std::string line;
  for (int n = 1; std::getline(lines, line); ++n) {
    mixed += line + "\n";
    if (n == 5) mixed += huge + "\n";
  }
  std::ofstream(dir_ + "/valid.txt") << valid;
  std::ofstream(dir_ + "/mixed.txt") << mixed;
  const std::string run = posemend_binary() + " stream --model " + shell_quote(random_) + " --filter none";
  ASSERT_EQ(sh(run + " < " + shell_quote(dir_ + "/valid.txt") + " > " + shell_quote(dir_ + "/a.txt") + " 2> /dev/null"), 0);
  EXPECT_EQ(sh(run + " < " + shell_quote(dir_ + "/mixed.txt") + " > " + shell_quote(dir_ + "/b.txt") + " 2> " + shell_quote(dir_ + "/err.txt")), 1);
  const std::string err = read_file(dir_ + "/err.txt");
  EXPECT_NE(err.find("stdin:6: error: the line is longer than 1048576 bytes; refused unread"), std::string::npos) << err;
  EXPECT_NE(err.find("stream: 12 frames, 1 line(s) rejected"), std::string::npos) << err;
  EXPECT_EQ(read_file(dir_ + "/b.txt"), read_file(dir_ + "/a.txt"));
}

TEST_F(StreamCli, UsageErrorsArePinned) {
  std::string out;
  EXPECT_EQ(run_command(posemend_binary() + " stream --model " + shell_quote(random_) + " --input-format xml < /dev/null", &out), 2);
  EXPECT_NE(out.find("posemend stream: --input-format: unknown format 'xml', expected csv or json"), std::string::npos) << out;
  EXPECT_EQ(run_command(posemend_binary() + " stream --model " + shell_quote(random_) + " --filter sg < /dev/null", &out), 2);
  EXPECT_NE(out.find("posemend stream: --filter: unknown filter 'sg', expected none, sg-causal, one-euro"), std::string::npos) << out;
  // Without --model the default model is used (tests/test_default_model.cpp); $POSEMEND_MODEL
  // naming no file is an input error.
  EXPECT_EQ(run_command("POSEMEND_MODEL=" + shell_quote(dir_ + "/none.pmd") + " " + posemend_binary() + " stream < /dev/null", &out), 1);
  EXPECT_NE(out.find("none.pmd: error: no such file (named by $POSEMEND_MODEL)"), std::string::npos) << out;
  EXPECT_EQ(run_command(posemend_binary() + " stream --model " + shell_quote(random_) + " < /dev/null", &out), 0);
  EXPECT_NE(out.find("stream: 0 frames, 0 line(s) rejected; no latency to report"), std::string::npos) << out;
}

}  // namespace
}  // namespace posemend::test_denoise

namespace posemend::test_denoise {

// The One Euro filter of the live path runs at the rate the frames arrive at: with stream_fps =
// 15 it equals the filter at 15 Hz applied to the unfiltered stream, and the default (the
// model's 30 Hz) is a different filter.
TEST(StreamDenoiserOneEuro, CutoffsFollowTheStreamRate) {
  const PoseSequence s = test::walking_figure(60, 15.0);
  const test::TempDir tmp("stream_one_euro");
  const std::string path = tmp / "model.h5";
  save_model(path, test::fitted_resnet_file(s, 64, 7, 3));
  const Denoiser d = Denoiser::load(path);
  ASSERT_EQ(d.fps(), 30.0);
  FilterSettings none, euro;
  euro.kind = FilterSettings::Kind::kOneEuro;
  euro.one_euro = {2.0, 0.5, 1.0};
  auto run = [&](const FilterSettings& f, double fps) {
    StreamDenoiser stream(d, f, fps);
    std::vector<Vec3> pos(static_cast<std::size_t>(s.frames * kJointCount));
    std::vector<Quat> rot(pos.size());
    for (int f0 = 0; f0 < s.frames; ++f0) {
      const std::size_t at = PoseSequence::at(f0, 0);
      stream.push(&s.position_m[at], &s.rotation[at], &s.confidence[at], &pos[at],
                  &rot[at]);
    }
    return pos;
  };
  const std::vector<Vec3> raw = run(none, 0);
  OneEuroFilter reference(kJointCount, 15.0, euro.one_euro);
  std::vector<Vec3> expected(raw.size());
  for (int f = 0; f < s.frames; ++f) {
    std::array<double, kJointCount * 3> xyz{}, out{};
    std::array<std::uint8_t, kJointCount> valid{}, out_valid{};
    valid.fill(1);
    for (int j = 0; j < kJointCount; ++j)
      for (int c = 0; c < 3; ++c) xyz[static_cast<std::size_t>(j * 3 + c)] = raw[static_cast<std::size_t>(PoseSequence::at(f, j))][c];
    reference.push(xyz, valid, out, out_valid);
    for (int j = 0; j < kJointCount; ++j)
      expected[static_cast<std::size_t>(PoseSequence::at(f, j))] =
          Vec3(out[static_cast<std::size_t>(j * 3)], out[static_cast<std::size_t>(j * 3 + 1)], out[static_cast<std::size_t>(j * 3 + 2)]);
  }
  const std::vector<Vec3> at15 = run(euro, 15.0), at_model = run(euro, 0);
  double worst15 = 0, worst_model = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    worst15 = std::max(worst15, (at15[i] - expected[i]).norm());
    worst_model = std::max(worst_model, (at_model[i] - expected[i]).norm());
  }
  EXPECT_EQ(worst15, 0.0);
  EXPECT_GT(worst_model, 1e-3);  // metres: the 30 Hz filter lags differently
}

}  // namespace posemend::test_denoise

namespace posemend::test_denoise {

// The class's own contract (for the C API and other callers that skip the text parsers): a
// frame beyond the limit or with a non-finite value is refused with std::invalid_argument and
// the state unchanged, so the frames after it come out as if it had never been pushed.
TEST(StreamDenoiserGuard, RefusesImplausibleFramesWithTheStateUnchanged) {
  const PoseSequence s = test::walking_figure(20, 30.0);
  const test::TempDir tmp("stream_guard");
  const std::string path = tmp / "model.h5";
  save_model(path, test::fitted_resnet_file(s, 64, 7, 3));
  const Denoiser d = Denoiser::load(path);
  for (const auto kind : {FilterSettings::Kind::kSgCausal, FilterSettings::Kind::kOneEuro}) {
    FilterSettings f;
    f.kind = kind;
    StreamDenoiser clean(d, f), guarded(d, f);
    std::array<Vec3, kJointCount> a{}, b{};
    std::array<Quat, kJointCount> ra, rb;
    for (int fr = 0; fr < s.frames; ++fr) {
      const std::size_t at = PoseSequence::at(fr, 0);
      if (fr == 8) {
        std::array<Vec3, kJointCount> far;
        std::copy(&s.position_m[at], &s.position_m[at] + kJointCount, far.begin());
        far[kLeftWrist] = Vec3(1e6, 0, 0);
        EXPECT_THROW(guarded.push(far.data(), &s.rotation[at], &s.confidence[at], b.data(), rb.data()), std::invalid_argument);
        far[kLeftWrist] = Vec3(std::nan(""), 0, 0);
        EXPECT_THROW(guarded.push(far.data(), &s.rotation[at], &s.confidence[at], b.data(), rb.data()), std::invalid_argument);
      }
      EXPECT_EQ(clean.push(&s.position_m[at], &s.rotation[at], &s.confidence[at], a.data(), ra.data()), StreamPushResult::kOk);
      EXPECT_EQ(guarded.push(&s.position_m[at], &s.rotation[at], &s.confidence[at], b.data(), rb.data()), StreamPushResult::kOk);
      for (int j = 0; j < kJointCount; ++j) ASSERT_EQ(a[static_cast<std::size_t>(j)], b[static_cast<std::size_t>(j)]) << fr;
    }
  }
}

// A skeleton within the limits but a few 1e-40 m in size makes the running-median scale so small
// that the next normal frame's features overflow float: before the guard, that gave NaN for the
// filter's window (sg-causal) or for ever (One Euro). Now those frames are dropped (the last answer
// is repeated) and every output stays finite, back to normal once the median recovers.
TEST(StreamDenoiserGuard, NonFiniteFeaturesAreDroppedAndNeverReachTheFilter) {
  const PoseSequence s = test::walking_figure(30, 30.0);
  const test::TempDir tmp("stream_tiny");
  const std::string path = tmp / "model.h5";
  save_model(path, test::fitted_resnet_file(s, 64, 7, 3, "running-median"));
  const Denoiser d = Denoiser::load(path);
  for (const auto kind : {FilterSettings::Kind::kSgCausal, FilterSettings::Kind::kOneEuro}) {
    FilterSettings f;
    f.kind = kind;
    StreamDenoiser stream(d, f);
    int dropped = 0, answered_after = 0;
    for (int fr = 0; fr < s.frames; ++fr) {
      const std::size_t at = PoseSequence::at(fr, 0);
      std::array<Vec3, kJointCount> in;
      std::copy(&s.position_m[at], &s.position_m[at] + kJointCount, in.begin());
      if (fr < 3)
        for (Vec3& p : in) p *= 1e-40;
      std::array<Vec3, kJointCount> out;
      std::array<Quat, kJointCount> rot;
      const StreamPushResult r = stream.push(in.data(), &s.rotation[at], &s.confidence[at], out.data(), rot.data());
      dropped += r == StreamPushResult::kDropped ? 1 : 0;
      for (int j = 0; j < kJointCount; ++j) {
        ASSERT_TRUE(out[static_cast<std::size_t>(j)].allFinite()) << "frame " << fr;
        ASSERT_TRUE(rot[static_cast<std::size_t>(j)].coeffs().allFinite()) << "frame " << fr;
      }
      if (fr >= 10) {
        EXPECT_EQ(r, StreamPushResult::kOk) << fr;
        // Back on the body (the random model moves joints, but not by kilometres).
        answered_after += (out[kWaist] - s.position_m[at]).norm() < 10.0 ? 1 : 0;
      }
    }
    EXPECT_GE(dropped, 1);  // the frames whose features overflowed
    EXPECT_EQ(answered_after, s.frames - 10);
  }
}

}  // namespace posemend::test_denoise
