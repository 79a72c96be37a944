// The temporal-filter options that denoise, stream and evaluate share: parsed into the typed
// settings (mocap/filter_settings.h) and checked by their one validate(), with the help lines
// printed from the types' defaults.
#pragma once

#include <string>
#include <vector>

#include "cli/commands.h"
#include "infer/formulation.h"
#include "infer/joint_policy.h"
#include "mocap/filter_settings.h"

namespace posemend::cli {

// --filter (one of `allowed`), --sg-window, --sg-order, --min-cutoff, --beta, --d-cutoff, each
// option that is absent taking `fallback`'s value (the model's own filter, or the command's
// default: Formulation::filter_or). UsageError naming the options on a bad value.
FilterSettings filter_settings_from_args(const Args& a, const std::vector<FilterSettings::Kind>& allowed, const FilterSettings& fallback);
// The same for a model: without --filter, the model's own filter (Formulation::filter), which
// --sg-window ... --d-cutoff adjust, or when it has none a filter of kind `command_default`;
// with --filter, that filter with its default parameters and the options given. `*from_model`
// (optional) says whether the model's own filter was taken.
FilterSettings model_filter_from_args(const Args& a, const std::vector<FilterSettings::Kind>& allowed, const Formulation& model,
                                      FilterSettings::Kind command_default, bool* from_model = nullptr);
// --sg-window and --sg-order alone into `window` and `order` (whose values are the defaults).
void savgol_from_args(const Args& a, int& window, int& order);

// --apply (all, occluded or low-confidence) and --apply-threshold (low-confidence only): which
// joints the network's estimate replaces (infer/joint_policy.h). UsageError on a bad value.
JointPolicy joint_policy_from_args(const Args& a);
std::string joint_policy_options_help(int column);

// The help lines of --sg-window and --sg-order, and of the One Euro options, descriptions at
// `column` (0-based).
std::string savgol_options_help(int column);
std::string one_euro_options_help(int column);

}  // namespace posemend::cli
