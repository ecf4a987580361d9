"""Hyperparameter search with held-out validation: an Optuna study over libxsq's configuration keys.

    import xsq.tune
    result = xsq.tune.tune({"xsq.delta": (0.6, 0.95), "xsq.threshold": ["linear", "visits"]},
                           seeds=range(0, 20), heldout_seeds=range(100, 200), n_trials=30,
                           storage="sqlite:///study.db", out_dir="tuning")

or, as a command, ``python3 -m xsq.tune --param xsq.delta=0.6:0.95 --param
xsq.threshold=linear,visits --storage sqlite:///study.db --out tuning`` (``--help``).

The search space maps configuration keys to a range, a tuple ``(lo, hi)`` or ``(lo, hi, "log")``
(a float range for a number key, an int range for an integer key: the key's type comes from
xsq.config_keys()), or to a list of choices. Each trial trains the algorithm once per (environment,
seed) with the library's protocol (Agent.train: README "The protocol") and scores the runs with one
objective (OBJECTIVES). The runs of a trial run in parallel on a thread pool: ctypes releases the
GIL for every call into libxsq, so the training loops run concurrently, and a run's numbers depend
on its configuration, environment and seed only, never on the thread count.

By default the best configurations are re-run on held-out seeds (and environments, where given)
that the search never saw, beside the algorithm's defaults and the comparison algorithms
(Q-learning by default); write_report() writes tuning.md and the figures. README "Tuning" tells the
whole protocol and what resuming a study guarantees.
"""

import argparse
import concurrent.futures
import dataclasses
import json
import math
import os
import re
import signal
import socket
import sqlite3
import sys
import threading
import time
from typing import (Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple,
                    Union)

import numpy as np

from . import _lib
from .core import Agent, Config, Env, algorithms, config_keys
from .experimental import env_from_spec
from .experimental import first_stable_maximum as _first_stable_maximum

__all__ = ["DEFAULT_ENVS", "OBJECTIVES", "Dimension", "EnvSpec", "RunResult", "TuneResult",
           "LEVEL_FRACTION", "TuningError", "default_level", "env_spec", "evaluate",
           "first_stable_maximum", "main", "parse_seeds", "parse_space", "score", "steps_to_level",
           "tune", "write_report"]

#: The objectives: name -> (direction, meaning). A trial's value is the mean over its runs.
OBJECTIVES: Dict[str, Tuple[str, str]] = {
    "steps": ("minimize", "steps to the first stable maximum, a failed run charged the budget"),
    "level": ("minimize", "steps to level L (the first step after which the greedy return never "
                          "drops below L), a run that does not reach it charged the budget"),
    "return": ("maximize", "final greedy return: the curve's last point (the stable maximum)"),
    "auc": ("maximize", "area under the learning curve divided by the budget: the mean greedy "
                        "return over training (trapezoids between evaluation points)"),
}

#: The default level L of objective "level" (the runner's --level default, docs/protocol.md):
#: optimum - LEVEL_FRACTION x (optimum - failure return).
LEVEL_FRACTION = 0.01

#: The default environments: the built-in scenarios (map B) 1, 2 and 3.
DEFAULT_ENVS: Tuple[str, ...] = ("scenario:1", "scenario:2", "scenario:3")

SpaceValue = Union[Tuple[Any, ...], Sequence[Any]]
EnvLike = Union[str, "EnvSpec", Callable[..., Env]]


class TuningError(ValueError):
    """Bad input to the tuner (space, environments, seeds, storage), raised before any trial."""


# --------------------------------------------------------------------------- the search space

@dataclasses.dataclass(frozen=True)
class Dimension:
    """One key of the search space: a range (kind "float" or "int", lo, hi, log) or a list of
    choices (kind "choice")."""

    key: str
    kind: str
    lo: Any = None
    hi: Any = None
    log: bool = False
    choices: Tuple[Any, ...] = ()

    def suggest(self, trial: Any) -> Any:
        """The trial's value of this key (optuna.Trial.suggest_*)."""
        if self.kind == "float":
            return trial.suggest_float(self.key, self.lo, self.hi, log=self.log)
        if self.kind == "int":
            return trial.suggest_int(self.key, self.lo, self.hi, log=self.log)
        return trial.suggest_categorical(self.key, list(self.choices))

    def describe(self) -> str:
        """The dimension as the command line writes it (KEY=lo:hi[:log] or KEY=a,b)."""
        if self.kind == "choice":
            return "%s=%s" % (self.key, ",".join(_text(c) for c in self.choices))
        return "%s=%s:%s%s" % (self.key, _text(self.lo), _text(self.hi), ":log" if self.log else "")


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def _probe(key: str, value: Any, what: str) -> None:
    """Sets `value` on a Config: a value the key refuses (type or range) is a TuningError."""
    try:
        Config({key: value}).close()
    except (ValueError, TypeError, OverflowError) as e:
        raise TuningError("search space: %s %r of key '%s' is not accepted: %s"
                          % (what, value, key, e)) from None


def parse_space(space: Mapping[str, SpaceValue]) -> List[Dimension]:
    """Checks a search space and returns its dimensions (in the mapping's order).

    A tuple (lo, hi) or (lo, hi, "log") is a range: floats for an "f64" key, ints for an "int"
    key; a list is choices. Errors (TuningError naming the key): an unknown key, a range for a
    string or boolean key, an empty range (lo >= hi), a non-integer bound of an integer key, a log
    range with lo <= 0, an empty or repeated choice list, and any bound or choice the key refuses.
    libxsq's C ABI gives a key's type but not its valid interval, so each bound (and the range's
    midpoint) and each choice is set on a Config, which refuses out-of-range values at once."""
    if not isinstance(space, Mapping) or not space:
        raise TuningError("the search space must be a non-empty mapping of configuration keys to "
                          "ranges (lo, hi) or lists of choices")
    kinds = {name: kind for name, kind, _ in config_keys()}
    dims = []
    for key, spec in space.items():
        if key not in kinds:
            raise TuningError("search space: unknown configuration key '%s' (xsq.config_keys() "
                              "lists the keys)" % key)
        kind = kinds[key]
        if isinstance(spec, tuple):
            log = False
            if len(spec) == 3 and spec[2] == "log":
                log, spec = True, spec[:2]
            if len(spec) != 2:
                raise TuningError("search space: key '%s': a range is (lo, hi) or (lo, hi, "
                                  "\"log\"), not %r" % (key, spec))
            lo, hi = spec
            if kind not in ("f64", "int"):
                raise TuningError("search space: key '%s' is a %s key: give a list of choices, "
                                  "not a range" % (key, "string" if kind == "str" else "boolean"))
            if kind == "int":
                if not all(isinstance(b, (int, np.integer)) and not isinstance(b, bool)
                           for b in (lo, hi)):
                    raise TuningError("search space: key '%s' is an integer key: its range "
                                      "needs integer bounds, not %r" % (key, (lo, hi)))
                lo, hi = int(lo), int(hi)
            else:
                if not all(isinstance(b, (int, float, np.integer, np.floating))
                           and not isinstance(b, bool) for b in (lo, hi)):
                    raise TuningError("search space: key '%s': range bounds must be numbers, "
                                      "not %r" % (key, (lo, hi)))
                lo, hi = float(lo), float(hi)
                if not (math.isfinite(lo) and math.isfinite(hi)):
                    raise TuningError("search space: key '%s': range bounds must be finite, "
                                      "not %r" % (key, (lo, hi)))
            if lo >= hi:
                raise TuningError("search space: key '%s': empty range (%s, %s): lo must be "
                                  "below hi" % (key, _text(lo), _text(hi)))
            if log and lo <= 0:
                raise TuningError("search space: key '%s': a log range needs lo > 0, not %s"
                                  % (key, _text(lo)))
            _probe(key, lo, "lower bound")
            _probe(key, hi, "upper bound")
            _probe(key, (lo + hi) // 2 if kind == "int" else (lo + hi) / 2, "midpoint")
            dims.append(Dimension(key, "int" if kind == "int" else "float", lo, hi, log))
        elif isinstance(spec, (list, np.ndarray)) or (isinstance(spec, Sequence)
                                                       and not isinstance(spec, (str, bytes))):
            choices = tuple(spec)
            if not choices:
                raise TuningError("search space: key '%s': the list of choices is empty" % key)
            if len(set(map(repr, choices))) != len(choices):
                raise TuningError("search space: key '%s': repeated choices in %r"
                                  % (key, list(choices)))
            for c in choices:
                if not isinstance(c, (bool, int, float, str)):
                    raise TuningError("search space: key '%s': choice %r is not a bool, int, "
                                      "float or str" % (key, c))
                _probe(key, c, "choice")
            dims.append(Dimension(key, "choice", choices=choices))
        else:
            raise TuningError("search space: key '%s': give a range tuple (lo, hi) or a list of "
                              "choices, not %r" % (key, spec))
    return dims


# --------------------------------------------------------------------------- environments

@dataclasses.dataclass(frozen=True)
class EnvSpec:
    """An environment of the tuner: `make(config)` returns a new xsq.Env (one per run, so that
    runs can go on in parallel; `config` holds the run's keys, env.* ones included), `label`
    names it in reports, `steps` is its learning budget (None: the tuner's), `failure_return`
    the return at or below which a run's stable maximum counts as failed (None: no run fails),
    `level` the level L of objective "level" (None: none; env_spec gives default_level())."""

    label: str
    make: Callable[[Config], Env]
    steps: Optional[int] = None
    failure_return: Optional[float] = None
    level: Optional[float] = None


def default_level(env: Env) -> Optional[float]:
    """The default level L of an environment, the runner's --level default: with the optimum
    M* of Env.solve() (value iteration on the exact model) and the failure return F,
    L = M* - LEVEL_FRACTION x (M* - F) (the grid world's scenarios: 94 - 2.94 = 91.06, 85.12,
    78.19); M* - LEVEL_FRACTION x |M*| without a failure return; None without a model. solve()
    gives the stationary optimum, the runner's finite-horizon one on the grid world; where the
    step limit makes them differ (frozenlake) give `level=` to tune() to match the runner."""
    try:
        _, optimum = env.solve()
    except (_lib.XsqError, ValueError, RuntimeError):
        return None
    failure = env.failure_return
    if failure is not None and failure < optimum:
        return optimum - LEVEL_FRACTION * (optimum - failure)
    return optimum - LEVEL_FRACTION * abs(optimum)


def env_spec(spec: EnvLike) -> EnvSpec:
    """An EnvSpec from "scenario:K" (the paper's scenario K, "grid:scenario=K"), "NAME" or
    "NAME:param=value,..." (a registered environment, xsq.environments(), with its keys, read by
    libxsq's spec parser as the runner's --env: xsq.experimental.parse_env_spec), each
    optionally followed by "@STEPS" (its budget), or from a callable config -> Env, or an
    EnvSpec. An unknown name or scenario is a TuningError (the environment is built once to check
    it)."""
    if isinstance(spec, EnvSpec):
        built = spec
    elif callable(spec):
        name = getattr(spec, "__name__", "env")
        probe = spec(Config())
        if not isinstance(probe, Env):
            raise TuningError("environment %s: the callable must return an xsq.Env, not %s"
                              % (name, type(probe).__name__))
        built = EnvSpec(name, spec, None, probe.failure_return, default_level(probe))
        probe.close()
    elif isinstance(spec, str):
        text, steps = spec, None
        if "@" in text:
            text, budget = text.rsplit("@", 1)
            if not budget.isdigit() or int(budget) < 1:
                raise TuningError("environment '%s': the budget after '@' must be a positive "
                                  "integer, not '%s'" % (spec, budget))
            steps = int(budget)
        label = text
        name, _, params = text.partition(":")
        if name == "scenario":
            # "scenario:K", the tuner's spelling of the paper's scenario K: the grid world's
            # "grid:scenario=K" (the label stays as written).
            if params not in ("1", "2", "3"):
                raise TuningError("environment '%s': the built-in scenarios are scenario:1, "
                                  "scenario:2 and scenario:3" % spec)
            text = "grid:scenario=" + params

        # libxsq's own spec parser (the runner's --env), through xsq.experimental: the spec's
        # values over the run's keys (a run setting one of them otherwise is refused).
        def make(config: Config, text: str = text) -> Env:
            return env_from_spec(text, config)
        try:
            probe = make(Config())
        except (_lib.XsqError, ValueError, KeyError, LookupError) as e:
            raise TuningError("environment '%s': %s" % (spec, e)) from None
        built = EnvSpec(label, make, steps, probe.failure_return, default_level(probe))
        probe.close()
    else:
        raise TuningError("an environment is a spec string, an EnvSpec or a callable returning "
                          "an xsq.Env, not %r" % (spec,))
    if built.steps is not None and built.steps < 1:
        raise TuningError("environment %s: steps must be >= 1" % built.label)
    return built


# --------------------------------------------------------------------------- the protocol

def first_stable_maximum(curve: np.ndarray) -> Tuple[float, int]:
    """(M, its step) of a learning curve, rows (step, mean return): M = max_k min(R_k..R_K), its
    step the step of the first k that attains it (docs/protocol.md). The metric is libxsq's
    (xsq.experimental.first_stable_maximum, the runner's); the step is read from the curve."""
    r = np.asarray(curve, dtype=float)
    if r.ndim != 2 or r.shape[0] == 0 or r.shape[1] != 2:
        raise ValueError("a learning curve is a non-empty (n, 2) array, not of shape %s"
                         % (r.shape,))
    m, index, _ = _first_stable_maximum(r[:, 1])
    return m, int(r[index, 0])


def steps_to_level(curve: np.ndarray, level: float) -> Tuple[bool, int]:
    """(reached, step) of a learning curve, rows (step, mean return), for the level L: the step of
    the first point from which the curve never drops below L (R_j >= L for every later j), as the
    runner's steps to level L (docs/protocol.md). A curve whose last point is below L did not
    reach it: (False, the last point's step), censored at the budget."""
    r = np.asarray(curve, dtype=float)
    if r.ndim != 2 or r.shape[0] == 0 or r.shape[1] != 2:
        raise ValueError("a learning curve is a non-empty (n, 2) array, not of shape %s"
                         % (r.shape,))
    if not math.isfinite(level):
        raise ValueError("the level must be finite, not %r" % level)
    below = np.nonzero(r[:, 1] < level)[0]
    if below.size == 0:
        return True, int(r[0, 0])
    last = int(below[-1])
    if last == r.shape[0] - 1:
        return False, int(r[-1, 0])
    return True, int(r[last + 1, 0])


@dataclasses.dataclass(frozen=True)
class RunResult:
    """One run: its environment label, seed, first stable maximum `m` and `step`, whether it
    failed, the final greedy return, the area under the curve / budget and the budget; with a
    level (EnvSpec.level), the step from which it held the level (`level_step`, the budget when
    not reached) and whether it reached it."""

    env: str
    seed: int
    m: float
    step: int
    failed: bool
    final: float
    auc: float
    budget: int
    level_step: Optional[int] = None
    level_reached: bool = False


def score(run: RunResult, objective: str) -> float:
    """The run's value for `objective` (OBJECTIVES): steps (a failed run: the budget), steps to
    the level (a run that did not reach it: the budget), the final return, or the area under the
    curve."""
    if objective == "steps":
        return float(run.budget if run.failed else run.step)
    if objective == "level":
        if run.level_step is None:
            raise TuningError("run on '%s' has no level: give tune(level=...) for an environment "
                              "without an exact model" % run.env)
        return float(run.level_step if run.level_reached else run.budget)
    if objective == "return":
        return run.final
    if objective == "auc":
        return run.auc
    raise TuningError("unknown objective '%s' (one of %s)" % (objective, ", ".join(OBJECTIVES)))


def _one_run(algorithm: str, values: Mapping[str, Any], env: EnvSpec, seed: int, steps: int,
             eval_every: int, eval_episodes: int, stop: threading.Event) -> Optional[RunResult]:
    budget = env.steps or steps
    with Config(values) as cfg:
        e = env.make(cfg)
        with e, Agent(algorithm, e, cfg) as agent:
            curve = agent.train(e, steps=budget, eval_every=eval_every,
                                eval_episodes=eval_episodes, seed=seed,
                                on_eval=lambda _s, _m: stop.is_set())
    if stop.is_set():
        return None
    m, step = first_stable_maximum(curve)
    failed = env.failure_return is not None and m <= env.failure_return
    x, y = curve[:, 0], curve[:, 1]
    auc = float(np.sum((y[1:] + y[:-1]) / 2 * np.diff(x)) / budget) if len(x) > 1 else float(y[0])
    reached, level_step = (False, None) if env.level is None else steps_to_level(curve, env.level)
    return RunResult(env.label, int(seed), m, step, bool(failed), float(y[-1]), auc, int(budget),
                     level_step, bool(reached))


def evaluate(values: Mapping[str, Any], envs: Sequence[EnvLike] = DEFAULT_ENVS,
             seeds: Iterable[int] = range(20), algorithm: str = "xsq", steps: int = 80000,
             eval_every: int = 500, eval_episodes: int = 21, threads: Optional[int] = None,
             executor: Optional[concurrent.futures.Executor] = None,
             on_seed: Optional[Callable[[int, List[RunResult]], bool]] = None
             ) -> List[RunResult]:
    """Trains `algorithm` with the configuration `values` once per (seed, environment), seeds in
    order, on a pool of `threads` threads (default: os.cpu_count()), and returns the runs in that
    order. After each seed's runs, on_seed(i, runs so far) may return True to stop: the runs not
    started are dropped, those running stop at their next evaluation, and the list so far is
    returned. The results do not depend on the thread count."""
    specs = [env_spec(e) for e in envs]
    seeds = [int(s) for s in seeds]
    own = executor is None
    pool = executor or concurrent.futures.ThreadPoolExecutor(max_workers=threads or
                                                             os.cpu_count() or 1)
    stop = threading.Event()
    futures = [pool.submit(_one_run, algorithm, dict(values), e, s, steps, eval_every,
                           eval_episodes, stop) for s in seeds for e in specs]
    runs: List[RunResult] = []
    try:
        for i in range(len(seeds)):
            for f in futures[i * len(specs):(i + 1) * len(specs)]:
                r = f.result()
                assert r is not None
                runs.append(r)
            if on_seed is not None and on_seed(i, runs):
                break
    finally:
        stop.set()
        for f in futures:
            f.cancel()
        concurrent.futures.wait(futures)
        if own:
            pool.shutdown()
    return runs


def _summary(runs: Sequence[RunResult], objective: str) -> Dict[str, Any]:
    vals = np.array([score(r, objective) for r in runs])
    n = len(vals)
    return {"runs": n, "mean": float(vals.mean()) if n else float("nan"),
            "se": float(vals.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0,
            "failed": sum(r.failed for r in runs),
            "m": float(np.mean([r.m for r in runs])) if n else float("nan")}


# --------------------------------------------------------------------------- the study

@dataclasses.dataclass
class TuneResult:
    """What tune() found: the study, its settings, the validated configurations and the figures'
    data. `validation` rows: {"name", "algorithm", "values", "search" (summary on the search seeds
    and environments, None for a comparison), "heldout": {env label: summary},
    "heldout_search_envs": summary, "heldout_runs": {env label or "all search environments":
    [(seed, score, first stable maximum reward M)] in (seed, environment) order}}."""

    study: Any
    settings: Dict[str, Any]
    dims: List[Dimension]
    validation: List[Dict[str, Any]]
    importances: Dict[str, float]
    importance_method: str
    wall_seconds: float


def _with_level(specs: Sequence[EnvSpec],
                level: Union[None, float, Mapping[str, float]]) -> List[EnvSpec]:
    """The specs with tune()'s `level` over their default levels."""
    if level is None:
        return list(specs)
    if isinstance(level, Mapping):
        return [dataclasses.replace(s, level=_level_value(level[s.label], s.label))
                if s.label in level else s for s in specs]
    value = _level_value(level, "every environment")
    return [dataclasses.replace(s, level=value) for s in specs]


def _level_value(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(v)):
        raise TuningError("level of %s: a finite number, not %r" % (where, v))
    return float(v)


def _check_storage(storage: Optional[str]) -> Optional[str]:
    """The storage URL; a path is taken as an SQLite file. An existing file that is not an Optuna
    SQLite database is a TuningError (checked before Optuna opens, and so changes, it)."""
    if storage is None:
        return None
    if storage.startswith("journal:"):
        return _check_journal(storage)
    if "://" not in storage:
        storage = "sqlite:///" + os.path.abspath(storage)
    if storage.startswith("sqlite:///"):
        path = storage[len("sqlite:///"):]
        if os.path.isdir(path):
            raise TuningError("storage %s is a folder, not an SQLite file" % path)
        if os.path.exists(path) and os.path.getsize(path) > 0:
            with open(path, "rb") as f:
                head = f.read(16)
            if head != b"SQLite format 3\x00":
                raise TuningError("storage %s is not an Optuna database (not an SQLite file)"
                                  % path)
            try:
                con = sqlite3.connect("file:%s?mode=ro" % path, uri=True)
                try:
                    tables = {r[0] for r in con.execute(
                        "SELECT name FROM sqlite_master WHERE type='table'")}
                finally:
                    con.close()
            except sqlite3.DatabaseError as e:
                raise TuningError("storage %s is not an Optuna database: %s" % (path, e)) from None
            if not {"studies", "trials", "version_info"} <= tables:
                raise TuningError("storage %s is an SQLite database but not an Optuna one (no "
                                  "tables studies, trials, version_info; it has: %s)"
                                  % (path, ", ".join(sorted(tables)) or "none"))
        elif not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            raise TuningError("storage %s: folder %s does not exist"
                              % (path, os.path.dirname(os.path.abspath(path))))
    return storage


# --------------------------------------------------------------------------- storage and workers

#: Seconds after which a lock file (the journal's, or the one around a worker's ask) is taken as
#: left by a dead process and broken: each is held for a few file operations, milliseconds.
LOCK_GRACE_SECONDS = 60.0


class _NoLock:
    """The lock of a study in memory or on a server: none."""

    def __enter__(self) -> "_NoLock":
        return self

    def __exit__(self, *exc: Any) -> None:
        pass


class _FileLock:
    """An exclusive lock file for processes on one machine or on many sharing a file system (NFS
    included): os.symlink() creates it atomically (Optuna's JournalFileSymlinkLock), release()
    renames it away. A lock older than `grace` seconds (its holder was killed, kill -9 or a node
    lost, while it held it) is broken, which Optuna 3.1's own lock never does: the journal's
    writers would wait for it forever. Also the journal's lock (JournalFileStorage(lock_obj=))."""

    def __init__(self, path: str, grace: float = LOCK_GRACE_SECONDS) -> None:
        self._path = path
        self._grace = grace
        self._target = os.path.basename(path)
        self._away = "%s.%s.release" % (path, os.urandom(8).hex())

    def acquire(self) -> bool:
        sleep = 0.001
        while True:
            try:
                os.symlink(self._target, self._path)
                return True
            except FileExistsError:
                try:
                    age = time.time() - os.lstat(self._path).st_mtime
                except FileNotFoundError:
                    continue
                if age > self._grace:
                    broken = "%s.%s.broken" % (self._path, os.urandom(8).hex())
                    try:
                        os.rename(self._path, broken)
                        os.unlink(broken)
                    except FileNotFoundError:
                        pass
                    continue
                time.sleep(sleep)
                sleep = min(2 * sleep, 0.05)

    def release(self) -> None:
        os.rename(self._path, self._away)
        os.unlink(self._away)

    def __enter__(self) -> "_FileLock":
        self.acquire()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


def _storage_file(url: Optional[str]) -> Optional[str]:
    """The file of a journal or SQLite storage (None for memory or a server's URL)."""
    if url is None:
        return None
    if url.startswith("journal:"):
        return url[len("journal:"):]
    if url.startswith("sqlite:///"):
        return url[len("sqlite:///"):]
    return None


def _check_journal(storage: str) -> str:
    """journal:PATH, PATH made absolute; checked as _check_storage checks an SQLite file."""
    path = storage[len("journal:"):]
    if not path:
        raise TuningError("storage journal:PATH needs a path")
    path = os.path.abspath(path)
    if os.path.isdir(path):
        raise TuningError("storage %s is a folder, not a journal file" % path)
    if not os.path.isdir(os.path.dirname(path)):
        raise TuningError("storage %s: folder %s does not exist" % (path, os.path.dirname(path)))
    if os.path.exists(path) and os.path.getsize(path) > 0:
        with open(path, "rb") as f:
            head = f.readline(1 << 20)
        try:
            first = json.loads(head)
        except ValueError:
            first = None
        if not isinstance(first, dict) or "op_code" not in first:
            raise TuningError("storage %s is not an Optuna journal (its first line is not a "
                              "journal record)" % path)
    return "journal:" + path


def _open_storage(optuna: Any, url: Optional[str]) -> Any:
    """What optuna.create_study(storage=) takes: the URL, or for journal:PATH Optuna 3.1's
    JournalStorage(JournalFileStorage(PATH)) with a lock that is broken when stale."""
    if url is None or not url.startswith("journal:"):
        return url
    import warnings

    path = _storage_file(url)
    with warnings.catch_warnings():  # JournalStorage is "experimental" in Optuna 3.1
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.JournalStorage(_journal_file(optuna)(
            path, lock_obj=_FileLock(path + ".lock")))


def _journal_file(optuna: Any) -> Any:
    """Optuna 3.1's JournalFileStorage, reading only complete lines. Its own read_logs iterates
    over the file while other processes append to it: a record being written is read as a torn
    line and its rest as the next one, and that torn line, followed by a line, is raised as a
    JSONDecodeError (seen with three workers). Here a last line without its newline is left for
    the next read; appending starts a new line when the file does not end with one (a writer
    killed in the middle of its record), and a complete line that is not JSON (that torn record)
    is skipped, and not numbered, by every reader alike: a write that never happened."""

    class JournalFile(optuna.storages.JournalFileStorage):  # type: ignore[misc]
        def read_logs(self, log_number_from: int) -> List[Dict[str, Any]]:
            number = log_number_from if log_number_from in self._log_number_offset else 0
            offset = self._log_number_offset[number]
            with open(self._file_path, "rb") as f:
                f.seek(offset)
                data = f.read()
            logs: List[Dict[str, Any]] = []
            pos = 0
            while True:
                end = data.find(b"\n", pos)
                if end < 0:  # a record still being written: read it next time
                    return logs
                line = data[pos:end + 1]
                offset += len(line)
                pos = end + 1
                try:
                    log = json.loads(line)
                except ValueError:  # a torn record: not a record, not numbered
                    continue
                number += 1
                self._log_number_offset[number] = offset
                if number > log_number_from:
                    logs.append(log)

        def append_logs(self, logs: List[Dict[str, Any]]) -> None:
            text = "".join(json.dumps(log) + "\n" for log in logs).encode("utf-8")
            self._lock.acquire()
            try:
                with open(self._file_path, "a+b") as f:
                    if f.seek(0, os.SEEK_END) > 0:
                        f.seek(-1, os.SEEK_END)
                        if f.read(1) != b"\n":
                            text = b"\n" + text
                    f.write(text)
                    f.flush()
                    os.fsync(f.fileno())
            finally:
                self._lock.release()

    return JournalFile


def _process_start(pid: int) -> Optional[str]:
    """The start time of process `pid` (field 22 of /proc/PID/stat), to tell it from a later
    process given the same pid; None where there is no /proc or no such process."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


#: The tune() calls of this process running now (tokens in their trials' "xsq.worker").
_LIVE_CALLS: set = set()


def _worker_id(token: str, heartbeat: float) -> Dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid(),
            "start": _process_start(os.getpid()), "call": token, "heartbeat": heartbeat}


def _stale(trial: Any, now: float) -> bool:
    """True when a RUNNING trial's process is gone: it has no "xsq.worker" (a process that died
    before it wrote one, or an older xsq.tune), it is this process's but of no tune() call still
    running, its process on this host is gone (or the pid is another process's now), or, on
    another host, its heartbeat is older than 4 of its intervals (and 10 s)."""
    w = trial.user_attrs.get("xsq.worker")
    if not isinstance(w, dict):
        return True
    if w.get("host") == socket.gethostname():
        if w.get("pid") == os.getpid():
            return w.get("call") not in _LIVE_CALLS
        start = _process_start(int(w.get("pid", 0)))
        if start is not None or os.path.isdir("/proc"):
            return start is None or start != w.get("start")
    beat = trial.user_attrs.get("xsq.heartbeat", 0.0)
    return now - float(beat) > max(10.0, 4 * float(w.get("heartbeat", 30.0)))


class _Heartbeat:
    """Writes "xsq.heartbeat" (time.time()) on a running trial every `every` seconds, from a
    thread, so that workers on other hosts can tell a running trial from one of a dead worker."""

    def __init__(self, trial: Any, every: float) -> None:
        self._trial, self._every = trial, every
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="xsq.tune heartbeat", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self._every):
            try:
                self._trial.set_user_attr("xsq.heartbeat", time.time())
            except Exception:  # noqa: BLE001 - a missed beat only makes the trial look older
                pass

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


_DROPPED = ("trial %d was taken as dead by another process (no heartbeat in time) and marked "
            "failed there: its result is dropped, its configuration runs again")


def _taken(study: Any, number: int) -> bool:
    """True when trial `number`, which this process runs, is no longer RUNNING in the storage:
    another process took it as dead (_stale) and marked it failed."""
    return any(t.number == number and t.state.name != "RUNNING"
               for t in study.get_trials(deepcopy=False))


def _rerun_pending(study: Any, optuna: Any, names: Sequence[str]) -> Optional[Any]:
    """The oldest failed trial whose configuration has not run again: no later trial has its
    parameters or names it in "xsq.rerun_of". A trial failed before all its parameters were
    suggested is left: it never had a whole configuration, and a new trial fills its place in
    the budget."""
    state = optuna.trial.TrialState
    trials = study.get_trials(deepcopy=False)
    for t in trials:
        if t.state != state.FAIL or set(t.params) != set(names):
            continue
        later = [u for u in trials if u.number > t.number]
        if not any(u.params == t.params or u.user_attrs.get("xsq.rerun_of") == t.number
                   for u in later):
            return t
    return None


def _import_optuna() -> Any:
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ImportError("xsq.tune needs Optuna: apt-get install python3-optuna") from None
    return optuna


def _seeded_sampler(optuna: Any, seed: int, finished: int, n_startup: int) -> Any:
    """The TPE sampler of the next trial, seeded from the study seed and the number of finished
    trials, so that a resumed study samples what an uninterrupted one would have."""
    return optuna.samplers.TPESampler(seed=(seed * 1000003 + finished) % 2**32,
                                      n_startup_trials=n_startup)


def _finished(study: Any, optuna: Any) -> List[Any]:
    states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    return study.get_trials(deepcopy=False, states=states)


def _importances(study: Any, optuna: Any) -> Tuple[Dict[str, float], str]:
    """Optuna's fANOVA importances, or (without scikit-learn, which Debian's python3-optuna does
    not pull in) the fallback: each parameter's share of the variance of the completed trials'
    values explained by that parameter alone (correlation ratio eta^2 over its categories, or over
    quartile bins of a range), normalised to sum 1."""
    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if len(complete) < 2:
        return {}, "too few completed trials"
    try:
        return dict(optuna.importance.get_param_importances(study)), "Optuna fANOVA"
    except ImportError:
        pass
    values = np.array([t.value for t in complete])
    total = float(((values - values.mean()) ** 2).sum())
    raw: Dict[str, float] = {}
    for name in sorted({p for t in complete for p in t.params}):
        xs = [t.params.get(name) for t in complete]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs) and \
                len(set(xs)) > 4:
            edges = np.quantile(np.array(xs, dtype=float), [0.25, 0.5, 0.75])
            groups = np.searchsorted(edges, np.array(xs, dtype=float), side="right")
        else:
            labels = sorted(set(map(repr, xs)))
            groups = np.array([labels.index(repr(x)) for x in xs])
        between = sum(len(values[groups == g]) * (values[groups == g].mean() - values.mean()) ** 2
                      for g in set(groups.tolist()))
        raw[name] = float(between / total) if total > 0 else 0.0
    norm = sum(raw.values())
    out = {k: (v / norm if norm > 0 else 0.0) for k, v in raw.items()}
    return dict(sorted(out.items(), key=lambda kv: -kv[1])), \
        "fallback (scikit-learn missing): correlation ratio eta^2 of each parameter alone"


def tune(space: Mapping[str, SpaceValue], envs: Sequence[EnvLike] = DEFAULT_ENVS,
         seeds: Iterable[int] = range(20), algorithm: str = "xsq",
         objective: str = "steps", n_trials: int = 30, steps: int = 80000, eval_every: int = 500,
         eval_episodes: int = 21, base: Optional[Mapping[str, Any]] = None,
         heldout_seeds: Optional[Iterable[int]] = range(100, 200),
         heldout_envs: Sequence[EnvLike] = (), compare: Sequence[str] = ("q",), top: int = 3,
         threads: Optional[int] = None, storage: Optional[str] = None,
         study_name: str = "xsq-tune", sampler_seed: int = 0, n_startup_trials: int = 10,
         prune: bool = True, out_dir: Optional[str] = None,
         progress: Optional[Callable[[str], None]] = None,
         level: Union[None, float, Mapping[str, float]] = None, worker: bool = False,
         heartbeat: float = 30.0) -> TuneResult:
    """Runs (or resumes) an Optuna study over `space` and validates its best configurations.

    space: configuration key -> (lo, hi) / (lo, hi, "log") / [choices] (parse_space). envs: the
    search environments (env_spec; default the three built-in scenarios). seeds: the search seeds.
    Each trial trains `algorithm` with `base` plus the trial's values on every (seed, environment),
    `threads` runs at a time, and its value is the mean of `objective` (OBJECTIVES) over the runs.
    Pruning (prune=True): after each seed the running mean is reported (step = seeds done) and
    Optuna's MedianPruner stops a trial worse than the median of earlier trials at that step (from
    the 6th trial and the 4th seed on). `n_trials` is the number of finished (complete or pruned)
    trials the study should hold: with `storage` (an Optuna URL, or a path taken as an SQLite file)
    the study is loaded if it exists and only the missing trials run. A trial interrupted (Ctrl-C,
    a kill) is marked failed and its configuration tried again; each trial's TPE sampler is seeded
    from `sampler_seed` and the number of finished trials, so a resumed study runs the same
    configurations, with the same values, as one never interrupted.

    Validation (heldout_seeds=None or empty to skip): the `top` best configurations, the
    algorithm's defaults (`base` alone) and each algorithm of `compare` (defaults, `base` keys
    included) are trained on the held-out seeds on envs + heldout_envs. Held-out seeds that are
    also search seeds are a TuningError. out_dir: write_report() there. Every input is checked
    (TuningError) before any trial runs.

    level: the level L of objective "level" (steps to level L, a run that does not reach it
    charged the budget): None for each environment's default_level() (the runner's --level
    default), a number for every environment, or a mapping environment label -> L (the others
    keep their default). An environment left without a level (no exact model) is a TuningError
    with objective "level".

    storage "journal:PATH" is Optuna's JournalStorage(JournalFileStorage(PATH)), one file that
    processes on many hosts append to (NFS included). worker=True runs trials of the study (made
    if it does not exist) until it holds n_trials finished or running ones, then returns without
    validation (out_dir must be None): N workers on one storage file share the study, and a run
    without worker=True afterwards (it waits for trials still running elsewhere) validates and
    reports. A running trial's "xsq.heartbeat" attribute is written every `heartbeat` seconds;
    one whose process is gone (same host: by its pid; another host: no heartbeat for 4 intervals)
    is marked failed by the next worker or run, and its configuration runs again. README
    "Tuning", "On a cluster"."""
    optuna = _import_optuna()
    say = progress or (lambda _m: None)
    if objective not in OBJECTIVES:
        raise TuningError("unknown objective '%s' (one of %s)" % (objective, ", ".join(OBJECTIVES)))
    dims = parse_space(space)
    base = dict(base or {})
    for key, value in base.items():
        if key in space:
            raise TuningError("key '%s' is both in the search space and fixed in base" % key)
        _probe(key, value, "fixed value")
    for name, what in ((n_trials, "n_trials"), (steps, "steps"), (eval_every, "eval_every"),
                       (eval_episodes, "eval_episodes"), (top, "top")):
        if not isinstance(name, int) or name < 1:
            raise TuningError("%s must be an integer >= 1, not %r" % (what, name))
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise TuningError("the search seeds must be a non-empty list without repeats")
    held = [int(s) for s in (heldout_seeds or ())]
    if len(set(held)) != len(held):
        raise TuningError("the held-out seeds repeat a seed")
    common = sorted(set(held) & set(seeds))
    if common:
        raise TuningError("held-out seeds %s are also search seeds: a tuned result must not be "
                          "reported on the seeds it was tuned on" % common[:5])
    specs = [env_spec(e) for e in envs]
    if not specs:
        raise TuningError("give at least one search environment")
    extra = [env_spec(e) for e in heldout_envs]
    labels = [s.label for s in specs + extra]
    if len(set(labels)) != len(labels):
        raise TuningError("environments repeat: %s" % ", ".join(labels))
    if isinstance(level, Mapping):
        unknown = [k for k in level if k not in labels]
        if unknown:
            raise TuningError("level: %s is not one of the environments (%s)"
                              % (", ".join(map(str, unknown)), ", ".join(labels)))
    specs, extra = _with_level(specs, level), _with_level(extra, level)
    if objective == "level":
        missing = [s.label for s in specs + extra if s.level is None]
        if missing:
            raise TuningError("objective 'level': %s has no level (no exact model): give "
                              "level=L" % ", ".join(missing))
    for a in (algorithm, *compare):
        if a not in algorithms():
            raise TuningError("unknown algorithm '%s' (one of %s)" % (a, ", ".join(algorithms())))
    # Each bound and choice off the base configuration, on every environment: what a Config
    # accepts at set time but an environment or agent refuses (env.grid.actions, combinations).
    for d in dims:
        probes = d.choices if d.kind == "choice" else (d.lo, d.hi)
        for v in probes:
            for spec in specs + extra:
                try:
                    with Config(dict(base, **{d.key: v})) as cfg:
                        e = spec.make(cfg)
                        with e:
                            Agent(algorithm, e, cfg).close()
                except (_lib.XsqError, ValueError, KeyError) as ex:
                    raise TuningError("search space: %s=%s is refused on %s: %s"
                                      % (d.key, _text(v), spec.label, ex)) from None
    url = _check_storage(storage)
    settings = {"space": [d.describe() for d in dims], "envs": [s.label for s in specs],
                "budgets": [s.steps or steps for s in specs], "seeds": seeds,
                "algorithm": algorithm, "objective": objective, "steps": steps,
                "eval_every": eval_every, "eval_episodes": eval_episodes,
                "base": {k: _text(v) for k, v in base.items()}, "sampler_seed": sampler_seed,
                "n_startup_trials": n_startup_trials, "prune": prune}
    if objective == "level":  # only then, so that studies of the other objectives still resume
        settings["levels"] = [s.level for s in specs]
    direction = OBJECTIVES[objective][0]
    if not (isinstance(heartbeat, (int, float)) and not isinstance(heartbeat, bool)
            and 0 < heartbeat < 1e6):
        raise TuningError("heartbeat must be a positive number of seconds, not %r" % (heartbeat,))
    lock_path = _storage_file(url)
    if worker:
        if lock_path is None:
            raise TuningError("a worker needs a storage file that every worker opens: "
                              "--storage journal:PATH (many hosts, NFS) or an SQLite file (one "
                              "host), not %s" % (storage or "memory"))
        if out_dir is not None:
            raise TuningError("a worker writes no report: run the command without --worker "
                              "(and with --out) once the workers are done")
    # Opening the study, failing the trials of dead processes and asking for a trial hold this
    # lock, so that workers count the trials the same way and never start more than n_trials.
    lock: Any = _FileLock(lock_path + ".xsq-ask.lock") if lock_path else _NoLock()
    try:
        with lock:
            study = optuna.create_study(storage=_open_storage(optuna, url),
                                        study_name=study_name, direction=direction,
                                        load_if_exists=True,
                                        pruner=optuna.pruners.MedianPruner(
                                            n_startup_trials=5, n_warmup_steps=3)
                                        if prune else optuna.pruners.NopPruner())
            stored = study.user_attrs.get("xsq.tune")
            if stored is None:
                study.set_user_attr("xsq.tune", settings)
    except Exception as e:  # noqa: BLE001 - Optuna's storage errors: name the storage
        raise TuningError("storage %s: cannot open the study: %s: %s"
                          % (storage, type(e).__name__, e)) from None
    if stored is not None and stored != json.loads(json.dumps(settings)):
        diff = [k for k in settings if json.loads(json.dumps(settings[k])) != stored.get(k)]
        raise TuningError("study '%s' in %s was made with other settings (%s differ): give "
                          "another --study-name or storage" % (study_name, storage,
                                                               ", ".join(diff)))

    state = optuna.trial.TrialState
    names = [d.key for d in dims]
    token = os.urandom(8).hex()
    ran = 0
    start = time.monotonic()
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=threads or os.cpu_count() or 1)
    _LIVE_CALLS.add(token)
    try:
        waiting = False
        while True:
            trial = None
            with lock:
                # Trials left RUNNING by a process that is gone (killed, Ctrl-C inside Optuna's
                # storage): failed, and their configuration runs again (_rerun_pending).
                now = time.time()
                for t in study.get_trials(deepcopy=False, states=(state.RUNNING,)):
                    if _stale(t, now):
                        study.tell(t.number, state=state.FAIL)
                        say("trial %d was interrupted: marked failed, its configuration runs "
                            "again" % t.number)
                # One snapshot for both counts: a trial that finishes between two reads (its
                # tell does not wait for this lock) would be in neither.
                snapshot = [t.state for t in study.get_trials(deepcopy=False)]
                done = snapshot.count(state.COMPLETE) + snapshot.count(state.PRUNED)
                running = snapshot.count(state.RUNNING)
                if done >= n_trials:
                    break
                if done + running < n_trials:
                    rerun = _rerun_pending(study, optuna, names)
                    if rerun is not None:
                        study.enqueue_trial(rerun.params,
                                            user_attrs={"xsq.rerun_of": rerun.number})
                        say("trial %d failed: its configuration runs again" % rerun.number)
                    # Seeded from the trials finished or running (one process: finished), so
                    # that each trial of concurrent workers gets its own seed.
                    study.sampler = _seeded_sampler(optuna, sampler_seed, done + running,
                                                    n_startup_trials)
                    trial = study.ask()
                    trial.set_user_attr("xsq.worker", dict(_worker_id(token, float(heartbeat)),
                                                           sampler_count=done + running))
                    trial.set_user_attr("xsq.heartbeat", time.time())
            if trial is None:  # the other trials of the budget run in other processes
                if worker:
                    break
                if not waiting:
                    say("waiting for %d trial(s) running in other processes" % running)
                    waiting = True
                time.sleep(min(float(heartbeat), 1.0))
                continue
            waiting = False
            values = dict(base, **{d.key: d.suggest(trial) for d in dims})
            pruned = [False]

            def on_seed(i: int, runs: List[RunResult], trial: Any = trial) -> bool:
                mean = _summary(runs, objective)["mean"]
                trial.report(mean, i)
                if prune and i + 1 < len(seeds) and trial.should_prune():
                    pruned[0] = True
                    return True
                return False

            beat = _Heartbeat(trial, float(heartbeat))
            try:
                runs = evaluate(values, specs, seeds, algorithm, steps, eval_every, eval_episodes,
                                executor=pool, on_seed=on_seed)
            except BaseException as e:
                beat.stop()
                if isinstance(e, RuntimeError) and _taken(study, trial.number):
                    say(_DROPPED % trial.number)
                    continue
                try:
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                except Exception:  # noqa: BLE001 - the storage may refuse after an interrupt
                    # A Ctrl-C inside Optuna's storage (trial.report) can leave the interrupted
                    # SQLite statement holding its lock, so this write fails ("database is
                    # locked"). The trial then stays RUNNING, as after a killed process: the next
                    # run of the command marks it failed and runs its configuration again. The
                    # original exception is the one raised.
                    pass
                if isinstance(e, (_lib.XsqError, ValueError)):
                    raise TuningError("trial %d (%s) failed: %s; the study stops here (resuming "
                                      "would try this configuration again): change the space or "
                                      "the fixed keys" % (trial.number, values, e)) from None
                raise
            beat.stop()
            ran += 1
            summ = _summary(runs, objective)
            try:
                trial.set_user_attr("summary", {k: summ[k] for k in ("runs", "se", "failed")})
                if pruned[0]:
                    study.tell(trial, state=state.PRUNED)
                else:
                    study.tell(trial, summ["mean"])
            except (RuntimeError, ValueError):
                if not _taken(study, trial.number):
                    raise
                say(_DROPPED % trial.number)
                continue
            if pruned[0]:
                say("trial %d pruned after %d seeds: %.1f" % (trial.number, len(runs) //
                                                             len(specs), summ["mean"]))
            else:
                say("trial %d: %.1f (best %.1f) %s" % (trial.number, summ["mean"],
                                                        study.best_value, trial.params))
        search_wall = time.monotonic() - start
        if search_wall > 0.5 and ran:  # trials ran: add their time to the study's total
            with lock:
                study.set_user_attr("search_seconds",
                                    study.user_attrs.get("search_seconds", 0.0) + search_wall)
        validation: List[Dict[str, Any]] = []
        if held and not worker:
            complete = sorted(study.get_trials(deepcopy=False,
                                               states=(optuna.trial.TrialState.COMPLETE,)),
                              key=lambda t: t.value, reverse=direction == "maximize")
            # The values in the space's order (a trial read back from storage has its
            # parameters sorted by name).
            rows = [("trial %d" % t.number, algorithm,
                     dict(base, **{d.key: t.params[d.key] for d in dims if d.key in t.params}),
                     dict(t.user_attrs.get("summary", {}), mean=t.value))
                    for t in complete[:top]]
            rows.append(("%s defaults" % algorithm, algorithm, dict(base), None))
            rows += [("%s defaults" % a, a, dict(base), None) for a in compare if a != algorithm]
            for name, algo, values, search in rows:
                say("validating %s on %d held-out seeds" % (name, len(held)))
                runs = evaluate(values, specs + extra, held, algo, steps, eval_every,
                                eval_episodes, executor=pool)
                if search is None and algo == algorithm:
                    search = _summary(evaluate(values, specs, seeds, algo, steps, eval_every,
                                               eval_episodes, executor=pool), objective)
                per_env = {s.label: _summary([r for r in runs if r.env == s.label], objective)
                           for s in specs + extra}
                search_envs = _summary([r for r in runs if r.env in settings["envs"]], objective)
                # Per run, in (seed, environment) order: the paired comparisons of the report.
                paired = {s.label: [r for r in runs if r.env == s.label] for s in specs + extra}
                paired["all search environments"] = [r for r in runs
                                                     if r.env in settings["envs"]]
                validation.append({"name": name, "algorithm": algo,
                                   "values": {k: v for k, v in values.items()},
                                   "search": search, "heldout": per_env,
                                   "heldout_search_envs": search_envs,
                                   "heldout_runs": {k: [(r.seed, score(r, objective), r.m)
                                                        for r in v]
                                                    for k, v in paired.items()}})
    finally:
        _LIVE_CALLS.discard(token)
        pool.shutdown()
    imp, method = _importances(study, optuna)
    settings = dict(settings, heldout_seeds=held, heldout_envs=[s.label for s in extra],
                    heldout_budgets=[s.steps or steps for s in extra], compare=list(compare),
                    storage=storage, study_name=study_name, n_trials=n_trials,
                    threads=threads or os.cpu_count() or 1, search_wall_seconds=search_wall,
                    study_search_seconds=study.user_attrs.get("search_seconds", search_wall),
                    worker=worker, trials_run=ran)
    result = TuneResult(study, settings, dims, validation, imp, method,
                        time.monotonic() - start)
    if out_dir is not None:
        write_report(result, out_dir)
    return result


# --------------------------------------------------------------------------- the report

def _wilcoxon_p(diffs: Sequence[float]) -> Tuple[float, float, float]:
    """(W+, W-, two-sided p) of the Wilcoxon signed-rank test, xsq-experiment's rule
    (docs/protocol.md "Statistics"): zero differences dropped, average ranks for ties, exact up to
    50 nonzero differences without ties, else the normal approximation with the tie correction
    and a continuity correction of 1/2."""
    d = [float(x) for x in diffs if x != 0]
    n = len(d)
    if n == 0:
        return 0.0, 0.0, 1.0
    order = sorted(range(n), key=lambda i: abs(d[i]))
    rank = [0.0] * n
    tie_term, i = 0.0, 0
    while i < n:
        j = i
        while j + 1 < n and abs(d[order[j + 1]]) == abs(d[order[i]]):
            j += 1
        for k in range(i, j + 1):
            rank[order[k]] = (i + j + 2) / 2.0
        tie_term += (j - i + 1) ** 3 - (j - i + 1)
        i = j + 1
    wp = sum(r for r, x in zip(rank, d) if x > 0)
    wm = sum(r for r, x in zip(rank, d) if x < 0)
    if tie_term == 0 and n <= 50:
        top = n * (n + 1) // 2
        counts = [1] + [0] * top
        for k in range(1, n + 1):
            for t in range(top, k - 1, -1):
                counts[t] += counts[t - k]
        w = int(round(wp))
        return wp, wm, min(1.0, 2 * min(sum(counts[:w + 1]), sum(counts[w:])) / 2 ** n)
    var = n * (n + 1) * (2 * n + 1) / 24.0 - tie_term / 48.0
    if not var > 0:
        return wp, wm, 1.0
    z = max(0.0, abs(wp - n * (n + 1) / 4.0) - 0.5) / math.sqrt(var)
    return wp, wm, min(1.0, math.erfc(z / math.sqrt(2.0)))


def _holm(ps: Sequence[float]) -> List[float]:
    """Holm's step-down adjustment, in the input order."""
    order = sorted(range(len(ps)), key=lambda i: ps[i])
    out, running = [0.0] * len(ps), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        out[i] = running
    return out


def _paired(a: Sequence[Tuple[int, float, float]], b: Sequence[Tuple[int, float, float]],
            k: int) -> Dict[str, float]:
    """Field k of the runs a minus b, paired by position (the same seed and environment):
    the median difference, the direction (its sign, or that of W+ - W- at 0) and the p-value."""
    if [r[0] for r in a] != [r[0] for r in b]:
        raise TuningError("paired comparison of runs on other seeds")
    d = [round(x[k] - y[k], 9) + 0.0 for x, y in zip(a, b)]
    med = float(np.median(d)) if d else 0.0
    wp, wm, p = _wilcoxon_p(d)
    direction = (med > 0) - (med < 0) if med != 0 else (wp > wm) - (wp < wm)
    return {"median": med, "direction": direction, "p": p}


def _paired_verdicts(best: Mapping[str, Any], others: Sequence[Mapping[str, Any]],
                     objective: str) -> List[List[Tuple[str, str]]]:
    """Per other configuration, [(environment, verdict text)]: best against it on the held-out
    runs, paired by seed. Better / worse when the Holm-adjusted p (over every comparison of the
    report, one family per statistic) is < 0.05 and the median paired difference points that
    way, else no detectable difference; for the steps and level objectives a better one whose
    first stable maximum reward M is significantly lower by the same rule is "better but lower"."""
    lower_is_better = objective in ("steps", "level")
    cells = [(i, e, _paired(best["heldout_runs"][e], o["heldout_runs"][e], 1),
              _paired(best["heldout_runs"][e], o["heldout_runs"][e], 2))
             for i, o in enumerate(others) for e in o["heldout_runs"]]
    for j in (2, 3):
        for c, p in zip(cells, _holm([c[j]["p"] for c in cells])):
            c[j]["p_holm"] = p
    out: List[List[Tuple[str, str]]] = [[] for _ in others]
    for i, e, sc, m in cells:
        good = sc["direction"] < 0 if lower_is_better else sc["direction"] > 0
        if sc["p_holm"] < 0.05 and sc["direction"] != 0:
            word = "better" if good else "worse"
            if good and lower_is_better and m["p_holm"] < 0.05 and m["direction"] < 0:
                word = "better but lower"
        else:
            word = "no detectable difference"
        text = ("median difference %s, Holm p %.2g" % (
            ("%+.0f" if lower_is_better else "%+.2f") % sc["median"], sc["p_holm"]))
        if lower_is_better:
            text += "; M %+.2f, p %.2g" % (m["median"], m["p_holm"])
        out[i].append((e, "%s (%s)" % (word, text)))
    return out


def _fmt(summary: Optional[Mapping[str, Any]], objective: str) -> str:
    if summary is None:
        return "-"
    mean = summary["mean"]
    text = ("%.0f" % mean) if objective in ("steps", "level") else ("%.2f" % mean)
    if summary.get("se") is not None:
        text += (" ± %.0f" if objective in ("steps", "level") else " ± %.2f") % summary["se"]
    if summary.get("failed"):
        text += " (%d/%d failed)" % (summary["failed"], summary["runs"])
    return text


def _seed_text(seeds: Sequence[int]) -> str:
    if seeds and list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return "%d-%d" % (seeds[0], seeds[-1])
    return ",".join(map(str, seeds))


def write_report(result: TuneResult, out_dir: str, command: Optional[str] = None) -> List[str]:
    """Writes tuning.md, history.png (optimisation history) and slices.png (parameter slices, one
    panel per key) into out_dir (created); returns the paths written. The figures need matplotlib
    (python3-matplotlib); without it tuning.md says so."""
    import optuna

    os.makedirs(out_dir, exist_ok=True)
    s, study = result.settings, result.study
    objective = s["objective"]
    trials = study.get_trials(deepcopy=False)
    state = optuna.trial.TrialState
    counts = {st.name.lower(): sum(t.state == st for t in trials)
              for st in (state.COMPLETE, state.PRUNED, state.FAIL)}
    lines = ["# Tuning %s (%s)" % (s["algorithm"], OBJECTIVES[objective][1]), ""]
    if command:
        lines += ["Command:", "", "```", command, "```", ""]
    lines += [
        "- Search space: %s" % ", ".join("`%s`" % d for d in s["space"]),
        "- Fixed keys: %s" % (", ".join("`%s=%s`" % kv for kv in s["base"].items()) or "none"),
        "- Search: environments %s (budgets %s steps), seeds %s; objective `%s` (%s, %s)"
        % (", ".join(s["envs"]), ", ".join(map(str, s["budgets"])), _seed_text(s["seeds"]),
           objective, OBJECTIVES[objective][1], OBJECTIVES[objective][0]),
        "- Held-out: seeds %s on %s%s" % (
            _seed_text(s["heldout_seeds"]) or "none",
            ", ".join(s["envs"] + s["heldout_envs"]),
            (" (held-out environments %s, budgets %s)"
             % (", ".join(s["heldout_envs"]), ", ".join(map(str, s["heldout_budgets"]))))
            if s["heldout_envs"] else ""),
        "- Study `%s`%s: %d trials complete, %d pruned, %d failed; TPE sampler seed %d, "
        "MedianPruner %s" % (s["study_name"], " in `%s`" % s["storage"] if s["storage"] else "",
                             counts["complete"], counts["pruned"], counts["fail"],
                             s["sampler_seed"], "on" if s["prune"] else "off"),
        "- Wall time: the search %.0f s (all the calls that ran its trials), this call %.0f s "
        "(%.0f s of trials, the rest validation); %d threads"
        % (s["study_search_seconds"], result.wall_seconds, s["search_wall_seconds"],
           s["threads"]),
        ""]
    if result.validation:
        unit = "steps" if objective in ("steps", "level") else "return"
        lines += ["## Search score and held-out score", "",
                  "Mean `%s` ± standard error over the runs%s. The search score is on the search "
                  "seeds, the held-out score on seeds the search never saw." %
                  (objective,
                   "; failed runs are charged the budget" if objective == "steps" else
                   "; runs that do not reach the level are charged the budget"
                   if objective == "level" else ""),
                  "", "| configuration | search score | held-out score (search environments) |",
                  "|---|---|---|"]
        for v in result.validation:
            lines.append("| %s | %s | %s |" % (v["name"], _fmt(v["search"], objective),
                                              _fmt(v["heldout_search_envs"], objective)))
        lines += ["", "## Held-out tables", "",
                  "Per environment, held-out seeds: mean %s ± se (failed runs), and the mean "
                  "first stable maximum reward M." % unit, ""]
        envs = list(result.validation[0]["heldout"])
        lines.append("| configuration | " + " | ".join(envs) + " |")
        lines.append("|---|" + "---|" * len(envs))
        for v in result.validation:
            lines.append("| %s | " % v["name"] + " | ".join(
                "%s; M %.2f" % (_fmt(v["heldout"][e], objective), v["heldout"][e]["m"])
                for e in envs) + " |")
        lines += ["", "## Best configurations", "", "| configuration | algorithm | values |",
                  "|---|---|---|"]
        for v in result.validation:
            lines.append("| %s | %s | %s |" % (v["name"], v["algorithm"], ", ".join(
                "`%s=%s`" % (k, _text(x)) for k, x in v["values"].items()) or "defaults"))
        lines.append("")
        best = result.validation[0]
        others = [o for o in result.validation[1:] if o["name"].endswith("defaults")]
        if others:
            lines += ["Paired by held-out seed (and environment), %s minus each default: the "
                      "median difference of `%s`, the two-sided Wilcoxon signed-rank test with "
                      "Holm's correction over these comparisons, and the verdict of "
                      "xsq-experiment's rule (docs/protocol.md \"Statistics\"; *better but "
                      "lower*: better, but its first stable maximum reward M is significantly "
                      "lower)." % (best["name"], objective), ""]
        for other, verdict in zip(others, _paired_verdicts(best, others, objective)):
            lines.append("- %s against %s on the held-out seeds: %s."
                         % (best["name"], other["name"],
                            "; ".join("%s %s" % ev for ev in verdict)))
        lines.append("")
    else:
        lines += ["No held-out validation was run (held-out seeds empty): the scores below are on "
                  "the seeds the search was tuned on.", ""]
    lines += ["## Trials", "", "| trial | state | value | " + " | ".join(
        "`%s`" % d.key for d in result.dims) + " |", "|---|---|---|" + "---|" * len(result.dims)]
    for t in trials:
        value = t.value if t.value is not None else (
            max(t.intermediate_values.items())[1] if t.intermediate_values else None)
        lines.append("| %d | %s | %s | %s |" % (
            t.number, t.state.name.lower(), "-" if value is None else "%.2f" % value,
            " | ".join(("%.4g" % t.params[d.key]) if isinstance(t.params.get(d.key), float)
                       else _text(t.params.get(d.key, "-")) for d in result.dims)))
    lines += ["", "(A pruned trial shows its last running mean.)", "",
              "## Parameter importances", "", "Method: %s." % result.importance_method, ""]
    if result.importances:
        lines += ["| key | importance |", "|---|---|"]
        lines += ["| `%s` | %.3f |" % kv for kv in result.importances.items()]
    lines.append("")
    written = []
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        lines += ["Figures not drawn: matplotlib is missing (apt-get install python3-matplotlib).",
                  ""]
        plt = None
    if plt is not None:
        done = [t for t in trials if t.state in (state.COMPLETE, state.PRUNED)]
        fig, ax = plt.subplots(figsize=(7, 4))
        comp = [t for t in done if t.state == state.COMPLETE]
        pr = [t for t in done if t.state == state.PRUNED]
        ax.plot([t.number for t in comp], [t.value for t in comp], "o", label="complete")
        if pr:
            ax.plot([t.number for t in pr], [max(t.intermediate_values.items())[1] for t in pr],
                    "x", color="grey", label="pruned (last running mean)")
        if comp:
            pick = min if OBJECTIVES[objective][0] == "minimize" else max
            xs = sorted(comp, key=lambda t: t.number)
            best_so_far, cur = [], None
            for t in xs:
                cur = t.value if cur is None else pick(cur, t.value)
                best_so_far.append(cur)
            ax.step([t.number for t in xs], best_so_far, where="post", color="C3", label="best")
        for v in result.validation:
            if v["search"] is not None and v["name"].endswith("defaults"):
                ax.axhline(v["search"]["mean"], color="grey", linestyle="--",
                           label="%s (search seeds)" % v["name"])
        ax.set_xlabel("trial")
        ax.set_ylabel("objective: %s" % objective)
        ax.set_title("Optimisation history")
        ax.legend()
        fig.tight_layout()
        path = os.path.join(out_dir, "history.png")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
        n = len(result.dims)
        cols = min(n, 3)
        rows = (n + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
        for ax, d in zip(axes.flat, result.dims):
            pts = [(t.params[d.key], t.value, t.number) for t in comp if d.key in t.params]
            if d.kind == "choice":
                pos = {c: i for i, c in enumerate(d.choices)}
                xv = [pos[p[0]] + 0.08 * ((p[2] % 5) - 2) for p in pts]
                ax.set_xticks(range(len(d.choices)))
                ax.set_xticklabels([_text(c) for c in d.choices])
            else:
                xv = [p[0] for p in pts]
                if d.log:
                    ax.set_xscale("log")
            sc = ax.scatter(xv, [p[1] for p in pts], c=[p[2] for p in pts], cmap="viridis", s=18)
            ax.set_xlabel(d.key)
            ax.set_ylabel(objective)
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        fig.colorbar(sc, ax=axes.ravel().tolist(), label="trial")
        fig.suptitle("Parameter slices (complete trials)")
        path = os.path.join(out_dir, "slices.png")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
        lines += ["## Figures", "", "![Optimisation history](history.png)", "",
                  "![Parameter slices](slices.png)", ""]
    path = os.path.join(out_dir, "tuning.md")
    with open(path, "w") as f:
        f.write("\n".join(lines))
    written.insert(0, path)
    return written


# --------------------------------------------------------------------------- the command

def parse_seeds(text: str) -> List[int]:
    """Seeds from "A-B" (inclusive), "N" (0 to N-1 when alone) or a comma list of both forms."""
    out: List[int] = []
    parts = text.split(",")
    for part in parts:
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise TuningError("seeds: expected A-B, N or a comma list, not '%s'" % text)
        if m.group(2) is not None:
            a, b = int(m.group(1)), int(m.group(2))
            if a > b:
                raise TuningError("seeds: empty range '%s'" % part.strip())
            out += range(a, b + 1)
        elif len(parts) == 1:
            out += range(int(m.group(1)))
        else:
            out.append(int(m.group(1)))
    return out


def _value(text: str, kind: str) -> Any:
    if kind == "int":
        return int(text)
    if kind == "f64":
        return float(text)
    if kind == "bool":
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError("not a boolean: '%s'" % text)
        return text.lower() in ("true", "1")
    return text


def _parse_param(text: str, kinds: Mapping[str, str]) -> Tuple[str, SpaceValue]:
    key, eq, spec = text.partition("=")
    if not eq:
        raise TuningError("--param %s: expected KEY=LO:HI[:log] or KEY=A,B,..." % text)
    if key not in kinds:
        raise TuningError("search space: unknown configuration key '%s' (xsq.config_keys() lists "
                          "the keys)" % key)
    kind = kinds[key]
    try:
        if ":" in spec and kind in ("int", "f64"):
            parts = spec.split(":")
            if len(parts) == 3 and parts[2] == "log":
                return key, (_value(parts[0], kind), _value(parts[1], kind), "log")
            if len(parts) != 2:
                raise ValueError("expected LO:HI or LO:HI:log")
            return key, (_value(parts[0], kind), _value(parts[1], kind))
        return key, [_value(c, kind) for c in spec.split(",")]
    except ValueError as e:
        raise TuningError("--param %s: %s" % (text, e)) from None


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command `python3 -m xsq.tune` (--help); returns the exit status (2 for bad input)."""
    p = argparse.ArgumentParser(
        prog="python3 -m xsq.tune",
        description="Tune libxsq's configuration keys with Optuna, then validate the best "
                    "configurations on held-out seeds (README \"Tuning\").")
    p.add_argument("--param", action="append", default=[], metavar="KEY=LO:HI[:log]|KEY=A,B",
                   help="a key of the search space: a range or a list of choices (repeat)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a fixed key of every run (repeat)")
    p.add_argument("--algorithm", default="xsq")
    p.add_argument("--env", action="append", metavar="SPEC[@STEPS]",
                   help="a search environment: scenario:K, NAME or NAME:param=value,... "
                        "(repeat; default scenario:1..3)")
    p.add_argument("--heldout-env", action="append", default=[], metavar="SPEC[@STEPS]",
                   help="an environment only for validation (repeat)")
    p.add_argument("--seeds", default="0-19", help="search seeds: A-B, N or a list (default 0-19)")
    p.add_argument("--heldout-seeds", default="100-199",
                   help="validation seeds (default 100-199); 'none' skips validation")
    p.add_argument("--objective", choices=sorted(OBJECTIVES), default="steps")
    p.add_argument("--level", type=float, default=None,
                   help="objective level: the level L of every environment (default: each one's "
                        "optimum - 1 %% of (optimum - failure return))")
    p.add_argument("--trials", type=int, default=30, help="finished trials of the study")
    p.add_argument("--steps", type=int, default=80000, help="learning steps per run")
    p.add_argument("--eval-every", type=int, default=500)
    p.add_argument("--eval-episodes", type=int, default=21)
    p.add_argument("--compare", default="q",
                   help="comparison algorithms on the held-out seeds, comma list ('' for none)")
    p.add_argument("--top", type=int, default=3, help="best configurations validated")
    p.add_argument("--threads", type=int, default=None, help="runs at a time (default: cores)")
    p.add_argument("--storage", default=None,
                   help="Optuna storage: sqlite:///path.db or a path (an SQLite file), or "
                        "journal:PATH (one file for processes on many hosts; default: in memory)")
    p.add_argument("--worker", action="store_true",
                   help="run trials of the study until it holds --trials finished or running "
                        "ones, then stop: no validation, no report (many workers, one storage)")
    p.add_argument("--heartbeat", type=float, default=30.0, metavar="SECONDS",
                   help="a running trial's heartbeat: one with none for 4 of them, of a worker "
                        "on another host, is taken as dead (default 30)")
    p.add_argument("--study-name", default="xsq-tune")
    p.add_argument("--sampler-seed", type=int, default=0)
    p.add_argument("--startup-trials", type=int, default=10,
                   help="random trials before TPE's model (default 10)")
    p.add_argument("--no-prune", action="store_true", help="no MedianPruner")
    p.add_argument("--out", default=None, help="folder for tuning.md and the figures")
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    if a.worker and a.out:
        print("xsq.tune: error: a worker writes no report: give --out to the run without "
              "--worker that follows the workers", file=sys.stderr)
        return 2
    try:
        kinds = {name: kind for name, kind, _ in config_keys()}
        if not a.param:
            raise TuningError("give at least one --param")
        space = dict(_parse_param(t, kinds) for t in a.param)
        base: Dict[str, Any] = {}
        for t in a.set:
            key, eq, v = t.partition("=")
            if not eq or key not in kinds:
                raise TuningError("--set %s: expected KEY=VALUE with a known key" % t)
            try:
                base[key] = _value(v, kinds[key])
            except ValueError as e:
                raise TuningError("--set %s: %s" % (t, e)) from None
        held = [] if a.heldout_seeds.lower() == "none" else parse_seeds(a.heldout_seeds)
        optuna = _import_optuna()
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        command = "python3 -m xsq.tune " + " ".join(
            "'%s'" % x if any(c in x for c in " ;|&") else x for x in (argv or sys.argv[1:]))
        result = tune(space, envs=a.env or DEFAULT_ENVS, seeds=parse_seeds(a.seeds),
                      algorithm=a.algorithm, objective=a.objective, n_trials=a.trials,
                      steps=a.steps, eval_every=a.eval_every, eval_episodes=a.eval_episodes,
                      base=base, heldout_seeds=held, heldout_envs=a.heldout_env,
                      compare=[c for c in a.compare.split(",") if c], top=a.top,
                      threads=a.threads, storage=a.storage, study_name=a.study_name,
                      sampler_seed=a.sampler_seed, n_startup_trials=a.startup_trials,
                      prune=not a.no_prune,
                      progress=None if a.quiet else (lambda m: print(m, file=sys.stderr)),
                      level=a.level, worker=a.worker, heartbeat=a.heartbeat)
    except (TuningError, ImportError) as e:
        print("xsq.tune: error: %s" % e, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _interrupted(a.storage)
    try:  # a Ctrl-C after the last trial (the report reads the storage) ends the same way
        if a.worker:
            running = result.study.get_trials(
                deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
            print("worker done: ran %d trial(s); the study holds %d finished and %d running "
                  "trial(s) of %d" % (result.settings["trials_run"],
                                      len(_finished(result.study, optuna)), len(running),
                                      a.trials))
            return 0
        if a.out:
            for path in write_report(result, a.out, command):
                print(path)
        best = result.study.best_trial
        print("best trial %d: %s = %.4g, %s" % (best.number, a.objective, best.value, best.params))
        for v in result.validation:
            print("%s: search %s, held-out %s" % (v["name"], _fmt(v["search"], a.objective),
                                                 _fmt(v["heldout_search_envs"], a.objective)))
    except KeyboardInterrupt:
        return _interrupted(a.storage)
    return 0


def _sigterm(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def _interrupted(storage: Optional[str]) -> int:
    print("xsq.tune: interrupted; run the same command again to resume%s"
          % ("" if storage else " (with --storage, a study survives this)"), file=sys.stderr)
    return 130


if __name__ == "__main__":
    # A SIGTERM (Slurm's scancel, a time limit) ends the command as a Ctrl-C does: the running
    # trial is marked failed (its configuration runs again), exit 130.
    signal.signal(signal.SIGTERM, _sigterm)
    sys.exit(main())
