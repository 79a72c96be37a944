// The honest protocol's figures on tiny synthetic data with hand-computed answers: MPJPE on
// visible and occluded joints, the error by gap age and its doubling length (train/eval_metrics.h),
// and the honest Kinect analog's recovery of hidden joints (train/eval_kinect.h).
#include <gtest/gtest.h>

#include <cmath>

#include "train/eval_kinect.h"
#include "train/eval_metrics.h"

namespace test_eval_metrics {

using namespace posemend;

namespace {

// `frames` rows of 17 joints at the origin.
WorldPoses still(std::size_t frames) {
  WorldPoses w;
  w.p.assign(frames * kJointCount, Vec3::Zero());
  w.q.assign(frames * kJointCount, Quat::Identity());
  return w;
}

const Cell* find(const EvalResult& r, const std::string& name) {
  for (const auto& m : r.methods)
    if (m.name == name) {
      const auto it = m.kinect_hidden_cells.find("hidden");
      return it == m.kinect_hidden_cells.end() ? nullptr : &it->second;
    }
  return nullptr;
}

}  // namespace

// A joint moving at 1 mm per frame, hidden for a gap of 6 frames: hold-last's error at gap age a
// is a mm, so the mean over the gap is 3.5 mm and the error doubles at age 2; the visible
// joints are exact.
TEST(EvalMetrics, HoldLastOnAConstantVelocityGap) {
  const std::size_t frames = 12;
  WorldPoses clean = still(frames);
  for (std::size_t f = 0; f < frames; ++f) clean.p[f * kJointCount + 3] = Vec3(0.001 * static_cast<double>(f), 0, 0);
  std::vector<std::uint16_t> mask(frames, 0);
  for (std::size_t f = 3; f < 9; ++f) mask[f] = 1u << 2;  // Kinect17 joint 3 = feature joint 2
  const RowRuns runs = {{0, frames}};
  const WorldPoses held = filter_positions(clean, mask, runs, [](const PointSequence& p) { return hold_last(p); });
  Cell c;
  score_positions(held, clean, mask, runs, false, c);
  EXPECT_NEAR(c.mpjpe_occluded_mm, 3.5, 1e-9);
  EXPECT_NEAR(c.mpjpe_visible_mm, 0.0, 1e-12);
  EXPECT_NEAR(c.mpjpe_mm, 6 * 3.5 / (16.0 * frames), 1e-9);
  for (int a = 1; a <= 6; ++a) {
    EXPECT_EQ(c.gap.count[static_cast<std::size_t>(a - 1)], 1) << a;
    EXPECT_NEAR(c.gap.error_mm[static_cast<std::size_t>(a - 1)], a, 1e-9) << a;
  }
  EXPECT_EQ(c.gap.count[6], 0);
  EXPECT_TRUE(std::isnan(c.gap.error_mm[6]));
  EXPECT_EQ(c.gap.max_age, 6);
  EXPECT_EQ(c.gap.doubling_frames, 2);
  EXPECT_EQ(c.gap.doubling_text(), "2");
}

// An error that grows linearly from an offset, e(a) = 3 + a mm, first reaches 2 e(1) = 8 at
// a = 2 + 3 / 1 = 5; a constant error never doubles ("> max"); no occlusion: undefined.
TEST(EvalMetrics, DoublingLengthOfLinearAndConstantErrors) {
  const std::size_t frames = 10;
  const WorldPoses clean = still(frames);
  std::vector<std::uint16_t> mask(frames, 1u << 5);
  const RowRuns runs = {{0, frames}};
  WorldPoses linear = clean, constant = clean;
  for (std::size_t f = 0; f < frames; ++f) {
    linear.p[f * kJointCount + 6] = Vec3(0, 0.001 * (3.0 + static_cast<double>(f + 1)), 0);
    constant.p[f * kJointCount + 6] = Vec3(0, 0, 0.004);
  }
  Cell c;
  score_positions(linear, clean, mask, runs, false, c);
  EXPECT_EQ(c.gap.doubling_frames, 5);
  EXPECT_NEAR(c.gap.error_mm[4], 8.0, 1e-9);
  score_positions(constant, clean, mask, runs, false, c);
  EXPECT_EQ(c.gap.doubling_frames, 0);
  EXPECT_EQ(c.gap.doubling_text(), "> 10");
  score_positions(constant, clean, std::vector<std::uint16_t>(frames, 0), runs, false, c);
  EXPECT_EQ(c.gap.doubling_frames, -1);
  EXPECT_EQ(c.gap.doubling_text(), "-");
  EXPECT_TRUE(std::isnan(c.mpjpe_occluded_mm));
}

// Gap ages restart after a visible frame and at a run's first row, and ages beyond kMaxGapAge
// are not binned.
TEST(EvalMetrics, GapAgesRestartAtVisibleFramesAndRuns) {
  // Run A: occluded, occluded, visible, occluded; run B: occluded throughout (kMaxGapAge + 2).
  const std::size_t b_len = kMaxGapAge + 2, frames = 4 + b_len;
  std::vector<std::uint16_t> mask(frames, 1u);
  mask[2] = 0;
  std::vector<double> err(frames * kFeatureJointCount, 0.0);
  for (std::size_t f = 0; f < frames; ++f) err[f * kFeatureJointCount] = static_cast<double>(f);
  const GapCurve g = gap_curve(mask, {{0, 4}, {4, frames}}, err);
  EXPECT_EQ(g.count[0], 3);  // rows 0, 3 and 4
  EXPECT_NEAR(g.error_mm[0], (0.0 + 3.0 + 4.0) / 3, 1e-12);
  EXPECT_EQ(g.count[1], 2);  // rows 1 and 5
  EXPECT_NEAR(g.error_mm[1], (1.0 + 5.0) / 2, 1e-12);
  EXPECT_EQ(g.count[static_cast<std::size_t>(kMaxGapAge - 1)], 1);
  EXPECT_EQ(g.max_age, kMaxGapAge);
}

// The honest Kinect analog on two synthetic "recordings" that glide at 10 mm per frame: joints
// the sensor tracked are hidden by the given masks; hold-last misses the hidden joint by 10 mm
// per frame of the gap, linear interpolation recovers it exactly, and no method moves the
// visible joints (drift 0).
TEST(EvalMetrics, HonestKinectAnalogScoresHiddenJointsAgainstTheSensor) {
  std::vector<PoseSequence> runs;
  for (int r = 0; r < 2; ++r) {
    PoseSequence q;
    q.fps = 15;
    q.resize(10);
    for (int f = 0; f < q.frames; ++f)
      for (int j = 0; j < kJointCount; ++j) {
        // A rigid figure: each joint at its own offset, all gliding along +x.
        q.position_m[PoseSequence::at(f, j)] = Vec3(0.01 * f + 0.05 * (j % 4), 0.1 * j, 0.02 * (j % 3));
        q.rotation[PoseSequence::at(f, j)] = Quat::Identity();
        q.confidence[PoseSequence::at(f, j)] = 1;
      }
    runs.push_back(q);
  }
  EvalConfig config;
  // Run 0: Kinect17 joint 7 (feature joint 6) hidden in frames 2..5 (a gap of 4); run 1: nothing.
  config.kinect_hide = [](int frames, double fps, std::uint64_t key) {
    EXPECT_EQ(fps, 15);
    std::vector<std::uint16_t> m(static_cast<std::size_t>(frames), 0);
    if (key == 0)
      for (int f = 2; f < 6; ++f) m[static_cast<std::size_t>(f)] = 1u << 6;
    return m;
  };
  config.kinect_hide_source = "test masks";
  TunedFilters tuned;
  tuned.one_euro["both"] = OneEuroParams{};
  tuned.holt["both"] = KinectSmoothingParams{};
  EvalResult res;
  kinect_honest_protocol(runs, {}, tuned, "both", PipelineSettings{}, config, res);
  EXPECT_EQ(res.kinect_hidden_joints, 4);
  EXPECT_EQ(res.kinect_hide_source, "test masks");
  const Cell* hold = find(res, "hold last valid");
  const Cell* interp = find(res, "linear interpolation (offline)");
  const Cell* input = find(res, "corrupt (the input)");
  ASSERT_TRUE(hold && interp && input && find(res, "One Euro tuned on training (+hold)"));
  // Hold-last: 10, 20, 30, 40 mm over the gap (float32 features: to a micrometre).
  EXPECT_NEAR(hold->mpjpe_occluded_mm, 25.0, 1e-3);
  EXPECT_NEAR(hold->gap.error_mm[0], 10.0, 1e-3);
  EXPECT_NEAR(hold->gap.error_mm[3], 40.0, 1e-3);
  EXPECT_EQ(hold->gap.doubling_frames, 2);
  EXPECT_NEAR(interp->mpjpe_occluded_mm, 0.0, 1e-3);
  EXPECT_NEAR(hold->mpjpe_visible_mm, 0.0, 1e-3);
  EXPECT_NEAR(input->mpjpe_visible_mm, 0.0, 1e-3);
  // The input has nothing where the joint is hidden: it decodes to the waist.
  EXPECT_GT(input->mpjpe_occluded_mm, 100.0);
  EXPECT_NE(res.tables().find("Kinect, honest: 20 fully tracked"), std::string::npos);
}

// Pooling two folds' cells: means weighted by their sample counts, gap curves summed and the
// doubling length taken from the pooled curve (neither fold doubles alone: fold A's error at
// ages 1, 2 is 2, 3 mm over 1 sample each, fold B's 6, 10 mm over 3 and 1 samples; pooled, age
// 1 is (2 + 18) / 4 = 5 mm and age 2 (3 + 10) / 2 = 6.5 mm: no doubling; with B's age 2 at 30 mm
// the pooled age 2 is 16.5 >= 10: doubling at 2).
TEST(EvalMetrics, PoolingFoldsWeightsByCounts) {
  Cell a, b;
  a.mpjpe_mm = 10;
  a.mpjpe_occluded_mm = 40;
  a.mpjpe_visible_mm = 8;
  a.mae = 0.1;
  a.counts = {10, 160, 5, 100};
  b.mpjpe_mm = 20;
  b.mpjpe_occluded_mm = std::numeric_limits<double>::quiet_NaN();  // no occlusion in fold B
  b.mpjpe_visible_mm = 20;
  b.mae = 0.4;
  b.counts = {30, 480, 0, 300};
  a.setting = "x";
  b.setting = "y";
  a.gap.count = {1, 1};
  a.gap.error_mm = {2, 3};
  b.gap.count = {3, 1};
  b.gap.error_mm = {6, 10};
  Cell p = pool_cells({&a, &b});
  EXPECT_NEAR(p.mpjpe_mm, (10 * 160 + 20 * 480) / 640.0, 1e-12);
  EXPECT_NEAR(p.mae, (0.1 * 10 + 0.4 * 30) / 40.0, 1e-12);
  EXPECT_NEAR(p.mpjpe_occluded_mm, 40, 1e-12);
  EXPECT_NEAR(p.mpjpe_visible_mm, (8 * 155 + 20 * 480) / 635.0, 1e-12);
  EXPECT_EQ(p.counts.joints, 640);
  EXPECT_EQ(p.setting, "x; y");
  EXPECT_NEAR(p.gap.error_mm[0], 5.0, 1e-12);
  EXPECT_NEAR(p.gap.error_mm[1], 6.5, 1e-12);
  EXPECT_EQ(p.gap.doubling_frames, 0);
  b.gap.error_mm[1] = 30;
  p = pool_cells({&a, &b});
  EXPECT_NEAR(p.gap.error_mm[1], 16.5, 1e-12);
  EXPECT_EQ(p.gap.doubling_frames, 2);
}

}  // namespace test_eval_metrics
