"""register / make / spec and the registry (stand-in), as Gymnasium 1.x documents them."""

import copy
import importlib
from dataclasses import dataclass, field

from .. import error

registry = {}


@dataclass
class EnvSpec:
    id: str
    entry_point: object = None
    reward_threshold: float = None
    nondeterministic: bool = False
    max_episode_steps: int = None
    order_enforce: bool = True
    kwargs: dict = field(default_factory=dict)

    def make(self, **kwargs):
        return make(self, **kwargs)


def register(id, entry_point=None, reward_threshold=None, nondeterministic=False,
             max_episode_steps=None, order_enforce=True, kwargs=None, **_ignored):
    registry[id] = EnvSpec(id, entry_point, reward_threshold, nondeterministic,
                           max_episode_steps, order_enforce, dict(kwargs or {}))


def spec(env_id):
    module, _, name = env_id.rpartition(":")
    if module:
        importlib.import_module(module)
    if name not in registry:
        raise error.UnregisteredEnv("No registered env with id: %s" % name)
    return registry[name]


def _load(entry_point):
    if callable(entry_point):
        return entry_point
    module, attr = entry_point.split(":")
    return getattr(importlib.import_module(module), attr)


def make(id, max_episode_steps=None, **kwargs):
    from .. import Env, wrappers

    env_spec = id if isinstance(id, EnvSpec) else spec(id)
    all_kwargs = copy.deepcopy(env_spec.kwargs)
    all_kwargs.update(kwargs)
    env = _load(env_spec.entry_point)(**all_kwargs)
    if not isinstance(env, Env):
        raise TypeError("The environment must inherit from the gymnasium.Env class")
    env.unwrapped.spec = EnvSpec(env_spec.id, env_spec.entry_point, env_spec.reward_threshold,
                                 env_spec.nondeterministic, None, False, all_kwargs)
    if env_spec.order_enforce:
        env = wrappers.OrderEnforcing(env)
    limit = max_episode_steps if max_episode_steps is not None else env_spec.max_episode_steps
    if limit is not None and limit != -1:
        env = wrappers.TimeLimit(env, limit)
    return env
