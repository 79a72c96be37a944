#include "train/dataset.h"

#include "infer/h5.h"
#include "mocap/error.h"
#include "mocap/kinect17.h"
#include "train/prepare.h"

namespace posemend {

TrainingData read_training_data(const std::string& path, const std::vector<std::string>& variants, const std::string& split) {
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
  d.alignment = f.string_attribute("/", "alignment");
  d.scale_mode = f.string_attribute("/", "scale_mode");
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
  d.split = split.empty() ? f.string_attribute("/", "default_split") : split;
  if (d.split != "subject" && d.split != "random_frames")
    throw InputError({path, 0, 0}, "split '" + d.split + "', expected subject or random_frames");
  d.test = f.read_uint8("/splits/" + d.split);
  if (static_cast<long>(d.sequence.size()) != d.rows || static_cast<long>(d.test.size()) != d.rows ||
      static_cast<long>(d.subject.size()) != d.rows)
    throw InputError({path, 0, 0}, "per-row datasets do not have one entry per row");
  for (auto s : d.sequence)
    if (s < 0 || s >= static_cast<std::int32_t>(d.sequence_names.size()))
      throw InputError({path, 0, 0}, "object '/rows/sequence': index out of range");
  return d;
}

}  // namespace posemend
