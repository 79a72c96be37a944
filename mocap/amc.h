// Acclaim AMC motions, read against an AsfSkeleton, and forward kinematics per the Acclaim
// convention.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocap/asf.h"
#include "mocap/segments.h"

namespace posemend {

// Motion values as written (file units; angles converted to radians), frame-major:
// values[f * channel_count + skeleton.channel_offset[s] + k] is segment s's k-th dof.
struct AmcMotion {
  std::string file;
  int first_frame = 1;     // the number of the first frame in the file
  int frames = 0;
  int channel_count = 0;
  std::vector<double> values;
  // Problems that were repaired rather than rejected (see AmcOptions), as `FILE:LINE: warning: ...`.
  std::vector<std::string> warnings;
  double value(int frame, int channel) const {
    return values[static_cast<std::size_t>(frame) * static_cast<std::size_t>(channel_count) +
                  static_cast<std::size_t>(channel)];
  }
};

struct AmcOptions {
  // A file that ends inside its last frame (real CMU trials do: 07_12.amc lacks its final
  // 'ltoes' line) is an error when strict; otherwise the missing bones take the previous frame's
  // values and a warning is recorded. A frame missing bones anywhere else is always an error.
  bool strict = false;
};

// Parses AMC text for `skeleton`: `:FULLY-SPECIFIED`, `:DEGREES` / `:RADIANS`, numbered
// consecutive frames, bone lines in any order with exactly the bone's dof count of values.
// CRLF and trailing blanks are accepted. Throws InputError.
AmcMotion parse_amc(std::string_view text, const std::string& file_name, const AsfSkeleton& skeleton,
                    const AmcOptions& options = {});
AmcMotion read_amc(const std::string& path, const AsfSkeleton& skeleton, const AmcOptions& options = {});

// Forward kinematics (Acclaim): for each bone, C from its `axis`, local motion
// M = C * R(dof) * C^-1 with R the dof rotations applied in dof order, global G = G_parent * M,
// end = start + G * direction * length. The root takes its translation and rotation from the
// AMC in the `:root` order. Output in metres; rest_* is the pose with every value at zero.
SegmentTrack amc_forward_kinematics(const AsfSkeleton& skeleton, const AmcMotion& motion, double fps = 120.0);

}  // namespace posemend
