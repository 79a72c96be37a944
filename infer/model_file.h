// The model file: one versioned HDF5 file holding everything needed to run a trained denoiser.
//
//   attributes on /: format = "posemend-model", format_version (1), feature_layout_version,
//     architecture (JSON, the model section of the training config), formulation (JSON, the
//     config's formulation section, infer/formulation.h; absent in older files: plain, one
//     frame; written only when not plain with one frame, so paper models keep their old bytes),
//     pipeline (JSON: skeleton,
//     joint order, alignment, scale mode, fps), training (JSON: resolved config, seed, data
//     file hash, git revision, created)
//   /params                   P float32: every Dense's W (column-major, out x in) then b, in
//                             layer order (nn/model.h)
//   /zscore/input_mean, /zscore/input_std, /zscore/target_mean, /zscore/target_std
//                             float32 each: the network's inputs and outputs (112 each for the
//                             paper's formulation; formulation.inputs() and outputs() in general)
//   /metrics/epoch, /metrics/train_loss, /metrics/val_loss, /metrics/lr, /metrics/seconds
//                             per-epoch curves of the final training run
// Readable with h5py: f["params"][:], json.loads(f.attrs["architecture"]).
//
// Libraries: everything here but save_model and load_model(path) is in posemend_runtime, which
// links no HDF5 (the deployment artifact, infer/artifact.h, is its model format); those two are
// in posemend_infer (infer/model_h5.cpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/json_config.h"
#include "infer/formulation.h"
#include "infer/settings_json.h"
#include "nn/model.h"

namespace posemend {

inline constexpr int kModelFormatVersion = 1;

struct EpochMetrics {
  int epoch = 0;
  double train_loss = 0, val_loss = 0, lr = 0, seconds = 0;
};

struct ModelFile {
  nn::ModelSpec spec;                // inputs and outputs are the formulation's
  Formulation formulation;
  nn::Model model;
  nlohmann::json pipeline = nlohmann::json::object();
  nlohmann::json training = nlohmann::json::object();
  std::vector<EpochMetrics> metrics;
};

// The pipeline's `joint_order`: the Kinect17 joint names in order, separated by commas.
std::string kinect17_joint_order();

// The pipeline attribute, typed: the settings the features were made with and the training
// data's frame rate.
struct ModelPipeline {
  PipelineSettings settings;
  double fps = 30;  // Hz, [0.001, 10000]
};
// The one reader of the pipeline attribute: a JSON object of skeleton "kinect17", joint_order
// the Kinect17 order, feature_layout_version, alignment, scale (infer/settings_json.h), fps; no
// other keys; a missing key takes the value older files implied. Throws InputError naming
// `source` and the JSON path; an unknown value is an error.
// `json_path` is where the object sits in its document ("" for an attribute of its own).
ModelPipeline read_model_pipeline(const nlohmann::json& pipeline, const std::string& source, const std::string& json_path = "");
// Every key, as read_model_pipeline reads them.
nlohmann::json model_pipeline_to_json(const ModelPipeline& pipeline);

// The parameter count of nn::build_model(spec), computed without building it (in double: the
// largest architecture the config allows has ~4e14).
double model_parameter_count(const nn::ModelSpec& spec);

// The arrays a model file holds besides its JSON, in the order both formats store them:
// "params" (every Dense's W, column-major, then b, in layer order), then for a zscore model
// "zscore/input_mean", "zscore/input_std", "zscore/target_mean", "zscore/target_std". `count`
// is what `spec` needs; `positive`: every value must be > 0 (the standard deviations), else only
// finite; `expected` words the count in errors.
struct ModelArraySlot {
  std::string name;
  double count = 0;
  bool positive = false;
  const char* expected = "expected";
};
std::vector<ModelArraySlot> model_array_slots(const nn::ModelSpec& spec);
// m.model's arrays in slot order (the z-scores only when the model has its z-score layers).
std::vector<std::vector<float>> model_arrays(const ModelFile& m);
// Builds m.model from m.spec and installs `arrays` (slot order, sizes already checked by the
// reader against the slots: POSEMEND_CHECK).
void install_model_arrays(ModelFile& m, const std::vector<std::vector<float>>& arrays);

// Writes atomically (temporary file, renamed). posemend_infer only (HDF5).
void save_model(const std::string& path, const ModelFile& m);
// Checks everything before returning a model that could compute garbage: the format and
// versions (naming what is supported); the architecture (JSON, each key as in a config); the
// parameters' count and that every one is finite; the z-scores' sizes, finite means and finite
// standard deviations > 0; the pipeline (a JSON object of skeleton "kinect17", joint_order the
// Kinect17 order, feature_layout_version, alignment full|heading, scale
// first-frame|running-median, fps in [0.001, 10000]; no other keys; a missing key takes its
// default); training a JSON object; the metrics' datasets of one length. Throws InputError naming
// the file and the attribute (`m.h5 (pipeline): error: /fps: ...`) or the dataset
// (`m.h5: error: object '/params': value 7 is nan, ...`). A deployment artifact (infer/artifact.h,
// told by its magic bytes) is read with read_artifact instead. posemend_infer only (HDF5).
ModelFile load_model(const std::string& path);

// The objects of a model file as load_model reads them (attributes on "/", datasets by absolute
// name): the HDF5 file, or for tests and the fuzz target (tests/fuzz/fuzz_model.cpp) decoded
// bytes, so that both go through the same checks. Every accessor throws InputError naming the
// object when it is missing or of another type.
class ModelObjects {
 public:
  virtual ~ModelObjects() = default;
  virtual bool has_attribute(const std::string& name) const = 0;
  virtual std::string string_attribute(const std::string& name) const = 0;
  virtual std::int64_t int_attribute(const std::string& name) const = 0;
  virtual bool exists(const std::string& dataset) const = 0;
  virtual std::vector<float> read_float(const std::string& dataset) const = 0;
  virtual std::vector<double> read_double(const std::string& dataset) const = 0;
  virtual std::vector<std::int32_t> read_int32(const std::string& dataset) const = 0;
};
// load_model's checks on `objects`; `path` names the file in errors.
ModelFile load_model(const ModelObjects& objects, const std::string& path);

}  // namespace posemend
