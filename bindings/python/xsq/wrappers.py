"""Wrappers that make other environments usable by libxsq's agents.

`Discretize` turns an environment with a continuous (Box) observation space, in Gymnasium's API,
into a discrete one with state and action features, which `xsq.Agent` and `Agent.learn` accept
(docs/python.md, "Continuous tasks"). Its conventions (bins, state ids, features) are those of
libxsq's built-in continuous environments (mountaincar, cartpole, acrobot, pendulum), so a task
discretised here and its built-in version give the same state ids and features.
"""

import numbers
import operator
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from .core import Env
from .spaces import Discrete

__all__ = ["Discretize"]

_MAX_COUNT = 2**31 - 1  # state and action ids are int32 in the C ABI


def _is_box(space: Any) -> bool:
    """Whether `space` looks like gymnasium.spaces.Box: low, high and shape, no n."""
    return all(hasattr(space, name) for name in ("low", "high", "shape")) and \
        not hasattr(space, "n")


def _is_discrete(space: Any) -> bool:
    """Whether `space` looks like gymnasium.spaces.Discrete: an n (and optionally a start)."""
    return hasattr(space, "n") and not hasattr(space, "low")


def _count(value: Any, name: str) -> int:
    """`value` as an int >= 1 (a Python or NumPy integer, not a bool), else an error naming
    `name`."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError("%s must be an integer, not %s" % (name, type(value).__name__))
    value = operator.index(value)
    if value < 1:
        raise ValueError("%s must be >= 1, not %d" % (name, value))
    return value


def _bound(given: Any, box: np.ndarray, name: str, dims: int) -> np.ndarray:
    """The float64 bounds of every dimension: `given` (None, a number, or a sequence of `dims`
    numbers or Nones) where given, else the Box's `box` values, which must then be finite."""
    out = box.astype(np.float64).copy()
    if given is not None:
        if isinstance(given, (str, bytes)):
            raise TypeError("%s must be a number or a sequence of numbers, not %s"
                            % (name, type(given).__name__))
        if np.ndim(given) == 0:
            given = [given] * dims
        else:
            given = list(np.asarray(given, dtype=object).reshape(-1))
        if len(given) != dims:
            raise ValueError("%s has %d values for %d observation dimensions"
                             % (name, len(given), dims))
        for d, v in enumerate(given):
            if v is None:
                continue
            try:
                out[d] = float(v)
            except (TypeError, ValueError):
                raise TypeError("%s[%d] must be a number or None, not %s"
                                % (name, d, type(v).__name__)) from None
            if not np.isfinite(out[d]):
                raise ValueError("%s[%d] is %r: not finite" % (name, d, out[d]))
    for d in range(dims):
        if not np.isfinite(out[d]):
            raise ValueError("dimension %d: observation_space.%s[%d] is %r; give %s (a finite "
                             "bound for every dimension, None for the Box's own)"
                             % (d, name, d, out[d], name))
    return out


class Discretize:
    """A discrete view of an environment with a Box observation space, in Gymnasium's API.

    `env` is any object with Gymnasium's API (reset(seed=, options=) -> (obs, info), step(action)
    -> (obs, reward, terminated, truncated, info)), a Box-like `observation_space` (low, high,
    shape) and a Discrete-like (n, start) or Box-like `action_space`. The wrapper holds no state of
    its own: the continuous state is the wrapped env's.

    Observations: each dimension d of the (flattened) observation is cut into `bins[d]` equal bins
    over [low[d], high[d]]; a value v falls in bin k = floor((v - low) / (high - low) * n),
    computed in that order in float64 and clamped to [0, n - 1] (values outside go to the edge
    bins; v == high is in bin n - 1). `bins` is an int (every dimension) or one int per dimension,
    each >= 1. `low` and `high` default to the Box's bounds: each is None, a number (every
    dimension) or one number (or None: the Box's) per dimension; a dimension whose Box bound is
    not finite must be given. A float32 Box's bounds are used as stored (float32 -1.2 is
    -1.2000000476837158): give low and high for decimal bounds. The state id is the mixed-radix
    number of the bin indices with the
    first dimension most significant: id = sum_d k_d * prod_{e > d} bins[e].

    Actions: for a Discrete action space, action id a is passed to env as `start + a`; `actions`
    may give the actions' physical values (a sequence of n numbers, or of n equal-length
    sequences), used only for the action features, e.g. [-1, 0, 1] for MountainCar's pushes;
    without it, the features are the ids 0..n-1 scaled to [-1, 1] (0 for a single action). For a
    Box action space, `actions` is required: an int K >= 2 (a Box of one element with finite
    bounds: K evenly spaced values from low to high, both included) or a sequence of values, each
    of the Box's shape (or a number for a one-element Box) within its bounds; action id a passes
    the a-th value to env as a new np.ndarray of the Box's shape and dtype.

    Features: state_features() is the (num_states, dims) float64 array of the normalised bin
    centres (k_d + 0.5) / bins[d], in state id order; action_features() is the (num_actions,
    action_dims) float64 array of the physical values (in float64, before any cast to the Box's
    dtype) divided by their largest magnitude (left as they are when all are 0).

    Spaces: observation_space is Discrete(num_states), action_space Discrete(num_actions) (see
    xsq.spaces). reset() and step() return the state id as a Python int and the wrapped env's info
    with the raw observation added under info["observation"].

    With libxsq: `xsq.Agent(algorithm, wrapper, config)` takes the features from `xsq_env`, and
    `agent.learn(wrapper, steps, eval_env=other_wrapper)` learns on it. Without eval_env, learn
    does not evaluate (the wrapper cannot be evaluated without disturbing its running episode);
    give a second wrapper, over its own copy of the task, as eval_env.

    Raises TypeError for an observation space that is not a Box or an action space that is neither
    a Box nor a Discrete and for arguments of the wrong type, ValueError naming the argument (and
    the dimension) for a bad value: a count < 1, a missing non-finite bound, low >= high, a
    sequence of the wrong length, an action value outside the Box, more than 2**31 - 1 states."""

    def __init__(self, env: Any, bins: Union[int, Sequence[int]], low: Any = None,
                 high: Any = None, actions: Union[None, int, Sequence[Any]] = None) -> None:
        self.env = env
        obs_space = getattr(env, "observation_space", None)
        if not _is_box(obs_space):
            raise TypeError("Discretize needs an env whose observation_space is a Box (low, "
                            "high, shape), not %s" % type(obs_space).__name__)
        shape = tuple(int(n) for n in obs_space.shape)
        dims = int(np.prod(shape, dtype=np.int64))
        if dims < 1:
            raise ValueError("observation_space has shape %s: no dimension to discretise"
                             % (shape,))
        box_low = np.broadcast_to(np.asarray(obs_space.low, dtype=np.float64), shape).reshape(-1)
        box_high = np.broadcast_to(np.asarray(obs_space.high, dtype=np.float64),
                                   shape).reshape(-1)
        self._dims = dims

        if isinstance(bins, (str, bytes)):
            raise TypeError("bins must be an int or a sequence of ints, not %r" % (bins,))
        if np.ndim(bins) == 0:
            counts = [_count(bins, "bins")] * dims
        else:
            # One count per dimension: a flat sequence, or an array of the observation's shape.
            try:
                grid = np.asarray(bins, dtype=object)
            except ValueError:
                grid = None
            if grid is None or (grid.ndim > 1 and grid.shape != shape):
                raise TypeError("bins must be an int, a sequence of ints or an array of the "
                                "observation's shape %s, not %r" % (shape, bins))
            seq = list(grid.reshape(-1))
            if len(seq) != dims:
                raise ValueError("bins has %d values for %d observation dimensions"
                                 % (len(seq), dims))
            counts = [_count(n, "bins[%d]" % d) for d, n in enumerate(seq)]
        self._n = np.array(counts, dtype=np.int64)
        total = 1
        for n in counts:
            total *= n
        if total > _MAX_COUNT:
            raise ValueError("bins %s give %d states, more than 2**31 - 1" % (counts, total))
        self._num_states = total
        # radix[d] = prod_{e > d} n_e: the first dimension is the most significant digit.
        self._radix = np.array([int(np.prod(self._n[d + 1:])) for d in range(dims)],
                               dtype=np.int64)

        self._low = _bound(low, box_low, "low", dims)
        self._high = _bound(high, box_high, "high", dims)
        for d in range(dims):
            if not self._low[d] < self._high[d]:
                raise ValueError("dimension %d: low %r must be below high %r"
                                 % (d, self._low[d], self._high[d]))
        self._width = self._high - self._low
        self._nf = self._n.astype(np.float64)
        self._top = self._nf - 1.0
        for a in (self._low, self._high):
            a.setflags(write=False)

        self._setup_actions(getattr(env, "action_space", None), actions)
        self.observation_space = Discrete(self._num_states)
        self.action_space = Discrete(self._num_actions)
        self._xsq_env: Optional[Env] = None

    def _setup_actions(self, space: Any, actions: Any) -> None:
        """The action ids' values passed to env (self._passed) and their features."""
        if _is_discrete(space):
            n = int(space.n)
            start = int(getattr(space, "start", 0))
            if n < 1:
                raise ValueError("action_space.n is %d: no action" % n)
            self._passed = [start + a for a in range(n)]
            self._box_action = False
            if actions is None:
                values = np.zeros((n, 1)) if n == 1 else \
                    np.linspace(-1.0, 1.0, n).reshape(n, 1)
            else:
                if np.ndim(actions) == 0:
                    raise TypeError("actions must be the sequence of the %d actions' physical "
                                    "values for a Discrete action space, not %r" % (n, actions))
                values = self._values(actions, "actions")
                if values.shape[0] != n:
                    raise ValueError("actions has %d values for a Discrete action space of %d "
                                     "actions" % (values.shape[0], n))
        elif _is_box(space):
            shape = tuple(int(k) for k in space.shape)
            dtype = getattr(space, "dtype", None)
            dtype = np.asarray(space.low).dtype if dtype is None else np.dtype(dtype)
            size = int(np.prod(shape, dtype=np.int64))
            lo = np.broadcast_to(np.asarray(space.low, dtype=np.float64), shape).reshape(-1)
            hi = np.broadcast_to(np.asarray(space.high, dtype=np.float64), shape).reshape(-1)
            if actions is None:
                raise ValueError("actions is required for a Box action space: an int K (K "
                                 "evenly spaced values) or a sequence of values")
            if isinstance(actions, numbers.Integral) and not isinstance(actions, (bool, np.bool_)):
                k = operator.index(actions)
                if k < 2:
                    raise ValueError("actions must be >= 2 evenly spaced values, not %d" % k)
                if size != 1:
                    raise ValueError("actions=%d needs a Box action space of one element, not of "
                                     "shape %s: give the values as a sequence" % (k, shape))
                if not (np.isfinite(lo[0]) and np.isfinite(hi[0])):
                    raise ValueError("actions=%d needs finite action_space bounds, not [%r, %r]"
                                     % (k, lo[0], hi[0]))
                values = np.linspace(lo[0], hi[0], k).reshape(k, 1)
            elif np.ndim(actions) == 0:
                raise TypeError("actions must be an int or a sequence of values, not %s"
                                % type(actions).__name__)
            else:
                values = self._values(actions, "actions")
                if values.shape[1] != size:
                    raise ValueError("actions: each value must have %d element(s) (the action "
                                     "Box's shape %s), not %d" % (size, shape, values.shape[1]))
                bad = np.argwhere((values < lo) | (values > hi))
                if len(bad):
                    i, j = bad[0]
                    raise ValueError("actions[%d] is outside the action Box: element %d is %r, "
                                     "bounds [%r, %r]" % (i, j, values[i, j], lo[j], hi[j]))
            self._passed = [values[i].astype(dtype).reshape(shape) for i in range(len(values))]
            self._box_action = True
        else:
            raise TypeError("Discretize needs an env whose action_space is a Discrete (n) or a "
                            "Box (low, high, shape), not %s" % type(space).__name__)
        if values.shape[0] > _MAX_COUNT:
            raise ValueError("actions has more than 2**31 - 1 values")
        self._num_actions = int(values.shape[0])
        self._values_f64 = values
        peak = float(np.abs(values).max())
        self._action_features = values / peak if peak > 0 else values.copy()

    @staticmethod
    def _values(actions: Any, name: str) -> np.ndarray:
        """A sequence of numbers (or of equal-length sequences) as a (K, d) float64 array."""
        if isinstance(actions, (str, bytes)):
            raise TypeError("%s must be a sequence of numbers, not %s"
                            % (name, type(actions).__name__))
        try:
            values = np.array(actions, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise TypeError("%s must be a sequence of numbers or of equal-length sequences of "
                            "numbers (%s)" % (name, e)) from None
        if values.ndim == 1:
            values = values.reshape(-1, 1)
        elif values.ndim > 2:
            values = values.reshape(values.shape[0], -1)
        if values.shape[0] < 1 or values.shape[1] < 1:
            raise ValueError("%s is empty" % name)
        bad = np.argwhere(~np.isfinite(values))
        if len(bad):
            raise ValueError("%s[%d] is not finite" % (name, bad[0][0]))
        return values

    # ---- what the wrapper is ----------------------------------------------------------------

    @property
    def num_states(self) -> int:
        """The number of discrete states, prod(bins) (observation_space.n)."""
        return self._num_states

    @property
    def num_actions(self) -> int:
        """The number of actions (action_space.n)."""
        return self._num_actions

    @property
    def bins(self) -> Tuple[int, ...]:
        """The bin count of every observation dimension."""
        return tuple(int(n) for n in self._n)

    @property
    def low(self) -> np.ndarray:
        """The lower bound of every dimension's bins (float64, read-only)."""
        return self._low

    @property
    def high(self) -> np.ndarray:
        """The upper bound of every dimension's bins (float64, read-only)."""
        return self._high

    @property
    def action_values(self) -> np.ndarray:
        """The actions' physical values, a (num_actions, action_dims) float64 array: `actions`,
        the evenly spaced values, or (a Discrete without `actions`) the ids scaled to [-1, 1]."""
        return self._values_f64.copy()

    def action(self, action: int) -> Any:
        """What action id `action` passes to the wrapped env: `start + action` (Discrete), or a
        new np.ndarray of the action Box's shape and dtype (Box)."""
        if action.__class__ is not int:
            if isinstance(action, (bool, np.bool_)) or not isinstance(action, numbers.Integral):
                raise TypeError("action must be an integer, not %s" % type(action).__name__)
            action = operator.index(action)
        if not 0 <= action < self._num_actions:
            raise IndexError("action %d outside [0, %d)" % (action, self._num_actions))
        value = self._passed[action]
        return value.copy() if self._box_action else value

    def bin_indices(self, observation: Any) -> np.ndarray:
        """The bin index of every dimension of `observation` (an int64 array of dims entries).
        ValueError for an observation of the wrong size or with a NaN."""
        v = np.asarray(observation, dtype=np.float64).reshape(-1)
        if v.shape[0] != self._dims:
            raise ValueError("observation has %d values, not %d" % (v.shape[0], self._dims))
        k = np.floor((v - self._low) / self._width * self._nf)
        if np.isnan(k).any():
            raise ValueError("observation[%d] is NaN" % int(np.flatnonzero(np.isnan(v))[0]))
        return np.clip(k, 0.0, self._top).astype(np.int64)

    def observation(self, observation: Any) -> int:
        """The state id of a raw observation (its bins' mixed-radix number, first dimension most
        significant)."""
        return int(self.bin_indices(observation) @ self._radix)

    def state_bins(self, state: Any) -> np.ndarray:
        """The bin indices of state id(s) `state`: shape (dims,) for one id, (len, dims) for an
        array of ids (IndexError outside [0, num_states))."""
        s = np.asarray(state, dtype=np.int64)
        if ((s < 0) | (s >= self._num_states)).any():
            raise IndexError("state outside [0, %d)" % self._num_states)
        return np.stack(np.unravel_index(s, self.bins), axis=-1).astype(np.int64)

    def state_features(self) -> np.ndarray:
        """The normalised bin centres (k_d + 0.5) / bins[d], a (num_states, dims) float64 array
        in state id order (a new array; built with NumPy, without a loop over states)."""
        k = np.unravel_index(np.arange(self._num_states, dtype=np.int64), self.bins)
        out = np.empty((self._num_states, self._dims), dtype=np.float64)
        for d in range(self._dims):
            np.add(k[d], 0.5, out=out[:, d])
            out[:, d] /= self._nf[d]
        return out

    def action_features(self) -> np.ndarray:
        """The actions' physical values over their largest magnitude, a (num_actions,
        action_dims) float64 array (a new array)."""
        return self._action_features.copy()

    @property
    def xsq_env(self) -> Env:
        """An xsq.Env with the wrapper's state and action sets and features, made once with
        Env.from_callbacks, which `xsq.Agent(algorithm, wrapper)` (and Agent.load) use. It only
        carries the features: its reset and step raise RuntimeError (step the wrapper itself, with
        Agent.learn; Agent.train and Agent.evaluate do not apply)."""
        if self._xsq_env is None:
            def refuse(*_args: Any) -> Any:
                raise RuntimeError("the xsq_env of a Discretize only carries its features; step "
                                   "the Discretize itself (Agent.learn(wrapper, steps))")
            self._xsq_env = Env.from_callbacks(self.state_features(), self._action_features,
                                               refuse, refuse, max_steps=0)
        return self._xsq_env

    # ---- Gymnasium's API ---------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[int, Dict[str, Any]]:
        """Resets the wrapped env (with `seed`, and `options` when given): (state id, info), the
        raw observation in info["observation"]."""
        if options is None:
            obs, info = self.env.reset(seed=seed)
        else:
            obs, info = self.env.reset(seed=seed, options=options)
        info = dict(info) if info else {}
        info["observation"] = obs
        return self.observation(obs), info

    def step(self, action: int) -> Tuple[int, float, bool, bool, Dict[str, Any]]:
        """Steps the wrapped env with action id `action` (see action()): (state id, reward,
        terminated, truncated, info), the raw observation in info["observation"]. IndexError for
        an id outside [0, num_actions)."""
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        info = dict(info) if info else {}
        info["observation"] = obs
        return self.observation(obs), reward, terminated, truncated, info

    @property
    def unwrapped(self) -> Any:
        """The innermost environment (the wrapped env's `unwrapped`, or the env itself)."""
        return getattr(self.env, "unwrapped", self.env)

    @property
    def metadata(self) -> Dict[str, Any]:
        """The wrapped env's metadata ({} without one)."""
        return getattr(self.env, "metadata", {})

    @property
    def render_mode(self) -> Optional[str]:
        """The wrapped env's render_mode (None without one)."""
        return getattr(self.env, "render_mode", None)

    @property
    def np_random(self) -> Any:
        """The wrapped env's np_random."""
        return self.env.np_random

    def render(self) -> Any:
        """The wrapped env's render() (None when it has none)."""
        render = getattr(self.env, "render", None)
        return render() if render is not None else None

    def close(self) -> None:
        """Closes the features' xsq.Env and the wrapped env (when it has close())."""
        if self._xsq_env is not None:
            self._xsq_env.close()
            self._xsq_env = None
        close = getattr(self.env, "close", None)
        if close is not None:
            close()

    def __repr__(self) -> str:
        return "<xsq.wrappers.Discretize %s bins, %d states, %d actions of %r>" % (
            "x".join(map(str, self.bins)), self._num_states, self._num_actions, self.env)
