#include "mocap/noise.h"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/error.h"

namespace posemend {

namespace noise_rng {

namespace {
constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ULL;  // 2^64 / golden ratio, SplitMix64's step
constexpr double kTwoPi = 6.283185307179586476925286766559;
}  // namespace

std::uint64_t mix64(std::uint64_t x) {
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::uint64_t key(std::uint64_t seed, std::uint64_t counter, std::uint64_t stream, std::uint64_t sub) {
  // Each stage is a bijection of its input word, so distinct counters (for fixed seed, stream,
  // sub) give distinct keys; the extra constant keeps seed 0 away from mix64's fixed point 0.
  std::uint64_t h = mix64(seed ^ kGolden);
  h = mix64(h ^ counter);
  h = mix64(h ^ (stream * kGolden));
  return mix64(h ^ sub);
}

std::uint64_t Generator::next_u64() {
  state_ += kGolden;
  return mix64(state_);
}

double Generator::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

double Generator::uniform_open() { return static_cast<double>((next_u64() >> 11) + 1) * 0x1.0p-53; }

std::uint32_t Generator::below(std::uint32_t n) {
  // Top 32 bits scaled by n (Lemire's multiply-shift without the rejection step: the bias is at
  // most n / 2^32, irrelevant for n <= 16). Exact integer arithmetic on every platform.
  const std::uint64_t top = next_u64() >> 32;
  return static_cast<std::uint32_t>((top * n) >> 32);
}

double Generator::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double r = std::sqrt(-2.0 * std::log(uniform_open()));
  const double theta = kTwoPi * uniform();
  spare_ = r * std::sin(theta);
  has_spare_ = true;
  return r * std::cos(theta);
}

}  // namespace noise_rng

namespace {

using noise_rng::Generator;

constexpr std::size_t kF = static_cast<std::size_t>(kFeatureCount);
constexpr std::size_t kPerJoint = static_cast<std::size_t>(kFeaturesPerJoint);
constexpr int kJ = kFeatureJointCount;

// Stream ids: what a key is drawing for.
constexpr std::uint64_t kStreamOcclusion = 1;
constexpr std::uint64_t kStreamDisplacement = 2;
constexpr std::uint64_t kStreamWorldOcclusion = 3;
constexpr std::uint64_t kStreamWorldDisplacement = 4;

void check_prob(double p, const char* name) {
  if (!(p >= 0.0 && p <= 1.0)) {
    throw std::invalid_argument(std::string("noise: ") + name + " must be in [0, 1], got " + std::to_string(p));
  }
}

void check_count_range(int lo, int hi, const char* prefix) {
  if (lo < 0 || lo > kJ) {
    throw std::invalid_argument(std::string("noise: ") + prefix + "occluded_min must be in [0, 16], got " +
                                std::to_string(lo));
  }
  if (hi < lo || hi > kJ) {
    throw std::invalid_argument(std::string("noise: ") + prefix + "occluded_max must be in [occluded_min, 16] = [" +
                                std::to_string(lo) + ", 16], got " + std::to_string(hi));
  }
}

void check_sigma(double s, const char* name) {
  if (!(s >= 0.0) || !std::isfinite(s)) {
    throw std::invalid_argument(std::string("noise: ") + name + " must be finite and >= 0, got " + std::to_string(s));
  }
}

// Which joints of a row (or frame) are occluded: Bernoulli(p) for the row, then k uniform in
// [lo, hi], then a partial Fisher-Yates shuffle of the 16 joints.
std::uint16_t draw_occlusion(Generator& g, double p, int lo, int hi) {
  if (!(g.uniform() < p)) return 0;
  const int k = lo + static_cast<int>(g.below(static_cast<std::uint32_t>(hi - lo + 1)));
  std::array<int, kFeatureJointCount> order{};
  for (int j = 0; j < kJ; ++j) order[static_cast<std::size_t>(j)] = j;
  std::uint16_t mask = 0;
  for (int s = 0; s < k; ++s) {
    const int r = s + static_cast<int>(g.below(static_cast<std::uint32_t>(kJ - s)));
    std::swap(order[static_cast<std::size_t>(s)], order[static_cast<std::size_t>(r)]);
    mask = static_cast<std::uint16_t>(mask | (1u << order[static_cast<std::size_t>(s)]));
  }
  return mask;
}

bool has(std::uint16_t mask, int j) { return ((mask >> j) & 1u) != 0; }

// a0 b0 + a1 b1 + a2 b2 + a3 b3 with explicit fused multiply-adds: std::fma is correctly rounded
// everywhere, so the result does not depend on whether the compiler would have contracted a
// plain expression (-ffp-contract, FMA hardware or not).
double dot4(double a0, double b0, double a1, double b1, double a2, double b2, double a3, double b3) {
  return std::fma(a0, b0, std::fma(a1, b1, std::fma(a2, b2, a3 * b3)));
}

// q <- normalise(exp(r / 2) * q), on qw >= 0. q is [qx, qy, qz, qw] in float; r a rotation
// vector in radians. Written out with dot4 for the reason above.
void rotate_feature_quaternion(const double r[3], float* q) {
  const double angle = std::sqrt(dot4(r[0], r[0], r[1], r[1], r[2], r[2], 0.0, 0.0));
  const double half = 0.5 * angle;
  const double s = angle > 0.0 ? std::sin(half) / angle : 0.5;
  const double dw = std::cos(half), dx = s * r[0], dy = s * r[1], dz = s * r[2];
  const double qx = static_cast<double>(q[0]), qy = static_cast<double>(q[1]);
  const double qz = static_cast<double>(q[2]), qw = static_cast<double>(q[3]);
  double w = dot4(dw, qw, -dx, qx, -dy, qy, -dz, qz);
  double x = dot4(dw, qx, dx, qw, dy, qz, -dz, qy);
  double y = dot4(dw, qy, -dx, qz, dy, qw, dz, qx);
  double z = dot4(dw, qz, dx, qy, -dy, qx, dz, qw);
  const double norm = std::sqrt(dot4(w, w, x, x, y, y, z, z));
  const double scale = (w < 0.0 ? -1.0 : 1.0) / norm;
  w *= scale;
  x *= scale;
  y *= scale;
  z *= scale;
  q[0] = static_cast<float>(x);
  q[1] = static_cast<float>(y);
  q[2] = static_cast<float>(z);
  q[3] = static_cast<float>(w);
}

}  // namespace

void NoiseParams::validate() const {
  check_prob(occlusion_prob, "occlusion_prob");
  check_count_range(occluded_min, occluded_max, "");
  check_prob(displacement_prob, "displacement_prob");
  check_sigma(sigma, "sigma");
  check_sigma(sigma_rot_rad, "sigma_rot_rad");
}

void WorldNoiseParams::validate() const {
  check_prob(occlusion_prob, "world occlusion_prob");
  check_count_range(occluded_min, occluded_max, "world ");
  check_prob(displacement_prob, "world displacement_prob");
  check_sigma(sigma_m, "world sigma_m");
}

std::uint16_t rotation_reset_mask(std::uint16_t occluded) {
  std::uint16_t mask = occluded;
  for (int j = 0; j < kJ; ++j) {
    if (!has(occluded, j)) continue;
    const int parent = kJointParent[static_cast<std::size_t>(j + 1)];
    if (parent != kWaist) mask = static_cast<std::uint16_t>(mask | (1u << (parent - 1)));
  }
  return mask;
}

namespace {

RowCorruption corrupt_row_unchecked(const float* clean, float* out, std::uint64_t row_index,
                                    const NoiseParams& params, NoiseVariant variant, std::uint64_t seed) {
  std::array<float, kF> row{};
  for (std::size_t i = 0; i < kF; ++i) row[i] = clean[i];  // a copy: clean and out may alias
  RowCorruption rc;
  if (variant != NoiseVariant::kOcclusions) {
    for (int j = 0; j < kJ; ++j) {
      // One generator per joint: its draws never depend on another joint's.
      Generator g(noise_rng::key(seed, row_index, kStreamDisplacement, static_cast<std::uint64_t>(j)));
      if (!(g.uniform() < params.displacement_prob)) continue;
      rc.displaced = static_cast<std::uint16_t>(rc.displaced | (1u << j));
      float* p = &row[static_cast<std::size_t>(j) * kPerJoint];
      for (int k = 0; k < 3; ++k) p[k] = static_cast<float>(std::fma(params.sigma, g.normal(), static_cast<double>(p[k])));
      if (params.sigma_rot_rad > 0.0) {
        const double r[3] = {params.sigma_rot_rad * g.normal(), params.sigma_rot_rad * g.normal(),
                             params.sigma_rot_rad * g.normal()};
        rotate_feature_quaternion(r, p + 3);
      }
    }
  }
  if (variant != NoiseVariant::kDisplacements) {
    Generator g(noise_rng::key(seed, row_index, kStreamOcclusion));
    rc.occluded = draw_occlusion(g, params.occlusion_prob, params.occluded_min, params.occluded_max);
    const std::uint16_t reset = rotation_reset_mask(rc.occluded);
    for (int j = 0; j < kJ; ++j) {
      float* p = &row[static_cast<std::size_t>(j) * kPerJoint];
      if (has(rc.occluded, j)) p[0] = p[1] = p[2] = 0.0f;
      if (has(reset, j)) {
        p[3] = p[4] = p[5] = 0.0f;
        p[6] = 1.0f;
      }
    }
  }
  for (std::size_t i = 0; i < kF; ++i) out[i] = row[i];
  return rc;
}

}  // namespace

RowCorruption corrupt_row(std::span<const float> clean, std::span<float> out, std::uint64_t row_index,
                          const NoiseParams& params, NoiseVariant variant, std::uint64_t seed) {
  POSEMEND_CHECK(clean.size() == kF && out.size() == kF, "corrupt_row: rows hold 112 floats");
  params.validate();
  return corrupt_row_unchecked(clean.data(), out.data(), row_index, params, variant, seed);
}

void corrupt_rows(std::span<const float> clean, std::span<float> out, std::size_t first_row_index,
                  const NoiseParams& params, NoiseVariant variant, std::uint64_t seed,
                  std::span<RowCorruption> masks) {
  POSEMEND_CHECK(clean.size() == out.size() && clean.size() % kF == 0,
                 "corrupt_rows: sizes must be equal and a multiple of 112");
  const std::size_t rows = clean.size() / kF;
  POSEMEND_CHECK(masks.empty() || masks.size() == rows, "corrupt_rows: masks must be empty or one per row");
  params.validate();
  for (std::size_t r = 0; r < rows; ++r) {
    const RowCorruption rc = corrupt_row_unchecked(clean.data() + r * kF, out.data() + r * kF,
                                                   first_row_index + r, params, variant, seed);
    if (!masks.empty()) masks[r] = rc;
  }
}

void corrupt_sequence_world(const PoseSequence& clean, PoseSequence& out, const WorldNoiseParams& params,
                            NoiseVariant variant, std::uint64_t seed, std::size_t first_frame_index,
                            std::span<RowCorruption> masks) {
  params.validate();
  const std::size_t frames = static_cast<std::size_t>(clean.frames);
  const std::size_t n = frames * kJointCount;
  POSEMEND_CHECK(clean.frames >= 0 && clean.position_m.size() == n && clean.rotation.size() == n &&
                     clean.confidence.size() == n,
                 "corrupt_sequence_world: arrays must hold frames x 17 entries");
  POSEMEND_CHECK(masks.empty() || masks.size() == frames, "corrupt_sequence_world: masks must be empty or one per frame");
  if (&out != &clean) out = clean;
  for (std::size_t f = 0; f < frames; ++f) {
    const std::uint64_t counter = first_frame_index + f;
    const int frame = static_cast<int>(f);
    RowCorruption rc;
    if (variant != NoiseVariant::kOcclusions) {
      for (int j = 0; j < kJ; ++j) {
        Generator g(noise_rng::key(seed, counter, kStreamWorldDisplacement, static_cast<std::uint64_t>(j)));
        if (!(g.uniform() < params.displacement_prob)) continue;
        rc.displaced = static_cast<std::uint16_t>(rc.displaced | (1u << j));
        Vec3& p = out.position_m[PoseSequence::at(frame, j + 1)];
        for (int k = 0; k < 3; ++k) p[k] = std::fma(params.sigma_m, g.normal(), p[k]);
      }
    }
    if (variant != NoiseVariant::kDisplacements) {
      Generator g(noise_rng::key(seed, counter, kStreamWorldOcclusion));
      rc.occluded = draw_occlusion(g, params.occlusion_prob, params.occluded_min, params.occluded_max);
      for (int j = 0; j < kJ; ++j) {
        if (!has(rc.occluded, j)) continue;
        const std::size_t i = PoseSequence::at(frame, j + 1);
        out.confidence[i] = 0.0f;
        out.rotation[i] = Quat::Identity();
        if (params.zero_occluded_position) out.position_m[i] = Vec3::Zero();
      }
    }
    if (!masks.empty()) masks[f] = rc;
  }
}

}  // namespace posemend
