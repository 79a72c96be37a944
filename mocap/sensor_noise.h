// A sensor-realistic noise model, beside the paper's (mocap/noise.h), fitted to real Kinect
// recordings (`posemend fit-noise`, configs/noise/kinect_v1_msr.json). Where the paper's model
// draws each frame independently, a sensor's errors persist and are correlated:
//  - occlusion is a per-joint two-state process in time whose run lengths follow a fitted
//    distribution (a real occluded joint stays lost for several frames), with per-joint rates;
//  - a child is lost with its parent with a fitted probability, and whole limbs drop out;
//  - bursts lose many joints at once (of a few kinds: the legs, the head with an arm), groups lose
//    the pairs and triples the sensor loses together (a hip with the arm of its side);
//  - positional jitter is temporally correlated (AR(1) or AR(2) per axis), correlated between a
//    joint and its parent, with a per-joint amplitude that grows with depth where the data
//    supports it;
//  - bone lengths jitter per frame.
//
// It works in world space on a whole PoseSequence, in time order, so the corrupted sequence is
// then encoded by the same pose pipeline as the clean one. Randomness is counter-based
// (mocap/noise.h noise_rng): the draws of sequence `sequence_key` are a pure function of
// (seed, sequence_key, frame, joint, what is drawn) and never of threads or call chunking, so a
// prepared file has the same bytes at any thread count.
//
// This header is the contract that `prepare`, `evaluate` and `fit-noise` build on; see
// sensor_noise.cpp for the process definitions.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "mocap/kinect17.h"
#include "mocap/noise.h"

namespace posemend {

// One set of joints a sensor loses together (SensorNoiseParams::group_patterns).
struct SensorGroupPattern {
  std::vector<int> joints;  // distinct Kinect17 joints, 1..16 (not the waist), none the parent of another
  double weight = 0;        // relative frequency among the patterns, >= 0
};

// One kind of burst (SensorNoiseParams::burst_kinds).
struct SensorBurstKind {
  double weight = 0;                            // relative frequency among the kinds, >= 0
  std::array<double, kJointCount> joint_prob{};  // P(the burst takes joint j), 0 for the waist
};

// Parameters of the sensor noise. Joint-indexed arrays are in Kinect17 order (kJointCount = 17);
// the waist (joint 0) is the root and is never occluded.
//
// The sampler (sensor_noise.cpp) aims at occlusion_rate and chain_coupling as the marginal and
// conditional probabilities it produces: it derives each joint's own start probability and its
// probability of following a parent's run from them, assuming the sources are independent.
// `fit-noise` then refines the stored values by simulation so that the simulated statistics
// match the measured ones; the stored values can therefore differ slightly from the measured
// figures (fit-noise prints both). Units: frames are at `fps`, the rate the
// parameters were fitted at; a sequence at another rate has its run lengths and AR(1)
// correlation converted to its own rate.
struct SensorNoiseParams {
  double fps = 15.0;  // the rate the parameters describe
  // Occlusion: the stationary probability that joint j is occluded in a frame.
  std::array<double, kJointCount> occlusion_rate{};
  // Run lengths of an occlusion, in frames at `fps`: P(run = k) for k = 1..run_length_pmf.size()
  // (sums to 1; the last entry is the tail ">= size").
  std::vector<double> run_length_pmf;
  // Mean length of the runs in the tail entry (>= run_length_pmf.size()), frames at `fps`; a tail
  // run is size + a geometric excess with this mean. 0 = tail runs are exactly size frames long.
  double run_length_tail_mean = 0.0;
  // P(child occluded | parent occluded in the same frame), per child joint (the parent is
  // kinect17's parent of j); 0 for the waist.
  std::array<double, kJointCount> chain_coupling{};
  // Probability per frame that a whole limb (arm from the shoulder, leg from the hip) starts a
  // dropout, and that dropout's run length is drawn from run_length_pmf.
  double limb_dropout_rate = 0.0;
  // Per limb (kSensorLimbs order: left arm, right arm, left leg, right leg), the factor its
  // dropout probability is limb_dropout_rate times.
  std::array<double, 4> limb_dropout_factor{1.0, 1.0, 1.0, 1.0};
  // Bursts: the sensor losing several joints at once anywhere on the body (the subject turned
  // sideways, a bad depth frame). Per frame, a burst starts with probability burst_rate and lasts
  // a run drawn from run_length_pmf; at its start each joint joins it with probability
  // burst_joint_prob[j] (0 for the waist).
  double burst_rate = 0.0;
  std::array<double, kJointCount> burst_joint_prob{};
  // A burst that takes fewer joints than this takes none (bursts are then the frames with many
  // joints lost, and the pairs and triples are the groups'). 0 = every burst counts (the original).
  int burst_min_joints = 0;
  // Burst kinds: when not empty, a burst is kind k with probability weight_k / (sum of the
  // weights), and each joint joins it with the kind's joint_prob instead of burst_joint_prob (then
  // unused). The sensor's bursts are of a few kinds (the legs; the head with one arm), which one
  // set of independent joins mixes (the neck with the knees). Empty = burst_joint_prob, exactly.
  std::vector<SensorBurstKind> burst_kinds;
  // Groups: the pairs and triples a sensor loses together (both hips, a hip and a shoulder, both
  // shoulders), which independent processes give too rarely. Per frame a group starts with
  // probability group_rate and lasts a run drawn from run_length_pmf; at its start it takes k
  // distinct joints, k = 2 + i with probability group_size_pmf[i], drawn one after another with
  // weights group_joint_weight[j] (normalised over the joints not yet taken; the waist's is 0).
  // group_rate 0 = no groups (nothing is drawn: the model without them, exactly).
  double group_rate = 0.0;
  std::vector<double> group_size_pmf;  // sums to 1 when group_rate > 0
  std::array<double, kJointCount> group_joint_weight{};
  // Group patterns: when not empty, a group takes one of these sets of joints, pattern k with
  // probability weight_k / (sum of the weights), instead of group_size_pmf and group_joint_weight's
  // draws (which are then unused). The sensor's pairs are structured (a hip with the arm on its
  // own side, both hips, both shoulders), which joints drawn one after another by weight are not.
  // Empty = the weights' draws above, exactly.
  std::vector<SensorGroupPattern> group_patterns;
  // Positional jitter: AR(1) per axis, x_t = rho * x_{t-1} + sqrt(1 - rho^2) * sigma * n_t (or the
  // AR(2) of jitter_rho2, mixed along the chain by jitter_parent_correlation), with
  // sigma_j(depth) = jitter_sigma_m[j] * (1 + jitter_depth_slope * (depth_m - jitter_ref_depth_m)).
  // Depth is the camera distance; corrupt_sequence_sensor places a virtual sensor in front of the
  // sequence (facing -z, the subject facing +z) with the sequence's mean waist at
  // jitter_ref_depth_m, so depth_m = jitter_ref_depth_m - (z - mean waist z).
  std::array<double, kJointCount> jitter_sigma_m{};
  double jitter_rho = 0.0;              // lag-1 coefficient at `fps`, [0, 1) (any sign with jitter_rho2)
  // An AR(2) instead: x_t = rho x_{t-1} + rho2 x_{t-2} + e_t, scaled to the variance sigma^2. A pair
  // of complex poles gives the mid-band power of a sensor's skeleton fit, which no AR(1) gives. It
  // must be stationary with poles that are complex or real in [0, 1), so that the process has an
  // equivalent at another frame rate (the same poles in seconds). 0 = the AR(1) above, exactly.
  double jitter_rho2 = 0.0;
  // A white share w in [0, 1): the unit process is sqrt(1 - w) times the AR process plus sqrt(w)
  // times white noise (the sensor's frame-to-frame noise on top of its slower wander). 0 = none.
  double jitter_white_share = 0.0;
  // Neighbouring joints jitter together: joint j's unit process is sqrt(1 - c^2) times its own plus
  // c times its parent's (the waist's is its own), so a joint and its parent correlate by c, their
  // bone spreads less, and each joint keeps its sigma and its spectrum. [0, 1); 0 = independent.
  double jitter_parent_correlation = 0.0;
  double jitter_depth_slope = 0.0;      // per metre
  double jitter_ref_depth_m = 2.5;
  // Bone-length jitter: each non-waist joint is moved along its bone so the bone's length is
  // multiplied by (1 + e), e ~ N(0, bone_length_sigma^2) per frame.
  double bone_length_sigma = 0.0;

  // (Reading and writing it as JSON lives in train/noise_config.h: mocap depends on Eigen only.)
  // Throws std::invalid_argument naming the first field out of range.
  void validate() const;
};

// Whether (rho, rho2) is a jitter AR(2) SensorNoiseParams accepts: stationary, with complex poles
// or real poles in [0, 1).
bool sensor_jitter_ar2_valid(double rho, double rho2);

// The limbs a whole-limb dropout takes: each arm from the shoulder, each leg from the hip.
inline constexpr std::array<std::array<int, 3>, 4> kSensorLimbs = {{{kLeftShoulder, kLeftElbow, kLeftWrist},
                                                                   {kRightShoulder, kRightElbow, kRightWrist},
                                                                   {kLeftHip, kLeftKnee, kLeftAnkle},
                                                                   {kRightHip, kRightKnee, kRightAnkle}}};

// Corrupts one whole sequence in time order. `out` is resized to `clean` (may alias it).
// Occluded joints get confidence 0, position (0, 0, 0) and the identity rotation, as a Kinect
// reports them (and so do joints whose confidence is 0 in `clean`; an untracked waist is left
// as it is); jitter moves positions only (rotations are left as they are). `masks`, when not
// empty, holds one entry per frame and receives the occlusion mask (bit i = feature joint i,
// i.e. Kinect17 joint i + 1) and the jittered joints.
void corrupt_sequence_sensor(const PoseSequence& clean, PoseSequence& out, const SensorNoiseParams& params,
                             std::uint64_t seed, std::uint64_t sequence_key, std::span<RowCorruption> masks = {});

// The occlusion process alone: one mask per frame (bit i = feature joint i), for `frames` frames
// at `fps`. Used to hide joints that a real sensor did track (the honest Kinect analog).
std::vector<std::uint16_t> sample_occlusion_masks(int frames, double fps, const SensorNoiseParams& params,
                                                  std::uint64_t seed, std::uint64_t sequence_key);

}  // namespace posemend
