#include "train/evaluate.h"

#include <cmath>
#include <functional>
#include <limits>
#include <cstdio>
#include <sstream>

#include "infer/denoiser.h"
#include "infer/h5.h"
#include "mocap/error.h"
#include "mocap/msr.h"
#include <filesystem>
#include <algorithm>
#include "mocap/pipeline.h"
#include "mocap/savgol.h"
#include "train/dataset.h"
#include "train/prepare.h"

namespace posemend {

namespace {

const char* const kNoises[] = {"both", "occlusions", "displacements"};
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Rows of the file in whole runs of consecutive rows of one sequence, in time order.
struct Selection {
  std::vector<long> rows;                                 // in file order
  std::vector<std::pair<std::size_t, std::size_t>> runs;  // [begin, end) into `rows`, one per sequence run
};

struct TestSet {
  TrainingData d;
  std::vector<FrameTransform> tf;          // per row of the file
  std::vector<std::uint16_t> occ, occ_both;
  Selection test;                          // the test split
  Selection tune;                          // the first training sequences, for tuning baselines
};

// The rows whose split flag is `want`, at most `max_sequences` runs (0: all).
Selection select(const TrainingData& d, std::uint8_t want, std::size_t max_sequences) {
  Selection s;
  for (long r = 0; r < d.rows; ++r) {
    if (d.test[static_cast<std::size_t>(r)] != want) continue;
    const bool new_run = s.rows.empty() || s.rows.back() != r - 1 ||
                         d.sequence[static_cast<std::size_t>(r)] != d.sequence[static_cast<std::size_t>(r - 1)];
    if (new_run) {
      if (max_sequences > 0 && s.runs.size() == max_sequences) break;
      s.runs.emplace_back(s.rows.size(), s.rows.size());
    }
    s.rows.push_back(r);
    s.runs.back().second = s.rows.size();
  }
  return s;
}

TestSet load_test_set(const std::string& path, const std::string& split, std::size_t tune_sequences) {
  TestSet t;
  t.d = read_training_data(path, {"occlusions", "displacements", "both"}, split);
  const h5::File f = h5::File::open_read(path);
  const auto scale = f.read_double("/rows/scale_m");
  const auto wp = f.read_double("/rows/waist_position_m"), wr = f.read_double("/rows/waist_rotation"),
             res = f.read_double("/rows/waist_residual");
  t.occ = f.read_uint16("/rows/occluded");
  t.occ_both = f.read_uint16("/rows/occluded_both");
  t.tf.resize(static_cast<std::size_t>(t.d.rows));
  for (std::size_t r = 0; r < t.tf.size(); ++r) {
    FrameTransform& x = t.tf[r];
    x.scale_m = scale[r];
    x.waist_position_m = Vec3(wp[3 * r], wp[3 * r + 1], wp[3 * r + 2]);
    x.waist_rotation = Quat(wr[4 * r + 3], wr[4 * r], wr[4 * r + 1], wr[4 * r + 2]);
    x.waist_residual = Quat(res[4 * r + 3], res[4 * r], res[4 * r + 1], res[4 * r + 2]);
  }
  t.test = select(t.d, 1, 0);
  t.tune = select(t.d, 0, tune_sequences);
  if (t.test.rows.empty()) throw InputError({path, 0, 0}, "the " + t.d.split + " split has no test rows");
  return t;
}

const std::vector<float>& variant(const TestSet& t, const std::string& noise) {
  return noise == "both" ? t.d.both : noise == "occlusions" ? t.d.occlusions : t.d.displacements;
}

// Feature rows of the test set (rows x 112) from one of the file's feature arrays.
std::vector<float> gather_rows(const TestSet& t, const Selection& sel, const std::vector<float>& source) {
  std::vector<float> out(sel.rows.size() * kFeatureCount);
  for (std::size_t i = 0; i < sel.rows.size(); ++i)
    std::copy_n(t.d.row(source, sel.rows[i]), kFeatureCount, out.begin() + static_cast<std::ptrdiff_t>(i * kFeatureCount));
  return out;
}

struct World {
  std::vector<Vec3> p;  // test rows x 17
  std::vector<Quat> q;
};

World decode_rows(const TestSet& t, const Selection& sel, const std::vector<float>& features) {
  World w;
  w.p.resize(sel.rows.size() * kJointCount);
  w.q.resize(sel.rows.size() * kJointCount);
  for (std::size_t i = 0; i < sel.rows.size(); ++i)
    decode_frame(features.data() + i * kFeatureCount, t.tf[static_cast<std::size_t>(sel.rows[i])], &w.p[i * kJointCount], &w.q[i * kJointCount]);
  return w;
}

std::uint16_t mask_of(const TestSet& t, const Selection& sel, const std::string& noise, std::size_t i) {
  const auto r = static_cast<std::size_t>(sel.rows[i]);
  return noise == "both" ? t.occ_both[r] : noise == "occlusions" ? t.occ[r] : 0;
}

double feature_mae(const std::vector<float>& a, const std::vector<float>& b) { return mean_absolute_error(a, b); }

// Per-pose MAE, binned.
std::vector<long> mae_histogram(const std::vector<float>& a, const std::vector<float>& b) {
  std::vector<long> h(kHistogramBins, 0);
  for (std::size_t r = 0; r < a.size() / kFeatureCount; ++r) {
    double s = 0;
    for (int k = 0; k < kFeatureCount; ++k)
      s += std::abs(static_cast<double>(a[r * kFeatureCount + static_cast<std::size_t>(k)]) - static_cast<double>(b[r * kFeatureCount + static_cast<std::size_t>(k)]));
    const auto bin = static_cast<int>(s / kFeatureCount / kHistogramBin);
    ++h[static_cast<std::size_t>(std::min(bin, kHistogramBins - 1))];
  }
  return h;
}

std::vector<float> sg_per_run(const Selection& sel, const std::vector<float>& features, int window, int order) {
  std::vector<float> out(features.size());
  for (const auto& [b, e] : sel.runs) {
    const std::span<const float> in(features.data() + b * kFeatureCount, (e - b) * kFeatureCount);
    savgol_filter_features(in, std::span<float>(out.data() + b * kFeatureCount, (e - b) * kFeatureCount), window, order, SavgolMode::kCentered);
  }
  return out;
}

// Physical metrics of estimated world poses against the clean ones.
void physical(const TestSet& t, const Selection& sel, const std::string& noise, const World& est, const World& clean, bool rotations, Cell& c) {
  double pos = 0, occ_pos = 0, rot = 0, bone = 0, jit = 0;
  long n = 0, n_occ = 0, n_jit = 0;
  c.per_joint_mm.assign(kFeatureJointCount, 0.0);
  for (std::size_t i = 0; i < sel.rows.size(); ++i) {
    const std::uint16_t m = mask_of(t, sel, noise, i);
    for (int j = 1; j < kJointCount; ++j) {
      const std::size_t k = i * kJointCount + static_cast<std::size_t>(j);
      const double e = (est.p[k] - clean.p[k]).norm() * 1000;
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
  for (const auto& [b, e] : sel.runs)
    for (std::size_t i = b + 1; i + 1 < e; ++i)
      for (int j = 1; j < kJointCount; ++j) {
        auto at = [&](std::size_t row) { return row * kJointCount + static_cast<std::size_t>(j); };
        const Vec3 ae = est.p[at(i + 1)] - 2 * est.p[at(i)] + est.p[at(i - 1)];
        const Vec3 ac = clean.p[at(i + 1)] - 2 * clean.p[at(i)] + clean.p[at(i - 1)];
        jit += (ae - ac).norm() * 1000;
        ++n_jit;
      }
  c.mpjpe_mm = pos / static_cast<double>(n);
  c.mpjpe_occluded_mm = n_occ > 0 ? occ_pos / static_cast<double>(n_occ) : kNaN;
  c.rotation_deg = rotations ? rot / static_cast<double>(n) : kNaN;
  c.bone_mm = bone / static_cast<double>(n);
  c.jitter_mm = n_jit > 0 ? jit / static_cast<double>(n_jit) : kNaN;
  for (double& x : c.per_joint_mm) x /= static_cast<double>(sel.rows.size());
}

// A position filter applied per run on the decoded corrupted input, occluded joints invalid.
template <typename Filter>
World filter_positions(const TestSet& t, const Selection& sel, const std::string& noise, const World& input, Filter&& filter) {
  World out = input;
  for (const auto& [b, e] : sel.runs) {
    PointSequence ps;
    ps.resize(static_cast<int>(e - b), kJointCount);
    for (std::size_t i = b; i < e; ++i) {
      const std::uint16_t m = mask_of(t, sel, noise, i);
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

// The model's estimate where the input was occluded (the joint, and the rotations the occlusion
// encoding reset), the input elsewhere. `mask(i)` is row i's occlusion mask.
template <typename Mask>
void blend_occluded(std::vector<float>& input, const std::vector<float>& pred, Mask&& mask) {
  for (std::size_t i = 0; i < input.size() / kFeatureCount; ++i) {
    const std::uint16_t occ = mask(i);
    const std::uint16_t reset = rotation_reset_mask(occ);
    for (int j = 0; j < kFeatureJointCount; ++j) {
      const std::size_t o = i * kFeatureCount + static_cast<std::size_t>(j * kFeaturesPerJoint);
      const int first = (occ & (1u << j)) ? 0 : (reset & (1u << j)) ? 3 : kFeaturesPerJoint;
      for (int k = first; k < kFeaturesPerJoint; ++k) input[o + static_cast<std::size_t>(k)] = pred[o + static_cast<std::size_t>(k)];
    }
  }
}

std::string label_of(const ModelFile& m, const std::string& path) {
  try {
    return "trained on " + m.training.at("config").at("data").at("input").get<std::string>();
  } catch (const std::exception&) {
    return path;
  }
}

}  // namespace

EvalResult evaluate_models(const std::vector<std::string>& model_paths, const std::string& data_path, const EvalConfig& config, bool progress) {
  const TestSet t = load_test_set(data_path, config.split, static_cast<std::size_t>(config.tune_sequences));
  const Selection& sel = t.test;
  EvalResult res;
  res.data = data_path;
  res.data_hash = t.d.hash;
  res.split = t.d.split;
  res.test_rows = static_cast<long>(sel.rows.size());
  res.test_sequences = static_cast<int>(sel.runs.size());
  const std::vector<float> clean = gather_rows(t, sel, t.d.clean);
  const World clean_w = decode_rows(t, sel, clean);
  std::map<std::string, std::vector<float>> inputs;
  std::map<std::string, World> inputs_w;
  for (const char* n : kNoises) {
    inputs[n] = gather_rows(t, sel, variant(t, n));
    inputs_w[n] = decode_rows(t, sel, inputs[n]);
  }
  const double fps = t.d.fps;
  const std::string sg_latency = std::to_string((config.sg_window - 1) / 2);

  // Models.
  for (const std::string& path : model_paths) {
    if (progress) std::fprintf(stderr, "evaluate: %s\n", path.c_str());
    const Denoiser den = Denoiser::load(path);
    MethodResult m;
    m.kind = "model";
    m.file = path;
    m.hash = file_hash(path);
    m.name = label_of(den.model(), path);
    m.latency = "0, sg: " + sg_latency;
    // The same model used only where the sensor reports an occlusion: its estimate for the
    // occluded joints (and the rotations the occlusion encoding reset), the input elsewhere.
    MethodResult hybrid = m;
    hybrid.name = m.name + ", occluded only";
    nn::Workspace ws;
    for (const char* n : kNoises) {
      std::vector<float> pred(clean.size());
      den.run_features(inputs[n], pred, ws);
      Cell c;
      c.mae = feature_mae(pred, clean);
      c.mae_histogram = mae_histogram(pred, clean);
      const std::vector<float> smooth = sg_per_run(sel, pred, config.sg_window, config.sg_order);
      c.mae_sg = feature_mae(smooth, clean);
      const World pred_w = decode_rows(t, sel, pred);
      physical(t, sel, n, pred_w, clean_w, true, c);
      m.cells[n] = c;
      if (std::string(n) != "displacements") {
        // The example: the test pose with the most occluded joints (first such row).
        std::size_t best = 0;
        int most = -1;
        for (std::size_t i = 0; i < sel.rows.size(); ++i) {
          const int k = __builtin_popcount(mask_of(t, sel, n, i));
          if (k > most) {
            most = k;
            best = i;
          }
        }
        ExamplePose ex;
        ex.sequence = t.d.sequence_names[static_cast<std::size_t>(t.d.sequence[static_cast<std::size_t>(sel.rows[best])])];
        ex.model = m.name;
        ex.noise = n;
        ex.occluded = mask_of(t, sel, n, best);
        ex.frame = static_cast<int>(sel.rows[best]);
        for (int j = 0; j < kJointCount; ++j)
          for (int k = 0; k < 3; ++k) {
            ex.clean.push_back(clean_w.p[best * kJointCount + static_cast<std::size_t>(j)][k]);
            ex.corrupt.push_back(inputs_w[n].p[best * kJointCount + static_cast<std::size_t>(j)][k]);
            ex.predicted.push_back(pred_w.p[best * kJointCount + static_cast<std::size_t>(j)][k]);
          }
        res.examples.push_back(std::move(ex));
      }
      std::vector<float> mixed = inputs[n];
      blend_occluded(mixed, pred, [&](std::size_t i) { return mask_of(t, sel, n, i); });
      Cell h;
      h.mae = feature_mae(mixed, clean);
      h.mae_sg = feature_mae(sg_per_run(sel, mixed, config.sg_window, config.sg_order), clean);
      physical(t, sel, n, decode_rows(t, sel, mixed), clean_w, true, h);
      hybrid.cells[n] = h;
    }
    res.methods.push_back(std::move(m));
    hybrid.kind = "model-occluded-only";
    res.methods.push_back(std::move(hybrid));
  }

  // The input itself and the classic filters, on the same rows.
  MethodResult input;
  input.kind = "input";
  input.name = "corrupt (the input)";
  input.latency = "0";
  for (const char* n : kNoises) {
    Cell c;
    c.mae = feature_mae(inputs[n], clean);
    c.mae_histogram = mae_histogram(inputs[n], clean);
    c.mae_sg = feature_mae(sg_per_run(sel, inputs[n], config.sg_window, config.sg_order), clean);
    physical(t, sel, n, inputs_w[n], clean_w, true, c);
    input.cells[n] = c;
  }
  res.methods.push_back(input);
  struct Baseline {
    std::string name, latency;
    std::function<PointSequence(const PointSequence&)> run;
  };
  // The tuned One Euro setting: a grid search on the first training sequences (never the test
  // rows), noise 'both', minimising the position error.
  OneEuroParams tuned{1.0, 0.0, 1.0};
  {
    const Selection& tu = t.tune;
    const std::vector<float> tin = gather_rows(t, tu, t.d.both);
    const World tin_w = decode_rows(t, tu, tin), tclean_w = decode_rows(t, tu, gather_rows(t, tu, t.d.clean));
    double best = std::numeric_limits<double>::infinity();
    for (double mc : {0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0})
      for (double beta : {0.0, 0.1, 0.5, 2.0, 8.0, 32.0}) {
        const OneEuroParams p{mc, beta, 1.0};
        Cell c;
        physical(t, tu, "both", filter_positions(t, tu, "both", tin_w, [&](const PointSequence& x) { return one_euro(hold_last(x), fps, p); }),
                 tclean_w, false, c);
        if (c.mpjpe_mm < best) {
          best = c.mpjpe_mm;
          tuned = p;
        }
      }
  }
  char tuned_name[96];
  std::snprintf(tuned_name, sizeof tuned_name, "One Euro tuned %.2g/%.2g/1.0 (+hold)", tuned.min_cutoff_hz, tuned.beta);
  const std::vector<Baseline> baselines = {
      {"hold last valid", "0", [](const PointSequence& p) { return hold_last(p); }},
      {"linear interpolation (offline)", "offline", [](const PointSequence& p) { return interpolate_gaps(p); }},
      {"One Euro 1.0/0.0/1.0 (+hold)", "0", [fps](const PointSequence& p) { return one_euro(hold_last(p), fps); }},
      {tuned_name, "0", [fps, tuned](const PointSequence& p) { return one_euro(hold_last(p), fps, tuned); }},
      {"Kinect Holt default", "0", [](const PointSequence& p) { return kinect_holt(hold_last(p), KinectSmoothingParams::sdk_default()); }},
      {"Kinect Holt some latency", "0", [](const PointSequence& p) { return kinect_holt(hold_last(p), KinectSmoothingParams::smoothed_with_some_latency()); }},
  };
  for (const Baseline& b : baselines) {
    MethodResult m;
    m.kind = "baseline";
    m.name = b.name;
    m.latency = b.latency;
    for (const char* n : kNoises) {
      Cell c;
      physical(t, sel, n, filter_positions(t, sel, n, inputs_w[n], b.run), clean_w, false, c);
      m.cells[n] = c;
    }
    res.methods.push_back(std::move(m));
  }
  {
    MethodResult m;
    m.kind = "baseline";
    m.name = "Savitzky-Golay alone";
    m.latency = sg_latency;
    for (const char* n : kNoises) {
      Cell c;
      const std::vector<float> s = sg_per_run(sel, inputs[n], config.sg_window, config.sg_order);
      c.mae = feature_mae(s, clean);
      physical(t, sel, n, decode_rows(t, sel, s), clean_w, true, c);
      m.cells[n] = c;
    }
    res.methods.push_back(std::move(m));
  }

  // Deployment protocol: world-space noise on the clean test sequences, the whole pipeline.
  if (config.deployment) {
    if (progress) std::fprintf(stderr, "evaluate: deployment protocol\n");
    std::vector<PoseSequence> clean_seqs, noisy[3];
    for (std::size_t s = 0; s < sel.runs.size(); ++s) {
      const auto [b, e] = sel.runs[s];
      PoseSequence q;
      q.fps = fps;
      q.resize(static_cast<int>(e - b));
      for (std::size_t i = b; i < e; ++i)
        for (int j = 0; j < kJointCount; ++j) {
          q.position_m[(i - b) * kJointCount + static_cast<std::size_t>(j)] = clean_w.p[i * kJointCount + static_cast<std::size_t>(j)];
          q.rotation[(i - b) * kJointCount + static_cast<std::size_t>(j)] = clean_w.q[i * kJointCount + static_cast<std::size_t>(j)];
        }
      for (int k = 0; k < 3; ++k) {
        PoseSequence out;
        const NoiseVariant v = k == 0 ? NoiseVariant::kBoth : k == 1 ? NoiseVariant::kOcclusions : NoiseVariant::kDisplacements;
        corrupt_sequence_world(q, out, config.world_noise, v, config.seed, b);
        noisy[k].push_back(std::move(out));
      }
      clean_seqs.push_back(std::move(q));
    }
    auto score = [&](const std::vector<PoseSequence>& est, int k, bool rotations) {
      // World poses of every run, back into row order, with the occlusion masks from confidences.
      World w;
      w.p.resize(sel.rows.size() * kJointCount);
      w.q.resize(sel.rows.size() * kJointCount);
      for (std::size_t s = 0; s < sel.runs.size(); ++s)
        for (std::size_t i = 0; i < static_cast<std::size_t>(est[s].frames) * kJointCount; ++i) {
          w.p[sel.runs[s].first * kJointCount + i] = est[s].position_m[i];
          w.q[sel.runs[s].first * kJointCount + i] = est[s].rotation[i];
        }
      Cell c;
      physical(t, sel, kNoises[k], w, clean_w, rotations, c);
      c.mpjpe_occluded_mm = NAN;  // the world masks differ from the feature ones
      return c;
    };
    for (MethodResult& m : res.methods) {
      if (m.kind == "model") {
        const Denoiser den = Denoiser::load(m.file);
        PipelineSettings live = den.pipeline();
        live.scale = ScaleMode::kRunningMedian;
        for (int k = 0; k < 3; ++k) {
          std::vector<PoseSequence> est;
          for (const auto& q : noisy[k]) est.push_back(den.denoise(q, FilterSettings{}, &live));
          m.deployment_cells[kNoises[k]] = score(est, k, true);
        }
      } else if (m.kind == "input") {
        for (int k = 0; k < 3; ++k) m.deployment_cells[kNoises[k]] = score(noisy[k], k, false);
      } else if (m.name == "hold last valid") {
        for (int k = 0; k < 3; ++k) {
          std::vector<PoseSequence> est;
          for (const auto& q : noisy[k]) {
            PoseSequence o = q;
            const PointSequence h = hold_last(points_from_pose(q));
            for (int f = 0; f < o.frames; ++f)
              for (int j = 0; j < kJointCount; ++j) o.position_m[PoseSequence::at(f, j)] = h.point(f, j);
            est.push_back(std::move(o));
          }
          m.deployment_cells[kNoises[k]] = score(est, k, false);
        }
      }
    }
  }
  // The Kinect analog of Tables 3 and 5: real Kinect v1 frames in which every joint is tracked,
  // corrupted with the same noise model, denoised; MAE over the features (rotations derived
  // from positions, as for any position-only sensor).
  if (!config.msr_dir.empty()) {
    if (progress) std::fprintf(stderr, "evaluate: Kinect (MSR Action3D) frames\n");
    const MsrMapping mapping = read_msr_mapping(config.msr_mapping);
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(config.msr_dir))
      if (is_msr_file_name(e.path().string())) files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    std::vector<float> kclean;
    std::vector<std::pair<std::size_t, std::size_t>> kruns;  // rows [begin, end)
    PipelineSettings settings;  // the paper's: full waist alignment, first-frame scale per run
    for (const std::string& file : files) {
      const MsrRecording rec = read_msr(file, mapping);
      const PoseSequence& q = rec.sequence;
      int f = 0;
      while (f < q.frames) {
        auto tracked = [&](int fr) {
          for (int j = 0; j < kJointCount; ++j)
            if (q.confidence[PoseSequence::at(fr, j)] <= 0) return false;
          return true;
        };
        if (!tracked(f)) {
          ++f;
          continue;
        }
        int e = f;
        while (e < q.frames && tracked(e)) ++e;
        if (e - f >= config.sg_window) {
          PoseSequence run;
          run.fps = q.fps;
          run.resize(e - f);
          std::copy(q.position_m.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(f, 0)),
                    q.position_m.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(e, 0)), run.position_m.begin());
          std::copy(q.rotation.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(f, 0)),
                    q.rotation.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(e, 0)), run.rotation.begin());
          const EncodedSequence enc = encode_sequence(run, settings);
          const std::size_t b = kclean.size() / kFeatureCount;
          kclean.insert(kclean.end(), enc.features.begin(), enc.features.end());
          kruns.emplace_back(b, kclean.size() / kFeatureCount);
        }
        f = e;
      }
    }
    Selection ks;
    ks.runs = kruns;
    res.kinect_rows = static_cast<long>(kclean.size() / kFeatureCount);
    res.kinect_runs = static_cast<int>(kruns.size());
    const NoiseParams noise = calibrated_noise();
    std::map<std::string, std::vector<float>> kin;
    std::map<std::string, std::vector<RowCorruption>> kmask;
    for (int k = 0; k < 3; ++k) {
      std::vector<float> x(kclean.size());
      std::vector<RowCorruption> masks(kclean.size() / kFeatureCount);
      corrupt_rows(kclean, x, 0, noise, k == 0 ? NoiseVariant::kBoth : k == 1 ? NoiseVariant::kOcclusions : NoiseVariant::kDisplacements,
                   config.seed, masks);
      kin[kNoises[k]] = std::move(x);
      kmask[kNoises[k]] = std::move(masks);
    }
    for (MethodResult& m : res.methods) {
      if (m.kind == "model") {
        const Denoiser den = Denoiser::load(m.file);
        nn::Workspace ws;
        for (const char* n : kNoises) {
          std::vector<float> pred(kclean.size());
          den.run_features(kin[n], pred, ws);
          Cell c;
          c.mae = feature_mae(pred, kclean);
          c.mae_sg = feature_mae(sg_per_run(ks, pred, config.sg_window, config.sg_order), kclean);
          m.kinect_cells[n] = c;
        }
      } else if (m.kind == "model-occluded-only") {
        const Denoiser den = Denoiser::load(m.file);
        nn::Workspace ws;
        for (const char* n : kNoises) {
          std::vector<float> pred(kclean.size());
          den.run_features(kin[n], pred, ws);
          std::vector<float> mixed = kin[n];
          blend_occluded(mixed, pred, [&](std::size_t i) { return kmask[n][i].occluded; });
          Cell c;
          c.mae = feature_mae(mixed, kclean);
          c.mae_sg = feature_mae(sg_per_run(ks, mixed, config.sg_window, config.sg_order), kclean);
          m.kinect_cells[n] = c;
        }
      } else if (m.kind == "input") {
        for (const char* n : kNoises) {
          Cell c;
          c.mae = feature_mae(kin[n], kclean);
          c.mae_sg = c.mae;
          m.kinect_cells[n] = c;
        }
      }
    }
  }
  return res;
}

nlohmann::json EvalResult::to_json() const {
  auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  auto cell = [&](const Cell& c) {
    return nlohmann::json{{"mae", num(c.mae)},           {"mae_sg", num(c.mae_sg)},
                          {"mpjpe_mm", num(c.mpjpe_mm)}, {"mpjpe_occluded_mm", num(c.mpjpe_occluded_mm)},
                          {"rotation_deg", num(c.rotation_deg)}, {"bone_mm", num(c.bone_mm)},
                          {"jitter_mm_per_frame2", num(c.jitter_mm)}, {"per_joint_mm", c.per_joint_mm},
                          {"mae_histogram", c.mae_histogram}};
  };
  nlohmann::json j = {{"data", data}, {"data_hash", data_hash}, {"split", split}, {"test_rows", test_rows},
                      {"test_sequences", test_sequences}, {"kinect_rows", kinect_rows}, {"kinect_runs", kinect_runs},
                      {"methods", nlohmann::json::array()}};
  for (const auto& m : methods) {
    nlohmann::json mj = {{"name", m.name}, {"kind", m.kind}, {"latency_frames", m.latency}, {"cells", nlohmann::json::object()}};
    if (!m.file.empty()) {
      mj["file"] = m.file;
      mj["hash"] = m.hash;
    }
    for (const auto& [n, c] : m.cells) mj["cells"][n] = cell(c);
    if (!m.deployment_cells.empty()) {
      mj["deployment"] = nlohmann::json::object();
      for (const auto& [n, c] : m.deployment_cells) mj["deployment"][n] = cell(c);
    }
    if (!m.kinect_cells.empty()) {
      mj["kinect"] = nlohmann::json::object();
      for (const auto& [n, c] : m.kinect_cells) mj["kinect"][n] = cell(c);
    }
    j["methods"].push_back(mj);
  }
  j["histogram_bin"] = kHistogramBin;
  j["examples"] = nlohmann::json::array();
  for (const auto& e : examples)
    j["examples"].push_back({{"sequence", e.sequence}, {"model", e.model}, {"noise", e.noise}, {"row", e.frame}, {"occluded", e.occluded},
                             {"clean", e.clean}, {"corrupt", e.corrupt}, {"predicted", e.predicted}});
  return j;
}

std::string EvalResult::tables() const {
  std::ostringstream o;
  auto f = [](double x, int decimals) {
    if (!std::isfinite(x)) return std::string("-");
    char b[32];
    std::snprintf(b, sizeof b, "%.*f", decimals, x);
    return std::string(b);
  };
  o << "test split '" << split << "': " << test_rows << " rows in " << test_sequences << " sequences (" << data << ")\n\n";
  for (int table = 0; table < 2; ++table) {
    o << (table == 0 ? "MAE over the 112 normalised features (the paper's Table 2)\n"
                     : "MAE with the Savitzky-Golay filter (the paper's Table 4)\n");
    o << "  method                                          both  occlusions  displacements\n";
    for (const auto& m : methods) {
      if (m.kind == "baseline" && table == 1) continue;
      const auto get = [&](const char* n) {
        const auto it = m.cells.find(n);
        return it == m.cells.end() ? kNaN : (table == 0 ? it->second.mae : (m.kind == "input" ? it->second.mae : it->second.mae_sg));
      };
      if (!std::isfinite(get("both"))) continue;
      char line[160];
      std::snprintf(line, sizeof line, "  %-42s %8s  %10s  %13s\n", m.name.c_str(), f(get("both"), 4).c_str(),
                    f(get("occlusions"), 4).c_str(), f(get("displacements"), 4).c_str());
      o << line;
    }
    o << '\n';
  }
  o << "Physical units after decoding (test noise: both | occlusions | displacements)\n";
  o << "  method                                     latency         MPJPE mm (on occluded joints)        rotation deg    jitter mm/f^2\n";
  for (const auto& m : methods) {
    std::string mp, rot, jit;
    for (const char* n : kNoises) {
      const Cell& c = m.cells.at(n);
      mp += f(c.mpjpe_mm, 1) + (std::isfinite(c.mpjpe_occluded_mm) ? " (" + f(c.mpjpe_occluded_mm, 0) + ")" : std::string()) + " ";
      rot += f(c.rotation_deg, 1) + " ";
      jit += f(c.jitter_mm, 2) + " ";
    }
    char line[320];
    std::snprintf(line, sizeof line, "  %-42s %-15s %-36s %-15s %s\n", m.name.c_str(), m.latency.c_str(), mp.c_str(), rot.c_str(), jit.c_str());
    o << line;
  }
  bool any_deploy = false;
  for (const auto& m : methods) any_deploy = any_deploy || !m.deployment_cells.empty();
  if (any_deploy) {
    o << "\nDeployment protocol: noise on world joints, scale and waist estimated from the noisy input (MPJPE mm)\n";
    o << "  method                                          both  occlusions  displacements\n";
    for (const auto& m : methods) {
      if (m.deployment_cells.empty()) continue;
      char line[160];
      std::snprintf(line, sizeof line, "  %-42s %8s  %10s  %13s\n", m.name.c_str(), f(m.deployment_cells.at("both").mpjpe_mm, 1).c_str(),
                    f(m.deployment_cells.at("occlusions").mpjpe_mm, 1).c_str(),
                    f(m.deployment_cells.at("displacements").mpjpe_mm, 1).c_str());
      o << line;
    }
  }
  if (kinect_rows > 0) {
    for (int table = 0; table < 2; ++table) {
      o << "\nKinect test data: " << kinect_rows << " fully tracked MSR Action3D frames in " << kinect_runs
        << " runs, with the noise model (" << (table == 0 ? "the paper's Table 3" : "with the Savitzky-Golay filter, the paper's Table 5") << ")\n";
      o << "  method                                          both  occlusions  displacements\n";
      for (const auto& m : methods) {
        if (m.kinect_cells.empty()) continue;
        auto v = [&](const char* n) { return table == 0 ? m.kinect_cells.at(n).mae : m.kinect_cells.at(n).mae_sg; };
        char line[160];
        std::snprintf(line, sizeof line, "  %-42s %8s  %10s  %13s\n", m.name.c_str(), f(v("both"), 4).c_str(), f(v("occlusions"), 4).c_str(),
                      f(v("displacements"), 4).c_str());
        o << line;
      }
    }
  }
  return o.str();
}

}  // namespace posemend
