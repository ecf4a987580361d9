"""spaces.Discrete (stand-in): the integers start .. start + n - 1."""

import numpy as np


class Space:
    """A set of values with a seeded sampler."""

    def __init__(self, shape=None, dtype=None, seed=None):
        self.shape, self.dtype = shape, dtype
        self._np_random = None
        if seed is not None:
            self.seed(seed)

    @property
    def np_random(self):
        if self._np_random is None:
            self.seed()
        return self._np_random

    def seed(self, seed=None):
        sequence = np.random.SeedSequence(seed)
        self._np_random = np.random.Generator(np.random.PCG64(sequence))
        return [sequence.entropy]

    def __contains__(self, x):
        return self.contains(x)


class Discrete(Space):
    def __init__(self, n, seed=None, start=0):
        assert int(n) > 0, "n must be positive"
        self.n = np.int64(n)
        self.start = np.int64(start)
        super().__init__((), np.int64, seed)

    def sample(self, mask=None):
        if mask is not None:
            valid = np.flatnonzero(np.asarray(mask) == 1)
            if len(valid) == 0:
                return self.start
            return np.int64(self.start + self.np_random.choice(valid))
        return np.int64(self.start + self.np_random.integers(self.n))

    def contains(self, x):
        if isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)):
            return bool(self.start <= int(x) < self.start + self.n)
        return False

    def __eq__(self, other):
        return isinstance(other, Discrete) and other.n == self.n and other.start == self.start

    def __repr__(self):
        return "Discrete(%d)" % self.n
