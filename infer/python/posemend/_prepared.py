"""read_prepared: the training file of `posemend prepare` (layout: train/prepare.h, README
"The prepared training file") as numpy arrays, through h5py, with the checks of the C++ reader
(train/dataset.cpp read_training_data)."""
import dataclasses
import os

import numpy as np

PREPARED_FORMAT = "posemend-prepared"
PREPARED_FORMAT_VERSION = 1  # train/prepare.h kPreparedFormatVersion
FEATURE_LAYOUT_VERSION = 1
FEATURE_VARIANTS = ("clean", "occlusions", "displacements", "both", "sensor")


@dataclasses.dataclass
class Prepared:
    """One prepared file. features: variant -> (N, 112) float32 (clean, occlusions,
    displacements, both, and sensor when prepared with the sensor noise); rows, splits:
    name -> per-row array (N or N x k); sequences: name -> per-sequence array (strings as
    lists of str); attributes: the file's root attributes (strings decoded, JSON kept as text)."""
    path: str
    attributes: dict
    features: dict
    rows: dict
    splits: dict
    sequences: dict

    @property
    def row_count(self):
        return self.features["clean"].shape[0]

    @property
    def fps(self):
        return float(self.attributes["fps"])


def _h5py():
    try:
        import h5py
    except ImportError as e:
        raise ImportError("posemend.read_prepared needs h5py (Debian: apt-get install python3-h5py; "
                          "scripts/setup.sh installs it)") from e
    return h5py


def _value(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.dtype.kind in "OS":
        return [x.decode() if isinstance(x, bytes) else x for x in v.tolist()]
    return v.item() if isinstance(v, np.generic) else v


def _check_versions(path, attrs):
    if attrs.get("format") != PREPARED_FORMAT:
        raise ValueError(f"{path}: error: not a prepared posemend dataset (attribute 'format' is not "
                         f"\"{PREPARED_FORMAT}\"); make one with posemend prepare")
    for name, supported in (("format_version", PREPARED_FORMAT_VERSION), ("feature_layout_version", FEATURE_LAYOUT_VERSION)):
        if attrs.get(name) != supported:
            raise ValueError(f"{path}: error: attribute '{name}' is {attrs.get(name)!r}; this reader supports version {supported}")


def _group(f, name):
    if name not in f:
        return {}
    return {key: _value(dataset[()]) for key, dataset in f[name].items()}


def _check_shapes(path, p):
    n = p.row_count
    if p.features["clean"].ndim != 2 or p.features["clean"].shape[1] != 112:
        raise ValueError(f"{path}: error: object '/features/clean': expected N x 112 features, got {p.features['clean'].shape}")
    for name, x in p.features.items():
        if x.shape != p.features["clean"].shape:
            raise ValueError(f"{path}: error: object '/features/{name}': shape {x.shape} differs from /features/clean")
    for group, table in (("rows", p.rows), ("splits", p.splits)):
        for name, x in table.items():
            if len(x) != n:
                raise ValueError(f"{path}: error: object '/{group}/{name}': {len(x)} entries, expected one per row ({n})")
    sequences = len(p.sequences.get("name", []))
    if "sequence" in p.rows and n and (p.rows["sequence"].min() < 0 or p.rows["sequence"].max() >= sequences):
        raise ValueError(f"{path}: error: object '/rows/sequence': index out of range (the file has {sequences} sequences)")


def read_prepared(path):
    """Reads a prepared file whole into a Prepared. Raises ImportError without h5py,
    FileNotFoundError / OSError for a missing or unreadable file, and ValueError naming the
    file and the object for one that is not a prepared file of the supported versions."""
    h5py = _h5py()
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: error: no such file")
    with h5py.File(path, "r") as f:
        attributes = {key: _value(value) for key, value in f.attrs.items()}
        _check_versions(path, attributes)
        if "features/clean" not in f:
            raise ValueError(f"{path}: error: object '/features/clean' is missing")
        features = {v: np.asarray(f["features/" + v][()], dtype=np.float32) for v in FEATURE_VARIANTS if "features/" + v in f}
        p = Prepared(path, attributes, features, _group(f, "rows"), _group(f, "splits"), _group(f, "sequences"))
    _check_shapes(path, p)
    return p
