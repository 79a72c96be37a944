// `posemend evaluate`: the paper's tables on the held-out test split of the prepared file, with
// physical-unit metrics, classic filters as baselines in the same harness, the deployment
// protocol (noise on world joints, the whole pipeline estimating everything from the input), the
// honest protocol and the Kinect analogs. One function per protocol (evaluate.cpp,
// eval_kinect.cpp), one method-evaluation routine (eval_methods.h), one scorer (eval_metrics.h).
//
// Protocols:
//  - the paper's (Tables 2 and 4): the test split's rows, whole sequences in time order, under
//    the file's paper noises (both, occlusions, displacements);
//  - the honest one, reported beside it: every noise variant in the file, including `sensor`
//    (the sensor noise, mocap/sensor_noise.h) when the file has /features/sensor and
//    /rows/occluded_sensor; MPJPE on visible and on occluded joints separately and the gap
//    length at which the error on occluded joints doubles (eval_metrics.h defines it), for every
//    method and noise; the One Euro and Kinect Holt filters tuned per noise on training-split
//    sequences (never test rows). It is honest only on a subject split whose test subjects are
//    not all locomotion (configs/prepare_sensor.json: test subjects 16, 127, 49 and 17);
//  - the deployment protocol: noise on world joints, the pipeline estimating scale and waist;
//  - the Kinect analog of Tables 3 and 5: fully tracked MSR Action3D runs with the paper's noise;
//  - the honest Kinect analog: the same runs with tracked joints hidden by the sensor noise's
//    occlusion process (EvalConfig::kinect_hide), each method's recovery of the hidden joints
//    scored against the sensor's own values, and the visible joints' drift (output vs input).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "infer/denoiser.h"
#include "mocap/filters.h"
#include "mocap/savgol.h"
#include "mocap/noise.h"
#include "mocap/sensor_noise.h"
#include "nlohmann/json.hpp"
#include "train/dataset.h"
#include "train/eval_metrics.h"

namespace posemend {

struct EvalConfig {
  std::optional<DataSplit> split;  // none: the data file's default
  int sg_window = kDefaultSavgolWindow, sg_order = kDefaultSavgolOrder;
  bool deployment = true;        // also run the deployment protocol
  WorldNoiseParams world_noise;  // for the deployment protocol (sigma in metres)
  // When set, the deployment protocol also corrupts the clean test sequences with the sensor
  // noise (corrupt_sequence_sensor: persistent, coupled occlusions, correlated jitter) as a fourth
  // test noise, "sensor".
  std::optional<SensorNoiseParams> deployment_sensor;
  std::uint64_t seed = 4242;
  int tune_sequences = 20;       // training sequences used to tune the One Euro filter
  std::string msr_dir;           // MSR Action3D folder for the Kinect analog of Tables 3 and 5 ("" = skip)
  std::string msr_mapping;       // configs/skeletons/msr_action3d.tsv
  // MSR subjects used by the Kinect analogs (msr_subject_of); empty: all. Lets a choice be made
  // on some subjects (e.g. 1-5) and the figures read on the others (6-10).
  std::vector<int> msr_subjects;
  // The honest Kinect analog's hiding masks: one per frame of a run of `frames` frames at `fps`
  // (bit i = feature joint i), keyed on the run's index. Empty: the honest Kinect analog is skipped.
  // The command binds it to sample_occlusion_masks with the fitted sensor noise parameters.
  std::function<std::vector<std::uint16_t>(int frames, double fps, std::uint64_t run_key)> kinect_hide;
  std::string kinect_hide_source;  // what the masks come from (reported)
  // The models' network weights (`evaluate --precision`): fp32, or a reduced copy (fp16, bf16,
  // int8) for every row, to measure what a deployment precision costs.
  WeightPrecision precision = WeightPrecision::kFp32;
  EvalConfig() {
    world_noise.occlusion_prob = 0.535;
    world_noise.displacement_prob = 1.0;
    world_noise.sigma_m = 0.0093;  // the feature-space sigma (0.0371) at a 0.25 m bone scale
  }
};

// One test pose drawn three times (the paper's Figures 14-15): world positions of 17 joints.
struct ExamplePose {
  std::string sequence, model, noise;
  int frame = 0;
  std::vector<double> clean, corrupt, predicted;  // 17 x 3 each, metres
  std::uint16_t occluded = 0;
};

struct MethodResult {
  std::string name;          // model label or baseline name
  std::string kind;          // "model", "input" or "baseline"
  std::string file, hash;    // models only
  std::string latency;       // frames of delay ("0", "3", "offline")
  std::map<std::string, Cell> cells;              // by test noise: both, occlusions, displacements
  std::map<std::string, Cell> deployment_cells;   // the deployment protocol
  std::map<std::string, Cell> kinect_cells;       // real Kinect frames (MSR Action3D) + the noise model
  std::map<std::string, Cell> kinect_hidden_cells; // the honest Kinect analog ("hidden"): mpjpe_occluded_mm on the hidden
                                                   // joints, mpjpe_visible_mm = the visible joints' drift from the input
};

// One fold of a leave-subjects-out evaluation: a prepared file with its own held-out subjects and
// the model trained on its training split.
struct FoldInfo {
  std::string data, data_hash, model;
  std::vector<int> test_subjects;
  long test_rows = 0;
};

struct EvalResult {
  std::string data, data_hash, split;
  long test_rows = 0;
  int test_sequences = 0;
  std::vector<std::string> noises;  // test noises present: both, occlusions, displacements[, sensor]
  std::vector<int> test_subjects;   // subjects of the test rows, ascending
  long kinect_rows = 0;          // fully tracked MSR frames used
  int kinect_runs = 0;
  long kinect_hidden_joints = 0;   // (joint, frame) pairs hidden in the honest Kinect analog
  std::vector<int> kinect_subjects;  // the MSR subjects used (EvalConfig::msr_subjects); empty: all
  std::string kinect_hide_source;
  std::vector<MethodResult> methods;
  std::vector<ExamplePose> examples;
  std::vector<FoldInfo> folds;  // leave-subjects-out only: the pooled folds
  nlohmann::json to_json() const;
  std::string tables() const;  // the printed report
};

EvalResult evaluate_models(const std::vector<std::string>& model_paths, const std::string& data_path, const EvalConfig& config,
                           bool progress);

// Leave-subjects-out: evaluate_models on each (data file, model) pair, each file prepared with its
// own held-out subjects (e.g. every subject tested once over the folds), and every figure pooled
// over the folds as if measured on all their test rows at once (pool_cells: means weighted by
// their sample counts; the doubling length from the pooled gap curve). Methods are matched by
// position and kind (the folds must evaluate the same methods on the same noises; a name that
// differs between folds, such as a tuned setting, gets " (per fold)"); the Kinect analogs, which
// do not depend on the data file, are pooled over the folds' models. Throws InputError naming the
// fold that differs.
EvalResult evaluate_folds(const std::vector<std::pair<std::string, std::string>>& data_and_model, const EvalConfig& config,
                          bool progress);

}  // namespace posemend
