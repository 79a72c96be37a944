#include "mocap/point_rows.h"

#include <cmath>
#include <vector>

#include "core/text.h"
#include "mocap/limits.h"

namespace posemend {

namespace {

struct Field {
  double value = 0;
  int column = 0;
};

// Splits one line (from `t`, which starts at its column) at commas and blanks into numbers.
std::vector<Field> split_numbers(const TextScanner& s, const Token& t) {
  std::vector<Field> out;
  const std::string_view text = t.text;
  auto blank = [&](std::size_t i) { return text[i] == ' ' || text[i] == '\t'; };
  auto at = [&](std::size_t i, std::size_t len) { return Token{text.substr(i, len), t.line, t.column + static_cast<int>(i)}; };
  std::size_t i = 0;
  bool after_comma = false;
  while (true) {
    while (i < text.size() && blank(i)) ++i;
    if (i == text.size()) {
      if (after_comma) s.fail(at(i, 0), "empty value after ',', expected a number");
      break;
    }
    if (text[i] == ',') s.fail(at(i, 0), "empty value before ',', expected a number");
    const std::size_t start = i;
    while (i < text.size() && text[i] != ',' && !blank(i)) ++i;
    const Token field = at(start, i - start);
    out.push_back({s.to_double(field, "value " + std::to_string(out.size() + 1)), field.column});
    while (i < text.size() && blank(i)) ++i;
    after_comma = i < text.size() && text[i] == ',';
    if (after_comma) ++i;
  }
  return out;
}

class RowReader {
 public:
  RowReader(std::string_view text, const std::string& file, const PointMapping& m) : s_(text, file), m_(m) {
    out_.point_count = m.point_count();
  }

  SensorPoints run() {
    const int n = out_.point_count;
    while (true) {
      s_.skip_empty_lines('#');
      if (s_.at_end()) break;
      const Token line = s_.rest_of_line();
      const std::vector<Field> fields = split_numbers(s_, line);
      if (per_point_ == 0) shape(line, static_cast<int>(fields.size()));
      if (static_cast<int>(fields.size()) != expected_)
        s_.fail(line, std::to_string(fields.size()) + " values on the line, expected " + std::to_string(expected_) +
                          " like line " + std::to_string(first_line_) + " (" + shape_text() + ")");
      for (int p = 0; p * per_point_ < expected_; ++p) add_point(fields.data() + p * per_point_, line.line);
      last_line_ = line.line;
    }
    if (out_.camera.empty()) s_.fail_here("no data, expected rows of 'x y z [confidence]' for layout '" + m_.source + "'");
    if (out_.camera.size() % idx(n) != 0)
      throw InputError({s_.file(), last_line_, 1},
                       "the file ends in the middle of a frame: " + std::to_string(out_.camera.size()) +
                           " points, expected a multiple of " + std::to_string(n) + " (layout '" + m_.source + "')");
    out_.frames = static_cast<int>(out_.camera.size() / idx(n));
    out_.present.assign(idx(out_.frames), 1);
    if (per_point_ == 4)
      for (int f = 0; f < out_.frames; ++f) {
        bool any = false;
        for (int k = 0; k < n; ++k) any = any || out_.raw_confidence[idx(f) * idx(n) + idx(k)] > 0;
        out_.present[idx(f)] = any ? 1 : 0;
      }
    return std::move(out_);
  }

 private:
  void shape(const Token& line, int count) {
    const int n = out_.point_count;
    first_line_ = line.line;
    if (count == 3 || count == 4) {
      per_point_ = count;
    } else if (count == 3 * n || count == 4 * n) {
      per_point_ = count / n;
    } else {
      s_.fail(line, std::to_string(count) + " values on the line, expected 3 or 4 (one point per line: x y z [confidence]) or " +
                        std::to_string(3 * n) + " or " + std::to_string(4 * n) + " (one frame per line) for layout '" +
                        m_.source + "' (" + std::to_string(n) + " points)");
    }
    expected_ = count;
  }

  std::string shape_text() const {
    return expected_ == per_point_ ? "one point per line" : "one frame per line";
  }

  void add_point(const Field* f, int line) {
    const int n = out_.point_count;
    const int point = static_cast<int>(out_.camera.size() % idx(n));
    const std::string& name = m_.points.names[idx(point)];
    if (out_.camera.size() / idx(n) >= static_cast<std::size_t>(limits::kMaxFrames))
      throw InputError({s_.file(), line, f[0].column},
                       "more than " + std::to_string(limits::kMaxFrames) + " frames, expected at most that many");
    Vec3 p;
    for (int k = 0; k < 3; ++k) {
      p[k] = f[k].value;
      const double metres = f[k].value * m_.metres_per_unit;
      if (std::abs(metres) > limits::kMaxPositionM)
        throw InputError({s_.file(), line, f[k].column},
                         limits::implausible("point '" + name + "' " + std::string(1, static_cast<char>('x' + k)) + " (m)",
                                             metres, limits::kMaxPositionM, "m"));
    }
    double c = m_.confidence.max;
    if (per_point_ == 4) {
      c = f[3].value;
      if (c < 0 || c > m_.confidence.max)
        throw InputError({s_.file(), line, f[3].column}, "point '" + name + "' confidence = " + limits::number(c) +
                                                             ", expected a value in [0, " + limits::number(m_.confidence.max) +
                                                             "] (the layout's 'confidence' line)");
    }
    out_.camera.push_back(p);
    out_.raw_confidence.push_back(c);
  }

  TextScanner s_;
  const PointMapping& m_;
  SensorPoints out_;
  int per_point_ = 0, expected_ = 0, first_line_ = 0, last_line_ = 0;
};

}  // namespace

SensorPoints parse_point_rows(std::string_view text, const std::string& file_name, const PointMapping& mapping) {
  POSEMEND_CHECK(mapping.point_count() > 0, "the point mapping has no points");
  return RowReader(text, file_name, mapping).run();
}

SensorPoints read_point_rows(const std::string& path, const PointMapping& mapping) {
  const std::string text = read_text_file(path);
  return parse_point_rows(text, path, mapping);
}

}  // namespace posemend
