"""A stand-in for Gymnasium 1.x in the tests (CI has no Gymnasium): only the API surface
xsq.gym uses and the tests exercise, written from Gymnasium's documentation, not its code.

Env (metadata, render_mode, spec, np_random / np_random_seed seeded by reset(seed=...),
unwrapped, close, with), Wrapper, spaces.Discrete, error.Error / ResetNeeded, register / make /
spec / registry / EnvSpec (make applies OrderEnforcing and TimeLimit(max_episode_steps), sets the
spec, passes kwargs to the entry point), and wrappers.TimeLimit, OrderEnforcing,
RecordEpisodeStatistics. tests/python/test_gym.py puts its folder on sys.path; nothing else does.
"""

import numpy as np

from . import error, spaces

__version__ = "1.0.0-standin"


def _np_random(seed=None):
    """(generator, seed) as Gymnasium's seeding.np_random documents: a PCG64 generator over a
    SeedSequence of `seed` (OS entropy when None), and the sequence's entropy as the seed."""
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise error.Error("Seed must be a non-negative python integer, not %r" % (seed,))
    sequence = np.random.SeedSequence(seed)
    return np.random.Generator(np.random.PCG64(sequence)), sequence.entropy


class Env:
    """The environment base class: subclasses set action_space and observation_space."""

    metadata = {"render_modes": []}
    render_mode = None
    spec = None
    _np_random = None
    _np_random_seed = None

    def step(self, action):
        raise NotImplementedError

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._np_random, self._np_random_seed = _np_random(seed)

    def render(self):
        raise NotImplementedError

    def close(self):
        pass

    @property
    def unwrapped(self):
        return self

    @property
    def np_random(self):
        if self._np_random is None:
            self._np_random, self._np_random_seed = _np_random()
        return self._np_random

    @np_random.setter
    def np_random(self, value):
        self._np_random = value
        self._np_random_seed = -1

    @property
    def np_random_seed(self):
        if self._np_random_seed is None:
            self._np_random, self._np_random_seed = _np_random()
        return self._np_random_seed

    def __enter__(self):
        return self

    def __exit__(self, *args):
        self.close()
        return False


class Wrapper(Env):
    """Passes everything to `env`; attributes are not forwarded (Gymnasium 1.x)."""

    def __init__(self, env):
        assert isinstance(env, Env), "Expected env to be a `gymnasium.Env`"
        self.env = env

    def step(self, action):
        return self.env.step(action)

    def reset(self, *, seed=None, options=None):
        return self.env.reset(seed=seed, options=options)

    def render(self):
        return self.env.render()

    def close(self):
        return self.env.close()

    @property
    def unwrapped(self):
        return self.env.unwrapped

    @property
    def spec(self):
        return self.env.spec

    @property
    def observation_space(self):
        return self.env.observation_space

    @property
    def action_space(self):
        return self.env.action_space

    @property
    def metadata(self):
        return self.env.metadata

    @property
    def render_mode(self):
        return self.env.render_mode

    @property
    def np_random(self):
        return self.env.np_random

    @property
    def np_random_seed(self):
        return self.env.np_random_seed


from . import wrappers  # noqa: E402
from .envs.registration import EnvSpec, make, register, registry, spec  # noqa: E402

__all__ = ["Env", "EnvSpec", "Wrapper", "error", "make", "register", "registry", "spaces",
           "spec", "wrappers"]
