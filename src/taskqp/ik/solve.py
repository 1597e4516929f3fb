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
from .cache import SOLVES, SolveCache
from .goals import DEFAULT_TOLERANCE, Goal, Tolerance, level_residuals, select_goals
from .kernel_loop import LOOPS, CompiledLoop
from .result import IKResult, StopReason, TaskError
from .sampling import bounded_joints, sample_configuration
from .seeds import numpy_seed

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

    def __init__(self, setup: _Setup) -> None:
        self.cfg = setup.cfg
        self.goals = setup.goals
        self.level_order = setup.level_order
        self.best: tuple[_Progress, np.ndarray, list[TaskError]] | None = None
        self.model = setup.robot.model
        self.joints = setup.joints

    def evaluate(self, q: np.ndarray) -> tuple[_Progress, list[TaskError]]:
        """Move to ``q`` (kinematics once) and measure every goal."""
        self.cfg.update(q)
        errors = [e for g in self.goals for e in g.measure(self.cfg)]
        scores = level_residuals(self.goals, self.cfg)
        progress = _progress(errors, scores, self.level_order)
        if self.best is None or progress.better_than(self.best[0]):
            self.best = (progress, q.copy(), errors)
        return progress, errors

    def point(self, q: np.ndarray) -> _Point:
        """``q`` measured: the run moves there."""
        return _Point(q, *self.evaluate(q))


@dataclass(frozen=True)
class _Point:
    """A configuration and how far it stands from the goals."""

    q: np.ndarray
    progress: _Progress
    errors: list[TaskError]


@dataclass(frozen=True)
class _Budget:
    """The checked iteration options of one solve."""

    max_iterations: int
    max_restarts: int
    stall_iterations: int
    dt: float
    line_search: bool


def _line_search(run: _Run, at: _Point, v: np.ndarray, dt: float, enabled: bool) -> _Point | None:
    """The step ``q ⊕ α v dt`` for the largest ``α`` in 1, ½, ¼... that makes progress.

    Disabled, the full step is taken whatever it does. None when no fraction helps;
    the run is then back at ``at``.
    """
    for k in range(LINE_SEARCH_STEPS if enabled else 1):
        trial = run.point(pin.integrate(run.model, at.q, v * (dt * 0.5**k)))
        if not enabled or trial.progress.better_than(at.progress):
            return trial
    run.evaluate(at.q)  # back to the last accepted point
    return None


class _StallTest:
    """Whether one attempt has stopped making progress (and should restart).

    Stalled: no 5 % improvement over ``window`` iterations, or over half of it with a
    joint pressed on one of its limits, or a step the line search could not accept.
    """

    def __init__(
        self, start: _Progress, window: int, joints: tuple[np.ndarray, np.ndarray, np.ndarray]
    ) -> None:
        self.best, self.stale, self.at_limit = start, 0, 0
        self.window = window
        self.limit_window = max(1, (window + 1) // 2)
        self.iq, self.q_lo, self.q_hi = joints

    def rejected(self) -> None:
        """No step was accepted: stalled at once."""
        self.stale = self.window

    def stalled(self, at: _Point) -> bool:
        """Count the iteration that reached ``at``; True when the attempt should end."""
        if at.progress.better_than(self.best, by=IMPROVEMENT):
            self.best, self.stale, self.at_limit = at.progress, 0, 0
        else:
            self.stale += 1
            # No progress with a joint pressed on a limit: a limit blocks the way, so
            # restart after half the stall window instead of the whole.
            q = at.q[self.iq]
            near = np.minimum(q - self.q_lo, self.q_hi - q) < AT_LIMIT
            self.at_limit = self.at_limit + 1 if near.any() else 0
        return self.stale >= self.window or self.at_limit >= self.limit_window


@dataclass
class _Attempt:
    """Where one attempt ended: its last point, and whether the velocity solve failed."""

    end: _Point
    iterations: int
    failed: bool


def _attempt(
    run: _Run, velocity: Solver, start: _Point, iterations: int, budget: _Budget
) -> _Attempt:
    """Step from ``start`` until converged, stalled, failed or out of budget.

    ``iterations`` is the count spent before this attempt; the returned count includes it.
    """
    at, stall = start, _StallTest(start.progress, budget.stall_iterations, run.joints)
    while iterations < budget.max_iterations:
        try:
            v = velocity.solve(run.cfg, budget.dt)
        except SolverError:
            return _Attempt(at, iterations, failed=True)
        iterations += 1
        accepted = _line_search(run, at, v, budget.dt, budget.line_search)
        if accepted is None:
            stall.rejected()
        else:
            at = accepted
        if at.progress.converged or stall.stalled(at):
            break
    return _Attempt(at, iterations, failed=False)


def _stop_reason(attempt: _Attempt, restarts: int, budget: _Budget) -> StopReason | None:
    """The restart policy: why the solve stops after ``attempt``, or None to restart."""
    if attempt.end.progress.converged:
        return StopReason.CONVERGED
    if attempt.iterations >= budget.max_iterations:
        return StopReason.MAX_ITERATIONS
    if restarts >= budget.max_restarts:
        return StopReason.SOLVER_FAILED if attempt.failed else StopReason.STALLED
    return None


def _check_budget(
    max_iterations: Any, max_restarts: Any, stall_iterations: Any, dt: Any, line_search: bool
) -> _Budget:
    return _Budget(
        max_iterations=_check_count(max_iterations, "max_iterations", 1),
        max_restarts=_check_count(max_restarts, "max_restarts", 0),
        stall_iterations=_check_count(stall_iterations, "stall_iterations", 1),
        dt=_check_positive(dt, "dt"),
        line_search=line_search,
    )


def _with_step_bound(
    limits: Sequence[Any] | None, dt: float, max_step: float | None, limit_gain: float
) -> Sequence[Any]:
    """The velocity solve's limits: the given ones (default the joint limits), and ``max_step``."""
    if limits is None:
        return default_limits(dt, max_step, limit_gain)
    if max_step is not None:
        return [*as_list(limits), VelocityLimit(v_max=max_step / dt)]
    return limits


def _default_sampler(robot: Robot, q_ref: np.ndarray, spread: float) -> Sampler:
    """Where a restart starts by default: uniform in the limits shrunk toward ``q_ref``."""
    return lambda g: sample_configuration(robot, g, q_ref, spread)


def _level_order(goals: Sequence[Goal]) -> list[int]:
    """The goals' levels in ranking order: priority order, the hard constraints last.

    The velocity solve holds hard constraints (level 0) at every step, and a step's
    second-order drift (1e-6 m against a 1e-6 m tolerance) is corrected by the next;
    ranked first, that drift would make the line search reject the steps the task
    levels need.
    """
    levels = {g.level for g in goals}
    return sorted(levels - {0}) + ([0] if 0 in levels else [])


@dataclass
class _Setup:
    """What a solve builds before it iterates, checked; :mod:`taskqp.ik.cache` keeps it
    between solves of the same robot, stack and options."""

    robot: Robot
    goals: list[Goal]
    level_order: list[int]
    joints: tuple[np.ndarray, np.ndarray, np.ndarray]
    budget: _Budget
    velocity: Solver
    cfg: Configuration
    spread: float
    loop: str
    compiled: CompiledLoop
    #: The model's position limits when made (their bytes: the joint bounds and the
    #: restart draws come from them): a setup is not reused once they are edited.
    position_limits: bytes

    def still_fits(self) -> bool:
        """True while the model's position limits are those the setup was made with."""
        model = self.robot.model
        return (
            model.lowerPositionLimit.tobytes() + model.upperPositionLimit.tobytes()
            == self.position_limits
        )


#: :func:`solve`'s options that shape its setup, in the order of the cache's key.
_SETTINGS = (
    "method", "solver", "levels", "tolerance", "tolerances", "max_iterations", "max_restarts",
    "stall_iterations", "dt", "max_step", "limit_gain", "line_search", "restart_spread",
    "damping", "loop",
)  # fmt: skip


def _set_up(
    robot: Robot | pin.Model,
    stack: Stack | Sequence,
    constraints: Sequence[BaseTask] | None,
    limits: Sequence[Any] | None,
    settings: dict[str, Any],
    options: dict[str, Any],
) -> _Setup:
    """Check the solve's input and build what it iterates with (see :func:`solve`)."""
    s = settings
    robot = as_robot(robot)
    stack = as_stack(stack)
    constraints = as_list(constraints)
    budget = _check_budget(
        s["max_iterations"], s["max_restarts"], s["stall_iterations"], s["dt"], s["line_search"]
    )
    loop = s["loop"]
    if loop not in LOOPS:
        raise InvalidInputError(f"loop must be one of {', '.join(map(repr, LOOPS))}, got {loop!r}")
    max_step = s["max_step"]
    if max_step is not None:
        max_step = _check_positive(max_step, "max_step")
    goals = select_goals(stack, constraints, s["levels"], s["tolerance"], s["tolerances"])
    limits = _with_step_bound(limits, budget.dt, max_step, s["limit_gain"])
    spread = s["restart_spread"]
    if not 0.0 < float(spread) <= 1.0:
        raise InvalidInputError(f"restart_spread must be in (0, 1], got {spread!r}")
    cfg = Configuration(robot)
    velocity = Solver(
        stack, method=s["method"], solver=s["solver"], limits=limits, constraints=constraints,
        damping=s["damping"], **options,
    )  # fmt: skip
    level_order = _level_order(goals)
    joints = bounded_joints(robot)
    compiled = CompiledLoop(velocity, cfg, goals, level_order, joints, float(spread), budget)
    model = robot.model
    return _Setup(
        robot, goals, level_order, joints, budget, velocity, cfg, float(spread), loop, compiled,
        model.lowerPositionLimit.tobytes() + model.upperPositionLimit.tobytes(),
    )  # fmt: skip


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
    loop: str = "auto",
    _cache: SolveCache | None = None,
    **options: Any,
) -> IKResult:
    """Iterate the velocity solver until the goal tasks are within tolerance.

    Goals are the hard ``constraints`` and the tasks of the top ``levels`` levels
    (default: every level), except posture, damping, gradient and constant-row tasks.
    Give goal tasks ``gain=1`` (a frame task's default) for Gauss-Newton steps.

    What a solve builds before it iterates (the velocity solver with its layout and
    compiled step, the goals, a configuration) is kept for the next call with the same
    robot, the same task objects in the same levels with the same settings, and the
    same options (:mod:`taskqp.ik.cache`): a loop of ``task.set_target(...)`` then
    ``ik.solve(...)`` builds it once. Targets, gains and costs are read at every call,
    and a kept setup gives bit for bit the result of a new one.

    Args:
        robot: The robot (or a ``pin.Model``).
        stack: The task stack, targets set (``task.set_target``).
        q_init: Start configuration (nq); default the robot's ``q0``.
        seed: Seed of the restarts' random generator (an int or a ``SeedSequence``);
            the same seed gives the same result.
        method: Velocity formulation: ``"lexicographic"``, ``"weighted"``, ``"sns"``
            (the closed form inside the limits), ``"nullspace"`` (the closed form
            takes no limits: pass ``limits=[]``, ``max_step=None``).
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
        loop: ``"auto"``: iterate in the compiled one-call step when it can run the
            whole solve alone (built-in tasks and limits, frame and CoM goals, no hard
            constraints, the default sampler; :mod:`taskqp.ik.kernel_loop`), else in
            Python. ``"python"``: always in Python. Both follow the same rules, so the
            results agree to rounding; ``IKResult.loop`` says which ran.
        _cache: Private: where the setup of the solve (its velocity solver, goals and
            configuration) is kept for the next solve of the same robot, stack and
            options (:mod:`taskqp.ik.cache`); default the process's cache.
        **options: Passed to :class:`taskqp.Solver` (``eps``, ``backend_options``...).

    Returns:
        An :class:`IKResult`; an unreachable target gives ``success=False`` and the
        reason, it never raises.

    Raises:
        TaskqpError: bad input only (an unknown frame, a task without target, a ``q_init``
            of the wrong size, a non-positive budget...), before any iteration.
    """
    values = (
        method, solver, levels, tolerance, tolerances, max_iterations, max_restarts,
        stall_iterations, dt, max_step, limit_gain, line_search, restart_spread, damping, loop,
    )  # fmt: skip
    cache = SOLVES if _cache is None else _cache
    key = cache.key(robot, stack, constraints, limits, values, options)
    setup = cache.take(key)
    if setup is not None and not setup.still_fits():
        setup = None
    if setup is None:
        settings = dict(zip(_SETTINGS, values, strict=True))
        setup = _set_up(robot, stack, constraints, limits, settings, options)
    result = _solve_with(setup, q_init, seed, sampler)
    cache.put(key, setup, (robot, stack, constraints, limits))
    return result


def _solve_with(
    setup: _Setup, q_init: np.ndarray | None, seed: Any, sampler: Sampler | None
) -> IKResult:
    """One solve on a setup (made for it, or kept from an earlier solve: the same)."""
    cfg = setup.cfg
    cfg.update(setup.robot.q0 if q_init is None else q_init)  # raises on a bad q_init
    velocity, budget = setup.velocity, setup.budget
    velocity.reset()
    if setup.loop == "auto" and sampler is None:
        compiled = setup.compiled.run(cfg, seed)
        if compiled is not None:
            return compiled
    rng = np.random.default_rng(numpy_seed(seed))
    q_ref = cfg.q
    draw = sampler or _default_sampler(setup.robot, q_ref, setup.spread)
    run = _Run(setup)
    at = run.point(q_ref)  # raises on an unknown frame or a missing target
    iterations = restarts = 0
    reason: StopReason | None = StopReason.CONVERGED if at.progress.converged else None
    while reason is None:
        attempt = _attempt(run, velocity, at, iterations, budget)
        at, iterations = attempt.end, attempt.iterations
        reason = _stop_reason(attempt, restarts, budget)
        if reason is None:
            restarts += 1
            velocity.reset()
            at = run.point(draw(rng))
            if at.progress.converged:
                reason = StopReason.CONVERGED
    return _result(run, at, reason, iterations, restarts)


def _result(run: _Run, at: _Point, reason: StopReason, iterations: int, restarts: int) -> IKResult:
    """The converged point, or else the best one of the whole run."""
    assert run.best is not None
    best_progress, q_best, errors = (
        (at.progress, at.q, at.errors) if reason is StopReason.CONVERGED else run.best
    )
    return IKResult.stopped(
        q_best, best_progress.converged, tuple(errors), iterations, restarts, reason
    )
