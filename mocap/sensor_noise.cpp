#include "mocap/sensor_noise.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/error.h"

namespace posemend {

namespace {

using noise_rng::Generator;

// Stream ids of the sensor model's draws (the paper's model uses 1-4, the prepared split 99).
constexpr std::uint64_t kStreamOwn = 11;     // a joint's own occlusion runs (sub = joint)
constexpr std::uint64_t kStreamFollow = 12;  // following a parent's run (sub = joint)
constexpr std::uint64_t kStreamLimb = 13;    // whole-limb dropouts (sub = limb)
constexpr std::uint64_t kStreamJitter = 14;  // AR(1) jitter (sub = joint)
constexpr std::uint64_t kStreamBone = 15;    // bone-length jitter (sub = joint)
constexpr std::uint64_t kStreamBurst = 16;   // bursts (sub 0: starts, sub 1 + j: joint j joins)

std::size_t uj(int j) { return static_cast<std::size_t>(j); }

void check_unit(double p, const std::string& name) {
  if (!(p >= 0.0 && p <= 1.0)) throw std::invalid_argument("sensor noise: " + name + " must be in [0, 1], got " + std::to_string(p));
}
void check_nonneg(double v, const std::string& name) {
  if (!(v >= 0.0) || !std::isfinite(v))
    throw std::invalid_argument("sensor noise: " + name + " must be finite and >= 0, got " + std::to_string(v));
}

// Everything the samplers need, converted to the sequence's own frame rate.
struct Rates {
  double ratio = 1;                          // sequence fps / params fps
  std::vector<double> cdf;                   // run_length_pmf accumulated
  double tail_excess_p = 0;                  // geometric excess of tail runs: success probability
  std::array<double, kJointCount> start{};   // own-run start probability per visible frame
  std::array<double, kJointCount> follow{};  // probability of following a parent's run
  std::array<double, kJointCount> burst_join{};
  std::array<double, 4> limb_start{};
  double burst_start = 0;
  double rho = 0;
};

double mean_run_length(const SensorNoiseParams& p) {
  double m = 0;
  const std::size_t n = p.run_length_pmf.size();
  for (std::size_t k = 0; k < n; ++k) m += p.run_length_pmf[k] * static_cast<double>(k + 1);
  if (n > 0) m += p.run_length_pmf[n - 1] * p.run_length_tail_mean;
  return m;
}

// The stationary share of frames a semi-Markov process with start probability s per visible
// frame (after one forced visible frame) and mean run L spends occluded: L / (L + 1/s).
double start_probability(double rate, double mean_run) {
  if (rate <= 0 || mean_run <= 0) return 0;
  const double r = std::min(rate, 0.999);
  return std::min(1.0, r / (mean_run * (1 - r)));
}

Rates derive_rates(const SensorNoiseParams& p, double fps) {
  POSEMEND_CHECK(fps > 0, "sensor noise: the sequence's fps must be positive");
  Rates r;
  r.ratio = fps / p.fps;
  double acc = 0;
  for (double v : p.run_length_pmf) r.cdf.push_back(acc += v);
  if (p.run_length_tail_mean > 0) r.tail_excess_p = 1.0 / (1.0 + p.run_length_tail_mean);
  const double mean_run = mean_run_length(p);
  // A limb dropout covers its joints for a share of frames like any run process.
  std::array<double, kJointCount> limb_share{};
  for (std::size_t l = 0; l < kSensorLimbs.size(); ++l) {
    const double rate = p.limb_dropout_rate * p.limb_dropout_factor[l];
    r.limb_start[l] = rate / r.ratio;
    for (int j : kSensorLimbs[l]) limb_share[uj(j)] = rate * mean_run / (1 + rate * mean_run);
  }
  r.burst_start = p.burst_rate / r.ratio;
  const double burst_share = p.burst_rate > 0 ? p.burst_rate * mean_run / (1 + p.burst_rate * mean_run) : 0.0;
  for (int j = 1; j < kJointCount; ++j) {
    const int parent = kJointParent[uj(j)];
    const double rate = p.occlusion_rate[uj(j)];
    const double parent_rate = parent > 0 ? p.occlusion_rate[uj(parent)] : 0.0;
    // P(child | parent) = q + (1 - q) * rate  =>  q; then the own process supplies what the
    // parent's runs and the limb dropouts do not.
    const double q = parent_rate > 0 && rate < 1 ? std::clamp((p.chain_coupling[uj(j)] - rate) / (1 - rate), 0.0, 1.0) : 0.0;
    r.follow[uj(j)] = q;
    const double other = 1 - (1 - q * parent_rate) * (1 - limb_share[uj(j)]) * (1 - burst_share * p.burst_joint_prob[uj(j)]);
    const double own = other < 1 ? std::max(0.0, 1 - (1 - rate) / (1 - other)) : 0.0;
    r.start[uj(j)] = start_probability(own, mean_run) / r.ratio;
  }
  r.burst_join = p.burst_joint_prob;
  r.rho = std::pow(p.jitter_rho, 1.0 / r.ratio);
  return r;
}

// A run length in the sequence's frames: drawn at the params' rate, then scaled by the rate
// ratio with stochastic rounding (so the mean duration in seconds is kept).
int draw_run_length(Generator& g, const Rates& r) {
  const double u = g.uniform();
  std::size_t k = 0;
  while (k + 1 < r.cdf.size() && u >= r.cdf[k]) ++k;
  double len = static_cast<double>(k + 1);
  if (k + 1 == r.cdf.size() && r.tail_excess_p > 0) {
    // Geometric excess (number of failures before a success), by inversion.
    const double v = g.uniform_open();
    len += std::floor(std::log(v) / std::log1p(-r.tail_excess_p));
  }
  return std::max(1, static_cast<int>(std::floor(len * r.ratio + g.uniform())));
}

// A run process: occluded while `left` > 0; one forced visible frame after each run.
struct RunState {
  int left = 0;
  bool cooldown = false;
  // Advances one frame; returns whether this frame is occluded.
  bool step(Generator& g, double start, const Rates& r) {
    if (left == 0) {
      if (cooldown) {
        cooldown = false;
        return false;
      }
      if (!(start > 0 && g.uniform() < start)) return false;
      left = draw_run_length(g, r);
    }
    if (--left == 0) cooldown = true;
    return true;
  }
};

std::vector<std::uint16_t> occlusion_masks(int frames, const Rates& r, std::uint64_t seed, std::uint64_t sequence_key) {
  std::vector<std::uint16_t> masks(static_cast<std::size_t>(std::max(frames, 0)), 0);
  std::vector<Generator> own, follow, limb_gen;
  for (int j = 0; j < kJointCount; ++j) {
    own.emplace_back(noise_rng::key(seed, sequence_key, kStreamOwn, uj(j)));
    follow.emplace_back(noise_rng::key(seed, sequence_key, kStreamFollow, uj(j)));
  }
  for (std::size_t l = 0; l < kSensorLimbs.size(); ++l) limb_gen.emplace_back(noise_rng::key(seed, sequence_key, kStreamLimb, l));
  Generator burst_gen(noise_rng::key(seed, sequence_key, kStreamBurst, 0));
  std::vector<Generator> join;
  for (int j = 0; j < kJointCount; ++j) join.emplace_back(noise_rng::key(seed, sequence_key, kStreamBurst, 1 + uj(j)));
  RunState burst_state;
  std::array<bool, kJointCount> in_burst{};
  std::array<RunState, kJointCount> own_state{};
  std::array<RunState, 4> limb_state{};
  std::array<bool, kJointCount> following{}, was{}, now{};
  for (int f = 0; f < frames; ++f) {
    std::array<bool, kJointCount> limb_now{};
    for (std::size_t l = 0; l < kSensorLimbs.size(); ++l)
      if (limb_state[l].step(limb_gen[l], r.limb_start[l], r))
        for (int j : kSensorLimbs[l]) limb_now[uj(j)] = true;
    const bool burst_was = burst_state.left > 0;
    const bool burst_now = burst_state.step(burst_gen, r.burst_start, r);
    if (burst_now && !burst_was)
      for (int j = 1; j < kJointCount; ++j) in_burst[uj(j)] = join[uj(j)].uniform() < r.burst_join[uj(j)];
    now[0] = false;  // the waist is never occluded
    std::uint16_t mask = 0;
    for (int j = 1; j < kJointCount; ++j) {  // parents come before their children
      const int parent = kJointParent[uj(j)];
      const bool parent_now = now[uj(parent)];
      if (!parent_now) following[uj(j)] = false;
      else if (!was[uj(parent)] && r.follow[uj(j)] > 0) following[uj(j)] = follow[uj(j)].uniform() < r.follow[uj(j)];
      const bool own_now = own_state[uj(j)].step(own[uj(j)], r.start[uj(j)], r);
      now[uj(j)] = own_now || following[uj(j)] || limb_now[uj(j)] || (burst_now && in_burst[uj(j)]);
      if (now[uj(j)]) mask = static_cast<std::uint16_t>(mask | (1u << (j - 1)));
    }
    masks[static_cast<std::size_t>(f)] = mask;
    was = now;
  }
  return masks;
}

}  // namespace

void SensorNoiseParams::validate() const {
  if (!(fps > 0) || !std::isfinite(fps)) throw std::invalid_argument("sensor noise: fps must be positive, got " + std::to_string(fps));
  for (int j = 0; j < kJointCount; ++j) {
    const std::string name(kJointNames[uj(j)]);
    check_unit(occlusion_rate[uj(j)], "occlusion_rate/" + name);
    check_unit(chain_coupling[uj(j)], "chain_coupling/" + name);
    check_nonneg(jitter_sigma_m[uj(j)], "jitter_sigma_m/" + name);
    check_unit(burst_joint_prob[uj(j)], "burst_joint_prob/" + name);
  }
  if (occlusion_rate[0] != 0) throw std::invalid_argument("sensor noise: occlusion_rate/waist must be 0 (the waist is never occluded)");
  const bool any_rate = std::any_of(occlusion_rate.begin(), occlusion_rate.end(), [](double v) { return v > 0; });
  if ((any_rate || limb_dropout_rate > 0 || burst_rate > 0) && run_length_pmf.empty())
    throw std::invalid_argument("sensor noise: run_length_pmf must not be empty when occlusions are on");
  double sum = 0;
  for (double v : run_length_pmf) {
    check_unit(v, "run_length_pmf");
    sum += v;
  }
  if (!run_length_pmf.empty() && std::abs(sum - 1) > 1e-6)
    throw std::invalid_argument("sensor noise: run_length_pmf must sum to 1, sums to " + std::to_string(sum));
  check_nonneg(run_length_tail_mean, "run_length_tail_mean");
  check_unit(limb_dropout_rate, "limb_dropout_rate");
  for (double f : limb_dropout_factor)
    if (!(f >= 0 && f * limb_dropout_rate <= 1)) throw std::invalid_argument("sensor noise: limb_dropout_factor must be >= 0 and keep the rate <= 1");
  check_unit(burst_rate, "burst_rate");
  if (!(jitter_rho >= 0 && jitter_rho < 1)) throw std::invalid_argument("sensor noise: jitter_rho must be in [0, 1), got " + std::to_string(jitter_rho));
  if (!std::isfinite(jitter_depth_slope)) throw std::invalid_argument("sensor noise: jitter_depth_slope must be finite");
  check_nonneg(jitter_ref_depth_m, "jitter_ref_depth_m");
  check_nonneg(bone_length_sigma, "bone_length_sigma");
}

std::vector<std::uint16_t> sample_occlusion_masks(int frames, double fps, const SensorNoiseParams& params, std::uint64_t seed,
                                                  std::uint64_t sequence_key) {
  params.validate();
  return occlusion_masks(frames, derive_rates(params, fps), seed, sequence_key);
}

void corrupt_sequence_sensor(const PoseSequence& clean_in, PoseSequence& out, const SensorNoiseParams& params, std::uint64_t seed,
                             std::uint64_t sequence_key, std::span<RowCorruption> masks) {
  params.validate();
  POSEMEND_CHECK(masks.empty() || masks.size() == static_cast<std::size_t>(clean_in.frames), "one mask per frame");
  const PoseSequence clean = clean_in;  // `out` may alias the input
  out = clean;
  const Rates r = derive_rates(params, clean.fps);
  const std::vector<std::uint16_t> occ = occlusion_masks(clean.frames, r, seed, sequence_key);
  // The virtual sensor: the mean waist depth (over tracked frames) sits at the reference depth.
  double waist_z = 0;
  int waist_n = 0;
  for (int f = 0; f < clean.frames; ++f)
    if (clean.confidence[PoseSequence::at(f, kWaist)] > 0) {
      waist_z += clean.position_m[PoseSequence::at(f, kWaist)].z();
      ++waist_n;
    }
  waist_z = waist_n > 0 ? waist_z / waist_n : 0.0;
  std::vector<Generator> jitter, bone;
  for (int j = 0; j < kJointCount; ++j) {
    jitter.emplace_back(noise_rng::key(seed, sequence_key, kStreamJitter, uj(j)));
    bone.emplace_back(noise_rng::key(seed, sequence_key, kStreamBone, uj(j)));
  }
  const double innovation = std::sqrt(std::max(0.0, 1 - r.rho * r.rho));
  std::array<Vec3, kJointCount> ar{};  // unit-variance AR(1) state per joint
  for (int j = 0; j < kJointCount; ++j) ar[uj(j)] = Vec3(jitter[uj(j)].normal(), jitter[uj(j)].normal(), jitter[uj(j)].normal());
  const bool jittered = params.bone_length_sigma > 0 ||
                        std::any_of(params.jitter_sigma_m.begin(), params.jitter_sigma_m.end(), [](double v) { return v > 0; });
  std::array<Vec3, kJointCount> moved{};
  for (int f = 0; f < clean.frames; ++f) {
    // Bone-length jitter along the chain, so a joint's subtree moves with it.
    moved[0] = clean.position_m[PoseSequence::at(f, 0)];
    for (int j = 1; j < kJointCount; ++j) {
      const int parent = kJointParent[uj(j)];
      const double e = params.bone_length_sigma > 0 ? params.bone_length_sigma * bone[uj(j)].normal() : 0.0;
      moved[uj(j)] = moved[uj(parent)] + (clean.position_m[PoseSequence::at(f, j)] - clean.position_m[PoseSequence::at(f, parent)]) * (1 + e);
    }
    RowCorruption rc;
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      if (f > 0)
        for (int a = 0; a < 3; ++a) ar[uj(j)][a] = std::fma(r.rho, ar[uj(j)][a], innovation * jitter[uj(j)].normal());
      const double depth = params.jitter_ref_depth_m - (moved[uj(j)].z() - waist_z);
      const double sigma = params.jitter_sigma_m[uj(j)] * std::max(0.0, 1 + params.jitter_depth_slope * (depth - params.jitter_ref_depth_m));
      const bool occluded = j > 0 && ((occ[static_cast<std::size_t>(f)] >> (j - 1)) & 1u) != 0;
      if (j > 0 && (occluded || clean.confidence[i] <= 0)) {  // as a Kinect reports a lost joint
        out.position_m[i] = Vec3::Zero();
        out.rotation[i] = Quat::Identity();
        out.confidence[i] = 0;
        rc.occluded = static_cast<std::uint16_t>(rc.occluded | (1u << (j - 1)));
        continue;
      }
      if (clean.confidence[i] <= 0) continue;  // an untracked waist stays as it was
      out.position_m[i] = moved[uj(j)] + sigma * ar[uj(j)];
      if (jittered && j > 0) rc.displaced = static_cast<std::uint16_t>(rc.displaced | (1u << (j - 1)));
    }
    if (!masks.empty()) masks[static_cast<std::size_t>(f)] = rc;
  }
}

}  // namespace posemend
