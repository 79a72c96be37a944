#include "train/evaluate.h"

#include <algorithm>
#include <cstdio>
#include <set>

#include "core/error.h"
#include "core/h5.h"
#include "mocap/pipeline.h"
#include "train/dataset.h"
#include "train/eval_kinect.h"
#include "train/eval_methods.h"
#include "train/prepare.h"

namespace posemend {

namespace {


// Rows of the file in whole runs of consecutive rows of one sequence, in time order.
struct Selection {
  std::vector<long> rows;  // in file order
  RowRuns runs;            // [begin, end) into `rows`, one per sequence run
};

struct TestSet {
  TrainingData d;
  std::vector<FrameTransform> tf;                          // per row of the file
  std::vector<std::string> noises;                         // the test noises in the file
  std::vector<float> sensor;                               // rows x 112, when the file has the sensor variant
  std::map<std::string, std::vector<std::uint16_t>> mask;  // per noise, per row of the file (none: no occlusions)
  Selection test;                                          // the test split
  Selection tune;                                          // the first training sequences, for tuning baselines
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

TestSet load_test_set(const std::string& path, std::optional<DataSplit> split, std::size_t tune_sequences) {
  TestSet t;
  t.d = read_training_data(path, {"occlusions", "displacements", "both"}, split);
  const h5::File f = h5::File::open_read(path);
  const auto scale = f.read_double("/rows/scale_m");
  const auto wp = f.read_double("/rows/waist_position_m"), wr = f.read_double("/rows/waist_rotation"),
             res = f.read_double("/rows/waist_residual");
  t.noises.assign(std::begin(kPaperNoises), std::end(kPaperNoises));
  t.mask["occlusions"] = f.read_uint16("/rows/occluded");
  t.mask["both"] = f.read_uint16("/rows/occluded_both");
  // The sensor variant (prepare with the sensor noise): its features and occlusion mask.
  if (f.exists("/features/sensor")) {
    std::vector<hsize_t> dims;
    t.sensor = f.read_float("/features/sensor", &dims);
    if (dims.size() != 2 || dims[0] != static_cast<hsize_t>(t.d.rows) || dims[1] != static_cast<hsize_t>(kFeatureCount))
      throw InputError({path, 0, 0}, "object '/features/sensor': shape differs from /features/clean");
    if (!f.exists("/rows/occluded_sensor")) throw InputError({path, 0, 0}, "object '/rows/occluded_sensor' is missing beside /features/sensor");
    t.mask["sensor"] = f.read_uint16("/rows/occluded_sensor");
    t.noises.push_back("sensor");
  }
  for (const auto& [name, m] : t.mask)
    if (static_cast<long>(m.size()) != t.d.rows) throw InputError({path, 0, 0}, "the occlusion mask of '" + name + "' does not have one entry per row");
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
  return noise == "both" ? t.d.both : noise == "occlusions" ? t.d.occlusions : noise == "sensor" ? t.sensor : t.d.displacements;
}

// Feature rows of the selection (rows x 112) from one of the file's feature arrays.
std::vector<float> gather_rows(const TestSet& t, const Selection& sel, const std::vector<float>& source) {
  std::vector<float> out(sel.rows.size() * kFeatureCount);
  for (std::size_t i = 0; i < sel.rows.size(); ++i)
    std::copy_n(t.d.row(source, sel.rows[i]), kFeatureCount, out.begin() + static_cast<std::ptrdiff_t>(i * kFeatureCount));
  return out;
}

// The selection's rows as a scene with every test noise of the file.
Scene make_scene(const TestSet& t, const Selection& sel, const EvalConfig& config) {
  Scene s;
  s.runs = sel.runs;
  s.fps = t.d.fps;
  s.sg_window = config.sg_window;
  s.sg_order = config.sg_order;
  for (long r : sel.rows) s.tf.push_back(t.tf[static_cast<std::size_t>(r)]);
  s.clean = gather_rows(t, sel, t.d.clean);
  s.clean_w = decode_rows(s, s.clean);
  for (const std::string& name : t.noises) {
    SceneNoise n;
    n.name = name;
    n.x = gather_rows(t, sel, variant(t, name));
    n.w = decode_rows(s, n.x);
    const auto it = t.mask.find(name);
    n.mask.assign(sel.rows.size(), 0);
    if (it != t.mask.end())
      for (std::size_t i = 0; i < sel.rows.size(); ++i) n.mask[i] = it->second[static_cast<std::size_t>(sel.rows[i])];
    s.noises.push_back(std::move(n));
  }
  return s;
}

// The paper's figures (Figures 14-15): the test pose with the most occluded joints (first such
// row) of a model's estimate, for the paper's occluding noises.
void add_example(const TestSet& t, const Selection& sel, const Scene& s, const std::string& model, const SceneNoise& n,
                 const Estimate& e, EvalResult& res) {
  if (n.name != "both" && n.name != "occlusions") return;
  std::size_t best = 0;
  int most = -1;
  for (std::size_t i = 0; i < sel.rows.size(); ++i) {
    const int k = __builtin_popcount(n.mask[i]);
    if (k > most) {
      most = k;
      best = i;
    }
  }
  ExamplePose ex;
  ex.sequence = t.d.sequence_names[static_cast<std::size_t>(t.d.sequence[static_cast<std::size_t>(sel.rows[best])])];
  ex.model = model;
  ex.noise = n.name;
  ex.occluded = n.mask[best];
  ex.frame = static_cast<int>(sel.rows[best]);
  for (int j = 0; j < kJointCount; ++j)
    for (int k = 0; k < 3; ++k) {
      const std::size_t at = best * kJointCount + static_cast<std::size_t>(j);
      ex.clean.push_back(s.clean_w.p[at][k]);
      ex.corrupt.push_back(n.w.p[at][k]);
      ex.predicted.push_back(e.world.p[at][k]);
    }
  res.examples.push_back(std::move(ex));
}

// The paper's baselines (the README's table) and, after them, the honest protocol's tuned ones.
std::vector<Method> baselines(const TunedFilters& tuned, const EvalConfig& config) {
  using P = const PointSequence&;
  using S = const Scene&;
  using N = const SceneNoise&;
  const OneEuroParams paper_tuned = tuned.one_euro.at("both");  // tuned on noise 'both' (as the paper's table always was)
  char tuned_name[96];
  std::snprintf(tuned_name, sizeof tuned_name, "One Euro tuned %.2g/%.2g/1.0 (+hold)", paper_tuned.min_cutoff_hz, paper_tuned.beta);
  std::vector<Method> b = {
      filter_method("hold last valid", "0", [](P p, S, N, std::string*) { return hold_last(p); }),
      filter_method("hold last bone", "0", [](P p, S, N, std::string*) { return hold_last_bone(p, kinect17_parents()); }),
      filter_method("linear interpolation (offline)", "offline", [](P p, S, N, std::string*) { return interpolate_gaps(p); }),
      filter_method("One Euro 1.0/0.0/1.0 (+hold)", "0", [](P p, S s, N, std::string*) { return one_euro(hold_last(p), s.fps); }),
      filter_method(tuned_name, "0", [paper_tuned](P p, S s, N, std::string*) { return one_euro(hold_last(p), s.fps, paper_tuned); }),
      filter_method("Kinect Holt default", "0",
                    [](P p, S, N, std::string*) { return kinect_holt(hold_last(p), KinectSmoothingParams::sdk_default()); }),
      filter_method("Kinect Holt some latency", "0",
                    [](P p, S, N, std::string*) { return kinect_holt(hold_last(p), KinectSmoothingParams::smoothed_with_some_latency()); }),
  };
  Method sg;
  sg.kind = "baseline";
  sg.name = "Savitzky-Golay alone";
  sg.latency = std::to_string((config.sg_window - 1) / 2);
  sg.sg = Method::Sg::kNone;
  sg.run = [](S s, N n) {
    Estimate e;
    e.features = sg_per_run(s.runs, n.x, s.sg_window, s.sg_order);
    return e;
  };
  b.push_back(sg);
  for (Method& m : tuned_baselines(tuned, "")) b.push_back(std::move(m));
  return b;
}

// The paper's tables and the honest protocol: every method on every test noise of the file.
void paper_and_honest_protocol(const TestSet& t, const Scene& s, const std::vector<LoadedModel>& models, const TunedFilters& tuned,
                               const EvalConfig& config, EvalResult& res, bool progress) {
  for (const LoadedModel& lm : models) {
    if (progress) std::fprintf(stderr, "evaluate: %s\n", lm.path.c_str());
    // Frames the model waits for: its look-ahead L, or the whole sequence (an interp hold).
    const Formulation& f = lm.den->formulation();
    const std::string wait = f.hold == Formulation::Hold::kInterp ? "offline" : std::to_string(f.lookahead);
    const std::vector<Method> ms = model_methods(lm, wait + ", sg: " + std::to_string((config.sg_window - 1) / 2));
    MethodResult plain = result_of(ms[0]);
    plain.cells = evaluate_method(ms[0], s, [&](const SceneNoise& n, const Estimate& e) { add_example(t, t.test, s, lm.label, n, e, res); });
    MethodResult hybrid = result_of(ms[1]);
    hybrid.cells = evaluate_method(ms[1], s);
    res.methods.push_back(std::move(plain));
    res.methods.push_back(std::move(hybrid));
  }
  const Method input = input_method(Method::Sg::kFilter, true);
  res.methods.push_back(result_of(input));
  res.methods.back().cells = evaluate_method(input, s);
  for (const Method& b : baselines(tuned, config)) {
    res.methods.push_back(result_of(b));
    res.methods.back().cells = evaluate_method(b, s);
  }
}

// The deployment protocol: world-space noise on the clean test sequences, the whole pipeline
// estimating scale and waist from the noisy input (running-median scale).
void deployment_protocol(const Scene& s, const std::vector<LoadedModel>& models, const EvalConfig& config, EvalResult& res) {
  Scene d;
  d.runs = s.runs;
  d.tf = s.tf;
  d.clean_w = s.clean_w;
  d.fps = s.fps;
  const int noises = config.deployment_sensor ? 4 : 3;
  for (int k = 0; k < noises; ++k) {
    SceneNoise n;
    n.name = k < 3 ? kPaperNoises[k] : "sensor";
    n.w.p.resize(s.clean_w.p.size());
    n.w.q.resize(s.clean_w.q.size());
    n.mask.resize(s.rows());
    const NoiseVariant v = k == 0 ? NoiseVariant::kBoth : k == 1 ? NoiseVariant::kOcclusions : NoiseVariant::kDisplacements;
    for (const auto& [b, e] : s.runs) {
      PoseSequence q;
      q.fps = s.fps;
      q.resize(static_cast<int>(e - b));
      std::copy(s.clean_w.p.begin() + static_cast<std::ptrdiff_t>(b * kJointCount), s.clean_w.p.begin() + static_cast<std::ptrdiff_t>(e * kJointCount),
                q.position_m.begin());
      std::copy(s.clean_w.q.begin() + static_cast<std::ptrdiff_t>(b * kJointCount), s.clean_w.q.begin() + static_cast<std::ptrdiff_t>(e * kJointCount),
                q.rotation.begin());
      PoseSequence out;
      std::vector<RowCorruption> masks(e - b);
      if (k < 3)
        corrupt_sequence_world(q, out, config.world_noise, v, config.seed, b, masks);
      else
        corrupt_sequence_sensor(q, out, *config.deployment_sensor, config.seed, b, masks);
      for (std::size_t i = b; i < e; ++i) n.mask[i] = masks[i - b].occluded;
      std::copy(out.position_m.begin(), out.position_m.end(), n.w.p.begin() + static_cast<std::ptrdiff_t>(b * kJointCount));
      std::copy(out.rotation.begin(), out.rotation.end(), n.w.q.begin() + static_cast<std::ptrdiff_t>(b * kJointCount));
      n.sequences.push_back(std::move(out));
    }
    d.noises.push_back(std::move(n));
  }
  std::vector<Method> methods;
  for (const LoadedModel& lm : models) {
    Method m;
    m.kind = "model";
    m.file = lm.path;
    m.run = [den = lm.den](const Scene& sc, const SceneNoise& n) {
      PipelineSettings live = den->pipeline();
      live.scale = ScaleMode::kRunningMedian;
      Estimate e;
      e.world.p.resize(sc.clean_w.p.size());
      e.world.q.resize(sc.clean_w.q.size());
      for (std::size_t r = 0; r < sc.runs.size(); ++r) {
        const PoseSequence o = den->denoise(n.sequences[r], den->formulation().filter_or(FilterSettings{}), &live);  // its own filter, if any
        std::copy(o.position_m.begin(), o.position_m.end(), e.world.p.begin() + static_cast<std::ptrdiff_t>(sc.runs[r].first * kJointCount));
        std::copy(o.rotation.begin(), o.rotation.end(), e.world.q.begin() + static_cast<std::ptrdiff_t>(sc.runs[r].first * kJointCount));
      }
      return e;
    };
    methods.push_back(std::move(m));
  }
  methods.push_back(input_method(Method::Sg::kNone, false));
  methods.push_back(filter_method("hold last valid", "0", [](const PointSequence& p, const Scene&, const SceneNoise&, std::string*) { return hold_last(p); }));
  for (const Method& m : methods)
    for (MethodResult& r : res.methods)
      if (r.kind == m.kind && (m.kind == "model" ? r.file == m.file : r.name == m.name)) {
        r.deployment_cells = evaluate_method(m, d);
        break;
      }
}

std::vector<int> subjects_of(const TestSet& t, const Selection& sel) {
  std::set<int> s;
  for (long r : sel.rows) s.insert(t.d.subject[static_cast<std::size_t>(r)]);
  return {s.begin(), s.end()};
}

}  // namespace

EvalResult evaluate_models(const std::vector<std::string>& model_paths, const std::string& data_path, const EvalConfig& config, bool progress) {
  const TestSet t = load_test_set(data_path, config.split, static_cast<std::size_t>(config.tune_sequences));
  std::vector<LoadedModel> models;
  for (const std::string& p : model_paths) models.push_back(load_evaluated_model(p, config.precision));
  EvalResult res;
  res.data = data_path;
  res.data_hash = t.d.hash;
  res.split = t.d.split;
  res.test_rows = static_cast<long>(t.test.rows.size());
  res.test_sequences = static_cast<int>(t.test.runs.size());
  res.noises = t.noises;
  res.test_subjects = subjects_of(t, t.test);
  if (progress) std::fprintf(stderr, "evaluate: tuning the One Euro and Holt filters on %zu training sequences\n", t.tune.runs.size());
  const TunedFilters tuned = tune_filters(make_scene(t, t.tune, config));
  const Scene s = make_scene(t, t.test, config);
  paper_and_honest_protocol(t, s, models, tuned, config, res, progress);
  if (config.deployment) {
    if (progress) std::fprintf(stderr, "evaluate: deployment protocol\n");
    deployment_protocol(s, models, config, res);
  }
  if (!config.msr_dir.empty()) {
    if (progress) std::fprintf(stderr, "evaluate: Kinect (MSR Action3D) frames\n");
    const std::vector<PoseSequence> runs = msr_tracked_runs(config.msr_dir, config.msr_mapping, config.sg_window, config.msr_subjects);
    res.kinect_subjects = config.msr_subjects;
    kinect_paper_protocol(runs, models, config, res);
    if (config.kinect_hide) {
      PipelineSettings settings;  // the file's alignment; first-frame scale per run, as a recording gives
      settings.alignment = t.d.pipeline.alignment;
      kinect_honest_protocol(runs, models, tuned, t.mask.count("sensor") ? "sensor" : "both", settings, config, res);
    }
  }
  return res;
}

}  // namespace posemend
