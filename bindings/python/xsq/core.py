"""Classes over the C ABI: Config, Env (Gymnasium-style reset/step), Agent."""

import ctypes
import itertools
import os
import weakref
from ctypes import byref, c_char_p, c_double, c_int32, c_int64, c_size_t, c_void_p

from . import _lib
from ._lib import check, encode, lib


def version():
    return lib.xsq_version_string().decode()


def abi_version():
    return lib.xsq_abi_version()


def algorithms():
    return [lib.xsq_agent_algorithm_name(i).decode() for i in range(lib.xsq_agent_algorithm_count())]


def environments():
    """The names of the registered environments ("grid", ...), for Env.create."""
    return [lib.xsq_env_type_name(i).decode() for i in range(lib.xsq_env_type_count())]


def config_keys():
    """Every configuration key: a list of (name, type, doc)."""
    out = []
    for i in range(lib.xsq_config_key_count()):
        name, kind, doc = c_char_p(), c_char_p(), c_char_p()
        check(lib.xsq_config_key_info(i, byref(name), byref(kind), byref(doc)))
        out.append((name.value.decode(), kind.value.decode(), doc.value.decode()))
    return out


class _Handle:
    """An owned libxsq handle, freed by close(), `with`, or when garbage collected."""

    _destroy = None

    def __init__(self, handle):
        self._h = c_void_p(handle)
        self._finalizer = weakref.finalize(self, type(self)._destroy, handle)

    @property
    def handle(self):
        if not self._finalizer.alive:
            raise _lib.XsqRuntimeError(23, "%s is closed" % type(self).__name__)
        return self._h

    def close(self):
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _doubles(getter, handle):
    n = c_size_t()
    check(getter(handle, None, 0, byref(n)))
    buf = (c_double * n.value)()
    check(getter(handle, buf, n.value, byref(n)))
    return list(buf)


class Config(_Handle):
    """Typed keyed configuration. Config(alpha=0.1) or Config({"xsq.delta": 0.8})."""

    _destroy = lib.xsq_config_destroy

    def __init__(self, values=None, **kwargs):
        h = c_void_p()
        check(lib.xsq_config_create(byref(h)))
        super().__init__(h.value)
        for key, value in dict(values or {}, **kwargs).items():
            self[key] = value

    def __setitem__(self, key, value):
        k = encode(key)
        if isinstance(value, bool):
            check(lib.xsq_config_set_bool(self.handle, k, int(value)))
        elif isinstance(value, int):
            check(lib.xsq_config_set_i64(self.handle, k, value))
        elif isinstance(value, float):
            check(lib.xsq_config_set_f64(self.handle, k, value))
        elif isinstance(value, str):
            check(lib.xsq_config_set_str(self.handle, k, encode(value)))
        else:
            raise _lib.XsqTypeError(5, "configuration key '%s': unsupported Python type %s"
                                    % (key, type(value).__name__))

    def get_text(self, key):
        n = c_size_t()
        check(lib.xsq_config_get_str(self.handle, encode(key), None, 0, byref(n)))
        buf = ctypes.create_string_buffer(n.value + 1)
        check(lib.xsq_config_get_str(self.handle, encode(key), buf, n.value + 1, byref(n)))
        return buf.value.decode()

    def __getitem__(self, key):
        kinds = {name: kind for name, kind, _ in config_keys()}
        kind = kinds.get(key)
        if kind == "f64":
            v = c_double()
            check(lib.xsq_config_get_f64(self.handle, encode(key), byref(v)))
            return v.value
        if kind == "int":
            v = c_int64()
            check(lib.xsq_config_get_i64(self.handle, encode(key), byref(v)))
            return v.value
        if kind == "bool":
            v = c_int32()
            check(lib.xsq_config_get_bool(self.handle, encode(key), byref(v)))
            return bool(v.value)
        return self.get_text(key)  # strings, and unknown keys (raises XsqKeyError)


def _as_config(config):
    if config is None or isinstance(config, Config):
        return config
    return Config(config)


class Env(_Handle):
    """An environment. Env.scenario(k), Env.from_map(text), Env.from_file(path), with an optional
    Config or dict of env.* keys. reset(seed=None) -> (state, info); step(action) ->
    (state, reward, terminated, truncated, info), as in Gymnasium."""

    _destroy = lib.xsq_env_destroy

    def __init__(self, handle, keepalive=None):
        super().__init__(handle)
        self._keepalive = keepalive  # ctypes callbacks of a callback environment

    @classmethod
    def _created(cls, create, first, config):
        """cls over create(first, config, &handle), one of the xsq_env_create* calls."""
        cfg = _as_config(config)
        h = c_void_p()
        check(create(first, cfg.handle if cfg else None, byref(h)))
        return cls(h.value)

    @classmethod
    def create(cls, name, config=None):
        """An environment by registered name (environments()) with its keys from `config`."""
        return cls._created(lib.xsq_env_create, encode(name), config)

    @classmethod
    def scenario(cls, k, config=None):
        return cls._created(lib.xsq_env_create_scenario, k, config)

    @classmethod
    def from_map(cls, text, config=None):
        return cls._created(lib.xsq_env_create_map_string, encode(text), config)

    @classmethod
    def from_file(cls, path, config=None):
        return cls._created(lib.xsq_env_create_map_file, encode(str(path)), config)

    @classmethod
    def from_mdp(cls, path_or_text, config=None):
        """Any finite MDP in the "xsq-mdp 1" format (docs/mdp-format.md), with its exact model: a
        str holding a line break or starting with "xsq-mdp" is the text, anything else (a str or
        os.PathLike) the path of a file. A bad text raises the parse error naming its line."""
        if isinstance(path_or_text, str) and ("\n" in path_or_text or
                                              path_or_text.lstrip().startswith("xsq-mdp")):
            return cls._created(lib.xsq_env_create_mdp_string, encode(path_or_text), config)
        return cls._created(lib.xsq_env_create_mdp_file, encode(os.fspath(path_or_text)), config)

    @classmethod
    def from_arrays(cls, P, R, state_features=None, action_features=None, terminal=None,
                    start=None, max_steps=100):
        """A finite MDP from NumPy arrays: P[s, a, s'] transition probabilities, R[s, a, s'] (or
        R[s, a]) rewards. state_features (|S| x d_s) and action_features (|A| x d_a) default to
        one-hot rows; terminal is a boolean |S| vector (default: none; the rows of P for a
        terminal state are ignored, a step into one terminates); start is a state id or an |S|
        probability vector (default: state 0); max_steps truncates (0: never). Raises ValueError
        naming what is wrong. Built through the "xsq-mdp 1" text (Env.from_mdp)."""
        import numpy as np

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
                raise ValueError(f"{name}[{', '.join(map(str, bad[0]))}] is {arr[tuple(bad[0])]}: not finite")
        if (P < 0).any():
            at = np.argwhere(P < 0)[0]
            raise ValueError(f"P[{', '.join(map(str, at))}] is {P[tuple(at)]}: negative")
        term = np.zeros(n, dtype=bool) if terminal is None else np.asarray(terminal, dtype=bool)
        if term.shape != (n,):
            raise ValueError(f"terminal must have shape ({n},), not {term.shape}")

        def features(f, count, what):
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
        lines = ["xsq-mdp 1", "# built by xsq.Env.from_arrays",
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
                    out.append(f"{float(P[s, a, t])!r} {t} {float(R[s, a, t])!r} {int(term[t])}")
                lines.append(" ".join(out))
        return cls.from_mdp("\n".join(lines) + "\n")

    def to_mdp(self):
        """The environment in the "xsq-mdp 1" format (it must have an exact model)."""
        n = c_size_t()
        check(lib.xsq_env_write_mdp(self.handle, None, 0, byref(n)))
        buf = ctypes.create_string_buffer(n.value + 1)
        check(lib.xsq_env_write_mdp(self.handle, buf, n.value + 1, byref(n)))
        return buf.value.decode()

    @classmethod
    def from_callbacks(cls, state_features, action_features, reset, step, max_steps=200):
        """A user MDP. reset(random) -> state; step(state, action, random) ->
        (next_state, reward, terminated); `random` is a 64-bit int from libxsq's stream. An
        exception in a callback fails the libxsq call with XSQ_ERR_CALLBACK."""
        xs = [list(map(float, row)) for row in state_features]
        ms = [list(map(float, row)) for row in action_features]
        ds, da = (len(xs[0]) if xs else 0), (len(ms[0]) if ms else 0)
        xbuf = (c_double * (len(xs) * ds))(*[v for row in xs for v in row])
        mbuf = (c_double * (len(ms) * da))(*[v for row in ms for v in row])

        def c_reset(_user, random, out_state):
            try:
                out_state[0] = int(reset(random))
                return 0
            except Exception:  # noqa: BLE001 - reported to libxsq as a failed callback
                return 1

        def c_step(_user, state, action, random, out_next, out_reward, out_terminated):
            try:
                nxt, reward, terminated = step(state, action, random)
                out_next[0], out_reward[0], out_terminated[0] = int(nxt), float(reward), int(
                    bool(terminated))
                return 0
            except Exception:  # noqa: BLE001
                return 1

        r, s = _lib.RESET_FN(c_reset), _lib.STEP_FN(c_step)
        h = c_void_p()
        check(lib.xsq_env_create_callbacks(len(xs), len(ms), xbuf, ds, mbuf, da, max_steps, r, s,
                                           None, byref(h)))
        return cls(h.value, keepalive=(r, s))

    def _int(self, fn):
        v = c_int32()
        check(fn(self.handle, byref(v)))
        return v.value

    @property
    def num_states(self):
        return self._int(lib.xsq_env_num_states)

    @property
    def num_actions(self):
        return self._int(lib.xsq_env_num_actions)

    @property
    def max_steps(self):
        return self._int(lib.xsq_env_max_steps)

    def state_features(self):
        d = self._int(lib.xsq_env_state_dim)
        flat = _doubles(lib.xsq_env_state_features, self.handle)
        return [flat[i:i + d] for i in range(0, len(flat), d)] if d else [[]] * self.num_states

    def action_features(self):
        d = self._int(lib.xsq_env_action_dim)
        flat = _doubles(lib.xsq_env_action_features, self.handle)
        return [flat[i:i + d] for i in range(0, len(flat), d)] if d else [[]] * self.num_actions

    def state_id(self, row, col):
        v = c_int32()
        check(lib.xsq_env_state_id(self.handle, row, col, byref(v)))
        return v.value

    def coords(self, state):
        r, c = c_int32(), c_int32()
        check(lib.xsq_env_state_coords(self.handle, state, byref(r), byref(c)))
        return r.value, c.value

    def solve(self, gamma=0.99):
        """Value iteration: (Q* as a list of rows, optimal return)."""
        n = self.num_states * self.num_actions
        buf = (c_double * n)()
        ret = c_double()
        check(lib.xsq_env_solve(self.handle, gamma, buf, n, byref(ret)))
        a = self.num_actions
        return [list(buf[i:i + a]) for i in range(0, n, a)], ret.value

    def reset(self, seed=None):
        if seed is not None:
            check(lib.xsq_env_seed(self.handle, seed))
        s = c_int32()
        check(lib.xsq_env_reset(self.handle, byref(s)))
        return s.value, {}

    def step(self, action):
        s, r, term, trunc = c_int32(), c_double(), c_int32(), c_int32()
        check(lib.xsq_env_step(self.handle, action, byref(s), byref(r), byref(term), byref(trunc)))
        return s.value, r.value, bool(term.value), bool(trunc.value), {}


class Registry(_Handle):
    """A similarity plugin registry. Registry() is empty (load()/scan() fill it);
    Registry.default() is the process-wide one agents use, scanned on first use."""

    @staticmethod
    def _destroy(handle):
        lib.xsq_registry_destroy(handle)

    def __init__(self, _handle=None):
        if _handle is None:
            h = c_void_p()
            check(lib.xsq_registry_create(byref(h)))
            _handle = h.value
        super().__init__(_handle)

    @classmethod
    def default(cls):
        h = c_void_p()
        check(lib.xsq_registry_default(byref(h)))
        return cls(h.value)  # destroy is a no-op on the process-wide registry

    def load(self, path):
        check(lib.xsq_registry_load(self.handle, encode(str(path))))

    def scan(self, folder=None):
        n = c_int32()
        if folder is None:
            check(lib.xsq_registry_scan(self.handle, byref(n)))
        else:
            check(lib.xsq_registry_scan_folder(self.handle, encode(str(folder)), byref(n)))
        return n.value

    @staticmethod
    def search_path():
        n = c_size_t()
        check(lib.xsq_registry_search_path(None, 0, byref(n)))
        buf = ctypes.create_string_buffer(n.value + 1)
        check(lib.xsq_registry_search_path(buf, n.value + 1, byref(n)))
        return [p for p in buf.value.decode().split(":") if p]

    def loaded(self):
        """[(name, description, version, path), ...] in load order."""
        n = c_int32()
        check(lib.xsq_registry_num_loaded(self.handle, byref(n)))
        out = []
        for i in range(n.value):
            f = [c_char_p() for _ in range(4)]
            check(lib.xsq_registry_loaded(self.handle, i, *[byref(x) for x in f]))
            out.append(tuple((x.value or b"").decode() for x in f))
        return out

    def refused(self):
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

    def similarity(self, name, params=""):
        return Similarity(self, name, params)


class Similarity(_Handle):
    """A similarity instance: f(p, batch) for pairs given as (state_features, action_features)."""

    _destroy = lib.xsq_similarity_destroy

    def __init__(self, registry, name, params=""):
        h = c_void_p()
        check(lib.xsq_similarity_create(registry.handle, encode(name), encode(params), byref(h)))
        super().__init__(h.value)
        self.name = name

    @staticmethod
    def _pair(pair, keep):
        xs, ms = (c_double * len(pair[0]))(*pair[0]), (c_double * len(pair[1]))(*pair[1])
        keep.append((xs, ms))
        return _lib.Pair(xs, len(pair[0]), ms, len(pair[1]))

    def __call__(self, p, batch):
        keep = []
        pp = self._pair(p, keep)
        arr = (_lib.Pair * len(batch))(*[self._pair(q, keep) for q in batch])
        out = (c_double * len(batch))()
        check(lib.xsq_similarity_evaluate(self.handle, byref(pp), arr, len(batch), out))
        return list(out)

    def radius(self, delta):
        """R(delta), or None when the function declares no radius bound."""
        has, r = c_int32(), c_double()
        check(lib.xsq_similarity_radius(self.handle, delta, byref(has), byref(r)))
        return r.value if has.value else None

    def check(self, env, samples=1000, seed=0):
        """The contract check on an environment's features; raises XsqValueError on a violation."""
        check(lib.xsq_similarity_check_env(self.handle, env.handle, samples, seed))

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
        check(lib.xsq_similarity_create_callback(encode(name), _SIM_EVALUATE, radius_fn, key,
                                                 _SIM_DESTROY, byref(h)))
        self = cls.__new__(cls)
        _Handle.__init__(self, h.value)
        self.name = name
        return self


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


class Agent(_Handle):
    """An agent by algorithm name ("q", "qlsmooth_obs", "qlsmooth_act", "qs", "xsq") for an
    environment, with a Config or dict; `registry` resolves the `similarity` key (default: the
    process-wide registry), or `similarity` (a Similarity, e.g. Similarity.from_function) is the
    function itself (the config then leaves `similarity` and `similarity.params` unset)."""

    _destroy = lib.xsq_agent_destroy

    def __init__(self, algorithm, env, config=None, registry=None, similarity=None):
        cfg = _as_config(config)
        h = c_void_p()
        if similarity is not None:
            if registry is not None:
                raise ValueError("give a registry or a similarity, not both")
            check(lib.xsq_agent_create_with_similarity(encode(algorithm), env.handle,
                                                       cfg.handle if cfg else None,
                                                       similarity.handle, byref(h)))
        elif registry is None:
            check(lib.xsq_agent_create(encode(algorithm), env.handle, cfg.handle if cfg else None,
                                       byref(h)))
        else:
            check(lib.xsq_agent_create_with_registry(encode(algorithm), env.handle,
                                                     cfg.handle if cfg else None, registry.handle,
                                                     byref(h)))
        super().__init__(h.value)
        self.algorithm = algorithm

    def act(self, state, greedy=False):
        a = c_int32()
        fn = lib.xsq_agent_act_greedy if greedy else lib.xsq_agent_act
        check(fn(self.handle, state, byref(a)))
        return a.value

    def update(self, state, action, reward, next_state, terminated, next_action=None,
               next_greedy=False):
        """One learning step. `next_action` (the action chosen in next_state, and whether it was
        the greedy one) is for on-policy algorithms; off-policy ones ignore it."""
        if next_action is None:
            check(lib.xsq_agent_update(self.handle, state, action, reward, next_state,
                                       int(bool(terminated))))
        else:
            check(lib.xsq_agent_update_next(self.handle, state, action, reward, next_state,
                                            int(bool(terminated)), next_action,
                                            int(bool(next_greedy))))

    @property
    def steps(self):
        v = c_int64()
        check(lib.xsq_agent_steps(self.handle, byref(v)))
        return v.value

    @property
    def epsilon(self):
        v = c_double()
        check(lib.xsq_agent_epsilon(self.handle, byref(v)))
        return v.value

    def q(self):
        """The Q-table as a list of rows."""
        flat = _doubles(lib.xsq_agent_get_q, self.handle)
        a = c_int32()
        check(lib.xsq_agent_num_actions(self.handle, byref(a)))
        return [flat[i:i + a.value] for i in range(0, len(flat), a.value)]

    def set_q(self, rows):
        flat = [float(v) for row in rows for v in row]
        check(lib.xsq_agent_set_q(self.handle, (c_double * len(flat))(*flat), len(flat)))

    def train(self, env, steps=80000, eval_every=500, eval_episodes=21, seed=0,
              eval_at_start=True, on_eval=None):
        """The in-library loop; returns the curve [(step, mean_return), ...]. on_eval(step, mean)
        returning True stops training."""
        opts = Config({"train.steps": steps, "train.eval_every": eval_every,
                       "train.eval_episodes": eval_episodes, "train.seed": seed,
                       "train.eval_at_start": eval_at_start})
        curve = []

        def cb(_user, step, mean):
            curve.append((step, mean))
            try:
                return 1 if on_eval is not None and on_eval(step, mean) else 0
            except Exception:  # noqa: BLE001 - an exception in the callback stops training
                return 1

        fn = _lib.EVAL_FN(cb)
        with opts:
            check(lib.xsq_agent_train(self.handle, env.handle, opts.handle, fn, None))
        return curve

    def evaluate(self, env, episodes=21, seed=0):
        v = c_double()
        check(lib.xsq_agent_evaluate(self.handle, env.handle, episodes, seed, byref(v)))
        return v.value
