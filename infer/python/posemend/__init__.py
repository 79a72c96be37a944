"""posemend: the denoiser of depth-sensor skeletons from Python, over libposemend's C ABI
(infer/posemend.h) with ctypes and numpy; nothing is compiled per Python version.

    import posemend
    with posemend.Model("model.pmd") as model:           # `posemend export M.h5 --out M.pmd`
        out = model.denoise(frames, filter="sg")         # frames: (N, 17, 8) float32
        stream = posemend.Stream(model, filter="one-euro", fps=30)
        live = stream.push(frames[0])                    # (17, 8) in, (17, 8) out
    data = posemend.read_prepared("cmu.h5")              # `posemend prepare` (needs h5py)

A joint's 8 values are x, y, z (metres), qx, qy, qz, qw (its global rotation) and confidence
(0 = occluded); posemend.JOINT_DTYPE is the same as a structured type. Options (keywords of
Model.denoise and Stream) mirror posemend_options: filter (model, the default: the model's own,
Model.filter; none, sg-causal, one-euro, sg),
convention (native, unity), sg_window, sg_order, apply (all, occluded, low-confidence),
apply_threshold, one_euro_min_cutoff_hz, one_euro_beta, one_euro_d_cutoff_hz, fps. A failed
library call raises posemend.Error (status name and the library's message); a wrong shape is a
ValueError naming the argument; an unknown option a TypeError naming it.

The library is found by load_library(PATH), then $POSEMEND_LIBRARY, then where `cmake --install`
put it, then a build tree of the checkout (see posemend._library)."""
from ._library import ABI_VERSION, FEATURE_COUNT, JOINT_COUNT, Error, library_path, load_library
from ._model import JOINT_DTYPE, Model, Stream, joint_names
from ._options import APPLY, CONVENTIONS, FILTERS, PRECISIONS
from ._options import NAMES as OPTION_NAMES
from ._prepared import Prepared, read_prepared


def version():
    """The loaded libposemend's version ("0.1.0")."""
    return load_library().posemend_version().decode()


__all__ = ["ABI_VERSION", "APPLY", "CONVENTIONS", "Error", "FEATURE_COUNT", "FILTERS", "JOINT_COUNT", "JOINT_DTYPE", "Model",
           "OPTION_NAMES", "PRECISIONS", "Prepared", "Stream", "joint_names", "library_path", "load_library", "read_prepared", "version"]
