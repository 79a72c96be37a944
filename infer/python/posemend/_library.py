"""Finding, loading and declaring libposemend (the C ABI of infer/posemend.h) with ctypes.

The library is looked for, in order: the path given to load_library(), $POSEMEND_LIBRARY, the
installed location recorded beside the package by `cmake --install` (_install_location.py),
and the build tree of a source checkout ($POSEMEND_BUILD_DIR, else build/, at the checkout's
top). The first candidate that exists is loaded; a later call with another path is an error.
"""
import ctypes
import os
import threading

ABI_VERSION = 9  # the posemend.h this binding was written against (POSEMEND_ABI_VERSION)
JOINT_COUNT = 17
FEATURE_COUNT = 112
_LIBRARY_NAMES = ("libposemend.so.0", "libposemend.so")


class Error(Exception):
    """A failed libposemend call: `status` (the posemend_status value), `status_name`
    ("POSEMEND_ERROR_FILE", ...) and `message` (posemend_last_error()'s text)."""

    def __init__(self, status, status_name, message):
        super().__init__(f"{status_name}: {message}")
        self.status = status
        self.status_name = status_name
        self.message = message


class Options(ctypes.Structure):
    """posemend_options (infer/posemend.h), field for field."""
    _fields_ = [("struct_size", ctypes.c_uint32), ("filter", ctypes.c_int32), ("convention", ctypes.c_int32),
                ("sg_window", ctypes.c_int32), ("sg_order", ctypes.c_int32), ("apply", ctypes.c_int32),
                ("one_euro_min_cutoff_hz", ctypes.c_double), ("one_euro_beta", ctypes.c_double),
                ("one_euro_d_cutoff_hz", ctypes.c_double), ("fps", ctypes.c_double),
                ("apply_threshold", ctypes.c_double)]


_handle = ctypes.c_void_p
_floats = ctypes.POINTER(ctypes.c_float)
_i32 = ctypes.POINTER(ctypes.c_int32)
_status = ctypes.c_int
# name: (result type, argument types): every function of posemend.h the binding calls.
_SIGNATURES = {
    "posemend_version": (ctypes.c_char_p, []),
    "posemend_abi_version": (ctypes.c_int32, []),
    "posemend_last_error": (ctypes.c_char_p, []),
    "posemend_status_name": (ctypes.c_char_p, [_status]),
    "posemend_joint_name": (ctypes.c_char_p, [ctypes.c_int32]),
    "posemend_options_default": (_status, [ctypes.POINTER(Options)]),
    "posemend_model_open": (_status, [ctypes.c_char_p, ctypes.POINTER(_handle)]),
    "posemend_model_open_precision": (_status, [ctypes.c_char_p, ctypes.c_int32, ctypes.POINTER(_handle)]),
    "posemend_model_close": (None, [_handle]),
    "posemend_model_fps": (_status, [_handle, ctypes.POINTER(ctypes.c_double)]),
    "posemend_model_input_count": (_status, [_handle, _i32]),
    "posemend_model_output_count": (_status, [_handle, _i32]),
    "posemend_model_window": (_status, [_handle, _i32]),
    "posemend_model_lookahead": (_status, [_handle, _i32]),
    "posemend_model_is_residual": (_status, [_handle, _i32]),
    "posemend_model_hold": (_status, [_handle, _i32]),
    "posemend_model_projects_bones": (_status, [_handle, _i32]),
    "posemend_model_filter": (_status, [_handle, ctypes.POINTER(Options)]),
    "posemend_model_run_inputs": (_status, [_handle, _floats, ctypes.c_size_t, _floats, ctypes.c_size_t, ctypes.c_size_t]),
    "posemend_model_denoise_frames": (_status, [_handle, _floats, _floats, ctypes.c_size_t, ctypes.POINTER(Options)]),
    "posemend_stream_create": (_status, [_handle, ctypes.POINTER(Options), ctypes.POINTER(_handle)]),
    "posemend_stream_destroy": (None, [_handle]),
    "posemend_stream_push": (_status, [_handle, _floats, _floats]),
    "posemend_stream_reset": (_status, [_handle]),
    "posemend_stream_push_body": (_status, [_handle, ctypes.c_uint32, _floats, _floats]),
    "posemend_stream_remove_body": (_status, [_handle, ctypes.c_uint32, _i32]),
    "posemend_stream_set_body_limits": (_status, [_handle, ctypes.c_int32, ctypes.c_int64]),
    "posemend_stream_body_count": (_status, [_handle, _i32]),
}

_lock = threading.Lock()
_lib = None
_lib_path = None


def _package_dir():
    return os.path.dirname(os.path.abspath(__file__))


def _installed_dir():
    """The library folder `cmake --install` recorded (relative to the package), or None."""
    try:
        from . import _install_location
    except ImportError:
        return None
    return os.path.normpath(os.path.join(_package_dir(), _install_location.LIBRARY_DIR))


def _build_dirs():
    """Build trees of the checkout this package sits in (infer/python/posemend)."""
    top = os.path.normpath(os.path.join(_package_dir(), "..", "..", ".."))
    dirs = [os.environ["POSEMEND_BUILD_DIR"]] if os.environ.get("POSEMEND_BUILD_DIR") else []
    dirs.append(os.path.join(top, "build"))
    return [os.path.join(os.path.join(top, d) if not os.path.isabs(d) else d, "infer", "capi") for d in dirs]


def candidates(path=None):
    """Where the library is looked for, in order (see the module's text)."""
    if path is not None:
        return [os.fspath(path)]
    if os.environ.get("POSEMEND_LIBRARY"):
        return [os.environ["POSEMEND_LIBRARY"]]
    dirs = [d for d in [_installed_dir(), _package_dir()] + _build_dirs() if d]
    return [os.path.join(d, name) for d in dirs for name in _LIBRARY_NAMES]


def _declare(lib):
    for name, (restype, argtypes) in _SIGNATURES.items():
        function = getattr(lib, name)
        function.restype = restype
        function.argtypes = argtypes
    abi = lib.posemend_abi_version()
    if abi < ABI_VERSION:
        raise OSError(f"libposemend has ABI version {abi}; this binding needs {ABI_VERSION} or later")


def load_library(path=None):
    """Loads libposemend (once per process) and returns the ctypes library. `path` (or
    $POSEMEND_LIBRARY) names the file; without either, the installed and build-tree locations
    are tried. Raises OSError naming every place looked at when none holds the library."""
    global _lib, _lib_path
    with _lock:
        tried = candidates(path)
        if _lib is not None:
            if path is not None and os.path.realpath(tried[0]) != os.path.realpath(_lib_path):
                raise OSError(f"libposemend is already loaded from {_lib_path}; cannot load {tried[0]} too")
            return _lib
        found = [c for c in tried if os.path.exists(c)]
        if not found:
            raise OSError("libposemend not found; looked at " + ", ".join(tried) +
                          " (give load_library(PATH) or set POSEMEND_LIBRARY)")
        lib = ctypes.CDLL(os.path.abspath(found[0]))
        _declare(lib)
        _lib, _lib_path = lib, os.path.abspath(found[0])
        return _lib


def library_path():
    """The file libposemend was loaded from (loading it if needed)."""
    load_library()
    return _lib_path


def check(status):
    """Raises Error for a status other than POSEMEND_OK, with the call's message."""
    if status != 0:
        lib = load_library()
        raise Error(status, lib.posemend_status_name(status).decode(), lib.posemend_last_error().decode())
