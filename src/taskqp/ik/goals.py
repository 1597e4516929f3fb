"""Which tasks an IK solve must bring within tolerance, and how their errors are measured.

Goals are the hard constraints and the tasks of the top ``levels`` levels, except
regularisers (posture, damping, gradient and constant-row tasks: they shape the
solution, they have no target to reach). Errors are measured as people read them:
a frame's position error is the distance (m) and its orientation error the angle
(rad) between frame and target, on the axes the task weights (cost > 0).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..configuration import Configuration
from ..exceptions import InvalidInputError
from ..stack import Stack
from ..tasks import (
    ComBoxTask,
    ComTask,
    DampingTask,
    FrameTask,
    GradientTask,
    LinearTask,
    PostureTask,
)
from ..tasks.task import BaseTask, Task
from .result import TaskError

#: Tasks that regularise a solution rather than reach a target: never goals.
REGULARISERS = (PostureTask, DampingTask, GradientTask, LinearTask)

#: Default tolerances: position (m), orientation (rad).
DEFAULT_TOLERANCE = (1e-4, 1e-3)

Tolerance = float | tuple[float, float]


def as_tolerance(value: Any, what: str) -> tuple[float, float]:
    """``(position m, orientation rad)`` from a number (both) or a pair; each > 0."""
    try:
        pair = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{what} must be a number or a pair, got {value!r}") from exc
    if pair.size == 1:
        pair = np.repeat(pair, 2)
    if pair.size != 2:
        raise InvalidInputError(
            f"{what} must be a number or a pair (position m, orientation rad), got {value!r}"
        )
    if not np.all(np.isfinite(pair)) or np.any(pair <= 0.0):
        raise InvalidInputError(f"{what} must be finite and > 0, got {value!r}")
    return float(pair[0]), float(pair[1])


@dataclass
class Goal:
    """A task to bring within tolerance, at its priority level (0: hard constraint)."""

    task: BaseTask
    level: int
    tolerance: tuple[float, float]

    def measure(self, cfg: Configuration) -> list[TaskError]:
        """The task's errors at ``cfg`` (one per measured quantity)."""
        t, (tol_p, tol_r) = self.task, self.tolerance
        if isinstance(t, FrameTask):
            err = t.target_or_raise().actInv(cfg.get_transform_frame_to_world(t.frame))
            out = []
            p_axes = np.asarray(t.position_cost, dtype=float) * np.ones(3) > 0.0
            r_axes = np.asarray(t.orientation_cost, dtype=float) * np.ones(3) > 0.0
            if p_axes.any():
                dist = float(np.linalg.norm(err.translation[p_axes]))
                out.append(TaskError(t.name, "position", dist, "m", tol_p, self.level))
            if r_axes.any():
                # On every axis, the rotation angle; on some, the rotation vector's part.
                rot = pin.log3(err.rotation)
                angle = float(np.linalg.norm(rot[r_axes]))
                out.append(TaskError(t.name, "orientation", angle, "rad", tol_r, self.level))
            return out
        if isinstance(t, ComTask):
            dist = float(np.linalg.norm(t.compute_error(cfg)))
            return [TaskError(t.name, "position", dist, "m", tol_p, self.level)]
        if isinstance(t, ComBoxTask):
            c = cfg.get_com_in_world()
            excess = np.maximum(t.lower - c, 0.0) + np.maximum(c - t.upper, 0.0)
            dist = float(np.linalg.norm(excess))
            return [TaskError(t.name, "box violation", dist, "m", tol_p, self.level)]
        assert isinstance(t, Task)
        norm = float(np.linalg.norm(t.compute_error(cfg)))
        return [TaskError(t.name, "error", norm, "", tol_p, self.level)]

    def residual(self, cfg: Configuration) -> float:
        """``Σ (cost · e)²``: the task's share of what the velocity solve minimises.

        The line search compares this, not the tolerance-scaled errors: the solver's
        step is a descent direction for its own weighting of metres against radians.
        """
        t = self.task
        if isinstance(t, ComBoxTask):
            c = cfg.get_com_in_world()
            excess = np.maximum(t.lower - c, 0.0) + np.maximum(c - t.upper, 0.0)
            return float(np.sum((t.row_costs(3) * excess) ** 2))
        assert isinstance(t, Task)
        e = np.asarray(t.compute_error(cfg), dtype=float)
        return float(np.sum((t.row_costs(e.size) * e) ** 2))


def _measurable(task: BaseTask) -> bool:
    return isinstance(task, (Task, ComBoxTask)) and not isinstance(task, REGULARISERS)


def select_goals(
    stack: Stack,
    constraints: Sequence[BaseTask],
    levels: int | None,
    tolerance: Tolerance,
    tolerances: Mapping[str, Tolerance] | None,
) -> list[Goal]:
    """The goals of a solve (see the module's docstring), each with its tolerance.

    Raises:
        InvalidInputError: ``levels`` out of range, a ``tolerances`` key that names no
            goal, or no goal at all.
    """
    if levels is None:
        levels = len(stack)
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)):
        raise InvalidInputError(f"levels must be an int (how many top levels), got {levels!r}")
    if not 1 <= levels <= len(stack):
        raise InvalidInputError(
            f"levels={levels}: the stack has {len(stack)} level(s); pass 1..{len(stack)}"
        )
    default = as_tolerance(tolerance, "tolerance")
    per_task = {
        name: as_tolerance(value, f"tolerances[{name!r}]")
        for name, value in (tolerances or {}).items()
    }
    goals: list[Goal] = []
    candidates = [(0, t) for t in constraints] + [
        (lv.index, t) for lv in stack.levels[:levels] for t in lv.tasks
    ]
    for level, task in candidates:
        if _measurable(task):
            goals.append(Goal(task, level, per_task.get(task.name, default)))
    unknown = sorted(set(per_task) - {g.task.name for g in goals})
    if unknown:
        raise InvalidInputError(
            f"tolerances name {', '.join(map(repr, unknown))}, which are not goal tasks; "
            f"goals: {', '.join(repr(g.task.name) for g in goals) or 'none'}"
        )
    if not goals:
        raise InvalidInputError(
            f"the top {levels} level(s) of {stack!r} hold no task with a target to reach "
            "(frame, CoM, CoM box or a custom Task); posture and damping tasks only regularise"
        )
    return goals


def level_residuals(goals: Sequence[Goal], cfg: Configuration) -> dict[int, float]:
    """Per level, the sum of its goals' :meth:`Goal.residual` at ``cfg``."""
    out: dict[int, float] = {}
    for g in goals:
        out[g.level] = out.get(g.level, 0.0) + g.residual(cfg)
    return out
