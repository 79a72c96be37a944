// The report's charts (train/svg_chart.h): the tick labels of log axes are round numbers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <regex>
#include <string>
#include <vector>

#include "train/svg_chart.h"

namespace test_svg_chart {

using posemend::svg::bar_chart;
using posemend::svg::line_chart;
using posemend::svg::Point;
using posemend::svg::scatter_chart;
using posemend::svg::Series;
using posemend::svg::Skeleton;
using posemend::svg::skeleton_chart;

namespace {

// The first group of every match of `re`.
std::vector<std::string> captures(const std::string& svg, const std::regex& re) {
  std::vector<std::string> out;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it) out.push_back((*it)[1]);
  return out;
}

// The y axis' tick labels: the only texts anchored at their end.
std::vector<std::string> y_labels(const std::string& svg) { return captures(svg, std::regex("text-anchor=\"end\">([^<]*)</text>")); }

// The x axis' tick labels: centred texts just below the axis line (y = 420 - 50 + 18).
std::vector<std::string> x_labels(const std::string& svg) {
  return captures(svg, std::regex("y=\"388(?:\\.0)?\" text-anchor=\"middle\">([^<]*)</text>"));
}

// The number in attribute `name` of the first element `tag`.
double attribute(const std::string& svg, const std::string& tag, const std::string& name) {
  const std::regex re("<" + tag + "[^>]* " + name + "=\"([-0-9.e]+)\"");
  std::smatch m;
  return std::regex_search(svg, m, re) ? std::strtod(m[1].str().c_str(), nullptr) : std::nan("");
}

// Every text element's x, anchor and content.
struct Text {
  double x = 0;
  std::string anchor, content;
};
std::vector<Text> texts(const std::string& svg) {
  static const std::regex element("<text([^>]*)>([^<]*)</text>"), x_re(" x=\"([-0-9.e]+)\""), anchor_re("text-anchor=\"(\\w+)\"");
  std::vector<Text> out;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), element); it != std::sregex_iterator(); ++it) {
    const std::string attributes = (*it)[1].str();
    std::smatch x, anchor;
    if (!std::regex_search(attributes, x, x_re)) continue;  // the rotated axis title
    out.push_back({std::strtod(x[1].str().c_str(), nullptr), std::regex_search(attributes, anchor, anchor_re) ? anchor[1].str() : "",
                   (*it)[2].str()});
  }
  return out;
}

// v = m x 10^k for some m of `mantissas` and integer k (to 1e-6, the labels' rounding).
bool is_round(double v, const std::vector<int>& mantissas) {
  if (!(v > 0)) return false;
  for (const int m : mantissas) {
    const double k = std::round(std::log10(v / m));
    if (std::abs(v - m * std::pow(10.0, k)) < 1e-6 * v) return true;
  }
  return false;
}

// Labels equally spaced by a round step (1, 2 or 5 x 10^k), as linear ticks are.
void expect_round_linear_steps(const std::vector<std::string>& labels) {
  ASSERT_GE(labels.size(), 2u);
  const double step = std::strtod(labels[1].c_str(), nullptr) - std::strtod(labels[0].c_str(), nullptr);
  EXPECT_TRUE(is_round(step, {1, 2, 5})) << step;
  for (std::size_t i = 1; i < labels.size(); ++i)
    EXPECT_NEAR(std::strtod(labels[i].c_str(), nullptr) - std::strtod(labels[i - 1].c_str(), nullptr), step, 1e-6 * step) << labels[i];
}

Series losses(double first, double last, int epochs) {
  Series s{"fold1", "#1f77b4", {}, {}};
  for (int e = 0; e < epochs; ++e) {
    s.x.push_back(e + 1);
    s.y.push_back(first * std::pow(last / first, static_cast<double>(e) / (epochs - 1)));
  }
  return s;
}

}  // namespace

// The training curves' log axis labelled 10^(linear ticks) before: 0.0631, 0.03981.
TEST(SvgChart, LogAxisTicksAreRoundNumbers) {
  const std::string svg = line_chart("t", "epoch", "MAE", {losses(0.2, 0.031, 30)}, true);
  const std::vector<std::string> labels = y_labels(svg);
  ASSERT_GE(labels.size(), 3u) << svg;
  for (const std::string& l : labels) EXPECT_TRUE(is_round(std::strtod(l.c_str(), nullptr), {1, 2, 5})) << l;
}

TEST(SvgChart, LogAxesOverDecadesTickThePowersOfTen) {
  const std::string svg = line_chart("t", "epoch", "loss", {losses(3.0, 2e-4, 50)}, true);
  const std::vector<std::string> labels = y_labels(svg);
  ASSERT_GE(labels.size(), 3u) << svg;
  for (const std::string& l : labels) EXPECT_TRUE(is_round(std::strtod(l.c_str(), nullptr), {1})) << l;
  std::vector<Point> points;
  for (const double params : {12000.0, 60000.0, 300000.0, 1300000.0}) points.push_back({params, 0.03, 0.001, "p", "p"});
  EXPECT_EQ(x_labels(scatter_chart("t", "parameters", "MAE", points, true)), (std::vector<std::string>{"10k", "100k", "1M"}));
}

// An axis narrower than one 1-2-5 step still gets ticks: equally spaced values, a round step apart.
TEST(SvgChart, ANarrowLogAxisGetsLinearRoundTicks) {
  expect_round_linear_steps(y_labels(line_chart("t", "epoch", "MAE", {losses(0.0330, 0.0301, 10)}, true)));
}

TEST(SvgChart, LinearAxesKeepLinearTicks) {
  const std::vector<std::string> labels = y_labels(line_chart("t", "epoch", "MAE", {losses(0.2, 0.031, 30)}, false));
  EXPECT_GE(labels.size(), 3u);
  expect_round_linear_steps(labels);
}

// per_joint.svg was 3,293 px tall (17 joints x 11 methods) with its legend and labels clipped.
TEST(SvgChart, BarChartsFitTheirTextAndStayCompact) {
  std::vector<std::string> labels;
  for (int j = 0; j < 17; ++j) labels.push_back("a joint named at length " + std::to_string(j));
  std::vector<Series> groups;
  for (int g = 0; g < 11; ++g) {
    Series s{"method with a long name number " + std::to_string(g), "#1f77b4", {}, {}};
    for (int j = 0; j < 17; ++j) s.y.push_back(10 + j + g);
    groups.push_back(s);
  }
  const std::string svg = bar_chart("t", "MPJPE (mm)", labels, groups);
  const double w = attribute(svg, "svg", "width"), h = attribute(svg, "svg", "height");
  EXPECT_LE(h, 1200) << "17 labels x 11 groups";
  // 7.2 px per character is the margins' own estimate: each text lies inside the picture by it.
  for (const Text& t : texts(svg)) {
    const double width = 7.2 * static_cast<double>(t.content.size());
    const double left = t.anchor == "end" ? t.x - width : t.anchor == "middle" ? t.x - width / 2 : t.x;
    EXPECT_GE(left, 0) << t.content;
    EXPECT_LE(left + width, w) << t.content;
  }
}

// baselines.svg: the raw input's bar, several times the others, squashed them into slivers.
TEST(SvgChart, AnOutlierBarIsBrokenWithItsValueInsteadOfSquashingTheRest) {
  Series s{"both", "#1f77b4", {}, {12, 14, 11, 13, 150}};
  const std::string svg = bar_chart("t", "MPJPE (mm)", {"a", "b", "c", "d", "input"}, {s});
  double axis_end = 0;
  bool value_written = false;
  for (const Text& t : texts(svg)) {
    if (t.anchor == "middle" && std::strtod(t.content.c_str(), nullptr) > axis_end && t.content.find_first_not_of("0123456789.") == std::string::npos)
      axis_end = std::strtod(t.content.c_str(), nullptr);
    value_written = value_written || (t.anchor.empty() && t.content == "150");
  }
  EXPECT_LE(axis_end, 3 * 13.0) << "the axis ends near 3x the median, not at the outlier";
  EXPECT_GE(axis_end, 14.0) << "every other bar fits";
  EXPECT_TRUE(value_written) << svg;
}

// The example poses drew a corrupted input's occluded joints at the waist, where its encoding
// puts them: they are left out of its drawing (the ring marks the true position).
TEST(SvgChart, HiddenMarkedJointsAreNotDrawnForTheSkeletonThatHidesThem) {
  std::vector<int> parents = {-1, 0, 1, 2};
  const std::vector<double> pose = {0, 0, 0, 0, 1, 0, 0, 2, 0, 1, 2, 0};
  const std::string svg = skeleton_chart("t", parents, {{"truth", "#2ca02c", pose}, {"corrupted", "#d62728", pose, true}}, {3});
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = svg.find(what); at != std::string::npos; at = svg.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("r=\"3.5\" fill=\"#2ca02c\""), 4u);
  EXPECT_EQ(count("r=\"3.5\" fill=\"#d62728\""), 3u);
  EXPECT_EQ(count("stroke=\"#2ca02c\""), 3u);
  EXPECT_EQ(count("stroke=\"#d62728\""), 2u);
  EXPECT_EQ(count("stroke-dasharray"), 1u);
}

}  // namespace test_svg_chart
