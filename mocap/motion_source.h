// Loading any supported motion source as a Kinect17 PoseSequence: an ASF/AMC pair, a BVH file,
// the paper's CSV, an MSR Action3D file or sensor point rows in any layout of configs/skeletons/.
// One entry point for convert, prepare, denoise, inspect and the tests. The format is told from
// the content (the extension only settles what the content leaves open) or given by name; the
// JSON formats (OpenPose, Azure Kinect) are read by infer/sensor_json.h's load_any_motion, which
// calls this for the rest.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/enum_names.h"
#include "mocap/kinect17.h"
#include "mocap/point_mapping.h"
#include "mocap/pose_csv.h"

namespace posemend {

// Every format load_motion / load_any_motion reads. The spellings are --input-format's and what
// convert and denoise print; each has a one-line description (for the error that lists them).
enum class MotionFormat { kAsf, kBvh, kCsv, kMsr, kRows, kOpenPoseJson, kAzureKinectJson };
inline constexpr EnumNames<MotionFormat, 7> kMotionFormatNames{
    "input format", {"asf", "bvh", "csv", "msr", "rows", "openpose-json", "azure-kinect-json"}};
inline constexpr std::array<std::string_view, kMotionFormatNames.names.size()> kMotionFormatDescriptions = {
    "SKELETON.asf MOTION.amc, Acclaim as CMU's",
    "a BVH file",
    "the paper's Kinect17 CSV",
    "an MSR Action3D skeleton file, 20 lines 'x y z c' per frame",
    "sensor point rows 'x y z [confidence]' in a layout, with --layout NAME or --mapping FILE",
    "OpenPose --write_json output with --3d, one frame's file or their folder",
    "the Azure Kinect body tracking offline processor's JSON",
};
// The format `name` spells (--input-format's value). Throws InputError at "--input-format" for
// any other name: "unknown input format 'kinect', expected one of: asf (SKELETON.asf ...); ...",
// listing every format with its description.
MotionFormat parse_motion_format(std::string_view name);

struct MotionSourceOptions {
  std::string mapping_dir;          // configs/skeletons
  std::string mapping_file;         // overrides the automatic choice when non-empty
  double bvh_metres_per_unit = 0.0254 / 0.45;  // CMU BVH conversions keep ASF-like units
  double amc_fps = 120.0;           // CMU's nominal rate (AMC files do not state it)
  double csv_fps = 30.0;            // for CSV files without a comment line
  bool strict = false;              // AMC: a truncated last frame is an error
  std::optional<MotionFormat> format;  // empty: told from the content
  std::string layout;               // point rows: a layout name (kinect-v2, ...), or mapping_file
  double sensor_fps = 0;            // rows, MSR, JSON: the frame rate (0: MSR 15 Hz, others 30 Hz)
  Convention csv_convention = Convention::kNative;  // a CSV without a comment line
};

// The layouts of configs/skeletons/ that point rows can be in (NAME -> NAME with '_' for '-'.tsv).
inline constexpr const char* kPointLayouts[] = {"kinect-v1",      "kinect-v2",       "azure-kinect", "nuitrack",
                                                "mediapipe-pose", "openpose-body25", "msr-action3d"};

// The format of `paths`: options.format if given, else told from the first bytes of the files.
// Throws InputError naming the file and listing every format.
MotionFormat detect_motion_format(const std::vector<std::string>& paths, const MotionSourceOptions& options);

// The point mapping of a layout name (kPointLayouts) under `mapping_dir`, or `mapping_file` when
// given. Throws InputError for an unknown name, listing the known ones.
PointMapping read_layout_mapping(const std::string& layout, const MotionSourceOptions& options);

struct LoadedMotion {
  PoseSequence sequence;            // native convention, the source's frame rate
  MotionFormat format = MotionFormat::kAsf;  // as read (detect_motion_format's)
  std::string mapping;              // the mapping file used (empty for CSV in the internal frame)
  std::vector<std::string> warnings;
  // Sensor sources (MSR, rows, JSON, a CSV with frame=NAME): the point mapping, whose camera frame
  // the source was in and output goes back to (to_camera_frame). Null for ASF/AMC, BVH, CSV.
  std::shared_ptr<const PointMapping> points;
};

// `paths` is {ASF, AMC}, {BVH}, {CSV}, {MSR file} or {rows file}; the format is
// detect_motion_format's. BVH files get the mapping whose segment names they contain
// (MotionBuilder-style or 3ds Max-style CMU conversions). A CSV whose comment line says
// frame=NAME is turned from that layout's camera frame into the internal one. Throws InputError
// naming the file (the JSON formats: load_any_motion in infer/sensor_json.h).
LoadedMotion load_motion(const std::vector<std::string>& paths, const MotionSourceOptions& options);

// A CMU trial on disk: DIR/subjects/SS/SS.asf and SS_TT.amc (DIR/SS/... is accepted too).
struct CmuTrial {
  std::string name;     // "02_01"
  std::string subject;  // "02"
  std::string asf, amc;
};
// Every trial under `dir`, sorted by subject and trial. Throws InputError if `dir` is missing or
// holds no trial; a subject folder without its ASF is reported as such.
std::vector<CmuTrial> find_cmu_trials(const std::string& dir);

}  // namespace posemend
