// The HDF5 side of infer/model_file.h (posemend_infer, not the HDF5-free posemend_runtime):
// save_model, and load_model(path), which reads either an HDF5 model file or a deployment
// artifact (infer/artifact.h), told apart by their first bytes.
#include <cstdio>

#include "core/h5.h"
#include "core/text.h"
#include "infer/artifact.h"
#include "infer/build_info.h"
#include "infer/model_file.h"

namespace posemend {

void save_model(const std::string& path, const ModelFile& m) {
  const std::string tmp = temporary_path_for(path);
  try {
    h5::File f = h5::File::create(tmp);
    f.set_attribute("/", "format", std::string("posemend-model"));
    f.set_attribute("/", "format_version", static_cast<std::int64_t>(kModelFormatVersion));
    f.set_attribute("/", "feature_layout_version", static_cast<std::int64_t>(kFeatureLayoutVersion));
    f.set_attribute("/", "architecture", model_spec_to_json(m.spec).dump());
    if (!m.formulation.is_default()) f.set_attribute("/", "formulation", formulation_to_json(m.formulation).dump());
    f.set_attribute("/", "pipeline", m.pipeline.dump());
    nlohmann::json training = m.training;
    if (training.is_object() && !training.contains("git_revision")) training["git_revision"] = std::string(build_git_revision());
    f.set_attribute("/", "training", training.dump());
    const std::vector<std::vector<float>> arrays = model_arrays(m);
    f.create_group("/zscore");
    const std::vector<ModelArraySlot> slots = model_array_slots(m.spec);
    for (std::size_t i = 0; i < arrays.size() && i < slots.size(); ++i)
      f.write("/" + slots[i].name, arrays[i], {static_cast<hsize_t>(arrays[i].size())});
    f.create_group("/metrics");
    std::vector<std::int32_t> epoch;
    std::vector<double> tl, vl, lr, sec;
    for (const auto& e : m.metrics) {
      epoch.push_back(e.epoch);
      tl.push_back(e.train_loss);
      vl.push_back(e.val_loss);
      lr.push_back(e.lr);
      sec.push_back(e.seconds);
    }
    const hsize_t n = m.metrics.size();
    f.write("/metrics/epoch", epoch, {n});
    f.write("/metrics/train_loss", tl, {n});
    f.write("/metrics/val_loss", vl, {n});
    f.write("/metrics/lr", lr, {n});
    f.write("/metrics/seconds", sec, {n});
    f.close();  // checked: a file that failed to flush is never renamed into place
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  commit_temporary_file(tmp, path);
}

namespace {

// The HDF5 file behind load_model(path).
class H5ModelObjects final : public ModelObjects {
 public:
  explicit H5ModelObjects(const std::string& path) : f_(h5::File::open_read(path)) {}
  bool has_attribute(const std::string& name) const override { return f_.has_attribute("/", name); }
  std::string string_attribute(const std::string& name) const override { return f_.string_attribute("/", name); }
  std::int64_t int_attribute(const std::string& name) const override { return f_.int_attribute("/", name); }
  bool exists(const std::string& dataset) const override { return f_.exists(dataset); }
  std::vector<float> read_float(const std::string& dataset) const override { return f_.read_float(dataset); }
  std::vector<double> read_double(const std::string& dataset) const override { return f_.read_double(dataset); }
  std::vector<std::int32_t> read_int32(const std::string& dataset) const override { return f_.read_int32(dataset); }

 private:
  h5::File f_;
};

}  // namespace

ModelFile load_model(const std::string& path) {
  if (model_file_format(path) == ModelFileFormat::kArtifact) return read_artifact(path);
  return load_model(H5ModelObjects(path), path);
}

}  // namespace posemend
