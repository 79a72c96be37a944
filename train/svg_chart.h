// Small SVG charts for reports: line charts, bar charts, overlaid histograms and a skeleton
// drawing. Hand-written SVG 1.1, no dependencies; every chart is self-contained text.
#pragma once

#include <string>
#include <vector>

namespace posemend::svg {

struct Series {
  std::string name, colour;
  std::vector<double> x, y;
};

// Lines with points, a legend, axes with ticks. `log_y` for losses.
std::string line_chart(const std::string& title, const std::string& x_label, const std::string& y_label,
                       const std::vector<Series>& series, bool log_y = false);
// Horizontal bars: one row per label, one bar per series (groups), values >= 0.
std::string bar_chart(const std::string& title, const std::string& value_label, const std::vector<std::string>& labels,
                      const std::vector<Series>& groups);
// Overlaid step histograms with bins of width `bin` starting at 0 (series.y = counts).
std::string histogram_chart(const std::string& title, const std::string& x_label, double bin, const std::vector<Series>& series);
// Skeletons seen from the front (x right, y up): each is 17 x 3 positions with a colour;
// `parents` gives the bones; `marked` joints get a ring (e.g. occluded) at the first skeleton's
// position of the joint.
struct Skeleton {
  std::string name, colour;
  std::vector<double> xyz;
  // The marked joints are not where this skeleton has them (a corrupted input carries its
  // occluded joints at the waist): they and their bones are left out of its drawing.
  bool hide_marked = false;
};
std::string skeleton_chart(const std::string& title, const std::vector<int>& parents, const std::vector<Skeleton>& skeletons,
                           const std::vector<int>& marked);

// Labelled points with vertical error bars (y +- err), e.g. validation MAE against parameter
// count; `log_x` puts x on a log10 scale (x > 0). Each point's label is drawn beside it and
// repeated in its tooltip.
struct Point {
  double x = 0, y = 0, err = 0;
  std::string label, tooltip;
};
std::string scatter_chart(const std::string& title, const std::string& x_label, const std::string& y_label,
                          const std::vector<Point>& points, bool log_x);

// Escapes text for SVG/XML.
std::string escape(const std::string& s);

}  // namespace posemend::svg
