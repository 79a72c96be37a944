#include "train/report.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/json_config.h"
#include "core/text.h"
#include "mocap/kinect17.h"
#include "mocap/pose_csv.h"
#include "train/svg_chart.h"

namespace posemend {

namespace {

const char* const kNoises[] = {"both", "occlusions", "displacements"};
const char* const kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#d62728"};

// A file-name-safe form: lower-case letters and digits, runs of anything else as one '_'.
std::string slug(const std::string& s) {
  std::string o;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u)) o.push_back(static_cast<char>(std::tolower(u)));
    else if (o.empty() || o.back() != '_') o.push_back('_');
  }
  return o;
}

double val(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : std::nan(""); }

std::string cell(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

struct Metrics {
  std::map<std::string, std::vector<double>> epoch, train, val;
};

Metrics read_metrics(const std::string& path) {
  const std::string text = read_text_file(path);
  Metrics m;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1) {
      if (line.rfind("run,epoch,train_loss,val_loss", 0) != 0) throw InputError({path, 1, 1}, "not a posemend metrics.csv header");
      continue;
    }
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    if (f.size() < 4) throw InputError({path, n, 1}, "expected run,epoch,train_loss,val_loss,...");
    double e = 0, t = 0, v = std::nan("");
    if (!parse_finite_double(f[1], e) || !parse_finite_double(f[2], t)) throw InputError({path, n, 1}, "not a number");
    if (!f[3].empty() && !parse_finite_double(f[3], v)) throw InputError({path, n, 1}, "not a number");
    m.epoch[f[0]].push_back(e);
    m.train[f[0]].push_back(t);
    m.val[f[0]].push_back(v);
  }
  return m;
}

}  // namespace

namespace {
ReportSummary write_report_files(const std::string& evaluation_json, const std::vector<std::string>& run_dirs, const std::string& out_dir,
                                 std::vector<std::string>& written);
}  // namespace

ReportSummary write_report(const std::string& evaluation_json, const std::vector<std::string>& run_dirs, const std::string& out_dir) {
  // A report that fails half way (a missing metrics.csv, a full disk) leaves nothing behind:
  // the figures written so far are removed, and the folder too when this call created it.
  const bool existed = std::filesystem::exists(out_dir);
  std::vector<std::string> written;
  try {
    return write_report_files(evaluation_json, run_dirs, out_dir, written);
  } catch (...) {
    std::error_code ec;
    for (const std::string& f : written) std::filesystem::remove(f, ec);
    if (!existed) std::filesystem::remove(out_dir, ec);  // only if empty
    throw;
  }
}

namespace {

// One report being written: the evaluation (mutable: operator[] on a const json with a missing
// key is undefined behaviour, ASan: a read of freed memory; on a mutable one it reads as null,
// which the tables print as "-"), the markdown so far and the figures written so far.
struct ReportWriter {
  nlohmann::json ev;
  std::string out_dir;
  std::vector<std::string>& written;
  ReportSummary sum;
  std::ostringstream md;

  std::string figure(const std::string& name, const std::string& svg) {
    write_file_atomically(out_dir + "/" + name, svg);
    written.push_back(out_dir + "/" + name);
    sum.figures.push_back(name);
    return name;
  }
};

void header(ReportWriter& w, const std::string& evaluation_json) {
  nlohmann::json& ev = w.ev;
  std::ostringstream& md = w.md;
  md << "# posemend report\n\n";
  md << "Evaluation `" << evaluation_json << "` of `" << ev.value("data", std::string("?")) << "` (hash " << ev.value("data_hash", std::string("?"))
     << "), test split `" << ev.value("split", std::string("?")) << "`: " << ev.value("test_rows", 0L) << " rows in "
     << ev.value("test_sequences", 0) << " sequences.\n\n";
  md << "Models:\n\n";
  for (auto& m : ev["methods"])
    if (m.value("kind", std::string()) == "model") md << "- " << m["name"].get<std::string>() << ": `" << m.value("file", std::string()) << "` (hash " << m.value("hash", std::string()) << ")\n";
  md << "\n";
}

// Tables 2 and 4, and the physical units after decoding.
void error_tables(ReportWriter& w) {
  nlohmann::json& ev = w.ev;
  std::ostringstream& md = w.md;
  for (int t = 0; t < 2; ++t) {
    md << (t == 0 ? "## MAE over the 112 normalised features (the paper's Table 2)\n\n" : "## With the Savitzky-Golay filter (the paper's Table 4)\n\n");
    md << "| method | both | occlusions | displacements |\n|---|---|---|---|\n";
    for (auto& m : ev["methods"]) {
      const std::string kind = m.value("kind", std::string());
      if (kind == "baseline" && t == 1) continue;
      const char* key = t == 0 || kind == "input" ? "mae" : "mae_sg";
      if (!m["cells"]["both"][key].is_number()) continue;
      md << "| " << m["name"].get<std::string>();
      for (const char* n : kNoises) md << " | " << cell(val(m["cells"][n][key]), 4);
      md << " |\n";
    }
    md << "\n";
  }
  md << "## Physical units after decoding\n\nMPJPE over the 16 non-waist joints (mm; in brackets, on the occluded joints only), jitter as the mean acceleration error (mm/frame^2).\n\n";
  md << "| method | latency (frames) | MPJPE both | occlusions | displacements | rotation deg (both) | jitter (both) |\n|---|---|---|---|---|---|---|\n";
  for (auto& m : ev["methods"]) {
    md << "| " << m["name"].get<std::string>() << " | " << m.value("latency_frames", std::string("-"));
    for (const char* n : kNoises) {
      auto& c = m["cells"][n];  // mutable: see ev
      md << " | " << cell(val(c["mpjpe_mm"]), 1);
      if (c["mpjpe_occluded_mm"].is_number()) md << " (" << cell(val(c["mpjpe_occluded_mm"]), 0) << ")";
    }
    md << " | " << cell(val(m["cells"]["both"]["rotation_deg"]), 1) << " | " << cell(val(m["cells"]["both"]["jitter_mm_per_frame2"]), 1) << " |\n";
  }
  md << "\n";
}

// The deployment protocol and the real Kinect frames, when the evaluation has them.
void protocol_tables(ReportWriter& w) {
  nlohmann::json& ev = w.ev;
  std::ostringstream& md = w.md;
  bool deploy = false, kinect = false;
  for (auto& m : ev["methods"]) {
    deploy = deploy || m.contains("deployment");
    kinect = kinect || m.contains("kinect");
  }
  if (deploy) {
    md << "## Deployment protocol\n\nNoise on the world joints; scale and waist estimated from the noisy input. MPJPE mm.\n\n| method | both | occlusions | displacements |\n|---|---|---|---|\n";
    for (auto& m : ev["methods"]) {
      if (!m.contains("deployment")) continue;
      md << "| " << m["name"].get<std::string>();
      for (const char* n : kNoises) md << " | " << cell(val(m["deployment"][n]["mpjpe_mm"]), 1);
      md << " |\n";
    }
    md << "\n";
  }
  if (kinect) {
    md << "## Real Kinect frames (the paper's Tables 3 and 5)\n\n" << ev.value("kinect_rows", 0L) << " fully tracked MSR Action3D frames in "
       << ev.value("kinect_runs", 0) << " runs, corrupted with the same noise model. MAE without / with the Savitzky-Golay filter.\n\n";
    md << "| method | both | occlusions | displacements |\n|---|---|---|---|\n";
    for (auto& m : ev["methods"]) {
      if (!m.contains("kinect")) continue;
      md << "| " << m["name"].get<std::string>();
      for (const char* n : kNoises) md << " | " << cell(val(m["kinect"][n]["mae"]), 4) << " / " << cell(val(m["kinect"][n]["mae_sg"]), 4);
      md << " |\n";
    }
    md << "\n";
  }
}

// Error distributions (Figures 11-13): per model, per test noise, the model against the input.
void error_distributions(ReportWriter& w) {
  nlohmann::json& ev = w.ev;
  std::ostringstream& md = w.md;
  md << "## Error distributions (the paper's Figures 11-13)\n\nPer-pose MAE over the features: red, the corrupted input; blue, the model's output.\n\n";
  const double bin = ev.value("histogram_bin", 0.005);
  nlohmann::json* input = nullptr;  // mutable: see ev
  for (auto& m : ev["methods"])
    if (m.value("kind", std::string()) == "input") input = &m;
  for (auto& m : ev["methods"]) {
    if (m.value("kind", std::string()) != "model" || input == nullptr) continue;
    for (const char* n : kNoises) {
      if (!m["cells"][n].contains("mae_histogram")) continue;
      svg::Series a{"corrupt", "#d62728", {}, (*input)["cells"][n]["mae_histogram"].get<std::vector<double>>()};
      svg::Series b{m["name"].get<std::string>(), "#1f77b4", {}, m["cells"][n]["mae_histogram"].get<std::vector<double>>()};
      const std::string name = "errors_" + slug(m["name"].get<std::string>()) + "_" + n + ".svg";
      w.figure(name, svg::histogram_chart(m["name"].get<std::string>() + ", test noise: " + n, "per-pose MAE", bin, {a, b}));
      md << "![" << name << "](" << name << ")\n";
    }
    md << "\n";
  }
}

// The per-joint errors of the models and the hold and interpolation baselines.
void per_joint_figure(ReportWriter& w) {
  nlohmann::json& ev = w.ev;
  std::ostringstream& md = w.md;
  std::vector<std::string> labels;
  for (int j = 1; j < kJointCount; ++j) labels.emplace_back(kJointNames[static_cast<std::size_t>(j)]);
  std::vector<svg::Series> groups;
  int k = 0;
  for (auto& m : ev["methods"]) {
    const std::string kind = m.value("kind", std::string());
    if (kind == "baseline" && m["name"].get<std::string>().rfind("hold", 0) != 0 && m["name"].get<std::string>().rfind("linear", 0) != 0) continue;
    groups.push_back({m["name"].get<std::string>(), kPalette[k++ % 10], {}, m["cells"]["both"]["per_joint_mm"].get<std::vector<double>>()});
  }
  const std::string name = "per_joint.svg";
  w.figure(name, svg::bar_chart("Per-joint position error, test noise both", "MPJPE (mm)", labels, groups));
  md << "## Per-joint errors\n\n![" << name << "](" << name << ")\n\n";
}

// Every method against the classic filters, with its latency.
void baselines_figure(ReportWriter& w) {
  nlohmann::json& ev = w.ev;
  std::ostringstream& md = w.md;
  std::vector<std::string> labels;
  std::vector<svg::Series> groups(3);
  const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c"};
  for (int i = 0; i < 3; ++i) groups[static_cast<std::size_t>(i)] = {kNoises[i], colours[i], {}, {}};
  for (auto& m : ev["methods"]) {
    labels.push_back(m["name"].get<std::string>() + " [" + m.value("latency_frames", std::string("?")) + "]");
    for (int i = 0; i < 3; ++i) groups[static_cast<std::size_t>(i)].y.push_back(val(m["cells"][kNoises[i]]["mpjpe_mm"]));
  }
  const std::string name = "baselines.svg";
  w.figure(name, svg::bar_chart("Models and classic filters [latency in frames]", "MPJPE (mm)", labels, groups));
  md << "## Against the classic filters\n\n![" << name << "](" << name << ")\n\n";
}

// Training curves, one figure per run folder, with its cross-validation figure if any.
void training_curves(ReportWriter& w, const std::vector<std::string>& run_dirs) {
  std::ostringstream& md = w.md;
  if (!run_dirs.empty()) md << "## Training\n\n";
  for (const std::string& dir : run_dirs) {
    const Metrics mt = read_metrics(dir + "/metrics.csv");
    std::vector<svg::Series> s;
    int k = 0;
    for (const auto& [run, epochs] : mt.epoch) {
      const std::string colour = kPalette[k++ % 10];
      s.push_back({run + " train", colour, epochs, mt.train.at(run)});
      bool any_val = false;
      for (double v : mt.val.at(run)) any_val = any_val || std::isfinite(v);
      if (any_val) s.push_back({run + " val", colour == "#1f77b4" ? "#aec7e8" : colour + "99", epochs, mt.val.at(run)});
    }
    const std::string base = std::filesystem::path(dir).filename().string();
    const std::string name = "training_" + slug(base) + ".svg";
    w.figure(name, svg::line_chart("Training of " + base, "epoch", "MAE (raw features)", s, true));
    md << "- `" << dir << "`";
    if (std::filesystem::exists(dir + "/cv.json")) {
      nlohmann::json cv = read_json_file(dir + "/cv.json");  // mutable: see ev
      md << ": cross-validation MAE " << cell(val(cv["mean_val_mae"]), 5) << " +- " << cell(val(cv["std_val_mae"]), 5) << " over " << cv.value("k", 0) << " folds grouped by "
         << cv.value("group", std::string("?"));
    }
    md << "\n\n  ![" << name << "](" << name << ")\n\n";
  }
}

// Example poses (Figures 14-15).
void example_poses(ReportWriter& w) {
  nlohmann::json& ev = w.ev;
  std::ostringstream& md = w.md;
  if (ev.contains("examples") && !ev["examples"].empty()) {
    md << "## Example poses (the paper's Figures 14-15)\n\nGreen: ground truth; red: corrupted input; blue: predicted. Dashed rings: occluded joints, at their true position (the corrupted input has no position for them: its encoding puts them at the waist, so they are not drawn).\n\n";
    std::vector<int> parents(kJointParent.begin(), kJointParent.end());
    for (auto& e : ev["examples"]) {
      std::vector<int> marked;
      const int occ = e.value("occluded", 0);
      for (int j = 0; j < kFeatureJointCount; ++j)
        if (occ & (1 << j)) marked.push_back(j + 1);
      const std::string title = e["model"].get<std::string>() + ", " + e["noise"].get<std::string>() + ", " + e["sequence"].get<std::string>();
      const std::string name = "example_" + slug(e["model"].get<std::string>()) + "_" + e["noise"].get<std::string>() + ".svg";
      w.figure(name, svg::skeleton_chart(title, parents,
                                       {{"ground truth", "#2ca02c", e["clean"].get<std::vector<double>>()},
                                        {"corrupted", "#d62728", e["corrupt"].get<std::vector<double>>(), true},
                                        {"predicted", "#1f77b4", e["predicted"].get<std::vector<double>>()}},
                                       marked));
      md << "![" << name << "](" << name << ")\n";
    }
    md << "\n";
  }
}

ReportSummary write_report_files(const std::string& evaluation_json, const std::vector<std::string>& run_dirs, const std::string& out_dir,
                                 std::vector<std::string>& written) {
  ReportWriter w{read_json_file(evaluation_json), out_dir, written, {}, {}};
  if (!w.ev.contains("methods") || !w.ev["methods"].is_array())
    throw InputError({evaluation_json, 0, 0}, "/methods: expected the output of posemend evaluate --json");
  std::filesystem::create_directories(out_dir);
  header(w, evaluation_json);
  error_tables(w);
  protocol_tables(w);
  error_distributions(w);
  per_joint_figure(w);
  baselines_figure(w);
  training_curves(w, run_dirs);
  example_poses(w);
  w.sum.report_path = out_dir + "/report.md";
  write_file_atomically(w.sum.report_path, w.md.str());
  return w.sum;
}
}  // namespace

}  // namespace posemend
