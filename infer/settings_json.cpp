#include "infer/settings_json.h"

#include <stdexcept>

namespace posemend {

namespace {

// The spellings of the network settings nn/ defines, beside the JSON that reads them (nn/ sees no
// JSON; its run-time switch POSEMEND_ISA is spelled in nn/cpu_features.cpp). Hidden
// activations only: identity is the output layer's.
constexpr EnumNames<nn::ModelKind, 3> kModelKindNames{"model kind", {"simple", "resnet", "tcn"}};
constexpr EnumNames<nn::Init, 2> kInitNames{"initialisation", {"he", "glorot"}};
enum class HiddenActivation { relu, leaky_relu, elu };
constexpr EnumNames<HiddenActivation, 3> kHiddenActivationNames{"activation", {"relu", "leaky_relu", "elu"}};

nn::ActivationKind to_kind(HiddenActivation a) {
  switch (a) {
    case HiddenActivation::relu: return nn::ActivationKind::relu;
    case HiddenActivation::leaky_relu: return nn::ActivationKind::leaky_relu;
    case HiddenActivation::elu: return nn::ActivationKind::elu;
  }
  throw std::logic_error("activation: no such hidden activation");
}

HiddenActivation to_hidden(nn::ActivationKind k) {
  switch (k) {
    case nn::ActivationKind::relu: return HiddenActivation::relu;
    case nn::ActivationKind::leaky_relu: return HiddenActivation::leaky_relu;
    case nn::ActivationKind::elu: return HiddenActivation::elu;
    case nn::ActivationKind::identity: break;
  }
  throw std::logic_error("activation: identity is not a hidden activation");
}

}  // namespace

PipelineSettings read_pipeline_settings(ConfigNode& p) {
  PipelineSettings s;
  s.alignment = read_enum(p, "alignment", s.alignment, kWaistAlignmentNames, "remove the whole waist rotation or only its heading");
  s.scale = read_enum(p, "scale", s.scale, kScaleModeNames, "bone-length scale: the first frame's mean (the paper) or the running median");
  return s;
}

nlohmann::json pipeline_settings_to_json(const PipelineSettings& s) {
  return {{"alignment", kWaistAlignmentNames.name(s.alignment)}, {"scale", kScaleModeNames.name(s.scale)}};
}

FilterSettings read_filter_settings(ConfigNode& node) {
  FilterSettings f;
  f.kind = read_enum(node, "kind", f.kind, kFilterNames, "the temporal filter after the network");
  f.sg_window = static_cast<int>(node.integer("sg_window", f.sg_window, "Savitzky-Golay window (frames, odd)", 1, 1001));
  f.sg_order = static_cast<int>(node.integer("sg_order", f.sg_order, "Savitzky-Golay polynomial order", 0, 1000));
  ConfigNode e = node.child("one_euro");
  f.one_euro.min_cutoff_hz = e.number("min_cutoff_hz", f.one_euro.min_cutoff_hz, "One Euro cutoff at zero speed (Hz)");
  f.one_euro.beta = e.number("beta", f.one_euro.beta, "One Euro speed coefficient");
  f.one_euro.d_cutoff_hz = e.number("d_cutoff_hz", f.one_euro.d_cutoff_hz, "One Euro derivative cutoff (Hz)");
  e.finish();
  try {
    f.validate();
  } catch (const std::invalid_argument& x) {
    node.fail("", x.what());
  }
  return f;
}

nlohmann::json filter_settings_to_json(const FilterSettings& f) {
  return {{"kind", std::string(kFilterNames.name(f.kind))},
          {"sg_window", f.sg_window},
          {"sg_order", f.sg_order},
          {"one_euro", {{"min_cutoff_hz", f.one_euro.min_cutoff_hz}, {"beta", f.one_euro.beta}, {"d_cutoff_hz", f.one_euro.d_cutoff_hz}}}};
}

nn::ModelSpec read_model_spec(ConfigNode& n) {
  nn::ModelSpec s;
  s.kind = read_enum(n, "kind", s.kind, kModelKindNames,
                     "architecture: input dense + residual blocks, a dense stack, or a causal temporal convolution network over the window");
  s.width = n.integer("width", s.width, "hidden width", 1, 1 << 16);
  s.blocks = n.integer("blocks", s.blocks, "resnet: residual blocks; simple: hidden dense layers", 0, 1000);
  s.layers_per_block = n.integer("layers_per_block", s.layers_per_block, "resnet: dense layers inside each residual block; tcn: convs", 1, 100);
  s.kernel = n.integer("kernel", s.kernel, "tcn: taps of each causal convolution (block b dilates by 2^b)", 1, 64);
  if (s.kind == nn::ModelKind::tcn && s.blocks > 16) n.fail("blocks", "a tcn takes at most 16 blocks (dilation 2^block)");
  s.activation.kind = to_kind(read_enum(n, "activation", to_hidden(s.activation.kind), kHiddenActivationNames, "hidden activation"));
  s.activation.alpha = static_cast<float>(n.number("activation_alpha", nn::kDefaultActivationAlpha, "leaky ReLU slope or ELU scale", 0, 10));
  s.init = read_enum(n, "init", s.init, kInitNames, "weight initialisation");
  s.zscore = n.boolean("zscore", s.zscore, "z-score inputs and de-normalise outputs inside the model");
  if (s.kind == nn::ModelKind::simple && s.blocks < 1) n.fail("blocks", "a simple model needs at least 1 hidden layer");
  try {
    nn::validate(s);
  } catch (const std::invalid_argument& e) {
    n.fail("activation_alpha", e.what());
  }
  return s;
}

nlohmann::json model_spec_to_json(const nn::ModelSpec& s) {
  nlohmann::json j = {{"kind", kModelKindNames.name(s.kind)},
          {"width", s.width},
          {"blocks", s.blocks},
          {"layers_per_block", s.layers_per_block},
          {"activation", kHiddenActivationNames.name(to_hidden(s.activation.kind))},
          {"activation_alpha", s.activation.alpha},
          {"init", kInitNames.name(s.init)},
          {"zscore", s.zscore}};
  // kernel only for a tcn: the other kinds' architecture JSON (and their files' bytes) stay as before.
  if (s.kind == nn::ModelKind::tcn) j["kernel"] = s.kernel;
  return j;
}

}  // namespace posemend

namespace posemend {

void read_network_sections(ConfigNode& root, const std::string& model_key, nn::ModelSpec& spec, Formulation& formulation) {
  ConfigNode m = root.child(model_key);
  spec = read_model_spec(m);
  m.finish();
  ConfigNode f = root.child("formulation");
  formulation = read_formulation(f);
  f.finish();
  apply_formulation(spec, formulation);
}

void apply_formulation(nn::ModelSpec& spec, const Formulation& formulation) {
  spec.inputs = formulation.inputs();
  spec.outputs = formulation.outputs();
  spec.steps = formulation.window;
}

}  // namespace posemend
