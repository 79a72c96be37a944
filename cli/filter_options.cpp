#include "cli/filter_options.h"

#include <algorithm>
#include <stdexcept>

#include "core/text.h"
#include "mocap/limits.h"

namespace posemend::cli {

void savgol_from_args(const Args& a, int& window, int& order) {
  const long w = a.get_int("--sg-window", window), o = a.get_int("--sg-order", order);
  try {
    validate_savgol(w, o);  // the rule and its message; then both fit an int
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--sg-window/--sg-order: ") + e.what());
  }
  window = static_cast<int>(w);
  order = static_cast<int>(o);
}

FilterSettings filter_settings_from_args(const Args& a, const std::vector<FilterSettings::Kind>& allowed, const FilterSettings& fallback) {
  const std::string name = a.get("--filter", std::string(kFilterNames.name(fallback.kind)));
  FilterSettings f = fallback;
  bool ok = false;
  std::string list;
  for (const FilterSettings::Kind k : allowed) {
    if (kFilterNames.name(k) == name) {
      ok = true;
      f.kind = k;
    }
    list += (list.empty() ? "" : ", ") + std::string(kFilterNames.name(k));
  }
  if (!ok) throw UsageError("--filter: unknown filter '" + name + "', expected " + list);
  savgol_from_args(a, f.sg_window, f.sg_order);
  // Cutoffs are frequencies (no higher than the highest plausible frame rate); beta scales a
  // speed into Hz, and past 1e4 the cutoff leaves that range at any speed a body reaches.
  f.one_euro.min_cutoff_hz = a.get_double("--min-cutoff", f.one_euro.min_cutoff_hz, 0, limits::kMaxRateHz, "Hz");
  f.one_euro.beta = a.get_double("--beta", f.one_euro.beta, 0, 1e4, "(Hz per unit of speed)");
  f.one_euro.d_cutoff_hz = a.get_double("--d-cutoff", f.one_euro.d_cutoff_hz, 0, limits::kMaxRateHz, "Hz");
  try {
    f.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--min-cutoff/--beta/--d-cutoff: ") + e.what());
  }
  return f;
}

FilterSettings model_filter_from_args(const Args& a, const std::vector<FilterSettings::Kind>& allowed, const Formulation& model,
                                      FilterSettings::Kind command_default, bool* from_model) {
  FilterSettings fallback;
  fallback.kind = command_default;
  // An explicit --filter starts from that filter's default parameters (as the C ABI's explicit
  // filters do); without it the parameter options adjust the model's own filter.
  const bool own = !a.has("--filter");
  if (from_model != nullptr) *from_model = own && model.filter.kind != FilterSettings::Kind::kNone;
  return filter_settings_from_args(a, allowed, own ? model.filter_or(fallback) : fallback);
}

JointPolicy joint_policy_from_args(const Args& a) {
  JointPolicy p;
  try {
    p.kind = kJointPolicyNames.parse(a.get("--apply", std::string(kJointPolicyNames.name(p.kind))));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--apply: ") + e.what());
  }
  if (a.has("--apply-threshold") && p.kind != JointPolicy::Kind::kLowConfidence)
    throw UsageError("--apply-threshold applies to --apply low-confidence only");
  p.threshold = a.get_double("--apply-threshold", p.threshold, 0, 1, "(a confidence)");
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--apply-threshold: ") + e.what());
  }
  return p;
}

namespace {

std::string option_line(const std::string& option, int column, const std::string& text) {
  std::string line = "  " + option;
  line += std::string(static_cast<std::size_t>(std::max(1, column - static_cast<int>(line.size()))), ' ');
  return line + text + "\n";
}

}  // namespace

std::string savgol_options_help(int column) {
  return option_line("--sg-window M", column, strprintf("Savitzky-Golay window, odd >= %d (default %d)", kMinSavgolWindow, kDefaultSavgolWindow)) +
         option_line("--sg-order N", column, strprintf("Savitzky-Golay order, < M (default %d)", kDefaultSavgolOrder));
}

std::string joint_policy_options_help(int column) {
  const JointPolicy d;
  return option_line("--apply WHICH", column,
                     "joints the network replaces: all (default), occluded (tracked joints keep the sensor's\n" +
                         std::string(static_cast<std::size_t>(column), ' ') +
                         "values) or low-confidence (confidence below --apply-threshold)") +
         option_line("--apply-threshold C", column, strprintf("with --apply low-confidence, in (0, 1] (default %.1f)", d.threshold));
}

std::string one_euro_options_help(int column) {
  const OneEuroParams d;
  return option_line("--min-cutoff HZ", column, strprintf("One Euro cutoff at rest (default %.1f)", d.min_cutoff_hz)) +
         option_line("--beta B", column, strprintf("One Euro speed coefficient (default %.1f)", d.beta)) +
         option_line("--d-cutoff HZ", column, strprintf("One Euro derivative cutoff (default %.1f)", d.d_cutoff_hz));
}

}  // namespace posemend::cli
