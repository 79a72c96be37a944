#include "train/occlusion_stats.h"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "core/text.h"

namespace posemend {

int OcclusionStats::max_occluded() const {
  for (int k = kJointCount; k > 0; --k)
    if (histogram[idx(k)] > 0) return k;
  return 0;
}

void OcclusionStats::add(const PoseSequence& seq, const std::vector<char>* skeleton_missing) {
  for (int f = 0; f < seq.frames; ++f) {
    ++frames;
    int occluded = 0;
    for (int j = 0; j < kJointCount; ++j) occluded += seq.confidence[PoseSequence::at(f, j)] == 0.0f ? 1 : 0;
    const bool none = skeleton_missing != nullptr ? (*skeleton_missing)[idx(f)] != 0 : occluded == kJointCount;
    if (none) {
      ++no_skeleton;
      continue;
    }
    ++histogram[idx(occluded)];
    for (int j = 0; j < kJointCount; ++j) per_joint[idx(j)] += seq.confidence[PoseSequence::at(f, j)] == 0.0f ? 1 : 0;
  }
}

double occlusion_share(long part, long whole) { return whole > 0 ? static_cast<double>(part) / static_cast<double>(whole) : 0.0; }

std::string occlusion_stats_json(const std::string& input, const OcclusionStats& st) {
  // Written by hand to keep the fixed layout (one key a line, shares to 6 decimals); the one
  // free-form string, the path, is escaped by nlohmann-json (invalid UTF-8 replaced, not fatal).
  std::string j = "{\n";
  auto num = [&](const char* key, long v, bool comma = true) { j += strprintf("  \"%s\": %ld%s\n", key, v, comma ? "," : ""); };
  j += "  \"input\": " + nlohmann::json(input).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + ",\n";
  num("msr_files", st.msr_files);
  num("csv_files", st.csv_files);
  if (st.sensor_files > 0) num("sensor_files", st.sensor_files);
  num("frames", st.frames);
  num("frames_with_skeleton", st.skeleton_frames());
  num("frames_without_skeleton", st.no_skeleton);
  j += "  \"occluded_joints_histogram\": [";
  for (int k = 0; k <= kJointCount; ++k) j += (k > 0 ? ", " : "") + std::to_string(st.histogram[idx(k)]);
  j += "],\n";
  num("frames_with_occlusion", st.with_occlusion());
  j += strprintf("  \"share_with_occlusion\": %.6f,\n", occlusion_share(st.with_occlusion(), st.skeleton_frames()));
  num("max_occluded_per_frame", st.max_occluded());
  j += "  \"per_joint_occlusion_rate\": {";
  for (int k = 0; k < kJointCount; ++k)
    j += strprintf("%s\"%s\": %.6f", k > 0 ? ", " : "", std::string(kJointNames[idx(k)]).c_str(),
                   occlusion_share(st.per_joint[idx(k)], st.skeleton_frames()));
  j += "}\n}\n";
  return j;
}

std::string occlusion_stats_report(const std::string& input, const OcclusionStats& st, long failed) {
  std::string r = strprintf("input            %s (%ld MSR file%s, %ld CSV file%s%s%s)\n", input.c_str(), st.msr_files,
                            st.msr_files == 1 ? "" : "s", st.csv_files, st.csv_files == 1 ? "" : "s",
                            st.sensor_files > 0 ? (", " + std::to_string(st.sensor_files) + " other sensor recording(s)").c_str() : "",
                            failed > 0 ? (", " + std::to_string(failed) + " unreadable").c_str() : "");
  r += strprintf("frames           %ld: %ld with a skeleton, %ld without (counted apart, %.2f%%)\n", st.frames, st.skeleton_frames(),
                 st.no_skeleton, 100 * occlusion_share(st.no_skeleton, st.frames));
  r += "occluded Kinect17 joints per frame (frames with a skeleton):\n";
  r += "  occluded    frames    share\n";
  const int top = std::max(st.max_occluded(), 1);
  long most = 1;
  for (int k = 0; k <= top; ++k) most = std::max(most, st.histogram[idx(k)]);
  for (int k = 0; k <= top; ++k) {
    const long n = st.histogram[idx(k)];
    const int bar = static_cast<int>(40 * n / most);
    r += strprintf("  %8d  %8ld  %6.2f%%  %s\n", k, n, 100 * occlusion_share(n, st.skeleton_frames()), std::string(idx(bar), '#').c_str());
  }
  r += strprintf("with occlusion   %ld of %ld frames (%.2f%%), 1 to %d occluded joints per pose\n", st.with_occlusion(),
                 st.skeleton_frames(), 100 * occlusion_share(st.with_occlusion(), st.skeleton_frames()), st.max_occluded());
  r += "per-joint occlusion rate (frames with a skeleton):\n";
  for (int k = 0; k < kJointCount; ++k)
    r += strprintf("  %-15s %6.2f%%  (%ld)\n", std::string(kJointNames[idx(k)]).c_str(),
                   100 * occlusion_share(st.per_joint[idx(k)], st.skeleton_frames()), st.per_joint[idx(k)]);
  return r;
}

}  // namespace posemend
