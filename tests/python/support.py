"""Shared helpers of the Python binding's tests: the environment ctest passes
(tests/CMakeLists.txt), the command-line tool, small models made with it, and frames.

Environment: POSEMEND_LIBRARY (libposemend of the build), POSEMEND_BINARY (the posemend tool),
POSEMEND_SOURCE_DIR, POSEMEND_BUILD_DIR and POSEMEND_CMAKE_COMMAND (for the install test),
POSEMEND_SHARED (optional: ../shared, for the prepare test)."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

try:
    import numpy as np
except ImportError:
    np = None
try:
    import h5py
except ImportError:
    h5py = None

SOURCE_DIR = os.environ.get("POSEMEND_SOURCE_DIR", os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..")))
sys.path.insert(0, os.path.join(SOURCE_DIR, "infer", "python"))
sys.path.insert(0, os.path.join(SOURCE_DIR, "tests", "support"))

needs_numpy = unittest.skipIf(np is None, "numpy is missing (Debian: apt-get install python3-numpy; scripts/setup.sh installs it)")
needs_h5py = unittest.skipIf(h5py is None, "h5py is missing (Debian: apt-get install python3-h5py; scripts/setup.sh installs it)")
# The options of posemend_options and the command-line options they are (cli/filter_options.cpp).
CLI_OPTION = {"filter": "--filter", "convention": "--convention", "sg_window": "--sg-window", "sg_order": "--sg-order",
              "apply": "--apply", "apply_threshold": "--apply-threshold", "one_euro_min_cutoff_hz": "--min-cutoff",
              "one_euro_beta": "--beta", "one_euro_d_cutoff_hz": "--d-cutoff", "fps": "--fps"}


def binary():
    return os.environ.get("POSEMEND_BINARY", os.path.join(SOURCE_DIR, "build", "cli", "posemend"))


def run(args, stdin=None, expect=0):
    """Runs the posemend tool; returns its standard output. Fails the test on another status."""
    r = subprocess.run([binary()] + [str(a) for a in args], input=stdin, capture_output=True, text=True, check=False)
    if r.returncode != expect:
        raise AssertionError(f"posemend {' '.join(map(str, args))}: status {r.returncode}, expected {expect}\n{r.stderr}{r.stdout}")
    return r.stdout + r.stderr if expect else r.stdout


def cli_options(options):
    return [x for name, value in options.items() for x in (CLI_OPTION[name], value)]


class TempDir:
    def __init__(self, prefix):
        self.path = tempfile.mkdtemp(prefix=f"posemend-{prefix}-")

    def join(self, *parts):
        return os.path.join(self.path, *parts)

    def remove(self):
        shutil.rmtree(self.path, ignore_errors=True)


# Small trained models: a paper-style network (one frame, 112 features in) and a live one
# (residual with the bone hold, the bone projection and the One Euro filter of configs/sensor.json,
# a causal window of 4 frames: 4 x 128 inputs), 2 epochs on the synthetic prepared file.
MODEL_CONFIGS = {
    "paper": '{"model": {"width": 32}, "cross_validation": {"folds": 2}, "epochs": 2, "threads": 1}',
    "live": '{"model": {"width": 32}, "formulation": {"kind": "residual", "window": 4, "hold": "bone", "project_bones": true, '
            '"filter": {"kind": "one-euro", "one_euro": {"min_cutoff_hz": 4, "beta": 64}}}, '
            '"cross_validation": {"folds": 2}, "epochs": 2, "threads": 1}',
}


def make_models(tmp):
    """Trains and exports both models into tmp: name -> (.pmd path, .h5 path)."""
    import synthetic_prepared
    synthetic_prepared.write(tmp.join("synthetic.h5"))
    models = {}
    for name, config in MODEL_CONFIGS.items():
        with open(tmp.join(name + ".json"), "w") as f:
            f.write(config)
        run(["train", "--config", tmp.join(name + ".json"), "--data", tmp.join("synthetic.h5"), "--out", tmp.join("run-" + name), "--quiet"])
        run(["export", tmp.join("run-" + name, "model.h5"), "--out", tmp.join(name + ".pmd")])
        models[name] = (tmp.join(name + ".pmd"), tmp.join("run-" + name, "model.h5"))
    return models


def read_pose_csv(path):
    """The paper's CSV (mocap/pose_csv.h) as (frames, 17, 8) float64, joints in ABI order."""
    import posemend
    index = {name: j for j, name in enumerate(posemend.joint_names())}
    with open(path) as f:
        rows = [line.split(",") for line in f if line.strip() and not line.startswith(("#", "frame,"))]
    out = np.zeros((max(int(r[0]) for r in rows) + 1, 17, 8))
    for r in rows:
        out[int(r[0]), index[r[1]]] = [float(v) for v in r[2:]]
    return out


def exact(v):
    """A float32 value written so that it reads back as exactly that value (as a double)."""
    return repr(float(np.float32(v)))


def write_pose_csv(path, frames):
    import posemend
    names = posemend.joint_names()
    with open(path, "w") as f:
        f.write("frame,joint,x,y,z,qx,qy,qz,qw,confidence\n")
        for t, frame in enumerate(frames):
            for j, joint in enumerate(frame):
                f.write(f"{t},{names[j]}," + ",".join(exact(v) for v in joint) + "\n")


def stream_lines(frames):
    return "".join(",".join(exact(v) for v in frame.reshape(-1)) + "\n" for frame in frames)


def _heading(a):
    return np.array([0.0, np.sin(a / 2), 0.0, np.cos(a / 2)])


def _quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b.T
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def walking_frames(tmp, count=40, seed=5):
    """`count` frames of the Kinect v2 fixture's figure (tests/data/sensors) turning and moving,
    with N(0, 5 mm) jitter and occluded joints (left wrist every 7th frame, right knee every
    11th), float32 (count, 17, 8)."""
    run(["convert", os.path.join(SOURCE_DIR, "tests", "data", "sensors", "kinect_v2.txt"), "--layout", "kinect-v2",
         "--convention", "native", "--out", tmp.join("fixture.csv")])
    base = read_pose_csv(tmp.join("fixture.csv"))[0]
    rng = np.random.default_rng(seed)
    frames = np.zeros((count, 17, 8))
    for t in range(count):
        q = _heading(0.3 * np.sin(0.2 * t))
        c, s = q[3] ** 2 - q[1] ** 2, 2 * q[1] * q[3]  # cos and sin of the heading
        p = base[:, :3] - base[0, :3]
        frames[t, :, 0] = c * p[:, 0] + s * p[:, 2] + base[0, 0] + 0.01 * t
        frames[t, :, 1] = p[:, 1] + base[0, 1] + 0.01 * np.sin(t)
        frames[t, :, 2] = -s * p[:, 0] + c * p[:, 2] + base[0, 2]
        frames[t, :, :3] += rng.normal(0, 0.005, size=(17, 3))
        frames[t, :, 3:7] = _quat_mul(q, base[:, 3:7])
        frames[t, :, 7] = 1
    frames[5::7, 7, 7] = 0
    frames[3::11, 15, 7] = 0
    return frames.astype(np.float32)


def mirror(frames):
    """The Unity convention's mirror in x (posemend.h): x -> -x, (qx, qy, qz, qw) -> (qx, -qy, -qz, qw)."""
    out = frames.copy()
    out[..., [0, 4, 5]] *= -1
    return out


def float32_tolerance(reference, digits=None):
    """What two float32 answers of the same double computation may differ by: one float32 ulp
    each way (either side may round a double near a rounding boundary the other way), plus,
    when one side was printed with `digits` significant digits (`denoise`'s CSV: 9), half a
    unit of its last digit."""
    r = np.abs(np.asarray(reference, dtype=np.float64))
    tolerance = 2 * np.spacing(r.astype(np.float32)).astype(np.float64)
    if digits is not None:
        tolerance += 0.5 * 10.0 ** (np.floor(np.log10(np.maximum(r, 1e-30))) - (digits - 1))
    return tolerance


def assert_close(test, got, want, digits=None, what=""):
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    test.assertEqual(got.shape, want.shape, what)
    excess = np.abs(got - want) - float32_tolerance(want, digits)
    worst = np.unravel_index(np.argmax(excess), excess.shape)
    test.assertLessEqual(excess[worst], 0, f"{what}: at {worst} got {got[worst]!r}, want {want[worst]!r}")
    return float(np.max(np.abs(got - want)))
