// The paper's CSV of Kinect17 poses: one row per joint per frame,
//   frame,joint,x,y,z,qx,qy,qz,qw,confidence
// positions in metres, rotations as unit quaternions (x, y, z, w), confidence 0 = occluded.
// The first line may be a comment `# posemend kinect17 csv v1 convention=native fps=30`; the
// header line names the columns. Frames are numbered from 0 and must be consecutive; each frame
// lists all 17 joints, in any order.
#pragma once

#include <string>
#include <string_view>

#include "core/enum_names.h"
#include "core/text.h"  // write_file_atomically
#include "mocap/kinect17.h"

namespace posemend {

// native: this project's right-handed frame; unity: the mirror of the paper's equation (1),
// applied to positions and rotations alike (mocap/geometry.h mirror_x).
// The spellings are --convention's, the CSV comment line's convention= and the viewer JSON's.
enum class Convention { kNative, kUnity };
inline constexpr EnumNames<Convention, 2> kConventionNames{"convention", {"native", "unity"}};
// std::invalid_argument for another name: "convention 'x', expected native or unity".
Convention parse_convention(const std::string& s);
const char* convention_name(Convention c);  // kConventionNames' spelling, NUL-terminated

// The sequence expressed in `to` from native (and back: the mirror is its own inverse).
PoseSequence with_convention(const PoseSequence& seq, Convention to);

// `frame`, when non-empty, names the sensor camera frame the poses are in (a point layout's
// `source`, e.g. msr-action3d: mocap/point_mapping.h to_camera_frame) and is written to the
// comment line as `frame=NAME`; empty: the internal frame.
std::string format_pose_csv(const PoseSequence& seq, Convention convention, const std::string& frame = {});
// Writes atomically (a temporary file renamed into place).
void write_pose_csv(const PoseSequence& seq, const std::string& path, Convention convention, const std::string& frame = {});

struct PoseCsv {
  PoseSequence sequence;   // in the native convention
  Convention file_convention = Convention::kNative;
  bool had_fps = false;    // the comment line gave the frame rate
  std::string frame;       // `frame=NAME` of the comment line: poses in that sensor's camera frame
  SourceLocation frame_where;  // where it was given
};
// Parses a CSV; `convention` is used when the file does not say (no comment line). Throws
// InputError with the line and column of the defect.
PoseCsv parse_pose_csv(std::string_view text, const std::string& file_name, Convention convention = Convention::kNative,
                       double fps = 30.0);
PoseCsv read_pose_csv(const std::string& path, Convention convention = Convention::kNative, double fps = 30.0);

// Resamples to `fps`: linear for positions, slerp for rotations, the nearer frame's confidence.
// Output frame k sits at time k / fps; the first frame is kept, and the last output frame is the
// last one at or before the input's duration.
PoseSequence resample(const PoseSequence& seq, double fps);

}  // namespace posemend
