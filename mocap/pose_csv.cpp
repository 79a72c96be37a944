#include "mocap/pose_csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "core/text.h"
#include "mocap/limits.h"

namespace posemend {

Convention parse_convention(const std::string& s) {
  if (const auto c = kConventionNames.find(s)) return *c;
  throw std::invalid_argument("convention '" + s + "', expected " + kConventionNames.alternatives());
}

// The table's names are string literals, so their views end at a NUL.
const char* convention_name(Convention c) { return kConventionNames.name(c).data(); }

PoseSequence with_convention(const PoseSequence& seq, Convention to) {
  if (to == Convention::kNative) return seq;
  PoseSequence out = seq;
  for (auto& p : out.position_m) p = mirror_x(p);
  for (auto& q : out.rotation) q = mirror_x(q);
  return out;
}

namespace {
void append_number(std::string& out, double v) {
  char buf[32];
  // 9 significant digits: positions to the micrometre, quaternions to 1e-9.
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9);
  out.append(buf, r.ptr);
}
}  // namespace

std::string format_pose_csv(const PoseSequence& seq_native, Convention convention, const std::string& frame) {
  const PoseSequence seq = with_convention(seq_native, convention);
  std::string out;
  out.reserve(static_cast<std::size_t>(seq.frames) * kJointCount * 90 + 128);
  out += "# posemend kinect17 csv v1 convention=";
  out += convention_name(convention);
  out += " fps=";
  append_number(out, seq.fps);
  if (!frame.empty()) out += " frame=" + frame;
  out += "\nframe,joint,x,y,z,qx,qy,qz,qw,confidence\n";
  for (int f = 0; f < seq.frames; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      out += std::to_string(f);
      out += ',';
      out += kJointNames[static_cast<std::size_t>(j)];
      const Vec3& p = seq.position_m[i];
      const Quat& q = seq.rotation[i];
      for (double v : {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w(), static_cast<double>(seq.confidence[i])}) {
        out += ',';
        append_number(out, v);
      }
      out += '\n';
    }
  }
  return out;
}

void write_pose_csv(const PoseSequence& seq, const std::string& path, Convention convention, const std::string& frame) {
  write_file_atomically(path, format_pose_csv(seq, convention, frame));
}

namespace {

// The optional comment line: `convention=`, `fps=` and ` frame=` values into result.
void read_comment_line(TextScanner& s, PoseCsv& result) {
  const Token comment = s.rest_of_line();
  const std::string c(comment.text);
  if (const auto p = c.find("convention="); p != std::string::npos) {
    const std::string v = c.substr(p + 11, c.find(' ', p) == std::string::npos ? std::string::npos : c.find(' ', p) - p - 11);
    try {
      result.file_convention = parse_convention(v);
    } catch (const std::invalid_argument& e) {
      s.fail(comment, e.what());
    }
  }
  if (const auto p = c.find("fps="); p != std::string::npos) {
    const auto end = c.find(' ', p);
    double v = 0;
    if (!parse_finite_double(c.substr(p + 4, end == std::string::npos ? std::string::npos : end - p - 4), v) || v <= 0)
      s.fail(comment, "fps in the comment line is not a positive number");
    if (v < limits::kMinRateHz || v > limits::kMaxRateHz)
      s.fail(comment, limits::out_of_range("fps in the comment line:", v, limits::kMinRateHz, limits::kMaxRateHz, "Hz"));
    result.sequence.fps = v;
    result.had_fps = true;
  }
  if (const auto p = c.find(" frame="); p != std::string::npos) {
    const auto end = c.find(' ', p + 1);
    result.frame = c.substr(p + 7, end == std::string::npos ? std::string::npos : end - p - 7);
    result.frame_where = s.location(comment);
    const bool ok = !result.frame.empty() && std::all_of(result.frame.begin(), result.frame.end(), [](char ch) {
      return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '-' || ch == '_';
    });
    if (!ok) s.fail(comment, "frame in the comment line is not a layout name, expected e.g. frame=msr-action3d");
  }
}

// A data row split on commas, with each field's column for messages.
struct CsvRow {
  std::string_view fields[10];
  int cols[10] = {};
  int count = 0;  // fields in the row (only the first 10 are kept)
  int line = 0;
  Token token(int k) const { return Token{fields[k], line, cols[k]}; }
};

CsvRow split_row(const Token& row) {
  CsvRow r;
  r.line = row.line;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= row.text.size(); ++i) {
    if (i == row.text.size() || row.text[i] == ',') {
      if (r.count < 10) {
        r.fields[r.count] = row.text.substr(start, i - start);
        r.cols[r.count] = row.column + static_cast<int>(start);
      }
      ++r.count;
      start = i + 1;
    }
  }
  return r;
}

// The frames read so far and, per frame, which joints have their row.
struct FrameTracker {
  std::vector<std::array<bool, kJointCount>> seen;
  int line_of_frame_start = 0;

  // Fails at `where` when the last frame lacks a joint's row.
  void require_complete(TextScanner& s, int frames, const Token* where) const {
    for (int j = 0; j < kJointCount; ++j) {
      if (seen.back()[idx(j)]) continue;
      const std::string m = "frame " + std::to_string(frames - 1) + " (from line " + std::to_string(line_of_frame_start) +
                            ") has no row for joint '" + std::string(kJointNames[idx(j)]) + "'";
      if (where != nullptr) s.fail(*where, m);
      s.fail_here(m);
    }
  }
};

// Frame numbers run consecutively from 0: a row either continues the last frame or starts the
// next one (which the last must have completed).
void advance_frame(TextScanner& s, const CsvRow& row, PoseSequence& seq, FrameTracker& t) {
  const Token tok = row.token(0);
  const long long frame = s.to_int(tok, "frame");
  if (frame < 0) s.fail(tok, "negative frame number");
  if (frame == seq.frames) {
    if (seq.frames > 0) t.require_complete(s, seq.frames, &tok);
    t.seen.push_back({});
    seq.frames += 1;
    seq.position_m.resize(static_cast<std::size_t>(seq.frames) * kJointCount, Vec3::Zero());
    seq.rotation.resize(static_cast<std::size_t>(seq.frames) * kJointCount, Quat::Identity());
    seq.confidence.resize(static_cast<std::size_t>(seq.frames) * kJointCount, 0.0f);
    t.line_of_frame_start = row.line;
  } else if (seq.frames == 0) {
    s.fail(tok, "first frame is " + std::to_string(frame) + ", expected 0 (frames are numbered from 0)");
  } else if (frame != seq.frames - 1) {
    s.fail(tok, "frame " + std::to_string(frame) + " after frame " + std::to_string(seq.frames - 1) + ", expected frame " +
                    std::to_string(seq.frames - 1) + " or " + std::to_string(seq.frames) + " (frames must be consecutive from 0)");
  }
}

// The joint's values of a row (its frame already advanced to) into the last frame.
void read_joint_row(TextScanner& s, const CsvRow& row, PoseSequence& seq, FrameTracker& t) {
  const int j = joint_index(row.fields[1]);
  if (j < 0) s.fail(row.token(1), "unknown joint '" + std::string(row.fields[1]) + "', expected a Kinect17 joint name");
  auto& seen_frame = t.seen.back();
  if (seen_frame[idx(j)]) s.fail(row.token(1), "joint '" + std::string(row.fields[1]) + "' twice in frame " + std::to_string(seq.frames - 1));
  seen_frame[idx(j)] = true;
  double v[8];
  static const char* kNames[8] = {"x", "y", "z", "qx", "qy", "qz", "qw", "confidence"};
  for (int k = 0; k < 8; ++k) v[k] = s.to_double(row.token(k + 2), kNames[k]);
  for (int k = 0; k < 3; ++k)
    if (std::abs(v[k]) > limits::kMaxPositionM)
      s.fail(row.token(k + 2), limits::implausible(std::string("position ") + kNames[k], v[k], limits::kMaxPositionM, "m"));
  const std::size_t i = PoseSequence::at(seq.frames - 1, j);
  const float conf = static_cast<float>(v[7]);
  if (conf < 0 || conf > 1) s.fail(row.token(9), "confidence " + std::string(row.fields[9]) + ", expected a value in [0, 1]");
  Quat q(v[6], v[3], v[4], v[5]);
  const double qn = q.coeffs().stableNorm();  // no overflow for huge components
  // A tracked joint's rotation is a unit quaternion; an occluded one's is ignored, but no
  // rotation is longer than 1 (a zero one, which some writers emit, reads as the identity).
  constexpr double kTol = limits::kQuaternionNormTolerance;
  if ((conf > 0 && std::abs(qn - 1) > kTol) || qn > 1 + kTol)
    s.fail(row.token(5), "rotation of '" + std::string(row.fields[1]) + "' has norm " + limits::number(qn) +
                             ", expected a unit quaternion (norm within " + limits::number(kTol) + " of 1" +
                             (conf > 0 ? ")" : "; an occluded joint's may be shorter)"));
  seq.position_m[i] = Vec3(v[0], v[1], v[2]);
  seq.rotation[i] = qn > 0 ? Quat(q.coeffs() / qn) : Quat::Identity();
  seq.confidence[i] = conf;
}

}  // namespace

PoseCsv parse_pose_csv(std::string_view text, const std::string& file_name, Convention convention, double fps) {
  TextScanner s(text, file_name);
  PoseCsv result;
  result.file_convention = convention;
  PoseSequence& seq = result.sequence;
  seq.fps = fps;
  s.skip_empty_lines();
  if (s.at_end()) s.fail_here("empty file, expected a Kinect17 CSV (frame,joint,x,y,z,qx,qy,qz,qw,confidence)");
  if (s.peek() == '#') read_comment_line(s, result);
  s.skip_empty_lines();
  const Token header = s.rest_of_line();
  if (header.text != "frame,joint,x,y,z,qx,qy,qz,qw,confidence")
    s.fail(header, "header '" + std::string(header.text) + "', expected 'frame,joint,x,y,z,qx,qy,qz,qw,confidence'");
  FrameTracker frames;
  while (true) {
    s.skip_empty_lines();
    if (s.at_end()) break;
    const Token line = s.rest_of_line();
    const CsvRow row = split_row(line);
    if (row.count != 10)
      s.fail(line, "row has " + std::to_string(row.count) + " fields, expected 10 (frame,joint,x,y,z,qx,qy,qz,qw,confidence)");
    advance_frame(s, row, seq, frames);
    read_joint_row(s, row, seq, frames);
  }
  if (seq.frames == 0) s.fail_here("no rows, expected at least one frame");
  frames.require_complete(s, seq.frames, nullptr);
  if (result.file_convention == Convention::kUnity) seq = with_convention(seq, Convention::kUnity);  // back to native
  return result;
}

PoseCsv read_pose_csv(const std::string& path, Convention convention, double fps) {
  const std::string text = read_text_file(path);
  return parse_pose_csv(text, path, convention, fps);
}

PoseSequence resample(const PoseSequence& seq, double fps) {
  POSEMEND_CHECK(fps > 0 && seq.fps > 0, "frame rates must be positive");
  if (seq.frames == 0 || std::abs(fps - seq.fps) < 1e-12) {
    PoseSequence same = seq;
    same.fps = fps;
    return same;
  }
  const double duration = (seq.frames - 1) / seq.fps;
  const double frames = std::floor(duration * fps + 1e-9) + 1;
  if (!(frames <= static_cast<double>(limits::kMaxFrames)))
    throw InputError({seq.name, 0, 0}, "resampling " + std::to_string(seq.frames) + " frames at " + limits::number(seq.fps) +
                                           " Hz to " + limits::number(fps) + " Hz would give " + limits::number(frames) +
                                           " frames, more than the limit of " + std::to_string(limits::kMaxFrames));
  const int out_frames = static_cast<int>(frames);
  PoseSequence out;
  out.name = seq.name;
  out.fps = fps;
  out.resize(out_frames);
  for (int k = 0; k < out_frames; ++k) {
    const double src = k * seq.fps / fps;
    const int a = std::min(static_cast<int>(std::floor(src)), seq.frames - 1);
    const int b = std::min(a + 1, seq.frames - 1);
    const double t = src - a;
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t ia = PoseSequence::at(a, j), ib = PoseSequence::at(b, j), o = PoseSequence::at(k, j);
      out.position_m[o] = (1 - t) * seq.position_m[ia] + t * seq.position_m[ib];
      out.rotation[o] = positive_hemisphere(slerp_shortest(seq.rotation[ia], seq.rotation[ib], t));
      out.confidence[o] = t < 0.5 ? seq.confidence[ia] : seq.confidence[ib];
    }
  }
  return out;
}

}  // namespace posemend
