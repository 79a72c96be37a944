#include "train/svg_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace posemend::svg {

namespace {

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

std::string label_num(double v) {
  char b[32];
  if (v != 0 && (std::abs(v) < 1e-3 || std::abs(v) >= 1e5)) std::snprintf(b, sizeof b, "%.1e", v);
  else std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

// "Nice" tick positions covering [lo, hi].
std::vector<double> ticks(double lo, double hi, int want = 5) {
  if (!(hi > lo)) hi = lo + 1;
  const double raw = (hi - lo) / want;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * mag) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) t.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  return t;
}

// Ticks of a log10 axis covering [lo, hi] (in log10 units), returned as log10 values: the powers
// of ten when that gives three or more, else 1, 2, 5 x 10^k, else every integer multiple of 10^k;
// an axis narrower than those gets the nice linear ticks of its values. Each label is then a
// round number (a linear tick placed on a log axis reads 0.0631, 0.03981).
std::vector<double> log_ticks(double lo, double hi) {
  std::vector<double> t;
  for (const std::vector<int>& mult : {std::vector<int>{1}, std::vector<int>{1, 2, 5}, std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9}}) {
    t.clear();
    for (int k = static_cast<int>(std::floor(lo)); k <= static_cast<int>(std::ceil(hi)); ++k)
      for (const int m : mult) {
        const double v = std::log10(m * std::pow(10.0, k));
        if (v >= lo && v <= hi) t.push_back(v);
      }
    if (t.size() >= 3) return t;
  }
  t.clear();
  for (const double v : ticks(std::pow(10.0, lo), std::pow(10.0, hi)))
    if (v > 0) t.push_back(std::log10(v));
  return t;
}

// 200000 -> "200k", 1500000 -> "1.5M".
std::string si_num(double v) {
  char b[32];
  if (v >= 1e6) std::snprintf(b, sizeof b, "%gM", v / 1e6);
  else if (v >= 1e3) std::snprintf(b, sizeof b, "%gk", v / 1e3);
  else std::snprintf(b, sizeof b, "%g", v);
  return b;
}

struct Frame {
  double w = 720, h = 420, left = 70, right = 170, top = 40, bottom = 50;
  double legend_gap = 15;  // from the plot's right edge to the legend
  double px(double x, double x0, double x1) const { return left + (x - x0) / (x1 - x0) * (w - left - right); }
  double py(double y, double y0, double y1) const { return h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom); }
};

std::string header(const Frame& f, const std::string& title) {
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(f.w) + "\" height=\"" + num(f.h) + "\" viewBox=\"0 0 " + num(f.w) +
         " " + num(f.h) + "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n" +
         "<text x=\"" + num(f.w / 2) + "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">" + escape(title) + "</text>\n";
}

std::string legend(const Frame& f, const std::vector<std::pair<std::string, std::string>>& items) {
  std::string s;
  double y = f.top + 10;
  for (const auto& [name, colour] : items) {
    s += "<rect x=\"" + num(f.w - f.right + f.legend_gap) + "\" y=\"" + num(y - 9) + "\" width=\"12\" height=\"12\" fill=\"" + colour + "\"/>";
    s += "<text x=\"" + num(f.w - f.right + f.legend_gap + 17) + "\" y=\"" + num(y + 1) + "\">" + escape(name) + "</text>\n";
    y += 18;
  }
  return s;
}

std::string axes(const Frame& f, double x0, double x1, double y0, double y1, const std::string& xl, const std::string& yl, bool log_y,
                 bool x_ticks = true, bool log_x = false) {
  std::string s;
  s += "<line x1=\"" + num(f.left) + "\" y1=\"" + num(f.h - f.bottom) + "\" x2=\"" + num(f.w - f.right) + "\" y2=\"" + num(f.h - f.bottom) +
       "\" stroke=\"black\"/>\n";
  s += "<line x1=\"" + num(f.left) + "\" y1=\"" + num(f.top) + "\" x2=\"" + num(f.left) + "\" y2=\"" + num(f.h - f.bottom) + "\" stroke=\"black\"/>\n";
  if (x_ticks)
    for (double t : log_x ? log_ticks(x0, x1) : ticks(x0, x1)) {
      const double x = f.px(t, x0, x1);
      s += "<line x1=\"" + num(x) + "\" y1=\"" + num(f.h - f.bottom) + "\" x2=\"" + num(x) + "\" y2=\"" + num(f.h - f.bottom + 5) + "\" stroke=\"black\"/>";
      s += "<text x=\"" + num(x) + "\" y=\"" + num(f.h - f.bottom + 18) + "\" text-anchor=\"middle\">" +
           (log_x ? si_num(std::pow(10.0, t)) : label_num(t)) + "</text>\n";
    }
  for (double t : log_y ? log_ticks(y0, y1) : ticks(y0, y1)) {
    const double y = f.py(t, y0, y1);
    s += "<line x1=\"" + num(f.left - 5) + "\" y1=\"" + num(y) + "\" x2=\"" + num(f.left) + "\" y2=\"" + num(y) + "\" stroke=\"black\"/>";
    s += "<line x1=\"" + num(f.left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(f.w - f.right) + "\" y2=\"" + num(y) + "\" stroke=\"#eee\"/>";
    s += "<text x=\"" + num(f.left - 8) + "\" y=\"" + num(y + 4) + "\" text-anchor=\"end\">" + label_num(log_y ? std::pow(10.0, t) : t) + "</text>\n";
  }
  s += "<text x=\"" + num((f.left + f.w - f.right) / 2) + "\" y=\"" + num(f.h - 12) + "\" text-anchor=\"middle\">" + escape(xl) + "</text>\n";
  s += "<text transform=\"translate(16," + num((f.top + f.h - f.bottom) / 2) + ") rotate(-90)\" text-anchor=\"middle\">" + escape(yl) + "</text>\n";
  return s;
}

}  // namespace

std::string escape(const std::string& in) {
  std::string s;
  for (char c : in) {
    if (c == '<') s += "&lt;";
    else if (c == '>') s += "&gt;";
    else if (c == '&') s += "&amp;";
    else if (c == '"') s += "&quot;";
    else s += c;
  }
  return s;
}

std::string line_chart(const std::string& title, const std::string& xl, const std::string& yl, const std::vector<Series>& series, bool log_y) {
  Frame f;
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto ty = [&](double y) { return log_y ? std::log10(std::max(y, 1e-12)) : y; };
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, ty(s.y[i]));
      y1 = std::max(y1, ty(s.y[i]));
    }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 <= x0) x1 = x0 + 1;
  const double pad = (y1 - y0) * 0.05 + 1e-12;
  y0 -= pad;
  y1 += pad;
  std::string out = header(f, title) + axes(f, x0, x1, y0, y1, xl, yl, log_y);
  std::vector<std::pair<std::string, std::string>> items;
  for (const auto& s : series) {
    std::string pts;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.y[i])) pts += num(f.px(s.x[i], x0, x1)) + "," + num(f.py(ty(s.y[i]), y0, y1)) + " ";
    out += "<polyline fill=\"none\" stroke=\"" + s.colour + "\" stroke-width=\"2\" points=\"" + pts + "\"/>\n";
    items.emplace_back(s.name, s.colour);
  }
  return out + legend(f, items) + "</svg>\n";
}

namespace {

// About the width of `text` at font-size 12 in a sans-serif face (0.6 em per character, a
// generous average), for margins that fit their labels.
double text_width(const std::string& text) { return 7.2 * static_cast<double>(text.size()); }

// The value axis' end: the largest value, or 3x the median when the largest is beyond that (one
// bar would squash the rest; those beyond are drawn to the end, broken, with their value).
double bar_axis_end(const std::vector<Series>& groups) {
  std::vector<double> v;
  for (const auto& g : groups)
    for (double y : g.y)
      if (std::isfinite(y) && y > 0) v.push_back(y);
  if (v.empty()) return 1;
  std::sort(v.begin(), v.end());
  const double median = v[v.size() / 2];
  return std::min(v.back(), 3 * median);
}

}  // namespace

std::string bar_chart(const std::string& title, const std::string& value_label, const std::vector<std::string>& labels,
                      const std::vector<Series>& groups) {
  const std::size_t n_groups = std::max<std::size_t>(1, groups.size());
  Frame f;
  double longest_label = 0, longest_legend = 0;
  for (const auto& l : labels) longest_label = std::max(longest_label, text_width(l));
  for (const auto& g : groups) longest_legend = std::max(longest_legend, text_width(g.name));
  const double vmax = bar_axis_end(groups);
  bool clipped = false;  // a bar beyond the axis: its value is written in a gutter after the axis
  for (const auto& g : groups)
    for (double v : g.y) clipped = clipped || (std::isfinite(v) && v > vmax);
  f.left = std::max(70.0, longest_label + 16);
  if (clipped) f.legend_gap += 50;
  f.right = std::max(60.0, longest_legend + 30 + f.legend_gap);
  f.w = f.left + 480 + f.right;
  // Bars 14 px thick, thinner (down to 4) as the groups grow, so 17 joints x 11 methods stay
  // about 1,000 px tall.
  const double bar = std::clamp(48.0 / static_cast<double>(n_groups), 4.0, 14.0);
  const double band = bar * static_cast<double>(n_groups) / 0.8;
  f.h = std::max(260.0, f.top + f.bottom + 20 + band * static_cast<double>(labels.size()));
  f.h = std::max(f.h, f.top + 10 + 18 * static_cast<double>(groups.size()) + f.bottom);  // the legend fits
  std::string out = header(f, title);
  for (double t : ticks(0, vmax)) {
    const double x = f.px(t, 0, vmax);
    out += "<line x1=\"" + num(x) + "\" y1=\"" + num(f.top) + "\" x2=\"" + num(x) + "\" y2=\"" + num(f.h - f.bottom) + "\" stroke=\"#eee\"/>";
    out += "<text x=\"" + num(x) + "\" y=\"" + num(f.h - f.bottom + 16) + "\" text-anchor=\"middle\">" + label_num(t) + "</text>\n";
  }
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const double y = f.top + band * static_cast<double>(i);
    out += "<text x=\"" + num(f.left - 8) + "\" y=\"" + num(y + band / 2 + 4) + "\" text-anchor=\"end\">" + escape(labels[i]) + "</text>\n";
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const double v = i < groups[g].y.size() ? groups[g].y[i] : std::nan("");
      if (!std::isfinite(v)) continue;
      const double yy = y + band * 0.1 + bar * static_cast<double>(g);
      const double x_end = f.px(std::min(v, vmax), 0, vmax);
      out += "<rect x=\"" + num(f.left) + "\" y=\"" + num(yy) + "\" width=\"" + num(x_end - f.left) + "\" height=\"" + num(bar * 0.9) +
             "\" fill=\"" + groups[g].colour + "\"><title>" + escape(labels[i] + ": " + label_num(v)) + "</title></rect>\n";
      if (v > vmax)  // broken at the axis end: a white gap, and the value beside it
        out += "<rect x=\"" + num(x_end - 14) + "\" y=\"" + num(yy - 1) + "\" width=\"4\" height=\"" + num(bar * 0.9 + 2) +
               "\" fill=\"white\"/><text x=\"" + num(x_end + 4) + "\" y=\"" + num(yy + bar * 0.9) + "\" font-size=\"" +
               num(std::min(12.0, bar + 2)) + "\">" + label_num(v) + "</text>\n";
    }
  }
  out += "<text x=\"" + num((f.left + f.w - f.right) / 2) + "\" y=\"" + num(f.h - 12) + "\" text-anchor=\"middle\">" + escape(value_label) + "</text>\n";
  std::vector<std::pair<std::string, std::string>> items;
  for (const auto& g : groups) items.emplace_back(g.name, g.colour);
  return out + legend(f, items) + "</svg>\n";
}

std::string histogram_chart(const std::string& title, const std::string& xl, double bin, const std::vector<Series>& series) {
  Frame f;
  std::size_t bins = 0;
  double ymax = 0, total = 0;
  for (const auto& s : series) {
    bins = std::max(bins, s.y.size());
    double t = 0;
    for (double v : s.y) t += v;
    total = std::max(total, t);
  }
  for (const auto& s : series) {
    double t = 0;
    for (double v : s.y) t += v;
    for (double v : s.y) ymax = std::max(ymax, t > 0 ? v / t : 0.0);
  }
  if (ymax <= 0) ymax = 1;
  const double x1 = bin * static_cast<double>(bins);
  std::string out = header(f, title) + axes(f, 0, x1, 0, ymax * 1.05, xl, "share of poses", false);
  std::vector<std::pair<std::string, std::string>> items;
  for (const auto& s : series) {
    double t = 0;
    for (double v : s.y) t += v;
    std::string pts = num(f.px(0, 0, x1)) + "," + num(f.py(0, 0, ymax * 1.05)) + " ";
    for (std::size_t i = 0; i < s.y.size(); ++i) {
      const double share = t > 0 ? s.y[i] / t : 0;
      pts += num(f.px(bin * static_cast<double>(i), 0, x1)) + "," + num(f.py(share, 0, ymax * 1.05)) + " ";
      pts += num(f.px(bin * static_cast<double>(i + 1), 0, x1)) + "," + num(f.py(share, 0, ymax * 1.05)) + " ";
    }
    out += "<polyline fill=\"none\" stroke=\"" + s.colour + "\" stroke-width=\"2\" points=\"" + pts + "\"/>\n";
    items.emplace_back(s.name, s.colour);
  }
  return out + legend(f, items) + "</svg>\n";
}

std::string skeleton_chart(const std::string& title, const std::vector<int>& parents, const std::vector<Skeleton>& skeletons,
                           const std::vector<int>& marked) {
  Frame f;
  f.w = 520;
  f.h = 560;
  f.left = 20;
  f.right = 150;
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : skeletons)
    for (std::size_t j = 0; j * 3 + 2 < s.xyz.size(); ++j) {
      x0 = std::min(x0, s.xyz[j * 3]);
      x1 = std::max(x1, s.xyz[j * 3]);
      y0 = std::min(y0, s.xyz[j * 3 + 1]);
      y1 = std::max(y1, s.xyz[j * 3 + 1]);
    }
  // Same scale on both axes.
  const double span = std::max(x1 - x0, y1 - y0) * 1.1 + 1e-9;
  const double cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  x0 = cx - span / 2;
  x1 = cx + span / 2;
  y0 = cy - span / 2;
  y1 = cy + span / 2;
  std::string out = header(f, title);
  std::vector<std::pair<std::string, std::string>> items;
  std::vector<char> is_marked;
  for (int j : marked)
    if (j >= 0) {
      if (is_marked.size() <= static_cast<std::size_t>(j)) is_marked.resize(static_cast<std::size_t>(j) + 1, 0);
      is_marked[static_cast<std::size_t>(j)] = 1;
    }
  for (const auto& s : skeletons) {
    auto hidden = [&](std::size_t j) { return s.hide_marked && j < is_marked.size() && is_marked[j] != 0; };
    for (std::size_t j = 1; j < parents.size() && j * 3 + 2 < s.xyz.size(); ++j) {
      const auto p = static_cast<std::size_t>(parents[j]);
      if (hidden(j) || hidden(p)) continue;
      out += "<line x1=\"" + num(f.px(s.xyz[p * 3], x0, x1)) + "\" y1=\"" + num(f.py(s.xyz[p * 3 + 1], y0, y1)) + "\" x2=\"" +
             num(f.px(s.xyz[j * 3], x0, x1)) + "\" y2=\"" + num(f.py(s.xyz[j * 3 + 1], y0, y1)) + "\" stroke=\"" + s.colour +
             "\" stroke-width=\"3\" stroke-opacity=\"0.8\"/>\n";
    }
    for (std::size_t j = 0; j * 3 + 2 < s.xyz.size(); ++j)
      if (!hidden(j))
        out += "<circle cx=\"" + num(f.px(s.xyz[j * 3], x0, x1)) + "\" cy=\"" + num(f.py(s.xyz[j * 3 + 1], y0, y1)) + "\" r=\"3.5\" fill=\"" +
             s.colour + "\"/>\n";
    items.emplace_back(s.name, s.colour);
  }
  if (!skeletons.empty())
    for (int j : marked) {
      const auto& s = skeletons.front();
      const auto k = static_cast<std::size_t>(j);
      if (k * 3 + 2 >= s.xyz.size()) continue;
      out += "<circle cx=\"" + num(f.px(s.xyz[k * 3], x0, x1)) + "\" cy=\"" + num(f.py(s.xyz[k * 3 + 1], y0, y1)) +
             "\" r=\"8\" fill=\"none\" stroke=\"black\" stroke-dasharray=\"2,2\"/>\n";
    }
  items.emplace_back("occluded (ring)", "none");
  return out + legend(f, items) + "</svg>\n";
}

std::string scatter_chart(const std::string& title, const std::string& xl, const std::string& yl, const std::vector<Point>& points,
                          bool log_x) {
  Frame f;
  f.right = 40;
  auto tx = [&](double x) { return log_x ? std::log10(std::max(x, 1e-300)) : x; };
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const Point& p : points) {
    x0 = std::min(x0, tx(p.x));
    x1 = std::max(x1, tx(p.x));
    y0 = std::min(y0, p.y - p.err);
    y1 = std::max(y1, p.y + p.err);
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  const double xpad = std::max(log_x ? 0.1 : 1e-12, 0.08 * (x1 - x0));
  x0 -= xpad;
  x1 += xpad;
  const double ypad = std::max(1e-9, 0.08 * (y1 - y0));
  y0 -= ypad;
  y1 += ypad;
  std::string out = header(f, title) + axes(f, x0, x1, y0, y1, xl, yl, false, true, log_x);
  if (points.empty())
    out += "<text x=\"" + num(f.w / 2) + "\" y=\"" + num(f.h / 2) + "\" text-anchor=\"middle\">no points</text>\n";
  const double mid = (f.left + f.w - f.right) / 2;
  for (const Point& p : points) {
    const double cx = f.px(tx(p.x), x0, x1), cy = f.py(p.y, y0, y1);
    const double ya = f.py(p.y - p.err, y0, y1), yb = f.py(p.y + p.err, y0, y1);
    out += "<g stroke=\"#1f4e9a\"><line x1=\"" + num(cx) + "\" y1=\"" + num(ya) + "\" x2=\"" + num(cx) + "\" y2=\"" + num(yb) +
           "\"/><line x1=\"" + num(cx - 4) + "\" y1=\"" + num(ya) + "\" x2=\"" + num(cx + 4) + "\" y2=\"" + num(ya) +
           "\"/><line x1=\"" + num(cx - 4) + "\" y1=\"" + num(yb) + "\" x2=\"" + num(cx + 4) + "\" y2=\"" + num(yb) + "\"/></g>\n";
    out += "<circle cx=\"" + num(cx) + "\" cy=\"" + num(cy) + "\" r=\"4\" fill=\"#1f77b4\"><title>" + escape(p.tooltip) +
           "</title></circle>\n";
    const bool on_right = cx > mid;
    out += "<text x=\"" + num(on_right ? cx - 7 : cx + 7) + "\" y=\"" + num(cy - 6) + "\" text-anchor=\"" +
           (on_right ? "end" : "start") + "\" font-size=\"11\">" + escape(p.label) + "</text>\n";
  }
  return out + "</svg>\n";
}

}  // namespace posemend::svg
