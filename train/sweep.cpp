#include "train/sweep.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/h5.h"
#include "core/text.h"
#include "infer/model_file.h"
#include "mocap/limits.h"
#include "mocap/pose_csv.h"
#include "nn/threads.h"
#include "train/prepare.h"
#include "train/svg_chart.h"

namespace posemend {


namespace fs = std::filesystem;

namespace {


void say(const std::string& s) {
  std::printf("%s\n", s.c_str());
  std::fflush(stdout);
}

// RFC 6901: a key as one token of a JSON pointer.
std::string escape_token(const std::string& key) {
  std::string out;
  for (const char ch : key) {
    if (ch == '~') out += "~0";
    else if (ch == '/') out += "~1";
    else out += ch;
  }
  return out;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string out;
  for (const auto& s : v) {
    if (!out.empty()) out += sep;
    out += s;
  }
  return out;
}

[[noreturn]] void fail_at(const std::string& file, const std::string& path, const std::string& message) {
  throw InputError({file, 0, 0}, path + ": " + message);
}

// Checks that `ptr` names a key or a section of the train config (as listed by its reference).
void check_pointer(const std::string& ptr, const ConfigReference& train_ref, const std::string& file, const std::string& where) {
  if (ptr.empty() || ptr[0] != '/')
    fail_at(file, where, "expected a JSON pointer into the train config such as \"/model/width\", got \"" + ptr + "\"");
  for (const auto& e : train_ref.entries)
    if (e.path == ptr || e.path.rfind(ptr + "/", 0) == 0) return;
  // Name what the parent section does have.
  const std::string parent = ptr.substr(0, ptr.rfind('/'));
  std::set<std::string> keys;
  for (const auto& e : train_ref.entries) {
    if (e.path.rfind(parent + "/", 0) != 0) continue;
    const std::string rest = e.path.substr(parent.size() + 1);
    keys.insert(rest.substr(0, rest.find('/')));
  }
  std::string message = "\"" + ptr + "\" is not a key of the train config";
  if (!keys.empty())
    message += std::string("; ") + (parent.empty() ? "/" : parent) + " has " + join(std::vector<std::string>(keys.begin(), keys.end()), ", ");
  else
    message += " (see posemend train --print-config)";
  fail_at(file, where, message);
}

// A value as it appears in a point name.
std::string value_text(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string safe_name(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '.' || ch == '_' ||
                    ch == '-' || ch == '+' || ch == '=';
    out += ok ? ch : '-';
  }
  return out;
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (const char ch : s) {
    h ^= static_cast<unsigned char>(ch);
    h *= 1099511628211ull;
  }
  return h;
}

// The label of each pointer in names: its last token, or the whole pointer with dots when two
// pointers of the sweep end alike.
std::map<std::string, std::string> pointer_labels(const std::vector<std::string>& pointers) {
  std::map<std::string, int> count;
  auto last = [](const std::string& p) { return p.substr(p.rfind('/') + 1); };
  for (const auto& p : pointers) ++count[last(p)];
  std::map<std::string, std::string> out;
  for (const auto& p : pointers) {
    if (count[last(p)] == 1) {
      out[p] = last(p);
    } else {
      std::string s = p.substr(1);
      std::replace(s.begin(), s.end(), '/', '.');
      out[p] = s;
    }
  }
  return out;
}

std::string point_name(const nlohmann::json& overrides, const std::map<std::string, std::string>& labels) {
  std::vector<std::string> parts;
  for (auto it = overrides.begin(); it != overrides.end(); ++it) parts.push_back(labels.at(it.key()) + "=" + value_text(it.value()));
  if (parts.empty()) return "base";
  std::string name = safe_name(join(parts, "_"));
  if (name.size() > 120) name = name.substr(0, 100) + strprintf("-%016llx", static_cast<unsigned long long>(fnv1a(name)));
  return name;
}

// The resolved config without the thread count (which does not change what is trained, beyond
// GEMM rounding, and is divided among the jobs of each run).
nlohmann::json without_threads(nlohmann::json j) {
  if (j.is_object()) j.erase("threads");
  return j;
}

TrainConfig resolve_with_threads(const SweepPoint& p, int threads, const std::string& file) {
  nlohmann::json j = p.train_json;
  j["threads"] = threads;
  return TrainConfig::from_json(&j, file);
}

std::string last_lines(const std::string& path, int n) {
  std::string text;
  try {
    text = read_text_file(path);
  } catch (const std::exception&) {
    return "";
  }
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (const auto cr = line.rfind('\r'); cr != std::string::npos) line = line.substr(cr + 1);  // progress bars
    if (!line.empty()) lines.push_back(line);
  }
  const std::size_t first = lines.size() > static_cast<std::size_t>(n) ? lines.size() - static_cast<std::size_t>(n) : 0;
  return join(std::vector<std::string>(lines.begin() + static_cast<std::ptrdiff_t>(first), lines.end()), "\n");
}

// Sum of the `seconds` column of metrics.csv: the time spent in epochs, folds and final model.
double metrics_seconds(const std::string& path) {
  const std::string text = read_text_file(path);
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // header
  double sum = 0;
  while (std::getline(in, line)) {
    const auto comma = line.rfind(',');
    if (comma == std::string::npos) continue;
    double v = 0;
    const char* first = line.data() + comma + 1;
    const char* end = line.data() + line.size();
    if (std::from_chars(first, end, v).ec == std::errc()) sum += v;
  }
  return sum;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (const char ch : s) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}

std::string thousands(long v) {
  // Appended digit by digit (GCC 12 warns falsely, -Wrestrict, on std::string::insert here), from
  // the magnitude as unsigned so that the most negative long has one too.
  const unsigned long magnitude = v < 0 ? 0UL - static_cast<unsigned long>(v) : static_cast<unsigned long>(v);
  const std::string digits = std::to_string(magnitude);
  std::string s = v < 0 ? "-" : "";
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) s += ',';
    s += digits[i];
  }
  return s;
}


// Checks the grid's shape (pointers into the train config, non-empty arrays) and that its
// cartesian product has at most kMaxSweepPoints points, before anything is expanded: the product
// is computed with overflow checks, so an astronomically large grid is refused at once instead of
// hanging.
void check_grid_size(const nlohmann::json& grid, const ConfigReference& train_ref, const std::string& file) {
  std::uint64_t product = 1;
  bool overflow = false;
  double approx = 1;
  std::vector<std::string> sizes;
  for (auto it = grid.begin(); it != grid.end(); ++it) {
    const std::string where = "/grid/" + escape_token(it.key());
    check_pointer(it.key(), train_ref, file, where);
    if (!it.value().is_array() || it.value().empty())
      fail_at(file, where, "expected a non-empty array of values, got " + printable(it.value().dump(), 80));
    const std::uint64_t n = it.value().size();
    overflow = overflow || __builtin_mul_overflow(product, n, &product);
    approx *= static_cast<double>(n);
    sizes.push_back(std::to_string(n));
  }
  if (overflow || product > kMaxSweepPoints)
    fail_at(file, "/grid",
            (overflow ? strprintf("the product of the value counts (%s) is about %.3g points", join(sizes, " x ").c_str(), approx)
                      : strprintf("the product of the value counts (%s) is %s points", join(sizes, " x ").c_str(),
                                  thousands(static_cast<long>(product)).c_str())) +
                strprintf(", more than a sweep may have (%zu); use fewer values, or a list of points", kMaxSweepPoints));
}

// A point before it is resolved: the overrides, where the point is in the sweep config, and per
// override where its value is (errors name that place).
struct RawPoint {
  std::string where;
  nlohmann::json overrides = nlohmann::json::object();
  std::map<std::string, std::string> value_path;
};

// The base train config: `base` inline, `base_file` (relative to the sweep file's folder, its
// path written back into c.base_file), or the defaults; each checked as a train config, and the
// sweep's folds set in it.
nlohmann::json read_base(const nlohmann::json& j, const std::string& file, SweepConfig& c) {
  nlohmann::json base = nlohmann::json::object();
  const bool has_base = j.contains("base");
  if (has_base && !c.base_file.empty()) fail_at(file, "/base_file", "give base or base_file, not both");
  if (has_base) {
    base = j.at("base");
    if (!base.is_object()) fail_at(file, "/base", "expected an object (a train config), got " + base.dump());
    try {
      TrainConfig::from_json(&base, file);
    } catch (const InputError& e) {
      throw InputError({file, 0, 0}, "/base" + e.message());
    }
  } else if (!c.base_file.empty()) {
    fs::path p(c.base_file);
    if (p.is_relative()) p = fs::path(file).parent_path() / p;
    c.base_file = p.string();
    base = read_json_file(c.base_file);
    TrainConfig::from_json(&base, c.base_file);  // its errors name the base file
  }
  if (c.folds > 0) {
    if (!base.contains("cross_validation") || base["cross_validation"].is_null()) base["cross_validation"] = nlohmann::json::object();
    base["cross_validation"]["folds"] = c.folds;
  }
  return base;
}

// Every combination of the grid's values (keys in sorted order; the first varies slowest).
std::vector<RawPoint> expand_grid(const nlohmann::json& grid, const ConfigReference& train_ref, const std::string& file,
                                  std::set<std::string>& pointers) {
  if (!grid.is_object() || grid.empty()) fail_at(file, "/grid", "expected an object of JSON pointer -> array of values, got " + grid.dump());
  check_grid_size(grid, train_ref, file);
  std::vector<RawPoint> raws = {{"/grid", nlohmann::json::object(), {}}};
  for (auto it = grid.begin(); it != grid.end(); ++it) {
    const std::string where = "/grid/" + escape_token(it.key());
    for (std::size_t a = 0; a < it.value().size(); ++a)
      for (std::size_t b = 0; b < a; ++b)
        if (it.value()[a] == it.value()[b]) fail_at(file, where + "/" + std::to_string(a), "the same value as " + where + "/" + std::to_string(b));
    pointers.insert(it.key());
    std::vector<RawPoint> next;
    for (const RawPoint& r : raws)
      for (std::size_t i = 0; i < it.value().size(); ++i) {
        RawPoint x = r;
        x.overrides[it.key()] = it.value()[i];
        x.value_path[it.key()] = where + "/" + std::to_string(i);
        next.push_back(std::move(x));
      }
    raws = std::move(next);
  }
  return raws;
}

// The points of a `points` list, each an object of JSON pointer -> value.
std::vector<RawPoint> read_point_list(const nlohmann::json& points, const ConfigReference& train_ref, const std::string& file,
                                      std::set<std::string>& pointers) {
  if (!points.is_array() || points.empty())
    fail_at(file, "/points", "expected a non-empty array of objects of JSON pointer -> value, got " + points.dump());
  if (points.size() > kMaxSweepPoints)
    fail_at(file, "/points", strprintf("%zu points, more than a sweep may have (%zu); split it into several sweeps", points.size(), kMaxSweepPoints));
  std::vector<RawPoint> raws;
  for (std::size_t i = 0; i < points.size(); ++i) {
    RawPoint r;
    r.where = "/points/" + std::to_string(i);
    if (!points[i].is_object()) fail_at(file, r.where, "expected an object of JSON pointer -> value, got " + points[i].dump());
    for (auto it = points[i].begin(); it != points[i].end(); ++it) {
      const std::string where = r.where + "/" + escape_token(it.key());
      check_pointer(it.key(), train_ref, file, where);
      pointers.insert(it.key());
      r.overrides[it.key()] = it.value();
      r.value_path[it.key()] = where;
    }
    raws.push_back(std::move(r));
  }
  return raws;
}

// The point: its overrides applied to the base and the result read as a train config, whose
// errors are reported at the override that holds the bad value, when one does.
SweepPoint resolve_point(const RawPoint& r, const nlohmann::json& base, const std::map<std::string, std::string>& labels,
                         const std::string& file) {
  SweepPoint p;
  p.name = point_name(r.overrides, labels);
  p.where = r.where;
  p.overrides = r.overrides;
  const std::string here = r.where == "/grid" ? "/grid (point " + p.name + ")" : r.where;
  p.train_json = base;
  for (auto it = r.overrides.begin(); it != r.overrides.end(); ++it) {
    try {
      p.train_json[nlohmann::json::json_pointer(it.key())] = it.value();
    } catch (const nlohmann::json::exception& e) {
      fail_at(file, r.value_path.at(it.key()), std::string("cannot set ") + it.key() + " on the base: " + e.what());
    }
  }
  try {
    p.config = TrainConfig::from_json(&p.train_json, file);
  } catch (const InputError& e) {
    const std::string& m = e.message();
    const std::string train_path = m.substr(0, m.find(": "));
    std::string at = here;
    for (const auto& [ptr, path] : r.value_path)
      if (train_path == ptr || train_path.rfind(ptr + "/", 0) == 0) at = path;
    throw InputError({file, 0, 0}, at + ": " + m);
  }
  return p;
}

}  // namespace

SweepConfig SweepConfig::from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference) {
  SweepConfig c;
  c.file = file;
  ConfigReference local;
  ConfigReference* ref = reference != nullptr ? reference : &local;
  // base, grid and points are JSON read whole (their contents are checked below); the rest
  // through ConfigNode. Unknown keys are checked here against the whole set.
  static const std::vector<std::string> kKeys = {"base", "base_file", "data", "folds", "grid", "inference_calls", "jobs", "out", "points", "threads"};
  if (j != nullptr && !j->is_object()) fail_at(file, "/", "expected an object, got " + j->dump());
  if (j != nullptr)
    for (auto it = j->begin(); it != j->end(); ++it)
      if (std::find(kKeys.begin(), kKeys.end(), it.key()) == kKeys.end())
        fail_at(file, "/" + escape_token(it.key()), "unknown key, expected one of " + join(kKeys, ", "));
  nlohmann::json scalars = j != nullptr ? *j : nlohmann::json::object();
  for (const char* k : {"base", "grid", "points"}) scalars.erase(k);
  ConfigNode root(j != nullptr ? &scalars : nullptr, file, "", ref);
  ref->entries.push_back({"/base", nlohmann::json::object(), "the base train config, inline (or base_file; neither: the defaults)"});
  c.base_file = root.string("base_file", "", "the base train config file, relative to the sweep file's folder (or base, inline)");
  c.data = root.string("data", "", "prepared HDF5 file, relative to the working directory (--data overrides)");
  c.out = root.string("out", "runs/sweep", "output folder, relative to the working directory (--out overrides)");
  c.folds = static_cast<int>(root.integer("folds", 0, "cross_validation.folds of every point (0: the base's)", 0, 1000));
  if (c.folds == 1) root.fail("folds", "expected 0 (the base's) or an integer in [2, 1000], got 1");
  c.jobs = static_cast<int>(root.integer("jobs", 1, "points trained at once (--jobs overrides); 1: in this process, more: child processes", 1, limits::kMaxJobs));
  c.threads = static_cast<int>(root.integer("threads", 0, "threads of the whole sweep (0: every core), divided among the jobs unless a point sets threads", 0, limits::kMaxThreads));
  c.inference_calls = root.integer("inference_calls", 2000, "forward passes (batch 1, one thread) timed per point; the median is reported", 1, 100000000);
  ref->entries.push_back({"/grid", nlohmann::json::object(), "JSON pointer into the train config -> array of values: every combination is a point"});
  ref->entries.push_back({"/points", nlohmann::json::array(), "or: a list of objects of JSON pointer -> value, one per point"});
  root.finish();
  if (j == nullptr) return c;

  const nlohmann::json base = read_base(*j, file, c);
  const bool has_grid = j->contains("grid"), has_points = j->contains("points");
  if (has_grid && has_points) fail_at(file, "/points", "give grid or points, not both");
  if (!has_grid && !has_points)
    fail_at(file, "/grid", "missing: give grid (JSON pointer -> array of values) or points (an array of objects of JSON pointer -> value)");
  ConfigReference train_ref;
  TrainConfig::from_json(nullptr, "defaults", &train_ref);
  std::set<std::string> pointers;
  const std::vector<RawPoint> raws =
      has_grid ? expand_grid(j->at("grid"), train_ref, file, pointers) : read_point_list(j->at("points"), train_ref, file, pointers);
  c.pointers.assign(pointers.begin(), pointers.end());
  const auto labels = pointer_labels(c.pointers);
  std::map<std::string, std::string> where_of_name;
  for (const RawPoint& r : raws) {
    SweepPoint p = resolve_point(r, base, labels, file);
    const std::string here = r.where == "/grid" ? "/grid (point " + p.name + ")" : r.where;
    const auto [it, inserted] = where_of_name.emplace(p.name, here);
    if (!inserted) fail_at(file, here, "gives the point name " + p.name + " of " + it->second + " again: points must differ");
    c.points.push_back(std::move(p));
  }
  return c;
}

double median_single_pose_seconds(const nn::Model& model, long calls) {
  const nn::ScopedThreads one_thread(1);
  nn::Workspace ws;
  nn::Matrix x(model.inputs(), 1);
  for (nn::Index i = 0; i < x.rows(); ++i) x(i, 0) = static_cast<float>(std::sin(0.37 * static_cast<double>(i)));
  volatile float sink = 0;
  for (int i = 0; i < 20; ++i) sink = sink + nn::forward(model, x, ws)(0, 0);
  std::vector<double> t(static_cast<std::size_t>(std::max(1L, calls)));
  for (double& s : t) {
    const auto t0 = std::chrono::steady_clock::now();
    const float y = nn::forward(model, x, ws)(0, 0);
    const auto t1 = std::chrono::steady_clock::now();
    sink = sink + y;
    s = std::chrono::duration<double>(t1 - t0).count();
  }
  std::nth_element(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(t.size() / 2), t.end());
  return t[t.size() / 2];
}

std::string leaderboard_csv(const std::vector<SweepResult>& results, const std::vector<std::string>& pointers) {
  std::string s = "rank,name,status,val_mae_mean,val_mae_std,folds,params,train_seconds,infer_us,threads";
  for (const auto& p : pointers) s += "," + csv_field(p);
  s += '\n';
  int rank = 0;
  for (const auto& r : results) {
    if (r.finished)
      s += strprintf("%d,%s,%s,%.8g,%.8g,%d,%ld,%.3f,%.3f,%d", ++rank, csv_field(r.name).c_str(), r.status.c_str(), r.val_mae_mean, r.val_mae_std, r.folds,
               r.params, r.train_seconds, r.infer_us, r.threads);
    else
      s += strprintf(",%s,%s,,,,,,,", csv_field(r.name).c_str(), r.status.c_str());
    for (const auto& p : pointers) {
      s += ',';
      if (r.overrides.contains(p)) s += csv_field(value_text(r.overrides[p]));
    }
    s += '\n';
  }
  return s;
}

std::string leaderboard_markdown(const std::vector<SweepResult>& results, const SweepConfig& config) {
  std::string s = "# Sweep leaderboard\n\n";
  s += strprintf("Data `%s`, %zu points%s. Sorted by mean validation MAE over the cross-validation folds (± their standard deviation). "
           "Training time: the sum of the epochs' seconds (folds and final model) on the point's threads. "
           "Inference: the median of %ld calls of `nn::forward` on one pose (batch 1) on one thread.\n\n",
           config.data.c_str(), results.size(), config.base_file.empty() ? "" : (", base `" + config.base_file + "`").c_str(),
           config.inference_calls);
  s += "| rank | point | val MAE | ± std | folds | parameters | training | inference (µs) | threads |\n";
  s += "|---:|---|---:|---:|---:|---:|---:|---:|---:|\n";
  int rank = 0;
  std::string others;
  for (const auto& r : results) {
    if (!r.finished) {
      std::string m = r.message;
      std::replace(m.begin(), m.end(), '\n', ' ');
      others += "- `" + r.name + "`: " + r.status + (m.empty() ? "" : ": " + m) + "\n";
      continue;
    }
    s += strprintf("| %d | `%s` | %.5f | %.5f | %d | %s | %.*f s | %.1f | %d |\n", ++rank, r.name.c_str(), r.val_mae_mean, r.val_mae_std, r.folds,
             thousands(r.params).c_str(), r.train_seconds < 10 ? 2 : 1, r.train_seconds, r.infer_us, r.threads);
  }
  if (!others.empty()) s += "\nNot finished:\n\n" + others;
  return s;
}

std::string mae_vs_params_svg(const std::vector<SweepResult>& all) {
  std::vector<svg::Point> points;
  for (const auto& r : all)
    if (r.finished && r.params > 0)
      points.push_back({static_cast<double>(r.params), r.val_mae_mean, r.val_mae_std, r.name,
                        strprintf("%s: %.5f ± %.5f, %s parameters", r.name.c_str(), r.val_mae_mean, r.val_mae_std,
                                  thousands(r.params).c_str())});
  return svg::scatter_chart("validation MAE against parameters", "parameters (log scale)",
                            "validation MAE (mean ± std over folds)", points, true);
}

namespace {

// What to do with one point in this run.
struct Plan {
  std::size_t index = 0;
  std::string dir;
  TrainConfig config;
  bool resume = false;
};

struct Child {
  pid_t pid = -1;
  Plan plan;
  std::chrono::steady_clock::time_point start;
};

// A point's cv.json as the leaderboard reads it: mean and std finite and >= 0, k >= 2. Throws
// InputError naming the file and the key (a hand-edited or foreign cv.json is user data).
struct CvSummary {
  double mean = 0, std = 0;
  int folds = 0;
};

CvSummary read_cv(const std::string& path) {
  const nlohmann::json cv = read_json_file(path);
  ConfigNode node(&cv, path, "", nullptr);
  auto require = [&](const char* key) {
    if (!node.has(key)) node.fail(key, "missing (not the cv.json of posemend train)");
  };
  CvSummary s;
  for (const char* key : {"mean_val_mae", "std_val_mae", "k"}) require(key);
  s.mean = node.number("mean_val_mae", 0, "", 0, 1e300);
  s.std = node.number("std_val_mae", 0, "", 0, 1e300);
  s.folds = static_cast<int>(node.integer("k", 0, "", 2, 1000));
  return s;
}

// The thread count a resolved train config names (0: every core, or not said).
int threads_of(const nlohmann::json& config) {
  if (!config.is_object() || !config.contains("threads")) return 0;
  const nlohmann::json& t = config.at("threads");
  return t.is_number_integer() && t.get<long>() >= 0 && t.get<long>() <= limits::kMaxThreads ? static_cast<int>(t.get<long>()) : 0;
}

// Reads the results of a finished point into r (r.finished stays false when they are not there).
void read_results(SweepResult& r, const SweepConfig& c) {
  try {
    const CvSummary cv = read_cv(r.dir + "/cv.json");
    const ModelFile m = load_model(r.dir + "/model.h5");
    r.val_mae_mean = cv.mean;
    r.val_mae_std = cv.std;
    r.folds = cv.folds;
    r.params = static_cast<long>(m.model.parameter_count());
    r.threads = m.training.contains("config") ? threads_of(m.training.at("config")) : 0;
    r.train_seconds = metrics_seconds(r.dir + "/metrics.csv");
    r.infer_us = 1e6 * median_single_pose_seconds(m.model, c.inference_calls);
    r.finished = true;
  } catch (const std::exception& e) {
    r.status = "failed";
    r.message = std::string("cannot read its results: ") + e.what();
  }
}

// What the sweep does with a point it found on disk.
enum class PointAction { fresh, resume, skip, failed };

std::string point_tag(const SweepConfig& c, std::size_t i) {
  return strprintf("[%zu/%zu] %s", i + 1, c.points.size(), c.points[i].name.c_str());
}

// The action for point i from what its folder holds: a finished run of the same config and data is
// skipped, an unfinished one of the same config resumed (with its own thread count, in
// *resume_threads), an unfinished one of another config is a failure (user data is never replaced
// silently), and anything else is trained afresh. Fills r's name, dir and, when skipped or
// failed, its status and message.
PointAction classify_point(const SweepConfig& c, std::size_t i, const std::string& data_hash, SweepResult& r,
                           int* resume_threads, bool speak) {
  auto tell = [&](const std::string& s) {
    if (speak) say(s);
  };
  const SweepPoint& p = c.points[i];
  r.name = p.name;
  r.dir = (fs::path(c.out) / p.name).string();
  r.overrides = p.overrides;
  const bool has_checkpoint = fs::exists(r.dir + "/checkpoint.h5");
  const nlohmann::json want = without_threads(p.config.resolved);
  if (!has_checkpoint && fs::exists(r.dir + "/cv.json") && fs::exists(r.dir + "/model.h5")) {
    bool same = false;
    try {
      const ModelFile m = load_model(r.dir + "/model.h5");
      same = m.training.contains("config") && without_threads(m.training.at("config")) == want && m.training.contains("data_hash") &&
             m.training.at("data_hash").is_string() && m.training.at("data_hash").get_ref<const std::string&>() == data_hash;
    } catch (const std::exception&) {
    }
    if (same) {
      r.status = "skipped";
      tell(point_tag(c, i) + ": skipped: " + r.dir + " holds a finished run of the same config and data");
      return PointAction::skip;
    }
    tell(point_tag(c, i) + ": the finished run in " + r.dir + " has another config or data: training it again");
    return PointAction::fresh;
  }
  if (!has_checkpoint) return PointAction::fresh;
  try {
    const nlohmann::json had = read_json_file(r.dir + "/config.json");
    if (without_threads(had) == want) {
      *resume_threads = threads_of(had);
      return PointAction::resume;
    }
  } catch (const std::exception&) {
  }
  r.status = "failed";
  r.message = r.dir + " holds an unfinished run of another config; remove the folder (or choose another --out) to train this point";
  tell(point_tag(c, i) + ": failed: " + r.message);
  return PointAction::failed;
}

// The points to train, each with its thread count: its own, the resumed run's, or the cores
// divided among the jobs that run at once (at most max_jobs; *jobs: how many). `speak`: say what
// is found (one MPI rank does).
std::vector<Plan> plan_sweep(const SweepConfig& c, const std::string& data_hash, std::vector<SweepResult>& results, int max_jobs, int* jobs,
                             bool speak) {
  const std::size_t n = c.points.size();
  std::vector<PointAction> action(n);
  std::vector<int> resume_threads(n, 0);
  for (std::size_t i = 0; i < n; ++i) action[i] = classify_point(c, i, data_hash, results[i], &resume_threads[i], speak);
  auto count = [&](PointAction a) { return static_cast<std::size_t>(std::count(action.begin(), action.end(), a)); };
  const std::size_t to_train = count(PointAction::fresh) + count(PointAction::resume);
  *jobs = static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(static_cast<std::size_t>(max_jobs), to_train)));
  const int cores = c.threads > 0 ? c.threads : nn::available_cpus();
  const int per_job = std::max(1, cores / *jobs);
  std::vector<Plan> plans;
  for (std::size_t i = 0; i < n; ++i) {
    if (action[i] != PointAction::fresh && action[i] != PointAction::resume) continue;
    Plan plan;
    plan.index = i;
    plan.dir = results[i].dir;
    plan.resume = action[i] == PointAction::resume;
    const int own = c.points[i].config.threads;
    const int threads = plan.resume ? resume_threads[i] : own > 0 ? own : per_job;
    plan.config = resolve_with_threads(c.points[i], threads, c.file);
    plans.push_back(std::move(plan));
  }
  if (speak)
    say(strprintf("sweep: %zu to train (%zu to resume), %zu skipped, %zu failed; %d at a time", plans.size(), count(PointAction::resume),
                  count(PointAction::skip), count(PointAction::failed), *jobs));
  return plans;
}

// The state the two ways of running share: the results, the summary and the progress lines.
struct SweepRun {
  const SweepConfig& c;
  const SweepOptions& o;
  std::vector<SweepResult>& results;
  SweepSummary& summary;

  void finished(std::size_t i, double seconds) const {
    std::string mae;
    try {
      const CvSummary cv = read_cv(results[i].dir + "/cv.json");
      mae = strprintf(", validation MAE %.5f +- %.5f", cv.mean, cv.std);
    } catch (const std::exception&) {
    }
    say(point_tag(c, i) + strprintf(": %s in %.1fs%s", results[i].status.c_str(), seconds, mae.c_str()));
  }
  void failed(std::size_t i, const std::string& message) const {
    results[i].status = "failed";
    results[i].message = message;
    say(point_tag(c, i) + ": failed: " + message);
  }
  void interrupted(std::size_t i) const {
    results[i].status = "interrupted";
    results[i].message = "continue with the same sweep command (it resumes)";
    summary.interrupted = true;
  }
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// One point after another in this process (--jobs 1).
void run_in_process(const std::vector<Plan>& plans, const SweepRun& run) {
  bool stopped = false;  // a point was interrupted: the rest wait for the next run
  for (const Plan& plan : plans) {
    SweepResult& r = run.results[plan.index];
    if (stopped || run.o.stop.requested()) {
      r.status = "pending";
      continue;
    }
    say(point_tag(run.c, plan.index) +
        strprintf(": %s (%d thread%s)", plan.resume ? "resuming" : "training", plan.config.threads, plan.config.threads == 1 ? "" : "s"));
    const auto t0 = std::chrono::steady_clock::now();
    try {
      const TrainSummary s = train_model(plan.config, run.c.data, plan.dir, plan.resume, run.o.progress, run.o.stop);
      if (s.interrupted) {
        run.interrupted(plan.index);
        stopped = true;
        continue;
      }
      r.status = plan.resume ? "resumed" : "trained";
      run.finished(plan.index, seconds_since(t0));
    } catch (const std::exception& e) {
      run.failed(plan.index, e.what());
    }
  }
}

// Starts `posemend train` for the plan in a child process, its output in PLAN/sweep.out, and adds
// it to `running`; a point that cannot be started is marked failed.
void start_child(const Plan& plan, const std::string& exe, const SweepRun& run, std::vector<Child>& running) {
  try {
    fs::create_directories(plan.dir);
    write_file_atomically(plan.dir + "/config.json", plan.config.resolved.dump(2) + "\n");
  } catch (const std::exception& e) {
    run.failed(plan.index, e.what());
    return;
  }
  // Everything the child needs is built before fork: after it only async-signal-safe calls.
  std::vector<std::string> args = {exe, "train", "--config", plan.dir + "/config.json", "--data", run.c.data, "--out", plan.dir, "--quiet"};
  // Not resumed: the plan trains the point afresh, over a finished run of another config too.
  args.emplace_back(plan.resume ? "--resume" : "--force");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = plan.dir + "/sweep.out";
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    run.failed(plan.index, "cannot create " + log);
    return;
  }
  say(point_tag(run.c, plan.index) + strprintf(": %s in a child process (%d thread%s; output in %s)", plan.resume ? "resuming" : "training",
                                               plan.config.threads, plan.config.threads == 1 ? "" : "s", log.c_str()));
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(fd);
  if (pid < 0) {
    run.failed(plan.index, "fork failed");
    return;
  }
  running.push_back({pid, plan, std::chrono::steady_clock::now()});
}

// Records how a child that ended did: exit 0 trained, 130 interrupted (checkpoint saved), else
// failed with the end of its output.
void child_ended(const Child& ch, pid_t got, int status, const SweepRun& run) {
  SweepResult& r = run.results[ch.plan.index];
  if (got > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    r.status = ch.plan.resume ? "resumed" : "trained";
    run.finished(ch.plan.index, seconds_since(ch.start));
  } else if (got > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 130) {
    run.interrupted(ch.plan.index);
    say(point_tag(run.c, ch.plan.index) + ": interrupted (checkpoint saved)");
  } else {
    const std::string why = got < 0 ? std::string("lost the child process")
                            : WIFSIGNALED(status) ? strprintf("killed by signal %d", WTERMSIG(status))
                                                  : strprintf("exit status %d", WEXITSTATUS(status));
    const std::string tail = last_lines(ch.plan.dir + "/sweep.out", 3);
    r.status = "failed";
    r.message = why + (tail.empty() ? "" : ": " + tail);
    say(point_tag(run.c, ch.plan.index) + ": failed (" + why + "); the end of " + ch.plan.dir + "/sweep.out:\n" + tail);
  }
}

// Up to `jobs` points at once, each `posemend train` in a child process (--jobs > 1). A stop
// request starts no new point and forwards SIGINT to the running ones, which checkpoint.
void run_in_children(const std::vector<Plan>& plans, int jobs, const SweepRun& run) {
  // /proc/self/exe resolved here: the binary this process runs (the posemend tool itself).
  const std::string exe =
      run.o.executable.empty() || run.o.executable == "/proc/self/exe" ? fs::read_symlink("/proc/self/exe").string() : run.o.executable;
  std::vector<Child> running;
  std::size_t next = 0;
  bool forwarded = false;
  while (next < plans.size() || !running.empty()) {
    const bool stop = run.o.stop.requested();
    while (!stop && running.size() < static_cast<std::size_t>(jobs) && next < plans.size())
      start_child(plans[next++], exe, run, running);
    if (stop) {
      if (!forwarded)
        for (const Child& ch : running) ::kill(ch.pid, SIGINT);  // they checkpoint and exit 130
      forwarded = true;
      for (; next < plans.size(); ++next) run.results[plans[next].index].status = "pending";
    }
    for (std::size_t k = 0; k < running.size();) {
      int status = 0;
      const pid_t got = ::waitpid(running[k].pid, &status, WNOHANG);
      if (got == 0 || (got < 0 && errno == EINTR)) {
        ++k;
        continue;
      }
      const Child ch = running[k];
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
      child_ended(ch, got, status, run);
    }
    if (!running.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// The run step of a sweep: trains the planned points and records how each went in the results.
class PointRunner {
 public:
  virtual ~PointRunner() = default;
  virtual void run(const std::vector<Plan>& plans, const SweepRun& run) const = 0;
};

// --jobs 1: one point after another in this process.
class InProcessRunner final : public PointRunner {
 public:
  void run(const std::vector<Plan>& plans, const SweepRun& r) const override { run_in_process(plans, r); }
};

// --jobs N: up to N `posemend train` child processes at once.
class ChildProcessRunner final : public PointRunner {
 public:
  explicit ChildProcessRunner(int jobs) : jobs_(jobs) {}
  void run(const std::vector<Plan>& plans, const SweepRun& r) const override { run_in_children(plans, jobs_, r); }

 private:
  int jobs_;
};

// --runner mpi: plan k (in plan order, the same on every rank) is trained in-process on rank
// k % N; then rank 0 gathers how every point went (the point folders, on a file system every rank
// sees, hold the results the leaderboard reads).
class MpiRunner final : public PointRunner {
 public:
  explicit MpiRunner(const MpiComm& comm) : comm_(comm) {}
  void run(const std::vector<Plan>& plans, const SweepRun& r) const override {
    comm_.barrier();  // every rank has classified the folders before any trains into one
    if (comm_.rank() == 0)
      say(strprintf("sweep: the points spread over %d MPI ranks (the k-th to train on rank k %% %d)", comm_.size(), comm_.size()));
    std::vector<Plan> mine;
    for (std::size_t k = 0; k < plans.size(); ++k)
      if (static_cast<int>(k % static_cast<std::size_t>(comm_.size())) == comm_.rank()) mine.push_back(plans[k]);
    run_in_process(mine, r);
    nlohmann::json done = nlohmann::json::array();
    for (const Plan& p : mine) done.push_back({p.index, r.results[p.index].status, r.results[p.index].message});
    const std::vector<std::string> all = comm_.gather_to_root(done.dump());
    for (std::size_t rank = 1; rank < all.size(); ++rank)
      for (const nlohmann::json& e : nlohmann::json::parse(all[rank])) {
        SweepResult& x = r.results.at(e.at(0).get<std::size_t>());
        x.status = e.at(1).get<std::string>();
        x.message = e.at(2).get<std::string>();
        if (x.status == "interrupted") r.summary.interrupted = true;
      }
  }

 private:
  const MpiComm& comm_;
};

// Reads every finished point's results (those skipped too, timed now that no training runs) and
// writes the leaderboard (CSV, Markdown, the MAE-against-parameters chart) into the sweep folder.
void write_leaderboard(const SweepConfig& c, std::vector<SweepResult>& results, SweepSummary& summary) {
  for (SweepResult& r : results) {
    if (r.status == "trained" || r.status == "resumed" || r.status == "skipped") read_results(r, c);
    if (r.status == "failed") ++summary.failed;
  }
  std::vector<SweepResult> board = results;
  std::stable_sort(board.begin(), board.end(), [](const SweepResult& x, const SweepResult& y) {
    if (x.finished != y.finished) return x.finished;
    return x.finished && x.val_mae_mean < y.val_mae_mean;
  });
  write_file_atomically(c.out + "/leaderboard.csv", leaderboard_csv(board, c.pointers));
  const std::string md = leaderboard_markdown(board, c);
  write_file_atomically(c.out + "/leaderboard.md", md);
  write_file_atomically(c.out + "/mae_vs_params.svg", mae_vs_params_svg(board));
  std::printf("\n%s\nwrote %s/leaderboard.csv, leaderboard.md, mae_vs_params.svg\n", md.c_str(), c.out.c_str());
  std::fflush(stdout);
  summary.results = std::move(board);
}

}  // namespace

SweepSummary run_sweep(const SweepConfig& c, const SweepOptions& o) {
  SweepSummary summary;
  if (c.points.empty()) throw InputError({c.file, 0, 0}, "/grid: the sweep has no points");
  if (c.data.empty()) throw InputError({c.file, 0, 0}, "/data: no prepared data file: give data in the config or --data");
  {
    const h5::File f = h5::File::open_read(c.data);
    if (!f.has_attribute("/", "format") || f.string_attribute("/", "format") != "posemend-prepared")
      throw InputError({c.data, 0, 0}, "not a prepared posemend dataset; make one with posemend prepare");
  }
  const std::string data_hash = file_hash(c.data);
  const bool root = o.comm == nullptr || o.comm->rank() == 0;
  fs::create_directories(c.out);
  std::vector<SweepResult> results(c.points.size());
  if (root) say(strprintf("sweep: %zu points; data %s, out %s", c.points.size(), c.data.c_str(), c.out.c_str()));
  int jobs = 1;
  const std::vector<Plan> plans = plan_sweep(c, data_hash, results, o.comm != nullptr ? 1 : c.jobs, &jobs, root);
  const SweepRun run{c, o, results, summary};
  std::unique_ptr<PointRunner> runner;
  if (o.comm != nullptr) runner = std::make_unique<MpiRunner>(*o.comm);
  else if (jobs == 1) runner = std::make_unique<InProcessRunner>();
  else runner = std::make_unique<ChildProcessRunner>(jobs);
  runner->run(plans, run);
  if (o.stop.requested()) summary.interrupted = true;
  if (root) {
    write_leaderboard(c, results, summary);
  } else {  // rank 0 writes the leaderboard; this rank reports its own points
    summary.failed = static_cast<int>(std::count_if(results.begin(), results.end(), [](const SweepResult& r) { return r.status == "failed"; }));
    summary.results = std::move(results);
  }
  return summary;
}

}  // namespace posemend
