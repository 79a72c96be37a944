// Retargeting a posed source skeleton (SegmentTrack) onto Kinect17, driven by a mapping file
// under configs/skeletons/ (one per source skeleton), and rotations for position-only sources.
//
// Rotation convention ("aligned", the paper's rotation axis correction, section 3.2.2): joint j's
// rotation is R_j(f) = G_s(f) * G_s(rest)^-1 * A_j, where s is the joint's rotation source
// segment, G its global rotation and A_j the shortest rotation taking the joint's canonical axis
// onto the rest direction of segment s. Hence, in every frame, R_j turns the canonical axis onto
// the joint's current bone, exactly as the shortest-rotation rule does for position-only
// sensors, and a pose whose bones lie along their canonical axes (the Kinect17 T-pose) has
// identity rotations. The waist ("frame" axis) takes the root's rotation relative to its rest.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "mocap/kinect17.h"
#include "mocap/segments.h"

namespace posemend {

// One line of a mapping file: Kinect17 joint = source segment at fraction t along it.
struct JointSource {
  std::string position_segment;
  double t = 0;                  // 0 = the segment's start, 1 = its end
  std::string rotation_segment;
  SourceLocation where;          // the line in the mapping file
};

struct SkeletonMapping {
  std::string file;
  std::string source;            // the `source` line: which skeleton this maps
  std::array<JointSource, kJointCount> joints;
};

// Mapping file format (whitespace-separated, '#' comments):
//   source NAME
//   JOINT PARENT POSITION_SEGMENT T ROTATION_SEGMENT CANONICAL_AXIS     (one line per joint)
// PARENT and CANONICAL_AXIS (+x -x +y -y +z -z, or `frame` for the waist) must agree with the
// feature layout (mocap/kinect17.h); they are stated so that the file reads on its own. Read by
// mocap/mapping_file.h, the reader point mappings share; errors are InputErrors at the token.
SkeletonMapping parse_mapping(std::string_view text, const std::string& file_name);
SkeletonMapping read_mapping(const std::string& path);

class Retargeter {
 public:
  // Resolves the mapping's segment names against `structure` (names and rest pose) and computes
  // the per-joint rotation offsets. Throws InputError at the mapping line naming a segment that
  // the source does not have.
  Retargeter(const SkeletonMapping& mapping, const SegmentTrack& structure);
  // Poses every frame of `track` (which must have the structure given to the constructor).
  // Confidence is 1 everywhere. The result is a rigid skeleton: two Kinect17 bones span more
  // than one source segment (torso-collar: upperback + thorax; neck-head: upperneck + half the
  // head) and would stretch by up to ~1.5 cm as the spine bends, so every joint is placed, from
  // the waist outwards, at its rest-pose distance from its parent along the current direction
  // from its parent (a no-op for bones that lie on one segment).
  PoseSequence run(const SegmentTrack& track, const std::string& name) const;
  // The Kinect17 rest pose of the source (positions in metres, rotations A_j).
  PoseSequence rest_pose() const;

 private:
  struct Resolved {
    int position_segment;
    double t;
    int rotation_segment;
    Quat offset;  // G_s(rest)^-1 * A_j
  };
  std::array<Resolved, kJointCount> joints_{};
  std::array<double, kJointCount> rest_length_m_{};  // joint to parent, rest pose
  int segment_count_ = 0;
  std::vector<Vec3> rest_start_, rest_end_;
  std::vector<Quat> rest_rotation_;
};

// For sources that give positions only: sets every joint's rotation from the positions: the
// shortest rotation taking the canonical axis onto the direction to the joint's child; the waist
// from the body frame (x towards the left hip from the right, y up the spine, z = x cross y).
// `leaf_targets` (frames x 17, optional) gives, for leaves (head, wrists, ankles), a point their
// bone points to (top of head, hand, foot); a leaf without one (NaN) takes its parent's rotation.
void rotations_from_positions(PoseSequence& seq, const std::vector<Vec3>* leaf_targets = nullptr);

// Lengths of the 16 Kinect17 bones (joint j to its parent, j = 1..16) in frame f, metres.
std::array<double, kJointCount> bone_lengths(const PoseSequence& seq, int frame);
// The largest change of any bone's length over the sequence (max - min over the frames), metres:
// 0 for a rigid skeleton (what `convert` reports of a retargeted trial).
double bone_length_spread_m(const PoseSequence& seq);

}  // namespace posemend
