// A Kinect17 PoseSequence as a BVH file with a Kinect17 hierarchy (for Blender, MotionBuilder and
// other animation tools), fitted so that forward kinematics of the written file reproduces the
// joint positions as closely as a rigid hierarchy allows.
//
// The hierarchy: one BVH joint per Kinect17 joint, same names ("waist", "left_elbow", ...), same
// order and parents (mocap/kinect17.h; that order is already depth-first). The root (waist) has
// the channels `Xposition Yposition Zposition Zrotation Yrotation Xrotation`, every other joint
// `Zrotation Yrotation Xrotation` (ZYX: R = Rz * Ry * Rx, the order of CMU's own BVH files and
// one that Blender's importer reads). The leaves (head, wrists, ankles) end in an End Site along
// their canonical axis, half their own bone long (it only gives the tools a bone to draw).
// Units: metres by default (Blender's unit: import at scale 1.0), or centimetres
// (units_per_metre = 100). The frame is this project's: right-handed, y up, the subject facing +z
// (BVH's and Blender's importer's convention is y up as well).
//
// The rest pose (every rotation zero) is the Kinect17 T-pose: joint j's OFFSET is
// L_j * d_j, L_j the median over frames of the bone length (joint j to its parent) and d_j a unit
// direction in the parent's frame: the parent's canonical axis for the child its rotation aims at
// (kJointChild: spine +y, arms +-x, legs -y), and for the other children of a branching joint
// (the waist's torso and hips, the collar's shoulders) the mean over frames of the child's
// direction in the parent's (input) rotation frame.
//
// The motion, per frame, from the waist outwards (FK position X, input position x, input global
// rotation R): the root's position channels are the waist position; the global rotation G_p of
// a joint with one child c is R_p turned by the shortest rotation that points its bone from X_p
// at x_c (so the bone's direction is exact and R_p's twist is kept); a branching joint (waist,
// collar) takes the rotation that best maps its children's rest offsets onto the directions from
// X_p to their input positions (weighted Kabsch, tied to R_p by a weight of 1e-6 so that degenerate
// frames are defined); a leaf takes R_p. Local rotations are G_parent^-1 G_j, written as ZYX Euler
// angles in degrees, unwrapped over time (no 360-degree jumps). So the remaining error of joint c
// is | |x_c - X_p| - L_c | for one-child bones (the input's bone-length change) plus, below a
// branching joint, how far the angles between its children's bones differ from the rest pose's.
// Errors never accumulate down a chain: every bone aims at its target from where FK put its
// parent.
#pragma once

#include <array>
#include <vector>

#include "mocap/bvh.h"
#include "mocap/kinect17.h"

namespace posemend {

struct Kinect17BvhOptions {
  double units_per_metre = 1.0;  // 1: metres (default), 100: centimetres; > 0
};

struct Kinect17Bvh {
  BvhFile bvh;
  std::array<double, kJointCount> bone_length_m{};  // L_j, joint j to its parent (0 for the waist)
  std::vector<Vec3> fk_position_m;                   // frames x 17: FK of `bvh`, metres
  double mean_error_m = 0;                           // mean | FK - input | over joints and frames
  double max_error_m = 0;                            // and its maximum
};

// Median over frames of each bone's length (joint j to its parent), counting only frames where
// both joints have confidence > 0; 0 for a bone never seen (and for the waist).
std::array<double, kJointCount> median_bone_lengths(const PoseSequence& seq);

// The fitted BVH of `seq` (frames >= 1, fps > 0; positions in metres, native convention).
// Rotations must be unit quaternions (they are normalised). Joints with confidence 0 are fitted
// like the others (denoised sequences have none). The errors are measured by running
// bvh_to_segments on the result, i.e. what a reader of the written file gets.
Kinect17Bvh kinect17_to_bvh(const PoseSequence& seq, const Kinect17BvhOptions& options = {});

// Euler angles of R = Rz(z) * Ry(y) * Rx(x), returned as (x, y, z) in radians, y in
// [-pi/2, pi/2]; at gimbal lock (|y| = pi/2) x is 0.
Vec3 euler_zyx_from_matrix(const Mat3& r);

}  // namespace posemend
