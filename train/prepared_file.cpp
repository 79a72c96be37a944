#include "train/prepared_file.h"

#include <cstdio>

#include "core/h5.h"
#include "core/text.h"
#include "mocap/kinect17.h"
#include "train/dataset.h"
#include "train/prepare.h"

namespace posemend {

namespace {

std::string joint_list() {
  std::string joints;
  for (int j = 1; j < kJointCount; ++j) {
    if (j > 1) joints += ',';
    joints += kJointNames[static_cast<std::size_t>(j)];
  }
  return joints;
}

// Sizes are the caller's to get right: a mismatch is a bug, not bad input.
void check_sizes(const PreparedArrays& a) {
  const std::size_t n = a.rows(), s = a.names.size();
  const auto rows_or_empty = [n](std::size_t size, std::size_t per_row) { return size == 0 || size == n * per_row; };
  const auto sequences_or_empty = [s](std::size_t size) { return size == 0 || size == s; };
  POSEMEND_CHECK(a.clean.size() == n * kFeatureCount && a.occlusions.size() == a.clean.size() &&
                     a.displacements.size() == a.clean.size() && a.both.size() == a.clean.size() &&
                     rows_or_empty(a.sensor.size(), kFeatureCount),
                 "prepared features are not N x 112 each");
  POSEMEND_CHECK(a.row_sequence.size() == n && a.row_subject.size() == n && a.occluded.size() == n && a.occluded_both.size() == n &&
                     a.split_subject.size() == n && a.split_random_frames.size() == n &&
                     a.occluded_sensor.size() == (a.sensor.empty() ? 0 : n),
                 "prepared row arrays do not have one entry per row");
  POSEMEND_CHECK(rows_or_empty(a.row_scale_m.size(), 1) && rows_or_empty(a.waist_position_m.size(), 3) &&
                     rows_or_empty(a.waist_rotation.size(), 4) && rows_or_empty(a.waist_residual.size(), 4),
                 "prepared row transforms are not N, N x 3, N x 4 and N x 4");
  POSEMEND_CHECK(a.starts.size() == s && a.lengths.size() == s && sequences_or_empty(a.subjects.size()) &&
                     sequences_or_empty(a.amc_hashes.size()) && sequences_or_empty(a.asf_hashes.size()) &&
                     sequences_or_empty(a.sequence_scale_m.size()) && sequences_or_empty(a.augmentation.size()) &&
                     a.source.size() == a.augmentation.size(),
                 "prepared sequence arrays do not have one entry per sequence");
}

void write_rows(h5::File& f, const PreparedArrays& a) {
  const hsize_t rows = a.rows();
  f.create_group("/features");
  f.write("/features/clean", a.clean, {rows, kFeatureCount}, true);
  f.write("/features/occlusions", a.occlusions, {rows, kFeatureCount}, true);
  f.write("/features/displacements", a.displacements, {rows, kFeatureCount}, true);
  f.write("/features/both", a.both, {rows, kFeatureCount}, true);
  if (!a.sensor.empty()) f.write("/features/sensor", a.sensor, {rows, kFeatureCount}, true);
  f.create_group("/rows");
  f.write("/rows/sequence", a.row_sequence, {rows});
  f.write("/rows/frame", a.row_frame, {rows});
  f.write("/rows/subject", a.row_subject, {rows});
  if (!a.row_scale_m.empty()) f.write("/rows/scale_m", a.row_scale_m, {rows});
  if (!a.waist_position_m.empty()) f.write("/rows/waist_position_m", a.waist_position_m, {rows, 3});
  if (!a.waist_rotation.empty()) f.write("/rows/waist_rotation", a.waist_rotation, {rows, 4});
  if (!a.waist_residual.empty()) f.write("/rows/waist_residual", a.waist_residual, {rows, 4});
  f.write("/rows/occluded", a.occluded, {rows});
  f.write("/rows/occluded_both", a.occluded_both, {rows});
  if (!a.sensor.empty()) f.write("/rows/occluded_sensor", a.occluded_sensor, {rows});
  f.create_group("/splits");
  f.write("/splits/subject", a.split_subject, {rows});
  f.write("/splits/random_frames", a.split_random_frames, {rows});
}

void write_sequences(h5::File& f, const PreparedArrays& a) {
  const hsize_t s = a.names.size();
  f.create_group("/sequences");
  f.write_strings("/sequences/name", a.names);
  if (!a.subjects.empty()) f.write_strings("/sequences/subject", a.subjects);
  if (!a.amc_hashes.empty()) f.write_strings("/sequences/amc_hash", a.amc_hashes);
  if (!a.asf_hashes.empty()) f.write_strings("/sequences/asf_hash", a.asf_hashes);
  f.write("/sequences/start", a.starts, {s});
  f.write("/sequences/length", a.lengths, {s});
  if (!a.sequence_scale_m.empty()) f.write("/sequences/scale_m", a.sequence_scale_m, {s});
  if (!a.augmentation.empty()) {
    f.write_strings("/sequences/augmentation", a.augmentation);
    f.write("/sequences/source", a.source, {s});
  }
}

void write_attributes(h5::File& f, const PreparedAttributes& t) {
  f.set_attribute("/", "format", std::string("posemend-prepared"));
  f.set_attribute("/", "format_version", static_cast<std::int64_t>(kPreparedFormatVersion));
  f.set_attribute("/", "feature_layout_version", static_cast<std::int64_t>(kFeatureLayoutVersion));
  f.set_attribute("/", "joint_names", joint_list());
  f.set_attribute("/", "fps", t.fps);
  f.set_attribute("/", "alignment", std::string(kWaistAlignmentNames.name(t.pipeline.alignment)));
  f.set_attribute("/", "scale_mode", std::string(kScaleModeNames.name(t.pipeline.scale)));
  // The order prepare has always written them in, so that its files keep their bytes.
  const PreparedProvenance* p = t.provenance ? &*t.provenance : nullptr;
  if (p != nullptr) {
    f.set_attribute("/", "noise", p->noise_json);
    f.set_attribute("/", "seed", p->seed);
  }
  f.set_attribute("/", "default_split", t.default_split);
  if (p == nullptr) return;
  f.set_attribute("/", "config", p->config_json);
  f.set_attribute("/", "mae_occlusions", p->mae_occlusions);
  f.set_attribute("/", "mae_displacements", p->mae_displacements);
  f.set_attribute("/", "mae_both", p->mae_both);
  f.set_attribute("/", "trials_skipped", p->trials_skipped);
  if (!p->sensor_noise_json.empty()) {
    f.set_attribute("/", "sensor_noise", p->sensor_noise_json);
    f.set_attribute("/", "mae_sensor", p->mae_sensor);
  }
  if (!p->augment_json.empty()) f.set_attribute("/", "augment", p->augment_json);
}

}  // namespace

void write_prepared_file(const std::string& path, const PreparedArrays& arrays, const PreparedAttributes& attributes) {
  check_sizes(arrays);
  POSEMEND_CHECK(kDataSplitNames.find(attributes.default_split).has_value(), "the default split is subject or random_frames");
  const std::string tmp = temporary_path_for(path);
  try {
    h5::File f = h5::File::create(tmp);
    write_rows(f, arrays);
    write_sequences(f, arrays);
    write_attributes(f, attributes);
    f.close();  // checked: a failed flush must not be renamed into place
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  commit_temporary_file(tmp, path);
}

}  // namespace posemend
