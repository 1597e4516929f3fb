"""Position-level IK: step the velocity solver until the goals are within tolerance.

Each iteration asks the velocity solver (any method and backend, with hard limits
and constraints) for ``v`` at ``q``; the step ``q ⊕ α v dt`` is accepted for the
largest ``α`` in 1, ½, ¼, ... that lowers the error of the highest level that has
not converged, without pushing a converged level out of its tolerance (a
backtracking line search). With gain-1 goal tasks and ``α = 1`` an iteration is a
Gauss-Newton step, so convergence is fast near a solution.

When progress stalls (no level improves by 5 % over ``stall_iterations`` iterations,
or no step is accepted), or half as long with a joint pressed on one of its limits, the
solve restarts from a random configuration within the limits, drawn from the seeded
generator. The iteration budget counts every velocity solve over all restarts, so
the time is bounded whether or not the target is reachable.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import as_list
from ..configuration import Configuration
from ..exceptions import InvalidInputError, SolverError, WrongTypeError
from ..limits import ConfigurationLimit, VelocityLimit
from ..robot import Robot
from ..solver import Solver
from ..stack import Stack, as_stack
from ..tasks.task import BaseTask
from .goals import DEFAULT_TOLERANCE, Goal, Tolerance, level_residuals, select_goals
from .result import IKResult, StopReason, TaskError
from .sampling import bounded_joints, sample_configuration

#: A level improves when its score drops by this fraction (stall detection).
IMPROVEMENT = 0.05
#: A joint closer than this to a limit (rad or m) sits at it.
AT_LIMIT = 1e-4
#: Step fractions tried by the line search: 1, 1/2, ..., 1/2**(LINE_SEARCH_STEPS - 1).
LINE_SEARCH_STEPS = 6

Sampler = Callable[[np.random.Generator], np.ndarray]


@dataclass(frozen=True)
class _Progress:
    """Where a configuration stands: the first level not converged, and its score.

    ``rank`` counts the levels (in priority order, the hard constraints last) within
    tolerance before the first that is not; ``score`` is that level's residual ``Σ (cost · e)²``.
    """

    rank: int
    score: float
    converged: bool

    def better_than(self, other: _Progress, by: float = 0.0) -> bool:
        if self.rank != other.rank:
            return self.rank > other.rank
        return self.score < (1.0 - by) * other.score


def _progress(
    errors: Sequence[TaskError], scores: dict[int, float], level_order: Sequence[int]
) -> _Progress:
    within = {lv: True for lv in level_order}
    for e in errors:
        if not e.within:
            within[e.level] = False
    for rank, lv in enumerate(level_order):
        if not within[lv]:
            return _Progress(rank, scores.get(lv, 0.0), False)
    return _Progress(len(level_order), 0.0, True)


def _check_count(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidInputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_positive(value: Any, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(x) or x <= 0.0:
        raise InvalidInputError(f"{name} must be finite and > 0, got {value!r}")
    return x


def as_robot(robot: Any) -> Robot:
    """A :class:`~taskqp.Robot` from a Robot or a ``pin.Model``."""
    if isinstance(robot, Robot):
        return robot
    if isinstance(robot, pin.Model):
        return Robot(robot)
    if isinstance(robot, Configuration):
        raise WrongTypeError(
            "ik.solve takes the robot and a start, not a configuration: write "
            "tq.ik.solve(cfg.robot, stack, q_init=cfg.q)"
        )
    raise WrongTypeError(
        f"ik.solve expects a taskqp.Robot (or a pin.Model), got {type(robot).__name__}; "
        "load one with tq.Robot.from_example(...), from_urdf(...) or Robot.planar(...)"
    )


def default_limits(dt: float, max_step: float | None, limit_gain: float) -> list[Any]:
    """Joint position limits (hard), and a step bound of ``max_step`` per one-DoF joint."""
    out: list[Any] = [ConfigurationLimit(gain=limit_gain)]
    if max_step is not None:
        out.append(VelocityLimit(v_max=max_step / dt))
    return out


class _Run:
    """One solve's state across attempts (restarts share the budget and the best point)."""

    def __init__(self, cfg: Configuration, goals: list[Goal]) -> None:
        self.cfg = cfg
        self.goals = goals
        levels = {g.level for g in goals}
        # Hard constraints (level 0) are ranked last: the velocity solve holds them at
        # every step, and a step's second-order drift (1e-6 m against a 1e-6 m tolerance)
        # is corrected by the next; ranked first, that drift would make the line search
        # reject the steps the task levels need.
        self.level_order = sorted(levels - {0}) + ([0] if 0 in levels else [])
        self.best: tuple[_Progress, np.ndarray, list[TaskError]] | None = None

    def evaluate(self, q: np.ndarray) -> tuple[_Progress, list[TaskError]]:
        """Move to ``q`` (kinematics once) and measure every goal."""
        self.cfg.update(q)
        errors = [e for g in self.goals for e in g.measure(self.cfg)]
        scores = level_residuals(self.goals, self.cfg)
        progress = _progress(errors, scores, self.level_order)
        if self.best is None or progress.better_than(self.best[0]):
            self.best = (progress, q.copy(), errors)
        return progress, errors


def solve(
    robot: Robot | pin.Model,
    stack: Stack | Sequence,
    q_init: np.ndarray | None = None,
    *,
    seed: int | np.random.SeedSequence | None = None,
    method: str = "lexicographic",
    solver: str | None = None,
    limits: Sequence[Any] | None = None,
    constraints: Sequence[BaseTask] | None = None,
    levels: int | None = None,
    tolerance: Tolerance = DEFAULT_TOLERANCE,
    tolerances: Mapping[str, Tolerance] | None = None,
    max_iterations: int = 200,
    max_restarts: int = 20,
    stall_iterations: int = 5,
    dt: float = 1.0,
    max_step: float | None = 0.5,
    limit_gain: float = 0.9,
    line_search: bool = True,
    sampler: Sampler | None = None,
    restart_spread: float = 1.0,
    damping: float | None = None,
    **options: Any,
) -> IKResult:
    """Iterate the velocity solver until the goal tasks are within tolerance.

    Goals are the hard ``constraints`` and the tasks of the top ``levels`` levels
    (default: every level), except posture, damping, gradient and constant-row tasks.
    Give goal tasks ``gain=1`` (a frame task's default) for Gauss-Newton steps.

    Args:
        robot: The robot (or a ``pin.Model``).
        stack: The task stack, targets set (``task.set_target``).
        q_init: Start configuration (nq); default the robot's ``q0``.
        seed: Seed of the restarts' random generator (an int or a ``SeedSequence``);
            the same seed gives the same result.
        method: Velocity formulation: ``"lexicographic"``, ``"weighted"``, ``"nullspace"``
            (the closed form takes no limits: pass ``limits=[]``, ``max_step=None``).
        solver: QP backend (None: the compiled kernel), see :func:`taskqp.available_solvers`.
        limits: Hard limits; default the model's joint position limits
            (``ConfigurationLimit(gain=limit_gain)``). ``max_step`` adds to them.
        constraints: Tasks held as hard constraints (goals too, level 0).
        levels: How many top levels hold goals (default all).
        tolerance: ``(position m, orientation rad)`` or one number for both.
        tolerances: Per task name, a tolerance that replaces ``tolerance``.
        max_iterations: Budget of velocity solves over every restart.
        max_restarts: Random restarts allowed (0: none).
        stall_iterations: Iterations without 5 % progress that trigger a restart (half
            as many with a joint at one of its limits).
        dt: Period of one iteration (s); the velocity solver's rows are divided by it,
            so only rate limits (``VelocityLimit``) and ``max_step`` depend on it.
        max_step: Largest step of any one-DoF joint per iteration (rad or m), a hard
            bound in the velocity solve (None: no bound).
        limit_gain: Fraction of the distance to a joint limit one step may cover.
        line_search: Backtrack on the step (1, ½, ¼...) until the error drops; False
            takes every full step.
        sampler: ``sampler(rng) -> q`` draws restart configurations; default uniform
            within the joint limits (see :func:`sample_configuration`).
        restart_spread: Default sampler only: draw within the limits' box shrunk toward
            ``q_init`` by this factor in (0, 1] (1: anywhere within the limits).
        damping: Damping of the velocity solve (see :class:`taskqp.Solver`).
        **options: Passed to :class:`taskqp.Solver` (``eps``, ``backend_options``...).

    Returns:
        An :class:`IKResult`; an unreachable target gives ``success=False`` and the
        reason, it never raises.

    Raises:
        TaskqpError: bad input only (an unknown frame, a task without target, a ``q_init``
            of the wrong size, a non-positive budget...), before any iteration.
    """
    robot = as_robot(robot)
    stack = as_stack(stack)
    constraints = as_list(constraints)
    max_iterations = _check_count(max_iterations, "max_iterations", 1)
    max_restarts = _check_count(max_restarts, "max_restarts", 0)
    stall_iterations = _check_count(stall_iterations, "stall_iterations", 1)
    dt = _check_positive(dt, "dt")
    if max_step is not None:
        max_step = _check_positive(max_step, "max_step")
    goals = select_goals(stack, constraints, levels, tolerance, tolerances)
    if limits is None:
        limits = default_limits(dt, max_step, limit_gain)
    elif max_step is not None:
        limits = [*as_list(limits), VelocityLimit(v_max=max_step / dt)]
    rng = np.random.default_rng(seed)
    cfg = Configuration(robot, q_init)  # raises on a bad q_init
    q_ref = cfg.q
    if not 0.0 < float(restart_spread) <= 1.0:
        raise InvalidInputError(f"restart_spread must be in (0, 1], got {restart_spread!r}")
    draw = sampler or (lambda g: sample_configuration(robot, g, q_ref, float(restart_spread)))
    velocity = Solver(
        stack, method=method, solver=solver, limits=limits, constraints=constraints,
        damping=damping, **options,
    )  # fmt: skip
    iq, q_lo, q_hi = bounded_joints(robot)

    run = _Run(cfg, goals)
    q = q_ref
    progress, errors = run.evaluate(q)  # raises on an unknown frame or a missing target
    iterations = restarts = 0
    reason: StopReason | None = StopReason.CONVERGED if progress.converged else None
    while reason is None:
        best_here, stale, at_limit = progress, 0, 0
        limit_window = max(1, (stall_iterations + 1) // 2)
        failed = False
        while iterations < max_iterations:
            try:
                v = velocity.solve(cfg, dt)
            except SolverError:
                failed = True
                break
            iterations += 1
            accepted = None
            for k in range(LINE_SEARCH_STEPS if line_search else 1):
                q_try = pin.integrate(robot.model, q, v * (dt * 0.5**k))
                trial, trial_errors = run.evaluate(q_try)
                if not line_search or trial.better_than(progress):
                    accepted = (q_try, trial, trial_errors)
                    break
            if accepted is None:
                run.evaluate(q)  # back to the last accepted point
                stale = stall_iterations
            else:
                q, progress, errors = accepted
            if progress.converged:
                reason = StopReason.CONVERGED
                break
            if progress.better_than(best_here, by=IMPROVEMENT):
                best_here, stale, at_limit = progress, 0, 0
            else:
                stale += 1
                # No progress with a joint pressed on a limit: a limit blocks the way, so
                # restart after half the stall window instead of the whole.
                near = np.minimum(q[iq] - q_lo, q_hi - q[iq]) < AT_LIMIT
                at_limit = at_limit + 1 if near.any() else 0
            if stale >= stall_iterations or at_limit >= limit_window:
                break
        if reason is not None:
            break
        if iterations >= max_iterations:
            reason = StopReason.MAX_ITERATIONS
        elif restarts >= max_restarts:
            reason = StopReason.SOLVER_FAILED if failed else StopReason.STALLED
        else:
            restarts += 1
            velocity.reset()
            q = draw(rng)
            progress, errors = run.evaluate(q)
            if progress.converged:
                reason = StopReason.CONVERGED
    assert run.best is not None
    best_progress, q_best, errors = (
        (progress, q, errors) if reason is StopReason.CONVERGED else run.best
    )
    return IKResult(
        q=q_best,
        success=best_progress.converged,
        errors=tuple(errors),
        iterations=iterations,
        restarts=restarts,
        reason=reason,
        message=_message(best_progress.converged, reason, errors, iterations, restarts),
    )


def _message(
    success: bool, reason: StopReason, errors: Sequence[TaskError], iterations: int, restarts: int
) -> str:
    spent = f"{iterations} iteration(s), {restarts} restart(s)"
    if success:
        return f"converged after {spent}"
    worst = max(errors, key=lambda e: e.value / e.tolerance)
    why = {
        StopReason.MAX_ITERATIONS: "iteration budget spent",
        StopReason.STALLED: "progress stalled with no restart left",
        StopReason.SOLVER_FAILED: "the velocity solver failed with no restart left",
    }.get(reason, str(reason))
    return f"not converged ({why}) after {spent}; worst: {worst}"
