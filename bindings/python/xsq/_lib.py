"""The whole FFI of the Python binding: loading libxsq, one prototype table, error mapping.

Load order: $XSQ_LIBRARY, this package's folder, the build tree (build/lib next to the source
checkout), then the system's loader path. On failure one message lists every path tried and why.
The ABI version is checked right after loading.
"""

import ctypes
import os
import threading
from ctypes import POINTER, c_char_p, c_double, c_int, c_int32, c_int64, c_size_t, c_uint64, c_void_p

ABI_VERSION = 1
_SONAME = "libxsq.so.%d" % ABI_VERSION


class XsqError(Exception):
    """Base of every libxsq error; `status` is the xsq_status code, `message` libxsq's text."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status = status
        self.message = message


class XsqValueError(XsqError, ValueError):
    pass


class XsqKeyError(XsqError, KeyError):
    def __str__(self):
        return self.message


class XsqTypeError(XsqError, TypeError):
    pass


class XsqIndexError(XsqError, IndexError):
    pass


class XsqOSError(XsqError, OSError):
    pass


class XsqMemoryError(XsqError, MemoryError):
    pass


class XsqRuntimeError(XsqError, RuntimeError):
    pass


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


def _candidates():
    here = os.path.dirname(os.path.abspath(__file__))
    env = os.environ.get("XSQ_LIBRARY")
    if env:
        yield "XSQ_LIBRARY", env
    yield "package folder", os.path.join(here, _SONAME)
    root = os.path.abspath(os.path.join(here, "..", "..", ".."))
    yield "build tree", os.path.join(root, "build", "lib", _SONAME)
    yield "system", _SONAME


def _load():
    tried = []
    for where, path in _candidates():
        if where != "system" and not os.path.exists(path):
            tried.append("%s: %s (no such file)" % (where, path))
            continue
        try:
            return ctypes.CDLL(path)
        except OSError as e:
            tried.append("%s: %s (%s)" % (where, path, e))
    raise OSError("libxsq could not be loaded; tried:\n  " + "\n  ".join(tried))


lib = _load()

# Callback types (xsq/env.h, xsq/agent.h).
RESET_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_uint64, POINTER(c_int32))
STEP_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_int32, c_int32, c_uint64, POINTER(c_int32),
                           POINTER(c_double), POINTER(c_int32))
EVAL_FN = ctypes.CFUNCTYPE(c_int, c_void_p, c_int64, c_double)

class Pair(ctypes.Structure):
    """xsq_pair: one state-action pair's features."""
    _fields_ = [("state", POINTER(c_double)), ("state_len", c_size_t),
                ("action", POINTER(c_double)), ("action_len", c_size_t)]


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
    "xsq_agent_epsilon": (c_int, [_p, POINTER(c_double)]),
    "xsq_agent_seed": (c_int, [_p, c_uint64]),
    "xsq_agent_act": (c_int, [_p, c_int32, POINTER(c_int32)]),
    "xsq_agent_act_greedy": (c_int, [_p, c_int32, POINTER(c_int32)]),
    "xsq_agent_update": (c_int, [_p, c_int32, c_int32, c_double, c_int32, c_int32]),
    "xsq_agent_update_next": (c_int, [_p, c_int32, c_int32, c_double, c_int32, c_int32, c_int32,
                                      c_int32]),
    "xsq_agent_get_q": (c_int, [_p, POINTER(c_double), c_size_t, POINTER(c_size_t)]),
    "xsq_agent_set_q": (c_int, [_p, POINTER(c_double), c_size_t]),
    "xsq_agent_get_q_value": (c_int, [_p, c_int32, c_int32, POINTER(c_double)]),
    "xsq_agent_train": (c_int, [_p, _p, _p, EVAL_FN, c_void_p]),
    "xsq_agent_evaluate": (c_int, [_p, _p, c_int32, c_uint64, POINTER(c_double)]),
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
    "xsq_similarity_check_env": (c_int, [_p, _p, c_int32, c_uint64]),
}

for _name, (_restype, _argtypes) in _PROTOTYPES.items():
    _fn = getattr(lib, _name)
    _fn.restype = _restype
    _fn.argtypes = _argtypes

if lib.xsq_abi_version() != ABI_VERSION:
    raise OSError("libxsq at %s has ABI %d; this binding needs ABI %d"
                  % (lib._name, lib.xsq_abi_version(), ABI_VERSION))


def check(status):
    """Raises the exception of a non-zero xsq_status with libxsq's message (or the exception a
    Python callback raised during the call: see set_pending_exception)."""
    if status != 0:
        message = lib.xsq_last_error().decode("utf-8", "replace")
        _raise_pending_exception(message)
        raise _ERRORS.get(status, XsqError)(status, message)


def encode(text):
    return text.encode("utf-8") if isinstance(text, str) else text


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
    "xsq_agent_create_with_similarity": (c_int, [c_char_p, _p, _p, _p, POINTER(_p)]),
}
for _name, (_restype, _argtypes) in _SIMILARITY_CALLBACK_PROTOTYPES.items():
    _fn = getattr(lib, _name)
    _fn.restype = _restype
    _fn.argtypes = _argtypes
_PROTOTYPES.update(_SIMILARITY_CALLBACK_PROTOTYPES)


# An exception raised by a Python callback that libxsq called (a similarity from
# Similarity.from_function): the callback stores it here and reports failure; check(), on the
# failed call that ran the callback (on the same thread: libxsq runs callbacks on the caller's),
# raises it instead of the XsqError.
_pending = threading.local()


def set_pending_exception(exc):
    _pending.exc = exc


def _raise_pending_exception(message):
    exc = getattr(_pending, "exc", None)
    if exc is None:
        return
    _pending.exc = None
    if hasattr(exc, "add_note"):
        exc.add_note("(raised in a callback of libxsq: %s)" % message)
    raise exc
