#include "train/eval_kinect.h"

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "mocap/msr.h"
#include "mocap/noise.h"
#include "train/prepare.h"

namespace posemend {

namespace {


bool tracked(const PoseSequence& q, int f) {
  for (int j = 0; j < kJointCount; ++j)
    if (q.confidence[PoseSequence::at(f, j)] <= 0) return false;
  return true;
}

PoseSequence frames_of(const PoseSequence& q, int begin, int end) {
  PoseSequence run;
  run.name = q.name;
  run.fps = q.fps;
  run.resize(end - begin);
  const auto b = static_cast<std::ptrdiff_t>(PoseSequence::at(begin, 0)), e = static_cast<std::ptrdiff_t>(PoseSequence::at(end, 0));
  std::copy(q.position_m.begin() + b, q.position_m.begin() + e, run.position_m.begin());
  std::copy(q.rotation.begin() + b, q.rotation.begin() + e, run.rotation.begin());
  std::copy(q.confidence.begin() + b, q.confidence.begin() + e, run.confidence.begin());
  return run;
}

// Appends one method's cells to its entry of res.methods (matched by kind, and file or name),
// appending the entry when there is none.
std::map<std::string, Cell>& entry_for(const Method& m, EvalResult& res, std::map<std::string, Cell> MethodResult::*cells) {
  for (MethodResult& r : res.methods)
    if (r.kind == m.kind && (m.kind == "model" || m.kind == "model-occluded-only" ? r.file == m.file : r.name == m.name)) return r.*cells;
  res.methods.push_back(result_of(m));
  return res.methods.back().*cells;
}

std::vector<Method> model_and_input_methods(const std::vector<LoadedModel>& models) {
  std::vector<Method> ms;
  for (const LoadedModel& lm : models)
    for (Method& m : model_methods(lm, "")) {
      m.histogram = false;
      ms.push_back(std::move(m));
    }
  ms.push_back(input_method(Method::Sg::kSame, false));
  return ms;
}

}  // namespace

std::vector<PoseSequence> msr_tracked_runs(const std::string& dir, const std::string& mapping_path, int min_frames,
                                           const std::vector<int>& subjects) {
  const MsrMapping mapping = read_msr_mapping(mapping_path);
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string path = e.path().string();
    if (is_msr_file_name(path) &&
        (subjects.empty() || std::find(subjects.begin(), subjects.end(), msr_subject_of(path)) != subjects.end()))
      files.push_back(path);
  }
  if (files.empty())
    throw InputError({dir}, std::string("no MSR Action3D file (*_skeleton3D.txt)") + (subjects.empty() ? "" : " of the subjects asked for"));
  std::sort(files.begin(), files.end());
  std::vector<PoseSequence> runs;
  for (const std::string& file : files) {
    const PoseSequence& q = read_msr(file, mapping).sequence;
    for (int f = 0; f < q.frames;) {
      if (!tracked(q, f)) {
        ++f;
        continue;
      }
      int e = f;
      while (e < q.frames && tracked(q, e)) ++e;
      if (e - f >= min_frames) runs.push_back(frames_of(q, f, e));
      f = e;
    }
  }
  return runs;
}

void kinect_paper_protocol(const std::vector<PoseSequence>& runs, const std::vector<LoadedModel>& models, const EvalConfig& config,
                           EvalResult& res) {
  // Real Kinect v1 frames in which every joint is tracked, corrupted with the same noise model on
  // the features, denoised; MAE over the features (rotations derived from positions, as for any
  // position-only sensor). The paper's settings: full waist alignment, first-frame scale per run.
  Scene s;
  s.sg_window = config.sg_window;
  s.sg_order = config.sg_order;
  const PipelineSettings settings;
  for (const PoseSequence& run : runs) {
    const EncodedSequence enc = encode_sequence(run, settings);
    const std::size_t b = s.clean.size() / kFeatureCount;
    s.clean.insert(s.clean.end(), enc.features.begin(), enc.features.end());
    s.tf.insert(s.tf.end(), enc.transforms.begin(), enc.transforms.end());
    s.runs.emplace_back(b, s.clean.size() / kFeatureCount);
  }
  res.kinect_rows = static_cast<long>(s.rows());
  res.kinect_runs = static_cast<int>(s.runs.size());
  const NoiseParams noise = calibrated_noise();
  for (int k = 0; k < 3; ++k) {
    SceneNoise n;
    n.name = kPaperNoises[k];
    n.x.resize(s.clean.size());
    std::vector<RowCorruption> masks(s.rows());
    corrupt_rows(s.clean, n.x, 0, noise, k == 0 ? NoiseVariant::kBoth : k == 1 ? NoiseVariant::kOcclusions : NoiseVariant::kDisplacements,
                 config.seed, masks);
    for (const RowCorruption& m : masks) n.mask.push_back(m.occluded);
    s.noises.push_back(std::move(n));
  }
  for (const Method& m : model_and_input_methods(models)) entry_for(m, res, &MethodResult::kinect_cells) = evaluate_method(m, s);
}

// The honest analog. Each run's hidden joints get what a Kinect reports for an untracked joint
// (confidence 0, position 0, identity rotation), the sequence is encoded as a recording would be
// (the scale from the bones still tracked), and the reference is the sensor's own tracked values,
// encoded with the same per-frame transform so that features and world poses agree.
void kinect_honest_protocol(const std::vector<PoseSequence>& runs, const std::vector<LoadedModel>& models, const TunedFilters& tuned,
                            const std::string& baseline_noise, const PipelineSettings& settings, const EvalConfig& config,
                            EvalResult& res) {
  Scene s;
  s.sg_window = config.sg_window;
  s.sg_order = config.sg_order;
  s.fps = runs.empty() ? 15.0 : runs.front().fps;
  SceneNoise n;
  n.name = "hidden";
  res.kinect_hidden_joints = 0;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const PoseSequence& run = runs[r];
    const std::vector<std::uint16_t> hide = config.kinect_hide(run.frames, run.fps, r);
    PoseSequence hidden = run;
    for (int f = 0; f < run.frames; ++f)
      for (int j = 1; j < kJointCount; ++j)
        if (hide[static_cast<std::size_t>(f)] & (1u << (j - 1))) {
          hidden.confidence[PoseSequence::at(f, j)] = 0;
          hidden.position_m[PoseSequence::at(f, j)] = Vec3::Zero();
          hidden.rotation[PoseSequence::at(f, j)] = Quat::Identity();
        }
    const EncodedSequence enc = encode_sequence(hidden, settings);
    const std::size_t b = s.rows();
    s.tf.insert(s.tf.end(), enc.transforms.begin(), enc.transforms.end());
    n.x.insert(n.x.end(), enc.features.begin(), enc.features.end());
    n.mask.insert(n.mask.end(), enc.occluded.begin(), enc.occluded.end());
    std::vector<float> clean(static_cast<std::size_t>(run.frames) * kFeatureCount);
    for (int f = 0; f < run.frames; ++f) {
      const std::size_t i = PoseSequence::at(f, 0);
      FrameTransform unused;
      encode_frame(&run.position_m[i], &run.rotation[i], &run.confidence[i], enc.transforms[static_cast<std::size_t>(f)].scale_m,
                   settings.alignment, clean.data() + static_cast<std::size_t>(f) * kFeatureCount, &unused);
    }
    s.clean.insert(s.clean.end(), clean.begin(), clean.end());
    s.runs.emplace_back(b, s.rows());
  }
  for (std::uint16_t m : n.mask) res.kinect_hidden_joints += __builtin_popcount(m);
  res.kinect_rows = static_cast<long>(s.rows());
  res.kinect_runs = static_cast<int>(s.runs.size());
  res.kinect_hide_source = config.kinect_hide_source;
  s.clean_w = decode_rows(s, s.clean);
  n.w = decode_rows(s, n.x);
  s.noises.push_back(std::move(n));
  std::vector<Method> methods = model_and_input_methods(models);
  using P = const PointSequence&;
  methods.push_back(filter_method("hold last valid", "0", [](P p, const Scene&, const SceneNoise&, std::string*) { return hold_last(p); }));
  methods.push_back(
      filter_method("hold last bone", "0", [](P p, const Scene&, const SceneNoise&, std::string*) { return hold_last_bone(p, kinect17_parents()); }));
  methods.push_back(filter_method("linear interpolation (offline)", "offline",
                                  [](P p, const Scene&, const SceneNoise&, std::string*) { return interpolate_gaps(p); }));
  for (Method& m : tuned_baselines(tuned, baseline_noise)) methods.push_back(std::move(m));
  for (const Method& m : methods) entry_for(m, res, &MethodResult::kinect_hidden_cells) = evaluate_method(m, s);
}

}  // namespace posemend
