"""The whole FFI of the Python binding: loading libxsq, one prototype table, error mapping.

Load order: $XSQ_LIBRARY, the package's own copy (`lib/libxsq.so.1` beside this file, which
`pip install ./bindings/python` bundles with the shipped plugins in `lib/xsq/plugins`: libxsq finds
them beside itself), the library folder recorded by `cmake --install` (`_paths.py`, written next to
this file by the install step), then the system's loader path. On failure one message lists every
path tried and why. The ABI version is checked right after loading.

Besides the prototypes, this module holds the argument checks shared by the classes (integers
that must fit a C type raise OverflowError naming the argument) and the hand-over of exceptions
raised in Python callbacks: a callback stores its exception (`stash`), returns a failure status to
libxsq, and `check` re-raises that original exception object once the C call has returned.
"""

import ctypes
import operator
import os
import threading
from ctypes import (POINTER, c_char_p, c_double, c_int, c_int32, c_int64, c_size_t, c_uint64,
                    c_void_p)
from typing import Any, Iterator, NoReturn, Optional, Tuple, Type

ABI_VERSION = 1
_SONAME = "libxsq.so.%d" % ABI_VERSION


class XsqError(Exception):
    """Base of every libxsq error; `status` is the xsq_status code, `message` libxsq's text."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


class XsqValueError(XsqError, ValueError):
    """A bad value: a parse error, a non-finite number, a value out of its key's range."""


class XsqKeyError(XsqError, KeyError):
    """An unknown configuration key, algorithm, environment or plugin name."""

    def __str__(self) -> str:
        return self.message


class XsqTypeError(XsqError, TypeError):
    """A configuration value of the wrong type for its key."""


class XsqIndexError(XsqError, IndexError):
    """An id (state, action, scenario, fine-grid cell) out of range."""


class XsqOSError(XsqError, OSError):
    """A file or plugin that cannot be read or loaded."""


class XsqMemoryError(XsqError, MemoryError):
    """libxsq ran out of memory."""


class XsqRuntimeError(XsqError, RuntimeError):
    """A call in the wrong state (a closed handle, a step before reset), a failed callback, an
    internal error, a cancelled call."""


# xsq_status -> exception class (codes from xsq/common.h; append-only).
_ERRORS = {
    1: XsqValueError,  # NULL_ARGUMENT
    2: XsqValueError,  # INVALID_ARGUMENT
    3: XsqIndexError,  # OUT_OF_RANGE
    4: XsqKeyError,  # UNKNOWN_KEY
    5: XsqTypeError,  # WRONG_TYPE
    6: XsqValueError,  # PARSE
    7: XsqOSError,  # IO
    8: XsqValueError,  # BUFFER_TOO_SMALL
    9: XsqRuntimeError,  # CALLBACK
    10: XsqValueError,  # NUMERIC
    11: XsqKeyError,  # UNKNOWN_NAME
    12: XsqMemoryError,  # OUT_OF_MEMORY
    13: XsqRuntimeError,  # INTERNAL
    14: XsqOSError,  # PLUGIN_NOT_LOADABLE
    15: XsqOSError,  # PLUGIN_NO_ENTRY
    16: XsqOSError,  # PLUGIN_ABI_MISMATCH
    17: XsqOSError,  # PLUGIN_STRUCT_SIZE
    18: XsqOSError,  # PLUGIN_MISSING_FUNCTION
    19: XsqOSError,  # PLUGIN_INVALID_NAME
    20: XsqOSError,  # PLUGIN_DUPLICATE
    21: XsqValueError,  # PLUGIN_CREATE
    22: XsqValueError,  # PLUGIN_CONTRACT
    23: XsqRuntimeError,  # STATE
    24: XsqRuntimeError,  # CANCELLED
}
OUT_OF_RANGE = 3
CANCELLED = 24


def _installed_libdir() -> Optional[str]:
    """The library folder `cmake --install` recorded in _paths.py, or None (not installed so)."""
    try:
        from . import _paths  # type: ignore[attr-defined]  # written by the install step
    except ImportError:
        return None
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.normpath(os.path.join(here, _paths.LIBDIR))


def _candidates() -> Iterator[Tuple[str, str]]:
    """(where, path) in load order."""
    here = os.path.dirname(os.path.abspath(__file__))
    env = os.environ.get("XSQ_LIBRARY")
    if env:
        yield "XSQ_LIBRARY", env
    yield "package folder", os.path.join(here, "lib", _SONAME)  # pip's bundled copy (setup.py)
    libdir = _installed_libdir()
    if libdir is not None:
        yield "install prefix", os.path.join(libdir, _SONAME)
    yield "system", _SONAME


def _load() -> ctypes.CDLL:
    tried = []
    for where, path in _candidates():
        if where != "system" and not os.path.exists(path):
            tried.append("%s: %s (no such file)" % (where, path))
            continue
        try:
            return ctypes.CDLL(path)
        except OSError as e:
            tried.append("%s: %s (%s)" % (where, path, e))
    raise OSError("libxsq could not be loaded; tried:\n  " + "\n  ".join(tried) +
                  "\nSet XSQ_LIBRARY to the path of libxsq.so.1 (e.g. <build>/lib/libxsq.so.1), "
                  "install it with cmake --install, or install the package with pip, which "
                  "bundles it (/usr/bin/python3 -m venv --system-site-packages VENV && "
                  "VENV/bin/pip install --no-build-isolation ./bindings/python).")


lib = _load()

# Callback types (xsq/env.h, xsq/agent.h).
RESET_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_uint64, POINTER(c_int32))
STEP_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_int32, c_int32, c_uint64, POINTER(c_int32),
                           POINTER(c_double), POINTER(c_int32))
STEP_FLAGS_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_int32, c_int32, c_uint64, POINTER(c_int32),
                                 POINTER(c_double), POINTER(c_int32), POINTER(c_int32))
EVAL_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_int64, c_double)
PROGRESS_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_int64)


class Pair(ctypes.Structure):
    """xsq_pair: one state-action pair's features."""
    _fields_ = [("state", POINTER(c_double)), ("state_len", c_size_t),
                ("action", POINTER(c_double)), ("action_len", c_size_t)]


class SimilarityStructure(ctypes.Structure):
    """xsq_similarity_structure (xsq/registry.h)."""
    _fields_ = [("threshold", c_double), ("value_range", c_double), ("pairs", c_int64),
                ("similar_pairs", c_int64), ("has_value_gap", c_int32), ("value_gap", c_double),
                ("similar_states", c_int64), ("has_action_agreement", c_int32),
                ("action_agreement", c_double), ("mean_neighbours", c_double),
                ("min_neighbours", c_int64), ("max_neighbours", c_int64),
                ("isolated_pairs", c_int64)]


_p = c_void_p  # opaque handles
_PROTOTYPES = {
    "xsq_last_error": (c_char_p, []),
    "xsq_status_string": (c_char_p, [c_int]),
    "xsq_version_number": (c_int32, []),
    "xsq_version_string": (c_char_p, []),
    "xsq_abi_version": (c_int32, []),
    "xsq_config_create": (c_int, [POINTER(_p)]),
    "xsq_config_destroy": (None, [_p]),
    "xsq_config_set_f64": (c_int, [_p, c_char_p, c_double]),
    "xsq_config_set_i64": (c_int, [_p, c_char_p, c_int64]),
    "xsq_config_set_bool": (c_int, [_p, c_char_p, c_int32]),
    "xsq_config_set_str": (c_int, [_p, c_char_p, c_char_p]),
    "xsq_config_set_from_string": (c_int, [_p, c_char_p, c_char_p]),
    "xsq_config_get_f64": (c_int, [_p, c_char_p, POINTER(c_double)]),
    "xsq_config_get_i64": (c_int, [_p, c_char_p, POINTER(c_int64)]),
    "xsq_config_get_bool": (c_int, [_p, c_char_p, POINTER(c_int32)]),
    "xsq_config_get_str": (c_int, [_p, c_char_p, c_char_p, c_size_t, POINTER(c_size_t)]),
    "xsq_config_key_count": (c_int32, []),
    "xsq_config_key_info": (c_int, [c_int32, POINTER(c_char_p), POINTER(c_char_p),
                                    POINTER(c_char_p)]),
    "xsq_env_type_count": (c_int32, []),
    "xsq_env_type_name": (c_char_p, [c_int32]),
    "xsq_env_create": (c_int, [c_char_p, _p, POINTER(_p)]),
    "xsq_env_create_scenario": (c_int, [c_int32, _p, POINTER(_p)]),
    "xsq_env_create_map_string": (c_int, [c_char_p, _p, POINTER(_p)]),
    "xsq_env_create_map_file": (c_int, [c_char_p, _p, POINTER(_p)]),
    "xsq_env_create_mdp_string": (c_int, [c_char_p, _p, POINTER(_p)]),
    "xsq_env_create_mdp_file": (c_int, [c_char_p, _p, POINTER(_p)]),
    "xsq_env_write_mdp": (c_int, [_p, c_char_p, c_size_t, POINTER(c_size_t)]),
    "xsq_env_layout": (c_int, [_p, c_int32, c_char_p, c_size_t, POINTER(c_size_t)]),
    "xsq_env_create_callbacks": (c_int, [c_int32, c_int32, POINTER(c_double), c_int32,
                                         POINTER(c_double), c_int32, c_int32, RESET_FN, STEP_FN,
                                         c_void_p, POINTER(_p)]),
    "xsq_env_destroy": (None, [_p]),
    "xsq_env_num_states": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_num_actions": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_max_steps": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_state_dim": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_action_dim": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_state_features": (c_int, [_p, POINTER(c_double), c_size_t, POINTER(c_size_t)]),
    "xsq_env_action_features": (c_int, [_p, POINTER(c_double), c_size_t, POINTER(c_size_t)]),
    "xsq_env_grid_size": (c_int, [_p, POINTER(c_int32), POINTER(c_int32)]),
    "xsq_env_state_id": (c_int, [_p, c_int32, c_int32, POINTER(c_int32)]),
    "xsq_env_state_coords": (c_int, [_p, c_int32, POINTER(c_int32), POINTER(c_int32)]),
    "xsq_env_start_state": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_solve": (c_int, [_p, c_double, POINTER(c_double), c_size_t, POINTER(c_double)]),
    "xsq_env_has_model": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_is_terminal": (c_int, [_p, c_int32, POINTER(c_int32)]),
    "xsq_env_start_distribution": (c_int, [_p, POINTER(c_int32), POINTER(c_double), c_size_t,
                                           POINTER(c_size_t)]),
    "xsq_env_outcomes": (c_int, [_p, c_int32, c_int32, POINTER(c_int32), POINTER(c_double),
                                 POINTER(c_double), POINTER(c_int32), c_size_t,
                                 POINTER(c_size_t)]),
    "xsq_env_finite_horizon_value": (c_int, [_p, c_int32, POINTER(c_double)]),
    "xsq_env_seed": (c_int, [_p, c_uint64]),
    "xsq_env_reset": (c_int, [_p, POINTER(c_int32)]),
    "xsq_env_step": (c_int, [_p, c_int32, POINTER(c_int32), POINTER(c_double), POINTER(c_int32),
                             POINTER(c_int32)]),
    "xsq_agent_algorithm_count": (c_int32, []),
    "xsq_agent_algorithm_name": (c_char_p, [c_int32]),
    "xsq_agent_create": (c_int, [c_char_p, _p, _p, POINTER(_p)]),
    "xsq_agent_create_with_registry": (c_int, [c_char_p, _p, _p, _p, POINTER(_p)]),
    "xsq_agent_destroy": (None, [_p]),
    "xsq_agent_num_states": (c_int, [_p, POINTER(c_int32)]),
    "xsq_agent_num_actions": (c_int, [_p, POINTER(c_int32)]),
    "xsq_agent_steps": (c_int, [_p, POINTER(c_int64)]),
    "xsq_agent_train_catastrophes": (c_int, [_p, POINTER(c_int64)]),
    "xsq_agent_epsilon": (c_int, [_p, POINTER(c_double)]),
    "xsq_agent_seed": (c_int, [_p, c_uint64]),
    "xsq_agent_act": (c_int, [_p, c_int32, POINTER(c_int32)]),
    "xsq_agent_act_greedy": (c_int, [_p, c_int32, POINTER(c_int32)]),
    "xsq_agent_update": (c_int, [_p, c_int32, c_int32, c_double, c_int32, c_int32]),
    "xsq_agent_update_next": (c_int, [_p, c_int32, c_int32, c_double, c_int32, c_int32, c_int32,
                                      c_int32]),
    "xsq_agent_needs_next_action": (c_int, [_p, POINTER(c_int32)]),
    "xsq_agent_get_q": (c_int, [_p, POINTER(c_double), c_size_t, POINTER(c_size_t)]),
    "xsq_agent_set_q": (c_int, [_p, POINTER(c_double), c_size_t]),
    "xsq_agent_get_q_value": (c_int, [_p, c_int32, c_int32, POINTER(c_double)]),
    "xsq_agent_train": (c_int, [_p, _p, _p, EVAL_FN, c_void_p]),
    "xsq_agent_train_progress": (c_int, [_p, _p, _p, EVAL_FN, PROGRESS_FN, c_int64, c_void_p]),
    "xsq_agent_evaluate": (c_int, [_p, _p, c_int32, c_uint64, POINTER(c_double)]),
    "xsq_agent_train_resume": (c_int, [_p, _p, c_int64, EVAL_FN, PROGRESS_FN, c_int64, c_void_p]),
    "xsq_agent_save": (c_int, [_p, c_char_p]),
    "xsq_agent_load": (c_int, [c_char_p, _p, POINTER(_p)]),
    "xsq_agent_load_with_registry": (c_int, [c_char_p, _p, _p, POINTER(_p)]),
    "xsq_agent_load_with_similarity": (c_int, [c_char_p, _p, _p, POINTER(_p)]),
    "xsq_agent_algorithm": (c_int, [_p, POINTER(c_char_p)]),
    "xsq_registry_create": (c_int, [POINTER(_p)]),
    "xsq_registry_destroy": (None, [_p]),
    "xsq_registry_default": (c_int, [POINTER(_p)]),
    "xsq_registry_load": (c_int, [_p, c_char_p]),
    "xsq_registry_scan": (c_int, [_p, POINTER(c_int32)]),
    "xsq_registry_scan_folder": (c_int, [_p, c_char_p, POINTER(c_int32)]),
    "xsq_registry_search_path": (c_int, [c_char_p, c_size_t, POINTER(c_size_t)]),
    "xsq_registry_num_loaded": (c_int, [_p, POINTER(c_int32)]),
    "xsq_registry_loaded": (c_int, [_p, c_int32, POINTER(c_char_p), POINTER(c_char_p),
                                    POINTER(c_char_p), POINTER(c_char_p)]),
    "xsq_registry_num_refused": (c_int, [_p, POINTER(c_int32)]),
    "xsq_registry_refused": (c_int, [_p, c_int32, POINTER(c_char_p), POINTER(c_int),
                                     POINTER(c_char_p)]),
    "xsq_similarity_create": (c_int, [_p, c_char_p, c_char_p, POINTER(_p)]),
    "xsq_similarity_destroy": (None, [_p]),
    "xsq_similarity_name": (c_int, [_p, POINTER(c_char_p)]),
    "xsq_similarity_evaluate": (c_int, [_p, POINTER(Pair), POINTER(Pair), c_size_t,
                                        POINTER(c_double)]),
    "xsq_similarity_radius": (c_int, [_p, c_double, POINTER(c_int32), POINTER(c_double)]),
    "xsq_similarity_jaccard_bound": (c_int, [_p, c_double, POINTER(c_int32), POINTER(c_double)]),
    "xsq_similarity_check_env": (c_int, [_p, _p, c_int32, c_uint64]),
    "xsq_env_similarity_structure": (c_int, [_p, _p, c_double, c_double,
                                             POINTER(SimilarityStructure)]),
    "xsq_env_create_callbacks_flags": (c_int, [c_int32, c_int32, POINTER(c_double), c_int32,
                                               POINTER(c_double), c_int32, c_int32, RESET_FN,
                                               STEP_FLAGS_FN, c_void_p, POINTER(_p)]),
    "xsq_env_step_catastrophe": (c_int, [_p, c_int32, POINTER(c_int32), POINTER(c_double),
                                         POINTER(c_int32), POINTER(c_int32), POINTER(c_int32)]),
}

for _name, (_restype, _argtypes) in _PROTOTYPES.items():
    _fn = getattr(lib, _name)
    _fn.restype = _restype
    _fn.argtypes = _argtypes

# The per-step entry points once more, without argtypes, for the hot paths (act, update, step,
# learn): ctypes' per-argument conversion is then skipped, which halves the cost of a call. Their
# callers pass exactly what the prototypes above declare, checked in Python first: the handle as a
# c_void_p, int32 arguments as Python ints within int32, doubles as c_double, out-pointers as
# ctypes pointers. (The same library, opened a second time: dlopen returns the loaded copy.)
raw = ctypes.CDLL(lib._name)
FAST = ("xsq_agent_act", "xsq_agent_act_greedy", "xsq_agent_update", "xsq_agent_update_next",
        "xsq_env_reset", "xsq_env_step", "xsq_env_step_catastrophe")
for _name in FAST:
    getattr(raw, _name).restype = c_int

if lib.xsq_abi_version() != ABI_VERSION:
    raise OSError("libxsq at %s has ABI %d; this binding needs ABI %d"
                  % (lib._name, lib.xsq_abi_version(), ABI_VERSION))

# ---- Exceptions of Python callbacks, handed back to the caller of the C function ----------------
_tls = threading.local()


def stash(exc: BaseException) -> None:
    """Keeps the first exception a callback raised during the current C call (this thread)."""
    if getattr(_tls, "exc", None) is None:
        _tls.exc = exc


def take() -> Optional[BaseException]:
    """The stashed exception (cleared), or None."""
    exc = getattr(_tls, "exc", None)
    if exc is not None:
        _tls.exc = None
    return exc


def error(status: int, value: bool = False) -> XsqError:
    """The exception of a non-zero xsq_status with libxsq's message. `value`: the call takes
    values (configuration keys, counts), so XSQ_ERR_OUT_OF_RANGE is a ValueError, not an
    IndexError."""
    message = lib.xsq_last_error().decode("utf-8", "replace")
    cls: Type[XsqError] = XsqValueError if value and status == OUT_OF_RANGE else \
        _ERRORS.get(status, XsqError)
    return cls(status, message)


def check(status: int, value: bool = False) -> None:
    """Raises the exception a Python callback stashed during the call (the original object, its
    traceback intact), else the exception of a non-zero xsq_status."""
    exc = take()
    if exc is not None:
        if status != 0 and hasattr(exc, "add_note"):
            exc.add_note("(raised in a callback of libxsq: %s)"
                         % lib.xsq_last_error().decode("utf-8", "replace"))
        raise exc
    if status != 0:
        raise error(status, value)


def fail(status: int) -> NoReturn:
    """check() for a status known to be non-zero (the fast paths test it first)."""
    check(status)
    raise AssertionError("unreachable")  # pragma: no cover


def encode(text: Any, what: str = "a string argument") -> bytes:
    """UTF-8 bytes of a str (bytes pass through) for a C string: an embedded NUL, which C would
    read as the end of the string, raises ValueError naming `what` (the function and argument),
    as Python's own open() does."""
    b = text.encode("utf-8") if isinstance(text, str) else text
    if isinstance(b, bytes) and b"\0" in b:
        raise ValueError("%s contains a NUL character at %d: %r" % (what, b.index(b"\0"), text))
    return b


# Similarity functions from callbacks (xsq/registry.h) and agents given a similarity handle
# (xsq/agent.h).
SIM_EVALUATE_FN = ctypes.CFUNCTYPE(c_int, c_void_p, POINTER(Pair), POINTER(Pair), c_size_t,
                                   POINTER(c_double))
SIM_RADIUS_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_double, POINTER(c_double))
USER_DESTROY_FN = ctypes.CFUNCTYPE(None, c_void_p)

_SIMILARITY_CALLBACK_PROTOTYPES = {
    "xsq_similarity_create_callback": (c_int, [c_char_p, SIM_EVALUATE_FN, SIM_RADIUS_FN, c_void_p,
                                               USER_DESTROY_FN, POINTER(_p)]),
    "xsq_similarity_set_callback_error": (None, [c_char_p]),
    "xsq_env_set_callback_error": (None, [c_char_p]),
    "xsq_env_failure_return": (c_int, [c_void_p, POINTER(c_int32), POINTER(c_double)]),
    "xsq_agent_create_with_similarity": (c_int, [c_char_p, _p, _p, _p, POINTER(_p)]),
}
for _name, (_restype, _argtypes) in _SIMILARITY_CALLBACK_PROTOTYPES.items():
    _fn = getattr(lib, _name)
    _fn.restype = _restype
    _fn.argtypes = _argtypes
_PROTOTYPES.update(_SIMILARITY_CALLBACK_PROTOTYPES)


# The experimental tier (xsq/experimental.h): may change or go away in any minor release of libxsq,
# like xsq.experimental, the module over it.
_EXPERIMENTAL_PROTOTYPES = {
    "xsq_experimental_first_stable_maximum": (c_int, [POINTER(c_double), c_size_t, c_int64,
                                                      c_size_t, POINTER(c_double),
                                                      POINTER(c_size_t), POINTER(c_int64)]),
    "xsq_experimental_env_spec_parse": (c_int, [c_char_p, POINTER(_p)]),
    "xsq_experimental_env_spec_destroy": (None, [_p]),
    "xsq_experimental_env_spec_name": (c_int, [_p, POINTER(c_char_p)]),
    "xsq_experimental_env_spec_count": (c_int, [_p, POINTER(c_int32)]),
    "xsq_experimental_env_spec_value": (c_int, [_p, c_int32, POINTER(c_char_p), POINTER(c_char_p)]),
    "xsq_experimental_env_create_spec": (c_int, [c_char_p, _p, POINTER(_p)]),
}
for _name, (_restype, _argtypes) in _EXPERIMENTAL_PROTOTYPES.items():
    _fn = getattr(lib, _name)
    _fn.restype = _restype
    _fn.argtypes = _argtypes
_PROTOTYPES.update(_EXPERIMENTAL_PROTOTYPES)


def set_pending_exception(exc: BaseException) -> None:
    """A Python callback's exception, raised by check() on the failed C call that ran it (the
    similarity callbacks of Similarity.from_function use it; the same stash as the others)."""
    stash(exc)


# ---- Integer arguments --------------------------------------------------------------------------
INT32 = (-2**31, 2**31 - 1, "int32")
INT64 = (-2**63, 2**63 - 1, "int64")
UINT64 = (0, 2**64 - 1, "uint64")
SIZE = (0, 2**(8 * ctypes.sizeof(c_size_t)) - 1, "size_t")


def integer(value: Any, name: str, kind: Tuple[int, int, str] = INT32) -> int:
    """`value` (an int, a NumPy integer, anything with __index__) as an int within the C type
    `kind`; TypeError for a non-integer, OverflowError naming `name` outside the type's range."""
    if value.__class__ is not int:
        try:
            value = operator.index(value)
        except TypeError:
            raise TypeError("%s must be an integer, not %s" % (name, type(value).__name__)) \
                from None
    lo, hi, cname = kind
    if not lo <= value <= hi:
        raise OverflowError("%s = %d does not fit in %s [%d, %d]" % (name, value, cname, lo, hi))
    return value
