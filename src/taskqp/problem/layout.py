"""The problem layout: a stack compiled once into fixed row blocks, filled in place.

When a :class:`~taskqp.Solver` first solves, it learns every task's row count
and lays the stack out once:

- ``A`` (M x nv) and ``b`` (M): every level's equality rows ``A v ≈ b``, level
  after level, and ``weights`` (M): their costs ``c`` (the objective is
  ``½‖diag(c)(A v − b)‖²``); ``eq_offsets[k] : eq_offsets[k + 1]`` are level k's rows;
- ``Ai``, ``lower``, ``upper``, ``cost``: every level's inequality rows
  ``lower ≤ Ai v ≤ upper`` and the costs of their slacks, by ``in_offsets``;
- the hard part: constraint tasks' equality rows ``E v = d`` and inequality
  rows ``l ≤ C v ≤ u``, and the velocity box of the limits.

Each step :meth:`ProblemLayout.fill` asks every task for its rows and writes
them into their block; the compiled kernel reads the buffers as they are (no
stacking, no copies). An error-feedback task (one that keeps
:class:`~taskqp.Task`'s ``compute_rows``, as every built-in frame, CoM,
posture and damping task does, and any custom task written against
``compute_error`` / ``compute_jacobian``) has its error and Jacobian written
straight into its block (``b = −(gain/dt) e + b_ff``); other tasks go through
their ``compute_rows``. Rows of cost zero have no block (they add nothing to
any objective). A task whose row count or zero-cost pattern changes makes the
layout compile itself again. :meth:`ProblemLayout.level` shows one level's
blocks, e.g. to inspect ``A`` and ``b`` at a configuration.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol, cast

import numpy as np

from .._validation import all_finite
from ..configuration import AnyConfiguration
from ..exceptions import StackError
from ..limits.box import VelocityBox, combine_limits, precedence_order
from ..stack import Level, Stack
from ..tasks.frame import FrameTask
from ..tasks.task import (
    BaseTask,
    InequalityRows,
    InequalityTask,
    Task,
    TaskRows,
    check_finite_rows,
)
from .couplings import coupling_constraints
from .frame_rows import FrameBatch, batchable
from .hard import HardSet
from .rows import rows_of


def _same_rows(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is b
    return a.shape == b.shape and bool((a == b).all())


_GENERATIONS = itertools.count(1)


class _LayoutChangedError(Exception):
    """A task's rows no longer fit its block: compile the layout again."""


@dataclass
class _Block:
    """Where one task's rows go: ``start:stop`` of its buffer, and which rows count."""

    task: BaseTask
    start: int
    stop: int
    rows: int  # rows the task produces
    kept: np.ndarray | None  # rows with a nonzero cost (None: all)
    cost: Any = None  # the cost vector the selection was made for
    feedback: bool = False  # an error-feedback task: error and Jacobian written directly
    feedforward: bool = False  # ... that defines a feed-forward term
    source: Any = None  # the task's own ``cost`` attribute the weights were made from
    refill: bool = False  # that cost vector is writable: its owner may refill it in place
    A: np.ndarray | None = None  # views of the block in the layout's buffers
    b: np.ndarray | None = None


@dataclass
class LevelView:
    """One level's blocks of a filled layout (views into the layout's buffers)."""

    label: str
    A: np.ndarray
    b: np.ndarray
    weights: np.ndarray
    Ai: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    cost: np.ndarray
    inequality_names: list[str] = field(default_factory=list)  # the task's name per row
    equality_names: list[str] = field(default_factory=list)  # ... per equality row

    @property
    def weighted(self) -> tuple[np.ndarray, np.ndarray]:
        """``(diag(c) A, c ∘ b)``: the level's rows as one least-squares block."""
        return self.A * self.weights[:, None], self.b * self.weights


def _is_feedback(task: BaseTask) -> bool:
    """True for a task whose rows are Task's: ``b = −(gain/dt) e + b_ff``, ``A = J``."""
    return isinstance(task, Task) and task.feedback_rows


def _bounds_of(task: BaseTask, configuration: AnyConfiguration, dt: float) -> InequalityRows:
    """An inequality task's rows (``is_inequality`` tasks are :class:`InequalityTask`)."""
    return cast(InequalityTask, task).compute_bounds(configuration, dt)


def _constraint_rows(task: BaseTask, configuration: AnyConfiguration, dt: float) -> TaskRows:
    """An equality constraint's checked rows."""
    return cast(Task, task).compute_rows(configuration, dt)


def _inequality_block(
    task: BaseTask, configuration: AnyConfiguration, dt: float, start: int
) -> _Block:
    """An inequality task's block from row ``start``: all its rows."""
    k = _bounds_of(task, configuration, dt).A.shape[0]
    return _Block(task, start, start + k, k, None)


def _objective_block(
    task: BaseTask, configuration: AnyConfiguration, dt: float, start: int
) -> _Block:
    """A level's equality task's block from row ``start``: its rows of nonzero cost."""
    rows = rows_of(task, configuration, dt)
    kept = task.weighted_rows(rows.cost)
    k = rows.b.size if kept is None else kept.size
    blk = _Block(task, start, start + k, rows.b.size, kept, rows.cost)
    blk.feedback = _is_feedback(task)
    blk.feedforward = blk.feedback and cast(Task, task).has_feedforward
    return blk


def _constraint_block(
    task: BaseTask, configuration: AnyConfiguration, dt: float, start: int
) -> _Block:
    """An equality constraint's block from row ``start``: a positive cost marks a row that holds."""
    rows = _constraint_rows(task, configuration, dt)
    kept = np.flatnonzero(rows.cost > 0)
    return _Block(task, start, start + kept.size, rows.b.size, kept, rows.cost.copy())


class ProblemLayout:
    """A stack, its constraints and limits, laid out once for a configuration's shapes.

    Args:
        stack: The priority levels (no level: only the hard part is laid out).
        constraints: Tasks held as hard constraints; the robot's coupled mimic
            joints are added to them (:mod:`taskqp.problem.couplings`).
        limits: Hard limits (combined into one velocity box).
        configuration: A configuration of the robot the stack runs on.
        dt: Control period (s) used to learn the shapes.
        kernel_rows: Let the compiled kernel write plain frame tasks' rows in one
            call (:class:`~taskqp.problem.frame_rows.FrameBatch`). False: every task
            writes its own rows through its Python methods, as the Python
            formulations need to stay the kernel's independent reference.
    """

    def __init__(
        self,
        stack: Stack | Sequence[Level],
        constraints: Sequence[BaseTask],
        limits: Sequence[Any],
        configuration: AnyConfiguration,
        dt: float,
        kernel_rows: bool = True,
    ) -> None:
        for task in constraints:
            if not isinstance(task, BaseTask):
                raise StackError(f"constraint {task!r} is not a taskqp task")
        self.stack = stack
        # A robot's coupled mimic joints hold as hard constraints too (couplings.py).
        self.constraints = list(constraints) + coupling_constraints(configuration)
        self.limits = list(limits)
        self._order = precedence_order(self.limits)
        self.nv = int(configuration.nv)
        self.kernel_rows = bool(kernel_rows)
        self.box: VelocityBox | None = None
        self._compile(configuration, dt)

    # ------------------------------------------------------------ compile
    def _compile(self, configuration: AnyConfiguration, dt: float) -> None:
        m, mi = self._lay_out_levels(configuration, dt)
        self._allocate_equalities(m)
        self._batch_frame_rows(configuration)
        # Blocks (and the box) the one-call step writes in C++ (problem/step_plan.py).
        self._claimed: list[_Block] = []
        self._claimed_in: list[_Block] = []
        self._claimed_hard_in: list[_Block] = []
        self._claimed_hard_eq: list[_Block] = []
        self._box_claimed = False
        self.model = getattr(configuration, "model", None)
        self._allocate_inequalities(mi)
        self._lay_out_hard(configuration, dt)
        hard = ["constraints"] if self.has_hard_rows else []
        self.labels = hard + [lv.label for lv in self.stack]
        #: Unique per compilation (of any layout): buffers bound elsewhere (the kernel)
        #: belong to the layout compiled under this number, and are stale when it moves.
        self.generation = next(_GENERATIONS)

    def _lay_out_levels(self, configuration: AnyConfiguration, dt: float) -> tuple[int, int]:
        """Every level's blocks and offsets; returns the equality and inequality row counts."""
        self._eq: list[list[_Block]] = []
        self._in: list[list[_Block]] = []
        eq_offsets, in_offsets = [0], [0]
        m = mi = 0
        for level in self.stack:
            eq_blocks, in_blocks = [], []
            for task in level.tasks:
                if task.is_inequality:
                    in_blocks.append(_inequality_block(task, configuration, dt, mi))
                    mi = in_blocks[-1].stop
                else:
                    eq_blocks.append(_objective_block(task, configuration, dt, m))
                    m = eq_blocks[-1].stop
            self._eq.append(eq_blocks)
            self._in.append(in_blocks)
            eq_offsets.append(m)
            in_offsets.append(mi)
        self.eq_offsets = np.array(eq_offsets, dtype=np.int64)
        self.in_offsets = np.array(in_offsets, dtype=np.int64)
        return m, mi

    def _allocate_equalities(self, m: int) -> None:
        """The ``A``, ``b``, ``weights`` buffers, each equality block bound to its rows."""
        self.A = np.zeros((m, self.nv))
        self.b = np.zeros(m)
        self.weights = np.zeros(m)
        self._blocks = [blk for blocks in self._eq for blk in blocks]
        self.equality_names = [
            blk.task.name for blk in self._blocks for _ in range(blk.stop - blk.start)
        ]
        for blk in self._blocks:
            blk.A, blk.b = self.A[blk.start : blk.stop], self.b[blk.start : blk.stop]
            blk.source = blk.task.cost
            blk.refill = bool(blk.cost.flags.writeable)
            self._set_weights(blk)

    def _batch_frame_rows(self, configuration: AnyConfiguration) -> None:
        """Plain frame tasks: their rows come from the kernel in one call (frame_rows.py)."""
        batched = [self.kernel_rows and batchable(blk.task, configuration) for blk in self._blocks]
        framed = [blk for blk, yes in zip(self._blocks, batched, strict=True) if yes]
        others = [blk for blk, yes in zip(self._blocks, batched, strict=True) if not yes]
        self._frames = (
            FrameBatch(
                [(cast(FrameTask, blk.task), blk.start, blk.kept) for blk in framed],
                configuration,
                self.A,
                self.b,
            )
            if framed
            else None
        )
        self._framed = framed
        self._blocks = others  # the rest write their own rows

    def _allocate_inequalities(self, mi: int) -> None:
        """The ``Ai``, ``lower``, ``upper``, ``cost`` buffers of the levels' inequality rows."""
        self.Ai = np.zeros((mi, self.nv))
        self.lower = np.zeros(mi)
        self.upper = np.zeros(mi)
        self.cost = np.zeros(mi)
        self._in_blocks = [blk for blocks in self._in for blk in blocks]
        self.inequality_names = [blk.task.name for blk in self._in_blocks for _ in range(blk.rows)]

    def _lay_out_hard(self, configuration: AnyConfiguration, dt: float) -> None:
        """The hard part: constraint tasks' blocks and their ``E, d`` and ``C, l, u`` buffers."""
        self._hard_eq: list[_Block] = []
        self._hard_in: list[_Block] = []
        me = mc = 0
        for task in self.constraints:
            if task.is_inequality:
                self._hard_in.append(_inequality_block(task, configuration, dt, mc))
                mc = self._hard_in[-1].stop
            else:
                self._hard_eq.append(_constraint_block(task, configuration, dt, me))
                me = self._hard_eq[-1].stop
        self._allocate_hard_part(me, mc)
        self.eq_names = [
            blk.task.name for blk in self._hard_eq for _ in range(blk.stop - blk.start)
        ]
        self.ineq_names = [blk.task.name for blk in self._hard_in for _ in range(blk.rows)]

    # --------------------------------------------------------------- fill
    def fill(self, configuration: AnyConfiguration, dt: float) -> None:
        """Every task's rows at ``configuration`` into their blocks, and the velocity box.

        Raises:
            NonFiniteError: a task produced NaN or inf rows (named).
            ShapeError, TaskDefinitionError, LimitError: as the tasks and limits raise them.
        """
        try:
            self._fill(configuration, dt)
        except _LayoutChangedError:
            self._compile(configuration, dt)
            self._fill(configuration, dt)

    def claim(self, blocks: Sequence[_Block], box: bool) -> None:
        """Leave ``blocks`` (and the box, if ``box``) to a compiled step that writes them.

        ``blocks`` may be level equality blocks, level inequality blocks and hard
        inequality blocks (:attr:`inequality_blocks`). :meth:`fill_unclaimed` then
        writes only the rest; :meth:`fill` still writes everything (the Python
        reference, and the step's way to name a bad row).
        """
        claimed = {id(blk) for blk in blocks}
        self._claimed = [blk for blk in self._blocks if id(blk) in claimed]
        self._blocks = [blk for blk in self._blocks if id(blk) not in claimed]
        self._claimed_in = [blk for blk in self._in_blocks if id(blk) in claimed]
        self._in_blocks = [blk for blk in self._in_blocks if id(blk) not in claimed]
        self._claimed_hard_in = [blk for blk in self._hard_in if id(blk) in claimed]
        self._hard_in = [blk for blk in self._hard_in if id(blk) not in claimed]
        self._claimed_hard_eq = [blk for blk in self._hard_eq if id(blk) in claimed]
        self._hard_eq = [blk for blk in self._hard_eq if id(blk) not in claimed]
        self._box_claimed = bool(box)

    @property
    def hard_equality_blocks(self) -> list[_Block]:
        """The constraints' equality blocks (claimed ones included)."""
        return [*self._claimed_hard_eq, *self._hard_eq]

    @property
    def inequality_blocks(self) -> tuple[list[_Block], list[_Block]]:
        """The levels' inequality blocks and the hard ones (claimed ones included)."""
        return [*self._claimed_in, *self._in_blocks], [*self._claimed_hard_in, *self._hard_in]

    @property
    def equality_blocks(self) -> list[_Block]:
        """The level blocks that write their own rows (claimed ones included)."""
        return [*self._claimed, *self._blocks]

    @property
    def unclaimed(self) -> bool:
        """True if some part is left to Python after :meth:`claim` (rows or the box)."""
        return bool(
            self._blocks
            or self._in_blocks
            or self._hard_eq
            or self._hard_in
            or (self.limits and not self._box_claimed)
        )

    def fill_unclaimed(self, configuration: AnyConfiguration, dt: float) -> bool:
        """:meth:`fill` of what :meth:`claim` left to Python; True if the layout compiled again.

        A compilation (a task's row count changed) drops the claims and fills
        everything in Python; the step is then bound again to the new layout.
        """
        try:
            self._fill(configuration, dt, claimed=False)
        except _LayoutChangedError:
            self._compile(configuration, dt)
            self._fill(configuration, dt)
            return True
        return False

    def _recost(self, blk: _Block, cost: np.ndarray) -> None:
        """A task's cost changed: new weights, or a new layout if other rows now count."""
        if not _same_rows(blk.task.weighted_rows(cost), blk.kept):
            raise _LayoutChangedError
        blk.cost, blk.source = cost, blk.task.cost
        blk.refill = bool(cost.flags.writeable)
        self._set_weights(blk)

    def _set_weights(self, blk: _Block) -> None:
        cost = blk.cost
        self.weights[blk.start : blk.stop] = cost if blk.kept is None else cost[blk.kept]

    def _fill(self, configuration: AnyConfiguration, dt: float, claimed: bool = True) -> None:
        copyto, multiply = np.copyto, np.multiply
        blocks = [*self._claimed, *self._blocks] if claimed and self._claimed else self._blocks
        if self._frames is not None:
            self._frames.fill(configuration, dt)
            for blk in self._framed:
                task = blk.task
                if task.cost is not blk.source or blk.refill:
                    self._recost(blk, task.row_costs(blk.rows))
        for blk in blocks:
            task = blk.task
            k = blk.kept
            if blk.feedback:  # the hot path: error and Jacobian straight into the block
                e, J = task.compute_error_and_jacobian(configuration)  # type: ignore[attr-defined]
                if getattr(J, "shape", None) != (blk.rows, self.nv) or len(e) != blk.rows:
                    rows_of(task, configuration, dt)  # raises the task's ShapeError
                    raise _LayoutChangedError
                gain = -task.gain / dt  # type: ignore[attr-defined]
                if k is None:
                    copyto(blk.A, J)  # type: ignore[arg-type]
                    multiply(e, gain, out=blk.b)
                else:
                    copyto(blk.A, J[k])  # type: ignore[arg-type]
                    multiply(np.asarray(e)[k], gain, out=blk.b)
                if blk.feedforward:
                    ff = task.compute_feedforward(configuration)  # type: ignore[attr-defined]
                    if ff is not None:
                        blk.b += ff if k is None else np.asarray(ff)[k]  # type: ignore[operator]
                # A new cost object, or one its owner may refill in place (writable):
                # its values are read again, as the Python formulations read them.
                if task.cost is not blk.source or blk.refill:
                    self._recost(blk, task.row_costs(blk.rows))
                continue
            rows = rows_of(task, configuration, dt)
            if rows.b.size != blk.rows:
                raise _LayoutChangedError
            blk.A[...] = rows.A if k is None else rows.A[k]  # type: ignore[index]
            blk.b[...] = rows.b if k is None else rows.b[k]  # type: ignore[index]
            if rows.cost is not blk.cost or blk.refill:
                self._recost(blk, rows.cost)
        A, b = self.A, self.b
        if not (all_finite(A) and all_finite(b)):
            for blk in self._framed + blocks:
                check_finite_rows(blk.task, rows_of(blk.task, configuration, dt))
        in_blocks, hard_in = self._in_blocks, self._hard_in
        if claimed and (self._claimed_in or self._claimed_hard_in):
            in_blocks, hard_in = self.inequality_blocks
        for blk in in_blocks:
            bounds = self._write_inequality(blk, configuration, dt, self.Ai, self.lower, self.upper)
            self.cost[blk.start : blk.stop] = bounds.cost
        hard_eq = self.hard_equality_blocks if claimed else self._hard_eq
        for blk in hard_eq:
            rows = _constraint_rows(blk.task, configuration, dt)
            if rows.b.size != blk.rows or not np.array_equal(rows.cost > 0, blk.cost > 0):
                raise _LayoutChangedError
            self.E[blk.start : blk.stop] = rows.A[blk.kept]
            self.d[blk.start : blk.stop] = rows.b[blk.kept]
        for blk in hard_in:
            self._write_inequality(blk, configuration, dt, self.C, self.l, self.u)
        if self.limits and (claimed or not self._box_claimed):
            self.box = combine_limits(self._order, self.limits, configuration, dt)
            np.copyto(self.lb, self.box.lower)  # the buffers stay: the kernel has them
            np.copyto(self.ub, self.box.upper)

    @staticmethod
    def _write_inequality(
        blk: _Block,
        configuration: AnyConfiguration,
        dt: float,
        A: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> InequalityRows:
        rows = _bounds_of(blk.task, configuration, dt)
        if rows.A.shape[0] != blk.rows:
            raise _LayoutChangedError
        A[blk.start : blk.stop] = rows.A
        lower[blk.start : blk.stop] = rows.lower
        upper[blk.start : blk.stop] = rows.upper
        return rows

    # ------------------------------------------------------------- views
    @property
    def levels(self) -> int:
        """Number of priority levels."""
        return len(self._eq)

    def level(self, k: int) -> LevelView:
        """Level ``k``'s blocks (0 = the stack's first level), as views of the buffers."""
        e0, e1 = int(self.eq_offsets[k]), int(self.eq_offsets[k + 1])
        i0, i1 = int(self.in_offsets[k]), int(self.in_offsets[k + 1])
        return LevelView(
            self.stack[k].label,
            self.A[e0:e1],
            self.b[e0:e1],
            self.weights[e0:e1],
            self.Ai[i0:i1],
            self.lower[i0:i1],
            self.upper[i0:i1],
            self.cost[i0:i1],
            self.inequality_names[i0:i1],
            self.equality_names[e0:e1],
        )

    def fits(self, configuration: AnyConfiguration) -> bool:
        """True if this layout was made for ``configuration``'s robot (same nv, same model)."""
        return self.nv == configuration.nv and self.model is getattr(configuration, "model", None)

    def kernel_buffers(self) -> tuple[np.ndarray, ...]:
        """The buffers the compiled kernel is bound to, in its order.

        ``(lb, ub, E, d, C, l, u, A, b, weights, eq_offsets, Ai, lower, upper, cost,
        in_offsets)``: fixed until the layout compiles again (``generation``).
        """
        return (
            self.lb,
            self.ub,
            self.E,
            self.d,
            self.C,
            self.l,
            self.u,
            self.A,
            self.b,
            self.weights,
            self.eq_offsets,
            self.Ai,
            self.lower,
            self.upper,
            self.cost,
            self.in_offsets,
        )

    def hard_equality_rows(self) -> list[tuple[BaseTask, np.ndarray, int]]:
        """``(task, rows, start)`` of each hard equality constraint, whoever writes it
        (Python or the one-call step).

        ``rows``: the task's rows of positive cost, the ones it holds (the same
        array objects until the layout compiles again); ``start``: the first of
        their rows in ``E`` and ``d``.
        """
        return [
            (blk.task, cast(np.ndarray, blk.kept), blk.start) for blk in self.hard_equality_blocks
        ]

    @property
    def has_hard_rows(self) -> bool:
        """True if constraint tasks gave rows (they are then a level of their own, first)."""
        return bool(self.E.shape[0] or self.C.shape[0])

    def _allocate_hard_part(self, me: int, mc: int) -> None:
        """The box ``lb, ub`` (free) and the hard rows ``E, d`` (``me`` rows) and ``C, l, u``
        (``mc``) as views of one buffer: one copy keeps them all (:meth:`hard_snapshot`,
        taken every step by the compiled formulations)."""
        nv = self.nv
        shapes = ((nv,), (nv,), (me, nv), (me,), (mc, nv), (mc,), (mc,))
        sizes = [int(np.prod(shape)) for shape in shapes]
        self._hard_shapes = shapes
        self._hard_offsets = np.cumsum([0, *sizes]).tolist()
        self._hard_flat = np.zeros(self._hard_offsets[-1])
        self.lb, self.ub, self.E, self.d, self.C, self.l, self.u = self._hard_views(self._hard_flat)
        self.lb.fill(-np.inf)
        self.ub.fill(np.inf)

    def _hard_views(self, flat: np.ndarray) -> tuple[np.ndarray, ...]:
        offsets = self._hard_offsets
        return tuple(
            flat[offsets[k] : offsets[k + 1]].reshape(shape)
            for k, shape in enumerate(self._hard_shapes)
        )

    def hard_snapshot(self) -> Callable[[], tuple[np.ndarray, ...]]:
        """``(lb, ub, E, d, C, l, u)`` as they are now: what :meth:`hard_set` reads, kept
        for a :class:`~taskqp.problem.hard.HardSet` made later (the next fill overwrites).

        Returns a function that gives the copies as separate arrays: the one copy is
        taken now, the arrays are made when read.
        """
        return partial(self._hard_views, self._hard_flat.copy())

    def hard_set(self, model: Any = None) -> HardSet:
        """The hard part as a :class:`~taskqp.problem.hard.HardSet`.

        Copies: the result outlives the step whose buffers the next fill overwrites.
        """
        hard = HardSet(
            self.lb.copy(),
            self.ub.copy(),
            np.array(self.E),
            self.d.copy(),
            np.array(self.C),
            self.l.copy(),
            self.u.copy(),
            list(self.eq_names),
            list(self.ineq_names),
            self.box,
        )
        hard.model = model
        return hard

    def __repr__(self) -> str:
        return (
            f"ProblemLayout(nv={self.nv}, levels={self.levels}, equality rows="
            f"{self.A.shape[0]}, inequality rows={self.Ai.shape[0]}, hard rows="
            f"{self.E.shape[0]}+{self.C.shape[0]})"
        )


class Declared(Protocol):
    """What a layout is made of: a stack, its constraints, its limits (a formulation's spec)."""

    @property
    def stack(self) -> Stack | Sequence[Level]: ...

    @property
    def constraints(self) -> Sequence[BaseTask]: ...

    @property
    def limits(self) -> Sequence[Any]: ...


def fill_layout(
    layout: ProblemLayout | None,
    problem: Declared,
    configuration: AnyConfiguration,
    dt: float,
    kernel_rows: bool = True,
) -> ProblemLayout:
    """``layout`` filled at ``configuration``, or a new one of ``problem`` if it was made
    for another robot (or is None).

    What every formulation calls once per step (``kernel_rows`` as for
    :class:`ProblemLayout`); it keeps the result for the next step.
    """
    if layout is None or not layout.fits(configuration):
        layout = ProblemLayout(
            problem.stack, problem.constraints, problem.limits, configuration, dt, kernel_rows
        )
    layout.fill(configuration, dt)
    return layout
