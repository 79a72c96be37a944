// Text forms of Kinect17 poses for viewers and live clients:
//  - the viewer JSON that `posemend denoise --format json` writes (one file per sequence, with
//    the input, the output and the ground truth side by side under --compare);
//  - the one-frame-per-line formats of `posemend stream` (a CSV row or a JSON object).
//
// Viewer JSON (format_version 1), positions in metres in the stated convention, rotations as
// unit quaternions [qx, qy, qz, qw] (the global rotations of mocap/kinect17.h), numbers rounded
// to 1e-6:
//   { "format": "posemend-viewer", "format_version": 1, "convention": "native" | "unity",
//     "units": "metres", "fps": 30, "frames": N,
//     "joint_names": ["waist", ... 17], "parents": [-1, 0, ... 17],
//     "sequences": { "output": [FRAME x N], "input": [FRAME x N], "ground_truth": [FRAME x N] },
//     "occluded": [[joint indices occluded in the input's frame f] x N] }
//   FRAME = { "positions": [[x, y, z] x 17], "rotations": [[qx, qy, qz, qw] x 17] }
// "input" and "ground_truth" are present only when given; "input" is the sequence as read
// (occluded joints as the source has them; "occluded" marks them).
//
// Stream lines (one frame each, Kinect17 joint order, metres):
//   CSV:  136 comma-separated numbers, 17 joints x [x, y, z, qx, qy, qz, qw, confidence]. A row
//         whose 17 quaternions are all (0, 0, 0, 0) is positions-only.
//   JSON: {"joints": [[x, y, z, qx, qy, qz, qw, confidence] x 17]}, or positions-only
//         {"joints": [[x, y, z, confidence] x 17]} (every joint the same length). No other keys
//         but an optional "body".
//   Body id (optional): CSV a leading field body=N (then the 136 numbers), JSON "body": N; N an
//         integer in [0, 4294967295]. A line without one is body 0.
// Confidence is in [0, 1], 0 = occluded. Non-zero quaternions are normalised; a zero quaternion
// is accepted only on an occluded joint or on every joint (positions-only).
// Plausibility (checked on every joint, occluded or not; a frame that fails is refused with a
// located error and never reaches the denoiser): every number finite, every position within
// kStreamMaxDistanceM of the origin, every non-zero quaternion's norm within
// kStreamQuatNormTolerance of 1.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "mocap/kinect17.h"
#include "mocap/limits.h"
#include "mocap/point_mapping.h"
#include "mocap/pose_csv.h"

namespace posemend {

// The viewer document. `output` is required; `input` and `ground_truth` may be null and, when
// given, must have output's frame count (checked: std::logic_error). `occlusion_source` (usually
// the input as read) gives "occluded": joints with confidence 0 per frame; null = none. All
// sequences are expected in `convention` already (the caller converts; it is only recorded).
nlohmann::json viewer_json(const PoseSequence& output, const PoseSequence* input, const PoseSequence* ground_truth,
                           const PoseSequence* occlusion_source, Convention convention);

// The reader's check of a viewer document (`posemend view`): the format and its version, a
// positive fps and frame count, a known convention, an "output" sequence (and only the three
// sequence names), every sequence `frames` long with 17 positions of 3 numbers and 17 rotations
// of 4 per frame, and "occluded" (if present) a list of joint indices 0..16 per frame. Throws
// InputError naming `file` and the JSON path of the first defect ("/sequences/input/3/rotations").
void validate_viewer_json(const nlohmann::json& doc, const std::string& file);

// The stream's plausibility limits. A depth sensor sees a few metres; 1 km from the sensor's
// origin is no body, and keeps every value the pipeline derives from a frame (bone lengths,
// features, filter states) far from overflow: the file readers' position limit (mocap/limits.h).
inline constexpr double kStreamMaxDistanceM = limits::kMaxPositionM;
// A rotation sent as a quaternion whose norm is off by more than this is not a rotation (1e-3
// rounding of each component moves the norm by 2e-3 at most).
inline constexpr double kStreamQuatNormTolerance = 0.1;

// One stream frame.
struct StreamFrame {
  std::array<Vec3, kJointCount> position_m;
  std::array<Quat, kJointCount> rotation;
  std::array<float, kJointCount> confidence{};
  bool has_rotations = true;  // false: positions-only input (rotations are identity)
  // The body id the line gave (CSV: a leading field body=N; JSON: "body": N), an unsigned 32-bit
  // integer as sensor SDKs give (Nuitrack's user id, Azure Kinect's body id); none = body 0.
  // Formatting writes it back only when set, so lines without one are unchanged.
  std::optional<std::uint32_t> body;
};

// A leading body=N field of a stream line (CSV, or a sensor layout's point row): N a decimal
// integer in [0, 4294967295], followed by a comma or a blank. Returns the id (none when the line
// does not start with "body") and sets `rest` to the offset of what follows the field (0 when
// none). A malformed field is an InputError at its column.
std::optional<std::uint32_t> take_stream_body_field(std::string_view line, const SourceLocation& where, std::size_t& rest);

// Parse one line (with its body id, if any). `where` names the line (file "stdin", its line number); errors are InputErrors
// at the offending column (CSV) or at the line (JSON), saying what was wrong and what was expected.
StreamFrame parse_stream_csv_line(std::string_view line, const SourceLocation& where);
StreamFrame parse_stream_json_line(std::string_view line, const SourceLocation& where);

// One line of a sensor layout's points (`stream --layout`): one frame, 3N or 4N values
// (mocap/point_rows.h, optionally after a body=N field), mapped onto Kinect17 with `mapping`
// (rotations from the positions, the internal frame). A line of one point's 3 or 4 values is
// refused: a stream has one frame per line. Errors are InputErrors at `where`'s file and line
// and the offending column.
StreamFrame parse_stream_points_line(std::string_view line, const SourceLocation& where, const PointMapping& mapping);
// A frame in the internal frame turned into `mapping`'s camera frame (to_camera_frame).
void stream_frame_to_camera(StreamFrame& frame, const PointMapping& mapping);

// Format one frame (always with rotations, the body id first when set; no line end). Numbers in the shortest form that reads
// back to the same float (9 significant digits at most).
std::string format_stream_csv_line(const StreamFrame& frame);
std::string format_stream_json_line(const StreamFrame& frame);

}  // namespace posemend
