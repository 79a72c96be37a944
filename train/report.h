// `posemend report`: an evaluation JSON (posemend evaluate --json) and training folders turned
// into report.md with SVG figures: the error distributions per noise type (the paper's Figures
// 11-13), per-joint errors, training and validation curves, the baseline comparison, and example
// poses drawn in the paper's colours (green ground truth, red corrupted, blue predicted; its
// Figures 14-15).
#pragma once

#include <string>
#include <vector>

namespace posemend {

struct ReportSummary {
  std::string report_path;
  std::vector<std::string> figures;
};

// Writes out_dir/report.md and the figures next to it (atomically). Throws InputError naming
// the file for an unreadable JSON or metrics.csv.
ReportSummary write_report(const std::string& evaluation_json, const std::vector<std::string>& run_dirs, const std::string& out_dir);

}  // namespace posemend
