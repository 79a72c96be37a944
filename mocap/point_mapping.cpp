#include "mocap/point_mapping.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/text.h"
#include "mocap/limits.h"
#include "mocap/mapping_file.h"
#include "mocap/retarget.h"

namespace posemend {

namespace {

// The state of one parse: what has been seen, for the checks that span lines. The grammar shared
// with segment mappings (source, joint lines, comments, all 17 joints) is MappingFileReader's.
class MappingParser {
 public:
  MappingParser(std::string_view text, const std::string& file_name, const PointVocabulary* defaults)
      : r_(text, file_name, "empty mapping file, expected 'source NAME', 'axes AX AY AZ' and one line per Kinect17 joint",
           "a statement (source, points, structural, midpoint, units, confidence, axes, leaf)"),
        s_(r_.scanner()),
        defaults_(defaults) {
    m_.file = file_name;
    m_.leaf_target.fill(-1);
  }

  PointMapping run() {
    r_.read([this](const Token& first) { statement(first); },
            [this] {
              if (!seen_axes_) s_.fail_here("no 'axes AX AY AZ' line, expected how camera space maps to the internal frame");
            });
    m_.source = r_.source();
    return std::move(m_);
  }

 private:
  void statement(const Token& first) {
    if (first.text == "points") return points_line(first);
    if (first.text == "structural") return structural_line(first);
    if (first.text == "midpoint") return midpoint_line(first);
    if (first.text == "units") return units_line();
    if (first.text == "confidence") return confidence_line();
    if (first.text == "axes") return axes_line(first);
    if (first.text == "leaf") return leaf_line();
    joint_line(first);
  }

  // The vocabulary is fixed once a statement uses point names.
  const PointVocabulary& vocabulary(const Token& at) {
    if (!m_.points.names.empty()) return m_.points;
    if (defaults_ != nullptr) {
      m_.points = *defaults_;
      return m_.points;
    }
    s_.fail(at, "no 'points' line before the first use of a point, expected 'points NAME...' listing the layout's points");
  }
  // (The `structural` flags of derived points stay 0: their confidence comes from A and B.)

  int point(const Token& t) {
    const PointVocabulary& v = vocabulary(t);
    if (t.empty())
      s_.fail(t, "missing point name, expected one of the " + std::to_string(v.names.size()) + " " + v.noun + " names (" +
                     v.names_from + ")");
    const int p = m_.point_index(t.text);
    if (p < 0) s_.fail(t, "unknown " + v.noun + " '" + std::string(t.text) + "', expected a name from " + v.names_from);
    return p;
  }

  void points_line(const Token& first) {
    if (used_points_) s_.fail(first, "'points' after a line that names points, expected every 'points' line first");
    if (m_.points.names.empty()) m_.points = PointVocabulary{};
    while (!s_.at_line_end()) {
      const Token t = s_.token();
      if (m_.point_index(t.text) >= 0) s_.fail(t, "point '" + std::string(t.text) + "' listed twice");
      m_.points.names.emplace_back(t.text);
      m_.points.structural.push_back(0);
    }
    m_.points.sensor_count = static_cast<int>(m_.points.names.size());
    s_.next_line();
  }

  void midpoint_line(const Token& first) {
    used_points_ = true;
    vocabulary(first);
    const Token name = s_.token();
    if (name.empty()) s_.fail(name, "missing name, expected 'midpoint NAME POINT_A POINT_B'");
    if (m_.point_index(name.text) >= 0) s_.fail(name, "point '" + std::string(name.text) + "' already exists, expected a new name");
    const int a = point(s_.token());
    const int b = point(s_.token());
    r_.end_line("the end of the line after 'midpoint NAME POINT_A POINT_B'");
    m_.points.names.emplace_back(name.text);
    m_.points.structural.push_back(0);
    m_.points.derived.push_back({a, b});
  }

  void structural_line(const Token& first) {
    used_points_ = true;
    vocabulary(first);
    while (!s_.at_line_end()) m_.points.structural[idx(point(s_.token()))] = 1;
    s_.next_line();
  }

  double number_in(const char* what, double lo, double hi, const char* unit) {
    const Token t = s_.token();
    if (t.empty()) s_.fail(t, std::string("missing ") + what + ", expected a number");
    const double v = s_.to_double(t, what);
    if (v < lo || v > hi) s_.fail(t, limits::out_of_range(what, v, lo, hi, unit));
    return v;
  }

  void units_line() {
    m_.metres_per_unit = number_in("metres per unit", limits::kMinMetresPerUnit, limits::kMaxMetresPerUnit, "m");
    r_.end_line("the end of the line after 'units M'");
  }

  void confidence_line() {
    m_.confidence.tracked_from = number_in("confidence tracked_from", 0, 1e6, "");
    m_.confidence.max = number_in("confidence max", 1e-6, 1e6, "");
    if (m_.confidence.tracked_from > m_.confidence.max)
      s_.fail_here("confidence tracked_from is above max, expected 'confidence FROM MAX' with FROM <= MAX");
    r_.end_line("the end of the line after 'confidence FROM MAX'");
  }

  void axes_line(const Token& first) {
    if (seen_axes_) s_.fail(first, "'axes' given twice, expected it once");
    seen_axes_ = true;
    std::array<bool, 3> used{};
    for (int r = 0; r < 3; ++r) {
      const Token a = s_.token();
      Vec3 axis;
      if (!parse_signed_axis(a.text, axis)) s_.fail(a, "camera axis '" + std::string(a.text) + "', expected +x, -x, +y, -y, +z or -z");
      const int k = a.text[1] - 'x';
      if (used[idx(k)]) s_.fail(a, "camera axis " + std::string(1, a.text[1]) + " used twice, expected a permutation of x, y, z");
      used[idx(k)] = true;
      m_.camera_to_internal.row(r) = axis.transpose();
    }
    r_.end_line("the end of the line after three axes");
  }

  void leaf_line() {
    used_points_ = true;
    const Token jt = s_.token();
    const int j = r_.joint(jt);
    if (kJointChild[idx(j)] >= 0)
      s_.fail(jt, "joint '" + std::string(jt.text) + "' is not a leaf, expected head, left_wrist, right_wrist, left_ankle or right_ankle");
    if (seen_leaf_[idx(j)]) s_.fail(jt, "leaf target of '" + std::string(jt.text) + "' given twice");
    seen_leaf_[idx(j)] = true;
    m_.leaf_target[idx(j)] = point(s_.token());
    r_.end_line("the end of the line after 'leaf JOINT POINT'");
  }

  void joint_line(const Token& first) {
    used_points_ = true;
    MsrJointSource& js = m_.joints[idx(r_.joint_head(first))];
    js.where = s_.location(first);
    js.point_a = point(s_.token());
    js.t = r_.fraction();
    js.point_b = point(s_.token());
    r_.end_line("the end of the line after JOINT PARENT POINT_A T POINT_B");
  }

  MappingFileReader r_;
  TextScanner& s_;
  const PointVocabulary* defaults_;
  PointMapping m_;
  std::array<bool, kJointCount> seen_leaf_{};
  bool seen_axes_ = false;
  bool used_points_ = false;
};

}  // namespace

int PointMapping::point_index(std::string_view name) const {
  for (std::size_t i = 0; i < points.names.size(); ++i)
    if (points.names[i] == name) return static_cast<int>(i);
  return -1;
}

PointMapping parse_point_mapping(std::string_view text, const std::string& file_name, const PointVocabulary* defaults) {
  return MappingParser(text, file_name, defaults).run();
}

PointMapping read_point_mapping(const std::string& path, const PointVocabulary* defaults) {
  const std::string text = read_text_file(path);
  return parse_point_mapping(text, path, defaults);
}

PoseSequence map_sensor_points(const SensorPoints& pts, const PointMapping& mapping, const std::string& name, double fps,
                               std::vector<Vec3>* leaf_targets_out) {
  POSEMEND_CHECK(fps > 0, "the frame rate must be positive");
  const int n = pts.point_count;
  POSEMEND_CHECK(n == mapping.point_count() && pts.camera.size() == idx(pts.frames) * idx(n) &&
                     pts.raw_confidence.size() == pts.camera.size() && pts.present.size() == idx(pts.frames),
                 "sensor points do not match the mapping's layout");
  for (int j = 0; j < kJointCount; ++j) {
    const MsrJointSource& js = mapping.joints[idx(j)];
    const int all = static_cast<int>(mapping.points.names.size());
    POSEMEND_CHECK(js.point_a >= 0 && js.point_a < all && js.point_b >= 0 && js.point_b < all && mapping.leaf_target[idx(j)] < all,
                   "the point mapping is not loaded (use parse_point_mapping or read_point_mapping)");
  }
  PoseSequence seq;
  seq.name = name;
  seq.fps = fps;
  seq.resize(pts.frames);
  std::vector<Vec3> leaves(idx(pts.frames) * kJointCount, Vec3::Constant(std::numeric_limits<double>::quiet_NaN()));
  const Mat3 M = mapping.camera_to_internal * mapping.metres_per_unit;
  const std::size_t all = mapping.points.names.size();
  std::vector<Vec3> p(all);   // this frame's points, sensor's then derived
  std::vector<float> c(all);
  for (int f = 0; f < pts.frames; ++f) {
    const std::size_t base = idx(f) * idx(n);
    const bool none = pts.present[idx(f)] == 0;
    for (std::size_t k = 0; k < idx(n); ++k) {
      p[k] = pts.camera[base + k];
      c[k] = mapping.points.structural[k] ? 1.0f : mapping.confidence.apply(pts.raw_confidence[base + k]);
    }
    for (std::size_t d = 0; d < mapping.points.derived.size(); ++d) {
      const auto [a, b] = mapping.points.derived[d];
      p[idx(n) + d] = 0.5 * (p[idx(a)] + p[idx(b)]);
      c[idx(n) + d] = std::min(c[idx(a)], c[idx(b)]);
    }
    for (int j = 0; j < kJointCount; ++j) {
      const MsrJointSource& js = mapping.joints[idx(j)];
      const Vec3& a = p[idx(js.point_a)];
      const Vec3& b = p[idx(js.point_b)];
      const std::size_t i = PoseSequence::at(f, j);
      seq.position_m[i] = M * (a + js.t * (b - a));
      float cj = 1.0f;
      if (js.t < 1) cj = std::min(cj, c[idx(js.point_a)]);
      if (js.t > 0) cj = std::min(cj, c[idx(js.point_b)]);
      seq.confidence[i] = none ? 0.0f : cj;
      const int leaf = mapping.leaf_target[idx(j)];
      // An untracked hand says nothing about where the wrist points: leave NaN (parent's rotation).
      if (leaf >= 0 && !none && c[idx(leaf)] > 0) leaves[i] = M * p[idx(leaf)];
    }
  }
  rotations_from_positions(seq, &leaves);
  if (leaf_targets_out != nullptr) *leaf_targets_out = std::move(leaves);
  return seq;
}

namespace {
// A change of world frame that keeps the body's canonical axes: positions p -> A p, rotations
// R -> A R D, D the mirror of x when A mirrors (det -1), else the identity, so A R D is a proper
// rotation either way (in a mirrored frame the arm axes swap sides, as in the unity convention).
// The inverse is the same with A^T: A^T (A R D) D = R.
PoseSequence change_frame(const PoseSequence& in, const Mat3& A) {
  const Mat3 D = Vec3(A.determinant() < 0 ? -1.0 : 1.0, 1.0, 1.0).asDiagonal();
  PoseSequence out = in;
  for (std::size_t i = 0; i < out.position_m.size(); ++i) {
    out.position_m[i] = A * in.position_m[i];
    out.rotation[i] = Quat(Mat3(A * in.rotation[i].normalized().toRotationMatrix() * D)).normalized();
  }
  return out;
}
}  // namespace

PoseSequence to_camera_frame(const PoseSequence& internal, const PointMapping& mapping) {
  return change_frame(internal, mapping.camera_to_internal.transpose());
}

PoseSequence from_camera_frame(const PoseSequence& camera, const PointMapping& mapping) {
  return change_frame(camera, mapping.camera_to_internal);
}

}  // namespace posemend
