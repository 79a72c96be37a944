// `posemend evaluate`: the paper's tables on the held-out test split of the prepared file, with
// physical-unit metrics, classic filters as baselines in the same harness, and the deployment
// protocol (noise on world joints, the whole pipeline estimating everything from the input).
#pragma once

#include <limits>
#include <map>
#include <string>
#include <vector>

#include "mocap/filters.h"
#include "mocap/noise.h"
#include "nlohmann/json.hpp"

namespace posemend {

struct EvalConfig {
  std::string split;             // "" = the data file's default
  int sg_window = 7, sg_order = 2;
  bool deployment = true;        // also run the deployment protocol
  WorldNoiseParams world_noise;  // for the deployment protocol (sigma in metres)
  std::uint64_t seed = 4242;
  int tune_sequences = 20;       // training sequences used to tune the One Euro filter
  std::string msr_dir;           // MSR Action3D folder for the Kinect analog of Tables 3 and 5 ("" = skip)
  std::string msr_mapping;       // configs/skeletons/msr_action3d.tsv
  EvalConfig() {
    world_noise.occlusion_prob = 0.535;
    world_noise.displacement_prob = 1.0;
    world_noise.sigma_m = 0.0093;  // the feature-space sigma (0.0371) at a 0.25 m bone scale
  }
};

// The figures of one method on one test noise.
struct Cell {
  double mae = std::numeric_limits<double>::quiet_NaN();          // mean absolute error over the 112 normalised features (the paper's metric)
  double mae_sg = std::numeric_limits<double>::quiet_NaN();       // the same after the centred Savitzky-Golay filter
  double mpjpe_mm = std::numeric_limits<double>::quiet_NaN();     // mean per-joint position error over the 16 non-waist joints, millimetres
  double mpjpe_occluded_mm = std::numeric_limits<double>::quiet_NaN();  // over occluded joints only
  double rotation_deg = std::numeric_limits<double>::quiet_NaN(); // mean rotation error, degrees
  double bone_mm = std::numeric_limits<double>::quiet_NaN();      // mean absolute bone-length error
  double jitter_mm = std::numeric_limits<double>::quiet_NaN();    // mean acceleration error, mm / frame^2
  std::vector<double> per_joint_mm;  // 16
  std::vector<long> mae_histogram;   // per-pose MAE counts in bins of kHistogramBin (last bin: the rest)
};

inline constexpr double kHistogramBin = 0.005;
inline constexpr int kHistogramBins = 40;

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
};

struct EvalResult {
  std::string data, data_hash, split;
  long test_rows = 0;
  int test_sequences = 0;
  long kinect_rows = 0;          // fully tracked MSR frames used
  int kinect_runs = 0;
  std::vector<MethodResult> methods;
  std::vector<ExamplePose> examples;
  nlohmann::json to_json() const;
  std::string tables() const;  // the printed report
};

EvalResult evaluate_models(const std::vector<std::string>& model_paths, const std::string& data_path, const EvalConfig& config,
                           bool progress);

}  // namespace posemend
