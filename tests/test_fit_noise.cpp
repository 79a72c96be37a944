// posemend fit-noise (train/fit_noise.h): known parameters are recovered from a simulation, the
// fit to the real MSR Action3D recordings simulates back to the measured statistics, and the
// command writes the JSON that prepare reads.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <map>

#include "mocap/pose_csv.h"
#include "support/test_support.h"
#include "support/walking_figure.h"
#include "train/fit_noise.h"
#include "train/noise_config.h"

namespace test_fit_noise {

using namespace posemend;

namespace {

std::size_t uj(int j) { return static_cast<std::size_t>(j); }

SensorNoiseParams known_params() {
  SensorNoiseParams p;
  p.fps = 15;
  for (int j = 1; j < kJointCount; ++j) p.occlusion_rate[uj(j)] = 0.03 + 0.003 * j;
  p.chain_coupling[kLeftWrist] = p.chain_coupling[kRightWrist] = 0.6;
  p.run_length_pmf = {0.45, 0.2, 0.12, 0.08, 0.05, 0.1};
  p.run_length_tail_mean = 4;
  for (int j = 0; j < kJointCount; ++j) p.jitter_sigma_m[uj(j)] = 0.004 + 0.0002 * j;
  // An AR(2) with complex poles (radius 0.63, a resonance at 0.21 cycles per frame), correlated
  // along the chain.
  p.jitter_rho = 0.3;
  p.jitter_rho2 = -0.4;
  p.jitter_parent_correlation = 0.5;
  // Groups: pairs (and some triples) of hips and shoulders lost together.
  p.group_rate = 0.01;
  p.group_size_pmf = {0.8, 0.2};
  p.group_joint_weight[kLeftHip] = 3;
  p.group_joint_weight[kRightHip] = p.group_joint_weight[kLeftShoulder] = p.group_joint_weight[kRightShoulder] = 1;
  return p;
}

// "Recordings" made by the model itself: a still pose per recording, corrupted.
std::vector<NoiseRecording> simulated_recordings(const SensorNoiseParams& p, int count, int frames) {
  // (Each recording is one still pose; 30 x 1200 frames keep the fit's own spread well inside 10%.)
  std::vector<NoiseRecording> out;
  const PoseSequence walk = test::walking_figure(count, 15);
  for (int r = 0; r < count; ++r) {
    PoseSequence still;
    still.fps = 15;
    still.resize(frames);
    for (int f = 0; f < frames; ++f)
      for (int j = 0; j < kJointCount; ++j) {
        still.position_m[PoseSequence::at(f, j)] = walk.position_m[PoseSequence::at(r, j)] + Vec3(0, 0, -2.5);
        still.confidence[PoseSequence::at(f, j)] = 1;
      }
    NoiseRecording rec;
    rec.name = "sim" + std::to_string(r);
    corrupt_sequence_sensor(still, rec.sequence, p, 99, static_cast<std::uint64_t>(r));
    rec.no_skeleton.assign(static_cast<std::size_t>(frames), 0);
    out.push_back(std::move(rec));
  }
  return out;
}

}  // namespace

TEST(FitNoise, RecoversKnownParametersFromASimulation) {
  const SensorNoiseParams truth = known_params();
  const std::vector<NoiseRecording> recs = simulated_recordings(truth, 30, 1200);
  const NoiseFit fit = fit_sensor_noise(recs);
  const NoiseStatistics sim = simulate_noise_statistics(recs, fit.params, 777, 8);
  std::cout << sensor_noise_to_json(fit.params).dump() << "\n" << format_noise_comparison(fit.measured, sim, fit.params);
  for (int j = 1; j < kJointCount; ++j)
    EXPECT_NEAR(fit.params.occlusion_rate[uj(j)], truth.occlusion_rate[uj(j)], 0.15 * truth.occlusion_rate[uj(j)]) << kJointNames[uj(j)];
  for (int j = 0; j < kJointCount; ++j)
    EXPECT_NEAR(fit.params.jitter_sigma_m[uj(j)], truth.jitter_sigma_m[uj(j)], 0.1 * truth.jitter_sigma_m[uj(j)]) << kJointNames[uj(j)];
  EXPECT_NEAR(fit.params.jitter_rho, truth.jitter_rho, 0.08);
  EXPECT_NEAR(fit.params.jitter_rho2, truth.jitter_rho2, 0.08);
  EXPECT_NEAR(fit.params.jitter_parent_correlation, truth.jitter_parent_correlation, 0.1);
  EXPECT_LT(fit.params.bone_length_sigma, 0.005);  // the truth has none
  // (The truth's groups are not recovered: with these high own rates the frames with 2 or 3
  // chain roots are no more than independent joints give, so the fit has no groups, and every
  // figure still comes back within 10%.)
  EXPECT_NEAR(fit.params.run_length_pmf[0], truth.run_length_pmf[0], 0.05);
  // The model can express this data exactly, so every checked figure comes back within 10%
  // (against a simulation 8x the data, so that it measures the fit, not the sampling spread).
  for (const NoiseComparison& c : compare_noise_statistics(fit.measured, sim))
    if (c.checked) {
      EXPECT_LE(c.relative_error(), 0.10) << c.group << " " << c.name << ": " << c.measured << " vs " << c.simulated;
    }
}

TEST(FitNoise, MsrActionFitSimulatesBackWithinTenPercent) {
  POSEMEND_REQUIRE_SHARED(msr, "data/kinect/msr-action3d");
  const auto recs = read_noise_recordings(msr, test::source_dir() + "/configs/skeletons/msr_action3d.tsv");
  ASSERT_EQ(recs.size(), 567u);
  const NoiseFit fit = fit_sensor_noise(recs);
  // The fitted model against the data, with a simulation 8x the data so that the comparison
  // measures the model rather than the simulation's own sampling spread.
  const NoiseStatistics sim = simulate_noise_statistics(recs, fit.params, 777, 8);
  std::cout << format_noise_comparison(fit.measured, sim, fit.params);
  EXPECT_EQ(fit.measured.frames, 22365);  // 23,478 frames less 1,113 without a skeleton
  // Issue 11's floor: every figure with the support for a 10% comparison (README, "The sensor
  // noise model") within 10%. (The groups as patterns of joints and the bursts as kinds brought
  // the last three in: frames with exactly 3 occluded joints, P(left elbow | left shoulder) and
  // the mean co-occlusion.)
  int checked = 0, within = 0;
  for (const NoiseComparison& c : compare_noise_statistics(fit.measured, sim))
    if (c.checked) {
      ++checked;
      within += c.relative_error() <= 0.10 ? 1 : 0;
      EXPECT_LE(c.relative_error(), 0.10) << c.group << " " << c.name << ": " << c.measured << " vs " << c.simulated;
    }
  EXPECT_EQ(checked, 49);
  EXPECT_GE(within, 49);
  // The structure the two fitted: the groups are patterns, among them a hip with the elbow of its
  // own side, and the bursts are kinds, one of them the legs without the head.
  ASSERT_FALSE(fit.params.group_patterns.empty());
  ASSERT_FALSE(fit.params.burst_kinds.empty());
  bool left_elbow_hip = false, legs = false;
  for (const SensorGroupPattern& g : fit.params.group_patterns)
    left_elbow_hip = left_elbow_hip || g.joints == std::vector<int>{kLeftElbow, kLeftHip};
  for (const SensorBurstKind& k : fit.params.burst_kinds)
    legs = legs || (k.joint_prob[kLeftKnee] > 0.5 && k.joint_prob[kRightKnee] > 0.5 && k.joint_prob[kHead] < 0.1);
  EXPECT_TRUE(left_elbow_hip);
  EXPECT_TRUE(legs);
}

namespace {

// The located error sensor_noise_from_json gives for a bad noise JSON, or "no error".
std::string error(nlohmann::json bad) {
  return test::input_error_of([&] { sensor_noise_from_json(&bad, "n.json"); });
}

// Occlusion by group patterns and burst kinds alone.
SensorNoiseParams pattern_params() {
  SensorNoiseParams p;
  p.run_length_pmf = {0.5, 0.3, 0.2};
  p.group_rate = 0.05;
  p.group_patterns = {{{kLeftElbow, kLeftHip}, 3.0}, {{kLeftShoulder, kRightShoulder, kRightHip}, 1.0}};
  p.burst_rate = 0.01;
  p.burst_min_joints = 4;
  SensorBurstKind legs, head_arm;
  legs.weight = 2;
  for (int j : {kLeftKnee, kLeftAnkle, kRightKnee, kRightAnkle}) legs.joint_prob[uj(j)] = 1;
  head_arm.weight = 1;
  for (int j : {kNeck, kHead, kRightShoulder, kRightElbow, kRightWrist}) head_arm.joint_prob[uj(j)] = 1;
  p.burst_kinds = {legs, head_arm};
  return p;
}

std::uint16_t bits(std::initializer_list<int> joints) {
  unsigned m = 0;
  for (int j : joints) m |= 1u << (j - 1);
  return static_cast<std::uint16_t>(m);
}

}  // namespace

TEST(FitNoise, GroupPatternsAndBurstKindsTakeTheirJointsTogether) {
  const SensorNoiseParams p = pattern_params();
  const auto masks = sample_occlusion_masks(200000, 15, p, 4, 0);
  EXPECT_EQ(masks, sample_occlusion_masks(200000, 15, p, 4, 0));  // deterministic
  const std::uint16_t pair = bits({kLeftElbow, kLeftHip}), triple = bits({kLeftShoulder, kRightShoulder, kRightHip});
  const std::uint16_t legs = bits({kLeftKnee, kLeftAnkle, kRightKnee, kRightAnkle});
  const std::uint16_t head_arm = bits({kNeck, kHead, kRightShoulder, kRightElbow, kRightWrist});
  // Every occluded frame is a union of whole patterns and whole kinds (nothing else is on), and
  // each comes at about its weight's share.
  std::map<std::uint16_t, long> seen;
  for (std::uint16_t m : masks) {
    bool ok = false;
    for (std::uint16_t g : {std::uint16_t{0}, pair, triple})
      for (std::uint16_t b : {std::uint16_t{0}, legs, head_arm}) ok = ok || m == (g | b);
    ASSERT_TRUE(ok) << m;
    ++seen[m];
  }
  const double pair_share = static_cast<double>(seen[pair]) / static_cast<double>(seen[pair] + seen[triple]);
  const double legs_share = static_cast<double>(seen[legs]) / static_cast<double>(seen[legs] + seen[head_arm]);
  EXPECT_NEAR(pair_share, 0.75, 0.03);
  EXPECT_NEAR(legs_share, 2.0 / 3, 0.04);
  // Written and read back, the same masks.
  const nlohmann::json j = sensor_noise_to_json(p);
  EXPECT_EQ(sample_occlusion_masks(20000, 15, sensor_noise_from_json(&j, "n.json"), 4, 0), sample_occlusion_masks(20000, 15, p, 4, 0));
  EXPECT_FALSE(j["occlusion"].contains("group_size_pmf"));  // unused with patterns
  EXPECT_EQ(j["occlusion"]["group_patterns"][0]["joints"], nlohmann::json({"left_elbow", "left_hip"}));
}

TEST(FitNoise, BadGroupPatternsAndBurstKindsAreLocatedErrors) {
  const nlohmann::json j = sensor_noise_to_json(pattern_params());
  EXPECT_EQ(error(j), "no error");
  auto expect = [](const nlohmann::json& bad, const std::string& want) { EXPECT_NE(error(bad).find(want), std::string::npos) << error(bad); };
  nlohmann::json bad = j;
  bad["occlusion"]["group_patterns"][1]["joints"][0] = "left_thumb";
  expect(bad, "n.json: error: /occlusion/group_patterns/1/joints: expected Kinect17 joint names other than the waist, got 'left_thumb'");
  bad = j;
  bad["occlusion"]["group_patterns"][0]["joints"] = {"left_hip", "left_hip"};
  expect(bad, "/occlusion/group_patterns/0/joints: 'left_hip' is named twice");
  bad = j;
  bad["occlusion"]["group_patterns"][0]["joints"] = {"left_hip", "left_knee"};
  expect(bad, "group_patterns/0/joints holds left_knee and its parent");
  bad = j;
  bad["occlusion"]["group_patterns"][0].erase("weight");
  expect(bad, "/occlusion/group_patterns/0/weight: missing");
  bad = j;
  bad["occlusion"]["group_patterns"][0]["size"] = 2;
  expect(bad, "/occlusion/group_patterns/0/size");
  bad = j;
  bad["occlusion"]["group_patterns"] = {1, 2};
  expect(bad, "/occlusion/group_patterns/0: expected an object");
  bad = j;
  bad["occlusion"]["burst_kinds"][1]["joint_prob"]["head"] = 1.5;
  expect(bad, "/occlusion/burst_kinds/1/joint_prob/head");
  bad = j;
  bad["occlusion"]["burst_kinds"][0]["weight"] = -1;
  expect(bad, "/occlusion/burst_kinds/0/weight");
  bad = j;
  bad["occlusion"]["burst_kinds"][0]["weight"] = 0;
  bad["occlusion"]["burst_kinds"][1]["weight"] = 0;
  expect(bad, "burst_kinds' weights must not be all 0");
}

TEST(FitNoise, CommandWritesJsonThatReadsBack) {
  const std::string dir = test::temp_dir("fit-noise");
  const SensorNoiseParams truth = known_params();
  // Two Kinect17 CSVs with confidences.
  const auto recs = simulated_recordings(truth, 2, 600);
  for (const auto& r : recs) write_pose_csv(r.sequence, dir + "/" + r.name + ".csv", Convention::kNative);
  std::string out;
  ASSERT_EQ(test::run_command(test::posemend_binary() + " fit-noise " + dir + " --out " + dir + "/n.json", &out), 0) << out;
  EXPECT_NE(out.find("within 10%"), std::string::npos) << out;
  const SensorNoiseParams p = read_sensor_noise_file(dir + "/n.json");
  EXPECT_NEAR(p.fps, 15, 1e-9);  // the CSVs' own rate
  // A folder without recordings is a located error, exit status 1, no output.
  std::filesystem::create_directories(dir + "/empty");
  EXPECT_EQ(test::run_command(test::posemend_binary() + " fit-noise " + dir + "/empty --out " + dir + "/m.json", &out), 1) << out;
  EXPECT_NE(out.find("empty: error: no MSR Action3D file"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/m.json"));
  std::filesystem::remove_all(dir);
}

}  // namespace test_fit_noise
