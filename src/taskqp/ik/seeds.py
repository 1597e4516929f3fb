"""Seeds the compiled IK loop draws from itself, with no NumPy generator made.

``np.random.default_rng(seed)`` costs tens of µs (its ``SeedSequence`` hashes in NumPy
scalars), a large part of the Python around a compiled Panda solve, all of it with the
GIL held. The one-call step implements the same ``SeedSequence`` and ``PCG64``
(``SeededUniform`` in ``cpp/step/ik_loop.cpp``): from the words of a seed it draws the
numbers ``default_rng(seed).random()`` draws, so a solve's restarts, and a batch's
random starts, are the ones NumPy's generator gives (tests/test_ik_cache.py holds them
equal, seed by seed). Seeds it cannot read (a ``Generator``, ``None``, a
``SeedSequence`` with another pool size) go to NumPy as before.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..kernel import step as step_kernel
from ..robot import Robot
from .sampling import bounded_joints, from_uniform, sample_configuration

_MASK32 = 0xFFFFFFFF


@dataclass(frozen=True)
class SeedWords:
    """``SeedSequence(entropy, spawn_key=spawn_key)``, made only if NumPy needs it."""

    entropy: Any  # an int, or a sequence of ints, as SeedSequence takes it
    spawn_key: tuple[int, ...] = ()

    def sequence(self) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.entropy, spawn_key=self.spawn_key)


@lru_cache(maxsize=256)
def _int_words(n: int) -> tuple[int, ...]:
    """``n >= 0`` in 32-bit words, least significant first (0 is one word). Kept: a
    batch's units share their root entropy."""
    out = [n & _MASK32]
    n >>= 32
    while n:
        out.append(n & _MASK32)
        n >>= 32
    return tuple(out)


def _words(value: Any) -> list[int] | None:
    """A non-negative integer (or a sequence of them) as NumPy's SeedSequence reads it:
    32-bit words, least significant first (0 is one word); None for anything else."""
    if isinstance(value, (int, np.integer)):
        n = int(value)
        if n < 0:
            return None
        return [n] if n <= _MASK32 else list(_int_words(n))
    if isinstance(value, (tuple, list)):
        words: list[int] = []
        for item in value:
            part = _words(item) if isinstance(item, (int, np.integer)) else None
            if part is None:
                return None
            words += part
        return words
    return None


def seed_words(seed: Any) -> tuple[list[int], list[int]] | None:
    """``(entropy words, spawn-key words)`` of a seed the C++ loop can draw from (an int
    >= 0, a SeedSequence of the default pool size, a :class:`SeedWords`), else None."""
    entropy: Any
    spawn_key: Any
    if isinstance(seed, SeedWords):
        entropy, spawn_key = seed.entropy, seed.spawn_key
    elif isinstance(seed, np.random.SeedSequence):
        if seed.pool_size != 4:
            return None
        entropy, spawn_key = seed.entropy, seed.spawn_key
    elif isinstance(seed, (int, np.integer)):
        entropy, spawn_key = seed, ()
    else:
        return None
    e = _words(entropy)
    s = _words(tuple(spawn_key))
    return None if e is None or s is None else (e, s)


def numpy_seed(seed: Any) -> Any:
    """The seed as ``np.random.default_rng`` takes it."""
    return seed.sequence() if isinstance(seed, SeedWords) else seed


def random_start(robot: Robot, seed: SeedWords) -> np.ndarray:
    """``sample_configuration(robot, np.random.default_rng(seed))``: drawn by the step's
    generator when it is there (the same numbers), else by NumPy's."""
    words = seed_words(seed)
    if words is None or not step_kernel.available():
        return sample_configuration(robot, np.random.default_rng(numpy_seed(seed)))
    joints = bounded_joints(robot)
    r = step_kernel.module().seeded_random(words[0], words[1], joints[0].size)
    return from_uniform(robot, r, np.array(robot.q0, dtype=float), joints=joints)
