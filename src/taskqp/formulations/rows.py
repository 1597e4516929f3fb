"""Gather a level's rows into one weighted least-squares block."""

from __future__ import annotations

import numpy as np

from ..configuration import AnyConfiguration
from ..stack import Level
from ..tasks.task import (
    BaseTask,
    InequalityRows,
    Task,
    TaskRows,
    check_finite_rows,
)


def _rows_of(task: BaseTask, configuration: AnyConfiguration, dt: float) -> TaskRows:
    # Tasks that keep Task's compute_rows let the caller check finiteness on the stack.
    if type(task).compute_rows is Task.compute_rows:
        return task.compute_rows_unchecked(configuration, dt)
    return task.compute_rows(configuration, dt)


def level_equality_rows(
    level: Level, configuration: AnyConfiguration, dt: float
) -> tuple[np.ndarray, np.ndarray, list[TaskRows]]:
    """``(diag(c) A, c ∘ b)`` of a level's equality tasks, stacked, and the raw rows.

    Raises:
        NonFiniteError: a task produced NaN or inf rows (named).
    """
    rows = [_rows_of(t, configuration, dt) for t in level.tasks if not t.is_inequality]
    nv = configuration.nv
    if not rows:
        return np.zeros((0, nv)), np.zeros(0), rows
    m = sum(r.b.size for r in rows)
    A = np.empty((m, nv))
    b = np.empty(m)
    start = 0
    for r in rows:
        stop = start + r.b.size
        np.multiply(r.A, r.cost[:, None], out=A[start:stop])
        np.multiply(r.b, r.cost, out=b[start:stop])
        start = stop
    # One check for the whole level; costs are finite, so only a task's own rows (or an
    # overflow of the product, left to the solvers as before) can make this fail.
    if not (np.isfinite(A).all() and np.isfinite(b).all()):
        for task, r in zip((t for t in level.tasks if not t.is_inequality), rows, strict=True):
            check_finite_rows(task, r)
    return A, b, rows


def stack_inequalities(
    rows: list[InequalityRows], nv: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """``(A, lower, upper, cost, name per row)`` of several inequality blocks, stacked."""
    if not rows:
        return np.zeros((0, nv)), np.zeros(0), np.zeros(0), np.zeros(0), []
    return (
        np.vstack([r.A for r in rows]),
        np.concatenate([r.lower for r in rows]),
        np.concatenate([r.upper for r in rows]),
        np.concatenate([r.cost for r in rows]),
        [r.name for r in rows for _ in range(r.A.shape[0])],
    )


def level_inequality_rows(
    level: Level, configuration: AnyConfiguration, dt: float
) -> list[InequalityRows]:
    """Bounds of a level's inequality tasks."""
    return [t.compute_bounds(configuration, dt) for t in level.tasks if t.is_inequality]
