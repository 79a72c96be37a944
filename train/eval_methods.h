// The methods `posemend evaluate` compares and the one routine that runs and scores a method on a
// protocol's test set (train/evaluate.h has the protocols). A method is a model, a model used on
// occluded joints only, the input itself or a classic filter; a protocol builds a Scene (rows in
// runs, the reference, one input per test noise) and its list of methods, and
// evaluate_method() gives each method one Cell per noise through the one scorer
// (train/eval_metrics.h).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "infer/denoiser.h"
#include "mocap/filters.h"
#include "mocap/pipeline.h"
#include "train/eval_metrics.h"
#include "train/evaluate.h"

namespace posemend {

// One test noise of a scene: the input features (rows x 112; empty for the deployment protocol,
// whose input is whole sequences), their decoding, and the occlusion masks.
struct SceneNoise {
  std::string name;
  std::vector<float> x;
  WorldPoses w;
  std::vector<std::uint16_t> mask;
  std::vector<PoseSequence> sequences;  // one per run (deployment protocol only)
};

struct Scene {
  RowRuns runs;
  std::vector<FrameTransform> tf;  // per row (decodes features to world poses)
  std::vector<float> clean;        // rows x 112
  WorldPoses clean_w;              // empty: features are scored only
  std::vector<SceneNoise> noises;
  double fps = 30;
  int sg_window = kDefaultSavgolWindow, sg_order = kDefaultSavgolOrder;
  std::size_t rows() const { return tf.size(); }
  const SceneNoise& noise(const std::string& name) const;  // throws std::out_of_range
};

// What a method gives for one noise: feature rows (empty if it works on positions only) and/or
// world poses (empty if it works on features only and the scene is scored on features).
struct Estimate {
  std::vector<float> features;
  WorldPoses world;
  bool rotations = true;  // score the rotations (false for position filters, which keep the input's)
  std::string setting;    // the parameters used, for tuned baselines
};

struct Method {
  std::string name, kind, latency, file, hash;
  enum class Sg { kNone, kFilter, kSame } sg = Sg::kFilter;  // mae_sg: not measured, of the filtered estimate, = mae
  bool histogram = false;                                     // per-pose MAE histogram
  std::function<Estimate(const Scene&, const SceneNoise&)> run;
};

// A result entry for the method (its name, kind, file, hash and latency; no cells yet).
MethodResult result_of(const Method& m);

// Decodes feature rows with the scene's transforms.
WorldPoses decode_rows(const Scene& s, const std::vector<float>& features);

// Runs `m` on every noise of `s` and scores it: MAE (and mae_sg, the histogram) when the estimate
// has features, the position figures when the scene has world poses. `seen`, when set, is called
// with each noise's estimate (the paper protocol draws its example poses from it).
std::map<std::string, Cell> evaluate_method(const Method& m, const Scene& s,
                                            const std::function<void(const SceneNoise&, const Estimate&)>& seen = {});

// A model loaded once for every protocol.
struct LoadedModel {
  std::string path, hash, label;  // label: "trained on <input>" (or the path)
  std::shared_ptr<const Denoiser> den;
};
// `precision`: the network's weights for every row (WeightUse::kEverywhere; fp32 as trained).
LoadedModel load_evaluated_model(const std::string& path, WeightPrecision precision = WeightPrecision::kFp32);

// The model on every noise row of the scene: per run (a sequence in time order, with its
// occlusion masks) for windowed and residual models, all rows at once for the paper's. out: rows x 112.
void run_model_per_run(const Denoiser& den, const Scene& s, const SceneNoise& n, std::vector<float>& out);

// The formulation's bone projection (Formulation::project_bones) on a model's estimate rows of a
// scene, run by run, as Denoiser::denoise applies it: the lengths from the input rows' observed
// bones (features times the row's scale: metres), fixed: nothing but the waist, or
// (keep_observed) the joints the input observed.
void project_model_rows(const Scene& s, const SceneNoise& n, std::vector<float>& rows, bool keep_observed);
// The model's own filter (Formulation::filter) on its estimate rows of a scene, as a stream runs
// it: Savitzky-Golay on the features, causal; or One Euro on the decoded world positions of every
// joint (the waist too) at the scene's rate, e.world then holding them and the position features
// re-encoded from them with each row's transform (so the MAE and the millimetres score one
// estimate). Kind none: nothing.
void apply_model_filter(const Scene& s, const FilterSettings& filter, Estimate& e);
// A position filter with the projection after it, on its world poses (lengths from the decoded
// input's observed bones): "<name>+bones)" for a name ending in ")".
Method with_projected_bones(Method m);

// The model, and the same model used only on the occluded joints (its estimate for those joints
// and the rotations the occlusion encoding reset, the input elsewhere). The two share one network
// pass per scene and noise.
std::vector<Method> model_methods(const LoadedModel& model, const std::string& latency);
// The input itself.
Method input_method(Method::Sg sg, bool histogram);
// A position filter on the decoded input, occluded joints invalid.
Method filter_method(const std::string& name, const std::string& latency,
                     std::function<PointSequence(const PointSequence&, const Scene&, const SceneNoise&, std::string*)> filter);

// The model's estimate where `mask` says occluded, `input` elsewhere (feature rows).
void blend_occluded(std::vector<float>& input, const std::vector<float>& pred, const std::vector<std::uint16_t>& mask);

// Baseline settings tuned on training subjects, by noise name.
struct TunedFilters {
  std::map<std::string, OneEuroParams> one_euro;
  std::map<std::string, KinectSmoothingParams> holt;
};
// Grid searches of One Euro (min cutoff x beta) and of the Kinect Holt filter (smoothing x
// correction x prediction x radii), both after hold-last, on every noise of `tune` (a scene of
// training-subject rows, never test rows), minimising the MPJPE over all joints.
TunedFilters tune_filters(const Scene& tune);
// The first grid's best One Euro setting on one noise (the paper protocol's "One Euro tuned").
OneEuroParams tune_one_euro(const Scene& tune, const SceneNoise& noise);
// The baselines with training-tuned settings: One Euro and Kinect Holt (after hold-last) with the
// settings tuned for noise `tuned_for`, or for each scene noise's own name when it is empty; each
// cell's `setting` names the parameters used. Then the same two with_projected_bones.
std::vector<Method> tuned_baselines(const TunedFilters& tuned, const std::string& tuned_for);
std::string one_euro_text(const OneEuroParams& p);
std::string holt_text(const KinectSmoothingParams& p);

}  // namespace posemend
