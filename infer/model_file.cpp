#include "infer/model_file.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "infer/build_info.h"
#include "infer/h5.h"
#include "infer/json_config.h"
#include "mocap/error.h"
#include "mocap/text.h"
#include "mocap/kinect17.h"
#include "posemend_git_revision.h"  // generated (cmake/GitRevision.cmake)

namespace posemend {

std::string kinect17_joint_order() {
  std::string joints;
  for (std::size_t j = 0; j < kJointNames.size(); ++j) {
    if (j > 0) joints += ',';
    joints += kJointNames[j];
  }
  return joints;
}

namespace {

// The parameter count of nn::build_model(spec), computed without building it (in double: the
// largest architecture the config allows has ~4e14).
double parameter_count_of(const nn::ModelSpec& s) {
  const double in = static_cast<double>(s.inputs), out = static_cast<double>(s.outputs), w = static_cast<double>(s.width);
  const double hidden = s.kind == nn::ModelKind::simple ? static_cast<double>(s.blocks - 1)
                                                        : static_cast<double>(s.blocks) * static_cast<double>(s.layers_per_block);
  return (in * w + w) + hidden * (w * w + w) + (w * out + out);
}

std::vector<float> to_std(const nn::Vector& v) { return std::vector<float>(v.data(), v.data() + v.size()); }

nn::ZScore* zscore_layer(nn::Model& m, bool first) {
  if (m.layers.empty()) return nullptr;
  return std::get_if<nn::ZScore>(first ? &m.layers.front() : &m.layers.back());
}

// `values` of dataset `name` as the model needs them: finite, and > 0 when `positive`.
void check_values(const std::string& path, const std::string& name, const std::vector<float>& values, bool positive) {
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]) || (positive && !(values[i] > 0)))
      throw InputError({path, 0, 0}, "object '" + name + "': value " + std::to_string(i) + " is " + strprintf("%g", static_cast<double>(values[i])) +
                                         (positive ? ", expected a finite number > 0" : ", expected a finite number"));
}

}  // namespace

ModelPipeline read_model_pipeline(const nlohmann::json& pipeline, const std::string& source) {
  ConfigNode p(&pipeline, source, "", nullptr);
  p.choice("skeleton", "kinect17", {"kinect17"}, "skeleton");
  const std::string order = p.string("joint_order", kinect17_joint_order(), "joint order");
  if (order != kinect17_joint_order())
    p.fail("joint_order", "expected the Kinect17 order \"" + kinect17_joint_order() + "\", got \"" + order + "\"");
  p.integer("feature_layout_version", kFeatureLayoutVersion, "feature layout version", kFeatureLayoutVersion, kFeatureLayoutVersion);
  ModelPipeline m;
  m.settings = read_pipeline_settings(p);
  m.fps = p.number("fps", m.fps, "frame rate of the training data (Hz)", 1e-3, 10000);
  p.finish();
  return m;
}

nlohmann::json model_pipeline_to_json(const ModelPipeline& m) {
  nlohmann::json j = pipeline_settings_to_json(m.settings);
  j["skeleton"] = "kinect17";
  j["joint_order"] = kinect17_joint_order();
  j["feature_layout_version"] = kFeatureLayoutVersion;
  j["fps"] = m.fps;
  return j;
}

std::string_view build_git_revision() { return POSEMEND_GIT_REVISION; }

void save_model(const std::string& path, const ModelFile& m) {
  const std::string tmp = temporary_path_for(path);
  try {
    h5::File f = h5::File::create(tmp);
    f.set_attribute("/", "format", std::string("posemend-model"));
    f.set_attribute("/", "format_version", static_cast<std::int64_t>(kModelFormatVersion));
    f.set_attribute("/", "feature_layout_version", static_cast<std::int64_t>(kFeatureLayoutVersion));
    f.set_attribute("/", "architecture", model_spec_to_json(m.spec).dump());
    if (!m.formulation.is_paper()) f.set_attribute("/", "formulation", formulation_to_json(m.formulation).dump());
    f.set_attribute("/", "pipeline", m.pipeline.dump());
    nlohmann::json training = m.training;
    if (training.is_object() && !training.contains("git_revision")) training["git_revision"] = std::string(build_git_revision());
    f.set_attribute("/", "training", training.dump());
    f.write("/params", to_std(m.model.params), {static_cast<hsize_t>(m.model.params.size())});
    nn::Model copy = m.model;  // zscore_layer needs a mutable model
    f.create_group("/zscore");
    const nn::ZScore* in = zscore_layer(copy, true);
    const nn::ZScore* out = zscore_layer(copy, false);
    if (in != nullptr && out != nullptr) {
      f.write("/zscore/input_mean", to_std(in->mean), {static_cast<hsize_t>(in->mean.size())});
      f.write("/zscore/input_std", to_std(in->std), {static_cast<hsize_t>(in->std.size())});
      f.write("/zscore/target_mean", to_std(out->mean), {static_cast<hsize_t>(out->mean.size())});
      f.write("/zscore/target_std", to_std(out->std), {static_cast<hsize_t>(out->std.size())});
    }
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

ModelFile load_model(const std::string& path) { return load_model(H5ModelObjects(path), path); }

ModelFile load_model(const ModelObjects& f, const std::string& path) {
  if (!f.has_attribute("format") || f.string_attribute("format") != "posemend-model")
    throw InputError({path, 0, 0}, "not a posemend model file (attribute 'format' is not \"posemend-model\")");
  const auto version = f.int_attribute("format_version");
  if (version != kModelFormatVersion)
    throw InputError({path, 0, 0}, "model format version " + std::to_string(version) + " is not supported; this build reads version " +
                                       std::to_string(kModelFormatVersion));
  const auto layout = f.int_attribute("feature_layout_version");
  if (layout != kFeatureLayoutVersion)
    throw InputError({path, 0, 0}, "feature layout version " + std::to_string(layout) + " is not supported; this build uses version " +
                                       std::to_string(kFeatureLayoutVersion));
  ModelFile m;
  const nlohmann::json arch = parse_json_text(f.string_attribute("architecture"), path + " (architecture)");
  m.pipeline = parse_json_text(f.string_attribute("pipeline"), path + " (pipeline)");
  read_model_pipeline(m.pipeline, path + " (pipeline)");
  m.training = parse_json_text(f.string_attribute("training"), path + " (training)");
  if (!m.training.is_object()) throw InputError({path + " (training)", 0, 0}, "/: expected an object, got " + printable(m.training.dump(), 80));
  ConfigNode node(&arch, path + " (architecture)", "", nullptr);
  m.spec = read_model_spec(node);
  node.finish();
  if (f.has_attribute("formulation")) {
    const nlohmann::json form = parse_json_text(f.string_attribute("formulation"), path + " (formulation)");
    ConfigNode fn(&form, path + " (formulation)", "", nullptr);
    m.formulation = read_formulation(fn);
    fn.finish();
  }
  m.spec.inputs = m.formulation.inputs();
  m.spec.outputs = m.formulation.outputs();
  // The count is checked before the model is built: a few bytes of architecture can ask for
  // petabytes.
  const std::vector<float> params = f.read_float("/params");
  if (const double needed = parameter_count_of(m.spec); static_cast<double>(params.size()) != needed)
    throw InputError({path, 0, 0}, "object '/params': " + std::to_string(params.size()) + " values, the architecture needs " +
                                       strprintf("%.0f", needed));
  m.model = nn::build_model(m.spec);
  POSEMEND_CHECK(static_cast<nn::Index>(params.size()) == m.model.parameter_count(), "parameter_count_of agrees with the built model");
  check_values(path, "/params", params, false);
  m.model.params = Eigen::Map<const nn::Vector>(params.data(), static_cast<nn::Index>(params.size()));
  if (m.spec.zscore) {
    nn::ZScore* in = zscore_layer(m.model, true);
    nn::ZScore* out = zscore_layer(m.model, false);
    POSEMEND_CHECK(in != nullptr && out != nullptr, "a zscore model has zscore layers");
    // Means finite; standard deviations finite and > 0 (the model divides by the input's).
    auto load = [&](const char* name, nn::Vector& v, nn::Index n, bool positive) {
      const std::vector<float> x = f.read_float(name);
      if (static_cast<nn::Index>(x.size()) != n)
        throw InputError({path, 0, 0}, std::string("object '") + name + "': " + std::to_string(x.size()) + " values, expected " + std::to_string(n));
      check_values(path, name, x, positive);
      v = Eigen::Map<const nn::Vector>(x.data(), n);
    };
    load("/zscore/input_mean", in->mean, m.spec.inputs, false);
    load("/zscore/input_std", in->std, m.spec.inputs, true);
    load("/zscore/target_mean", out->mean, m.spec.outputs, false);
    load("/zscore/target_std", out->std, m.spec.outputs, true);
  }
  if (f.exists("/metrics/epoch")) {
    const auto e = f.read_int32("/metrics/epoch");
    const auto tl = f.read_double("/metrics/train_loss"), vl = f.read_double("/metrics/val_loss"), lr = f.read_double("/metrics/lr"),
               sec = f.read_double("/metrics/seconds");
    for (const auto& [name, n] : {std::pair<const char*, std::size_t>{"/metrics/train_loss", tl.size()}, {"/metrics/val_loss", vl.size()},
                                  {"/metrics/lr", lr.size()}, {"/metrics/seconds", sec.size()}})
      if (n != e.size())
        throw InputError({path, 0, 0}, std::string("object '") + name + "': " + std::to_string(n) + " values, /metrics/epoch has " +
                                           std::to_string(e.size()));
    for (std::size_t i = 0; i < e.size(); ++i) m.metrics.push_back({e[i], tl[i], vl[i], lr[i], sec[i]});
  }
  return m;
}

}  // namespace posemend
