// Forward-kinematics output shared by every source format: per frame, each segment's start
// and end in metres and its global rotation, in the source's own (right-handed) world frame.
#pragma once

#include <string>
#include <unordered_map>
#include <vector>

#include "mocap/geometry.h"

namespace posemend {

// A posed sequence of segments. A segment runs from its start (its parent's end, or the root
// position) to its end. Arrays are frame-major: element [f * segment_count() + s].
struct SegmentTrack {
  std::string source;                 // file the track came from (for messages)
  std::vector<std::string> names;     // segment names, depth-first order, names[0] is the root
  std::vector<int> parent;            // parent segment index, -1 for the root
  double fps = 0;                     // frames per second of the source
  int frames = 0;
  std::vector<Vec3> start_m;          // frames x segments, metres, world frame
  std::vector<Vec3> end_m;            // frames x segments, metres, world frame
  std::vector<Quat> rotation;         // frames x segments, global rotation (unit quaternion)
  // The rest pose (all motion channels zero), one entry per segment.
  std::vector<Vec3> rest_start_m, rest_end_m;
  std::vector<Quat> rest_rotation;

  int segment_count() const { return static_cast<int>(names.size()); }
  // Index of a segment by name, -1 if absent.
  int find(const std::string& name) const;
  std::size_t at(int frame, int segment) const {
    return static_cast<std::size_t>(frame) * names.size() + static_cast<std::size_t>(segment);
  }
};

}  // namespace posemend
