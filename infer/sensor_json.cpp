#include "infer/sensor_json.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

#include "core/error.h"
#include "core/json_config.h"
#include "core/text.h"
#include "mocap/limits.h"

namespace posemend {

namespace {

using nlohmann::json;


[[noreturn]] void fail(const std::string& file, const std::string& path, const std::string& message) {
  throw InputError({file, 0, 0}, (path.empty() ? "/" : path) + ": " + message);
}

std::string shown(const json& v) {
  std::string s = v.dump();
  if (s.size() > 40) s = s.substr(0, 40) + "...";
  return s;
}

const json& member(const json& obj, const char* key, const std::string& file, const std::string& path) {
  if (!obj.is_object()) fail(file, path, "expected an object, got " + shown(obj));
  const auto it = obj.find(key);
  if (it == obj.end()) fail(file, path, std::string("missing \"") + key + "\"");
  return *it;
}

const json& array_at(const json& obj, const char* key, const std::string& file, const std::string& path) {
  const json& a = member(obj, key, file, path);
  if (!a.is_array()) fail(file, path + "/" + key, "expected an array, got " + shown(a));
  return a;
}

double number_at(const json& v, const std::string& file, const std::string& path) {
  if (!v.is_number()) fail(file, path, "expected a number, got " + shown(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(file, path, "expected a finite number");
  return d;
}

// One point's position (in the sensor's units): the numbers at `first`, first + 1 and first + 2 of
// the array `values` at JSON path `path`, checked against the limit in metres.
Vec3 position_at(const json& values, std::size_t first, const PointMapping& m, const std::string& file, const std::string& path,
                 int point) {
  Vec3 p;
  for (int k = 0; k < 3; ++k) {
    const std::string at = path + "/" + std::to_string(first + idx(k));
    p[k] = number_at(values[first + idx(k)], file, at);
    const double metres = p[k] * m.metres_per_unit;
    if (std::abs(metres) > limits::kMaxPositionM)
      fail(file, at, limits::implausible("point '" + m.points.names[idx(point)] + "' (m)", metres, limits::kMaxPositionM, "m"));
  }
  return p;
}

void append_absent_frame(SensorPoints& out) {
  out.camera.insert(out.camera.end(), idx(out.point_count), Vec3::Zero());
  out.raw_confidence.insert(out.raw_confidence.end(), idx(out.point_count), 0.0);
  out.present.push_back(0);
  ++out.frames;
}

void check_frame_count(const SensorPoints& out, const std::string& file) {
  if (out.frames >= limits::kMaxFrames)
    throw InputError({file, 0, 0}, "more than " + std::to_string(limits::kMaxFrames) + " frames, expected at most that many");
}

}  // namespace

void append_openpose_frame(const json& doc, const std::string& file, const PointMapping& m, SensorPoints& out, int person) {
  const int n = m.point_count();
  out.point_count = n;
  check_frame_count(out, file);
  const json& people = array_at(doc, "people", file, "");
  if (people.size() <= idx(person)) return append_absent_frame(out);
  const std::string path = "/people/" + std::to_string(person);
  const json& who = people[idx(person)];
  const auto k3 = who.is_object() ? who.find("pose_keypoints_3d") : who.end();
  if (k3 == who.end() || (k3->is_array() && k3->empty())) {
    const auto k2 = who.is_object() ? who.find("pose_keypoints_2d") : who.end();
    if (k2 != who.end() && k2->is_array() && !k2->empty())
      fail(file, path + "/pose_keypoints_3d", "empty: only 2-D image keypoints, expected 3-D ones (run OpenPose with --3d)");
    return append_absent_frame(out);
  }
  if (!k3->is_array()) fail(file, path + "/pose_keypoints_3d", "expected an array, got " + shown(*k3));
  if (k3->size() != idx(4 * n))
    fail(file, path + "/pose_keypoints_3d",
         std::to_string(k3->size()) + " numbers, expected " + std::to_string(4 * n) + " (x y z c for the " + std::to_string(n) +
             " points of layout '" + m.source + "')");
  bool any = false;
  const std::string at = path + "/pose_keypoints_3d";
  for (int k = 0; k < n; ++k) {
    const Vec3 p = position_at(*k3, idx(4 * k), m, file, at, k);
    const double c = number_at((*k3)[idx(4 * k + 3)], file, at + "/" + std::to_string(4 * k + 3));
    if (c < 0 || c > m.confidence.max)
      fail(file, at + "/" + std::to_string(4 * k + 3),
           "confidence " + limits::number(c) + ", expected a value in [0, " + limits::number(m.confidence.max) + "]");
    any = any || c > 0;
    out.camera.push_back(p);
    out.raw_confidence.push_back(c);
  }
  out.present.push_back(any ? 1 : 0);
  ++out.frames;
}

SensorPoints read_openpose(const std::string& path, const PointMapping& mapping, int person) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  if (fs::is_directory(path)) {
    for (const auto& e : fs::directory_iterator(path))
      if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw InputError({path, 0, 0}, "no .json files, expected OpenPose's per-frame JSON output");
  } else {
    files.push_back(path);
  }
  SensorPoints out;
  out.point_count = mapping.point_count();
  for (const auto& f : files) append_openpose_frame(read_json_file(f), f, mapping, out, person);
  return out;
}

namespace {

void check_joint_names(const json& doc, const std::string& file, const PointMapping& m) {
  const auto it = doc.find("joint_names");
  if (it == doc.end()) return;
  if (!it->is_array() || it->size() != idx(m.point_count()))
    fail(file, "/joint_names", "expected the " + std::to_string(m.point_count()) + " joint names of layout '" + m.source + "'");
  for (int k = 0; k < m.point_count(); ++k) {
    const json& name = (*it)[idx(k)];
    if (!name.is_string() || name.get<std::string>() != m.points.names[idx(k)])
      fail(file, "/joint_names/" + std::to_string(k),
           shown(name) + ", expected \"" + m.points.names[idx(k)] + "\" (layout '" + m.source + "', " + m.file + ")");
  }
}

// The body with `body_id` in a frame's "bodies", or nullptr; `index` receives its position.
const json* find_body(const json& bodies, int body_id, const std::string& file, const std::string& path, std::size_t& index) {
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const std::string at = path + "/" + std::to_string(b);
    const double id = number_at(member(bodies[b], "body_id", file, at), file, at + "/body_id");
    if (id == body_id) {
      index = b;
      return &bodies[b];
    }
  }
  return nullptr;
}

int first_body_id(const json& frames, const std::string& file) {
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const std::string at = "/frames/" + std::to_string(f);
    const json& bodies = array_at(frames[f], "bodies", file, at);
    if (bodies.empty()) continue;
    const double id = number_at(member(bodies[0], "body_id", file, at + "/bodies/0"), file, at + "/bodies/0/body_id");
    if (id != std::floor(id) || std::abs(id) > 1e9) fail(file, at + "/bodies/0/body_id", "expected an integer");
    return static_cast<int>(id);
  }
  return -1;
}

void append_azure_body(const json& body, const std::string& file, const std::string& path, const PointMapping& m,
                       SensorPoints& out) {
  const json& joints = array_at(body, "joint_positions", file, path);
  const int n = m.point_count();
  if (joints.size() != idx(n))
    fail(file, path + "/joint_positions",
         std::to_string(joints.size()) + " joints, expected " + std::to_string(n) + " (layout '" + m.source + "')");
  for (int k = 0; k < n; ++k) {
    const std::string at = path + "/joint_positions/" + std::to_string(k);
    const json& xyz = joints[idx(k)];
    if (!xyz.is_array() || xyz.size() != 3) fail(file, at, "expected [x, y, z], got " + shown(xyz));
    out.camera.push_back(position_at(xyz, 0, m, file, at, k));
    out.raw_confidence.push_back(m.confidence.max);
  }
  out.present.push_back(1);
  ++out.frames;
}

// Frames per second from the median step of the timestamps (microseconds); 0 if they cannot say.
double fps_from_timestamps(const std::vector<double>& t_us, const std::string& file) {
  std::vector<double> steps;
  for (std::size_t i = 1; i < t_us.size(); ++i) steps.push_back(t_us[i] - t_us[i - 1]);
  if (steps.empty()) return 0;
  std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
  const double step_s = steps[steps.size() / 2] * 1e-6;
  if (!(step_s >= limits::kMinFrameTimeS && step_s <= limits::kMaxFrameTimeS))
    fail(file, "/frames", limits::out_of_range("median timestamp step", step_s, limits::kMinFrameTimeS, limits::kMaxFrameTimeS, "s"));
  return 1.0 / step_s;
}

}  // namespace

AzureKinectRecording parse_azure_kinect_json(const json& doc, const std::string& file, const PointMapping& m) {
  if (!doc.is_object()) fail(file, "", "expected an object (the offline processor's output), got " + shown(doc));
  check_joint_names(doc, file, m);
  const json& frames = array_at(doc, "frames", file, "");
  AzureKinectRecording rec;
  rec.points.point_count = m.point_count();
  rec.body_id = first_body_id(frames, file);
  std::vector<double> stamps;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    check_frame_count(rec.points, file);
    const std::string at = "/frames/" + std::to_string(f);
    const json& bodies = array_at(frames[f], "bodies", file, at);
    if (frames[f].contains("timestamp_usec")) stamps.push_back(number_at(frames[f]["timestamp_usec"], file, at + "/timestamp_usec"));
    std::size_t b = 0;
    const json* body = find_body(bodies, rec.body_id, file, at + "/bodies", b);
    if (body == nullptr) append_absent_frame(rec.points);
    else append_azure_body(*body, file, at + "/bodies/" + std::to_string(b), m, rec.points);
  }
  if (stamps.size() == frames.size()) rec.fps = fps_from_timestamps(stamps, file);
  return rec;
}

AzureKinectRecording read_azure_kinect_json(const std::string& path, const PointMapping& mapping) {
  return parse_azure_kinect_json(read_json_file(path), path, mapping);
}

LoadedMotion load_any_motion(const std::vector<std::string>& paths, const MotionSourceOptions& options) {
  const MotionFormat format = detect_motion_format(paths, options);
  if (format != MotionFormat::kOpenPoseJson && format != MotionFormat::kAzureKinectJson) return load_motion(paths, options);
  LoadedMotion out;
  out.format = format;
  const bool openpose = format == MotionFormat::kOpenPoseJson;
  auto mapping = std::make_shared<const PointMapping>(
      read_layout_mapping(options.layout.empty() ? (openpose ? "openpose-body25" : "azure-kinect") : options.layout, options));
  out.mapping = mapping->file;
  out.points = mapping;
  const std::string name = std::filesystem::path(paths[0]).stem().string();
  if (openpose) {
    const SensorPoints sp = read_openpose(paths[0], *mapping);
    out.sequence = map_sensor_points(sp, *mapping, name, options.sensor_fps > 0 ? options.sensor_fps : 30.0);
    return out;
  }
  const AzureKinectRecording rec = read_azure_kinect_json(paths[0], *mapping);
  const double fps = options.sensor_fps > 0 ? options.sensor_fps : (rec.fps > 0 ? rec.fps : 30.0);
  out.sequence = map_sensor_points(rec.points, *mapping, name, fps);
  if (rec.body_id < 0) out.warnings.push_back(paths[0] + ": warning: no body in any frame");
  return out;
}

}  // namespace posemend
