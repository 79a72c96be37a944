// Biovision BVH: a raw, editable in-memory form of a .bvh file, its reader and writer, and
// forward kinematics to the SegmentTrack shared by all formats.
//
// File units are kept as the file has them (lengths in "file units", rotations in degrees);
// only bvh_to_segments converts, with an explicit metres_per_unit (the CMU conversions use
// the ASF's scaled inches: metres_per_unit = 0.056444, see docs/JOINTS.md).
//
// Conventions (those of Blender's BVH importer, io_anim_bvh/import_bvh.py, armature target):
//  - Rotation: a joint's local rotation is the product of its rotation channels in the order
//    they are listed, the first listed outermost: "Zrotation Yrotation Xrotation" gives
//    R = Rz * Ry * Rx (X is applied to a vector first). Right-handed, column vectors.
//  - Position channels REPLACE the OFFSET: a joint with at least one position channel has the
//    local translation (Xposition, Yposition, Zposition) from the frame, and an axis without a
//    position channel contributes 0 (not the OFFSET's component). Blender does exactly this:
//    its pose location is `bvh_loc - rest_head_local`, added back to the rest head, with
//    absent axes read as 0. A joint with no position channel is translated by its OFFSET.
//    The CMU root has OFFSET 0, so "replace" and "add" give the same poses there.
//  - Rest pose: every rotation zero and every joint (root included) at its OFFSET; position
//    channels are not applied.
//  - Global transform: global = parent_global * local (translation, then rotation).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocap/geometry.h"
#include "mocap/limits.h"
#include "mocap/segments.h"

namespace posemend {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

// The name as BVH spells it ("Xrotation").
const char* bvh_channel_name(BvhChannel c);
// 0, 1, 2 for the X, Y, Z channels of either kind.
int bvh_channel_axis(BvhChannel c);
bool bvh_channel_is_rotation(BvhChannel c);

// One ROOT or JOINT block.
struct BvhJoint {
  std::string name;                  // one word (no blanks), unique in the file
  int parent = -1;                   // index into BvhFile::joints, -1 for the root; < own index
  Vec3 offset = Vec3::Zero();        // file units, in the parent's frame
  std::vector<BvhChannel> channels;  // in file order, at most one of each kind
  bool has_end_site = false;
  Vec3 end_site_offset = Vec3::Zero();  // file units, in this joint's frame (if has_end_site)
  int channel_offset = 0;            // index of this joint's first channel in a frame's values
};

// A whole BVH file. Invariants (checked by write_bvh, established by parse_bvh):
//  - joints is depth-first (pre-order) and joints[0] is the only root; every parent index is
//    smaller than the joint's own index and is an ancestor of the joint before it (so the
//    tree can be written back as nested blocks in this order);
//  - channel_offset is the running sum of the channel counts in joint order;
//  - values.size() == frames * channel_count(), frame-major, each frame in file order;
//    rotation values in degrees, position values in file units; all finite.
struct BvhFile {
  std::vector<BvhJoint> joints;
  int frames = 0;
  double frame_time_s = 0;    // seconds per frame (> 0)
  std::vector<double> values;  // frames x channel_count()

  int channel_count() const;
  // Index of a joint by name, -1 if absent.
  int find(const std::string& name) const;
  // The values of one frame (channel_count() of them).
  const double* frame(int f) const { return values.data() + static_cast<std::size_t>(f) * static_cast<std::size_t>(channel_count()); }
};

// Parses BVH text. `file_name` is used in messages only. Accepts CRLF or LF line ends, tabs,
// trailing blanks, blank lines, keywords and channel names in any letter case. HIERARCHY and
// the statements inside a joint are free-form across lines, except that OFFSET's three
// numbers and CHANNELS' count and names must each be on their statement's line, and that
// OFFSET and CHANNELS come before a joint's children. Every frame is one line.
// Throws InputError `FILE:LINE:COL: error: ...` for any malformed input (frames are numbered
// from 1 in messages), never anything else for bad text. Implausible numbers are errors too
// (mocap/limits.h): rotations beyond 1e5 degrees, a frame time outside [1e-4, 10] s, and, with
// `metres_per_unit` the scale the caller will apply, root offsets and positions beyond 1 km and
// joint offsets beyond 100 m (the default, the smallest plausible scale, is the most lenient).
BvhFile parse_bvh(std::string_view text, const std::string& file_name, double metres_per_unit = limits::kMinMetresPerUnit);
// read_text_file + parse_bvh (the path is the file name in messages).
BvhFile read_bvh(const std::string& path, double metres_per_unit = limits::kMinMetresPerUnit);

// Writes `bvh` as BVH text (LF line ends, tab indentation, a CHANNELS line for every joint
// even when it has none, End Sites after a joint's children, numbers in the shortest form
// that reads back to the same double (std::to_chars, locale-free)). parse_bvh(write_bvh(b)) == b exactly.
// Requires the BvhFile invariants (a broken one is a programmer error: std::logic_error).
std::string write_bvh(const BvhFile& bvh);
// Writes write_bvh(bvh) to `path + ".tmp"` and renames it onto `path`, so that `path` is
// never left half written. Throws InputError naming the path when it cannot be written.
void write_bvh_file(const BvhFile& bvh, const std::string& path);

// Forward kinematics of every frame (conventions above). One segment per joint, in joint
// order, names and parents copied: start = the joint's global position, end = its first
// child's position, else its End Site, else its start; rotation = the joint's global
// rotation (unit quaternion). rest_* is the rest pose (see above). Positions are multiplied
// by metres_per_unit (> 0). fps = 1 / frame_time_s; source is left empty for the caller.
// Requires the BvhFile invariants.
SegmentTrack bvh_to_segments(const BvhFile& bvh, double metres_per_unit);

}  // namespace posemend
