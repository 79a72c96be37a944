#include "mocap/augment.h"

#include "core/error.h"
#include "mocap/geometry.h"
#include "mocap/noise.h"
#include "mocap/pose_csv.h"

namespace posemend {

namespace {
std::size_t uj(int j) { return static_cast<std::size_t>(j); }
constexpr std::uint64_t kStreamBones = 21;
}  // namespace

PoseSequence mirror_left_right(const PoseSequence& seq) {
  PoseSequence out = seq;
  for (int f = 0; f < seq.frames; ++f)
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t from = PoseSequence::at(f, j), to = PoseSequence::at(f, kMirrorJoint[uj(j)]);
      out.position_m[to] = mirror_x(seq.position_m[from]);
      out.rotation[to] = mirror_x(seq.rotation[from]);
      out.confidence[to] = seq.confidence[from];
    }
  return out;
}

PoseSequence scale_bones(const PoseSequence& seq, const std::array<double, kJointCount>& factors) {
  PoseSequence out = seq;
  for (int f = 0; f < seq.frames; ++f)
    for (int j = 1; j < kJointCount; ++j) {  // parents come first
      const int p = kJointParent[uj(j)];
      const std::size_t i = PoseSequence::at(f, j), ip = PoseSequence::at(f, p);
      out.position_m[i] = out.position_m[ip] + (seq.position_m[i] - seq.position_m[ip]) * factors[uj(j)];
    }
  return out;
}

std::array<double, kJointCount> draw_bone_factors(double max_relative, std::uint64_t seed, std::uint64_t key) {
  std::array<double, kJointCount> f{};
  f.fill(1.0);
  for (int j = 1; j < kJointCount; ++j) {
    const int m = kMirrorJoint[uj(j)];
    if (m < j) {
      f[uj(j)] = f[uj(m)];
      continue;
    }
    noise_rng::Generator g(noise_rng::key(seed, key, kStreamBones, uj(j)));
    f[uj(j)] = 1 + max_relative * (2 * g.uniform() - 1);
  }
  return f;
}

PoseSequence change_speed(const PoseSequence& seq, double speed) {
  POSEMEND_CHECK(speed > 0, "speed must be positive");
  PoseSequence faster = seq;
  faster.fps = seq.fps * speed;  // the same frames, time stamps divided by speed
  return resample(faster, seq.fps);
}

}  // namespace posemend
