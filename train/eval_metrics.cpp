#include "train/eval_metrics.h"

#include <algorithm>
#include <cmath>

#include "mocap/geometry.h"
#include "mocap/savgol.h"
#include "train/prepare.h"

namespace posemend {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

std::string GapCurve::doubling_text() const {
  if (doubling_frames > 0) return std::to_string(doubling_frames);
  if (doubling_frames == 0) return "> " + std::to_string(max_age);
  return "-";
}

void find_doubling(GapCurve& g) {
  g.doubling_frames = -1;
  g.max_age = 0;
  for (std::size_t a = 0; a < g.count.size(); ++a)
    if (g.count[a] > 0) g.max_age = static_cast<int>(a + 1);
  if (g.count.empty() || g.count[0] == 0 || !(g.error_mm[0] > 0)) return;
  g.doubling_frames = 0;
  for (std::size_t a = 1; a < g.count.size(); ++a)
    if (g.count[a] > 0 && g.error_mm[a] >= 2 * g.error_mm[0]) {
      g.doubling_frames = static_cast<int>(a + 1);
      return;
    }
}

GapCurve gap_curve(std::span<const std::uint16_t> masks, const RowRuns& runs, const std::vector<double>& joint_error_mm) {
  GapCurve g;
  std::vector<double> sum(kMaxGapAge, 0.0);
  g.count.assign(kMaxGapAge, 0);
  for (const auto& [b, e] : runs) {
    std::vector<int> age(kFeatureJointCount, 0);  // the current gap age of each joint in this run
    for (std::size_t i = b; i < e; ++i)
      for (int j = 0; j < kFeatureJointCount; ++j) {
        if (!(masks[i] & (1u << j))) {
          age[static_cast<std::size_t>(j)] = 0;
          continue;
        }
        const int a = ++age[static_cast<std::size_t>(j)];
        if (a > kMaxGapAge) continue;
        sum[static_cast<std::size_t>(a - 1)] += joint_error_mm[i * kFeatureJointCount + static_cast<std::size_t>(j)];
        ++g.count[static_cast<std::size_t>(a - 1)];
      }
  }
  g.error_mm.resize(kMaxGapAge);
  for (std::size_t a = 0; a < sum.size(); ++a) g.error_mm[a] = g.count[a] > 0 ? sum[a] / static_cast<double>(g.count[a]) : kNaN;
  find_doubling(g);
  return g;
}

void score_positions(const WorldPoses& est, const WorldPoses& clean, std::span<const std::uint16_t> masks, const RowRuns& runs,
                     bool rotations, Cell& c) {
  const std::size_t rows = clean.p.size() / kJointCount;
  double pos = 0, occ_pos = 0, rot = 0, bone = 0, jit = 0;
  long n = 0, n_occ = 0, n_jit = 0;
  std::vector<double> joint_error(rows * kFeatureJointCount);
  c.per_joint_mm.assign(kFeatureJointCount, 0.0);
  for (std::size_t i = 0; i < rows; ++i) {
    const std::uint16_t m = masks[i];
    for (int j = 1; j < kJointCount; ++j) {
      const std::size_t k = i * kJointCount + static_cast<std::size_t>(j);
      const double e = (est.p[k] - clean.p[k]).norm() * 1000;
      joint_error[i * kFeatureJointCount + static_cast<std::size_t>(j - 1)] = e;
      pos += e;
      c.per_joint_mm[static_cast<std::size_t>(j - 1)] += e;
      if (m & (1u << (j - 1))) {
        occ_pos += e;
        ++n_occ;
      }
      if (rotations) rot += rotation_angle_between(est.q[k], clean.q[k]) * 180 / M_PI;
      const std::size_t kp = i * kJointCount + static_cast<std::size_t>(kJointParent[static_cast<std::size_t>(j)]);
      bone += std::abs((est.p[k] - est.p[kp]).norm() - (clean.p[k] - clean.p[kp]).norm()) * 1000;
      ++n;
    }
  }
  for (const auto& [b, e] : runs)
    for (std::size_t i = b + 1; i + 1 < e; ++i)
      for (int j = 1; j < kJointCount; ++j) {
        auto at = [&](std::size_t row) { return row * kJointCount + static_cast<std::size_t>(j); };
        const Vec3 ae = est.p[at(i + 1)] - 2 * est.p[at(i)] + est.p[at(i - 1)];
        const Vec3 ac = clean.p[at(i + 1)] - 2 * clean.p[at(i)] + clean.p[at(i - 1)];
        jit += (ae - ac).norm() * 1000;
        ++n_jit;
      }
  c.counts.rows = static_cast<long>(rows);
  c.counts.joints = n;
  c.counts.occluded = n_occ;
  c.counts.jitter = n_jit;
  c.mpjpe_mm = pos / static_cast<double>(n);
  c.mpjpe_occluded_mm = n_occ > 0 ? occ_pos / static_cast<double>(n_occ) : kNaN;
  c.mpjpe_visible_mm = n > n_occ ? (pos - occ_pos) / static_cast<double>(n - n_occ) : kNaN;
  c.rotation_deg = rotations ? rot / static_cast<double>(n) : kNaN;
  c.bone_mm = bone / static_cast<double>(n);
  c.jitter_mm = n_jit > 0 ? jit / static_cast<double>(n_jit) : kNaN;
  for (double& x : c.per_joint_mm) x /= static_cast<double>(rows);
  c.gap = gap_curve(masks, runs, joint_error);
}

Cell pool_cells(const std::vector<const Cell*>& cells) {
  Cell p;
  // Weighted mean of one field over the cells that measured it.
  auto pool = [&](double Cell::*field, auto weight) {
    double sum = 0, w = 0;
    for (const Cell* c : cells)
      if (std::isfinite(c->*field)) {
        sum += c->*field * static_cast<double>(weight(*c));
        w += static_cast<double>(weight(*c));
      }
    p.*field = w > 0 ? sum / w : kNaN;
  };
  const auto rows = [](const Cell& c) { return c.counts.rows; };
  const auto joints = [](const Cell& c) { return c.counts.joints; };
  pool(&Cell::mae, rows);
  pool(&Cell::mae_sg, rows);
  pool(&Cell::mpjpe_mm, joints);
  pool(&Cell::mpjpe_occluded_mm, [](const Cell& c) { return c.counts.occluded; });
  pool(&Cell::mpjpe_visible_mm, [](const Cell& c) { return c.counts.joints - c.counts.occluded; });
  pool(&Cell::rotation_deg, joints);
  pool(&Cell::bone_mm, joints);
  pool(&Cell::jitter_mm, [](const Cell& c) { return c.counts.jitter; });
  for (const Cell* c : cells) {
    p.counts.rows += c->counts.rows;
    p.counts.joints += c->counts.joints;
    p.counts.occluded += c->counts.occluded;
    p.counts.jitter += c->counts.jitter;
    if (!c->setting.empty() && ("; " + p.setting + "; ").find("; " + c->setting + "; ") == std::string::npos)
      p.setting += (p.setting.empty() ? "" : "; ") + c->setting;
    if (!c->per_joint_mm.empty()) {
      p.per_joint_mm.resize(c->per_joint_mm.size(), 0.0);
      for (std::size_t j = 0; j < c->per_joint_mm.size(); ++j) p.per_joint_mm[j] += c->per_joint_mm[j] * static_cast<double>(c->counts.rows);
    }
    if (!c->mae_histogram.empty()) {
      p.mae_histogram.resize(c->mae_histogram.size(), 0);
      for (std::size_t b = 0; b < c->mae_histogram.size(); ++b) p.mae_histogram[b] += c->mae_histogram[b];
    }
    if (!c->gap.count.empty()) {
      p.gap.count.resize(c->gap.count.size(), 0);
      p.gap.error_mm.resize(c->gap.count.size(), 0.0);
      for (std::size_t a = 0; a < c->gap.count.size(); ++a)
        if (c->gap.count[a] > 0) {
          p.gap.error_mm[a] += c->gap.error_mm[a] * static_cast<double>(c->gap.count[a]);
          p.gap.count[a] += c->gap.count[a];
        }
    }
  }
  for (double& x : p.per_joint_mm) x /= static_cast<double>(p.counts.rows);
  for (std::size_t a = 0; a < p.gap.count.size(); ++a) p.gap.error_mm[a] = p.gap.count[a] > 0 ? p.gap.error_mm[a] / static_cast<double>(p.gap.count[a]) : kNaN;
  if (!p.gap.count.empty()) find_doubling(p.gap);
  return p;
}

double feature_mae(const std::vector<float>& a, const std::vector<float>& b) { return mean_absolute_error(a, b); }

std::vector<long> mae_histogram(const std::vector<float>& a, const std::vector<float>& b) {
  std::vector<long> h(kHistogramBins, 0);
  for (std::size_t r = 0; r < a.size() / kFeatureCount; ++r) {
    double s = 0;
    for (int k = 0; k < kFeatureCount; ++k)
      s += std::abs(static_cast<double>(a[r * kFeatureCount + static_cast<std::size_t>(k)]) -
                    static_cast<double>(b[r * kFeatureCount + static_cast<std::size_t>(k)]));
    const auto bin = static_cast<int>(s / kFeatureCount / kHistogramBin);
    ++h[static_cast<std::size_t>(std::min(bin, kHistogramBins - 1))];
  }
  return h;
}

std::vector<float> sg_per_run(const RowRuns& runs, const std::vector<float>& features, int window, int order, SavgolMode mode) {
  std::vector<float> out(features.size());
  for (const auto& [b, e] : runs) {
    const std::span<const float> in(features.data() + b * kFeatureCount, (e - b) * kFeatureCount);
    savgol_filter_features(in, std::span<float>(out.data() + b * kFeatureCount, (e - b) * kFeatureCount), window, order, mode);
  }
  return out;
}

WorldPoses filter_positions(const WorldPoses& input, std::span<const std::uint16_t> masks, const RowRuns& runs,
                            const std::function<PointSequence(const PointSequence&)>& filter) {
  WorldPoses out = input;
  for (const auto& [b, e] : runs) {
    PointSequence ps;
    ps.resize(static_cast<int>(e - b), kJointCount);
    for (std::size_t i = b; i < e; ++i) {
      const std::uint16_t m = masks[i];
      for (int j = 0; j < kJointCount; ++j) {
        ps.set_point(static_cast<int>(i - b), j, input.p[i * kJointCount + static_cast<std::size_t>(j)]);
        ps.valid[(i - b) * kJointCount + static_cast<std::size_t>(j)] = (j > 0 && (m & (1u << (j - 1)))) ? 0 : 1;
      }
    }
    const PointSequence f = filter(ps);
    for (std::size_t i = b; i < e; ++i)
      for (int j = 0; j < kJointCount; ++j) out.p[i * kJointCount + static_cast<std::size_t>(j)] = f.point(static_cast<int>(i - b), j);
  }
  return out;
}

}  // namespace posemend
