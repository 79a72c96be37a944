// The generic reader of sensor point rows: any layout of a point mapping (mocap/point_mapping.h,
// configs/skeletons/*.tsv: Kinect v1/v2, Azure Kinect, Nuitrack, MediaPipe Pose, OpenPose BODY_25)
// written as text, one frame per line or one point per line.
//
// Format: numbers separated by commas and/or blanks; blank lines and lines starting with '#' are
// skipped. Each point is `x y z` or `x y z confidence` (positions in the mapping's `units` and
// the sensor's camera space; the confidence or tracking state in the scale of the mapping's
// `confidence` rule). The first data line fixes the shape for the whole file:
//   - 3 or 4 values: one point per line, N lines per frame (N = the layout's point count) in the
//     sensor's joint order;
//   - 3N or 4N values: one frame per line.
// Without a confidence column every point is tracked. A frame whose confidences are all 0 has no
// body (every Kinect17 joint occluded). Errors are InputErrors at the line and column: a line of
// another length than the first, a value that is not a finite number, a position beyond
// limits::kMaxPositionM after the units, a confidence outside [0, max], a file that ends inside
// a frame, more than limits::kMaxFrames frames.
#pragma once

#include <string>
#include <string_view>

#include "mocap/point_mapping.h"

namespace posemend {

SensorPoints parse_point_rows(std::string_view text, const std::string& file_name, const PointMapping& mapping);
SensorPoints read_point_rows(const std::string& path, const PointMapping& mapping);

}  // namespace posemend
