"""TimeLimit, OrderEnforcing and RecordEpisodeStatistics as Gymnasium 1.x documents them
(stand-in)."""

import time

from . import Wrapper, error


class TimeLimit(Wrapper):
    """truncated=True once the episode's step count reaches max_episode_steps, whatever
    terminated says."""

    def __init__(self, env, max_episode_steps):
        assert isinstance(max_episode_steps, int) and max_episode_steps > 0
        super().__init__(env)
        self._max_episode_steps = max_episode_steps
        self._elapsed_steps = None

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._elapsed_steps += 1
        if self._elapsed_steps >= self._max_episode_steps:
            truncated = True
        return obs, reward, terminated, truncated, info

    def reset(self, *, seed=None, options=None):
        self._elapsed_steps = 0
        return super().reset(seed=seed, options=options)


class OrderEnforcing(Wrapper):
    """ResetNeeded when step is called before the first reset."""

    def __init__(self, env):
        super().__init__(env)
        self._has_reset = False

    def step(self, action):
        if not self._has_reset:
            raise error.ResetNeeded("Cannot call env.step() before calling env.reset()")
        return self.env.step(action)

    def reset(self, *, seed=None, options=None):
        self._has_reset = True
        return self.env.reset(seed=seed, options=options)


class RecordEpisodeStatistics(Wrapper):
    """At an episode's end, info["episode"] = {"r": return, "l": length, "t": elapsed}."""

    def __init__(self, env):
        super().__init__(env)
        self._return, self._length, self._start = 0.0, 0, time.perf_counter()

    def reset(self, *, seed=None, options=None):
        self._return, self._length, self._start = 0.0, 0, time.perf_counter()
        return super().reset(seed=seed, options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._return += reward
        self._length += 1
        if terminated or truncated:
            info = dict(info)
            info["episode"] = {"r": self._return, "l": self._length,
                               "t": round(time.perf_counter() - self._start, 6)}
        return obs, reward, terminated, truncated, info
