#include "infer/pose_json.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/json_config.h"
#include "core/text.h"
#include "mocap/point_rows.h"

namespace posemend {

namespace {

constexpr int kValuesPerJoint = 8;
constexpr int kCsvValues = kJointCount * kValuesPerJoint;  // 136
constexpr std::array<const char*, kValuesPerJoint> kComponent = {"x", "y", "z", "qx", "qy", "qz", "qw", "confidence"};


double round6(double v) { return std::round(v * 1e6) / 1e6; }

nlohmann::json frame_json(const PoseSequence& s, int f) {
  nlohmann::json pos = nlohmann::json::array(), rot = nlohmann::json::array();
  for (int j = 0; j < kJointCount; ++j) {
    const Vec3& p = s.position_m[PoseSequence::at(f, j)];
    const Quat& q = s.rotation[PoseSequence::at(f, j)];
    pos.push_back({round6(p.x()), round6(p.y()), round6(p.z())});
    rot.push_back({round6(q.x()), round6(q.y()), round6(q.z()), round6(q.w())});
  }
  return {{"positions", std::move(pos)}, {"rotations", std::move(rot)}};
}

nlohmann::json sequence_json(const PoseSequence& s) {
  nlohmann::json frames = nlohmann::json::array();
  for (int f = 0; f < s.frames; ++f) frames.push_back(frame_json(s, f));
  return frames;
}

std::string value_name(int field) {
  return "joint '" + std::string(kJointNames[idx(field / kValuesPerJoint)]) + "' " + kComponent[idx(field % kValuesPerJoint)];
}

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Checks the values of one joint and stores them. `values` is [x y z qx qy qz qw c] or, when
// !with_rotation, [x y z c], all finite. `column` gives the column of value k (0 = unknown), so
// that an error points at the joint's first offending value. Returns false when the quaternion
// is exactly zero.
bool store_joint(StreamFrame& out, int j, const double* values, bool with_rotation, const SourceLocation& where,
                 const int* column = nullptr) {
  const std::string joint = "joint '" + std::string(kJointNames[idx(j)]) + "'";
  auto at = [&](int k) { return SourceLocation{where.file, where.line, column != nullptr ? column[k] : where.column}; };
  const int c_index = with_rotation ? 7 : 3;
  const double c = values[c_index];
  if (c < 0 || c > 1) throw InputError(at(c_index), joint + " confidence " + number_text(c) + " is outside [0, 1]");
  const Vec3 p(values[0], values[1], values[2]);
  if (!(p.norm() <= kStreamMaxDistanceM))
    throw InputError(at(0), joint + " position (" + number_text(p.x()) + ", " + number_text(p.y()) + ", " +
                                number_text(p.z()) + ") is " + number_text(p.norm()) + " m from the origin; a frame's "
                                "joints must lie within " + number_text(kStreamMaxDistanceM) + " m (metres expected)");
  out.position_m[idx(j)] = p;
  out.confidence[idx(j)] = static_cast<float>(c);
  if (!with_rotation) {
    out.rotation[idx(j)] = Quat::Identity();
    return false;
  }
  const Quat q(values[6], values[3], values[4], values[5]);
  const double n = q.norm();
  if (n == 0) {
    out.rotation[idx(j)] = Quat::Identity();
    return false;
  }
  if (!(std::abs(n - 1.0) <= kStreamQuatNormTolerance))
    throw InputError(at(3), joint + " quaternion has the norm " + number_text(n) + "; expected a unit quaternion (norm 1 +- " +
                                number_text(kStreamQuatNormTolerance) + "), or (0, 0, 0, 0) for none");
  out.rotation[idx(j)] = Quat(q.coeffs() / n);
  return true;
}

// After all joints: a zero quaternion on every joint means positions-only; on some tracked
// joints only, it is an error.
void settle_rotations(StreamFrame& out, const std::array<bool, kJointCount>& has_q, const SourceLocation& where) {
  bool any = false;
  for (bool b : has_q) any = any || b;
  out.has_rotations = any;
  if (!any) return;
  for (int j = 0; j < kJointCount; ++j)
    if (!has_q[idx(j)] && out.confidence[idx(j)] > 0)
      throw InputError(where, "joint '" + std::string(kJointNames[idx(j)]) +
                                  "' has the quaternion (0, 0, 0, 0) but is tracked; give a unit quaternion, or zeros "
                                  "on all 17 joints for positions-only input");
}

void append_float(std::string& s, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, static_cast<float>(v));
  s.append(buf, r.ptr);
}

constexpr std::string_view kBodyHelp = "expected body=N with N an integer in [0, 4294967295] (the sensor's body id)";

// A body id's digits (no sign, no blanks) into `out`; false unless it fits 32 bits unsigned.
bool parse_body_id(std::string_view text, std::uint32_t& out) {
  if (text.empty() || text.front() < '0' || text.front() > '9') return false;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), out);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

}  // namespace

std::optional<std::uint32_t> take_stream_body_field(std::string_view line, const SourceLocation& where, std::size_t& rest) {
  rest = 0;
  const std::size_t b = line.find_first_not_of(" \t");
  if (b == std::string_view::npos || line.compare(b, 4, "body") != 0) return std::nullopt;
  std::size_t e = line.find_first_of(", \t\r", b);
  if (e == std::string_view::npos) e = line.size();
  const std::string_view field = line.substr(b, e - b);
  const SourceLocation at{where.file, where.line, static_cast<int>(b) + 1};
  if (field.size() < 5 || field[4] != '=')
    throw InputError(at, "'" + std::string(field) + "': " + std::string(kBodyHelp));
  std::uint32_t id = 0;
  if (!parse_body_id(field.substr(5), id))
    throw InputError({where.file, where.line, static_cast<int>(b) + 6},
                     "body id '" + std::string(field.substr(5)) + "': " + std::string(kBodyHelp));
  // The separator after the field (blanks, then at most one comma).
  e = std::min(line.find_first_not_of(" \t\r", e), line.size());
  if (e < line.size() && line[e] == ',') ++e;
  rest = e;
  return id;
}

nlohmann::json viewer_json(const PoseSequence& output, const PoseSequence* input, const PoseSequence* ground_truth,
                           const PoseSequence* occlusion_source, Convention convention) {
  POSEMEND_CHECK(input == nullptr || input->frames == output.frames, "viewer_json: input and output lengths differ");
  POSEMEND_CHECK(ground_truth == nullptr || ground_truth->frames == output.frames,
                 "viewer_json: ground truth and output lengths differ");
  POSEMEND_CHECK(occlusion_source == nullptr || occlusion_source->frames == output.frames,
                 "viewer_json: occlusion source and output lengths differ");
  nlohmann::json names = nlohmann::json::array(), parents = nlohmann::json::array();
  for (int j = 0; j < kJointCount; ++j) {
    names.push_back(std::string(kJointNames[idx(j)]));
    parents.push_back(kJointParent[idx(j)]);
  }
  nlohmann::json doc = {{"format", "posemend-viewer"},
                        {"format_version", 1},
                        {"convention", convention_name(convention)},
                        {"units", "metres"},
                        {"fps", output.fps},
                        {"frames", output.frames},
                        {"joint_names", std::move(names)},
                        {"parents", std::move(parents)}};
  nlohmann::json seqs = nlohmann::json::object();
  if (input != nullptr) seqs["input"] = sequence_json(*input);
  seqs["output"] = sequence_json(output);
  if (ground_truth != nullptr) seqs["ground_truth"] = sequence_json(*ground_truth);
  doc["sequences"] = std::move(seqs);
  nlohmann::json occluded = nlohmann::json::array();
  for (int f = 0; f < output.frames; ++f) {
    nlohmann::json o = nlohmann::json::array();
    if (occlusion_source != nullptr)
      for (int j = 0; j < kJointCount; ++j)
        if (occlusion_source->confidence[PoseSequence::at(f, j)] <= 0) o.push_back(j);
    occluded.push_back(std::move(o));
  }
  doc["occluded"] = std::move(occluded);
  return doc;
}

StreamFrame parse_stream_csv_line(std::string_view line, const SourceLocation& where) {
  StreamFrame out;
  std::array<double, kCsvValues> v{};
  std::array<int, kCsvValues> column{};
  std::size_t pos = 0;
  out.body = take_stream_body_field(line, where, pos);
  int field = 0;
  while (true) {
    const std::size_t comma = std::min(line.find(',', pos), line.size());
    std::size_t b = pos, e = comma;
    while (b < e && (line[b] == ' ' || line[b] == '\t')) ++b;
    while (e > b && (line[e - 1] == ' ' || line[e - 1] == '\t' || line[e - 1] == '\r')) --e;
    const SourceLocation at{where.file, where.line, static_cast<int>(b) + 1};
    const std::string_view tok = line.substr(b, e - b);
    if (tok.starts_with("body"))
      throw InputError(at, "'" + std::string(tok) + "': the body id body=N goes first on the line, before the 136 numbers");
    if (field >= kCsvValues)
      throw InputError(at, "more than " + std::to_string(kCsvValues) +
                               " values; expected 17 joints x [x, y, z, qx, qy, qz, qw, confidence]");
    if (tok.empty()) throw InputError(at, value_name(field) + ": empty value, expected a number");
    if (!parse_finite_double(tok, v[idx(field)]))
      throw InputError(at, value_name(field) + ": '" + std::string(tok) + "' is not a finite number");
    column[idx(field)] = at.column;
    ++field;
    if (comma >= line.size()) break;
    pos = comma + 1;
  }
  if (field != kCsvValues)
    throw InputError({where.file, where.line, 0}, "expected " + std::to_string(kCsvValues) +
                                                      " comma-separated numbers (17 joints x [x, y, z, qx, qy, qz, qw, "
                                                      "confidence]), got " + std::to_string(field));
  std::array<bool, kJointCount> has_q{};
  for (int j = 0; j < kJointCount; ++j)
    has_q[idx(j)] = store_joint(out, j, &v[idx(j * kValuesPerJoint)], true, {where.file, where.line, 0},
                                &column[idx(j * kValuesPerJoint)]);
  settle_rotations(out, has_q, {where.file, where.line, 0});
  return out;
}

StreamFrame parse_stream_json_line(std::string_view line, const SourceLocation& where) {
  const nlohmann::json doc = parse_json_text(line, where.file, where.line);
  const SourceLocation at{where.file, where.line, 0};
  if (!doc.is_object()) throw InputError(at, "expected an object {\"joints\": [[x, y, z, qx, qy, qz, qw, confidence] x 17]}");
  for (const auto& item : doc.items())
    if (item.key() != "joints" && item.key() != "body")
      // The message of before "body" existed (pinned by tests/test_denoise.cpp); "body" is in --help.
      throw InputError(at, "unknown key '" + item.key() + "', expected only \"joints\"");
  StreamFrame out;
  if (const auto body = doc.find("body"); body != doc.end()) {
    if (!body->is_number_unsigned() || body->get<std::uint64_t>() > 0xFFFFFFFFull)
      throw InputError(at, "/body: expected an integer in [0, 4294967295] (the sensor's body id), got " +
                               (body->is_number() ? body->dump() : std::string(body->type_name())));
    out.body = static_cast<std::uint32_t>(body->get<std::uint64_t>());
  }
  if (!doc.contains("joints")) throw InputError(at, "missing \"joints\": [[x, y, z, qx, qy, qz, qw, confidence] x 17]");
  const nlohmann::json& joints = doc["joints"];
  if (!joints.is_array() || joints.size() != kJointCount)
    throw InputError(at, "/joints: expected an array of 17 joints, got " +
                             (joints.is_array() ? std::to_string(joints.size()) + " entries" : std::string(joints.type_name())));
  std::array<bool, kJointCount> has_q{};
  std::size_t width = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const nlohmann::json& jv = joints[idx(j)];
    const std::string path = "/joints/" + std::to_string(j) + " (" + std::string(kJointNames[idx(j)]) + ")";
    if (!jv.is_array() || (jv.size() != 8 && jv.size() != 4))
      throw InputError(at, path + ": expected [x, y, z, qx, qy, qz, qw, confidence] or [x, y, z, confidence]");
    if (j == 0) width = jv.size();
    if (jv.size() != width)
      throw InputError(at, path + ": has " + std::to_string(jv.size()) + " values, joint 0 has " + std::to_string(width) +
                               " (every joint must have the same form)");
    std::array<double, 8> v{};
    for (std::size_t k = 0; k < width; ++k) {
      if (!jv[k].is_number())
        throw InputError(at, path + "/" + std::to_string(k) + ": expected a number, got " + std::string(jv[k].type_name()));
      v[k] = jv[k].get<double>();
    }
    has_q[idx(j)] = store_joint(out, j, v.data(), width == 8, at);
  }
  settle_rotations(out, has_q, at);
  return out;
}

std::string format_stream_csv_line(const StreamFrame& frame) {
  std::string s;
  s.reserve(1600);
  if (frame.body) s += "body=" + std::to_string(*frame.body) + ",";
  for (int j = 0; j < kJointCount; ++j) {
    const Vec3& p = frame.position_m[idx(j)];
    const Quat& q = frame.rotation[idx(j)];
    const double vals[8] = {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w(), static_cast<double>(frame.confidence[idx(j)])};
    for (int k = 0; k < 8; ++k) {
      if (j > 0 || k > 0) s.push_back(',');
      append_float(s, vals[k]);
    }
  }
  return s;
}

std::string format_stream_json_line(const StreamFrame& frame) {
  std::string s = "{";
  s.reserve(1700);
  if (frame.body) s += "\"body\":" + std::to_string(*frame.body) + ",";
  s += "\"joints\":[";
  for (int j = 0; j < kJointCount; ++j) {
    const Vec3& p = frame.position_m[idx(j)];
    const Quat& q = frame.rotation[idx(j)];
    const double vals[8] = {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w(), static_cast<double>(frame.confidence[idx(j)])};
    if (j > 0) s.push_back(',');
    s.push_back('[');
    for (int k = 0; k < 8; ++k) {
      if (k > 0) s.push_back(',');
      append_float(s, vals[k]);
    }
    s.push_back(']');
  }
  s += "]}";
  return s;
}

StreamFrame parse_stream_points_line(std::string_view given, const SourceLocation& where, const PointMapping& m) {
  // A leading body=N field is blanked out, so that the columns of errors stay the line's own.
  std::size_t rest = 0;
  const std::optional<std::uint32_t> body = take_stream_body_field(given, {where.file, where.line, 0}, rest);
  std::string line(given);
  std::fill(line.begin(), line.begin() + static_cast<std::ptrdiff_t>(rest), ' ');
  int values = 0;  // one point's worth ("x y z [c]") would read as the start of a point-per-line file
  for (std::size_t i = 0; i < line.size();) {
    i = line.find_first_not_of(" \t\r,", i);
    if (i == std::string::npos) break;
    ++values;
    i = line.find_first_of(" \t\r,", i);
  }
  if (values == 3 || values == 4)
    throw InputError({where.file, where.line, 1}, "one point on the line, expected one frame per line (" + std::to_string(3 * m.point_count()) +
                                                      " or " + std::to_string(4 * m.point_count()) + " values for layout '" + m.source + "')");
  SensorPoints points;
  try {
    points = parse_point_rows(line, where.file, m);
  } catch (const InputError& e) {
    throw InputError({where.file, where.line, e.where().column}, e.message());
  }
  POSEMEND_CHECK(points.frames == 1, "a line of 3N or 4N values is one frame");
  const PoseSequence s = map_sensor_points(points, m, where.file, 30.0);
  StreamFrame f;
  std::copy(s.position_m.begin(), s.position_m.end(), f.position_m.begin());
  std::copy(s.rotation.begin(), s.rotation.end(), f.rotation.begin());
  std::copy(s.confidence.begin(), s.confidence.end(), f.confidence.begin());
  f.has_rotations = true;
  f.body = body;
  return f;
}

void stream_frame_to_camera(StreamFrame& f, const PointMapping& m) {
  PoseSequence s;
  s.resize(1);
  std::copy(f.position_m.begin(), f.position_m.end(), s.position_m.begin());
  std::copy(f.rotation.begin(), f.rotation.end(), s.rotation.begin());
  const PoseSequence c = to_camera_frame(s, m);
  std::copy(c.position_m.begin(), c.position_m.end(), f.position_m.begin());
  std::copy(c.rotation.begin(), c.rotation.end(), f.rotation.begin());
}

void validate_viewer_json(const nlohmann::json& doc, const std::string& file) {
  auto fail = [&file](const std::string& path, const std::string& what) {
    throw InputError({file, 0, 0}, path + ": " + what);
  };
  if (!doc.is_object()) fail("/", "expected a JSON object (a posemend-viewer document from posemend denoise --format json)");
  if (!doc.contains("format") || doc["format"] != "posemend-viewer")
    fail("/format", "expected \"posemend-viewer\" (write one with posemend denoise --format json), got " +
                        (doc.contains("format") ? doc["format"].dump() : std::string("nothing")));
  if (doc.contains("format_version") && doc["format_version"] != 1)
    fail("/format_version", "version " + doc["format_version"].dump() + " is not supported (supported: 1)");
  if (!doc.contains("fps") || !doc["fps"].is_number() || !(doc["fps"].get<double>() > 0)) fail("/fps", "expected a positive number");
  if (!doc.contains("frames") || !doc["frames"].is_number_integer() || doc["frames"].get<long>() < 1)
    fail("/frames", "expected a positive integer");
  const auto frames = static_cast<std::size_t>(doc["frames"].get<long>());
  if (doc.contains("convention") && (!doc["convention"].is_string() || !kConventionNames.find(doc["convention"].get<std::string>())))
    fail("/convention", "expected \"native\" or \"unity\"");
  if (!doc.contains("sequences") || !doc["sequences"].is_object()) fail("/sequences", "expected an object");
  const nlohmann::json& seqs = doc["sequences"];
  if (!seqs.contains("output")) fail("/sequences/output", "missing");
  for (const auto& [key, seq] : seqs.items()) {
    const std::string at = "/sequences/" + key;
    if (key != "output" && key != "input" && key != "ground_truth") fail(at, "unknown sequence (expected output, input, ground_truth)");
    if (!seq.is_array() || seq.size() != frames) fail(at, "expected " + std::to_string(frames) + " frames");
    for (std::size_t f = 0; f < frames; ++f) {
      for (const auto& [field, width] : {std::pair<const char*, std::size_t>{"positions", 3}, {"rotations", 4}}) {
        const std::string fat = at + "/" + std::to_string(f) + "/" + field;
        if (!seq[f].is_object() || !seq[f].contains(field) || !seq[f][field].is_array() || seq[f][field].size() != 17)
          fail(fat, "expected 17 joints");
        for (std::size_t j = 0; j < 17; ++j) {
          const nlohmann::json& v = seq[f][field][j];
          bool ok = v.is_array() && v.size() == width;
          for (std::size_t k = 0; ok && k < width; ++k) ok = v[k].is_number();
          if (!ok) fail(fat + "/" + std::to_string(j), "expected " + std::to_string(width) + " numbers");
        }
      }
    }
  }
  if (doc.contains("occluded")) {
    const nlohmann::json& occ = doc["occluded"];
    if (!occ.is_array() || occ.size() != frames) fail("/occluded", "expected " + std::to_string(frames) + " lists of joint indices");
    for (std::size_t f = 0; f < frames; ++f) {
      bool ok = occ[f].is_array();
      for (std::size_t k = 0; ok && k < occ[f].size(); ++k)
        ok = occ[f][k].is_number_integer() && occ[f][k].get<long>() >= 0 && occ[f][k].get<long>() < 17;
      if (!ok) fail("/occluded/" + std::to_string(f), "expected a list of joint indices 0..16");
    }
  }
}

}  // namespace posemend
