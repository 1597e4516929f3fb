"""Gather a level's rows into one weighted least-squares block."""

from __future__ import annotations

from typing import cast

import numpy as np

from ..configuration import AnyConfiguration
from ..stack import Level
from ..tasks.task import (
    BaseTask,
    InequalityRows,
    InequalityTask,
    Task,
    TaskRows,
    check_finite_rows,
)


def rows_of(task: BaseTask, configuration: AnyConfiguration, dt: float) -> TaskRows:
    """An equality task's rows; Task's own rows unchecked (the caller checks the stack)."""
    task = cast(Task, task)
    if task.feedback_rows:
        return task.compute_rows_unchecked(configuration, dt)
    return task.compute_rows(configuration, dt)


def level_equality_rows(
    level: Level, configuration: AnyConfiguration, dt: float
) -> tuple[np.ndarray, np.ndarray, list[TaskRows]]:
    """``(diag(c) A, c ∘ b)`` of a level's equality tasks, stacked, and the raw rows.

    Raises:
        NonFiniteError: a task produced NaN or inf rows (named).
    """
    nv = configuration.nv
    tasks, rows, kept = [], [], []
    m = 0
    for task in level.tasks:
        if task.is_inequality:
            continue
        r = rows_of(task, configuration, dt)
        # Rows of cost zero (e.g. a frame task's position when only its orientation
        # counts) add nothing to any objective: leaving them out keeps every
        # factorisation of the level smaller.
        k = task.weighted_rows(r.cost)
        m += r.b.size if k is None else k.size
        tasks.append(task)
        rows.append(r)
        kept.append(k)
    if not rows:
        return np.zeros((0, nv)), np.zeros(0), rows
    if len(rows) == 1 and kept[0] is None:  # one task, every row counts: nothing to stack
        r = rows[0]
        A, b = r.A * r.cost[:, None], r.b * r.cost
    else:
        A, b = np.empty((m, nv)), np.empty(m)
        start = 0
        for r, k in zip(rows, kept, strict=True):
            if k is None:
                stop = start + r.b.size
                np.multiply(r.A, r.cost[:, None], out=A[start:stop])
                np.multiply(r.b, r.cost, out=b[start:stop])
            else:
                stop = start + k.size
                np.multiply(r.A[k], r.cost[k, None], out=A[start:stop])
                np.multiply(r.b[k], r.cost[k], out=b[start:stop])
            start = stop
    # One check for the whole level; costs are finite, so only a task's own rows (or an
    # overflow of the product, left to the solvers as before) can make this fail.
    if not (np.isfinite(A).all() and np.isfinite(b).all()):
        for task, r in zip(tasks, rows, strict=True):
            check_finite_rows(task, r)
    return A, b, rows


def stack_inequalities(
    rows: list[InequalityRows], nv: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """``(A, lower, upper, cost, name per row)`` of several inequality blocks, stacked."""
    if not rows:
        blocks = _NO_ROWS.get(nv) or _NO_ROWS.setdefault(nv, _no_rows(nv))
        return (*blocks, [])  # a fresh names list: callers may extend theirs
    return (
        np.vstack([r.A for r in rows]),
        np.concatenate([r.lower for r in rows]),
        np.concatenate([r.upper for r in rows]),
        np.concatenate([r.cost for r in rows]),
        [r.name for r in rows for _ in range(r.A.shape[0])],
    )


def _no_rows(nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    blocks = (np.zeros((0, nv)), np.zeros(0), np.zeros(0), np.zeros(0))
    for block in blocks:
        block.setflags(write=False)  # shared by every level without inequality rows
    return blocks


_NO_ROWS: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}


def level_inequality_rows(
    level: Level, configuration: AnyConfiguration, dt: float
) -> list[InequalityRows]:
    """Bounds of a level's inequality tasks."""
    return [
        cast(InequalityTask, t).compute_bounds(configuration, dt)
        for t in level.tasks
        if t.is_inequality
    ]
