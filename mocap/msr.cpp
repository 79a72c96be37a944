#include "mocap/msr.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "mocap/limits.h"
#include "mocap/retarget.h"
#include "mocap/text.h"

namespace posemend {

namespace {

std::size_t idx(int i) { return static_cast<std::size_t>(i); }

bool parse_axis(std::string_view s, Vec3& axis) {
  if (s.size() != 2 || (s[0] != '+' && s[0] != '-') || s[1] < 'x' || s[1] > 'z') return false;
  axis = Vec3::Unit(s[1] - 'x') * (s[0] == '-' ? -1.0 : 1.0);
  return true;
}

void expect_line_end(TextScanner& s, const char* expected) {
  if (!s.at_line_end()) {
    const Token extra = s.token();
    s.fail(extra, "unexpected '" + std::string(extra.text) + "', expected " + expected);
  }
}

int point_or_fail(TextScanner& s, const Token& t) {
  if (t.empty()) s.fail(t, "missing point name, expected one of the 20 MSR point names (mocap/msr.h)");
  const int p = msr_point_index(t.text);
  if (p < 0) s.fail(t, "unknown MSR point '" + std::string(t.text) + "', expected a name from mocap/msr.h kMsrPointNames");
  return p;
}

}  // namespace

int msr_point_index(std::string_view name) {
  for (int i = 0; i < kMsrPointCount; ++i)
    if (kMsrPointNames[idx(i)] == name) return i;
  return -1;
}

bool is_msr_file_name(const std::string& path) {
  const std::string name = std::filesystem::path(path).filename().string();
  static constexpr std::string_view kSuffix = "_skeleton3D.txt";
  return name.size() > kSuffix.size() && name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) == 0;
}

MsrMapping parse_msr_mapping(std::string_view text, const std::string& file_name) {
  TextScanner s(text, file_name);
  MsrMapping m;
  m.file = file_name;
  m.leaf_target.fill(-1);
  std::array<bool, kJointCount> seen{}, seen_leaf{};
  bool seen_axes = false;
  s.skip_empty_lines('#');
  if (s.at_end()) s.fail_here("empty mapping file, expected 'source NAME', 'axes AX AY AZ' and one line per Kinect17 joint");
  while (true) {
    s.skip_empty_lines('#');
    if (s.at_end()) break;
    const Token first = s.token();
    if (first.text == "source") {
      m.source = std::string(s.rest_of_line().text);
      continue;
    }
    if (first.text == "axes") {
      if (seen_axes) s.fail(first, "'axes' given twice, expected it once");
      seen_axes = true;
      std::array<bool, 3> used{};
      for (int r = 0; r < 3; ++r) {
        const Token a = s.token();
        Vec3 axis;
        if (!parse_axis(a.text, axis))
          s.fail(a, "camera axis '" + std::string(a.text) + "', expected +x, -x, +y, -y, +z or -z");
        const int k = a.text[1] - 'x';
        if (used[idx(k)]) s.fail(a, "camera axis " + std::string(1, a.text[1]) + " used twice, expected a permutation of x, y, z");
        used[idx(k)] = true;
        m.camera_to_internal.row(r) = axis.transpose();
      }
      expect_line_end(s, "the end of the line after three axes");
      s.next_line();
      continue;
    }
    if (first.text == "leaf") {
      const Token jt = s.token();
      const int j = joint_index(jt.text);
      if (j < 0) s.fail(jt, "unknown Kinect17 joint '" + std::string(jt.text) + "', expected a name from mocap/kinect17.h");
      if (kJointChild[idx(j)] >= 0)
        s.fail(jt, "joint '" + std::string(jt.text) + "' is not a leaf, expected head, left_wrist, right_wrist, left_ankle or right_ankle");
      if (seen_leaf[idx(j)]) s.fail(jt, "leaf target of '" + std::string(jt.text) + "' given twice");
      seen_leaf[idx(j)] = true;
      m.leaf_target[idx(j)] = point_or_fail(s, s.token());
      expect_line_end(s, "the end of the line after 'leaf JOINT POINT'");
      s.next_line();
      continue;
    }
    const int j = joint_index(first.text);
    if (j < 0)
      s.fail(first, "unknown Kinect17 joint '" + std::string(first.text) +
                        "', expected 'source', 'axes', 'leaf' or a name from mocap/kinect17.h");
    if (seen[idx(j)]) s.fail(first, "joint '" + std::string(first.text) + "' mapped twice");
    seen[idx(j)] = true;
    MsrJointSource& js = m.joints[idx(j)];
    js.where = s.location(first);
    const Token parent = s.token();
    const int want_parent = kJointParent[idx(j)];
    const std::string want_parent_name = want_parent < 0 ? "-" : std::string(kJointNames[idx(want_parent)]);
    if (parent.text != want_parent_name)
      s.fail(parent, "parent of '" + std::string(first.text) + "' is '" + std::string(parent.text) +
                         "', the Kinect17 layout has '" + want_parent_name + "'");
    js.point_a = point_or_fail(s, s.token());
    const Token t = s.token();
    js.t = s.to_double(t, "fraction t");
    if (js.t < 0 || js.t > 1) s.fail(t, "fraction t = " + std::string(t.text) + ", expected a value in [0, 1]");
    js.point_b = point_or_fail(s, s.token());
    expect_line_end(s, "the end of the line after JOINT PARENT POINT_A T POINT_B");
    s.next_line();
  }
  if (!seen_axes) s.fail_here("no 'axes AX AY AZ' line, expected how camera space maps to the internal frame");
  for (int j = 0; j < kJointCount; ++j)
    if (!seen[idx(j)])
      s.fail_here("joint '" + std::string(kJointNames[idx(j)]) + "' is not mapped, expected all 17 Kinect17 joints");
  return m;
}

MsrMapping read_msr_mapping(const std::string& path) {
  const std::string text = read_text_file(path);
  return parse_msr_mapping(text, path);
}

MsrRecording parse_msr(std::string_view text, const std::string& file_name, const MsrMapping& mapping, double fps) {
  POSEMEND_CHECK(fps > 0, "the frame rate must be positive");
  for (int j = 0; j < kJointCount; ++j) {
    const MsrJointSource& js = mapping.joints[idx(j)];
    POSEMEND_CHECK(js.point_a >= 0 && js.point_a < kMsrPointCount && js.point_b >= 0 && js.point_b < kMsrPointCount &&
                       mapping.leaf_target[idx(j)] < kMsrPointCount,
                   "the MSR mapping is not loaded (use parse_msr_mapping or read_msr_mapping)");
  }
  TextScanner s(text, file_name);  // rejects binary data
  MsrRecording rec;
  static constexpr const char* kValueNames[4] = {"x", "y", "z", "c"};

  // Read every line: exactly four finite numbers. A trailing newline (or trailing blank lines)
  // at the end of the file is fine; a blank line between points is not.
  std::vector<MsrPoint>& pts = rec.points;
  pts.reserve(text.size() / 36 + 20);
  int last_line = 0;
  while (true) {
    const int line = s.line();
    if (s.at_line_end()) {
      // Blank line: fine only if nothing but blank lines follows.
      s.skip_empty_lines();
      if (s.at_end()) break;
      throw InputError({file_name, line, 1}, "empty line, expected 'x y z c' (point " +
                                                 std::to_string(pts.size() % kMsrPointCount + 1) + " of 20 of frame " +
                                                 std::to_string(pts.size() / kMsrPointCount + 1) + ")");
    }
    const int point = static_cast<int>(pts.size() % kMsrPointCount);
    auto what = [&](int k) {
      return std::string(kMsrPointNames[idx(point)]) + " (line " + std::to_string(point + 1) + " of its frame) " +
             kValueNames[k];
    };
    double v[4];
    int c_column = 0;
    for (int k = 0; k < 4; ++k) {
      if (k == 3) {
        s.skip_blanks();
        c_column = s.column();
      }
      const auto r = s.next_double(v[k]);
      if (r == TextScanner::Scan::kBad) s.to_double(s.token(), what(k));  // throws the located error
      if (r == TextScanner::Scan::kEnd)
        s.fail_here(what(k) + ": missing value, expected 4 numbers 'x y z c' on the line, found " + std::to_string(k));
      if (k < 3 && std::abs(v[k]) > limits::kMaxPositionM)
        throw InputError(s.last_number_location(), limits::implausible(what(k), v[k], limits::kMaxPositionM, "m"));
    }
    if (!s.at_line_end()) {
      const Token extra = s.token();
      s.fail(extra, "unexpected '" + std::string(extra.text) + "', expected 4 numbers 'x y z c' on the line");
    }
    if (v[3] < 0 || v[3] > 1) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", v[3]);
      throw InputError({file_name, line, c_column}, what(3) + " = " + buf + ", expected a confidence in [0, 1]");
    }
    pts.push_back({Vec3(v[0], v[1], v[2]), static_cast<float>(v[3])});
    last_line = line;
    s.next_line();
  }
  if (pts.empty()) throw InputError({file_name, 1, 1}, "empty file, expected 20 lines 'x y z c' per frame");
  if (pts.size() % kMsrPointCount != 0) {
    const std::size_t frame = pts.size() / kMsrPointCount;
    const std::size_t have = pts.size() % kMsrPointCount;
    throw InputError({file_name, last_line, 1},
                     "the file ends in the middle of frame " + std::to_string(frame + 1) + " (this is its line " +
                         std::to_string(have) + " of 20): " + std::to_string(pts.size()) +
                         " lines, expected a multiple of 20 (one line per point, 20 points per frame)");
  }

  const int frames = static_cast<int>(pts.size() / kMsrPointCount);
  // The take's name: `a01_s02_e03` from `.../a01_s02_e03_skeleton3D.txt`.
  rec.sequence.name = std::filesystem::path(file_name).filename().string();
  if (is_msr_file_name(file_name)) rec.sequence.name.resize(rec.sequence.name.size() - std::string_view("_skeleton3D.txt").size());
  else rec.sequence.name = std::filesystem::path(file_name).stem().string();
  rec.sequence.fps = fps;
  rec.sequence.resize(frames);
  rec.no_skeleton.assign(idx(frames), 0);
  rec.leaf_targets.assign(idx(frames) * kJointCount, Vec3::Constant(std::numeric_limits<double>::quiet_NaN()));
  const Mat3& M = mapping.camera_to_internal;
  for (int f = 0; f < frames; ++f) {
    const MsrPoint* p = pts.data() + idx(f) * kMsrPointCount;
    bool any = false;
    for (int k = 0; k < kMsrPointCount; ++k) any = any || p[k].c != 0;
    const bool none = !any;
    rec.no_skeleton[idx(f)] = none ? 1 : 0;
    rec.no_skeleton_frames += none ? 1 : 0;
    // Confidence a point contributes: structural points none (1); detected points their c.
    auto conf = [&](int k) { return kMsrStructural[idx(k)] ? 1.0f : p[k].c; };
    for (int j = 0; j < kJointCount; ++j) {
      const MsrJointSource& js = mapping.joints[idx(j)];
      const Vec3& a = p[js.point_a].camera_m;
      const Vec3& b = p[js.point_b].camera_m;
      const std::size_t i = PoseSequence::at(f, j);
      rec.sequence.position_m[i] = M * (a + js.t * (b - a));
      float c = 1.0f;
      if (js.t < 1) c = std::min(c, conf(js.point_a));
      if (js.t > 0) c = std::min(c, conf(js.point_b));
      rec.sequence.confidence[i] = none ? 0.0f : c;
      const int leaf = mapping.leaf_target[idx(j)];
      // An untracked hand says nothing about where the wrist points: leave NaN (parent's rotation).
      if (leaf >= 0 && !none && conf(leaf) > 0) rec.leaf_targets[i] = M * p[leaf].camera_m;
    }
  }
  rotations_from_positions(rec.sequence, &rec.leaf_targets);
  return rec;
}

MsrRecording read_msr(const std::string& path, const MsrMapping& mapping, double fps) {
  const std::string text = read_text_file(path);
  return parse_msr(text, path, mapping, fps);
}

}  // namespace posemend
