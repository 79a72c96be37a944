// The one writer of the prepared HDF5 layout (train/prepare.h states it; README "The prepared
// file"). `posemend prepare` fills every part; the tests' synthetic files (tests/support/
// synthetic_prepared.h) write through this same function, so a layout change reaches both.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mocap/pipeline.h"

namespace posemend {

// What the file holds, N rows and S sequences. Row arrays are in one row order. The parts marked
// optional are written only when non-empty (the readers accept a file without them: the decoding
// transforms and the sequences' provenance came after the first layout).
struct PreparedArrays {
  // /features/*: N x 112 float32 each.
  std::vector<float> clean, occlusions, displacements, both;
  std::vector<float> sensor;                            // optional: the sensor variant
  // /rows/*
  std::vector<std::int32_t> row_sequence, row_frame, row_subject;  // N each
  std::vector<double> row_scale_m;                      // optional, N
  std::vector<double> waist_position_m;                 // optional, N x 3
  std::vector<double> waist_rotation, waist_residual;   // optional, N x 4 (x, y, z, w)
  std::vector<std::uint16_t> occluded, occluded_both;   // N each: occlusion masks
  std::vector<std::uint16_t> occluded_sensor;           // with `sensor`
  // /splits/*: N each, 1 = test row.
  std::vector<std::uint8_t> split_subject, split_random_frames;
  // /sequences/*
  std::vector<std::string> names;                       // S
  std::vector<std::int64_t> starts, lengths;            // S each
  std::vector<std::string> subjects, amc_hashes, asf_hashes;  // optional, S each
  std::vector<double> sequence_scale_m;                 // optional, S
  std::vector<std::string> augmentation;                // optional, S: "" for an original
  std::vector<std::int64_t> source;                     // with `augmentation`: the original's index

  std::size_t rows() const { return row_frame.size(); }
};

// How `prepare` made the file (attributes on /); a synthetic file has none.
struct PreparedProvenance {
  std::string noise_json, config_json;  // the resolved noise parameters and whole config
  std::int64_t seed = 0;
  double mae_occlusions = 0, mae_displacements = 0, mae_both = 0;
  std::int64_t trials_skipped = 0;
  std::string sensor_noise_json;        // with the sensor variant: its parameters, and its MAE
  double mae_sensor = 0;
  std::string augment_json;             // with augmentation: its settings
};

struct PreparedAttributes {
  double fps = 30;
  PipelineSettings pipeline;
  std::string default_split = "subject";  // "subject" or "random_frames"
  std::optional<PreparedProvenance> provenance;
};

// Writes `path` atomically (a temporary file beside it, flushed and closed with its errors
// checked, then renamed into place; removed on any failure). The arrays' sizes must agree (a
// programming error otherwise); HDF5 failures throw InputError naming the file and the object.
void write_prepared_file(const std::string& path, const PreparedArrays& arrays, const PreparedAttributes& attributes);

}  // namespace posemend
