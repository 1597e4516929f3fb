""":func:`taskqp.ik.solve`'s loop iterated in the one-call step (``cpp/step/ik_loop.cpp``).

For a stack the one-call step runs alone (built-in tasks and limits, no hard
constraints), with goals the C++ loop measures itself (frame tasks with a world
target, CoM tasks), the whole solve is one call with the GIL released: each
iteration's velocity solve, the line search, the stall test, the restarts and the
convergence tests in metres and radians. Its rules and constants are the Python
loop's (:mod:`taskqp.ik.solve`), in the same order.

Restarts start from configurations drawn here, before the call, from the solve's
seeded generator: the default sampler draws every joint of every restart in one
``rng.uniform`` call, which yields the same numbers as the Python loop's draws one
restart at a time (NumPy's generators fill an array in order). At most
``min(max_restarts, max_iterations)`` are drawn (each restart follows at least one
iteration).

Whenever a step is one the Python formulation would not finish in the kernel (its
DAQP fallback, rows or a velocity not finite), the C++ loop gives up and the Python
loop solves from the start: the outcome is then the Python loop's exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..configuration import Configuration
from ..formulations.compiled import CompiledLexicographic, _Compiled
from ..kernel import step as step_kernel
from ..solver import Solver
from ..tasks.com import ComTask
from ..tasks.frame import FrameTask
from .goals import Goal
from .result import StopReason, TaskError

#: Loops ``ik.solve`` may iterate with (its ``loop`` option).
LOOPS = ("auto", "python")

#: StopReason by the C++ loop's code (cpp/step/ik_loop.hpp, IkReason).
_REASONS = (
    StopReason.CONVERGED,
    StopReason.MAX_ITERATIONS,
    StopReason.STALLED,
    StopReason.SOLVER_FAILED,
)


@dataclass(frozen=True)
class CompiledOutcome:
    """What the C++ loop returns, as :func:`taskqp.ik.solve` builds its result from."""

    q: np.ndarray
    success: bool
    errors: tuple[TaskError, ...]
    iterations: int
    restarts: int
    reason: StopReason


def _measured(goal: Goal) -> bool:
    """True if the C++ loop measures this goal as :meth:`Goal.measure` does."""
    task = goal.task
    if type(task) is FrameTask:
        return not task.lm_damping
    return type(task) is ComTask


def _goal_arrays(
    goals: Sequence[Goal], cfg: Configuration
) -> tuple[tuple[np.ndarray, ...], list[tuple]]:
    """The goals as the step's ``ik`` takes them, and the (name, quantity, unit, tolerance,
    level) of each error it returns, in :meth:`Goal.measure`'s order."""
    k = len(goals)
    com = np.zeros(k, dtype=np.int64)
    levels = np.zeros(k, dtype=np.int64)
    frames = np.full(k, -1, dtype=np.int64)
    targets = np.tile(np.eye(4), (k, 1, 1))
    costs = np.zeros((k, 6))
    axes = np.zeros((k, 6), dtype=np.uint8)
    tolerances = np.zeros((k, 2))
    labels: list[tuple] = []
    for i, goal in enumerate(goals):
        task, (tol_p, tol_r) = goal.task, goal.tolerance
        levels[i] = goal.level
        tolerances[i] = (tol_p, tol_r)
        if isinstance(task, FrameTask):
            frames[i] = cfg.frame_id(task.frame)
            targets[i] = task.target_or_raise().homogeneous
            costs[i] = task.row_costs(6)
            p_axes = np.asarray(task.position_cost, dtype=float) * np.ones(3) > 0.0
            r_axes = np.asarray(task.orientation_cost, dtype=float) * np.ones(3) > 0.0
            axes[i, :3], axes[i, 3:] = p_axes, r_axes
            if p_axes.any():
                labels.append((task.name, "position", "m", tol_p, goal.level))
            if r_axes.any():
                labels.append((task.name, "orientation", "rad", tol_r, goal.level))
        else:
            assert isinstance(task, ComTask) and task.target is not None  # synced: has one
            com[i] = 1
            targets[i, :3, 3] = task.target
            costs[i, :3] = task.row_costs(3)
            labels.append((task.name, "position", "m", tol_p, goal.level))
    return (com, levels, frames, targets, costs, axes, tolerances), labels


def restart_draws(
    rng: np.random.Generator,
    q_ref: np.ndarray,
    joints: tuple[np.ndarray, np.ndarray, np.ndarray],
    spread: float,
    count: int,
) -> np.ndarray:
    """``count`` restart configurations (count x nq), as ``count`` calls of the default
    sampler (:func:`~taskqp.ik.sampling.sample_configuration`) would draw them."""
    iq, lo, hi = joints
    draws = np.tile(np.asarray(q_ref, dtype=float), (count, 1))
    u = rng.uniform(lo, hi, size=(count, iq.size))
    draws[:, iq] = u if spread == 1.0 else draws[:, iq] + spread * (u - draws[:, iq])
    return np.ascontiguousarray(draws)


def run_compiled(
    velocity: Solver,
    cfg: Configuration,
    goals: Sequence[Goal],
    level_order: Sequence[int],
    joints: tuple[np.ndarray, np.ndarray, np.ndarray],
    rng: np.random.Generator,
    spread: float,
    budget: Any,
) -> CompiledOutcome | None:
    """The solve by the C++ loop, or None when the Python loop must run it.

    ``budget`` is :func:`taskqp.ik.solve`'s checked ``_Budget``; ``cfg`` is at the start.
    When the Python loop must run instead, the generator is left as it was given.
    """
    formulation = getattr(velocity, "_impl", None)
    if (
        not step_kernel.available()
        or not isinstance(formulation, _Compiled)
        or getattr(velocity, "_projector", None) is not None
        or not all(_measured(g) for g in goals)
        or cfg.robot.couplings
    ):
        return None
    iq, lo, hi = joints
    q0 = cfg.q
    if np.any(q0[iq] < lo) or np.any(q0[iq] > hi):
        return None  # the Python solver reports a start outside the limits
    step = formulation.step_for_loop(cfg, budget.dt)
    if step is None:
        return None
    arrays, labels = _goal_arrays(goals, cfg)
    count = min(budget.max_restarts, budget.max_iterations)
    state = rng.bit_generator.state
    draws = restart_draws(rng, q0, joints, spread, count)
    check = isinstance(formulation, CompiledLexicographic) and formulation.feas_tol > 0.0
    done, q, reason, iterations, restarts, success, values = step.ik(
        *arrays,
        np.asarray(level_order, dtype=np.int64),
        np.ascontiguousarray(iq, dtype=np.int64),
        np.ascontiguousarray(lo, dtype=float),
        np.ascontiguousarray(hi, dtype=float),
        draws,
        q0,
        budget.max_iterations,
        budget.max_restarts,
        budget.stall_iterations,
        budget.dt,
        budget.line_search,
        check,
    )
    if not done:
        rng.bit_generator.state = state  # the Python loop draws the same restarts
        return None
    errors = tuple(
        TaskError(name, quantity, float(value), unit, tol, level)
        for (name, quantity, unit, tol, level), value in zip(labels, values, strict=True)
    )
    return CompiledOutcome(
        np.array(q), bool(success), errors, int(iterations), int(restarts), _REASONS[reason]
    )
