#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "mocap/geometry.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"
#include "support/test_support.h"

namespace test_noise {

using namespace posemend;

namespace {

constexpr std::size_t kF = static_cast<std::size_t>(kFeatureCount);

// A clean row with distinctive values: no position is 0 and no rotation is the identity.
std::vector<float> clean_row(std::size_t salt = 0) {
  std::vector<float> row(kF);
  for (int j = 0; j < kFeatureJointCount; ++j) {
    float* p = &row[static_cast<std::size_t>(j * kFeaturesPerJoint)];
    p[0] = 0.1f + 0.01f * static_cast<float>(j);
    p[1] = -0.5f + 0.03f * static_cast<float>(j + static_cast<int>(salt % 7));
    p[2] = 0.25f;
    const Quat q = positive_hemisphere(Quat(Eigen::AngleAxisd(0.3 + 0.1 * j, Vec3(1.0, 0.5, -0.2 * j).normalized())));
    p[3] = static_cast<float>(q.x());
    p[4] = static_cast<float>(q.y());
    p[5] = static_cast<float>(q.z());
    p[6] = static_cast<float>(q.w());
  }
  return row;
}

std::vector<float> clean_rows(std::size_t rows) {
  std::vector<float> all;
  all.reserve(rows * kF);
  for (std::size_t r = 0; r < rows; ++r) {
    const std::vector<float> row = clean_row(r);
    all.insert(all.end(), row.begin(), row.end());
  }
  return all;
}

bool bit(std::uint16_t m, int j) { return ((m >> j) & 1u) != 0; }

}  // namespace

TEST(NoiseRng, SplitMixMatchesTheReferenceSequence) {
  // SplitMix64 seeded with 0: the published first outputs (e.g. Vigna's splitmix64.c).
  noise_rng::Generator g(0);
  EXPECT_EQ(g.next_u64(), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(g.next_u64(), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(g.next_u64(), 0x06C45D188009454FULL);
}

TEST(NoiseRng, UniformAndNormalMoments) {
  noise_rng::Generator g(noise_rng::key(7, 0, 99));
  const int n = 400000;
  double su = 0, sn = 0, sn2 = 0, sn4 = 0;
  std::array<int, 5> counts{};
  for (int i = 0; i < n; ++i) {
    const double u = g.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = g.normal();
    sn += z;
    sn2 += z * z;
    sn4 += z * z * z * z;
    ++counts[g.below(5)];
  }
  EXPECT_NEAR(su / n, 0.5, 0.003);
  EXPECT_NEAR(sn / n, 0.0, 0.008);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
  EXPECT_NEAR(sn4 / n, 3.0, 0.06);  // Gaussian kurtosis
  for (int c : counts) EXPECT_NEAR(c, n / 5, 5 * std::sqrt(n * 0.2 * 0.8));
}

TEST(Noise, OcclusionStatistics) {
  NoiseParams params;  // p = 0.16, k in 1..6
  const std::vector<float> clean = clean_row();
  std::vector<float> out(kF);
  const int rows = 200000;
  int occluded_rows = 0;
  std::array<int, 17> k_hist{};
  std::array<int, 16> joint_hist{};
  for (int r = 0; r < rows; ++r) {
    const RowCorruption rc = corrupt_row(clean, out, static_cast<std::uint64_t>(r), params, NoiseVariant::kOcclusions, 42);
    EXPECT_EQ(rc.displaced, 0);
    const int k = std::popcount(rc.occluded);
    if (k > 0) ++occluded_rows;
    ++k_hist[static_cast<std::size_t>(k)];
    const std::uint16_t reset = rotation_reset_mask(rc.occluded);
    for (int j = 0; j < kFeatureJointCount; ++j) {
      const std::size_t o = static_cast<std::size_t>(j * kFeaturesPerJoint);
      if (bit(rc.occluded, j)) ++joint_hist[static_cast<std::size_t>(j)];
      for (std::size_t c = 0; c < 3; ++c) {
        ASSERT_EQ(out[o + c], bit(rc.occluded, j) ? 0.0f : clean[o + c]) << r << " " << j;
      }
      const bool reset_j = bit(reset, j);
      ASSERT_EQ(out[o + 3], reset_j ? 0.0f : clean[o + 3]);
      ASSERT_EQ(out[o + 4], reset_j ? 0.0f : clean[o + 4]);
      ASSERT_EQ(out[o + 5], reset_j ? 0.0f : clean[o + 5]);
      ASSERT_EQ(out[o + 6], reset_j ? 1.0f : clean[o + 6]);
    }
  }
  const double frac = static_cast<double>(occluded_rows) / rows;
  EXPECT_NEAR(frac, 0.16, 5 * std::sqrt(0.16 * 0.84 / rows));
  EXPECT_EQ(k_hist[0], rows - occluded_rows);
  for (int k = 7; k <= 16; ++k) EXPECT_EQ(k_hist[static_cast<std::size_t>(k)], 0);
  const double per_k = occluded_rows / 6.0;
  for (int k = 1; k <= 6; ++k) EXPECT_NEAR(k_hist[static_cast<std::size_t>(k)], per_k, 5 * std::sqrt(per_k)) << k;
  long total = 0;
  for (int c : joint_hist) total += c;
  const double per_joint = static_cast<double>(total) / 16.0;
  for (int c : joint_hist) EXPECT_NEAR(c, per_joint, 5 * std::sqrt(per_joint));
}

TEST(Noise, ParentRotationResetSkipsTheWaist) {
  // Explicit mask arithmetic: feature joint j is Kinect17 joint j + 1.
  // left_elbow (6, feature 5) -> parent left_shoulder (5, feature 4).
  EXPECT_EQ(rotation_reset_mask(1u << 5), (1u << 5) | (1u << 4));
  // torso (1, feature 0) and the hips (11 and 14, features 10 and 13) have the waist as parent.
  EXPECT_EQ(rotation_reset_mask(1u << 0), 1u << 0);
  EXPECT_EQ(rotation_reset_mask(1u << 10), 1u << 10);
  EXPECT_EQ(rotation_reset_mask(1u << 13), 1u << 13);
  // head (4, feature 3) -> neck (3, feature 2); left_shoulder (5, feature 4) -> collar (feature 1).
  EXPECT_EQ(rotation_reset_mask((1u << 3) | (1u << 4)), (1u << 3) | (1u << 2) | (1u << 4) | (1u << 1));
  for (int j = 0; j < kFeatureJointCount; ++j) {
    const int parent = kJointParent[static_cast<std::size_t>(j + 1)];
    const std::uint16_t expected = static_cast<std::uint16_t>((1u << j) | (parent == kWaist ? 0u : 1u << (parent - 1)));
    EXPECT_EQ(rotation_reset_mask(static_cast<std::uint16_t>(1u << j)), expected) << j;
  }
}

TEST(Noise, DisplacementStatistics) {
  NoiseParams params;
  params.displacement_prob = 0.3;
  params.sigma = 0.05;
  const std::vector<float> clean = clean_row();
  std::vector<float> out(kF);
  const int rows = 40000;
  long displaced = 0;
  double s1 = 0, s2 = 0;
  long n = 0;
  for (int r = 0; r < rows; ++r) {
    const RowCorruption rc = corrupt_row(clean, out, static_cast<std::uint64_t>(r), params, NoiseVariant::kDisplacements, 5);
    EXPECT_EQ(rc.occluded, 0);
    for (int j = 0; j < kFeatureJointCount; ++j) {
      const std::size_t o = static_cast<std::size_t>(j * kFeaturesPerJoint);
      for (std::size_t c = 3; c < 7; ++c) ASSERT_EQ(out[o + c], clean[o + c]);  // sigma_rot = 0
      if (!bit(rc.displaced, j)) {
        for (std::size_t c = 0; c < 3; ++c) ASSERT_EQ(out[o + c], clean[o + c]);
        continue;
      }
      ++displaced;
      for (std::size_t c = 0; c < 3; ++c) {
        const double d = static_cast<double>(out[o + c]) - static_cast<double>(clean[o + c]);
        s1 += d;
        s2 += d * d;
        ++n;
      }
    }
  }
  const double frac = static_cast<double>(displaced) / (rows * 16.0);
  EXPECT_NEAR(frac, 0.3, 5 * std::sqrt(0.3 * 0.7 / (rows * 16.0)));
  EXPECT_NEAR(s1 / static_cast<double>(n), 0.0, 5 * 0.05 / std::sqrt(static_cast<double>(n)));
  const double sd = std::sqrt(s2 / static_cast<double>(n));
  EXPECT_NEAR(sd, 0.05, 0.05 * 0.01);  // ~580k samples: the std is known to ~0.1 %
}

TEST(Noise, RotationDisplacementIsSmallAndOnThePositiveHemisphere) {
  NoiseParams params;
  params.displacement_prob = 1.0;
  params.sigma_rot_rad = 0.05;
  const std::vector<float> clean = clean_row();
  std::vector<float> out(kF);
  double s2 = 0;
  long n = 0;
  for (int r = 0; r < 5000; ++r) {
    corrupt_row(clean, out, static_cast<std::uint64_t>(r), params, NoiseVariant::kDisplacements, 11);
    for (int j = 0; j < kFeatureJointCount; ++j) {
      const std::size_t o = static_cast<std::size_t>(j * kFeaturesPerJoint);
      const Quat a = test::quat_of_xyzw(&clean[o + 3]);
      const Quat b = test::quat_of_xyzw(&out[o + 3]);
      EXPECT_GE(b.w(), 0.0);
      EXPECT_NEAR(b.norm(), 1.0, 1e-6);
      const double angle = rotation_angle_between(a, b);
      s2 += angle * angle;
      ++n;
    }
  }
  // |r|^2 with r ~ N(0, sigma^2 I3) has mean 3 sigma^2.
  EXPECT_NEAR(s2 / static_cast<double>(n), 3 * 0.05 * 0.05, 0.03 * 3 * 0.05 * 0.05);
}

TEST(Noise, BothIsDisplacementThenOcclusionWithSharedDraws) {
  NoiseParams params;
  params.occlusion_prob = 0.5;
  params.displacement_prob = 0.5;
  const std::size_t rows = 2000;
  const std::vector<float> clean = clean_rows(rows);
  std::vector<float> occ(clean.size()), dis(clean.size()), both(clean.size());
  std::vector<RowCorruption> m_occ(rows), m_dis(rows), m_both(rows);
  corrupt_rows(clean, occ, 100, params, NoiseVariant::kOcclusions, 3, m_occ);
  corrupt_rows(clean, dis, 100, params, NoiseVariant::kDisplacements, 3, m_dis);
  corrupt_rows(clean, both, 100, params, NoiseVariant::kBoth, 3, m_both);
  for (std::size_t r = 0; r < rows; ++r) {
    ASSERT_EQ(m_both[r].occluded, m_occ[r].occluded);
    ASSERT_EQ(m_both[r].displaced, m_dis[r].displaced);
    const std::uint16_t reset = rotation_reset_mask(m_both[r].occluded);
    for (int j = 0; j < kFeatureJointCount; ++j) {
      const std::size_t o = r * kF + static_cast<std::size_t>(j * kFeaturesPerJoint);
      for (std::size_t c = 0; c < 3; ++c) {
        ASSERT_EQ(both[o + c], bit(m_both[r].occluded, j) ? 0.0f : dis[o + c]);
      }
      for (std::size_t c = 3; c < 7; ++c) ASSERT_EQ(both[o + c], bit(reset, j) ? occ[o + c] : dis[o + c]);
    }
  }
}

TEST(Noise, ChunkedOutOfOrderAndThreadedCallsAreBitIdentical) {
  NoiseParams params;
  params.sigma_rot_rad = 0.02;
  const std::size_t rows = 3001;
  const std::size_t first = 12345;
  const std::vector<float> clean = clean_rows(rows);
  std::vector<float> reference(clean.size());
  corrupt_rows(clean, reference, first, params, NoiseVariant::kBoth, 77);

  // Chunks of 37 rows, last chunk first.
  const std::size_t chunk = 37;
  std::vector<float> chunked(clean.size(), -1.0f);
  for (std::size_t start = (rows - 1) / chunk * chunk;; start -= chunk) {
    const std::size_t count = std::min(chunk, rows - start);
    corrupt_rows(std::span<const float>(clean).subspan(start * kF, count * kF),
                 std::span<float>(chunked).subspan(start * kF, count * kF), first + start, params,
                 NoiseVariant::kBoth, 77);
    if (start == 0) break;
  }
  // Bit-identical by construction: every row, however the rows are grouped or scheduled, is the
  // one kernel corrupt_row_unchecked keyed by its global row index (counter-based draws), and its
  // arithmetic uses explicit std::fma, so no contraction choice differs (see OutputIsPinned).
  EXPECT_EQ(std::memcmp(chunked.data(), reference.data(), reference.size() * sizeof(float)), 0);

  // Four std::threads, interleaved rows.
  std::vector<float> threaded(clean.size(), -1.0f);
  std::vector<std::thread> pool;
  for (std::size_t t = 0; t < 4; ++t) {
    pool.emplace_back([&, t] {
      for (std::size_t r = t; r < rows; r += 4) {
        corrupt_row(std::span<const float>(clean).subspan(r * kF, kF), std::span<float>(threaded).subspan(r * kF, kF),
                    first + r, params, NoiseVariant::kBoth, 77);
      }
    });
  }
  for (std::thread& th : pool) th.join();
  EXPECT_EQ(std::memcmp(threaded.data(), reference.data(), reference.size() * sizeof(float)), 0);

#ifdef _OPENMP
  std::vector<float> omp(clean.size(), -1.0f);
  const long n_chunks = static_cast<long>((rows + chunk - 1) / chunk);
#pragma omp parallel for schedule(dynamic, 1)
  for (long c = 0; c < n_chunks; ++c) {
    const std::size_t start = static_cast<std::size_t>(c) * chunk;
    const std::size_t count = std::min(chunk, rows - start);
    corrupt_rows(std::span<const float>(clean).subspan(start * kF, count * kF),
                 std::span<float>(omp).subspan(start * kF, count * kF), first + start, params, NoiseVariant::kBoth, 77);
  }
  EXPECT_EQ(std::memcmp(omp.data(), reference.data(), reference.size() * sizeof(float)), 0);
#endif

  // In place gives the same result as out of place.
  std::vector<float> in_place = clean;
  corrupt_rows(in_place, in_place, first, params, NoiseVariant::kBoth, 77);
  EXPECT_EQ(std::memcmp(in_place.data(), reference.data(), reference.size() * sizeof(float)), 0);
}

TEST(Noise, SeedReproducesAndDifferentSeedDiffers) {
  NoiseParams params;
  const std::size_t rows = 500;
  const std::vector<float> clean = clean_rows(rows);
  std::vector<float> a(clean.size()), b(clean.size()), c(clean.size());
  corrupt_rows(clean, a, 0, params, NoiseVariant::kBoth, 1);
  corrupt_rows(clean, b, 0, params, NoiseVariant::kBoth, 1);
  corrupt_rows(clean, c, 0, params, NoiseVariant::kBoth, 2);
  EXPECT_EQ(a, b);
  std::size_t differing = 0;
  for (std::size_t i = 0; i < a.size(); ++i) differing += a[i] != c[i] ? 1 : 0;
  EXPECT_GT(differing, a.size() / 20);
  // The row index is part of the key: the same clean row at another index gets other noise.
  std::vector<float> shifted(clean.size());
  corrupt_rows(clean, shifted, 1, params, NoiseVariant::kBoth, 1);
  EXPECT_NE(a, shifted);
}

TEST(Noise, InvalidParametersAreRejectedWithTheirName) {
  auto message = [](NoiseParams p) -> std::string {
    try {
      p.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  NoiseParams p;
  EXPECT_EQ(message(p), "");
  p.occlusion_prob = 1.5;
  EXPECT_NE(message(p).find("occlusion_prob must be in [0, 1]"), std::string::npos);
  p = NoiseParams{};
  p.occluded_min = 4;
  p.occluded_max = 3;
  EXPECT_NE(message(p).find("occluded_max must be in [occluded_min, 16] = [4, 16], got 3"), std::string::npos);
  p = NoiseParams{};
  p.occluded_max = 17;
  EXPECT_NE(message(p).find("occluded_max"), std::string::npos);
  p = NoiseParams{};
  p.sigma = -0.1;
  EXPECT_NE(message(p).find("sigma must be finite and >= 0"), std::string::npos);
  p = NoiseParams{};
  p.displacement_prob = std::nan("");
  EXPECT_NE(message(p).find("displacement_prob"), std::string::npos);
  std::vector<float> row(kF), out(kF);
  p = NoiseParams{};
  p.occluded_min = -1;
  EXPECT_THROW(corrupt_row(row, out, 0, p, NoiseVariant::kBoth, 0), std::invalid_argument);
}

namespace {

PoseSequence world_sequence(int frames) {
  PoseSequence s;
  s.fps = 30;
  s.resize(frames);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      s.position_m[i] = Vec3(0.1 * j + 0.001 * f, 1.0 + 0.02 * j, 2.5);
      s.rotation[i] = Quat(Eigen::AngleAxisd(0.1 * j, Vec3::UnitY()));
      s.confidence[i] = 0.9f;
    }
  }
  return s;
}

}  // namespace

TEST(Noise, WorldSpaceOcclusionAndDisplacement) {
  WorldNoiseParams params;
  params.occlusion_prob = 0.4;
  params.displacement_prob = 0.5;
  params.sigma_m = 0.02;
  const int frames = 20000;
  const PoseSequence clean = world_sequence(frames);
  PoseSequence noisy;
  std::vector<RowCorruption> masks(static_cast<std::size_t>(frames));
  corrupt_sequence_world(clean, noisy, params, NoiseVariant::kBoth, 9, 0, masks);
  ASSERT_EQ(noisy.frames, frames);
  int occluded_frames = 0;
  double s2 = 0;
  long n = 0;
  for (int f = 0; f < frames; ++f) {
    const RowCorruption& rc = masks[static_cast<std::size_t>(f)];
    occluded_frames += rc.occluded != 0 ? 1 : 0;
    const std::size_t w = PoseSequence::at(f, kWaist);
    ASSERT_EQ(noisy.position_m[w], clean.position_m[w]);  // the waist is never touched
    ASSERT_EQ(noisy.confidence[w], clean.confidence[w]);
    for (int j = 0; j < kFeatureJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j + 1);
      if (bit(rc.occluded, j)) {
        ASSERT_EQ(noisy.confidence[i], 0.0f);
        ASSERT_EQ(noisy.position_m[i], Vec3::Zero());
        ASSERT_TRUE(noisy.rotation[i].coeffs() == Quat::Identity().coeffs());
        continue;
      }
      ASSERT_EQ(noisy.confidence[i], clean.confidence[i]);
      ASSERT_TRUE(noisy.rotation[i].coeffs() == clean.rotation[i].coeffs());
      if (!bit(rc.displaced, j)) {
        ASSERT_EQ(noisy.position_m[i], clean.position_m[i]);
        continue;
      }
      const Vec3 d = noisy.position_m[i] - clean.position_m[i];
      s2 += d.squaredNorm();
      n += 3;
    }
  }
  EXPECT_NEAR(static_cast<double>(occluded_frames) / frames, 0.4, 5 * std::sqrt(0.4 * 0.6 / frames));
  EXPECT_NEAR(std::sqrt(s2 / static_cast<double>(n)), 0.02, 0.02 * 0.01);

  // Chunking by first_frame_index reproduces the whole-sequence result, and in place works.
  PoseSequence tail = clean;
  tail.frames = frames - 7;
  tail.position_m.erase(tail.position_m.begin(), tail.position_m.begin() + 7 * kJointCount);
  tail.rotation.erase(tail.rotation.begin(), tail.rotation.begin() + 7 * kJointCount);
  tail.confidence.erase(tail.confidence.begin(), tail.confidence.begin() + 7 * kJointCount);
  corrupt_sequence_world(tail, tail, params, NoiseVariant::kBoth, 9, 7);
  for (int f = 0; f < frames - 7; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      ASSERT_EQ(tail.position_m[PoseSequence::at(f, j)], noisy.position_m[PoseSequence::at(f + 7, j)]);
      ASSERT_EQ(tail.confidence[PoseSequence::at(f, j)], noisy.confidence[PoseSequence::at(f + 7, j)]);
    }
  }
}

TEST(Noise, OutputIsPinned) {
  // A checksum of one fixed configuration, so that any change to the noise stream (which would
  // silently change every training set) is noticed. Integer draws are exact everywhere and the
  // arithmetic uses explicit std::fma, so this holds for any compiler flags (checked: -O0,
  // x86-64 without FMA, x86-64-v3, -march=native); only a libm whose log/sin/cos differ from
  // glibc's in the last bit could change it.
  const std::size_t rows = 20000;
  std::vector<float> clean(rows * kF), out(clean.size());
  for (std::size_t i = 0; i < clean.size(); ++i) clean[i] = static_cast<float>(static_cast<int>(i % 97) - 30) / 64.0f;
  NoiseParams params;
  params.sigma_rot_rad = 0.03;
  params.displacement_prob = 0.6;
  corrupt_rows(clean, out, 0, params, NoiseVariant::kBoth, 12345);
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a over the float bit patterns
  for (float f : out) {
    std::uint32_t u = 0;
    std::memcpy(&u, &f, sizeof u);
    h = (h ^ u) * 1099511628211ULL;
  }
  EXPECT_EQ(h, 0x552cc7f061fbcbdfULL);
}

}  // namespace test_noise
