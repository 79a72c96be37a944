#include "mocap/sensor_noise.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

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
constexpr std::uint64_t kStreamGroup = 17;   // groups (sub 0: starts, sub 1: sizes and joints)
constexpr std::uint64_t kStreamWhite = 18;   // the jitter's white share (sub = joint)
constexpr std::uint64_t kStreamPattern = 19; // which group pattern a group takes (sub 0)
constexpr std::uint64_t kStreamKind = 20;    // which kind a burst is (sub 0)

std::size_t uj(int j) { return static_cast<std::size_t>(j); }

// Three normal draws, in a fixed order: z first, then y, then x. (Vec3(g.normal(), g.normal(),
// g.normal()) would leave the order to the compiler, and GCC and clang evaluate the arguments in
// opposite orders, so a clang build corrupted differently. This is the order GCC gave, which
// every prepared file and shipped model so far was made with; SensorNoise.AnOldNoiseFile... pins it.)
Vec3 normal3(Generator& g) {
  const double z = g.normal();
  const double y = g.normal();
  const double x = g.normal();
  return Vec3(x, y, z);
}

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
  std::vector<double> kind_cdf;                             // burst_kinds' weights accumulated, normalised
  std::vector<std::array<double, kJointCount>> kind_join;   // burst_kinds' joint_prob
  std::array<double, 4> limb_start{};
  double burst_start = 0;
  int burst_min = 0;
  double group_start = 0;
  std::vector<double> group_cdf;               // group_size_pmf accumulated (index 0 = 2 joints)
  std::array<double, kJointCount> group_weight{};
  std::vector<double> pattern_cdf;                            // group_patterns' weights accumulated, normalised
  std::vector<std::array<bool, kJointCount>> pattern_joints;  // group_patterns' joints
  double rho = 0, rho2 = 0;  // the jitter's AR coefficients at the sequence's rate
};

// Whether x_t = a1 x_{t-1} + a2 x_{t-2} + e is stationary with poles that are complex or real in
// [0, 1): the ones that map to another frame rate (a negative real pole, power at the Nyquist
// frequency, has no equivalent at a higher rate).
bool ar2_poles_ok(double a1, double a2) {
  if (!std::isfinite(a1) || !std::isfinite(a2)) return false;
  const double disc = a1 * a1 + 4 * a2;
  if (disc < 0) return -a2 < 1;  // complex pair of radius sqrt(-a2)
  const double root = std::sqrt(disc);
  return (a1 + root) / 2 < 1 && (a1 - root) / 2 >= 0;
}

// The AR(2) at `ratio` times its rate: the same poles in seconds (z -> z^(1 / ratio)).
std::pair<double, double> ar2_at_rate(double a1, double a2, double ratio) {
  const double disc = a1 * a1 + 4 * a2;
  if (disc < 0) {
    const double radius = std::sqrt(-a2), angle = std::acos(std::clamp(a1 / (2 * radius), -1.0, 1.0));
    const double r = std::pow(radius, 1 / ratio);
    return {2 * r * std::cos(angle / ratio), -r * r};
  }
  const double root = std::sqrt(disc);
  const double p1 = std::pow((a1 + root) / 2, 1 / ratio), p2 = std::pow(std::max(0.0, (a1 - root) / 2), 1 / ratio);
  return {p1 + p2, -p1 * p2};
}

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
  // With kinds, a burst takes joint j with the kinds' mixture of their probabilities.
  std::array<double, kJointCount> burst_prob = p.burst_joint_prob;
  if (!p.burst_kinds.empty()) {
    double total = 0;
    for (const SensorBurstKind& k : p.burst_kinds) total += k.weight;
    burst_prob.fill(0);
    acc = 0;
    for (const SensorBurstKind& k : p.burst_kinds) {
      r.kind_cdf.push_back(total > 0 ? (acc += k.weight) / total : 0.0);
      r.kind_join.push_back(k.joint_prob);
      for (int j = 1; j < kJointCount; ++j) burst_prob[uj(j)] += total > 0 ? k.weight / total * k.joint_prob[uj(j)] : 0.0;
    }
  }
  const double burst_share = p.burst_rate > 0 ? p.burst_rate * mean_run / (1 + p.burst_rate * mean_run) : 0.0;
  // Groups: a share of frames like any run process; joint j is in a group of k about k w_j / W of
  // the time (fit-noise's simulation refines what this ignores).
  r.group_start = p.group_rate / r.ratio;
  r.group_weight = p.group_joint_weight;
  const double group_share = p.group_rate > 0 ? p.group_rate * mean_run / (1 + p.group_rate * mean_run) : 0.0;
  double weight_sum = 0;
  for (int j = 1; j < kJointCount; ++j) weight_sum += p.group_joint_weight[uj(j)];
  acc = 0;
  for (double v : p.group_size_pmf) r.group_cdf.push_back(acc += v);
  // With patterns, joint j is in a group the share of the patterns' weight that holds it.
  std::array<double, kJointCount> pattern_share{};
  if (!p.group_patterns.empty()) {
    double total = 0;
    for (const SensorGroupPattern& g : p.group_patterns) total += g.weight;
    acc = 0;
    for (const SensorGroupPattern& g : p.group_patterns) {
      r.pattern_cdf.push_back(total > 0 ? (acc += g.weight) / total : 0.0);
      std::array<bool, kJointCount> in{};
      for (int j : g.joints) {
        in[uj(j)] = true;
        pattern_share[uj(j)] += total > 0 ? g.weight / total : 0.0;
      }
      r.pattern_joints.push_back(in);
    }
  }
  for (int j = 1; j < kJointCount; ++j) {
    const int parent = kJointParent[uj(j)];
    const double rate = p.occlusion_rate[uj(j)];
    const double parent_rate = parent > 0 ? p.occlusion_rate[uj(parent)] : 0.0;
    // P(child | parent) = q + (1 - q) * rate  =>  q; then the own process supplies what the
    // parent's runs and the limb dropouts do not.
    const double q = parent_rate > 0 && rate < 1 ? std::clamp((p.chain_coupling[uj(j)] - rate) / (1 - rate), 0.0, 1.0) : 0.0;
    r.follow[uj(j)] = q;
    double other = 1 - (1 - q * parent_rate) * (1 - limb_share[uj(j)]) * (1 - burst_share * burst_prob[uj(j)]);
    if (p.group_rate > 0 && !p.group_patterns.empty()) {
      other = 1 - (1 - other) * (1 - group_share * std::min(1.0, pattern_share[uj(j)]));
    } else if (p.group_rate > 0 && weight_sum > 0) {
      double in_group = 0;
      for (std::size_t k = 0; k < p.group_size_pmf.size(); ++k)
        in_group += p.group_size_pmf[k] * std::min(1.0, static_cast<double>(k + 2) * p.group_joint_weight[uj(j)] / weight_sum);
      other = 1 - (1 - other) * (1 - group_share * in_group);
    }
    const double own = other < 1 ? std::max(0.0, 1 - (1 - rate) / (1 - other)) : 0.0;
    r.start[uj(j)] = start_probability(own, mean_run) / r.ratio;
  }
  r.burst_join = p.burst_joint_prob;
  r.burst_min = p.burst_min_joints;
  if (p.jitter_rho2 == 0) r.rho = std::pow(p.jitter_rho, 1.0 / r.ratio);
  else std::tie(r.rho, r.rho2) = ar2_at_rate(p.jitter_rho, p.jitter_rho2, r.ratio);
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

// A group's joints: its size from group_cdf, then that many distinct joints by weight, none the
// parent or a child of another (a child lost with its parent is the chain coupling's).
void pick_group(Generator& g, const Rates& r, std::array<bool, kJointCount>& in_group) {
  in_group.fill(false);
  const double u = g.uniform();
  std::size_t k = 0;
  while (k + 1 < r.group_cdf.size() && u >= r.group_cdf[k]) ++k;
  std::array<bool, kJointCount> blocked{};
  for (std::size_t n = 0; n < k + 2; ++n) {
    double total = 0;
    for (int j = 1; j < kJointCount; ++j) total += blocked[uj(j)] ? 0.0 : r.group_weight[uj(j)];
    if (!(total > 0)) return;
    double v = g.uniform() * total;
    int pick = kJointCount - 1;
    for (int j = 1; j < kJointCount; ++j) {
      if (blocked[uj(j)] || r.group_weight[uj(j)] <= 0) continue;
      if (v < r.group_weight[uj(j)]) {
        pick = j;
        break;
      }
      v -= r.group_weight[uj(j)];
      pick = j;  // rounding: the last joint with weight
    }
    in_group[uj(pick)] = blocked[uj(pick)] = true;
    blocked[uj(kJointParent[uj(pick)])] = true;
    for (int j = 1; j < kJointCount; ++j) blocked[uj(j)] = blocked[uj(j)] || kJointParent[uj(j)] == pick;
  }
}

// A group's joints from the patterns: pattern k with probability weight_k / total.
void pick_pattern(Generator& g, const Rates& r, std::array<bool, kJointCount>& in_group) {
  const double u = g.uniform();
  std::size_t k = 0;
  while (k + 1 < r.pattern_cdf.size() && u >= r.pattern_cdf[k]) ++k;
  in_group = r.pattern_joints[k];
}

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
  Generator kind_gen(noise_rng::key(seed, sequence_key, kStreamKind, 0));
  std::array<bool, kJointCount> in_burst{};
  Generator group_gen(noise_rng::key(seed, sequence_key, kStreamGroup, 0)), pick_gen(noise_rng::key(seed, sequence_key, kStreamGroup, 1));
  Generator pattern_gen(noise_rng::key(seed, sequence_key, kStreamPattern, 0));
  RunState group_state;
  std::array<bool, kJointCount> in_group{};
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
    if (burst_now && !burst_was) {
      const std::array<double, kJointCount>* prob = &r.burst_join;
      if (!r.kind_join.empty()) {
        const double u = kind_gen.uniform();
        std::size_t k = 0;
        while (k + 1 < r.kind_cdf.size() && u >= r.kind_cdf[k]) ++k;
        prob = &r.kind_join[k];
      }
      int taken = 0;
      for (int j = 1; j < kJointCount; ++j) taken += (in_burst[uj(j)] = join[uj(j)].uniform() < (*prob)[uj(j)]) ? 1 : 0;
      if (taken < r.burst_min) in_burst.fill(false);
    }
    const bool group_was = group_state.left > 0;
    const bool group_now = group_state.step(group_gen, r.group_start, r);  // draws nothing when group_start is 0
    if (group_now && !group_was) {
      if (r.pattern_joints.empty()) pick_group(pick_gen, r, in_group);
      else pick_pattern(pattern_gen, r, in_group);
    }
    now[0] = false;  // the waist is never occluded
    std::uint16_t mask = 0;
    for (int j = 1; j < kJointCount; ++j) {  // parents come before their children
      const int parent = kJointParent[uj(j)];
      const bool parent_now = now[uj(parent)];
      if (!parent_now) following[uj(j)] = false;
      else if (!was[uj(parent)] && r.follow[uj(j)] > 0) following[uj(j)] = follow[uj(j)].uniform() < r.follow[uj(j)];
      const bool own_now = own_state[uj(j)].step(own[uj(j)], r.start[uj(j)], r);
      now[uj(j)] = own_now || following[uj(j)] || limb_now[uj(j)] || (burst_now && in_burst[uj(j)]) || (group_now && in_group[uj(j)]);
      if (now[uj(j)]) mask = static_cast<std::uint16_t>(mask | (1u << (j - 1)));
    }
    masks[static_cast<std::size_t>(f)] = mask;
    was = now;
  }
  return masks;
}

// Unit-variance jitter per joint and axis, in time order: an AR(2) of the joint's own draws (with
// a2 = 0 exactly the original AR(1) recursion and draws), then mixed along the chain.
class JitterProcess {
 public:
  JitterProcess(const Rates& r, double white_share, double parent_correlation, std::uint64_t seed, std::uint64_t sequence_key)
      : a1_(r.rho), a2_(r.rho2), white_(white_share), c_(parent_correlation),
        own_weight_(std::sqrt(1 - parent_correlation * parent_correlation)) {
    innovation_ = std::sqrt(std::max(0.0, 1 - a1_ * a1_));
    if (a2_ != 0) {
      // Unit variance: r1 = a1 / (1 - a2), r2 = a1 r1 + a2, var(e) = 1 - a1 r1 - a2 r2; the second
      // frame is drawn from x_0 with the lag-1 correlation r1, so the start is stationary too.
      r1_ = a1_ / (1 - a2_);
      first_innovation_ = std::sqrt(std::max(0.0, 1 - r1_ * r1_));
      innovation_ = std::sqrt(std::max(0.0, 1 - a1_ * r1_ - a2_ * (a1_ * r1_ + a2_)));
    }
    for (int j = 0; j < kJointCount; ++j) {
      gen_.emplace_back(noise_rng::key(seed, sequence_key, kStreamJitter, uj(j)));
      own_[uj(j)] = normal3(gen_[uj(j)]);
      if (white_ > 0) white_gen_.emplace_back(noise_rng::key(seed, sequence_key, kStreamWhite, uj(j)));
    }
    mix();
  }
  // Advances to the next frame (the constructor holds frame 0).
  void step() {
    ++frame_;
    for (int j = 0; j < kJointCount; ++j) {
      Generator& g = gen_[uj(j)];
      Vec3& x = own_[uj(j)];
      if (a2_ == 0) {
        for (int a = 0; a < 3; ++a) x[a] = std::fma(a1_, x[a], innovation_ * g.normal());
      } else if (frame_ == 1) {
        prev_[uj(j)] = x;
        for (int a = 0; a < 3; ++a) x[a] = std::fma(r1_, x[a], first_innovation_ * g.normal());
      } else {
        const Vec3 older = prev_[uj(j)];
        prev_[uj(j)] = x;
        for (int a = 0; a < 3; ++a) x[a] = a1_ * x[a] + a2_ * older[a] + innovation_ * g.normal();
      }
    }
    mix();
  }
  const Vec3& at(int j) const { return mixed_[uj(j)]; }

 private:
  void mix() {
    std::array<Vec3, kJointCount> unit = own_;
    if (white_ > 0)
      for (int j = 0; j < kJointCount; ++j) {
        Generator& g = white_gen_[uj(j)];
        const Vec3 n = normal3(g);
        unit[uj(j)] = std::sqrt(1 - white_) * own_[uj(j)] + std::sqrt(white_) * n;
      }
    if (c_ == 0) {
      mixed_ = unit;
      return;
    }
    mixed_[0] = unit[0];
    for (int j = 1; j < kJointCount; ++j) mixed_[uj(j)] = own_weight_ * unit[uj(j)] + c_ * mixed_[uj(kJointParent[uj(j)])];
  }
  double a1_, a2_, white_, c_, own_weight_, innovation_ = 0, r1_ = 0, first_innovation_ = 0;
  int frame_ = 0;
  std::vector<Generator> gen_, white_gen_;
  std::array<Vec3, kJointCount> own_{}, prev_{}, mixed_{};
};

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
  if ((any_rate || limb_dropout_rate > 0 || burst_rate > 0 || group_rate > 0) && run_length_pmf.empty())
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
  double kind_sum = 0;
  for (std::size_t k = 0; k < burst_kinds.size(); ++k) {
    const std::string name = "burst_kinds/" + std::to_string(k);
    check_nonneg(burst_kinds[k].weight, name + "/weight");
    kind_sum += burst_kinds[k].weight;
    for (int j = 0; j < kJointCount; ++j) check_unit(burst_kinds[k].joint_prob[uj(j)], name + "/joint_prob/" + std::string(kJointNames[uj(j)]));
    if (burst_kinds[k].joint_prob[0] != 0) throw std::invalid_argument("sensor noise: " + name + "/joint_prob/waist must be 0 (the waist is never occluded)");
  }
  if (!burst_kinds.empty() && !(kind_sum > 0)) throw std::invalid_argument("sensor noise: burst_kinds' weights must not be all 0");
  if (burst_min_joints < 0 || burst_min_joints >= kJointCount)
    throw std::invalid_argument("sensor noise: burst_min_joints must be in [0, 16], got " + std::to_string(burst_min_joints));
  check_unit(group_rate, "group_rate");
  double group_sum = 0, weight_sum = 0;
  for (double v : group_size_pmf) {
    check_unit(v, "group_size_pmf");
    group_sum += v;
  }
  for (int j = 0; j < kJointCount; ++j) {
    check_nonneg(group_joint_weight[uj(j)], "group_joint_weight/" + std::string(kJointNames[uj(j)]));
    weight_sum += j > 0 ? group_joint_weight[uj(j)] : 0.0;
  }
  if (group_joint_weight[0] != 0) throw std::invalid_argument("sensor noise: group_joint_weight/waist must be 0 (the waist is never occluded)");
  // The size pmf and the joint weights draw the groups only without patterns.
  const bool by_weight = group_rate > 0 && group_patterns.empty();
  if (by_weight && (group_size_pmf.empty() || std::abs(group_sum - 1) > 1e-6))
    throw std::invalid_argument("sensor noise: group_size_pmf must sum to 1 when group_rate > 0, sums to " + std::to_string(group_sum));
  if (by_weight && !(weight_sum > 0)) throw std::invalid_argument("sensor noise: group_joint_weight must not be all 0 when group_rate > 0");
  double pattern_sum = 0;
  for (std::size_t k = 0; k < group_patterns.size(); ++k) {
    const SensorGroupPattern& g = group_patterns[k];
    const std::string name = "group_patterns/" + std::to_string(k);
    check_nonneg(g.weight, name + "/weight");
    pattern_sum += g.weight;
    if (g.joints.empty()) throw std::invalid_argument("sensor noise: " + name + "/joints must not be empty");
    std::array<bool, kJointCount> seen{};
    for (int j : g.joints) {
      if (j < 1 || j >= kJointCount) throw std::invalid_argument("sensor noise: " + name + "/joints: joint " + std::to_string(j) + " is not in 1..16");
      if (seen[uj(j)]) throw std::invalid_argument("sensor noise: " + name + "/joints names " + std::string(kJointNames[uj(j)]) + " twice");
      seen[uj(j)] = true;
    }
    for (int j : g.joints)
      if (seen[uj(kJointParent[uj(j)])])
        throw std::invalid_argument("sensor noise: " + name + "/joints holds " + std::string(kJointNames[uj(j)]) + " and its parent (a child lost with its parent is the chain coupling's)");
  }
  if (group_rate > 0 && !group_patterns.empty() && !(pattern_sum > 0))
    throw std::invalid_argument("sensor noise: group_patterns' weights must not be all 0 when group_rate > 0");
  if (jitter_rho2 == 0 && !(jitter_rho >= 0 && jitter_rho < 1))
    throw std::invalid_argument("sensor noise: jitter_rho must be in [0, 1), got " + std::to_string(jitter_rho));
  if (jitter_rho2 != 0 && !ar2_poles_ok(jitter_rho, jitter_rho2))
    throw std::invalid_argument("sensor noise: jitter_rho " + std::to_string(jitter_rho) + " and jitter_rho2 " + std::to_string(jitter_rho2) +
                                " are not a stationary AR(2) with complex poles or real poles in [0, 1)");
  if (!(jitter_white_share >= 0 && jitter_white_share < 1))
    throw std::invalid_argument("sensor noise: jitter_white_share must be in [0, 1), got " + std::to_string(jitter_white_share));
  if (!(jitter_parent_correlation >= 0 && jitter_parent_correlation < 1))
    throw std::invalid_argument("sensor noise: jitter_parent_correlation must be in [0, 1), got " + std::to_string(jitter_parent_correlation));
  if (!std::isfinite(jitter_depth_slope)) throw std::invalid_argument("sensor noise: jitter_depth_slope must be finite");
  check_nonneg(jitter_ref_depth_m, "jitter_ref_depth_m");
  check_nonneg(bone_length_sigma, "bone_length_sigma");
}

bool sensor_jitter_ar2_valid(double rho, double rho2) { return ar2_poles_ok(rho, rho2); }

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
  std::vector<Generator> bone;
  for (int j = 0; j < kJointCount; ++j) bone.emplace_back(noise_rng::key(seed, sequence_key, kStreamBone, uj(j)));
  JitterProcess ar(r, params.jitter_white_share, params.jitter_parent_correlation, seed, sequence_key);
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
    if (f > 0) ar.step();
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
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
      out.position_m[i] = moved[uj(j)] + sigma * ar.at(j);
      if (jittered && j > 0) rc.displaced = static_cast<std::uint16_t>(rc.displaced | (1u << (j - 1)));
    }
    if (!masks.empty()) masks[static_cast<std::size_t>(f)] = rc;
  }
}

}  // namespace posemend
