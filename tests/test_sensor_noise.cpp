// The sensor noise model (mocap/sensor_noise.h): determinism, the rates and run lengths it is
// asked for, the fps conversion, the occlusion encoding, the AR(1) jitter, and its JSON.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "mocap/sensor_noise.h"
#include "support/test_support.h"
#include "support/walking_figure.h"
#include "train/noise_config.h"

namespace test_sensor_noise {

using namespace posemend;

namespace {

std::size_t uj(int j) { return static_cast<std::size_t>(j); }

SensorNoiseParams simple_params() {
  SensorNoiseParams p;
  p.fps = 15;
  for (int j = 1; j < kJointCount; ++j) p.occlusion_rate[uj(j)] = 0.02 + 0.004 * j;
  p.run_length_pmf = {0.4, 0.2, 0.15, 0.1, 0.05, 0.1};
  p.run_length_tail_mean = 3;
  for (int j = 0; j < kJointCount; ++j) p.jitter_sigma_m[uj(j)] = 0.005;
  p.jitter_rho = 0.5;
  p.bone_length_sigma = 0.01;
  return p;
}

double pmf_mean(const SensorNoiseParams& p) {
  double m = 0;
  for (std::size_t k = 0; k < p.run_length_pmf.size(); ++k) m += p.run_length_pmf[k] * static_cast<double>(k + 1);
  return m + p.run_length_pmf.back() * p.run_length_tail_mean;
}

// Per-joint occluded share and mean run length of masks.
void measure(const std::vector<std::uint16_t>& masks, std::array<double, kJointCount>& rate, double& mean_run) {
  long runs = 0, frames_occ = 0;
  rate.fill(0);
  for (int j = 0; j < kFeatureJointCount; ++j) {
    int run = 0;
    for (std::uint16_t m : masks) {
      const bool o = ((m >> j) & 1u) != 0;
      rate[uj(j + 1)] += o ? 1 : 0;
      if (o) ++run;
      else if (run > 0) {
        ++runs;
        frames_occ += run;
        run = 0;
      }
    }
  }
  for (double& r : rate) r /= static_cast<double>(masks.size());
  mean_run = static_cast<double>(frames_occ) / static_cast<double>(runs);
}

// A figure standing still for 50,000 frames at 15 fps, every joint at (0, 1, 0) and fully
// confident, so that what corrupt_sequence_sensor adds to it is the jitter alone.
PoseSequence still_sequence() {
  PoseSequence still;
  still.fps = 15;
  still.resize(50000);
  for (auto& x : still.position_m) x = Vec3(0, 1, 0);
  for (auto& c : still.confidence) c = 1;
  return still;
}

// The located error sensor_noise_from_json gives for a bad noise JSON, or "no error".
std::string error(nlohmann::json bad) {
  return test::input_error_of([&] { sensor_noise_from_json(&bad, "n.json"); });
}

}  // namespace

TEST(SensorNoise, SameSeedAndKeySameNoiseOtherKeyOther) {
  const PoseSequence clean = test::walking_figure(300, 30);
  const SensorNoiseParams p = simple_params();
  PoseSequence a, b, c;
  corrupt_sequence_sensor(clean, a, p, 7, 3);
  corrupt_sequence_sensor(clean, b, p, 7, 3);
  corrupt_sequence_sensor(clean, c, p, 7, 4);
  EXPECT_EQ(a.position_m, b.position_m);
  EXPECT_EQ(a.confidence, b.confidence);
  EXPECT_NE(a.position_m, c.position_m);
  // In place gives the same as out of place.
  PoseSequence in_place = clean;
  corrupt_sequence_sensor(in_place, in_place, p, 7, 3);
  EXPECT_EQ(in_place.position_m, a.position_m);
  // The masks of corrupt_sequence_sensor are sample_occlusion_masks' (the same process).
  std::vector<RowCorruption> rc(static_cast<std::size_t>(clean.frames));
  corrupt_sequence_sensor(clean, a, p, 7, 3, rc);
  const auto masks = sample_occlusion_masks(clean.frames, 30, p, 7, 3);
  for (int f = 0; f < clean.frames; ++f) ASSERT_EQ(rc[uj(f)].occluded, masks[uj(f)]) << f;
}

TEST(SensorNoise, ReproducesRatesAndRunLengthsOnLongSequences) {
  const SensorNoiseParams p = simple_params();
  const auto masks = sample_occlusion_masks(400000, 15, p, 1, 0);
  std::array<double, kJointCount> rate{};
  double mean_run = 0;
  measure(masks, rate, mean_run);
  for (int j = 1; j < kJointCount; ++j) EXPECT_NEAR(rate[uj(j)], p.occlusion_rate[uj(j)], 0.1 * p.occlusion_rate[uj(j)]) << kJointNames[uj(j)];
  EXPECT_NEAR(mean_run, pmf_mean(p), 0.1 * pmf_mean(p));
  // At 30 Hz the same seconds: runs twice as many frames, the same share of time.
  const auto masks30 = sample_occlusion_masks(800000, 30, p, 1, 0);
  std::array<double, kJointCount> rate30{};
  double mean_run30 = 0;
  measure(masks30, rate30, mean_run30);
  EXPECT_NEAR(mean_run30, 2 * pmf_mean(p), 0.1 * 2 * pmf_mean(p));
  for (int j = 1; j < kJointCount; ++j) EXPECT_NEAR(rate30[uj(j)], p.occlusion_rate[uj(j)], 0.1 * p.occlusion_rate[uj(j)]);
}

TEST(SensorNoise, ChildFollowsItsParentWithTheCouplingProbability) {
  SensorNoiseParams p = simple_params();
  p.occlusion_rate[kLeftElbow] = 0.05;
  p.occlusion_rate[kLeftWrist] = 0.06;
  p.chain_coupling[kLeftWrist] = 0.7;
  const auto masks = sample_occlusion_masks(400000, 15, p, 2, 0);
  long parent = 0, both = 0;
  for (std::uint16_t m : masks) {
    const bool e = ((m >> (kLeftElbow - 1)) & 1u) != 0, w = ((m >> (kLeftWrist - 1)) & 1u) != 0;
    parent += e ? 1 : 0;
    both += e && w ? 1 : 0;
  }
  EXPECT_NEAR(static_cast<double>(both) / static_cast<double>(parent), 0.7, 0.07);
}

TEST(SensorNoise, OccludedJointsAreZeroIdentityAndConfidenceZeroAndTheWaistNever) {
  SensorNoiseParams p = simple_params();
  for (int j = 1; j < kJointCount; ++j) p.occlusion_rate[uj(j)] = 0.3;
  p.limb_dropout_rate = 0.05;
  p.burst_rate = 0.05;
  p.burst_joint_prob.fill(0.5);
  p.burst_joint_prob[0] = 0;
  const PoseSequence clean = test::walking_figure(2000, 30);
  PoseSequence out;
  std::vector<RowCorruption> rc(static_cast<std::size_t>(clean.frames));
  corrupt_sequence_sensor(clean, out, p, 11, 5, rc);
  long occluded = 0;
  for (int f = 0; f < clean.frames; ++f) {
    const std::size_t w = PoseSequence::at(f, kWaist);
    EXPECT_GT(out.confidence[w], 0.0f);
    for (int j = 1; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      const bool o = ((rc[uj(f)].occluded >> (j - 1)) & 1u) != 0;
      if (!o) {
        ASSERT_GT(out.confidence[i], 0.0f);
        ASSERT_EQ(out.rotation[i].coeffs(), clean.rotation[i].coeffs()) << "jitter moves positions only";
        continue;
      }
      ++occluded;
      ASSERT_EQ(out.confidence[i], 0.0f);
      ASSERT_EQ(out.position_m[i], Vec3::Zero());
      ASSERT_EQ(out.rotation[i].coeffs(), Quat::Identity().coeffs());
    }
  }
  EXPECT_GT(occluded, 2000);
}

TEST(SensorNoise, JitterIsAnAr1WithTheAskedSigmaAndRho) {
  SensorNoiseParams p;
  p.run_length_pmf = {1.0};
  for (int j = 0; j < kJointCount; ++j) p.jitter_sigma_m[uj(j)] = 0.01;
  p.jitter_rho = 0.6;
  PoseSequence still = still_sequence();
  PoseSequence out;
  corrupt_sequence_sensor(still, out, p, 3, 1);
  double s2 = 0, s1 = 0;
  for (int f = 0; f < still.frames; ++f) {
    const double e = out.position_m[PoseSequence::at(f, kHead)].x();
    s2 += e * e;
    if (f > 0) s1 += e * out.position_m[PoseSequence::at(f - 1, kHead)].x();
  }
  EXPECT_NEAR(std::sqrt(s2 / still.frames), 0.01, 0.001);
  EXPECT_NEAR(s1 / s2, 0.6, 0.05);
}

TEST(SensorNoise, JsonRoundTripsAndBadValuesGetTheirPath) {
  const SensorNoiseParams p = simple_params();
  const nlohmann::json j = sensor_noise_to_json(p);
  const SensorNoiseParams q = sensor_noise_from_json(&j, "n.json");
  EXPECT_EQ(q.run_length_pmf, p.run_length_pmf);
  EXPECT_EQ(q.occlusion_rate, p.occlusion_rate);
  EXPECT_EQ(q.jitter_sigma_m, p.jitter_sigma_m);
  nlohmann::json bad = j;
  bad["occlusion"]["rate"]["left_hip"] = 1.5;
  EXPECT_NE(error(bad).find("n.json: error: /occlusion/rate/left_hip: expected a number in [0, 1]"), std::string::npos) << error(bad);
  bad = j;
  bad["occlusion"]["run_length_pmf"] = {0.5, 0.2};
  EXPECT_NE(error(bad).find("n.json: error: /occlusion/run_length_pmf: expected probabilities summing to 1"), std::string::npos) << error(bad);
  bad = j;
  bad["jitter"]["sigma"] = 1;
  EXPECT_NE(error(bad).find("n.json: error: /jitter/sigma: unknown key"), std::string::npos) << error(bad);
  bad = j;
  bad["occlusion"]["rate"]["waist"] = 0;
  EXPECT_NE(error(bad).find("/occlusion/rate/waist: unknown key"), std::string::npos) << error(bad);
}

// The AR(2) jitter: the asked sigma and the autocorrelation of x_t = rho x_{t-1} + rho2 x_{t-2} + e
// (r1 = rho / (1 - rho2), r2 = rho r1 + rho2), complex poles giving a negative lag-1 coefficient;
// and the chain correlation: a joint and its parent correlate by parent_correlation, their sigma
// and their spectrum unchanged. 50,000 frames per axis: the sampling spread of a correlation is
// about 1 / sqrt(50,000 / (1 + 2 sum r_k^2)) < 0.01, of an RMS under 1%; tolerances 0.03 and 5%.
TEST(SensorNoise, JitterIsAnAr2WithTheAskedSpectrumAndParentCorrelation) {
  SensorNoiseParams p;
  p.run_length_pmf = {1.0};
  for (int j = 0; j < kJointCount; ++j) p.jitter_sigma_m[uj(j)] = 0.01;
  p.jitter_rho = -0.3;
  p.jitter_rho2 = -0.5;
  p.jitter_parent_correlation = 0.6;
  PoseSequence still = still_sequence();
  PoseSequence out;
  corrupt_sequence_sensor(still, out, p, 3, 1);
  auto e = [&](int f, int j) { return out.position_m[PoseSequence::at(f, j)] - still.position_m[PoseSequence::at(f, j)]; };
  double s2 = 0, s1 = 0, s2lag = 0, parent = 0, parent2 = 0;
  for (int f = 0; f < still.frames; ++f) {
    const Vec3 x = e(f, kLeftElbow);
    s2 += x.squaredNorm();
    if (f > 0) s1 += x.dot(e(f - 1, kLeftElbow));
    if (f > 1) s2lag += x.dot(e(f - 2, kLeftElbow));
    parent += x.dot(e(f, kLeftShoulder));
    parent2 += e(f, kLeftShoulder).squaredNorm();
  }
  const double r1 = p.jitter_rho / (1 - p.jitter_rho2), r2 = p.jitter_rho * r1 + p.jitter_rho2;
  EXPECT_NEAR(std::sqrt(s2 / (3.0 * still.frames)), 0.01, 0.0005);
  EXPECT_NEAR(std::sqrt(parent2 / (3.0 * still.frames)), 0.01, 0.0005);
  EXPECT_NEAR(s1 / s2, r1, 0.03);
  EXPECT_NEAR(s2lag / s2, r2, 0.03);
  EXPECT_NEAR(parent / std::sqrt(s2 * parent2), 0.6, 0.03);
  // At 30 Hz the same poles in seconds: z -> z^(1/2), here radius sqrt(0.5) -> 0.5^(1/4) and the
  // angle halved; the variance is kept.
  const double radius = std::sqrt(-p.jitter_rho2), angle = std::acos(p.jitter_rho / (2 * radius));
  const double a1 = 2 * std::sqrt(radius) * std::cos(angle / 2), a2 = -radius;
  const double q1 = a1 / (1 - a2), q2 = a1 * q1 + a2;
  still.fps = 30;
  corrupt_sequence_sensor(still, out, p, 3, 2);
  s2 = s1 = s2lag = 0;
  for (int f = 2; f < still.frames; ++f) {
    s2 += e(f, kHead).squaredNorm();
    s1 += e(f, kHead).dot(e(f - 1, kHead));
    s2lag += e(f, kHead).dot(e(f - 2, kHead));
  }
  EXPECT_NEAR(std::sqrt(s2 / (3.0 * (still.frames - 2))), 0.01, 0.0005);
  EXPECT_NEAR(s1 / s2, q1, 0.03);
  EXPECT_NEAR(s2lag / s2, q2, 0.03);
}

TEST(SensorNoise, Ar2AndParentCorrelationJsonRoundTripAndAreChecked) {
  SensorNoiseParams p = simple_params();
  // Defaults: an older file's JSON is written as before, without the new keys.
  EXPECT_FALSE(sensor_noise_to_json(p)["jitter"].contains("rho2"));
  EXPECT_FALSE(sensor_noise_to_json(p)["jitter"].contains("parent_correlation"));
  p.jitter_rho = -0.3;
  p.jitter_rho2 = -0.5;
  p.jitter_parent_correlation = 0.4;
  const nlohmann::json j = sensor_noise_to_json(p);
  const SensorNoiseParams q = sensor_noise_from_json(&j, "n.json");
  EXPECT_NEAR(q.jitter_rho, -0.3, 1e-15);
  EXPECT_NEAR(q.jitter_rho2, -0.5, 1e-15);
  EXPECT_NEAR(q.jitter_parent_correlation, 0.4, 1e-15);
  nlohmann::json bad = j;
  bad["jitter"]["rho2"] = 0.5;  // with rho -0.3 a real pole of -0.87: no equivalent at another rate
  EXPECT_NE(error(bad).find("n.json: error: /jitter/rho2: expected rho and rho2 to make a stationary AR(2)"), std::string::npos)
      << error(bad);
  bad = j;
  bad["jitter"]["rho2"] = -1.5;
  EXPECT_NE(error(bad).find("n.json: error: /jitter/rho2: expected a number in [-1, 1]"), std::string::npos) << error(bad);
  bad = j;
  bad["jitter"].erase("rho2");  // an AR(1) again: rho must be in [0, 1)
  EXPECT_NE(error(bad).find("n.json: error: /jitter/rho: expected a number in [0, 0.999999]"), std::string::npos) << error(bad);
  bad = j;
  bad["jitter"]["parent_correlation"] = 1;
  EXPECT_NE(error(bad).find("n.json: error: /jitter/parent_correlation: expected a number in [0, 0.999999]"), std::string::npos)
      << error(bad);
}

// Groups: one at a time, each of its size, never a parent with its child; without own rates every
// frame has 0 or 2 occluded joints. Bad group settings are located JSON errors.
TEST(SensorNoise, GroupsTakeTheirSizeOfNonAdjacentJointsAndBadOnesAreLocated) {
  SensorNoiseParams p;
  p.run_length_pmf = {0.5, 0.3, 0.2};
  p.group_rate = 0.05;
  p.group_size_pmf = {1.0};
  p.group_joint_weight[kLeftHip] = p.group_joint_weight[kLeftKnee] = p.group_joint_weight[kRightShoulder] = 1;
  const auto masks = sample_occlusion_masks(100000, 15, p, 4, 0);
  long pairs = 0;
  for (std::uint16_t m : masks) {
    const int bits = __builtin_popcount(m);
    ASSERT_TRUE(bits == 0 || bits == 2) << m;
    pairs += bits == 2 ? 1 : 0;
    const bool hip = ((m >> (kLeftHip - 1)) & 1u) != 0, knee = ((m >> (kLeftKnee - 1)) & 1u) != 0;
    ASSERT_FALSE(hip && knee) << "a group never takes a parent with its child";
  }
  EXPECT_GT(pairs, 5000);
  const nlohmann::json j = sensor_noise_to_json(p);
  EXPECT_NEAR(sensor_noise_from_json(&j, "n.json").group_rate, 0.05, 1e-15);
  nlohmann::json bad = j;
  bad["occlusion"]["group_size_pmf"] = {0.5};
  EXPECT_NE(error(bad).find("n.json: error: /occlusion/group_size_pmf: expected probabilities summing to 1"), std::string::npos) << error(bad);
  bad = j;
  bad["occlusion"].erase("group_joint_weight");
  EXPECT_NE(error(bad).find("n.json: error: /occlusion/group_joint_weight: expected a weight > 0"), std::string::npos) << error(bad);
  bad = j;
  bad["occlusion"]["burst_min_joints"] = 17;
  EXPECT_NE(error(bad).find("n.json: error: /occlusion/burst_min_joints: expected an integer in [0, 16]"), std::string::npos) << error(bad);
}

// The noise file measured before the AR(2) jitter, the chain-correlated jitter and the burst sizes
// existed (configs/noise/kinect_v1_msr_2026-12.json, which the paper-era README figures and
// prepared files were made with) must give the same corruption as the code of that time: its new
// parameters default to the old model. The golden values were printed by the code of commit c5f4b2e
// (before the change). Tolerance 1e-12 m: the positions are O(1) m, so this admits only
// floating-point contraction differences between builds (~1e-16), while any change of a draw or of
// the process moves them by millimetres; the masks are integers and compared exactly.
TEST(SensorNoise, AnOldNoiseFileGivesTheOldCorruption) {
  const SensorNoiseParams p = read_sensor_noise_file(test::source_dir() + "/configs/noise/kinect_v1_msr_2026-12.json");
  const PoseSequence clean = test::walking_figure(400, 30);
  PoseSequence out;
  std::vector<RowCorruption> rc(static_cast<std::size_t>(clean.frames));
  corrupt_sequence_sensor(clean, out, p, 5, 9, rc);
  long occluded = 0;
  std::uint64_t mask_hash = 1469598103934665603ull;
  double sum = 0, weighted = 0;
  for (int f = 0; f < clean.frames; ++f) {
    mask_hash = (mask_hash ^ rc[uj(f)].occluded) * 1099511628211ull;
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      occluded += out.confidence[i] <= 0 ? 1 : 0;
      const Vec3 d = out.position_m[i] - (out.confidence[i] > 0 ? clean.position_m[i] : Vec3::Zero());
      sum += d.x() + d.y() + d.z();
      weighted += (1 + (f % 7) + j) * (d.x() - 2 * d.y() + 3 * d.z());
    }
  }
  const Vec3 head = out.position_m[PoseSequence::at(123, kHead)], knee = out.position_m[PoseSequence::at(321, kLeftKnee)];
  EXPECT_EQ(occluded, 308);
  EXPECT_EQ(mask_hash, 3223214404507137899ull);
  EXPECT_NEAR(sum, -0.91611029390868348, 1e-12);
  EXPECT_NEAR(weighted, 1.6354977818734719, 1e-12);
  EXPECT_NEAR(head.x(), -0.074793739623427724, 1e-12);
  EXPECT_NEAR(head.y(), 1.6919001728911367, 1e-12);
  EXPECT_NEAR(head.z(), 2.0833119895960914, 1e-12);
  EXPECT_NEAR(knee.x(), 0.026231039680138901, 1e-12);
  EXPECT_NEAR(knee.y(), 0.50449931094872391, 1e-12);
  EXPECT_NEAR(knee.z(), 5.4164261725690768, 1e-12);
}

}  // namespace test_sensor_noise
