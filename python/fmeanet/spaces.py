"""Observation and action spaces of fmeanet.env.

`gymnasium.spaces` when gymnasium is importable; otherwise these minimal classes with the same
interface for what the wrappers need: `shape`, `dtype`, `contains(x)`, `sample()`, `seed(seed)`
(and `n` / `start` for Discrete, `nvec` for MultiDiscrete, `low` / `high` for Box, `spaces` for
Dict).
"""
from collections import OrderedDict

import numpy as np

try:  # pragma: no cover - depends on the machine
    import gymnasium.spaces as _gym_spaces
except ImportError:  # Debian 12 has no gymnasium package
    _gym_spaces = None

USING_GYMNASIUM = _gym_spaces is not None


class Space:
    def __init__(self, shape, dtype, seed=None):
        self.shape = None if shape is None else tuple(shape)
        self.dtype = None if dtype is None else np.dtype(dtype)
        self._np_random = np.random.default_rng(seed)

    @property
    def np_random(self):
        return self._np_random

    def seed(self, seed=None):
        self._np_random = np.random.default_rng(seed)
        return [seed]

    def __contains__(self, x):
        return self.contains(x)


class Discrete(Space):
    def __init__(self, n, seed=None, start=0):
        super().__init__((), np.int64, seed)
        self.n = int(n)
        self.start = int(start)

    def sample(self, mask=None):
        return np.int64(self.start + self._np_random.integers(self.n))

    def contains(self, x):
        if isinstance(x, (int, np.integer)):
            v = int(x)
        elif isinstance(x, np.ndarray) and x.shape == () and x.dtype.kind in "iu":
            v = int(x)
        else:
            return False
        return self.start <= v < self.start + self.n

    def __repr__(self):
        return f"Discrete({self.n})"

    def __eq__(self, other):
        return isinstance(other, Discrete) and (self.n, self.start) == (other.n, other.start)


class MultiDiscrete(Space):
    """An integer array whose element i lies in 0..nvec[i] - 1 (vector_env's batched actions)."""

    def __init__(self, nvec, dtype=np.int64, seed=None):
        self.nvec = np.asarray(nvec, dtype=np.int64)
        super().__init__(self.nvec.shape, dtype, seed)

    def sample(self, mask=None):
        return self._np_random.integers(0, self.nvec, size=self.shape).astype(self.dtype)

    def contains(self, x):
        if not isinstance(x, np.ndarray) or x.shape != self.shape or x.dtype.kind not in "iu":
            return False
        return bool(np.all(x >= 0) and np.all(x < self.nvec))

    def __repr__(self):
        return f"MultiDiscrete({self.nvec.tolist()})"

    def __eq__(self, other):
        return isinstance(other, MultiDiscrete) and np.array_equal(self.nvec, other.nvec)


class Box(Space):
    def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
        dtype = np.dtype(dtype)
        if shape is None:
            shape = np.shape(low)
        super().__init__(shape, dtype, seed)
        self.low = np.full(self.shape, low, dtype=dtype)
        self.high = np.full(self.shape, high, dtype=dtype)

    def sample(self, mask=None):
        return self._np_random.uniform(self.low, self.high, size=self.shape).astype(self.dtype)

    def contains(self, x):
        if not isinstance(x, np.ndarray):
            return False
        return (x.shape == self.shape and np.can_cast(x.dtype, self.dtype)
                and bool(np.all(x >= self.low)) and bool(np.all(x <= self.high)))

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype
                and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))


class Dict(Space):
    def __init__(self, spaces, seed=None):
        super().__init__(None, None, seed)
        self.spaces = OrderedDict(spaces)

    def seed(self, seed=None):
        ss = np.random.SeedSequence(seed)
        for space, child in zip(self.spaces.values(), ss.spawn(len(self.spaces))):
            space.seed(int(child.generate_state(1)[0]))
        return [seed]

    def sample(self, mask=None):
        return OrderedDict((k, s.sample()) for k, s in self.spaces.items())

    def contains(self, x):
        return (isinstance(x, dict) and set(x) == set(self.spaces)
                and all(s.contains(x[k]) for k, s in self.spaces.items()))

    def __getitem__(self, key):
        return self.spaces[key]

    def __repr__(self):
        return "Dict(" + ", ".join(f"{k}: {s}" for k, s in self.spaces.items()) + ")"

    def __eq__(self, other):
        return isinstance(other, Dict) and self.spaces == other.spaces


if USING_GYMNASIUM:  # pragma: no cover - depends on the machine
    Box = _gym_spaces.Box  # noqa: F811
    Discrete = _gym_spaces.Discrete  # noqa: F811
    Dict = _gym_spaces.Dict  # noqa: F811
    MultiDiscrete = _gym_spaces.MultiDiscrete  # noqa: F811
