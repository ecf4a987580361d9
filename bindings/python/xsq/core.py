"""Classes over the C ABI: Config, Env (Gymnasium's API), Registry, Similarity, Agent.

Arrays (Q-tables, features, learning curves) are NumPy arrays; every int or float argument also
takes NumPy scalars. Integers that do not fit the C type raise OverflowError naming the argument;
bad values raise ValueError, bad ids IndexError (docs/python.md).
"""

import ctypes
import itertools
import math
import numbers
import os
import signal
import threading
import weakref
from ctypes import POINTER, byref, c_char_p, c_double, c_int32, c_int64, c_size_t, c_void_p
from typing import (Any, Callable, Dict, List, Mapping, NamedTuple, Optional, Sequence,
                    SupportsFloat, Tuple, Union)

import numpy as np

from . import _lib
from ._lib import INT64, UINT64, check, encode, integer, lib
from .spaces import Discrete

__all__ = ["Agent", "Config", "CsvLogger", "Env", "Evaluation", "Model", "Registry", "Similarity",
           "SparseModel", "abi_version", "algorithms", "config_keys", "environments", "version"]

_DOUBLE_P = POINTER(c_double)
_env_reset, _env_step = _lib.raw.xsq_env_reset, _lib.raw.xsq_env_step_catastrophe
ConfigLike = Union["Config", Mapping[str, Any], None]
Curve = np.ndarray


def version() -> str:
    """libxsq's version, "major.minor.patch" (also xsq.__version__)."""
    return lib.xsq_version_string().decode()


def abi_version() -> int:
    """The ABI major of the loaded libxsq (the N of libxsq.so.N)."""
    return lib.xsq_abi_version()


def algorithms() -> List[str]:
    """The names of the built-in algorithms ("q", ..., "xsq"), for Agent."""
    return [lib.xsq_agent_algorithm_name(i).decode()
            for i in range(lib.xsq_agent_algorithm_count())]


def environments() -> List[str]:
    """The names of the registered environments ("grid", ...), for Env.create."""
    return [lib.xsq_env_type_name(i).decode() for i in range(lib.xsq_env_type_count())]


def config_keys() -> List[Tuple[str, str, str]]:
    """Every configuration key: a list of (name, type, doc)."""
    out = []
    for i in range(lib.xsq_config_key_count()):
        name, kind, doc = c_char_p(), c_char_p(), c_char_p()
        check(lib.xsq_config_key_info(i, byref(name), byref(kind), byref(doc)))
        out.append((name.value.decode(), kind.value.decode(), doc.value.decode()))
    return out


_KINDS: Dict[str, str] = {}


def _kind(key: str) -> Optional[str]:
    if not _KINDS:
        _KINDS.update((name, kind) for name, kind, _ in config_keys())
    return _KINDS.get(key)


def _is_seed_key(key: str) -> bool:
    """Whether `key` is a 64-bit seed (the C library's rule: an int key named "seed" or ending in
    ".seed"), set and read as an int in [0, 2**64)."""
    return _kind(key) == "int" and (key == "seed" or key.endswith(".seed"))


def _doubles(getter: Callable[..., int], handle: Any, shape: Tuple[int, ...]) -> np.ndarray:
    """A float64 array of `shape` filled by a libxsq getter (buffer, len, &len)."""
    out = np.zeros(shape, dtype=np.float64)
    n = c_size_t()
    check(getter(handle, out.ctypes.data_as(_DOUBLE_P), out.size, byref(n)))
    return out


def _text(getter: Callable[..., int], *args: Any) -> str:
    """The text of a libxsq getter (..., buffer, len, &len): size query, then the copy."""
    n = c_size_t()
    check(getter(*args, None, 0, byref(n)))
    buf = ctypes.create_string_buffer(n.value + 1)
    check(getter(*args, buf, n.value + 1, byref(n)))
    return buf.value.decode()


def _signed64(seed: Any, name: str = "seed") -> int:
    """A uint64 seed as the int64 with the same bits (how an int configuration key holds it)."""
    v = integer(seed, name, UINT64)
    return v - 2**64 if v >= 2**63 else v


class _Handle:
    """An owned libxsq handle, freed by close(), `with`, or when garbage collected."""

    _destroy: Optional[Callable[[int], None]] = None

    def __init__(self, handle: int) -> None:
        self._hv: Optional[int] = handle  # the address; None once closed
        self._vp: Optional[c_void_p] = c_void_p(handle)  # for the fast paths (_lib.raw)
        self._finalizer = weakref.finalize(self, type(self)._destroy, handle)

    def _closed_error(self) -> "_lib.XsqRuntimeError":
        return _lib.XsqRuntimeError(23, "%s is closed" % type(self).__name__)

    @property
    def handle(self) -> c_void_p:
        """The C handle (raises XsqRuntimeError once closed)."""
        if self._hv is None:
            raise self._closed_error()
        return c_void_p(self._hv)

    def _raise(self, status: int) -> None:
        """The error of a failed fast-path call (which passes the raw address, NULL once closed)."""
        if self._hv is None:
            _lib.take()
            raise self._closed_error()
        _lib.fail(status)

    def close(self) -> None:
        """Frees the handle now (later calls raise XsqRuntimeError). Safe to call twice."""
        self._hv = self._vp = None
        self._finalizer()

    def __enter__(self) -> "_Handle":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _SigintFlag:
    """While active (main thread, default SIGINT handler), SIGINT only sets a flag: the C loop's
    progress callback sees it and cancels, and the caller raises KeyboardInterrupt."""

    def __init__(self) -> None:
        self.hit = False
        self._old: Any = None

    def _handler(self, _signum: int, _frame: Any) -> None:
        self.hit = True

    def __enter__(self) -> "_SigintFlag":
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def _interruptible(call: Callable[..., int], *args: Any) -> int:
    """call(*args) with SIGINT held as a flag (see _SigintFlag) while it may run Python callbacks,
    so that a Ctrl-C during a callback is not lost in ctypes; raises KeyboardInterrupt after."""
    flag = _SigintFlag()
    with flag:
        st = call(*args)
    if flag.hit:
        _lib.take()
        raise KeyboardInterrupt
    return st


class Config(_Handle):
    """Typed keyed configuration: Config(alpha=0.1) or Config({"xsq.delta": 0.8}).

    Values are bool, int, float or str (NumPy scalars too). An unknown key is KeyError, a value of
    the wrong type TypeError, a value outside its key's range ValueError, an int outside int64
    OverflowError; each names the key."""

    _destroy = lib.xsq_config_destroy

    def __init__(self, values: Optional[Mapping[str, Any]] = None, **kwargs: Any) -> None:
        h = c_void_p()
        check(lib.xsq_config_create(byref(h)))
        super().__init__(h.value)
        for key, value in dict(values or {}, **kwargs).items():
            self[key] = value

    def __setitem__(self, key: str, value: Any) -> None:
        k = encode(key, "Config: key")
        if isinstance(value, (bool, np.bool_)):
            st = lib.xsq_config_set_bool(self.handle, k, 1 if value else 0)
        elif isinstance(value, numbers.Integral):
            name = "configuration key '%s'" % key
            # A seed key holds a uint64 in [0, 2**64) as the int64 with the same bits.
            v = _signed64(value, name) if _is_seed_key(key) else integer(value, name, INT64)
            st = lib.xsq_config_set_i64(self.handle, k, v)
        elif isinstance(value, numbers.Real):
            st = lib.xsq_config_set_f64(self.handle, k, float(value))
        elif isinstance(value, str):
            v = encode(value, "Config: the value of %r" % key)
            st = lib.xsq_config_set_str(self.handle, k, v)
        else:
            raise _lib.XsqTypeError(5, "configuration key '%s': unsupported Python type %s"
                                    % (key, type(value).__name__))
        check(st, value=True)

    def get_text(self, key: str) -> str:
        """The value of `key` as text (any type)."""
        return _text(lib.xsq_config_get_str, self.handle, encode(key, "Config.get_text: key"))

    def __getitem__(self, key: str) -> Any:
        kind = _kind(key)
        if kind == "f64":
            v = c_double()
            check(lib.xsq_config_get_f64(self.handle, encode(key, "Config: key"), byref(v)))
            return v.value
        if kind == "int":
            i = c_int64()
            check(lib.xsq_config_get_i64(self.handle, encode(key, "Config: key"), byref(i)))
            return i.value % 2**64 if _is_seed_key(key) else i.value
        if kind == "bool":
            b = c_int32()
            check(lib.xsq_config_get_bool(self.handle, encode(key, "Config: key"), byref(b)))
            return bool(b.value)
        return self.get_text(key)  # strings, and unknown keys (raises XsqKeyError)


def _as_config(config: ConfigLike) -> Optional[Config]:
    if config is None or isinstance(config, Config):
        return config
    return Config(config)


def _cfg_handle(cfg: Optional[Config]) -> Optional[c_void_p]:
    return cfg.handle if cfg is not None else None


#: The largest |S| * |A| * |S| Env.model() builds dense arrays for (16,777,216: three float64
#: arrays of 128 MiB each); above it, Env.model(sparse=True) or a larger max_entries.
MODEL_MAX_ENTRIES = 2**24


class Model(NamedTuple):
    """An environment's exact model as dense NumPy arrays (Env.model()).

    P[s, a, t]: the probability that action a in state s moves to t (each row sums to 1).
    R[s, a, t]: the expected reward of that transition (the probability-weighted mean over the
    model's outcomes s, a -> t; 0 where P is 0), so sum_t P * R is the expected reward of (s, a).
    terminates[s, a, t]: the probability that the transition s, a -> t ends the episode (0 or 1
    for every built-in environment). terminal[s]: s is terminal (never acted from; its rows are
    the model's listing and unused). start[s]: the start distribution."""
    P: np.ndarray
    R: np.ndarray
    terminates: np.ndarray
    terminal: np.ndarray
    start: np.ndarray


class SparseModel(NamedTuple):
    """The model as its list of outcomes (Env.model(sparse=True)), in the model's order: outcome
    i of the flat arrays is (state[i], action[i]) -> next_state[i] with probability[i], reward[i],
    terminated[i] (the outcomes of one (s, a) are consecutive, (s, a) in increasing order; several
    may share a next state, as Gymnasium's P lists them). terminal and start as in Model."""
    state: np.ndarray
    action: np.ndarray
    next_state: np.ndarray
    probability: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    terminal: np.ndarray
    start: np.ndarray


class Env(_Handle):
    """An environment with Gymnasium's API: reset(seed=, options=) -> (obs, info), step(action)
    -> (obs, reward, terminated, truncated, info), observation_space / action_space (Discrete),
    render() (text), np_random, metadata. Observations and actions are ints.

    Made by Env.create(name), Env.scenario(k), Env.from_map(text), Env.from_file(path),
    Env.from_mdp(text or path), Env.from_arrays(P, R, ...) or Env.from_callbacks(...), with an
    optional Config or dict of env.* keys."""

    _destroy = lib.xsq_env_destroy
    metadata: Dict[str, Any] = {"render_modes": ["ansi"]}
    render_mode: Optional[str] = "ansi"
    spec: Any = None

    def __init__(self, handle: int, keepalive: Any = None) -> None:
        super().__init__(handle)
        self.name: Optional[str] = None  # the registered name, for an Env.create environment
        self._keepalive = keepalive  # ctypes callbacks of a callback environment
        self._state: Optional[int] = None  # the running episode's state, None before reset
        self._np_random: Optional[np.random.Generator] = None
        self._spaces: Optional[Tuple[Any, Any]] = None
        self._s, self._r, self._term, self._trunc = c_int32(), c_double(), c_int32(), c_int32()
        self._ps, self._pr = ctypes.pointer(self._s), ctypes.pointer(self._r)
        self._pterm, self._ptrunc = ctypes.pointer(self._term), ctypes.pointer(self._trunc)
        self._cat = c_int32()
        self._pcat = ctypes.pointer(self._cat)

    @classmethod
    def _created(cls, create: Callable[..., int], first: Any, config: ConfigLike) -> "Env":
        """cls over create(first, config, &handle), one of the xsq_env_create* calls."""
        cfg = _as_config(config)
        h = c_void_p()
        check(create(first, _cfg_handle(cfg), byref(h)), value=True)
        return cls(h.value)

    @classmethod
    def create(cls, name: str, config: ConfigLike = None) -> "Env":
        """An environment by registered name (environments()) with its keys from `config`."""
        env = cls._created(lib.xsq_env_create, encode(name, "Env.create: name"), config)
        env.name = name
        return env

    @classmethod
    def scenario(cls, k: int, config: ConfigLike = None) -> "Env":
        """Built-in scenario 1, 2 or 3 (IndexError otherwise); keys in `config` override its
        options."""
        k = integer(k, "k")
        cfg = _as_config(config)
        h = c_void_p()
        # Out of range: the scenario number is an id (IndexError), a key of `config` a value.
        check(lib.xsq_env_create_scenario(k, _cfg_handle(cfg), byref(h)), value=1 <= k <= 3)
        return cls(h.value)

    @classmethod
    def from_map(cls, text: str, config: ConfigLike = None) -> "Env":
        """A grid world from map text (docs/reference/map-format.md); a bad map is ValueError naming
        the line and column."""
        return cls._created(lib.xsq_env_create_map_string, encode(text, "Env.from_map: text"),
                            config)

    @classmethod
    def from_file(cls, path: Union[str, "os.PathLike[str]"], config: ConfigLike = None) -> "Env":
        """A grid world from a map file (OSError naming the path when it cannot be read)."""
        return cls._created(lib.xsq_env_create_map_file,
                            encode(os.fspath(path), "Env.from_file: path"), config)

    @classmethod
    def from_mdp(cls, path_or_text: Union[str, "os.PathLike[str]"],
                 config: ConfigLike = None) -> "Env":
        """Any finite MDP in the "xsq-mdp 1" format (docs/mdp-format.md), with its exact model: a
        str holding a line break or starting with "xsq-mdp" is the text, anything else (a str or
        os.PathLike) the path of a file. A bad text raises the parse error naming its line."""
        if isinstance(path_or_text, str) and ("\n" in path_or_text or
                                              path_or_text.lstrip().startswith("xsq-mdp")):
            return cls._created(lib.xsq_env_create_mdp_string,
                                encode(path_or_text, "Env.from_mdp: text"), config)
        return cls._created(lib.xsq_env_create_mdp_file,
                            encode(os.fspath(path_or_text), "Env.from_mdp: path"), config)

    @classmethod
    def from_arrays(cls, P: Any, R: Any, state_features: Any = None, action_features: Any = None,
                    terminal: Any = None, start: Any = None, max_steps: int = 100,
                    catastrophe: Any = None) -> "Env":
        """A finite MDP from NumPy arrays: P[s, a, s'] transition probabilities, R[s, a, s'] (or
        R[s, a]) rewards. state_features (``|S|`` x d_s) and action_features (``|A|`` x d_a)
        default to one-hot rows; terminal is a boolean ``|S|`` vector (default: none; the rows of
        P for a terminal state are ignored, a step into one terminates); start is a state id or an
        ``|S|`` probability vector (default: state 0); max_steps truncates (0: never);
        catastrophe is a boolean array like R (S x A x S or S x A, default: none) flagging
        catastrophic outcomes (docs/algorithms.md, "Catastrophes"). Raises ValueError naming what
        is wrong. Built through the "xsq-mdp 1" text ("xsq-mdp 2" when an outcome is flagged;
        Env.from_mdp)."""
        P = np.asarray(P, dtype=float)
        if P.ndim != 3 or P.shape[0] != P.shape[2] or P.shape[0] < 1 or P.shape[1] < 1:
            raise ValueError(f"P must have shape (S, A, S) with S, A >= 1, not {P.shape}")
        n, m = P.shape[0], P.shape[1]
        R = np.asarray(R, dtype=float)
        if R.shape == (n, m):
            R = np.repeat(R[:, :, None], n, axis=2)
        if R.shape != (n, m, n):
            raise ValueError(f"R must have shape {(n, m, n)} or {(n, m)} like P, not {R.shape}")
        for name, arr in (("P", P), ("R", R)):
            bad = np.argwhere(~np.isfinite(arr))
            if len(bad):
                at = ", ".join(map(str, bad[0]))
                raise ValueError(f"{name}[{at}] is {arr[tuple(bad[0])]}: not finite")
        if (P < 0).any():
            at = np.argwhere(P < 0)[0]
            raise ValueError(f"P[{', '.join(map(str, at))}] is {P[tuple(at)]}: negative")
        cat = np.zeros((n, m, n), dtype=bool) if catastrophe is None else \
            np.asarray(catastrophe, dtype=bool)
        if cat.shape == (n, m):
            cat = np.repeat(cat[:, :, None], n, axis=2)
        if cat.shape != (n, m, n):
            raise ValueError(
                f"catastrophe must have shape {(n, m, n)} or {(n, m)}, not {cat.shape}")
        term = np.zeros(n, dtype=bool) if terminal is None else np.asarray(terminal, dtype=bool)
        if term.shape != (n,):
            raise ValueError(f"terminal must have shape ({n},), not {term.shape}")

        def features(f: Any, count: int, what: str) -> np.ndarray:
            f = np.eye(count) if f is None else np.asarray(f, dtype=float)
            if f.ndim != 2 or f.shape[0] != count:
                raise ValueError(f"{what} must have shape ({count}, d), not {f.shape}")
            if not np.isfinite(f).all():
                raise ValueError(f"{what} has a non-finite value")
            return f

        xs = features(state_features, n, "state_features")
        ms = features(action_features, m, "action_features")
        if start is None:
            start = 0
        if np.ndim(start) == 0:
            s0 = int(start)
            if not 0 <= s0 < n:
                raise ValueError(f"start state {s0} outside [0, {n})")
            starts = [(s0, 1.0)]
        else:
            p0 = np.asarray(start, dtype=float)
            if p0.shape != (n,) or not np.isfinite(p0).all() or (p0 < 0).any():
                raise ValueError(f"start must be a state id or {n} non-negative probabilities")
            if abs(p0.sum() - 1.0) > 1e-9:
                raise ValueError(f"start probabilities sum to {p0.sum()!r}, not 1")
            starts = [(s, float(p0[s])) for s in range(n) if p0[s] > 0]
        if int(max_steps) < 0:
            raise ValueError(f"max_steps {max_steps} is negative")
        flagged = bool((cat & (P > 0) & ~term[:, None, None]).any())
        lines = ["xsq-mdp 2" if flagged else "xsq-mdp 1", "# built by xsq.Env.from_arrays",
                 f"states {n} {xs.shape[1]}", f"actions {m} {ms.shape[1]}",
                 f"max_steps {int(max_steps)}"]
        lines += [" ".join([f"state {s}"] + [repr(float(v)) for v in xs[s]]) for s in range(n)]
        lines += [" ".join([f"action {a}"] + [repr(float(v)) for v in ms[a]]) for a in range(m)]
        lines += [f"terminal {s}" for s in range(n) if term[s]]
        lines += [f"start {s} {p!r}" for s, p in starts]
        for s in range(n):
            if term[s]:
                continue
            for a in range(m):
                total = P[s, a].sum()
                if abs(total - 1.0) > 1e-9:
                    raise ValueError(f"P[{s}, {a}, :] sums to {total!r}, not 1 (within 1e-9)")
                out = [f"t {s} {a}"]
                for t in np.nonzero(P[s, a] > 0)[0]:
                    flags = int(term[t]) + (2 if flagged and cat[s, a, t] else 0)
                    out.append(f"{float(P[s, a, t])!r} {t} {float(R[s, a, t])!r} {flags}")
                lines.append(" ".join(out))
        return cls.from_mdp("\n".join(lines) + "\n")

    def to_mdp(self) -> str:
        """The environment in the "xsq-mdp 1" format (it must have an exact model)."""
        return _text(lib.xsq_env_write_mdp, self.handle)

    @classmethod
    def from_callbacks(cls, state_features: Any, action_features: Any,
                       reset: Callable[[int], int],
                       step: Callable[[int, int, int], Tuple[int, SupportsFloat, bool]],
                       max_steps: int = 200) -> "Env":
        """A user MDP. state_features (``|S|`` x d_s) and action_features (``|A|`` x d_a) are
        arrays or nested sequences; reset(random) -> state; step(state, action, random) ->
        (next_state, reward, terminated) or (next_state, reward, terminated, catastrophe), the
        fourth flagging a catastrophe (docs/algorithms.md, "Catastrophes"); `random` is a 64-bit
        int from libxsq's stream. An
        exception raised in a callback (KeyboardInterrupt too) is re-raised, as the same object,
        by the call into libxsq that ran it (reset, step, Agent.train, Agent.evaluate)."""
        xs = np.ascontiguousarray(state_features, dtype=np.float64)
        ms = np.ascontiguousarray(action_features, dtype=np.float64)
        if xs.ndim == 1 and xs.size == 0:
            xs = xs.reshape(0, 0)
        if ms.ndim == 1 and ms.size == 0:
            ms = ms.reshape(0, 0)
        if xs.ndim != 2 or ms.ndim != 2:
            raise ValueError("state_features and action_features must be 2-D (rows of features), "
                             "not of shapes %s and %s" % (xs.shape, ms.shape))
        max_steps = integer(max_steps, "max_steps")

        def c_reset(_user: Any, random: int, out_state: Any) -> int:
            try:
                out_state[0] = integer(reset(random), "reset() state")
                return 0
            except BaseException as e:  # noqa: BLE001 - re-raised after the C call returns
                _lib.stash(e)
                return 1

        def c_step(_user: Any, state: int, action: int, random: int, out_next: Any,
                   out_reward: Any, out_terminated: Any, out_catastrophe: Any) -> int:
            try:
                result = step(state, action, random)
                if len(result) == 4:
                    nxt, reward, terminated, catastrophe = result
                else:
                    (nxt, reward, terminated), catastrophe = result, False
                out_next[0] = integer(nxt, "step() next_state")
                out_reward[0] = float(reward)
                out_terminated[0] = 1 if terminated else 0
                out_catastrophe[0] = 1 if catastrophe else 0
                return 0
            except BaseException as e:  # noqa: BLE001
                _lib.stash(e)
                return 1

        r, s = _lib.RESET_FN(c_reset), _lib.STEP_FLAGS_FN(c_step)
        h = c_void_p()
        check(lib.xsq_env_create_callbacks_flags(
            integer(xs.shape[0], "number of states"), integer(ms.shape[0], "number of actions"),
            xs.ctypes.data_as(_DOUBLE_P), xs.shape[1], ms.ctypes.data_as(_DOUBLE_P), ms.shape[1],
            max_steps, r, s, None, byref(h)), value=True)
        return cls(h.value, keepalive=(r, s))

    def _int(self, fn: Callable[..., int]) -> int:
        v = c_int32()
        check(fn(self.handle, byref(v)))
        return v.value

    @property
    def num_states(self) -> int:
        """The number of states (observation_space.n)."""
        return self._int(lib.xsq_env_num_states)

    @property
    def num_actions(self) -> int:
        """The number of actions (action_space.n)."""
        return self._int(lib.xsq_env_num_actions)

    @property
    def max_steps(self) -> int:
        """The step count at which an episode is truncated (0: never)."""
        return self._int(lib.xsq_env_max_steps)

    @property
    def failure_return(self) -> Optional[float]:
        """The return of an episode that never succeeds: a run whose first stable maximum is at
        or below it failed (docs/protocol.md). -200 in the grid world, -max_steps in cliffwalking
        and taxi, 0 in frozenlake; None without an exact model (callbacks) or truncation."""
        has, value = c_int32(), c_double()
        check(lib.xsq_env_failure_return(self.handle, byref(has), byref(value)))
        return value.value if has.value else None

    @property
    def observation_space(self) -> Any:
        """Discrete(num_states): gymnasium.spaces.Discrete when Gymnasium is importable, else
        xsq.spaces.FallbackDiscrete (n, sample(), contains(), seed())."""
        return self._get_spaces()[0]

    @property
    def action_space(self) -> Any:
        """Discrete(num_actions), as observation_space."""
        return self._get_spaces()[1]

    def _get_spaces(self) -> Tuple[Any, Any]:
        if self._spaces is None:
            self._spaces = (Discrete(self.num_states), Discrete(self.num_actions))
        return self._spaces

    @property
    def np_random(self) -> np.random.Generator:
        """A numpy.random.Generator seeded by reset(seed=...) (from the OS until then). libxsq's
        own dynamics use the environment's stream, seeded by the same seed."""
        if self._np_random is None:
            self._np_random = np.random.default_rng()
        return self._np_random

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        self._np_random = value

    @property
    def unwrapped(self) -> "Env":
        """The environment itself (no wrappers), as in Gymnasium."""
        return self

    def state_features(self) -> np.ndarray:
        """The state features, a (num_states, state_dim) float64 array."""
        d = self._int(lib.xsq_env_state_dim)
        return _doubles(lib.xsq_env_state_features, self.handle, (self.num_states, d))

    def action_features(self) -> np.ndarray:
        """The action features, a (num_actions, action_dim) float64 array."""
        d = self._int(lib.xsq_env_action_dim)
        return _doubles(lib.xsq_env_action_features, self.handle, (self.num_actions, d))

    def state_id(self, row: int, col: int) -> int:
        """Grid worlds: the state of fine cell (row, col), -1 for an obstacle or cliff cell."""
        v = c_int32()
        check(lib.xsq_env_state_id(self.handle, integer(row, "row"), integer(col, "col"),
                                   byref(v)))
        return v.value

    def coords(self, state: int) -> Tuple[int, int]:
        """Grid worlds: the fine cell (row, col) of `state`."""
        r, c = c_int32(), c_int32()
        check(lib.xsq_env_state_coords(self.handle, integer(state, "state"), byref(r), byref(c)))
        return r.value, c.value

    def solve(self, gamma: float = 0.99) -> Tuple[np.ndarray, float]:
        """Value iteration on the exact model: (Q*, a (num_states, num_actions) float64 array,
        the expected return of one episode of at most max_steps steps under Q*'s greedy policy).
        gamma is in [0, 1]; gamma = 1 (undiscounted) needs a proper problem: no action a policy
        can repeat for ever without ending the episode may pay a positive reward, and from a
        state where no policy can end the episode every reward must be 0; otherwise
        XsqValueError names the state, action and reward. Every built-in environment with a
        model is proper (CliffWalking -13, Taxi 7.93, the grid world's scenarios 94, 88, 81).
        For the best return within a step limit (the runner's optimum), see optimum()."""
        q = np.zeros((self.num_states, self.num_actions), dtype=np.float64)
        ret = c_double()
        check(lib.xsq_env_solve(self.handle, gamma, q.ctypes.data_as(_DOUBLE_P), q.size,
                                byref(ret)), value=True)
        return q, ret.value

    def optimum(self, horizon: Optional[int] = None) -> float:
        """The optimal expected undiscounted return within `horizon` steps from the start
        distribution (finite-horizon value iteration, the best policy allowed to depend on the
        steps left): the runner's "optimum" row. horizon defaults to max_steps (ValueError when
        the environment never truncates: give one); FrozenLake 4x4 gives 0.7442 (100 steps) and
        8x8 0.9132 (200 steps). A negative horizon or an environment without a model raises
        XsqValueError naming what is wrong."""
        if horizon is None:
            horizon = self.max_steps
            if horizon == 0:
                raise ValueError("optimum: the environment never truncates (max_steps 0): give a "
                                 "horizon")
        h = integer(horizon, "horizon")
        v = c_double()
        check(lib.xsq_env_finite_horizon_value(self.handle, h, byref(v)), value=True)
        return v.value

    @property
    def has_model(self) -> bool:
        """Whether the environment has an exact model (model(), solve(), optimum())."""
        return self._int(lib.xsq_env_has_model) != 0

    def outcomes(self, state: int, action: int) -> List[Tuple[float, int, float, bool]]:
        """The model's outcomes of `action` in `state`, in its order, as Gymnasium's P[s][a]
        lists them: [(probability, next_state, reward, terminated), ...]. An id out of range is
        XsqIndexError naming it, an environment without a model XsqValueError."""
        s, a = integer(state, "state"), integer(action, "action")
        n = c_size_t()
        check(lib.xsq_env_outcomes(self.handle, s, a, None, None, None, None, 0, byref(n)))
        k = n.value
        nx, pt = (c_int32 * k)(), (c_int32 * k)()
        pp, pr = (c_double * k)(), (c_double * k)()
        check(lib.xsq_env_outcomes(self.handle, s, a, nx, pp, pr, pt, k, byref(n)))
        return [(pp[i], nx[i], pr[i], pt[i] != 0) for i in range(k)]

    def start_distribution(self) -> Dict[int, float]:
        """The start distribution of the exact model: {state: probability} (XsqValueError
        without a model)."""
        n = c_size_t()
        check(lib.xsq_env_start_distribution(self.handle, None, None, 0, byref(n)), value=True)
        st, sp = (c_int32 * n.value)(), (c_double * n.value)()
        check(lib.xsq_env_start_distribution(self.handle, st, sp, n.value, byref(n)))
        out: Dict[int, float] = {}
        for i in range(n.value):
            out[st[i]] = out.get(st[i], 0.0) + sp[i]
        return out

    def model(self, sparse: bool = False,
              max_entries: int = MODEL_MAX_ENTRIES) -> Union[Model, SparseModel]:
        """The exact model as NumPy arrays: a Model (dense P, R, terminates of shape
        (S, A, S), terminal (S,) bool, start (S,) float64), or with sparse=True a SparseModel (the
        flat list of outcomes). Dense arrays above max_entries = S * A * S entries (default
        MODEL_MAX_ENTRIES, 2**24) raise MemoryError naming the size and the way out
        (sparse=True). An environment without a model raises XsqValueError. Env.from_arrays(m.P,
        m.R, terminal=m.terminal, start=m.start, max_steps=env.max_steps) rebuilds the same
        dynamics."""
        h = self.handle
        has = c_int32()
        check(lib.xsq_env_has_model(h, byref(has)))
        if not has.value:  # the C error: "env has no exact model (...)"
            check(lib.xsq_env_start_distribution(h, None, None, 0, None), value=True)
        ns, na = self.num_states, self.num_actions
        if not sparse and ns * na * ns > max_entries:
            raise MemoryError("Env.model: dense arrays of %d x %d x %d = %d entries exceed "
                              "max_entries = %d; use model(sparse=True) or a larger max_entries"
                              % (ns, na, ns, ns * na * ns, max_entries))
        terminal = np.zeros(ns, dtype=bool)
        t = c_int32()
        for s in range(ns):
            check(lib.xsq_env_is_terminal(h, s, byref(t)))
            terminal[s] = t.value != 0
        n = c_size_t()
        check(lib.xsq_env_start_distribution(h, None, None, 0, byref(n)))
        st, sp = np.zeros(n.value, dtype=np.int32), np.zeros(n.value, dtype=np.float64)
        check(lib.xsq_env_start_distribution(h, st.ctypes.data_as(POINTER(c_int32)),
                                             sp.ctypes.data_as(_DOUBLE_P), n.value, byref(n)))
        start = np.zeros(ns, dtype=np.float64)
        np.add.at(start, st, sp)
        cap = 16
        nx, pt = (c_int32 * cap)(), (c_int32 * cap)()
        pp, pr = (c_double * cap)(), (c_double * cap)()
        rows: List[Tuple[int, int, int, float, float, int]] = []
        for s in range(ns):
            for a in range(na):
                st_ = lib.xsq_env_outcomes(h, s, a, nx, pp, pr, pt, cap, byref(n))
                if st_ == 8:  # XSQ_ERR_BUFFER_TOO_SMALL: n holds the count
                    cap = max(2 * cap, n.value)
                    nx, pt = (c_int32 * cap)(), (c_int32 * cap)()
                    pp, pr = (c_double * cap)(), (c_double * cap)()
                    st_ = lib.xsq_env_outcomes(h, s, a, nx, pp, pr, pt, cap, byref(n))
                check(st_)
                rows.extend((s, a, nx[i], pp[i], pr[i], pt[i]) for i in range(n.value))
        flat = np.array(rows, dtype=np.float64).reshape(len(rows), 6)
        sa, aa, ta = (flat[:, i].astype(np.int32) for i in range(3))
        prob, rew, term = flat[:, 3].copy(), flat[:, 4].copy(), flat[:, 5] != 0
        if sparse:
            return SparseModel(sa, aa, ta, prob, rew, term, terminal, start)
        P = np.zeros((ns, na, ns), dtype=np.float64)
        PR = np.zeros((ns, na, ns), dtype=np.float64)
        PT = np.zeros((ns, na, ns), dtype=np.float64)
        np.add.at(P, (sa, aa, ta), prob)
        np.add.at(PR, (sa, aa, ta), prob * rew)
        np.add.at(PT, (sa, aa, ta), prob * term)
        nz = P > 0
        R, T = np.zeros_like(P), np.zeros_like(P)
        R[nz], T[nz] = PR[nz] / P[nz], PT[nz] / P[nz]
        return Model(P, R, T, terminal, start)

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[int, Dict[str, Any]]:
        """Starts an episode: (first state, info). `seed` (0 <= seed < 2**64) reseeds the
        environment's stream and np_random first; `options` is accepted and unused (no option
        applies yet)."""
        if seed is not None:
            seed = integer(seed, "seed", UINT64)
            check(lib.xsq_env_seed(self.handle, seed))
            self._np_random = np.random.default_rng(seed)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError("options must be a dict or None, not %s" % type(options).__name__)
        if self._keepalive is None:
            st = _env_reset(self._vp, self._ps)
        else:  # Python callbacks run
            st = _interruptible(_env_reset, self._vp, self._ps)
        if st:
            self._raise(st)
        self._state = self._s.value
        return self._state, {}

    def step(self, action: int) -> Tuple[int, float, bool, bool, Dict[str, Any]]:
        """One step of the running episode: (state, reward, terminated, truncated, info). info is
        {"catastrophe": True} when the step was a catastrophe of the environment
        (docs/algorithms.md, "Catastrophes"), else {}."""
        if action.__class__ is not int or action >> 31:  # fast test: an int in [0, 2**31)
            action = integer(action, "action")
        if self._keepalive is None:
            st = _env_step(self._vp, action, self._ps, self._pr, self._pterm, self._ptrunc,
                           self._pcat)
        else:  # Python callbacks run
            st = _interruptible(_env_step, self._vp, action, self._ps, self._pr, self._pterm,
                                self._ptrunc, self._pcat)
        if st:
            self._raise(st)
        s = self._state = self._s.value
        return (s, self._r.value, self._term.value != 0, self._trunc.value != 0,
                {"catastrophe": True} if self._cat.value else {})

    def similarity_structure(self, similarity: "Similarity", threshold: float,
                             gamma: float = 0.99) -> Dict[str, Any]:
        """The similarity structure (docs/similarity.md, "Similarity structure") under
        `similarity` at `threshold`, with Q* at `gamma`: a dict of threshold, value_range, pairs,
        similar_pairs, value_gap (None without similar pairs), similar_states, action_agreement
        (None without similar states), mean_neighbours, min_neighbours, max_neighbours and
        isolated_pairs. Needs an exact model."""
        out = _lib.SimilarityStructure()
        check(lib.xsq_env_similarity_structure(self.handle, similarity.handle, float(threshold),
                                               float(gamma), byref(out)))
        d = {name: getattr(out, name) for name, _ in out._fields_}
        d["value_gap"] = out.value_gap if out.has_value_gap else None
        d["action_agreement"] = out.action_agreement if out.has_action_agreement else None
        del d["has_value_gap"], d["has_action_agreement"]
        return d

    def layout(self, state: Optional[int] = None) -> str:
        """The 2-D layout as text, one line per row (grid worlds, cliffwalking, frozenlake, taxi;
        "" for an environment without one), with `state`'s cell shown as '@' (taxi: and a last
        line naming the passenger's place and the destination, e.g. "passenger at Y,
        destination R")."""
        s = -1 if state is None else integer(state, "state")
        return _text(lib.xsq_env_layout, self.handle, s)

    def render(self) -> Optional[str]:
        """The "ansi" rendering: layout(state) of the current state, its cell shown as '@' (taxi:
        the taxi, and a line naming the passenger's place and the destination; before reset, the
        bare layout); for an environment without a layout, "state <id>" on one line."""
        text = self.layout(self._state)
        if text:
            return text
        return "state %s\n" % ("-" if self._state is None else self._state)

    def __repr__(self) -> str:
        if self._hv is None:
            return "<xsq.Env (closed)>"
        return "<xsq.Env %d states, %d actions>" % (self.num_states, self.num_actions)


class Registry(_Handle):
    """A similarity plugin registry. Registry() is empty (load()/scan() fill it);
    Registry.default() is the process-wide one agents use, scanned on first use."""

    @staticmethod
    def _destroy(handle: int) -> None:
        lib.xsq_registry_destroy(handle)

    def __init__(self, _handle: Optional[int] = None) -> None:
        if _handle is None:
            h = c_void_p()
            check(lib.xsq_registry_create(byref(h)))
            _handle = h.value
        super().__init__(_handle)

    @classmethod
    def default(cls) -> "Registry":
        """The process-wide registry (XSQ_PLUGIN_PATH, else the shipped plugins)."""
        h = c_void_p()
        check(lib.xsq_registry_default(byref(h)))
        return cls(h.value)  # destroy is a no-op on the process-wide registry

    def load(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Loads one plugin file (OSError naming the path and the reason on refusal)."""
        check(lib.xsq_registry_load(self.handle, encode(os.fspath(path), "Registry.load: path")))

    def scan(self, folder: Optional[Union[str, "os.PathLike[str]"]] = None) -> int:
        """Loads every plugin of `folder` (default: the search path); returns how many loaded."""
        n = c_int32()
        if folder is None:
            check(lib.xsq_registry_scan(self.handle, byref(n)))
        else:
            f = encode(os.fspath(folder), "Registry.scan: folder")
            check(lib.xsq_registry_scan_folder(self.handle, f, byref(n)))
        return n.value

    @staticmethod
    def search_path() -> List[str]:
        """The folders a scan searches, in order."""
        return [p for p in _text(lib.xsq_registry_search_path).split(":") if p]

    def loaded(self) -> List[Tuple[str, str, str, str]]:
        """[(name, description, version, path), ...] in load order."""
        n = c_int32()
        check(lib.xsq_registry_num_loaded(self.handle, byref(n)))
        out = []
        for i in range(n.value):
            f = [c_char_p() for _ in range(4)]
            check(lib.xsq_registry_loaded(self.handle, i, *[byref(x) for x in f]))
            name, desc, ver, path = ((x.value or b"").decode() for x in f)
            out.append((name, desc, ver, path))
        return out

    def refused(self) -> List[Tuple[str, int, str]]:
        """[(path, status, message), ...] in the order met."""
        n = c_int32()
        check(lib.xsq_registry_num_refused(self.handle, byref(n)))
        out = []
        for i in range(n.value):
            path, status, message = c_char_p(), ctypes.c_int(), c_char_p()
            check(lib.xsq_registry_refused(self.handle, i, byref(path), byref(status),
                                           byref(message)))
            out.append((path.value.decode(), status.value, message.value.decode()))
        return out

    def similarity(self, name: str, params: str = "") -> "Similarity":
        """An instance of the similarity `name` with its parameter text."""
        return Similarity(self, name, params)


_Pairish = Tuple[Any, Any]


class Similarity(_Handle):
    """A similarity instance: f(p, batch) for pairs given as (state_features, action_features)
    (sequences or arrays); returns a float64 array of len(batch)."""

    _destroy = lib.xsq_similarity_destroy

    def __init__(self, registry: Registry, name: str, params: str = "") -> None:
        h = c_void_p()
        check(lib.xsq_similarity_create(registry.handle, encode(name, "Similarity: name"),
                                        encode(params, "Similarity: params"), byref(h)))
        super().__init__(h.value)
        self.name = name

    @staticmethod
    def _pair(pair: _Pairish, keep: List[Any]) -> "_lib.Pair":
        xs = np.ascontiguousarray(pair[0], dtype=np.float64).ravel()
        ms = np.ascontiguousarray(pair[1], dtype=np.float64).ravel()
        keep.append((xs, ms))
        return _lib.Pair(xs.ctypes.data_as(_DOUBLE_P), xs.size, ms.ctypes.data_as(_DOUBLE_P),
                         ms.size)

    def __call__(self, p: _Pairish, batch: Sequence[_Pairish]) -> np.ndarray:
        keep: List[Any] = []
        pp = self._pair(p, keep)
        arr = (_lib.Pair * len(batch))(*[self._pair(q, keep) for q in batch])
        out = np.zeros(len(batch), dtype=np.float64)
        check(lib.xsq_similarity_evaluate(self.handle, byref(pp), arr, len(batch),
                                          out.ctypes.data_as(_DOUBLE_P)))
        return out

    def radius(self, delta: float) -> Optional[float]:
        """R(delta), or None when the function declares no radius bound."""
        has, r = c_int32(), c_double()
        check(lib.xsq_similarity_radius(self.handle, delta, byref(has), byref(r)), value=True)
        return r.value if has.value else None

    def jaccard_bound(self, delta: float) -> Optional[float]:
        """J(delta): f(p, q) >= delta implies that the Jaccard index of the states' sets of
        non-zero features is at least J(delta) (lowered by 1e-9); None when the function declares
        no such bound (jaccard with parts=state declares J(delta) = delta)."""
        has, j = c_int32(), c_double()
        check(lib.xsq_similarity_jaccard_bound(self.handle, delta, byref(has), byref(j)),
              value=True)
        return j.value if has.value else None

    def check(self, env: Env, samples: int = 1000, seed: int = 0) -> None:
        """The contract check on an environment's features; raises XsqValueError on a violation."""
        check(lib.xsq_similarity_check_env(self.handle, env.handle, integer(samples, "samples"),
                                           integer(seed, "seed", UINT64)), value=True)

    @classmethod
    def from_function(cls, f, radius=None, name=None):
        """A similarity computed by the Python function f, used like a plugin's (evaluate, radius,
        check, and Agent(..., similarity=...)). f(p, batch) gets the query pair p = (x, m), two 1-D
        float arrays (state and action features), and the batch = (X, M), arrays of shape (n, d_s)
        and (n, d_a) whose rows are the n candidate pairs; it returns n similarities (a sequence or
        array of shape (n,)), each finite and in [0, 1]. radius(delta), optional, returns a bound R
        with f(p, q) >= delta implying ||x(s) - x(u)|| <= R, or None for no bound (it is asked once,
        at creation, for delta 0.5). An exception raised in f or radius propagates, as itself, from
        the libxsq call that ran it; a result of the wrong shape raises ValueError; a NaN or a value
        outside [0, 1] raises XsqValueError naming the function and the pair. `name` (default
        f.__name__) names it in messages."""
        if not callable(f):
            raise TypeError("f must be callable, not %s" % type(f).__name__)
        if radius is not None and not callable(radius):
            raise TypeError("radius must be callable or None, not %s" % type(radius).__name__)
        if name is None:
            name = str(getattr(f, "__name__", "callback"))[:64]
        key = next(_callback_keys)
        _callback_similarities[key] = (f, radius, name)
        h = c_void_p()
        # From here on libxsq owns the entry: it calls _sim_destroy (which removes it) exactly
        # once, when the instance is freed or at once if the creation fails.
        radius_fn = _SIM_RADIUS if radius is not None else _lib.SIM_RADIUS_FN()  # NULL: no bound
        check(lib.xsq_similarity_create_callback(encode(name, "Similarity.from_function: name"),
                                                 _SIM_EVALUATE, radius_fn, key, _SIM_DESTROY,
                                                 byref(h)))
        self = cls.__new__(cls)
        _Handle.__init__(self, h.value)
        self.name = name
        return self


# The fast paths call these directly: no argtypes (_lib.raw), one attribute lookup less.
_act, _act_greedy = _lib.raw.xsq_agent_act, _lib.raw.xsq_agent_act_greedy
_update, _update_next = _lib.raw.xsq_agent_update, _lib.raw.xsq_agent_update_next
_q_value = lib.xsq_agent_get_q_value

# Training in C polls for Ctrl-C every this many steps (one Python call each, ~1 us).
PROGRESS_EVERY = 1024


def _env_shape(env: Any) -> Optional[Tuple[int, int]]:
    """(states, actions) of an environment that states them: num_states and num_actions (an
    xsq.Env, xsq.wrappers.Discretize), else Gymnasium's Discrete spaces (observation_space.n,
    action_space.n); None when it states neither (its observations are checked step by step)."""
    for states, actions in ((getattr(env, "num_states", None), getattr(env, "num_actions", None)),
                            (getattr(getattr(env, "observation_space", None), "n", None),
                             getattr(getattr(env, "action_space", None), "n", None))):
        try:
            if states is not None and actions is not None:
                return int(states), int(actions)
        except (TypeError, ValueError):
            pass
    return None


def _failure_return(env: Any) -> Optional[float]:
    """The failure_return an environment states (itself, its unwrapped, or their xsq_env), or
    None."""
    for e in (env, getattr(env, "unwrapped", None)):
        for holder in (e, getattr(e, "xsq_env", None)):
            try:
                v = getattr(holder, "failure_return", None)
            except Exception:  # noqa: BLE001 - a closed handle, a wrapper refusing the attribute
                v = None
            if isinstance(v, numbers.Real):
                return float(v)
    return None


def _curve(points: List[Tuple[int, float]]) -> np.ndarray:
    return np.array(points, dtype=np.float64).reshape(len(points), 2)


# Similarities from Python functions (Similarity.from_function): the functions by key (the user
# pointer libxsq passes back), and one ctypes thunk of each kind for all of them, alive as long as
# the module, so that no thunk is freed while libxsq may call it.
_callback_similarities = {}
_callback_keys = itertools.count(1)
_PAIR_AS_WORDS = ctypes.sizeof(_lib.Pair) == 4 * 8 and ctypes.sizeof(c_size_t) == 8


def _callback_failed(exc, status):
    _lib.set_pending_exception(exc)
    lib.xsq_similarity_set_callback_error(
        ("%s: %s" % (type(exc).__name__, exc)).encode("utf-8", "replace"))
    return status


def _gather(np, addresses, d):
    """The rows of d doubles at the given addresses, as an (n, d) array (copied)."""
    n = len(addresses)
    if d == 0:
        return np.empty((n, 0))
    base = int(addresses.min())
    offsets = addresses - np.uint64(base)
    if not (offsets % 8).any():  # one view over the span, one gather
        words = offsets // 8
        mem = np.ctypeslib.as_array(ctypes.cast(base, ctypes.POINTER(c_double)),
                                    shape=(int(words.max()) + d,))
        return mem[words.astype(np.intp)[:, None] + np.arange(d)]
    return np.array([np.ctypeslib.as_array(ctypes.cast(int(a), ctypes.POINTER(c_double)),
                                           shape=(d,)) for a in addresses])


def _pair_arrays(p, batch, n):
    """(x, m) of the query pair and (X, M) of the batch, as NumPy arrays (copies)."""
    import numpy as np

    q = p.contents
    ds, da = q.state_len, q.action_len
    x = np.ctypeslib.as_array(q.state, shape=(ds,)).copy() if ds else np.empty(0)
    m = np.ctypeslib.as_array(q.action, shape=(da,)).copy() if da else np.empty(0)
    if _PAIR_AS_WORDS:
        words = np.ctypeslib.as_array(ctypes.cast(batch, ctypes.POINTER(ctypes.c_uint64)),
                                      shape=(n, 4))
        states, slen, actions, alen = words.T
    else:
        rows = [batch[i] for i in range(n)]
        states = np.array([ctypes.cast(r.state, c_void_p).value or 0 for r in rows], np.uint64)
        actions = np.array([ctypes.cast(r.action, c_void_p).value or 0 for r in rows], np.uint64)
        slen = np.array([r.state_len for r in rows])
        alen = np.array([r.action_len for r in rows])
    if (slen != ds).any() or (alen != da).any():
        i = int(np.argmax((slen != ds) | (alen != da)))
        raise ValueError("batch pair %d has %d state and %d action features, the query pair %d and "
                         "%d" % (i, slen[i], alen[i], ds, da))
    return (x, m), (_gather(np, states, ds), _gather(np, actions, da))


def _sim_evaluate(user, p, batch, n, out):
    try:
        import numpy as np

        f, _, name = _callback_similarities[user]
        pair, rows = _pair_arrays(p, batch, n)
        values = np.asarray(f(pair, rows), dtype=float)
        if values.shape != (n,):
            raise ValueError("similarity function '%s' returned an array of shape %s for a batch "
                             "of %d pairs; expected shape (%d,)" % (name, values.shape, n, n))
        np.ctypeslib.as_array(out, shape=(n,))[:] = values
        return 0
    except BaseException as e:  # noqa: BLE001 - re-raised by check() after the libxsq call
        return _callback_failed(e, 1)


def _sim_radius(user, delta, out_radius):
    try:
        _, radius, _ = _callback_similarities[user]
        r = radius(delta)
        if r is None:
            return 0
        out_radius[0] = float(r)
        return 1
    except BaseException as e:  # noqa: BLE001 - re-raised by check() after the libxsq call
        return _callback_failed(e, -1)


def _sim_destroy(user):
    _callback_similarities.pop(user, None)


_SIM_EVALUATE = _lib.SIM_EVALUATE_FN(_sim_evaluate)
_SIM_RADIUS = _lib.SIM_RADIUS_FN(_sim_radius)
_SIM_DESTROY = _lib.USER_DESTROY_FN(_sim_destroy)


def _features_env(env: Any) -> Any:
    """`env` itself when it is an xsq.Env, else its `xsq_env` attribute when that is one (an
    environment that carries its features in an xsq.Env, e.g. xsq.wrappers.Discretize or
    xsq.gym.XsqEnv), looked up on `env` and then on `env.unwrapped` (Gymnasium's wrappers do not
    forward attributes), else `env` unchanged (for the caller's TypeError)."""
    if isinstance(env, Env):
        return env
    for e in (env, getattr(env, "unwrapped", None)):
        features = getattr(e, "xsq_env", None)
        if isinstance(features, Env):
            return features
    return env


class Evaluation(float):
    """The result of Agent.evaluate on an environment with Gymnasium's API: a float (the mean
    return, so it compares and prints as one) with the episodes' details. `mean` and `sd` (the
    sample standard deviation, ddof=1; 0.0 for one episode) of the returns; `returns` (float64),
    `lengths` (int64), `terminated` and `succeeded` (bool), one entry per episode; and
    `success_rate`, the fraction that succeeded (see Agent.evaluate for the rule)."""

    mean: float
    sd: float
    returns: np.ndarray
    lengths: np.ndarray
    terminated: np.ndarray
    succeeded: np.ndarray
    success_rate: float

    def __new__(cls, returns: Sequence[float], lengths: Sequence[int], terminated: Sequence[bool],
                succeeded: Sequence[bool]) -> "Evaluation":
        r = np.asarray(returns, dtype=np.float64)
        total = 0.0
        for v in returns:  # in episode order, as libxsq's own evaluation sums them
            total += float(v)
        self = super().__new__(cls, total / len(r))
        self.mean = float(self)
        self.sd = float(r.std(ddof=1)) if len(r) > 1 else 0.0
        self.returns = r
        self.lengths = np.asarray(lengths, dtype=np.int64)
        self.terminated = np.asarray(terminated, dtype=bool)
        self.succeeded = np.asarray(succeeded, dtype=bool)
        self.success_rate = float(self.succeeded.mean())
        return self

    def __repr__(self) -> str:
        return ("Evaluation(mean=%r, sd=%r, episodes=%d, mean_length=%r, success_rate=%r)"
                % (self.mean, self.sd, len(self.returns), float(self.lengths.mean()),
                   self.success_rate))


class CsvLogger:
    """A training-curve logger for on_eval (Agent.train, train_resume, learn): each evaluation
    appends a row "step,mean_return" to the CSV file at `path` (a header first when the file is
    new or empty) and flushes it, so the curve can be followed while training runs. Returns
    None, so it never stops training; `then` (optional) is another on_eval called after the row
    is written, whose result is returned (True stops). Use as a context manager or call close().
    `append=False` replaces an existing file."""

    def __init__(self, path: Union[str, "os.PathLike[str]"], append: bool = True,
                 then: Optional[Callable[[int, float], Any]] = None) -> None:
        self.path = os.fspath(path)
        self.then = then
        self._file = open(self.path, "a" if append else "w", encoding="utf-8", newline="")
        if self._file.tell() == 0:
            self._file.write("step,mean_return\n")
            self._file.flush()

    def __call__(self, step: int, mean: float) -> Any:
        if self._file.closed:
            raise ValueError("CsvLogger: %s is closed" % self.path)
        self._file.write("%d,%r\n" % (int(step), float(mean)))
        self._file.flush()
        return self.then(step, mean) if self.then is not None else None

    def close(self) -> None:
        """Closes the file (safe to call twice)."""
        self._file.close()

    def __enter__(self) -> "CsvLogger":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _Progress:
    """A tqdm bar over `total` steps when `enabled` and tqdm is importable, else nothing."""

    def __init__(self, enabled: Any, total: int, desc: str) -> None:
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm  # type: ignore[import-untyped]
            except ImportError:
                return
            self.bar = tqdm(total=total, desc=desc, unit="step" if desc == "learn" else "episode",
                            leave=False, **(enabled if isinstance(enabled, dict) else {}))

    def update(self, n: int = 1) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Agent(_Handle):
    """An agent by algorithm name ("q", "qlsmooth_obs", "qlsmooth_act", "qs", "xsq") for an
    environment, with a Config or dict; `registry` resolves the `similarity` key (default: the
    process-wide registry), or `similarity` (a Similarity, e.g. Similarity.from_function) is the
    function itself (the config then leaves `similarity` and `similarity.params` unset).

    The environment is an xsq.Env, or any object with an `xsq_env` attribute holding one with
    the same state and action sets and the features (xsq.wrappers.Discretize has one): the agent
    reads the features from it and keeps no reference to it."""

    _destroy = lib.xsq_agent_destroy

    def __init__(self, algorithm: str, env: Any, config: ConfigLike = None,
                 registry: Optional[Registry] = None,
                 similarity: Optional["Similarity"] = None) -> None:
        cfg = _as_config(config)
        env = _features_env(env)
        if not isinstance(env, Env):
            raise TypeError("Agent needs an xsq.Env (for the features the similarity reads); "
                            "to learn on another environment, create the agent on an xsq.Env "
                            "with the same state and action sets (e.g. Env.from_arrays or "
                            "Env.from_callbacks) and call learn()")
        alg = encode(algorithm, "Agent: algorithm")
        h = c_void_p()
        if similarity is not None:
            if registry is not None:
                raise ValueError("give a registry or a similarity, not both")
            st = lib.xsq_agent_create_with_similarity(alg, env.handle,
                                                      _cfg_handle(cfg), similarity.handle,
                                                      byref(h))
        elif registry is None:
            st = lib.xsq_agent_create(alg, env.handle, _cfg_handle(cfg), byref(h))
        else:
            st = lib.xsq_agent_create_with_registry(alg, env.handle,
                                                    _cfg_handle(cfg), registry.handle, byref(h))
        check(st, value=True)
        self._adopt(h.value, algorithm)

    def _adopt(self, handle: int, algorithm: str) -> None:
        """Takes ownership of an agent handle of libxsq (created or loaded)."""
        super().__init__(handle)
        self.algorithm = algorithm
        self._a = c_int32()
        self._pa = ctypes.pointer(self._a)
        n = c_int32()
        check(lib.xsq_agent_needs_next_action(self.handle, byref(n)))
        self.needs_next_action = bool(n.value)  # on-policy: update() wants next_action
        check(lib.xsq_agent_num_states(self.handle, byref(n)))
        self.num_states = n.value
        check(lib.xsq_agent_num_actions(self.handle, byref(n)))
        self.num_actions = n.value

    def act(self, state: int, greedy: bool = False) -> int:
        """An epsilon-greedy action in `state` (greedy=True: a greedy one), ties broken at random
        from the agent's stream."""
        if state.__class__ is not int or state >> 31:  # fast test: an int in [0, 2**31)
            state = integer(state, "state")
        st = (_act_greedy if greedy else _act)(self._vp, state, self._pa)
        if st:
            self._raise(st)
        return self._a.value

    def update(self, state: int, action: int, reward: SupportsFloat, next_state: int,
               terminated: bool, next_action: Optional[int] = None,
               next_greedy: bool = False) -> None:
        """One learning step on (state, action, reward, next_state, terminated); a truncation is
        not a termination. `next_action` (the action chosen in next_state, and whether it was the
        greedy one) is for on-policy algorithms (needs_next_action); off-policy ones ignore it."""
        # Fast test: three ints in [0, 2**31); anything else is converted and checked.
        if not (state.__class__ is action.__class__ is next_state.__class__ is int and
                not (state | action | next_state) >> 31):
            state, action = integer(state, "state"), integer(action, "action")
            next_state = integer(next_state, "next_state")
        try:
            r = c_double(reward)
        except TypeError:
            raise TypeError("reward must be a number, not %s" % type(reward).__name__) from None
        if next_action is None:
            st = _update(self._vp, state, action, r, next_state, 1 if terminated else 0)
        else:
            st = _update_next(self._vp, state, action, r, next_state, 1 if terminated else 0,
                              integer(next_action, "next_action"), 1 if next_greedy else 0)
        if st:
            self._raise(st)

    def seed(self, seed: int) -> None:
        """Seeds the agent's own stream (act's exploration and tie-breaks), 0 <= seed < 2**64."""
        check(lib.xsq_agent_seed(self.handle, integer(seed, "seed", UINT64)))

    @property
    def steps(self) -> int:
        """Learning steps taken."""
        v = c_int64()
        check(lib.xsq_agent_steps(self.handle, byref(v)))
        return v.value

    @property
    def train_catastrophes(self) -> int:
        """The catastrophes among the learning steps of the last training run (train and the
        train_resume calls since; 0 before any; a loaded checkpoint's run counts from 0)."""
        v = c_int64()
        check(lib.xsq_agent_train_catastrophes(self.handle, byref(v)))
        return v.value

    @property
    def epsilon(self) -> float:
        """Epsilon at the current step count."""
        v = c_double()
        check(lib.xsq_agent_epsilon(self.handle, byref(v)))
        return v.value

    def q(self) -> np.ndarray:
        """A copy of the Q-table, a (num_states, num_actions) float64 array."""
        return _doubles(lib.xsq_agent_get_q, self.handle, (self.num_states, self.num_actions))

    def q_value(self, state: int, action: int) -> float:
        """Q(state, action)."""
        v = c_double()
        check(_q_value(self.handle, integer(state, "state"), integer(action, "action"), byref(v)))
        return v.value

    def set_q(self, values: Any) -> None:
        """Replaces the Q-table with `values`: a (num_states, num_actions) array (or nested
        sequences, or a flat array of num_states * num_actions), finite floats."""
        q = np.ascontiguousarray(values, dtype=np.float64)
        if q.shape not in ((self.num_states, self.num_actions),
                           (self.num_states * self.num_actions,)):
            raise ValueError("set_q needs shape (%d, %d), not %s"
                             % (self.num_states, self.num_actions, q.shape))
        check(lib.xsq_agent_set_q(self.handle, q.ctypes.data_as(_DOUBLE_P), q.size), value=True)

    def train(self, env: Env, steps: int = 80000, eval_every: int = 500, eval_episodes: int = 21,
              seed: int = 0, eval_at_start: bool = True,
              on_eval: Optional[Callable[[int, float], Any]] = None) -> np.ndarray:
        """The in-library loop (docs/protocol.md) on an xsq.Env; returns the learning curve, an
        (n, 2) float64 array of rows (step, mean greedy test return). on_eval(step, mean)
        returning True stops training; an exception it raises stops training and is re-raised.
        Ctrl-C stops within a few milliseconds with KeyboardInterrupt; the agent keeps what it
        learned and stays usable."""
        opts = Config({"train.steps": integer(steps, "steps", INT64),
                       "train.eval_every": integer(eval_every, "eval_every", INT64),
                       "train.eval_episodes": integer(eval_episodes, "eval_episodes", INT64),
                       "train.seed": integer(seed, "seed", UINT64),
                       "train.eval_at_start": bool(eval_at_start)})
        with opts:
            return self._training(lambda fn, pfn: lib.xsq_agent_train_progress(
                self.handle, env.handle, opts.handle, fn, pfn, PROGRESS_EVERY, None), on_eval)

    @staticmethod
    def _training(call: Callable[[Any, Any], int],
                  on_eval: Optional[Callable[[int, float], Any]]) -> np.ndarray:
        """Runs call(eval_fn, progress_fn), a training call of libxsq, collecting the curve,
        passing evaluations to on_eval and stopping on Ctrl-C (train, train_resume)."""
        points: List[Tuple[int, float]] = []
        sigint = _SigintFlag()

        def cb(_user: Any, step: int, mean: float) -> int:
            points.append((step, mean))
            try:
                return 1 if on_eval is not None and on_eval(step, mean) else 0
            except BaseException as e:  # noqa: BLE001 - re-raised after the C call returns
                _lib.stash(e)
                return 1

        def progress(_user: Any, _step: int) -> int:
            return 1 if sigint.hit else 0

        fn, pfn = _lib.EVAL_FN(cb), _lib.PROGRESS_FN(progress)
        with sigint:
            st = call(fn, pfn)
        if sigint.hit:
            _lib.take()
            raise KeyboardInterrupt
        check(st, value=True)
        return _curve(points)

    def train_resume(self, env: Env, steps: int,
                     on_eval: Optional[Callable[[int, float], Any]] = None) -> np.ndarray:
        """Goes on with the run of the last train() (or train_resume(), or the run a checkpoint
        held: Agent.load) for `steps` more steps on the same xsq.Env: the same episode, random
        streams and evaluation schedule, so train(n) then train_resume(m) gives the Q-table of
        train(n + m) bit for bit and the two curves joined are its curve (this one has no point at
        its start). A second train() does not continue the first: it starts over from its seed.
        Raises XsqRuntimeError when there is no run to resume (or its last call failed midway),
        XsqValueError for another environment than the run's. Callbacks and Ctrl-C as train()."""
        n = integer(steps, "steps", INT64)
        return self._training(lambda fn, pfn: lib.xsq_agent_train_resume(
            self.handle, env.handle, n, fn, pfn, PROGRESS_EVERY, None), on_eval)

    def save(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes a checkpoint of the agent to `path` (docs/howto/checkpoints.md): algorithm,
        configuration, Q-table(s), step count, random streams, threshold state and the run of
        its last train() call, so that Agent.load(path, env) recreates it exactly and
        train_resume() goes on bit for bit. The file is replaced crash-safely (temporary file,
        fsync, rename): after a crash it is the old checkpoint or the new one. XsqOSError names
        the path and the reason."""
        check(lib.xsq_agent_save(self.handle, encode(os.fspath(path), "Agent.save: path")))

    @classmethod
    def load(cls, path: Union[str, "os.PathLike[str]"], env: Env,
             registry: Optional[Registry] = None,
             similarity: Optional["Similarity"] = None) -> "Agent":
        """The agent of the checkpoint at `path` (Agent.save) for `env` (an xsq.Env, or an object
        with an `xsq_env` as Agent() takes), which must be the environment it was saved for
        (XsqValueError naming the difference: sizes, max_steps,
        features, dynamics or layout). Its similarity is resolved by name as at creation
        (`registry`, default the process-wide one); an agent created with similarity= needs a
        Similarity of the same name here. A truncated, corrupted or foreign file raises
        XsqValueError naming the path and what is wrong; a missing one XsqOSError."""
        env = _features_env(env)
        if not isinstance(env, Env):
            raise TypeError("Agent.load needs an xsq.Env, not %s" % type(env).__name__)
        p = encode(os.fspath(path), "Agent.load: path")
        h = c_void_p()
        if similarity is not None:
            if registry is not None:
                raise ValueError("give a registry or a similarity, not both")
            st = lib.xsq_agent_load_with_similarity(p, env.handle, similarity.handle, byref(h))
        elif registry is None:
            st = lib.xsq_agent_load(p, env.handle, byref(h))
        else:
            st = lib.xsq_agent_load_with_registry(p, env.handle, registry.handle, byref(h))
        check(st, value=True)
        self = cls.__new__(cls)
        name = ctypes.c_char_p()
        try:
            check(lib.xsq_agent_algorithm(h, byref(name)))
        except BaseException:
            lib.xsq_agent_destroy(h)
            raise
        self._adopt(h.value, name.value.decode("utf-8"))
        return self

    def evaluate(self, env: Any, episodes: int = 21, seed: int = 0,
                 max_steps: Optional[int] = None, success: Any = None,
                 progress: Any = False) -> float:
        """Greedy episodes of the agent on `env`.

        On an xsq.Env: the mean return (a float) of `episodes` greedy episodes (its own episodes:
        the running one is not disturbed), with dynamics and tie-breaks from `seed`.

        On any other environment with Gymnasium's API (a Gymnasium environment, wrapped or not,
        xsq.gym.XsqEnv, or your own): an Evaluation, a float (the mean return) that also holds
        `sd`, `returns`, `lengths`, `terminated`, `succeeded` and `success_rate`. The first reset
        is seeded with `seed` (env.reset(seed=seed), later resets unseeded: Gymnasium's
        convention) and the agent's stream is seeded with `seed` for the tie-breaks; an episode
        ends when the environment terminates or truncates it, or after `max_steps` steps (default
        None: no cut; the environment must end its episodes). The observations are checked
        against the agent's sizes first (ValueError naming both). An episode succeeded when
        `success(ret, length, terminated, truncated)` is true, for a callable `success`; when its
        return is above `success`, for a number; by default, when its return is above the
        environment's failure_return (found on env, its `unwrapped` or their `xsq_env`: FrozenLake
        0, Taxi and CliffWalking -max_steps, the grid world -200), else (no failure return known)
        when it terminated rather than being truncated or cut. `progress` (True, or a dict of
        tqdm options) shows a tqdm bar over the episodes when tqdm is importable (Debian's
        python3-tqdm); without tqdm it is ignored."""
        if not isinstance(env, Env):
            return self._evaluate_foreign(env, integer(episodes, "episodes"),
                                          integer(seed, "seed", UINT64), max_steps, success,
                                          progress)
        v = c_double()
        check(_interruptible(lib.xsq_agent_evaluate, self.handle, env.handle,
                             integer(episodes, "episodes"), integer(seed, "seed", UINT64),
                             byref(v)), value=True)
        return v.value

    def _evaluate_foreign(self, env: Any, episodes: int, seed: int,
                          max_episode_steps: Optional[int], success: Any = None,
                          progress: Any = False, reseed: bool = True) -> "Evaluation":
        """Greedy episodes on a Gymnasium-style environment (reset seeded once): Evaluation."""
        if episodes < 1:
            raise ValueError("episodes must be >= 1, not %d" % episodes)
        if max_episode_steps is not None:
            max_episode_steps = integer(max_episode_steps, "max_steps")
            if max_episode_steps < 1:
                raise ValueError("max_steps must be >= 1 or None, not %d" % max_episode_steps)
        self._check_shape(env, "env")
        if success is None:
            failure = _failure_return(env)
            if failure is not None:
                def success(ret: float, _n: int, _term: bool, _trunc: bool) -> bool:
                    return ret > failure
            else:
                def success(_ret: float, _n: int, term: bool, _trunc: bool) -> bool:
                    return bool(term)
        elif not callable(success):
            threshold = float(success)

            def success(ret: float, _n: int, _term: bool, _trunc: bool) -> bool:
                return ret > threshold
        if reseed:
            self.seed(seed)
        returns, lengths, terms, wins = [], [], [], []
        bar = _Progress(progress, episodes, "evaluate")
        try:
            for e in range(episodes):
                obs, _ = env.reset(seed=seed) if e == 0 else env.reset()
                ret, t = 0.0, 0
                terminated = truncated = False
                while True:
                    obs, reward, terminated, truncated, _ = env.step(self.act(obs, greedy=True))
                    ret += float(reward)
                    t += 1
                    if terminated or truncated or (max_episode_steps is not None and
                                                   t >= max_episode_steps):
                        break
                returns.append(ret)
                lengths.append(t)
                terms.append(bool(terminated))
                wins.append(bool(success(ret, t, bool(terminated), bool(truncated))))
                bar.update()
        finally:
            bar.close()
        return Evaluation(returns, lengths, terms, wins)

    def _check_shape(self, env: Any, what: str) -> None:
        """ValueError when `env` states sizes that are not the agent's."""
        shape = _env_shape(env)
        if shape is not None and shape != (self.num_states, self.num_actions):
            raise ValueError("%s has %d states and %d actions, the agent %d states and %d "
                             "actions" % ((what,) + shape + (self.num_states, self.num_actions)))

    def learn(self, env: Any, steps: int, eval_env: Any = None, eval_every: int = 500,
              eval_episodes: int = 21, on_eval: Optional[Callable[[int, float], Any]] = None,
              seed: int = 0, eval_at_start: bool = True,
              max_eval_steps: Optional[int] = None, progress: Any = False) -> np.ndarray:
        """Learns for `steps` steps on any environment with Gymnasium's API (reset(seed=) ->
        (obs, info), step(a) -> (obs, reward, terminated, truncated, info), integer observations
        and actions in [0, num_states) and [0, num_actions)), written in Python or an xsq.Env,
        through act() and update() (with the next action, SARSA order, when needs_next_action).

        `seed` seeds env's first reset and the agent's stream (Agent.seed). Every `eval_every`
        steps (0: never) and at the start (eval_at_start) the greedy policy is evaluated on
        `eval_env` (default: `env` itself when it is an xsq.Env, whose evaluation does not disturb
        the running episode; else no evaluation, also for an xsq.wrappers.Discretize, which
        could not be evaluated without disturbing its episode): `eval_episodes` episodes, an
        xsq.Env through Agent.evaluate, another one stepped here with its first reset seeded and
        episodes cut after `max_eval_steps` steps (default: no cut; the environment must end
        them). Returns the learning curve as train() does, an (n, 2) float64 array of rows (step,
        mean return); on_eval(step, mean) returning True stops learning (xsq.CsvLogger(path)
        writes the curve to a CSV file as it goes). Before the first step, the sizes `env` and
        `eval_env` state (num_states / num_actions, or Discrete observation and action spaces'
        n) are compared with the agent's: ValueError "learn: env has 16 states and 4 actions, the
        agent 500 states and 6 actions". `progress` (True, or a dict of tqdm options) shows a
        tqdm bar over the steps when tqdm is importable; without tqdm it is ignored. Exceptions
        of env, eval_env and on_eval propagate; Ctrl-C raises KeyboardInterrupt and leaves the
        agent usable."""
        steps = integer(steps, "steps", INT64)
        eval_every = integer(eval_every, "eval_every", INT64)
        eval_episodes = integer(eval_episodes, "eval_episodes")
        seed = integer(seed, "seed", UINT64)
        if steps < 0 or eval_every < 0:
            raise ValueError("steps and eval_every must be >= 0, not %d and %d"
                             % (steps, eval_every))
        if eval_env is None and isinstance(env, Env):
            eval_env = env
        if eval_env is None:
            eval_every = 0
        if self._hv is None:  # a closed agent says so before anything else
            raise self._closed_error()
        for e, what in ((env, "learn: env"), (eval_env, "learn: eval_env")):
            if e is not None:
                self._check_shape(e, what)
        if eval_every > 0 and eval_episodes < 1:
            raise ValueError("eval_episodes must be >= 1, not %d" % eval_episodes)
        self.seed(seed)
        seeds = np.random.SeedSequence([seed, 3])
        points: List[Tuple[int, float]] = []
        evals = [0]

        def evaluate(step: int) -> bool:
            k = evals[0]
            evals[0] += 1
            s = int(np.random.SeedSequence(seeds.entropy, spawn_key=(k,)).generate_state(
                2, np.uint32).view(np.uint64)[0])
            if isinstance(eval_env, Env):
                mean = self.evaluate(eval_env, eval_episodes, s)
            else:
                mean = float(self._evaluate_foreign(eval_env, eval_episodes, s, max_eval_steps,
                                                    reseed=False))
            points.append((step, mean))
            return bool(on_eval is not None and on_eval(step, mean))

        bar = _Progress(progress, steps, "learn")
        hook, every = evaluate, eval_every
        if bar.bar is not None:  # the loops call hook every `every` steps; it advances the bar
            every = math.gcd(eval_every, 1000) if eval_every > 0 else 1000
            done = [0]

            def hook(step: int) -> bool:
                bar.update(step - done[0])
                done[0] = step
                return eval_every > 0 and step % eval_every == 0 and evaluate(step)
        try:
            if eval_every > 0 and eval_at_start and evaluate(0):
                return _curve(points)
            if self.needs_next_action:
                self._learn_on_policy(env, steps, seed, every, hook)
            else:
                self._learn_off_policy(env, steps, seed, every, hook)
        finally:
            bar.close()
        return _curve(points)

    def _learn_off_policy(self, env: Any, steps: int, seed: int, eval_every: int,
                          evaluate: Callable[[int], bool]) -> None:
        # The hot loop: the C functions, the handle and the output cell in locals; an
        # observation is converted only when it is not already an int32-sized int.
        h, pa, out, raise_ = self._vp, self._pa, self._a, self._raise
        act, update, env_step = _act, _update, env.step
        s, _ = env.reset(seed=seed)
        if s.__class__ is not int or s >> 31:
            s = integer(s, "observation")
        for t in range(1, steps + 1):
            st = act(h, s, pa)
            if st:
                raise_(st)
            a = out.value
            s2, reward, terminated, truncated, _ = env_step(a)
            if s2.__class__ is not int or s2 >> 31:
                s2 = integer(s2, "observation")
            try:
                r = c_double(reward)
            except TypeError:
                raise TypeError("reward must be a number, not %s" % type(reward).__name__) \
                    from None
            st = update(h, s, a, r, s2, 1 if terminated else 0)
            if st:
                raise_(st)
            if terminated or truncated:
                s, _ = env.reset()
                if s.__class__ is not int or s >> 31:
                    s = integer(s, "observation")
            else:
                s = s2
            if eval_every and t % eval_every == 0 and evaluate(t):
                return

    def _greedy_in(self, state: int, action: int) -> bool:
        """Whether `action` is a greedy action of the table in `state`."""
        q = [self.q_value(state, b) for b in range(self.num_actions)]
        return q[action] == max(q)

    def _learn_on_policy(self, env: Any, steps: int, seed: int, eval_every: int,
                         evaluate: Callable[[int], bool]) -> None:
        # SARSA order, as train(): a' is chosen in s' before the update (unless s' is terminal)
        # and is the next step's action; after a truncation it only serves the bootstrap.
        s = integer(env.reset(seed=seed)[0], "observation")
        a = self.act(s)
        for t in range(1, steps + 1):
            s2, reward, terminated, truncated, _ = env.step(a)
            s2 = integer(s2, "observation")
            if terminated:
                self.update(s, a, reward, s2, True, next_action=-1)
            else:
                a2 = self.act(s2)
                self.update(s, a, reward, s2, False, next_action=a2,
                            next_greedy=self._greedy_in(s2, a2))
            if terminated or truncated:
                s = integer(env.reset()[0], "observation")
                a = self.act(s)
            else:
                s, a = s2, a2
            if eval_every and t % eval_every == 0 and evaluate(t):
                return
