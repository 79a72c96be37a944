// posemend report on a small evaluation JSON: every section and figure, well-formed SVG.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/text.h"
#include "support/test_support.h"
#include "train/report.h"

namespace test_report {

using namespace posemend;
namespace fs = std::filesystem;

namespace {
nlohmann::json cell(double mae) {
  return {{"mae", mae}, {"mae_sg", mae * 0.9}, {"mpjpe_mm", mae * 500}, {"mpjpe_occluded_mm", mae * 900}, {"rotation_deg", 5.0},
          {"bone_mm", 3.0}, {"jitter_mm_per_frame2", 20.0}, {"per_joint_mm", std::vector<double>(16, mae * 400)},
          {"mae_histogram", std::vector<double>{1, 5, 3, 1}}};
}
}  // namespace

TEST(Report, WritesEverySectionAndWellFormedFigures) {
  const std::string dir = test::temp_dir("report");
  nlohmann::json model = {{"name", "trained on both"}, {"kind", "model"}, {"file", "m.h5"}, {"hash", "abc"}, {"latency_frames", "0"},
                          {"cells", {{"both", cell(0.04)}, {"occlusions", cell(0.03)}, {"displacements", cell(0.02)}}},
                          {"kinect", {{"both", cell(0.1)}, {"occlusions", cell(0.1)}, {"displacements", cell(0.1)}}}};
  nlohmann::json input = {{"name", "corrupt (the input)"}, {"kind", "input"}, {"latency_frames", "0"},
                          {"cells", {{"both", cell(0.07)}, {"occlusions", cell(0.06)}, {"displacements", cell(0.01)}}}};
  std::vector<double> pose(51, 0.0);
  for (std::size_t i = 0; i < pose.size(); ++i) pose[i] = 0.01 * static_cast<double>(i);
  nlohmann::json ev = {{"data", "d.h5"}, {"data_hash", "h"}, {"split", "subject"}, {"test_rows", 10}, {"test_sequences", 1},
                       {"histogram_bin", 0.005}, {"kinect_rows", 5}, {"kinect_runs", 1}, {"methods", {model, input}},
                       {"examples", {{{"sequence", "16_01"}, {"model", "trained on both"}, {"noise", "both"}, {"row", 3}, {"occluded", 5},
                                      {"clean", pose}, {"corrupt", pose}, {"predicted", pose}}}}};
  std::ofstream(dir + "/eval.json") << ev.dump();
  fs::create_directories(dir + "/run");
  std::ofstream(dir + "/run/metrics.csv") << "run,epoch,train_loss,val_loss,lr,seconds\nfold1,1,0.1,0.12,0.001,1\nfold1,2,0.08,0.1,0.001,1\nfinal,1,0.09,,0.001,1\n";
  const ReportSummary s = write_report(dir + "/eval.json", {dir + "/run"}, dir + "/out");
  const std::string md = read_text_file(s.report_path);
  for (const char* section : {"the paper's Table 2", "the paper's Table 4", "Physical units", "Tables 3 and 5", "Figures 11-13", "Per-joint",
                              "classic filters", "## Training", "Figures 14-15"})
    EXPECT_NE(md.find(section), std::string::npos) << section;
  EXPECT_NE(md.find("| trained on both | 0.0400 | 0.0300 | 0.0200 |"), std::string::npos) << md;
  EXPECT_EQ(s.figures.size(), 3u + 1 + 1 + 1 + 1);  // 3 error distributions, per joint, baselines, training, example
  for (const auto& f : s.figures) {
    const std::string svg = read_text_file(dir + "/out/" + f);
    EXPECT_EQ(svg.rfind("<svg", 0), 0u) << f;
    EXPECT_NE(svg.find("</svg>"), std::string::npos) << f;
  }
  const std::string example = read_text_file(dir + "/out/" + s.figures.back());
  for (const char* colour : {"#2ca02c", "#d62728", "#1f77b4"}) EXPECT_NE(example.find(colour), std::string::npos) << colour;
  // Bad input is named.
  std::ofstream(dir + "/bad.json") << "{\"methods\": 3}";
  EXPECT_THROW(write_report(dir + "/bad.json", {}, dir + "/out2"), InputError);
  fs::remove_all(dir);
}

}  // namespace test_report
