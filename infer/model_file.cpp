#include "infer/model_file.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "infer/build_info.h"
#include "core/json_config.h"
#include "core/error.h"
#include "core/text.h"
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

double model_parameter_count(const nn::ModelSpec& s) {
  const double in = static_cast<double>(s.inputs), out = static_cast<double>(s.outputs), w = static_cast<double>(s.width);
  const double layers = static_cast<double>(s.blocks) * static_cast<double>(s.layers_per_block);
  if (s.kind == nn::ModelKind::tcn) {
    const double k = static_cast<double>(s.kernel), channels = in / static_cast<double>(s.steps);
    return (k * channels * w + w) + layers * (k * w * w + w) + (w * out + out);
  }
  const double hidden = s.kind == nn::ModelKind::simple ? static_cast<double>(s.blocks - 1) : layers;
  return (in * w + w) + hidden * (w * w + w) + (w * out + out);
}

std::vector<ModelArraySlot> model_array_slots(const nn::ModelSpec& spec) {
  std::vector<ModelArraySlot> slots{{"params", model_parameter_count(spec), false, "the architecture needs"}};
  if (spec.zscore) {
    const auto in = static_cast<double>(spec.inputs), out = static_cast<double>(spec.outputs);
    slots.push_back({"zscore/input_mean", in, false, "expected"});
    slots.push_back({"zscore/input_std", in, true, "expected"});
    slots.push_back({"zscore/target_mean", out, false, "expected"});
    slots.push_back({"zscore/target_std", out, true, "expected"});
  }
  return slots;
}

std::vector<std::vector<float>> model_arrays(const ModelFile& m) {
  auto to_std = [](const nn::Vector& v) { return std::vector<float>(v.data(), v.data() + v.size()); };
  std::vector<std::vector<float>> arrays{to_std(m.model.params)};
  nn::Model copy = m.model;  // zscore_layer needs a mutable model
  const nn::ZScore* in = zscore_layer(copy, true);
  const nn::ZScore* out = zscore_layer(copy, false);
  if (in != nullptr && out != nullptr)
    for (const nn::Vector* v : {&in->mean, &in->std, &out->mean, &out->std}) arrays.push_back(to_std(*v));
  return arrays;
}

void install_model_arrays(ModelFile& m, const std::vector<std::vector<float>>& arrays) {
  const std::vector<ModelArraySlot> slots = model_array_slots(m.spec);
  POSEMEND_CHECK(arrays.size() == slots.size(), "one array per slot");
  for (std::size_t i = 0; i < slots.size(); ++i)
    POSEMEND_CHECK(static_cast<double>(arrays[i].size()) == slots[i].count, "the caller checked the array sizes");
  m.model = nn::build_model(m.spec);
  POSEMEND_CHECK(static_cast<nn::Index>(arrays[0].size()) == m.model.parameter_count(), "model_parameter_count agrees with the built model");
  auto map = [](const std::vector<float>& x) { return Eigen::Map<const nn::Vector>(x.data(), static_cast<nn::Index>(x.size())); };
  m.model.params = map(arrays[0]);
  if (!m.spec.zscore) return;
  nn::ZScore* in = zscore_layer(m.model, true);
  nn::ZScore* out = zscore_layer(m.model, false);
  POSEMEND_CHECK(in != nullptr && out != nullptr, "a zscore model has zscore layers");
  in->mean = map(arrays[1]);
  in->std = map(arrays[2]);
  out->mean = map(arrays[3]);
  out->std = map(arrays[4]);
}

ModelPipeline read_model_pipeline(const nlohmann::json& pipeline, const std::string& source, const std::string& json_path) {
  ConfigNode p(&pipeline, source, json_path, nullptr);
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
  apply_formulation(m.spec, m.formulation);
  // Each array's count is checked before the model is built: a few bytes of architecture can ask
  // for petabytes. Means finite; standard deviations finite and > 0 (the model divides by the
  // input's).
  std::vector<std::vector<float>> arrays;
  for (const ModelArraySlot& slot : model_array_slots(m.spec)) {
    const std::string name = "/" + slot.name;
    arrays.push_back(f.read_float(name));
    if (static_cast<double>(arrays.back().size()) != slot.count)
      throw InputError({path, 0, 0}, "object '" + name + "': " + std::to_string(arrays.back().size()) + " values, " + slot.expected + " " +
                                         strprintf("%.0f", slot.count));
    check_values(path, name, arrays.back(), slot.positive);
  }
  install_model_arrays(m, arrays);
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
