#include "train/dataset.h"

#include <cmath>

#include "core/error.h"
#include "core/h5.h"
#include "core/text.h"
#include "mocap/kinect17.h"
#include "train/prepare.h"

namespace posemend {

namespace {

// The per-row datasets evaluation decodes with, when the file has them (prepare writes them all):
// one entry (or 3 or 4 values) per row, finite, and a scale > 0 (a scale of 0 made every decoded
// error 0.0 mm). Throws InputError naming the file, the dataset and the row.
void validate_row_transforms(const h5::File& f, const std::string& path, long rows) {
  struct Part {
    const char* name;
    std::size_t per_row;
    bool positive;
  };
  for (const Part& p : {Part{"/rows/scale_m", 1, true}, Part{"/rows/waist_position_m", 3, false}, Part{"/rows/waist_rotation", 4, false},
                        Part{"/rows/waist_residual", 4, false}}) {
    if (!f.exists(p.name)) continue;
    const std::vector<double> x = f.read_double(p.name);
    if (x.size() != static_cast<std::size_t>(rows) * p.per_row)
      throw InputError({path, 0, 0}, std::string("object '") + p.name + "': " + std::to_string(x.size()) + " values, expected " +
                                         std::to_string(p.per_row) + " per row for " + std::to_string(rows) + " rows");
    for (std::size_t i = 0; i < x.size(); ++i)
      if (!std::isfinite(x[i]) || (p.positive && !(x[i] > 0)))
        throw InputError({path, 0, 0}, std::string("object '") + p.name + "': row " + std::to_string(i / p.per_row) + " is " +
                                           strprintf("%g", x[i]) + (p.positive ? ", expected a finite number > 0" : ", expected a finite number"));
  }
  for (const char* name : {"/rows/occluded", "/rows/occluded_both"}) {
    if (!f.exists(name)) continue;
    const std::size_t n = f.read_uint16(name).size();
    if (n != static_cast<std::size_t>(rows))
      throw InputError({path, 0, 0}, std::string("object '") + name + "': " + std::to_string(n) + " values, expected one per row (" +
                                         std::to_string(rows) + ")");
  }
}

// The pipeline attributes the model file repeats (infer/model_file.h checks the same ranges).
void validate_pipeline_attributes(const TrainingData& d) {
  if (!std::isfinite(d.fps) || d.fps < 1e-3 || d.fps > 10000)
    throw InputError({d.path, 0, 0}, "attribute 'fps': " + strprintf("%g", d.fps) + ", expected a frame rate in [0.001, 10000]");
}

// One enum-valued attribute of `f` in the spelling of `names`.
template <class E, std::size_t N>
E read_enum_attribute(const h5::File& f, const std::string& path, const char* attribute, const EnumNames<E, N>& names) {
  const std::string value = f.string_attribute("/", attribute);
  if (const auto e = names.find(value)) return *e;
  throw InputError({path, 0, 0}, std::string("attribute '") + attribute + "': \"" + value + "\", expected " + names.alternatives());
}


// The masks of the loaded variants and where each sequence's rows are.
void read_masks_and_sequences(const h5::File& f, const std::vector<std::string>& variants, TrainingData& d) {
  const auto rows = static_cast<std::size_t>(d.rows);
  d.no_occlusion.assign(rows, 0);
  for (const std::string& v : variants) {
    const char* name = v == "occlusions" ? "/rows/occluded" : v == "both" ? "/rows/occluded_both" : v == "sensor" ? "/rows/occluded_sensor" : nullptr;
    if (name == nullptr || !f.exists(name)) continue;  // older files: only residual models need them (masks_of checks)
    std::vector<std::uint16_t> m = f.read_uint16(name);
    if (m.size() != rows)
      throw InputError({d.path, 0, 0}, std::string("object '") + name + "': " + std::to_string(m.size()) +
                                           " values, expected one occlusion mask per row (" + std::to_string(rows) + ")");
    (v == "occlusions" ? d.occluded_occlusions : v == "both" ? d.occluded_both : d.occluded_sensor) = std::move(m);
  }
  d.sequence_first.assign(d.sequence_names.size(), -1);
  d.sequence_rows.assign(d.sequence_names.size(), 0);
  for (std::size_t r = 0; r < rows; ++r) {
    const auto s = static_cast<std::size_t>(d.sequence[r]);
    if (d.sequence_first[s] < 0) d.sequence_first[s] = static_cast<long>(r);
    if (d.sequence_first[s] + d.sequence_rows[s] != static_cast<long>(r))
      throw InputError({d.path, 0, 0}, "object '/rows/sequence': the rows of sequence " + std::to_string(s) + " are not contiguous (row " +
                                           std::to_string(r) + ")");
    ++d.sequence_rows[s];
  }
}

}  // namespace

TrainingData read_training_data(const std::string& path, const std::vector<std::string>& variants, std::optional<DataSplit> split) {
  const h5::File f = h5::File::open_read(path);
  if (!f.has_attribute("/", "format") || f.string_attribute("/", "format") != "posemend-prepared")
    throw InputError({path, 0, 0}, "not a prepared posemend dataset (attribute 'format' is not \"posemend-prepared\"); make one with posemend prepare");
  const auto version = f.int_attribute("/", "format_version");
  if (version != kPreparedFormatVersion)
    throw InputError({path, 0, 0}, "prepared format version " + std::to_string(version) + " is not supported; this build reads version " +
                                       std::to_string(kPreparedFormatVersion));
  if (f.int_attribute("/", "feature_layout_version") != kFeatureLayoutVersion)
    throw InputError({path, 0, 0}, "feature layout version " + std::to_string(f.int_attribute("/", "feature_layout_version")) +
                                       " is not supported; this build uses version " + std::to_string(kFeatureLayoutVersion));
  TrainingData d;
  d.path = path;
  d.hash = file_hash(path);
  d.fps = f.double_attribute("/", "fps");
  d.pipeline.alignment = read_enum_attribute(f, path, "alignment", kWaistAlignmentNames);
  d.pipeline.scale = read_enum_attribute(f, path, "scale_mode", kScaleModeNames);
  std::vector<hsize_t> dims;
  d.clean = f.read_float("/features/clean", &dims);
  if (dims.size() != 2 || dims[1] != static_cast<hsize_t>(kFeatureCount))
    throw InputError({path, 0, 0}, "object '/features/clean': expected N x 112 features");
  d.rows = static_cast<long>(dims[0]);
  for (const std::string& v : variants) {
    if (v == "sensor" && !f.exists("/features/sensor"))
      throw InputError({path, 0, 0}, "object '/features/sensor' is missing: prepare the file with noise.model \"sensor\" (configs/prepare_sensor.json)");
    std::vector<hsize_t> vd;
    std::vector<float> x = f.read_float("/features/" + v, &vd);
    if (vd != dims) throw InputError({path, 0, 0}, "object '/features/" + v + "': shape differs from /features/clean");
    (v == "occlusions" ? d.occlusions : v == "displacements" ? d.displacements : v == "sensor" ? d.sensor : d.both) = std::move(x);
  }
  d.sequence = f.read_int32("/rows/sequence");
  d.subject = f.read_int32("/rows/subject");
  d.sequence_names = f.read_strings("/sequences/name");
  d.split = std::string(kDataSplitNames.name(split ? *split : read_enum_attribute(f, path, "default_split", kDataSplitNames)));
  d.test = f.read_uint8("/splits/" + d.split);
  if (static_cast<long>(d.sequence.size()) != d.rows || static_cast<long>(d.test.size()) != d.rows ||
      static_cast<long>(d.subject.size()) != d.rows)
    throw InputError({path, 0, 0}, "per-row datasets do not have one entry per row");
  for (auto s : d.sequence)
    if (s < 0 || s >= static_cast<std::int32_t>(d.sequence_names.size()))
      throw InputError({path, 0, 0}, "object '/rows/sequence': index out of range");
  validate_pipeline_attributes(d);
  validate_row_transforms(f, path, d.rows);
  read_masks_and_sequences(f, variants, d);
  return d;
}

const std::vector<std::uint16_t>& TrainingData::masks_of(const std::vector<float>& variant) const {
  const std::vector<std::uint16_t>& m = &variant == &occlusions ? occluded_occlusions
                                        : &variant == &both     ? occluded_both
                                        : &variant == &sensor   ? occluded_sensor
                                                                : no_occlusion;
  if (m.size() != static_cast<std::size_t>(rows))
    throw InputError({path, 0, 0}, "the occlusion masks of a training variant (/rows/occluded*) are missing: the residual formulation needs "
                                   "them (prepare the file again with this version)");
  return m;
}

}  // namespace posemend
