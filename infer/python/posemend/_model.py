"""Model and Stream: numpy arrays through posemend_model_* and posemend_stream_* calls.

A frame is 17 joints x 8 float32 values (x, y, z, qx, qy, qz, qw, confidence), the memory
layout of posemend_joint; arrays of JOINT_DTYPE (a structured form, fields position (3),
rotation (4), confidence) are accepted and returned as well."""
import ctypes
import os

import numpy as np

from . import _library, _options
from ._library import JOINT_COUNT

JOINT_DTYPE = np.dtype([("position", "<f4", (3,)), ("rotation", "<f4", (4,)), ("confidence", "<f4")])
_FRAME = (JOINT_COUNT, 8)


def _floats(array):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_float))


def _as_float32(value, argument, shape_text):
    """A C-contiguous float32 copy-or-view of `value` and whether it was JOINT_DTYPE."""
    array = np.asarray(value)
    if array.dtype == JOINT_DTYPE:
        return np.ascontiguousarray(array).view(np.float32).reshape(array.shape + (8,)), True
    if array.dtype.fields is not None or not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise ValueError(f"{argument}: expected real numbers {shape_text} or posemend.JOINT_DTYPE, got dtype {array.dtype}")
    return np.ascontiguousarray(array, dtype=np.float32), False


def _frames_array(value, argument, leading):
    """`value` as float32 of shape leading + (17, 8); `leading` is () or (None,) (any N)."""
    shape_text = "of shape " + ("(N, 17, 8)" if leading else "(17, 8)")
    array, structured = _as_float32(value, argument, shape_text)
    if array.ndim != len(leading) + 2 or array.shape[-2:] != _FRAME:
        raise ValueError(f"{argument}: expected {shape_text} (x y z qx qy qz qw confidence per joint), got {array.shape}")
    return array, structured


def _returned(out, structured):
    return out.reshape(-1).view(JOINT_DTYPE).reshape(out.shape[:-1]) if structured else out


class _Handle:
    """A library handle released by close(), the end of a `with` block or garbage collection;
    `_destroy` names the library call that releases it, `_what` what it is (for errors)."""
    _handle = None

    @property
    def handle(self):
        if self._handle is None:
            raise ValueError(f"{self._what} is closed")
        return self._handle

    def close(self):
        if self._handle is not None:
            getattr(self._lib, self._destroy)(self._handle)
            self._handle = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()


class Model(_Handle):
    """A posemend deployment artifact (.pmd; `posemend export MODEL.h5 --out MODEL.pmd`), open
    until close() or the end of a `with` block (streams made from it stay usable). Read-only:
    any number of threads and streams. `precision`: the network's weights, converted on open, for
    every call (one of PRECISIONS: "fp32", "fp16", "bf16", "int8", "w8a8"; posemend.h
    posemend_model_open_precision)."""
    _destroy = "posemend_model_close"

    def __init__(self, path, precision="fp32"):
        self._lib = _library.load_library()
        if precision not in _options.PRECISIONS:
            raise ValueError(f"precision {precision!r}, expected one of {', '.join(_options.PRECISIONS)}")
        handle = ctypes.c_void_p()
        _library.check(self._lib.posemend_model_open_precision(os.fsencode(path), _options.PRECISIONS[precision], ctypes.byref(handle)))
        self.precision = precision
        self._handle = handle
        self.path = os.fspath(path)
        self._what = f"the model {self.path}"
        self.fps = self._query("fps", ctypes.c_double)
        self.input_count = self._query("input_count")
        self.output_count = self._query("output_count")
        self.window = self._query("window")
        self.lookahead = self._query("lookahead")
        self.is_residual = bool(self._query("is_residual"))
        # "bone": occluded positions held at their offset from the parent; "value": at their value.
        self.hold = {0: "value", 1: "bone", 2: "interp"}[self._query("hold")]
        # Streams and denoise project each estimate's bones onto the lengths seen so far (ABI 7);
        # run_inputs / run_features return the network's estimate without it.
        self.projects_bones = bool(self._query("projects_bones"))
        # What filter="model" (the default) runs with this model (ABI 8): the options naming it,
        # e.g. {"filter": "one-euro", "one_euro_min_cutoff_hz": 4.0, "one_euro_beta": 64.0, ...}.
        self.filter = self._own_filter()

    def _own_filter(self):
        o = _options.make({})
        _library.check(self._lib.posemend_model_filter(self.handle, ctypes.byref(o)))
        kind = {v: k for k, v in _options.FILTERS.items()}[o.filter]
        fields = {"one-euro": ("one_euro_min_cutoff_hz", "one_euro_beta", "one_euro_d_cutoff_hz"), "sg-causal": ("sg_window", "sg_order")}
        return {"filter": kind, **{f: getattr(o, f) for f in fields.get(kind, ())}}

    def _query(self, name, kind=ctypes.c_int32):
        value = kind()
        _library.check(getattr(self._lib, "posemend_model_" + name)(self.handle, ctypes.byref(value)))
        return value.value

    def __repr__(self):
        return (f"posemend.Model({self.path!r}: fps {self.fps:g}, window {self.window}, inputs {self.input_count}, "
                f"outputs {self.output_count}, residual {int(self.is_residual)})")

    def run_inputs(self, rows):
        """The network on assembled input rows (N x input_count, the layout of
        posemend_model_input_count in posemend.h): N x output_count float32, no filter."""
        array, _ = _as_float32(rows, "rows", f"of shape (N, {self.input_count})")
        if array.ndim != 2 or array.shape[1] != self.input_count:
            raise ValueError(f"rows: expected shape (N, {self.input_count}) (this model's input_count), got {array.shape}")
        out = np.empty((array.shape[0], self.output_count), dtype=np.float32)
        _library.check(self._lib.posemend_model_run_inputs(self.handle, _floats(array), self.input_count, _floats(out),
                                                           self.output_count, array.shape[0]))
        return out

    def denoise(self, frames, **options):
        """A whole recording offline: (N, 17, 8) frames (or N x 17 JOINT_DTYPE) in, the denoised
        frames out in the same form. Options: see posemend.OPTION_NAMES (default filter
        "model": the model's own, Model.filter, else sg-causal; filter="sg" looks ahead)."""
        array, structured = _frames_array(frames, "frames", (None,))
        o = _options.make(options)
        out = np.empty_like(array)
        _library.check(self._lib.posemend_model_denoise_frames(self.handle, _floats(array), _floats(out), array.shape[0],
                                                               ctypes.byref(o)))
        return _returned(out, structured)


_BODY_MAX = 0xFFFFFFFF


def _body_id(body):
    """A sensor body id as the C ABI's uint32_t; ValueError otherwise (ctypes would wrap it)."""
    if isinstance(body, bool) or not isinstance(body, (int, np.integer)) or not 0 <= int(body) <= _BODY_MAX:
        raise ValueError(f"body: expected an integer in [0, {_BODY_MAX}] (the sensor's body id), got {body!r}")
    return int(body)


class Stream(_Handle):
    """Frame by frame, strictly causal (posemend_stream_*), one state per body: push(frame) is
    body 0, push(frame, body=ID) the sensor's body ID (each keeps its own state, as a stream of its
    own would). At most max_bodies live (default 16; a new one beyond raises posemend.Error with
    status_name POSEMEND_ERROR_LIMIT); a body without a frame among the last timeout_frames pushed
    (all bodies; default 300, 0 = never) is dropped: set_body_limits(). Keyword options as
    Model.denoise (filter "sg" runs as sg-causal). One thread at a time per stream."""
    _destroy, _what = "posemend_stream_destroy", "the stream"

    def __init__(self, model, **options):
        if not isinstance(model, Model):
            raise TypeError(f"model: expected a posemend.Model, got {type(model).__name__}")
        self._lib = model._lib
        o = _options.make(options)
        handle = ctypes.c_void_p()
        _library.check(self._lib.posemend_stream_create(model.handle, ctypes.byref(o), ctypes.byref(handle)))
        self._handle = handle

    def push(self, frame, body=None):
        """One (17, 8) frame (or 17 JOINT_DTYPE joints) of `body` (None: body 0) in, the
        denoised frame out. A frame with a non-finite value or a confidence outside [0, 1]
        raises posemend.Error and leaves the stream unchanged."""
        array, structured = _frames_array(frame, "frame", ())
        out = np.empty_like(array)
        if body is None:
            _library.check(self._lib.posemend_stream_push(self.handle, _floats(array), _floats(out)))
        else:
            _library.check(self._lib.posemend_stream_push_body(self.handle, _body_id(body), _floats(array), _floats(out)))
        return _returned(out, structured)

    def remove_body(self, body):
        """Frees a body's state (the sensor lost it); True if it was live."""
        removed = ctypes.c_int32()
        _library.check(self._lib.posemend_stream_remove_body(self.handle, _body_id(body), ctypes.byref(removed)))
        return bool(removed.value)

    def set_body_limits(self, max_bodies=16, timeout_frames=300):
        """At most max_bodies (1 .. 1024) live; a body silent for timeout_frames frames of the
        stream (0 = never) is dropped."""
        for name, value, bits in (("max_bodies", max_bodies, 31), ("timeout_frames", timeout_frames, 63)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not -2 ** bits <= int(value) < 2 ** bits:
                raise ValueError(f"{name}: expected an integer, got {value!r}")  # ctypes would wrap it silently
        _library.check(self._lib.posemend_stream_set_body_limits(self.handle, int(max_bodies), int(timeout_frames)))

    @property
    def body_count(self):
        """The bodies live now."""
        count = ctypes.c_int32()
        _library.check(self._lib.posemend_stream_body_count(self.handle, ctypes.byref(count)))
        return count.value

    def reset(self):
        """Forgets every frame pushed, of every body (a new recording)."""
        _library.check(self._lib.posemend_stream_reset(self.handle))


def joint_names():
    """The 17 joint names in the ABI's order ("waist", ...)."""
    lib = _library.load_library()
    return tuple(lib.posemend_joint_name(j).decode() for j in range(JOINT_COUNT))
