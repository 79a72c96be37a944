// EvalResult as JSON and as the printed tables (train/evaluate.h).
#include <cmath>
#include <cstdio>
#include <sstream>

#include "train/evaluate.h"

namespace posemend {

namespace {

nlohmann::json num(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json cell_json(const Cell& c) {
  const nlohmann::json counts = {{"rows", c.counts.rows}, {"joints", c.counts.joints}, {"occluded", c.counts.occluded}, {"jitter", c.counts.jitter}};
  nlohmann::json j = {{"mae", num(c.mae)},           {"mae_sg", num(c.mae_sg)},
                      {"mpjpe_mm", num(c.mpjpe_mm)}, {"mpjpe_occluded_mm", num(c.mpjpe_occluded_mm)},
                      {"rotation_deg", num(c.rotation_deg)}, {"bone_mm", num(c.bone_mm)},
                      {"jitter_mm_per_frame2", num(c.jitter_mm)}, {"per_joint_mm", c.per_joint_mm},
                      {"mae_histogram", c.mae_histogram}};
  j["mpjpe_visible_mm"] = num(c.mpjpe_visible_mm);
  if (!c.gap.count.empty()) {
    nlohmann::json err = nlohmann::json::array();
    for (double e : c.gap.error_mm) err.push_back(num(e));
    j["gap"] = {{"error_mm_by_age", err},
                {"count_by_age", c.gap.count},
                {"doubling_frames", c.gap.doubling_frames > 0 ? nlohmann::json(c.gap.doubling_frames) : nlohmann::json(nullptr)},
                {"doubling", c.gap.doubling_text()},
                {"max_age", c.gap.max_age}};
  }
  if (!c.setting.empty()) j["setting"] = c.setting;
  j["counts"] = counts;
  return j;
}

nlohmann::json cells_json(const std::map<std::string, Cell>& cells) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [n, c] : cells) j[n] = cell_json(c);
  return j;
}

std::string fmt(double x, int decimals) {
  if (!std::isfinite(x)) return std::string("-");
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", decimals, x);
  return std::string(b);
}

// One row of a three-column table (the paper's noises).
void row3(std::ostringstream& o, const std::string& name, const std::string& a, const std::string& b, const std::string& c,
          const std::string& more = "") {
  char line[200];
  std::snprintf(line, sizeof line, "  %-42s %8s  %10s  %13s", name.c_str(), a.c_str(), b.c_str(), c.c_str());
  o << line << more << '\n';
}

// One line of the honest tables: visible | occluded | doubling per cell.
std::string honest_cell(const Cell& c) {
  char b[80];
  std::snprintf(b, sizeof b, "%6s %6s %5s", fmt(c.mpjpe_visible_mm, 1).c_str(), fmt(c.mpjpe_occluded_mm, 1).c_str(), c.gap.doubling_text().c_str());
  return b;
}

void paper_tables(const EvalResult& r, std::ostringstream& o) {
  for (int table = 0; table < 2; ++table) {
    o << (table == 0 ? "MAE over the 112 normalised features (the paper's Table 2)\n"
                     : "MAE with the Savitzky-Golay filter (the paper's Table 4)\n");
    o << "  method                                          both  occlusions  displacements\n";
    for (const auto& m : r.methods) {
      if (m.kind == "baseline" && table == 1) continue;
      const auto get = [&](const char* n) {
        const auto it = m.cells.find(n);
        return it == m.cells.end() ? std::numeric_limits<double>::quiet_NaN() : (table == 0 ? it->second.mae : (m.kind == "input" ? it->second.mae : it->second.mae_sg));
      };
      if (!std::isfinite(get("both"))) continue;
      row3(o, m.name, fmt(get("both"), 4), fmt(get("occlusions"), 4), fmt(get("displacements"), 4));
    }
    o << '\n';
  }
}

void physical_table(const EvalResult& r, std::ostringstream& o) {
  o << "Physical units after decoding (test noise: both | occlusions | displacements)\n";
  o << "  method                                     latency         MPJPE mm (on occluded joints)        rotation deg    jitter mm/f^2\n";
  for (const auto& m : r.methods) {
    if (m.cells.empty()) continue;
    std::string mp, rot, jit;
    for (const char* n : kPaperNoises) {
      const Cell& c = m.cells.at(n);
      mp += fmt(c.mpjpe_mm, 1) + (std::isfinite(c.mpjpe_occluded_mm) ? " (" + fmt(c.mpjpe_occluded_mm, 0) + ")" : std::string()) + " ";
      rot += fmt(c.rotation_deg, 1) + " ";
      jit += fmt(c.jitter_mm, 2) + " ";
    }
    char line[320];
    std::snprintf(line, sizeof line, "  %-42s %-15s %-36s %-15s %s\n", m.name.c_str(), m.latency.c_str(), mp.c_str(), rot.c_str(), jit.c_str());
    o << line;
  }
}

void deployment_table(const EvalResult& r, std::ostringstream& o) {
  bool any = false, sensor = false;
  for (const auto& m : r.methods) {
    any = any || !m.deployment_cells.empty();
    sensor = sensor || m.deployment_cells.count("sensor") > 0;
  }
  if (!any) return;
  o << "\nDeployment protocol: noise on world joints, scale and waist estimated from the noisy input (MPJPE mm";
  o << (sensor ? "; sensor: MPJPE on visible / occluded joints, doubling length)\n" : ")\n");
  o << "  method                                          both  occlusions  displacements" << (sensor ? "  sensor\n" : "\n");
  for (const auto& m : r.methods) {
    if (m.deployment_cells.empty()) continue;
    const std::string more = sensor ? "  " + fmt(m.deployment_cells.at("sensor").mpjpe_mm, 1) + " (" + honest_cell(m.deployment_cells.at("sensor")) + ")" : "";
    row3(o, m.name, fmt(m.deployment_cells.at("both").mpjpe_mm, 1), fmt(m.deployment_cells.at("occlusions").mpjpe_mm, 1),
         fmt(m.deployment_cells.at("displacements").mpjpe_mm, 1), more);
  }
}

// " of subjects 6 7 8", or "" when every MSR subject was used.
std::string msr_subjects_text(const EvalResult& r) {
  if (r.kinect_subjects.empty()) return "";
  std::string t = " of subjects";
  for (int s : r.kinect_subjects) {
    t += ' ';
    t += std::to_string(s);
  }
  return t;
}

void kinect_tables(const EvalResult& r, std::ostringstream& o) {
  if (r.kinect_rows == 0) return;
  for (int table = 0; table < 2; ++table) {
    o << "\nKinect test data: " << r.kinect_rows << " fully tracked MSR Action3D frames" << msr_subjects_text(r) << " in " << r.kinect_runs
      << " runs, with the noise model (" << (table == 0 ? "the paper's Table 3" : "with the Savitzky-Golay filter, the paper's Table 5") << ")\n";
    o << "  method                                          both  occlusions  displacements\n";
    for (const auto& m : r.methods) {
      if (m.kinect_cells.empty()) continue;
      auto v = [&](const char* n) { return table == 0 ? m.kinect_cells.at(n).mae : m.kinect_cells.at(n).mae_sg; };
      row3(o, m.name, fmt(v("both"), 4), fmt(v("occlusions"), 4), fmt(v("displacements"), 4));
    }
  }
}

void honest_table(const EvalResult& r, std::ostringstream& o) {
  o << "\nHonest protocol: test subjects";
  for (int s : r.test_subjects) o << ' ' << s;
  o << "; test noises";
  for (const auto& n : r.noises) o << ' ' << n;
  o << "; One Euro and Holt tuned per noise on training sequences\n";
  o << "  MPJPE mm on visible | on occluded joints | gap length (frames) at which the occluded error doubles\n";
  o << "  method                                    ";
  for (const auto& n : r.noises) {
    char b[40];
    std::snprintf(b, sizeof b, " | %-19s", n.c_str());
    o << b;
  }
  o << '\n';
  for (const auto& m : r.methods) {
    if (m.cells.empty()) continue;
    char name[48];
    std::snprintf(name, sizeof name, "  %-42s", m.name.c_str());
    o << name;
    for (const auto& n : r.noises) {
      const auto it = m.cells.find(n);
      o << " | " << (it == m.cells.end() ? std::string(19, ' ') : honest_cell(it->second));
    }
    o << '\n';
  }
}

void kinect_honest_table(const EvalResult& r, std::ostringstream& o) {
  bool any = false;
  for (const auto& m : r.methods) any = any || !m.kinect_hidden_cells.empty();
  if (!any) return;
  o << "\nKinect, honest: " << r.kinect_rows << " fully tracked MSR Action3D frames" << msr_subjects_text(r) << ", " << r.kinect_hidden_joints
    << " tracked joint-frames hidden (" << r.kinect_hide_source << "), scored against the sensor's own values\n";
  o << "  method                                     hidden joints mm  visible drift mm  doubling  MAE     setting\n";
  for (const auto& m : r.methods) {
    const auto it = m.kinect_hidden_cells.find("hidden");
    if (it == m.kinect_hidden_cells.end()) continue;
    const Cell& c = it->second;
    char line[320];
    std::snprintf(line, sizeof line, "  %-42s %16s  %16s  %8s  %-7s %s\n", m.name.c_str(), fmt(c.mpjpe_occluded_mm, 1).c_str(),
                  fmt(c.mpjpe_visible_mm, 2).c_str(), c.gap.doubling_text().c_str(), fmt(c.mae, 4).c_str(), c.setting.c_str());
    o << line;
  }
}

}  // namespace

nlohmann::json EvalResult::to_json() const {
  nlohmann::json j = {{"data", data}, {"data_hash", data_hash}, {"split", split}, {"test_rows", test_rows},
                      {"test_sequences", test_sequences}, {"kinect_rows", kinect_rows}, {"kinect_runs", kinect_runs},
                      {"methods", nlohmann::json::array()}};
  j["noises"] = noises;
  j["test_subjects"] = test_subjects;
  j["gap_age_definition"] =
      "gap age a = frames since the occlusion of a joint began (1 = its first occluded frame); error_mm_by_age[a-1] = mean "
      "position error of occluded joints of age a; doubling = first age >= 2 whose error is >= 2x the error at age 1 "
      "('> max_age' if none)";
  j["kinect_hidden_joints"] = kinect_hidden_joints;
  if (!folds.empty()) {
    j["folds"] = nlohmann::json::array();
    for (const FoldInfo& f : folds)
      j["folds"].push_back({{"data", f.data}, {"data_hash", f.data_hash}, {"model", f.model}, {"test_subjects", f.test_subjects}, {"test_rows", f.test_rows}});
  }
  j["kinect_hide_source"] = kinect_hide_source;
  j["kinect_subjects"] = kinect_subjects;  // [] = every MSR subject
  for (const auto& m : methods) {
    nlohmann::json mj = {{"name", m.name}, {"kind", m.kind}, {"latency_frames", m.latency}, {"cells", cells_json(m.cells)}};
    if (!m.file.empty()) {
      mj["file"] = m.file;
      mj["hash"] = m.hash;
    }
    if (!m.deployment_cells.empty()) mj["deployment"] = cells_json(m.deployment_cells);
    if (!m.kinect_cells.empty()) mj["kinect"] = cells_json(m.kinect_cells);
    if (!m.kinect_hidden_cells.empty()) mj["kinect_hidden"] = cells_json(m.kinect_hidden_cells);
    j["methods"].push_back(mj);
  }
  j["histogram_bin"] = kHistogramBin;
  j["examples"] = nlohmann::json::array();
  for (const auto& e : examples)
    j["examples"].push_back({{"sequence", e.sequence}, {"model", e.model}, {"noise", e.noise}, {"row", e.frame}, {"occluded", e.occluded},
                             {"clean", e.clean}, {"corrupt", e.corrupt}, {"predicted", e.predicted}});
  return j;
}

std::string EvalResult::tables() const {
  std::ostringstream o;
  if (!folds.empty()) o << "leave-subjects-out: " << folds.size() << " folds, every figure pooled over their test rows\n";
  o << "test split '" << split << "': " << test_rows << " rows in " << test_sequences << " sequences (" << data << ")\n\n";
  paper_tables(*this, o);
  physical_table(*this, o);
  deployment_table(*this, o);
  kinect_tables(*this, o);
  honest_table(*this, o);
  kinect_honest_table(*this, o);
  return o.str();
}

}  // namespace posemend
