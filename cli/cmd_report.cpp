// posemend report: an evaluation JSON and training folders -> report.md with SVG figures.
#include <cstdio>

#include "cli/commands.h"
#include "train/report.h"

namespace posemend::cli {

int run_report(int argc, char** argv) {
  const Args a(argc, argv, {"--eval", "--out"}, {}, {"--runs"});
  if (a.help()) {
    std::fputs("usage: posemend report --eval evaluation.json [--runs runs/A runs/B ...] --out DIR\n\n"
               "Writes DIR/report.md with SVG figures beside it: the paper's tables, error distributions per\n"
               "noise type (its Figures 11-13), per-joint errors, the classic filters, training and\n"
               "validation curves from each run's metrics.csv, and example poses in the paper's colours\n"
               "(green ground truth, red corrupted, blue predicted).\n",
               stdout);
    return 0;
  }
  const ReportSummary s = write_report(a.required("--eval"), a.values("--runs"), a.required("--out"));
  std::printf("report          %s (%zu figures)\n", s.report_path.c_str(), s.figures.size());
  return 0;
}

}  // namespace posemend::cli
