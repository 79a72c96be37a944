#!/usr/bin/env python3
"""Writes walk_kinect_v2.txt (run from this folder; the output is committed, so this only
documents how it was made): a synthetic recording in the Kinect v2 layout (`--layout kinect-v2`,
configs/skeletons/kinect_v2.tsv): one frame per line, the 25 JointType points as x y z
tracking_state (metres, camera space: x to the sensor's left, y up, z out of the sensor;
2 Tracked, 1 Inferred, 0 NotTracked), 30 frames per second.

It is not a recording of a person: a rigid figure of adult proportions (1.75 m) walks across
the sensor's view 2.5 m away for 3 s (90 frames), swinging arms and legs, with what a depth
sensor does to such a walk drawn from a fixed seed: 6 mm of jitter on every tracked joint and
the far-side arm and leg lost behind the body while it passes (NotTracked for a few frames,
Inferred beside them, their positions then the sensor's poor guess). The default model's tests
(tests/test_default_model.cpp) and scripts/demo.sh without training data denoise it."""
import math
import random

FPS = 30.0
FRAMES = 90
DISTANCE = 2.5
rng = random.Random(1)

# Kinect v2 JointType order.
NAMES = ["SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
         "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
         "HipRight", "KneeRight", "AnkleRight", "FootRight", "SpineShoulder", "HandTipLeft", "ThumbLeft",
         "HandTipRight", "ThumbRight"]


def add(a, b, s=1.0):
    return tuple(x + s * y for x, y in zip(a, b))


def limb(start, angle, length, side_sign, spread=0.0):
    """A point `length` from `start` down a limb swung by `angle` (radians, forward +z) in the
    body's sagittal plane, spread sideways by `spread` (radians, towards side_sign x)."""
    return add(start, (side_sign * math.sin(spread) * length, -math.cos(angle) * math.cos(spread) * length,
                       math.sin(angle) * math.cos(spread) * length))


def body(t):
    """The figure at time t (s) in the body frame: metres, y up, facing +z, its left on +x."""
    phase = 2 * math.pi * 0.9 * t  # 0.9 strides per second
    p = {"SpineBase": (0.0, 0.0, 0.0), "SpineMid": (0.0, 0.26, 0.01), "SpineShoulder": (0.0, 0.5, 0.0),
         "Neck": (0.0, 0.58, 0.01), "Head": (0.0, 0.72, 0.03)}
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        swing = sx * 0.45 * math.sin(phase)
        p["Hip" + side] = (sx * 0.09, -0.04, 0.0)
        p["Knee" + side] = limb(p["Hip" + side], swing, 0.43, sx)
        shin = swing - 0.5 * max(0.0, math.sin(phase + sx * math.pi / 2))  # knee bends in the swing
        p["Ankle" + side] = limb(p["Knee" + side], shin, 0.42, sx)
        p["Foot" + side] = add(p["Ankle" + side], (0.0, -0.05, 0.12))
        arm = -sx * 0.35 * math.sin(phase)  # arms swing against the legs
        p["Shoulder" + side] = (sx * 0.19, 0.47, 0.0)
        p["Elbow" + side] = limb(p["Shoulder" + side], arm, 0.29, sx, 0.12)
        p["Wrist" + side] = limb(p["Elbow" + side], arm + 0.25, 0.26, sx, 0.12)
        p["Hand" + side] = limb(p["Wrist" + side], arm + 0.25, 0.08, sx, 0.12)
        p["HandTip" + side] = limb(p["Hand" + side], arm + 0.25, 0.07, sx, 0.12)
        p["Thumb" + side] = add(p["Hand" + side], (0.0, 0.0, 0.04))
    return p


def camera(point, t):
    """Body frame -> Kinect v2 camera space: the figure walks across the view, turned a quarter
    from the sensor (its left side towards it), 1.2 m/s, hips 0.95 m above the sensor's height."""
    x, y, z = point
    yaw = -math.pi / 2  # in the internal frame: facing -x, its left (+x) turned to +z, the sensor
    wx = math.cos(yaw) * x + math.sin(yaw) * z
    wz = -math.sin(yaw) * x + math.cos(yaw) * z
    travel = -1.2 * (t - 1.5)  # along its facing, in front of the sensor at t = 1.5 s
    bob = 0.02 * math.cos(2 * 2 * math.pi * 0.9 * t)
    internal = (wx + travel, y + 0.95 + bob, wz - DISTANCE)  # internal frame, sensor at the origin
    return (-internal[0], internal[1], -internal[2])  # kinect_v2.tsv: axes -x +y -z


def tracking_state(name, f):
    """The far side (the figure's right, away from the sensor) lost behind the body in two passes."""
    far_arm = name in ("ElbowRight", "WristRight", "HandRight", "HandTipRight", "ThumbRight")
    far_leg = name in ("KneeRight", "AnkleRight", "FootRight")
    if far_arm and 28 <= f < 40 or far_leg and 55 <= f < 62:
        return 0
    if far_arm and (24 <= f < 28 or 40 <= f < 44) or far_leg and (52 <= f < 55 or 62 <= f < 65):
        return 1
    return 2


def main():
    lines = []
    for f in range(FRAMES):
        t = f / FPS
        pose = body(t)
        values = []
        for name in NAMES:
            state = tracking_state(name, f)
            jitter = 0.006 if state == 2 else 0.04  # an inferred or lost joint is a poor guess
            x, y, z = (c + rng.gauss(0.0, jitter) for c in camera(pose[name], t))
            values += ["%.4f" % x, "%.4f" % y, "%.4f" % z, str(state)]
        lines.append(" ".join(values))
    with open("walk_kinect_v2.txt", "w") as out:
        out.write("# Synthetic walk in the Kinect v2 layout (--layout kinect-v2), 30 Hz, 90 frames: see make_walk.py\n")
        out.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
