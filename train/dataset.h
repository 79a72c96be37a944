// The prepared training file (train/prepare.h) as training reads it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "mocap/pipeline.h"

namespace posemend {

// A prepared file's train/test splits: its /splits/ datasets and its default_split attribute,
// by these names (data.split of a train config, evaluate's --split).
enum class DataSplit { kSubject, kRandomFrames };
inline constexpr EnumNames<DataSplit, 2> kDataSplitNames{"split", {"subject", "random_frames"}};

struct TrainingData {
  std::string path, hash;               // hash: FNV-1a 64 of the file
  long rows = 0;
  double fps = 0;
  PipelineSettings pipeline;            // the settings the features were made with
  std::vector<float> clean;             // rows x 112
  std::vector<float> occlusions, displacements, both;  // rows x 112 each, loaded on request
  std::vector<float> sensor;            // rows x 112: /features/sensor (prepare's sensor noise), on request
  std::vector<std::int32_t> sequence, subject;         // per row
  // Occlusion masks (bit i: feature joint i) per row of each loaded variant; displacements have
  // none (zeros). Loaded with their variant, when the file has them.
  std::vector<std::uint16_t> occluded_occlusions, occluded_both, occluded_sensor, no_occlusion;
  // Per sequence: its first row and its rows (a sequence's rows are contiguous, in time order; checked).
  std::vector<long> sequence_first, sequence_rows;
  std::vector<std::uint8_t> test;       // per row: 1 = test row of the chosen split
  std::vector<std::string> sequence_names;
  std::string split;                    // the chosen split's name in kDataSplitNames

  const float* row(const std::vector<float>& v, long r) const { return v.data() + static_cast<std::size_t>(r) * 112; }
  // The occlusion masks of a loaded variant's features (no_occlusion for displacements); throws
  // InputError when the file has none for it.
  const std::vector<std::uint16_t>& masks_of(const std::vector<float>& variant) const;
};

// Reads the file. `variants` lists the corrupted variants to load ("occlusions",
// "displacements", "both", "sensor": the last only in files prepared with noise.model "sensor"); `split` is
// the test split (none: the file's default_split).
// Throws InputError naming the file and the object for a missing or malformed part.
TrainingData read_training_data(const std::string& path, const std::vector<std::string>& variants, std::optional<DataSplit> split);

}  // namespace posemend
