"""Keyword options of a stream or a batch denoise: posemend_options (infer/posemend.h), one
keyword per field, enum fields spelled as the command line spells them."""
import ctypes
import difflib
import numbers

from . import _library

FILTERS = {"none": 0, "sg-causal": 1, "one-euro": 2, "sg": 3, "model": 4}  # model: the model's own (ABI 8; the default)
CONVENTIONS = {"native": 0, "unity": 1}
APPLY = {"all": 0, "occluded": 1, "low-confidence": 2}
PRECISIONS = {"fp32": 0, "fp16": 1, "bf16": 2, "int8": 3, "w8a8": 4}  # posemend_precision (ABI 6; w8a8: ABI 9)
_ENUMS = {"filter": FILTERS, "convention": CONVENTIONS, "apply": APPLY}
_NUMBERS = {"sg_window": int, "sg_order": int, "one_euro_min_cutoff_hz": float, "one_euro_beta": float,
            "one_euro_d_cutoff_hz": float, "fps": float, "apply_threshold": float}
NAMES = tuple(_ENUMS) + tuple(_NUMBERS)


def _unknown(name):
    close = difflib.get_close_matches(name, NAMES, n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    return TypeError(f"unknown option '{name}'{hint}; the options are " + ", ".join(NAMES))


def _enum_value(name, value):
    table = _ENUMS[name]
    if value not in table:
        raise ValueError(f"option {name}={value!r}: expected one of " + ", ".join(table))
    return table[value]


def _number_value(name, value):
    kind = _NUMBERS[name]
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or (kind is int and not float(value).is_integer()):
        raise TypeError(f"option {name}={value!r}: expected {'an integer' if kind is int else 'a number'}")
    return kind(value)


def make(options):
    """posemend_options from the library's defaults and the keyword dict `options`. Unknown
    names are a TypeError naming them; values the library refuses (an even sg_window, ...)
    raise posemend.Error when the options are used."""
    o = _library.Options()
    _library.check(_library.load_library().posemend_options_default(ctypes.byref(o)))
    for name, value in options.items():
        if name in _ENUMS:
            setattr(o, name, _enum_value(name, value))
        elif name in _NUMBERS:
            setattr(o, name, _number_value(name, value))
        else:
            raise _unknown(name)
    return o
