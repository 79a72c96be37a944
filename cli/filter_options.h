// The temporal-filter options that denoise, stream and evaluate share: parsed into the typed
// settings (mocap/filter_settings.h) and checked by their one validate(), with the help lines
// printed from the types' defaults.
#pragma once

#include <string>
#include <vector>

#include "cli/commands.h"
#include "infer/joint_policy.h"
#include "mocap/filter_settings.h"

namespace posemend::cli {

// --filter (one of `allowed`, `fallback` when absent), --sg-window, --sg-order, --min-cutoff,
// --beta, --d-cutoff. UsageError naming the options on a bad value.
FilterSettings filter_settings_from_args(const Args& a, const std::vector<FilterSettings::Kind>& allowed, FilterSettings::Kind fallback);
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
