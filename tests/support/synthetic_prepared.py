"""A prepared training file with the real layout (train/prepare.h) and small synthetic content,
written with h5py, for the Python binding's tests (tests/python): the same curves as
synthetic_prepared.cpp (sequences s, frames f, feature k: sin(0.1 f + 0.3 k + s) x 2 or 0.5),
corrupted with simple occlusions (a masked joint's 7 features zeroed but its qw = 1, as the
occlusion encoding does) and displacements (N(0, 0.1) on one joint), so that `posemend train`
can fit a small model on it without ../shared."""
import h5py
import numpy as np

FEATURES = 112
JOINTS = 16  # feature joints: every Kinect17 joint but the waist


def _occlude(x, rng):
    masks = rng.integers(0, 2, size=(x.shape[0], JOINTS)) * rng.integers(0, 2, size=(x.shape[0], JOINTS))
    out = x.reshape(-1, JOINTS, 7).copy()
    out[masks == 1] = [0, 0, 0, 0, 0, 0, 1]
    bits = (masks.astype(np.uint32) << np.arange(JOINTS, dtype=np.uint32)).sum(axis=1).astype(np.uint16)
    return out.reshape(x.shape), bits


def _displace(x, rng):
    out = x.reshape(-1, JOINTS, 7).copy()
    joint = rng.integers(0, JOINTS, size=x.shape[0])
    out[np.arange(x.shape[0]), joint, :3] += rng.normal(0, 0.1, size=(x.shape[0], 3))
    return out.reshape(x.shape)


def clean_features(sequences, frames):
    s, f, k = np.meshgrid(np.arange(sequences), np.arange(frames), np.arange(FEATURES), indexing="ij")
    x = np.sin(0.1 * f + 0.3 * k + s) * np.where(k % 7 < 3, 2.0, 0.5)
    return x.reshape(sequences * frames, FEATURES).astype(np.float32)


def write(path, sequences=12, frames=40, seed=3):
    """`sequences` sequences of `frames` rows; subjects s % 4, subject 3 held out."""
    rng = np.random.default_rng(seed)
    n = sequences * frames
    clean = clean_features(sequences, frames)
    occlusions, occluded = _occlude(clean, rng)
    both, occluded_both = _occlude(_displace(clean, rng), rng)
    seq = np.repeat(np.arange(sequences, dtype=np.int32), frames)
    with h5py.File(path, "w") as f:
        for name, x in (("clean", clean), ("occlusions", occlusions), ("displacements", _displace(clean, rng)), ("both", both)):
            f["features/" + name] = x.astype(np.float32)
        f["rows/sequence"] = seq
        f["rows/frame"] = np.tile(np.arange(frames, dtype=np.int32), sequences)
        f["rows/subject"] = seq % 4
        f["rows/occluded"] = occluded
        f["rows/occluded_both"] = occluded_both
        f["splits/subject"] = (seq % 4 == 3).astype(np.uint8)
        f["splits/random_frames"] = (np.arange(n) % 10 == 0).astype(np.uint8)
        f["sequences/name"] = np.array([f"t{s}" for s in range(sequences)], dtype=h5py.string_dtype())
        f["sequences/start"] = np.arange(sequences, dtype=np.int64) * frames
        f["sequences/length"] = np.full(sequences, frames, dtype=np.int64)
        for key, value in (("format", "posemend-prepared"), ("format_version", np.int64(1)), ("feature_layout_version", np.int64(1)),
                           ("fps", 30.0), ("alignment", "full"), ("scale_mode", "first-frame"), ("default_split", "subject")):
            f.attrs[key] = value
