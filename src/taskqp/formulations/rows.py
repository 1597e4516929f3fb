"""Gather a level's rows into one weighted least-squares block."""

from __future__ import annotations

import numpy as np

from ..configuration import AnyConfiguration
from ..stack import Level
from ..tasks.task import InequalityRows, TaskRows


def level_equality_rows(
    level: Level, configuration: AnyConfiguration, dt: float
) -> tuple[np.ndarray, np.ndarray, list[TaskRows]]:
    """``(diag(c) A, c ∘ b)`` of a level's equality tasks, stacked, and the raw rows."""
    rows = [t.compute_rows(configuration, dt) for t in level.tasks if not t.is_inequality]
    if not rows:
        return np.zeros((0, configuration.nv)), np.zeros(0), rows
    A = np.vstack([r.A * r.cost[:, None] for r in rows])
    b = np.concatenate([r.b * r.cost for r in rows])
    return A, b, rows


def level_inequality_rows(
    level: Level, configuration: AnyConfiguration, dt: float
) -> list[InequalityRows]:
    """Bounds of a level's inequality tasks."""
    return [t.compute_bounds(configuration, dt) for t in level.tasks if t.is_inequality]
