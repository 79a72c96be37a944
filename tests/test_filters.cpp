#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "mocap/filters.h"
#include "mocap/kinect17.h"

namespace test_filters {

using namespace posemend;

namespace {

// One joint per test signal is enough; a second joint checks the joints are independent.
PointSequence constant_sequence(int frames, int joints) {
  PointSequence s;
  s.resize(frames, joints);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < joints; ++j) s.set_point(f, j, Vec3(0.3 + j, -1.2, 2.5 - 0.1 * j));
  }
  return s;
}

// Joint 0 moves along a ramp; the mask follows `pattern` ('.' valid, 'x' invalid).
PointSequence ramp_with_gaps(const char* pattern) {
  const int frames = static_cast<int>(std::char_traits<char>::length(pattern));
  PointSequence s;
  s.resize(frames, 1);
  for (int f = 0; f < frames; ++f) {
    s.set_point(f, 0, Vec3(0.1 * f, 1.0 - 0.05 * f * f, 3.0));
    s.valid[s.at(f, 0)] = pattern[f] == '.' ? 1 : 0;
  }
  return s;
}

}  // namespace

TEST(Filters, ConstantSignalPassesUnchanged) {
  const PointSequence in = constant_sequence(60, 3);
  const PointSequence hold = hold_last(in);
  const PointSequence interp = interpolate_gaps(in);
  const PointSequence euro = one_euro(in, 30.0, OneEuroParams{1.0, 0.5, 1.0});
  const PointSequence holt = kinect_holt(in, KinectSmoothingParams::sdk_default());
  const PointSequence holt2 = kinect_holt(in, KinectSmoothingParams::smoothed_with_some_latency());
  for (const PointSequence* out : {&hold, &interp, &euro, &holt, &holt2}) {
    for (int f = 0; f < in.frames; ++f) {
      for (int j = 0; j < in.joints; ++j) {
        EXPECT_LT((out->point(f, j) - in.point(f, j)).norm(), 1e-12) << f << " " << j;
        EXPECT_EQ(out->valid[out->at(f, j)], 1);
      }
    }
  }
}

TEST(Filters, HoldLastFillsGapsWithTheLastValidValue) {
  const PointSequence in = ramp_with_gaps("xx..xxx.x..");
  const PointSequence out = hold_last(in);
  const int expected_source[] = {-1, -1, 2, 3, 3, 3, 3, 7, 7, 9, 10};
  for (int f = 0; f < in.frames; ++f) {
    const int src = expected_source[f];
    if (src < 0) {
      EXPECT_EQ(out.valid[out.at(f, 0)], 0) << f;
      EXPECT_EQ(out.point(f, 0), in.point(f, 0)) << f;  // passed through
    } else {
      EXPECT_EQ(out.valid[out.at(f, 0)], 1) << f;
      EXPECT_EQ(out.point(f, 0), in.point(src, 0)) << f;
    }
  }
  EXPECT_EQ(HoldLastFilter(1).latency_frames(), 0);
}

// A chain root -> a -> b: a hidden joint keeps its last offset from its parent's output, so it
// follows the parent (held or not); a root is held like hold_last; before its first valid frame a
// joint passes through invalid.
TEST(Filters, HoldLastBoneFollowsTheParent) {
  PointSequence in;
  in.resize(4, 3);
  for (int f = 0; f < 4; ++f) {
    in.set_point(f, 0, Vec3(f, 0, 0));                // the root moves along x
    in.set_point(f, 1, Vec3(f, 1, 0));                // a: 1 above it
    in.set_point(f, 2, Vec3(f + 0.5, 2, 0));          // b: 1 above a, 0.5 to the side
  }
  in.valid[in.at(0, 2)] = 0;                           // b before its first valid frame
  in.valid[in.at(2, 2)] = in.valid[in.at(3, 2)] = 0;   // b hidden in frames 2, 3
  in.valid[in.at(3, 1)] = 0;                           // a hidden in frame 3
  in.valid[in.at(3, 0)] = 0;                           // the root hidden in frame 3
  const PointSequence out = hold_last_bone(in, {-1, 0, 1});
  EXPECT_EQ(out.valid[out.at(0, 2)], 0);
  EXPECT_EQ(out.point(0, 2), in.point(0, 2));
  EXPECT_LT((out.point(2, 2) - Vec3(2.5, 2, 0)).norm(), 1e-12) << "b follows a";
  EXPECT_LT((out.point(3, 0) - Vec3(2, 0, 0)).norm(), 1e-12) << "the root is held";
  EXPECT_LT((out.point(3, 1) - Vec3(2, 1, 0)).norm(), 1e-12) << "a follows the held root";
  EXPECT_LT((out.point(3, 2) - Vec3(2.5, 2, 0)).norm(), 1e-12) << "b follows the held a";
  for (int f = 1; f < 4; ++f)
    for (int j = 0; j < 3; ++j) EXPECT_EQ(out.valid[out.at(f, j)], 1) << f << " " << j;
  // With a root only it is hold_last.
  const PointSequence ramp = ramp_with_gaps("xx..xxx.x..");
  const PointSequence a = hold_last(ramp), b = hold_last_bone(ramp, {-1});
  EXPECT_EQ(a.xyz, b.xyz);
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_THROW(HoldBoneFilter({0}), std::logic_error) << "a parent must come before its child";
}

TEST(Filters, InterpolationFillsGapsLinearlyAndHoldsAtTheEdges) {
  const PointSequence in = ramp_with_gaps("xx..xxx.x..xxx");
  const PointSequence out = interpolate_gaps(in);
  for (int f = 0; f < in.frames; ++f) EXPECT_EQ(out.valid[out.at(f, 0)], 1) << f;
  // Leading gap: the first valid value.
  EXPECT_EQ(out.point(0, 0), in.point(2, 0));
  EXPECT_EQ(out.point(1, 0), in.point(2, 0));
  // Interior gap 4..6 between frames 3 and 7: a quarter, a half, three quarters.
  for (int f = 4; f <= 6; ++f) {
    const double t = (f - 3) / 4.0;
    const Vec3 expected = in.point(3, 0) + t * (in.point(7, 0) - in.point(3, 0));
    EXPECT_LT((out.point(f, 0) - expected).norm(), 1e-15) << f;
  }
  // x changes linearly, so the interpolation is exact there; y is quadratic, so it is not.
  EXPECT_NEAR(out.point(8, 0).x(), in.point(8, 0).x(), 1e-15);
  EXPECT_NE(out.point(8, 0).y(), in.point(8, 0).y());
  // Trailing gap: the last valid value.
  for (int f = 11; f < 14; ++f) EXPECT_EQ(out.point(f, 0), in.point(10, 0));
  // Valid frames are untouched.
  for (int f : {2, 3, 7, 9, 10}) EXPECT_EQ(out.point(f, 0), in.point(f, 0));
  // A joint that is never valid stays invalid and unchanged.
  const PointSequence none = interpolate_gaps(ramp_with_gaps("xxxx"));
  for (int f = 0; f < 4; ++f) EXPECT_EQ(none.valid[none.at(f, 0)], 0);
}

namespace {

PointSequence run_gap_interpolator(const PointSequence& in, int max_gap) {
  GapInterpolator filter(in.joints, max_gap);
  EXPECT_EQ(filter.latency_frames(), max_gap);
  PointSequence out;
  out.resize(in.frames, in.joints);
  const std::size_t n = static_cast<std::size_t>(in.joints);
  std::size_t emitted = 0;
  auto slot_xyz = [&] { return std::span<double>(out.xyz).subspan(emitted * n * 3, n * 3); };
  auto slot_valid = [&] { return std::span<std::uint8_t>(out.valid).subspan(emitted * n, n); };
  for (int f = 0; f < in.frames; ++f) {
    std::vector<double> xyz(n * 3);
    std::vector<std::uint8_t> valid(n);
    const bool got = filter.push(in.frame_xyz(f), in.frame_valid(f), xyz, valid);
    EXPECT_EQ(got, f >= max_gap) << f;
    if (got) {
      std::copy(xyz.begin(), xyz.end(), slot_xyz().begin());
      std::copy(valid.begin(), valid.end(), slot_valid().begin());
      ++emitted;
    }
  }
  while (emitted < static_cast<std::size_t>(in.frames) && filter.flush(slot_xyz(), slot_valid())) ++emitted;
  std::vector<double> xyz(n * 3);
  std::vector<std::uint8_t> valid(n);
  EXPECT_FALSE(filter.flush(xyz, valid));
  EXPECT_EQ(emitted, static_cast<std::size_t>(in.frames));
  return out;
}

}  // namespace

TEST(Filters, StreamingInterpolationMatchesOfflineWhenTheLookAheadCoversTheGaps) {
  const char* pattern = "xx..xxx.x..xxx.xxxxx.";
  const PointSequence in = ramp_with_gaps(pattern);
  const PointSequence offline = interpolate_gaps(in);
  // Longest gap 5 and leading gap 2: any look-ahead >= 5 matches offline exactly. Exact by
  // construction: both fill a gap with the one formula lerp_frames (mocap/filters.cpp) on the
  // same two frames, and the rest are copies.
  for (int g : {5, 8, 30}) {
    const PointSequence stream = run_gap_interpolator(in, g);
    EXPECT_EQ(stream.xyz, offline.xyz) << g;
    EXPECT_EQ(stream.valid, offline.valid) << g;
  }
  // With a look-ahead of 3 the 5-frame gap (frames 15..19) holds frame 14 instead.
  const PointSequence short_stream = run_gap_interpolator(in, 3);
  for (int f = 15; f <= 19; ++f) EXPECT_EQ(short_stream.point(f, 0), in.point(14, 0)) << f;
  for (int f = 0; f < 15; ++f) EXPECT_EQ(short_stream.point(f, 0), offline.point(f, 0)) << f;
  // With no look-ahead at all it is hold-last (plus nothing for a leading gap).
  const PointSequence zero = run_gap_interpolator(in, 0);
  const PointSequence hold = hold_last(in);
  EXPECT_EQ(zero.xyz, hold.xyz);
  EXPECT_EQ(zero.valid, hold.valid);
}

TEST(Filters, OneEuroWithBetaZeroIsAFirstOrderLowPass) {
  const double rate = 30.0, fc = 1.7;
  const double alpha = one_euro_alpha(fc, rate);
  // Closed form: alpha = 1 / (1 + tau / Te), tau = 1 / (2 pi fc), Te = 1 / rate.
  EXPECT_NEAR(alpha, 1.0 / (1.0 + rate / (2.0 * std::numbers::pi * fc)), 1e-15);
  PointSequence step;
  step.resize(40, 1);
  for (int f = 1; f < 40; ++f) step.set_point(f, 0, Vec3(1.0, -2.0, 0.5));
  step.set_point(0, 0, Vec3(1e-3, 1e-3, 1e-3));  // the first sample initialises the state
  const PointSequence out = one_euro(step, rate, OneEuroParams{fc, 0.0, 1.0});
  const Vec3 x0(1e-3, 1e-3, 1e-3), x1(1.0, -2.0, 0.5);
  EXPECT_EQ(out.point(0, 0), x0);
  for (int k = 1; k < 40; ++k) {
    const Vec3 expected = x1 + std::pow(1.0 - alpha, k) * (x0 - x1);
    EXPECT_LT((out.point(k, 0) - expected).norm(), 1e-12) << k;
  }
  EXPECT_EQ(OneEuroFilter(1, rate).latency_frames(), 0);
}

TEST(Filters, OneEuroBetaRaisesTheCutoffWhenMoving) {
  PointSequence ramp;
  ramp.resize(120, 1);
  for (int f = 0; f < 120; ++f) ramp.set_point(f, 0, Vec3(0.02 * f, 0.0, 1.0));
  const PointSequence slow = one_euro(ramp, 30.0, OneEuroParams{1.0, 0.0, 1.0});
  const PointSequence fast = one_euro(ramp, 30.0, OneEuroParams{1.0, 5.0, 1.0});
  // Less lag with beta > 0; with beta = 0 the ramp lag tends to (1 - alpha) / alpha frames.
  const double lag_slow = (ramp.point(119, 0).x() - slow.point(119, 0).x()) / 0.02;
  const double lag_fast = (ramp.point(119, 0).x() - fast.point(119, 0).x()) / 0.02;
  const double alpha = one_euro_alpha(1.0, 30.0);
  EXPECT_NEAR(lag_slow, (1.0 - alpha) / alpha, 1e-3);
  EXPECT_LT(lag_fast, 0.5 * lag_slow);
}

TEST(Filters, SmoothersResetOnInvalidFrames) {
  PointSequence s;
  s.resize(6, 1);
  for (int f = 0; f < 6; ++f) s.set_point(f, 0, Vec3(f, 2.0 * f, 1.0));
  s.valid[s.at(3, 0)] = 0;
  const PointSequence euro = one_euro(s, 30.0);
  const PointSequence holt = kinect_holt(s);
  for (const PointSequence* out : {&euro, &holt}) {
    EXPECT_EQ(out->valid[out->at(3, 0)], 0);
    EXPECT_EQ(out->point(3, 0), s.point(3, 0));  // passed through
    EXPECT_EQ(out->point(4, 0), s.point(4, 0));  // first sample after the reset
    EXPECT_EQ(out->valid[out->at(4, 0)], 1);
  }
  // The Kinect filter also treats an exact (0, 0, 0) as not tracked.
  s.valid[s.at(3, 0)] = 1;
  s.set_point(3, 0, Vec3::Zero());
  const PointSequence holt0 = kinect_holt(s);
  EXPECT_EQ(holt0.valid[holt0.at(3, 0)], 0);
  EXPECT_EQ(holt0.point(4, 0), s.point(4, 0));
}

TEST(Filters, KinectHoltStartUpFollowsTheSdkSample) {
  KinectSmoothingParams p;  // 0.5 / 0.5 / 0.5 / 0.05 / 0.04
  p.max_deviation_radius_m = 10.0;
  KinectHoltFilter filter(1, p);
  const Vec3 a(1.0, 0.0, 2.0), b(1.2, 0.1, 2.0);
  std::vector<double> out(3);
  std::vector<std::uint8_t> v(1), valid = {1};
  filter.push(std::vector<double>{a.x(), a.y(), a.z()}, valid, out, v);
  EXPECT_EQ(Vec3(out[0], out[1], out[2]), a);  // f = x, b = 0
  filter.push(std::vector<double>{b.x(), b.y(), b.z()}, valid, out, v);
  const Vec3 f1 = 0.5 * (a + b);
  const Vec3 trend = 0.5 * (f1 - a);
  EXPECT_LT((Vec3(out[0], out[1], out[2]) - (f1 + 0.5 * trend)).norm(), 1e-14);
  // Third frame: the full recursion. b is 0.2 m from f1's 0.05 jitter radius: no jitter pull.
  const Vec3 c(1.5, 0.1, 2.0);
  filter.push(std::vector<double>{c.x(), c.y(), c.z()}, valid, out, v);
  const Vec3 f2 = 0.5 * c + 0.5 * (f1 + trend);
  const Vec3 trend2 = 0.5 * (f2 - f1) + 0.5 * trend;
  EXPECT_LT((Vec3(out[0], out[1], out[2]) - (f2 + 0.5 * trend2)).norm(), 1e-14);
}

TEST(Filters, KinectHoltJitterAndMaxDeviation) {
  // Jitter only: smoothing, correction, prediction 0. A small move of d < r is scaled by d / r.
  {
    KinectHoltFilter filter(1, KinectSmoothingParams{0.0, 0.0, 0.0, 0.05, 10.0});
    std::vector<double> out(3);
    std::vector<std::uint8_t> v(1), valid = {1};
    for (int i = 0; i < 3; ++i) filter.push(std::vector<double>{0.5, 1.0, 2.0}, valid, out, v);
    filter.push(std::vector<double>{0.52, 1.0, 2.0}, valid, out, v);
    EXPECT_NEAR(out[0], 0.5 + (0.02 / 0.05) * 0.02, 1e-12);
    // A move beyond the radius is taken as it is.
    filter.push(std::vector<double>{0.7, 1.0, 2.0}, valid, out, v);
    EXPECT_EQ(out[0], 0.7);
  }
  // Max deviation: heavy smoothing lags a step, but never by more than the radius.
  {
    KinectHoltFilter filter(1, KinectSmoothingParams{0.95, 0.1, 0.0, 0.0, 0.04});
    std::vector<double> out(3);
    std::vector<std::uint8_t> v(1), valid = {1};
    for (int i = 0; i < 5; ++i) filter.push(std::vector<double>{0.0, 1.0, 2.0}, valid, out, v);
    filter.push(std::vector<double>{0.5, 1.0, 2.0}, valid, out, v);
    EXPECT_NEAR(out[0], 0.5 - 0.04, 1e-12);  // clamped onto the sphere around the raw point
    EXPECT_NEAR(out[1], 1.0, 1e-15);
  }
}

// A canary for the toolchain, not for the filter. GCC 12.2 (Debian 12.2.0-14) with -march=native
// on this machine (rocketlake; -march=x86-64-v4 too) miscompiles a struct of doubles whose first
// four members are {x, x, 0, 0} when it is passed by value: the callee receives {x, x, x, x}
// (a broadcast without the zeroed upper lanes). -march=x86-64-v3, -fno-tree-slp-vectorize,
// -mprefer-vector-width=128 and -O1 are correct. Seen in tests/test_filters.cpp first as a Holt
// filter that ignored prediction = 0. If this fails, any target built with these flags may be
// silently miscompiled: fix the flags, not this test.
TEST(Filters, ToolchainPassesSmallDoubleAggregatesIntact) {
  const KinectHoltFilter filter(1, KinectSmoothingParams{0.5, 0.5, 0.0, 0.0, 100.0});
  EXPECT_EQ(filter.params().smoothing, 0.5);
  EXPECT_EQ(filter.params().correction, 0.5);
  EXPECT_EQ(filter.params().prediction, 0.0);
  EXPECT_EQ(filter.params().jitter_radius_m, 1e-4);  // 0 clamped to the SDK's floor
  EXPECT_EQ(filter.params().max_deviation_radius_m, 100.0);
}

TEST(Filters, KinectHoltTracksARampWithoutLagAndPredictionLeadsIt) {
  const double v = 0.01;  // m / frame, above the 1e-4 m jitter floor
  PointSequence ramp;
  ramp.resize(400, 1);
  for (int f = 0; f < 400; ++f) ramp.set_point(f, 0, Vec3(v * f, 1.0, 2.0));
  // Prediction 0, jitter 0 (clamped to 1e-4 m), no max deviation: the output converges onto the
  // raw ramp: the trend absorbs the velocity.
  const PointSequence flat = kinect_holt(ramp, KinectSmoothingParams{0.5, 0.4, 0.0, 0.0, 100.0});
  EXPECT_NEAR(flat.point(399, 0).x(), ramp.point(399, 0).x(), 1e-9);
  // Prediction p: leads the raw data by p frames of motion.
  const PointSequence lead = kinect_holt(ramp, KinectSmoothingParams{0.5, 0.4, 2.0, 0.0, 100.0});
  EXPECT_NEAR(lead.point(399, 0).x(), ramp.point(399, 0).x() + 2.0 * v, 1e-9);
  // ... unless the max deviation radius is smaller than that lead.
  const PointSequence clamped = kinect_holt(ramp, KinectSmoothingParams{0.5, 0.4, 2.0, 0.0, 0.005});
  EXPECT_NEAR(clamped.point(399, 0).x(), ramp.point(399, 0).x() + 0.005, 1e-9);
  EXPECT_EQ(KinectHoltFilter(1).latency_frames(), 0);
}

TEST(Filters, InvalidParametersAreRejected) {
  EXPECT_THROW(OneEuroFilter(1, 0.0), std::invalid_argument);
  EXPECT_THROW(OneEuroFilter(1, 30.0, OneEuroParams{-1.0, 0.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(OneEuroFilter(1, 30.0, OneEuroParams{1.0, -0.1, 1.0}), std::invalid_argument);
  EXPECT_THROW(KinectHoltFilter(1, KinectSmoothingParams{1.5, 0.5, 0.5, 0.05, 0.04}), std::invalid_argument);
  EXPECT_THROW(KinectHoltFilter(1, KinectSmoothingParams{0.5, 0.5, -1.0, 0.05, 0.04}), std::invalid_argument);
  EXPECT_THROW(GapInterpolator(1, -1), std::invalid_argument);
  EXPECT_THROW(HoldLastFilter(0), std::invalid_argument);
  try {
    KinectHoltFilter(1, KinectSmoothingParams{0.5, 2.0, 0.5, 0.05, 0.04});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("correction must be in [0"), std::string::npos) << e.what();
  }
}

TEST(Filters, PointsFromPoseUsesConfidenceAsTheMask) {
  PoseSequence pose;
  pose.resize(2);
  pose.position_m[PoseSequence::at(1, kHead)] = Vec3(0.1, 1.7, 2.0);
  pose.confidence[PoseSequence::at(1, kHead)] = 0.0f;
  const PointSequence s = points_from_pose(pose);
  EXPECT_EQ(s.joints, kJointCount);
  EXPECT_EQ(s.frames, 2);
  EXPECT_EQ(s.point(1, kHead), Vec3(0.1, 1.7, 2.0));
  EXPECT_EQ(s.valid[s.at(1, kHead)], 0);
  EXPECT_EQ(s.valid[s.at(0, kHead)], 1);
}

// Issue 15: one bad frame must not poison the frames after it. A NaN or infinite point counts as
// invalid (the smoother resets, the gap filler does not hold it), and finite values huge enough
// to overflow a step restart the joint instead of leaving a non-finite state behind. Before the
// fix, One Euro's state stayed NaN for every later frame.
TEST(Filters, NoFilterStateTakesANonFiniteValue) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  // Frames 0-3 normal, 4: NaN, 5: inf, 6-8: +-1e308 (the One Euro derivative overflows), 9-19 normal.
  PointSequence s = constant_sequence(20, 1);
  s.set_point(4, 0, Vec3(nan, 0, 0));
  s.set_point(5, 0, Vec3(0, inf, 0));
  s.set_point(6, 0, Vec3(1e308, 1e308, 1e308));
  s.set_point(7, 0, Vec3(-1e308, -1e308, -1e308));
  s.set_point(8, 0, Vec3(1e308, 1e308, 1e308));
  const Vec3 p = constant_sequence(1, 1).point(0, 0);
  auto finite_after = [&](const PointSequence& out, int from, double tol) {
    for (int f = from; f < out.frames; ++f) {
      if (!out.point(f, 0).allFinite()) return false;
      if (f >= 12 && (out.point(f, 0) - p).norm() > tol) return false;  // back on the signal
    }
    return true;
  };
  OneEuroFilter euro(1, 30.0, OneEuroParams{1.0, 0.5, 1.0});
  PointSequence e;
  e.resize(s.frames, 1);
  for (int f = 0; f < s.frames; ++f)
    euro.push(s.frame_xyz(f), s.frame_valid(f), std::span<double>(e.xyz).subspan(static_cast<std::size_t>(f) * 3, 3),
              std::span<std::uint8_t>(e.valid).subspan(static_cast<std::size_t>(f), 1));
  EXPECT_EQ(e.valid[4], 0);
  EXPECT_EQ(e.valid[5], 0);
  EXPECT_GE(euro.non_finite_resets(), 1);  // frame 8's step overflowed and restarted the joint
  // Frame 9's step from 1e308 back to the signal overflows too, so the joint restarts on the
  // signal itself: finite, and on it, from there on.
  EXPECT_TRUE(finite_after(e, 9, 1e-9)) << e.point(12, 0).transpose();
  EXPECT_TRUE(finite_after(kinect_holt(s), 9, 1e-6));
  const PointSequence held = hold_last(s);
  EXPECT_EQ(held.point(4, 0), p);  // the NaN frame is filled with the last good value, not held
  EXPECT_TRUE(held.point(5, 0).allFinite());
  const PointSequence gaps = interpolate_gaps(s);
  for (int f = 0; f < s.frames; ++f) EXPECT_TRUE(gaps.point(f, 0).allFinite()) << f;
}

}  // namespace test_filters
