#include "mocap/msr.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "core/text.h"
#include "mocap/limits.h"
#include "mocap/retarget.h"

namespace posemend {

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

int msr_subject_of(const std::string& path) {
  if (!is_msr_file_name(path)) return -1;
  const std::string name = std::filesystem::path(path).filename().string();
  const auto two_digits = [&](std::size_t at) {
    return std::isdigit(static_cast<unsigned char>(name[at])) != 0 && std::isdigit(static_cast<unsigned char>(name[at + 1])) != 0;
  };
  // "aAA_sSS_eEE" and the suffix: the name is longer than 11 characters.
  if (name[0] != 'a' || !two_digits(1) || name.compare(3, 2, "_s") != 0 || !two_digits(5) || name.compare(7, 2, "_e") != 0 ||
      !two_digits(9))
    return -1;
  const int subject = (name[5] - '0') * 10 + (name[6] - '0');
  return subject >= 1 ? subject : -1;
}

const PointVocabulary& msr_vocabulary() {
  static const PointVocabulary v = [] {
    PointVocabulary out;
    for (int i = 0; i < kMsrPointCount; ++i) {
      out.names.emplace_back(kMsrPointNames[idx(i)]);
      out.structural.push_back(kMsrStructural[idx(i)] ? 1 : 0);
    }
    out.sensor_count = kMsrPointCount;
    out.noun = "MSR point";
    out.names_from = "mocap/msr.h kMsrPointNames";
    return out;
  }();
  return v;
}

MsrMapping parse_msr_mapping(std::string_view text, const std::string& file_name) {
  MsrMapping m = parse_point_mapping(text, file_name, &msr_vocabulary());
  if (m.point_count() != kMsrPointCount)
    throw InputError({file_name, 0, 0}, "its 'points' lines list " + std::to_string(m.point_count()) +
                                            " points, an MSR Action3D mapping needs the 20 of mocap/msr.h");
  return m;
}

MsrMapping read_msr_mapping(const std::string& path) {
  const std::string text = read_text_file(path);
  return parse_msr_mapping(text, path);
}

MsrRecording parse_msr(std::string_view text, const std::string& file_name, const MsrMapping& mapping, double fps) {
  POSEMEND_CHECK(mapping.point_count() == kMsrPointCount, "the MSR mapping is not loaded (use parse_msr_mapping or read_msr_mapping)");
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
  SensorPoints sp;
  sp.frames = frames;
  sp.point_count = kMsrPointCount;
  sp.camera.reserve(pts.size());
  sp.raw_confidence.reserve(pts.size());
  for (const MsrPoint& p : pts) {
    sp.camera.push_back(p.camera_m);
    sp.raw_confidence.push_back(static_cast<double>(p.c));
  }
  // A frame with c = 0 on all 20 lines (structural ones included) has no skeleton.
  rec.no_skeleton.assign(idx(frames), 0);
  sp.present.assign(idx(frames), 1);
  for (int f = 0; f < frames; ++f) {
    bool any = false;
    for (int k = 0; k < kMsrPointCount; ++k) any = any || pts[idx(f) * kMsrPointCount + idx(k)].c != 0;
    rec.no_skeleton[idx(f)] = any ? 0 : 1;
    sp.present[idx(f)] = any ? 1 : 0;
    rec.no_skeleton_frames += any ? 0 : 1;
  }
  const std::string name = rec.sequence.name;
  rec.sequence = map_sensor_points(sp, mapping, name, fps, &rec.leaf_targets);
  return rec;
}

MsrRecording read_msr(const std::string& path, const MsrMapping& mapping, double fps) {
  const std::string text = read_text_file(path);
  return parse_msr(text, path, mapping, fps);
}

}  // namespace posemend
