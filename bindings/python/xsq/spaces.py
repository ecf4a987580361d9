"""Gymnasium's discrete space without requiring Gymnasium.

`Discrete` is `gymnasium.spaces.Discrete` when Gymnasium is importable, else this module's own
class with the same interface for what libxsq's environments need: `n`, `start`, `shape`,
`dtype`, `sample()`, `contains()` (also `x in space`), `seed()` and `np_random`.
"""

from typing import Any, List, Optional

import numpy as np

__all__ = ["Discrete", "FallbackDiscrete", "HAVE_GYMNASIUM"]


class FallbackDiscrete:
    """The integers {start, ..., start + n - 1}, as gymnasium.spaces.Discrete."""

    def __init__(self, n: int, seed: Optional[int] = None, start: int = 0) -> None:
        n = int(n)
        if n <= 0:
            raise ValueError("n (counts) have to be positive, not %d" % n)
        self.n = np.int64(n)
        self.start = np.int64(start)
        self.shape = ()
        self.dtype = np.dtype(np.int64)
        self._np_random: Optional[np.random.Generator] = None
        if seed is not None:
            self.seed(seed)

    @property
    def np_random(self) -> np.random.Generator:
        """The space's generator (seeded from the OS on first use unless seed() was called)."""
        if self._np_random is None:
            self.seed()
        assert self._np_random is not None
        return self._np_random

    def seed(self, seed: Optional[int] = None) -> List[int]:
        """Seeds the space's generator; returns [seed] as Gymnasium does."""
        if seed is None:
            seed = int(np.random.SeedSequence().entropy) % 2**63
        self._np_random = np.random.default_rng(seed)
        return [int(seed)]

    def sample(self, mask: Any = None) -> np.int64:
        """A uniform element; with `mask` (an int8 array of n entries), a uniform element among
        those whose mask entry is 1 (`start` when none is)."""
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (int(self.n),):
                raise ValueError("mask must have shape (%d,), not %s" % (self.n, mask.shape))
            valid = np.flatnonzero(mask == 1)
            if len(valid) == 0:
                return self.start
            return np.int64(self.start + self.np_random.choice(valid))
        return np.int64(self.start + self.np_random.integers(int(self.n)))

    def contains(self, x: Any) -> bool:
        """Whether x is an integer (a Python or NumPy one, or a 0-d integer array) in the space."""
        if isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)):
            v = int(x)
        elif isinstance(x, np.ndarray) and x.shape == () and np.issubdtype(x.dtype, np.integer):
            v = int(x)
        else:
            return False
        return bool(self.start <= v < self.start + self.n)

    def __contains__(self, x: Any) -> bool:
        return self.contains(x)

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, FallbackDiscrete) and other.n == self.n and \
            other.start == self.start

    def __hash__(self) -> int:
        return hash((int(self.n), int(self.start)))

    def __repr__(self) -> str:
        if self.start != 0:
            return "Discrete(%d, start=%d)" % (self.n, self.start)
        return "Discrete(%d)" % self.n


try:  # the real class when Gymnasium is installed
    from gymnasium.spaces import Discrete  # type: ignore[import-not-found]
    HAVE_GYMNASIUM = True
except ImportError:
    Discrete = FallbackDiscrete  # type: ignore[misc,assignment]
    HAVE_GYMNASIUM = False
