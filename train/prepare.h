// `posemend prepare`: the CMU set read, resampled, encoded and corrupted once, into one HDF5
// file that training and evaluation read. Layout (readable with h5py or h5dump):
//
//   /features/clean, /features/occlusions, /features/displacements, /features/both
//                               N x 112 float32, the same row order in all four
//   /rows/sequence              N int32: index into /sequences/*
//   /rows/frame                 N int32: frame within its sequence (time order)
//   /rows/subject               N int32: the CMU subject number (-1 if its folder is not a number)
//   /rows/scale_m               N float64: mu, the bone-length scale of the row
//   /rows/waist_position_m      N x 3 float64, /rows/waist_rotation N x 4 (x, y, z, w),
//   /rows/waist_residual        N x 4: what decoding needs (mocap/pipeline.h FrameTransform)
//   /rows/occluded              N uint16: occlusion mask of the occlusions variant (bit i =
//                               feature joint i); /rows/occluded_both for the both variant
//   /splits/subject             N uint8: 1 = test row (held-out subjects), 0 = training
//   /splits/random_frames       N uint8: the paper's random split of individual frames
//   /sequences/name, /sequences/subject, /sequences/amc_hash, /sequences/asf_hash  strings
//   /sequences/start, /sequences/length                       int64
//   /sequences/scale_m          float64: the scale of the sequence's first row
//   With noise.model = "sensor" (off by default):
//   /features/sensor            N x 112 float32: each whole sequence corrupted in world space by
//                               the sensor model (mocap/sensor_noise.h), encoded with the clean
//                               sequence's frame transforms (its waist and scale)
//   /rows/occluded_sensor       N uint16: its occlusion mask
//   With any augmentation on (off by default): augmented copies of the training-split trials are
//   extra sequences after the originals (never test rows in either split; the originals keep
//   their row indices, so their paper-noise rows are unchanged), and
//   /sequences/augmentation     strings: "" for an original, else what was done
//                               ("mirror speed=1.13 bones=0.1 of 02_01")
//   /sequences/source           int64: the original sequence's index (itself for an original)
//   attributes on /: format ("posemend-prepared"), format_version, feature_layout_version,
//   joint_names, fps, alignment, scale_mode, noise (JSON), seed, default_split, config (JSON),
//   mae_occlusions, mae_displacements, mae_both, trials_skipped; with the sensor noise also
//   sensor_noise (the parameters, JSON) and mae_sensor; with augmentation, augment (JSON)
#pragma once

#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"
#include "mocap/noise.h"
#include "mocap/pipeline.h"
#include "mocap/sensor_noise.h"
#include "train/dataset.h"

namespace posemend {

inline constexpr int kPreparedFormatVersion = 1;

// The noise defaults are calibrated so that the mean absolute error between clean and corrupted
// features over the shared CMU set (30 Hz) matches the paper's "Corrupt" row (Table 2:
// occlusions 0.0618, displacements 0.0127, both 0.0724) within 10%; `posemend prepare` prints
// the three figures. Occlusions keep the paper's 1..6 joints per occluded pose but occlude 53.5%
// of poses (with the Kinect study's 16% the error would be 0.0185, a third of the paper's); every
// joint is displaced, by N(0, 0.0371^2) in normalised units (~9 mm at a 0.25 m bone scale).
inline NoiseParams calibrated_noise() {
  NoiseParams p;
  p.occlusion_prob = 0.535;
  p.occluded_min = 1;
  p.occluded_max = 6;
  p.displacement_prob = 1.0;
  p.sigma = 0.0371;
  p.sigma_rot_rad = 0.0;
  return p;
}

// Augmentation of the training trials (each off by default).
struct AugmentConfig {
  bool mirror = false;          // left/right mirror (mocap/augment.h)
  double bone_scale = 0;        // bone lengths scaled by factors uniform in [1 - x, 1 + x]; 0 = off
  double speed_min = 1, speed_max = 1;  // playback speed uniform in [min, max]; 1, 1 = off
  int copies = 1;               // augmented copies per training trial (when any is on)
  // The copies' rotations derived from their positions (mocap/retarget.h rotations_from_positions),
  // as a position-only sensor (Kinect, MSR, a joints CSV) reports them: the clean copy's from its
  // clean positions, its sensor variant's from its noisy ones (the waist keeps the clean frame).
  bool position_rotations = false;
  bool any() const { return mirror || bone_scale > 0 || speed_min != 1 || speed_max != 1 || position_rotations; }
};

// noise.model: the paper's variants only, or also /features/sensor from the sensor noise model.
enum class NoiseModel { kPaper, kSensor };
inline constexpr EnumNames<NoiseModel, 2> kNoiseModelNames{"noise model", {"paper", "sensor"}};
// split.mode: the file's default split, spelled as prepare configs always have (random-frames;
// the file itself names it kDataSplitNames' way, random_frames).
inline constexpr EnumNames<DataSplit, 2> kSplitModeNames{"split mode", {"subject", "random-frames"}};

struct PrepareConfig {
  double fps = 30;
  PipelineSettings pipeline;
  NoiseParams noise = calibrated_noise();
  std::uint64_t seed = 20240311;
  NoiseModel noise_model = NoiseModel::kPaper;
  std::string sensor_file;            // the sensor parameters' file, as resolved
  SensorNoiseParams sensor;           // read from sensor_file when noise_model is kSensor
  AugmentConfig augment;
  DataSplit split_mode = DataSplit::kSubject;
  std::vector<std::string> test_subjects{"16", "127"};
  double random_test_fraction = 0.1;
  std::string mapping;  // empty: configs/skeletons/cmu_asf.tsv
  nlohmann::json resolved;  // the config with every default filled in

  // Reads a config (null: all defaults). Unknown keys and bad values throw InputError with the
  // JSON path. `reference`, when given, collects every key with its default and description.
  static PrepareConfig from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference = nullptr);
};

struct PrepareSummary {
  int trials = 0, skipped = 0;
  long source_frames = 0, rows = 0, test_rows = 0;
  double mae_occlusions = 0, mae_displacements = 0, mae_both = 0, mae_sensor = 0;
  long augmented_sequences = 0, augmented_rows = 0;
  double seconds = 0;
  std::vector<std::string> warnings;
};

// Reads every trial under `cmu_dir`, writes `out_path` (through a temporary file renamed into
// place). `mapping_dir` is configs/skeletons. Progress goes to stderr when `progress`.
PrepareSummary prepare_dataset(const std::string& cmu_dir, const std::string& out_path, const PrepareConfig& config,
                               const std::string& mapping_dir, bool progress);

// Mean absolute difference over all values.
double mean_absolute_error(const std::vector<float>& a, const std::vector<float>& b);

// FNV-1a 64-bit of a file's bytes as 16 hex digits (a content fingerprint, not cryptographic).
std::string file_hash(const std::string& path);

}  // namespace posemend
