// The typed settings (mocap/pipeline.h, mocap/filter_settings.h, nn::ModelSpec) as JSON. mocap/
// and nn/ see no JSON, so their enums' one spelling lives beside the enum (EnumNames,
// core/enum_names.h) and the JSON glue lives here, on ConfigNode (core/json_config.h): every
// key is type- and range-checked, named by its JSON path in errors, and documented for the
// reference config.
#pragma once

#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"
#include "infer/formulation.h"
#include "mocap/filter_settings.h"
#include "mocap/pipeline.h"
#include "nn/model.h"

namespace posemend {

// One enum-valued key: one of names' spellings (ConfigNode::choice's error otherwise); a missing
// key takes `fallback`.
template <class E, std::size_t N>
E read_enum(ConfigNode& node, const std::string& key, E fallback, const EnumNames<E, N>& names, const std::string& description) {
  const std::vector<std::string> options(names.names.begin(), names.names.end());
  return *names.find(node.choice(key, std::string(names.name(fallback)), options, description));
}

// The keys `alignment` and `scale` of `node` (other keys are the caller's; it calls finish()).
PipelineSettings read_pipeline_settings(ConfigNode& node);
// {"alignment": ..., "scale": ...}, as read_pipeline_settings reads them.
nlohmann::json pipeline_settings_to_json(const PipelineSettings& settings);

// The keys `kind`, `sg_window`, `sg_order` and `one_euro` {min_cutoff_hz, beta, d_cutoff_hz} of
// `node` (other keys are the caller's); the result passes FilterSettings::validate (its message,
// at the node's path, otherwise).
FilterSettings read_filter_settings(ConfigNode& node);
nlohmann::json filter_settings_to_json(const FilterSettings& settings);

// The model section of a config: reads (and documents) every key of nn::ModelSpec, defaults
// from nn::ModelSpec{}; the spec is checked with nn::validate.
nn::ModelSpec read_model_spec(ConfigNode& node);
nlohmann::json model_spec_to_json(const nn::ModelSpec& spec);

// The network's two sections of `root`: `model_key` (read_model_spec) and "formulation"
// (read_formulation), each finished; the spec's inputs and outputs are the formulation's.
void read_network_sections(ConfigNode& root, const std::string& model_key, nn::ModelSpec& spec, Formulation& formulation);
// The spec's sizes from the formulation: inputs, outputs and (for a tcn) the window's steps.
void apply_formulation(nn::ModelSpec& spec, const Formulation& formulation);

}  // namespace posemend
