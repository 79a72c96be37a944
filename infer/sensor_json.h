// The JSON skeleton formats of two sensor toolkits, and load_any_motion, the one loader for every
// motion format (mocap/motion_source.h reads the text ones; JSON needs nlohmann, hence infer/).
//
// OpenPose (doc/02_output.md, --write_json with --3d): one file per frame,
//   {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": [...],
//     "pose_keypoints_3d": [x0, y0, z0, c0, x1, ...], ...}, ...]}
// `pose_keypoints_3d` holds 4 numbers per keypoint of the layout (BODY_25: 100), c 1 where the
// 3-D reconstruction succeeded and 0 where not. A frame without people has no body. Only 2-D
// keypoints (no --3d) are refused: an image position has no depth to denoise.
//
// Azure Kinect (Azure-Kinect-Samples body-tracking-samples/offline_processor):
//   {"frames": [{"frame_id": 0, "timestamp_usec": 0, "num_bodies": 1, "bodies": [{"body_id": 1,
//     "joint_positions": [[x, y, z] x 32], "joint_orientations": [[w, x, y, z] x 32]}]}, ...],
//   "joint_names": ["PELVIS", ...], "bone_list": [...], "k4abt_sdk_version": "...", ...}
// Positions in millimetres in the depth camera's frame; the orientations are not used (rotations
// come from the positions, as for every point sensor) and the file carries no confidence, so
// every joint of a body is tracked. The body read is the first body_id of the file; frames
// without it have no body. The frame rate is the median of the timestamps' steps.
//
// Errors are InputErrors naming the file and the JSON path (`a.json: /frames/3/bodies/0/
// joint_positions/7/2: expected a number, got "x"`). Positions are checked against
// limits::kMaxPositionM after the layout's units.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mocap/motion_source.h"
#include "mocap/point_mapping.h"

namespace posemend {

// One OpenPose frame (a parsed file); `person` is the index in "people".
void append_openpose_frame(const nlohmann::json& doc, const std::string& file, const PointMapping& mapping,
                           SensorPoints& out, int person = 0);
// Every frame: `path` is a frame's file or a folder of them (its *.json files in name order,
// which is frame order for OpenPose's NAME_000000000000_keypoints.json).
SensorPoints read_openpose(const std::string& path, const PointMapping& mapping, int person = 0);

struct AzureKinectRecording {
  SensorPoints points;
  int body_id = -1;       // the body read (-1: no body in any frame)
  double fps = 0;         // from the timestamps; 0 when they cannot say (fewer than 2 frames)
};
AzureKinectRecording parse_azure_kinect_json(const nlohmann::json& doc, const std::string& file, const PointMapping& mapping);
AzureKinectRecording read_azure_kinect_json(const std::string& path, const PointMapping& mapping);

// load_motion for every format of kMotionFormatNames: OpenPose (layout openpose-body25 unless
// options.layout or mapping_file says otherwise) and Azure Kinect JSON (azure-kinect) here, the
// rest through load_motion.
LoadedMotion load_any_motion(const std::vector<std::string>& paths, const MotionSourceOptions& options);

}  // namespace posemend
