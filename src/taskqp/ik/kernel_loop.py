""":func:`taskqp.ik.solve`'s loop iterated in the one-call step (``cpp/step/ik_loop.cpp``).

For a stack the one-call step runs alone (built-in tasks and limits, no hard
constraints), with goals the C++ loop measures itself (frame tasks with a world
target, CoM tasks), the whole solve is one call with the GIL released: each
iteration's velocity solve, the line search, the stall test, the restarts and the
convergence tests in metres and radians. Its rules and constants are the Python
loop's (:mod:`taskqp.ik.solve`), in the same order.

Restarts start from the configurations the default sampler draws from the solve's
seed. For an int or a ``SeedSequence`` the C++ loop draws them itself, when it
restarts, with NumPy's ``SeedSequence`` and ``PCG64`` (:mod:`taskqp.ik.seeds`): the
numbers ``np.random.default_rng(seed)`` gives, without making that generator. For
another seed (``None``, a ``Generator``) they are drawn here, before the call, every
joint of every restart in one array, which yields the same numbers as the Python
loop's draws one restart at a time (NumPy's generators fill an array in order). At
most ``min(max_restarts, max_iterations)`` are drawn (each restart follows at least
one iteration).

Whenever a step is one the Python formulation would not finish in the kernel (its
DAQP fallback, rows or a velocity not finite), the C++ loop gives up and the Python
loop solves from the start: the outcome is then the Python loop's exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from ..configuration import Configuration
from ..exceptions import TaskDefinitionError
from ..formulations.compiled import CompiledLexicographic, _Compiled
from ..kernel import step as step_kernel
from ..solver import Solver
from ..tasks.com import ComTask
from ..tasks.frame import FrameTask
from .goals import Goal
from .result import IKResult, StopReason, TaskError
from .seeds import numpy_seed, seed_words

#: Loops ``ik.solve`` may iterate with (its ``loop`` option).
LOOPS = ("auto", "python")

#: StopReason by the C++ loop's code (cpp/step/ik_loop.hpp, IkReason).
_REASONS = (
    StopReason.CONVERGED,
    StopReason.MAX_ITERATIONS,
    StopReason.STALLED,
    StopReason.SOLVER_FAILED,
)


def _measured(goal: Goal) -> bool:
    """True if the C++ loop measures this goal as :meth:`Goal.measure` does."""
    task = goal.task
    if type(task) is FrameTask:
        return not task.lm_damping
    return type(task) is ComTask


def _axes(cost: Any) -> tuple[bool, bool, bool]:
    """Which of three axes a cost (a number or three) weights (cost > 0)."""
    if isinstance(cost, (int, float)):
        return (cost > 0.0,) * 3
    a, b, c = (np.asarray(cost, dtype=float) * np.ones(3) > 0.0).tolist()
    return a, b, c


class _GoalArrays:
    """The goals as the step's ``ik`` takes them: the fixed part made once, the targets,
    costs and axes refilled at every solve (they are data)."""

    def __init__(self, goals: Sequence[Goal], cfg: Configuration) -> None:
        k = len(goals)
        self.goals = list(goals)
        self.com = np.zeros(k, dtype=np.int64)
        self.levels = np.zeros(k, dtype=np.int64)
        self.frames = np.full(k, -1, dtype=np.int64)
        self.targets = np.tile(np.eye(4), (k, 1, 1))
        self.costs = np.zeros((k, 6))
        self.axes = np.zeros((k, 6), dtype=np.uint8)
        self.tolerances = np.zeros((k, 2))
        for i, goal in enumerate(goals):
            self.levels[i] = goal.level
            self.tolerances[i] = goal.tolerance
            if isinstance(goal.task, FrameTask):
                self.frames[i] = cfg.frame_id(goal.task.frame)
            else:
                self.com[i] = 1

    def fill(self) -> tuple[tuple[np.ndarray, ...], list[tuple]]:
        """The arrays at the goals' current targets and costs, and the (name, quantity,
        unit, tolerance, level) of each error the step returns, in :meth:`Goal.measure`'s
        order. Raises TaskDefinitionError for a goal without a target."""
        labels: list[tuple] = []
        targets, costs, axes = self.targets, self.costs, self.axes
        for i, goal in enumerate(self.goals):
            task, (tol_p, tol_r) = goal.task, goal.tolerance
            if isinstance(task, FrameTask):
                targets[i] = task.target_or_raise().homogeneous
                costs[i] = task.row_costs(6)
                p_axes, r_axes = _axes(task.position_cost), _axes(task.orientation_cost)
                axes[i, :3], axes[i, 3:] = p_axes, r_axes
                if any(p_axes):
                    labels.append((task.name, "position", "m", tol_p, goal.level))
                if any(r_axes):
                    labels.append((task.name, "orientation", "rad", tol_r, goal.level))
            else:
                assert isinstance(task, ComTask)
                if task.target is None:  # ComTask.compute_error's error
                    raise TaskDefinitionError(
                        f"CoM task {task.name!r} has no target; call set_target(position)"
                    )
                targets[i, :3, 3] = task.target
                costs[i, :3] = task.row_costs(3)
                labels.append((task.name, "position", "m", tol_p, goal.level))
        arrays = (self.com, self.levels, self.frames, targets, costs, axes, self.tolerances)
        return arrays, labels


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
    draws = np.empty((count, q_ref.size))
    draws[:] = q_ref
    # rng.uniform(lo, hi, size) is lo + (hi - lo) * next_double, entry by entry in C order:
    # the same numbers, without uniform's broadcasting checks (tests/test_ik_cache.py).
    u = lo + (hi - lo) * rng.random((count, iq.size))
    draws[:, iq] = u if spread == 1.0 else draws[:, iq] + spread * (u - draws[:, iq])
    return draws


class CompiledLoop:
    """The C++ loop of one solve setup (:mod:`taskqp.ik.cache` keeps it between solves).

    What does not change between solves of the same setup (whether the step can run
    the solve alone, the goal arrays' fixed part, the joint bounds as arrays) is made
    here once; :meth:`run` reads the rest.
    """

    def __init__(
        self,
        velocity: Solver,
        cfg: Configuration,
        goals: Sequence[Goal],
        level_order: Sequence[int],
        joints: tuple[np.ndarray, np.ndarray, np.ndarray],
        spread: float,
        budget: Any,
    ) -> None:
        formulation = getattr(velocity, "_impl", None)
        #: False: this setup's solves always run in Python.
        self.possible = bool(
            step_kernel.available()
            and isinstance(formulation, _Compiled)
            and getattr(velocity, "_projector", None) is None
            and all(_measured(g) for g in goals)
            and not cfg.robot.couplings
        )
        self.formulation = formulation
        self.budget = budget
        self.spread = spread
        iq, lo, hi = joints
        self.joints = joints
        self.iq = np.ascontiguousarray(iq, dtype=np.int64)
        self.lo = np.ascontiguousarray(lo, dtype=float)
        self.hi = np.ascontiguousarray(hi, dtype=float)
        self.order = np.asarray(level_order, dtype=np.int64)
        self.count = min(budget.max_restarts, budget.max_iterations)
        self.check = isinstance(formulation, CompiledLexicographic) and formulation.feas_tol > 0.0
        self.arrays = _GoalArrays(goals, cfg) if self.possible else None

    def run(self, cfg: Configuration, seed: Any) -> IKResult | None:
        """The solve by the C++ loop from ``cfg``'s configuration, or None when the Python
        loop must run it.

        ``seed`` is the solve's: the C++ loop draws its restarts itself from one it can
        read (:mod:`taskqp.ik.seeds`), the same numbers as NumPy's generator, and only
        when it restarts; from another, NumPy's generator draws them before the call
        (a ``Generator`` given as the seed is then put back as it was for the Python loop).
        """
        if not self.possible:
            return None
        q0 = cfg._q
        iq = self.iq
        budget = self.budget
        assert self.arrays is not None
        arrays, labels = self.arrays.fill()  # raises on a goal without a target
        formulation = cast(_Compiled, self.formulation)
        step = formulation.step_for_loop(cfg, budget.dt)
        if step is None and formulation.plan is None:
            # A cost or flag changed what the layout was compiled for since the last
            # solve: compiled again, as a new solver would compile it.
            step = formulation.step_for_loop(cfg, budget.dt)
        if step is None:
            return None
        words = seed_words(seed)
        tail = (
            budget.max_iterations,
            budget.max_restarts,
            budget.stall_iterations,
            budget.dt,
            budget.line_search,
            self.check,
        )
        rng: np.random.Generator | None = None
        state: Any = None
        if words is not None:
            done, q, reason, iterations, restarts, success, values = step.ik_seeded(
                *arrays, self.order, iq, self.lo, self.hi, words[0], words[1], self.count,
                self.spread, q0, *tail,
            )  # fmt: skip
        else:
            rng = np.random.default_rng(numpy_seed(seed))
            state = rng.bit_generator.state
            draws = restart_draws(rng, q0, self.joints, self.spread, self.count)
            done, q, reason, iterations, restarts, success, values = step.ik(
                *arrays, self.order, iq, self.lo, self.hi, draws, q0, *tail
            )
        if not done:  # (also for a start outside the limits: the Python solver reports it)
            if rng is not None:
                rng.bit_generator.state = state  # the Python loop draws the same restarts
            return None
        errors = tuple(
            TaskError(name, quantity, value, unit, tol, level)
            for (name, quantity, unit, tol, level), value in zip(
                labels, values.tolist(), strict=True
            )
        )
        return IKResult.stopped(
            q, bool(success), errors, int(iterations), int(restarts), _REASONS[reason],
            loop="compiled",
        )  # fmt: skip
