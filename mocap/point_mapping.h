// Kinect17 from a sensor that reports named points (joints or landmarks) in its own camera space:
// MSR Action3D / Kinect v1, Kinect v2, Azure Kinect, Nuitrack, MediaPipe Pose, OpenPose BODY_25.
// One mapping file per layout (configs/skeletons/*.tsv) says which points a Kinect17 joint is made
// of, how camera space turns into the internal frame, the unit of the positions and what the
// sensor's confidence column means. The format's own statements are parsed here, the grammar it
// shares with segment mappings by mocap/mapping_file.h; mocap/msr.h reads its mapping through it.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "mocap/kinect17.h"

namespace posemend {

// One Kinect17 joint: position = point_a + t * (point_b - point_a), camera space, then turned
// into the internal frame.
struct MsrJointSource {
  int point_a = -1;
  double t = 0;              // in [0, 1]
  int point_b = -1;
  SourceLocation where;      // the mapping line
};

// The points of a layout, in the sensor's order (index = the sensor's joint id).
struct PointVocabulary {
  std::vector<std::string> names;  // the sensor's points, then the derived ones
  std::vector<char> structural;    // per point: its confidence is not a detection (see msr.h)
  int sensor_count = 0;            // names[0, sensor_count) are the sensor's
  // Derived points (`midpoint NAME A B`), names[sensor_count + d]: the midpoint of two earlier
  // points, for layouts without a spine or a head centre (MediaPipe, OpenPose).
  std::vector<std::array<int, 2>> derived;
  // How errors name a point and where the names come from (MSR's defaults keep its messages).
  std::string noun = "point";
  std::string names_from = "the mapping's 'points' lines";
};

// What the sensor's per-point confidence (or tracking-state) column means: a raw value v in
// [0, max] becomes the Kinect17 confidence v / max when v >= tracked_from and v > 0, else 0
// (occluded). MSR/MediaPipe/OpenPose (0..1, 0 = not detected): tracked_from 0, max 1. Kinect v2
// TrackingState (0 NotTracked, 1 Inferred, 2 Tracked): tracked_from 2, max 2, so inferred joints
// (the SDK's guess for an occluded joint) count as occluded.
struct ConfidenceRule {
  double tracked_from = 0;
  double max = 1;
  float apply(double raw) const { return raw > 0 && raw >= tracked_from ? static_cast<float>(raw / max) : 0.0f; }
};

struct PointMapping {
  std::string file;
  std::string source;                            // the `source` line
  PointVocabulary points;
  Mat3 camera_to_internal = Mat3::Identity();    // internal = M * camera; a signed permutation
  double metres_per_unit = 1;                    // `units`: of the sensor's positions
  ConfidenceRule confidence;                     // `confidence TRACKED_FROM MAX`
  std::array<MsrJointSource, kJointCount> joints;
  // For leaves (head, wrists, ankles): the point their bone points to (hand, foot), -1 for none
  // (the joint then takes its parent's rotation).
  std::array<int, kJointCount> leaf_target{};

  int point_count() const { return points.sensor_count; }  // the sensor's points
  int point_index(std::string_view name) const;  // -1 if unknown
};

// Mapping file format (whitespace-separated, '#' comments, one statement per line):
//   source NAME
//   points NAME...           the layout's point names in the sensor's order (several lines
//                            append); absent only when the caller supplies the vocabulary (MSR)
//   structural NAME...       points whose confidence is structural, not a detection (optional)
//   midpoint NAME A B        a derived point midway between A and B (its confidence the smaller)
//   units M                  metres per unit of the sensor's positions (default 1; mm: 0.001)
//   confidence FROM MAX      the confidence rule above (default 0 1)
//   axes AX AY AZ            internal x, y, z = these camera axes (each of +x -x +y -y +z -z,
//                            a permutation; det -1 would be a mirror and is allowed, but say why)
//   JOINT PARENT POINT_A T POINT_B     one line per Kinect17 joint, all 17
//   leaf JOINT POINT         the leaf target of a leaf joint (optional, at most once per joint)
// PARENT must agree with mocap/kinect17.h; it is stated so that the file reads on its own.
// `defaults`, when given, is the vocabulary used if the file has no `points` line. Errors are
// InputErrors at the offending token.
PointMapping parse_point_mapping(std::string_view text, const std::string& file_name,
                                 const PointVocabulary* defaults = nullptr);
PointMapping read_point_mapping(const std::string& path, const PointVocabulary* defaults = nullptr);

// Raw sensor points, frame-major: element [f * point_count + k]. Positions in the sensor's units
// and camera space; `raw_confidence` in the sensor's own scale (see ConfidenceRule).
struct SensorPoints {
  int frames = 0;
  int point_count = 0;
  std::vector<Vec3> camera;
  std::vector<double> raw_confidence;
  std::vector<char> present;  // per frame: 0 when the sensor reported no body in it
};

// Kinect17 from sensor points: positions converted to metres and into the internal frame,
// confidences by the rule (structural points count as 1; derived points are computed first; a joint takes the smallest confidence
// of the points it uses; every joint of a frame without a body is 0), rotations from the
// positions with the mapping's leaf targets (a leaf target with confidence 0 is not used).
// `leaf_targets_out` (optional) receives frames x 17 leaf targets, NaN where none.
PoseSequence map_sensor_points(const SensorPoints& points, const PointMapping& mapping, const std::string& name,
                               double fps, std::vector<Vec3>* leaf_targets_out = nullptr);

// The internal frame back to the sensor's camera space (metres): positions p -> M^T p and global
// rotations R -> M^T R (the world turned back; the canonical axes are the body's, not the
// world's). A mirroring mapping (det M = -1, a left-handed sensor) sends rotations to M^T R D,
// D the mirror of x: a proper rotation, under which the canonical arm axes swap sides as in the
// unity convention (mocap/pose_csv.h).
PoseSequence to_camera_frame(const PoseSequence& internal, const PointMapping& mapping);
// The inverse: a sequence in the sensor's camera frame (metres) back to the internal frame.
PoseSequence from_camera_frame(const PoseSequence& camera, const PointMapping& mapping);

}  // namespace posemend
