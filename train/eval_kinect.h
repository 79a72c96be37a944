// The Kinect analogs of `posemend evaluate` (train/evaluate.h): on the fully tracked runs of real
// MSR Action3D recordings, (a) the paper's Tables 3 and 5 (the paper's noise model on the
// features) and (b) the honest analog (tracked joints hidden with the sensor's occlusion process,
// the recovery scored against the sensor's own values).
#pragma once

#include <string>
#include <vector>

#include "mocap/kinect17.h"
#include "mocap/pipeline.h"
#include "train/eval_methods.h"
#include "train/evaluate.h"

namespace posemend {

// The runs of consecutive frames in which every joint is tracked, at least `min_frames` long, of
// every MSR Action3D file in `dir` (in file-name order); with `subjects` not empty, of the files of
// those subjects only (msr_subject_of). Throws InputError naming `dir` when no file is left.
std::vector<PoseSequence> msr_tracked_runs(const std::string& dir, const std::string& mapping_path, int min_frames,
                                           const std::vector<int>& subjects = {});

// (a): fills res.kinect_rows, kinect_runs and the kinect_cells of the models' and the input's
// entries of res.methods.
void kinect_paper_protocol(const std::vector<PoseSequence>& runs, const std::vector<LoadedModel>& models, const EvalConfig& config,
                           EvalResult& res);

// (b): hides joints with config.kinect_hide (required) and scores the models, the input and the
// baselines; `baseline_noise` names the noise whose training-tuned One Euro and Holt settings are
// used. Fills res.kinect_hidden_joints and the kinect_hidden_cells (methods missing from
// res.methods are appended).
void kinect_honest_protocol(const std::vector<PoseSequence>& runs, const std::vector<LoadedModel>& models, const TunedFilters& tuned,
                            const std::string& baseline_noise, const PipelineSettings& settings, const EvalConfig& config,
                            EvalResult& res);

}  // namespace posemend
