"""What the one-call step (``taskqp._step``) writes of a layout, and its parameter arrays.

At the layout's compilation each block of a built-in task (``FrameTask``,
``RelativeFrameTask``, ``ComTask``, ``PostureTask``, ``DampingTask``,
``JointCouplingTask``, ``LinearTask``, ``GradientTask`` on ``JointLimitCost`` and
``PostureCost`` terms, and the inequality tasks ``ComBoxTask`` and
``LinearInequalityTask`` in a level or as hard constraints: their exact classes) tells the
compiled step its kind, its rows and its place in ``A``, and gets a small
parameter array (target, ``−gain/dt``, feed-forward); the built-in limits
(``ConfigurationLimit``, ``VelocityLimit``, ``AccelerationLimit``) give their
arrays. The layout then leaves those blocks and the box to the step
(:meth:`~taskqp.problem.ProblemLayout.claim`).

Each step :meth:`StepPlan.sync` copies what may have changed into the
parameter arrays (a target, a gain, a cost: read every step, as the Python
tasks read them), then one call computes the kinematics on the step's own
Pinocchio data, every claimed block and the box, and solves. Whatever is left
(a custom task, an inequality or a hard constraint, a subclass of a built-in
task, a custom limit) is written by Python between the step's kinematics and its
solve: one more call into C++, and that part's own Python cost (its kinematics
through pin's Python module included, computed when it first reads them).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np

from ..configuration import Configuration
from ..costs.joint_limit import JointLimitCost
from ..costs.posture import PostureCost
from ..exceptions import TaskDefinitionError
from ..limits.acceleration import AccelerationLimit
from ..limits.box import VelocityBox, _Sources
from ..limits.configuration import ConfigurationLimit
from ..limits.velocity import VelocityLimit
from ..tasks.com import ComTask
from ..tasks.com_box import ComBoxTask
from ..tasks.damping import DampingTask
from ..tasks.frame import FrameTask
from ..tasks.gradient import GradientTask
from ..tasks.joint_coupling import JointCouplingTask
from ..tasks.linear import LinearTask
from ..tasks.linear_inequality import LinearInequalityTask
from ..tasks.posture import PostureTask
from ..tasks.relative_frame import RelativeFrameTask
from .frame_rows import _support_columns
from .hard import HardSet
from .layout import ProblemLayout, _Block, _LayoutChangedError

#: Task kinds of the compiled step (cpp/step/step.hpp, StepTask).
_COM, _POSTURE, _DAMPING, _COUPLING, _LINEAR, _GRADIENT = 1, 2, 3, 4, 5, 6
#: Limit kinds (StepLimit), in the box's precedence order.
_VELOCITY, _ACCELERATION, _CONFIGURATION = 0, 1, 2

#: What the step compiles, by exact class: a subclass may change the rows.
COMPILED_TASKS: tuple[type, ...] = (
    FrameTask,
    RelativeFrameTask,
    ComTask,
    PostureTask,
    DampingTask,
    JointCouplingTask,
    LinearTask,
    GradientTask,
)
#: The costs a compiled GradientTask may sum (by exact class).
COMPILED_COSTS: tuple[type, ...] = (JointLimitCost, PostureCost)
_FRAMES = (FrameTask, RelativeFrameTask)
#: Inequality kinds (cpp/step/step.hpp, StepInequality).
_COM_BOX, _LINEAR_INEQUALITY = 1, 2
COMPILED_INEQUALITIES: tuple[type, ...] = (ComBoxTask, LinearInequalityTask)
COMPILED_LIMITS: tuple[type, ...] = (ConfigurationLimit, VelocityLimit, AccelerationLimit)


def compiled_task(task: object) -> bool:
    """True if the one-call step writes ``task``'s rows in C++."""
    kind = type(task)
    if kind in _FRAMES:
        return not cast(FrameTask, task).lm_damping
    if kind is GradientTask:
        return all(type(cost) in COMPILED_COSTS for _, cost in cast(GradientTask, task).terms)
    return kind in COMPILED_TASKS


#: The cost attributes a compiled gradient task's arrays are made from.
_COST_FIELDS = ("W", "q_min", "q_max", "q_center")


def _same_sources(sources: list[tuple[Any, tuple]]) -> bool:
    """True if every cost still holds the very arrays its terms were bound from."""
    return all(
        getattr(cost, field, None) is value
        for cost, values in sources
        for field, value in zip(_COST_FIELDS, values, strict=True)
    )


def _flat(columns: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Column lists as one array and offsets (what the step's ``frames`` takes)."""
    offsets = np.cumsum([0, *[c.size for c in columns]]).astype(np.int64)
    flat = np.concatenate(columns).astype(np.int64) if columns else np.zeros(0, dtype=np.int64)
    return flat, offsets


def _kept(blk: _Block, rows: int) -> np.ndarray:
    return np.arange(rows, dtype=np.int64) if blk.kept is None else blk.kept.astype(np.int64)


class _FrameGroup:
    """The parameter arrays of one ``frames`` call of the step, and what was last written.

    A target is read every step (a pose may be changed in place, not only replaced);
    a gain, ``dt`` and a feed-forward twist are written only when they changed, which
    the tasks' plain attributes tell at the price of a comparison.
    """

    def __init__(self, tasks: list[FrameTask], k: int) -> None:
        self.tasks = tasks
        self.targets = np.zeros((k, 4, 4))
        self.views = list(self.targets)  # one 4x4 view per task, made once
        self.scale = np.zeros(k)  # −gain / dt
        self.feedforward = np.zeros((k, 6))
        self._gains: list[float] = []
        self._dt = 0.0
        self._twists: list[np.ndarray | None] = [None] * k

    def sync(self, dt: float) -> None:
        """Targets, gains and feed-forward twists into the arrays the step reads."""
        for task, view in zip(self.tasks, self.views, strict=True):
            view[...] = task.target_or_raise().homogeneous
            if task.lm_damping:
                raise _LayoutChangedError  # now damped: its rows are Python's
        gains = [task.gain for task in self.tasks]
        if gains != self._gains or dt != self._dt:
            self.scale[:] = [-gain / dt for gain in gains]  # as the Python rows divide
            self._gains, self._dt = gains, dt
        twists = self._twists
        for i, task in enumerate(self.tasks):
            twist = task.feedforward_twist
            if twist is not None or twists[i] is not None:
                # An array may be changed in place: copied whenever one is set.
                self.feedforward[i] = 0.0 if twist is None else twist
                twists[i] = twist


class StepPlan:
    """A layout's built-in blocks and limits, bound to a compiled step.

    Args:
        layout: A layout compiled with ``kernel_rows=False`` for a
            :class:`~taskqp.Configuration` (it is claimed here).
        configuration: The configuration it was compiled at.
        step_module: ``taskqp._step``.
        robot: The step module's copy of the configuration's model.
    """

    def __init__(
        self, layout: ProblemLayout, configuration: Configuration, step_module: Any, robot: Any
    ) -> None:
        self.layout = layout
        nv = layout.nv
        self.step = step_module.Step(robot, nv)
        level = [blk for blk in layout.equality_blocks if compiled_task(blk.task)]
        hard = [blk for blk in layout.hard_equality_blocks if compiled_task(blk.task)]
        #: Hard equality blocks (constraints): their rows go to E and d, unweighted.
        self.hard_blocks = hard
        self._hard = {id(blk) for blk in hard}
        for blk in hard:
            blk.source = blk.task.cost  # the cost pattern the block was made for
        self.frames: list[_Block] = []
        self._frame_groups: list[_FrameGroup] = []
        for blocks, A, b in ((level, layout.A, layout.b), (hard, layout.E, layout.d)):
            frames = [blk for blk in blocks if type(blk.task) in _FRAMES]
            self.frames += frames
            self._bind_frames(frames, A, b, configuration)
        self.others = [blk for blk in [*level, *hard] if type(blk.task) not in _FRAMES]
        self._params: list[np.ndarray] = []
        self._flags: list[Any] = []
        for blk in self.others:
            A, b = (layout.E, layout.d) if id(blk) in self._hard else (layout.A, layout.b)
            self._bind_task(blk, configuration, A, b)
        level_in, hard_in = layout.inequality_blocks
        compiled = [type(blk.task) in COMPILED_INEQUALITIES for blk in level_in]
        self.level_inequalities = [blk for blk, yes in zip(level_in, compiled, strict=True) if yes]
        compiled = [type(blk.task) in COMPILED_INEQUALITIES for blk in hard_in]
        self.hard_inequalities = [blk for blk, yes in zip(hard_in, compiled, strict=True) if yes]
        self._inequalities = [*self.level_inequalities, *self.hard_inequalities]
        self._inequality_params: list[np.ndarray] = []
        for blk in self.level_inequalities:
            self._bind_inequality(blk, layout.Ai, layout.lower, layout.upper, configuration)
        for blk in self.hard_inequalities:
            self._bind_inequality(blk, layout.C, layout.l, layout.u, configuration)
        limits = layout.limits
        self.owns_box = bool(limits) and all(type(limit) in COMPILED_LIMITS for limit in limits)
        self._accelerations: list[tuple[AccelerationLimit, np.ndarray, np.ndarray, Any]] = []
        self._config_gains: list[tuple[ConfigurationLimit, float]] = []
        if self.owns_box:
            for index, limit in layout._order:
                self._bind_limit(index, limit, configuration)
        self.lower_winner = np.full(nv, -1, dtype=np.int64)
        self.upper_winner = np.full(nv, -1, dtype=np.int64)
        self.clipped = np.zeros(nv, dtype=np.uint8)
        self.step.outputs(
            layout.lb,
            layout.ub,
            self.lower_winner,
            self.upper_winner,
            self.clipped,
        )
        claimed = [*level, *hard, *self.level_inequalities, *self.hard_inequalities]
        layout.claim(claimed, self.owns_box)
        #: Something is left to Python between the step's kinematics and its solve.
        self.mixed = layout.unclaimed

    # ----------------------------------------------------------- binding
    def _bind_frames(
        self, frames: list[_Block], A: np.ndarray, b: np.ndarray, configuration: Configuration
    ) -> None:
        if not frames:
            return
        k = len(frames)
        model = configuration.model
        ids = [configuration.frame_id(cast(FrameTask, blk.task).frame) for blk in frames]
        roots = [
            configuration.frame_id(blk.task.root) if isinstance(blk.task, RelativeFrameTask) else -1
            for blk in frames
        ]
        kept = np.zeros((k, 6), dtype=np.uint8)
        for i, blk in enumerate(frames):
            kept[i, _kept(blk, 6)] = 1
        plus, minus = [], []
        for fid, root in zip(ids, roots, strict=True):
            cols = _support_columns(model, fid)
            # A relative task's rows: J_frame − J_root (world twists); shared columns cancel.
            base = _support_columns(model, root) if root >= 0 else cols[:0]
            plus.append(np.setdiff1d(cols, base).astype(np.int64))
            minus.append(np.setdiff1d(base, cols).astype(np.int64))
        starts = np.array([blk.start for blk in frames], dtype=np.int64)
        group = _FrameGroup([cast(FrameTask, blk.task) for blk in frames], k)
        self._frame_groups.append(group)
        targets, scale, feedforward = group.targets, group.scale, group.feedforward
        self.step.frames(
            starts, kept, *_flat(plus), *_flat(minus), np.array(ids, dtype=np.int64),
            np.array(roots, dtype=np.int64), targets, scale, feedforward, A, b,
        )  # fmt: skip

    def _bind_task(
        self, blk: _Block, configuration: Configuration, A: np.ndarray, b: np.ndarray
    ) -> None:
        task = blk.task
        none = np.zeros(0, dtype=np.int64)

        def add(*args: Any) -> None:
            self.step.task(*args, A, b)

        flag: Any = None
        if isinstance(task, ComTask):
            params = np.zeros(4)
            add(_COM, blk.start, _kept(blk, 3), none, none, True, 0, params)
        elif isinstance(task, PostureTask):
            idx, constant = task._selected(configuration)
            params = np.zeros(1 + configuration.nq)
            add(_POSTURE, blk.start, _kept(blk, idx.size), idx.astype(np.int64), none,
                constant is not None, 0, params)  # fmt: skip
            flag = task.include_floating_base
        elif isinstance(task, DampingTask):
            idx = task._indices(configuration)
            params = np.zeros(0)
            add(_DAMPING, blk.start, _kept(blk, idx.size), idx.astype(np.int64), none, True, 0,
                params)  # fmt: skip
            flag = task.include_floating_base
        elif isinstance(task, JointCouplingTask):
            iq, iv = task._columns(configuration)
            params = np.zeros(2 + iq.size)
            add(_COUPLING, blk.start, _kept(blk, 1), iv.astype(np.int64), iq.astype(np.int64),
                True, 0, params)  # fmt: skip
            flag = list(task.joints)
        elif isinstance(task, GradientTask):
            params = np.zeros(1)
            add(_GRADIENT, blk.start, _kept(blk, configuration.nv), none, none, True, 0, params)
            flag = self._bind_terms(task, configuration)
        else:
            linear = cast(LinearTask, task)
            m = linear.A.shape[0]
            params = np.zeros(m * (configuration.nv + 1))
            add(_LINEAR, blk.start, _kept(blk, m), none, none, True, m, params)
            flag = m
        self._params.append(params)
        self._flags.append(flag)

    def _bind_terms(self, task: GradientTask, configuration: Configuration) -> tuple:
        """A gradient task's terms; returns what sync checks and refreshes each step."""
        refs = []
        floating = configuration.robot.has_floating_base
        for weight, cost in task.terms:
            if isinstance(cost, JointLimitCost):
                iq, iv, c, center = cost._terms(configuration)
                self.step.gradient_term(
                    weight, np.asarray(iq, dtype=np.int64), np.asarray(iv, dtype=np.int64),
                    np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(center, dtype=float),
                )  # fmt: skip
            else:
                posture = cast(PostureCost, cost)
                W = np.zeros((0, 0)) if posture.W is None else posture._W(configuration.nv)
                ref = np.zeros(configuration.nq)
                self.step.gradient_posture_term(
                    weight, ref, np.ascontiguousarray(W, dtype=float), floating
                )
                refs.append((posture, ref))
        # What the bound arrays were made from: a change compiles the layout again.
        sources = [
            (cost, tuple(getattr(cost, field, None) for field in _COST_FIELDS))
            for _, cost in task.terms
        ]
        return task.terms, sources, refs

    def _bind_inequality(
        self,
        blk: _Block,
        A: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        configuration: Configuration,
    ) -> None:
        rows = slice(blk.start, blk.stop)
        if isinstance(blk.task, ComBoxTask):
            kind, params = _COM_BOX, np.zeros(7)
        else:
            kind, params = _LINEAR_INEQUALITY, np.zeros(blk.rows * (configuration.nv + 2))
        self.step.inequality(kind, A[rows], lower[rows], upper[rows], params)
        self._inequality_params.append(params)

    def _bind_limit(self, index: int, limit: Any, configuration: Configuration) -> None:
        nv = configuration.nv
        none_i, none_f = np.zeros(0, dtype=np.int64), np.zeros(0)
        if isinstance(limit, VelocityLimit):
            v_max = np.ascontiguousarray(limit._v_max(configuration), dtype=float)
            self.step.limit(_VELOCITY, index, v_max, none_f, none_i, none_i, none_f, none_f, 0.0)
        elif isinstance(limit, AccelerationLimit):
            a_max = np.ascontiguousarray(
                np.broadcast_to(limit._a_max(configuration), (nv,)), dtype=float
            )
            v_prev = np.zeros(nv)
            self.step.limit(
                _ACCELERATION, index, a_max, v_prev, none_i, none_i, none_f, none_f, 0.0
            )
            self._accelerations.append((limit, v_prev, a_max, limit.a_max))
        else:
            iq, iv, q_min, q_max = limit._limits(configuration)
            self.step.limit(
                _CONFIGURATION,
                index,
                none_f,
                none_f,
                np.asarray(iq, dtype=np.int64),
                np.asarray(iv, dtype=np.int64),
                np.ascontiguousarray(q_min, dtype=float),
                np.ascontiguousarray(q_max, dtype=float),
                float(limit.gain),
            )
            self._config_gains.append((limit, float(limit.gain)))

    # -------------------------------------------------------------- step
    def sync(self, configuration: Configuration, dt: float) -> None:
        """What may have changed since the last step into the parameter arrays.

        Raises:
            TaskDefinitionError: a task without a target (as the Python task raises).
            _LayoutChangedError: a cost, a flag or a limit's gain changed what the
                layout was compiled for (the caller compiles it again).
        """
        for group in self._frame_groups:
            group.sync(dt)
        for blk in self.frames:
            if blk.task.cost is not blk.source or blk.refill:
                self._recost(blk)
        for blk, params, flag in zip(self.others, self._params, self._flags, strict=True):
            task = blk.task
            # Exact classes (compiled_task): no ABC instance checks.
            if type(task) is ComTask:
                if task.target is None:
                    raise TaskDefinitionError(
                        f"CoM task {task.name!r} has no target; call set_target(position)"
                    )
                params[0] = -task.gain / dt
                params[1:] = task.target
            elif type(task) is PostureTask:
                if task.include_floating_base != flag:
                    raise _LayoutChangedError
                params[0] = -task.gain / dt
                params[1:] = task._checked_target(configuration)
            elif type(task) is DampingTask:
                if task.include_floating_base != flag:
                    raise _LayoutChangedError
            elif type(task) is JointCouplingTask:
                if task.joints != flag:
                    raise _LayoutChangedError
                params[0] = -task.gain / dt
                params[1] = task.offset
                params[2:] = task.ratios
            elif type(task) is GradientTask:
                terms, sources, refs = flag
                if task.terms is not terms or not _same_sources(sources):
                    raise _LayoutChangedError
                params[0] = task.alpha
                for posture, ref in refs:
                    np.copyto(ref, posture._ref(configuration))
            else:
                linear = cast(LinearTask, task)
                if linear.A.shape != (flag, configuration.nv):
                    linear.compute_rows(configuration, dt)  # its ShapeError, if any
                    raise _LayoutChangedError
                m = flag * configuration.nv
                params[:m] = linear.A.reshape(-1)
                params[m:] = linear.b
            if task.cost is not blk.source or blk.refill:
                self._recost(blk)
        if self._inequalities:
            self._sync_inequalities(configuration, dt)
        for acceleration, v_prev, _, source in self._accelerations:
            if acceleration.v_prev is None:
                v_prev.fill(0.0)
            elif acceleration.v_prev.size != v_prev.size:
                acceleration.compute_bounds(configuration, dt)  # raises its LimitError
            else:
                np.copyto(v_prev, acceleration.v_prev)
            if acceleration.a_max is not source:  # a new a_max: the Python limit checks it
                raise _LayoutChangedError
        for config_limit, gain in self._config_gains:
            if config_limit.gain != gain:
                raise _LayoutChangedError

    def _sync_inequalities(self, configuration: Configuration, dt: float) -> None:
        """The inequality tasks' sides and rows, and the slacks' costs (see :meth:`sync`)."""
        layout = self.layout
        nv = configuration.nv
        for blk, params in zip(self._inequalities, self._inequality_params, strict=True):
            task = blk.task
            if type(task) is ComBoxTask:
                params[0] = task.gain / dt
                params[1:4] = task.lower
                params[4:7] = task.upper
            else:
                inequality = cast(LinearInequalityTask, task)
                m = blk.rows
                if inequality.A.shape != (m, nv):
                    inequality.compute_bounds(configuration, dt)  # its ShapeError, if any
                    raise _LayoutChangedError
                params[: m * nv] = inequality.A.reshape(-1)
                params[m * nv : m * (nv + 1)] = inequality.lower
                params[m * (nv + 1) :] = inequality.upper
        for blk in self.level_inequalities:  # the slacks' costs, as the layout reads them
            layout.cost[blk.start : blk.stop] = blk.task.row_costs(blk.rows)

    def _recost(self, blk: _Block) -> None:
        """A task's cost changed (or may have): new weights, or a new layout if needed."""
        cost = blk.task.row_costs(blk.rows)
        if id(blk) not in self._hard:
            self.layout._recost(blk, cost)
            return
        # A constraint's rows are unweighted: only which of them hold (cost > 0) counts.
        if not np.array_equal(np.asarray(cost) > 0, np.asarray(blk.cost) > 0):
            raise _LayoutChangedError
        blk.source = blk.task.cost

    @property
    def has_acceleration(self) -> bool:
        """True if an acceleration limit reads a previous velocity (set by Python each step)."""
        return bool(self._accelerations)

    def sources(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of which limit set each side of the box, and where it was clipped."""
        return self.lower_winner.copy(), self.upper_winner.copy(), self.clipped.copy()


def hard_set_of_step(
    snapshot: Callable[[], tuple[np.ndarray, ...]],
    sources: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    box: VelocityBox | None,
    limits: Sequence[Any],
    names: tuple[list[str], list[str]],
    model: Any,
) -> HardSet:
    """The hard set of a step, from what was taken then (:meth:`ProblemLayout.hard_snapshot`).

    ``sources``: the step's box sources (:meth:`StepPlan.sources`) when the step wrote
    the box; else None and ``box`` is the layout's Python box of that step.
    """
    lb, ub, E, d, C, l, u = snapshot()
    if sources is not None:
        box = VelocityBox(lb, ub, [], limits)
        box._provenance = (
            _Sources(sources[0], limits),
            _Sources(sources[1], limits),
            np.flatnonzero(sources[2]),
        )
    hard = HardSet(lb, ub, E, d, C, l, u, list(names[0]), list(names[1]), box)
    hard.model = model
    return hard
