// How often real sensor skeletons have occluded joints (the paper's Figure 3; `posemend inspect`):
// the histogram of occluded Kinect17 joints per frame, the per-joint rates, and the frames without
// a skeleton, counted apart. Every share is over the frames with a skeleton.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "mocap/kinect17.h"

namespace posemend {

struct OcclusionStats {
  long msr_files = 0, csv_files = 0, sensor_files = 0;  // what was counted (for the report)
  long frames = 0, no_skeleton = 0;
  std::array<long, kJointCount + 1> histogram{};  // [k]: frames with a skeleton and k occluded joints
  std::array<long, kJointCount> per_joint{};      // frames with a skeleton where the joint is occluded

  long skeleton_frames() const { return frames - no_skeleton; }
  long with_occlusion() const { return skeleton_frames() - histogram[0]; }
  int max_occluded() const;  // the most occluded joints of a frame with a skeleton (0 if none)

  // Counts every frame of `seq` (a joint is occluded when its confidence is 0). `skeleton_missing`
  // (per frame, optional) flags frames without a skeleton; without it, a frame whose 17 joints
  // are all occluded is one.
  void add(const PoseSequence& seq, const std::vector<char>* skeleton_missing);
};

// part / whole, 0 when whole is 0.
double occlusion_share(long part, long whole);

// The figures as a JSON document (`inspect --json`): input (the path as given), the file counts,
// frames, frames_with_skeleton, frames_without_skeleton, occluded_joints_histogram,
// frames_with_occlusion, share_with_occlusion, max_occluded_per_frame and
// per_joint_occlusion_rate (by joint name); shares to 6 decimals. Ends with a newline.
std::string occlusion_stats_json(const std::string& input, const OcclusionStats& stats);

// The human-readable report `inspect` prints: the counts, the histogram with bars, the share with
// occlusion and the per-joint rates. `failed` counts the files that could not be read.
std::string occlusion_stats_report(const std::string& input, const OcclusionStats& stats, long failed);

}  // namespace posemend
