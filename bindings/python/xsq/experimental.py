"""libxsq's experimental tier (xsq/experimental.h) for Python: the experiment protocol's metric and
the environment-spec parser, the very code of the xsq-experiment runner (xsq.tune uses them).

Like the C header, everything here MAY CHANGE OR GO AWAY IN ANY MINOR RELEASE (docs/abi.md).
"""

from ctypes import POINTER, byref, c_char_p, c_double, c_int32, c_int64, c_size_t, c_void_p
from typing import Any, Dict, Optional, Tuple

import numpy as np

from ._lib import INT64, SIZE, check, encode, integer, lib
from .core import Config, ConfigLike, Env

__all__ = ["env_from_spec", "first_stable_maximum", "parse_env_spec"]


def first_stable_maximum(returns: Any, eval_every: int = 0,
                         window: int = 0) -> Tuple[float, int, int]:
    """(M, index, step) of an evaluation curve R_0..R_K (docs/protocol.md): M = max_k H_k with
    H_k = min(R_k..R_K) (window W > 0: the W points from k), index the first k with H_k = M, and
    step = eval_every * index. `returns` is a 1-D sequence of numbers. An empty curve, a NaN or
    infinite point (named by its index) or a negative eval_every raises ValueError."""
    r = np.ascontiguousarray(returns, dtype=float)
    if r.ndim != 1:
        raise ValueError("returns must be a 1-D sequence of returns, not of shape %s"
                         % (r.shape,))
    every = integer(eval_every, "eval_every", INT64)
    w = integer(window, "window", SIZE)
    data = r.ctypes.data_as(POINTER(c_double)) if r.size else (c_double * 1)()
    m, index, step = c_double(), c_size_t(), c_int64()
    check(lib.xsq_experimental_first_stable_maximum(data, r.size, every, w, byref(m),
                                                    byref(index), byref(step)), value=True)
    return m.value, index.value, step.value


def parse_env_spec(text: str) -> Tuple[str, Dict[str, str]]:
    """("name", {full key: value text}) of an environment spec "name" or
    "name:param=value,...", as the runner's --env reads it (a parameter is a key of the
    environment without its prefix, or in full). An unknown environment or parameter raises
    KeyError (XsqKeyError), a malformed item, a repeated parameter or a bad value ValueError or
    TypeError; every message names the spec and the key."""
    h = c_void_p()
    check(lib.xsq_experimental_env_spec_parse(encode(text, "parse_env_spec: text"), byref(h)),
          value=True)
    try:
        name, count = c_char_p(), c_int32()
        check(lib.xsq_experimental_env_spec_name(h, byref(name)))
        check(lib.xsq_experimental_env_spec_count(h, byref(count)))
        values: Dict[str, str] = {}
        for i in range(count.value):
            key, value = c_char_p(), c_char_p()
            check(lib.xsq_experimental_env_spec_value(h, i, byref(key), byref(value)))
            values[key.value.decode()] = value.value.decode()
        return name.value.decode(), values
    finally:
        lib.xsq_experimental_env_spec_destroy(h)


def env_from_spec(text: str, config: ConfigLike = None) -> Env:
    """The environment of a spec: Env.create(name) with the keys of `config` (a Config, a dict or
    None) and the spec's values. `config` setting one of the spec's keys to another value is a
    ValueError naming the key and both values; the errors of parse_env_spec and Env.create
    otherwise."""
    cfg: Optional[Config] = config if config is None or isinstance(config, Config) \
        else Config(config)
    h = c_void_p()
    check(lib.xsq_experimental_env_create_spec(encode(text, "env_from_spec: text"),
                                               cfg.handle if cfg is not None else None,
                                               byref(h)), value=True)
    return Env(h.value)
