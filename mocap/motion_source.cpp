#include "mocap/motion_source.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/text.h"
#include "mocap/amc.h"
#include "mocap/asf.h"
#include "mocap/bvh.h"
#include "mocap/msr.h"
#include "mocap/point_rows.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"

namespace posemend {

namespace {
std::string extension(const std::string& p) {
  std::string e = std::filesystem::path(p).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
std::string stem(const std::string& p) { return std::filesystem::path(p).stem().string(); }

std::string format_list() {
  std::string out;
  for (std::size_t i = 0; i < kMotionFormatNames.names.size(); ++i)
    out += std::string(i == 0 ? " " : "; ") + std::string(kMotionFormatNames.names[i]) + " (" + std::string(kMotionFormatDescriptions[i]) + ")";
  return out;
}

std::string layout_list() {
  std::string out;
  for (const char* l : kPointLayouts) out += (out.empty() ? "" : ", ") + std::string(l);
  return out;
}

// The first bytes of a file (what detection looks at), without a UTF-8 byte-order mark.
std::string file_head(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    if (fs::exists(path, ec)) throw InputError({path, 0, 0}, "not a regular file, expected a motion file");
    throw InputError({path, 0, 0}, "cannot open file for reading");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError({path, 0, 0}, "cannot open file for reading");
  std::string head(4096, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  if (head.rfind("\xEF\xBB\xBF", 0) == 0) head.erase(0, 3);
  return head;
}

// The first line that is neither blank nor a '#' comment, trimmed.
std::string first_data_line(std::string_view head, bool skip_comments) {
  std::size_t i = 0;
  while (i < head.size()) {
    std::size_t end = head.find_first_of("\r\n", i);
    if (end == std::string_view::npos) end = head.size();
    std::string_view line = head.substr(i, end - i);
    const std::size_t first = line.find_first_not_of(" \t");
    if (first != std::string_view::npos && !(skip_comments && line[first] == '#')) {
      line.remove_prefix(first);
      return std::string(line.substr(0, line.find_last_not_of(" \t") + 1));
    }
    i = end + 1;
  }
  return {};
}

// The count of numbers on a line of numbers separated by commas and blanks; -1 if it is not one.
int number_count(const std::string& line) {
  int n = 0;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == ',')) ++i;
    if (i == line.size()) break;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != ',') ++i;
    double v = 0;
    if (!parse_finite_double(std::string_view(line).substr(start, i - start), v)) return -1;
    ++n;
  }
  return n;
}

bool directory_has_json(const std::string& dir) {
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file() && extension(e.path().string()) == ".json") return true;
  return false;
}

MotionFormat detect_from_content(const std::string& path, const MotionSourceOptions& options) {
  if (std::filesystem::is_directory(path)) {
    if (directory_has_json(path)) return MotionFormat::kOpenPoseJson;
    throw InputError({path, 0, 0}, "a folder without .json files, expected OpenPose's per-frame JSON files or one of:" + format_list());
  }
  const std::string head = file_head(path);
  const std::string first = first_data_line(head, false);
  if (!first.empty() && (first[0] == '{' || first[0] == '[')) {
    if (head.find("\"people\"") != std::string::npos) return MotionFormat::kOpenPoseJson;
    if (head.find("\"joint_positions\"") != std::string::npos || head.find("\"bone_list\"") != std::string::npos ||
        head.find("\"k4abt_sdk_version\"") != std::string::npos)
      return MotionFormat::kAzureKinectJson;
    throw InputError({path, 0, 0}, "a JSON document of no known kind (neither OpenPose's \"people\" nor Azure Kinect's "
                                   "\"frames\"/\"joint_positions\"), expected one of:" + format_list());
  }
  if (first.rfind("HIERARCHY", 0) == 0) return MotionFormat::kBvh;
  if (first.rfind("# posemend kinect17 csv", 0) == 0) return MotionFormat::kCsv;
  const std::string data = first_data_line(head, true);
  if (data.rfind("frame,joint,", 0) == 0) return MotionFormat::kCsv;
  if (!data.empty() && data[0] == ':') return MotionFormat::kAsf;
  const int numbers = number_count(data);
  if (numbers > 0) {
    if (!options.layout.empty() || !options.mapping_file.empty()) return MotionFormat::kRows;
    // MSR Action3D files are exactly that: 4 numbers a line, no comments (a *_skeleton3D.txt name
    // settles it). Rows with comments, or of other lengths, are another layout's.
    if (numbers == 4 && (is_msr_file_name(path) || first_data_line(head, false) == data)) return MotionFormat::kMsr;
    throw InputError({path, 0, 0}, "rows of " + std::to_string(numbers) +
                                       " numbers, but in which layout? expected --layout NAME (" + layout_list() +
                                       ") or --mapping FILE");
  }
  if (head.empty()) throw InputError({path, 0, 0}, "empty file, expected one of:" + format_list());
  throw InputError({path, 0, 0}, "cannot tell the format from the content, expected one of (or --input-format NAME):" + format_list());
}

PoseSequence read_asf_amc(const std::vector<std::string>& paths, const MotionSourceOptions& options, LoadedMotion& out) {
  if (paths.size() != 2)
    throw InputError({paths[0], 0, 0}, "an ASF skeleton goes with its AMC motion, expected SKELETON.asf MOTION.amc");
  const AsfSkeleton sk = AsfSkeleton::build(read_asf(paths[0]));
  const AmcMotion motion = read_amc(paths[1], sk, AmcOptions{options.strict});
  out.warnings = motion.warnings;
  SegmentTrack track = amc_forward_kinematics(sk, motion, options.amc_fps);
  track.source = paths[1];
  out.mapping = options.mapping_file.empty() ? options.mapping_dir + "/cmu_asf.tsv" : options.mapping_file;
  return Retargeter(read_mapping(out.mapping), track).run(track, stem(paths[1]));
}

PoseSequence read_bvh_motion(const std::string& path, const MotionSourceOptions& options, LoadedMotion& out) {
  const BvhFile bvh = read_bvh(path, options.bvh_metres_per_unit);  // plausibility limits in metres
  SegmentTrack track = bvh_to_segments(bvh, options.bvh_metres_per_unit);
  track.source = path;
  if (!options.mapping_file.empty()) {
    out.mapping = options.mapping_file;
  } else if (track.find("LeftUpLeg") >= 0) {
    out.mapping = options.mapping_dir + "/cmu_bvh_motionbuilder.tsv";
  } else if (track.find("LeftHip") >= 0 && track.find("Chest") >= 0) {
    out.mapping = options.mapping_dir + "/cmu_bvh_3dsmax.tsv";
  } else {
    throw InputError({path, 0, 0},
                     "no mapping knows this BVH hierarchy (neither MotionBuilder-style 'LeftUpLeg' nor 3ds Max-style "
                     "'LeftHip'/'Chest'), expected --mapping FILE");
  }
  return Retargeter(read_mapping(out.mapping), track).run(track, stem(path));
}

PoseSequence read_csv_motion(const std::string& path, const MotionSourceOptions& options, LoadedMotion& out) {
  PoseCsv csv = read_pose_csv(path, options.csv_convention, options.csv_fps);
  csv.sequence.name = stem(path);
  if (csv.frame.empty()) return std::move(csv.sequence);
  MotionSourceOptions o = options;
  o.mapping_file.clear();
  try {
    auto mapping = std::make_shared<const PointMapping>(read_layout_mapping(csv.frame, o));
    out.mapping = mapping->file;
    out.points = mapping;
    return from_camera_frame(csv.sequence, *mapping);
  } catch (const InputError& e) {
    throw InputError(csv.frame_where, "frame=" + csv.frame + ": " + e.message());
  }
}

double fps_or(const MotionSourceOptions& options, double fallback) { return options.sensor_fps > 0 ? options.sensor_fps : fallback; }

PoseSequence read_msr_motion(const std::string& path, const MotionSourceOptions& options, LoadedMotion& out) {
  out.mapping = options.mapping_file.empty() ? options.mapping_dir + "/msr_action3d.tsv" : options.mapping_file;
  auto mapping = std::make_shared<const PointMapping>(read_msr_mapping(out.mapping));
  out.points = mapping;
  return read_msr(path, *mapping, fps_or(options, 15.0)).sequence;
}

PoseSequence read_rows_motion(const std::string& path, const MotionSourceOptions& options, LoadedMotion& out) {
  auto mapping = std::make_shared<const PointMapping>(read_layout_mapping(options.layout, options));
  out.mapping = mapping->file;
  out.points = mapping;
  return map_sensor_points(read_point_rows(path, *mapping), *mapping, stem(path), fps_or(options, 30.0));
}

}  // namespace

MotionFormat parse_motion_format(std::string_view name) {
  if (const auto f = kMotionFormatNames.find(name)) return *f;
  throw InputError({"--input-format", 0, 0}, "unknown input format '" + std::string(name) + "', expected one of:" + format_list());
}

MotionFormat detect_motion_format(const std::vector<std::string>& paths, const MotionSourceOptions& options) {
  if (paths.empty()) throw InputError({"", 0, 0}, "no input, expected one of:" + format_list());
  if (options.format) return *options.format;
  const MotionFormat format = detect_from_content(paths[0], options);
  if (format != MotionFormat::kAsf && paths.size() != 1)
    throw InputError({paths[1], 0, 0}, "one input expected for " + std::string(kMotionFormatNames.name(format)) + " ('" + paths[0] +
                                           "'), got " + std::to_string(paths.size()));
  return format;
}

PointMapping read_layout_mapping(const std::string& layout, const MotionSourceOptions& options) {
  if (!options.mapping_file.empty()) return read_point_mapping(options.mapping_file, &msr_vocabulary());
  if (layout.empty())
    throw InputError({"--layout", 0, 0}, "sensor point rows need a layout, expected --layout NAME (" + layout_list() + ") or --mapping FILE");
  bool known = false;
  for (const char* l : kPointLayouts) known = known || layout == l;
  if (!known) throw InputError({"--layout", 0, 0}, "unknown layout '" + layout + "', expected one of " + layout_list());
  std::string file = layout;
  std::replace(file.begin(), file.end(), '-', '_');
  return read_point_mapping(options.mapping_dir + "/" + file + ".tsv", &msr_vocabulary());
}

LoadedMotion load_motion(const std::vector<std::string>& paths, const MotionSourceOptions& options) {
  LoadedMotion out;
  out.format = detect_motion_format(paths, options);
  switch (out.format) {
    case MotionFormat::kAsf: out.sequence = read_asf_amc(paths, options, out); return out;
    case MotionFormat::kBvh: out.sequence = read_bvh_motion(paths[0], options, out); return out;
    case MotionFormat::kCsv: out.sequence = read_csv_motion(paths[0], options, out); return out;
    case MotionFormat::kMsr: out.sequence = read_msr_motion(paths[0], options, out); return out;
    case MotionFormat::kRows: out.sequence = read_rows_motion(paths[0], options, out); return out;
    case MotionFormat::kOpenPoseJson:
    case MotionFormat::kAzureKinectJson: break;
  }
  throw InputError({paths[0], 0, 0}, "the " + std::string(kMotionFormatNames.name(out.format)) +
                                         " format is read by load_any_motion (infer/sensor_json.h), not load_motion");
}

std::vector<CmuTrial> find_cmu_trials(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw InputError({dir, 0, 0}, "not a directory, expected a CMU folder (DIR/subjects/SS/SS.asf)");
  const fs::path base = fs::is_directory(fs::path(dir) / "subjects") ? fs::path(dir) / "subjects" : fs::path(dir);
  std::vector<fs::path> subjects;
  for (const auto& e : fs::directory_iterator(base))
    if (e.is_directory()) subjects.push_back(e.path());
  std::sort(subjects.begin(), subjects.end());
  std::vector<CmuTrial> out;
  for (const auto& d : subjects) {
    const std::string subject = d.filename().string();
    std::vector<fs::path> amcs;
    for (const auto& f : fs::directory_iterator(d))
      if (extension(f.path().string()) == ".amc") amcs.push_back(f.path());
    if (amcs.empty()) continue;
    std::sort(amcs.begin(), amcs.end());
    const fs::path asf = d / (subject + ".asf");
    if (!fs::exists(asf)) throw InputError({asf.string(), 0, 0}, "missing skeleton for the " + std::to_string(amcs.size()) + " motions in " + d.string());
    for (const auto& a : amcs) out.push_back({a.stem().string(), subject, asf.string(), a.string()});
  }
  if (out.empty()) throw InputError({dir, 0, 0}, "no CMU trials found, expected DIR/subjects/SS/SS.asf with SS_TT.amc beside it");
  return out;
}

}  // namespace posemend
