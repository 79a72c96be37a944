// MSR Action3D skeletons (real Kinect v1 recordings, ../shared/data/kinect/README.md) and their
// mapping onto Kinect17.
//
// File format (`aAA_sSS_eEE_skeleton3D.txt`): one point per line, `x y z c`, 20 lines per frame,
// frames back to back. x, y, z are metres in the sensor's camera space (y up, z the depth, about
// 2-3 m); c is a confidence in [0, 1]. The 20 points, in the file's order, carry the names the
// dataset's README gives them (kMsrPointNames). Which of each left/right pair is the subject's
// right is NOT what those names say; see "Left and right" below.
//
// Confidence semantics (measured over all 23,478 frames, README):
//   - shoulder centre, spine, hip centre and both feet (lines 3, 4, 7, 18, 19) are derived, not
//     detected: their c is 0 in 85-97% of frames while their positions stay valid. Their c is
//     ignored ("structural"): it never makes a joint occluded.
//   - every other point is detected: c = 0 means not tracked (occluded).
//   - a frame with c = 0 on all 20 lines has no skeleton (its positions are all zero): it is
//     flagged in MsrRecording::no_skeleton and every Kinect17 joint is occluded.
// A Kinect17 joint placed from points a and b (joint = a + t (b - a)) is occluded when a point it
// uses (a if t < 1, b if t > 0) is detected with c = 0; its confidence is the smallest c of the
// detected points it uses, 1 if it uses structural points only. So the estimated neck (Kinect v1
// has none: midway between shoulder centre and head) is occluded when the head is; the waist,
// torso and collar are occluded only in frames without a skeleton.
//
// Left and right, and handedness (measured over every file: the camera-space figures below with a
// one-off script, the internal-frame ones by tests/test_msr.cpp):
//   - the feet point away from the ankles towards the camera: the horizontal part of
//     (foot - ankle), averaged over both feet, has camera z < 0 in 97.2% of frames with a skeleton
//     (median -0.150 m). With y up, the subject faces -z.
//   - taking camera space as right-handed (the Kinect SDK's skeleton space: x to the sensor's
//     left), the subject's left = up x forward = +y x -z = -x. The points the README calls
//     "left shoulder" (line 2) lie on that side in only 319 of 22,365 frames (1.4%): the
//     README's "right" points are the subject's LEFT in 98.6% of frames.
//   - handedness cannot come from a static pose alone (a mirror image is just as plausible), so it
//     was checked against the motion: in every single-arm action file (a01-a09, 247 files) the
//     README's "left" wrist (line 11) travels farther than its "right" wrist, and in every
//     single-leg kick (a14, a15, 50 files) the README's "left" ankle does. The dataset's
//     description (Li, Zhang, Liu, CVPR 2010) has the subjects use their right arm or leg for
//     single-limb actions (quoted from memory, not checked against the paper here); and with
//     every one of 297 files using the same side, a mostly right-handed population points the
//     same way: the README's "left" is the subject's right. Both findings agree if and
//     only if camera space is right-handed; a mirrored (left-handed) camera space would have
//     contradicted one of them.
//   After the mapping below, tests/test_msr.cpp checks both in the internal frame: the Kinect17
//   left shoulder is on the side up x forward gives in 19,337 of 19,478 frames with tracked
//   shoulders and ankles (99.3%), and the Kinect17 right wrist travels farther in 247 of 247
//   single-arm files. Left/right bone lengths agree (median ratios 0.999-1.000).
//   Hence the README's names are swapped and no mirror is needed. configs/skeletons/
//   msr_action3d.tsv encodes this: Kinect17 left_* joints take the README's right_* points, and
//   camera space is turned half a turn about y (a proper rotation, no mirror) so that a subject
//   facing the camera faces +z with the left on +x, as mocap/kinect17.h states.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "mocap/kinect17.h"
#include "mocap/point_mapping.h"

namespace posemend {

inline constexpr int kMsrPointCount = 20;

// The dataset's point names, index = line within a frame - 1 (the README's table; the left/right
// words are the README's, not the subject's: see above).
inline constexpr std::array<std::string_view, kMsrPointCount> kMsrPointNames = {
    "right_shoulder", "left_shoulder", "shoulder_centre", "spine",      "right_hip",
    "left_hip",       "hip_centre",    "right_elbow",     "left_elbow", "right_wrist",
    "left_wrist",     "right_hand",    "left_hand",       "right_knee", "left_knee",
    "right_ankle",    "left_ankle",    "right_foot",      "left_foot",  "head"};

// Points whose c is structural, not a detection confidence (lines 3, 4, 7, 18, 19).
inline constexpr std::array<bool, kMsrPointCount> kMsrStructural = {
    false, false, true,  true,  false, false, true,  false, false, false,
    false, false, false, false, false, false, false, true,  true,  false};

// Index of a point name, -1 if unknown.
int msr_point_index(std::string_view name);

// The MSR mapping is a point mapping (mocap/point_mapping.h) whose vocabulary defaults to
// kMsrPointNames with kMsrStructural (configs/skeletons/msr_action3d.tsv has no 'points' line).
using MsrMapping = PointMapping;
const PointVocabulary& msr_vocabulary();

// Mapping file format: mocap/point_mapping.h. Errors are InputErrors at the offending token.
MsrMapping parse_msr_mapping(std::string_view text, const std::string& file_name);
MsrMapping read_msr_mapping(const std::string& path);

// One raw point as read: camera space, metres.
struct MsrPoint {
  Vec3 camera_m = Vec3::Zero();
  float c = 0;
};

struct MsrRecording {
  PoseSequence sequence;             // Kinect17 in the internal frame; rotations from positions
  std::vector<char> no_skeleton;     // per frame: 1 when all 20 lines have c = 0
  int no_skeleton_frames = 0;
  std::vector<Vec3> leaf_targets;    // frames x 17, internal frame; NaN where a leaf has none
  std::vector<MsrPoint> points;      // frames x 20, as read (camera space)
};

// Parses an MSR skeleton file's text. `fps` is the frame rate to record (the dataset's is about
// 15 Hz; the file does not say). Throws InputError, located at the line and column, for: an empty
// file, binary data, a line that is not exactly four finite numbers, c outside [0, 1], and a line
// count that is not a multiple of 20 (naming the last line and the frame it leaves incomplete).
// Rotations: rotations_from_positions (mocap/retarget.h) with the mapping's leaf targets; a leaf
// target that is detected and has c = 0 is not used (the leaf takes its parent's rotation).
MsrRecording parse_msr(std::string_view text, const std::string& file_name, const MsrMapping& mapping,
                       double fps = 15.0);
MsrRecording read_msr(const std::string& path, const MsrMapping& mapping, double fps = 15.0);

// True when `path`'s file name looks like an MSR Action3D skeleton file (`*_skeleton3D.txt`).
bool is_msr_file_name(const std::string& path);

// The subject number of an MSR Action3D file named `aAA_sSS_eEE_skeleton3D.txt` (SS, 1-99), or -1
// when the file name does not follow that pattern.
int msr_subject_of(const std::string& path);

}  // namespace posemend
