"""One IK work unit and the function every worker runs on a list of them.

The caller's process, a local process (:mod:`taskqp.ik.batch`) and a Ray worker
(:mod:`taskqp.ik.ray_engine`) all solve their share with :func:`solve_units`,
so the results do not depend on where a unit ran.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ..robot import Robot
from ..stack import Stack
from ..tasks.task import BaseTask
from . import targets as _targets
from .cache import OneProblemCache
from .result import IKResult
from .seeds import SeedWords, random_start
from .solve import solve as solve_one


@dataclass(eq=False)  # hashed by identity: a key of _SETUPS
class Problem:
    """What every worker needs, pickled once."""

    robot: Robot
    stack: Stack
    constraints: list[BaseTask]
    options: dict[str, Any]


@dataclass
class Unit:
    """One work unit: a target (one item) or a clip (items in order), with its start."""

    index: int
    items: list[_targets.Item]
    q_init: np.ndarray | str | None
    seed: np.random.SeedSequence


#: Each worker's copy of a problem: the cache of its solves (see :func:`_setups`).
_SETUPS: weakref.WeakKeyDictionary[Problem, OneProblemCache] = weakref.WeakKeyDictionary()


def _setups(problem: Problem) -> OneProblemCache:
    """One setup (velocity solver, goals, configuration) for every solve of ``problem``:
    same robot, stack and options, only the targets change. Kept with the worker's copy
    of the problem rather than in the process's cache, so that it goes with the copy."""
    cache = _SETUPS.get(problem)
    if cache is None:
        cache = _SETUPS[problem] = OneProblemCache()
    return cache


def solve_units(problem: Problem, units: Sequence[Unit]) -> list[tuple[int, list[IKResult]]]:
    """Solve each unit in order; a clip's frame k starts from frame k-1's solution."""
    tasks = _targets.targetable(problem.stack, problem.constraints)
    cache = _setups(problem)
    out = []
    for unit in units:
        # Children addressed by index (spawn() would count calls on a shared object):
        # 0 the random start, k the k-th item.
        entropy, spawn_key = unit.seed.entropy, unit.seed.spawn_key
        q: np.ndarray | None
        if isinstance(unit.q_init, str):  # "random": drawn from the unit's own stream
            q = random_start(problem.robot, SeedWords(entropy, (*spawn_key, 0)))
        else:
            q = unit.q_init
        results = []
        for k, item in enumerate(unit.items, start=1):
            _targets.apply(item, tasks)
            res = solve_one(
                problem.robot,
                problem.stack,
                q,
                seed=cast(Any, SeedWords(entropy, (*spawn_key, k))),  # a private seed kind
                constraints=problem.constraints,
                _cache=cache,
                **problem.options,
            )
            results.append(res)
            q = res.q
        out.append((unit.index, results))
    return out
