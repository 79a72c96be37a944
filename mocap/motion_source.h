// Loading any supported motion source as a Kinect17 PoseSequence: an ASF/AMC pair, a BVH file
// or the paper's CSV. One entry point for convert, prepare, denoise and the tests.
#pragma once

#include <string>
#include <vector>

#include "mocap/kinect17.h"

namespace posemend {

struct MotionSourceOptions {
  std::string mapping_dir;          // configs/skeletons
  std::string mapping_file;         // overrides the automatic choice when non-empty
  double bvh_metres_per_unit = 0.0254 / 0.45;  // CMU BVH conversions keep ASF-like units
  double amc_fps = 120.0;           // CMU's nominal rate (AMC files do not state it)
  double csv_fps = 30.0;            // for CSV files without a comment line
  bool strict = false;              // AMC: a truncated last frame is an error
};

struct LoadedMotion {
  PoseSequence sequence;            // native convention, the source's frame rate
  std::string format;               // "asf/amc", "bvh" or "csv"
  std::string mapping;              // the mapping file used (empty for CSV)
  std::vector<std::string> warnings;
};

// `paths` is {ASF, AMC}, {BVH} or {CSV}; the format follows from the file extensions. BVH files
// get the mapping whose segment names they contain (MotionBuilder-style or 3ds Max-style CMU
// conversions). Throws InputError naming the file.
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
