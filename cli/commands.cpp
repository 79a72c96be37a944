#include "cli/commands.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <filesystem>

#include "core/error.h"
#include "core/text.h"
#include "mocap/limits.h"

namespace posemend::cli {

// Each command's entry point, defined in its cmd_*.cpp.
int run_version(int argc, char** argv);
int run_convert(int argc, char** argv);
int run_prepare(int argc, char** argv);
int run_train(int argc, char** argv);
int run_sweep(int argc, char** argv);
int run_evaluate(int argc, char** argv);
int run_export(int argc, char** argv);
int run_fit_noise(int argc, char** argv);
int run_report(int argc, char** argv);
int run_inspect(int, char**);
int run_denoise(int argc, char** argv);
int run_stream(int argc, char** argv);
int run_view(int argc, char** argv);

namespace {
const Command kCommands[] = {
    {"convert", "ASF/AMC, BVH or a CMU folder -> Kinect17 CSV (the paper's format), with a summary", run_convert},
    {"denoise", "denoise a recording (ASF/AMC, BVH, CSV, MSR Action3D) -> CSV, BVH or viewer JSON", run_denoise},
    {"evaluate", "the paper's tables, physical errors and classic-filter baselines on the test split", run_evaluate},
    {"export", "a model file -> the deployment artifact libposemend opens (.pmd), or ONNX (.onnx)", run_export},
    {"fit-noise", "fit the sensor noise model to real recordings (MSR Action3D, Kinect17 CSV) -> noise JSON", run_fit_noise},
    {"inspect", "occluded joints per frame in MSR Action3D files or Kinect17 CSVs (the paper's Figure 3)", run_inspect},
    {"prepare", "CMU folder -> HDF5 of clean and corrupted features with splits (training data)", run_prepare},
    {"report", "evaluation JSON + training folders -> report.md with SVG figures", run_report},
    {"stream", "live denoising: one frame per line on stdin (CSV or JSON) -> one per line on stdout", run_stream},
    {"sweep", "train a grid or list of config variants (in parallel processes) -> leaderboard and MAE/parameters plot", run_sweep},
    {"train", "train a denoiser from a JSON config with k-fold cross-validation; checkpoints, --resume", run_train},
    {"version", "print the version and the feature layout version", run_version},
    {"view", "the browser viewer on a viewer JSON (served on 127.0.0.1, or written as a page folder)", run_view},
};
}  // namespace

std::string lower_extension(const std::string& p) {
  std::string e = std::filesystem::path(p).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

const Command* find_command(const std::string& name) {
  for (const Command& c : kCommands)
    if (name == c.name) return &c;
  return nullptr;
}

namespace {

// Edit distance with adjacent transpositions (optimal string alignment), capped: the rows only
// need to tell "close" from "not close".
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev2(b.size() + 1), prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) cur[j] = std::min(cur[j], prev2[j - 2] + 1);
    }
    std::swap(prev2, prev);
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

std::string did_you_mean(const std::string& name, const std::vector<std::string>& known) {
  if (name.size() > 64) return "";  // a hostile token gets no search
  const std::string* best = nullptr;
  std::size_t best_d = 0;
  int prefixed = 0;
  const std::string* prefix_match = nullptr;
  for (const std::string& k : known) {
    if (k.rfind(name, 0) == 0 && name.size() > 2) {
      ++prefixed;
      prefix_match = &k;
    }
    const std::size_t d = edit_distance(name, k);
    if (best == nullptr || d < best_d) {
      best = &k;
      best_d = d;
    }
  }
  // Close: at most 2 edits, and fewer than a third of the name (so "--x" does not suggest "--in").
  if (best != nullptr && best_d <= 2 && 3 * best_d < name.size()) return " (did you mean " + *best + "?)";
  if (prefixed == 1) return " (did you mean " + *prefix_match + "?)";
  return "";
}

std::string unknown_command_message(const std::string& name) {
  std::vector<std::string> names;
  for (const Command& c : kCommands) names.emplace_back(c.name);
  return "unknown command '" + printable(name, 80) + "'" + did_you_mean(name, names);
}

void print_usage(std::FILE* out) {
  std::fprintf(out, "usage: posemend COMMAND [options]   (posemend COMMAND --help for its options)\n\ncommands:\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
}

Args::Args(int argc, char** argv, std::vector<std::string> value_options, std::vector<std::string> flag_options,
           std::vector<std::string> multi_options) {
  auto contains = [](const std::vector<std::string>& v, const std::string& s) {
    for (const auto& x : v)
      if (x == s) return true;
    return false;
  };
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      values_["--help"];
      continue;
    }
    if (a.rfind("--", 0) == 0 && a.size() > 2) {
      std::string value;
      bool inline_value = false;
      if (const auto eq = a.find('='); eq != std::string::npos) {
        value = a.substr(eq + 1);
        a = a.substr(0, eq);
        inline_value = true;
      }
      if (contains(flag_options, a)) {
        if (inline_value) throw UsageError(a + " takes no value");
        values_[a];
      } else if (contains(value_options, a)) {
        if (!inline_value) {
          if (i + 1 >= argc) throw UsageError(a + " needs a value");
          value = argv[++i];
        }
        values_[a] = {value};
      } else if (contains(multi_options, a)) {
        auto& v = values_[a];
        if (inline_value) v.push_back(value);
        while (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) v.emplace_back(argv[++i]);
        if (v.empty()) throw UsageError(a + " needs at least one value");
      } else {
        std::vector<std::string> known = {"--help"};
        for (const auto* list : {&value_options, &flag_options, &multi_options}) known.insert(known.end(), list->begin(), list->end());
        throw UsageError("unknown option '" + printable(a, 80) + "'" + did_you_mean(a, known));
      }
    } else {
      positional_.push_back(a);
    }
  }
}

bool Args::has(const std::string& key) const { return values_.count(key) != 0; }

std::string Args::get(const std::string& key, const std::string& fallback) const {
  const auto it = values_.find(key);
  return it == values_.end() || it->second.empty() ? fallback : it->second.front();
}

std::string Args::required(const std::string& key) const {
  if (!has(key)) throw UsageError("missing required option " + key);
  return get(key);
}

double Args::get_double(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  const std::string s = get(key);
  double v = 0;
  if (!parse_finite_double(s, v)) {
    double probe = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), probe);
    const bool non_finite = !s.empty() && ec == std::errc() && ptr == s.data() + s.size();
    throw UsageError(key + ": '" + printable(s) + "' is " + (non_finite ? "not finite" : "not a number") + ", expected a finite number");
  }
  return v;
}

double Args::get_double(const std::string& key, double fallback, double lo, double hi, const char* unit) const {
  const double v = get_double(key, fallback);
  if (has(key) && !(v >= lo && v <= hi)) throw UsageError(key + ": " + limits::out_of_range("value", v, lo, hi, unit));
  return v;
}

long Args::get_int(const std::string& key, long fallback) const {
  if (!has(key)) return fallback;
  const std::string s = get(key);
  long v = 0;
  const char* first = s.data();
  const char* last = s.data() + s.size();
  if (first != last && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, v);
  if (ec == std::errc::result_out_of_range) throw UsageError(key + ": '" + printable(s) + "' is out of range for an integer");
  if (first == last || ec != std::errc() || ptr != last) throw UsageError(key + ": '" + printable(s) + "' is not an integer");
  return v;
}

long Args::get_int(const std::string& key, long fallback, long lo, long hi) const {
  const long v = get_int(key, fallback);
  if (has(key) && (v < lo || v > hi))
    throw UsageError(key + ": " + std::to_string(v) + " is out of range, expected " + std::to_string(lo) + " to " + std::to_string(hi));
  return v;
}

double Args::fps(double fallback) const {
  return get_double("--fps", fallback, limits::kMinRateHz, limits::kMaxRateHz, "Hz");
}

double Args::bvh_units(double fallback) const {
  return get_double("--bvh-units", fallback, limits::kMinMetresPerUnit, limits::kMaxMetresPerUnit, "metres per BVH unit");
}

const std::vector<std::string>& Args::values(const std::string& key) const {
  static const std::vector<std::string> kEmpty;
  const auto it = values_.find(key);
  return it == values_.end() ? kEmpty : it->second;
}

}  // namespace posemend::cli
