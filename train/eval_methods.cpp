#include "train/eval_methods.h"

#include <cstdio>
#include <limits>
#include <stdexcept>

#include "core/error.h"
#include "infer/joint_policy.h"
#include "mocap/bone_prior.h"
#include "mocap/noise.h"
#include "train/prepare.h"

namespace posemend {

const SceneNoise& Scene::noise(const std::string& name) const {
  for (const SceneNoise& n : noises)
    if (n.name == name) return n;
  throw std::out_of_range("no test noise '" + name + "' in this scene");
}

MethodResult result_of(const Method& m) {
  MethodResult r;
  r.name = m.name;
  r.kind = m.kind;
  r.file = m.file;
  r.hash = m.hash;
  r.latency = m.latency;
  return r;
}

WorldPoses decode_rows(const Scene& s, const std::vector<float>& features) {
  WorldPoses w;
  w.p.resize(s.rows() * kJointCount);
  w.q.resize(s.rows() * kJointCount);
  for (std::size_t i = 0; i < s.rows(); ++i)
    decode_frame(features.data() + i * kFeatureCount, s.tf[i], &w.p[i * kJointCount], &w.q[i * kJointCount]);
  return w;
}

std::map<std::string, Cell> evaluate_method(const Method& m, const Scene& s,
                                            const std::function<void(const SceneNoise&, const Estimate&)>& seen) {
  std::map<std::string, Cell> cells;
  for (const SceneNoise& n : s.noises) {
    Estimate e = m.run(s, n);
    Cell c;
    c.counts.rows = static_cast<long>(s.rows());
    if (!e.features.empty()) {
      c.mae = feature_mae(e.features, s.clean);
      if (m.histogram) c.mae_histogram = mae_histogram(e.features, s.clean);
      if (m.sg == Method::Sg::kFilter) c.mae_sg = feature_mae(sg_per_run(s.runs, e.features, s.sg_window, s.sg_order), s.clean);
      if (m.sg == Method::Sg::kSame) c.mae_sg = c.mae;
    }
    if (!s.clean_w.empty()) {
      if (e.world.empty()) e.world = decode_rows(s, e.features);
      score_positions(e.world, s.clean_w, n.mask, s.runs, e.rotations, c);
    }
    c.setting = e.setting;
    if (seen) seen(n, e);
    cells[n.name] = std::move(c);
  }
  return cells;
}

LoadedModel load_evaluated_model(const std::string& path, WeightPrecision precision) {
  LoadedModel m;
  m.path = path;
  m.hash = file_hash(path);
  m.den = std::make_shared<const Denoiser>(Denoiser::load(path, precision, WeightUse::kEverywhere));
  try {
    m.label = "trained on " + m.den->model().training.at("config").at("data").at("input").get<std::string>();
  } catch (const std::exception&) {
    m.label = path;
  }
  if (precision != WeightPrecision::kFp32) m.label += std::string(" (") + to_string(precision) + " weights)";
  return m;
}

void blend_occluded(std::vector<float>& input, const std::vector<float>& pred, const std::vector<std::uint16_t>& mask) {
  for (std::size_t i = 0; i < input.size() / kFeatureCount; ++i) {
    float* row = input.data() + i * kFeatureCount;
    apply_to_joints(row, pred.data() + i * kFeatureCount, mask[i], mask[i], row);
  }
}

void run_model_per_run(const Denoiser& den, const Scene& s, const SceneNoise& n, std::vector<float>& out) {
  nn::Workspace ws;
  if (den.formulation().is_paper()) return den.run_features(n.x, out, ws);
  // A windowed or residual model: each run is one sequence in time order, with its masks.
  std::vector<std::uint16_t> none;
  const std::vector<std::uint16_t>* masks = &n.mask;
  if (n.mask.size() != s.rows()) {
    none.assign(s.rows(), 0);
    masks = &none;
  }
  std::size_t covered = 0;
  for (const auto& [b, e] : s.runs) {
    den.run_sequence(std::span<const float>(n.x.data() + b * kFeatureCount, (e - b) * kFeatureCount),
                     std::span<const std::uint16_t>(masks->data() + b, e - b), std::span<float>(out.data() + b * kFeatureCount, (e - b) * kFeatureCount), ws);
    covered += e - b;
  }
  POSEMEND_CHECK(covered == s.rows(), "a scene's runs cover its rows");
}

void project_model_rows(const Scene& s, const SceneNoise& n, std::vector<float>& rows, bool keep_observed) {
  const bool masked = n.mask.size() == s.rows();
  for (const auto& [b, e] : s.runs) {
    BoneLengths bones;
    for (std::size_t r = b; r < e; ++r) {
      const std::uint16_t occluded = masked ? n.mask[r] : 0;
      const double scale = s.tf[r].scale_m;
      std::array<Vec3, kJointCount> observed;
      observed[0] = Vec3::Zero();
      for (int i = 0; i < kFeatureJointCount; ++i) {
        const float* t = n.x.data() + r * kFeatureCount + static_cast<std::size_t>(i * kFeaturesPerJoint);
        observed[static_cast<std::size_t>(i + 1)] = scale * Vec3(t[0], t[1], t[2]);
      }
      bones.observe(observed.data(), observed_joints_of_mask(occluded));
      project_feature_bones(rows.data() + r * kFeatureCount, bones, scale, keep_observed ? static_cast<std::uint16_t>(~occluded) : 0);
    }
  }
}

Method with_projected_bones(Method m) {
  m.name.insert(m.name.size() - (m.name.ends_with(")") ? 1 : 0), m.name.ends_with(")") ? "+bones" : " (+bones)");
  m.run = [run = m.run](const Scene& s, const SceneNoise& n) {
    Estimate e = run(s, n);
    const bool masked = n.mask.size() == s.rows();
    for (const auto& [b, end] : s.runs) {
      BoneLengths bones;
      for (std::size_t r = b; r < end; ++r) {
        bones.observe(n.w.p.data() + r * kJointCount, observed_joints_of_mask(masked ? n.mask[r] : 0));
        project_bone_lengths(e.world.p.data() + r * kJointCount, bones, 1.0, 0);
      }
    }
    return e;
  };
  return m;
}

void apply_model_filter(const Scene& s, const FilterSettings& f, Estimate& e) {
  if (f.kind == FilterSettings::Kind::kSgCausal)  // a formulation's filter is causal (read_formulation refuses sg)
    e.features = sg_per_run(s.runs, e.features, f.sg_window, f.sg_order, SavgolMode::kCausal);
  if (f.kind != FilterSettings::Kind::kOneEuro) return;
  const std::vector<std::uint16_t> all_valid(s.rows(), 0);
  e.world = filter_positions(decode_rows(s, e.features), all_valid, s.runs,
                             [&](const PointSequence& p) { return one_euro(p, s.fps, f.one_euro); });
  for (std::size_t r = 0; r < s.rows(); ++r) {
    const FrameTransform& t = s.tf[r];
    const Quat to_body = t.waist_rotation.conjugate();
    for (int i = 0; i < kFeatureJointCount; ++i) {
      const Vec3 p = to_body * (e.world.p[r * kJointCount + static_cast<std::size_t>(i + 1)] - t.waist_position_m) / t.scale_m;
      float* o = e.features.data() + r * kFeatureCount + static_cast<std::size_t>(i * kFeaturesPerJoint);
      for (int c = 0; c < 3; ++c) o[c] = static_cast<float>(p[c]);
    }
  }
}

std::vector<Method> model_methods(const LoadedModel& model, const std::string& latency) {
  // One network pass per scene and noise, shared by the two methods (the method list lives no
  // longer than the protocol's scenes).
  using Key = std::pair<const Scene*, std::string>;
  auto cache = std::make_shared<std::map<Key, std::vector<float>>>();
  auto den = model.den;
  auto predict = [cache, den](const Scene& s, const SceneNoise& n) -> const std::vector<float>& {
    auto [it, fresh] = cache->try_emplace(Key{&s, n.name});
    if (fresh) {
      it->second.resize(n.x.size());
      run_model_per_run(*den, s, n, it->second);
    }
    return it->second;
  };
  Method plain;
  plain.kind = "model";
  plain.name = model.label;
  plain.file = model.path;
  plain.hash = model.hash;
  plain.latency = latency;
  plain.histogram = true;
  const bool project = den->formulation().project_bones;
  const FilterSettings filter = den->formulation().filter;
  plain.run = [predict, project, filter](const Scene& s, const SceneNoise& n) {
    Estimate e;
    e.features = predict(s, n);
    if (project) project_model_rows(s, n, e.features, false);
    apply_model_filter(s, filter, e);
    return e;
  };
  Method hybrid = plain;
  hybrid.kind = "model-occluded-only";
  hybrid.name = model.label + ", occluded only";
  hybrid.histogram = false;
  hybrid.run = [predict, project, filter](const Scene& s, const SceneNoise& n) {
    Estimate e;
    e.features = n.x;
    blend_occluded(e.features, predict(s, n), n.mask);
    if (project) project_model_rows(s, n, e.features, true);
    apply_model_filter(s, filter, e);
    return e;
  };
  return {plain, hybrid};
}

Method input_method(Method::Sg sg, bool histogram) {
  // (Built whole: GCC 12 warns falsely (-Wrestrict) on assigning a one-character literal here.)
  return Method{"corrupt (the input)", "input", std::string(1, '0'), "", "", sg, histogram, [](const Scene&, const SceneNoise& n) {
                  Estimate e;
                  e.features = n.x;
                  e.world = n.w;
                  e.rotations = !n.x.empty();  // the deployment protocol's input has no rotation estimate
                  return e;
                }};
}

Method filter_method(const std::string& name, const std::string& latency,
                     std::function<PointSequence(const PointSequence&, const Scene&, const SceneNoise&, std::string*)> filter) {
  Method m;
  m.kind = "baseline";
  m.name = name;
  m.latency = latency;
  m.sg = Method::Sg::kNone;
  m.run = [filter](const Scene& s, const SceneNoise& n) {
    Estimate e;
    e.rotations = false;
    e.world = filter_positions(n.w, n.mask, s.runs, [&](const PointSequence& p) { return filter(p, s, n, &e.setting); });
    return e;
  };
  return m;
}

namespace {

double tuning_error(const Scene& tune, const SceneNoise& n, const std::function<PointSequence(const PointSequence&)>& f) {
  Cell c;
  score_positions(filter_positions(n.w, n.mask, tune.runs, f), tune.clean_w, n.mask, tune.runs, false, c);
  return c.mpjpe_mm;
}

KinectSmoothingParams tune_holt(const Scene& tune, const SceneNoise& n) {
  KinectSmoothingParams best_p;
  double best = std::numeric_limits<double>::infinity();
  for (double smoothing : {0.0, 0.1, 0.25, 0.5, 0.75})
    for (double correction : {0.1, 0.3, 0.6, 0.9})
      for (double prediction : {0.0, 0.25, 0.5})
        for (double jitter : {0.003, 0.01, 0.05})
          for (double deviation : {0.005, 0.02, 0.05, 0.1}) {
            const KinectSmoothingParams p{smoothing, correction, prediction, jitter, deviation};
            const double e = tuning_error(tune, n, [&](const PointSequence& x) { return kinect_holt(hold_last(x), p); });
            if (e < best) {
              best = e;
              best_p = p;
            }
          }
  return best_p;
}

}  // namespace

OneEuroParams tune_one_euro(const Scene& tune, const SceneNoise& n) {
  OneEuroParams tuned{1.0, 0.0, 1.0};
  double best = std::numeric_limits<double>::infinity();
  for (double mc : {0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0})
    for (double beta : {0.0, 0.1, 0.5, 2.0, 8.0, 32.0, 64.0, 128.0, 256.0}) {
      const OneEuroParams p{mc, beta, 1.0};
      const double e = tuning_error(tune, n, [&](const PointSequence& x) { return one_euro(hold_last(x), tune.fps, p); });
      if (e < best) {
        best = e;
        tuned = p;
      }
    }
  return tuned;
}

TunedFilters tune_filters(const Scene& tune) {
  TunedFilters t;
  for (const SceneNoise& n : tune.noises) {
    t.one_euro[n.name] = tune_one_euro(tune, n);
    t.holt[n.name] = tune_holt(tune, n);
  }
  return t;
}

std::vector<Method> tuned_baselines(const TunedFilters& tuned, const std::string& tuned_for) {
  auto key = [tuned_for](const SceneNoise& n) { return tuned_for.empty() ? n.name : tuned_for; };
  const std::string note = tuned_for.empty() ? "" : " (tuned for " + tuned_for + ")";
  std::vector<Method> m = {
      filter_method("One Euro tuned on training (+hold)", "0",
                    [tuned, key, note](const PointSequence& p, const Scene& s, const SceneNoise& n, std::string* setting) {
                      const OneEuroParams& q = tuned.one_euro.at(key(n));
                      *setting = one_euro_text(q) + note;
                      return one_euro(hold_last(p), s.fps, q);
                    }),
      filter_method("Kinect Holt tuned on training (+hold)", "0",
                    [tuned, key, note](const PointSequence& p, const Scene&, const SceneNoise& n, std::string* setting) {
                      const KinectSmoothingParams& q = tuned.holt.at(key(n));
                      *setting = holt_text(q) + note;
                      return kinect_holt(hold_last(p), q);
                    }),
  };
  // The same filters with the live model's bone-length projection after them: how much of a
  // projected model's lead is the projection's.
  m.push_back(with_projected_bones(m[0]));
  m.push_back(with_projected_bones(m[1]));
  return m;
}

std::string one_euro_text(const OneEuroParams& p) {
  char b[64];
  std::snprintf(b, sizeof b, "%.2g/%.2g/%.2g", p.min_cutoff_hz, p.beta, p.d_cutoff_hz);
  return b;
}

std::string holt_text(const KinectSmoothingParams& p) {
  char b[96];
  std::snprintf(b, sizeof b, "%.2g/%.2g/%.2g/%.2g/%.2g", p.smoothing, p.correction, p.prediction, p.jitter_radius_m, p.max_deviation_radius_m);
  return b;
}

}  // namespace posemend
