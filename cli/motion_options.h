// The input options every motion-reading command shares (convert, denoise, inspect): how a
// recording is read (mocap/motion_source.h, infer/sensor_json.h) and how output goes back into a
// sensor's own camera frame.
#pragma once

#include <string>
#include <vector>

#include "cli/commands.h"
#include "mocap/motion_source.h"

namespace posemend::cli {

// --input-format, --layout, --input-fps, --mapping, --bvh-units (value options) and --strict (a
// flag), to declare beside a command's own.
std::vector<std::string> motion_value_options();
inline constexpr const char* kMotionInputHelp =
    "  --input-format F      the input's format (default: told from the content): asf, bvh, csv, msr, rows,\n"
    "                        openpose-json, azure-kinect-json\n"
    "  --layout NAME         the sensor layout of point rows (or of OpenPose/Azure JSON): kinect-v1, kinect-v2,\n"
    "                        azure-kinect, nuitrack, mediapipe-pose, openpose-body25, msr-action3d\n"
    "                        (configs/skeletons/NAME.tsv, '-' as '_')\n"
    "  --input-fps F         frame rate of an input that does not state it (rows, OpenPose, a CSV without a\n"
    "                        comment line: 30; MSR: 15; Azure JSON: from its timestamps)\n"
    "  --mapping FILE        skeleton mapping (ASF/AMC, BVH) or point mapping (MSR, rows, JSON) instead of\n"
    "                        the one chosen from the source\n"
    "  --bvh-units M         metres per unit of a BVH input (default 0.056444, CMU's)\n"
    "  --strict              a truncated last AMC frame is an error instead of being completed\n";

// The options from the command line (checked: --input-fps within the plausible rates).
MotionSourceOptions motion_options(const Args& a);

// The output of a sensor recording goes back into the sensor's camera frame unless the command
// line asks for a convention (--convention): true when `m` came from a sensor and no convention
// was given.
bool output_in_sensor_frame(const Args& a, const LoadedMotion& m);

}  // namespace posemend::cli
