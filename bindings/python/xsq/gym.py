"""libxsq's environments as Gymnasium environments (docs/gymnasium.md, docs/python.md).

`XsqEnv` is a `gymnasium.Env` when Gymnasium is importable (else it keeps the same behaviour over
a small base class of this module, so code written for it runs without Gymnasium). It wraps an
`xsq.Env` and gives what Gymnasium's own toy-text environments give: `metadata` with
`render_modes` and `render_fps`, `spec` when made by `gymnasium.make`, `np_random` and
`np_random_seed` seeded by `reset(seed=...)`, `info["prob"]` (the probability of the sampled
outcome, as listed in the model) and Taxi's `info["action_mask"]`, integer rewards for the
toy-text tasks, TimeLimit's truncation rule, and `P` (Gymnasium's transition table).

`import xsq` registers every built-in environment under the `xsq/` namespace when Gymnasium is
importable (`register_envs()`; ids in ENV_IDS), so `gymnasium.make("xsq/FrozenLake-v1",
map="8x8")` works; `gymnasium.make("xsq.gym:xsq/Taxi-v4")` imports this module first.

Why an adapter rather than `xsq.Env` itself: `xsq.Env` is the handle the C training loop,
checkpoints and the other bindings share, released as 1.0 with float rewards, an empty info and
its own truncation rule (a step that terminates is never also truncated); changing those would
break its users, and the per-step lookups Gymnasium's info needs would slow `Agent.learn` on it.
The adapter adds them only for those who ask for Gymnasium's behaviour.
"""

import numbers
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import numpy as np

from . import _lib
from .core import Config, Env, config_keys, environments
from .spaces import Discrete

__all__ = ["ENV_IDS", "EpisodeEndedError", "HAVE_GYMNASIUM", "NO_LIMIT", "XsqEnv",
           "register_envs"]

try:
    import gymnasium as _gymnasium  # type: ignore[import-not-found]
    _Base: Any = _gymnasium.Env
    _ResetNeeded: Any = getattr(getattr(_gymnasium, "error", None), "ResetNeeded", RuntimeError)
    HAVE_GYMNASIUM = True
except ImportError:
    _gymnasium = None
    _ResetNeeded = RuntimeError
    HAVE_GYMNASIUM = False

    class _FallbackEnv:
        """Gymnasium's Env behaviour that XsqEnv relies on, without Gymnasium: metadata, spec,
        render_mode, np_random / np_random_seed (seeded by reset(seed=...), from the OS on first
        use otherwise; -1 when np_random was assigned), unwrapped, close, with-statement."""

        metadata: Dict[str, Any] = {"render_modes": []}
        render_mode: Optional[str] = None
        spec: Any = None
        _np_random: Optional[np.random.Generator] = None
        _np_random_seed: Optional[int] = None

        def reset(self, *, seed: Optional[int] = None,
                  options: Optional[Dict[str, Any]] = None) -> Any:
            if seed is not None:
                self._np_random, self._np_random_seed = _seeded(seed)

        @property
        def np_random(self) -> np.random.Generator:
            if self._np_random is None:
                self._np_random, self._np_random_seed = _seeded(None)
            return self._np_random

        @np_random.setter
        def np_random(self, value: np.random.Generator) -> None:
            self._np_random, self._np_random_seed = value, -1

        @property
        def np_random_seed(self) -> int:
            if self._np_random_seed is None:
                self._np_random, self._np_random_seed = _seeded(None)
            return self._np_random_seed

        @property
        def unwrapped(self) -> Any:
            return self

        def close(self) -> None:
            pass

        def __enter__(self) -> Any:
            return self

        def __exit__(self, *exc: Any) -> bool:
            self.close()
            return False

    def _seeded(seed: Optional[int]) -> Tuple[np.random.Generator, int]:
        """A generator from `seed` (None: OS entropy) and the seed it records, as Gymnasium's
        seeding.np_random: a SeedSequence of the seed drives a PCG64 generator."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ValueError("seed must be a Python int >= 0, not %r" % (seed,))
        sequence = np.random.SeedSequence(seed)
        return np.random.Generator(np.random.PCG64(sequence)), int(sequence.entropy)

    _Base = _FallbackEnv


class EpisodeEndedError(_lib.XsqRuntimeError, _ResetNeeded):  # type: ignore[misc,valid-type]
    """step() before the first reset() or after the episode ended (terminated or truncated):
    call reset(). Also gymnasium.error.ResetNeeded when Gymnasium is importable."""

    def __init__(self, message: str) -> None:
        _lib.XsqRuntimeError.__init__(self, 23, message)


#: The step limit of an environment made through gymnasium.make: out of reach, so that
#: Gymnasium's TimeLimit (max_episode_steps) alone truncates, as for Gymnasium's own (1,000,000,
#: the largest limit every built-in environment accepts).
NO_LIMIT = 1000000

# The toy-text tasks, whose rewards Gymnasium gives as ints (and reset's info as its own).
_TOY_TEXT = {"frozenlake", "cliffwalking", "taxi"}

# id -> (libxsq name, fixed keys, max_episode_steps, reward_threshold)
ENV_IDS: Dict[str, Tuple[str, Dict[str, Any], Optional[int], Optional[float]]] = {
    "xsq/FrozenLake-v1": ("frozenlake", {"map": "4x4"}, 100, 0.70),
    "xsq/FrozenLake8x8-v1": ("frozenlake", {"map": "8x8"}, 200, 0.85),
    "xsq/CliffWalking-v1": ("cliffwalking", {}, None, None),
    "xsq/Taxi-v4": ("taxi", {}, 200, 8.0),
    "xsq/MountainCar-v0": ("mountaincar", {}, 200, -110.0),
    "xsq/CartPole-v1": ("cartpole", {}, 500, 475.0),
    "xsq/Acrobot-v1": ("acrobot", {}, 500, -100.0),
    "xsq/Pendulum-v1": ("pendulum", {}, 200, None),
    "xsq/GridWorld-v0": ("grid", {}, 200, None),
    "xsq/MDP-v0": ("mdp", {}, None, None),
}

# Gymnasium's argument names -> libxsq's key suffixes (used when that key exists).
_ALIASES = {"map_name": "map", "is_slippery": "slippery", "is_rainy": "rainy"}


def _keys_of(name: str) -> Dict[str, str]:
    """The configuration keys of environment `name`: suffix -> type."""
    prefix = "env.%s." % name
    return {k[len(prefix):]: kind for k, kind, _ in config_keys() if k.startswith(prefix)}


def _config(name: str, kwargs: Mapping[str, Any]) -> Config:
    """The Config of environment `name` from keyword arguments named after its keys (env.<name>.
    <key> as <key>, or Gymnasium's names: map_name, is_slippery, ...). An unknown one is
    TypeError listing the known ones; a sequence of strings given to a text key is joined with
    newlines (a map's rows), a sequence of numbers with '/' (Gymnasium's reward_schedule=(1, 0, 0)
    is frozenlake's reward_schedule '1/0/0')."""
    keys = _keys_of(name)
    cfg = Config()
    for arg, value in kwargs.items():
        key = arg if arg in keys else _ALIASES.get(arg, arg[3:] if arg.startswith("is_") else arg)
        if key not in keys:
            cfg.close()
            raise TypeError("xsq environment '%s' got an unexpected keyword argument '%s' (its "
                            "keys: %s)" % (name, arg, ", ".join(sorted(keys)) or "none"))
        if keys[key] == "str" and isinstance(value, (list, tuple)) and \
                all(isinstance(v, (str, bytes)) for v in value):
            value = "\n".join(v.decode() if isinstance(v, bytes) else v for v in value)
        elif keys[key] == "str" and isinstance(value, (list, tuple)) and value and \
                all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in value):
            value = "/".join(repr(float(v)) for v in value)
        cfg["env.%s.%s" % (name, key)] = value
    return cfg


class XsqEnv(_Base):  # type: ignore[misc,valid-type]
    """A libxsq environment with Gymnasium's behaviour.

    XsqEnv(env) wraps an xsq.Env (it does not close it unless close_env=True);
    XsqEnv("frozenlake", map="8x8") creates one by name with its keys as keyword arguments
    (env.frozenlake.map as map; Gymnasium's map_name and is_slippery too) and closes it with
    itself. render_mode is None or "ansi" (render() returns the text layout, with '@' on the
    current state's cell).

    - reset(seed=s) seeds np_random as Gymnasium does and libxsq's stream with s mod 2**64, so
      the episodes are those of xsq.Env.reset(seed=s); a reset without a seed before any seeded
      one seeds libxsq's stream from np_random (random unless np_random was seeded or set).
    - step(a) returns (obs, reward, terminated, truncated, info): obs an int; the reward an int
      for frozenlake, cliffwalking and taxi when it is integral (Gymnasium's types), else a float;
      info["prob"] the probability of the outcome that occurred as the model lists it (when
      several listed outcomes are identical, the first one's: Gymnasium's own value whenever
      they have equal probabilities, as in every default configuration); Taxi adds
      info["action_mask"] (np.int8, Gymnasium's rule). reset's info: {"prob": 1} for frozenlake
      and cliffwalking, {"prob": 1.0, "action_mask": ...} for taxi (Gymnasium's), the start
      state's probability for the other environments with a model, {} without a model.
    - Truncation follows Gymnasium's TimeLimit: truncated is True when the step count reaches
      the environment's max_steps (0: never), even when that step also terminates. (xsq.Env
      itself reports terminated=True, truncated=False then.) Through gymnasium.make, the
      environment's own limit is NO_LIMIT and TimeLimit(max_episode_steps) truncates.
    - step() before reset() or after the episode ended raises EpisodeEndedError (an
      XsqRuntimeError and gymnasium.error.ResetNeeded): unlike Gymnasium's toy-text tasks, which
      go on stepping from a terminal state, no step is taken outside an episode.
    """

    metadata: Dict[str, Any] = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, env: Union[Env, str], render_mode: Optional[str] = None,
                 close_env: Optional[bool] = None, **keys: Any) -> None:
        if isinstance(env, str):
            name = env
            if name not in environments():
                raise ValueError("unknown xsq environment '%s' (known: %s)"
                                 % (name, ", ".join(environments())))
            with _config(name, keys) as cfg:
                env = Env.create(name, cfg)
            owned = True
        elif isinstance(env, Env):
            if keys:
                raise TypeError("XsqEnv(env): keyword arguments %s apply only when creating by "
                                "name" % ", ".join(sorted(keys)))
            owned = False
        else:
            raise TypeError("XsqEnv needs an xsq.Env or an environment name, not %s"
                            % type(env).__name__)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError("render_mode must be None or one of %s, not %r"
                             % (self.metadata["render_modes"], render_mode))
        self._env = env
        self._close_env = owned if close_env is None else bool(close_env)
        self.render_mode = render_mode
        self.observation_space = Discrete(env.num_states)
        self.action_space = Discrete(env.num_actions)
        self._name = env.name
        self._toy = self._name in _TOY_TEXT
        self._has_model = env.has_model
        self._max_steps = env.max_steps
        self._outcomes: Dict[Tuple[int, int], List[Tuple[float, int, float, bool]]] = {}
        self._start: Optional[Dict[int, float]] = None
        self._P: Optional[Dict[int, Dict[int, List[Tuple[float, int, Any, bool]]]]] = None
        self._taxi = _TaxiMask(env.layout()) if self._name == "taxi" else None
        self._state: Optional[int] = None
        self._steps = 0
        self._active = False
        self._seeded = False

    @property
    def xsq_env(self) -> Env:
        """The wrapped xsq.Env (for xsq.Agent, which reads its features, and for its model(),
        solve(), optimum())."""
        return self._env

    @property
    def max_steps(self) -> int:
        """The step count at which an episode is truncated (0: never)."""
        return self._max_steps

    @property
    def failure_return(self) -> Optional[float]:
        """The wrapped environment's failure_return (Agent.evaluate's default success rule)."""
        return self._env.failure_return

    @property
    def P(self) -> Dict[int, Dict[int, List[Tuple[float, int, Any, bool]]]]:
        """Gymnasium's transition table: P[s][a] = [(probability, next_state, reward,
        terminated), ...] in the model's order (rewards typed as step() gives them). Built on
        first use; AttributeError for an environment without a model."""
        if not self._has_model:
            raise AttributeError("P: this environment has no exact model")
        if self._P is None:
            self._P = {s: {a: [(p, t, self._reward(r), d) for p, t, r, d in self._listed(s, a)]
                           for a in range(self._env.num_actions)}
                       for s in range(self._env.num_states)}
        return self._P

    def _reward(self, r: float) -> Any:
        return int(r) if self._toy and float(r).is_integer() else r

    def _listed(self, s: int, a: int) -> List[Tuple[float, int, float, bool]]:
        key = (s, a)
        out = self._outcomes.get(key)
        if out is None:
            out = self._outcomes[key] = self._env.outcomes(s, a)
        return out

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[int, Dict[str, Any]]:
        """Starts an episode: (observation, info). See the class for seeds and info."""
        super().reset(seed=seed)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError("options must be a dict or None, not %s" % type(options).__name__)
        if seed is not None:
            stream: Optional[int] = seed % 2**64
        elif not self._seeded:
            stream = int(self.np_random.integers(0, 2**64, dtype=np.uint64))
        else:
            stream = None
        self._active = False
        s, _ = self._env.reset(seed=stream)
        self._seeded = True
        self._state, self._steps, self._active = s, 0, True
        info: Dict[str, Any] = {}
        if self._taxi is not None:
            info = {"prob": 1.0, "action_mask": self._taxi.mask(s)}
        elif self._toy:
            info = {"prob": 1}
        elif self._has_model:
            if self._start is None:
                self._start = self._env.start_distribution()
            info = {"prob": self._start.get(s, 0.0)}
        return s, info

    def step(self, action: Any) -> Tuple[int, Any, bool, bool, Dict[str, Any]]:
        """One step: (observation, reward, terminated, truncated, info). See the class."""
        if not self._active:
            raise EpisodeEndedError(
                "step: no running episode (%s): call reset()"
                % ("never reset" if self._state is None else "the episode has ended"))
        s = self._state
        a = _lib.integer(action, "action")
        s2, r, terminated, inner_truncated, _ = self._env.step(a)
        self._steps += 1
        truncated = inner_truncated or (self._max_steps > 0 and self._steps >= self._max_steps)
        self._state = s2
        if terminated or truncated:
            self._active = False
        info: Dict[str, Any] = {}
        if self._has_model:
            for p, t, rr, d in self._listed(s, a):
                if t == s2 and rr == r and d == terminated:
                    info["prob"] = p
                    break
        if self._taxi is not None:
            info["action_mask"] = self._taxi.mask(s2)
        return s2, self._reward(r), bool(terminated), bool(truncated), info

    def render(self) -> Optional[str]:
        """The text layout with '@' on the current state's cell for render_mode "ansi"; None
        for render_mode None (as Gymnasium's environments)."""
        if self.render_mode is None:
            return None
        return self._env.render()

    def close(self) -> None:
        """Closes the wrapped xsq.Env when this adapter created it (or close_env=True). Safe to
        call twice."""
        if self._close_env:
            self._env.close()

    def __repr__(self) -> str:
        spec = getattr(self, "spec", None)
        return "<XsqEnv %s>" % (spec.id if spec is not None else (self._name or "env"))


class _TaxiMask:
    """Gymnasium's Taxi action mask from the map text: south (0) below the last row, north (1)
    below the first, east (2) / west (3) where no wall ('|') is next to the cell, pickup (4)
    where the passenger waits at the taxi's cell, dropoff (5) with the passenger aboard at any of
    the four locations."""

    def __init__(self, layout: str) -> None:
        self.cache: Dict[int, np.ndarray] = {}
        self.rows = layout.split("\n")
        self.locs = []
        for letter in "RGYB":  # the four locations, in Gymnasium's index order
            for r, line in enumerate(self.rows[1:6]):
                c = line.find(letter)
                if c >= 0:
                    self.locs.append((r, (c - 1) // 2))

    def mask(self, state: int) -> np.ndarray:
        """The mask of `state`: a new np.int8 array of 6 entries (computed once per state)."""
        m = self.cache.get(state)
        if m is None:
            m = self.cache[state] = self._compute(state)
        return m.copy()

    def _compute(self, state: int) -> np.ndarray:
        dest = state % 4
        passenger = (state // 4) % 5
        col = (state // 20) % 5
        row = state // 100
        m = np.zeros(6, dtype=np.int8)
        m[0] = row < 4
        m[1] = row > 0
        m[2] = col < 4 and self.rows[row + 1][2 * col + 2] == ":"
        m[3] = col > 0 and self.rows[row + 1][2 * col] == ":"
        m[4] = passenger < 4 and (row, col) == self.locs[passenger]
        m[5] = passenger == 4 and ((row, col) == self.locs[dest] or (row, col) in self.locs)
        return m


def register_envs() -> List[str]:
    """Registers every built-in environment with Gymnasium under the xsq/ namespace (ENV_IDS);
    ids already registered are left alone. Returns the ids registered now. `import xsq` calls it
    when Gymnasium is importable; ImportError without Gymnasium."""
    if _gymnasium is None:
        raise ImportError("xsq.gym.register_envs needs Gymnasium (pip install gymnasium)")
    done = []
    registry = _gymnasium.registry
    for env_id, (name, fixed, steps, threshold) in ENV_IDS.items():
        if env_id in registry:
            continue
        kwargs: Dict[str, Any] = {"env": name}
        kwargs.update(fixed)
        if name != "mdp":  # an MDP file carries its own limit
            kwargs["max_steps"] = NO_LIMIT
        _gymnasium.register(id=env_id, entry_point="xsq.gym:XsqEnv", kwargs=kwargs,
                            max_episode_steps=steps, reward_threshold=threshold,
                            nondeterministic=False)
        done.append(env_id)
    return done


if HAVE_GYMNASIUM:
    register_envs()
