#include "mocap/bone_prior.h"

#include <cmath>

namespace posemend {

void BoneLengths::observe(const Vec3* p, std::uint32_t observed) {
  for (int j = 1; j < kJointCount; ++j) {
    const int parent = kJointParent[static_cast<std::size_t>(j)];
    if (!(observed >> j & 1u) || !(observed >> parent & 1u)) continue;
    const double l = (p[j] - p[parent]).norm();
    if (!std::isfinite(l)) continue;
    sum_[static_cast<std::size_t>(j)] += l;
    ++count_[static_cast<std::size_t>(j)];
  }
}

void BoneLengths::observe(const Vec3* p, const float* confidence) { observe(p, observed_joints(confidence)); }

void BoneLengths::reset() {
  sum_.fill(0);
  count_.fill(0);
}

double BoneLengths::length(int j) const {
  const auto i = static_cast<std::size_t>(j);
  return count_[i] > 0 ? sum_[i] / static_cast<double>(count_[i]) : 0.0;
}

std::uint32_t observed_joints(const float* confidence) {
  std::uint32_t bits = 0;
  for (int j = 0; j < kJointCount; ++j)
    if (confidence[j] > 0.0f) bits |= 1u << j;
  return bits;
}

std::uint32_t observed_joints_of_mask(std::uint16_t occluded) {
  return 1u | (static_cast<std::uint32_t>(static_cast<std::uint16_t>(~occluded)) << 1);
}

void project_bone_lengths(Vec3* p, const BoneLengths& length, double scale, std::uint32_t fixed) {
  fixed |= 1u;  // the waist
  // The bones to sweep, in joint order: target length and which ends move (child, parent, both).
  struct Bone {
    int child, parent;
    double target, child_share, parent_share;
  };
  std::array<Bone, kJointCount> bones;
  int n = 0;
  for (int j = 1; j < kJointCount; ++j) {
    const double target = length.length(j) / scale;
    const int parent = kJointParent[static_cast<std::size_t>(j)];
    const bool child_moves = !(fixed >> j & 1u), parent_moves = !(fixed >> parent & 1u);
    if (!(target > 0) || (!child_moves && !parent_moves)) continue;
    const double child_share = child_moves ? (parent_moves ? 0.5 : 1.0) : 0.0;
    bones[static_cast<std::size_t>(n++)] = {j, parent, target, child_share, child_moves ? 1.0 - child_share : 1.0};
  }
  for (int sweep = 0; sweep < kBoneProjectionSweeps; ++sweep)
    for (int b = 0; b < n; ++b) {
      const Bone& bone = bones[static_cast<std::size_t>(b)];
      const Vec3 d = p[bone.child] - p[bone.parent];
      const double l = d.norm();
      if (!(l > 1e-12 * bone.target)) continue;  // no direction
      const Vec3 excess = d * ((l - bone.target) / l);
      p[bone.child] -= bone.child_share * excess;
      p[bone.parent] += bone.parent_share * excess;
    }
}

void project_feature_bones(float* f, const BoneLengths& length, double scale_m, std::uint16_t fixed) {
  std::array<Vec3, kJointCount> p;
  p[0] = Vec3::Zero();
  for (int i = 0; i < kFeatureJointCount; ++i) {
    const float* t = f + i * kFeaturesPerJoint;
    p[static_cast<std::size_t>(i + 1)] = Vec3(t[0], t[1], t[2]);
  }
  project_bone_lengths(p.data(), length, scale_m, static_cast<std::uint32_t>(fixed) << 1);
  for (int i = 0; i < kFeatureJointCount; ++i) {
    float* t = f + i * kFeaturesPerJoint;
    for (int c = 0; c < 3; ++c) t[c] = static_cast<float>(p[static_cast<std::size_t>(i + 1)][c]);
  }
}

}  // namespace posemend
