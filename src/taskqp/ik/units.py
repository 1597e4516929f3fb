"""One IK work unit and the function every worker runs on a list of them.

The caller's process, a local process (:mod:`taskqp.ik.batch`) and a Ray worker
(:mod:`taskqp.ik.ray_engine`) all solve their share with :func:`solve_units`,
so the results do not depend on where a unit ran.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..robot import Robot
from ..stack import Stack
from ..tasks.task import BaseTask
from . import targets as _targets
from .cache import SolveCache
from .result import IKResult
from .sampling import sample_configuration
from .solve import solve as solve_one


@dataclass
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


def solve_units(problem: Problem, units: Sequence[Unit]) -> list[tuple[int, list[IKResult]]]:
    """Solve each unit in order; a clip's frame k starts from frame k-1's solution."""
    tasks = _targets.targetable(problem.stack, problem.constraints)
    # One setup (velocity solver, goals, configuration) for every solve here: same robot,
    # stack and options, only the targets change. Kept here rather than in the process's
    # cache, so that a worker's copy of the problem is not held after its batch.
    cache = SolveCache(capacity=1)
    out = []
    for unit in units:
        # Children addressed by index (spawn() would count calls on a shared object).
        base = unit.seed
        seeds = [
            np.random.SeedSequence(base.entropy, spawn_key=(*base.spawn_key, j))
            for j in range(1 + len(unit.items))
        ]
        q: np.ndarray | None
        if isinstance(unit.q_init, str):  # "random": drawn from the unit's own stream
            q = sample_configuration(problem.robot, np.random.default_rng(seeds[0]))
        else:
            q = unit.q_init
        results = []
        for item, seed in zip(unit.items, seeds[1:], strict=True):
            _targets.apply(item, tasks)
            res = solve_one(
                problem.robot,
                problem.stack,
                q,
                seed=seed,
                constraints=problem.constraints,
                _cache=cache,
                **problem.options,
            )
            results.append(res)
            q = res.q
        out.append((unit.index, results))
    return out
