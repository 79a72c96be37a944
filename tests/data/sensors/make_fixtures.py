#!/usr/bin/env python3
"""Writes the sensor fixtures of tests/test_sensors.cpp (run from this folder; the outputs are
committed, so this only documents how they were made). Every fixture is the same T-pose, the
subject facing the sensor 2.5 m away, written in each layout's published joint order, units and
camera frame (configs/skeletons/*.tsv say which): shoulders 0.2 m either side of the collar at
0.5 m, arms straight out, hips 0.1 m either side, feet pointing at the sensor. Frame 2 moves the
whole body 0.1 m to the subject's left and hides one joint; the last frame has no body."""
import json

# The pose in the internal frame: metres, y up, the subject facing +z with their left on +x.
# Point names are generic; each layout below picks its own.
P = {
    "pelvis": (0, 0, 0), "spine_mid": (0, 0.25, 0), "spine_chest": (0, 0.5, 0), "neck": (0, 0.6, 0),
    "head": (0, 0.75, 0), "nose": (0, 0.75, 0.1), "l_eye": (0.03, 0.78, 0.08), "r_eye": (-0.03, 0.78, 0.08),
    "l_ear": (0.07, 0.75, 0), "r_ear": (-0.07, 0.75, 0),
    "l_clavicle": (0.1, 0.5, 0), "r_clavicle": (-0.1, 0.5, 0),
    "l_shoulder": (0.2, 0.5, 0), "l_elbow": (0.45, 0.5, 0), "l_wrist": (0.7, 0.5, 0), "l_hand": (0.8, 0.5, 0),
    "l_handtip": (0.9, 0.5, 0), "l_thumb": (0.8, 0.55, 0),
    "r_shoulder": (-0.2, 0.5, 0), "r_elbow": (-0.45, 0.5, 0), "r_wrist": (-0.7, 0.5, 0), "r_hand": (-0.8, 0.5, 0),
    "r_handtip": (-0.9, 0.5, 0), "r_thumb": (-0.8, 0.55, 0),
    "l_hip": (0.1, -0.05, 0), "l_knee": (0.1, -0.5, 0), "l_ankle": (0.1, -0.9, 0), "l_foot": (0.1, -0.95, 0.1),
    "r_hip": (-0.1, -0.05, 0), "r_knee": (-0.1, -0.5, 0), "r_ankle": (-0.1, -0.9, 0), "r_foot": (-0.1, -0.95, 0.1),
    "l_heel": (0.1, -0.95, -0.05), "r_heel": (-0.1, -0.95, -0.05),
    "l_smalltoe": (0.14, -0.95, 0.08), "r_smalltoe": (-0.14, -0.95, 0.08),
}
DISTANCE = 2.5


def camera(name, frame, axes, units, origin_at_sensor=True):
    """The point in a camera space whose internal x, y, z are the camera axes `axes`."""
    x, y, z = P[name]
    x += 0.1 * frame  # frame 2: 0.1 m to the subject's left
    internal = (x, y, z - DISTANCE if origin_at_sensor else z)
    cam = [0.0, 0.0, 0.0]
    for i, a in enumerate(axes):  # internal[i] = sign * camera[axis]
        sign = -1 if a[0] == "-" else 1
        cam["xyz".index(a[1])] = sign * internal[i]
    return [round(v / units, 6) + 0.0 for v in cam]


def fmt(v):
    return ("%.6f" % v).rstrip("0").rstrip(".") if v != 0 else "0"


KINECT_V2 = ["pelvis", "spine_mid", "neck", "head", "l_shoulder", "l_elbow", "l_wrist", "l_hand", "r_shoulder",
             "r_elbow", "r_wrist", "r_hand", "l_hip", "l_knee", "l_ankle", "l_foot", "r_hip", "r_knee", "r_ankle",
             "r_foot", "spine_chest", "l_handtip", "l_thumb", "r_handtip", "r_thumb"]
with open("kinect_v2.txt", "w") as f:
    f.write("# Kinect v2 (--layout kinect-v2): one joint per line in JointType order, x y z (metres, camera\n"
            "# space) and TrackingState (2 Tracked, 1 Inferred, 0 NotTracked). 3 frames: a T-pose 2.5 m from\n"
            "# the sensor; the same 0.1 m to the subject's left with ElbowLeft Inferred; no body.\n")
    for frame in range(3):
        f.write("# frame %d\n" % (frame + 1))
        for k, name in enumerate(KINECT_V2):
            x, y, z = camera(name, frame, ["-x", "+y", "-z"], 1)
            state = 0 if frame == 2 else (1 if frame == 1 and name == "l_elbow" else 2)
            if frame == 2:
                x = y = z = 0
            f.write("%s %s %s %d\n" % (fmt(x), fmt(y), fmt(z), state))

NUITRACK = [None, "head", "neck", "spine_mid", "pelvis", "spine_chest", "l_shoulder", "l_elbow", "l_wrist", "l_hand",
            "l_handtip", "spine_chest", "r_shoulder", "r_elbow", "r_wrist", "r_hand", "r_handtip", "l_hip", "l_knee",
            "l_ankle", "l_foot", "r_hip", "r_knee", "r_ankle", "r_foot"]
with open("nuitrack.csv", "w") as f:
    f.write("# Nuitrack (--layout nuitrack): one frame per line, the 25 JointType entries (0 NONE first) as\n"
            "# x,y,z,confidence (millimetres, real-world frame: x right, y up, z away from the sensor).\n"
            "# 2 frames: the T-pose; the same 0.1 m to the subject's left with LEFT_KNEE at confidence 0.\n")
    for frame in range(2):
        row = []
        for name in NUITRACK:
            if name is None:
                row += [0, 0, 0, 0]
                continue
            x, y, z = camera(name, frame, ["+x", "+y", "-z"], 0.001)
            row += [x, y, z, 0 if frame == 1 and name == "l_knee" else 0.9]
        f.write(",".join(fmt(v) for v in row) + "\n")

MEDIAPIPE = ["nose", "l_eye", "l_eye", "l_eye", "r_eye", "r_eye", "r_eye", "l_ear", "r_ear", "nose", "nose",
             "l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_hand", "r_hand", "l_hand",
             "r_hand", "l_thumb", "r_thumb", "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle", "l_heel",
             "r_heel", "l_foot", "r_foot"]
with open("mediapipe_pose.txt", "w") as f:
    f.write("# MediaPipe Pose world landmarks (--layout mediapipe-pose): one frame per line, the 33 landmarks\n"
            "# in PoseLandmark order as x y z visibility (metres, origin between the hips, x right, y down,\n"
            "# z away from the camera). 2 frames: the T-pose; the same with left_wrist at visibility 0.2.\n")
    for frame in range(2):
        row = []
        hip_y = camera("l_hip", 0, ["+x", "-y", "-z"], 1, origin_at_sensor=False)[1]  # the origin: between the hips
        for name in MEDIAPIPE:
            x, y, z = camera(name, 0, ["+x", "-y", "-z"], 1, origin_at_sensor=False)
            y -= hip_y
            row += [x, y, z, 0.2 if frame == 1 and name == "l_wrist" else 0.99]
        f.write(" ".join(fmt(v) for v in row) + "\n")

AZURE = ["pelvis", "spine_mid", "spine_chest", "neck", "l_clavicle", "l_shoulder", "l_elbow", "l_wrist", "l_hand",
         "l_handtip", "l_thumb", "r_clavicle", "r_shoulder", "r_elbow", "r_wrist", "r_hand", "r_handtip", "r_thumb",
         "l_hip", "l_knee", "l_ankle", "l_foot", "r_hip", "r_knee", "r_ankle", "r_foot", "head", "nose", "l_eye",
         "l_ear", "r_eye", "r_ear"]
AZURE_NAMES = ["PELVIS", "SPINE_NAVEL", "SPINE_CHEST", "NECK", "CLAVICLE_LEFT", "SHOULDER_LEFT", "ELBOW_LEFT",
               "WRIST_LEFT", "HAND_LEFT", "HANDTIP_LEFT", "THUMB_LEFT", "CLAVICLE_RIGHT", "SHOULDER_RIGHT",
               "ELBOW_RIGHT", "WRIST_RIGHT", "HAND_RIGHT", "HANDTIP_RIGHT", "THUMB_RIGHT", "HIP_LEFT", "KNEE_LEFT",
               "ANKLE_LEFT", "FOOT_LEFT", "HIP_RIGHT", "KNEE_RIGHT", "ANKLE_RIGHT", "FOOT_RIGHT", "HEAD", "NOSE",
               "EYE_LEFT", "EAR_LEFT", "EYE_RIGHT", "EAR_RIGHT"]
frames = []
for frame in range(3):
    bodies = []
    if frame < 2:
        for body_id in ([1, 2] if frame == 1 else [1]):
            pos = []  # body 2 (frame 2 only, listed second) stands 1 m to the first one's right: ignored
            for name in AZURE:
                x, y, z = camera(name, frame, ["+x", "-y", "-z"], 0.001)
                pos.append([x if body_id == 1 else x - 1000, y, z])
            bodies.append({"body_id": body_id, "joint_orientations": [[1, 0, 0, 0]] * 32, "joint_positions": pos})
    frames.append({"bodies": bodies, "frame_id": frame, "num_bodies": len(bodies), "timestamp_usec": 1000000 + 33333 * frame})
doc = {"bone_list": [["SPINE_CHEST", "SPINE_NAVEL"], ["SPINE_NAVEL", "PELVIS"]], "frames": frames,
       "joint_names": AZURE_NAMES, "k4abt_sdk_version": "1.1.2", "source_file": "tpose.mkv", "start_offset_usec": 0}
with open("azure_kinect.json", "w") as f:
    json.dump(doc, f, indent=1, sort_keys=True)
    f.write("\n")

BODY25 = ["nose", "spine_chest", "r_shoulder", "r_elbow", "r_wrist", "l_shoulder", "l_elbow", "l_wrist", "pelvis",
          "r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle", "r_eye", "l_eye", "r_ear", "l_ear", "l_foot",
          "l_smalltoe", "l_heel", "r_foot", "r_smalltoe", "r_heel"]
for frame in range(3):
    people = []
    if frame < 2:
        k3, k2 = [], []
        for name in BODY25:
            x, y, z = camera(name, frame, ["+x", "-y", "-z"], 0.001)
            hidden = frame == 1 and name == "l_elbow"
            k3 += [0, 0, 0, 0] if hidden else [x, y, z, 1]
            k2 += [0, 0, 0] if hidden else [round(640 + x * 0.4, 3), round(360 + y * 0.4, 3), 0.8]
        people.append({"person_id": [-1], "pose_keypoints_2d": k2, "face_keypoints_2d": [], "hand_left_keypoints_2d": [],
                       "hand_right_keypoints_2d": [], "pose_keypoints_3d": k3, "face_keypoints_3d": [],
                       "hand_left_keypoints_3d": [], "hand_right_keypoints_3d": []})
    with open("openpose/tpose_%012d_keypoints.json" % frame, "w") as f:
        json.dump({"version": 1.3, "people": people}, f)
        f.write("\n")
