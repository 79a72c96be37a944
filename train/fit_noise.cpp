#include "train/fit_noise.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <tuple>

#include "core/error.h"
#include "mocap/msr.h"
#include "mocap/pose_csv.h"
#include "mocap/savgol.h"

namespace posemend {

namespace {

std::size_t uj(int j) { return static_cast<std::size_t>(j); }

constexpr int kSgWindow = kDefaultSavgolWindow, kSgOrder = kDefaultSavgolOrder, kSgHalf = kSgWindow / 2;  // the paper's filter
constexpr int kSpectrumWindow = 16;
constexpr double kMaxRho = 0.99;
constexpr int kBurstJoints = 4;  // a frame with this many occluded joints counts towards a burst
constexpr double kStillSpeed_m_s = 0.3;  // jitter is measured where the joint moves slower
constexpr double kPatternMinFrames = 20;
constexpr int kBurstKinds = 3;  // the legs; the head with the left arm; with the right (as the data's bursts fall)  // a set of 2 or 3 chain roots seen in this many frames is a group pattern

bool occluded(const PoseSequence& s, int f, int j) { return s.confidence[PoseSequence::at(f, j)] <= 0; }

// Maximal runs [begin, end) of frames with a skeleton.
std::vector<std::pair<int, int>> segments_of(const NoiseRecording& r) {
  std::vector<std::pair<int, int>> out;
  int f = 0;
  const int n = r.sequence.frames;
  while (f < n) {
    while (f < n && r.no_skeleton[uj(f)] != 0) ++f;
    const int b = f;
    while (f < n && r.no_skeleton[uj(f)] == 0) ++f;
    if (f > b) out.emplace_back(b, f);
  }
  return out;
}

// Running sums of the occlusion figures.
struct OcclusionCounts {
  std::array<long, kRunBins> hist{};
  long runs = 0, over15 = 0;
  double sum_len = 0, sum_len2 = 0, tail_excess = 0;
  long tail_runs = 0;
  std::array<long, kJointCount> occ{}, parent_occ{}, both_parent{};
  std::array<long, 4> limb{};
  std::array<long, 5> per_frame{}, root_frames{};
  std::array<long, kJointCount> in_burst{}, in_group{}, root{};
  std::array<std::array<long, kFeatureJointCount>, kFeatureJointCount> co{};
  std::map<std::uint16_t, long> root_sets, burst_sets;

  void add_run(int len) {
    ++runs;
    ++hist[uj(std::min(len, kRunBins) - 1)];
    sum_len += len;
    sum_len2 += static_cast<double>(len) * len;
    if (len > 15) ++over15;
    if (len >= kRunBins) {
      ++tail_runs;
      tail_excess += len - kRunBins;
    }
  }

  void add_segment(const PoseSequence& s, int b, int e) {
    for (int j = 1; j < kJointCount; ++j) {
      int run = 0;
      for (int f = b; f < e; ++f) {
        if (occluded(s, f, j)) ++run;
        else if (run > 0) {
          add_run(run);
          run = 0;
        }
      }
      if (run > 0) add_run(run);
    }
    for (int f = b; f < e; ++f) {
      int count = 0;
      for (int j = 1; j < kJointCount; ++j) count += occluded(s, f, j) ? 1 : 0;
      ++per_frame[uj(std::min(count, 4))];
      if (count >= kBurstJoints) {
        std::uint16_t set = 0;
        for (int j = 1; j < kJointCount; ++j)
          if (occluded(s, f, j)) {
            ++in_burst[uj(j)];
            set = static_cast<std::uint16_t>(set | (1u << (j - 1)));
          }
        ++burst_sets[set];
      }
      // Chain roots: occluded joints whose parent is tracked (a child lost with its parent is the
      // chain's); frames with 2 or 3 of them are what groups explain.
      int roots = 0;
      std::uint16_t root_set = 0;
      for (int j = 1; j < kJointCount; ++j)
        if (occluded(s, f, j) && !occluded(s, f, kJointParent[uj(j)])) {
          ++roots;
          ++root[uj(j)];
          root_set = static_cast<std::uint16_t>(root_set | (1u << (j - 1)));
        }
      ++root_frames[uj(std::min(roots, 4))];
      if (roots == 2 || roots == 3) ++root_sets[root_set];
      if (roots == 2 || roots == 3)
        for (int j = 1; j < kJointCount; ++j) in_group[uj(j)] += occluded(s, f, j) && !occluded(s, f, kJointParent[uj(j)]) ? 1 : 0;
      for (int j = 1; j < kJointCount; ++j) {
        const bool o = occluded(s, f, j);
        occ[uj(j)] += o ? 1 : 0;
        const int p = kJointParent[uj(j)];
        if (p > 0 && occluded(s, f, p)) {
          ++parent_occ[uj(j)];
          both_parent[uj(j)] += o ? 1 : 0;
        }
        if (!o) continue;
        for (int k = 1; k < kJointCount; ++k) co[uj(j - 1)][uj(k - 1)] += occluded(s, f, k) ? 1 : 0;
      }
      for (std::size_t l = 0; l < kSensorLimbs.size(); ++l) {
        bool all = true;
        for (int j : kSensorLimbs[l]) all = all && occluded(s, f, j);
        limb[l] += all ? 1 : 0;
      }
    }
  }
};

// Running sums of the jitter figures.
struct JitterCounts {
  std::vector<double> h;  // residual filter: delta - SG coefficients, taps -3..3
  std::array<double, kJointCount> sum_e2{};
  std::array<long, kJointCount> n{};
  double lag_num = 0, lag_den = 0, lag2_num = 0, lag2_den = 0;
  std::array<double, kSpectrumBands> band{};
  // Depth regression of e^2 on depth, per joint: n, sum d, sum d^2, sum y, sum d y, sum y^2.
  std::array<std::array<double, 6>, kJointCount> reg{};
  std::vector<double> depths;  // a sample of depths for the median (every 16th)
  double bone_sum = 0;
  long bone_n = 0;

  JitterCounts() {
    h = savgol_coefficients(kSgWindow, kSgOrder);
    for (double& c : h) c = -c;
    h[uj(kSgHalf)] += 1;
  }

  void add_spectrum(const std::vector<Vec3>& e, std::size_t first) {
    for (int a = 0; a < 3; ++a)
      for (int k = 1; k <= kSpectrumWindow / 2; ++k) {
        std::complex<double> acc = 0;
        for (int t = 0; t < kSpectrumWindow; ++t)
          acc += e[first + uj(t)][a] * std::polar(1.0, -2 * M_PI * k * t / kSpectrumWindow);
        band[uj((k - 1) * kSpectrumBands / (kSpectrumWindow / 2))] += std::norm(acc);
      }
  }

  // One joint over one segment: the residual where all 7 frames are tracked.
  void add_joint(const PoseSequence& s, int j, int b, int e) {
    std::vector<Vec3> res;
    int prev = -2;
    for (int t = b + kSgHalf; t < e - kSgHalf; ++t) {
      bool ok = true;
      for (int k = -kSgHalf; k <= kSgHalf && ok; ++k) ok = !occluded(s, t + k, j);
      // Only where the joint is nearly still, so that the residual is the sensor's noise rather
      // than motion the smoother does not follow.
      ok = ok && (s.position_m[PoseSequence::at(t + kSgHalf, j)] - s.position_m[PoseSequence::at(t - kSgHalf, j)]).norm() * s.fps /
                         (2 * kSgHalf) <
                     kStillSpeed_m_s;
      if (!ok) continue;
      Vec3 r = Vec3::Zero();
      for (int k = -kSgHalf; k <= kSgHalf; ++k) r += h[uj(k + kSgHalf)] * s.position_m[PoseSequence::at(t + k, j)];
      if (prev != t - 1) {
        flush(res);
        res.clear();
      }
      res.push_back(r);
      prev = t;
      const double y = r.squaredNorm() / 3, d = -s.position_m[PoseSequence::at(t, j)].z();
      sum_e2[uj(j)] += y;
      ++n[uj(j)];
      auto& g = reg[uj(j)];
      g[0] += 1, g[1] += d, g[2] += d * d, g[3] += y, g[4] += d * y, g[5] += y * y;
      if (n[uj(j)] % 16 == 1) depths.push_back(d);
    }
    flush(res);
  }

  // A run of consecutive residuals: lag-1 and lag-2 products and 16-frame spectra.
  void flush(const std::vector<Vec3>& res) {
    for (std::size_t t = 0; t + 1 < res.size(); ++t) {
      lag_num += res[t].dot(res[t + 1]);
      lag_den += 0.5 * (res[t].squaredNorm() + res[t + 1].squaredNorm());
    }
    for (std::size_t t = 0; t + 2 < res.size(); ++t) {
      lag2_num += res[t].dot(res[t + 2]);
      lag2_den += 0.5 * (res[t].squaredNorm() + res[t + 2].squaredNorm());
    }
    for (std::size_t w = 0; w + kSpectrumWindow <= res.size(); w += kSpectrumWindow) add_spectrum(res, w);
  }

  void add_bones(const PoseSequence& s, int b, int e) {
    for (int j = 1; j < kJointCount; ++j) {
      const int p = kJointParent[uj(j)];
      std::vector<double> len;
      for (int f = b; f < e; ++f)
        if (!occluded(s, f, j) && !occluded(s, f, p))
          len.push_back((s.position_m[PoseSequence::at(f, j)] - s.position_m[PoseSequence::at(f, p)]).norm());
      if (len.size() < 5) continue;
      std::vector<double> sorted = len;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
      const double med = sorted[sorted.size() / 2];
      if (med <= 0) continue;
      for (double l : len) bone_sum += (l / med - 1) * (l / med - 1);
      bone_n += static_cast<long>(len.size());
    }
  }
};

void finish_occlusion(const OcclusionCounts& c, NoiseStatistics& st) {
  st.run_histogram = c.hist;
  st.runs = c.runs;
  st.runs_over_15 = c.over15;
  st.mean_run = c.runs > 0 ? c.sum_len / static_cast<double>(c.runs) : 0;
  st.frame_weighted_run = c.sum_len > 0 ? c.sum_len2 / c.sum_len : 0;
  st.tail_mean_excess = c.tail_runs > 0 ? c.tail_excess / static_cast<double>(c.tail_runs) : 0;
  const double frames = std::max<double>(1, static_cast<double>(st.frames));
  st.occluded_frames = c.occ;
  st.parent_occluded_frames = c.parent_occ;
  for (int j = 1; j < kJointCount; ++j) {
    st.rate[uj(j)] = static_cast<double>(c.occ[uj(j)]) / frames;
    st.coupling[uj(j)] = c.parent_occ[uj(j)] > 0 ? static_cast<double>(c.both_parent[uj(j)]) / static_cast<double>(c.parent_occ[uj(j)]) : 0;
  }
  for (std::size_t l = 0; l < 4; ++l) st.limb_all[l] = static_cast<double>(c.limb[l]) / frames;
  for (std::size_t k = 0; k < 5; ++k) st.per_frame[k] = static_cast<double>(c.per_frame[k]) / frames;
  long burst_frames = 0;
  for (int k = kBurstJoints; k <= 4; ++k) burst_frames += c.per_frame[uj(k)];
  st.burst_share = static_cast<double>(burst_frames) / frames;
  for (int j = 1; j < kJointCount; ++j)
    st.burst_joint[uj(j)] = burst_frames > 0 ? static_cast<double>(c.in_burst[uj(j)]) / static_cast<double>(burst_frames) : 0;
  for (std::size_t k = 0; k < 5; ++k) st.root_frames[k] = static_cast<double>(c.root_frames[k]) / frames;
  // The Poisson-binomial distribution of the root count with each joint a root independently.
  std::array<double, kJointCount + 1> count{};
  count[0] = 1;
  for (int j = 1; j < kJointCount; ++j) {
    const double q = static_cast<double>(c.root[uj(j)]) / frames;
    for (int k = j; k >= 1; --k) count[uj(k)] = count[uj(k)] * (1 - q) + count[uj(k - 1)] * q;
    count[0] *= 1 - q;
  }
  st.root_frames_23_independent = count[2] + count[3];
  const long group_frames = c.root_frames[2] + c.root_frames[3];
  for (const auto& [set, n] : c.root_sets) st.root_sets[set] = static_cast<double>(n) / frames;
  for (const auto& [set, n] : c.burst_sets) st.burst_sets[set] = static_cast<double>(n) / frames;
  for (int j = 1; j < kJointCount; ++j)
    st.group_joint[uj(j)] = group_frames > 0 ? static_cast<double>(c.in_group[uj(j)]) / static_cast<double>(group_frames) : 0;
  double sum = 0;
  long pairs = 0;
  for (int i = 0; i < kFeatureJointCount; ++i) {
    const long ni = c.co[uj(i)][uj(i)];
    for (int k = 0; k < kFeatureJointCount; ++k) {
      st.cooccurrence[uj(i)][uj(k)] = ni > 0 ? static_cast<double>(c.co[uj(i)][uj(k)]) / static_cast<double>(ni) : 0;
      if (i != k && ni >= 100) {
        sum += st.cooccurrence[uj(i)][uj(k)];
        ++pairs;
      }
    }
  }
  st.cooccurrence_mean = pairs > 0 ? sum / static_cast<double>(pairs) : 0;
}

void finish_jitter(JitterCounts& c, NoiseStatistics& st) {
  for (int j = 0; j < kJointCount; ++j) {
    st.jitter_samples[uj(j)] = c.n[uj(j)];
    st.jitter_rms_m[uj(j)] = c.n[uj(j)] > 0 ? std::sqrt(c.sum_e2[uj(j)] / static_cast<double>(c.n[uj(j)])) : 0;
  }
  st.jitter_lag1 = c.lag_den > 0 ? c.lag_num / c.lag_den : 0;
  st.jitter_lag2 = c.lag2_den > 0 ? c.lag2_num / c.lag2_den : 0;
  double total = 0;
  for (double b : c.band) total += b;
  for (int k = 0; k < kSpectrumBands; ++k) st.jitter_spectrum[uj(k)] = total > 0 ? c.band[uj(k)] / total : 0;
  // e^2 = s^2 (1 + k (d - d0))^2 ~ s^2 (1 + 2 k (d - d0)): per joint OLS of e^2 on d, the slope
  // relative to the mean, combined over joints by inverse variance.
  double wsum = 0, ksum = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const auto& g = c.reg[uj(j)];
    const double n = g[0];
    if (n < 100) continue;
    const double md = g[1] / n, my = g[3] / n;
    const double sdd = g[2] - n * md * md, sdy = g[4] - n * md * my, syy = g[5] - n * my * my;
    if (sdd <= 1e-9 || my <= 0) continue;
    const double slope = sdy / sdd;
    const double resid = std::max(0.0, (syy - slope * sdy) / (n - 2));
    const double k = slope / (2 * my), se = std::sqrt(resid / sdd) / (2 * my);
    if (!(se > 0)) continue;
    wsum += 1 / (se * se);
    ksum += k / (se * se);
  }
  st.depth_slope = wsum > 0 ? ksum / wsum : 0;
  st.depth_slope_se = wsum > 0 ? 1 / std::sqrt(wsum) : 0;
  if (!c.depths.empty()) {
    std::nth_element(c.depths.begin(), c.depths.begin() + static_cast<long>(c.depths.size() / 2), c.depths.end());
    st.median_depth_m = c.depths[c.depths.size() / 2];
  }
  st.bone_length_rel_std = c.bone_n > 0 ? std::sqrt(c.bone_sum / static_cast<double>(c.bone_n)) : 0;
}

}  // namespace

NoiseStatistics measure_noise_statistics(const std::vector<NoiseRecording>& recordings) {
  NoiseStatistics st;
  OcclusionCounts occ;
  JitterCounts jit;
  for (const NoiseRecording& r : recordings) {
    POSEMEND_CHECK(r.no_skeleton.size() == static_cast<std::size_t>(r.sequence.frames), "one no_skeleton flag per frame");
    st.fps = r.sequence.fps;
    for (const auto& [b, e] : segments_of(r)) {
      ++st.segments;
      st.frames += e - b;
      occ.add_segment(r.sequence, b, e);
      for (int j = 0; j < kJointCount; ++j) jit.add_joint(r.sequence, j, b, e);
      jit.add_bones(r.sequence, b, e);
    }
  }
  finish_occlusion(occ, st);
  finish_jitter(jit, st);
  return st;
}

std::vector<NoiseRecording> read_noise_recordings(const std::string& dir, const std::string& msr_mapping, double msr_fps,
                                                  double csv_fps) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw InputError({dir, 0, 0}, "not a folder of recordings");
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string p = e.path().string();
    if (is_msr_file_name(p) || e.path().extension() == ".csv") files.insert(p);
  }
  if (files.empty()) throw InputError({dir, 0, 0}, "no MSR Action3D file (*_skeleton3D.txt) or Kinect17 CSV (*.csv) in the folder");
  std::vector<NoiseRecording> out;
  MsrMapping mapping;
  bool have_mapping = false;
  for (const std::string& p : files) {
    NoiseRecording r;
    r.name = fs::path(p).filename().string();
    if (is_msr_file_name(p)) {
      if (!have_mapping) {
        mapping = read_msr_mapping(msr_mapping);
        have_mapping = true;
      }
      MsrRecording m = read_msr(p, mapping, msr_fps);
      r.sequence = std::move(m.sequence);
      r.no_skeleton = std::move(m.no_skeleton);
    } else {
      r.sequence = read_pose_csv(p, Convention::kNative, csv_fps).sequence;
      r.no_skeleton.assign(static_cast<std::size_t>(r.sequence.frames), 0);
      for (int f = 0; f < r.sequence.frames; ++f) {
        bool none = true;
        for (int j = 0; j < kJointCount && none; ++j) none = occluded(r.sequence, f, j);
        r.no_skeleton[uj(f)] = none ? 1 : 0;
      }
    }
    if (!out.empty() && std::abs(r.sequence.fps - out.front().sequence.fps) > 1e-9)
      throw InputError({p, 0, 0}, "frame rate " + std::to_string(r.sequence.fps) + " Hz differs from " + out.front().name + "'s " +
                                      std::to_string(out.front().sequence.fps) + " Hz; fit one rate at a time");
    out.push_back(std::move(r));
  }
  return out;
}

NoiseStatistics simulate_noise_statistics(const std::vector<NoiseRecording>& recordings, const SensorNoiseParams& params,
                                          std::uint64_t seed, int repeats) {
  std::vector<NoiseRecording> sim;
  for (std::size_t i = 0; i < recordings.size(); ++i) {
    const PoseSequence& s = recordings[i].sequence;
    // The recording's mean pose: each joint's mean over the frames that track it.
    std::array<Vec3, kJointCount> pose{};
    for (int j = 0; j < kJointCount; ++j) {
      Vec3 sum = Vec3::Zero();
      int n = 0;
      for (int f = 0; f < s.frames; ++f)
        if (recordings[i].no_skeleton[uj(f)] == 0 && !occluded(s, f, j)) {
          sum += s.position_m[PoseSequence::at(f, j)];
          ++n;
        }
      pose[uj(j)] = n > 0 ? Vec3(sum / n) : (j > 0 ? pose[0] : Vec3::Zero());
    }
    const auto segs = segments_of(recordings[i]);
    for (std::size_t g = 0; g < segs.size(); ++g)
      for (int k = 0; k < repeats; ++k) {
        PoseSequence still;
        still.fps = s.fps;
        still.resize(segs[g].second - segs[g].first);
        for (int f = 0; f < still.frames; ++f)
          for (int j = 0; j < kJointCount; ++j) {
            still.position_m[PoseSequence::at(f, j)] = pose[uj(j)];
            still.rotation[PoseSequence::at(f, j)] = Quat::Identity();
            still.confidence[PoseSequence::at(f, j)] = 1;
          }
        NoiseRecording r;
        corrupt_sequence_sensor(still, r.sequence, params, seed, noise_rng::key(i, g, static_cast<std::uint64_t>(k)));
        r.no_skeleton.assign(static_cast<std::size_t>(still.frames), 0);
        sim.push_back(std::move(r));
      }
  }
  return measure_noise_statistics(sim);
}

namespace {

// The jitter figures the spectral parameters are fitted to: the residual's lag-1 and lag-2
// autocorrelations and its four band shares.
constexpr int kSpectralTargets = 2 + kSpectrumBands;
using SpectralTargets = std::array<double, kSpectralTargets>;

SpectralTargets spectral_targets(const NoiseStatistics& s) {
  return {s.jitter_lag1, s.jitter_lag2, s.jitter_spectrum[0], s.jitter_spectrum[1], s.jitter_spectrum[2], s.jitter_spectrum[3]};
}

std::vector<double> residual_filter() {
  std::vector<double> h = savgol_coefficients(kSgWindow, kSgOrder);
  for (double& c : h) c = -c;
  h[uj(kSgHalf)] += 1;
  return h;
}

// Exactly what the SG residual of a unit-variance jitter (an AR(2) x_t = a1 x_{t-1} + a2 x_{t-2}
// + e, an AR(1) when a2 = 0, with a white share w) gives: its variance (the filter's gain
// squared), and the expected figures measure_noise_statistics takes from it. From the input's
// autocorrelation r(0) = 1, r(1) = a1 / (1 - a2), r(k) = a1 r(k-1) + a2 r(k-2) (times 1 - w, plus
// w at lag 0), the residual's is rr(d) = sum_ab h_a h_b r(|a - b + d|); a 16-frame window's
// periodogram has the expectation sum_d (16 - |d|) rr(d) cos(2 pi k d / 16).
struct SpectralResponse {
  double var = 0;
  SpectralTargets figures{};
};
SpectralResponse spectral_response(double a1, double a2, double w) {
  static const std::vector<double> h = residual_filter();
  constexpr int n = kSgWindow, lags = kSpectrumWindow;
  POSEMEND_CHECK(h.size() == uj(n), "the residual filter has kSgWindow taps");
  std::array<double, n + lags + 1> r{};
  r[0] = 1;
  r[1] = a1 / (1 - a2);
  for (std::size_t k = 2; k < r.size(); ++k) r[k] = a1 * r[k - 1] + a2 * r[k - 2];
  for (double& v : r) v *= 1 - w;
  r[0] += w;
  std::array<double, lags> rr{};
  for (int d = 0; d < lags; ++d)
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) rr[uj(d)] += h[uj(a)] * h[uj(b)] * r[uj(std::abs(a - b + d))];
  SpectralResponse out;
  if (!(rr[0] > 0)) return out;
  out.var = rr[0];
  out.figures[0] = rr[1] / rr[0];
  out.figures[1] = rr[2] / rr[0];
  std::array<double, kSpectrumBands> band{};
  double total = 0;
  for (int k = 1; k <= lags / 2; ++k) {
    double p = 0;
    for (int d = -(lags - 1); d < lags; ++d) p += (lags - std::abs(d)) * rr[uj(std::abs(d))] * std::cos(2 * M_PI * k * d / lags);
    band[uj((k - 1) * kSpectrumBands / (lags / 2))] += p;
    total += p;
  }
  for (int b = 0; b < kSpectrumBands; ++b) out.figures[uj(2 + b)] = total > 0 ? band[uj(b)] / total : 0;
  return out;
}

// Relative squared error over the targets (each relative to its size: all are figures the floor
// compares relatively).
double spectral_error(const SpectralTargets& got, const SpectralTargets& want) {
  double e = 0;
  for (int t = 0; t < kSpectralTargets; ++t) {
    const double scale = std::max(0.01, std::abs(want[uj(t)]));
    e += (got[uj(t)] - want[uj(t)]) * (got[uj(t)] - want[uj(t)]) / (scale * scale);
  }
  return e;
}

struct SpectralParams {
  double a1 = 0, a2 = 0, w = 0;
};

// The (a1, a2, w) whose residual figures are closest to `want`, with the poles SensorNoiseParams
// accepts and a radius <= kMaxJitterPole (a pole nearer 1 is a wander the residual barely sees,
// and its variance would be unbounded): a grid over the poles (complex pairs by radius and angle,
// real pairs) and the white share, then a pattern search.
SpectralParams spectral_fit(const SpectralTargets& want) {
  constexpr int kGrid = 24, kWhiteSteps = 10;
  constexpr double kMaxJitterPole = 0.95;
  SpectralParams best;
  double best_e = spectral_error(spectral_response(0, 0, 0).figures, want);
  auto consider = [&](double a1, double a2, double w) {
    if (!(w >= 0 && w < 0.99)) return false;
    if (a2 == 0 ? !(a1 >= 0 && a1 <= kMaxJitterPole) : !sensor_jitter_ar2_valid(a1, a2)) return false;
    const double disc = a1 * a1 + 4 * a2;
    const double radius = disc < 0 ? std::sqrt(-a2) : (a1 + std::sqrt(disc)) / 2;
    if (radius > kMaxJitterPole) return false;
    const double e = spectral_error(spectral_response(a1, a2, w).figures, want);
    if (!(e < best_e)) return false;
    best_e = e, best = {a1, a2, w};
    return true;
  };
  for (int i = 0; i <= kGrid; ++i)
    for (int k = 0; k <= kGrid; ++k)
      for (int m = 0; m < kWhiteSteps; ++m) {
        const double u = kMaxJitterPole * i / kGrid, v = kMaxJitterPole * k / kGrid, w = static_cast<double>(m) / kWhiteSteps;
        const double angle = M_PI * (k + 0.5) / (kGrid + 1);
        if (v <= u) consider(u + v, v == 0 ? 0.0 : -u * v, w);  // real poles u >= v >= 0
        consider(2 * u * std::cos(angle), -u * u, w);             // a complex pair of radius u
      }
  for (double step = 0.02; step > 1e-7;) {
    const SpectralParams b = best;
    const bool moved = consider(b.a1 + step, b.a2, b.w) || consider(b.a1 - step, b.a2, b.w) || consider(b.a1, b.a2 + step, b.w) ||
                       consider(b.a1, b.a2 - step, b.w) || consider(b.a1, b.a2, b.w + step) || consider(b.a1, b.a2, b.w - step);
    if (!moved) step /= 2;
  }
  return best;
}

void set_spectral(SensorNoiseParams& p, const SpectralParams& q) {
  p.jitter_rho = q.a1;
  p.jitter_rho2 = q.a2;
  p.jitter_white_share = q.w;
}

std::array<double, kRunBins> run_shares(const NoiseStatistics& s) {
  std::array<double, kRunBins> out{};
  for (int k = 0; k < kRunBins; ++k) out[uj(k)] = s.runs > 0 ? static_cast<double>(s.run_histogram[uj(k)]) / static_cast<double>(s.runs) : 0;
  return out;
}

double limb_total(const NoiseStatistics& s) { return s.limb_all[0] + s.limb_all[1] + s.limb_all[2] + s.limb_all[3]; }

double ratio_or_one(double measured, double simulated) { return measured > 0 && simulated > 0 ? measured / simulated : 1.0; }

// P(set | kind): the kind's independent joins.
double kind_likelihood(const SensorBurstKind& k, std::uint16_t set) {
  double l = 1;
  for (int j = 1; j < kJointCount; ++j) {
    const double q = std::clamp(k.joint_prob[uj(j)], 0.01, 0.99);
    l *= ((set >> (j - 1)) & 1u) != 0 ? q : 1 - q;
  }
  return l;
}

// Each burst frame's set of occluded joints shared out among the kinds by its posterior under
// `kinds` (a fixed classifier): per kind, its share of all frames and P(j | the kind's frames).
struct KindFigures {
  std::vector<double> share;
  std::vector<std::array<double, kJointCount>> joint;
};
KindFigures kind_figures(const std::vector<SensorBurstKind>& kinds, const std::map<std::uint16_t, double>& sets) {
  KindFigures out;
  out.share.assign(kinds.size(), 0.0);
  out.joint.assign(kinds.size(), {});
  std::vector<double> post(kinds.size());
  for (const auto& [set, share] : sets) {
    double total = 0;
    for (std::size_t k = 0; k < kinds.size(); ++k) total += post[k] = kinds[k].weight * kind_likelihood(kinds[k], set);
    if (!(total > 0)) continue;
    for (std::size_t k = 0; k < kinds.size(); ++k) {
      const double w = share * post[k] / total;
      out.share[k] += w;
      for (int j = 1; j < kJointCount; ++j) out.joint[k][uj(j)] += ((set >> (j - 1)) & 1u) != 0 ? w : 0.0;
    }
  }
  for (std::size_t k = 0; k < kinds.size(); ++k)
    for (int j = 1; j < kJointCount; ++j) out.joint[k][uj(j)] = out.share[k] > 0 ? out.joint[k][uj(j)] / out.share[k] : 0.0;
  return out;
}

// The bursts' kinds: a mixture of independent joins fitted to the burst frames' sets by EM,
// started deterministically from the most frequent set and then, farthest first, the set most
// unlike the kinds so far (Hamming distance times frequency).
std::vector<SensorBurstKind> fit_burst_kinds(const std::map<std::uint16_t, double>& sets) {
  std::vector<std::uint16_t> centres;
  while (static_cast<int>(centres.size()) < kBurstKinds && centres.size() < sets.size()) {
    std::uint16_t best = 0;
    double best_score = -1;
    for (const auto& [set, share] : sets) {
      int d = centres.empty() ? 1 : 16;
      for (std::uint16_t c : centres) d = std::min(d, std::popcount(static_cast<unsigned>(set ^ c)));
      if (share * d > best_score) best_score = share * d, best = set;
    }
    centres.push_back(best);
  }
  std::vector<SensorBurstKind> kinds;
  for (std::uint16_t c : centres) {
    SensorBurstKind k;
    k.weight = 1.0 / static_cast<double>(centres.size());
    for (int j = 1; j < kJointCount; ++j) k.joint_prob[uj(j)] = ((c >> (j - 1)) & 1u) != 0 ? 0.9 : 0.1;
    kinds.push_back(k);
  }
  for (int it = 0; it < 100 && !kinds.empty(); ++it) {
    const KindFigures f = kind_figures(kinds, sets);
    double total = 0;
    for (double v : f.share) total += v;
    for (std::size_t k = 0; k < kinds.size(); ++k) {
      kinds[k].weight = total > 0 ? f.share[k] / total : 0;
      kinds[k].joint_prob = f.joint[k];
    }
  }
  return kinds;
}

// The closed-form first guess (see the header).
SensorNoiseParams initial_fit(const NoiseStatistics& m) {
  SensorNoiseParams p;
  p.fps = m.fps;
  for (int j = 1; j < kJointCount; ++j) {
    p.occlusion_rate[uj(j)] = m.rate[uj(j)];
    p.chain_coupling[uj(j)] = m.coupling[uj(j)];
  }
  const auto shares = run_shares(m);
  p.run_length_pmf.assign(shares.begin(), shares.end());
  if (m.runs == 0) p.run_length_pmf = {1.0};
  p.run_length_tail_mean = m.tail_mean_excess;
  const double limb = limb_total(m) / 4;
  p.limb_dropout_rate = m.mean_run > 0 && limb < 1 ? 0.5 * limb / (m.mean_run * (1 - limb)) : 0.0;
  const double burst = m.burst_share;
  p.burst_rate = m.mean_run > 0 && burst < 1 ? 0.5 * burst / (m.mean_run * (1 - burst)) : 0.0;
  p.burst_joint_prob = m.burst_joint;
  p.burst_min_joints = kBurstJoints;  // the bursts are the frames with >= 4 joints, which they are fitted to
  if (p.burst_rate > 0) {
    p.burst_kinds = fit_burst_kinds(m.burst_sets);
    if (!p.burst_kinds.empty()) p.burst_joint_prob.fill(0);
  }
  // Groups: the frames with 2 or 3 chain roots beyond what independent joints give.
  const double groups = m.root_frames[2] + m.root_frames[3], excess = groups - m.root_frames_23_independent;
  p.group_rate = m.mean_run > 0 && excess > 0 ? excess / (m.mean_run * (1 - excess)) : 0.0;
  p.group_size_pmf = groups > 0 ? std::vector<double>{m.root_frames[2] / groups, m.root_frames[3] / groups} : std::vector<double>{1.0, 0.0};
  p.group_joint_weight = m.group_joint;
  if (std::all_of(p.group_joint_weight.begin(), p.group_joint_weight.end(), [](double w) { return w <= 0; })) p.group_rate = 0;
  // The groups as patterns: every set of 2 or 3 chain roots seen often enough, weighted by its
  // frames (the refinement then takes out what the joints' own runs give by coincidence). The
  // sensor's pairs are structured (a hip with the arm of its own side, not the other's), which
  // joints drawn one after another by weight cannot give.
  if (p.group_rate > 0) {
    for (const auto& [set, share] : m.root_sets) {
      if (share * static_cast<double>(m.frames) < kPatternMinFrames) continue;
      SensorGroupPattern g;
      for (int j = 1; j < kJointCount; ++j)
        if ((set >> (j - 1)) & 1u) g.joints.push_back(j);
      g.weight = share;
      p.group_patterns.push_back(std::move(g));
    }
    double total = 0;
    for (const SensorGroupPattern& g : p.group_patterns) total += g.weight;
    for (SensorGroupPattern& g : p.group_patterns) g.weight /= total;
    if (!p.group_patterns.empty()) {
      p.group_size_pmf.clear();
      p.group_joint_weight.fill(0);
    }
  }
  set_spectral(p, spectral_fit(spectral_targets(m)));
  const double gain = std::sqrt(spectral_response(p.jitter_rho, p.jitter_rho2, p.jitter_white_share).var);
  for (int j = 0; j < kJointCount; ++j) p.jitter_sigma_m[uj(j)] = gain > 0 ? m.jitter_rms_m[uj(j)] / gain : 0;
  // The depth dependence only where the data supports it (two standard errors).
  p.jitter_ref_depth_m = m.median_depth_m > 0 ? m.median_depth_m : p.jitter_ref_depth_m;
  p.jitter_depth_slope = std::abs(m.depth_slope) > 2 * m.depth_slope_se ? m.depth_slope : 0.0;
  return p;
}

// The bone-length spread: when the jitter spreads the bones more than measured, neighbouring
// joints jitter together (the spread of a bone's length goes about as 1 - c: its two ends' common
// part cancels); when less, the bones jitter on their own (variances add).
void refine_bones(SensorNoiseParams& p, double measured, double simulated) {
  if (!(measured > 0 && simulated > 0)) return;
  if (p.bone_length_sigma == 0 && (p.jitter_parent_correlation > 0 || simulated > measured)) {
    const double c = 1 - (1 - p.jitter_parent_correlation) * (measured * measured) / (simulated * simulated);
    p.jitter_parent_correlation = std::clamp(c, 0.0, kMaxRho);
    return;
  }
  p.bone_length_sigma = std::sqrt(std::max(0.0, p.bone_length_sigma * p.bone_length_sigma + measured * measured - simulated * simulated));
}

// The groups: their rate to the frames with 2 or 3 chain roots (occluded joints whose parent is
// tracked), each size to its own count, each joint's weight to its share of those frames.
void refine_groups(SensorNoiseParams& p, const NoiseStatistics& m, const NoiseStatistics& s) {
  if (p.group_rate <= 0) return;
  if (!p.group_patterns.empty()) {
    // Each pattern's own rate (group_rate times its weight) to the frames whose chain roots are
    // exactly its joints; the weights are then the rates normalised.
    double total = 0;
    for (SensorGroupPattern& g : p.group_patterns) {
      std::uint16_t set = 0;
      for (int j : g.joints) set = static_cast<std::uint16_t>(set | (1u << (j - 1)));
      const auto mi = m.root_sets.find(set), si = s.root_sets.find(set);
      g.weight *= p.group_rate * ratio_or_one(mi == m.root_sets.end() ? 0.0 : mi->second, si == s.root_sets.end() ? 0.0 : si->second);
      total += g.weight;
    }
    p.group_rate = std::min(1.0, total);
    for (SensorGroupPattern& g : p.group_patterns) g.weight = total > 0 ? g.weight / total : g.weight;
    return;
  }
  // The rate to the excess of those frames over independent joints (which the own processes give).
  const double m_excess = m.root_frames[2] + m.root_frames[3] - m.root_frames_23_independent;
  const double s_excess = s.root_frames[2] + s.root_frames[3] - s.root_frames_23_independent;
  p.group_rate = std::min(1.0, p.group_rate * ratio_or_one(m_excess, s_excess));
  double sum = 0;
  for (std::size_t k = 0; k < p.group_size_pmf.size() && k + 2 < m.root_frames.size(); ++k) {
    p.group_size_pmf[k] *= ratio_or_one(m.root_frames[k + 2], s.root_frames[k + 2]);
    sum += p.group_size_pmf[k];
  }
  for (double& v : p.group_size_pmf) v = sum > 0 ? v / sum : v;
  for (int j = 1; j < kJointCount; ++j)
    p.group_joint_weight[uj(j)] = std::min(1e6, p.group_joint_weight[uj(j)] * ratio_or_one(m.group_joint[uj(j)], s.group_joint[uj(j)]));
}

// The mean of the occlusion parameters of `rounds` into `p` (the jitter's, which a simulation
// measures far more tightly, stay the last round's).
void average_occlusion(const std::vector<SensorNoiseParams>& rounds, SensorNoiseParams& p) {
  if (rounds.empty()) return;
  const double n = static_cast<double>(rounds.size());
  auto mean = [&](auto field) {
    double sum = 0;
    for (const SensorNoiseParams& q : rounds) sum += field(q);
    return sum / n;
  };
  for (int j = 1; j < kJointCount; ++j) {
    p.occlusion_rate[uj(j)] = mean([j](const SensorNoiseParams& q) { return q.occlusion_rate[uj(j)]; });
    p.chain_coupling[uj(j)] = mean([j](const SensorNoiseParams& q) { return q.chain_coupling[uj(j)]; });
    p.burst_joint_prob[uj(j)] = mean([j](const SensorNoiseParams& q) { return q.burst_joint_prob[uj(j)]; });
    p.group_joint_weight[uj(j)] = mean([j](const SensorNoiseParams& q) { return q.group_joint_weight[uj(j)]; });
  }
  for (std::size_t k = 0; k < p.run_length_pmf.size(); ++k)
    p.run_length_pmf[k] = mean([k](const SensorNoiseParams& q) { return q.run_length_pmf[k]; });
  for (std::size_t k = 0; k < p.group_size_pmf.size(); ++k)
    p.group_size_pmf[k] = mean([k](const SensorNoiseParams& q) { return q.group_size_pmf[k]; });
  for (std::size_t k = 0; k < p.burst_kinds.size(); ++k) {
    p.burst_kinds[k].weight = mean([k](const SensorNoiseParams& q) { return q.burst_kinds[k].weight; });
    for (int j = 1; j < kJointCount; ++j)
      p.burst_kinds[k].joint_prob[uj(j)] = mean([k, j](const SensorNoiseParams& q) { return q.burst_kinds[k].joint_prob[uj(j)]; });
  }
  for (std::size_t k = 0; k < p.group_patterns.size(); ++k)
    p.group_patterns[k].weight = mean([k](const SensorNoiseParams& q) { return q.group_patterns[k].weight; });
  for (std::size_t l = 0; l < p.limb_dropout_factor.size(); ++l)
    p.limb_dropout_factor[l] = mean([l](const SensorNoiseParams& q) { return q.limb_dropout_factor[l]; });
  p.run_length_tail_mean = mean([](const SensorNoiseParams& q) { return q.run_length_tail_mean; });
  p.limb_dropout_rate = mean([](const SensorNoiseParams& q) { return q.limb_dropout_rate; });
  p.burst_rate = mean([](const SensorNoiseParams& q) { return q.burst_rate; });
  p.group_rate = mean([](const SensorNoiseParams& q) { return q.group_rate; });
  // Means of distributions are distributions; renormalise against rounding, and keep the limb
  // factors within what validate() allows.
  double sum = 0;
  for (double v : p.run_length_pmf) sum += v;
  for (double& v : p.run_length_pmf) v /= sum;
  sum = 0;
  for (double v : p.group_size_pmf) sum += v;
  for (double& v : p.group_size_pmf) v = sum > 0 ? v / sum : v;
  for (double& f : p.limb_dropout_factor) f = std::min(f, p.limb_dropout_rate > 0 ? 1 / p.limb_dropout_rate : f);
}

// One simulate-and-rescale round.
// `classifier`: the kinds fitted to the measured bursts, which share out the measured and the
// simulated burst frames alike.
void refine(SensorNoiseParams& p, const NoiseStatistics& m, const NoiseStatistics& s, const std::vector<SensorBurstKind>& classifier) {
  for (int j = 1; j < kJointCount; ++j) {
    p.occlusion_rate[uj(j)] = std::min(0.95, p.occlusion_rate[uj(j)] * ratio_or_one(m.rate[uj(j)], s.rate[uj(j)]));
    if (m.parent_occluded_frames[uj(j)] > 0)
      p.chain_coupling[uj(j)] = std::clamp(p.chain_coupling[uj(j)] + m.coupling[uj(j)] - s.coupling[uj(j)], 0.0, 1.0);
  }
  p.limb_dropout_rate = std::min(1.0, p.limb_dropout_rate * ratio_or_one(limb_total(m), limb_total(s)));
  for (std::size_t l = 0; l < 4; ++l) {
    // Each limb's own share of the dropouts, relative to the limbs' total.
    const double own = ratio_or_one(m.limb_all[l] * limb_total(s), s.limb_all[l] * limb_total(m));
    p.limb_dropout_factor[l] = std::clamp(p.limb_dropout_factor[l] * own, 0.0, p.limb_dropout_rate > 0 ? 1 / p.limb_dropout_rate : 1.0);
  }
  p.burst_rate = std::min(1.0, p.burst_rate * ratio_or_one(m.burst_share, s.burst_share));
  if (p.burst_kinds.empty()) {
    for (int j = 1; j < kJointCount; ++j)
      p.burst_joint_prob[uj(j)] = std::min(1.0, p.burst_joint_prob[uj(j)] * ratio_or_one(m.burst_joint[uj(j)], s.burst_joint[uj(j)]));
  } else {
    // Each kind's weight to its share of the burst frames, its joins to its frames' joints.
    const KindFigures mk = kind_figures(classifier, m.burst_sets), sk = kind_figures(classifier, s.burst_sets);
    double total = 0;
    for (std::size_t k = 0; k < p.burst_kinds.size(); ++k) {
      SensorBurstKind& kind = p.burst_kinds[k];
      kind.weight *= ratio_or_one(mk.share[k] / std::max(1e-12, m.burst_share), sk.share[k] / std::max(1e-12, s.burst_share));
      total += kind.weight;
      for (int j = 1; j < kJointCount; ++j)
        kind.joint_prob[uj(j)] = std::min(1.0, kind.joint_prob[uj(j)] * ratio_or_one(mk.joint[k][uj(j)], sk.joint[k][uj(j)]));
    }
    for (SensorBurstKind& kind : p.burst_kinds) kind.weight = total > 0 ? kind.weight / total : kind.weight;
  }
  refine_groups(p, m, s);
  const auto ms = run_shares(m), ss = run_shares(s);
  double sum = 0;
  for (int k = 0; k < kRunBins && uj(k) < p.run_length_pmf.size(); ++k) {
    p.run_length_pmf[uj(k)] *= ratio_or_one(ms[uj(k)], ss[uj(k)]);
    sum += p.run_length_pmf[uj(k)];
  }
  for (double& v : p.run_length_pmf) v = sum > 0 ? v / sum : v;
  p.run_length_tail_mean *= ratio_or_one(m.tail_mean_excess, s.tail_mean_excess);
  // The spectral parameters aim at the figures they give exactly plus what the simulation still
  // misses. A new spectrum changes the filter's gain: sigma follows so the residual RMS does not
  // move with it.
  const SpectralResponse before = spectral_response(p.jitter_rho, p.jitter_rho2, p.jitter_white_share);
  SpectralTargets want = before.figures;
  const SpectralTargets mt = spectral_targets(m), st = spectral_targets(s);
  for (int t = 0; t < kSpectralTargets; ++t) want[uj(t)] += mt[uj(t)] - st[uj(t)];
  set_spectral(p, spectral_fit(want));
  const SpectralResponse after = spectral_response(p.jitter_rho, p.jitter_rho2, p.jitter_white_share);
  for (int j = 0; j < kJointCount; ++j)
    p.jitter_sigma_m[uj(j)] *= ratio_or_one(m.jitter_rms_m[uj(j)], s.jitter_rms_m[uj(j)]) * std::sqrt(before.var / after.var);
  refine_bones(p, m.bone_length_rel_std, s.bone_length_rel_std);
}

}  // namespace

NoiseFit fit_sensor_noise(const std::vector<NoiseRecording>& recordings, const FitNoiseOptions& options) {
  NoiseFit fit;
  fit.measured = measure_noise_statistics(recordings);
  if (fit.measured.frames == 0) throw InputError({recordings.empty() ? std::string() : recordings.front().name, 0, 0}, "no frame with a skeleton");
  fit.params = initial_fit(fit.measured);
  // The bone-length spread: first the jitter's own, then refine_bones' two ways to move it.
  for (int i = 0; i < 3; ++i)
    refine_bones(fit.params, fit.measured.bone_length_rel_std,
                 simulate_noise_statistics(recordings, fit.params, options.seed, 1).bone_length_rel_std);
  // Each round's simulation has its own sampling spread (the occlusion figures of a 4x simulation
  // move by 10-20% from round to round: long runs in short segments), so the occlusion parameters
  // are the mean over the second half of the rounds, not the last round's.
  std::vector<SensorNoiseParams> late;
  const std::vector<SensorBurstKind> classifier = fit.params.burst_kinds;
  for (int round = 0; round < options.refine_iterations; ++round) {
    const NoiseStatistics s =
        simulate_noise_statistics(recordings, fit.params, options.seed + 1 + static_cast<std::uint64_t>(round), options.calibration_repeats);
    refine(fit.params, fit.measured, s, classifier);
    if (2 * (round + 1) > options.refine_iterations) late.push_back(fit.params);
  }
  average_occlusion(late, fit.params);
  fit.params.validate();
  fit.simulated = simulate_noise_statistics(recordings, fit.params, options.seed + 1000, 1);
  return fit;
}

double NoiseComparison::relative_error() const {
  if (measured == 0) return simulated == 0 ? 0.0 : std::numeric_limits<double>::infinity();
  return std::abs(simulated - measured) / std::abs(measured);
}

std::vector<NoiseComparison> compare_noise_statistics(const NoiseStatistics& m, const NoiseStatistics& s) {
  std::vector<NoiseComparison> out;
  auto add = [&](const std::string& group, const std::string& name, double a, double b, bool checked) {
    out.push_back({group, name, a, b, checked});
  };
  // Supports: enough runs or frames that a data-sized simulation's own sampling spread stays
  // well inside 10% (a count n varies by about 1 / sqrt(n)).
  const auto ms = run_shares(m), ss = run_shares(s);
  for (int k = 0; k < kRunBins; ++k)
    add("run length", k + 1 == kRunBins ? ">= 16" : std::to_string(k + 1), ms[uj(k)], ss[uj(k)], m.run_histogram[uj(k)] >= 400);
  add("run length", "mean", m.mean_run, s.mean_run, m.runs >= 1000);
  add("run length", "frame-weighted mean", m.frame_weighted_run, s.frame_weighted_run, m.runs >= 1000);
  auto per_1000 = [](long count, long frames) { return 1000.0 * static_cast<double>(count) / static_cast<double>(std::max(1L, frames)); };
  add("run length", "runs > 15 per 1000 frames", per_1000(m.runs_over_15, m.frames), per_1000(s.runs_over_15, s.frames),
      m.runs_over_15 >= 400);
  for (int j = 1; j < kJointCount; ++j)
    add("rate", std::string(kJointNames[uj(j)]), m.rate[uj(j)], s.rate[uj(j)], m.occluded_frames[uj(j)] >= 400);
  for (int j = 1; j < kJointCount; ++j)
    if (kJointParent[uj(j)] > 0)
      add("P(j | parent)", std::string(kJointNames[uj(j)]), m.coupling[uj(j)], s.coupling[uj(j)],
          m.parent_occluded_frames[uj(j)] >= 400 && m.coupling[uj(j)] >= 0.1);
  const char* limbs[] = {"left arm", "right arm", "left leg", "right leg"};
  for (std::size_t l = 0; l < 4; ++l)
    add("whole limb", limbs[l], m.limb_all[l], s.limb_all[l], m.limb_all[l] * static_cast<double>(m.frames) >= 400);
  for (int k = 0; k < 5; ++k)
    add("occluded per frame", k == 4 ? ">= 4 joints" : std::to_string(k) + " joints", m.per_frame[uj(k)], s.per_frame[uj(k)],
        m.per_frame[uj(k)] * static_cast<double>(m.frames) >= 400);
  add("co-occlusion", "mean P(j | i)", m.cooccurrence_mean, s.cooccurrence_mean, m.runs >= 1000);
  for (int j = 0; j < kJointCount; ++j)
    add("jitter RMS mm", std::string(kJointNames[uj(j)]), 1000 * m.jitter_rms_m[uj(j)], 1000 * s.jitter_rms_m[uj(j)],
        m.jitter_samples[uj(j)] >= 1000);
  add("jitter", "lag-1 autocorrelation", m.jitter_lag1, s.jitter_lag1, true);
  add("jitter", "lag-2 autocorrelation", m.jitter_lag2, s.jitter_lag2, std::abs(m.jitter_lag2) >= 0.05);
  const char* bands[] = {"0-1/8", "1/8-1/4", "1/4-3/8", "3/8-1/2"};
  for (int k = 0; k < kSpectrumBands; ++k)
    add("jitter power share", std::string(bands[k]) + " cycles/frame", m.jitter_spectrum[uj(k)], s.jitter_spectrum[uj(k)], true);
  add("bone length", "relative RMS deviation", m.bone_length_rel_std, s.bone_length_rel_std, true);
  return out;
}

std::string format_noise_comparison(const NoiseStatistics& m, const NoiseStatistics& s, const SensorNoiseParams& p) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "measured: %ld frames with a skeleton in %ld segments, %ld occlusion runs; simulated: %ld frames, %ld runs\n",
                m.frames, m.segments, m.runs, s.frames, s.runs);
  out += line;
  std::snprintf(line, sizeof line, "%-20s %-28s %12s %12s %8s\n", "group", "figure", "measured", "simulated", "error");
  out += line;
  int checked = 0, within = 0;
  for (const NoiseComparison& c : compare_noise_statistics(m, s)) {
    const double e = c.relative_error();
    if (c.checked) {
      ++checked;
      within += e <= 0.10 ? 1 : 0;
    }
    std::snprintf(line, sizeof line, "%-20s %-28s %12.4f %12.4f %7.1f%%%s\n", c.group.c_str(), c.name.c_str(), c.measured, c.simulated,
                  std::isfinite(e) ? 100 * e : 999.9, c.checked ? (e <= 0.10 ? "" : "  > 10%") : "  (not checked: little support)");
    out += line;
  }
  out += "co-occlusion P(column | row), %, measured / simulated (feature joints; rows occluded in >= 100 frames):\n";
  for (int i = 0; i < kFeatureJointCount; ++i) {
    if (m.occluded_frames[uj(i + 1)] < 100) continue;
    std::snprintf(line, sizeof line, "  %-15s", std::string(kJointNames[uj(i + 1)]).c_str());
    out += line;
    for (int k = 0; k < kFeatureJointCount; ++k) {
      std::snprintf(line, sizeof line, " %3.0f/%-3.0f", 100 * m.cooccurrence[uj(i)][uj(k)], 100 * s.cooccurrence[uj(i)][uj(k)]);
      out += line;
    }
    out += "\n";
  }
  std::snprintf(line, sizeof line, "frames with 0 / 1 / 2 / 3 / >= 4 chain roots (occluded, parent tracked): %.4f / %.4f / %.4f / %.4f / %.4f measured, "
                "%.4f / %.4f / %.4f / %.4f / %.4f simulated\n", m.root_frames[0], m.root_frames[1], m.root_frames[2], m.root_frames[3],
                m.root_frames[4], s.root_frames[0], s.root_frames[1], s.root_frames[2], s.root_frames[3], s.root_frames[4]);
  out += line;
  std::snprintf(line, sizeof line, "jitter depth dependence: %+.3f / m (std error %.3f) around %.2f m -> %s\n", m.depth_slope,
                m.depth_slope_se, m.median_depth_m, p.jitter_depth_slope != 0 ? "used" : "not significant, not used");
  out += line;
  std::snprintf(line, sizeof line,
                "fitted: jitter rho %.3f, rho2 %.3f, parent correlation %.3f, bone-length sigma %.4f, limb dropout rate %.5f, "
                "burst rate %.5f, group rate %.5f per frame, %zu run-length bins\n",
                p.jitter_rho, p.jitter_rho2, p.jitter_parent_correlation, p.bone_length_sigma, p.limb_dropout_rate, p.burst_rate,
                p.group_rate, p.run_length_pmf.size());
  out += line;
  std::snprintf(line, sizeof line, "within 10%%: %d of %d checked figures\n", within, checked);
  out += line;
  return out;
}

}  // namespace posemend
